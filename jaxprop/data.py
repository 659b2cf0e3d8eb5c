"""Bundled published propeller data, user data files, and their validation.

Bundled four-quadrant sets (the 13 Wageningen B-series Fourier series of Roddy, Hess & Faller 2006, from the MARIN
tests of van Lammeren et al. 1969) have readable names `b<Z>-<100 A_E/A_0>-pd<P/D>`, e.g. `b4-70-pd1.4`.
`catalogue()` lists every fittable bundled source: those sets, `NAME:corrected` where a set has a documented
correction, and the Ka 4-70 / nozzle 19A polynomial at P/D 1.4 (`ka4-70-19a-pd1.4`).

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

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import os
import re
import stat
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ._conventions import BLADE_SPEED_FACTOR, rotation_sign
from ._numerics import zero_crossings
from ._resources import bundled_files, bundled_json, bundled_path
from .coefficients import FourierModel
from .kinematics import angle_from_advance_ratio, pitch_angle_from_ratio
from .open_water import (
    BSeriesPolynomial,
    KaNozzlePolynomial,
    OpenWaterFacts,
    OpenWaterRangeError,
    coefficient_scale,
    open_water,
    table_facts,
)

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_HARMONIC",
    "METADATA_LIMITS",
    "CatalogueEntry",
    "DataDefectWarning",
    "DataFileError",
    "Finding",
    "OpenWaterTable",
    "Samples",
    "ThrusterData",
    "catalogue",
    "checksum",
    "checksum_of_columns",
    "defect_description",
    "entry",
    "example_path",
    "file_kind",
    "file_metadata",
    "info",
    "load",
    "names",
    "read",
    "read_fourier_csv",
    "read_open_water_csv",
    "read_samples_csv",
    "read_thruster_csv",
    "validate",
]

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
class CatalogueEntry:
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

    def to_json(self) -> dict[str, Any]:
        """The entry as a JSON-ready dict."""
        out = dataclasses.asdict(self)
        out["corrections"], out["defects"] = list(self.corrections), list(self.defects)
        return out


def catalogue() -> list[CatalogueEntry]:
    """Every fittable bundled source: each four-quadrant set (sorted by name), right after it its
    `NAME:corrected` variant where it has a documented correction, then `ka4-70-19a-pd1.4`."""
    entries = []
    for key in names():
        meta = info(key)
        defects = tuple(d["coefficient"] for d in meta["defects"])
        fixable = tuple(d["coefficient"] for d in meta["defects"] if "corrected" in d)
        common = dict(
            kind="fourier",
            base=key,
            title=meta["title"],
            blades=int(meta["blades"]),
            area_ratio=float(meta["area_ratio"]),
            pitch_ratio=float(meta["pitch_ratio"]),
            nozzle=meta["nozzle"],
        )
        entries.append(CatalogueEntry(key, defects=defects, **common))
        if fixable:
            left = tuple(d for d in defects if d not in fixable)
            entries.append(
                CatalogueEntry(f"{key}:corrected", corrected=True, corrections=fixable, defects=left, **common)
            )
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


# ---------------------------------------------------------------------------------------------------------------
# Data sets read from files
# ---------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Samples:
    """Four-quadrant samples: advance angle `beta` (radians) with `c_t` and `c_q` (either may be None if not
    measured), plus free-form metadata (`source`, `pitch_ratio`, ...)."""

    beta: np.ndarray
    c_t: np.ndarray | None
    c_q: np.ndarray | None
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def facts(self) -> OpenWaterFacts:
        """`OpenWaterFacts` of the first-quadrant samples (0 <= beta < 90 deg modulo 360) as an open-water table
        (`jaxprop.open_water.table_facts`); all NaN if there are none."""
        beta = np.mod(self.beta, 2 * np.pi)
        q1 = beta < 0.5 * np.pi
        if not np.any(q1):
            return OpenWaterFacts(*([float("nan")] * 8))
        J = np.asarray(BLADE_SPEED_FACTOR * np.tan(beta[q1]))
        scale = np.asarray(coefficient_scale(J))
        k_t = None if self.c_t is None else self.c_t[q1] * scale
        k_q = None if self.c_q is None else self.c_q[q1] * scale
        # Measurements repeat advance angles (a bollard test has many rows at beta = 0): their mean stands for them.
        J, index = np.unique(J, return_inverse=True)
        counts = np.bincount(index)

        def mean(k):
            return None if k is None else np.bincount(index, weights=k) / counts

        return table_facts(J, mean(k_t), mean(k_q))


@dataclasses.dataclass(frozen=True)
class OpenWaterTable:
    """A first-quadrant open-water table: advance ratio `J` >= 0 (each value once) with `k_t`, `k_q`."""

    J: np.ndarray
    k_t: np.ndarray
    k_q: np.ndarray
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def samples(self) -> Samples:
        """The table as four-quadrant samples: `beta = atan(J / 0.7 pi)`, `C = K / ((pi/8)(J^2 + 0.49 pi^2))`."""
        scale = np.asarray(coefficient_scale(self.J))
        beta = np.asarray(angle_from_advance_ratio(self.J))
        return Samples(beta, self.k_t / scale, self.k_q / scale, dict(self.metadata))

    def facts(self) -> OpenWaterFacts:
        """`OpenWaterFacts` of the table, by interpolation between its rows (`jaxprop.open_water.table_facts`):
        NaN where the table has no J = 0 row or ends before a zero or the peak of eta_0."""
        return table_facts(self.J, self.k_t, self.k_q)


@dataclasses.dataclass(frozen=True)
class ThrusterData:
    """Measured thruster data: shaft speed `n` (rev/s), advance speed `v_a` (m/s), thrust `thrust` (N), torque
    `torque` (N m, or None if not measured), for a propeller of `diameter` (m) in water of density `rho` (kg/m^3),
    right-handed unless `handedness` says otherwise."""

    n: np.ndarray
    v_a: np.ndarray
    thrust: np.ndarray
    torque: np.ndarray | None
    diameter: float
    rho: float
    handedness: Literal["right", "left"] = "right"
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def samples(self) -> Samples:
        """Four-quadrant samples: `C_T = T / (0.5 rho r^2 A)`, `C_Q = s Q / (0.5 rho r^2 A D)` at
        `beta = atan2(v_a, s v_p)`, s = +1 right-handed, -1 left-handed (docs/conventions.md). Rows with
        n = v_a = 0 carry no information and are dropped."""
        sign = rotation_sign(self.handedness)
        x = sign * BLADE_SPEED_FACTOR * self.n * self.diameter
        r2 = x**2 + self.v_a**2
        keep = r2 > 0
        dyn = 0.5 * self.rho * r2[keep] * np.pi * self.diameter**2 / 4
        c_q = None if self.torque is None else sign * self.torque[keep] / (dyn * self.diameter)
        return Samples(np.arctan2(self.v_a[keep], x[keep]), self.thrust[keep] / dyn, c_q, dict(self.metadata))


# ---------------------------------------------------------------------------------------------------------------
# CSV reading with errors that name the file, the line and the column
# ---------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass
class _Table:
    path: Path
    header: list[str]
    header_line: int
    rows: list[tuple[int, list[str]]]  # (line number, cells)
    metadata: dict[str, str]
    metadata_lines: dict[str, int]
    checksum: str


def _read_bytes(path: Path) -> bytes:
    """The bytes of a regular file of at most MAX_FILE_BYTES, checked on the opened descriptor (no race between the
    check and the read). O_NONBLOCK: opening a FIFO must not wait for a writer; it is then refused as not regular."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise DataFileError(path, "no such file") from None
    except IsADirectoryError:
        raise DataFileError(path, "is a directory, not a data file") from None
    except OSError as error:
        raise DataFileError(path, f"cannot be read ({error.strerror})") from None
    limit = f"more than the {MAX_FILE_BYTES // 2**20} MiB jaxprop reads (jaxprop.data.MAX_FILE_BYTES)"
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise DataFileError(path, "is a directory, not a data file")
        if not stat.S_ISREG(info.st_mode):
            raise DataFileError(path, "not a regular file (a device, pipe or socket); give a CSV file")
        if info.st_size > MAX_FILE_BYTES:
            raise DataFileError(path, f"the file has {info.st_size} bytes, {limit}")
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as error:
        raise DataFileError(path, f"cannot be read ({error.strerror})") from None
    finally:
        os.close(fd)
    if len(data) > MAX_FILE_BYTES:  # it grew while being read
        raise DataFileError(path, f"the file has {limit}")
    return data


