"""Interrupts at many moments (issue 24, item 4): SIGINT and SIGTERM while a command imports, traces, compiles, solves
or writes exit 130 / 143 with exactly one line on stderr, never a segfault or a swallowed interrupt ("Exception
ignored in _xla_gc_callback"), and leave the old output unchanged and no temporary behind."""

import os
import signal
import subprocess
import sys
import time

import pytest

# (command, seconds after the start, signal): from the import of jaxprop to the solve / the streamed write. The
# moments are bounded (8 per command), each run ends within 120 s of its signal or the test fails.
FIT = ["fit", "b4-70-pd1.4", "--out", "{out}", "--force"]
GRID = ["grid", "paper", "--n", "-30", "30", "1501", "--va", "-2", "2", "1501", "--out", "{out}", "--force"]
MOMENTS = (0.3, 0.6, 1.0, 1.5, 2.2, 3.0, 4.5, 6.0)
CASES = [
    (name, argv, moment, (signal.SIGINT, signal.SIGTERM)[i % 2])
    for name, argv in (("fit", FIT), ("grid", GRID))
    for i, moment in enumerate(MOMENTS)
]


@pytest.mark.parametrize(
    ("name", "argv", "moment", "signum"),
    CASES,
    ids=[f"{c[0]}-{c[2]}s-{signal.Signals(c[3]).name}" for c in CASES],
)
def test_interrupt_at_any_moment(tmp_path, name, argv, moment, signum):
    out = tmp_path / ("r.json" if name == "fit" else "g.csv")
    out.write_text("old")
    # Compile every time (no cache, not even the test run's shared one): the signal may land in XLA compilation.
    env = {**{k: v for k, v in os.environ.items() if k != "JAX_COMPILATION_CACHE_DIR"}, "JAXPROP_CACHE_DIR": ""}
    command = [sys.executable, "-c", "import sys; from jaxprop.cli import main; sys.exit(main())"]
    proc = subprocess.Popen(
        [*command, *(a.replace("{out}", str(out)) for a in argv)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        text=True,
    )
    time.sleep(moment)
    if proc.poll() is not None:
        pytest.fail(f"{name} ended before {moment} s: the moment is not during the command")
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    expected = 128 + int(signum)  # 130 for SIGINT, 143 for SIGTERM
    assert proc.returncode == expected, err
    word = "interrupted" if signum == signal.SIGINT else "terminated (SIGTERM)"
    assert err.splitlines() == [f"jaxprop {name}: {word}"]
    assert out.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]  # no temporary file or parts folder left


def test_an_interrupt_while_the_fmu_compiles_ends_the_compiler_and_leaves_nothing(tmp_path):
    """SIGINT while the C compiler builds an FMU (a stand-in compiler, $CC, that records its pid and sleeps): the
    command exits 130, the compiler child is ended with it, and neither the build folder nor a temporary is left."""
    pytest.importorskip("fmpy")
    pid_file, out = tmp_path / "cc.pid", tmp_path / "t.fmu"
    cc = tmp_path / "slow-cc"
    cc.write_text(f"#!/bin/sh\necho $$ > {pid_file}\nexec sleep 60\n")
    cc.chmod(0o755)
    env = {**os.environ, "CC": str(cc), "JAXPROP_CACHE_DIR": ""}
    command = [
        sys.executable,
        "-c",
        "import sys; from jaxprop.cli import main; sys.exit(main())",
        "export",
        "paper",
        "--format",
        "fmu",
        "--thruster",
        "t200",
        "--out",
        str(out),
    ]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, text=True, cwd=tmp_path)
    deadline = time.monotonic() + 120
    while not pid_file.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    assert pid_file.exists(), proc.communicate()
    time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    pid = int(pid_file.read_text())
    time.sleep(0.2)
    with pytest.raises(ProcessLookupError):  # the compiler was ended (and reaped) with the command
        os.kill(pid, 0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cc.pid", "slow-cc"]  # no .fmu, no parts folder
