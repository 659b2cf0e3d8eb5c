"""The inverse thrust map: the shaft speed, and the steady-state motor voltage, that give a demanded thrust.

Conventions (docs/conventions.md): n in rev/s (signed), v_a in m/s, T in N, voltage V in V and current i in A signed
like n, powers in W. The facts used here are those of docs/derivations.md, "Inverse thrust map" and "Monotonicity
criterion":

* `T(n, v_a)` is strictly increasing in the section speed `x = s 0.7 pi D n` (s = +1 right-handed, -1 left-handed)
  wherever `g(beta) = 2 C_T cos(beta) - C_T'(beta) sin(beta) > 0`, with `g(0) = 2 C_T(0) > 0` and
  `g(pi) = -2 C_T(pi) > 0`, so `n -> T(n, v_a)` is a bijection of the real line and `T(n, v_a) = T*` has exactly one
  root. A model with `g < 0` somewhere (every Wageningen series) is refused: some demands have several roots.
* Derivatives by the implicit function theorem: `dn/dT* = 1 / (dT/dn)`, `dn/dv_a = -(dT/dv_a) / (dT/dn)` and,
  for the propeller's parameters theta, `dn/dtheta = -(dT/dtheta) / (dT/dn)` (a custom JVP: nothing is
  differentiated through the table or the iterations, and higher derivatives follow by differentiating the rule).

**The inverse by homogeneity** (the method for every concrete model). With `tau = T* / (0.5 rho A)`,
`w = sign(tau) sqrt|tau|` and the section velocity `(x, y) = r (cos beta, sin beta)`, `y = v_a`, the root satisfies
`y = r sin(beta)` and `w = r sigma(beta)`, `sigma = sign(C_T) sqrt|C_T|`: the point `(y, w)` is homogeneous of degree
1 in the operating point, and its direction depends on beta only. For a monotone model that direction turns
monotonically with n at fixed v_a, so the direction of `(y, w)` determines beta, and `x = rho_1 Z` with
`rho_1 = |y| + |w|` and Z the section speed on the diamond `|y| + |w| = 1`. The direction is measured by the angle
coordinate `p = 1 + w / rho_1` for y >= 0, `3 - w / rho_1` for y < 0 (p in [0, 4], increasing with n; p = 0 and 4
are the astern bollard, 2 the ahead bollard, 1 and 3 zero thrust at speed), a division instead of an atan2 (which
costs 10x more on XLA:CPU). Z(p) is smooth between the integers (x(y, tau) is smooth and tau = +-w^2 on each side).
`InverseMap` tabulates Z as a piecewise cubic Hermite interpolant with the exact slopes
`dx/dp = (-F_y dy/dp + 2 |w| dw/dp) / F_x` (F = r^2 C_T): 2048 uniform cells in p (the integers are cell
boundaries), each cut into equal segments such that beta changes by at most 0.1 deg over every segment (the need is
read from 65536 samples uniform in beta). Where g is small (1e-4 in several fits) beta changes fast with p, and
those cells get up to a thousand segments; a uniform grid in p alone would not resolve them. Lookup: one gather of
the cell's (first segment, count), four of the cubic's coefficients, no search. The nodes are found by bisection in
beta and two Newton steps onto their exact p. Then one Newton step on `F(x, y) = tau` with the forward-mode slope
squares the table's error. Measured over the (T, v_a) plane for all 27 bundled fits (L and harmonic-4, errors
relative to the thrust terms as in tests/test_inverse.py): the table alone is within 2.2e-11 (float64) and 7.3e-7
(float32), with the Newton step within 6.6e-16 and 2.7e-7. Cost (benchmarks/inverse_bench.py, 10^6 points, XLA:CPU):
about 3 forward thrust evaluations for the lookup (a sqrt, a division, five gathers, and XLA materialises the
intermediates between them) plus about 2 for the Newton step; the forward map itself is memory-bound at 2-3 ns per
point. A map holds 8200 to 41100 segments (32 bytes each; the fits with g ~ 1e-4 need the most) and takes 0.03 to
0.1 s to build, after a first compilation of 1 to 3 s per model kind (plus the monotonicity check of the model).

**The iterative solver** (models traced under `eqx.filter_jit` or `vmap` over models, where a table of
model-dependent size cannot be built):

* Homogeneity of degree 2 gives the start and the bracket in closed form. At x = 0 the thrust is
  `F0 = v_a^2 C_T(+-90 deg)` (times `0.5 rho A`), so the sign of the root is the sign of `T* - T(0, v_a)`; the
  parabola through `(0, F0)` with the slope `F0' = -v_a C_T'(+-90 deg)` and the curvature of the far field
  (`C_T(0) x^2` ahead, `C_T(180 deg) x^2` astern) is exact at v_a = 0 (`n = sign(T) sqrt(|T| / (0.5 rho A k^2
  |C_T(0 or 180 deg)|))`, k = 0.7 pi D) and at `T* = T(0, v_a)` (n = 0). Its root starts the iteration.
* Each step solves the same kind of parabola at the current point (the slope `dT/dx` from one forward-mode
  evaluation, the far-field curvature): a Newton step to first order, and bounded by `sqrt(|residual| / |C_T|)` where
  the slope is small (near an inflection of T(n), where the fitted models keep g just above 0, a plain Newton step
  would jump far). The root stays bracketed (`T(x) - T*` changes sign across `[lo, hi]`); a step that leaves the
  bracket is replaced by bisection.

**The origin** (T* = v_a = 0). The root is n = 0, where `dT/dn = 0`: along v_a = 0, n ~ sign(T*) sqrt|T*|, so
`dn/dT*` is unbounded there (+inf from both sides). jaxprop returns the value n = 0 and, **by convention, zero
derivatives** wherever `dT/dn` is exactly 0 at the root: at T* = v_a = 0, and inside the origin disk of
docs/conventions.md ("The origin"), where T is identically 0 (|T*| below about `0.5 rho A sqrt(tiny) |C_T|`: 1e-154
in float64, 1e-19 in float32, times the propeller's `0.5 rho A`). This matches the propeller's own convention (all
derivatives of T are 0 there) and keeps a gradient finite; just outside, the derivative is the true
`1 / (dT/dn)`, finite and growing like `|T*|^(-1/2)` (e.g. `dn/dT*` = 1.69e4 rev/s/N at T* = 1e-8 N, v_a = 0 for
the paper's L-model with D = 0.1 m). A controller that needs a bounded slope near zero thrust should regularise its
demand.

**Refusal.** Before solving, the propeller's model is checked (once per distinct model, cached): `g(beta) >= 0` for all
beta by `jaxprop.constraints.monotonicity` (14400 angles refined by Newton steps). A model with `g < 0` somewhere
raises a ValueError naming the model and the angle. This runs on the host whenever the model's parameters are
concrete, which includes `jax.jit(lambda T, v: shaft_speed(prop, T, v))` (checked once, at tracing). When the model
itself is traced (passed through `eqx.filter_jit`, `vmap` over models, `grad` with respect to its parameters), the
check runs inside the computation on 3600 angles (0.1 deg) and a violation raises equinox's runtime error
(`eqx.error_if`) with the same message but no angle; a dip of g below 0 narrower than 0.1 deg could pass it.
Origin smoothing (`Propeller(..., origin_radius > 0)`) is refused: it breaks homogeneity, and monotonicity in general
(docs/derivations.md, "Homogeneity and the origin").
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.typing import ArrayLike

from ._conventions import BLADE_SPEED_FACTOR, rotation_sign
from .coefficients import CoefficientModel
from .constraints import monotonicity, monotonicity_criterion
from .kinematics import angular_velocity
from .propeller import Propeller
from .thruster import Thruster

Array = jnp.ndarray

__all__ = ["InverseMap", "ThrustSetpoint", "check_invertible", "inverse_map", "shaft_speed", "voltage_for_thrust"]

#: Iteration cap of the solver. The iteration stops earlier once every point has converged (residual within a few
#: rounding errors of the thrust evaluation); 60 steps cover the bundled fits whose g dips to 1e-4 (slow, roughly
#: linear convergence near an inflection of T(n)), in float32 and float64.
MAX_STEPS = 60
#: Residual tolerance in units of the machine epsilon, relative to `|T*| + max|C_T| r^2` (the size of the terms of the
#: thrust evaluation, whose rounding bounds what any root can achieve).
_TOLERANCE_ULPS = 8.0
#: Unrolled steps before the convergence test (float64, float32); see `_solve_section_speed`.
_FIXED_STEPS = 5
_FIXED_STEPS_FLOAT32 = 3
#: Angles of the in-graph monotonicity check (traced models only).
_TRACED_SAMPLES = 3600


# ---------------------------------------------------------------------------------------------------------------
# Refusal of models that are not monotone
# ---------------------------------------------------------------------------------------------------------------


def _describe(model: CoefficientModel) -> str:
    inner = getattr(model, "model", None)
    if isinstance(inner, CoefficientModel):  # ScaledModel: name what it scales
        return f"{type(model).__name__}({_describe(inner)})"
    return type(model).__name__


def _is_traced(tree: Any) -> bool:
    return any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree.leaves(tree))


@functools.lru_cache(maxsize=64)
def _host_margin(model: CoefficientModel) -> tuple[float, float]:
    """`(min g, beta_deg)` of a concrete model, cached by value (models hash and compare by value)."""
    # Evaluated now even while a jit is tracing around the call (the model's parameters are constants there).
    with jax.ensure_compile_time_eval():
        # In the default float dtype: a float32 model under float64 would mix dtypes in the angle grid.
        canonical = jax.tree.map(
            lambda a: jnp.asarray(a, dtype=float) if jnp.issubdtype(jnp.asarray(a).dtype, jnp.floating) else a, model
        )
        report = monotonicity(canonical)
    return report.thrust_margin, report.thrust_worst_beta_deg


def _refusal(model: CoefficientModel, where: str) -> str:
    return (
        f"shaft_speed: the {_describe(model)} model is not monotone in shaft speed: g(beta) = 2 C_T cos(beta) - "
        f"C_T'(beta) sin(beta) < 0 {where}, so some thrust demands have several shaft speeds (docs/derivations.md, "
        "'Inverse thrust map'). Fit a monotone L-, H- or harmonic model (jaxprop fit) and invert that."
    )


def check_invertible(propeller: Propeller) -> float:
    """Check on the host that `propeller`'s thrust is strictly monotone in n, so that `shaft_speed` has one answer.

    Returns the margin `min over beta of g(beta)` (dimensionless, >= 0). Raises a ValueError naming the model and
    the advance angle where `g < 0` (or where it is NaN), or if the propeller has origin smoothing. The model's
    parameters must be concrete (not traced); results are cached per distinct model.
    """
    if not isinstance(propeller, Propeller):
        raise TypeError(f"shaft_speed: propeller must be a Propeller, got {type(propeller).__name__}")
    if propeller.origin_radius > 0:
        raise ValueError(
            f"shaft_speed: the propeller has origin smoothing (origin_radius = {propeller.origin_radius} m/s), which "
            "breaks the homogeneity the inverse relies on and in general its monotonicity; invert the unsmoothed "
            "propeller (propeller.smoothed(0.0))"
        )
    if _is_traced(propeller.model):
        raise ValueError("check_invertible: the propeller's model is traced; call it outside jit/vmap/grad")
    # The cache compares models by value (jnp operations): concretely, also while a jit is tracing around the call.
    with jax.ensure_compile_time_eval():
        margin, beta_deg = _host_margin(propeller.model)
    if not (np.isfinite(margin) and margin >= 0):
        raise ValueError(_refusal(propeller.model, f"at beta = {beta_deg:.2f} deg (min g = {margin:.4g})"))
    return margin


def _traced_check(model: CoefficientModel, n: Array, dtype) -> Array:
    """`n`, with an equinox runtime error if g < 0 on a grid of angles (for traced models; see the module)."""
    beta = jnp.linspace(-jnp.pi, jnp.pi, _TRACED_SAMPLES, endpoint=False, dtype=dtype)
    g_min = jnp.min(monotonicity_criterion(model, beta))
    return eqx.error_if(n, ~(g_min >= 0), _refusal(model, "on a grid of 0.1 deg"))


# ---------------------------------------------------------------------------------------------------------------
# The solver, in the section speed x = s 0.7 pi D n and the normalised thrust tau = T / (0.5 rho A)
# ---------------------------------------------------------------------------------------------------------------


def _direction_constants(model: CoefficientModel, dtype) -> tuple[Array, Array]:
    """C_T and dC_T/dbeta at beta = 0, 180, 90, -90 deg (one small evaluation per call)."""
    c = jnp.asarray([1.0, -1.0, 0.0, 0.0], dtype)
    s = jnp.asarray([0.0, 0.0, 1.0, -1.0], dtype)
    # The tangent of the unit circle (-sin, cos) gives the derivative in beta.
    value, slope = jax.jvp(lambda c, s: model.coefficients_cs(c, s)[0], (c, s), (-s, c))
    return value, slope


def _parabola_step(residual: Array, slope: Array, c_ahead: Array, c_astern: Array) -> Array:
    """The root nearest 0 of `slope d + c d^2 = residual`, c the far-field curvature on the side the step goes
    (`C_T(0) > 0` for residual >= 0, `C_T(180 deg) < 0` otherwise, so `c residual >= 0` and the root is real).

    Equal to the Newton step `residual / slope` to first order; where the slope is small it tends to
    `sign(residual) sqrt(|residual| / |c|)` instead of jumping far. 0 where slope and residual are both 0.
    """
    curvature = jnp.where(residual >= 0, c_ahead, c_astern)
    slope = jnp.maximum(slope, 0.0)
    den = slope + jnp.sqrt(jnp.maximum(slope * slope + 4.0 * curvature * residual, 0.0))
    positive = den > 0
    return jnp.where(positive, 2.0 * residual / jnp.where(positive, den, 1.0), 0.0)


def _solve_section_speed(model: CoefficientModel, tau: Array, y: Array) -> Array:
    """The x with `r^2 C_T(beta) = tau` at the axial component y (both broadcast, one dtype)."""
    value, slope = _direction_constants(model, tau.dtype)
    c_ahead, c_astern = value[0], value[1]
    up = y >= 0
    f0 = y * y * jnp.where(up, value[2], value[3])
    df0 = -y * jnp.where(up, slope[2], slope[3])
    x = _parabola_step(tau - f0, df0, c_ahead, c_astern)
    # The root is >= 0 iff tau >= T(0, y): monotonicity.
    ahead = tau >= f0
    inf = jnp.asarray(jnp.inf, tau.dtype)
    lo = jnp.where(ahead, 0.0, -inf)
    hi = jnp.where(ahead, inf, 0.0)
    c_max = jnp.max(jnp.abs(value))
    ulps = _TOLERANCE_ULPS * jnp.finfo(tau.dtype).eps
    y2 = y * y
    abs_tau = jnp.abs(tau)

    def thrust_and_slope(x):
        return jax.jvp(lambda x: model.scaled_coefficients(x, y)[0], (x,), (jnp.ones_like(x),))

    def step(x, lo, hi):
        f, fx = thrust_and_slope(x)
        residual = tau - f
        lo = jnp.where(residual >= 0, jnp.maximum(lo, x), lo)
        hi = jnp.where(residual <= 0, jnp.minimum(hi, x), hi)
        candidate = x + _parabola_step(residual, fx, c_ahead, c_astern)
        inside = (candidate >= lo) & (candidate <= hi)
        # A step can only leave the bracket past a finite end (it goes towards the root), so the bisection is
        # defined; the guard keeps x if rounding ever says otherwise.
        finite = jnp.isfinite(lo) & jnp.isfinite(hi)
        x_next = jnp.where(inside, candidate, jnp.where(finite, 0.5 * (lo + hi), x))
        converged = jnp.abs(residual) <= ulps * (abs_tau + c_max * (x * x + y2))
        # A converged point keeps the x whose residual was measured.
        return jnp.where(converged, x, x_next), lo, hi, converged

    # A fixed number of steps, unrolled into one elementwise kernel: enough for a model whose g stays well above 0
    # (measured: 5 in float64, 3 in float32 for the fits in fits/); then, only while some point has not converged
    # (near an inflection of T(n), where convergence is slow), more steps up to MAX_STEPS.
    fixed = _FIXED_STEPS_FLOAT32 if jnp.finfo(tau.dtype).bits <= 32 else _FIXED_STEPS
    for _ in range(fixed):
        x, lo, hi, _ = step(x, lo, hi)

    def body(state):
        i, x, lo, hi, _ = state
        x, lo, hi, converged = step(x, lo, hi)
        return i + 1, x, lo, hi, jnp.all(converged)

    def not_done(state):
        i, _, _, _, done = state
        return (i < MAX_STEPS) & ~done

    _, x, _, _, _ = lax.while_loop(not_done, body, (fixed, x, lo, hi, jnp.asarray(False)))
    return x


# ---------------------------------------------------------------------------------------------------------------
# The table: the section speed on the unit diamond |y| + |w| = 1, w = sign(tau) sqrt|tau|, as a function of one angle
# coordinate p (module docstring, "The inverse by homogeneity")
# ---------------------------------------------------------------------------------------------------------------

#: Cells of the coarse uniform grid in p (a multiple of 4: p = 0, 1, 2, 3, 4 are cell boundaries).
DEFAULT_CELLS = 2048
#: Largest change of the advance angle over one table segment, in degrees.
DEFAULT_ANGLE_STEP_DEG = 0.1
#: Samples of the advance angle (uniform in beta) that decide how finely each cell is subdivided.
_ANGLE_SAMPLES = 2**16
#: Most segments per cell, and in all (a model whose g touches 0 would need infinitely many).
_MAX_PER_CELL = 2**14
_MAX_SEGMENTS = 2**20


def _diamond(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point (y, w) with |y| + |w| = 1 at the angle coordinate p in [0, 4] (see `_angle_coordinate`)."""
    upper = p <= 2.0
    q = np.where(upper, p - 1.0, 3.0 - p)
    y = 1.0 - np.abs(q)
    return np.where(upper, y, -y), q


