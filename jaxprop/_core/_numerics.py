"""Small numerical helpers shared by the modules (autodiff-safe divisions)."""

from __future__ import annotations

from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

#: The one array type of the library's annotations (a JAX array; `jax.typing.ArrayLike` for what a function accepts,
#: `ArrayLike | Sequence[float]` where it converts its argument itself and so takes a list of numbers too).
Array = jax.Array


def is_host_value(*values) -> bool:
    """True if every value is a Python number or a NumPy array/scalar: concrete numbers on the host, which NumPy
    computes without dispatching (and compiling) one JAX operation each."""
    return all(isinstance(v, (int, float, np.ndarray, np.generic)) and not isinstance(v, bool) for v in values)


def float_array(value: ArrayLike | Sequence[float]) -> jnp.ndarray:
    """`jnp.asarray(value, dtype=float)`, but a host number goes through NumPy and `jax.device_put`: a JAX conversion
    of a concrete value would compile a program of its own (`convert_element_type`, or `stage` for `jnp.asarray`
    of a NumPy array), once per shape."""
    if is_host_value(value):
        return jax.device_put(np.asarray(value, dtype=jnp.result_type(float)))
    return jnp.asarray(value, dtype=float)


def safe_ratio(num: ArrayLike, den: ArrayLike) -> jnp.ndarray:
    """`num / den`, with the IEEE limit `+-inf` (sign of num) where `den == 0` and 0 where both are 0.

    The double `where` keeps the division away from 0 so that gradients at those points are 0, not NaN.
    """
    if is_host_value(num, den):  # on the host, NumPy: no JAX dispatch (and no compilation) per operation
        num, den = np.asarray(num, dtype=float), np.asarray(den, dtype=float)
        zero = den == 0
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):  # both branches of `where` are computed
            ratio = num / np.where(zero, 1.0, den)
            limit = np.where(num == 0, 0.0, np.sign(num) * np.inf)
        return np.where(zero, limit, ratio)  # pyright: ignore[reportReturnType]
    num = jnp.asarray(num)
    den = jnp.asarray(den)
    zero = den == 0
    ratio = num / jnp.where(zero, 1.0, den)
    limit = jnp.where(num == 0, 0.0, jnp.sign(num) * jnp.inf)
    return jnp.where(zero, limit, ratio)


def parabolic_vertex(y0: float, y1: float, y2: float) -> tuple[float, float]:
    """Vertex of the parabola through three equally spaced samples with the middle one largest: its offset from
    the middle sample (in sample spacings, within [-1/2, 1/2]) and its value. `(0, y1)` where the samples do not
    curve downwards or are not finite (no refinement)."""
    curvature = y0 - 2.0 * y1 + y2
    if not (np.isfinite(curvature) and curvature < 0):
        return 0.0, float(y1)
    offset = 0.5 * (y0 - y2) / curvature
    return float(offset), float(y1 - 0.25 * (y0 - y2) * offset)


def zero_crossings(x: np.ndarray | Sequence[float], values: np.ndarray | Sequence[float]) -> np.ndarray:
    """Abscissae, ascending, where sampled `values` are zero on the closed interval [x[0], x[-1]]: each sample that is
    exactly 0 (counted once, also at either end), and each strict sign change between neighbouring samples, placed
    by linear interpolation. NaN samples are never zeros and break no crossing into two. `x` ascending."""
    x = np.asarray(x, dtype=float)
    values = np.asarray(values, dtype=float)
    exact = x[values == 0]
    s = np.sign(values)
    idx = np.flatnonzero(s[:-1] * s[1:] < 0)
    between = x[idx] - values[idx] * (x[idx + 1] - x[idx]) / (values[idx + 1] - values[idx])
    return np.sort(np.concatenate([exact, between]))
