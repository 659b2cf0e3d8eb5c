"""The electronic speed controller of a thruster: the smooth map from a command (normalised, or a pulse width in
microseconds) to the motor voltage, with its dead band and saturation (`ESC`), and its fit to bench data (`fit_esc`,
`ESCFit`). The bench data themselves (`BenchData`) are `jaxprop.sim`'s. Conventions: docs/conventions.md.
"""

from ._fit import ESCFit as ESCFit, effective_voltage as effective_voltage, fit_esc as fit_esc
from ._model import (
    DEFAULT_SATURATION_SMOOTHING as DEFAULT_SATURATION_SMOOTHING,
    DEFAULT_SMOOTHING_US as DEFAULT_SMOOTHING_US,
    ESC as ESC,
    PWM_HALF_RANGE_US as PWM_HALF_RANGE_US,
    PWM_NEUTRAL_US as PWM_NEUTRAL_US,
    command_to_pwm as command_to_pwm,
    pwm_to_command as pwm_to_command,
)

__all__ = [
    "DEFAULT_SATURATION_SMOOTHING",
    "DEFAULT_SMOOTHING_US",
    "ESC",
    "PWM_HALF_RANGE_US",
    "PWM_NEUTRAL_US",
    "ESCFit",
    "command_to_pwm",
    "effective_voltage",
    "fit_esc",
    "pwm_to_command",
]
