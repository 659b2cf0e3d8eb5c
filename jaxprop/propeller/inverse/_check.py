"""The refusal of `jaxprop.propeller.inverse`: a propeller whose thrust is not strictly monotone in shaft speed has no
unique inverse, so it is refused before anything is solved (`jaxprop.propeller.inverse` docstring, "Refusal"): on the
host for concrete models (cached per distinct model), inside the computation for traced ones."""

from __future__ import annotations

import functools
from typing import Any

import equinox as eqx
import jax
import jax.core
import jax.numpy as jnp
import numpy as np

from ..._core import Array
from ...models import CoefficientModel, monotonicity, monotonicity_criterion
from .._propeller import Propeller

#: Angles of the in-graph monotonicity check (traced models only).
_TRACED_SAMPLES = 3600


def _is_traced(tree: Any) -> bool:
    return any(isinstance(leaf, jax.core.Tracer) for leaf in jax.tree.leaves(tree))


@functools.lru_cache(maxsize=64)
def _host_margin(model: CoefficientModel) -> tuple[float, float]:
    """`(min g, beta_deg)` of a concrete model, cached by value (models hash and compare by value)."""
    # Evaluated now even while a jit is tracing around the call (the model's parameters are constants there).
    with jax.ensure_compile_time_eval():
        # In the default float dtype: a float32 model under float64 would mix dtypes in the angle grid.
        canonical = jax.tree.map(
            lambda a: jnp.asarray(a, dtype=float) if jnp.issubdtype(jnp.asarray(a).dtype, jnp.floating) else a, model
        )
        report = monotonicity(canonical)
    return report.thrust_margin, report.thrust_worst_beta_deg


def _refusal(model: CoefficientModel, where: str) -> str:
    return (
        f"shaft_speed: the {model.display_name()} model is not monotone in shaft speed: g(beta) = 2 C_T cos(beta) - "
        f"C_T'(beta) sin(beta) < 0 {where}, so some thrust demands have several shaft speeds (docs/derivations.md, "
        "'Inverse thrust map'). Fit a monotone L-, H- or harmonic model (jaxprop fit) and invert that."
    )


def check_invertible(propeller: Propeller) -> float:
    """Check on the host that `propeller`'s thrust is strictly monotone in n, so that `shaft_speed` has one answer.

    Returns the margin `min over beta of g(beta)` (dimensionless, >= 0). Raises a ValueError naming the model and
    the advance angle where `g < 0` (or where it is NaN), or if the propeller has origin smoothing. The model's
    parameters must be concrete (not traced); results are cached per distinct model.
    """
    if not isinstance(propeller, Propeller):
        raise TypeError(f"shaft_speed: propeller must be a Propeller, got {type(propeller).__name__}")
    if propeller.origin_radius > 0:
        raise ValueError(
            f"shaft_speed: the propeller has origin smoothing (origin_radius = {propeller.origin_radius} m/s), which "
            "breaks the homogeneity the inverse relies on and in general its monotonicity; invert the unsmoothed "
            "propeller (propeller.smoothed(0.0))"
        )
    if _is_traced(propeller.model):
        raise ValueError("check_invertible: the propeller's model is traced; call it outside jit/vmap/grad")
    # The cache compares models by value (jnp operations): concretely, also while a jit is tracing around the call.
    with jax.ensure_compile_time_eval():
        margin, beta_deg = _host_margin(propeller.model)
    if not (np.isfinite(margin) and margin >= 0):
        raise ValueError(_refusal(propeller.model, f"at beta = {beta_deg:.2f} deg (min g = {margin:.4g})"))
    return margin


def _traced_check(model: CoefficientModel, n: Array, dtype) -> Array:
    """`n`, with an equinox runtime error if g < 0 on a grid of angles (for traced models; see the
    `jaxprop.propeller.inverse` docstring, "Refusal")."""
    beta = jnp.linspace(-jnp.pi, jnp.pi, _TRACED_SAMPLES, endpoint=False, dtype=dtype)
    g_min = jnp.min(monotonicity_criterion(model, beta))
    return eqx.error_if(n, ~(g_min >= 0), _refusal(model, "on a grid of 0.1 deg"))
