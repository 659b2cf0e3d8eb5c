"""Writing and reading thrust maps: `export_thrust_map` (CSV in long format or JSON, with the conventions, units,
grid and stated error in the metadata) and `read_thrust_map` (back into a `ThrustMap`, through the table reading of
the data layer: `jaxprop.data.read_table_columns`, `jaxprop.data.read_table_json`).

What a thrust map is, its axes and its stated error: the `jaxprop.export.thrust_map` docstring; file format:
`jaxprop/export/_tables.py`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np

from ..._core import atomic_write_text, dumps_strict
from ...data import read_table_columns, read_table_json
from .._common import (
    CONVENTION,
    check_choice,
    check_finite_tree,
    check_integer,
    check_target,
    describe_model,
    model_summary,
    precision,
)
from .._tables import _csv_text, _flat_meta, _format_of
from ._build import _axis, _range, _target, default_thrust_range, tabulate
from ._map import (
    _COLUMNS,
    _MAX_COUNT,
    _MAX_NODES,
    _UNITS,
    DEFAULT_V_A_RANGE,
    ERROR_SUBDIVISIONS,
    THRUST_AXES,
    THRUST_MAP_FORMAT,
    ThrustMap,
)

__all__ = ["export_thrust_map", "read_thrust_map"]


def export_thrust_map(
    model_or_source: Any,
    path: str | Path,
    *,
    thrust_range: tuple[float, float] | None = None,
    v_a_range: tuple[float, float] = DEFAULT_V_A_RANGE,
    thrust_count: int = 41,
    v_a_count: int = 21,
    thrust_axis: Literal["linear", "sqrt"] = "linear",
    error_subdivisions: int = ERROR_SUBDIVISIONS,
    file_format: Literal["csv", "json"] | None = None,
    preset: Literal["t200"] | None = None,
    diameter: float | None = None,
    rho: float | None = None,
    handedness: Literal["right", "left"] | None = None,
) -> Path:
    """Write a thrust map: shaft speed n (rev/s) and, for a thruster, steady-state voltage V (V) and current i (A)
    for demanded thrust T (N) and advance speed v_a (m/s) on a rectangular grid (`jaxprop.export.thrust_map` docstring).

    `model_or_source`: a `Thruster` (n, V, i), a `Propeller` (n only), or a model or source of
    resolved `Source` (`jaxprop.resolve`) with either `diameter` (m: a propeller of
    that diameter, `rho` default 1025 kg/m^3, `handedness` default right) or `preset="t200"` (the T200 preset
    `Thruster.t200(model)`, `rho` default 1000 kg/m^3); a bare model with neither is refused (an export never
    invents a thruster).
    The model must be monotone in n (L, H, harmonic fits): an O-model (Wageningen Fourier series) is refused with
    the inverse's ValueError.

    Grid: `thrust_count` thrust nodes over `thrust_range` (N; default for a thruster +-its bollard thrust at its
    max voltage, `default_thrust_range`; required for a propeller), spaced uniformly in T (`thrust_axis="linear"`)
    or in sign(T) sqrt|T| (`"sqrt"`: far better next to T = v_a = 0; the map is then interpolated in that
    coordinate); `v_a_count` uniform nodes over `v_a_range` (m/s, default -2 to 2). An odd count over a symmetric
    range puts a node at 0. `error_subdivisions`: parts per cell side on which the stated error is measured.

    `file_format`: "csv" or "json", default from the suffix. CSV: long format, one row per node (`thrust_N,
    v_a_m_s, shaft_speed_rev_s[, voltage_V, current_A]`, v_a varying fastest) below `#` comment lines with the
    conventions, units and metadata; JSON: `axes` (`thrust_N`, `v_a_m_s`), `tables` (2-D arrays, `[i][j]` at
    `(thrust_N[i], v_a_m_s[j])`) and the metadata. Both state `interpolation_error` and read back with
    `read_thrust_map`.
    """
    path = check_target(path)
    fmt = _format_of(path, file_format)
    thrust_axis = check_choice("thrust_axis", thrust_axis, THRUST_AXES)
    nt = check_integer("thrust_count", thrust_count, 2, _MAX_COUNT)
    nv = check_integer("v_a_count", v_a_count, 2, _MAX_COUNT)
    if nt * nv > _MAX_NODES:
        raise ValueError(f"thrust_count x v_a_count = {nt * nv} nodes; at most {_MAX_NODES}")
    subdivisions = check_integer("error_subdivisions", error_subdivisions, 2, 16)
    v_lo, v_hi = _range("v_a_range", v_a_range)
    propeller, thruster, what = _target(model_or_source, diameter, rho, handedness, preset)
    if thrust_range is None:
        if thruster is None:
            raise ValueError("thrust_range: give it (low, high) in N for a propeller without a motor")
        t_lo, t_hi = default_thrust_range(thruster)
    else:
        t_lo, t_hi = _range("thrust_range", thrust_range)
    thrust = _axis(t_lo, t_hi, nt, thrust_axis)
    v_a = _axis(v_lo, v_hi, nv, "linear")
    tables, error = tabulate(propeller, thruster, thrust, v_a, thrust_axis, subdivisions)
    model = propeller.model
    meta: dict[str, Any] = {
        "format": THRUST_MAP_FORMAT,
        "what": what,
        "thrust_axis": thrust_axis,
        "interpolation": error["method"] + "; outside the grid, clamp the inputs to it",
        "thrust_count": nt,
        "v_a_count": nv,
        "thrust_range_N": [float(t_lo), float(t_hi)],
        "v_a_range_m_s": [float(v_lo), float(v_hi)],
        "units": {k: _UNITS[k] for k in ("thrust", "v_a", *tables)},
        "precision": precision(),
        "convention": {
            **CONVENTION,
            "inverse": "shaft_speed: the unique n with T(n, v_a) = thrust (jaxprop.propeller.shaft_speed); n > 0 is "
            "ahead rotation for a right-handed propeller",
            "steady_state": "voltage V = k omega + R i, current i = (Q(n, v_a) + tau_f(omega)) / k, omega = 2 pi n; "
            "V and i signed like n (jaxprop.sim.voltage_for_thrust)",
        },
        "model": describe_model(model),
        "propeller": {
            "diameter_m": float(propeller.diameter),
            "rho_kg_m3": float(propeller.rho),
            "handedness": propeller.handedness,
        },
    }
    if thruster is not None:
        m = thruster.motor
        beyond = int(np.sum(np.abs(tables["voltage"]) > float(m.max_voltage)))
        meta["motor"] = {
            "resistance_ohm": float(m.resistance),
            "torque_constant_N_m_per_A": float(m.torque_constant),
            "viscous_friction_N_m_s": float(m.viscous_friction),
            "coulomb_friction_N_m": float(m.coulomb_friction),
            "coulomb_speed_rad_s": float(m.coulomb_speed),
            "max_voltage_V": float(m.max_voltage),
        }
        meta["nodes_beyond_max_voltage"] = beyond
    meta["interpolation_error"] = error
    check_finite_tree("metadata", meta)
    check_finite_tree("tables", list(tables.values()))
    if fmt == "json":
        doc = {
            **meta,
            "layout": "tables[name][i][j] at (axes.thrust_N[i], axes.v_a_m_s[j])",
            "axes": {"thrust_N": thrust.tolist(), "v_a_m_s": v_a.tolist()},
            "tables": {_COLUMNS[name]: table.tolist() for name, table in tables.items()},
        }
        return atomic_write_text(path, dumps_strict(doc))
    shown = ", ".join(f"{_COLUMNS[k]} ({_UNITS[k]})" for k in ("thrust", "v_a", *tables))
    interp = error
    comments = [
        f"Thrust map of the {what} with the {model_summary(model)}: the inverse thrust map on a grid.",
        f"Columns and units: {shown}; one row per node, v_a varying fastest.",
        "Signs (docs/conventions.md): thrust > 0 pushes the vessel ahead; n, V and i are signed (n > 0 is ahead "
        "rotation of a right-handed propeller).",
        f"Grid of {nt} thrust nodes ({thrust_axis} axis) by {nv} v_a nodes; interpolate {interp['method']}.",
        f"Stated error (max abs): n {interp['shaft_speed']['max_abs']:.3g} rev/s, thrust "
        f"{interp['thrust']['max_abs']:.3g} N (metadata line interpolation_error). Read with "
        "jaxprop.export.read_thrust_map.",
    ]
    columns = [_COLUMNS[k] for k in ("thrust", "v_a", *tables)]
    tt, vv = np.meshgrid(thrust, v_a, indexing="ij")
    values = np.stack([tt.ravel(), vv.ravel(), *(t.ravel() for t in tables.values())], axis=1)
    return atomic_write_text(path, _csv_text(comments, _flat_meta(meta), columns, values))


# ---------------------------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------------------------


def _check_axis(path: Path, name: str, values: np.ndarray) -> np.ndarray:
    if values.ndim != 1 or values.size < 2:
        raise ValueError(f"{path}: axis {name!r} must list at least 2 values")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"{path}: axis {name!r} must be finite")
    if np.any(np.diff(values) <= 0):
        raise ValueError(f"{path}: axis {name!r} must be strictly increasing")
    return values


def _grid_from_rows(path: Path, columns: dict[str, np.ndarray], names: list[str]):
    """Axes and 2-D tables from long-format columns (any row order; every node exactly once)."""
    t_col, v_col = columns[_COLUMNS["thrust"]], columns[_COLUMNS["v_a"]]
    thrust, v_a = np.unique(t_col), np.unique(v_col)
    if t_col.size != thrust.size * v_a.size:
        raise ValueError(
            f"{path}: {t_col.size} rows do not form a full grid of {thrust.size} thrust by {v_a.size} v_a values"
        )
    i, j = np.searchsorted(thrust, t_col), np.searchsorted(v_a, v_col)
    seen = np.zeros((thrust.size, v_a.size), dtype=bool)
    seen[i, j] = True
    if not seen.all():
        k = np.argwhere(~seen)[0]
        raise ValueError(f"{path}: no row for thrust {thrust[k[0]]:g} N, v_a {v_a[k[1]]:g} m/s (a node repeats)")
    tables = {}
    for name in names:
        table = np.empty((thrust.size, v_a.size))
        table[i, j] = columns[_COLUMNS[name]]
        tables[name] = table
    return thrust, v_a, tables


def read_thrust_map(path: str | Path) -> ThrustMap:
    """Read a thrust map written by `export_thrust_map` (CSV or JSON, by suffix) into a `ThrustMap`, whose
    `shaft_speed(T, v_a)` (and `voltage`, `current`) interpolate it bilinearly as stated in its metadata."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".json":
        doc = read_table_json(path)
        meta = {k: v for k, v in doc.items() if k not in ("axes", "tables")}
        axes, raw = doc.get("axes"), doc.get("tables")
        if not isinstance(axes, dict) or not isinstance(raw, dict):
            raise ValueError(f"{path}: a thrust map needs the objects 'axes' and 'tables'")
        axis_values = {}
        for key in ("thrust", "v_a"):
            if _COLUMNS[key] not in axes:
                raise ValueError(f"{path}: missing axis 'axes.{_COLUMNS[key]}'")
            axis_values[key] = _numbers(path, f"axes.{_COLUMNS[key]}", axes[_COLUMNS[key]])
        thrust = _check_axis(path, _COLUMNS["thrust"], axis_values["thrust"])
        v_a = _check_axis(path, _COLUMNS["v_a"], axis_values["v_a"])
        tables = {}
        for name in ("shaft_speed", "voltage", "current"):
            if _COLUMNS[name] in raw:
                table = _numbers(path, f"tables.{_COLUMNS[name]}", raw[_COLUMNS[name]])
                if table.shape != (thrust.size, v_a.size):
                    raise ValueError(
                        f"{path}: 'tables.{_COLUMNS[name]}' has shape {table.shape}, the axes give "
                        f"({thrust.size}, {v_a.size})"
                    )
                tables[name] = table
    elif suffix == ".csv":
        columns, meta = read_table_columns(path)
        for key in ("thrust", "v_a", "shaft_speed"):
            if _COLUMNS[key] not in columns:
                raise ValueError(f"{path}: missing column {_COLUMNS[key]!r}")
        names = [k for k in ("shaft_speed", "voltage", "current") if _COLUMNS[k] in columns]
        thrust, v_a, tables = _grid_from_rows(path, columns, names)
        _check_axis(path, _COLUMNS["thrust"], thrust)
        _check_axis(path, _COLUMNS["v_a"], v_a)
    else:
        raise ValueError(f"{path}: a thrust map must be a .csv or .json file")
    if meta.get("format") != THRUST_MAP_FORMAT:
        raise ValueError(f"{path}: metadata 'format' must be {THRUST_MAP_FORMAT!r}, got {meta.get('format')!r}")
    if "shaft_speed" not in tables:
        raise ValueError(f"{path}: missing table {_COLUMNS['shaft_speed']!r}")
    for name, table in tables.items():
        if not np.all(np.isfinite(table)):
            raise ValueError(f"{path}: table {_COLUMNS[name]!r} must be finite")
    thrust_axis = meta.get("thrust_axis")
    if thrust_axis not in THRUST_AXES:
        raise ValueError(f"{path}: metadata 'thrust_axis' must be one of {', '.join(THRUST_AXES)}, got {thrust_axis!r}")
    error = meta.get("interpolation_error")
    return ThrustMap(thrust, v_a, thrust_axis, tables, error if isinstance(error, dict) else None, meta)


def _numbers(path: Path, key: str, value: Any) -> np.ndarray:
    """A list (or list of lists) of finite numbers as a float array; a ValueError names `key` otherwise."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: field {key!r} must be a (nested) list of numbers of regular shape") from None
    if array.dtype != float or array.size == 0 or not np.all(np.isfinite(array)):
        raise ValueError(f"{path}: field {key!r} must be a non-empty (nested) list of finite numbers")
    if any(isinstance(x, bool) for x in np.asarray(value, dtype=object).ravel()):
        raise ValueError(f"{path}: field {key!r} must hold numbers, not booleans")
    return array
