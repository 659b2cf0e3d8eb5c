"""Constrained fitting of L- and H-models to four-quadrant, open-water or thruster data.

The seed paper's problem (Häusler et al. 2013, section 3): choose the five L-model parameters so that C_T(beta) and
C_Q(beta) match the data in the primary operating region 0 <= beta <= 50 deg, the first-quadrant open-water
efficiency keeps its physical shape, and thrust is monotone in shaft speed. Here, as a weighted nonlinear least-squares
problem solved by Levenberg-Marquardt (optimistix) from several starting points at once (vmap):

* `C_T` residuals and `(2/0.7) C_Q` residuals (the tangential force coefficient, comparable in size to C_T) on the
  beta window;
* efficiency-shape residuals on 0 <= J < J(K_T = 0) of the data: `(J K_T - 2 pi eta_data K_Q) / (2 pi K_Q_data)`,
  which equals `(eta_model - eta_data) K_Q / K_Q_data`: linear in the model's coefficients, so it stays finite and well
  scaled where K_Q goes to 0 (eta_model itself would not);
* constraints. Passivity (`c_Dmin >= 0`) and `c_Dmax >= c_Dmin` hold by construction
  (`c_Dmin = u^2`, `c_Dmax = u^2 + v^2`). Monotone thrust, the exact criterion of NOTES.md
  `g(beta) = 2 C_T cos(beta) - C_T'(beta) sin(beta) >= 0` for all beta, and thrust zero before torque zero
  (C_Q > 0 wherever C_T > 0 in the first quadrant) enter as exterior penalties whose weight grows until they hold.

After the solve every constraint is checked on a fine grid, independently of the penalties; a fit that violates one,
or whose solver did not converge, is a failed fit (`FitError`, or `FitResult.success == False` with
`on_failure="return"`).

The L-model depends on the pitch angle only through `phi - o_L` and `phi - o_D` (NOTES.md): phi is fixed (from P/D
by eq. 6) unless one offset is fixed instead.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import equinox as eqx
import jax
import jax.numpy as jnp
import lineax as lx
import numpy as np
import optimistix as optx

from ._conventions import BLADE_SPEED_FACTOR, TORQUE_ARM
from ._io import atomic_write_text
from ._numerics import zero_crossings
from .coefficients import CoefficientModel, HModel, LModel, ScaledModel, thrust_torque_to_lift_drag
from .kinematics import pitch_angle_from_ratio
from .open_water import _PolynomialOpenWater, coefficient_scale, open_water, open_water_facts
from .smoothness import monotonicity, monotonicity_criterion, passivity

__all__ = [
    "FitConfig",
    "FitData",
    "FitError",
    "FitResult",
    "bootstrap",
    "constraint_margins",
    "fit",
    "fit_data",
    "load_fit",
    "residuals",
    "write_fit",
]

PARAMETERS = {"L": ("cl_max", "cd_min", "cd_max", "o_l", "o_d"), "H": ("cl_max", "cd_max")}
ANGLES = ("o_l", "o_d", "pitch_angle")
RESULT_FORMAT = "jaxprop-fit-1"

# Grids of the constraint penalties (during the solve) and of the independent checks (after it).
_PENALTY_GRID = 720
_CHECK_GRID = 14400
_PENALTY_WEIGHTS = (1e2, 1e4, 1e6)
_RANK_TOL = 1e-8  # singular values below this fraction of the largest: a direction the data do not determine
_PENALTY_MARGIN = 1e-4  # above the dip of g between penalty grid points (0.5 deg apart): ~1e-5


class FitError(RuntimeError):
    """A fit that failed: not converged, or a constraint violated. `.result` holds the `FitResult`."""

    def __init__(self, message: str, result: FitResult | None = None):
        super().__init__(message)
        self.result = result


@dataclasses.dataclass(frozen=True)
class FitConfig:
    """Settings of a fit (all angles in radians). Defaults are those of the quality bar in fits/README.md.

    - `model`: "L" (five parameters) or "H" (c_Lmax, c_Dmax).
    - `pitch_angle`: phi; None takes it from the data's P/D (eq. 6).
    - `beta_range`: the window of the C_T, C_Q residuals, default (0, 50 deg).
    - `thrust_weight`, `torque_weight`: weights of the C_T and (2/0.7) C_Q residuals.
    - `efficiency_weight`: weight of the efficiency-shape residuals (0 switches them off); None: 1.25 for the
      L-model, 0 for the H-model (whose efficiency reaches 1 at zero thrust by construction, so that the shape terms
      would only drag it away from the thrust and torque data).
    - `efficiency_points`: number of J points from 0 to 0.98 J(K_T = 0) of the data.
    - `constrained`: False gives the plain least-squares problem (no penalties, parameters used as they are).
    - `fixed`: parameters held at given values, e.g. `{"cd_min": 0.02}`.
    - `fit_pitch_angle`: fit phi too; needs one of o_l, o_d in `fixed` (the redundancy of NOTES.md).
    - `samples`: residual points in the beta window for model sources (Fourier series, polynomials).
    - `max_steps`: Levenberg-Marquardt steps per start; `rtol`, `atol`: its tolerances.
    """

    model: Literal["L", "H"] = "L"
    pitch_angle: float | None = None
    beta_range: tuple[float, float] = (0.0, math.radians(50.0))
    thrust_weight: float = 1.0
    torque_weight: float = 1.0
    efficiency_weight: float | None = None
    efficiency_points: int = 40
    constrained: bool = True
    fixed: dict[str, float] = dataclasses.field(default_factory=dict)
    fit_pitch_angle: bool = False
    samples: int = 101
    max_steps: int = 500
    rtol: float = 1e-10
    atol: float = 1e-10

    def __hash__(self) -> int:
        # Hashable although `fixed` is a dict: the config is static configuration of the jitted solver.
        values = tuple(getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "fixed")
        return hash((values, tuple(sorted(self.fixed.items()))))

    def __post_init__(self):
        if self.model not in PARAMETERS:
            raise ValueError(f"FitConfig: model must be 'L' or 'H', got {self.model!r}")
        names = PARAMETERS[self.model] + ("pitch_angle",)
        for key, value in self.fixed.items():
            if key not in names:
                raise ValueError(f"FitConfig: fixed parameter {key!r} is not one of {', '.join(names)}")
            if not np.isfinite(value):
                raise ValueError(f"FitConfig: fixed parameter {key!r} must be finite, got {value}")
        lo, hi = self.beta_range
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi and hi - lo <= 2 * np.pi):
            raise ValueError(f"FitConfig: beta_range must be finite with lo < hi <= lo + 2 pi, got {self.beta_range}")
        for key in ("thrust_weight", "torque_weight", "eta_weight"):
            value = getattr(self, key)
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"FitConfig: {key} must be finite and >= 0, got {value}")
        if self.fit_pitch_angle:
            if self.model == "H":
                raise ValueError("FitConfig: the H-model has no offsets; fit_pitch_angle would fit phi itself")
            if not ({"o_l", "o_d"} & set(self.fixed)):
                raise ValueError(
                    "FitConfig: the L-model depends on the pitch angle only through phi - o_L and phi - o_D, so phi "
                    "and both offsets cannot be fitted together (the Jacobian loses rank). Keep phi fixed (the "
                    "default, from P/D by eq. 6) or fix one offset, e.g. fixed={'o_d': 0.0} (command line: --fix o_d=0)"
                )
        if self.efficiency_points < 2 or self.samples < 5:
            raise ValueError("FitConfig: efficiency_points must be >= 2 and samples >= 5")

    @property
    def eta_weight(self) -> float:
        """The efficiency weight in force: `efficiency_weight`, or the model's default if that is None."""
        if self.efficiency_weight is None:
            return 1.25 if self.model == "L" else 0.0
        return float(self.efficiency_weight)

    @property
    def free(self) -> tuple[str, ...]:
        """Names of the fitted parameters, in order."""
        names = PARAMETERS[self.model] + (("pitch_angle",) if self.fit_pitch_angle else ())
        return tuple(n for n in names if n not in self.fixed)

    def to_json(self) -> dict[str, Any]:
        out = dataclasses.asdict(self)
        out["beta_range"] = list(self.beta_range)
        out["beta_range_deg"] = [math.degrees(x) for x in self.beta_range]
        if self.pitch_angle is not None:
            out["pitch_angle_deg"] = math.degrees(self.pitch_angle)
        return out

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> FitConfig:
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = set(doc) - fields - {"beta_range_deg", "pitch_angle_deg"}
        if unknown:
            raise ValueError(f"FitConfig: unknown field(s) {', '.join(sorted(unknown))}")
        kwargs = {k: v for k, v in doc.items() if k in fields}
        if "beta_range" in kwargs:
            kwargs["beta_range"] = tuple(kwargs["beta_range"])
        return cls(**kwargs)


