"""Time to first result of the main job, `jaxprop fit b4-70-pd1.4 --out FILE` from process start: with empty caches
and with warm ones (JAX's persistent compilation cache and jaxprop's exported programs), against the bare JAX floor
(`python -c "import jax; jax.jit(lambda x: x + 1)(1.0)"`) and a plain SciPy least-squares fit script of the same
data, each a fresh process in the same run, the minimum of three interleaved rounds; the same for a new user's
open-water table (data/examples), and what its first fit compiles with the caches that the default propeller filled;
`import jaxprop.fitting` against `import jax`; and a breakdown (imports, tracing, lowering, XLA compilation, the rest,
writing), cold and warm.

    .venv/bin/python benchmarks/first_result.py [--rounds 3] [--json OUT] [--docs]

`--docs` writes the table into docs/performance.md (between its first-result markers). `benchmarks/bench.py` runs
this as its section 5.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from jaxprop.analysis import text_progress
from jaxprop.data import atomic_write_text, example_path

#: A new user's data: the open-water table of data/examples (J, K_T, K_Q; the Ka 4-70 propeller in nozzle 19A).
OPEN_WATER = str(example_path("open_water_ka4-70-19a-pd1.4.csv"))

_SCIPY_FIT = """
import json, time, importlib.resources as r
import numpy as np
from scipy.optimize import least_squares
doc = json.loads((r.files("jaxprop._bundled") / "fourquadrant" / "b4-70-pd1.4.json").read_text())
k = np.asarray(doc["k"], float); a_t, b_t, a_q, b_q = (np.asarray(doc[c], float) for c in ("A_T", "B_T", "A_Q", "B_Q"))
beta = np.linspace(0, np.radians(50), 101)
c_t = np.cos(np.outer(beta, k)) @ a_t + np.sin(np.outer(beta, k)) @ b_t
c_q = np.cos(np.outer(beta, k)) @ a_q + np.sin(np.outer(beta, k)) @ b_q
phi = np.arctan(doc["pitch_ratio"] / np.pi)
def model(x):
    cl, cdmin, cdmax, ol, od = x
    a = phi - beta
    lift = cl * np.sin(2 * (a - ol)); drag = (cdmax - cdmin) * (1 - np.cos(2 * (a - od))) / 2 + cdmin
    return lift * np.cos(beta) - drag * np.sin(beta), 0.35 * (lift * np.sin(beta) + drag * np.cos(beta))
def res(x):
    t, q = model(x)
    return np.concatenate([t - c_t, (q - c_q) / 0.35])
sol = least_squares(res, [0.4, 0.01, 0.8, 0.0, 0.0], method="lm")
open(__import__("sys").argv[1], "w").write(json.dumps({"x": list(sol.x)}))
"""

_BREAKDOWN = """
import json, sys, time
t0 = time.perf_counter()
import jax
t1 = time.perf_counter()
jax.config.update("jax_enable_x64", True)
import jaxprop as jp
if sys.argv[2:3] == ["warm"]:  # the CLI's caches: JAX's compilation cache and the exported programs
    from jaxprop.cli import configure_jax
    configure_jax()
t2 = time.perf_counter()
misses = []
jax.monitoring.register_event_listener(lambda event, **kw: misses.append(1) if event.endswith("cache_misses") else None)
names = {"/jax/core/compile/jaxpr_trace_duration": "tracing", "/jax/core/compile/jaxpr_to_mlir_module_duration":
         "lowering", "/jax/core/compile/backend_compile_duration": "compilation"}
spent = dict.fromkeys(names.values(), 0.0); counts = dict.fromkeys(names.values(), 0)
def listen(event, duration, **kwargs):
    if event in names:
        spent[names[event]] += duration; counts[names[event]] += 1
jax.monitoring.register_event_duration_secs_listener(listen)
result = jp.fit(jp.resolve(sys.argv[3] if len(sys.argv) > 3 else "b4-70-pd1.4"))
t3 = time.perf_counter()
jp.write_fit(result, sys.argv[1])
t4 = time.perf_counter()
print(json.dumps({"import_jax_s": t1 - t0, "import_jaxprop_s": t2 - t1, "fit_s": t3 - t2, "write_s": t4 - t3,
                  **{k + "_s": v for k, v in spent.items()}, "compilations": counts["compilation"],
                  "cache_misses": len(misses), "traces": counts["tracing"]}))
