"""The fit objective: a weighted residual vector, with exterior penalties for the constraints that the
parametrisation does not satisfy by construction (monotone thrust, thrust zero before torque zero)."""

from __future__ import annotations

import math
from typing import Any

import jax
import jax.numpy as jnp

from .._core import TORQUE_ARM
from ..analysis import open_water
from ..models import CoefficientModel, monotonicity_criterion
from ._config import FitConfig, Settings
from ._targets import FitData

__all__ = ["PENALTY_GRID", "PENALTY_MARGIN", "residual_vector", "residuals"]

#: Points of the constraint penalties over the full circle (0.5 deg apart).
PENALTY_GRID = 720
#: The penalties aim at this small positive margin (above the dip of g between penalty grid points, ~1e-5), so
#: that the exterior penalty's O(1 / weight^2) shortfall still leaves the constraint satisfied.
PENALTY_MARGIN = 1e-4


def residual_vector(model: CoefficientModel, data: FitData, settings: Settings, penalty: jax.Array) -> jax.Array:
    """The residuals of `model` against `data`: C_T, (2/0.7) C_Q and efficiency-shape terms, each block normalised
    so that weights mean the same whatever the number of samples; plus, if constrained, `penalty` times the
    constraint shortfalls."""
    c_t, c_q = model.coefficients(data.beta)
    n = jnp.sqrt(jnp.maximum(jnp.sum(data.w_t) + jnp.sum(data.w_q), 1.0))
    r_t = settings.thrust_weight * jnp.sqrt(data.w_t) * (c_t - data.c_t) / n
    r_q = settings.torque_weight * jnp.sqrt(data.w_q) * TORQUE_ARM * (c_q - data.c_q) / n
    k_t, k_q, _ = open_water(model, data.j)
    n_eta = jnp.sqrt(jnp.maximum(jnp.sum(data.w_eta), 1.0))
    # (J K_T - 2 pi eta_data K_Q) / (2 pi K_Q_data) = (eta_model - eta_data) K_Q / K_Q_data: linear in the model's
    # coefficients, so finite and well scaled where K_Q goes to 0 (eta_model itself would not be).
    r_eta = (
        settings.eta_weight
        * jnp.sqrt(data.w_eta)
        * (data.j * k_t - 2.0 * jnp.pi * data.eta * k_q)
        / (2.0 * jnp.pi * data.kq)
        / n_eta
    )
    parts = [r_t, r_q, r_eta]
    if settings.constrained:
        grid = jnp.linspace(-jnp.pi, jnp.pi, PENALTY_GRID, endpoint=False)
        g = monotonicity_criterion(model, grid, 0)
        parts.append(penalty * jax.nn.relu(PENALTY_MARGIN - g) / math.sqrt(PENALTY_GRID))
        # Thrust zero before torque zero: C_Q > 0 wherever C_T > 0 in the first quadrant.
        q1 = jnp.linspace(0.0, 0.5 * jnp.pi, PENALTY_GRID // 4)
        ct1, cq1 = model.coefficients(q1)
        parts.append(penalty * jnp.where(ct1 > 0, jax.nn.relu(PENALTY_MARGIN - cq1), 0.0) / math.sqrt(q1.size))
    return jnp.concatenate(parts)


def residuals(params: dict[str, Any] | Any, data: FitData, config: Any = None) -> jax.Array:
    """The objective's residual vector at physical parameters (a dict, or values in the order of `config.free`),
    without constraint penalties: the function that a plain least-squares solver (e.g. scipy's) would minimise.
    The pitch angle comes from `params`, `config.fixed` or `config.pitch_angle`, in that order."""
    import dataclasses

    config = config or FitConfig()
    if not isinstance(params, dict):
        params = dict(zip(config.free, params, strict=True))
    full: dict[str, Any] = dict(config.fixed)
    if config.pitch_angle is not None:
        full.setdefault("pitch_angle", config.pitch_angle)
    full.update(params)
    if "pitch_angle" not in full:
        raise ValueError("residuals: the pitch angle is not given (params, config.fixed or config.pitch_angle)")
    settings = dataclasses.replace(config, constrained=False).settings(full["pitch_angle"])
    model = config.parametrisation.build({k: jnp.asarray(v, dtype=float) for k, v in full.items()})
    return residual_vector(model, data, settings, jnp.asarray(0.0))