def _diamond_jnp(p: Array) -> tuple[Array, Array]:
    upper = p <= 2.0
    q = jnp.where(upper, p - 1.0, 3.0 - p)
    y = 1.0 - jnp.abs(q)
    return jnp.where(upper, y, -y), q


def _angle_coordinate(model: CoefficientModel, gamma: Array) -> tuple[Array, Array, Array, Array]:
    """`(p, x, y, w)` at the advance angle beta = pi - gamma, gamma in [0, 2 pi] (increasing with n at fixed v_a):
    the operating point `(x, y) = (cos beta, sin beta) / rho_1` on the diamond, `w = sign(C_T) sqrt|C_T| / rho_1`,
    `rho_1 = |sin beta| + sqrt|C_T|`, and its angle coordinate `p = 1 + w` (gamma <= pi, v_a >= 0) or `3 - w`."""
    beta = jnp.pi - gamma
    c_t = model.coefficients(beta)[0]
    sigma = jnp.sign(c_t) * jnp.sqrt(jnp.abs(c_t))
    cos_b, sin_b = jnp.cos(beta), jnp.sin(beta)
    rho = jnp.abs(sin_b) + jnp.abs(sigma)
    w = sigma / rho
    return jnp.where(gamma <= jnp.pi, 1.0 + w, 3.0 - w), cos_b / rho, sin_b / rho, w


