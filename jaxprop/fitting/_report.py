"""What a fit is judged by: constraint margins checked independently of the penalties, identifiability, metrics
against the data, and the quality bar (fits/README.md). Typed results, each with `to_json`/`from_json`."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any, ClassVar

import numpy as np
from jax.typing import ArrayLike

from .._core import JsonCodec, encode
from ..analysis import ETA_LIMIT, OpenWaterFacts, open_water_facts
from ..data import OwnDataFit
from ..models import CoefficientModel, coefficient_jets, monotonicity, passivity
from ._parametrisation import Parametrisation
from ._targets import FitData

__all__ = [
    "FOUR_QUADRANT_BAR",
    "QUALITY_BAR",
    "ConstraintMargins",
    "FitMetrics",
    "FourQuadrantMetrics",
    "Identifiability",
    "ModelMetrics",
    "QuadrantErrors",
    "QualityItem",
    "constraint_failures",
    "constraint_margins",
    "four_quadrant_metrics",
    "four_quadrant_quality",
    "identifiability",
    "metrics",
    "quality",
]

#: Grid of the independent constraint checks after the solve (0.025 deg).
CHECK_GRID = 14400
#: Singular values below this fraction of the largest: a direction the data do not determine.
RANK_TOL = 1e-8
#: A margin below -TOL is a violated constraint (rounding of the checks themselves is far below).
TOL = 1e-10

_FACT_KEYS = ("kt0", "kq0", "j_zero_thrust", "j_zero_torque", "eta_peak", "j_peak")


def _number(value: Any) -> float:
    return float("nan") if value is None else float(value)


@dataclasses.dataclass(frozen=True)
class ConstraintMargins(JsonCodec):
    """Margins of the fit constraints on a fine grid (>= 0 means satisfied; NaN means not determined):

    - `monotone_thrust`: min over beta of `g(beta) = 2 C_T cos - C_T' sin` (docs/derivations.md), at
      `worst_beta_deg`; `monotone_torque`: the same for C_Q (reported, not required);
    - `passivity`: min over alpha of c_D; `drag_order`: c_Dmax - c_Dmin where the model has both, else None;
    - `zero_order_deg`: beta(C_Q = 0) - beta(C_T = 0) in the first quadrant, degrees (> 0: thrust vanishes first).
    """

    monotone_thrust: float
    worst_beta_deg: float
    monotone_torque: float
    passivity: float
    zero_order_deg: float
    drag_order: float | None = dataclasses.field(default=None, metadata={"json_omit_none": True})

    json_unknown: ClassVar[str] = "ignore"  # result files of later versions may carry more margins


def constraint_margins(
    model: CoefficientModel, p: Parametrisation | None = None, facts: OpenWaterFacts | None = None
) -> ConstraintMargins:
    """The constraint margins of `model` (see `ConstraintMargins`); `p` supplies the model-specific ones, `facts`
    the model's open-water facts if they are known already."""
    mono = monotonicity(model, CHECK_GRID)
    facts = open_water_facts(model) if facts is None else facts
    return ConstraintMargins(
        monotone_thrust=mono.thrust_margin,
        worst_beta_deg=mono.thrust_worst_beta_deg,
        monotone_torque=mono.torque_margin,
        passivity=passivity(model, CHECK_GRID).min_drag_coefficient,
        zero_order_deg=float(facts.beta_zero_torque_deg - facts.beta_zero_thrust_deg),
        drag_order=None if p is None else p.drag_order(model),
    )


def constraint_failures(margins: ConstraintMargins, p: Parametrisation, eta_peak: float | None = None) -> list[str]:
    """The violated constraints, in words (empty if all hold). A NaN margin is a failure: no evidence. The peak
    efficiency `eta_peak` must stay below `jaxprop.analysis.ETA_LIMIT`, as `jaxprop check` requires: a successful
    fit passes every check `check` requires (`jaxprop.analysis.REQUIRED_CHECKS`)."""
    out = []
    if eta_peak is not None and not eta_peak < ETA_LIMIT:
        out.append(f"peak open-water efficiency {eta_peak:.4f} not below {ETA_LIMIT} (a lossless propeller)")
    if not margins.monotone_thrust >= -TOL:
        out.append(
            f"thrust not monotone in n: g(beta) = {margins.monotone_thrust:.3g} < 0 at beta = "
            f"{margins.worst_beta_deg:.1f} deg"
        )
    if not margins.passivity >= -TOL:
        out.append(f"not passive: min c_D = {margins.passivity:.3g} < 0")
    if margins.drag_order is not None and not margins.drag_order >= -TOL:
        out.append(f"c_Dmax < c_Dmin by {-margins.drag_order:.3g}")
    zero = margins.zero_order_deg
    if not zero > p.zero_order_margin:
        out.append(f"torque vanishes before thrust in the first quadrant (by {-zero:.3f} deg)")
    return out


