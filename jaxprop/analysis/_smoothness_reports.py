"""The reports of `jaxprop.analysis.smoothness` (what `jaxprop check` prints): the envelope, the smoothness and grid
monotonicity reports, and `CheckReport` with its verdicts. Frozen dataclasses; `to_json()` gives strict JSON values
(null for NaN)."""

from __future__ import annotations

import dataclasses
from typing import Any

from .._core import JsonCodec, encode
from ..models import MonotonicityReport, PassivityReport


@dataclasses.dataclass(frozen=True)
class Envelope(JsonCodec):
    """The operating envelope and the propeller of a check.

    Fields: `n_max` (rev/s) and `v_max` (m/s): the box |n| <= n_max, |v_a| <= v_max; `points`: grid points per
    axis (odd, so the axes and the origin are on the grid); `step`: the stencil step, relative to n_max and v_max;
    `tol`: the relative size below which a jump counts as rounding; `diameter` (m), `rho` (kg/m^3), `handedness`,
    `origin_radius` (m/s, 0 = no origin smoothing) of the propeller.
    """

    n_max: float
    v_max: float
    points: int
    step: float
    tol: float
    diameter: float
    rho: float
    handedness: str
    origin_radius: float


@dataclasses.dataclass(frozen=True)
class SmoothnessReport(JsonCodec):
    """C^0, C^1 and C^2 of T(n, v_a) and Q(n, v_a) on the grid of an envelope.

    Fields:
        envelope: the envelope and propeller checked.
        continuous: no grid point shows a jump of the value (C^0), and every value is finite.
        c1: C^0 and no jump of the gradient anywhere (C^1).
        c2_except_origin: C^0, C^1 and no jump of the Hessian at any grid point but the origin.
        c2_at_origin: no jump of value, gradient or Hessian at the origin (n, v_a) = (0, 0).
        discontinuous_at, not_c1_at, not_c2_at: (n, v_a) of the first few points that fail C^0, fail C^1 only, fail
            C^2 only (rev/s, m/s); `discontinuous_count`, `not_c1_count`, `not_c2_count` count all of them.
        non_finite_points: grid points whose stencil gave a NaN or inf value or derivative (they fail C^0).
        gradient_fd_max_rel_error: max |autodiff gradient - central difference of values| over the points that pass,
            relative to the largest gradient there; NaN if no point passes.
        hessian_fd_max_rel_error: the same for the autodiff Hessian against central differences of the gradient.
    """

    envelope: Envelope
    continuous: bool
    c1: bool
    c2_except_origin: bool
    c2_at_origin: bool
    discontinuous_at: tuple[tuple[float, float], ...]
    not_c1_at: tuple[tuple[float, float], ...]
    not_c2_at: tuple[tuple[float, float], ...]
    discontinuous_count: int
    not_c1_count: int
    not_c2_count: int
    non_finite_points: int
    gradient_fd_max_rel_error: float
    hessian_fd_max_rel_error: float


@dataclasses.dataclass(frozen=True)
class GridMonotonicityReport(JsonCodec):
    """Cross-check of the monotonicity criterion on a `points x points` n-v_a grid over the envelope.

    Fields: `min_dthrust_dn` (N s) and `min_dtorque_dn` (N m s): the minima of dT/dn and dQ/dn (autodiff) on the
    grid; `worst_thrust_point`, `worst_torque_point`: their (n, v_a) in (rev/s, m/s); `monotone_thrust_grid`,
    `monotone_torque_grid`: True iff the minimum is finite and >= 0; `points`: grid points per axis.
    """

    points: int
    min_dthrust_dn: float
    worst_thrust_point: tuple[float, float]
    monotone_thrust_grid: bool
    min_dtorque_dn: float
    worst_torque_point: tuple[float, float]
    monotone_torque_grid: bool


#: The peak open-water efficiency a model must stay below (`eta_below_one`; eta_0 = 1 means a lossless propeller).
ETA_LIMIT = 0.99

# The verdicts of a check, in the order `jaxprop check` prints them, with their one-line descriptions.
VERDICTS = {
    "monotone_thrust": "thrust non-decreasing in n at fixed v_a (criterion g_T >= 0 for all beta, and g_4 >= 0 if "
    "smoothed at the origin)",
    "monotone_thrust_grid": "dT/dn >= 0 on the envelope grid",
    "monotone_torque": "torque non-decreasing in n at fixed v_a (the same criteria for C_Q)",
    "monotone_torque_grid": "dQ/dn >= 0 on the envelope grid",
    "passive": "c_D >= 0 for all angles (T v_a - Q omega <= 0 everywhere)",
    "eta_below_one": "peak open-water efficiency finite and below 0.99",
    "continuous": "C^0 on the envelope",
    "c1": "C^1 on the envelope",
    "c2_except_origin": "C^2 on the envelope except at the origin",
    "c2_at_origin": "C^2 at the origin",
}

