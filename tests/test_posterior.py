"""The fit with the Wageningen prior and its Laplace posterior: Hessian, covariance, bands, result file."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop import fitting

HELD_OUT = "b4-70-pd1.0"
BETA = np.linspace(0.0, 2 * np.pi, 72, endpoint=False)


def open_water_table(name, rows=21):
    """The set's open-water table from J = 0 to zero thrust, as `jaxprop fit` reads one."""
    series = jp.data.load(name)
    j0 = float(jp.open_water_facts(series).j_zero_thrust)
    J = np.linspace(0.0, j0, rows)
    k_t, k_q, _ = (np.asarray(v) for v in jp.open_water(series, J))
    return jp.data.OpenWaterTable(J, k_t, k_q, {"pitch_ratio": jp.data.info(name)["pitch_ratio"]})


@pytest.fixture(scope="module")
def posterior_fit():
    prior = jp.fitting.wageningen_prior(exclude=HELD_OUT).for_design(4, 0.7, 1.0)
    return fitting.fit_with_prior(open_water_table(HELD_OUT), prior)


def _problem(pf):
    config = pf.result.config
    data, _ = fitting.fit_data(open_water_table(HELD_OUT), config)
    settings = config.settings(pf.result.params["pitch_angle"])
    term = fitting.PriorTerm(jnp.asarray(pf.prior.mean), pf.prior.whitening())
    z = jnp.asarray([pf.result.params[k] for k in config.free])
    return data, settings, term, z, np.asarray(pf.prior_weight)


@pytest.fixture(scope="module")
def problem(posterior_fit):
    """The fit's problem at its optimum, its Laplace Hessian, and the gradient of its cost (penalties off), compiled
    once for the two tests that use it (unjitted, the gradient runs op by op: ~20 s)."""
    data, settings, term, z, w = _problem(posterior_fit)

    def cost(v):
        r = fitting.prior_objective(v, data, settings, jnp.asarray(0.0), term, w)
        return r @ r

    gradient = jax.jit(jax.grad(cost))
    hess, _ = fitting.laplace_hessian(z, data, settings, term, w)
    return z, np.asarray(hess), lambda v: np.asarray(gradient(v))


def test_fit_succeeds_and_the_optimum_is_stationary(posterior_fit, problem):
    assert posterior_fit.result.success
    z, hess, grad = problem
    # At the optimum the gradient is small against the cost's curvature scale (measured: |g| / |H z| ~ 1e-8).
    assert float(np.linalg.norm(grad(z))) < 1e-5 * float(np.linalg.norm(hess @ np.asarray(z)))


def test_hessian_against_finite_differences(problem):
    z, hess, grad = problem
    h = 1e-6
    fd = np.stack([(grad(z.at[i].add(h)) - grad(z.at[i].add(-h))) / (2 * h) for i in range(z.size)])
    # Central differences of the exact gradient: error O(h^2) plus rounding ~ 1e-16 |g| / h, far below 1e-6 |H|.
    assert np.max(np.abs(fd - hess)) < 1e-6 * np.max(np.abs(hess))


def test_posterior_covariance_is_symmetric_positive_definite(posterior_fit):
    post = posterior_fit.posterior
    for c in (np.asarray(post.parameter_covariance), np.asarray(post.covariance)):
        np.testing.assert_allclose(c, c.T, atol=1e-14 * np.max(np.abs(c)))
    assert np.linalg.eigvalsh(np.asarray(post.parameter_covariance)).min() > 0
    # The curve covariance has rank <= 18 (the free parameters) in 22 dimensions: positive semidefinite.
    assert np.linalg.eigvalsh(np.asarray(post.covariance)).min() > -1e-12 * np.max(np.asarray(post.covariance))


