"""The asymmetric scaled model: a reference model whose C_T and C_Q are scaled by factors that blend from
the ahead value at beta = 0 to the astern value at beta = pi (docs/derivations.md, "Asymmetric bollard
correction"): `k(beta) = (k_ahead + k_astern) / 2 + (k_ahead - k_astern) / 2 cos(beta)`."""

from __future__ import annotations

import jax.numpy as jnp
from jax.typing import ArrayLike

from .._core import check_positive, polar_unit
from ._base import CoefficientModel

Array = jnp.ndarray

__all__ = ["AsymmetricScaledModel"]


def _blend(ahead: Array, astern: Array, cos_b: ArrayLike) -> Array:
    return 0.5 * (ahead + astern) + 0.5 * (ahead - astern) * cos_b


class AsymmetricScaledModel(CoefficientModel):
    """A model with its thrust and torque coefficients scaled by factors that differ ahead and astern.

    `C_T = k_T(beta) C_T^ref(beta)`, `C_Q = k_Q(beta) C_Q^ref(beta)`, with
    `k(beta) = (k_ahead + k_astern) / 2 + (k_ahead - k_astern) / 2 cos(beta)` (beta in radians, docs/conventions.md):
    the ahead factor at bollard ahead (beta = 0), the astern factor at bollard astern (beta = pi). With equal factors
    it is `ScaledModel`. Like that one, unequal thrust and torque factors change the power balance: passivity and
    monotone thrust are not guaranteed by construction (`BollardFit` reports both margins).

    **Arguments:** `model` (any `CoefficientModel`), `thrust_ahead`, `thrust_astern`, `torque_ahead`,
    `torque_astern`: the factors, > 0 (dimensionless).
    """

    model: CoefficientModel
    thrust_ahead: Array
    thrust_astern: Array
    torque_ahead: Array
    torque_astern: Array

    def __init__(
        self,
        model: CoefficientModel,
        thrust_ahead: ArrayLike,
        thrust_astern: ArrayLike,
        torque_ahead: ArrayLike = 1.0,
        torque_astern: ArrayLike = 1.0,
    ):
        if not isinstance(model, CoefficientModel):
            raise TypeError(f"AsymmetricScaledModel: model must be a CoefficientModel, got {type(model).__name__}")
        values = {"thrust_ahead": thrust_ahead, "thrust_astern": thrust_astern, "torque_ahead": torque_ahead,
                  "torque_astern": torque_astern}  # fmt: skip
        for name, value in values.items():
            check_positive(f"AsymmetricScaledModel: {name}", value)
        self.model = model
        self.thrust_ahead = jnp.asarray(thrust_ahead, dtype=float)
        self.thrust_astern = jnp.asarray(thrust_astern, dtype=float)
        self.torque_ahead = jnp.asarray(torque_ahead, dtype=float)
        self.torque_astern = jnp.asarray(torque_astern, dtype=float)

    def factors_cs(self, cos_b: ArrayLike) -> tuple[Array, Array]:
        """`(k_T, k_Q)` at the advance angle whose cosine is `cos_b`."""
        return (_blend(self.thrust_ahead, self.thrust_astern, cos_b),
                _blend(self.torque_ahead, self.torque_astern, cos_b))  # fmt: skip

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        c_t, c_q = self.model.coefficients_cs(cos_b, sin_b)
        k_t, k_q = self.factors_cs(cos_b)
        return k_t * c_t, k_q * c_q

    def scaled_coefficients(self, x: ArrayLike, y: ArrayLike) -> tuple[Array, Array]:
        # The inner model's single-pass form times the factors at cos(beta) = x / r (`polar_unit`: exact where r^2
        # overflows, beta = 0 inside the origin disk, where the inner form and its derivatives are 0 anyway).
        a_t, a_q = self.model.scaled_coefficients(x, y)
        _, cos_b, _ = polar_unit(x, y)
        k_t, k_q = self.factors_cs(cos_b)
        return k_t * a_t, k_q * a_q
