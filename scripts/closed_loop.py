"""Closed-loop speed tracking with a thrust allocator built on the inverse thrust map, integrated by diffrax, and the
gradient of a closed-loop cost with respect to the controller's gains through the whole simulation.

A MEDUSA-like vehicle (surge axis) with a counter-rotating pair of T200-class thrusters (port left-handed, starboard
right-handed), their propellers the order-4 harmonic model fitted to Wageningen B4-70 P/D 1.4
(fits/results/harmonic-4/b4-70-pd1.4.json, scaled to the T200's 16 V bollard point). The reference speed goes
0 -> 1 m/s -> 0 (smooth transitions of 3 s, 3 s hold). The controller (`jaxprop.sim.SpeedController`) demands a
thrust from a PI law plus a model-based feed-forward; the allocator shares it between the thrusters and turns each
share into the steady-state voltage at the thruster's advance speed (`jaxprop.voltage_for_thrust`), smoothly
limited to 16 V. The cost is `integral e^2 dt + w E_electrical`.

    .venv/bin/python scripts/closed_loop.py [--out DIR] [--steps N] [--solver rk4|tsit5] [--weight W]

Prints the tracking error and energy of a run with deliberately poor gains, the cost's gradient with respect to
(kp, ki, kff) and its central-difference check, then N steps of gradient descent (optax Adam, its step decaying
geometrically, on the logarithms of the gains, so they stay positive) with the cost at each step. Writes
DIR/closed_loop.json (every number printed) and DIR/closed_loop.png (speed, error, voltages and thrusts before and
after). Default DIR: out/closed_loop.

The cost and its gradient use `--solver`: `rk4` (default: fixed steps of 10 ms, so the cost is one smooth function
of the gains and the finite differences check the gradient to their own O(h^2) error) or `tsit5` (adaptive,
rtol 1e-8: the accepted steps change with the gains, so the check is looser). The figures' runs use Tsit5.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from jaxprop.cli import configure_jax

configure_jax()  # float64 and the persistent compilation cache, as for the `jaxprop` command

import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import optax  # noqa: E402

import jaxprop as jp  # noqa: E402
from jaxprop import sim as control  # noqa: E402
from jaxprop.data import atomic_write, atomic_write_text, dumps_strict  # noqa: E402
from jaxprop.sim import (  # noqa: E402
    SurgeVehicle,
    Thruster,
)

ROOT = Path(__file__).resolve().parents[1]
FIT = ROOT / "fits" / "results" / "harmonic-4" / "b4-70-pd1.4.json"
GAIN_NAMES = ("kp", "ki", "kff")
#: Deliberately poor start: a soft PI and half the feed-forward.
START_GAINS = (50.0, 10.0, 0.5)
HORIZON = 11.0  # s: the reference is back to 0 at 9.5 s


def build() -> control.ClosedLoop:
    model = jp.load_fit(FIT)
    pair = [Thruster.t200(model, handedness="left"), Thruster.t200(model)]
    profile = control.SpeedProfile(speed=1.0, start=0.5, rise=3.0, hold=3.0, fall=3.0)
    return control.ClosedLoop(SurgeVehicle.medusa(), pair, control.SpeedController(*START_GAINS), profile)


def with_gains(loop: control.ClosedLoop, gains: jax.Array) -> control.ClosedLoop:
    return eqx.tree_at(lambda c: (c.controller.kp, c.controller.ki, c.controller.kff), loop, tuple(gains))


def solver_options(name: str) -> control.SolveOptions:
    """The integration of the cost and its gradient: fixed-step RK4 at 10 ms, or adaptive Tsit5."""
    if name == "rk4":
        return control.SolveOptions.fixed(0.01, max_steps=2048)
    return control.SolveOptions(dt0=1e-3, rtol=1e-8, atol=1e-10, max_steps=16384)


def figure(runs: dict[str, control.ClosedLoopResult], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(9.5, 6.4))
    styles = {"start": {"color": "tab:red", "linewidth": 1.2}, "tuned": {"color": "tab:blue", "linewidth": 1.6}}
    first = next(iter(runs.values()))
    axes[0, 0].plot(first.time, first.reference, color="k", linestyle="--", linewidth=1.0, label="reference")
    for label, r in runs.items():
        style = styles[label]
        axes[0, 0].plot(r.time, r.speed, label=f"{label}", **style)
        axes[0, 1].plot(r.time, 1e3 * r.error, label=label, **style)
        for i, side in enumerate(("port (left-handed)", "starboard")):
            extra = {"linestyle": ":" if i == 0 else "-"}
            axes[1, 0].plot(r.time, r.voltage[:, i], label=f"{label} {side}", **{**style, **extra})
        axes[1, 1].plot(r.time, r.demand, label=f"{label} demand", **{**style, "linestyle": "--"})
        axes[1, 1].plot(r.time, r.thrust.sum(axis=1), label=f"{label} actual", **style)
    axes[0, 0].set(xlabel="t (s)", ylabel="surge speed u (m/s)")
    axes[0, 1].set(xlabel="t (s)", ylabel="speed error u_ref - u (mm/s)")
    axes[1, 0].set(xlabel="t (s)", ylabel="motor voltage (V)")
    axes[1, 1].set(xlabel="t (s)", ylabel="total thrust (N)")
    for ax in axes.flat:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.suptitle("Closed-loop surge speed tracking, thrust allocation by the inverse thrust map (2 x T200, K4 model)")
    fig.tight_layout()
    try:
        return atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=110, bbox_inches="tight"))
    finally:
        plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("out/closed_loop"), help="output folder")
    parser.add_argument("--steps", type=int, default=10, help="gradient-descent steps (default 10)")
    parser.add_argument("--solver", choices=("rk4", "tsit5"), default="rk4", help="solver of the cost and gradient")
    parser.add_argument("--weight", type=float, default=1e-5, help="energy weight w in m^2/s per J (default 1e-5)")
    parser.add_argument(
        "--learning-rate", type=float, default=0.1, help="first Adam step on the log-gains (default 0.1)"
    )
    parser.add_argument("--decay", type=float, default=0.9, help="factor on the Adam step per step (default 0.9)")
    args = parser.parse_args(argv)
    if args.steps < 0 or not np.isfinite(args.weight) or args.weight < 0 or not args.learning_rate > 0:
        parser.error("--steps must be >= 0, --weight finite and >= 0, --learning-rate > 0")
    if not 0 < args.decay <= 1:
        parser.error("--decay must be in (0, 1]")
    loop = build()
    options = solver_options(args.solver)
    doc: dict = {"fit": str(FIT.relative_to(ROOT)), "solver": args.solver, "energy_weight": args.weight}

    def cost(gains):
        return control.closed_loop_cost(with_gains(loop, gains), HORIZON, args.weight, options=options)

    value_and_grad = jax.jit(jax.value_and_grad(cost))
    forward = jax.jit(cost)

    # 1. A run with the poor start gains.
    tick = time.perf_counter()
    start = control.simulate_closed_loop(loop, HORIZON, samples=1101, options=control.SolveOptions(dt0=1e-3))
    print(
        f"start gains {dict(zip(GAIN_NAMES, START_GAINS, strict=True))}: rms error {1e3 * start.rms_error:.2f} "
        f"mm/s, max {1e3 * start.max_abs_error:.2f} mm/s, electrical energy {start.electrical_energy:.1f} J, "
        f"{start.steps} Tsit5 steps ({time.perf_counter() - tick:.1f} s with compilation)"
    )
    doc["start"] = start.summary()

    # 2. The gradient and its central-difference check (relative steps h).
    gains = jnp.asarray(START_GAINS)
    tick = time.perf_counter()
    value, grad = value_and_grad(gains)
    compile_s = time.perf_counter() - tick
    tick = time.perf_counter()
    value_and_grad(gains)[1].block_until_ready()
    run_s = time.perf_counter() - tick
    print(
        f"cost {float(value):.6g} m^2/s; gradient {np.asarray(grad)} ({compile_s:.1f} s first call, {run_s:.2f} s "
        "after)"
    )
    checks = {}
    for h in (1e-3, 1e-4):
        fd = np.array(
            [
                (forward(gains * (1 + h * e)) - forward(gains * (1 - h * e))) / (2 * h * gains[i])
                for i, e in enumerate(jnp.eye(3))
            ]
        )
        rel = np.abs(fd / np.asarray(grad) - 1.0)
        checks[str(h)] = {"finite_difference": fd.tolist(), "relative_error": rel.tolist()}
        print(f"  central differences, relative step {h:g}: {fd}  relative error {np.array2string(rel, precision=2)}")
    doc["gradient"] = {
        "cost": float(value),
        "gains": list(START_GAINS),
        "gradient": np.asarray(grad).tolist(),
        "checks": checks,
        "first_call_s": compile_s,
        "call_s": run_s,
    }

    # 3. Gradient descent on the log-gains.
    # A decaying step: the cost is dominated by the feed-forward gain, whose optimum (near 1) a constant Adam step
    # overshoots.
    optimiser = optax.adam(optax.exponential_decay(args.learning_rate, transition_steps=1, decay_rate=args.decay))
    log_gains = jnp.log(gains)
    state = optimiser.init(log_gains)
    history = []
    for step in range(args.steps + 1):
        value, grad = value_and_grad(jnp.exp(log_gains))
        history.append({"step": step, "cost": float(value), "gains": np.exp(np.asarray(log_gains)).tolist()})
        print(
            f"  step {step}: cost {float(value):.6g}  gains "
            + "  ".join(f"{n}={g:.4g}" for n, g in zip(GAIN_NAMES, np.exp(np.asarray(log_gains)), strict=True))
        )
        if step == args.steps:
            break
        updates, state = optimiser.update(grad * jnp.exp(log_gains), state)  # chain rule: d/d(log g) = g d/dg
        log_gains = optax.apply_updates(log_gains, updates)
    doc["descent"] = history
    tuned_gains = history[-1]["gains"]

    # 4. The tuned run, and the outputs.
    tuned = control.simulate_closed_loop(
        with_gains(loop, jnp.asarray(tuned_gains)), HORIZON, samples=1101, options=control.SolveOptions(dt0=1e-3)
    )
    print(
        f"tuned gains: rms error {1e3 * tuned.rms_error:.2f} mm/s, max {1e3 * tuned.max_abs_error:.2f} mm/s, "
        f"electrical energy {tuned.electrical_energy:.1f} J"
    )
    doc["tuned"] = tuned.summary()
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "closed_loop.json", dumps_strict(doc))
    png = figure({"start": start, "tuned": tuned}, args.out / "closed_loop.png")
    print(f"wrote {args.out / 'closed_loop.json'} and {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
