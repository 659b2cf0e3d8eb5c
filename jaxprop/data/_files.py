"""Data sets read from files: containers, and CSV reading with errors that name the file, line and column."""

from __future__ import annotations

import dataclasses
import difflib
import hashlib
import os
import re
import stat
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np

from ..models import FourierModel
from ._base import Samples
from ._common import FOURIER_COLUMNS, MAX_FILE_BYTES, MAX_HARMONIC, METADATA_LIMITS, DataFileError, distinct_angles
from ._kinds import OpenWaterTable, ThrusterData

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


def read_table(path: str | Path) -> _Table:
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
            scaled = re.fullmatch(r"(10+)\s*\*?\s*([A-Za-z_]+)", column)
            if scaled and scaled[2] in known:
                # A column of 10 K_Q (as tables print it) is not K_Q: reading it as K_Q would make torque 10x too large.
                hint = f"; a column of {scaled[1]} {scaled[2]} must be divided by {scaled[1]} and headed {scaled[2]!r}"
            else:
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


def table_column(table: _Table, column: str) -> np.ndarray:
    index = table.header.index(column)
    values = np.empty(len(table.rows))
    for i, (number, cells) in enumerate(table.rows):
        value, reason = _parse_number(cells[index])
        if value is None:
            raise DataFileError(table.path, reason, number, column)
        values[i] = value
    return values


@overload
def _metadata_float(table: _Table, key: str, required: Literal[True] = True) -> float: ...
@overload
def _metadata_float(table: _Table, key: str, required: bool) -> float | None: ...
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
    return _file_metadata(read_table(path))


Scaling = Literal["plain", "published"]


def stated_scaling(path: str | Path, meta: dict[str, Any], scaling: Scaling | None) -> Scaling:
    """The scaling a Fourier file is read in: `scaling` if given, else the file's metadata `scaling`, else plain;
    a given scaling that contradicts the file's, or a stated one that is neither, is a ValueError naming the file.
    The one rule for every reader of Fourier coefficients (CSV, JSON, a SOURCE)."""
    _check_scaling(scaling)
    stated = meta.get("scaling")
    if stated is not None and stated not in ("plain", "published"):
        raise ValueError(f"{path}: metadata 'scaling' must be plain or published, got {stated!r}")
    if scaling is not None and stated is not None and scaling != stated:
        raise ValueError(f"scaling={scaling!r} contradicts the metadata 'scaling: {stated}' of {path}")
    return scaling or stated or "plain"


def _fourier(table: _Table, scaling: Scaling | None) -> FourierModel:
    path = table.path
    _require_columns(table, FOURIER_COLUMNS)
    scaling = stated_scaling(path, _file_metadata(table), scaling)
    k = table_column(table, "k")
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
    cols = {c: table_column(table, c)[order] for c in FOURIER_COLUMNS[1:]}
    if scaling == "published":
        cols = {
            "A_T": cols["A_T"] / 100,
            "B_T": cols["B_T"] / 100,
            "A_Q": cols["A_Q"] / -1000,
            "B_Q": cols["B_Q"] / -1000,
        }
    return FourierModel(cols["A_T"], cols["B_T"], cols["A_Q"], cols["B_Q"])


def _check_scaling(scaling: str | None) -> None:
    if scaling is not None and scaling not in ("plain", "published"):
        raise ValueError(f"scaling must be 'plain' or 'published', got {scaling!r}")


def read_fourier_csv(path: str | Path, scaling: Scaling | None = None) -> FourierModel:
    """A Fourier-coefficient file (columns `k, A_T, B_T, A_Q, B_Q`, one row per harmonic k = 0..K, K <=
    `MAX_HARMONIC`) as a `FourierModel`.

    `scaling="plain"`: the columns are the coefficients of C_T and C_Q (C_Q > 0 in ahead running).
    `scaling="published"`: the columns are those of the published Wageningen tables, `100 C_T*` and `-1000 C_Q*`;
    they are divided by 100 and by -1000. None (default): the file's `# scaling:` line, else plain
    (`stated_scaling`: a contradicting argument is refused).
    """
    _check_scaling(scaling)
    return _fourier(read_table(path), scaling)


