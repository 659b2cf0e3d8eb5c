"""The problem of `jaxprop.sim.optimal`: a rest-to-rest manoeuvre as an unconstrained minimisation over the
scaled voltages (`Manoeuvre`), and what a decision vector does (`ManoeuvreReport`) (`jaxprop.sim.optimal`
docstring)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import Array, JsonCodec
from .._thruster import Thruster
from .._vehicle import ENERGY_TERMS, PlanarVehicle, State, SurgeVehicle, Trajectory, Vehicle, final_state, simulate


class Manoeuvre(eqx.Module):
    """A rest-to-rest manoeuvre of a vehicle with thrusters, as an unconstrained minimisation over `z = V / V_max`.

    **Arguments:**

    - `vehicle`, `thrusters`: as for `jaxprop.sim.simulate`.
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
        target: ArrayLike | Sequence[float],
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
class ManoeuvreReport(JsonCodec):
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
