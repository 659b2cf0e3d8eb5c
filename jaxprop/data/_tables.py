"""Reading the tables jaxprop writes (`jaxprop.export`) and a peer's: the CSV and JSON documents, what an import gives
(`ImportedTable`) and how much its interpolation matters (`TableReport`); the readers are in `_table_readers`.

A table's CSV states its metadata in `# key: value` comment lines before the header (the format of
docs/data-formats.md, "User files"; objects as compact JSON), its JSON in the keys beside the columns (docs/export.md).
Numbers are written with 17 significant digits, so that reading a table back gives the exported float64 values
exactly. The interpolating model: `jaxprop.models.TabulatedModel`.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import equinox as eqx
import numpy as np

from .._core import JsonCodec, read_json
from ..models import INTERPOLATIONS, CoefficientModel, TabulatedModel
from ._common import distinct_angles
from ._files import read_table, table_column

__all__ = [
    "DEFAULT_INTERPOLATION",
    "ERROR_SUBSAMPLES",
    "ImportedTable",
    "TableReport",
    "coefficients_at",
    "fine_grid",
    "read_table_columns",
    "read_table_json",
    "reading_difference",
]

_MAX_JSON_BYTES = 64 * 2**20
#: Samples per table interval on which the interpolation error stated in a table's metadata, and the difference of
#: a table's cubic and linear readings, are measured.
ERROR_SUBSAMPLES = 16
#: The interpolation of an imported table unless the argument or the file asks for another.
DEFAULT_INTERPOLATION = "linear"


def coefficients_at(model: CoefficientModel, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`(C_T, C_Q)` of `model` at advance angles `beta` (radians) as float64 NumPy arrays (compiled once per model
    type and sample count)."""
    c_t, c_q = _coefficients_jit(model, np.asarray(beta, dtype=float))
    return np.asarray(c_t, dtype=float), np.asarray(c_q, dtype=float)


# One compilation per model type and sample count (eager dispatch would compile every operation separately).
_coefficients_jit = eqx.filter_jit(lambda model, beta: model.coefficients(beta))


def fine_grid(beta: np.ndarray, ranges: Sequence[tuple[float, float]]) -> np.ndarray:
    """`ERROR_SUBSAMPLES` points per table interval (the table points included) of the sorted angles `beta`
    (radians, in [0, 2 pi), the interval across the wrap included), kept where they lie within `ranges`."""
    b = np.asarray(beta, dtype=float)
    frac = np.linspace(0, 1, ERROR_SUBSAMPLES + 1)[None, :-1]
    gaps = np.diff(np.append(b, b[0] + 2 * np.pi))
    fine = (b[:, None] + gaps[:, None] * frac).ravel()
    inside = np.zeros(fine.shape, dtype=bool)
    for lo, hi in ranges:
        inside |= np.mod(fine - lo, 2 * np.pi) <= (hi - lo) + 1e-12
    return fine[inside]


def reading_difference(
    beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray, ranges: Sequence[tuple[float, float]]
) -> tuple[float, float, float] | None:
    """`(ct, cq, at)`: max |cubic - linear| of C_T and of C_Q between the points of a sorted table (beta in radians,
    in [0, 2 pi)), on `ERROR_SUBSAMPLES` points per interval within `ranges`, and the angle (radians) where C_T
    differs most; None for a table of fewer than 3 points (no cubic reading)."""
    if beta.size < 3:
        return None
    fine = fine_grid(beta, ranges)
    cubic = coefficients_at(TabulatedModel(beta, c_t, c_q, "cubic"), fine)
    linear = coefficients_at(TabulatedModel(beta, c_t, c_q, "linear"), fine)
    d_t, d_q = np.abs(cubic[0] - linear[0]), np.abs(cubic[1] - linear[1])
    k = int(np.argmax(d_t))
    return float(d_t[k]), float(np.max(d_q)), float(fine[k])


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
    - `sd_c_t`, `sd_c_q`: the +-1 sigma of C_T and C_Q at `beta` where the table carries them (its `sd_` columns, as
      the exports of a prior fit write them), else None.
    """

    model: CoefficientModel
    beta: np.ndarray | None
    c_t: np.ndarray | None
    c_q: np.ndarray | None
    coverage: tuple[tuple[float, float], ...]
    stated_error: dict[str, Any] | None
    metadata: dict[str, Any]
    report: TableReport | None = None
    sd_c_t: np.ndarray | None = None
    sd_c_q: np.ndarray | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            "model": self.model.describe(),
            "points": None if self.beta is None else int(self.beta.size),
            "coverage_deg": [[math.degrees(lo), math.degrees(hi)] for lo, hi in self.coverage],
            "stated_error": self.stated_error,
            "metadata": {k: v for k, v in self.metadata.items() if isinstance(v, str | int | float | dict | list)},
            "report": None if self.report is None else self.report.to_json(),
        }


def read_table_columns(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """`(columns, metadata)` of a table CSV in the format of docs/data-formats.md ("User files"): every numeric
    column (but the derived `eta_0*` ones) by name, and the `# key: value` metadata (values that are JSON objects
    or lists decoded). The one CSV reading of every jaxprop table (beta, open-water and thrust-map tables)."""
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


def read_table_json(path: str | Path) -> dict[str, Any]:
    """The JSON object of a table file (strict JSON, at most 64 MiB): the one JSON reading of every jaxprop table."""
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


def _choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    if value is not None and value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(repr(c) for c in choices)}, got {value!r}")


def _sorted_samples(
    path: Path, beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray, written: np.ndarray | None = None, unit="rad"
):
    """`(beta, c_t, c_q, repeated, rows)`: the rows sorted by angle modulo 2 pi (radians in [0, 2 pi)), a repeated
    angle dropped or refused by the one rule of every reader (`distinct_angles`); `repeated` lists the `(kept,
    dropped)` angles as `written` (in `unit`; default `beta`, radians); `rows` the indices kept, in that order (for
    the table's other columns)."""
    rows, repeated = distinct_angles(path, beta, c_t, c_q, written, unit)
    return np.mod(beta, 2 * np.pi)[rows], c_t[rows], c_q[rows], repeated, rows


def _interpolation(path: Path, argument: str | None, meta: dict[str, Any]) -> tuple[str, str]:
    """`(method, where from)`: `argument` if given, else the file's metadata `interpolation`, else linear."""
    if argument is not None:
        _choice("interpolation", argument, INTERPOLATIONS)
        return argument, "argument"
    stated = meta.get("interpolation")
    if stated is None:
        return DEFAULT_INTERPOLATION, "default"
    if stated not in INTERPOLATIONS:
        raise ValueError(f"{path}: metadata 'interpolation' must be one of {', '.join(INTERPOLATIONS)}, got {stated!r}")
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
