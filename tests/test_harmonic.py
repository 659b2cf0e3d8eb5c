"""The harmonic lift/drag model of order K (jaxprop.models.HarmonicModel): the L-model as a special case, exact
passivity, the rotation identities against plain NumPy, the single-pass path, the origin, symmetry, transformations,
JSON."""

import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import check_derivatives, to_float32

import jaxprop as jp
from jaxprop.models import HarmonicModel

ANGLES = np.linspace(-2 * np.pi, 2 * np.pi, 10_000)


def random_model(rng, order, phi=None):
    """Parameters of a propeller-like size: lift and drag of order 1, with harmonics decaying."""
    decay = 1.0 / (1.0 + np.arange(order + 1))
    a, b, zr, zi = rng.normal(size=(4, order + 1)) * decay
    phi = rng.uniform(0.1, 0.6) if phi is None else phi
    return HarmonicModel(a, b, zr, zi, phi)


def random_lmodel(rng):
    cd_min = rng.uniform(0.0, 0.1)
    return jp.LModel(
        rng.uniform(0.2, 1.0),
        cd_min,
        cd_min + rng.uniform(0.2, 1.5),
        rng.uniform(-0.3, 0.3),
        rng.uniform(-0.3, 0.3),
        rng.uniform(0.1, 0.6),
    )


def numpy_lift_drag(model, alpha):
    """Plain NumPy oracle: one cos/sin (complex exponential) call per harmonic, h as a complex sum."""
    alpha = np.asarray(alpha, dtype=float)[..., None]
    k = np.arange(model.order + 1)
    a, b = np.asarray(model.a), np.asarray(model.b)
    c_l = np.cos(k * alpha) @ a + np.sin(k * alpha)[..., 1:] @ b[1:]
    h = np.exp(1j * k * alpha) @ (np.asarray(model.zr) + 1j * np.asarray(model.zi))
    return c_l, np.abs(h) ** 2


def numpy_coefficients(model, beta):
    """(C_T, C_Q) by the rotation of docs/conventions.md with cos/sin of beta, alpha = phi - beta."""
    beta = np.asarray(beta, dtype=float)
    c_l, c_d = numpy_lift_drag(model, float(model.pitch_angle) - beta)
    return c_l * np.cos(beta) - c_d * np.sin(beta), (c_l * np.sin(beta) + c_d * np.cos(beta)) * 0.35


# --- the L-model as a special case ------------------------------------------------------------------------------


@pytest.mark.parametrize("order", range(2, 9))
def test_l_model_is_a_special_case(paper_l, order):
    # from_lmodel: a_2 = -c_Lmax sin 2 o_L, b_2 = c_Lmax cos 2 o_L and c_D = |z_0 + z_2 e^{2 i alpha}|^2 give the
    # L-model's C_T, C_Q to 1e-12 (values of order 1) on 10^4 angles, for the paper's model and random valid ones.
    rng = np.random.default_rng(order)
    for lm in [paper_l, *(random_lmodel(rng) for _ in range(4))]:
        hm = HarmonicModel.from_lmodel(lm, order=order)
        assert hm.order == order and hm.n_parameters == 4 * order + 2
        for ours, theirs in zip(hm.coefficients(ANGLES), lm.coefficients(ANGLES), strict=True):
            assert np.max(np.abs(np.asarray(ours) - np.asarray(theirs))) < 1e-12
        alpha = ANGLES[::10]
        for ours, theirs in zip(hm.lift_drag(alpha), lm.lift_drag(alpha), strict=True):
            assert np.max(np.abs(np.asarray(ours) - np.asarray(theirs))) < 1e-12
        x, y = rng.normal(size=(2, 200)) * np.array([[3.0], [1.0]])
        for ours, theirs in zip(hm.scaled_coefficients(x, y), lm.scaled_coefficients(x, y), strict=True):
            assert np.max(np.abs(np.asarray(ours) - np.asarray(theirs))) < 1e-12 * np.max(x * x + y * y)


