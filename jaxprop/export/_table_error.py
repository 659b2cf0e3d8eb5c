"""The error a table states in its metadata: its cubic and linear readings (`TabulatedModel`) against the model it
was made from, measured between the table's points (docs/export.md)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..data import ERROR_SUBSAMPLES, coefficients_at, fine_grid
from ..models import INTERPOLATIONS, CoefficientModel, TabulatedModel


def interpolation_error(
    model: CoefficientModel, beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray, ranges: Sequence[tuple[float, float]]
) -> dict[str, Any]:
    """Max |interpolated - model| of C_T and C_Q, for cubic and linear interpolation of the table (beta in radians),
    measured on `ERROR_SUBSAMPLES` points per table interval within `ranges` (radian intervals; the grid of
    `jaxprop.data.fine_grid`, on which the readers measure their cubic-linear difference too)."""
    order = np.argsort(np.mod(beta, 2 * np.pi))
    b = np.mod(beta, 2 * np.pi)[order]
    fine = fine_grid(b, ranges)
    ref_t, ref_q = coefficients_at(model, fine)
    out: dict[str, Any] = {"measured_on": f"{ERROR_SUBSAMPLES} points per table interval", "points": int(fine.size)}
    for kind in INTERPOLATIONS:
        tab = TabulatedModel(b, c_t[order], c_q[order], kind)
        got_t, got_q = coefficients_at(tab, fine)
        out[kind] = {"ct": float(np.max(np.abs(got_t - ref_t))), "cq": float(np.max(np.abs(got_q - ref_q)))}
    return out
