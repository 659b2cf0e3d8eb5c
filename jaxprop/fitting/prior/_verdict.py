"""The verdict of the prior's predictive check (`jaxprop.fitting.prior.check_prior`, whose module docstring says
how the numbers are defined and where the limits come from): a typed record that a posterior and its result file
carry."""

from __future__ import annotations

import dataclasses

from ..._core import JsonCodec

__all__ = ["DESIGN_LIMIT", "FAMILY_LIMIT", "FAMILY_REFERENCE", "STATED_WEIGHT", "PriorCheck"]

#: The log Bayes factor (best candidate design over the given one) above which the given design is improbable.
DESIGN_LIMIT = 2.0
#: The misfit (squared Mahalanobis distance per data value, at the best candidate) above which the data lie outside
#: the family.
FAMILY_LIMIT = 0.4
#: About the largest misfit of a clean leave-one-set-out table (0.12, docs/prior-check.md): what a widened prior
#: aims at.
FAMILY_REFERENCE = 0.15
#: The stated design's share of the prior weight when the data disagree with it (the rest spread over the candidates).
STATED_WEIGHT = 0.5


@dataclasses.dataclass(frozen=True)
class PriorCheck(JsonCodec):
    """The data against the prior (`check_prior`; module docstring).

    - `design`: the given (Z, A_E/A_0, P/D), or None when the prior was weighted by the data alone.
    - `best_design`: the candidate design of the largest evidence.
    - `log_bayes_factor`: log evidence of `best_design` minus that of `design` (>= 0 up to the candidates' grid; 0
      without a design). Improbable above `DESIGN_LIMIT`.
    - `misfit`: squared Mahalanobis distance of the data from `best_design`'s prediction, per data value, less the
      expected share of the data's own noise (clipped at 0). Outside the family above `FAMILY_LIMIT`.
    - `noise`: the noise the data show, in C_T units (added in quadrature to `sigma`); `sigma`: DATA_SIGMA.
    - `points`: data values compared (C_T and C_Q of each point).
    - `warnings`: what the report and the result file say (empty when the prior fits).
    """

    design: tuple[float, float, float] | None
    best_design: tuple[float, float, float]
    log_bayes_factor: float
    misfit: float
    noise: float
    sigma: float
    points: int
    warnings: tuple[str, ...] = ()

    @property
    def design_improbable(self) -> bool:
        return self.log_bayes_factor > DESIGN_LIMIT

    @property
    def outside_family(self) -> bool:
        return self.misfit > FAMILY_LIMIT
