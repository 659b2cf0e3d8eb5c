"""Tables exported by jaxprop.export and read back: beta tables, open-water tables, Fourier coefficients."""

import json
from pathlib import Path
from typing import Literal

import equinox as eqx
import numpy as np
import pytest
import scipy.interpolate
from conftest import numpy_fourier

import jaxprop as jp
from jaxprop import export as ex
from jaxprop.sim import Thruster

REPO = Path(__file__).resolve().parents[1]
RNG = np.random.default_rng(15)


@pytest.fixture(scope="module")
def kinds(models):
    """One model of every kind the exporters handle: O, H, L, harmonic (with odd harmonics), scaled, a thruster."""
    harmonic = jp.HarmonicModel(
        a=[0.02, 0.01, 0.45, -0.03],
        b=[0.0, 0.02, 0.2, 0.01],
        zr=[0.5, 0.05, -0.3, 0.02],
        zi=[0.0, 0.03, 0.1, 0.0],
        pitch_angle=0.4,
    )
    return {
        **models,
        "harmonic": harmonic,
        "scaled": jp.ScaledModel(models["L"], 1.2, 0.9),
        "thruster": Thruster.t200(models["L"]),
    }


def csv_rows(path):
    """The numbers of a CSV file below its header, comment lines skipped (plain Python parsing)."""
    lines = [line for line in Path(path).read_text().splitlines() if line and not line.startswith("#")]
    return np.array([[float(x) for x in line.split(",")] for line in lines[1:]])


def coefficient_model(obj):
    return obj.propeller.model if isinstance(obj, Thruster) else obj


@pytest.mark.parametrize("kind", ["O", "H", "L", "harmonic", "scaled", "thruster"])
@pytest.mark.parametrize("suffix", ["csv", "json"])
def test_beta_table_round_trip(kinds, kind, suffix, tmp_path):
    obj = kinds[kind]
    model = coefficient_model(obj)
    path = ex.export(jp.resolve("paper") if kind == "L" else obj, "beta-table", tmp_path / f"t.{suffix}", step_deg=5)
    for interpolation in ("cubic", "linear"):
        table = jp.data.read_beta_table(path, interpolation=interpolation)
        assert table.beta is not None and table.stated_error is not None
        assert table.beta.size == 72
        assert np.allclose(np.rad2deg(table.beta), 5.0 * np.arange(72), rtol=0, atol=1e-12)
        # At the table points: the model's values (table printed with round-trip digits; 1e-12).
        ref = model.coefficients(table.beta)
        got = table.model.coefficients(table.beta)
        for g, r in zip(got, ref, strict=True):
            assert np.max(np.abs(np.asarray(g) - np.asarray(r))) <= 1e-12
        # Between them: within the stated interpolation error (measured on 16 points per interval; 1 % for the
        # maxima between those samples).
        beta = RNG.uniform(-2 * np.pi, 2 * np.pi, 1500)
        stated = table.stated_error[interpolation]
        for g, r, key in zip(table.model.coefficients(beta), model.coefficients(beta), ("ct", "cq"), strict=True):
            err = np.max(np.abs(np.asarray(g) - np.asarray(r)))
            assert err <= 1.01 * stated[key] + 1e-15
            assert err >= 0.5 * stated[key]  # the statement is not a loose bound either
    if suffix == "json":
        doc = json.loads(path.read_text())
        assert {"beta_deg", "ct", "cq", "convention", "model", "format"} <= set(doc)
        assert doc["format"] == jp.data.BETA_TABLE_FORMAT
    else:
        # The CSV is also a samples file of docs/data-formats.md.
        samples = jp.data.read_samples_csv(path)
        assert samples.c_t is not None and table.c_t is not None
        assert np.array_equal(samples.c_t, table.c_t)


