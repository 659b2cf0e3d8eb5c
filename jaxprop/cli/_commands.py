"""The other commands: report, bseries, data, check, grid, plot."""

from __future__ import annotations

import argparse
import sys
from typing import Literal

from ._fit import _positive, _ranged, check_outputs


def _report(args: argparse.Namespace) -> int:
    import numpy as np

    from .. import analysis, models, propeller
    from .._core import rotation_sign

    _ranged("--diameter", args.diameter, "diameter")
    _ranged("--rho", args.rho, "rho")
    model = models.LModel.paper()
    print("L-model of Häusler et al. (2013): c_Lmax = 0.5749, c_Dmin = 0.0273, c_Dmax = 1.0383,")
    print(f"  o_L = -1.6157 deg, o_D = 1.9309 deg, phi = atan(1.4/pi) = {np.rad2deg(float(model.pitch_angle)):.2f} deg")
    print()
    print("Open water (first quadrant)")
    print(f"{'J':>6} {'K_T':>8} {'10 K_Q':>8} {'eta_0':>8}")
    J = np.round(np.arange(0.0, 1.1 + 1e-9, 0.1), 10)
    k_t, k_q, eta = (np.asarray(x) for x in analysis.open_water(model, J))
    for row in zip(J, k_t, 10 * k_q, eta, strict=True):
        print("{:6.2f} {:8.4f} {:8.4f} {:8.4f}".format(*row))
    prop = propeller.Propeller(model, args.diameter, args.rho, handedness=args.handedness)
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
        beta = float(propeller.advance_angle(n, v_a, args.diameter, args.handedness))
        name = propeller.quadrant_name(beta)
        p = float(prop.power(n, v_a)) + 0.0  # no "-0.00" at n = 0
        print(f"{n:8.1f} {v_a:10.2f} {np.rad2deg(beta) % 360:11.2f} {name:>12} {t:9.3f} {q:9.4f} {p:9.2f}")
    return 0


def _bseries(args: argparse.Namespace) -> int:
    import re

    import numpy as np

    from .. import analysis, data as sources
    from ..models import bseries_lmodel

    match = re.fullmatch(r"[Bb](\d)-(\d{2,3})", args.propeller)
    if match is None:
        raise ValueError(f"propeller: expected B<Z>-<100 A_E/A_0>, e.g. B4-70, got {args.propeller!r}")
    blades, area = int(match[1]), int(match[2]) / 100.0
    # One domain for both views: the B-series polynomial's (Z, A_E/A_0, P/D), each refused by the name the user typed.
    _positive("--pitch-ratio", args.pitch_ratio)
    try:
        sources.BSeriesPolynomial(args.pitch_ratio, area, blades)
    except sources.OpenWaterRangeError as error:
        what = "--pitch-ratio" if "pitch_ratio" in str(error) else f"propeller {args.propeller}"
        why = str(error).split(";")[0].removeprefix("BSeriesPolynomial: ")
        raise ValueError(f"{what}: outside the B-series regression's design range ({why})") from None
    if args.out is not None and not args.four_quadrant:
        raise ValueError("--out: give --four-quadrant too (the L-model of the atlas is printed, not written)")
    if args.four_quadrant:
        return _bseries_four_quadrant(args, blades, area)
    model = bseries_lmodel(blades, area, args.pitch_ratio)
    reference = sources.BSeriesPolynomial(args.pitch_ratio, area, blades)
    print(
        f"L-model of the B-series {args.propeller.upper()} at P/D {args.pitch_ratio:g} (bundled atlas, "
        "jaxprop.bseries_lmodel):"
    )
    print(
        f"  c_Lmax = {float(model.cl_max):.4f}, c_Dmin = {float(model.cd_min):.4f}, c_Dmax = "
        f"{float(model.cd_max):.4f}, o_L = {np.rad2deg(float(model.o_l)):.3f} deg, o_D = "
        f"{np.rad2deg(float(model.o_d)):.3f} deg, phi = {np.rad2deg(float(model.pitch_angle)):.2f} deg"
    )
    # Both curves on one fine J grid, the model's in one compiled call (cached on disk after the first run), the
    # facts from the tables: a fraction of a second, where eager evaluation took seconds.
    import jax

    from ..analysis import table_facts

    j = np.linspace(0.0, 1.3 * reference.zero_thrust_advance_ratio, 400)
    k_t, k_q, _ = (np.asarray(x) for x in jax.jit(analysis.open_water)(model, j))
    grid_poly = sources.BSeriesPolynomial(args.pitch_ratio, area, blades, extrapolate=True)
    r_t, r_q, _ = (np.asarray(x) for x in grid_poly.open_water(j))
    mine, theirs = table_facts(j, k_t, k_q), table_facts(j, r_t, r_q)
    print("Against the B-series polynomial (first quadrant):")
    for name, label in (
        ("kt0", "K_T(0)"),
        ("kq0", "K_Q(0)"),
        ("eta_peak", "eta_peak"),
        ("j_peak", "J(eta_peak)"),
        ("j_zero_thrust", "J(K_T = 0)"),
        ("j_zero_torque", "J(K_Q = 0)"),
    ):
        a, b = getattr(mine, name), getattr(theirs, name)
        print(f"  {label:<12} model {a:8.4f}   polynomial {b:8.4f}   difference {a - b:+8.4f}")
    inside = j <= 0.98 * theirs.j_zero_thrust
    rms_t = np.sqrt(np.mean((k_t - r_t)[inside] ** 2))
    rms_q = np.sqrt(np.mean((10 * (k_q - r_q))[inside] ** 2))
    print(f"  rms K_T {rms_t:.4f}, rms 10 K_Q {rms_q:.4f} over 0 <= J <= 0.98 J(K_T = 0)")
    return 0


