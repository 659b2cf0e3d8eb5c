"""The compiled kernels behind `jaxprop.analysis.grid`, and the chunked (and sharded) loop that drives them.

One kernel evaluates the requested quantities (and their derivatives) on one chunk of points; `evaluate_rows` runs
it over any number of points chunk by chunk, on the default device or split over a device mesh. With a mesh that
spans several processes, each process computes only its own block of the points on its own devices
(`jaxprop.analysis.block`): nothing is communicated until the caller gathers the blocks.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh

from ...propeller import Propeller
from .._sharding import Block, block, check_mesh, put_rows, replicate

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
def grid_chunk(prop, n, v_a, quantities, derivatives):
    """One compiled chunk of a grid: the `quantities` (and `derivatives`) of `prop` at the points `(n, v_a)` (rev/s,
    m/s), as `evaluate` runs it chunk by chunk; public for benchmarks that read its compiled memory statistics."""
    return _kernel(prop, quantities, derivatives)(n, v_a)


def check_request(quantities: Sequence[str], derivatives: int, chunk_size: int) -> tuple[str, ...]:
    quantities = tuple(quantities)
    for q in quantities:
        if q not in QUANTITIES:
            raise ValueError(f"unknown quantity {q!r}; expected one of {', '.join(QUANTITIES)}")
    if derivatives not in (0, 1, 2):
        raise ValueError(f"derivatives must be 0, 1 or 2, got {derivatives}")
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    return quantities


def padded(x: np.ndarray, size: int) -> np.ndarray:
    """Pad the last chunk to the full chunk size (repeat its last point) so that one compilation serves all."""
    if x.shape[0] == size:
        return x
    if x.shape[0] == 0:
        return np.zeros((size, *x.shape[1:]), dtype=x.dtype)
    return np.concatenate([x, np.repeat(x[-1:], size - x.shape[0], axis=0)])


def chunk_runner(prop: Propeller, quantities: tuple[str, ...], derivatives: int, mesh: Mesh | None):
    """`(n, v_a) -> outputs` of one chunk: on the default device, or split over `mesh` (the model replicated)."""
    if mesh is None:
        # An explicit transfer, as on a mesh: it is dispatched asynchronously like the kernel after it.
        return lambda n, v_a: grid_chunk(prop, jax.device_put(n), jax.device_put(v_a), quantities, derivatives)
    shared = replicate(prop, mesh)

    def run(n: np.ndarray, v_a: np.ndarray):
        n_rows, v_a_rows = put_rows((n, v_a), mesh)
        return grid_chunk(shared, n_rows, v_a_rows, quantities, derivatives)

    return run


def evaluate_rows(
    run: Callable[[np.ndarray, np.ndarray], dict[str, jax.Array]],
    n: np.ndarray,
    v_a: np.ndarray,
    size: int,
    out: dict[str, np.ndarray] | None = None,
) -> dict[str, np.ndarray]:
    """`run` over the 1-D points `(n, v_a)` in chunks of `size` (the last one padded), the outputs as host arrays
    of `len(n)` rows: new ones, or the arrays of `out` (name -> array of `len(n)` rows, checked by the caller),
    written in place. The next chunk is dispatched before the previous chunk's outputs are copied to the host: JAX
    dispatches asynchronously, so the copy overlaps the computation."""
    total = int(n.shape[0])
    out = {} if out is None else dict(out)

    def store(begin: int, stop: int, res: dict[str, jax.Array]) -> None:
        for key, value in res.items():
            if key not in out:
                out[key] = np.empty((total, *value.shape[1:]), dtype=value.dtype)
            # Each device's rows are copied straight into place: assembling the sharded array on the host first
            # would copy them twice (measured: +1 ms per MiB-sized chunk on two devices, 10 % of the kernel).
            seen = set()
            for shard in value.addressable_shards:
                rows = shard.index[0] if shard.index else slice(None)
                first, last, _ = rows.indices(size)
                if first in seen:  # a replicated output: every device holds the same rows
                    continue
                seen.add(first)
                last = min(last, stop - begin)
                if last > first:
                    out[key][begin + first : begin + last] = np.asarray(shard.data)[: last - first]

    pending = None
    for begin in range(0, total, size):
        stop = min(begin + size, total)
        res = run(padded(n[begin:stop], size), padded(v_a[begin:stop], size))
        if pending is not None:
            store(*pending)
        pending = (begin, stop, res)
    if pending is not None:
        store(*pending)
    return out


def sharded_rows(
    prop: Propeller,
    n: np.ndarray,
    v_a: np.ndarray,
    quantities: tuple[str, ...],
    derivatives: int,
    chunk_size: int,
    mesh: Mesh | None,
    out: dict[str, np.ndarray] | None = None,
) -> tuple[dict[str, np.ndarray], Block | None]:
    """The outputs at this process's rows of the 1-D points `(n, v_a)`, and the block they form (written into the
    arrays of `out`, of `len(n)` rows each, if given: without a mesh or with a mesh of one process only).

    Without a mesh: every row, computed on the default device, and no block. With a mesh of one process: every row,
    each chunk split over the mesh. With a mesh over several processes: the `block.stop - block.start` rows of this
    process's block (`jaxprop.analysis.block` of `len(n)` rows; past the last point, the padding repeats it), so that
    every process's block has the same shape for the gather.
    """
    total = int(n.shape[0])
    if mesh is None:
        run = chunk_runner(prop, quantities, derivatives, None)
        return evaluate_rows(run, n, v_a, min(chunk_size, max(total, 1)), out), None
    where = block(total, check_mesh(mesh, "grid"))
    if out is not None and len(where.starts) > 1:
        raise ValueError("out: not with a mesh over several processes (each computes only its block)")
    if len(where.starts) == 1:
        # One process: no padding of the whole point set (a copy of it); the last chunk is padded as usual.
        mine_n, mine_v = n, v_a
    else:
        mine_n = padded(n[where.start : min(where.stop, total)], where.stop - where.start)
        mine_v = padded(v_a[where.start : min(where.stop, total)], where.stop - where.start)
    devices = int(where.mesh.size)
    # The chunk: at most `chunk_size` (rounded up to a multiple of the local device count), at most the rows.
    size = devices * -(-max(1, min(chunk_size, mine_n.shape[0])) // devices)
    run = chunk_runner(prop, quantities, derivatives, where.mesh)
    return evaluate_rows(run, mine_n, mine_v, size, out), where
