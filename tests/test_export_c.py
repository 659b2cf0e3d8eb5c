"""Generated C99 code (jaxprop.export.export_c) against the JAX propeller: values, gradients, origin, overflow."""

import ctypes
import shutil
import subprocess

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop import export as ex
from jaxprop.sim import Thruster

GCC = shutil.which("gcc")
pytestmark = pytest.mark.skipif(GCC is None, reason="gcc is not installed: the generated C code cannot be compiled")
DOUBLE_P = ctypes.POINTER(ctypes.c_double)
D, RHO = 0.076, 1000.0


@pytest.fixture(scope="module")
def propellers(models):
    """One propeller per supported model kind, both handednesses, one with origin smoothing, one from a thruster."""
    o, lm = models["O"], models["L"]
    harmonic = jp.HarmonicModel(
        a=[0.02, 0.01, 0.45, -0.03],
        b=[0.0, 0.02, 0.2, 0.01],
        zr=[0.5, 0.05, -0.3, 0.02],
        zi=[0.0, 0.03, 0.1, 0.0],
        pitch_angle=0.4,
    )
    return {
        "l_right": jp.Propeller(lm, D, RHO),
        "l_left": jp.Propeller(lm, D, RHO, "left"),
        "h": jp.Propeller(models["H"], D, RHO),
        "o_right": jp.Propeller(o, D, RHO),
        "o_left": jp.Propeller(o, D, RHO, "left"),
        "harmonic": jp.Propeller(harmonic, D, RHO, "left"),
        "scaled_o": jp.Propeller(jp.ScaledModel(jp.ScaledModel(o, 1.1, 0.9), 0.8, 1.3), D, RHO),
        "smoothed": jp.Propeller(lm, D, RHO, origin_radius=0.05),
        "t200": Thruster.t200(lm).propeller,
        # Ahead and astern factors blended by cos(beta): written as the Fourier series it exactly is.
        "t200_astern": Thruster.t200(harmonic, astern=True).propeller,
    }


@pytest.fixture(scope="module")
def library(propellers, tmp_path_factory):
    """Every generated source compiled once with -std=c99 -Wall -Werror (-Wextra -pedantic too) into one library."""
    folder = tmp_path_factory.mktemp("c")
    sources = [str(ex.export_c(prop, folder / f"p_{name}.c")) for name, prop in propellers.items()]
    lib = folder / "libprops.so"
    cmd = [
        GCC,
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-pedantic",
        "-Werror",
        "-O2",
        "-shared",
        "-fPIC",
        "-o",
        str(lib),
        *sources,
        "-lm",
    ]
    result = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    return ctypes.CDLL(str(lib))


def call_c(library, name, n, v_a):
    f = getattr(library, f"p_{name}_thrust_torque_array")
    f.argtypes = [ctypes.c_size_t, DOUBLE_P, DOUBLE_P, DOUBLE_P, DOUBLE_P, DOUBLE_P]
    f.restype = None
    n, v_a = np.ascontiguousarray(n, dtype=float), np.ascontiguousarray(v_a, dtype=float)
    thrust, torque, grad = np.empty(n.size), np.empty(n.size), np.empty((n.size, 4))
    f(n.size, *(a.ctypes.data_as(DOUBLE_P) for a in (n, v_a, thrust, torque, grad)))
    return thrust, torque, grad.reshape(n.size, 2, 2)


def jax_reference(prop, n, v_a):
    def tq(x):
        return jnp.stack(prop.thrust_torque(x[0], x[1]))

    x = jnp.stack([jnp.asarray(n), jnp.asarray(v_a)], axis=1)
    values = np.asarray(jax.jit(jax.vmap(tq))(x))
    jac = np.asarray(jax.jit(jax.vmap(jax.jacrev(tq)))(x))
    return values[:, 0], values[:, 1], jac


def magnitudes(prop, n, v_a):
    """Natural scales at each point: `0.5 rho A r^2 max|C|` for T (times D for Q), and for the derivatives
    `0.5 rho A 2 r (max|C| + max|C'|)` times dx/dn or 1. Differences are measured relative to these, since T and Q
    cross zero (a pointwise relative error is undefined there)."""
    beta = np.linspace(0, 2 * np.pi, 721)
    c_t, c_q = (np.asarray(c) for c in prop.model.coefficients(beta))
    bound_t = np.max(np.abs(c_t)) + np.max(np.abs(np.gradient(c_t, beta)))
    bound_q = np.max(np.abs(c_q)) + np.max(np.abs(np.gradient(c_q, beta)))
    dx_dn = 0.7 * np.pi * D
    r = np.hypot(dx_dn * n, v_a)
    half = 0.5 * RHO * np.pi * D**2 / 4
    values = (half * r**2 * bound_t, half * D * r**2 * bound_q)
    g_t, g_q = 2 * half * r * bound_t, 2 * half * D * r * bound_q
    grads = np.stack([np.stack([g_t * dx_dn, g_t], axis=1), np.stack([g_q * dx_dn, g_q], axis=1)], axis=1)
    return values, grads


