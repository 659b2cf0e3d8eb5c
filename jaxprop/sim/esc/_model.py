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

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import PWM_NEUTRAL_US, Array, check_finite, check_nonnegative, check_positive, concrete_value, float_array

#: The pulse-width change from neutral (`PWM_NEUTRAL_US`) to full command, in us.
PWM_HALF_RANGE_US = 400.0
#: Width of the dead band's rounded corners in us: one step of the bundled bench test (4 us), the finest feature the
#: data can show.
DEFAULT_SMOOTHING_US = 4.0
#: Width of the saturation's rounded corner as a fraction of the supply voltage. The bench data end at full command,
#: where the T200's ESC just reaches the supply voltage, so they do not determine it. 0.25 % costs `w log 2`, 0.17 %
#: of the supply voltage, at the corner (the fitted T200 then gives 15.96 V at full command against 15.98 V measured
#: at 16 V; 1 % would give 15.88 V).
DEFAULT_SATURATION_SMOOTHING = 0.0025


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
        # The deadband is checked before the gains' default divides by 1 - deadband.
        check_nonnegative("ESC: deadband", deadband)
        value = concrete_value(deadband)
        if value is not None and not np.all(value < 1):
            raise ValueError(f"ESC: deadband must be < 1 (units of the command u; 1 is 400 us), got {value}")
        ideal = 1.0 / (1.0 - float_array(deadband))
        self.supply_voltage = float_array(supply_voltage)
        self.deadband = float_array(deadband)
        self.forward_gain = ideal if forward_gain is None else float_array(forward_gain)
        self.reverse_gain = ideal if reverse_gain is None else float_array(reverse_gain)
        self.smoothing = float_array(smoothing)
        self.saturation_smoothing = float_array(saturation_smoothing)

    def __check_init__(self):
        for name in ("supply_voltage", "forward_gain", "reverse_gain", "smoothing", "saturation_smoothing"):
            check_positive(f"ESC: {name}", getattr(self, name))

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
