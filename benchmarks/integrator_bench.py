"""Benchmark: Hessians of the energy-optimal objective through diffrax's fixed-step RK4 against the hand-written
`lax.scan` RK4 of `jaxprop.sim.final_state`, measured in the same run.

    .venv/bin/python benchmarks/integrator_bench.py [--smoke] [--repeats R] [--out docs/integrator_bench.json]
    .venv/bin/python benchmarks/integrator_bench.py --render    # docs/integrator.md from the stored JSON only

The problem is the one of scripts/energy_optimal.py (the quick grid): a MEDUSA-like vehicle with T200-class
thrusters driven by the K4 harmonic fit of B4-70 P/D 1.4 (fits/results/harmonic-4/b4-70-pd1.4.json), surge (5 m in
10 s, 10 intervals of 40 RK4 steps) and planar (12 intervals of 40 steps, two thrusters). The objective is
`Manoeuvre.objective` with its final state computed two ways:

* `scan`: the hand-written RK4 in a nested `lax.scan` that `jaxprop.sim.final_state` used before this measurement
  (kept here, on the public `jaxprop.sim.VehicleField`, as the baseline);
* `diffrax_direct`: per control interval, `diffrax.diffeqsolve` of `jaxprop.sim.VehicleField` with
  `jaxprop.sim.RK4()` (the classic RK4 tableau as a diffrax solver: diffrax 0.7 ships none),
  `diffrax.ConstantStepSize()` and `diffrax.DirectAdjoint()`, chained over the intervals by `lax.scan` (each
  voltage held over whole steps, as `final_state` holds it; one solve over the whole horizon would let the last
  stage of a step read the next interval's voltage).

Both Hessians are `jax.hessian` (forward over reverse), jitted. diffrax's default adjoint,
`RecursiveCheckpointAdjoint`, gives no Hessian at all: its backward pass is a `custom_vjp`, which forward mode
cannot differentiate ("can't apply forward-mode autodiff (jvp) to a custom_vjp function", diffrax 0.7.2), and
reverse over reverse fails on its while loop; hence `DirectAdjoint` for second derivatives.

For each: the compile time of the jitted Hessian (first call, `block_until_ready`), then the minimum over R repeats
of one Hessian evaluation, and the ratio of that time to the scan baseline's; the largest relative difference of
each Hessian from the baseline's (the methods are the same RK4, so it is rounding). Writes the JSON file (every
number printed) and docs/integrator.md (the tables, from the JSON), and prints a table. The machine's load shows
in the spread: compare numbers of one run only. The scan runs first and so also pays for what both share the first
time (the model's tracing): its compile time is an upper bound.

`--smoke` runs a tiny grid (for CI: it keeps the script working, the numbers mean nothing).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import diffrax  # noqa: E402
import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxprop as jp  # noqa: E402
from jaxprop.sim import (  # noqa: E402
    ENERGY_TERMS,
    RK4,
    Manoeuvre,
    PlanarVehicle,
    SurgeVehicle,
    Thruster,
    VehicleField,
    initial_state,
)

ROOT = Path(__file__).resolve().parents[1]
FIT = ROOT / "fits" / "results" / "harmonic-4" / "b4-70-pd1.4.json"


def manoeuvres(smoke: bool) -> dict[str, tuple[Manoeuvre, np.ndarray]]:
    """The two cases of scripts/energy_optimal.py on its quick grid (`--smoke`: 3 intervals of 4 steps), each with
    the hand-made start (accelerate, then brake) as the point where the Hessian is taken."""
    k4 = jp.load_fit(FIT)
    intervals, substeps = (3, 4) if smoke else (10, 40)
    surge_z = np.where(np.arange(intervals) < intervals // 2, 0.3, -0.05)[:, None]
    surge = Manoeuvre(SurgeVehicle.medusa(), [Thruster.t200(k4)], [5.0], 10.0, intervals, substeps)
    planar_intervals = intervals + intervals // 5
    planar_z = np.where(
        (np.arange(planar_intervals) < planar_intervals // 2)[:, None], [-0.3, 0.3], [0.05, -0.05]
    )  # port thruster left-handed: ahead is a negative voltage
    planar = Manoeuvre(
        PlanarVehicle.medusa(),
        [Thruster.t200(k4, handedness="left"), Thruster.t200(k4)],
        [4.0, 2.0, np.pi / 2],
        12.0,
        planar_intervals,
        substeps,
    )
    return {"surge": (surge, surge_z.ravel()), "planar": (planar, planar_z.ravel())}


def scan_final(m: Manoeuvre, voltages: jax.Array):
    """The final state of `m` under `voltages` (N, M) by the hand-written RK4 at m.dt in a nested `lax.scan` (the
    integrator `jaxprop.sim.final_state` had before it moved to diffrax)."""
    field = VehicleField(m.vehicle, m.thrusters)
    dt = jnp.asarray(m.dt)

    def rk4_step(s, voltage):
        def add(state, k, h):
            return jax.tree.map(lambda a, b: a + h * b, state, k)

        k1 = field(0.0, s, voltage)
        k2 = field(0.0, add(s, k1, 0.5 * dt), voltage)
        k3 = field(0.0, add(s, k2, 0.5 * dt), voltage)
        k4 = field(0.0, add(s, k3, dt), voltage)
        return jax.tree.map(lambda y, a, b, c, d: y + dt / 6.0 * (a + 2.0 * b + 2.0 * c + d), s, k1, k2, k3, k4)

    def interval(s, voltage):
        return jax.lax.scan(lambda s, _: (rk4_step(s, voltage), None), s, None, length=m.substeps)[0], None

    return jax.lax.scan(interval, initial_state(m.vehicle, m.thrusters), voltages)[0]


def diffrax_final(m: Manoeuvre, voltages: jax.Array, adjoint: diffrax.AbstractAdjoint):
    """The final state of `m` under `voltages` (N, M) by diffrax's RK4 at m.dt, one solve per control interval."""
    field = diffrax.ODETerm(VehicleField(m.vehicle, m.thrusters))
    span = m.dt * m.substeps

    def interval(y, inputs):
        k, voltage = inputs
        t0 = k * span
        sol = diffrax.diffeqsolve(
            field,
            RK4(),
            t0,
            t0 + span,
            m.dt,
            y,
            args=voltage,
            saveat=diffrax.SaveAt(t1=True),
            stepsize_controller=diffrax.ConstantStepSize(),
            max_steps=m.substeps + 1,
            adjoint=adjoint,
        )
        return jax.tree.map(lambda a: a[-1], sol.ys), None

    ks = jnp.arange(voltages.shape[0], dtype=voltages.dtype)
    return jax.lax.scan(interval, initial_state(m.vehicle, m.thrusters), (ks, voltages))[0]


