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

from .._core import BLADE_SPEED_FACTOR, TORQUE_ARM, pitch_angle_from_ratio
from ..analysis import OpenWaterFacts, coefficient_scale, open_water_facts, open_water_host
from ..data import Samples, Source
from ..models import CoefficientModel, coefficient_jets
from ._config import MAX_RESIDUAL_POINTS, FitConfig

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

        def pad(x, n, fill):  # on the host: NumPy and a transfer compile nothing (jnp operations would)
            x = np.asarray(x)
            return jax.device_put(np.concatenate([x, np.full(n - x.shape[0], fill, dtype=x.dtype)]))

        return FitData(
            beta=pad(self.beta, n_beta, np.asarray(self.beta)[0]),
            c_t=pad(self.c_t, n_beta, 0.0),
            c_q=pad(self.c_q, n_beta, 0.0),
            w_t=pad(self.w_t, n_beta, 0.0),
            w_q=pad(self.w_q, n_beta, 0.0),
            j=pad(self.j, n_j, np.asarray(self.j)[0]),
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
        return {
            **self.source.to_json(),
            "pitch_angle": self.pitch_angle,
            "points": self.points,
            "dropped": self.dropped,
        }


def _model_curves(model: CoefficientModel, beta: np.ndarray, j: np.ndarray):
    """C_T, C_Q at beta and K_T, K_Q at J, on the host (the one compiled program per model kind of
    `jaxprop.models.coefficient_jets`)."""
    c_t, c_q = coefficient_jets(model, beta, order=0)[0]
    k_t, k_q, _ = open_water_host(model, j)
    return c_t, c_q, k_t, k_q


def _efficiency_targets(j, k_t, k_q):
    """Efficiency targets on the thrusting range of the data (K_T > 0, K_Q > 0)."""
    keep = (k_t > 0) & (k_q > 0)
    return j[keep], (j * k_t / (2 * np.pi * np.where(k_q > 0, k_q, 1.0)))[keep], k_q[keep]


def _quadrant_factor(beta: np.ndarray, weights: tuple[float, ...]) -> np.ndarray:
    """The quadrant weight of each angle (quadrants of beta modulo 2 pi: [0, 90), [90, 180), ... deg)."""
    q = np.minimum((np.mod(beta, 2 * np.pi) // (0.5 * np.pi)).astype(int), 3)
    return np.asarray(weights, dtype=float)[q]


def _window_weight(beta: np.ndarray, windows) -> np.ndarray:
    """For data points: the largest weight of the windows holding each angle (0 outside every window)."""
    out = np.zeros_like(beta)
    for lo, hi, w in windows:
        inside = (np.mod(beta - lo, 2 * np.pi) + lo) <= hi
        out = np.where(inside, np.maximum(out, w), out)
    return out


def _describe(windows) -> str:
    return ", ".join(f"{np.rad2deg(lo):.4g}..{np.rad2deg(hi):.4g} deg" for lo, hi, _ in windows)


def fit_data(source: Any, config: FitConfig | None = None) -> tuple[FitData, Targets]:
    """Fit targets from any source (see `jaxprop.resolve` for the grammar, or pass a model, a polynomial or a data
    set of `jaxprop.data`). Returns the arrays and the `Targets` (source, facts, pitch angle, point counts).

    The residual points and their weights follow `config.residual_windows`, `config.quadrant_weights` and
    `config.residual_anchors`."""
    config = config or FitConfig()
    src = Source.of(source)
    obj = src.obj
    windows = config.residual_windows
    anchors = config.residual_anchors
    dropped = 0
    # A model, or data that are curves (an open-water polynomial): sampled where they hold; else measured points.
    curves = None if isinstance(obj, CoefficientModel) else obj.curves()
    if isinstance(obj, CoefficientModel) or curves is not None:
        facts = open_water_facts(obj) if isinstance(obj, CoefficientModel) else obj.facts()
        if not np.isfinite(facts.j_zero_thrust):
            raise ValueError(f"{src.text}: the thrust of this source does not vanish in the first quadrant")
        j = np.linspace(0.0, 0.98 * facts.j_zero_thrust, config.efficiency_points)
        if isinstance(obj, CoefficientModel):
            # `samples` points in each window, then the anchors as points of their own.
            parts = [np.linspace(lo, hi, config.samples) for lo, hi, _ in windows]
            weights = [np.full(config.samples, w) for _, _, w in windows]
            parts.append(np.asarray([b for b, _ in anchors], dtype=float))
            weights.append(np.asarray([w for _, w in anchors], dtype=float))
            beta, weight = np.concatenate(parts), np.concatenate(weights)
            anchor = np.arange(beta.size) >= beta.size - len(anchors)
            c_t, c_q, k_t, k_q = _model_curves(obj, beta, j)
        else:
            # An open-water polynomial covers the first quadrant only, up to its zero thrust.
            samples = obj.fit_samples(config.samples)
            beta, c_t, c_q = samples.beta, samples.c_t, samples.c_q
            assert curves is not None and c_t is not None and c_q is not None  # curves give both coefficients
            weight = _window_weight(beta, windows)
            keep = weight > 0
            beta, c_t, c_q, weight = beta[keep], c_t[keep], c_q[keep], weight[keep]
            anchor = np.zeros(beta.size, dtype=bool)  # no point of a polynomial is an anchor
            if not beta.size:
                raise ValueError(f"{src.text}: no point of this first-quadrant polynomial lies in {_describe(windows)}")
            k_t, k_q = curves(j)
        j, eta, kq = _efficiency_targets(j, k_t, k_q)
        weight = weight * _quadrant_factor(beta, config.quadrant_weights)
        w_t = weight
        w_q = weight.copy()
    else:
        samples = obj.fit_samples(config.samples)
        weight = _window_weight(samples.beta, windows)
        keep = weight > 0
        dropped = int(np.sum(~keep))
        if not np.any(keep):
            raise ValueError(
                f"{src.text}: no data point lies in the beta window(s) {_describe(windows)} (give a window that "
                "holds the data: --beta-range LO HI or --window LO HI W, in degrees)"
            )
        beta = samples.beta[keep]
        c_t = samples.c_t[keep] if samples.c_t is not None else np.zeros_like(beta)
        c_q = samples.c_q[keep] if samples.c_q is not None else np.zeros_like(beta)
        weight = weight[keep]
        # The data's facts from its first-quadrant samples, as an open-water table (interpolated between samples).
        facts = Samples(
            beta,
            samples.c_t[keep] if samples.c_t is not None else None,
            samples.c_q[keep] if samples.c_q is not None else None,
        ).facts()
        # Efficiency targets from first-quadrant samples with thrust and torque.
        q1 = np.mod(beta, 2 * np.pi) < 0.5 * np.pi
        if samples.c_t is not None and samples.c_q is not None and np.any(q1):
            jj = BLADE_SPEED_FACTOR * np.tan(np.mod(beta[q1], 2 * np.pi))
            scale = np.asarray(coefficient_scale(jj))
            j, eta, kq = _efficiency_targets(jj, c_t[q1] * scale, c_q[q1] * scale)
        else:
            j = eta = kq = np.zeros(0)
        # Anchors: the samples at an anchor's angle count again, with the anchor's weight.
        extra = [(np.flatnonzero(np.abs(np.angle(np.exp(1j * (beta - b)))) < 1e-9), w) for b, w in anchors]
        idx = np.concatenate([i for i, _ in extra]).astype(int) if extra else np.zeros(0, int)
        anchor = np.arange(beta.size + idx.size) >= beta.size
        weight = np.concatenate([weight, *[np.full(i.size, w) for i, w in extra]])
        beta = np.concatenate([beta, beta[idx]])
        c_t, c_q = np.concatenate([c_t, c_t[idx]]), np.concatenate([c_q, c_q[idx]])
        weight = weight * _quadrant_factor(beta, config.quadrant_weights)
        w_t = weight * (1.0 if samples.c_t is not None else 0.0)
        w_q = weight * (1.0 if samples.c_q is not None else 0.0)
    # At an anchor, thrust and torque count by their relative errors alike: the torque weight is scaled by
    # (C_T / ((2/0.7) C_Q))^2 there (bounded), since (2/0.7) C_Q is several times smaller than C_T at bollard.
    ratio = np.divide(c_t, TORQUE_ARM * c_q, out=np.ones_like(c_t), where=(c_q != 0) & (c_t != 0))
    w_q = np.where(anchor, w_q * np.clip(ratio**2, 0.01, 100.0), w_q)
    if beta.size > MAX_RESIDUAL_POINTS:
        raise ValueError(
            f"{src.text}: {beta.size:,} residual points in the window(s), more than {MAX_RESIDUAL_POINTS:,} "
            "(the memory of a fit grows with them); thin the data or narrow the window"
        )
    thrust_on = bool(np.any(w_t > 0)) and config.thrust_weight > 0
    torque_on = bool(np.any(w_q > 0)) and config.torque_weight > 0
    if not (thrust_on or torque_on):
        raise ValueError(
            f"{src.text}: every residual weight is 0 (windows {_describe(windows)}, quadrant weights "
            f"{' '.join(f'{w:g}' for w in config.quadrant_weights)}, thrust weight {config.thrust_weight:g}, torque "
            f"weight {config.torque_weight:g}): the fit would match nothing; give some residual a positive weight"
        )
    w_eta = np.ones_like(j)
    if j.size == 0:  # keep a (switched off) placeholder so that shapes stay non-empty
        j, eta, kq, w_eta = np.zeros(1), np.zeros(1), np.ones(1), np.zeros(1)
    phi = config.pitch_angle
    if phi is None and src.pitch_ratio is not None:
        phi = float(pitch_angle_from_ratio(src.pitch_ratio))
    data = FitData(*(jnp.asarray(x, dtype=float) for x in (beta, c_t, c_q, w_t, w_q, j, eta, kq, w_eta)))
    return data, Targets(src, facts, phi, int(beta.size), dropped)
