"""A propeller: a coefficient model at a diameter, a water density and a handedness; the blade-section kinematics
(advance angle, advance ratio); the inverse thrust map n(T, v_a) (`jaxprop.propeller.inverse`); the hull's wake fraction
and thrust deduction (`HullInteraction`). Units: n in rev/s, v_a and u in m/s, T in N, Q in N m."""

from .._core import (
    BLADE_SPEED_FACTOR,
    QUADRANT_NAMES,
    TORQUE_ARM,
    Handedness,
    advance_angle,
    advance_ratio,
    advance_ratio_from_angle,
    angle_from_advance_ratio,
    angular_velocity,
    flow_speed_squared,
    pitch_angle_from_ratio,
    pitch_ratio_from_angle,
    quadrant,
    quadrant_name,
    section_components,
    section_speed,
    wrap_angle,
)
from ._batch import thrust_torque_batch
from ._hull import HullInteraction
from ._propeller import Propeller, bollard_correction
from .inverse import (
    MAX_SEGMENTS_PER_CELL,
    AbstractInverseMap,
    InverseMap,
    IterativeInverse,
    check_invertible,
    clear_map_cache,
    direction_constants,
    inverse_map,
    shaft_speed,
)

__all__ = [
    "BLADE_SPEED_FACTOR",
    "MAX_SEGMENTS_PER_CELL",
    "QUADRANT_NAMES",
    "TORQUE_ARM",
    "AbstractInverseMap",
    "Handedness",
    "HullInteraction",
    "InverseMap",
    "IterativeInverse",
    "Propeller",
    "advance_angle",
    "advance_ratio",
    "advance_ratio_from_angle",
    "angle_from_advance_ratio",
    "angular_velocity",
    "bollard_correction",
    "check_invertible",
    "clear_map_cache",
    "direction_constants",
    "flow_speed_squared",
    "inverse_map",
    "pitch_angle_from_ratio",
    "pitch_ratio_from_angle",
    "quadrant",
    "quadrant_name",
    "section_components",
    "section_speed",
    "shaft_speed",
    "thrust_torque_batch",
    "wrap_angle",
]
