"""Physics and smoothness checks of a model over an operating envelope, as reported by `jaxprop check`.

Whether a model is fit for a second-order optimiser:

* Monotonicity in shaft speed by the exact one-dimensional criterion (`jaxprop.models.monotonicity`), cross-
  checked by the minimum of dT/dn and dQ/dn on an n-v_a grid (`grid_monotonicity`).
* Passivity from the minimum of c_D over all angles (`jaxprop.models.passivity`).
* Efficiency facts of the first quadrant (`jaxprop.analysis.open_water_facts`); a peak eta_0 of 1 is the defect
  of a model whose c_D vanishes on the thrusting branch (the H-model).
* Smoothness, numerically, on a grid over the envelope (`smoothness`): at each point the jumps of the value, the
  gradient and the Hessian across the point (between `p + h d` and `p - h d`, several directions d) are computed for
  two step sizes h and h/2. Where a quantity is continuous its jump shrinks with h; a jump that does not shrink (and
  is not at rounding level) marks a discontinuity. Autodiff gradients are compared with finite differences of values
  and autodiff Hessians with finite differences of autodiff gradients. The O-, H- and L-models are C^1 but not C^2
  at the origin (their Hessian is homogeneous of degree 0, docs/conventions.md "The origin") and C^infinity
  elsewhere; the open-water model extended by symmetry jumps at n = 0.

Every verdict is True only on finite evidence: a NaN or infinite value, derivative, margin or error never passes.
The reports are frozen dataclasses; `to_json()` gives strict JSON values (null for NaN).
"""

from __future__ import annotations

import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core import BLADE_SPEED_FACTOR, check_range
from ..models import CoefficientModel, MonotonicityReport, monotonicity, monotonicity_criterion, passivity
from ..propeller import Propeller
from ._smoothness_reports import ETA_LIMIT, CheckReport, Envelope, GridMonotonicityReport, SmoothnessReport
from .open_water import open_water_facts

__all__ = ["check", "grid_monotonicity", "smoothed_monotonicity", "smoothness"]

MAX_POINTS = 401  # per axis of the smoothness grid: 401^2 points x 37 stencil points with Hessians
MAX_GRID_POINTS = 2001  # per axis of the monotonicity cross-check grid (first derivatives only)
_LISTED = 10  # failing points listed in a report (all are counted)
_CHUNK = 1024  # grid points per compiled call of the stencil derivatives (x 37 stencil points)


# ---------------------------------------------------------------------------------------------------------------
# Argument checks
# ---------------------------------------------------------------------------------------------------------------


def _number(name: str, value: Any) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return x


def _positive(name: str, value: Any) -> float:
    x = _number(name, value)
    if not x > 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return x


def _nonnegative_arg(name: str, value: Any) -> float:
    x = _number(name, value)
    if not x >= 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return x


def _odd_points(name: str, value: Any, upper: int) -> int:
    """An odd whole number in [5, upper]: odd so that 0 lies on both axes."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be a whole number, got {value!r}")
    if value < 5 or value > upper or value % 2 == 0:
        raise ValueError(f"{name} must be odd, >= 5 and <= {upper} (so that 0 is on both axes), got {value}")
    return int(value)


def _verdict(ok: bool, *evidence: float) -> bool:
    """`ok`, and False unless every piece of numeric evidence is finite."""
    return bool(ok and all(math.isfinite(x) for x in evidence))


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


def _stencil_derivatives(prop: Propeller, stencil: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`_derivatives` over a stencil of shape (p, m, 2), in chunks of `_CHUNK` grid points (the last one padded by
    repeating its last point, so that one compilation serves every chunk): memory bounded by the chunk."""
    p, m = stencil.shape[:2]
    size = min(_CHUNK, p)
    out = [np.empty((p, m, 2)), np.empty((p, m, 2, 2)), np.empty((p, m, 2, 2, 2))]
    for start in range(0, p, size):
        stop = min(start + size, p)
        piece = stencil[start:stop]
        if stop - start < size:
            piece = np.concatenate([piece, np.repeat(piece[-1:], size - (stop - start), axis=0)])
        res = _derivatives(prop, jnp.asarray(piece.reshape(-1, 2)))
        for o, r in zip(out, res, strict=True):
            o[start:stop] = np.asarray(r).reshape(size, m, *o.shape[2:])[: stop - start]
    return out[0], out[1], out[2]


