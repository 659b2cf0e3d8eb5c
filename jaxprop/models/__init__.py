"""Coefficient models C_T(beta), C_Q(beta): the base class and lift/drag frame rotation, the Fourier (O-) model,
Healey's H-model, the L-model, the harmonic lift/drag model, scaled and asymmetric variants, the tabulated model and
the paper's open-water extension (every kind registered here), the constraints every
fit checks (monotone thrust in n, passivity), and the B-series L-model atlas. Angles in radians, conventions in
docs/conventions.md.
"""

from ._asymmetric import AsymmetricScaledModel
from ._bands import AbstractBands
from ._base import (
    CoefficientModel,
    lift_drag_coefficients,
    lift_drag_to_thrust_torque,
    lift_drag_to_thrust_torque_cs,
    model_from_json,
    model_kinds,
    thrust_torque_to_lift_drag,
    thrust_torque_to_lift_drag_cs,
    value_hash,
)
from ._bseries import DEGREE, BSeriesAtlas, bseries_atlas, bseries_lmodel
from ._constraints import (
    DEFAULT_SAMPLES,
    MonotonicityReport,
    PassivityReport,
    monotonicity,
    monotonicity_criterion,
    passivity,
)
from ._evaluate import JET_BLOCK, JET_ORDER, coefficient_jets, coefficient_jets_cs
from ._fourier import FourierModel, angle_harmonics, fourier_series
from ._harmonic import HarmonicModel
from ._open_water import OpenWaterExtension
from ._scaled import ScaledModel
from ._sinusoidal import HModel, LModel
from ._tabulated import INTERPOLATIONS, TabulatedModel

__all__ = [
    "DEFAULT_SAMPLES",
    "DEGREE",
    "INTERPOLATIONS",
    "JET_BLOCK",
    "JET_ORDER",
    "AbstractBands",
    "AsymmetricScaledModel",
    "BSeriesAtlas",
    "CoefficientModel",
    "FourierModel",
    "HModel",
    "HarmonicModel",
    "LModel",
    "MonotonicityReport",
    "OpenWaterExtension",
    "PassivityReport",
    "ScaledModel",
    "TabulatedModel",
    "angle_harmonics",
    "bseries_atlas",
    "bseries_lmodel",
    "coefficient_jets",
    "coefficient_jets_cs",
    "fourier_series",
    "lift_drag_coefficients",
    "lift_drag_to_thrust_torque",
    "lift_drag_to_thrust_torque_cs",
    "model_from_json",
    "model_kinds",
    "monotonicity",
    "monotonicity_criterion",
    "passivity",
    "thrust_torque_to_lift_drag",
    "thrust_torque_to_lift_drag_cs",
    "value_hash",
]
