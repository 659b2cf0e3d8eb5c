"""One grammar for naming what a command or a library call works on: a `Source`.

Every command (`fit`, `check`, `plot`, `grid`, `data`, `export`) and the library's `fit` resolve their SOURCE
argument here, so that the same words mean the same thing everywhere (docs/data-formats.md, "Sources"):

======================================  ==========================================================================
`paper`                                  the seed paper's published L-model (a model)
`NAME`                                   a bundled four-quadrant set, e.g. `b4-70-pd1.4` (`jaxprop data list`)
`NAME:corrected`                         the same with its documented corrections applied (where it has any)
`NAME:H`                                 Healey's sinusoidal approximation of it, at the set's pitch angle
`NAME:openwater`                         its first-quadrant curves extended to four quadrants by symmetry
`ka4-70-19a-pd<P/D>`                     the Ka 4-70 / nozzle 19A open-water polynomial at that pitch ratio
`bseries-<Z>-<AE/A0>-pd<P/D>`            the Wageningen B-series open-water polynomial, e.g. `bseries-4-0.70-pd1.0`
`POLYNOMIAL:openwater`                   a polynomial extended to four quadrants by symmetry (a model)
`PATH.json|csv:z<Z>-ae<AE>-pd<P/D>`      your regression polynomial file at that design (optionally :openwater);
                                         z and ae only where its terms use them (`jaxprop.data.read_polynomial`)
`PATH.json|csv` (a jaxprop table)        a beta, open-water or Fourier table `jaxprop export` writes (told by its
                                         format tag: the JSON's `format`, the CSV's `# format:` line), read by
                                         `read_beta_table`, `read_open_water_table`, `read_fourier_table`: its
                                         `TabulatedModel` (a model) or `FourierModel`
`PATH.json`                              a fit result file (`jaxprop fit --out`): its L-, H- or harmonic model
`PATH.csv`                               a data file: Fourier coefficients, four-quadrant samples (a peer's
                                         -180..180 deg rows too), an open-water table or thruster measurements
                                         (recognised by its header)
======================================  ==========================================================================

A source is either a *model* (it can be evaluated anywhere: `Source.model()`) or *data* (samples, tables and
thruster measurements: fittable and plottable, not evaluable off their points). A `beta_deg, C_T, C_Q` file without
a format tag is samples (measured points are not a table to interpolate); with `# format: jaxprop-beta-table-1`
before its header it is a beta table, a model.
"""

from __future__ import annotations

import functools
import math
import re
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

from ..analysis import open_water_extension
from ..models import AbstractBands, CoefficientModel, FourierModel, HModel, LModel
from ._base import Source
from ._common import BETA_TABLE_FORMAT, FOURIER_FORMAT, METADATA_LIMITS, OPEN_WATER_FORMAT, DataDefectWarning
from ._files import file_metadata, read
from ._open_water_polynomial import BSeriesPolynomial, KaNozzlePolynomial
from ._polynomial import read_polynomial
from ._registry import checksum, checksum_of_columns, info, load, names
from ._table_readers import read_beta_table, read_fourier_table, read_open_water_table, table_format
from ._validation import validate

__all__ = ["GRAMMAR", "ResultReader", "resolve"]

GRAMMAR = (
    "paper; a bundled name (jaxprop data list) optionally with :corrected, :H or :openwater; "
    "ka4-70-19a-pd<P/D> or bseries-<Z>-<AE/A0>-pd<P/D>, optionally with :openwater; a regression polynomial file "
    "at a design, PATH.json|csv:z<Z>-ae<AE/A0>-pd<P/D>; a beta, open-water or Fourier table jaxprop export wrote "
    "(.json or .csv, by its format tag); a fit result file (.json); "
    "a data file (.csv: Fourier coefficients, samples, open-water table or thruster data)"
)

_KA = re.compile(r"^ka4-70-19a-pd(?P<pd>[0-9]+(\.[0-9]+)?)$")
_BSERIES = re.compile(r"^bseries-(?P<z>[0-9]+)-(?P<ae>[0-9]+(\.[0-9]+)?)-pd(?P<pd>[0-9]+(\.[0-9]+)?)$")
_POLYFILE = re.compile(
    r"^(?P<path>.+\.(json|csv)):(z(?P<z>[0-9]+)-)?(ae(?P<ae>[0-9]+(\.[0-9]+)?)-)?"
    r"pd(?P<pd>[0-9]+(\.[0-9]+)?)(?P<ow>:openwater)?$",
    re.IGNORECASE,
)


