"""C99 code generation: thrust and torque (and their derivatives) of a propeller, dependency-free (libm only).

The generated functions mirror the single-pass forms of the JAX code operation by operation, so that they agree with
`Propeller.thrust_torque` to rounding:

* a model with a second-harmonic lift and drag (`CoefficientModel.sinusoidal_form`: the H- and L-models): their
  single-pass form (one reciprocal square root, the double angle by identities);
* any other model with an exact Fourier series (`CoefficientModel.fourier_series`: O-, harmonic, scaled and
  asymmetric-scaled models of them): `CoefficientModel.scaled_coefficients` through `polar_unit` and the
  angle-addition harmonics of `jaxprop.models.angle_harmonics` (the same dependency tree of complex products; the
  JAX kernel itself now sums the series by Clenshaw's recurrence, equal to rounding), with the series computed once
  here.

The generator asks the model, not its class: a new model kind with an exact Fourier series exports as it is.

No branch on the sign of n: the only conditionals are the origin disk `r^2 <= sqrt(DBL_MIN)` (T, Q and every
derivative 0 there, docs/conventions.md, "The origin") and the rescaling where `r^2` overflows, as in JAX.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from .._core import BLADE_SPEED_FACTOR, TORQUE_ARM, Handedness, atomic_write_text, check_handedness, rotation_sign
from ..models import CoefficientModel
from ._common import check_identifier, check_number, check_propeller_value, check_target, model_summary, resolve_target


def _c(x: float) -> str:
    """A C double literal that reads back as the same float64."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"cannot write the non-finite number {x!r} into C code")
    text = repr(x)
    return text if any(ch in text for ch in ".en") else text + ".0"


def _kernel(model: CoefficientModel) -> tuple[str, tuple[Any, ...]]:
    """What the model says it is: ("sinusoidal", its constants) or ("fourier", its exact series); else refused."""
    form = model.sinusoidal_form()
    if form is not None:
        return "sinusoidal", form
    series = model.fourier_series()
    if series is not None:
        return "fourier", series
    raise ValueError(
        f"model_or_source: C code is generated for models with an exact Fourier series (L, H, harmonic, O and their "
        f"scaled forms), not for a {type(model).__name__} (export its Fourier projection with format 'fourier' and "
        "read it back with jaxprop.data.read_fourier_table first)"
    )


def _array(name: str, values: np.ndarray) -> str:
    body = ", ".join(_c(v) for v in values)
    return f"static const double {name}[{values.size}] = {{{body}}};\n"


