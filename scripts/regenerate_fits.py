"""Regenerate fits/: a config and a result for every bundled four-quadrant set and for the Ka 4-70 / 19A P/D 1.4
open-water polynomial, and the tables in fits/README.md.

    .venv/bin/python scripts/regenerate_fits.py

Configs in fits/configs/ are read if present (edit them to change a fit) and written with the defaults otherwise.
Deterministic: a rerun gives the same parameters and metrics (wall times aside).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import jaxprop as jp  # noqa: E402
from jaxprop.data import atomic_write_text  # noqa: E402
from jaxprop.fitting import FitConfig, four_quadrant_quality, quality  # noqa: E402
from jaxprop.models import monotonicity_criterion  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FITS = ROOT / "fits"
# Every fittable bundled source, a set with a documented correction in its corrected variant (NAME:corrected).
_ENTRIES = jp.data.catalogue()
_CORRECTED = {e.base for e in _ENTRIES if e.corrected}
SOURCES = [e.name for e in _ENTRIES if e.corrected or (e.kind != "fourier" or e.base not in _CORRECTED)]
#: The harmonic model's default order (chosen by evidence: fits/README.md, "Order").
HARMONIC = "harmonic-4"
PAPER = {"cl_max": 0.5749, "cd_min": 0.0273, "cd_max": 1.0383, "o_l_deg": -1.6157, "o_d_deg": 1.9309}


def main() -> int:
    if "--order-only" in sys.argv[1:]:
        # Only the order section of fits/README.md, from fits/harmonic_order.json (after scripts/harmonic_order.py).
        path = FITS / "README.md"
        text = path.read_text()
        head = text.split("## Order of the harmonic model", 1)[0]
        atomic_write_text(path, head + order_section())
        return 0
    (FITS / "configs").mkdir(parents=True, exist_ok=True)
    (FITS / "results").mkdir(parents=True, exist_ok=True)
    rows = []
    for source in SOURCES:
        stem = source.partition(":")[0]
        config_path = FITS / "configs" / f"{stem}.json"
        if config_path.exists():
            doc = json.loads(config_path.read_text())
            config = FitConfig.from_json(doc["config"])
        else:
            config = FitConfig()
            doc = {"source": source, "config": config.to_json()}
            atomic_write_text(config_path, json.dumps(doc, indent=2) + "\n")
        # The atlas keeps a fit below the quality gate (b4-70-pd0.5), with the gate's warning in its result file.
        result = jp.fit(jp.resolve(doc["source"]), config, on_failure="return", accept_poor=True)
        jp.write_fit(result, FITS / "results" / f"{stem}.json")
        rows.append((source, result, quality(result)))
        print(f"{source}: {'ok' if result.success else 'FAILED'}", file=sys.stderr)
    # For a fit that misses the bar: the same fit without the constraints, to show which one is in the way.
    unconstrained = {}
    for source, result, q in rows:
        if not (result.success and all(v.passed for v in q.values())):
            stem = source.partition(":")[0]
            config = FitConfig.from_json(json.loads((FITS / "configs" / f"{stem}.json").read_text())["config"])
            free = jp.fit(
                jp.resolve(source),
                dataclasses.replace(config, constrained=False),
                on_failure="return",
                accept_poor=True,
            )
            unconstrained[source] = (free, quality(free))
    # The harmonic lift/drag model with its defaults (whole circle), all sources in one batch.
    (FITS / "results" / HARMONIC).mkdir(parents=True, exist_ok=True)
    harmonic = jp.fit_batch([jp.resolve(s) for s in SOURCES], FitConfig(model=HARMONIC), accept_poor=True)
    for source, result in zip(SOURCES, harmonic, strict=True):
        jp.write_fit(result, FITS / "results" / HARMONIC / f"{source.partition(':')[0]}.json")
        print(f"{source} ({HARMONIC}): {'ok' if result.success else 'FAILED'}", file=sys.stderr)
    # The default propeller over the whole circle: the data (O), the L fit and the harmonic fit.
    from jaxprop import plots

    default = SOURCES.index("b4-70-pd1.4")
    plots.four_quadrant_figure(
        {
            "O (B4-70 P/D 1.4)": jp.data.load("b4-70-pd1.4"),
            "L (0-50 deg fit)": rows[default][1].model,
            f"harmonic (K = {HARMONIC.split('-')[1]}, whole circle)": harmonic[default].model,
        },
        ROOT / "docs" / "figures" / "four_quadrant.png",
        "B4-70 P/D 1.4 over the whole circle",
    )
    text = readme(rows, unconstrained) + four_quadrant_section(rows, harmonic) + weights_section(harmonic)
    text += order_section()
    # The prior's section is written by scripts/prior_validation.py: kept as it is.
    old = (FITS / "README.md").read_text() if (FITS / "README.md").exists() else ""
    marker = "\n## Four quadrants from first-quadrant data: the Wageningen prior"
    if marker in old:
        text = text.rstrip() + "\n" + marker + old.split(marker, 1)[1]
    atomic_write_text(FITS / "README.md", text)
    main_readme = ROOT / "docs" / "results.md"  # the tables stand there too, between markers
    for (begin, end), (first, last) in (
        (("<!-- fits:begin -->", "<!-- fits:end -->"), ("| source | c_Lmax", "## Quality")),
        (("<!-- four-quadrant:begin -->", "<!-- four-quadrant:end -->"), ("| source | model | bollard", "\n\n")),
    ):
        current = main_readme.read_text()
        if begin in current and end in current:
            start = text.index(first)
            table = text[start : text.index(last, start)].strip()
            head, rest = current.split(begin, 1)
            atomic_write_text(main_readme, f"{head}{begin}\n{table}\n{end}{rest.split(end, 1)[1]}")
    return 0 if all(r.success for _, r, _ in rows) else 1


_H = jp.fitting.parametrisation(HARMONIC)
#: The harmonic model's settings before they were chosen by the comparison below (the L-model's efficiency weight).
FIRST_WEIGHTS = {
    "efficiency_weight": 1.25,
    "anchors": ((0.0, 100.0), (math.pi, 100.0)),
    "windows": ((-math.pi, math.pi, 1.0), (0.0, math.radians(50.0), 3.0)),
}


def weights_section(harmonic: list) -> str:
    """Why the harmonic model's weights are its defaults: the same batch with the first weights, and with the
    defaults but no constraints, against the four-quadrant bar; and the set that misses, at a higher order."""
    four_q = [e for e in SOURCES if jp.data.entry(e.partition(":")[0]).kind == "fourier"]
    index = [SOURCES.index(s) for s in four_q]
    runs = {
        "defaults": [harmonic[i] for i in index],
        "first weights (efficiency 1.25, anchors 100, 0-50 deg at 3)": jp.fit_batch(
            [jp.resolve(s) for s in four_q], FitConfig(model=HARMONIC, **FIRST_WEIGHTS), accept_poor=True
        ),
        "defaults without constraints": jp.fit_batch(
            [jp.resolve(s) for s in four_q], FitConfig(model=HARMONIC, constrained=False), accept_poor=True
        ),
    }
    lines = [
        "",
        "### The weights, by comparison",
        "",
        f"`{HARMONIC}` on the {len(four_q)} four-quadrant sets with other settings (`scripts/regenerate_fits.py`):",
        "",
        "| settings | sets meeting the bar | worst bollard thrust [%] | worst bollard torque [%] | worst rms C_T 0-50 "
        "| worst rms C_T circle |",
        "|---|---|---|---|---|---|",
    ]
    for label, results in runs.items():
        fq = [r.metrics.four_quadrant for r in results]
        met = sum(r.success and all(v.passed for v in four_quadrant_quality(r).values()) for r in results)
        thrust = max(max(abs(f.bollard_ahead_thrust_pct), abs(f.bollard_astern_thrust_pct)) for f in fq)
        torque = max(max(abs(f.bollard_ahead_torque_pct), abs(f.bollard_astern_torque_pct)) for f in fq)
        primary, circle = max(f.primary.rms_ct for f in fq), max(f.full_circle.rms_ct for f in fq)
        lines.append(
            f"| {label} | {met} of {len(results)} | {thrust:.1f} | {torque:.1f} | {primary:.4f} | {circle:.4f} |"
        )
    lines += [
        "",
        "The efficiency-shape terms pull against the bollard torque ahead (their weight was the L-model's 1.25 at "
        "first), and light anchors leave the bollard points to the whole-circle residual; without the constraints "
        "(monotone thrust, thrust zero first) the in-sample errors are smaller, which is the price of a model that "
        "can be inverted and optimised.",
    ]
    misses = [
        s
        for s, r in zip(four_q, runs["defaults"], strict=True)
        if not all(v.passed for v in four_quadrant_quality(r).values())
    ]
    for source in misses:
        i = four_q.index(source)
        free = runs["defaults without constraints"][i].metrics.four_quadrant.full_circle.rms_ct
        k6 = jp.fit(jp.resolve(source), model="harmonic-6", on_failure="return", accept_poor=True)
        verdict = "meets" if all(v.passed for v in four_quadrant_quality(k6).values()) else "misses"
        own = runs["defaults"][i].metrics.four_quadrant.full_circle.rms_ct
        lines.append(
            f"{source} misses with the defaults (full-circle rms C_T {own:.4f}): without the constraints it reaches "
            f"{free:.4f}, and `harmonic-6` with the same weights {k6.metrics.four_quadrant.full_circle.rms_ct:.4f} "
            f"({verdict} the bar)."
        )
    return "\n".join(lines) + "\n\n"


def order_section() -> str:
    """The harmonic model's order by evidence, from fits/harmonic_order.json (scripts/harmonic_order.py)."""
    path = FITS / "harmonic_order.json"
    if not path.exists():
        return ""
    doc = json.loads(path.read_text())
    lines = [
        "## Order of the harmonic model, by evidence",
        "",
        "From `scripts/harmonic_order.py` (stored in `harmonic_order.json`): every bundled set fitted at each",
        "order K with the defaults, and again with each quadrant left out in turn (its residual and anchor",
        "weights 0); the held-out error is the rms error in the quadrant left out, averaged over sets and",
        "quadrants. Parameters: 4K + 2.",
        "",
    ]
    from harmonic_order import table  # the same table as the script that measured it

    lines.append(table(doc["rows"]))
    lines += ["", order_choice(doc["rows"]), ""]
    return "\n".join(lines)