def test_tabulated_model_against_scipy(models):
    """The periodic cubic spline equals SciPy's (bc_type='periodic') on an uneven grid, to 1e-12."""
    beta = np.sort(RNG.uniform(0, 2 * np.pi, 40))
    c_t, c_q = (np.asarray(c) for c in models["O"].coefficients(beta))
    tab = ex.TabulatedModel(beta, c_t, c_q)
    x = RNG.uniform(beta[0], beta[0] + 2 * np.pi, 2000)
    knots = np.append(beta, beta[0] + 2 * np.pi)
    for got, values in zip(tab.coefficients(x), (c_t, c_q), strict=True):
        spline = scipy.interpolate.CubicSpline(knots, np.append(values, values[0]), bc_type="periodic")
        assert np.max(np.abs(np.asarray(got) - spline(x))) <= 1e-12
    linear = ex.TabulatedModel(beta, c_t, c_q, "linear")
    assert np.allclose(
        np.asarray(linear.coefficients(x)[0]), np.interp(x, knots, np.append(c_t, c_t[0])), rtol=0, atol=1e-13
    )


def test_beta_table_in_radians(models, tmp_path):
    beta = np.linspace(0, 2 * np.pi, 90, endpoint=False)
    c_t, c_q = (np.asarray(c) for c in models["L"].coefficients(beta))
    rows = "\n".join(f"{float(b)!r},{float(t)!r},{float(q)!r}" for b, t, q in zip(beta, c_t, c_q, strict=True))
    (tmp_path / "r.csv").write_text("beta_rad,C_T,C_Q\n" + rows + "\n")
    (tmp_path / "u.csv").write_text("beta,C_T,C_Q\n" + rows + "\n")
    (tmp_path / "r.json").write_text(json.dumps({"beta": list(beta), "ct": list(c_t), "cq": list(c_q)}))
    units: tuple[tuple[Path, Literal["rad"] | None], ...] = (
        (tmp_path / "r.csv", None),
        (tmp_path / "u.csv", "rad"),
        (tmp_path / "r.json", "rad"),
    )
    for path, unit in units:
        table = jp.data.read_beta_table(path, angle_unit=unit)
        assert np.max(np.abs(np.asarray(table.model.coefficients(beta)[1]) - c_q)) <= 1e-12
    with pytest.raises(ValueError, match="angle_unit"):
        jp.data.read_beta_table(tmp_path / "u.csv")
    with pytest.raises(ValueError, match="angle_unit"):
        jp.data.read_beta_table(tmp_path / "r.csv", angle_unit="deg")


@pytest.mark.parametrize("kind", ["O", "L", "harmonic"])
def test_open_water_round_trip(kinds, kind, tmp_path):
    model = kinds[kind]
    path = ex.export_open_water(model, tmp_path / "ow.csv", j_min=-0.5, j_max=1.2, j_step=0.02)
    header = next(line for line in path.read_text().splitlines() if not line.startswith("#")).split(",")
    assert header == ["J", "K_T", "K_Q", "eta_0", "K_T_astern", "K_Q_astern", "eta_0_astern"]
    data = csv_rows(path)
    J = data[:, 0]
    assert np.allclose(J, np.linspace(-0.5, 1.2, 86), rtol=0, atol=1e-12)
    # Ahead branch against jaxprop.open_water (J >= 0) and every row against K = C (pi/8)(J^2 + 0.49 pi^2).
    ahead = J >= 0
    k_t, k_q, eta = (np.asarray(x) for x in jp.open_water(model, J[ahead]))
    assert np.allclose(data[ahead, 1], k_t, rtol=1e-13, atol=1e-15)
    assert np.allclose(data[ahead, 2], k_q, rtol=1e-13, atol=1e-15)
    assert np.allclose(data[ahead, 3], eta, rtol=1e-12, atol=1e-15)
    scale = np.pi / 8 * (J**2 + 0.49 * np.pi**2)
    beta = np.arctan(J / (0.7 * np.pi))
    for column, b in ((1, beta), (4, beta + np.pi)):
        c_t, c_q = (np.asarray(c) for c in model.coefficients(b))
        assert np.allclose(data[:, column], scale * c_t, rtol=1e-13, atol=1e-15)
        assert np.allclose(data[:, column + 1], scale * c_q, rtol=1e-13, atol=1e-15)
        assert np.allclose(data[:, column + 2], J * scale * c_t / (2 * np.pi * scale * c_q), rtol=1e-12)
    # Read back: the model at the table points (1e-12), and within the stated error inside the covered range.
    table = jp.data.read_open_water_table(path)
    assert table.report is not None and table.beta is not None and table.stated_error is not None
    assert (table.report.interpolation, table.report.interpolation_from) == ("linear", "default")
    assert len(table.coverage) == 2
    assert table.beta.size == 2 * J.size
    for g, r in zip(table.model.coefficients(table.beta), model.coefficients(table.beta), strict=True):
        assert np.max(np.abs(np.asarray(g) - np.asarray(r))) <= 1e-12
    lo, hi = table.coverage[0]
    b = RNG.uniform(lo, hi, 1000)
    b = np.concatenate([b, b + np.pi])
    stated = table.stated_error["linear"]
    for g, r, key in zip(table.model.coefficients(b), model.coefficients(b), ("ct", "cq"), strict=True):
        assert np.max(np.abs(np.asarray(g) - np.asarray(r))) <= 1.01 * stated[key] + 1e-15
    if kind == "O":
        # The B-series set is not symmetric: the astern branch is not minus the ahead one.
        assert np.max(np.abs(data[:, 4] + data[:, 1])) > 0.05


