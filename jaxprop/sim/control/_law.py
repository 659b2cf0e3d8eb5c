"""The control law of `jaxprop.sim.control`: the speed reference (`SpeedProfile`), the PI controller with model-based
feed-forward (`SpeedController`), the smooth saturation (`soft_limit`) and the thrust allocator built on the inverse
thrust map (`ThrustAllocator`) (`jaxprop.sim.control` docstring, "Closed loop")."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import Array, check_finite, check_nonnegative, check_positive
from ...propeller import check_invertible
from .._thruster import Thruster, ThrustSetpoint, voltage_for_thrust
from .._vehicle import _check_thrusters

# ---------------------------------------------------------------------------------------------------------------
# Reference, controller, allocation
# ---------------------------------------------------------------------------------------------------------------


def _smootherstep(x: Array) -> tuple[Array, Array]:
    """`(s, ds/dx)` of the quintic 6x^5 - 15x^4 + 10x^3 on [0, 1], 0 before and 1 after: C^2 in x."""
    x = jnp.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0), 30.0 * x * x * (x - 1.0) * (x - 1.0)


class SpeedProfile(eqx.Module):
    """A reference surge speed: 0 until `start`, up to `speed` over `rise`, held for `hold`, back to 0 over
    `fall` (times in s, speed in m/s, signed). Each transition is the quintic smootherstep, so the reference is C^2
    in time and its acceleration is continuous (what a feed-forward and an adaptive step-size controller want).
    """

    speed: Array
    start: Array
    rise: Array
    hold: Array
    fall: Array

    def __init__(
        self,
        speed: ArrayLike = 1.0,
        start: ArrayLike = 0.5,
        rise: ArrayLike = 3.0,
        hold: ArrayLike = 3.0,
        fall: ArrayLike = 3.0,
    ):
        check_finite("SpeedProfile: speed", speed)
        check_nonnegative("SpeedProfile: start", start)
        check_positive("SpeedProfile: rise", rise)
        check_nonnegative("SpeedProfile: hold", hold)
        check_positive("SpeedProfile: fall", fall)
        self.speed, self.start, self.rise, self.hold, self.fall = (
            jnp.asarray(v, dtype=float) for v in (speed, start, rise, hold, fall)
        )

    @property
    def end(self) -> Array:
        """The time in s at which the reference is back to 0."""
        return self.start + self.rise + self.hold + self.fall

    def __call__(self, t: ArrayLike) -> tuple[Array, Array]:
        """`(u_ref, du_ref/dt)` at time t (s): the reference speed in m/s and its acceleration in m/s^2."""
        t = jnp.asarray(t)
        up, dup = _smootherstep((t - self.start) / self.rise)
        down, ddown = _smootherstep((t - self.start - self.rise - self.hold) / self.fall)
        return self.speed * (up - down), self.speed * (dup / self.rise - ddown / self.fall)


class SpeedController(eqx.Module):
    """A PI speed controller with a model-based feed-forward: the total thrust demand in N,

        T_d = kp e + ki integral(e dt) + kff ((m + X_a) du_ref/dt + X(u_ref)),      e = u_ref - u,

    X the vehicle's drag force (`SurgeVehicle.drag_force`). **Arguments** (all differentiable): `kp` in N s/m,
    `ki` in N/m, `kff` dimensionless (1: the full feed-forward, 0: none).
    """

    kp: Array
    ki: Array
    kff: Array

    def __init__(self, kp: ArrayLike = 200.0, ki: ArrayLike = 100.0, kff: ArrayLike = 1.0):
        for name, value in (("kp", kp), ("ki", ki), ("kff", kff)):
            check_finite(f"SpeedController: {name}", value)
        self.kp, self.ki, self.kff = (jnp.asarray(v, dtype=float) for v in (kp, ki, kff))

    def thrust(self, error: ArrayLike, integral: ArrayLike, feedforward: ArrayLike) -> Array:
        """The thrust demand in N from the speed error e (m/s), its integral (m) and the feed-forward force (N)."""
        return self.kp * error + self.ki * integral + self.kff * feedforward


def soft_limit(value: ArrayLike, limit: ArrayLike, order: int = 8) -> Array:
    """A smooth saturation: `value / (1 + |value / limit|^order)^(1 / order)`, odd, increasing, within
    `(-limit, limit)`, C-infinity (order even), with slope 1 at 0 and slope `(1 + |x|^order)^(-1 - 1/order)` > 0
    everywhere (gradients never vanish). Order 8 keeps the value within 0.05 % of the input up to half the limit
    (tanh: 7.6 %) and gives 0.917 limit at the limit. Units those of `value` and `limit` (V for a voltage)."""
    if not (isinstance(order, int) and order >= 2 and order % 2 == 0):
        raise ValueError(f"soft_limit: order must be an even integer >= 2, got {order!r}")
    value = jnp.asarray(value)
    limit = jnp.asarray(limit)
    x = value / limit
    a = jnp.abs(x)
    small = a <= 1.0
    # For |x| > 1 the same expression divided through by |x| (no overflow of |x|^order for huge inputs).
    a_small = jnp.where(small, a, 1.0)
    a_large = jnp.where(small, 1.0, a)
    inside = x / (1.0 + a_small**order) ** (1.0 / order)
    outside = jnp.sign(x) / (a_large ** (-order) + 1.0) ** (1.0 / order)
    return limit * jnp.where(small, inside, outside)


class _Constant:
    """A value that jit treats as part of the program (hashed by identity), so that its arrays stay concrete."""

    def __init__(self, value: Any):
        self.value = value

    def __hash__(self) -> int:
        return id(self)

    def __eq__(self, other: object) -> bool:
        return self is other


class ThrustAllocator(eqx.Module):
    """Shares a total thrust demand among thrusters and turns each share into a motor voltage, through the inverse
    thrust map: the steady-state voltage that gives the share at the thruster's advance speed
    (`jaxprop.sim.voltage_for_thrust`), smoothly limited to the motor's `max_voltage` (`soft_limit`).

    **Arguments:** `thrusters` (the allocator's model of the thrusters; each propeller must be invertible, checked
    now: a ValueError names the model otherwise), `shares` (M,) the fraction of the demand each thruster gives
    (default equal; they must sum to 1), `order` the order of `soft_limit`.

    The thrusters are held as constants of the compiled program, not as pytree leaves: the inverse's monotonicity
    check then runs once on the host (cached) instead of inside every evaluation, and gradients flow through the
    demand and the advance speed (by the implicit function theorem) but not into these thrusters' parameters.
    Compiled programs are cached per allocator object: reuse one allocator (`eqx.tree_at` on a `ClosedLoop` keeps
    it) rather than building equal ones.
    """

    _thrusters: _Constant = eqx.field(static=True)
    shares: Array
    order: int = eqx.field(static=True)

    def __init__(
        self, thrusters: Sequence[Thruster], shares: ArrayLike | Sequence[float] | None = None, order: int = 8
    ):
        thrusters = _check_thrusters(thrusters)
        for i, t in enumerate(thrusters):
            try:
                check_invertible(t.propeller)
            except ValueError as error:
                raise ValueError(f"ThrustAllocator: thruster {i}: {error}") from None
        count = len(thrusters)
        if shares is None:
            shares = np.full(count, 1.0 / count)
        shares_np = np.asarray(shares, dtype=float)
        if shares_np.shape != (count,):
            raise ValueError(f"ThrustAllocator: shares must have shape ({count},), got {shares_np.shape}")
        check_finite("ThrustAllocator: shares", shares_np)
        if abs(float(np.sum(shares_np)) - 1.0) > 1e-9:
            raise ValueError(f"ThrustAllocator: shares must sum to 1, got {shares_np.tolist()}")
        soft_limit(0.0, 1.0, order)  # validates order
        self._thrusters = _Constant(thrusters)
        self.shares = jnp.asarray(shares_np)
        self.order = order

    @property
    def thrusters(self) -> tuple[Thruster, ...]:
        return self._thrusters.value

    def setpoints(self, thrust: ArrayLike, v_a: ArrayLike) -> list[ThrustSetpoint]:
        """The unsaturated steady state of each thruster (`ThrustSetpoint`) for the total demand `thrust` (N) at
        the advance speeds `v_a` (M,) in m/s."""
        v_a = jnp.broadcast_to(jnp.asarray(v_a, dtype=float), self.shares.shape)
        # The inverse looks its (concrete) model up in a host-side cache; two distinct but equal models make that
        # lookup compare them with `==`, which under a trace gives a tracer, not a bool. Evaluating what depends on
        # constants only eagerly (the traced demand is still traced) keeps that comparison concrete.
        with jax.ensure_compile_time_eval():
            return [voltage_for_thrust(t, self.shares[i] * thrust, v_a[i]) for i, t in enumerate(self.thrusters)]

    def __call__(self, thrust: ArrayLike, v_a: ArrayLike) -> Array:
        """The motor voltages (M,) in V for the total thrust demand `thrust` (N) at the advance speeds `v_a` (M,)
        in m/s: each thruster's steady-state voltage for its share, through `soft_limit` at its `max_voltage`."""
        setpoints = self.setpoints(thrust, v_a)
        return jnp.stack(
            [
                soft_limit(s.voltage, t.motor.max_voltage, self.order)
                for s, t in zip(setpoints, self.thrusters, strict=True)
            ]
        )
