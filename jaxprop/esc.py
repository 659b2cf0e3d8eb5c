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

# The model, the bench data and the fit live in their own modules; this one is the public face.
from ._esc_bench import BENCH_COLUMNS, PWM_LIMITS_US as PWM_LIMITS_US, T200_BENCH_FILE, BenchData, read_bench_csv
from ._esc_fit import ESCFit, effective_voltage, fit_esc
from ._esc_model import (
    DEFAULT_SATURATION_SMOOTHING,
    DEFAULT_SMOOTHING_US,
    ESC,
    PWM_HALF_RANGE_US,
    PWM_NEUTRAL_US,
    command_to_pwm,
    pwm_to_command,
)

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
