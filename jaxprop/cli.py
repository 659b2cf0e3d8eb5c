"""The `jaxprop` command: a thin face over the library (every number it prints comes from a library call).

The CLI, unlike the library, turns on float64 (`jax_enable_x64`) before it computes anything.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def _enable_x64() -> None:
    import jax

    jax.config.update("jax_enable_x64", True)


def _report(args: argparse.Namespace) -> int:
    import numpy as np

    import jaxprop as jp

    model = jp.LModel.paper()
    print("L-model of Häusler et al. (2013): c_Lmax = 0.5749, c_Dmin = 0.0273, c_Dmax = 1.0383,")
    print(f"  o_L = -1.6157 deg, o_D = 1.9309 deg, phi = atan(1.4/pi) = {np.rad2deg(float(model.pitch_angle)):.2f} deg")
    print()
    print("Open water (first quadrant)")
    print(f"{'J':>6} {'K_T':>8} {'10 K_Q':>8} {'eta_0':>8}")
    J = np.round(np.arange(0.0, 1.1 + 1e-9, 0.1), 10)
    k_t, k_q, eta = (np.asarray(x) for x in jp.open_water(model, J))
    for row in zip(J, k_t, 10 * k_q, eta, strict=True):
        print("{:6.2f} {:8.4f} {:8.4f} {:8.4f}".format(*row))
    prop = jp.Propeller(model, args.diameter, args.rho, handedness=args.handedness)
    print()
    print(
        f"Four quadrants: D = {args.diameter} m, rho = {args.rho} kg/m^3, {args.handedness}-handed "
        "(T > 0 pushes ahead; P = 2 pi n Q > 0 when the motor drives)"
    )
    print(
        f"{'n [1/s]':>8} {'v_a [m/s]':>10} {'beta [deg]':>11} {'quadrant':>12} {'T [N]':>9} {'Q [N m]':>9} {'P [W]':>9}"
    )
    sign = 1.0 if args.handedness == "right" else -1.0
    points = [(20.0, 0.0), (20.0, 1.0), (-20.0, 1.0), (-20.0, 0.0), (-20.0, -1.0), (20.0, -1.0), (0.0, 1.0)]
    for n, v_a in points:
        n = sign * n
        t, q = (float(x) for x in prop.thrust_torque(n, v_a))
        beta = float(jp.advance_angle(n, v_a, args.diameter, args.handedness))
        name = jp.quadrant_name(beta)
        p = float(prop.power(n, v_a)) + 0.0  # no "-0.00" at n = 0
        print(f"{n:8.1f} {v_a:10.2f} {np.rad2deg(beta) % 360:11.2f} {name:>12} {t:9.3f} {q:9.4f} {p:9.2f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="jaxprop", description="Four-quadrant propeller models in JAX.")
    sub = parser.add_subparsers(dest="command", required=True)
    report = sub.add_parser("report", help="open-water table and four-quadrant thrust/torque of the paper's L-model")
    report.add_argument("--diameter", type=float, default=0.1, help="propeller diameter D in m (default 0.1)")
    report.add_argument("--rho", type=float, default=1025.0, help="water density in kg/m^3 (default 1025)")
    report.add_argument("--handedness", choices=["right", "left"], default="right")
    report.set_defaults(func=_report)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    _enable_x64()
    try:
        return args.func(args)
    except (ValueError, KeyError, OSError) as error:
        # Bad input: one clear line naming what is wrong, no traceback.
        message = error.args[0] if isinstance(error, KeyError) and error.args else error
        print(f"jaxprop {args.command}: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