def smoothness(
    prop: Propeller,
    n_max: float = 30.0,
    v_max: float = 2.0,
    points: int = 41,
    step: float = 1e-4,
    tol: float = 1e-8,
) -> SmoothnessReport:
    """C^0, C^1 and C^2 of T(n, v_a) and Q(n, v_a) on a `points x points` grid over |n| <= n_max (rev/s),
    |v_a| <= v_max (m/s); `points` odd in [5, 401], so that the origin and the axes are tested.

    At each grid point the jumps of the value, gradient and Hessian across the point are measured with steps `step`
    and `step / 2` (relative to n_max and v_max, 0 < step <= 0.01). A point fails C^k when the jump of its k-th
    derivative does not shrink with the step (ratio > 0.75) and exceeds `tol` times that derivative's largest size
    on the grid, or when any value or derivative on its stencil is not finite (no evidence of smoothness).
    """
    n_max = _positive("n_max", n_max)
    v_max = _positive("v_max", v_max)
    points = _odd_points("points", points, MAX_POINTS)
    step = _positive("step", step)
    if step > 0.01:
        raise ValueError(f"step must be <= 0.01 (relative to the envelope), got {step}")
    tol = _positive("tol", tol)
    n_axis = np.linspace(-n_max, n_max, points)
    v_axis = np.linspace(-v_max, v_max, points)
    grid = np.stack(np.meshgrid(n_axis, v_axis, indexing="ij"), axis=-1).reshape(-1, 2)
    scale = np.array([n_max, v_max], dtype=float)
    v_all, g_all, h_all = _stencil_derivatives(prop, _stencil(grid, scale, step))
    # inf - inf in the jumps of a non-finite stencil is expected (such points fail by `finite`): no warnings.
    with np.errstate(invalid="ignore", over="ignore"):
        return _smoothness_report(prop, grid, scale, step, tol, points, v_all, g_all, h_all)


def _smoothness_report(prop, grid, scale, step, tol, points, v_all, g_all, h_all) -> SmoothnessReport:
    finite = (
        np.all(np.isfinite(v_all), axis=(1, 2))
        & np.all(np.isfinite(g_all), axis=(1, 2, 3))
        & np.all(np.isfinite(h_all), axis=(1, 2, 3, 4))
    )
    value, grad, hess = v_all[:, 0], g_all[:, 0], h_all[:, 0]
    k = len(_DIRECTIONS)

    def jump(a, first):
        # max over directions and over the components of (T, Q) and their derivative indices, per output (T, Q)
        d = a[:, first : first + k] - a[:, first + k : first + 2 * k]
        return np.max(np.abs(d).reshape(d.shape[0], k, 2, -1), axis=(1, 3))

    j1 = [jump(x, 1) for x in (v_all[..., None], g_all, h_all)]
    j2 = [jump(x, 1 + 2 * k) for x in (v_all[..., None], g_all, h_all)]
    e = scale * step
    fd = 1 + 4 * k
    fd_grad = np.stack([(v_all[:, fd + i] - v_all[:, fd + 2 + i]) / (2 * e[i]) for i in range(2)], axis=-1)
    fd_hess = np.stack([(g_all[:, fd + i] - g_all[:, fd + 2 + i]) / (2 * e[i]) for i in range(2)], axis=-1)
    # Sizes over the finite points only (a NaN elsewhere must not disable the test at every other point).
    sizes = [np.max(np.abs(x[finite]), initial=0.0) for x in (value, grad, hess)]
    failing: list[np.ndarray] = []
    for order in range(3):
        size = max(float(sizes[order]), np.finfo(float).tiny)
        jumps = np.any((j2[order] > tol * size) & (j2[order] > 0.75 * j1[order]), axis=-1)
        failing.append(jumps | ~finite)
    fail_0, fail_1, fail_2 = failing[0], failing[1] & ~failing[0], failing[2] & ~failing[1] & ~failing[0]
    any_fail = fail_0 | fail_1 | fail_2
    origin = np.all(grid == 0, axis=1)
    ok = ~any_fail

    def rel(a, b):
        a, b = a[ok], b[ok]
        if not a.size:
            return math.nan
        return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), np.finfo(float).tiny))

    def where(mask):
        return tuple((float(p[0]), float(p[1])) for p in grid[mask][:_LISTED])

    grad_error, hess_error = rel(grad, fd_grad), rel(hess, fd_hess)
    envelope = Envelope(
        n_max=float(scale[0]),
        v_max=float(scale[1]),
        points=points,
        step=step,
        tol=tol,
        diameter=float(prop.diameter),
        rho=float(prop.rho),
        handedness=prop.handedness,
        origin_radius=float(prop.origin_radius),
    )
    return SmoothnessReport(
        envelope=envelope,
        continuous=_verdict(not fail_0.any()),
        c1=_verdict(not (fail_0 | fail_1).any(), grad_error),
        c2_except_origin=_verdict(not any_fail[~origin].any(), grad_error, hess_error),
        c2_at_origin=_verdict(not any_fail[origin].any()),
        discontinuous_at=where(fail_0),
        not_c1_at=where(fail_1),
        not_c2_at=where(fail_2),
        discontinuous_count=int(fail_0.sum()),
        not_c1_count=int(fail_1.sum()),
        not_c2_count=int(fail_2.sum()),
        non_finite_points=int((~finite).sum()),
        gradient_fd_max_rel_error=grad_error,
        hessian_fd_max_rel_error=hess_error,
    )