def test_open_water_json_and_default_range(models, tmp_path):
    path = ex.export(models["O"], "open-water", tmp_path / "ow.json")
    doc = json.loads(path.read_text())
    facts = jp.open_water_facts(models["O"])
    # Default J range: 0 .. 1.1 times the zero-thrust J, rounded up to a step of 0.01.
    assert doc["J"][0] == 0.0
    assert 1.1 * facts.j_zero_thrust <= doc["J"][-1] + 1e-9 <= 1.1 * facts.j_zero_thrust + 0.01 + 1e-9
    table = jp.data.read_open_water_table(path)
    assert table.beta is not None and table.c_t is not None
    assert np.max(np.abs(np.asarray(table.model.coefficients(table.beta)[0]) - table.c_t)) <= 1e-12


def test_fourier_of_a_bundled_o_model_reads_back_exactly(models, tmp_path):
    o = models["O"]
    plain = ex.export_fourier(jp.resolve("b4-70-pd1.0"), tmp_path / "f.csv")
    back = jp.data.read_fourier_csv(plain)
    for name in ("a_t", "b_t", "a_q", "b_q"):
        assert np.array_equal(np.asarray(getattr(back, name)), np.asarray(getattr(o, name)))
    js = jp.data.read_fourier_table(ex.export_fourier(o, tmp_path / "f.json"))
    assert isinstance(js.model, jp.FourierModel) and js.stated_error is not None
    assert np.array_equal(np.asarray(js.model.a_q), np.asarray(o.a_q))
    assert js.stated_error["ct"] <= 1e-14  # exact: rounding of the two evaluations only


def test_published_scaling_matches_the_bundled_published_csv(models, tmp_path):
    path = ex.export_fourier(models["O"], tmp_path / "pub.csv", scaling="published")
    ours = csv_rows(path)
    theirs = csv_rows(REPO / "data" / "examples" / "fourier_b4-70-pd1.0_published.csv")
    assert ours.shape == theirs.shape == (31, 5)
    # 100 C_T* and -1000 C_Q*, A_0 not halved: the printed numbers, to the rounding of x 100 / 100.
    assert np.allclose(ours, theirs, rtol=1e-14, atol=0)
    # And the file reads back through the data reader in either way, metadata or argument.
    for table in (jp.data.read_fourier_table(path), jp.data.read_fourier_table(path, scaling="published")):
        assert isinstance(table.model, jp.FourierModel)
        assert np.allclose(np.asarray(table.model.a_q), np.asarray(models["O"].a_q), rtol=1e-15, atol=0)
    with pytest.raises(ValueError, match="contradicts"):
        jp.data.read_fourier_table(path, scaling="plain")
    back = jp.data.read_fourier_csv(path, scaling="published")
    assert np.allclose(np.asarray(back.b_t), np.asarray(models["O"].b_t), rtol=1e-15, atol=0)


