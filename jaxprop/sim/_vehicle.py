"""Vehicles driven by thrusters, and their simulation by fixed-step RK4 in diffrax.

Conventions: body axes x ahead, y to starboard, z down (SNAME); heading psi positive turning to starboard, yaw rate
r = dpsi/dt; earth axes north-east: `dx/dt = u cos psi - v sin psi`, `dy/dt = u sin psi + v cos psi`. Thrusters
push along the body x axis; thruster i sits at lateral position y_i (m, > 0 starboard) and sees the advance speed
`v_a = (1 - w)(u - y_i r)`, w the wake fraction. Its thrust gives surge force T_i and yaw moment `-y_i T_i`.

Hull forces (Fossen's notation, all coefficients given here as positive numbers): surge
`(m + X_a) du/dt = (m + Y_a) v r - X_u u - X_uu u |u|_s + sum T_i`, with `|u|_s = sqrt(u^2 + u_s^2)`: quadratic drag
made C-infinity at u = 0 by a small speed u_s (default 1 cm/s) so that the vehicle, like the L-model, is smooth for a
second-order optimiser. Sway and yaw alike, with the Coriolis terms of a diagonal mass matrix, which do no work.

Energy: with KE the kinetic energy of hull (with added mass) and rotors,

    E_electrical = E_copper + E_friction + E_propeller + E_hull - E_wake + (KE(t) - KE(0)),

E_propeller the energy dissipated by the propellers (`Q omega - T v_a`, the passivity identity of docs/derivations.md,
"Power balance and passivity"), E_hull by the hull drag, and E_wake the power `T (u - y r - v_a) = w T (u - y r)`
recovered from the wake (0 if w = 0).
`simulate` integrates every term together with the state, so the balance holds to the integrator's accuracy.

Integration: the classic RK4 (`RK4`, a diffrax solver) with `diffrax.ConstantStepSize`, one `diffrax.diffeqsolve`
per control interval chained by `lax.scan` (so each voltage is held over whole steps), with `diffrax.DirectAdjoint`:
forward and reverse mode both work, so Hessians do (`diffrax.RecursiveCheckpointAdjoint` gives none). The same
integrator as the closed loops; measured at least as fast as the hand-written `lax.scan` RK4 it replaced, for the
Hessians of the energy-optimal problem (docs/integrator.md, `benchmarks/integrator_bench.py`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import Array, check_finite, check_nonnegative, check_positive, concrete_value
from ._thruster import Thruster

ENERGY_TERMS = ("electrical", "copper", "friction", "propeller", "hull", "wake")


def _nonnegative(owner: str, name: str, value: ArrayLike | Sequence[float]) -> Array:
    check_nonnegative(f"{owner}: {name}", value)
    return jnp.asarray(value, dtype=float)


def _smooth_abs(x: Array, scale: Array) -> Array:
    """`sqrt(x^2 + s^2)`: |x| made C-infinity at 0 (never 0, so its derivative is finite everywhere)."""
    return jnp.sqrt(x * x + scale * scale)


class SurgeVehicle(eqx.Module):
    """Straight-line motion: one degree of freedom, every thruster on the centre line.

    State: pose `(x,)` in m, velocity `(u,)` in m/s.

    **Arguments:** `mass` m (kg, > 0), `added_mass` X_a = -X_udot (kg, >= 0), `linear_drag` X_u (N s/m, >= 0),
    `quadratic_drag` X_uu (N s^2/m^2, >= 0), `wake_fraction` w (0 <= w < 1), `drag_smoothing` u_s (m/s, > 0).
    """

    mass: Array
    added_mass: Array
    linear_drag: Array
    quadratic_drag: Array
    wake_fraction: Array
    drag_smoothing: Array

    def __init__(
        self,
        mass: ArrayLike,
        added_mass: ArrayLike = 0.0,
        linear_drag: ArrayLike = 0.0,
        quadratic_drag: ArrayLike = 0.0,
        wake_fraction: ArrayLike = 0.0,
        drag_smoothing: ArrayLike = 0.01,
    ):
        check_positive("SurgeVehicle: mass", mass)
        check_positive("SurgeVehicle: drag_smoothing", drag_smoothing)
        self.mass = jnp.asarray(mass, dtype=float)
        self.added_mass = _nonnegative("SurgeVehicle", "added_mass", added_mass)
        self.linear_drag = _nonnegative("SurgeVehicle", "linear_drag", linear_drag)
        self.quadratic_drag = _nonnegative("SurgeVehicle", "quadratic_drag", quadratic_drag)
        self.wake_fraction = _check_wake("SurgeVehicle", wake_fraction)
        self.drag_smoothing = jnp.asarray(drag_smoothing, dtype=float)

    @classmethod
    def medusa(cls, **overrides) -> SurgeVehicle:
        """The surge axis of `PlanarVehicle.medusa()`."""
        p = PlanarVehicle.medusa()
        values = dict(
            mass=p.mass,
            added_mass=p.added_mass[0],
            linear_drag=p.linear_drag[0],
            quadratic_drag=p.quadratic_drag[0],
            wake_fraction=p.wake_fraction,
            drag_smoothing=p.drag_smoothing,
        )
        values.update(overrides)
        return cls(**values)

    pose_size = 1
    velocity_size = 1

    def thruster_positions(self, count: int) -> Array:
        return jnp.zeros(count)

    def point_speed(self, velocity: Array, positions: Array) -> Array:
        """Speed along x of each thruster's position in m/s."""
        return velocity[0] * jnp.ones_like(positions)

    def pose_rate(self, pose: Array, velocity: Array) -> Array:
        return velocity[:1]

    def drag_force(self, velocity: Array) -> Array:
        u = velocity[0]
        return jnp.stack([self.linear_drag * u + self.quadratic_drag * u * _smooth_abs(u, self.drag_smoothing)])

    def acceleration(self, velocity: Array, thrusts: Array, positions: Array) -> Array:
        force = jnp.sum(thrusts) - self.drag_force(velocity)[0]
        return jnp.stack([force / (self.mass + self.added_mass)])

    def kinetic_energy(self, velocity: Array) -> Array:
        return 0.5 * (self.mass + self.added_mass) * velocity[0] ** 2


