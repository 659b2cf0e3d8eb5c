"""Fourier tables: the coefficients k, A_T, B_T, A_Q, B_Q of C_T(beta) and C_Q(beta), exact where the model is a
finite Fourier series and a least-squares projection (with its stated error) otherwise, written here and read back
by `jaxprop.data.read_fourier_table` (a SOURCE of every command).

File format and metadata: `_tables` (docs/export.md); plain and published scaling: docs/conventions.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._core import atomic_write_text, dumps_strict
from ..data import FOURIER_FORMAT, MAX_HARMONIC, coefficients_at
from ..models import CoefficientModel, FourierModel
from ._common import (
    CONVENTION,
    check_choice,
    check_finite_tree,
    check_integer,
    describe_model,
    model_summary,
    precision,
    resolve_target,
)
from ._tables import _csv_text, _flat_meta, _format_of, _number

#: Samples of the grid on which a non-exact Fourier projection is computed (FFT) and of the grid, offset by half a
#: sample and twice as fine, on which its error is measured.
FOURIER_SAMPLES = 4096


def fourier_coefficients(
    model: CoefficientModel, order: int | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.bool_]:
    """`(a_t, b_t, a_q, b_q, exact)`: plain Fourier coefficients k = 0..order of the model's C_T, C_Q, and whether
    they are exact: O-, L-, H- and harmonic models, and scaled ones of those, when `order` reaches their highest
    harmonic (L and H have harmonics 0..3, a harmonic model of order K 0..K+1). Otherwise the least-squares
    projection onto harmonics 0..order: the FFT of `FOURIER_SAMPLES` samples (aliasing below rounding for smooth
    models). Default order: the model's own if it has one, else 30."""
    exact = model.fourier_series()
    if order is None:
        order = 30 if exact is None else exact[0].size - 1
    if isinstance(order, int) and not isinstance(order, bool) and order > MAX_HARMONIC:
        raise ValueError(
            f"order must be at most {MAX_HARMONIC} (jaxprop.data.MAX_HARMONIC: the readers refuse a "
            f"higher harmonic), got {order}"
        )
    order = check_integer("order", order, 0, min(FOURIER_SAMPLES // 4, MAX_HARMONIC))
    if exact is not None:
        size = exact[0].size
        a_t, b_t, a_q, b_q = (np.pad(c, (0, max(0, order + 1 - size)))[: order + 1] for c in exact)
        return a_t, b_t, a_q, b_q, np.bool_(order + 1 >= size)
    beta = 2 * np.pi * np.arange(FOURIER_SAMPLES) / FOURIER_SAMPLES
    out: list[np.ndarray] = []
    samples = coefficients_at(model, beta)
    check_finite_tree("C_T, C_Q", list(samples))
    for c in samples:
        f = np.fft.rfft(c) / FOURIER_SAMPLES
        a = 2 * f.real[: order + 1]
        b = -2 * f.imag[: order + 1]
        a[0] /= 2
        b[0] = 0.0
        out += [a, b]
    return out[0], out[1], out[2], out[3], np.bool_(False)


def fourier_max_error(model: CoefficientModel, coef: Sequence[np.ndarray]) -> dict[str, float]:
    """Max |series - model| of C_T and C_Q on `2 FOURIER_SAMPLES` angles offset by half a sample from the FFT grid."""
    n = 2 * FOURIER_SAMPLES
    beta = 2 * np.pi * (np.arange(n) + 0.5) / n
    series = FourierModel(*coef, evaluation="harmonic")
    got_t, got_q = coefficients_at(series, beta)
    ref_t, ref_q = coefficients_at(model, beta)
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
) -> Path:
    """Write Fourier coefficients `k, A_T, B_T, A_Q, B_Q`, k = 0..order, of C_T(beta) = sum A_T[k] cos(k beta) +
    B_T[k] sin(k beta) and C_Q likewise (A_0 is the constant term, not halved).

    `scaling="plain"`: the coefficients of C_T, C_Q; `"published"`: those of the Wageningen tables, `100 C_T*` and
    `-1000 C_Q*`. Either reads back with `jaxprop.data.read_fourier_csv(path, scaling=...)` (CSV) or
    `jaxprop.data.read_fourier_table` (CSV or JSON; the scaling is taken from the file's metadata). Exact for O-,
    L-, H- and harmonic models (see `fourier_coefficients`); otherwise a least-squares projection whose max error
    is stated in the metadata (`max_error_ct`, `max_error_cq`, plain C_T and C_Q)."""
    path = Path(path)
    fmt = _format_of(path, file_format)
    scaling = check_choice("scaling", scaling, ("plain", "published"))
    target = resolve_target(model_or_source)
    model = target.model
    a_t, b_t, a_q, b_q, exact = fourier_coefficients(model, order)
    error = fourier_max_error(model, (a_t, b_t, a_q, b_q))
    cols = {"A_T": a_t, "B_T": b_t, "A_Q": a_q, "B_Q": b_q}
    if scaling == "published":
        cols = {k: v * _PUBLISHED[k] for k, v in cols.items()}
    k = np.arange(a_t.size, dtype=float)
    method = "exact coefficients" if exact else f"least-squares projection (FFT of {FOURIER_SAMPLES} samples)"
    meta = {
        "format": FOURIER_FORMAT,
        **target.design(),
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
    check_finite_tree("metadata", meta)
    check_finite_tree("coefficients", list(cols.values()))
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
