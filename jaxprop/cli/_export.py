"""The `jaxprop export` command: parser (`add_arguments`) and runner (`run`), wired into jaxprop/cli.py.

    jaxprop export SOURCE --format {beta-table,open-water,fourier,c,fmu,thrust-map} --out PATH [options]

Errors are ValueErrors (bad input) or OSErrors (a missing compiler or FMI headers, a directory as --out), which the
`jaxprop` command prints as one line with exit status 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ._fit import add_force_argument, check_outputs, number, whole_number

FORMATS = ("beta-table", "open-water", "fourier", "c", "fmu", "thrust-map")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `jaxprop export` to `parser` (a sub-parser)."""
    parser.add_argument(
        "source",
        help="a bundled name, NAME:H, NAME:openwater, paper, a fit result .json, a Fourier "
        ".csv (docs/data-formats.md, 'Sources')",
    )
    parser.add_argument("--format", required=True, choices=FORMATS, help="what to write (docs/export.md)")
    parser.add_argument("--out", required=True, help="output file: .csv/.json (tables), .c (C; the .h beside it), .fmu")
    add_force_argument(parser)
    parser.add_argument(
        "--scaling",
        choices=["plain", "published"],
        default="plain",
        help="fourier: the coefficients' scaling ('published': 100 C_T* and -1000 C_Q*)",
    )
    parser.add_argument(
        "--source-scaling",
        choices=["plain", "published"],
        default=None,
        help="for a Fourier CSV source: the scaling it is written in",
    )
    parser.add_argument("--step", type=number, default=1.0, metavar="DEG", help="beta-table: step in degrees (1)")
    parser.add_argument(
        "--order", type=whole_number, help="fourier: highest harmonic K (default: the model's, else 30)"
    )
    parser.add_argument("--j-min", type=number, default=0.0, help="open-water: first J (0)")
    parser.add_argument("--j-max", type=number, help="open-water: last J (default 1.1 times the zero-thrust J)")
    parser.add_argument("--j-step", type=number, default=0.01, help="open-water: J step (0.01)")
    parser.add_argument(
        "--thruster",
        choices=["t200"],
        help="c, fmu, thrust-map: the T200 thruster preset around "
        "the model (D = 0.076 m, its motor, bollard-corrected; --rho default 1000); fmu needs it, "
        "thrust-map needs it or --diameter",
    )
    parser.add_argument(
        "--diameter",
        type=number,
        help="c, thrust-map: a bare propeller of this diameter in m (not with --thruster, which sets it)",
    )
    parser.add_argument(
        "--rho",
        type=number,
        help="c, fmu, thrust-map: water density in kg/m^3 (default 1025 for a "
        "bare propeller, 1000 for --thruster t200)",
    )
    parser.add_argument(
        "--handedness",
        choices=["right", "left"],
        help="c, fmu, thrust-map: handedness of the propeller (default right)",
    )
    parser.add_argument("--prefix", help="c: the C identifier starting every public name (default: the file stem)")
    parser.add_argument("--max-step", type=number, default=1e-4, help="fmu: largest RK4 substep in s (1e-4)")
    parser.add_argument("--fmi-headers", help="fmu: folder with the FMI 2.0 headers (default: the installed FMPy's)")
    parser.add_argument(
        "--thrust-min",
        type=number,
        metavar="N",
        help="thrust-map: lowest thrust in N (with "
        "--thrust-max; default -+ the thruster's bollard thrust at its max voltage)",
    )
    parser.add_argument("--thrust-max", type=number, metavar="N", help="thrust-map: highest thrust in N")
    parser.add_argument("--thrust-count", type=whole_number, default=41, help="thrust-map: thrust nodes (41)")
    parser.add_argument(
        "--thrust-axis",
        choices=["linear", "sqrt"],
        default="linear",
        help="thrust-map: nodes uniform in T, or in sign(T) sqrt|T| (finer at T = 0)",
    )
    parser.add_argument(
        "--v-a-min", type=number, default=-2.0, metavar="M_S", help="thrust-map: lowest v_a in m/s (-2)"
    )
    parser.add_argument("--v-a-max", type=number, default=2.0, metavar="M_S", help="thrust-map: highest v_a in m/s (2)")
    parser.add_argument("--v-a-count", type=whole_number, default=21, help="thrust-map: advance-speed nodes (21)")


