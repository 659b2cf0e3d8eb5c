"""Validation of four-quadrant Fourier models against the defects seen in published data."""

from __future__ import annotations

import dataclasses
import warnings
from typing import Any

import numpy as np

from .._core import BLADE_SPEED_FACTOR, zero_crossings
from ..analysis import open_water
from ..models import FourierModel
from ._common import OUTLIER_MIN_HARMONIC, OUTLIER_RATIO, DataDefectWarning, _harmonic_ratio, _outlier_text
from ._open_water_polynomial import BSeriesPolynomial, OpenWaterRangeError
from ._registry import _resolve, info, load

# ---------------------------------------------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Finding:
    """One problem found in a data set: `where` names the coefficient or range (e.g. `B_T[29]`,
    `C_T over 0..90 deg`), `message` says what is wrong, `value` and `limit` quantify it."""

    check: str
    where: str
    message: str
    value: float
    limit: float

    def __str__(self) -> str:
        return f"{self.where}: {self.message}"


# The comparison runs over 0 <= J <= 0.95 J0 of the polynomial, as the cross-check table of docs/provenance.md.
POLYNOMIAL_DKT = 0.05  # max |dK_T| of the clean sets: 0.039; B4-100: 0.080
POLYNOMIAL_D10KQ = 0.05  # max |d10K_Q| of the clean sets: 0.036 (P/D 0.6: 0.048); B4-40: 0.062
POLYNOMIAL_DJ0 = 0.05  # |dJ(K_T=0)| of the clean sets: <= 0.032; B4-40: 0.075, B4-100: 0.124
POLYNOMIAL_KQ0_REL = 0.10  # relative d10K_Q(0) of the clean sets: <= 3.8 %; P/D 0.6: 17 %


def _outliers(model: FourierModel) -> list[Finding]:
    """High harmonics (k >= 10) far above the typical size of the harmonics around them (`_harmonic_ratio`).

    A published series decays with k; a transcription error shows as one coefficient far above the others of
    similar order.
    """
    columns = {
        "A_T": np.asarray(model.a_t),
        "B_T": np.asarray(model.b_t),
        "A_Q": np.asarray(model.a_q),
        "B_Q": np.asarray(model.b_q),
    }
    findings = []
    for quantity in ("T", "Q"):
        for label in (f"A_{quantity}", f"B_{quantity}"):
            for k in range(OUTLIER_MIN_HARMONIC, columns[label].size):
                ratio, typical = _harmonic_ratio(columns, label, k)
                if ratio > OUTLIER_RATIO:
                    value = float(abs(columns[label][k]))
                    text = _outlier_text(f"{label}[{k}]", value, ratio, typical)
                    findings.append(Finding("harmonic_outlier", f"{label}[{k}]", text, ratio, OUTLIER_RATIO))
    return findings


def _first_quadrant(model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    beta = np.linspace(0.0, 0.5 * np.pi, 9001)
    c_t, c_q = (np.asarray(x) for x in model.coefficients(beta))
    return beta, c_t, c_q


def validate(model: FourierModel | str, metadata: dict[str, Any] | None = None) -> list[Finding]:
    """Check a four-quadrant Fourier model for the defects seen in published data; returns the findings (empty if
    clean). `model` is a `FourierModel` or a bundled name (then its metadata is used).

    Checks: a harmonic far out of line with its neighbours (e.g. `B_T[29]` of B4-100 P/D 1.0); no or several
    zero-thrust crossings in the first quadrant (0..90 deg); C_Q <= 0 in normal ahead running (before zero thrust);
    for B-series sets (metadata `series` "Wageningen B" with `blades`, `area_ratio`, `pitch_ratio`), disagreement of
    the first-quadrant curves with the B-series polynomial over 0 <= J <= 0.95 J0 beyond the tolerances above.
    """
    if isinstance(model, str):
        key = _resolve(model)
        metadata = info(key) if metadata is None else metadata
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DataDefectWarning)
            model = load(key)
    metadata = metadata or {}
    findings = _outliers(model)
    beta, c_t, c_q = _first_quadrant(model)
    zeros = zero_crossings(beta, c_t)
    if zeros.size != 1:
        at = ", ".join(f"{np.rad2deg(z):.2f}" for z in zeros) or "none"
        findings.append(
            Finding(
                "zero_thrust",
                "C_T over 0..90 deg",
                f"expected exactly one zero-thrust crossing in the first quadrant, found {zeros.size} (at {at} deg)",
                float(zeros.size),
                1.0,
            )
        )
    end = zeros[0] if zeros.size else 0.5 * np.pi
    ahead = beta < end
    if np.any(c_q[ahead] <= 0):
        first = beta[ahead][np.argmax(c_q[ahead] <= 0)]
        findings.append(
            Finding(
                "torque_sign",
                f"C_Q over 0..{np.rad2deg(end):.2f} deg",
                f"C_Q <= 0 at beta = {np.rad2deg(first):.2f} deg in ahead running, before zero thrust (the motor must "
                "supply torque there: C_Q > 0 by the conventions)",
                float(np.rad2deg(first)),
                float(np.rad2deg(end)),
            )
        )
    if metadata.get("series") == "Wageningen B" and zeros.size >= 1:
        findings.extend(_polynomial_findings(model, metadata, float(zeros[0])))
    return findings


def _polynomial_findings(model: FourierModel, metadata: dict[str, Any], zero_beta: float) -> list[Finding]:
    try:
        poly = BSeriesPolynomial(metadata["pitch_ratio"], metadata["area_ratio"], metadata["blades"])
    except (KeyError, OpenWaterRangeError):
        return []
    j0 = float(BLADE_SPEED_FACTOR * np.tan(zero_beta))
    J = np.linspace(0.0, 0.95 * poly.zero_thrust_advance_ratio, 2000)
    kt_s, kq_s, _ = (np.asarray(x) for x in open_water(model, J))
    kt_p, kq_p, _ = (np.asarray(x) for x in poly.open_water(J))
    findings = []
    dkt = float(np.max(np.abs(kt_s - kt_p)))
    d10kq = float(np.max(np.abs(10 * (kq_s - kq_p))))
    dj0 = abs(j0 - poly.zero_thrust_advance_ratio)
    rel_kq0 = abs(kq_s[0] - kq_p[0]) / abs(kq_p[0])
    rng = f"0 <= J <= {J[-1]:.3f}"
    checks = [
        ("polynomial_kt", f"K_T over {rng}", "max |K_T(series) - K_T(polynomial)|", dkt, POLYNOMIAL_DKT),
        ("polynomial_kq", f"K_Q over {rng}", "max |10 K_Q(series) - 10 K_Q(polynomial)|", d10kq, POLYNOMIAL_D10KQ),
        (
            "polynomial_j0",
            "J(K_T = 0)",
            f"J0 = {j0:.3f} against {poly.zero_thrust_advance_ratio:.3f} of the polynomial; |dJ0|",
            dj0,
            POLYNOMIAL_DJ0,
        ),
        (
            "polynomial_kq0",
            "K_Q(J = 0)",
            f"10 K_Q(0) = {10 * kq_s[0]:.4f} against {10 * kq_p[0]:.4f}; relative difference",
            rel_kq0,
            POLYNOMIAL_KQ0_REL,
        ),
    ]
    for check, where, text, value, limit in checks:
        if value > limit:
            findings.append(
                Finding(
                    check,
                    where,
                    f"{text} = {value:.4f} exceeds {limit:g} (B-series polynomial, Rn = 2e6)",
                    value,
                    limit,
                )
            )
    return findings
