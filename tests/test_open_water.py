"""Open water: K_T, K_Q, eta_0; the four-quadrant efficiency on both branches; momentum theory."""

import json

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

    from jaxprop.analysis import OpenWaterFacts, open_water_facts

    names = [f.name for f in dataclasses.fields(OpenWaterFacts)]
    assert names == [
        "kt0",
        "kq0",
        "j_zero_thrust",
        "j_zero_torque",
        "eta_peak",
        "j_peak",
        "beta_zero_thrust_deg",
        "beta_zero_torque_deg",
    ]
    facts = OpenWaterFacts(0.4, 0.05, 1.0, float("nan"), 0.6, 0.8, 24.0, float("nan"))
    doc = facts.to_json()
    assert doc["j_zero_torque"] is None and doc["kt0"] == 0.4
    text = json.dumps(doc, allow_nan=False)
    back = OpenWaterFacts.from_json(json.loads(text))
    assert math.isnan(back.j_zero_torque) and back.j_peak == 0.8
    with pytest.raises(dataclasses.FrozenInstanceError):
        back.kt0 = 1.0  # type: ignore[misc]
    with pytest.raises(ValueError, match="missing field 'kq0'"):
        OpenWaterFacts.from_json({k: v for k, v in doc.items() if k != "kq0"})
    with pytest.raises(ValueError, match=r"unknown field\(s\) extra"):
        OpenWaterFacts.from_json({**doc, "extra": 1.0})
    # beta of the zeros is atan(J / 0.7 pi) in degrees (the kinematics of docs/conventions.md).
    real = open_water_facts(jp.LModel.paper())
    assert real.beta_zero_thrust_deg == pytest.approx(
        np.rad2deg(np.arctan(real.j_zero_thrust / (0.7 * np.pi))), rel=1e-12
    )


# --- characteristic numbers against independent oracles ----------------------------------------------------------


def test_zero_crossings_closed_interval():
    from jaxprop._core import zero_crossings

    x = np.array([0.0, 1.0, 2.0, 3.0])
    # A sample exactly 0 counts once (not also as a crossing of the intervals beside it), at either end too.
    assert zero_crossings(x, [1.0, 0.0, -1.0, -2.0]).tolist() == [1.0]
    assert zero_crossings(x, [3.0, 2.0, 1.0, 0.0]).tolist() == [3.0]
    assert zero_crossings(x, [0.0, 1.0, 2.0, 3.0]).tolist() == [0.0]
    assert zero_crossings(x, [1.0, 0.0, 1.0, 2.0]).tolist() == [1.0]  # touching zero is a zero
    assert zero_crossings(x, [1.0, 2.0, 3.0, 4.0]).size == 0
    # A linear function's sign change is placed at its exact root (hand computation: 0.4 - 0.3 x = 0 at 4/3).
    assert zero_crossings(x, 0.4 - 0.3 * x) == pytest.approx([4.0 / 3.0], rel=1e-15)
    # Two crossings, ascending.
    assert zero_crossings(x, [1.0, -1.0, -1.0, 1.0]).tolist() == [0.5, 2.5]


def _dense_peak(J, k_t, k_q):
    """Oracle: the largest eta_0 = J K_T / (2 pi K_Q) on a dense grid where K_T, K_Q > 0 (plain NumPy)."""
    ok = (J > 0) & (k_t > 0) & (k_q > 0)
    eta = np.where(ok, J * k_t / (2 * np.pi * np.where(ok, k_q, 1.0)), -np.inf)
    i = int(np.argmax(eta))
    return eta[i], J[i]


