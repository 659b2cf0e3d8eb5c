"""The interpolating model of a beta or open-water table: C_T(beta), C_Q(beta) interpolated periodically.

`TabulatedModel` is what `read_beta_table` and `read_open_water_table` return; `interpolation_error` measures its
deviation from the exported model, the error a table states in its metadata (docs/export.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..models import CoefficientModel
from ._common import check_choice, evaluate

Array = jnp.ndarray

#: Samples per table interval on which the interpolation error stated in a table's metadata is measured.
ERROR_SUBSAMPLES = 16
_INTERPOLATIONS = ("cubic", "linear")


class TabulatedModel(CoefficientModel):
    """C_T(beta) and C_Q(beta) interpolated periodically (period 2 pi) between tabulated advance angles.

    `"cubic"`: the periodic cubic spline (C^2, second derivatives continuous across the wrap); `"linear"`: piecewise
    linear (C^0). Equal to the table at its points (to rounding of the angle recovered from `(cos beta, sin beta)`).

    **Arguments:**

    - `beta`: tabulated angles in radians, strictly increasing, spanning less than 2 pi (any start).
    - `c_t`, `c_q`: the coefficients at those angles.
    - `interpolation`: `"cubic"` (at least 3 points) or `"linear"` (at least 2).
    """

    knots: Array
    coef_t: Array
    coef_q: Array
    interpolation: str = eqx.field(static=True)

    def __init__(self, beta: ArrayLike, c_t: ArrayLike, c_q: ArrayLike, interpolation: str = "cubic"):
        check_choice("TabulatedModel: interpolation", interpolation, _INTERPOLATIONS)
        beta = np.asarray(beta, dtype=float)
        c_t = np.asarray(c_t, dtype=float)
        c_q = np.asarray(c_q, dtype=float)
        if beta.ndim != 1 or c_t.shape != beta.shape or c_q.shape != beta.shape:
            raise ValueError(
                f"TabulatedModel: beta, c_t, c_q must be 1-D arrays of one length, got shapes {beta.shape}, "
                f"{c_t.shape}, {c_q.shape}"
            )
        least = 3 if interpolation == "cubic" else 2
        if beta.size < least:
            raise ValueError(f"TabulatedModel: {interpolation} interpolation needs at least {least} points, "
                             f"got {beta.size}")  # fmt: skip
        for name, value in (("beta", beta), ("c_t", c_t), ("c_q", c_q)):
            if not np.all(np.isfinite(value)):
                raise ValueError(f"TabulatedModel: {name} must be finite")
        if np.any(np.diff(beta) <= 0):
            raise ValueError("TabulatedModel: beta must be strictly increasing")
        if beta[-1] - beta[0] >= 2 * np.pi:
            raise ValueError("TabulatedModel: beta must span less than 2 pi (each angle once, modulo 2 pi)")
        knots = np.append(beta, beta[0] + 2 * np.pi)
        self.interpolation = interpolation
        self.knots = jnp.asarray(knots)
        self.coef_t = jnp.asarray(_piecewise(knots, c_t, interpolation))
        self.coef_q = jnp.asarray(_piecewise(knots, c_q, interpolation))

    @property
    def beta(self) -> np.ndarray:
        """The tabulated angles in radians."""
        return np.asarray(self.knots[:-1])

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        beta = jnp.arctan2(jnp.asarray(sin_b), jnp.asarray(cos_b))
        start = self.knots[0]
        u = jnp.mod(beta - start, 2 * jnp.pi) + start
        i = jnp.clip(jnp.searchsorted(self.knots, u, side="right") - 1, 0, self.knots.shape[0] - 2)
        t = u - self.knots[i]

        def horner(coef):
            c = coef[i]
            return c[..., 0] + t * (c[..., 1] + t * (c[..., 2] + t * c[..., 3]))

        return horner(self.coef_t), horner(self.coef_q)


def _piecewise(knots: np.ndarray, y: np.ndarray, interpolation: str) -> np.ndarray:
    """Coefficients `(a, b, c, d)` per interval of `a + b t + c t^2 + d t^3`, t = beta - knots[i]; y periodic."""
    h = np.diff(knots)
    y_next = np.roll(y, -1)
    slope = (y_next - y) / h
    if interpolation == "linear":
        return np.stack([y, slope, np.zeros_like(y), np.zeros_like(y)], axis=1)
    m = _periodic_second_derivatives(h, slope)
    m_next = np.roll(m, -1)
    return np.stack([y, slope - h * (2 * m + m_next) / 6, m / 2, (m_next - m) / (6 * h)], axis=1)


def _periodic_second_derivatives(h: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """Second derivatives M of the periodic cubic spline: the cyclic tridiagonal system
    `h[i-1] M[i-1] + 2 (h[i-1] + h[i]) M[i] + h[i] M[i+1] = 6 (slope[i] - slope[i-1])`, by the Thomas algorithm with
    the Sherman-Morrison correction for the two corner entries (O(n); the matrix is diagonally dominant)."""
    n = h.size
    h_prev = np.roll(h, 1)
    lower, diag, upper = h_prev.copy(), 2 * (h_prev + h), h.copy()
    rhs = 6 * (slope - np.roll(slope, 1))
    if n == 3:
        # Too small for the corner correction's assumptions; solve directly.
        a = np.zeros((3, 3))
        for i in range(3):
            a[i, i] = diag[i]
            a[i, (i - 1) % 3] += lower[i]
            a[i, (i + 1) % 3] += upper[i]
        return np.linalg.solve(a, rhs)
    gamma = -diag[0]
    d = diag.copy()
    d[0] -= gamma
    d[-1] -= upper[-1] * lower[0] / gamma
    u = np.zeros(n)
    u[0], u[-1] = gamma, upper[-1]
    x = _thomas(lower, d, upper, rhs)
    z = _thomas(lower, d, upper, u)
    factor = (x[0] + lower[0] * x[-1] / gamma) / (1 + z[0] + lower[0] * z[-1] / gamma)
    return x - factor * z


def _thomas(lower: np.ndarray, diag: np.ndarray, upper: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    n = diag.size
    c = np.zeros(n)
    d = np.zeros(n)
    c[0], d[0] = upper[0] / diag[0], rhs[0] / diag[0]
    for i in range(1, n):
        denom = diag[i] - lower[i] * c[i - 1]
        c[i] = upper[i] / denom
        d[i] = (rhs[i] - lower[i] * d[i - 1]) / denom
    x = np.zeros(n)
    x[-1] = d[-1]
    for i in range(n - 2, -1, -1):
        x[i] = d[i] - c[i] * x[i + 1]
    return x


def interpolation_error(
    model: CoefficientModel, beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray, ranges: Sequence[tuple[float, float]]
) -> dict[str, Any]:
    """Max |interpolated - model| of C_T and C_Q, for cubic and linear interpolation of the table (beta in radians),
    measured on `ERROR_SUBSAMPLES` points per table interval within `ranges` (radian intervals)."""
    order = np.argsort(np.mod(beta, 2 * np.pi))
    b = np.mod(beta, 2 * np.pi)[order]
    fine = np.concatenate(
        [
            b[:-1, None] + np.diff(b)[:, None] * np.linspace(0, 1, ERROR_SUBSAMPLES + 1)[None, :-1],
            (b[-1] + (b[0] + 2 * np.pi - b[-1]) * np.linspace(0, 1, ERROR_SUBSAMPLES + 1)[:-1])[None],
        ]
    )
    fine = fine.ravel()
    inside = np.zeros(fine.shape, dtype=bool)
    for lo, hi in ranges:
        inside |= np.mod(fine - lo, 2 * np.pi) <= (hi - lo) + 1e-12
    fine = fine[inside]
    ref_t, ref_q = evaluate(model, fine)
    out: dict[str, Any] = {"measured_on": f"{ERROR_SUBSAMPLES} points per table interval", "points": int(fine.size)}
    for kind in _INTERPOLATIONS:
        tab = TabulatedModel(b, c_t[order], c_q[order], kind)
        got_t, got_q = evaluate(tab, fine)
        out[kind] = {"ct": float(np.max(np.abs(got_t - ref_t))), "cq": float(np.max(np.abs(got_q - ref_q)))}
    return out
