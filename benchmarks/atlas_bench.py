"""Fits per second over the B-series atlas: `jp.fit_batch` of the L-model to the 1,140 designs of the Wageningen
B-series grid (Z = 2..7, 10 area ratios, 19 pitch ratios, as scripts/bseries_atlas.py fits them) against a SciPy
loop over the same problems, in the same run.

    .venv/bin/python benchmarks/atlas_bench.py [--designs N] [--json OUT]

Three rates, each in fits per second:

- `fit_batch`: the whole constrained fit of every design (18 starts, penalty stages, constraint checks, metrics,
  identifiability), one vmapped solver call per penalty stage for all designs at once;
- `solver`: the vmapped solver alone (`jaxprop.fitting.solve_batch`, one penalty stage), what `fit_batch` spends in
  compiled code;
- `scipy`: `scipy.optimize.least_squares(method="lm")` on the same designs' C_T and C_Q targets, the L-model in NumPy,
  one start, no constraints or checks: the loop a SciPy user would write.

`fit_batch` is timed on its second call (the first, which compiles, is reported too). Not a test.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

import jaxprop as jp  # noqa: E402
from jaxprop import fitting  # noqa: E402
from jaxprop.data import atomic_write_text  # noqa: E402


def designs(limit: int | None) -> list[str]:
    names = [
        f"bseries-{z}-{ae:.4f}-pd{pd:.4f}"
        for z in range(2, 8)
        for ae in np.linspace(0.30, 1.05, 10)
        for pd in np.linspace(0.5, 1.4, 19)
    ]
    return names if limit is None else names[:limit]


def _l_residuals(x, beta, c_t, c_q, phi):
    cl, cd_min, cd_max, o_l, o_d = x
    a = phi - beta
    lift = cl * np.sin(2 * (a - o_l))
    drag = (cd_max - cd_min) * (1 - np.cos(2 * (a - o_d))) / 2 + cd_min
    t = lift * np.cos(beta) - drag * np.sin(beta)
    q = 0.35 * (lift * np.sin(beta) + drag * np.cos(beta))
    return np.concatenate([t - c_t, (q - c_q) / 0.35])


def scipy_loop(problems) -> tuple[float, int]:
    from scipy.optimize import least_squares

    start = time.perf_counter()
    ok = 0
    for beta, c_t, c_q, phi in problems:
        sol = least_squares(_l_residuals, [0.4, 0.01, 0.8, 0.0, 0.0], args=(beta, c_t, c_q, phi), method="lm")
        ok += bool(sol.success)
    return time.perf_counter() - start, ok


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="benchmarks/atlas_bench.py", description=__doc__.split("\n\n")[0])
    parser.add_argument("--designs", type=int, default=None, help="only the first N designs (default: all 1140)")
    parser.add_argument("--json", help="write the results here")
    args = parser.parse_args(argv)
    if args.designs is not None and args.designs < 1:
        parser.error("--designs must be at least 1")
    names = designs(args.designs)
    sources = [jp.resolve(n) for n in names]
    config = fitting.FitConfig()
    prepared = [fitting.fit_data(s, config) for s in sources]
    problems = []
    for data, targets in prepared:
        used = np.asarray(data.w_t) > 0
        problems.append(
            (
                np.asarray(data.beta)[used],
                np.asarray(data.c_t)[used],
                np.asarray(data.c_q)[used],
                float(targets.pitch_angle),
            )
        )
    # The first call compiles the batch's programs for its shapes; the second is what a user's next call costs.
    start = time.perf_counter()
    jp.fit_batch(sources)
    t_cold = time.perf_counter() - start
    start = time.perf_counter()
    results = jp.fit_batch(sources)
    t_batch = time.perf_counter() - start
    problem = fitting.batch_problem(sources, config)
    run = lambda: jax.block_until_ready(  # noqa: E731
        fitting.solve_batch(problem.starts, problem.data, problem.settings, np.asarray(fitting.PENALTY_WEIGHTS[0]))
    )
    run()
    start = time.perf_counter()
    run()
    t_solver = time.perf_counter() - start
    t_scipy, scipy_ok = scipy_loop(problems)
    n = len(sources)
    out = {
        "designs": n,
        "fit_batch_first_call_s": t_cold,
        "fit_batch_s": t_batch,
        "fit_batch_fits_per_s": n / t_batch,
        "fit_batch_succeeded": sum(r.success for r in results),
        "solver_s": t_solver,
        "solver_fits_per_s": n / t_solver,
        "scipy_loop_s": t_scipy,
        "scipy_fits_per_s": n / t_scipy,
        "scipy_converged": scipy_ok,
        "fit_batch_vs_scipy": t_scipy / t_batch,
        "solver_vs_scipy": t_scipy / t_solver,
    }
    print(
        f"{n} designs: fit_batch {t_batch:.1f} s ({out['fit_batch_fits_per_s']:.1f} fits/s, "
        f"{out['fit_batch_succeeded']} succeeded), its solver alone {t_solver:.2f} s ({out['solver_fits_per_s']:.0f} "
        f"fits/s, 18 starts each), SciPy loop {t_scipy:.2f} s ({out['scipy_fits_per_s']:.0f} fits/s, 1 start, "
        f"unconstrained); fit_batch / SciPy {out['fit_batch_vs_scipy']:.2f}x, solver / SciPy "
        f"{out['solver_vs_scipy']:.2f}x (target 50x)",
        flush=True,
    )
    if args.json:
        atomic_write_text(args.json, json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
