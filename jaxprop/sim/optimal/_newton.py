"""Newton's method with exact Hessians in a trust region for `jaxprop.sim.optimal`: an optimistix minimiser
(`ExactNewton`) with an exact trust-region step for indefinite Hessians, and `newton_trust_region`, which steps it one
trial point at a time and records every accepted point."""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any, TypeAlias

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx
from jax.typing import ArrayLike

from ..._core import Array
from ._base import AbstractMinimiser
from ._result import OptimisationResult, _as_start, _check_budget

# optimistix declares `FunctionInfo.Eval`, `.EvalGrad` and `.EvalGradHessian` as `ClassVar[type[...]]` attributes
# (the classes themselves live in its private `optimistix._search`), which type checkers reject in annotations
# although optimistix documents them as the types to annotate with: one alias each, with that error ignored here.
_Eval: TypeAlias = optx.FunctionInfo.Eval  # pyright: ignore[reportInvalidTypeForm]
_EvalGrad: TypeAlias = optx.FunctionInfo.EvalGrad  # pyright: ignore[reportInvalidTypeForm]
_EvalGradHessian: TypeAlias = optx.FunctionInfo.EvalGradHessian  # pyright: ignore[reportInvalidTypeForm]


def _eigen_trust_region_step(lam: Array, V: Array, gt: Array, radius: Array) -> Array:
    """The exact minimiser of `g.p + p.H.p / 2` over |p| <= radius, from `H = V diag(lam) V^T` (lam ascending) and
    `gt = V^T g` (Moré and Sorensen's characterisation: `(H + sigma I) p = -g`, `H + sigma I` positive
    semidefinite, `sigma (radius - |p|) = 0`)."""
    # The smallest shift that makes H + sigma I positive definite, nudged off the singular point.
    lowest = jnp.maximum(0.0, -lam[0]) + 1e-14 * jnp.maximum(1.0, jnp.abs(lam[-1]))

    def shifted(sigma):
        return -gt / (lam + sigma)

    def interior(_):  # H positive definite and the Newton step inside: sigma = 0
        return -gt / jnp.where(lam > 0, lam, 1.0)

    def hard(_):  # g (nearly) orthogonal to the lowest eigenvector: reach the boundary along it
        p = shifted(lowest).at[0].set(0.0)  # that component is free (rounding of gt[0] aside)
        tau = jnp.sqrt(jnp.maximum(radius**2 - jnp.sum(p**2), 0.0))
        return p.at[0].set(jnp.where(gt[0] > 0, -tau, tau))  # downhill along it, if it has a slope

    def boundary(_):  # sigma > lowest with |p(sigma)| = radius: |p(sigma)| decreases, so bisection brackets it
        upper = lowest + jnp.sqrt(jnp.sum(gt**2)) / radius + jnp.abs(lam[-1])  # |p(upper)| <= radius
        solution = optx.root_find(
            lambda sigma, _: jnp.sqrt(jnp.sum(shifted(sigma) ** 2)) / radius - 1.0,
            optx.Bisection(rtol=1e-13, atol=1e-12, flip=True),
            0.5 * (lowest + upper),
            options={"lower": lowest, "upper": upper},
            max_steps=200,
            throw=False,
        )
        return shifted(solution.value)

    newton_inside = (lam[0] > 0) & (jnp.sum(interior(None) ** 2) <= radius**2)
    is_hard = jnp.sum(shifted(lowest) ** 2) <= radius**2
    branch = jnp.where(newton_inside, 0, jnp.where(is_hard, 1, 2))
    return V @ jax.lax.switch(branch, (interior, hard, boundary), None)


def trust_region_step(g: ArrayLike, H: ArrayLike, radius: float) -> Array:
    """The exact minimiser of `g.p + p.H.p / 2` over |p| <= radius, H symmetric (indefinite allowed)."""
    g, H = jnp.asarray(g), jnp.asarray(H)
    lam, V = jnp.linalg.eigh(0.5 * (H + H.T))
    return _eigen_trust_region_step(lam, V, V.T @ g, jnp.asarray(radius, dtype=g.dtype))


