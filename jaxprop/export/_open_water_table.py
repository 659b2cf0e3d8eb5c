"""Open-water tables: J, K_T, K_Q, eta_0 of both branches of the double cover (ahead and astern), written here and
read back into a beta-interpolating model by `jaxprop.data.read_open_water_table` (a
`jaxprop.models.TabulatedModel`; a SOURCE of every command).

File format and metadata: `_tables` (docs/export.md).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Literal

import numpy as np

from .._core import BLADE_SPEED_FACTOR, atomic_write_text, dumps_strict
from ..analysis import open_water_facts
from ..data import OPEN_WATER_FORMAT, coefficients_at
from ..models import CoefficientModel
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


def open_water_table(
    model: CoefficientModel, J: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """`(K_T, K_Q, eta_0)` of the ahead branch (beta = atan(J / 0.7 pi), n > 0 right-handed) and of the astern
    branch (beta + pi, n < 0) at advance ratios J (any sign), `K = C (pi/8) (J^2 + (0.7 pi)^2)`,
    `eta_0 = J K_T / (2 pi K_Q)` (inf where K_Q = 0)."""
    beta = np.arctan(J / BLADE_SPEED_FACTOR)
    scale = (np.pi / 8.0) * (J * J + BLADE_SPEED_FACTOR**2)

    def branch(b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c_t, c_q = coefficients_at(model, b)
        k_t, k_q = scale * c_t, scale * c_q
        with np.errstate(divide="ignore", invalid="ignore"):
            eta = np.where(J * k_t == 0, 0.0, J * k_t / (2 * np.pi * k_q))
        return k_t, k_q, eta

    return branch(beta) + branch(beta + np.pi)


def export_open_water(
    model_or_source: Any,
    path: str | Path,
    *,
    j_min: float = 0.0,
    j_max: float | None = None,
    j_step: float = 0.01,
    file_format: Literal["csv", "json"] | None = None,
) -> Path:
    """Write the open-water characteristics `J, K_T, K_Q, eta_0` of both branches of the double cover: ahead
    (beta = atan(J / 0.7 pi), n > 0 for a right-handed propeller) and astern (beta + pi, n < 0), columns
    `K_T_astern, K_Q_astern, eta_0_astern`.

    J runs from `j_min` to `j_max` (default: 1.1 times the ahead branch's zero-thrust J, rounded up to a step; 1.5
    if the model has none) in steps of `j_step`; J may be negative (crash ahead and crash back). The stated
    interpolation error is that of `jaxprop.data.read_open_water_table`'s interpolation in beta, within the
    tabulated J range. Either form reads back, and is a SOURCE of every command (a model), by its format tag.
    """
    path = Path(path)
    fmt = _format_of(path, file_format)
    target = resolve_target(model_or_source)
    model = target.model
    j_min = check_number("j_min", j_min, -100.0, 100.0)
    j_step = check_number("j_step", j_step, 0.0, 10.0, strict_low=True)
    if j_max is None:
        j0 = open_water_facts(model).j_zero_thrust
        j_max = math.ceil(1.1 * j0 / j_step) * j_step if math.isfinite(j0) and j0 > j_min else 1.5
    j_max = check_number("j_max", j_max, -100.0, 100.0)
    if not j_max > j_min:
        raise ValueError(f"j_max must be > j_min, got j_min = {j_min:g}, j_max = {j_max:g}")
    count = math.floor((j_max - j_min) / j_step + 1e-9) + 1
    if count < 3 or count > 10**6:
        raise ValueError(f"j_step gives {count} rows from j_min to j_max; need 3 to 10^6")
    J = j_min + j_step * np.arange(count)
    # To 12 significant digits of the grid's largest |J|: the rows read -0.41, not -0.41000000000000003 (the step's
    # rounding), and no two rows meet (the step is at least a millionth of the range).
    J = np.round(J, 12 - math.floor(math.log10(max(abs(j_min), abs(float(J[-1])), j_step))))
    k_t, k_q, eta, k_t_a, k_q_a, eta_a = open_water_table(model, J)
    check_finite_tree("K_T, K_Q", [k_t, k_q, k_t_a, k_q_a])
    beta = np.arctan(J / BLADE_SPEED_FACTOR)
    ranges = [(beta[0], beta[-1]), (beta[0] + np.pi, beta[-1] + np.pi)]
    scale = (np.pi / 8.0) * (J * J + BLADE_SPEED_FACTOR**2)
    both = np.concatenate([beta, beta + np.pi])
    error = interpolation_error(
        model,
        both,
        np.concatenate([k_t, k_t_a]) / np.tile(scale, 2),
        np.concatenate([k_q, k_q_a]) / np.tile(scale, 2),
        ranges,
    )
    meta = {
        "format": OPEN_WATER_FORMAT,
        **target.design(),
        "branches": "ahead: beta = atan(J / (0.7 pi)) (n > 0 right-handed); astern: beta + pi (n < 0)",
        "precision": precision(),
        "convention": CONVENTION,
        "model": describe_model(model),
        "interpolation_error": error,
    }
    check_finite_tree("metadata", meta)
    columns = ("J", "K_T", "K_Q", "eta_0", "K_T_astern", "K_Q_astern", "eta_0_astern")
    values = np.stack([J, k_t, k_q, eta, k_t_a, k_q_a, eta_a], axis=1)
    sd = table_sd(target, both)
    if sd is not None:  # K = C (pi/8)(J^2 + (0.7 pi)^2): the sigma scales as the value
        count = J.size
        sd_k = [sd[0][:count] * scale, sd[1][:count] * scale, sd[0][count:] * scale, sd[1][count:] * scale]
        columns = (*columns, "sd_K_T", "sd_K_Q", "sd_K_T_astern", "sd_K_Q_astern")
        values = np.concatenate([values, np.stack(sd_k, axis=1)], axis=1)
        meta["uncertainty"] = SD_NOTE
    if fmt == "json":
        doc = {**meta, **{c: [float(v) for v in values[:, i]] for i, c in enumerate(columns)}}
        return atomic_write_text(path, dumps_strict(doc))
    comments = [
        f"Open-water characteristics of the {model_summary(model)}, both branches of the double cover.",
        "Conventions: docs/conventions.md; read back with jaxprop.data.read_open_water_table.",
    ]
    return atomic_write_text(path, _csv_text(comments, _flat_meta(meta), columns, values))
