"""The asymmetric scaled model: a reference model whose C_T and C_Q are scaled by factors that blend from
the ahead value at beta = 0 to the astern value at beta = pi (docs/derivations.md, "Asymmetric bollard
correction"): `k(beta) = (k_ahead + k_astern) / 2 + (k_ahead - k_astern) / 2 cos(beta)`."""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from jax.typing import ArrayLike

from .._core import Array, check_positive, float_array, polar_unit
from ._base import CoefficientModel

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

    kind: ClassVar[str] = "asymmetric-scaled"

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
        values = {
            "thrust_ahead": thrust_ahead,
            "thrust_astern": thrust_astern,
            "torque_ahead": torque_ahead,
            "torque_astern": torque_astern,
        }
        for name, value in values.items():
            check_positive(f"AsymmetricScaledModel: {name}", value)
        self.model = model
        self.thrust_ahead = float_array(thrust_ahead)
        self.thrust_astern = float_array(thrust_astern)
        self.torque_ahead = float_array(torque_ahead)
        self.torque_astern = float_array(torque_astern)

    def design_pitch_angle(self) -> Array | None:
        return self.model.design_pitch_angle()

    def display_name(self) -> str:
        return f"{type(self).__name__}({self.model.display_name()})"

    def fourier_series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        # k(beta) C(beta) with k = m + d cos(beta): one harmonic more than the inner model's, exactly (cos b cos kb
        # and cos b sin kb are half sums of the neighbouring harmonics).
        inner = self.model.fourier_series()
        if inner is None:
            return None
        out = []
        for (ahead, astern), (a, b) in (
            ((self.thrust_ahead, self.thrust_astern), (inner[0], inner[1])),
            ((self.torque_ahead, self.torque_astern), (inner[2], inner[3])),
        ):
            m, d = 0.5 * (float(ahead) + float(astern)), 0.5 * (float(ahead) - float(astern))
            out += list(_times_cos_blend(a, b, m, d))
        return out[0], out[1], out[2], out[3]

    def summary(self) -> str:
        return (
            f"asymmetric scaled (k_T = {float(self.thrust_ahead)!r} ahead, {float(self.thrust_astern)!r} astern; "
            f"k_Q = {float(self.torque_ahead)!r} ahead, {float(self.torque_astern)!r} astern) "
            f"{self.model.summary()}"
        )

    def factors_cs(self, cos_b: ArrayLike) -> tuple[Array, Array]:
        """`(k_T, k_Q)` at the advance angle whose cosine is `cos_b`."""
        return (
            _blend(self.thrust_ahead, self.thrust_astern, cos_b),
            _blend(self.torque_ahead, self.torque_astern, cos_b),
        )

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


def _times_cos_blend(a: np.ndarray, b: np.ndarray, m: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of `(m + d cos beta) (sum a_k cos k beta + b_k sin k beta)` (b_0 ignored)."""
    size = a.size + 1
    ca, cb = np.zeros(size), np.zeros(size)
    ca[: a.size] += m * a
    cb[: b.size] += m * b
    cb[0] = 0.0
    for k in range(a.size):
        ca[k + 1] += 0.5 * d * a[k]
        cb[k + 1] += 0.5 * d * (b[k] if k else 0.0)
        if k == 0:
            ca[1] += 0.5 * d * a[0]  # cos(-b) = cos(b): the k - 1 = -1 term lands on harmonic 1
        else:
            ca[k - 1] += 0.5 * d * a[k]
            if k > 1:
                cb[k - 1] += 0.5 * d * b[k]  # sin(0) = 0: nothing lands on b_0
    return ca, cb
