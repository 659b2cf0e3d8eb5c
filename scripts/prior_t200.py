"""Bollard-only thruster: the Blue Robotics T200 at 16 V (thrust ahead and astern, no torque, no design), fitted
with the Wageningen prior (design withheld: weighted by the evidence of the two pulls) and, side by side, today's
`AsymmetricScaledModel` (`fit_bollard` on the nearest Wageningen set). Writes docs/prior-t200.md.

    .venv/bin/python scripts/prior_t200.py
"""

from __future__ import annotations

import math
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

import jaxprop as jp  # noqa: E402
from jaxprop import fitting  # noqa: E402
from jaxprop.models import monotonicity_criterion  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
ANGLES = {
    "bollard ahead": 0.0,
    "shaft stopped (90 deg)": 90.0,
    "crash back (135 deg)": 135.0,
    "bollard astern": 180.0,
    "crash ahead (300 deg)": 300.0,
}


def main() -> None:
    data = jp.data.read(jp.data.example_path("thruster_t200_bollard_16V.csv"))
    samples = data.samples()
    base = jp.fitting.wageningen_prior()
    prior = base.for_data(samples.beta, samples.c_t, np.zeros_like(samples.c_t), sigma=0.05)
    pd = float(prior.weights @ prior.designs[:, 2])
    phi = math.atan(pd / math.pi)
    pf = fitting.fit_with_prior(data, prior, pitch_angle=phi)
    ref_name = jp.nearest_reference()  # no geometry given: the series' central member
    ref = jp.resolve(ref_name).obj
    bf = jp.fit_bollard(ref, data.n, data.thrust, diameter=data.diameter, rho=data.rho)
    beta = np.deg2rad(np.asarray(list(ANGLES.values())))
    m_t, s_t, m_q, s_q = (np.asarray(v) for v in pf.posterior.bands(beta))
    a_t, a_q = (np.asarray(v) for v in bf.model.coefficients(beta))
    grid = np.linspace(-np.pi, np.pi, 720, endpoint=False)
    margin = float(np.min(np.asarray(monotonicity_criterion(pf.result.model, grid, 0))))
    lines = [
        "# A bollard-only thruster with the Wageningen prior: the T200 at 16 V",
        "",
        "Written by `scripts/prior_t200.py`. Data: `data/examples/thruster_t200_bollard_16V.csv` (thrust ahead and",
        "astern at v_a = 0, no torque). No design is known: the prior is weighted by the evidence of the pulls",
        f"(noise 0.05 in C_T; evidence-weighted P/D {pd:.2f}, used for the pitch angle). Prior: {prior.label}.",
        f"Reference of the asymmetric scaling: {ref_name} (`jaxprop.fit_bollard`, thrust only).",
        "",
        "| point | posterior C_T +- 1 sigma | posterior C_Q +- 1 sigma | AsymmetricScaledModel C_T | C_Q |",
        "|---|---|---|---|---|",
    ]
    for i, name in enumerate(ANGLES):
        lines.append(
            f"| {name} | {m_t[i]:+.4f} +- {s_t[i]:.4f} | {m_q[i]:+.5f} +- {s_q[i]:.5f} | {a_t[i]:+.4f} | "
            f"{a_q[i]:+.5f} |"
        )
    c0, cpi = (float(np.mean(samples.c_t[np.abs(np.cos(samples.beta) - s) < 1e-9])) for s in (1.0, -1.0))
    lines += [
        "",
        f"Measured bollard C_T (mean over the rows): ahead {c0:+.4f}, astern {cpi:+.4f}.",
        f"Posterior monotone-thrust margin {margin:.3g};",
        f"AsymmetricScaledModel margin {bf.monotone_margin:.3g}. The posterior's torque is the prior's alone (no",
        "torque was measured); the asymmetric scaling keeps the reference's torque (factor 1).",
        "",
        "Fit notes: " + ("; ".join((*pf.result.failures, *pf.result.warnings)) or "none"),
        "",
    ]
    (ROOT / "docs" / "prior-t200.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