def test_table_facts_interpolate_between_rows():
    from jaxprop.analysis import table_facts

    # Quadratic K_T and K_Q: the table's facts are the curves' own (hand-computed zeros, dense-grid peak).
    def curves(J):
        return 0.5 - 0.3 * J - 0.15 * J**2, 0.07 - 0.02 * J - 0.012 * J**2

    J = np.linspace(0.0, 1.4, 15)  # step 0.1, beyond zero thrust
    facts = table_facts(J, *curves(J))
    j0 = (-0.3 + np.sqrt(0.09 + 4 * 0.15 * 0.5)) / (2 * 0.15)  # root of K_T: 1.0817
    assert facts.kt0 == 0.5 and facts.kq0 == 0.07
    # Linear interpolation between the rows J = 1.0 (K_T = 0.05) and 1.1 (K_T = -0.0115), by hand: 1 + 0.1 * 0.05 /
    # 0.0615; within (h^2 / 8) |K_T''| / |K_T'| = 0.01 / 8 * 0.3 / 0.6 = 6.3e-4 of the true root.
    assert facts.j_zero_thrust == pytest.approx(1.0 + 0.1 * 0.05 / 0.0615, rel=1e-12)
    assert abs(facts.j_zero_thrust - j0) < 6.3e-4
    assert np.isnan(facts.j_zero_torque)  # K_Q > 0 to J = 1.4: not reached in the table
    assert np.isnan(facts.beta_zero_torque_deg)
    assert facts.beta_zero_thrust_deg == pytest.approx(np.rad2deg(np.arctan(facts.j_zero_thrust / (0.7 * np.pi))))
    dense = np.linspace(0.0, 1.4, 1_400_001)
    eta_max, j_max = _dense_peak(dense, *curves(dense))
    # The peak of the curve, not the largest tabulated value (0.0012 lower here, 10^4 times the tolerance below).
    tabulated = np.max(J[1:10] * curves(J)[0][1:10] / (2 * np.pi * curves(J)[1][1:10]))
    assert eta_max - tabulated > 1e-3
    assert facts.eta_peak == pytest.approx(eta_max, abs=1e-7)
    assert facts.j_peak == pytest.approx(j_max, abs=1e-4)


def test_table_facts_exact_zero_rows_and_tables_that_end_early():
    from jaxprop.analysis import table_facts

    J = np.round(np.arange(0.0, 1.0001, 0.1), 10)
    k_t = 0.4 * (1.0 - J)  # exactly 0 at the last row
    k_q = 0.05 * (1.0 - J)  # zero torque at the same row
    facts = table_facts(J, k_t, k_q)
    assert facts.j_zero_thrust == 1.0 and facts.j_zero_torque == 1.0
    assert facts.beta_zero_thrust_deg == pytest.approx(np.rad2deg(np.arctan(1.0 / (0.7 * np.pi))), rel=1e-14)
    # eta_0 = 0.4 J / (2 pi 0.05) rises to J = 1, where K_T and K_Q vanish together: the peak is that finite limit
    # (as for the H-model), 0.4 / (0.1 pi) = 1.2732, reached at the end of the rows.
    assert facts.eta_peak == pytest.approx(0.4 / (0.1 * np.pi), abs=1e-3)
    assert facts.j_peak == pytest.approx(1.0, abs=1e-3)
    # Rising eta_0 in a table that ends before any zero: the peak is not reached in the table.
    rising = table_facts([0.0, 0.2, 0.4, 0.6], [0.4, 0.38, 0.36, 0.34], [0.05, 0.05, 0.05, 0.05])
    assert np.isnan(rising.eta_peak) and np.isnan(rising.j_peak)
    # A table ending before zero thrust, with no J = 0 row: those facts are NaN, not extrapolated.
    short = table_facts([0.2, 0.4, 0.6], [0.3, 0.25, 0.2], [0.05, 0.045, 0.04])
    assert np.isnan(short.kt0) and np.isnan(short.kq0) and np.isnan(short.j_zero_thrust)
    # Rows in any order; the same J twice is refused.
    assert table_facts(J[::-1], k_t[::-1], k_q[::-1]) == facts
    with pytest.raises(ValueError, match="appears twice"):
        table_facts([0.0, 0.5, 0.5], [0.4, 0.3, 0.2], [0.05, 0.04, 0.03])


def test_efficiency_peaks_only_where_defined():
    from jaxprop.analysis import table_facts

    # K_Q reaches 0 before K_T (a defect): eta_0 -> +inf there. The peak is the hump before it, not the blow-up.
    def curves(J):
        return 0.45 - 0.3 * J, 0.06 * (1.0 - (J / 1.2) ** 16)

    J = np.linspace(0.0, 1.2, 121)
    facts = table_facts(J, *curves(J))
    assert facts.j_zero_torque == pytest.approx(1.2, rel=1e-12)  # hand computation: (1.2 / 1.2)^16 = 1
    assert np.isnan(facts.j_zero_thrust)  # K_T = 0 at J = 1.5, past the table
    k_t, k_q = curves(J[:-1])
    eta = J[:-1] * k_t / (2 * np.pi * k_q)
    assert eta[-1] > 5 * eta[75]  # the blow-up towards the torque zero: the largest row, 5x the hump
    dense = np.linspace(0.0, 0.9, 900_001)
    eta_max, j_max = _dense_peak(dense, *curves(dense))
    assert 0.6 < j_max < 0.85  # an interior hump
    assert facts.eta_peak == pytest.approx(eta_max, abs=1e-6)
    assert facts.j_peak == pytest.approx(j_max, abs=1e-3)


