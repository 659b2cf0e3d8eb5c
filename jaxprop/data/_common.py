"""Constants and errors shared by the data modules."""

from __future__ import annotations

from pathlib import Path

import numpy as np

FOURIER_COLUMNS = ("k", "A_T", "B_T", "A_Q", "B_Q")

#: Largest data file read, in bytes (64 MiB: a Fourier file of k = 0..200 is about 15 kB, a dense table a few MB).
MAX_FILE_BYTES = 64 * 2**20
#: Largest harmonic number k of a Fourier file (the bundled series end at k = 30).
MAX_HARMONIC = 200
#: Plausible ranges (inclusive) of the metadata values that are checked where present: key -> (low, high, unit).
#: `blades` must also be a whole number.
METADATA_LIMITS: dict[str, tuple[float, float, str]] = {
    "pitch_ratio": (0.1, 3.0, "P/D"),
    "area_ratio": (0.1, 2.0, "A_E/A_0"),
    "blades": (1, 12, "blades"),
    "diameter": (0.005, 20.0, "m"),
    "rho": (500.0, 2000.0, "kg/m^3"),
}


class DataDefectWarning(UserWarning):
    """A bundled or user data set has a known or detected defect (the values are kept as published)."""


class DataFileError(ValueError):
    """A data file cannot be used. The message names the file and, where it applies, the line and the column."""

    def __init__(self, path: str | Path, message: str, line: int | None = None, column: str | None = None):
        where = str(path)
        if line is not None:
            where += f", line {line}"
        if column is not None:
            where += f", column {column!r}"
        super().__init__(f"{where}: {message}")
        self.path = str(path)
        self.line = line
        self.column = column


#: Tolerances of `validate`, with the numbers they were set against (docs/provenance.md, "Cross-check against the
#: B-series polynomial").
OUTLIER_MIN_HARMONIC = 10
OUTLIER_RATIO = 10.0  # B4-100's B_T[29]: 15x the harmonics around it; every other bundled set: at most 6.8x


def _harmonic_ratio(columns: dict[str, np.ndarray], label: str, k: int) -> tuple[float, float]:
    """`(|c[k]| / typical, typical)` for the coefficient `label` (`A_T`, `B_T`, `A_Q`, `B_Q`) at harmonic k.

    The typical size is the median of |A| and |B| of the same quantity (thrust or torque) at the harmonics within
    +-5 of k (from k = 6 up, k itself excluded), so that one strong neighbour cannot hide or fake an outlier.
    NaN ratio where the typical size is 0 or there are no such harmonics.
    """
    quantity = label[-1]
    a, b = np.abs(columns[f"A_{quantity}"]), np.abs(columns[f"B_{quantity}"])
    window = [j for j in range(k - 5, k + 6) if 6 <= j < a.size and j != k]
    if not window:
        return float("nan"), float("nan")
    typical = float(np.median(np.concatenate([a[window], b[window]])))
    value = float(abs(columns[label][k]))
    return (value / typical if typical > 0 else float("nan")), typical


def _outlier_text(label: str, value: float, ratio: float, typical: float) -> str:
    """The one wording of an outlying harmonic (validate's finding, load's warning, data show)."""
    return (
        f"|{label}| = {value:.4g} is {ratio:.1f} times the typical size of the harmonics around it "
        f"({typical:.2g}); limit {OUTLIER_RATIO:g}x"
    )


#: The format tags of the tables jaxprop writes (`jaxprop.export`) and reads back as models (`read_beta_table`,
#: `read_open_water_table`, `read_fourier_table`); a SOURCE file with one of them is read as that table.
BETA_TABLE_FORMAT = "jaxprop-beta-table-1"
OPEN_WATER_FORMAT = "jaxprop-open-water-1"
FOURIER_FORMAT = "jaxprop-fourier-1"

#: Two rows of one angle (modulo 360 deg, e.g. -180 and +180 deg) agree when their coefficients are equal to this
#: relative tolerance (and 1e-12 absolute): the repeated row is then dropped.
SAME_ROW_RTOL = 1e-9
#: Two angles (radians, modulo 2 pi) closer than this are one angle.
SAME_ANGLE_RAD = 1e-12


def distinct_angles(
    path: str | Path,
    beta: np.ndarray,
    c_t: np.ndarray,
    c_q: np.ndarray,
    written: np.ndarray | None = None,
    unit: str = "rad",
    lines: list[int] | None = None,
    column: str | None = None,
) -> tuple[np.ndarray, tuple[tuple[float, float], ...]]:
    """The one rule for an angle given twice, for every reader of four-quadrant rows (samples, beta and open-water
    tables): `(rows, repeated)`, the indices of the rows kept, sorted by `beta` (radians) modulo 2 pi, and the
    `(kept, dropped)` angles of the rows dropped. `written`: the angles as the file gives them, in `unit` (default
    `beta`, radians), for `repeated` and the messages.

    A row whose angle repeats another's modulo 360 deg (a peer's -180 and +180 deg rows, or 0 and 360 deg) is
    dropped when both rows agree (`SAME_ROW_RTOL`, 1e-12 absolute), the earlier in the file kept; rows that disagree are
    refused with a `DataFileError` naming both angles and both values (and both `lines` of the file, and its
    `column`, where given)."""
    shown = beta if written is None else written
    wrapped = np.mod(beta, 2 * np.pi)
    order = np.argsort(wrapped, kind="stable")
    keep = np.ones(order.size, dtype=bool)
    repeated: list[tuple[float, float]] = []

    def merge(a: int, b: int) -> int:
        """Sorted rows a and b give one angle: drop the later in the file; returns the sorted row kept."""
        if order[b] < order[a]:
            a, b = b, a
        i, j = order[a], order[b]
        if all(np.isclose(x[i], x[j], rtol=SAME_ROW_RTOL, atol=1e-12) for x in (c_t, c_q)):
            keep[b] = False
            repeated.append((float(shown[i]), float(shown[j])))
            return a
        angle = f"{np.rad2deg(wrapped[i]):.9g} deg" + ("" if unit == "deg" else f" ({wrapped[i]:.9g} rad)")
        where = "" if lines is None else f" (lines {lines[i]} and {lines[j]})"
        values = f"C_T {float(c_t[i])!r} and {float(c_t[j])!r}, C_Q {float(c_q[i])!r} and {float(c_q[j])!r}"
        raise DataFileError(
            path,
            f"the angle {angle} appears twice (modulo 360 deg), as {shown[i]:.9g} and {shown[j]:.9g} {unit}"
            f"{where}, with different coefficients: {values}; give each angle once, or the same row twice",
            None if lines is None else lines[j],
            column,
        )

    last = 0
    for b in range(1, order.size):
        if wrapped[order[b]] - wrapped[order[last]] <= SAME_ANGLE_RAD:
            last = merge(last, b)
        else:
            last = b
    first = int(np.argmax(keep))
    if last != first and wrapped[order[first]] + 2 * np.pi - wrapped[order[last]] <= SAME_ANGLE_RAD:
        merge(first, last)  # e.g. 0 and 359.9999999999999 deg
    return order[keep], tuple(repeated)
