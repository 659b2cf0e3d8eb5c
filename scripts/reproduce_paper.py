"""Draw the seed paper's Figs. 2-6 for the bundled default propeller (Wageningen B4-70, P/D 1.4: the O-model), its
Healey approximation (H), the L-model fitted to it (fits/results/b4-70-pd1.4.json) and the paper's published
L-model, plus the plot of that fit, into docs/figures/ (shown in the README).

    .venv/bin/python scripts/reproduce_paper.py [OUT_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import jaxprop as jp  # noqa: E402
from jaxprop import fitting, plots  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "docs" / "figures"
    name = "b4-70-pd1.4"
    data_model = jp.data.load(name)
    stored = ROOT / "fits" / "results" / f"{name}.json"
    fit_model = jp.load_fit(stored) if stored.exists() else jp.fit(jp.resolve(name)).model
    phi = float(fit_model.pitch_angle)
    for path in plots.paper_figures(data_model, phi, out, fit_model):
        print("wrote", path)
    result = jp.fit(jp.resolve(name))
    data, _ = fitting.fit_data(jp.resolve(name))
    print("wrote", plots.fit_figure(result, data, out / "fit.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
