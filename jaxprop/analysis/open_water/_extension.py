"""`OpenWaterExtension`: an open-water polynomial extended to four quadrants (`jaxprop.analysis.open_water`
docstring)."""

from __future__ import annotations

from typing import ClassVar

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import BLADE_SPEED_FACTOR, check_finite
from ...models import CoefficientModel
from ._curves import (
    open_water,
)
from ._facts import open_water_facts
from ._polynomial import (
    OpenWaterPolynomial,
)

__all__ = ["OpenWaterExtension"]

Array = jnp.ndarray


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
    def fit_to(cls, model: CoefficientModel | OpenWaterPolynomial, j_max: float | None = None) -> OpenWaterExtension:
        """Least-squares quadratic K_T(J), K_Q(J) of a model's first-quadrant curves on 0 <= J <= j_max
        (default: its zero thrust)."""
        if j_max is None:
            j_max = open_water_facts(model).j_zero_thrust
        J = np.linspace(0.0, float(j_max), 200)
        if isinstance(model, OpenWaterPolynomial):
            k_t, k_q, _ = (np.asarray(x) for x in model.open_water(J))
        else:
            k_t, k_q, _ = (np.asarray(x) for x in open_water(model, J))
        basis = np.stack([np.ones_like(J), J, J * J], axis=1)
        coef_t = np.linalg.lstsq(basis, k_t, rcond=None)[0]
        coef_q = np.linalg.lstsq(basis, k_q, rcond=None)[0]
        return cls(coef_t, coef_q)

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        c = jnp.asarray(cos_b)
        s = jnp.asarray(sin_b)
        scale = 8.0 / (BLADE_SPEED_FACTOR**2 * jnp.pi)
        terms = (c * jnp.abs(c), BLADE_SPEED_FACTOR * s * c, BLADE_SPEED_FACTOR**2 * s * s * jnp.sign(c))

        def series(a):
            return scale * (a[0] * terms[0] + a[1] * terms[1] + a[2] * terms[2])

        return series(self.k_t), series(self.k_q)
