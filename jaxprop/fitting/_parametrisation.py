"""One parametrisation object per fittable model: everything the fit needs to know about a model kind.

A parametrisation owns the model's physical parameters and which of them are angles, the transform between the
solver's unknowns and the physical parameters (which makes constraints such as passivity hold by construction),
the starting points, the canonical representative of the parameter symmetries, and how to build the model. The rest
of the fitting package is written against this interface only, so a new model kind is one new class registered
here, and nothing else changes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from ..models import CoefficientModel, HarmonicModel, HModel, LModel, thrust_torque_to_lift_drag

__all__ = [
    "HARMONIC_ORDERS",
    "HParametrisation",
    "HarmonicParametrisation",
    "LParametrisation",
    "Parametrisation",
    "parametrisation",
    "register",
    "registered",
]


class Parametrisation:
    """The interface of a model kind's parametrisation (subclass it and `register` an instance).

    Attributes, class attributes but for `kind` and `names`, which a parametrisation of a family (the harmonic one,
    by order) sets per instance: `kind` (the registry key, e.g. "L"), `names` (physical parameters except the pitch
    angle, in order), `angles` (which names are angles, reported in degrees too), `default_efficiency_weight`,
    `zero_order_margin` (how far, in degrees, thrust must vanish before torque in the first quadrant: > 0 required
    when the value is 0, >= -1e-6 allowed when it is negative).
    """

    kind: str
    names: tuple[str, ...]
    angles: ClassVar[tuple[str, ...]] = ()
    default_efficiency_weight: ClassVar[float] = 0.0
    zero_order_margin: ClassVar[float] = 0.0
    #: Residual windows (lo, hi, weight) and anchors (beta, weight) when the config gives none (None: beta_range).
    default_windows: ClassVar[tuple[tuple[float, float, float], ...] | None] = None
    default_anchors: ClassVar[tuple[tuple[float, float], ...]] = ()
    #: True for a model with more parameters than the data need by design (an order chosen by evidence): a
    #: poorly conditioned Jacobian is then a warning, not a failure.
    overparametrised: ClassVar[bool] = False
    #: True for a kind whose efficiency reaches 1 by its form (Healey's H-model, where c_D = 0 on the thrusting
    #: branch): its fit warns that `jaxprop check` says no to `eta_below_one` instead of failing on it.
    lossless_by_form: ClassVar[bool] = False
    #: One line explaining the parameters (printed under a fit report).
    legend: str = ""

    def build(self, params: Mapping[str, Any]) -> CoefficientModel:
        """The model from physical parameters (names plus `pitch_angle`); raises ValueError if they are invalid."""
        raise NotImplementedError

    def physical(self, values: Mapping[str, Any], fixed: Mapping[str, Any], constrained: bool) -> dict[str, Any]:
        """Physical parameters from the solver's unknowns `values` and the `fixed` ones. Written with arithmetic
        only, so that it runs on NumPy and JAX values alike. Default: unknowns are the parameters themselves."""
        return {**fixed, **values}

    def unknowns(self, params: Mapping[str, float], fixed: Mapping[str, float], constrained: bool) -> dict[str, float]:
        """Inverse of `physical` for a starting point (only the names that are free need be right)."""
        return dict(params)

    def starts(
        self, source_model: CoefficientModel | None, lift_drag: tuple[np.ndarray, np.ndarray] | None, phi: float
    ):
        """Starting points (dicts of physical parameters): from Healey's approximation of the source model (the seed
        paper's procedure) or from the data rotated into the lift/drag frame."""
        raise NotImplementedError

    def canonical(self, params: dict[str, float]) -> dict[str, float]:
        """One representative of the parametrisation's symmetries."""
        return params

    def drag_order(self, model: CoefficientModel) -> float | None:
        """c_Dmax - c_Dmin where the model has both (a constraint margin), else None."""
        return None

    def check_pitch_angle_fit(self, fixed: Mapping[str, float]) -> None:
        """Raise a ValueError if phi cannot be fitted together with the free parameters."""
        raise ValueError(f"FitConfig: fit_pitch_angle is not supported for the {self.kind}-model")


def _healey_amplitudes(source_model, lift_drag, phi) -> tuple[float, float]:
    if source_model is not None:
        h = HModel.from_model(source_model, phi)
        return float(h.cl_max), float(h.cd_max)
    c_l, c_d = lift_drag
    return max(float(np.max(np.abs(c_l))), 0.1), max(float(np.max(np.abs(c_d))), 0.2)


