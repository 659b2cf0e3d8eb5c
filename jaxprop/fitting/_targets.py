"""Fit targets: a source's data turned into residual points and efficiency targets (`FitData`), and its facts.

From a model source (a Fourier series, an open-water polynomial) the curves are sampled on the beta window; from
data (four-quadrant samples, open-water tables, thruster measurements) the points in the window are taken as they
are. The efficiency-shape targets are the data's eta_0 on 0 <= J < J(K_T = 0) (docs/derivations.md).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._conventions import BLADE_SPEED_FACTOR
from ..coefficients import CoefficientModel
from ..data import Samples
from ..kinematics import pitch_angle_from_ratio
from ..open_water import OpenWaterFacts, OpenWaterPolynomial, coefficient_scale, open_water, open_water_facts
from ..sources import Source, resolve
from ._config import FitConfig

__all__ = ["FitData", "Targets", "fit_data"]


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

    def pad(self, n_beta: int, n_j: int) -> FitData:
        """These targets padded to `n_beta` samples and `n_j` efficiency targets with switched-off (zero-weight),
        finite entries, so that data sets of different sizes stack into one batch."""

        def pad(x, n, fill):
            return jnp.concatenate([x, jnp.full(n - x.shape[0], fill, dtype=x.dtype)])

        return FitData(
            beta=pad(self.beta, n_beta, self.beta[0]),
            c_t=pad(self.c_t, n_beta, 0.0),
            c_q=pad(self.c_q, n_beta, 0.0),
            w_t=pad(self.w_t, n_beta, 0.0),
            w_q=pad(self.w_q, n_beta, 0.0),
            j=pad(self.j, n_j, self.j[0]),
            eta=pad(self.eta, n_j, 0.0),
            kq=pad(self.kq, n_j, 1.0),
            w_eta=pad(self.w_eta, n_j, 0.0),
        )


@dataclasses.dataclass(frozen=True)
class Targets:
    """What a fit knows of its source besides the arrays.

    - `source`: the resolved `Source`.
    - `facts`: the data's open-water facts (`OpenWaterFacts`; NaN where the data do not determine them).
    - `pitch_angle`: phi in radians from `config.pitch_angle` or the source's P/D (eq. 6), None if unknown.
    - `points`: residual points used in the window; `dropped`: data points outside the window (0 for models).
    """

    source: Source
    facts: OpenWaterFacts
    pitch_angle: float | None
    points: int
    dropped: int = 0

    def to_json(self) -> dict[str, Any]:
        return {**self.source.to_json(), "pitch_angle": self.pitch_angle, "points": self.points,
                "dropped": self.dropped}  # fmt: skip


@eqx.filter_jit
def _model_curves(model: CoefficientModel, beta: jax.Array, j: jax.Array):
    """C_T, C_Q at beta and K_T, K_Q at J in one compiled call (not one eager dispatch per operation)."""
    c_t, c_q = model.coefficients(beta)
    k_t, k_q, _ = open_water(model, j)
    return c_t, c_q, k_t, k_q


def _efficiency_targets(j, k_t, k_q):
    """Efficiency targets on the thrusting range of the data (K_T > 0, K_Q > 0)."""
    keep = (k_t > 0) & (k_q > 0)
    return j[keep], (j * k_t / (2 * np.pi * np.where(k_q > 0, k_q, 1.0)))[keep], k_q[keep]


def fit_data(source: Any, config: FitConfig | None = None) -> tuple[FitData, Targets]:
    """Fit targets from any source (see `jaxprop.sources` for the grammar, or pass a model, a polynomial or a data
    set of `jaxprop.data`). Returns the arrays and the `Targets` (source, facts, pitch angle, point counts)."""
    config = config or FitConfig()
    src = resolve(source)
    obj = src.obj
    lo, hi = config.beta_range
    dropped = 0
    if isinstance(obj, CoefficientModel | OpenWaterPolynomial):
        facts = open_water_facts(obj)
        if not np.isfinite(facts.j_zero_thrust):
            raise ValueError(f"{src.text}: the thrust of this source does not vanish in the first quadrant")
        j = np.linspace(0.0, 0.98 * facts.j_zero_thrust, config.efficiency_points)
        if isinstance(obj, CoefficientModel):
            beta = np.linspace(lo, hi, config.samples)
            c_t, c_q, k_t, k_q = (np.asarray(x) for x in _model_curves(obj, beta, j))
        else:
            beta, c_t, c_q = obj.samples(config.samples)
            keep = (beta >= lo) & (beta <= hi)
            beta, c_t, c_q = beta[keep], c_t[keep], c_q[keep]
            k_t, k_q, _ = (np.asarray(x) for x in obj.open_water(j))
        j, eta, kq = _efficiency_targets(j, k_t, k_q)
        w_t = np.ones_like(beta)
        w_q = np.ones_like(beta)
    else:
        samples = obj.samples() if hasattr(obj, "samples") else obj
        beta = np.mod(samples.beta - lo, 2 * np.pi) + lo  # into [lo, lo + 2 pi)
        keep = beta <= hi
        dropped = int(np.sum(~keep))
        if not np.any(keep):
            raise ValueError(
                f"{src.text}: no data point lies in the beta window {np.rad2deg(lo):.4g}..{np.rad2deg(hi):.4g} deg "
                "(give a window that holds the data: --beta-range LO HI in degrees)"
            )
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
        # The data's facts from its first-quadrant samples, as an open-water table (interpolated between samples).
        facts = Samples(beta, samples.c_t[keep] if samples.c_t is not None else None,
                        samples.c_q[keep] if samples.c_q is not None else None).facts()  # fmt: skip
    w_eta = np.ones_like(j)
    if j.size == 0:  # keep a (switched off) placeholder so that shapes stay non-empty
        j, eta, kq, w_eta = np.zeros(1), np.zeros(1), np.ones(1), np.zeros(1)
    phi = config.pitch_angle
    if phi is None and src.pitch_ratio is not None:
        phi = float(pitch_angle_from_ratio(src.pitch_ratio))
    data = FitData(*(jnp.asarray(x, dtype=float) for x in (beta, c_t, c_q, w_t, w_q, j, eta, kq, w_eta)))
    return data, Targets(src, facts, phi, int(beta.size), dropped)
