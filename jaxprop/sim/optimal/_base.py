"""The one role of the solvers of `jaxprop.sim.optimal`: a minimiser of a scalar function of a 1-D array
(`AbstractMinimiser`). Its alternatives are Newton's method with exact Hessians in a trust region
(`NewtonTrustRegion`, `_newton.py`) and L-BFGS (`LBFGS`, `_lbfgs.py`); both return an `OptimisationResult`, so a
comparison (scripts/energy_optimal.py) runs either through one call.
"""

from __future__ import annotations

import abc
from collections.abc import Callable

import equinox as eqx
from jax.typing import ArrayLike

from ..._core import Array
from ._result import OptimisationResult, _check_budget


class AbstractMinimiser(eqx.Module):
    """A minimiser with its settings: `minimise(fun, x0)` minimises `fun` (1-D array -> scalar) from `x0` and
    returns an `OptimisationResult`. Every one stops when the infinity norm of the gradient is below `gtol` or
    after `max_iter` iterations (a positive integer; what counts as an iteration is the minimiser's own).

    A concrete minimiser (final) has the fields `max_iter` and `gtol` and the method `minimise`.
    """

    max_iter: eqx.AbstractVar[int]
    gtol: eqx.AbstractVar[float]

    def __check_init__(self):
        _check_budget(type(self).__name__, self.max_iter, self.gtol)

    @abc.abstractmethod
    def minimise(self, fun: Callable[[Array], Array], x0: ArrayLike) -> OptimisationResult:
        """Minimise `fun` from `x0` with these settings."""
