"""Bundled published propeller data, user data files, and their validation.

Bundled four-quadrant sets (the 13 Wageningen B-series Fourier series of Roddy, Hess & Faller 2006, from the MARIN
tests of van Lammeren et al. 1969) have readable names `b<Z>-<100 A_E/A_0>-pd<P/D>`, e.g. `b4-70-pd1.4`.

User files are CSV (comma separated, one header line). Lines starting with `#` are comments; a comment of the form
`# key: value` before the header is metadata (e.g. `# diameter: 0.076`). The four kinds, told apart by their columns
(see docs/data-formats.md and the examples in data/examples/):

* Fourier coefficients: `k, A_T, B_T, A_Q, B_Q` (`read_fourier_csv`);
* four-quadrant samples: `beta_deg, C_T, C_Q` (`read_samples_csv`);
* open-water table: `J, K_T, K_Q` (`read_open_water_csv`);
* measured thruster data: `n, v_a, T` and optionally `Q`, with metadata `diameter` (m) and `rho` (kg/m^3)
  (`read_thruster_csv`).

Every error names the file, the line and the column.
"""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import warnings
from pathlib import Path
from typing import Any, Literal

import numpy as np

from ._numerics import zero_crossings
from ._resources import bundled_files, bundled_json, bundled_path
from .coefficients import FourierModel
from .kinematics import angle_from_advance_ratio, pitch_angle_from_ratio
from .open_water import BSeriesPolynomial, OpenWaterRangeError, coefficient_scale, open_water