def test_bands_against_monte_carlo(posterior_fit):
    # Draw the free parameters from a Gaussian around the optimum and evaluate the curves: in the small-noise limit
    # (the covariance scaled by 1e-2) their spread matches the linearly propagated bands (without the model-form
    # term) within 5 % wherever the band is not tiny. At the full posterior the drag's quadratic dependence on the
    # parameters shows: measured median deviation 2 %, largest 61 % where the band is narrowest.
    pf = posterior_fit
    config = pf.result.config
    settings = config.settings(pf.result.params["pitch_angle"])
    z = np.asarray([pf.result.params[k] for k in config.free])
    cov = np.asarray(pf.posterior.parameter_covariance)

    @jax.jit
    @jax.vmap
    def curves(v):
        return config.parametrisation.build(settings.physical(v)).coefficients(jnp.asarray(BETA))

    a_t, a_q = jp.fitting.curve_basis(BETA, np)
    c = np.asarray(pf.posterior.covariance)
    for scale, worst, median in ((1e-2, 0.05, 0.02), (1.0, 1.0, 0.05)):
        draws = np.random.default_rng(0).multivariate_normal(z, scale * cov, size=4000)
        c_t, c_q = (np.asarray(x) for x in curves(jnp.asarray(draws)))
        for mc, a in ((c_t.std(axis=0), a_t), (c_q.std(axis=0), a_q)):
            linear = np.sqrt(scale * np.einsum("bi,ij,bj->b", a, c, a))
            big = linear > 0.05 * linear.max()
            deviation = np.abs(mc[big] / linear[big] - 1.0)
            assert np.max(deviation) < worst and np.median(deviation) < median


def test_posterior_samples_reproduce_the_laplace_posterior(posterior_fit):
    """`Posterior.samples` (issue 30, item 8): 20,000 draws, one batched FourierModel; their coefficients' mean and
    covariance are the posterior's within Monte Carlo error, and their C_T spread at every angle is the linear band
    without the model-form term (sd of a sample sd ~ 1/sqrt(2 n) = 0.5 %: 3 % allowed)."""
    post = posterior_fit.posterior
    models = post.samples(20_000, seed=3)
    c_t = np.asarray(jax.vmap(lambda m: m.coefficients(jnp.asarray(BETA))[0])(models))
    assert c_t.shape == (20_000, BETA.size)
    a_t, _ = jp.fitting.curve_basis(BETA, np)
    c = np.asarray(post.covariance)
    linear = np.sqrt(np.einsum("bi,ij,bj->b", a_t, c, a_t))
    np.testing.assert_allclose(c_t.mean(axis=0), a_t @ np.asarray(post.mean), atol=5 * linear.max() / np.sqrt(2e4))
    big = linear > 0.05 * linear.max()
    assert np.max(np.abs(c_t.std(axis=0)[big] / linear[big] - 1.0)) < 0.03
    assert post.samples(3, seed=3).a_t[0].tolist() == models.a_t[0].tolist()  # the seed decides the draws
    with pytest.raises(ValueError, match="count"):
        post.samples(0)


def test_one_call_prior_fit_from_a_table_and_a_design():
    """`fit_with_prior(table, blades=, area_ratio=)` takes the Wageningen prior at the table's design (its P/D from
    the table's metadata): the same prior as the explicit `for_design` (means to 1e-12)."""
    table = open_water_table(HELD_OUT)
    family = jp.fitting.wageningen_prior(exclude=HELD_OUT)
    explicit = jp.fitting.design_prior(table, family, blades=4, area_ratio=0.7)
    chosen = family.for_design(4, 0.7, float(table.metadata["pitch_ratio"]))
    np.testing.assert_allclose(np.asarray(explicit.mean), np.asarray(chosen.mean), atol=1e-12)
    with pytest.raises(ValueError, match="already one design"):
        fitting.fit_with_prior(table, chosen, blades=4)


def test_result_file_stores_the_posterior(posterior_fit, tmp_path):
    path = fitting.write_fit(posterior_fit.result, tmp_path / "fit.json")
    doc = json.loads(path.read_text())
    post = fitting.Posterior.from_json(doc["uncertainty"])
    m0, s0, _, _ = (np.asarray(v) for v in posterior_fit.posterior.bands(BETA))
    m1, s1, _, _ = (np.asarray(v) for v in post.bands(BETA))
    np.testing.assert_allclose(m1, m0, atol=1e-12)
    np.testing.assert_allclose(s1, s0, rtol=1e-10)
    model = fitting.load_fit(path)
    np.testing.assert_allclose(np.asarray(model.coefficients(BETA)[0]), m0, atol=1e-12)
    assert "bollard astern" in doc["uncertainty"]["predictions"]
    # The file says what the result was fitted with (issue 33): the prior at the design (Z 4, A_E/A_0 0.7, P/D 1).
    assert doc["uncertainty"]["prior"] == posterior_fit.prior.label and post.prior == posterior_fit.prior.label
    assert "Z 4, A_E/A_0 0.7, P/D 1" in post.prior
    assert "prior: wageningen" in posterior_fit.report()


