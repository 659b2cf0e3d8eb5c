"""The sinusoidal lift/drag models of `jaxprop.models`: Healey's `HModel` and the paper's `LModel`, sharing
one evaluation of the H/L form from (cos beta, sin beta) (double angle by identities)."""

from __future__ import annotations

import math
from typing import ClassVar

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import (
    TORQUE_ARM,
    Array,
    check_finite,
    concrete_value,
    float_array,
    parabolic_vertex,
    pitch_angle_from_ratio,
    scaled_components,
)
from ._base import (
    CoefficientModel,
    fourier_derivatives_host,
    lift_drag_to_thrust_torque_cs,
    thrust_torque_to_lift_drag_cs,
)
from ._evaluate import coefficient_jets


def _sinusoidal_lift_drag_cs(cl_max, cd_min, cd_max, theta_l, theta_d, cos_b, sin_b, xp=jnp):
    """Lift and drag of the H/L form at `2 (alpha - o) = theta - 2 beta`, from cos and sin of beta.

    `sin(theta - 2b) = sin(theta) cos 2b - cos(theta) sin 2b`, `cos(theta - 2b) = cos(theta) cos 2b + sin(theta) sin 2b`
    with the double angles from the identities: only arithmetic per point. `xp` is `jax.numpy`, or `numpy` for the
    host evaluation (`_host_derivatives`), the same formula.
    """
    cos_2b = cos_b * cos_b - sin_b * sin_b
    sin_2b = 2.0 * cos_b * sin_b
    c_l = cl_max * (xp.sin(theta_l) * cos_2b - xp.cos(theta_l) * sin_2b)
    cos_d = xp.cos(theta_d) * cos_2b + xp.sin(theta_d) * sin_2b
    c_d = cd_min + 0.5 * (cd_max - cd_min) * (1.0 - cos_d)
    return c_l, c_d


def _host_derivatives(series, lift_drag: tuple[float, float, float, float, float], cos_b, sin_b, order: int):
    """`host_coefficient_derivatives` of the H- and L-models (`series`: their `fourier_series`), in NumPy: a fit's
    constraint checks, metrics and zero searches then compile no curve program. The derivatives come from the exact
    Fourier series (harmonics 1 and 3); the values from the closed form that `coefficients_cs` evaluates
    (`lift_drag`: cl_max, cd_min, cd_max, theta_L, theta_D), because its roundings keep the model's structure where
    the series' would not: the H-model's thrust and torque vanish at one angle, where its efficiency tends to 1."""
    out = fourier_derivatives_host(series, cos_b, sin_b, order)
    c_l, c_d = _sinusoidal_lift_drag_cs(*lift_drag, cos_b, sin_b, xp=np)
    out[0] = lift_drag_to_thrust_torque_cs(c_l, c_d, cos_b, sin_b)
    return out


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

    kind: ClassVar[str] = "L"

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
        self.cl_max = float_array(cl_max)
        self.cd_min = float_array(cd_min)
        self.cd_max = float_array(cd_max)
        self.o_l = float_array(o_l)
        self.o_d = float_array(o_d)
        self.pitch_angle = float_array(pitch_angle)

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

    def design_pitch_angle(self) -> Array:
        return self.pitch_angle

    def sinusoidal_form(self) -> tuple[float, float, float, float, float]:
        theta_l = 2.0 * (float(self.pitch_angle) - float(self.o_l))
        theta_d = 2.0 * (float(self.pitch_angle) - float(self.o_d))
        return _sinusoidal_constants(float(self.cl_max), float(self.cd_min), float(self.cd_max), theta_l, theta_d)

    def fourier_series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return _sinusoidal_fourier(*self.sinusoidal_form())

    def host_coefficient_derivatives(self, cos_b: np.ndarray, sin_b: np.ndarray, order: int) -> np.ndarray:
        theta_l = 2.0 * (float(self.pitch_angle) - float(self.o_l))
        theta_d = 2.0 * (float(self.pitch_angle) - float(self.o_d))
        lift_drag = (float(self.cl_max), float(self.cd_min), float(self.cd_max), theta_l, theta_d)
        return _host_derivatives(self.fourier_series(), lift_drag, cos_b, sin_b, order)

    def exact_drag_minimum(self) -> tuple[float, float]:
        # c_D = c_Dmin at alpha = o_D, i.e. beta = phi - o_D.
        return float(self.cd_min), float(self.pitch_angle) - float(self.o_d)  # on the host: no JAX dispatch

    def summary(self) -> str:
        names = ("cl_max", "cd_min", "cd_max", "o_l", "o_d", "pitch_angle")
        return "L-model (" + ", ".join(f"{k} = {float(getattr(self, k))!r}" for k in names) + ")"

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

    kind: ClassVar[str] = "H"

    cl_max: Array
    cd_max: Array
    pitch_angle: Array

    def __init__(self, cl_max: ArrayLike, cd_max: ArrayLike, pitch_angle: ArrayLike):
        for name, value in {"cl_max": cl_max, "cd_max": cd_max, "pitch_angle": pitch_angle}.items():
            check_finite(f"HModel: {name}", value)
        hi = concrete_value(cd_max)
        if hi is not None and np.any(hi < 0):
            raise ValueError(f"HModel: cd_max must be >= 0 (passivity), got {hi}")
        self.cl_max = float_array(cl_max)
        self.cd_max = float_array(cd_max)
        self.pitch_angle = float_array(pitch_angle)

    @classmethod
    def from_model(cls, model: CoefficientModel, pitch_angle: float, samples: int = 36000) -> HModel:
        """Healey's approximation of any model, by the seed paper's procedure: rotate it into the lift/drag frame at
        `pitch_angle` (radians) and take the maxima of `c_L(alpha)` and `c_D(alpha)` over a full period.

        The maxima are found on `samples` equally spaced angles, refined by a parabola through the best sample and its
        neighbours (error of order (2 pi / samples)^3 for a smooth curve).
        """
        check_finite("HModel.from_model: pitch_angle", pitch_angle)
        alpha = np.linspace(-np.pi, np.pi, samples, endpoint=False)
        beta = float(pitch_angle) - alpha
        c_t, c_q = coefficient_jets(model, beta, order=0)[0]  # on the host, by the model kind's one compiled program
        c_l, c_d = thrust_torque_to_lift_drag_cs(c_t, c_q, np.cos(beta), np.sin(beta))
        c_l, c_d = np.asarray(c_l), np.asarray(c_d)
        return cls(cl_max=_periodic_max(c_l), cd_max=_periodic_max(c_d), pitch_angle=pitch_angle)

    def design_pitch_angle(self) -> Array:
        return self.pitch_angle

    def sinusoidal_form(self) -> tuple[float, float, float, float, float]:
        theta = 2.0 * float(self.pitch_angle)
        return _sinusoidal_constants(float(self.cl_max), 0.0, float(self.cd_max), theta, theta)

    def fourier_series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return _sinusoidal_fourier(*self.sinusoidal_form())

    def host_coefficient_derivatives(self, cos_b: np.ndarray, sin_b: np.ndarray, order: int) -> np.ndarray:
        theta = 2.0 * float(self.pitch_angle)
        lift_drag = (float(self.cl_max), 0.0, float(self.cd_max), theta, theta)
        return _host_derivatives(self.fourier_series(), lift_drag, cos_b, sin_b, order)

    def exact_drag_minimum(self) -> tuple[float, float]:
        # c_D = 0 at alpha = 0, i.e. beta = phi.
        return 0.0, float(self.pitch_angle)

    def summary(self) -> str:
        names = ("cl_max", "cd_max", "pitch_angle")
        return "H-model (" + ", ".join(f"{k} = {float(getattr(self, k))!r}" for k in names) + ")"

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


