"""Grids written to files by `jaxprop.analysis.write_grid`, chunk by chunk, with their sizes checked first."""

from __future__ import annotations

import dataclasses
import hashlib
import math
import shutil
import socket
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import IO

import jax
import numpy as np
from jax.sharding import Mesh
from jax.typing import ArrayLike

from ..._core import JsonCodec, atomic_write, discard_folder, temporary_folder
from ...propeller import Propeller
from .._sharding import block, check_mesh, gather, pad_rows, process_stack
from ._kernel import DEFAULT_CHUNK, check_request, chunk_runner, padded

MAX_POINTS = 10**8  # default limit of write_grid's output
MAX_MEMORY = 2 * 1024**3  # default limit of write_grid's working memory, bytes

_COMPONENTS = {0: 1, 1: 3, 2: 7}  # values per quantity and point: value, + gradient (2), + Hessian (4)
_CSV_BYTES_PER_VALUE = 25  # "%.17g" of a float64 with its sign, exponent and comma: at most 25 characters
# Working bytes per chunk point and output value: JAX's output buffer, its NumPy copy and the stacked CSV block or
# memory-map write, with room for the kernel's intermediates (a Hessian by forward-over-reverse keeps a few
# Jacobian-sized tangents per point).
_WORK_FACTOR = 6
_MIN_CHUNK = 1024


def grid_axis(lo: float, hi: float, count: float, name: str = "axis") -> np.ndarray:
    """`count` equally spaced values from `lo` to `hi` (both included), after checking them: finite bounds,
    `count` a whole number >= 1, and `lo < hi` unless `count == 1` (then the axis is `[lo]`). The error names
    `name` (e.g. "--n")."""
    try:
        lo_f, hi_f, count_f = float(lo), float(hi), float(count)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: LO, HI and COUNT must be numbers, got {lo!r}, {hi!r}, {count!r}") from None
    if not (math.isfinite(lo_f) and math.isfinite(hi_f)):
        raise ValueError(f"{name}: the bounds must be finite, got LO = {lo_f}, HI = {hi_f}")
    if not (math.isfinite(count_f) and count_f >= 1 and count_f == int(count_f)):
        raise ValueError(f"{name}: COUNT must be a whole number >= 1, got {count_f:g}")
    if int(count_f) > 1 and not lo_f < hi_f:
        raise ValueError(f"{name}: LO must be < HI (or COUNT 1), got LO = {lo_f}, HI = {hi_f}")
    return np.linspace(lo_f, hi_f, int(count_f))


def _format(path: Path) -> str:
    suffix = path.suffix.lower()
    if suffix not in (".npz", ".csv"):
        raise ValueError(f"{path}: the output file must end in .npz or .csv")
    return suffix[1:]


def _keys(quantities: tuple[str, ...], derivatives: int) -> list[tuple[str, tuple[int, ...]]]:
    """Output arrays and their per-point shapes, in the kernel's order."""
    keys = [(q, ()) for q in quantities]
    if derivatives >= 1:
        keys += [(f"grad_{q}", (2,)) for q in quantities]
    if derivatives >= 2:
        keys += [(f"hess_{q}", (2, 2)) for q in quantities]
    return keys


@dataclasses.dataclass(frozen=True)
class GridEstimate(JsonCodec):
    """Sizes of an n-v_a grid written by `write_grid`, known before anything is computed.

    Fields: `points` (grid points), `values_per_point` (output values per point, the n and v_a columns included),
    `output_bytes` (the arrays as float64: points x values_per_point x 8), `file_bytes` (the file's estimated size:
    the npz is the arrays plus headers, a CSV at most 25 characters a value), `disk_bytes` (what is written to the
    target's folder at the peak: an npz needs its temporary arrays beside the final file), `chunk_points` (points per
    compiled call, after fitting the working set into the memory limit) and `memory_bytes` (the estimated working
    memory of one chunk: what must be held in memory, whatever the grid's size).
    """

    points: int
    values_per_point: int
    output_bytes: int
    file_bytes: int
    disk_bytes: int
    chunk_points: int
    memory_bytes: int


def _gib(x: float) -> str:
    return f"{x / 1024**3:.3g} GiB"


