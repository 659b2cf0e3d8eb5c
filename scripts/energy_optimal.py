"""Energy-optimal manoeuvres of a MEDUSA-like vehicle with two T200-class thrusters, for four propeller models.

The seed paper's motivation, at small scale: choose the motor voltages (piecewise constant) so that the vehicle
moves a given distance (surge case) or reaches a position and heading (planar case, differential thrust) and comes
back to rest with its shafts stopped, spending as little electrical energy as possible. Solved twice per model:
trust-region Newton with exact Hessians (`jaxprop.sim.ExactNewton`, an optimistix minimiser), and L-BFGS
(optax), from the same start.

Models (all scaled to the T200's 16 V bollard thrust and torque, Remark 1):
  L   the L-model fitted to Wageningen B4-70 P/D 1.4 (fits/results/b4-70-pd1.4.json),
  O   the published Fourier series it was fitted to (30 harmonics),
  H   Healey's approximation of that series,
  1Q  the first-quadrant open-water polynomial of that series extended to all quadrants by symmetry,
  K4  the harmonic lift/drag model of order 4 fitted to that series over the whole circle
      (fits/results/harmonic-4/b4-70-pd1.4.json).

    .venv/bin/python scripts/energy_optimal.py [--quick | --grids quick,full] [--starts N] [--out DIR]
        [--models L,O,H,1Q,K4] [--cases surge,planar]

Each (case, grid, model) is solved from N starts: the hand-made one (accelerate, then brake) and N - 1 random
perturbations of it (seeded, so runs repeat). Writes DIR/energy_optimal.json (every number below),
DIR/<case>_trajectories.png and DIR/<case>_convergence.png (first grid, first start), and prints a table per run and
a summary: per method, how many starts converged and to which energies (best, median, worst), and how many reached
the best energy found for that model by any method to 0.5 %. Default DIR: out/energy_optimal.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from jaxprop.cli import configure_jax

configure_jax()  # float64 and the persistent compilation cache, as for the `jaxprop` command

import numpy as np  # noqa: E402

import jaxprop as jp  # noqa: E402
from jaxprop import plots  # noqa: E402
from jaxprop.analysis import open_water_extension  # noqa: E402
from jaxprop.data import atomic_write_text, dumps_strict  # noqa: E402
from jaxprop.sim import (  # noqa: E402
    Manoeuvre,
    PlanarVehicle,
    SurgeVehicle,
    Thruster,
    lbfgs,
    newton_trust_region,
)

ROOT = Path(__file__).resolve().parents[1]
SET = "b4-70-pd1.4"


def models() -> dict[str, jp.CoefficientModel]:
    o_model = jp.data.load(SET)
    stored = ROOT / "fits" / "results" / f"{SET}.json"
    l_model = jp.load_fit(stored) if stored.exists() else jp.fit(SET).model
    return {
        "L": l_model,
        # The harmonic evaluation: same values, but its second derivatives through the RK4 compile ~10x faster.
        "O": o_model.with_evaluation("harmonic"),
        "H": jp.HModel.from_model(o_model, float(l_model.pitch_angle)),
        "1Q": open_water_extension(o_model),
        "K4": jp.load_fit(ROOT / "fits" / "results" / "harmonic-4" / f"{SET}.json"),
    }


def perturbed_starts(z0: np.ndarray, count: int, seed: int = 0) -> list[np.ndarray]:
    """The hand-made start and `count - 1` random perturbations (normal, 0.15 of the voltage range, clipped)."""
    rng = np.random.default_rng(seed)
    out = [np.asarray(z0, dtype=float)]
    for _ in range(count - 1):
        out.append(np.clip(z0 + 0.15 * rng.standard_normal(z0.shape), -1.0, 1.0))
    return out


def summary_rows(results: dict) -> list[str]:
    """Per (case, grid, model, method): converged starts, their energies, and how many found the model's best."""
    rows = []
    for case_name, c in results["cases"].items():
        for grid, g in c["grids"].items():
            for label, runs in g["models"].items():
                energies = [r["energy_J"] for start in runs for r in start.values() if r["converged"]]
                best = min(energies) if energies else float("nan")
                for method in runs[0]:
                    e = np.asarray([start[method]["energy_J"] for start in runs if start[method]["converged"]])
                    near = int(np.sum(np.abs(e - best) <= 0.005 * abs(best))) if e.size else 0
                    text = f"{e.min():.2f} / {np.median(e):.2f} / {e.max():.2f}" if e.size else "-"
                    rows.append(
                        f"| {case_name} | {grid} | {label} | {method} | {e.size}/{len(runs)} | {text} "
                        f"| {near}/{len(runs)} |"
                    )
    return rows


