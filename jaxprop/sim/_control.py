"""Closed loop in diffrax: thruster and vehicle vector fields, a speed controller with a thrust allocator built on the
inverse thrust map, and gradients of a closed-loop cost through the whole simulation.

Conventions (docs/conventions.md): SI units; n in rev/s and the motor voltage V in V, both signed (a left-handed
thruster runs ahead with n < 0 and V < 0); thrust T in N, positive ahead; surge speed u in m/s; energies in J.

**Vector fields.** `ThrusterField` and `VehicleField` are diffrax vector fields `f(t, y, args)` (use them as
`diffrax.ODETerm(field)`). They call the dynamics of `jaxprop.thruster.Thruster.rates` and of the vehicle module (the
same function `jaxprop.vehicle.simulate` steps with RK4), so a diffrax solution and `simulate` integrate one set of
equations, energy accounts included. `RK4` is the classic fixed-step Runge-Kutta method as a diffrax solver: with
`diffrax.ConstantStepSize` it reproduces `simulate` step for step (tests/test_control.py).

**Closed loop.** `ClosedLoop` is the vector field of a `SurgeVehicle`, its thrusters and a `SpeedController`: at
every evaluation the controller demands a total thrust from the speed error (PI plus a model-based feed-forward
of the reference's acceleration and drag), the `ThrustAllocator` shares it among the thrusters and turns each share
into the steady-state voltage that gives it at the thruster's current advance speed (`jaxprop.inverse.
voltage_for_thrust`), and a smooth saturation (`soft_limit`) keeps the voltage within the motor's limit while keeping
every derivative. The shaft dynamics are simulated, not assumed: the allocator's voltage is the steady-state one, the
shaft reaches it with its own time constant (about 10 ms for a T200).

**Gradients.** `closed_loop_cost` (integrated squared speed error plus a weight times the electrical energy) is
differentiable with respect to the controller's gains, the vehicle, the plant's thrusters and the reference through
`diffrax.diffeqsolve` (`diffrax.RecursiveCheckpointAdjoint` by default). The allocator's thrusters are constants of
the compiled program (see `ThrustAllocator`), not differentiable parameters.

**Planar closed loop** (differential thrust, no rudder). `PlanarClosedLoop` is the vector field of a
`jaxprop.vehicle.PlanarVehicle`, its thrusters, a surge-speed and a yaw-rate `SpeedController` (each PI plus the
feed-forward of its reference: `(m + X_a) du_ref/dt + X(u_ref)` in N, `(I_z + N_a) dr_ref/dt + N(r_ref)` in N m)
and two `SpeedProfile` references (m/s and rad/s). The `DifferentialAllocator` turns the force and moment demands
into per-thruster thrusts, the minimum-norm solution of `[1 ... 1; -y_1 ... -y_M] T = [X; N]`, then into voltages
as `ThrustAllocator` does. `simulate_planar_closed_loop` returns a `PlanarClosedLoopResult`;
`planar_closed_loop_cost` (integrated squared surge and yaw-rate errors plus a weight times the electrical energy)
is differentiable like `closed_loop_cost`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

# The open-loop vector fields and the control law live in their own modules (they and this one load on first use).
from ._control_fields import solve_loop
from ._control_law import SpeedController, SpeedProfile, ThrustAllocator
from ._thruster import Thruster
from ._vehicle import ENERGY_TERMS, State, SurgeVehicle, _check_thrusters, _rates, initial_state

Array = jnp.ndarray

__all__ = ["ClosedLoop", "ClosedLoopResult", "ClosedLoopState", "closed_loop_cost", "simulate_closed_loop"]

_ELECTRICAL = ENERGY_TERMS.index("electrical")


# ---------------------------------------------------------------------------------------------------------------
# The closed loop
# ---------------------------------------------------------------------------------------------------------------


class ClosedLoopState(eqx.Module):
    """The state of a closed loop: `plant` (a `jaxprop.vehicle.State`: position, speed, shaft speeds, energy
    accounts), `integral` the integral of the speed error in m (the PI state), `squared_error` the integral of the
    squared speed error in m^2/s (the tracking part of the cost, integrated with the state)."""

    plant: State
    integral: Array
    squared_error: Array


class ClosedLoop(eqx.Module):
    """A `SurgeVehicle`, its thrusters, a `SpeedController`, a `ThrustAllocator` and a `SpeedProfile`, as one
    diffrax vector field `f(t, y, args)` on a `ClosedLoopState` (`args` unused).

    At each evaluation: `e = u_ref(t) - u`; the controller's demand `T_d` from e, the integral state and the
    feed-forward `(m + X_a) du_ref/dt + X(u_ref)`; the allocator's voltages for `T_d` at the advance speeds
    `(1 - w) u`; the plant's rates at those voltages (the rates of `jaxprop.vehicle.simulate`).

    **Arguments:** `vehicle` (a `SurgeVehicle`), `thrusters` (the plant's), `controller`, `profile`, and
    `allocator` (default: `ThrustAllocator(thrusters)`, equal shares; pass one built from other thruster models to
    study a model mismatch).
    """

    vehicle: SurgeVehicle
    thrusters: tuple[Thruster, ...]
    controller: SpeedController
    allocator: ThrustAllocator
    profile: SpeedProfile

    def __init__(
        self,
        vehicle: SurgeVehicle,
        thrusters: Sequence[Thruster],
        controller: SpeedController,
        profile: SpeedProfile,
        allocator: ThrustAllocator | None = None,
    ):
        if not isinstance(vehicle, SurgeVehicle):
            raise TypeError(f"ClosedLoop: vehicle must be a SurgeVehicle, got {type(vehicle).__name__}")
        if not isinstance(controller, SpeedController):
            raise TypeError(f"ClosedLoop: controller must be a SpeedController, got {type(controller).__name__}")
        if not isinstance(profile, SpeedProfile):
            raise TypeError(f"ClosedLoop: profile must be a SpeedProfile, got {type(profile).__name__}")
        self.vehicle = vehicle
        self.thrusters = _check_thrusters(thrusters)
        self.controller = controller
        self.profile = profile
        self.allocator = ThrustAllocator(self.thrusters) if allocator is None else allocator
        if len(self.allocator.thrusters) != len(self.thrusters):
            raise ValueError(
                f"ClosedLoop: the allocator has {len(self.allocator.thrusters)} thrusters, the plant "
                f"{len(self.thrusters)}"
            )

    def initial_state(self, speed: ArrayLike = 0.0, shaft_speed: ArrayLike | None = None) -> ClosedLoopState:
        """At x = 0 with surge speed `speed` (m/s), the given shaft speeds (rev/s; default stopped), zero integrals."""
        plant = initial_state(self.vehicle, self.thrusters, velocity=jnp.reshape(speed, (1,)), shaft_speed=shaft_speed)
        zero = jnp.zeros((), dtype=plant.velocity.dtype)
        return ClosedLoopState(plant=plant, integral=zero, squared_error=zero)

    def control(self, t: ArrayLike, y: ClosedLoopState) -> dict[str, Array]:
        """The control step at (t, y): `reference` (m/s), `error` (m/s), `demand` (total thrust demand in N) and
        `voltage` (M,) in V. Pure and jittable (`eqx.filter_jit(loop.control)`)."""
        u_ref, du_ref = self.profile(t)
        v = self.vehicle
        feedforward = (v.mass + v.added_mass) * du_ref + v.drag_force(jnp.reshape(u_ref, (1,)))[0]
        error = u_ref - y.plant.velocity[0]
        demand = self.controller.thrust(error, y.integral, feedforward)
        positions = v.thruster_positions(len(self.thrusters))
        v_a = (1.0 - v.wake_fraction) * v.point_speed(y.plant.velocity, positions)
        return {"reference": u_ref, "error": error, "demand": demand, "voltage": self.allocator(demand, v_a)}

    def __call__(self, t: ArrayLike, y: ClosedLoopState, args: Any = None) -> ClosedLoopState:
        c = self.control(t, y)
        rates, _ = _rates(self.vehicle, self.thrusters, y.plant, c["voltage"])
        return ClosedLoopState(plant=rates, integral=c["error"], squared_error=c["error"] * c["error"])

    def outputs(self, t: ArrayLike, y: ClosedLoopState) -> dict[str, Array]:
        """`control(t, y)` with the plant's `thrust` (M,) in N and `current` (M,) in A."""
        c = self.control(t, y)
        _, extras = _rates(self.vehicle, self.thrusters, y.plant, c["voltage"])
        return {**c, **extras}


def _solve(loop: ClosedLoop, t1, saveat, y0, solver, stepsize_controller, dt0, rtol, atol, max_steps, adjoint):
    return solve_loop(loop, ClosedLoop, "closed loop", t1, saveat, y0, solver, stepsize_controller, dt0, rtol, atol,
                      max_steps, adjoint)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class ClosedLoopResult:
    """A closed-loop run sampled at S times (NumPy arrays; M thrusters).

    **Fields:** `time` (S,) in s; `reference` and `speed` (S,) the reference and actual surge speeds in m/s;
    `error` (S,) `reference - speed` in m/s; `position` (S,) in m; `shaft_speed` (S, M) in rev/s; `demand` (S,) the
    controller's total thrust demand in N; `thrust` (S, M) the thrusters' actual thrust in N; `voltage` (S, M) the
    allocator's (limited) voltages in V; `current` (S, M) in A; `energy` (S,) the electrical energy drawn since t = 0
    in J (`jaxprop.vehicle.ENERGY_TERMS` "electrical"; regeneration counts negative); `squared_error` (S,) the
    integral of the squared error in m^2/s; `max_voltage` (M,) the motors' limits in V; `steps` the solver's accepted
    steps.
    """

    time: np.ndarray
    reference: np.ndarray
    speed: np.ndarray
    error: np.ndarray
    position: np.ndarray
    shaft_speed: np.ndarray
    demand: np.ndarray
    thrust: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    energy: np.ndarray
    squared_error: np.ndarray
    max_voltage: np.ndarray
    steps: int

    @property
    def integrated_squared_error(self) -> float:
        """`integral of e^2 dt` over the run in m^2/s (integrated with the state, not from the samples)."""
        return float(self.squared_error[-1])

    @property
    def rms_error(self) -> float:
        """Root-mean-square speed error in m/s over the run: `sqrt(integral e^2 dt / duration)`."""
        return float(np.sqrt(self.squared_error[-1] / (self.time[-1] - self.time[0])))

    @property
    def max_abs_error(self) -> float:
        """The largest |e| in m/s among the samples."""
        return float(np.max(np.abs(self.error)))

    @property
    def electrical_energy(self) -> float:
        """Electrical energy drawn over the run in J."""
        return float(self.energy[-1])

    @property
    def peak_voltage_fraction(self) -> float:
        """The largest |V| / max_voltage among the samples (below 1 by construction of `soft_limit`)."""
        return float(np.max(np.abs(self.voltage) / self.max_voltage))

    def summary(self) -> dict[str, float]:
        """The scalar figures of the run: errors, energy, peak voltage fraction, steps."""
        return {
            "duration_s": float(self.time[-1] - self.time[0]),
            "integrated_squared_error_m2_per_s": self.integrated_squared_error,
            "rms_error_m_per_s": self.rms_error,
            "max_abs_error_m_per_s": self.max_abs_error,
            "electrical_energy_J": self.electrical_energy,
            "peak_voltage_fraction": self.peak_voltage_fraction,
            "steps": self.steps,
        }

    def to_json(self) -> dict[str, Any]:
        """The summary and every series as plain numbers and nested lists (for `jaxprop._io.dumps_strict`)."""
        series = {
            f.name: np.asarray(getattr(self, f.name)).tolist() for f in dataclasses.fields(self) if f.name != "steps"
        }
        return {"summary": self.summary(), **series}


def simulate_closed_loop(
    loop: ClosedLoop,
    t1: ArrayLike,
    *,
    samples: int = 201,
    y0: ClosedLoopState | None = None,
    solver: diffrax.AbstractSolver | None = None,
    stepsize_controller: diffrax.AbstractStepSizeController | None = None,
    dt0: float | None = None,
    rtol: float = 1e-7,
    atol: float = 1e-9,
    max_steps: int = 16384,
) -> ClosedLoopResult:
    """Integrate `loop` from t = 0 to `t1` (s) with diffrax and sample it at `samples` equally spaced times.

    Defaults: `diffrax.Tsit5()` with `diffrax.PIDController(rtol, atol)` (the state mixes m, m/s, rev/s and J: atol
    applies to each). Pass `solver=RK4()`, `stepsize_controller=diffrax.ConstantStepSize()` and `dt0` for fixed
    steps (stable for dt below about 2.8 shaft time constants: 20 ms for a T200). Returns a `ClosedLoopResult`.
    """
    if not (isinstance(samples, int) and samples >= 2):
        raise ValueError(f"simulate_closed_loop: samples must be an integer >= 2, got {samples!r}")
    ts = jnp.linspace(0.0, t1, samples)
    sol = _solve_jit(loop, t1, diffrax.SaveAt(ts=ts), y0, solver, stepsize_controller, dt0, rtol, atol, max_steps)
    outputs = _outputs_jit(loop, sol.ts, sol.ys)
    ys = sol.ys
    return ClosedLoopResult(
        time=np.asarray(sol.ts),
        reference=np.asarray(outputs["reference"]),
        speed=np.asarray(ys.plant.velocity[:, 0]),
        error=np.asarray(outputs["error"]),
        position=np.asarray(ys.plant.pose[:, 0]),
        shaft_speed=np.asarray(ys.plant.shaft_speed),
        demand=np.asarray(outputs["demand"]),
        thrust=np.asarray(outputs["thrust"]),
        voltage=np.asarray(outputs["voltage"]),
        current=np.asarray(outputs["current"]),
        energy=np.asarray(ys.plant.energy[:, _ELECTRICAL]),
        squared_error=np.asarray(ys.squared_error),
        max_voltage=np.asarray([float(t.motor.max_voltage) for t in loop.thrusters]),
        steps=int(sol.stats["num_accepted_steps"]),
    )


@eqx.filter_jit
def _outputs_jit(loop: ClosedLoop, ts: Array, ys: ClosedLoopState) -> dict[str, Array]:
    return jax.vmap(loop.outputs)(ts, ys)


@eqx.filter_jit
def _solve_jit(loop, t1, saveat, y0, solver, stepsize_controller, dt0, rtol, atol, max_steps):
    return _solve(loop, t1, saveat, y0, solver, stepsize_controller, dt0, rtol, atol, max_steps, None)


def closed_loop_cost(
    loop: ClosedLoop,
    t1: ArrayLike,
    energy_weight: ArrayLike,
    *,
    y0: ClosedLoopState | None = None,
    solver: diffrax.AbstractSolver | None = None,
    stepsize_controller: diffrax.AbstractStepSizeController | None = None,
    dt0: float | None = None,
    rtol: float = 1e-7,
    atol: float = 1e-9,
    max_steps: int = 16384,
    adjoint: diffrax.AbstractAdjoint | None = None,
) -> Array:
    """The scalar cost `integral_0^t1 e^2 dt + energy_weight E_electrical(t1)` of a closed-loop run, in m^2/s
    (`energy_weight` in m^2/s per J), e = u_ref - u in m/s.

    Both integrals are integrated with the state, so the cost is read at t1 alone. Differentiable with respect to
    everything in `loop` but the allocator's thrusters (`eqx.filter_grad`, or `jax.grad` of a function of the gains)
    through `diffrax.diffeqsolve` with `adjoint` (default `diffrax.RecursiveCheckpointAdjoint()`). Solver
    arguments as for `simulate_closed_loop`; jit it with `eqx.filter_jit`.
    """
    sol = _solve(loop, t1, diffrax.SaveAt(t1=True), y0, solver, stepsize_controller, dt0, rtol, atol, max_steps,
                 adjoint)  # fmt: skip
    final = jax.tree.map(lambda a: a[-1], sol.ys)
    return final.squared_error + energy_weight * final.plant.energy[_ELECTRICAL]
