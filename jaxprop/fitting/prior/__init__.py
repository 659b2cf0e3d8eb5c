"""The four-quadrant prior of a fit: a Gaussian over the harmonic-4 model's curve coefficients learnt from the
Wageningen series (`GaussianPrior`, `WageningenPrior`, `wageningen_prior`), and the Laplace posterior a fit with it
leaves (`Posterior`). `jaxprop.fitting.fit_with_prior` fits with it; `jaxprop.fitting.leave_one_out_case` measures
how far it can be trusted (docs/prior-validation.md)."""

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
from ._wageningen import (
    wageningen_prior as wageningen_prior,
    wageningen_set_names as wageningen_set_names,
    wageningen_sets as wageningen_sets,
)

__all__ = [
    "DATA_SIGMA",
    "DESIGN_RANGE",
    "N_COEFFICIENTS",
    "PREDICTION_ANGLES",
    "BollardPrediction",
    "GaussianPrior",
    "Posterior",
    "PriorSet",
    "WageningenPrior",
    "build_prior",
    "coefficient_model",
    "curve_basis",
    "curve_coefficients",
    "design_features",
    "design_warnings",
    "wageningen_prior",
    "wageningen_set_names",
    "wageningen_sets",
]