def test_from_lmodel_drag_factor(paper_l):
    # docs/derivations.md ("Exact passivity for higher-order drag"): for the paper's model |z_0| = 0.59210 and
    # |z_2| = 0.42687 (its printed digits, the L-model's (sqrt(c_Dmax) +- sqrt(c_Dmin)) / 2).
    hm = HarmonicModel.from_lmodel(paper_l, order=3)
    assert abs(np.hypot(float(hm.zr[0]), float(hm.zi[0])) - 0.59210) < 5e-6
    assert abs(np.hypot(float(hm.zr[2]), float(hm.zi[2])) - 0.42687) < 5e-6
    assert not np.any(np.asarray([hm.a[1], hm.a[3], hm.b[1], hm.b[3], hm.zr[1], hm.zi[3]]))


def test_from_lmodel_refuses_bad_arguments(paper_l):
    for order in (1, 0, 2.0, True):
        with pytest.raises(ValueError, match="order must be an integer >= 2"):
            HarmonicModel.from_lmodel(paper_l, order=order)  # pyright: ignore[reportArgumentType]
    with pytest.raises(TypeError, match="lm must be an LModel"):
        HarmonicModel.from_lmodel(jp.HModel(0.5, 1.0, 0.3))  # pyright: ignore[reportArgumentType]


def test_library_reports_agree_with_the_l_model(paper_l):
    # jaxprop.models.passivity works on any CoefficientModel: the harmonic form of the paper's L-model has its
    # monotonicity margins (same curves, same sampling) to 1e-9, and its sampled minimum drag is the L-model's
    # c_D minimised over the same 14400 angles (NumPy, 1e-12); that lies within 2e-7 of c_Dmin = 0.0273 (spacing
    # 0.025 deg: (h/2)^2 c_D''/2 with c_D'' = 2 (c_Dmax - c_Dmin)).
    hm = HarmonicModel.from_lmodel(paper_l, order=4)
    ours, theirs = jp.models.monotonicity(hm), jp.models.monotonicity(paper_l)
    assert abs(ours.thrust_margin - theirs.thrust_margin) < 1e-9
    assert abs(ours.torque_margin - theirs.torque_margin) < 1e-9
    assert ours.monotone_thrust == theirs.monotone_thrust
    sampled = jp.models.passivity(hm).min_drag_coefficient
    beta = np.linspace(-np.pi, np.pi, jp.models.DEFAULT_SAMPLES, endpoint=False)
    alpha = float(paper_l.pitch_angle) - beta
    oracle = np.min(0.0273 + 0.5 * (1.0383 - 0.0273) * (1 - np.cos(2 * (alpha - float(paper_l.o_d)))))
    assert abs(sampled - oracle) < 1e-12
    assert 0 <= sampled - 0.0273 < 2e-7


# --- passivity by construction ----------------------------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 2, 4, 8])
def test_drag_is_nonnegative_everywhere(order):
    # c_D = |h|^2 >= 0 exactly (a sum of two squares) at 10^5 angles for random parameters, and its minimum equals
    # the NumPy oracle's (complex sum) to 1e-12 relative to the largest c_D. The expanded form used on the hot path
    # (C_T, C_Q rotated back) agrees with the oracle to 1e-12 as well.
    rng = np.random.default_rng(10 + order)
    alpha = np.linspace(-np.pi, np.pi, 100_000, endpoint=False)
    for _ in range(5):
        hm = random_model(rng, order)
        beta = float(hm.pitch_angle) - alpha
        c_d = np.asarray(hm.drag_coefficient(beta))
        oracle = numpy_lift_drag(hm, alpha)[1]
        scale = np.max(oracle)
        assert np.min(c_d) >= 0.0
        assert abs(np.min(c_d) - np.min(oracle)) < 1e-12 * scale
        assert np.max(np.abs(c_d - oracle)) < 1e-12 * scale
        expanded = np.asarray(jp.thrust_torque_to_lift_drag(*hm.coefficients(beta), beta)[1])
        assert np.max(np.abs(expanded - oracle)) < 1e-12 * scale


