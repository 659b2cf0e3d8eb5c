"""Tables: four-quadrant beta tables, open-water tables and Fourier coefficients, written and read back.

Every table states its conventions in its metadata (docs/export.md, docs/conventions.md): CSV files in `# key: value`
comment lines before the header (the format of docs/data-formats.md, "User files"), JSON files in a `convention`
and a `model` object. Numbers are written with 17 significant digits, so that reading a table back gives the
exported float64 values exactly.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._conventions import BLADE_SPEED_FACTOR
from .._io import atomic_write_text, dumps_strict, read_json
from ..bollard import AsymmetricScaledModel
from ..coefficients import CoefficientModel, FourierModel, HModel, LModel, ScaledModel
from ..harmonic import HarmonicModel
from ._common import (
    CONVENTION,
    check_choice,
    check_integer,
    check_number,
    check_target,
    describe_model,
    evaluate,
    model_summary,
    precision,
    resolve_target,
)

Array = jnp.ndarray

BETA_TABLE_FORMAT = "jaxprop-beta-table-1"
OPEN_WATER_FORMAT = "jaxprop-open-water-1"
FOURIER_FORMAT = "jaxprop-fourier-1"
#: Samples per table interval on which the interpolation error stated in a table's metadata is measured.
ERROR_SUBSAMPLES = 16
#: Samples of the grid on which a non-exact Fourier projection is computed (FFT) and of the grid, offset by half a
#: sample and twice as fine, on which its error is measured.
FOURIER_SAMPLES = 4096
_MAX_JSON_BYTES = 64 * 2**20
_INTERPOLATIONS = ("cubic", "linear")


# ---------------------------------------------------------------------------------------------------------------
# The interpolating model
# ---------------------------------------------------------------------------------------------------------------


class TabulatedModel(CoefficientModel):
    """C_T(beta) and C_Q(beta) interpolated periodically (period 2 pi) between tabulated advance angles.

    `"cubic"`: the periodic cubic spline (C^2, second derivatives continuous across the wrap); `"linear"`: piecewise
    linear (C^0). Equal to the table at its points (to rounding of the angle recovered from `(cos beta, sin beta)`).

    **Arguments:**

    - `beta`: tabulated angles in radians, strictly increasing, spanning less than 2 pi (any start).
    - `c_t`, `c_q`: the coefficients at those angles.
    - `interpolation`: `"cubic"` (at least 3 points) or `"linear"` (at least 2).
    """

    knots: Array
    coef_t: Array
    coef_q: Array
    interpolation: str = eqx.field(static=True)

    def __init__(self, beta: ArrayLike, c_t: ArrayLike, c_q: ArrayLike, interpolation: str = "cubic"):
        check_choice("TabulatedModel: interpolation", interpolation, _INTERPOLATIONS)
        beta = np.asarray(beta, dtype=float)
        c_t = np.asarray(c_t, dtype=float)
        c_q = np.asarray(c_q, dtype=float)
        if beta.ndim != 1 or c_t.shape != beta.shape or c_q.shape != beta.shape:
            raise ValueError(
                f"TabulatedModel: beta, c_t, c_q must be 1-D arrays of one length, got shapes {beta.shape}, "
                f"{c_t.shape}, {c_q.shape}"
            )
        least = 3 if interpolation == "cubic" else 2
        if beta.size < least:
            raise ValueError(f"TabulatedModel: {interpolation} interpolation needs at least {least} points, "
                             f"got {beta.size}")  # fmt: skip
        for name, value in (("beta", beta), ("c_t", c_t), ("c_q", c_q)):
            if not np.all(np.isfinite(value)):
                raise ValueError(f"TabulatedModel: {name} must be finite")
        if np.any(np.diff(beta) <= 0):
            raise ValueError("TabulatedModel: beta must be strictly increasing")
        if beta[-1] - beta[0] >= 2 * np.pi:
            raise ValueError("TabulatedModel: beta must span less than 2 pi (each angle once, modulo 2 pi)")
        knots = np.append(beta, beta[0] + 2 * np.pi)
        self.interpolation = interpolation
        self.knots = jnp.asarray(knots)
        self.coef_t = jnp.asarray(_piecewise(knots, c_t, interpolation))
        self.coef_q = jnp.asarray(_piecewise(knots, c_q, interpolation))

    @property
    def beta(self) -> np.ndarray:
        """The tabulated angles in radians."""
        return np.asarray(self.knots[:-1])

    def coefficients_cs(self, cos_b: ArrayLike, sin_b: ArrayLike) -> tuple[Array, Array]:
        beta = jnp.arctan2(jnp.asarray(sin_b), jnp.asarray(cos_b))
        start = self.knots[0]
        u = jnp.mod(beta - start, 2 * jnp.pi) + start
        i = jnp.clip(jnp.searchsorted(self.knots, u, side="right") - 1, 0, self.knots.shape[0] - 2)
        t = u - self.knots[i]

        def horner(coef):
            c = coef[i]
            return c[..., 0] + t * (c[..., 1] + t * (c[..., 2] + t * c[..., 3]))

        return horner(self.coef_t), horner(self.coef_q)


def _piecewise(knots: np.ndarray, y: np.ndarray, interpolation: str) -> np.ndarray:
    """Coefficients `(a, b, c, d)` per interval of `a + b t + c t^2 + d t^3`, t = beta - knots[i]; y periodic."""
    h = np.diff(knots)
    y_next = np.roll(y, -1)
    slope = (y_next - y) / h
    if interpolation == "linear":
        return np.stack([y, slope, np.zeros_like(y), np.zeros_like(y)], axis=1)
    m = _periodic_second_derivatives(h, slope)
    m_next = np.roll(m, -1)
    return np.stack([y, slope - h * (2 * m + m_next) / 6, m / 2, (m_next - m) / (6 * h)], axis=1)


def _periodic_second_derivatives(h: np.ndarray, slope: np.ndarray) -> np.ndarray:
    """Second derivatives M of the periodic cubic spline: the cyclic tridiagonal system
    `h[i-1] M[i-1] + 2 (h[i-1] + h[i]) M[i] + h[i] M[i+1] = 6 (slope[i] - slope[i-1])`, by the Thomas algorithm with
    the Sherman-Morrison correction for the two corner entries (O(n); the matrix is diagonally dominant)."""
    n = h.size
    h_prev = np.roll(h, 1)
    lower, diag, upper = h_prev.copy(), 2 * (h_prev + h), h.copy()
    rhs = 6 * (slope - np.roll(slope, 1))
    if n == 3:
        # Too small for the corner correction's assumptions; solve directly.
        a = np.zeros((3, 3))
        for i in range(3):
            a[i, i] = diag[i]
            a[i, (i - 1) % 3] += lower[i]
            a[i, (i + 1) % 3] += upper[i]
        return np.linalg.solve(a, rhs)
    gamma = -diag[0]
    d = diag.copy()
    d[0] -= gamma
    d[-1] -= upper[-1] * lower[0] / gamma
    u = np.zeros(n)
    u[0], u[-1] = gamma, upper[-1]
    x = _thomas(lower, d, upper, rhs)
    z = _thomas(lower, d, upper, u)
    factor = (x[0] + lower[0] * x[-1] / gamma) / (1 + z[0] + lower[0] * z[-1] / gamma)
    return x - factor * z


def _thomas(lower: np.ndarray, diag: np.ndarray, upper: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    n = diag.size
    c = np.zeros(n)
    d = np.zeros(n)
    c[0], d[0] = upper[0] / diag[0], rhs[0] / diag[0]
    for i in range(1, n):
        denom = diag[i] - lower[i] * c[i - 1]
        c[i] = upper[i] / denom
        d[i] = (rhs[i] - lower[i] * d[i - 1]) / denom
    x = np.zeros(n)
    x[-1] = d[-1]
    for i in range(n - 2, -1, -1):
        x[i] = d[i] - c[i] * x[i + 1]
    return x


def interpolation_error(
    model: CoefficientModel, beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray, ranges: Sequence[tuple[float, float]]
) -> dict[str, Any]:
    """Max |interpolated - model| of C_T and C_Q, for cubic and linear interpolation of the table (beta in radians),
    measured on `ERROR_SUBSAMPLES` points per table interval within `ranges` (radian intervals)."""
    order = np.argsort(np.mod(beta, 2 * np.pi))
    b = np.mod(beta, 2 * np.pi)[order]
    fine = np.concatenate(
        [
            b[:-1, None] + np.diff(b)[:, None] * np.linspace(0, 1, ERROR_SUBSAMPLES + 1)[None, :-1],
            (b[-1] + (b[0] + 2 * np.pi - b[-1]) * np.linspace(0, 1, ERROR_SUBSAMPLES + 1)[:-1])[None],
        ]
    )
    fine = fine.ravel()
    inside = np.zeros(fine.shape, dtype=bool)
    for lo, hi in ranges:
        inside |= np.mod(fine - lo, 2 * np.pi) <= (hi - lo) + 1e-12
    fine = fine[inside]
    ref_t, ref_q = evaluate(model, fine)
    out: dict[str, Any] = {"measured_on": f"{ERROR_SUBSAMPLES} points per table interval", "points": int(fine.size)}
    for kind in _INTERPOLATIONS:
        tab = TabulatedModel(b, c_t[order], c_q[order], kind)
        got_t, got_q = evaluate(tab, fine)
        out[kind] = {"ct": float(np.max(np.abs(got_t - ref_t))), "cq": float(np.max(np.abs(got_q - ref_q)))}
    return out


# ---------------------------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------------------------


def _number(x: float) -> str:
    """The shortest text that reads back as the same float64 (Python's repr)."""
    return "nan" if not math.isfinite(x) else repr(float(x))


def _format_of(path: Path, fmt: str | None) -> str:
    check_target(path)
    if fmt is None:
        fmt = path.suffix.lower().lstrip(".")
    return check_choice(f"format of {path} (file suffix or file_format)", fmt, ("csv", "json"))


def _csv_text(comments: Sequence[str], meta: dict[str, str], columns: Sequence[str],
              rows: Sequence[Sequence[float]]) -> str:  # fmt: skip
    out = io.StringIO()
    for line in comments:
        out.write(f"# {line}\n")
    for key, value in meta.items():
        out.write(f"# {key}: {value}\n")
    out.write(",".join(columns) + "\n")
    for row in rows:
        out.write(",".join(_number(v) for v in row) + "\n")
    return out.getvalue()


def _flat_meta(doc: dict[str, Any]) -> dict[str, str]:
    """Metadata values as one-line strings for `# key: value` comments (objects as compact JSON)."""
    return {k: v if isinstance(v, str) else json.dumps(v, separators=(",", ":")) for k, v in doc.items()}


def _beta_grid(step_deg: float) -> np.ndarray:
    step = check_number("step_deg", step_deg, 0.0, 90.0, strict_low=True)
    count = round(360.0 / step)
    if count < 4 or abs(count * step - 360.0) > 1e-9 * 360.0:
        raise ValueError(f"step_deg must divide 360 (e.g. 0.5, 1, 2.5, 5), got {step_deg!r}")
    return 360.0 * np.arange(count) / count


def export_beta_table(
    model_or_source: Any,
    path: str | Path,
    *,
    step_deg: float = 1.0,
    file_format: Literal["csv", "json"] | None = None,
    scaling: Literal["plain", "published"] = "plain",
) -> Path:
    """Write C_T(beta) and C_Q(beta) over the full circle, beta = 0, step, ..., 360 - step degrees.

    `model_or_source`: a `CoefficientModel`, `Propeller`, `Thruster` (its propeller's model) or any source of
    `jaxprop.sources.resolve` (`scaling` applies to Fourier CSV sources). `step_deg` must divide 360.
    `file_format`: "csv" or "json", default from the suffix of `path`. CSV: `beta_deg,C_T,C_Q` with `# key: value`
    metadata (readable by `jaxprop.data.read_samples_csv` too); JSON: keys `beta_deg`, `ct`, `cq` plus `format`,
    `convention`, `model`, `interpolation_error`. The stated interpolation error is the max deviation of the cubic
    and linear interpolants of the table (`read_beta_table`) from the model, `ERROR_SUBSAMPLES` points per interval.
    """
    path = Path(path)
    fmt = _format_of(path, file_format)
    model = resolve_target(model_or_source, scaling).model
    beta_deg = _beta_grid(step_deg)
    c_t, c_q = evaluate(model, np.deg2rad(beta_deg))
    error = interpolation_error(model, np.deg2rad(beta_deg), c_t, c_q, [(0.0, 2 * np.pi)])
    meta = {
        "format": BETA_TABLE_FORMAT,
        "step_deg": float(step_deg),
        "precision": precision(),
        "convention": CONVENTION,
        "model": describe_model(model),
        "interpolation_error": error,
    }
    if fmt == "json":
        return atomic_write_text(path, dumps_strict({**meta, "beta_deg": list(beta_deg), "ct": list(c_t),
                                                     "cq": list(c_q)}))  # fmt: skip
    comments = [
        f"Four-quadrant coefficients of the {model_summary(model)}, every {float(step_deg):g} deg (plain C_T, C_Q).",
        "Conventions: docs/conventions.md; read back with jaxprop.export.read_beta_table.",
    ]
    text = _csv_text(comments, _flat_meta(meta), ("beta_deg", "C_T", "C_Q"), np.stack([beta_deg, c_t, c_q], axis=1))
    return atomic_write_text(path, text)


def open_water_table(
    model: CoefficientModel, J: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`(K_T, K_Q, eta_0)` of the ahead branch (beta = atan(J / 0.7 pi), n > 0 right-handed) and of the astern
    branch (beta + pi, n < 0) at advance ratios J (any sign), `K = C (pi/8) (J^2 + (0.7 pi)^2)`,
    `eta_0 = J K_T / (2 pi K_Q)` (inf where K_Q = 0)."""
    beta = np.arctan(J / BLADE_SPEED_FACTOR)
    scale = (np.pi / 8.0) * (J * J + BLADE_SPEED_FACTOR**2)
    out = []
    for b in (beta, beta + np.pi):
        c_t, c_q = evaluate(model, b)
        k_t, k_q = scale * c_t, scale * c_q
        with np.errstate(divide="ignore", invalid="ignore"):
            eta = np.where(J * k_t == 0, 0.0, J * k_t / (2 * np.pi * k_q))
        out += [k_t, k_q, eta]
    return tuple(out)  # type: ignore[return-value]


def export_open_water(
    model_or_source: Any,
    path: str | Path,
    *,
    j_min: float = 0.0,
    j_max: float | None = None,
    j_step: float = 0.01,
    file_format: Literal["csv", "json"] | None = None,
    scaling: Literal["plain", "published"] = "plain",
) -> Path:
    """Write the open-water characteristics `J, K_T, K_Q, eta_0` of both branches of the double cover: ahead
    (beta = atan(J / 0.7 pi), n > 0 for a right-handed propeller) and astern (beta + pi, n < 0), columns
    `K_T_astern, K_Q_astern, eta_0_astern`.

    J runs from `j_min` to `j_max` (default: 1.1 times the ahead branch's zero-thrust J, rounded up to a step; 1.5
    if the model has none) in steps of `j_step`; J may be negative (crash ahead and crash back). The stated
    interpolation error is that of `read_open_water_table`'s interpolation in beta, within the tabulated J range.
    """
    path = Path(path)
    fmt = _format_of(path, file_format)
    model = resolve_target(model_or_source, scaling).model
    j_min = check_number("j_min", j_min, -100.0, 100.0)
    j_step = check_number("j_step", j_step, 0.0, 10.0, strict_low=True)
    if j_max is None:
        from ..open_water import open_water_facts

        j0 = open_water_facts(model).j_zero_thrust
        j_max = math.ceil(1.1 * j0 / j_step) * j_step if math.isfinite(j0) and j0 > j_min else 1.5
    j_max = check_number("j_max", j_max, -100.0, 100.0)
    if not j_max > j_min:
        raise ValueError(f"j_max must be > j_min, got j_min = {j_min:g}, j_max = {j_max:g}")
    count = math.floor((j_max - j_min) / j_step + 1e-9) + 1
    if count < 3 or count > 10**6:
        raise ValueError(f"j_step gives {count} rows from j_min to j_max; need 3 to 10^6")
    J = j_min + j_step * np.arange(count)
    k_t, k_q, eta, k_t_a, k_q_a, eta_a = open_water_table(model, J)
    beta = np.arctan(J / BLADE_SPEED_FACTOR)
    ranges = [(beta[0], beta[-1]), (beta[0] + np.pi, beta[-1] + np.pi)]
    scale = (np.pi / 8.0) * (J * J + BLADE_SPEED_FACTOR**2)
    both = np.concatenate([beta, beta + np.pi])
    error = interpolation_error(model, both, np.concatenate([k_t, k_t_a]) / np.tile(scale, 2),
                                np.concatenate([k_q, k_q_a]) / np.tile(scale, 2), ranges)  # fmt: skip
    meta = {
        "format": OPEN_WATER_FORMAT,
        "branches": "ahead: beta = atan(J / (0.7 pi)) (n > 0 right-handed); astern: beta + pi (n < 0)",
        "precision": precision(),
        "convention": CONVENTION,
        "model": describe_model(model),
        "interpolation_error": error,
    }
    columns = ("J", "K_T", "K_Q", "eta_0", "K_T_astern", "K_Q_astern", "eta_0_astern")
    values = np.stack([J, k_t, k_q, eta, k_t_a, k_q_a, eta_a], axis=1)
    if fmt == "json":
        doc = {**meta, **{c: [float(v) for v in values[:, i]] for i, c in enumerate(columns)}}
        return atomic_write_text(path, dumps_strict(doc))
    comments = [
        f"Open-water characteristics of the {model_summary(model)}, both branches of the double cover.",
        "Conventions: docs/conventions.md; read back with jaxprop.export.read_open_water_table.",
    ]
    return atomic_write_text(path, _csv_text(comments, _flat_meta(meta), columns, values))


def fourier_coefficients(model: CoefficientModel, order: int | None = None) -> tuple[np.ndarray, ...]:
    """`(a_t, b_t, a_q, b_q, exact)`: plain Fourier coefficients k = 0..order of the model's C_T, C_Q, and whether
    they are exact: O-, L-, H- and harmonic models, and scaled ones of those, when `order` reaches their highest
    harmonic (L and H have harmonics 0..3, a harmonic model of order K 0..K+1). Otherwise the least-squares
    projection onto harmonics 0..order: the FFT of `FOURIER_SAMPLES` samples (aliasing below rounding for smooth
    models). Default order: the model's own if it has one, else 30."""
    exact = _exact_fourier(model)
    if order is None:
        order = 30 if exact is None else exact[0].size - 1
    order = check_integer("order", order, 0, FOURIER_SAMPLES // 4)
    if exact is not None:
        size = exact[0].size
        coef = [np.pad(c, (0, max(0, order + 1 - size)))[: order + 1] for c in exact]
        return (*coef, np.bool_(order + 1 >= size))
    beta = 2 * np.pi * np.arange(FOURIER_SAMPLES) / FOURIER_SAMPLES
    out = []
    for c in evaluate(model, beta):
        f = np.fft.rfft(c) / FOURIER_SAMPLES
        a = 2 * f.real[: order + 1]
        b = -2 * f.imag[: order + 1]
        a[0] /= 2
        b[0] = 0.0
        out += [a, b]
    return out[0], out[1], out[2], out[3], np.bool_(False)


def _exact_fourier(model: CoefficientModel) -> list[np.ndarray] | None:
    if isinstance(model, FourierModel):
        return [np.asarray(c, dtype=float) for c in (model.a_t, model.b_t, model.a_q, model.b_q)]
    if isinstance(model, HarmonicModel):
        return [np.asarray(c, dtype=float) for c in model.fourier_coefficients()]
    if isinstance(model, LModel | HModel):
        # Exactly a Fourier series of harmonics 0..3 in beta (the L-model is the harmonic model of order 2).
        if isinstance(model, HModel):
            model = LModel(model.cl_max, 0.0, model.cd_max, 0.0, 0.0, model.pitch_angle)
        return [np.asarray(c, dtype=float) for c in HarmonicModel.from_lmodel(model).fourier_coefficients()]
    if isinstance(model, ScaledModel):
        inner = _exact_fourier(model.model)
        if inner is None:
            return None
        k_t, k_q = float(model.thrust_factor), float(model.torque_factor)
        return [k_t * inner[0], k_t * inner[1], k_q * inner[2], k_q * inner[3]]
    if isinstance(model, AsymmetricScaledModel):
        # k(beta) C(beta) with k = m + d cos(beta): one harmonic more, exactly (cos b cos kb and cos b sin kb are
        # half sums of the neighbouring harmonics).
        inner = _exact_fourier(model.model)
        if inner is None:
            return None
        out = []
        for (ahead, astern), (a, b) in (((model.thrust_ahead, model.thrust_astern), (inner[0], inner[1])),
                                        ((model.torque_ahead, model.torque_astern), (inner[2], inner[3]))):  # fmt: skip
            m, d = 0.5 * (float(ahead) + float(astern)), 0.5 * (float(ahead) - float(astern))
            out += list(_times_cos_blend(a, b, m, d))
        return out
    return None


def _times_cos_blend(a: np.ndarray, b: np.ndarray, m: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients of `(m + d cos beta) (sum a_k cos k beta + b_k sin k beta)` (b_0 ignored)."""
    size = a.size + 1
    ca, cb = np.zeros(size), np.zeros(size)
    ca[: a.size] += m * a
    cb[: b.size] += m * b
    cb[0] = 0.0
    for k in range(a.size):
        ca[k + 1] += 0.5 * d * a[k]
        cb[k + 1] += 0.5 * d * (b[k] if k else 0.0)
        if k == 0:
            ca[1] += 0.5 * d * a[0]  # cos(-b) = cos(b): the k - 1 = -1 term lands on harmonic 1
        else:
            ca[k - 1] += 0.5 * d * a[k]
            if k > 1:
                cb[k - 1] += 0.5 * d * b[k]  # sin(0) = 0: nothing lands on b_0
    return ca, cb


def fourier_max_error(model: CoefficientModel, coef: Sequence[np.ndarray]) -> dict[str, float]:
    """Max |series - model| of C_T and C_Q on `2 FOURIER_SAMPLES` angles offset by half a sample from the FFT grid."""
    n = 2 * FOURIER_SAMPLES
    beta = 2 * np.pi * (np.arange(n) + 0.5) / n
    series = FourierModel(*coef, evaluation="harmonic")
    got_t, got_q = evaluate(series, beta)
    ref_t, ref_q = evaluate(model, beta)
    return {"ct": float(np.max(np.abs(got_t - ref_t))), "cq": float(np.max(np.abs(got_q - ref_q)))}


#: Published scaling (docs/conventions.md): the Wageningen tables list 100 C_T* and -1000 C_Q*, A_0 not halved.
_PUBLISHED = {"A_T": 100.0, "B_T": 100.0, "A_Q": -1000.0, "B_Q": -1000.0}


def export_fourier(
    model_or_source: Any,
    path: str | Path,
    *,
    order: int | None = None,
    scaling: Literal["plain", "published"] = "plain",
    file_format: Literal["csv", "json"] | None = None,
    source_scaling: Literal["plain", "published"] = "plain",
) -> Path:
    """Write Fourier coefficients `k, A_T, B_T, A_Q, B_Q`, k = 0..order, of C_T(beta) = sum A_T[k] cos(k beta) +
    B_T[k] sin(k beta) and C_Q likewise (A_0 is the constant term, not halved).

    `scaling="plain"`: the coefficients of C_T, C_Q; `"published"`: those of the Wageningen tables, `100 C_T*` and
    `-1000 C_Q*`. Either reads back with `jaxprop.data.read_fourier_csv(path, scaling=...)` (CSV) or
    `read_fourier_table` (CSV or JSON; the scaling is taken from the file's metadata). Exact for O-, L-, H- and
    harmonic models (see `fourier_coefficients`); otherwise a least-squares projection whose max error is stated in
    the metadata (`max_error_ct`, `max_error_cq`, plain C_T and C_Q). `source_scaling` applies to Fourier CSV
    sources."""
    path = Path(path)
    fmt = _format_of(path, file_format)
    scaling = check_choice("scaling", scaling, ("plain", "published"))  # type: ignore[assignment]
    model = resolve_target(model_or_source, source_scaling).model
    a_t, b_t, a_q, b_q, exact = fourier_coefficients(model, order)
    error = fourier_max_error(model, (a_t, b_t, a_q, b_q))
    cols = {"A_T": a_t, "B_T": b_t, "A_Q": a_q, "B_Q": b_q}
    if scaling == "published":
        cols = {k: v * _PUBLISHED[k] for k, v in cols.items()}
    k = np.arange(a_t.size, dtype=float)
    method = "exact coefficients" if exact else f"least-squares projection (FFT of {FOURIER_SAMPLES} samples)"
    meta = {
        "format": FOURIER_FORMAT,
        "scaling": scaling,
        "harmonics": int(a_t.size - 1),
        "exact": bool(exact),
        "method": method,
        "max_error_ct": error["ct"],
        "max_error_cq": error["cq"],
        "error_measured_on": f"{2 * FOURIER_SAMPLES} angles offset from the FFT grid (plain C_T, C_Q)",
        "precision": precision(),
        "convention": CONVENTION,
        "model": describe_model(model),
    }
    if fmt == "json":
        doc = {**meta, "k": [int(x) for x in k], **{c: [float(x) for x in v] for c, v in cols.items()}}
        return atomic_write_text(path, dumps_strict(doc))
    what = "as published: the columns are 100 C_T* and -1000 C_Q*" if scaling == "published" else "plain C_T, C_Q"
    comments = [
        f"Fourier coefficients of the {model_summary(model)} ({what}).",
        f"Read with jaxprop.data.read_fourier_csv(path, scaling='{scaling}'); conventions: docs/conventions.md.",
    ]
    meta_text = _flat_meta(meta)
    meta_text["max_error_ct"], meta_text["max_error_cq"] = _number(error["ct"]), _number(error["cq"])
    values = np.stack([k, *cols.values()], axis=1)
    return atomic_write_text(path, _csv_text(comments, meta_text, ("k", "A_T", "B_T", "A_Q", "B_Q"), values))


# ---------------------------------------------------------------------------------------------------------------
# Reading
# ---------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ImportedTable:
    """A table read back into a model.

    - `model`: a `TabulatedModel` (beta and open-water tables) or a `FourierModel` (Fourier tables).
    - `beta`, `c_t`, `c_q`: the tabulated points in radians and plain coefficients (None for Fourier tables).
    - `coverage`: the beta intervals (radians, start and end) the table covers; outside them (open-water tables
      near n = 0) the model interpolates across a gap with no error bound.
    - `stated_error`: the file's stated interpolation (or projection) error, if it has one.
    - `metadata`: the file's metadata.
    """

    model: CoefficientModel
    beta: np.ndarray | None
    c_t: np.ndarray | None
    c_q: np.ndarray | None
    coverage: tuple[tuple[float, float], ...]
    stated_error: dict[str, Any] | None
    metadata: dict[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {
            "model": describe_model(self.model),
            "points": None if self.beta is None else int(self.beta.size),
            "coverage_deg": [[math.degrees(lo), math.degrees(hi)] for lo, hi in self.coverage],
            "stated_error": self.stated_error,
            "metadata": {k: v for k, v in self.metadata.items() if isinstance(v, str | int | float | dict | list)},
        }


def _read_csv_columns(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The numeric columns and the metadata of a CSV in the format of docs/data-formats.md ("User files")."""
    from ..data._files import _column, _read_table

    table = _read_table(path)
    meta: dict[str, Any] = dict(table.metadata)
    for key, value in list(meta.items()):
        if value.startswith(("{", "[")):
            try:
                meta[key] = json.loads(value)
            except json.JSONDecodeError:
                pass
    columns = {}
    for name in table.header:
        if name.startswith("eta_0"):
            continue  # derived (and possibly infinite where K_Q = 0); recomputed from K_T, K_Q when needed
        columns[name] = _column(table, name)
    return columns, meta


def _read_json_doc(path: Path) -> dict[str, Any]:
    doc = read_json(path, _MAX_JSON_BYTES, "a jaxprop table")
    if not isinstance(doc, dict):
        raise ValueError(f"{path}: a table must be a JSON object, got {type(doc).__name__}")
    return doc


def _json_column(path: Path, doc: dict[str, Any], key: str) -> np.ndarray:
    value = doc[key]
    if not isinstance(value, list) or not value:
        raise ValueError(f"{path}: field {key!r} must be a non-empty list of numbers")
    for i, x in enumerate(value):
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise ValueError(f"{path}: field '{key}[{i}]' must be a finite number, got {x!r}")
    return np.asarray(value, dtype=float)


def _pick(path: Path, available: dict[str, Any] | set[str], options: Sequence[str], what: str) -> str:
    for name in options:
        if name in available:
            return name
    raise ValueError(f"{path}: no {what} column (expected one of {', '.join(options)})")


def _sorted_samples(path: Path, beta: np.ndarray, c_t: np.ndarray, c_q: np.ndarray):
    wrapped = np.mod(beta, 2 * np.pi)
    order = np.argsort(wrapped)
    b = wrapped[order]
    gaps = np.diff(np.append(b, b[0] + 2 * np.pi))
    if np.any(gaps <= 1e-12):
        i = int(np.flatnonzero(gaps <= 1e-12)[0])
        raise ValueError(f"{path}: the angle {math.degrees(b[i]):.9g} deg appears twice (modulo 360 deg)")
    return b, c_t[order], c_q[order]


def read_beta_table(
    path: str | Path,
    *,
    interpolation: Literal["cubic", "linear"] = "cubic",
    angle_unit: Literal["deg", "rad"] | None = None,
) -> ImportedTable:
    """Read a beta table (CSV or JSON, by suffix) into a `TabulatedModel` (periodic, over the full circle).

    Angle column/key `beta_deg` (degrees) or `beta_rad` (radians), or `beta` with `angle_unit` ("deg" or "rad");
    coefficient columns `C_T`, `C_Q` (CSV) or keys `ct`, `cq` (JSON; `C_T`, `C_Q` accepted). Plain coefficients.
    Each angle once modulo 360 deg, at least 3 (cubic) or 2 (linear). The file's stated interpolation error (as
    written by `export_beta_table`) is returned in `stated_error`."""
    path = Path(path)
    interpolation = check_choice("interpolation", interpolation, _INTERPOLATIONS)  # type: ignore[assignment]
    if angle_unit is not None:
        check_choice("angle_unit", angle_unit, ("deg", "rad"))
    if path.suffix.lower() == ".json":
        doc = _read_json_doc(path)
        meta = {k: v for k, v in doc.items() if not isinstance(v, list)}
        available = set(doc)
        col = lambda key: _json_column(path, doc, key)  # noqa: E731
        names_t, names_q = ("ct", "C_T"), ("cq", "C_Q")
    elif path.suffix.lower() == ".csv":
        columns, meta = _read_csv_columns(path)
        available = set(columns)
        col = columns.__getitem__
        names_t, names_q = ("C_T", "ct"), ("C_Q", "cq")
    else:
        raise ValueError(f"{path}: a beta table must be a .csv or .json file")
    angle = _pick(path, available, ("beta_deg", "beta_rad", "beta"), "angle")
    if angle == "beta" and angle_unit is None:
        raise ValueError(f"{path}: column 'beta' has no unit; pass angle_unit='deg' or 'rad' (or name it beta_deg)")
    unit = "deg" if angle == "beta_deg" else "rad" if angle == "beta_rad" else angle_unit
    if angle_unit is not None and angle != "beta" and angle_unit != unit:
        raise ValueError(f"angle_unit={angle_unit!r} contradicts the column {angle!r} of {path}")
    beta = col(angle)
    c_t, c_q = col(_pick(path, available, names_t, "C_T")), col(_pick(path, available, names_q, "C_Q"))
    if not beta.size == c_t.size == c_q.size:
        raise ValueError(f"{path}: the angle, C_T and C_Q columns must have one length")
    if unit == "deg":
        beta = np.deg2rad(beta)
    b, t, q = _sorted_samples(path, beta, c_t, c_q)
    model = TabulatedModel(b, t, q, interpolation)
    error = meta.get("interpolation_error") if isinstance(meta.get("interpolation_error"), dict) else None
    return ImportedTable(model, b, t, q, ((0.0, 2 * np.pi),), error, meta)


def read_open_water_table(path: str | Path, *, interpolation: Literal["cubic", "linear"] = "cubic") -> ImportedTable:
    """Read an open-water table (CSV or JSON) into a `TabulatedModel`: columns `J, K_T, K_Q` (the ahead branch,
    beta = atan(J / 0.7 pi)) and optionally `K_T_astern, K_Q_astern` (beta + pi); `eta_0` columns are ignored.
    `C = K / ((pi/8)(J^2 + (0.7 pi)^2))`. The model interpolates in beta; `coverage` gives the tabulated beta
    ranges: between them (near n = 0, J -> +-inf) it bridges a gap the table does not describe."""
    path = Path(path)
    interpolation = check_choice("interpolation", interpolation, _INTERPOLATIONS)  # type: ignore[assignment]
    if path.suffix.lower() == ".json":
        doc = _read_json_doc(path)
        meta = {k: v for k, v in doc.items() if not isinstance(v, list)}
        available = {k for k, v in doc.items() if isinstance(v, list)} - {"eta_0", "eta_0_astern"}
        columns = {k: _json_column(path, doc, k) for k in available}
    elif path.suffix.lower() == ".csv":
        columns, meta = _read_csv_columns(path)
    else:
        raise ValueError(f"{path}: an open-water table must be a .csv or .json file")
    for name in ("J", "K_T", "K_Q"):
        if name not in columns:
            raise ValueError(f"{path}: missing column {name!r} (an open-water table has J, K_T, K_Q and optionally "
                             "K_T_astern, K_Q_astern)")  # fmt: skip
    astern = "K_T_astern" in columns or "K_Q_astern" in columns
    if astern and not ("K_T_astern" in columns and "K_Q_astern" in columns):
        raise ValueError(f"{path}: the astern branch needs both K_T_astern and K_Q_astern")
    J = columns["J"]
    if np.any(np.diff(np.sort(J)) == 0):
        raise ValueError(f"{path}: column 'J' repeats a value")
    scale = (np.pi / 8.0) * (J * J + BLADE_SPEED_FACTOR**2)
    beta = np.arctan(J / BLADE_SPEED_FACTOR)
    coverage = [(float(beta.min()), float(beta.max()))]
    b, t, q = beta, columns["K_T"] / scale, columns["K_Q"] / scale
    if astern:
        b = np.concatenate([b, beta + np.pi])
        t = np.concatenate([t, columns["K_T_astern"] / scale])
        q = np.concatenate([q, columns["K_Q_astern"] / scale])
        coverage.append((float(beta.min() + np.pi), float(beta.max() + np.pi)))
    b, t, q = _sorted_samples(path, b, t, q)
    error = meta.get("interpolation_error") if isinstance(meta.get("interpolation_error"), dict) else None
    return ImportedTable(TabulatedModel(b, t, q, interpolation), b, t, q, tuple(coverage), error, meta)


def read_fourier_table(path: str | Path, scaling: Literal["plain", "published"] | None = None) -> ImportedTable:
    """Read Fourier coefficients (CSV through `jaxprop.data.read_fourier_csv`, or the JSON of `export_fourier`)
    into a `FourierModel`. `scaling`: "plain" or "published"; default the file's `scaling` metadata, else plain.
    A `scaling` that contradicts the file's metadata is refused."""
    path = Path(path)
    if scaling is not None:
        check_choice("scaling", scaling, ("plain", "published"))
    if path.suffix.lower() == ".json":
        doc = _read_json_doc(path)
        meta = {k: v for k, v in doc.items() if not isinstance(v, list)}
    elif path.suffix.lower() == ".csv":
        from ..data import file_metadata

        meta = dict(file_metadata(path))
    else:
        raise ValueError(f"{path}: a Fourier table must be a .csv or .json file")
    stated = meta.get("scaling")
    if stated is not None and stated not in ("plain", "published"):
        raise ValueError(f"{path}: metadata 'scaling' must be plain or published, got {stated!r}")
    if scaling is not None and stated is not None and scaling != stated:
        raise ValueError(f"scaling={scaling!r} contradicts the metadata 'scaling: {stated}' of {path}")
    scaling = scaling or stated or "plain"
    if path.suffix.lower() == ".csv":
        from ..data import read_fourier_csv

        model = read_fourier_csv(path, scaling=scaling)
    else:
        cols = {}
        for key in ("k", "A_T", "B_T", "A_Q", "B_Q"):
            if key not in doc:
                raise ValueError(f"{path}: missing field {key!r}")
            cols[key] = _json_column(path, doc, key)
        k = cols["k"]
        if not np.array_equal(k, np.arange(k.size)):
            raise ValueError(f"{path}: field 'k' must list 0, 1, ..., K in order")
        if len({c.size for c in cols.values()}) != 1:
            raise ValueError(f"{path}: fields k, A_T, B_T, A_Q, B_Q must have one length")
        if scaling == "published":
            cols = {key: v / _PUBLISHED[key] if key != "k" else v for key, v in cols.items()}
        model = FourierModel(cols["A_T"], cols["B_T"], cols["A_Q"], cols["B_Q"])
    error = None
    if "max_error_ct" in meta:
        error = {"ct": _meta_float(meta["max_error_ct"]), "cq": _meta_float(meta.get("max_error_cq"))}
    return ImportedTable(model, None, None, None, ((0.0, 2 * np.pi),), error, meta)


def _meta_float(value: Any) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None
