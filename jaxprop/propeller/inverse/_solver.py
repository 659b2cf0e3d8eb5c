"""The iterative solver of `jaxprop.propeller.inverse`, for models that are traced (`eqx.filter_jit` or `vmap` over
models), where a table of model-dependent size cannot be built (`jaxprop.propeller.inverse` docstring, "The iterative
solver").

It works in the section speed x = s 0.7 pi D n and the normalised thrust tau = T / (0.5 rho A).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import lax

from ..._core import Array
from ...models import CoefficientModel
from .._propeller import Propeller
from ._base import AbstractInverseMap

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


def direction_constants(model: CoefficientModel, dtype) -> tuple[Array, Array]:
    """C_T and dC_T/dbeta (per radian) of `model` at beta = 0, 180, 90, -90 deg, in `dtype`: the constants of the
    inverse map's start and bracket (bollard and zero shaft speed), and a scale for its error."""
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
    value, slope = direction_constants(model, tau.dtype)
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


class IterativeInverse(AbstractInverseMap):
    """The iterative solver as the inverse map of `propeller`: no table, so nothing of model-dependent size is built
    and the model may be traced (`eqx.filter_jit`, `vmap` over models). `shaft_speed` uses it for a Propeller whose
    model is traced; given one directly, it solves with it for a concrete model too (the model checked as
    `inverse_map` checks it, on the host; a traced one inside the computation).
    """

    propeller: Propeller

    def section_speed(self, tau: Array, y: Array) -> Array:
        """x by the safeguarded parabola iteration (`AbstractInverseMap.section_speed`)."""
        return _solve_section_speed(self.propeller.model, tau, y)