def _sinusoidal_constants(
    cl_max: float, cd_min: float, cd_max: float, theta_l: float, theta_d: float
) -> tuple[float, float, float, float, float]:
    """`(l_c, l_s, d_0, d_c, d_s)` of `c_L = l_c cos 2b - l_s sin 2b`, `c_D = d_0 - (d_c cos 2b + d_s sin 2b)`, the
    constants `_sinusoidal_lift_drag_cs` evaluates (theta_L = 2 (phi - o_L), theta_D = 2 (phi - o_D))."""
    half = 0.5 * (cd_max - cd_min)
    return (
        cl_max * math.sin(theta_l),
        cl_max * math.cos(theta_l),
        cd_min + half,
        half * math.cos(theta_d),
        half * math.sin(theta_d),
    )


def _sinusoidal_fourier(l_c: float, l_s: float, d_0: float, d_c: float, d_s: float):
    """The exact Fourier series (harmonics 0..3) of `C_T = c_L cos b - c_D sin b`, `(2/0.7) C_Q = c_L sin b + c_D
    cos b` for the second-harmonic lift and drag of `_sinusoidal_constants`: products of harmonics 2 and 1 are half
    sums of harmonics 1 and 3 (e.g. `cos 2b cos b = (cos 3b + cos b) / 2`)."""
    a_t, b_t, a_q, b_q = (np.zeros(4) for _ in range(4))
    a_t[1], a_t[3] = 0.5 * (l_c + d_s), 0.5 * (l_c - d_s)
    b_t[1], b_t[3] = -0.5 * l_s - d_0 - 0.5 * d_c, -0.5 * l_s + 0.5 * d_c
    a_q[1], a_q[3] = -0.5 * l_s + d_0 - 0.5 * d_c, 0.5 * l_s - 0.5 * d_c
    b_q[1], b_q[3] = -0.5 * l_c - 0.5 * d_s, 0.5 * l_c - 0.5 * d_s
    return a_t, b_t, a_q / TORQUE_ARM, b_q / TORQUE_ARM


def _periodic_max(values: np.ndarray) -> float:
    """Maximum of periodic samples, refined by the vertex of the parabola through the best sample and its neighbours."""
    i = int(np.argmax(values))
    return parabolic_vertex(values[i - 1], values[i], values[(i + 1) % values.size])[1]
