"""Open-water (first-quadrant) view of a four-quadrant model, efficiency over all quadrants, momentum theory.

`J = v_a / (n D) = 0.7 pi tan(beta)`, `K_T = T / (rho n^2 D^4) = (pi/8) C_T (J^2 + 0.49 pi^2)`, K_Q likewise with
D^5, `eta_0 = J K_T / (2 pi K_Q)`. Each J is reached by two advance angles, beta (n > 0) and beta + pi (n < 0): the
"double cover" of the seed paper's Fig. 5.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ._checks import check_finite, concrete_value
from ._conventions import BLADE_SPEED_FACTOR
from ._io import strict_json_value
from ._numerics import parabolic_vertex, safe_ratio, zero_crossings
from .coefficients import CoefficientModel
from .kinematics import angle_from_advance_ratio

__all__ = [
    "BSeriesPolynomial",
    "KaNozzlePolynomial",
    "OpenWaterExtension",
    "OpenWaterFacts",
    "OpenWaterPolynomial",
    "OpenWaterRangeError",
    "coefficient_scale",
    "efficiency_from_angle",
    "four_quadrant_efficiency",
    "ideal_efficiency",
    "momentum_thrust_coefficient",
    "open_water",
    "open_water_facts",
    "table_facts",
    "thrust_loading",
]

Array = jnp.ndarray


def coefficient_scale(J: ArrayLike) -> Array:
    """`(pi/8) (J^2 + 0.49 pi^2)`: the factor taking C_T, C_Q to K_T, K_Q at advance ratio J."""
    J = jnp.asarray(J)
    return (jnp.pi / 8.0) * (J * J + BLADE_SPEED_FACTOR**2)


def open_water(model: CoefficientModel, J: ArrayLike) -> tuple[Array, Array, Array]:
    """First-quadrant open-water characteristics `(K_T, K_Q, eta_0)` at advance ratios J >= 0.

    `eta_0 = J K_T / (2 pi K_Q)`; where K_Q = 0 it is `+-inf` (sign of J K_T), or 0 if J K_T = 0 too.

    **Arguments:**

    - `model`: any `CoefficientModel`.
    - `J`: advance ratio(s), >= 0 (a negative concrete J raises a ValueError; see `four_quadrant_efficiency`
      for the other quadrants).
    """
    value = concrete_value(J)
    if value is not None and (value < 0).any():
        raise ValueError(f"open_water: J must be >= 0 (first quadrant), got min {value.min()}")
    J = jnp.asarray(J)
    # beta = atan(J / 0.7 pi): cos and sin by algebra, beta in [0, pi/2).
    hyp = jnp.sqrt(J * J + BLADE_SPEED_FACTOR**2)
    c_t, c_q = model.coefficients_cs(BLADE_SPEED_FACTOR / hyp, J / hyp)
    scale = coefficient_scale(J)
    k_t = scale * c_t
    k_q = scale * c_q
    return k_t, k_q, safe_ratio(J * k_t, 2.0 * jnp.pi * k_q)


def efficiency_from_angle(model: CoefficientModel, beta: ArrayLike) -> Array:
    """Four-quadrant efficiency `eta = T v_a / (Q omega) = 0.35 tan(beta) C_T / C_Q` at advance angle beta.

    Equal to `J C_T / (2 pi C_Q)` with `J = 0.7 pi tan(beta)`, the same for either handedness. Where C_Q = 0 or
    beta = +-pi/2 (n = 0) the value is the IEEE limit (see `open_water`).
    """
    beta = jnp.asarray(beta)
    c, s = jnp.cos(beta), jnp.sin(beta)
    c_t, c_q = model.coefficients_cs(c, s)
    # 0.35 tan(b) C_T / C_Q = (0.35 s C_T) / (c C_Q)
    return safe_ratio(0.5 * 0.7 * s * c_t, c * c_q)


def four_quadrant_efficiency(model: CoefficientModel, J: ArrayLike) -> tuple[Array, Array]:
    """Efficiency over the whole J axis on both branches of the double cover (the seed paper's Fig. 5).

    For any real J (negative too) returns `(eta_n_positive, eta_n_negative)`: the efficiency at
    `beta = atan(J / 0.7 pi)` (n > 0 for a right-handed propeller: ahead for J >= 0, crash ahead for J < 0) and at
    `beta + pi` (n < 0: back for J >= 0, crash back for J < 0). For the H- and L-models, which have odd harmonics only,
    the two branches coincide.
    """
    beta = angle_from_advance_ratio(J)
    return efficiency_from_angle(model, beta), efficiency_from_angle(model, beta + jnp.pi)


def momentum_thrust_coefficient(k_t: ArrayLike, J: ArrayLike) -> Array:
    """Momentum-theory thrust loading `c_T^M = T / (0.5 rho A v_a^2) = (8/pi) K_T / J^2` (infinite at J = 0)."""
    J = jnp.asarray(J)
    return safe_ratio((8.0 / jnp.pi) * jnp.asarray(k_t), J * J)


def ideal_efficiency(ct_momentum: ArrayLike) -> Array:
    """Ideal (actuator disk) efficiency `2 / (1 + sqrt(1 + c_T^M))` of momentum theory, for `c_T^M >= 0`."""
    return 2.0 / (1.0 + jnp.sqrt(1.0 + jnp.asarray(ct_momentum)))


def thrust_loading(k_t: ArrayLike, J: ArrayLike) -> Array:
    """`K_T / J^2 = (pi/8) c_T^M`: the abscissa of the seed paper's Fig. 6 (and van Lammeren et al. 1969)."""
    J = jnp.asarray(J)
    return safe_ratio(jnp.asarray(k_t), J * J)


# ---------------------------------------------------------------------------------------------------------------
# First-quadrant regression polynomials
# ---------------------------------------------------------------------------------------------------------------


class OpenWaterRangeError(ValueError):
    """An argument lies outside the range in which an open-water regression is valid."""


def _check_range(what: str, name: str, value: float, low: float, high: float, extrapolate: bool) -> None:
    if not extrapolate and not (low <= value <= high):
        raise OpenWaterRangeError(
            f"{what}: {name} = {value} is outside the regression's range [{low}, {high}]; "
            "pass extrapolate=True to evaluate anyway"
        )


def _first_root(coefficients: np.ndarray, upper: float = 3.0) -> float:
    """Smallest real root in (0, upper] of the polynomial with ascending coefficients; nan if none."""
    roots = np.roots(coefficients[::-1])
    real = np.sort(roots[(np.abs(roots.imag) < 1e-9) & (roots.real > 0) & (roots.real <= upper)].real)
    return float(real[0]) if real.size else float("nan")


class OpenWaterPolynomial(eqx.Module):
    """Shared part: K_T(J), K_Q(J) as polynomials in J (ascending coefficients), valid on 0 <= J <= J(K_T = 0)."""

    # Ascending coefficients in J, as tuples: static (hashable) configuration, not traced leaves.
    kt_poly: tuple[float, ...] = eqx.field(static=True)
    kq_poly: tuple[float, ...] = eqx.field(static=True)
    j_max: float = eqx.field(static=True)
    extrapolate: bool = eqx.field(static=True)

    def _check_j(self, J: ArrayLike) -> None:
        value = concrete_value(J)
        if value is None or self.extrapolate:
            return
        if value.size and (value.min() < 0 or value.max() > self.j_max * (1 + 1e-12)):
            raise OpenWaterRangeError(
                f"{type(self).__name__}: J must lie in [0, {self.j_max:.4f}] (zero thrust), got "
                f"[{value.min():.4f}, {value.max():.4f}]; pass extrapolate=True to evaluate anyway"
            )

    @staticmethod
    def _poly(coefficients: tuple[float, ...], J: Array) -> Array:
        return jnp.polyval(jnp.asarray(coefficients[::-1], dtype=J.dtype), J)

    def open_water(self, J: ArrayLike) -> tuple[Array, Array, Array]:
        """`(K_T, K_Q, eta_0)` at advance ratios J in the valid range [0, J(K_T = 0)]."""
        self._check_j(J)
        return self._evaluate(J)

    def _evaluate(self, J: ArrayLike) -> tuple[Array, Array, Array]:
        J = jnp.asarray(J, dtype=float)
        k_t = self._poly(self.kt_poly, J)
        k_q = self._poly(self.kq_poly, J)
        return k_t, k_q, safe_ratio(J * k_t, 2.0 * jnp.pi * k_q)

    @property
    def zero_thrust_advance_ratio(self) -> float:
        """J at which K_T = 0 (the end of the valid range)."""
        return self.j_max

    def samples(self, num: int = 60, j_max: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Four-quadrant samples `(beta, C_T, C_Q)` over `0 <= J <= j_max` (default: zero thrust), for fitting.

        `beta = atan(J / 0.7 pi)` in radians and `C = K / ((pi/8)(J^2 + 0.49 pi^2))`.
        """
        upper = self.j_max if j_max is None else float(j_max)
        J = np.linspace(0.0, upper, int(num))
        k_t, k_q, _ = (np.asarray(x) for x in self.open_water(J))
        scale = np.asarray(coefficient_scale(J))
        return np.asarray(angle_from_advance_ratio(J)), k_t / scale, k_q / scale


class BSeriesPolynomial(OpenWaterPolynomial):
    """Wageningen B-series open-water polynomials of Oosterveld & van Oossanen (1975), Rn = 2e6.

    `K = sum C J^s (P/D)^t (A_E/A_0)^u Z^v` with 39 terms for K_T and 47 for K_Q. Valid for 0.5 <= P/D <= 1.4,
    0.30 <= A_E/A_0 <= 1.05, 2 <= Z <= 7 and 0 <= J <= J(K_T = 0); outside, a `OpenWaterRangeError` is raised unless
    `extrapolate=True`.

    **Arguments:** `pitch_ratio` P/D, `area_ratio` A_E/A_0, `blades` Z, `extrapolate` (default False).
    """

    pitch_ratio: float = eqx.field(static=True)
    area_ratio: float = eqx.field(static=True)
    blades: int = eqx.field(static=True)

    def __init__(self, pitch_ratio: float, area_ratio: float, blades: int, extrapolate: bool = False):
        from ._resources import bundled_json

        doc = bundled_json("openwater", "wageningen-b-1975.json")
        limits = doc["validity"]
        for name, value in (("pitch_ratio", pitch_ratio), ("area_ratio", area_ratio), ("blades", blades)):
            if not np.isfinite(value):
                raise ValueError(f"BSeriesPolynomial: {name} must be finite, got {value}")
            _check_range("BSeriesPolynomial", name, float(value), *limits[name], extrapolate)
        self.pitch_ratio = float(pitch_ratio)
        self.area_ratio = float(area_ratio)
        self.blades = int(blades)
        self.extrapolate = bool(extrapolate)
        polys = []
        for quantity in ("K_T", "K_Q"):
            poly = np.zeros(4)
            for c, s, t, u, v in doc[quantity]:
                poly[int(s)] += c * pitch_ratio**t * area_ratio**u * blades**v
            polys.append(poly)
        self.kt_poly, self.kq_poly = (tuple(p.tolist()) for p in polys)
        self.j_max = _first_root(polys[0])


class KaNozzlePolynomial(OpenWaterPolynomial):
    """Kaplan Ka 4-70 propeller in nozzle No. 19A, open-water polynomials of Oosterveld (1970).

    `K = sum coef (P/D)^x J^y` for the total thrust K_T (propeller + nozzle), the nozzle thrust K_Tn and the torque
    K_Q. Valid for 0.6 <= P/D <= 1.4 and 0 <= J <= J(K_T = 0) (else `OpenWaterRangeError`, unless
    `extrapolate=True`). The nearest data here to the seed paper's ducted thruster is P/D 1.4.
    """

    pitch_ratio: float = eqx.field(static=True)
    ktn_poly: tuple[float, ...] = eqx.field(static=True)

    def __init__(self, pitch_ratio: float, extrapolate: bool = False):
        from ._resources import bundled_json

        doc = bundled_json("openwater", "ka4-70-19a-1970.json")
        if not np.isfinite(pitch_ratio):
            raise ValueError(f"KaNozzlePolynomial: pitch_ratio must be finite, got {pitch_ratio}")
        _check_range(
            "KaNozzlePolynomial", "pitch_ratio", float(pitch_ratio), *doc["validity"]["pitch_ratio"], extrapolate
        )
        self.pitch_ratio = float(pitch_ratio)
        self.extrapolate = bool(extrapolate)
        polys = []
        for quantity in ("K_T", "K_Q", "K_Tn"):
            poly = np.zeros(1 + max(int(y) for _, _, y in doc[quantity]))
            for c, x, y in doc[quantity]:
                poly[int(y)] += c * pitch_ratio**x
            polys.append(poly)
        self.kt_poly, self.kq_poly, self.ktn_poly = (tuple(p.tolist()) for p in polys)
        self.j_max = _first_root(polys[0])

    def nozzle_thrust(self, J: ArrayLike) -> Array:
        """Nozzle thrust coefficient K_Tn(J) (part of the total K_T)."""
        self._check_j(J)
        J = jnp.asarray(J, dtype=float)
        return self._poly(self.ktn_poly, J)


# ---------------------------------------------------------------------------------------------------------------
# Characteristic numbers of a first-quadrant curve
# ---------------------------------------------------------------------------------------------------------------


def _first_zero(f, lo: float, hi: float, num: int = 4001) -> float:
    """First zero of f (vectorised, NumPy in and out) on the closed interval [lo, hi]: a sample exactly 0 or a sign
    change, refined by bisection to 1e-12; nan if none."""
    x = np.linspace(lo, hi, num)
    y = f(x)
    sign = np.sign(y)
    change = np.flatnonzero((sign[:-1] * sign[1:] < 0) | (sign[:-1] == 0))
    if not change.size:
        # Closed interval: a curve that reaches zero exactly at hi has its zero there.
        return float(x[-1]) if y[-1] == 0 else float("nan")
    a, b = x[change[0]], x[change[0] + 1]
    fa = y[change[0]]
    if fa == 0:
        return float(a)
    for _ in range(60):
        m = 0.5 * (a + b)
        fm = f(np.array([m]))[0]
        if np.sign(fm) == np.sign(fa):
            a, fa = m, fm
        else:
            b = m
        if b - a < 1e-13:
            break
    return float(0.5 * (a + b))


# Compiled once per model type and input shape: the facts evaluate the curves many times (grids, bisection), which
# op-by-op dispatch would make slow.
_open_water_jit = eqx.filter_jit(lambda model, J: open_water(model, J))
_coefficients_jit = eqx.filter_jit(lambda model, beta: model.coefficients(beta))


@dataclasses.dataclass(frozen=True)
class OpenWaterFacts:
    """Characteristic numbers of a first-quadrant open-water curve (NaN where a number is undefined or not reached).

    - `kt0`, `kq0`: K_T and K_Q at J = 0 (bollard pull), dimensionless.
    - `j_zero_thrust`, `j_zero_torque`: the first advance ratio J >= 0 at which K_T = 0, resp. K_Q = 0.
    - `eta_peak`, `j_peak`: the maximum of `eta_0 = J K_T / (2 pi K_Q)` over the range where it is defined
      (J > 0, K_T > 0, K_Q > 0), and the J at which it occurs.
    - `beta_zero_thrust_deg`, `beta_zero_torque_deg`: the advance angles `atan(J / 0.7 pi)` of the two zeros, in
      degrees.
    """

    kt0: float
    kq0: float
    j_zero_thrust: float
    j_zero_torque: float
    eta_peak: float
    j_peak: float
    beta_zero_thrust_deg: float
    beta_zero_torque_deg: float

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            try:
                number = float(value)
            except (TypeError, ValueError):
                raise ValueError(f"OpenWaterFacts: {field.name} must be a number, got {value!r}") from None
            object.__setattr__(self, field.name, number)

    def to_json(self) -> dict[str, float | None]:
        """The facts as a JSON-ready dict, field by field; NaN (undefined) becomes None (JSON null)."""
        return strict_json_value(dataclasses.asdict(self))

    @classmethod
    def from_json(cls, doc: dict[str, Any]) -> OpenWaterFacts:
        """Inverse of `to_json`: null (None) becomes NaN. Missing or unknown keys raise a ValueError."""
        if not isinstance(doc, dict):
            raise ValueError(f"OpenWaterFacts: expected a JSON object, got {type(doc).__name__}")
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(set(doc) - set(names))
        missing = [n for n in names if n not in doc]
        if unknown or missing:
            parts = ([f"unknown {', '.join(unknown)}"] if unknown else []) + (
                [f"missing {', '.join(missing)}"] if missing else []
            )
            raise ValueError(f"OpenWaterFacts: {'; '.join(parts)}")
        return cls(**{n: (math.nan if doc[n] is None else doc[n]) for n in names})


def _beta_deg(j: float) -> float:
    """Advance angle atan(J / 0.7 pi) in degrees; NaN for NaN."""
    return float(np.rad2deg(np.arctan(j / BLADE_SPEED_FACTOR))) if np.isfinite(j) else float("nan")


def _quadratic_eta_peak(x: np.ndarray, k_t: np.ndarray, k_q: np.ndarray) -> tuple[float, float] | None:
    """Peak `(j, eta_0)` of `J K_T / (2 pi K_Q)` with K_T and K_Q the quadratics through three samples
    x[0] < x[1] < x[2], on the stretch around x[1] where both are > 0; None if eta_0 is unbounded there (K_Q reaches
    0 while K_T > 0).

    Interpolating K_T and K_Q, which are smooth and nearly quadratic over a few samples, follows eta_0 much better
    than a parabola through eta_0 itself, which falls steeply towards zero thrust.
    """
    grid = np.linspace(x[0], x[2], 2049)
    basis = [np.prod([(grid - x[m]) / (x[n] - x[m]) for m in range(3) if m != n], axis=0) for n in range(3)]
    kt = sum(b * v for b, v in zip(basis, k_t, strict=True))
    kq = sum(b * v for b, v in zip(basis, k_q, strict=True))
    ok = (kt > 0) & (kq > 0) & (grid > 0)
    centre = int(np.argmin(np.abs(grid - x[1])))  # the grid point at the middle sample
    if not ok[centre]:
        return None
    left, right = ok[centre::-1], ok[centre:]
    lo = centre - (int(np.argmin(left)) if not left.all() else left.size) + 1
    hi = centre + (int(np.argmin(right)) if not right.all() else right.size)  # exclusive
    for edge in (lo - 1, hi):
        if 0 <= edge < grid.size and kq[edge] <= 0 and kt[edge] > 0:
            return None  # the torque vanishes first: eta_0 grows without bound
    eta = grid[lo:hi] * kt[lo:hi] / (2 * np.pi * kq[lo:hi])
    m = int(np.argmax(eta))
    if 0 < m < eta.size - 1:
        offset, value = parabolic_vertex(*eta[m - 1 : m + 2])
        return float(grid[lo + m] + offset * (grid[1] - grid[0])), value
    return float(grid[lo + m]), float(eta[m])


def _eta_peak(J: np.ndarray, k_t: np.ndarray, k_q: np.ndarray, end_counts: bool) -> tuple[float, float]:
    """`(eta_peak, j_peak)` of first-quadrant samples ascending in J.

    eta_0 peaks only where it is defined: J > 0, K_T > 0, K_Q > 0. Candidates are the samples of the first run where
    it is defined that are at least as high as their neighbours (a neighbour past the run counts as lower); the
    highest candidate is refined by `_quadratic_eta_peak` over it and its two neighbours, and skipped if eta_0 is
    unbounded there (a zero of K_Q before zero thrust: a defect of the data). A maximum at the last sample of all
    counts only with `end_counts` (the curve ends where K_T and K_Q vanish together, with a finite limit): then its
    sample value. NaN if there is none: the samples end before the peak, or eta_0 only grows towards a torque zero.
    """
    nan = float("nan")
    ok = (J > 0) & (k_t > 0) & (k_q > 0)
    if not ok.any():
        return nan, nan
    first = int(np.argmax(ok))
    rest = ~ok[first:]
    after = first + int(np.argmax(rest)) if rest.any() else J.size  # one past the run
    eta = np.where(ok, J * k_t / (2 * np.pi * np.where(ok, k_q, 1.0)), -np.inf)
    i = np.arange(max(first, 1), min(after, J.size - 1))
    local = i[(eta[i] >= eta[i - 1]) & (eta[i] >= eta[i + 1])]
    for k in local[np.argsort(-eta[local], kind="stable")]:
        peak = _quadratic_eta_peak(J[k - 1 : k + 2], k_t[k - 1 : k + 2], k_q[k - 1 : k + 2])
        if peak is not None:
            return peak[1], peak[0]
    if end_counts:
        return float(eta[after - 1]), float(J[after - 1])
    return nan, nan


def open_water_facts(model: CoefficientModel | OpenWaterPolynomial) -> OpenWaterFacts:
    """`OpenWaterFacts` of a model's first-quadrant curves: K_T(0), K_Q(0); the first zeros of K_T and K_Q in J >= 0
    (a zero exactly at the end of the search counts; nan if none below J = 0.7 pi tan 89.9 deg); the peak of eta_0
    where it is defined (J > 0, K_T > 0, K_Q > 0, below both zeros; see `_eta_peak`), from 8001 points refined by a
    parabola.

    Works for a four-quadrant `CoefficientModel` and for an open-water polynomial (which is valid up to its zero
    thrust only: its zero torque is reported where the polynomial reaches it, else nan).
    """
    if isinstance(model, OpenWaterPolynomial):

        def curves(J):
            return tuple(np.asarray(x) for x in model.open_water(J))

        kt_zero = model.zero_thrust_advance_ratio
        # The torque zero lies past the valid range: evaluate the polynomial there without the range check.
        kq_zero = _first_zero(lambda J: np.asarray(model._evaluate(J)[1]), 0.0, 3.0)
    else:

        def curves(J):
            return tuple(np.asarray(x) for x in _open_water_jit(model, J))

        upper = float(np.tan(np.deg2rad(89.9)))

        def c_of_beta(index):
            return lambda b: np.asarray(_coefficients_jit(model, b)[index])

        b_t = _first_zero(c_of_beta(0), 0.0, np.arctan(upper))
        b_q = _first_zero(c_of_beta(1), 0.0, np.arctan(upper))
        kt_zero = float(BLADE_SPEED_FACTOR * np.tan(b_t)) if np.isfinite(b_t) else float("nan")
        kq_zero = float(BLADE_SPEED_FACTOR * np.tan(b_q)) if np.isfinite(b_q) else float("nan")
    # eta_0 is defined up to the first zero of K_T or K_Q. It ends with a finite limit if thrust vanishes first or
    # together with torque (H-model: eta_0 -> 1); a torque zero first (a defect) makes it unbounded there.
    ends = [z for z in (kt_zero, kq_zero) if np.isfinite(z)]
    j_hi = min(ends) if ends else float("nan")
    end_counts = bool(np.isfinite(kt_zero) and not (kq_zero < kt_zero * (1 - 1e-9)))
    k_t0, k_q0, _ = curves(np.array([0.0]))
    if np.isfinite(j_hi) and j_hi > 0:
        J = np.linspace(0.0, j_hi, 8001)
        k_t, k_q, _ = curves(J)
        eta_peak, j_peak = _eta_peak(J, k_t, k_q, end_counts)
    else:
        eta_peak = j_peak = float("nan")
    return OpenWaterFacts(
        float(k_t0[0]), float(k_q0[0]), kt_zero, kq_zero, eta_peak, j_peak, _beta_deg(kt_zero), _beta_deg(kq_zero)
    )


def table_facts(J: ArrayLike, k_t: ArrayLike | None, k_q: ArrayLike | None) -> OpenWaterFacts:
    """`OpenWaterFacts` of tabulated first-quadrant data (an open-water table, or samples converted to J, K_T, K_Q),
    by interpolation between the rows, never beyond them.

    - `kt0`, `kq0`: the row at J = 0; nan if the table has none.
    - `j_zero_thrust`, `j_zero_torque`: the first zero on the closed range of the table: a row exactly 0 or a sign
      change, linearly interpolated; nan if the table ends before it ("not reached in the table").
    - `eta_peak`, `j_peak`: the largest local maximum of eta_0 where it is defined (J > 0, K_T > 0, K_Q > 0, before
      the first zero), refined by the parabola through that row and its two neighbours; nan if the table ends
      before the peak or has no torque.

    `J`: advance ratios >= 0, in any order, each once; `k_t`, `k_q`: the coefficients at them (either may be None).
    """
    J = np.asarray(J, dtype=float)
    if J.ndim != 1 or J.size == 0:
        raise ValueError(f"table_facts: J must be a non-empty 1-D array, got shape {J.shape}")
    if not np.all(np.isfinite(J)) or np.any(J < 0):
        raise ValueError("table_facts: J must be finite and >= 0 (first quadrant)")
    order = np.argsort(J, kind="stable")
    J = J[order]
    if np.any(np.diff(J) == 0):
        raise ValueError(f"table_facts: J = {J[np.flatnonzero(np.diff(J) == 0)[0]]:g} appears twice")
    curves = []
    for name, c in (("k_t", k_t), ("k_q", k_q)):
        if c is None:
            curves.append(None)
            continue
        c = np.asarray(c, dtype=float)
        if c.shape != order.shape or not np.all(np.isfinite(c)):
            raise ValueError(f"table_facts: {name} must be finite with the shape of J {order.shape}, got {c.shape}")
        curves.append(c[order])
    nan = float("nan")
    at_zero = [float(c[0]) if c is not None and J[0] == 0 else nan for c in curves]
    zeros = []
    for c in curves:
        z = zero_crossings(J, c) if c is not None else np.zeros(0)
        zeros.append(float(z[0]) if z.size else nan)
    if curves[0] is not None and curves[1] is not None:
        eta_peak, j_peak = _eta_peak(J, curves[0], curves[1], end_counts=False)
    else:
        eta_peak = j_peak = nan
    return OpenWaterFacts(*at_zero, *zeros, eta_peak, j_peak, _beta_deg(zeros[0]), _beta_deg(zeros[1]))


# ---------------------------------------------------------------------------------------------------------------
# The first-quadrant model extended to four quadrants by symmetry
# ---------------------------------------------------------------------------------------------------------------


class OpenWaterExtension(CoefficientModel):
    """The first-quadrant open-water model used in all four quadrants, as the seed paper describes it (section 2):
    `T = rho D^4 K_T(J) n |n|`, `Q = rho D^5 K_Q(J) n |n|` with `J = v_a / (|n| D)`, quadratic `K_T`, `K_Q`.

    As a four-quadrant coefficient model (docs/conventions.md), with `c = cos(beta)`, `s = sin(beta)`:
    `C_T = (8 / (0.49 pi^3)) (a0 c|c| + 0.7 pi a1 s c + 0.49 pi^2 a2 s^2 sign(c))`, and C_Q likewise. The `sign(c)`
    term makes thrust and torque jump at n = 0 (beta = +-90 deg) whenever v_a != 0: the model is not even
    continuous there, which is the paper's reason to use a four-quadrant model. In the first quadrant it is exactly
    the open-water polynomial.

    **Arguments:** `k_t`, `k_q`: ascending coefficients (a0, a1, a2) of K_T(J) and K_Q(J).
    """

    k_t: Array
    k_q: Array

    def __init__(self, k_t: ArrayLike, k_q: ArrayLike):
        for name, value in (("k_t", k_t), ("k_q", k_q)):
            if np.shape(value) != (3,):
                raise ValueError(f"OpenWaterExtension: {name} must hold 3 coefficients (a0, a1, a2)")
            check_finite(f"OpenWaterExtension: {name}", value)
        self.k_t = jnp.asarray(k_t, dtype=float)
        self.k_q = jnp.asarray(k_q, dtype=float)

    @classmethod
    def fit_to(cls, model: CoefficientModel | OpenWaterPolynomial, j_max: float | None = None) -> OpenWaterExtension:
        """Least-squares quadratic K_T(J), K_Q(J) of a model's first-quadrant curves on 0 <= J <= j_max
        (default: its zero thrust)."""
        if j_max is None:
            j_max = open_water_facts(model).j_zero_thrust
        J = np.linspace(0.0, float(j_max), 200)
        if isinstance(model, OpenWaterPolynomial):
            k_t, k_q, _ = (np.asarray(x) for x in model.open_water(J))
        else:
            k_t, k_q, _ = (np.asarray(x) for x in open_water(model, J))
        basis = np.stack([np.ones_like(J), J, J * J], axis=1)
        coef_t = np.linalg.lstsq(basis, k_t, rcond=None)[0]
        coef_q = np.linalg.lstsq(basis, k_q, rcond=None)[0]
        return cls(coef_t, coef_q)

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        c = jnp.asarray(cos_b)
        s = jnp.asarray(sin_b)
        scale = 8.0 / (BLADE_SPEED_FACTOR**2 * jnp.pi)
        terms = (c * jnp.abs(c), BLADE_SPEED_FACTOR * s * c, BLADE_SPEED_FACTOR**2 * s * s * jnp.sign(c))

        def series(a):
            return scale * (a[0] * terms[0] + a[1] * terms[1] + a[2] * terms[2])

        return series(self.k_t), series(self.k_q)
