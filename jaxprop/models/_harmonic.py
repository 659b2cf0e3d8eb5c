"""The harmonic lift/drag model of order K: trigonometric polynomials in the lift/drag frame, passive by construction.

In the lift/drag frame of docs/conventions.md ("Lift and drag frame"), with `alpha = phi - beta`:

* `c_L(alpha) = sum_{k=0..K} a_k cos(k alpha) + b_k sin(k alpha)` (`b_0` multiplies sin 0 and has no effect);
* `c_D(alpha) = |h(alpha)|^2`, `h(alpha) = sum_{k=0..K} z_k e^{i k alpha}`, `z_k = zr_k + i zi_k`.

The drag is >= 0 at every angle by construction, so the model is passive (docs/derivations.md, "Power balance and
passivity") whatever its parameters, and by the Fejér–Riesz theorem every nonnegative trigonometric polynomial of order
K is such a `|h|^2` (docs/derivations.md, "Exact passivity for higher-order drag (Fejér–Riesz)"). The L-model is the
member with harmonics 0 and 2 only (`HarmonicModel.from_lmodel`). Odd harmonics in alpha become even harmonics of
C_T, C_Q in beta and break the symmetry `C(beta + pi) = -C(beta)` of the H- and L-models (docs/derivations.md,
"Symmetry of odd-harmonic models"), so ahead and astern characteristics can differ.

Evaluation. The rotation `C_T = c_L cos(beta) - c_D sin(beta)`, `(2/0.7) C_Q = c_L sin(beta) + c_D cos(beta)` turns
the order-K polynomials in alpha into Fourier series of order K + 1 in beta. Their coefficients are computed once per
call from the parameters (a few dozen operations, parameter-only), and the series are evaluated per point by the
blocked Clenshaw recurrence from `(cos beta, sin beta) = (x, y) / r` (`jaxprop.models.fourier_series`), without atan2,
sin or cos per point.
"""

from __future__ import annotations

import functools
import numbers
import warnings
from collections.abc import Sequence
from typing import Any, ClassVar

import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.typing import ArrayLike

from .._core import TORQUE_ARM, Array, check_equal_vectors, check_finite, float_array
from ._base import CoefficientModel
from ._fourier import FourierModel, fourier_series
from ._sinusoidal import LModel

__all__ = ["HarmonicModel"]

_JSON_KEYS = ("a", "b", "zr", "zi", "pitch_angle")


