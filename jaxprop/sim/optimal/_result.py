"""What the minimisers of `jaxprop.sim.optimal` return (`OptimisationResult`), how its convergence rate is read
(`quadratic_steps`, `convergence_order`), and the checks of their arguments shared by both."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import Array, JsonCodec


@dataclass(frozen=True)
class OptimisationResult(JsonCodec):
    """The outcome of `newton_trust_region` or `lbfgs`.

    Fields:
        method: "newton-tr" or "lbfgs".
        x: the last accepted iterate, shape (n,).
        value: the objective there.
        grad_norm: the infinity norm of the gradient there.
        iterations: accepted steps (moves of x; 0 if the start already met `gtol`).
        evaluations: evaluations of the objective with its gradient: for Newton one per trial point of the trust
            region (accepted or not), for L-BFGS one per line-search trial.
        hessians: exact Hessians evaluated (Newton: one per accepted point, the start included; L-BFGS: 0).
        converged: True if `grad_norm < gtol`.
        status: "converged", "max_iter" (the budget ran out), "collapsed" (the trust radius fell below its floor:
            the model of the objective is wrong at every scale, e.g. at a jump) or "nonfinite".
        wall_time: s, the whole call, compilation included (a second call on a problem of the same shapes and
            model types reuses the compiled step).
        history: one entry per accepted point, the start first: `value`, `grad_norm` (infinity norm) and, for
            Newton, `radius` (the trust radius after that step, in units of x).

    `order` and `quadratic` read the convergence rate off `history` (see `convergence_order`, `quadratic_steps`).
    """

    method: str
    x: np.ndarray
    value: float
    grad_norm: float
    iterations: int
    evaluations: int
    hessians: int
    converged: bool
    status: str
    wall_time: float
    history: tuple[dict[str, float], ...] = ()

    @property
    def grad_norms(self) -> list[float]:
        """The gradient norms of `history`, in order."""
        return [h["grad_norm"] for h in self.history]

    @property
    def order(self) -> float:
        """The observed convergence order of the gradient norm (see `convergence_order`)."""
        return convergence_order(self.grad_norms)

    @property
    def quadratic(self) -> bool:
        """True if the run converged with a quadratic step at the end (see `quadratic_steps`)."""
        return self.converged and quadratic_steps(self.grad_norms) >= 1

    json_computed = ("order", "quadratic")

    def json_extra(self) -> dict[str, Any]:
        """`order` and `quadratic` after the fields (the codec's computed entries)."""
        return {"order": self.order, "quadratic": self.quadratic}


def quadratic_steps(grad_norms: Sequence[float], last: int = 5) -> int:
    """How many of the last `last` steps are quadratic: `g_k < 0.1` followed by `g_{k+1} <= 100 g_k^2` and
    `g_{k+1} <= 0.01 g_k`. Newton's method near a nondegenerate minimum of a C^2 function takes such steps one after
    the other (`g_{k+1} ~ C g_k^2`), until the gradient reaches its rounding level (about 1e-14 here, which can
    leave a single such step visible); a linearly or slowly superlinearly convergent method (L-BFGS) rarely takes
    one. The objective is dimensionless (of order 1), so the thresholds are too."""
    g = [float(x) for x in grad_norms]
    start = max(0, len(g) - 1 - last)
    return sum(1 for k in range(start, len(g) - 1) if g[k] < 0.1 and g[k + 1] <= min(100.0 * g[k] ** 2, 0.01 * g[k]))


def convergence_order(grad_norms: Sequence[float], floor: float = 1e-9) -> float:
    """The observed order `log(g_{k+1} / g_k) / log(g_k / g_{k-1})` of the last decreasing triple of gradient norms
    above `floor` (the gradient's rounding level for an objective of order 1): about 2 for quadratic convergence,
    1 for linear; nan if there is no such triple. The first quadratic step, coming after a slow one, reads higher."""
    g = [float(x) for x in grad_norms if np.isfinite(x) and x > floor]
    for k in range(len(g) - 2, 0, -1):
        if g[k + 1] < g[k] < g[k - 1]:
            return math.log(g[k + 1] / g[k]) / math.log(g[k] / g[k - 1])
    return float("nan")


def _as_start(x0: ArrayLike | Sequence[float], name: str) -> Array:
    x = jnp.asarray(x0, dtype=jnp.result_type(float))
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"{name}: x0 must be a non-empty 1-D array, got shape {x.shape}")
    if not bool(jnp.all(jnp.isfinite(x))):
        raise ValueError(f"{name}: x0 must be finite")
    return x


def _check_budget(name: str, max_iter: int, gtol: float) -> None:
    if not (isinstance(max_iter, int) and max_iter >= 1):
        raise ValueError(f"{name}: max_iter must be an integer >= 1, got {max_iter!r}")
    if not (math.isfinite(gtol) and gtol > 0):
        raise ValueError(f"{name}: gtol must be finite and > 0, got {gtol}")
