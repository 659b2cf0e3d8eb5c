"""The fit of `jaxprop.sim.esc`: the ESC's dead band and gains from bench data (`fit_esc`, `ESCFit`), through the
voltage the motor must have seen at each bench point (`effective_voltage`)."""

from __future__ import annotations

import dataclasses
from typing import Any

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ..._core import Array, JsonCodec, check_positive
from ...data import BenchData
from .._thruster import T200_KV_RPM_PER_V, T200_RESISTANCE, DCMotor, Thruster
from ._model import (
    DEFAULT_SATURATION_SMOOTHING,
    DEFAULT_SMOOTHING_US,
    ESC,
    PWM_HALF_RANGE_US,
    PWM_NEUTRAL_US,
    _voltage,
)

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
    motor (default: the T200's, `jaxprop.sim.DCMotor.from_kv(741, 0.47, ...)`).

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
class ESCFit(JsonCodec):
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

    esc: ESC = dataclasses.field(metadata={"json": False})  # its `parameters` are written instead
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

    json_computed = ("parameters",)

    def json_extra(self) -> dict[str, Any]:
        """The ESC's `parameters` (in place of the ESC), after the fields."""
        return {"parameters": self.parameters}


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
    bench: BenchData,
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
    saturation. `bench` is `BenchData` (`jaxprop.data.read_bench_csv()` reads the bundled T200 test).
    """
    if not isinstance(bench, BenchData):
        raise TypeError(
            f"fit_esc: bench must be BenchData (read a bench file with jaxprop.data.read_bench_csv), got "
            f"{type(bench).__name__}"
        )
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
