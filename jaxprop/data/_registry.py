"""The bundled four-quadrant sets and the catalogue of fittable bundled sources."""

from __future__ import annotations

import dataclasses
import difflib
import functools
import hashlib
import math
import re
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._core import JsonCodec, bundled_files, bundled_json, bundled_path, pitch_angle_from_ratio
from ..models import FourierModel
from ._common import FOURIER_COLUMNS, DataDefectWarning, _harmonic_ratio, _outlier_text
from ._files import _read_bytes
from ._open_water_polynomial import KaNozzlePolynomial

# ---------------------------------------------------------------------------------------------------------------
# Bundled four-quadrant sets
# ---------------------------------------------------------------------------------------------------------------


def _index() -> dict[str, str]:
    return {f.removesuffix(".json"): f for f in bundled_files("fourquadrant")}


def names(include_variants: bool = False) -> list[str]:
    """Names of the bundled four-quadrant data sets, sorted (e.g. `b4-70-pd1.4`). With `include_variants=True`,
    every name of `catalogue()` in its order: the sets, their `NAME:corrected` variants and `ka4-70-19a-pd1.4`."""
    if include_variants:
        return [e.name for e in catalogue()]
    return sorted(_index())


def _resolve(name: str) -> str:
    key = name.strip().lower()
    if key not in _index():
        close = difflib.get_close_matches(key, names(), n=4, cutoff=0.6)
        hint = f"; close matches: {', '.join(close)}" if close else ""
        raise KeyError(f"unknown data set {name!r}{hint} (known: {', '.join(names())})")
    return key


def _read_bundled(key: str) -> dict[str, Any]:
    return bundled_json("fourquadrant", _index()[key])


def info(name: str) -> dict[str, Any]:
    """Metadata of a bundled four-quadrant set: series, blades, area ratio, P/D, nozzle, harmonics, publication,
    the table scaling that was undone, known defects, and the pitch angle that P/D implies by the seed paper's
    eq. 6 (`pitch_angle`, radians; `pitch_angle_deg`)."""
    doc = _read_bundled(_resolve(name))
    meta = {k: v for k, v in doc.items() if k not in FOURIER_COLUMNS}
    phi = float(pitch_angle_from_ratio(doc["pitch_ratio"]))
    meta["pitch_angle"] = phi
    meta["pitch_angle_deg"] = float(np.rad2deg(phi))
    meta["checksum"] = checksum_of_columns([doc[c] for c in FOURIER_COLUMNS])
    return meta


_COEFFICIENT = re.compile(r"(?P<column>[AB]_[TQ])\[(?P<k>[0-9]+)\]")


def _columns(doc: dict[str, Any]) -> dict[str, np.ndarray]:
    return {c: np.array(doc[c], dtype=float) for c in FOURIER_COLUMNS[1:]}


def defect_description(name: str, defect: dict[str, Any]) -> str:
    """The one wording of a bundled set's known defect, used by `load`'s warning, `jaxprop data show` and (for the
    size of an outlying harmonic) `validate`: a harmonic's size relative to the harmonics around it is measured
    here exactly as `validate` measures it, followed by the documented consequences."""
    text = str(defect.get("description", ""))
    match = _COEFFICIENT.fullmatch(str(defect.get("coefficient", "")))
    if not match:
        return text
    columns = _columns(_read_bundled(_resolve(name)))
    ratio, typical = _harmonic_ratio(columns, match["column"], int(match["k"]))
    measured = _outlier_text(
        defect["coefficient"], float(abs(columns[match["column"]][int(match["k"])])), ratio, typical
    )
    # The bundled text may state its own size ratio (against the nearest harmonics only); the measured ratio replaces
    # it so that every message gives the same number.
    label = re.escape(defect["coefficient"])
    rest = re.sub(rf"^{label} = \S+ is about [0-9.]+ times [^,;]*? and ", "", text)
    return f"{measured}; it {rest}" if rest != text else f"{measured}. {text}"


