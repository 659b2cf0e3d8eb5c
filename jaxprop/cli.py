"""The `jaxprop` command: a thin face over the library (every number it prints comes from a library call).

The CLI, unlike the library, turns on float64 (`jax_enable_x64`) before it computes anything.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence


def configure_jax() -> None:
    """float64, and JAX's persistent compilation cache (a second run of a command skips most compilation).

    The CLI calls this before it computes anything (the library itself never changes JAX's settings); scripts that
    want the CLI's behaviour call it too. The cache lives in $JAXPROP_CACHE_DIR, default ~/.cache/jaxprop/jax;
    JAXPROP_CACHE_DIR="" switches it off.
    """
    import os

    import jax

    jax.config.update("jax_enable_x64", True)
    cache = os.environ.get("JAXPROP_CACHE_DIR", os.path.join(os.path.expanduser("~"), ".cache", "jaxprop", "jax"))
    if cache:
        jax.config.update("jax_compilation_cache_dir", cache)
        # Every compilation, however small: a first fit compiles ~27 functions, most of them in well under 0.2 s.
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
        jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)


def _finite(flag: str, value: float | None, low: float | None = None, high: float | None = None) -> float | None:
    """A command-line number: finite and within [low, high] (None passes through)."""
    import math

    if value is None:
        return None
    if not math.isfinite(value):
        raise ValueError(f"{flag} must be a finite number, got {value}")
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{flag} must be from {low:g} to {high:g}, got {value:g}")
    return value


def _positive(flag: str, value: float | None) -> float | None:
    _finite(flag, value)
    if value is not None and not value > 0:
        raise ValueError(f"{flag} must be > 0, got {value:g}")
    return value


def _read_config(path: str) -> dict:
    """The settings of a fit config file, or of a result file (its `config`), as a dict; errors name the file."""
    from jaxprop._io import read_json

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


def _fit_config(args: argparse.Namespace):
    import math

    from jaxprop.fitting import FitConfig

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

    from jaxprop import fitting, sources

    config = _fit_config(args)
    bollard = (args.bollard_speed, args.bollard_thrust)
    if any(v is not None for v in bollard) and not all(v is not None for v in bollard):
        raise ValueError("--bollard-speed and --bollard-thrust go together (and --bollard-torque with them)")
    if args.bollard_torque is not None and args.bollard_speed is None:
        raise ValueError("--bollard-torque needs --bollard-speed and --bollard-thrust")
    _finite("--bollard-speed", args.bollard_speed)
    _positive("--bollard-thrust", args.bollard_thrust)
    _positive("--bollard-torque", args.bollard_torque)
    _positive("--diameter", args.diameter)
    _positive("--rho", args.rho)
    if args.out and Path(args.out).is_dir():
        raise ValueError(f"--out {args.out}: is a directory; give the result file's name (e.g. {args.out}/fit.json)")
    if args.out and not args.out.lower().endswith(".json"):
        raise ValueError(f"--out {args.out}: the result file's name must end in .json")
    stem = Path(args.source).name
    stem = stem.rsplit(".", 1)[0] if stem.lower().endswith((".csv", ".json")) else stem
    figure = _figure_path(args.plot, stem.replace(":", "-")) if args.plot else None
    source = sources.resolve(args.source, scaling=args.scaling)
    if args.bollard_speed is not None and args.diameter is None and source.diameter is None:
        raise ValueError("--bollard-speed: give the propeller --diameter (the data do not state it)")
    result = fitting.fit(source, config, on_failure="return", accept_poor=args.accept_poor)
    if result.success and args.bollard_speed is not None:
        diameter = args.diameter if args.diameter is not None else source.diameter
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
        from jaxprop import plots

        data, _ = fitting.fit_data(source, config)
        print(f"wrote {plots.fit_figure(result, data, figure)}")
        if source.kind in ("open_water", "thruster"):
            # The data in their own terms too: K_T, 10 K_Q, eta_0 against J, or T and Q against n.
            own = Path(figure).with_name(f"{Path(figure).stem}-{source.kind.replace('_', '-')}{Path(figure).suffix}")
            print(f"wrote {plots.data_figure(result, source.obj, own)}")
    return 0


def _report(args: argparse.Namespace) -> int:
    import numpy as np

    import jaxprop as jp
    from jaxprop._conventions import rotation_sign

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
    sign = rotation_sign(args.handedness)
    points = [(20.0, 0.0), (20.0, 1.0), (-20.0, 1.0), (-20.0, 0.0), (-20.0, -1.0), (20.0, -1.0), (0.0, 1.0)]
    for n, v_a in points:
        n = sign * n
        t, q = (float(x) for x in prop.thrust_torque(n, v_a))
        beta = float(jp.advance_angle(n, v_a, args.diameter, args.handedness))
        name = jp.quadrant_name(beta)
        p = float(prop.power(n, v_a)) + 0.0  # no "-0.00" at n = 0
        print(f"{n:8.1f} {v_a:10.2f} {np.rad2deg(beta) % 360:11.2f} {name:>12} {t:9.3f} {q:9.4f} {p:9.2f}")
    return 0


def _bseries(args: argparse.Namespace) -> int:
    import re

    import numpy as np

    import jaxprop as jp
    from jaxprop.bseries import bseries_lmodel

    match = re.fullmatch(r"[Bb](\d)-(\d{2,3})", args.propeller)
    if match is None:
        raise ValueError(f"propeller: expected B<Z>-<100 A_E/A_0>, e.g. B4-70, got {args.propeller!r}")
    blades, area = int(match[1]), int(match[2]) / 100.0
    model = bseries_lmodel(blades, area, args.pitch_ratio)
    reference = jp.BSeriesPolynomial(args.pitch_ratio, area, blades)
    print(f"L-model of the B-series {args.propeller.upper()} at P/D {args.pitch_ratio:g} (bundled atlas, "
          "jaxprop.bseries_lmodel):")  # fmt: skip
    print(f"  c_Lmax = {float(model.cl_max):.4f}, c_Dmin = {float(model.cd_min):.4f}, c_Dmax = "
          f"{float(model.cd_max):.4f}, o_L = {np.rad2deg(float(model.o_l)):.3f} deg, o_D = "
          f"{np.rad2deg(float(model.o_d)):.3f} deg, phi = {np.rad2deg(float(model.pitch_angle)):.2f} deg")  # fmt: skip
    mine, theirs = jp.open_water_facts(model), jp.open_water_facts(reference)
    print("Against the B-series polynomial (first quadrant):")
    for name, label in (("kt0", "K_T(0)"), ("kq0", "K_Q(0)"), ("eta_peak", "eta_peak"), ("j_peak", "J(eta_peak)"),
                        ("j_zero_thrust", "J(K_T = 0)"), ("j_zero_torque", "J(K_Q = 0)")):  # fmt: skip
        a, b = getattr(mine, name), getattr(theirs, name)
        print(f"  {label:<12} model {a:8.4f}   polynomial {b:8.4f}   difference {a - b:+8.4f}")
    j = np.linspace(0.0, 0.98 * theirs.j_zero_thrust, 50)
    k_t, k_q, _ = (np.asarray(x) for x in jp.open_water(model, j))
    r_t, r_q, _ = (np.asarray(x) for x in reference.open_water(j))
    rms_t, rms_q = np.sqrt(np.mean((k_t - r_t) ** 2)), np.sqrt(np.mean((10 * (k_q - r_q)) ** 2))
    print(f"  rms K_T {rms_t:.4f}, rms 10 K_Q {rms_q:.4f} over 0 <= J <= 0.98 J(K_T = 0)")
    return 0


def _data_source(args: argparse.Namespace):
    """The `data show/check` source: catalogue names (the bundled sets, NAME:corrected, ka4-70-19a-pd1.4) carry
    their own metadata, and their known defects are printed by the command, not warned; anything else resolves as
    a source."""
    import warnings

    import jaxprop as jp

    try:
        entry = jp.data.entry(args.source)
    except KeyError:
        return _source(args.source, args.scaling)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", jp.data.DataDefectWarning)
        return entry.load(), entry.info()


def _source(source: str, scaling: str = "plain"):
    """The `data` commands' view of a source (jaxprop.sources): returns (object, metadata)."""
    from jaxprop import sources

    src = sources.resolve(source, scaling=scaling)
    meta = dict(src.metadata)
    if src.checksum:
        meta.setdefault("checksum", src.checksum)
    if source.lower().endswith((".csv", ".json")):
        meta.setdefault("path", source)
    return src.obj, meta


def _print_facts(facts, missing: str = "none in the first quadrant") -> None:
    """Print an `OpenWaterFacts` (jaxprop.open_water); a NaN fact is printed as `missing` (e.g. "not reached in the
    table")."""
    import math

    def number(value: float, fmt: str) -> str:
        return format(value, fmt) if math.isfinite(value) else missing

    if math.isfinite(facts.kt0) or math.isfinite(facts.kq0):
        print(f"  K_T(0) = {number(facts.kt0, '.4f')}, 10 K_Q(0) = {number(10 * facts.kq0, '.4f')}")
    else:
        print(f"  K_T(0), K_Q(0): {'no J = 0 row in the table' if 'table' in missing else missing}")
    for what, j, beta in (
        ("thrust", facts.j_zero_thrust, facts.beta_zero_thrust_deg),
        ("torque", facts.j_zero_torque, facts.beta_zero_torque_deg),
    ):
        at = f"J = {j:.4f} (beta = {beta:.2f} deg)" if math.isfinite(j) else missing
        print(f"  zero {what}: {at}")
    if math.isfinite(facts.eta_peak):
        print(f"  peak eta_0 = {facts.eta_peak:.4f} at J = {facts.j_peak:.4f}")
    else:
        print(f"  peak eta_0: {missing}")


def _data_list(args: argparse.Namespace) -> int:
    import math

    import jaxprop as jp

    print(f"{'name':<24} {'kind':<10} {'Z':>2} {'AE/A0':>6} {'P/D':>5} {'phi [deg]':>9} {'nozzle':>6}  defects")
    for e in jp.data.catalogue():
        phi = float(jp.pitch_angle_from_ratio(e.pitch_ratio))
        defects = ", ".join(e.defects) or "-"
        if e.corrected:
            defects += f" ({', '.join(e.corrections)} corrected)"
        print(
            f"{e.name:<24} {e.kind:<10} {e.blades:>2} {e.area_ratio:>6.2f} {e.pitch_ratio:>5.2f} "
            f"{math.degrees(phi):>9.2f} {e.nozzle or '-':>6}  {defects}"
        )
    return 0


def _data_show(args: argparse.Namespace) -> int:

    import numpy as np

    import jaxprop as jp
    from jaxprop.open_water import open_water_facts

    obj, meta = _data_source(args)
    print(f"{args.source}:")
    for key in ("title", "series", "blades", "area_ratio", "pitch_ratio", "pitch_angle_deg", "nozzle", "harmonics"):
        if key in meta:
            print(f"  {key}: {meta[key]}")
    for key in ("publication", "original_tests", "scaling_undone", "corrections", "path", "checksum"):
        if key in meta:
            print(f"  {key}: {meta[key]}")
    base = meta.get("name", args.source.partition(":")[0])
    for d in meta["defects"] if isinstance(meta.get("defects"), list) else []:  # bundled sets only
        print(f"  known defect {d['coefficient']}: {jp.data.defect_description(base, d)}")
    if isinstance(obj, jp.FourierModel):
        print(f"  Fourier series, K = {obj.harmonics} harmonics")
        _print_facts(open_water_facts(obj))
    elif isinstance(obj, jp.BSeriesPolynomial | jp.KaNozzlePolynomial):
        print(f"  open-water polynomial, valid for 0 <= J <= {obj.zero_thrust_advance_ratio:.4f} (zero thrust)")
        _print_facts(open_water_facts(obj), missing="not reached")
    elif isinstance(obj, jp.data.Samples):
        b = np.rad2deg(obj.beta)
        print(f"  {b.size} four-quadrant samples, beta from {b.min():.2f} to {b.max():.2f} deg")
        print("  first quadrant (0 <= beta < 90 deg), interpolated between the samples:")
        _print_facts(obj.facts(), missing="not reached in the samples")
    elif isinstance(obj, jp.data.OpenWaterTable):
        print(f"  open-water table, {obj.J.size} rows, J from {obj.J.min():.3f} to {obj.J.max():.3f}")
        print("  interpolated between the rows:")
        _print_facts(obj.facts(), missing="not reached in the table")
    elif isinstance(obj, jp.data.ThrusterData):
        kt = obj.thrust / (obj.rho * obj.n**2 * obj.diameter**4)
        ahead = obj.n > 0
        print(
            f"  thruster data, {obj.n.size} rows, D = {obj.diameter} m, rho = {obj.rho} kg/m^3, {obj.handedness}-handed"
        )
        print(f"  n: {obj.n.min():.2f} to {obj.n.max():.2f} rev/s, v_a: {obj.v_a.min():.2f} to {obj.v_a.max():.2f} m/s")
        print(f"  torque {'measured' if obj.torque is not None else 'not measured'}")
        if np.any(ahead):
            print(f"  T / (rho n^2 D^4) for n > 0: mean {np.mean(kt[ahead]):.4f}, sd {np.std(kt[ahead]):.4f}")
    else:
        print(f"  {type(obj).__name__} model")
        _print_facts(open_water_facts(obj))
    return 0


def _data_check(args: argparse.Namespace) -> int:

    import jaxprop as jp

    obj, meta = _data_source(args)
    base = meta.get("name", args.source.partition(":")[0])
    for d in meta["defects"] if isinstance(meta.get("defects"), list) else []:  # bundled sets only
        # The load warning's wording, on stderr (the findings below are the check's output).
        print(f"warning: {base}: known defect in {d['coefficient']}: {jp.data.defect_description(base, d)}",
              file=sys.stderr)  # fmt: skip
    if not isinstance(obj, jp.FourierModel):
        print(f"{args.source}: read without error (validation checks apply to Fourier series only)")
        return 0
    findings = jp.data.validate(obj, meta)
    if not findings:
        print(f"{args.source}: no findings")
        return 0
    print(f"{args.source}: {len(findings)} finding(s)")
    for f in findings:
        print(f"  [{f.check}] {f}")
    return 1


def _model(source: str, scaling: str = "plain"):
    """A coefficient model from a source (the grammar of jaxprop.sources); data-only sources are refused with a
    message that says what to give instead."""
    from jaxprop import sources

    return sources.resolve(source, scaling=scaling).model("this command")


def _check(args: argparse.Namespace) -> int:
    from jaxprop._io import atomic_write_text, dumps_strict
    from jaxprop.smoothness import check

    model = _model(args.source)
    report = check(model, args.diameter, args.rho, args.n_max, args.v_max, args.smooth, args.points)
    env, mono, grd, pas = report.envelope, report.monotonicity, report.grid_monotonicity, report.passivity
    smo = report.smoothness
    verdict = report.verdicts
    yes = {True: "yes", False: "NO"}

    def points(p):
        return str([list(x) for x in p[:3]])

    smoothing = f", origin smoothing {env.origin_radius} m/s" if env.origin_radius else ""
    print(f"{args.source} ({report.model}); envelope |n| <= {env.n_max} rev/s, |v_a| <= {env.v_max} m/s, "
          f"D = {env.diameter} m{smoothing}")  # fmt: skip
    rows = [
        ("thrust monotone in n (criterion)", yes[mono.monotone_thrust],
         f"min g = {mono.thrust_margin:.4g} at beta = {mono.thrust_worst_beta_deg:.2f} deg"),
        ("thrust monotone in n (grid)", yes[verdict["monotone_thrust_grid"]],
         f"min dT/dn = {grd.min_dthrust_dn:.4g} N s at (n, v_a) = {list(grd.worst_thrust_point)}"),
        ("torque monotone in n (criterion)", yes[mono.monotone_torque],
         f"min g = {mono.torque_margin:.4g} at beta = {mono.torque_worst_beta_deg:.2f} deg"),
    ]  # fmt: skip
    k4 = report.smoothed_monotonicity
    if k4 is not None:
        rows[1:1] = [("  smoothed: thrust g_4 >= 0", yes[k4.monotone_thrust],
                      f"min g_4 = {k4.thrust_margin:.4g} at beta = {k4.thrust_worst_beta_deg:.2f} deg")]  # fmt: skip
        rows.append(("  smoothed: torque g_4 >= 0", yes[k4.monotone_torque],
                     f"min g_4 = {k4.torque_margin:.4g} at beta = {k4.torque_worst_beta_deg:.2f} deg"))  # fmt: skip
    rows += [
        ("torque monotone in n (grid)", yes[verdict["monotone_torque_grid"]],
         f"min dQ/dn = {grd.min_dtorque_dn:.4g} N m s at (n, v_a) = {list(grd.worst_torque_point)}"),
        ("passive (c_D >= 0)", yes[verdict["passive"]],
         f"min c_D = {pas.min_drag_coefficient:.4g} at beta = {pas.min_drag_beta_deg:.2f} deg"),
        ("efficiency below 1", yes[verdict["eta_below_one"]],
         f"peak eta_0 = {report.eta_peak:.4f} at J = {report.j_peak:.4f}"),
        ("zero thrust / zero torque", "", f"J = {report.j_zero_thrust:.4f} / {report.j_zero_torque:.4f}"),
        ("C^0 (continuous)", yes[verdict["continuous"]],
         f"{smo.discontinuous_count} points jump, e.g. {points(smo.discontinuous_at)}" if smo.discontinuous_count
         else ""),
        ("C^1", yes[verdict["c1"]], f"gradient vs FD: {smo.gradient_fd_max_rel_error:.2g} relative"),
        ("C^2 except at the origin", yes[verdict["c2_except_origin"]],
         f"Hessian vs FD of gradients: {smo.hessian_fd_max_rel_error:.2g} relative"),
        ("C^2 at the origin", yes[verdict["c2_at_origin"]],
         f"not C^2 at {points(smo.not_c2_at)}" if smo.not_c2_count else ""),
    ]  # fmt: skip
    if smo.non_finite_points:
        rows.append(("non-finite values or derivatives", "", f"at {smo.non_finite_points} grid points"))
    for label, answer, detail in rows:
        print(f"  {label:<34} {answer:<4} {detail}")
    print("all checks pass" if report.passed else f"checks that say no: {', '.join(report.failed)}")
    if args.json:
        atomic_write_text(args.json, dumps_strict(report.to_json()))
        print(f"wrote {args.json}")
    return 0 if report.passed else 1


def _grid(args: argparse.Namespace) -> int:
    import jaxprop as jp
    from jaxprop import grid

    # Everything cheap is checked before the model is loaded: the axes, the output's suffix and size.
    n_axis = grid.grid_axis(*args.n, name="--n")
    v_axis = grid.grid_axis(*args.va, name="--va")
    quantities = tuple(q.strip() for q in args.quantities.split(","))
    model = _model(args.source)
    prop = jp.Propeller(model, args.diameter, args.rho, handedness=args.handedness, origin_radius=args.smooth)
    mesh = None
    if args.devices is not None:
        from jaxprop.sharding import device_mesh

        mesh = device_mesh(args.devices)
    written = grid.write_grid(prop, n_axis, v_axis, args.out, quantities, args.derivatives,
                              progress=grid.text_progress(sys.stderr), max_points=args.max_points,
                              max_memory=args.max_memory * 1024**2, mesh=mesh)  # fmt: skip
    print(f"wrote {written.path}: {written.shape[0]} x {written.shape[1]} = {written.points} points, "
          f"{', '.join(written.keys[2:])}")  # fmt: skip
    return 0


def _plot(args: argparse.Namespace) -> int:
    import jaxprop as jp
    from jaxprop import plots, sources

    source = sources.resolve(args.source)
    model = source.model("plot")
    if not isinstance(model, jp.FourierModel):
        raise ValueError(
            f"{args.source}: plot draws the paper's figures of a four-quadrant data set (a bundled name, "
            "NAME:corrected or a Fourier CSV); for a fitted model use jaxprop fit SOURCE --plot FILE"
        )
    if args.fit:
        fit_model = jp.load_fit(args.fit)
        if not isinstance(fit_model, jp.LModel):
            kind = type(fit_model).__name__
            raise ValueError(f"{args.fit}: --fit needs an L-model fit result, this file holds a {kind}")
        pitch_angle = float(fit_model.pitch_angle)
    else:
        result = jp.fit(source)
        fit_model, pitch_angle = result.model, result.params["pitch_angle"]
    _positive("--diameter", args.diameter)
    _positive("--n-max", args.n_max)
    files = plots.paper_figures(model, pitch_angle, args.out, fit_model, args.format, args.diameter, args.n_max)
    for f in files:
        print(f"wrote {f}")
    return 0


SOURCE_HELP = (
    "paper; a bundled name (jaxprop data list), optionally NAME:corrected, NAME:H or NAME:openwater; "
    "ka4-70-19a-pd<P/D>; bseries-<Z>-<AE/A0>-pd<P/D>; a fit result .json; a data .csv (docs/data-formats.md)"
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="jaxprop",
        description="Four-quadrant propeller models in JAX.",
        epilog="Exit codes: 0 success; 1 a fit failed or a check said no; 2 bad input; 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"jaxprop {_version()}")
    sub = parser.add_subparsers(dest="command", required=True)
    report = sub.add_parser("report", help="open-water table and four-quadrant thrust/torque of the paper's L-model")
    report.add_argument("--diameter", type=float, default=0.1, help="propeller diameter D in m (default 0.1)")
    report.add_argument("--rho", type=float, default=1025.0, help="water density in kg/m^3 (default 1025)")
    report.add_argument("--handedness", choices=["right", "left"], default="right")
    report.set_defaults(func=_report)

    fit = sub.add_parser(
        "fit",
        help="fit an L-, H- or harmonic model to a bundled set or a data file",
        description="Fit the L-model (or the H-model, or the harmonic lift/drag model of order K = 1..8, "
        "harmonic-K) by constrained least squares. The pitch angle is fixed (from the "
        "data's P/D by eq. 6, or --pitch-ratio/--pitch-angle): the L-model depends on it only through phi - o_L and "
        "phi - o_D, so it can be fitted only with one offset fixed (--fit-pitch-angle --fix o_d=0).",
    )
    fit.add_argument("source", help=SOURCE_HELP)
    fit.add_argument(
        "--scaling",
        choices=["plain", "published"],
        default="plain",
        help="for Fourier CSV files: 'published' means the tables' 100 C_T* and -1000 C_Q*",
    )
    fit.add_argument(
        "--accept-poor", action="store_true", help="accept a fit below the quality gate (reported as a warning, exit 0)"
    )
    fit.add_argument(
        "--model",
        default=None,
        help="model kind to fit: L (default), H or harmonic-K (K = 1..8; the four-quadrant model)",
    )
    pitch = fit.add_mutually_exclusive_group()
    pitch.add_argument("--pitch-ratio", type=float, help="P/D of the propeller (default: from the data)")
    pitch.add_argument("--pitch-angle", type=float, help="pitch angle phi in degrees (default: from the data)")
    fit.add_argument("--beta-range", type=float, nargs=2, metavar=("LO", "HI"), help="fit window in degrees (0 50)")
    fit.add_argument(
        "--window",
        type=float,
        nargs=3,
        action="append",
        metavar=("LO", "HI", "W"),
        help="a residual window in degrees with its weight (repeatable; default: the model's)",
    )
    fit.add_argument(
        "--quadrant-weights",
        type=float,
        nargs=4,
        metavar=("Q1", "Q2", "Q3", "Q4"),
        help="residual weight factors of ahead, crash back, back, crash ahead (1 1 1 1)",
    )
    fit.add_argument(
        "--anchor",
        type=float,
        nargs=2,
        action="append",
        metavar=("BETA", "W"),
        help="an extra residual point at BETA degrees with weight W, e.g. bollard: --anchor 0 10 "
        "--anchor 180 10 (repeatable; default: the model's)",
    )
    fit.add_argument("--no-anchors", action="store_true", help="no anchor points (overrides the model's default)")
    fit.add_argument("--thrust-weight", type=float, help="weight of the C_T residuals (1)")
    fit.add_argument("--torque-weight", type=float, help="weight of the (2/0.7) C_Q residuals (1)")
    fit.add_argument("--efficiency-weight", type=float, help="weight of the efficiency-shape residuals (1.25 L, 0 H)")
    fit.add_argument("--fix", action="append", metavar="NAME=VALUE", help="hold a parameter (angles in degrees)")
    fit.add_argument("--fit-pitch-angle", action="store_true", help="fit phi too (needs --fix o_l=... or o_d=...)")
    fit.add_argument("--unconstrained", action="store_true", help="plain least squares, no constraints")
    fit.add_argument("--config", help="a fit config JSON (or a result file, to rerun its config)")
    fit.add_argument("--out", help="write the result JSON here (atomically)")
    fit.add_argument(
        "--plot",
        help="write the fit figure (data against model, residuals, margins) to this .png/.svg/.pdf file, "
        "or into this existing directory as SOURCE-fit.png",
    )
    fit.add_argument(
        "--bollard-speed", type=float, metavar="N", help="Remark 1: maximum shaft speed in rev/s at bollard pull"
    )
    fit.add_argument("--bollard-thrust", type=float, metavar="T", help="Remark 1: bollard thrust in N at N")
    fit.add_argument("--bollard-torque", type=float, metavar="Q", help="Remark 1: bollard torque in N m at N")
    fit.add_argument("--diameter", type=float, help="propeller diameter in m (for the bollard correction)")
    fit.add_argument("--rho", type=float, help="water density in kg/m^3 (for the bollard correction; default 1025)")
    fit.set_defaults(func=_fit)

    chk = sub.add_parser(
        "check",
        help="monotonicity, passivity, efficiency and C^0/C^1/C^2 of a model (exit status 1 if a check says no)",
        description="Check a coefficient model: thrust and torque monotone in n (exact criterion and an n-v_a grid), "
        "passive (c_D >= 0), peak open-water efficiency below 1, and C^0, C^1, C^2 over the envelope "
        "|n| <= N_MAX, |v_a| <= V_MAX.",
        epilog="Exit status: 0 if every check passes, 1 if a check says no (the failing ones are listed), 2 for bad "
        "input (an unknown source, a non-finite or out-of-range option).",
    )
    chk.add_argument("source", help="bundled name (O), NAME:H, NAME:openwater, paper, a fit JSON, a Fourier CSV")
    chk.add_argument("--json", help="write the report as strict JSON here (atomically; null for undefined numbers)")
    chk.add_argument("--diameter", type=float, default=0.1, help="propeller diameter in m, > 0 (default 0.1)")
    chk.add_argument("--rho", type=float, default=1025.0, help="water density in kg/m^3, > 0 (default 1025)")
    chk.add_argument("--n-max", type=float, default=30.0, help="envelope |n| <= N_MAX rev/s, > 0 (default 30)")
    chk.add_argument("--v-max", type=float, default=2.0, help="envelope |v_a| <= V_MAX m/s, > 0 (default 2)")
    chk.add_argument("--points", type=int, default=41, help="grid points per axis, odd, 5..401 (default 41)")
    chk.add_argument("--smooth", type=float, default=0.0, help="origin smoothing radius in m/s, >= 0 (default 0: off)")
    chk.set_defaults(func=_check)

    grd = sub.add_parser(
        "grid",
        help="evaluate T, Q, power, efficiency (and derivatives) on an n-v_a grid into a .npz or .csv file",
        description="Evaluate a propeller on the n-v_a grid LO..HI x LO..HI (COUNT points each, ends included), "
        "chunk by chunk, streamed to the output file, which appears atomically when complete. The sizes are "
        "estimated first: a grid beyond --max-points, or whose working memory cannot be kept below --max-memory, "
        "is refused before anything is computed. A progress bar is shown on stderr if it is a terminal.",
        epilog="Exit status: 0 on success, 2 for bad input (non-finite bounds, LO >= HI, a COUNT that is not a whole "
        "number >= 1, a grid too big, an unknown source or quantity, an output that is not .npz or .csv).",
    )
    grd.add_argument("source", help="bundled name (O), NAME:H, NAME:openwater, paper, a fit JSON, a Fourier CSV")
    grd.add_argument("--n", type=float, nargs=3, metavar=("LO", "HI", "COUNT"), default=[-30, 30, 61],
                     help="shaft speeds in rev/s (default -30 30 61)")  # fmt: skip
    grd.add_argument("--va", type=float, nargs=3, metavar=("LO", "HI", "COUNT"), default=[-2, 2, 41],
                     help="advance speeds in m/s (default -2 2 41)")  # fmt: skip
    grd.add_argument("--quantities", default="thrust,torque", help="comma-separated: thrust,torque,power,efficiency")
    grd.add_argument("--derivatives", type=int, choices=[0, 1, 2], default=0, help="0, 1 (gradients), 2 (Hessians)")
    grd.add_argument("--diameter", type=float, default=0.1, help="propeller diameter in m (default 0.1)")
    grd.add_argument("--rho", type=float, default=1025.0, help="water density in kg/m^3 (default 1025)")
    grd.add_argument("--handedness", choices=["right", "left"], default="right")
    grd.add_argument("--smooth", type=float, default=0.0, help="origin smoothing radius in m/s")
    grd.add_argument("--max-points", type=int, default=10**8, help="refuse grids with more points (default 10^8)")
    grd.add_argument("--max-memory", type=float, default=2048.0, metavar="MIB",
                     help="working memory limit in MiB; the chunk is sized to fit (default 2048)")  # fmt: skip
    grd.add_argument("--devices", choices=["all", "local"], default=None,
                     help="split each chunk over all devices or this process's (docs/scale-out.md)")  # fmt: skip
    grd.add_argument("--out", required=True, help="output file, .npz or .csv (streamed, appears atomically)")
    grd.set_defaults(func=_grid)

    plot = sub.add_parser("plot", help="the seed paper's Figs. 2-6 for a data set, Healey's model and an L-model fit")
    plot.add_argument("source", help="a bundled name or a Fourier CSV (the O-model)")
    plot.add_argument("--fit", help="an L-model fit result JSON (default: fit now with default settings)")
    plot.add_argument("--out", required=True, help="output folder")
    plot.add_argument("--format", choices=["png", "svg", "pdf"], default="png")
    plot.add_argument("--diameter", type=float, default=0.076, help="Fig. 2 thruster diameter in m (0.076)")
    plot.add_argument("--n-max", type=float, default=50.0, help="Fig. 2 shaft speed range in rev/s (50)")
    plot.set_defaults(func=_plot)

    data = sub.add_parser("data", help="bundled and user data: list, show, check")
    data_sub = data.add_subparsers(dest="data_command", required=True)
    data_sub.add_parser(
        "list", help="list the bundled sources: four-quadrant sets, their corrected variants, ka4-70-19a-pd1.4"
    ).set_defaults(func=_data_list)
    for name, func, text in (
        ("show", _data_show, "metadata and open-water facts of a bundled set or a data file"),
        ("check", _data_check, "validate a bundled set or a data file (exit status 1 if there are findings)"),
    ):
        cmd = data_sub.add_parser(name, help=text)
        cmd.add_argument("source", help="a bundled name (see 'jaxprop data list'), any source, or a CSV file")
        cmd.add_argument(
            "--scaling",
            choices=["plain", "published"],
            default="plain",
            help="for Fourier CSV files: 'published' means the tables' 100 C_T* and -1000 C_Q*",
        )
        cmd.set_defaults(func=func)

    bs = sub.add_parser(
        "bseries",
        help="the L-model of any B-series propeller from the bundled atlas, and its quality against the polynomial",
    )
    bs.add_argument("propeller", help="B<Z>-<100 A_E/A_0>, e.g. B4-70 (Z = 2..7, A_E/A_0 = 0.30-1.05)")
    bs.add_argument("--pitch-ratio", type=float, required=True, help="P/D (0.5-1.4)")
    bs.set_defaults(func=_bseries)

    from .export import _cli as export_cli

    exp = sub.add_parser(
        "export",
        help="write a model as a beta table, open-water table, Fourier table, thrust map, C code or an FMU "
        "(docs/export.md)",
    )
    export_cli.add_arguments(exp)
    exp.set_defaults(func=export_cli.run)
    return parser


def _version() -> str:
    import importlib.metadata

    try:
        return importlib.metadata.version("jaxprop")
    except importlib.metadata.PackageNotFoundError:
        from jaxprop import __version__

        return __version__


def main(argv: Sequence[str] | None = None) -> int:
    """Run the `jaxprop` command. Exit codes: 0 success; 1 a fit failed or a check said no; 2 bad input (one line
    on stderr naming the file, field or argument); 130 interrupted (Ctrl-C), with nothing written after it."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        configure_jax()
        code = args.func(args)
        sys.stdout.flush()  # inside the try: a closed pipe is seen here, not as a traceback at exit
        return code
    except KeyboardInterrupt:
        # Every writer renames a complete temporary into place, so an interrupt leaves no partial file.
        print(f"jaxprop {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # A reader that stops early (| head): silence, and no second error when Python flushes stdout at exit.
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except MemoryError:
        print(f"jaxprop {args.command}: error: out of memory (the input or the request is too large)", file=sys.stderr)
        return 2
    except RecursionError:
        print(f"jaxprop {args.command}: error: input nested too deeply", file=sys.stderr)
        return 2
    except (ValueError, KeyError, OSError, TypeError) as error:
        # Bad input: one clear line naming what is wrong, no traceback.
        message = error.args[0] if isinstance(error, KeyError) and error.args else error
        print(f"jaxprop {args.command}: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
