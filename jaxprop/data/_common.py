"""Constants and errors shared by the data modules."""

from __future__ import annotations

from pathlib import Path

import numpy as np

FOURIER_COLUMNS = ("k", "A_T", "B_T", "A_Q", "B_Q")

#: Largest data file read, in bytes (64 MiB: a Fourier file of k = 0..200 is about 15 kB, a dense table a few MB).
MAX_FILE_BYTES = 64 * 2**20
#: Largest harmonic number k of a Fourier file (the bundled series end at k = 30).
MAX_HARMONIC = 200
#: Plausible ranges (inclusive) of the metadata values that are checked where present: key -> (low, high, unit).
#: `blades` must also be a whole number.
METADATA_LIMITS: dict[str, tuple[float, float, str]] = {
    "pitch_ratio": (0.1, 3.0, "P/D"),
    "area_ratio": (0.1, 2.0, "A_E/A_0"),
    "blades": (1, 12, "blades"),
    "diameter": (0.005, 20.0, "m"),
    "rho": (500.0, 2000.0, "kg/m^3"),
}


class DataDefectWarning(UserWarning):
    """A bundled or user data set has a known or detected defect (the values are kept as published)."""


class DataFileError(ValueError):
    """A data file cannot be used. The message names the file and, where it applies, the line and the column."""

    def __init__(self, path: str | Path, message: str, line: int | None = None, column: str | None = None):
        where = str(path)
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column!r}"
        super().__init__(f"{where}: {message}")
        self.path = str(path)
        self.line = line
        self.column = column


#: Tolerances of `validate`, with the numbers they were set against (docs/provenance.md, "Cross-check against the
#: B-series polynomial").
OUTLIER_MIN_HARMONIC = 10
OUTLIER_RATIO = 10.0  # B4-100's B_T[29]: 15x the harmonics around it; every other bundled set: at most 6.8x


def _harmonic_ratio(columns: dict[str, np.ndarray], label: str, k: int) -> tuple[float, float]:
    """`(|c[k]| / typical, typical)` for the coefficient `label` (`A_T`, `B_T`, `A_Q`, `B_Q`) at harmonic k.

    The typical size is the median of |A| and |B| of the same quantity (thrust or torque) at the harmonics within
    +-5 of k (from k = 6 up, k itself excluded), so that one strong neighbour cannot hide or fake an outlier.
    NaN ratio where the typical size is 0 or there are no such harmonics.
    """
    quantity = label[-1]
    a, b = np.abs(columns[f"A_{quantity}"]), np.abs(columns[f"B_{quantity}"])
    window = [j for j in range(k - 5, k + 6) if 6 <= j < a.size and j != k]
    if not window:
        return float("nan"), float("nan")
    typical = float(np.median(np.concatenate([a[window], b[window]])))
    value = float(abs(columns[label][k]))
    return (value / typical if typical > 0 else float("nan")), typical


def _outlier_text(label: str, value: float, ratio: float, typical: float) -> str:
    """The one wording of an outlying harmonic (validate's finding, load's warning, data show)."""
    return (
        f"|{label}| = {value:.4g} is {ratio:.1f} times the typical size of the harmonics around it "
        f"({typical:.2g}); limit {OUTLIER_RATIO:g}x"
    )


#: The format tags of the tables jaxprop writes (`jaxprop.export`) and reads back as models (`read_beta_table`,
#: `read_open_water_table`, `read_fourier_table`); a SOURCE file with one of them is read as that table.
BETA_TABLE_FORMAT = "jaxprop-beta-table-1"
OPEN_WATER_FORMAT = "jaxprop-open-water-1"
FOURIER_FORMAT = "jaxprop-fourier-1"

#: Two rows of one angle (modulo 360 deg, e.g. -180 and +180 deg) agree when their coefficients are equal to this
#: relative tolerance (and 1e-12 absolute): the repeated row is then dropped.
SAME_ROW_RTOL = 1e-9
