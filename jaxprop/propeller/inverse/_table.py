"""The table of `jaxprop.propeller.inverse`: `InverseMap`, the section speed on the unit diamond |y| + |w| = 1, w =
sign(tau) sqrt|tau|, as a piecewise cubic in one angle coordinate p, and its lookup (`jaxprop.propeller.inverse` module
docstring, "The inverse by homogeneity")."""

from __future__ import annotations

import functools
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from ..._core import Array
from ...models import CoefficientModel
from .._propeller import Propeller
from ._base import AbstractInverseMap
from ._check import check_invertible

#: Cells of the coarse uniform grid in p (a multiple of 4: p = 0, 1, 2, 3, 4 are cell boundaries).
DEFAULT_CELLS = 2048
#: Largest change of the advance angle over one table segment, in degrees.
DEFAULT_ANGLE_STEP_DEG = 0.1
#: Samples of the advance angle (uniform in beta) that decide how finely each cell is subdivided.
_ANGLE_SAMPLES = 2**16
#: Most segments per cell, and in all (a model whose g touches 0 would need infinitely many).
MAX_SEGMENTS_PER_CELL = 2**14
_MAX_SEGMENTS = 2**20


def _diamond(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The point (y, w) with |y| + |w| = 1 at the angle coordinate p in [0, 4] (see `_angle_coordinate`)."""
    upper = p <= 2.0
    q = np.where(upper, p - 1.0, 3.0 - p)
    y = 1.0 - np.abs(q)
    return np.where(upper, y, -y), q


def _diamond_jnp(p: Array) -> tuple[Array, Array]:
    upper = p <= 2.0
    q = jnp.where(upper, p - 1.0, 3.0 - p)
    y = 1.0 - jnp.abs(q)
    return jnp.where(upper, y, -y), q


def _angle_coordinate(model: CoefficientModel, gamma: Array) -> tuple[Array, Array, Array, Array]:
    """`(p, x, y, w)` at the advance angle beta = pi - gamma, gamma in [0, 2 pi] (increasing with n at fixed v_a):
    the operating point `(x, y) = (cos beta, sin beta) / rho_1` on the diamond, `w = sign(C_T) sqrt|C_T| / rho_1`,
    `rho_1 = |sin beta| + sqrt|C_T|`, and its angle coordinate `p = 1 + w` (gamma <= pi, v_a >= 0) or `3 - w`."""
    beta = jnp.pi - gamma
    c_t = model.coefficients(beta)[0]
    sigma = jnp.sign(c_t) * jnp.sqrt(jnp.abs(c_t))
    cos_b, sin_b = jnp.cos(beta), jnp.sin(beta)
    rho = jnp.abs(sin_b) + jnp.abs(sigma)
    w = sigma / rho
    return jnp.where(gamma <= jnp.pi, 1.0 + w, 3.0 - w), cos_b / rho, sin_b / rho, w


@eqx.filter_jit
def _sample_coordinate(model: CoefficientModel, gamma: Array) -> Array:
    return _angle_coordinate(model, gamma)[0]


@eqx.filter_jit
def _node_points(model: CoefficientModel, p: Array) -> tuple[Array, Array, Array, Array, Array]:
    """`(x, y, w, F_x, F_y)` on the diamond at the angle coordinates p: gamma by bisection (p is nondecreasing in
    gamma), then the point in closed form. An error of gamma moves the point along the curve, so x is consistent
    with its own p to rounding even where p(gamma) is flat or steep."""
    lo = jnp.zeros_like(p)
    hi = jnp.full_like(p, 2.0 * jnp.pi)

    def bisect(_, bracket):
        lo, hi = bracket
        mid = 0.5 * (lo + hi)
        below = _angle_coordinate(model, mid)[0] < p
        return jnp.where(below, mid, lo), jnp.where(below, hi, mid)

    # 2 pi / 2^64 is below the spacing of float64 numbers near pi: the bracket has closed.
    lo, hi = lax.fori_loop(0, 64, bisect, (lo, hi))
    x = _angle_coordinate(model, 0.5 * (lo + hi))[1]
    # Where p(gamma) is steep (near zero thrust, p = 1 or 3, p - 1 ~ sqrt(gamma - gamma_0)) the bisection leaves the
    # point off its p by up to 2e-8; two Newton steps on F(x, y) = w |w| at the exact (y, w) of p put it there.
    y, w = _diamond_jnp(p)
    ones = jnp.ones_like(x)
    for _ in range(2):
        f, f_x = jax.jvp(lambda x: model.scaled_coefficients(x, y)[0], (x,), (ones,))
        x = x + jnp.where(f_x > 0, (w * jnp.abs(w) - f) / jnp.where(f_x > 0, f_x, 1.0), 0.0)
    f_x = jax.jvp(lambda x: model.scaled_coefficients(x, y)[0], (x,), (ones,))[1]
    f_y = jax.jvp(lambda y: model.scaled_coefficients(x, y)[0], (y,), (ones,))[1]
    return x, y, w, f_x, f_y


def _segment_counts(model: CoefficientModel, cells: int, angle_step: float) -> np.ndarray:
    """Segments per cell so that beta changes by at most `angle_step` (rad) over each segment (uniform in p within
    a cell): the cell's largest d(gamma)/dp, from samples uniform in beta, times the cell width over the step."""
    gamma = np.linspace(0.0, 2.0 * np.pi, _ANGLE_SAMPLES + 1)
    p = np.array(_sample_coordinate(model, jnp.asarray(gamma)), dtype=np.float64)
    p[0], p[-1] = 0.0, 4.0
    p = np.maximum.accumulate(p)  # rounding only: p is increasing for a monotone model
    dp = np.diff(p)
    slope = np.where(dp > 0, np.diff(gamma) / np.where(dp > 0, dp, 1.0), np.inf)  # d(gamma)/dp per interval
    width = 4.0 / cells
    need = np.zeros(cells)
    first = np.clip(np.floor(p[:-1] / width).astype(np.int64), 0, cells - 1)
    last = np.clip(np.ceil(p[1:] / width).astype(np.int64) - 1, 0, cells - 1)
    np.maximum.at(need, first, slope)
    np.maximum.at(need, last, slope)
    # Cells strictly inside one sample interval (where p is steep in gamma) take that interval's slope.
    centre = (np.arange(cells) + 0.5) * width
    cover = np.clip(np.searchsorted(p, centre) - 1, 0, slope.size - 1)
    need = np.maximum(need, slope[cover])
    # Safety factor 2 against the variation of the slope between samples.
    counts = np.ceil(np.minimum(2.0 * need * width / angle_step, MAX_SEGMENTS_PER_CELL))
    return np.maximum(counts, 1).astype(np.int64)


def _build_tables(model: CoefficientModel, cells: int, angle_step: float) -> tuple[Any, ...]:
    """`(packed cells, a0, a1, a2, a3, shift)`, NumPy arrays in float64 (see `InverseMap`). Concrete model only."""
    counts = _segment_counts(model, cells, angle_step)
    total = int(counts.sum())
    if total > _MAX_SEGMENTS:
        raise ValueError(
            f"inverse_map: the {model.display_name()} model needs {total} table segments (more than {_MAX_SEGMENTS}); "
            "its g(beta) is too close to 0 somewhere: use a larger angle_step_deg"
        )
    offsets = np.concatenate([[0], np.cumsum(counts)])
    cell = np.repeat(np.arange(cells), counts)
    j = np.arange(total) - offsets[cell]
    p = np.append((cell + j / counts[cell]) * (4.0 / cells), 4.0)
    # Padded to a power of two so that models of one kind share one compilation.
    padded = np.full(1 << int(p.size - 1).bit_length(), 4.0)
    padded[: p.size] = p
    x, _, w, fx, fy = (np.array(a, dtype=np.float64)[: p.size] for a in _node_points(model, jnp.asarray(padded)))
    # One-sided slopes dx/dp per segment: the direction of increasing p along the diamond is (-sign q, +1) for
    # y >= 0 and (-sign q, -1) for y < 0, with the signs of the segment's interior (p = 0..4 integers are kinks).
    ym, wm = _diamond(0.5 * (p[:-1] + p[1:]))
    dy = -np.sign(wm)
    dw = np.where(ym >= 0, 1.0, -1.0)

    def slope(i):
        # x(y, w) solves F(x, y) = w |w|: dx = (-F_y dy + 2 |w| dw) / F_x.
        return (-fy[i] * dy + 2.0 * np.abs(w[i]) * dw) / fx[i]

    h = np.diff(p)
    z0, z1 = x[:-1], x[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        m0, m1 = slope(np.arange(total)) * h, slope(np.arange(1, total + 1)) * h
    secant = z1 - z0
    # F_x = 0 (g = 0 at a node): the secant instead of an infinite slope.
    m0 = np.where(np.isfinite(m0), m0, secant)
    m1 = np.where(np.isfinite(m1), m1, secant)
    a2 = 3.0 * secant - 2.0 * m0 - m1
    a3 = -2.0 * secant + m0 + m1
    # Packed in one int32 (one gather per point): the count in the low `shift` bits, the first segment above them.
    shift = int(counts.max()).bit_length()
    if int(offsets[-2]) >= 1 << (31 - shift):
        raise ValueError(
            f"inverse_map: the {model.display_name()} model needs {total} table segments, up to {int(counts.max())} in "
            "one cell, more than one int32 can index: use a larger angle_step_deg or fewer cells"
        )
    packed = (offsets[:-1] << shift) | counts
    return packed.astype(np.int32), z0, m0, a2, a3, shift


def clear_map_cache() -> None:
    """Forget the inverse maps built so far (`inverse_map` caches the tables of up to 16 concrete models by value);
    for benchmarks that time a build, and to free their memory."""
    _host_tables.cache_clear()


@functools.lru_cache(maxsize=16)
def _host_tables(model: CoefficientModel, cells: int, angle_step: float) -> tuple[Any, ...]:
    """The tables of a concrete model in the default float dtype, cached by value."""
    with jax.ensure_compile_time_eval():
        canonical = jax.tree.map(
            lambda a: jnp.asarray(a, dtype=float) if jnp.issubdtype(jnp.asarray(a).dtype, jnp.floating) else a, model
        )
        packed, *coefficients, shift = _build_tables(canonical, cells, angle_step)
        dtype = jnp.result_type(float)
        return (jnp.asarray(packed), *(jnp.asarray(c, dtype) for c in coefficients), shift)


class InverseMap(AbstractInverseMap):
    """The inverse thrust map of one propeller as a table, built once by `inverse_map` and reusable by
    `shaft_speed(inverse_map, thrust, v_a)` (`jaxprop.propeller.inverse` docstring, "The inverse by homogeneity").

    By homogeneity the section speed x at the root is `rho_1 Z(p)`, with `w = sign(T) sqrt(|T| / (0.5 rho A))`,
    `rho_1 = |v_a| + |w|` and p in [0, 4] an angle coordinate of the direction of `(v_a, w)` (`1 + w / rho_1` for
    v_a >= 0, `3 - w / rho_1` for v_a < 0). Z is tabulated as a piecewise cubic Hermite interpolant on segments
    whose advance angle changes by at most `angle_step_deg` (uniform in p inside each of the uniform cells, with
    the number of segments per cell chosen from samples uniform in beta), with exact end slopes from the model.

    Fields:
        propeller: the propeller (its parameters carry the derivatives; the tables carry none).
        cells: int32 per cell, `offset << shift | count`: the first segment of the cell and how many it has.
        a0, a1, a2, a3: the cubic `a0 + t (a1 + t (a2 + t a3))` of each segment, t in [0, 1] (dimensionless: x on
            the diamond |v_a| + |w| = 1, in m/s per (m/s)).
        shift: the bit position of the offset in `cells` (static).
        polish: whether one Newton step on `T(n, v_a) = T` follows the table (static; default True).
    """

    propeller: Propeller
    cells: Array
    a0: Array
    a1: Array
    a2: Array
    a3: Array
    shift: int = eqx.field(static=True)
    polish: bool = eqx.field(static=True, default=True)

    @property
    def segments(self) -> int:
        """The number of table segments."""
        return int(self.a0.shape[0])

    def section_speed(self, tau: Array, y: Array) -> Array:
        """x from the table, then (`polish`) one Newton step (`AbstractInverseMap.section_speed`)."""
        return _table_section_speed(self, tau, y)


def inverse_map(
    propeller: Propeller,
    *,
    cells: int = DEFAULT_CELLS,
    angle_step_deg: float = DEFAULT_ANGLE_STEP_DEG,
    polish: bool = True,
) -> InverseMap:
    """The reusable inverse thrust map of `propeller` (see `InverseMap`); `shaft_speed` builds it itself (once per
    distinct model, cached) when given a Propeller.

    Checks the model first (`check_invertible`: refuses non-monotone models and origin smoothing). The model's
    parameters must be concrete. `cells` (a positive multiple of 4) sets the coarse grid and `angle_step_deg` the
    largest change of the advance angle over one segment (degrees; a cell never gets more than 16384 segments, which
    bounds the table where g is nearly 0). With the defaults the bundled fits need 8200 to 41100 segments (0.26 to
    1.3 MB) and a build takes 0.03 to 0.1 s after a first compilation of 1 to 3 s per model kind. `polish=False` skips
    the Newton step: about 1.5 times as fast, and within 2.2e-11 of the thrust terms in float64 (7.3e-7 in float32)
    for the bundled fits instead of rounding (`jaxprop.propeller.inverse` docstring, "The inverse by homogeneity").
    """
    if isinstance(propeller, AbstractInverseMap):
        propeller = propeller.propeller
    check_invertible(propeller)
    if not (isinstance(cells, int) and cells > 0 and cells % 4 == 0):
        raise ValueError(f"inverse_map: cells must be a positive multiple of 4, got {cells!r}")
    if not (np.isfinite(angle_step_deg) and 0 < angle_step_deg <= 10):
        raise ValueError(f"inverse_map: angle_step_deg must be in (0, 10], got {angle_step_deg!r}")
    with jax.ensure_compile_time_eval():  # as in check_invertible: the cache's comparison is concrete
        packed, a0, a1, a2, a3, shift = _host_tables(propeller.model, cells, float(np.deg2rad(angle_step_deg)))
    return InverseMap(propeller, packed, a0, a1, a2, a3, shift, bool(polish))


def _table_section_speed(imap: InverseMap, tau: Array, y: Array) -> Array:
    """x from the table at (tau, y) (one dtype), then optionally one Newton step on F(x, y) = tau."""
    dtype = tau.dtype
    cells = imap.cells.shape[0]
    segments = imap.a0.shape[0]
    w = jnp.sign(tau) * jnp.sqrt(jnp.abs(tau))
    rho = jnp.abs(y) + jnp.abs(w)
    ok = rho > 0
    q = jnp.where(ok, w / jnp.where(ok, rho, 1.0), 0.0)
    # y = -0.0 counts as y >= 0: p = 0 and p = 4 are the same direction (astern bollard), p = 2 ahead bollard.
    p = jnp.where(y >= 0, 1.0 + q, 3.0 - q) * (cells / 4)
    cell = jnp.clip(jnp.floor(p).astype(jnp.int32), 0, cells - 1)  # clipped after the cast: NaN stays in range
    f = p - cell.astype(dtype)
    # One gather for the cell: XLA:CPU recomputes a gather's index chain at every use of its result, so every
    # table value is used once (measured: two int32 tables instead of the packed one cost 1.5x).
    packed = imap.cells[cell]
    count = (packed & ((1 << imap.shift) - 1)).astype(dtype)
    fc = f * count
    j = jnp.minimum(jnp.floor(fc), count - 1.0)
    t = fc - j
    k = jnp.clip((packed >> imap.shift) + j.astype(jnp.int32), 0, segments - 1)
    a0, a1, a2, a3 = (a.astype(dtype) for a in (imap.a0, imap.a1, imap.a2, imap.a3))
    x = rho * (a0[k] + t * (a1[k] + t * (a2[k] + t * a3[k])))
    if imap.polish:
        # One Newton step (forward-mode slope; a forward-difference slope measured no faster): the table's error,
        # about 1e-11 of x, is squared, so the result is at rounding. No step where F_x = 0 (only in the origin disk,
        # where F is 0) or where the step is not finite (F overflowed).
        model = imap.propeller.model
        f_val, f_x = jax.jvp(lambda x: model.scaled_coefficients(x, y)[0], (x,), (jnp.ones_like(x),))
        positive = f_x > 0
        step = jnp.where(positive, (tau - f_val) / jnp.where(positive, f_x, 1.0), 0.0)
        x = jnp.where(jnp.isfinite(step), x + step, x)
    return x
