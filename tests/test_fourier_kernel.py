"""The O-model's kernel: `fourier_series` (blocked Clenshaw recurrence, custom JVP) and the O-model's single-loop
`scaled_coefficients`, against NumPy sums with one cos/sin call per harmonic."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import check_derivatives, numpy_fourier, to_float32

import jaxprop as jp
from jaxprop.models import fourier_series

# Every angle kind the recurrence meets: the axes exactly (cos beta = +-1, where Clenshaw's recurrence is least
# stable), points next to them, and a dense sweep.
SPECIAL = np.array([0.0, np.pi, -np.pi, 0.5 * np.pi, -0.5 * np.pi, 1e-9, np.pi - 1e-9, -1e-9, 1e-3, np.pi - 1e-3])
BETA = np.concatenate([SPECIAL, np.linspace(-np.pi, np.pi, 1999)])


def numpy_series(a, b, beta):
    """`sum_k a[i, k] cos(k beta) + b[i, k] sin(k beta)` per row i, in long double (x87, 64-bit mantissa)."""
    beta = np.asarray(beta, dtype=np.longdouble)[..., None]
    k = np.arange(a.shape[1], dtype=np.longdouble)
    cos, sin = np.cos(k * beta), np.sin(k * beta)
    return [
        (cos @ np.asarray(a[i], np.longdouble) + sin @ np.asarray(b[i], np.longdouble)).astype(float)
        for i in range(a.shape[0])
    ]


# Orders around the block length (10 harmonics) and beyond 30.
@pytest.mark.parametrize("order", [0, 1, 3, 9, 10, 11, 30, 45])
def test_series_matches_numpy_for_every_block_split(order):
    # Random coefficients of size 1, not decaying (the harder case for the recurrence), three rows, float64:
    # absolute error below 1e-13 times the sum of |coefficients| (about 2 (K + 1) of them).
    rng = np.random.default_rng(order)
    a, b = rng.uniform(-1, 1, (2, 3, order + 1))
    out = fourier_series(jnp.asarray(a), jnp.asarray(b), jnp.asarray(np.cos(BETA)), jnp.asarray(np.sin(BETA)))
    assert len(out) == 3
    for got, ref, scale in zip(out, numpy_series(a, b, BETA), np.abs(a).sum(1) + np.abs(b).sum(1), strict=True):
        assert np.max(np.abs(np.asarray(got) - ref)) < 1e-13 * scale


def test_wageningen_series_float64_and_float32(b4_70):
    # B4-70 (K = 30): float64 to 1e-13 relative to max|C|; float32 model and inputs to 1e-5 absolute (the old
    # angle-addition kernel's float32 tolerance, tests/test_coefficients.py).
    ref_t, ref_q = numpy_fourier(b4_70, BETA)
    c_t, c_q = b4_70.coefficients(BETA)
    assert np.max(np.abs(np.asarray(c_t) - ref_t)) < 1e-13 * np.max(np.abs(ref_t))
    assert np.max(np.abs(np.asarray(c_q) - ref_q)) < 1e-13 * np.max(np.abs(ref_q))
    m32 = to_float32(b4_70)
    beta32 = BETA.astype(np.float32)
    c_t, c_q = m32.coefficients(beta32)
    assert c_t.dtype == jnp.float32 and c_q.dtype == jnp.float32
    ref_t, ref_q = numpy_fourier(b4_70, beta32.astype(float))
    assert np.max(np.abs(np.asarray(c_t, dtype=float) - ref_t)) < 1e-5
    assert np.max(np.abs(np.asarray(c_q, dtype=float) - ref_q)) < 1e-5


def test_series_slope_and_curvature_are_the_derivative_series(b4_70):
    # d/dbeta and d2/dbeta2 through the custom JVP against the NumPy derivative series, float64: 1e-12 relative to
    # max|C'| and max|C''| (the coefficients grow like k and k^2), at the axes and over the sweep.
    k = np.arange(b4_70.harmonics + 1)
    a, b = np.asarray(b4_70.a_t), np.asarray(b4_70.b_t)
    d1 = numpy_series((k * b)[None], (-k * a)[None], BETA)[0]
    d2 = numpy_series((-k * k * a)[None], (-k * k * b)[None], BETA)[0]
    beta = jnp.asarray(BETA)
    g = jax.vmap(jax.grad(lambda x: b4_70.coefficients(x)[0]))(beta)
    h = jax.vmap(jax.grad(jax.grad(lambda x: b4_70.coefficients(x)[0])))(beta)
    assert np.max(np.abs(np.asarray(g) - d1)) < 1e-12 * np.max(np.abs(d1))
    assert np.max(np.abs(np.asarray(h) - d2)) < 1e-12 * np.max(np.abs(d2))


def test_coefficient_tangents_are_the_series_of_the_tangent(b4_70):
    # The series is linear in its coefficients: the JVP along (da, db) is the series of (da, db), to 1e-13.
    rng = np.random.default_rng(3)
    a = jnp.stack([b4_70.a_t, b4_70.a_q])
    b = jnp.stack([b4_70.b_t, b4_70.b_q])
    da, db = (jnp.asarray(x) for x in rng.normal(size=(2, *a.shape)))
    c, s = jnp.asarray(np.cos(BETA)), jnp.asarray(np.sin(BETA))
    _, tangent = jax.jvp(lambda a, b: fourier_series(a, b, c, s), (a, b), (da, db))
    for got, ref in zip(tangent, numpy_series(np.asarray(da), np.asarray(db), BETA), strict=True):
        assert np.max(np.abs(np.asarray(got) - ref)) < 1e-13 * np.max(np.abs(ref))


def _reference_thrust_torque(model, n, v_a, d, rho):
    """T and Q with beta = atan2(v_a, 0.7 pi n D) and the NumPy series (right-handed)."""
    x, y = 0.7 * np.pi * np.asarray(n) * d, np.asarray(v_a)
    c_t, c_q = numpy_fourier(model, np.arctan2(y, x))
    dyn = 0.5 * rho * 0.25 * np.pi * d * d * (x * x + y * y)
    return dyn * c_t, dyn * d * c_q


def test_thrust_torque_against_numpy_and_the_harmonic_evaluation(b4_70):
    # The single-loop kernel against NumPy (1e-13 relative to max|T|, max|Q|, float64; 1e-5 in float32) and against
    # the shared-direction evaluation (`"harmonic"`: atan2, cos, sin) on the same points, n = 0 and v_a = 0 included.
    rng = np.random.default_rng(7)
    n = np.concatenate([rng.uniform(-30, 30, 3000), [0.0, 0.0, 5.0, -5.0, 0.0]])
    v = np.concatenate([rng.uniform(-2, 2, 3000), [1.5, -1.5, 0.0, 0.0, 0.0]])
    prop = jp.Propeller(b4_70, 0.1)
    ref = _reference_thrust_torque(b4_70, n, v, 0.1, 1025.0)
    got = prop.thrust_torque(n, v)
    other = jp.Propeller(b4_70.with_evaluation("harmonic"), 0.1).thrust_torque(n, v)
    for g, o, r in zip(got, other, ref, strict=True):
        assert np.max(np.abs(np.asarray(g) - r)) < 1e-13 * np.max(np.abs(r))
        assert np.max(np.abs(np.asarray(g) - np.asarray(o))) < 1e-13 * np.max(np.abs(r))
    prop32 = to_float32(prop)
    got32 = prop32.thrust_torque(n.astype(np.float32), v.astype(np.float32))
    ref32 = _reference_thrust_torque(
        b4_70, n.astype(np.float32).astype(float), v.astype(np.float32).astype(float), float(np.float32(0.1)), 1025.0
    )
    for g, r in zip(got32, ref32, strict=True):
        assert g.dtype == jnp.float32
        assert np.max(np.abs(np.asarray(g, dtype=float) - r)) < 1e-5 * np.max(np.abs(r))


def test_kernel_extremes_origin_and_overflow(b4_70):
    # Inside the origin disk 0 with zero gradient and Hessian (exactly); at r ~ 1e150, where r^2 is still finite,
    # r^2 C(beta) to 1e-13; at r ~ 1e200, where r^2 overflows, +-inf with the sign of C(beta), never NaN.
    f = jax.jit(lambda p: jnp.stack(b4_70.scaled_coefficients(p[0], p[1])))
    for p in ([0.0, 0.0], [1e-80, -1e-80], [0.0, 1e-78]):
        p = jnp.asarray(p)
        for g in (f, jax.jacfwd(f), jax.hessian(f)):
            assert not np.any(np.asarray(g(p)))
    for beta in (0.3, np.pi, -0.5 * np.pi, 2.0):
        direction = np.array([np.cos(beta), np.sin(beta)])
        ref = np.asarray(b4_70.coefficients(np.arctan2(direction[1], direction[0])))
        big = np.asarray(f(jnp.asarray(1e150 * direction)))
        np.testing.assert_allclose(big, 1e300 * ref, rtol=1e-13)
        huge = np.asarray(f(jnp.asarray(1e200 * direction)))
        assert np.array_equal(huge, np.sign(ref) * np.inf)


def test_derivatives_of_thrust_torque_match_finite_differences(b4_70):
    # conftest.check_derivatives: jacfwd = jacrev (1e-12), the Jacobian and the Hessian against central differences
    # (rtol 1e-6), at points with both signs of n and v_a, n = 0 and v_a = 0.
    prop = jp.Propeller(b4_70, 0.1)
    check_derivatives(lambda p: jnp.stack(prop.thrust_torque(p[0], p[1])))


def test_derivatives_finite_on_the_axes(b4_70):
    # n = 0 (beta = +-pi/2), v_a = 0 (beta = 0 and pi), both precisions: gradient and Hessian of (T, Q) finite, and
    # in float64 equal to those of the shared-direction evaluation to 1e-10 relative.
    other = jp.Propeller(b4_70.with_evaluation("harmonic"), 0.1)
    for model in (b4_70, to_float32(b4_70)):
        prop = jp.Propeller(model, 0.1) if model is b4_70 else to_float32(jp.Propeller(b4_70, 0.1))
        dtype = model.a_t.dtype
        for order in (jax.jacfwd, jax.hessian):
            # One compiled derivative per propeller and order, at every point (op by op, the unrolled recurrence's
            # Hessian dispatched thousands of operations per point).
            got_at = jax.jit(order(lambda p, prop=prop: jnp.stack(prop.thrust_torque(p[0], p[1]))))
            ref_at = jax.jit(order(lambda p: jnp.stack(other.thrust_torque(p[0], p[1]))))
            for p in ([0.0, 1.2], [0.0, -1.2], [8.0, 0.0], [-8.0, 0.0]):
                p = jnp.asarray(p, dtype=dtype)
                got = np.asarray(got_at(p))
                assert np.all(np.isfinite(got)), (dtype, p, order)
                if dtype == jnp.float64:
                    ref = np.asarray(ref_at(p))
                    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-10 * np.max(np.abs(ref)))