#: The checks a four-quadrant model is not required to pass, each with the reason (printed by `jaxprop check` and
#: written in its JSON): torque monotonicity is not a law of propellers, and C^2 at the origin is a choice.
REPORTED_ONLY_CHECKS = {
    "monotone_torque": "the published four-quadrant series are not torque-monotone either (each of the 13 bundled "
    "Wageningen sets has dQ/dn < 0 near beta = -90 to -125 deg, a slowly turning shaft in a flow from astern); the "
    "thrust map's inverse and the seed paper's constraint need thrust monotonicity only",
    "monotone_torque_grid": "as monotone_torque",
    "c2_at_origin": "no unsmoothed four-quadrant model is C^2 at (n, v_a) = (0, 0) (T ~ |V|^2 is C^1 there); "
    "required with --require-origin-c2 (a smoothed model, `smooth_origin`)",
}
#: The checks every model `jaxprop.fit` returns as successful passes, and `jaxprop check` exits 1 without.
REQUIRED_CHECKS = tuple(k for k in VERDICTS if k not in REPORTED_ONLY_CHECKS)


@dataclasses.dataclass(frozen=True)
class CheckReport:
    """Everything `jaxprop check` reports about a coefficient model on an envelope.

    Fields:
        model: the coefficient model's class name.
        monotonicity: the exact criterion (`jaxprop.models.MonotonicityReport`) of the coefficient model.
        smoothed_monotonicity: with origin smoothing, the extra criterion at k = 4 (`smoothed_monotonicity`): the
            smoothed propeller is monotone iff both hold. None without smoothing.
        grid_monotonicity: its cross-check on the envelope grid.
        passivity: the minimum drag coefficient (`jaxprop.models.PassivityReport`).
        eta_peak, j_peak: the peak open-water efficiency eta_0 and its advance ratio J (NaN if undefined).
        j_zero_thrust, j_zero_torque: the first J >= 0 of K_T = 0 and K_Q = 0 (NaN if none).
        kt0, kq0: K_T and K_Q at J = 0.
        eta_below_one: True iff `eta_peak` is finite and < 0.99 (eta_0 reaches 1 exactly where c_D = 0 on the
            thrusting branch: the H-model's defect).
        smoothness: C^0/C^1/C^2 on the envelope (`SmoothnessReport`, with the envelope itself).

    `verdicts` gives the ten yes/no answers (keys of `VERDICTS`), `failed` the names of those that say no, `passed`
    whether all say yes.
    """

    model: str
    monotonicity: MonotonicityReport
    smoothed_monotonicity: MonotonicityReport | None
    grid_monotonicity: GridMonotonicityReport
    passivity: PassivityReport
    eta_peak: float
    j_peak: float
    j_zero_thrust: float
    j_zero_torque: float
    kt0: float
    kq0: float
    eta_below_one: bool
    smoothness: SmoothnessReport

    @property
    def envelope(self) -> Envelope:
        return self.smoothness.envelope

    @property
    def verdicts(self) -> dict[str, bool]:
        """Name -> verdict for every check, in the order of `VERDICTS`."""
        m, g, s = self.monotonicity, self.grid_monotonicity, self.smoothness
        k4 = self.smoothed_monotonicity
        return {
            "monotone_thrust": m.monotone_thrust and (k4 is None or k4.monotone_thrust),
            "monotone_thrust_grid": g.monotone_thrust_grid,
            "monotone_torque": m.monotone_torque and (k4 is None or k4.monotone_torque),
            "monotone_torque_grid": g.monotone_torque_grid,
            "passive": self.passivity.passive,
            "eta_below_one": self.eta_below_one,
            "continuous": s.continuous,
            "c1": s.c1,
            "c2_except_origin": s.c2_except_origin,
            "c2_at_origin": s.c2_at_origin,
        }

    @property
    def failed(self) -> tuple[str, ...]:
        """The names of the checks that say no."""
        return tuple(k for k, v in self.verdicts.items() if not v)

    @property
    def passed(self) -> bool:
        """True iff every check says yes."""
        return not self.failed

    def required_failed(self, also: tuple[str, ...] = ()) -> tuple[str, ...]:
        """The failed checks among `REQUIRED_CHECKS` and `also` (reported-only checks a caller requires too, such as
        `"c2_at_origin"` for `jaxprop check --require-origin-c2`)."""
        unknown = sorted(set(also) - set(REPORTED_ONLY_CHECKS))
        if unknown:
            raise ValueError(
                f"also: {', '.join(unknown)} are not reported-only checks ({', '.join(REPORTED_ONLY_CHECKS)})"
            )
        return tuple(k for k in self.failed if k in REQUIRED_CHECKS or k in also)

    def to_json(self) -> dict[str, Any]:
        """Strict-JSON-ready dict (through the codec: NaN as None): the verdicts, then each part's fields, the
        open-water figures grouped and the smoothness without its envelope (written once, at the top)."""
        return encode(
            {
                "model": self.model,
                "passed": self.passed,
                "failed": list(self.failed),
                "required": REQUIRED_CHECKS,
                "required_passed": not self.required_failed(),
                "reported_only": REPORTED_ONLY_CHECKS,
                "verdicts": self.verdicts,
                "envelope": self.envelope,
                "monotonicity": self.monotonicity,
                "smoothed_monotonicity": self.smoothed_monotonicity,
                "grid_monotonicity": self.grid_monotonicity,
                "passivity": self.passivity,
                "open_water": {
                    k: getattr(self, k) for k in ("eta_peak", "j_peak", "j_zero_thrust", "j_zero_torque", "kt0", "kq0")
                },
                "eta_below_one": self.eta_below_one,
                "smoothness": {k: v for k, v in self.smoothness.to_json().items() if k != "envelope"},
            }
        )
