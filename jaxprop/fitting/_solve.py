"""The solver: multistart Levenberg-Marquardt (optimistix) under an exterior-penalty schedule.

One compiled function serves every fit of the same shapes and model kind: the settings (weights, tolerances, fixed
values, pitch angle) and the penalty weight are traced arguments, and batches of data sets (`fit_batch`, `bootstrap`)
are a vmap of the same function.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
from jax.typing import ArrayLike

from .._core import ExportedProgram
from ._config import Settings
from ._objective import residual_vector
from ._targets import FitData

__all__ = ["PENALTY_WEIGHTS", "Stage", "dense_jacobian", "multistart", "penalty_schedule", "solve", "solve_batch"]

#: The penalty weights tried in turn, until the constraints hold.
PENALTY_WEIGHTS = (1e2, 1e4, 1e6)


def dense_jacobian(fn):
    """`fn(z, args)` with a JVP that forms the whole Jacobian by `jax.jacfwd` and applies it as a matrix.

    The Levenberg-Marquardt solver linearises the residuals once per step and, for its normal equations,
    materialises and transposes that linear map: through the residuals' own graph (the penalty grids with their
    beta-derivatives) that doubles the traced and compiled program. A dense Jacobian (a few columns) makes both a
    small matrix product: the same steps to rounding, half the tracing and XLA time of the solver (measured on the
    default fit: 4.2 s -> 2.1 s tracing and lowering, 8.3 s -> 3.4 s XLA on a loaded machine).
    """

    @jax.custom_jvp
    def f(z, args):
        return fn(z, args)

    @f.defjvp
    def f_jvp(primals, tangents):
        z, args = primals
        dz, _ = tangents
        jac, value = jax.jacfwd(lambda y: (fn(y, args), fn(y, args)), has_aux=True)(z)
        return value, jac @ dz

    return f


def multistart(fn, z0: ArrayLike, settings: Settings):
    """Levenberg-Marquardt on the residual vector `fn(z, None)` from each row of z0 (vmap), with the tolerances and
    step budget of `settings`; returns unknowns, costs, success flags and step counts. The one solver of every fit
    (plain, batched, with a prior)."""
    # The damped step by Cholesky on the normal equations rather than QR of the stacked Jacobian: few unknowns and
    # well-conditioned problems (Jacobian condition numbers of a few hundred, reported by every fit), and 20 % faster
    # per step in vmapped batches (measured with jaxprop bench).
    # optimistix annotates rtol and atol as float, but takes arrays: they are traced (a change does not recompile).
    solver = optx.LevenbergMarquardt(
        rtol=settings.rtol,  # pyright: ignore[reportArgumentType]
        atol=settings.atol,  # pyright: ignore[reportArgumentType]
        linear_solver=lx.Normal(lx.Cholesky()),
    )

    fn = dense_jacobian(fn)

    def one(start):
        sol = optx.least_squares(fn, solver, start, max_steps=settings.max_steps, throw=False)
        r = fn(sol.value, None)
        ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol.value))
        return sol.value, jnp.sum(r**2), ok, sol.stats["num_steps"]

    return jax.vmap(one)(z0)


def _solve(z0: ArrayLike, data: FitData, settings: Settings, penalty: ArrayLike):
    """Levenberg-Marquardt from each row of z0 (vmap); returns unknowns, costs, success flags and step counts."""
    penalty = jnp.asarray(penalty)  # traced already under filter_jit (NumPy arrays are traced too)
    p = settings.parametrisation

    def fn(z, args):
        return residual_vector(p.build(settings.physical(z)), data, settings, penalty)

    return multistart(fn, z0, settings)


#: One problem: starts (S, P), data, settings, penalty -> unknowns (S, P), costs, flags, steps (S). Exported and kept
#: by `jaxprop._core` when a program cache is set (the CLI's), so that a later process does not trace it again.
solve = ExportedProgram("fit-solve", _solve)
#: B problems: starts (B, S, P), data and settings batched on their leading axis, a shared penalty.
solve_batch = eqx.filter_jit(eqx.filter_vmap(_solve, in_axes=(0, 0, 0, None)))


#: The rounds of restarts: a problem none of whose starts converged goes on from where each start stopped, for up to
#: this many more rounds of max_steps each (so up to 16 x max_steps in all), until one start converges. Each round is
#: the same compiled program (max_steps is a static setting: a larger budget would compile another).
RESTART_ROUNDS = 15


@dataclasses.dataclass(frozen=True)
class Stage:
    """The outcome of the penalty schedule for one problem: best unknowns `z`, its step count `steps`, the start
    flags `ok` (converged or not), the final `penalty` weight, `iterations` over all stages, `failures`."""

    z: np.ndarray
    steps: int
    ok: np.ndarray
    penalty: float
    iterations: int
    failures: tuple[str, ...]


def penalty_schedule(
    run: Callable[..., tuple],
    z0: np.ndarray,
    constrained: bool,
    feasible: Callable[[int, np.ndarray], bool],
    progress: Callable[[int, int], None] | None = None,
) -> list[Stage]:
    """The exterior-penalty schedule for a batch of B problems: solve at each penalty weight in turn (all B at
    once), warm-starting every problem from its best start, until `feasible(b, z)` says its constraints hold.
    `run(z0, penalty)` maps starts (B, S, P) to unknowns (B, S, P), costs, flags and step counts (B, S); a problem
    none of whose starts converged runs every start on, for up to `RESTART_ROUNDS` more rounds, before it fails;
    `progress(done, total)`, if given, is told after each stage how many of the B problems are finished."""
    weights: Sequence[float] = PENALTY_WEIGHTS if constrained else (0.0,)
    count = z0.shape[0]
    done: list[Stage | None] = [None] * count
    iterations = np.zeros(count, dtype=int)
    z_in = np.asarray(z0)
    for index, penalty in enumerate(weights):
        # Copies: the arrays a program returns are read-only views, and a restart writes into these.
        z, cost, ok, steps = (np.array(x) for x in run(z_in, penalty))
        restarts = np.zeros(count, dtype=int)
        for _ in range(RESTART_ROUNDS):
            # The budget follows the problem: a problem none of whose starts converged within max_steps goes on, a
            # round of max_steps at a time (Levenberg-Marquardt's own termination decides, as before).
            stuck = np.array([done[b] is None and not ok[b].any() for b in range(count)])
            if not stuck.any():
                break
            # Every start goes on from where it stopped (the damping started afresh each round).
            z2, cost2, ok2, steps2 = (np.asarray(x) for x in run(z, penalty))
            for b in np.flatnonzero(stuck):
                iterations[b] += int(steps[b].max())
                z[b], cost[b], ok[b], steps[b] = z2[b], cost2[b], ok2[b], steps2[b]
                restarts[b] += 1
        rows = []
        for b in range(count):
            kept = done[b]
            if kept is not None:  # solved again with the batch (shapes are shared), its result already kept
                rows.append(kept.z)
                continue
            iterations[b] += int(steps[b].max())
            failures: tuple[str, ...] = ()
            if not ok[b].any():
                i = int(np.argmin(cost[b]))
                failures = (
                    f"Levenberg-Marquardt did not converge from any of {ok[b].size} starts, each run on for "
                    f"{restarts[b]} more rounds of max_steps ({int(iterations[b])} steps in all, cost "
                    f"{float(cost[b, i]):.3g}); raise max_steps (--max-steps) or give other starts",
                )
            else:
                i = int(np.argmin(np.where(ok[b], cost[b], np.inf)))
            last = index == len(weights) - 1
            if failures or last or (constrained and feasible(b, z[b, i])):
                done[b] = Stage(z[b, i], int(steps[b, i]), ok[b], float(penalty), int(iterations[b]), failures)
            rows.append(z[b, i])
        if progress is not None:
            progress(sum(d is not None for d in done), count)
        if all(d is not None for d in done):
            break
        z_in = np.stack(rows)[:, None, :]  # warm start with a stiffer penalty
    out = []
    for b, d in enumerate(done):
        if d is None:  # the last weight keeps every problem that is left
            raise RuntimeError(f"penalty_schedule: problem {b} has no result")
        out.append(dataclasses.replace(d, iterations=int(iterations[b])))
    return out
