"""Choose the harmonic model's order by evidence: for K = 1..8, fit every bundled four-quadrant set with the
model's default settings, and again with each quadrant left out in turn (its residual and anchor weights set to 0);
report the held-out error (leave-one-quadrant-out), the in-sample errors against the quality bar, parameter count,
identifiability (condition number) and fit time. Writes fits/harmonic_order.json and prints a Markdown table.

    .venv/bin/python scripts/harmonic_order.py [--orders 1,2,3,4,5,6,8] [--folds 4]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import jaxprop as jp  # noqa: E402
from jaxprop.data import atomic_write_text, dumps_strict  # noqa: E402
from jaxprop.fitting import FitConfig  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
QUADRANTS = ("ahead", "crash back", "back", "crash ahead")


def sources() -> list[str]:
    """The 13 sets, B4-100 P/D 1.0 in its corrected variant (as in the atlas)."""
    entries = jp.data.catalogue()
    corrected = {e.base for e in entries if e.corrected}
    return [e.name for e in entries if e.kind == "fourier" and (e.corrected or e.base not in corrected)]


def _worst_bollard(fq) -> float:
    values = (
        fq.bollard_ahead_thrust_pct,
        fq.bollard_ahead_torque_pct,
        fq.bollard_astern_thrust_pct,
        fq.bollard_astern_torque_pct,
    )
    return float(np.nanmax(np.abs(values)))


def table(rows: list[dict]) -> str:
    """The evidence as a Markdown table (also used by scripts/regenerate_fits.py for fits/README.md)."""
    lines = [
        "| K | parameters | converged | held-out rms C_T | held-out rms C_Q | full-circle rms C_T |"
        " full-circle rms C_Q | 0-50 deg rms C_T | worst bollard error [%] | cond (median) | batch fit time [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        formats = {
            "order": "d",
            "parameters": "d",
            "converged": "d",
            "held_out_rms_ct": ".4f",
            "held_out_rms_cq": ".4f",
            "full_circle_rms_ct": ".4f",
            "full_circle_rms_cq": ".4f",
            "primary_rms_ct": ".4f",
            "bollard_max_abs_pct": ".1f",
            "condition_number_median": ".3g",
            "fit_time_s": ".0f",
        }
        cells = [format(r[key], fmt) for key, fmt in formats.items()]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--orders", default="1,2,3,4,5,6,8")
    parser.add_argument("--folds", type=int, default=4, help="how many quadrants to leave out (1..4)")
    parser.add_argument("--out", default=str(ROOT / "fits" / "harmonic_order.json"))
    args = parser.parse_args(argv)
    names = sources()
    resolved = [jp.resolve(name) for name in names]
    # Rows of orders measured before (the same sources and folds) are kept: orders can be added run by run.
    rows = []
    previous = Path(args.out)
    if previous.exists():
        doc = json.loads(previous.read_text())
        if doc.get("sources") == names and doc.get("folds") == args.folds:
            rows = [r for r in doc["rows"] if str(r["order"]) not in args.orders.split(",")]
    for order in (int(k) for k in args.orders.split(",")):
        t = time.perf_counter()
        full = jp.fit_batch(resolved, FitConfig(model=f"harmonic-{order}"), accept_poor=True)
        elapsed = time.perf_counter() - t
        held = {"ct": [], "cq": []}
        for q in range(args.folds):
            weights = tuple(0.0 if k == q else 1.0 for k in range(4))
            fits = jp.fit_batch(
                resolved, FitConfig(model=f"harmonic-{order}", quadrant_weights=weights), accept_poor=True
            )
            for r in fits:
                if r.model is not None:
                    out = r.metrics.four_quadrant.quadrants[q]
                    held["ct"].append(out.rms_ct)
                    held["cq"].append(out.rms_cq)
        fq = [r.metrics.four_quadrant for r in full if r.model is not None]
        row = {
            "order": order,
            "parameters": 4 * order + 2,
            "fit_time_s": elapsed,
            "converged": sum(r.success for r in full),
            "held_out_rms_ct": float(np.mean(held["ct"])),
            "held_out_rms_cq": float(np.mean(held["cq"])),
            "full_circle_rms_ct": float(np.mean([f.full_circle.rms_ct for f in fq])),
            "full_circle_rms_cq": float(np.mean([f.full_circle.rms_cq for f in fq])),
            "primary_rms_ct": float(np.mean([f.primary.rms_ct for f in fq])),
            "bollard_max_abs_pct": float(np.nanmax([_worst_bollard(f) for f in fq])),
            "condition_number_median": float(np.median([r.metrics.condition_number for r in full])),
        }
        rows.append(row)
        rows.sort(key=lambda r: r["order"])
        print(row, file=sys.stderr, flush=True)
        atomic_write_text(args.out, dumps_strict({"sources": names, "folds": args.folds, "rows": rows}))
    print(table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
