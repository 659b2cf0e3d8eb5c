"""Benchmarks of jaxprop on this machine, each against a baseline measured in the same run.

    .venv/bin/python benchmarks/bench.py [--quick | --smoke] [--json OUT] [--dtype float64|float32|both]
                                         [--only evaluation derivatives fits grid_memory first_result
                                                 large_calls] [--docs]
    .venv/bin/python benchmarks/bench.py --large-calls [--quick | --smoke] [--write-docs]

(Outside the package: it needs SciPy for its baselines, which jaxprop does not need at run time.)

1. thrust and torque of the L-model, of the order-4 harmonic lift/drag model (K4) and of a 30-harmonic O-model on
   10^6 and 10^7 points: jitted JAX against (a) NumPy written as well as NumPy allows (harmonic recurrence for the
   O-model and for K4's Fourier equivalent, trig-free L-model), (b) a per-point Python loop as peer simulators ship
   it (timed on a subset, reported per point), and (c) the streaming roofline: reading the same two input arrays and
   writing two outputs (a fused multiply-add); and K4's time per point against the L-model's, the two interleaved;
2. gradients and Hessians with respect to (n, v_a) on 10^6 points;
3. one L-model fit: jaxprop's jitted Levenberg-Marquardt (the solver inside `jp.fit`), warm, against
   scipy.optimize.least_squares on the same (unconstrained) residuals from the same start; a batch of 100 fits (vmap
   over bootstrap resamples) against a loop of 100 scipy fits; and the whole constrained `jp.fit` (18 starts,
   penalty stages, constraint checks, metrics), cold (fresh process, compilation included) and warm;
4. peak resident memory of the chunked 10^8-point grid (fresh process);
5. time to first result of the main job, `jaxprop fit b4-70-pd1.4 --out FILE` from process start: with an empty
   compilation cache and with a warm persistent cache, against the bare JAX floor (`python -c "import jax;
   jax.jit(lambda x: x + 1)(1.0)"`) and a plain SciPy least-squares fit script of the same data, each a fresh
   process in the same run; `import jaxprop` against `import jax`; and a breakdown (imports, tracing, lowering,
   XLA compilation, the rest of the solve and post-processing, writing) with the number of compilations;
6. large single calls (benchmarks/large_calls.py): the L-model at 10^6, 10^7 and 10^8 points per call through the
   user's own jitted call, `Propeller.thrust_torque_batch` with donated outputs and `jaxprop.analysis.evaluate`,
   beside the C export (gcc -O3) and the roofline, with the minor page faults per call. `--large-calls` runs this
   section alone; `--write-docs` then writes its table into docs/performance.md and its entry of docs/bench.json.

Timings are the minimum over repeats after a warm-up, the implementations interleaved; ratios are within one run.
Not a test: CI runs only `--smoke` (tiny sizes) to keep the script working.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxprop as jp
from jaxprop import fitting
from jaxprop.data import atomic_write_text

sys.path.insert(0, str(Path(__file__).resolve().parent))
# Sibling scripts, not a package.
from first_result import (
    first_result,
    write_docs as write_first_result_docs,
)
from large_calls import (
    large_calls,
    write_docs as write_large_calls_docs,
)


def best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def interleaved(fns: dict, repeats: int) -> dict[str, float]:
    """Minimum time of each function, the functions run in turn (so that machine load hits them alike)."""
    for fn in fns.values():
        fn()  # warm-up / compile
    times = {k: [] for k in fns}
    for _ in range(repeats):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    return {k: min(v) for k, v in times.items()}


# --- baselines ---------------------------------------------------------------------------------------------------


def numpy_fourier(model, n, v_a, d, rho):
    """NumPy O-model: one sqrt, harmonic recurrence, no per-harmonic trig (the best NumPy can do)."""
    a_t, b_t, a_q, b_q = (np.asarray(x) for x in (model.a_t, model.b_t, model.a_q, model.b_q))
    v_p = 0.7 * np.pi * n * d
    r2 = v_a * v_a + v_p * v_p
    r = np.sqrt(np.where(r2 > 0, r2, 1.0))
    c, s = np.where(r2 > 0, v_p / r, 1.0), np.where(r2 > 0, v_a / r, 0.0)
    ct = np.full_like(c, a_t[0])
    cq = np.full_like(c, a_q[0])
    ck, sk = c.copy(), s.copy()
    for k in range(1, a_t.size):
        ct += a_t[k] * ck + b_t[k] * sk
        cq += a_q[k] * ck + b_q[k] * sk
        ck, sk = ck * c - sk * s, sk * c + ck * s
    dyn = 0.5 * rho * np.pi * d * d / 4 * r2
    return dyn * ct, dyn * d * cq


def numpy_l(model, n, v_a, d, rho):
    """NumPy L-model without transcendental functions per point."""
    p = {k: float(getattr(model, k)) for k in ("cl_max", "cd_min", "cd_max", "o_l", "o_d", "pitch_angle")}
    v_p = 0.7 * np.pi * n * d
    r2 = v_a * v_a + v_p * v_p
    r = np.sqrt(np.where(r2 > 0, r2, 1.0))
    c, s = np.where(r2 > 0, v_p / r, 1.0), np.where(r2 > 0, v_a / r, 0.0)
    c2, s2 = c * c - s * s, 2 * c * s
    tl, td = 2 * (p["pitch_angle"] - p["o_l"]), 2 * (p["pitch_angle"] - p["o_d"])
    cl = p["cl_max"] * (math.sin(tl) * c2 - math.cos(tl) * s2)
    cd = p["cd_min"] + 0.5 * (p["cd_max"] - p["cd_min"]) * (1 - (math.cos(td) * c2 + math.sin(td) * s2))
    dyn = 0.5 * rho * np.pi * d * d / 4 * r2
    return dyn * (cl * c - cd * s), dyn * d * (cl * s + cd * c) * 0.35


def python_loop(model, n, v_a, d, rho, kind):
    """Per-point loop with atan2 and one cos/sin per harmonic, as peer simulators ship it."""
    out_t, out_q = [], []
    if kind == "O":
        coef = [np.asarray(x).tolist() for x in (model.a_t, model.b_t, model.a_q, model.b_q)]
    else:
        p = {k: float(getattr(model, k)) for k in ("cl_max", "cd_min", "cd_max", "o_l", "o_d", "pitch_angle")}
    area = math.pi * d * d / 4
    for ni, vi in zip(n.tolist(), v_a.tolist(), strict=True):
        v_p = 0.7 * math.pi * ni * d
        beta = math.atan2(vi, v_p)
        if kind == "O":
            ct = sum(coef[0][k] * math.cos(k * beta) + coef[1][k] * math.sin(k * beta) for k in range(len(coef[0])))
            cq = sum(coef[2][k] * math.cos(k * beta) + coef[3][k] * math.sin(k * beta) for k in range(len(coef[0])))
        else:
            alpha = p["pitch_angle"] - beta
            cl = p["cl_max"] * math.sin(2 * (alpha - p["o_l"]))
            cd = (p["cd_max"] - p["cd_min"]) * (1 - math.cos(2 * (alpha - p["o_d"]))) / 2 + p["cd_min"]
            ct = cl * math.cos(beta) - cd * math.sin(beta)
            cq = 0.35 * (cl * math.sin(beta) + cd * math.cos(beta))
        dyn = 0.5 * rho * (vi * vi + v_p * v_p) * area
        out_t.append(dyn * ct)
        out_q.append(dyn * d * cq)
    return out_t, out_q


def harmonic_k4():
    """The order-4 harmonic model of the benchmark: the paper's L-model plus small odd and fourth harmonics."""
    h = jp.HarmonicModel.from_lmodel(jp.LModel.paper(), order=4)
    extra = np.array(
        [
            [0.0, 0.03, 0.0, 0.01, 0.005],
            [0.0, -0.02, 0.0, 0.01, 0.0],
            [0.0, 0.05, 0.0, 0.02, 0.01],
            [0.0, 0.01, 0.0, -0.02, 0.0],
        ]
    )
    return jp.HarmonicModel(
        *(np.asarray(x) + e for x, e in zip((h.a, h.b, h.zr, h.zi), extra, strict=True)), h.pitch_angle
    )


