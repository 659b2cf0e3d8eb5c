"""Large single calls (`benchmarks/bench.py --large-calls`): L-model thrust and torque, float64, at 10^6, 10^7 and
10^8 points per call, through the paths a user takes, beside the C export and the streaming roofline.

Paths, each timed per call with the outputs of the call dropped before the next (as a user's loop does):

- `jit`: the user's own `jax.jit(lambda n, v: prop.thrust_torque(n, v))`, fresh outputs every call;
- `batch`: `prop.thrust_torque_batch(n, v, out)`, the previous call's outputs donated;
- `grid`: `jaxprop.analysis.evaluate(prop, n, v)` on NumPy inputs, NumPy outputs (chunked, bounded memory);
- `grid_out`: the same with `out=` the previous call's result (its arrays written in place);
- `c`: the C export (`jaxprop.export.generate_c`, gcc -O3, one thread) through ctypes into preallocated NumPy
  outputs;
- `roof_fresh`, `roof_donated`: the streaming roofline (read two arrays, write two: a fused multiply-add), with
  fresh and with donated outputs;
- `jit_hugetlb`: the user's `jit` again, in a fresh process started with `GLIBC_TUNABLES=glibc.malloc.hugetlb=1`
  (glibc then asks for transparent huge pages on its mmapped chunks: one fault per 2 MiB instead of per 4 KiB).

The number of threads XLA:CPU splits each fused loop over (`outer_dimension_partitions` in the compiled HLO of the
user's `jit`) is recorded per size.

Besides the rate, the minor page faults per call (`getrusage` before and after, the median over the repeats): the
measured cause of the drop of fresh outputs above 10^6 points. The sizes are interleaved within each repeat (and
the paths within each size), every call of a size repeated `inner` times; the rate is the minimum time over all.
"""

from __future__ import annotations

import ctypes
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np

import jaxprop as jp
from jaxprop.analysis import evaluate
from jaxprop.data import atomic_write_text
from jaxprop.export import generate_c

PATHS = ("jit", "batch", "grid", "grid_out", "c", "roof_fresh", "roof_donated", "jit_hugetlb")
BEGIN, END = "<!-- large_calls: begin (written by benchmarks/bench.py --large-calls) -->", "<!-- large_calls: end -->"


def _minor_faults() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_minflt


def _c_library(prop, folder: str):
    """The C export of `prop` compiled with gcc -O3 into a shared library, its array function typed; None without
    gcc."""
    gcc = shutil.which("gcc")
    if gcc is None:
        return None
    header, source = generate_c(prop, prefix="bench")
    Path(folder, "bench.h").write_text(header)
    Path(folder, "bench.c").write_text(source)
    lib_path = str(Path(folder, "libbench.so"))
    subprocess.run(
        [gcc, "-O3", "-std=c99", "-shared", "-fPIC", "-o", lib_path, str(Path(folder, "bench.c")), "-lm"],
        check=True,
        capture_output=True,
    )
    lib = ctypes.CDLL(lib_path)
    pointer = ctypes.POINTER(ctypes.c_double)
    lib.bench_thrust_torque_array.argtypes = [ctypes.c_size_t, pointer, pointer, pointer, pointer, pointer]
    lib.bench_thrust_torque_array.restype = None
    return lib


_HUGETLB = """
import json, resource, sys, time
import jax
jax.config.update("jax_enable_x64", True)
import numpy as np
import jaxprop as jp
prop = jp.Propeller(jp.LModel.paper(), 0.1)
f = jax.jit(lambda n, v: prop.thrust_torque(n, v))
sizes, repeats = json.loads(sys.argv[1]), int(sys.argv[2])
args = {}
for size in sizes:
    rng = np.random.default_rng(0)
    args[size] = (jax.device_put(rng.uniform(-30, 30, size)), jax.device_put(rng.uniform(-2, 2, size)))
    jax.block_until_ready(f(*args[size]))
times, faults = {s: [] for s in sizes}, {s: [] for s in sizes}
for _ in range(repeats):
    for size in sizes:
        for _ in range(max(1, min(sizes) * 10 // size)):
            before, t = resource.getrusage(resource.RUSAGE_SELF).ru_minflt, time.perf_counter()
            jax.block_until_ready(f(*args[size]))
            times[size].append(time.perf_counter() - t)
            faults[size].append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(json.dumps({s: [s / min(times[s]), float(np.median(faults[s]))] for s in sizes}))
"""


