"""The table files every exporter shares: CSV with `# key: value` metadata, JSON, and reading them back.

Every table states its conventions in its metadata (docs/export.md, docs/conventions.md): CSV files in `# key: value`
comment lines before the header (the format of docs/data-formats.md, "User files"), JSON files in a `convention`
and a `model` object. Numbers are written with 17 significant digits, so that reading a table back gives the
exported float64 values exactly. The tables themselves: `_beta_table` (four-quadrant beta tables),
`_open_water_table` (open-water tables), `_fourier_table` (Fourier coefficients), `thrust_map/` (thrust maps);
their interpolating model: `jaxprop.models.TabulatedModel`.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._core import JsonCodec, read_json
from ..data import read_table, table_column
from ..models import INTERPOLATIONS as _INTERPOLATIONS, CoefficientModel
from ._common import check_choice, check_finite_tree, check_target, describe_model
from ._table_error import reading_difference

_MAX_JSON_BYTES = 64 * 2**20


# ---------------------------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------------------------


def _number(x: float) -> str:
    """The shortest text that reads back as the same float64 (Python's repr)."""
    return "nan" if not math.isfinite(x) else repr(float(x))


def _format_of(path: Path, fmt: str | None) -> str:
    check_target(path)
    if fmt is None:
        fmt = path.suffix.lower().lstrip(".")
    return check_choice(f"format of {path} (file suffix or file_format)", fmt, ("csv", "json"))


def _csv_text(
    comments: Sequence[str], meta: dict[str, str], columns: Sequence[str], rows: Sequence[Sequence[float]] | np.ndarray
) -> str:
    out = io.StringIO()
    for line in comments:
        out.write(f"# {line}\n")
    for key, value in meta.items():
        out.write(f"# {key}: {value}\n")
    out.write(",".join(columns) + "\n")
    for row in rows:
        out.write(",".join(_number(v) for v in row) + "\n")
    return out.getvalue()


def _flat_meta(doc: dict[str, Any]) -> dict[str, str]:
    """Metadata values as one-line strings for `# key: value` comments (objects as compact JSON); a non-finite
    number anywhere is refused (`check_finite_tree`: never a bare NaN in a file)."""
    check_finite_tree("metadata", doc)
    return {
        k: v if isinstance(v, str) else json.dumps(v, separators=(",", ":"), allow_nan=False) for k, v in doc.items()
    }


# ---------------------------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------------------------


#: Where the interpolation of an imported table came from (`TableReport.interpolation_from`).
DEFAULT_INTERPOLATION = "linear"
#: Two rows of one angle (modulo 360 deg, e.g. -180 and +180 deg) agree when their coefficients are equal to this
#: relative tolerance (and 1e-12 absolute): the repeated row is then dropped.
SAME_ROW_RTOL = 1e-9


@dataclasses.dataclass(frozen=True)
class TableReport(JsonCodec):
    """What the import of a beta or open-water table did and how much the choice of interpolation matters.

    - `interpolation`: the method the model uses, `"linear"` or `"cubic"`.
    - `interpolation_from`: `"argument"`, `"file"` (the metadata key `interpolation`) or `"default"` (linear, as
      FrYDoM/acme, Simscape and other table-driven simulators read a table).
    - `points`: the distinct angles of the table (after dropping repeated endpoints).
    - `spacing_deg`: `(smallest, largest)` gap between neighbouring angles in degrees, within the covered ranges.
    - `repeated_deg`: the angles (degrees, as written in the file) of rows dropped because another row gives the same
      angle modulo 360 deg with the same coefficients (a peer's -180/+180 endpoint pair): `((kept, dropped), ...)`.
    - `difference_ct`, `difference_cq`: max |cubic - linear| of plain C_T and C_Q between the points (within the
      covered ranges, `ERROR_SUBSAMPLES` points per interval); None for a 2-point table.
    - `difference_at_deg`: where the C_T readings differ most (degrees in [0, 360)); None for a 2-point table.
    - `difference_ct_relative`: `difference_ct / max |C_T|` of the table; None for a 2-point table.
    """

    interpolation: str
    interpolation_from: str
    points: int
    spacing_deg: tuple[float, float]
    repeated_deg: tuple[tuple[float, float], ...]
    difference_ct: float | None
    difference_cq: float | None
    difference_at_deg: float | None
    difference_ct_relative: float | None

    def summary(self) -> str:
        """One line: the method and where it came from, the spacing and the cubic-linear difference."""
        lo, hi = self.spacing_deg
        spacing = f"every {lo:g} deg" if abs(hi - lo) <= 1e-9 * max(hi, 1.0) else f"{lo:g} to {hi:g} deg apart"
        text = f"{self.points} points {spacing}; {self.interpolation} interpolation ({self.interpolation_from})"
        if self.difference_ct is not None:
            text += (
                f"; cubic and linear readings differ by up to {self.difference_ct:.3g} in C_T "
                f"({100 * (self.difference_ct_relative or 0.0):.3g} % of max |C_T|, at "
                f"{self.difference_at_deg:.4g} deg) and {self.difference_cq:.3g} in C_Q"
            )
        return text


@dataclasses.dataclass(frozen=True)
class ImportedTable:
    """A table read back into a model.

    - `model`: a `TabulatedModel` (beta and open-water tables) or a `FourierModel` (Fourier tables).
    - `beta`, `c_t`, `c_q`: the tabulated points in radians and plain coefficients (None for Fourier tables).
    - `coverage`: the beta intervals (radians, start and end) the table covers; outside them (open-water tables
      near n = 0) the model interpolates across a gap with no error bound.
    - `stated_error`: the file's stated interpolation (or projection) error, if it has one.
    - `metadata`: the file's metadata.
    - `report`: a `TableReport` (beta and open-water tables: interpolation, spacing, cubic-linear difference); None
      for Fourier tables.
    """

    model: CoefficientModel
    beta: np.ndarray | None
    c_t: np.ndarray | None
    c_q: np.ndarray | None
    coverage: tuple[tuple[float, float], ...]
    stated_error: dict[str, Any] | None
    metadata: dict[str, Any]
    report: TableReport | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "model": describe_model(self.model),
            "points": None if self.beta is None else int(self.beta.size),
            "coverage_deg": [[math.degrees(lo), math.degrees(hi)] for lo, hi in self.coverage],
            "stated_error": self.stated_error,
            "metadata": {k: v for k, v in self.metadata.items() if isinstance(v, str | int | float | dict | list)},
            "report": None if self.report is None else self.report.to_json(),
        }


