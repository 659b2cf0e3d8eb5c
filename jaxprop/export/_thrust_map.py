"""Thrust maps: lookup tables of the inverse thrust map for embedded controllers, written and read back.

A thrust map tabulates, on a rectangular grid of demanded thrust T (N) and advance speed v_a (m/s), the shaft speed
n (rev/s) with `T(n, v_a) = T` (`jaxprop.inverse.shaft_speed`) and, for a thruster, the steady-state motor voltage V
(V) and current i (A) (`jaxprop.inverse.voltage_for_thrust`). A controller looks up n (or V) by bilinear
interpolation. Conventions (docs/conventions.md): T > 0 pushes the vessel ahead, n, V and i are signed (n > 0 is ahead
rotation of a right-handed propeller; V and i are signed like n).

**The origin.** Along v_a = 0 the inverse is `n = sign(T) sqrt(|T| / c)`, not differentiable at T = 0, so bilinear
interpolation in T is least accurate in the cells next to (T, v_a) = (0, 0). With `thrust_axis="sqrt"` the nodes are
uniform in `u = sign(T) sqrt|T|` and the table is interpolated bilinearly in (u, v_a): n is then exactly linear in u
along v_a = 0 (on either side of u = 0, a node when the range is symmetric and the count odd), and the map is
homogeneous of degree 1 in (u, v_a) (`T(l n, l v_a) = l^2 T(n, v_a)`), so the cells at the origin are no worse than the
others. docs/export.md ("Thrust maps") gives measured errors for both axes.

**The stated error.** Every map states, in its metadata (`interpolation_error`), the error of its own bilinear
interpolant, measured against the exact inverse on a sub-grid of every cell (`ERROR_SUBDIVISIONS` parts per side in
the interpolation coordinates: the cell centres, the edge midpoints and the points between): the max abs and rms error
of each table, where the max occurs, and the thrust error `T(n_interp, v_a) - T` of the interpolated shaft speed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._io import atomic_write_text, dumps_strict
from ..propeller import Propeller
from ..thruster import Thruster
from ._common import (
    CONVENTION,
    check_choice,
    check_integer,
    check_number,
    check_target,
    describe_model,
    model_summary,
    precision,
    resolve_target,
)
from ._tables import _csv_text, _flat_meta, _format_of, _read_csv_columns, _read_json_doc

__all__ = ["ERROR_SUBDIVISIONS", "THRUST_AXES", "THRUST_MAP_FORMAT", "ThrustMap", "export_thrust_map",
           "read_thrust_map"]  # fmt: skip

THRUST_MAP_FORMAT = "jaxprop-thrust-map-1"
#: Parts per cell side of the sub-grid on which the stated interpolation error is measured (in the interpolation
#: coordinates): the cell centres, the edge midpoints and the points between. Not the centres alone: the error of
#: linear interpolation of sqrt (the map at the origin) is largest at 1/4 of the cell. Measured on 10^5 random points
#: of the default grids (docs/export.md): with 4 parts the max between the sampled points exceeded the stated max by
#: up to 10 %, with 8 it stayed below it.
ERROR_SUBDIVISIONS = 8
#: The thrust-axis spacings: nodes uniform in T, or in sign(T) sqrt|T| (the table then interpolated in the latter).
THRUST_AXES = ("linear", "sqrt")
#: Column names of the CSV (long format) and the JSON table keys, with their units.
_COLUMNS = {"thrust": "thrust_N", "v_a": "v_a_m_s", "shaft_speed": "shaft_speed_rev_s", "voltage": "voltage_V",
            "current": "current_A"}  # fmt: skip
_UNITS = {"thrust": "N", "v_a": "m/s", "shaft_speed": "rev/s", "voltage": "V", "current": "A"}
_MAX_COUNT = 4001
_MAX_NODES = 10**6
#: The default advance-speed range in m/s (an ROV or AUV thruster's working range, astern included).
DEFAULT_V_A_RANGE = (-2.0, 2.0)


# ---------------------------------------------------------------------------------------------------------------
# Interpolation (NumPy; the same code states the error and reads the map back)
# ---------------------------------------------------------------------------------------------------------------


def thrust_coordinate(thrust: ArrayLike, thrust_axis: str) -> np.ndarray:
    """The interpolation coordinate of thrust `thrust` (N): T itself (`"linear"`) or `sign(T) sqrt|T|` in sqrt(N)
    (`"sqrt"`)."""
    t = np.asarray(thrust, dtype=float)
    return t if thrust_axis == "linear" else np.sign(t) * np.sqrt(np.abs(t))


def _from_coordinate(u: np.ndarray, thrust_axis: str) -> np.ndarray:
    return u if thrust_axis == "linear" else np.sign(u) * u * u


def bilinear(x_nodes: np.ndarray, y_nodes: np.ndarray, table: np.ndarray, x: ArrayLike, y: ArrayLike) -> np.ndarray:
    """Bilinear interpolation of `table[i, j]` (given at `(x_nodes[i], y_nodes[j])`, both strictly increasing) at
    `(x, y)` (broadcast). Points outside the grid are clamped to it (the table's edge values: saturation)."""
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    x = np.clip(x, x_nodes[0], x_nodes[-1])
    y = np.clip(y, y_nodes[0], y_nodes[-1])
    i = np.clip(np.searchsorted(x_nodes, x, side="right") - 1, 0, x_nodes.size - 2)
    j = np.clip(np.searchsorted(y_nodes, y, side="right") - 1, 0, y_nodes.size - 2)
    t = (x - x_nodes[i]) / (x_nodes[i + 1] - x_nodes[i])
    s = (y - y_nodes[j]) / (y_nodes[j + 1] - y_nodes[j])
    return (1 - t) * ((1 - s) * table[i, j] + s * table[i, j + 1]) + t * ((1 - s) * table[i + 1, j] +
                                                                           s * table[i + 1, j + 1])  # fmt: skip


@dataclasses.dataclass(frozen=True, eq=False)
class ThrustMap:
    """A thrust map (`export_thrust_map`), read back by `read_thrust_map`.

    - `thrust`: the thrust nodes in N, strictly increasing (shape `(N_T,)`).
    - `v_a`: the advance-speed nodes in m/s, strictly increasing (shape `(N_v,)`).
    - `thrust_axis`: `"linear"` (interpolated in T) or `"sqrt"` (nodes uniform in, and interpolated in,
      `sign(T) sqrt|T|`).
    - `tables`: `"shaft_speed"` (rev/s) and, for a thruster, `"voltage"` (V) and `"current"` (A): arrays of shape
      `(N_T, N_v)`, `tables[name][i, j]` at `(thrust[i], v_a[j])`.
    - `stated_error`: the file's `interpolation_error` (see the module docstring), or None.
    - `metadata`: the file's metadata (format, conventions, model, propeller, motor, ...).
    """

    thrust: np.ndarray
    v_a: np.ndarray
    thrust_axis: str
    tables: Mapping[str, np.ndarray]
    stated_error: dict[str, Any] | None
    metadata: dict[str, Any]

    def interpolate(self, name: str, thrust: ArrayLike, v_a: ArrayLike) -> np.ndarray:
        """The table `name` interpolated bilinearly (in the coordinates of `thrust_axis`) at demanded thrust
        `thrust` (N) and advance speed `v_a` (m/s), broadcast; outside the grid the inputs are clamped to it."""
        if name not in self.tables:
            raise ValueError(f"ThrustMap: no {name!r} table (this map has {', '.join(self.tables)})")
        x_nodes = thrust_coordinate(self.thrust, self.thrust_axis)
        x = thrust_coordinate(np.clip(np.asarray(thrust, dtype=float), self.thrust[0], self.thrust[-1]),
                              self.thrust_axis)  # fmt: skip
        return bilinear(x_nodes, self.v_a, self.tables[name], x, v_a)

    def shaft_speed(self, thrust: ArrayLike, v_a: ArrayLike) -> np.ndarray:
        """The shaft speed n in rev/s (signed) for demanded thrust `thrust` (N) at advance speed `v_a` (m/s), by
        bilinear interpolation of the table (within the stated error inside the grid; clamped outside)."""
        return self.interpolate("shaft_speed", thrust, v_a)

    def voltage(self, thrust: ArrayLike, v_a: ArrayLike) -> np.ndarray:
        """The steady-state motor voltage in V (signed like n); thruster maps only."""
        return self.interpolate("voltage", thrust, v_a)

    def current(self, thrust: ArrayLike, v_a: ArrayLike) -> np.ndarray:
        """The steady-state armature current in A (signed like n); thruster maps only."""
        return self.interpolate("current", thrust, v_a)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready summary: axes (ranges and counts), table names, the stated error and the metadata."""
        return {
            "thrust_axis": self.thrust_axis,
            "thrust_N": [float(self.thrust[0]), float(self.thrust[-1]), int(self.thrust.size)],
            "v_a_m_s": [float(self.v_a[0]), float(self.v_a[-1]), int(self.v_a.size)],
            "tables": list(self.tables),
            "stated_error": self.stated_error,
            "metadata": self.metadata,
        }


# ---------------------------------------------------------------------------------------------------------------
# The exact inverse, compiled once per structure and (padded) size
# ---------------------------------------------------------------------------------------------------------------


@eqx.filter_jit
def _thruster_setpoints(thruster: Thruster, thrust, v_a):
    from ..inverse import voltage_for_thrust

    s = voltage_for_thrust(thruster, thrust, v_a)
    return s.shaft_speed, s.voltage, s.current


@eqx.filter_jit
def _propeller_thrust(propeller: Propeller, n, v_a):
    return propeller.thrust(n, v_a)


def _padded(values: np.ndarray) -> tuple[np.ndarray, int]:
    """`values` padded with zeros to a power of two (at least 256), so that maps of similar size share one compiled
    inverse; zeros are (T, v_a) = (0, 0), where the inverse is n = 0 at once."""
    size = values.size
    padded = max(256, 1 << max(0, size - 1).bit_length())
    return np.concatenate([values, np.zeros(padded - size)]), size


def _exact(propeller: Propeller, thruster: Thruster | None, thrust: np.ndarray, v_a: np.ndarray) -> dict[str, Any]:
    """The exact inverse at the points `(thrust, v_a)` (1-D): shaft speed, and voltage and current for a thruster."""
    from ..inverse import check_invertible, shaft_speed

    # On the host first: a model that is not monotone is refused with the inverse's ValueError (naming the model and
    # the angle) before anything is compiled.
    check_invertible(propeller)
    t, size = _padded(thrust)
    v, _ = _padded(v_a)
    if thruster is None:
        return {"shaft_speed": np.asarray(shaft_speed(propeller, t, v), dtype=float)[:size]}
    n, voltage, current = _thruster_setpoints(thruster, jnp.asarray(t), jnp.asarray(v))
    return {name: np.asarray(a, dtype=float)[:size] for name, a in
            (("shaft_speed", n), ("voltage", voltage), ("current", current))}  # fmt: skip


def _thrust(propeller: Propeller, n: np.ndarray, v_a: np.ndarray) -> np.ndarray:
    n_pad, size = _padded(n)
    v_pad, _ = _padded(v_a)
    return np.asarray(_propeller_thrust(propeller, jnp.asarray(n_pad), jnp.asarray(v_pad)), dtype=float)[:size]


# ---------------------------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------------------------


def _range(name: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ValueError(f"{name} must be a pair (low, high), got {value!r}")
    lo = check_number(f"{name}[0]", value[0])
    hi = check_number(f"{name}[1]", value[1])
    if not hi > lo:
        raise ValueError(f"{name} must have low < high, got ({lo:g}, {hi:g})")
    return lo, hi


def _axis(lo: float, hi: float, count: int, spacing: str) -> np.ndarray:
    """`count` nodes from lo to hi uniform in the coordinate of `spacing`; ends exact, a node near 0 set to 0."""
    a, b = thrust_coordinate(lo, spacing), thrust_coordinate(hi, spacing)
    u = np.linspace(float(a), float(b), count)
    u[np.abs(u) <= 1e-12 * max(abs(float(a)), abs(float(b)))] = 0.0
    nodes = _from_coordinate(u, spacing)
    nodes[0], nodes[-1] = lo, hi
    if np.any(np.diff(nodes) <= 0):
        raise ValueError(f"the axis from {lo:g} to {hi:g} with {count} nodes has repeated nodes; use fewer")
    return nodes


def _refine(nodes: np.ndarray, parts: int) -> np.ndarray:
    """`nodes` with `parts - 1` equally spaced points inserted in every interval (the nodes kept exactly)."""
    frac = np.arange(parts) / parts
    inner = nodes[:-1, None] + np.diff(nodes)[:, None] * frac[None, :]
    return np.append(inner.ravel(), nodes[-1])


def _round_down(x: float, digits: int = 3) -> float:
    """`x` > 0 rounded down to `digits` significant digits (a default range endpoint that the thruster reaches)."""
    scale = 10.0 ** (math.floor(math.log10(x)) - digits + 1)
    return math.floor(x / scale * (1 + 1e-12)) * scale


def default_thrust_range(thruster: Thruster) -> tuple[float, float]:
    """`(-T_b, T_b)` in N, T_b the bollard thrust (v_a = 0) at the steady shaft speed at the motor's `max_voltage`,
    rounded down to 3 significant digits (51.5 N for the T200 preset of the B4-70 P/D 1.4 fit: 16 V)."""
    v_max = float(thruster.motor.max_voltage)
    n = thruster.steady_speed(v_max, 0.0)
    t_b = abs(float(thruster.propeller.thrust(n, 0.0)))
    if not (math.isfinite(t_b) and t_b > 0):
        raise ValueError(f"thrust_range: the thruster's bollard thrust at {v_max:g} V is {t_b:g} N; give thrust_range")
    t_b = _round_down(t_b)
    return -t_b, t_b


def _stats(err: np.ndarray, thrust: np.ndarray, v_a: np.ndarray, unit: str) -> dict[str, Any]:
    k = int(np.argmax(np.abs(err)))
    return {"unit": unit, "max_abs": float(np.abs(err[k])), "rms": float(np.sqrt(np.mean(err * err))),
            "at": {"thrust_N": float(thrust[k]), "v_a_m_s": float(v_a[k])}}  # fmt: skip


def _around_zero(nodes: np.ndarray) -> tuple[float, float] | None:
    """The interval of the cells that touch 0 (both cells beside a node at 0, or the one cell containing 0), or None
    if 0 is outside the axis."""
    if not nodes[0] <= 0.0 <= nodes[-1]:
        return None
    k = np.flatnonzero(nodes == 0.0)
    if k.size:
        return float(nodes[max(k[0] - 1, 0)]), float(nodes[min(k[0] + 1, nodes.size - 1)])
    i = int(np.searchsorted(nodes, 0.0) - 1)
    return float(nodes[i]), float(nodes[i + 1])


def _steepness(propeller: Propeller, thrust: float, v_a: float, n: float) -> dict[str, float]:
    """Where the map is steep: the advance angle beta (deg), the section inflow speed r (m/s) and `g(beta)` at the
    point, with `dT/dn = 0.5 rho A 0.7 pi D r g(beta)` (in N s, signed by the handedness): small near the origin
    (r -> 0) and where the model's monotonicity margin g is small."""
    from .._conventions import BLADE_SPEED_FACTOR, rotation_sign
    from ..constraints import monotonicity_criterion

    x = rotation_sign(propeller.handedness) * BLADE_SPEED_FACTOR * float(propeller.diameter) * n
    beta = math.atan2(v_a, x)
    g = float(monotonicity_criterion(propeller.model, jnp.asarray(beta)))
    scale = 0.5 * float(propeller.rho) * float(propeller.disk_area) * BLADE_SPEED_FACTOR * float(propeller.diameter)
    return {"beta_deg": math.degrees(beta), "r_m_s": math.hypot(x, v_a), "g": g,
            "dT_dn_N_s": scale * math.hypot(x, v_a) * g}  # fmt: skip


def tabulate(
    propeller: Propeller,
    thruster: Thruster | None,
    thrust: np.ndarray,
    v_a: np.ndarray,
    thrust_axis: str,
    subdivisions: int = ERROR_SUBDIVISIONS,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """`(tables, error)`: the exact inverse at the nodes `thrust` x `v_a` (arrays of shape (N_T, N_v)), and the error
    of their bilinear interpolant against the exact inverse on `subdivisions` parts per cell side (in the
    interpolation coordinates, nodes excluded): max abs and rms per table, where the max is, and the thrust error
    `T(n_interp, v_a) - T` in N of the interpolated shaft speed; the max abs of each separately in the cells next to
    (T, v_a) = (0, 0) (`next_to_origin`) and in the others (`away_from_origin`). One evaluation of the inverse for
    the nodes and the sub-grid together."""
    x_nodes = thrust_coordinate(thrust, thrust_axis)
    x_fine = _refine(x_nodes, subdivisions)
    t_fine = _from_coordinate(x_fine, thrust_axis)
    t_fine[::subdivisions] = thrust  # the nodes exactly as tabulated (not through the coordinate and back)
    v_fine = _refine(v_a, subdivisions)
    tt, vv = np.meshgrid(t_fine, v_fine, indexing="ij")
    everything = _exact(propeller, thruster, tt.ravel(), vv.ravel())
    shape = (t_fine.size, v_fine.size)
    tables = {name: np.ascontiguousarray(a.reshape(shape)[::subdivisions, ::subdivisions])
              for name, a in everything.items()}  # fmt: skip
    ii, jj = np.meshgrid(np.arange(t_fine.size), np.arange(v_fine.size), indexing="ij")
    off_node = (ii % subdivisions != 0) | (jj % subdivisions != 0)
    x = np.broadcast_to(x_fine[:, None], shape)[off_node]
    t, v = tt[off_node], vv[off_node]
    exact = {name: a.reshape(shape)[off_node] for name, a in everything.items()}
    out: dict[str, Any] = {
        "method": f"bilinear in ({'T' if thrust_axis == 'linear' else 'sign(T) sqrt|T|'}, v_a)",
        "measured_on": f"{subdivisions} x {subdivisions} parts of every cell in the interpolation coordinates (cell "
        "centres, edge midpoints and the points between), nodes excluded, against the exact inverse; rms over these "
        "points (uniform in the interpolation coordinates)",
        "points": int(t.size),
    }
    errors = {}
    for name, table in tables.items():
        got = bilinear(x_nodes, v_a, table, x, v)
        errors[name] = got - exact[name]
        out[name] = _stats(errors[name], t, v, _UNITS[name])
    n_interp = exact["shaft_speed"] + errors["shaft_speed"]
    errors["thrust"] = _thrust(propeller, n_interp, v) - t
    out["thrust"] = {"what": "T(n_interp, v_a) - T, the thrust error of the interpolated shaft speed",
                     **_stats(errors["thrust"], t, v, "N")}  # fmt: skip
    x_zero, v_zero = _around_zero(x_nodes), _around_zero(v_a)
    if x_zero is not None and v_zero is not None:
        near = (x >= x_zero[0]) & (x <= x_zero[1]) & (v >= v_zero[0]) & (v <= v_zero[1])
        t_zero = tuple(float(_from_coordinate(np.asarray(a), thrust_axis)) for a in x_zero)
        out["next_to_origin"] = {
            "cells": {"thrust_N": list(t_zero), "v_a_m_s": list(v_zero)},
            "max_abs": {name: float(np.max(np.abs(e[near]))) for name, e in errors.items()},
        }
        if not near.all():
            out["away_from_origin"] = {"max_abs": {name: float(np.max(np.abs(e[~near]))) for name, e in errors.items()}}
    worst = out["shaft_speed"]["at"]
    k = int(np.argmax(np.abs(errors["shaft_speed"])))
    steep = _steepness(propeller, worst["thrust_N"], worst["v_a_m_s"], float(exact["shaft_speed"][k]))
    out["shaft_speed"]["steepness_at_max"] = steep
    where = (f"T = {worst['thrust_N']:.4g} N, v_a = {worst['v_a_m_s']:.4g} m/s (beta = {steep['beta_deg']:.1f} deg, "
             f"r = {steep['r_m_s']:.3g} m/s, g = {steep['g']:.3g})")  # fmt: skip
    # The map is steep where dT/dn = 0.5 rho A 0.7 pi D r g(beta) is small: at low section speed r (next to T = 0 at
    # low |v_a|, and at the origin itself, where n ~ sqrt|T|) and where g is small.
    low_speed = x_zero is not None and abs(float(x[k])) <= 2.0 * (x_zero[1] - x_zero[0])
    if thrust_axis == "linear" and low_speed:
        advice = (f"The largest shaft-speed error is near T = 0, at {where}: n ~ sign(T) sqrt|T| at v_a = 0 and n "
                  "is steep in T at low speed. Use thrust_axis 'sqrt' (nodes uniform in sign(T) sqrt|T|; an odd "
                  "count over a symmetric range puts a node at 0) or a finer thrust grid near 0.")  # fmt: skip
    else:
        advice = (f"The largest shaft-speed error is at {where}, where n is steepest in T (dT/dn = 0.5 rho A 0.7 pi "
                  "D r g(beta) is small): a finer grid there reduces it (as h^2 where the map is smooth).")  # fmt: skip
    out["recommendation"] = advice
    return tables, out


def _target(model_or_source: Any, scaling: str, diameter: Any, rho: Any, handedness: Any):
    if isinstance(model_or_source, Thruster | Propeller):
        for name, value in (("diameter", diameter), ("rho", rho), ("handedness", handedness)):
            if value is not None:
                raise ValueError(f"{name}: given a {type(model_or_source).__name__}, its own is used; leave {name} out")
    target = resolve_target(model_or_source, scaling)
    if target.thruster is not None:
        return target.propeller, target.thruster, "thruster"
    if target.propeller is not None:
        return target.propeller, None, "propeller"
    hand = check_choice("handedness", handedness or "right", ("right", "left"))
    if diameter is None:
        if rho is not None:
            thruster = Thruster.t200(target.model, handedness=hand, rho=check_number("rho", rho, 0.0, strict_low=True))
        else:
            thruster = Thruster.t200(target.model, handedness=hand)
        return thruster.propeller, thruster, "T200 thruster preset (bollard-corrected, jaxprop.Thruster.t200)"
    d = check_number("diameter", diameter, 0.0, strict_low=True)
    r = 1025.0 if rho is None else check_number("rho", rho, 0.0, strict_low=True)
    return Propeller(target.model, d, r, hand), None, "propeller"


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
    scaling: Literal["plain", "published"] = "plain",
    diameter: float | None = None,
    rho: float | None = None,
    handedness: Literal["right", "left"] | None = None,
) -> Path:
    """Write a thrust map: shaft speed n (rev/s) and, for a thruster, steady-state voltage V (V) and current i (A)
    for demanded thrust T (N) and advance speed v_a (m/s) on a rectangular grid (module docstring).

    `model_or_source`: a `Thruster` (n, V, i), a `Propeller` (n only), or a model or source of
    `jaxprop.sources.resolve` (`scaling` applies to Fourier CSV sources): with `diameter` (m) a propeller of that
    diameter (`rho` default 1025 kg/m^3, `handedness` default right), else the T200 preset `Thruster.t200(model)`.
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
    thrust_axis = check_choice("thrust_axis", thrust_axis, THRUST_AXES)  # type: ignore[assignment]
    nt = check_integer("thrust_count", thrust_count, 2, _MAX_COUNT)
    nv = check_integer("v_a_count", v_a_count, 2, _MAX_COUNT)
    if nt * nv > _MAX_NODES:
        raise ValueError(f"thrust_count x v_a_count = {nt * nv} nodes; at most {_MAX_NODES}")
    subdivisions = check_integer("error_subdivisions", error_subdivisions, 2, 16)
    v_lo, v_hi = _range("v_a_range", v_a_range)
    propeller, thruster, what = _target(model_or_source, scaling, diameter, rho, handedness)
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
            "inverse": "shaft_speed: the unique n with T(n, v_a) = thrust (jaxprop.inverse.shaft_speed); n > 0 is "
            "ahead rotation for a right-handed propeller",
            "steady_state": "voltage V = k omega + R i, current i = (Q(n, v_a) + tau_f(omega)) / k, omega = 2 pi n; "
            "V and i signed like n (jaxprop.inverse.voltage_for_thrust)",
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
        raise ValueError(f"{path}: {t_col.size} rows do not form a full grid of {thrust.size} thrust by {v_a.size} "
                         "v_a values")  # fmt: skip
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
        doc = _read_json_doc(path)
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
                    raise ValueError(f"{path}: 'tables.{_COLUMNS[name]}' has shape {table.shape}, the axes give "
                                     f"({thrust.size}, {v_a.size})")  # fmt: skip
                tables[name] = table
    elif suffix == ".csv":
        columns, meta = _read_csv_columns(path)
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
        raise ValueError(f"{path}: metadata 'thrust_axis' must be one of {', '.join(THRUST_AXES)}, got "
                         f"{thrust_axis!r}")  # fmt: skip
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
