"""Hostile inputs (issue 24, item 7), table-driven: input -> exit code -> the words of the one-line message -> no
output file. Each class of input is tried on every command that takes it: zero weights, extreme finite settings,
huge integers, duplicate keys, unbounded echoes, oversized work, existing outputs, several processes, closed stdout.
"""

import json
import os
import socket
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import jaxprop as jp
from jaxprop.cli import MAX_MESSAGE, main

L_PARAMS = {"cl_max": 0.5, "cd_min": 0.03, "cd_max": 1.0, "o_l": -0.03, "o_d": 0.03, "pitch_angle": 0.42}
HUGE = "1" + "0" * 400  # a 401-digit integer, valid JSON


def _result(**params) -> str:
    return json.dumps({"format": "jaxprop-fit-1", "model": "L", "success": True, "params": {**L_PARAMS, **params}})


def _fourier(harmonics: int) -> str:
    rows = "".join(
        f"{k},{0.1 / (k + 1)},{0.05 / (k + 1)},{-0.01 / (k + 1)},{0.005 / (k + 1)}\n" for k in range(harmonics + 1)
    )
    return "# pitch_ratio: 1.0\nk,A_T,B_T,A_Q,B_Q\n" + rows


def _samples(count: int) -> str:
    beta = np.linspace(0.0, 50.0, count)
    rows = "\n".join(f"{b:.6f},{0.5 - 0.01 * b:.6f},{0.07 - 0.001 * b:.6f}" for b in beta)
    return "# pitch_ratio: 1.0\nbeta_deg,C_T,C_Q\n" + rows + "\n"


FIVE_FIX = ["--fix", "cl_max=0.5", "--fix", "cd_min=0.02", "--fix", "cd_max=1", "--fix", "o_l=0", "--fix", "o_d=1"]
GRID = ["grid", "paper", "--out", "{tmp}/g.npz"]
SAMPLES = "{tmp}/s.csv"