def test_drag_touching_zero_stays_passive():
    # h with a root on the unit circle at alpha_0 = 0.7: c_D(alpha_0) = 0 (min of the oracle 0 to 1e-30), the model's
    # c_D there is >= 0 and below 1e-28, and the propeller's power balance T v_a - Q omega = -0.5 rho A r^3 c_D is
    # <= 0 to rounding (1e-12 of the scale 0.5 rho A r^3 max c_D) on 2000 random operating points, both signs.
    alpha0 = 0.7
    g = np.array([0.6 + 0.1j, -0.2 + 0.3j, 0.05j])  # a cofactor; h(e^{ia}) = (e^{ia} - e^{i alpha0}) g(e^{ia})
    z = np.convolve([-np.exp(1j * alpha0), 1.0], g)
    hm = HarmonicModel(np.r_[0.1, 0.4, -0.2, 0.05], np.r_[0.0, 0.3, 0.1, 0.0], np.real(z), np.imag(z), 0.4)
    assert numpy_lift_drag(hm, alpha0)[1] < 1e-30
    at_zero = float(hm.lift_drag(alpha0)[1])
    assert 0.0 <= at_zero < 1e-28
    prop = jp.Propeller(hm, 0.2)
    rng = np.random.default_rng(3)
    n, v_a = rng.uniform(-20, 20, 2000), rng.uniform(-3, 3, 2000)
    margin = np.asarray(prop.passivity_margin(n, v_a))
    r = np.hypot(0.7 * np.pi * 0.2 * n, v_a)
    scale = 0.5 * 1025 * np.pi * 0.01 * r**3 * np.max(numpy_lift_drag(hm, ANGLES)[1])
    assert np.all(margin <= 1e-12 * scale)
    assert np.allclose(margin, -np.asarray(prop.dissipated_power(n, v_a)), rtol=0, atol=1e-12 * np.max(scale))


# --- the rotation identities against NumPy ----------------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 3, 6])
def test_rotation_against_numpy(order):
    # (C_T, (2/0.7) C_Q) = (c_L, c_D) rotated by beta, alpha = phi - beta: the library (Fourier coefficients in beta
    # by product-to-sum, recurrence per point) against NumPy with cos/sin per harmonic, 1e-12 (values of order 1).
    rng = np.random.default_rng(order)
    hm = random_model(rng, order)
    ref_t, ref_q = numpy_coefficients(hm, ANGLES)
    c_t, c_q = hm.coefficients(ANGLES)
    assert np.max(np.abs(np.asarray(c_t) - ref_t)) < 1e-12
    assert np.max(np.abs(np.asarray(c_q) - ref_q)) < 1e-12
    # The same through the lift/drag frame, the Fourier equivalent and the propeller with atan2 (both handednesses).
    ref_l, ref_d = numpy_lift_drag(hm, ANGLES)
    c_l, c_d = hm.lift_drag(ANGLES)
    assert np.max(np.abs(np.asarray(c_l) - ref_l)) < 1e-12 and np.max(np.abs(np.asarray(c_d) - ref_d)) < 1e-12
    four_t, four_q = hm.to_fourier().coefficients(ANGLES)
    assert np.max(np.abs(np.asarray(four_t) - ref_t)) < 1e-12 and np.max(np.abs(np.asarray(four_q) - ref_q)) < 1e-12
    n, v_a = rng.uniform(-20, 20, 500), rng.uniform(-3, 3, 500)
    for handedness in ("right", "left"):
        sign = 1.0 if handedness == "right" else -1.0
        t, q = jp.Propeller(hm, 0.2, handedness=handedness).thrust_torque(n, v_a)
        x = sign * 0.7 * np.pi * 0.2 * n
        r2 = x * x + v_a * v_a
        ref_t, ref_q = numpy_coefficients(hm, np.arctan2(v_a, x))
        dyn = 0.5 * 1025.0 * np.pi * 0.04 / 4 * r2
        assert np.max(np.abs(np.asarray(t) - dyn * ref_t) / dyn) < 1e-12
        assert np.max(np.abs(np.asarray(q) - sign * 0.2 * dyn * ref_q) / dyn) < 1e-12


def test_b0_has_no_effect():
    # b_0 multiplies sin(0 alpha) = 0: changing it changes nothing (exactly).
    rng = np.random.default_rng(4)
    hm = random_model(rng, 3)
    other = HarmonicModel(hm.a, hm.b.at[0].set(5.0), hm.zr, hm.zi, hm.pitch_angle)
    for u, v in zip(hm.coefficients(ANGLES), other.coefficients(ANGLES), strict=True):
        assert np.array_equal(np.asarray(u), np.asarray(v))


