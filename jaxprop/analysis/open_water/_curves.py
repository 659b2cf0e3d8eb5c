"""The open-water curves of `jaxprop.analysis.open_water`: K_T, K_Q and eta_0 of a four-quadrant model over J (both
covers), the efficiency over all quadrants, and the momentum-theory ideal efficiency (conventions in the
`jaxprop.analysis.open_water` docstring)."""

from __future__ import annotations

from collections.abc import Sequence

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import BLADE_SPEED_FACTOR, Array, angle_from_advance_ratio, concrete_value, is_host_value, safe_ratio
from ...models import CoefficientModel


def coefficient_scale(J: ArrayLike) -> Array:
    """`(pi/8) (J^2 + 0.49 pi^2)`: the factor taking C_T, C_Q to K_T, K_Q at advance ratio J."""
    J = np.asarray(J, dtype=float) if is_host_value(J) else jnp.asarray(J)  # NumPy in, NumPy out
    return (np.pi / 8.0) * (J * J + BLADE_SPEED_FACTOR**2)  # pyright: ignore[reportReturnType]


def open_water(model: CoefficientModel, J: ArrayLike | Sequence[float]) -> tuple[Array, Array, Array]:
    """First-quadrant open-water characteristics `(K_T, K_Q, eta_0)` at advance ratios J >= 0.

    `eta_0 = J K_T / (2 pi K_Q)`; where K_Q = 0 it is `+-inf` (sign of J K_T), or 0 if J K_T = 0 too.

    **Arguments:**

    - `model`: any `CoefficientModel`.
    - `J`: advance ratio(s), >= 0 (a negative concrete J raises a ValueError; see `four_quadrant_efficiency`
      for the other quadrants).
    """
    value = concrete_value(J)
    if value is not None and (value < 0).any():
        raise ValueError(f"open_water: J must be >= 0 (first quadrant), got min {value.min()}")
    J = jnp.asarray(J)
    # beta = atan(J / 0.7 pi): cos and sin by algebra, beta in [0, pi/2).
    hyp = jnp.sqrt(J * J + BLADE_SPEED_FACTOR**2)
    c_t, c_q = model.coefficients_cs(BLADE_SPEED_FACTOR / hyp, J / hyp)
    scale = coefficient_scale(J)
    k_t = scale * c_t
    k_q = scale * c_q
    return k_t, k_q, safe_ratio(J * k_t, 2.0 * jnp.pi * k_q)


def efficiency_from_angle(model: CoefficientModel, beta: ArrayLike) -> Array:
    """Four-quadrant efficiency `eta = T v_a / (Q omega) = 0.35 tan(beta) C_T / C_Q` at advance angle beta.

    Equal to `J C_T / (2 pi C_Q)` with `J = 0.7 pi tan(beta)`, the same for either handedness. Where C_Q = 0 or
    beta = +-pi/2 (n = 0) the value is the IEEE limit (see `open_water`).
    """
    beta = jnp.asarray(beta)
    c, s = jnp.cos(beta), jnp.sin(beta)
    c_t, c_q = model.coefficients_cs(c, s)
    # 0.35 tan(b) C_T / C_Q = (0.35 s C_T) / (c C_Q)
    return safe_ratio(0.5 * 0.7 * s * c_t, c * c_q)


def four_quadrant_efficiency(model: CoefficientModel, J: ArrayLike) -> tuple[Array, Array]:
    """Efficiency over the whole J axis on both branches of the double cover (the seed paper's Fig. 5).

    For any real J (negative too) returns `(eta_n_positive, eta_n_negative)`: the efficiency at
    `beta = atan(J / 0.7 pi)` (n > 0 for a right-handed propeller: ahead for J >= 0, crash ahead for J < 0) and at
    `beta + pi` (n < 0: back for J >= 0, crash back for J < 0). For the H- and L-models, which have odd harmonics only,
    the two branches coincide.
    """
    beta = angle_from_advance_ratio(J)
    return efficiency_from_angle(model, beta), efficiency_from_angle(model, beta + jnp.pi)


def momentum_thrust_coefficient(k_t: ArrayLike, J: ArrayLike) -> Array:
    """Momentum-theory thrust loading `c_T^M = T / (0.5 rho A v_a^2) = (8/pi) K_T / J^2` (infinite at J = 0)."""
    J = jnp.asarray(J)
    return safe_ratio((8.0 / jnp.pi) * jnp.asarray(k_t), J * J)


def ideal_efficiency(ct_momentum: ArrayLike) -> Array:
    """Ideal (actuator disk) efficiency `2 / (1 + sqrt(1 + c_T^M))` of momentum theory, for `c_T^M >= 0`."""
    return 2.0 / (1.0 + jnp.sqrt(1.0 + jnp.asarray(ct_momentum)))


def thrust_loading(k_t: ArrayLike, J: ArrayLike) -> Array:
    """`K_T / J^2 = (pi/8) c_T^M`: the abscissa of the seed paper's Fig. 6 (and van Lammeren et al. 1969)."""
    J = jnp.asarray(J)
    return safe_ratio(jnp.asarray(k_t), J * J)
