"""Four-quadrant beta tables: C_T(beta) and C_Q(beta) over the full circle, written here and read back by
`jaxprop.data.read_beta_table` (a `jaxprop.models.TabulatedModel`; a SOURCE of every command).

File format and metadata: `_tables` (docs/export.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._core import atomic_write_text, dumps_strict
from ..data import BETA_TABLE_FORMAT, coefficients_at
from ._common import (
    CONVENTION,
    SD_NOTE,
    check_finite_tree,
    check_number,
    describe_model,
    model_summary,
    precision,
    resolve_target,
    table_sd,
)
from ._table_error import interpolation_error
from ._tables import _csv_text, _flat_meta, _format_of

#: The finest step in degrees: 36,000 rows (the stated error is then measured on 576,000 angles); a finer table
#: is no more exact than interpolating this one (linear error 2.2e-9 in C_T at 0.01 deg for the B4-70 P/D 1.4 fit).
MIN_STEP_DEG = 0.01


def _beta_grid(step_deg: float) -> np.ndarray:
    step = check_number("step_deg", step_deg, 0.0, 90.0, strict_low=True)
    if step < MIN_STEP_DEG:
        raise ValueError(
            f"step_deg must be >= {MIN_STEP_DEG:g} deg ({round(360 / MIN_STEP_DEG)} rows; bounds the "
            f"work and the file), got {step_deg!r}"
        )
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
) -> Path:
    """Write C_T(beta) and C_Q(beta) over the full circle: CSV at beta = 0, step, ..., 360 - step degrees (each
    angle once, a samples file); JSON at beta = -180, -180 + step, ..., +180 degrees, ascending with both endpoints
    (the two rows equal), as FrYDoM/acme's four-quadrant propeller reads it (a linear lookup over [-180, 180] deg).

    `model_or_source`: a `CoefficientModel`, `Propeller`, `Thruster` (its propeller's model) or any source of
    resolved `Source` (`jaxprop.resolve`). `step_deg` must divide 360.
    `file_format`: "csv" or "json", default from the suffix of `path`. CSV: `beta_deg,C_T,C_Q` with `# key: value`
    metadata (readable by `jaxprop.data.read_samples_csv` too); JSON: keys `beta_deg`, `ct`, `cq` plus `format`,
    `convention`, `model`, `interpolation_error`. The stated interpolation error is the max deviation of the cubic
    and linear interpolants of the table (`jaxprop.data.read_beta_table`) from the model, `ERROR_SUBSAMPLES` points
    per interval. Either form reads back, and is a SOURCE of every command, by its format tag. A source with
    bands (a prior fit's result file: `jaxprop.data.Source.uncertainty`) adds their +-1 sigma, `sd_C_T, sd_C_Q`
    (CSV) or `sd_ct, sd_cq` (JSON), which `read_beta_table` reads back.
    """
    path = Path(path)
    fmt = _format_of(path, file_format)
    target = resolve_target(model_or_source)
    model = target.model
    beta_deg = _beta_grid(step_deg) - (180.0 if fmt == "json" else 0.0)
    c_t, c_q = coefficients_at(model, np.deg2rad(beta_deg))
    check_finite_tree("C_T, C_Q", [c_t, c_q])
    error = interpolation_error(model, np.deg2rad(beta_deg), c_t, c_q, [(0.0, 2 * np.pi)])
    sd = table_sd(target, np.deg2rad(beta_deg))
    meta = {
        "format": BETA_TABLE_FORMAT,
        **target.design(),
        "step_deg": float(step_deg),
        "beta_range_deg": [-180.0, 180.0] if fmt == "json" else [0.0, 360.0 - float(step_deg)],
        "precision": precision(),
        "convention": CONVENTION,
        "model": describe_model(model),
        "interpolation_error": error,
        **({} if sd is None else {"uncertainty": SD_NOTE}),
    }
    check_finite_tree("metadata", meta)
    if fmt == "json":
        # +180 deg as a copy of the -180 deg row (one angle: the same values exactly).
        doc = {**meta, "beta_deg": [*beta_deg, 180.0], "ct": [*c_t, c_t[0]], "cq": [*c_q, c_q[0]]}
        if sd is not None:
            doc.update(sd_ct=[*sd[0], sd[0][0]], sd_cq=[*sd[1], sd[1][0]])
        return atomic_write_text(path, dumps_strict(doc))
    comments = [
        f"Four-quadrant coefficients of the {model_summary(model)}, every {float(step_deg):g} deg (plain C_T, C_Q).",
        "Conventions: docs/conventions.md; read back with jaxprop.data.read_beta_table.",
    ]
    columns, values = ("beta_deg", "C_T", "C_Q"), [beta_deg, c_t, c_q]
    if sd is not None:
        columns, values = (*columns, "sd_C_T", "sd_C_Q"), [*values, *sd]
    text = _csv_text(comments, _flat_meta(meta), columns, np.stack(values, axis=1))
    return atomic_write_text(path, text)
