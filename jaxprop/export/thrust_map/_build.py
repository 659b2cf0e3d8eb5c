"""Building a thrust map: the propeller or thruster it is for, its grid axes, and the exact inverse at the nodes.

The exact inverse (`jaxprop.propeller.inverse`) is compiled once per structure and (padded) size; `tabulate`
evaluates it at the nodes and at the sub-grid of every cell in one call, and hands the sub-grid errors to `_error`.
"""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ..._core import HANDEDNESS, Handedness
from ...propeller import Propeller, check_invertible, shaft_speed
from ...sim import Thruster, voltage_for_thrust
from .._common import check_choice, check_number, check_propeller_value, resolve_target
from ._error import interpolation_error
from ._map import ERROR_SUBDIVISIONS, _from_coordinate, bilinear, thrust_coordinate

# ---------------------------------------------------------------------------------------------------------------
# The exact inverse, compiled once per structure and (padded) size
# ---------------------------------------------------------------------------------------------------------------


@eqx.filter_jit
def _thruster_setpoints(thruster: Thruster, thrust, v_a):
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
    # On the host first: a model that is not monotone is refused with the inverse's ValueError (naming the model and
    # the angle) before anything is compiled.
    check_invertible(propeller)
    t, size = _padded(thrust)
    v, _ = _padded(v_a)
    if thruster is None:
        return {"shaft_speed": np.asarray(shaft_speed(propeller, t, v), dtype=float)[:size]}
    n, voltage, current = _thruster_setpoints(thruster, jnp.asarray(t), jnp.asarray(v))
    return {
        name: np.asarray(a, dtype=float)[:size]
        for name, a in (("shaft_speed", n), ("voltage", voltage), ("current", current))
    }


def _thrust(propeller: Propeller, n: np.ndarray, v_a: np.ndarray) -> np.ndarray:
    n_pad, size = _padded(n)
    v_pad, _ = _padded(v_a)
    return np.asarray(_propeller_thrust(propeller, jnp.asarray(n_pad), jnp.asarray(v_pad)), dtype=float)[:size]


# ---------------------------------------------------------------------------------------------------------------
# The grid and the target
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


def _target(
    model_or_source: Any,
    diameter: Any,
    rho: Any,
    handedness: Any,
    preset: Any = None,
) -> tuple[Propeller, Thruster | None, str]:
    if isinstance(model_or_source, Thruster | Propeller):
        for name, value in (("preset", preset), ("diameter", diameter), ("rho", rho), ("handedness", handedness)):
            if value is not None:
                raise ValueError(f"{name}: given a {type(model_or_source).__name__}, its own is used; leave {name} out")
    target = resolve_target(model_or_source)
    if target.thruster is not None:
        return target.thruster.propeller, target.thruster, "thruster"
    if target.propeller is not None:
        return target.propeller, None, "propeller"
    hand: Handedness = check_choice("handedness", handedness or "right", HANDEDNESS)
    if preset is not None:
        check_choice("preset", preset, ("t200",))
        if diameter is not None:
            raise ValueError("diameter: preset='t200' sets the diameter (0.076 m); leave one of them out")
        if rho is None:
            thruster = Thruster.t200(target.model, handedness=hand)
        else:
            thruster = Thruster.t200(target.model, handedness=hand, rho=check_propeller_value("rho", rho))
        return thruster.propeller, thruster, "T200 thruster preset (bollard-corrected, jaxprop.Thruster.t200)"
    if diameter is None:
        raise ValueError(
            "diameter: a coefficient model is no propeller; give diameter (m) for a bare propeller map "
            "(shaft speed only), or preset='t200' for the T200 thruster (CLI: --thruster t200)"
        )
    d = check_propeller_value("diameter", diameter)
    r = 1025.0 if rho is None else check_propeller_value("rho", rho)
    return Propeller(target.model, d, r, hand), None, "propeller"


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
    tables = {
        name: np.ascontiguousarray(a.reshape(shape)[::subdivisions, ::subdivisions]) for name, a in everything.items()
    }
    ii, jj = np.meshgrid(np.arange(t_fine.size), np.arange(v_fine.size), indexing="ij")
    off_node = (ii % subdivisions != 0) | (jj % subdivisions != 0)
    x = np.broadcast_to(x_fine[:, None], shape)[off_node]
    t, v = tt[off_node], vv[off_node]
    exact = {name: a.reshape(shape)[off_node] for name, a in everything.items()}
    errors = {name: bilinear(x_nodes, v_a, table, x, v) - exact[name] for name, table in tables.items()}
    n_interp = exact["shaft_speed"] + errors["shaft_speed"]
    errors["thrust"] = _thrust(propeller, n_interp, v) - t
    return tables, interpolation_error(
        propeller, errors, exact["shaft_speed"], (x, t, v), x_nodes, v_a, thrust_axis, subdivisions
    )
