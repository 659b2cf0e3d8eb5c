"""A thruster: a propeller driven by a permanent-magnet DC motor.

Conventions (docs/conventions.md): n in rev/s and omega = 2 pi n in rad/s, signed; the motor voltage V in V and the
armature current i in A are signed alike, so that the electrical power drawn from the supply is `P_e = V i` (> 0 when
the supply drives the motor, < 0 when the motor brakes regeneratively). The motor torque `k i` and the propeller
torque Q act about the shaft axis (right-hand rule, the axis of n), so

    J domega/dt = k i - tau_f(omega) - Q(n, v_a),        i = (V - k omega) / R.

The winding inductance is neglected: its time constant L/R (0.077 mH / 0.18 ohm = 0.4 ms for the T200) is far below
the mechanical one (about 10 ms). Power balance at every instant (all in W):

    V i = i^2 R + tau_f omega + Q omega + J omega domega/dt,     Q omega = T v_a + P_diss,

with `P_diss = 0.5 rho A r^3 c_D >= 0` for a passive propeller (docs/derivations.md, "Power balance and passivity"):
copper loss, friction loss, propeller dissipation, propulsive power and the rate of change of the rotor's kinetic
energy.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import (
    Array,
    JsonCodec,
    angular_velocity,
    check_handedness,
    check_nonnegative,
    check_positive,
    float_array,
    rotation_sign,
)
from ..analysis import fit_bollard
from ..models import CoefficientModel, ScaledModel
from ..propeller import Propeller, bollard_correction, shaft_speed

# Blue Robotics T200 (data/examples/thruster_t200_bollard_16V.csv and the manufacturer's specification table).
#: Propeller diameter in m (specification table: 76 mm).
T200_DIAMETER = 0.076
#: DC-equivalent velocity constant in rev/min/V and resistance in ohm: a least-squares fit of
#: `V = rpm / Kv + i R` to the 12 full-throttle forward points of the 10-20 V bollard tests (docs/provenance.md,
#: "The T200 bench data").
T200_KV_RPM_PER_V = 741.0
T200_RESISTANCE = 0.47
#: The 16 V full-throttle forward bollard point: shaft speed in rev/s, thrust in N, current in A.
T200_BOLLARD_16V = {"n": 3533.445 / 60.0, "thrust": 51.436227, "current": 23.83, "voltage": 16.0}
#: The 16 V full-throttle reverse bollard point (magnitudes): shaft speed in rev/s, thrust in N, current in A.
T200_BOLLARD_16V_REVERSE = {
    "n": 3464.71333333333 / 60.0,
    "thrust": 39.907929,
    "current": 24.2983333333333,
    "voltage": 16.0,
}


class DCMotor(eqx.Module):
    """A permanent-magnet DC motor (or a brushless motor with its controller, as a DC equivalent).

    **Arguments:**

    - `resistance`: winding resistance R in ohm, > 0.
    - `torque_constant`: k in N m/A (equal to the back-EMF constant in V s/rad), > 0.
    - `inertia`: rotor plus propeller moment of inertia about the shaft in kg m^2, > 0.
    - `viscous_friction`: b in N m s/rad, >= 0: friction torque `b omega`.
    - `coulomb_friction`: tau_c in N m, >= 0: friction torque `tau_c tanh(omega / omega_c)`, a smooth (C-infinity)
      stand-in for dry friction so that the shaft dynamics stay differentiable through omega = 0.
    - `coulomb_speed`: omega_c in rad/s, > 0, the width of that transition.
    - `max_voltage`: the supply voltage in V, > 0: |V| <= max_voltage is the control bound.
    """

    # Floats (or arrays) of the default float type; checked once, at construction (`__check_init__`), on concrete
    # values only: JAX rebuilds the module with tracers inside jit and grad, where no check runs.
    resistance: Array = eqx.field(converter=float_array)
    torque_constant: Array = eqx.field(converter=float_array)
    inertia: Array = eqx.field(converter=float_array)
    viscous_friction: Array = eqx.field(default=0.0, converter=float_array)
    coulomb_friction: Array = eqx.field(default=0.0, converter=float_array)
    coulomb_speed: Array = eqx.field(default=1.0, converter=float_array)
    max_voltage: Array = eqx.field(default=16.0, converter=float_array)

    def __check_init__(self):
        for name in ("resistance", "torque_constant", "inertia", "coulomb_speed", "max_voltage"):
            check_positive(f"DCMotor: {name}", getattr(self, name))
        check_nonnegative("DCMotor: viscous_friction", self.viscous_friction)
        check_nonnegative("DCMotor: coulomb_friction", self.coulomb_friction)

    @classmethod
    def from_kv(cls, kv_rpm_per_volt: float, resistance: float, inertia: float, **kwargs) -> DCMotor:
        """A motor from its velocity constant Kv in rev/min/V: `k = 60 / (2 pi Kv)` N m/A."""
        check_positive("DCMotor.from_kv: kv_rpm_per_volt", kv_rpm_per_volt)
        return cls(resistance, 60.0 / (2.0 * np.pi * kv_rpm_per_volt), inertia, **kwargs)

    def current(self, voltage: ArrayLike, omega: ArrayLike) -> Array:
        """Armature current `i = (V - k omega) / R` in A at voltage V (V) and shaft speed omega (rad/s)."""
        return (jnp.asarray(voltage) - self.torque_constant * jnp.asarray(omega)) / self.resistance

    def friction_torque(self, omega: ArrayLike) -> Array:
        """Friction torque `b omega + tau_c tanh(omega / omega_c)` in N m, opposing the rotation."""
        omega = jnp.asarray(omega)
        return self.viscous_friction * omega + self.coulomb_friction * jnp.tanh(omega / self.coulomb_speed)


class PowerFlows(eqx.Module):
    """The power flows of a thruster at one operating point (`Thruster.powers`), each of the broadcast shape of
    (V, n, v_a).

    **Fields:** `electrical` `V i` in W (< 0 when braking regeneratively); `copper` `i^2 R` in W; `friction`
    `tau_f omega` in W; `shaft` `Q omega` in W; `propulsive` `T v_a` in W; `dissipated` `Q omega - T v_a` in W
    (>= 0 for a passive propeller); `thrust` T in N; `current` i in A. At every instant
    `electrical = copper + friction + shaft + d/dt(J omega^2 / 2)`.
    """

    electrical: Array
    copper: Array
    friction: Array
    shaft: Array
    propulsive: Array
    dissipated: Array
    thrust: Array
    current: Array


class Thruster(eqx.Module):
    """A propeller on the shaft of a DC motor: shaft-speed dynamics, thrust, and every power flow.

    **Arguments:** `propeller` (a `Propeller`, either handedness), `motor` (a `DCMotor`; its `inertia` includes the
    propeller's, and the water's entrained inertia if known).
    """

    propeller: Propeller
    motor: DCMotor

    def __init__(self, propeller: Propeller, motor: DCMotor):
        if not isinstance(propeller, Propeller):
            raise TypeError(f"Thruster: propeller must be a Propeller, got {type(propeller).__name__}")
        if not isinstance(motor, DCMotor):
            raise TypeError(f"Thruster: motor must be a DCMotor, got {type(motor).__name__}")
        self.propeller = propeller
        self.motor = motor

    @classmethod
    def t200(
        cls,
        model: CoefficientModel,
        *,
        handedness: str = "right",
        correct: bool = True,
        rho: float = 1000.0,
        inertia: float = 2.0e-5,
        viscous_friction: float = 1.0e-5,
        max_voltage: float = 16.0,
        astern: bool = False,
    ) -> Thruster:
        """A Blue Robotics T200-class thruster: D = 76 mm and the DC-equivalent motor of its published bollard
        tests (Kv = 741 rev/min/V, R = 0.47 ohm), fresh water.

        With `correct=True` (the seed paper's Remark 1) the model's C_T and C_Q are scaled so that, at the 16 V
        full-throttle bollard point (n = 58.9 rev/s ahead, v_a = 0), the thrust is the measured 51.44 N and the
        propeller torque is what the motor delivers there, `k i - tau_f` at the measured 23.83 A. The rotor inertia
        and the friction are not published: the defaults (2e-5 kg m^2, 1e-5 N m s/rad, about 1 % of the torque at
        full speed) are estimates; pass measured values when you have them.

        With `astern=True` as well, the correction is asymmetric (`jaxprop.models.AsymmetricScaledModel`): the
        16 V full-throttle reverse point (n = -57.7 rev/s, 39.91 N, 24.30 A) is matched too, thrust and torque, so
        both bollard pulls are the measured ones whatever the reference model's astern/ahead ratio.
        """
        motor = DCMotor.from_kv(
            T200_KV_RPM_PER_V,
            T200_RESISTANCE,
            inertia,
            viscous_friction=viscous_friction,
            max_voltage=max_voltage,
        )
        hand = check_handedness(handedness)  # Propeller's own check and ValueError, typed for rotation_sign
        thruster = cls(Propeller(model, T200_DIAMETER, rho, handedness=hand), motor)
        if not correct:
            return thruster
        sign = rotation_sign(hand)

        def point(rating: dict[str, float], direction: float) -> tuple[float, float, float]:
            # Signed (n, T, Q) of a rated point; the motor's torque k i - tau_f is the propeller's at steady state.
            n = direction * sign * rating["n"]
            omega = float(angular_velocity(n))
            shaft = float(motor.torque_constant) * rating["current"] - abs(float(motor.friction_torque(omega)))
            return n, direction * rating["thrust"], direction * sign * shaft

        n_max, thrust, torque = point(T200_BOLLARD_16V, 1.0)
        if not astern:
            return thruster.with_bollard_correction(n_max, thrust, torque)
        n_rev, thrust_rev, torque_rev = point(T200_BOLLARD_16V_REVERSE, -1.0)
        p = thruster.propeller
        fitted = fit_bollard(
            p.model,
            [n_rev, n_max],
            [thrust_rev, thrust],
            diameter=float(p.diameter),
            rho=float(p.rho),
            handedness=p.handedness,
            torque=[torque_rev, torque],
        )
        return cls(Propeller(fitted.model, p.diameter, p.rho, p.handedness, p.origin_radius), motor)

    def with_bollard_correction(self, n_max: float, thrust: float, torque: float | None = None) -> Thruster:
        """This thruster with its propeller's C_T and C_Q scaled (the seed paper's Remark 1) so that at the shaft
        speed `n_max` (rev/s, signed: ahead for the propeller's handedness) and v_a = 0 it gives the bollard
        `thrust` (N) and, if given, `torque` (N m, signed like n_max). See `jaxprop.bollard_correction`."""
        p = self.propeller
        k_t, k_q = bollard_correction(
            p.model, float(p.diameter), n_max, thrust, torque, rho=float(p.rho), handedness=p.handedness
        )
        scaled = Propeller(ScaledModel(p.model, k_t, k_q), p.diameter, p.rho, p.handedness, p.origin_radius)
        return Thruster(scaled, self.motor)

    def voltage_for_thrust(self, thrust: ArrayLike, v_a: ArrayLike) -> ThrustSetpoint:
        """The steady state (voltage, current, shaft speed and powers, a `ThrustSetpoint`) that gives
        `thrust` (N) at advance speed `v_a` (m/s); see `voltage_for_thrust`."""
        return voltage_for_thrust(self, thrust, v_a)

    def shaft_acceleration(self, voltage: ArrayLike, n: ArrayLike, v_a: ArrayLike) -> Array:
        """dn/dt in rev/s^2 at motor voltage V (V), shaft speed n (rev/s) and advance speed v_a (m/s)."""
        return self.rates(voltage, n, v_a)[0]

    def powers(self, voltage: ArrayLike, n: ArrayLike, v_a: ArrayLike) -> PowerFlows:
        """Every power flow at (V, n, v_a), with the thrust and current: a `PowerFlows`."""
        return self.rates(voltage, n, v_a)[1]

    def rates(self, voltage: ArrayLike, n: ArrayLike, v_a: ArrayLike) -> tuple[Array, PowerFlows]:
        """`(dn/dt, powers)`: the shaft acceleration in rev/s^2 and the `PowerFlows` of `powers`, from one
        evaluation of the propeller (what a simulation step needs)."""
        m = self.motor
        omega = angular_velocity(n)
        current = m.current(voltage, omega)
        friction = m.friction_torque(omega)
        thrust, torque = self.propeller.thrust_torque(n, v_a)
        acceleration = (m.torque_constant * current - friction - torque) / (2.0 * jnp.pi * m.inertia)
        shaft = torque * omega
        propulsive = thrust * jnp.asarray(v_a)
        powers = PowerFlows(
            electrical=jnp.asarray(voltage) * current,
            copper=current * current * m.resistance,
            friction=friction * omega,
            shaft=shaft,
            propulsive=propulsive,
            dissipated=shaft - propulsive,
            thrust=thrust,
            current=current,
        )
        return acceleration, powers

    def rotor_energy(self, n: ArrayLike) -> Array:
        """Kinetic energy of the rotor `J omega^2 / 2` in J."""
        omega = angular_velocity(n)
        return 0.5 * self.motor.inertia * omega * omega

    def steady_speed(self, voltage: float, v_a: float = 0.0, tol: float = 1e-10) -> float:
        """The shaft speed n (rev/s) at which dn/dt = 0 for a constant voltage and advance speed, by bisection
        between 0 and the no-load speed V / k (the propeller torque opposes the motor in between)."""
        omega_free = float(voltage) / float(self.motor.torque_constant)
        lo, hi = sorted((0.0, omega_free / (2.0 * np.pi) * 1.01))

        def f(n: float) -> float:
            return float(self.shaft_acceleration(voltage, n, v_a))

        f_lo = f(lo)
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            f_mid = f(mid)
            if (f_mid > 0) == (f_lo > 0):
                lo, f_lo = mid, f_mid
            else:
                hi = mid
            if hi - lo < tol * max(1.0, abs(hi)):
                break
        return 0.5 * (lo + hi)


# ---------------------------------------------------------------------------------------------------------------
# The steady-state voltage for a thrust (the inverse thrust map of the propeller, then the motor's torque balance)
# ---------------------------------------------------------------------------------------------------------------


class ThrustSetpoint(JsonCodec, eqx.Module):
    """The steady state of a thruster that gives a demanded thrust (`voltage_for_thrust`). A pytree of arrays of
    the broadcast shape of (thrust, v_a); every field is signed as in docs/conventions.md.

    Fields:
        thrust: the demanded thrust T in N.
        v_a: the advance speed in m/s.
        shaft_speed: n in rev/s with `T(n, v_a) = thrust`.
        torque: the propeller torque Q in N m at (n, v_a).
        voltage: the motor voltage V in V at which dn/dt = 0: `V = k omega + R i`.
        current: the armature current i in A: `k i = Q + tau_f(omega)` (motor torque balances propeller torque and
            friction).
        electrical_power: `V i` in W drawn from the supply (< 0 when braking regeneratively).
        shaft_power: `Q omega` in W delivered to the propeller.
        copper_power: `i^2 R` in W; friction_power: `tau_f omega` in W. `electrical = copper + friction + shaft`.
        within_limit: True where `|V| <= max_voltage` of the motor (the setpoint is reachable).
    """

    thrust: Array
    v_a: Array
    shaft_speed: Array
    torque: Array
    voltage: Array
    current: Array
    electrical_power: Array
    shaft_power: Array
    copper_power: Array
    friction_power: Array
    within_limit: Array


def voltage_for_thrust(thruster: Thruster, thrust: ArrayLike, v_a: ArrayLike) -> ThrustSetpoint:
    """The steady-state motor voltage, current and powers at which `thruster` gives `thrust` (N) at advance speed
    `v_a` (m/s).

    `n = shaft_speed(thruster.propeller, thrust, v_a)`, then the torque balance of docs/conventions.md with
    dn/dt = 0: `k i = Q(n, v_a) + tau_f(omega)` and `V = k omega + R i`. Broadcasts, and works under `jit`, `vmap`
    and `grad` like `shaft_speed` (the same refusals and the same convention at thrust = v_a = 0, where the
    derivatives of n are 0). The voltage is not clipped: `within_limit` says whether `|V| <= max_voltage`.
    """
    if not isinstance(thruster, Thruster):
        raise TypeError(f"voltage_for_thrust: thruster must be a Thruster, got {type(thruster).__name__}")
    prop, motor = thruster.propeller, thruster.motor
    n = shaft_speed(prop, thrust, v_a)
    thrust = jnp.broadcast_to(jnp.asarray(thrust, n.dtype), n.shape)
    v_a = jnp.broadcast_to(jnp.asarray(v_a, n.dtype), n.shape)
    omega = angular_velocity(n)
    torque = prop.torque(n, v_a)
    friction = motor.friction_torque(omega)
    current = (torque + friction) / motor.torque_constant
    voltage = motor.torque_constant * omega + motor.resistance * current
    return ThrustSetpoint(
        thrust=thrust,
        v_a=v_a,
        shaft_speed=n,
        torque=torque,
        voltage=voltage,
        current=current,
        electrical_power=voltage * current,
        shaft_power=torque * omega,
        copper_power=current * current * motor.resistance,
        friction_power=friction * omega,
        within_limit=jnp.abs(voltage) <= motor.max_voltage,
    )
