"""The inverse thrust map (jaxprop.propeller.inverse): round trips, closed forms, derivatives, transformations, refusals
and the thruster's steady-state voltage.

Error measure of the round trips: `|T(n*) - T*|` relative to `|T*| + 0.5 rho A max|C_T| r^2`, r the section inflow
speed at the root. The second term is the size of the terms of one thrust evaluation, so rounding alone (of n* to the
working precision and of T itself) gives an error of a few eps in this measure; where |T*| dominates (every demand
except those near zero thrust at speed) it is the plain relative error, which is also checked where it is meaningful.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import numpy_fourier, to_float32
from scipy.optimize import brentq

import jaxprop as jp
from jaxprop import propeller as inverse

D = 0.1
RHO = 1025.0
HALF_RHO_A = 0.5 * RHO * np.pi * D**2 / 4
K = 0.7 * np.pi * D


@pytest.fixture(scope="module")
def props():
    """Monotone models of each kind: the paper's L-model, the L fit of B4-70 P/D 1.4 (the benchmark's), and the
    order-4 harmonic fit of B3-65 whose g dips to 7e-5 (the slowest convergence, near an inflection of T(n))."""
    return {
        "paper": jp.Propeller(jp.LModel.paper(), D, RHO),
        "L b4-70-pd1.4": jp.Propeller(jp.load_fit("fits/results/b4-70-pd1.4.json"), D, RHO),
        "K4 b3-65-pd1.0": jp.Propeller(jp.load_fit("fits/results/harmonic-4/b3-65-pd1.0.json"), D, RHO),
    }


def plane(samples: int = 2001):
    """(T*, v_a) covering every ratio T*/v_a^2 with both signs of each, at three magnitudes, plus the axes."""
    angle = np.linspace(-np.pi, np.pi, samples)
    thrust, v_a = [], []
    for radius in (1e-3, 1.0, 30.0):
        v_a.append(3.0 * radius * np.cos(angle))
        thrust.append(40.0 * radius**2 * np.sign(np.sin(angle)) * np.sin(angle) ** 2)
    axes_t = np.array([0.0, 0.0, 0.0, 5.0, -5.0, 1e-12, -1e-12])
    axes_v = np.array([0.0, 2.0, -2.0, 0.0, 0.0, 0.0, 0.0])
    return np.concatenate([*thrust, axes_t]), np.concatenate([*v_a, axes_v])


def c_max(prop):
    value = inverse.direction_constants(prop.model, jnp.float64)[0]
    return float(jnp.max(jnp.abs(value)))


def round_trip_error(prop64, n, thrust, v_a):
    n = np.asarray(n, dtype=np.float64)
    back = np.asarray(jax.jit(prop64.thrust)(n, v_a))  # one compilation instead of one per operation
    r2 = v_a**2 + (K * n) ** 2
    scale = np.abs(thrust) + HALF_RHO_A * c_max(prop64) * r2
    err = np.abs(back - thrust)
    # At T* = v_a = 0 the scale is 0: there the error itself must be 0 (n = 0 exactly).
    return np.divide(err, scale, out=err.copy(), where=scale > 0), back


# --- round trips -------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper", "L b4-70-pd1.4", "K4 b3-65-pd1.0"])
def test_round_trip_float64(props, name):
    prop = props[name]
    thrust, v_a = plane()
    n = jax.jit(lambda t, v: inverse.shaft_speed(prop, t, v))(thrust, v_a)
    assert n.dtype == jnp.float64 and np.all(np.isfinite(n))
    err, back = round_trip_error(prop, n, thrust, v_a)
    assert err.max() <= 1e-10
    # Plain relative error wherever the demand is not small against the dynamic thrust scale 0.5 rho A v_a^2.
    big = np.abs(thrust) >= 0.01 * HALF_RHO_A * v_a**2
    big &= thrust != 0
    assert np.max(np.abs(back[big] - thrust[big]) / np.abs(thrust[big])) <= 1e-10


@pytest.mark.parametrize("name", ["K4 b3-65-pd1.0"])
def test_round_trip_float32(props, name):
    prop32 = to_float32(props[name])
    thrust, v_a = plane(1001)
    n = inverse.shaft_speed(prop32, jnp.asarray(thrust, jnp.float32), jnp.asarray(v_a, jnp.float32))
    assert n.dtype == jnp.float32 and np.all(np.isfinite(np.asarray(n)))
    # Measured: 1.8e-7 (rounding of n to float32 alone is 6e-8 relative).
    err, _ = round_trip_error(props[name], n, thrust, v_a)
    assert err.max() <= 1e-5


def test_bollard_closed_form(props):
    """v_a = 0: n = sign(T) sqrt(|T| / (0.5 rho A k^2 |C_T(0 or pi)|)) (docs/derivations.md, "Inverse thrust map")."""
    prop = props["K4 b3-65-pd1.0"]  # asymmetric: C_T(pi) != -C_T(0)
    c_t0, c_tpi = (float(prop.model.coefficients(b)[0]) for b in (0.0, np.pi))
    assert c_tpi != pytest.approx(-c_t0, rel=1e-3)
    thrust = np.array([1e-10, 1e-4, 1e-2, 3.0, 80.0, -1e-10, -1e-4, -3.0, -80.0])
    n = np.asarray(inverse.shaft_speed(prop, thrust, 0.0))
    c = np.where(thrust > 0, c_t0, -c_tpi)
    expected = np.sign(thrust) * np.sqrt(np.abs(thrust) / (HALF_RHO_A * K**2 * c))
    np.testing.assert_allclose(n, expected, rtol=1e-12)


def test_zero_thrust_at_speed(props):
    """T* = 0 with v_a != 0: the zero-thrust angle beta_0 (C_T(beta_0) = 0 by brentq), n = v_a cot(beta_0) / k."""
    prop = props["paper"]

    def c_t(beta):
        return float(prop.model.coefficients(beta)[0])

    beta_ahead = brentq(c_t, 0.1, 1.5, xtol=1e-15)  # 24.94 deg (docs/derivations.md, check numbers)
    beta_astern = brentq(c_t, -np.pi + 0.1, -1.7, xtol=1e-15)  # -155.06 deg: the odd symmetry
    assert isinstance(beta_ahead, float) and isinstance(beta_astern, float)
    assert np.rad2deg(beta_ahead) == pytest.approx(24.94, abs=0.01)
    for v_a, beta in ((1.5, beta_ahead), (-1.5, beta_astern)):
        n = float(inverse.shaft_speed(prop, 0.0, v_a))
        assert n == pytest.approx(v_a / np.tan(beta) / K, rel=1e-12)
        # beta_0 in quadrant 1 for v_a > 0 (n > 0), in quadrant 3 for v_a < 0 (n < 0); odd model: n(-v_a) = -n(v_a).
        assert np.sign(n) == np.sign(v_a)
    assert float(inverse.shaft_speed(prop, 0.0, -1.5)) == pytest.approx(-float(inverse.shaft_speed(prop, 0.0, 1.5)))


def test_crossing_of_n_zero(props):
    """T* = T(0, v_a) is reached at n = 0 exactly (the closed-form start), and n changes sign across it."""
    prop = props["L b4-70-pd1.4"]
    for v_a in (2.0, -2.0):
        t0 = float(prop.thrust(0.0, v_a))
        n = np.asarray(inverse.shaft_speed(prop, t0 + np.array([-1e-6, 0.0, 1e-6]), v_a))
        assert abs(n[1]) <= 1e-14  # n = 0 up to the rounding of T(0, v_a) itself
        assert n[0] < 0 < n[2]
        assert np.abs(n[[0, 2]]).max() < 1e-5  # |dn/dT| at n = 0 is O(1): a tiny demand step is a tiny n


def test_handedness_and_homogeneity(props):
    prop = props["K4 b3-65-pd1.0"]
    left = jp.Propeller(prop.model, D, RHO, handedness="left")
    thrust, v_a = plane(201)
    n = np.asarray(inverse.shaft_speed(prop, thrust, v_a))
    np.testing.assert_array_equal(np.asarray(inverse.shaft_speed(left, thrust, v_a)), -n)  # T_left(n) = T_right(-n)
    # Degree 2: n(lambda^2 T, lambda v_a) = lambda n(T, v_a).
    n2 = np.asarray(inverse.shaft_speed(prop, 4.0 * thrust, 2.0 * v_a))
    np.testing.assert_allclose(n2, 2.0 * n, rtol=1e-12, atol=1e-300)


# --- derivatives ---------------------------------------------------------------------------------------------------


POINTS = [(5.0, 0.5), (-7.0, 1.2), (3.0, -2.0), (-2.0, -0.7), (12.0, 0.0), (-12.0, 0.0), (0.0, 1.0), (0.4, 2.5)]


@pytest.mark.parametrize("name", ["K4 b3-65-pd1.0"])
def test_derivatives_implicit_function(props, name):
    """grad n* against the implicit-function formulas and against central differences of the value."""
    prop = props[name]
    f = jax.jit(lambda t, v: inverse.shaft_speed(prop, t, v))
    grad = jax.jit(jax.grad(lambda t, v: inverse.shaft_speed(prop, t, v), argnums=(0, 1)))
    thrust_grad = jax.jit(jax.grad(prop.thrust, argnums=(0, 1)))
    h = 1e-6
    for t, v in POINTS:
        dn_dt, dn_dv = (float(g) for g in grad(t, v))
        n = f(t, v)
        dt_dn, dt_dv = (float(g) for g in thrust_grad(n, v))
        assert dn_dt == pytest.approx(1.0 / dt_dn, rel=1e-12)
        assert dn_dv == pytest.approx(-dt_dv / dt_dn, rel=1e-12, abs=1e-14)
        # Central differences: error h^2 |n'''| + eps |n| / h, so rtol 1e-6.
        assert dn_dt == pytest.approx(float(f(t + h, v) - f(t - h, v)) / (2 * h), rel=1e-6)
        assert dn_dv == pytest.approx(float(f(t, v + h) - f(t, v - h)) / (2 * h), rel=1e-6, abs=1e-8)


def test_paper_check_numbers(props):
    """docs/derivations.md: paper L-model, T* = 5 N, v_a = 0.5 m/s: dn/dT = 0.716173, dn/dv_a = 6.07533."""
    grad = jax.grad(lambda t, v: inverse.shaft_speed(props["paper"], t, v), argnums=(0, 1))(5.0, 0.5)
    assert float(grad[0]) == pytest.approx(0.716173, abs=1e-6)
    assert float(grad[1]) == pytest.approx(6.07533, abs=1e-5)


def test_second_derivatives_and_parameters(props):
    """The Hessian in (T, v_a) against central differences of the gradient, and the derivative with respect to a model
    parameter (c_Lmax) against central differences of roots found by SciPy's brentq (the rule differentiates the
    whole propeller)."""
    prop = props["paper"]

    def n_of(x):
        return inverse.shaft_speed(prop, x[0], x[1])

    hess = jax.jit(jax.hessian(n_of))
    jac = jax.jit(jax.grad(n_of))
    h = 1e-5
    for t, v in POINTS[:4]:
        x = jnp.array([t, v])
        fd = np.stack([(jac(x + h * e) - jac(x - h * e)) / (2 * h) for e in jnp.eye(2)], axis=-1)
        np.testing.assert_allclose(np.asarray(hess(x)), fd, rtol=1e-5, atol=1e-7)

    def model_of(cl_max):
        return jp.LModel(cl_max, 0.0273, 1.0383, np.deg2rad(-1.6157), np.deg2rad(1.9309), prop.model.pitch_angle)

    # Through the paper propeller's map with c_Lmax replaced by the traced value (the table is that of the same
    # model: only the propeller carries derivatives).
    im = inverse.inverse_map(prop)

    def n_of_cl(cl_max, t, v):
        return inverse.shaft_speed(eqx.tree_at(lambda m: m.propeller.model.cl_max, im, cl_max), t, v)

    # The root by SciPy's bracketing solver on the forward thrust (compiled once: the parameter is an argument).
    thrust = jax.jit(lambda cl, n: jp.Propeller(model_of(cl), D, RHO).thrust(n, 0.5))

    def brentq_root(cl_max) -> float:
        # SciPy is unannotated: pyright takes the parameter's type from its default (rtol: float64)
        root = brentq(lambda n: float(thrust(cl_max, n)) - 5.0, 0.0, 100.0, xtol=1e-15, rtol=1e-15)  # pyright: ignore[reportArgumentType]
        assert isinstance(root, float)
        return root

    cl = prop.model.cl_max
    g = jax.grad(n_of_cl)(cl, 5.0, 0.5)
    assert float(n_of_cl(cl, 5.0, 0.5)) == pytest.approx(brentq_root(float(cl)), rel=1e-14)
    # Central differences of the brentq roots: truncation h^2 |n_3| / 6 and rounding 1e-15 / h, so rtol 1e-6.
    fd = (brentq_root(float(cl) + 1e-5) - brentq_root(float(cl) - 1e-5)) / 2e-5
    assert float(g) == pytest.approx(fd, rel=1e-6)
    assert float(g) < 0  # more lift, less shaft speed for the same thrust


def test_origin_convention(props):
    """At T* = v_a = 0: n = 0 with zero derivatives (the documented convention); just outside, finite and equal to
    1 / (dT/dn), growing like |T*|^(-1/2)."""
    prop = props["paper"]
    grad = jax.jit(jax.grad(lambda t, v: inverse.shaft_speed(prop, t, v), argnums=(0, 1)))
    assert float(inverse.shaft_speed(prop, 0.0, 0.0)) == 0.0
    assert [float(g) for g in grad(0.0, 0.0)] == [0.0, 0.0]
    assert np.all(
        np.asarray(jax.jit(jax.hessian(lambda x: inverse.shaft_speed(prop, x[0], x[1])))(jnp.zeros(2))) == 0.0
    )
    slopes = []
    grad_thrust = jax.jit(jax.grad(prop.thrust))
    for t in (1e-8, 1e-4):
        dn_dt = float(grad(t, 0.0)[0])
        n = inverse.shaft_speed(prop, t, 0.0)
        assert dn_dt == pytest.approx(1.0 / float(grad_thrust(n, 0.0)), rel=1e-12)
        slopes.append(dn_dt)
    assert slopes[0] / slopes[1] == pytest.approx(100.0, rel=1e-9)  # sqrt(1e4): n ~ sqrt(T)
    # Inside the origin disk T is identically 0 (T* = 1e-160 N): value from the start, derivative 0, all finite.
    assert np.isfinite(float(inverse.shaft_speed(prop, 1e-160, 0.0)))
    assert float(grad(1e-160, 0.0)[0]) == 0.0


# --- the reusable map ------------------------------------------------------------------------------------------


def test_inverse_map_reuse_table_alone_and_segments(props):
    """A map built once gives the same n as shaft_speed(propeller); without the Newton step the table alone meets
    1e-10 of the thrust terms (measured 9.4e-12 and 2.2e-11 with the defaults); every segment spans at most 0.1 deg of
    advance angle unless its cell has the most segments allowed (atan2 of the tabulated operating points: an
    independent check of the refinement)."""
    # The K4 fit, and the L fit of B4-70 P/D 0.6 (g = 3.5e-5: the most segments of the bundled fits, 41120, whose
    # offsets need all 31 bits of the packed cells).
    pd06 = jp.Propeller(jp.load_fit("fits/results/b4-70-pd0.6.json"), D, RHO)
    for prop in (props["K4 b3-65-pd1.0"], pd06):
        thrust, v_a = plane(1001)
        im = inverse.inverse_map(prop)
        n_prop = inverse.shaft_speed(prop, thrust, v_a)
        assert round_trip_error(prop, n_prop, thrust, v_a)[0].max() <= 1e-14  # measured 4.4e-16 and 4.0e-16
        if prop is not pd06:  # once: the map closed over by jit (its tables constants of the compiled function)
            n_map = jax.jit(lambda t, v, im=im: inverse.shaft_speed(im, t, v))(thrust, v_a)
            np.testing.assert_allclose(np.asarray(n_map), np.asarray(n_prop), rtol=1e-14, atol=1e-300)
        assert float(inverse.shaft_speed(im, 5.0, 0.5)) == float(inverse.shaft_speed(prop, 5.0, 0.5))
        table_only = inverse.inverse_map(prop, polish=False)
        err, _ = round_trip_error(prop, inverse.shaft_speed(table_only, thrust, v_a), thrust, v_a)
        assert 1e-14 < err.max() <= 1e-10  # not at rounding: the Newton step is what removes the rest
        # The segments: starts p_k from the packed cells, operating points (x, y) = (a0, y(p)) on the diamond.
        cells = np.asarray(im.cells)
        count = cells & ((1 << im.shift) - 1)
        first = cells >> im.shift
        assert first[0] == 0 and np.all(first[1:] == first[:-1] + count[:-1]) and count.sum() == im.segments
        cell = np.repeat(np.arange(cells.size), count)
        p = (cell + (np.arange(im.segments) - first[cell]) / count[cell]) * (4.0 / cells.size)
        y = np.where(p <= 2, 1.0 - np.abs(p - 1.0), -(1.0 - np.abs(3.0 - p)))
        beta = np.unwrap(np.arctan2(y, np.asarray(im.a0)))
        step = np.rad2deg(np.abs(np.diff(beta)))
        assert np.all(np.diff(beta) <= 0)  # beta decreases as p (and n at fixed v_a) increases
        assert 359.9 <= np.rad2deg(beta[0] - beta[-1]) < 360.0  # the whole circle, less the last segment
        # At most 0.1 deg per segment, except in cells where that would need more than the cap (g ~ 1e-4: one cell
        # of the K4 fit, whose segments are then 1/16384 of a cell wide, 1.2e-7 in p).
        capped = count[cell[:-1]] == inverse.MAX_SEGMENTS_PER_CELL
        assert step[~capped].max() <= 0.1 * 1.001
        assert capped.sum() <= 2 * inverse.MAX_SEGMENTS_PER_CELL


def test_inverse_map_derivatives_and_arguments(props):
    """Derivatives through a map: dn/dT = 1 / (dT/dn), and with respect to the propeller held by the map: at v_a = 0,
    T is proportional to rho n^2, so dn/drho = -n / (2 rho). Bad arguments are ValueErrors naming them."""
    prop = props["paper"]
    im = inverse.inverse_map(prop)
    n = inverse.shaft_speed(im, 5.0, 0.0)
    assert float(jax.grad(lambda t: inverse.shaft_speed(im, t, 0.0))(5.0)) == pytest.approx(
        1.0 / float(jax.grad(prop.thrust)(n, 0.0)), rel=1e-12
    )
    dn_drho = jax.grad(lambda rho: inverse.shaft_speed(eqx.tree_at(lambda m: m.propeller.rho, im, rho), 5.0, 0.0))
    assert float(dn_drho(jnp.asarray(RHO))) == pytest.approx(-float(n) / (2 * RHO), rel=1e-12)
    with pytest.raises(ValueError, match="cells must be a positive multiple of 4"):
        inverse.inverse_map(prop, cells=1002)
    with pytest.raises(ValueError, match="angle_step_deg"):
        inverse.inverse_map(prop, angle_step_deg=0.0)
    with pytest.raises(ValueError, match="origin smoothing"):
        inverse.inverse_map(prop.smoothed(0.05))
    with pytest.raises(TypeError, match="Propeller or an InverseMap"):
        inverse.shaft_speed(prop.model, 1.0, 0.0)


# --- transformations -----------------------------------------------------------------------------------------------


def test_vmap_jit_and_no_retrace(props):
    prop = props["paper"]
    thrust, v_a = plane(101)
    direct = np.asarray(inverse.shaft_speed(prop, thrust, v_a))
    mapped = jax.vmap(lambda t, v: inverse.shaft_speed(prop, t, v))(thrust, v_a)
    np.testing.assert_allclose(np.asarray(mapped), direct, rtol=1e-14)  # fusion may differ by an ulp
    f = jax.jit(lambda t, v: inverse.shaft_speed(prop, t, v))
    for scale in (1.0, 2.0, -3.0):
        np.testing.assert_allclose(np.asarray(f(scale * thrust, v_a)), inverse.shaft_speed(prop, scale * thrust, v_a))
    assert f._cache_size() == 1  # pyright: ignore[reportAttributeAccessIssue]
    # An equal but distinct propeller, closed over by a new jit after eager calls: the caches of the check and of
    # the map compare models by value concretely, not as traced booleans.
    copy = jp.Propeller(jp.LModel.paper(), D, RHO)
    copied = jax.jit(lambda t: inverse.shaft_speed(copy, t, v_a))(thrust)
    np.testing.assert_allclose(np.asarray(copied), direct, rtol=1e-14)  # an ulp: constants fuse differently
    # Broadcasting: a column of demands against a row of speeds.
    grid = inverse.shaft_speed(prop, thrust[:5, None], v_a[None, :7])
    assert grid.shape == (5, 7)
    np.testing.assert_allclose(
        np.asarray(grid[2, 3]), np.asarray(inverse.shaft_speed(prop, thrust[2], v_a[3])), rtol=1e-14
    )


# --- refusals ------------------------------------------------------------------------------------------------------


def test_refuses_a_non_monotone_model(b4_70):
    """The Wageningen B4-70 P/D 1.0 series has g < 0 near beta = -100 deg: refused, naming the model and the angle."""
    prop = jp.Propeller(jp.resolve("b4-70-pd1.0").model(), D, RHO)
    # NumPy oracle: g = 2 C_T cos - C_T' sin, C_T' by central differences of the NumPy series (h = 1e-6).
    beta = np.linspace(-np.pi, np.pi, 36000, endpoint=False)
    slope = (numpy_fourier(b4_70, beta + 1e-6)[0] - numpy_fourier(b4_70, beta - 1e-6)[0]) / 2e-6
    g = 2 * numpy_fourier(b4_70, beta)[0] * np.cos(beta) - slope * np.sin(beta)
    assert g.min() < -0.5
    with pytest.raises(ValueError, match=r"FourierModel model is not monotone.*beta = (-?[0-9.]+) deg") as info:
        inverse.shaft_speed(prop, 5.0, 0.5)
    reported = float(info.value.args[0].split("beta = ")[1].split(" deg")[0])
    assert reported == pytest.approx(np.rad2deg(beta[np.argmin(g)]), abs=0.05)
    with pytest.raises(ValueError, match="not monotone"):  # closed over by jit: checked at tracing
        jax.jit(lambda t: inverse.shaft_speed(prop, t, 0.5))(5.0)
    # Traced model (passed through filter_jit): the in-graph check raises at run time. The series' first 6 harmonics
    # (compiled in a third of the time of all 30) are not monotone either: g = -0.36 near -98 deg.
    assert isinstance(prop.model, jp.FourierModel)
    a_t, b_t, a_q, b_q = (c[:7] for c in (prop.model.a_t, prop.model.b_t, prop.model.a_q, prop.model.b_q))
    truncated = jp.Propeller(jp.FourierModel(a_t, b_t, a_q, b_q), D, RHO)
    c_t = [np.asarray(truncated.model.coefficients(b)[0]) for b in (beta - 1e-6, beta, beta + 1e-6)]
    assert (2 * c_t[1] * np.cos(beta) - (c_t[2] - c_t[0]) / 2e-6 * np.sin(beta)).min() < -0.3
    with pytest.raises(Exception, match="not monotone"):
        jax.block_until_ready(eqx.filter_jit(inverse.shaft_speed)(truncated, 5.0, 0.5))


def test_traced_monotone_model_passes(props):
    prop = props["paper"]
    n = eqx.filter_jit(inverse.shaft_speed)(prop, 5.0, 0.5)
    assert float(n) == pytest.approx(float(inverse.shaft_speed(prop, 5.0, 0.5)), rel=1e-14)


def test_refuses_origin_smoothing_and_bad_arguments(props):
    with pytest.raises(ValueError, match="origin smoothing"):
        inverse.shaft_speed(props["paper"].smoothed(0.05), 1.0, 0.0)
    with pytest.raises(TypeError, match="must be a Propeller or an InverseMap"):
        inverse.shaft_speed(jp.LModel.paper(), 1.0, 0.0)  # pyright: ignore[reportArgumentType]
    with pytest.raises(TypeError, match="must be a Thruster"):
        jp.sim.voltage_for_thrust(props["paper"], 1.0, 0.0)
    assert inverse.check_invertible(props["paper"]) == pytest.approx(0.0598, abs=1e-4)  # docs/derivations.md


# --- the thruster's steady-state voltage -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def t200():
    return jp.sim.Thruster.t200(jp.LModel.paper())


@pytest.fixture(scope="module")
def setpoint(t200):
    """`voltage_for_thrust` of the T200, compiled once for every test of the module."""
    return jax.jit(lambda t, v: jp.sim.voltage_for_thrust(t200, t, v))


@pytest.mark.parametrize(("thrust", "v_a"), [(30.0, 0.0), (20.0, 1.0), (-15.0, 0.5), (51.436227, 0.0)])
def test_voltage_round_trip_through_steady_state(t200, setpoint, thrust, v_a):
    """The steady state reached at the returned voltage (Thruster.steady_speed, bisection to 1e-10) is the shaft speed
    of the demanded thrust, and gives that thrust; dn/dt = 0 there; the power balance closes."""
    sp = setpoint(thrust, v_a)
    n_ss = t200.steady_speed(float(sp.voltage), v_a)
    assert n_ss == pytest.approx(float(sp.shaft_speed), rel=1e-9)
    assert float(t200.propeller.thrust(n_ss, v_a)) == pytest.approx(thrust, rel=1e-8)
    accel = float(t200.shaft_acceleration(sp.voltage, sp.shaft_speed, v_a))
    assert abs(accel) <= 1e-9 * float(sp.shaft_speed) ** 2
    balance = sp.copper_power + sp.friction_power + sp.shaft_power
    assert float(sp.electrical_power) == pytest.approx(float(balance), rel=1e-12)
    assert float(sp.current) == pytest.approx(float(t200.powers(sp.voltage, sp.shaft_speed, v_a).current), rel=1e-12)
    assert np.sign(float(sp.voltage)) == np.sign(thrust)
    assert bool(sp.within_limit) == (abs(float(sp.voltage)) <= 16.0)
    if thrust == 51.436227:  # the T200's 16 V bollard point, to which Thruster.t200 corrects the model
        # The DC-equivalent motor (Kv, R fitted to 12 bench points) gives 15.97 V there: the fit's residual.
        assert float(sp.voltage) == pytest.approx(16.0, rel=5e-3)


def test_voltage_derivative_and_json(t200):
    def volts(t):
        return jp.sim.voltage_for_thrust(t200, t, 0.5).voltage

    g = float(jax.grad(volts)(20.0))
    fd = float(volts(20.0 + 1e-5) - volts(20.0 - 1e-5)) / 2e-5
    assert g == pytest.approx(fd, rel=1e-6)
    assert g > 0
    sp = jp.sim.voltage_for_thrust(t200, jnp.array([0.0, 10.0]), 0.0)
    doc = sp.to_json()
    assert doc["shaft_speed"][0] == 0.0 and doc["voltage"][0] == 0.0 and doc["within_limit"] == [True, True]
    assert jax.grad(volts)(0.0) is not None and np.isfinite(float(jax.grad(lambda t: volts(t))(0.0)))
