"""A propeller: a coefficient model with a diameter, a water density and a handedness.

Conventions (docs/conventions.md): n in rev/s, positive clockwise seen from behind; v_a in m/s, positive when the
vessel moves ahead; T in N, positive pushing the vessel ahead; Q in N m about the shaft axis (right-hand rule, same
axis as n), so the shaft power drawn from the motor is `P = 2 pi n Q`. Right-handed (ahead rotation n > 0):
`T = 0.5 rho C_T(beta) r^2 A`, `Q = 0.5 rho C_Q(beta) r^2 A D`, `beta = atan2(v_a, 0.7 pi n D)`. Left-handed
(ahead rotation n < 0): the same curves with `beta = atan2(v_a, -0.7 pi n D)` and `Q = -0.5 rho C_Q r^2 A D`.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import (
    TORQUE_ARM,
    Array,
    Handedness,
    angular_velocity,
    check_handedness,
    check_positive,
    origin_disk,
    polar_unit,
    rotation_sign,
    safe_ratio,
    section_components,
)
from ..models import CoefficientModel, thrust_torque_to_lift_drag_cs, value_hash
from ._batch import thrust_torque_batch


class Propeller(eqx.Module):
    """Thrust, torque, power and efficiency of a propeller in all four quadrants.

    All methods broadcast over `n` and `v_a`, work under `jit`, `vmap`, `grad` and `hessian`, and are finite with
    finite derivatives everywhere, the origin n = v_a = 0 included (value, gradient and Hessian 0 there, for every
    model: docs/conventions.md, "The origin"); where T or Q overflow they are +-inf with the right sign. Bound
    methods are pytrees and hashable by value, so `jax.jit(prop.thrust)` works (the propeller's arrays are then
    compile-time constants; pass the propeller as an argument of `eqx.filter_jit` to trace them instead). No
    transcendental function is evaluated per point: the direction of the section inflow is taken from
    `(v_p, v_a) / r` directly.

    **Arguments:**

    - `model`: a `CoefficientModel` (`FourierModel`, `HModel`, `LModel`).
    - `diameter`: D in m, > 0.
    - `rho`: water density in kg/m^3, > 0 (default 1025, sea water).
    - `handedness`: "right" (ahead rotation n > 0, the default and every Wageningen data set) or "left".
    - `origin_radius`: epsilon in m/s, default 0 (off). With epsilon > 0, T and Q are multiplied by
      `r^2 / (r^2 + epsilon^2)`, r the section inflow speed: homogeneous of degree 4 near the origin instead of 2,
      so C^2 there (for optimisers that need C^2 everywhere). The change is at most `|T| epsilon^2 / (r^2 + epsilon^2)`:
      below 1 % of T where r > 10 epsilon. Power balance and passivity are scaled by the same positive factor.
    """

    model: CoefficientModel
    diameter: Array
    rho: Array
    handedness: Handedness = eqx.field(static=True)
    origin_radius: float = eqx.field(static=True)

    def __init__(
        self,
        model: CoefficientModel,
        diameter: ArrayLike,
        rho: ArrayLike = 1025.0,
        handedness: Handedness = "right",
        origin_radius: float = 0.0,
    ):
        if not isinstance(model, CoefficientModel):
            raise TypeError(f"Propeller: model must be a CoefficientModel, got {type(model).__name__}")
        check_positive("Propeller: diameter", diameter)
        check_positive("Propeller: rho", rho)
        self.model = model
        self.diameter = jnp.asarray(diameter, dtype=float)
        self.rho = jnp.asarray(rho, dtype=float)
        self.handedness = check_handedness(handedness)
        if not (np.isfinite(origin_radius) and origin_radius >= 0):
            raise ValueError(f"Propeller: origin_radius must be finite and >= 0, got {origin_radius}")
        self.origin_radius = float(origin_radius)

    def smoothed(self, origin_radius: float) -> Propeller:
        """The same propeller made C^2 at the origin with smoothing radius `origin_radius` (m/s); see the class."""
        return Propeller(self.model, self.diameter, self.rho, self.handedness, origin_radius)

    def __hash__(self) -> int:
        return value_hash(self)

    def _scale(self, r2: Array) -> Array:
        """`0.5 rho A`, times the origin smoothing factor `r^2 / (r^2 + epsilon^2)` if epsilon > 0."""
        scale = 0.5 * self.rho * self.disk_area
        if self.origin_radius > 0:
            # Where r^2 overflowed the factor is 1 (inf / inf would be NaN); the product is then +-inf as without
            # smoothing. The double where keeps the derivative of the unused branch finite.
            inf = jnp.isinf(r2)
            safe = jnp.where(inf, 1.0, r2)
            scale = scale * jnp.where(inf, 1.0, safe / (safe + self.origin_radius**2))
        return scale

    @property
    def disk_area(self) -> Array:
        """`A = pi D^2 / 4` in m^2."""
        return 0.25 * jnp.pi * self.diameter**2

    def _polar(self, n: ArrayLike, v_a: ArrayLike) -> tuple[Array, Array, Array]:
        x, y = section_components(n, v_a, self.diameter, self.handedness)
        return polar_unit(x, y)

    def thrust_torque(self, n: ArrayLike, v_a: ArrayLike) -> tuple[Array, Array]:
        """Thrust T in N and torque Q in N m at shaft speed n (rev/s) and advance speed v_a (m/s)."""
        x, y = section_components(n, v_a, self.diameter, self.handedness)
        # (r^2 C_T, r^2 C_Q) in one pass where the model has such a form (H, L), through (cos, sin) otherwise.
        a_t, a_q = self.model.scaled_coefficients(x, y)
        # r^2 is only needed (and computed) for the origin smoothing; XLA drops it otherwise.
        scale = self._scale(x * x + y * y)
        thrust = scale * a_t
        torque = rotation_sign(self.handedness) * scale * self.diameter * a_q
        return thrust, torque

    def thrust_torque_batch(
        self, n: ArrayLike, v_a: ArrayLike, out: tuple[Array, Array] | None = None
    ) -> tuple[Array, Array]:
        """`thrust_torque` for large batches (10^7 points and more): compiled, written into the donated buffers `out`.

        The recommended path for repeated large calls: `out` None gives fresh outputs; pass the previous `(T, Q)` (same
        shape and dtype) as `out` and the new ones are written into its buffers, which are deleted. A plain
        `jax.jit(lambda n, v: prop.thrust_torque(n, v))` allocates fresh outputs on every call, and above 32 MiB per
        output (4 Mi float64 points) their first touch page-faults every 4 KiB page: 10^7 points then ran at
        a third to a half of the rate of 10^6 (docs/performance.md, "Large single calls"). The values of a jitted
        `thrust_torque`; under `jit`, `grad` or `vmap` it is `thrust_torque`. About 0.15 ms of Python per call: for
        small batches call `thrust_torque` inside your own `jit`. See `jaxprop.propeller.thrust_torque_batch`.
        """
        return thrust_torque_batch(self, n, v_a, out)

    def thrust(self, n: ArrayLike, v_a: ArrayLike) -> Array:
        """Thrust T in N."""
        return self.thrust_torque(n, v_a)[0]

    def torque(self, n: ArrayLike, v_a: ArrayLike) -> Array:
        """Torque Q in N m (about the shaft axis, right-hand rule)."""
        return self.thrust_torque(n, v_a)[1]

    def power(self, n: ArrayLike, v_a: ArrayLike) -> Array:
        """Shaft power `P = 2 pi n Q` in W drawn from the motor (> 0 when the motor drives the propeller)."""
        omega = angular_velocity(n)
        torque = self.torque(n, v_a)
        # At n = 0 the power is 0 even where Q overflowed (0 * inf would be NaN).
        return jnp.where((omega == 0) & jnp.isinf(torque), 0.0, omega * torque)

    def passivity_margin(self, n: ArrayLike, v_a: ArrayLike) -> Array:
        """`T v_a - Q omega` in W: propulsive power minus shaft power, <= 0 for a passive propeller (eq. 14).

        Minus the power dissipated in the water. For any coefficient model it equals
        `-0.5 rho A r^3 c_D(beta)` (docs/derivations.md, "Power balance and passivity"), see `dissipated_power`.
        """
        thrust, torque = self.thrust_torque(n, v_a)
        p_out = thrust * jnp.asarray(v_a)
        p_in = torque * angular_velocity(n)
        # Where T or Q overflowed, inf - inf would be NaN: the closed form overflows to the right infinity instead.
        overflow = jnp.isinf(p_out) | jnp.isinf(p_in)
        return jnp.where(overflow, -self.dissipated_power(n, v_a), p_out - p_in)

    def dissipated_power(self, n: ArrayLike, v_a: ArrayLike) -> Array:
        """`0.5 rho A r^3 c_D(beta)` in W, from the drag coefficient: equal to `-passivity_margin(n, v_a)`."""
        r2, cos_b, sin_b = self._polar(n, v_a)
        c_t, c_q = self.model.coefficients_cs(cos_b, sin_b)
        c_d = thrust_torque_to_lift_drag_cs(c_t, c_q, cos_b, sin_b)[1]
        # 0 inside the origin disk, like T and Q; r^3 through a safe square root: sqrt has no derivative at 0
        # (double `where`). (r^2 r) c_D: overflows only where the result does.
        r2 = jnp.where(origin_disk(r2), 0.0, r2)
        positive = r2 > 0
        r = jnp.where(positive, jnp.sqrt(jnp.where(positive, r2, 1.0)), 0.0)
        return self._scale(r2) * (r2 * r) * c_d

    def efficiency(self, n: ArrayLike, v_a: ArrayLike) -> Array:
        """Four-quadrant efficiency `eta = T v_a / (Q omega)` (the seed paper's eq. 13), dimensionless.

        Where the shaft power `Q omega` is exactly 0 the ratio is not defined; this returns there the IEEE limit
        `+-inf` with the sign of `T v_a`, and 0 where `T v_a` is 0 as well (no power flows, e.g. at n = v_a = 0).
        Gradients are 0 at those points (double `where`), never NaN. eta < 1 where the motor drives the
        propeller and eta > 1 in windmilling for a passive model.

        Evaluated as `sin(beta) C_T / (TORQUE_ARM cos(beta) C_Q)` (= `T v_a / (Q omega)`, whose common factor
        `0.5 rho A r^3` and origin smoothing cancel): a function of the direction only, so nothing underflows near
        the origin (`T v_a` and `Q omega` are of order r^3 there, and the derivatives of their ratio divide by
        `(Q omega)^2`: NaN in float32 at r ~ 1e-10 before). Inside the origin disk the direction is beta = 0, so
        eta = 0 with zero derivatives.
        """
        _, cos_b, sin_b = self._polar(n, v_a)
        c_t, c_q = self.model.coefficients_cs(cos_b, sin_b)
        return safe_ratio(sin_b * c_t, TORQUE_ARM * cos_b * c_q)


def bollard_correction(
    model: CoefficientModel,
    diameter: float,
    n_max: float,
    thrust: float,
    torque: float | None = None,
    rho: float = 1025.0,
    handedness: Handedness = "right",
) -> tuple[float, float]:
    """Correction factors `(k_T, k_Q)` that make `model` produce the manufacturer's bollard thrust `thrust` (N) and
    torque `torque` (N m) at the maximum shaft speed `n_max` (rev/s, signed: the ahead direction of `handedness`)
    and v_a = 0 (Häusler et al. 2013, Remark 1). `k_Q = 1` if no torque is given. Apply them with
    `ScaledModel(model, k_T, k_Q)`. Every argument must be finite; errors name the argument."""
    for name, value in (("diameter", diameter), ("n_max", n_max), ("thrust", thrust), ("torque", torque), ("rho", rho)):
        if value is not None and (isinstance(value, bool) or not np.isfinite(value)):
            raise ValueError(f"bollard_correction: {name} must be a finite number, got {value!r}")
    if n_max == 0:
        raise ValueError("bollard_correction: n_max must be nonzero (the shaft speed of the bollard measurement)")
    prop = Propeller(model, diameter, rho, handedness=handedness)
    t, q = (float(x) for x in prop.thrust_torque(n_max, 0.0))
    if t == 0 or (torque is not None and q == 0):
        raise ValueError("bollard_correction: the model gives zero bollard thrust or torque at n_max")
    k_t = thrust / t
    k_q = 1.0 if torque is None else torque / q
    if not (k_t > 0 and k_q > 0):
        raise ValueError(
            f"bollard_correction: the measured bollard values have the opposite sign of the model's "
            f"(model T = {t:.4g} N, Q = {q:.4g} N m at n = {n_max} rev/s); check n_max's sign and the handedness"
        )
    return k_t, k_q
