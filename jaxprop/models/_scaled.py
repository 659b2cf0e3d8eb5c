"""Four-quadrant coefficient models: C_T(beta) and C_Q(beta), and the lift/drag frame.

Three models of the seed paper (Häusler et al. 2013), each an immutable pytree (`equinox.Module`):

* `FourierModel`: the "O-model", a Fourier series in beta (the Wageningen tables, any number of harmonics);
* `HModel`: Healey's sinusoidal lift and drag, `c_L = c_Lmax sin 2 alpha`, `c_D = c_Dmax (1 - cos 2 alpha) / 2`;
* `LModel`: the paper's model, `c_L = c_Lmax sin 2 (alpha - o_L)`,
  `c_D = (c_Dmax - c_Dmin)(1 - cos 2 (alpha - o_D)) / 2 + c_Dmin`.

Conventions (docs/conventions.md): angles in radians, `alpha = phi - beta` with phi the pitch angle, and the frame
rotation `C_T = c_L cos(beta) - c_D sin(beta)`, `(2/0.7) C_Q = c_L sin(beta) + c_D cos(beta)` (docs/derivations.md,
"Errata of the seed paper", item 2: the paper's printed eq. 9 has sign slips; these are the relations it actually
uses). C_T > 0 and C_Q > 0 in ahead running.

Every model evaluates from `(cos(beta), sin(beta))` (`coefficients_cs`), so that a propeller can pass the direction
of its inflow without calling atan2, sin or cos on the hot path: the harmonics follow by recurrence and the double
angle of the H- and L-models by the identities `cos 2b = c^2 - s^2`, `sin 2b = 2 c s`.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np
from jax.typing import ArrayLike

from .._core import Array, check_finite, concrete_value, float_array

# The base class and frame rotation, the O-model and the H/L-models live in their own modules; this one re-exports
# them (with the private helpers tests, docs and jaxprop.export name) and holds the scaled model.
from ._base import (
    CoefficientModel,
)


class ScaledModel(CoefficientModel):
    """A model with its thrust and torque coefficients scaled: `(k_T C_T, k_Q C_Q)`.

    The seed paper's Remark 1: correction factors that make a published propeller's bollard thrust and torque match
    a manufacturer's at maximum speed (see `jaxprop.bollard_correction`). Scaling C_T and C_Q by different
    factors changes the power balance; passivity is kept for positive factors only where c_D stays >= 0, which
    `jaxprop.fitting.constraint_margins` reports.

    **Arguments:** `model` (any `CoefficientModel`), `thrust_factor` k_T > 0, `torque_factor` k_Q > 0.
    """

    kind: ClassVar[str] = "scaled"

    model: CoefficientModel
    thrust_factor: Array
    torque_factor: Array

    def __init__(self, model: CoefficientModel, thrust_factor: ArrayLike, torque_factor: ArrayLike = 1.0):
        if not isinstance(model, CoefficientModel):
            raise TypeError(f"ScaledModel: model must be a CoefficientModel, got {type(model).__name__}")
        for name, value in (("thrust_factor", thrust_factor), ("torque_factor", torque_factor)):
            check_finite(f"ScaledModel: {name}", value)
            v = concrete_value(value)
            if v is not None and np.any(v <= 0):
                raise ValueError(f"ScaledModel: {name} must be > 0, got {v}")
        self.model = model
        self.thrust_factor = float_array(thrust_factor)
        self.torque_factor = float_array(torque_factor)

    def design_pitch_angle(self) -> Array | None:
        return self.model.design_pitch_angle()

    def display_name(self) -> str:
        return f"{type(self).__name__}({self.model.display_name()})"

    def fourier_series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        inner = self.model.fourier_series()
        if inner is None:
            return None
        k_t, k_q = float(self.thrust_factor), float(self.torque_factor)
        return k_t * inner[0], k_t * inner[1], k_q * inner[2], k_q * inner[3]

    def summary(self) -> str:
        k_t, k_q = float(self.thrust_factor), float(self.torque_factor)
        return f"scaled (k_T = {k_t!r}, k_Q = {k_q!r}) {self.model.summary()}"

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        c_t, c_q = self.model.coefficients_cs(cos_b, sin_b)
        return self.thrust_factor * c_t, self.torque_factor * c_q

    def scaled_coefficients(self, x: ArrayLike, y: ArrayLike) -> tuple[Array, Array]:
        a_t, a_q = self.model.scaled_coefficients(x, y)
        return self.thrust_factor * a_t, self.torque_factor * a_q