@eqx.filter_jit
def _sample_coordinate(model: CoefficientModel, gamma: Array) -> Array:
    return _angle_coordinate(model, gamma)[0]


@eqx.filter_jit
def _node_points(model: CoefficientModel, p: Array) -> tuple[Array, Array, Array, Array, Array]:
    """`(x, y, w, F_x, F_y)` on the diamond at the angle coordinates p: gamma by bisection (p is nondecreasing in
    gamma), then the point in closed form. An error of gamma moves the point along the curve, so x is consistent
    with its own p to rounding even where p(gamma) is flat or steep."""
    lo = jnp.zeros_like(p)
    hi = jnp.full_like(p, 2.0 * jnp.pi)

    def bisect(_, bracket):
        lo, hi = bracket
        mid = 0.5 * (lo + hi)
        below = _angle_coordinate(model, mid)[0] < p
        return jnp.where(below, mid, lo), jnp.where(below, hi, mid)

    # 2 pi / 2^64 is below the spacing of float64 numbers near pi: the bracket has closed.
    lo, hi = lax.fori_loop(0, 64, bisect, (lo, hi))
    x = _angle_coordinate(model, 0.5 * (lo + hi))[1]
    # Where p(gamma) is steep (near zero thrust, p = 1 or 3, p - 1 ~ sqrt(gamma - gamma_0)) the bisection leaves the
    # point off its p by up to 2e-8; two Newton steps on F(x, y) = w |w| at the exact (y, w) of p put it there.
    y, w = _diamond_jnp(p)
    ones = jnp.ones_like(x)
    for _ in range(2):
        f, f_x = jax.jvp(lambda x: model.scaled_coefficients(x, y)[0], (x,), (ones,))
        x = x + jnp.where(f_x > 0, (w * jnp.abs(w) - f) / jnp.where(f_x > 0, f_x, 1.0), 0.0)
    f_x = jax.jvp(lambda x: model.scaled_coefficients(x, y)[0], (x,), (ones,))[1]
    f_y = jax.jvp(lambda y: model.scaled_coefficients(x, y)[0], (y,), (ones,))[1]
    return x, y, w, f_x, f_y


