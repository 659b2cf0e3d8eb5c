"""Access to the bundled data files (the repository's data/ folder, installed as the package `jaxprop._bundled`)."""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from typing import Any


def bundled_files(folder: str) -> list[str]:
    """Names of the JSON files in a bundled folder ("fourquadrant", "openwater", "examples")."""
    return sorted(p.name for p in (resources.files("jaxprop._bundled") / folder).iterdir() if p.name.endswith(".json"))


@cache
def _read_json(folder: str, name: str) -> str:
    return (resources.files("jaxprop._bundled") / folder / name).read_text()


def bundled_json(folder: str, name: str) -> dict[str, Any]:
    """A bundled JSON file, parsed (a fresh copy each call, so callers may modify it)."""
    return json.loads(_read_json(folder, name))


def bundled_path(folder: str, name: str):
    """A path-like (importlib Traversable) to a bundled file, for users who want the file itself."""
    return resources.files("jaxprop._bundled") / folder / name
