"""Verdicts a script can use (issue 24, item 5): `check` exits 0 when the required checks hold, `plot` draws any
source, fit reports print `-` with a reason instead of `nan`, one value per quantity, the bar verdict and a legend,
and models print their values."""

import argparse
import dataclasses
import json
import math
import re
import warnings
from pathlib import Path

import pytest

import jaxprop as jp
from jaxprop.cli import build_parser, main
from jaxprop.fitting import parametrisation

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def l_fit():
    return jp.fit(jp.resolve("b4-70-pd1.4"))


def test_check_requires_origin_c2_only_when_asked(tmp_path, capsys):
    out = tmp_path / "c.json"
    # The paper's L-model passes every check but C^2 at the origin (homogeneous of degree 0 there): exit 0.
    assert main(["check", "paper", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert re.search(r"C\^2 at the origin\s+NO", text)
    assert "required checks pass" in text and "reported, not required: c2_at_origin: no unsmoothed" in text
    doc = json.loads(out.read_text())
    assert doc["required_passed"] is True and "c2_at_origin" not in doc["required"] and len(doc["required"]) == 7
    assert doc["failed"] == ["c2_at_origin"]  # the report itself is unchanged
    out.unlink()
    assert main(["check", "paper", "--require-origin-c2", "--json", str(out)]) == 1
    assert "required checks that say no: c2_at_origin" in capsys.readouterr().out
    assert json.loads(out.read_text())["required_passed"] is False


def test_models_print_their_values():
    model = jp.LModel.paper()
    text = repr(model)
    assert "f32[" not in text and "f64[" not in text
    values = dict(re.findall(r"(\w+)=([-0-9.e+]+)", text))
    for name in ("cl_max", "cd_min", "cd_max", "o_l", "o_d", "pitch_angle"):
        assert float(values[name]) == pytest.approx(float(getattr(model, name)), rel=1e-5)  # 6 significant digits
    harmonic = jp.HarmonicModel.from_lmodel(model)
    text = str(harmonic)
    listed = re.search(r"a=\[([^\]]*)\]", text)
    assert listed is not None
    a = [float(x) for x in listed[1].split(",")]
    assert a == pytest.approx([float(x) for x in harmonic.a], rel=1e-5, abs=1e-12)
    scaled = str(jp.ScaledModel(model, 1.1, 0.9))
    assert scaled.startswith("ScaledModel(model=LModel(cl_max=0.5749") and "thrust_factor=1.1" in scaled


def test_fit_help_gives_every_efficiency_weight_default():
    subparsers = build_parser()._subparsers
    assert subparsers is not None
    commands = subparsers._group_actions[0]
    assert isinstance(commands, argparse._SubParsersAction)
    text = " ".join(commands.choices["fit"].format_help().split())
    for kind, label in (("L", "L"), ("H", "H"), ("harmonic-2", "harmonic-K")):
        assert f"{parametrisation(kind).default_efficiency_weight:g} {label}" in text


def test_report_prints_one_value_per_quantity_a_bar_verdict_and_a_legend(l_fit):
    text = l_fit.report()
    assert "nan" not in text.lower()
    # The 0-50 deg rms C_T appears once (the fit window is that region: the residual line points to the table).
    rms = re.findall(r"0\.\.50 deg[^\n]*?rms C_T ([0-9.]+)", text)
    assert len(rms) == 1
    assert float(rms[0]) == pytest.approx(l_fit.metrics.four_quadrant.primary.rms_ct, abs=5e-5)
    bar = [line for line in text.splitlines() if "four-quadrant bar:" in line]
    items = jp.fitting.four_quadrant_quality(l_fit)
    missed = [k for k, v in items.items() if not v.passed]
    assert len(bar) == 1 and ("not met" in bar[0]) == bool(missed)
    assert all(k in bar[0] for k in missed)  # the L-model misses the astern bollard thrust (+36 %), among others
    assert "legend: c_L = cl_max sin(2 (alpha - o_l))" in text


def test_report_prints_a_dash_and_the_reason_for_undetermined_values(l_fit):
    nan = float("nan")
    m = l_fit.metrics
    fq = dataclasses.replace(m.four_quadrant, bollard_astern_thrust_pct=nan)
    metrics = dataclasses.replace(m, data=dataclasses.replace(m.data, j_zero_torque=nan), four_quadrant=fq)
    text = dataclasses.replace(l_fit, metrics=metrics).report()
    assert "nan" not in text.lower()
    line = next(x for x in text.splitlines() if "J(K_Q = 0)" in x)
    assert f"{m.model.j_zero_torque:.4f}" in line and "data never reaches K_Q = 0" in line and line.count("-") >= 2
    assert "astern (beta = 180 deg): thrust - (no data point at beta = 180 deg" in text
    assert "bollard_astern_thrust_pct not determined" in text


def test_harmonic_legend_explains_every_parameter():
    p = parametrisation("harmonic-4")
    assert all(name in p.legend for name in ("a0..a4", "b1..b4", "zr0..zr4", "zi1..zi4"))


@pytest.mark.parametrize("source", ["paper", "result", "samples"])
def test_plot_draws_any_source(tmp_path, l_fit, capsys, source):
    result = tmp_path / "r.json"
    jp.write_fit(l_fit, result)
    argv = {
        "paper": ["plot", "paper"],
        "result": ["plot", str(result)],
        "samples": ["plot", str(jp.data.example_path("samples_b4-70-pd1.4.csv")), "--fit", str(result)],
    }[source]
    out = tmp_path / "figs"
    out.mkdir()
    assert main([*argv, "--out", str(out)]) == 0, capsys.readouterr().err
    names = sorted(p.name for p in out.iterdir())
    expected = ["fit.png"] if source == "samples" else [f"fig{k}.png" for k in range(2, 7)]
    assert names == expected
    assert all((out / n).stat().st_size > 10_000 for n in names)  # drawn, not empty (a blank PNG is ~2 kB)


def test_data_formats_names_every_result_kind():
    from pathlib import Path

    text = (Path(__file__).parent.parent / "docs" / "data-formats.md").read_text()
    assert '"harmonic-K"' in text and not re.search(r'`model`: `"L"` or `"H"`;', text)
    assert math.isfinite(parametrisation("L").default_efficiency_weight)


def test_the_published_series_are_not_torque_monotone():
    # Why torque monotonicity is reported, not required (jaxprop.analysis.REPORTED_ONLY_CHECKS): every bundled
    # Wageningen set has dQ/dn < 0 somewhere, at the angles the reason states (the exact criterion of
    # jaxprop.models.monotonicity, refined to its minimum), while the paper's L-model and a smooth fit do not need
    # the exemption for thrust.
    assert "monotone_torque" in jp.analysis.REPORTED_ONLY_CHECKS
    assert "monotone_thrust" in jp.analysis.REQUIRED_CHECKS and "passive" in jp.analysis.REQUIRED_CHECKS
    for name in jp.data.names():
        with warnings.catch_warnings():  # the known transcription defects (b4-100's B_T[29]) do not decide this
            warnings.simplefilter("ignore", jp.data.DataDefectWarning)
            series = jp.data.load(name)
        report = jp.models.monotonicity(series)
        assert not report.monotone_torque and report.torque_margin < -0.1, name
        assert -125.0 <= report.torque_worst_beta_deg <= -85.0, (name, report.torque_worst_beta_deg)


def test_a_successful_fit_passes_the_required_checks(l_fit):
    # One verdict: every model `fit` returns as successful passes what `check` requires (constrained fits hold thrust
    # monotonicity and passivity, and the peak efficiency stays below ETA_LIMIT): a fresh L-model fit, and every
    # fit of the atlas (fits/results: the L-model and harmonic-4 on each bundled set, read back with load_fit).
    assert l_fit.success and l_fit.metrics.model.eta_peak < jp.analysis.ETA_LIMIT
    models = {"fresh L fit": l_fit.model}
    for path in sorted((ROOT / "fits" / "results").rglob("*.json")):
        if json.loads(path.read_text())["success"]:  # the atlas keeps its failed fits too (load_fit refuses them)
            models[str(path.relative_to(ROOT))] = jp.load_fit(path)
    assert len(models) >= 25
    for name, model in models.items():
        report = jp.analysis.check(model, points=11)
        assert report.required_failed() == (), (name, report.failed)


def test_an_h_fit_warns_that_check_says_no_to_its_efficiency():
    # Healey's H-model reaches eta_0 = 1 by its form; its fit succeeds with a warning that says so, and check agrees.
    result = jp.fit(jp.resolve("b4-70-pd1.4"), model="H")
    assert result.success and result.model is not None
    assert any("reaches 1 by its form" in w for w in result.warnings)
    report = jp.analysis.check(result.model, points=21)
    assert "eta_below_one" in report.required_failed()
    with pytest.raises(ValueError, match="not reported-only"):
        report.required_failed(("passive",))
