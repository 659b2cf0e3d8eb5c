"""Scale-out: the point axis of grids and the batch axis of batch fits and bootstraps split over devices.

jaxprop's batch work is data-parallel: every grid point and every data set of `fit_batch` is independent. Given a 1-D
device mesh (`device_mesh`), `grid.evaluate`, `grid.evaluate_grid`, `grid.evaluate_block`, `grid.summary`,
`grid.write_grid`, `grid.write_block`, `fitting.fit_batch` and `fitting.bootstrap` place their leading axis with
`NamedSharding(mesh, PartitionSpec("batch"))` (padded to a multiple of the mesh size) and their model and settings
replicated; the same compiled functions then run on every device on its slice (XLA's SPMD partitioner follows the input
shardings), and the results are copied to the host. Nothing is communicated between devices during the computation
(except inside `summary`'s reductions), so the results equal the single-device ones to rounding (the same operations on
the same numbers: in practice bit for bit, tested to 1e-12).

Several processes (hosts, or processes on one machine) join with `jax.distributed.initialize`; the mesh then spans
every process's devices (`jax.devices()`) and every process runs the same program on the same host inputs. Each
process takes its own contiguous block of the axis (`block`: the rows its devices hold under the sharding) and works
on it with its own devices only, as if it were alone, so that nothing waits on another process while it computes;
the blocks meet once, when the results are gathered (`gather_rows`, `process_stack`: one all-gather). `write_grid`
is the exception: it splits every chunk over the whole mesh and gathers it (`gather`), so that process 0 can write
the file in order. On CPU the processes talk through gloo; `docs/scale-out.md` has the launch commands.

On this project's reference machine one XLA:CPU device already uses both cores for the grid kernels, so splitting one
process into several devices (`XLA_FLAGS=--xla_force_host_platform_device_count=N`) buys them no speed there (the
README's "Scale-out" has the measurements): the gain is on hosts with several accelerators, or several machines.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from .._core import JsonCodec

__all__ = [
    "AXIS",
    "Block",
    "block",
    "device_mesh",
    "gather",
    "gather_rows",
    "pad_rows",
    "process_stack",
    "put_rows",
    "replicate",
]

#: The name of the mesh axis that the batch (or point) axis is split over.
AXIS = "batch"


# jax: `jax.Device` is the class of jaxlib's compiled _jax module, which ships no stub, so pyright sees a variable.
def device_mesh(devices: Sequence[jax.Device] | str | None = None) -> Mesh:  # pyright: ignore[reportInvalidTypeForm]
    """A 1-D mesh with axis `AXIS` over `devices`: a sequence of devices, "all" (every device of every process,
    `jax.devices()`; also the default) or "local" (this process's devices)."""
    if devices is None or devices == "all":
        chosen = jax.devices()
    elif devices == "local":
        chosen = jax.local_devices()
    elif isinstance(devices, str):
        raise ValueError(f"device_mesh: devices must be 'all', 'local' or a sequence of devices, got {devices!r}")
    else:
        chosen = list(devices)
        if not chosen or not all(isinstance(d, jax.Device) for d in chosen):
            raise ValueError("device_mesh: devices must be a non-empty sequence of jax devices")
        if len(set(chosen)) != len(chosen):
            raise ValueError("device_mesh: a device is listed twice")
    return Mesh(np.asarray(chosen, dtype=object), (AXIS,))


def check_mesh(mesh: Any, what: str) -> Mesh:
    """`mesh` if it is a 1-D `Mesh` with axis `AXIS`; otherwise a ValueError naming `what`."""
    if not isinstance(mesh, Mesh) or mesh.axis_names != (AXIS,):
        raise ValueError(
            f"{what}: mesh must be a 1-D jax.sharding.Mesh with axis {AXIS!r} (jaxprop.analysis."
            f"device_mesh()), got {mesh!r}"
        )
    return mesh


def pad_rows(count: int, mesh: Mesh) -> int:
    """The smallest multiple of the mesh size that holds `count` rows (at least one row per device)."""
    size = int(mesh.size)
    return max(size, size * math.ceil(count / size))


def put_rows(tree: Any, mesh: Mesh) -> Any:
    """Every array leaf of `tree` (host arrays, the same in every process) placed with its leading axis split over
    the mesh. The leading size must be a multiple of the mesh size (`pad_rows`)."""
    sharding = NamedSharding(mesh, PartitionSpec(AXIS))

    single = jax.process_count() == 1

    def put(leaf):
        x = np.asarray(leaf)
        if x.ndim == 0 or x.shape[0] % mesh.size:
            raise ValueError(f"put_rows: a leading axis of {x.shape[:1]} cannot be split over {mesh.size} devices")
        # One process: a direct transfer of each slice; several: each process builds its own slices.
        if single:
            return jax.device_put(x, sharding)
        return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])

    return jax.tree.map(put, tree)


