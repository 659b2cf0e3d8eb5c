"""Energy-optimal manoeuvres: the seed paper's motivating problem, at small scale.

Choose the motor voltages over a horizon (piecewise constant on N intervals) so that the vehicle reaches a target
pose and comes back to rest, with its shafts stopped, spending as little electrical energy as possible. The terminal
conditions enter as a quadratic penalty and the voltage bound |V| <= V_max as a C^2 penalty on the excess, so the
problem is unconstrained and as smooth as the propeller model allows: that is the point of the comparison. Two
solvers, both from libraries: Newton's method with exact Hessians in a trust region (`ExactNewton`, an optimistix
quasi-Newton minimiser whose Hessian is the exact one, with an exact trust-region step for indefinite Hessians),
and L-BFGS (optax, zoom line search). Both are `AbstractMinimiser`s (`NewtonTrustRegion`, `LBFGS`), as
well as functions (`newton_trust_region`, `lbfgs`).

The objective is made dimensionless: `E / energy_scale + (penalty / 2) sum(residual_k / scale_k)^2 + bound term`,
with decision variables `z = V / V_max`.
"""

from ._base import AbstractMinimiser as AbstractMinimiser
from ._lbfgs import LBFGS as LBFGS, lbfgs as lbfgs
from ._manoeuvre import Manoeuvre as Manoeuvre, ManoeuvreReport as ManoeuvreReport
from ._newton import (
    ExactNewton as ExactNewton,
    ExactTrustRegionDescent as ExactTrustRegionDescent,
    NewtonTrustRegion as NewtonTrustRegion,
    NoiseTolerantTrustRegion as NoiseTolerantTrustRegion,
    newton_trust_region as newton_trust_region,
    trust_region_step as trust_region_step,
)
from ._result import (
    OptimisationResult as OptimisationResult,
    convergence_order as convergence_order,
    quadratic_steps as quadratic_steps,
)

__all__ = [
    "LBFGS",
    "AbstractMinimiser",
    "ExactNewton",
    "ExactTrustRegionDescent",
    "Manoeuvre",
    "ManoeuvreReport",
    "NewtonTrustRegion",
    "NoiseTolerantTrustRegion",
    "OptimisationResult",
    "convergence_order",
    "lbfgs",
    "newton_trust_region",
    "quadratic_steps",
    "trust_region_step",
]
