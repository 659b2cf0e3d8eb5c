"""Four-quadrant beta tables: C_T(beta) and C_Q(beta) over the full circle, written and read back.

File format and metadata: `_tables` (docs/export.md); the model read back: `jaxprop.models.TabulatedModel`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._core import atomic_write_text, dumps_strict
from ..models import TabulatedModel
from ._common import (
    CONVENTION,
    check_choice,
    check_finite_tree,
    check_number,
    describe_model,
    evaluate,
    model_summary,
    precision,
    resolve_target,
)
from ._table_error import interpolation_error
from ._tables import (
    ImportedTable,
    _csv_text,
    _flat_meta,
    _format_of,
    _interpolation,
    _json_column,
    _read_csv_columns,
    _read_json_doc,
    _report,
    _sorted_samples,
)

BETA_TABLE_FORMAT = "jaxprop-beta-table-1"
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
    and linear interpolants of the table (`read_beta_table`) from the model, `ERROR_SUBSAMPLES` points per interval.
    """
    path = Path(path)
    fmt = _format_of(path, file_format)
    model = resolve_target(model_or_source).model
    beta_deg = _beta_grid(step_deg) - (180.0 if fmt == "json" else 0.0)
    c_t, c_q = evaluate(model, np.deg2rad(beta_deg))
    check_finite_tree("C_T, C_Q", [c_t, c_q])
    error = interpolation_error(model, np.deg2rad(beta_deg), c_t, c_q, [(0.0, 2 * np.pi)])
    meta = {
        "format": BETA_TABLE_FORMAT,
        "step_deg": float(step_deg),
        "beta_range_deg": [-180.0, 180.0] if fmt == "json" else [0.0, 360.0 - float(step_deg)],
        "precision": precision(),
        "convention": CONVENTION,
        "model": describe_model(model),
        "interpolation_error": error,
    }
    check_finite_tree("metadata", meta)
    if fmt == "json":
        # +180 deg as a copy of the -180 deg row (one angle: the same values exactly).
        return atomic_write_text(
            path, dumps_strict({**meta, "beta_deg": [*beta_deg, 180.0], "ct": [*c_t, c_t[0]], "cq": [*c_q, c_q[0]]})
        )
    comments = [
        f"Four-quadrant coefficients of the {model_summary(model)}, every {float(step_deg):g} deg (plain C_T, C_Q).",
        "Conventions: docs/conventions.md; read back with jaxprop.export.read_beta_table.",
    ]
    text = _csv_text(comments, _flat_meta(meta), ("beta_deg", "C_T", "C_Q"), np.stack([beta_deg, c_t, c_q], axis=1))
    return atomic_write_text(path, text)


def _pick(path: Path, available: dict[str, Any] | set[str], options: Sequence[str], what: str) -> str:
    for name in options:
        if name in available:
            return name
    raise ValueError(f"{path}: no {what} column (expected one of {', '.join(options)})")


def read_beta_table(
    path: str | Path,
    *,
    interpolation: Literal["cubic", "linear"] | None = None,
    angle_unit: Literal["deg", "rad"] | None = None,
) -> ImportedTable:
    """Read a beta table (CSV or JSON, by suffix) into a `TabulatedModel` (periodic, over the full circle).

    Angle column/key `beta_deg` (degrees) or `beta_rad` (radians), or `beta` with `angle_unit` ("deg" or "rad");
    coefficient columns `C_T`, `C_Q` (CSV) or keys `ct`, `cq` (JSON; `C_T`, `C_Q` accepted). Plain coefficients.
    Any order and start (0..360 or -180..180 deg). Each angle once modulo 360 deg, except that a repeated angle
    (a peer's -180 and +180 deg rows) is accepted when both rows agree, and refused, naming both, when they do not;
    at least 3 angles (cubic) or 2 (linear).

    `interpolation`: `"linear"` or `"cubic"` (the periodic spline); default the file's metadata `interpolation`
    (CSV `# interpolation: cubic`, a JSON key), else linear, as table-driven simulators read tables. The result's
    `report` (a `TableReport`) states the method and its origin, the table's spacing and how far the cubic and
    linear readings differ; the file's stated interpolation error (as written by `export_beta_table`) is in
    `stated_error`."""
    path = Path(path)
    if interpolation is not None:
        check_choice("interpolation", interpolation, ("cubic", "linear"))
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
    b, t, q, repeated = _sorted_samples(path, beta, c_t, c_q, "deg" if unit == "deg" else "rad")
    method = _interpolation(path, interpolation, meta)
    if b.size < (3 if method[0] == "cubic" else 2):
        raise ValueError(
            f"{path}: {method[0]} interpolation needs at least {3 if method[0] == 'cubic' else 2} "
            f"distinct angles, the table has {b.size}"
        )
    model = TabulatedModel(b, t, q, method[0])
    error = meta.get("interpolation_error") if isinstance(meta.get("interpolation_error"), dict) else None
    coverage = ((0.0, 2 * np.pi),)
    return ImportedTable(model, b, t, q, coverage, error, meta, _report(b, t, q, coverage, method, repeated))
