"""The error a table states in its metadata: its cubic and linear readings (`TabulatedModel`) against the model it
was made from, measured between the table's points (docs/export.md)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..models import INTERPOLATIONS, CoefficientModel, TabulatedModel
from ._common import evaluate

#: Samples per table interval on which the interpolation error stated in a table's metadata is measured.
ERROR_SUBSAMPLES = 16


def fine_grid(beta: np.ndarray, ranges: Sequence[tuple[float, float]]) -> np.ndarray:
    """`ERROR_SUBSAMPLES` points per table interval (the table points included) of the sorted angles `beta`
    (radians, in [0, 2 pi), the interval across the wrap included), kept where they lie within `ranges`."""
    b = np.asarray(beta, dtype=float)
    frac = np.linspace(0, 1, ERROR_SUBSAMPLES + 1)[None, :-1]
    gaps = np.diff(np.append(b, b[0] + 2 * np.pi))
    fine = (b[:, None] + gaps[:, None] * frac).ravel()
    inside = np.zeros(fine.shape, dtype=bool)
    for lo, hi in ranges:
        inside |= np.mod(fine - lo, 2 * np.pi) <= (hi - lo) + 1e-12
    return fine[inside]


def interpolation_error(
    model: CoefficientModel, beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray, ranges: Sequence[tuple[float, float]]
) -> dict[str, Any]:
    """Max |interpolated - model| of C_T and C_Q, for cubic and linear interpolation of the table (beta in radians),
    measured on `ERROR_SUBSAMPLES` points per table interval within `ranges` (radian intervals)."""
    order = np.argsort(np.mod(beta, 2 * np.pi))
    b = np.mod(beta, 2 * np.pi)[order]
    fine = fine_grid(b, ranges)
    ref_t, ref_q = evaluate(model, fine)
    out: dict[str, Any] = {"measured_on": f"{ERROR_SUBSAMPLES} points per table interval", "points": int(fine.size)}
    for kind in INTERPOLATIONS:
        tab = TabulatedModel(b, c_t[order], c_q[order], kind)
        got_t, got_q = evaluate(tab, fine)
        out[kind] = {"ct": float(np.max(np.abs(got_t - ref_t))), "cq": float(np.max(np.abs(got_q - ref_q)))}
    return out


def reading_difference(
    beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray, ranges: Sequence[tuple[float, float]]
) -> tuple[float, float, float] | None:
    """`(ct, cq, at)`: max |cubic - linear| of C_T and of C_Q between the points of a sorted table (beta in radians,
    in [0, 2 pi)), on `ERROR_SUBSAMPLES` points per interval within `ranges`, and the angle (radians) where C_T
    differs most; None for a table of fewer than 3 points (no cubic reading)."""
    if beta.size < 3:
        return None
    fine = fine_grid(beta, ranges)
    cubic = evaluate(TabulatedModel(beta, c_t, c_q, "cubic"), fine)
    linear = evaluate(TabulatedModel(beta, c_t, c_q, "linear"), fine)
    d_t, d_q = np.abs(cubic[0] - linear[0]), np.abs(cubic[1] - linear[1])
    k = int(np.argmax(d_t))
    return float(d_t[k]), float(np.max(d_q)), float(fine[k])