class _EigenState(eqx.Module):
    lam: Array
    V: Array
    gt: Array


class ExactTrustRegionDescent(optx.AbstractDescent):
    """An optimistix descent: the exact trust-region step of the quadratic model (gradient and Hessian from the
    solver), so that indefinite Hessians are handled; one eigen-decomposition per accepted point, reused for every
    radius tried there. The search's step size s becomes the radius `initial_radius * s`, in units of y (a 1-D
    array). (optimistix's own trust-region descents, dogleg and damped Newton, need a positive definite Hessian.)"""

    initial_radius: float = 0.5

    def init(self, y: Array, f_info_struct: optx.FunctionInfo) -> _EigenState:
        del f_info_struct
        return _EigenState(jnp.ones_like(y), jnp.eye(y.size, dtype=y.dtype), jnp.zeros_like(y))

    def query(self, y: Array, f_info: _EvalGradHessian, state: _EigenState) -> _EigenState:
        del y, state
        lam, V = jnp.linalg.eigh(f_info.hessian.as_matrix())
        return _EigenState(lam, V, V.T @ f_info.grad)

    def step(self, step_size: Array, state: _EigenState) -> tuple[Array, optx.RESULTS]:
        radius = self.initial_radius * step_size
        return _eigen_trust_region_step(state.lam, state.V, state.gt, radius), optx.RESULTS.successful


class NoiseTolerantTrustRegion(optx.AbstractSearch):
    """optimistix's `ClassicalTrustRegion` with its ratio test made robust to the rounding of f.

    Near a minimum the predicted decrease of a Newton step falls to the rounding level of f (about 1e-15 |f| for
    the RK4 objective), the measured decrease is noise, and the classical test rejects good steps and shrinks the
    radius: the iteration stalls at a gradient of about 1e-8 instead of converging. Shifting both decreases by
    `delta = noise * max(1, |f|)` (Conn, Gould and Toint, Trust-Region Methods, 2000, section 17.4.2) leaves the
    test unchanged for any step whose predicted decrease is well above delta and accepts, and rewards, a step whose
    predicted decrease is below it unless it increases f by more than about delta. The radius logic (accept, grow,
    shrink) is the wrapped `trust_region`'s.
    """

    trust_region: optx.ClassicalTrustRegion = eqx.field(default_factory=optx.ClassicalTrustRegion)
    noise: float = 1e-13

    def init(self, y: Array, f_info_struct: _EvalGradHessian) -> Any:
        return self.trust_region.init(y, f_info_struct)

    def step(
        self,
        first_step: Array,
        y: Array,
        y_eval: Array,
        f_info: _EvalGradHessian,
        f_eval_info: _Eval,
        state: Any,
    ) -> tuple[Array, Array, optx.RESULTS, Any]:
        # The accept test is `f_eval - f <= low_cutoff * predicted`; with both decreases shifted by delta it is
        # `f_eval - f - (1 - low_cutoff) delta <= low_cutoff * predicted`.
        delta = self.noise * jnp.maximum(1.0, jnp.abs(f_info.f))
        shifted = optx.FunctionInfo.Eval(f_eval_info.f - (1.0 - self.trust_region.low_cutoff) * delta)
        return self.trust_region.step(first_step, y, y_eval, f_info, shifted, state)


def _silent(**kwargs: Any) -> None:
    """optimistix's verbose hook, switched off."""


