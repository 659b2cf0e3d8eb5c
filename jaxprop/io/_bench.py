"""The reader of motor/ESC bench files (columns `supply_voltage, pwm_us, n, T, current`; docs/data-formats.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..sim import BENCH_COLUMNS, PWM_LIMITS_US, PWM_NEUTRAL_US, T200_BENCH_FILE, BenchData
from ._common import DataFileError
from ._files import _file_metadata, _require_columns, read_table, table_column
from ._registry import example_path

__all__ = ["read_bench_csv"]


def read_bench_csv(path: str | Path | None = None) -> BenchData:
    """A bench file (columns `supply_voltage, pwm_us, n, T, current`; data/README.md), by default the bundled T200
    test (`T200_BENCH_FILE`). Strict like every reader of `jaxprop.data`: each value a finite ASCII number, and
    supply voltage > 0, pulse width within `PWM_LIMITS_US`, current >= 0, n of the sign of the command's side
    (n <= 0 below 1500 us, >= 0 above; 0 at 1500 us), each (supply voltage, pulse width) once. Errors are
    `jaxprop.io.DataFileError` (a ValueError) naming the file, the line and the column."""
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
