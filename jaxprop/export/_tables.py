"""The table files every exporter shares: CSV with `# key: value` metadata, JSON, and reading them back.

Every table states its conventions in its metadata (docs/export.md, docs/conventions.md): CSV files in `# key: value`
comment lines before the header (the format of docs/data-formats.md, "User files"), JSON files in a `convention`
and a `model` object. Numbers are written with 17 significant digits, so that reading a table back gives the
exported float64 values exactly. The tables themselves: `_beta_table` (four-quadrant beta tables),
`_open_water_table` (open-water tables), `_fourier_table` (Fourier coefficients), `_thrust_map` (thrust maps);
their interpolating model: `_tabulated`.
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

from .._core import read_json
from ..io import read_table, table_column
from ..models import CoefficientModel
from ._common import check_choice, check_target, describe_model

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


def _csv_text(comments: Sequence[str], meta: dict[str, str], columns: Sequence[str],
              rows: Sequence[Sequence[float]]) -> str:  # fmt: skip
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
    """Metadata values as one-line strings for `# key: value` comments (objects as compact JSON)."""
    return {k: v if isinstance(v, str) else json.dumps(v, separators=(",", ":")) for k, v in doc.items()}


# ---------------------------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ImportedTable:
    """A table read back into a model.

    - `model`: a `TabulatedModel` (beta and open-water tables) or a `FourierModel` (Fourier tables).
    - `beta`, `c_t`, `c_q`: the tabulated points in radians and plain coefficients (None for Fourier tables).
    - `coverage`: the beta intervals (radians, start and end) the table covers; outside them (open-water tables
      near n = 0) the model interpolates across a gap with no error bound.
    - `stated_error`: the file's stated interpolation (or projection) error, if it has one.
    - `metadata`: the file's metadata.
    """

    model: CoefficientModel
    beta: np.ndarray | None
    c_t: np.ndarray | None
    c_q: np.ndarray | None
    coverage: tuple[tuple[float, float], ...]
    stated_error: dict[str, Any] | None
    metadata: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {
            "model": describe_model(self.model),
            "points": None if self.beta is None else int(self.beta.size),
            "coverage_deg": [[math.degrees(lo), math.degrees(hi)] for lo, hi in self.coverage],
            "stated_error": self.stated_error,
            "metadata": {k: v for k, v in self.metadata.items() if isinstance(v, str | int | float | dict | list)},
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


def _sorted_samples(path: Path, beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray):
    wrapped = np.mod(beta, 2 * np.pi)
    order = np.argsort(wrapped)
    b = wrapped[order]
    gaps = np.diff(np.append(b, b[0] + 2 * np.pi))
    if np.any(gaps <= 1e-12):
        i = int(np.flatnonzero(gaps <= 1e-12)[0])
        raise ValueError(f"{path}: the angle {math.degrees(b[i]):.9g} deg appears twice (modulo 360 deg)")
    return b, c_t[order], c_q[order]
