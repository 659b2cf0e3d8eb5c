"""Typed constraint reports, verdicts that never pass on NaN, argument checks and `jaxprop check` exit codes."""

import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop.analysis import CheckReport, check, grid_monotonicity, smoothed_monotonicity, smoothness
from jaxprop.cli import main
from jaxprop.models import CoefficientModel, MonotonicityReport, PassivityReport, monotonicity, passivity

# A first-harmonic O-model that passes every check once smoothed at the origin (exact, by hand):
# C_T = cos b - 0.3 sin b, (2/0.7) C_Q = cos b + sin b, so c_D = 0.3 sin^2 b + cos^2 b >= 0.3,
# g_T = 1.5 + 0.5 cos 2b - 0.15 sin 2b >= 1.5 - 0.522, g_4,T = 2.5 + 1.5 cos 2b - 0.45 sin 2b >= 2.5 - 1.566,
# peak eta_0 = max t (1 - 0.3 t) / (1 + t) (t = tan b) = 0.351 at t = 1.08.
TOY_CSV = "k,A_T,B_T,A_Q,B_Q\n0,0,0,0,0\n1,1.0,-0.3,0.35,0.35\n"


class _NaNPatch(CoefficientModel):
    """The paper's L-model with NaN coefficients where sin(beta) > 0.95 (71.8 to 108.2 deg): a broken model."""

    base: CoefficientModel

    def coefficients_cs(self, cos_b, sin_b):
        c_t, c_q = self.base.coefficients_cs(cos_b, sin_b)
        bad = jnp.asarray(sin_b) > 0.95
        return jnp.where(bad, jnp.nan, c_t), jnp.where(bad, jnp.nan, c_q)


@pytest.fixture(scope="module")
def toy_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("toy") / "toy.csv"
    path.write_text(TOY_CSV)
    return path


@pytest.fixture(autouse=True)
def _no_persistent_cache(monkeypatch):
    # The CLI would otherwise write JAX's compilation cache under the home folder.
    monkeypatch.setenv("JAXPROP_CACHE_DIR", "")


def test_reports_are_typed_and_frozen(paper_l):
    m, p = monotonicity(paper_l), passivity(paper_l)
    assert isinstance(m, MonotonicityReport) and isinstance(p, PassivityReport)
    with pytest.raises(AttributeError):
        m.monotone_thrust = False  # type: ignore[misc]
    # L-model: exact c_Dmin at alpha = o_D; the alpha and beta fields agree with phi = alpha + beta.
    assert p.min_drag_coefficient == float(paper_l.cd_min) and p.passive
    phi = float(np.rad2deg(float(paper_l.pitch_angle)))
    assert p.min_drag_alpha_deg is not None and p.min_drag_beta_deg is not None
    assert p.min_drag_alpha_deg + p.min_drag_beta_deg == pytest.approx(phi, abs=1e-12)
    # The margin is the minimum of g over a 20x finer independent sampling (NumPy over the jitted criterion).
    beta = np.linspace(-np.pi, np.pi, 288000, endpoint=False)
    g = np.asarray(jp.models.monotonicity_criterion(paper_l, jnp.asarray(beta), 0))
    assert m.thrust_margin == pytest.approx(g.min(), abs=1e-9) and m.thrust_margin <= g.min() + 1e-12
    assert m.to_json()["monotone_thrust"] is True and set(p.to_json()) == {
        "min_drag_coefficient",
        "min_drag_beta_deg",
        "min_drag_alpha_deg",
        "passive",
    }


def test_nan_evidence_never_passes(paper_l):
    broken = _NaNPatch(paper_l)
    m, p = monotonicity(broken), passivity(broken)
    assert math.isnan(m.thrust_margin) and not m.monotone_thrust and not m.monotone_torque
    assert 71.8 <= m.thrust_worst_beta_deg <= 108.2  # the first NaN, inside the patch (asin 0.95 = 71.8 deg)
    assert math.isnan(p.min_drag_coefficient) and not p.passive
    k4 = smoothed_monotonicity(broken)
    assert math.isnan(k4.thrust_margin) and not k4.monotone_thrust
    prop = jp.Propeller(broken, 0.1)
    g = grid_monotonicity(prop, points=21)
    assert math.isnan(g.min_dthrust_dn) and not g.monotone_thrust_grid
    n, v_a = g.worst_thrust_point
    assert math.sin(math.atan2(v_a, 0.7 * math.pi * n * 0.1)) > 0.95
    s = smoothness(prop, points=11)
    # Every grid point with v_a > 0 and |v_p| small enough sits in the patch; none of them may pass C^0.
    assert s.non_finite_points > 0 and not s.continuous and not s.c1 and not s.c2_except_origin
    assert s.discontinuous_count >= s.non_finite_points
    doc = json.loads(json.dumps(s.to_json(), allow_nan=False))  # strict JSON (raises on NaN)
    assert doc["continuous"] is False


