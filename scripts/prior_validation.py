"""Leave-one-set-out validation of the Wageningen prior on all 13 bundled sets: writes docs/prior-validation.md and
docs/prior-validation.json (every number in them comes from this run).

    .venv/bin/python scripts/prior_validation.py [--sets NAME ...]

Methods and metrics: `jaxprop.fitting.leave_one_out_case` (jaxprop/fitting/_validation.py). Takes a few minutes
on two cores.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jaxprop import fitting as pv  # noqa: E402
from jaxprop.data import atomic_write_text  # noqa: E402
from jaxprop.fitting import wageningen_set_names as set_names  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("L", "nearest", "prior", "posterior", "prior (no design)", "posterior (no design)")


def _row(case, label):
    m = case.methods.get(label)
    if m is None:
        return f"| {case.name} | {label} | - | - | - | - | - | - | - | - | - | - |"
    band = "-" if np.isnan(m.band1_t) else f"{m.band1_t:.0%} / {m.band2_t:.0%}"
    band_q = "-" if np.isnan(m.band1_q) else f"{m.band1_q:.0%} / {m.band2_q:.0%}"
    quads = " / ".join(f"{x:.3f}" for x in m.rms_ct)
    return (
        f"| {case.name} | {label} | {quads} | {m.full_ct:.3f} | {m.full_cq:.4f} | {m.ahead_t:+.1f} | "
        f"{m.ahead_q:+.1f} | {m.astern_t:+.1f} | {m.astern_q:+.1f} | {band} | {band_q} |"
    )


def _summary(cases):
    # Converged fits only: a fit that did not converge is listed below the table, never counted.
    t = pv.STUDY_TARGETS
    post = [c.methods["posterior"] for c in cases if "posterior" not in c.failed]
    withheld = [c.methods["posterior (no design)"] for c in cases if "posterior (no design)" not in c.failed]
    n, n_withheld = len(post), len(withheld)
    b1 = np.mean([m.band1_t for m in post] + [m.band1_q for m in post])
    b2 = np.mean([m.band2_t for m in post] + [m.band2_q for m in post])
    rows = [
        (
            "full-circle rms C_T <= 0.08 and C_Q <= 0.02",
            ">= 11",
            sum(m.full_ct <= t["rms_ct"] and m.full_cq <= t["rms_cq"] for m in post),
        ),
        (
            "bollard thrust and torque ahead within 2 %",
            f"{len(cases)}",
            sum(max(abs(m.ahead_t), abs(m.ahead_q)) <= t["bollard_ahead_pct"] for m in post),
        ),
        (
            "bollard thrust and torque astern within 10 %",
            ">= 10",
            sum(max(abs(m.astern_t), abs(m.astern_q)) <= t["bollard_astern_pct"] for m in post),
        ),
        (
            "design withheld: astern within 15 %",
            ">= 9",
            sum(max(abs(m.astern_t), abs(m.astern_q)) <= t["astern_no_design_pct"] for m in withheld),
        ),
    ]
    counts = [n, n, n, n_withheld]
    out = ["| target (posterior, design given unless said) | needed | converged sets meeting it |", "|---|---|---|"]
    out += [
        f"| {label} | {need} of {len(cases)} | {got} of {k} |"
        for (label, need, got), k in zip(rows, counts, strict=True)
    ]
    out.append(f"| 1-sigma band holds the series (mean over sets, C_T and C_Q) | 55-80 % | {b1:.0%} |")
    out.append(f"| 2-sigma band holds the series (mean over sets, C_T and C_Q) | 85-99 % | {b2:.0%} |")
    unconverged = [f"{c.name} ({', '.join(c.failed)})" for c in cases if c.failed]
    out += ["", f"Fits that did not converge (not counted above): {', '.join(unconverged) if unconverged else 'none'}."]
    return out, {"rows": [[a, b, int(c)] for a, b, c in rows], "band1": float(b1), "band2": float(b2)}


BEGIN, END = "<!-- prior:begin -->", "<!-- prior:end -->"


def write_fits_readme(summary: list[str]) -> None:
    """The targets table in fits/README.md too, between markers (a section added at the end the first time)."""
    path = ROOT / "fits" / "README.md"
    text = path.read_text()
    block = "\n".join([BEGIN, *summary, END])
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        text = head + block + rest.split(END, 1)[1]
    else:
        text = (
            text.rstrip() + "\n\n## Four quadrants from first-quadrant data: the Wageningen prior\n\n"
            "Leave-one-set-out over the 13 sets (each set's open-water table and design, the prior from the "
            "other 12);\nevery set, method and miss with its measured cause: ../docs/prior-validation.md.\n\n"
            + block
            + "\n"
        )
    atomic_write_text(path, text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--sets", nargs="*", default=None, help="held-out sets (default: all 13)")
    args = parser.parse_args()
    names = args.sets or list(set_names())
    start = time.perf_counter()
    cases = []
    for name in names:
        cases.append(pv.leave_one_out_case(name))
        print(f"{name}: done ({time.perf_counter() - start:.0f} s)", flush=True)
    summary, summary_json = _summary(cases)
    lines = [
        "# The Wageningen prior, leave-one-set-out",
        "",
        "Written by `scripts/prior_validation.py` (do not edit by hand). For each of the bundled sets: its",
        "first-quadrant data only (an open-water table from J = 0 to zero thrust, 21 rows) and its design (Z, A_E/A_0,",
        "P/D); the prior built from the other 12 sets alone (`jaxprop.fitting.wageningen_prior(exclude=name)`). Every",
        "method is measured against the held-out set's own four-quadrant series on a 0.5 deg grid: rms C_T per",
        "quadrant (ahead / crash back / back / crash ahead) and over the full circle, rms C_Q over the circle,",
        "bollard thrust and torque ahead (beta = 0) and astern (beta = 180 deg) in % of the series, and the share of",
        "the circle where the series lies inside the 1- and 2-sigma bands (C_T, then C_Q).",
        "",
        "Methods: **L** today's L fit to the table; **nearest** the other set that, scaled to the table by least",
        "squares (one factor on C_T, one on C_Q), fits it best; **prior** the prior mean with its bands;",
        "**posterior** `jaxprop.fitting.fit_with_prior` (harmonic-4, the table plus the prior, Laplace bands);",
        "**(no design)** the same with the design withheld (the prior weighted by the evidence of the table).",
        "",
        "## Targets",
        "",
        *summary,
        "",
        "## Misses, set by set",
        "",
    ]
    for case in cases:
        misses = pv.target_misses(case)
        text = "; ".join(misses) + ". Causes (measured): " + "; ".join(pv.miss_causes(case)) if misses else "none"
        lines.append(
            f"- **{case.name}** (Z {case.design[0]:g}, A_E/A_0 {case.design[1]:g}, P/D {case.design[2]:g};"
            f" nearest {case.nearest}): {text}"
        )
    lines += [
        "",
        "## All methods",
        "",
        "| set | method | rms C_T Q1 / Q2 / Q3 / Q4 | rms C_T circle | rms C_Q circle | T ahead % | Q ahead % | "
        "T astern % | Q astern % | C_T in 1 / 2 sigma | C_Q in 1 / 2 sigma |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for case in cases:
        lines += [_row(case, label) for label in METHODS]
    notes = [f"- {c.name}: {n}" for c in cases for n in c.notes]
    if notes:
        lines += ["", "## Fit notes", "", *notes]
    lines += ["", f"Run time {time.perf_counter() - start:.0f} s.", ""]
    atomic_write_text(ROOT / "docs" / "prior-validation.md", "\n".join(lines))
    doc = {
        "targets": {k: list(v) if isinstance(v, tuple) else v for k, v in pv.STUDY_TARGETS.items()},
        "summary": summary_json,
        "cases": [c.to_json() for c in cases],
    }
    atomic_write_text(ROOT / "docs" / "prior-validation.json", json.dumps(doc, indent=1) + "\n")
    write_fits_readme(summary)
    print("\n".join(summary))
    print("wrote docs/prior-validation.md, docs/prior-validation.json, the prior section of fits/README.md")


if __name__ == "__main__":
    main()
