"""jaxprop: four-quadrant propeller models in JAX.

Conventions (units, signs, handedness) are those of docs/conventions.md. Importing jaxprop changes no global JAX
setting: enable float64 yourself with `jax.config.update("jax_enable_x64", True)` before creating arrays, when
you need it (fitting, Hessian checks, comparisons to 1e-12).
"""

from . import (
    bollard as bollard,
    constraints as constraints,
    data as data,
    esc as esc,
    export as export,
    fitting as fitting,
    inverse as inverse,
    kinematics as kinematics,
    sources as sources,
)
from ._conventions import QUADRANT_NAMES as QUADRANT_NAMES
from .bollard import (
    AsymmetricScaledModel as AsymmetricScaledModel,
    BollardFit as BollardFit,
    fit_bollard as fit_bollard,
    nearest_reference as nearest_reference,
)
from .coefficients import (
    CoefficientModel as CoefficientModel,
    FourierModel as FourierModel,
    HModel as HModel,
    LModel as LModel,
    ScaledModel as ScaledModel,
    lift_drag_coefficients as lift_drag_coefficients,
    lift_drag_to_thrust_torque as lift_drag_to_thrust_torque,
    thrust_torque_to_lift_drag as thrust_torque_to_lift_drag,
)
from .esc import ESC as ESC, ESCFit as ESCFit, fit_esc as fit_esc
from .fitting import (
    BootstrapResult as BootstrapResult,
    FitConfig as FitConfig,
    FitError as FitError,
    FitMetrics as FitMetrics,
    FitResult as FitResult,
    bootstrap as bootstrap,
    fit as fit,
    fit_batch as fit_batch,
    load_fit as load_fit,
    write_fit as write_fit,
)
from .harmonic import HarmonicModel as HarmonicModel
from .inverse import (
    InverseMap as InverseMap,
    ThrustSetpoint as ThrustSetpoint,
    check_invertible as check_invertible,
    inverse_map as inverse_map,
    shaft_speed as shaft_speed,
    voltage_for_thrust as voltage_for_thrust,
)
from .kinematics import (
    advance_angle as advance_angle,
    advance_ratio_from_angle as advance_ratio_from_angle,
    angle_from_advance_ratio as angle_from_advance_ratio,
    pitch_angle_from_ratio as pitch_angle_from_ratio,
    pitch_ratio_from_angle as pitch_ratio_from_angle,
    quadrant as quadrant,
    quadrant_name as quadrant_name,
)
from .open_water import (
    BSeriesPolynomial as BSeriesPolynomial,
    KaNozzlePolynomial as KaNozzlePolynomial,
    OpenWaterFacts as OpenWaterFacts,
    OpenWaterRangeError as OpenWaterRangeError,
    efficiency_from_angle as efficiency_from_angle,
    four_quadrant_efficiency as four_quadrant_efficiency,
    ideal_efficiency as ideal_efficiency,
    momentum_thrust_coefficient as momentum_thrust_coefficient,
    open_water as open_water,
    open_water_facts as open_water_facts,
    thrust_loading as thrust_loading,
)
from .propeller import Propeller as Propeller, bollard_correction as bollard_correction
from .sources import Source as Source

__version__ = "0.1.0"


def __getattr__(name: str):
    # `jaxprop.control` imports diffrax (0.3 s): loaded on first use, not with the package.
    if name == "control":
        import importlib

        return importlib.import_module(".control", __name__)
    raise AttributeError(f"module 'jaxprop' has no attribute {name!r}")
