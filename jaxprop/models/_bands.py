"""The uncertainty of a model's curves, as what every consumer needs of it: +-1 sigma bands over the advance angle
(a fit's Laplace posterior, `jaxprop.fitting.Posterior`, is one). Defined here, below the data layer and the
exports, so that a resolved source and an exported table can carry the bands of their model."""

from __future__ import annotations

import abc

import equinox as eqx
import jax
from jax.typing import ArrayLike

__all__ = ["AbstractBands"]


class AbstractBands(eqx.Module):
    """+-1 sigma bands of C_T(beta) and C_Q(beta) (plain coefficients, docs/conventions.md)."""

    @abc.abstractmethod
    def bands(self, beta: ArrayLike) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
        """`(C_T mean, C_T sd, C_Q mean, C_Q sd)` at advance angles `beta` (radians), broadcast like `beta`."""
