"""Thrust maps: lookup tables of the inverse thrust map for embedded controllers, written and read back.

A thrust map tabulates, on a rectangular grid of demanded thrust T (N) and advance speed v_a (m/s), the shaft speed
n (rev/s) with `T(n, v_a) = T` (`jaxprop.propeller.shaft_speed`) and, for a thruster, the steady-state motor voltage V
(V) and current i (A) (`jaxprop.sim.voltage_for_thrust`). A controller looks up n (or V) by bilinear
interpolation. Conventions (docs/conventions.md): T > 0 pushes the vessel ahead, n, V and i are signed (n > 0 is ahead
rotation of a right-handed propeller; V and i are signed like n).

**The origin.** Along v_a = 0 the inverse is `n = sign(T) sqrt(|T| / c)`, not differentiable at T = 0, so bilinear
interpolation in T is least accurate in the cells next to (T, v_a) = (0, 0). With `thrust_axis="sqrt"` the nodes are
uniform in `u = sign(T) sqrt|T|` and the table is interpolated bilinearly in (u, v_a): n is then exactly linear in u
along v_a = 0 (on either side of u = 0, a node when the range is symmetric and the count odd), and the map is
homogeneous of degree 1 in (u, v_a) (`T(l n, l v_a) = l^2 T(n, v_a)`), so the cells at the origin are no worse than the
others. docs/export.md ("Thrust maps") gives measured errors for both axes.

**The stated error.** Every map states, in its metadata (`interpolation_error`), the error of its own bilinear
interpolant, measured against the exact inverse on a sub-grid of every cell (`ERROR_SUBDIVISIONS` parts per side in
the interpolation coordinates: the cell centres, the edge midpoints and the points between): the max abs and rms error
of each table, where the max occurs, and the thrust error `T(n_interp, v_a) - T` of the interpolated shaft speed.

The modules: `_map` (the format, the interpolation and `ThrustMap`), `_build` (the grid and the exact inverse at its
nodes), `_error` (the stated error) and `_files` (writing and reading the files).
"""

from ._build import default_thrust_range as default_thrust_range
from ._files import export_thrust_map as export_thrust_map, read_thrust_map as read_thrust_map
from ._map import THRUST_MAP_FORMAT as THRUST_MAP_FORMAT, ThrustMap as ThrustMap

__all__ = ["THRUST_MAP_FORMAT", "ThrustMap", "default_thrust_range", "export_thrust_map", "read_thrust_map"]