def _segment_counts(model: CoefficientModel, cells: int, angle_step: float) -> np.ndarray:
    """Segments per cell so that beta changes by at most `angle_step` (rad) over each segment (uniform in p within
    a cell): the cell's largest d(gamma)/dp, from samples uniform in beta, times the cell width over the step."""
    gamma = np.linspace(0.0, 2.0 * np.pi, _ANGLE_SAMPLES + 1)
    p = np.array(_sample_coordinate(model, jnp.asarray(gamma)), dtype=np.float64)
    p[0], p[-1] = 0.0, 4.0
    p = np.maximum.accumulate(p)  # rounding only: p is increasing for a monotone model
    dp = np.diff(p)
    slope = np.where(dp > 0, np.diff(gamma) / np.where(dp > 0, dp, 1.0), np.inf)  # d(gamma)/dp per interval
    width = 4.0 / cells
    need = np.zeros(cells)
    first = np.clip(np.floor(p[:-1] / width).astype(np.int64), 0, cells - 1)
    last = np.clip(np.ceil(p[1:] / width).astype(np.int64) - 1, 0, cells - 1)
    np.maximum.at(need, first, slope)
    np.maximum.at(need, last, slope)
    # Cells strictly inside one sample interval (where p is steep in gamma) take that interval's slope.
    centre = (np.arange(cells) + 0.5) * width
    cover = np.clip(np.searchsorted(p, centre) - 1, 0, slope.size - 1)
    need = np.maximum(need, slope[cover])
    # Safety factor 2 against the variation of the slope between samples.
    counts = np.ceil(np.minimum(2.0 * need * width / angle_step, _MAX_PER_CELL))
    return np.maximum(counts, 1).astype(np.int64)


