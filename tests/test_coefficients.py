"""Coefficient models: Fourier (O), Healey (H), L-model; the lift/drag frame; construction checks."""

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import numpy_fourier, to_float32
from scipy.optimize import OptimizeResult, brentq, minimize_scalar

import jaxprop as jp

BETA = np.linspace(-2 * np.pi, 2 * np.pi, 2001)


def test_b4_70_reference_values(b4_70):
    # docs/provenance.md (spot values) and docs/derivations.md ("Check numbers"), to their printed digits (3 for C_T, 3
    # significant for C_Q).
    c_t, c_q = b4_70.coefficients(np.deg2rad([0.0, 90.0, 180.0, 270.0]))
    assert np.allclose(np.asarray(c_t), [0.237, -0.772, -0.179, 0.695], atol=5e-4)
    assert np.allclose(np.asarray(c_q), [0.0348, -0.1155, -0.0333, 0.0957], atol=5e-5)


def test_fourier_recurrence_matches_numpy_sum(b4_70):
    # The recurrence against one cos/sin call per harmonic, float64: agreement to 1e-12 (30 harmonics).
    c_t, c_q = b4_70.coefficients(BETA)
    ref_t, ref_q = numpy_fourier(b4_70, BETA)
    assert np.max(np.abs(np.asarray(c_t) - ref_t)) < 1e-12
    assert np.max(np.abs(np.asarray(c_q) - ref_q)) < 1e-12


def test_fourier_float32(b4_70):
    # float32 model and input: error of order K * eps32 * sum|A| ~ 30 * 6e-8 * 1.5 < 1e-5 absolute.
    m32 = to_float32(b4_70)
    c_t, c_q = m32.coefficients(BETA.astype(np.float32))
    assert c_t.dtype == jnp.float32
    ref_t, ref_q = numpy_fourier(b4_70, BETA.astype(np.float32).astype(float))
    assert np.max(np.abs(np.asarray(c_t, dtype=float) - ref_t)) < 1e-5
    assert np.max(np.abs(np.asarray(c_q, dtype=float) - ref_q)) < 2e-6


def test_frame_rotation_round_trips():
    rng = np.random.default_rng(1)
    c_t, c_q, beta = rng.normal(size=(3, 100))
    c_l, c_d = jp.thrust_torque_to_lift_drag(c_t, c_q, beta)
    back_t, back_q = jp.lift_drag_to_thrust_torque(c_l, c_d, beta)
    assert np.allclose(np.asarray(back_t), c_t, atol=1e-14)
    assert np.allclose(np.asarray(back_q), c_q, atol=1e-14)
    # (C_T, (2/0.7) C_Q) is (c_L, c_D) rotated by beta: the norm is preserved.
    assert np.allclose(np.hypot(c_t, c_q / 0.35), np.hypot(np.asarray(c_l), np.asarray(c_d)), rtol=1e-13)


@pytest.mark.parametrize("kind", ["H", "L"])
def test_odd_symmetry(models, kind):
    # H and L have odd harmonics only: C(beta + pi) = -C(beta) (docs/derivations.md, "Symmetry of odd-harmonic
    # models").
    model = models[kind]
    c_t, c_q = model.coefficients(BETA)
    s_t, s_q = model.coefficients(BETA + np.pi)
    assert np.max(np.abs(np.asarray(c_t + s_t))) < 1e-13
    assert np.max(np.abs(np.asarray(c_q + s_q))) < 1e-13


@pytest.mark.parametrize("kind", ["H", "L"])
def test_lift_drag_rotates_to_coefficients(models, kind):
    # The fast path (double-angle identities from cos/sin of beta) against lift_drag at alpha = phi - beta rotated
    # by beta with trigonometric calls: two independent evaluations of the same formula.
    model = models[kind]
    c_l, c_d = model.lift_drag(model.pitch_angle - BETA)
    ref_t, ref_q = jp.lift_drag_to_thrust_torque(c_l, c_d, BETA)
    c_t, c_q = model.coefficients(BETA)
    assert np.max(np.abs(np.asarray(c_t - ref_t))) < 1e-13
    assert np.max(np.abs(np.asarray(c_q - ref_q))) < 1e-13
    # ... and lift_drag_coefficients takes any model to that frame.
    l2, d2 = jp.lift_drag_coefficients(model, model.pitch_angle - BETA, model.pitch_angle)
    assert np.max(np.abs(np.asarray(l2 - c_l))) < 1e-13
    assert np.max(np.abs(np.asarray(d2 - c_d))) < 1e-13