def test_fourier_exact_and_projected(kinds, tmp_path):
    harmonic = kinds["harmonic"]
    a_t, _, a_q, _, exact = ex.fourier_coefficients(harmonic)
    assert bool(exact) and a_t.size == harmonic.order + 2
    assert np.array_equal(a_q, np.asarray(harmonic.fourier_coefficients()[2]))
    # The L-model is exactly harmonics 0..3; the FFT of samples gives the same to rounding (independent oracle).
    lm = kinds["L"]
    a_t, b_t, _, _, exact = ex.fourier_coefficients(lm)
    assert bool(exact) and a_t.size == 4
    beta = 2 * np.pi * np.arange(64) / 64
    f = np.fft.rfft(np.asarray(lm.coefficients(beta)[0])) / 64
    assert np.allclose(a_t[1:], 2 * f.real[1:4], atol=1e-15) and np.allclose(b_t[1:], -2 * f.imag[1:4], atol=1e-15)
    # Truncated to order 1: not exact; the stated max error of C_T is the amplitude of the dropped harmonic 3.
    path = ex.export_fourier(lm, tmp_path / "l1.json", order=1)
    doc = json.loads(path.read_text())
    assert doc["exact"] is False and len(doc["A_T"]) == 2
    assert doc["max_error_ct"] == pytest.approx(np.hypot(a_t[3], b_t[3]), rel=1e-6)
    # A scaled O-model: the factors times the coefficients.
    scaled = jp.ScaledModel(kinds["O"], 1.5, 0.5)
    coef = ex.fourier_coefficients(scaled)
    assert np.allclose(coef[0], 1.5 * np.asarray(kinds["O"].a_t), rtol=1e-15)
    assert np.allclose(coef[3], 0.5 * np.asarray(kinds["O"].b_q), rtol=1e-15)


def test_fourier_projection_of_a_non_fourier_model(tmp_path):
    """The open-water extension (a jump at n = 0) is projected by FFT: the series matches the FFT oracle, and the
    stated max error is what the series misses on a fine grid (large at the jump: Gibbs)."""
    model = jp.resolve("b4-70-pd1.0:openwater").model()
    path = ex.export_fourier(model, tmp_path / "ow.csv", order=12)
    back = jp.data.read_fourier_table(path)
    beta = RNG.uniform(0, 2 * np.pi, 3000)
    series = numpy_fourier(back.model, beta)[0]
    assert back.stated_error is not None
    assert back.stated_error["ct"] >= np.max(np.abs(series - np.asarray(model.coefficients(beta)[0]))) * 0.99
    assert back.stated_error["ct"] > 1e-3
    assert path.read_text().count("# exact: false") == 1


def test_fit_result_and_thruster_sources(kinds, tmp_path):
    fit = REPO / "fits" / "results" / "b4-70-pd1.0.json"
    model = jp.load_fit(fit)
    path = ex.export(jp.resolve(str(fit)), "beta-table", tmp_path / "fit.csv", step_deg=10)
    table = jp.data.read_beta_table(path)
    assert table.beta is not None and table.c_t is not None
    assert np.max(np.abs(np.asarray(model.coefficients(table.beta)[0]) - table.c_t)) <= 1e-12
    t200 = kinds["thruster"]
    assert isinstance(t200.propeller.model, jp.ScaledModel)
    path = ex.export(t200, "beta-table", tmp_path / "t200.csv", step_deg=10)
    assert "scaled" in path.read_text().splitlines()[0]


def test_bad_input(models, tmp_path):
    m = models["L"]
    with pytest.raises(ValueError, match="step_deg"):
        ex.export_beta_table(m, tmp_path / "a.csv", step_deg=7)
    with pytest.raises(ValueError, match="step_deg"):
        ex.export_beta_table(m, tmp_path / "a.csv", step_deg=float("nan"))
    with pytest.raises(ValueError, match="order"):
        ex.export_fourier(m, tmp_path / "a.csv", order=-1)
    with pytest.raises(ValueError, match="scaling"):
        ex.export_fourier(m, tmp_path / "a.csv", scaling="printed")  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match="format"):
        ex.export(m, "xls", tmp_path / "a.csv")
    with pytest.raises(ValueError, match="suffix"):
        ex.export_beta_table(m, tmp_path / "a.txt")
    with pytest.raises(ValueError, match="j_max"):
        ex.export_open_water(m, tmp_path / "a.csv", j_min=1.0, j_max=0.5)
    with pytest.raises(ValueError, match="needs a model"):
        ex.export(jp.resolve("ka4-70-19a-pd1.4"), "beta-table", tmp_path / "a.csv")
    with pytest.raises(IsADirectoryError):
        ex.export_beta_table(m, tmp_path)
    # 0 and 360 deg are one angle: two rows of it must agree (tests/test_export_peers.py: the agreeing case).
    (tmp_path / "dup.csv").write_text("beta_deg,C_T,C_Q\n0,1,1\n360,1,2\n90,0,0\n")
    with pytest.raises(ValueError, match=r"twice .*as 0 and 360 deg.*C_Q 1\.0 and 2\.0"):
        jp.data.read_beta_table(tmp_path / "dup.csv")
    (tmp_path / "ow.csv").write_text("J,K_T,K_Q,K_T_astern\n0,1,1,1\n0.1,1,1,1\n0.2,1,1,1\n")
    with pytest.raises(ValueError, match="K_Q_astern"):
        jp.data.read_open_water_table(tmp_path / "ow.csv")
    assert not list(tmp_path.glob("a.*"))  # nothing half-written


