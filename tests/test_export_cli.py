"""`jaxprop export` (issue 24, item 3): no thruster invented, the propeller flags meaning the same in every format,
and every exported table read back through the library's readers."""

import json
import re

import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop import export as ex
from jaxprop.cli import main
from jaxprop.export import check_finite_tree


def run(capsys, *argv):
    """`(exit status, stderr)` of `jaxprop export ...`."""
    status = main(["export", *argv])
    return status, capsys.readouterr().err


@pytest.mark.parametrize(
    ("fmt", "flags"),
    [("fmu", ["--thruster"]), ("thrust-map", ["--thruster", "--diameter"]), ("c", ["--diameter", "--thruster"])],
)
def test_no_thruster_is_invented(capsys, tmp_path, fmt, flags):
    out = tmp_path / ("x.fmu" if fmt == "fmu" else "x.c" if fmt == "c" else "x.json")
    status, err = run(capsys, "paper", "--format", fmt, "--out", str(out))
    assert status == 2 and len(err.strip().splitlines()) == 1
    assert all(flag in err for flag in flags)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("fmt", ["beta-table", "open-water", "fourier"])
@pytest.mark.parametrize(
    "flag", [["--diameter", "0.1"], ["--rho", "1025"], ["--handedness", "left"], ["--thruster", "t200"]]
)
def test_dimensionless_formats_refuse_propeller_flags(capsys, tmp_path, fmt, flag):
    status, err = run(capsys, "paper", "--format", fmt, "--out", str(tmp_path / "t.csv"), *flag)
    assert status == 2 and f"{flag[0]}: the {fmt} format is dimensionless" in err
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("fmt", ["c", "fmu", "thrust-map"])
def test_diameter_and_thruster_exclude_each_other(capsys, tmp_path, fmt):
    out = tmp_path / ("x.fmu" if fmt == "fmu" else "x.c" if fmt == "c" else "x.json")
    status, err = run(capsys, "paper", "--format", fmt, "--out", str(out), "--thruster", "t200", "--diameter", "0.1")
    assert status == 2 and "--diameter: --thruster t200 sets the diameter (0.076 m)" in err


def c_defines(header: str) -> dict[str, float]:
    return {m[1]: float(m[2]) for m in re.finditer(r"#define \w+?_(DIAMETER|RHO) \(?([-0-9.e+]+)\)?", header)}


def test_the_same_flags_mean_the_same(capsys, tmp_path):
    """--rho and --handedness with --thruster t200 mean in C what they mean in the thrust map (and the T200's
    diameter is what --diameter 0.076 gives): the C header and the map's metadata agree."""
    argv = ["paper", "--format", "c", "--rho", "1025", "--handedness", "left"]
    assert main(["export", *argv, "--out", str(tmp_path / "a.c"), "--thruster", "t200"]) == 0
    assert main(["export", *argv, "--out", str(tmp_path / "b.c"), "--diameter", "0.076"]) == 0
    capsys.readouterr()
    a, b = (c_defines((tmp_path / f"{k}.h").read_text()) for k in "ab")
    assert a == b == {"DIAMETER": 0.076, "RHO": 1025.0}
    assert "left-handed" in (tmp_path / "a.c").read_text() and "left-handed" in (tmp_path / "b.c").read_text()
    out = tmp_path / "m.json"
    grid = ["--thrust-count", "3", "--v-a-count", "2", "--thrust-min", "-5", "--thrust-max", "5"]
    argv = ["paper", "--format", "thrust-map", "--out", str(out), "--thruster", "t200", "--rho", "1025"]
    assert main(["export", *argv, "--handedness", "left", *grid]) == 0
    tm = ex.read_thrust_map(out)
    assert tm.metadata["propeller"] == {"diameter_m": 0.076, "rho_kg_m3": 1025.0, "handedness": "left"}
    assert set(tm.tables) == {"shaft_speed", "voltage", "current"}
    # Left-handed: ahead thrust (T > 0) at v_a = 0 needs anticlockwise rotation, n < 0 (docs/conventions.md).
    assert tm.tables["shaft_speed"][-1, 0] < 0 < tm.tables["shaft_speed"][0, 0]


