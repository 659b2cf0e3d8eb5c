"""The base of `jaxprop.coefficients`: the frame rotation between (C_T, C_Q) and (c_L, c_D), the abstract
`CoefficientModel` every model derives from, and the lift and drag of any model over the angle of attack
(conventions in the `jaxprop.coefficients` module docstring)."""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import TORQUE_ARM, origin_disk, polar_unit

Array = jnp.ndarray

# ---------------------------------------------------------------------------------------------------------------
# The frame rotation: (C_T, (2/0.7) C_Q) is (c_L, c_D) rotated by beta.
# ---------------------------------------------------------------------------------------------------------------


def lift_drag_to_thrust_torque_cs(
    c_l: ArrayLike, c_d: ArrayLike, cos_b: ArrayLike, sin_b: ArrayLike
) -> tuple[Array, Array]:
    """`(C_T, C_Q)` from lift and drag coefficients, given cos and sin of the advance angle."""
    c_t = c_l * cos_b - c_d * sin_b
    c_q = (c_l * sin_b + c_d * cos_b) / TORQUE_ARM
    return jnp.asarray(c_t), jnp.asarray(c_q)


def thrust_torque_to_lift_drag_cs(
    c_t: ArrayLike, c_q: ArrayLike, cos_b: ArrayLike, sin_b: ArrayLike
) -> tuple[Array, Array]:
    """`(c_L, c_D)` from thrust and torque coefficients, given cos and sin of the advance angle."""
    tangential = TORQUE_ARM * c_q
    c_l = c_t * cos_b + tangential * sin_b
    c_d = -c_t * sin_b + tangential * cos_b
    return jnp.asarray(c_l), jnp.asarray(c_d)


def lift_drag_to_thrust_torque(c_l: ArrayLike, c_d: ArrayLike, beta: ArrayLike) -> tuple[Array, Array]:
    """`(C_T, C_Q)` from `(c_L, c_D)` at advance angle beta (radians)."""
    beta = jnp.asarray(beta)
    return lift_drag_to_thrust_torque_cs(c_l, c_d, jnp.cos(beta), jnp.sin(beta))


def thrust_torque_to_lift_drag(c_t: ArrayLike, c_q: ArrayLike, beta: ArrayLike) -> tuple[Array, Array]:
    """`(c_L, c_D)` from `(C_T, C_Q)` at advance angle beta (radians)."""
    beta = jnp.asarray(beta)
    return thrust_torque_to_lift_drag_cs(c_t, c_q, jnp.cos(beta), jnp.sin(beta))


# ---------------------------------------------------------------------------------------------------------------
# The base class, and the lift and drag of any model
# ---------------------------------------------------------------------------------------------------------------


def value_hash(module: eqx.Module) -> int:
    """Hash of a module by value: its tree structure (static fields included) and the bytes of its array leaves.

    `eqx.Module.__hash__` hashes the fields, and arrays are unhashable, so `jax.jit(model.coefficients)` or
    `jax.jit(prop.thrust)` (a bound method is an `eqx.Module` holding its instance, and jit hashes the function)
    failed with "unhashable type: ArrayImpl". Equal modules (`==` is `eqx.tree_equal`) hash equal, so jit's cache
    is shared between equal copies; -0.0 and 0.0 hash alike. A module holding traced arrays cannot be hashed: the
    error says to use `eqx.filter_jit`.
    """

    def key(leaf):
        if isinstance(leaf, jax.core.Tracer):
            raise TypeError(
                f"{type(module).__name__} holds traced arrays and has no hash: pass it as an argument of "
                "eqx.filter_jit (or as a traced argument of jax.jit), not as a static one"
            )
        if isinstance(leaf, (jax.Array, np.ndarray, np.generic)):
            value = np.asarray(leaf)
            if value.dtype.kind == "f":
                value = value + value.dtype.type(0)  # -0.0 -> 0.0: equal values, equal bytes
            return value.dtype.str, value.shape, value.tobytes()
        return leaf

    leaves, treedef = jax.tree.flatten(module)
    return hash((treedef, tuple(key(leaf) for leaf in leaves)))