class PlanarVehicle(eqx.Module):
    """Planar motion in surge, sway and yaw (3 DOF), steered by differential thrust (no rudder).

    State: pose `(x, y, psi)` in m, m, rad; velocity `(u, v, r)` in m/s, m/s, rad/s.

    **Arguments** (vectors ordered surge, sway, yaw; all >= 0): `mass` m (kg, > 0), `inertia` I_z (kg m^2, > 0),
    `added_mass` (X_a, Y_a, N_a) = -(X_udot, Y_vdot, N_rdot) in kg, kg, kg m^2, `linear_drag` (X_u, Y_v, N_r) in
    N s/m, N s/m, N m s/rad, `quadratic_drag` (X_uu, Y_vv, N_rr), `thruster_y` lateral positions of the thrusters in m
    (default +-0.25: port then starboard), `wake_fraction` w, `drag_smoothing` u_s in m/s (and rad/s for yaw).
    """

    mass: Array
    inertia: Array
    added_mass: Array
    linear_drag: Array
    quadratic_drag: Array
    thruster_y: Array
    wake_fraction: Array
    drag_smoothing: Array

    def __init__(
        self,
        mass: ArrayLike,
        inertia: ArrayLike,
        added_mass: ArrayLike | Sequence[float] = (0.0, 0.0, 0.0),
        linear_drag: ArrayLike | Sequence[float] = (0.0, 0.0, 0.0),
        quadratic_drag: ArrayLike | Sequence[float] = (0.0, 0.0, 0.0),
        thruster_y: ArrayLike | Sequence[float] = (-0.25, 0.25),
        wake_fraction: ArrayLike = 0.0,
        drag_smoothing: ArrayLike = 0.01,
    ):
        check_positive("PlanarVehicle: mass", mass)
        check_positive("PlanarVehicle: inertia", inertia)
        check_positive("PlanarVehicle: drag_smoothing", drag_smoothing)
        for name, value in (
            ("added_mass", added_mass),
            ("linear_drag", linear_drag),
            ("quadratic_drag", quadratic_drag),
        ):
            if np.shape(value) != (3,):
                raise ValueError(f"PlanarVehicle: {name} must hold 3 values (surge, sway, yaw), got {value!r}")
        if np.ndim(thruster_y) != 1 or np.shape(thruster_y)[0] < 1:
            raise ValueError(f"PlanarVehicle: thruster_y must be a 1-D sequence of positions, got {thruster_y!r}")
        check_finite("PlanarVehicle: thruster_y", thruster_y)
        self.mass = jnp.asarray(mass, dtype=float)
        self.inertia = jnp.asarray(inertia, dtype=float)
        self.added_mass = _nonnegative("PlanarVehicle", "added_mass", added_mass)
        self.linear_drag = _nonnegative("PlanarVehicle", "linear_drag", linear_drag)
        self.quadratic_drag = _nonnegative("PlanarVehicle", "quadratic_drag", quadratic_drag)
        self.thruster_y = jnp.asarray(thruster_y, dtype=float)
        self.wake_fraction = _check_wake("PlanarVehicle", wake_fraction)
        self.drag_smoothing = jnp.asarray(drag_smoothing, dtype=float)

    @classmethod
    def medusa(cls, **overrides) -> PlanarVehicle:
        """A MEDUSA-like catamaran (IST Lisbon's MEDUSA class): 17 kg, I_z = 1 kg m^2, added mass (20, 30, 8.69),
        linear drag (0.2, 50, 4.14), quadratic drag (25, 0.01, 6.23), thrusters at +-0.25 m. These are the orders of
        magnitude reported for MEDUSA vehicles in the IST/DSOR literature, used here as a plausible test vehicle,
        not as an identified model of a particular craft."""
        values: dict[str, Any] = dict(
            mass=17.0,
            inertia=1.0,
            added_mass=(20.0, 30.0, 8.69),
            linear_drag=(0.2, 50.0, 4.14),
            quadratic_drag=(25.0, 0.01, 6.23),
            thruster_y=(-0.25, 0.25),
        )
        values.update(overrides)
        return cls(**values)

    pose_size = 3
    velocity_size = 3

    def thruster_positions(self, count: int) -> Array:
        if count != self.thruster_y.shape[0]:
            raise ValueError(f"PlanarVehicle: {count} thrusters given, thruster_y has {self.thruster_y.shape[0]}")
        return self.thruster_y

    def point_speed(self, velocity: Array, positions: Array) -> Array:
        """Speed along x of each thruster's position, `u - y_i r`, in m/s."""
        return velocity[0] - positions * velocity[2]

    def pose_rate(self, pose: Array, velocity: Array) -> Array:
        psi = pose[2]
        u, v, r = velocity
        c, s = jnp.cos(psi), jnp.sin(psi)
        return jnp.stack([u * c - v * s, u * s + v * c, r])

    def drag_force(self, velocity: Array) -> Array:
        return self.linear_drag * velocity + self.quadratic_drag * velocity * _smooth_abs(velocity, self.drag_smoothing)

    def acceleration(self, velocity: Array, thrusts: Array, positions: Array) -> Array:
        u, v, r = velocity
        m_u = self.mass + self.added_mass[0]
        m_v = self.mass + self.added_mass[1]
        m_r = self.inertia + self.added_mass[2]
        drag = self.drag_force(velocity)
        force_u = jnp.sum(thrusts)
        moment = -jnp.sum(positions * thrusts)
        # Coriolis and centripetal terms of the diagonal rigid-body plus added-mass matrix: they do no work.
        du = (m_v * v * r - drag[0] + force_u) / m_u
        dv = (-m_u * u * r - drag[1]) / m_v
        dr = ((m_u - m_v) * u * v - drag[2] + moment) / m_r
        return jnp.stack([du, dv, dr])

    def kinetic_energy(self, velocity: Array) -> Array:
        masses = jnp.stack(
            [self.mass + self.added_mass[0], self.mass + self.added_mass[1], self.inertia + self.added_mass[2]]
        )
        return 0.5 * jnp.sum(masses * velocity * velocity)