def order_choice(rows: list[dict]) -> str:
    """Why the default order is what it is, read off the evidence (the numbers come from `rows`)."""
    by = {r["order"]: r for r in rows}
    k = int(HARMONIC.split("-")[1])
    if k not in by:
        return f"The default is `{HARMONIC}`; its order has not been measured here yet."
    d = by[k]
    lower = [by[i] for i in sorted(by) if i < k]
    higher = [by[i] for i in sorted(by) if i > k]
    best = min(rows, key=lambda r: r["held_out_rms_ct"])
    text = (
        f"The default is `{HARMONIC}`: the lowest order whose fits with all four quadrants come within the "
        f"bar's 2 % at bollard (worst {d['bollard_max_abs_pct']:.1f} %) with a full-circle rms C_T of "
        f"{d['full_circle_rms_ct']:.3f} and 0-50 deg rms C_T {d['primary_rms_ct']:.4f}"
    )
    if lower:
        worst = [r["bollard_max_abs_pct"] for r in lower]
        circle = min(r["full_circle_rms_ct"] for r in lower)
        text += (
            f"; K = {lower[0]['order']}..{lower[-1]['order']} leave worst bollard errors of "
            f"{min(worst):.0f}-{max(worst):.0f} % and a full-circle rms C_T of at least {circle:.3f}"
        )
    text += "."
    if higher:
        top = higher[-1]
        text += (
            f" Higher orders fit a little better in sample (K = {top['order']}: full-circle rms C_T "
            f"{top['full_circle_rms_ct']:.3f}, worst bollard {top['bollard_max_abs_pct']:.1f} %) with "
            f"{top['parameters']} parameters against {d['parameters']}."
        )
        shaky = [r for r in higher if r["converged"] < d["converged"]]
        if shaky:
            counts = ", ".join(f"K = {r['order']} on {r['converged']}" for r in shaky)
            text += (
                f" But they converge less reliably: {counts} of the {d['converged']} sets that "
                f"K = {k} fits (their rows include the fits that did not converge)."
            )
    text += (
        f" The held-out error (the rms error in a quadrant left out of the fit) is smallest at K = "
        f"{best['order']} ({best['held_out_rms_ct']:.3f}) and {d['held_out_rms_ct']:.3f} at K = {k}: every "
        "order extrapolates poorly into a quadrant it has not seen, so the harmonic model is a model of data "
        "that cover the circle; for data of the first quadrant only, the L-model (or a low order) is the "
        "safer choice."
    )
    missing = [i for i in range(1, 9) if i not in by]
    if missing:
        text += f" Not run: K = {', '.join(str(i) for i in missing)}."
    return text


