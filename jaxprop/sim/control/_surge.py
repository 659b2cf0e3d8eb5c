"""The surge closed loop of `jaxprop.sim.control`: a `SurgeVehicle`, its thrusters, a `SpeedController` and a
`ThrustAllocator` as one vector field (`ClosedLoop`), and the result of its simulation (`ClosedLoopResult`); it is
simulated and differentiated by the one closed-loop core (`_loop.py`; `jaxprop.sim.control` docstring, "Closed
loop")."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any, ClassVar

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import JsonCodec
from .._thruster import Thruster
from .._vehicle import ENERGY_TERMS, SurgeVehicle, _check_thrusters, initial_state
from ._law import SpeedController, SpeedProfile, ThrustAllocator
from ._loop import AbstractClosedLoop, ClosedLoopOutputs, ClosedLoopState, ControlStep

__all__ = ["ClosedLoop", "ClosedLoopResult"]

_ELECTRICAL = ENERGY_TERMS.index("electrical")


@dataclasses.dataclass(frozen=True)
class ClosedLoopResult(JsonCodec):
    """A closed-loop run sampled at S times (NumPy arrays; M thrusters).

    **Fields:** `time` (S,) in s; `reference` and `speed` (S,) the reference and actual surge speeds in m/s;
    `error` (S,) `reference - speed` in m/s; `position` (S,) in m; `shaft_speed` (S, M) in rev/s; `demand` (S,) the
    controller's total thrust demand in N; `thrust` (S, M) the thrusters' actual thrust in N; `voltage` (S, M) the
    allocator's (limited) voltages in V; `current` (S, M) in A; `energy` (S,) the electrical energy drawn since t = 0
    in J (`jaxprop.sim.ENERGY_TERMS` "electrical"; regeneration counts negative); `squared_error` (S,) the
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
    steps: int = dataclasses.field(metadata={"json": False})  # written in the summary

    json_computed = ("summary",)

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

    def json_extra(self) -> dict[str, Any]:
        """After the series (the codec writes every field but `steps`): the summary."""
        return {"summary": self.summary()}

    @classmethod
    def from_run(
        cls, loop: ClosedLoop, time: np.ndarray, states: ClosedLoopState, outputs: ClosedLoopOutputs, steps: int
    ) -> ClosedLoopResult:
        """The result of `simulate_closed_loop(loop, ...)` from its samples (NumPy leaves)."""
        c = outputs.control
        return cls(
            time=time,
            reference=np.asarray(c.reference[:, 0]),
            speed=np.asarray(states.plant.velocity[:, 0]),
            error=np.asarray(c.error[:, 0]),
            position=np.asarray(states.plant.pose[:, 0]),
            shaft_speed=np.asarray(states.plant.shaft_speed),
            demand=np.asarray(c.demand[:, 0]),
            thrust=np.asarray(outputs.thrust),
            voltage=np.asarray(c.voltage),
            current=np.asarray(outputs.current),
            energy=np.asarray(states.plant.energy[:, _ELECTRICAL]),
            squared_error=np.asarray(states.squared_error[:, 0]),
            max_voltage=np.asarray([float(t.motor.max_voltage) for t in loop.thrusters]),
            steps=steps,
        )


class ClosedLoop(AbstractClosedLoop):
    """A `SurgeVehicle`, its thrusters, a `SpeedController`, a `ThrustAllocator` and a `SpeedProfile`, as one
    diffrax vector field `f(t, y, args)` on a `ClosedLoopState` (`args` unused).

    At each evaluation: `e = u_ref(t) - u`; the controller's demand `T_d` from e, the integral state and the
    feed-forward `(m + X_a) du_ref/dt + X(u_ref)`; the allocator's voltages for `T_d` at the advance speeds
    `(1 - w) u`; the plant's rates at those voltages (the rates of `jaxprop.sim.simulate`).

    **Arguments:** `vehicle` (a `SurgeVehicle`), `thrusters` (the plant's), `controller`, `profile`, and
    `allocator` (default: `ThrustAllocator(thrusters)`, equal shares; pass one built from other thruster models to
    study a model mismatch).
    """

    vehicle: SurgeVehicle
    thrusters: tuple[Thruster, ...]
    controller: SpeedController
    allocator: ThrustAllocator
    profile: SpeedProfile
    errors: ClassVar[tuple[str, ...]] = ("surge_speed",)
    result_type: ClassVar[type] = ClosedLoopResult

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
        zero = jnp.zeros(1, dtype=plant.velocity.dtype)
        return ClosedLoopState(plant=plant, integral=zero, squared_error=zero)

    def control(self, t: ArrayLike, y: ClosedLoopState) -> ControlStep:
        """The control step at (t, y), a `ControlStep` with one tracked error (the surge speed, m/s) and one demand
        (the total thrust, N). Pure and jittable (`eqx.filter_jit(loop.control)`)."""
        u_ref, du_ref = self.profile(t)
        v = self.vehicle
        feedforward = (v.mass + v.added_mass) * du_ref + v.drag_force(jnp.reshape(u_ref, (1,)))[0]
        error = u_ref - y.plant.velocity[0]
        demand = self.controller.thrust(error, y.integral[0], feedforward)
        positions = v.thruster_positions(len(self.thrusters))
        v_a = (1.0 - v.wake_fraction) * v.point_speed(y.plant.velocity, positions)
        return ControlStep(
            reference=jnp.reshape(u_ref, (1,)),
            error=jnp.reshape(error, (1,)),
            demand=jnp.reshape(demand, (1,)),
            thrust_demand=self.allocator.shares * demand,
            voltage=self.allocator(demand, v_a),
        )
