"""The base of `jaxprop.models`: the frame rotation between (C_T, C_Q) and (c_L, c_D), the abstract
`CoefficientModel` every model derives from, and the lift and drag of any model over the angle of attack
(conventions in docs/conventions.md).

A model kind carries its own behaviour: besides its coefficients, each kind answers what export, constraint and
report code asks of it (its exact Fourier series where it has one, its JSON form and back, a description, an exact
drag minimum where it knows one), so that a new kind is one class here and one parametrisation in `jaxprop.fitting`.
"""

from __future__ import annotations

import abc
import dataclasses
import math
import re
from typing import Any, ClassVar, Literal

import equinox as eqx
import jax
import jax.core
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core import TORQUE_ARM, Array, is_host_value, origin_disk, polar_unit

# ---------------------------------------------------------------------------------------------------------------
# The frame rotation: (C_T, (2/0.7) C_Q) is (c_L, c_D) rotated by beta.
# ---------------------------------------------------------------------------------------------------------------


def lift_drag_to_thrust_torque_cs(
    c_l: ArrayLike, c_d: ArrayLike, cos_b: ArrayLike, sin_b: ArrayLike
) -> tuple[Array, Array]:
    """`(C_T, C_Q)` from lift and drag coefficients, given cos and sin of the advance angle (NumPy arrays for NumPy
    inputs, computed on the host without JAX dispatch; JAX arrays otherwise)."""
    if is_host_value(c_l, c_d, cos_b, sin_b):
        l, d, c, s = (np.asarray(x) for x in (c_l, c_d, cos_b, sin_b))
        return l * c - d * s, (l * s + d * c) / TORQUE_ARM  # pyright: ignore[reportReturnType]
    cos_b, sin_b = jnp.asarray(cos_b), jnp.asarray(sin_b)
    c_t = c_l * cos_b - c_d * sin_b
    c_q = (c_l * sin_b + c_d * cos_b) / TORQUE_ARM
    return jnp.asarray(c_t), jnp.asarray(c_q)


def thrust_torque_to_lift_drag_cs(
    c_t: ArrayLike, c_q: ArrayLike, cos_b: ArrayLike, sin_b: ArrayLike
) -> tuple[Array, Array]:
    """`(c_L, c_D)` from thrust and torque coefficients, given cos and sin of the advance angle (NumPy arrays for
    NumPy inputs, computed on the host without JAX dispatch; JAX arrays otherwise)."""
    host = is_host_value(c_t, c_q, cos_b, sin_b)
    if not host:
        cos_b, sin_b = jnp.asarray(cos_b), jnp.asarray(sin_b)
    tangential = TORQUE_ARM * c_q
    c_l = c_t * cos_b + tangential * sin_b
    c_d = tangential * cos_b - c_t * sin_b  # = -(c_t sin) + tangential cos, to the last bit
    if host:
        return c_l, c_d  # pyright: ignore[reportReturnType]
    return jnp.asarray(c_l), jnp.asarray(c_d)


def lift_drag_to_thrust_torque(c_l: ArrayLike, c_d: ArrayLike, beta: ArrayLike) -> tuple[Array, Array]:
    """`(C_T, C_Q)` from `(c_L, c_D)` at advance angle beta (radians)."""
    beta = jnp.asarray(beta)
    return lift_drag_to_thrust_torque_cs(c_l, c_d, jnp.cos(beta), jnp.sin(beta))


def thrust_torque_to_lift_drag(c_t: ArrayLike, c_q: ArrayLike, beta: ArrayLike) -> tuple[Array, Array]:
    """`(c_L, c_D)` from `(C_T, C_Q)` at advance angle beta (radians); NumPy in, NumPy out (on the host)."""
    if is_host_value(c_t, c_q, beta):
        b = np.asarray(beta, dtype=float)
        return thrust_torque_to_lift_drag_cs(
            np.asarray(c_t, dtype=float), np.asarray(c_q, dtype=float), np.cos(b), np.sin(b)
        )
    beta = jnp.asarray(beta)
    return thrust_torque_to_lift_drag_cs(c_t, c_q, jnp.cos(beta), jnp.sin(beta))