"""


def _wall(argv: list[str], env: dict | None = None) -> float:
    t = time.perf_counter()
    subprocess.run(argv, env=env, check=True, capture_output=True)
    return time.perf_counter() - t


def first_result(repeats: int, smoke: bool = False) -> dict:
    """Time to first result of the main job against the bare JAX floor and a SciPy script (fresh processes, the
    minimum over `repeats`, all interleaved in one run). `smoke`: one round, the main job only in the breakdown."""
    exe = str(Path(sys.executable).with_name("jaxprop"))
    py = sys.executable
    out: dict[str, float | int] = {}
    with tempfile.TemporaryDirectory() as tmp:
        result = os.path.join(tmp, "r.json")
        cache = os.path.join(tmp, "cache")
        no_cache = dict(os.environ, JAXPROP_CACHE_DIR="")
        warm = dict(os.environ, JAXPROP_CACHE_DIR=cache)
        if not smoke:
            fill = [exe, "fit", "b4-70-pd1.4", "--out", result, "--force"]  # fills the caches for the warm rounds
            subprocess.run(fill, env=warm, check=True, capture_output=True)
            # A new user's open-water table, first fitted with the caches that the default propeller alone filled:
            # what it compiles and traces is what the shape buckets did not cover.
            table_first = subprocess.run(
                [py, "-c", _BREAKDOWN, result, "warm", OPEN_WATER], env=warm, check=True, capture_output=True, text=True
            ).stdout
            out["breakdown_open_water_first"] = json.loads(table_first.strip().splitlines()[-1])
        stages = (
            "jax_floor",
            "import_jax",
            "import_jaxprop",
            "import_fitting",
            "scipy_script",
            "cold",
            "warm_cache",
            "open_water_cold",
            "open_water_warm",
        )
        runs: dict[str, list[float]] = {k: [] for k in stages}
        show = text_progress(unit="rounds of fresh processes")
        for done in range(repeats):
            if show is not None:
                show(done, repeats)
            runs["jax_floor"].append(_wall([py, "-c", "import jax; jax.jit(lambda x: x + 1)(1.0)"]))
            runs["import_jax"].append(_wall([py, "-c", "import jax"]))
            runs["import_jaxprop"].append(_wall([py, "-c", "import jaxprop"]))  # lazy: loads no sub-package
            # What a fit loads: jax, the models, analysis and fitting layers, optimistix, equinox.
            runs["import_fitting"].append(_wall([py, "-c", "import jaxprop.fitting"]))
            runs["scipy_script"].append(_wall([py, "-c", _SCIPY_FIT, result + ".scipy"]))
            if not smoke:
                runs["cold"].append(_wall([exe, "fit", "b4-70-pd1.4", "--out", result, "--force"], no_cache))
                runs["warm_cache"].append(_wall([exe, "fit", "b4-70-pd1.4", "--out", result, "--force"], warm))
                table = [exe, "fit", OPEN_WATER, "--out", result, "--force"]
                runs["open_water_cold"].append(_wall(table, no_cache))
                runs["open_water_warm"].append(_wall(table, warm))
        if show is not None:
            show(repeats, repeats)
        out.update({f"{k}_s": min(v) if v else float("nan") for k, v in runs.items()})
        breakdown = subprocess.run(
            [py, "-c", _BREAKDOWN, result], env=no_cache, check=True, capture_output=True, text=True
        ).stdout
        out["breakdown"] = json.loads(breakdown.strip().splitlines()[-1])
        if not smoke:  # the same with the caches warm (filled by the rounds above)
            warm_run = subprocess.run(
                [py, "-c", _BREAKDOWN, result, "warm"], env=warm, check=True, capture_output=True, text=True
            ).stdout
            out["breakdown_warm"] = json.loads(warm_run.strip().splitlines()[-1])
    floor = out["jax_floor_s"]
    out["cold_vs_floor"] = out["cold_s"] / floor
    out["warm_vs_floor"] = out["warm_cache_s"] / floor
    # What a fit loads over jax (`import jaxprop` alone is lazy and loads neither jax nor any layer).
    out["import_overhead_s"] = out["import_fitting_s"] - out["import_jax_s"]
    out["targets"] = {  # issue 25: cold <= 3x floor, warm <= the SciPy script, import <= +0.3 s
        "cold_within_3x_floor": bool(out["cold_s"] <= 3 * floor),
        "warm_within_scipy": bool(out["warm_cache_s"] <= out["scipy_script_s"]),
        "open_water_warm_within_scipy": bool(out["open_water_warm_s"] <= out["scipy_script_s"]),
        "import_within_0.3_s": bool(out["import_overhead_s"] <= 0.3),
    }
    b = out["breakdown"]
    cli = (
        "jaxprop fit: not timed in the smoke run"
        if smoke
        else f"jaxprop fit: empty cache {out['cold_s']:.2f} s ({out['cold_vs_floor']:.1f}x floor), warm cache "
        f"{out['warm_cache_s']:.2f} s ({out['warm_vs_floor']:.1f}x); the open-water table: empty cache "
        f"{out['open_water_cold_s']:.2f} s, warm {out['open_water_warm_s']:.2f} s"
    )
    print(
        f"  JAX floor {floor:.2f} s, SciPy fit script {out['scipy_script_s']:.2f} s; {cli}\n"
        f"  import jaxprop.fitting {out['import_fitting_s']:.2f} s against import jax "
        f"{out['import_jax_s']:.2f} s ({out['import_overhead_s']:+.2f} s; import jaxprop alone "
        f"{out['import_jaxprop_s']:.2f} s)\n  breakdown (empty cache): imports "
        f"{b['import_jax_s'] + b['import_jaxprop_s']:.2f} s, tracing {b['tracing_s']:.2f} s, lowering "
        f"{b['lowering_s']:.2f} s, XLA compilation {b['compilation_s']:.2f} s ({b['compilations']} compilations), "
        f"the rest of the fit {b['fit_s'] - b['tracing_s'] - b['lowering_s'] - b['compilation_s']:.2f} s, writing "
        f"{b['write_s'] * 1e3:.1f} ms",
        flush=True,
    )
    w = out.get("breakdown_warm")
    if w is not None:
        print(
            f"  breakdown (warm caches): tracing {w['tracing_s']:.2f} s ({w['traces']} traces), lowering "
            f"{w['lowering_s']:.2f} s, compilation requests {w['compilations']} ({w['cache_misses']} compiled, the "
            f"rest loaded from the cache) in {w['compilation_s']:.2f} s, fit {w['fit_s']:.2f} s\n  targets: "
            + ", ".join(f"{k} {'met' if v else 'MISSED'}" for k, v in out["targets"].items()),
            flush=True,
        )
    return out


DOCS = Path(__file__).resolve().parents[1] / "docs" / "performance.md"
BEGIN, END = "<!-- first-result:begin (benchmarks/first_result.py --docs) -->", "<!-- first-result:end -->"


def first_result_markdown(r: dict) -> str:
    """The time-to-first-result table and breakdown of `first_result(...)`, as docs/performance.md shows them."""
    floor = r["jax_floor_s"]
    t = r["targets"]

    def verdict(ok: bool) -> str:
        return "**met**" if ok else "**missed**"

    b, w = r["breakdown"], r.get("breakdown_warm") or {}
    rows = [
        "| | seconds | against the JAX floor | target |",
        "|---|---|---|---|",
        f"| JAX floor | {floor:.2f} | 1.0x | |",
        f"| plain SciPy fit script (unconstrained, 1 start, no checks) | {r['scipy_script_s']:.2f} | "
        f"{r['scipy_script_s'] / floor:.1f}x | |",
        f"| `import jaxprop.fitting` against `import jax` (`import jaxprop` alone, lazy: "
        f"{r['import_jaxprop_s']:.2f}) | {r['import_fitting_s']:.2f} against {r['import_jax_s']:.2f} "
        f"({r['import_overhead_s']:+.2f}) | | <= +0.3 s: {verdict(t['import_within_0.3_s'])} |",
        f"| `jaxprop fit`, empty caches | {r['cold_s']:.2f} | {r['cold_vs_floor']:.1f}x | <= 3x: "
        f"{verdict(t['cold_within_3x_floor'])} |",
        f"| `jaxprop fit`, warm caches | {r['warm_cache_s']:.2f} | {r['warm_vs_floor']:.1f}x | <= the SciPy script: "
        f"{verdict(t['warm_within_scipy'])} |",
        f"| `jaxprop fit` of a user's open-water table (data/examples), empty caches | {r['open_water_cold_s']:.2f} | "
        f"{r['open_water_cold_s'] / floor:.1f}x | |",
        f"| the same, warm caches | {r['open_water_warm_s']:.2f} | {r['open_water_warm_s'] / floor:.1f}x | <= the "
        f"SciPy script: {verdict(t['open_water_warm_within_scipy'])} |",
    ]
    text = "\n".join(rows) + "\n\n"
    text += (
        f"Breakdown with empty caches: imports {b['import_jax_s'] + b['import_jaxprop_s']:.2f} s, tracing "
        f"{b['tracing_s']:.2f} s, lowering {b['lowering_s']:.2f} s, XLA compilation {b['compilation_s']:.2f} s "
        f"({b['compilations']} compilations), the solve and all post-processing "
        f"{b['fit_s'] - b['tracing_s'] - b['lowering_s'] - b['compilation_s']:.2f} s, writing "
        f"{b['write_s'] * 1e3:.0f} ms."
    )
    if w:
        text += (
            f" With warm caches: tracing {w['tracing_s']:.2f} s ({w['traces']} traces, jax's own wrappers), "
            f"lowering {w['lowering_s']:.2f} s (the exported programs are read back), {w['compilations']} "
            f"compilation requests of which {w['cache_misses']} compiled (the rest loaded from the persistent "
            f"cache, {w['compilation_s']:.2f} s), the whole fit {w['fit_s']:.2f} s."
        )
    o = r.get("breakdown_open_water_first")
    if o:
        text += (
            f" The open-water table fitted for the first time, with the caches that the default propeller alone "
            f"filled: {o['cache_misses']} programs compiled and {o['traces']} traces ({o['tracing_s']:.2f} s), "
            f"the whole fit {o['fit_s']:.2f} s"
            + (" (its data fall into the same shape buckets)." if o["cache_misses"] == 0 else ".")
        )
    return text + "\n"


README = Path(__file__).resolve().parents[1] / "README.md"
README_BEGIN = "<!-- first-result-summary:begin (benchmarks/first_result.py --docs) -->"
README_END = "<!-- first-result-summary:end -->"


def readme_summary(r: dict) -> str:
    """The one-paragraph breakdown of `first_result(...)` that the README's performance section shows."""
    b, w = r["breakdown"], r.get("breakdown_warm") or {}
    text = (
        f"Measured (benchmarks/first_result.py): `jaxprop fit` of the default propeller takes {r['cold_s']:.1f} s "
        f"with empty caches ({r['cold_vs_floor']:.1f}x the bare JAX floor of {r['jax_floor_s']:.2f} s: imports "
        f"{b['import_jax_s'] + b['import_jaxprop_s']:.1f} s, tracing {b['tracing_s']:.1f} s, lowering "
        f"{b['lowering_s']:.1f} s, XLA {b['compilation_s']:.1f} s, the solve and checks "
        f"{b['fit_s'] - b['tracing_s'] - b['lowering_s'] - b['compilation_s']:.1f} s)"
    )
    if w:
        text += (
            f" and {r['warm_cache_s']:.1f} s warm ({r['warm_vs_floor']:.1f}x: nothing traced, {w['compilations']} "
            f"programs loaded); a user's open-water table {r['open_water_warm_s']:.1f} s warm; a plain SciPy script "
            f"{r['scipy_script_s']:.2f} s."
        )
    return text + "\n"


