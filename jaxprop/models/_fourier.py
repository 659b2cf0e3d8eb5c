"""The O-model of `jaxprop.models`: `FourierModel`, a Fourier series in beta evaluated from (cos beta, sin beta)
by Clenshaw's recurrence in blocks, and `fourier_series` with its hand-written JVP."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import Array, check_equal_vectors, float_array, origin_disk, overflow_scale
from ._base import CoefficientModel, fourier_derivatives_host


class FourierModel(CoefficientModel):
    """The O-model: `C_T(beta) = sum_k A_T[k] cos(k beta) + B_T[k] sin(k beta)`, k = 0..K, and C_Q likewise.

    Coefficients are plain (the published tables' `100 C_T*` and `-1000 C_Q*` already divided out), so that
    C_T > 0 and C_Q > 0 in ahead running. `B_T[0]` and `B_Q[0]` multiply sin(0) and have no effect.

    Two evaluations, equal to rounding (static, chosen at construction):

    - `"recurrence"` (default, for large batches): Clenshaw's recurrence on `cos beta` in blocks of 10 harmonics
      (`fourier_series`), about 3 flops per harmonic and coefficient vector, unrolled into one fused elementwise
      kernel per output, with a custom JVP; no transcendental function per harmonic.
    - `"harmonic"` (for small, deeply differentiated code such as a simulation inside `lax.scan` under
      `jax.hessian`): `beta = atan2(sin, cos)` once, then `cos(k beta)`, `sin(k beta)` as one vector over k. Its
      graph does not grow with K, so second derivatives through many RK4 stages compile in seconds instead of
      minutes.

    **Arguments:**

    - `a_t`, `b_t`, `a_q`, `b_q`: array-likes of shape `(K + 1,)`, all of the same length.
    - `evaluation`: `"recurrence"` or `"harmonic"`.
    """

    kind: ClassVar[str] = "O"
    source_kind: ClassVar = "fourier"

    a_t: Array
    b_t: Array
    a_q: Array
    b_q: Array
    evaluation: str = eqx.field(static=True)

    def __init__(
        self,
        a_t: ArrayLike | Sequence[float],
        b_t: ArrayLike | Sequence[float],
        a_q: ArrayLike | Sequence[float],
        b_q: ArrayLike | Sequence[float],
        evaluation: str = "recurrence",
    ):
        if evaluation not in ("recurrence", "harmonic"):
            raise ValueError(f"FourierModel: evaluation must be 'recurrence' or 'harmonic', got {evaluation!r}")
        self.evaluation = evaluation
        check_equal_vectors("FourierModel", {"a_t": a_t, "b_t": b_t, "a_q": a_q, "b_q": b_q})
        self.a_t = float_array(a_t)
        self.b_t = float_array(b_t)
        self.a_q = float_array(a_q)
        self.b_q = float_array(b_q)

    @property
    def harmonics(self) -> int:
        """The highest harmonic K."""
        return self.a_t.shape[0] - 1

    def fourier_series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        a_t, b_t, a_q, b_q = (np.asarray(c, dtype=float) for c in (self.a_t, self.b_t, self.a_q, self.b_q))
        return a_t, b_t, a_q, b_q

    def describe(self) -> dict[str, Any]:
        return {"kind": self.kind, "harmonics": self.harmonics}

    def summary(self) -> str:
        return f"O-model (Fourier series, K = {self.harmonics})"

    def with_evaluation(self, evaluation: str) -> FourierModel:
        """The same series evaluated by `evaluation` (`"recurrence"` or `"harmonic"`, see the class)."""
        return FourierModel(self.a_t, self.b_t, self.a_q, self.b_q, evaluation=evaluation)

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        if self.evaluation == "harmonic":
            beta = jnp.arctan2(jnp.asarray(sin_b), jnp.asarray(cos_b))[..., None]
            kb = jnp.arange(self.a_t.shape[0], dtype=beta.dtype) * beta
            ck, sk = jnp.cos(kb), jnp.sin(kb)
            return ck @ self.a_t + sk @ self.b_t, ck @ self.a_q + sk @ self.b_q
        a = jnp.stack([self.a_t, self.a_q])
        b = jnp.stack([self.b_t, self.b_q])
        c_t, c_q = fourier_series(a, b, jnp.asarray(cos_b), jnp.asarray(sin_b))
        return c_t, c_q

    def coefficient_derivatives_cs(self, cos_b: ArrayLike, sin_b: ArrayLike, order: int) -> Array:
        """See `CoefficientModel.coefficient_derivatives_cs`. The derivatives of a Fourier series are Fourier series:
        `d/dbeta (a_k cos k beta + b_k sin k beta)` has coefficients `(k b_k, -k a_k)`, so every order up to `order`
        is one more row of the same `fourier_series` call (no nested differentiation of the recurrence, whose graph
        grows with each order)."""
        if self.evaluation == "harmonic":
            return super().coefficient_derivatives_cs(cos_b, sin_b, order)
        k = jnp.arange(self.a_t.shape[0], dtype=self.a_t.dtype)
        a, b = jnp.stack([self.a_t, self.a_q]), jnp.stack([self.b_t, self.b_q])
        rows_a, rows_b = [a], [b]
        for _ in range(order):
            a, b = k * b, -k * a
            rows_a.append(a)
            rows_b.append(b)
        values = fourier_series(
            jnp.concatenate(rows_a), jnp.concatenate(rows_b), jnp.asarray(cos_b), jnp.asarray(sin_b)
        )
        return jnp.stack(values).reshape(order + 1, 2, *values[0].shape)

    def host_coefficient_derivatives(self, cos_b: np.ndarray, sin_b: np.ndarray, order: int) -> np.ndarray:
        """See `CoefficientModel.host_coefficient_derivatives`: the derivative series in NumPy
        (`fourier_derivatives_host`).

        Why on the host: a fit evaluates its source's series at its few hundred data points and over the report's
        circle; NumPy does that in milliseconds, where the compiled program cost every cold process about 1.2 s of
        tracing and XLA (docs/performance.md)."""
        return fourier_derivatives_host(self.fourier_series(), cos_b, sin_b, order)

    def scaled_coefficients(self, x: ArrayLike, y: ArrayLike) -> tuple[Array, Array]:
        """`(r^2 C_T, r^2 C_Q)` at the section velocity `(x, y)`, with the conventions of
        `CoefficientModel.scaled_coefficients` (0 with all derivatives inside the origin disk, +-inf where r^2
        overflows).

        For the `"recurrence"` evaluation, C_T and C_Q each take the direction `(x, y) / r` themselves, C_Q's from
        `(x, y) / 2` (the same quotient exactly: halving is exact, and `sqrt(q / 4) = sqrt(q) / 2`), with a sqrt and
        two divisions. Why: XLA:CPU emits one loop per output and does not fuse an expensive operation (sqrt,
        division) into two of them, so a shared direction was written to memory and read back by both loops (5
        kernels, 3 intermediate arrays); and its float64 rsqrt is a scalar loop. With a direction per output the
        whole of T and of Q are one loop each, reading only (n, v_a) (benchmarks/kernel_bench.py).
        """
        if self.evaluation == "harmonic":
            return super().scaled_coefficients(x, y)
        x, y = jnp.asarray(x), jnp.asarray(y)
        dtype = jnp.result_type(x, y)
        # Behind a barrier XLA sees the scale as a runtime scalar: it would otherwise reassociate (s x)^2 into
        # x^2 s^2, which overflows where x^2 does.
        scale = jax.lax.optimization_barrier(jnp.asarray(overflow_scale(dtype), dtype))
        out = []
        for a, b, half in ((self.a_t, self.b_t, 0.5), (self.a_q, self.b_q, 0.25)):
            # r^2 per output as well, as (h x)^2 + (h y)^2 over h^2 with h = 1/2 for C_T and 1/4 for C_Q: the same
            # value (scaling by powers of two is exact; it can underflow only deep inside the origin disk), but not
            # one array shared by the two loops.
            hx, hy = half * x, half * y
            q = hx * hx + hy * hy
            r2 = q / (half * half)
            inside, overflow = origin_disk(r2), r2 == jnp.inf
            # Where r^2 overflows, the direction comes from (x, y) scaled by a power of two (`overflow_scale`).
            # Written with constant factors and `where`, not `scaled_components`' selected factor k: XLA:CPU does
            # not fuse k (x, y) into a loop that reads it twice, and wrote it to memory.
            xs, ys = (half * scale) * x, (half * scale) * y
            q = jnp.where(overflow, xs * xs + ys * ys, q)
            # Double `where`: inside the disk the direction is beta = 0 with zero derivative.
            rho = jnp.sqrt(jnp.where(inside, 1.0, q))
            u, v = jnp.where(overflow, xs, hx), jnp.where(overflow, ys, hy)
            cos_b, sin_b = jnp.where(inside, 1.0, u / rho), jnp.where(inside, 0.0, v / rho)
            (c,) = fourier_series(a[None], b[None], cos_b, sin_b)
            # r^2 C, 0 inside the disk; where r^2 overflowed a coefficient exactly 0 gives 0, not inf * 0 = NaN.
            out.append(jnp.where(inside | (overflow & (c == 0)), 0.0, r2 * c))
        return out[0], out[1]


#: Harmonics per Clenshaw block in `fourier_series`: the recurrence is a dependency chain, one FMA per harmonic, so
#: a single chain of 30 runs at its latency (about 4 cycles per step), not at the FMA units' throughput. Blocks of
#: 10 give 2 (cos and sin coefficients) x 3 independent chains per series, as many as fit the 16 AVX2 registers,
#: and keep each chain short.
CLENSHAW_BLOCK = 10


@jax.custom_jvp
def fourier_series(a: Array, b: Array, cos_b: Array, sin_b: Array) -> tuple[Array, ...]:
    """Fourier series `sum_k a[i, k] cos(k beta) + b[i, k] sin(k beta)` for each row i, from `(cos beta, sin beta)`.

    **Arguments:**

    - `a`, `b`: arrays of shape `(m, K + 1)`, one series per row.
    - `cos_b`, `sin_b`: cos and sin of the advance angle; must lie on the unit circle.

    **Returns:** a tuple of m arrays of the broadcast shape of `cos_b` and `sin_b`.

    Evaluated by Clenshaw's recurrence in blocks of `CLENSHAW_BLOCK` harmonics (`clenshaw_block`), unrolled at
    trace time (K is static) so that XLA fuses each series into one elementwise kernel: about 3 flops (one FMA,
    one subtraction) per harmonic and coefficient vector, and no harmonic array is formed. The block starting at
    harmonic p + 1 is rotated by `z^p = cos(p beta) + i sin(p beta)`, from `angle_harmonics` (3 complex products
    for K = 30). Rounding: a few eps times `sum_k |a_k| + |b_k|`, as the angle-addition sum it replaced (tests:
    1e-13 against a NumPy sum with one cos/sin per harmonic in float64, 1e-5 in float32).

    Derivatives are those of `C(atan2(sin_b, cos_b))`: `dC = C'(beta) (c ds - s dc)` with `C'` the series of
    coefficients `(k b_k, -k a_k)`, evaluated by this same function in the same pass as the value. Differentiating
    the unrolled recurrence instead would build a graph that grows with every order.
    """
    c = jnp.asarray(cos_b)
    s = jnp.asarray(sin_b)
    shape = jnp.broadcast_shapes(c.shape, s.shape)
    dtype = jnp.result_type(c, s, a, b)
    c, s = jnp.broadcast_to(c, shape).astype(dtype), jnp.broadcast_to(s, shape).astype(dtype)
    a, b = jnp.asarray(a, dtype), jnp.asarray(b, dtype)
    order = a.shape[1] - 1
    starts = list(range(1, order + 1, CLENSHAW_BLOCK))
    rotation = angle_power(c, s)
    c2 = c + c
    sums = []
    for i in range(a.shape[0]):
        total = jnp.full(shape, a[i, 0], dtype=dtype)
        for start in starts:
            stop = min(start + CLENSHAW_BLOCK, order + 1)
            a_c, a_s = clenshaw_block(a[i, start:stop], c, s, c2)
            b_c, b_s = clenshaw_block(b[i, start:stop], c, s, c2)
            # The block is Re(z^p P) with P = sum_m (a - i b)_(p+m) z^m = (a_c + b_s) + i (a_s - b_c).
            if start == 1:
                total = total + (a_c + b_s)
            else:
                cp, sp = rotation(start - 1)
                total = total + (cp * (a_c + b_s) - sp * (a_s - b_c))
        sums.append(total)
    return tuple(sums)


def clenshaw_block(w: Array, cos_b: Array, sin_b: Array, two_cos_b: Array) -> tuple[Array, Array]:
    """`(sum_m w[m-1] cos(m beta), sum_m w[m-1] sin(m beta))`, m = 1..len(w), by Clenshaw's recurrence.

    `y_m = w_m + 2 cos(beta) y_(m+1) - y_(m+2)` from m = len(w) down to 1 (y beyond the end 0); then the cosine
    sum is `cos(beta) y_1 - y_2` and the sine sum `sin(beta) y_1` (cos(m beta) and sin(m beta)/sin(beta) are the
    Chebyshev polynomials T_m and U_(m-1) of cos(beta), which obey that recurrence). Written
    `2c y_(m+1) + (w_m - y_(m+2))`: the subtraction does not wait for the previous step, so each step adds one FMA
    latency to the chain, not an FMA and an addition. `two_cos_b` is `2 cos(beta)`, shared by every chain.
    """
    n = w.shape[0]
    y1 = jnp.broadcast_to(w[n - 1], two_cos_b.shape)
    y2 = None
    for m in range(n - 2, -1, -1):
        y1, y2 = two_cos_b * y1 + (w[m] if y2 is None else w[m] - y2), y1
    return (cos_b * y1 if y2 is None else cos_b * y1 - y2), sin_b * y1


def angle_power(cos_b: Array, sin_b: Array):
    """`power(k) -> (cos(k beta), sin(k beta))`, k >= 1, by the products of `angle_harmonics` (the same tree, so the
    same rounding), forming only the harmonics that the requested ones need (memoised)."""
    known: dict[int, tuple[Array, Array]] = {1: (cos_b, sin_b)}

    def power(k: int) -> tuple[Array, Array]:
        if k not in known:
            if k % 2 == 0:
                c, s = power(k // 2)
                known[k] = (c * c - s * s, 2.0 * c * s)
            else:
                p = 1 << (k.bit_length() - 1)
                (c1, s1), (c2, s2) = power(p), power(k - p)
                known[k] = (c1 * c2 - s1 * s2, s1 * c2 + c1 * s2)
        return known[k]

    return power


def angle_harmonics(cos_b: Array, sin_b: Array, order: int) -> list[tuple[Array, Array]]:
    """`[(cos(k beta), sin(k beta)) for k = 1..order]` from `(cos beta, sin beta)`, with no transcendental call.

    Each harmonic is one complex product of two earlier ones, `z^k = z^(k/2) z^(k/2)` (k even) or
    `z^k = z^p z^(k-p)` (p the largest power of two below k), with `z = cos beta + i sin beta`: as many products
    as the step-by-step recurrence `z^(k+1) = z^k z`, but a dependency chain of log2(order) products instead of
    `order`. The chain length matters: XLA's CPU loop fusion can re-evaluate a fused operand once per use, and each
    product is read twice by the next. It did so for the vmapped `jax.hessian` of a scalar such as
    `Propeller.thrust` (not for the Hessian of the stacked `(T, Q)`): along the chain of 30 the cost grew by a
    factor of about 1.7 per harmonic, 39 s to compile and 2.9 s per call at 1000 points, against 2 s and 0.7 ms
    with this chain of 5. The rounding is that of the recurrence (an angle error of about k eps in z^k).
    """
    powers = [(cos_b, sin_b)]
    for k in range(2, order + 1):
        if k % 2 == 0:
            c, s = powers[k // 2 - 1]
            powers.append((c * c - s * s, 2.0 * c * s))
        else:
            p = 1 << (k.bit_length() - 1)
            (c1, s1), (c2, s2) = powers[p - 1], powers[k - p - 1]
            powers.append((c1 * c2 - s1 * s2, s1 * c2 + c1 * s2))
    return powers[:order]


def _fourier_series_jvp(primals, tangents):
    a, b, c, s = primals
    da, db, dc, ds = tangents
    m = a.shape[0]
    k = jnp.arange(a.shape[1], dtype=a.dtype)
    # One set of harmonics for both the value and the slope C'(beta) (coefficients (k b, -k a)): stacking the rows
    # keeps the graph of every derivative order to a single unrolled evaluation, so that Hessians compile fast.
    series = fourier_series(jnp.concatenate([a, k * b]), jnp.concatenate([b, -k * a]), c, s)
    out, slope = series[:m], series[m:]
    # Tangents known to be zero arrive as SymbolicZero: skip their work (the usual case is a derivative with respect
    # to (n, v_a) only, where the coefficients have no tangent).
    d_beta = 0.0
    if not _is_zero(ds):
        d_beta = d_beta + c * ds
    if not _is_zero(dc):
        d_beta = d_beta - s * dc
    d_out = [d * d_beta for d in slope]
    if not (_is_zero(da) and _is_zero(db)):
        # The series is linear in its coefficients: their tangent is the series of the tangent coefficients. A
        # separate call: the primal output must not depend on tangents (reverse mode linearises this rule).
        da = jnp.zeros_like(a) if _is_zero(da) else da
        db = jnp.zeros_like(b) if _is_zero(db) else db
        d_out = [x + y for x, y in zip(d_out, fourier_series(da, db, c, s), strict=True)]
    shape = out[0].shape
    return out, tuple(jnp.broadcast_to(d, shape).astype(o.dtype) for d, o in zip(d_out, out, strict=True))


def _is_zero(tangent) -> bool:
    return isinstance(tangent, jax.custom_derivatives.SymbolicZero)


fourier_series.defjvp(_fourier_series_jvp, symbolic_zeros=True)
