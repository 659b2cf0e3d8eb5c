"""The bench data of `jaxprop.esc`: a thruster driven through its ESC, command by command (`BenchData`), and the
reader of bench CSV files (`read_bench_csv`, format in docs/data-formats.md)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

#: The bundled bench test (data/examples/, `jaxprop.io.example_path(T200_BENCH_FILE)`).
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