def _replace_block(path: Path, begin: str, end: str, body: str) -> None:
    doc = path.read_text()
    if begin not in doc or end not in doc:
        raise SystemExit(f"{path}: the markers {begin!r} and {end!r} are missing")
    head, rest = doc.split(begin, 1)
    _, tail = rest.split(end, 1)
    atomic_write_text(path, head + begin + "\n" + body + end + tail)
    print(f"wrote {path}")


def write_docs(r: dict, path: Path = DOCS, readme: Path | None = README) -> None:
    """Replace the marked time-to-first-result section of docs/performance.md with `r`, and the README's summary of
    it (each atomically)."""
    _replace_block(path, BEGIN, END, first_result_markdown(r))
    if readme is not None and not math.isnan(r["cold_s"]):
        _replace_block(readme, README_BEGIN, README_END, readme_summary(r))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="benchmarks/first_result.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=3, help="fresh-process rounds (the minimum is kept)")
    parser.add_argument("--json", help="write the results here")
    parser.add_argument("--docs", action="store_true", help="write the table into docs/performance.md")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error("--rounds must be at least 1")
    out = first_result(args.rounds)
    if args.json:
        atomic_write_text(args.json, json.dumps(out, indent=1) + "\n")
        print(f"wrote {args.json}")
    if args.docs:
        write_docs(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
