"""Energy-optimal manoeuvres: the seed paper's motivating problem, at small scale.

Choose the motor voltages over a horizon (piecewise constant on N intervals) so that the vehicle reaches a target
pose and comes back to rest, with its shafts stopped, spending as little electrical energy as possible. The terminal
conditions enter as a quadratic penalty and the voltage bound |V| <= V_max as a C^2 penalty on the excess, so the
problem is unconstrained and as smooth as the propeller model allows: that is the point of the comparison. Two
solvers, both from libraries: Newton's method with exact Hessians in a trust region (`ExactNewton`, an optimistix
quasi-Newton minimiser whose Hessian is the exact one, with an exact trust-region step for indefinite Hessians),
and L-BFGS (optax, zoom line search).

The objective is made dimensionless: `E / energy_scale + (penalty / 2) sum(residual_k / scale_k)^2 + bound term`,
with decision variables `z = V / V_max`.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optax
import optimistix as optx
from jax.typing import ArrayLike

from .thruster import Thruster
from .vehicle import ENERGY_TERMS, PlanarVehicle, State, SurgeVehicle, Trajectory, Vehicle, final_state, simulate

Array = jnp.ndarray


class Manoeuvre(eqx.Module):
    """A rest-to-rest manoeuvre of a vehicle with thrusters, as an unconstrained minimisation over `z = V / V_max`.

    **Arguments:**

    - `vehicle`, `thrusters`: as for `jaxprop.vehicle.simulate`.
    - `target`: the final pose, shape (P,) (`(x,)` in surge; `(x, y, psi)` planar), starting from rest at the origin.
    - `horizon`: duration in s; `intervals`: number N of constant-voltage intervals; `substeps`: RK4 steps in each.
    - `energy_scale`: J, the energy that counts as 1 in the objective.
    - `penalty`: weight of the terminal conditions; `pose_scale` (m, and rad for psi), `speed_scale` (m/s, rad/s),
      `shaft_scale` (rev/s): the size of a terminal error that counts as 1.
    """

    vehicle: Vehicle
    thrusters: tuple[Thruster, ...]
    target: Array
    horizon: float = eqx.field(static=True)
    intervals: int = eqx.field(static=True)
    substeps: int = eqx.field(static=True)
    energy_scale: float = eqx.field(static=True)
    penalty: float = eqx.field(static=True)
    pose_scale: float = eqx.field(static=True)
    speed_scale: float = eqx.field(static=True)
    shaft_scale: float = eqx.field(static=True)

    def __init__(
        self,
        vehicle: Vehicle,
        thrusters: Sequence[Thruster],
        target: ArrayLike,
        horizon: float,
        intervals: int,
        substeps: int,
        energy_scale: float = 100.0,
        penalty: float = 1e3,
        pose_scale: float = 0.01,
        speed_scale: float = 0.01,
        shaft_scale: float = 1.0,
    ):
        if not isinstance(vehicle, SurgeVehicle | PlanarVehicle):
            raise TypeError(f"Manoeuvre: vehicle must be a SurgeVehicle or PlanarVehicle, got {type(vehicle).__name__}")
        self.vehicle = vehicle
        self.thrusters = tuple(thrusters)
        vehicle.thruster_positions(len(self.thrusters))  # checks the count
        target = jnp.asarray(target, dtype=float)
        if target.shape != (vehicle.pose_size,):
            raise ValueError(f"Manoeuvre: target must have shape ({vehicle.pose_size},), got {target.shape}")
        self.target = target
        positive = {
            "horizon": horizon,
            "energy_scale": energy_scale,
            "penalty": penalty,
            "pose_scale": pose_scale,
            "speed_scale": speed_scale,
            "shaft_scale": shaft_scale,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"Manoeuvre: {name} must be finite and > 0, got {value}")
        for name, value in (("intervals", intervals), ("substeps", substeps)):
            if not (isinstance(value, int) and value >= 1):
                raise ValueError(f"Manoeuvre: {name} must be an integer >= 1, got {value!r}")
        self.horizon = float(horizon)
        self.intervals = intervals
        self.substeps = substeps
        self.energy_scale = float(energy_scale)
        self.penalty = float(penalty)
        self.pose_scale = float(pose_scale)
        self.speed_scale = float(speed_scale)
        self.shaft_scale = float(shaft_scale)

    @property
    def dt(self) -> float:
        """The RK4 step in s."""
        return self.horizon / (self.intervals * self.substeps)

    @property
    def size(self) -> int:
        """Number of decision variables, N M."""
        return self.intervals * len(self.thrusters)

    def max_voltage(self) -> Array:
        return jnp.stack([t.motor.max_voltage for t in self.thrusters])

    def voltages(self, z: ArrayLike) -> Array:
        """The voltages (N, M) in V of the decision vector z (N M,)."""
        return jnp.reshape(jnp.asarray(z), (self.intervals, len(self.thrusters))) * self.max_voltage()

    def rollout(self, z: ArrayLike) -> Trajectory:
        """The simulated trajectory of the decision vector z."""
        return simulate(self.vehicle, self.thrusters, self.voltages(z), self.dt, self.substeps)

    def final(self, z: ArrayLike) -> State:
        """The final state of the decision vector z (without recording the trajectory)."""
        return final_state(self.vehicle, self.thrusters, self.voltages(z), self.dt, self.substeps)

    def residuals(self, final: State) -> Array:
        """The scaled terminal conditions (pose error, velocity, shaft speeds) of a final state, each 0 when met."""
        pose = (final.pose - self.target) / self.pose_scale
        velocity = final.velocity / self.speed_scale
        shafts = final.shaft_speed / self.shaft_scale
        return jnp.concatenate([pose, velocity, shafts])

    def objective(self, z: ArrayLike) -> Array:
        """The dimensionless objective: energy, terminal penalty and voltage-bound penalty."""
        z = jnp.asarray(z)
        final = self.final(z)
        energy = final.energy[ENERGY_TERMS.index("electrical")] / self.energy_scale
        residuals = self.residuals(final)
        excess = jnp.maximum(jnp.abs(z) - 1.0, 0.0)
        return energy + 0.5 * self.penalty * (jnp.sum(residuals**2) + jnp.sum(excess**3))

    def report(self, z: ArrayLike) -> ManoeuvreReport:
        """Electrical energy, terminal errors in physical units, and the largest voltage-bound excess of z."""
        trajectory = self.rollout(z)
        pose = np.asarray(trajectory.pose[-1] - self.target)
        return ManoeuvreReport(
            energy_J=float(trajectory.energy_term("electrical")[-1]),
            pose_error=float(np.max(np.abs(pose))),
            final_speed=float(np.max(np.abs(np.asarray(trajectory.velocity[-1])))),
            final_shaft_speed=float(np.max(np.abs(np.asarray(trajectory.shaft_speed[-1])))),
            voltage_excess_V=float(
                np.max(np.maximum(np.abs(np.asarray(self.voltages(z))) - np.asarray(self.max_voltage()), 0.0))
            ),
            energy_balance_J=float(np.max(np.abs(np.asarray(trajectory.energy_balance())))),
        )


@dataclass(frozen=True)
class ManoeuvreReport:
    """What a decision vector does (`Manoeuvre.report`).

    Fields:
        energy_J: electrical energy drawn over the horizon, J.
        pose_error: largest terminal pose error, m (and rad for the heading in the planar case).
        final_speed: largest terminal velocity component, m/s (and rad/s for the yaw rate).
        final_shaft_speed: largest terminal shaft speed, rev/s.
        voltage_excess_V: largest excess of |V| over the motor's V_max, V (0 when the bound holds).
        energy_balance_J: largest violation of the energy balance along the RK4 trajectory, J (integration error).
    """

    energy_J: float
    pose_error: float
    final_speed: float
    final_shaft_speed: float
    voltage_excess_V: float
    energy_balance_J: float

    def to_json(self) -> dict[str, float]:
        """The fields as a dict (floats may be NaN: write it with `jaxprop._io.dumps_strict`)."""
        return asdict(self)


@dataclass(frozen=True)
class OptimisationResult:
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

    def to_json(self) -> dict[str, Any]:
        """The fields as a dict, with `x` as a list and `order`, `quadratic` added (floats may be NaN: write it
        with `jaxprop._io.dumps_strict`)."""
        out = asdict(self)
        out["x"] = [float(v) for v in self.x]
        out["history"] = [dict(h) for h in self.history]
        out["order"] = self.order
        out["quadratic"] = self.quadratic
        return out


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


# --- Newton with exact Hessians: an optimistix minimiser -----------------------------------------------------------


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


def _trust_region_step(g: ArrayLike, H: ArrayLike, radius: float) -> Array:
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

    def query(self, y: Array, f_info: optx.FunctionInfo.EvalGradHessian, state: _EigenState) -> _EigenState:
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

    def init(self, y: Array, f_info_struct: optx.FunctionInfo) -> Any:
        return self.trust_region.init(y, f_info_struct)

    def step(
        self,
        first_step: Array,
        y: Array,
        y_eval: Array,
        f_info: optx.FunctionInfo.EvalGradHessian,
        f_eval_info: optx.FunctionInfo.Eval,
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

    def init_hessian(self, y: Array, f: Array, grad: Array) -> tuple[optx.FunctionInfo.EvalGradHessian, None]:
        hessian = lx.MatrixLinearOperator(jnp.zeros((y.size, y.size), dtype=y.dtype), lx.symmetric_tag)
        return optx.FunctionInfo.EvalGradHessian(f, grad, hessian), None

    def update_hessian(
        self,
        y: Array,
        y_eval: Array,
        f_info: optx.FunctionInfo.EvalGradHessian,
        f_eval_info: optx.FunctionInfo.EvalGrad,
        hessian_update_state: None,
    ) -> tuple[optx.FunctionInfo.EvalGradHessian, None]:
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


def _as_start(x0: ArrayLike, name: str) -> Array:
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


def newton_trust_region(
    fun: Callable[[Array], Array],
    x0: ArrayLike,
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


# --- L-BFGS: optax's, with its zoom line search ---------------------------------------------------------------------


@functools.lru_cache(maxsize=8)
def _optax_lbfgs(memory: int) -> optax.GradientTransformationExtraArgs:
    """One optax L-BFGS per memory size, so that the compiled step below is reused across calls."""
    return optax.lbfgs(memory_size=memory)


@eqx.filter_jit
def _lbfgs_step(fun: Callable[[Array], Array], solver: optax.GradientTransformationExtraArgs, x: Array, state: Any):
    """optax's documented L-BFGS iteration: the value and gradient at x (reused from the line search's last trial,
    `value_and_grad_from_state`), the update with its line search, the new x."""
    value, grad = optax.value_and_grad_from_state(fun)(x, state=state)
    updates, state = solver.update(grad, state, x, value=value, grad=grad, value_fn=fun)
    return optax.apply_updates(x, updates), state, value, grad


def lbfgs(
    fun: Callable[[Array], Array],
    x0: ArrayLike,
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