def _bseries_four_quadrant(args: argparse.Namespace, blades: int, area: float) -> int:
    """`jaxprop bseries B<Z>-<AE> --pitch-ratio P --four-quadrant [--out F.csv]`: the Wageningen prior's mean
    four-quadrant model of the design, its +-1 sigma bands at the characteristic angles, and the design warnings."""
    from pathlib import Path

    import numpy as np

    from .. import data as sources, export, fitting

    _positive("--pitch-ratio", args.pitch_ratio)
    if args.out is not None:
        if Path(args.out).is_dir() or not args.out.lower().endswith(".csv"):
            raise ValueError(f"--out {args.out}: give a .csv file (a Fourier table, readable as a SOURCE)")
        check_outputs(args.force, args.out)
    prior = fitting.wageningen_prior().for_design(blades, area, args.pitch_ratio)
    print(f"Four-quadrant model of the B-series {args.propeller.upper()} at P/D {args.pitch_ratio:g}: the mean of the")
    print(f"  {prior.label} prior (harmonic-4 curves; docs/prior-validation.md: how far to trust it)")
    for note in prior.warnings:
        print(f"  warning: {note}")
    angles = {"bollard ahead": 0.0, "crash back": 135.0, "bollard astern": 180.0, "crash ahead": -45.0}
    c_t, sd_t, c_q, sd_q = (np.asarray(x) for x in prior.bands(np.deg2rad(list(angles.values()))))
    print("  beta [deg]   C_T +- 1 sigma        C_Q +- 1 sigma")
    for i, (label, beta) in enumerate(angles.items()):
        print(f"  {beta:7.1f}   {c_t[i]:+.4f} +- {sd_t[i]:.4f}    {c_q[i]:+.5f} +- {sd_q[i]:.5f}   {label}")
    if args.out is not None:
        # The design goes into the file (issue 33 item 6): read back, it plots and fits with a prior as the design.
        design = {"pitch_ratio": args.pitch_ratio, "metadata": {"blades": blades, "area_ratio": area}}
        source = sources.Source(args.propeller.upper(), "model", prior.model(), **design)
        print(f"wrote {export.export_fourier(source, args.out)}")
    return 0


def _data_source(args: argparse.Namespace):
    """The `data show/check` source: catalogue names (the bundled sets, NAME:corrected, ka4-70-19a-pd1.4) carry
    their own metadata, and their known defects are printed by the command, not warned; anything else resolves as
    a source."""
    import warnings

    from .. import data as sources

    try:
        entry = sources.entry(args.source)
    except KeyError:
        return _source(args.source, args.scaling)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sources.DataDefectWarning)
        return entry.load(), entry.info()


def _source(source: str, scaling: Literal["plain", "published"] | None = None):
    """The `data` commands' view of a source (jaxprop.resolve): returns (object, metadata)."""
    from .. import fitting

    src = fitting.resolve(source, scaling=scaling)
    meta = dict(src.metadata)
    if src.checksum:
        meta.setdefault("checksum", src.checksum)
    if source.lower().endswith((".csv", ".json")):
        meta.setdefault("path", source)
    return src.obj, meta