@dataclasses.dataclass(frozen=True)
class Identifiability(JsonCodec):
    """How well the data determine the free parameters, from the residual Jacobian J in the free physical
    parameters at the optimum: `condition_number` of J, `unidentifiable` (the parameter combinations along
    singular vectors whose singular value is below 1e-8 of the largest), `std_errors` and `covariance`
    (`s^2 (J^T J)^-1`, s^2 the residual variance; same order as `free_parameters`)."""

    condition_number: float
    unidentifiable: tuple[str, ...]
    std_errors: dict[str, float]
    covariance: tuple[tuple[float, ...], ...]
    free_parameters: tuple[str, ...]


def identifiability(
    jacobian: Callable[[np.ndarray], tuple[ArrayLike, ArrayLike]], x: np.ndarray, free
) -> Identifiability:
    """`Identifiability` from `jacobian(x) -> (J, r)` (Jacobian and residuals at the free parameters `x`)."""
    jac, r = (np.asarray(v) for v in jacobian(x))
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    dof = max(r.size - len(free), 1)
    sigma2 = float(r @ r) / dof
    weak = tuple(
        " + ".join(f"{c:+.2f} {n}" for c, n in zip(vec, free, strict=True) if abs(c) > 0.1)
        for value, vec in zip(s, vt, strict=True)
        if value <= RANK_TOL * s[0]
    )
    with np.errstate(all="ignore"):
        cov = sigma2 * np.linalg.pinv(jac.T @ jac)
    return Identifiability(
        cond,
        weak,
        {n: float(np.sqrt(max(cov[i, i], 0.0))) for i, n in enumerate(free)},
        tuple(tuple(float(x) for x in row) for row in cov),
        tuple(free),
    )


@dataclasses.dataclass(frozen=True)
class QuadrantErrors(JsonCodec):
    """Errors model - data of C_T and C_Q over one set of angles: rms and max |error|, and the number of points."""

    rms_ct: float
    max_ct: float
    rms_cq: float
    max_cq: float
    points: int

    @classmethod
    def of(cls, e_t: np.ndarray, e_q: np.ndarray) -> QuadrantErrors:
        nan = float("nan")

        def rms(e):
            return float(np.sqrt(np.mean(e**2))) if e.size else nan

        def top(e):
            return float(np.max(np.abs(e))) if e.size else nan

        return cls(rms(e_t), top(e_t), rms(e_q), top(e_q), int(max(e_t.size, e_q.size)))

    json_unknown: ClassVar[str] = "ignore"


_BOLLARD_KEYS = (
    "bollard_ahead_thrust_pct",
    "bollard_ahead_torque_pct",
    "bollard_astern_thrust_pct",
    "bollard_astern_torque_pct",
)


@dataclasses.dataclass(frozen=True)
class FourQuadrantMetrics(JsonCodec):
    """A fit measured over the whole circle, wherever its data reach, not only in the fit window.

    - `quadrants`: `QuadrantErrors` in Q1 ahead, Q2 crash back, Q3 back, Q4 crash ahead (beta in [0, 90), [90, 180),
      [180, 270), [270, 360) deg); `full_circle`: over all of them. For a model source (a Fourier series) on a
      0.25 deg grid; for samples at the samples; NaN where the data have no point. `primary`: over the seed
      paper's primary operating region 0 <= beta <= 50 deg (the L-model's default fit window).
    - `bollard_ahead_thrust_pct`, `bollard_ahead_torque_pct`, `bollard_astern_thrust_pct`,
      `bollard_astern_torque_pct`: (model - data) / data in percent at beta = 0 and beta = 180 deg, so > 0 means the
      model's magnitude is too large, ahead and astern alike (NaN where not determined).
    - `validated`: the data cover all four quadrants; `note` says what is not validated otherwise.
    """

    quadrants: tuple[QuadrantErrors, QuadrantErrors, QuadrantErrors, QuadrantErrors]
    full_circle: QuadrantErrors
    primary: QuadrantErrors
    bollard_ahead_thrust_pct: float
    bollard_ahead_torque_pct: float
    bollard_astern_thrust_pct: float
    bollard_astern_torque_pct: float
    validated: bool
    note: str = ""


