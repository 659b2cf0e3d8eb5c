"""Batch evaluation of a propeller over point sets, n-v_a grids and beta-v_a grids, in bounded memory.

Quantities: `thrust` (N), `torque` (N m), `power` (shaft power 2 pi n Q, W), `efficiency` (T v_a / (Q omega)).
With `derivatives=1` each comes with its gradient with respect to (n, v_a) (last axis: d/dn, d/dv_a); with
`derivatives=2` also its Hessian (last two axes). Points are processed in chunks of `chunk_size` by one compiled
kernel, so that the memory in use is that of the outputs plus one chunk; `summary` reduces each chunk as it goes and
needs no output arrays at all (10^8 points in a few hundred MiB).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ._conventions import BLADE_SPEED_FACTOR
from .propeller import Propeller

__all__ = ["QUANTITIES", "beta_va_points", "evaluate", "evaluate_grid", "summary"]

QUANTITIES = ("thrust", "torque", "power", "efficiency")
DEFAULT_CHUNK = 1 << 18


def _scalar_function(prop: Propeller, quantity: str) -> Callable[[jax.Array], jax.Array]:
    if quantity not in QUANTITIES:
        raise ValueError(f"unknown quantity {quantity!r}; expected one of {', '.join(QUANTITIES)}")
    method = getattr(prop, quantity)
    return lambda x: method(x[0], x[1])


def _kernel(prop: Propeller, quantities: tuple[str, ...], derivatives: int):
    """(n, v_a) of one chunk -> dict of outputs, vectorised over the chunk."""

    # All requested quantities are differentiated together as one vector function, with at least two components:
    # measured on XLA:CPU, a vmapped Hessian of a single scalar through the Fourier series' custom JVP takes ~30 s
    # to compile, the same Hessian of a 2-vector ~2 s.
    names = quantities if len(quantities) > 1 else quantities * 2

    def vector(x):
        return jnp.stack([_scalar_function(prop, q)(x) for q in names])

    def point(x):
        values = vector(x)
        out = {q: values[i] for i, q in enumerate(quantities)}
        if derivatives >= 1:
            jac = jax.jacrev(vector)(x)
            out.update({f"grad_{q}": jac[i] for i, q in enumerate(quantities)})
        if derivatives >= 2:
            hess = jax.hessian(vector)(x)
            out.update({f"hess_{q}": hess[i] for i, q in enumerate(quantities)})
        return out

    def chunk(n, v_a):
        if derivatives == 0:
            # Plain broadcasting: one fused elementwise kernel, no per-point stacking.
            return {q: getattr(prop, q)(n, v_a) for q in quantities}
        return jax.vmap(point)(jnp.stack([n, v_a], axis=-1))

    return chunk


@eqx.filter_jit
def _run_chunk(prop, n, v_a, quantities, derivatives):
    return _kernel(prop, quantities, derivatives)(n, v_a)


def _check(quantities: Sequence[str], derivatives: int, chunk_size: int) -> tuple[str, ...]:
    quantities = tuple(quantities)
    for q in quantities:
        if q not in QUANTITIES:
            raise ValueError(f"unknown quantity {q!r}; expected one of {', '.join(QUANTITIES)}")
    if derivatives not in (0, 1, 2):
        raise ValueError(f"derivatives must be 0, 1 or 2, got {derivatives}")
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    return quantities


def _chunks(total: int, chunk_size: int):
    for start in range(0, total, chunk_size):
        yield start, min(start + chunk_size, total)


def _padded(x: np.ndarray, size: int) -> np.ndarray:
    """Pad the last chunk to the full chunk size (repeat its last point) so that one compilation serves all."""
    if x.shape[0] == size:
        return x
    return np.concatenate([x, np.repeat(x[-1:], size - x.shape[0], axis=0)])


def evaluate(
    prop: Propeller,
    n: ArrayLike,
    v_a: ArrayLike,
    quantities: Sequence[str] = ("thrust", "torque"),
    derivatives: int = 0,
    chunk_size: int = DEFAULT_CHUNK,
    dtype: Any = None,
) -> dict[str, np.ndarray]:
    """Evaluate `quantities` (and their derivatives) at the points `(n, v_a)` (any broadcastable shapes).

    Returns NumPy arrays of the broadcast shape (plus `(2,)` for gradients, `(2, 2)` for Hessians), keyed by the
    quantity name, `grad_<name>` and `hess_<name>`. The result equals point-wise evaluation: chunking changes nothing.
    `dtype` defaults to JAX's default float (float64 with x64 enabled).
    """
    quantities = _check(quantities, derivatives, chunk_size)
    dtype = jnp.zeros(0, dtype=dtype or float).dtype
    n_b, v_b = np.broadcast_arrays(np.asarray(n, dtype=dtype), np.asarray(v_a, dtype=dtype))
    shape = n_b.shape
    flat_n, flat_v = n_b.reshape(-1), v_b.reshape(-1)
    total = flat_n.size
    out: dict[str, np.ndarray] = {}
    size = min(chunk_size, max(total, 1))
    for start, stop in _chunks(total, size):
        res = _run_chunk(prop, _padded(flat_n[start:stop], size), _padded(flat_v[start:stop], size), quantities,
                         derivatives)  # fmt: skip
        for key, value in res.items():
            value = np.asarray(value)
            if key not in out:
                out[key] = np.empty((total, *value.shape[1:]), dtype=value.dtype)
            out[key][start:stop] = value[: stop - start]
    if total == 0:
        return {q: np.empty(shape, dtype=dtype) for q in quantities}
    return {k: v.reshape(shape + v.shape[1:]) for k, v in out.items()}


def evaluate_grid(
    prop: Propeller,
    n_axis: ArrayLike,
    v_a_axis: ArrayLike,
    quantities: Sequence[str] = ("thrust", "torque"),
    derivatives: int = 0,
    chunk_size: int = DEFAULT_CHUNK,
) -> dict[str, np.ndarray]:
    """Evaluate on the n-v_a grid spanned by two 1-D axes: outputs of shape `(len(n_axis), len(v_a_axis), ...)`."""
    n_axis = np.asarray(n_axis, dtype=float)
    v_a_axis = np.asarray(v_a_axis, dtype=float)
    if n_axis.ndim != 1 or v_a_axis.ndim != 1:
        raise ValueError("evaluate_grid: n_axis and v_a_axis must be 1-D")
    return evaluate(prop, n_axis[:, None], v_a_axis[None, :], quantities, derivatives, chunk_size)


def beta_va_points(beta: ArrayLike, v_a: ArrayLike, diameter: float, handedness: str = "right"):
    """The shaft speeds `n` (rev/s) at which a propeller of diameter D sees advance angle beta (radians) at advance
    speed v_a (m/s): `n = s v_a / (0.7 pi D tan(beta))` (s = +1 right-handed, -1 left-handed), broadcast over a
    beta-v_a grid. Returns `(n, v_a)` arrays.

    Every beta is reached at every v_a != 0 except beta = 0 and 180 deg (v_a = 0 only) and a beta whose sign of
    sin(beta) differs from that of v_a; such pairs raise a ValueError that names them.
    """
    beta_b, v_b = np.broadcast_arrays(np.asarray(beta, dtype=float), np.asarray(v_a, dtype=float))
    sin_b, cos_b = np.sin(beta_b), np.cos(beta_b)
    sign = 1.0 if handedness == "right" else -1.0
    ok = (np.abs(sin_b) > 1e-12) & (np.sign(sin_b) == np.sign(v_b))
    if not np.all(ok):
        i = np.unravel_index(int(np.argmin(ok)), ok.shape)
        raise ValueError(
            f"beta_va_points: beta = {np.rad2deg(beta_b[i]):.3f} deg is not reached at v_a = {v_b[i]} m/s "
            "(beta in (0, 180) deg needs v_a > 0, beta in (180, 360) deg needs v_a < 0)"
        )
    return sign * v_b * cos_b / (BLADE_SPEED_FACTOR * diameter * sin_b), v_b


@eqx.filter_jit
def _chunk_summary(prop, n_axis, v_a_axis, start, size, quantities):
    """Summary statistics of one chunk of the n-v_a grid, with the points generated from their flat index (no input
    arrays for the whole grid)."""
    index = start + jnp.arange(size)
    total = n_axis.shape[0] * v_a_axis.shape[0]
    valid = index < total
    safe = jnp.where(valid, index, 0)
    n = n_axis[safe // v_a_axis.shape[0]]
    v_a = v_a_axis[safe % v_a_axis.shape[0]]
    out = {}
    for q in quantities:
        value = getattr(prop, q)(n, v_a)
        finite = jnp.isfinite(value) & valid
        out[q] = (
            jnp.min(jnp.where(finite, value, jnp.inf)),
            jnp.max(jnp.where(finite, value, -jnp.inf)),
            jnp.sum(jnp.where(finite, value, 0.0)),
            jnp.sum(valid & ~jnp.isfinite(value)),
        )
    return out


def summary(
    prop: Propeller,
    n_axis: ArrayLike,
    v_a_axis: ArrayLike,
    quantities: Sequence[str] = ("thrust", "torque"),
    chunk_size: int = 1 << 20,
) -> dict[str, dict[str, float]]:
    """Min, max, mean and the count of non-finite values of each quantity over the n-v_a grid, reduced chunk by
    chunk: memory independent of the grid size (the grid's points are generated inside the kernel)."""
    quantities = _check(quantities, 0, chunk_size)
    n_axis = jnp.asarray(n_axis, dtype=float)
    v_a_axis = jnp.asarray(v_a_axis, dtype=float)
    total = int(n_axis.shape[0]) * int(v_a_axis.shape[0])
    acc = {q: [np.inf, -np.inf, 0.0, 0] for q in quantities}
    for start in range(0, total, chunk_size):
        res = _chunk_summary(prop, n_axis, v_a_axis, jnp.asarray(start), chunk_size, quantities)
        for q, (lo, hi, s, bad) in res.items():
            a = acc[q]
            a[0], a[1] = min(a[0], float(lo)), max(a[1], float(hi))
            a[2] += float(s)
            a[3] += int(bad)
    return {
        q: {"min": a[0], "max": a[1], "mean": a[2] / max(total - a[3], 1), "non_finite": a[3], "points": total}
        for q, a in acc.items()
    }
