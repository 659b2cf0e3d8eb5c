"""The prior's predictive check on the 13 bundled sets, left out one at a time: writes docs/prior-check.md (every
number in it comes from this run).

    .venv/bin/python scripts/prior_check_study.py [--seeds N]

For each set, its open-water table (21 rows from J = 0 to zero thrust, `jaxprop.fitting.open_water_table`) is
checked (`jaxprop.fitting.check_prior`) against the prior built from the other 12 sets: at its true design, with P/D
off by +-0.2 and with the blade number off by +-1, at 0, 3 and 10 % multiplicative noise on every K_T and K_Q
(`--seeds` draws each, default 5); and the bundled Ka 4-70 table in nozzle 19A against the whole family. It counts
false alarms (a warning at the true design), detections (a design warning for the wrong one) and the largest clean
statistics, the numbers the check's limits (jaxprop/fitting/prior/_verdict.py) rest on. Takes about a minute.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from jaxprop import fitting, resolve  # noqa: E402
from jaxprop.data import OpenWaterTable, atomic_write_text  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
NOISE = (0.0, 0.03, 0.10)
WRONG = {"P/D - 0.2": (0, 0, -0.2), "P/D + 0.2": (0, 0, 0.2), "Z - 1": (-1, 0, 0), "Z + 1": (1, 0, 0)}


def _noisy(table: OpenWaterTable, level: float, rng: np.random.Generator) -> OpenWaterTable:
    if level == 0.0:
        return table
    scale = 1.0 + level * rng.standard_normal((2, table.J.size))
    return OpenWaterTable(table.J, table.k_t * scale[0], table.k_q * scale[1], dict(table.metadata))


def study(seeds: int) -> str:
    rng = np.random.default_rng(0)
    counts = {(level, key): [0, 0] for level in NOISE for key in ("true", *WRONG)}
    largest = {level: [0.0, 0.0] for level in NOISE}
    for s in fitting.wageningen_sets():
        prior = fitting.wageningen_prior(exclude=s.name)
        table = fitting.open_water_table(s.series, s.design[2])
        for level in NOISE:
            for _ in range(seeds if level else 1):
                samples = _noisy(table, level, rng).samples()
                assert samples.c_t is not None and samples.c_q is not None
                args = (prior, samples.beta, samples.c_t, samples.c_q)
                clean = fitting.check_prior(*args, s.design)
                counts[level, "true"][0] += bool(clean.warnings)
                counts[level, "true"][1] += 1
                largest[level] = [max(largest[level][0], clean.log_bayes_factor), max(largest[level][1], clean.misfit)]
                for key, shift in WRONG.items():
                    design = tuple(float(x + d) for x, d in zip(s.design, shift, strict=True))
                    if design[2] < 0.3 or design[0] < 2:
                        continue
                    check = fitting.check_prior(*args, design)
                    counts[level, key][0] += check.design_improbable
                    counts[level, key][1] += 1
    ka = resolve("ka4-70-19a-pd1.4")
    data, _ = fitting.fit_data(ka, fitting.FitConfig(model="harmonic-4", efficiency_weight=0.0))
    used = np.asarray(data.w_t) > 0
    ka_check = fitting.check_prior(
        fitting.wageningen_prior(), *(np.asarray(v)[used] for v in (data.beta, data.c_t, data.c_q)), (4, 0.7, 1.4)
    )
    design_limit, family_limit = fitting.prior.DESIGN_LIMIT, fitting.prior.FAMILY_LIMIT
    verdict = "outside the family (warned)" if ka_check.outside_family else "not detected"
    lines = [
        "# The prior's predictive check: false alarms and detections",
        "",
        "Written by `scripts/prior_check_study.py` (every number below comes from its run). The check",
        "(`jaxprop.fitting.check_prior`, jaxprop/fitting/prior/_check.py) compares a user's data with the Wageningen",
        "prior: the log Bayes factor of the family's best candidate design against the given design (a warning",
        f"above {design_limit:g}: the design is improbable for these data) and the misfit at the best design, less",
        f"the data's own noise (a warning above {family_limit:g}: the data lie outside the family). Each set's",
        "open-water table (21 rows) is checked against the prior built from the other 12 sets, with multiplicative",
        f"noise on every K_T and K_Q ({seeds} draws per set at each noise level above 0).",
        "",
        "| noise | warnings at the true design | largest log Bayes factor / misfit, true design | "
        + " | ".join(f"detected, {k}" for k in WRONG)
        + " |",
        "|---|---|---|" + "---|" * len(WRONG),
    ]
    for level in NOISE:
        alarms, total = counts[level, "true"]
        bf, misfit = largest[level]
        detected = " | ".join(f"{counts[level, k][0]} / {counts[level, k][1]}" for k in WRONG)
        lines.append(f"| {level:.0%} | {alarms} / {total} | {bf:.2f} / {misfit:.2f} | {detected} |")
    lines += [
        "",
        f"The Ka 4-70 table in nozzle 19A (a ducted propeller; `ka4-70-19a-pd1.4`, {ka_check.points // 2} points)",
        f"against the whole family at Z 4, A_E/A_0 0.7, P/D 1.4: misfit {ka_check.misfit:.2f}, log Bayes factor",
        f"{ka_check.log_bayes_factor:.2f}: {verdict}.",
        "",
        "What this says. A pitch ratio off by 0.2 is detected from the open-water table alone; a blade number off by",
        "one is not (at fixed A_E/A_0 and P/D the first-quadrant curves move less than the prior's own spread), so the",
        "check does not claim it, and a wrong Z goes unwarned. Noise is estimated from the table itself (the residual",
        "of a quartic in beta) and enters the check, so a noisy clean table is not taken for a wrong design.",
        "",
    ]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="noise draws per set and level (default 5)")
    args = parser.parse_args()
    if args.seeds < 1:
        parser.error("--seeds must be at least 1")
    text = study(args.seeds)
    atomic_write_text(ROOT / "docs" / "prior-check.md", text, replace=True)  # regenerated, as every docs script
    print(text)


if __name__ == "__main__":
    main()
