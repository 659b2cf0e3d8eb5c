"""Hull interaction around a propeller: the wake fraction w and the thrust deduction t (docs/conventions.md, "Hull
interaction").

A propeller behind a hull works in the hull's wake: it sees the advance speed `v_a = (1 - w) u`, u the ship's speed
through the water (m/s, > 0 ahead), and the hull feels only `T_eff = (1 - t) T` of its thrust T (the propeller's
suction raises the hull's resistance by `t T`). Both are dimensionless, usually 0.1-0.4 for single screws; negative
values (a propeller in accelerated flow) are allowed. The wake may depend on the operating point through the
ship-speed advance angle `beta_s = atan2(u, 0.7 pi n D)` (the propeller's own beta needs v_a, hence w itself): give
a callable `wake(beta_s) -> w` (radians in, JAX-traceable) instead of a constant.
"""

from __future__ import annotations

from collections.abc import Callable

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import Array, Handedness, advance_angle, check_finite, concrete_value
from ._propeller import Propeller

#: Accepted constants: -1 < w, t < 1 (w = 1 would stop the inflow, t = 1 cancel the thrust).
LIMIT = 1.0


def _fraction(name: str, value: ArrayLike) -> Array:
    # Every concrete value is checked, a JAX array as much as a float; only a tracer (inside jit) passes unchecked.
    check_finite(f"HullInteraction: {name}", value)
    array = concrete_value(value)
    if array is not None and not np.all(np.abs(array) < LIMIT):
        raise ValueError(f"HullInteraction: {name} must be from -1 to 1 (exclusive), got {array}")
    return jnp.asarray(value, dtype=float)


class HullInteraction(eqx.Module):
    """Wake fraction and thrust deduction of a propeller behind a hull.

    **Arguments:**

    - `wake`: the wake fraction w, a constant (dimensionless, -1 < w < 1), or a callable `w(beta_s)` of the
      ship-speed advance angle `beta_s = atan2(u, 0.7 pi n D)` in radians (right-handed; left-handed with -n), whose
      values must lie in (-1, 1); it is kept as `wake_function` (static), `wake` is then NaN.
    - `thrust_deduction`: t, a constant (dimensionless, -1 < t < 1).

    `advance_speed(...)` gives `v_a = (1 - w) u` (m/s), `effective_thrust(T) = (1 - t) T` (N), `thrust_torque(prop,
    n, u)` the pair (T_eff, Q) of a `Propeller` at shaft speed n (rev/s) and ship speed u (m/s), and
    `hull_efficiency` `eta_H = (1 - t) / (1 - w)` for a constant wake. Everything works under `jit`, `vmap`, `grad`.
    """

    wake: Array
    thrust_deduction: Array
    wake_function: Callable[[Array], Array] | None = eqx.field(static=True)

    def __init__(self, wake: ArrayLike | Callable[[Array], Array] = 0.0, thrust_deduction: ArrayLike = 0.0):
        # A callable is a static field (hashable, not traced): the module stays a pytree of arrays for jax.jit.
        self.wake_function = wake if callable(wake) else None
        self.wake = jnp.asarray(np.nan) if callable(wake) else _fraction("wake", wake)
        self.thrust_deduction = _fraction("thrust_deduction", thrust_deduction)

    def wake_fraction(self, n: ArrayLike, u: ArrayLike, diameter: ArrayLike, handedness: Handedness = "right") -> Array:
        """w at shaft speed n (rev/s), ship speed u (m/s) and propeller diameter D (m): the constant, or the
        callable at `beta_s = atan2(u, 0.7 pi n D)` (0 at n = u = 0)."""
        if self.wake_function is None:
            return jnp.broadcast_to(self.wake, jnp.broadcast_shapes(jnp.shape(n), jnp.shape(u), jnp.shape(self.wake)))
        w = jnp.asarray(self.wake_function(advance_angle(n, u, diameter, handedness)), dtype=float)
        # A wake function's values are known only here: one outside (-1, 1), or NaN, is an error (under jit too),
        # never a silent NaN or a reversed inflow.
        return eqx.error_if(w, ~(jnp.abs(w) < LIMIT), "HullInteraction: the wake function must return w in (-1, 1)")

    def advance_speed(self, n: ArrayLike, u: ArrayLike, diameter: ArrayLike, handedness: Handedness = "right") -> Array:
        """`v_a = (1 - w) u` in m/s."""
        return (1.0 - self.wake_fraction(n, u, diameter, handedness)) * jnp.asarray(u, dtype=float)

    def effective_thrust(self, thrust: ArrayLike) -> Array:
        """`T_eff = (1 - t) T` in N: the thrust the hull feels."""
        return (1.0 - self.thrust_deduction) * jnp.asarray(thrust, dtype=float)

    def thrust_torque(self, prop: Propeller, n: ArrayLike, u: ArrayLike) -> tuple[Array, Array]:
        """(T_eff in N, Q in N m) of `prop` at shaft speed n (rev/s) behind the hull moving at u (m/s)."""
        v_a = self.advance_speed(n, u, prop.diameter, prop.handedness)
        thrust, torque = prop.thrust_torque(n, v_a)
        return self.effective_thrust(thrust), torque

    @property
    def hull_efficiency(self) -> Array:
        """`eta_H = (1 - t) / (1 - w)` (dimensionless) for a constant wake: the effective power T_eff u over the
        thrust power T v_a."""
        if self.wake_function is not None:
            raise ValueError("HullInteraction: hull_efficiency needs a constant wake (this one depends on beta_s)")
        return (1.0 - self.thrust_deduction) / (1.0 - self.wake)