class HarmonicModel(CoefficientModel):
    """The harmonic lift/drag model of order K.

    `c_L(alpha) = sum_{k=0..K} a_k cos(k alpha) + b_k sin(k alpha)`,
    `c_D(alpha) = |sum_{k=0..K} (zr_k + i zi_k) e^{i k alpha}|^2 >= 0`, with `alpha = phi - beta` (radians) and
    `(C_T, (2/0.7) C_Q)` the pair `(c_L, c_D)` rotated by beta (docs/conventions.md, "Lift and drag frame").

    Passive for every parameter value (c_D >= 0 at every angle). `C(beta + pi) = -C(beta)` holds iff c_L and c_D
    have no odd harmonics in alpha (the rotation by beta is invertible), i.e. iff `a_k = b_k = 0` for odd k and
    `w_m = sum_k z_{k+m} conj(z_k) = 0` for odd m, as when all nonzero z_k have one parity; odd harmonics make ahead
    and astern running differ.

    **Arguments** (all real; K, the order, is the common length minus 1 and is static):

    - `a`, `b`: lift coefficients, arrays of shape `(K + 1,)`; `b[0]` has no effect.
    - `zr`, `zi`: real and imaginary parts of the drag factor's coefficients `z_k`, shape `(K + 1,)`.
    - `pitch_angle`: phi in radians (a scalar).

    Like the L-model, the model depends on phi only through the coefficients rotated by `k phi`: fix phi from the
    geometry and fit the rest. The arrays hold `4K + 4` numbers, of which `4K + 2` are independent
    (`n_parameters`): `b[0]` has no effect and c_D does not change when every z_k is multiplied by the same phase
    `e^{i t}`.
    """

    kind: ClassVar[str] = "harmonic"
    ordered: ClassVar[bool] = True

    a: Array
    b: Array
    zr: Array
    zi: Array
    pitch_angle: Array

    def __init__(
        self,
        a: ArrayLike | Sequence[float],
        b: ArrayLike | Sequence[float],
        zr: ArrayLike | Sequence[float],
        zi: ArrayLike | Sequence[float],
        pitch_angle: ArrayLike,
    ):
        check_equal_vectors("HarmonicModel", {"a": a, "b": b, "zr": zr, "zi": zi}, "a, b, zr, zi (order + 1)")
        if np.ndim(pitch_angle) != 0:
            raise ValueError(f"HarmonicModel: pitch_angle must be a scalar, got shape {np.shape(pitch_angle)}")
        check_finite("HarmonicModel: pitch_angle", pitch_angle)
        self.a = float_array(a)
        self.b = float_array(b)
        self.zr = float_array(zr)
        self.zi = float_array(zi)
        self.pitch_angle = float_array(pitch_angle)

    # --- construction ---------------------------------------------------------------------------------------------

    @classmethod
    def from_lmodel(cls, lm: LModel, order: int = 2) -> HarmonicModel:
        """The L-model `lm` as a harmonic model of order `order` >= 2 (harmonics 0 and 2 set, the others zero).

        `c_Lmax sin 2(alpha - o_L) = a_2 cos 2 alpha + b_2 sin 2 alpha` with `a_2 = -c_Lmax sin(2 o_L)`,
        `b_2 = c_Lmax cos(2 o_L)`. The drag is `c_D = (c_Dmax + c_Dmin)/2 - (c_Dmax - c_Dmin)/2 cos 2(alpha - o_D)`
        `= |z_0 + z_2 e^{2 i alpha}|^2` with `z_0 = (sqrt(c_Dmax) + sqrt(c_Dmin))/2` (real) and
        `z_2 = -(sqrt(c_Dmax) - sqrt(c_Dmin))/2 e^{-2 i o_D}`: then `|z_0|^2 + |z_2|^2 = (c_Dmax + c_Dmin)/2` and the
        cross term `2 Re(z_2 conj(z_0) e^{2 i alpha}) = -2 |z_0| |z_2| cos 2(alpha - o_D)` with
        `2 |z_0| |z_2| = (c_Dmax - c_Dmin)/2`. Same pitch angle. Works on traced L-models too (no Python branch on
        values); the derivative with respect to c_Dmin is infinite at c_Dmin = 0 (the square root).
        """
        if not isinstance(lm, LModel):
            raise TypeError(f"HarmonicModel.from_lmodel: lm must be an LModel, got {type(lm).__name__}")
        if isinstance(order, bool) or not isinstance(order, numbers.Integral) or order < 2:
            raise ValueError(f"HarmonicModel.from_lmodel: order must be an integer >= 2, got {order!r}")
        order = int(order)
        dtype = lm.cl_max.dtype
        zeros = jnp.zeros(order + 1, dtype=dtype)
        a = zeros.at[2].set(-lm.cl_max * jnp.sin(2.0 * lm.o_l))
        b = zeros.at[2].set(lm.cl_max * jnp.cos(2.0 * lm.o_l))
        root_max, root_min = jnp.sqrt(lm.cd_max), jnp.sqrt(lm.cd_min)
        z0 = 0.5 * (root_max + root_min)
        z2 = 0.5 * (root_max - root_min)
        zr = zeros.at[0].set(z0).at[2].set(-z2 * jnp.cos(2.0 * lm.o_d))
        zi = zeros.at[2].set(z2 * jnp.sin(2.0 * lm.o_d))
        return cls(a, b, zr, zi, lm.pitch_angle)

    # --- description ----------------------------------------------------------------------------------------------

    @property
    def order(self) -> int:
        """The order K (highest harmonic in alpha; C_T and C_Q have harmonics up to K + 1 in beta)."""
        return self.a.shape[-1] - 1

    @property
    def n_parameters(self) -> int:
        """Independent parameters at fixed pitch angle: `4K + 2` (`2K + 1` for the lift, `2K + 1` for the drag)."""
        return 4 * self.order + 2

    def kind_name(self) -> str:
        """`"harmonic-K"` with K the order: the name `FitConfig.model`, `--model` and result files use."""
        return f"{self.kind}-{self.order}"

    def to_json(self) -> dict[str, Any]:
        """The parameters as a JSON-ready dict `{"kind": "harmonic-K", "a", "b", "zr", "zi", "pitch_angle"}` (K the
        order, angles in radians)."""
        return {
            "kind": self.kind_name(),
            "a": [float(x) for x in np.asarray(self.a)],
            "b": [float(x) for x in np.asarray(self.b)],
            "zr": [float(x) for x in np.asarray(self.zr)],
            "zi": [float(x) for x in np.asarray(self.zi)],
            "pitch_angle": float(self.pitch_angle),
        }

    @classmethod
    def _from_fields(cls, doc: dict[str, Any]) -> HarmonicModel:
        """Inverse of `to_json` (through `from_json`). Missing or unknown keys, an order that does not match the
        array lengths, and values that are not finite numbers raise a ValueError naming the field. The old form
        (`"kind": "harmonic"` with an `"order"` field) is read with a DeprecationWarning."""
        where = "HarmonicModel.from_json"
        doc = dict(doc)
        if doc.get("kind") == cls.kind:
            warnings.warn(
                f"{where}: 'kind': 'harmonic' with an 'order' field is the old form of the harmonic model; it is "
                "read, but write 'kind': 'harmonic-K' (K the order) without 'order' (jaxprop writes it so)",
                DeprecationWarning,
                stacklevel=4,
            )
            order = doc.pop("order", None)
        else:
            order = int(str(doc["kind"]).rsplit("-", 1)[1])
        unknown = sorted(str(k) for k in set(doc) - set(_JSON_KEYS) - {"kind"})
        missing = [k for k in _JSON_KEYS if k not in doc] + (["order"] if order is None else [])
        if unknown or missing:
            parts = ([f"unknown {', '.join(unknown)}"] if unknown else []) + (
                [f"missing {', '.join(missing)}"] if missing else []
            )
            raise ValueError(f"{where}: {'; '.join(parts)}")
        if isinstance(order, bool) or not isinstance(order, int) or order < 0:
            raise ValueError(f"{where}: field 'order' must be an integer >= 0, got {order!r}")
        arrays = {}
        for name in ("a", "b", "zr", "zi"):
            value = doc[name]
            if not isinstance(value, list) or len(value) != order + 1:
                raise ValueError(
                    f"{where}: field {name!r} must be a list of order + 1 = {order + 1} numbers, got {value!r}"
                )
            arrays[name] = [_json_number(where, f"{name}[{i}]", x) for i, x in enumerate(value)]
        phi = _json_number(where, "pitch_angle", doc["pitch_angle"])
        return cls(arrays["a"], arrays["b"], arrays["zr"], arrays["zi"], phi)

    # --- the lift/drag frame --------------------------------------------------------------------------------------

    def lift_drag(self, alpha: ArrayLike) -> tuple[Array, Array]:
        """`(c_L, c_D)` at angle of attack alpha in radians, from `cos(k alpha)`, `sin(k alpha)` directly.

        c_D is evaluated as `Re(h)^2 + Im(h)^2`: >= 0 in floating point too, exactly.
        """
        alpha = jnp.asarray(alpha)[..., None]
        ka = jnp.arange(self.order + 1, dtype=alpha.dtype) * alpha
        ck, sk = jnp.cos(ka), jnp.sin(ka)
        c_l = ck @ self.a + sk @ self._b_effective()
        re = ck @ self.zr - sk @ self.zi
        im = sk @ self.zr + ck @ self.zi
        return c_l, re * re + im * im

    def drag_coefficient(self, beta: ArrayLike) -> Array:
        """Drag coefficient c_D at advance angle beta (radians): `|h(phi - beta)|^2`, >= 0 exactly.

        Equal to rounding to the base class's `-C_T sin(beta) + (2/0.7) C_Q cos(beta)`, but never negative by a
        rounding error where the drag touches 0.
        """
        return self.lift_drag(self.pitch_angle - jnp.asarray(beta))[1]

    # --- the beta frame -------------------------------------------------------------------------------------------

    def lift_drag_harmonics(self) -> tuple[Array, Array, Array, Array]:
        """Cosine and sine coefficients in alpha of c_L and c_D: `(a_L, b_L, a_D, b_D)`, each of shape `(K + 1,)`,
        with `c(alpha) = sum_k a[k] cos(k alpha) + b[k] sin(k alpha)` and `b[0] = 0`.

        For the drag, `c_D = w_0 + 2 Re sum_{m>=1} w_m e^{i m alpha}` with the autocorrelation
        `w_m = sum_k z_{k+m} conj(z_k)`: `a_D[0] = w_0`, `a_D[m] = 2 Re w_m`, `b_D[m] = -2 Im w_m`.
        """
        z = jnp.stack([self.zr, self.zi])
        # One contraction with a constant tensor (`_drag_tensor`): the graph, and the compile time of Hessians
        # through it, does not grow with K.
        drag = jnp.einsum("cmpjqk,pj,qk->cm", jnp.asarray(_drag_tensor(self.order), dtype=z.dtype), z, z)
        return self.a, self._b_effective(), drag[0], drag[1]

    def fourier_coefficients(self) -> tuple[Array, Array, Array, Array]:
        """The model as Fourier series in beta: `(a_t, b_t, a_q, b_q)`, each of shape `(K + 2,)`, with
        `C_T(beta) = sum_k a_t[k] cos(k beta) + b_t[k] sin(k beta)` and C_Q likewise (`b[0] = 0`).

        alpha = phi - beta maps `a cos k alpha + b sin k alpha` to `(a cos k phi + b sin k phi) cos k beta +
        (a sin k phi - b cos k phi) sin k beta`; the rotation by beta, linear and independent of the parameters, is
        one constant matrix (`_rotation_matrix`). Parameter-only: K + 1 cos and sin calls in all.
        """
        a_l, b_l, a_d, b_d = self.lift_drag_harmonics()
        k = jnp.arange(self.order + 1, dtype=self.pitch_angle.dtype)
        cos_k, sin_k = jnp.cos(k * self.pitch_angle), jnp.sin(k * self.pitch_angle)
        p, q = jnp.stack([a_l, a_d]), jnp.stack([b_l, b_d])
        in_beta = jnp.concatenate([(p * cos_k + q * sin_k).ravel(), (p * sin_k - q * cos_k).ravel()])
        out = jnp.asarray(_rotation_matrix(self.order), dtype=in_beta.dtype) @ in_beta
        a_t, b_t, a_q, b_q = out.reshape(4, self.order + 2)
        return a_t, b_t, a_q, b_q

    def design_pitch_angle(self) -> Array:
        return self.pitch_angle

    def fourier_series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        a_t, b_t, a_q, b_q = (np.asarray(c, dtype=float) for c in self.fourier_coefficients())
        return a_t, b_t, a_q, b_q

    def describe(self) -> dict[str, Any]:
        return self.to_json()

    def summary(self) -> str:
        return f"{self.kind_name()} model (the harmonic model of order {self.order})"

    def to_fourier(self, evaluation: str = "recurrence") -> FourierModel:
        """The same C_T(beta), C_Q(beta) as a `FourierModel` with K + 1 harmonics (equal to rounding)."""
        return FourierModel(*self.fourier_coefficients(), evaluation=evaluation)

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        a_t, b_t, a_q, b_q = self.fourier_coefficients()
        c_t, c_q = fourier_series(jnp.stack([a_t, a_q]), jnp.stack([b_t, b_q]), jnp.asarray(cos_b), jnp.asarray(sin_b))
        return c_t, c_q

    def scaled_coefficients(self, x: ArrayLike, y: ArrayLike) -> tuple[Array, Array]:
        """`(r^2 C_T, r^2 C_Q)` at the section velocity `(x, y)` without trigonometric functions: one reciprocal square
        root per point, then the recurrence on `(c, s) = (x, y) / r`, i.e. `r^2 C = r^2 sum_k P_k(x, y) / r^k` with
        P_k the homogeneous harmonic forms of degree k, evaluated in the normalised variables so that nothing
        overflows for large K.

        As in the L-model's single-pass form, the function is identically 0 inside `r^2 <= sqrt(tiny)` (double
        `where`): value, gradient and Hessian 0 at the origin, finite just outside it (float32 and float64). Where
        `r^2` overflows (r > 1.8e19 in float32, 1.3e154 in float64), the direction is found from (x, y) scaled by a
        power of 2, so the result is `+-inf` with the sign of C(beta), or 0 where C(beta) is exactly 0, never NaN
        (the direction is exact up to r = 1 / tiny, 8.5e37 and 4.5e307, where 1/r itself leaves the normal range).
        """
        x = jnp.asarray(x)
        y = jnp.asarray(y)
        r2 = x * x + y * y
        info = jnp.finfo(r2.dtype)
        ok = r2 > jnp.sqrt(info.tiny)
        # Where r^2 overflows, 1/r is still representable: square (x, y) scaled by 2^-(maxexp/2 + 1) and scale the
        # reciprocal root back. The scale lives inside the one kernel that computes 1/r (the (c, s) are formed from
        # x, y and 1/r where they are used), so that XLA materialises only 1/r, as for the L-model.
        shrink = jnp.where(r2 > info.max, 2.0 ** -(info.maxexp // 2 + 1), 1.0).astype(r2.dtype)
        xs, ys = x * shrink, y * shrink
        inv_r = lax.rsqrt(jnp.where(ok, xs * xs + ys * ys, 1.0)) * shrink
        c = jnp.where(ok, x * inv_r, 1.0)
        s = jnp.where(ok, y * inv_r, 0.0)
        weight = jnp.where(ok, r2, 0.0)
        c_t, c_q = self.coefficients_cs(c, s)
        # inf * 0 would be NaN: an overflowing r^2 times an exact zero of C is 0 (only there, so that derivatives
        # through the zeros of C are untouched elsewhere).
        overflow = weight == jnp.inf
        return (
            jnp.where(overflow & (c_t == 0), 0.0, weight * c_t),
            jnp.where(overflow & (c_q == 0), 0.0, weight * c_q),
        )

    def _b_effective(self) -> Array:
        """b with b[0] set to 0 (it multiplies sin 0 in alpha, and is reported as 0 by `lift_drag_harmonics`)."""
        return self.b * jnp.asarray(np.arange(self.order + 1) > 0, dtype=self.b.dtype)


@functools.cache
def _drag_tensor(order: int) -> np.ndarray:
    """`T[c, m, p, j, q, k]` with `sum T z[p, j] z[q, k]` = (cosine, sine) coefficient m of `|h|^2` (c = 0, 1), for
    `z = (zr, zi)`: `Re w_m = sum_k zr_{k+m} zr_k + zi_{k+m} zi_k`, `Im w_m = sum_k zi_{k+m} zr_k - zr_{k+m} zi_k`,
    cosine coefficient `w_0` at m = 0 and `2 Re w_m` above, sine coefficient `-2 Im w_m`."""
    n = order + 1
    t = np.zeros((2, n, 2, n, 2, n))
    for m in range(n):
        twice = 1.0 if m == 0 else 2.0
        for k in range(n - m):
            j = k + m
            t[0, m, 0, j, 0, k] += twice  # zr_j zr_k
            t[0, m, 1, j, 1, k] += twice  # zi_j zi_k
            if m > 0:
                t[1, m, 1, j, 0, k] -= twice  # -2 zi_j zr_k
                t[1, m, 0, j, 1, k] += twice  # +2 zr_j zi_k
    t.flags.writeable = False
    return t


@functools.cache
def _rotation_matrix(order: int) -> np.ndarray:
    """The linear map from the beta-frame coefficients of (c_L, c_D), `[A_L, A_D, B_L, B_D]` (each K + 1), to those
    of `(C_T, C_Q)`, `[a_t, b_t, a_q, b_q]` (each K + 2): `C_T = c_L cos b - c_D sin b`,
    `C_Q = (c_L sin b + c_D cos b) / (2/0.7)`, by product-to-sum (`_times_cos`, `_times_sin`), column by column.
    The columns of B_L[0], B_D[0] (multiplying sin 0) are zero."""
    n = order + 1
    columns = []
    for index in range(4 * n):
        unit = np.zeros(4 * n)
        unit[index] = 1.0
        a_l, a_d, b_l, b_d = unit.reshape(4, n)
        b_l[0] = b_d[0] = 0.0
        lc, ls = _times_cos(a_l, b_l), _times_sin(a_l, b_l)
        dc, ds = _times_cos(a_d, b_d), _times_sin(a_d, b_d)
        t_cos, t_sin = lc[0] - ds[0], lc[1] - ds[1]
        q_cos, q_sin = (ls[0] + dc[0]) / TORQUE_ARM, (ls[1] + dc[1]) / TORQUE_ARM
        columns.append(np.concatenate([t_cos, t_sin, q_cos, q_sin]))
    matrix = np.stack(columns, axis=1)
    matrix.flags.writeable = False
    return matrix


def _times_cos(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (length n + 1) of `f(beta) cos(beta)`, f with cosine and sine coefficients a, b (length n).

    `cos k b cos b = (cos(k+1) b + cos(k-1) b)/2`, `sin k b cos b = (sin(k+1) b + sin(k-1) b)/2`; for k = 0 the
    harmonic -1 folds onto +1 (`cos(-b) = cos b`, `sin(-b) = -sin b`). The sine coefficient 0 is dropped.
    """
    up_a, down_a = _shifts(a)
    up_b, down_b = _shifts(b)
    new_a = 0.5 * (up_a + down_a)
    new_a[1] += 0.5 * a[0]
    new_b = 0.5 * (up_b + down_b)
    new_b[1] -= 0.5 * b[0]
    new_b[0] = 0.0
    return new_a, new_b


def _times_sin(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (length n + 1) of `f(beta) sin(beta)`, f with cosine and sine coefficients a, b (length n).

    `cos k b sin b = (sin(k+1) b - sin(k-1) b)/2`, `sin k b sin b = (cos(k-1) b - cos(k+1) b)/2`, harmonic -1 folded.
    """
    up_a, down_a = _shifts(a)
    up_b, down_b = _shifts(b)
    new_a = 0.5 * (down_b - up_b)
    new_a[1] += 0.5 * b[0]
    new_b = 0.5 * (up_a - down_a)
    new_b[1] += 0.5 * a[0]
    new_b[0] = 0.0
    return new_a, new_b


def _shifts(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`(up, down)` of length n + 1: `up[m] = x[m - 1]`, `down[m] = x[m + 1]` (zero beyond the ends)."""
    return np.concatenate([[0.0], x]), np.concatenate([x[1:], [0.0, 0.0]])


def _json_number(where: str, field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ValueError(f"{where}: field {field!r} must be a finite number, got {value!r}")
    return float(value)
