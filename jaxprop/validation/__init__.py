"""How far the models can be trusted, measured: the leave-one-set-out validation of the Wageningen four-quadrant
prior over the 13 bundled sets (each set's open-water table and design against its own four-quadrant series),
against today's L fit, the nearest set scaled to the data, the prior alone and the posterior.
`scripts/prior_validation.py` writes docs/prior-validation.md from it."""

from ._prior import (
    GRID,
    TARGETS,
    CaseResult,
    MethodErrors,
    leave_one_out_case,
    miss_causes,
    open_water_table,
    target_misses,
)

__all__ = [
    "GRID",
    "TARGETS",
    "CaseResult",
    "MethodErrors",
    "leave_one_out_case",
    "miss_causes",
    "open_water_table",
    "target_misses",
]
