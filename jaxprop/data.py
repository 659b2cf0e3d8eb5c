"""Bundled published propeller data, user data files, and their validation.

Bundled four-quadrant sets (the 13 Wageningen B-series Fourier series of Roddy, Hess & Faller 2006, from the MARIN
tests of van Lammeren et al. 1969) have readable names `b<Z>-<100 A_E/A_0>-pd<P/D>`, e.g. `b4-70-pd1.4`.
"""

from __future__ import annotations

import difflib
import json
import warnings
from functools import cache
from importlib import resources
from typing import Any

import numpy as np

from .coefficients import FourierModel
from .kinematics import pitch_angle_from_ratio

__all__ = ["DataDefectWarning", "info", "load", "names"]


class DataDefectWarning(UserWarning):
    """A bundled or user data set has a known or detected defect (the values are kept as published)."""


def _bundled_dir():
    return resources.files("jaxprop._bundled")


@cache
def _index() -> dict[str, str]:
    folder = _bundled_dir() / "fourquadrant"
    return {p.name.removesuffix(".json"): p.name for p in folder.iterdir() if p.name.endswith(".json")}


def names() -> list[str]:
    """Names of the bundled four-quadrant data sets, sorted (e.g. `b4-70-pd1.4`)."""
    return sorted(_index())


def _resolve(name: str) -> str:
    key = name.strip().lower()
    if key not in _index():
        close = difflib.get_close_matches(key, names(), n=4, cutoff=0.5)
        hint = f"; close matches: {', '.join(close)}" if close else ""
        raise KeyError(f"unknown data set {name!r}{hint}. Known: {', '.join(names())}")
    return key


@cache
def _read(key: str) -> dict[str, Any]:
    text = (_bundled_dir() / "fourquadrant" / _index()[key]).read_text()
    return json.loads(text)


def info(name: str) -> dict[str, Any]:
    """Metadata of a bundled four-quadrant set: series, blades, area ratio, P/D, nozzle, harmonics, publication,
    the table scaling that was undone, known defects, and the pitch angle that P/D implies by the seed paper's
    eq. 6 (`pitch_angle`, radians; `pitch_angle_deg`)."""
    doc = _read(_resolve(name))
    meta = {k: v for k, v in doc.items() if k not in ("k", "A_T", "B_T", "A_Q", "B_Q")}
    phi = float(pitch_angle_from_ratio(doc["pitch_ratio"]))
    meta["pitch_angle"] = phi
    meta["pitch_angle_deg"] = float(np.rad2deg(phi))
    return meta


def load(name: str, corrected: bool = False) -> FourierModel:
    """The bundled four-quadrant set `name` as a `FourierModel` (plain coefficients, right-handed).

    Published values are kept: a set with a known defect warns (`DataDefectWarning`) and names it. With
    `corrected=True` the defects that have a documented correction (B4-100 P/D 1.0: `B_T[29]` set to 0) are
    applied; asking for a correction where none exists raises a ValueError.
    """
    key = _resolve(name)
    doc = _read(key)
    columns = {c: np.array(doc[c], dtype=float) for c in ("A_T", "B_T", "A_Q", "B_Q")}
    defects = doc.get("defects", [])
    fixable = [d for d in defects if "corrected" in d]
    if corrected:
        if not fixable:
            raise ValueError(f"data set {key!r} has no documented correction (defects: {len(defects)})")
        for d in fixable:
            column, index = d["coefficient"].rstrip("]").split("[")
            columns[column][int(index)] = d["corrected"]
    else:
        for d in defects:
            extra = " Load with corrected=True for the corrected variant." if "corrected" in d else ""
            warnings.warn(
                f"{key}: known defect in {d['coefficient']}: {d['description']}{extra}",
                DataDefectWarning,
                stacklevel=2,
            )
    return FourierModel(columns["A_T"], columns["B_T"], columns["A_Q"], columns["B_Q"])
