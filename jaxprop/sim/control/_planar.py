"""The planar closed loop of `jaxprop.sim.control`: a `PlanarVehicle` steered by differential thrust (no rudder), with a
surge-speed loop and a yaw-rate loop, a `DifferentialAllocator` that turns their force and moment demands into
per-thruster voltages through the inverse thrust map, and the result of its simulation; it is simulated and
differentiated by the one closed-loop core (`simulate_closed_loop`, `closed_loop_cost`; `jaxprop.sim.control`
docstring, "Planar closed loop").

Conventions (docs/conventions.md, "Thrusters and vehicles"): thruster i at lateral position y_i (m, > 0 starboard)
gives the surge force T_i and the yaw moment `-y_i T_i`; the yaw rate r (rad/s) is positive turning to starboard.
So a positive moment demand (turn to starboard) asks more of the port thrusters (y < 0).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import Array, JsonCodec, concrete_value
from ...propeller import check_invertible
from .._thruster import Thruster, ThrustSetpoint, voltage_for_thrust
from .._vehicle import ENERGY_TERMS, PlanarVehicle, _check_thrusters, initial_state
from ._law import SpeedController, SpeedProfile, _Constant, soft_limit
from ._loop import AbstractClosedLoop, ClosedLoopOutputs, ClosedLoopState, ControlStep

_ELECTRICAL = ENERGY_TERMS.index("electrical")
# Above this condition number of [1 ... 1; -y_1 ... -y_M] the positions are refused as (numerically) singular: the
# MEDUSA pair at +-0.25 m has 4, a pair 1 mm apart 1e3.
_MAX_CONDITION = 1e8


class DifferentialAllocator(eqx.Module):
    """Turns a surge force demand X (N) and a yaw moment demand N (N m) into per-thruster thrusts and voltages.

    Thrusts: the minimum-norm solution of `[1 ... 1; -y_1 ... -y_M] T = [X; N]`, `T = A^T (A A^T)^-1 [X; N]`
    (exact for any M >= 2 thrusters not all at one y; for two at -b and +b: `T = X/2 + (N/2b) (1, -1)`). Voltages:
    each thrust's steady-state voltage at the thruster's advance speed (`jaxprop.sim.voltage_for_thrust`),
    smoothly limited to the motor's `max_voltage` (`soft_limit`), as `ThrustAllocator` does.

    **Arguments:** `thrusters` (the allocator's model of the thrusters; each propeller must be invertible, checked
    now), `positions` (M,) their lateral positions y_i in m (usually the vehicle's `thruster_y`; a ValueError if
    the map is singular: fewer than two thrusters, or all at one y), `order` the order of `soft_limit`.

    As in `ThrustAllocator`, the thrusters are constants of the compiled program (gradients flow through the
    demands, the positions and the advance speeds, not into these thrusters' parameters); reuse one allocator.
    """

    _thrusters: _Constant = eqx.field(static=True)
    positions: Array
    order: int = eqx.field(static=True)

    def __init__(self, thrusters: Sequence[Thruster], positions: ArrayLike | Sequence[float], order: int = 8):
        thrusters = _check_thrusters(thrusters)
        for i, t in enumerate(thrusters):
            try:
                check_invertible(t.propeller)
            except ValueError as error:
                raise ValueError(f"DifferentialAllocator: thruster {i}: {error}") from None
        count = len(thrusters)
        if np.shape(positions) != (count,):
            raise ValueError(
                f"DifferentialAllocator: positions must have shape ({count},) (one per thruster), "
                f"got {np.shape(positions)}"
            )
        y = concrete_value(positions)
        if y is not None:
            if not np.all(np.isfinite(y)):
                raise ValueError(f"DifferentialAllocator: positions must be finite, got {y.tolist()}")
            condition = np.linalg.cond(np.stack([np.ones_like(y), -y])) if count >= 2 else np.inf
            if not condition < _MAX_CONDITION:
                raise ValueError(
                    "DifferentialAllocator: the map [1 ... 1; -y_1 ... -y_M] from thrusts to (surge force, yaw "
                    f"moment) is singular (condition number {condition:.3g}) for positions {y.tolist()} m: a yaw "
                    "moment needs at least two thrusters at different lateral positions"
                )
        soft_limit(0.0, 1.0, order)  # validates order
        self._thrusters = _Constant(thrusters)
        self.positions = jnp.asarray(positions, dtype=float)
        self.order = order

    @property
    def thrusters(self) -> tuple[Thruster, ...]:
        return self._thrusters.value

    def thrusts(self, force: ArrayLike, moment: ArrayLike) -> Array:
        """The minimum-norm thrusts (M,) in N giving the surge force `force` (N) and the yaw moment `moment` (N m)."""
        y = self.positions
        a = jnp.stack([jnp.ones_like(y), -y])  # (2, M)
        demand = jnp.stack([jnp.asarray(force, y.dtype), jnp.asarray(moment, y.dtype)])
        return a.T @ jnp.linalg.solve(a @ a.T, demand)

    def setpoints(self, thrusts: ArrayLike, v_a: ArrayLike) -> list[ThrustSetpoint]:
        """The unsaturated steady state of each thruster (`ThrustSetpoint`) for the thrusts (M,) in N at the advance
        speeds `v_a` (M,) in m/s."""
        thrusts = jnp.broadcast_to(jnp.asarray(thrusts, dtype=float), self.positions.shape)
        v_a = jnp.broadcast_to(jnp.asarray(v_a, dtype=float), self.positions.shape)
        # Constants evaluated eagerly, so that the inverse's host-side cache lookup stays concrete (ThrustAllocator).
        with jax.ensure_compile_time_eval():
            return [voltage_for_thrust(t, thrusts[i], v_a[i]) for i, t in enumerate(self.thrusters)]

    def voltages(self, thrusts: ArrayLike, v_a: ArrayLike) -> Array:
        """The motor voltages (M,) in V for the thrusts (M,) in N at the advance speeds `v_a` (M,) in m/s: each
        steady-state voltage through `soft_limit` at the motor's `max_voltage`."""
        return jnp.stack(
            [
                soft_limit(s.voltage, t.motor.max_voltage, self.order)
                for s, t in zip(self.setpoints(thrusts, v_a), self.thrusters, strict=True)
            ]
        )

    def __call__(self, force: ArrayLike, moment: ArrayLike, v_a: ArrayLike) -> Array:
        """The motor voltages (M,) in V for the surge force `force` (N) and yaw moment `moment` (N m) at the advance
        speeds `v_a` (M,) in m/s."""
        return self.voltages(self.thrusts(force, moment), v_a)


@dataclasses.dataclass(frozen=True)
class PlanarClosedLoopResult(JsonCodec):
    """A planar closed-loop run sampled at S times (NumPy arrays; M thrusters).

    **Fields:** `time` (S,) in s; `surge_reference` (S,) in m/s and `yaw_rate_reference` (S,) in rad/s;
    `pose` (S, 3) (x, y, psi) in m, m, rad; `velocity` (S, 3) (u, v, r) in m/s, m/s, rad/s; `surge_error` (S,)
    `u_ref - u` in m/s and `yaw_rate_error` (S,) `r_ref - r` in rad/s; `shaft_speed` (S, M) in rev/s;
    `force_demand` (S,) in N and `moment_demand` (S,) in N m, the controllers' demands; `thrust_demand` (S, M) the
    allocator's thrusts in N; `thrust` (S, M) the thrusters' actual thrust in N; `voltage` (S, M) the allocator's
    (limited) voltages in V; `current` (S, M) in A; `energy` (S, 6) the energy accounts of
    `jaxprop.sim.ENERGY_TERMS` in J (column 0 the electrical energy drawn, regeneration negative);
    `kinetic` (S,) the kinetic energy of hull (with added mass) and rotors in J; `squared_error` (S, 2) the
    integrals of the squared surge (m^2/s) and yaw-rate (rad^2/s) errors; `max_voltage` (M,) the motors' limits in
    V; `steps` the solver's accepted steps.
    """

    time: np.ndarray
    surge_reference: np.ndarray
    yaw_rate_reference: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    surge_error: np.ndarray
    yaw_rate_error: np.ndarray
    shaft_speed: np.ndarray
    force_demand: np.ndarray
    moment_demand: np.ndarray
    thrust_demand: np.ndarray
    thrust: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    energy: np.ndarray
    kinetic: np.ndarray
    squared_error: np.ndarray
    max_voltage: np.ndarray
    steps: int = dataclasses.field(metadata={"json": False})  # written in the summary

    json_computed = ("summary", "energy_terms")

    @property
    def electrical_energy(self) -> float:
        """Electrical energy drawn over the run in J."""
        return float(self.energy[-1, _ELECTRICAL])

    @property
    def rms_errors(self) -> tuple[float, float]:
        """Root-mean-square surge (m/s) and yaw-rate (rad/s) errors: `sqrt(integral e^2 dt / duration)`."""
        rms = np.sqrt(self.squared_error[-1] / (self.time[-1] - self.time[0]))
        return float(rms[0]), float(rms[1])

    @property
    def final_errors(self) -> tuple[float, float]:
        """The surge (m/s) and yaw-rate (rad/s) errors at the last sample."""
        return float(self.surge_error[-1]), float(self.yaw_rate_error[-1])

    @property
    def peak_voltage_fraction(self) -> float:
        """The largest |V| / max_voltage among the samples (below 1 by construction of `soft_limit`)."""
        return float(np.max(np.abs(self.voltage) / self.max_voltage))

    def energy_balance(self) -> np.ndarray:
        """`E_electrical - (E_copper + E_friction + E_propeller + E_hull - E_wake + KE - KE(0))` (S,) in J: zero up
        to the integrator's error (as `jaxprop.sim.Trajectory.energy_balance`)."""
        e = dict(zip(ENERGY_TERMS, self.energy.T, strict=True))
        losses = e["copper"] + e["friction"] + e["propeller"] + e["hull"] - e["wake"]
        return e["electrical"] - losses - (self.kinetic - self.kinetic[0])

    def summary(self) -> dict[str, float]:
        """The scalar figures of the run: errors, energy, peak voltage fraction, steps."""
        (rms_u, rms_r), (final_u, final_r) = self.rms_errors, self.final_errors
        return {
            "duration_s": float(self.time[-1] - self.time[0]),
            "integrated_squared_surge_error_m2_per_s": float(self.squared_error[-1, 0]),
            "integrated_squared_yaw_rate_error_rad2_per_s": float(self.squared_error[-1, 1]),
            "rms_surge_error_m_per_s": rms_u,
            "rms_yaw_rate_error_rad_per_s": rms_r,
            "final_surge_error_m_per_s": final_u,
            "final_yaw_rate_error_rad_per_s": final_r,
            "electrical_energy_J": self.electrical_energy,
            "peak_voltage_fraction": self.peak_voltage_fraction,
            "steps": self.steps,
        }

    def json_extra(self) -> dict[str, Any]:
        """After the series (the codec writes every field but `steps`): the summary, the energy columns' names."""
        return {"summary": self.summary(), "energy_terms": list(ENERGY_TERMS)}

    @classmethod
    def from_run(
        cls, loop: PlanarClosedLoop, time: np.ndarray, states: ClosedLoopState, outputs: ClosedLoopOutputs, steps: int
    ) -> PlanarClosedLoopResult:
        """The result of `simulate_closed_loop(loop, ...)` from its samples (NumPy leaves)."""
        c, plant = outputs.control, states.plant
        return cls(
            time=time,
            surge_reference=np.asarray(c.reference[:, 0]),
            yaw_rate_reference=np.asarray(c.reference[:, 1]),
            pose=np.asarray(plant.pose),
            velocity=np.asarray(plant.velocity),
            surge_error=np.asarray(c.error[:, 0]),
            yaw_rate_error=np.asarray(c.error[:, 1]),
            shaft_speed=np.asarray(plant.shaft_speed),
            force_demand=np.asarray(c.demand[:, 0]),
            moment_demand=np.asarray(c.demand[:, 1]),
            thrust_demand=np.asarray(c.thrust_demand),
            thrust=np.asarray(outputs.thrust),
            voltage=np.asarray(c.voltage),
            current=np.asarray(outputs.current),
            energy=np.asarray(plant.energy),
            kinetic=np.asarray(outputs.kinetic),
            squared_error=np.asarray(states.squared_error),
            max_voltage=np.asarray([float(t.motor.max_voltage) for t in loop.thrusters]),
            steps=steps,
        )


class PlanarClosedLoop(AbstractClosedLoop):
    """A `PlanarVehicle`, its thrusters, a surge-speed and a yaw-rate controller, a `DifferentialAllocator` and the
    two references, as one diffrax vector field `f(t, y, args)` on a `ClosedLoopState` with two tracked errors,
    surge speed then yaw rate (`args` unused).

    At each evaluation, with `e_u = u_ref(t) - u` and `e_r = r_ref(t) - r`:

        X_d = surge_controller.thrust(e_u, integral e_u, (m + X_a) du_ref/dt + X(u_ref))      in N,
        N_d = yaw_controller.thrust(e_r, integral e_r, (I_z + N_a) dr_ref/dt + N(r_ref))      in N m,

    X and N the hull's surge drag and yaw drag moment (`PlanarVehicle.drag_force`); the feed-forward leaves out the
    sway coupling (Coriolis terms), which the integral actions take up. The allocator's voltages for (X_d, N_d) at
    the advance speeds `(1 - w)(u - y_i r)`, then the plant's rates (those of `jaxprop.sim.simulate`).

    **Arguments:** `vehicle` (a `PlanarVehicle`), `thrusters` (the plant's, one per `thruster_y`),
    `surge_controller` and `yaw_controller` (`SpeedController`s; for the yaw loop its law gives a moment: kp in
    N m s/rad, ki in N m/rad), `surge_profile` (m/s) and `yaw_profile` (rad/s) (`SpeedProfile`s), and `allocator`
    (default `DifferentialAllocator(thrusters, vehicle.thruster_y)`).
    """

    vehicle: PlanarVehicle
    thrusters: tuple[Thruster, ...]
    surge_controller: SpeedController
    yaw_controller: SpeedController
    surge_profile: SpeedProfile
    yaw_profile: SpeedProfile
    allocator: DifferentialAllocator
    errors: ClassVar[tuple[str, ...]] = ("surge_speed", "yaw_rate")
    result_type: ClassVar[type] = PlanarClosedLoopResult

    def __init__(
        self,
        vehicle: PlanarVehicle,
        thrusters: Sequence[Thruster],
        surge_controller: SpeedController,
        yaw_controller: SpeedController,
        surge_profile: SpeedProfile,
        yaw_profile: SpeedProfile,
        allocator: DifferentialAllocator | None = None,
    ):
        checks = dict(
            vehicle=(vehicle, PlanarVehicle),
            surge_controller=(surge_controller, SpeedController),
            yaw_controller=(yaw_controller, SpeedController),
            surge_profile=(surge_profile, SpeedProfile),
            yaw_profile=(yaw_profile, SpeedProfile),
            allocator=(allocator, DifferentialAllocator),
        )
        for name, (value, kind) in checks.items():
            if not (isinstance(value, kind) or (name == "allocator" and value is None)):
                raise TypeError(f"PlanarClosedLoop: {name} must be a {kind.__name__}, got {type(value).__name__}")
        thrusters = _check_thrusters(thrusters)
        if len(thrusters) != vehicle.thruster_y.shape[0]:
            raise ValueError(
                f"PlanarClosedLoop: {len(thrusters)} thrusters given, the vehicle's thruster_y has "
                f"{vehicle.thruster_y.shape[0]} positions"
            )
        if allocator is None:
            allocator = DifferentialAllocator(thrusters, vehicle.thruster_y)
        if len(allocator.thrusters) != len(thrusters):
            raise ValueError(
                f"PlanarClosedLoop: the allocator has {len(allocator.thrusters)} thrusters, the plant {len(thrusters)}"
            )
        self.vehicle, self.thrusters, self.allocator = vehicle, thrusters, allocator
        self.surge_controller, self.yaw_controller = surge_controller, yaw_controller
        self.surge_profile, self.yaw_profile = surge_profile, yaw_profile

    def initial_state(
        self, speed: ArrayLike = 0.0, yaw_rate: ArrayLike = 0.0, shaft_speed: ArrayLike | None = None
    ) -> ClosedLoopState:
        """At the origin heading north with surge speed `speed` (m/s), no sway, yaw rate `yaw_rate` (rad/s), the
        given shaft speeds (rev/s; default stopped), zero integrals."""
        velocity = jnp.stack([jnp.asarray(v, dtype=float) for v in (speed, 0.0, yaw_rate)])
        plant = initial_state(self.vehicle, self.thrusters, velocity=velocity, shaft_speed=shaft_speed)
        zero = jnp.zeros(2, dtype=plant.velocity.dtype)
        return ClosedLoopState(plant=plant, integral=zero, squared_error=zero)

    def control(self, t: ArrayLike, y: ClosedLoopState) -> ControlStep:
        """The control step at (t, y), a `ControlStep`: references, errors (surge speed in m/s, yaw rate in rad/s)
        and demands (surge force in N, yaw moment in N m), the allocator's thrusts (M,) in N and voltages (M,) in V.
        Pure and jittable."""
        v = self.vehicle
        u_ref, du_ref = self.surge_profile(t)
        r_ref, dr_ref = self.yaw_profile(t)
        drag = v.drag_force(jnp.stack([u_ref, jnp.zeros_like(u_ref), r_ref]))
        feedforward_x = (v.mass + v.added_mass[0]) * du_ref + drag[0]
        feedforward_n = (v.inertia + v.added_mass[2]) * dr_ref + drag[2]
        e_u = u_ref - y.plant.velocity[0]
        e_r = r_ref - y.plant.velocity[2]
        force = self.surge_controller.thrust(e_u, y.integral[0], feedforward_x)
        moment = self.yaw_controller.thrust(e_r, y.integral[1], feedforward_n)
        thrusts = self.allocator.thrusts(force, moment)
        v_a = (1.0 - v.wake_fraction) * v.point_speed(y.plant.velocity, v.thruster_positions(len(self.thrusters)))
        return ControlStep(
            reference=jnp.stack([u_ref, r_ref]),
            error=jnp.stack([e_u, e_r]),
            demand=jnp.stack([force, moment]),
            thrust_demand=thrusts,
            voltage=self.allocator.voltages(thrusts, v_a),
        )
