"""The seed paper's first-quadrant open-water model used in all four quadrants (`OpenWaterExtension`).

`J = v_a / (n D) = 0.7 pi tan(beta)`, `K_T = T / (rho n^2 D^4) = (pi/8) C_T (J^2 + 0.49 pi^2)`, K_Q likewise with
D^5. Made from a model's curves by `jaxprop.analysis.open_water_extension`, from an open-water polynomial by
`OpenWaterPolynomial.extension`, or from any curves by `OpenWaterExtension.from_curves`.
"""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import BLADE_SPEED_FACTOR, Array, check_finite
from ._base import CoefficientModel

__all__ = ["OpenWaterExtension"]


# ---------------------------------------------------------------------------------------------------------------
# The first-quadrant model extended to four quadrants by symmetry
# ---------------------------------------------------------------------------------------------------------------


class OpenWaterExtension(CoefficientModel):
    """The first-quadrant open-water model used in all four quadrants, as the seed paper describes it (section 2):
    `T = rho D^4 K_T(J) n |n|`, `Q = rho D^5 K_Q(J) n |n|` with `J = v_a / (|n| D)`, quadratic `K_T`, `K_Q`.

    As a four-quadrant coefficient model (docs/conventions.md), with `c = cos(beta)`, `s = sin(beta)`:
    `C_T = (8 / (0.49 pi^3)) (a0 c|c| + 0.7 pi a1 s c + 0.49 pi^2 a2 s^2 sign(c))`, and C_Q likewise. The `sign(c)`
    term makes thrust and torque jump at n = 0 (beta = +-90 deg) whenever v_a != 0: the model is not even
    continuous there, which is the paper's reason to use a four-quadrant model. In the first quadrant it is exactly
    the open-water polynomial.

    **Arguments:** `k_t`, `k_q`: ascending coefficients (a0, a1, a2) of K_T(J) and K_Q(J).
    """

    kind: ClassVar[str] = "open-water-extension"
    #: Points on 0 <= J <= J(K_T = 0) through which the quadratics are fitted to a model or a polynomial.
    FIT_POINTS: ClassVar[int] = 200

    k_t: Array
    k_q: Array

    def __init__(self, k_t: ArrayLike, k_q: ArrayLike):
        for name, value in (("k_t", k_t), ("k_q", k_q)):
            if np.shape(value) != (3,):
                raise ValueError(f"OpenWaterExtension: {name} must hold 3 coefficients (a0, a1, a2)")
            check_finite(f"OpenWaterExtension: {name}", value)
        self.k_t = jnp.asarray(k_t, dtype=float)
        self.k_q = jnp.asarray(k_q, dtype=float)

    @classmethod
    def from_curves(cls, J: ArrayLike, k_t: ArrayLike, k_q: ArrayLike) -> OpenWaterExtension:
        """Least-squares quadratic K_T(J), K_Q(J) through first-quadrant curves sampled at advance ratios `J`."""
        J = np.asarray(J, dtype=float)
        basis = np.stack([np.ones_like(J), J, J * J], axis=1)
        coef_t = np.linalg.lstsq(basis, np.asarray(k_t, dtype=float), rcond=None)[0]
        coef_q = np.linalg.lstsq(basis, np.asarray(k_q, dtype=float), rcond=None)[0]
        return cls(coef_t, coef_q)

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        c = jnp.asarray(cos_b)
        s = jnp.asarray(sin_b)
        scale = 8.0 / (BLADE_SPEED_FACTOR**2 * jnp.pi)
        terms = (c * jnp.abs(c), BLADE_SPEED_FACTOR * s * c, BLADE_SPEED_FACTOR**2 * s * s * jnp.sign(c))

        def series(a):
            return scale * (a[0] * terms[0] + a[1] * terms[1] + a[2] * terms[2])

        return series(self.k_t), series(self.k_q)