def test_model_facts_against_a_dense_grid(b4_70):
    from jaxprop.analysis import open_water_facts

    facts = open_water_facts(b4_70)
    J = np.linspace(0.0, facts.j_zero_thrust, 400_001)
    k_t, k_q, _ = (np.asarray(x) for x in jp.open_water(b4_70, J))
    eta_max, j_max = _dense_peak(J, k_t, k_q)
    assert facts.eta_peak == pytest.approx(eta_max, abs=1e-8)
    assert facts.j_peak == pytest.approx(j_max, abs=1e-5)
    # Zeros: K_T and K_Q evaluated there are 0 to bisection accuracy.
    k_t0, k_q0, _ = jp.open_water(b4_70, [facts.j_zero_thrust, facts.j_zero_torque])
    assert abs(float(k_t0[0])) < 1e-12 and abs(float(k_q0[1])) < 1e-12


def test_b4_100_peak_is_its_hump_not_the_torque_zero():
    # `jaxprop data show b4-100-pd1.0` printed peak eta_0 = 169.68: K_Q vanishes (J = 1.113) before K_T (1.148),
    # so eta_0 blows up there. The peak is the maximum of the curve's hump (dense-grid oracle below J = 0.9).
    import warnings

    from jaxprop.analysis import open_water_facts

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", jp.data.DataDefectWarning)
        model = jp.data.load("b4-100-pd1.0")
    facts = open_water_facts(model)
    assert facts.j_zero_torque < facts.j_zero_thrust
    J = np.linspace(0.0, 0.9, 200_001)
    k_t, k_q, _ = (np.asarray(x) for x in jp.open_water(model, J))
    eta_max, j_max = _dense_peak(J, k_t, k_q)
    assert facts.eta_peak == pytest.approx(eta_max, abs=1e-8)
    assert facts.eta_peak < 1.0
    assert facts.j_peak == pytest.approx(j_max, abs=1e-5)


def test_h_model_efficiency_tends_to_one_at_its_common_zero(models):
    # H-model: K_T and K_Q vanish together at beta = phi, where eta_0 -> 1 (NOTES: the paper's objection). The
    # peak is that finite limit (to the grid's resolution), not NaN.
    from jaxprop.analysis import open_water_facts

    facts = open_water_facts(models["H"])
    assert facts.j_zero_thrust == pytest.approx(facts.j_zero_torque, rel=1e-9)
    assert facts.eta_peak == pytest.approx(1.0, abs=1e-3)


def test_a_fit_to_the_users_own_table_in_its_own_terms(tmp_path):
    # DataSet.own_fit: K_T and 10 K_Q errors in percent of the J = 0 value and the eta_0 error, against a NumPy
    # computation at the table's rows. The series itself reproduces its own table exactly; thrust scaled by 1.05
    # gives 5 % at J = 0 (K_T is largest there) and passes nothing; the fit result carries it into its file.
    series = jp.data.load("b4-70-pd1.0")
    J = np.linspace(0.0, float(jp.open_water_facts(series).j_zero_thrust), 21)
    k_t, k_q, _ = (np.asarray(v) for v in jp.open_water(series, J))
    table = jp.data.OpenWaterTable(J, k_t, k_q, {"pitch_ratio": 1.0})
    exact = table.own_fit(series)
    assert exact.passed and max(exact.k_t_pct, exact.k_q_pct, exact.eta) < 1e-10 and exact.scale == "J = 0"
    scaled = jp.ScaledModel(series, 1.05, 1.0)
    off = table.own_fit(scaled)
    m_t = 1.05 * k_t
    defined = (k_t > 0) & (k_q > 0)
    eta_error = np.max(np.abs(J * (m_t - k_t) / (2 * np.pi * k_q))[defined])
    assert off.k_t_pct == pytest.approx(100 * np.max(np.abs(m_t - k_t)) / k_t[0], rel=1e-9)
    assert off.k_t_pct == pytest.approx(5.0, rel=1e-9) and off.k_q_pct < 1e-10
    assert off.eta == pytest.approx(eta_error, rel=1e-9) and not off.passed
    assert "NOT within 2 % / 2 % / 0.02" in off.line()
    # In a fit's report first, and in its result file (the metrics block), read back.
    result = jp.fit(table)
    assert result.metrics.own_data is not None
    assert result.report().splitlines()[1].strip().startswith("your data (open-water table, 21 rows")
    path = jp.fitting.write_fit(result, tmp_path / "r.json")
    doc = json.loads(path.read_text())
    back = jp.fitting.FitMetrics.from_json(doc["metrics"])
    assert back.own_data == result.metrics.own_data
    # A model source has no own terms beyond the four-quadrant ones.
    assert jp.fit(jp.resolve("b4-70-pd1.4")).metrics.own_data is None