def load(name: str, corrected: bool = False) -> FourierModel:
    """The bundled four-quadrant set `name` as a `FourierModel` (plain coefficients, right-handed).

    Published values are kept: a set with a known defect warns (`DataDefectWarning`) and names it. With
    `corrected=True` the defects that have a documented correction (B4-100 P/D 1.0: `B_T[29]` set to 0) are
    applied; asking for a correction where none exists raises a ValueError.
    """
    key = _resolve(name)
    doc = _read_bundled(key)
    columns = _columns(doc)
    defects = doc.get("defects", [])
    fixable = [d for d in defects if "corrected" in d]
    if corrected:
        if not fixable:
            raise ValueError(f"data set {key!r} has no documented correction (known defects: {len(defects)})")
        for d in fixable:
            column, index = d["coefficient"].rstrip("]").split("[")
            columns[column][int(index)] = d["corrected"]
    else:
        for d in defects:
            extra = (
                f" Load with corrected=True ({key}:corrected) for the corrected variant." if "corrected" in d else ""
            )
            warnings.warn(
                f"{key}: known defect in {d['coefficient']}: {defect_description(key, d)}{extra}",
                DataDefectWarning,
                stacklevel=2,
            )
    return FourierModel(columns["A_T"], columns["B_T"], columns["A_Q"], columns["B_Q"])


def example_path(filename: str) -> Path:
    """Path of an example file in data/examples/ (e.g. `fourier_b4-70-pd1.0_published.csv`)."""
    path = bundled_path("examples", filename)
    if not path.is_file():
        raise FileNotFoundError(f"no bundled example {filename!r}")
    return Path(str(path))


def checksum_of_columns(columns: list[list[float]]) -> str:
    """SHA-256 of the numbers of a data set (columns in order, repr of each float): the identity of the data."""
    text = ";".join(",".join(repr(float(x)) for x in col) for col in columns)
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()


def checksum(path: str | Path) -> str:
    """SHA-256 of a data file's bytes, as `sha256:<hex>` (the file is read as the readers read it: a regular file of
    at most `MAX_FILE_BYTES`)."""
    return "sha256:" + hashlib.sha256(_read_bytes(Path(path))).hexdigest()


# ---------------------------------------------------------------------------------------------------------------
# The catalogue of fittable bundled sources
# ---------------------------------------------------------------------------------------------------------------

#: The Ka 4-70 / nozzle 19A polynomial listed in the catalogue (the nearest bundled data to the seed paper's ducted
#: thruster; `KaNozzlePolynomial` takes any P/D in 0.6..1.4).
KA_NOZZLE_PITCH_RATIO = 1.4


@dataclasses.dataclass(frozen=True)
class CatalogueEntry(JsonCodec):
    """One fittable bundled source.

    - `name`: what a command takes: `b4-70-pd1.4`, `b4-100-pd1.0:corrected`, `ka4-70-19a-pd1.4`.
    - `kind`: "fourier" (a four-quadrant Fourier series: a model, all quadrants) or "polynomial" (an open-water
      regression polynomial: first quadrant, 0 <= J <= zero thrust).
    - `base`: the bundled file it comes from (the set's name, or `ka4-70-19a-1970`).
    - `title`; `blades`, `area_ratio` (A_E/A_0), `pitch_ratio` (P/D); `nozzle` (None or "19A").
    - `corrected`: documented corrections applied, `corrections`: their coefficients (e.g. `("B_T[29]",)`).
    - `defects`: coefficients with known defects still present (the published values).
    """

    name: str
    kind: Literal["fourier", "polynomial"]
    base: str
    title: str
    blades: int
    area_ratio: float
    pitch_ratio: float
    nozzle: str | None = None
    corrected: bool = False
    corrections: tuple[str, ...] = ()
    defects: tuple[str, ...] = ()

    def load(self) -> FourierModel | KaNozzlePolynomial:
        """The source's object. A set with defects still present warns (`DataDefectWarning`) as `load` does."""
        if self.kind == "polynomial":
            return KaNozzlePolynomial(self.pitch_ratio)
        if self.corrected:
            return load(self.base, corrected=True)
        with warnings.catch_warnings():
            # Re-issued below, so that the warning points at the caller of `entry(...).load()`.
            warnings.simplefilter("ignore", DataDefectWarning)
            model = load(self.base)
        for d in info(self.base)["defects"]:
            warnings.warn(
                f"{self.base}: known defect in {d['coefficient']}: {defect_description(self.base, d)}",
                DataDefectWarning,
                stacklevel=2,
            )
        return model

    def info(self) -> dict[str, Any]:
        """Metadata: those of `info(base)` for a set (plus `corrected`, `corrections`), the publication, validity
        and checksum of the coefficients for the polynomial."""
        if self.kind == "fourier":
            meta = info(self.base)
            if self.corrected:
                meta["corrected"] = True
                meta["corrections"] = list(self.corrections)
                meta["defects"] = [d for d in meta["defects"] if d["coefficient"] not in self.corrections]
            return meta
        doc = bundled_json("openwater", f"{self.base}.json")
        poly = KaNozzlePolynomial(self.pitch_ratio)
        phi = float(pitch_angle_from_ratio(self.pitch_ratio))
        return {
            "title": f"{doc['title']}, P/D {self.pitch_ratio:g}",
            "series": "Kaplan Ka 4-70, nozzle 19A",
            "blades": self.blades,
            "area_ratio": self.area_ratio,
            "pitch_ratio": self.pitch_ratio,
            "pitch_angle": phi,
            "pitch_angle_deg": float(np.rad2deg(phi)),
            "nozzle": self.nozzle,
            "publication": doc["publication"],
            "validity": doc["validity"],
            "defects": [],
            "checksum": checksum_of_columns([list(poly.kt_poly), list(poly.kq_poly)]),
        }


