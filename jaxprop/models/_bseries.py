"""The L-model of any Wageningen B-series propeller: a smooth interpolant of the bundled design-space atlas.

`data/atlas/bseries_lmodel.json` holds L-model fits (the seed paper's defaults: 0-50 deg window, efficiency shape,
constraints) to the B-series open-water polynomial of Oosterveld & van Oossanen (1975) on a grid of blade numbers
Z = 2..7, area ratios A_E/A_0 = 0.30-1.05 and pitch ratios P/D = 0.5-1.4 (`scripts/bseries_atlas.py`). Each L
parameter is approximated over that box by a polynomial of total degree `DEGREE` in the three design inputs
(products of Legendre polynomials in coordinates scaled to [-1, 1], least squares over the converged grid fits),
so `bseries_lmodel(Z, A_E/A_0, P/D)` is smooth and differentiable in all three, Z included (a continuous blade
number is a design relaxation; the data exist for whole numbers). The pitch angle follows from P/D (eq. 6 of
docs/derivations.md). `BSeriesAtlas.surface_error` states how far the surface is from the grid fits.

Like every open-water polynomial, the atlas describes the first quadrant only (ahead, 0 <= J <= J(K_T = 0)): the
L-model extends it to four quadrants by its point symmetry, which the four-quadrant data show to be rough astern
(README, "Four quadrants and bollard").
"""

from __future__ import annotations

import dataclasses
import functools
import json
from pathlib import Path
from typing import Any

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import bundled_path, concrete_value, pitch_angle_from_ratio
from ._sinusoidal import LModel

__all__ = ["DEGREE", "BSeriesAtlas", "bseries_atlas", "bseries_lmodel"]

#: Total degree of the polynomial surfaces (chosen by held-out error: docs/bseries.md).
DEGREE = 5
_NAMES = ("cl_max", "cd_min", "cd_max", "o_l", "o_d")
_BOX = {"blades": (2.0, 7.0), "area_ratio": (0.30, 1.05), "pitch_ratio": (0.5, 1.4)}


def _atlas_text(path: str | None) -> str:
    if path is not None:
        return Path(path).read_text()
    return bundled_path("atlas", "bseries_lmodel.json").read_text()


def _legendre(x: Any, degree: int, xp: Any) -> list:
    """P_0..P_degree at x (Bonnet's recursion), for NumPy or JAX arrays (`xp`)."""
    out = [xp.ones_like(x), x]
    for k in range(1, degree):
        out.append(((2 * k + 1) * x * out[k] - k * out[k - 1]) / (k + 1))
    return out[: degree + 1]


def _exponents(degree: int) -> list[tuple[int, int, int]]:
    return [(i, j, k) for i in range(degree + 1) for j in range(degree + 1 - i) for k in range(degree + 1 - i - j)]


def _scaled(blades: Any, area_ratio: Any, pitch_ratio: Any) -> tuple[Any, Any, Any]:
    out = []
    for value, (lo, hi) in zip((blades, area_ratio, pitch_ratio), _BOX.values(), strict=True):
        out.append((value - 0.5 * (lo + hi)) / (0.5 * (hi - lo)))
    return tuple(out)


def _basis(blades: Any, area_ratio: Any, pitch_ratio: Any, degree: int, xp: Any) -> Any:
    u, v, w = _scaled(blades, area_ratio, pitch_ratio)
    pu, pv, pw = (_legendre(c, degree, xp) for c in (u, v, w))
    return xp.stack([pu[i] * pv[j] * pw[k] for i, j, k in _exponents(degree)], axis=-1)


@dataclasses.dataclass(frozen=True)
class BSeriesAtlas:
    """The bundled atlas and its polynomial surfaces.

    - `blades`, `area_ratio`, `pitch_ratio`: the grid axes; `params`: the fitted L parameters on the grid, shape
      (Z, A_E/A_0, P/D, 5) in the order cl_max, cd_min, cd_max, o_l, o_d (angles in radians; NaN where a fit did
      not converge); `converged`, `meets_bar`: flags on the grid (the L quality bar of fits/README.md).
    - `coefficients`: (terms, 5) surface coefficients; `degree`: their total degree.
    - `surface_error`: max |surface - grid fit| of each parameter over the converged grid points.
    """

    blades: np.ndarray
    area_ratio: np.ndarray
    pitch_ratio: np.ndarray
    params: np.ndarray
    converged: np.ndarray
    meets_bar: np.ndarray
    coefficients: np.ndarray
    degree: int
    surface_error: dict[str, float]

    def to_json(self) -> dict[str, Any]:
        """The axes, the surface's degree and errors, and the share of grid fits meeting the bar."""
        return {
            "blades": self.blades.tolist(),
            "area_ratio": self.area_ratio.tolist(),
            "pitch_ratio": self.pitch_ratio.tolist(),
            "degree": self.degree,
            "surface_error": self.surface_error,
            "converged": int(self.converged.sum()),
            "meets_bar": int(self.meets_bar.sum()),
            "points": int(self.converged.size),
        }


