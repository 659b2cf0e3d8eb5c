"""The four-quadrant prior of a fit: a Gaussian over the harmonic-4 model's curve coefficients learnt from the
Wageningen series (`GaussianPrior`, `WageningenPrior`, `wageningen_prior`), and the Laplace posterior a fit with it
leaves (`Posterior`). `jaxprop.fitting.fit_with_prior` fits with it; `jaxprop.fitting.leave_one_out_case` measures
how far it can be trusted (docs/prior-validation.md)."""

from ._check import band_scale as band_scale, check_prior as check_prior, checked_prior as checked_prior
from ._gaussian import (
    DATA_SIGMA as DATA_SIGMA,
    DESIGN_RANGE as DESIGN_RANGE,
    N_COEFFICIENTS as N_COEFFICIENTS,
    PREDICTION_ANGLES as PREDICTION_ANGLES,
    BollardPrediction as BollardPrediction,
    GaussianPrior as GaussianPrior,
    Posterior as Posterior,
    PriorSet as PriorSet,
    WageningenPrior as WageningenPrior,
    build_prior as build_prior,
    coefficient_model as coefficient_model,
    curve_basis as curve_basis,
    curve_coefficients as curve_coefficients,
    design_features as design_features,
    design_warnings as design_warnings,
)
from ._verdict import (
    DESIGN_LIMIT as DESIGN_LIMIT,
    FAMILY_LIMIT as FAMILY_LIMIT,
    FAMILY_REFERENCE as FAMILY_REFERENCE,
    PriorCheck as PriorCheck,
)
from ._wageningen import (
    wageningen_prior as wageningen_prior,
    wageningen_set_names as wageningen_set_names,
    wageningen_sets as wageningen_sets,
)

__all__ = [
    "DATA_SIGMA",
    "DESIGN_LIMIT",
    "DESIGN_RANGE",
    "FAMILY_LIMIT",
    "FAMILY_REFERENCE",
    "N_COEFFICIENTS",
    "PREDICTION_ANGLES",
    "BollardPrediction",
    "GaussianPrior",
    "Posterior",
    "PriorCheck",
    "PriorSet",
    "WageningenPrior",
    "band_scale",
    "build_prior",
    "check_prior",
    "checked_prior",
    "coefficient_model",
    "curve_basis",
    "curve_coefficients",
    "design_features",
    "design_warnings",
    "wageningen_prior",
    "wageningen_set_names",
    "wageningen_sets",
]