@pytest.mark.parametrize("suffix", ["csv", "json"])
def test_exported_tables_carry_the_bands_and_read_them_back(posterior_fit, tmp_path, suffix):
    # A prior fit's result file, resolved, carries its posterior (Source.uncertainty); the beta and open-water tables
    # exported from it write +-1 sigma columns, which the readers give back equal to the posterior's bands at the
    # table's angles (17 significant digits written: 1e-12 relative).
    from jaxprop import export

    path = fitting.write_fit(posterior_fit.result, tmp_path / "fit.json")
    source = jp.resolve(str(path))
    assert source.uncertainty is not None
    beta_table = export.export_beta_table(source, tmp_path / f"beta.{suffix}", step_deg=5)
    table = jp.data.read_beta_table(beta_table)
    assert table.beta is not None and table.sd_c_t is not None and table.sd_c_q is not None
    _, sd_t, _, sd_q = (np.asarray(v) for v in posterior_fit.posterior.bands(table.beta))
    np.testing.assert_allclose(table.sd_c_t, sd_t, rtol=1e-12)
    np.testing.assert_allclose(table.sd_c_q, sd_q, rtol=1e-12)
    assert "sd_ columns" in table.metadata["uncertainty"]
    ow = jp.data.read_open_water_table(export.export_open_water(source, tmp_path / f"ow.{suffix}", j_step=0.1))
    assert ow.beta is not None and ow.sd_c_t is not None and ow.sd_c_q is not None
    _, sd_t, _, sd_q = (np.asarray(v) for v in posterior_fit.posterior.bands(ow.beta))
    np.testing.assert_allclose(ow.sd_c_t, sd_t, rtol=1e-12)
    np.testing.assert_allclose(ow.sd_c_q, sd_q, rtol=1e-12)
    # A model without bands writes no sd columns.
    plain = jp.data.read_beta_table(export.export_beta_table(jp.LModel.paper(), tmp_path / f"l.{suffix}", step_deg=5))
    assert plain.sd_c_t is None and "uncertainty" not in plain.metadata


def test_bad_input_names_the_argument():
    prior = jp.fitting.wageningen_prior().for_design(4, 0.7, 1.0)
    with pytest.raises(ValueError, match="data_sigma"):
        fitting.fit_with_prior(open_water_table(HELD_OUT), prior, data_sigma=-1.0)
    with pytest.raises(TypeError, match="prior"):
        fitting.fit_with_prior(open_water_table(HELD_OUT), "wageningen")  # type: ignore[arg-type]


def test_first_quadrant_harmonic_fit_without_a_prior_is_refused():
    with pytest.raises(ValueError, match=r"--prior wageningen.*--model L"):
        fitting.fit(open_water_table(HELD_OUT), model="harmonic-4")


