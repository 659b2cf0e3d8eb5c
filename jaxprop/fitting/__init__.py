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

from ._api import (
    POOR_FIT_RATIO as POOR_FIT_RATIO,
    BootstrapResult as BootstrapResult,
    bootstrap as bootstrap,
    fit as fit,
    fit_batch as fit_batch,
)
from ._config import FitConfig as FitConfig, Settings as Settings
from ._objective import residuals as residuals
from ._parametrisation import (
    HarmonicParametrisation as HarmonicParametrisation,
    HParametrisation as HParametrisation,
    LParametrisation as LParametrisation,
    Parametrisation as Parametrisation,
    parametrisation as parametrisation,
    register as register,
    registered as registered,
)
from ._posterior import (
    Posterior as Posterior,
    PosteriorFit as PosteriorFit,
    fit_with_prior as fit_with_prior,
    laplace_hessian as laplace_hessian,
    posterior_model as posterior_model,
)
from ._report import (
    FOUR_QUADRANT_BAR as FOUR_QUADRANT_BAR,
    QUALITY_BAR as QUALITY_BAR,
    ConstraintMargins as ConstraintMargins,
    FitMetrics as FitMetrics,
    FourQuadrantMetrics as FourQuadrantMetrics,
    Identifiability as Identifiability,
    QualityItem as QualityItem,
    constraint_margins as constraint_margins,
    four_quadrant_quality as four_quadrant_quality,
    quality as quality,
)
from ._result import (
    RESULT_FORMAT as RESULT_FORMAT,
    BollardCorrection as BollardCorrection,
    FitError as FitError,
    FitResult as FitResult,
    load_fit as load_fit,
    write_fit as write_fit,
)
from ._solve import solve as solve, solve_batch as solve_batch
from ._targets import FitData as FitData, Targets as Targets, fit_data as fit_data