def test_common_phase_of_z_has_no_effect():
    # c_D = |h|^2 is invariant under z -> e^{i t} z (n_parameters counts one parameter less): to 1e-13.
    rng = np.random.default_rng(5)
    hm = random_model(rng, 4)
    z = (np.asarray(hm.zr) + 1j * np.asarray(hm.zi)) * np.exp(0.9j)
    other = HarmonicModel(hm.a, hm.b, z.real, z.imag, hm.pitch_angle)
    for u, v in zip(hm.coefficients(ANGLES), other.coefficients(ANGLES), strict=True):
        assert np.max(np.abs(np.asarray(u) - np.asarray(v))) < 1e-13


# --- the single-pass path ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("order", [1, 4, 8])
def test_single_pass_equals_the_polar_path(order):
    # scaled_coefficients (one rsqrt, recurrence on (x, y) / r) against the base class's (cos, sin) path
    # (polar_unit, divisions): equal to 1e-12 relative to r^2 max|C|, at random (x, y) of both signs and scales from
    # 1e-12 to 1e3, including points of size 1e-12.
    rng = np.random.default_rng(20 + order)
    hm = random_model(rng, order)
    size = 10.0 ** rng.uniform(-12, 3, 2000)
    size[:100] = 1e-12
    x, y = rng.normal(size=(2, 2000)) * size
    r2 = x * x + y * y
    c_max = max(np.max(np.abs(c)) for c in numpy_coefficients(hm, ANGLES))
    fast = hm.scaled_coefficients(x, y)
    slow = jp.CoefficientModel.scaled_coefficients(hm, x, y)
    for a, b in zip(fast, slow, strict=True):
        assert np.max(np.abs(np.asarray(a) - np.asarray(b)) / (r2 * c_max)) < 1e-12


def test_gradient_and_hessian_against_finite_differences():
    # Away from the origin the propeller's Jacobian matches central differences of the value (h = 1e-6: error
    # ~ h^2 |f'''| + 1e-16 |f| / h) and the Hessian central differences of the Jacobian, rtol 1e-6.
    hm = random_model(np.random.default_rng(6), 5)
    f = jax.jit(lambda x: jnp.stack(jp.Propeller(hm, 0.2).thrust_torque(x[0], x[1])))
    check_derivatives(f)


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_origin_is_safe(dtype):
    # docs/derivations.md, "Homogeneity and the origin": like the L-model's single-pass form, the function is 0
    # inside r^2 <= sqrt(tiny), so value, gradient and Hessian are exactly 0 at n = v_a = 0; everything is finite
    # there and just outside the cut-off (r^2 = 1e-154 in float64, 1e-19 in float32), in both precisions, and the
    # derivatives with respect to the parameters at the origin are 0.
    prop = jp.Propeller(random_model(np.random.default_rng(7), 4), 0.2)
    if dtype == jnp.float32:
        prop = to_float32(prop)
    f = jax.jit(lambda x: jnp.stack(prop.thrust_torque(x[0], x[1])))
    zero = jnp.zeros(2, dtype=dtype)
    assert np.array_equal(np.asarray(f(zero)), np.zeros(2))
    assert np.array_equal(np.asarray(jax.jacfwd(f)(zero)), np.zeros((2, 2)))
    assert np.array_equal(np.asarray(jax.jacrev(f)(zero)), np.zeros((2, 2)))
    hessian, jacfwd, jacrev = jax.jit(jax.hessian(f)), jax.jit(jax.jacfwd(f)), jax.jit(jax.jacrev(f))
    assert np.array_equal(np.asarray(hessian(zero)), np.zeros((2, 2, 2)))
    cutoff = float(np.sqrt(np.sqrt(jnp.finfo(dtype).tiny)))  # r at the cut-off, in m/s
    k = 0.7 * np.pi * 0.2
    for r in (0.5 * cutoff, 1.01 * cutoff, 2 * cutoff, 1e3 * cutoff, 1e-3, 1.0):
        x = jnp.array([0.8 * r / k, -0.6 * r], dtype=dtype)
        for value in (f(x), jacfwd(x), jacrev(x), hessian(x)):
            assert value.dtype == dtype and np.all(np.isfinite(np.asarray(value))), r
    grads = eqx.filter_jit(eqx.filter_grad(lambda p: p.thrust(zero[0], zero[1]) + p.torque(zero[0], zero[1])))(prop)
    hess_p = eqx.filter_jit(eqx.filter_hessian(lambda p: p.thrust(zero[0], zero[1])))(prop)
    for leaf in jax.tree.leaves(eqx.filter((grads, hess_p), eqx.is_inexact_array)):
        assert np.all(np.isfinite(np.asarray(leaf))) and not np.any(np.asarray(leaf))


