"""The quality of the B-series atlas (data/atlas/bseries_lmodel.json, from scripts/bseries_atlas.py), written to
docs/bseries.md: the share of grid propellers meeting the L quality bar and where the others fail, the surface
degree by held-out error, the interpolant against direct fits at designs between the grid points, and against the
L fits to the bundled four-quadrant sets where they overlap.

    .venv/bin/python scripts/bseries_report.py [--held-out 8]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from jaxprop.cli import configure_jax

configure_jax()

import numpy as np  # noqa: E402

import jaxprop as jp  # noqa: E402
from jaxprop import bseries  # noqa: E402
from jaxprop.data import atomic_write_text  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NAMES = ("cl_max", "cd_min", "cd_max", "o_l", "o_d")
KEYS = ("eta_peak", "j_peak", "j_zero_thrust", "j_zero_torque")
LIMITS = {"eta_peak": 0.03, "j_peak": 0.05, "j_zero_thrust": 0.03, "j_zero_torque": 0.09}


def facts_difference(model, polynomial) -> dict[str, float]:
    a, b = jp.open_water_facts(model), polynomial.facts()
    return {k: float(getattr(a, k) - getattr(b, k)) for k in KEYS}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--held-out", type=int, default=8, help="designs between grid points fitted directly")
    args = parser.parse_args()
    doc = json.loads((ROOT / "data" / "atlas" / "bseries_lmodel.json").read_text())
    atlas = bseries.bseries_atlas()
    z, ae, pd = atlas.blades, atlas.area_ratio, atlas.pitch_ratio
    lines = ["# The B-series atlas: L-models over the Wageningen B-series design space", ""]
    lines += [
        "`data/atlas/bseries_lmodel.json` (from `scripts/bseries_atlas.py`) holds L-model fits with the seed paper's "
        f"defaults to the B-series open-water polynomial on a grid of Z = {int(z[0])}..{int(z[-1])}, {ae.size} area "
        f"ratios {ae[0]:.2f}-{ae[-1]:.2f} and {pd.size} pitch ratios {pd[0]:.2f}-{pd[-1]:.2f}: {atlas.converged.size} "
        f"propellers, fitted in batches of one Z ({doc['wall_time_s']:.0f} s in all on {doc['devices']} device(s) of "
        "the reference machine, shared with other work). `jaxprop.bseries_lmodel(Z, A_E/A_0, P/D)` interpolates it; "
        "`jaxprop bseries B4-70 --pitch-ratio 0.9` prints one model and its numbers against the polynomial. This "
        "file is written by `scripts/bseries_report.py`.",
        "",
        "## Grid propellers against the L quality bar",
        "",
        f"{int(atlas.converged.sum())} of {atlas.converged.size} fits converged; {int(atlas.meets_bar.sum())} "
        f"({100 * atlas.meets_bar.mean():.0f} %) meet the whole L bar (fits/README.md). By blade number:",
        "",
        "| Z | meet the bar | most frequent misses |",
        "|---|---|---|",
    ]
    misses = doc["misses"]
    for i, blades in enumerate(z):
        share = atlas.meets_bar[i].mean()
        counts = {k: sum(1 for m in v if m[0] == int(blades)) for k, v in misses.items()}
        top = ", ".join(f"{k} ({n})" for k, n in sorted(counts.items(), key=lambda kv: -kv[1])[:3] if n)
        lines.append(f"| {int(blades)} | {100 * share:.0f} % | {top or '-'} |")
    # Where the misses lie: share of failing propellers by pitch ratio and by area ratio.
    fail = ~atlas.meets_bar
    lines += ["", "Where they lie (share of the grid propellers missing the bar):", ""]
    lines.append("| P/D | " + " | ".join(f"{p:.2f}" for p in pd[::3]) + " |")
    lines.append("|---|" + "---|" * len(pd[::3]))
    lines.append(
        "| missing | " + " | ".join(f"{100 * fail[:, :, k].mean():.0f} %" for k in range(0, pd.size, 3)) + " |"
    )
    lines.append("")
    lines.append("| A_E/A_0 | " + " | ".join(f"{a:.2f}" for a in ae) + " |")
    lines.append("|---|" + "---|" * ae.size)
    lines.append("| missing | " + " | ".join(f"{100 * fail[:, j, :].mean():.0f} %" for j in range(ae.size)) + " |")
    # Surface degree by held-out error: every other P/D node left out, the surface fitted to the rest.
    lines += [
        "",
        "## The interpolant: polynomial surfaces, degree by held-out error",
        "",
        "Each L parameter is a polynomial of total degree d in (Z, A_E/A_0, P/D). Fitted with every other "
        "pitch ratio left out and evaluated there (max error over the held-out nodes):",
        "",
        "| degree | terms | c_Lmax | c_Dmin | c_Dmax | o_L [deg] | o_D [deg] |",
        "|---|---|---|---|---|---|---|",
    ]
    keep = np.zeros(pd.size, dtype=bool)
    keep[::2] = True
    for degree in (3, 4, 5, 6, 7):
        coef = bseries.fit_surfaces(z, ae, pd[keep], atlas.params[:, :, keep], atlas.converged[:, :, keep], degree)
        zz, aa, pp = np.meshgrid(z, ae, pd[~keep], indexing="ij")
        ok = atlas.converged[:, :, ~keep]
        pred = bseries._basis(zz[ok], aa[ok], pp[ok], degree, np) @ coef
        err = np.max(np.abs(pred - atlas.params[:, :, ~keep][ok]), axis=0)
        cells = [
            f"{err[0]:.4f}",
            f"{err[1]:.4f}",
            f"{err[2]:.4f}",
            f"{np.degrees(err[3]):.2f}",
            f"{np.degrees(err[4]):.2f}",
        ]
        lines.append(
            f"| {degree}{' (default)' if degree == bseries.DEGREE else ''} | {coef.shape[0]} | "
            + " | ".join(cells)
            + " |"
        )
    lines += [
        "",
        "Max error of the default surfaces at the grid nodes: "
        + ", ".join(
            f"{k} {v:.4f}" if not k.startswith("o_") else f"{k} {np.degrees(v):.2f} deg"
            for k, v in atlas.surface_error.items()
        )
        + ".",
    ]
    # Held-out designs: interpolated model vs a direct fit, both against the polynomial.
    rng = np.random.default_rng(0)
    designs = [
        (int(rng.integers(3, 7)), float(rng.uniform(0.4, 1.0)), float(rng.uniform(0.55, 1.35)))
        for _ in range(args.held_out)
    ]
    sources = [jp.resolve(f"bseries-{d[0]}-{d[1]:.4f}-pd{d[2]:.4f}") for d in designs]
    fits = jp.fit_batch(sources, accept_poor=True)
    lines += [
        "",
        "## Between the grid points: the interpolant against direct fits",
        "",
        f"{len(designs)} random designs off the grid, each fitted directly; the open-water numbers of the "
        "interpolated model and of the direct fit, minus the polynomial's (the L bar's limits: |d eta_peak| "
        "<= 0.03, |d J(peak)| <= 0.05, |d J(K_T = 0)| <= 0.03, |d J(K_Q = 0)| <= 0.09):",
        "",
        "| Z | A_E/A_0 | P/D | interpolated: d eta_peak, d J(peak), d J(K_T=0), d J(K_Q=0) | direct fit: the same |",
        "|---|---|---|---|---|",
    ]
    worst = 0.0
    for (blades, area, pitch), r in zip(designs, fits, strict=True):
        poly = jp.BSeriesPolynomial(pitch, area, blades)
        mine = facts_difference(bseries.bseries_lmodel(blades, area, pitch), poly)
        theirs = facts_difference(r.model, poly)
        worst = max(worst, max(abs(mine[k]) / LIMITS[k] for k in KEYS))
        lines.append(
            f"| {blades} | {area:.3f} | {pitch:.3f} | "
            + ", ".join(f"{mine[k]:+.4f}" for k in KEYS)
            + " | "
            + ", ".join(f"{theirs[k]:+.4f}" for k in KEYS)
            + " |"
        )
    lines += ["", f"Worst interpolated difference as a fraction of its limit: {worst:.2f}."]
    # The bundled four-quadrant sets: the atlas model against the L fit to the four-quadrant data.
    lines += [
        "",
        "## Against the L fits to the four-quadrant data",
        "",
        "Where the atlas's polynomial and a bundled Wageningen four-quadrant set describe the same propeller, "
        "the atlas model's open-water numbers minus those of the L fit to the four-quadrant series "
        "(fits/results/; the two data sources are different tests and analyses of the same series):",
        "",
        "| set | d eta_peak | d J(peak) | d J(K_T=0) | d J(K_Q=0) |",
        "|---|---|---|---|---|",
    ]
    for entry in jp.data.catalogue():
        if entry.kind != "fourier" or entry.corrected or entry.blades is None:
            continue
        stored = ROOT / "fits" / "results" / f"{entry.name}.json"
        if not stored.exists():
            continue
        diff = facts_difference(
            bseries.bseries_lmodel(entry.blades, entry.area_ratio, entry.pitch_ratio), jp.load_fit(stored)
        )
        lines.append(f"| {entry.name} | " + " | ".join(f"{diff[k]:+.4f}" for k in KEYS) + " |")
    atomic_write_text(ROOT / "docs" / "bseries.md", "\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
