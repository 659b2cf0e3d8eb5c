"""Constrained fitting of lift/drag models (L, H) to four-quadrant, open-water or thruster data.

The seed paper's problem (Häusler et al. 2013, section 3): choose the model parameters so that C_T(beta) and
C_Q(beta) match the data in the primary operating region (0 <= beta <= 50 deg by default), the first-quadrant
open-water efficiency keeps its physical shape, and thrust is monotone in shaft speed. Solved as a weighted nonlinear
least-squares problem by Levenberg-Marquardt (optimistix) from several starts at once, with passivity by
construction and the other constraints as exterior penalties whose weight grows until they hold; after the solve
every constraint is checked independently on a fine grid (docs/derivations.md has the criteria).

The package's modules, in the one direction their imports run: `_parametrisation` (one object per model kind) ->
`_config` (`FitConfig`, traced `Settings`) -> `_targets` (data -> `FitData`) -> `_objective` -> `_solve` ->
`_report` (typed metrics) -> `_result` (`FitResult`, files) -> `_api` (`fit`, `fit_batch`, `bootstrap`).
"""

# The compiled programs a fit keeps between processes (exported with jax.export; the CLI turns it on).
from .._core import set_program_cache
from ._api import (
    POOR_FIT_RATIO,
    START_BUCKET,
    BatchProblem,
    BootstrapResult,
    batch_problem,
    bootstrap,
    fit,
    fit_batch,
    shape_bucket,
)
from ._config import FitConfig, Settings
from ._objective import residuals
from ._parametrisation import (
    HarmonicParametrisation,
    HParametrisation,
    LParametrisation,
    Parametrisation,
    parametrisation,
    register,
    registered,
)
from ._posterior import (
    PosteriorFit,
    PriorTerm,
    design_prior,
    fit_with_prior,
    laplace_hessian,
    posterior_model,
    prior_objective,
)
from ._report import (
    FOUR_QUADRANT_BAR,
    QUALITY_BAR,
    ConstraintMargins,
    FitMetrics,
    FourQuadrantMetrics,
    Identifiability,
    ModelMetrics,
    QualityItem,
    constraint_margins,
    four_quadrant_quality,
    quality,
)
from ._result import RESULT_FORMAT, BollardCorrection, FitError, FitResult, load_fit, write_fit
from ._solve import PENALTY_WEIGHTS, RESTART_BUDGETS, Stage, penalty_schedule, solve, solve_batch, with_budget
from ._sources import GRAMMAR, resolve
from ._targets import FitData, Targets, fit_data
from ._validation import (
    STUDY_GRID,
    STUDY_TARGETS,
    CaseResult,
    MethodErrors,
    leave_one_out_case,
    miss_causes,
    open_water_table,
    target_misses,
)
from .prior import (
    DATA_SIGMA,
    DESIGN_RANGE,
    N_COEFFICIENTS,
    PREDICTION_ANGLES,
    BollardPrediction,
    GaussianPrior,
    Posterior,
    PriorCheck,
    PriorSet,
    WageningenPrior,
    build_prior,
    check_prior,
    coefficient_model,
    curve_basis,
    curve_coefficients,
    design_features,
    design_warnings,
    wageningen_prior,
    wageningen_set_names,
    wageningen_sets,
)

__all__ = [
    "DATA_SIGMA",
    "DESIGN_RANGE",
    "FOUR_QUADRANT_BAR",
    "GRAMMAR",
    "N_COEFFICIENTS",
    "PENALTY_WEIGHTS",
    "POOR_FIT_RATIO",
    "PREDICTION_ANGLES",
    "QUALITY_BAR",
    "RESTART_BUDGETS",
    "RESULT_FORMAT",
    "START_BUCKET",
    "STUDY_GRID",
    "STUDY_TARGETS",
    "BatchProblem",
    "BollardCorrection",
    "BollardPrediction",
    "BootstrapResult",
    "CaseResult",
    "ConstraintMargins",
    "FitConfig",
    "FitData",
    "FitError",
    "FitMetrics",
    "FitResult",
    "FourQuadrantMetrics",
    "GaussianPrior",
    "HParametrisation",
    "HarmonicParametrisation",
    "Identifiability",
    "LParametrisation",
    "MethodErrors",
    "ModelMetrics",
    "Parametrisation",
    "Posterior",
    "PosteriorFit",
    "PriorCheck",
    "PriorSet",
    "PriorTerm",
    "QualityItem",
    "Settings",
    "Stage",
    "Targets",
    "WageningenPrior",
    "batch_problem",
    "bootstrap",
    "build_prior",
    "check_prior",
    "coefficient_model",
    "constraint_margins",
    "curve_basis",
    "curve_coefficients",
    "design_features",
    "design_prior",
    "design_warnings",
    "fit",
    "fit_batch",
    "fit_data",
    "fit_with_prior",
    "four_quadrant_quality",
    "laplace_hessian",
    "leave_one_out_case",
    "load_fit",
    "miss_causes",
    "open_water_table",
    "parametrisation",
    "penalty_schedule",
    "posterior_model",
    "prior_objective",
    "quality",
    "register",
    "registered",
    "residuals",
    "resolve",
    "set_program_cache",
    "shape_bucket",
    "solve",
    "solve_batch",
    "target_misses",
    "wageningen_prior",
    "wageningen_set_names",
    "wageningen_sets",
    "with_budget",
    "write_fit",
]
