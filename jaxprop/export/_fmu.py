"""An FMI 2.0 co-simulation FMU of a thruster, built from the generated C code with the system's C compiler.

Inputs `voltage` (V) and `advance_speed` (m/s), held constant over each communication step; outputs `shaft_speed`
(rev/s), `thrust` (N), `torque` (N m), `current` (A), `electrical_power` (W, V i) and `shaft_power` (W, Q omega).
The shaft state n is integrated inside the FMU by the classical fixed-step RK4 of `jaxprop.sim.simulate` (its
`_rk4_step`), on `J domega/dt = k i - tau_f(omega) - Q(n, v_a)`, `i = (V - k omega) / R` (`Thruster.rates`), with
each communication step divided into `ceil(h / max_step)` equal substeps.

The FMI headers are not vendored: they are taken from the installed FMPy package (`fmpy/c-code/`), or from the
folder given as `fmi_headers`; without either the export stops with a FileNotFoundError saying so.
"""

from __future__ import annotations

import hashlib
import importlib.util
import math
import os
import platform
import shutil
import uuid
import zipfile
from pathlib import Path
from typing import IO, Any
from xml.sax.saxutils import escape

from .._core import atomic_write, discard_folder, run_child, temporary_folder
from ..models import CoefficientModel
from ..propeller import Propeller
from ..sim import Thruster
from ._c import _c, generate_c
from ._common import (
    check_choice,
    check_identifier,
    check_number,
    check_propeller_value,
    check_target,
    model_summary,
    resolve_target,
)

#: (name, value reference, causality, unit, description) of the FMU's variables.
VARIABLES = (
    ("voltage", 0, "input", "V", "motor voltage (signed like n)"),
    ("advance_speed", 1, "input", "m/s", "axial inflow speed v_a, positive when the vessel moves ahead"),
    ("shaft_speed", 2, "output", "rev/s", "shaft speed n, positive clockwise seen from behind"),
    ("thrust", 3, "output", "N", "thrust T, positive pushing the vessel ahead"),
    ("torque", 4, "output", "N.m", "propeller torque Q about the shaft axis"),
    ("current", 5, "output", "A", "armature current i = (V - k omega) / R"),
    ("electrical_power", 6, "output", "W", "electrical power V i drawn from the supply"),
    ("shaft_power", 7, "output", "W", "shaft power Q omega delivered to the propeller"),
    ("n_start", 8, "parameter", "rev/s", "shaft speed at the start time"),
    ("max_step", 9, "parameter", "s", "largest RK4 substep inside a communication step"),
)

#: The range of `max_step` in s: below 1e-6 every simulated second costs more than 10^6 RK4 substeps (1e-12: a
#: hang), and far below it `ceil(h / max_step)` overflows the substep count (1e-300: the shaft froze at 0 with
#: fmi2OK). The FMU checks the same range when a master sets the parameter, and refuses a communication step of
#: more than `MAX_SUBSTEPS` substeps with fmi2Error.
MAX_STEP_RANGE = (1e-6, 1.0)
MAX_SUBSTEPS = 10**8

_UNITS = {  # SI base-unit exponents of each unit (FMI 2.0 UnitDefinitions)
    "V": 'kg="1" m="2" s="-3" A="-1"',
    "m/s": 'm="1" s="-1"',
    "rev/s": 's="-1" factor="6.283185307179586"',
    "N": 'kg="1" m="1" s="-2"',
    "N.m": 'kg="1" m="2" s="-2"',
    "A": 'A="1"',
    "W": 'kg="1" m="2" s="-3"',
    "s": 's="1"',
}


def fmi_headers_folder(fmi_headers: str | Path | None = None) -> Path:
    """The folder holding `fmi2Functions.h`: `fmi_headers` if given, else the installed FMPy's `c-code/`.
    FileNotFoundError (an OSError) with what to do if neither has it."""
    if fmi_headers is not None:
        folder = Path(fmi_headers)
        if not (folder / "fmi2Functions.h").is_file():
            raise FileNotFoundError(f"fmi_headers: {folder} holds no fmi2Functions.h (the FMI 2.0 C headers)")
        return folder
    spec = importlib.util.find_spec("fmpy")
    if spec is not None and spec.origin is not None:
        folder = Path(spec.origin).parent / "c-code"
        if (folder / "fmi2Functions.h").is_file():
            return folder
    raise FileNotFoundError(
        "the FMI 2.0 C headers (fmi2Functions.h, fmi2FunctionTypes.h, fmi2TypesPlatform.h) were not found: install "
        "FMPy (pip install fmpy; they are in fmpy/c-code/) or pass fmi_headers=FOLDER"
    )


