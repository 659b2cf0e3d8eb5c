"""`jaxprop fit`: its settings from flags and config files, and the command."""

from __future__ import annotations

import argparse
import re
import sys


def _finite(flag: str, value: float, low: float | None = None, high: float | None = None) -> float:
    """A command-line number: finite and within [low, high]."""
    import math

    if not math.isfinite(value):
        raise ValueError(f"{flag} must be a finite number, got {value}")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{flag} must be from {low:g} to {high:g}, got {value:g}")
    return value


def _ranged(flag: str, value: float | None, key: str, symmetric: bool = False) -> float | None:
    """A command-line setting within jaxprop's stated range (`jaxprop._core.RANGES`, with its unit); with
    `symmetric`, its magnitude (a bound of a grid axis from -N to N), 0 included."""
    import math

    from .._core import RANGES

    if value is None:
        return None
    low, high, unit = RANGES[key]
    if symmetric:  # a non-finite bound is the axis's own error (grid_axis names it)
        if math.isfinite(value) and abs(value) > high:
            raise ValueError(f"{flag} must be from {-high:g} to {high:g} {unit}, got {value:g}")
        return value
    _finite(flag, value)
    if not low <= value <= high:
        raise ValueError(f"{flag} must be from {low:g} to {high:g} {unit}, got {value:g}")
    return value


def _positive(flag: str, value: float | None) -> float | None:
    """A command-line number: finite and > 0 (None passes through)."""
    if value is None:
        return None
    _finite(flag, value)
    if not value > 0:
        raise ValueError(f"{flag} must be > 0, got {value:g}")
    return value


_ASCII_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


def number(text: str) -> float:
    """A flag's number: ASCII decimals (`1.5`, `-2e-3`), as in the data files; Python's `float` would also take
    `1_000` and full-width digits. `nan` and `inf` pass, for the command's own range check to name."""
    if not (_ASCII_NUMBER.fullmatch(text.strip()) or re.fullmatch(r"[+-]?(nan|inf|infinity)", text.strip(), re.I)):
        raise argparse.ArgumentTypeError(f"expected a number in ASCII decimals, got {text[:40]!r}")
    return float(text)


def whole_number(text: str) -> int:
    """A flag's whole number (a count, a blade number): ASCII digits, optionally signed."""
    if not re.fullmatch(r"[+-]?[0-9]+", text.strip()):
        raise argparse.ArgumentTypeError(f"expected a whole number in ASCII digits, got {text[:40]!r}")
    return int(text)


def add_force_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--force",
        action="store_true",
        help="replace existing output files (their permissions are kept); without it an existing "
        "output is refused before any work",
    )


def check_outputs(force: bool, *paths: str | None) -> None:
    """Every output path of a command, checked before any work: not a folder, its folder writable (or creatable),
    and not an existing file unless `force`. A ValueError names the first bad one."""
    import os
    from pathlib import Path

    for given in paths:
        if given is None:
            continue
        path = Path(given)
        if path.is_dir():
            raise ValueError(f"{given}: is a directory; give a file name")
        folder = path.parent
        while not folder.exists() and folder != folder.parent:
            folder = folder.parent
        if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
            raise ValueError(f"{given}: cannot write into {folder} (not a writable folder)")
        if (path.exists() or path.is_symlink()) and not force:
            raise ValueError(f"{given}: exists; give --force to replace it")


def _read_config(path: str) -> dict:
    """The settings of a fit config file, or of a result file (its `config`), as a dict; errors name the file."""
    from .._core import read_json

    doc = read_json(path, 2**20, "a fit config")
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: a fit config must be a JSON object of settings, got {type(doc).__name__}")
    if doc.get("format") is not None:  # a result file: rerun its config
        doc = doc.get("config")
        if not isinstance(doc, dict):
            raise ValueError(f"{path}: field 'config' must be an object")
    doc = dict(doc)
    doc.pop("source", None)
    return doc


def _recorded_prior(path: str) -> tuple[float, float] | bool | None:
    """What a result file given as `--config` says of its prior: False for a config or a fit without one; for a
    prior fit its recorded design `(Z, A_E/A_0)` (from the prior check in `uncertainty.check`), or None where the
    prior was weighted by the data alone (or the file predates the check)."""
    from .._core import read_json

    doc = read_json(path, 2**20, "a fit config")
    if not isinstance(doc, dict) or doc.get("format") is None or not isinstance(doc.get("uncertainty"), dict):
        return False
    check = doc["uncertainty"].get("check")
    design = check.get("design") if isinstance(check, dict) else None
    if isinstance(design, list) and len(design) == 3 and all(isinstance(x, int | float) for x in design):
        return float(design[0]), float(design[1])
    return None


