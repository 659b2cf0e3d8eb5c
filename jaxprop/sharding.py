"""Scale-out: the point axis of grids and the batch axis of batch fits and bootstraps split over devices.

jaxprop's batch work is data-parallel: every grid point and every data set of `fit_batch` is independent. Given a
1-D device mesh (`device_mesh`), `grid.evaluate`, `grid.evaluate_grid`, `grid.write_grid`, `fitting.fit_batch` and
`fitting.bootstrap` place their leading axis with `NamedSharding(mesh, PartitionSpec("batch"))` (padded to a
multiple of the mesh size) and their model and settings replicated; the same compiled functions then run on every
device on its slice (XLA's SPMD partitioner follows the input shardings), and the results are gathered to the host.
Nothing is communicated between devices during the computation, so the results equal the single-device ones to
rounding (the same operations on the same numbers: in practice bit for bit, tested to 1e-12).

Several processes (hosts, or processes on one machine) work the same way after `jax.distributed.initialize`: the
mesh spans every process's devices (`jax.devices()`), every process runs the same program on the same host inputs,
and `gather` collects the slices of all processes (`multihost_utils.process_allgather`). On CPU the processes talk
through gloo; `docs/scale-out.md` has the launch commands.

On this project's reference machine one XLA:CPU device already uses both cores, so splitting one process into
several devices (`XLA_FLAGS=--xla_force_host_platform_device_count=N`) buys no speed there: the gain is on hosts with
several accelerators, or several machines.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import jax
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

__all__ = ["AXIS", "device_mesh", "gather", "pad_rows", "put_rows", "replicate"]

#: The name of the mesh axis that the batch (or point) axis is split over.
AXIS = "batch"


def device_mesh(devices: Sequence[jax.Device] | str | None = None) -> Mesh:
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
        raise ValueError(f"{what}: mesh must be a 1-D jax.sharding.Mesh with axis {AXIS!r} (jaxprop.sharding."
                         f"device_mesh()), got {mesh!r}")  # fmt: skip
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


def gather(x: Any) -> np.ndarray:
    """A (possibly sharded, possibly multi-process) array as one host array, the same in every process."""
    if isinstance(x, jax.Array) and not x.is_fully_addressable:
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.process_allgather(x, tiled=True))
    return np.asarray(x)
