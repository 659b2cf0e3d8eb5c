"""The project's physical conventions, defined once (see docs/conventions.md).

Every other module imports these names instead of writing the numbers again, so that a sign or a factor can only be
wrong in one place.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

#: Fraction of the radius at which the four-quadrant model takes the blade section (the "0.7 R" section).
R_SECTION = 0.7

#: Lever arm factor of the torque coefficient: `(2 / 0.7) C_Q` is the tangential force coefficient at 0.7 R.
TORQUE_ARM = 2.0 / R_SECTION

#: `v_p = BLADE_SPEED_FACTOR * n * D` with n in rev/s and D in m: the section speed `0.7 R omega = 0.7 pi n D`.
BLADE_SPEED_FACTOR = R_SECTION * np.pi

Handedness = Literal["right", "left"]
HANDEDNESS: tuple[Handedness, ...] = ("right", "left")

#: The neutral pulse width of a hobby ESC signal (zero command), in us: the convention of bench files and of the ESC
#: model alike.
PWM_NEUTRAL_US = 1500.0

#: Quadrant numbers and names of the advance angle beta (right-handed convention, beta in [0, 2 pi)).
QUADRANT_NAMES: dict[int, str] = {1: "ahead", 2: "crash back", 3: "back", 4: "crash ahead"}


def check_handedness(handedness: str) -> Handedness:
    """Return `handedness` if it is "right" or "left"; raise a ValueError naming the argument otherwise."""
    if handedness == "right" or handedness == "left":
        return handedness
    raise ValueError(f"handedness must be 'right' or 'left', got {handedness!r}")


def rotation_sign(handedness: Handedness) -> float:
    """+1 for a right-handed propeller (ahead rotation n > 0), -1 for a left-handed one (ahead rotation n < 0).

    A left-handed propeller at (n, v_a) sees the flow of a right-handed one at (-n, v_a): the section speed that enters
    the advance angle is `rotation_sign * v_p`, and the torque about the shaft axis is `rotation_sign` times the
    right-handed formula (the seed paper's eq. 4).
    """
    return 1.0 if handedness == "right" else -1.0
