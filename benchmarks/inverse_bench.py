"""Benchmark of the inverse thrust map (`jaxprop.propeller.shaft_speed`) against the forward map, in the same run.

    .venv/bin/python benchmarks/inverse_bench.py [--smoke] [--points N] [--rounds R] [--dtype float64|float32]
        [--fit fits/results/....json]

The model is by default the L-model fitted to B4-70 P/D 1.4 (fits/results/b4-70-pd1.4.json), D = 0.1 m, sea water.

0. The map: the time to build `inverse_map(propeller)` (first for this model kind, with compilation, then again for
   the same kind after clearing the cache) and its number of table segments.
1. Throughput: `Propeller.thrust` on N random (n, v_a) against `shaft_speed` on N random (T, v_a) over the same
   ranges (|n| <= 30 rev/s, |v_a| <= 3 m/s, |T| within the thrust those reach), all jitted (the propeller closed over,
   so its map is built at tracing and its tables are constants), interleaved, the best of R rounds after a warm-up,
   `block_until_ready` inside the timing. Timed: the forward map, `shaft_speed` (table and one Newton step) and the
   table alone (`inverse_map(propeller, polish=False)`). Printed: the time per point of each and the ratio of
   throughputs inverse/forward. The machine's load shows in the spread: compare numbers of one run.
2. Accuracy across the (T, v_a) plane, with and without the Newton step: the round trip
   `T(shaft_speed(T, v_a), v_a) - T` on a polar grid that covers every ratio T / v_a^2 (both signs of each),
   relative to `max(|T|, 0.5 rho A v_a^2)` and to `|T| + 0.5 rho A max|C_T| r^2` (the size of the terms of one thrust
   evaluation, which bounds what rounding allows), the thrust evaluated in float64.

`--smoke` runs tiny sizes (for CI: it keeps the script working, the numbers mean nothing).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxprop as jp  # noqa: E402
from jaxprop import propeller as inverse  # noqa: E402

FIT = Path(__file__).resolve().parent.parent / "fits" / "results" / "b4-70-pd1.4.json"
DIAMETER = 0.1


def interleaved(fns: dict, rounds: int) -> dict[str, float]:
    """Best time in s of each function over `rounds`, the functions run in turn after one warm-up call each."""
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            times[k].append(time.perf_counter() - t)
    return {k: min(v) for k, v in times.items()}


def cast(prop: jp.Propeller, dtype) -> jp.Propeller:
    return jax.tree.map(lambda a: a.astype(dtype) if jnp.issubdtype(a.dtype, jnp.floating) else a, prop)


def build_times(prop: jp.Propeller) -> dict[str, float]:
    """Seconds to build the map of `prop`: the first time (with compilation) and again (cache cleared)."""
    times = []
    for _ in range(2):
        inverse.clear_map_cache()
        t = time.perf_counter()
        imap = inverse.inverse_map(prop)
        jax.block_until_ready(imap.a0)
        times.append(time.perf_counter() - t)
    return {"build_first_s": times[0], "build_again_s": times[1], "segments": imap.segments}


def throughput(prop: jp.Propeller, points: int, rounds: int, dtype) -> dict[str, float]:
    rng = np.random.default_rng(0)
    n = jnp.asarray(rng.uniform(-30.0, 30.0, points), dtype)
    v_a = jnp.asarray(rng.uniform(-3.0, 3.0, points), dtype)
    t_max = float(jnp.max(jnp.abs(prop.thrust(n, v_a))))
    thrust = jnp.asarray(rng.uniform(-t_max, t_max, points), dtype)
    forward = jax.jit(prop.thrust)
    backward = jax.jit(lambda t, v: inverse.shaft_speed(prop, t, v))
    table = inverse.inverse_map(prop, polish=False)
    table_only = jax.jit(lambda t, v: inverse.shaft_speed(table, t, v))
    best = interleaved(
        {
            "forward": lambda: jax.block_until_ready(forward(n, v_a)),
            "inverse": lambda: jax.block_until_ready(backward(thrust, v_a)),
            "table": lambda: jax.block_until_ready(table_only(thrust, v_a)),
        },
        rounds,
    )
    return {
        "forward_ns_per_point": best["forward"] / points * 1e9,
        "inverse_ns_per_point": best["inverse"] / points * 1e9,
        "table_ns_per_point": best["table"] / points * 1e9,
        "throughput_ratio": best["forward"] / best["inverse"],
        "table_throughput_ratio": best["forward"] / best["table"],
    }


def accuracy(prop64: jp.Propeller, prop, samples: int, dtype) -> dict[str, float]:
    """Round-trip errors of `shaft_speed(prop, ...)` (`prop` a Propeller or an InverseMap) over the plane."""
    # A polar grid in (v_a, sign(T) sqrt|T|): every ratio T / v_a^2, both signs, at three magnitudes.
    angle = np.linspace(-np.pi, np.pi, samples)
    rows = []
    for radius in (0.01, 1.0, 10.0):
        v_a = radius * np.cos(angle)
        thrust = 50.0 * radius**2 * np.sign(np.sin(angle)) * np.sin(angle) ** 2
        rows.append((thrust, v_a))
    thrust = np.concatenate([r[0] for r in rows])
    v_a = np.concatenate([r[1] for r in rows])
    n = jax.jit(lambda t, v: inverse.shaft_speed(prop, t, v))(jnp.asarray(thrust, dtype), jnp.asarray(v_a, dtype))
    n = np.asarray(n, dtype=np.float64)
    back = np.asarray(prop64.thrust(n, v_a))
    half_rho_a = 0.5 * float(prop64.rho) * float(prop64.disk_area)
    c_max = float(jnp.max(jnp.abs(inverse.direction_constants(prop64.model, jnp.float64)[0])))
    r2 = v_a**2 + (0.7 * np.pi * DIAMETER * n) ** 2
    err = np.abs(back - thrust)
    dynamic = np.maximum(np.abs(thrust), half_rho_a * v_a**2)
    return {
        "points": int(thrust.size),
        "all_finite": bool(np.all(np.isfinite(n))),
        "max_rel_error_of_T": float(np.max(np.divide(err, dynamic, out=err.copy(), where=dynamic > 0))),
        "max_rel_error_of_terms": float(np.max(err / (np.abs(thrust) + half_rho_a * c_max * r2))),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, quickly (CI)")
    parser.add_argument("--points", type=int, default=10**6, help="points of the throughput run (default 10^6)")
    parser.add_argument("--rounds", type=int, default=7, help="timed rounds, best kept (default 7)")
    parser.add_argument("--dtype", choices=("float64", "float32"), default="float64")
    parser.add_argument("--fit", type=Path, default=FIT, help="a fit result (default: the L-model of B4-70 P/D 1.4)")
    args = parser.parse_args(argv)
    points, rounds, samples = (10**4, 2, 201) if args.smoke else (args.points, args.rounds, 20001)
    dtype = jnp.dtype(args.dtype)
    prop64 = jp.Propeller(jp.load_fit(args.fit), DIAMETER)
    prop = cast(prop64, dtype)
    kind = type(prop64.model).__name__
    print(f"model: {kind} of {args.fit.name}, D = {DIAMETER} m, {args.dtype}, {jax.devices()[0].platform}")
    inverse.check_invertible(prop64)  # not part of the build times below
    built = build_times(prop)
    print(
        f"map: {built['segments']} segments, built in {built['build_first_s']:.2f} s the first time for this model "
        f"kind (with compilation), {built['build_again_s']:.3f} s again"
    )
    speed = throughput(prop, points, rounds, dtype)
    print(
        f"throughput, {points} points, best of {rounds}: forward {speed['forward_ns_per_point']:.2f} ns/point, "
        f"inverse {speed['inverse_ns_per_point']:.2f} ns/point, inverse/forward throughput "
        f"{speed['throughput_ratio']:.3f} (1/{1 / speed['throughput_ratio']:.1f}); table alone "
        f"{speed['table_ns_per_point']:.2f} ns/point, {speed['table_throughput_ratio']:.3f} "
        f"(1/{1 / speed['table_throughput_ratio']:.1f})"
    )
    variants = {"shaft_speed": prop, "table alone": dataclasses.replace(inverse.inverse_map(prop), polish=False)}
    for label, target in variants.items():
        acc = accuracy(prop64, target, samples, dtype)
        print(
            f"accuracy ({label}), {acc['points']} (T, v_a) points, both signs, T/v_a^2 from 0 to inf: all finite "
            f"{acc['all_finite']}, max |T(n) - T| / max(|T|, 0.5 rho A v_a^2) = {acc['max_rel_error_of_T']:.2e}, "
            f"/ (|T| + 0.5 rho A max|C_T| r^2) = {acc['max_rel_error_of_terms']:.2e}"
        )
    if args.smoke:
        print("(smoke sizes: the numbers above are not measurements)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