def _bundled(name: str, variant: str, text: str) -> Source:

    meta = info(name)
    fixable = [d["coefficient"] for d in meta["defects"] if "corrected" in d]
    corrected = variant == "corrected"
    if corrected and not fixable:
        raise ValueError(f"{text}: {name} has no documented correction (it has {len(meta['defects'])} known defects)")
    with warnings.catch_warnings():
        # A defect is reported by `jaxprop data show/check`; loading a source for a command must not print it twice.
        warnings.simplefilter("ignore", DataDefectWarning)
        model = load(name, corrected=corrected)
    source = functools.partial(Source, pitch_ratio=float(meta["pitch_ratio"]), checksum=meta["checksum"], metadata=meta)
    if variant in ("", "corrected"):
        return source(text, "fourier", model, corrected=corrected, corrections=tuple(fixable) if corrected else ())
    if variant == "h":
        return source(text, "model", HModel.from_model(model, meta["pitch_angle"]))
    if variant == "openwater":
        return source(text, "model", open_water_extension(model))
    raise ValueError(f"source {text!r}: the suffix after ':' must be corrected, H or openwater")


#: Reads the model of a fit result file; the fitting layer, which writes those files, passes its reader
#: (`jaxprop.fitting.load_fit`) through `jaxprop.resolve`.
#: The fitting layer's reader of a fit result file: its model and, for a prior fit, its posterior's bands.
ResultReader = Callable[[Path], tuple[CoefficientModel, AbstractBands | None]]


def _file(
    path: Path, text: str, scaling: Literal["plain", "published"] | None, read_result: ResultReader | None
) -> Source:

    tag = table_format(path)
    if tag in (BETA_TABLE_FORMAT, OPEN_WATER_FORMAT):
        return _table(path, text, tag)
    if path.suffix.lower() == ".json":
        if tag == FOURIER_FORMAT:
            table = read_fourier_table(path, scaling)
            assert isinstance(table.model, FourierModel)  # a Fourier table's model
            return _fourier(text, table.model, {**table.metadata, "path": str(path)}, checksum(path))
        if read_result is None:
            raise ValueError(f"{path}: a fit result file is read by jaxprop.resolve (the fitting layer reads it)")
        model, bands = read_result(path)
        return Source(text, "model", model, checksum=checksum(path), uncertainty=bands)
    obj = read(path, scaling=scaling)
    if isinstance(obj, FourierModel):
        return _fourier(text, obj, dict(file_metadata(path)), checksum(path))
    return obj.as_source(text, checksum(path))


def _fourier(text: str, model: FourierModel, meta: dict[str, Any], file_checksum: str) -> Source:
    """A user's Fourier file: validated here, once, for every command: a fit refuses a file with findings (e.g. the
    published tables' 100 C_T* read as plain coefficients)."""
    pitch = _pitch_ratio(meta)
    findings = tuple(str(f) for f in validate(model, meta))
    return Source(text, "fourier", model, pitch_ratio=pitch, checksum=file_checksum, metadata=meta, findings=findings)


def _table(path: Path, text: str, tag: str) -> Source:
    """A beta or open-water table jaxprop wrote (or a peer's, with the format tag): its `TabulatedModel`, a model,
    through the one reader of the kind. The metadata are the table's, with its coverage and the import's report."""
    table = read_beta_table(path) if tag == BETA_TABLE_FORMAT else read_open_water_table(path)
    meta = dict(table.metadata)
    meta["path"] = str(path)
    meta["coverage_deg"] = table.to_json()["coverage_deg"]
    if table.report is not None:
        meta["table"] = table.report.summary()
    if table.coverage != ((0.0, 2 * math.pi),):
        ranges = ", ".join(f"{lo:.4g} to {hi:.4g}" for lo, hi in meta["coverage_deg"])
        meta["table"] += f"; covers beta {ranges} deg (bridged between, with no error bound)"
    pitch = _pitch_ratio(meta)
    if pitch is not None:
        meta["pitch_ratio"] = pitch  # a number, as the other sources state it (a CSV's metadata are text)
    return Source(text, "model", table.model, pitch_ratio=pitch, checksum=checksum(path), metadata=meta)