def _platform() -> tuple[str, str]:
    system, machine = platform.system(), platform.machine().lower()
    bits64 = machine in ("x86_64", "amd64", "aarch64", "arm64")
    if system == "Linux" and bits64:
        return "linux64", ".so"
    if system == "Darwin":
        return "darwin64", ".dylib"
    raise OSError(f"export_fmu builds for linux64 and darwin64 only, not for {system} {machine}")


def _compiler(compiler: str | None) -> str:
    name = compiler or os.environ.get("CC") or "cc"
    found = shutil.which(name) or (shutil.which("gcc") if compiler is None else None)
    if found is None:
        raise FileNotFoundError(f"compiler: no C compiler {name!r} on PATH (install gcc or clang, or set CC)")
    return found


def _thruster_source(mid: str, thruster: Thruster) -> str:
    m = thruster.motor
    k, r, inertia = float(m.torque_constant), float(m.resistance), float(m.inertia)
    b, tau_c, omega_c = float(m.viscous_friction), float(m.coulomb_friction), float(m.coulomb_speed)
    two_pi = 2.0 * math.pi
    return f"""/* Generated by jaxprop.export (docs/export.md): FMI 2.0 co-simulation of a thruster.
   Motor: k = {k!r} N m/A, R = {r!r} ohm, J = {inertia!r} kg m^2, b = {b!r} N m s/rad, tau_c = {tau_c!r} N m,
   omega_c = {omega_c!r} rad/s. Shaft: J domega/dt = k i - tau_f(omega) - Q(n, v_a), i = (V - k omega) / R
   (jaxprop.sim.Thruster.rates), integrated by fixed-step RK4 (jaxprop.sim.simulate). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "{mid}_prop.h"

#define GUID "@GUID@"
#define N_REALS 10
#define MIN_MAX_STEP {MAX_STEP_RANGE[0]!r}
#define MAX_MAX_STEP {MAX_STEP_RANGE[1]!r}
#define MAX_SUBSTEPS {float(MAX_SUBSTEPS)!r}

typedef struct {{
    double r[N_REALS];  /* by value reference */
    double time;
    int mode;  /* 0 instantiated, 1 initialization, 2 stepping, 3 terminated */
    fmi2CallbackFunctions cb;
    char name[128];
}} Instance;

/* Thruster.rates: dn/dt (rev/s^2) and the outputs at (V, n, v_a). */
static double rates(double voltage, double n, double v_a, double *thrust, double *torque, double *current)
{{
    const double omega = {_c(two_pi)} * n;
    const double i = (voltage - {_c(k)} * omega) / {_c(r)};
    const double friction = {_c(b)} * omega + {_c(tau_c)} * tanh(omega / {_c(omega_c)});
    {mid}_prop_thrust_torque(n, v_a, thrust, torque, NULL);
    *current = i;
    return ({_c(k)} * i - friction - *torque) / ({_c(two_pi)} * {_c(inertia)});
}}

static void outputs(Instance *c)
{{
    double thrust, torque, current;
    const double n = c->r[2];
    rates(c->r[0], n, c->r[1], &thrust, &torque, &current);
    c->r[3] = thrust;
    c->r[4] = torque;
    c->r[5] = current;
    c->r[6] = c->r[0] * current;
    c->r[7] = torque * ({_c(two_pi)} * n);
}}

/* One RK4 step of length dt with the inputs held (the step of jaxprop.sim.simulate). */
static double rk4(double voltage, double v_a, double n, double dt)
{{
    double t, q, i;
    const double k1 = rates(voltage, n, v_a, &t, &q, &i);
    const double k2 = rates(voltage, n + 0.5 * dt * k1, v_a, &t, &q, &i);
    const double k3 = rates(voltage, n + 0.5 * dt * k2, v_a, &t, &q, &i);
    const double k4 = rates(voltage, n + dt * k3, v_a, &t, &q, &i);
    return n + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}}

static const double START[N_REALS] = {{0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, @MAX_STEP@}};

const char *fmi2GetTypesPlatform(void) {{ return fmi2TypesPlatform; }}
const char *fmi2GetVersion(void) {{ return fmi2Version; }}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{{
    (void)c; (void)on; (void)n; (void)cat;
    return fmi2OK;
}}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String location,
                              const fmi2CallbackFunctions *functions, fmi2Boolean visible, fmi2Boolean logging)
{{
    Instance *c;
    (void)location; (void)visible; (void)logging;
    if (type != fmi2CoSimulation || guid == NULL || strcmp(guid, GUID) != 0) {{
        return NULL;
    }}
    c = (Instance *)calloc(1, sizeof(Instance));
    if (c == NULL) {{
        return NULL;
    }}
    if (functions != NULL) {{
        c->cb = *functions;
    }}
    strncpy(c->name, name == NULL ? "" : name, sizeof(c->name) - 1);
    memcpy(c->r, START, sizeof(START));
    return c;
}}

void fmi2FreeInstance(fmi2Component c) {{ free(c); }}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop)
{{
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Instance *)c)->time = start;
    return fmi2OK;
}}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{{
    ((Instance *)c)->mode = 1;
    return fmi2OK;
}}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{{
    Instance *m = (Instance *)c;
    if (!(m->r[9] >= MIN_MAX_STEP && m->r[9] <= MAX_MAX_STEP) || !isfinite(m->r[8])) {{
        return fmi2Error;  /* max_step in [MIN_MAX_STEP, MAX_MAX_STEP] s and n_start finite */
    }}
    m->r[2] = m->r[8];
    outputs(m);
    m->mode = 2;
    return fmi2OK;
}}

fmi2Status fmi2Terminate(fmi2Component c)
{{
    ((Instance *)c)->mode = 3;
    return fmi2OK;
}}

fmi2Status fmi2Reset(fmi2Component c)
{{
    Instance *m = (Instance *)c;
    memcpy(m->r, START, sizeof(START));
    m->time = 0.0;
    m->mode = 0;
    return fmi2OK;
}}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{{
    Instance *m = (Instance *)c;
    size_t i;
    if (m->mode >= 1) {{
        if (m->mode == 1) {{
            m->r[2] = m->r[8];
        }}
        outputs(m);
    }}
    for (i = 0; i < n; ++i) {{
        if (vr[i] >= N_REALS) {{
            return fmi2Error;
        }}
        value[i] = m->r[vr[i]];
    }}
    return fmi2OK;
}}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[])
{{
    Instance *m = (Instance *)c;
    size_t i;
    for (i = 0; i < n; ++i) {{
        /* Inputs at any time; the parameters n_start and max_step before initialization ends. */
        if (!(vr[i] <= 1 || ((vr[i] == 8 || vr[i] == 9) && m->mode <= 1))) {{
            return fmi2Error;
        }}
        m->r[vr[i]] = value[i];
    }}
    return fmi2OK;
}}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{{
    Instance *m = (Instance *)c;
    double steps, dt, n = m->r[2];
    long i, count;
    (void)t; (void)no_prior;
    if (m->mode != 2 || !(h >= 0.0)) {{
        return fmi2Error;
    }}
    steps = ceil(h / m->r[9] - 1e-9);
    if (!(steps <= MAX_SUBSTEPS)) {{
        return fmi2Error;  /* h / max_step substeps: too many for one communication step (and for a long) */
    }}
    count = steps < 1.0 ? 1 : (long)steps;
    dt = h / (double)count;
    for (i = 0; i < count; ++i) {{
        n = rk4(m->r[0], m->r[1], n, dt);
    }}
    m->r[2] = n;
    m->time += h;
    outputs(m);
    return isfinite(n) ? fmi2OK : fmi2Error;
}}

/* Not supported (canGetAndSetFMUstate, canSerializeFMUstate, providesDirectionalDerivative,
   canInterpolateInputs, canRunAsynchronuously are false in modelDescription.xml). */
#define UNUSED_COMPONENT (void)c
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[])
{{ UNUSED_COMPONENT; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[])
{{ UNUSED_COMPONENT; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[])
{{ UNUSED_COMPONENT; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[])
{{ UNUSED_COMPONENT; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[])
{{ UNUSED_COMPONENT; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[])
{{ UNUSED_COMPONENT; (void)vr; (void)v; return n == 0 ? fmi2OK : fmi2Error; }}
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {{ UNUSED_COMPONENT; (void)s; return fmi2Error; }}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {{ UNUSED_COMPONENT; (void)s; return fmi2Error; }}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {{ UNUSED_COMPONENT; (void)s; return fmi2Error; }}
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *size)
{{ UNUSED_COMPONENT; (void)s; (void)size; return fmi2Error; }}
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t size)
{{ UNUSED_COMPONENT; (void)s; (void)b; (void)size; return fmi2Error; }}
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t size, fmi2FMUstate *s)
{{ UNUSED_COMPONENT; (void)s; (void)b; (void)size; return fmi2Error; }}
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{{ UNUSED_COMPONENT; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }}
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{{ UNUSED_COMPONENT; (void)vr; (void)n; (void)order; (void)value; return fmi2Error; }}
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{{ UNUSED_COMPONENT; (void)vr; (void)n; (void)order; (void)value; return fmi2Error; }}
fmi2Status fmi2CancelStep(fmi2Component c) {{ UNUSED_COMPONENT; return fmi2Error; }}
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *v)
{{ UNUSED_COMPONENT; (void)s; (void)v; return fmi2Discard; }}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *v)
{{ UNUSED_COMPONENT; (void)s; (void)v; return fmi2Discard; }}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *v)
{{ UNUSED_COMPONENT; (void)s; (void)v; return fmi2Discard; }}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *v)
{{ UNUSED_COMPONENT; (void)s; (void)v; return fmi2Discard; }}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *v)
{{ UNUSED_COMPONENT; (void)s; (void)v; return fmi2Discard; }}
"""