def test_h_model_formulas():
    # c_L = c_Lmax sin 2a, c_D = c_Dmax (1 - cos 2a) / 2 with the paper's factor 1/2: max drag c_Dmax at a = 90 deg.
    h = jp.HModel(0.6, 1.1, 0.4)
    c_l, c_d = h.lift_drag(np.deg2rad([45.0, 90.0, 0.0]))
    assert np.allclose(np.asarray(c_l), [0.6, 0.0, 0.0], atol=1e-15)
    assert np.allclose(np.asarray(c_d), [0.55, 1.1, 0.0], atol=1e-15)


def test_l_model_reduces_to_h_model():
    # L with o_L = o_D = 0 and c_Dmin = 0 is H.
    h = jp.HModel(0.5, 1.0, 0.3)
    lm = jp.LModel(0.5, 0.0, 1.0, 0.0, 0.0, 0.3)
    assert np.allclose(np.asarray(h.coefficients(BETA)), np.asarray(lm.coefficients(BETA)), atol=1e-15)


def test_h_from_model_recovers_an_h_model():
    # Healey's approximation of an H-model is that H-model (the maxima of its own lift and drag).
    h = jp.HModel(0.57, 1.04, 0.42)
    again = jp.HModel.from_model(h, 0.42)
    assert float(again.cl_max) == pytest.approx(0.57, rel=1e-9)
    assert float(again.cd_max) == pytest.approx(1.04, rel=1e-9)


def test_h_from_fourier_model_is_the_maximum(b4_70):
    # The maxima of c_L^O and c_D^O against scipy's bounded scalar minimiser around the sampled maximum.
    phi = float(jp.pitch_angle_from_ratio(1.0))
    h = jp.HModel.from_model(b4_70, phi)
    lift_drag = jax.jit(lambda a: jnp.stack(jp.lift_drag_coefficients(b4_70, a, phi)))
    for index, value in ((0, float(h.cl_max)), (1, float(h.cd_max))):

        def f(a, index=index):
            return -float(lift_drag(a)[index])

        grid = np.linspace(-np.pi, np.pi, 721)
        a0 = grid[np.argmin(-np.asarray(lift_drag(grid))[index])]
        best = minimize_scalar(f, bounds=(a0 - 0.01, a0 + 0.01), method="bounded", options={"xatol": 1e-10})
        assert isinstance(best, OptimizeResult)
        assert value == pytest.approx(-best.fun, abs=1e-9)


def test_paper_l_model_numbers(paper_l):
    # docs/derivations.md, "Check numbers": K_T(0) = 0.852, 10 K_Q(0) = 1.13, peak eta_0 = 0.561 at J = 0.70, zero
    # thrust at 24.95 deg (J = 1.02) before zero torque at 29.55 deg. Tolerances: half a unit of the printed digit (0.01
    # deg for the angles).
    k_t, k_q, _ = jp.open_water(paper_l, 0.0)
    assert float(k_t) == pytest.approx(0.852, abs=5e-4)
    assert float(10 * k_q) == pytest.approx(1.13, abs=5e-3)
    eta = jax.jit(lambda J: jp.open_water(paper_l, J)[2])
    res = minimize_scalar(lambda J: -float(eta(J)), bounds=(0.3, 1.0), method="bounded")
    assert isinstance(res, OptimizeResult)
    assert -res.fun == pytest.approx(0.561, abs=5e-4)
    assert res.x == pytest.approx(0.70, abs=5e-3)
    coefficients = jax.jit(lambda b: jnp.stack(paper_l.coefficients(b)))
    zero_t = brentq(lambda b: float(coefficients(b)[0]), 0.1, 1.0, xtol=1e-14)
    zero_q = brentq(lambda b: float(coefficients(b)[1]), 0.1, 1.0, xtol=1e-14)
    assert isinstance(zero_t, float) and isinstance(zero_q, float)
    assert np.rad2deg(zero_t) == pytest.approx(24.95, abs=0.01)
    assert np.rad2deg(zero_q) == pytest.approx(29.55, abs=0.01)
    assert float(jp.advance_ratio_from_angle(zero_t)) == pytest.approx(1.02, abs=5e-3)
    assert zero_t < zero_q


