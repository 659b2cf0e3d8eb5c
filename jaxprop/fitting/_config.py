"""Fit settings: the user-facing `FitConfig`, and the traced `Settings` that the compiled solver receives.

Only what changes the shapes or the structure of the problem is static (the model kind, which parameters are free,
whether the problem is constrained, the step limit); weights, tolerances, fixed values and the pitch angle are traced
array leaves, so that changing them does not recompile the solver.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import equinox as eqx
import jax
import numpy as np

from .._core import JsonCodec
from ._parametrisation import Parametrisation, parametrisation, registered

__all__ = ["FitConfig", "Settings"]

#: |phi| below 89 deg (P/D < 180): beyond, the blade section is edge-on to the flow and no fit means anything.
_MAX_PITCH = math.radians(89.0)


#: The most residual points a config may ask for (windows x samples + anchors): beyond, the Jacobian of every start
#: would not fit in memory (200 windows of 100,000 samples asked for 139 GB).
MAX_RESIDUAL_POINTS = 200_000
#: Angles of windows and anchors: within +-720 deg (as the command line's flags), in radians.
MAX_ANGLE = 4 * math.pi


def _is_real(value: Any) -> bool:
    # bool is an int subclass: "constrained": true must not pass as a number, nor 1 as a boolean. NumPy's scalars
    # (np.float32(0.3)) are numbers; complex ones are not real.
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool | np.bool_)


def _real(name: str, value: Any, low: float | None = None, high: float | None = None, strict_low: bool = False):
    if not _is_real(value):
        raise ValueError(f"FitConfig: {name} must be a finite number, got {str(value)[:60]!r}")
    try:
        value = float(value)
    except OverflowError:
        raise ValueError(
            f"FitConfig: {name} must be a finite number, got an integer of {value.bit_length()} bits"
        ) from None
    if not math.isfinite(value):
        raise ValueError(f"FitConfig: {name} must be a finite number, got {value!r}")
    if low is not None and (value <= low if strict_low else value < low):
        raise ValueError(f"FitConfig: {name} must be {'>' if strict_low else '>='} {low:g}, got {value!r}")
    if high is not None and value > high:
        raise ValueError(f"FitConfig: {name} must be <= {high:g}, got {value!r}")
    return float(value)


def _whole(name: str, value: Any, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise ValueError(f"FitConfig: {name} must be a whole number from {low} to {high}, got {value!r}")
    return value


def _boolean(name: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise ValueError(f"FitConfig: {name} must be true or false, got {value!r}")
    return value


@dataclasses.dataclass(frozen=True)
class FitConfig(JsonCodec):
    """Settings of a fit (all angles in radians). Defaults are those of the quality bar in fits/README.md.

    - `model`: the model kind, a key of the parametrisation registry: "L" (five parameters) or "H" (c_Lmax, c_Dmax).
    - `pitch_angle`: phi; None takes it from the data's P/D (eq. 6, docs/derivations.md).
    - `beta_range`: the window of the C_T, C_Q residuals, default (0, 50 deg).
    - `thrust_weight`, `torque_weight`: weights of the C_T and (2/0.7) C_Q residuals.
    - `efficiency_weight`: weight of the efficiency-shape residuals (0 switches them off); None takes the model's
      default (1.25 for L; 0 for H, whose efficiency reaches 1 at zero thrust by construction; 0.25 for the
      harmonic model).
    - `efficiency_points`: number of J points from 0 to 0.98 J(K_T = 0) of the data.
    - `constrained`: False gives the plain least-squares problem (no penalties, parameters used as they are).
    - `fixed`: parameters held at given values, e.g. `{"cd_min": 0.02}`.
    - `fit_pitch_angle`: fit phi too; needs one of o_l, o_d in `fixed` (the phi/offset redundancy of
      docs/derivations.md).
    - `samples`: residual points in each beta window for model sources (Fourier series, polynomials).
    - `windows`: residual windows `(lo, hi, weight)` (radians), any number, the full circle included; None takes
      the model's default: `beta_range` at weight 1 for L and H (the paper's fit), the full circle plus 0-50 deg at
      weight 5 for the harmonic model. A model source is sampled `samples` times in each window (overlaps add up);
      a data point counts once, with the largest weight of the windows that hold it.
    - `quadrant_weights`: factors of the residual weights in the four quadrants (ahead, crash back, back, crash
      ahead: beta in [0, 90), [90, 180), [180, 270), [270, 360) deg).
    - `anchors`: extra residual points `(beta, weight)` (radians), e.g. bollard ahead (0) and astern (pi); None takes
      the model's default (none for L and H, both bollard points at weight 3000 for the harmonic model). At an
      anchor thrust and torque count by their relative errors alike. For data, the samples at an anchor's angle
      count again with its weight.
    - `max_steps`: Levenberg-Marquardt steps per start; `rtol`, `atol`: its tolerances.

    Every value is checked at construction: numbers must be finite real numbers in range (a boolean is not a
    number), flags must be booleans.
    """

    model: str = "L"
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
    windows: tuple[tuple[float, float, float], ...] | None = None
    quadrant_weights: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    anchors: tuple[tuple[float, float], ...] | None = None
    max_steps: int = 500
    rtol: float = 1e-10
    atol: float = 1e-10

    def __post_init__(self):
        if self.model not in registered():
            raise ValueError(f"FitConfig: model must be one of {', '.join(registered())}, got {self.model!r}")
        p = self.parametrisation
        if self.pitch_angle is not None:
            object.__setattr__(self, "pitch_angle", _real("pitch_angle", self.pitch_angle, -_MAX_PITCH, _MAX_PITCH))
        if not isinstance(self.beta_range, tuple | list) or len(self.beta_range) != 2:
            raise ValueError(f"FitConfig: beta_range must be two angles (lo, hi), got {self.beta_range!r}")
        lo, hi = (_real("beta_range", x) for x in self.beta_range)
        if not (lo < hi <= lo + 2 * np.pi):
            raise ValueError(f"FitConfig: beta_range must have lo < hi <= lo + 2 pi, got {self.beta_range}")
        object.__setattr__(self, "beta_range", (lo, hi))
        for key in ("thrust_weight", "torque_weight"):
            object.__setattr__(self, key, _real(key, getattr(self, key), 0.0, 1e6))
        if self.efficiency_weight is not None:
            object.__setattr__(self, "efficiency_weight", _real("efficiency_weight", self.efficiency_weight, 0.0, 1e6))
        _whole("efficiency_points", self.efficiency_points, 2, 10_000)
        _whole("samples", self.samples, 5, 100_000)
        _whole("max_steps", self.max_steps, 1, 100_000)
        if self.windows is not None:
            object.__setattr__(self, "windows", _windows(self.windows))
        object.__setattr__(self, "quadrant_weights", _weights("quadrant_weights", self.quadrant_weights, 4))
        if self.anchors is not None:
            object.__setattr__(self, "anchors", _anchors(self.anchors))
        for key in ("rtol", "atol"):
            object.__setattr__(self, key, _real(key, getattr(self, key), 0.0, 1.0, strict_low=True))
        _boolean("constrained", self.constrained)
        _boolean("fit_pitch_angle", self.fit_pitch_angle)
        if not isinstance(self.fixed, dict):
            raise ValueError(f"FitConfig: fixed must be a mapping of parameter names to values, got {self.fixed!r}")
        names = (*p.names, "pitch_angle")
        for key, value in self.fixed.items():
            if key not in names:
                raise ValueError(f"FitConfig: fixed parameter {key!r} is not one of {', '.join(names)}")
            _real(f"fixed parameter {key!r}", value)
        object.__setattr__(self, "fixed", {k: float(v) for k, v in self.fixed.items()})
        if self.fit_pitch_angle:
            p.check_pitch_angle_fit(self.fixed)
        if all(name in self.fixed for name in p.names) and not self.fit_pitch_angle:
            raise ValueError(
                f"FitConfig: every parameter of the {p.kind}-model is fixed ({', '.join(p.names)}): nothing is left "
                "to fit; leave at least one free"
            )
        points = len(self.residual_windows) * self.samples + len(self.residual_anchors)
        if points > MAX_RESIDUAL_POINTS:
            raise ValueError(
                f"FitConfig: {len(self.residual_windows)} windows of {self.samples} samples ask for {points:,} "
                f"residual points, more than {MAX_RESIDUAL_POINTS:,} (the memory of a fit grows with them); use "
                "fewer windows or samples"
            )

    @property
    def residual_windows(self) -> tuple[tuple[float, float, float], ...]:
        """The windows in force: `windows`, or the model's default (see the class docstring)."""
        if self.windows is not None:
            return self.windows
        default = self.parametrisation.default_windows
        return default if default is not None else ((self.beta_range[0], self.beta_range[1], 1.0),)

    @property
    def residual_anchors(self) -> tuple[tuple[float, float], ...]:
        """The anchors in force: `anchors`, or the model's default."""
        return self.anchors if self.anchors is not None else self.parametrisation.default_anchors

    def __hash__(self) -> int:
        values = tuple(getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "fixed")
        return hash((values, tuple(sorted(self.fixed.items()))))

    @property
    def parametrisation(self) -> Parametrisation:
        """The model's parametrisation object (unknowns, transforms, starts, physical parameters)."""
        return parametrisation(self.model)

    @property
    def eta_weight(self) -> float:
        """The efficiency weight in force: `efficiency_weight`, or the model's default if that is None."""
        if self.efficiency_weight is None:
            return self.parametrisation.default_efficiency_weight
        return float(self.efficiency_weight)

    @property
    def free(self) -> tuple[str, ...]:
        """Names of the fitted parameters, in order."""
        names = (*self.parametrisation.names, *(("pitch_angle",) if self.fit_pitch_angle else ()))
        return tuple(n for n in names if n not in self.fixed)

    def settings(self, phi: float) -> Settings:
        """The traced settings of the solver for pitch angle `phi` (radians)."""
        fixed_names = tuple(self.fixed)
        return Settings(
            kind=self.model,
            free=self.free,
            fixed_names=fixed_names,
            constrained=self.constrained,
            max_steps=self.max_steps,
            # NumPy leaves: creating them compiles nothing; jit converts them on the way in.
            thrust_weight=np.asarray(self.thrust_weight, dtype=float),
            torque_weight=np.asarray(self.torque_weight, dtype=float),
            eta_weight=np.asarray(self.eta_weight, dtype=float),
            fixed_values=np.asarray([self.fixed[k] for k in fixed_names], dtype=float).reshape(len(fixed_names)),
            phi=np.asarray(phi, dtype=float),
            rtol=np.asarray(self.rtol, dtype=float),
            atol=np.asarray(self.atol, dtype=float),
        )

    json_computed = ("beta_range_deg", "pitch_angle_deg", "windows_deg", "anchors_deg")

    def json_extra(self) -> dict[str, Any]:
        """The angles in degrees too, after the fields (for a reader; `from_json` takes either, and checks that
        both agree)."""
        out: dict[str, Any] = {"beta_range_deg": [math.degrees(x) for x in self.beta_range]}
        if self.windows is not None:
            out["windows_deg"] = [[math.degrees(lo), math.degrees(hi), w] for lo, hi, w in self.windows]
        if self.anchors is not None:
            out["anchors_deg"] = [[math.degrees(b), w] for b, w in self.anchors]
        if self.pitch_angle is not None:
            out["pitch_angle_deg"] = math.degrees(self.pitch_angle)
        return out

    @classmethod
    def from_json(cls, doc: Any, where: str | None = None) -> FitConfig:
        """A config from its JSON form (`to_json`). Degree fields (`beta_range_deg`, `pitch_angle_deg`) may stand
        instead of, or beside, the radian ones; beside them they must agree. Errors name `where` (default "fit
        config") and the field."""
        where = where or "fit config"
        if not isinstance(doc, dict):
            raise ValueError(f"{where}: expected a JSON object of settings, got {type(doc).__name__}")
        fields = {f.name for f in dataclasses.fields(cls)}
        unknown = set(doc) - fields - {"beta_range_deg", "pitch_angle_deg", "windows_deg", "anchors_deg"}
        if unknown:
            raise ValueError(
                f"{where}: unknown field(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(fields))})"
            )
        kwargs = {k: v for k, v in doc.items() if k in fields}
        for name, degrees in (("beta_range", "beta_range_deg"), ("pitch_angle", "pitch_angle_deg")):
            if degrees not in doc or doc[degrees] is None:
                continue
            value = doc[degrees]
            try:
                radians = [math.radians(_real(degrees, x)) for x in value] if name == "beta_range" else None
                radians = radians if radians is not None else math.radians(_real(degrees, value))
            except TypeError:
                raise ValueError(f"{where}: field {degrees!r} has the wrong shape: {value!r}") from None
            if kwargs.get(name) is not None and not np.allclose(kwargs[name], radians, rtol=0, atol=1e-9):
                raise ValueError(f"{where}: fields {name!r} and {degrees!r} disagree ({kwargs[name]} rad, {value} deg)")
            kwargs[name] = radians
        for name, degrees, angles in (("windows", "windows_deg", (0, 1)), ("anchors", "anchors_deg", (0,))):
            if doc.get(degrees) is None:
                continue
            rows = doc[degrees]
            if not isinstance(rows, list) or not all(isinstance(r, list) for r in rows):
                raise ValueError(f"{where}: field {degrees!r} must be a list of lists, got {rows!r}")
            converted = [[math.radians(_real(degrees, x)) if i in angles else x for i, x in enumerate(r)] for r in rows]
            given = kwargs.get(name)
            if given is not None and not np.allclose(np.asarray(given, float), np.asarray(converted, float), atol=1e-9):
                raise ValueError(f"{where}: fields {name!r} and {degrees!r} disagree")
            kwargs[name] = converted
        for name in ("beta_range", "quadrant_weights"):
            if isinstance(kwargs.get(name), list):
                kwargs[name] = tuple(kwargs[name])
        try:
            return cls(**kwargs)
        except ValueError as error:
            raise ValueError(f"{where}: {str(error).removeprefix('FitConfig: ')}") from None