def _print_facts(facts, missing: str = "none in the first quadrant") -> None:
    """Print an `OpenWaterFacts` (jaxprop.analysis.open_water); a NaN fact is printed as `missing` (e.g. "not reached
    in the table")."""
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

    from .. import data as sources, propeller

    print(f"{'name':<24} {'kind':<10} {'Z':>2} {'AE/A0':>6} {'P/D':>5} {'phi [deg]':>9} {'nozzle':>6}  defects")
    for e in sources.catalogue():
        phi = float(propeller.pitch_angle_from_ratio(e.pitch_ratio))
        defects = ", ".join(e.defects) or "-"
        if e.corrected:
            defects += f" ({', '.join(e.corrections)} corrected)"
        print(
            f"{e.name:<24} {e.kind:<10} {e.blades:>2} {e.area_ratio:>6.2f} {e.pitch_ratio:>5.2f} "
            f"{math.degrees(phi):>9.2f} {e.nozzle or '-':>6}  {defects}"
        )
    return 0


def _data_show(args: argparse.Namespace) -> int:

    from .. import data as sources
    from ..analysis import open_water_facts

    obj, meta = _data_source(args)
    print(f"{args.source}:")
    for key in ("title", "series", "blades", "area_ratio", "pitch_ratio", "pitch_angle_deg", "nozzle", "harmonics"):
        if key in meta:
            print(f"  {key}: {meta[key]}")
    for key in ("publication", "original_tests", "scaling_undone", "corrections", "table", "path", "checksum"):
        if key in meta:
            print(f"  {key}: {meta[key]}")
    base = meta.get("name", args.source.partition(":")[0])
    for d in meta["defects"] if isinstance(meta.get("defects"), list) else []:  # bundled sets only
        print(f"  known defect {d['coefficient']}: {sources.defect_description(base, d)}")
    if isinstance(obj, sources.DataSet):
        for line in obj.describe():
            print(f"  {line}")
        if obj.missing_fact is not None:
            _print_facts(obj.facts(), missing=obj.missing_fact)
        return 0
    print(f"  {obj.summary()}")
    _print_facts(open_water_facts(obj))
    return 0


def _data_check(args: argparse.Namespace) -> int:

    from .. import data as sources, models

    obj, meta = _data_source(args)
    base = meta.get("name", args.source.partition(":")[0])
    for d in meta["defects"] if isinstance(meta.get("defects"), list) else []:  # bundled sets only
        # The load warning's wording, on stderr (the findings below are the check's output).
        print(
            f"warning: {base}: known defect in {d['coefficient']}: {sources.defect_description(base, d)}",
            file=sys.stderr,
        )
    if not isinstance(obj, models.FourierModel):
        print(f"{args.source}: read without error (validation checks apply to Fourier series only)")
        return 0
    findings = sources.validate(obj, meta)
    if not findings:
        print(f"{args.source}: no findings")
        return 0
    print(f"{args.source}: {len(findings)} finding(s)")
    for f in findings:
        print(f"  [{f.check}] {f}")
    return 1


def _model(source: str, scaling: Literal["plain", "published"] | None = None):
    """A coefficient model from a source (the grammar of jaxprop.resolve); data-only sources are refused with a
    message that says what to give instead."""
    from .. import fitting

    return fitting.resolve(source, scaling=scaling).model("this command")


