"""The measured data a fit takes: four-quadrant samples, open-water tables and thruster measurements (typed,
immutable, final kinds of `DataSet`).

The readers of `jaxprop.data` make them from files; a user may build them from arrays. Conventions:
docs/conventions.md (beta in radians, C_T and C_Q as in the seed paper, n in rev/s, v_a in m/s)."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, Literal

import numpy as np

from .._core import BLADE_SPEED_FACTOR, angle_from_advance_ratio, rotation_sign
from ..analysis import OpenWaterFacts, coefficient_scale, open_water, table_facts
from ..models import CoefficientModel
from ..propeller import Propeller
from ._base import DataSet, Samples
from ._own_fit import OwnDataFit, open_water_fit
from ._views import DataPanel, DataSeries, DataView

__all__ = ["OpenWaterTable", "Samples", "ThrusterData"]


def _range(name: str, values: np.ndarray, unit: str, digits: int = 2) -> str:
    return f"{name}: {values.min():.{digits}f} to {values.max():.{digits}f}{unit}"


@dataclasses.dataclass(frozen=True)
class OpenWaterTable(DataSet):
    """A first-quadrant open-water table: advance ratio `J` >= 0 (each value once) with `k_t`, `k_q`."""

    source_kind: ClassVar = "open_water"
    missing_fact: ClassVar = "not reached in the table"
    own_view: ClassVar = True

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

    def fit_samples(self, points: int) -> Samples:
        """The table as samples (`samples`)."""
        return self.samples()

    def in_own_terms(self, model: CoefficientModel) -> DataView:
        J = np.linspace(0.0, float(np.max(self.J)), 400)
        k_t, k_q, eta = (np.asarray(x) for x in open_water(model, J))
        eta_data = self.J * self.k_t / (2 * np.pi * self.k_q)
        series = []
        for label, y_data, y_model, color in (
            ("K_T", self.k_t, k_t, "tab:blue"),
            ("10 K_Q", 10 * self.k_q, 10 * k_q, "tab:red"),
            ("eta_0", eta_data, eta, "tab:green"),
        ):
            series += [
                DataSeries(f"data {label}", self.J, y_data, True, color),
                DataSeries(f"model {label}", J, y_model, False, color),
            ]
        panel = DataPanel("J = v_a / (n D) [-]", "K_T, 10 K_Q, eta_0 [-]", tuple(series), min(0.0, float(np.min(k_t))))
        return DataView((panel,))

    def own_fit(self, model: CoefficientModel) -> OwnDataFit:
        """The model at the table's rows (`OwnDataFit`)."""
        what = f"open-water table, {self.J.size} rows, J {self.J.min():.3g} to {self.J.max():.3g}"
        return open_water_fit(model, self.J, self.k_t, self.k_q, what)

    def describe(self) -> tuple[str, ...]:
        return (
            f"open-water table, {self.J.size} rows, J from {self.J.min():.3f} to {self.J.max():.3f}",
            "interpolated between the rows:",
        )


@dataclasses.dataclass(frozen=True)
class ThrusterData(DataSet):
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

    source_kind: ClassVar = "thruster"
    own_view: ClassVar = True

    def as_source(self, text: str | None = None, checksum: str | None = None):
        """The measurements as a `Source` that carries their diameter and density."""
        return dataclasses.replace(super().as_source(text, checksum), diameter=self.diameter, rho=self.rho)

    def facts(self) -> OpenWaterFacts:
        """`OpenWaterFacts` of the measurements' first-quadrant samples (`Samples.facts`)."""
        return self.samples().facts()

    def fit_samples(self, points: int) -> Samples:
        """The measurements as samples (`samples`)."""
        return self.samples()

    def in_own_terms(self, model: CoefficientModel) -> DataView:
        prop = Propeller(model, self.diameter, self.rho, handedness=self.handedness)
        n = np.linspace(float(np.min(self.n)), float(np.max(self.n)), 400)
        thrust, torque = [], []
        for k, v_a in enumerate(np.unique(self.v_a)):
            at, color, label = self.v_a == v_a, f"C{k % 10}", f"v_a = {v_a:g} m/s"
            t, q = (np.asarray(x) for x in prop.thrust_torque(n, np.full_like(n, v_a)))
            thrust += [DataSeries("", self.n[at], self.thrust[at], True, color), DataSeries(label, n, t, False, color)]
            if self.torque is not None:
                torque.append(DataSeries("", self.n[at], self.torque[at], True, color))
            torque.append(DataSeries(label, n, q, False, color))
        unmeasured = "" if self.torque is not None else " (model only: not measured)"
        return DataView(
            (
                DataPanel("shaft speed n [rev/s]", "thrust T [N]", tuple(thrust)),
                DataPanel("shaft speed n [rev/s]", f"torque Q [N m]{unmeasured}", tuple(torque)),
            ),
            f"D = {self.diameter:g} m, rho = {self.rho:g} kg/m^3, {self.handedness}-handed",
        )

    def describe(self) -> tuple[str, ...]:
        kt = self.thrust / (self.rho * self.n**2 * self.diameter**4)
        ahead = self.n > 0
        lines = [
            f"thruster data, {self.n.size} rows, D = {self.diameter} m, rho = {self.rho} kg/m^3, "
            f"{self.handedness}-handed",
            f"{_range('n', self.n, ' rev/s')}, {_range('v_a', self.v_a, ' m/s')}",
            f"torque {'measured' if self.torque is not None else 'not measured'}",
        ]
        if np.any(ahead):
            lines.append(f"T / (rho n^2 D^4) for n > 0: mean {np.mean(kt[ahead]):.4f}, sd {np.std(kt[ahead]):.4f}")
        return tuple(lines)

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