def _check_wake(owner: str, value: ArrayLike) -> Array:
    check_finite(f"{owner}: wake_fraction", value)
    v = concrete_value(value)
    if v is not None and not (0.0 <= float(v) < 1.0):
        raise ValueError(f"{owner}: wake_fraction must be in [0, 1), got {float(v)}")
    return jnp.asarray(value, dtype=float)


Vehicle = SurgeVehicle | PlanarVehicle


class State(eqx.Module):
    """The state of a vehicle with its thrusters: `pose`, `velocity` (see the vehicle), `shaft_speed` n of each
    thruster in rev/s, and the energy accounts `energy` (J, one per name of `ENERGY_TERMS`, in that order)."""

    pose: Array
    velocity: Array
    shaft_speed: Array
    energy: Array


class Trajectory(eqx.Module):
    """A simulated trajectory, sampled at every integration step (K steps, K + 1 samples).

    **Fields:** `time` (K+1,) in s; `pose` (K+1, P); `velocity` (K+1, V); `shaft_speed` (K+1, M) in rev/s;
    `energy` (K+1, 6) in J, the accounts of `ENERGY_TERMS`; `kinetic` (K+1,) kinetic energy of hull and rotors in J;
    `voltage` (K, M) the voltage held over each step; `thrust` (K+1, M) in N and `current` (K+1, M) in A.
    """

    time: Array
    pose: Array
    velocity: Array
    shaft_speed: Array
    energy: Array
    kinetic: Array
    voltage: Array
    thrust: Array
    current: Array

    def energy_term(self, name: str) -> Array:
        """The account `name` of `ENERGY_TERMS` over time, in J."""
        if name not in ENERGY_TERMS:
            raise ValueError(f"energy term must be one of {ENERGY_TERMS}, got {name!r}")
        return self.energy[:, ENERGY_TERMS.index(name)]

    def energy_balance(self) -> Array:
        """`E_electrical - (E_copper + E_friction + E_propeller + E_hull - E_wake + KE - KE(0))` over time in J:
        zero up to the integrator's error (RK4: O(dt^4))."""
        e = {name: self.energy_term(name) for name in ENERGY_TERMS}
        losses = e["copper"] + e["friction"] + e["propeller"] + e["hull"] - e["wake"]
        return e["electrical"] - losses - (self.kinetic - self.kinetic[0])