@pytest.mark.parametrize(
    "name", ["l_right", "l_left", "h", "o_right", "o_left", "harmonic", "scaled_o", "smoothed", "t200", "t200_astern"]
)
def test_c_agrees_with_jax(propellers, library, name):
    prop = propellers[name]
    rng = np.random.default_rng(len(name))
    n = rng.uniform(-60.0, 60.0, 10_000)
    v_a = rng.uniform(-4.0, 4.0, 10_000)
    n[:50], v_a[50:100] = 0.0, 0.0  # the axes: n = 0 and bollard, both signs of the other
    thrust, torque, grad = call_c(library, name, n, v_a)
    t_ref, q_ref, jac = jax_reference(prop, n, v_a)
    (scale_t, scale_q), scale_g = magnitudes(prop, n, v_a)
    assert np.max(np.abs(thrust - t_ref) / scale_t) <= 1e-12
    assert np.max(np.abs(torque - q_ref) / scale_q) <= 1e-12
    assert np.max(np.abs(grad - jac) / scale_g) <= 1e-12
    # Signs: every point where JAX's thrust is clearly nonzero has the same sign in C.
    clear = np.abs(t_ref) > 1e-9 * scale_t
    assert np.array_equal(np.sign(thrust[clear]), np.sign(t_ref[clear]))


@pytest.mark.parametrize("name", ["l_right", "o_left", "harmonic", "smoothed"])
def test_c_at_the_origin_and_far_away(propellers, library, name):
    prop = propellers[name]
    n = np.array([0.0, -0.0, 1e-160, 0.0, 1e160, -1e160, 0.0])
    v_a = np.array([0.0, 0.0, 0.0, -1e-170, 0.0, 1e150, 1e160])
    thrust, torque, grad = call_c(library, name, n, v_a)
    # The origin (and inside the origin disk): value and gradient exactly 0, as in JAX.
    assert np.array_equal(thrust[:4], np.zeros(4)) and np.array_equal(torque[:4], np.zeros(4))
    assert np.array_equal(grad[:4], np.zeros((4, 2, 2)))
    # Where r^2 overflows: +-inf with the sign of C(beta), never NaN, equal to JAX. (With origin smoothing the
    # factor r^2 / (r^2 + eps^2) is 1 there in C; Propeller's form gives inf / inf = NaN, so compare unsmoothed.)
    if prop.origin_radius > 0:
        prop = prop.smoothed(0.0)
    t_ref, q_ref = (np.asarray(x) for x in prop.thrust_torque(n[4:], v_a[4:]))
    assert not np.any(np.isnan(thrust[4:])) and not np.any(np.isnan(torque[4:]))
    assert np.array_equal(thrust[4:], t_ref) and np.array_equal(torque[4:], q_ref)


def test_single_point_function_and_header(propellers, library, tmp_path):
    f = library.p_l_right_thrust_torque
    f.argtypes = [ctypes.c_double, ctypes.c_double, DOUBLE_P, DOUBLE_P, DOUBLE_P]
    f.restype = None
    t, q = ctypes.c_double(), ctypes.c_double()
    f(30.0, 1.0, ctypes.byref(t), ctypes.byref(q), None)  # grad NULL: values only
    ref = [float(x) for x in propellers["l_right"].thrust_torque(30.0, 1.0)]
    assert t.value == pytest.approx(ref[0], rel=1e-14) and q.value == pytest.approx(ref[1], rel=1e-14)
    path = ex.export_c(jp.LModel.paper(), tmp_path / "my_prop.c", diameter=0.2)
    header = path.with_suffix(".h").read_text()
    assert "void my_prop_thrust_torque(double n, double v_a" in header and "MY_PROP_DIAMETER 0.2" in header
    assert '#include "my_prop.h"' in path.read_text()


def test_bad_input(models, tmp_path):
    with pytest.raises(ValueError, match="diameter"):
        ex.export_c(models["L"], tmp_path / "a.c")
    with pytest.raises(ValueError, match="diameter"):
        ex.export_c(jp.Propeller(models["L"], 0.1), tmp_path / "a.c", diameter=0.2)
    with pytest.raises(ValueError, match="prefix"):
        ex.export_c(models["L"], tmp_path / "a.c", diameter=0.1, prefix="2bad-name")
    with pytest.raises(ValueError, match=r"\.c"):
        ex.export_c(models["L"], tmp_path / "a.h", diameter=0.1)
    with pytest.raises(ValueError, match="OpenWaterExtension"):
        ex.export(jp.resolve("b4-70-pd1.0:openwater"), "c", tmp_path / "a.c", diameter=0.1)
    with pytest.raises(ValueError, match="handedness"):
        ex.export_c(models["L"], tmp_path / "a.c", diameter=0.1, handedness="up")
    assert not list(tmp_path.glob("a.*"))
