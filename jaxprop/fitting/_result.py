"""The fit result (typed, immutable) and its file format `jaxprop-fit-1` (docs/data-formats.md)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._core import JsonCodec, atomic_write_text, dumps_strict, encode, read_json
from ..data import Source
from ..models import CoefficientModel, ScaledModel
from ..propeller import bollard_correction
from ._config import FitConfig
from ._parametrisation import parametrisation, registered
from ._report import FOUR_QUADRANT_BAR, FitMetrics, FourQuadrantMetrics, four_quadrant_quality
from ._targets import Targets
from .prior import Posterior

# Why a fact can be missing, for the report's `-`.
_MISSING = {
    "j_zero_thrust": "never reaches K_T = 0",
    "j_zero_torque": "never reaches K_Q = 0",
    "eta_peak": "has no efficiency peak",
    "j_peak": "has no efficiency peak",
    "kt0": "has no J = 0 point",
    "kq0": "has no J = 0 point",
}

__all__ = ["RESULT_FORMAT", "BollardCorrection", "FitError", "FitResult", "load_fit", "write_fit"]

RESULT_FORMAT = "jaxprop-fit-1"
#: Largest file `load_fit` reads: a result is a few kB; a larger file is not one.
MAX_RESULT_BYTES = 16 * 2**20
#: The bollard correction factors k_T, k_Q accepted: a measurement 100 times off the model is a unit error.
FACTOR_RANGE = (1e-2, 1e2)
#: The largest magnitude of a parameter in a result file (angles: 4 pi rad = 720 deg).
MAX_PARAMETER = 1e6
MAX_ANGLE = 4 * math.pi


def _number_in(value: Any, limit: float) -> float | None:
    """`value` as a float if it is a JSON number (not a boolean) of magnitude <= `limit`, else None (a 400-digit
    integer included: it is refused, not converted)."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return None
    if isinstance(value, int) and value.bit_length() > 64:
        return None
    number = float(value)
    return number if math.isfinite(number) and abs(number) <= limit else None


class FitError(RuntimeError):
    """A fit that failed: not converged, a constraint violated, or below the quality gate. `.result` holds the
    `FitResult`."""

    def __init__(self, message: str, result: FitResult | None = None):
        super().__init__(message)
        self.result = result


@dataclasses.dataclass(frozen=True)
class BollardCorrection(JsonCodec):
    """The seed paper's Remark 1 applied to a fit: `thrust_factor` k_T and `torque_factor` k_Q scale C_T and C_Q so
    that a propeller of `diameter` (m) in water of density `rho` (kg/m^3) gives the measured bollard `thrust` (N) and
    `torque` (N m, or None: k_Q = 1) at shaft speed `n_max` (rev/s, v_a = 0)."""

    thrust_factor: float
    torque_factor: float
    diameter: float
    n_max: float
    thrust: float
    torque: float | None
    rho: float
    handedness: Literal["right", "left"] = "right"

    @classmethod
    def from_json(cls, doc: Any, where: str | None = None) -> BollardCorrection:
        """The codec's inverse with the ranges a correction must keep (factors within `FACTOR_RANGE`, sizes > 0),
        each error naming the field."""
        where = where or "correction"
        if not isinstance(doc, dict):
            raise ValueError(f"{where}: field 'correction' must be an object")
        values: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            value = doc.get(f.name, f.default if f.default is not dataclasses.MISSING else None)
            if f.name == "handedness":
                if value not in ("right", "left"):
                    raise ValueError(f"{where}: field 'correction.handedness' must be 'right' or 'left'")
            elif not (f.name == "torque" and value is None):
                number = _number_in(value, 1e12)
                if number is None:
                    raise ValueError(
                        f"{where}: field 'correction.{f.name}' must be a finite number of magnitude <= 1e12, got "
                        f"{str(value)[:40]}"
                    )
                if f.name in ("thrust_factor", "torque_factor", "diameter", "rho") and not number > 0:
                    raise ValueError(f"{where}: field 'correction.{f.name}' must be > 0, got {value!r}")
                low, high = FACTOR_RANGE
                if f.name in ("thrust_factor", "torque_factor") and not low <= number <= high:
                    raise ValueError(
                        f"{where}: field 'correction.{f.name}' must be from {low:g} to {high:g}, got {number:g}"
                    )
                value = number
            values[f.name] = value
        return cls(**values)