def objective(m: Manoeuvre, final_of):
    """`Manoeuvre.objective` with the final state from `final_of(voltages)`."""

    def f(z):
        final = final_of(m.voltages(z))
        energy = final.energy[ENERGY_TERMS.index("electrical")] / m.energy_scale
        excess = jnp.maximum(jnp.abs(z) - 1.0, 0.0)
        return energy + 0.5 * m.penalty * (jnp.sum(m.residuals(final) ** 2) + jnp.sum(excess**3))

    return f


def hessians(m: Manoeuvre) -> dict[str, object]:
    scan = objective(m, lambda v: scan_final(m, v))
    direct = objective(m, lambda v: diffrax_final(m, v, diffrax.DirectAdjoint()))
    return {
        "scan": eqx.filter_jit(jax.hessian(scan)),
        "diffrax_direct": eqx.filter_jit(jax.hessian(direct)),
    }


def measure(m: Manoeuvre, z: np.ndarray, repeats: int) -> dict[str, dict[str, float]]:
    z = jnp.asarray(z)
    out: dict[str, dict[str, float]] = {}
    values = {}
    fns = hessians(m)
    for name, fn in fns.items():
        start = time.perf_counter()
        values[name] = np.asarray(jax.block_until_ready(fn(z)))
        out[name] = {"compile_s": time.perf_counter() - start}
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeats):  # interleaved, so that a change of load hits every method alike
        for name, fn in fns.items():
            start = time.perf_counter()
            jax.block_until_ready(fn(z))
            times[name].append(time.perf_counter() - start)
    base = min(times["scan"])
    scale = float(np.max(np.abs(values["scan"])))
    for name in fns:
        best = min(times[name])
        out[name].update(
            hessian_s=best,
            ratio_to_scan=best / base,
            compile_ratio_to_scan=out[name]["compile_s"] / out["scan"]["compile_s"],
            max_abs_difference_over_max_abs=float(np.max(np.abs(values[name] - values["scan"]))) / scale,
        )
    return out


# Replace the hand-written RK4 by diffrax only if diffrax's Hessian is at most this many times slower (issue 22).
THRESHOLD = 1.5


