"""The readers of the tables jaxprop writes (`jaxprop.export`), and of a peer's: four-quadrant beta tables and
open-water tables into a `TabulatedModel`, Fourier tables into a `FourierModel`. The one way to read each of these
file kinds: the SOURCE grammar (`resolve`) reads a table file through them, as the library does.

File formats and metadata: docs/export.md; the shared reading and the report: `_tables`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._core import BLADE_SPEED_FACTOR, read_json
from ..models import FourierModel, TabulatedModel
from ._common import BETA_TABLE_FORMAT, FOURIER_FORMAT, OPEN_WATER_FORMAT
from ._files import file_metadata, read_fourier_csv, read_table, stated_scaling
from ._tables import (
    _MAX_JSON_BYTES,
    ImportedTable,
    _choice,
    _interpolation,
    _json_column,
    _report,
    _sorted_samples,
    read_table_columns,
    read_table_json,
)

__all__ = ["read_beta_table", "read_fourier_table", "read_open_water_table"]

#: Published scaling (docs/conventions.md): the Wageningen tables list 100 C_T* and -1000 C_Q*, A_0 not halved.
_PUBLISHED = {"A_T": 100.0, "B_T": 100.0, "A_Q": -1000.0, "B_Q": -1000.0}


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
    (a peer's -180 and +180 deg rows) is accepted when both rows agree, and refused, naming both, when they do not
    (the rule of the samples reader too, `jaxprop.data.read_samples_csv`); at least 3 angles (cubic) or 2 (linear).

    `interpolation`: `"linear"` or `"cubic"` (the periodic spline); default the file's metadata `interpolation`
    (CSV `# interpolation: cubic`, a JSON key), else linear, as table-driven simulators read tables. The result's
    `report` (a `TableReport`) states the method and its origin, the table's spacing and how far the cubic and
    linear readings differ; the file's stated interpolation error (as written by `export_beta_table`) is in
    `stated_error`."""
    path = Path(path)
    _choice("interpolation", interpolation, ("cubic", "linear"))
    _choice("angle_unit", angle_unit, ("deg", "rad"))
    if path.suffix.lower() == ".json":
        doc = read_table_json(path)
        meta = {k: v for k, v in doc.items() if not isinstance(v, list)}
        available = set(doc)
        col = lambda key: _json_column(path, doc, key)  # noqa: E731
        names_t, names_q = ("ct", "C_T"), ("cq", "C_Q")
    elif path.suffix.lower() == ".csv":
        columns, meta = read_table_columns(path)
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
    written = col(angle)
    c_t, c_q = col(_pick(path, available, names_t, "C_T")), col(_pick(path, available, names_q, "C_Q"))
    if not written.size == c_t.size == c_q.size:
        raise ValueError(f"{path}: the angle, C_T and C_Q columns must have one length")
    beta = np.deg2rad(written) if unit == "deg" else written
    b, t, q, repeated, rows = _sorted_samples(path, beta, c_t, c_q, written, "deg" if unit == "deg" else "rad")
    sd_names = ("sd_ct", "sd_cq") if path.suffix.lower() == ".json" else ("sd_C_T", "sd_C_Q")
    sd = _sd_columns(path, available, col, sd_names, c_t.size)
    method = _interpolation(path, interpolation, meta)
    if b.size < (3 if method[0] == "cubic" else 2):
        raise ValueError(
            f"{path}: {method[0]} interpolation needs at least {3 if method[0] == 'cubic' else 2} "
            f"distinct angles, the table has {b.size}"
        )
    model = TabulatedModel(b, t, q, method[0])
    error = meta.get("interpolation_error") if isinstance(meta.get("interpolation_error"), dict) else None
    coverage = ((0.0, 2 * np.pi),)
    report = _report(b, t, q, coverage, method, repeated)
    sd_t, sd_q = (None, None) if sd is None else (sd[0][rows], sd[1][rows])
    return ImportedTable(model, b, t, q, coverage, error, meta, report, sd_t, sd_q)


