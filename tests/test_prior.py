"""The Wageningen four-quadrant prior: leave-one-set-out construction, covariance, design derivatives, flags."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp

BETA = np.linspace(0.0, 2 * np.pi, 720, endpoint=False)


def _set(name):
    return next(s for s in jp.fitting.wageningen_sets() if s.name == name)


def test_thirteen_sets_with_their_designs():
    names = jp.fitting.wageningen_set_names()
    assert len(names) == 13
    s = _set("b4-70-pd1.0")
    assert s.design == (4.0, 0.7, 1.0)
    # The coefficients reproduce the harmonic-4 fit's C_T at bollard ahead (README: within 0.3 % of 0.237).
    a_t, _ = jp.fitting.curve_basis(0.0, np)
    assert abs(a_t @ s.coefficients - 0.2369) < 0.002


@pytest.mark.parametrize("name", jp.fitting.wageningen_set_names())
def test_no_set_in_its_own_prior(name):
    g = jp.fitting.wageningen_prior(exclude=name)
    assert name not in g.names and len(g.names) == 12
    # The regression is the least-squares fit to the other twelve sets' coefficients alone (to rounding).
    others = [s for s in jp.fitting.wageningen_sets() if s.name != name]
    x = jp.fitting.design_features(*np.asarray([s.design for s in others]).T, xp=np)
    y = np.stack([s.coefficients for s in others])
    expected, *_ = np.linalg.lstsq(x, y, rcond=None)
    np.testing.assert_allclose(np.asarray(g.weights), expected, atol=1e-12)
    # The held-out set's coefficients are nowhere among the training data.
    assert not np.any(np.all(np.isclose(g.coefficients, _set(name).coefficients, atol=1e-12), axis=1))


def test_covariance_from_leave_one_out_residuals_is_spd():
    g = jp.fitting.wageningen_prior(exclude="b4-70-pd1.0")
    c = np.asarray(g.covariance)
    np.testing.assert_allclose(c, c.T, atol=1e-15)
    assert np.linalg.eigvalsh(c).min() > 0
    # Its diagonal is the shrunk second moment of the residuals: diagonal entries are kept exactly.
    np.testing.assert_allclose(np.diag(c), np.mean(g.loo_residuals**2, axis=0), rtol=1e-12)
    assert 0.0 < g.shrinkage < 1.0


def test_mean_is_differentiable_in_the_design():
    g = jp.fitting.wageningen_prior()
    for arg in range(3):
        design = [4.0, 0.7, 1.0]

        def f(x, arg=arg, design=design):
            d = list(design)
            d[arg] = x
            return g.mean(*d) @ jnp.arange(22.0)

        h = 1e-6
        fd = (f(design[arg] + h) - f(design[arg] - h)) / (2 * h)
        assert abs(float(jax.grad(f)(design[arg])) - float(fd)) < 1e-6


def test_leave_one_out_prior_predicts_the_held_out_series():
    # Measured: prior mean alone against b4-70-pd1.0's own series, rms C_T 0.067 over the circle.
    g = jp.fitting.wageningen_prior(exclude="b4-70-pd1.0").for_design(4, 0.7, 1.0)
    m_t, sd_t, m_q, _ = (np.asarray(v) for v in g.bands(BETA))
    d_t, d_q = (np.asarray(v) for v in jp.data.load("b4-70-pd1.0").coefficients(BETA))
    assert np.sqrt(np.mean((m_t - d_t) ** 2)) < 0.08
    assert np.sqrt(np.mean((m_q - d_q) ** 2)) < 0.02
    assert 0.55 < np.mean(np.abs(m_t - d_t) < sd_t) < 0.95  # measured 0.82
    assert g.warnings == ()


def test_designs_outside_the_range_or_off_the_lines_are_flagged():
    g = jp.fitting.wageningen_prior()
    assert any("blades" in w for w in g.for_design(2, 0.7, 1.0).warnings)
    assert any("pitch_ratio" in w for w in g.for_design(4, 0.7, 1.6).warnings)
    assert any("off the sets' two lines" in w for w in g.for_design(5, 0.7, 0.8).warnings)
    assert g.for_design(4, 0.7, 0.8).warnings == ()
    with pytest.raises(ValueError, match="blades"):
        g.for_design("four", 0.7, 1.0)  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match="b9-99"):
        jp.fitting.wageningen_prior(exclude="b9-99")


def test_evidence_finds_the_pitch_ratio_of_first_quadrant_data():
    # Measured: the evidence-weighted mean P/D of the first 50 deg of each held-out set is within 0.05 of its own.
    for name, pd in (("b4-70-pd0.6", 0.6), ("b4-70-pd1.2", 1.2)):
        g = jp.fitting.wageningen_prior(exclude=name)
        d_t, d_q = (np.asarray(v) for v in _set(name).series.coefficients(BETA[:100]))
        p = g.for_data(BETA[:100], d_t, d_q)
        assert abs(float(p.weights @ p.designs[:, 2]) - pd) < 0.05
        assert abs(float(p.weights.sum()) - 1.0) < 1e-12
        assert np.linalg.eigvalsh(np.asarray(p.covariance)).min() > 0


def test_bseries_four_quadrant_command(tmp_path, capsys):
    """`jaxprop bseries B4-70 --pitch-ratio 0.9 --four-quadrant --out F.csv` prints the prior mean with its bands
    and writes a Fourier table that every command reads as a SOURCE; its C_T equals the prior mean's to 1e-12."""
    from jaxprop.cli import main

    out = tmp_path / "b4-70-pd0.9.csv"
    assert main(["bseries", "B4-70", "--pitch-ratio", "0.9", "--four-quadrant", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "bollard astern" in text and "+-" in text
    prior = jp.fitting.wageningen_prior().for_design(4, 0.7, 0.9)
    beta = np.deg2rad([0.0, 135.0, 180.0])
    source = jp.resolve(str(out)).model()
    c_t = np.asarray(source.coefficients(beta)[0])
    assert np.max(np.abs(c_t - np.asarray(prior.bands(beta)[0]))) < 1e-12
    assert c_t[0] > 0 > c_t[2]  # thrust ahead at bollard ahead, astern at bollard astern
    # The file carries the design (issue 33 item 6): read back, the source states its P/D, blades and area ratio.
    resolved = jp.resolve(str(out))
    assert resolved.pitch_ratio == 0.9
    assert float(resolved.metadata["blades"]) == 4 and float(resolved.metadata["area_ratio"]) == 0.7
    # Without --four-quadrant nothing is written: refused, exit 2.
    assert main(["bseries", "B4-70", "--pitch-ratio", "0.9", "--out", str(tmp_path / "x.csv")]) == 2
    assert not (tmp_path / "x.csv").exists()
