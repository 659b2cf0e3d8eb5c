"""The O-model's kernel against this machine's compute bound (issue #25, item 5).

    .venv/bin/python benchmarks/kernel_bench.py [--quick | --smoke] [--json docs/kernel_bench.json] [--doc]

1. The compute bound: a plain FMA loop (benchmarks/fma_peak.c, compiled here with gcc -O3 -march=native -fopenmp)
   gives the peak FMA rate in GFLOP/s for float64 and float32, on one core and on all cores; with the vector width
   (AVX2: 4 float64 / 8 float32 lanes) and 2 FMA ports it also gives the clock the loop ran at.
2. Flops per point of `Propeller.thrust_torque` for the 30-harmonic O-model (B4-70 P/D 1.4), counted two ways:
   in the traced program (jaxpr: every add, subtract, multiply, divide, sqrt on the point arrays; an FMA is a
   multiply and an add, 2 flops) and in XLA's optimised HLO (the same operations inside every fusion, so work
   XLA duplicates into several fusions counts each time). Also the fusion count, whether XLA splits the fusions
   over threads (`outer_dimension_partitions`) and the transcendental calls.
3. Points per second of the current kernel (blocked Clenshaw, `jaxprop.models.fourier_series`) against the kernel
   it replaced (the angle-addition harmonics summed term by term, re-created here from
   `jaxprop.models.angle_harmonics`) at 10^6 and 10^7 points, float64 and float32, the two interleaved with the FMA
   loop in the same run (minimum time over repeats). The fraction of the bound is
   `points/s x flops/point / peak GFLOP/s (all cores)`.

`--doc` rewrites the block between `<!-- okernel:begin -->` and `<!-- okernel:end -->` in docs/performance.md.
Not a test: no timing is asserted anywhere.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import jaxprop as jp
from jaxprop.data import atomic_write_text
from jaxprop.models import angle_harmonics

ROOT = Path(__file__).resolve().parent.parent
BEGIN, END = "<!-- okernel:begin -->", "<!-- okernel:end -->"
LANES = {"float64": 4, "float32": 8}  # AVX2: 256-bit vectors
FMA_PORTS = 2  # AMD Zen 3 (and Intel since Haswell): two FMA units per core
FLOP_PRIMITIVES = {"add", "sub", "mul", "div", "sqrt", "rsqrt", "neg", "integer_pow", "square"}
HLO_FLOPS = {"add", "subtract", "multiply", "divide", "sqrt", "rsqrt", "negate"}
TRANSCENDENTAL = {"sine", "cosine", "atan2", "exponential", "log", "tan", "tanh", "power", "exponential-minus-one"}


class AngleAdditionModel(jp.FourierModel):
    """The O-model kernel before the blocked Clenshaw one: harmonics `(cos k beta, sin k beta)` by angle addition
    (`angle_harmonics`), summed term by term into both series (values only: the benchmark differentiates nothing)."""

    # The kinematics as before too: the base class's shared (cos beta, sin beta) through `polar_unit`.
    scaled_coefficients = jp.CoefficientModel.scaled_coefficients

    def coefficients_cs(self, cos_b, sin_b):
        c, s = jnp.asarray(cos_b), jnp.asarray(sin_b)
        t = jnp.full(c.shape, self.a_t[0], c.dtype)
        q = jnp.full(c.shape, self.a_q[0], c.dtype)
        for k, (ck, sk) in enumerate(angle_harmonics(c, s, self.harmonics), start=1):
            t = t + self.a_t[k] * ck + self.b_t[k] * sk
            q = q + self.a_q[k] * ck + self.b_q[k] * sk
        return t, q


# --- 1. the FMA bound -------------------------------------------------------------------------------------------


def build_fma_peak(folder: str) -> str | None:
    """Compile benchmarks/fma_peak.c; None (and the bound is not measured) without gcc or AVX2/FMA."""
    gcc = shutil.which("gcc")
    if gcc is None:
        return None
    exe = os.path.join(folder, "fma_peak")
    cmd = [gcc, "-O3", "-march=native", "-fopenmp", str(ROOT / "benchmarks" / "fma_peak.c"), "-o", exe]
    done = subprocess.run(cmd, capture_output=True, text=True)
    return exe if done.returncode == 0 else None


def nominal_clock() -> float | None:
    """The clock /proc/cpuinfo reports in GHz (Linux), or None."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return None
    mhz = [float(line.split(":")[1]) for line in lines if line.startswith("cpu MHz")]
    return max(mhz) / 1000 if mhz else None


