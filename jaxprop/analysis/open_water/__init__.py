"""Open-water (first-quadrant) view of a four-quadrant model, efficiency over all quadrants, momentum theory.

`J = v_a / (n D) = 0.7 pi tan(beta)`, `K_T = T / (rho n^2 D^4) = (pi/8) C_T (J^2 + 0.49 pi^2)`, K_Q likewise with
D^5, `eta_0 = J K_T / (2 pi K_Q)`. Each J is reached by two advance angles, beta (n > 0) and beta + pi (n < 0): the
"double cover" of the seed paper's Fig. 5.
"""

from ._curves import (
    coefficient_scale as coefficient_scale,
    efficiency_from_angle as efficiency_from_angle,
    four_quadrant_efficiency as four_quadrant_efficiency,
    ideal_efficiency as ideal_efficiency,
    momentum_thrust_coefficient as momentum_thrust_coefficient,
    open_water as open_water,
    thrust_loading as thrust_loading,
)
from ._facts import (
    OpenWaterFacts as OpenWaterFacts,
    curve_facts as curve_facts,
    first_zero as first_zero,
    open_water_extension as open_water_extension,
    open_water_facts as open_water_facts,
    open_water_host as open_water_host,
    table_facts as table_facts,
)

__all__ = [
    "OpenWaterFacts",
    "coefficient_scale",
    "curve_facts",
    "efficiency_from_angle",
    "first_zero",
    "four_quadrant_efficiency",
    "ideal_efficiency",
    "momentum_thrust_coefficient",
    "open_water",
    "open_water_extension",
    "open_water_facts",
    "open_water_host",
    "table_facts",
    "thrust_loading",
]
