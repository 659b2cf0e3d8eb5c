"""Leave-one-set-out validation of the Wageningen prior and the fit with it (`scripts/prior_validation.py`).

For a held-out set: its first-quadrant data only (an open-water table from J = 0 to zero thrust, 21 rows, as
`jaxprop fit` reads one) and its design; the prior from the other sets alone. Each method's C_T, C_Q are measured
against the set's own four-quadrant series on a 0.5 deg grid (right-handed, docs/conventions.md):

- `L`: today's L fit to the table (default settings);
- `nearest`: the other set nearest to the data: its series scaled by one factor on C_T and one on C_Q fitted to
  the table by linear least squares, the set whose scaled series fits the table best;
- `prior`: the prior mean; `posterior`: the fit with the prior (`fit_with_prior`);
- `prior (no design)`, `posterior (no design)`: the same with the design withheld (evidence-weighted prior).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .._core import JsonCodec
from ..analysis import open_water, open_water_facts
from ..data import OpenWaterTable
from ._api import fit
from ._posterior import fit_with_prior
from .prior import curve_basis, wageningen_prior, wageningen_sets

__all__ = [
    "STUDY_TARGETS",
    "CaseResult",
    "MethodErrors",
    "leave_one_out_case",
    "miss_causes",
    "open_water_table",
    "target_misses",
]

#: The targets of the posterior with the design given (issue 23), and astern with the design withheld.
STUDY_TARGETS = {
    "rms_ct": 0.08,
    "rms_cq": 0.02,
    "bollard_ahead_pct": 2.0,
    "bollard_astern_pct": 10.0,
    "band1": (0.55, 0.80),
    "band2": (0.85, 0.99),
    "astern_no_design_pct": 15.0,
}
STUDY_GRID = np.linspace(0.0, 2 * np.pi, 720, endpoint=False)


@dataclasses.dataclass(frozen=True)
class MethodErrors(JsonCodec):
    """One method against the series: `rms_ct`, `rms_cq` per quadrant (ahead, crash back, back, crash ahead) and
    over the full circle; bollard errors in percent of the series (`ahead_t`, `ahead_q`, `astern_t`, `astern_q`);
    `band1_t`, `band2_t`, `band1_q`, `band2_q`: share of the circle where the series lies within 1 and 2 sigma
    (NaN for methods without bands)."""

    rms_ct: tuple[float, ...]
    rms_cq: tuple[float, ...]
    full_ct: float
    full_cq: float
    ahead_t: float
    ahead_q: float
    astern_t: float
    astern_q: float
    band1_t: float = math.nan
    band2_t: float = math.nan
    band1_q: float = math.nan
    band2_q: float = math.nan


@dataclasses.dataclass(frozen=True)
class CaseResult(JsonCodec):
    """A held-out set: `name`, `design` (Z, A_E/A_0, P/D), `methods` (label -> `MethodErrors`), `nearest` (the set
    the nearest-set method used), `notes` (fit warnings and failures that matter), `facts` (what `miss_causes`
    reads: the set's astern/ahead ratios against the other sets' range, where its design lies, its own harmonic-4
    fit's full-circle error), `failed` (the methods whose fit did not succeed: a study counts converged fits
    only)."""

    name: str
    design: tuple[float, float, float]
    methods: dict[str, MethodErrors]
    nearest: str
    notes: tuple[str, ...]
    facts: dict[str, Any] = dataclasses.field(default_factory=dict)
    failed: tuple[str, ...] = ()


def open_water_table(series, pitch_ratio: float, rows: int = 21) -> OpenWaterTable:
    """The series' open-water table from J = 0 to its zero thrust (`rows` rows)."""
    j0 = float(open_water_facts(series).j_zero_thrust)
    J = np.linspace(0.0, j0, rows)
    k_t, k_q, _ = (np.asarray(v) for v in open_water(series, J))
    return OpenWaterTable(J, k_t, k_q, {"pitch_ratio": pitch_ratio})