def evaluation(sizes, dtype, repeats, loop_points) -> list[dict]:
    rows = []
    d, rho = 0.1, 1025.0
    k4 = harmonic_k4()
    models = {"L": jp.LModel.paper(), "K4": k4, "O": jp.data.load("b4-70-pd1.4")}
    # The NumPy and Python-loop baselines of K4 evaluate its Fourier equivalent (K + 1 = 5 harmonics in beta).
    baselines = {"L": models["L"], "K4": k4.to_fourier(), "O": models["O"]}
    roof = jax.jit(lambda n, v: (n * 1.5 + v, v * 0.5 - n))
    for size in sizes:
        rng = np.random.default_rng(0)
        n_np = rng.uniform(-30, 30, size).astype(dtype)
        v_np = rng.uniform(-2, 2, size).astype(dtype)
        n_j, v_j = jnp.asarray(n_np), jnp.asarray(v_np)
        jitted = {}
        for kind, model in models.items():
            # Cast the whole propeller: its constructor stores D and rho as Python-float (float64) arrays, which
            # would promote a float32 evaluation to float64.
            prop = jax.tree.map(
                lambda x: x.astype(dtype) if jnp.issubdtype(x.dtype, jnp.floating) else x, jp.Propeller(model, d, rho)
            )
            f = jax.jit(lambda n, v, prop=prop: prop.thrust_torque(n, v))
            jitted[kind] = f
            ref = numpy_l if kind == "L" else numpy_fourier
            loop_kind = "L" if kind == "L" else "O"
            model = baselines[kind]
            args = (n_j, v_j, n_np, v_np)
            times = interleaved(
                {
                    "jax": lambda f=f, a=args: jax.block_until_ready(f(a[0], a[1])),
                    "numpy": lambda ref=ref, model=model, a=args: ref(model, a[2], a[3], d, rho),
                    "roofline": lambda a=args: jax.block_until_ready(roof(a[0], a[1])),
                },
                repeats,
            )
            k = min(loop_points, size)
            sub = (n_np[:k], v_np[:k])
            t_loop = best_of(lambda k=loop_kind, model=model, a=sub: python_loop(model, a[0], a[1], d, rho, k), 1)
            # Agreement of the JAX result with the NumPy baseline (float64: to rounding).
            t_jax, _ = f(n_j, v_j)
            t_np, _ = ref(model, n_np.astype(float), v_np.astype(float), d, rho)
            err = float(np.max(np.abs(np.asarray(t_jax, dtype=float) - t_np)) / np.max(np.abs(t_np)))
            row = {
                "model": kind,
                "points": size,
                "dtype": np.dtype(dtype).name,
                "jax_points_per_s": size / times["jax"],
                "numpy_points_per_s": size / times["numpy"],
                "python_loop_points_per_s": k / t_loop,
                "roofline_points_per_s": size / times["roofline"],
                "speedup_vs_numpy": times["numpy"] / times["jax"],
                "speedup_vs_python_loop": (t_loop / k) / (times["jax"] / size),
                "fraction_of_roofline": times["roofline"] / times["jax"],
                "max_rel_diff_vs_numpy": err,
            }
            rows.append(row)
            print(
                f"  {kind} {size:>9,} {row['dtype']}: jax {row['jax_points_per_s'] / 1e6:7.1f} M/s, numpy "
                f"{row['numpy_points_per_s'] / 1e6:6.1f} M/s ({row['speedup_vs_numpy']:.1f}x), loop "
                f"{row['python_loop_points_per_s'] / 1e6:.3f} M/s, roofline {row['roofline_points_per_s'] / 1e6:.0f} "
                f"M/s ({100 * row['fraction_of_roofline']:.0f} %)",
                flush=True,
            )
        # K4 against L, interleaved in one run: the cost of the harmonic model per point.
        pair = interleaved(
            {k: (lambda f=jitted[k], a=(n_j, v_j): jax.block_until_ready(f(*a))) for k in ("L", "K4")}, repeats
        )
        ratio = pair["K4"] / pair["L"]
        next(r for r in rows[::-1] if r["model"] == "K4")["time_per_point_vs_l"] = ratio
        print(f"  K4 / L time per point {size:>9,} {np.dtype(dtype).name}: {ratio:.2f}", flush=True)
    return rows