def _half_turn(angle: float) -> float:
    """`angle` moved into (-90, 90] deg by multiples of 180 deg (the period of the offsets in the formulas)."""
    return float(np.pi / 2 - np.mod(np.pi / 2 - angle, np.pi))


class LParametrisation(Parametrisation):
    """The L-model. Constrained: `c_Dmin = u^2` and `c_Dmax = c_Dmin + v^2`, so passivity and c_Dmax >= c_Dmin hold
    by construction for any unknowns (u, v)."""

    kind = "L"
    names = ("cl_max", "cd_min", "cd_max", "o_l", "o_d")
    angles = ("o_l", "o_d")
    default_efficiency_weight = 1.25
    zero_order_margin = 0.0
    legend = (
        "c_L = cl_max sin(2 (alpha - o_l)), c_D = cd_min + (cd_max - cd_min) sin^2(alpha - o_d) with alpha = "
        "pitch_angle - beta; cl_max, cd_min, cd_max dimensionless, o_l, o_d and pitch_angle in rad (deg in brackets)"
    )

    def build(self, params):
        return LModel(*(params[k] for k in (*self.names, "pitch_angle")))

    def physical(self, values, fixed, constrained):
        out = {**fixed, **values}
        if constrained:
            if "cd_min" in values:
                out["cd_min"] = values["cd_min"] ** 2
            if "cd_max" in values:
                out["cd_max"] = out.get("cd_min", 0.0) + values["cd_max"] ** 2
        return out

    def unknowns(self, params, fixed, constrained):
        out = dict(params)
        if constrained:
            out["cd_min"] = math.sqrt(max(params["cd_min"], 0.0))
            base = fixed.get("cd_min", params["cd_min"])
            out["cd_max"] = math.sqrt(max(params["cd_max"] - base, 1e-6))
        return out

    def starts(self, source_model, lift_drag, phi):
        cl, cd = _healey_amplitudes(source_model, lift_drag, phi)
        offsets = np.deg2rad([-4.0, 0.0, 4.0])
        return [
            {"cl_max": cl, "cd_min": cd_min, "cd_max": max(cd, cd_min + 0.05), "o_l": o_l, "o_d": o_d}
            for o_l in offsets
            for o_d in offsets
            for cd_min in (0.01, 0.04)
        ]

    def canonical(self, params):
        # c_Lmax sin 2(a - o) is unchanged by (c_Lmax, o) -> (-c_Lmax, o + 90 deg).
        out = dict(params)
        if out["cl_max"] < 0:
            out["cl_max"], out["o_l"] = -out["cl_max"], out["o_l"] + 0.5 * np.pi
        out["o_l"], out["o_d"] = _half_turn(out["o_l"]), _half_turn(out["o_d"])
        return out

    def drag_order(self, model):
        if not isinstance(model, LModel):
            raise TypeError(f"LParametrisation.drag_order: an LModel is needed, got {type(model).__name__}")
        return float(model.cd_max) - float(model.cd_min)  # on the host: no JAX dispatch

    def check_pitch_angle_fit(self, fixed):
        if not ({"o_l", "o_d"} & set(fixed)):
            raise ValueError(
                "FitConfig: the L-model depends on the pitch angle only through phi - o_L and phi - o_D, so phi "
                "and both offsets cannot be fitted together (the Jacobian loses rank). Keep phi fixed (the "
                "default, from P/D by eq. 6) or fix one offset, e.g. fixed={'o_d': 0.0} (command line: --fix o_d=0)"
            )


class HParametrisation(Parametrisation):
    """Healey's H-model: c_Lmax and c_Dmax, no offsets (its thrust and torque vanish together: zero order margin 0
    is allowed)."""

    kind = "H"
    names = ("cl_max", "cd_max")
    lossless_by_form = True
    default_efficiency_weight = 0.0
    zero_order_margin = -1e-6
    legend = (
        "c_L = cl_max sin(2 alpha), c_D = cd_max sin^2(alpha) with alpha = pitch_angle - beta (Healey's model); "
        "cl_max, cd_max dimensionless, pitch_angle in rad (deg in brackets)"
    )

    def build(self, params):
        return HModel(params["cl_max"], params["cd_max"], params["pitch_angle"])

    def starts(self, source_model, lift_drag, phi):
        cl, cd = _healey_amplitudes(source_model, lift_drag, phi)
        return [{"cl_max": cl, "cd_max": max(cd, 0.05)}]

    def check_pitch_angle_fit(self, fixed):
        raise ValueError("FitConfig: the H-model has no offsets; fit_pitch_angle would fit phi itself")


