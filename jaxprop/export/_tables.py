"""The table files every exporter writes: CSV with `# key: value` metadata, and JSON.

Every table states its conventions in its metadata (docs/export.md, docs/conventions.md): CSV files in `# key: value`
comment lines before the header (the format of docs/data-formats.md, "User files"), JSON files in a `convention`
and a `model` object. Numbers are written with 17 significant digits, so that reading a table back gives the
exported float64 values exactly. The tables themselves: `_beta_table` (four-quadrant beta tables),
`_open_water_table` (open-water tables), `_fourier_table` (Fourier coefficients), `thrust_map/` (thrust maps); they
read back through the data layer, the one reader of each kind (`jaxprop.data.read_beta_table`,
`jaxprop.data.read_open_water_table`, `jaxprop.data.read_fourier_table`; thrust maps: `read_thrust_map`).
"""

from __future__ import annotations

import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ._common import check_choice, check_finite_tree, check_target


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
