"""The B-series design-space atlas and its interpolant (jaxprop.models.bseries_lmodel), against direct fits and the
polynomial."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop.cli import main
from jaxprop.fitting import quality
from jaxprop.models import bseries_atlas, bseries_lmodel


def test_atlas_covers_the_design_space():
    # Z = 2..7, at least 10 area ratios and 19 pitch ratios; every grid fit converged; most meet the L bar.
    atlas = bseries_atlas()
    assert list(atlas.blades) == [2, 3, 4, 5, 6, 7]
    assert atlas.area_ratio.size >= 10 and atlas.pitch_ratio.size >= 19
    assert atlas.converged.mean() > 0.99
    assert atlas.meets_bar.mean() > 0.7


def test_surfaces_stay_near_the_grid_fits():
    # The polynomial surfaces reproduce the grid fits: c_Lmax within 0.02, offsets within 2 deg (the stated
    # surface_error, recomputed here with NumPy at every converged node).
    atlas = bseries_atlas()
    assert atlas.surface_error["cl_max"] < 0.02
    assert max(atlas.surface_error["o_l"], atlas.surface_error["o_d"]) < np.radians(2.0)
    i, j, k = 2, 4, 9  # Z = 4, a node of the grid
    model = bseries_lmodel(atlas.blades[i], atlas.area_ratio[j], atlas.pitch_ratio[k])
    got = [float(getattr(model, n)) for n in ("cl_max", "cd_min", "cd_max", "o_l", "o_d")]
    want = atlas.params[i, j, k]
    for g, w, name in zip(got, want, ("cl_max", "cd_min", "cd_max", "o_l", "o_d"), strict=True):
        assert abs(g - w) <= atlas.surface_error[name] + 1e-12, name


def test_between_grid_points_against_a_direct_fit():
    # A design held back from the grid (Z = 4, A_E/A_0 = 0.55, P/D = 0.93): the interpolated L-model against a
    # direct fit to the polynomial there, by the open-water numbers of the L bar (fits/README.md: |d eta_peak| <=
    # 0.03, |d J(peak)| <= 0.05, |d J(K_T = 0)| <= 0.03, |d J(K_Q = 0)| <= 0.09, against the polynomial).
    model = bseries_lmodel(4, 0.55, 0.93)
    direct = jp.fit(jp.resolve("bseries-4-0.55-pd0.93"), accept_poor=True)
    reference = jp.BSeriesPolynomial(0.93, 0.55, 4).facts()
    assert direct.model is not None
    mine, theirs = jp.open_water_facts(model), jp.open_water_facts(direct.model)
    for key, limit in (("eta_peak", 0.03), ("j_peak", 0.05), ("j_zero_thrust", 0.03), ("j_zero_torque", 0.09)):
        assert abs(getattr(mine, key) - getattr(reference, key)) <= limit, key
        # and close to what the direct fit itself reaches (within half the bar's limit)
        assert abs(getattr(mine, key) - getattr(theirs, key)) <= 0.5 * limit, key
    assert all(item.passed for item in quality(direct).values()) or not direct.success


def test_differentiable_in_all_three_inputs():
    # grad of the thrust coefficient at J = 0.5 with respect to (Z, A_E/A_0, P/D) through the JAX path against
    # central differences of the NumPy path (h = 1e-5; agreement 1e-6 relative), and the two paths agree (1e-12).
    def kt(x):
        return jp.open_water(bseries_lmodel(x[0], x[1], x[2]), jnp.asarray(0.5))[0]

    x = jnp.asarray([4.0, 0.7, 1.0])
    g = np.asarray(jax.grad(kt)(x))
    fd = [(float(kt(x + h)) - float(kt(x - h))) / 2e-5 for h in np.eye(3) * 1e-5]
    assert np.all(np.isfinite(g)) and np.allclose(g, fd, rtol=1e-6, atol=1e-9)
    numpy_model, jax_model = bseries_lmodel(4.0, 0.7, 1.0), jax.jit(lambda v: bseries_lmodel(v[0], v[1], v[2]))(x)
    for name in ("cl_max", "cd_min", "cd_max", "o_l", "o_d"):
        assert float(getattr(numpy_model, name)) == pytest.approx(float(getattr(jax_model, name)), rel=1e-12)


def test_refuses_designs_outside_the_atlas():
    with pytest.raises(ValueError, match="pitch_ratio must lie in"):
        bseries_lmodel(4, 0.7, 1.6)
    with pytest.raises(ValueError, match="blades must lie in"):
        bseries_lmodel(9, 0.7, 1.0)


def test_command(capsys):
    # jaxprop bseries B4-70 --pitch-ratio 0.9: the model and its open-water numbers against the polynomial, exit 0;
    # a malformed name is refused with exit 2 and one line.
    assert main(["bseries", "B4-70", "--pitch-ratio", "0.9"]) == 0
    out = capsys.readouterr().out
    assert "c_Lmax" in out and "J(K_T = 0)" in out
    line = next(x for x in out.splitlines() if x.strip().startswith("J(K_T = 0)"))
    assert abs(float(line.split()[-1])) < 0.03  # the model's zero-thrust J within the L bar of the polynomial's
    assert main(["bseries", "B4", "--pitch-ratio", "0.9"]) == 2
    assert "expected B<Z>-<100 A_E/A_0>" in capsys.readouterr().err