def _split_table(order: int) -> list[int]:
    """`p[k]`: harmonic k is the complex product of harmonics p and k - p (as `jaxprop.models.angle_harmonics`)."""
    out = [0, 0]
    for k in range(2, order + 1):
        out.append(k // 2 if k % 2 == 0 else 1 << (k.bit_length() - 1))
    return out


def _fourier_code(p: str, a_t, b_t, a_q, b_q) -> str:
    """Static arrays and the series function: `(C_T, C_Q)` and `(dC_T/dbeta, dC_Q/dbeta)` at `(cos, sin)`."""
    a_t, b_t, a_q, b_q = (np.asarray(v, dtype=float) for v in (a_t, b_t, a_q, b_q))
    order = a_t.size - 1
    k = np.arange(order + 1, dtype=float)
    code = "".join(
        _array(f"{p}_{name}", values)
        for name, values in (
            ("a_t", a_t),
            ("b_t", b_t),
            ("a_q", a_q),
            ("b_q", b_q),
            ("da_t", k * b_t),
            ("db_t", -k * a_t),
            ("da_q", k * b_q),
            ("db_q", -k * a_q),
        )
    )
    split = ", ".join(str(x) for x in _split_table(max(order, 1)))
    code += f"static const int {p}_split[{max(order, 1) + 1}] = {{{split}}};\n\n"
    code += f"""/* Fourier series and their slopes in beta from (cos beta, sin beta): harmonics by complex products
   along a chain of length log2(K), summed as sum = sum + a_k cos(k beta) + b_k sin(k beta) (FourierModel). */
static void {p}_series(double c, double s, double *c_t, double *c_q, double *dc_t, double *dc_q)
{{
    double ck[{order + 2}], sk[{order + 2}];
    double t = {p}_a_t[0], q = {p}_a_q[0], dt = {p}_da_t[0], dq = {p}_da_q[0];
    int k;
    ck[1] = c;
    sk[1] = s;
    for (k = 2; k <= {order}; ++k) {{
        const int i = {p}_split[k], j = k - {p}_split[k];
        ck[k] = ck[i] * ck[j] - sk[i] * sk[j];
        sk[k] = sk[i] * ck[j] + ck[i] * sk[j];
    }}
    for (k = 1; k <= {order}; ++k) {{
        t = t + {p}_a_t[k] * ck[k] + {p}_b_t[k] * sk[k];
        q = q + {p}_a_q[k] * ck[k] + {p}_b_q[k] * sk[k];
        dt = dt + {p}_da_t[k] * ck[k] + {p}_db_t[k] * sk[k];
        dq = dq + {p}_da_q[k] * ck[k] + {p}_db_q[k] * sk[k];
    }}
    *c_t = t;
    *c_q = q;
    *dc_t = dt;
    *dc_q = dq;
}}

"""
    return code


_GRADIENT = """    /* d(r^2 C)/dx = 2 x C - y C'(beta), d(r^2 C)/dy = 2 y C + x C'(beta); 0 inside the origin disk. */
    g[0] = inside ? 0.0 : 2.0 * x * ct - y * dct;
    g[1] = inside ? 0.0 : 2.0 * y * ct + x * dct;
    g[2] = inside ? 0.0 : 2.0 * x * cq - y * dcq;
    g[3] = inside ? 0.0 : 2.0 * y * cq + x * dcq;
"""


def _scaled_code(p: str, kernel: tuple[str, tuple[Any, ...]]) -> str:
    """`{p}_scaled(x, y, a, g)`: `a = (r^2 C_T, r^2 C_Q)` at the section velocity (x, y) and
    `g = (d a_T/dx, d a_T/dy, d a_Q/dx, d a_Q/dy)`."""
    head = f"static void {p}_scaled(double x, double y, double a[2], double g[4])\n{{\n"
    common = """    const double r2 = x * x + y * y;
    const int inside = r2 <= sqrt(DBL_MIN);
"""
    kind, values = kernel
    if kind == "sinusoidal":
        consts = dict(zip(("l_c", "l_s", "d_0", "d_c", "d_s"), (float(v) for v in values), strict=True))
        decl = "".join(f"    const double {k} = {_c(v)};\n" for k, v in consts.items())
        return (
            head
            + decl
            + common
            + f"""    /* Where r^2 overflows, (x, y) scaled by 2^-520 give the direction (scaled_components). */
    const double kk = isinf(r2) ? {_c(2.0**-520)} : 1.0;
    const double u = kk * x, v = kk * y;
    const double inv_r = inside ? 0.0 : kk / sqrt(inside ? 1.0 : u * u + v * v);
    const double c = x * inv_r, s = y * inv_r;
    const double cos_2b = c * c - s * s, sin_2b = 2.0 * c * s;
    const double c_l = l_c * cos_2b - l_s * sin_2b;
    const double c_d = d_0 - (d_c * cos_2b + d_s * sin_2b);
    const double dc_l = -2.0 * l_c * sin_2b - 2.0 * l_s * cos_2b;
    const double dc_d = 2.0 * d_c * sin_2b - 2.0 * d_s * cos_2b;
    const double ct = c_l * c - c_d * s;
    const double cq = (c_l * s + c_d * c) * {_c(1.0 / TORQUE_ARM)};
    const double dct = dc_l * c - c_l * s - dc_d * s - c_d * c;
    const double dcq = (dc_l * s + c_l * c + dc_d * c - c_d * s) * {_c(1.0 / TORQUE_ARM)};
    a[0] = r2 * ct;
    a[1] = r2 * cq;
"""
            + _GRADIENT
            + "}\n\n"
        )
    a_t, b_t, a_q, b_q = (np.asarray(v, dtype=float) for v in values)
    return (
        _fourier_code(p, a_t, b_t, a_q, b_q)
        + head
        + common
        + f"""    /* CoefficientModel.scaled_coefficients through kinematics.polar_unit (beta := 0 inside the disk). */
    const double kk = isinf(r2) ? {_c(2.0**-520)} : 1.0;
    const double u = kk * x, v = kk * y;
    const double inv_rho = 1.0 / sqrt(inside ? 1.0 : u * u + v * v);
    const double c = inside ? 1.0 : u * inv_rho, s = inside ? 0.0 : v * inv_rho;
    const double w = inside ? 0.0 : r2;
    double ct, cq, dct, dcq;
    {p}_series(c, s, &ct, &cq, &dct, &dcq);
    a[0] = (isinf(w) && ct == 0.0) ? 0.0 : w * ct;
    a[1] = (isinf(w) && cq == 0.0) ? 0.0 : w * cq;
"""
        + _GRADIENT
        + "}\n\n"
    )


def _propeller_parameters(target, diameter, rho, handedness, origin_radius) -> tuple[float, float, Handedness, float]:
    prop = target.propeller
    if prop is not None:
        for name, value in (
            ("diameter", diameter),
            ("rho", rho),
            ("handedness", handedness),
            ("origin_radius", origin_radius),
        ):
            if value is not None:
                raise ValueError(f"{name}: given a {target.label}, its propeller sets the {name}; leave it out")
        # The propeller's own values, checked like given ones (a Propeller of D = 1e308 would overflow D^5).
        return (
            check_propeller_value("diameter", float(prop.diameter)),
            check_propeller_value("rho", float(prop.rho)),
            prop.handedness,
            float(prop.origin_radius),
        )
    if diameter is None:
        raise ValueError("diameter: a coefficient model needs the propeller diameter in m (e.g. diameter=0.076)")
    diameter = check_propeller_value("diameter", diameter)
    rho = check_propeller_value("rho", 1025.0 if rho is None else rho)
    handedness = check_handedness("right" if handedness is None else handedness)
    origin_radius = check_number("origin_radius", 0.0 if origin_radius is None else origin_radius, 0.0)
    return diameter, rho, handedness, origin_radius


def generate_c(
    model_or_source: Any,
    *,
    prefix: str = "jaxprop_propeller",
    header_name: str | None = None,
    diameter: float | None = None,
    rho: float | None = None,
    handedness: str | None = None,
    origin_radius: float | None = None,
) -> tuple[str, str]:
    """`(header, source)`: C99 text computing T (N) and Q (N m) at (n in rev/s, v_a in m/s) for the given propeller.

    `model_or_source`: a `Propeller` or `Thruster` (diameter, density, handedness and origin smoothing from it) or a
    coefficient model / source of `jaxprop.resolve` with `diameter` (m), `rho` (kg/m^3, default 1025),
    `handedness` (default "right"), `origin_radius` (m/s, default 0). `prefix`: the C identifier that starts every
    public name. `header_name`: the name the source includes (default `prefix + ".h"`).

    The functions: `<prefix>_thrust_torque(n, v_a, &T, &Q, grad)` with `grad` NULL or `double[4]` receiving
    `dT/dn, dT/dv_a, dQ/dn, dQ/dv_a`, and `<prefix>_thrust_torque_array(count, n, v_a, T, Q, grad)` over arrays
    (grad NULL or `4 count` doubles, row-major per point).
    """
    prefix = check_identifier("prefix", prefix)
    target = resolve_target(model_or_source)
    diameter, rho, handedness, origin_radius = _propeller_parameters(target, diameter, rho, handedness, origin_radius)
    kernel = _kernel(target.model)
    header_name = header_name or f"{prefix}.h"
    sign = rotation_sign(handedness)
    scale0 = 0.5 * rho * (0.25 * math.pi * diameter**2)
    guard = prefix.upper() + "_H"
    summary = model_summary(target.model)
    header = f"""/* Generated by jaxprop.export (docs/export.md): thrust and torque of a propeller in four quadrants.
 * Model: {summary}.
 * Propeller: D = {diameter!r} m, rho = {rho!r} kg/m^3, {handedness}-handed,
 * origin smoothing radius {origin_radius!r} m/s.
 * Conventions (docs/conventions.md): n in rev/s, positive clockwise seen from behind; v_a in m/s, positive when the
 * vessel moves ahead; T in N, positive pushing ahead; Q in N m about the shaft axis (shaft power 2 pi n Q).
 * C99, no dependency but libm. T, Q and their derivatives are 0 at n = v_a = 0 and finite everywhere else.
 */
#ifndef {guard}
#define {guard}

#include <stddef.h>

#define {prefix.upper()}_DIAMETER {_c(diameter)}
#define {prefix.upper()}_RHO {_c(rho)}
#define {prefix.upper()}_ROTATION_SIGN {_c(sign)}

#ifdef __cplusplus
extern "C" {{
#endif

/* T (N) and Q (N m) at shaft speed n (rev/s) and advance speed v_a (m/s). grad: NULL, or 4 doubles receiving
   dT/dn (N s), dT/dv_a (N s/m), dQ/dn (N m s), dQ/dv_a (N s). */
void {prefix}_thrust_torque(double n, double v_a, double *thrust, double *torque, double *grad);

/* The same over count points; grad: NULL or 4 count doubles (the 4 derivatives of each point in turn). */
void {prefix}_thrust_torque_array(size_t count, const double *n, const double *v_a, double *thrust, double *torque,
                                  double *grad);

#ifdef __cplusplus
}}
#endif

#endif
"""
    p = f"{prefix}_m"
    scaled = _scaled_code(p, kernel)
    if origin_radius > 0:
        e2 = origin_radius**2
        smoothing = f"""    /* Origin smoothing (Propeller origin_radius): scale r^2 / (r^2 + eps^2), 1 where r^2
       overflows (the JAX form gives inf / inf = NaN there). */
    const double r2 = x * x + y * y;
    const double den = r2 + {_c(e2)};
    const double scale = isinf(r2) ? {_c(scale0)} : {_c(scale0)} * r2 / den;
    const double ds = {_c(scale0)} * 2.0 * {_c(e2)} / (den * den);
    const double dsx = ds * x, dsy = ds * y;
"""
    else:
        smoothing = f"""    const double scale = {_c(scale0)};
    const double dsx = 0.0, dsy = 0.0;
"""
    source = f"""/* Generated by jaxprop.export (docs/export.md). Model: {summary}. */
#include <float.h>
#include <math.h>

#include "{header_name}"

{scaled}void {prefix}_thrust_torque(double n, double v_a, double *thrust, double *torque, double *grad)
{{
    /* Section velocity (x, y) = (s 0.7 pi n D, v_a), s = {_c(sign)} ({handedness}-handed): beta = atan2(y, x). */
    const double dx_dn = {_c(sign)} * ({_c(BLADE_SPEED_FACTOR)} * {_c(diameter)});
    const double x = {_c(sign)} * ({_c(BLADE_SPEED_FACTOR)} * n * {_c(diameter)});
    const double y = v_a;
    double a[2], g[4];
{smoothing}    {p}_scaled(x, y, a, g);
    /* T = 0.5 rho A r^2 C_T, Q = s 0.5 rho A D r^2 C_Q (docs/conventions.md). */
    *thrust = scale * a[0];
    *torque = {_c(sign)} * scale * {_c(diameter)} * a[1];
    if (grad != NULL) {{
        const double tx = scale * g[0] + dsx * a[0], ty = scale * g[1] + dsy * a[0];
        const double qx = {_c(sign * diameter)} * (scale * g[2] + dsx * a[1]);
        const double qy = {_c(sign * diameter)} * (scale * g[3] + dsy * a[1]);
        grad[0] = tx * dx_dn;
        grad[1] = ty;
        grad[2] = qx * dx_dn;
        grad[3] = qy;
    }}
}}

void {prefix}_thrust_torque_array(size_t count, const double *n, const double *v_a, double *thrust, double *torque,
                                  double *grad)
{{
    size_t i;
    for (i = 0; i < count; ++i) {{
        {prefix}_thrust_torque(n[i], v_a[i], thrust + i, torque + i, grad == NULL ? NULL : grad + 4 * i);
    }}
}}
"""
    return header, source


def export_c(
    model_or_source: Any,
    path: str | Path,
    *,
    prefix: str | None = None,
    diameter: float | None = None,
    rho: float | None = None,
    handedness: str | None = None,
    origin_radius: float | None = None,
) -> Path:
    """Write the C99 source `path` (.c) and its header beside it (same name, .h); see `generate_c`. `prefix`
    defaults to the file's stem when that is a C identifier, else `jaxprop_propeller`. Returns the source's path."""
    path = check_target(path)
    if path.suffix != ".c":
        raise ValueError(f"path must name the C source file, ending in .c, got {path}")
    header_path = check_target(path.with_suffix(".h"), "header path")
    if prefix is None:
        prefix = path.stem if check_identifier_ok(path.stem) else "jaxprop_propeller"
    header, source = generate_c(
        model_or_source,
        prefix=prefix,
        header_name=header_path.name,
        diameter=diameter,
        rho=rho,
        handedness=handedness,
        origin_radius=origin_radius,
    )
    atomic_write_text(header_path, header)
    return atomic_write_text(path, source)


def check_identifier_ok(text: str) -> bool:
    """True if `text` is a usable C identifier (see `check_identifier`)."""
    try:
        check_identifier("prefix", text)
    except ValueError:
        return False
    return True