def fma_rate(exe: str, dtype: str, threads: int, iterations: int) -> float:
    """GFLOP/s of the FMA loop (one fresh process)."""
    out = subprocess.run([exe, dtype, str(threads), str(iterations)], capture_output=True, text=True, check=True)
    return float(out.stdout.split()[0])


# --- 2. flops per point -----------------------------------------------------------------------------------------


def jaxpr_flops(jaxpr, points: int) -> float:
    """Arithmetic operations on the point arrays per point, through every nested jaxpr (custom_jvp, pjit)."""
    total = 0.0
    for eqn in jaxpr.eqns:
        for param in eqn.params.values():
            inner = getattr(param, "jaxpr", param)
            if hasattr(inner, "eqns"):
                total += jaxpr_flops(inner, points)
        if eqn.primitive.name in FLOP_PRIMITIVES:
            size = int(np.prod(eqn.outvars[0].aval.shape))
            if size >= points:
                total += size / points
    return total


def hlo_facts(text: str, points: int) -> dict:
    """From XLA's optimised HLO: flops per point summed over the fusions, fusion count, threading, calls."""
    flops = 0
    for line in text.splitlines():
        match = re.match(r"\s*(?:ROOT )?%\S+ = [a-z0-9]+\[(\d+)\]\{0\} ([a-z0-9-]+)\(", line)
        if match and int(match.group(1)) == points and match.group(2) in HLO_FLOPS:
            flops += 1
    entry = text[text.index("ENTRY") :]
    fusions = re.findall(r"= \S+ fusion\(.*", entry)
    split = [re.search(r'"outer_dimension_partitions":\["(\d+)"\]', f) for f in fusions]
    calls = sorted({op for op in re.findall(r" ([a-z0-9-]+)\(", text) if op in TRANSCENDENTAL})
    return {
        "hlo_flops_per_point": flops,
        "fusions": len(fusions),
        "fusion_thread_partitions": [int(m.group(1)) if m else 1 for m in split],
        "transcendental_ops": calls,
    }


# --- 3. throughput ----------------------------------------------------------------------------------------------


def propeller(model, dtype) -> jp.Propeller:
    # The whole propeller in `dtype` (D and rho are stored as float64 arrays and would promote a float32 call).
    return jax.tree.map(
        lambda x: x.astype(dtype) if jnp.issubdtype(x.dtype, jnp.floating) else x, jp.Propeller(model, 0.1, 1025.0)
    )


