"""The open-loop dynamics of `jaxprop.sim` as diffrax vector fields (`ThrusterField`, `VehicleField`), their
time-dependent inputs (`PiecewiseConstant`), and the classic RK4 as a diffrax solver (`RK4`), with which a diffrax
solution reproduces `jaxprop.sim.simulate` step for step (`jaxprop.sim.control` docstring, "Vector fields").

The closed loops built on these fields are in `_loop.py` (the core), `_surge.py` and `_planar.py`."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import Array, check_finite
from .._thruster import Thruster
from .._vehicle import State, Vehicle, _check_thrusters, _rates

# ---------------------------------------------------------------------------------------------------------------
# Inputs (the classic RK4 as a diffrax solver, `RK4`, is the vehicle module's)
# ---------------------------------------------------------------------------------------------------------------


def _input(value: Any, t: ArrayLike) -> Array:
    """An input given as a constant (array) or as a function of time `value(t)`."""
    return jnp.asarray(value(t) if callable(value) else value)


class PiecewiseConstant(eqx.Module):
    """A zero-order hold: `values[k]` for `times[k] <= t < times[k + 1]` (right-continuous), `values[0]` before
    `times[0]` and `values[-1]` after the last time.

    **Arguments:** `times` (K,) strictly increasing switching times in s, the first one the start of the first
    interval; `values` (K, ...) the held values (voltages in V, say). Pass `jump_ts=hold.times[1:]` to
    `diffrax.PIDController` so that an adaptive solver steps exactly onto each switch instead of across it.
    """

    times: Array
    values: Array

    def __init__(self, times: ArrayLike | Sequence[float], values: ArrayLike | Sequence[float]):
        times_np = np.asarray(times, dtype=float)
        if times_np.ndim != 1 or times_np.size < 1:
            raise ValueError(f"PiecewiseConstant: times must be a non-empty 1-D array, got shape {times_np.shape}")
        check_finite("PiecewiseConstant: times", times_np)
        if np.any(np.diff(times_np) <= 0):
            raise ValueError("PiecewiseConstant: times must be strictly increasing")
        values = jnp.asarray(values, dtype=float)
        if values.ndim < 1 or values.shape[0] != times_np.size:
            raise ValueError(
                f"PiecewiseConstant: values must have {times_np.size} rows (one per time), got shape {values.shape}"
            )
        self.times = jnp.asarray(times_np)
        self.values = values

    def __call__(self, t: ArrayLike) -> Array:
        index = jnp.clip(jnp.searchsorted(self.times, t, side="right") - 1, 0, self.times.shape[0] - 1)
        return self.values[index]


# ---------------------------------------------------------------------------------------------------------------
# Vector fields of the open-loop dynamics
# ---------------------------------------------------------------------------------------------------------------


class ThrusterField(eqx.Module):
    """The shaft dynamics of one thruster as a diffrax vector field: `dn/dt = f(t, n, (voltage, v_a))` in rev/s^2.

    State `y`: the shaft speed n in rev/s (a scalar, or any shape that broadcasts with the inputs). `args`: a pair
    `(voltage, v_a)`, each a constant or a function of time t in s (a `PiecewiseConstant`, a lambda): the motor
    voltage in V and the advance speed in m/s. Evaluates `Thruster.shaft_acceleration`.
    """

    thruster: Thruster

    def __init__(self, thruster: Thruster):
        if not isinstance(thruster, Thruster):
            raise TypeError(f"ThrusterField: thruster must be a Thruster, got {type(thruster).__name__}")
        self.thruster = thruster

    def __call__(self, t: ArrayLike, y: ArrayLike, args: tuple[Any, Any]) -> Array:
        voltage, v_a = args
        return self.thruster.shaft_acceleration(_input(voltage, t), y, _input(v_a, t))


class VehicleField(eqx.Module):
    """A vehicle with its thrusters (shafts and energy accounts included) as a diffrax vector field.

    State `y`: a `jaxprop.sim.State` (pose, velocity, shaft speeds in rev/s, the energy accounts of
    `jaxprop.sim.ENERGY_TERMS` in J; `jaxprop.sim.initial_state` makes one). `args`: the motor voltages in V,
    shape (M,), constant or a function of time t in s. Returns the time derivative of the state: the same rates
    `jaxprop.sim.simulate` integrates by RK4. Any vehicle of `jaxprop.sim` (`SurgeVehicle` or `PlanarVehicle`).
    """

    vehicle: Vehicle
    thrusters: tuple[Thruster, ...]

    def __init__(self, vehicle: Vehicle, thrusters: Sequence[Thruster]):
        self.vehicle = vehicle
        self.thrusters = _check_thrusters(thrusters)
        vehicle.thruster_positions(len(self.thrusters))  # raises for a count the vehicle does not have

    def __call__(self, t: ArrayLike, y: State, args: Any) -> State:
        return _rates(self.vehicle, self.thrusters, y, _input(args, t))[0]

    def outputs(self, t: ArrayLike, y: State, args: Any) -> dict[str, Array]:
        """`thrust` (M,) in N and `current` (M,) in A at (t, y) with the voltages `args`."""
        return _rates(self.vehicle, self.thrusters, y, _input(args, t))[1]
