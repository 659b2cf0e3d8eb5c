"""Batch evaluation of a propeller over point sets, n-v_a grids and beta-v_a grids, in bounded memory.

Quantities: `thrust` (N), `torque` (N m), `power` (shaft power 2 pi n Q, W), `efficiency` (T v_a / (Q omega)).
With `derivatives=1` each comes with its gradient with respect to (n, v_a) (last axis: d/dn, d/dv_a); with
`derivatives=2` also its Hessian (last two axes). Points are processed in chunks of `chunk_size` by one compiled
kernel, so that the memory in use is that of the outputs plus one chunk; `summary` reduces each chunk as it goes and
needs no output arrays at all (10^8 points in a few hundred MiB).

`write_grid` evaluates an n-v_a grid straight into a file (`.npz` or `.csv`), chunk by chunk: it estimates the
output size and the working memory first and refuses grids beyond `max_points` or `max_memory` with a clear
ValueError, streams each chunk to disk (CSV rows; `.npz` arrays through `.npy` memory maps in a temporary folder
beside the target), and lets the final file appear atomically (`jaxprop.data.atomic_write`).

Every function takes an optional device `mesh` (`jaxprop.analysis.device_mesh`): the points are split over its
devices. When the mesh spans several processes (`jax.distributed`), each process computes its own contiguous block
of the points on its own devices without any communication (`evaluate_block` returns just that block, `write_block`
writes it into the process's own file); `evaluate` then gathers the blocks once at the end, `summary` gathers only
each process's partial sums.
"""

from ._evaluate import (
    GridBlock as GridBlock,
    beta_va_points as beta_va_points,
    evaluate as evaluate,
    evaluate_block as evaluate_block,
    evaluate_grid as evaluate_grid,
    summary as summary,
)
from ._files import (
    GridEstimate as GridEstimate,
    GridFile as GridFile,
    GridPart as GridPart,
    estimate_grid as estimate_grid,
    grid_axis as grid_axis,
    write_block as write_block,
    write_grid as write_grid,
)
from ._kernel import QUANTITIES as QUANTITIES, grid_chunk as grid_chunk

__all__ = [
    "QUANTITIES",
    "GridBlock",
    "GridEstimate",
    "GridFile",
    "GridPart",
    "beta_va_points",
    "estimate_grid",
    "evaluate",
    "evaluate_block",
    "evaluate_grid",
    "grid_axis",
    "grid_chunk",
    "summary",
    "write_block",
    "write_grid",
]
