"""Physics and smoothness checks of a model over an operating envelope, as reported by `jaxprop check`.

Whether a model is fit for a second-order optimiser:

* Monotonicity in shaft speed by the exact one-dimensional criterion (`jaxprop.constraints.monotonicity`), cross-
  checked by the minimum of dT/dn and dQ/dn on an n-v_a grid (`grid_monotonicity`).
* Passivity from the minimum of c_D over all angles (`jaxprop.constraints.passivity`).
* Efficiency facts of the first quadrant (`jaxprop.open_water.open_water_facts`); a peak eta_0 of 1 is the defect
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

import dataclasses
import math
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._io import strict_json_value
from .coefficients import CoefficientModel
from .constraints import (
    MonotonicityReport,
    PassivityReport,
    monotonicity,
    monotonicity_criterion,
    passivity,
)
from .open_water import open_water_facts
from .propeller import Propeller

__all__ = [
    "CheckReport",
    "Envelope",
    "GridMonotonicityReport",
    "SmoothnessReport",
    "check",
    "grid_monotonicity",
    "smoothed_monotonicity",
    "smoothness",
]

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
# Reports
# ---------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Envelope:
    """The operating envelope and the propeller of a check.

    Fields: `n_max` (rev/s) and `v_max` (m/s): the box |n| <= n_max, |v_a| <= v_max; `points`: grid points per
    axis (odd, so the axes and the origin are on the grid); `step`: the stencil step, relative to n_max and v_max;
    `tol`: the relative size below which a jump counts as rounding; `diameter` (m), `rho` (kg/m^3), `handedness`,
    `origin_radius` (m/s, 0 = no origin smoothing) of the propeller.
    """

    n_max: float
    v_max: float
    points: int
    step: float
    tol: float
    diameter: float
    rho: float
    handedness: str
    origin_radius: float

    def to_json(self) -> dict[str, Any]:
        return strict_json_value(dataclasses.asdict(self))


def _points_json(points: tuple[tuple[float, float], ...]) -> list[list[float | None]]:
    return [[strict_json_value(x) for x in p] for p in points]


@dataclasses.dataclass(frozen=True)
class SmoothnessReport:
    """C^0, C^1 and C^2 of T(n, v_a) and Q(n, v_a) on the grid of an envelope.

    Fields:
        envelope: the envelope and propeller checked.
        continuous: no grid point shows a jump of the value (C^0), and every value is finite.
        c1: C^0 and no jump of the gradient anywhere (C^1).
        c2_except_origin: C^0, C^1 and no jump of the Hessian at any grid point but the origin.
        c2_at_origin: no jump of value, gradient or Hessian at the origin (n, v_a) = (0, 0).
        discontinuous_at, not_c1_at, not_c2_at: (n, v_a) of the first few points that fail C^0, fail C^1 only, fail
            C^2 only (rev/s, m/s); `discontinuous_count`, `not_c1_count`, `not_c2_count` count all of them.
        non_finite_points: grid points whose stencil gave a NaN or inf value or derivative (they fail C^0).
        gradient_fd_max_rel_error: max |autodiff gradient - central difference of values| over the points that pass,
            relative to the largest gradient there; NaN if no point passes.
        hessian_fd_max_rel_error: the same for the autodiff Hessian against central differences of the gradient.
    """

    envelope: Envelope
    continuous: bool
    c1: bool
    c2_except_origin: bool
    c2_at_origin: bool
    discontinuous_at: tuple[tuple[float, float], ...]
    not_c1_at: tuple[tuple[float, float], ...]
    not_c2_at: tuple[tuple[float, float], ...]
    discontinuous_count: int
    not_c1_count: int
    not_c2_count: int
    non_finite_points: int
    gradient_fd_max_rel_error: float
    hessian_fd_max_rel_error: float

    def to_json(self) -> dict[str, Any]:
        doc = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        doc["envelope"] = self.envelope.to_json()
        for key in ("discontinuous_at", "not_c1_at", "not_c2_at"):
            doc[key] = _points_json(doc[key])
        return strict_json_value(doc)


@dataclasses.dataclass(frozen=True)
class GridMonotonicityReport:
    """Cross-check of the monotonicity criterion on a `points x points` n-v_a grid over the envelope.

    Fields: `min_dthrust_dn` (N s) and `min_dtorque_dn` (N m s): the minima of dT/dn and dQ/dn (autodiff) on the
    grid; `worst_thrust_point`, `worst_torque_point`: their (n, v_a) in (rev/s, m/s); `monotone_thrust_grid`,
    `monotone_torque_grid`: True iff the minimum is finite and >= 0; `points`: grid points per axis.
    """

    points: int
    min_dthrust_dn: float
    worst_thrust_point: tuple[float, float]
    monotone_thrust_grid: bool
    min_dtorque_dn: float
    worst_torque_point: tuple[float, float]
    monotone_torque_grid: bool

    def to_json(self) -> dict[str, Any]:
        doc = dataclasses.asdict(self)
        doc["worst_thrust_point"] = list(self.worst_thrust_point)
        doc["worst_torque_point"] = list(self.worst_torque_point)
        return strict_json_value(doc)


# The verdicts of a check, in the order `jaxprop check` prints them, with their one-line descriptions.
VERDICTS = {
    "monotone_thrust": "thrust non-decreasing in n at fixed v_a (criterion g_T >= 0 for all beta, and g_4 >= 0 if "
    "smoothed at the origin)",
    "monotone_thrust_grid": "dT/dn >= 0 on the envelope grid",
    "monotone_torque": "torque non-decreasing in n at fixed v_a (the same criteria for C_Q)",
    "monotone_torque_grid": "dQ/dn >= 0 on the envelope grid",
    "passive": "c_D >= 0 for all angles (T v_a - Q omega <= 0 everywhere)",
    "eta_below_one": "peak open-water efficiency finite and below 0.99",
    "continuous": "C^0 on the envelope",
    "c1": "C^1 on the envelope",
    "c2_except_origin": "C^2 on the envelope except at the origin",
    "c2_at_origin": "C^2 at the origin",
}


@dataclasses.dataclass(frozen=True)
class CheckReport:
    """Everything `jaxprop check` reports about a coefficient model on an envelope.

    Fields:
        model: the coefficient model's class name.
        monotonicity: the exact criterion (`jaxprop.constraints.MonotonicityReport`) of the coefficient model.
        smoothed_monotonicity: with origin smoothing, the extra criterion at k = 4 (`smoothed_monotonicity`): the
            smoothed propeller is monotone iff both hold. None without smoothing.
        grid_monotonicity: its cross-check on the envelope grid.
        passivity: the minimum drag coefficient (`jaxprop.constraints.PassivityReport`).
        eta_peak, j_peak: the peak open-water efficiency eta_0 and its advance ratio J (NaN if undefined).
        j_zero_thrust, j_zero_torque: the first J >= 0 of K_T = 0 and K_Q = 0 (NaN if none).
        kt0, kq0: K_T and K_Q at J = 0.
        eta_below_one: True iff `eta_peak` is finite and < 0.99 (eta_0 reaches 1 exactly where c_D = 0 on the
            thrusting branch: the H-model's defect).
        smoothness: C^0/C^1/C^2 on the envelope (`SmoothnessReport`, with the envelope itself).

    `verdicts` gives the ten yes/no answers (keys of `VERDICTS`), `failed` the names of those that say no, `passed`
    whether all say yes.
    """

    model: str
    monotonicity: MonotonicityReport
    smoothed_monotonicity: MonotonicityReport | None
    grid_monotonicity: GridMonotonicityReport
    passivity: PassivityReport
    eta_peak: float
    j_peak: float
    j_zero_thrust: float
    j_zero_torque: float
    kt0: float
    kq0: float
    eta_below_one: bool
    smoothness: SmoothnessReport

    @property
    def envelope(self) -> Envelope:
        return self.smoothness.envelope

    @property
    def verdicts(self) -> dict[str, bool]:
        """Name -> verdict for every check, in the order of `VERDICTS`."""
        m, g, s = self.monotonicity, self.grid_monotonicity, self.smoothness
        k4 = self.smoothed_monotonicity
        return {
            "monotone_thrust": m.monotone_thrust and (k4 is None or k4.monotone_thrust),
            "monotone_thrust_grid": g.monotone_thrust_grid,
            "monotone_torque": m.monotone_torque and (k4 is None or k4.monotone_torque),
            "monotone_torque_grid": g.monotone_torque_grid,
            "passive": self.passivity.passive,
            "eta_below_one": self.eta_below_one,
            "continuous": s.continuous,
            "c1": s.c1,
            "c2_except_origin": s.c2_except_origin,
            "c2_at_origin": s.c2_at_origin,
        }

    @property
    def failed(self) -> tuple[str, ...]:
        """The names of the checks that say no."""
        return tuple(k for k, v in self.verdicts.items() if not v)

    @property
    def passed(self) -> bool:
        """True iff every check says yes."""
        return not self.failed

    def to_json(self) -> dict[str, Any]:
        """Strict-JSON-ready dict (NaN as None): the verdicts, then each part's fields."""
        return strict_json_value(
            {
                "model": self.model,
                "passed": self.passed,
                "failed": list(self.failed),
                "verdicts": self.verdicts,
                "envelope": self.envelope.to_json(),
                "monotonicity": self.monotonicity.to_json(),
                "smoothed_monotonicity": None
                if self.smoothed_monotonicity is None
                else self.smoothed_monotonicity.to_json(),
                "grid_monotonicity": self.grid_monotonicity.to_json(),
                "passivity": self.passivity.to_json(),
                "open_water": {
                    k: getattr(self, k) for k in ("eta_peak", "j_peak", "j_zero_thrust", "j_zero_torque", "kt0", "kq0")
                },
                "eta_below_one": self.eta_below_one,
                "smoothness": {k: v for k, v in self.smoothness.to_json().items() if k != "envelope"},
            }
        )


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

    Raises ValueError naming the argument for a non-finite or out-of-range one."""
    if not isinstance(model, CoefficientModel):
        raise ValueError(f"model must be a CoefficientModel, got {type(model).__name__}")
    diameter = _positive("diameter", diameter)
    rho = _positive("rho", rho)
    n_max = _positive("n_max", n_max)
    v_max = _positive("v_max", v_max)
    origin_radius = _nonnegative_arg("origin_radius", origin_radius)
    points = _odd_points("points", points, MAX_POINTS)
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
        eta_below_one=_verdict(eta_peak < 0.99, eta_peak),
        smoothness=smoothness(prop, n_max, v_max, points),
    )
