"""Test configuration: float64 and strict dtype promotion, as in optimistix's test suite.

The library itself never changes these settings; the tests do, before any array is created.
"""

import os

# One persistent compilation cache for the whole run, this process and every subprocess it starts (CLI runs, docs
# blocks): scripts/test.sh (and so CI) makes a temporary folder and names it in JAXPROP_TEST_CACHE. JAX reads the
# JAX_* variables when it is imported, here and in each child.
_TEST_CACHE = os.environ.get("JAXPROP_TEST_CACHE", "")
# The CLI's own caches (`configure_jax`: JAX's cache folder and the exported programs) stay off in the tests'
# processes, whatever the developer's shell says: an in-process `main()` would otherwise point the whole worker at
# ~/.cache/jaxprop, write there, and load programs that earlier runs left (a test's compile count then depends on
# the home folder). Subprocesses inherit this; tests/test_docs.py gives the user's commands the run's folder instead.
os.environ["JAXPROP_CACHE_DIR"] = ""
if _TEST_CACHE:
    os.environ["JAX_COMPILATION_CACHE_DIR"] = _TEST_CACHE
    os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
    os.environ["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"] = "0"

import jax  # noqa: E402

if _TEST_CACHE:
    jax.config.update("jax_compilation_cache_dir", _TEST_CACHE)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_dtype_promotion", "strict")

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy.optimize import brentq  # noqa: E402

import jaxprop as jp  # noqa: E402


def to_float32(tree):
    """A copy of a pytree (a model, a propeller) with every floating leaf cast to float32."""
    return jax.tree.map(lambda x: x.astype(jnp.float32) if jnp.issubdtype(x.dtype, jnp.floating) else x, tree)


@pytest.fixture(scope="session")
def b4_70():
    """The bundled Wageningen B4-70 P/D 1.0 four-quadrant series (the reference set of docs/conventions.md)."""
    return jp.data.load("b4-70-pd1.0")


@pytest.fixture(scope="session")
def paper_l():
    return jp.LModel.paper()


@pytest.fixture(scope="session")
def models(b4_70, paper_l):
    """One model of each kind: O (bundled B4-70 P/D 1.0), H (derived from it at phi = atan(1/pi)), L (paper)."""
    phi = float(jp.pitch_angle_from_ratio(1.0))
    return {"O": b4_70, "H": jp.HModel.from_model(b4_70, phi), "L": paper_l}


def numpy_fourier(model, beta):
    """Plain NumPy oracle: the Fourier sum with one cos/sin call per harmonic."""
    beta = np.asarray(beta, dtype=float)[..., None]
    k = np.arange(model.a_t.shape[0])
    cos, sin = np.cos(k * beta), np.sin(k * beta)
    c_t = cos @ np.asarray(model.a_t) + sin @ np.asarray(model.b_t)
    c_q = cos @ np.asarray(model.a_q) + sin @ np.asarray(model.b_q)
    return c_t, c_q


def check_derivatives(f):
    """Derivatives of `f(x) -> (T, Q)` away from the origin, both signs of n and v_a: jacfwd equals jacrev (1e-12),
    the Jacobian matches central differences of the value (h = 1e-6: error ~ h^2 |f3| plus rounding 1e-16 |f| / h,
    so rtol 1e-6), and the Hessian matches central differences of the autodiff Jacobian (rtol 1e-6)."""
    jac = jax.jit(jax.jacfwd(f))
    hess = jax.jit(jax.hessian(f))
    h = 1e-6
    for x in ([12.0, 1.3], [-7.0, 2.0], [-3.0, -1.1], [9.0, -2.5], [0.0, 1.0], [4.0, 0.0]):
        x = jnp.array(x)
        j = np.asarray(jac(x))
        assert np.allclose(j, np.asarray(jax.jacrev(f)(x)), rtol=1e-12, atol=1e-12)
        fd = np.stack([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in jnp.eye(2)], axis=-1)
        assert np.allclose(j, np.asarray(fd), rtol=1e-6, atol=1e-7)
        fd_h = np.stack([(jac(x + h * e) - jac(x - h * e)) / (2 * h) for e in jnp.eye(2)], axis=-1)
        assert np.allclose(np.asarray(hess(x)), np.asarray(fd_h), rtol=1e-6, atol=1e-6)


class CompileCounter:
    """Counts JAX traces and XLA compilations while active (jax.monitoring events), so that a test can assert that
    a changed setting reuses the compiled solver. Traces count too: a hit of the persistent cache skips the XLA
    compilation but not the retrace that a changed compile key would cause."""

    def __init__(self):
        self.traces = self.compiles = 0
        self.active = False

        def listen(event, duration_secs, **kwargs):
            if self.active and event == "/jax/core/compile/jaxpr_trace_duration":
                self.traces += 1
            if self.active and event == "/jax/core/compile/backend_compile_duration":
                self.compiles += 1

        jax.monitoring.register_event_duration_secs_listener(listen)

    def __enter__(self):
        self.traces = self.compiles = 0
        self.active = True
        return self

    def __exit__(self, *exc):
        self.active = False


_ACCELERATION = {}


def steady_speed(thruster, voltage, v_a) -> float:
    """The shaft speed (rev/s) where dn/dt = 0 at constant voltage and advance speed: SciPy's brentq on the jitted
    shaft acceleration, bracketed by 0 and 1.05 times the no-load speed V / (2 pi k) (an independent root finder)."""
    if id(thruster) not in _ACCELERATION:  # one compiled function per thruster, its arguments traced
        _ACCELERATION[id(thruster)] = jax.jit(lambda *a: thruster.shaft_acceleration(*a))
    acceleration = _ACCELERATION[id(thruster)]
    free = voltage / (2 * np.pi * float(thruster.motor.torque_constant))
    lo, hi = sorted((0.0, 1.05 * free))
    voltage, v_a = np.float64(voltage), np.float64(v_a)
    # SciPy is unannotated: pyright takes the parameter's type from its default (rtol: float64)
    root = brentq(lambda n: float(acceleration(voltage, np.float64(n), v_a)), lo, hi, xtol=1e-14, rtol=1e-15)  # pyright: ignore[reportArgumentType]
    assert isinstance(root, float)
    return root


@pytest.fixture(scope="session")
def k4():
    """The order-4 harmonic fit of B4-70 P/D 1.4: monotone in n, so invertible (the allocator needs it)."""
    return jp.load_fit("fits/results/harmonic-4/b4-70-pd1.4.json")
