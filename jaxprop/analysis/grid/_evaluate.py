"""Batch evaluation in memory: point sets, n-v_a and beta-v_a grids, a process's block, and summaries reduced chunk by
chunk (`jaxprop.analysis.grid` docstring)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec
from jax.typing import ArrayLike

from ..._core import BLADE_SPEED_FACTOR, Handedness, JsonCodec, rotation_sign
from ...propeller import Propeller
from .._sharding import AXIS, block, check_mesh, gather_rows, process_stack, replicate
from ._kernel import DEFAULT_CHUNK, check_request, sharded_rows

__all__ = ["GridBlock", "beta_va_points", "evaluate", "evaluate_block", "evaluate_grid", "summary"]


def _flat_points(
    n: ArrayLike | Sequence[float], v_a: ArrayLike | Sequence[float], dtype: Any
) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
    dtype = jnp.zeros(0, dtype=dtype or float).dtype
    n_b, v_b = np.broadcast_arrays(np.asarray(n, dtype=dtype), np.asarray(v_a, dtype=dtype))
    return n_b.shape, n_b.reshape(-1), v_b.reshape(-1)


def evaluate(
    prop: Propeller,
    n: ArrayLike | Sequence[float],
    v_a: ArrayLike | Sequence[float],
    quantities: Sequence[str] = ("thrust", "torque"),
    derivatives: int = 0,
    chunk_size: int = DEFAULT_CHUNK,
    dtype: Any = None,
    mesh: Mesh | None = None,
    out: dict[str, np.ndarray] | None = None,
) -> dict[str, np.ndarray]:
    """Evaluate `quantities` (and their derivatives) at the points `(n, v_a)` (any broadcastable shapes).

    Returns NumPy arrays of the broadcast shape (plus `(2,)` for gradients, `(2, 2)` for Hessians), keyed by the
    quantity name, `grad_<name>` and `hess_<name>`. The result equals point-wise evaluation: chunking changes nothing.
    `dtype` defaults to JAX's default float (float64 with x64 enabled).

    `out`: None, or the result of an earlier call of the same shapes (any dict of writeable C-contiguous arrays with
    exactly these names, shapes and dtype): the values are written into its arrays, which are returned. For
    repeated calls of 10^7 points and more: fresh outputs page-fault on first touch, every call (docs/performance.md,
    "Large single calls"); reused ones do not.

    With a device `mesh` (`jaxprop.analysis.device_mesh`) every chunk is split over its devices (the chunk size
    rounded up to a multiple of the device count); the result is the same. If the mesh spans several processes,
    every process must pass the same points: each computes its block of them (`evaluate_block`) and the blocks are
    gathered once, so that every process returns the whole result.
    """
    quantities = check_request(quantities, derivatives, chunk_size)
    shape, flat_n, flat_v = _flat_points(n, v_a, dtype)
    total = flat_n.size
    rows = None if out is None else _output_rows(out, shape, flat_n.dtype, quantities, derivatives)
    if total == 0:
        return {q: np.empty(shape, dtype=flat_n.dtype) for q in quantities} if out is None else out
    res, where = sharded_rows(prop, flat_n, flat_v, quantities, derivatives, chunk_size, mesh, rows)
    if out is not None:
        return out
    if where is not None:
        res = {k: v[:total] for k, v in gather_rows(res, where).items()}
    return {k: v.reshape(shape + v.shape[1:]) for k, v in res.items()}


def _output_rows(out, shape, dtype, quantities, derivatives) -> dict[str, np.ndarray]:
    """The arrays of `out` as flat row views (name -> array of `prod(shape)` rows), after checking them."""
    trailing: dict[str, tuple[int, ...]] = {q: () for q in quantities}
    if derivatives >= 1:
        trailing.update({f"grad_{q}": (2,) for q in quantities})
    if derivatives >= 2:
        trailing.update({f"hess_{q}": (2, 2) for q in quantities})
    if not isinstance(out, dict) or set(out) != set(trailing):
        got = sorted(out) if isinstance(out, dict) else type(out).__name__
        raise ValueError(f"out: expected a dict with the names {sorted(trailing)}, got {got}")
    rows = {}
    for key, extra in trailing.items():
        a = out[key]
        want = tuple(shape) + extra
        if not isinstance(a, np.ndarray) or a.shape != want or a.dtype != dtype:
            described = f"{a.shape} {a.dtype}" if isinstance(a, np.ndarray) else type(a).__name__
            raise ValueError(f"out[{key!r}]: expected a NumPy array of shape {want} and dtype {dtype}, got {described}")
        if not (a.flags.c_contiguous and a.flags.writeable):
            raise ValueError(f"out[{key!r}]: must be C-contiguous and writeable")
        rows[key] = a.reshape((-1, *extra))  # a view: C-contiguous
    return rows


@dataclasses.dataclass(frozen=True)
class GridBlock(JsonCodec):
    """This process's share of an evaluation split over processes (`evaluate_block`).

    - `shape`: the broadcast shape of all the points (of every process);
    - `start`, `stop`: the flat (C-order) indices `[start, stop)` of the points this process computed (the whole
      range with one process or no mesh; possibly empty for the last processes when there are fewer points than
      devices);
    - `values`: name -> array of `stop - start` rows (plus `(2,)` for gradients, `(2, 2)` for Hessians), the same
      names and numbers as `evaluate` gives at those points.
    """

    shape: tuple[int, ...]
    start: int
    stop: int
    values: dict[str, np.ndarray]


def evaluate_block(
    prop: Propeller,
    n: ArrayLike,
    v_a: ArrayLike,
    quantities: Sequence[str] = ("thrust", "torque"),
    derivatives: int = 0,
    chunk_size: int = DEFAULT_CHUNK,
    dtype: Any = None,
    mesh: Mesh | None = None,
) -> GridBlock:
    """`evaluate` without the final gather: this process's block of the points only, computed on this process's
    devices of `mesh` with no communication between processes (for work that stays on each host: its own file, its
    own reduction). Every process passes the same points; with no mesh, or a mesh of one process, the block is all
    of them."""
    quantities = check_request(quantities, derivatives, chunk_size)
    shape, flat_n, flat_v = _flat_points(n, v_a, dtype)
    total = flat_n.size
    if total == 0:
        return GridBlock(shape, 0, 0, {q: np.empty(0, dtype=flat_n.dtype) for q in quantities})
    out, where = sharded_rows(prop, flat_n, flat_v, quantities, derivatives, chunk_size, mesh)
    if where is None:
        return GridBlock(shape, 0, total, out)
    start, stop = min(where.start, total), min(where.stop, total)
    return GridBlock(shape, start, stop, {k: v[: stop - start] for k, v in out.items()})


def evaluate_grid(
    prop: Propeller,
    n_axis: ArrayLike,
    v_a_axis: ArrayLike,
    quantities: Sequence[str] = ("thrust", "torque"),
    derivatives: int = 0,
    chunk_size: int = DEFAULT_CHUNK,
    mesh: Mesh | None = None,
) -> dict[str, np.ndarray]:
    """Evaluate on the n-v_a grid spanned by two 1-D axes: outputs of shape `(len(n_axis), len(v_a_axis), ...)`
    (`mesh`: as for `evaluate`)."""
    n_axis = np.asarray(n_axis, dtype=float)
    v_a_axis = np.asarray(v_a_axis, dtype=float)
    if n_axis.ndim != 1 or v_a_axis.ndim != 1:
        raise ValueError("evaluate_grid: n_axis and v_a_axis must be 1-D")
    return evaluate(prop, n_axis[:, None], v_a_axis[None, :], quantities, derivatives, chunk_size, mesh=mesh)


def beta_va_points(beta: ArrayLike, v_a: ArrayLike, diameter: float, handedness: Handedness = "right"):
    """The shaft speeds `n` (rev/s) at which a propeller of diameter D sees advance angle beta (radians) at advance
    speed v_a (m/s): `n = s v_a / (0.7 pi D tan(beta))` (s = +1 right-handed, -1 left-handed), broadcast over a
    beta-v_a grid. Returns `(n, v_a)` arrays.

    Every beta is reached at every v_a != 0 except beta = 0 and 180 deg (v_a = 0 only) and a beta whose sign of
    sin(beta) differs from that of v_a; such pairs raise a ValueError that names them.
    """
    beta_b, v_b = np.broadcast_arrays(np.asarray(beta, dtype=float), np.asarray(v_a, dtype=float))
    sin_b, cos_b = np.sin(beta_b), np.cos(beta_b)
    sign = rotation_sign(handedness)
    ok = (np.abs(sin_b) > 1e-12) & (np.sign(sin_b) == np.sign(v_b))
    if not np.all(ok):
        i = np.unravel_index(int(np.argmin(ok)), ok.shape)
        raise ValueError(
            f"beta_va_points: beta = {np.rad2deg(beta_b[i]):.3f} deg is not reached at v_a = {v_b[i]} m/s "
            "(beta in (0, 180) deg needs v_a > 0, beta in (180, 360) deg needs v_a < 0)"
        )
    return sign * v_b * cos_b / (BLADE_SPEED_FACTOR * diameter * sin_b), v_b


@eqx.filter_jit
def _chunk_summary(prop, n_axis, v_a_axis, start, stop, size, quantities, sharding):
    """Summary statistics of the flat grid indices `[start, min(start + size, stop))` of the n-v_a grid, with the
    points generated from their flat index (no input arrays for the whole grid). With a `sharding`, the indices are
    split over its devices and XLA partitions the work and the reductions after them."""
    index = start + jnp.arange(size)
    if sharding is not None:
        index = jax.lax.with_sharding_constraint(index, sharding)
    valid = index < stop
    safe = jnp.where(valid, index, 0)
    n = n_axis[safe // v_a_axis.shape[0]]
    v_a = v_a_axis[safe % v_a_axis.shape[0]]
    out = {}
    for q in quantities:
        value = getattr(prop, q)(n, v_a)
        finite = jnp.isfinite(value) & valid
        out[q] = jnp.stack(
            [
                jnp.min(jnp.where(finite, value, jnp.inf)),
                jnp.max(jnp.where(finite, value, -jnp.inf)),
                jnp.sum(jnp.where(finite, value, 0.0)),
                jnp.sum(valid & ~jnp.isfinite(value)).astype(value.dtype),
            ]
        )
    return out


def _combine(parts: np.ndarray) -> np.ndarray:
    """(min, max, sum, non-finite count) rows combined into one."""
    return np.array([parts[:, 0].min(), parts[:, 1].max(), parts[:, 2].sum(), parts[:, 3].sum()])


def summary(
    prop: Propeller,
    n_axis: ArrayLike,
    v_a_axis: ArrayLike,
    quantities: Sequence[str] = ("thrust", "torque"),
    chunk_size: int = 1 << 20,
    mesh: Mesh | None = None,
) -> dict[str, dict[str, float]]:
    """Min, max, mean and the count of non-finite values of each quantity over the n-v_a grid, reduced chunk by
    chunk: memory independent of the grid size (the grid's points are generated inside the kernel).

    With a device `mesh`, every chunk is split over this process's devices of it (XLA partitions the kernel and its
    reductions); with a mesh over several processes, each process reduces its own block of the grid and only the
    partial results (four numbers per quantity and process) are gathered. The mean may differ from the unsharded one
    by rounding (sums in another order)."""
    quantities = check_request(quantities, 0, chunk_size)
    n_host = np.asarray(n_axis, dtype=float)
    v_host = np.asarray(v_a_axis, dtype=float)
    total = int(n_host.size) * int(v_host.size)
    if total >= 2**31 and not jax.config.read("jax_enable_x64"):
        raise ValueError(
            f"summary: {total:,} points need 64-bit indices: enable jax_enable_x64 (at most 2^31 - 1 points without)"
        )
    several = False  # processes whose partial sums are gathered at the end
    if mesh is None:
        start, stop, sharding, devices = 0, total, None, 1
        n_dev, v_dev = jnp.asarray(n_host), jnp.asarray(v_host)
    else:
        where = block(total, check_mesh(mesh, "summary"))
        several = len(where.starts) > 1
        start, stop, devices = min(where.start, total), min(where.stop, total), int(where.mesh.size)
        sharding = NamedSharding(where.mesh, PartitionSpec(AXIS))
        n_dev, v_dev = replicate((n_host, v_host), where.mesh)
    # The chunk: at most `chunk_size` rounded up to a multiple of the device count, at most the block.
    size = devices * -(-max(1, min(chunk_size, stop - start)) // devices)
    parts: dict[str, list] = {q: [] for q in quantities}
    for begin in range(start, stop, size):
        res = _chunk_summary(prop, n_dev, v_dev, jnp.asarray(begin), jnp.asarray(stop), size, quantities, sharding)
        for q in quantities:
            parts[q].append(np.asarray(res[q]))
    local = {q: _combine(np.array(p)) if p else np.array([np.inf, -np.inf, 0.0, 0.0]) for q, p in parts.items()}
    if several:
        local = {q: _combine(stacked) for q, stacked in process_stack(local).items()}
    out = {}
    for q, (lo, hi, s, bad) in local.items():
        bad = int(bad)
        out[q] = {
            "min": float(lo),
            "max": float(hi),
            "mean": float(s) / max(total - bad, 1),
            "non_finite": bad,
            "points": total,
        }
    return out
