"""The inverse thrust map: the shaft speed, and the steady-state motor voltage, that give a demanded thrust.

Conventions (docs/conventions.md): n in rev/s (signed), v_a in m/s, T in N, voltage V in V and current i in A signed
like n, powers in W. The facts used here are those of docs/derivations.md, "Inverse thrust map" and "Monotonicity
criterion":

* `T(n, v_a)` is strictly increasing in the section speed `x = s 0.7 pi D n` (s = +1 right-handed, -1 left-handed)
  wherever `g(beta) = 2 C_T cos(beta) - C_T'(beta) sin(beta) > 0`, with `g(0) = 2 C_T(0) > 0` and
  `g(pi) = -2 C_T(pi) > 0`, so `n -> T(n, v_a)` is a bijection of the real line and `T(n, v_a) = T*` has exactly one
  root. A model with `g < 0` somewhere (every Wageningen series) is refused: some demands have several roots.
* Derivatives by the implicit function theorem: `dn/dT* = 1 / (dT/dn)`, `dn/dv_a = -(dT/dv_a) / (dT/dn)` and,
  for the propeller's parameters theta, `dn/dtheta = -(dT/dtheta) / (dT/dn)` (a custom JVP: nothing is
  differentiated through the table or the iterations, and higher derivatives follow by differentiating the rule).

**The inverse by homogeneity** (the method for every concrete model). With `tau = T* / (0.5 rho A)`,
`w = sign(tau) sqrt|tau|` and the section velocity `(x, y) = r (cos beta, sin beta)`, `y = v_a`, the root satisfies
`y = r sin(beta)` and `w = r sigma(beta)`, `sigma = sign(C_T) sqrt|C_T|`: the point `(y, w)` is homogeneous of degree
1 in the operating point, and its direction depends on beta only. For a monotone model that direction turns
monotonically with n at fixed v_a, so the direction of `(y, w)` determines beta, and `x = rho_1 Z` with
`rho_1 = |y| + |w|` and Z the section speed on the diamond `|y| + |w| = 1`. The direction is measured by the angle
coordinate `p = 1 + w / rho_1` for y >= 0, `3 - w / rho_1` for y < 0 (p in [0, 4], increasing with n; p = 0 and 4
are the astern bollard, 2 the ahead bollard, 1 and 3 zero thrust at speed), a division instead of an atan2 (which
costs 10x more on XLA:CPU). Z(p) is smooth between the integers (x(y, tau) is smooth and tau = +-w^2 on each side).
`InverseMap` tabulates Z as a piecewise cubic Hermite interpolant with the exact slopes
`dx/dp = (-F_y dy/dp + 2 |w| dw/dp) / F_x` (F = r^2 C_T): 2048 uniform cells in p (the integers are cell
boundaries), each cut into equal segments such that beta changes by at most 0.1 deg over every segment (the need is
read from 65536 samples uniform in beta). Where g is small (1e-4 in several fits) beta changes fast with p, and
those cells get up to a thousand segments; a uniform grid in p alone would not resolve them. Lookup: one gather of
the cell's (first segment, count), four of the cubic's coefficients, no search. The nodes are found by bisection in
beta and two Newton steps onto their exact p. Then one Newton step on `F(x, y) = tau` with the forward-mode slope
squares the table's error. Measured over the (T, v_a) plane for all 27 bundled fits (L and harmonic-4, errors
relative to the thrust terms as in tests/test_inverse.py): the table alone is within 2.2e-11 (float64) and 7.3e-7
(float32), with the Newton step within 6.6e-16 and 2.7e-7. Cost (benchmarks/inverse_bench.py, 10^6 points, XLA:CPU):
about 3 forward thrust evaluations for the lookup (a sqrt, a division, five gathers, and XLA materialises the
intermediates between them) plus about 2 for the Newton step; the forward map itself is memory-bound at 2-3 ns per
point. A map holds 8200 to 41100 segments (32 bytes each; the fits with g ~ 1e-4 need the most) and takes 0.03 to
0.1 s to build, after a first compilation of 1 to 3 s per model kind (plus the monotonicity check of the model).

**The iterative solver** (models traced under `eqx.filter_jit` or `vmap` over models, where a table of
model-dependent size cannot be built):

* Homogeneity of degree 2 gives the start and the bracket in closed form. At x = 0 the thrust is
  `F0 = v_a^2 C_T(+-90 deg)` (times `0.5 rho A`), so the sign of the root is the sign of `T* - T(0, v_a)`; the
  parabola through `(0, F0)` with the slope `F0' = -v_a C_T'(+-90 deg)` and the curvature of the far field
  (`C_T(0) x^2` ahead, `C_T(180 deg) x^2` astern) is exact at v_a = 0 (`n = sign(T) sqrt(|T| / (0.5 rho A k^2
  |C_T(0 or 180 deg)|))`, k = 0.7 pi D) and at `T* = T(0, v_a)` (n = 0). Its root starts the iteration.
* Each step solves the same kind of parabola at the current point (the slope `dT/dx` from one forward-mode
  evaluation, the far-field curvature): a Newton step to first order, and bounded by `sqrt(|residual| / |C_T|)` where
  the slope is small (near an inflection of T(n), where the fitted models keep g just above 0, a plain Newton step
  would jump far). The root stays bracketed (`T(x) - T*` changes sign across `[lo, hi]`); a step that leaves the
  bracket is replaced by bisection.

**The origin** (T* = v_a = 0). The root is n = 0, where `dT/dn = 0`: along v_a = 0, n ~ sign(T*) sqrt|T*|, so
`dn/dT*` is unbounded there (+inf from both sides). jaxprop returns the value n = 0 and, **by convention, zero
derivatives** wherever `dT/dn` is exactly 0 at the root: at T* = v_a = 0, and inside the origin disk of
docs/conventions.md ("The origin"), where T is identically 0 (|T*| below about `0.5 rho A sqrt(tiny) |C_T|`: 1e-154
in float64, 1e-19 in float32, times the propeller's `0.5 rho A`). This matches the propeller's own convention (all
derivatives of T are 0 there) and keeps a gradient finite; just outside, the derivative is the true
`1 / (dT/dn)`, finite and growing like `|T*|^(-1/2)` (e.g. `dn/dT*` = 1.69e4 rev/s/N at T* = 1e-8 N, v_a = 0 for
the paper's L-model with D = 0.1 m). A controller that needs a bounded slope near zero thrust should regularise its
demand.

**Refusal.** Before solving, the propeller's model is checked (once per distinct model, cached): `g(beta) >= 0` for all
beta by `jaxprop.models.monotonicity` (14400 angles refined by Newton steps). A model with `g < 0` somewhere
raises a ValueError naming the model and the angle. This runs on the host whenever the model's parameters are
concrete, which includes `jax.jit(lambda T, v: shaft_speed(prop, T, v))` (checked once, at tracing). When the model
itself is traced (passed through `eqx.filter_jit`, `vmap` over models, `grad` with respect to its parameters), the
check runs inside the computation on 3600 angles (0.1 deg) and a violation raises equinox's runtime error
(`eqx.error_if`) with the same message but no angle; a dip of g below 0 narrower than 0.1 deg could pass it.
Origin smoothing (`Propeller(..., origin_radius > 0)`) is refused: it breaks homogeneity, and monotonicity in general
(docs/derivations.md, "Homogeneity and the origin").
"""

from ._base import AbstractInverseMap as AbstractInverseMap
from ._check import check_invertible as check_invertible
from ._shaft_speed import shaft_speed as shaft_speed
from ._solver import IterativeInverse as IterativeInverse, direction_constants as direction_constants
from ._table import (
    MAX_SEGMENTS_PER_CELL as MAX_SEGMENTS_PER_CELL,
    InverseMap as InverseMap,
    clear_map_cache as clear_map_cache,
    inverse_map as inverse_map,
)

__all__ = [
    "MAX_SEGMENTS_PER_CELL",
    "AbstractInverseMap",
    "InverseMap",
    "IterativeInverse",
    "check_invertible",
    "clear_map_cache",
    "direction_constants",
    "inverse_map",
    "shaft_speed",
]
