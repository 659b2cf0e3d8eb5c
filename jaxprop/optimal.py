"""Energy-optimal manoeuvres: the seed paper's motivating problem, at small scale.

Choose the motor voltages over a horizon (piecewise constant on N intervals) so that the vehicle reaches a target
pose and comes back to rest, with its shafts stopped, spending as little electrical energy as possible. The terminal
conditions enter as a quadratic penalty and the voltage bound |V| <= V_max as a C^2 penalty on the excess, so the
problem is unconstrained and as smooth as the propeller model allows: that is the point of the comparison. Two
solvers: a trust-region Newton method with exact Hessians (second order), and L-BFGS (optax).

The objective is made dimensionless: `E / energy_scale + (penalty / 2) sum(residual_k / scale_k)^2 + bound term`,
with decision variables `z = V / V_max`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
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
        for name, value in (("horizon", horizon), ("energy_scale", energy_scale), ("penalty", penalty)):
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

    def report(self, z: ArrayLike) -> dict[str, float]:
        """Electrical energy (J), terminal errors in physical units, and the largest voltage-bound excess (V)."""
        trajectory = self.rollout(z)
        pose = np.asarray(trajectory.pose[-1] - self.target)
        return {
            "energy_J": float(trajectory.energy_term("electrical")[-1]),
            "pose_error": float(np.max(np.abs(pose))),
            "final_speed": float(np.max(np.abs(np.asarray(trajectory.velocity[-1])))),
            "final_shaft_speed": float(np.max(np.abs(np.asarray(trajectory.shaft_speed[-1])))),
            "voltage_excess_V": float(
                np.max(np.maximum(np.abs(np.asarray(self.voltages(z))) - np.asarray(self.max_voltage()), 0.0))
            ),
            "energy_balance_J": float(np.max(np.abs(np.asarray(trajectory.energy_balance())))),
        }


@dataclass
class OptimisationResult:
    """The outcome of `newton_trust_region` or `lbfgs`.

    `history` holds one entry per iteration: `value`, `grad_norm` (infinity norm) and, for Newton, `radius`,
    `accepted` and `rho` (actual over predicted decrease). `order` is the observed convergence order of the
    gradient norm over the last iterations (2 for quadratic convergence; see `convergence_order`).
    """

    method: str
    x: np.ndarray
    value: float
    grad_norm: float
    iterations: int
    evaluations: int
    converged: bool
    wall_time: float
    history: list[dict[str, float]] = field(default_factory=list)

    @property
    def order(self) -> float:
        """The observed convergence order of the gradient norm (see `convergence_order`)."""
        return convergence_order([h["grad_norm"] for h in self.history])

    @property
    def quadratic(self) -> bool:
        """True if the run converged with a quadratic step at the end (see `quadratic_steps`)."""
        return self.converged and quadratic_steps([h["grad_norm"] for h in self.history]) >= 1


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


def _trust_region_step(g: np.ndarray, H: np.ndarray, radius: float) -> np.ndarray:
    """The exact minimiser of `g.p + p.H.p / 2` over |p| <= radius (Moré-Sorensen via the eigen-decomposition)."""
    lam, V = np.linalg.eigh(0.5 * (H + H.T))
    gt = V.T @ g
    if lam[0] > 0:
        p = -gt / lam
        if np.linalg.norm(p) <= radius:
            return V @ p

    def step_norm(sigma: float) -> float:
        return float(np.linalg.norm(gt / (lam + sigma)))

    lo = max(0.0, -lam[0]) + 1e-14 * max(1.0, abs(lam[-1]))
    if step_norm(lo) <= radius:
        # The hard case: the boundary is reached along the lowest eigenvector.
        p = -gt / (lam + lo)
        tau = math.sqrt(max(radius**2 - float(p @ p), 0.0))
        return V @ p + tau * V[:, 0]
    hi = lo + np.linalg.norm(g) / radius + abs(lam[-1])
    for _ in range(200):  # bisection on the secular equation |p(sigma)| = radius
        mid = 0.5 * (lo + hi)
        if step_norm(mid) > radius:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * hi:
            break
    return V @ (-gt / (lam + hi))


def newton_trust_region(
    fun: Callable[[Array], Array],
    x0: ArrayLike,
    *,
    max_iter: int = 100,
    gtol: float = 1e-9,
    initial_radius: float = 0.5,
    max_radius: float = 10.0,
) -> OptimisationResult:
    """Minimise `fun` by Newton's method with exact Hessians (`jax.hessian`) in a trust region.

    The subproblem is solved exactly (eigen-decomposition), so indefinite Hessians are handled; the radius grows
    after good steps (rho > 0.75 at the boundary) and shrinks after poor ones (rho < 0.25). Stops when the infinity
    norm of the gradient is below `gtol`. Near a nondegenerate minimum of a C^2 (Lipschitz-Hessian) function the
    steps become full Newton steps and the gradient norm falls quadratically.
    """
    start = time.perf_counter()
    value_and_grad = jax.jit(jax.value_and_grad(fun))
    hessian = jax.jit(jax.hessian(fun))
    x = np.asarray(x0, dtype=float)
    f, g = (np.asarray(a) for a in value_and_grad(x))
    radius = initial_radius
    history = [{"value": float(f), "grad_norm": float(np.max(np.abs(g))), "radius": radius, "accepted": 1.0}]
    evaluations = 1
    converged = bool(np.max(np.abs(g)) < gtol)
    iterations = 0
    while not converged and iterations < max_iter:
        iterations += 1
        H = np.asarray(hessian(x))
        p = _trust_region_step(g, H, radius)
        predicted = -(g @ p + 0.5 * p @ H @ p)
        f_new, g_new = (np.asarray(a) for a in value_and_grad(x + p))
        evaluations += 1
        actual = float(f - f_new)
        step = float(np.linalg.norm(p))
        g_new_norm = float(np.max(np.abs(g_new))) if np.all(np.isfinite(g_new)) else np.inf
        if 0 < predicted < 1e-13 * max(1.0, abs(float(f))):
            # The decrease is at the rounding level of f: the ratio rho is noise. Near a minimum the gradient is
            # the reliable measure, so accept the (Newton) step if it reduces the gradient norm.
            rho = 1.0 if g_new_norm < float(np.max(np.abs(g))) else -1.0
        else:
            rho = actual / predicted if predicted > 0 else -1.0
        if not np.isfinite(f_new) or rho < 0.25:
            radius = 0.25 * step
        elif rho > 0.75 and step > 0.99 * radius:
            radius = min(2.0 * radius, max_radius)
        accepted = bool(np.isfinite(f_new) and rho > 1e-4)
        if accepted:
            x, f, g = x + p, f_new, g_new
        history.append(
            {
                "value": float(f),
                "grad_norm": float(np.max(np.abs(g))),
                "radius": radius,
                "accepted": float(accepted),
                "rho": float(rho),
            }
        )
        converged = bool(np.max(np.abs(g)) < gtol)
        if radius < 1e-14:
            break
    return OptimisationResult(
        "newton-tr",
        x,
        float(f),
        float(np.max(np.abs(g))),
        iterations,
        evaluations,
        converged,
        time.perf_counter() - start,
        history,
    )


def lbfgs(
    fun: Callable[[Array], Array],
    x0: ArrayLike,
    *,
    max_iter: int = 2000,
    gtol: float = 1e-9,
    memory: int = 10,
) -> OptimisationResult:
    """Minimise `fun` by L-BFGS (`optax.lbfgs` with its zoom line search, which enforces the strong Wolfe
    conditions). Stops when the infinity norm of the gradient is below `gtol`."""
    # optax's L-BFGS mixes int32 and int64 counters internally: run it under standard promotion even when the
    # caller has made promotion strict (as the tests do).
    with jax.numpy_dtype_promotion("standard"):
        return _lbfgs(fun, x0, max_iter=max_iter, gtol=gtol, memory=memory)


def _lbfgs(fun, x0, *, max_iter: int, gtol: float, memory: int) -> OptimisationResult:
    start = time.perf_counter()
    solver = optax.lbfgs(memory_size=memory)
    value_and_grad = optax.value_and_grad_from_state(fun)

    @jax.jit
    def step(x, state):
        value, grad = value_and_grad(x, state=state)
        updates, state = solver.update(grad, state, x, value=value, grad=grad, value_fn=fun)
        return optax.apply_updates(x, updates), state, value, grad

    x = jnp.asarray(x0, dtype=float)
    state = solver.init(x)
    history = []
    converged = False
    iterations = 0
    evaluations = 0
    for iterations in range(1, max_iter + 1):
        x_new, state_new, value, grad = step(x, state)
        g_norm = float(jnp.max(jnp.abs(grad)))
        history.append({"value": float(value), "grad_norm": g_norm})
        # Each line search evaluates fun (with its gradient) once per trial step.
        evaluations += int(optax.tree_utils.tree_get(state_new, "num_linesearch_steps"))
        if g_norm < gtol:
            converged = True
            iterations -= 1  # the gradient at x already met the tolerance: x is the answer, not x_new
            break
        if not np.all(np.isfinite(np.asarray(x_new))):
            break
        x, state = x_new, state_new
    value, grad = jax.value_and_grad(fun)(x)
    return OptimisationResult(
        "lbfgs",
        np.asarray(x),
        float(value),
        float(jnp.max(jnp.abs(grad))),
        iterations,
        evaluations,
        converged,
        time.perf_counter() - start,
        history,
    )
