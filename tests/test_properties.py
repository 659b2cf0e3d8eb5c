"""Property tests over the whole (n, v_a) plane: both handednesses, all three models (hypothesis)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import jaxprop as jp

# n in rev/s and v_a in m/s, with exact zeros and tiny values drawn often (the origin and the axes are where a
# naive implementation breaks).
speeds = st.one_of(
    st.just(0.0),
    st.floats(-1e-6, 1e-6),
    st.floats(-100.0, 100.0, allow_nan=False),
)
SETTINGS = settings(max_examples=60, deadline=None, derandomize=True)


@pytest.fixture(scope="module")
def evaluators(models):
    """Per model and handedness: jitted value, Jacobian and Hessian of (T, Q) and the passivity pieces."""
    out = {}
    for kind, model in models.items():
        for hand in ("right", "left"):
            prop = jp.Propeller(model, 0.2, handedness=hand)

            def tq(x, prop=prop):
                return jnp.stack(prop.thrust_torque(x[0], x[1]))

            def balance(x, prop=prop):
                return jnp.stack([prop.passivity_margin(x[0], x[1]), -prop.dissipated_power(x[0], x[1])])

            out[kind, hand] = (
                jax.jit(tq),
                jax.jit(jax.jacfwd(tq)),
                jax.jit(jax.hessian(tq)),
                jax.jit(balance),
                eqx.filter_jit(eqx.filter_grad(lambda p, x: p.thrust(x[0], x[1]) + p.torque(x[0], x[1]))),
                prop,
            )
    return out


CASES = [(k, h) for k in ("O", "H", "L") for h in ("right", "left")]


@pytest.mark.parametrize("case", CASES)
@SETTINGS
@given(n=speeds, v_a=speeds)
def test_finite_values_and_derivatives(evaluators, case, n, v_a):
    f, jac, hess, _, param_grad, prop = evaluators[case]
    x = jnp.array([n, v_a])
    assert np.all(np.isfinite(np.asarray(f(x))))
    assert np.all(np.isfinite(np.asarray(jac(x))))
    assert np.all(np.isfinite(np.asarray(hess(x))))
    leaves = jax.tree.leaves(eqx.filter(param_grad(prop, x), eqx.is_inexact_array))
    assert all(np.all(np.isfinite(np.asarray(leaf))) for leaf in leaves)


@pytest.mark.parametrize("case", [c for c in CASES if c[0] != "O"])
@SETTINGS
@given(n=speeds, v_a=speeds)
def test_odd_symmetry(evaluators, case, n, v_a):
    # docs/derivations.md, "Symmetry of odd-harmonic models": H and L have odd harmonics only, so T(-n, -v_a) = -T(n,
    # v_a) and likewise Q; exact up to rounding (1e-14 of r^2-scaled magnitude).
    f = evaluators[case][0]
    a = np.asarray(f(jnp.array([n, v_a])))
    b = np.asarray(f(jnp.array([-n, -v_a])))
    scale = 1.0 + np.abs(a).max()
    assert np.all(np.abs(a + b) <= 1e-13 * scale)


@pytest.mark.parametrize("case", CASES)
@SETTINGS
@given(n=speeds, v_a=speeds)
def test_passivity_identity(evaluators, case, n, v_a):
    # T v_a - Q omega = -0.5 rho A r^3 c_D (docs/derivations.md, "Power balance and passivity"): two evaluations agree
    # to 1e-12 of their magnitude; and the H and L models are passive (margin <= 0).
    margin, closed = np.asarray(evaluators[case][3](jnp.array([n, v_a])))
    assert abs(margin - closed) <= 1e-12 * (1.0 + abs(closed))
    if case[0] != "O":
        assert margin <= 1e-12 * (1.0 + abs(closed))
