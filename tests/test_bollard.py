"""Four-quadrant models from bollard measurements: the asymmetric correction, its fit, the T200 preset."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import to_float32

import jaxprop as jp
from jaxprop.analysis import fit_bollard
from jaxprop.data import nearest_reference, read_thruster_csv
from jaxprop.models import AsymmetricScaledModel
from jaxprop.sim import T200_BOLLARD_16V, T200_BOLLARD_16V_REVERSE, Thruster

T200_CSV = "data/examples/thruster_t200_bollard_16V.csv"


@pytest.fixture(scope="module")
def bench():
    from pathlib import Path

    return read_thruster_csv(Path(__file__).resolve().parents[1] / T200_CSV)


@pytest.fixture(scope="module")
def skewed(paper_l):
    return AsymmetricScaledModel(paper_l, 0.8, 0.6, 1.1, 0.9)


# The model ----------------------------------------------------------------------------------------------------------


def test_factors_blend_from_ahead_to_astern(paper_l, skewed):
    # k(beta) = ahead at beta = 0, astern at pi, their mean at +-90 deg (n = 0), to rounding (1e-15).
    beta = jnp.asarray([0.0, np.pi, 0.5 * np.pi, -0.5 * np.pi])
    c_t, c_q = skewed.coefficients(beta)
    r_t, r_q = paper_l.coefficients(beta)
    assert np.allclose(np.asarray(c_t / r_t), [0.8, 0.6, 0.7, 0.7], rtol=1e-14, atol=0)
    assert np.allclose(np.asarray(c_q / r_q), [1.1, 0.9, 1.0, 1.0], rtol=1e-14, atol=0)


def test_equal_factors_are_the_scaled_model(paper_l):
    # With k_ahead = k_astern the blend is constant: ScaledModel to 1e-15 relative, on a grid of the circle.
    beta = jnp.linspace(-np.pi, np.pi, 361)
    a = AsymmetricScaledModel(paper_l, 0.7, 0.7, 1.2, 1.2).coefficients(beta)
    b = jp.ScaledModel(paper_l, 0.7, 1.2).coefficients(beta)
    for x, y in zip(a, b, strict=True):
        assert np.allclose(np.asarray(x), np.asarray(y), rtol=1e-14, atol=1e-16)


def test_single_pass_equals_r2_times_coefficients(skewed):
    # scaled_coefficients(x, y) = r^2 C(atan2(y, x)) at random points of every quadrant, to 1e-13 relative.
    rng = np.random.default_rng(3)
    x, y = rng.normal(size=(2, 500)) * 10.0 ** rng.uniform(-3, 3, size=(2, 500))
    a_t, a_q = (np.asarray(v) for v in skewed.scaled_coefficients(x, y))
    c_t, c_q = (np.asarray(v) for v in skewed.coefficients(np.arctan2(y, x)))
    r2 = x**2 + y**2
    assert np.allclose(a_t, r2 * c_t, rtol=1e-13, atol=0)
    assert np.allclose(a_q, r2 * c_q, rtol=1e-13, atol=0)


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_origin_is_finite(skewed, dtype):
    # Thrust, gradient and Hessian at n = v_a = 0: finite and exactly 0 (every model's origin), in both dtypes.
    # Just outside the origin disk too: finite, in the input's dtype.
    prop = jp.Propeller(skewed, 0.076, 1000.0)
    if dtype == jnp.float32:
        prop = to_float32(prop)

    def thrust(p):
        return prop.thrust(p[0], p[1])

    p0 = jnp.zeros(2, dtype=dtype)
    for value in (thrust(p0), jax.grad(thrust)(p0), jax.hessian(thrust)(p0)):
        assert np.all(np.asarray(value) == 0.0)
    near = jnp.asarray([1e-9, -1e-9], dtype=dtype)
    for value in (thrust(near), jax.grad(thrust)(near), jax.hessian(thrust)(near)):
        assert value.dtype == dtype and np.all(np.isfinite(np.asarray(value)))


def test_gradient_against_finite_differences(skewed):
    # d(thrust)/d(n, v_a) at a crash-back point against central differences (h = 1e-6, agreement 1e-7 relative).
    prop = jp.Propeller(skewed, 0.076, 1000.0)
    p = np.asarray([-20.0, 1.3])
    g = np.asarray(jax.grad(lambda q: prop.thrust(q[0], q[1]))(jnp.asarray(p)))
    fd = [(float(prop.thrust(*(p + e))) - float(prop.thrust(*(p - e)))) / 2e-6 for e in np.eye(2) * 1e-6]
    assert np.allclose(g, fd, rtol=1e-7)


def test_refuses_nonpositive_factors(paper_l):
    with pytest.raises(ValueError, match="thrust_astern must be > 0"):
        AsymmetricScaledModel(paper_l, 1.0, -0.5)
    with pytest.raises(TypeError, match="CoefficientModel"):
        AsymmetricScaledModel("L", 1.0, 1.0)  # pyright: ignore[reportArgumentType]


# The fit ------------------------------------------------------------------------------------------------------------


def test_fit_matches_both_rated_points(paper_l, bench):
    # The bundled T200 16 V curve (forward and reverse): with method "fastest" both full-throttle thrusts are the
    # measured ones (|error| < 1e-10 %; the bar is 3 %), the model's reverse/forward ratio is the measured 0.772,
    # while the symmetric L-model keeps its own ratio (0.963, 25 % off).
    fit = fit_bollard(paper_l, bench.n, bench.thrust, diameter=bench.diameter, rho=bench.rho)
    assert abs(fit.max_thrust_error_pct_ahead) < 1e-10 and abs(fit.max_thrust_error_pct_astern) < 1e-10
    fwd, rev = np.argmax(bench.n), np.argmin(bench.n)  # the fastest point of each side
    assert fit.ratio_measured == pytest.approx(abs(bench.thrust[rev] / bench.thrust[fwd]), rel=1e-12)
    assert 0.76 < fit.ratio_measured < 0.78
    assert fit.ratio_model == pytest.approx(fit.ratio_measured, rel=1e-12)
    assert fit.ratio_reference > 0.95  # the L-model: point-symmetric
    # The symmetric correction (Remark 1, forward point) misses the reverse bollard pull by more than 20 %.
    k_t, _ = jp.bollard_correction(
        paper_l, bench.diameter, T200_BOLLARD_16V["n"], T200_BOLLARD_16V["thrust"], rho=bench.rho
    )
    sym = jp.Propeller(jp.ScaledModel(paper_l, k_t), bench.diameter, bench.rho)
    i = np.argmin(bench.n)
    assert abs(float(sym.thrust(bench.n[i], 0.0)) / bench.thrust[i] - 1.0) > 0.2
    # The L-model's factors differ by 25 % ahead/astern, enough to make its thrust slightly non-monotone in n
    # (g = -0.002): reported as a margin and a warning, never silently.
    assert -0.01 < fit.monotone_margin < 0 and fit.passivity_margin > 0
    assert len(fit.warnings) == 1 and "not monotone" in fit.warnings[0]
    assert set(fit.to_json()) >= {"thrust_ahead", "ratio_model", "monotone_margin", "warnings"}


def test_four_quadrant_reference_needs_little_correction(bench):
    # The harmonic-4 fit of B4-70 P/D 1.4 (fits/) already has an astern/ahead ratio near the T200's (0.79 against
    # 0.77): its factors differ by 2 %, the corrected thrust stays monotone (g > 0.01) and passive, no warning.
    from pathlib import Path

    model = jp.load_fit(Path(__file__).resolve().parents[1] / "fits/results/harmonic-4/b4-70-pd1.4.json")
    fit = fit_bollard(model, bench.n, bench.thrust, diameter=bench.diameter, rho=bench.rho)
    assert abs(fit.ratio_reference - fit.ratio_measured) < 0.03
    assert abs(fit.thrust_ahead / fit.thrust_astern - 1.0) < 0.05
    assert fit.monotone_margin > 0.01 and fit.passivity_margin >= 0 and fit.warnings == ()


def test_least_squares_factor_against_numpy(paper_l, bench):
    # method "least-squares": each side's factor minimises the relative squared error; the NumPy normal equation on
    # the same points (|n| >= 10 % of the fastest) gives it to 1e-12.
    fit = fit_bollard(paper_l, bench.n, bench.thrust, diameter=bench.diameter, rho=bench.rho, method="least-squares")
    prop = jp.Propeller(paper_l, bench.diameter, bench.rho)
    keep = (bench.n > 0.1 * np.max(np.abs(bench.n))) & (bench.n > 0)
    ref = np.asarray(prop.thrust(bench.n[keep], 0.0))
    u = ref / bench.thrust[keep]
    assert fit.thrust_ahead == pytest.approx(np.sum(u) / np.sum(u**2), rel=1e-12)
    assert fit.points_ahead == int(np.sum(keep))
    # At v_a = 0 every model's thrust is k n|n|: the rms error is the measurement's distance from that law, a few %.
    assert 1.0 < fit.rms_thrust_pct_ahead < 5.0


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(n=[10.0, 20.0], thrust=[1.0, 4.0]), "no measurement astern"),
        (dict(n=[10.0, -20.0], thrust=[1.0]), "thrust must be a 1-D array"),
        (dict(n=[10.0, -20.0], thrust=[1.0, np.nan]), "thrust holds a non-finite"),
        (dict(n=[10.0, -20.0], thrust=[-1.0, -4.0]), "opposite sign"),
        (dict(n=[10.0, -20.0], thrust=[1.0, -4.0], method="mean"), "method must be"),
        (dict(n=[10.0, -20.0], thrust=[1.0, -4.0], diameter=-1.0), "diameter must be"),
    ],
)
def test_fit_refuses_bad_input(paper_l, kwargs, match):
    kwargs = {"diameter": 0.076, **kwargs}
    with pytest.raises(ValueError, match=match):
        fit_bollard(paper_l, **kwargs)


def test_nearest_reference():
    # Distances over the given quantities only; the central member with nothing given; refusals name the argument.
    assert nearest_reference() == "b4-70-pd1.0"
    assert nearest_reference(3) == "b3-65-pd1.0"
    assert nearest_reference(4, 0.7, 1.3) in ("b4-70-pd1.2", "b4-70-pd1.4")
    assert nearest_reference(4, 1.0, 1.0) == "b4-100-pd1.0:corrected"
    with pytest.raises(ValueError, match="pitch_ratio must be"):
        nearest_reference(pitch_ratio=-1.0)


# The T200 preset ----------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("handedness", ["right", "left"])
def test_t200_astern_matches_both_bollard_points(paper_l, handedness):
    # Thruster.t200(astern=True): forward and reverse 16 V bollard thrust equal to the measured ones to 1e-10
    # relative, for either handedness; the steady shaft speed at -16 V within 1 % of the measured reverse speed.
    t = Thruster.t200(paper_l, handedness=handedness, astern=True)
    s = 1.0 if handedness == "right" else -1.0
    fwd, rev = T200_BOLLARD_16V, T200_BOLLARD_16V_REVERSE
    assert float(t.propeller.thrust(s * fwd["n"], 0.0)) == pytest.approx(fwd["thrust"], rel=1e-10)
    assert float(t.propeller.thrust(-s * rev["n"], 0.0)) == pytest.approx(-rev["thrust"], rel=1e-10)
    assert t.steady_speed(-s * 16.0) == pytest.approx(-s * rev["n"], rel=0.01)
    assert t.steady_speed(s * 16.0) == pytest.approx(s * fwd["n"], rel=0.01)


def test_monotonicity_criterion_of_the_blend(paper_l, skewed):
    # docs/derivations.md, "Asymmetric bollard correction": g_F = k g + (k_ahead - k_astern)/2 C_T sin^2(beta),
    # against the forward-mode criterion of the corrected model, to 1e-12 on a grid of the circle.
    from jaxprop.models import monotonicity_criterion

    beta = jnp.linspace(-np.pi, np.pi, 721)
    g = np.asarray(monotonicity_criterion(paper_l, beta, 0))
    c_t = np.asarray(paper_l.coefficients(beta)[0])
    k = 0.7 + 0.1 * np.cos(np.asarray(beta))
    want = k * g + 0.5 * (0.8 - 0.6) * c_t * np.sin(np.asarray(beta)) ** 2
    assert np.allclose(np.asarray(monotonicity_criterion(skewed, beta, 0)), want, rtol=0, atol=1e-12)