def _read_csv_columns(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The numeric columns and the metadata of a CSV in the format of docs/data-formats.md ("User files")."""
    table = read_table(path)
    meta: dict[str, Any] = dict(table.metadata)
    for key, value in list(meta.items()):
        if value.startswith(("{", "[")):
            try:
                meta[key] = json.loads(value)
            except json.JSONDecodeError:
                pass
    columns = {}
    for name in table.header:
        if name.startswith("eta_0"):
            continue  # derived (and possibly infinite where K_Q = 0); recomputed from K_T, K_Q when needed
        columns[name] = table_column(table, name)
    return columns, meta


def _read_json_doc(path: Path) -> dict[str, Any]:
    doc = read_json(path, _MAX_JSON_BYTES, "a jaxprop table")
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: a table must be a JSON object, got {type(doc).__name__}")
    return doc


def _json_column(path: Path, doc: dict[str, Any], key: str) -> np.ndarray:
    value = doc[key]
    if not isinstance(value, list) or not value:
        raise ValueError(f"{path}: field {key!r} must be a non-empty list of numbers")
    for i, x in enumerate(value):
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise ValueError(f"{path}: field '{key}[{i}]' must be a finite number, got {x!r}")
    return np.asarray(value, dtype=float)


def _sorted_samples(path: Path, beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray, unit: str = "rad"):
    """`(beta, c_t, c_q, repeated)`: the rows sorted by angle modulo 2 pi (radians in [0, 2 pi)), a row whose angle
    repeats another's (modulo 360 deg) dropped when both rows agree (`SAME_ROW_RTOL`) and refused, naming both
    angles and values, when they do not; `repeated` lists the `(kept, dropped)` angles as written (in `unit`)."""
    wrapped = np.mod(beta, 2 * np.pi)
    order = np.argsort(wrapped, kind="stable")
    b, t, q, raw = wrapped[order], c_t[order], c_q[order], beta[order]
    shown = np.rad2deg(raw) if unit == "deg" else raw
    keep = np.ones(b.size, dtype=bool)
    repeated: list[tuple[float, float]] = []

    def merge(i: int, j: int) -> None:  # row j repeats row i
        same = all(np.isclose(x[i], x[j], rtol=SAME_ROW_RTOL, atol=1e-12) for x in (t, q))
        angle = f"{math.degrees(b[i]):.9g} deg" + ("" if unit == "deg" else f" ({b[i]:.9g} rad)")
        if not same:
            values = f"C_T {float(t[i])!r} and {float(t[j])!r}, C_Q {float(q[i])!r} and {float(q[j])!r}"
            raise ValueError(
                f"{path}: the angle {angle} appears twice (modulo 360 deg), as {shown[i]:.9g} and "
                f"{shown[j]:.9g} {unit}, with different coefficients: {values}; give each angle "
                "once, or the same row twice"
            )
        keep[j] = False
        repeated.append((float(shown[i]), float(shown[j])))

    last = 0
    for j in range(1, b.size):
        if b[j] - b[last] <= 1e-12:
            merge(last, j)
        else:
            last = j
    if last > 0 and b[0] + 2 * np.pi - b[last] <= 1e-12:
        merge(0, last)  # e.g. 0 and 359.9999999999999 deg
    return b[keep], t[keep], q[keep], tuple(repeated)


def _interpolation(path: Path, argument: str | None, meta: dict[str, Any]) -> tuple[str, str]:
    """`(method, where from)`: `argument` if given, else the file's metadata `interpolation`, else linear."""
    if argument is not None:
        return check_choice("interpolation", argument, _INTERPOLATIONS), "argument"
    stated = meta.get("interpolation")
    if stated is None:
        return DEFAULT_INTERPOLATION, "default"
    if stated not in _INTERPOLATIONS:
        raise ValueError(
            f"{path}: metadata 'interpolation' must be one of {', '.join(_INTERPOLATIONS)}, got {stated!r}"
        )
    return stated, "file"


def _report(b: np.ndarray, t: np.ndarray, q: np.ndarray, coverage, method: tuple[str, str], repeated) -> TableReport:
    """The `TableReport` of a sorted table (radians in [0, 2 pi)) covering `coverage` (radian intervals)."""
    gaps = np.diff(np.append(b, b[0] + 2 * np.pi))
    mids = b + gaps / 2
    inside = np.zeros(b.size, dtype=bool)
    for lo, hi in coverage:
        inside |= np.mod(mids - lo, 2 * np.pi) <= (hi - lo)
    gaps_deg = np.rad2deg(gaps[inside] if inside.any() else gaps)
    diff = reading_difference(b, t, q, coverage)
    top = float(np.max(np.abs(t)))
    return TableReport(
        interpolation=method[0],
        interpolation_from=method[1],
        points=int(b.size),
        spacing_deg=(float(np.min(gaps_deg)), float(np.max(gaps_deg))),
        repeated_deg=repeated,
        difference_ct=None if diff is None else diff[0],
        difference_cq=None if diff is None else diff[1],
        difference_at_deg=None if diff is None else math.degrees(diff[2]) % 360.0,
        difference_ct_relative=None if diff is None or top == 0 else diff[0] / top,
    )
