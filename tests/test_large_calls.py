"""Large single calls: `Propeller.thrust_torque_batch`, thrust and torque written into donated output buffers, and
`jaxprop.analysis.evaluate(..., out=)`, a grid written into the arrays of an earlier result.

The values are those of `thrust_torque` (float64 to 1e-14 relative, float32 to 1e-6), for any broadcast shape, the
axes n = 0 and v_a = 0 and the origin included; the donated buffers are reused and the donated arrays deleted; under
a transformation it is `thrust_torque` itself (gradients included); and repeated calls of one shape compile nothing.
`evaluate` into `out` equals a fresh `evaluate` bit for bit, chunk sizes not dividing the points included.
No timing here: the rates are measured by `benchmarks/bench.py --large-calls` (docs/performance.md).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import CompileCounter, to_float32

import jaxprop as jp
from jaxprop.analysis import evaluate

SIZE = 12_345  # not a round number, and small: the tests stay fast


def _points(size, seed=0, dtype: type[np.floating] = np.float64):
    """Random (n, v_a) in all four quadrants with n = 0, v_a = 0 and the origin among them."""
    rng = np.random.default_rng(seed)
    n, v_a = rng.uniform(-30, 30, size), rng.uniform(-3, 3, size)
    n[:3], v_a[3:6] = 0.0, 0.0
    n[6], v_a[6] = 0.0, 0.0
    return jnp.asarray(n, dtype=dtype), jnp.asarray(v_a, dtype=dtype)


def _close(a, b, rtol):
    a, b = np.asarray(a), np.asarray(b)
    scale = float(np.max(np.abs(b)))
    np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol * scale)


@pytest.mark.parametrize("kind", ["O", "H", "L"])
@pytest.mark.parametrize(("handedness", "origin_radius"), [("right", 0.0), ("left", 0.0), ("right", 0.05)])
def test_batch_equals_thrust_torque(models, kind, handedness, origin_radius):
    prop = jp.Propeller(models[kind], 0.2, handedness=handedness, origin_radius=origin_radius)
    n, v_a = _points(SIZE)
    jitted = jax.jit(lambda n, v: prop.thrust_torque(n, v))(n, v_a)
    eager = prop.thrust_torque(n, v_a)
    fresh = prop.thrust_torque_batch(n, v_a)
    n2, v_a2 = _points(SIZE, seed=1)
    donated = prop.thrust_torque_batch(n2, v_a2, fresh)  # a second batch into the first one's buffers
    again = jax.jit(lambda n, v: prop.thrust_torque(n, v))(n2, v_a2)
    for got, want in ((prop.thrust_torque_batch(n, v_a), jitted), (donated, again)):
        for g, w in zip(got, want, strict=True):
            _close(g, w, 1e-14)
    for g, w in zip(prop.thrust_torque_batch(n, v_a), eager, strict=True):
        _close(g, w, 1e-14)
    # T = Q = 0 at the origin (docs/conventions.md, "The origin").
    t, q = prop.thrust_torque_batch(n, v_a)
    assert float(t[6]) == 0.0 and float(q[6]) == 0.0


def test_shapes_0d_2d_and_numpy_inputs(paper_l):
    prop = jp.Propeller(paper_l, 0.1)
    # 0-d, fresh and donated.
    t, q = prop.thrust_torque_batch(jnp.asarray(12.0), jnp.asarray(0.0))
    assert t.shape == q.shape == ()
    t, q = prop.thrust_torque_batch(jnp.asarray(-7.0), jnp.asarray(1.5), (t, q))
    _close(t, prop.thrust_torque(-7.0, 1.5)[0], 1e-14)
    # 2-d by broadcasting (an n-v_a grid), NumPy inputs, n = 0 and v_a = 0 on the axes.
    n_axis, v_axis = np.linspace(-20, 20, 41)[:, None], np.linspace(-2, 2, 33)[None, :]
    out = prop.thrust_torque_batch(n_axis, v_axis)
    assert out[0].shape == out[1].shape == (41, 33)
    out = prop.thrust_torque_batch(n_axis[::-1], v_axis, out)
    for g, w in zip(out, prop.thrust_torque(n_axis[::-1], v_axis), strict=True):
        _close(g, w, 1e-14)


def test_donated_buffers_are_reused(paper_l):
    prop = jp.Propeller(paper_l, 0.1)
    n, v_a = _points(SIZE)
    first = prop.thrust_torque_batch(n, v_a)
    pointers = [x.unsafe_buffer_pointer() for x in first]
    second = prop.thrust_torque_batch(v_a * 10.0, n / 10.0, first)
    # One copy of the outputs: the new T and Q live in the old buffers, the old arrays are gone.
    assert [x.unsafe_buffer_pointer() for x in second] == pointers
    assert all(x.is_deleted() for x in first)
    assert not (n.is_deleted() or v_a.is_deleted())


def test_float32(b4_70):
    prop = to_float32(jp.Propeller(b4_70, 0.2))
    n, v_a = _points(SIZE, dtype=np.float32)
    t, q = prop.thrust_torque_batch(n, v_a, prop.thrust_torque_batch(n, v_a))
    assert t.dtype == q.dtype == jnp.float32
    for g, w in zip((t, q), jax.jit(lambda n, v: prop.thrust_torque(n, v))(n, v_a), strict=True):
        _close(g, w, 1e-6)
    ref = jp.Propeller(b4_70, 0.2).thrust_torque(n.astype(jnp.float64), v_a.astype(jnp.float64))
    for g, w in zip((t, q), ref, strict=True):
        _close(g.astype(jnp.float64), w, 1e-5)


def test_out_is_checked(paper_l):
    prop = jp.Propeller(paper_l, 0.1)
    n, v_a = _points(100)
    out = prop.thrust_torque_batch(n, v_a)
    with pytest.raises(ValueError, match=r"shape \(99,\)"):
        prop.thrust_torque_batch(n, v_a, (out[0][:99], out[1][:99]))
    with pytest.raises(ValueError, match="dtype float32"):
        prop.thrust_torque_batch(n, v_a, (out[0].astype(jnp.float32), out[1]))
    with pytest.raises(ValueError, match="neither of them n or v_a"):
        prop.thrust_torque_batch(n, v_a, (n, out[1]))
    with pytest.raises(TypeError, match="pair"):
        prop.thrust_torque_batch(n, v_a, (np.zeros(100), np.zeros(100)))  # pyright: ignore[reportArgumentType]
    prop.thrust_torque_batch(n, v_a, out)
    with pytest.raises(ValueError, match="already donated"):
        prop.thrust_torque_batch(n, v_a, out)


def test_under_transformations_it_is_thrust_torque(models):
    # Differentiable: under grad, jit and vmap nothing is donated and the call is thrust_torque itself.
    prop = jp.Propeller(models["O"], 0.2)
    x = jnp.array([12.0, 1.3])
    grad = jax.jacrev(lambda x: jnp.stack(prop.thrust_torque_batch(x[0], x[1])))(x)
    want = jax.jacrev(lambda x: jnp.stack(prop.thrust_torque(x[0], x[1])))(x)
    _close(grad, want, 1e-14)
    n, v_a = _points(64)
    inside = jax.jit(lambda n, v: prop.thrust_torque_batch(n, v))(n, v_a)
    mapped = jax.vmap(prop.thrust_torque_batch)(n, v_a)
    for got in (inside, mapped):
        for g, w in zip(got, prop.thrust_torque(n, v_a), strict=True):
            _close(g, w, 1e-14)


def test_compilations(paper_l):
    # One compilation per shape and dtype for fresh outputs, one for donated ones; none for repeated calls, nor for
    # another propeller of the same structure (its arrays are traced, not constants): for that one object only the
    # output types are traced once (`jax.eval_shape`, no XLA compilation).
    prop = jp.Propeller(paper_l, 0.1)
    other = jp.Propeller(jp.LModel.paper(), 0.3, rho=1000.0)
    n, v_a = _points(4321)
    with CompileCounter() as first:
        out = prop.thrust_torque_batch(n, v_a)
        out = prop.thrust_torque_batch(n, v_a, out)
    assert first.compiles == 2
    with CompileCounter() as repeated:
        for p in (prop, other, prop):
            out = p.thrust_torque_batch(n, v_a, out)
        fresh = other.thrust_torque_batch(v_a, n)
    assert repeated.compiles == 0 and repeated.traces == 1
    _close(fresh[0], other.thrust_torque(v_a, n)[0], 1e-14)


# --- jaxprop.analysis.evaluate into the arrays of an earlier result ------------------------------------------------


@pytest.mark.parametrize("derivatives", [0, 1])
def test_evaluate_into_out_equals_fresh(paper_l, derivatives):
    # Chunks of 1000 over 12,345 points (not a multiple), n = 0, v_a = 0 and the origin included.
    prop = jp.Propeller(paper_l, 0.1)
    n, v_a = (np.asarray(x) for x in _points(SIZE))
    quantities = ("thrust", "torque", "power")
    out = evaluate(prop, n, v_a, quantities, derivatives, chunk_size=1000)
    kept = {k: v.copy() for k, v in out.items()}
    pointers = {k: v.ctypes.data for k, v in out.items()}
    n2, v_a2 = (np.asarray(x) for x in _points(SIZE, seed=1))
    again = evaluate(prop, n2, v_a2, quantities, derivatives, chunk_size=1000, out=out)
    # Written in place: the same dict and arrays come back.
    assert again is out and {k: v.ctypes.data for k, v in again.items()} == pointers
    fresh = evaluate(prop, n2, v_a2, quantities, derivatives, chunk_size=1000)
    assert all(np.array_equal(again[k], fresh[k]) for k in fresh)  # the same kernel: bit for bit
    assert not np.array_equal(kept["thrust"], again["thrust"])
    # 0-d and 2-d (broadcast axes) into their own results.
    scalar = evaluate(prop, 12.0, 1.0)
    assert evaluate(prop, -3.0, 0.5, out=scalar) is scalar and scalar["thrust"].shape == ()
    _close(scalar["thrust"], prop.thrust(-3.0, 0.5), 1e-14)
    axes = (np.linspace(-20, 20, 41)[:, None], np.linspace(-2, 2, 33)[None, :])
    table = evaluate(prop, *axes, chunk_size=100)
    evaluate(prop, axes[0] * 0.5, axes[1], chunk_size=100, out=table)
    _close(table["torque"], prop.torque(axes[0] * 0.5, axes[1]), 1e-14)


def test_evaluate_out_is_checked(paper_l):
    prop = jp.Propeller(paper_l, 0.1)
    n, v_a = np.linspace(-10, 10, 50), np.linspace(-1, 1, 50)
    out = evaluate(prop, n, v_a)
    with pytest.raises(ValueError, match="names"):
        evaluate(prop, n, v_a, out={"thrust": out["thrust"]})
    with pytest.raises(ValueError, match=r"shape \(50,\) and dtype float64, got \(49,\)"):
        evaluate(prop, n, v_a, out={"thrust": out["thrust"][:49], "torque": out["torque"]})
    with pytest.raises(ValueError, match="float32"):
        evaluate(prop, n, v_a, out={"thrust": out["thrust"].astype(np.float32), "torque": out["torque"]})
    strided = np.zeros(100)[::2]
    with pytest.raises(ValueError, match="C-contiguous"):
        evaluate(prop, n, v_a, out={"thrust": strided, "torque": out["torque"]})
