"""The README's example runs and prints what its comments say."""

import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_example():
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)
    assert blocks, "the README has a Python example"
    scope: dict = {}
    exec(blocks[0], scope)
    # The numbers in the example's comments (docs/derivations.md, "Check numbers").
    assert float(scope["T"]) == pytest.approx(18.45, abs=0.005)
    assert float(scope["Q"]) == pytest.approx(0.27, abs=0.005)
    assert float(scope["eta0"]) == pytest.approx(0.561, abs=5e-4)
    assert float(scope["K_T"]) == pytest.approx(0.294, abs=5e-4)


def test_readme_first_screen_has_the_two_commands():
    first = README.read_text().split("---")[0]
    commands = re.findall(r"^bash (\S+)", first, flags=re.M)
    assert commands == ["scripts/main.sh", "scripts/test.sh"]
    ci = (README.parent / ".ci" / "run").read_text()
    assert "scripts/test.sh" in ci
