"""Hull interaction (issue 24, item 2): v_a = (1 - w) u and T_eff = (1 - t) T, with a constant wake or one that
depends on the ship-speed advance angle; under jit and grad; bad fractions refused."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp


@pytest.fixture(scope="module")
def prop():
    return jp.Propeller(jp.LModel.paper(), 0.1)


def test_constant_wake_and_thrust_deduction(prop):
    hull = jp.HullInteraction(wake=0.2, thrust_deduction=0.15)
    n, u = jnp.asarray([10.0, 20.0, -15.0]), jnp.asarray([1.0, 2.0, 0.5])
    assert np.allclose(hull.advance_speed(n, u, prop.diameter), 0.8 * np.asarray(u), rtol=1e-15, atol=0)
    t_eff, q = hull.thrust_torque(prop, n, u)
    t, q_ref = prop.thrust_torque(n, 0.8 * u)
    assert np.allclose(t_eff, 0.85 * np.asarray(t), rtol=1e-13, atol=0)
    assert np.allclose(q, q_ref, rtol=1e-13, atol=0)
    # The power balance: effective power T_eff u = eta_H T v_a, eta_H = (1 - t)/(1 - w) = 0.85 / 0.8.
    assert float(hull.hull_efficiency) == pytest.approx(1.0625, rel=1e-15)
    assert np.allclose(np.asarray(t_eff * u), float(hull.hull_efficiency) * np.asarray(t * 0.8 * u), rtol=1e-13)


def test_no_hull_is_open_water(prop):
    n, u = jnp.linspace(-20.0, 20.0, 9), jnp.linspace(-1.0, 2.0, 9)
    t_eff, q = jp.HullInteraction().thrust_torque(prop, n, u)
    t, q_ref = prop.thrust_torque(n, u)
    assert np.array_equal(np.asarray(t_eff), np.asarray(t)) and np.array_equal(np.asarray(q), np.asarray(q_ref))


def test_wake_of_the_inflow_angle(prop):
    # w(beta_s) = 0.1 + 0.1 cos(beta_s): 0.2 at bollard (u = 0: beta_s = 0), 0.1 at n = 0, u > 0 (beta_s = 90 deg).
    hull = jp.HullInteraction(wake=lambda beta: 0.1 + 0.1 * jnp.cos(beta), thrust_deduction=0.1)
    w = hull.wake_fraction(jnp.asarray([20.0, 0.0]), jnp.asarray([0.0, 1.5]), prop.diameter)
    assert np.allclose(w, [0.2, 0.1], rtol=0, atol=1e-15)
    # At n = 10 rev/s, u = 0.7 pi n D (beta_s = 45 deg): w = 0.1 + 0.1 / sqrt(2).
    n = 10.0
    u = 0.7 * np.pi * n * 0.1
    assert float(hull.advance_speed(n, u, prop.diameter)) == pytest.approx((0.9 - 0.1 / np.sqrt(2)) * u, rel=1e-14)
    with pytest.raises(ValueError, match="needs a constant wake"):
        _ = hull.hull_efficiency


def test_under_jit_and_grad(prop):
    hull = jp.HullInteraction(wake=lambda beta: 0.2 + 0.05 * jnp.sin(beta), thrust_deduction=0.12)

    @jax.jit
    def thrust(h, n, u):
        return h.thrust_torque(prop, n, u)[0]

    # dT_eff/du by autodiff against a central difference (step 1e-6 m/s): agree to 1e-6 relative.
    g = float(jax.grad(thrust, argnums=2)(hull, 20.0, 1.0))
    fd = (float(thrust(hull, 20.0, 1.0 + 1e-6)) - float(thrust(hull, 20.0, 1.0 - 1e-6))) / 2e-6
    assert g == pytest.approx(fd, rel=1e-6)
    assert g < 0  # more ship speed, less thrust ahead


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"wake": 1.0}, "wake must be from -1 to 1"),
        ({"thrust_deduction": -1.5}, "thrust_deduction must be from -1 to 1"),
        ({"wake": float("nan")}, "wake must be finite"),
    ],
)
def test_bad_fractions_are_refused(kwargs, words):
    with pytest.raises(ValueError, match=words):
        jp.HullInteraction(**kwargs)


def test_out_of_range_hull_fractions_are_refused_as_arrays_too():
    """The range check (-1 < w, t < 1) runs on every concrete value, a JAX array as much as a float (issue 33); a
    wake function's value outside the range, or NaN, is an error where it is evaluated, eagerly and under jit."""
    import equinox as eqx

    for kwargs in (
        {"wake": jnp.asarray(1.0)},
        {"thrust_deduction": jnp.asarray(-3.0)},
        {"wake": jnp.asarray(1.0), "thrust_deduction": jnp.asarray(1.0)},
    ):
        with pytest.raises(ValueError, match="must be from -1 to 1"):
            jp.HullInteraction(**kwargs)
    prop = jp.Propeller(jp.LModel.paper(), diameter=0.1)
    for bad in (1.5, float("nan")):
        hull = jp.HullInteraction(wake=lambda beta, bad=bad: bad + 0.0 * beta)
        with pytest.raises(Exception, match=r"wake function must return w in \(-1, 1\)"):
            hull.thrust_torque(prop, 10.0, 1.0)
        with pytest.raises(Exception, match=r"wake function must return w in \(-1, 1\)"):
            eqx.filter_jit(lambda n, hull=hull: hull.thrust_torque(prop, n, 1.0))(jnp.asarray(10.0))
    good = jp.HullInteraction(wake=lambda beta: 0.2 + 0.0 * beta)
    t_eff, _ = good.thrust_torque(prop, 10.0, 1.0)
    assert float(t_eff) == pytest.approx(float(prop.thrust(10.0, 0.8)), rel=1e-12)  # v_a = (1 - 0.2) u