class FitData(eqx.Module):
    """Fit targets as arrays only (a pytree: a batch of data sets vmaps, and data sets of equal sizes share one
    compilation).

    - `beta`, `c_t`, `c_q`: samples in the beta window (radians); `w_t`, `w_q`: per-sample weights (0 switches a
      sample off: a missing torque measurement, a bootstrap sample not drawn).
    - `j`, `eta`, `kq`: efficiency targets, the data's eta_0 and K_Q at advance ratios J; `w_eta` their weights.
    """

    beta: jax.Array
    c_t: jax.Array
    c_q: jax.Array
    w_t: jax.Array
    w_q: jax.Array
    j: jax.Array
    eta: jax.Array
    kq: jax.Array
    w_eta: jax.Array


def _efficiency_targets(j, k_t, k_q):
    """Efficiency targets on the thrusting range of the data (K_T > 0, K_Q > 0)."""
    keep = (k_t > 0) & (k_q > 0)
    return j[keep], (j * k_t / (2 * np.pi * np.where(k_q > 0, k_q, 1.0)))[keep], k_q[keep]


def fit_data(source: Any, config: FitConfig | None = None) -> tuple[FitData, dict[str, Any]]:
    """Fit targets from any source, and the source's facts (metadata, open-water characteristics).

    `source`: a `CoefficientModel` (e.g. a bundled `FourierModel`), an open-water polynomial, or a data set of
    `jaxprop.data` (`Samples`, `OpenWaterTable`, `ThrusterData`); or a bundled name, `ka4-70-19a-pd<P/D>`
    (the Ka 4-70 / 19A polynomial), or a path to a data file. Returns `(FitData, info)` with `info` holding
    `description`, `pitch_ratio` and `pitch_angle` (if known), `checksum`, and the data's `facts` (K_T(0), J at zero
    thrust and torque, peak eta_0 and its J).
    """
    from . import data as jdata
    from .open_water import KaNozzlePolynomial

    config = config or FitConfig()
    info: dict[str, Any] = {}
    if isinstance(source, str):
        info["source"] = source
        key = source.strip().lower()
        if key.startswith("ka4-70-19a-pd"):
            try:
                pd = float(key.removeprefix("ka4-70-19a-pd"))
            except ValueError:
                raise ValueError(f"source {source!r}: expected ka4-70-19a-pd<P/D>, e.g. ka4-70-19a-pd1.4") from None
            obj = KaNozzlePolynomial(pd)
            info.update(pitch_ratio=pd, checksum=jdata.checksum_of_columns([list(obj.kt_poly), list(obj.kq_poly)]))
        elif Path(source).is_file() or source.endswith(".csv"):
            obj = jdata.read(source)
            info["checksum"] = jdata.checksum(source)
            if isinstance(obj, CoefficientModel):
                meta = jdata._read_table(source).metadata
                if "pitch_ratio" in meta:
                    info["pitch_ratio"] = float(meta["pitch_ratio"])
        else:
            meta = jdata.info(source)
            corrected = any("corrected" in d for d in meta["defects"])
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", jdata.DataDefectWarning)
                obj = jdata.load(source, corrected=corrected)
            info.update(pitch_ratio=meta["pitch_ratio"], checksum=meta["checksum"], corrected=corrected)
            if corrected:
                info["corrections"] = [d["coefficient"] for d in meta["defects"] if "corrected" in d]
    else:
        obj = source
        info["source"] = type(source).__name__
    info["description"] = info["source"]
    if isinstance(obj, CoefficientModel):
        info["model"] = obj  # for the starting points of `fit`; not written to result files
    lo, hi = config.beta_range
    if isinstance(obj, CoefficientModel | _PolynomialOpenWater):
        facts = open_water_facts(obj)
        if isinstance(obj, CoefficientModel):
            beta = np.linspace(lo, hi, config.samples)
            c_t, c_q = (np.asarray(x) for x in obj.coefficients(beta))
        else:
            beta, c_t, c_q = obj.samples(config.samples)
            keep = (beta >= lo) & (beta <= hi)
            beta, c_t, c_q = beta[keep], c_t[keep], c_q[keep]
        j = np.linspace(0.0, 0.98 * facts["j_zero_thrust"], config.efficiency_points)
        if isinstance(obj, CoefficientModel):
            k_t, k_q, _ = (np.asarray(x) for x in open_water(obj, j))
        else:
            k_t, k_q, _ = (np.asarray(x) for x in obj.open_water(j))
        j, eta, kq = _efficiency_targets(j, k_t, k_q)
        w_t = np.ones_like(beta)
        w_q = np.ones_like(beta)
        if isinstance(obj, _PolynomialOpenWater) and "pitch_ratio" not in info:
            info["pitch_ratio"] = obj.pitch_ratio
    else:
        if isinstance(obj, jdata.OpenWaterTable | jdata.ThrusterData):
            meta = obj.metadata
            samples = obj.samples()
        elif isinstance(obj, jdata.Samples):
            meta = obj.metadata
            samples = obj
        else:
            raise TypeError(f"fit: cannot fit to a {type(obj).__name__}")
        if "pitch_ratio" in meta:
            info["pitch_ratio"] = float(meta["pitch_ratio"])
        if isinstance(obj, jdata.ThrusterData):
            info["diameter"], info["rho"] = obj.diameter, obj.rho
        beta = np.mod(samples.beta - lo, 2 * np.pi) + lo  # into [lo, lo + 2 pi)
        keep = beta <= hi
        if not np.any(keep):
            raise ValueError(f"fit: no data sample lies in the beta window {np.rad2deg(config.beta_range)} deg")
        beta = beta[keep]
        c_t = samples.c_t[keep] if samples.c_t is not None else np.zeros_like(beta)
        c_q = samples.c_q[keep] if samples.c_q is not None else np.zeros_like(beta)
        w_t = np.full_like(beta, 1.0 if samples.c_t is not None else 0.0)
        w_q = np.full_like(beta, 1.0 if samples.c_q is not None else 0.0)
        # Efficiency targets from first-quadrant samples with thrust and torque.
        q1 = (beta >= 0) & (beta < 0.5 * np.pi)
        if samples.c_t is not None and samples.c_q is not None and np.any(q1):
            jj = BLADE_SPEED_FACTOR * np.tan(beta[q1])
            scale = np.asarray(coefficient_scale(jj))
            j, eta, kq = _efficiency_targets(jj, c_t[q1] * scale, c_q[q1] * scale)
        else:
            j = eta = kq = np.zeros(0)
        facts = _sample_facts(beta, c_t if samples.c_t is not None else None, c_q if samples.c_q is not None else None)
    w_eta = np.ones_like(j)
    if j.size == 0:  # keep a (switched off) placeholder so that shapes stay non-empty
        j, eta, kq, w_eta = np.zeros(1), np.zeros(1), np.ones(1), np.zeros(1)
    phi = config.pitch_angle
    if phi is None and "pitch_ratio" in info:
        phi = float(pitch_angle_from_ratio(info["pitch_ratio"]))
    info["facts"] = facts
    info["pitch_angle"] = phi
    data = FitData(*(jnp.asarray(x, dtype=float) for x in (beta, c_t, c_q, w_t, w_q, j, eta, kq, w_eta)))
    return data, info


