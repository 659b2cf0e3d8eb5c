"""Scale-out benchmark: grid throughput and batch-fit time against the number of devices and processes, in one run.

    .venv/bin/python benchmarks/scale_bench.py [--points 10000000] [--smoke] [--out docs/scale_bench.json]

Every configuration runs in its own subprocess (the device count and the process group are fixed when JAX starts):

* one process with 1, 2 and 4 forced host devices (`XLA_FLAGS=--xla_force_host_platform_device_count=N`), both
  cores, against the same process's single-device run: `grid.evaluate` of the L-model (thrust and torque at
  `--points` random points, gathered to the host), `grid.evaluate_block`, `grid.summary` of a square n-v_a grid of
  about as many points, and `fit_batch` of 8 of the four-quadrant sets (L-model, paper defaults);
* one process pinned to one core (`taskset -c 0`, a mesh of its one device) against two processes pinned to one core
  each, joined by `jax.distributed` on 127.0.0.1 (gloo), the mesh over both: the same four calls. `evaluate_block`
  keeps each process's block where it is; `summary` gathers four numbers per quantity; `evaluate` gathers every
  block to every process; `fit_batch` gathers each penalty stage's solutions, and every process prepares and
  reports all the fits.

Reported: the best of `--repeat` timed runs after a warm-up (compilation excluded), points per second, the ratios
against the baseline of the same kind measured in the same run, and the memory per device of a grid chunk and of the
batch fit's solver call (XLA's statistics of the compiled per-device program: arguments, outputs and temporaries).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CHUNK = 1 << 20
FITS = 8  # four-quadrant sets in the batch fit


def device_bytes(jitted, *call_args) -> int:
    """XLA's memory statistics of the compiled program that runs on each device (under a sharding: one device's
    share): its arguments, outputs and temporaries, in bytes."""
    compiled = jitted.lower(*call_args).compile()
    stats = getattr(compiled, "compiled", compiled).memory_analysis()  # equinox wraps jax's Compiled
    return int(stats.argument_size_in_bytes + stats.output_size_in_bytes + stats.temp_size_in_bytes)


def grid_memory(prop, n, v, mesh) -> int:
    """Per-device memory of one grid chunk (CHUNK points) as `grid.evaluate` runs it."""
    import jax

    from jaxprop.analysis import block, grid_chunk, put_rows, replicate

    quantities = ("thrust", "torque")
    if mesh is None:
        points = jax.device_put(n[:CHUNK]), jax.device_put(v[:CHUNK])
        return device_bytes(grid_chunk, prop, *points, quantities, 0)
    local = block(len(n), mesh).mesh  # each process runs its chunks on its own devices
    points = put_rows((n[:CHUNK], v[:CHUNK]), local)
    return device_bytes(grid_chunk, replicate(prop, local), *points, quantities, 0)


def fit_memory(sets, mesh) -> int:
    """Per-device memory of the batched solver call of `fit_batch(sets, mesh=mesh)`, lowered from the same stacked
    problem (`fitting.batch_problem`) at the first penalty weight."""
    import numpy as np

    import jaxprop as jp
    from jaxprop import fitting

    rows = None if mesh is None else jp.analysis.pad_rows(len(sets), mesh)
    problem = fitting.batch_problem(sets, rows=rows)
    call = (problem.starts, problem.data, problem.settings, np.asarray(fitting.PENALTY_WEIGHTS[0]))
    if mesh is not None:
        local = jp.analysis.block(len(problem.pick), mesh).mesh
        call = (*jp.analysis.put_rows(call[:3], local), jp.analysis.replicate(call[3], local))
    return device_bytes(fitting.solve_batch, *call)


def worker(args: argparse.Namespace) -> None:
    import jax

    jax.config.update("jax_enable_x64", True)
    if args.process is not None:
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
        jax.distributed.initialize(
            f"127.0.0.1:{args.port}", num_processes=2, process_id=args.process, initialization_timeout=120
        )
    import numpy as np

    import jaxprop as jp
    from jaxprop import analysis as grid
    from jaxprop.analysis import device_mesh

    prop = jp.Propeller(jp.LModel.paper(), 0.2)
    rng = np.random.default_rng(0)
    n, v = rng.uniform(-40.0, 40.0, args.points), rng.uniform(-4.0, 4.0, args.points)
    mesh = device_mesh() if (jax.device_count() > 1 or args.mesh) else None

    def timed(f):
        f()  # warm-up: compilation
        best = float("inf")
        for _ in range(args.repeat):
            t = time.perf_counter()
            f()
            best = min(best, time.perf_counter() - t)
        return best

    # The summary's grid: about as many points as the point set, generated inside the kernel.
    side = round(args.points**0.5)
    n_axis, v_axis = np.linspace(-40.0, 40.0, side), np.linspace(-4.0, 4.0, side)
    report = {"devices": jax.device_count(), "processes": jax.process_count()}
    report["grid_s"] = timed(lambda: grid.evaluate(prop, n, v, chunk_size=CHUNK, mesh=mesh))
    report["block_s"] = timed(lambda: grid.evaluate_block(prop, n, v, chunk_size=CHUNK, mesh=mesh))
    report["summary_s"] = timed(lambda: grid.summary(prop, n_axis, v_axis, chunk_size=CHUNK, mesh=mesh))
    report["summary_points"] = side * side
    if mesh is not None and args.process is None:
        report["grid_single_s"] = timed(lambda: grid.evaluate(prop, n, v, chunk_size=CHUNK))
        report["summary_single_s"] = timed(lambda: grid.summary(prop, n_axis, v_axis, chunk_size=CHUNK))
    report["grid_bytes_per_device"] = grid_memory(prop, n, v, mesh)
    if args.fits:
        entries = jp.data.catalogue()
        corrected = {e.base for e in entries if e.corrected}
        names = [e.name for e in entries if e.kind == "fourier" and (e.corrected or e.base not in corrected)][:FITS]
        sets = [jp.resolve(name) for name in names]
        report["fit_s"] = timed(lambda: jp.fit_batch(sets, mesh=mesh))
        report["fit_bytes_per_device"] = fit_memory(sets, mesh)
        if mesh is not None and args.process is None:
            report["fit_single_s"] = timed(lambda: jp.fit_batch(sets))
    if args.process is not None:
        jax.distributed.shutdown()
    print(json.dumps(report), flush=True)


def run(argv: list[str], env: dict[str, str], pin: str | None = None) -> subprocess.Popen:
    prefix = ["taskset", "-c", pin] if pin is not None and shutil.which("taskset") else []
    env = {**os.environ, "JAX_PLATFORMS": "cpu", **env}
    command = [*prefix, sys.executable, __file__, "--worker", *argv]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)


def result(procs: list[subprocess.Popen], timeout: float) -> list[dict]:
    try:
        outs = [p.communicate(timeout=timeout) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    for p, (_, err) in zip(procs, outs, strict=True):
        if p.returncode != 0:
            raise SystemExit(f"scale_bench.py: a worker failed:\n{err[-2000:]}")
    return [json.loads(out.strip().splitlines()[-1]) for out, _ in outs]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--points", type=int, default=10_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--smoke", action="store_true", help="tiny sizes, one repeat, no fits: keeps the script working"
    )
    parser.add_argument("--out", default=None, help="write the JSON report here")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--process", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--port", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--fits", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--mesh", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(args)
        return 0
    points, repeat = (20_000, 1) if args.smoke else (args.points, args.repeat)
    common = ["--points", str(points), "--repeat", str(repeat)] + ([] if args.smoke else ["--fits"])
    report: dict = {"points": points, "devices": {}, "processes": {}}
    for count in (1, 2, 4):
        flags = {"XLA_FLAGS": f"--xla_force_host_platform_device_count={count}"}
        (r,) = result([run([*common, "--mesh"], flags)], 1800)
        report["devices"][count] = r
        print(
            f"{count} device(s), both cores: grid {points / r['grid_s'] / 1e6:.1f} M points/s"
            + (f" ({r['grid_single_s'] / r['grid_s']:.2f}x the single-device run)" if "grid_single_s" in r else "")
            + (f"; fit_batch ({FITS} sets) {r['fit_s']:.2f} s" if "fit_s" in r else ""),
            flush=True,
        )
    (one,) = result([run([*common, "--mesh"], {}, pin="0")], 1800)
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = str(s.getsockname()[1])
    two = result([run([*common, "--process", str(i), "--port", port], {}, pin=str(i)) for i in range(2)], 1800)
    report["processes"] = {"1": one, "2": two[0], "2_other": two[1]}
    # The group's time is its slower process's.
    keys = ("grid_s", "block_s", "summary_s") + (("fit_s",) if "fit_s" in one else ())
    speedup = {key: one[key] / max(r[key] for r in two) for key in keys}
    for key, what in (
        ("block_s", "evaluate_block (each process its block, no communication)"),
        ("summary_s", "summary (partial sums gathered)"),
        ("grid_s", "evaluate (blocks gathered to every process)"),
    ):
        rate = points / max(r[key] for r in two) / 1e6
        print(
            f"{what}: 1 process on 1 core {points / one[key] / 1e6:.1f} M points/s; 2 processes on 1 core each "
            f"{rate:.1f} M points/s ({speedup[key]:.2f}x)",
            flush=True,
        )
    if "fit_s" in one:
        print(
            f"fit_batch ({FITS} sets): 1 process on 1 core {one['fit_s']:.2f} s; 2 processes on 1 core each "
            f"{max(r['fit_s'] for r in two):.2f} s ({speedup['fit_s']:.2f}x)",
            flush=True,
        )
    report["two_process_speedup"] = {key.removesuffix("_s"): value for key, value in speedup.items()}
    if args.out:
        from jaxprop.data import atomic_write_text

        atomic_write_text(Path(args.out), json.dumps(report, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
