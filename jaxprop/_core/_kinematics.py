"""Four-quadrant kinematics: section speed, advance angle, advance ratio, quadrants, pitch angle.

Conventions (docs/conventions.md): SI units, n in rev/s (signed, positive clockwise seen from behind), v_a in m/s
(positive when the vessel moves ahead), angles in radians. For a right-handed propeller
`v_p = 0.7 pi n D`, `beta = atan2(v_a, v_p)`; for a left-handed one `beta = atan2(v_a, -v_p)`.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ._conventions import BLADE_SPEED_FACTOR, QUADRANT_NAMES, Handedness, check_handedness, rotation_sign
from ._numerics import Array, is_host_value


def angular_velocity(n: ArrayLike) -> Array:
    """Shaft angular velocity `omega = 2 pi n` in rad/s, from the shaft speed n in rev/s."""
    return 2.0 * jnp.pi * jnp.asarray(n)


def section_speed(n: ArrayLike, diameter: ArrayLike) -> Array:
    """Tangential speed of the 0.7 R blade section, `v_p = 0.7 pi n D` in m/s (signed like n)."""
    return BLADE_SPEED_FACTOR * jnp.asarray(n) * jnp.asarray(diameter)


def flow_speed_squared(n: ArrayLike, v_a: ArrayLike, diameter: ArrayLike) -> Array:
    """`r^2 = v_a^2 + v_p^2` in m^2/s^2: the squared inflow speed of the 0.7 R section."""
    v_p = section_speed(n, diameter)
    return jnp.asarray(v_a) ** 2 + v_p**2


def section_components(
    n: ArrayLike, v_a: ArrayLike, diameter: ArrayLike, handedness: Handedness = "right"
) -> tuple[Array, Array]:
    """The section velocity `(x, y) = (s v_p, v_a)` whose polar angle is beta, with s = +1 right-handed, -1 left.

    Every four-quadrant quantity is a function of these two components: `beta = atan2(y, x)`, `r^2 = x^2 + y^2`.
    """
    sign = rotation_sign(check_handedness(handedness))
    return sign * section_speed(n, diameter), jnp.asarray(v_a)


def polar_unit(x: ArrayLike, y: ArrayLike) -> tuple[Array, Array, Array]:
    """`(r^2, cos(beta), sin(beta))` of the vector (x, y), safe for autodiff at and near the origin and free of
    overflow far from it.

    `cos(beta) = x / r` and `sin(beta) = y / r` need no transcendental function; they are formed from (x, y) scaled
    by a power of two (`scaled_components`), so the direction stays exact where `r^2 = x^2 + y^2` overflows (r^2 is
    then inf, its true value rounded). Inside the origin disk (`origin_disk`: r^2 at most the square root of the
    smallest normal number, about 1.5e-154 in float64, 1.1e-19 in float32) the direction is set to beta = 0 through
    the double-`where` pattern, so that values, gradients and Hessians stay finite; the coefficient models multiply
    by r^2 set to 0 there, so that every model is 0 with all derivatives 0 at the origin (docs/conventions.md,
    "The origin").
    """
    r2, inside, _, u, v = scaled_components(x, y)
    # Second `where`: the value inside the disk is a fixed direction (beta = 0), with zero derivative.
    inv_rho = 1.0 / jnp.sqrt(jnp.where(inside, 1.0, u * u + v * v))
    return r2, jnp.where(inside, 1.0, u * inv_rho), jnp.where(inside, 0.0, v * inv_rho)


def origin_disk(r2: ArrayLike) -> Array:
    """True inside the origin disk, `r^2 <= sqrt(tiny)` (tiny: the smallest normal number of r2's dtype).

    There the direction of (x, y) is not resolved: third derivatives of x / r would overflow. Every coefficient
    model returns thrust and torque 0, with zero derivatives of every order, inside it. NaN is outside (it
    propagates).
    """
    r2 = jnp.asarray(r2)
    return r2 <= jnp.sqrt(jnp.finfo(r2.dtype).tiny)


def scaled_components(x: ArrayLike, y: ArrayLike) -> tuple[Array, Array, Array, Array, Array]:
    """`(r^2, inside, k, u, v)`: `r^2 = x^2 + y^2` (inf where it overflows), the origin disk mask (`origin_disk`), and
    `(u, v) = k (x, y)` with k a power of two: 1 wherever r^2 is finite, 2^-520 (float64; 2^-72 in float32) where
    it overflows. `u^2 + v^2` is then finite and of order at least 2^-17 where scaled, so `k / sqrt(u^2 + v^2)` is
    1/r and `(u, v) / sqrt(u^2 + v^2)` the direction, exactly resolved in either case.

    k is a constant in each of the two regimes (one `where` between constants: no division and nothing that XLA
    would materialise), and it carries no derivative: quantities
    built from it are homogeneous of degree 0 in k.
    """
    x = jnp.asarray(x)
    y = jnp.asarray(y)
    r2 = x * x + y * y
    k = jnp.where(r2 == jnp.inf, jnp.asarray(overflow_scale(r2.dtype), r2.dtype), 1.0)
    return r2, origin_disk(r2), k, k * x, k * y


def overflow_scale(dtype) -> float:
    """The power of two `scaled_components` multiplies (x, y) by where r^2 overflows: 2^-(maxexp/2 + 8) (2^-520 in
    float64, 2^-72 in float32). The largest component, below 2^maxexp, scales below 2^(maxexp/2 - 8), so its
    square is finite."""
    return 2.0 ** -(int(jnp.finfo(dtype).maxexp) // 2 + 8)


def advance_angle(n: ArrayLike, v_a: ArrayLike, diameter: ArrayLike, handedness: Handedness = "right") -> Array:
    """Advance angle beta in radians, in (-pi, pi], of the 0.7 R section.

    Right-handed: `atan2(v_a, 0.7 pi n D)`; left-handed: `atan2(v_a, -0.7 pi n D)` (equal, modulo 2 pi, to the seed
    paper's `pi - atan2(v_a, v_p)`). At n = v_a = 0 the angle is undefined; this returns 0 there, with a zero
    gradient (double `where`), instead of NaN.
    """
    x, y = section_components(n, v_a, diameter, handedness)
    at_origin = (x == 0) & (y == 0)
    return jnp.where(at_origin, 0.0, jnp.arctan2(jnp.where(at_origin, 0.0, y), jnp.where(at_origin, 1.0, x)))


def advance_ratio(n: ArrayLike, v_a: ArrayLike, diameter: ArrayLike) -> Array:
    """Advance ratio `J = v_a / (n D)` (dimensionless). Infinite at n = 0: use beta in four quadrants."""
    return jnp.asarray(v_a) / (jnp.asarray(n) * jnp.asarray(diameter))


def advance_ratio_from_angle(beta: ArrayLike) -> Array:
    """`J = 0.7 pi tan(beta)` (the seed paper's eq. 10, with its typo 0.7 R corrected to 0.7 pi)."""
    return BLADE_SPEED_FACTOR * jnp.tan(jnp.asarray(beta))


def angle_from_advance_ratio(J: ArrayLike) -> Array:
    """The advance angle `beta = atan(J / (0.7 pi))` in (-pi/2, pi/2) of the n > 0 branch (right-handed).

    The other branch of the double cover, n < 0, is `beta + pi`. Host numbers (Python, NumPy) give a NumPy value,
    computed without a JAX dispatch (a user's table is converted on the host, compiling nothing).
    """
    if is_host_value(J):
        return np.arctan(np.asarray(J, dtype=float) / BLADE_SPEED_FACTOR)  # pyright: ignore[reportReturnType]
    return jnp.arctan(jnp.asarray(J) / BLADE_SPEED_FACTOR)


def wrap_angle(beta: ArrayLike) -> Array:
    """beta wrapped into [0, 2 pi)."""
    return jnp.mod(jnp.asarray(beta), 2.0 * jnp.pi)


def quadrant(beta: ArrayLike) -> Array:
    """Quadrant number 1-4 of the advance angle: 1 ahead [0, 90) deg, 2 crash back [90, 180), 3 back [180, 270),
    4 crash ahead [270, 360). See `QUADRANT_NAMES` for the names."""
    q = jnp.floor(wrap_angle(beta) / (0.5 * jnp.pi)).astype(jnp.int32)
    # Rounding can put 2 pi - tiny onto 2 pi itself: keep it in quadrant 4.
    return jnp.clip(q, 0, 3) + 1


def quadrant_name(beta: float) -> str:
    """Name of the quadrant of a scalar advance angle: "ahead", "crash back", "back" or "crash ahead"."""
    return QUADRANT_NAMES[int(quadrant(beta))]


def pitch_angle_from_ratio(pitch_ratio: ArrayLike) -> Array:
    """Pitch angle `phi = atan(P/D / pi)` in radians, from the pitch ratio (the seed paper's eq. 6). Host numbers
    (Python, NumPy) give a NumPy value, computed without a JAX dispatch."""
    if is_host_value(pitch_ratio):
        return np.arctan(np.asarray(pitch_ratio, dtype=float) / np.pi)  # pyright: ignore[reportReturnType]
    return jnp.arctan(jnp.asarray(pitch_ratio) / jnp.pi)


def pitch_ratio_from_angle(pitch_angle: ArrayLike) -> Array:
    """Pitch ratio `P/D = pi tan(phi)` from the pitch angle in radians (the seed paper's eq. 6)."""
    return jnp.pi * jnp.tan(jnp.asarray(pitch_angle))