@dataclasses.dataclass(frozen=True)
class FitResult:
    """A fit.

    - `model`: the fitted coefficient model (None if the parameters are not a valid model).
    - `params`: physical parameters (radians), in the parametrisation's order, then `pitch_angle`.
    - `success`: converged, constraints hold and the quality gate passed; else `failures` says why.
    - `warnings`: things a user should know that do not fail the fit (parameters at a bound, efficiency reaching 1,
      data points outside the window).
    - `metrics`: `FitMetrics`; `config`: the `FitConfig`; `targets`: what the fit was fitted to (`Targets`: the
      resolved `source`, its facts, the pitch angle, the point counts), written under the key `source`.
    - `correction`: the bollard-pull correction of Remark 1 if applied (`with_bollard_correction`).
    - `uncertainty`: for a fit with a prior, its Laplace posterior (`Posterior`), written under that key.
    """

    model: CoefficientModel | None
    params: dict[str, float]
    success: bool
    failures: tuple[str, ...]
    metrics: FitMetrics
    config: FitConfig
    targets: Targets
    warnings: tuple[str, ...] = ()
    correction: BollardCorrection | None = None
    uncertainty: Posterior | None = None

    @property
    def source(self) -> Source:
        """The resolved source the model was fitted to."""
        return self.targets.source

    @property
    def corrected_model(self) -> CoefficientModel | None:
        """The model with the bollard-pull correction applied (`ScaledModel`), or the model if there is none."""
        if self.model is None or self.correction is None:
            return self.model
        return ScaledModel(self.model, self.correction.thrust_factor, self.correction.torque_factor)

    def with_bollard_correction(
        self,
        diameter: float,
        n_max: float,
        thrust: float,
        torque: float | None = None,
        rho: float = 1025.0,
        handedness: Literal["right", "left"] = "right",
    ) -> FitResult:
        """This fit with the seed paper's Remark 1 applied (see `jaxprop.bollard_correction`): the factors are
        written to the result file and applied by `load_fit`. The fitted parameters are unchanged."""
        if self.model is None:
            raise ValueError("with_bollard_correction: the fit has no valid model")
        k_t, k_q = bollard_correction(self.model, diameter, n_max, thrust, torque, rho=rho, handedness=handedness)
        low, high = FACTOR_RANGE
        for name, k in (("thrust", k_t), ("torque", k_q)):
            if not (math.isfinite(k) and low <= k <= high):
                raise ValueError(
                    f"with_bollard_correction: the measured bollard {name} is {k:.3g} times the model's at n = "
                    f"{n_max:g} rev/s, D = {diameter:g} m (accepted: {low:g} to {high:g}); check the units"
                )
        correction = BollardCorrection(
            k_t,
            k_q,
            float(diameter),
            float(n_max),
            float(thrust),
            None if torque is None else float(torque),
            float(rho),
            handedness,
        )
        return dataclasses.replace(self, correction=correction)

    def report(self) -> str:
        """A readable report of the fit (what the CLI prints). A number that is not determined is printed as `-`
        with the reason; each quantity is printed once; the four-quadrant bar's verdict and a legend of the
        model's parameters close it."""
        m = self.metrics
        p = parametrisation(self.config.model)
        verdict = "converged, all constraints hold" if self.success else "FAILED"
        lines = [f"{self.config.model}-model fit to {self.source.text}: {verdict}"]
        lines += [f"  failure: {f}" for f in self.failures]
        lines += [f"  warning: {w}" for w in self.warnings]
        if m.own_data is not None:  # the fit to the user's own data first: what they can check against their table
            lines.append(f"  {m.own_data.line()}")
        lines.append("  parameters:")
        for k, v in self.params.items():
            extra = f"  ({math.degrees(v):.4f} deg)" if k in (*p.angles, "pitch_angle") else ""
            lines.append(f"    {k:<12} {v: .6f}{extra}")
        if m.identifiability is not None:
            lines.append(f"  Jacobian condition number {_shown(m.condition_number, '.3g', 'singular')}")
            lines += [f"    poorly identified: {name}" for name in m.identifiability.unidentifiable]
        lines += _residual_lines(self.config, m)
        lines.append(f"  {'':<16}{'model':>9}{'data':>9}{'diff':>9}")
        diff = m.diff
        for key, label in (
            ("eta_peak", "peak eta_0"),
            ("j_peak", "J(peak)"),
            ("j_zero_thrust", "J(K_T = 0)"),
            ("j_zero_torque", "J(K_Q = 0)"),
            ("kt0", "K_T(0)"),
            ("kq0", "K_Q(0)"),
        ):
            mine, theirs = getattr(m.model, key), getattr(m.data, key)
            row = f"{_shown(mine, '9.4f')}{_shown(theirs, '9.4f')}{_shown(diff[key], '+9.4f')}"
            why = [
                f"{who} {_MISSING.get(key, 'not determined')}"
                for who, x in (("model", mine), ("data", theirs))
                if not math.isfinite(x)
            ]
            lines.append(f"  {label:<16}{row}" + (f"  ({'; '.join(why)})" if why else ""))
        lines += _four_quadrant_lines(m.four_quadrant)
        c = m.constraints
        lines.append(
            f"  constraints: monotone thrust margin {_shown(c.monotone_thrust, '.4g')} (worst beta "
            f"{_shown(c.worst_beta_deg, '.1f')} deg), min c_D {_shown(c.passivity, '.4g')}, thrust zero "
            f"{_shown(c.zero_order_deg, '.2f', 'a zero not reached')} deg before torque zero"
        )
        lines.append(
            f"  solver: {m.starts_converged}/{m.starts} starts converged, {m.iterations} iterations, "
            f"penalty weight {m.penalty_weight:g}, {_shown(m.wall_time_s, '.2f', 'not timed')} s"
        )
        if self.correction is not None:
            c = self.correction
            torque = "" if c.torque is None else f", Q = {c.torque:g} N m"
            lines.append(
                f"  bollard correction (Remark 1): k_T = {c.thrust_factor:.4f}, k_Q = {c.torque_factor:.4f}"
                f" (T = {c.thrust:g} N{torque} at n = {c.n_max:g} rev/s, D = {c.diameter:g} m, rho = {c.rho:g} kg/m^3)"
            )
        lines.append(_bar_line(self))
        lines.append(f"  legend: {p.legend}")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        params = dict(self.params)
        for k in (*parametrisation(self.config.model).angles, "pitch_angle"):
            if k in params:
                params[f"{k}_deg"] = math.degrees(params[k])
        import importlib.metadata as md

        versions = {}
        for pkg in ("jaxprop", "jax", "jaxlib", "optimistix", "equinox", "numpy"):
            try:
                versions[pkg] = md.version(pkg)
            except md.PackageNotFoundError:
                versions[pkg] = None
        # The file format's layout (`jaxprop-fit-1`), each part through the codec (non-finite numbers as null).
        return encode(
            {
                "format": RESULT_FORMAT,
                "model": self.config.model,
                "success": self.success,
                "failures": self.failures,
                "warnings": self.warnings,
                "params": params,
                "source": self.targets,
                "config": self.config,
                "metrics": self.metrics,
                **({} if self.correction is None else {"correction": self.correction}),
                **({} if self.uncertainty is None else {"uncertainty": self.uncertainty}),
                "versions": versions,
            }
        )