def _sample_facts(beta, c_t, c_q) -> dict[str, float]:
    """Open-water facts of sampled data by linear interpolation between samples (nan where not determined)."""
    nan = float("nan")
    facts = {k: nan for k in ("kt0", "kq0", "j_zero_thrust", "j_zero_torque", "eta_peak", "j_peak")}
    q1 = (beta >= 0) & (beta < 0.5 * np.pi)
    if not np.any(q1):
        return facts
    order = np.argsort(beta[q1])
    b = beta[q1][order]
    j = BLADE_SPEED_FACTOR * np.tan(b)
    scale = np.asarray(coefficient_scale(j))
    for name, c in (("thrust", c_t), ("torque", c_q)):
        if c is None:
            continue
        y = c[q1][order]
        if b[0] == 0:
            facts["kt0" if name == "thrust" else "kq0"] = float(y[0] * scale[0])
        zeros = zero_crossings(j, y)
        if zeros.size:
            facts[f"j_zero_{name}"] = float(zeros[0])
    if c_t is not None and c_q is not None:
        kt, kq = c_t[q1][order] * scale, c_q[q1][order] * scale
        ok = (kt > 0) & (kq > 0)
        if np.any(ok):
            eta = np.where(ok, j * kt / (2 * np.pi * np.where(kq > 0, kq, 1.0)), -np.inf)
            i = int(np.argmax(eta))
            facts["eta_peak"], facts["j_peak"] = float(eta[i]), float(j[i])
    return facts


# ---------------------------------------------------------------------------------------------------------------
# Parametrisation and residuals
# ---------------------------------------------------------------------------------------------------------------


def _build_model(params: dict[str, jax.Array], model: str) -> CoefficientModel:
    if model == "L":
        return LModel(params["cl_max"], params["cd_min"], params["cd_max"], params["o_l"], params["o_d"],
                      params["pitch_angle"])  # fmt: skip
    return HModel(params["cl_max"], params["cd_max"], params["pitch_angle"])


def _physical(z: jax.Array, config: FitConfig, phi: float) -> dict[str, jax.Array]:
    """Physical parameters from the solver's unknowns z. Constrained: c_Dmin = u^2, c_Dmax = c_Dmin + v^2."""
    values = dict(zip(config.free, z, strict=True))
    params: dict[str, Any] = {k: jnp.asarray(v, dtype=z.dtype) for k, v in config.fixed.items()}
    params.setdefault("pitch_angle", jnp.asarray(phi, dtype=z.dtype))
    if config.constrained:
        if "cd_min" in values:
            values["cd_min"] = values["cd_min"] ** 2
        if "cd_max" in values:
            base = values.get("cd_min", params.get("cd_min", 0.0))
            values["cd_max"] = base + values["cd_max"] ** 2
    params.update(values)
    if config.model == "H":
        params.pop("cd_min", None)
    return params


def _unknowns(params: dict[str, float], config: FitConfig) -> np.ndarray:
    """Inverse of `_physical` for a starting point."""
    z = []
    for name in config.free:
        value = params[name]
        if config.constrained and name == "cd_min":
            value = math.sqrt(max(value, 0.0))
        elif config.constrained and name == "cd_max":
            base = params.get("cd_min", config.fixed.get("cd_min", 0.0)) if config.model == "L" else 0.0
            value = math.sqrt(max(value - base, 1e-6))
        z.append(value)
    return np.array(z, dtype=float)


