"""Test configuration: float64 and strict dtype promotion, as in optimistix's test suite.

The library itself never changes these settings; the tests do, before any array is created.
"""

import jax

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_dtype_promotion", "strict")

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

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