def replicate(tree: Any, mesh: Mesh) -> Any:
    """Every array leaf of `tree` replicated on every device of the mesh (from host values, the same in every
    process); other leaves unchanged."""
    sharding = NamedSharding(mesh, PartitionSpec())

    def put(leaf):
        if not isinstance(leaf, jax.Array | np.ndarray | np.generic):
            return leaf
        x = np.asarray(leaf)
        return jax.make_array_from_callback(x.shape, sharding, lambda index: x[index])

    return jax.tree.map(put, tree)


@dataclasses.dataclass(frozen=True)
class Block(JsonCodec):
    """This process's share of a batch axis split over a mesh.

    - `rows`: the padded length of the axis (a multiple of the mesh size, `pad_rows`);
    - `start`, `stop`: the contiguous rows `[start, stop)` of the padded axis that this process's devices hold;
    - `starts`: the first row of every process's block, by process index (all blocks have `stop - start` rows);
    - `mesh`: the mesh of this process's devices only, over which the block is split.

    Work on a block needs no communication between processes: they meet only when the results are gathered
    (`gather_rows`).
    """

    rows: int
    start: int
    stop: int
    starts: tuple[int, ...]
    mesh: Mesh = dataclasses.field(metadata={"json": False})  # written as its size, `local_devices`

    json_computed = ("local_devices",)

    def json_extra(self) -> dict[str, Any]:
        return {"local_devices": int(self.mesh.size)}


def block(count: int, mesh: Mesh) -> Block:
    """The block of `count` rows (padded to `pad_rows(count, mesh)`) that this process's devices hold under
    `NamedSharding(mesh, PartitionSpec(AXIS))`.

    Every process's devices must form one contiguous run of the mesh (as in `jax.devices()`, which lists them by
    process) and every process must hold the same number of them: otherwise a ValueError."""
    rows = pad_rows(count, mesh)
    per_device = rows // int(mesh.size)
    devices = list(mesh.devices.flat)
    owners = [d.process_index for d in devices]
    positions: dict[int, list[int]] = {}
    for i, owner in enumerate(owners):
        positions.setdefault(owner, []).append(i)
    sizes = {len(p) for p in positions.values()}
    if len(sizes) != 1 or any(p != list(range(p[0], p[0] + len(p))) for p in positions.values()):
        raise ValueError(
            "the mesh must hold the same number of devices of every process, each process's devices "
            "next to each other (as jax.devices() lists them)"
        )
    me = jax.process_index()
    if len(positions) > 1 and len(positions) != jax.process_count():
        raise ValueError(
            f"the mesh spans {len(positions)} of {jax.process_count()} processes: it must hold the "
            "devices of this process only, or of every process"
        )
    if me not in positions:
        raise ValueError(f"the mesh holds no device of this process (process {me})")
    mine = positions[me]
    local = Mesh(np.asarray([devices[i] for i in mine], dtype=object), (AXIS,))
    starts = tuple(positions[p][0] * per_device for p in sorted(positions))
    return Block(rows, mine[0] * per_device, (mine[-1] + 1) * per_device, starts, local)


def gather_rows(local: Any, where: Block) -> Any:
    """Every process's block of each array leaf of `local` (host arrays of `where.stop - where.start` rows)
    assembled into the whole padded axis of `where.rows` rows, the same in every process: one collective per call
    when there are several processes, none with one."""
    if len(where.starts) == 1:
        return jax.tree.map(np.asarray, local)
    stacked = process_stack(local)
    width = where.stop - where.start

    def assemble(parts):
        parts = np.asarray(parts)
        out = np.empty((where.rows, *parts.shape[2:]), dtype=parts.dtype)
        for part, first in zip(parts, where.starts, strict=True):
            out[first : first + width] = part
        return out

    return jax.tree.map(assemble, stacked)


def process_stack(tree: Any) -> Any:
    """Every array leaf of `tree` (host arrays of the same shape in every process) stacked over the processes by
    process index (a new leading axis), the same in every process: one all-gather of the whole tree with several
    processes, a leading axis of 1 with one."""
    tree = jax.tree.map(np.asarray, tree)
    if jax.process_count() == 1:
        return jax.tree.map(lambda x: x[None], tree)
    from jax.experimental import multihost_utils

    return jax.tree.map(np.asarray, multihost_utils.process_allgather(tree, tiled=False))


def gather(x: Any) -> np.ndarray:
    """A (possibly sharded, possibly multi-process) array as one host array, the same in every process."""
    if isinstance(x, jax.Array) and not x.is_fully_addressable:
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.process_allgather(x, tiled=True))
    return np.asarray(x)
