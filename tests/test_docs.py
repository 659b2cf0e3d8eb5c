"""The README and docs as a user reads them: every Python and shell block runs as written, every documented dotted
name exists, and the front door keeps its shape.

Each block runs in a fresh process from an empty folder that holds links to the repository's `data/` and `fits/`
(so that the relative paths of the examples resolve and nothing is written into the repository). Python blocks run
in JAX's default float32 and again with `JAX_ENABLE_X64=1`; a block that needs float64 enables it itself.
"""

from __future__ import annotations

import importlib
import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
JAXPROP = Path(sys.executable).with_name("jaxprop")  # the console script of the environment running the tests
TIMEOUT_S = 300


def _blocks(language: str) -> list[tuple[str, int, str]]:
    out = []
    for page in PAGES:
        text = page.read_text()
        for match in re.finditer(rf"^```{language}\n(.*?)^```", text, flags=re.S | re.M):
            line = text[: match.start()].count("\n") + 1
            out.append((str(page.relative_to(ROOT)), line, match.group(1)))
    return out


# The two-process job (a script run as `python my_job.py 0` and `1`) runs in its own test below.
PYTHON = [b for b in _blocks("python") if "# my_job.py" not in b[2]]
# The README's first block is the two commands a fresh machine runs (CI runs them: .ci/run); the pip install of the
# package page and the two-process commands are run below in their own tests.
SHELL = [b for b in _blocks("bash") if "scripts/main.sh" not in b[2] and "pip install" not in b[2] and "&" not in b[2]]


@pytest.fixture
def folder(tmp_path):
    for name in ("data", "fits"):
        (tmp_path / name).symlink_to(ROOT / name, target_is_directory=True)
    (tmp_path / "out").mkdir()
    return tmp_path


def _run(args, cwd, env_extra=None, **kwargs):
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    # The commands as a user runs them, with the CLI's caches on, kept in this run's folder (shared by every block;
    # tests/conftest.py turns them off for everything else).
    env["JAXPROP_CACHE_DIR"] = os.environ.get("JAXPROP_TEST_CACHE", "")
    env.update(env_extra or {})
    return subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=TIMEOUT_S, **kwargs)


# A block that turns float64 on itself (`jax.config.update("jax_enable_x64", True)`, the fits' blocks) runs the
# same way whatever the default: it runs once, in float64; every other block in both precisions.
_SETS_X64 = 'jax.config.update("jax_enable_x64", True)'
PYTHON_RUNS = [
    pytest.param(page, line, code, x64, id=f"{page}:{line}-{'float64' if x64 else 'float32'}")
    for page, line, code in PYTHON
    for x64 in ((True,) if _SETS_X64 in code else (False, True))
]


@pytest.mark.parametrize(("page", "line", "code", "x64"), PYTHON_RUNS)
def test_python_block_runs(page, line, code, x64, folder):
    """Exit status 0 and no traceback, in either default dtype."""
    if "import fmpy" in code and importlib.util.find_spec("fmpy") is None:
        pytest.skip("FMPy is not installed")
    if "import fmpy" in code and shutil.which("gcc") is None:
        pytest.skip("gcc is not installed: the FMU cannot be built")
    result = _run([sys.executable, "-c", code], folder, {"JAX_ENABLE_X64": "1"} if x64 else None)
    assert result.returncode == 0, f"{page}:{line}\n{result.stderr[-3000:]}"
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize(("page", "line", "code"), SHELL, ids=[f"{p}:{n}" for p, n, _ in SHELL])
def test_shell_block_runs(page, line, code, folder):
    """Each command of the block exits 0 (`.venv/bin/jaxprop` is this environment's console script)."""
    for command in [c for c in code.splitlines() if c.strip() and not c.lstrip().startswith("#")]:
        command = command.split("  #")[0].strip().replace(".venv/bin/jaxprop", str(JAXPROP))
        command = re.sub(r"^jaxprop ", f"{JAXPROP} ", command)
        result = _run(["bash", "-c", command], folder)
        assert result.returncode == 0, f"{page}:{line}: {command}\n{result.stderr[-2000:]}"


def test_two_process_shell_block(folder):
    """docs/scale-out.md's two-process grid, as written (bounded by the timeout): one .npz per process."""
    (code,) = [c for p, _, c in _blocks("bash") if p == "docs/scale-out.md" and "--num-processes" in c]
    code = code.replace("jaxprop grid", f"{JAXPROP} grid").replace("12345", str(_free_port()))
    result = _run(["bash", "-c", code], folder)
    assert result.returncode == 0, result.stderr[-2000:]
    assert sorted(p.name for p in folder.glob("grid-*.npz")) == ["grid-0.npz", "grid-1.npz"]


def test_two_process_python_block(folder):
    """docs/scale-out.md's my_job.py in two processes on 127.0.0.1: both exit 0 and write their blocks."""
    (code,) = [c for p, _, c in _blocks("python") if p == "docs/scale-out.md" and "# my_job.py" in c]
    (folder / "my_job.py").write_text(code.replace("12345", str(_free_port())))
    jobs = [
        subprocess.Popen([sys.executable, "my_job.py", str(i)], cwd=folder, stderr=subprocess.PIPE, text=True)
        for i in (0, 1)
    ]
    try:
        errors = [job.communicate(timeout=TIMEOUT_S)[1] for job in jobs]  # both run meanwhile
    finally:
        for job in jobs:
            job.kill()
            job.wait()
    assert [job.returncode for job in jobs] == [0, 0], [e[-2000:] for e in errors]
    assert sorted(p.name for p in folder.glob("grid-*.npz")) == ["grid-0.npz", "grid-1.npz"]


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


_DOTTED = re.compile(r"(?<![\w/.-])(jaxprop(?:\.[A-Za-z_][A-Za-z0-9_]*)+)")


def _resolves(dotted: str) -> bool:
    """`jaxprop.a.b...` names a module or an attribute (the longest importable module prefix, then attributes)."""
    parts = dotted.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        for part in parts[i:]:
            if not hasattr(obj, part):
                return False
            obj = getattr(obj, part)
        return True
    return False


#: Where a `jaxprop.X.Y` may be named: the README and docs, the installed data README, and every docstring or comment
#: of the library, the tests, the scripts and the benchmarks. This file and test_layering.py name made-up paths
#: on purpose (a pattern, a planted violation).
_CODE = [p for folder in ("jaxprop", "tests", "scripts", "benchmarks") for p in sorted((ROOT / folder).rglob("*.py"))]
_NAMING = [
    *PAGES,
    ROOT / "data" / "README.md",
    ROOT / "fits" / "README.md",
    *(p for p in _CODE if p.name not in ("test_docs.py", "test_layering.py")),
]


def test_every_named_jaxprop_path_resolves():
    """Every `jaxprop.a.b` named in the README, docs, data/README.md, or a docstring or comment of the code resolves
    to a module or an attribute: no reference to a module that has moved or gone."""
    missing = [
        f"{page.relative_to(ROOT)}: {dotted}"
        for page in _NAMING
        for dotted in sorted(set(_DOTTED.findall(page.read_text())))
        if not _resolves(dotted.rstrip("."))
    ]
    assert missing == []


def test_readme_front_door():
    """The first screen has exactly the two commands; the README fits on two screens (<= 150 lines)."""
    text = (ROOT / "README.md").read_text()
    first = text.split("---")[0]
    assert re.findall(r"^bash (\S+)", first, flags=re.M) == ["scripts/main.sh", "scripts/test.sh"]
    assert "scripts/test.sh" in (ROOT / ".ci" / "run").read_text()
    assert len(text.splitlines()) <= 150
