"""The one role of the family `jaxprop.propeller.inverse`: an inverse map, one way of solving `T(n, v_a) = T*` for n
for one propeller (`AbstractInverseMap`). The alternatives are the table (`InverseMap`, built once for a concrete
model) and the iterative solver (`IterativeInverse`, what a traced model needs); `shaft_speed` takes either, or a
Propeller and picks one (`jaxprop.propeller.inverse` docstring).
"""

from __future__ import annotations

import abc

import equinox as eqx

from ..._core import Array
from .._propeller import Propeller


class AbstractInverseMap(eqx.Module):
    """An inverse thrust map of one propeller, as `shaft_speed` uses it: in the section speed `x = s 0.7 pi D n`
    (m/s) and the normalised thrust `tau = T / (0.5 rho A)` (m^2/s^2), the root x of `r^2 C_T(beta) = tau` at the
    axial component `y = v_a` (m/s). `shaft_speed` scales x back to n and adds the derivatives (implicit function
    theorem: only `propeller`'s parameters carry them, whatever the map holds besides).

    A concrete map (final) has the field `propeller` and the method `section_speed`.
    """

    propeller: eqx.AbstractVar[Propeller]

    @abc.abstractmethod
    def section_speed(self, tau: Array, y: Array) -> Array:
        """The section speed x (m/s) with `r^2 C_T(beta) = tau` at `y = v_a` (broadcast together, one dtype)."""