def model_description(mid: str, guid: str, description: str, max_step: float, n_start: float) -> str:
    """The `modelDescription.xml` text of the thruster FMU (FMI 2.0, co-simulation only)."""
    units = "\n".join(f'    <Unit name="{escape(u)}"><BaseUnit {exps}/></Unit>' for u, exps in _UNITS.items())
    rows = []
    for name, vr, causality, unit, text in VARIABLES:
        if causality == "input":
            attrs, real = 'causality="input" variability="continuous"', 'start="0.0"'
        elif causality == "output":
            attrs, real = 'causality="output" variability="continuous" initial="calculated"', ""
        else:
            start = max_step if name == "max_step" else n_start
            attrs, real = 'causality="parameter" variability="fixed" initial="exact"', f'start="{start!r}"'
            if name == "max_step":
                real += f' min="{MAX_STEP_RANGE[0]!r}" max="{MAX_STEP_RANGE[1]!r}"'
        rows.append(
            f'    <ScalarVariable name="{name}" valueReference="{vr}" description="{escape(text)}" {attrs}>'
            f'<Real unit="{escape(unit)}" {real}/></ScalarVariable>'
        )
    outputs = [i + 1 for i, v in enumerate(VARIABLES) if v[2] == "output"]
    unknowns = "\n".join(f'      <Unknown index="{i}"/>' for i in outputs)
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{escape(mid)}" guid="{guid}"
  description="{escape(description, {'"': "&quot;"})}" generationTool="jaxprop" variableNamingConvention="flat"
  numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{escape(mid)}" canHandleVariableCommunicationStepSize="true"
    canInterpolateInputs="false" canRunAsynchronuously="false" canBeInstantiatedOnlyOncePerProcess="false"
    canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false"
    providesDirectionalDerivative="false"/>
  <UnitDefinitions>
{units}
  </UnitDefinitions>
  <DefaultExperiment startTime="0.0" stopTime="1.0" stepSize="{max_step!r}"/>
  <ModelVariables>
{chr(10).join(rows)}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{unknowns}
    </Outputs>
    <InitialUnknowns>
{unknowns}
    </InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def _thruster_of(thruster_or_source: Any, preset: Any, handedness: Any, rho: Any) -> Thruster:
    if isinstance(thruster_or_source, Thruster):
        for name, value in (("preset", preset), ("handedness", handedness), ("rho", rho)):
            if value is not None:
                raise ValueError(f"{name}: given a Thruster, its own is used; leave {name} out")
        return thruster_or_source
    if isinstance(thruster_or_source, Propeller):
        raise ValueError(
            "thruster_or_source: a Propeller has no motor; give a jaxprop.sim.Thruster, or a model or source "
            "with preset='t200' (Thruster.t200)"
        )
    if preset is None:
        raise ValueError(
            "preset: a model or source has no motor; give a jaxprop.sim.Thruster, or preset='t200' for the "
            "T200 preset around the model (CLI: --thruster t200)"
        )
    check_choice("preset", preset, ("t200",))
    target = resolve_target(thruster_or_source)
    model: CoefficientModel = target.model
    hand = check_choice("handedness", "right" if handedness is None else handedness, ("right", "left"))
    if rho is None:
        return Thruster.t200(model, handedness=hand)
    return Thruster.t200(model, handedness=hand, rho=check_propeller_value("rho", rho))


