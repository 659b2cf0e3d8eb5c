"""Propeller: thrust, torque, power, efficiency and passivity in four quadrants, both handednesses, derivatives."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import check_derivatives, numpy_fourier, to_float32

import jaxprop as jp

RHO, D = 1025.0, 0.1
KINDS = ["O", "H", "L"]


def numpy_thrust_torque(model, n, v_a, d=D, rho=RHO):
    """NumPy oracle with atan2 and one cos/sin call per harmonic (right-handed, docs/conventions.md)."""
    v_p = 0.7 * np.pi * np.asarray(n) * d
    beta = np.arctan2(v_a, v_p)
    r2 = v_a**2 + v_p**2
    c_t, c_q = numpy_fourier(model, beta)
    area = np.pi * d**2 / 4
    return 0.5 * rho * c_t * r2 * area, 0.5 * rho * c_q * r2 * area * d


def test_bollard_numbers_both_handednesses(b4_70):
    # docs/derivations.md, "Check numbers": D = 0.1 m, rho = 1025, n = 20 rev/s, v_a = 0: T = 18.44 N > 0 and Q > 0
    # (right-handed); left-handed at n = -20: the same T and Q < 0.
    right = jp.Propeller(b4_70, D, RHO)
    left = jp.Propeller(b4_70, D, RHO, handedness="left")
    t, q = right.thrust_torque(20.0, 0.0)
    # The formula of docs/conventions.md with C_T(0) of the set, exactly; its printed 18.44 is truncated (18.4466).
    c_t0 = float(b4_70.coefficients(0.0)[0])
    assert float(t) == pytest.approx(0.5 * RHO * c_t0 * (1.4 * np.pi) ** 2 * (np.pi * 0.01 / 4), rel=1e-14)
    assert float(t) == pytest.approx(18.44, abs=0.01)
    assert float(q) > 0
    t_l, q_l = left.thrust_torque(-20.0, 0.0)
    assert float(t_l) == pytest.approx(float(t), rel=1e-15)
    assert float(q_l) < 0
    # Shaft power 2 pi n Q is positive for both: the motor drives the propeller.
    assert float(right.power(20.0, 0.0)) > 0
    assert float(left.power(-20.0, 0.0)) > 0


def test_against_numpy_oracle_all_quadrants(b4_70):
    rng = np.random.default_rng(2)
    n = rng.uniform(-30, 30, 400)
    v_a = rng.uniform(-3, 3, 400)
    t, q = jp.Propeller(b4_70, D, RHO).thrust_torque(n, v_a)
    ref_t, ref_q = numpy_thrust_torque(b4_70, n, v_a)
    assert np.allclose(np.asarray(t), ref_t, rtol=1e-12, atol=1e-12)
    assert np.allclose(np.asarray(q), ref_q, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("kind", KINDS)
def test_left_handed_mirrors_right_handed(models, kind):
    # docs/conventions.md, "Left-handed propeller": a left-handed propeller at (n, v_a) gives the thrust of the
    # right-handed one at (-n, v_a) and the opposite torque; the shaft power is the same.
    rng = np.random.default_rng(3)
    n, v_a = rng.uniform(-20, 20, (2, 200))
    right = jp.Propeller(models[kind], 0.3)
    left = jp.Propeller(models[kind], 0.3, handedness="left")
    t_l, q_l = left.thrust_torque(n, v_a)
    t_r, q_r = right.thrust_torque(-n, v_a)
    assert np.allclose(np.asarray(t_l), np.asarray(t_r), rtol=1e-14, atol=1e-12)
    assert np.allclose(np.asarray(q_l), -np.asarray(q_r), rtol=1e-14, atol=1e-12)
    assert np.allclose(np.asarray(left.power(n, v_a)), np.asarray(right.power(-n, v_a)), rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_passivity_identity(models, kind):
    # docs/derivations.md, "Power balance and passivity": T v_a - Q omega = -0.5 rho A r^3 c_D(beta) for any coefficient
    # model; c_D here from the model's drag_coefficient at beta = atan2 (an evaluation independent of the propeller's
    # algebraic path).
    rng = np.random.default_rng(4)
    n, v_a = rng.uniform(-20, 20, 300), rng.uniform(-4, 4, 300)
    prop = jp.Propeller(models[kind], 0.25, 1000.0)
    margin = np.asarray(prop.passivity_margin(n, v_a))
    v_p = 0.7 * np.pi * n * 0.25
    r = np.hypot(v_a, v_p)
    c_d = np.asarray(models[kind].drag_coefficient(np.arctan2(v_a, v_p)))
    closed_form = -0.5 * 1000.0 * (np.pi * 0.25**2 / 4) * r**3 * c_d
    scale = np.max(np.abs(closed_form))
    assert np.max(np.abs(margin - closed_form)) < 1e-12 * scale
    assert np.allclose(margin, -np.asarray(prop.dissipated_power(n, v_a)), rtol=1e-12, atol=1e-12 * scale)


@pytest.mark.parametrize("kind", ["H", "L"])
def test_h_and_l_are_passive(models, kind):
    # c_D >= 0 everywhere for H and L, so T v_a - Q omega <= 0 (dissipation inequality 14); the H-model's drag
    # reaches exactly 0 at alpha = 0 (up to rounding: 1e-15 of the scale).
    n, v_a = np.meshgrid(np.linspace(-20, 20, 81), np.linspace(-3, 3, 61))
    margin = np.asarray(jp.Propeller(models[kind], 0.2).passivity_margin(n, v_a))
    assert margin.max() <= 1e-12 * np.abs(margin).max()


def test_efficiency_values_and_limits(paper_l):
    prop = jp.Propeller(paper_l, 0.2)
    # Ahead running: eta = J C_T / (2 pi C_Q) equals eta_0 of the open-water curve at the same J.
    n, v_a = 15.0, 1.5
    J = v_a / (n * 0.2)
    assert float(prop.efficiency(n, v_a)) == pytest.approx(float(jp.open_water(paper_l, J)[2]), rel=1e-12)
    # Bollard (v_a = 0): no propulsive power, eta = 0. Locked shaft in a flow (n = 0): IEEE limit, +-inf.
    assert float(prop.efficiency(15.0, 0.0)) == 0.0
    t = float(prop.thrust(0.0, 1.0))
    assert float(prop.efficiency(0.0, 1.0)) == np.sign(t) * np.inf
    # At the origin nothing flows: 0, with zero gradient (not NaN).
    assert float(prop.efficiency(0.0, 0.0)) == 0.0
    g = jax.grad(lambda x: prop.efficiency(x[0], x[1]))(jnp.zeros(2))
    assert np.array_equal(np.asarray(g), np.zeros(2))
    # Passive model: eta < 1 where the motor drives (Q omega > 0), eta > 1 where it windmills (Q omega < 0).
    n, v_a = np.meshgrid(np.linspace(-20, 20, 41), np.linspace(-3, 3, 31))
    eta = np.asarray(prop.efficiency(n, v_a))
    p_in = np.asarray(prop.power(n, v_a))
    assert np.all(eta[p_in > 0] < 1)
    assert np.all(eta[p_in < 0] > 1)


def test_checks_name_the_argument(b4_70):
    with pytest.raises(ValueError, match="diameter must be > 0"):
        jp.Propeller(b4_70, -0.1)
    with pytest.raises(ValueError, match="rho must be finite"):
        jp.Propeller(b4_70, 0.1, rho=np.nan)
    with pytest.raises(ValueError, match="handedness"):
        jp.Propeller(b4_70, 0.1, handedness="counterclockwise")  # pyright: ignore[reportArgumentType]
    with pytest.raises(TypeError, match="CoefficientModel"):
        jp.Propeller("b4-70-pd1.0", 0.1)  # pyright: ignore[reportArgumentType]


# --- derivatives ------------------------------------------------------------------------------------------------


def _tq(prop):
    return jax.jit(lambda x: jnp.stack(prop.thrust_torque(x[0], x[1])))


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("handedness", ["right", "left"])
def test_gradient_and_hessian_against_finite_differences(models, kind, handedness):
    # Away from the origin: jacfwd and jacrev agree, the Jacobian matches central differences of the value
    # (h = 1e-6, error ~ h^2 |f'''| plus rounding 1e-16 |f| / h), the Hessian matches central differences of the
    # autodiff Jacobian.
    prop = jp.Propeller(models[kind], 0.2, handedness=handedness)
    f = _tq(prop)
    check_derivatives(f)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_origin_is_safe(models, kind, dtype):
    # docs/derivations.md, "Homogeneity and the origin": T and Q are C^1 at n = v_a = 0 with value 0 and gradient 0;
    # the Hessian has no limit there (it depends on the direction of approach); what is returned is a convention,
    # the same for every model (docs/conventions.md, "The origin"): 0. Everything finite, in float32 and float64,
    # and the derivatives with respect to the model parameters are finite (zero) there too.
    prop = jp.Propeller(models[kind], 0.2)
    if dtype == jnp.float32:
        prop = to_float32(prop)
    f = _tq(prop)
    x = jnp.zeros(2, dtype=dtype)
    # One compiled program for the value and the three derivatives (op by op, the 30-harmonic O-model took ~20 s).
    value, forward, reverse, hess = (
        np.asarray(v) for v in jax.jit(lambda x: (f(x), jax.jacfwd(f)(x), jax.jacrev(f)(x), jax.hessian(f)(x)))(x)
    )
    assert np.array_equal(value, np.zeros(2))
    assert np.array_equal(forward, np.zeros((2, 2)))
    assert np.array_equal(reverse, np.zeros((2, 2)))
    assert np.array_equal(hess, np.zeros((2, 2, 2))) and hess.dtype == dtype
    grads = eqx.filter_jit(eqx.filter_grad(lambda p: p.thrust(x[0], x[1]) + p.torque(x[0], x[1])))(prop)
    hess_p = eqx.filter_jit(eqx.filter_hessian(lambda p: p.thrust(x[0], x[1])))(prop) if kind == "L" else grads
    for leaf in jax.tree.leaves(eqx.filter((grads, hess_p), eqx.is_inexact_array)):
        assert np.all(np.isfinite(np.asarray(leaf)))
        assert not np.any(np.asarray(leaf))


def test_vmap_and_broadcasting(paper_l):
    prop = jp.Propeller(paper_l, 0.2)
    n = jnp.linspace(-10, 10, 7)
    v_a = jnp.linspace(-2, 2, 5)
    t_grid = prop.thrust(n[:, None], v_a[None, :])
    t_vmap = jax.vmap(jax.vmap(prop.thrust, (None, 0)), (0, None))(n, v_a)
    assert t_grid.shape == (7, 5)
    assert np.allclose(np.asarray(t_grid), np.asarray(t_vmap), rtol=1e-15, atol=1e-15)


def test_float32_matches_float64(b4_70):
    # Inputs and model in float32: relative error of T and Q against float64 below 1e-5 (30 harmonics, eps 6e-8).
    rng = np.random.default_rng(5)
    n, v_a = rng.uniform(-20, 20, (2, 500))
    p64 = jp.Propeller(b4_70, 0.2)
    p32 = to_float32(p64)
    t32, q32 = p32.thrust_torque(n.astype(np.float32), v_a.astype(np.float32))
    t64, q64 = p64.thrust_torque(n.astype(np.float32).astype(float), v_a.astype(np.float32).astype(float))
    assert t32.dtype == jnp.float32
    scale_t, scale_q = np.abs(np.asarray(t64)).max(), np.abs(np.asarray(q64)).max()
    assert np.max(np.abs(np.asarray(t32, dtype=float) - np.asarray(t64))) < 1e-5 * scale_t
    assert np.max(np.abs(np.asarray(q32, dtype=float) - np.asarray(q64))) < 1e-5 * scale_q


# --- traps: jit of bound methods, the neighbourhood of the origin, overflow, vmapped scalar Hessians ------------


def _all_models(models):
    from jaxprop.analysis import open_water_extension

    return {
        **models,
        # The wrapper around the cheap L-model: what is tested is the scaling's own arithmetic near the origin and at
        # overflow (the 30-harmonic O-model inside it has its own case, and its Hessians cost most of a minute).
        "scaled": jp.ScaledModel(models["L"], 1.1, 0.9),
        "open-water": open_water_extension(models["O"]),
    }


def test_plain_jit_of_bound_methods(b4_70, paper_l):
    # A bound method of an eqx.Module is a pytree holding the module; jax.jit hashes it: the models and the
    # propeller hash by value, so this works and equals the eager value (to rounding, 1e-14 relative).
    prop = jp.Propeller(b4_70, D, RHO)
    for method, args in ((prop.thrust, (12.0, 1.5)), (prop.efficiency, (12.0, 1.5)), (paper_l.coefficients, (0.4,))):
        got = np.asarray(jax.jit(method)(*args))
        assert np.allclose(got, np.asarray(method(*args)), rtol=1e-14, atol=0)
    # Equal copies hash alike (jit shares the compilation); a changed array changes the hash.
    assert hash(jp.Propeller(b4_70, D, RHO)) == hash(prop)
    assert hash(jp.Propeller(b4_70, 0.2, RHO)) != hash(prop)
    # A traced propeller cannot be hashed: the message names the remedy.
    with pytest.raises(TypeError, match=r"eqx\.filter_jit"):
        jax.jit(lambda p: hash(p))(prop)


POINTS = [(0.0, 0.0), (1e-10, 0.0), (0.0, 1e-10), (-1e-10, 1e-10), (1e-30, 0.0), (-1e-5, 3e-6)]
QUANTITIES = ["thrust", "torque", "power", "efficiency", "passivity_margin"]


@pytest.mark.parametrize("kind", ["O", "H", "L", "scaled", "open-water"])
@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_finite_near_the_origin(models, kind, dtype):
    # Values, gradients and Hessians of every quantity at and near the origin are finite in both precisions (the
    # float32 efficiency gradient at (1e-10, 0) was NaN: (Q omega)^2 underflowed), and of the input's dtype.
    prop = jp.Propeller(_all_models(models)[kind], 0.2)
    if dtype == jnp.float32:
        prop = to_float32(prop)

    def everything(x):
        # Every quantity's value, gradient and Hessian at one point: one program for all (vmapped over the points),
        # not 15 (the 30-harmonic O-model's Hessians took most of a minute to compile one by one).
        out = {}
        for name in QUANTITIES:

            def f(x, name=name):
                return getattr(prop, name)(x[0], x[1])

            out[name] = (f(x), jax.grad(f)(x), jax.hessian(f)(x))
        return out

    results = jax.jit(jax.vmap(everything))(jnp.asarray(POINTS, dtype=dtype))
    for name in QUANTITIES:
        for which, out in zip(("value", "gradient", "hessian"), results[name], strict=True):
            for point, row in zip(POINTS, np.asarray(out), strict=True):
                assert row.dtype == dtype, (name, point)
                # The efficiency's value may be the IEEE limit +-inf on n = 0 (documented); never NaN.
                if name == "efficiency" and which == "value":
                    assert not np.isnan(row), (name, point)
                else:
                    assert np.all(np.isfinite(row)), (name, which, point, row)


@pytest.mark.parametrize("kind", KINDS)
def test_efficiency_near_the_origin_is_that_of_the_direction(models, kind):
    # eta depends on beta only: at r ~ 1e-10 it equals open_water.efficiency_from_angle (an independent
    # evaluation through cos/sin of beta) to rounding, 1e-12 relative in float64.
    prop = jp.Propeller(models[kind], 0.2)
    for n, v_a in ((-1e-10, 1e-10), (1e-9, 3e-10), (2e-12, -1e-12)):
        beta = np.arctan2(v_a, 0.7 * np.pi * n * 0.2)
        ref = float(jp.efficiency_from_angle(models[kind], beta))
        assert float(prop.efficiency(n, v_a)) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize("kind", ["O", "H", "L", "scaled", "open-water"])
@pytest.mark.parametrize(("dtype", "big"), [(jnp.float64, 1e200), (jnp.float32, 1e30)])
@pytest.mark.parametrize("origin_radius", [0.0, 0.1])
def test_overflow_gives_signed_infinity(models, kind, dtype, big, origin_radius):
    # Where T = 0.5 rho A r^2 C_T overflows, the result is +-inf with the sign of C_T(beta) (the model's own
    # coefficients at beta = atan2, float64), likewise Q; never NaN (the L-model gave NaN: inf - inf; a smoothed
    # origin gave NaN: its factor r^2 / (r^2 + eps^2) was inf / inf).
    model = _all_models(models)[kind]
    prop = jp.Propeller(model, 0.2, origin_radius=origin_radius)
    prop = to_float32(prop) if dtype == jnp.float32 else prop
    n = np.array([big, -big, big, -big / 3, 0.3 * big])
    v_a = np.array([0.0, 0.0, big, 0.5 * big, -big])
    t, q = (np.asarray(a, dtype=float) for a in prop.thrust_torque(jnp.asarray(n, dtype), jnp.asarray(v_a, dtype)))
    c_t, c_q = (np.asarray(a) for a in model.coefficients(np.arctan2(v_a, 0.7 * np.pi * n * 0.2)))
    assert np.all(np.isinf(t)) and np.all(np.isinf(q))
    assert np.array_equal(np.sign(t), np.sign(c_t)) and np.array_equal(np.sign(q), np.sign(c_q))
    margin = np.asarray(prop.passivity_margin(jnp.asarray(n, dtype), jnp.asarray(v_a, dtype)), dtype=float)
    assert not np.any(np.isnan(margin))
    if kind in ("H", "L"):
        assert np.all(margin == -np.inf)  # passive: c_D > 0 at these angles, -0.5 rho A r^3 c_D overflows to -inf
    # At n = 0 in an overflowing flow the shaft power is 0, not 0 * inf.
    assert float(prop.power(jnp.asarray(0.0, dtype), jnp.asarray(big, dtype))) == 0.0


def test_vmapped_scalar_hessian_equals_the_stacked_one(b4_70):
    # The vmapped Hessian of the scalar thrust (which took minutes to compile before the harmonics were evaluated
    # with a dependency chain of log2 K products) is the thrust slice of the stacked (T, Q) Hessian, to rounding.
    prop = jp.Propeller(b4_70, D, RHO)
    x = jnp.asarray(np.random.default_rng(6).uniform(-20, 20, (50, 2)))
    scalar = jax.jit(jax.vmap(jax.hessian(lambda p: prop.thrust(p[0], p[1]))))(x)
    stacked = jax.jit(jax.vmap(jax.hessian(lambda p: jnp.stack(prop.thrust_torque(p[0], p[1])))))(x)
    np.testing.assert_allclose(np.asarray(scalar), np.asarray(stacked)[:, 0], rtol=1e-12, atol=1e-12)
