"""Open water: K_T, K_Q, eta_0; the four-quadrant efficiency on both branches; momentum theory."""

import jax
import numpy as np
import pytest

import jaxprop as jp


def test_b4_70_open_water_reference(b4_70):
    # docs/derivations.md, "Open water, double cover and momentum theory": K_T(J=0) = 0.450, 10 K_Q(J=0) = 0.661 for
    # B4-70 P/D 1.0 (half a unit of the last digit).
    k_t, k_q, eta = jp.open_water(b4_70, 0.0)
    assert float(k_t) == pytest.approx(0.450, abs=5e-4)
    assert float(10 * k_q) == pytest.approx(0.661, abs=5e-4)
    assert float(eta) == 0.0


@pytest.mark.parametrize("kind", ["O", "H", "L"])
def test_open_water_is_the_propeller_in_dimensional_form(models, kind):
    # K_T = T / (rho n^2 D^4), K_Q = Q / (rho n^2 D^5) with v_a = J n D: two independent code paths.
    model = models[kind]
    n, d, rho = 17.0, 0.3, 998.0
    J = np.linspace(0, 1.2, 25)
    t, q = jp.Propeller(model, d, rho).thrust_torque(n, J * n * d)
    k_t, k_q, eta = jp.open_water(model, J)
    assert np.allclose(np.asarray(k_t), np.asarray(t) / (rho * n**2 * d**4), rtol=1e-13, atol=1e-15)
    assert np.allclose(np.asarray(k_q), np.asarray(q) / (rho * n**2 * d**5), rtol=1e-13, atol=1e-15)
    assert np.allclose(np.asarray(eta), J * np.asarray(k_t) / (2 * np.pi * np.asarray(k_q)), rtol=1e-12)


def test_open_water_rejects_negative_J(paper_l):
    with pytest.raises(ValueError, match="J must be >= 0"):
        jp.open_water(paper_l, [0.1, -0.2])


def test_double_cover_branches(models):
    # Odd-harmonic models (H, L) have identical branches (the paper's Remark 5); the O-model does not.
    J = np.linspace(-2.0, 2.0, 81)
    for kind in ("H", "L"):
        e1, e2 = jp.four_quadrant_efficiency(models[kind], J)
        assert np.allclose(np.asarray(e1), np.asarray(e2), rtol=1e-10, atol=1e-12)
    e1, e2 = jp.four_quadrant_efficiency(models["O"], J)
    assert np.max(np.abs(np.asarray(e1) - np.asarray(e2))) > 0.1


def test_efficiency_from_angle_matches_propeller(models):
    # eta(beta) = 0.35 tan(beta) C_T / C_Q equals T v_a / (Q omega) at a point with that advance angle.
    rng = np.random.default_rng(6)
    n, v_a = rng.uniform(-20, 20, (2, 200))
    for model in models.values():
        prop = jp.Propeller(model, 0.2)
        beta = jp.advance_angle(n, v_a, 0.2)
        assert np.allclose(
            np.asarray(jp.efficiency_from_angle(model, beta)),
            np.asarray(prop.efficiency(n, v_a)),
            rtol=1e-9,
            atol=1e-12,
        )


def test_h_model_efficiency_reaches_one_l_model_does_not(models):
    # docs/derivations.md, "Power balance and passivity": the H-model has c_D = 0 where thrust and torque vanish
    # together, so eta -> 1 there (the paper's objection); the L-model's eta_0 peaks well below 1 and falls back to 0 at
    # zero thrust.
    h, lm = models["H"], models["L"]
    J = np.linspace(0.0, 1.5, 30001)
    eta_h = np.asarray(jp.open_water(h, J)[2])
    ahead = np.asarray(jp.open_water(h, J)[0]) > 0
    assert eta_h[ahead].max() > 0.99
    eta_l = np.asarray(jp.open_water(lm, J)[2])
    ahead_l = np.asarray(jp.open_water(lm, J)[0]) > 0
    assert eta_l[ahead_l].max() == pytest.approx(0.561, abs=5e-4)
    assert eta_l[ahead_l][-1] < 0.05


