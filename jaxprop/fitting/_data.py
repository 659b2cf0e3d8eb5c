"""The data a fit takes: four-quadrant samples, open-water tables and thruster measurements (typed, immutable).

The readers of `jaxprop.io` make them from files; a user may build them from arrays. Conventions:
docs/conventions.md (beta in radians, C_T and C_Q as in the seed paper, n in rev/s, v_a in m/s)."""

from __future__ import annotations

import dataclasses
from typing import Any, Literal

import numpy as np

from .._core import BLADE_SPEED_FACTOR, angle_from_advance_ratio, rotation_sign
from ..analysis import OpenWaterFacts, coefficient_scale, table_facts

__all__ = ["OpenWaterTable", "Samples", "ThrusterData"]


@dataclasses.dataclass(frozen=True)
class Samples:
    """Four-quadrant samples: advance angle `beta` (radians) with `c_t` and `c_q` (either may be None if not
    measured), plus free-form metadata (`source`, `pitch_ratio`, ...)."""

    beta: np.ndarray
    c_t: np.ndarray | None
    c_q: np.ndarray | None
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def __post_init__(self) -> None:
        # Real, finite 1-D arrays of one length: a mismatch is a ValueError here, not an IndexError in a fit.
        sizes = {}
        for name in ("beta", "c_t", "c_q"):
            value = getattr(self, name)
            if value is None:
                if name == "beta":
                    raise ValueError("Samples: beta is required")
                continue
            if np.iscomplexobj(value):
                raise ValueError(f"Samples: {name} must be real numbers, got complex values")
            try:
                array = np.asarray(value, dtype=float)
            except (TypeError, ValueError, OverflowError):
                raise ValueError(f"Samples: {name} must be an array of numbers") from None
            if array.ndim != 1 or not array.size:
                raise ValueError(f"Samples: {name} must be a non-empty 1-D array, got shape {array.shape}")
            if not np.all(np.isfinite(array)):
                raise ValueError(f"Samples: {name} must be finite")
            object.__setattr__(self, name, array)
            sizes[name] = array.size
        if len(set(sizes.values())) > 1:
            raise ValueError(f"Samples: beta, c_t and c_q must have one length, got {sizes}")
        if self.c_t is None and self.c_q is None:
            raise ValueError("Samples: give c_t, c_q or both")

    def facts(self) -> OpenWaterFacts:
        """`OpenWaterFacts` of the first-quadrant samples (0 <= beta < 90 deg modulo 360) as an open-water table
        (`jaxprop.analysis.table_facts`); all NaN if there are none."""
        beta = np.mod(self.beta, 2 * np.pi)
        q1 = beta < 0.5 * np.pi
        if not np.any(q1):
            return OpenWaterFacts(*([float("nan")] * 8))
        J = np.asarray(BLADE_SPEED_FACTOR * np.tan(beta[q1]))
        scale = np.asarray(coefficient_scale(J))
        k_t = None if self.c_t is None else self.c_t[q1] * scale
        k_q = None if self.c_q is None else self.c_q[q1] * scale
        # Measurements repeat advance angles (a bollard test has many rows at beta = 0): their mean stands for them.
        J, index = np.unique(J, return_inverse=True)
        counts = np.bincount(index)

        def mean(k):
            return None if k is None else np.bincount(index, weights=k) / counts

        return table_facts(J, mean(k_t), mean(k_q))


@dataclasses.dataclass(frozen=True)
class OpenWaterTable:
    """A first-quadrant open-water table: advance ratio `J` >= 0 (each value once) with `k_t`, `k_q`."""

    J: np.ndarray
    k_t: np.ndarray
    k_q: np.ndarray
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def samples(self) -> Samples:
        """The table as four-quadrant samples: `beta = atan(J / 0.7 pi)`, `C = K / ((pi/8)(J^2 + 0.49 pi^2))`."""
        scale = np.asarray(coefficient_scale(self.J))
        beta = np.asarray(angle_from_advance_ratio(self.J))
        return Samples(beta, self.k_t / scale, self.k_q / scale, dict(self.metadata))

    def facts(self) -> OpenWaterFacts:
        """`OpenWaterFacts` of the table, by interpolation between its rows (`jaxprop.analysis.table_facts`):
        NaN where the table has no J = 0 row or ends before a zero or the peak of eta_0."""
        return table_facts(self.J, self.k_t, self.k_q)


@dataclasses.dataclass(frozen=True)
class ThrusterData:
    """Measured thruster data: shaft speed `n` (rev/s), advance speed `v_a` (m/s), thrust `thrust` (N), torque
    `torque` (N m, or None if not measured), for a propeller of `diameter` (m) in water of density `rho` (kg/m^3),
    right-handed unless `handedness` says otherwise."""

    n: np.ndarray
    v_a: np.ndarray
    thrust: np.ndarray
    torque: np.ndarray | None
    diameter: float
    rho: float
    handedness: Literal["right", "left"] = "right"
    metadata: dict[str, Any] = dataclasses.field(default_factory=dict)

    def samples(self) -> Samples:
        """Four-quadrant samples: `C_T = T / (0.5 rho r^2 A)`, `C_Q = s Q / (0.5 rho r^2 A D)` at
        `beta = atan2(v_a, s v_p)`, s = +1 right-handed, -1 left-handed (docs/conventions.md). Rows with
        n = v_a = 0 carry no information and are dropped."""
        sign = rotation_sign(self.handedness)
        x = sign * BLADE_SPEED_FACTOR * self.n * self.diameter
        r2 = x**2 + self.v_a**2
        keep = r2 > 0
        dyn = 0.5 * self.rho * r2[keep] * np.pi * self.diameter**2 / 4
        c_q = None if self.torque is None else sign * self.torque[keep] / (dyn * self.diameter)
        return Samples(np.arctan2(self.v_a[keep], x[keep]), self.thrust[keep] / dyn, c_q, dict(self.metadata))