def test_cli_runner(models, tmp_path, capsys):
    """`jaxprop export` (jaxprop/cli/_export.py) in this process: the file it writes is the library's."""
    from jaxprop.cli import main

    out = tmp_path / "b.csv"
    assert main(["export", "b4-70-pd1.0", "--format", "fourier", "--out", str(out), "--scaling", "published"]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    back = jp.data.read_fourier_csv(out, scaling="published")
    assert np.allclose(np.asarray(back.a_t), np.asarray(models["O"].a_t), rtol=1e-15, atol=0)
    assert main(["export", "paper", "--format", "c", "--out", str(tmp_path / "p.c")]) == 2
    assert "--diameter" in capsys.readouterr().err


def test_the_library_takes_typed_objects_not_names(tmp_path):
    """One rule for names in fit and every export: a name or a path is a TypeError that says to resolve it, and
    nothing is written; the resolved source is accepted."""
    for call in (
        lambda: jp.fit("paper"),
        lambda: ex.export("paper", "beta-table", tmp_path / "a.csv"),
        lambda: ex.export_c("b4-70-pd1.0", tmp_path / "a.c", diameter=0.1),
    ):
        with pytest.raises(TypeError, match=r"jaxprop\.resolve\("):
            call()
    assert list(tmp_path.iterdir()) == []
    assert ex.export(jp.resolve("paper"), "beta-table", tmp_path / "a.csv").exists()


def test_open_water_rows_are_written_at_the_grid_values(tmp_path):
    """The J column holds the grid as a user writes it (issue 33: -0.41, not -0.41000000000000003): every row is
    j_min + k j_step to the last digit printed, read back as text."""
    path = ex.export_open_water(jp.LModel.paper(), tmp_path / "o.csv", j_min=-0.5, j_max=1.0, j_step=0.01)
    rows = [line.split(",")[0] for line in path.read_text().splitlines() if line[:1] in "-0123456789"]
    assert rows == [repr(round(-0.5 + 0.01 * k, 2) + 0.0) for k in range(151)]


def test_one_way_to_read_a_fourier_csv(tmp_path, models):
    """Every reader of a Fourier CSV follows the file's own `# scaling:` line (issue 32: one way to read each file
    kind): read_fourier_csv, read, resolve and read_fourier_table give the model that was written, to rounding of
    the printed digits, and an argument that contradicts the file is refused by each."""
    path = ex.export_fourier(models["O"], tmp_path / "pub.csv", scaling="published")
    beta = np.linspace(-np.pi, np.pi, 73)
    truth = np.asarray(models["O"].coefficients(beta)[0])
    read = [
        jp.data.read_fourier_csv(path),
        jp.data.read(path),
        jp.resolve(str(path)).model(),
        jp.data.read_fourier_table(path).model,
    ]
    for model in read:
        np.testing.assert_allclose(np.asarray(model.coefficients(beta)[0]), truth, atol=1e-12)
    contradicting = (
        lambda: jp.data.read_fourier_csv(path, "plain"),
        lambda: jp.data.read(path, "plain"),
        lambda: jp.resolve(str(path), scaling="plain"),
        lambda: jp.data.read_fourier_table(path, "plain"),
    )
    for call in contradicting:
        with pytest.raises(ValueError, match="contradicts the metadata 'scaling: published'"):
            call()


def _file_rows(path, fmt):
    """The angles (radians) and plain C_T, C_Q a beta or open-water table file holds, parsed by plain Python."""
    if path.suffix == ".json":
        doc = json.loads(path.read_text())
        if fmt == "beta-table":
            return np.deg2rad(doc["beta_deg"]), np.asarray(doc["ct"]), np.asarray(doc["cq"])
        J, k_t, k_q = (np.asarray(doc[k]) for k in ("J", "K_T", "K_Q"))
    else:
        rows = csv_rows(path)
        if fmt == "beta-table":
            return np.deg2rad(rows[:, 0]), rows[:, 1], rows[:, 2]
        J, k_t, k_q = rows[:, 0], rows[:, 1], rows[:, 2]
    scale = (np.pi / 8) * (J**2 + (0.7 * np.pi) ** 2)
    return np.arctan(J / (0.7 * np.pi)), k_t / scale, k_q / scale


@pytest.mark.parametrize("fmt", ["beta-table", "open-water", "fourier"])
@pytest.mark.parametrize("suffix", ["csv", "json"])
def test_every_table_comes_back_as_a_source(models, fmt, suffix, tmp_path):
    """The issue: `jaxprop export paper --format beta-table --out t.json`, then any command on t.json said 'not a
    jaxprop fit result'. Every table jaxprop writes is a SOURCE (`jaxprop.resolve` and `jaxprop.data.resolve`
    alike), told by its format tag and read by the one reader of its kind: a beta or open-water table is its
    TabulatedModel (a model), equal to the file's values at its angles (1e-12), a Fourier table its series; the
    source's P/D is kept in the table and comes back."""
    options = {"beta-table": {"step_deg": 10}, "open-water": {"j_min": -0.4, "j_step": 0.05}, "fourier": {}}[fmt]
    path = ex.export(jp.resolve("paper"), fmt, tmp_path / f"t.{suffix}", **options)
    source = jp.resolve(str(path))
    assert eqx.tree_equal(jp.data.resolve(str(path)).obj, source.obj)  # no fitting layer needed for a table
    assert source.pitch_ratio == 1.4 and source.checksum and source.checksum.startswith("sha256:")
    tag = {"beta-table": jp.data.BETA_TABLE_FORMAT, "open-water": jp.data.OPEN_WATER_FORMAT}.get(fmt)
    if fmt == "fourier":
        assert source.kind == "fourier" and source.findings == ()
        x = np.linspace(-np.pi, np.pi, 73)
        for got, ref in zip(source.model().coefficients(x), models["L"].coefficients(x), strict=True):
            assert np.max(np.abs(np.asarray(got) - np.asarray(ref))) <= 1e-12
        return
    assert source.kind == "model" and isinstance(source.obj, jp.models.TabulatedModel)
    assert source.metadata["format"] == tag and "points" in source.metadata["table"]
    reader = jp.data.read_beta_table if fmt == "beta-table" else jp.data.read_open_water_table
    assert eqx.tree_equal(source.obj, reader(path).model)  # the one reader's model
    beta, c_t, c_q = _file_rows(path, fmt)
    for got, values in zip(source.model().coefficients(beta), (c_t, c_q), strict=True):
        assert np.max(np.abs(np.asarray(got) - values)) <= 1e-12


def test_uncertainty_columns_are_checked(tmp_path):
    # A table's sd_ columns come in pairs, finite and >= 0, of the table's length: else an error that names the file
    # and the column, never a silent NaN band.
    rows = "\n".join(f"{b},{0.1 * k},{0.01 * k},0.01,0.001" for k, b in enumerate(range(0, 360, 90)))
    good = tmp_path / "good.csv"
    good.write_text(f"beta_deg,C_T,C_Q,sd_C_T,sd_C_Q\n{rows}\n")
    table = jp.data.read_beta_table(good)
    assert table.sd_c_t is not None and np.all(table.sd_c_t == 0.01)
    one = tmp_path / "one.csv"
    one.write_text("beta_deg,C_T,C_Q,sd_C_T\n" + "\n".join(r.rsplit(",", 1)[0] for r in rows.splitlines()) + "\n")
    with pytest.raises(ValueError, match=r"one\.csv: the uncertainty needs both columns sd_C_T and sd_C_Q"):
        jp.data.read_beta_table(one)
    negative = tmp_path / "negative.csv"
    negative.write_text(f"beta_deg,C_T,C_Q,sd_C_T,sd_C_Q\n{rows.replace(',0.001', ',-0.001')}\n")
    with pytest.raises(ValueError, match=r"negative\.csv: column 'sd_C_Q' must hold finite standard deviations"):
        jp.data.read_beta_table(negative)