def add_config_arguments(parser: argparse.ArgumentParser) -> None:
    """The fit settings' flags, shared by `jaxprop fit` and `jaxprop batch` (read by `_fit_config`)."""
    parser.add_argument(
        "--scaling",
        choices=["plain", "published"],
        default=None,
        help="for Fourier CSV files: 'published' means the tables' 100 C_T* and -1000 C_Q*",
    )
    parser.add_argument(
        "--accept-poor", action="store_true", help="accept a fit below the quality gate (reported as a warning, exit 0)"
    )
    parser.add_argument(
        "--model",
        default=None,
        help="model kind to fit: L (default), H or harmonic-K (K = 1..8; the four-quadrant model)",
    )
    pitch = parser.add_mutually_exclusive_group()
    pitch.add_argument("--pitch-ratio", type=number, help="P/D of the propeller (default: from the data)")
    pitch.add_argument("--pitch-angle", type=number, help="pitch angle phi in degrees (default: from the data)")
    parser.add_argument("--beta-range", type=number, nargs=2, metavar=("LO", "HI"), help="fit window in degrees (0 50)")
    parser.add_argument(
        "--window",
        type=number,
        nargs=3,
        action="append",
        metavar=("LO", "HI", "W"),
        help="a residual window in degrees with its weight (repeatable; default: the model's)",
    )
    parser.add_argument(
        "--quadrant-weights",
        type=number,
        nargs=4,
        metavar=("Q1", "Q2", "Q3", "Q4"),
        help="residual weight factors of ahead, crash back, back, crash ahead (1 1 1 1)",
    )
    parser.add_argument(
        "--anchor",
        type=number,
        nargs=2,
        action="append",
        metavar=("BETA", "W"),
        help="an extra residual point at BETA degrees with weight W, e.g. bollard: --anchor 0 10 "
        "--anchor 180 10 (repeatable; default: the model's)",
    )
    parser.add_argument("--no-anchors", action="store_true", help="no anchor points (overrides the model's default)")
    parser.add_argument("--thrust-weight", type=number, help="weight of the C_T residuals (1)")
    parser.add_argument("--torque-weight", type=number, help="weight of the (2/0.7) C_Q residuals (1)")
    parser.add_argument(
        "--efficiency-weight",
        type=number,
        help="weight of the efficiency-shape residuals (default 1.25 L, 0 H, 0.25 harmonic-K)",
    )
    parser.add_argument("--fix", action="append", metavar="NAME=VALUE", help="hold a parameter (angles in degrees)")
    parser.add_argument("--fit-pitch-angle", action="store_true", help="fit phi too (needs --fix o_l=... or o_d=...)")
    parser.add_argument("--unconstrained", action="store_true", help="plain least squares, no constraints")
    parser.add_argument(
        "--max-steps",
        type=whole_number,
        metavar="N",
        help="Levenberg-Marquardt steps per start (500); a fit none of whose starts has converged "
        "runs every start on with 4, then 16 times the steps before it says so",
    )
    parser.add_argument("--config", help="a fit config JSON (or a result file, to rerun its config)")