def derivatives(size, repeats) -> list[dict]:
    rows = []
    rng = np.random.default_rng(1)
    x = jnp.asarray(np.stack([rng.uniform(-30, 30, size), rng.uniform(-2, 2, size)], axis=1))
    for kind, model in {"L": jp.LModel.paper(), "O": jp.data.load("b4-70-pd1.4")}.items():
        prop = jp.Propeller(model, 0.1)

        def tq(p, prop=prop):
            return jnp.stack(prop.thrust_torque(p[0], p[1]))

        fns = {
            "value": jax.jit(jax.vmap(tq)),
            "gradient": jax.jit(jax.vmap(jax.jacrev(tq))),
            "hessian": jax.jit(jax.vmap(jax.hessian(tq))),
        }
        times = interleaved({k: (lambda f=f: jax.block_until_ready(f(x))) for k, f in fns.items()}, repeats)
        row = {"model": kind, "points": size, **{f"{k}_points_per_s": size / t for k, t in times.items()}}
        rows.append(row)
        print(
            f"  {kind} {size:,}: value {row['value_points_per_s'] / 1e6:.1f} M/s, gradient "
            f"{row['gradient_points_per_s'] / 1e6:.1f} M/s, Hessian {row['hessian_points_per_s'] / 1e6:.2f} M/s",
            flush=True,
        )
    return rows


