"""The stated error of a thrust map: its bilinear interpolant against the exact inverse on a sub-grid of every
cell, where the error is largest, why (where the map is steep), and what to do about it (`jaxprop.export.thrust_map`
docstring, "The stated error").
"""

from __future__ import annotations

import math
from typing import Any

import jax.numpy as jnp
import numpy as np

from ..._core import BLADE_SPEED_FACTOR, rotation_sign
from ...models import monotonicity_criterion
from ...propeller import Propeller
from ._map import _UNITS, _from_coordinate


def _stats(err: np.ndarray, thrust: np.ndarray, v_a: np.ndarray, unit: str) -> dict[str, Any]:
    k = int(np.argmax(np.abs(err)))
    return {
        "unit": unit,
        "max_abs": float(np.abs(err[k])),
        "rms": float(np.sqrt(np.mean(err * err))),
        "at": {"thrust_N": float(thrust[k]), "v_a_m_s": float(v_a[k])},
    }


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
    x = rotation_sign(propeller.handedness) * BLADE_SPEED_FACTOR * float(propeller.diameter) * n
    beta = math.atan2(v_a, x)
    g = float(monotonicity_criterion(propeller.model, jnp.asarray(beta)))
    scale = 0.5 * float(propeller.rho) * float(propeller.disk_area) * BLADE_SPEED_FACTOR * float(propeller.diameter)
    return {
        "beta_deg": math.degrees(beta),
        "r_m_s": math.hypot(x, v_a),
        "g": g,
        "dT_dn_N_s": scale * math.hypot(x, v_a) * g,
    }


def interpolation_error(
    propeller: Propeller,
    errors: dict[str, np.ndarray],
    shaft_speed: np.ndarray,
    points: tuple[np.ndarray, np.ndarray, np.ndarray],
    x_nodes: np.ndarray,
    v_a: np.ndarray,
    thrust_axis: str,
    subdivisions: int,
) -> dict[str, Any]:
    """The `interpolation_error` metadata of a thrust map, from `errors`: interpolated minus exact value per table
    (its unit) and `"thrust"`, `T(n_interp, v_a) - T` in N, at the sub-grid `points = (x, thrust, v_a)` (x the
    thrust in the interpolation coordinate, thrust in N, v_a in m/s; nodes excluded), where the exact shaft speed is
    `shaft_speed` (rev/s). `x_nodes` and `v_a` are the grid axes (interpolation coordinate, m/s), `subdivisions`
    the parts per cell side of the sub-grid. Max abs and rms per table and where the max is; the max abs separately
    in the cells next to (T, v_a) = (0, 0) (`next_to_origin`) and in the others (`away_from_origin`); the
    steepness of the map at the largest shaft-speed error and a `recommendation`."""
    x, t, v = points
    out: dict[str, Any] = {
        "method": f"bilinear in ({'T' if thrust_axis == 'linear' else 'sign(T) sqrt|T|'}, v_a)",
        "measured_on": f"{subdivisions} x {subdivisions} parts of every cell in the interpolation coordinates (cell "
        "centres, edge midpoints and the points between), nodes excluded, against the exact inverse; rms over these "
        "points (uniform in the interpolation coordinates)",
        "points": int(t.size),
    }
    for name, err in errors.items():
        if name != "thrust":
            out[name] = _stats(err, t, v, _UNITS[name])
    out["thrust"] = {
        "what": "T(n_interp, v_a) - T, the thrust error of the interpolated shaft speed",
        **_stats(errors["thrust"], t, v, "N"),
    }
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
    steep = _steepness(propeller, worst["thrust_N"], worst["v_a_m_s"], float(shaft_speed[k]))
    out["shaft_speed"]["steepness_at_max"] = steep
    where = (
        f"T = {worst['thrust_N']:.4g} N, v_a = {worst['v_a_m_s']:.4g} m/s (beta = {steep['beta_deg']:.1f} deg, "
        f"r = {steep['r_m_s']:.3g} m/s, g = {steep['g']:.3g})"
    )
    # The map is steep where dT/dn = 0.5 rho A 0.7 pi D r g(beta) is small: at low section speed r (next to T = 0 at
    # low |v_a|, and at the origin itself, where n ~ sqrt|T|) and where g is small.
    low_speed = x_zero is not None and abs(float(x[k])) <= 2.0 * (x_zero[1] - x_zero[0])
    if thrust_axis == "linear" and low_speed:
        advice = (
            f"The largest shaft-speed error is near T = 0, at {where}: n ~ sign(T) sqrt|T| at v_a = 0 and n "
            "is steep in T at low speed. Use thrust_axis 'sqrt' (nodes uniform in sign(T) sqrt|T|; an odd "
            "count over a symmetric range puts a node at 0) or a finer thrust grid near 0."
        )
    else:
        advice = (
            f"The largest shaft-speed error is at {where}, where n is steepest in T (dT/dn = 0.5 rho A 0.7 pi "
            "D r g(beta) is small): a finer grid there reduces it (as h^2 where the map is smooth)."
        )
    out["recommendation"] = advice
    return out