def read_open_water_table(
    path: str | Path, *, interpolation: Literal["cubic", "linear"] | None = None
) -> ImportedTable:
    """Read an open-water table (CSV or JSON) into a `TabulatedModel`: columns `J, K_T, K_Q` (the ahead branch,
    beta = atan(J / 0.7 pi)) and optionally `K_T_astern, K_Q_astern` (beta + pi); `eta_0` columns are ignored.
    `C = K / ((pi/8)(J^2 + (0.7 pi)^2))`. The model interpolates in beta; `coverage` gives the tabulated beta
    ranges: between them (near n = 0, J -> +-inf) it bridges a gap the table does not describe.

    `interpolation`: as `read_beta_table` (default the file's metadata `interpolation`, else linear); the result's
    `report` states the method, the spacing in beta within the covered ranges and the cubic-linear difference."""
    path = Path(path)
    _choice("interpolation", interpolation, ("cubic", "linear"))
    if path.suffix.lower() == ".json":
        doc = read_table_json(path)
        meta = {k: v for k, v in doc.items() if not isinstance(v, list)}
        available = {k for k, v in doc.items() if isinstance(v, list)} - {"eta_0", "eta_0_astern"}
        columns = {k: _json_column(path, doc, k) for k in available}
    elif path.suffix.lower() == ".csv":
        columns, meta = read_table_columns(path)
    else:
        raise ValueError(f"{path}: an open-water table must be a .csv or .json file")
    for name in ("J", "K_T", "K_Q"):
        if name not in columns:
            raise ValueError(
                f"{path}: missing column {name!r} (an open-water table has J, K_T, K_Q and optionally "
                "K_T_astern, K_Q_astern)"
            )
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
    sd = _sd_columns(path, set(columns), columns.__getitem__, ("sd_K_T", "sd_K_Q"), J.size)
    if astern:
        b = np.concatenate([b, beta + np.pi])
        t = np.concatenate([t, columns["K_T_astern"] / scale])
        q = np.concatenate([q, columns["K_Q_astern"] / scale])
        coverage.append((float(beta.min() + np.pi), float(beta.max() + np.pi)))
        if sd is not None:
            sd_astern = _sd_columns(path, set(columns), columns.__getitem__, ("sd_K_T_astern", "sd_K_Q_astern"), J.size)
            if sd_astern is None:
                raise ValueError(
                    f"{path}: sd_K_T and sd_K_Q need sd_K_T_astern and sd_K_Q_astern beside the astern branch"
                )
            sd = (np.concatenate([sd[0], sd_astern[0]]), np.concatenate([sd[1], sd_astern[1]]))
    if sd is not None:
        both = np.tile(scale, 2) if astern else scale
        sd = (sd[0] / both, sd[1] / both)
    b, t, q, repeated, rows = _sorted_samples(path, b, t, q)
    method = _interpolation(path, interpolation, meta)
    error = meta.get("interpolation_error") if isinstance(meta.get("interpolation_error"), dict) else None
    report = _report(b, t, q, tuple(coverage), method, repeated)
    sd_t, sd_q = (None, None) if sd is None else (sd[0][rows], sd[1][rows])
    model = TabulatedModel(b, t, q, method[0])
    return ImportedTable(model, b, t, q, tuple(coverage), error, meta, report, sd_t, sd_q)


def read_fourier_table(path: str | Path, scaling: Literal["plain", "published"] | None = None) -> ImportedTable:
    """Read Fourier coefficients (CSV through `jaxprop.data.read_fourier_csv`, or the JSON of `export_fourier`)
    into a `FourierModel`. `scaling`: "plain" or "published"; default the file's `scaling` metadata, else plain.
    A `scaling` that contradicts the file's metadata is refused."""
    path = Path(path)
    _choice("scaling", scaling, ("plain", "published"))
    doc: dict[str, Any] = {}
    if path.suffix.lower() == ".json":
        doc = read_table_json(path)
        meta = {k: v for k, v in doc.items() if not isinstance(v, list)}
    elif path.suffix.lower() == ".csv":
        meta = dict(file_metadata(path))
    else:
        raise ValueError(f"{path}: a Fourier table must be a .csv or .json file")
    scaling = stated_scaling(path, meta, scaling)
    if path.suffix.lower() == ".csv":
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


def _sd_columns(path: Path, available, col, names: tuple[str, str], size: int):
    """The table's two +-1 sigma columns `names` (both or neither), finite, >= 0 and of the table's length; None
    where the table has none."""
    present = [n for n in names if n in available]
    if not present:
        return None
    if len(present) != 2:
        raise ValueError(f"{path}: the uncertainty needs both columns {names[0]} and {names[1]}, got {present[0]} only")
    out = []
    for name in names:
        values = np.asarray(col(name), dtype=float)
        if values.size != size:
            raise ValueError(f"{path}: column {name!r} must have the table's {size} rows, got {values.size}")
        if not np.all(np.isfinite(values)) or np.any(values < 0):
            raise ValueError(f"{path}: column {name!r} must hold finite standard deviations >= 0")
        out.append(values)
    return out[0], out[1]


def _meta_float(value: Any) -> float | None:
    try:
        return float(value)
    except (TypeError, ValueError):
        return None


#: The tables that read back into a coefficient model, by their format tag.
TABLE_FORMATS = (BETA_TABLE_FORMAT, OPEN_WATER_FORMAT, FOURIER_FORMAT)


def table_format(path: str | Path) -> str | None:
    """The format tag of a table file that reads back into a model (one of `TABLE_FORMATS`: a JSON's `format` key,
    a CSV's `# format:` line), or None for any other file. A JSON file that does not parse is none of them (its
    own reader, e.g. that of fit results, says what is wrong with it)."""
    path = Path(path)
    if path.suffix.lower() == ".json":
        try:
            doc = read_json(path, _MAX_JSON_BYTES, "a jaxprop file")
        except ValueError:
            return None
        tag = doc.get("format") if isinstance(doc, dict) else None
    else:
        tag = read_table(path).metadata.get("format")
    return tag if tag in TABLE_FORMATS else None