def _build_tables(model: CoefficientModel, cells: int, angle_step: float) -> tuple[Any, ...]:
    """`(packed cells, a0, a1, a2, a3, shift)`, NumPy arrays in float64 (see `InverseMap`). Concrete model only."""
    counts = _segment_counts(model, cells, angle_step)
    total = int(counts.sum())
    if total > _MAX_SEGMENTS:
        raise ValueError(
            f"inverse_map: the {_describe(model)} model needs {total} table segments (more than {_MAX_SEGMENTS}); "
            "its g(beta) is too close to 0 somewhere: use a larger angle_step_deg"
        )
    offsets = np.concatenate([[0], np.cumsum(counts)])
    cell = np.repeat(np.arange(cells), counts)
    j = np.arange(total) - offsets[cell]
    p = np.append((cell + j / counts[cell]) * (4.0 / cells), 4.0)
    # Padded to a power of two so that models of one kind share one compilation.
    padded = np.full(1 << int(p.size - 1).bit_length(), 4.0)
    padded[: p.size] = p
    x, _, w, fx, fy = (np.array(a, dtype=np.float64)[: p.size] for a in _node_points(model, jnp.asarray(padded)))
    # One-sided slopes dx/dp per segment: the direction of increasing p along the diamond is (-sign q, +1) for
    # y >= 0 and (-sign q, -1) for y < 0, with the signs of the segment's interior (p = 0..4 integers are kinks).
    ym, wm = _diamond(0.5 * (p[:-1] + p[1:]))
    dy = -np.sign(wm)
    dw = np.where(ym >= 0, 1.0, -1.0)

    def slope(i):
        # x(y, w) solves F(x, y) = w |w|: dx = (-F_y dy + 2 |w| dw) / F_x.
        return (-fy[i] * dy + 2.0 * np.abs(w[i]) * dw) / fx[i]

    h = np.diff(p)
    z0, z1 = x[:-1], x[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        m0, m1 = slope(np.arange(total)) * h, slope(np.arange(1, total + 1)) * h
    secant = z1 - z0
    # F_x = 0 (g = 0 at a node): the secant instead of an infinite slope.
    m0 = np.where(np.isfinite(m0), m0, secant)
    m1 = np.where(np.isfinite(m1), m1, secant)
    a2 = 3.0 * secant - 2.0 * m0 - m1
    a3 = -2.0 * secant + m0 + m1
    # Packed in one int32 (one gather per point): the count in the low `shift` bits, the first segment above them.
    shift = int(counts.max()).bit_length()
    if int(offsets[-2]) >= 1 << (31 - shift):
        raise ValueError(
            f"inverse_map: the {_describe(model)} model needs {total} table segments, up to {int(counts.max())} in "
            "one cell, more than one int32 can index: use a larger angle_step_deg or fewer cells"
        )
    packed = (offsets[:-1] << shift) | counts
    return packed.astype(np.int32), z0, m0, a2, a3, shift


@functools.lru_cache(maxsize=16)
def _host_tables(model: CoefficientModel, cells: int, angle_step: float) -> tuple[Any, ...]:
    """The tables of a concrete model in the default float dtype, cached by value."""
    with jax.ensure_compile_time_eval():
        canonical = jax.tree.map(
            lambda a: jnp.asarray(a, dtype=float) if jnp.issubdtype(jnp.asarray(a).dtype, jnp.floating) else a, model
        )
        packed, *coefficients, shift = _build_tables(canonical, cells, angle_step)
        dtype = jnp.result_type(float)
        return (jnp.asarray(packed), *(jnp.asarray(c, dtype) for c in coefficients), shift)


class InverseMap(eqx.Module):
    """The inverse thrust map of one propeller as a table, built once by `inverse_map` and reusable by
    `shaft_speed(inverse_map, thrust, v_a)` (module docstring, "The inverse by homogeneity").

    By homogeneity the section speed x at the root is `rho_1 Z(p)`, with `w = sign(T) sqrt(|T| / (0.5 rho A))`,
    `rho_1 = |v_a| + |w|` and p in [0, 4] an angle coordinate of the direction of `(v_a, w)` (`1 + w / rho_1` for
    v_a >= 0, `3 - w / rho_1` for v_a < 0). Z is tabulated as a piecewise cubic Hermite interpolant on segments
    whose advance angle changes by at most `angle_step_deg` (uniform in p inside each of the uniform cells, with
    the number of segments per cell chosen from samples uniform in beta), with exact end slopes from the model.

    Fields:
        propeller: the propeller (its parameters carry the derivatives; the tables carry none).
        cells: int32 per cell, `offset << shift | count`: the first segment of the cell and how many it has.
        a0, a1, a2, a3: the cubic `a0 + t (a1 + t (a2 + t a3))` of each segment, t in [0, 1] (dimensionless: x on
            the diamond |v_a| + |w| = 1, in m/s per (m/s)).
        shift: the bit position of the offset in `cells` (static).
        polish: whether one Newton step on `T(n, v_a) = T` follows the table (static; default True).
    """

    propeller: Propeller
    cells: Array
    a0: Array
    a1: Array
    a2: Array
    a3: Array
    shift: int = eqx.field(static=True)
    polish: bool = eqx.field(static=True, default=True)

    @property
    def segments(self) -> int:
        """The number of table segments."""
        return int(self.a0.shape[0])

    def __call__(self, thrust: ArrayLike, v_a: ArrayLike) -> Array:
        """`shaft_speed(self, thrust, v_a)`."""
        return shaft_speed(self, thrust, v_a)


def inverse_map(
    propeller: Propeller,
    *,
    cells: int = DEFAULT_CELLS,
    angle_step_deg: float = DEFAULT_ANGLE_STEP_DEG,
    polish: bool = True,
) -> InverseMap:
    """The reusable inverse thrust map of `propeller` (see `InverseMap`); `shaft_speed` builds it itself (once per
    distinct model, cached) when given a Propeller.

    Checks the model first (`check_invertible`: refuses non-monotone models and origin smoothing). The model's
    parameters must be concrete. `cells` (a positive multiple of 4) sets the coarse grid and `angle_step_deg` the
    largest change of the advance angle over one segment (degrees; a cell never gets more than 16384 segments, which
    bounds the table where g is nearly 0). With the defaults the bundled fits need 8200 to 41100 segments (0.26 to
    1.3 MB) and a build takes 0.03 to 0.1 s after a first compilation of 1 to 3 s per model kind. `polish=False` skips
    the Newton step: about 1.5 times as fast, and within 2.2e-11 of the thrust terms in float64 (7.3e-7 in float32)
    for the bundled fits instead of rounding (module docstring, "The inverse by homogeneity").
    """
    if isinstance(propeller, InverseMap):
        propeller = propeller.propeller
    check_invertible(propeller)
    if not (isinstance(cells, int) and cells > 0 and cells % 4 == 0):
        raise ValueError(f"inverse_map: cells must be a positive multiple of 4, got {cells!r}")
    if not (np.isfinite(angle_step_deg) and 0 < angle_step_deg <= 10):
        raise ValueError(f"inverse_map: angle_step_deg must be in (0, 10], got {angle_step_deg!r}")
    with jax.ensure_compile_time_eval():  # as in check_invertible: the cache's comparison is concrete
        packed, a0, a1, a2, a3, shift = _host_tables(propeller.model, cells, float(np.deg2rad(angle_step_deg)))
    return InverseMap(propeller, packed, a0, a1, a2, a3, shift, bool(polish))


def _table_section_speed(imap: InverseMap, tau: Array, y: Array) -> Array:
    """x from the table at (tau, y) (one dtype), then optionally one Newton step on F(x, y) = tau."""
    dtype = tau.dtype
    cells = imap.cells.shape[0]
    segments = imap.a0.shape[0]
    w = jnp.sign(tau) * jnp.sqrt(jnp.abs(tau))
    rho = jnp.abs(y) + jnp.abs(w)
    ok = rho > 0
    q = jnp.where(ok, w / jnp.where(ok, rho, 1.0), 0.0)
    # y = -0.0 counts as y >= 0: p = 0 and p = 4 are the same direction (astern bollard), p = 2 ahead bollard.
    p = jnp.where(y >= 0, 1.0 + q, 3.0 - q) * (cells / 4)
    cell = jnp.clip(jnp.floor(p).astype(jnp.int32), 0, cells - 1)  # clipped after the cast: NaN stays in range
    f = p - cell.astype(dtype)
    # One gather for the cell: XLA:CPU recomputes a gather's index chain at every use of its result, so every
    # table value is used once (measured: two int32 tables instead of the packed one cost 1.5x).
    packed = imap.cells[cell]
    count = (packed & ((1 << imap.shift) - 1)).astype(dtype)
    fc = f * count
    j = jnp.minimum(jnp.floor(fc), count - 1.0)
    t = fc - j
    k = jnp.clip((packed >> imap.shift) + j.astype(jnp.int32), 0, segments - 1)
    a0, a1, a2, a3 = (a.astype(dtype) for a in (imap.a0, imap.a1, imap.a2, imap.a3))
    x = rho * (a0[k] + t * (a1[k] + t * (a2[k] + t * a3[k])))
    if imap.polish:
        # One Newton step (forward-mode slope; a forward-difference slope measured no faster): the table's error,
        # about 1e-11 of x, is squared, so the result is at rounding. No step where F_x = 0 (only in the origin disk,
        # where F is 0) or where the step is not finite (F overflowed).
        model = imap.propeller.model
        f_val, f_x = jax.jvp(lambda x: model.scaled_coefficients(x, y)[0], (x,), (jnp.ones_like(x),))
        positive = f_x > 0
        step = jnp.where(positive, (tau - f_val) / jnp.where(positive, f_x, 1.0), 0.0)
        x = jnp.where(jnp.isfinite(step), x + step, x)
    return x


def _propeller_of(target: Propeller | InverseMap) -> Propeller:
    return target.propeller if isinstance(target, InverseMap) else target


@eqx.filter_custom_jvp
def _shaft_speed(target: Propeller | InverseMap, thrust: Array, v_a: Array) -> Array:
    """n from the table (an InverseMap) or from the iterative solver (a Propeller: traced models only)."""
    propeller = _propeller_of(target)
    k = BLADE_SPEED_FACTOR * propeller.diameter
    tau = thrust / (0.5 * propeller.rho * propeller.disk_area)
    tau, y = jnp.broadcast_arrays(tau, v_a)
    if isinstance(target, InverseMap):
        x = _table_section_speed(target, tau, y)
    else:
        x = _solve_section_speed(propeller.model, tau, y)
    return rotation_sign(propeller.handedness) * x / k


@_shaft_speed.def_jvp
def _shaft_speed_jvp(primals, tangents):
    target, thrust, v_a = primals
    t_target, t_thrust, t_va = tangents
    n = _shaft_speed(target, thrust, v_a)
    propeller = _propeller_of(target)
    # The tables are derived data: only the propeller's parameters carry derivatives.
    t_prop = t_target.propeller if isinstance(target, InverseMap) and t_target is not None else t_target

    def residual(p, t, v):
        return p.thrust(n, v) - t

    # dT/dn at the root, and the change of the residual T(n, v_a; theta) - T* at fixed n.
    dt_dn = jax.jvp(lambda n: propeller.thrust(n, v_a), (n,), (jnp.ones_like(n),))[1]
    _, d_residual = eqx.filter_jvp(residual, (propeller, thrust, v_a), (t_prop, t_thrust, t_va))
    if d_residual is None:
        return n, jnp.zeros_like(n)
    d_residual = jnp.broadcast_to(d_residual, n.shape).astype(n.dtype)
    # Where dT/dn = 0 (the origin, and the origin disk, where T is identically 0) the slope is unbounded: the
    # module's convention is a zero derivative (double `where`, no 1/0).
    flat = dt_dn == 0
    dn = jnp.where(flat, 0.0, -d_residual / jnp.where(flat, 1.0, dt_dn))
    return n, dn


# Compiled once per model structure, dtype and shape, so that eager calls are one dispatch (under an outer jit it is
# inlined).
_shaft_speed_jit = eqx.filter_jit(_shaft_speed)


def _working_dtype(*arrays: Any):
    dtype = jnp.result_type(*arrays)
    return dtype if jnp.issubdtype(dtype, jnp.floating) else jnp.result_type(float)


def shaft_speed(propeller: Propeller | InverseMap, thrust: ArrayLike, v_a: ArrayLike) -> Array:
    """The shaft speed n (rev/s, signed) at which `propeller` gives the thrust `thrust` (N) at advance speed `v_a`
    (m/s): the unique root of `propeller.thrust(n, v_a) = thrust`.

    `propeller` is a Propeller or its `InverseMap` (`inverse_map(propeller)`, reusable). Given a Propeller with a
    concrete model, the map is built (once per distinct model, cached, 0.03 to 0.1 s after a first compilation per
    model kind; under `jax.jit` with the propeller closed over, once at tracing, its tables then constants of the
    compiled function) and used: n
    from the table by homogeneity, then one Newton step (module docstring, "The inverse by homogeneity").
    Given a Propeller whose model is traced (passed through `eqx.filter_jit`, `vmap` over models), the table
    cannot be built (its size depends on the model) and the iterative solver is used (module docstring).

    Broadcasts `thrust` against `v_a`; works under `jit`, `vmap`, `grad`, `jacfwd`/`jacrev` and `hessian`, with
    derivatives (also with respect to the propeller's parameters) by the implicit function theorem. Either
    handedness (a left-handed propeller gives ahead thrust at n < 0). The dtype is that of the inputs and the
    propeller together (float32 inputs with a float32 propeller stay float32).

    Accuracy: the thrust at the returned n equals `thrust` to within a few machine epsilons of
    `|thrust| + max|C_T| 0.5 rho A r^2` (the rounding of one thrust evaluation), r the section inflow speed at the
    root (measured over the (T, v_a) plane for the bundled fits: 6.6e-16 in float64, 2.7e-7 in float32; without the
    Newton step, `inverse_map(..., polish=False)`, 2.2e-11 and 7.3e-7). Finite everywhere it is
    defined (finite inputs whose r^2 does not overflow): at thrust = 0, at v_a = 0 and across n = 0. At
    thrust = v_a = 0 the value is n = 0 with zero derivatives (a convention: `dn/dT` is unbounded there; see the
    module docstring, "The origin").

    Raises a ValueError if the model is not monotone in n (`g(beta) < 0` somewhere: an O-model from Wageningen
    data, say), naming the model and the angle, or if the propeller has origin smoothing (module docstring,
    "Refusal", for the behaviour with traced models).
    """
    if isinstance(propeller, InverseMap):
        target = propeller
        prop = propeller.propeller
    elif isinstance(propeller, Propeller):
        target = prop = propeller
    else:
        raise TypeError(f"shaft_speed: propeller must be a Propeller or an InverseMap, got {type(propeller).__name__}")
    dtype = _working_dtype(thrust, v_a, prop.diameter, prop.rho)
    thrust = jnp.asarray(thrust, dtype)
    v_a = jnp.asarray(v_a, dtype)
    traced = _is_traced(prop.model)
    if isinstance(target, Propeller):
        if traced:
            if prop.origin_radius > 0:
                check_invertible(prop)  # raises: origin smoothing is refused before anything is traced
        else:
            target = inverse_map(prop)  # checks the model (cached)
    n = _shaft_speed_jit(target, thrust, v_a)
    if traced and isinstance(target, Propeller):
        n = _traced_check(prop.model, n, dtype)
    return n


# ---------------------------------------------------------------------------------------------------------------
# The thruster: the steady-state voltage for a thrust
# ---------------------------------------------------------------------------------------------------------------


class ThrustSetpoint(eqx.Module):
    """The steady state of a thruster that gives a demanded thrust (`voltage_for_thrust`). A pytree of arrays of
    the broadcast shape of (thrust, v_a); every field is signed as in docs/conventions.md.

    Fields:
        thrust: the demanded thrust T in N.
        v_a: the advance speed in m/s.
        shaft_speed: n in rev/s with `T(n, v_a) = thrust`.
        torque: the propeller torque Q in N m at (n, v_a).
        voltage: the motor voltage V in V at which dn/dt = 0: `V = k omega + R i`.
        current: the armature current i in A: `k i = Q + tau_f(omega)` (motor torque balances propeller torque and
            friction).
        electrical_power: `V i` in W drawn from the supply (< 0 when braking regeneratively).
        shaft_power: `Q omega` in W delivered to the propeller.
        copper_power: `i^2 R` in W; friction_power: `tau_f omega` in W. `electrical = copper + friction + shaft`.
        within_limit: True where `|V| <= max_voltage` of the motor (the setpoint is reachable).
    """

    thrust: Array
    v_a: Array
    shaft_speed: Array
    torque: Array
    voltage: Array
    current: Array
    electrical_power: Array
    shaft_power: Array
    copper_power: Array
    friction_power: Array
    within_limit: Array

    def to_json(self) -> dict[str, Any]:
        """The fields as plain numbers (scalars) or nested lists (arrays)."""
        return {f.name: np.asarray(getattr(self, f.name)).tolist() for f in dataclasses.fields(self)}


def voltage_for_thrust(thruster: Thruster, thrust: ArrayLike, v_a: ArrayLike) -> ThrustSetpoint:
    """The steady-state motor voltage, current and powers at which `thruster` gives `thrust` (N) at advance speed
    `v_a` (m/s).

    `n = shaft_speed(thruster.propeller, thrust, v_a)`, then the torque balance of docs/conventions.md with
    dn/dt = 0: `k i = Q(n, v_a) + tau_f(omega)` and `V = k omega + R i`. Broadcasts, and works under `jit`, `vmap`
    and `grad` like `shaft_speed` (the same refusals and the same convention at thrust = v_a = 0, where the
    derivatives of n are 0). The voltage is not clipped: `within_limit` says whether `|V| <= max_voltage`.
    """
    if not isinstance(thruster, Thruster):
        raise TypeError(f"voltage_for_thrust: thruster must be a Thruster, got {type(thruster).__name__}")
    prop, motor = thruster.propeller, thruster.motor
    n = shaft_speed(prop, thrust, v_a)
    thrust = jnp.broadcast_to(jnp.asarray(thrust, n.dtype), n.shape)
    v_a = jnp.broadcast_to(jnp.asarray(v_a, n.dtype), n.shape)
    omega = angular_velocity(n)
    torque = prop.torque(n, v_a)
    friction = motor.friction_torque(omega)
    current = (torque + friction) / motor.torque_constant
    voltage = motor.torque_constant * omega + motor.resistance * current
    return ThrustSetpoint(
        thrust=thrust,
        v_a=v_a,
        shaft_speed=n,
        torque=torque,
        voltage=voltage,
        current=current,
        electrical_power=voltage * current,
        shaft_power=torque * omega,
        copper_power=current * current * motor.resistance,
        friction_power=friction * omega,
        within_limit=jnp.abs(voltage) <= motor.max_voltage,
    )