def measure(sizes, dtypes, repeats, fma_exe, fma_iterations) -> dict:
    model = jp.data.load("b4-70-pd1.4")
    kernels = {"new": model, "old": AngleAdditionModel(model.a_t, model.b_t, model.a_q, model.b_q)}
    out: dict = {
        "model": "b4-70-pd1.4",
        "harmonics": model.harmonics,
        "rows": [],
        "peak": {},
        "nominal_clock_ghz": nominal_clock(),
    }
    for dtype in dtypes:
        name = np.dtype(dtype).name
        peaks = {1: [], os.cpu_count() or 1: []}
        for size in sizes:
            rng = np.random.default_rng(0)
            n = jnp.asarray(rng.uniform(-30, 30, size).astype(dtype))
            v = jnp.asarray(rng.uniform(-2, 2, size).astype(dtype))
            fns, facts = {}, {}
            for kind, m in kernels.items():
                prop = propeller(m, dtype)
                f = jax.jit(lambda n, v, prop=prop: prop.thrust_torque(n, v))
                facts[kind] = {
                    "jaxpr_flops_per_point": jaxpr_flops(jax.make_jaxpr(f)(n, v).jaxpr, size),
                    **hlo_facts(f.lower(n, v).compile().as_text(), size),
                }
                fns[kind] = f
            ref = [np.asarray(x, dtype=float) for x in fns["old"](n, v)]
            new = [np.asarray(x, dtype=float) for x in fns["new"](n, v)]
            diff = max(float(np.max(np.abs(a - b)) / np.max(np.abs(a))) for a, b in zip(ref, new, strict=True))
            times = {k: [] for k in fns}
            for f in fns.values():
                jax.block_until_ready(f(n, v))
            for _ in range(repeats):
                for k, f in fns.items():
                    t = time.perf_counter()
                    jax.block_until_ready(f(n, v))
                    times[k].append(time.perf_counter() - t)
                # The FMA loop in the same rounds, so that machine load hits it and the kernels alike.
                if fma_exe is not None:
                    for threads in peaks:
                        peaks[threads].append(fma_rate(fma_exe, name, threads, fma_iterations))
            row = {"points": size, "dtype": name, "max_rel_diff_new_vs_old": diff}
            for k in fns:
                row[f"{k}_points_per_s"] = size / min(times[k])
                row[f"{k}_flops"] = facts[k]
            row["speedup"] = min(times["old"]) / min(times["new"])
            out["rows"].append(row)
            print(
                f"  {name} {size:>10,}: old {row['old_points_per_s'] / 1e6:6.1f} M/s, new "
                f"{row['new_points_per_s'] / 1e6:6.1f} M/s ({row['speedup']:.2f}x); rel. diff {diff:.1e}; "
                f"flops/point old {facts['old']['jaxpr_flops_per_point']:.0f} (HLO "
                f"{facts['old']['hlo_flops_per_point']}), new {facts['new']['jaxpr_flops_per_point']:.0f} (HLO "
                f"{facts['new']['hlo_flops_per_point']}); fusions {facts['old']['fusions']} -> "
                f"{facts['new']['fusions']}",
                flush=True,
            )
        if fma_exe is not None:
            best = {t: max(r) for t, r in peaks.items()}
            cores = max(best)
            out["peak"][name] = {
                "gflops_one_core": best[1],
                "gflops_all_cores": best[cores],
                "cores": cores,
                "lanes": LANES[name],
                "fma_ports": FMA_PORTS,
                "implied_clock_ghz": best[1] / (LANES[name] * FMA_PORTS * 2),
            }
            print(
                f"  FMA loop {name}: {best[1]:.1f} GFLOP/s on one core, {best[cores]:.1f} on {cores} "
                f"(implied clock {out['peak'][name]['implied_clock_ghz']:.2f} GHz)",
                flush=True,
            )
    for row in out["rows"]:
        peak = out["peak"].get(row["dtype"])
        if peak is None:
            continue
        for k in ("old", "new"):
            gflops = row[f"{k}_points_per_s"] * row[f"{k}_flops"]["jaxpr_flops_per_point"] / 1e9
            row[f"{k}_gflops"] = gflops
            row[f"{k}_fraction_of_fma_bound"] = gflops / peak["gflops_all_cores"]
        row["bound_points_per_s"] = peak["gflops_all_cores"] * 1e9 / row["new_flops"]["jaxpr_flops_per_point"]
    return out


# --- the summary in docs/performance.md -------------------------------------------------------------------------


