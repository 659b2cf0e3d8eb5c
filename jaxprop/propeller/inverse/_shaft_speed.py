"""`shaft_speed`: the inverse thrust map n(T, v_a) of a propeller, through one of its inverse maps (the table
`InverseMap`, or the iterative solver `IterativeInverse` for traced models), with derivatives by the implicit function
theorem (`jaxprop.propeller.inverse` docstring).
"""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from ..._core import BLADE_SPEED_FACTOR, Array, rotation_sign
from .._propeller import Propeller
from ._base import AbstractInverseMap
from ._check import _is_traced, _traced_check, check_invertible
from ._solver import IterativeInverse
from ._table import inverse_map

__all__ = ["shaft_speed"]


# ---------------------------------------------------------------------------------------------------------------
# The shaft speed: from the table or the solver, with derivatives by the implicit function theorem
# ---------------------------------------------------------------------------------------------------------------


@eqx.filter_custom_jvp
def _shaft_speed(target: AbstractInverseMap, thrust: Array, v_a: Array) -> Array:
    """n from an inverse map: the table (an InverseMap) or the iterative solver (an IterativeInverse)."""
    propeller = target.propeller
    k = BLADE_SPEED_FACTOR * propeller.diameter
    tau = thrust / (0.5 * propeller.rho * propeller.disk_area)
    tau, y = jnp.broadcast_arrays(tau, v_a)
    x = target.section_speed(tau, y)
    return rotation_sign(propeller.handedness) * x / k


@_shaft_speed.def_jvp
def _shaft_speed_jvp(primals, tangents):
    target, thrust, v_a = primals
    t_target, t_thrust, t_va = tangents
    n = _shaft_speed(target, thrust, v_a)
    propeller = target.propeller
    # What a map holds besides its propeller (the tables) is derived data: only the propeller's parameters carry
    # derivatives.
    t_prop = None if t_target is None else t_target.propeller

    def residual(p, t, v):
        return p.thrust(n, v) - t

    # dT/dn at the root, and the change of the residual T(n, v_a; theta) - T* at fixed n.
    dt_dn = jax.jvp(lambda n: propeller.thrust(n, v_a), (n,), (jnp.ones_like(n),))[1]
    _, d_residual = eqx.filter_jvp(residual, (propeller, thrust, v_a), (t_prop, t_thrust, t_va))
    if d_residual is None:
        return n, jnp.zeros_like(n)
    d_residual = jnp.broadcast_to(d_residual, n.shape).astype(n.dtype)
    # Where dT/dn = 0 (the origin, and the origin disk, where T is identically 0) the slope is unbounded: the
    # module's convention is a zero derivative (double `where`, no 1/0).
    flat = dt_dn == 0
    dn = jnp.where(flat, 0.0, -d_residual / jnp.where(flat, 1.0, dt_dn))
    return n, dn


# Compiled once per model structure, dtype and shape, so that eager calls are one dispatch (under an outer jit it is
# inlined).
_shaft_speed_jit = eqx.filter_jit(_shaft_speed)


def _working_dtype(*arrays: Any):
    dtype = jnp.result_type(*arrays)
    return dtype if jnp.issubdtype(dtype, jnp.floating) else jnp.result_type(float)


def shaft_speed(propeller: Propeller | AbstractInverseMap, thrust: ArrayLike, v_a: ArrayLike) -> Array:
    """The shaft speed n (rev/s, signed) at which `propeller` gives the thrust `thrust` (N) at advance speed `v_a`
    (m/s): the unique root of `propeller.thrust(n, v_a) = thrust`.

    `propeller` is a Propeller or one of its inverse maps (`AbstractInverseMap`): its `InverseMap`
    (`inverse_map(propeller)`, reusable) or `IterativeInverse(propeller)` (the solver, no table). Given a Propeller
    with a concrete model, the map is built (once per distinct model, cached, 0.03 to 0.1 s after a first compilation
    per model kind; under `jax.jit` with the propeller closed over, once at tracing, its tables then constants of the
    compiled function) and used: n from the table by homogeneity, then one Newton step (`jaxprop.propeller.inverse`
    docstring, "The inverse by homogeneity"). Given a Propeller whose model is traced (passed through
    `eqx.filter_jit`, `vmap` over models), the table cannot be built (its size depends on the model) and the
    iterative solver is used (`IterativeInverse`; `jaxprop.propeller.inverse` docstring).

    Broadcasts `thrust` against `v_a`; works under `jit`, `vmap`, `grad`, `jacfwd`/`jacrev` and `hessian`, with
    derivatives (also with respect to the propeller's parameters) by the implicit function theorem. Either
    handedness (a left-handed propeller gives ahead thrust at n < 0). The dtype is that of the inputs and the
    propeller together (float32 inputs with a float32 propeller stay float32).

    Accuracy: the thrust at the returned n equals `thrust` to within a few machine epsilons of
    `|thrust| + max|C_T| 0.5 rho A r^2` (the rounding of one thrust evaluation), r the section inflow speed at the
    root (measured over the (T, v_a) plane for the bundled fits: 6.6e-16 in float64, 2.7e-7 in float32; without the
    Newton step, `inverse_map(..., polish=False)`, 2.2e-11 and 7.3e-7). Finite everywhere it is
    defined (finite inputs whose r^2 does not overflow): at thrust = 0, at v_a = 0 and across n = 0. At
    thrust = v_a = 0 the value is n = 0 with zero derivatives (a convention: `dn/dT` is unbounded there; see the
    `jaxprop.propeller.inverse` docstring, "The origin").

    Raises a ValueError if the model is not monotone in n (`g(beta) < 0` somewhere: an O-model from Wageningen
    data, say), naming the model and the angle, or if the propeller has origin smoothing (`jaxprop.propeller.inverse`
    docstring, "Refusal", for the behaviour with traced models).
    """
    target: AbstractInverseMap | None
    if isinstance(propeller, AbstractInverseMap):
        target, prop = propeller, propeller.propeller
    elif isinstance(propeller, Propeller):
        target, prop = None, propeller
    else:
        raise TypeError(
            "shaft_speed: propeller must be a Propeller or an InverseMap (or an IterativeInverse), got "
            f"{type(propeller).__name__}"
        )
    dtype = _working_dtype(thrust, v_a, prop.diameter, prop.rho)
    thrust = jnp.asarray(thrust, dtype)
    v_a = jnp.asarray(v_a, dtype)
    traced = _is_traced(prop.model)
    if traced and prop.origin_radius > 0:
        check_invertible(prop)  # raises: origin smoothing is refused before anything is traced
    if target is None:
        target = IterativeInverse(prop) if traced else inverse_map(prop)  # inverse_map checks the model (cached)
    elif isinstance(target, IterativeInverse) and not traced:
        check_invertible(prop)  # as inverse_map would (cached)
    n = _shaft_speed_jit(target, thrust, v_a)
    if traced and isinstance(target, IterativeInverse):
        n = _traced_check(prop.model, n, dtype)
    return n