def write_fit(result: FitResult, path: str | Path) -> Path:
    """Write a fit result as JSON (format `jaxprop-fit-1`), atomically; non-finite numbers are written as null."""
    return atomic_write_text(path, dumps_strict(result.to_json()))


def load_fit(path: str | Path) -> CoefficientModel:
    """The model of a fit result file, wrapped in a `ScaledModel` if the file carries a bollard-pull correction
    (`load_fit_with_uncertainty` gives its posterior too)."""
    return load_fit_with_uncertainty(path)[0]


def _read_model(path: Path, doc: Any) -> CoefficientModel:
    """The model of the result document `doc` (read from `path`) before its correction.

    Reading is strict: `format` must be `jaxprop-fit-1`, `model` a registered kind whose parameters are all present
    (and no parameters of another kind), every parameter a finite number (not a boolean), `success` the boolean
    true. Errors name the file and the field."""
    if not isinstance(doc, dict) or doc.get("format") != RESULT_FORMAT:
        raise ValueError(f"{path}: not a jaxprop fit result (field 'format' must be {RESULT_FORMAT!r})")
    kind = doc.get("model")
    if kind not in registered():
        raise ValueError(f"{path}: field 'model' must be one of {', '.join(registered())}, got {kind!r}")
    p = parametrisation(kind)
    params = doc.get("params")
    if not isinstance(params, dict):
        raise ValueError(f"{path}: field 'params' is missing or not an object")
    expected = (*p.names, "pitch_angle")
    known = {*expected, *(f"{k}_deg" for k in (*p.angles, "pitch_angle"))}
    foreign = sorted(set(params) - known)
    if foreign:
        raise ValueError(
            f"{path}: field 'params' holds {', '.join(foreign)}, which the {kind}-model does not have "
            f"(expected {', '.join(expected)}); was 'model' changed?"
        )
    values = {}
    for name in expected:
        value = params.get(name)
        limit = MAX_ANGLE if name in (*p.angles, "pitch_angle") else MAX_PARAMETER
        number = _number_in(value, limit)
        if number is None:
            raise ValueError(
                f"{path}: field 'params.{name}' must be a finite number of magnitude <= {limit:.6g}"
                f"{' rad' if limit == MAX_ANGLE else ''}, got {str(value)[:40]}"
            )
        values[name] = number
    success = doc.get("success")
    if not isinstance(success, bool):
        raise ValueError(f"{path}: field 'success' must be true or false, got {success!r}")
    if not success:
        failures = doc.get("failures")
        why = "; ".join(str(f) for f in failures) if isinstance(failures, list) else "no reason given"
        raise ValueError(f"{path}: the fit in this file failed ({why})")
    try:
        model = p.build(values)
    except ValueError as error:
        raise ValueError(f"{path}: field 'params' is not a valid {kind}-model: {error}") from None
    return model