def _check(args: argparse.Namespace) -> int:
    from .. import analysis
    from .._core import atomic_write_text, dumps_strict
    from ..analysis import check

    # The envelope's settings are checked (and their ranges stated) by the library's check.
    check_outputs(args.force, args.json)
    model = _model(args.source)
    report = check(model, args.diameter, args.rho, args.n_max, args.v_max, args.smooth, args.points)
    env, mono, grd, pas = report.envelope, report.monotonicity, report.grid_monotonicity, report.passivity
    smo = report.smoothness
    verdict = report.verdicts
    yes = {True: "yes", False: "NO"}

    def points(p):
        return str([list(x) for x in p[:3]])

    smoothing = f", origin smoothing {env.origin_radius} m/s" if env.origin_radius else ""
    print(
        f"{args.source} ({report.model}); envelope |n| <= {env.n_max} rev/s, |v_a| <= {env.v_max} m/s, "
        f"D = {env.diameter} m{smoothing}"
    )
    rows = [
        (
            "thrust monotone in n (criterion)",
            yes[mono.monotone_thrust],
            f"min g = {mono.thrust_margin:.4g} at beta = {mono.thrust_worst_beta_deg:.2f} deg",
        ),
        (
            "thrust monotone in n (grid)",
            yes[verdict["monotone_thrust_grid"]],
            f"min dT/dn = {grd.min_dthrust_dn:.4g} N s at (n, v_a) = {list(grd.worst_thrust_point)}",
        ),
        (
            "torque monotone in n (criterion)",
            yes[mono.monotone_torque],
            f"min g = {mono.torque_margin:.4g} at beta = {mono.torque_worst_beta_deg:.2f} deg",
        ),
    ]
    k4 = report.smoothed_monotonicity
    if k4 is not None:
        rows[1:1] = [
            (
                "  smoothed: thrust g_4 >= 0",
                yes[k4.monotone_thrust],
                f"min g_4 = {k4.thrust_margin:.4g} at beta = {k4.thrust_worst_beta_deg:.2f} deg",
            )
        ]
        rows.append(
            (
                "  smoothed: torque g_4 >= 0",
                yes[k4.monotone_torque],
                f"min g_4 = {k4.torque_margin:.4g} at beta = {k4.torque_worst_beta_deg:.2f} deg",
            )
        )
    rows += [
        (
            "torque monotone in n (grid)",
            yes[verdict["monotone_torque_grid"]],
            f"min dQ/dn = {grd.min_dtorque_dn:.4g} N m s at (n, v_a) = {list(grd.worst_torque_point)}",
        ),
        (
            "passive (c_D >= 0)",
            yes[verdict["passive"]],
            f"min c_D = {pas.min_drag_coefficient:.4g} at beta = {pas.min_drag_beta_deg:.2f} deg",
        ),
        (
            "efficiency below 1",
            yes[verdict["eta_below_one"]],
            f"peak eta_0 = {report.eta_peak:.4f} at J = {report.j_peak:.4f}",
        ),
        ("zero thrust / zero torque", "", f"J = {report.j_zero_thrust:.4f} / {report.j_zero_torque:.4f}"),
        (
            "C^0 (continuous)",
            yes[verdict["continuous"]],
            f"{smo.discontinuous_count} points jump, e.g. {points(smo.discontinuous_at)}"
            if smo.discontinuous_count
            else "",
        ),
        ("C^1", yes[verdict["c1"]], f"gradient vs FD: {smo.gradient_fd_max_rel_error:.2g} relative"),
        (
            "C^2 except at the origin",
            yes[verdict["c2_except_origin"]],
            f"Hessian vs FD of gradients: {smo.hessian_fd_max_rel_error:.2g} relative",
        ),
        (
            "C^2 at the origin",
            yes[verdict["c2_at_origin"]],
            f"not C^2 at {points(smo.not_c2_at)}" if smo.not_c2_count else "",
        ),
    ]
    if smo.non_finite_points:
        rows.append(("non-finite values or derivatives", "", f"at {smo.non_finite_points} grid points"))
    for label, answer, detail in rows:
        print(f"  {label:<34} {answer:<4} {detail}")
    also = ("c2_at_origin",) if args.require_origin_c2 else ()
    failed = report.required_failed(also)
    reported = [name for name in report.failed if name not in failed]
    for name in reported:
        print(f"  reported, not required: {name}: {analysis.REPORTED_ONLY_CHECKS[name]}")
    print("required checks pass" if not failed else f"required checks that say no: {', '.join(failed)}")
    if args.json:
        doc = report.to_json()
        doc.update(required=[*analysis.REQUIRED_CHECKS, *also], required_passed=not failed)
        atomic_write_text(args.json, dumps_strict(doc))
        print(f"wrote {args.json}")
    return 0 if not failed else 1


