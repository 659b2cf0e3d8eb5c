"""The package as pip builds it: every sub-package of jaxprop is listed in pyproject.toml (setuptools is given an
explicit list, so a new folder that is not listed would be missing from a wheel while an editable install works)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_every_subpackage_is_listed():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.parent.relative_to(ROOT).parts)
        for p in (ROOT / "jaxprop").rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert found <= listed, f"not in pyproject.toml's packages: {sorted(found - listed)}"
