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

import dataclasses
import re
import warnings
from pathlib import Path
from typing import Any, Literal

from .coefficients import CoefficientModel, FourierModel

__all__ = ["GRAMMAR", "Source", "resolve"]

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


@dataclasses.dataclass(frozen=True)
class Source:
    """A resolved source.

    - `text`: what the user wrote.
    - `kind`: "model" (paper, fit results, derived models), "fourier" (a bundled set or Fourier file),
      "polynomial" (open-water regression polynomials), "samples", "open_water" (tables) or "thruster".
    - `obj`: the object: a `CoefficientModel`, a polynomial, or a `jaxprop.data` data set.
    - `pitch_ratio`: P/D if the source states it, else None. `checksum`: of the bundled columns or the file.
    - `corrected`: documented corrections applied; `corrections`: which coefficients.
    - `diameter`, `rho`: m and kg/m^3, for thruster data (else None).
    - `metadata`: the bundled set's or the file's metadata.
    """

    text: str
    kind: Literal["model", "fourier", "polynomial", "samples", "open_water", "thruster"]
    obj: Any
    pitch_ratio: float | None = None
    checksum: str | None = None
    corrected: bool = False
    corrections: tuple[str, ...] = ()
    diameter: float | None = None
    rho: float | None = None
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def is_model(self) -> bool:
        """True if the source can be evaluated at any beta (models and Fourier series)."""
        return isinstance(self.obj, CoefficientModel)

    def model(self, what: str = "this command") -> CoefficientModel:
        """The source's coefficient model; a ValueError says what to give instead if it is data only."""
        if not self.is_model:
            hint = (
                f" or {self.text}:openwater (its first quadrant extended by symmetry)"
                if self.kind == "polynomial"
                else ""
            )
            raise ValueError(
                f"{self.text}: {what} needs a model, and this is {self.kind.replace('_', '-')} data. Give a model "
                "(paper, a bundled name, a fit result .json, a Fourier .csv), or fit one first: "
                f"jaxprop fit {self.text}{hint}"
            )
        return self.obj

    def to_json(self) -> dict[str, Any]:
        """What a result file records of its source."""
        out: dict[str, Any] = {"source": self.text, "kind": self.kind}
        for key in ("pitch_ratio", "checksum", "diameter", "rho"):
            if getattr(self, key) is not None:
                out[key] = getattr(self, key)
        if self.corrected:
            out.update(corrected=True, corrections=list(self.corrections))
        return out


def _bundled(name: str, variant: str, text: str) -> Source:
    from . import data as jdata
    from .coefficients import HModel
    from .open_water import OpenWaterExtension

    meta = jdata.info(name)
    fixable = [d["coefficient"] for d in meta["defects"] if "corrected" in d]
    corrected = variant == "corrected"
    if corrected and not fixable:
        raise ValueError(f"{text}: {name} has no documented correction (it has {len(meta['defects'])} known defects)")
    with warnings.catch_warnings():
        # A defect is reported by `jaxprop data show/check`; loading a source for a command must not print it twice.
        warnings.simplefilter("ignore", jdata.DataDefectWarning)
        model = jdata.load(name, corrected=corrected)
    common = dict(pitch_ratio=float(meta["pitch_ratio"]), checksum=meta["checksum"], metadata=meta)
    if variant in ("", "corrected"):
        return Source(text, "fourier", model, corrected=corrected, corrections=tuple(fixable) if corrected else (),
                      **common)  # fmt: skip
    if variant == "h":
        return Source(text, "model", HModel.from_model(model, meta["pitch_angle"]), **common)
    if variant == "openwater":
        return Source(text, "model", OpenWaterExtension.fit_to(model), **common)
    raise ValueError(f"source {text!r}: the suffix after ':' must be corrected, H or openwater")


