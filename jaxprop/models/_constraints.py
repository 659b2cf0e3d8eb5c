"""Model-level constraint checks shared by fitting and `jaxprop check`: monotonicity in n and passivity.

* Monotonicity in shaft speed, by an exact one-dimensional criterion: at fixed v_a,
  `dT/dn = 0.5 rho A (0.7 pi D) r g(beta)` with `g = 2 C_T cos(beta) - C_T'(beta) sin(beta)`, so T increases with n
  for every v_a iff `g >= 0` for all beta (likewise Q with C_Q).
* Passivity: `T v_a - Q omega = -0.5 rho A r^3 c_D(beta)` (docs/conventions.md, power balance), so the propeller is
  passive everywhere iff the minimum of c_D over all angles is >= 0.

Both are properties of the coefficient model alone (no diameter, density or envelope). The reports are frozen
dataclasses; a verdict is True only when its evidence is a finite number that satisfies the constraint (a NaN or
infinite margin is never "monotone" or "passive").
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import JsonCodec
from ._base import CoefficientModel, thrust_torque_to_lift_drag_cs
from ._evaluate import coefficient_jets

__all__ = [
    "MonotonicityReport",
    "PassivityReport",
    "monotonicity",
    "monotonicity_criterion",
    "passivity",
]

DEFAULT_SAMPLES = 14400  # 0.025 deg


def _nonnegative(value: float) -> bool:
    """`value >= 0` for a finite value; False for NaN and +-inf (no evidence)."""
    return bool(math.isfinite(value) and value >= 0)


def _wrap_deg(angle: float) -> float:
    """An angle in radians as degrees in [-180, 180)."""
    return float(np.rad2deg(np.mod(angle + np.pi, 2 * np.pi) - np.pi))


def _check_samples(samples: int) -> int:
    if isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 16:
        raise ValueError(f"samples must be a whole number >= 16, got {samples!r}")
    return int(samples)


def monotonicity_criterion(model: CoefficientModel, beta: ArrayLike, index: int = 0) -> jax.Array:
    """`g(beta) = 2 C cos(beta) - C'(beta) sin(beta)` (dimensionless, the shape of beta) with C = C_T (index 0) or
    C_Q (index 1) and beta in radians: the sign of dT/dn (dQ/dn) at fixed v_a at advance angle beta."""
    beta = jnp.asarray(beta)
    value, slope = jax.jvp(lambda b: model.coefficients(b)[index], (beta,), (jnp.ones_like(beta),))
    return 2.0 * value * jnp.cos(beta) - slope * jnp.sin(beta)


def _criterion_derivatives(model: CoefficientModel, beta: float, index: int) -> tuple[float, float, float]:
    """g, g' and g'' at one angle, from the model's jets (g = 2 C cos - C' sin, differentiated by hand)."""
    (c0, c1, c2, c3) = coefficient_jets(model, np.asarray([beta]))[:, index, 0]
    cos_b, sin_b = np.cos(beta), np.sin(beta)
    g = 2.0 * c0 * cos_b - c1 * sin_b
    d1 = c1 * cos_b - 2.0 * c0 * sin_b - c2 * sin_b
    d2 = -3.0 * c1 * sin_b - 2.0 * c0 * cos_b - c3 * sin_b
    return float(g), float(d1), float(d2)


def _curves(model: CoefficientModel, beta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """g of thrust and of torque, and c_D, at the angles beta (NumPy, from one compiled program per model kind)."""
    jets = coefficient_jets(model, beta, order=1)
    cos_b, sin_b = np.cos(beta), np.sin(beta)
    (c_t, c_q), (d_t, d_q) = jets[0], jets[1]
    c_d = np.asarray(thrust_torque_to_lift_drag_cs(c_t, c_q, cos_b, sin_b)[1])
    return 2.0 * c_t * cos_b - d_t * sin_b, 2.0 * c_q * cos_b - d_q * sin_b, c_d


def _refine_minimum(model: CoefficientModel, index: int, beta0: float, g0: float, step: float) -> tuple[float, float]:
    """Local minimum of g near beta0 by Newton steps on g' = 0; keeps the grid value if Newton wanders off."""
    b, best_b, best_g = beta0, beta0, g0
    for _ in range(8):
        value, d1, d2 = _criterion_derivatives(model, b, index)
        if value < best_g:
            best_b, best_g = b, value
        if not (d2 > 0) or abs(d1) < 1e-15:
            break
        b = b - d1 / d2
        if abs(b - beta0) > 2 * step:
            break
    return best_b, best_g


def _argmin(values: np.ndarray) -> int:
    """Index of the minimum, or of the first NaN if there is one (a NaN must not hide behind a finite minimum)."""
    bad = np.flatnonzero(np.isnan(values))
    return int(bad[0]) if bad.size else int(np.argmin(values))


@dataclasses.dataclass(frozen=True)
class MonotonicityReport(JsonCodec):
    """Monotonicity of thrust and torque in shaft speed n at fixed v_a, over all advance angles.

    Fields:
        thrust_margin: min over beta of `g_T(beta) = 2 C_T cos(beta) - C_T'(beta) sin(beta)` (dimensionless);
            NaN if the model gives NaN somewhere.
        thrust_worst_beta_deg: the advance angle of that minimum, degrees in [-180, 180).
        monotone_thrust: True iff `thrust_margin` is finite and >= 0 (T non-decreasing in n for every v_a).
        torque_margin, torque_worst_beta_deg, monotone_torque: the same for C_Q (Q non-decreasing in n).
    """

    thrust_margin: float
    thrust_worst_beta_deg: float
    monotone_thrust: bool
    torque_margin: float
    torque_worst_beta_deg: float
    monotone_torque: bool


@dataclasses.dataclass(frozen=True)
class PassivityReport(JsonCodec):
    """Passivity (`T v_a - Q omega <= 0` everywhere) from the minimum of the drag coefficient over all angles.

    Fields:
        min_drag_coefficient: min over beta of c_D (dimensionless); exact for the L-model (c_Dmin) and the H-model
            (0 at alpha = 0), sampled (`samples` angles) otherwise; NaN if the model gives NaN somewhere.
        min_drag_beta_deg: the advance angle of that minimum, degrees in [-180, 180).
        min_drag_alpha_deg: the angle of attack there, `alpha = phi - beta` in degrees, for models with a pitch angle
            phi (H, L); None otherwise.
        passive: True iff `min_drag_coefficient` is finite and >= 0.
    """

    min_drag_coefficient: float
    min_drag_beta_deg: float
    min_drag_alpha_deg: float | None
    passive: bool


def monotonicity(model: CoefficientModel, samples: int = DEFAULT_SAMPLES) -> MonotonicityReport:
    """Thrust and torque monotonicity in n by the exact criterion, over all beta: the minimum of g for thrust and
    torque (refined by Newton steps from the best of `samples` equally spaced angles), where it occurs, and the
    verdicts."""
    samples = _check_samples(samples)
    beta_np = np.linspace(-np.pi, np.pi, samples, endpoint=False)
    g_t, g_q, _ = _curves(model, beta_np)
    out: list[tuple[float, float, bool]] = []  # (margin, worst beta in degrees, monotone) for thrust, torque
    for index, g in ((0, g_t), (1, g_q)):
        i = _argmin(g)
        if math.isfinite(float(g[i])):
            b, value = _refine_minimum(model, index, float(beta_np[i]), float(g[i]), 2 * np.pi / samples)
        else:
            b, value = float(beta_np[i]), float(g[i])
        out.append((float(value), _wrap_deg(b), _nonnegative(float(value))))
    (thrust_margin, thrust_beta, thrust_ok), (torque_margin, torque_beta, torque_ok) = out
    return MonotonicityReport(thrust_margin, thrust_beta, thrust_ok, torque_margin, torque_beta, torque_ok)


def passivity(model: CoefficientModel, samples: int = DEFAULT_SAMPLES) -> PassivityReport:
    """Minimum of the drag coefficient over all angles and where it occurs (beta, and alpha = phi - beta for models
    with a pitch angle); passive iff it is finite and >= 0. Exact where the model knows its minimum
    (`CoefficientModel.exact_drag_minimum`: c_Dmin at alpha = o_D for the L-model, 0 at alpha = 0 for the H-model);
    the minimum over `samples` equally spaced angles otherwise."""
    samples = _check_samples(samples)
    beta = np.linspace(-np.pi, np.pi, samples, endpoint=False)
    c_d = _curves(model, beta)[2]
    i = _argmin(c_d)
    value, where = float(c_d[i]), float(beta[i])
    phi = model.design_pitch_angle()
    exact = model.exact_drag_minimum()
    if exact is not None:
        value, where = exact
    return PassivityReport(
        min_drag_coefficient=value,
        min_drag_beta_deg=_wrap_deg(where),
        min_drag_alpha_deg=None if phi is None else float(np.rad2deg(float(phi) - where)),
        passive=_nonnegative(value),
    )