def test_momentum_theory():
    # Ideal efficiency 2 / (1 + sqrt(1 + c)): 1 at zero loading, 2/3 at c = 3 (sqrt 4 = 2), decreasing.
    assert float(jp.ideal_efficiency(0.0)) == 1.0
    assert float(jp.ideal_efficiency(3.0)) == pytest.approx(2.0 / 3.0, rel=1e-15)
    c = np.linspace(0, 50, 101)
    assert np.all(np.diff(np.asarray(jp.ideal_efficiency(c))) < 0)
    # K_T / J^2 = (pi/8) c_T^M.
    k_t, J = 0.3, 0.6
    assert float(jp.thrust_loading(k_t, J)) == pytest.approx(np.pi / 8 * float(jp.momentum_thrust_coefficient(k_t, J)))
    # At J = 0 the loading is infinite (bollard), and the ideal efficiency 0.
    assert float(jp.momentum_thrust_coefficient(0.3, 0.0)) == np.inf
    assert float(jp.ideal_efficiency(np.inf)) == 0.0


@pytest.mark.parametrize("kind", ["O", "L"])
def test_open_water_efficiency_below_ideal(models, kind):
    # A real propeller cannot beat the actuator disk: eta_0 <= eta_ideal(c_T^M) wherever it produces thrust.
    model = models[kind]
    J = np.linspace(0.05, 1.0, 96)
    k_t, _, eta = (np.asarray(x) for x in jp.open_water(model, J))
    ok = k_t > 0
    ideal = np.asarray(jp.ideal_efficiency(jp.momentum_thrust_coefficient(k_t, J)))
    assert np.all(eta[ok] < ideal[ok])


def test_open_water_jit_grad(paper_l):
    # d K_T / d J by autodiff against a central difference (h = 1e-6).
    def k_t(J):
        return jp.open_water(paper_l, J)[0]

    g = jax.jit(jax.grad(k_t))(0.5)
    assert float(g) == pytest.approx(float((k_t(0.5 + 1e-6) - k_t(0.5 - 1e-6)) / 2e-6), rel=1e-7)


def test_open_water_facts_is_a_typed_record_with_strict_json():
    # The eight documented fields, in order; NaN -> null -> NaN round trip; JSON text has no bare NaN.
    import dataclasses
    import json
    import math

    from jaxprop.open_water import OpenWaterFacts, open_water_facts

    names = [f.name for f in dataclasses.fields(OpenWaterFacts)]
    assert names == ["kt0", "kq0", "j_zero_thrust", "j_zero_torque", "eta_peak", "j_peak",
                     "beta_zero_thrust_deg", "beta_zero_torque_deg"]  # fmt: skip
    facts = OpenWaterFacts(0.4, 0.05, 1.0, float("nan"), 0.6, 0.8, 24.0, float("nan"))
    doc = facts.to_json()
    assert doc["j_zero_torque"] is None and doc["kt0"] == 0.4
    text = json.dumps(doc, allow_nan=False)
    back = OpenWaterFacts.from_json(json.loads(text))
    assert math.isnan(back.j_zero_torque) and back.j_peak == 0.8
    with pytest.raises(dataclasses.FrozenInstanceError):
        back.kt0 = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="missing kq0"):
        OpenWaterFacts.from_json({k: v for k, v in doc.items() if k != "kq0"})
    with pytest.raises(ValueError, match="unknown extra"):
        OpenWaterFacts.from_json({**doc, "extra": 1.0})
    # beta of the zeros is atan(J / 0.7 pi) in degrees (the kinematics of docs/conventions.md).
    real = open_water_facts(jp.LModel.paper())
    assert real.beta_zero_thrust_deg == pytest.approx(
        np.rad2deg(np.arctan(real.j_zero_thrust / (0.7 * np.pi))), rel=1e-12
    )