class HarmonicParametrisation(Parametrisation):
    """The harmonic lift/drag model of order K (`jaxprop.models.HarmonicModel`): c_L a trigonometric polynomial
    of order K in alpha (`a0..aK`, `b1..bK`), c_D = |sum_k z_k e^{i k alpha}|^2 (`zr0..zrK`, `zi1..ziK`), passive
    by construction. `zi0 = 0` fixes the phase that c_D does not see, and `zr0 >= 0` the sign (canonical form).

    Its defaults fit the whole circle: residuals over -180..180 deg plus 0-50 deg at weight 5, bollard ahead and
    astern as anchors at weight 3000, the efficiency-shape terms at 0.25 and the same penalties as the L-model
    (monotone thrust, thrust zero before torque zero). The weights are a measured compromise (fits/README.md,
    "Four quadrants and bollard"): the efficiency-shape terms pull against the bollard torque (at the L-model's
    1.25 the bollard torque ahead missed by up to 13 %), and lighter anchors leave the bollard points to the
    whole-circle residual, which a monotone order-4 model cannot follow there within 2 %."""

    default_efficiency_weight = 0.25
    zero_order_margin = 0.0
    default_windows = ((-np.pi, np.pi, 1.0), (0.0, math.radians(50.0), 5.0))
    default_anchors = ((0.0, 3000.0), (np.pi, 3000.0))
    overparametrised = True

    def __init__(self, order: int):
        self.order = order
        self.kind = f"harmonic-{order}"
        k = range(order + 1)
        self.names = (
            *(f"a{i}" for i in k),
            *(f"b{i}" for i in k if i),
            *(f"zr{i}" for i in k),
            *(f"zi{i}" for i in k if i),
        )
        self.legend = (
            f"c_L = sum_k a_k cos(k alpha) + b_k sin(k alpha) (a0..a{order}, b1..b{order}), c_D = "
            f"|sum_k (zr_k + i zi_k) e^(i k alpha)|^2 (zr0..zr{order}, zi1..zi{order}; zi0 = 0), k = 0..{order}, "
            "alpha = pitch_angle - beta in rad; all coefficients dimensionless"
        )

    def _arrays(self, params):
        import jax.numpy as jnp

        k = range(self.order + 1)
        zero = 0.0 * params["a0"]
        return (
            jnp.stack([params[f"a{i}"] for i in k]),
            jnp.stack([zero, *(params[f"b{i}"] for i in k if i)]),
            jnp.stack([params[f"zr{i}"] for i in k]),
            jnp.stack([zero, *(params[f"zi{i}"] for i in k if i)]),
        )

    def build(self, params):
        return HarmonicModel(*self._arrays(params), params["pitch_angle"])

    def starts(self, source_model, lift_drag, phi):
        # The L-model's starting points, each written exactly as a harmonic model (the L-model is the member with
        # harmonics 0 and 2 only); for a source model over the whole circle, also its projection (`_spectral`).
        out = [] if source_model is None else [self._spectral(source_model, phi)]
        for start in LParametrisation().starts(source_model, lift_drag, phi):
            h = HarmonicModel.from_lmodel(LModel(**start, pitch_angle=phi), order=max(self.order, 2))
            arrays = [np.asarray(x, dtype=float)[: self.order + 1] for x in (h.a, h.b, h.zr, h.zi)]
            # Orders below 2 cannot hold the L-model's second harmonics: the truncation is only a start.
            out.append(self._params_of(*arrays))
        return out

    def _spectral(self, model, phi) -> dict[str, float]:
        """The source's lift and drag projected on order K: c_L by its truncated Fourier series, c_D by the
        Fejér–Riesz factor of its truncated series (lifted to stay positive) taken with all roots inside the unit
        circle. Near the unconstrained whole-circle optimum, where the L-model's starts (harmonics 0 and 2 only)
        can leave the solver in a local minimum with bollard errors of several percent."""
        k_max, n = self.order, 1024
        alpha = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        beta = phi - alpha
        c_t, c_q = (np.asarray(x, dtype=float) for x in model.coefficients(beta))
        c_l, c_d = (np.asarray(x) for x in thrust_torque_to_lift_drag(c_t, c_q, beta))
        f_l, f_d = np.fft.fft(c_l) / n, np.fft.fft(c_d) / n
        a = np.concatenate([[f_l[0].real], 2.0 * f_l[1 : k_max + 1].real])
        b = np.concatenate([[0.0], -2.0 * f_l[1 : k_max + 1].imag])
        # p(alpha) = sum_{|k| <= K} p_k e^{ik alpha}; lifted so that its minimum is 5 % of its mean (roots off the
        # circle, a well-conditioned factor), then z^K p(z) = c^2 h(z) h*(1/z) with h's roots inside the circle.
        p = np.concatenate([np.conj(f_d[1 : k_max + 1][::-1]), f_d[: k_max + 1]])
        values = np.real(np.exp(1j * np.outer(alpha, np.arange(-k_max, k_max + 1))) @ p)
        p[k_max] += max(0.0, 0.05 * max(p[k_max].real, 1e-3) - values.min())
        if k_max == 0:
            h = np.asarray([np.sqrt(p[0].real)], dtype=complex)
        else:
            roots = np.roots(p[::-1])
            inside = roots[np.argsort(np.abs(roots))][:k_max]
            h = np.poly(inside)[::-1]  # lowest power first
            lifted = np.real(np.exp(1j * np.outer(alpha, np.arange(-k_max, k_max + 1))) @ p)
            h *= np.sqrt(np.mean(lifted) / np.mean(np.abs(np.polyval(h[::-1], np.exp(1j * alpha))) ** 2))
        h *= np.exp(-1j * np.angle(h[0]))  # the phase c_D does not see: z_0 real and >= 0
        return self._params_of(a, b, h.real, h.imag)

    def _params_of(self, a, b, zr, zi) -> dict[str, float]:
        k = range(self.order + 1)
        return {
            **{f"a{i}": float(a[i]) for i in k},
            **{f"b{i}": float(b[i]) for i in k if i},
            **{f"zr{i}": float(zr[i]) for i in k},
            **{f"zi{i}": float(zi[i]) for i in k if i},
        }

    def unknowns(self, params, fixed, constrained):
        return dict(params)

    def canonical(self, params):
        # c_D = |h|^2 does not change with h -> -h: keep zr0 >= 0.
        if params.get("zr0", 0.0) < 0:
            params = {k: (-v if k.startswith("z") else v) for k, v in params.items()}
        return params

    def check_pitch_angle_fit(self, fixed):
        raise ValueError(
            "FitConfig: the harmonic model's lift and drag harmonics absorb any change of phi (alpha = phi - beta): "
            "phi cannot be fitted; it stays fixed from P/D"
        )