def fourier_derivatives_host(
    series: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], cos_b: np.ndarray, sin_b: np.ndarray, order: int
) -> np.ndarray:
    """C_T, C_Q and their beta-derivatives up to `order` of the Fourier series `(a_t, b_t, a_q, b_q)` (as
    `CoefficientModel.fourier_series` gives it) at flat float64 `cos_b`, `sin_b`, in NumPy: shape
    `(order + 1, 2, points)`. The k-th derivative of `a cos(j beta) + b sin(j beta)` is the series of coefficients
    `(j b, -j a)` applied k times; the harmonics are `cos(j beta)`, `sin(j beta)` from one arctan2 per point (an
    angle error of about j eps, as the recurrence)."""
    a_t, b_t, a_q, b_q = series
    j = np.arange(a_t.shape[0], dtype=np.float64)
    a, b = np.stack([a_t, a_q]), np.stack([b_t, b_q])  # (2, K + 1): C_T, C_Q
    jb = np.arctan2(np.asarray(sin_b, dtype=np.float64), np.asarray(cos_b, dtype=np.float64))[:, None] * j
    cj, sj = np.cos(jb), np.sin(jb)
    rows = []
    for _ in range(order + 1):
        rows.append((cj @ a.T + sj @ b.T).T)  # (2, points)
        a, b = j * b, -j * a
    return np.stack(rows)