__all__ = [
    "DataDefectWarning",
    "DataFileError",
    "Finding",
    "OpenWaterTable",
    "Samples",
    "ThrusterData",
    "checksum",
    "example_path",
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


def names() -> list[str]:
    """Names of the bundled four-quadrant data sets, sorted (e.g. `b4-70-pd1.4`)."""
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


def load(name: str, corrected: bool = False) -> FourierModel:
    """The bundled four-quadrant set `name` as a `FourierModel` (plain coefficients, right-handed).

    Published values are kept: a set with a known defect warns (`DataDefectWarning`) and names it. With
    `corrected=True` the defects that have a documented correction (B4-100 P/D 1.0: `B_T[29]` set to 0) are
    applied; asking for a correction where none exists raises a ValueError.
    """
    key = _resolve(name)
    doc = _read_bundled(key)
    columns = {c: np.array(doc[c], dtype=float) for c in FOURIER_COLUMNS[1:]}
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
            extra = " Load with corrected=True for the corrected variant." if "corrected" in d else ""
            warnings.warn(
                f"{key}: known defect in {d['coefficient']}: {d['description']}{extra}",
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
    """SHA-256 of a file's bytes, as `sha256:<hex>`."""
    return "sha256:" + hashlib.sha256(Path(path).read_bytes()).hexdigest()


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


@dataclasses.dataclass(frozen=True)
class OpenWaterTable:
    """A first-quadrant open-water table: advance ratio `J` >= 0 with `k_t`, `k_q`."""

    J: np.ndarray
    k_t: np.ndarray
    k_q: np.ndarray
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def samples(self) -> Samples:
        """The table as four-quadrant samples: `beta = atan(J / 0.7 pi)`, `C = K / ((pi/8)(J^2 + 0.49 pi^2))`."""
        scale = np.asarray(coefficient_scale(self.J))
        beta = np.asarray(angle_from_advance_ratio(self.J))
        return Samples(beta, self.k_t / scale, self.k_q / scale, dict(self.metadata))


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
        sign = 1.0 if self.handedness == "right" else -1.0
        x = sign * 0.7 * np.pi * self.n * self.diameter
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
    rows: list[tuple[int, list[str]]]  # (line number, cells)
    metadata: dict[str, str]


def _read_table(path: str | Path) -> _Table:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise DataFileError(path, "no such file") from None
    except UnicodeDecodeError:
        raise DataFileError(path, "not a text (UTF-8) file") from None
    except OSError as error:
        raise DataFileError(path, f"cannot be read ({error.strerror})") from None
    header: list[str] | None = None
    rows: list[tuple[int, list[str]]] = []
    metadata: dict[str, str] = {}
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            # `# key: value` before the header is metadata when key is one word (diameter, rho, pitch_ratio, ...).
            body = line.lstrip("#").strip()
            key, sep, value = body.partition(":")
            if header is None and sep and key.strip().isidentifier():
                metadata[key.strip().lower()] = value.strip()
            continue
        cells = [c.strip() for c in line.split(",")]
        if header is None:
            header = cells
            header_line = number
            if len(set(header)) != len(header):
                dup = next(c for c in header if header.count(c) > 1)
                raise DataFileError(path, "column appears twice in the header", header_line, dup)
            continue
        if len(cells) != len(header):
            raise DataFileError(path, f"expected {len(header)} cells ({', '.join(header)}), found {len(cells)}", number)
        rows.append((number, cells))
    if header is None:
        raise DataFileError(path, "empty file: no header and no data")
    if not rows:
        raise DataFileError(path, "no data rows after the header", header_line)
    return _Table(path, header, rows, metadata)


def _require_columns(table: _Table, required: tuple[str, ...], optional: tuple[str, ...] = ()) -> None:
    known = set(required) | set(optional)
    for column in table.header:
        if column not in known:
            close = difflib.get_close_matches(column, sorted(known), n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise DataFileError(
                table.path, f"unknown column{hint}; expected {', '.join(required + optional)}", 1, column
            )
    for column in required:
        if column not in table.header:
            raise DataFileError(table.path, f"missing column; the header must list {', '.join(required)}", None, column)


def _column(table: _Table, column: str) -> np.ndarray:
    index = table.header.index(column)
    values = np.empty(len(table.rows))
    for i, (number, cells) in enumerate(table.rows):
        cell = cells[index]
        if cell == "":
            raise DataFileError(table.path, "empty cell", number, column)
        try:
            value = float(cell)
        except ValueError:
            raise DataFileError(table.path, f"not a number: {cell!r}", number, column) from None
        if not np.isfinite(value):
            raise DataFileError(table.path, f"value must be finite, got {cell!r}", number, column)
        values[i] = value
    return values


def _metadata_float(table: _Table, key: str, positive: bool = True) -> float:
    if key not in table.metadata:
        raise DataFileError(table.path, f"missing metadata line '# {key}: <value>' before the header")
    text = table.metadata[key]
    try:
        value = float(text)
    except ValueError:
        raise DataFileError(table.path, f"metadata {key!r} is not a number: {text!r}") from None
    if not np.isfinite(value) or (positive and value <= 0):
        raise DataFileError(table.path, f"metadata {key!r} must be finite{' and > 0' if positive else ''}, got {text}")
    return value


def _file_metadata(table: _Table) -> dict[str, Any]:
    meta: dict[str, Any] = dict(table.metadata)
    meta["path"] = str(table.path)
    meta["checksum"] = checksum(table.path)
    if "pitch_ratio" in meta:
        meta["pitch_ratio"] = _metadata_float(table, "pitch_ratio")
    return meta


def read_fourier_csv(path: str | Path, scaling: Literal["plain", "published"] = "plain") -> FourierModel:
    """A Fourier-coefficient file (columns `k, A_T, B_T, A_Q, B_Q`, one row per harmonic k = 0..K) as a
    `FourierModel`.

    `scaling="plain"`: the columns are the coefficients of C_T and C_Q (C_Q > 0 in ahead running).
    `scaling="published"`: the columns are those of the published Wageningen tables, `100 C_T*` and `-1000 C_Q*`;
    they are divided by 100 and by -1000.
    """
    if scaling not in ("plain", "published"):
        raise ValueError(f"scaling must be 'plain' or 'published', got {scaling!r}")
    table = _read_table(path)
    _require_columns(table, FOURIER_COLUMNS)
    k = _column(table, "k")
    lines = [number for number, _ in table.rows]
    if np.any(k != np.round(k)) or np.any(k < 0):
        bad = int(np.flatnonzero((k != np.round(k)) | (k < 0))[0])
        raise DataFileError(path, f"harmonic number must be a whole number >= 0, got {k[bad]:g}", lines[bad], "k")
    seen: dict[int, int] = {}
    for value, number in zip(k.astype(int), lines, strict=True):
        if value in seen:
            raise DataFileError(path, f"harmonic k = {value} appears twice (first on line {seen[value]})", number, "k")
        seen[value] = number
    missing = sorted(set(range(int(k.max()) + 1)) - set(seen))
    if missing:
        raise DataFileError(
            path, f"missing harmonics k = {', '.join(map(str, missing))} (need every k = 0..K)", None, "k"
        )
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


def read_samples_csv(path: str | Path) -> Samples:
    """Tabulated four-quadrant samples (columns `beta_deg, C_T, C_Q`; beta in degrees, within [-360, 360])."""
    table = _read_table(path)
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


def read_open_water_csv(path: str | Path) -> OpenWaterTable:
    """An open-water table (columns `J, K_T, K_Q`, J >= 0)."""
    table = _read_table(path)
    _require_columns(table, ("J", "K_T", "K_Q"))
    J = _column(table, "J")
    if np.any(J < 0):
        bad = int(np.flatnonzero(J < 0)[0])
        raise DataFileError(
            path, f"advance ratio must be >= 0 (first quadrant), got {J[bad]:g}", table.rows[bad][0], "J"
        )
    return OpenWaterTable(J, _column(table, "K_T"), _column(table, "K_Q"), _file_metadata(table))


def read_thruster_csv(path: str | Path) -> ThrusterData:
    """Measured thruster data (columns `n` in rev/s, `v_a` in m/s, `T` in N, optional `Q` in N m), with metadata
    lines `# diameter: <m>` and `# rho: <kg/m^3>` (and optionally `# handedness: left`)."""
    table = _read_table(path)
    _require_columns(table, ("n", "v_a", "T"), ("Q",))
    diameter = _metadata_float(table, "diameter")
    rho = _metadata_float(table, "rho")
    handedness = table.metadata.get("handedness", "right")
    if handedness not in ("right", "left"):
        raise DataFileError(path, f"metadata 'handedness' must be right or left, got {handedness!r}")
    torque = _column(table, "Q") if "Q" in table.header else None
    meta = _file_metadata(table)
    return ThrusterData(
        _column(table, "n"), _column(table, "v_a"), _column(table, "T"), torque, diameter, rho, handedness, meta
    )


_KINDS = {
    "fourier": (set(FOURIER_COLUMNS), read_fourier_csv),
    "samples": ({"beta_deg", "C_T", "C_Q"}, read_samples_csv),
    "open_water": ({"J", "K_T", "K_Q"}, read_open_water_csv),
    "thruster": ({"n", "v_a", "T"}, read_thruster_csv),
}


def file_kind(path: str | Path) -> str:
    """The kind of a data file ("fourier", "samples", "open_water", "thruster"), from its header."""
    table = _read_table(path)
    header = set(table.header)
    for kind, (columns, _) in _KINDS.items():
        if columns <= header:
            return kind
    expected = "; ".join(", ".join(sorted(c)) for c, _ in _KINDS.values())
    raise DataFileError(path, f"columns {', '.join(table.header)} match no known kind (expected one of: {expected})", 1)


def read(path: str | Path, scaling: Literal["plain", "published"] = "plain"):
    """Any data file, by its header: a `FourierModel`, `Samples`, `OpenWaterTable` or `ThrusterData`."""
    kind = file_kind(path)
    if kind == "fourier":
        return read_fourier_csv(path, scaling=scaling)
    return _KINDS[kind][1](path)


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


def _outliers(model: FourierModel) -> list[Finding]:
    """High harmonics (k >= 10) far above the typical size of the harmonics around them.

    A published series decays with k; a transcription error shows as one coefficient far above the others of similar
    order. The reference is the median of |A| and |B| of the same quantity (thrust or torque) at the harmonics
    within +-5 of k (from k = 6 up, k itself excluded), so that one strong neighbour cannot hide or fake an outlier.
    """
    findings = []
    for quantity, a, b in (("T", model.a_t, model.b_t), ("Q", model.a_q, model.b_q)):
        a, b = np.abs(np.asarray(a)), np.abs(np.asarray(b))
        for label, c in ((f"A_{quantity}", a), (f"B_{quantity}", b)):
            for k in range(OUTLIER_MIN_HARMONIC, c.size):
                window = [j for j in range(k - 5, k + 6) if 6 <= j < c.size and j != k]
                typical = float(np.median(np.concatenate([a[window], b[window]])))
                if typical > 0 and c[k] > OUTLIER_RATIO * typical:
                    findings.append(
                        Finding(
                            "harmonic_outlier",
                            f"{label}[{k}]",
                            f"|{label}[{k}]| = {c[k]:.4g} is {c[k] / typical:.1f} times the typical size of the "
                            f"harmonics around it ({typical:.2g}); limit {OUTLIER_RATIO:g}x",
                            float(c[k] / typical),
                            OUTLIER_RATIO,
                        )
                    )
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
    j0 = float(0.7 * np.pi * np.tan(zero_beta))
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


def file_metadata(path: str | Path) -> dict[str, str]:
    """The `# key: value` metadata lines of a data file (raw strings; the readers check the values they use)."""
    return dict(_read_table(path).metadata)