def _hugetlb(sizes: list[int], repeats: int) -> dict[int, tuple[float, float]]:
    """Rate and median faults per call of the user's jit in a fresh process with glibc's huge-page tunable."""
    env = dict(os.environ, GLIBC_TUNABLES="glibc.malloc.hugetlb=1")
    run = subprocess.run(
        [sys.executable, "-c", _HUGETLB, json.dumps(sizes), str(repeats)],
        env=env,
        check=True,
        capture_output=True,
        text=True,
    )
    return {int(k): (v[0], v[1]) for k, v in json.loads(run.stdout.strip().splitlines()[-1]).items()}


def _partitions(jitted, n, v) -> int:
    """The largest number of parts XLA:CPU splits a fused loop of the compiled call into (1: one thread)."""
    found = re.findall(r'outer_dimension_partitions":\["(\d+)"', jitted.lower(n, v).compile().as_text())
    return max((int(x) for x in found), default=1)


def large_calls(sizes: list[int], repeats: int) -> dict:
    """Rates (points/s) and minor faults per call of every path at every size; ratios to the same path's rate at
    the smallest size."""
    prop = jp.Propeller(jp.LModel.paper(), 0.1)
    user_jit = jax.jit(lambda n, v: prop.thrust_torque(n, v))
    roof = jax.jit(lambda n, v: (n * 1.5 + v, v * 0.5 - n))
    roof_donated = jax.jit(lambda n, v, out: (n * 1.5 + v, v * 0.5 - n), donate_argnums=2, keep_unused=True)
    with tempfile.TemporaryDirectory() as folder:
        lib = _c_library(prop, folder)
        calls: dict[int, dict] = {}
        for size in sizes:
            rng = np.random.default_rng(0)
            n_np, v_np = rng.uniform(-30, 30, size), rng.uniform(-2, 2, size)
            n, v = jax.device_put(n_np), jax.device_put(v_np)
            state = {"batch": prop.thrust_torque_batch(n, v), "roof": roof(n, v), "grid": evaluate(prop, n_np, v_np)}
            t_c, q_c = np.empty(size), np.empty(size)
            pointer = ctypes.POINTER(ctypes.c_double)
            c_args = [size, *(a.ctypes.data_as(pointer) for a in (n_np, v_np, t_c, q_c)), None]

            def batch(n=n, v=v, state=state):
                state["batch"] = jax.block_until_ready(prop.thrust_torque_batch(n, v, state["batch"]))

            def donated(n=n, v=v, state=state):
                state["roof"] = jax.block_until_ready(roof_donated(n, v, state["roof"]))

            paths = {
                "jit": lambda n=n, v=v: jax.block_until_ready(user_jit(n, v)),
                "batch": batch,
                "grid": lambda n=n_np, v=v_np: evaluate(prop, n, v),
                "grid_out": lambda n=n_np, v=v_np, state=state: evaluate(prop, n, v, out=state["grid"]),
                "roof_fresh": lambda n=n, v=v: jax.block_until_ready(roof(n, v)),
                "roof_donated": donated,
            }
            if lib is not None:
                paths["c"] = lambda a=c_args: lib.bench_thrust_torque_array(*a)
            # Agreement: the donated path with the user's jit (the same kernel: bit for bit), the C export with it
            # to rounding.
            ref_t = np.asarray(user_jit(n, v)[0])
            same = bool(np.array_equal(np.asarray(state["batch"][0]), ref_t))
            if lib is not None:
                lib.bench_thrust_torque_array(*c_args)
            c_err = float(np.max(np.abs(t_c - ref_t)) / np.max(np.abs(ref_t))) if lib is not None else float("nan")
            del ref_t
            for fn in paths.values():
                fn()  # warm-up: compilation, first touch of the donated and preallocated buffers
            calls[size] = {
                "paths": paths,
                "batch_equals_jit": same,
                "c_max_rel_diff": c_err,
                "threads": _partitions(user_jit, n, v),
            }
        times = {(s, k): [] for s in sizes for k in calls[s]["paths"]}
        faults = {(s, k): [] for s in sizes for k in calls[s]["paths"]}
        inner = {s: max(1, min(sizes) * 10 // s) for s in sizes}
        for _ in range(repeats):
            for size in sizes:
                for key, fn in calls[size]["paths"].items():
                    for _ in range(inner[size]):
                        before, t = _minor_faults(), time.perf_counter()
                        fn()
                        times[size, key].append(time.perf_counter() - t)
                        faults[size, key].append(_minor_faults() - before)
        rows = []
        for size in sizes:
            row = {
                "points": size,
                "batch_equals_jit": calls[size]["batch_equals_jit"],
                "c_max_rel_diff_vs_jit": calls[size]["c_max_rel_diff"],
                "xla_loop_partitions": calls[size]["threads"],
            }
            for key in calls[size]["paths"]:
                row[f"{key}_points_per_s"] = size / min(times[size, key])
                row[f"{key}_minor_faults_per_call"] = float(np.median(faults[size, key]))
            rows.append(row)
        del calls, state
        for row, (rate, faults_per_call) in zip(rows, _hugetlb(sizes, repeats).values(), strict=True):
            row["jit_hugetlb_points_per_s"], row["jit_hugetlb_minor_faults_per_call"] = rate, faults_per_call
        for row in rows:
            for key in PATHS:
                if f"{key}_points_per_s" in row:
                    row[f"{key}_vs_smallest"] = row[f"{key}_points_per_s"] / rows[0][f"{key}_points_per_s"]
            print("  " + _line(row), flush=True)
    return {
        "model": "L",
        "dtype": "float64",
        "output_pages": {s: 2 * s * 8 // 4096 for s in sizes},
        "rows": rows,
        "repeats": repeats,
    }


def _line(row: dict) -> str:
    parts = [f"{row['points']:>11,}"]
    for key in PATHS:
        if f"{key}_points_per_s" in row:
            rate, faults = row[f"{key}_points_per_s"] / 1e6, row[f"{key}_minor_faults_per_call"]
            parts.append(f"{key} {rate:.0f} M/s ({faults:.0f} faults)")
    return ", ".join(parts)


def markdown(result: dict, machine: dict) -> str:
    """The table of docs/performance.md's "Large single calls" block."""
    rows = result["rows"]
    smallest = f"10^{round(np.log10(rows[0]['points']))}"
    lines = [
        BEGIN,
        f"L-model, float64, million points per second (in brackets: minor page faults per call; the rate as a "
        f"fraction of the same path's at {smallest}), minimum of {result['repeats']} interleaved repeats, one run "
        f"(jax {machine['jax']}, {machine['cpus']} cores), stored in [docs/bench.json](bench.json) (`large_calls`):",
        "",
        "| points | user's `jax.jit(prop.thrust_torque)` | `prop.thrust_torque_batch` (donated) | `analysis.evaluate` "
        "| `analysis.evaluate(..., out=)` | C export (gcc -O3, 1 thread) | roofline, fresh | roofline, donated "
        "| user's `jit`, `GLIBC_TUNABLES=glibc.malloc.hugetlb=1` | XLA threads per loop |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for row in rows:
        cells = [f"10^{round(np.log10(row['points']))}"]
        for key in PATHS:
            if f"{key}_points_per_s" not in row:
                cells.append("n/a")
                continue
            rate, faults = row[f"{key}_points_per_s"] / 1e6, row[f"{key}_minor_faults_per_call"]
            cells.append(f"{rate:.0f} ({faults:.0f} f, {100 * row[f'{key}_vs_smallest']:.0f} %)")
        cells.append(str(row["xla_loop_partitions"]))
        lines.append("| " + " | ".join(cells) + " |")
    first = rows[0]["jit_points_per_s"]
    shares = ", ".join(
        f"{100 * r['batch_points_per_s'] / first:.0f} % at 10^{round(np.log10(r['points']))}" for r in rows[1:]
    )
    lines += ["", f"`thrust_torque_batch` against the user's `jit` at {smallest} (the target: >= 80 %): {shares}."]
    lines.append(END)
    return "\n".join(lines)


def write_docs(result: dict, machine: dict, docs: Path, bench_json: Path) -> None:
    """Replace the block between the markers in `docs` and the `large_calls` entry of `bench_json` (the rest of
    that file, from the full run, is kept)."""
    text = docs.read_text()
    pattern = re.compile(re.escape(BEGIN) + r".*?" + re.escape(END), re.S)
    if not pattern.search(text):
        raise ValueError(f"{docs}: no large_calls block (markers {BEGIN!r} ... {END!r})")
    atomic_write_text(docs, pattern.sub(lambda _: markdown(result, machine), text))
    stored = json.loads(bench_json.read_text()) if bench_json.exists() else {}
    stored["large_calls"] = {"machine": machine, **result}
    atomic_write_text(bench_json, json.dumps(stored, indent=2) + "\n")
    print(f"wrote {docs} and the large_calls entry of {bench_json}")