# ---------------------------------------------------------------------------------------------------------------
# The base class, and the lift and drag of any model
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

    Each concrete kind sets `kind`, the name its JSON form carries (unique: `model_from_json` reads it back). The
    methods below have defaults that suit any kind; a kind overrides those it can answer better.
    """

    def __hash__(self) -> int:
        return value_hash(self)

    #: The kind's name in files and reports ("L", "H", "O", ...); "" for abstract classes. A family of kinds with an
    #: order (the harmonic model) sets the family's name here and spells each member `family-K` (`kind_name`).
    kind: ClassVar[str] = ""
    #: Whether the kind is a family whose members carry an order in their name (`kind_name()` is `kind-K`).
    ordered: ClassVar[bool] = False
    #: What a `jaxprop.data.Source` of the model calls it: "model", or "fourier" for a published series.
    source_kind: ClassVar[Literal["model", "fourier"]] = "model"

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        kind = cls.__dict__.get("kind", "")
        if kind:
            known = _KINDS.get(kind)
            if known is not None and known.__qualname__ != cls.__qualname__:
                raise TypeError(f"model kind {kind!r} is taken by {known.__qualname__}")
            _KINDS[kind] = cls

    # --- what a kind says about itself ----------------------------------------------------------------------------

    def fourier_series(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
        """The model's exact Fourier series in beta, `(a_t, b_t, a_q, b_q)` as float64 arrays of equal length
        (`C_T = sum_k a_t[k] cos k beta + b_t[k] sin k beta`, C_Q likewise), or None if it has none (a tabulated or
        open-water-extended model). Needs concrete parameters."""
        return None

    def sinusoidal_form(self) -> tuple[float, float, float, float, float] | None:
        """For models whose lift and drag are single second harmonics in beta (H and L): the constants
        `(l_c, l_s, d_0, d_c, d_s)` of `c_L = l_c cos 2 beta - l_s sin 2 beta`,
        `c_D = d_0 - (d_c cos 2 beta + d_s sin 2 beta)`; None for every other kind."""
        return None

    def design_pitch_angle(self) -> Array | None:
        """The pitch angle (radians) of the kind's lift/drag frame where it has one (H, L, harmonic, and a scaled
        model of one: its inner model's), else None (a Fourier series, a table)."""
        return None

    def kind_name(self) -> str:
        """This model's kind as every file, the CLI and reports spell it: `kind`, or `family-K` for a member of an
        ordered family (`"harmonic-4"`), the name `FitConfig.model` and `--model` take."""
        return self.kind

    def display_name(self) -> str:
        """The kind as a user reads it in messages: the class name, and for a wrapper what it wraps."""
        return type(self).__name__

    def exact_drag_minimum(self) -> tuple[float, float] | None:
        """`(min c_D, beta at the minimum in radians)` where the kind knows it in closed form, else None (then
        `jaxprop.models.passivity` samples the circle)."""
        return None

    def to_json(self) -> dict[str, Any]:
        """The model as a JSON-ready dict: `{"kind": kind, field: value, ...}` with arrays as (nested) lists of
        floats and inner models as their own JSON form. `model_from_json` reads it back."""
        if not self.kind:
            raise TypeError(f"{type(self).__name__} has no model kind; it cannot be written")
        out: dict[str, Any] = {"kind": self.kind_name()}
        for field in dataclasses.fields(self):
            out[field.name] = _encode(getattr(self, field.name), f"{self.kind}.{field.name}")
        return out

    @classmethod
    def from_json(cls, doc: Any) -> CoefficientModel:
        """Inverse of `to_json` for this kind (or, on the base class, for the kind the document names). Unknown or
        missing fields and non-finite values raise a ValueError naming the field."""
        if not isinstance(doc, dict):
            raise ValueError(f"model: expected a JSON object, got {type(doc).__name__}")
        kind = doc.get("kind")
        target = _kind_class(kind) if isinstance(kind, str) else None
        if target is None:
            raise ValueError(f"model.kind: unknown model kind {kind!r}; known: {', '.join(_known_kinds())}")
        if cls is not CoefficientModel and target is not cls:
            raise ValueError(f"model.kind: expected {cls.kind!r}, got {kind!r}")
        return target._from_fields(doc)

    @classmethod
    def _from_fields(cls, doc: dict[str, Any]) -> CoefficientModel:
        names = [f.name for f in dataclasses.fields(cls)]
        unknown = sorted(str(k) for k in doc if k != "kind" and k not in names)
        if unknown:
            raise ValueError(f"{cls.kind}: unknown field(s) {', '.join(unknown)}; expected {', '.join(names)}")
        values = {name: _decode(doc[name], f"{cls.kind}.{name}") for name in names if name in doc}
        try:
            return cls(**values)
        except TypeError as error:  # a missing field
            raise ValueError(f"{cls.kind}: {error}; expected the fields {', '.join(names)}") from None

    def describe(self) -> dict[str, Any]:
        """A short JSON-ready description for file headers and reports: the kind and its scalar parameters (the
        full `to_json` unless a kind says less)."""
        return self.to_json()

    def summary(self) -> str:
        """One line naming the model and its parameters, for reports and comment headers."""
        scalars = {k: v for k, v in self.describe().items() if k != "kind" and isinstance(v, float)}
        params = ", ".join(f"{k} = {v!r}" for k, v in scalars.items())
        return f"{self.kind_name() or type(self).__name__} model" + (f" ({params})" if params else "")

    def __repr__(self) -> str:
        """The model with its values, e.g. `LModel(cl_max=0.5749, cd_min=0.0273, ...)` (from `to_json()`; angles in
        radians, as stored). A model without a JSON form, or inside a trace (values unknown), prints as Equinox
        prints any module."""
        try:
            doc = self.to_json()
        except (TypeError, ValueError):
            return eqx.tree_pformat(self)
        return _repr_json(type(self).__name__, doc)

    @abc.abstractmethod
    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        """`(C_T, C_Q)` at the advance angle whose cosine and sine are given (any broadcastable shapes)."""

    def coefficient_derivatives_cs(self, cos_b: ArrayLike, sin_b: ArrayLike, order: int) -> Array:
        """C_T, C_Q and their derivatives in beta (per radian^k) up to `order` (static), at the advance angle whose
        cosine and sine are given: an array of shape `(order + 1, 2, *shape)`, `[k, 0]` the k-th derivative of C_T.

        This default differentiates `coefficients_cs` along the unit circle (nested forward mode): C(beta + t) at
        t = 0 with (cos, sin) rotated by t, a rotation that is exact at t = 0, so `[0]` is `coefficients_cs` to the
        last bit. A kind with a cheaper exact form (the Fourier series: its derivatives are series too) overrides it.
        """
        cos_b, sin_b = jnp.asarray(cos_b), jnp.asarray(sin_b)

        def along(t):
            ct, st = jnp.cos(t), jnp.sin(t)
            return jnp.stack(self.coefficients_cs(cos_b * ct - sin_b * st, sin_b * ct + cos_b * st))

        t0 = jnp.zeros(jnp.broadcast_shapes(cos_b.shape, sin_b.shape), jnp.result_type(cos_b, sin_b))
        one = jnp.ones_like(t0)
        derivatives = [along]
        for _ in range(order):
            derivatives.append(lambda t, f=derivatives[-1]: jax.jvp(f, (t,), (one,))[1])
        return jnp.stack([f(t0) for f in derivatives])

    def host_coefficient_derivatives(self, cos_b: np.ndarray, sin_b: np.ndarray, order: int) -> np.ndarray | None:
        """What `coefficient_derivatives_cs` gives, computed on the host in NumPy (flat float64 `cos_b`, `sin_b`; an
        array of shape `(order + 1, 2, points)`), or None (this default) if the kind has no cheap host form, in which
        case `coefficient_jets` runs its compiled program. Needs concrete parameters."""
        return None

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
        return (
            jnp.where(overflow & (c_t == 0), 0.0, r2 * c_t),
            jnp.where(overflow & (c_q == 0), 0.0, r2 * c_q),
        )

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