def test_hessian_is_degree_zero_homogeneous():
    # docs/derivations.md ("Homogeneity and the origin"): T is homogeneous of degree 2, so its Hessian is the same
    # along a ray; at r = 1e-2, 1e-5, 1e-9 m/s (all above the cut-off) the Hessians agree to 1e-9 relative.
    prop = jp.Propeller(random_model(np.random.default_rng(8), 4), 0.2)
    hessian = jax.jit(jax.hessian(lambda x: prop.thrust(x[0], x[1])))
    direction = jnp.array([0.3, -0.8])
    ref = np.asarray(hessian(1e-2 * direction))
    for s in (1e-5, 1e-9):
        assert np.allclose(np.asarray(hessian(s * direction)), ref, rtol=1e-9, atol=1e-9 * np.max(np.abs(ref)))


@pytest.mark.parametrize(("dtype", "size"), [(jnp.float32, 1e30), (jnp.float64, 1e200)])
def test_overflow_gives_signed_infinity(dtype, size):
    # Where r^2 overflows, r^2 C_T is +-inf with the sign of C_T(beta) (NumPy oracle), never NaN, and 0 where C is 0.
    hm = random_model(np.random.default_rng(9), 3)
    m = to_float32(hm) if dtype == jnp.float32 else hm
    beta = np.linspace(-np.pi, np.pi, 37)
    x, y = (size * np.cos(beta)).astype(dtype), (size * np.sin(beta)).astype(dtype)
    ref_t, ref_q = numpy_coefficients(hm, beta)
    for value, ref in zip(m.scaled_coefficients(jnp.asarray(x), jnp.asarray(y)), (ref_t, ref_q), strict=True):
        value = np.asarray(value)
        assert np.all(np.isinf(value))
        assert np.array_equal(np.sign(value), np.sign(ref))
    # A model that is exactly 0 (all parameters 0) gives 0 there, not inf * 0 = NaN.
    a, b, zr, zi = np.zeros((4, 4))
    zero = HarmonicModel(a, b, zr, zi, 0.3)
    zero = to_float32(zero) if dtype == jnp.float32 else zero
    for value in zero.scaled_coefficients(jnp.asarray(x), jnp.asarray(y)):
        assert np.array_equal(np.asarray(value), np.zeros(beta.size))


# --- symmetry ---------------------------------------------------------------------------------------------------


def test_odd_harmonics_in_alpha_break_the_symmetry():
    # Harmonic k of c_L, c_D in alpha gives harmonics k +- 1 of C in beta. An even model (an L-model) plus
    # a_1 cos(alpha) has C_T(beta) + C_T(beta + pi) = 2 a_1 cos(phi - beta) cos(beta) and
    # (2/0.7)(C_Q(beta) + C_Q(beta + pi)) = 2 a_1 cos(phi - beta) sin(beta) (the odd part of c_L, rotated), to
    # 1e-13: not zero, ahead and astern differ.
    base = HarmonicModel.from_lmodel(jp.LModel.paper(), order=3)
    a_1, phi = 0.05, float(base.pitch_angle)
    hm = HarmonicModel(base.a.at[1].set(a_1), base.b, base.zr, base.zi, phi)
    (t0, q0), (t1, q1) = hm.coefficients(ANGLES), hm.coefficients(ANGLES + np.pi)
    assert np.max(np.abs(np.asarray(t0 + t1) - 2 * a_1 * np.cos(phi - ANGLES) * np.cos(ANGLES))) < 1e-13
    assert np.max(np.abs(np.asarray(q0 + q1) / 0.35 - 2 * a_1 * np.cos(phi - ANGLES) * np.sin(ANGLES))) < 1e-13
    assert np.max(np.abs(np.asarray(t0 + t1))) > 0.09  # 2 a_1 max|cos(phi - b) cos b| = 0.1 (1 + cos phi) / 2


