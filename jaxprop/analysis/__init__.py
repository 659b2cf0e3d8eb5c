"""What one asks of a model or a propeller: open-water curves and their facts, smoothness and monotonicity checks,
batch evaluation over grids (optionally sharded over devices and processes), and the bollard correction of a
reference model to measured pulls.
"""

from .._core import text_progress
from ._bollard import BollardFit, fit_bollard
from ._grid import GridBlock, beta_va_points, evaluate, evaluate_block, evaluate_grid, summary
from ._grid_files import GridEstimate, GridFile, GridPart, estimate_grid, grid_axis, write_block, write_grid
from ._grid_kernel import QUANTITIES, grid_chunk
from ._open_water_curves import (
    coefficient_scale,
    efficiency_from_angle,
    four_quadrant_efficiency,
    ideal_efficiency,
    momentum_thrust_coefficient,
    open_water,
    thrust_loading,
)
from ._open_water_facts import (
    OpenWaterFacts,
    curve_facts,
    first_zero,
    open_water_extension,
    open_water_facts,
    open_water_host,
    table_facts,
)
from ._sharding import (
    AXIS,
    Block,
    block,
    check_mesh,
    device_mesh,
    gather,
    gather_rows,
    pad_rows,
    process_stack,
    put_rows,
    replicate,
)
from ._smoothness import check, grid_monotonicity, smoothed_monotonicity, smoothness
from ._smoothness_reports import CheckReport, Envelope, GridMonotonicityReport, SmoothnessReport

__all__ = [
    "AXIS",
    "QUANTITIES",
    "Block",
    "BollardFit",
    "CheckReport",
    "Envelope",
    "GridBlock",
    "GridEstimate",
    "GridFile",
    "GridMonotonicityReport",
    "GridPart",
    "OpenWaterFacts",
    "SmoothnessReport",
    "beta_va_points",
    "block",
    "check",
    "check_mesh",
    "coefficient_scale",
    "curve_facts",
    "device_mesh",
    "efficiency_from_angle",
    "estimate_grid",
    "evaluate",
    "evaluate_block",
    "evaluate_grid",
    "first_zero",
    "fit_bollard",
    "four_quadrant_efficiency",
    "gather",
    "gather_rows",
    "grid_axis",
    "grid_chunk",
    "grid_monotonicity",
    "ideal_efficiency",
    "momentum_thrust_coefficient",
    "open_water",
    "open_water_extension",
    "open_water_facts",
    "open_water_host",
    "pad_rows",
    "process_stack",
    "put_rows",
    "replicate",
    "smoothed_monotonicity",
    "smoothness",
    "summary",
    "table_facts",
    "text_progress",
    "thrust_loading",
    "write_block",
    "write_grid",
]