# ---------------------------------------------------------------------------------------------------------------
# The model codec: kinds by name, fields by annotation
# ---------------------------------------------------------------------------------------------------------------

_KINDS: dict[str, type[CoefficientModel]] = {}


def model_kinds() -> dict[str, type[CoefficientModel]]:
    """The registered model kinds by name (every subclass of `CoefficientModel` that sets `kind`). An ordered family
    is listed once, by its family name (`"harmonic"`); its members are named `family-K` (`"harmonic-4"`)."""
    return dict(_KINDS)


def _kind_class(name: str) -> type[CoefficientModel] | None:
    """The class of the kind `name`: a registered kind, or a member `family-K` of an ordered family."""
    if name in _KINDS and not _KINDS[name].ordered:
        return _KINDS[name]
    match = re.fullmatch(r"(.+)-(\d+)", name)
    family = _KINDS.get(match.group(1)) if match else None
    if family is not None and family.ordered:
        return family
    if name in _KINDS:  # a family's bare name: the old form, which the family reads with a deprecation warning
        return _KINDS[name]
    return None


def _known_kinds() -> list[str]:
    return sorted(f"{name}-K" if cls.ordered else name for name, cls in _KINDS.items())


def model_from_json(doc: Any) -> CoefficientModel:
    """The model a `CoefficientModel.to_json` document describes (its `kind` picks the class)."""
    return CoefficientModel.from_json(doc)


def _repr_json(name: str, doc: dict[str, Any]) -> str:
    """`Name(field=value, ...)` from a model's JSON form: numbers to 6 significant digits, inner models likewise."""

    def shown(value: Any) -> str:
        if isinstance(value, dict) and "kind" in value:
            kinds = model_kinds()
            inner = kinds[value["kind"]].__name__ if value["kind"] in kinds else str(value["kind"])
            return _repr_json(inner, value)
        if isinstance(value, float):
            return f"{value:.6g}"
        if isinstance(value, list):
            return "[" + ", ".join(shown(v) for v in value) + "]"
        return repr(value)

    return f"{name}(" + ", ".join(f"{k}={shown(v)}" for k, v in doc.items() if k != "kind") + ")"


def _encode(value: Any, where: str) -> Any:
    if isinstance(value, CoefficientModel):
        return value.to_json()
    if isinstance(value, str | bool | int) and not isinstance(value, np.integer):
        return value
    array = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{where}: holds a non-finite value; a model with one cannot be written")
    return float(array) if array.ndim == 0 else array.tolist()


def _decode(value: Any, where: str) -> Any:
    if isinstance(value, dict):
        return model_from_json(value)
    if isinstance(value, str | bool):
        return value
    if isinstance(value, int | float):
        if not math.isfinite(float(value)):
            raise ValueError(f"{where}: must be a finite number, got {value!r}")
        return float(value)
    if isinstance(value, list):
        try:
            array = np.asarray(value, dtype=float)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"{where}: must be a list of numbers") from None
        if array.dtype == object or not np.all(np.isfinite(array)):
            raise ValueError(f"{where}: must be a list of finite numbers")
        return array
    raise ValueError(f"{where}: unexpected {type(value).__name__}")