def _residual_vector(model: CoefficientModel, data: FitData, config: FitConfig, penalty: jax.Array) -> jax.Array:
    c_t, c_q = model.coefficients(data.beta)
    # Normalise so that the weights mean the same whatever the number of samples.
    n = jnp.sqrt(jnp.maximum(jnp.sum(data.w_t) + jnp.sum(data.w_q), 1.0))
    r_t = config.thrust_weight * jnp.sqrt(data.w_t) * (c_t - data.c_t) / n
    r_q = config.torque_weight * jnp.sqrt(data.w_q) * TORQUE_ARM * (c_q - data.c_q) / n
    k_t, k_q, _ = open_water(model, data.j)
    n_eta = jnp.sqrt(jnp.maximum(jnp.sum(data.w_eta), 1.0))
    r_eta = (
        config.eta_weight
        * jnp.sqrt(data.w_eta)
        * (data.j * k_t - 2.0 * jnp.pi * data.eta * k_q)
        / (2.0 * jnp.pi * data.kq)
        / n_eta
    )
    parts = [r_t, r_q, r_eta]
    if config.constrained:
        grid = jnp.linspace(-jnp.pi, jnp.pi, _PENALTY_GRID, endpoint=False)
        # The penalties aim at a small positive margin, so that the exterior penalty's O(1 / weight^2) shortfall
        # still leaves the constraint satisfied.
        g = monotonicity_criterion(model, grid, 0)
        parts.append(penalty * jax.nn.relu(_PENALTY_MARGIN - g) / math.sqrt(_PENALTY_GRID))
        # Thrust zero before torque zero: C_Q > 0 wherever C_T > 0 in the first quadrant.
        q1 = jnp.linspace(0.0, 0.5 * jnp.pi, _PENALTY_GRID // 4)
        ct1, cq1 = model.coefficients(q1)
        parts.append(penalty * jnp.where(ct1 > 0, jax.nn.relu(_PENALTY_MARGIN - cq1), 0.0) / math.sqrt(q1.size))
    return jnp.concatenate(parts)


def residuals(params: dict[str, Any] | Sequence[float], data: FitData, config: FitConfig | None = None) -> jax.Array:
    """The objective's residual vector at physical parameters (a dict, or values in the order of
    `config.free`), without constraint penalties: the function that a plain least-squares solver (e.g. scipy's)
    would minimise. The pitch angle comes from `params`, `config.fixed` or `config.pitch_angle`, in that order."""
    config = config or FitConfig()
    if not isinstance(params, dict):
        params = dict(zip(config.free, params, strict=True))
    full: dict[str, Any] = dict(config.fixed)
    if config.pitch_angle is not None:
        full.setdefault("pitch_angle", config.pitch_angle)
    full.update(params)
    if "pitch_angle" not in full:
        raise ValueError("residuals: the pitch angle is not given (params, config.fixed or config.pitch_angle)")
    plain = dataclasses.replace(config, constrained=False)
    model = _build_model({k: jnp.asarray(v, dtype=float) for k, v in full.items()}, config.model)
    return _residual_vector(model, data, plain, jnp.asarray(0.0))


@eqx.filter_jit
def _solve(z0: jax.Array, data: FitData, config: FitConfig, phi: jax.Array, penalty: jax.Array):
    """Levenberg-Marquardt from each row of z0 (vmap); returns unknowns, costs, success flags and step counts."""
    # The damped step by Cholesky on the normal equations rather than QR of the stacked Jacobian: 5 unknowns and
    # well-conditioned problems (Jacobian condition numbers of a few hundred, reported by every fit), and 20 % faster
    # per step in the vmapped batches of bootstrap and fit_batch (measured with jaxprop bench).
    solver = optx.LevenbergMarquardt(rtol=config.rtol, atol=config.atol, linear_solver=lx.Normal(lx.Cholesky()))

    def fn(z, args):
        return _residual_vector(_build_model(_physical(z, config, phi), config.model), data, config, penalty)

    def one(start):
        sol = optx.least_squares(fn, solver, start, max_steps=config.max_steps, throw=False)
        r = fn(sol.value, None)
        ok = (sol.result == optx.RESULTS.successful) & jnp.all(jnp.isfinite(sol.value))
        return sol.value, jnp.sum(r**2), ok, sol.stats["num_steps"]

    return jax.vmap(one)(z0)


# ---------------------------------------------------------------------------------------------------------------
# Constraint checks after the solve
# ---------------------------------------------------------------------------------------------------------------


def constraint_margins(model: CoefficientModel) -> dict[str, float]:
    """Margins of the fit constraints, checked on a fine grid (>= 0 means satisfied):

    - `monotone_thrust`: min over beta of `g(beta) = 2 C_T cos - C_T' sin` (NOTES.md), with `worst_beta_deg`;
    - `monotone_torque`: the same for C_Q (reported, not required);
    - `passivity`: min over alpha of c_D (exact c_Dmin for the L-model, sampled otherwise);
    - `drag_order`: c_Dmax - c_Dmin (L-model);
    - `zero_order_deg`: beta(C_Q = 0) - beta(C_T = 0) in the first quadrant, degrees (> 0: thrust vanishes first).
    """
    mono = monotonicity(model, _CHECK_GRID)
    margins = {
        "monotone_thrust": mono["thrust_margin"],
        "worst_beta_deg": mono["thrust_worst_beta_deg"],
        "monotone_torque": mono["torque_margin"],
        "passivity": passivity(model, _CHECK_GRID)["min_drag_coefficient"],
    }
    if isinstance(model, LModel):
        margins["drag_order"] = float(model.cd_max - model.cd_min)
    facts = open_water_facts(model)
    margins["zero_order_deg"] = float(facts["beta_zero_torque_deg"] - facts["beta_zero_thrust_deg"])
    return margins


def _canonical(params: dict[str, float], model: str) -> dict[str, float]:
    """One representative of the parametrisation's symmetries: c_Lmax >= 0 and offsets in (-90, 90] deg.

    `c_Lmax sin 2(a - o)` is unchanged by (c_Lmax, o) -> (-c_Lmax, o + 90 deg), and both offsets have period
    180 deg in the formulas."""
    out = dict(params)
    if out["cl_max"] < 0:
        out["cl_max"] = -out["cl_max"]
        if model == "L":
            out["o_l"] = out["o_l"] + 0.5 * np.pi
        else:  # H has no offset: the sign flip is a different model, keep it
            out["cl_max"] = -out["cl_max"]
    for key in ("o_l", "o_d"):
        if key in out:
            out[key] = float(np.pi / 2 - np.mod(np.pi / 2 - out[key], np.pi))
    return out


# ---------------------------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass
class FitResult:
    """A fit: the model (None if its parameters are not a valid model), parameters (radians), metrics, success."""

    model: CoefficientModel | None
    params: dict[str, float]
    success: bool
    failures: list[str]
    metrics: dict[str, Any]
    config: FitConfig
    source: dict[str, Any]
    #: The bollard-pull correction of Remark 1, if applied (`with_bollard_correction`): factors and inputs.
    correction: dict[str, Any] | None = None

    @property
    def corrected_model(self) -> CoefficientModel | None:
        """The model with the bollard-pull correction applied (`ScaledModel`), or the model if there is none."""
        if self.model is None or self.correction is None:
            return self.model
        return ScaledModel(self.model, self.correction["thrust_factor"], self.correction["torque_factor"])

    def with_bollard_correction(
        self,
        diameter: float,
        n_max: float,
        thrust: float,
        torque: float | None = None,
        rho: float = 1025.0,
        handedness: Literal["right", "left"] = "right",
    ) -> FitResult:
        """This fit with the seed paper's Remark 1 applied: factors `(k_T, k_Q)` that scale C_T and C_Q so that a
        propeller of `diameter` (m) gives the manufacturer's bollard `thrust` (N) and `torque` (N m, optional) at
        `n_max` (rev/s, v_a = 0); see `bollard_correction`. The factors are written to the result file and applied
        by `load_fit`. The fitted parameters are unchanged."""
        if self.model is None:
            raise ValueError("with_bollard_correction: the fit has no valid model")
        k_t, k_q = bollard_correction(self.model, diameter, n_max, thrust, torque, rho=rho, handedness=handedness)
        correction = {
            "thrust_factor": k_t,
            "torque_factor": k_q,
            "diameter": float(diameter),
            "n_max": float(n_max),
            "thrust": float(thrust),
            "torque": None if torque is None else float(torque),
            "rho": float(rho),
            "handedness": handedness,
        }
        return dataclasses.replace(self, correction=correction)

    def report(self) -> str:
        """A readable report of the fit (what the CLI prints)."""
        m = self.metrics
        lines = [f"{'L' if self.config.model == 'L' else 'H'}-model fit to {self.source.get('source')}: "
                 f"{'converged, all constraints hold' if self.success else 'FAILED'}"]  # fmt: skip
        for f in self.failures:
            lines.append(f"  failure: {f}")
        lines.append("  parameters:")
        for k, v in self.params.items():
            extra = f"  ({math.degrees(v):.4f} deg)" if k in ANGLES else ""
            lines.append(f"    {k:<12} {v: .6f}{extra}")
        if "condition_number" in m:
            lines.append(f"  Jacobian condition number {m['condition_number']:.3g}")
            for name in m.get("unidentifiable", []):
                lines.append(f"    poorly identified: {name}")
        lo, hi = np.rad2deg(self.config.beta_range)
        lines.append(
            f"  beta window {lo:.0f}..{hi:.0f} deg:"
            f" rms C_T {m['rms_ct']:.4f} (max {m['max_ct']:.4f}), rms C_Q {m['rms_cq']:.5f} (max {m['max_cq']:.5f})"
        )
        lines.append(f"  {'':<16}{'model':>9}{'data':>9}{'diff':>9}")
        for key, label in (("eta_peak", "peak eta_0"), ("j_peak", "J(peak)"), ("j_zero_thrust", "J(K_T = 0)"),
                           ("j_zero_torque", "J(K_Q = 0)"), ("kt0", "K_T(0)"), ("kq0", "K_Q(0)")):  # fmt: skip
            a, b = m["model"][key], m["data"][key]
            lines.append(f"  {label:<16}{a:9.4f}{b:9.4f}{a - b:+9.4f}")
        c = m["constraints"]
        lines.append(
            f"  constraints: monotone thrust margin {c['monotone_thrust']:.4g}"
            f" (worst beta {c['worst_beta_deg']:.1f} deg), min c_D {c['passivity']:.4g},"
            f" thrust zero {c['zero_order_deg']:.2f} deg before torque zero"
        )
        lines.append(
            f"  solver: {m['starts_converged']}/{m['starts']} starts converged, {m['iterations']} iterations, "
            f"penalty weight {m['penalty_weight']:g}, {m['wall_time_s']:.2f} s"
        )
        if self.correction is not None:
            c = self.correction
            torque = "" if c["torque"] is None else f", Q = {c['torque']:g} N m"
            lines.append(
                f"  bollard correction (Remark 1): k_T = {c['thrust_factor']:.4f}, k_Q = {c['torque_factor']:.4f}"
                f" (T = {c['thrust']:g} N{torque} at n = {c['n_max']:g} rev/s, D = {c['diameter']:g} m,"
                f" rho = {c['rho']:g} kg/m^3)"
            )
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        params = dict(self.params)
        for k in ANGLES:
            if k in params:
                params[f"{k}_deg"] = math.degrees(params[k])
        import importlib.metadata as md

        versions = {}
        for pkg in ("jaxprop", "jax", "jaxlib", "optimistix", "equinox", "numpy"):
            try:
                versions[pkg] = md.version(pkg)
            except md.PackageNotFoundError:
                versions[pkg] = None
        return {
            "format": RESULT_FORMAT,
            "model": self.config.model,
            "success": self.success,
            "failures": self.failures,
            "params": params,
            "source": self.source,
            "config": self.config.to_json(),
            "metrics": self.metrics,
            **({} if self.correction is None else {"correction": self.correction}),
            "versions": versions,
        }


def _starts(data: FitData, config: FitConfig, phi: float, source_model: CoefficientModel | None) -> np.ndarray:
    """Starting points: Healey's approximation of the data (the paper's procedure) for the amplitudes, a small
    grid of offsets and minimum drags around it."""
    if source_model is not None:
        h = HModel.from_model(source_model, phi)
        cl, cd = float(h.cl_max), float(h.cd_max)
    else:
        # Rotate the samples into the lift/drag frame and take their largest magnitudes.
        c_l, c_d = (np.asarray(x) for x in thrust_torque_to_lift_drag(data.c_t, data.c_q, data.beta))
        cl = max(float(np.max(np.abs(c_l))), 0.1)
        cd = max(float(np.max(np.abs(c_d))), 0.2)
    offsets = np.deg2rad([-4.0, 0.0, 4.0])
    rows = []
    for o_l in offsets if config.model == "L" else [0.0]:
        for o_d in offsets if config.model == "L" else [0.0]:
            for cd_min in (0.01, 0.04) if config.model == "L" else [0.0]:
                p = {"cl_max": cl, "cd_min": cd_min, "cd_max": max(cd, cd_min + 0.05), "o_l": o_l, "o_d": o_d,
                     "pitch_angle": phi}  # fmt: skip
                p.update(config.fixed)
                rows.append(_unknowns(p, config))
    return np.unique(np.array(rows), axis=0)


def fit(
    source: Any,
    config: FitConfig | None = None,
    *,
    on_failure: Literal["raise", "return"] = "raise",
    **overrides: Any,
) -> FitResult:
    """Fit an L- (default) or H-model to `source` (see `fit_data` for what it may be).

    Keyword `overrides` replace fields of `config` (e.g. `fit("b4-70-pd1.4", model="H")`). Raises `FitError` if the
    solver does not converge from any start or a constraint is violated, unless `on_failure="return"`, which returns
    the result with `success=False` and the reasons in `failures`. Requires float64
    (`jax.config.update("jax_enable_x64", True)`).
    """
    if not jax.config.jax_enable_x64:
        raise RuntimeError("fit needs float64: call jax.config.update('jax_enable_x64', True) first")
    config = dataclasses.replace(config or FitConfig(), **overrides)
    start = time.perf_counter()
    data, info = fit_data(source, config)
    phi = config.fixed.get("pitch_angle", info["pitch_angle"])
    if phi is None:
        raise ValueError(
            "fit: the pitch angle is unknown: give pitch_angle (radians) or the data's pitch ratio (metadata "
            "'# pitch_ratio: <P/D>' in the file, or --pitch-ratio on the command line)"
        )
    z0 = jnp.asarray(_starts(data, config, phi, info.get("model")))

    def solve(z0, penalty):  # a batch of one
        return tuple(x[None] for x in _solve(z0[0], data, config, jnp.asarray(phi), jnp.asarray(penalty)))

    stage = _penalty_schedule(solve, z0[None], config, [float(phi)])[0]
    return _finish(stage, data, info, config, float(phi), start, on_failure)


def _penalty_schedule(solve, z0: jax.Array, config: FitConfig, phis: Sequence[float]) -> list[dict[str, Any]]:
    """The exterior-penalty schedule for a batch of B problems: solve at each penalty weight in turn (all B at
    once), warm-starting every problem from its best start, until its constraints hold. `solve(z0, penalty)` maps
    starts of shape (B, S, P) to unknowns (B, S, P), costs, success flags and step counts (B, S). Returns, per
    problem, its best unknowns, step count, start flags, penalty weight, total iterations and failures."""
    weights = _PENALTY_WEIGHTS if config.constrained else (0.0,)
    count = z0.shape[0]
    done: list[dict[str, Any] | None] = [None] * count
    iterations = np.zeros(count, dtype=int)
    for index, penalty in enumerate(weights):
        z, cost, ok, steps = (np.asarray(x) for x in solve(z0, penalty))
        rows = []
        for b in range(count):
            if done[b] is not None:  # solved again with the batch (shapes are shared), its result already kept
                rows.append(done[b]["z"])
                continue
            iterations[b] += int(steps[b].max())
            stage = {"penalty": penalty, "ok": ok[b], "failures": []}
            if not ok[b].any():
                i = int(np.argmin(cost[b]))
                stage["failures"] = [f"Levenberg-Marquardt did not converge from any of {ok[b].size} starts"]
            else:
                i = int(np.argmin(np.where(ok[b], cost[b], np.inf)))
            stage.update(z=z[b, i], steps=int(steps[b, i]))
            params = {k: float(v) for k, v in _physical(jnp.asarray(z[b, i]), config, phis[b]).items()}
            last = index == len(weights) - 1
            if stage["failures"] or last or (config.constrained and _feasible(params, config)):
                done[b] = stage
            rows.append(z[b, i])
        if all(d is not None for d in done):
            break
        z0 = jnp.asarray(np.stack(rows))[:, None, :]  # warm start with a stiffer penalty
    for b, stage in enumerate(done):
        stage["iterations"] = int(iterations[b])
    return done  # type: ignore[return-value]


def _finish(
    stage: dict[str, Any],
    data: FitData,
    info: dict[str, Any],
    config: FitConfig,
    phi: float,
    start: float,
    on_failure: str,
) -> FitResult:
    """A `FitResult` from the solver's best point: parameters, metrics, constraint and identifiability checks."""
    failures = list(stage["failures"])
    z_best, steps_best, ok_np = stage["z"], stage["steps"], stage["ok"]
    params = {k: float(v) for k, v in _physical(jnp.asarray(z_best), config, phi).items()}
    params = _canonical(params, config.model)
    order = PARAMETERS[config.model] + ("pitch_angle",)
    params = {k: params[k] for k in order}
    model = None
    try:
        model = _build_model({k: jnp.asarray(v) for k, v in params.items()}, config.model)
    except ValueError as error:
        failures.append(f"the fitted parameters are not a valid model: {error}")
    metrics: dict[str, Any] = {
        "starts": int(ok_np.size),
        "starts_converged": int(ok_np.sum()),
        "iterations": steps_best,
        "iterations_total": stage["iterations"],
        "penalty_weight": float(stage["penalty"]),
    }
    if model is not None:
        metrics.update(_metrics(model, data, info, config, params))
        failures.extend(_constraint_failures(metrics["constraints"], config))
        if metrics["unidentifiable"]:
            failures.append(
                "parameters not identifiable from these data (Jacobian condition number "
                f"{metrics['condition_number']:.3g}): {'; '.join(metrics['unidentifiable'])}. Fix some parameters "
                "(fixed=... / --fix), add data, or scale a published model with bollard_correction"
            )
    else:
        metrics.update(_empty_metrics(info))
    metrics["wall_time_s"] = time.perf_counter() - start
    source_doc = {k: v for k, v in info.items() if k not in ("facts", "description", "model")}
    result = FitResult(model, params, not failures, failures, metrics, config, source_doc)
    if failures and on_failure == "raise":
        raise FitError("fit failed: " + "; ".join(failures), result)
    return result


def _feasible(params: dict[str, float], config: FitConfig) -> bool:
    try:
        model = _build_model({k: jnp.asarray(v) for k, v in params.items()}, config.model)
    except ValueError:
        return False
    return not _constraint_failures(constraint_margins(model), config)


_TOL = 1e-10


def _constraint_failures(margins: dict[str, float], config: FitConfig) -> list[str]:
    if not config.constrained:
        return []
    out = []
    if margins["monotone_thrust"] < -_TOL:
        out.append(
            f"thrust not monotone in n: g(beta) = {margins['monotone_thrust']:.3g} < 0 at beta = "
            f"{margins['worst_beta_deg']:.1f} deg"
        )
    if margins["passivity"] < -_TOL:
        out.append(f"not passive: min c_D = {margins['passivity']:.3g} < 0")
    if margins.get("drag_order", 0.0) < -_TOL:
        out.append(f"c_Dmax < c_Dmin by {-margins['drag_order']:.3g}")
    zero = margins["zero_order_deg"]
    # The H-model's thrust and torque vanish together by construction (margin 0): it must only not be reversed.
    needed = 0.0 if config.model == "L" else -1e-6
    if not zero > needed:
        out.append(f"torque vanishes before thrust in the first quadrant (by {-zero:.3f} deg)")
    return out


def _metrics(model, data: FitData, info, config: FitConfig, params) -> dict[str, Any]:
    c_t, c_q = (np.asarray(x) for x in model.coefficients(data.beta))
    w_t, w_q = np.asarray(data.w_t) > 0, np.asarray(data.w_q) > 0
    e_t = (c_t - np.asarray(data.c_t))[w_t]
    e_q = (c_q - np.asarray(data.c_q))[w_q]
    model_facts = open_water_facts(model)
    keys = ("kt0", "kq0", "j_zero_thrust", "j_zero_torque", "eta_peak", "j_peak")
    out = {
        "rms_ct": float(np.sqrt(np.mean(e_t**2))) if e_t.size else float("nan"),
        "max_ct": float(np.max(np.abs(e_t))) if e_t.size else float("nan"),
        "rms_cq": float(np.sqrt(np.mean(e_q**2))) if e_q.size else float("nan"),
        "max_cq": float(np.max(np.abs(e_q))) if e_q.size else float("nan"),
        "model": {k: model_facts[k] for k in keys},
        "data": {k: info["facts"][k] for k in keys},
        "constraints": constraint_margins(model),
    }
    out["diff"] = {k: out["model"][k] - out["data"][k] for k in keys}
    out.update(_identifiability(data, config, params))
    return out


def _empty_metrics(info) -> dict[str, Any]:
    nan = float("nan")
    keys = ("kt0", "kq0", "j_zero_thrust", "j_zero_torque", "eta_peak", "j_peak")
    return {"rms_ct": nan, "max_ct": nan, "rms_cq": nan, "max_cq": nan, "model": dict.fromkeys(keys, nan),
            "data": {k: info["facts"][k] for k in keys}, "diff": dict.fromkeys(keys, nan),
            "constraints": {"monotone_thrust": nan, "worst_beta_deg": nan, "monotone_torque": nan, "passivity": nan,
                            "zero_order_deg": nan}}  # fmt: skip


@eqx.filter_jit
def _jacobian(x, fixed_values, data, config, free, fixed_names):
    """Jacobian and value of the residuals in the free physical parameters (no square-root parametrisation, no
    penalties); compiled once per configuration, with the fixed values (the pitch angle among them) traced."""

    def fn(v):
        params = {**dict(zip(fixed_names, fixed_values, strict=True)), **dict(zip(free, v, strict=True))}
        return residuals(params, data, config)

    return jax.jacfwd(fn)(x), fn(x)


def _identifiability(data: FitData, config: FitConfig, params: dict[str, float]) -> dict[str, Any]:
    """Condition number of the residual Jacobian in the free physical parameters, the parameter covariance
    `s^2 (J^T J)^-1` (s^2 the residual variance), and the names of poorly identified parameters (those that dominate
    the singular vector of a singular value below 1e-8 of the largest)."""
    free = list(config.free)
    x = jnp.asarray([params[k] for k in free])
    fixed_names = tuple(k for k in params if k not in free)
    fixed_values = jnp.asarray([params[k] for k in fixed_names])
    jac, r = (np.asarray(v) for v in _jacobian(x, fixed_values, data, config, tuple(free), fixed_names))
    _, s, vt = np.linalg.svd(jac, full_matrices=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    dof = max(r.size - len(free), 1)
    sigma2 = float(r @ r) / dof
    unidentifiable = []
    for value, vec in zip(s, vt, strict=True):
        if value <= _RANK_TOL * s[0]:
            unidentifiable.append(" + ".join(f"{c:+.2f} {n}" for c, n in zip(vec, free, strict=True) if abs(c) > 0.1))
    with np.errstate(all="ignore"):
        cov = sigma2 * np.linalg.pinv(jac.T @ jac)
    return {
        "condition_number": cond,
        "unidentifiable": unidentifiable,
        "std_errors": {n: float(np.sqrt(max(cov[i, i], 0.0))) for i, n in enumerate(free)},
        "covariance": cov.tolist(),
        "free_parameters": free,
    }


# ---------------------------------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------------------------------


def write_fit(result: FitResult, path: str | Path) -> None:
    """Write a fit result as JSON (format `jaxprop-fit-1`), atomically."""
    atomic_write_text(path, json.dumps(result.to_json(), indent=2, allow_nan=True) + "\n")


def load_fit(path: str | Path) -> CoefficientModel:
    """The model of a fit result file: an `LModel` or `HModel`, wrapped in a `ScaledModel` if the file carries a
    bollard-pull correction (`FitResult.with_bollard_correction`). Errors name the file and the field."""
    path = Path(path)
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"{path}: no such file") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise ValueError(f"{path}: not a fit result (invalid JSON: {error})") from None
    if not isinstance(doc, dict) or doc.get("format") != RESULT_FORMAT:
        raise ValueError(f"{path}: not a jaxprop fit result (field 'format' must be {RESULT_FORMAT!r})")
    kind = doc.get("model")
    if kind not in PARAMETERS:
        raise ValueError(f"{path}: field 'model' must be 'L' or 'H', got {kind!r}")
    params = doc.get("params")
    if not isinstance(params, dict):
        raise ValueError(f"{path}: field 'params' is missing")
    values = {}
    for name in PARAMETERS[kind] + ("pitch_angle",):
        value = params.get(name)
        if not isinstance(value, int | float) or not math.isfinite(value):
            raise ValueError(f"{path}: field 'params.{name}' must be a finite number, got {value!r}")
        values[name] = value
    if not doc.get("success", False):
        raise ValueError(f"{path}: the fit in this file failed ({'; '.join(doc.get('failures', []))})")
    model = _build_model(values, kind)
    correction = doc.get("correction")
    if correction is not None:
        factors = []
        for name in ("thrust_factor", "torque_factor"):
            value = correction.get(name) if isinstance(correction, dict) else None
            if not isinstance(value, int | float) or not (math.isfinite(value) and value > 0):
                raise ValueError(f"{path}: field 'correction.{name}' must be a finite number > 0, got {value!r}")
            factors.append(value)
        model = ScaledModel(model, *factors)
    return model


# ---------------------------------------------------------------------------------------------------------------
# Batches: bootstrap uncertainty
# ---------------------------------------------------------------------------------------------------------------


# One compiled solver for a batch of data sets (vmap over FitData), cached across calls.
_solve_batch = eqx.filter_jit(eqx.filter_vmap(_solve, in_axes=(None, 0, None, None, None)))


def bootstrap(
    source: Any, resamples: int = 100, config: FitConfig | None = None, seed: int = 0, **overrides: Any
) -> dict[str, Any]:
    """Parameter uncertainty by the bootstrap: `resamples` fits, all solved in one vmapped call, each to the data
    with its C_T/C_Q samples drawn with replacement (as multinomial weights, so that shapes stay fixed). The
    constraint penalty is that of the final weight of the full fit. Returns the full fit, the parameter samples of
    the converged resamples, their mean, standard deviation and 2.5/97.5 percentiles."""
    config = dataclasses.replace(config or FitConfig(), **overrides)
    full = fit(source, config)
    data, _ = fit_data(source, config)
    phi = full.params["pitch_angle"]
    rng = np.random.default_rng(seed)
    n = int(data.beta.size)
    counts = rng.multinomial(n, np.full(n, 1.0 / n), size=resamples).astype(float)
    z_full = _unknowns(full.params, dataclasses.replace(config, fixed={**config.fixed}))

    def with_weights(w):
        return eqx.tree_at(lambda d: (d.w_t, d.w_q), data, (data.w_t * w, data.w_q * w))

    batch = jax.vmap(with_weights)(jnp.asarray(counts))
    penalty = jnp.asarray(full.metrics["penalty_weight"])
    solve = eqx.filter_jit(
        eqx.filter_vmap(lambda d: _solve(jnp.asarray(z_full)[None, :], d, config, float(phi), penalty))
    )
    z, _, ok, _ = solve(batch)
    z = np.asarray(z)[:, 0, :]
    ok = np.asarray(ok)[:, 0]
    samples = {k: [] for k in config.free}
    for row in z[ok]:
        p = _canonical({k: float(v) for k, v in _physical(jnp.asarray(row), config, float(phi)).items()}, config.model)
        for k in config.free:
            samples[k].append(p[k])
    arrays = {k: np.array(v) for k, v in samples.items()}
    return {
        "fit": full,
        "converged": int(ok.sum()),
        "resamples": resamples,
        "samples": arrays,
        "mean": {k: float(v.mean()) for k, v in arrays.items()},
        "std": {k: float(v.std(ddof=1)) for k, v in arrays.items()},
        "percentiles": {k: (float(np.percentile(v, 2.5)), float(np.percentile(v, 97.5))) for k, v in arrays.items()},
    }


_solve_many = eqx.filter_jit(eqx.filter_vmap(_solve, in_axes=(0, 0, None, 0, None)))


def _pad(data: FitData, n_beta: int, n_j: int) -> FitData:
    """`data` padded to `n_beta` samples and `n_j` efficiency targets with switched-off (zero-weight), finite
    entries, so that data sets of different sizes stack into one batch."""

    def pad(x, n, fill):
        return jnp.concatenate([x, jnp.full(n - x.shape[0], fill, dtype=x.dtype)])

    nb, nj = n_beta, n_j
    return FitData(
        beta=pad(data.beta, nb, float(data.beta[0])),
        c_t=pad(data.c_t, nb, 0.0),
        c_q=pad(data.c_q, nb, 0.0),
        w_t=pad(data.w_t, nb, 0.0),
        w_q=pad(data.w_q, nb, 0.0),
        j=pad(data.j, nj, float(data.j[0])),
        eta=pad(data.eta, nj, 0.0),
        kq=pad(data.kq, nj, 1.0),
        w_eta=pad(data.w_eta, nj, 0.0),
    )


def fit_batch(
    sources: Sequence[Any],
    config: FitConfig | None = None,
    *,
    on_failure: Literal["raise", "return"] = "return",
    **overrides: Any,
) -> list[FitResult]:
    """Fit one model to each of many data sets, with all of them solved together: one vmapped Levenberg-Marquardt
    call (data sets x starts) per penalty stage, compiled once for the whole batch.

    Each result is what `fit(source, config)` gives for that source (the same starts, penalty schedule, constraint
    checks and identifiability report), to the solver's tolerance. Data sets of different sizes are padded with
    zero-weight samples. By default failed fits are returned flagged (`success=False`) rather than raised, so that
    one bad data set does not hide the others; `on_failure="raise"` raises on the first failure.
    """
    if not jax.config.jax_enable_x64:
        raise RuntimeError("fit_batch needs float64: call jax.config.update('jax_enable_x64', True) first")
    if len(sources) == 0:
        raise ValueError("fit_batch: sources is empty")
    config = dataclasses.replace(config or FitConfig(), **overrides)
    start = time.perf_counter()
    prepared = [fit_data(source, config) for source in sources]
    phis = []
    for (_, info), source in zip(prepared, sources, strict=True):
        phi = config.fixed.get("pitch_angle", info["pitch_angle"])
        if phi is None:
            raise ValueError(f"fit_batch: the pitch angle of source {source!r} is unknown: give pitch_angle")
        phis.append(float(phi))
    starts = [_starts(data, config, phi, info.get("model")) for (data, info), phi in zip(prepared, phis, strict=True)]
    n_starts = max(len(z) for z in starts)
    z0 = np.stack([np.concatenate([z, np.repeat(z[:1], n_starts - len(z), axis=0)]) for z in starts])
    n_beta = max(int(d.beta.shape[0]) for d, _ in prepared)
    n_j = max(int(d.j.shape[0]) for d, _ in prepared)
    batch = jax.tree.map(lambda *xs: jnp.stack(xs), *(_pad(d, n_beta, n_j) for d, _ in prepared))
    phi_array = jnp.asarray(phis)

    def solve(z0, penalty):
        return _solve_many(z0, batch, config, phi_array, jnp.asarray(penalty))

    stages = _penalty_schedule(solve, jnp.asarray(z0), config, phis)
    return [
        _finish(stage, data, info, config, phi, start, on_failure)
        for stage, (data, info), phi in zip(stages, prepared, phis, strict=True)
    ]


# ---------------------------------------------------------------------------------------------------------------
# Bollard-pull correction (the seed paper's Remark 1)
# ---------------------------------------------------------------------------------------------------------------


def bollard_correction(
    model: CoefficientModel,
    diameter: float,
    n_max: float,
    thrust: float,
    torque: float | None = None,
    rho: float = 1025.0,
    handedness: Literal["right", "left"] = "right",
) -> tuple[float, float]:
    """Correction factors `(k_T, k_Q)` that make `model` produce the manufacturer's bollard thrust `thrust` (N) and
    torque `torque` (N m) at the maximum shaft speed `n_max` (rev/s, signed: the ahead direction of `handedness`)
    and v_a = 0 (Häusler et al. 2013, Remark 1). `k_Q = 1` if no torque is given. Apply them with
    `ScaledModel(model, k_T, k_Q)`."""
    from .propeller import Propeller

    prop = Propeller(model, diameter, rho, handedness=handedness)
    t, q = (float(x) for x in prop.thrust_torque(n_max, 0.0))
    if t == 0 or (torque is not None and q == 0):
        raise ValueError("bollard_correction: the model gives zero bollard thrust or torque at n_max")
    k_t = thrust / t
    k_q = 1.0 if torque is None else torque / q
    if k_t <= 0 or k_q <= 0:
        raise ValueError(
            f"bollard_correction: the measured bollard values have the opposite sign of the model's "
            f"(model T = {t:.4g} N, Q = {q:.4g} N m at n = {n_max} rev/s); check n_max's sign and the handedness"
        )
    return k_t, k_q


# ---------------------------------------------------------------------------------------------------------------
# The quality bar of fits/README.md
# ---------------------------------------------------------------------------------------------------------------

#: Largest allowed |model - data| of each metric with default settings (issue "Constrained fitting", item 5).
QUALITY_BAR = {
    "eta_peak": 0.03,
    "j_peak": 0.05,
    "j_zero_thrust": 0.03,
    "j_zero_torque": 0.09,
    "rms_ct": 0.05,
    "rms_cq": 0.008,
}


def quality(result: FitResult) -> dict[str, dict[str, float | bool]]:
    """The fit against the quality bar: for each metric its value (a model - data difference, or an rms over the
    beta window), the limit, and whether it passes; plus the constraints (monotone thrust, passive, thrust zero
    before torque zero)."""
    m = result.metrics
    out: dict[str, dict[str, float | bool]] = {}
    for key, limit in QUALITY_BAR.items():
        value = m[key] if key.startswith("rms") else m["diff"][key]
        out[key] = {"value": float(value), "limit": limit, "pass": bool(abs(value) <= limit)}
    c = m["constraints"]
    for key, value in (("monotone_thrust", c["monotone_thrust"]), ("passive", c["passivity"]),
                       ("thrust_zero_first", c["zero_order_deg"])):  # fmt: skip
        out[key] = {"value": float(value), "limit": 0.0, "pass": bool(value > 0 or (key == "passive" and value == 0))}
    return out