def _file(path: Path, text: str, scaling: str) -> Source:
    from . import data as jdata

    if path.suffix.lower() == ".json":
        from .fitting import load_fit

        return Source(text, "model", load_fit(path), checksum=jdata.checksum(path))
    obj = jdata.read(path, scaling=scaling)
    checksum = jdata.checksum(path)
    if isinstance(obj, FourierModel):
        meta = dict(jdata.file_metadata(path))
        pitch = meta.get("pitch_ratio")
        return Source(text, "fourier", obj, pitch_ratio=None if pitch is None else float(pitch), checksum=checksum,
                      metadata=meta)  # fmt: skip
    meta = dict(obj.metadata)
    pitch = meta.get("pitch_ratio")
    pitch = None if pitch is None else float(pitch)
    if isinstance(obj, jdata.ThrusterData):
        return Source(text, "thruster", obj, pitch, checksum, diameter=obj.diameter, rho=obj.rho, metadata=meta)
    kind = "open_water" if isinstance(obj, jdata.OpenWaterTable) else "samples"
    return Source(text, kind, obj, pitch, checksum, metadata=meta)


def resolve(source: str | Source | Any, scaling: Literal["plain", "published"] = "plain") -> Source:
    """Resolve `source` by the grammar above. A `Source` is returned as it is; a model, polynomial or data set
    object is wrapped. `scaling` applies to Fourier CSV files ("published": the tables' 100 C_T* and -1000 C_Q*).
    Errors are ValueErrors that name the source and list what is accepted."""
    from . import data as jdata
    from .open_water import BSeriesPolynomial, KaNozzlePolynomial

    if isinstance(source, Source):
        return source
    if not isinstance(source, str):
        return _wrap(source)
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
        from .coefficients import LModel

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
        checksum = jdata.checksum_of_columns([list(polynomial.kt_poly), list(polynomial.kq_poly)])
        if variant == "":
            return Source(text, "polynomial", polynomial, pitch_ratio=pd, checksum=checksum)
        if variant == "openwater":
            from .open_water import OpenWaterExtension

            model = OpenWaterExtension.fit_to(polynomial)
            return Source(text, "model", model, pitch_ratio=pd, checksum=checksum)
        raise ValueError(f"source {text!r}: the only variant of an open-water polynomial is :openwater")
    if name in jdata.names():
        return _bundled(name, variant, text)
    import difflib

    close = difflib.get_close_matches(name, [*jdata.names(), "paper"], n=3, cutoff=0.6)
    hint = f" Did you mean {', '.join(close)}?" if close else ""
    raise ValueError(f"unknown source {text!r}.{hint} A source is one of: {GRAMMAR}")


def _polynomial_file(match: re.Match, text: str) -> Source:
    """A user's regression polynomial file at the design the source names."""
    from .export import read_polynomial

    pd = float(match["pd"])
    poly = read_polynomial(match["path"], pd, None if match["ae"] is None else float(match["ae"]),
                           None if match["z"] is None else int(match["z"]))  # fmt: skip
    if match["ow"]:
        from .open_water import OpenWaterExtension

        return Source(text, "model", OpenWaterExtension.fit_to(poly), pitch_ratio=pd, checksum=poly.checksum)
    return Source(text, "polynomial", poly, pitch_ratio=pd, checksum=poly.checksum, metadata=dict(poly.metadata))


def _wrap(obj: Any) -> Source:
    from . import data as jdata
    from .open_water import OpenWaterPolynomial

    name = type(obj).__name__
    if isinstance(obj, FourierModel):
        return Source(name, "fourier", obj)
    if isinstance(obj, CoefficientModel):
        return Source(name, "model", obj)
    if isinstance(obj, OpenWaterPolynomial):
        return Source(getattr(obj, "label", name), "polynomial", obj, pitch_ratio=obj.pitch_ratio,
                      checksum=getattr(obj, "checksum", None))  # fmt: skip
    if isinstance(obj, jdata.ThrusterData):
        pitch = obj.metadata.get("pitch_ratio")
        return Source(name, "thruster", obj, None if pitch is None else float(pitch), diameter=obj.diameter,
                      rho=obj.rho, metadata=dict(obj.metadata))  # fmt: skip
    if isinstance(obj, jdata.OpenWaterTable | jdata.Samples):
        pitch = obj.metadata.get("pitch_ratio")
        kind = "open_water" if isinstance(obj, jdata.OpenWaterTable) else "samples"
        return Source(name, kind, obj, None if pitch is None else float(pitch), metadata=dict(obj.metadata))
    raise ValueError(f"cannot use a {name} as a source; give one of: {GRAMMAR}")