def load_fit_with_uncertainty(path: str | Path) -> tuple[CoefficientModel, Posterior | None]:
    """`(model, posterior)` of a fit result file: the model as `load_fit` reads it, and the `Posterior` of a prior
    fit (None without one, and for a file with a bollard correction: its posterior is the uncorrected model's)."""
    path = Path(path)
    doc = read_json(path, MAX_RESULT_BYTES, "a fit result")  # read once: what is checked is what is used
    model = _read_model(path, doc)
    posterior = None
    if doc.get("uncertainty") is not None:
        posterior = Posterior.from_json(doc["uncertainty"], f"{path}: field 'uncertainty'")
    if doc.get("correction") is not None:
        c = BollardCorrection.from_json(doc["correction"], str(path))
        return ScaledModel(model, c.thrust_factor, c.torque_factor), None
    return model, posterior


def _shown(value: float, spec: str, why: str = "") -> str:
    """`value` formatted by `spec`, or `-` (right-aligned to the spec's width, with `why` in parentheses) if it is
    not a finite number: a report never prints `nan`."""
    if math.isfinite(value):
        return format(value, spec)
    width = "".join(ch for ch in spec.split(".")[0] if ch.isdigit())
    dash = format("-", f">{width}") if width else "-"
    return f"{dash} ({why})" if why else dash