def _pitch_ratio(meta: dict[str, Any]) -> float | None:
    """The P/D a file's metadata state (a number, or the text of one in a CSV), checked against METADATA_LIMITS."""
    value = meta.get("pitch_ratio")
    if value is None:
        return None
    low, high, _ = METADATA_LIMITS["pitch_ratio"]
    try:
        pitch = float(value)
    except (TypeError, ValueError):
        pitch = float("nan")
    if isinstance(value, bool) or not low <= pitch <= high:
        raise ValueError(
            f"{meta.get('path', 'the file')}: metadata 'pitch_ratio' must lie in {low:g}..{high:g}, got {value!r}"
        )
    return pitch


def resolve(
    source: str | Source | Any,
    scaling: Literal["plain", "published"] | None = None,
    read_result: ResultReader | None = None,
) -> Source:
    """Resolve `source` by the grammar above. A `Source` is returned as it is; a model, polynomial or data set
    object is wrapped. `scaling` applies to Fourier CSV files ("published": the tables' 100 C_T* and -1000 C_Q*).
    A fit result file (`.json`) needs `read_result`, the fitting layer's reader: `jaxprop.resolve` passes it.
    Errors are ValueErrors that name the source and list what is accepted."""

    if isinstance(source, Source):
        return source
    if not isinstance(source, str):
        return Source.of(source)
    text = source
    key = source.strip()
    if not key:
        raise ValueError(f"empty source; give one of: {GRAMMAR}")
    if match := _POLYFILE.match(key):
        return _polynomial_file(match, text)
    path = Path(key)
    if path.suffix.lower() in (".json", ".csv") or path.exists():
        if not path.exists():
            raise ValueError(f"{key}: no such file")
        if path.is_dir():
            raise ValueError(f"{key}: is a directory, not a data or result file")
        if path.suffix.lower() not in (".json", ".csv"):
            raise ValueError(f"{key}: a file source must end in .json (fit result, table) or .csv (data, table)")
        return _file(path, text, scaling, read_result)
    lower = key.lower()
    if lower == "paper":
        return Source(text, "model", LModel.paper(), pitch_ratio=1.4)
    name, _, variant = lower.partition(":")
    polynomial = None
    if match := _KA.match(name):
        pd = float(match["pd"])
        polynomial = KaNozzlePolynomial(pd)
    elif match := _BSERIES.match(name):
        pd = float(match["pd"])
        polynomial = BSeriesPolynomial(pd, float(match["ae"]), int(match["z"]))
    if polynomial is not None:
        poly_checksum = checksum_of_columns([list(polynomial.kt_poly), list(polynomial.kq_poly)])
        if variant == "":
            return polynomial.as_source(text, poly_checksum)
        if variant == "openwater":
            return Source(
                text, "model", polynomial.extension(), pitch_ratio=polynomial.pitch_ratio, checksum=poly_checksum
            )
        raise ValueError(f"source {text!r}: the only variant of an open-water polynomial is :openwater")
    if name in names():
        return _bundled(name, variant, text)
    import difflib

    close = difflib.get_close_matches(name, [*names(), "paper"], n=3, cutoff=0.6)
    hint = f" Did you mean {', '.join(close)}?" if close else ""
    raise ValueError(
        f"unknown source {text[:60]!r}.{hint} A source is paper, a bundled name (jaxprop data list, optionally :H, "
        ":corrected or :openwater), a B-series or Ka polynomial (bseries-<Z>-<AE/A0>-pd<P/D>, ka4-70-19a-pd<P/D>), a "
        "table jaxprop export wrote, a fit result .json or a data .csv (docs/data-formats.md, 'Sources')"
    )


def _polynomial_file(match: re.Match, text: str) -> Source:
    """A user's regression polynomial file at the design the source names."""

    pd = float(match["pd"])
    poly = read_polynomial(
        match["path"],
        pd,
        None if match["ae"] is None else float(match["ae"]),
        None if match["z"] is None else int(match["z"]),
    )
    if match["ow"]:
        return Source(text, "model", poly.extension(), pitch_ratio=pd, checksum=poly.checksum)
    return poly.as_source(text)
