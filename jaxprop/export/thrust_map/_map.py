"""The thrust map itself: its format, its thrust coordinate, the bilinear interpolation and `ThrustMap`, a map read
back (`jaxprop.export.thrust_map` docstring)."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
from jax.typing import ArrayLike

__all__ = [
    "DEFAULT_V_A_RANGE",
    "ERROR_SUBDIVISIONS",
    "THRUST_AXES",
    "THRUST_MAP_FORMAT",
    "ThrustMap",
    "bilinear",
    "thrust_coordinate",
]

THRUST_MAP_FORMAT = "jaxprop-thrust-map-1"
#: Parts per cell side of the sub-grid on which the stated interpolation error is measured (in the interpolation
#: coordinates): the cell centres, the edge midpoints and the points between. Not the centres alone: the error of
#: linear interpolation of sqrt (the map at the origin) is largest at 1/4 of the cell. Measured on 10^5 random points
#: of the default grids (docs/export.md): with 4 parts the max between the sampled points exceeded the stated max by
#: up to 10 %, with 8 it stayed below it.
ERROR_SUBDIVISIONS = 8
#: The thrust-axis spacings: nodes uniform in T, or in sign(T) sqrt|T| (the table then interpolated in the latter).
THRUST_AXES = ("linear", "sqrt")
#: Column names of the CSV (long format) and the JSON table keys, with their units.
_COLUMNS = {
    "thrust": "thrust_N",
    "v_a": "v_a_m_s",
    "shaft_speed": "shaft_speed_rev_s",
    "voltage": "voltage_V",
    "current": "current_A",
}
_UNITS = {"thrust": "N", "v_a": "m/s", "shaft_speed": "rev/s", "voltage": "V", "current": "A"}
_MAX_COUNT = 4001
_MAX_NODES = 10**6
#: The default advance-speed range in m/s (an ROV or AUV thruster's working range, astern included).
DEFAULT_V_A_RANGE = (-2.0, 2.0)


# ---------------------------------------------------------------------------------------------------------------
# Interpolation (NumPy; the same code states the error and reads the map back)
# ---------------------------------------------------------------------------------------------------------------


def thrust_coordinate(thrust: ArrayLike, thrust_axis: str) -> np.ndarray:
    """The interpolation coordinate of thrust `thrust` (N): T itself (`"linear"`) or `sign(T) sqrt|T|` in sqrt(N)
    (`"sqrt"`)."""
    t = np.asarray(thrust, dtype=float)
    return t if thrust_axis == "linear" else np.sign(t) * np.sqrt(np.abs(t))


def _from_coordinate(u: np.ndarray, thrust_axis: str) -> np.ndarray:
    return u if thrust_axis == "linear" else np.sign(u) * u * u


def bilinear(x_nodes: np.ndarray, y_nodes: np.ndarray, table: np.ndarray, x: ArrayLike, y: ArrayLike) -> np.ndarray:
    """Bilinear interpolation of `table[i, j]` (given at `(x_nodes[i], y_nodes[j])`, both strictly increasing) at
    `(x, y)` (broadcast). Points outside the grid are clamped to it (the table's edge values: saturation)."""
    x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
    x = np.clip(x, x_nodes[0], x_nodes[-1])
    y = np.clip(y, y_nodes[0], y_nodes[-1])
    i = np.clip(np.searchsorted(x_nodes, x, side="right") - 1, 0, x_nodes.size - 2)
    j = np.clip(np.searchsorted(y_nodes, y, side="right") - 1, 0, y_nodes.size - 2)
    t = (x - x_nodes[i]) / (x_nodes[i + 1] - x_nodes[i])
    s = (y - y_nodes[j]) / (y_nodes[j + 1] - y_nodes[j])
    row_i = (1 - s) * table[i, j] + s * table[i, j + 1]
    row_next = (1 - s) * table[i + 1, j] + s * table[i + 1, j + 1]
    return (1 - t) * row_i + t * row_next


@dataclasses.dataclass(frozen=True, eq=False)
class ThrustMap:
    """A thrust map (`export_thrust_map`), read back by `read_thrust_map`.

    - `thrust`: the thrust nodes in N, strictly increasing (shape `(N_T,)`).
    - `v_a`: the advance-speed nodes in m/s, strictly increasing (shape `(N_v,)`).
    - `thrust_axis`: `"linear"` (interpolated in T) or `"sqrt"` (nodes uniform in, and interpolated in,
      `sign(T) sqrt|T|`).
    - `tables`: `"shaft_speed"` (rev/s) and, for a thruster, `"voltage"` (V) and `"current"` (A): arrays of shape
      `(N_T, N_v)`, `tables[name][i, j]` at `(thrust[i], v_a[j])`.
    - `stated_error`: the file's `interpolation_error` (see the `jaxprop.export.thrust_map` docstring), or None.
    - `metadata`: the file's metadata (format, conventions, model, propeller, motor, ...).
    """

    thrust: np.ndarray
    v_a: np.ndarray
    thrust_axis: str
    tables: Mapping[str, np.ndarray]
    stated_error: dict[str, Any] | None
    metadata: dict[str, Any]

    def interpolate(self, name: str, thrust: ArrayLike, v_a: ArrayLike) -> np.ndarray:
        """The table `name` interpolated bilinearly (in the coordinates of `thrust_axis`) at demanded thrust
        `thrust` (N) and advance speed `v_a` (m/s), broadcast; outside the grid the inputs are clamped to it."""
        if name not in self.tables:
            raise ValueError(f"ThrustMap: no {name!r} table (this map has {', '.join(self.tables)})")
        x_nodes = thrust_coordinate(self.thrust, self.thrust_axis)
        x = thrust_coordinate(
            np.clip(np.asarray(thrust, dtype=float), self.thrust[0], self.thrust[-1]), self.thrust_axis
        )
        return bilinear(x_nodes, self.v_a, self.tables[name], x, v_a)

    def shaft_speed(self, thrust: ArrayLike, v_a: ArrayLike) -> np.ndarray:
        """The shaft speed n in rev/s (signed) for demanded thrust `thrust` (N) at advance speed `v_a` (m/s), by
        bilinear interpolation of the table (within the stated error inside the grid; clamped outside)."""
        return self.interpolate("shaft_speed", thrust, v_a)

    def voltage(self, thrust: ArrayLike, v_a: ArrayLike) -> np.ndarray:
        """The steady-state motor voltage in V (signed like n); thruster maps only."""
        return self.interpolate("voltage", thrust, v_a)

    def current(self, thrust: ArrayLike, v_a: ArrayLike) -> np.ndarray:
        """The steady-state armature current in A (signed like n); thruster maps only."""
        return self.interpolate("current", thrust, v_a)

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready summary: axes (ranges and counts), table names, the stated error and the metadata."""
        return {
            "thrust_axis": self.thrust_axis,
            "thrust_N": [float(self.thrust[0]), float(self.thrust[-1]), int(self.thrust.size)],
            "v_a_m_s": [float(self.v_a[0]), float(self.v_a[-1]), int(self.v_a.size)],
            "tables": list(self.tables),
            "stated_error": self.stated_error,
            "metadata": self.metadata,
        }
