"""The project's conventions and plumbing, written once: the 0.7 R section speed factor, the torque arm 2/0.7,
handedness signs, the blade-section kinematics, argument checks, numerics, strict JSON and atomic file writes, and the
location of the bundled data. Private to jaxprop (every name here may change); docs/conventions.md states the
conventions.
"""

from ._checks import check_equal_vectors, check_finite, check_nonnegative, check_positive, concrete_value
from ._codec import JsonCodec, decode, encode
from ._conventions import BLADE_SPEED_FACTOR, QUADRANT_NAMES, TORQUE_ARM, Handedness, check_handedness, rotation_sign
from ._io import (
    COMMIT_LOCK,
    atomic_write,
    atomic_write_text,
    discard_folder,
    dumps_strict,
    pending_temporaries,
    read_json,
    remove_temporaries,
    strict_json_value,
    temporary_folder,
)
from ._kinematics import (
    advance_angle,
    advance_ratio,
    advance_ratio_from_angle,
    angle_from_advance_ratio,
    angular_velocity,
    flow_speed_squared,
    origin_disk,
    pitch_angle_from_ratio,
    pitch_ratio_from_angle,
    polar_unit,
    quadrant,
    quadrant_name,
    scaled_components,
    section_components,
    section_speed,
    wrap_angle,
)
from ._numerics import parabolic_vertex, safe_ratio, zero_crossings
from ._progress import text_progress
from ._resources import bundled_files, bundled_json, bundled_path

__all__ = [
    "BLADE_SPEED_FACTOR",
    "COMMIT_LOCK",
    "QUADRANT_NAMES",
    "TORQUE_ARM",
    "Handedness",
    "JsonCodec",
    "advance_angle",
    "advance_ratio",
    "advance_ratio_from_angle",
    "angle_from_advance_ratio",
    "angular_velocity",
    "atomic_write",
    "atomic_write_text",
    "bundled_files",
    "bundled_json",
    "bundled_path",
    "check_equal_vectors",
    "check_finite",
    "check_handedness",
    "check_nonnegative",
    "check_positive",
    "concrete_value",
    "decode",
    "discard_folder",
    "dumps_strict",
    "encode",
    "flow_speed_squared",
    "origin_disk",
    "parabolic_vertex",
    "pending_temporaries",
    "pitch_angle_from_ratio",
    "pitch_ratio_from_angle",
    "polar_unit",
    "quadrant",
    "quadrant_name",
    "read_json",
    "remove_temporaries",
    "rotation_sign",
    "safe_ratio",
    "scaled_components",
    "section_components",
    "section_speed",
    "strict_json_value",
    "temporary_folder",
    "text_progress",
    "wrap_angle",
    "zero_crossings",
]