def _samples(table: _Table) -> Samples:
    path = table.path
    _require_columns(table, ("beta_deg", "C_T", "C_Q"))
    beta = table_column(table, "beta_deg")
    outside = np.flatnonzero(np.abs(beta) > 360)
    if outside.size:
        number = table.rows[int(outside[0])][0]
        raise DataFileError(
            path, f"angle {beta[outside[0]]:g} deg lies outside any period [-360, 360]", number, "beta_deg"
        )
    c_t, c_q = table_column(table, "C_T"), table_column(table, "C_Q")
    lines = [number for number, _ in table.rows]
    # The one rule of every reader (read_beta_table too): a repeated angle whose rows agree is dropped.
    rows, _ = distinct_angles(path, np.deg2rad(beta), c_t, c_q, beta, "deg", lines, "beta_deg")
    rows = np.sort(rows)  # the file's order
    return Samples(np.deg2rad(beta[rows]), c_t[rows], c_q[rows], _file_metadata(table))


def read_samples_csv(path: str | Path) -> Samples:
    """Tabulated four-quadrant samples (columns `beta_deg, C_T, C_Q`; beta in degrees, within [-360, 360]), each
    angle once modulo 360 deg: a repeated angle whose rows agree (a peer's -180 and +180 deg rows) is dropped, rows
    that disagree are refused naming both (`distinct_angles`, the rule of `read_beta_table` too)."""
    return _samples(read_table(path))


def _open_water_table(table: _Table) -> OpenWaterTable:
    path = table.path
    # eta_0 (derived) and the astern branch are the other columns of jaxprop's own open-water export
    # (docs/export.md): accepted and not read (this is the first-quadrant table).
    _require_columns(table, ("J", "K_T", "K_Q"), ("eta_0", "K_T_astern", "K_Q_astern", "eta_0_astern"))
    J = table_column(table, "J")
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
    return OpenWaterTable(J, table_column(table, "K_T"), table_column(table, "K_Q"), _file_metadata(table))


def read_open_water_csv(path: str | Path) -> OpenWaterTable:
    """An open-water table (columns `J, K_T, K_Q`, J >= 0, each J once)."""
    return _open_water_table(read_table(path))


def _thruster(table: _Table) -> ThrusterData:
    _require_columns(table, ("n", "v_a", "T"), ("Q",))
    diameter = _metadata_float(table, "diameter")
    rho = _metadata_float(table, "rho")
    meta = _file_metadata(table)
    torque = table_column(table, "Q") if "Q" in table.header else None
    handedness = meta.get("handedness", "right")
    return ThrusterData(
        table_column(table, "n"),
        table_column(table, "v_a"),
        table_column(table, "T"),
        torque,
        diameter,
        rho,
        handedness,
        meta,
    )


def read_thruster_csv(path: str | Path) -> ThrusterData:
    """Measured thruster data (columns `n` in rev/s, `v_a` in m/s, `T` in N, optional `Q` in N m), with metadata
    lines `# diameter: <m>` and `# rho: <kg/m^3>` (within METADATA_LIMITS; optionally `# handedness: left`)."""
    return _thruster(read_table(path))


_KINDS = {
    "fourier": (FOURIER_COLUMNS, lambda table, scaling: _fourier(table, scaling)),
    "samples": (("beta_deg", "C_T", "C_Q"), lambda table, scaling: _samples(table)),
    "open_water": (("J", "K_T", "K_Q"), lambda table, scaling: _open_water_table(table)),
    "thruster": (("n", "v_a", "T"), lambda table, scaling: _thruster(table)),
}


def _kind(table: _Table) -> str:
    header = set(table.header)
    if {"supply_voltage", "pwm_us"} <= header:
        hint = "read it with jaxprop.data.read_bench_csv, and fit an ESC to it with jaxprop.sim.fit_esc"
        raise DataFileError(table.path, f"an ESC bench test (supply_voltage, pwm_us, ...): {hint}", table.header_line)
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
        return max(present, key=lambda kind: present[kind])
    expected = "; ".join(", ".join(c) for c, _ in _KINDS.values())
    raise DataFileError(
        table.path,
        f"columns {', '.join(table.header)} match no known kind (expected one of: {expected})",
        table.header_line,
    )


def file_kind(path: str | Path) -> str:
    """The kind of a data file ("fourier", "samples", "open_water", "thruster"), from its header."""
    return _kind(read_table(path))


def read(path: str | Path, scaling: Scaling | None = None):
    """Any data file, by its header: a `FourierModel`, `Samples`, `OpenWaterTable` or `ThrusterData`. `scaling`
    applies to Fourier files (see `read_fourier_csv`)."""
    _check_scaling(scaling)
    table = read_table(path)
    return _KINDS[_kind(table)][1](table, scaling)