@eqx.filter_jit
def _dthrust_dn(prop: Propeller, n: jax.Array, v_a: jax.Array):
    def d(nn, vv):
        return jax.jacfwd(lambda x: jnp.stack(prop.thrust_torque(x, vv)))(nn)

    return jax.vmap(d)(n, v_a)


def grid_monotonicity(
    prop: Propeller, n_max: float = 30.0, v_max: float = 2.0, points: int = 401
) -> GridMonotonicityReport:
    """Cross-check of the monotonicity criterion: the minimum of dT/dn and dQ/dn (autodiff) on a `points x points`
    n-v_a grid over |n| <= n_max (rev/s), |v_a| <= v_max (m/s), `points` odd in [5, 2001]; monotone on the grid iff
    the minimum is finite and >= 0 (a NaN anywhere is reported as the minimum)."""
    n_max = _positive("n_max", n_max)
    v_max = _positive("v_max", v_max)
    points = _odd_points("points", points, MAX_GRID_POINTS)
    n, v = np.meshgrid(np.linspace(-n_max, n_max, points), np.linspace(-v_max, v_max, points), indexing="ij")
    n, v = n.ravel(), v.ravel()
    d = np.asarray(_dthrust_dn(prop, jnp.asarray(n), jnp.asarray(v)))
    out: dict[str, Any] = {"points": points}
    for index, label in ((0, "thrust"), (1, "torque")):
        column = d[:, index]
        bad = np.flatnonzero(~np.isfinite(column))
        i = int(bad[0]) if bad.size else int(np.argmin(column))
        out[f"min_d{label}_dn"] = float(column[i])
        out[f"monotone_{label}_grid"] = _verdict(bool(column[i] >= 0), float(column[i]))
        out[f"worst_{label}_point"] = (float(n[i]), float(v[i]))
    return GridMonotonicityReport(**out)


@eqx.filter_jit
def _smoothed_criteria(model: CoefficientModel, beta: jax.Array):
    """`g_4 = 4 C cos(beta) - C'(beta) sin(beta)` for C_T and C_Q: see `smoothed_monotonicity`."""
    c_t, c_q = model.coefficients(beta)
    two_cos = 2.0 * jnp.cos(beta)
    return (
        monotonicity_criterion(model, beta, 0) + two_cos * c_t,
        monotonicity_criterion(model, beta, 1) + two_cos * c_q,
    )


def smoothed_monotonicity(model: CoefficientModel, samples: int = 14400) -> MonotonicityReport:
    """The extra monotonicity condition of a propeller smoothed at the origin (`origin_radius` epsilon > 0).

    Smoothed, `T = 0.5 rho A C_T(beta) h(r)` with `h = r^4 / (r^2 + epsilon^2)`, so at fixed v_a
    `dT/dv_p = 0.5 rho A (h / r) (k C_T cos(beta) - C_T'(beta) sin(beta))` with `k = r h'(r) / h = 2 + 2 epsilon^2 /
    (r^2 + epsilon^2)`, which takes every value in (2, 4] (k -> 4 at the origin), whatever epsilon. Being linear in
    k, the condition holds for all k iff it holds at k = 2 (the unsmoothed criterion, `constraints.monotonicity`)
    and at k = 4: `g_4 = 4 C cos(beta) - C' sin(beta) >= 0` for all beta, reported here (minimum over `samples`
    equally spaced angles, not refined), likewise for C_Q."""
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 16:
        raise ValueError(f"samples must be a whole number >= 16, got {samples!r}")
    beta = jnp.linspace(-jnp.pi, jnp.pi, int(samples), endpoint=False)
    beta_np = np.asarray(beta)
    out: dict[str, Any] = {}
    for label, g in zip(("thrust", "torque"), _smoothed_criteria(model, beta), strict=True):
        g = np.asarray(g)
        bad = np.flatnonzero(np.isnan(g))
        i = int(bad[0]) if bad.size else int(np.argmin(g))
        out[f"{label}_margin"] = float(g[i])
        out[f"{label}_worst_beta_deg"] = float(np.rad2deg(beta_np[i]))
        out[f"monotone_{label}"] = _verdict(bool(g[i] >= 0), float(g[i]))
    return MonotonicityReport(**out)