def fits(batch: int) -> dict:
    from scipy.optimize import least_squares

    name = "b4-70-pd1.4"
    code = (
        "import time; t = time.perf_counter(); import jax; jax.config.update('jax_enable_x64', True); "
        f"import jaxprop as jp; jp.fit(jp.resolve('{name}')); print(time.perf_counter() - t)"
    )
    cold = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
    source = jp.resolve(name)
    jp.fit(source)
    full = best_of(lambda: jp.fit(source), 3)
    # Like for like: the same unconstrained residuals, one start, each solver to its own default tolerance.
    # jaxprop's jitted Levenberg-Marquardt (optimistix, the solver inside jp.fit) against scipy's MINPACK LM.
    config = fitting.FitConfig()
    data, targets = fitting.fit_data(jp.resolve(name), config)
    phi = targets.pitch_angle
    # Both at scipy's default tolerances (ftol = xtol = 1e-8); jp.fit itself solves to 1e-10.
    config = fitting.FitConfig(pitch_angle=phi, constrained=False, rtol=1e-8, atol=1e-8)
    res = jax.jit(lambda v: fitting.residuals(v, data, config))
    jac = jax.jit(jax.jacfwd(lambda v: fitting.residuals(v, data, config)))
    h = jp.HModel.from_model(jp.data.load(name), phi)
    x0 = np.array([float(h.cl_max), 0.01, float(h.cd_max), 0.0, 0.0])
    names = config.parametrisation.names
    start = config.parametrisation.unknowns(dict(zip(names, x0, strict=True)), {}, config.constrained)
    z0 = jnp.asarray([start[k] for k in config.free])
    settings = config.settings(phi)

    def scipy_fit(weights=None):
        if weights is None:
            return least_squares(lambda v: np.asarray(res(v)), x0, jac=lambda v: np.asarray(jac(v)), method="lm")
        sw = np.sqrt(np.concatenate([weights, weights, np.ones(res(x0).size - 2 * weights.size)]))
        return least_squares(
            lambda v: sw * np.asarray(res(v)), x0, jac=lambda v: sw[:, None] * np.asarray(jac(v)), method="lm"
        )

    def jax_fit():
        return jax.block_until_ready(fitting.solve(z0[None], data, settings, jnp.asarray(0.0)))

    # Batch: bootstrap resamples (multinomial weights), one vmapped solve against a loop of scipy fits.
    rng = np.random.default_rng(0)
    n = int(data.beta.size)
    counts = rng.multinomial(n, np.full(n, 1.0 / n), size=batch).astype(float)
    stacked = jax.vmap(lambda w: eqx.tree_at(lambda d: (d.w_t, d.w_q), data, (data.w_t * w, data.w_q * w)))(
        jnp.asarray(counts)
    )
    z_batch = jnp.repeat(z0[None, None], batch, axis=0)
    batch_settings = jax.tree.map(lambda x: jnp.broadcast_to(x, (batch, *jnp.shape(x))), settings)

    def jax_batch():
        return jax.block_until_ready(fitting.solve_batch(z_batch, stacked, batch_settings, jnp.asarray(0.0)))

    solved, check = jax_fit(), scipy_fit()
    agree = float(np.max(np.abs(np.asarray(solved[0][0]) - check.x)))
    jax_batch()
    times = interleaved({"jax": jax_fit, "scipy": scipy_fit}, 7)
    t_batch = best_of(jax_batch, 3)
    t_loop = best_of(lambda: [scipy_fit(w) for w in counts], 1)
    out = {
        "cold_fit_s": cold,
        "full_fit_s": full,
        "warm_solver_s": times["jax"],
        "scipy_fit_s": times["scipy"],
        "warm_vs_scipy": times["scipy"] / times["jax"],
        "solutions_agree": agree,
        "batch": batch,
        "batch_vmap_s": t_batch,
        "scipy_loop_s": t_loop,
        "batch_speedup": t_loop / t_batch,
    }
    print(
        f"  fit (unconstrained, 1 start): jitted LM {times['jax'] * 1e3:.2f} ms, scipy {times['scipy'] * 1e3:.2f} ms "
        f"({out['warm_vs_scipy']:.1f}x; solutions agree to {agree:.1e}); batch of {batch} resamples: vmap "
        f"{t_batch * 1e3:.0f} ms, scipy loop {t_loop * 1e3:.0f} ms ({out['batch_speedup']:.1f}x)\n"
        f"  full constrained jp.fit (18 starts, penalty stages, checks, metrics): cold {cold:.1f} s, "
        f"warm {full * 1e3:.0f} ms",
        flush=True,
    )
    return out