def test_smoothed_criterion_is_dT_dn(paper_l):
    # With origin smoothing eps, dT/dv_p = 0.5 rho A (h/r) (k C_T cos b - C_T' sin b), h = r^4/(r^2 + eps^2),
    # k = 2 + 2 eps^2/(r^2 + eps^2): at r = eps, k = 3, the mean of the k = 2 and k = 4 criteria. Autodiff oracle.
    eps, d = 0.05, 0.1
    prop = jp.Propeller(paper_l, d, 1000.0, origin_radius=eps)
    beta = np.deg2rad(np.array([-150.0, -60.0, 10.0, 59.2, 100.0]))
    r = eps
    v_p, v_a = r * np.cos(beta), r * np.sin(beta)
    n = v_p / (0.7 * np.pi * d)
    dt_dn = np.asarray(jax.vmap(jax.grad(prop.thrust, argnums=0))(jnp.asarray(n), jnp.asarray(v_a)))
    g2 = np.asarray(jp.models.monotonicity_criterion(paper_l, jnp.asarray(beta), 0))
    c_t = np.asarray(paper_l.coefficients(jnp.asarray(beta))[0])
    g3 = g2 + c_t * np.cos(beta)  # k = 3
    h = r**4 / (r**2 + eps**2)
    expected = 0.5 * 1000.0 * (np.pi * d**2 / 4) * (0.7 * np.pi * d) * (h / r) * g3
    assert np.allclose(dt_dn, expected, rtol=1e-10, atol=1e-14)
    # The paper's L-model is monotone unsmoothed but not smoothed: g_4 < 0 near beta = 59 deg (C_T < 0 there).
    k4 = smoothed_monotonicity(paper_l)
    assert not k4.monotone_thrust and k4.thrust_margin < -0.5 and 50 < k4.thrust_worst_beta_deg < 70
    assert dt_dn[3] < 0


def test_check_exit_codes_and_strict_json(tmp_path, toy_csv, capsys):
    # The O-model B4-70 P/D 1.0: thrust not monotone (g = -2.48 near beta = -95 deg): exit status 1.
    out = tmp_path / "o.json"
    assert main(["check", "b4-70-pd1.0", "--json", str(out)]) == 1
    text = capsys.readouterr().out
    assert "required checks that say no: monotone_thrust" in text and "C^2 at the origin" in text
    doc = json.loads(out.read_text())
    assert doc["passed"] is False and doc["verdicts"]["monotone_thrust"] is False
    assert doc["monotonicity"]["thrust_margin"] == pytest.approx(-2.476, abs=2e-3)
    assert "monotone_thrust" in doc["failed"] and "c2_at_origin" in doc["failed"]
    # The smoothed first-harmonic model passes all ten checks: exit status 0; its zero torque is undefined (no zero
    # in the first quadrant), written as null, never as NaN.
    out = tmp_path / "toy.json"
    assert main(["check", str(toy_csv), "--smooth", "0.05", "--json", str(out)]) == 0
    assert "required checks pass" in capsys.readouterr().out
    text = out.read_text()
    assert "NaN" not in text and "Infinity" not in text
    doc = json.loads(text)
    assert doc["passed"] is True and doc["failed"] == [] and all(doc["verdicts"].values())
    assert doc["open_water"]["j_zero_torque"] is None
    assert doc["passivity"]["min_drag_coefficient"] == pytest.approx(0.3, abs=1e-12)
    assert doc["open_water"]["eta_peak"] == pytest.approx(0.351, abs=1e-3)
    assert doc["smoothed_monotonicity"]["thrust_margin"] == pytest.approx(2.5 - math.hypot(1.5, 0.45), abs=1e-6)


@pytest.mark.parametrize(
    ("options", "words"),
    [
        (["--n-max", "nan"], "n_max must be finite"),
        (["--n-max", "0"], "n_max must be > 0"),
        (["--n-max", "-3"], "n_max must be > 0"),
        (["--v-max", "inf"], "v_max must be finite"),
        (["--diameter", "0"], "diameter must be > 0"),
        (["--rho", "nan"], "rho must be finite"),
        (["--smooth", "-0.1"], "origin_radius must be >= 0"),
        (["--points", "40"], "points must be odd"),
        (["--points", "3"], "points must be odd, >= 5"),
        (["--points", "100001"], "<= 401"),
    ],
)
def test_check_bad_input(tmp_path, capsys, options, words):
    out = tmp_path / "r.json"
    assert main(["check", "paper", *options, "--json", str(out)]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_library_validates(paper_l):
    for kwargs, words in (
        ({"n_max": math.nan}, "n_max must be finite"),
        ({"points": 41.0}, "points must be a whole number"),
        ({"diameter": -1.0}, "diameter must be > 0"),
    ):
        with pytest.raises(ValueError, match=words):
            check(paper_l, **kwargs)  # pyright: ignore[reportArgumentType]
    prop = jp.Propeller(paper_l, 0.1)
    with pytest.raises(ValueError, match=r"step must be <= 0\.01"):
        smoothness(prop, step=0.5)
    with pytest.raises(ValueError, match="samples must be a whole number >= 16"):
        monotonicity(paper_l, samples=4)
    assert CheckReport.__dataclass_params__.frozen  # type: ignore[attr-defined]
