"""One compiled program per model kind for every host-side analysis of a model's curves: `coefficient_jets`.

The constraint checks, open-water facts, metrics and fit targets evaluate a model's C_T and C_Q on grids, at
bisection and Newton points, and at data points, each of a different length. Compiling each analysis (and each
length) separately cost a fit some twenty XLA programs. Here one program, for a fixed block of `JET_BLOCK` points,
returns C_T, C_Q and their first three derivatives in beta; a call of any length is cut into blocks (the last one
padded), so a model kind compiles once, whatever is asked of it. A kind with a closed NumPy form
(`CoefficientModel.host_coefficient_derivatives`: the Fourier series of the published data sets, and the H- and
L-models, harmonics 1 and 3) compiles nothing.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import ExportedProgram
from ._base import CoefficientModel

__all__ = ["JET_BLOCK", "JET_ORDER", "coefficient_jets", "coefficient_jets_cs"]

#: Points per compiled call (the constraint checks' 14400-point grid fits in one).
JET_BLOCK = 16384
#: The highest derivative in beta returned (the Newton refinement of the monotonicity margin needs C''').
JET_ORDER = 3


def _jets_of(model: CoefficientModel, cos_b: jax.Array, sin_b: jax.Array, order: jax.Array) -> jax.Array:
    def values():
        done = model.coefficient_derivatives_cs(cos_b, sin_b, 0)
        return jnp.concatenate([done, jnp.zeros((JET_ORDER, *done.shape[1:]), done.dtype)])

    def every_order():
        return model.coefficient_derivatives_cs(cos_b, sin_b, JET_ORDER)

    # The order is a traced argument (one program): values alone, the common request (zero searches, facts,
    # metrics), cost what the model costs; any derivative gets all of them. Two branches, not one per order: each
    # branch is compiled, and four doubled the program's XLA time (2.1 s against 1.3 s for the O-model).
    return jax.lax.cond(order == 0, values, every_order)


# Exported and kept when a program cache is set (the CLI's): a later process neither traces nor lowers it.
_jets = ExportedProgram("model-jets", _jets_of)


def _float_dtype():
    # float64 when the caller enabled it, float32 otherwise (what jnp.asarray(1.0) would give).
    return jax.dtypes.canonicalize_dtype(np.float64)


def coefficient_jets_cs(
    model: CoefficientModel, cos_b: ArrayLike, sin_b: ArrayLike, order: int = JET_ORDER
) -> np.ndarray:
    """C_T and C_Q and their derivatives in beta up to `order` (0 to `JET_ORDER`), at the advance angles with the given
    cosines and sines (on the unit circle, any shape; flattened): a NumPy array of shape `(JET_ORDER + 1, 2, points)`,
    `[k, 0]` the k-th derivative of C_T, `[k, 1]` that of C_Q (per radian^k). Order 0 gives values and zeros; any
    higher order gives every derivative up to `JET_ORDER` (computed together).

    Concrete models only (the values come back to the host); compiled once per model kind and dtype, or computed in
    NumPy by a kind that has a host form (`CoefficientModel.host_coefficient_derivatives`: O, H, L).
    """
    dtype = _float_dtype()
    c = np.asarray(cos_b, dtype=dtype).ravel()
    s = np.asarray(sin_b, dtype=dtype).ravel()
    if isinstance(order, bool) or order not in range(JET_ORDER + 1):
        raise ValueError(f"coefficient_jets_cs: order must be 0 to {JET_ORDER}, got {order!r}")
    if c.shape != s.shape:
        raise ValueError(f"coefficient_jets_cs: cos_b and sin_b differ in size ({c.size} and {s.size})")
    out = np.zeros((JET_ORDER + 1, 2, c.size), dtype=dtype)
    highest = 0 if order == 0 else JET_ORDER
    host = model.host_coefficient_derivatives(c.astype(np.float64), s.astype(np.float64), highest)
    if host is not None:  # a kind with a closed NumPy form (O, H, L) compiles nothing
        out[: host.shape[0]] = host
        return out
    for start in range(0, c.size, JET_BLOCK):
        stop = min(start + JET_BLOCK, c.size)
        block_c = np.ones(JET_BLOCK, dtype=dtype)  # padding at beta = 0, where every model is finite
        block_s = np.zeros(JET_BLOCK, dtype=dtype)
        block_c[: stop - start] = c[start:stop]
        block_s[: stop - start] = s[start:stop]
        jets = _jets(model, block_c, block_s, np.asarray(order, dtype=np.int32))
        out[..., start:stop] = np.asarray(jets)[..., : stop - start]
    return out


def coefficient_jets(model: CoefficientModel, beta: ArrayLike, order: int = JET_ORDER) -> np.ndarray:
    """`coefficient_jets_cs` at advance angles beta (radians, any shape; flattened)."""
    b = np.asarray(beta, dtype=_float_dtype()).ravel()
    return coefficient_jets_cs(model, np.cos(b), np.sin(b), order)