class ExactNewton(optx.AbstractQuasiNewton):
    """Newton's method with exact Hessians in a trust region, as an optimistix minimiser.

    Built from optimistix's quasi-Newton framework (`optx.AbstractQuasiNewton`): the Hessian "update" is the exact
    Hessian (`jax.hessian(objective)`) at each accepted point, the step is `ExactTrustRegionDescent`, and the
    radius is optimistix's `ClassicalTrustRegion` (ratio of actual to predicted decrease: reject below 0.01 and
    shrink by 4, grow by 3.5 above 0.99), its ratio test shifted by `noise * max(1, |f|)` for the rounding of f
    (`NoiseTolerantTrustRegion`). Stops when the infinity norm of the gradient at the accepted point is
    below `gtol`, or when the radius falls below `min_radius` (result `nonlinear_divergence`).

    `objective` maps a 1-D array to a scalar; it is the function whose Hessian is taken, so the `fn` given to
    `optx.minimise` must be `lambda y, args: objective(y)`.
    """

    objective: Callable[[Array], Array]
    gtol: float
    min_radius: float
    rtol: float
    atol: float
    norm: Callable[[Any], Array]
    use_inverse: bool
    descent: ExactTrustRegionDescent
    search: NoiseTolerantTrustRegion
    verbose: Callable[..., None]

    def __init__(
        self,
        objective: Callable[[Array], Array],
        gtol: float = 1e-9,
        *,
        initial_radius: float = 0.5,
        min_radius: float = 1e-14,
        noise: float = 1e-13,
    ):
        self.objective = objective
        self.gtol = gtol
        self.min_radius = min_radius
        # rtol = atol = 0 switch optimistix's step-size (Cauchy) termination off: the gradient test decides.
        self.rtol = 0.0
        self.atol = 0.0
        self.norm = optx.max_norm
        self.use_inverse = False
        self.descent = ExactTrustRegionDescent(initial_radius)
        self.search = NoiseTolerantTrustRegion(noise=noise)
        self.verbose = _silent

    def init_hessian(self, y: Array, f: Array, grad: Array) -> tuple[_EvalGradHessian, None]:
        hessian = lx.MatrixLinearOperator(jnp.zeros((y.size, y.size), dtype=y.dtype), lx.symmetric_tag)
        return optx.FunctionInfo.EvalGradHessian(f, grad, hessian), None

    def update_hessian(
        self,
        y: Array,
        y_eval: Array,
        f_info: _EvalGradHessian,
        f_eval_info: _EvalGrad,
        hessian_update_state: None,
    ) -> tuple[_EvalGradHessian, None]:
        del y, f_info, hessian_update_state
        H = jax.hessian(self.objective)(y_eval)
        hessian = lx.MatrixLinearOperator(0.5 * (H + H.T), lx.symmetric_tag)
        return optx.FunctionInfo.EvalGradHessian(f_eval_info.f, f_eval_info.grad, hessian), None

    def radius(self, state: Any) -> Array:
        """The trust radius of a solver state, in units of y."""
        return self.descent.initial_radius * state.search_state.step_size  # ClassicalTrustRegion's state

    def terminate(self, fn, y, args, options, state, tags) -> tuple[Array, optx.RESULTS]:
        del fn, y, args, options, tags
        # Before the first step f_info holds placeholders (gradient 0): num_accepted_steps guards the test.
        small = (state.num_accepted_steps > 0) & (self.norm(state.f_info.grad) < self.gtol)
        collapsed = jnp.invert(small) & (self.radius(state) < self.min_radius)
        result = optx.RESULTS.where(collapsed, optx.RESULTS.nonlinear_divergence, state.result)
        return state.terminate | small | collapsed, result


def _fn(objective: Callable[[Array], Array]) -> Callable[[Array, Any], tuple[Array, None]]:
    """optimistix's calling convention `fn(y, args) -> (value, aux)`."""
    return lambda y, args: (objective(y), None)


@eqx.filter_jit
def _newton_init(solver: ExactNewton, y: Array) -> Any:
    f_struct = jax.ShapeDtypeStruct((), y.dtype)
    return solver.init(_fn(solver.objective), y, None, {}, f_struct, None, frozenset())