class CoefficientModel(eqx.Module):
    """A four-quadrant model: thrust and torque coefficients as functions of the advance angle beta.

    Models are hashable by value (`value_hash`), so their bound methods work under plain `jax.jit`.
    """

    __hash__ = value_hash

    @abc.abstractmethod
    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        """`(C_T, C_Q)` at the advance angle whose cosine and sine are given (any broadcastable shapes)."""

    def scaled_coefficients(self, x: ArrayLike, y: ArrayLike) -> tuple[Array, Array]:
        """`(r^2 C_T, r^2 C_Q)` at the section velocity `(x, y)` (beta = atan2(y, x), r^2 = x^2 + y^2): what a
        propeller multiplies by `0.5 rho A` (and D).

        The origin (docs/conventions.md, "The origin"): inside the disk `kinematics.origin_disk` (r^2 <= sqrt(tiny)),
        value, gradient and Hessian are all exactly 0, for every model. Outside it all are finite. Where r^2
        overflows the value is +-inf with the sign of C(beta), never NaN.

        This default goes through `(cos beta, sin beta)` (`polar_unit`) and multiplies by r^2 set to 0 inside the
        disk (the true value there is below sqrt(tiny) max|C|); the H- and L-models override it with a single-pass
        form (cubic polynomials in x, y times 1/r) that XLA fuses into fewer kernels.
        """
        r2, cos_b, sin_b = polar_unit(x, y)
        r2 = jnp.where(origin_disk(r2), 0.0, r2)
        c_t, c_q = self.coefficients_cs(cos_b, sin_b)
        # Where r^2 overflowed, a coefficient that is exactly 0 (e.g. the open-water extension at n = 0) gives 0,
        # not inf * 0 = NaN; finite r^2 keeps the plain product and its derivatives.
        overflow = r2 == jnp.inf
        return tuple(jnp.where(overflow & (c == 0), 0.0, r2 * c) for c in (c_t, c_q))

    def coefficients(self, beta: ArrayLike) -> tuple[Array, Array]:
        """`(C_T, C_Q)` at advance angle beta in radians (period 2 pi; right-handed convention)."""
        beta = jnp.asarray(beta)
        return self.coefficients_cs(jnp.cos(beta), jnp.sin(beta))

    def drag_coefficient(self, beta: ArrayLike) -> Array:
        """Drag coefficient `c_D = -C_T sin(beta) + (2/0.7) C_Q cos(beta)` at advance angle beta.

        It does not depend on the pitch angle, and it fixes the power balance (docs/derivations.md, "Power balance and
        passivity"):
        `T v_a - Q omega = -0.5 rho A r^3 c_D`, so the model is passive exactly where c_D >= 0.
        """
        beta = jnp.asarray(beta)
        c_t, c_q = self.coefficients(beta)
        return thrust_torque_to_lift_drag(c_t, c_q, beta)[1]


def lift_drag_coefficients(model: CoefficientModel, alpha: ArrayLike, pitch_angle: ArrayLike) -> tuple[Array, Array]:
    """Any model in the lift/drag frame: `(c_L(alpha), c_D(alpha))` with `beta = pitch_angle - alpha`.

    For a `FourierModel` these are the seed paper's `c_L^O`, `c_D^O` (its section 2). Angles in radians.
    """
    beta = jnp.asarray(pitch_angle) - jnp.asarray(alpha)
    c_t, c_q = model.coefficients(beta)
    return thrust_torque_to_lift_drag(c_t, c_q, beta)


# One compilation per model type and sample count (HModel.from_model runs on concrete models, where eager dispatch
# would compile every operation of the model separately).
_lift_drag_jit = eqx.filter_jit(lambda model, alpha, pitch_angle: lift_drag_coefficients(model, alpha, pitch_angle))