def summary(res: dict) -> str:
    lines = [
        BEGIN,
        "",
        "| points, dtype | angle-addition kernel (before) | blocked Clenshaw (now) | speed-up | "
        "bound: FMA peak / flops | share of the bound (before, now) |",
        "|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        if "bound_points_per_s" not in r:
            continue
        lines.append(
            f"| 10^{round(np.log10(r['points']))}, {r['dtype']} | {r['old_points_per_s'] / 1e6:.1f} M/s | "
            f"{r['new_points_per_s'] / 1e6:.1f} M/s | {r['speedup']:.2f}x | {r['bound_points_per_s'] / 1e6:.0f} M/s | "
            f"{100 * r['old_fraction_of_fma_bound']:.0f} %, {100 * r['new_fraction_of_fma_bound']:.0f} % |"
        )
    peaks = ", ".join(
        f"{k} {p['gflops_one_core']:.1f} GFLOP/s on one core and {p['gflops_all_cores']:.1f} on {p['cores']} "
        f"({p['lanes']} lanes x {p['fma_ports']} FMA ports x 2 flops x {p['implied_clock_ghz']:.2f} GHz per core)"
        for k, p in res["peak"].items()
    )
    first = res["rows"][0]
    clock = res.get("nominal_clock_ghz")
    text = (
        f"FMA loop (benchmarks/fma_peak.c): {peaks}. Flops per point of `thrust_torque` (30 harmonics, C_T and C_Q, "
        f"kinematics included; FMA = 2): {first['old_flops']['jaxpr_flops_per_point']:.0f} in the traced "
        f"angle-addition kernel, {first['new_flops']['jaxpr_flops_per_point']:.0f} in the blocked Clenshaw one; "
        f"in XLA's optimised HLO, counting what it duplicates into both output fusions, "
        f"{first['old_flops']['hlo_flops_per_point']} and {first['new_flops']['hlo_flops_per_point']}. "
        f"Fusions: {first['old_flops']['fusions']} and {first['new_flops']['fusions']}, each split over "
        f"{max(first['new_flops']['fusion_thread_partitions'])} threads; transcendental calls: "
        f"{', '.join(first['new_flops']['transcendental_ops']) or 'none'}."
        + (
            f" The nominal clock (/proc/cpuinfo) is {clock:.2f} GHz; the FMA loop runs at the boost clock."
            if clock
            else ""
        )
    )
    return "\n".join([*lines, "", textwrap.fill(text, 120, break_on_hyphens=False), "", END])


def write_doc(res: dict, path: Path) -> None:
    text = path.read_text()
    head, _, rest = text.partition(BEGIN)
    _, _, tail = rest.partition(END)
    if not rest:
        raise SystemExit(f"{path}: no {BEGIN} ... {END} block to rewrite")
    atomic_write_text(path, head + summary(res) + tail)


def main(argv: list[str] | None = None) -> int:
    """Run the measurement; float64 is switched on here (a script, not the library)."""
    jax.config.update("jax_enable_x64", True)
    parser = argparse.ArgumentParser(prog="benchmarks/kernel_bench.py", description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="10^6 points only, fewer repeats")
    mode.add_argument("--smoke", action="store_true", help="tiny sizes: checks that the script runs")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--doc", action="store_true", help="rewrite the summary block in docs/performance.md")
    args = parser.parse_args(argv)
    if args.smoke:
        sizes, repeats, iterations = [10_000], 2, 1_000_000
    elif args.quick:
        sizes, repeats, iterations = [10**6], 5, 50_000_000
    else:
        sizes, repeats, iterations = [10**6, 10**7], 9, 50_000_000
    with tempfile.TemporaryDirectory() as tmp:
        exe = build_fma_peak(tmp)
        if exe is None:
            print("  gcc with AVX2/FMA not available: the FMA bound is not measured", file=sys.stderr)
        res = measure(sizes, [np.float64, np.float32], repeats, exe, iterations)
    if args.json:
        atomic_write_text(args.json, json.dumps(res, indent=2) + "\n")
        print(f"wrote {args.json}")
    if args.doc:
        write_doc(res, ROOT / "docs" / "performance.md")
        print("rewrote the O-model kernel block in docs/performance.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