@eqx.filter_jit
def _newton_step(solver: ExactNewton, y: Array, state: Any) -> tuple[Array, Any, Array, optx.RESULTS]:
    fn = _fn(solver.objective)
    y, state, _ = solver.step(fn, y, None, {}, state, frozenset())
    done, result = solver.terminate(fn, y, None, {}, state, frozenset())
    return y, state, done, result


def newton_trust_region(
    fun: Callable[[Array], Array],
    x0: ArrayLike | Sequence[float],
    *,
    max_iter: int = 100,
    gtol: float = 1e-9,
    initial_radius: float = 0.5,
    min_radius: float = 1e-14,
) -> OptimisationResult:
    """Minimise `fun` (1-D array -> scalar) by Newton's method with exact Hessians in a trust region: the
    optimistix minimiser `ExactNewton`, stepped one trial point at a time (optimistix's interactive API) so that
    every accepted point is recorded.

    The subproblem is solved exactly (eigen-decomposition), so indefinite Hessians are handled. Stops when the
    infinity norm of the gradient is below `gtol`, after `max_iter` trial points, or when the radius falls below
    `min_radius`. Near a nondegenerate minimum of a C^2 (Lipschitz-Hessian) function the steps become full Newton
    steps and the gradient norm falls quadratically. `fun` may be a bound method of an equinox Module (such as
    `Manoeuvre.objective`): then the compiled step is reused by every problem with the same shapes and model types.
    """
    _check_budget("newton_trust_region", max_iter, gtol)
    if not (math.isfinite(initial_radius) and initial_radius > 0):
        raise ValueError(f"newton_trust_region: initial_radius must be finite and > 0, got {initial_radius}")
    start = time.perf_counter()
    solver = ExactNewton(fun, gtol, initial_radius=initial_radius, min_radius=min_radius)
    y = _as_start(x0, "newton_trust_region")
    state = _newton_init(solver, y)
    history: list[dict[str, float]] = []
    status = "max_iter"
    trials = 0
    result = optx.RESULTS.successful  # what a loop of no step leaves (max_iter = 0)
    while trials < max_iter:
        trials += 1
        y, state, done, result = _newton_step(solver, y, state)
        if int(state.num_accepted_steps) > len(history):
            history.append(
                {
                    "value": float(state.f_info.f),
                    "grad_norm": float(optx.max_norm(state.f_info.grad)),
                    "radius": float(solver.radius(state)),
                }
            )
        if result != optx.RESULTS.successful or bool(done):
            break
    grad_norm = history[-1]["grad_norm"]
    converged = grad_norm < gtol
    if converged:
        status = "converged"
    elif not math.isfinite(grad_norm) or not math.isfinite(history[-1]["value"]):
        status = "nonfinite"
    elif result == optx.RESULTS.nonlinear_divergence:
        status = "collapsed"
    return OptimisationResult(
        method="newton-tr",
        x=np.asarray(y),
        value=history[-1]["value"],
        grad_norm=grad_norm,
        iterations=len(history) - 1,
        evaluations=trials,
        hessians=len(history),
        converged=converged,
        status=status,
        wall_time=time.perf_counter() - start,
        history=tuple(history),
    )


class NewtonTrustRegion(AbstractMinimiser):
    """`newton_trust_region` as an `AbstractMinimiser`: its settings (`max_iter` trial points, `gtol`, the
    `initial_radius` and the `min_radius` of the trust region, in units of x) held, `minimise(fun, x0)` the call."""

    max_iter: int = eqx.field(static=True, default=100)
    gtol: float = eqx.field(static=True, default=1e-9)
    initial_radius: float = eqx.field(static=True, default=0.5)
    min_radius: float = eqx.field(static=True, default=1e-14)

    def minimise(self, fun: Callable[[Array], Array], x0: ArrayLike) -> OptimisationResult:
        return newton_trust_region(
            fun,
            x0,
            max_iter=self.max_iter,
            gtol=self.gtol,
            initial_radius=self.initial_radius,
            min_radius=self.min_radius,
        )
