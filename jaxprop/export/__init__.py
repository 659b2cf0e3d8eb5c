"""Export fitted models for other tools: tables (beta, open water, Fourier), C99 code, an FMI 2.0 FMU, and thrust
maps (the inverse thrust map on a grid, for embedded controllers).

`export(model_or_source, format, path, **options)` dispatches to the per-format functions below; every file is
written through the one output writer (`jaxprop.data.atomic_write`: never half-written; a directory as the target is
refused). Formats and their use in the target tools: docs/export.md. Conventions: docs/conventions.md.

The tables read back in the data layer, the one reader of each kind, so that every command takes them as a SOURCE:
`jaxprop.data.read_beta_table`, `jaxprop.data.read_open_water_table`, `jaxprop.data.read_fourier_table` (their
format tags `jaxprop.data.BETA_TABLE_FORMAT`, ...); thrust maps here (`read_thrust_map`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..models import TabulatedModel
from ._beta_table import export_beta_table
from ._c import export_c, generate_c
from ._common import check_finite_tree
from ._fmu import export_fmu, fmi_headers_folder
from ._fourier_table import export_fourier, fourier_coefficients
from ._open_water_table import export_open_water
from .thrust_map import THRUST_MAP_FORMAT, ThrustMap, default_thrust_range, export_thrust_map, read_thrust_map

__all__ = [
    "FORMATS",
    "THRUST_MAP_FORMAT",
    "TabulatedModel",
    "ThrustMap",
    "check_finite_tree",
    "default_thrust_range",
    "export",
    "export_beta_table",
    "export_c",
    "export_fmu",
    "export_fourier",
    "export_open_water",
    "export_thrust_map",
    "fmi_headers_folder",
    "fourier_coefficients",
    "generate_c",
    "read_thrust_map",
]

_WRITERS = {
    "beta-table": export_beta_table,
    "open-water": export_open_water,
    "fourier": export_fourier,
    "c": export_c,
    "fmu": export_fmu,
    "thrust-map": export_thrust_map,
}

#: The format names `export` accepts.
FORMATS: tuple[str, ...] = tuple(_WRITERS)


def export(model_or_source: Any, format: str, path: str | Path, **options: Any) -> Any:
    """Export `model_or_source` (a model, `Propeller`, `Thruster` or any source of `jaxprop.resolve`) in
    `format` (one of `FORMATS`) to `path`; `options` are the keyword arguments of the per-format function
    (`export_beta_table`, ...). Returns what that function returns (the path written)."""
    if format not in _WRITERS:
        raise ValueError(f"format must be one of {', '.join(FORMATS)}, got {format!r}")
    return _WRITERS[format](model_or_source, path, **options)
