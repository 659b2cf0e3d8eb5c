"""An electronic speed controller (ESC): the map from a thruster command to the motor voltage, with the dead band
around neutral and the saturation at the supply voltage of real ESC-driven thrusters, smooth (C-infinity).

Conventions (docs/conventions.md): the motor voltage V in V is signed like the shaft speed n (V > 0 drives a
right-handed propeller ahead). The command is either the normalised `u` in [-1, 1] (0 neutral, +1 full forward, -1
full reverse) or the hobby-servo pulse width in microseconds, related by the linear map

    u = (pwm_us - 1500) / 400:       1100 us full reverse, 1500 us neutral, 1900 us full forward.

The construction (`ESC.command_to_voltage`), with softplus `sp(x) = log(1 + e^x)` (C-infinity, sp' = sigmoid):

* Dead zone, per side: `z_f(u) = s [sp((u - d) / s) - sp(-d / s)]` and `z_r(u) = s [sp((-u - d) / s) - sp(-d / s)]`,
  `x(u) = V_s (g_f z_f(u) - g_r z_r(u))`. d is the dead-band half-width, s the width of its rounded corners (both
  in units of u), g_f and g_r the forward and reverse gains. `x(0) = 0` exactly for any gains; `x'(u) = V_s (g_f
  sigmoid((u - d)/s) + g_r sigmoid((-u - d)/s)) > 0`, so x is strictly increasing; inside the band its slope is
  about `2 sigmoid(-d/s)` of the slope outside, and beyond the band `x = +-g V_s (|u| - d)` to within
  `g V_s s (e^(-d/s) + e^(-(|u| - d)/s))`. With `g_f = g_r` x is odd, and with d = 0 too it is exactly linear,
  `x = g V_s u` (`sp(y) - sp(-y) = y`).
* Saturation: `V = c(x) = L - w sp((L - x)/w) + w sp((-x - L)/w)` for x >= 0 and `-c(-x)` for x < 0 (the same
  function, written without cancellation at large |x|), L = V_s the supply voltage, w its corner width in V.
  `c(0) = 0`, c is odd, `c'(x) = sigmoid((L - x)/w) - sigmoid((-x - L)/w) > 0`, and |c(x)| < L for every x: the
  ESC never exceeds its supply. At the corner `c(L) = L - w log 2`.

Both stages are compositions of softplus, so V(u) is C-infinity (real analytic) with bounded derivatives of every
order: `0 < V' <= max(g) V_s` and `|V''| <= max(g) V_s / (4 s) + (max(g) V_s)^2 / (2 w)`. Gradients and Hessians
are finite everywhere, in float32 and float64, under jit and vmap.

The defaults and the fit (`fit_esc`) come from the Blue Robotics T200 bench test bundled as
data/examples/thruster_t200_bench.csv (data/README.md).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
from jax.typing import ArrayLike

from ._checks import check_finite, check_nonnegative, check_positive, concrete_value
from .data._common import DataFileError
from .data._files import _column, _file_metadata, _read_table, _require_columns
from .thruster import T200_KV_RPM_PER_V, T200_RESISTANCE, DCMotor, Thruster

__all__ = [
    "BENCH_COLUMNS",
    "DEFAULT_SATURATION_SMOOTHING",
    "DEFAULT_SMOOTHING_US",
    "ESC",
    "PWM_HALF_RANGE_US",
    "PWM_NEUTRAL_US",
    "T200_BENCH_FILE",
    "BenchData",
    "ESCFit",
    "command_to_pwm",
    "effective_voltage",
    "fit_esc",
    "pwm_to_command",
    "read_bench_csv",
]

Array = jnp.ndarray

#: The neutral pulse width (zero command) and the pulse-width change from neutral to full command, in us.
PWM_NEUTRAL_US = 1500.0
PWM_HALF_RANGE_US = 400.0
#: Width of the dead band's rounded corners in us: one step of the bundled bench test (4 us), the finest feature the
#: data can show.
DEFAULT_SMOOTHING_US = 4.0
#: Width of the saturation's rounded corner as a fraction of the supply voltage. The bench data end at full command,
#: where the T200's ESC just reaches the supply voltage, so they do not determine it. 0.25 % costs `w log 2`, 0.17 %
#: of the supply voltage, at the corner (the fitted T200 then gives 15.96 V at full command against 15.98 V measured
#: at 16 V; 1 % would give 15.88 V).
DEFAULT_SATURATION_SMOOTHING = 0.0025
#: The bundled bench test (data/examples/, `jaxprop.data.example_path(T200_BENCH_FILE)`).
T200_BENCH_FILE = "thruster_t200_bench.csv"
#: Columns of a bench file: supply voltage (V), command (us), shaft speed (rev/s, signed), thrust (N), supply
#: current (A, >= 0).
BENCH_COLUMNS = ("supply_voltage", "pwm_us", "n", "T", "current")
#: Plausible pulse widths of a bench file, in us (hobby-servo signals span about 1000-2000 us).
PWM_LIMITS_US = (500.0, 2500.0)


def pwm_to_command(pwm_us: ArrayLike) -> Array:
    """The normalised command `u = (pwm_us - 1500) / 400` of a pulse width in us (1100 -> -1, 1900 -> +1)."""
    return (jnp.asarray(pwm_us) - PWM_NEUTRAL_US) / PWM_HALF_RANGE_US


def command_to_pwm(command: ArrayLike) -> Array:
    """The pulse width in us `1500 + 400 u` of a normalised command u (the inverse of `pwm_to_command`)."""
    return PWM_NEUTRAL_US + PWM_HALF_RANGE_US * jnp.asarray(command)


def _softplus(x: Array) -> Array:
    return jax.nn.softplus(x)


def _saturate(x: Array, limit: Array, width: Array) -> Array:
    """The smooth clip c(x) of the module docstring: odd, strictly increasing, |c| < limit."""

    def upper(y):
        # Two forms of the same function (sp(a) = a + sp(-a)): the first is exactly 0 at y = 0, the second free of
        # cancellation for y beyond the corner. Every branch here is the same analytic function, so the derivatives
        # of the branch taken are the true ones.
        far = width * _softplus((-y - limit) / width)
        near = y - width * _softplus((y - limit) / width) + far
        return jnp.where(y <= limit, near, limit - width * _softplus((limit - y) / width) + far)

    return jnp.where(x >= 0, upper(x), -upper(-x))


def _voltage(params: tuple[Array, ...], u: Array) -> Array:
    """V(u) for params `(supply, deadband, forward_gain, reverse_gain, smoothing, saturation_width)`."""
    supply, d, g_f, g_r, s, w = params
    offset = _softplus(-d / s)
    forward = s * (_softplus((u - d) / s) - offset)
    reverse = s * (_softplus((-u - d) / s) - offset)
    return _saturate(supply * (g_f * forward - g_r * reverse), supply, w)


def _bisection_steps(dtype) -> int:
    # Halving [-1, 1] until the bracket is below the spacing of floats near 1: 2^-(mantissa bits + 2).
    return int(jnp.finfo(dtype).nmant) + 3


@jax.custom_jvp
def _inverse(params: tuple[Array, ...], v: Array) -> Array:
    """The command u in [-1, 1] with V(u) = v, by bisection (V is strictly increasing); +-1 beyond V(+-1)."""
    shape = jnp.broadcast_shapes(jnp.shape(v), *(jnp.shape(p) for p in params))
    dtype = jnp.result_type(v, *params)
    one = jnp.ones(shape, dtype)
    v = jnp.broadcast_to(v, shape).astype(dtype)

    def step(_, bracket):
        lo, hi = bracket
        mid = 0.5 * (lo + hi)
        above = _voltage(params, mid) >= v
        return jnp.where(above, lo, mid), jnp.where(above, mid, hi)

    lo, hi = jax.lax.fori_loop(0, _bisection_steps(dtype), step, (-one, one))
    u = 0.5 * (lo + hi)
    u = jnp.where(v >= _voltage(params, one), one, u)
    return jnp.where(v <= _voltage(params, -one), -one, u)


@_inverse.defjvp
def _inverse_jvp(primals, tangents):
    # The implicit function theorem on V(p, u) = v: du = (dv - dV/dp dp) / V'(u), 0 where the command is clamped at
    # +-1. Written with _inverse itself, so that derivatives of every order follow.
    params, v = primals
    dparams, dv = tangents
    u = _inverse(params, v)
    _, dv_dp = jax.jvp(lambda p: _voltage(p, u), (params,), (dparams,))
    _, slope = jax.jvp(lambda x: _voltage(params, x), (u,), (jnp.ones_like(u),))
    inside = (u > -1.0) & (u < 1.0)
    safe = jnp.where(inside, slope, 1.0)
    return u, jnp.where(inside, (dv - dv_dp) / safe, jnp.zeros_like(u))


# Compiled once per shape and dtype: called eagerly, the bisection loop would otherwise be traced again every time.
_voltage_jit = jax.jit(_voltage)
_inverse_jit = jax.jit(_inverse)


class ESC(eqx.Module):
    """A smooth model of an electronic speed controller: command u (or a pulse width in us) to motor voltage V.

    The construction, its smoothness (C-infinity) and its bounds are in the module docstring.

    **Arguments:**

    - `supply_voltage`: V_s in V, > 0: the saturation limit, |V| < V_s.
    - `deadband`: d, the dead-band half-width in units of u, 0 <= d < 1 (the T200's ESC: about 0.055, i.e. 22 us;
      `ESC.from_pwm` takes microseconds).
    - `forward_gain`, `reverse_gain`: g_f, g_r > 0, dimensionless: beyond the dead band (and below saturation)
      `dV/du = g V_s`. Default `1 / (1 - d)`: the linear branch reaches V_s at u = +-1 (the ideal ESC).
    - `smoothing`: s in units of u, > 0, the width of the dead band's rounded corners (default 4 us = 0.01).
    - `saturation_smoothing`: w / V_s, > 0, the width of the saturation's corner as a fraction of V_s (default
      0.0025).
    """

    supply_voltage: Array
    deadband: Array
    forward_gain: Array
    reverse_gain: Array
    smoothing: Array
    saturation_smoothing: Array

    def __init__(
        self,
        supply_voltage: ArrayLike = 16.0,
        deadband: ArrayLike = 0.0,
        forward_gain: ArrayLike | None = None,
        reverse_gain: ArrayLike | None = None,
        smoothing: ArrayLike = DEFAULT_SMOOTHING_US / PWM_HALF_RANGE_US,
        saturation_smoothing: ArrayLike = DEFAULT_SATURATION_SMOOTHING,
    ):
        check_positive("ESC: supply_voltage", supply_voltage)
        check_nonnegative("ESC: deadband", deadband)
        value = concrete_value(deadband)
        if value is not None and not np.all(value < 1):
            raise ValueError(f"ESC: deadband must be < 1 (units of the command u; 1 is 400 us), got {value}")
        ideal = 1.0 / (1.0 - jnp.asarray(deadband, dtype=float))
        forward_gain = ideal if forward_gain is None else forward_gain
        reverse_gain = ideal if reverse_gain is None else reverse_gain
        check_positive("ESC: forward_gain", forward_gain)
        check_positive("ESC: reverse_gain", reverse_gain)
        check_positive("ESC: smoothing", smoothing)
        check_positive("ESC: saturation_smoothing", saturation_smoothing)
        self.supply_voltage = jnp.asarray(supply_voltage, dtype=float)
        self.deadband = jnp.asarray(deadband, dtype=float)
        self.forward_gain = jnp.asarray(forward_gain, dtype=float)
        self.reverse_gain = jnp.asarray(reverse_gain, dtype=float)
        self.smoothing = jnp.asarray(smoothing, dtype=float)
        self.saturation_smoothing = jnp.asarray(saturation_smoothing, dtype=float)

    @classmethod
    def from_pwm(
        cls,
        supply_voltage: float = 16.0,
        deadband_us: float = 0.0,
        forward_gain: float | None = None,
        reverse_gain: float | None = None,
        smoothing_us: float = DEFAULT_SMOOTHING_US,
        saturation_smoothing: float = DEFAULT_SATURATION_SMOOTHING,
    ) -> ESC:
        """An ESC with its dead-band half-width and corner width in microseconds of pulse width (400 us = 1 in
        u): e.g. `ESC.from_pwm(16.0, deadband_us=25.0)`."""
        check_nonnegative("ESC.from_pwm: deadband_us", deadband_us)
        check_positive("ESC.from_pwm: smoothing_us", smoothing_us)
        return cls(
            supply_voltage,
            deadband_us / PWM_HALF_RANGE_US,
            forward_gain,
            reverse_gain,
            smoothing_us / PWM_HALF_RANGE_US,
            saturation_smoothing,
        )

    @property
    def deadband_us(self) -> Array:
        """The dead-band half-width in us of pulse width."""
        return self.deadband * PWM_HALF_RANGE_US

    def _params(self) -> tuple[Array, ...]:
        return (
            self.supply_voltage,
            self.deadband,
            self.forward_gain,
            self.reverse_gain,
            self.smoothing,
            self.saturation_smoothing * self.supply_voltage,
        )

    def command_to_voltage(self, command: ArrayLike) -> Array:
        """The motor voltage V in V (signed, |V| < supply_voltage) at the normalised command u (any finite value;
        beyond +-1, the pulse widths outside 1100-1900 us, V continues into the smooth saturation).
        Elementwise; C-infinity in u and in the parameters."""
        check_finite("ESC.command_to_voltage: command", command)
        return _voltage_jit(self._params(), jnp.asarray(command))

    __call__ = command_to_voltage

    def pwm_to_voltage(self, pwm_us: ArrayLike) -> Array:
        """The motor voltage in V at a pulse width in us (`command_to_voltage(pwm_to_command(pwm_us))`)."""
        check_finite("ESC.pwm_to_voltage: pwm_us", pwm_us)
        return _voltage_jit(self._params(), pwm_to_command(pwm_us))

    def voltage_to_command(self, voltage: ArrayLike) -> Array:
        """The command u in [-1, 1] that gives the motor voltage `voltage` (V): the exact inverse of
        `command_to_voltage` on the open interval (V(-1), V(1)), and -1 or +1 beyond it (the command saturates at
        full reverse or forward; the voltage of a full command is below the supply voltage).

        Since V(u) is strictly increasing the inverse is single-valued and C-infinity on that interval (derivative
        `1 / V'(u)`, by the implicit function theorem; derivatives of every order and with respect to the ESC's
        parameters are exact). It is meant for the monotone part outside the dead band: inside the band V' is about
        `2 sigmoid(-d/s)` of its value outside (0.9 % for the fitted T200), so a voltage of a few tens of mV there
        maps to a command anywhere in the band. Found by bisection on [-1, 1] to the float spacing of the dtype.
        """
        check_finite("ESC.voltage_to_command: voltage", voltage)
        return _inverse_jit(self._params(), jnp.asarray(voltage))

    def voltage_to_pwm(self, voltage: ArrayLike) -> Array:
        """The pulse width in us, within 1100-1900, that gives the motor voltage `voltage` (`voltage_to_command`)."""
        return command_to_pwm(self.voltage_to_command(voltage))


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
        from .data import example_path

        path = example_path(T200_BENCH_FILE)
    table = _read_table(path)
    _require_columns(table, BENCH_COLUMNS)
    meta = _file_metadata(table)
    cols = {c: _column(table, c) for c in BENCH_COLUMNS}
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


# ---------------------------------------------------------------------------------------------------------------
# The fit
# ---------------------------------------------------------------------------------------------------------------


def _motor_of(thruster: Thruster | DCMotor | None) -> DCMotor:
    if thruster is None:
        return DCMotor.from_kv(T200_KV_RPM_PER_V, T200_RESISTANCE, 2.0e-5)
    if isinstance(thruster, Thruster):
        return thruster.motor
    if isinstance(thruster, DCMotor):
        return thruster
    raise TypeError(f"thruster must be a Thruster, a DCMotor or None, got {type(thruster).__name__}")


def effective_voltage(bench: BenchData, motor: Thruster | DCMotor | None = None) -> np.ndarray:
    """The motor voltage in V of each bench row, from the measured speed and supply current and the DC-equivalent
    motor (default: the T200's, `jaxprop.thruster.DCMotor.from_kv(741, 0.47, ...)`).

    A PWM ESC is a switching converter: it applies the duty fraction of the supply to the motor, and (lossless)
    passes the same power, `V i_m = V_s i_s` (i_s the measured supply current, i_m the motor current). With the
    motor's `i_m = (V - k omega) / R` this gives `V^2 - k omega V - R V_s i_s = 0`, whose root of the sign of n is

        V = (k omega + sign(n) sqrt((k omega)^2 + 4 R V_s i_s)) / 2.

    At full command (duty 1, i_m = i_s) it is the DC-equivalent relation `V = R i + k omega` the T200 motor constants
    were fitted to. Rows with n = 0 and no current give 0. Signs follow the command's side of 1500 us.
    """
    motor = _motor_of(motor)
    k, r = float(motor.torque_constant), float(motor.resistance)
    side = np.sign(bench.pwm_us - PWM_NEUTRAL_US)
    back_emf = k * 2.0 * np.pi * np.abs(bench.n)
    magnitude = 0.5 * (back_emf + np.sqrt(back_emf**2 + 4.0 * r * bench.supply_voltage * bench.current))
    return side * magnitude


@dataclasses.dataclass(frozen=True)
class ESCFit:
    """The result of `fit_esc`.

    - `esc`: the fitted `ESC`.
    - `supply_voltage`: V_s in V, the bench voltage fitted.
    - `deadband_us`: the fitted dead-band half-width d in us: where the linear branches extrapolate to 0 V.
    - `forward_gain`, `reverse_gain`: g_f, g_r (dimensionless, `dV/du = g V_s` beyond the band).
    - `smoothing_us`, `saturation_smoothing`: the corner widths held fixed (us; fraction of V_s).
    - `rms_error`, `max_error`: of the fitted voltage against `effective_voltage` over the fitted rows, in V.
    - `n_points`: rows fitted (those with n != 0); `n_censored`: rows with n = 0, not fitted (see `fit_esc`).
    - `zero_band_us`: `(first, last)` pulse width of the run of n = 0 rows around 1500 us in the data (us).
    - `censoring_voltage`: the smallest |effective voltage| of the fitted rows (V); the fitted |V| stays below it at
      every n = 0 row when `censored_consistent` is True.
    - `full_command_voltage`: `(V(-1), V(+1))` of the fitted ESC, in V; `measured_full_command_voltage`: the
      effective voltages of the data at 1100 and 1900 us (NaN if absent).
    - `resistance`, `torque_constant`: the motor constants used (ohm, N m/A).
    - `converged`, `steps`: the Levenberg-Marquardt outcome.
    - `source`: the bench file's path and checksum, where known.
    """

    esc: ESC
    supply_voltage: float
    deadband_us: float
    forward_gain: float
    reverse_gain: float
    smoothing_us: float
    saturation_smoothing: float
    rms_error: float
    max_error: float
    n_points: int
    n_censored: int
    zero_band_us: tuple[float, float]
    censoring_voltage: float
    censored_consistent: bool
    full_command_voltage: tuple[float, float]
    measured_full_command_voltage: tuple[float, float]
    resistance: float
    torque_constant: float
    converged: bool
    steps: int
    source: dict[str, str]

    @property
    def parameters(self) -> dict[str, float]:
        """The ESC's parameters: `supply_voltage` (V), `deadband_us`, `forward_gain`, `reverse_gain`, `smoothing_us`,
        `saturation_smoothing`."""
        return {
            "supply_voltage": self.supply_voltage,
            "deadband_us": self.deadband_us,
            "forward_gain": self.forward_gain,
            "reverse_gain": self.reverse_gain,
            "smoothing_us": self.smoothing_us,
            "saturation_smoothing": self.saturation_smoothing,
        }

    def to_json(self) -> dict[str, Any]:
        """Every field but the ESC itself (its `parameters` instead), as JSON values (NaN may occur: write with
        `jaxprop._io.dumps_strict`)."""
        out: dict[str, Any] = {"parameters": self.parameters}
        for f in dataclasses.fields(self):
            if f.name == "esc":
                continue
            value = getattr(self, f.name)
            out[f.name] = list(value) if isinstance(value, tuple) else value
        return out


def _zero_band(pwm: np.ndarray, n: np.ndarray) -> tuple[float, float]:
    """The run of n = 0 rows that contains (or is nearest to) 1500 us, as (first, last) pulse width; NaN if none."""
    zero = np.flatnonzero(n == 0)
    if zero.size == 0:
        return float("nan"), float("nan")
    centre = int(zero[np.argmin(np.abs(pwm[zero] - PWM_NEUTRAL_US))])
    lo = hi = centre
    while lo > 0 and n[lo - 1] == 0:
        lo -= 1
    while hi < n.size - 1 and n[hi + 1] == 0:
        hi += 1
    return float(pwm[lo]), float(pwm[hi])


def _start(u: np.ndarray, v: np.ndarray, supply: float) -> np.ndarray:
    """Log-parameters (d, g_f, g_r) from straight lines through each side's rows (NumPy least squares)."""
    crossings, gains = [], []
    for side in (1.0, -1.0):
        rows = np.sign(u) == side
        if np.count_nonzero(rows) < 2:
            raise ValueError(f"bench data: fewer than 2 rows with n != 0 {'above' if side > 0 else 'below'} 1500 us")
        slope, intercept = np.polyfit(u[rows], v[rows], 1)
        if not slope > 0:
            raise ValueError("bench data: the voltage does not increase with the command; cannot fit an ESC")
        crossings.append(side * -intercept / slope)
        gains.append(slope / supply)
    d = float(np.clip(np.mean(crossings), 1e-3, 0.5))
    return np.log(np.array([d, gains[0], gains[1]]))


@eqx.filter_jit
def _solve(start: Array, u: Array, v: Array, weight: Array, fixed: Array) -> tuple[Array, Array, Array]:
    """Levenberg-Marquardt on log(d, g_f, g_r): residuals `weight (V(u) - v)`; `fixed` = (V_s, s, w)."""
    supply, s, w = fixed[0], fixed[1], fixed[2]

    def residuals(theta, _):
        d, g_f, g_r = jnp.exp(theta)
        return weight * (_voltage((supply, d, g_f, g_r, s, w), u) - v)

    solver = optx.LevenbergMarquardt(rtol=1e-10, atol=1e-12)
    sol = optx.least_squares(residuals, solver, start, max_steps=256, throw=False)
    return sol.value, sol.result == optx.RESULTS.successful, sol.stats["num_steps"]


def fit_esc(
    bench: BenchData | str | Path | None = None,
    supply_voltage: float = 16.0,
    thruster: Thruster | DCMotor | None = None,
    *,
    smoothing_us: float = DEFAULT_SMOOTHING_US,
    saturation_smoothing: float = DEFAULT_SATURATION_SMOOTHING,
) -> ESCFit:
    """Fit the dead band and the forward and reverse gains of an `ESC` to bench data at one supply voltage, by
    least squares (optimistix Levenberg-Marquardt on the logarithms of d, g_f, g_r, so that all stay > 0).

    **Target: the motor voltage of each row** (`effective_voltage`): from the measured speed and supply current with
    the DC-equivalent motor of `thruster` (a `Thruster`, a `DCMotor`, or None for the T200's constants), assuming a
    lossless ESC (`V i_m = V_s i_s`). Why this target and not the shaft speed through a thruster's steady state: it
    is the ESC's output alone, with no propeller model in it (the reverse torque of any bundled model would enter
    the reverse gain), and it is what the ESC model predicts. Why power-based: the motor voltage it gives is a
    straight line of the command on each side for the T200, as a duty-cycle ESC's should be (at 16 V, straight lines
    through each side's rows leave rms residuals of 0.12 and 0.15 V), while `R i_s + k omega` (the supply current
    taken as the motor current) is strongly convex (0.86 and 0.91 V). The steady-state speed is the caller's check
    (`Thruster.steady_speed(fit.esc(1.0))`: 58.87 rev/s for `Thruster.t200` at 16 V, 58.89 measured).

    Rows with n = 0 are not fitted: the bundled test zeroed every column below 300 rev/min, so they say `|V| below
    that of the slowest measured row`, not V = 0. The result says whether the fitted ESC agrees with them
    (`censored_consistent`). The corner widths are held fixed (`smoothing_us`, `saturation_smoothing`): the 4 us
    steps of the data cannot resolve a sharper dead-band corner, and the data end at full command, before the
    saturation. `bench` is `BenchData`, a path of a bench file, or None for the bundled T200 test.
    """
    if bench is None or isinstance(bench, (str, Path)):
        bench = read_bench_csv(bench)
    if not isinstance(bench, BenchData):
        raise TypeError(f"bench must be BenchData, a path or None, got {type(bench).__name__}")
    check_positive("fit_esc: supply_voltage", supply_voltage)
    check_positive("fit_esc: smoothing_us", smoothing_us)
    check_positive("fit_esc: saturation_smoothing", saturation_smoothing)
    motor = _motor_of(thruster)
    rows = bench.at(float(supply_voltage))
    v_all = effective_voltage(rows, motor)
    u_all = (rows.pwm_us - PWM_NEUTRAL_US) / PWM_HALF_RANGE_US
    fitted = rows.n != 0
    u, v = u_all[fitted], v_all[fitted]
    supply = float(supply_voltage)
    start = _start(u, v, supply)
    s = smoothing_us / PWM_HALF_RANGE_US
    # Every row enters with weight 1 (fitted) or 0 (censored), so that test series of one length share one compiled
    # solver.
    theta, result, steps = _solve(
        jnp.asarray(start),
        jnp.asarray(u_all),
        jnp.asarray(v_all),
        jnp.asarray(fitted.astype(float)),
        jnp.asarray([supply, s, saturation_smoothing * supply]),
    )
    theta = np.asarray(theta)
    if not np.all(np.isfinite(theta)):
        raise ValueError(f"fit_esc: the fit at {supply:g} V did not give finite parameters")
    d, g_f, g_r = (float(x) for x in np.exp(theta))
    esc = ESC(supply, d, g_f, g_r, s, saturation_smoothing)
    residual = np.asarray(esc.command_to_voltage(u)) - v
    censoring = float(np.min(np.abs(v)))
    model_all = np.asarray(esc.command_to_voltage(u_all))
    consistent = bool(np.all(np.abs(model_all[~fitted]) < censoring))

    def measured_at(pwm: float) -> float:
        hit = np.flatnonzero(rows.pwm_us == pwm)
        return float(v_all[hit[0]]) if hit.size else float("nan")

    source = {k: str(rows.metadata[k]) for k in ("path", "checksum") if k in rows.metadata}
    return ESCFit(
        esc=esc,
        supply_voltage=supply,
        deadband_us=d * PWM_HALF_RANGE_US,
        forward_gain=g_f,
        reverse_gain=g_r,
        smoothing_us=float(smoothing_us),
        saturation_smoothing=float(saturation_smoothing),
        rms_error=float(np.sqrt(np.mean(residual**2))),
        max_error=float(np.max(np.abs(residual))),
        n_points=int(u.size),
        n_censored=int(np.count_nonzero(~fitted)),
        zero_band_us=_zero_band(rows.pwm_us, rows.n),
        censoring_voltage=censoring,
        censored_consistent=consistent,
        full_command_voltage=(float(esc.command_to_voltage(-1.0)), float(esc.command_to_voltage(1.0))),
        measured_full_command_voltage=(measured_at(1100.0), measured_at(1900.0)),
        resistance=float(motor.resistance),
        torque_constant=float(motor.torque_constant),
        converged=bool(result),
        steps=int(steps),
        source=source,
    )
