"""jaxprop: four-quadrant propeller models in JAX.

The library is a stack of sub-packages, each importing only from those before it (a test holds it to that):

    models -> propeller -> analysis -> data -> fitting | sim -> export -> plots -> cli

* `jaxprop.models`: coefficient models C_T(beta), C_Q(beta) (Fourier, H, L, harmonic, scaled, tabulated, the
  open-water extension), their constraints; every model kind is defined and registered here;
* `jaxprop.propeller`: a model at a diameter, density and handedness; kinematics; the inverse thrust map;
* `jaxprop.analysis`: open-water curves and facts, smoothness checks, grids (sharded), bollard corrections;
* `jaxprop.data`: the data kinds (samples, open-water tables, thruster and bench data, regression polynomials) and
  the source of a fit, bundled data, readers and writers, validation, the SOURCE grammar;
* `jaxprop.fitting`: constrained fits to data (`fit`, `fit_batch`, `bootstrap`, `fit_with_prior`), typed results,
  the Wageningen prior and its leave-one-set-out validation, `resolve` (the grammar with fit result files);
* `jaxprop.sim`: motor, ESC, thruster, vehicles, closed loops, optimal control (never imports fitting);
* `jaxprop.export`: tables, C, FMU and thrust maps for other tools; `jaxprop.plots`: figures; `jaxprop.cli`.

The most used names are also here (`jaxprop.fit`, `jaxprop.LModel`, `jaxprop.Propeller`, ...). Sub-packages load on
first use, so `import jaxprop` stays cheap. Conventions (units, signs, handedness) are those of
docs/conventions.md. Importing jaxprop changes no global JAX setting: enable float64 yourself with
`jax.config.update("jax_enable_x64", True)` before creating arrays, when you need it (fitting, Hessian checks,
comparisons to 1e-12).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

#: The sub-packages, in the order their imports run.
SUBPACKAGES = ("models", "propeller", "analysis", "data", "fitting", "sim", "export", "plots", "cli")

# The top-level names and the sub-package each comes from (loaded on first access, PEP 562).
_NAMES = {
    "models": (
        "AsymmetricScaledModel",
        "CoefficientModel",
        "FourierModel",
        "HModel",
        "HarmonicModel",
        "LModel",
        "ScaledModel",
        "bseries_lmodel",
        "lift_drag_coefficients",
        "lift_drag_to_thrust_torque",
        "monotonicity",
        "passivity",
        "thrust_torque_to_lift_drag",
    ),
    "propeller": (
        "HullInteraction",
        "InverseMap",
        "Propeller",
        "QUADRANT_NAMES",
        "advance_angle",
        "advance_ratio_from_angle",
        "angle_from_advance_ratio",
        "bollard_correction",
        "check_invertible",
        "inverse_map",
        "pitch_angle_from_ratio",
        "pitch_ratio_from_angle",
        "quadrant",
        "quadrant_name",
        "shaft_speed",
    ),
    "analysis": (
        "BollardFit",
        "OpenWaterFacts",
        "efficiency_from_angle",
        "fit_bollard",
        "four_quadrant_efficiency",
        "ideal_efficiency",
        "momentum_thrust_coefficient",
        "open_water",
        "open_water_facts",
        "thrust_loading",
    ),
    "fitting": (
        "BootstrapResult",
        "FitConfig",
        "FitError",
        "FitMetrics",
        "FitResult",
        "bootstrap",
        "fit",
        "fit_batch",
        "fit_with_prior",
        "load_fit",
        "resolve",
        "wageningen_prior",
        "write_fit",
    ),
    "sim": ("DCMotor", "ESC", "ESCFit", "ThrustSetpoint", "Thruster", "fit_esc", "voltage_for_thrust"),
    "data": (
        "BSeriesPolynomial",
        "KaNozzlePolynomial",
        "OpenWaterRangeError",
        "OpenWaterTable",
        "Samples",
        "Source",
        "ThrusterData",
        "nearest_reference",
        "read",
    ),
}
_HOME = {name: package for package, names in _NAMES.items() for name in names}

# The same names as a literal list, for type checkers (tests/test_layering.py checks the three lists agree).
__all__ = [
    "ESC",
    "QUADRANT_NAMES",
    "SUBPACKAGES",
    "AsymmetricScaledModel",
    "BSeriesPolynomial",
    "BollardFit",
    "BootstrapResult",
    "CoefficientModel",
    "DCMotor",
    "ESCFit",
    "FitConfig",
    "FitError",
    "FitMetrics",
    "FitResult",
    "FourierModel",
    "HModel",
    "HarmonicModel",
    "HullInteraction",
    "InverseMap",
    "KaNozzlePolynomial",
    "LModel",
    "OpenWaterFacts",
    "OpenWaterRangeError",
    "OpenWaterTable",
    "Propeller",
    "Samples",
    "ScaledModel",
    "Source",
    "ThrustSetpoint",
    "Thruster",
    "ThrusterData",
    "__version__",
    "advance_angle",
    "advance_ratio_from_angle",
    "analysis",
    "angle_from_advance_ratio",
    "bollard_correction",
    "bootstrap",
    "bseries_lmodel",
    "check_invertible",
    "cli",
    "data",
    "efficiency_from_angle",
    "export",
    "fit",
    "fit_batch",
    "fit_bollard",
    "fit_esc",
    "fit_with_prior",
    "fitting",
    "four_quadrant_efficiency",
    "ideal_efficiency",
    "inverse_map",
    "lift_drag_coefficients",
    "lift_drag_to_thrust_torque",
    "load_fit",
    "models",
    "momentum_thrust_coefficient",
    "monotonicity",
    "nearest_reference",
    "open_water",
    "open_water_facts",
    "passivity",
    "pitch_angle_from_ratio",
    "pitch_ratio_from_angle",
    "plots",
    "propeller",
    "quadrant",
    "quadrant_name",
    "read",
    "resolve",
    "shaft_speed",
    "sim",
    "thrust_loading",
    "thrust_torque_to_lift_drag",
    "voltage_for_thrust",
    "wageningen_prior",
    "write_fit",
]


if not TYPE_CHECKING:  # at run time only: a type checker sees the names below, and a misspelt one is an error

    def __getattr__(name: str) -> Any:
        if name in SUBPACKAGES:
            return importlib.import_module(f"{__name__}.{name}")
        if name in _HOME:
            value = getattr(importlib.import_module(f"{__name__}.{_HOME[name]}"), name)
            globals()[name] = value  # later look-ups skip this function
            return value
        raise AttributeError(f"module 'jaxprop' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


if TYPE_CHECKING:  # for type checkers and editors: the same names, imported eagerly (a test checks they agree)
    from . import analysis, cli, data, export, fitting, models, plots, propeller, sim
    from .analysis import (
        BollardFit,
        OpenWaterFacts,
        efficiency_from_angle,
        fit_bollard,
        four_quadrant_efficiency,
        ideal_efficiency,
        momentum_thrust_coefficient,
        open_water,
        open_water_facts,
        thrust_loading,
    )
    from .data import (
        BSeriesPolynomial,
        KaNozzlePolynomial,
        OpenWaterRangeError,
        OpenWaterTable,
        Samples,
        Source,
        ThrusterData,
        nearest_reference,
        read,
    )
    from .fitting import (
        BootstrapResult,
        FitConfig,
        FitError,
        FitMetrics,
        FitResult,
        bootstrap,
        fit,
        fit_batch,
        fit_with_prior,
        load_fit,
        resolve,
        wageningen_prior,
        write_fit,
    )
    from .models import (
        AsymmetricScaledModel,
        CoefficientModel,
        FourierModel,
        HarmonicModel,
        HModel,
        LModel,
        ScaledModel,
        bseries_lmodel,
        lift_drag_coefficients,
        lift_drag_to_thrust_torque,
        monotonicity,
        passivity,
        thrust_torque_to_lift_drag,
    )
    from .propeller import (
        QUADRANT_NAMES,
        HullInteraction,
        InverseMap,
        Propeller,
        advance_angle,
        advance_ratio_from_angle,
        angle_from_advance_ratio,
        bollard_correction,
        check_invertible,
        inverse_map,
        pitch_angle_from_ratio,
        pitch_ratio_from_angle,
        quadrant,
        quadrant_name,
        shaft_speed,
    )
    from .sim import (
        ESC,
        DCMotor,
        ESCFit,
        Thruster,
        ThrustSetpoint,
        fit_esc,
        voltage_for_thrust,
    )