def _check_thrusters(thrusters: Sequence[Thruster]) -> tuple[Thruster, ...]:
    thrusters = tuple(thrusters)
    if not thrusters or not all(isinstance(t, Thruster) for t in thrusters):
        raise TypeError("thrusters must be a non-empty sequence of Thruster")
    return thrusters


def _rates(vehicle: Vehicle, thrusters: tuple[Thruster, ...], state: State, voltage: Array) -> tuple[State, dict]:
    positions = vehicle.thruster_positions(len(thrusters))
    point_speed = vehicle.point_speed(state.velocity, positions)
    v_a = (1.0 - vehicle.wake_fraction) * point_speed
    rates = [t.rates(voltage[i], state.shaft_speed[i], v_a[i]) for i, t in enumerate(thrusters)]
    dn = jnp.stack([r[0] for r in rates])
    flows = [r[1] for r in rates]
    thrusts = jnp.stack([f.thrust for f in flows])
    # Power of the thrust on the hull at each thruster (velocity of the thruster point along x: u - y r), minus the
    # propulsive power T v_a the propeller delivers: what the wake gives back.
    wake = jnp.sum(thrusts * (point_speed - v_a))
    hull = jnp.sum(vehicle.drag_force(state.velocity) * state.velocity)

    def total(key):
        return jnp.sum(jnp.stack([getattr(f, key) for f in flows]))

    energy_rate = jnp.stack([total("electrical"), total("copper"), total("friction"), total("dissipated"), hull, wake])
    rates = State(
        pose=vehicle.pose_rate(state.pose, state.velocity),
        velocity=vehicle.acceleration(state.velocity, thrusts, positions),
        shaft_speed=dn,
        energy=energy_rate,
    )
    extras = {"thrust": thrusts, "current": jnp.stack([f.current for f in flows])}
    return rates, extras