#: The harmonic model's orders that the registry offers (`harmonic-1` .. `harmonic-8`).
HARMONIC_ORDERS = range(1, 9)

_REGISTRY: dict[str, Parametrisation] = {}


def register(p: Parametrisation) -> Parametrisation:
    """Add a parametrisation to the registry under `p.kind` (a new fittable model kind)."""
    _REGISTRY[p.kind] = p
    return p


def registered() -> tuple[str, ...]:
    """The registered model kinds."""
    return tuple(_REGISTRY)


def parametrisation(kind: str) -> Parametrisation:
    """The parametrisation of model kind `kind`; a ValueError lists the registered kinds."""
    try:
        return _REGISTRY[kind]
    except (KeyError, TypeError):
        raise ValueError(f"unknown model kind {kind!r} (known: {', '.join(_REGISTRY)})") from None


def lift_drag_of(c_t, c_q, beta) -> tuple[np.ndarray, np.ndarray]:
    """Data rotated into the lift/drag frame (for starting points without a source model), on the host."""
    c_l, c_d = thrust_torque_to_lift_drag(*(np.asarray(x, dtype=float) for x in (c_t, c_q, beta)))
    return np.asarray(c_l), np.asarray(c_d)


register(LParametrisation())
register(HParametrisation())
for _order in HARMONIC_ORDERS:
    register(HarmonicParametrisation(_order))