#: The full-circle evaluation grid of four-quadrant metrics (0.25 deg).
FOUR_QUADRANT_GRID = 1440
#: The seed paper's primary operating region, 0 <= beta <= 50 deg.
PRIMARY_REGION = math.radians(50.0)


def _percent(model_value: float, data_value: float) -> float:
    # Relative to the data's signed value: > 0 means the model's magnitude is too large (ahead and astern alike).
    return float(100.0 * (model_value - data_value) / data_value) if data_value != 0 else float("nan")


def four_quadrant_metrics(model: CoefficientModel, source: Any) -> FourQuadrantMetrics:
    """`FourQuadrantMetrics` of `model` against a resolved source (`jaxprop.data.Source`): a model source on the
    full-circle grid, samples and thruster data at their points, first-quadrant sources (open-water tables and
    polynomials) in Q1 only, with a note that the other quadrants are not validated."""
    obj = source.obj
    nan = float("nan")
    if isinstance(obj, CoefficientModel):
        beta = np.linspace(0.0, 2 * np.pi, FOUR_QUADRANT_GRID, endpoint=False)
        d_t, d_q = (np.asarray(x) for x in _coefficients(obj, beta))
        has_t = has_q = np.ones(beta.size, dtype=bool)
    else:
        # Data at their points (a polynomial at a quarter of the grid's points, over its first-quadrant range).
        samples = obj.fit_samples(FOUR_QUADRANT_GRID // 4)
        beta = np.mod(np.asarray(samples.beta), 2 * np.pi)
        d_t = np.zeros_like(beta) if samples.c_t is None else np.asarray(samples.c_t)
        d_q = np.zeros_like(beta) if samples.c_q is None else np.asarray(samples.c_q)
        has_t = np.full(beta.size, samples.c_t is not None)
        has_q = np.full(beta.size, samples.c_q is not None)
    m_t, m_q = (np.asarray(x) for x in _coefficients(model, beta))
    quadrant = np.minimum((beta // (0.5 * np.pi)).astype(int), 3)
    q1, q2, q3, q4 = (
        QuadrantErrors.of((m_t - d_t)[(quadrant == k) & has_t], (m_q - d_q)[(quadrant == k) & has_q]) for k in range(4)
    )
    quads = (q1, q2, q3, q4)
    full = QuadrantErrors.of((m_t - d_t)[has_t], (m_q - d_q)[has_q])
    inside = beta <= PRIMARY_REGION + 1e-12
    primary = QuadrantErrors.of((m_t - d_t)[inside & has_t], (m_q - d_q)[inside & has_q])
    bollard = []
    for angle in (0.0, np.pi):
        at = np.flatnonzero(np.abs(np.angle(np.exp(1j * (beta - angle)))) < 1e-9)
        for values, model_values, has in ((d_t, m_t, has_t), (d_q, m_q, has_q)):
            use = at[has[at]] if at.size else at
            bollard.append(
                _percent(float(np.mean(model_values[use])), float(np.mean(values[use]))) if use.size else nan
            )
    validated = all(q.points > 0 for q in quads)
    missing = [
        name for q, name in zip(quads, ("ahead", "crash back", "back", "crash ahead"), strict=True) if q.points == 0
    ]
    note = "" if validated else f"no data in {', '.join(missing)}: those quadrants are not validated"
    ahead_t, ahead_q, astern_t, astern_q = bollard
    return FourQuadrantMetrics(
        quads, full, primary, ahead_t, ahead_q, astern_t, astern_q, validated=validated, note=note
    )


_COUNT_KEYS = (
    "starts",
    "starts_converged",
    "iterations",
    "iterations_total",
    "penalty_weight",
    "points",
    "dropped",
    "wall_time_s",
)


@dataclasses.dataclass(frozen=True)
class FitMetrics:
    """A fit measured against its data.

    - `rms_ct`, `max_ct`, `rms_cq`, `max_cq`: errors of C_T and C_Q over the residual points of the beta window
      (NaN where the data have no such samples).
    - `model`, `data`: open-water facts of the model and of the data (`OpenWaterFacts`); `diff` is model - data.
    - `constraints`: `ConstraintMargins` of the fitted model; `identifiability`: `Identifiability` (None if the
      fitted parameters are not a valid model).
    - `starts`, `starts_converged`: multistart counts; `iterations`: LM steps of the best start,
      `iterations_total`: over the penalty stages; `penalty_weight`: the final penalty weight.
    - `points`, `dropped`: data points used in the window and left out of it; `wall_time_s`: seconds.
    - `own_data`: the fit against open-water data in their own terms (`jaxprop.data.OwnDataFit`: K_T, 10 K_Q and
      eta_0 against J), None for other sources.
    """

    rms_ct: float
    max_ct: float
    rms_cq: float
    max_cq: float
    model: OpenWaterFacts
    data: OpenWaterFacts
    constraints: ConstraintMargins
    identifiability: Identifiability | None
    starts: int
    starts_converged: int
    iterations: int
    iterations_total: int
    penalty_weight: float
    points: int = 0
    dropped: int = 0
    four_quadrant: FourQuadrantMetrics | None = None
    wall_time_s: float = float("nan")
    own_data: OwnDataFit | None = None

    @property
    def diff(self) -> dict[str, float]:
        """model - data for each open-water fact."""
        return {k: getattr(self.model, k) - getattr(self.data, k) for k in _FACT_KEYS}

    @property
    def condition_number(self) -> float:
        return float("nan") if self.identifiability is None else self.identifiability.condition_number

    def to_json(self) -> dict[str, Any]:
        """The result file's `metrics` block, through the codec (NaN as null). Its layout is the file format's,
        older than the codec: the identifiability's fields sit at the top level and `diff` is written too."""
        out: dict[str, Any] = {k: getattr(self, k) for k in ("rms_ct", "max_ct", "rms_cq", "max_cq")}
        out.update(model=self.model, data=self.data, diff=self.diff, constraints=self.constraints)
        if self.identifiability is not None:
            out.update(encode(self.identifiability))
        for key in _COUNT_KEYS:
            out[key] = getattr(self, key)
        if self.four_quadrant is not None:
            out["four_quadrant"] = self.four_quadrant
        if self.own_data is not None:
            out["own_data"] = self.own_data
        return encode(out)

    @classmethod
    def from_json(cls, doc: Any, where: str = "metrics") -> FitMetrics:
        if not isinstance(doc, dict):
            raise ValueError(f"{where}: expected a JSON object, got {type(doc).__name__}")
        try:
            names = [f.name for f in dataclasses.fields(Identifiability)]
            ident = (
                Identifiability.from_json({k: doc[k] for k in names if k in doc}, where)
                if "condition_number" in doc
                else None
            )
            return cls(
                *(_number(doc[k]) for k in ("rms_ct", "max_ct", "rms_cq", "max_cq")),
                model=OpenWaterFacts.from_json(doc["model"]),
                data=OpenWaterFacts.from_json(doc["data"]),
                constraints=ConstraintMargins.from_json(doc["constraints"], f"{where}.constraints"),
                identifiability=ident,
                **{k: int(doc[k]) for k in ("starts", "starts_converged", "iterations", "iterations_total")},
                penalty_weight=_number(doc["penalty_weight"]),
                points=int(doc.get("points", 0)),
                dropped=int(doc.get("dropped", 0)),
                four_quadrant=None
                if doc.get("four_quadrant") is None
                else FourQuadrantMetrics.from_json(doc["four_quadrant"], f"{where}.four_quadrant"),
                wall_time_s=_number(doc.get("wall_time_s")),
                own_data=None
                if doc.get("own_data") is None
                else OwnDataFit.from_json(doc["own_data"], f"{where}.own_data"),
            )
        except (KeyError, TypeError) as error:
            raise ValueError(f"{where}: missing or malformed field {error}") from None


def _coefficients(model: CoefficientModel, beta: Any) -> np.ndarray:
    # On the host, through the one compiled program per model kind that every analysis shares.
    return coefficient_jets(model, beta, order=0)[0]


@dataclasses.dataclass(frozen=True)
class ModelMetrics(JsonCodec):
    """What `metrics` measures of a model against the points of a fit.

    - `rms_ct`, `max_ct`, `rms_cq`, `max_cq`: rms and largest absolute error of C_T and C_Q over the points with a
      positive weight (dimensionless; NaN where there is none);
    - `facts`: the model's open-water facts; `constraints`: its constraint margins.
    """

    rms_ct: float
    max_ct: float
    rms_cq: float
    max_cq: float
    facts: OpenWaterFacts
    constraints: ConstraintMargins


def metrics(model: CoefficientModel, data: FitData, p: Parametrisation) -> ModelMetrics:
    """The error measures of `model` against `data`, its open-water facts and its constraint margins."""
    c_t, c_q = (np.asarray(x) for x in _coefficients(model, data.beta))
    facts = open_water_facts(model)
    w_t, w_q = np.asarray(data.w_t) > 0, np.asarray(data.w_q) > 0
    e_t = (c_t - np.asarray(data.c_t))[w_t]
    e_q = (c_q - np.asarray(data.c_q))[w_q]
    nan = float("nan")
    return ModelMetrics(
        rms_ct=float(np.sqrt(np.mean(e_t**2))) if e_t.size else nan,
        max_ct=float(np.max(np.abs(e_t))) if e_t.size else nan,
        rms_cq=float(np.sqrt(np.mean(e_q**2))) if e_q.size else nan,
        max_cq=float(np.max(np.abs(e_q))) if e_q.size else nan,
        facts=facts,
        constraints=constraint_margins(model, p, facts),
    )


#: Largest allowed |model - data| of each metric with default settings (fits/README.md, "Quality bar").
QUALITY_BAR = {
    "eta_peak": 0.03,
    "j_peak": 0.05,
    "j_zero_thrust": 0.03,
    "j_zero_torque": 0.09,
    "rms_ct": 0.05,
    "rms_cq": 0.008,
}


@dataclasses.dataclass(frozen=True)
class QualityItem(JsonCodec):
    """One line of the quality bar: the `value` (a model - data difference, an rms, or a constraint margin), its
    `limit`, and whether it passes (NaN never passes)."""

    value: float
    limit: float
    passed: bool = dataclasses.field(metadata={"json_key": "pass"})


def quality(result: Any) -> dict[str, QualityItem]:
    """A fit result against the quality bar: each metric of `QUALITY_BAR`, and the constraints (monotone thrust,
    passive, thrust zero before torque zero)."""
    m: FitMetrics = result.metrics
    out: dict[str, QualityItem] = {}
    for key, limit in QUALITY_BAR.items():
        value = getattr(m, key) if key.startswith("rms") else m.diff[key]
        out[key] = QualityItem(float(value), limit, bool(abs(value) <= limit))
    c = m.constraints
    for key, value in (
        ("monotone_thrust", c.monotone_thrust),
        ("passive", c.passivity),
        ("thrust_zero_first", c.zero_order_deg),
    ):
        ok = value > 0 or (key == "passive" and value == 0)
        out[key] = QualityItem(float(value), 0.0, bool(ok and math.isfinite(value)))
    return out


#: The quality bar of a four-quadrant fit (the harmonic model's defaults, fits/README.md): bollard thrust and torque
#: ahead and astern within 2 %, rms errors over 0-50 deg and over the full circle, and the L bar's open-water limits.
FOUR_QUADRANT_BAR = {
    "bollard_ahead_thrust_pct": 2.0,
    "bollard_ahead_torque_pct": 2.0,
    "bollard_astern_thrust_pct": 2.0,
    "bollard_astern_torque_pct": 2.0,
    "primary_rms_ct": 0.025,
    "primary_rms_cq": 0.006,
    "full_circle_rms_ct": 0.08,
    "full_circle_rms_cq": 0.03,
    "eta_peak": 0.03,
    "j_peak": 0.05,
    "j_zero_thrust": 0.03,
    "j_zero_torque": 0.09,
}


def four_quadrant_quality(result: Any) -> dict[str, QualityItem]:
    """A fit against `FOUR_QUADRANT_BAR` and the constraints (monotone thrust, passive, thrust zero first); items
    the data cannot determine (NaN) do not pass."""
    m: FitMetrics = result.metrics
    fq = m.four_quadrant
    values = {} if fq is None else {k: getattr(fq, k) for k in _BOLLARD_KEYS}
    if fq is not None:
        values.update(
            primary_rms_ct=fq.primary.rms_ct,
            primary_rms_cq=fq.primary.rms_cq,
            full_circle_rms_ct=fq.full_circle.rms_ct,
            full_circle_rms_cq=fq.full_circle.rms_cq,
        )
    values.update({k: m.diff[k] for k in ("eta_peak", "j_peak", "j_zero_thrust", "j_zero_torque")})
    out = {
        k: QualityItem(float(values.get(k, float("nan"))), limit, bool(abs(values.get(k, float("nan"))) <= limit))
        for k, limit in FOUR_QUADRANT_BAR.items()
    }
    for key, item in quality(result).items():
        if key in ("monotone_thrust", "passive", "thrust_zero_first"):
            out[key] = item
    return out