def _pct(value: float) -> str:
    return "-" if value != value else f"{value:+.1f}"


def four_quadrant_section(l_rows, harmonic) -> str:
    """The L fits (paper defaults) and the harmonic fits (whole circle) side by side, against the four-quadrant bar."""
    lines = [
        "",
        "## Four quadrants and bollard",
        "",
        "Both models measured over the whole circle against the data (0.25 deg grid): the L-model with the paper's",
        f"defaults (0-50 deg window) and the harmonic lift/drag model `{HARMONIC}` with its defaults (full circle,",
        f"0-50 deg at weight {_H.default_windows[1][2]:g}, bollard ahead and astern as anchors at weight "
        f"{_H.default_anchors[0][1]:g}, efficiency-shape terms at {_H.default_efficiency_weight:g}). Bollard errors "
        "are (model - data) /",
        "data in percent (> 0: too large a magnitude). The four-quadrant bar: bollard within +-2 %, 0-50 deg rms C_T",
        "<= 0.025 and C_Q <= 0.006, full circle rms C_T <= 0.08 and C_Q <= 0.03, the L bar's open-water limits, and",
        "the constraints. A value outside its limit is **bold**; first-quadrant sources cannot be judged in the",
        "other quadrants (-).",
        "",
        "| source | model | bollard T ahead | Q ahead | T astern | Q astern | rms C_T 0-50 | rms C_Q 0-50 |"
        " rms C_T circle | rms C_Q circle | bar |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    passed = {"L": 0, HARMONIC: 0}
    for (source, l_fit, _), h_fit in zip(l_rows, harmonic, strict=True):
        for label, r in (("L", l_fit), (HARMONIC, h_fit)):
            q = four_quadrant_quality(r)

            def cell(key, fmt, q=q):
                v = q[key].value
                text = "-" if v != v else format(v, fmt)
                return text if q[key].passed or v != v else f"**{text}**"

            ok = r.success and all(item.passed for item in q.values())
            passed[label] += ok
            lines.append(
                f"| {source} | {label} | {cell('bollard_ahead_thrust_pct', '+.1f')} | "
                f"{cell('bollard_ahead_torque_pct', '+.1f')} | {cell('bollard_astern_thrust_pct', '+.1f')} | "
                f"{cell('bollard_astern_torque_pct', '+.1f')} | {cell('primary_rms_ct', '.4f')} | "
                f"{cell('primary_rms_cq', '.5f')} | {cell('full_circle_rms_ct', '.4f')} | "
                f"{cell('full_circle_rms_cq', '.4f')} | {'yes' if ok else 'no'} |"
            )
    lines += [
        "",
        f"{passed[HARMONIC]} of {len(harmonic)} harmonic fits and {passed['L']} of {len(l_rows)} L fits meet the whole",
        "four-quadrant bar.",
        "",
    ]
    lines += [
        "How much of the full-circle error is the data's own non-monotonicity: the Wageningen series are not",
        "monotone in n (their g(beta) < 0 on part of the circle, mostly near beta = -95 deg), which a monotone",
        "model cannot follow. The harmonic fits' full-circle rms C_T over all angles, over the angles where the",
        "data are monotone, and the share of the squared error that lies where they are not:",
        "",
        "| source | data non-monotone [% of circle] | rms C_T circle | rms C_T where data monotone |"
        " share of squared error |",
        "|---|---|---|---|---|",
    ]
    beta = np.linspace(0.0, 2 * np.pi, 1440, endpoint=False)
    for source, r in zip(SOURCES, harmonic, strict=True):
        src = jp.resolve(source)
        if not src.is_model or r.model is None:
            continue
        g = np.asarray(monotonicity_criterion(src.obj, beta, 0))
        e = np.asarray(r.model.coefficients(beta)[0]) - np.asarray(src.obj.coefficients(beta)[0])
        bad = g < 0
        lines.append(
            f"| {source} | {100 * bad.mean():.0f} | {np.sqrt(np.mean(e**2)):.4f} | "
            f"{np.sqrt(np.mean(e[~bad] ** 2)):.4f} | {100 * np.sum(e[bad] ** 2) / np.sum(e**2):.0f} % |"
        )
    lines.append("")
    for source, r in zip(SOURCES, harmonic, strict=True):
        misses = [k for k, v in four_quadrant_quality(r).items() if not v.passed]
        if misses:
            lines.append(f"- {source} ({HARMONIC}) misses: {', '.join(misses)}.")
    lines.append("")
    return "\n".join(lines)


def readme(rows, unconstrained=None) -> str:
    lines = [
        "# Fitted L-models: an atlas over the Wageningen B-series",
        "",
        "L-model fits (Häusler et al. 2013) with default settings (`jaxprop.FitConfig()`: beta window 0-50 deg,",
        "efficiency-shape weight 1.25, monotone thrust, passivity, thrust zero before torque zero) to every bundled",
        "four-quadrant set, and to the Ka 4-70 propeller in nozzle 19A at P/D 1.4 (open-water polynomial, first",
        "quadrant only: the nearest data here to the paper's ducted thruster). B4-100 P/D 1.0 is fitted with its",
        "flagged `B_T[29]` set to 0 (source `b4-100-pd1.0:corrected`). Regenerate with",
        "`.venv/bin/python scripts/regenerate_fits.py` (deterministic).",
        "Configs in `configs/`, results (parameters, metrics, constraint margins, versions) in `results/`.",
        "",
        "The L-models of the whole B-series design space (Z = 2..7, 10 area ratios, 19 pitch ratios: 1140 batch fits",
        "to the open-water polynomial, `scripts/bseries_atlas.py`) are stored in `data/atlas/bseries_lmodel.json`",
        "rather than here, because `jaxprop.bseries_lmodel` reads them at run time and the package ships `data/`;",
        "their quality is in `docs/bseries.md`.",
        "",
        "## Parameters",
        "",
        "| source | c_Lmax | c_Dmin | c_Dmax | o_L [deg] | o_D [deg] | phi [deg] | cond |",
        "|---|---|---|---|---|---|---|---|",
        f"| **paper** (Ka 4-70, nozzle 37, P/D 1.4) | {PAPER['cl_max']:.4f} | {PAPER['cd_min']:.4f} | "
        f"{PAPER['cd_max']:.4f} | {PAPER['o_l_deg']:.4f} | {PAPER['o_d_deg']:.4f} | 24.0194 | - |",
    ]
    for source, r, _ in rows:
        p = r.params
        lines.append(
            f"| {source} | {p['cl_max']:.4f} | {p['cd_min']:.4f} | {p['cd_max']:.4f} | "
            f"{math.degrees(p['o_l']):.4f} | {math.degrees(p['o_d']):.4f} | {math.degrees(p['pitch_angle']):.4f} | "
            f"{r.metrics.condition_number:.0f} |"
        )
    lines += [
        "",
        "## Quality against the data",
        "",
        "Differences model - data of the open-water characteristics, rms errors over 0-50 deg (from the curves),",
        "and the constraints. Limits: |d eta_peak| <= 0.03, |d J(peak)| <= 0.05, |d J(K_T=0)| <= 0.03,",
        "|d J(K_Q=0)| <= 0.09, rms C_T <= 0.05, rms C_Q <= 0.008. A value outside its limit is marked **bold**.",
        "",
        "| source | d eta_peak | d J(peak) | d J(K_T=0) | d J(K_Q=0) | rms C_T | rms C_Q | monotone margin | c_Dmin |"
        " zero order [deg] | all |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for source, r, q in rows:

        def cell(key, fmt="+.4f", q=q):
            text = format(q[key].value, fmt)
            return text if q[key].passed else f"**{text}**"

        passed = all(v.passed for v in q.values()) and r.success
        lines.append(
            f"| {source} | {cell('eta_peak')} | {cell('j_peak')} | {cell('j_zero_thrust')} | {cell('j_zero_torque')} | "
            f"{cell('rms_ct', '.4f')} | {cell('rms_cq', '.5f')} | {cell('monotone_thrust', '.3g')} | "
            f"{cell('passive', '.4f')} | {cell('thrust_zero_first', '.2f')} | {'yes' if passed else 'no'} |"
        )
    n_pass = sum(all(v.passed for v in q.values()) and r.success for _, r, q in rows)
    lines += [
        "",
        f"{n_pass} of {len(rows)} fits meet the whole bar. Every fit satisfies every constraint (checked after the",
        "solve on a 0.025 deg grid with Newton refinement of the monotonicity minimum).",
        "",
    ]
    for source, (free, q) in (unconstrained or {}).items():
        c = free.metrics.constraints
        misses = [k for k, v in q.items() if not v.passed]
        lines += [
            f"**{source}** misses the bar with the constraints on. The same fit without them (plain weighted least",
            f"squares with the efficiency terms) gives d J(K_Q=0) = {q['j_zero_torque'].value:+.4f}, rms C_T = "
            f"{q['rms_ct'].value:.4f}, rms C_Q = {q['rms_cq'].value:.5f}, d eta_peak = "
            f"{q['eta_peak'].value:+.4f}, but its thrust is not monotone in n (min g = "
            f"{c.monotone_thrust:.4f} at beta = {c.worst_beta_deg:.1f} deg); it fails: {', '.join(misses)}.",
            "With monotone thrust enforced the five parameters cannot follow this low-pitch propeller's torque",
            "curve as closely: the monotonicity constraint is active at its optimum. Sweeps of the efficiency and",
            "torque weights found no setting that brings rms C_Q under 0.0085 with the efficiency terms and the",
            "constraints on.",
            "",
        ]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