# (argv with {tmp}, files to create {name: text}, exit code, words of the message)
CASES = [
    # A fit with every residual weight 0 is refused, not a "success".
    (
        ["fit", "b4-70-pd1.4", "--quadrant-weights", "0", "0", "0", "0", "--out", "{tmp}/x.json"],
        {},
        2,
        "every residual weight is 0",
    ),
    (["fit", "b4-70-pd1.4", "--window", "0", "50", "0", "--out", "{tmp}/x.json"], {}, 2, "every residual weight is 0"),
    (["fit", "b4-70-pd1.4", "--thrust-weight", "0", "--torque-weight", "0"], {}, 2, "every residual weight is 0"),
    (["fit", SAMPLES, "--window", "0", "50", "0"], {"s.csv": _samples(51)}, 2, "no data point lies in the beta window"),
    (["batch", "b4-70-pd1.4", "--quadrant-weights", "0", "0", "0", "0"], {}, 2, "every residual weight is 0"),
    (["fit", "b4-70-pd1.4", *FIVE_FIX], {}, 2, "every parameter of the L-model is fixed"),
    # Extreme but finite settings: a stated range, never a verdict decided by float64's range.
    (["check", "paper", "--diameter", "1e-300"], {}, 2, "diameter must be from 0.001 to 100 m, got 1e-300"),
    (["check", "paper", "--diameter", "1e-10"], {}, 2, "diameter must be from 0.001 to 100 m"),
    (["check", "paper", "--n-max", "1e308"], {}, 2, "n_max must be from 0.001 to 1000 rev/s"),
    (["check", "paper", "--n-max", "1e5"], {}, 2, "n_max must be from 0.001 to 1000 rev/s"),
    (["check", "paper", "--v-max", "1e308"], {}, 2, "v_max must be from 0.001 to 100 m/s"),
    (["check", "paper", "--smooth", "1e308"], {}, 2, "origin_radius must be from 0 to 100 m/s"),
    (["check", "paper", "--smooth", "5"], {}, 2, "origin_radius must be <= v_max = 2 m/s"),
    (
        ["check", "paper", "--diameter", "0.001", "--n-max", "1000", "--v-max", "0.001"],
        {},
        2,
        "0.7 pi n_max D / v_max = 2.2e+03",
    ),
    (["check", "paper", "--rho", "1e308"], {}, 2, "rho must be from 0.5 to 5000 kg/m^3"),
    ([*GRID, "--diameter", "1e308"], {}, 2, "--diameter must be from 0.001 to 100 m"),
    ([*GRID, "--n", "0", "1e200", "3"], {}, 2, "--n must be from -1000 to 1000 rev/s, got 1e+200"),
    ([*GRID, "--va", "0", "1e300", "3"], {}, 2, "--va must be from -100 to 100 m/s"),
    ([*GRID, "--smooth", "1e308"], {}, 2, "--smooth must be from 0 to 100 m/s"),
    (["report", "--diameter", "1e308"], {}, 2, "--diameter must be from 0.001 to 100 m"),
    (["plot", "paper", "--diameter", "1e308", "--out", "{tmp}/f"], {}, 2, "--diameter must be from 0.001 to 100 m"),
    (["plot", "paper", "--n-max", "1e308", "--out", "{tmp}/f"], {}, 2, "--n-max must be from 0.001 to 1000 rev/s"),
    (
        ["fit", "b4-70-pd1.4", "--bollard-speed", "50", "--bollard-thrust", "1e308", "--diameter", "0.1"],
        {},
        2,
        "--bollard-thrust must be from 1e-06 to 1e+07 N",
    ),
    (
        ["fit", "b4-70-pd1.4", "--bollard-speed", "1e308", "--bollard-thrust", "50", "--diameter", "0.1"],
        {},
        2,
        "--bollard-speed must be from 0.001 to 1000 rev/s",
    ),
    # Result files: a parameter at 1e308, a 401-digit integer, a duplicated key, on every command that reads one.
    (["check", "{tmp}/r.json"], {"r.json": _result(o_l=1e308)}, 2, "'params.o_l' must be a finite number of magnitude"),
    ([*GRID[:1], "{tmp}/r.json", *GRID[2:]], {"r.json": _result(o_l=1e308)}, 2, "'params.o_l' must be a finite"),
    (
        ["check", "{tmp}/r.json"],
        {"r.json": _result(cl_max=0).replace('"cl_max": 0', f'"cl_max": {HUGE}')},
        2,
        "'params.cl_max' must be a finite number of magnitude <= 1e+06, got 1000",
    ),
    (
        ["plot", "b4-70-pd1.4", "--fit", "{tmp}/r.json", "--out", "{tmp}/f"],
        {"r.json": _result().replace('"success": true', '"success": false, "success": true')},
        2,
        "the key 'success' appears twice",
    ),
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": '{"samples": 101, "samples": 5}'},
        2,
        "the key 'samples' appears twice",
    ),
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": f'{{"max_steps": {HUGE}}}'},
        2,
        "max_steps must be a whole number",
    ),
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": f'{{"thrust_weight": {HUGE}}}'},
        2,
        "thrust_weight must be a finite number, got an integer of 1329 bits",
    ),
    # A 401-digit integer in a data file: one line naming the file, line and column, cut to MAX_MESSAGE.
    (
        ["fit", SAMPLES],
        {"s.csv": _samples(3).replace("\n0.000000,", f"\n0.000000,{HUGE}", 1)},
        2,
        "s.csv, line 3, column 'C_T': value must be finite",
    ),
    (
        ["check", "{tmp}/f.csv"],
        {"f.csv": _fourier(3).replace("\n0,", f"\n0,{HUGE}", 1)},
        2,
        "f.csv, line 3, column 'A_T': value must be finite",
    ),
    # Config anchors and windows obey the flags' +-720 deg.
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": '{"anchors": [[1e308, 1]]}'},
        2,
        "anchor beta must be <= 12.5664",
    ),
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": '{"windows": [[-1e300, 0, 1]]}'},
        2,
        "window lo must be >= -12.5664",
    ),
    # Work bounded by what the machine can do.
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": json.dumps({"windows": [[0.0, 0.5, 1.0]] * 200, "samples": 100_000})},
        2,
        "ask for 20,000,000 residual points, more than 200,000",
    ),
    (["fit", SAMPLES], {"s.csv": _samples(250_000)}, 2, "250,000 residual points in the window(s), more than 200,000"),
    (["check", "{tmp}/k200.csv"], {"k200.csv": _fourier(200)}, 2, "a Fourier series of 200 harmonics"),
    # Several processes: full-width digits in the port.
    (
        [*GRID, "--coordinator", "127.0.0.1:\uff11\uff12\uff13\uff14", "--num-processes", "2", "--process-id", "0"],
        {},
        2,
        "--coordinator must be HOST:PORT (ASCII)",
    ),
    # Flags that mean nothing alone, numbers that are not plain ASCII decimals, designs outside the regression (issue
    # 33): refused by the flag's name, whichever view of the design is asked for.
    (["fit", "b4-70-pd1.4", "--blades", "4", "--area-ratio", "0.7"], {}, 2, "--blades: the design is the prior's"),
    (["fit", "b4-70-pd1.4", "--prior", "wageningen", "--blades", "4.5"], {}, 2, "expected a whole number"),
    (["fit", "b4-70-pd1.4", "--pitch-ratio", "\uff11.0"], {}, 2, "expected a number in ASCII decimals"),
    (
        ["bseries", "B9-70", "--pitch-ratio", "1", "--four-quadrant", "--out", "{tmp}/o.csv"],
        {},
        2,
        "propeller B9-70: outside the B-series regression's design range (blades = 9.0",
    ),
    (["bseries", "B4-70", "--pitch-ratio", "1e300", "--four-quadrant"], {}, 2, "--pitch-ratio: outside the B-series"),
    (
        ["fit", "{tmp}/t.csv"],
        {"t.csv": "J,K_T,10K_Q\n0,0.4,0.5\n0.5,0.2,0.3\n"},
        2,
        "a column of 10 K_Q must be divided by 10 and headed 'K_Q'",
    ),
    (["fit", "b4-70-pd1.4", "--max-steps", "0"], {}, 2, "max_steps must be"),
    (["fit", "no-such-source"], {}, 2, "a fit result .json or a data .csv (docs/data-formats.md, 'Sources')"),
    # Every output path is checked before any work: an unwritable figure folder writes no result either.
    (
        ["fit", "b4-70-pd1.4", "--out", "{tmp}/r.json", "--plot", "{tmp}/afile/fig.png"],
        {"afile": "x"},
        2,
        "not a writable folder",
    ),
]


