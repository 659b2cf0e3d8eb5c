"""How well a model reproduces the user's own first-quadrant data, in the data's own terms (`DataSet.own_fit`).

A user who brings an open-water table (or a regression polynomial) judges a fit by its K_T, K_Q and eta_0 against J,
not by C_T(beta). The measure: over the data's J range, the largest |model - data| of K_T and of 10 K_Q as a
percentage of the data's value at J = 0 (the bollard value, which sets the scale of each curve), and the largest
|model - data| of eta_0 where the data's eta_0 is defined (K_T > 0 and K_Q > 0). The limits, 2 % and 0.02, are what
a user can read off a plotted open-water diagram (the target issue 30 sets for a fit to a user's table).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .._core import JsonCodec
from ..analysis import open_water_host
from ..models import CoefficientModel

__all__ = ["OWN_FIT_LIMITS", "OwnDataFit", "open_water_fit"]

#: The limits of `OwnDataFit`: K_T and 10 K_Q in percent of their J = 0 values, eta_0 absolute.
OWN_FIT_LIMITS = {"k_t_pct": 2.0, "k_q_pct": 2.0, "eta": 0.02}


@dataclasses.dataclass(frozen=True)
class OwnDataFit(JsonCodec):
    """A model against the user's open-water data (module docstring).

    - `what`: the data compared (kind, rows, J range).
    - `j_min`, `j_max`: the J range compared; `points`: rows (or polynomial samples) compared.
    - `k_t_pct`, `k_q_pct`: max |model - data| of K_T and of K_Q in percent of the data's value at J = 0 (of the
      data's largest |K| for data without a J = 0 row; `scale` says which).
    - `eta`: max |model - data| of eta_0 where the data's eta_0 is defined (NaN if nowhere).
    - `scale`: "J = 0" or "max |K|".
    - `passed`: all three within `OWN_FIT_LIMITS` (a NaN never passes).
    """

    what: str
    j_min: float
    j_max: float
    points: int
    k_t_pct: float
    k_q_pct: float
    eta: float
    scale: str
    passed: bool

    def line(self) -> str:
        """One report line: the three errors, their limits and the verdict."""
        limits = OWN_FIT_LIMITS
        verdict = "within" if self.passed else "NOT within"
        return (
            f"your data ({self.what}): max error K_T {self.k_t_pct:.2f} %, 10 K_Q {self.k_q_pct:.2f} % (of the "
            f"{self.scale} value), eta_0 {self.eta:.4f}; {verdict} {limits['k_t_pct']:g} % / {limits['k_q_pct']:g} % / "
            f"{limits['eta']:g}"
        )


def open_water_fit(model: CoefficientModel, J, k_t, k_q, what: str) -> OwnDataFit:
    """`OwnDataFit` of `model` against open-water data at advance ratios `J` (K_T, K_Q as given)."""
    J, k_t, k_q = (np.asarray(v, dtype=float).ravel() for v in (J, k_t, k_q))
    # On the host, through the one compiled program per model kind that the fit's own checks use (a table of any
    # length compiles nothing new: a warm fit stays warm).
    m_t, m_q, _ = open_water_host(model, J)
    at_zero = np.flatnonzero(J == 0.0)
    if at_zero.size:
        scale_t, scale_q, scale = float(abs(k_t[at_zero[0]])), float(abs(k_q[at_zero[0]])), "J = 0"
    else:
        scale_t, scale_q, scale = float(np.max(np.abs(k_t))), float(np.max(np.abs(k_q))), "max |K|"
    with np.errstate(divide="ignore", invalid="ignore"):
        e_t = float(100.0 * np.max(np.abs(m_t - k_t)) / np.float64(scale_t))
        e_q = float(100.0 * np.max(np.abs(m_q - k_q)) / np.float64(scale_q))
        defined = (k_t > 0) & (k_q > 0)
        eta_data = J * k_t / (2.0 * np.pi * k_q)
        m_eta = J * m_t / (2.0 * np.pi * m_q)
    e_eta = float(np.max(np.abs(m_eta[defined] - eta_data[defined]))) if np.any(defined) else float("nan")
    limits = OWN_FIT_LIMITS
    passed = bool(e_t <= limits["k_t_pct"] and e_q <= limits["k_q_pct"] and e_eta <= limits["eta"])
    return OwnDataFit(what, float(J.min()), float(J.max()), int(J.size), e_t, e_q, e_eta, scale, passed)