def test_paper_parameters():
    m = jp.LModel.paper()
    assert np.rad2deg(float(m.o_l)) == pytest.approx(-1.6157, abs=1e-12)
    assert np.rad2deg(float(m.pitch_angle)) == pytest.approx(np.rad2deg(np.arctan(1.4 / np.pi)), abs=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cd_min": -0.01}, "cd_min must be >= 0"),
        ({"cd_max": 0.01, "cd_min": 0.02}, "cd_max must be >= cd_min"),
        ({"o_l": np.nan}, "o_l must be finite"),
        ({"cl_max": np.inf}, "cl_max must be finite"),
        ({"pitch_angle": np.nan}, "pitch_angle must be finite"),
    ],
)
def test_l_model_checks_name_the_parameter(kwargs, match):
    params = dict(cl_max=0.5, cd_min=0.02, cd_max=1.0, o_l=0.0, o_d=0.0, pitch_angle=0.4)
    params.update(kwargs)
    with pytest.raises(ValueError, match=match):
        jp.LModel(**params)


def test_fourier_checks_name_the_array():
    with pytest.raises(ValueError, match=r"equal lengths.*b_q=2"):
        jp.FourierModel([1.0, 2.0, 3.0], [0.0, 1.0, 2.0], [0.1, 0.2, 0.3], [0.0, 0.1])
    with pytest.raises(ValueError, match="a_q must be finite"):
        jp.FourierModel([1.0], [0.0], [np.nan], [0.0])
    with pytest.raises(ValueError, match="b_t must be a non-empty 1-D"):
        jp.FourierModel([1.0], [[0.0]], [0.1], [0.0])  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match="cd_max must be >= 0"):
        jp.HModel(0.5, -1.0, 0.3)


def test_checks_stay_out_of_traced_code():
    # Constructing a model from traced values inside jit and grad works (checks look at concrete values only),
    # and the gradient with respect to a parameter matches a central difference (h = 1e-6, error O(h^2)).
    def thrust_coefficient(cd_min):
        return jp.LModel(0.57, cd_min, 1.04, -0.03, 0.03, 0.42).coefficients(0.3)[0]

    g = jax.jit(jax.grad(thrust_coefficient))(0.03)
    fd = (thrust_coefficient(0.03 + 1e-6) - thrust_coefficient(0.03 - 1e-6)) / 2e-6
    assert float(g) == pytest.approx(float(fd), rel=1e-8)


def test_models_vmap_over_parameters(paper_l):
    # A batch of L-models is a pytree with a leading axis: vmap evaluates them all at once.
    batch = jax.tree.map(lambda x: jnp.stack([x, 1.1 * x]), paper_l)
    c_t, _ = eqx.filter_vmap(lambda m: m.coefficients(0.2))(batch)
    scaled = jp.LModel(*(1.1 * np.asarray(getattr(paper_l, f.name)) for f in dataclasses.fields(paper_l)))
    assert float(c_t[0]) == pytest.approx(float(paper_l.coefficients(0.2)[0]), rel=1e-15)
    assert float(c_t[1]) == pytest.approx(float(scaled.coefficients(0.2)[0]), rel=1e-14)


