"""Data drawn in their own terms (`DataView`): the measured points beside a model's curves, as plain arrays that a
figure draws without asking what kind the data are (`DataSet.in_own_terms`)."""

from __future__ import annotations

import dataclasses

import numpy as np

__all__ = ["DataPanel", "DataSeries", "DataView"]


@dataclasses.dataclass(frozen=True)
class DataSeries:
    """One curve of a panel: `x`, `y` (the panel's units), drawn as points if `measured`, else as a line; `color`
    pairs the data with the model's curve of the same quantity (a matplotlib colour name, or None for the cycle)."""

    label: str
    x: np.ndarray
    y: np.ndarray
    measured: bool
    color: str | None = None


@dataclasses.dataclass(frozen=True)
class DataPanel:
    """One axes: its labels, its series, and a lower limit of the y axis (None: automatic)."""

    xlabel: str
    ylabel: str
    series: tuple[DataSeries, ...]
    y_bottom: float | None = None


@dataclasses.dataclass(frozen=True)
class DataView:
    """Panels side by side, with a caption (`subtitle`: the conditions of the data, or "")."""

    panels: tuple[DataPanel, ...]
    subtitle: str = ""