@pytest.mark.parametrize("z_parity", [0, 1])
def test_even_harmonics_in_alpha_keep_the_symmetry(z_parity):
    # Only even harmonics in alpha: c_L with even k only, and c_D = |h|^2 with the nonzero z_k all of one parity
    # (even or odd k: the products z_j conj(z_k) then have even j - k), so C has odd harmonics in beta only and
    # C(beta + pi) = -C(beta) to 1e-13 (docs/derivations.md, "Symmetry of odd-harmonic models").
    rng = np.random.default_rng(11)
    even = (np.arange(7) % 2 == 0).astype(float)
    same = (np.arange(7) % 2 == z_parity).astype(float)
    a, b, zr, zi = rng.normal(size=(4, 7))
    hm = HarmonicModel(a * even, b * even, zr * same, zi * same, 0.35)
    (t0, q0), (t1, q1) = hm.coefficients(ANGLES), hm.coefficients(ANGLES + np.pi)
    assert np.max(np.abs(np.asarray(t0 + t1))) < 1e-13 and np.max(np.abs(np.asarray(q0 + q1))) < 1e-13
    a_t, _, a_q, _ = (np.asarray(c) for c in hm.fourier_coefficients())
    assert not np.any(a_t[::2]) and not np.any(a_q[::2])  # no even harmonic of C at all
    # Propeller form: T(-n, -v_a) = -T(n, v_a).
    prop = jp.Propeller(hm, 0.2)
    n, v_a = rng.uniform(-20, 20, 100), rng.uniform(-3, 3, 100)
    t, q = prop.thrust_torque(n, v_a)
    t_m, q_m = prop.thrust_torque(-n, -v_a)
    assert np.allclose(np.asarray(t_m), -np.asarray(t), rtol=1e-13, atol=1e-13 * np.max(np.abs(np.asarray(t))))
    assert np.allclose(np.asarray(q_m), -np.asarray(q), rtol=1e-13, atol=1e-13 * np.max(np.abs(np.asarray(q))))


# --- transformations --------------------------------------------------------------------------------------------


def test_parameter_gradient_matches_finite_differences():
    # The thrust at one operating point, differentiated with respect to every parameter (through the beta-frame
    # coefficients and the recurrence's custom JVP), against central differences (h = 1e-6, rtol 1e-7).
    hm = random_model(np.random.default_rng(12), 4)
    prop = jp.Propeller(hm, 0.2)

    def thrust(m):
        return jp.Propeller(m, 0.2).thrust(7.0, 1.1)

    grads = jax.jit(jax.grad(thrust))(hm)
    h = 1e-6
    for name in ("a", "b", "zr", "zi"):
        for i in range(hm.order + 1):
            step = jnp.zeros(hm.order + 1).at[i].set(h)
            up = eqx.tree_at(lambda m, name=name: getattr(m, name), hm, getattr(hm, name) + step)
            down = eqx.tree_at(lambda m, name=name: getattr(m, name), hm, getattr(hm, name) - step)
            fd = (float(thrust(up)) - float(thrust(down))) / (2 * h)
            assert float(getattr(grads, name)[i]) == pytest.approx(fd, rel=1e-7, abs=1e-9), (name, i)
    fd_phi = (
        float(thrust(eqx.tree_at(lambda m: m.pitch_angle, hm, hm.pitch_angle + h)))
        - float(thrust(eqx.tree_at(lambda m: m.pitch_angle, hm, hm.pitch_angle - h)))
    ) / (2 * h)
    assert float(grads.pitch_angle) == pytest.approx(fd_phi, rel=1e-7)
    assert float(prop.thrust(7.0, 1.1)) == pytest.approx(float(jax.jit(thrust)(hm)), rel=1e-15)


