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
                                         z and ae only where its terms use them (`export.read_polynomial`)
`PATH.json`                              a fit result file (`jaxprop fit --out`): its L- or H-model
`PATH.csv`                               a data file: Fourier coefficients, four-quadrant samples, an open-water
                                         table or thruster measurements (recognised by its header)
======================================  ==========================================================================

A source is either a *model* (it can be evaluated anywhere: `Source.model()`) or *data* (samples, tables and
thruster measurements: fittable and plottable, not evaluable off their points).
"""

from __future__ import annotations

import functools
import re
import warnings
from pathlib import Path
from typing import Any, Literal

from ..analysis import BSeriesPolynomial, KaNozzlePolynomial, OpenWaterExtension
from ..fitting import OpenWaterTable, Source, ThrusterData, load_fit
from ..models import FourierModel, HModel, LModel
from ._common import DataDefectWarning
from ._files import file_metadata, read
from ._polynomial import read_polynomial
from ._registry import checksum, checksum_of_columns, info, load, names
from ._validation import validate

__all__ = ["GRAMMAR", "resolve"]

GRAMMAR = (
    "paper; a bundled name (jaxprop data list) optionally with :corrected, :H or :openwater; "
    "ka4-70-19a-pd<P/D> or bseries-<Z>-<AE/A0>-pd<P/D>, optionally with :openwater; a regression polynomial file "
    "at a design, PATH.json|csv:z<Z>-ae<AE/A0>-pd<P/D>; a fit result file (.json); "
    "a data file (.csv: Fourier coefficients, samples, open-water table or thruster data)"
)

_KA = re.compile(r"^ka4-70-19a-pd(?P<pd>[0-9]+(\.[0-9]+)?)$")
_BSERIES = re.compile(r"^bseries-(?P<z>[0-9]+)-(?P<ae>[0-9]+(\.[0-9]+)?)-pd(?P<pd>[0-9]+(\.[0-9]+)?)$")
_POLYFILE = re.compile(r"^(?P<path>.+\.(json|csv)):(z(?P<z>[0-9]+)-)?(ae(?P<ae>[0-9]+(\.[0-9]+)?)-)?"
                       r"pd(?P<pd>[0-9]+(\.[0-9]+)?)(?P<ow>:openwater)?$", re.IGNORECASE)  # fmt: skip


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
        return source(text, "model", OpenWaterExtension.fit_to(model))
    raise ValueError(f"source {text!r}: the suffix after ':' must be corrected, H or openwater")


def _file(path: Path, text: str, scaling: Literal["plain", "published"]) -> Source:

    if path.suffix.lower() == ".json":
        return Source(text, "model", load_fit(path), checksum=checksum(path))
    obj = read(path, scaling=scaling)
    file_checksum = checksum(path)
    if isinstance(obj, FourierModel):
        meta = dict(file_metadata(path))
        pitch = meta.get("pitch_ratio")
        # Validated here, once, for every command: a fit refuses a file with findings (e.g. the published tables'
        # 100 C_T* read as plain coefficients).
        findings = tuple(str(f) for f in validate(obj, meta))
        return Source(text, "fourier", obj, pitch_ratio=None if pitch is None else float(pitch), checksum=file_checksum,
                      metadata=meta, findings=findings)  # fmt: skip
    meta = dict(obj.metadata)
    pitch = meta.get("pitch_ratio")
    pitch = None if pitch is None else float(pitch)
    if isinstance(obj, ThrusterData):
        return Source(text, "thruster", obj, pitch, file_checksum, diameter=obj.diameter, rho=obj.rho, metadata=meta)
    kind = "open_water" if isinstance(obj, OpenWaterTable) else "samples"
    return Source(text, kind, obj, pitch, file_checksum, metadata=meta)


def resolve(source: str | Source | Any, scaling: Literal["plain", "published"] = "plain") -> Source:
    """Resolve `source` by the grammar above. A `Source` is returned as it is; a model, polynomial or data set
    object is wrapped. `scaling` applies to Fourier CSV files ("published": the tables' 100 C_T* and -1000 C_Q*).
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
            raise ValueError(f"{key}: a file source must end in .json (fit result) or .csv (data)")
        return _file(path, text, scaling)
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
            return Source(text, "polynomial", polynomial, pitch_ratio=pd, checksum=poly_checksum)
        if variant == "openwater":
            model = OpenWaterExtension.fit_to(polynomial)
            return Source(text, "model", model, pitch_ratio=pd, checksum=poly_checksum)
        raise ValueError(f"source {text!r}: the only variant of an open-water polynomial is :openwater")
    if name in names():
        return _bundled(name, variant, text)
    import difflib

    close = difflib.get_close_matches(name, [*names(), "paper"], n=3, cutoff=0.6)
    hint = f" Did you mean {', '.join(close)}?" if close else ""
    raise ValueError(f"unknown source {text!r}.{hint} A source is one of: {GRAMMAR}")


def _polynomial_file(match: re.Match, text: str) -> Source:
    """A user's regression polynomial file at the design the source names."""

    pd = float(match["pd"])
    poly = read_polynomial(match["path"], pd, None if match["ae"] is None else float(match["ae"]),
                           None if match["z"] is None else int(match["z"]))  # fmt: skip
    if match["ow"]:
        return Source(text, "model", OpenWaterExtension.fit_to(poly), pitch_ratio=pd, checksum=poly.checksum)
    return Source(text, "polynomial", poly, pitch_ratio=pd, checksum=poly.checksum, metadata=dict(poly.metadata))