def estimate_grid(
    n_count: int,
    v_a_count: int,
    quantities: Sequence[str] = ("thrust", "torque"),
    derivatives: int = 0,
    fmt: str = "npz",
    chunk_size: int = DEFAULT_CHUNK,
    max_memory: float = MAX_MEMORY,
) -> GridEstimate:
    """Output size and working memory of `write_grid` for an `n_count x v_a_count` grid. The chunk is shrunk
    (to at least 1024 points) until its estimated working memory fits `max_memory`; a ValueError if even that does
    not fit."""
    quantities = check_request(quantities, derivatives, chunk_size)
    if fmt not in ("npz", "csv"):
        raise ValueError(f"fmt must be 'npz' or 'csv', got {fmt!r}")
    points = int(n_count) * int(v_a_count)
    values = 2 + len(quantities) * _COMPONENTS[derivatives]
    output = points * values * 8
    file_bytes = output + 512 * values if fmt == "npz" else points * values * _CSV_BYTES_PER_VALUE
    disk = 2 * file_bytes if fmt == "npz" else file_bytes
    per_point = values * 8 * _WORK_FACTOR + (values * _CSV_BYTES_PER_VALUE * 2 if fmt == "csv" else 0)
    chunk = max(1, min(int(chunk_size), points))
    if chunk * per_point > max_memory:
        chunk = max(min(_MIN_CHUNK, points), int(max_memory // per_point))
    memory = chunk * per_point
    if memory > max_memory:
        raise ValueError(
            f"a chunk of {chunk} points needs about {_gib(memory)} of memory, more than max_memory = {_gib(max_memory)}"
        )
    return GridEstimate(points, values, output, file_bytes, disk, chunk, memory)


@dataclasses.dataclass(frozen=True)
class GridFile(JsonCodec):
    """A grid written by `write_grid`: `path`, `shape` (len(n_axis), len(v_a_axis)), `keys` (the arrays, or the CSV
    columns' stems, n and v_a first), `estimate` (the sizes checked beforehand) and `seconds` (wall time)."""

    path: Path
    shape: tuple[int, int]
    keys: tuple[str, ...]
    estimate: GridEstimate
    seconds: float

    @property
    def points(self) -> int:
        return self.shape[0] * self.shape[1]


def _free_bytes(folder: Path) -> int:
    while not folder.exists() and folder != folder.parent:
        folder = folder.parent
    return shutil.disk_usage(folder).free


def _check_disk(path: Path, est: GridEstimate, what: str) -> None:
    free = _free_bytes(path.parent if str(path.parent) else Path("."))
    if est.disk_bytes > free:
        raise ValueError(f"{path}: the {what} needs about {_gib(est.disk_bytes)} on disk, {_gib(free)} free")


def _checked_axes(n_axis, v_a_axis, max_points, max_memory, what: str) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(max_points, bool) or not isinstance(max_points, int | np.integer) or max_points < 1:
        raise ValueError(f"max_points must be a whole number >= 1, got {max_points!r}")
    if not (isinstance(max_memory, int | float | np.number) and math.isfinite(max_memory) and max_memory > 0):
        raise ValueError(f"max_memory must be a finite number of bytes > 0, got {max_memory!r}")
    n_axis = np.asarray(n_axis, dtype=float)
    v_a_axis = np.asarray(v_a_axis, dtype=float)
    if n_axis.ndim != 1 or v_a_axis.ndim != 1 or not n_axis.size or not v_a_axis.size:
        raise ValueError(f"{what}: n_axis and v_a_axis must be non-empty 1-D arrays")
    if not (np.all(np.isfinite(n_axis)) and np.all(np.isfinite(v_a_axis))):
        raise ValueError(f"{what}: n_axis and v_a_axis must be finite")
    return n_axis, v_a_axis


def write_grid(
    prop: Propeller,
    n_axis: ArrayLike,
    v_a_axis: ArrayLike,
    path: str | Path,
    quantities: Sequence[str] = ("thrust", "torque"),
    derivatives: int = 0,
    chunk_size: int = DEFAULT_CHUNK,
    progress: Callable[[int, int], None] | None = None,
    max_points: int = MAX_POINTS,
    max_memory: float = MAX_MEMORY,
    mesh: Mesh | None = None,
) -> GridFile:
    """Evaluate the n-v_a grid spanned by `n_axis` (rev/s) and `v_a_axis` (m/s) into `path`, chunk by chunk.

    The format follows the suffix. `.npz`: arrays `n`, `v_a` (shape `(len(n_axis), len(v_a_axis))`) and one per
    output of `evaluate_grid` (same names and shapes, the same numbers: the same compiled kernel). `.csv`: a header
    line and one row per point (n major, v_a minor), columns `n, v_a`, each quantity, `grad_<q>_n`, `grad_<q>_v_a`,
    `hess_<q>_n_n`, ..., as `%.17g` (exact float64 round trip).

    Before computing, the grid is refused (ValueError) if it has more than `max_points` points, if one chunk's
    working memory cannot be kept below `max_memory` bytes, or if the target's folder lacks the disk space
    (`estimate_grid`). Memory in use is one chunk; the file appears atomically when complete (an error or an
    interrupt leaves no partial file). `progress(done, total)` is called after every chunk, if given. With a device
    `mesh`, each chunk is split over its devices (as in `evaluate`); in several processes, every process computes
    its slice and only process 0 writes the file.
    """
    start_time = time.perf_counter()
    path = Path(path)
    fmt = _format(path)
    quantities = check_request(quantities, derivatives, chunk_size)
    n_axis, v_a_axis = _checked_axes(n_axis, v_a_axis, max_points, max_memory, "write_grid")
    shape = (int(n_axis.size), int(v_a_axis.size))
    points = shape[0] * shape[1]
    if points > max_points:
        raise ValueError(
            f"the grid has {shape[0]} x {shape[1]} = {points:,} points, more than max_points = {max_points:,} "
            f"(its output alone would be {_gib(points * (2 + len(quantities) * _COMPONENTS[derivatives]) * 8)})"
        )
    est = estimate_grid(shape[0], shape[1], quantities, derivatives, fmt, chunk_size, max_memory)
    _check_disk(path, est, "grid")
    keys = _keys(quantities, derivatives)
    size = est.chunk_points
    run = chunk_runner(prop, quantities, derivatives, None if mesh is None else check_mesh(mesh, "grid"))
    if mesh is not None:
        size = pad_rows(size, mesh)

    def chunks():
        """(start, stop, outputs of the chunk as NumPy arrays trimmed to stop - start) for the whole grid."""
        for begin in range(0, points, size):
            stop = min(begin + size, points)
            index = np.arange(begin, stop)
            n, v = n_axis[index // shape[1]], v_a_axis[index % shape[1]]
            res = run(padded(n, size), padded(v, size))
            out = {k: gather(res[k])[: stop - begin] for k, _ in keys}
            yield begin, stop, n, v, out
            if progress is not None:
                progress(stop, points)

    if jax.process_count() > 1 and jax.process_index() != 0:
        # Several processes: each computes its slice of every chunk (the gather is collective); process 0 writes.
        for _ in chunks():
            pass
        return GridFile(path, shape, ("n", "v_a", *(k for k, _ in keys)), est, time.perf_counter() - start_time)
    if fmt == "csv":
        names = ["n", "v_a"]
        header = ["n", "v_a"]
        for key, per in keys:
            if not per:
                header.append(key)
            else:
                header += [f"{key}_" + "_".join(names[i] for i in idx) for idx in np.ndindex(*per)]

        def write_csv(f: IO[bytes]) -> None:
            f.write((",".join(header) + "\n").encode())
            for _, _, n, v, out in chunks():
                block = np.column_stack([n, v] + [out[k].reshape(len(n), -1) for k, _ in keys])
                np.savetxt(f, block, delimiter=",", fmt="%.17g")

        atomic_write(path, write_csv)
    else:
        tmp = temporary_folder(path)
        try:
            arrays: dict[str, np.memmap] = {}
            arrays["n"] = np.lib.format.open_memmap(tmp / "n.npy", mode="w+", dtype=float, shape=shape)
            arrays["v_a"] = np.lib.format.open_memmap(tmp / "v_a.npy", mode="w+", dtype=float, shape=shape)
            for row in range(shape[0]):
                arrays["n"][row] = n_axis[row]
                arrays["v_a"][row] = v_a_axis
            flat: dict[str, np.ndarray] = {}
            for key, per in keys:
                arrays[key] = np.lib.format.open_memmap(tmp / f"{key}.npy", mode="w+", dtype=float, shape=shape + per)
                flat[key] = arrays[key].reshape(points, *per)
            for begin, stop, _, _, out in chunks():
                for key, _ in keys:
                    flat[key][begin:stop] = out[key]
            for a in arrays.values():
                a.flush()
            # np.savez writes each array into its zip member in buffered pieces (16 MiB), reading the memory maps.
            atomic_write(path, lambda f: np.savez(f, allow_pickle=False, **arrays))  # numeric arrays only
            del arrays, flat
        finally:
            discard_folder(tmp)
    return GridFile(path, shape, ("n", "v_a", *(k for k, _ in keys)), est, time.perf_counter() - start_time)


@dataclasses.dataclass(frozen=True)
class GridPart(JsonCodec):
    """This process's part of an n-v_a grid written by `write_block`: `path`, `shape` (of the whole grid:
    len(n_axis), len(v_a_axis)), `start`, `stop` (the flat, n-major indices of the grid points in this part), `keys`
    (the file's arrays), `estimate` (the part's sizes, checked beforehand) and `seconds` (wall time)."""

    path: Path
    shape: tuple[int, int]
    start: int
    stop: int
    keys: tuple[str, ...]
    estimate: GridEstimate
    seconds: float

    @property
    def points(self) -> int:
        return self.stop - self.start


def _check_distinct_targets(path: Path) -> None:
    """A ValueError in every process if two processes on one host were given the same file: each would silently
    replace the other's part. One all-gather of 8 bytes per process (a hash of the host name and the absolute
    path), before anything is computed."""
    key = hashlib.sha256(f"{socket.gethostname()}\0{path.resolve()}".encode()).digest()[:8]
    keys = process_stack(np.frombuffer(key, dtype=np.uint8))
    if len({bytes(k) for k in keys}) < len(keys):
        raise ValueError(
            f"{path}: several processes on one host would write this same file; give each process its "
            "own path (e.g. with jax.process_index() in the name)"
        )


def write_block(
    prop: Propeller,
    n_axis: ArrayLike,
    v_a_axis: ArrayLike,
    path: str | Path,
    quantities: Sequence[str] = ("thrust", "torque"),
    derivatives: int = 0,
    chunk_size: int = DEFAULT_CHUNK,
    progress: Callable[[int, int], None] | None = None,
    max_points: int = MAX_POINTS,
    max_memory: float = MAX_MEMORY,
    mesh: Mesh | None = None,
) -> GridPart:
    """Write this process's block of the n-v_a grid (`jaxprop.analysis.block` of its flat, n-major points) into its
    own `.npz` file `path`, with no communication between processes: the way to grids too large for one host. Each
    process passes its own path (e.g. `f"grid-{jax.process_index()}.npz"`); with no mesh, or a mesh of one process,
    the part is the whole grid.

    The file holds `start` and `stop` (the flat indices `[start, stop)` of its points; point k is
    `(n_axis[k // len(v_a_axis)], v_a_axis[k % len(v_a_axis)])`), `shape` (the whole grid's), the 1-D arrays `n` and
    `v_a` of its points and one array per output of `evaluate` (first axis: its points). The checks, the memory
    bound and the atomic appearance are those of `write_grid`, applied to the part (`max_points` limits the part's
    points). Two processes on one host given the same path are refused (a ValueError in each) before anything is
    computed.
    """
    start_time = time.perf_counter()
    path = Path(path)
    if _format(path) != "npz":
        raise ValueError(f"{path}: write_block writes .npz files")
    quantities = check_request(quantities, derivatives, chunk_size)
    n_axis, v_a_axis = _checked_axes(n_axis, v_a_axis, max_points, max_memory, "write_block")
    shape = (int(n_axis.size), int(v_a_axis.size))
    points = shape[0] * shape[1]
    if mesh is None:
        start, stop, local = 0, points, None
    else:
        where = block(points, check_mesh(mesh, "grid"))
        start, stop, local = min(where.start, points), min(where.stop, points), where.mesh
        if len(where.starts) > 1:
            _check_distinct_targets(path)
    count = stop - start
    if count > max_points:
        raise ValueError(f"this part of the grid has {count:,} points, more than max_points = {max_points:,}")
    est = estimate_grid(1, max(count, 1), quantities, derivatives, "npz", chunk_size, max_memory)
    _check_disk(path, est, "part")
    keys = _keys(quantities, derivatives)
    size = est.chunk_points if local is None else pad_rows(est.chunk_points, local)
    run = chunk_runner(prop, quantities, derivatives, local)
    tmp = temporary_folder(path)
    try:
        arrays: dict[str, np.ndarray] = {
            "start": np.asarray(start),
            "stop": np.asarray(stop),
            "shape": np.asarray(shape),
        }
        for key, per in (("n", ()), ("v_a", ()), *keys):
            arrays[key] = np.lib.format.open_memmap(tmp / f"{key}.npy", mode="w+", dtype=float, shape=(count, *per))
        for begin in range(start, stop, size):
            end = min(begin + size, stop)
            index = np.arange(begin, end)
            n, v = n_axis[index // shape[1]], v_a_axis[index % shape[1]]
            res = run(padded(n, size), padded(v, size))
            arrays["n"][begin - start : end - start] = n
            arrays["v_a"][begin - start : end - start] = v
            for key, _ in keys:
                arrays[key][begin - start : end - start] = gather(res[key])[: end - begin]
            if progress is not None:
                progress(end - start, count)
        for a in arrays.values():
            if isinstance(a, np.memmap):
                a.flush()
        atomic_write(path, lambda f: np.savez(f, allow_pickle=False, **arrays))  # numeric arrays only
        arrays.clear()  # the memory maps closed before their folder goes
    finally:
        discard_folder(tmp)
    names = ("start", "stop", "shape", "n", "v_a", *(k for k, _ in keys))
    return GridPart(path, shape, start, stop, names, est, time.perf_counter() - start_time)