def render(results: dict) -> str:
    """docs/integrator.md: the measured tables and what they decide, from the benchmark's JSON."""
    lines = [
        "# Integrators for second derivatives: diffrax RK4 against the hand-written scan RK4",
        "",
        "Generated by `benchmarks/integrator_bench.py` from `docs/integrator_bench.json` (do not edit by hand; rerun",
        "the script). The question (issue 22): does diffrax with a fixed-step RK4 (`jaxprop.sim.RK4`,",
        "`diffrax.ConstantStepSize`) and `diffrax.DirectAdjoint` give Hessians of the energy-optimal objective",
        "(`Manoeuvre.objective`, scripts/energy_optimal.py, quick grid) as fast as the hand-written",
        "`lax.scan` RK4 `jaxprop.sim.final_state` used? Both integrate the same equations with the same steps, so",
        "the Hessians agree to rounding.",
        "`diffrax.RecursiveCheckpointAdjoint` (diffrax's default) gives no Hessian: forward mode cannot differentiate",
        "its `custom_vjp`.",
        "",
        f"jax {results['jax']}, diffrax {results['diffrax']}, {results['machine']}; minimum of {results['repeats']}",
        "interleaved repeats (the machine is shared: compare the ratios, measured in one run, not the times).",
        "",
    ]
    worst = 0.0
    for name, case in results["cases"].items():
        lines += [
            f"## {name}: {case['intervals']} intervals x {case['substeps']} RK4 steps, {case['variables']} variables",
            "",
            "| integrator | compile (s) | Hessian (ms) | time / scan | compile / scan | max diff / max |",
            "|---|---:|---:|---:|---:|---:|",
        ]
        for method in ("scan", "diffrax_direct"):
            r = case[method]
            lines.append(
                f"| {method} | {r['compile_s']:.1f} | {1e3 * r['hessian_s']:.1f} | {r['ratio_to_scan']:.2f} | "
                f"{r['compile_ratio_to_scan']:.2f} | {r['max_abs_difference_over_max_abs']:.1e} |"
            )
        worst = max(worst, case["diffrax_direct"]["ratio_to_scan"])
        lines.append("")
    verdict = (
        f"diffrax is within {THRESHOLD}x of the scan RK4 in every case (worst {worst:.2f}x): one integrator path "
        "(diffrax) is enough."
        if worst <= THRESHOLD
        else f"diffrax's Hessian is {worst:.2f}x the scan RK4's in the worst case, over the {THRESHOLD}x allowed: the "
        "hand-written `lax.scan` RK4 would stay for `simulate`, `final_state` and the energy-optimal problem (second "
        "derivatives), and diffrax for the closed loops (adaptive steps, first derivatives)."
    )
    lines += ["## Decision", "", verdict, ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="tiny grid, for CI (the numbers mean nothing)")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats per method (the minimum is kept)")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "integrator_bench.json")
    parser.add_argument("--render", action="store_true", help="only rewrite docs/integrator.md from the JSON")
    args = parser.parse_args(argv)
    page = ROOT / "docs" / "integrator.md"
    if args.render:
        page.write_text(render(json.loads(args.out.read_text())))
        print(f"wrote {page}")
        return
    if args.repeats < 1:
        raise SystemExit("integrator_bench.py: --repeats must be >= 1")
    results = {
        "what": "Hessian of Manoeuvre.objective (scripts/energy_optimal.py, quick grid): diffrax RK4 vs lax.scan RK4",
        "jax": jax.__version__,
        "diffrax": diffrax.__version__,
        "machine": f"{platform.machine()}, {jax.devices()[0].device_kind}",
        "repeats": args.repeats,
        "smoke": args.smoke,
        "cases": {},
    }
    for name, (m, z) in manoeuvres(args.smoke).items():
        case = measure(m, z, args.repeats)
        results["cases"][name] = {"intervals": m.intervals, "substeps": m.substeps, "variables": m.size, **case}
        print(f"{name}: {m.intervals} intervals x {m.substeps} steps, {m.size} variables")
        print(
            f"  {'method':20s} {'compile s':>10s} {'hessian ms':>11s} {'ratio':>7s} {'compile ratio':>14s} {'diff':>9s}"
        )
        for method, r in case.items():
            print(
                f"  {method:20s} {r['compile_s']:10.2f} {1e3 * r['hessian_s']:11.2f} {r['ratio_to_scan']:7.2f} "
                f"{r['compile_ratio_to_scan']:14.2f} {r['max_abs_difference_over_max_abs']:9.1e}"
            )
    if not args.smoke:
        args.out.write_text(json.dumps(results, indent=2) + "\n")
        page.write_text(render(results))
        print(f"wrote {args.out} and {page}")


if __name__ == "__main__":
    main()
