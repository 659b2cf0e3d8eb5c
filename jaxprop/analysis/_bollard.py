"""Four-quadrant models from bollard measurements: the asymmetric generalisation of the seed paper's Remark 1.

Most small-vehicle thrusters are measured at bollard pull only (v_a = 0), ahead and astern, with no advance-speed or
torque data. A published four-quadrant model of a similar propeller (a *reference*: the nearest Wageningen set by
default, `jaxprop.data.nearest_reference`) gives the shape over the whole circle; the measurements fix its level.
Remark 1 scales
C_T and C_Q by one factor each, so it can match the bollard point of one direction only: a reference that is nearly
point-symmetric (C(beta + pi) ~ -C(beta), as the L-model exactly is) keeps the reference's astern/ahead ratio, while
real thrusters differ (the T200's reverse bollard thrust is 0.78 of its forward one).

`AsymmetricScaledModel` scales by factors that blend smoothly from the ahead value at beta = 0 to the astern value at
beta = pi (docs/derivations.md, "Asymmetric bollard correction"):

    k(beta) = (k_ahead + k_astern) / 2 + (k_ahead - k_astern) / 2 cos(beta),

the lowest-order smooth periodic blend: equal to k_ahead at bollard ahead, k_astern at bollard astern, their mean
at beta = +-90 deg (n = 0, where the shaft reverses), C-infinity in beta, and positive for positive factors. In the
propeller's variables cos(beta) = x / r with x = s 0.7 pi n D (docs/conventions.md), a degree-0 homogeneous factor,
so the model stays smooth everywhere except the origin, where its value, gradient and Hessian are 0 as for every
model. `fit_bollard` finds the factors from measurements by linear least squares (the thrust at v_a = 0 is linear
in the factor), and reports the measured and modelled astern/ahead ratio, and the constraint margins that the
scaling can change (monotone thrust in n, passivity).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import Handedness, JsonCodec, rotation_sign
from ..models import AsymmetricScaledModel, CoefficientModel, monotonicity_criterion
from ..propeller import Propeller

__all__ = ["BollardFit", "fit_bollard"]


@dataclasses.dataclass(frozen=True)
class BollardFit(JsonCodec):
    """A reference model fitted to bollard measurements ahead and astern (`fit_bollard`).

    - `model`: the `AsymmetricScaledModel` (reference times the fitted factors).
    - `thrust_ahead`, `thrust_astern`, `torque_ahead`, `torque_astern`: the factors (1.0 where no torque was given).
    - `points_ahead`, `points_astern`: measurements used on each side (n > 0 ahead, n < 0 astern for a right-handed
      propeller; the ahead direction of a left-handed one is n < 0).
    - `rms_thrust_pct_ahead`, `rms_thrust_pct_astern`: rms of (model - measured) / measured thrust in percent.
    - `max_thrust_error_pct_ahead`, `..._astern`: the error at the fastest point of each side (the rated bollard
      pull), in percent: 0 to rounding with `method="fastest"`.
    - `ratio_measured`, `ratio_model`: astern/ahead bollard thrust magnitude at the fastest point of each side; and
      `ratio_reference`, the reference's ratio at the same speeds (what a symmetric correction keeps).
    - `monotone_margin`: min over the circle of g(beta) of the corrected model (> 0: thrust monotone in n);
      `passivity_margin`: min over the circle of its c_D (>= 0: passive).
    - `warnings`: what the user must know, e.g. that the correction made thrust non-monotone in n (the inverse
      thrust map is then not unique): a reference whose own astern/ahead ratio is nearer the measured one (a
      four-quadrant fit such as the harmonic model's) needs smaller factor differences.
    """

    model: AsymmetricScaledModel = dataclasses.field(metadata={"json": False})  # the factors are the record
    thrust_ahead: float
    thrust_astern: float
    torque_ahead: float
    torque_astern: float
    points_ahead: int
    points_astern: int
    rms_thrust_pct_ahead: float
    rms_thrust_pct_astern: float
    max_thrust_error_pct_ahead: float
    max_thrust_error_pct_astern: float
    ratio_measured: float
    ratio_model: float
    ratio_reference: float
    monotone_margin: float
    passivity_margin: float
    warnings: tuple[str, ...] = ()


def _side_factor(measured: np.ndarray, reference: np.ndarray, what: str, method: str) -> float:
    if method == "fastest":  # Remark 1: match the measurement at the side's fastest point (the rating)
        k = float(measured[-1] / reference[-1])
    else:  # least squares of measured = k reference, relative errors alike (weights 1 / measured^2)
        w = 1.0 / np.maximum(measured**2, np.finfo(float).tiny)
        k = float(np.sum(w * measured * reference) / np.sum(w * reference**2))
    if not k > 0:
        raise ValueError(
            f"fit_bollard: the measured {what} has the opposite sign of the reference model's; check the "
            "signs of n and the handedness"
        )
    return k


def fit_bollard(
    model: CoefficientModel,
    n: ArrayLike | Sequence[float],
    thrust: ArrayLike | Sequence[float],
    *,
    diameter: float,
    rho: float = 1025.0,
    handedness: Handedness = "right",
    torque: ArrayLike | Sequence[float] | None = None,
    method: str = "fastest",
) -> BollardFit:
    """Fit the asymmetric bollard correction of `model` to bollard measurements (v_a = 0).

    **Arguments:** `n`: shaft speeds in rev/s, 1-D (signed, both directions needed), `thrust`: measured thrust in N at
    those speeds, `diameter` in m, `rho` in kg/m^3, `handedness` of the propeller, `torque`: measured torque in N m
    at the same speeds (optional; for a motor with current only, pass `k i - tau_f` with the motor's signs).
    `method`: "fastest" (default; Remark 1 on each side) makes the model exact at the fastest point of each side,
    the thruster's rated bollard pull; "least-squares" fits each side's factor to all its points (relative errors).
    At v_a = 0 every model's thrust is `k n |n|` on each side, so the rms error over a side measures how far the
    measurement is from that law. Points with |n| below 10 % of the fastest are ignored (the thrust there is small
    and dominated by the measurement's offset). Returns a `BollardFit`. Errors name the argument.
    """
    if method not in ("fastest", "least-squares"):
        raise ValueError(f"fit_bollard: method must be 'fastest' or 'least-squares', got {method!r}")
    if not isinstance(model, CoefficientModel):
        raise TypeError(f"fit_bollard: model must be a CoefficientModel, got {type(model).__name__}")
    n = np.asarray(n, dtype=float)
    thrust = np.asarray(thrust, dtype=float)
    arrays = {"n": n, "thrust": thrust}
    if torque is not None:
        arrays["torque"] = np.asarray(torque, dtype=float)
    for name, a in arrays.items():
        if a.ndim != 1 or a.shape != n.shape:
            raise ValueError(f"fit_bollard: {name} must be a 1-D array of the length of n ({n.size}), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"fit_bollard: {name} holds a non-finite value")
    for name, value in (("diameter", diameter), ("rho", rho)):
        if isinstance(value, bool) or not (math.isfinite(value) and value > 0):
            raise ValueError(f"fit_bollard: {name} must be a finite positive number, got {value!r}")
    ahead_sign = rotation_sign(handedness)
    fast = np.abs(n) >= 0.1 * np.max(np.abs(n), initial=0.0)
    masks = {"ahead": fast & (ahead_sign * n > 0), "astern": fast & (ahead_sign * n < 0)}
    sides = {}
    for side, mask in masks.items():
        if not np.any(mask):
            raise ValueError(f"fit_bollard: no measurement {side} (n must cover both directions)")
        idx = np.flatnonzero(mask)
        sides[side] = idx[np.argsort(np.abs(n[idx]), kind="stable")]  # slowest first, the fastest last
    prop = Propeller(model, diameter, rho, handedness=handedness)
    t_ref, q_ref = (np.asarray(x) for x in prop.thrust_torque(n, np.zeros_like(n)))
    k = {f"thrust_{s}": _side_factor(thrust[m], t_ref[m], f"thrust {s}", method) for s, m in sides.items()}
    for s, m in sides.items():
        k[f"torque_{s}"] = 1.0 if torque is None else _side_factor(arrays["torque"][m], q_ref[m], f"torque {s}", method)
    corrected = AsymmetricScaledModel(model, **k)
    t_fit = np.asarray(Propeller(corrected, diameter, rho, handedness=handedness).thrust(n, np.zeros_like(n)))
    err = 100.0 * (t_fit - thrust) / thrust
    stats: dict[str, float] = {}
    for s, m in sides.items():
        stats[f"rms_thrust_pct_{s}"] = float(np.sqrt(np.mean(err[m] ** 2)))
        stats[f"max_thrust_error_pct_{s}"] = float(err[m[-1]])
    i_a, i_s = sides["ahead"][-1], sides["astern"][-1]
    beta = jnp.linspace(-jnp.pi, jnp.pi, 1441)
    g = np.asarray(monotonicity_criterion(corrected, beta, 0))
    c_d = np.asarray(corrected.drag_coefficient(beta))
    warnings = []
    if g.min() <= 0:
        warnings.append(
            f"the corrected thrust is not monotone in n (g = {g.min():.3g} at beta = "
            f"{np.degrees(float(beta[np.argmin(g)])):.1f} deg): the factors ahead and astern differ by "
            f"{abs(k['thrust_ahead'] / k['thrust_astern'] - 1) * 100:.0f} %; a reference whose "
            "astern/ahead ratio is nearer the measured one needs less"
        )
    if c_d.min() < 0:
        warnings.append(
            f"the corrected model is not passive (c_D = {c_d.min():.3g} at beta = "
            f"{np.degrees(float(beta[np.argmin(c_d)])):.1f} deg)"
        )
    return BollardFit(
        model=corrected,
        **{key: float(v) for key, v in k.items()},
        points_ahead=int(sides["ahead"].size),
        points_astern=int(sides["astern"].size),
        **stats,
        ratio_measured=float(abs(thrust[i_s] / thrust[i_a])),
        ratio_model=float(abs(t_fit[i_s] / t_fit[i_a])),
        ratio_reference=float(abs(t_ref[i_s] / t_ref[i_a])),
        monotone_margin=float(g.min()),
        passivity_margin=float(c_d.min()),
        warnings=tuple(warnings),
    )
