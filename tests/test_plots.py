"""Figures: every file is produced, has the expected size, is not blank; wrong inputs give clear errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

import jaxprop as jp
from jaxprop import fitting, plots


def pixel_stats(path):
    import matplotlib.image as mpimg

    image = mpimg.imread(path)[..., :3]
    ink = np.mean(np.any(image < 0.9, axis=-1))  # fraction of pixels that are not (near) white
    return image.shape, float(image.std()), float(ink)


@pytest.fixture(scope="module")
def fit_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("fit") / "b4-70-pd1.4.json"
    jp.write_fit(jp.fit(jp.resolve("b4-70-pd1.4")), path)
    return path


@pytest.fixture(scope="module")
def b4_70_fit():
    """The L-model fit of B4-70 P/D 1.0, drawn by two tests (one fit, not the same fit twice)."""
    return jp.fit(jp.resolve("b4-70-pd1.0"))


def test_paper_figures_from_a_fit_file(tmp_path, fit_file):
    from jaxprop.cli import main

    assert main(["plot", "b4-70-pd1.4", "--fit", str(fit_file), "--out", str(tmp_path)]) == 0
    for k in range(2, 7):
        shape, std, ink = pixel_stats(tmp_path / f"fig{k}.png")
        # Readable at README width: at least 500 px wide, and drawn on (ink on 2-60 % of the pixels).
        assert shape[1] >= 500 and shape[0] >= 300
        assert std > 0.05 and 0.02 < ink < 0.6


def test_figures_for_another_bundled_set(tmp_path):
    # Without --fit, the L-model is fitted on the fly; SVG on request.
    model = jp.data.load("b4-55-pd1.0")
    result = jp.fit(jp.resolve("b4-55-pd1.0"))
    files = plots.paper_figures(model, result.params["pitch_angle"], tmp_path, result.model, fmt="svg")
    assert [f.name for f in files] == [f"fig{k}.svg" for k in range(2, 7)]
    for f in files:
        text = f.read_text()
        assert text.startswith("<?xml") and text.count("<path") > 20


def test_fit_figure(tmp_path, b4_70_fit):
    result = b4_70_fit
    data, _ = fitting.fit_data(jp.resolve("b4-70-pd1.0"))
    path = plots.fit_figure(result, data, tmp_path / "fit.png")
    shape, std, ink = pixel_stats(path)
    assert shape[1] >= 800 and std > 0.05 and ink > 0.02


def test_wrong_fit_file_is_a_clear_error(tmp_path, capsys):
    from jaxprop.cli import main

    not_a_fit = jp.data.example_path("samples_b4-70-pd1.4.csv")
    assert main(["plot", "b4-70-pd1.4", "--fit", str(not_a_fit), "--out", str(tmp_path)]) == 2
    assert "samples_b4-70-pd1.4.csv: not a fit result" in capsys.readouterr().err
    # A JSON of another kind (a bundled data file) is named as such.
    other = tmp_path / "data.json"
    other.write_text(json.dumps({"name": "b4-70-pd1.4", "k": [0, 1], "A_T": [0.1, 0.2]}))
    assert main(["plot", "b4-70-pd1.4", "--fit", str(other), "--out", str(tmp_path)]) == 2
    assert "not a jaxprop fit result (field 'format'" in capsys.readouterr().err
    h_fit = tmp_path / "h.json"
    jp.write_fit(jp.fit(jp.resolve("b4-70-pd1.4"), model="H"), h_fit)
    assert main(["plot", "b4-70-pd1.4", "--fit", str(h_fit), "--out", str(tmp_path)]) == 2
    assert "holds a HModel" in capsys.readouterr().err
    assert not any(tmp_path.glob("fig*.png"))


def test_plotting_stays_out_of_the_import_path():
    code = "import sys, jaxprop; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_manoeuvre_and_convergence_figures(tmp_path, paper_l):
    from jaxprop.sim import PlanarVehicle, Thruster, simulate

    thrusters = [Thruster.t200(paper_l, handedness="left"), Thruster.t200(paper_l)]
    volts = np.stack([np.linspace(-8, 4, 6), np.linspace(10, -4, 6)], axis=1)
    tr = simulate(PlanarVehicle.medusa(), thrusters, volts, 0.02, 25)
    path = plots.manoeuvre_figure({"L": tr}, tmp_path / "m.png", "planar")
    shape, std, ink = pixel_stats(path)
    assert shape[1] >= 800 and std > 0.05 and 0.02 < ink < 0.6
    path = plots.convergence_figure({"L newton-tr": [1.0, 1e-2, 1e-6], "L lbfgs": [1.0, 0.5, 0.2]}, tmp_path / "c.png")
    shape, std, ink = pixel_stats(path)
    assert shape[1] >= 500 and std > 0.05 and 0.01 < ink < 0.6


def test_data_figures_in_the_data_terms(tmp_path, capsys, b4_70_fit):
    # `fit --plot` on an open-water table also draws K_T, 10 K_Q, eta_0 against J; on thruster data T and Q against
    # n. Each is a real picture (non-blank: pixel spread > 0.05, ink > 2 %), written where asked, names not shared.
    from jaxprop.cli import main

    table = str(jp.data.example_path("open_water_ka4-70-19a-pd1.4.csv"))
    assert main(["fit", table, "--plot", str(tmp_path / "ow.png")]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ow-open-water.png", "ow.png"]
    shape, std, ink = pixel_stats(tmp_path / "ow-open-water.png")
    assert shape[1] >= 600 and std > 0.05 and ink > 0.02
    thruster = jp.data.read(jp.data.example_path("thruster_t200_bollard_16V.csv"))
    path = plots.data_figure(b4_70_fit, thruster, tmp_path / "t200.png")
    shape, std, ink = pixel_stats(path)
    assert shape[1] >= 800 and std > 0.05 and ink > 0.02


def test_four_quadrant_figure(tmp_path):
    # O, L and the harmonic model over the whole circle with the bollard points: a real picture.
    model = jp.data.load("b4-70-pd1.0")
    path = plots.four_quadrant_figure(
        {"O": model, "L": jp.LModel.paper(), "harmonic": jp.HarmonicModel.from_lmodel(jp.LModel.paper(), order=4)},
        tmp_path / "fq.png",
    )
    shape, std, ink = pixel_stats(path)
    assert shape[1] >= 800 and std > 0.05 and ink > 0.02