def test_cli_fit_with_prior(tmp_path, capsys):
    from jaxprop.cli import main

    table = open_water_table(HELD_OUT)
    path = tmp_path / "ow.csv"
    rows = "\n".join(f"{j:.6f},{t:.6f},{q:.7f}" for j, t, q in zip(table.J, table.k_t, table.k_q, strict=True))
    path.write_text(f"# pitch_ratio: 1.0\n# blades: 4\n# area_ratio: 0.7\nJ,K_T,K_Q\n{rows}\n")
    assert main(["fit", str(path), "--model", "harmonic-4"]) == 2
    assert "--prior wageningen" in capsys.readouterr().err
    out, fig = tmp_path / "fit.json", tmp_path / "fit.png"
    argv = ["fit", str(path), "--model", "harmonic-4", "--prior", "wageningen", "--out", str(out), "--plot", str(fig)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "prior: wageningen (Z 4, A_E/A_0 0.7, P/D 1; 13 sets)" in text
    assert "data covered: beta 0.0..25." in text and "bollard astern" in text and "crash back" in text
    doc = json.loads(out.read_text())
    # The stored prediction of bollard astern thrust lies within 10 % of the series' C_T(180 deg) = -0.179.
    astern = doc["uncertainty"]["predictions"]["bollard astern"]
    # The prior's predictive check is in the file: a clean B4-70 table at its own design, no warning.
    check = fitting.PriorCheck.from_json(doc["uncertainty"]["check"])
    assert check.design == (4.0, 0.7, 1.0) and check.warnings == () and check.log_bayes_factor < 1.0
    assert abs(astern["c_t"] / -0.1791 - 1.0) < 0.10 and astern["sd_t"] > 0
    assert fig.stat().st_size > 10_000
    model = fitting.load_fit(out)
    assert abs(float(model.coefficients(0.0)[0]) - 0.2369) < 0.005
    # The result file as --config reruns the prior fit (issue 33 item 7: it needed --prior again), at its design.
    again = tmp_path / "again.json"
    assert main(["fit", str(path), "--config", str(out), "--out", str(again)]) == 0
    assert "rerun with --prior wageningen" in capsys.readouterr().err
    rerun = json.loads(again.read_text())
    assert rerun["uncertainty"]["check"]["design"] == [4.0, 0.7, 1.0]
    assert rerun["params"] == pytest.approx(doc["params"], rel=1e-9, abs=1e-12)
    # A design outside the sets: its design warnings (and the prior check's: the data disagree with it) are the
    # result's, printed once and kept in the result file.
    far = tmp_path / "far.json"
    assert main(["fit", str(path), "--prior", "wageningen", "--area-ratio", "1.05", "--out", str(far)]) == 0
    text = capsys.readouterr().out
    noted = [w for w in json.loads(far.read_text())["warnings"] if w.startswith("prior: ")]
    assert noted and all(text.count(w) == 1 for w in noted)
    assert any("area_ratio = 1.05 is outside" in w for w in noted) and any("disagree" in w for w in noted)


def test_one_leave_one_set_out_case_meets_the_targets():
    # b4-70-pd1.2 held out: its open-water table and design, the prior from the other 12 sets (measured:
    # rms C_T 0.077, C_Q 0.0149, bollard ahead 0.0 %, astern -0.8 % / -1.5 %, 1-sigma 66 % / 73 %).
    from jaxprop import fitting as pv

    case = pv.leave_one_out_case("b4-70-pd1.2", with_design_withheld=False)
    assert "b4-70-pd1.2" not in jp.fitting.wageningen_prior(exclude="b4-70-pd1.2").names
    assert pv.target_misses(case) == []
    p = case.methods["posterior"]
    assert 0.55 <= p.band1_t <= 0.80 and 0.55 <= p.band1_q <= 0.80
    # One set's series may lie inside 2 sigma everywhere; the 85-99 % bound is for the mean over the 13 sets.
    assert p.band2_t >= 0.85 and p.band2_q >= 0.85
    # Against today's L fit to the same table: the posterior's full-circle C_T error is less than half.
    assert p.full_ct < 0.5 * case.methods["L"].full_ct


def test_prior_weight_and_table_length_are_not_compile_keys(posterior_fit):
    from conftest import CompileCounter

    counter = CompileCounter()
    table, shorter = open_water_table(HELD_OUT), open_water_table(HELD_OUT, rows=17)
    with counter:
        again = fitting.fit_with_prior(table, posterior_fit.prior, prior_weight=3.0 * posterior_fit.prior_weight)
        # 17 rows instead of 21: the same shape buckets as `fit` (at least 128 samples), so the same programs.
        short = fitting.fit_with_prior(shorter, posterior_fit.prior)
    assert counter.compiles == 0
    # Four rows fewer, four residual points fewer (the bollard anchor counts once more in both).
    assert short.result.metrics.points == posterior_fit.result.metrics.points - 4
    assert np.isfinite(short.result.metrics.rms_ct)
    # A heavier prior moves the optimum toward the prior mean (a larger data misfit in the window).
    assert again.result.metrics.rms_ct > posterior_fit.result.metrics.rms_ct


def test_the_prior_check_warns_on_a_wrong_design_and_on_a_ducted_propeller():
    # The predictive check (jaxprop.fitting.prior.check_prior) on held-out tables, the prior from the other sets: a
    # clean table at its true design raises no warning, P/D off by 0.2 does (log Bayes factor above DESIGN_LIMIT),
    # and the Ka 4-70 table in nozzle 19A lies outside the family (misfit above FAMILY_LIMIT) whatever the design.
    # Measured (docs/prior-check.md): log Bayes factors 0.0-0.7 at the true designs, 4.9-14.2 for these wrong ones.
    for name, (z, ae, pd) in (("b4-70-pd1.2", (4, 0.7, 1.2)), ("b3-65-pd1.0", (3, 0.65, 1.0))):
        prior = jp.fitting.wageningen_prior(exclude=name)
        s = open_water_table(name).samples()
        assert s.c_t is not None and s.c_q is not None
        clean = fitting.check_prior(prior, s.beta, s.c_t, s.c_q, (z, ae, pd))
        assert clean.warnings == () and clean.log_bayes_factor < 1.0 and clean.misfit < fitting.prior.FAMILY_REFERENCE
        for wrong in (pd - 0.2, pd + 0.2):
            check = fitting.check_prior(prior, s.beta, s.c_t, s.c_q, (z, ae, wrong))
            assert check.design_improbable and not check.outside_family, (name, wrong, check)
            assert len(check.warnings) == 1 and "disagree" in check.warnings[0]
            # The prior a fit then uses is averaged over the designs the data allow: wider bands than the stated one.
            widened = fitting.prior.checked_prior(prior, check, s.beta, s.c_t, s.c_q)
            stated = prior.for_design(z, ae, wrong)
            assert np.all(np.asarray(widened.bands(BETA)[1]) >= np.asarray(stated.bands(BETA)[1]) - 1e-12)
            assert np.mean(np.asarray(widened.bands(BETA)[1])) > 1.05 * np.mean(np.asarray(stated.bands(BETA)[1]))
    ka = jp.resolve("ka4-70-19a-pd1.4")
    data, _ = fitting.fit_data(ka, fitting.FitConfig(model="harmonic-4", efficiency_weight=0.0))
    used = np.asarray(data.w_t) > 0
    beta, c_t, c_q = (np.asarray(v)[used] for v in (data.beta, data.c_t, data.c_q))
    check = fitting.check_prior(fitting.wageningen_prior(), beta, c_t, c_q, (4, 0.7, 1.4))
    assert check.outside_family and check.misfit > 1.5 * fitting.prior.FAMILY_LIMIT  # measured 0.77
    assert fitting.prior.band_scale(check) == pytest.approx(check.misfit / fitting.prior.FAMILY_REFERENCE)
    assert fitting.PriorCheck.from_json(json.loads(json.dumps(check.to_json()))) == check


def test_the_prior_check_does_not_mistake_noise_for_a_wrong_design():
    # 3 % noise on every K_T and K_Q of a clean table (5 seeds): the noise the data show enters the check, so no
    # warning at the true design, and P/D + 0.2 is still detected.
    name, design = "b4-70-pd1.4", (4, 0.7, 1.4)
    prior = jp.fitting.wageningen_prior(exclude=name)
    table = open_water_table(name)
    rng = np.random.default_rng(3)
    for _ in range(5):
        noisy = jp.data.OpenWaterTable(
            table.J,
            table.k_t * (1 + 0.03 * rng.standard_normal(table.J.size)),
            table.k_q * (1 + 0.03 * rng.standard_normal(table.J.size)),
            {"pitch_ratio": 1.4},
        )
        s = noisy.samples()
        assert s.c_t is not None and s.c_q is not None
        check = fitting.check_prior(prior, s.beta, s.c_t, s.c_q, design)
        assert check.warnings == () and check.noise > 0.003, check
        assert fitting.check_prior(prior, s.beta, s.c_t, s.c_q, (4, 0.7, 1.6)).design_improbable