def grid_memory(side: int) -> dict:
    code = (
        "import jax; jax.config.update('jax_enable_x64', True); import numpy as np, jaxprop as jp, time; "
        "from jaxprop import analysis as grid; prop = jp.Propeller(jp.LModel.paper(), 0.1); t = time.perf_counter(); "
        f"grid.summary(prop, np.linspace(-30, 30, {side}), np.linspace(-2, 2, {side})); "
        "dt = time.perf_counter() - t; "
        "hwm = next(l for l in open('/proc/self/status') if l.startswith('VmHWM')).split()[1]; print(hwm, dt)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    result = {"points": side * side, "peak_rss_mib": int(out[0]) / 1024, "seconds": float(out[1])}
    print(f"  grid {side * side:,} points: peak RSS {result['peak_rss_mib']:.0f} MiB, {result['seconds']:.1f} s")
    return result


#: The sections, in the order they run (`--only`), with their titles.
SECTIONS = {
    "evaluation": "thrust and torque",
    "derivatives": "derivatives",
    "fits": "fits",
    "grid_memory": "memory",
    "first_result": "time to first result",
    "large_calls": "large single calls",
}


def main(argv: list[str] | None = None) -> int:
    """Run the benchmarks; float64 is switched on here (a script, not the library)."""
    jax.config.update("jax_enable_x64", True)
    parser = argparse.ArgumentParser(prog="benchmarks/bench.py", description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--quick", action="store_true", help="10^6 points only, fewer repeats")
    mode.add_argument("--smoke", action="store_true", help="tiny sizes: checks that the script runs (CI)")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--dtype", choices=["float64", "float32", "both"], default="both")
    parser.add_argument(
        "--only",
        nargs="+",
        choices=list(SECTIONS),
        help="run only these sections; with --json, update only their entries of an existing file",
    )
    parser.add_argument("--docs", action="store_true", help="write the time to first result into docs/performance.md")
    parser.add_argument("--large-calls", action="store_true", help="run only section 6, the large single calls")
    parser.add_argument(
        "--write-docs", action="store_true", help="with --large-calls: write its table into docs/performance.md"
    )
    args = parser.parse_args(argv)
    if args.write_docs and not (args.large_calls and not args.smoke):
        parser.error("--write-docs needs --large-calls (and not --smoke)")
    big_sizes = [10_000, 100_000] if args.smoke else [10**6, 10**7] if args.quick else [10**6, 10**7, 10**8]
    big_repeats = 2 if args.smoke else 7
    if args.smoke:
        sizes, repeats, loop, dsize, batch, side = [10_000], 2, 500, 2_000, 4, 300
    elif args.quick:
        sizes, repeats, loop, dsize, batch, side = [10**6], 5, 20_000, 10**6, 100, 10**4
    else:
        sizes, repeats, loop, dsize, batch, side = [10**6, 10**7], 7, 50_000, 10**6, 100, 10**4
    machine = {
        "cpus": os.cpu_count(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "numpy": np.__version__,
    }
    if args.large_calls:
        print("6. large single calls", flush=True)
        result = large_calls(big_sizes, big_repeats)
        if args.write_docs:
            docs = Path(__file__).resolve().parents[1] / "docs"
            write_large_calls_docs(result, machine, docs / "performance.md", docs / "bench.json")
        return 0
    dtypes = {"float64": [np.float64], "float32": [np.float32], "both": [np.float64, np.float32]}[args.dtype]
    results = {"machine": machine}
    run = {
        "evaluation": lambda: [r for dt in dtypes for r in evaluation(sizes, dt, repeats, loop)],
        "derivatives": lambda: derivatives(dsize, max(2, repeats // 2)),
        "fits": lambda: fits(batch),
        "grid_memory": lambda: grid_memory(side),
        "first_result": lambda: first_result(1 if args.smoke else 3, smoke=args.smoke),
        "large_calls": lambda: large_calls(big_sizes, big_repeats),
    }
    for number, (key, title) in enumerate(SECTIONS.items(), start=1):
        if args.only is None or key in args.only:
            print(f"{number}. {title}", flush=True)
            results[key] = run[key]()
    if args.docs and not args.smoke and "first_result" in results:
        write_first_result_docs(results["first_result"])
    if args.json:
        if args.only is not None and os.path.exists(args.json):
            # Keep the sections not re-run (and their machine entry) from the stored file.
            stored = json.loads(Path(args.json).read_text())
            results = {**stored, **{k: v for k, v in results.items() if k in args.only}}
        atomic_write_text(args.json, json.dumps(results, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