@pytest.mark.parametrize(("argv", "files", "code", "words"), CASES, ids=[" ".join(c[0][:4])[:60] for c in CASES])
def test_hostile_input_gives_one_line_and_no_output(tmp_path, capsys, argv, files, code, words):
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == code
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and "Warning" not in err
    assert len(err.strip().splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written, nothing left


def test_error_lines_never_echo_unbounded_input(tmp_path, capsys):
    # A 100,000-character --fix value: the line names the flag and is cut to MAX_MESSAGE characters.
    assert main(["fit", "b4-70-pd1.4", "--fix", "cd_min=" + "x" * 100_000]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("jaxprop fit: error: --fix expects NAME=VALUE") and "(100,0" in err
    assert len(err) <= MAX_MESSAGE + len("jaxprop fit: error: ")


@pytest.mark.parametrize(
    ("argv", "name"),
    [
        (["check", "paper", "--json", "{out}"], "c.json"),
        (["grid", "paper", "--n", "-1", "1", "3", "--va", "-1", "1", "3", "--out", "{out}"], "g.csv"),
        (["fit", "b4-70-pd1.4", "--out", "{out}"], "r.json"),
        (["plot", "paper", "--out", "{tmp}"], "fig2.png"),
        (["export", "paper", "--format", "beta-table", "--out", "{out}"], "t.csv"),
        (["export", "paper", "--format", "c", "--diameter", "0.1", "--out", "{tmp}/k.c"], "k.h"),
    ],
)
def test_an_existing_output_is_refused_without_force(tmp_path, capsys, argv, name):
    out = tmp_path / name
    out.write_text("old")
    out.chmod(0o600)
    args = [a.replace("{out}", str(out)).replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(args) == 2
    assert f"{out}: exists; give --force to replace it" in capsys.readouterr().err
    assert out.read_text() == "old"
    if name == "g.csv":  # the cheapest writer: with --force it replaces the file and keeps its mode 0600
        assert main([*args, "--force"]) == 0
        assert out.read_text().startswith("n,v_a,thrust,torque")
        assert stat.S_IMODE(out.stat().st_mode) == 0o600


def test_library_refuses_zero_weights_and_bad_samples_and_accepts_numpy_scalars():
    with pytest.raises(ValueError, match="every residual weight is 0"):
        jp.fit(jp.resolve("b4-70-pd1.4"), quadrant_weights=(0.0, 0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"Samples: beta, c_t and c_q must have one length"):
        jp.data.Samples(np.zeros(5), np.zeros(4), None)
    with pytest.raises(ValueError, match="Samples: c_t must be real numbers"):
        jp.data.Samples(np.zeros(3), np.zeros(3) + 1j, None)
    config = jp.fitting.FitConfig(thrust_weight=np.float32(0.3))  # pyright: ignore[reportArgumentType]
    assert config.thrust_weight == pytest.approx(0.3, abs=1e-7)  # float32's rounding of 0.3
    with pytest.raises(ValueError, match="thrust_weight must be a finite number"):
        jp.fitting.FitConfig(thrust_weight=0.3 + 0j)  # pyright: ignore[reportArgumentType]


def _cli(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from jaxprop.cli import main; sys.exit(main())", *args]


def test_closed_stdout_changes_neither_the_output_nor_the_exit_code(tmp_path):
    env = dict(os.environ, JAXPROP_CACHE_DIR=str(tmp_path / "cache"))
    # `check paper --require-origin-c2 | true`: the verdict (1), not 0.
    proc = subprocess.Popen(
        _cli("check", "paper", "--require-origin-c2"), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env
    )
    assert proc.stdout is not None
    proc.stdout.close()
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 1 and err == b""
    # `data list >&-`: exit 0, no AttributeError traceback.
    done = subprocess.run(
        ["sh", "-c", 'exec "$0" "$@" >&-', *_cli("data", "list")], stderr=subprocess.PIPE, env=env, timeout=300
    )
    assert done.returncode == 0 and done.stderr == b""
    # `fit ... --out r.json | true`: the result is written and the exit status is the fit's.
    out = tmp_path / "r.json"
    proc = subprocess.Popen(
        _cli("fit", "b4-70-pd1.4", "--out", str(out)), stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env
    )
    assert proc.stdout is not None
    proc.stdout.close()
    _, err = proc.communicate(timeout=600)
    assert proc.returncode == 0 and err == b""
    fitted = jp.load_fit(out)
    assert isinstance(fitted, jp.LModel)
    assert float(fitted.cl_max) == pytest.approx(0.369, abs=5e-3)  # the B4-70 P/D 1.4 fit's c_Lmax


def test_coordinator_port_in_use_and_a_group_that_never_forms(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        argv = [
            "grid",
            "paper",
            "--out",
            str(tmp_path / "g.npz"),
            "--coordinator",
            f"127.0.0.1:{port}",
            "--num-processes",
            "2",
            "--process-id",
            "0",
        ]
        done = subprocess.run(_cli(*argv), capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and "cannot listen there" in done.stderr and "is the port in use?" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
    # --num-processes 2 and no second process: one line after --join-timeout seconds, exit 2, nothing written.
    with socket.socket() as free:
        free.bind(("127.0.0.1", 0))
        port = free.getsockname()[1]
    argv[argv.index("--coordinator") + 1] = f"127.0.0.1:{port}"
    done = subprocess.run(_cli(*argv, "--join-timeout", "3"), capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().splitlines() == [
        "jaxprop grid: error: the group of 2 processes did not form within 3 s (--join-timeout); is every process "
        "started?"
    ]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "name", ["samples_b4-70-pd1.4.csv", "open_water_ka4-70-19a-pd1.4.csv", "thruster_t200_bollard_16V.csv"]
)
def test_data_show_reads_every_kind_of_data_file(capsys, name):
    # Samples, open-water tables and thruster data are fitting's types (jaxprop.data had no Samples: AttributeError).
    assert main(["data", "show", str(jp.data.example_path(name))]) == 0
    out = capsys.readouterr().out
    assert "zero thrust" in out or "thruster data" in out


def test_the_one_writer_commits_exclusively_without_force(tmp_path):
    """The commit itself is the check (issue 33): without --force a name taken while the work ran (another writer
    committed first) is refused, not replaced, and neither is a symlink planted at the name followed; with --force
    the file replaces what holds the name, a symlink itself and not its target. No temporary is left either way."""
    from jaxprop._core import OutputExistsError, atomic_write, atomic_write_text, exclusive_outputs

    target, victim = tmp_path / "r.json", tmp_path / "victim.txt"
    victim.write_text("keep")

    def racing(f):  # another writer commits the same name while this one writes
        target.write_text("the other writer's")
        f.write(b"mine")

    with exclusive_outputs():
        with pytest.raises(OutputExistsError, match="give --force"):
            atomic_write(target, racing)
        link = tmp_path / "l.json"
        link.symlink_to(victim)
        with pytest.raises(OutputExistsError):
            atomic_write_text(link, "through the link")
    assert target.read_text() == "the other writer's" and victim.read_text() == "keep"
    with exclusive_outputs(force=True):
        atomic_write_text(link, "replaced")
    assert not link.is_symlink() and link.read_text() == "replaced" and victim.read_text() == "keep"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["l.json", "r.json", "victim.txt"]


def test_two_commands_writing_one_new_file_cannot_both_win(tmp_path):
    """Two `jaxprop export` of one new --out started together: exactly one writes it and exits 0, the other exits 2
    naming the file (refused up front, or at the commit if both passed the up-front check), and the file is whole."""
    out = tmp_path / "same.csv"
    cmd = [
        str(Path(sys.executable).with_name("jaxprop")),
        "export",
        "paper",
        "--format",
        "beta-table",
        "--out",
        str(out),
    ]
    runs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    results = [(r.wait(timeout=300), *r.communicate()) for r in runs]
    assert sorted(code for code, _, _ in results) == [0, 2], results
    assert f"{out}: exists" in next(err for code, _, err in results if code == 2)
    assert "beta_deg" in out.read_text() and len(out.read_text().splitlines()) > 360