def fit_surfaces(blades, area_ratio, pitch_ratio, params, converged, degree: int = DEGREE) -> np.ndarray:
    """Least-squares coefficients (terms, 5) of the degree-`degree` surfaces through the converged grid fits."""
    z, a, p = np.meshgrid(blades, area_ratio, pitch_ratio, indexing="ij")
    keep = np.asarray(converged, dtype=bool) & np.all(np.isfinite(params), axis=-1)
    basis = _basis(z[keep], a[keep], p[keep], degree, np)
    coef, *_ = np.linalg.lstsq(basis, params[keep], rcond=None)
    return coef


@functools.lru_cache(maxsize=4)
def bseries_atlas(path: str | None = None, degree: int = DEGREE) -> BSeriesAtlas:
    """The atlas (the bundled one by default) with its surfaces of total degree `degree`."""
    file = path or "data/atlas/bseries_lmodel.json"
    doc = json.loads(_atlas_text(path))
    axes = doc["axes"]
    blades, area, pitch = (np.asarray(axes[k], dtype=float) for k in ("blades", "area_ratio", "pitch_ratio"))
    params = np.asarray(doc["params"], dtype=float)
    converged = np.asarray(doc["converged"], dtype=bool)
    if params.shape != (blades.size, area.size, pitch.size, len(_NAMES)) or converged.shape != params.shape[:3]:
        raise ValueError(f"{file}: the atlas arrays do not match its axes")
    coef = fit_surfaces(blades, area, pitch, params, converged, degree)
    z, a, p = np.meshgrid(blades, area, pitch, indexing="ij")
    keep = converged & np.all(np.isfinite(params), axis=-1)
    fitted = _basis(z[keep], a[keep], p[keep], degree, np) @ coef
    error = {name: float(np.max(np.abs(fitted[:, i] - params[keep][:, i]))) for i, name in enumerate(_NAMES)}
    return BSeriesAtlas(
        blades, area, pitch, params, converged, np.asarray(doc["meets_bar"], dtype=bool), coef, degree, error
    )


def bseries_lmodel(blades: ArrayLike, area_ratio: ArrayLike, pitch_ratio: ArrayLike) -> LModel:
    """The L-model of the B-series propeller with `blades` blades, expanded area ratio `area_ratio` (A_E/A_0) and
    pitch ratio `pitch_ratio` (P/D), from the atlas's surfaces: differentiable in all three (jit, grad), with the
    pitch angle from P/D. Concrete inputs outside the atlas's box (Z 2..7, A_E/A_0 0.30-1.05, P/D 0.5-1.4) raise a
    ValueError naming the input."""
    for name, value in (("blades", blades), ("area_ratio", area_ratio), ("pitch_ratio", pitch_ratio)):
        v = concrete_value(value)
        lo, hi = _BOX[name]
        if v is not None and (not np.all(np.isfinite(v)) or np.any(v < lo - 1e-12) or np.any(v > hi + 1e-12)):
            raise ValueError(f"bseries_lmodel: {name} must lie in [{lo:g}, {hi:g}] (the atlas's domain), got {v}")
    atlas = bseries_atlas()
    # Concrete inputs are evaluated in NumPy (a few hundred operations: no dispatch of small JAX operations, so a
    # model comes back in about a millisecond); traced ones in JAX, differentiable.
    concrete = all(concrete_value(x) is not None for x in (blades, area_ratio, pitch_ratio))
    xp = np if concrete else jnp
    z, a, p = (xp.asarray(x, dtype=float) for x in (blades, area_ratio, pitch_ratio))
    basis = _basis(z, a, p, atlas.degree, xp)
    values = basis @ xp.asarray(atlas.coefficients)
    cl_max, cd_min, cd_max, o_l, o_d = (values[..., i] for i in range(len(_NAMES)))
    # The surface of c_Dmin can dip below 0 where the fits sit on the bound: passivity needs c_Dmin >= 0.
    cd_min = xp.maximum(cd_min, 0.0)
    phi = pitch_angle_from_ratio(pitch_ratio)
    return LModel(cl_max, cd_min, xp.maximum(cd_max, cd_min), o_l, o_d, phi)
