"""The L-model over the Wageningen B-series design space: batch fits to the B-series open-water polynomial on a
grid of blade numbers Z, area ratios A_E/A_0 and pitch ratios P/D, with the paper's defaults (0-50 deg window,
efficiency shape, constraints), each against the L quality bar.

    .venv/bin/python scripts/bseries_atlas.py [--area-ratios 10] [--pitch-ratios 19] [--devices all]

Writes `data/atlas/bseries_lmodel.json` (the atlas `jaxprop.models.bseries_lmodel` interpolates: bundled with the
package) and prints the share of propellers meeting the bar. The grid covers the polynomial's stated domain, a rectangle
(Z = 2..7, A_E/A_0 0.30-1.05, P/D 0.5-1.4); the tested B-series models cover only part of it for each Z.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from jaxprop.cli import configure_jax

configure_jax()

import numpy as np  # noqa: E402

import jaxprop as jp  # noqa: E402
from jaxprop.analysis import device_mesh  # noqa: E402
from jaxprop.data import atomic_write_text, dumps_strict  # noqa: E402
from jaxprop.fitting import FitConfig, quality  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "data" / "atlas" / "bseries_lmodel.json"
NAMES = ("cl_max", "cd_min", "cd_max", "o_l", "o_d")


def source(z: int, ae: float, pd: float) -> str:
    return f"bseries-{z}-{ae:.4f}-pd{pd:.4f}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--area-ratios", type=int, default=10)
    parser.add_argument("--pitch-ratios", type=int, default=19)
    parser.add_argument("--devices", default="all", help="the device mesh: all or local")
    parser.add_argument("--out", default=str(OUT))
    args = parser.parse_args()
    blades = np.arange(2, 8)
    area = np.linspace(0.30, 1.05, args.area_ratios)
    pitch = np.linspace(0.5, 1.4, args.pitch_ratios)
    mesh = device_mesh(args.devices)
    shape = (blades.size, area.size, pitch.size)
    params = np.full((*shape, len(NAMES)), np.nan)
    ok = np.zeros(shape, dtype=bool)
    bar = np.zeros(shape, dtype=bool)
    misses: dict[str, list] = {}
    metrics = {
        k: np.full(shape, np.nan) for k in ("rms_ct", "rms_cq", "eta_peak", "j_peak", "j_zero_thrust", "j_zero_torque")
    }
    start = time.perf_counter()
    for i, z in enumerate(blades):
        # One Z per batch: the same shapes every time (one compilation), results written as they come.
        sources = [jp.resolve(source(int(z), ae, pd)) for ae in area for pd in pitch]
        t0 = time.perf_counter()
        results = jp.fit_batch(sources, FitConfig(), accept_poor=True, mesh=mesh)
        for k, r in enumerate(results):
            j, m = divmod(k, pitch.size)
            ok[i, j, m] = r.success
            if r.success:
                params[i, j, m] = [r.params[name] for name in NAMES]
            q = quality(r)
            bar[i, j, m] = r.success and all(item.passed for item in q.values())
            for key in metrics:
                metrics[key][i, j, m] = q[key].value
            for key, item in q.items():
                if not item.passed:
                    misses.setdefault(key, []).append([int(z), float(area[j]), float(pitch[m])])
        print(
            f"Z = {z}: {sum(r.success for r in results)} of {len(results)} converged, "
            f"{int(bar[i].sum())} meet the bar ({time.perf_counter() - t0:.0f} s)",
            file=sys.stderr,
        )
        doc = {
            "what": "L-model fits to the Wageningen B-series open-water polynomial (paper defaults: 0-50 deg, "
            "efficiency shape, constraints), made by scripts/bseries_atlas.py",
            "source": "Oosterveld & van Oossanen (1975) regression polynomials, data/openwater/wageningen-b-1975.json",
            "axes": {"blades": blades.tolist(), "area_ratio": area.tolist(), "pitch_ratio": pitch.tolist()},
            "parameters": list(NAMES),
            "units": "cl_max, cd_min, cd_max dimensionless; o_l, o_d in radians; the pitch angle follows from P/D "
            "(docs/derivations.md, eq. 6)",
            "params": params.tolist(),
            "converged": ok.tolist(),
            "meets_bar": bar.tolist(),
            "metrics": {k: v.tolist() for k, v in metrics.items()},
            "misses": misses,
            "fitted_blades": blades[: i + 1].tolist(),
            "devices": int(mesh.size),
            "wall_time_s": time.perf_counter() - start,
        }
        atomic_write_text(Path(args.out), dumps_strict(doc) + "\n")
    total = ok.size
    print(
        f"{int(ok.sum())} of {total} fits converged, {int(bar.sum())} ({100 * bar.mean():.0f} %) meet the L bar; "
        f"wrote {args.out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