def _residual_lines(config: FitConfig, m: FitMetrics) -> list[str]:
    """The residual windows and, unless the four-quadrant table prints the same quantity (a fit window of exactly
    0..50 deg without anchors is that table's "0..50 deg" row), their rms errors."""
    windows = ", ".join(
        f"{np.rad2deg(lo):.0f}..{np.rad2deg(hi):.0f} deg" + (f" x{w:g}" if w != 1 else "")
        for lo, hi, w in config.residual_windows
    )
    anchors = ", ".join(f"{np.rad2deg(b):.0f} deg x{w:g}" for b, w in config.residual_anchors)
    windows += f"; anchors {anchors}" if anchors else ""
    dropped = f", {m.dropped} data points outside left out" if m.dropped else ""
    head = f"  residuals {windows} ({m.points} points{dropped})"
    primary = (
        m.four_quadrant is not None
        and not config.residual_anchors
        and len(config.residual_windows) == 1
        and abs(config.residual_windows[0][0]) < 1e-9
        and abs(config.residual_windows[0][1] - math.radians(50.0)) < 1e-9
    )
    if primary:
        return [f"{head}: errors over 0..50 deg in the four-quadrant table below"]
    no_t, no_q = "no C_T data in the windows", "no C_Q data in the windows"
    return [
        f"{head}: rms C_T {_shown(m.rms_ct, '.4f', no_t)} (max {_shown(m.max_ct, '.4f')}), "
        f"rms C_Q {_shown(m.rms_cq, '.5f', no_q)} (max {_shown(m.max_cq, '.5f')})"
    ]


def _four_quadrant_lines(fq: FourQuadrantMetrics | None) -> list[str]:
    if fq is None:
        return []
    names = ("Q1 ahead", "Q2 crash back", "Q3 back", "Q4 crash ahead", "full circle", "0..50 deg")
    lines = [f"  four quadrants{'' if fq.validated else ' (' + fq.note + ')'}:"]
    for name, q in zip(names, (*fq.quadrants, fq.full_circle, fq.primary), strict=True):
        if q.points:
            lines.append(
                f"    {name:<15} rms C_T {_shown(q.rms_ct, '.4f', 'no C_T data')} (max "
                f"{_shown(q.max_ct, '.4f')}), rms C_Q {_shown(q.rms_cq, '.5f', 'no C_Q data')} (max "
                f"{_shown(q.max_cq, '.5f')})"
            )

    def pct(value: float, where: str) -> str:
        return f"{value:+.1f} %" if math.isfinite(value) else f"- (no data point at {where} or it is 0)"

    ahead = (
        f"thrust {pct(fq.bollard_ahead_thrust_pct, 'beta = 0')}, torque {pct(fq.bollard_ahead_torque_pct, 'beta = 0')}"
    )
    astern = (
        f"thrust {pct(fq.bollard_astern_thrust_pct, 'beta = 180 deg')}, "
        f"torque {pct(fq.bollard_astern_torque_pct, 'beta = 180 deg')}"
    )
    lines.append(f"    bollard ahead (beta = 0): {ahead}; astern (beta = 180 deg): {astern}")
    return lines


def _bar_line(result: FitResult) -> str:
    """ "four-quadrant bar: met" or "not met: " with the items that miss (fits/README.md, "Quality bar")."""
    if result.metrics.four_quadrant is None:
        return "  four-quadrant bar: not determined (the result holds no four-quadrant metrics)"
    items = four_quadrant_quality(result)
    missed = []
    for key, item in items.items():
        if item.passed:
            continue
        limit = FOUR_QUADRANT_BAR.get(key)
        if not math.isfinite(item.value):
            missed.append(f"{key} not determined")
        elif limit is None:
            missed.append(f"{key} {item.value:.3g} (needs > 0)")
        else:
            missed.append(f"{key} {item.value:+.3g} (limit +-{limit:g})")
    return "  four-quadrant bar: met" if not missed else f"  four-quadrant bar: not met: {', '.join(missed)}"