def _weights(name: str, values: Any, count: int) -> tuple[float, ...]:
    if not isinstance(values, tuple | list) or len(values) != count:
        raise ValueError(f"FitConfig: {name} must be {count} numbers, got {values!r}")
    return tuple(_real(name, v, 0.0, 1e6) for v in values)


def _windows(windows: Any) -> tuple[tuple[float, float, float], ...]:
    if not isinstance(windows, tuple | list) or not windows:
        raise ValueError(f"FitConfig: windows must be a non-empty list of (lo, hi, weight), got {windows!r}")
    out = []
    for w in windows:
        if not isinstance(w, tuple | list) or len(w) != 3:
            raise ValueError(f"FitConfig: each window must be (lo, hi, weight) in radians, got {w!r}")
        lo, hi = _real("window lo", w[0], -MAX_ANGLE, MAX_ANGLE), _real("window hi", w[1], -MAX_ANGLE, MAX_ANGLE)
        if not (lo < hi <= lo + 2 * np.pi + 1e-12):
            raise ValueError(f"FitConfig: a window must have lo < hi <= lo + 2 pi, got {w!r}")
        out.append((lo, hi, _real("window weight", w[2], 0.0, 1e6)))
    return tuple(out)


def _anchors(anchors: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(anchors, tuple | list):
        raise ValueError(f"FitConfig: anchors must be a list of (beta, weight), got {anchors!r}")
    out = []
    for a in anchors:
        if not isinstance(a, tuple | list) or len(a) != 2:
            raise ValueError(f"FitConfig: each anchor must be (beta, weight) in radians, got {a!r}")
        out.append((_real("anchor beta", a[0], -MAX_ANGLE, MAX_ANGLE), _real("anchor weight", a[1], 0.0, 1e6)))
    return tuple(out)


class Settings(eqx.Module):
    """What the compiled solver sees of a `FitConfig`: static structure and traced values.

    Static (a change recompiles): `kind`, `free` (names of the unknowns), `fixed_names`, `constrained`,
    `max_steps`. Traced (a change does not): the weights, the fixed values, the pitch angle `phi` (radians) and the
    solver tolerances, scalars but `fixed_values` (one per name of `fixed_names`); NumPy arrays as `FitConfig.settings`
    builds them, JAX arrays inside the solver.
    """

    kind: str = eqx.field(static=True)
    free: tuple[str, ...] = eqx.field(static=True)
    fixed_names: tuple[str, ...] = eqx.field(static=True)
    constrained: bool = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)
    thrust_weight: jax.Array | np.ndarray
    torque_weight: jax.Array | np.ndarray
    eta_weight: jax.Array | np.ndarray
    fixed_values: jax.Array | np.ndarray
    phi: jax.Array | np.ndarray
    rtol: jax.Array | np.ndarray
    atol: jax.Array | np.ndarray

    @property
    def parametrisation(self) -> Parametrisation:
        return parametrisation(self.kind)

    def physical(self, z: Any) -> dict[str, Any]:
        """Physical parameters (radians) from the solver's unknowns `z` (the order of `free`)."""
        fixed = {k: self.fixed_values[i] for i, k in enumerate(self.fixed_names)}
        fixed.setdefault("pitch_angle", self.phi)
        values = {k: z[i] for i, k in enumerate(self.free)}
        return self.parametrisation.physical(values, fixed, self.constrained)
