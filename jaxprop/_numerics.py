"""Small numerical helpers shared by the modules (autodiff-safe divisions)."""

from __future__ import annotations

import jax.numpy as jnp
from jax.typing import ArrayLike


def safe_ratio(num: ArrayLike, den: ArrayLike) -> jnp.ndarray:
    """`num / den`, with the IEEE limit `+-inf` (sign of num) where `den == 0` and 0 where both are 0.

    The double `where` keeps the division away from 0 so that gradients at those points are 0, not NaN.
    """
    num = jnp.asarray(num)
    den = jnp.asarray(den)
    zero = den == 0
    ratio = num / jnp.where(zero, 1.0, den)
    limit = jnp.where(num == 0, 0.0, jnp.sign(num) * jnp.inf)
    return jnp.where(zero, limit, ratio)
