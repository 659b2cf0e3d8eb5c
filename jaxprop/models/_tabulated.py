"""The interpolating model of a beta or open-water table: C_T(beta), C_Q(beta) interpolated periodically.

`TabulatedModel` is what `jaxprop.data.read_beta_table` and `jaxprop.data.read_open_water_table` return
(docs/export.md), and what a beta or open-water table jaxprop wrote is as a SOURCE.
"""

from __future__ import annotations

from typing import Any, ClassVar

import equinox as eqx
import interpax
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import Array
from ._base import CoefficientModel

__all__ = ["INTERPOLATIONS", "TabulatedModel"]

#: The readings of a table: periodic cubic spline or piecewise linear.
INTERPOLATIONS = ("cubic", "linear")


class TabulatedModel(CoefficientModel):
    """C_T(beta) and C_Q(beta) interpolated periodically (period 2 pi) between tabulated advance angles.

    `"linear"`: piecewise linear (C^0), what table-driven simulators compute (FrYDoM/acme, Simscape lookup tables);
    `"cubic"`: the periodic cubic spline (C^2, second derivatives continuous across the wrap), interpax's `"cubic2"`
    with `bc_type="periodic"` on the table closed by its first point at `beta[0] + 2 pi` (the same spline as
    `scipy.interpolate.CubicSpline(bc_type="periodic")`). Equal to the table at its points (to rounding of the angle
    recovered from `(cos beta, sin beta)`).

    **Arguments:**

    - `beta`: tabulated angles in radians, strictly increasing, spanning less than 2 pi (any start); shape `(N,)`.
    - `c_t`, `c_q`: the coefficients at those angles (plain, dimensionless); shape `(N,)`.
    - `interpolation`: `"cubic"` (at least 3 points) or `"linear"` (at least 2).

    **Fields:** `knots` (radians, shape `(N + 1,)`: `beta` closed by `beta[0] + 2 pi`), `values` (shape `(N + 1, 2)`:
    C_T and C_Q at the knots), `slopes` (shape `(N + 1, 2)`: dC/dbeta per radian at the knots, from interpax; zero
    for linear interpolation).
    """

    kind: ClassVar[str] = "tabulated"

    knots: Array
    values: Array
    slopes: Array
    interpolation: str = eqx.field(static=True)

    def __init__(self, beta: ArrayLike, c_t: ArrayLike, c_q: ArrayLike, interpolation: str = "cubic"):
        if interpolation not in INTERPOLATIONS:
            raise ValueError(f"TabulatedModel: interpolation must be one of {INTERPOLATIONS}, got {interpolation!r}")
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
            raise ValueError(
                f"TabulatedModel: {interpolation} interpolation needs at least {least} points, got {beta.size}"
            )
        for name, value in (("beta", beta), ("c_t", c_t), ("c_q", c_q)):
            if not np.all(np.isfinite(value)):
                raise ValueError(f"TabulatedModel: {name} must be finite")
        if np.any(np.diff(beta) <= 0):
            raise ValueError("TabulatedModel: beta must be strictly increasing")
        if beta[-1] - beta[0] >= 2 * np.pi:
            raise ValueError("TabulatedModel: beta must span less than 2 pi (each angle once, modulo 2 pi)")
        knots = jnp.asarray(np.append(beta, beta[0] + 2 * np.pi))
        values = jnp.asarray(np.stack([np.append(c_t, c_t[0]), np.append(c_q, c_q[0])], axis=1))
        self.interpolation = interpolation
        self.knots = knots
        self.values = values
        if interpolation == "cubic":
            # The closed table has equal first and last rows, as bc_type="periodic" requires.
            self.slopes = interpax.approx_df(knots, values, "cubic2", axis=0, bc_type="periodic")
        else:
            self.slopes = jnp.zeros_like(values)

    def to_json(self) -> dict[str, Any]:
        """`{"kind": "tabulated", "beta", "c_t", "c_q", "interpolation"}`: the table itself (angles in radians)."""
        values = np.asarray(self.values)[:-1]
        return {
            "kind": self.kind,
            "beta": self.beta.tolist(),
            "c_t": values[:, 0].tolist(),
            "c_q": values[:, 1].tolist(),
            "interpolation": self.interpolation,
        }

    @classmethod
    def _from_fields(cls, doc: dict[str, Any]) -> TabulatedModel:
        unknown = sorted(set(doc) - {"kind", "beta", "c_t", "c_q", "interpolation"})
        if unknown:
            raise ValueError(f"tabulated: unknown field(s) {', '.join(unknown)}")
        missing = [k for k in ("beta", "c_t", "c_q") if k not in doc]
        if missing:
            raise ValueError(f"tabulated: missing field(s) {', '.join(missing)}")
        return cls(doc["beta"], doc["c_t"], doc["c_q"], doc.get("interpolation", "linear"))

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "points": int(self.beta.size), "interpolation": self.interpolation}

    def summary(self) -> str:
        return f"tabulated model ({self.beta.size} points, {self.interpolation} in beta)"

    @property
    def beta(self) -> np.ndarray:
        """The tabulated angles in radians."""
        return np.asarray(self.knots[:-1])

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        beta = jnp.arctan2(jnp.asarray(sin_b), jnp.asarray(cos_b))
        start = self.knots[0]
        # Into [start, start + 2 pi]; extrap=True keeps a rounding just past the last knot on the last piece.
        u = jnp.mod(beta - start, 2 * jnp.pi) + start
        method = "cubic2" if self.interpolation == "cubic" else "linear"
        # interpax multiplies by an integer matrix (its Hermite basis): under a caller's strict dtype promotion
        # (jax_numpy_dtype_promotion="strict", as in the tests) that is an error, so promote as standard here.
        with jax.numpy_dtype_promotion("standard"):
            out = interpax.interp1d(u.ravel(), self.knots, self.values, method=method, extrap=True, fx=self.slopes)
        return out[:, 0].reshape(u.shape), out[:, 1].reshape(u.shape)
