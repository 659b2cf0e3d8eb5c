"""Physics and smoothness checks: monotonicity (criterion and grid), passivity, C^0/C^1/C^2, origin smoothing."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop.analysis import check, open_water_extension, smoothness
from jaxprop.models import monotonicity, monotonicity_criterion, passivity


@pytest.fixture(scope="module")
def b4_70_14():
    return jp.data.load("b4-70-pd1.4")


def test_paper_l_model(paper_l):
    # Monotone, passive, C^2 except at the origin, not C^2 at the origin (docs/derivations.md, "Homogeneity and the
    # origin").
    r = check(paper_l)
    v = r.verdicts
    assert v["monotone_thrust"] and v["monotone_thrust_grid"] and v["passive"]
    assert r.passivity.min_drag_coefficient == pytest.approx(0.0273, abs=1e-15)
    assert v["continuous"] and v["c1"] and v["c2_except_origin"] and not v["c2_at_origin"]
    assert r.failed == ("c2_at_origin",) and not r.passed
    assert r.smoothness.not_c2_at == ((0.0, 0.0),) and r.smoothness.not_c2_count == 1
    assert r.eta_below_one and r.eta_peak == pytest.approx(0.561, abs=5e-4)
    # Autodiff against finite differences away from the non-smooth point (step 1e-4 of the envelope: O(h^2)).
    assert r.smoothness.gradient_fd_max_rel_error < 1e-6 and r.smoothness.hessian_fd_max_rel_error < 1e-4


def test_h_model_is_passive_with_zero_minimum_drag(b4_70_14):
    h = jp.HModel.from_model(b4_70_14, jp.data.info("b4-70-pd1.4")["pitch_angle"])
    p = passivity(h)
    assert p.passive and p.min_drag_coefficient == 0.0
    # ... at alpha = 0, where its efficiency reaches 1 (the paper's objection).
    assert p.min_drag_alpha_deg == pytest.approx(0.0, abs=1e-12)
    r = check(h)
    assert not r.eta_below_one and r.eta_peak >= 0.99
    assert r.smoothness.c2_except_origin and not r.smoothness.c2_at_origin
    # The sampled minimum of c_D agrees (the grid contains alpha = 0 only approximately: 1e-8 of c_Dmax).
    beta = np.linspace(-np.pi, np.pi, 14400, endpoint=False)
    assert np.min(np.asarray(h.drag_coefficient(beta))) == pytest.approx(0.0, abs=1e-7)


def test_b4_70_pd14_thrust_not_monotone(b4_70_14):
    # The criterion goes negative near beta = -97 deg (docs/derivations.md, "Monotonicity criterion"), and the grid
    # cross-check agrees.
    m = monotonicity(b4_70_14)
    assert not m.monotone_thrust and m.thrust_margin < -1.0
    assert m.thrust_worst_beta_deg == pytest.approx(-97.0, abs=1.5)
    r = check(b4_70_14)
    assert not r.grid_monotonicity.monotone_thrust_grid and r.grid_monotonicity.min_dthrust_dn < 0
    n, v_a = r.grid_monotonicity.worst_thrust_point
    beta = np.rad2deg(np.arctan2(v_a, 0.7 * np.pi * n * 0.1))
    assert -135 < beta < -60  # the grid's worst point lies in the same region of beta
    s = r.smoothness
    assert s.continuous and s.c1 and s.c2_except_origin and not s.c2_at_origin


def test_criterion_is_dT_dn(b4_70_14):
    # docs/derivations.md, "Monotonicity criterion": dT/dn = 0.5 rho A (0.7 pi D) r g(beta) at fixed v_a; autodiff dT/dn
    # against the criterion.
    prop = jp.Propeller(b4_70_14, 0.2, 1000.0)
    rng = np.random.default_rng(7)
    n, v_a = rng.uniform(-20, 20, 50), rng.uniform(-3, 3, 50)
    dt_dn = np.asarray(jax.vmap(jax.grad(prop.thrust, argnums=0))(jnp.asarray(n), jnp.asarray(v_a)))
    v_p = 0.7 * np.pi * n * 0.2
    r = np.hypot(v_a, v_p)
    g = np.asarray(monotonicity_criterion(b4_70_14, jnp.asarray(np.arctan2(v_a, v_p))))
    expected = 0.5 * 1000.0 * (np.pi * 0.04 / 4) * (0.7 * np.pi * 0.2) * r * g
    assert np.allclose(dt_dn, expected, rtol=1e-10, atol=1e-10)


def test_open_water_extension_is_not_continuous(b4_70_14):
    # The first-quadrant model extended by symmetry (the paper, section 2) jumps at n = 0 for v_a != 0.
    ext = open_water_extension(b4_70_14)
    r = check(ext)
    assert not r.smoothness.continuous and r.smoothness.discontinuous_count > 0
    assert all(p[0] == 0.0 and p[1] != 0.0 for p in r.smoothness.discontinuous_at)
    # It is the quadratic open-water polynomial in the first quadrant: K_T(J) of the model equals a0 + a1 J + a2 J^2.
    J = np.linspace(0, 1.4, 15)
    assert np.allclose(np.asarray(jp.open_water(ext, J)[0]), np.polyval(np.asarray(ext.k_t)[::-1], J), atol=1e-14)
    prop = jp.Propeller(ext, 0.1)
    jump = float(prop.thrust(1e-9, 1.0) - prop.thrust(-1e-9, 1.0))
    # Jump 2 a2 rho D^2 v_a^2 (from the sign(cos beta) term).
    assert jump == pytest.approx(2 * float(ext.k_t[2]) * 1025.0 * 0.01, rel=1e-6)


def test_smoothing_makes_the_origin_c2(paper_l):
    prop = jp.Propeller(paper_l, 0.1)
    smooth = prop.smoothed(0.05)
    r = smoothness(smooth)
    assert r.c2_at_origin and r.c2_except_origin
    # The documented transform T_eps = T r^2 / (r^2 + eps^2) (so |T_eps - T| = |T| eps^2 / (r^2 + eps^2)), below
    # 1 % of T where r > 10 eps.
    rng = np.random.default_rng(8)
    n, v_a = rng.uniform(-30, 30, 500), rng.uniform(-2, 2, 500)
    t, t_eps = np.asarray(prop.thrust(n, v_a)), np.asarray(smooth.thrust(n, v_a))
    r2 = v_a**2 + (0.7 * np.pi * n * 0.1) ** 2
    assert np.allclose(t_eps, t * r2 / (r2 + 0.05**2), rtol=1e-13, atol=0)
    far = r2 > (10 * 0.05) ** 2
    assert np.all(np.abs(t_eps - t)[far] <= 0.01 * np.abs(t)[far])
    # Still passive: the power balance is scaled by a positive factor.
    assert np.all(np.asarray(smooth.passivity_margin(n, v_a)) <= 1e-12)