def catalogue() -> list[CatalogueEntry]:
    """Every fittable bundled source: each four-quadrant set (sorted by name), right after it its
    `NAME:corrected` variant where it has a documented correction, then `ka4-70-19a-pd1.4`."""
    entries = []
    for key in names():
        meta = info(key)
        defects = tuple(d["coefficient"] for d in meta["defects"])
        fixable = tuple(d["coefficient"] for d in meta["defects"] if "corrected" in d)
        make = functools.partial(
            CatalogueEntry,
            kind="fourier",
            base=key,
            title=meta["title"],
            blades=int(meta["blades"]),
            area_ratio=float(meta["area_ratio"]),
            pitch_ratio=float(meta["pitch_ratio"]),
            nozzle=meta["nozzle"],
        )
        entries.append(make(key, defects=defects))
        if fixable:
            left = tuple(d for d in defects if d not in fixable)
            entries.append(make(f"{key}:corrected", corrected=True, corrections=fixable, defects=left))
    doc = bundled_json("openwater", "ka4-70-19a-1970.json")
    entries.append(
        CatalogueEntry(
            f"ka4-70-19a-pd{KA_NOZZLE_PITCH_RATIO:g}",
            "polynomial",
            "ka4-70-19a-1970",
            f"{doc['title']}, P/D {KA_NOZZLE_PITCH_RATIO:g}",
            4,
            0.70,
            KA_NOZZLE_PITCH_RATIO,
            "19A",
        )
    )
    return entries


def entry(name: str) -> CatalogueEntry:
    """The catalogue entry called `name` (case and surrounding blanks ignored); a KeyError lists close matches."""
    key = name.strip().lower()
    entries = {e.name: e for e in catalogue()}
    if key not in entries:
        close = difflib.get_close_matches(key, list(entries), n=4, cutoff=0.6)
        hint = f"; close matches: {', '.join(close)}" if close else ""
        raise KeyError(f"unknown bundled source {name!r}{hint} (see 'jaxprop data list')")
    return entries[key]


def nearest_reference(
    blades: int | None = None, area_ratio: float | None = None, pitch_ratio: float | None = None
) -> str:
    """The bundled four-quadrant set nearest to a propeller's geometry: the smallest distance in
    `(|dZ| / 2, |d(A_E/A_0)| / 0.3, |d(P/D)| / 0.4)` over the given quantities (each weighted by its spread over the
    Wageningen sets; None ignores a quantity). With nothing given: `b4-70-pd1.0`, the series' central member.
    A name for `jaxprop.resolve` (the corrected variant where a set has one)."""
    entries = [e for e in catalogue() if e.kind == "fourier"]
    corrected = {e.base for e in entries if e.corrected}
    entries = [e for e in entries if e.corrected or e.base not in corrected]
    given = {"blades": (blades, 2.0), "area_ratio": (area_ratio, 0.3), "pitch_ratio": (pitch_ratio, 0.4)}
    for name, (value, _) in given.items():
        if value is not None and (isinstance(value, bool) or not math.isfinite(value) or value <= 0):
            raise ValueError(f"nearest_reference: {name} must be a finite positive number, got {value!r}")
    if all(v is None for v, _ in given.values()):
        return "b4-70-pd1.0"

    def distance(e) -> float:
        return math.fsum(((getattr(e, k) - v) / s) ** 2 for k, (v, s) in given.items() if v is not None)

    return min(entries, key=lambda e: (distance(e), e.name)).name