def test_vmap_over_models_and_points():
    # A batch of models (stacked leaves) and a batch of points: vmap gives each model's own values (to 1e-15).
    rng = np.random.default_rng(13)
    models = [random_model(rng, 3, phi=0.4) for _ in range(3)]
    batch = jax.tree.map(lambda *xs: jnp.stack(xs), *models)
    beta = jnp.linspace(-3, 3, 11)
    c_t = eqx.filter_vmap(lambda m: m.coefficients(beta)[0])(batch)
    for i, m in enumerate(models):
        assert np.allclose(np.asarray(c_t[i]), np.asarray(m.coefficients(beta)[0]), rtol=0, atol=1e-15)
    prop = jp.Propeller(models[0], 0.2)
    n, v_a = jnp.linspace(-10, 10, 7), jnp.linspace(-2, 2, 5)
    grid = prop.thrust(n[:, None], v_a[None, :])
    mapped = jax.vmap(jax.vmap(prop.thrust, (None, 0)), (0, None))(n, v_a)
    assert np.allclose(np.asarray(grid), np.asarray(mapped), rtol=1e-15, atol=1e-15)


def test_construction_inside_jit():
    # Checks look at concrete values only: a model built from traced arrays inside jit and grad works, and the
    # gradient of C_T(0.3) with respect to a_2 is cos(2 alpha) cos(beta) at alpha = phi - beta (exact formula, 1e-14).
    a, b, zr, zi = np.ones((4, 3)) * 0.1

    def c_t(a2):
        return HarmonicModel(jnp.asarray(a).at[2].set(a2), b, zr, zi, 0.42).coefficients(0.3)[0]

    g = jax.jit(jax.grad(c_t))(0.2)
    assert float(g) == pytest.approx(np.cos(2 * (0.42 - 0.3)) * np.cos(0.3), abs=1e-14)


def test_hessian_compiles_and_matches():
    # jax.jit(jax.hessian) of the thrust of an order-8 model, with respect to (n, v_a) and to the parameters, lowers
    # to a small program (the recurrence's custom JVP keeps every derivative order to one unrolled loop: fewer than
    # 2500 jaxpr equations for the parameter Hessian) and matches central differences of the gradient (rtol 1e-6).
    hm = random_model(np.random.default_rng(14), 8)

    def thrust(m, x):
        return jp.Propeller(m, 0.2).thrust(x[0], x[1])

    x = jnp.array([6.0, -1.2])
    h_x = jax.jit(jax.hessian(lambda x: thrust(hm, x)))
    g_x = jax.jit(jax.grad(lambda x: thrust(hm, x)))
    fd = np.stack([(g_x(x + 1e-6 * e) - g_x(x - 1e-6 * e)) / 2e-6 for e in jnp.eye(2)], axis=-1)
    assert np.allclose(np.asarray(h_x(x)), fd, rtol=1e-6, atol=1e-8)

    def flat_thrust(p):
        return thrust(HarmonicModel(p[0], p[1], p[2], p[3], hm.pitch_angle), x)

    p0 = jnp.stack([hm.a, hm.b, hm.zr, hm.zi])
    h_p = jax.jit(jax.hessian(flat_thrust))
    eqns = len(jax.make_jaxpr(jax.hessian(flat_thrust))(p0).jaxpr.eqns)
    assert eqns < 2500, eqns
    g_p = jax.jit(jax.grad(flat_thrust))
    i, j = (1, 3), (2, 5)  # d/d zr_5 of d/d b_3
    step = jnp.zeros_like(p0).at[j].set(1e-6)
    fd_p = (g_p(p0 + step)[i] - g_p(p0 - step)[i]) / 2e-6
    assert float(h_p(p0)[i + j]) == pytest.approx(float(fd_p), rel=1e-6, abs=1e-8)


