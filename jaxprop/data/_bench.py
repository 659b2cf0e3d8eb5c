"""Motor/ESC bench data: a thruster driven through its ESC, command by command (`BenchData`), and the reader of
bench files (columns `supply_voltage, pwm_us, n, T, current`; docs/data-formats.md)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from .._core import PWM_NEUTRAL_US
from ._common import DataFileError
from ._files import _file_metadata, _require_columns, read_table, table_column
from ._registry import example_path

__all__ = ["BENCH_COLUMNS", "PWM_LIMITS_US", "T200_BENCH_FILE", "BenchData", "read_bench_csv"]


#: The bundled bench test (data/examples/, `jaxprop.data.example_path(T200_BENCH_FILE)`).
T200_BENCH_FILE = "thruster_t200_bench.csv"
#: Columns of a bench file: supply voltage (V), command (us), shaft speed (rev/s, signed), thrust (N), supply
#: current (A, >= 0).
BENCH_COLUMNS = ("supply_voltage", "pwm_us", "n", "T", "current")
#: Plausible pulse widths of a bench file, in us (hobby-servo signals span about 1000-2000 us).
PWM_LIMITS_US = (500.0, 2500.0)


# ---------------------------------------------------------------------------------------------------------------
# Bench data: a thruster driven through its ESC, command by command
# ---------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class BenchData:
    """A bench test of a thruster driven through its ESC, one row per (supply voltage, command): `supply_voltage`
    (V), `pwm_us` (us), `n` (rev/s, signed: < 0 for commands below 1500 us), `thrust` (N), `current` (the supply
    current in A, >= 0), and the file's `metadata` (`path`, `checksum`, `diameter`, `rho`, ...). Rows with n = 0
    are what the file says: for the bundled T200 test, speeds below 300 rev/min that the publisher set to zero."""

    supply_voltage: np.ndarray
    pwm_us: np.ndarray
    n: np.ndarray
    thrust: np.ndarray
    current: np.ndarray
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    @property
    def supply_voltages(self) -> tuple[float, ...]:
        """The distinct supply voltages of the test, ascending, in V."""
        return tuple(float(v) for v in np.unique(self.supply_voltage))

    def at(self, supply_voltage: float) -> BenchData:
        """The rows at one supply voltage (V), sorted by command. ValueError naming `supply_voltage` if there are
        none."""
        rows = np.flatnonzero(np.isclose(self.supply_voltage, supply_voltage, rtol=0.0, atol=1e-9))
        if rows.size == 0:
            listed = ", ".join(f"{v:g}" for v in self.supply_voltages)
            raise ValueError(f"supply_voltage {supply_voltage:g} V is not in the bench data (it has {listed} V)")
        rows = rows[np.argsort(self.pwm_us[rows])]
        return BenchData(
            self.supply_voltage[rows],
            self.pwm_us[rows],
            self.n[rows],
            self.thrust[rows],
            self.current[rows],
            dict(self.metadata),
        )


def read_bench_csv(path: str | Path | None = None) -> BenchData:
    """A bench file (columns `supply_voltage, pwm_us, n, T, current`; data/README.md), by default the bundled T200
    test (`T200_BENCH_FILE`). Strict like every reader of `jaxprop.data`: each value a finite ASCII number, and
    supply voltage > 0, pulse width within `PWM_LIMITS_US`, current >= 0, n of the sign of the command's side
    (n <= 0 below 1500 us, >= 0 above; 0 at 1500 us), each (supply voltage, pulse width) once. Errors are
    `jaxprop.data.DataFileError` (a ValueError) naming the file, the line and the column."""
    if path is None:
        path = example_path(T200_BENCH_FILE)
    table = read_table(path)
    _require_columns(table, BENCH_COLUMNS)
    meta = _file_metadata(table)
    cols = {c: table_column(table, c) for c in BENCH_COLUMNS}
    lines = [number for number, _ in table.rows]

    def refuse(mask: np.ndarray, column: str, what: str) -> None:
        bad = np.flatnonzero(mask)
        if bad.size:
            i = int(bad[0])
            raise DataFileError(table.path, f"{what}, got {cols[column][i]:g}", lines[i], column)

    refuse(cols["supply_voltage"] <= 0, "supply_voltage", "supply voltage must be > 0 V")
    low, high = PWM_LIMITS_US
    pwm = cols["pwm_us"]
    refuse((pwm < low) | (pwm > high), "pwm_us", f"pulse width must lie in {low:g}..{high:g} us")
    refuse(cols["current"] < 0, "current", "supply current must be >= 0 A (it is unsigned; n carries the direction)")
    side = np.sign(pwm - PWM_NEUTRAL_US)
    refuse(
        np.sign(cols["n"]) * side < 0,
        "n",
        "shaft speed must have the sign of the command's side of 1500 us (n < 0 below, > 0 above)",
    )
    refuse((side == 0) & (cols["n"] != 0), "n", "shaft speed at the neutral command 1500 us must be 0")
    seen: dict[tuple[float, float], int] = {}
    for v, p, number in zip(cols["supply_voltage"], pwm, lines, strict=True):
        if (v, p) in seen:
            raise DataFileError(
                table.path, f"{v:g} V, {p:g} us appears twice (first on line {seen[(v, p)]})", number, "pwm_us"
            )
        seen[(v, p)] = number
    return BenchData(cols["supply_voltage"], pwm, cols["n"], cols["T"], cols["current"], meta)
