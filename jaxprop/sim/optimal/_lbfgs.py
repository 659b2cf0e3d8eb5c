"""L-BFGS for `jaxprop.sim.optimal`: optax's, with its zoom line search, one compiled optax iteration per step."""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.typing import ArrayLike

from ..._core import Array
from ._base import AbstractMinimiser
from ._result import OptimisationResult, _as_start, _check_budget


@functools.lru_cache(maxsize=8)
def _optax_lbfgs(memory: int) -> optax.GradientTransformationExtraArgs:
    """One optax L-BFGS per memory size, so that the compiled step below is reused across calls."""
    return optax.lbfgs(memory_size=memory)


@eqx.filter_jit
def _lbfgs_step(
    fun: Callable[[Array], Array], solver: optax.GradientTransformationExtraArgs, x: Array, state: Any
) -> tuple[Array, Any, Array, Array]:
    """optax's documented L-BFGS iteration: the value and gradient at x (reused from the line search's last trial,
    `value_and_grad_from_state`), the update with its line search, the new x (x is one array, so are they)."""
    value, grad = optax.value_and_grad_from_state(fun)(x, state=state)
    updates, state = solver.update(grad, state, x, value=value, grad=grad, value_fn=fun)
    return jnp.asarray(optax.apply_updates(x, updates)), state, jnp.asarray(value), jnp.asarray(grad)


def lbfgs(
    fun: Callable[[Array], Array],
    x0: ArrayLike | Sequence[float],
    *,
    max_iter: int = 2000,
    gtol: float = 1e-9,
    memory: int = 10,
) -> OptimisationResult:
    """Minimise `fun` (1-D array -> scalar) by L-BFGS: `optax.lbfgs` with its zoom line search (strong Wolfe
    conditions), one compiled optax iteration per step. Stops when the infinity norm of the gradient is below `gtol`
    or after `max_iter` iterations."""
    _check_budget("lbfgs", max_iter, gtol)
    if not (isinstance(memory, int) and memory >= 1):
        raise ValueError(f"lbfgs: memory must be an integer >= 1, got {memory!r}")
    x = _as_start(x0, "lbfgs")
    # optax's L-BFGS mixes int32 and int64 counters internally: run it under standard promotion even when the
    # caller has made promotion strict (as the tests do).
    with jax.numpy_dtype_promotion("standard"):
        return _lbfgs(fun, x, max_iter=max_iter, gtol=gtol, memory=memory)


def _lbfgs(fun: Callable[[Array], Array], x: Array, *, max_iter: int, gtol: float, memory: int) -> OptimisationResult:
    start = time.perf_counter()
    solver = _optax_lbfgs(memory)
    # optax's initial state holds weak-typed scalars that its update returns strongly typed: make them strong from
    # the start, or the step compiles twice (once for the first state, once for every later one).
    state = jax.tree.map(lambda a: jnp.asarray(a, dtype=jnp.asarray(a).dtype), solver.init(x))
    history: list[dict[str, float]] = []
    status = "max_iter"
    evaluations = 0
    for _ in range(max_iter):
        x_new, state_new, value, grad = _lbfgs_step(fun, solver, x, state)
        # Each line search evaluates fun (with its gradient) once per trial step.
        evaluations += int(optax.tree_utils.tree_get(state_new, "num_linesearch_steps"))
        history.append({"value": float(value), "grad_norm": float(jnp.max(jnp.abs(grad)))})
        if history[-1]["grad_norm"] < gtol:
            status = "converged"  # the gradient at x met the tolerance: x is the answer, not x_new
            break
        if not (math.isfinite(history[-1]["value"]) and bool(jnp.all(jnp.isfinite(x_new)))):
            status = "nonfinite"
            break
        x, state = x_new, state_new
    else:
        # The budget ran out: the value and gradient of the last x (the line search has them).
        value, grad = optax.value_and_grad_from_state(fun)(x, state=state)
        value, grad = jnp.asarray(value), jnp.asarray(grad)
        history.append({"value": float(value), "grad_norm": float(jnp.max(jnp.abs(grad)))})
    return OptimisationResult(
        method="lbfgs",
        x=np.asarray(x),
        value=history[-1]["value"],
        grad_norm=history[-1]["grad_norm"],
        iterations=len(history) - 1,
        evaluations=evaluations + 1,
        hessians=0,
        converged=status == "converged",
        status=status,
        wall_time=time.perf_counter() - start,
        history=tuple(history),
    )


class LBFGS(AbstractMinimiser):
    """`lbfgs` as an `AbstractMinimiser`: its settings (`max_iter` iterations, `gtol`, the `memory` of the Hessian
    approximation) held, `minimise(fun, x0)` the call."""

    max_iter: int = eqx.field(static=True, default=2000)
    gtol: float = eqx.field(static=True, default=1e-9)
    memory: int = eqx.field(static=True, default=10)

    def minimise(self, fun: Callable[[Array], Array], x0: ArrayLike) -> OptimisationResult:
        return lbfgs(fun, x0, max_iter=self.max_iter, gtol=self.gtol, memory=self.memory)
