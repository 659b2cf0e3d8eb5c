"""The `jaxprop` command: output, exit status, and clear errors for bad input."""

import json
from pathlib import Path

import numpy as np
import pytest

import jaxprop as jp
from jaxprop.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_report_prints_paper_numbers(capsys):
    assert main(["report"]) == 0
    out = capsys.readouterr().out
    # The open-water row J = 0.70 of the paper's L-model (docs/derivations.md, "Check numbers": peak eta_0 0.561 at J =
    # 0.70).
    row = next(line for line in out.splitlines() if line.strip().startswith("0.70"))
    _, k_t, kq10, eta = (float(x) for x in row.split())
    assert eta == pytest.approx(0.561, abs=5e-4)
    ref = jp.open_water(jp.LModel.paper(), 0.7)
    assert k_t == pytest.approx(float(ref[0]), abs=5e-5) and kq10 == pytest.approx(10 * float(ref[1]), abs=5e-5)
    # All four quadrants appear, with the right names.
    for name in ("ahead", "crash back", "back", "crash ahead"):
        assert name in out


def test_report_left_handed_signs(capsys):
    # Left-handed: ahead is n < 0; thrust T > 0 there and the shaft power 2 pi n Q > 0.
    assert main(["report", "--handedness", "left"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("-20.0")]
    ahead = next(r for r in rows if r[1] == "0.00")
    assert float(ahead[-3]) > 0 and float(ahead[-1]) > 0 and float(ahead[-2]) < 0


def test_data_list(capsys):
    assert main(["data", "list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in jp.data.names())


def test_data_show_numbers(capsys):
    assert main(["data", "show", "b4-70-pd1.0"]) == 0
    out = capsys.readouterr().out
    # docs/provenance.md, cross-check table: K_T(0) 0.4499, 10 K_Q(0) 0.6607, zero thrust at 25.11 deg, zero torque at
    # 26.62 deg.
    assert "K_T(0) = 0.4499, 10 K_Q(0) = 0.6607" in out
    assert "beta = 25.11 deg" in out and "beta = 26.62 deg" in out


@pytest.mark.parametrize(
    ("example", "words"),
    [
        ("samples_b4-70-pd1.4.csv", "four-quadrant samples"),
        ("open_water_ka4-70-19a-pd1.4.csv", "open-water table"),
        ("thruster_t200_bollard_16V.csv", "thruster data"),
    ],
)
def test_data_show_data_files(capsys, example, words):
    # The data classes live in jaxprop.fitting: `data show` of a data file failed with an AttributeError on
    # `jaxprop.data.Samples` (found by the type checker).
    assert main(["data", "show", str(jp.data.example_path(example))]) == 0
    assert words in capsys.readouterr().out


def test_data_check_exit_status(capsys):
    assert main(["data", "check", "b4-70-pd1.0"]) == 0
    assert main(["data", "check", "b4-100-pd1.0"]) == 1
    captured = capsys.readouterr()
    assert "B_T[29]" in captured.out
    assert "known defect" in captured.err  # the load warning goes to stderr


def test_data_check_published_file(capsys):
    path = str(jp.data.example_path("fourier_b4-70-pd1.0_published.csv"))
    assert main(["data", "check", path, "--scaling", "published"]) == 0
    # Read as plain, the same file has C_Q < 0 in ahead running: the torque-sign check catches the missing scaling.
    assert main(["data", "check", path]) == 1
    assert "torque_sign" in capsys.readouterr().out


def test_errors_are_one_line(capsys, tmp_path):
    assert main(["data", "show", "b4-70-pd1.7"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("jaxprop data: error: unknown source") and "Traceback" not in err
    bad = tmp_path / "bad.csv"
    bad.write_text("k,A_T,B_T,A_Q,B_Q\n0,1,0,oops,0\n")
    assert main(["data", "show", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}, line 2, column 'A_Q': not a number" in err


def test_cli_matches_library(capsys):
    # Every number printed comes from a library call: thrust at (20 rev/s, 1 m/s) of the report's propeller.
    main(["report", "--diameter", "0.2"])
    row = next(line.split() for line in capsys.readouterr().out.splitlines() if line.split()[:2] == ["20.0", "1.00"])
    t = float(jp.Propeller(jp.LModel.paper(), 0.2).thrust(20.0, 1.0))
    assert float(row[4]) == pytest.approx(t, abs=5e-4)
    assert np.isfinite(t)


def test_version(capsys):
    assert main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"jaxprop {jp.__version__}"


def test_harmonic_result_file_everywhere(tmp_path, capsys):
    # A fitted harmonic model from the atlas goes through check and grid like any model: passive by construction
    # (check says yes), exit 1 with --require-origin-c2 because, like every unsmoothed model, it is not C^2 at the
    # origin (reported, not required by default); the grid's thrust equals the library's Propeller at the same
    # points (1e-12 relative).
    path = str(Path(__file__).resolve().parents[1] / "fits" / "results" / "harmonic-4" / "b4-70-pd1.4.json")
    assert main(["check", path, "--points", "11", "--require-origin-c2"]) == 1
    out = capsys.readouterr().out
    assert "passive (c_D >= 0)" in out and "C^2 at the origin" in out
    assert next(line for line in out.splitlines() if "passive (c_D >= 0)" in line).split()[4] == "yes"
    grid = tmp_path / "g.npz"
    assert main(["grid", path, "--n", "-10", "10", "5", "--va", "-1", "1", "3", "--out", str(grid)]) == 0
    with np.load(grid) as f:
        n, v, thrust = f["n"], f["v_a"], f["thrust"]
    prop = jp.Propeller(jp.load_fit(path), 0.1)
    assert np.allclose(thrust, np.asarray(prop.thrust(n, v)), rtol=1e-12, atol=0)


def test_grid_devices_option(tmp_path):
    # `jaxprop grid --devices all` (here one device) writes the same numbers as the plain run, bit for bit.
    files = [tmp_path / "plain.npz", tmp_path / "mesh.npz"]
    common = ["grid", "paper", "--n", "-10", "10", "7", "--va", "-1", "1", "5", "--derivatives", "1"]
    assert main([*common, "--out", str(files[0])]) == 0
    assert main([*common, "--devices", "all", "--out", str(files[1])]) == 0
    with np.load(files[0]) as a, np.load(files[1]) as b:
        assert a.files == b.files and all(np.array_equal(a[k], b[k]) for k in a.files)


def in_two_processes(argv: list[str]) -> list[str]:
    """`jaxprop ARGV` run by two processes joined by --coordinator on 127.0.0.1, bounded in time (both are killed if
    either hangs); each must exit 0. Returns their standard outputs, by process index."""
    import os
    import socket
    import subprocess
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    code = "import sys; from jaxprop.cli import main; sys.exit(main(sys.argv[1:]))"
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "JAXPROP_CACHE_DIR": ""}
    group = ["--coordinator", f"127.0.0.1:{port}", "--num-processes", "2", "--process-id"]
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", code, *argv, *group, str(i)],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
        )
        for i in range(2)
    ]
    try:
        outs = [p.communicate(timeout=180) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    assert [p.returncode for p in procs] == [0, 0], [err[-2000:] for _, err in outs]
    return [out for out, _ in outs]


def test_grid_in_two_processes(tmp_path):
    # `jaxprop grid ... --out part-{process}.npz` in two processes: each writes its own block of the grid (no
    # communication); put together, the parts hold what one process writes, to 1e-12 of each array's largest
    # magnitude.
    common = ["grid", "paper", "--n", "-10", "10", "21", "--va", "-1", "1", "11", "--derivatives", "1"]
    in_two_processes([*common, "--out", str(tmp_path / "part-{process}.npz")])
    assert main([*common, "--out", str(tmp_path / "whole.npz")]) == 0
    parts = [np.load(tmp_path / f"part-{i}.npz") for i in range(2)]
    assert (int(parts[0]["start"]), int(parts[0]["stop"]), int(parts[1]["stop"])) == (0, int(parts[1]["start"]), 231)
    with np.load(tmp_path / "whole.npz") as whole:
        for key in ("thrust", "torque", "grad_thrust", "grad_torque"):
            want = whole[key].reshape(231, *whole[key].shape[2:])
            got = np.concatenate([p[key] for p in parts])
            assert np.max(np.abs(got - want)) <= 1e-12 * np.max(np.abs(want)), key
    for p in parts:
        p.close()


def test_batch_in_two_processes(tmp_path):
    # `jaxprop batch` in two processes: each solves its block of the sources; process 0 alone prints the table and
    # writes the results, whose parameters equal the library's single fits to 1e-8 relative.
    names = ["b4-70-pd1.4", "b4-55-pd1.0"]
    outs = in_two_processes(["batch", *names, "--out-dir", str(tmp_path)])
    assert "2 of 2 fits succeeded" in outs[0] and "over 2 device(s)" in outs[0]
    assert "fits succeeded" not in outs[1] and "wrote" not in outs[1]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b4-55-pd1.0.json", "b4-70-pd1.4.json"]
    for name in names:
        single, model = jp.fit(jp.resolve(name)), jp.load_fit(tmp_path / f"{name}.json")
        for key in ("cl_max", "cd_min", "cd_max", "o_l", "o_d"):
            assert float(getattr(model, key)) == pytest.approx(single.params[key], rel=1e-8, abs=1e-12), (name, key)


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--coordinator", "127.0.0.1:1234"], "--coordinator, --num-processes and --process-id go together"),
        (["--coordinator", "localhost", "--num-processes", "2", "--process-id", "0"], "must be HOST:PORT"),
        (["--coordinator", "h:99999", "--num-processes", "2", "--process-id", "0"], "a port from 1 to 65535"),
        (["--coordinator", "h:1234", "--num-processes", "0", "--process-id", "0"], "--num-processes must be from 1"),
        (["--coordinator", "h:1234", "--num-processes", "2", "--process-id", "2"], "--process-id must be from 0 to 1"),
    ],
)
def test_process_flags_are_checked_first(tmp_path, capsys, flags, words):
    # Bad group flags: exit 2 with one line naming the flag, before JAX joins anything or a file is written.
    assert main(["grid", "paper", "--out", str(tmp_path / "g.npz"), *flags]) == 2
    err = capsys.readouterr().err
    assert err.startswith("jaxprop grid: error:") and words in err
    assert main(["batch", "paper", *flags]) == 2
    assert words in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


# jaxprop batch -------------------------------------------------------------------------------------------------------


def test_batch_writes_what_single_fits_give(tmp_path, capsys):
    # Two sources in one batched solve (on a one-device mesh): each written result's parameters equal the library's
    # single fit to 1e-8 relative (the LM tolerance is 1e-10; the batch sees roundings differently), the printed
    # window rms C_T equals the result's to the 4 printed digits, and the file loads as a model.
    names = ["b4-70-pd1.4", "b4-100-pd1.0:corrected"]
    assert main(["batch", *names, "--out-dir", str(tmp_path), "--devices", "local"]) == 0
    out = capsys.readouterr().out
    assert "2 of 2 fits succeeded" in out and "over 1 device(s)" in out
    for name, file in zip(names, ["b4-70-pd1.4.json", "b4-100-pd1.0-corrected.json"], strict=True):
        single = jp.fit(jp.resolve(name))
        model = jp.load_fit(tmp_path / file)
        for key in ("cl_max", "cd_min", "cd_max", "o_l", "o_d"):
            assert float(getattr(model, key)) == pytest.approx(single.params[key], rel=1e-8, abs=1e-12), (name, key)
        row = next(line.split() for line in out.splitlines() if line.split()[:1] == [name])
        assert row[1] == "ok" and float(row[2]) == pytest.approx(single.metrics.rms_ct, abs=5e-5)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b4-100-pd1.0-corrected.json", "b4-70-pd1.4.json"]


def test_batch_failed_fits_exit_1_and_are_not_written(tmp_path, capsys):
    # c_Dmax held at 0.05 (a tenth of the fitted value): the fit cannot follow the data, the quality gate fails it,
    # the exit status is 1 and nothing is written.
    assert main(["batch", "b4-70-pd1.0", "--fix", "cd_max=0.05", "--out-dir", str(tmp_path)]) == 1
    out = capsys.readouterr().out
    assert "FAILED" in out and "poor fit" in out and "0 of 1 fits succeeded" in out
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["b4-70-pd1.0", "b4-70-pd1.0"], "is given twice"),
        (["b4-70-pd1.0", "x/b4-70-pd1.0.json"], "both give b4-70-pd1.0.json"),
        (["b4-70-pd1.0", "--out-dir", "no/such/folder"], "--out-dir no/such/folder: not an existing folder"),
        (["b4-70-pd1.7"], "unknown source"),
        (["b4-70-pd1.0", "--beta-range", "50", "0"], "--beta-range needs LO < HI"),
    ],
)
def test_batch_bad_input(tmp_path, capsys, argv, words):
    # Bad input: exit 2, one line naming the argument, before anything is fitted or written.
    assert main(["batch", *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("jaxprop batch: error:") and words in err and "Traceback" not in err


def test_the_main_job_runs_twice_and_writes_its_result_and_figure(tmp_path, capsys):
    """scripts/main.sh's own `jaxprop fit` line (its paths moved into a temporary folder), run twice: both runs exit
    0, the second replaces the main job's own two outputs, and the report names the four-quadrant bar the README
    explains."""
    import shlex

    line = next(x for x in (ROOT / "scripts" / "main.sh").read_text().splitlines() if "/jaxprop fit " in x)
    argv = [a.replace("out/", f"{tmp_path}/") for a in shlex.split(line)[1:]]
    assert argv[:2] == ["fit", "b4-70-pd1.4"] and "--force" in argv
    for _ in range(2):
        assert main(argv) == 0
        assert "four-quadrant bar" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b4-70-pd1.4-fit.png", "b4-70-pd1.4.json"]


def test_an_unwritable_cache_folder_means_no_cache_and_no_warnings(tmp_path):
    """A home that cannot hold the cache (here a regular file where the folder would be): the command runs without
    the persistent cache, exit 0, and prints nothing on stderr (JAX warned on every compilation, ~100 lines)."""
    import os
    import subprocess
    import sys

    home = tmp_path / "home"
    home.write_text("not a folder")
    env = {k: v for k, v in os.environ.items() if k not in ("JAXPROP_CACHE_DIR", "JAX_COMPILATION_CACHE_DIR")}
    env["HOME"] = str(home)
    run = subprocess.run(
        [str(Path(sys.executable).with_name("jaxprop")), "report"],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
        check=False,
    )
    assert run.returncode == 0 and run.stderr == "" and "L-model" in run.stdout


def test_jaxprops_own_beta_tables_are_sources_of_every_command(tmp_path, capsys):
    """The issue: `jaxprop export paper --format beta-table --out t.json`, then any command on t.json said 'not a
    jaxprop fit result'. Both forms now come back through the one reader (jaxprop.data.read_beta_table) as the
    table's TabulatedModel: its C_T and C_Q equal the file's at the table's angles (1e-12); check, fit (the P/D
    1.4 the table kept from `paper`), plot, grid, export and data show take it."""
    tables = {}
    for suffix in ("json", "csv"):
        tables[suffix] = tmp_path / f"t.{suffix}"
        assert main(["export", "paper", "--format", "beta-table", "--out", str(tables[suffix]), "--step", "5"]) == 0
    doc = json.loads(tables["json"].read_text())
    rows = [line.split(",") for line in tables["csv"].read_text().splitlines() if line[:1].isdigit()]
    values = {
        "json": (np.deg2rad(doc["beta_deg"]), np.asarray(doc["ct"]), np.asarray(doc["cq"])),
        "csv": tuple(np.deg2rad(c) if i == 0 else c for i, c in enumerate(np.asarray(rows, dtype=float).T)),
    }
    for suffix, (beta, c_t, c_q) in values.items():
        model = jp.resolve(str(tables[suffix])).model()
        assert isinstance(model, jp.models.TabulatedModel)
        for got, want in zip(model.coefficients(beta), (c_t, c_q), strict=True):
            assert np.max(np.abs(np.asarray(got) - want)) <= 1e-12
    capsys.readouterr()
    # check: the table is read and judged; its linear reading is C^0, not C^1 (exit 1 by that verdict alone).
    assert main(["check", str(tables["json"]), "--points", "11"]) == 1
    out = capsys.readouterr().out
    assert "(TabulatedModel)" in out and "required checks that say no: c1, c2_except_origin" in out
    fit = tmp_path / "fit.json"
    assert main(["fit", str(tables["csv"]), "--out", str(fit)]) == 0
    fitted = jp.load_fit(fit)
    assert isinstance(fitted, jp.LModel)
    assert fitted.pitch_angle == pytest.approx(float(jp.pitch_angle_from_ratio(1.4)), abs=0.2)
    assert main(["plot", str(tables["json"]), "--out", str(tmp_path / "figs")]) == 0
    # Figs. 2-6 of the model alone; no Fig. 4 (lift and drag at the pitch angle): a table has no pitch angle.
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == [f"fig{k}.png" for k in (2, 3, 5, 6)]
    grid = tmp_path / "g.npz"
    assert main(["grid", str(tables["csv"]), "--n", "-10", "10", "5", "--va", "-1", "1", "3", "--out", str(grid)]) == 0
    with np.load(grid) as f:
        n, v, thrust = f["n"], f["v_a"], f["thrust"]
    prop = jp.Propeller(jp.resolve(str(tables["csv"])).model(), 0.1)
    assert np.allclose(thrust, np.asarray(prop.thrust(n, v)), rtol=1e-12, atol=0)
    assert main(["export", str(tables["json"]), "--format", "fourier", "--out", str(tmp_path / "f.csv")]) == 0
    assert main(["data", "show", str(tables["json"])]) == 0
    out = capsys.readouterr().out
    assert "tabulated model (72 points, linear in beta)" in out and "pitch_ratio: 1.4" in out
    assert "table: 72 points every 5 deg; linear interpolation (default)" in out
