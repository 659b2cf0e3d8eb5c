"""Simulation around the propeller: DC motor and thruster, ESC, vehicles (surge and planar), closed loops (one core for
surge and planar) and optimal control. Builds on models, propeller and analysis; never on fitting.
"""

from ._control import ClosedLoop, ClosedLoopResult
from ._control_fields import PiecewiseConstant, ThrusterField, VehicleField
from ._control_law import SpeedController, SpeedProfile, ThrustAllocator, soft_limit
from ._control_loop import (
    AbstractClosedLoop,
    ClosedLoopOutputs,
    ClosedLoopState,
    ControlStep,
    SolveOptions,
    closed_loop_cost,
    simulate_closed_loop,
)
from ._control_planar import DifferentialAllocator, PlanarClosedLoop, PlanarClosedLoopResult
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
from ._optimal import Manoeuvre, ManoeuvreReport
from ._optimal_lbfgs import lbfgs
from ._optimal_newton import (
    ExactNewton,
    ExactTrustRegionDescent,
    NoiseTolerantTrustRegion,
    newton_trust_region,
    trust_region_step,
)
from ._optimal_result import OptimisationResult, convergence_order, quadratic_steps
from ._thruster import (
    T200_BOLLARD_16V,
    T200_BOLLARD_16V_REVERSE,
    T200_DIAMETER,
    T200_KV_RPM_PER_V,
    T200_RESISTANCE,
    DCMotor,
    PowerFlows,
    Thruster,
    ThrustSetpoint,
    voltage_for_thrust,
)
from ._vehicle import (
    ENERGY_TERMS,
    RK4,
    PlanarVehicle,
    State,
    SurgeVehicle,
    Trajectory,
    Vehicle,
    final_state,
    initial_state,
    kinetic_energy,
    simulate,
)

__all__ = [
    "DEFAULT_SATURATION_SMOOTHING",
    "DEFAULT_SMOOTHING_US",
    "ENERGY_TERMS",
    "ESC",
    "PWM_HALF_RANGE_US",
    "PWM_NEUTRAL_US",
    "RK4",
    "T200_BOLLARD_16V",
    "T200_BOLLARD_16V_REVERSE",
    "T200_DIAMETER",
    "T200_KV_RPM_PER_V",
    "T200_RESISTANCE",
    "AbstractClosedLoop",
    "ClosedLoop",
    "ClosedLoopOutputs",
    "ClosedLoopResult",
    "ClosedLoopState",
    "ControlStep",
    "DCMotor",
    "DifferentialAllocator",
    "ESCFit",
    "ExactNewton",
    "ExactTrustRegionDescent",
    "Manoeuvre",
    "ManoeuvreReport",
    "NoiseTolerantTrustRegion",
    "OptimisationResult",
    "PiecewiseConstant",
    "PlanarClosedLoop",
    "PlanarClosedLoopResult",
    "PlanarVehicle",
    "PowerFlows",
    "SolveOptions",
    "SpeedController",
    "SpeedProfile",
    "State",
    "SurgeVehicle",
    "ThrustAllocator",
    "ThrustSetpoint",
    "Thruster",
    "ThrusterField",
    "Trajectory",
    "Vehicle",
    "VehicleField",
    "closed_loop_cost",
    "command_to_pwm",
    "convergence_order",
    "effective_voltage",
    "final_state",
    "fit_esc",
    "initial_state",
    "kinetic_energy",
    "lbfgs",
    "newton_trust_region",
    "pwm_to_command",
    "quadratic_steps",
    "simulate",
    "simulate_closed_loop",
    "soft_limit",
    "trust_region_step",
    "voltage_for_thrust",
]
