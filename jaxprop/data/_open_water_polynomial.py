"""The first-quadrant regression polynomials of `jaxprop.open_water`: K_T(J) and K_Q(J) of the Wageningen B-series
and the Kaplan Ka 4-70 in nozzle No. 19A (`BSeriesPolynomial`, `KaNozzlePolynomial`), refused outside their ranges
(`OpenWaterRangeError`) unless asked to extrapolate."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import Array, angle_from_advance_ratio, bundled_json, concrete_value, safe_ratio
from ..analysis import OpenWaterFacts, coefficient_scale, curve_facts, first_zero
from ..models import CoefficientModel, OpenWaterExtension
from ._base import Curves, DataSet, Samples, Source
from ._own_fit import OwnDataFit, open_water_fit

# ---------------------------------------------------------------------------------------------------------------
# First-quadrant regression polynomials
# ---------------------------------------------------------------------------------------------------------------


class OpenWaterRangeError(ValueError):
    """An argument lies outside the range in which an open-water regression is valid."""


def check_regression_range(what: str, name: str, value: float, low: float, high: float, extrapolate: bool) -> None:
    if not extrapolate and not (low <= value <= high):
        raise OpenWaterRangeError(
            f"{what}: {name} = {value} is outside the regression's range [{low}, {high}]; "
            "pass extrapolate=True to evaluate anyway"
        )


def first_positive_root(coefficients: np.ndarray, upper: float = 3.0) -> float:
    """Smallest real root in (0, upper] of the polynomial with ascending coefficients; nan if none."""
    roots = np.roots(coefficients[::-1])
    real = np.sort(roots[(np.abs(roots.imag) < 1e-9) & (roots.real > 0) & (roots.real <= upper)].real)
    return float(real[0]) if real.size else float("nan")


class OpenWaterPolynomial(DataSet, eqx.Module):
    """Shared part of the regression polynomials (abstract): K_T(J), K_Q(J) as polynomials in J (ascending
    coefficients), valid on 0 <= J <= J(K_T = 0). Data, not a model: it covers the first quadrant only."""

    source_kind: ClassVar = "polynomial"
    missing_fact: ClassVar = "not reached"

    # Ascending coefficients in J, as tuples: static (hashable) configuration, not traced leaves.
    kt_poly: tuple[float, ...] = eqx.field(static=True)
    kq_poly: tuple[float, ...] = eqx.field(static=True)
    j_max: float = eqx.field(static=True)
    extrapolate: bool = eqx.field(static=True)
    if TYPE_CHECKING:
        # Every kind has one, as a field of its own (declared here, the field would move to the front of theirs).
        pitch_ratio: float

    def _check_j(self, J: ArrayLike | Sequence[float]) -> None:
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

    def open_water(self, J: ArrayLike | Sequence[float]) -> tuple[Array, Array, Array]:
        """`(K_T, K_Q, eta_0)` at advance ratios J in the valid range [0, J(K_T = 0)]."""
        self._check_j(J)
        return self._evaluate(J)

    def _evaluate(self, J: ArrayLike | Sequence[float]) -> tuple[Array, Array, Array]:
        J = jnp.asarray(J, dtype=float)
        k_t = self._poly(self.kt_poly, J)
        k_q = self._poly(self.kq_poly, J)
        return k_t, k_q, safe_ratio(J * k_t, 2.0 * jnp.pi * k_q)

    @property
    def zero_thrust_advance_ratio(self) -> float:
        """J at which K_T = 0 (the end of the valid range)."""
        return self.j_max

    def facts(self) -> OpenWaterFacts:
        """`OpenWaterFacts` of the polynomial (`jaxprop.analysis.curve_facts`): valid up to its zero thrust only, so
        its zero torque is reported where the polynomial reaches it (evaluated past the valid range), else nan."""

        def curves(J) -> tuple[np.ndarray, ...]:
            return tuple(np.asarray(x) for x in self.open_water(J))

        # The torque zero lies past the valid range: evaluate the polynomial there without the range check.
        kq_zero = first_zero(lambda J: np.asarray(self._evaluate(J)[1]), 0.0, 3.0)
        return curve_facts(curves, self.zero_thrust_advance_ratio, kq_zero)

    def curves(self) -> Curves:
        """`J -> (K_T, K_Q)` in the valid range."""

        def k_t_k_q(J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            k_t, k_q, _ = self.open_water(J)
            return np.asarray(k_t), np.asarray(k_q)

        return k_t_k_q

    def own_fit(self, model: CoefficientModel) -> OwnDataFit:
        """The model against the polynomial at 41 advance ratios over its valid range (`OwnDataFit`)."""
        J = np.linspace(0.0, self.j_max, 41)
        k_t, k_q, _ = (np.asarray(x) for x in self.open_water(J))
        return open_water_fit(model, J, k_t, k_q, f"{self.name}, J 0 to {self.j_max:.3g}")

    def fit_samples(self, points: int) -> Samples:
        """`points` samples over 0 <= J <= J(K_T = 0) (`samples`)."""
        return Samples(*self.samples(points), metadata={"pitch_ratio": self.pitch_ratio})

    def describe(self) -> tuple[str, ...]:
        return (f"open-water polynomial, valid for 0 <= J <= {self.zero_thrust_advance_ratio:.4f} (zero thrust)",)

    def as_source(self, text: str | None = None, checksum: str | None = None) -> Source:
        """The polynomial as a `Source` at its pitch ratio."""
        return Source(text or self.name, "polynomial", self, pitch_ratio=self.pitch_ratio, checksum=checksum)

    @property
    def name(self) -> str:
        """What names the polynomial in messages."""
        return type(self).__name__

    def extension(self, j_max: float | None = None) -> OpenWaterExtension:
        """The seed paper's four-quadrant use of these curves (`OpenWaterExtension`): quadratics fitted to the
        polynomial on 0 <= J <= j_max (default: its zero thrust)."""
        J = np.linspace(0.0, self.j_max if j_max is None else float(j_max), OpenWaterExtension.FIT_POINTS)
        k_t, k_q, _ = (np.asarray(x) for x in self.open_water(J))
        return OpenWaterExtension.from_curves(J, k_t, k_q)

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
        doc = bundled_json("openwater", "wageningen-b-1975.json")
        limits = doc["validity"]
        for name, value in (("pitch_ratio", pitch_ratio), ("area_ratio", area_ratio), ("blades", blades)):
            if not np.isfinite(value):
                raise ValueError(f"BSeriesPolynomial: {name} must be finite, got {value}")
            low, high = limits[name]
            check_regression_range("BSeriesPolynomial", name, float(value), low, high, extrapolate)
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
        self.j_max = first_positive_root(polys[0])


class KaNozzlePolynomial(OpenWaterPolynomial):
    """Kaplan Ka 4-70 propeller in nozzle No. 19A, open-water polynomials of Oosterveld (1970).

    `K = sum coef (P/D)^x J^y` for the total thrust K_T (propeller + nozzle), the nozzle thrust K_Tn and the torque
    K_Q. Valid for 0.6 <= P/D <= 1.4 and 0 <= J <= J(K_T = 0) (else `OpenWaterRangeError`, unless
    `extrapolate=True`). The nearest data here to the seed paper's ducted thruster is P/D 1.4.
    """

    pitch_ratio: float = eqx.field(static=True)
    ktn_poly: tuple[float, ...] = eqx.field(static=True)

    def __init__(self, pitch_ratio: float, extrapolate: bool = False):
        doc = bundled_json("openwater", "ka4-70-19a-1970.json")
        if not np.isfinite(pitch_ratio):
            raise ValueError(f"KaNozzlePolynomial: pitch_ratio must be finite, got {pitch_ratio}")
        low, high = doc["validity"]["pitch_ratio"]
        check_regression_range("KaNozzlePolynomial", "pitch_ratio", float(pitch_ratio), low, high, extrapolate)
        self.pitch_ratio = float(pitch_ratio)
        self.extrapolate = bool(extrapolate)
        polys = []
        for quantity in ("K_T", "K_Q", "K_Tn"):
            poly = np.zeros(1 + max(int(y) for _, _, y in doc[quantity]))
            for c, x, y in doc[quantity]:
                poly[int(y)] += c * pitch_ratio**x
            polys.append(poly)
        self.kt_poly, self.kq_poly, self.ktn_poly = (tuple(p.tolist()) for p in polys)
        self.j_max = first_positive_root(polys[0])

    def nozzle_thrust(self, J: ArrayLike) -> Array:
        """Nozzle thrust coefficient K_Tn(J) (part of the total K_T)."""
        self._check_j(J)
        J = jnp.asarray(J, dtype=float)
        return self._poly(self.ktn_poly, J)