#: The formats that describe a propeller of a given size in given water (the others are dimensionless tables).
_DIMENSIONAL = ("c", "fmu", "thrust-map")


def _check_propeller_flags(args: argparse.Namespace) -> None:
    """The propeller flags mean the same in every format: refused where they mean nothing (the dimensionless
    tables), `--diameter` refused with `--thruster` (the preset sets it), and `fmu` and `thrust-map` need the
    thruster or propeller named explicitly (never a T200 invented around the model)."""
    fmt = args.format
    if fmt not in _DIMENSIONAL:
        for flag, value in (
            ("--thruster", args.thruster),
            ("--diameter", args.diameter),
            ("--rho", args.rho),
            ("--handedness", args.handedness),
        ):
            if value is not None:
                raise ValueError(f"{flag}: the {fmt} format is dimensionless (plain C_T, C_Q); leave {flag} out")
        return
    if args.thruster and args.diameter is not None:
        raise ValueError("--diameter: --thruster t200 sets the diameter (0.076 m); leave one of them out")
    if fmt == "fmu" and not args.thruster:
        raise ValueError(
            "--thruster: an FMU simulates a motor and its propeller; give --thruster t200 (the "
            "T200 preset around this model), or call jaxprop.export.export_fmu with your Thruster"
        )
    if fmt == "thrust-map" and not args.thruster and args.diameter is None:
        raise ValueError(
            "--thruster: give --thruster t200 (shaft speed, voltage and current of the T200 preset) "
            "or --diameter D (a bare propeller: shaft speed only, with --thrust-min/--thrust-max)"
        )
    if fmt == "c" and not args.thruster and args.diameter is None:
        raise ValueError("--diameter: give the propeller diameter in m, or --thruster t200")


def _options(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    from ..fitting import resolve

    fmt = args.format
    _check_propeller_flags(args)
    # Every output checked before any work (the .h beside a .c too); the commit is exclusive without --force.
    header = str(Path(args.out).with_suffix(".h")) if fmt == "c" and args.out.endswith(".c") else None
    check_outputs(args.force, args.out, header)
    # The library takes typed objects: the name or file becomes a source here, once.
    source: Any = resolve(args.source, scaling=args.source_scaling)
    if fmt == "beta-table":
        return source, {"step_deg": args.step}
    if fmt == "open-water":
        return source, {"j_min": args.j_min, "j_max": args.j_max, "j_step": args.j_step}
    if fmt == "fourier":
        return source, {"order": args.order, "scaling": args.scaling}
    if fmt == "c":
        options: dict[str, Any] = {"prefix": args.prefix}
        if args.thruster:
            from ..sim import Thruster

            model = source.model("export")
            hand = args.handedness or "right"
            if args.rho is None:
                return Thruster.t200(model, handedness=hand), {"prefix": args.prefix}
            return Thruster.t200(model, handedness=hand, rho=args.rho), {"prefix": args.prefix}
        options.update(diameter=args.diameter, rho=args.rho, handedness=args.handedness)
        return source, options
    if fmt == "thrust-map":
        return source, _thrust_map_options(args)
    return source, {
        "max_step": args.max_step,
        "preset": args.thruster,
        "handedness": args.handedness,
        "rho": args.rho,
        "fmi_headers": args.fmi_headers,
    }


def _thrust_map_options(args: argparse.Namespace) -> dict[str, Any]:
    if (args.thrust_min is None) != (args.thrust_max is None):
        raise ValueError("--thrust-min/--thrust-max: give both (N), or neither for the thruster's default range")
    thrust_range = None if args.thrust_min is None else (args.thrust_min, args.thrust_max)
    return {
        "thrust_range": thrust_range,
        "v_a_range": (args.v_a_min, args.v_a_max),
        "thrust_count": args.thrust_count,
        "v_a_count": args.v_a_count,
        "thrust_axis": args.thrust_axis,
        "preset": args.thruster,
        "diameter": args.diameter,
        "rho": args.rho,
        "handedness": args.handedness,
    }


def run(args: argparse.Namespace) -> int:
    """Run `jaxprop export`: write the file and print its path. Returns the exit status (0)."""
    from ..export import export

    source, options = _options(args)
    path = export(source, args.format, args.out, **options)
    print(f"wrote {path}")
    if args.format == "c":
        print(f"wrote {path.with_suffix('.h')}")
    return 0