def case(name: str, quick: bool) -> dict:
    """The manoeuvre of a case: vehicle, thruster handedness, target, horizon, grid, and the start."""
    intervals = 10 if quick else 20
    substeps = 40 if quick else 50
    if name == "surge":
        z0 = np.zeros((intervals, 1))
        z0[: intervals // 2] = 0.3
        z0[intervals // 2 :] = -0.05
        return dict(
            vehicle=SurgeVehicle.medusa(),
            hands=("right",),
            target=[5.0],
            horizon=10.0,
            intervals=intervals,
            substeps=substeps,
            z0=z0.ravel(),
            label="surge: 5 m in 10 s, rest to rest",
        )
    if name == "planar":
        intervals = intervals + intervals // 5
        z0 = np.zeros((intervals, 2))
        z0[: intervals // 2] = [-0.3, 0.3]  # port thruster left-handed: ahead is a negative voltage
        z0[intervals // 2 :] = [0.05, -0.05]
        return dict(
            vehicle=PlanarVehicle.medusa(),
            hands=("left", "right"),
            target=[4.0, 2.0, np.pi / 2],
            horizon=12.0,
            intervals=intervals,
            substeps=substeps,
            z0=z0.ravel(),
            label="planar: to (4 m N, 2 m E), heading 90 deg, in 12 s, rest to rest",
        )
    raise SystemExit(f"energy_optimal.py: unknown case {name!r} (choose surge, planar)")


def solve(problem: Manoeuvre, z0: np.ndarray, quick: bool) -> dict:
    runs = {}
    runs["newton-tr"] = newton_trust_region(problem.objective, z0, max_iter=150)
    runs["lbfgs"] = lbfgs(problem.objective, z0, max_iter=1000 if quick else 2500)
    out = {}
    for method, r in runs.items():
        out[method] = {
            "iterations": r.iterations,
            "evaluations": r.evaluations,
            "hessians": r.hessians,
            "converged": r.converged,
            "status": r.status,
            "quadratic": r.quadratic,
            "order": r.order,
            "objective": r.value,
            "grad_norm": r.grad_norm,
            "wall_time_s": r.wall_time,
            **problem.report(r.x).to_json(),
            "grad_norms": r.grad_norms,
            "x": [float(v) for v in r.x],
        }
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="coarser control grid only (about 4x faster)")
    parser.add_argument("--grids", default=None, help="control grids to run, e.g. quick,full (default: full)")
    parser.add_argument("--starts", type=int, default=1, help="starts per problem (1: the hand-made one)")
    parser.add_argument("--out", default=str(ROOT / "out" / "energy_optimal"))
    parser.add_argument("--models", default="L,O,H,1Q,K4")
    parser.add_argument("--cases", default="surge,planar")
    args = parser.parse_args()
    grids = (args.grids or ("quick" if args.quick else "full")).split(",")
    if set(grids) - {"quick", "full"} or args.starts < 1:
        raise SystemExit("energy_optimal.py: --grids takes quick and/or full, --starts a positive integer")
    all_models = models()
    chosen = args.models.split(",")
    unknown = sorted(set(chosen) - set(all_models))
    if unknown:
        raise SystemExit(f"energy_optimal.py: unknown models {unknown} (choose from {sorted(all_models)})")
    out = Path(args.out)
    results: dict = {"set": SET, "grids": grids, "starts": args.starts, "cases": {}}
    rows = []
    for case_name in args.cases.split(","):
        results["cases"][case_name] = {"grids": {}}
        for grid in grids:
            quick = grid == "quick"
            spec = case(case_name, quick)
            entry = {"label": spec["label"], "intervals": spec["intervals"], "substeps": spec["substeps"]}
            entry["models"] = {}
            results["cases"][case_name]["grids"][grid] = entry
            trajectories, histories = {}, {}
            for label in chosen:
                thrusters = [Thruster.t200(all_models[label], handedness=h) for h in spec["hands"]]
                problem = Manoeuvre(
                    spec["vehicle"],
                    thrusters,
                    spec["target"],
                    horizon=spec["horizon"],
                    intervals=spec["intervals"],
                    substeps=spec["substeps"],
                    penalty=1.0,
                    pose_scale=0.05,
                    speed_scale=0.05,
                )
                entry["models"][label] = []
                for k, z0 in enumerate(perturbed_starts(spec["z0"], args.starts)):
                    start = time.perf_counter()
                    solved = solve(problem, z0, quick)
                    print(
                        f"[{case_name} {grid} {label} start {k}: {time.perf_counter() - start:.0f} s]", file=sys.stderr
                    )
                    entry["models"][label].append(solved)
                    # Written after every run (atomically), so that a long run leaves its results so far.
                    atomic_write_text(out / "energy_optimal.json", dumps_strict(results, indent=1))
                    for method, r in solved.items():
                        rows.append((case_name, grid, label, k, method, r))
                    if k == 0 and grid == grids[0]:
                        trajectories[label] = problem.rollout(np.asarray(solved["newton-tr"]["x"]))
                        for method, r in solved.items():
                            histories[f"{label} {method}"] = r["grad_norms"]
            if grid == grids[0]:
                plots.manoeuvre_figure(trajectories, out / f"{case_name}_trajectories.png", spec["label"] + " (Newton)")
                plots.convergence_figure(histories, out / f"{case_name}_convergence.png", spec["label"])
    atomic_write_text(out / "energy_optimal.json", dumps_strict(results, indent=1))
    print(
        "| case | grid | model | start | method | iterations | evaluations | status | quadratic | energy (J) "
        "| |grad| | max terminal error |"
    )
    print("|" + "---|" * 12)
    for case_name, grid, label, k, method, r in rows:
        terminal = max(r["pose_error"], r["final_speed"])
        print(
            f"| {case_name} | {grid} | {label} | {k} | {method} | {r['iterations']} | {r['evaluations']} "
            f"| {r['status']} | {r['quadratic']} | {r['energy_J']:.2f} | {r['grad_norm']:.1e} | {terminal:.1e} |"
        )
    print()
    print("| case | grid | model | method | converged | energy best / median / worst (J) | at the model's best |")
    print("|" + "---|" * 7)
    print("\n".join(summary_rows(results)))
    print(f"wrote {out / 'energy_optimal.json'} and figures in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