_rk4_tableau = diffrax.ButcherTableau(
    a_lower=(np.array([0.5]), np.array([0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
    b_sol=np.array([1.0, 2.0, 2.0, 1.0]) / 6.0,
    # No embedded method: RK4 here is for fixed steps (diffrax.ConstantStepSize or diffrax.StepTo) only.
    b_error=np.zeros(4),
    c=np.array([0.5, 0.5, 1.0]),
)


class RK4(diffrax.AbstractERK):
    """The classic fourth-order Runge-Kutta method (the one of `simulate`) as a diffrax solver (diffrax 0.7 ships
    none).

    Fixed steps only (it has no error estimate): use it with `diffrax.ConstantStepSize()` and `dt0`, or
    `diffrax.StepTo(ts)`. Dense output by third-order Hermite interpolation.
    """

    tableau: ClassVar[diffrax.ButcherTableau] = _rk4_tableau
    interpolation_cls: ClassVar[Callable[..., diffrax.ThirdOrderHermitePolynomialInterpolation]] = (
        diffrax.ThirdOrderHermitePolynomialInterpolation.from_k
    )

    def order(self, terms: Any) -> int:
        del terms
        return 4


class _HeldVoltage(eqx.Module):
    """The vehicle's rates at the voltages `args` (M,) in V, held constant: the vector field of one interval."""

    vehicle: Vehicle
    thrusters: tuple[Thruster, ...]

    def __call__(self, t: ArrayLike, y: State, args: Array) -> State:
        return _rates(self.vehicle, self.thrusters, y, args)[0]


# Jitted (substeps and steps static, everything else traced) so that a call outside jit compiles once per shape
# instead of retracing the scan and dispatching its surroundings op by op each time; inside a jit it is inlined.
@eqx.filter_jit
def _intervals(vehicle, thrusters, state: State, voltages: Array, dt: Array, substeps: int, steps: bool):
    """RK4 over each control interval in turn (`substeps` steps of dt s at the interval's voltages): the final
    `State`, and with `steps` the states after every step (N substeps leading rows), else None."""
    term = diffrax.ODETerm(_HeldVoltage(vehicle, thrusters))
    saveat = diffrax.SaveAt(steps=True) if steps else diffrax.SaveAt(t1=True)

    def interval(s: State, voltage: Array):
        # The field is autonomous: every interval runs from t = 0, so no time accumulates rounding across intervals.
        sol = diffrax.diffeqsolve(
            term,
            RK4(),
            0.0,
            substeps * dt,
            dt,
            s,
            args=voltage,
            saveat=saveat,
            max_steps=substeps + 1,
            stepsize_controller=diffrax.ConstantStepSize(),
            adjoint=diffrax.DirectAdjoint(),
        )
        # SaveAt(steps=True) pads to max_steps rows: the first `substeps` are the steps taken.
        ys = jax.tree.map(lambda a: a[:substeps], sol.ys) if steps else sol.ys
        return jax.tree.map(lambda a: a[-1], ys), (ys if steps else None)

    final, per_interval = jax.lax.scan(interval, state, voltages)
    if not steps:
        return final, None
    return final, jax.tree.map(lambda a: a.reshape(-1, *a.shape[2:]), per_interval)


def initial_state(
    vehicle: Vehicle,
    thrusters: Sequence[Thruster],
    pose: ArrayLike | None = None,
    velocity: ArrayLike | Sequence[float] | None = None,
    shaft_speed: ArrayLike | None = None,
) -> State:
    """A `State` (at rest at the origin by default) with all energy accounts at 0."""
    count = len(_check_thrusters(thrusters))

    def vector(value, size, name):
        if value is None:
            return jnp.zeros(size)
        value = jnp.asarray(value, dtype=float)
        if value.shape != (size,):
            raise ValueError(f"initial_state: {name} must have shape ({size},), got {value.shape}")
        return value

    return State(
        pose=vector(pose, vehicle.pose_size, "pose"),
        velocity=vector(velocity, vehicle.velocity_size, "velocity"),
        shaft_speed=vector(shaft_speed, count, "shaft_speed"),
        energy=jnp.zeros(len(ENERGY_TERMS)),
    )


def _prepare(vehicle, thrusters, voltages, dt, substeps, state, caller):
    thrusters = _check_thrusters(thrusters)
    voltages = jnp.asarray(voltages, dtype=float)
    if voltages.ndim != 2 or voltages.shape[1] != len(thrusters):
        raise ValueError(f"{caller}: voltages must have shape (N, {len(thrusters)}), got {voltages.shape}")
    if not (isinstance(substeps, int) and substeps >= 1):
        raise ValueError(f"{caller}: substeps must be an integer >= 1, got {substeps!r}")
    check_positive(f"{caller}: dt", dt)
    if state is None:
        state = initial_state(vehicle, thrusters)
    return thrusters, voltages, jnp.asarray(dt, dtype=voltages.dtype), state


def final_state(
    vehicle: Vehicle,
    thrusters: Sequence[Thruster],
    voltages: ArrayLike,
    dt: ArrayLike,
    substeps: int = 1,
    state: State | None = None,
) -> State:
    """The `State` at the end of `simulate(...)` (same arguments), without recording the trajectory: the lean path
    for objectives that are differentiated twice (`jax.hessian`)."""
    thrusters, voltages, dt, state = _prepare(vehicle, thrusters, voltages, dt, substeps, state, "final_state")
    return _intervals(vehicle, thrusters, state, voltages, dt, substeps, steps=False)[0]


def kinetic_energy(vehicle: Vehicle, thrusters: Sequence[Thruster], state: State) -> Array:
    """Kinetic energy in J of the hull (with its added mass) and of every rotor, in `state`."""
    rotors = sum(t.rotor_energy(state.shaft_speed[i]) for i, t in enumerate(thrusters))
    return vehicle.kinetic_energy(state.velocity) + rotors


def simulate(
    vehicle: Vehicle,
    thrusters: Sequence[Thruster],
    voltages: ArrayLike,
    dt: ArrayLike,
    substeps: int = 1,
    state: State | None = None,
) -> Trajectory:
    """Integrate vehicle, shafts and energy accounts by fixed-step RK4 (`RK4` in diffrax: module docstring).

    Differentiable with respect to `voltages`, the vehicle, the thrusters and the initial state (`jax.grad`,
    `jax.hessian`, `eqx.filter_grad`); jit it with `eqx.filter_jit` or inside your own jitted function.

    **Arguments:**

    - `vehicle`: a `SurgeVehicle` or `PlanarVehicle`.
    - `thrusters`: one `Thruster` per thruster position of the vehicle (any models, either handedness).
    - `voltages`: shape (N, M), the motor voltages in V, held constant over each of N control intervals.
    - `dt`: the RK4 step in s; each control interval is `substeps` steps long, so the horizon is `N substeps dt`.
      The shaft's time constant (about 10 ms for a T200) bounds dt: RK4 is stable for dt below about 2.8 times it.
    - `state`: the initial `State` (default: at rest at the origin, shafts stopped).

    **Returns:** a `Trajectory` sampled at every step.
    """
    thrusters, voltages, dt, state = _prepare(vehicle, thrusters, voltages, dt, substeps, state, "simulate")
    return _simulate(vehicle, thrusters, voltages, dt, substeps, state)


@eqx.filter_jit  # as `_intervals`: the samples' thrust, current and kinetic energy compiled with the steps
def _simulate(vehicle, thrusters, voltages: Array, dt: Array, substeps: int, state: State) -> Trajectory:
    per_step = jnp.repeat(voltages, substeps, axis=0)

    def observe(s: State, voltage: Array):
        return kinetic_energy(vehicle, thrusters, s), _rates(vehicle, thrusters, s, voltage)[1]

    _, states = _intervals(vehicle, thrusters, state, voltages, dt, substeps, steps=True)
    states = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), state, states)
    # Thrust and current at each sample, with the voltage of the step that follows it (the last one repeats).
    sample_voltage = jnp.concatenate([per_step, per_step[-1:]])
    kinetic, extras = jax.vmap(observe)(states, sample_voltage)
    return Trajectory(
        time=dt * jnp.arange(per_step.shape[0] + 1, dtype=dt.dtype),
        pose=states.pose,
        velocity=states.velocity,
        shaft_speed=states.shaft_speed,
        energy=states.energy,
        kinetic=kinetic,
        voltage=per_step,
        thrust=extras["thrust"],
        current=extras["current"],
    )