def test_harmonic_evaluation_equals_recurrence(b4_70):
    # The two evaluations of a Fourier model agree to rounding, values and slopes.
    beta = jnp.linspace(-np.pi, np.pi, 721)
    fast = b4_70.with_evaluation("harmonic")
    for a, b in zip(b4_70.coefficients(beta), fast.coefficients(beta), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)
    d_rec = jax.vmap(jax.grad(lambda x: b4_70.coefficients(x)[0]))(beta)
    d_har = jax.vmap(jax.grad(lambda x: fast.coefficients(x)[0]))(beta)
    np.testing.assert_allclose(d_rec, d_har, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kind", ["H", "L"])
def test_single_pass_form_equals_the_polar_path(models, kind):
    # The H/L override of scaled_coefficients (cubic forms times 1/r) against the base class's (cos, sin) path:
    # equal to rounding, and with finite Hessians at the origin and just above the cut-off r^2 = sqrt(tiny).
    model = models[kind]
    rng = np.random.default_rng(5)
    x, y = rng.normal(size=(2, 500)) * np.array([[3.0], [1.0]])
    fast = model.scaled_coefficients(x, y)
    slow = jp.CoefficientModel.scaled_coefficients(model, x, y)
    for a, b in zip(fast, slow, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)
    for r in (0.0, 1e-77, 1e-60, 1e-20, 1.0):
        p = jnp.array([0.8 * r, -0.6 * r])
        hess = jax.hessian(lambda p: jnp.stack(model.scaled_coefficients(p[0], p[1])))(p)
        assert np.all(np.isfinite(np.asarray(hess))), r
    # Far out (r^2 close to overflowing, where 1/r comes from scaled components): still r^2 C(beta), to 1e-13.
    for r in (1e100, 1e150, 1e153):
        p = r * np.array([0.8, -0.6])
        fast = model.scaled_coefficients(p[0], p[1])
        ref = model.coefficients(np.arctan2(p[1], p[0]))
        for a, b in zip(fast, ref, strict=True):
            assert float(a) == pytest.approx(r * r * float(b), rel=1e-13)


@pytest.mark.parametrize("kind", ["O", "H", "L"])
def test_origin_disk_is_zero_to_every_order(models, kind):
    # Convention (docs/conventions.md, "The origin"): inside r^2 <= sqrt(tiny) every model returns r^2 C = 0 with
    # zero gradient and Hessian, in both precisions; just outside, the value is r^2 C(beta) (float64, 1e-13).
    for dtype in (jnp.float32, jnp.float64):
        model = to_float32(models[kind]) if dtype == jnp.float32 else models[kind]
        tiny = float(np.sqrt(np.finfo(dtype).tiny))

        def f(p, model=model):
            return jnp.stack(model.scaled_coefficients(p[0], p[1]))

        # Each order compiled once for the three radii (op by op, the O-model's Hessian dispatched thousands of
        # operations per point).
        for g in (jax.jit(f), jax.jit(jax.jacfwd(f)), jax.jit(jax.hessian(f))):
            for r2 in (0.0, 0.5 * tiny, 0.99 * tiny):
                p = jnp.asarray(np.sqrt(r2) * np.array([-0.6, 0.8]), dtype=dtype)
                assert not np.any(np.asarray(g(p))), (dtype, r2)
    p = np.sqrt(4 * np.sqrt(np.finfo(float).tiny)) * np.array([-0.6, 0.8])
    ref = np.asarray(models[kind].coefficients(np.arctan2(p[1], p[0])))
    np.testing.assert_allclose(np.asarray(models[kind].scaled_coefficients(p[0], p[1])), (p @ p) * ref, rtol=1e-13)


def test_harmonics_by_angle_addition():
    # cos(k beta), sin(k beta) from products of earlier harmonics against NumPy's cos and sin, k <= 40: 1e-13
    # absolute in float64 (error grows like k eps).
    from jaxprop.models import angle_harmonics

    beta = np.linspace(-np.pi, np.pi, 997)
    out = angle_harmonics(jnp.asarray(np.cos(beta)), jnp.asarray(np.sin(beta)), 40)
    assert len(out) == 40
    for k, (c, s) in enumerate(out, start=1):
        assert np.max(np.abs(np.asarray(c) - np.cos(k * beta))) < 1e-13, k
        assert np.max(np.abs(np.asarray(s) - np.sin(k * beta))) < 1e-13, k