def _grid(args: argparse.Namespace) -> int:
    from .. import analysis as grid, propeller
    from .._core import text_progress
    from . import _distributed

    # Everything cheap is checked before the model is loaded (and before joining a group): the flags, the axes, the
    # output's suffix.
    group = _distributed.requested(args)
    for flag, (lo, hi, _), key in (("--n", args.n, "n_max"), ("--va", args.va, "v_max")):
        _ranged(flag, lo, key, symmetric=True)
        _ranged(flag, hi, key, symmetric=True)
    _ranged("--diameter", args.diameter, "diameter")
    _ranged("--rho", args.rho, "rho")
    _ranged("--smooth", args.smooth, "origin_radius")
    n_axis = grid.grid_axis(*args.n, name="--n")
    v_axis = grid.grid_axis(*args.va, name="--va")
    quantities = tuple(q.strip() for q in args.quantities.split(","))
    per_process = "{process}" in args.out
    if per_process and not args.out.lower().endswith(".npz"):
        raise ValueError(f"--out {args.out}: a file per process ({{process}} in the name) is written as .npz")
    check_outputs(args.force, args.out.replace("{process}", str(args.process_id or 0)))
    if group:
        _distributed.initialize(args)
    try:
        model = _model(args.source)
        prop = propeller.Propeller(
            model, args.diameter, args.rho, handedness=args.handedness, origin_radius=args.smooth
        )
        mesh = None
        if args.devices is not None or group:
            from ..analysis import device_mesh

            mesh = device_mesh(args.devices or "all")
        progress = text_progress(sys.stderr)
        max_points, max_memory = args.max_points, args.max_memory * 1024**2
        if per_process:
            import jax

            out = args.out.replace("{process}", str(jax.process_index()))
            part = grid.write_block(
                prop,
                n_axis,
                v_axis,
                out,
                quantities,
                args.derivatives,
                progress=progress,
                max_points=max_points,
                max_memory=max_memory,
                mesh=mesh,
            )
            print(
                f"wrote {part.path}: points {part.start} to {part.stop - 1} of the {part.shape[0]} x "
                f"{part.shape[1]} grid (flat, n major), {', '.join(part.keys[5:])}"
            )
            return 0
        written = grid.write_grid(
            prop,
            n_axis,
            v_axis,
            args.out,
            quantities,
            args.derivatives,
            progress=progress,
            max_points=max_points,
            max_memory=max_memory,
            mesh=mesh,
        )
        if _distributed.is_writer():
            print(
                f"wrote {written.path}: {written.shape[0]} x {written.shape[1]} = {written.points} points, "
                f"{', '.join(written.keys[2:])}"
            )
        return 0
    finally:
        if group:
            import jax

            jax.distributed.shutdown()


def _plot(args: argparse.Namespace) -> int:
    """Any source: a four-quadrant data set (Fourier series) gets the paper's Figs. 2-6 with an L-model fit (--fit or
    fitted now); any other model (paper, a fit result alone, NAME:H, ...) gets Figs. 2-6 of itself; data (samples,
    tables, thruster measurements, polynomials) get the fit figure (and the data in their own terms) of a fit
    (--fit or fitted now)."""
    from pathlib import Path

    from .. import fitting, models, plots

    _ranged("--diameter", args.diameter, "diameter")
    _ranged("--n-max", args.n_max, "n_max")
    source = fitting.resolve(args.source)
    fit_model = fitting.load_fit(args.fit) if args.fit else None
    out = Path(args.out)
    if source.is_model:
        names = [f"fig{k}.{args.format}" for k in range(2, 7)]
    else:
        names = [f"fit.{args.format}", f"{source.kind.replace('_', '-')}.{args.format}"]
    check_outputs(args.force, *(str(out / name) for name in names))
    if source.is_model and isinstance(source.obj, models.FourierModel):
        if fit_model is not None and not isinstance(fit_model, models.LModel):
            kind = type(fit_model).__name__
            raise ValueError(f"{args.fit}: --fit needs an L-model fit result, this file holds a {kind}")
        if fit_model is None:
            result = fitting.fit(source)
            fit_model, pitch_angle = result.model, result.params["pitch_angle"]
        else:
            pitch_angle = float(fit_model.pitch_angle)
        files = plots.paper_figures(source.obj, pitch_angle, out, fit_model, args.format, args.diameter, args.n_max)
    elif source.is_model:
        drawn = {args.source[:40]: source.model("plot")}
        if fit_model is not None:
            drawn["L" if isinstance(fit_model, models.LModel) else Path(args.fit).stem[:40]] = fit_model
        files = plots.model_figures(drawn, out, args.format, args.diameter, args.n_max)
    else:
        if fit_model is None:
            result = fitting.fit(source)
            if not result.success:
                raise ValueError(f"{args.source}: the fit failed ({'; '.join(result.failures)}); give --fit FILE")
        else:
            result = fit_model
        data, _ = fitting.fit_data(source)
        files = [plots.fit_figure(result, data, out / f"fit.{args.format}")]
        if source.has_own_view:
            files.append(plots.data_figure(result, source.obj, out / f"{source.kind.replace('_', '-')}.{args.format}"))
    for f in files:
        print(f"wrote {f}")
    return 0