def _fit_config(args: argparse.Namespace):
    import math

    from ..fitting import FitConfig

    base: dict = _read_config(args.config) if args.config else {}
    where = args.config or "fit config"
    if args.model:
        base["model"] = args.model
    if args.pitch_angle is not None:
        base["pitch_angle"] = math.radians(_finite("--pitch-angle", args.pitch_angle, -89.0, 89.0))
        base.pop("pitch_angle_deg", None)
    if args.pitch_ratio is not None:
        # P/D of real propellers lies in 0.3..2 (B-series 0.5..1.4); beyond 0.05..5 it is a typo or garbage.
        base["pitch_angle"] = math.atan(_finite("--pitch-ratio", args.pitch_ratio, 0.05, 5.0) / math.pi)
        base.pop("pitch_angle_deg", None)
    if args.beta_range:
        lo, hi = (_finite("--beta-range", x, -360.0, 360.0) for x in args.beta_range)
        if not lo < hi:
            raise ValueError(f"--beta-range needs LO < HI (degrees), got {lo:g} {hi:g}")
        base["beta_range"] = [math.radians(lo), math.radians(hi)]
        base.pop("beta_range_deg", None)
    for key in ("thrust_weight", "torque_weight", "efficiency_weight"):
        if getattr(args, key) is not None:
            base[key] = _finite("--" + key.replace("_", "-"), getattr(args, key), 0.0, 1e6)
    if args.window:
        windows = []
        for lo, hi, weight in args.window:
            lo, hi = (_finite("--window", x, -720.0, 720.0) for x in (lo, hi))
            if not lo < hi <= lo + 360.0:
                raise ValueError(f"--window needs LO < HI <= LO + 360 (degrees), got {lo:g} {hi:g}")
            windows.append([math.radians(lo), math.radians(hi), _finite("--window weight", weight, 0.0, 1e6)])
        base["windows"] = windows
        base.pop("windows_deg", None)
    if args.quadrant_weights:
        base["quadrant_weights"] = [_finite("--quadrant-weights", w, 0.0, 1e6) for w in args.quadrant_weights]
    if args.anchor:
        base["anchors"] = [
            [math.radians(_finite("--anchor", b, -720.0, 720.0)), _finite("--anchor weight", w, 0.0, 1e6)]
            for b, w in args.anchor
        ]
        base.pop("anchors_deg", None)
    if args.no_anchors:
        base["anchors"] = []
        base.pop("anchors_deg", None)
    if args.max_steps is not None:
        base["max_steps"] = args.max_steps  # checked by FitConfig (a whole number, 1 to 100,000)
    if args.fit_pitch_angle:
        base["fit_pitch_angle"] = True
    if args.unconstrained:
        base["constrained"] = False
    fixed = base.get("fixed", {})
    if not isinstance(fixed, dict):
        raise ValueError(f"{where}: field 'fixed' must be an object of parameter values")
    fixed = dict(fixed)
    for item in args.fix or []:
        name, sep, value = item.partition("=")
        try:
            number = float(value) if value.isascii() and "_" not in value else None
        except ValueError:
            number = None
        if not sep or number is None or not math.isfinite(number):
            raise ValueError(f"--fix expects NAME=VALUE with a finite number (angles in degrees), got {item!r}")
        fixed[name] = math.radians(number) if name in ("o_l", "o_d", "pitch_angle") else number
    base["fixed"] = fixed
    return FitConfig.from_json(base, where)


def _figure_path(plot: str, stem: str) -> str:
    """`--plot`: a file name (its suffix gives the format), or an existing directory, in which the figure is named
    after the source (so that fits of different sources never overwrite each other's figures)."""
    from pathlib import Path

    path = Path(plot)
    if path.is_dir() or plot.endswith(("/", "\\")):
        return str(path / f"{stem}-fit.png")
    if path.suffix.lower() not in (".png", ".svg", ".pdf"):
        raise ValueError(f"--plot {plot}: give a .png, .svg or .pdf file name, or an existing directory")
    return plot