@pytest.mark.parametrize("suffix", ["csv", "json"])
def test_every_table_reads_back(capsys, tmp_path, models, suffix):
    """Each dimensionless table through its reader: the model's values at the table points (1e-12); the CSV
    forms also through the data-file readers (samples, open-water table, Fourier model; as SOURCEs they are the
    table's model, tests/test_export_tables.py)."""
    model = models["L"]
    paths = {}
    for fmt, extra in (("beta-table", ["--step", "10"]), ("open-water", ["--j-step", "0.05"]), ("fourier", [])):
        paths[fmt] = tmp_path / f"{fmt}.{suffix}"
        assert main(["export", "paper", "--format", fmt, "--out", str(paths[fmt]), *extra]) == 0
    capsys.readouterr()
    beta = jp.data.read_beta_table(paths["beta-table"])
    assert beta.beta is not None
    assert beta.beta.size == 36
    for got, ref in zip(beta.model.coefficients(beta.beta), model.coefficients(beta.beta), strict=True):
        assert np.max(np.abs(np.asarray(got) - np.asarray(ref))) <= 1e-12
    ow = jp.data.read_open_water_table(paths["open-water"])
    assert ow.beta is not None
    for got, ref in zip(ow.model.coefficients(ow.beta), model.coefficients(ow.beta), strict=True):
        assert np.max(np.abs(np.asarray(got) - np.asarray(ref))) <= 1e-12
    fourier = jp.data.read_fourier_table(paths["fourier"])
    x = np.linspace(-np.pi, np.pi, 73)
    for got, ref in zip(fourier.model.coefficients(x), model.coefficients(x), strict=True):
        assert np.max(np.abs(np.asarray(got) - np.asarray(ref))) <= 1e-12
    if suffix == "csv":
        samples = jp.data.read(paths["beta-table"])
        assert beta.c_t is not None
        assert np.array_equal(samples.c_t, beta.c_t)
        # The exported open-water table reads as an open-water data file (its eta_0 and astern columns accepted).
        table = jp.data.read(paths["open-water"])
        J = np.asarray(table.J)
        k_t = np.asarray(jp.open_water(model, J)[0])
        assert np.max(np.abs(np.asarray(table.k_t) - k_t)) <= 1e-12
        series = jp.resolve(str(paths["fourier"])).model()
        assert np.max(np.abs(np.asarray(series.coefficients(x)[0]) - np.asarray(model.coefficients(x)[0]))) <= 1e-12
    else:
        doc = json.loads(paths["beta-table"].read_text())
        assert (doc["beta_deg"][0], doc["beta_deg"][-1]) == (-180.0, 180.0)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--format", "beta-table", "--out", "t.csv", "--step", "1e-6"], "step_deg must be >= 0.01 deg"),
        (["--format", "fourier", "--out", "f.csv", "--order", "1024"], "order must be at most 200"),
        (["--format", "c", "--out", "p.c", "--diameter", "1e308"], "diameter must be from 0.005 to 20 m"),
        (["--format", "c", "--out", "p.c", "--diameter", "1e-300"], "diameter must be from 0.005 to 20 m"),
        (["--format", "c", "--out", "p.c", "--diameter", "0.1", "--rho", "1e308"], "rho must be from 500 to 2000"),
        (
            [
                "--format",
                "thrust-map",
                "--out",
                "m.csv",
                "--diameter",
                "1e-300",
                "--thrust-min",
                "-1",
                "--thrust-max",
                "1",
            ],
            "diameter must be from 0.005 to 20 m",
        ),
        (
            ["--format", "fmu", "--out", "t.fmu", "--thruster", "t200", "--max-step", "1e-300"],
            "max_step must be from 1e-06 to 1 s",
        ),
        (
            ["--format", "fmu", "--out", "t.fmu", "--thruster", "t200", "--max-step", "1e-12"],
            "max_step must be from 1e-06 to 1 s",
        ),
    ],
)
def test_bounded_work_and_range(capsys, tmp_path, monkeypatch, argv, words):
    """Inputs that made the exports take gigabytes, write files their own readers refuse, overflow or hang: one
    line, exit 2, nothing written."""
    monkeypatch.chdir(tmp_path)
    status, err = run(capsys, "paper", *argv)
    assert status == 2 and len(err.strip().splitlines()) == 1 and words in err
    assert "Traceback" not in err and not list(tmp_path.iterdir())


class NanAhead(jp.CoefficientModel):
    """A broken model: NaN within 2.6 deg of beta = 0, finite elsewhere."""

    def coefficients_cs(self, cos_b, sin_b):
        cos_b, sin_b = jnp.asarray(cos_b), jnp.asarray(sin_b)
        c_t = jnp.where(cos_b > 0.999, jnp.nan, 0.2 * cos_b)
        return c_t, 0.03 * cos_b + 0.01 * sin_b


@pytest.mark.parametrize(
    ("fmt", "suffix"),
    [("beta-table", "csv"), ("beta-table", "json"), ("open-water", "csv"), ("open-water", "json"), ("fourier", "csv")],
)
def test_no_nan_is_written(tmp_path, fmt, suffix):
    with pytest.raises(ValueError, match="non-finite value") as info:
        ex.export(NanAhead(), fmt, tmp_path / f"t.{suffix}", **({"j_max": 1.0} if fmt == "open-water" else {}))
    assert "nothing was written" in str(info.value)
    assert not list(tmp_path.iterdir())


def test_finite_check_names_the_key():
    with pytest.raises(ValueError, match=r"^metadata\.interpolation_error\.linear\.ct: the model gives"):
        check_finite_tree("metadata", {"interpolation_error": {"linear": {"ct": float("nan"), "cq": 0.0}}})
    check_finite_tree("metadata", {"a": [1.0, 2], "b": "text", "c": np.zeros(3)})  # finite: no error