#: The blade-speed to advance-speed ratio 0.7 pi n_max D / v_max of the envelopes `check` accepts: within it the
#: verdicts of a smooth model hold (measured with the paper's L-model from 0.011 to 100); beyond, the grid's steps
#: jump across advance angles and report a smooth model as not C^1 (0.7 pi x 1000 x 0.001 / 0.001 = 2200).
ENVELOPE_ASPECT = (1e-2, 1e2)
#: The most harmonics of a Fourier series `check` evaluates (the bundled sets have up to 40).
MAX_CHECK_HARMONICS = 64


def check(
    model: CoefficientModel,
    diameter: float = 0.1,
    rho: float = 1025.0,
    n_max: float = 30.0,
    v_max: float = 2.0,
    origin_radius: float = 0.0,
    points: int = 41,
) -> CheckReport:
    """All checks of a coefficient model, as reported by `jaxprop check`: monotonicity (criterion and grid),
    passivity, efficiency facts, and smoothness over |n| <= n_max (rev/s), |v_a| <= v_max (m/s) on a
    `points x points` grid (odd, 5..401) for a propeller of `diameter` (m) in water of density `rho` (kg/m^3),
    optionally smoothed at the origin with radius `origin_radius` (m/s, >= 0; 0 = off).

    Raises ValueError naming the argument for a non-finite one or one outside `jaxprop._core.RANGES` (D 1 mm to
    100 m, rho 0.5 to 5000 kg/m^3, n_max 0.001 to 1000 rev/s, v_max 0.001 to 100 m/s, origin_radius up to v_max):
    beyond them the range of float64, not the model, decided the verdicts."""
    if not isinstance(model, CoefficientModel):
        raise ValueError(f"model must be a CoefficientModel, got {type(model).__name__}")
    diameter = check_range("diameter", diameter)
    rho = check_range("rho", rho)
    n_max = check_range("n_max", n_max)
    v_max = check_range("v_max", v_max)
    origin_radius = check_range("origin_radius", origin_radius)
    ratio = BLADE_SPEED_FACTOR * n_max * diameter / v_max
    if not ENVELOPE_ASPECT[0] <= ratio <= ENVELOPE_ASPECT[1]:
        raise ValueError(
            f"envelope: 0.7 pi n_max D / v_max = {ratio:.3g}; check needs {ENVELOPE_ASPECT[0]:g} to "
            f"{ENVELOPE_ASPECT[1]:g} (a flatter envelope's grid misses the advance angles between its points)"
        )
    if origin_radius > v_max:
        raise ValueError(f"origin_radius must be <= v_max = {v_max:g} m/s (the envelope), got {origin_radius:g}")
    points = _odd_points("points", points, MAX_POINTS)
    harmonics = getattr(model, "harmonics", 0)
    if isinstance(harmonics, int) and harmonics > MAX_CHECK_HARMONICS:
        raise ValueError(
            f"model: a Fourier series of {harmonics} harmonics; check evaluates at most {MAX_CHECK_HARMONICS} "
            "(its time and memory grow with the harmonics: K = 200 took 115 s and 2.5 GB)"
        )
    prop = Propeller(model, diameter, rho, origin_radius=origin_radius)
    facts = open_water_facts(model)
    eta_peak = float(facts.eta_peak)
    return CheckReport(
        model=type(model).__name__,
        monotonicity=monotonicity(model),
        smoothed_monotonicity=smoothed_monotonicity(model) if origin_radius > 0 else None,
        grid_monotonicity=grid_monotonicity(prop, n_max, v_max),
        passivity=passivity(model),
        eta_peak=eta_peak,
        j_peak=float(facts.j_peak),
        j_zero_thrust=float(facts.j_zero_thrust),
        j_zero_torque=float(facts.j_zero_torque),
        kt0=float(facts.kt0),
        kq0=float(facts.kq0),
        # eta_0 reaches 1 exactly where c_D = 0 on the thrusting branch: the H-model defect.
        eta_below_one=_verdict(eta_peak < ETA_LIMIT, eta_peak),
        smoothness=smoothness(prop, n_max, v_max, points),
    )
