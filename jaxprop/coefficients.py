"""Four-quadrant coefficient models: C_T(beta) and C_Q(beta), and the lift/drag frame.

Three models of the seed paper (Häusler et al. 2013), each an immutable pytree (`equinox.Module`):

* `FourierModel`: the "O-model", a Fourier series in beta (the Wageningen tables, any number of harmonics);
* `HModel`: Healey's sinusoidal lift and drag, `c_L = c_Lmax sin 2 alpha`, `c_D = c_Dmax (1 - cos 2 alpha) / 2`;
* `LModel`: the paper's model, `c_L = c_Lmax sin 2 (alpha - o_L)`,
  `c_D = (c_Dmax - c_Dmin)(1 - cos 2 (alpha - o_D)) / 2 + c_Dmin`.

Conventions (docs/conventions.md): angles in radians, `alpha = phi - beta` with phi the pitch angle, and the frame
rotation `C_T = c_L cos(beta) - c_D sin(beta)`, `(2/0.7) C_Q = c_L sin(beta) + c_D cos(beta)` (docs/derivations.md,
"Errata of the seed paper", item 2: the paper's printed eq. 9 has sign slips; these are the relations it actually
uses). C_T > 0 and C_Q > 0 in ahead running.

Every model evaluates from `(cos(beta), sin(beta))` (`coefficients_cs`), so that a propeller can pass the direction
of its inflow without calling atan2, sin or cos on the hot path: the harmonics follow by recurrence and the double
angle of the H- and L-models by the identities `cos 2b = c^2 - s^2`, `sin 2b = 2 c s`.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ._checks import check_equal_vectors, check_finite, concrete_value
from ._conventions import TORQUE_ARM
from ._numerics import parabolic_vertex
from .kinematics import origin_disk, pitch_angle_from_ratio, polar_unit, scaled_components

Array = jnp.ndarray


# ---------------------------------------------------------------------------------------------------------------
# The frame rotation: (C_T, (2/0.7) C_Q) is (c_L, c_D) rotated by beta.
# ---------------------------------------------------------------------------------------------------------------


def lift_drag_to_thrust_torque_cs(
    c_l: ArrayLike, c_d: ArrayLike, cos_b: ArrayLike, sin_b: ArrayLike
) -> tuple[Array, Array]:
    """`(C_T, C_Q)` from lift and drag coefficients, given cos and sin of the advance angle."""
    c_t = c_l * cos_b - c_d * sin_b
    c_q = (c_l * sin_b + c_d * cos_b) / TORQUE_ARM
    return jnp.asarray(c_t), jnp.asarray(c_q)


def thrust_torque_to_lift_drag_cs(
    c_t: ArrayLike, c_q: ArrayLike, cos_b: ArrayLike, sin_b: ArrayLike
) -> tuple[Array, Array]:
    """`(c_L, c_D)` from thrust and torque coefficients, given cos and sin of the advance angle."""
    tangential = TORQUE_ARM * c_q
    c_l = c_t * cos_b + tangential * sin_b
    c_d = -c_t * sin_b + tangential * cos_b
    return jnp.asarray(c_l), jnp.asarray(c_d)


def lift_drag_to_thrust_torque(c_l: ArrayLike, c_d: ArrayLike, beta: ArrayLike) -> tuple[Array, Array]:
    """`(C_T, C_Q)` from `(c_L, c_D)` at advance angle beta (radians)."""
    beta = jnp.asarray(beta)
    return lift_drag_to_thrust_torque_cs(c_l, c_d, jnp.cos(beta), jnp.sin(beta))


def thrust_torque_to_lift_drag(c_t: ArrayLike, c_q: ArrayLike, beta: ArrayLike) -> tuple[Array, Array]:
    """`(c_L, c_D)` from `(C_T, C_Q)` at advance angle beta (radians)."""
    beta = jnp.asarray(beta)
    return thrust_torque_to_lift_drag_cs(c_t, c_q, jnp.cos(beta), jnp.sin(beta))


# ---------------------------------------------------------------------------------------------------------------
# Models
# ---------------------------------------------------------------------------------------------------------------


def value_hash(module: eqx.Module) -> int:
    """Hash of a module by value: its tree structure (static fields included) and the bytes of its array leaves.

    `eqx.Module.__hash__` hashes the fields, and arrays are unhashable, so `jax.jit(model.coefficients)` or
    `jax.jit(prop.thrust)` (a bound method is an `eqx.Module` holding its instance, and jit hashes the function)
    failed with "unhashable type: ArrayImpl". Equal modules (`==` is `eqx.tree_equal`) hash equal, so jit's cache
    is shared between equal copies; -0.0 and 0.0 hash alike. A module holding traced arrays cannot be hashed: the
    error says to use `eqx.filter_jit`.
    """

    def key(leaf):
        if isinstance(leaf, jax.core.Tracer):
            raise TypeError(
                f"{type(module).__name__} holds traced arrays and has no hash: pass it as an argument of "
                "eqx.filter_jit (or as a traced argument of jax.jit), not as a static one"
            )
        if isinstance(leaf, (jax.Array, np.ndarray, np.generic)):
            value = np.asarray(leaf)
            if value.dtype.kind == "f":
                value = value + value.dtype.type(0)  # -0.0 -> 0.0: equal values, equal bytes
            return value.dtype.str, value.shape, value.tobytes()
        return leaf

    leaves, treedef = jax.tree.flatten(module)
    return hash((treedef, tuple(key(leaf) for leaf in leaves)))


class CoefficientModel(eqx.Module):
    """A four-quadrant model: thrust and torque coefficients as functions of the advance angle beta.

    Models are hashable by value (`value_hash`), so their bound methods work under plain `jax.jit`.
    """

    __hash__ = value_hash

    @abc.abstractmethod
    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        """`(C_T, C_Q)` at the advance angle whose cosine and sine are given (any broadcastable shapes)."""

    def scaled_coefficients(self, x: ArrayLike, y: ArrayLike) -> tuple[Array, Array]:
        """`(r^2 C_T, r^2 C_Q)` at the section velocity `(x, y)` (beta = atan2(y, x), r^2 = x^2 + y^2): what a
        propeller multiplies by `0.5 rho A` (and D).

        The origin (docs/conventions.md, "The origin"): inside the disk `kinematics.origin_disk` (r^2 <= sqrt(tiny)),
        value, gradient and Hessian are all exactly 0, for every model. Outside it all are finite. Where r^2
        overflows the value is +-inf with the sign of C(beta), never NaN.

        This default goes through `(cos beta, sin beta)` (`polar_unit`) and multiplies by r^2 set to 0 inside the
        disk (the true value there is below sqrt(tiny) max|C|); the H- and L-models override it with a single-pass
        form (cubic polynomials in x, y times 1/r) that XLA fuses into fewer kernels.
        """
        r2, cos_b, sin_b = polar_unit(x, y)
        r2 = jnp.where(origin_disk(r2), 0.0, r2)
        c_t, c_q = self.coefficients_cs(cos_b, sin_b)
        # Where r^2 overflowed, a coefficient that is exactly 0 (e.g. the open-water extension at n = 0) gives 0,
        # not inf * 0 = NaN; finite r^2 keeps the plain product and its derivatives.
        overflow = r2 == jnp.inf
        return tuple(jnp.where(overflow & (c == 0), 0.0, r2 * c) for c in (c_t, c_q))

    def coefficients(self, beta: ArrayLike) -> tuple[Array, Array]:
        """`(C_T, C_Q)` at advance angle beta in radians (period 2 pi; right-handed convention)."""
        beta = jnp.asarray(beta)
        return self.coefficients_cs(jnp.cos(beta), jnp.sin(beta))

    def drag_coefficient(self, beta: ArrayLike) -> Array:
        """Drag coefficient `c_D = -C_T sin(beta) + (2/0.7) C_Q cos(beta)` at advance angle beta.

        It does not depend on the pitch angle, and it fixes the power balance (docs/derivations.md, "Power balance and
        passivity"):
        `T v_a - Q omega = -0.5 rho A r^3 c_D`, so the model is passive exactly where c_D >= 0.
        """
        beta = jnp.asarray(beta)
        c_t, c_q = self.coefficients(beta)
        return thrust_torque_to_lift_drag(c_t, c_q, beta)[1]


def lift_drag_coefficients(model: CoefficientModel, alpha: ArrayLike, pitch_angle: ArrayLike) -> tuple[Array, Array]:
    """Any model in the lift/drag frame: `(c_L(alpha), c_D(alpha))` with `beta = pitch_angle - alpha`.

    For a `FourierModel` these are the seed paper's `c_L^O`, `c_D^O` (its section 2). Angles in radians.
    """
    beta = jnp.asarray(pitch_angle) - jnp.asarray(alpha)
    c_t, c_q = model.coefficients(beta)
    return thrust_torque_to_lift_drag(c_t, c_q, beta)


# One compilation per model type and sample count (HModel.from_model runs on concrete models, where eager dispatch
# would compile every operation of the model separately).
_lift_drag_jit = eqx.filter_jit(lambda model, alpha, pitch_angle: lift_drag_coefficients(model, alpha, pitch_angle))


class FourierModel(CoefficientModel):
    """The O-model: `C_T(beta) = sum_k A_T[k] cos(k beta) + B_T[k] sin(k beta)`, k = 0..K, and C_Q likewise.

    Coefficients are plain (the published tables' `100 C_T*` and `-1000 C_Q*` already divided out), so that
    C_T > 0 and C_Q > 0 in ahead running. `B_T[0]` and `B_Q[0]` multiply sin(0) and have no effect.

    Two evaluations, equal to rounding (static, chosen at construction):

    - `"recurrence"` (default, for large batches): the harmonics by angle addition from one `(cos beta, sin beta)`
      pair per point (one complex product each, dependency depth log2 K), unrolled into one fused
      elementwise kernel, with a custom JVP; no transcendental function per harmonic.
    - `"harmonic"` (for small, deeply differentiated code such as a simulation inside `lax.scan` under
      `jax.hessian`): `beta = atan2(sin, cos)` once, then `cos(k beta)`, `sin(k beta)` as one vector over k. Its
      graph does not grow with K, so second derivatives through many RK4 stages compile in seconds instead of
      minutes.

    **Arguments:**

    - `a_t`, `b_t`, `a_q`, `b_q`: array-likes of shape `(K + 1,)`, all of the same length.
    - `evaluation`: `"recurrence"` or `"harmonic"`.
    """

    a_t: Array
    b_t: Array
    a_q: Array
    b_q: Array
    evaluation: str = eqx.field(static=True)

    def __init__(self, a_t: ArrayLike, b_t: ArrayLike, a_q: ArrayLike, b_q: ArrayLike, evaluation: str = "recurrence"):
        if evaluation not in ("recurrence", "harmonic"):
            raise ValueError(f"FourierModel: evaluation must be 'recurrence' or 'harmonic', got {evaluation!r}")
        self.evaluation = evaluation
        check_equal_vectors("FourierModel", {"a_t": a_t, "b_t": b_t, "a_q": a_q, "b_q": b_q})
        self.a_t = jnp.asarray(a_t, dtype=float)
        self.b_t = jnp.asarray(b_t, dtype=float)
        self.a_q = jnp.asarray(a_q, dtype=float)
        self.b_q = jnp.asarray(b_q, dtype=float)

    @property
    def harmonics(self) -> int:
        """The highest harmonic K."""
        return self.a_t.shape[0] - 1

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


@jax.custom_jvp
def fourier_series(a: Array, b: Array, cos_b: Array, sin_b: Array) -> tuple[Array, ...]:
    """Fourier series `sum_k a[i, k] cos(k beta) + b[i, k] sin(k beta)` for each row i, from `(cos beta, sin beta)`.

    **Arguments:**

    - `a`, `b`: arrays of shape `(m, K + 1)`, one series per row.
    - `cos_b`, `sin_b`: cos and sin of the advance angle; must lie on the unit circle.

    **Returns:** a tuple of m arrays of the broadcast shape of `cos_b` and `sin_b`.

    The harmonics follow by angle addition (`_harmonics`), unrolled at trace time (K is static) so that XLA fuses the
    whole sum into one elementwise kernel.

    Derivatives are those of `C(atan2(sin_b, cos_b))`: `dC = C'(beta) (c ds - s dc)` with `C'` the series of
    coefficients `(k b_k, -k a_k)`, evaluated by this same function in the same pass as the value. Differentiating
    the unrolled recurrence instead would build a graph that grows with every order.
    """
    c = jnp.asarray(cos_b)
    s = jnp.asarray(sin_b)
    shape = jnp.broadcast_shapes(c.shape, s.shape)
    dtype = jnp.result_type(c, s, a, b)
    order = a.shape[1] - 1
    sums = [jnp.full(shape, a[i, 0], dtype=dtype) for i in range(a.shape[0])]
    for k, (ck, sk) in enumerate(_harmonics(c, s, order), start=1):
        sums = [total + a[i, k] * ck + b[i, k] * sk for i, total in enumerate(sums)]
    return tuple(sums)


def _harmonics(cos_b: Array, sin_b: Array, order: int) -> list[tuple[Array, Array]]:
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


def _sinusoidal_lift_drag_cs(cl_max, cd_min, cd_max, theta_l, theta_d, cos_b, sin_b):
    """Lift and drag of the H/L form at `2 (alpha - o) = theta - 2 beta`, from cos and sin of beta.

    `sin(theta - 2b) = sin(theta) cos 2b - cos(theta) sin 2b`, `cos(theta - 2b) = cos(theta) cos 2b + sin(theta) sin 2b`
    with the double angles from the identities: only arithmetic per point.
    """
    cos_2b = cos_b * cos_b - sin_b * sin_b
    sin_2b = 2.0 * cos_b * sin_b
    c_l = cl_max * (jnp.sin(theta_l) * cos_2b - jnp.cos(theta_l) * sin_2b)
    cos_d = jnp.cos(theta_d) * cos_2b + jnp.sin(theta_d) * sin_2b
    c_d = cd_min + 0.5 * (cd_max - cd_min) * (1.0 - cos_d)
    return c_l, c_d


def _sinusoidal_scaled_xy(cl_max, cd_min, cd_max, theta_l, theta_d, x, y):
    """`(r^2 C_T, r^2 C_Q)` of the H/L form at the section velocity (x, y), in one pass.

    `(cos b, sin b) = (x, y) / r` from one reciprocal square root per point, the double angle by
    `cos 2b = c^2 - s^2`, `sin 2b = 2 c s`, lift and drag from those, rotated into `C_T = c_L c - c_D s`,
    `C_Q = (c_L s + c_D c) / TORQUE_ARM`, times r^2. The only array XLA materialises is 1/r (the (cos, sin) path of
    the base class materialises cos and sin, with two divisions: 3x slower).

    Overflow: 1/r comes from `scaled_components`, so (c, s) is exact where r^2 overflows, and the result is then
    `inf * C(beta)`: +-inf with the sign of C(beta), never NaN. Origin: inside the disk `origin_disk` 1/r := 0
    (double `where`), so (c, s) = (0, 0) with zero derivative: value, gradient and Hessian are exactly 0 there.
    Just outside it the largest intermediates of the Hessian are about r^-3 (1e231 in float64, 3e28 in float32).
    """
    r2, inside, k, u, v = scaled_components(x, y)
    inv_r = jnp.where(inside, 0.0, k / jnp.sqrt(jnp.where(inside, 1.0, u * u + v * v)))
    c = x * inv_r
    s = y * inv_r
    cos_2b = c * c - s * s
    sin_2b = 2.0 * c * s
    # Scalar factors first: one multiplication per term and point.
    half = 0.5 * (cd_max - cd_min)
    l_c, l_s = cl_max * jnp.sin(theta_l), cl_max * jnp.cos(theta_l)
    d_0, d_c, d_s = cd_min + half, half * jnp.cos(theta_d), half * jnp.sin(theta_d)
    c_l = l_c * cos_2b - l_s * sin_2b
    c_d = d_0 - (d_c * cos_2b + d_s * sin_2b)
    return r2 * (c_l * c - c_d * s), r2 * ((c_l * s + c_d * c) * (1.0 / TORQUE_ARM))


class LModel(CoefficientModel):
    """The seed paper's L-model (its eqs. 11-12): lift and drag with phase offsets and a minimum drag.

    `c_L(alpha) = c_Lmax sin(2 (alpha - o_L))`,
    `c_D(alpha) = (c_Dmax - c_Dmin) (1 - cos(2 (alpha - o_D))) / 2 + c_Dmin`, with `alpha = phi - beta`.

    The model depends on phi only through `phi - o_L` and `phi - o_D` (docs/derivations.md, "L-model redundancy"):
    fix phi from the geometry (`pitch_angle_from_ratio`) and fit the offsets. It is passive (efficiency below 1
    wherever the motor drives the propeller) iff `c_Dmin >= 0`; construction requires `c_Dmax >= c_Dmin >= 0`.

    **Arguments** (angles in radians):

    - `cl_max`: lift amplitude c_Lmax.
    - `cd_min`: minimum drag c_Dmin, >= 0.
    - `cd_max`: maximum drag c_Dmax, >= c_Dmin.
    - `o_l`, `o_d`: lift and drag phase offsets o_L, o_D.
    - `pitch_angle`: phi.
    """

    cl_max: Array
    cd_min: Array
    cd_max: Array
    o_l: Array
    o_d: Array
    pitch_angle: Array

    def __init__(
        self,
        cl_max: ArrayLike,
        cd_min: ArrayLike,
        cd_max: ArrayLike,
        o_l: ArrayLike,
        o_d: ArrayLike,
        pitch_angle: ArrayLike,
    ):
        params = {"cl_max": cl_max, "cd_min": cd_min, "cd_max": cd_max, "o_l": o_l, "o_d": o_d}
        params["pitch_angle"] = pitch_angle
        for name, value in params.items():
            check_finite(f"LModel: {name}", value)
        lo, hi = concrete_value(cd_min), concrete_value(cd_max)
        if lo is not None and np.any(lo < 0):
            raise ValueError(f"LModel: cd_min must be >= 0 (passivity), got {lo}")
        if lo is not None and hi is not None and np.any(hi < lo):
            raise ValueError(f"LModel: cd_max must be >= cd_min, got cd_max={hi}, cd_min={lo}")
        self.cl_max = jnp.asarray(cl_max, dtype=float)
        self.cd_min = jnp.asarray(cd_min, dtype=float)
        self.cd_max = jnp.asarray(cd_max, dtype=float)
        self.o_l = jnp.asarray(o_l, dtype=float)
        self.o_d = jnp.asarray(o_d, dtype=float)
        self.pitch_angle = jnp.asarray(pitch_angle, dtype=float)

    @classmethod
    def paper(cls) -> LModel:
        """The L-model published by Häusler et al. (2013), section 3, for the Ka 4-70 / nozzle 37 at P/D 1.4.

        `o_L = -1.6157 deg`, `o_D = 1.9309 deg`, `c_Dmin = 0.0273`, `c_Lmax = 0.5749`, `c_Dmax = 1.0383`, and
        `phi = atan(1.4 / pi) = 24.02 deg` (docs/derivations.md, "Errata of the seed paper", item 3: the text's
        23.2 deg is not what its figures use).
        """
        return cls(
            cl_max=0.5749,
            cd_min=0.0273,
            cd_max=1.0383,
            o_l=np.deg2rad(-1.6157),
            o_d=np.deg2rad(1.9309),
            pitch_angle=float(pitch_angle_from_ratio(1.4)),
        )

    def lift_drag(self, alpha: ArrayLike) -> tuple[Array, Array]:
        """`(c_L, c_D)` at angle of attack alpha in radians."""
        alpha = jnp.asarray(alpha)
        c_l = self.cl_max * jnp.sin(2.0 * (alpha - self.o_l))
        c_d = self.cd_min + 0.5 * (self.cd_max - self.cd_min) * (1.0 - jnp.cos(2.0 * (alpha - self.o_d)))
        return c_l, c_d

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        c = jnp.asarray(cos_b)
        s = jnp.asarray(sin_b)
        theta_l = 2.0 * (self.pitch_angle - self.o_l)
        theta_d = 2.0 * (self.pitch_angle - self.o_d)
        c_l, c_d = _sinusoidal_lift_drag_cs(self.cl_max, self.cd_min, self.cd_max, theta_l, theta_d, c, s)
        return lift_drag_to_thrust_torque_cs(c_l, c_d, c, s)

    def scaled_coefficients(self, x: ArrayLike, y: ArrayLike) -> tuple[Array, Array]:
        theta_l = 2.0 * (self.pitch_angle - self.o_l)
        theta_d = 2.0 * (self.pitch_angle - self.o_d)
        return _sinusoidal_scaled_xy(self.cl_max, self.cd_min, self.cd_max, theta_l, theta_d, x, y)


class HModel(CoefficientModel):
    """Healey et al. (1995) as in the seed paper (its eqs. 7-8, with the paper's factor 1/2 in the drag):

    `c_L(alpha) = c_Lmax sin(2 alpha)`, `c_D(alpha) = c_Dmax (1 - cos(2 alpha)) / 2`, `alpha = phi - beta`.

    Its drag vanishes at alpha = 0, where thrust and torque vanish together and the efficiency reaches 1 (the paper's
    objection to it). Construction requires `c_Dmax >= 0`.

    **Arguments:** `cl_max`, `cd_max`, `pitch_angle` (radians).
    """

    cl_max: Array
    cd_max: Array
    pitch_angle: Array

    def __init__(self, cl_max: ArrayLike, cd_max: ArrayLike, pitch_angle: ArrayLike):
        for name, value in {"cl_max": cl_max, "cd_max": cd_max, "pitch_angle": pitch_angle}.items():
            check_finite(f"HModel: {name}", value)
        hi = concrete_value(cd_max)
        if hi is not None and np.any(hi < 0):
            raise ValueError(f"HModel: cd_max must be >= 0 (passivity), got {hi}")
        self.cl_max = jnp.asarray(cl_max, dtype=float)
        self.cd_max = jnp.asarray(cd_max, dtype=float)
        self.pitch_angle = jnp.asarray(pitch_angle, dtype=float)

    @classmethod
    def from_model(cls, model: CoefficientModel, pitch_angle: float, samples: int = 36000) -> HModel:
        """Healey's approximation of any model, by the seed paper's procedure: rotate it into the lift/drag frame at
        `pitch_angle` (radians) and take the maxima of `c_L(alpha)` and `c_D(alpha)` over a full period.

        The maxima are found on `samples` equally spaced angles, refined by a parabola through the best sample and its
        neighbours (error of order (2 pi / samples)^3 for a smooth curve).
        """
        check_finite("HModel.from_model: pitch_angle", pitch_angle)
        alpha = np.linspace(-np.pi, np.pi, samples, endpoint=False)
        c_l, c_d = (np.asarray(x) for x in _lift_drag_jit(model, alpha, pitch_angle))
        return cls(cl_max=_periodic_max(c_l), cd_max=_periodic_max(c_d), pitch_angle=pitch_angle)

    def lift_drag(self, alpha: ArrayLike) -> tuple[Array, Array]:
        """`(c_L, c_D)` at angle of attack alpha in radians."""
        alpha = jnp.asarray(alpha)
        return self.cl_max * jnp.sin(2.0 * alpha), 0.5 * self.cd_max * (1.0 - jnp.cos(2.0 * alpha))

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        c = jnp.asarray(cos_b)
        s = jnp.asarray(sin_b)
        theta = 2.0 * self.pitch_angle
        c_l, c_d = _sinusoidal_lift_drag_cs(self.cl_max, 0.0, self.cd_max, theta, theta, c, s)
        return lift_drag_to_thrust_torque_cs(c_l, c_d, c, s)

    def scaled_coefficients(self, x: ArrayLike, y: ArrayLike) -> tuple[Array, Array]:
        theta = 2.0 * self.pitch_angle
        return _sinusoidal_scaled_xy(self.cl_max, 0.0, self.cd_max, theta, theta, x, y)


def _periodic_max(values: np.ndarray) -> float:
    """Maximum of periodic samples, refined by the vertex of the parabola through the best sample and its neighbours."""
    i = int(np.argmax(values))
    return parabolic_vertex(values[i - 1], values[i], values[(i + 1) % values.size])[1]


class ScaledModel(CoefficientModel):
    """A model with its thrust and torque coefficients scaled: `(k_T C_T, k_Q C_Q)`.

    The seed paper's Remark 1: correction factors that make a published propeller's bollard thrust and torque match
    a manufacturer's at maximum speed (see `jaxprop.bollard_correction`). Scaling C_T and C_Q by different
    factors changes the power balance; passivity is kept for positive factors only where c_D stays >= 0, which
    `jaxprop.fitting.constraint_margins` reports.

    **Arguments:** `model` (any `CoefficientModel`), `thrust_factor` k_T > 0, `torque_factor` k_Q > 0.
    """

    model: CoefficientModel
    thrust_factor: Array
    torque_factor: Array

    def __init__(self, model: CoefficientModel, thrust_factor: ArrayLike, torque_factor: ArrayLike = 1.0):
        if not isinstance(model, CoefficientModel):
            raise TypeError(f"ScaledModel: model must be a CoefficientModel, got {type(model).__name__}")
        for name, value in (("thrust_factor", thrust_factor), ("torque_factor", torque_factor)):
            check_finite(f"ScaledModel: {name}", value)
            v = concrete_value(value)
            if v is not None and np.any(v <= 0):
                raise ValueError(f"ScaledModel: {name} must be > 0, got {v}")
        self.model = model
        self.thrust_factor = jnp.asarray(thrust_factor, dtype=float)
        self.torque_factor = jnp.asarray(torque_factor, dtype=float)

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        c_t, c_q = self.model.coefficients_cs(cos_b, sin_b)
        return self.thrust_factor * c_t, self.torque_factor * c_q

    def scaled_coefficients(self, x: ArrayLike, y: ArrayLike) -> tuple[Array, Array]:
        a_t, a_q = self.model.scaled_coefficients(x, y)
        return self.thrust_factor * a_t, self.torque_factor * a_q
