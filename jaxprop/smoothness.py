"""Physics and smoothness checks: monotonicity, passivity, efficiency facts, and C^0/C^1/C^2 over an envelope.

Whether a model is fit for a second-order optimiser (the seed paper's motivation):

* Monotonicity in shaft speed, by the exact one-dimensional criterion of NOTES.md: at fixed v_a,
  `dT/dn = 0.5 rho A (0.7 pi D) r g(beta)` with `g = 2 C_T cos(beta) - C_T'(beta) sin(beta)`, so T increases with n
  for every v_a iff `g >= 0` for all beta (likewise Q with C_Q). Cross-checked on an n-v_a grid.
* Passivity: `T v_a - Q omega = -0.5 rho A r^3 c_D`, so the minimum of c_D over all angles decides.
* Smoothness, numerically, on a grid over the envelope: at each point the jumps of the value, the gradient and the
  Hessian across the point (between `p + h d` and `p - h d`, several directions d) are computed for two step sizes
  h and h/2. Where a quantity is continuous its jump shrinks with h; a jump that does not shrink (and is not at
  rounding level) marks a discontinuity. Autodiff gradients are compared with finite differences of values and
  autodiff Hessians with finite differences of autodiff gradients. NOTES.md predicts: the O-, H- and L-models are C^1
  but not C^2 at the origin (their Hessian is homogeneous of degree 0) and C^infinity elsewhere; the open-water model
  extended by symmetry jumps at n = 0.
"""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .coefficients import CoefficientModel
from .constraints import monotonicity, monotonicity_criterion, passivity
from .open_water import open_water_facts
from .propeller import Propeller

__all__ = [
    "check",
    "monotonicity",
    "monotonicity_criterion",
    "passivity",
    "smoothness",
]

# ---------------------------------------------------------------------------------------------------------------
# Smoothness over an envelope
# ---------------------------------------------------------------------------------------------------------------

_DIRECTIONS = np.array([[math.cos(a), math.sin(a)] for a in np.linspace(0, np.pi, 8, endpoint=False)])


@eqx.filter_jit
def _derivatives(prop: Propeller, x: jax.Array):
    """Values, Jacobians and Hessians of (T, Q) at the points x (shape (m, 2)): each function traced once."""

    def tq(p):
        return jnp.stack(prop.thrust_torque(p[0], p[1]))

    # Hessian forward-over-reverse (jax.hessian): forward-over-forward through the Fourier series' custom JVP runs
    # about 1000x slower on XLA:CPU.
    return jax.vmap(tq)(x), jax.vmap(jax.jacrev(tq))(x), jax.vmap(jax.hessian(tq))(x)


def _stencil(grid: np.ndarray, scale: np.ndarray, h: float) -> np.ndarray:
    """Evaluation points per grid point: the point itself, p +- s d for s in (h, h/2) and 8 directions d (scaled
    coordinates), and p +- h e_i for the finite differences: shape (len(grid), 1 + 32 + 4, 2)."""
    dirs = _DIRECTIONS * scale
    offsets = [np.zeros((1, 2))]
    for step in (h, 0.5 * h):
        offsets += [step * dirs, -step * dirs]
    e = np.diag(scale) * h
    offsets += [e, -e]
    offsets = np.concatenate(offsets)
    return grid[:, None, :] + offsets[None, :, :]


