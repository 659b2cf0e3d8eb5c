"""The characteristic numbers of a first-quadrant curve for `jaxprop.analysis.open_water` (`OpenWaterFacts`): K_T
and K_Q at J = 0, their first zeros, the peak efficiency and where it lies, from a model (`open_water_facts`), any
curves (`curve_facts`) or a table (`table_facts`); and the paper's open-water extension of a model."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from jax.typing import ArrayLike

from ..._core import BLADE_SPEED_FACTOR, JsonCodec, parabolic_vertex, safe_ratio, zero_crossings
from ...models import CoefficientModel, OpenWaterExtension, coefficient_jets, coefficient_jets_cs
from ._curves import coefficient_scale

# ---------------------------------------------------------------------------------------------------------------
# Characteristic numbers of a first-quadrant curve
# ---------------------------------------------------------------------------------------------------------------


def first_zero(f, lo: float, hi: float, num: int = 4001) -> float:
    """First zero of f (vectorised, NumPy in and out) on the closed interval [lo, hi]: a sample exactly 0 or a sign
    change; nan if none. The bracket is narrowed by sampling it again at `REFINE` points until it is below 1e-13
    wide (three rounds): a vectorised bisection, one call of f a round instead of fourteen bisection steps. Like
    bisection it looks only at signs, so two curves with a common zero get the same number."""
    x = np.linspace(lo, hi, num)
    y = f(x)
    while True:
        sign = np.sign(y)
        change = np.flatnonzero((sign[:-1] * sign[1:] < 0) | (sign[:-1] == 0))
        if not change.size:
            # Closed interval: a curve that reaches zero exactly at hi has its zero there.
            return float(x[-1]) if y[-1] == 0 else float("nan")
        i = int(change[0])
        if y[i] == 0:
            return float(x[i])
        if x[i + 1] - x[i] < 1e-13:
            return float(0.5 * (x[i] + x[i + 1]))
        x = np.linspace(x[i], x[i + 1], REFINE)
        y = f(x)


#: Points of each new sampling of a zero's bracket (one block of `jaxprop.models.coefficient_jets`).
REFINE = 16384


def open_water_host(model: CoefficientModel, J: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`open_water(model, J)` evaluated for the host: NumPy arrays of K_T, K_Q and eta_0 at advance ratios J >= 0
    (the same formulas; C_T and C_Q from `jaxprop.models.coefficient_jets_cs`, the one compiled program per model kind
    that every host-side analysis shares, whatever the number of points)."""
    J = np.asarray(J, dtype=float)
    hyp = np.sqrt(J * J + BLADE_SPEED_FACTOR**2)
    jets = coefficient_jets_cs(model, BLADE_SPEED_FACTOR / hyp, J / hyp, order=0)
    scale = np.asarray(coefficient_scale(J))  # the same formulas as open_water, on NumPy arrays
    k_t = scale * jets[0, 0].reshape(J.shape)
    k_q = scale * jets[0, 1].reshape(J.shape)
    return k_t, k_q, np.asarray(safe_ratio(J * k_t, 2.0 * np.pi * k_q))


@dataclasses.dataclass(frozen=True)
class OpenWaterFacts(JsonCodec):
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
    kt = basis[0] * k_t[0] + basis[1] * k_t[1] + basis[2] * k_t[2]
    kq = basis[0] * k_q[0] + basis[1] * k_q[1] + basis[2] * k_q[2]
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


def open_water_facts(model: CoefficientModel) -> OpenWaterFacts:
    """`OpenWaterFacts` of a model's first-quadrant curves: K_T(0), K_Q(0); the first zeros of K_T and K_Q in J >= 0
    (a zero exactly at the end of the search counts; nan if none below J = 0.7 pi tan 89.9 deg); the peak of eta_0
    where it is defined (J > 0, K_T > 0, K_Q > 0, below both zeros; see `_eta_peak`), from 8001 points refined by a
    parabola. An open-water polynomial answers the same question itself (`OpenWaterPolynomial.facts`, through
    `curve_facts`)."""
    if not isinstance(model, CoefficientModel):
        raise TypeError(
            f"open_water_facts takes a coefficient model, not a {type(model).__name__}: data answer for their own "
            "facts (`.facts()`)"
        )

    def curves(J) -> tuple[np.ndarray, ...]:
        return open_water_host(model, J)

    upper = float(np.tan(np.deg2rad(89.9)))

    def c_of_beta(index):
        return lambda b: coefficient_jets(model, b, order=0)[0, index].reshape(np.shape(b))

    b_t = first_zero(c_of_beta(0), 0.0, np.arctan(upper))
    b_q = first_zero(c_of_beta(1), 0.0, np.arctan(upper))
    kt_zero = float(BLADE_SPEED_FACTOR * np.tan(b_t)) if np.isfinite(b_t) else float("nan")
    kq_zero = float(BLADE_SPEED_FACTOR * np.tan(b_q)) if np.isfinite(b_q) else float("nan")
    return curve_facts(curves, kt_zero, kq_zero)


def curve_facts(curves, kt_zero: float, kq_zero: float) -> OpenWaterFacts:
    """`OpenWaterFacts` of first-quadrant curves `curves(J) -> (K_T, K_Q, eta_0)` (NumPy in and out) whose first
    zeros of K_T and K_Q are `kt_zero` and `kq_zero` (nan where there is none): K_T(0), K_Q(0) and the peak of eta_0
    from 8001 points refined by a parabola."""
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


def table_facts(
    J: ArrayLike | Sequence[float], k_t: ArrayLike | Sequence[float] | None, k_q: ArrayLike | Sequence[float] | None
) -> OpenWaterFacts:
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
    (k_t0, k_q0), (j_zero_t, j_zero_q) = at_zero, zeros
    return OpenWaterFacts(k_t0, k_q0, j_zero_t, j_zero_q, eta_peak, j_peak, _beta_deg(j_zero_t), _beta_deg(j_zero_q))


def open_water_extension(model: CoefficientModel, j_max: float | None = None) -> OpenWaterExtension:
    """The paper's first-quadrant model of `model` (`OpenWaterExtension`): least-squares quadratic K_T(J), K_Q(J)
    of its first-quadrant curves on 0 <= J <= j_max (default: its zero thrust)."""
    if j_max is None:
        j_max = open_water_facts(model).j_zero_thrust
    J = np.linspace(0.0, float(j_max), OpenWaterExtension.FIT_POINTS)
    k_t, k_q, _ = open_water_host(model, J)
    return OpenWaterExtension.from_curves(J, k_t, k_q)