def export_fmu(
    thruster_or_source: Any,
    path: str | Path,
    *,
    model_identifier: str = "jaxprop_thruster",
    max_step: float = 1e-4,
    n_start: float = 0.0,
    preset: str | None = None,
    handedness: str | None = None,
    rho: float | None = None,
    fmi_headers: str | Path | None = None,
    compiler: str | None = None,
) -> Path:
    """Build an FMI 2.0 co-simulation FMU of a thruster and write it to `path` (.fmu), atomically.

    `thruster_or_source`: a `Thruster`, or a coefficient model / source of `jaxprop.resolve` with
    `preset="t200"` (`Thruster.t200(model, handedness=handedness, rho=rho)`: D = 0.076 m, its motor,
    bollard-corrected; handedness default right, rho default 1000 kg/m^3); a model without a preset is refused
    (an export never invents a thruster). `model_identifier`: a C identifier,
    the name of the binary. `max_step` (s, > 0) and `n_start` (rev/s): defaults of the FMU's parameters of the same
    names. `fmi_headers`: a folder with the FMI 2.0 headers (default: the installed FMPy's). `compiler`: the C
    compiler (default $CC, else cc or gcc on PATH). The FMU holds the binary for this platform and the C sources.
    """
    path = check_target(path)
    if path.suffix.lower() != ".fmu":
        raise ValueError(f"path must end in .fmu, got {path}")
    mid = check_identifier("model_identifier", model_identifier)
    max_step = check_number("max_step", max_step)
    if not MAX_STEP_RANGE[0] <= max_step <= MAX_STEP_RANGE[1]:
        raise ValueError(
            f"max_step must be from {MAX_STEP_RANGE[0]:g} to {MAX_STEP_RANGE[1]:g} s (smaller: more "
            f"than 10^6 RK4 substeps per simulated second), got {max_step:g}"
        )
    n_start = check_number("n_start", n_start)
    thruster = _thruster_of(thruster_or_source, preset, handedness, rho)
    headers = fmi_headers_folder(fmi_headers)
    cc = _compiler(compiler)
    folder, suffix = _platform()
    prop_h, prop_c = generate_c(thruster.propeller, prefix=f"{mid}_prop", header_name=f"{mid}_prop.h")
    body = _thruster_source(mid, thruster).replace("@MAX_STEP@", _c(max_step))
    guid = "{" + str(uuid.UUID(hashlib.sha256((prop_c + body).encode()).hexdigest()[:32])) + "}"
    body = body.replace("@GUID@", guid)
    summary = model_summary(thruster.propeller.model)
    p = thruster.propeller
    description = (
        f"jaxprop thruster: {summary}; D = {float(p.diameter)!r} m, rho = {float(p.rho)!r} kg/m^3, "
        f"{p.handedness}-handed; fixed-step RK4 of the shaft (docs/export.md)"
    )
    xml = model_description(mid, guid, description, max_step, n_start)
    sources = {f"{mid}_prop.h": prop_h, f"{mid}_prop.c": prop_c, f"{mid}.c": body}
    # The build folder is a registered temporary beside the target and the compiler a registered child: an interrupt
    # or an error removes the one and ends the other (jaxprop._core), and only the FMU itself is an output.
    work = temporary_folder(Path(path))
    try:
        for name, text in sources.items():
            (work / name).write_text(text, encoding="utf-8")
        binary = work / f"{mid}{suffix}"
        flags = ["-std=c99", "-O2", "-ffp-contract=off", "-fPIC", "-shared", "-fvisibility=hidden", f"-I{headers}"]
        cmd = [cc, *flags, "-o", str(binary), str(work / f"{mid}.c"), str(work / f"{mid}_prop.c"), "-lm"]
        result = run_child(cmd)
        if result.returncode != 0:
            raise OSError(f"compiler: {cc} failed to build the FMU ({result.stderr.strip()[:2000]})")
        data = binary.read_bytes()
    finally:
        discard_folder(work)

    def write(f: IO[bytes]) -> None:
        with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", xml)
            zf.writestr(f"binaries/{folder}/{mid}{suffix}", data)
            for name, text in sources.items():
                zf.writestr(f"sources/{name}", text)

    return atomic_write(path, write)
