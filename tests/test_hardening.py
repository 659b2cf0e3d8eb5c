"""Every input a clear answer: bad input -> exit code -> the words of the one-line message -> no output file (or the
old one intact). Plus the interrupt and closed-pipe behaviour of the command, and strict reading of result files."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import jaxprop as jp
from jaxprop.cli import main


def _write(path: Path, text: str) -> str:
    path.write_text(text)
    return str(path)


def _random_samples(path: Path) -> str:
    rng = np.random.default_rng(0)
    rows = "".join(f"{b},{rng.normal(0, 0.5)},{rng.normal(0, 0.05)}\n" for b in range(0, 51))
    return _write(path, "# pitch_ratio: 1.0\nbeta_deg,C_T,C_Q\n" + rows)


# (argv with {tmp} for the temporary folder, files to create first, exit code, words the message must contain)
CASES = [
    (["fit", "b4-70-pd1.4", "--pitch-ratio", "inf"], {}, 2, "--pitch-ratio must be a finite number"),
    (["fit", "b4-70-pd1.4", "--pitch-ratio", "1e9"], {}, 2, "--pitch-ratio must be from 0.05 to 5"),
    (["fit", "b4-70-pd1.4", "--pitch-ratio", "-2"], {}, 2, "--pitch-ratio must be from"),
    (["fit", "b4-70-pd1.4", "--beta-range", "50", "0"], {}, 2, "--beta-range needs LO < HI (degrees)"),
    (["fit", "b4-70-pd1.4", "--thrust-weight", "nan"], {}, 2, "--thrust-weight must be a finite number"),
    (
        ["fit", "b4-70-pd1.4", "--bollard-speed", "nan", "--bollard-thrust", "50", "--diameter", "0.1"],
        {},
        2,
        "--bollard-speed must be a finite number",
    ),
    (
        ["fit", "b4-70-pd1.4", "--bollard-speed", "50", "--bollard-thrust", "-1", "--diameter", "0.1"],
        {},
        2,
        "--bollard-thrust must be > 0",
    ),
    (["fit", "b4-70-pd1.4", "--fix", "cd_min=1_000"], {}, 2, "--fix expects NAME=VALUE"),
    (["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"], {"c.json": "[1, 2]"}, 2, "must be a JSON object"),
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": "[" * 100000 + "]" * 100000},
        2,
        "nested too deeply",
    ),
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": '{"constrained": "no"}'},
        2,
        "constrained must be true or false",
    ),
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": '{"max_steps": -1}'},
        2,
        "max_steps must be a whole number",
    ),
    (["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"], {"c.json": '{"rtol": NaN}'}, 2, "not strict JSON"),
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": '{"beta_range": [0, 1], "beta_range_deg": [0, 40]}'},
        2,
        "disagree",
    ),
    (["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"], {"c.json": '{"window_list": [0, 1]}'}, 2, "unknown field"),
    (
        ["fit", "b4-70-pd1.4", "--config", "{tmp}/c.json"],
        {"c.json": '{"windows": [0, 1]}'},
        2,
        "each window must be (lo, hi, weight)",
    ),
    (["fit", "b4-70-pd1.4", "--window", "0", "400", "1"], {}, 2, "--window needs LO < HI <= LO + 360"),
    (["fit", "b4-70-pd1.4", "--quadrant-weights", "1", "1", "-1", "1"], {}, 2, "--quadrant-weights must be from"),
    (["fit", "b4-70-pd1.4", "--config", "{tmp}/missing.json"], {}, 2, "no such file"),
    (["fit", "b4-70-pd1.4", "--out", "{tmp}"], {}, 2, "is a directory"),
    (["fit", "b4-70-pd1.4", "--out", "{tmp}/r.png"], {}, 2, "must end in .json"),
    (["fit", "b4-70-pd1.4", "--plot", "{tmp}/fig.txt"], {}, 2, "give a .png, .svg or .pdf file name"),
    (["fit", "nonsense-name"], {}, 2, "unknown source 'nonsense-name'"),
    (["fit", "b4-70-pd1.4:X"], {}, 2, "the suffix after ':' must be corrected, H or openwater"),
    (["fit", "b4-70-pd1.0:corrected"], {}, 2, "has no documented correction"),
    (["fit", "{tmp}/random.csv", "--out", "{tmp}/r.json"], {"random.csv": None}, 1, "poor fit"),
    (["fit", str(jp.data.example_path("fourier_b4-70-pd1.0_published.csv"))], {}, 2, "--scaling published"),
    (["grid", str(jp.data.example_path("samples_b4-70-pd1.4.csv")), "--out", "{tmp}/g.npz"], {}, 2, "needs a model"),
    (["check", "nonsense-name"], {}, 2, "A source is paper, a bundled name"),
    (["check", "ka4-70-19a-pd1.4"], {}, 2, "or ka4-70-19a-pd1.4:openwater"),
    (["check", "ka4-70-19a-pd1.4:H"], {}, 2, "the only variant of an open-water polynomial is :openwater"),
]


@pytest.mark.parametrize(("argv", "files", "code", "words"), CASES, ids=[" ".join(c[0][:3]) for c in CASES])
def test_bad_input_gives_one_line_and_no_output(tmp_path, capsys, argv, files, code, words):
    for name, text in files.items():
        if text is None:
            _random_samples(tmp_path / name)
        else:
            (tmp_path / name).write_text(text)
    before = sorted(p.name for p in tmp_path.iterdir())
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(argv) == code
    captured = capsys.readouterr()
    err = captured.err
    # A failed fit prints its report (with the reasons) on stdout and one line on stderr; bad input only stderr.
    assert words in captured.out + err and "Traceback" not in err
    if code == 2:
        assert len(err.strip().splitlines()) == 1
    # Nothing written: the folder holds exactly the files created for the case.
    assert sorted(p.name for p in tmp_path.iterdir()) == before


@pytest.fixture(scope="module")
def result_doc(tmp_path_factory):
    path = tmp_path_factory.mktemp("fit") / "r.json"
    jp.write_fit(jp.fit(jp.resolve("b4-70-pd1.4")), path)
    return json.loads(path.read_text())


@pytest.mark.parametrize(
    ("edit", "words"),
    [
        (lambda d: d.update(success="false"), "field 'success' must be true or false"),
        (lambda d: d["params"].update(cl_max=True), "params.cl_max' must be a finite number"),
        (lambda d: d.update(model="H"), "was 'model' changed?"),
        (lambda d: d.update(model="Q"), "field 'model' must be one of L, H"),
        (lambda d: d["params"].update(cd_min=-0.1), "not a valid L-model"),
        (lambda d: d.update(correction={"thrust_factor": 0.0}), "correction.thrust_factor' must be > 0"),
    ],
)
def test_load_fit_is_strict(tmp_path, result_doc, edit, words):
    doc = json.loads(json.dumps(result_doc))
    edit(doc)
    path = tmp_path / "edited.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ValueError, match=words.replace("?", r"\?").replace(".", r"\.")) as info:
        jp.load_fit(path)
    assert str(path) in str(info.value)


def test_result_files_are_strict_json(result_doc):
    # No bare NaN/Infinity in a written result (null instead): a strict parser reads it.
    text = json.dumps(result_doc)
    json.loads(text, parse_constant=lambda token: pytest.fail(f"non-strict token {token}"))


def _command(*args: str) -> list[str]:
    return [sys.executable, "-c", "import sys; from jaxprop.cli import main; sys.exit(main())", *args]


def test_interrupt_gives_exit_130_and_leaves_the_old_file(tmp_path):
    # Ctrl-C during a fit (SIGINT while it traces or compiles, 4 s in): one line, exit 130, and --out untouched.
    out = tmp_path / "r.json"
    out.write_text("old")
    # No compilation cache (not even the test run's shared one): 4 s in, the fit is still tracing or compiling.
    env = {**{k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}, "JAXPROP_CACHE_DIR": ""}
    proc = subprocess.Popen(
        _command("fit", "b4-70-pd1.4", "--out", str(out), "--force"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        text=True,
    )
    time.sleep(4.0)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines() == ["jaxprop fit: interrupted"]
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_closed_pipe_is_silent():
    # `jaxprop data list | head -0`: the reader closes the pipe at once; no traceback, no "Broken pipe".
    proc = subprocess.Popen(_command("data", "list"), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stdout is not None
    proc.stdout.close()
    _, err = proc.communicate(timeout=120)
    assert err.decode() == ""
    assert proc.returncode == 0