def _errors(m_t, m_q, d_t, d_q, sd_t=None, sd_q=None) -> MethodErrors:
    quadrant = np.minimum((STUDY_GRID // (0.5 * np.pi)).astype(int), 3)
    e_t, e_q = m_t - d_t, m_q - d_q

    def rms(e, k):
        return float(np.sqrt(np.mean(e[quadrant == k] ** 2)))

    def pct(i, m, d):
        return float(100.0 * (m[i] / d[i] - 1.0))

    bands = {}
    if (sd_t is None) != (sd_q is None):
        raise ValueError("_errors: sd_t and sd_q must be given together")
    if sd_t is not None and sd_q is not None:
        for label, e, sd in (("t", e_t, sd_t), ("q", e_q, sd_q)):
            bands[f"band1_{label}"] = float(np.mean(np.abs(e) <= sd))
            bands[f"band2_{label}"] = float(np.mean(np.abs(e) <= 2 * sd))
    astern = STUDY_GRID.size // 2
    return MethodErrors(
        tuple(rms(e_t, k) for k in range(4)),
        tuple(rms(e_q, k) for k in range(4)),
        float(np.sqrt(np.mean(e_t**2))),
        float(np.sqrt(np.mean(e_q**2))),
        pct(0, m_t, d_t),
        pct(0, m_q, d_q),
        pct(astern, m_t, d_t),
        pct(astern, m_q, d_q),
        **bands,
    )


def _nearest(name: str, beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray) -> tuple[Any, float, float]:
    """The other set nearest to the data: the one whose series, scaled by least-squares factors on C_T and on C_Q,
    leaves the smallest sum of squared residuals of C_T and (2/0.7) C_Q at the data's points; with its factors."""
    best = None
    for s in wageningen_sets():
        if s.name == name:
            continue
        n_t, n_q = (np.asarray(v) for v in s.series.coefficients(beta))
        k_t, k_q = float(c_t @ n_t / (n_t @ n_t)), float(c_q @ n_q / (n_q @ n_q))
        cost = float(np.sum((k_t * n_t - c_t) ** 2) + (2 / 0.7) ** 2 * np.sum((k_q * n_q - c_q) ** 2))
        if best is None or cost < best[0]:
            best = (cost, s, k_t, k_q)
    if best is None:
        raise ValueError(f"_nearest: no Wageningen set other than {name!r} to compare with")
    return best[1:]


def leave_one_out_case(name: str, with_design_withheld: bool = True) -> CaseResult:
    """The validation of one held-out set (module docstring). Requires float64."""
    held = next((s for s in wageningen_sets() if s.name == name), None)
    if held is None:
        known = ", ".join(s.name for s in wageningen_sets())
        raise ValueError(f"leave_one_out_case: name must be one of {known}, got {name!r}")
    d_t, d_q = (np.asarray(v) for v in held.series.coefficients(STUDY_GRID))
    table = open_water_table(held.series, held.design[2])
    samples = table.samples()
    if samples.c_t is None or samples.c_q is None:
        raise ValueError(f"leave_one_out_case: the open-water table of {name!r} must hold both C_T and C_Q")
    methods: dict[str, MethodErrors] = {}
    notes: list[str] = []
    lfit = fit(table, model="L", on_failure="return", accept_poor=True)
    if lfit.model is not None:
        l_t, l_q = (np.asarray(v) for v in lfit.model.coefficients(STUDY_GRID))
        methods["L"] = _errors(l_t, l_q, d_t, d_q)
    notes += [f"L: {f}" for f in lfit.failures]
    failed = [] if lfit.success else ["L"]
    near, k_t, k_q = _nearest(name, samples.beta, samples.c_t, samples.c_q)
    g_t, g_q = (np.asarray(v) for v in near.series.coefficients(STUDY_GRID))
    methods["nearest"] = _errors(k_t * g_t, k_q * g_q, d_t, d_q)
    base = wageningen_prior(exclude=name)
    priors = {"": base.for_design(*held.design)}
    if with_design_withheld:
        priors[" (no design)"] = base.for_data(samples.beta, samples.c_t, samples.c_q)
    for suffix, prior in priors.items():
        m_t, s_t, m_q, s_q = (np.asarray(v) for v in prior.bands(STUDY_GRID))
        methods["prior" + suffix] = _errors(m_t, m_q, d_t, d_q, s_t, s_q)
        pf = fit_with_prior(table, prior)
        m_t, s_t, m_q, s_q = (np.asarray(v) for v in pf.posterior.bands(STUDY_GRID))
        methods["posterior" + suffix] = _errors(m_t, m_q, d_t, d_q, s_t, s_q)
        notes += [f"posterior{suffix}: {f}" for f in pf.result.failures]
        failed += [] if pf.result.success else ["posterior" + suffix]
        notes += [f"posterior{suffix}: {w}" for w in pf.result.warnings if "Hessian" in w]
    return CaseResult(name, held.design, methods, near.name, tuple(notes), _facts(held), tuple(failed))


def _facts(held) -> dict[str, Any]:
    others = [s for s in wageningen_sets() if s.name != held.name]

    def ratios(s):
        c_t, c_q = (np.asarray(v) for v in s.series.coefficients(np.asarray([0.0, np.pi])))
        return float(c_t[1] / c_t[0]), float(c_q[1] / c_q[0])

    own, rest = ratios(held), np.asarray([ratios(s) for s in others])
    out: dict[str, Any] = {"ratio_t": own[0], "ratio_q": own[1]}
    out["others_ratio_t"] = [float(rest[:, 0].min()), float(rest[:, 0].max())]
    out["others_ratio_q"] = [float(rest[:, 1].min()), float(rest[:, 1].max())]
    p = held.design[2]
    line = [s.design for s in others if (s.design[2] == 1.0 if p == 1.0 else s.design[:2] == (4.0, 0.7))]
    extrapolated = []
    for i, label in ((0, "Z"), (1, "A_E/A_0"), (2, "P/D")):
        values = [d[i] for d in line]
        if held.design[i] < min(values) - 1e-9 or held.design[i] > max(values) + 1e-9:
            extrapolated.append(f"{label} {held.design[i]:g} outside the other sets' {min(values):g}..{max(values):g}")
    out["extrapolated"] = extrapolated
    a_t, a_q = curve_basis(STUDY_GRID, np)
    d_t, d_q = (np.asarray(v) for v in held.series.coefficients(STUDY_GRID))
    out["own_h4_rms_ct"] = float(np.sqrt(np.mean((a_t @ held.coefficients - d_t) ** 2)))
    out["own_h4_rms_cq"] = float(np.sqrt(np.mean((a_q @ held.coefficients - d_q) ** 2)))
    return out


def miss_causes(case: CaseResult) -> list[str]:
    """Measured causes of the misses of `target_misses`: where the design lies against the other 12 sets, whether
    the set's own astern/ahead ratio lies outside theirs, whether the prior alone misses alike, and whether the
    set's own harmonic-4 fit to its whole circle already misses the rms target (the model's order)."""
    f, out = case.facts, []
    if f["extrapolated"]:
        out.append("extrapolated: " + ", ".join(f["extrapolated"]))
    for key, label in (("t", "thrust"), ("q", "torque")):
        lo, hi = f[f"others_ratio_{key}"]
        if not lo <= f[f"ratio_{key}"] <= hi:
            out.append(
                f"its astern/ahead {label} ratio {f[f'ratio_{key}']:.2f} lies outside the other sets' "
                f"{lo:.2f}..{hi:.2f}"
            )
    pr = case.methods["prior"]
    out.append(f"prior alone: astern {pr.astern_t:+.1f} % / {pr.astern_q:+.1f} %, rms C_T {pr.full_ct:.3f}")
    if f["own_h4_rms_ct"] > 0.8 * STUDY_TARGETS["rms_ct"]:
        out.append(f"its own whole-circle harmonic-4 fit has rms C_T {f['own_h4_rms_ct']:.3f} (the order's floor)")
    return out


def target_misses(case: CaseResult) -> list[str]:
    """The targets the posterior misses on this set (with the design given, and astern with it withheld)."""
    t = STUDY_TARGETS
    p = case.methods["posterior"]
    out = []
    if p.full_ct > t["rms_ct"]:
        out.append(f"full-circle rms C_T {p.full_ct:.3f} > {t['rms_ct']}")
    if p.full_cq > t["rms_cq"]:
        out.append(f"full-circle rms C_Q {p.full_cq:.4f} > {t['rms_cq']}")
    for label, value in (("ahead thrust", p.ahead_t), ("ahead torque", p.ahead_q)):
        if abs(value) > t["bollard_ahead_pct"]:
            out.append(f"bollard {label} {value:+.1f} %")
    for label, value in (("astern thrust", p.astern_t), ("astern torque", p.astern_q)):
        if abs(value) > t["bollard_astern_pct"]:
            out.append(f"bollard {label} {value:+.1f} %")
    w = case.methods.get("posterior (no design)")
    if w is not None and max(abs(w.astern_t), abs(w.astern_q)) > t["astern_no_design_pct"]:
        out.append(f"design withheld: astern thrust {w.astern_t:+.1f} %, torque {w.astern_q:+.1f} %")
    return out
