"""The `jaxprop export` command: parser (`add_arguments`) and runner (`run`), wired into jaxprop/cli.py.

    jaxprop export SOURCE --format {beta-table,open-water,fourier,c,fmu} --out PATH [options]

Errors are ValueErrors (bad input) or OSErrors (a missing compiler or FMI headers, a directory as --out), which the
`jaxprop` command prints as one line with exit status 2.
"""

from __future__ import annotations

import argparse
from typing import Any

FORMATS = ("beta-table", "open-water", "fourier", "c", "fmu")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of `jaxprop export` to `parser` (a sub-parser)."""
    parser.add_argument("source", help="a bundled name, NAME:H, NAME:openwater, paper, a fit result .json, a Fourier "
                        ".csv (docs/data-formats.md, 'Sources')")  # fmt: skip
    parser.add_argument("--format", required=True, choices=FORMATS, help="what to write (docs/export.md)")
    parser.add_argument("--out", required=True, help="output file: .csv/.json (tables), .c (C; the .h beside it), .fmu")
    parser.add_argument("--scaling", choices=["plain", "published"], default="plain",
                        help="fourier: the coefficients' scaling ('published': 100 C_T* and -1000 C_Q*)")  # fmt: skip
    parser.add_argument("--source-scaling", choices=["plain", "published"], default="plain",
                        help="for a Fourier CSV source: the scaling it is written in")  # fmt: skip
    parser.add_argument("--step", type=float, default=1.0, metavar="DEG", help="beta-table: step in degrees (1)")
    parser.add_argument("--order", type=int, help="fourier: highest harmonic K (default: the model's, else 30)")
    parser.add_argument("--j-min", type=float, default=0.0, help="open-water: first J (0)")
    parser.add_argument("--j-max", type=float, help="open-water: last J (default 1.1 times the zero-thrust J)")
    parser.add_argument("--j-step", type=float, default=0.01, help="open-water: J step (0.01)")
    parser.add_argument("--thruster", choices=["t200"], help="c: the propeller of this thruster preset (fmu: always)")
    parser.add_argument("--diameter", type=float, help="c: propeller diameter in m (unless --thruster)")
    parser.add_argument("--rho", type=float, help="c: water density in kg/m^3 (default 1025)")
    parser.add_argument("--handedness", choices=["right", "left"], help="c, fmu: handedness (default right)")
    parser.add_argument("--prefix", help="c: the C identifier starting every public name (default: the file stem)")
    parser.add_argument("--max-step", type=float, default=1e-4, help="fmu: largest RK4 substep in s (1e-4)")
    parser.add_argument("--fmi-headers", help="fmu: folder with the FMI 2.0 headers (default: the installed FMPy's)")


def _options(args: argparse.Namespace) -> tuple[Any, dict[str, Any]]:
    source: Any = args.source
    fmt = args.format
    if fmt == "beta-table":
        return source, {"step_deg": args.step, "scaling": args.source_scaling}
    if fmt == "open-water":
        return source, {"j_min": args.j_min, "j_max": args.j_max, "j_step": args.j_step,
                        "scaling": args.source_scaling}  # fmt: skip
    if fmt == "fourier":
        return source, {"order": args.order, "scaling": args.scaling, "source_scaling": args.source_scaling}
    if fmt == "c":
        options: dict[str, Any] = {"prefix": args.prefix, "scaling": args.source_scaling}
        if args.thruster:
            from ..sources import resolve
            from ..thruster import Thruster

            if args.diameter is not None or args.rho is not None:
                raise ValueError("--diameter/--rho: --thruster t200 sets them; leave them out")
            model = resolve(source, scaling=args.source_scaling).model("export")
            return Thruster.t200(model, handedness=args.handedness or "right"), {"prefix": args.prefix}
        options.update(diameter=args.diameter, rho=args.rho, handedness=args.handedness)
        if args.diameter is None:
            raise ValueError("--diameter: give the propeller diameter in m, or --thruster t200")
        return source, options
    return source, {"max_step": args.max_step, "handedness": args.handedness or "right",
                    "scaling": args.source_scaling, "fmi_headers": args.fmi_headers}  # fmt: skip


def run(args: argparse.Namespace) -> int:
    """Run `jaxprop export`: write the file and print its path. Returns the exit status (0)."""
    from . import export

    source, options = _options(args)
    path = export(source, args.format, args.out, **options)
    print(f"wrote {path}")
    if args.format == "c":
        print(f"wrote {path.with_suffix('.h')}")
    return 0