# --- construction and JSON --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"a": [0.1, 0.2]}, "equal lengths"),
        ({"zr": [[0.1, 0.2, 0.3]]}, "zr must be a non-empty 1-D array"),
        ({"b": []}, "b must be a non-empty 1-D array"),
        ({"zi": [0.0, np.nan, 0.1]}, "zi must be finite"),
        ({"a": [0.0, np.inf, 0.1]}, "a must be finite"),
        ({"pitch_angle": np.nan}, "pitch_angle must be finite"),
        ({"pitch_angle": [0.3, 0.4]}, "pitch_angle must be a scalar"),
    ],
)
def test_construction_checks_name_the_field(kwargs, match):
    params = {
        "a": [0.1, 0.2, 0.3],
        "b": [0.0, 0.1, 0.2],
        "zr": [0.5, 0.1, 0.2],
        "zi": [0.0, 0.1, -0.1],
        "pitch_angle": 0.4,
    }
    params.update(kwargs)
    with pytest.raises(ValueError, match=match):
        HarmonicModel(**params)


def test_json_round_trip():
    # to_json -> JSON text -> from_json gives the same parameters, bit for bit, and the same curves.
    hm = random_model(np.random.default_rng(15), 5)
    doc = json.loads(json.dumps(hm.to_json()))
    # One name per kind: the document names the kind as --model, FitConfig.model and result files do.
    assert doc["kind"] == "harmonic-5" and sorted(doc) == ["a", "b", "kind", "pitch_angle", "zi", "zr"]
    back = HarmonicModel.from_json(doc)
    for name in ("a", "b", "zr", "zi", "pitch_angle"):
        assert np.array_equal(np.asarray(getattr(back, name)), np.asarray(getattr(hm, name)))
    assert np.array_equal(np.asarray(back.coefficients(ANGLES)[0]), np.asarray(hm.coefficients(ANGLES)[0]))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (lambda d: d.pop("zi"), "missing zi"),
        (lambda d: d.update(extra=1), "unknown extra"),
        (lambda d: d.update(kind="harmonic-3"), r"field 'a' must be a list of order \+ 1 = 4 numbers"),
        (lambda d: d.update(kind="harmonic--1"), "unknown model kind 'harmonic--1'; known: .*harmonic-K"),
        (lambda d: d.update(kind="harmonic-2.0"), "unknown model kind"),
        (lambda d: d.update(order=2), "unknown order"),
        (lambda d: d.update(b="0.1"), "field 'b' must be a list"),
        (lambda d: d["zr"].__setitem__(1, None), r"field 'zr\[1\]' must be a finite number"),
        (lambda d: d["a"].__setitem__(0, float("nan")), r"field 'a\[0\]' must be a finite number"),
        (lambda d: d["a"].__setitem__(0, True), r"field 'a\[0\]' must be a finite number"),
        (lambda d: d.update(pitch_angle="0.4"), "field 'pitch_angle' must be a finite number"),
    ],
)
def test_from_json_refuses_bad_documents(change, match):
    doc = HarmonicModel.from_lmodel(jp.LModel.paper(), order=2).to_json()
    change(doc)
    with pytest.raises(ValueError, match=match):
        HarmonicModel.from_json(doc)
    with pytest.raises(ValueError, match="expected a JSON object"):
        HarmonicModel.from_json([1, 2])


@pytest.mark.parametrize(
    ("order", "match"),
    [
        (3, r"field 'a' must be a list of order \+ 1 = 4 numbers"),
        (-1, "field 'order' must be an integer >= 0"),
        (2.0, "field 'order' must be an integer >= 0"),
        (True, "field 'order' must be an integer >= 0"),
        (None, "missing order"),
    ],
)
def test_old_form_is_read_with_a_deprecation(order, match):
    # Documents written before the kind carried its order (`"kind": "harmonic"` and an `"order"` field) still
    # read, to the same model, with a DeprecationWarning that says what to write; a bad old order is still refused.
    model = HarmonicModel.from_lmodel(jp.LModel.paper(), order=2)
    doc = {**model.to_json(), "kind": "harmonic", "order": 2}
    with pytest.warns(DeprecationWarning, match="'harmonic-K'"):
        back = jp.models.model_from_json(doc)
    assert (
        isinstance(back, HarmonicModel)
        and back.order == 2
        and np.array_equal(np.asarray(back.zr), np.asarray(model.zr))
    )
    bad = {**doc, "order": order} if order is not None else {k: v for k, v in doc.items() if k != "order"}
    with pytest.warns(DeprecationWarning), pytest.raises(ValueError, match=match):
        HarmonicModel.from_json(bad)
