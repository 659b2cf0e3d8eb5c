"""The data layer: the data kinds (four-quadrant samples, open-water tables, thruster measurements, bench tests,
regression polynomials; each a final kind of `DataSet` that answers what the commands ask of it), the source of a
fit (`Source`), bundled published data, the readers and writers of user files, their validation, and the SOURCE
grammar (`resolve`; `jaxprop.resolve` adds the fit result files of the fitting layer).

Bundled four-quadrant sets (the 13 Wageningen B-series Fourier series of Roddy, Hess & Faller 2006, from the MARIN
tests of van Lammeren et al. 1969) have readable names `b<Z>-<100 A_E/A_0>-pd<P/D>`, e.g. `b4-70-pd1.4`.
`catalogue()` lists every fittable bundled source: those sets, `NAME:corrected` where a set has a documented
correction, and the Ka 4-70 / nozzle 19A polynomial at P/D 1.4 (`ka4-70-19a-pd1.4`).

The tables `jaxprop.export` writes read back here, each kind by its one reader: beta tables (`read_beta_table`) and
open-water tables (`read_open_water_table`) into a `TabulatedModel`, Fourier tables (`read_fourier_table`) into a
`FourierModel`, each an `ImportedTable` with a `TableReport`; as a SOURCE, such a file is that model.

User files are CSV (comma separated fields, '.' decimals, one header line). Lines starting with `#` are comments; a
comment of the form `# key: value` before the header is metadata (e.g. `# diameter: 0.076`). The four kinds, told
apart by their columns (see docs/data-formats.md and the examples in data/examples/):

* Fourier coefficients: `k, A_T, B_T, A_Q, B_Q` (`read_fourier_csv`), harmonics k = 0..K with K <= `MAX_HARMONIC`;
* four-quadrant samples: `beta_deg, C_T, C_Q` (`read_samples_csv`);
* open-water table: `J, K_T, K_Q` (`read_open_water_csv`);
* measured thruster data: `n, v_a, T` and optionally `Q`, with metadata `diameter` (m) and `rho` (kg/m^3)
  (`read_thruster_csv`).

Inputs are strict. A file must be a regular file (symlinks to one are followed; devices, pipes and directories are
refused) of at most `MAX_FILE_BYTES` (64 MiB), UTF-8. Numbers are ASCII decimals (`-1.5`, `2e-3`; not `1_000`,
not digits of other scripts, not `0,5`); every value finite. Metadata values named in `METADATA_LIMITS` must lie in
their plausible range. Every error is one line naming the file and, where it applies, the line and the column.
"""

from .._core import atomic_write, atomic_write_text, dumps_strict, read_json
from ._base import DataSet, Samples, Source, SourceKind
from ._bench import BENCH_COLUMNS, PWM_LIMITS_US, T200_BENCH_FILE, BenchData, read_bench_csv
from ._common import (
    BETA_TABLE_FORMAT,
    FOURIER_FORMAT,
    MAX_FILE_BYTES,
    MAX_HARMONIC,
    METADATA_LIMITS,
    OPEN_WATER_FORMAT,
    DataDefectWarning,
    DataFileError,
)
from ._files import (
    file_kind,
    file_metadata,
    read,
    read_fourier_csv,
    read_open_water_csv,
    read_samples_csv,
    read_table,
    read_thruster_csv,
    stated_scaling,
    table_column,
)
from ._kinds import OpenWaterTable, ThrusterData
from ._open_water_polynomial import (
    BSeriesPolynomial,
    KaNozzlePolynomial,
    OpenWaterPolynomial,
    OpenWaterRangeError,
    check_regression_range,
    first_positive_root,
)
from ._own_fit import OWN_FIT_LIMITS, OwnDataFit
from ._polynomial import POLYNOMIAL_FORMAT, RegressionPolynomial, read_polynomial, write_polynomial
from ._registry import (
    CatalogueEntry,
    catalogue,
    checksum,
    checksum_of_columns,
    defect_description,
    entry,
    example_path,
    info,
    load,
    names,
    nearest_reference,
)
from ._sources import GRAMMAR, ResultReader, resolve
from ._table_readers import read_beta_table, read_fourier_table, read_open_water_table
from ._tables import (
    ERROR_SUBSAMPLES,
    ImportedTable,
    TableReport,
    coefficients_at,
    fine_grid,
    read_table_columns,
    read_table_json,
    reading_difference,
)
from ._validation import Finding, validate
from ._views import DataPanel, DataSeries, DataView

__all__ = [
    "BENCH_COLUMNS",
    "BETA_TABLE_FORMAT",
    "ERROR_SUBSAMPLES",
    "FOURIER_FORMAT",
    "GRAMMAR",
    "MAX_FILE_BYTES",
    "MAX_HARMONIC",
    "METADATA_LIMITS",
    "OPEN_WATER_FORMAT",
    "OWN_FIT_LIMITS",
    "POLYNOMIAL_FORMAT",
    "PWM_LIMITS_US",
    "T200_BENCH_FILE",
    "BSeriesPolynomial",
    "BenchData",
    "CatalogueEntry",
    "DataDefectWarning",
    "DataFileError",
    "DataPanel",
    "DataSeries",
    "DataSet",
    "DataView",
    "Finding",
    "ImportedTable",
    "KaNozzlePolynomial",
    "OpenWaterPolynomial",
    "OpenWaterRangeError",
    "OpenWaterTable",
    "OwnDataFit",
    "RegressionPolynomial",
    "ResultReader",
    "Samples",
    "Source",
    "SourceKind",
    "TableReport",
    "ThrusterData",
    "atomic_write",
    "atomic_write_text",
    "catalogue",
    "check_regression_range",
    "checksum",
    "checksum_of_columns",
    "coefficients_at",
    "defect_description",
    "dumps_strict",
    "entry",
    "example_path",
    "file_kind",
    "file_metadata",
    "fine_grid",
    "first_positive_root",
    "info",
    "load",
    "names",
    "nearest_reference",
    "read",
    "read_bench_csv",
    "read_beta_table",
    "read_fourier_csv",
    "read_fourier_table",
    "read_json",
    "read_open_water_csv",
    "read_open_water_table",
    "read_polynomial",
    "read_samples_csv",
    "read_table",
    "read_table_columns",
    "read_table_json",
    "read_thruster_csv",
    "reading_difference",
    "resolve",
    "stated_scaling",
    "table_column",
    "validate",
    "write_polynomial",
]