_SEPARATORS = ((";", "';'"), ("\t", "tabs"), ("|", "'|'"))
_FORMAT = "jaxprop reads ',' separated CSV with '.' decimals"


def _separator_error(path: Path, line: int, text: str) -> None:
    """Refuse a line whose fields are separated by something else than ',' (no column name or number holds it)."""
    for sep, label in _SEPARATORS:
        if sep in text:
            raise DataFileError(path, f"fields are separated by {label} — {_FORMAT}", line)


def _read_table(path: str | Path) -> _Table:
    path = Path(path)
    data = _read_bytes(path)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise DataFileError(path, "not a text (UTF-8) file") from None
    header: list[str] | None = None
    header_line = 0
    rows: list[tuple[int, list[str]]] = []
    metadata: dict[str, str] = {}
    metadata_lines: dict[str, int] = {}
    # Lines end at \n, \r\n or \r only (str.splitlines also splits at form feeds and Unicode separators, which would
    # make the line numbers disagree with an editor's).
    for number, raw in enumerate(re.split(r"\r\n|\r|\n", text), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            # `# key: value` before the header is metadata when key is one word (diameter, rho, pitch_ratio, ...).
            body = line.lstrip("#").strip()
            key, sep, value = body.partition(":")
            key = key.strip().lower()
            if header is None and sep and key.isidentifier():
                if key in metadata:
                    raise DataFileError(
                        path, f"metadata {key!r} is given twice (first on line {metadata_lines[key]})", number
                    )
                metadata[key] = value.strip()
                metadata_lines[key] = number
            continue
        _separator_error(path, number, line)
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header, header_line = cells, number
            if "," not in line and len(line.split()) > 1:
                raise DataFileError(path, f"fields are separated by spaces — {_FORMAT}", number)
            if "" in header:
                raise DataFileError(path, f"empty column name in the header ({line!r})", number)
            if len(set(header)) != len(header):
                dup = next(c for c in header if header.count(c) > 1)
                raise DataFileError(path, "column appears twice in the header", header_line, dup)
            continue
        if len(cells) != len(header):
            hint = f"; decimal commas? {_FORMAT}" if len(cells) > len(header) else ""
            raise DataFileError(
                path, f"expected {len(header)} cells ({', '.join(header)}), found {len(cells)}{hint}", number
            )
        rows.append((number, cells))
    if header is None:
        raise DataFileError(path, "empty file: no header and no data")
    if not rows:
        raise DataFileError(path, "no data rows after the header", header_line)
    digest = "sha256:" + hashlib.sha256(data).hexdigest()
    return _Table(path, header, header_line, rows, metadata, metadata_lines, digest)


def _normal(column: str) -> str:
    return column.lower().replace("_", "").replace("-", "").replace(" ", "")


def _close_column(column: str, known: list[str]) -> str | None:
    """The known column that `column` most likely means (case, '_' and '-' ignored), or None."""
    normal = {_normal(k): k for k in known}
    if _normal(column) in normal:
        return normal[_normal(column)]
    close = difflib.get_close_matches(_normal(column), list(normal), n=1, cutoff=0.6)
    return normal[close[0]] if close else None


def _require_columns(table: _Table, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> None:
    known = list(required + optional)
    for column in table.header:
        if column not in known:
            close = _close_column(column, known)
            hint = f"; did you mean {close!r}?" if close else ""
            raise DataFileError(
                table.path,
                f"unknown column {column!r}{hint} (the header must list {', '.join(required)}"
                f"{' and may list ' + ', '.join(optional) if optional else ''})",
                table.header_line,
                column,
            )
    for column in required:
        if column not in table.header:
            raise DataFileError(
                table.path, f"missing column; the header must list {', '.join(required)}", table.header_line, column
            )


_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NONFINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.IGNORECASE)


def _parse_number(text: str) -> tuple[float | None, str]:
    """`(value, "")` for an ASCII decimal number (`-1.5`, `.5`, `2e-3`); `(None, reason)` otherwise. Python's
    float() alone would also take `1_000`, digits of other scripts and surrounding Unicode blanks."""
    if text == "":
        return None, "empty cell"
    if _NONFINITE.fullmatch(text):
        return None, f"value must be finite, got {text!r}"
    if not _NUMBER.fullmatch(text):
        if "_" in text:
            return None, f"not a number: {text!r} ('_' digit separators are not allowed)"
        if not text.isascii():
            return None, f"not a number: {text!r} (only ASCII digits 0-9, '.', 'e' and signs are numbers here)"
        return None, f"not a number: {text!r}"
    value = float(text)
    if not np.isfinite(value):
        return None, f"value must be finite, got {text!r} (beyond the float range)"
    return value, ""


def _column(table: _Table, column: str) -> np.ndarray:
    index = table.header.index(column)
    values = np.empty(len(table.rows))
    for i, (number, cells) in enumerate(table.rows):
        value, reason = _parse_number(cells[index])
        if value is None:
            raise DataFileError(table.path, reason, number, column)
        values[i] = value
    return values


def _metadata_float(table: _Table, key: str, required: bool = True) -> float | None:
    """A numeric metadata value, checked: an ASCII number, finite, within METADATA_LIMITS[key] if listed there."""
    if key not in table.metadata:
        if required:
            raise DataFileError(table.path, f"missing metadata line '# {key}: <value>' before the header")
        return None
    text, line = table.metadata[key], table.metadata_lines[key]
    value, reason = _parse_number(text)
    if value is None:
        raise DataFileError(table.path, f"metadata {key!r}: {reason}", line)
    if key in METADATA_LIMITS:
        low, high, unit = METADATA_LIMITS[key]
        if not low <= value <= high:
            raise DataFileError(
                table.path,
                f"metadata {key!r} must lie in {low:g}..{high:g} {unit} (a plausible value; "
                f"jaxprop.data.METADATA_LIMITS), got {text}",
                line,
            )
        if key == "blades" and value != int(value):
            raise DataFileError(table.path, f"metadata 'blades' must be a whole number, got {text}", line)
    elif value <= 0:
        raise DataFileError(table.path, f"metadata {key!r} must be finite and > 0, got {text}", line)
    return value


def _file_metadata(table: _Table) -> dict[str, Any]:
    meta: dict[str, Any] = dict(table.metadata)
    meta["path"] = str(table.path)
    meta["checksum"] = table.checksum
    for key in METADATA_LIMITS:
        value = _metadata_float(table, key, required=False)
        if value is not None:
            meta[key] = int(value) if key == "blades" else value
    if "handedness" in meta and meta["handedness"] not in ("right", "left"):
        raise DataFileError(
            table.path,
            f"metadata 'handedness' must be right or left, got {meta['handedness']!r}",
            table.metadata_lines["handedness"],
        )
    return meta


def file_metadata(path: str | Path) -> dict[str, Any]:
    """The metadata of a data file: its `# key: value` lines (strings), the values of METADATA_LIMITS checked and
    converted to numbers, plus `path` and `checksum`."""
    return _file_metadata(_read_table(path))


def _fourier(table: _Table, scaling: Literal["plain", "published"]) -> FourierModel:
    path = table.path
    _require_columns(table, FOURIER_COLUMNS)
    _file_metadata(table)  # checked even though a model carries none
    k = _column(table, "k")
    lines = [number for number, _ in table.rows]
    bad = np.flatnonzero((k != np.round(k)) | (k < 0))
    if bad.size:
        raise DataFileError(path, f"harmonic number must be a whole number >= 0, got {k[bad[0]]:g}", lines[bad[0]], "k")
    # Before any array is sized by k: one row `k = 1e9` must not allocate gigabytes.
    big = np.flatnonzero(k > MAX_HARMONIC)
    if big.size:
        raise DataFileError(
            path,
            f"harmonic k = {k[big[0]]:.0f} exceeds the maximum k = {MAX_HARMONIC} (jaxprop.data.MAX_HARMONIC)",
            lines[big[0]],
            "k",
        )
    seen: dict[int, int] = {}
    for value, number in zip(k.astype(int), lines, strict=True):
        if value in seen:
            raise DataFileError(path, f"harmonic k = {value} appears twice (first on line {seen[value]})", number, "k")
        seen[value] = number
    missing = sorted(set(range(int(k.max()) + 1)) - set(seen))
    if missing:
        shown = ", ".join(map(str, missing[:10])) + (f", ... ({len(missing)} in all)" if len(missing) > 10 else "")
        raise DataFileError(path, f"missing harmonics k = {shown} (need every k = 0..K)", None, "k")
    order = np.argsort(k)
    cols = {c: _column(table, c)[order] for c in FOURIER_COLUMNS[1:]}
    if scaling == "published":
        cols = {
            "A_T": cols["A_T"] / 100,
            "B_T": cols["B_T"] / 100,
            "A_Q": cols["A_Q"] / -1000,
            "B_Q": cols["B_Q"] / -1000,
        }
    return FourierModel(cols["A_T"], cols["B_T"], cols["A_Q"], cols["B_Q"])


def _check_scaling(scaling: str) -> None:
    if scaling not in ("plain", "published"):
        raise ValueError(f"scaling must be 'plain' or 'published', got {scaling!r}")


def read_fourier_csv(path: str | Path, scaling: Literal["plain", "published"] = "plain") -> FourierModel:
    """A Fourier-coefficient file (columns `k, A_T, B_T, A_Q, B_Q`, one row per harmonic k = 0..K, K <=
    `MAX_HARMONIC`) as a `FourierModel`.

    `scaling="plain"`: the columns are the coefficients of C_T and C_Q (C_Q > 0 in ahead running).
    `scaling="published"`: the columns are those of the published Wageningen tables, `100 C_T*` and `-1000 C_Q*`;
    they are divided by 100 and by -1000.
    """
    _check_scaling(scaling)
    return _fourier(_read_table(path), scaling)


def _samples(table: _Table) -> Samples:
    path = table.path
    _require_columns(table, ("beta_deg", "C_T", "C_Q"))
    beta = _column(table, "beta_deg")
    outside = np.flatnonzero(np.abs(beta) > 360)
    if outside.size:
        number = table.rows[int(outside[0])][0]
        raise DataFileError(
            path, f"angle {beta[outside[0]]:g} deg lies outside any period [-360, 360]", number, "beta_deg"
        )
    wrapped = np.round(np.mod(beta, 360.0), 9)
    _, first, counts = np.unique(wrapped, return_index=True, return_counts=True)
    if np.any(counts > 1):
        dup = int(np.flatnonzero(counts > 1)[0])
        angle = wrapped[first[dup]]
        rows = [table.rows[i][0] for i in np.flatnonzero(wrapped == angle)]
        raise DataFileError(
            path, f"angle {angle:g} deg appears twice (lines {rows[0]} and {rows[1]}, modulo 360)", rows[1], "beta_deg"
        )
    return Samples(np.deg2rad(beta), _column(table, "C_T"), _column(table, "C_Q"), _file_metadata(table))


def read_samples_csv(path: str | Path) -> Samples:
    """Tabulated four-quadrant samples (columns `beta_deg, C_T, C_Q`; beta in degrees, within [-360, 360])."""
    return _samples(_read_table(path))


def _open_water_table(table: _Table) -> OpenWaterTable:
    path = table.path
    _require_columns(table, ("J", "K_T", "K_Q"))
    J = _column(table, "J")
    if np.any(J < 0):
        bad = int(np.flatnonzero(J < 0)[0])
        raise DataFileError(
            path, f"advance ratio must be >= 0 (first quadrant), got {J[bad]:g}", table.rows[bad][0], "J"
        )
    _, first, counts = np.unique(J, return_index=True, return_counts=True)
    if np.any(counts > 1):
        value = J[first[np.flatnonzero(counts > 1)[0]]]
        rows = [table.rows[i][0] for i in np.flatnonzero(J == value)]
        raise DataFileError(path, f"J = {value:g} appears twice (lines {rows[0]} and {rows[1]})", rows[1], "J")
    return OpenWaterTable(J, _column(table, "K_T"), _column(table, "K_Q"), _file_metadata(table))


def read_open_water_csv(path: str | Path) -> OpenWaterTable:
    """An open-water table (columns `J, K_T, K_Q`, J >= 0, each J once)."""
    return _open_water_table(_read_table(path))


def _thruster(table: _Table) -> ThrusterData:
    _require_columns(table, ("n", "v_a", "T"), ("Q",))
    diameter = _metadata_float(table, "diameter")
    rho = _metadata_float(table, "rho")
    meta = _file_metadata(table)
    torque = _column(table, "Q") if "Q" in table.header else None
    handedness = meta.get("handedness", "right")
    return ThrusterData(
        _column(table, "n"), _column(table, "v_a"), _column(table, "T"), torque, diameter, rho, handedness, meta
    )


def read_thruster_csv(path: str | Path) -> ThrusterData:
    """Measured thruster data (columns `n` in rev/s, `v_a` in m/s, `T` in N, optional `Q` in N m), with metadata
    lines `# diameter: <m>` and `# rho: <kg/m^3>` (within METADATA_LIMITS; optionally `# handedness: left`)."""
    return _thruster(_read_table(path))


_KINDS = {
    "fourier": (FOURIER_COLUMNS, lambda table, scaling: _fourier(table, scaling)),
    "samples": (("beta_deg", "C_T", "C_Q"), lambda table, scaling: _samples(table)),
    "open_water": (("J", "K_T", "K_Q"), lambda table, scaling: _open_water_table(table)),
    "thruster": (("n", "v_a", "T"), lambda table, scaling: _thruster(table)),
}


def _kind(table: _Table) -> str:
    header = set(table.header)
    for kind, (columns, _) in _KINDS.items():
        if set(columns) <= header:
            return kind
    # A near miss (`kt` for `K_T`): the kind whose every column the header names closely; its reader then says
    # which column to rename.
    for kind, (columns, _) in _KINDS.items():
        if all(c in header or any(_close_column(h, [c]) for h in table.header) for c in columns):
            return kind
    # A missing column (`k, A_T, B_T, A_Q`): the one kind with most of its columns present, at least two.
    present = {kind: len(set(columns) & header) for kind, (columns, _) in _KINDS.items()}
    best = max(present.values())
    if best >= 2 and list(present.values()).count(best) == 1:
        return max(present, key=present.get)
    expected = "; ".join(", ".join(c) for c, _ in _KINDS.values())
    raise DataFileError(
        table.path,
        f"columns {', '.join(table.header)} match no known kind (expected one of: {expected})",
        table.header_line,
    )


def file_kind(path: str | Path) -> str:
    """The kind of a data file ("fourier", "samples", "open_water", "thruster"), from its header."""
    return _kind(_read_table(path))


def read(path: str | Path, scaling: Literal["plain", "published"] = "plain"):
    """Any data file, by its header: a `FourierModel`, `Samples`, `OpenWaterTable` or `ThrusterData`. `scaling`
    applies to Fourier files (see `read_fourier_csv`)."""
    _check_scaling(scaling)
    table = _read_table(path)
    return _KINDS[_kind(table)][1](table, scaling)


# ---------------------------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Finding:
    """One problem found in a data set: `where` names the coefficient or range (e.g. `B_T[29]`,
    `C_T over 0..90 deg`), `message` says what is wrong, `value` and `limit` quantify it."""

    check: str
    where: str
    message: str
    value: float
    limit: float

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


#: Tolerances of `validate`, with the numbers they were set against (docs/provenance.md, "Cross-check against the
#: B-series polynomial").
OUTLIER_MIN_HARMONIC = 10
OUTLIER_RATIO = 10.0  # B4-100's B_T[29]: 15x the harmonics around it; every other bundled set: at most 6.8x
# The comparison runs over 0 <= J <= 0.95 J0 of the polynomial, as the cross-check table of docs/provenance.md.
POLYNOMIAL_DKT = 0.05  # max |dK_T| of the clean sets: 0.039; B4-100: 0.080
POLYNOMIAL_D10KQ = 0.05  # max |d10K_Q| of the clean sets: 0.036 (P/D 0.6: 0.048); B4-40: 0.062
POLYNOMIAL_DJ0 = 0.05  # |dJ(K_T=0)| of the clean sets: <= 0.032; B4-40: 0.075, B4-100: 0.124
POLYNOMIAL_KQ0_REL = 0.10  # relative d10K_Q(0) of the clean sets: <= 3.8 %; P/D 0.6: 17 %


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


def _outliers(model: FourierModel) -> list[Finding]:
    """High harmonics (k >= 10) far above the typical size of the harmonics around them (`_harmonic_ratio`).

    A published series decays with k; a transcription error shows as one coefficient far above the others of
    similar order.
    """
    columns = {
        "A_T": np.asarray(model.a_t),
        "B_T": np.asarray(model.b_t),
        "A_Q": np.asarray(model.a_q),
        "B_Q": np.asarray(model.b_q),
    }
    findings = []
    for quantity in ("T", "Q"):
        for label in (f"A_{quantity}", f"B_{quantity}"):
            for k in range(OUTLIER_MIN_HARMONIC, columns[label].size):
                ratio, typical = _harmonic_ratio(columns, label, k)
                if ratio > OUTLIER_RATIO:
                    value = float(abs(columns[label][k]))
                    text = _outlier_text(f"{label}[{k}]", value, ratio, typical)
                    findings.append(Finding("harmonic_outlier", f"{label}[{k}]", text, ratio, OUTLIER_RATIO))
    return findings


def _first_quadrant(model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    beta = np.linspace(0.0, 0.5 * np.pi, 9001)
    c_t, c_q = (np.asarray(x) for x in model.coefficients(beta))
    return beta, c_t, c_q


def validate(model: FourierModel | str, metadata: dict[str, Any] | None = None) -> list[Finding]:
    """Check a four-quadrant Fourier model for the defects seen in published data; returns the findings (empty if
    clean). `model` is a `FourierModel` or a bundled name (then its metadata is used).

    Checks: a harmonic far out of line with its neighbours (e.g. `B_T[29]` of B4-100 P/D 1.0); no or several
    zero-thrust crossings in the first quadrant (0..90 deg); C_Q <= 0 in normal ahead running (before zero thrust);
    for B-series sets (metadata `series` "Wageningen B" with `blades`, `area_ratio`, `pitch_ratio`), disagreement of
    the first-quadrant curves with the B-series polynomial over 0 <= J <= 0.95 J0 beyond the tolerances above.
    """
    if isinstance(model, str):
        key = _resolve(model)
        metadata = info(key) if metadata is None else metadata
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataDefectWarning)
            model = load(key)
    metadata = metadata or {}
    findings = _outliers(model)
    beta, c_t, c_q = _first_quadrant(model)
    zeros = zero_crossings(beta, c_t)
    if zeros.size != 1:
        at = ", ".join(f"{np.rad2deg(z):.2f}" for z in zeros) or "none"
        findings.append(
            Finding(
                "zero_thrust",
                "C_T over 0..90 deg",
                f"expected exactly one zero-thrust crossing in the first quadrant, found {zeros.size} (at {at} deg)",
                float(zeros.size),
                1.0,
            )
        )
    end = zeros[0] if zeros.size else 0.5 * np.pi
    ahead = beta < end
    if np.any(c_q[ahead] <= 0):
        first = beta[ahead][np.argmax(c_q[ahead] <= 0)]
        findings.append(
            Finding(
                "torque_sign",
                f"C_Q over 0..{np.rad2deg(end):.2f} deg",
                f"C_Q <= 0 at beta = {np.rad2deg(first):.2f} deg in ahead running, before zero thrust (the motor must "
                "supply torque there: C_Q > 0 by the conventions)",
                float(np.rad2deg(first)),
                float(np.rad2deg(end)),
            )
        )
    if metadata.get("series") == "Wageningen B" and zeros.size >= 1:
        findings.extend(_polynomial_findings(model, metadata, float(zeros[0])))
    return findings


def _polynomial_findings(model: FourierModel, metadata: dict[str, Any], zero_beta: float) -> list[Finding]:
    try:
        poly = BSeriesPolynomial(metadata["pitch_ratio"], metadata["area_ratio"], metadata["blades"])
    except (KeyError, OpenWaterRangeError):
        return []
    j0 = float(BLADE_SPEED_FACTOR * np.tan(zero_beta))
    J = np.linspace(0.0, 0.95 * poly.zero_thrust_advance_ratio, 2000)
    kt_s, kq_s, _ = (np.asarray(x) for x in open_water(model, J))
    kt_p, kq_p, _ = (np.asarray(x) for x in poly.open_water(J))
    findings = []
    dkt = float(np.max(np.abs(kt_s - kt_p)))
    d10kq = float(np.max(np.abs(10 * (kq_s - kq_p))))
    dj0 = abs(j0 - poly.zero_thrust_advance_ratio)
    rel_kq0 = abs(kq_s[0] - kq_p[0]) / abs(kq_p[0])
    rng = f"0 <= J <= {J[-1]:.3f}"
    checks = [
        ("polynomial_kt", f"K_T over {rng}", "max |K_T(series) - K_T(polynomial)|", dkt, POLYNOMIAL_DKT),
        ("polynomial_kq", f"K_Q over {rng}", "max |10 K_Q(series) - 10 K_Q(polynomial)|", d10kq, POLYNOMIAL_D10KQ),
        (
            "polynomial_j0",
            "J(K_T = 0)",
            f"J0 = {j0:.3f} against {poly.zero_thrust_advance_ratio:.3f} of the polynomial; |dJ0|",
            dj0,
            POLYNOMIAL_DJ0,
        ),
        (
            "polynomial_kq0",
            "K_Q(J = 0)",
            f"10 K_Q(0) = {10 * kq_s[0]:.4f} against {10 * kq_p[0]:.4f}; relative difference",
            rel_kq0,
            POLYNOMIAL_KQ0_REL,
        ),
    ]
    for check, where, text, value, limit in checks:
        if value > limit:
            findings.append(
                Finding(
                    check,
                    where,
                    f"{text} = {value:.4f} exceeds {limit:g} (B-series polynomial, Rn = 2e6)",
                    value,
                    limit,
                )
            )
    return findings