def _fit(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .. import fitting

    if args.config and args.prior is None:
        # A prior fit's result file as --config reruns the prior fit: its prior, and its design where it recorded one.
        recorded = _recorded_prior(args.config)
        if recorded is not False:
            args.prior = "wageningen"
            if isinstance(recorded, tuple):
                args.blades = recorded[0] if args.blades is None else args.blades
                args.area_ratio = recorded[1] if args.area_ratio is None else args.area_ratio
            print(f"--config {args.config}: a prior fit's result; rerun with --prior wageningen", file=sys.stderr)
    for flag, value in (("--blades", args.blades), ("--area-ratio", args.area_ratio)):
        if value is not None and args.prior is None:
            raise ValueError(
                f"{flag}: the design is the prior's; give it with --prior wageningen (or leave {flag} out)"
            )
    if args.prior is not None and args.model is None:
        args.model = "harmonic-4"  # the prior is a prior on the harmonic-4 model: --prior alone means it
    config = _fit_config(args)
    bollard = (args.bollard_speed, args.bollard_thrust)
    if any(v is not None for v in bollard) and not all(v is not None for v in bollard):
        raise ValueError("--bollard-speed and --bollard-thrust go together (and --bollard-torque with them)")
    if args.bollard_torque is not None and args.bollard_speed is None:
        raise ValueError("--bollard-torque needs --bollard-speed and --bollard-thrust")
    if args.bollard_speed is not None:
        _finite("--bollard-speed", args.bollard_speed)
    _positive("--bollard-thrust", args.bollard_thrust)
    _positive("--bollard-torque", args.bollard_torque)
    _positive("--diameter", args.diameter)
    _positive("--rho", args.rho)
    if args.bollard_speed is not None:
        _ranged("--bollard-speed", abs(args.bollard_speed), "n_max")
    _ranged("--bollard-thrust", args.bollard_thrust, "thrust")
    _ranged("--bollard-torque", args.bollard_torque, "torque")
    _ranged("--diameter", args.diameter, "diameter")
    _ranged("--rho", args.rho, "rho")
    if args.out and Path(args.out).is_dir():
        raise ValueError(f"--out {args.out}: is a directory; give the result file's name (e.g. {args.out}/fit.json)")
    if args.out and not args.out.lower().endswith(".json"):
        raise ValueError(f"--out {args.out}: the result file's name must end in .json")
    stem = Path(args.source).name
    stem = stem.rsplit(".", 1)[0] if stem.lower().endswith((".csv", ".json")) else stem
    figure = _figure_path(args.plot, stem.replace(":", "-")) if args.plot else None
    check_outputs(args.force, args.out, figure)
    source = fitting.resolve(args.source, scaling=args.scaling)
    own = None
    if figure and source.has_own_view:
        # The data in their own terms too: K_T, 10 K_Q, eta_0 against J, or T and Q against n.
        own = Path(figure).with_name(f"{Path(figure).stem}-{source.kind.replace('_', '-')}{Path(figure).suffix}")
        check_outputs(args.force, str(own))
    if args.bollard_speed is not None and args.diameter is None and source.diameter is None:
        raise ValueError("--bollard-speed: give the propeller --diameter (the data do not state it)")
    if getattr(args, "prior", None) is not None:
        return _fit_prior(args, config, source, figure)
    result = fitting.fit(source, config, on_failure="return", accept_poor=args.accept_poor)
    if result.success and args.bollard_speed is not None:
        diameter = args.diameter if args.diameter is not None else source.diameter
        if diameter is None:  # refused before the fit
            raise AssertionError("--bollard-speed without a diameter")
        rho = args.rho if args.rho is not None else (source.rho or 1025.0)
        result = result.with_bollard_correction(
            diameter, args.bollard_speed, args.bollard_thrust, args.bollard_torque, rho=rho
        )
    print(result.report())
    if not result.success:
        print(f"jaxprop fit: the fit failed; {'nothing written' if args.out else 'no result'}", file=sys.stderr)
        return 1
    if args.out:
        print(f"wrote {fitting.write_fit(result, args.out)}")
    if figure:
        from .. import plots

        data, _ = fitting.fit_data(source, config)
        print(f"wrote {plots.fit_figure(result, data, figure)}")
        if own is not None:
            print(f"wrote {plots.data_figure(result, source.obj, own)}")
    return 0


def _fit_prior(args: argparse.Namespace, config, source, figure: str | None) -> int:
    """`jaxprop fit SOURCE --model harmonic-4 --prior wageningen [--blades Z] [--area-ratio A] [--pitch-ratio P]`:
    the design from the flags or the data's metadata; without Z and A_E/A_0 the prior is weighted by the evidence
    of the data (`jaxprop.fitting.wageningen_prior`)."""
    import dataclasses

    from jaxprop import fitting

    if config.model != "harmonic-4":
        raise ValueError(
            f"--prior wageningen is a prior on the harmonic-4 model: give --model harmonic-4, not {config.model}"
        )
    if args.bollard_speed is not None:
        raise ValueError(
            "--prior: the bollard-pull correction (--bollard-speed) does not apply; give bollard pulls as data"
        )
    if args.efficiency_weight is None:
        config = dataclasses.replace(config, efficiency_weight=0.0)
    blades = None if args.blades is None else _finite("--blades", float(args.blades), 2.0, 10.0)
    area = None if args.area_ratio is None else _finite("--area-ratio", float(args.area_ratio), 0.1, 2.0)
    # The design from the flags, else the data's metadata; without a whole design, the evidence of the data.
    pf = fitting.fit_with_prior(
        source,
        fitting.wageningen_prior(),
        config,
        blades=blades,
        area_ratio=area,
        pitch_ratio=args.pitch_ratio,
        accept_poor=args.accept_poor,
    )
    print(pf.report())
    if not pf.result.success:
        print(f"jaxprop fit: the fit failed; {'nothing written' if args.out else 'no result'}", file=sys.stderr)
        return 1
    if args.out:
        print(f"wrote {fitting.write_fit(pf.result, args.out)}")
    if figure:
        from jaxprop.plots import posterior_figure

        print(f"wrote {posterior_figure(pf, fitting.fit_data(source, config)[0], figure)}")
    return 0