def smoothness(
    prop: Propeller,
    n_max: float = 30.0,
    v_max: float = 2.0,
    points: int = 41,
    step: float = 1e-4,
    tol: float = 1e-8,
) -> dict[str, Any]:
    """C^0, C^1 and C^2 of T(n, v_a) and Q(n, v_a) on a `points x points` grid over |n| <= n_max, |v_a| <= v_max
    (both axes include 0, so the origin and the axes are tested).

    At each grid point the jumps of the value, gradient and Hessian across the point are measured with steps `step`
    and `step / 2` (relative to n_max and v_max). A point fails C^k when the jump of its k-th derivative does not
    shrink with the step (ratio > 0.75) and exceeds `tol` times that derivative's largest size on the grid. Returns
    the verdicts (`continuous`, `c1`, `c2_except_origin`, `c2_at_origin`), the failing points, and the largest
    relative errors of autodiff gradients and Hessians against finite differences at the points that pass.
    """
    if points < 3 or points % 2 == 0:
        raise ValueError(f"smoothness: points must be odd and >= 3 (so that 0 is on both axes), got {points}")
    n_axis = np.linspace(-n_max, n_max, points)
    v_axis = np.linspace(-v_max, v_max, points)
    grid = np.stack(np.meshgrid(n_axis, v_axis, indexing="ij"), axis=-1).reshape(-1, 2)
    scale = np.array([n_max, v_max], dtype=float)
    stencil = _stencil(grid, scale, step)
    m = stencil.shape[1]
    v_all, g_all, h_all = (
        np.asarray(x).reshape(grid.shape[0], m, *np.shape(x)[1:])
        for x in _derivatives(prop, jnp.asarray(stencil.reshape(-1, 2)))
    )
    value, grad, hess = v_all[:, 0], g_all[:, 0], h_all[:, 0]
    k = len(_DIRECTIONS)

    def jump(a, first):
        # max over directions and over the components of (T, Q) and their derivative indices, per output (T, Q)
        d = a[:, first : first + k] - a[:, first + k : first + 2 * k]
        return np.max(np.abs(d).reshape(d.shape[0], k, 2, -1), axis=(1, 3))

    j1 = [jump(x, 1) for x in (v_all[..., None], g_all, h_all)]
    j2 = [jump(x, 1 + 2 * k) for x in (v_all[..., None], g_all, h_all)]
    e = np.diag(scale) * step
    fd = 1 + 4 * k
    fd_grad = np.stack([(v_all[:, fd + i] - v_all[:, fd + 2 + i]) / (2 * e[i, i]) for i in range(2)], axis=-1)
    fd_hess = np.stack([(g_all[:, fd + i] - g_all[:, fd + 2 + i]) / (2 * e[i, i]) for i in range(2)], axis=-1)
    sizes = [np.max(np.abs(value)), np.max(np.abs(grad)), np.max(np.abs(hess))]
    failing: list[np.ndarray] = []
    for order in range(3):
        a = np.asarray(j1[order])
        b = np.asarray(j2[order])
        size = max(sizes[order], np.finfo(float).tiny)
        failing.append(np.any((b > tol * size) & (b > 0.75 * a), axis=-1))
    origin = np.all(grid == 0, axis=1)
    ok = ~(failing[0] | failing[1] | failing[2])

    def rel(a, b):
        a, b = np.asarray(a)[ok], np.asarray(b)[ok]
        return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), np.finfo(float).tiny)) if a.size else 0.0

    def where(mask):
        return [[float(x) for x in p] for p in grid[mask][:10]]

    c2_fail = failing[2] & ~failing[1] & ~failing[0]
    return {
        "envelope": {
            "n_max": n_max,
            "v_max": v_max,
            "points": int(grid.shape[0]),
            "step": step,
            "tol": tol,
            "diameter": float(prop.diameter),
            "rho": float(prop.rho),
            "handedness": prop.handedness,
            "origin_radius": prop.origin_radius,
        },
        "continuous": bool(not failing[0].any()),
        "c1": bool(not (failing[0] | failing[1]).any()),
        "c2_except_origin": bool(not (failing[0] | failing[1] | failing[2])[~origin].any()),
        "c2_at_origin": bool(not (failing[0] | failing[1] | failing[2])[origin].any()),
        "discontinuous_at": where(failing[0]),
        "not_c1_at": where(failing[1] & ~failing[0]),
        "not_c2_at": where(c2_fail),
        "gradient_fd_max_rel_error": rel(grad, fd_grad),
        "hessian_fd_max_rel_error": rel(hess, fd_hess),
    }


@eqx.filter_jit
def _dthrust_dn(prop: Propeller, n: jax.Array, v_a: jax.Array):
    def f(nn, vv):
        return prop.thrust_torque(nn, vv)

    def d(nn, vv):
        return jax.jacfwd(lambda x: jnp.stack(f(x, vv)))(nn)

    return jax.vmap(d)(n, v_a)


def grid_monotonicity(prop: Propeller, n_max: float = 30.0, v_max: float = 2.0, points: int = 401):
    """Cross-check of the monotonicity criterion: the minimum of dT/dn and dQ/dn (autodiff) on an n-v_a grid over
    the envelope, in N s and N m s; monotone on the grid iff >= 0 everywhere."""
    n, v = np.meshgrid(np.linspace(-n_max, n_max, points), np.linspace(-v_max, v_max, points), indexing="ij")
    d = np.asarray(_dthrust_dn(prop, jnp.asarray(n.ravel()), jnp.asarray(v.ravel())))
    out = {}
    for index, label in ((0, "thrust"), (1, "torque")):
        i = int(np.argmin(d[:, index]))
        out[f"min_d{label}_dn"] = float(d[i, index])
        out[f"monotone_{label}_grid"] = bool(d[i, index] >= 0)
        out[f"worst_{label}_point"] = [float(n.ravel()[i]), float(v.ravel()[i])]
    return out


def check(
    model: CoefficientModel,
    diameter: float = 0.1,
    rho: float = 1025.0,
    n_max: float = 30.0,
    v_max: float = 2.0,
    origin_radius: float = 0.0,
    points: int = 41,
) -> dict[str, Any]:
    """All checks of a coefficient model, as reported by `jaxprop check`: monotonicity (criterion and grid),
    passivity, efficiency facts, and smoothness over |n| <= n_max (rev/s), |v_a| <= v_max (m/s) for a propeller of
    `diameter` (m) in water of density `rho`, optionally smoothed at the origin with radius `origin_radius` (m/s)."""
    prop = Propeller(model, diameter, rho, origin_radius=origin_radius)
    mono = monotonicity(model)
    report: dict[str, Any] = {
        "monotone_thrust": mono.monotone_thrust,
        "monotone_torque": mono.monotone_torque,
        "min_monotonicity_margin": mono.thrust_margin,
        "worst_beta_deg": mono.thrust_worst_beta_deg,
        "torque_monotonicity_margin": mono.torque_margin,
        "torque_worst_beta_deg": mono.torque_worst_beta_deg,
    }
    report.update(grid_monotonicity(prop, n_max, v_max))
    report.update(passivity(model).to_json())
    facts = open_water_facts(model)
    report.update({k: facts[k] for k in ("eta_peak", "j_peak", "j_zero_thrust", "j_zero_torque", "kt0", "kq0")})
    # eta_0 reaches 1 exactly where c_D = 0 on the thrusting branch (NOTES.md): the H-model defect.
    report["eta_reaches_one"] = bool(np.isfinite(facts["eta_peak"]) and facts["eta_peak"] >= 0.99)
    report.update(smoothness(prop, n_max, v_max, points))
    return report
