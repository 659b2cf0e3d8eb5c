"""The one curve program per model kind (`jaxprop.models.coefficient_jets`) that the constraint checks, open-water
facts, metrics and fit targets share: values, derivatives, blocks and orders."""

import jax
import numpy as np
import pytest

from jaxprop.models import JET_BLOCK, JET_ORDER, coefficient_jets, coefficient_jets_cs


@pytest.fixture(scope="module")
def kinds(models, k4):
    return {**models, "harmonic": k4}


@pytest.mark.parametrize("kind", ["O", "H", "L", "harmonic"])
def test_values_are_the_models_coefficients(kinds, kind):
    model = kinds[kind]
    beta = np.linspace(-np.pi, np.pi, 2001)
    c_t, c_q = (np.asarray(x) for x in model.coefficients(beta))
    jets = coefficient_jets(model, beta, order=0)
    scale = np.max(np.abs(c_t)) + np.max(np.abs(c_q))
    # cos/sin on the host (NumPy) against XLA's: a few ulp of the coefficients' scale.
    np.testing.assert_allclose(jets[0, 0], c_t, rtol=0, atol=1e-14 * scale)
    np.testing.assert_allclose(jets[0, 1], c_q, rtol=0, atol=1e-14 * scale)
    assert np.all(jets[1:] == 0.0)  # order 0: values, and exactly zero above


@pytest.mark.parametrize("kind", ["O", "H", "L", "harmonic"])
def test_derivatives_against_finite_differences(kinds, kind):
    model = kinds[kind]
    beta = np.linspace(-3.0, 3.0, 61) + 0.0123  # off the grid of any kink
    jets = coefficient_jets(model, beta, order=JET_ORDER)
    h = 1e-4
    for k in range(1, JET_ORDER + 1):
        # The (k-1)-th derivative differenced centrally: error O(h^2) times the next derivatives' scale.
        fd = (
            coefficient_jets(model, beta + h, order=k - 1)[k - 1]
            - coefficient_jets(model, beta - h, order=k - 1)[k - 1]
        ) / (2 * h)
        scale = np.max(np.abs(jets[k])) + 1e-12
        assert np.max(np.abs(jets[k] - fd)) <= 1e-5 * scale, (kind, k)


def test_fourier_series_derivatives_equal_the_generic_ones(b4_70):
    # Three evaluations of the O-model's derivatives: the NumPy host form that `coefficient_jets` uses, the JAX
    # derivative series (Clenshaw) and the base class's nested forward mode (the "harmonic" evaluation), to 1e-13 of
    # each order's scale.
    beta = np.linspace(-np.pi, np.pi, 3001)
    cos_b, sin_b = np.cos(beta), np.sin(beta)
    host = coefficient_jets(b4_70, beta, order=JET_ORDER)
    series = np.asarray(jax.jit(lambda c, s: b4_70.coefficient_derivatives_cs(c, s, JET_ORDER))(cos_b, sin_b))
    harmonic = b4_70.with_evaluation("harmonic")
    generic = np.asarray(jax.jit(lambda c, s: harmonic.coefficient_derivatives_cs(c, s, JET_ORDER))(cos_b, sin_b))
    for k in range(JET_ORDER + 1):
        scale = np.max(np.abs(generic[k]))
        assert np.max(np.abs(series[k] - generic[k])) <= 1e-13 * scale, k
        assert np.max(np.abs(host[k] - generic[k])) <= 1e-13 * scale, k


@pytest.mark.parametrize("kind", ["O", "H", "L"])
def test_kinds_with_a_host_form_compile_no_program(kinds, kind):
    # The published series and the H- and L-models (harmonics 1 and 3) are evaluated in NumPy on the host: no JAX
    # trace or compilation for any order or length.
    model = kinds[kind]
    traced = []

    def listen(event, duration_secs, **kw):
        if event.startswith("/jax/core/compile"):
            traced.append(event)

    jax.monitoring.register_event_duration_secs_listener(listen)
    try:
        for order in range(JET_ORDER + 1):
            coefficient_jets(model, np.linspace(0.0, 1.0, 7 + order), order=order)
    finally:
        jax.monitoring.unregister_event_duration_listener(listen)
    assert traced == []


def test_calls_of_any_length_are_cut_into_blocks(k4):
    # The harmonic model has no host form: its calls run the compiled program, block by block.
    beta = np.linspace(-np.pi, np.pi, JET_BLOCK + 37)
    whole = coefficient_jets(k4, beta)
    parts = np.concatenate([coefficient_jets(k4, beta[:100]), coefficient_jets(k4, beta[100:])], axis=-1)
    np.testing.assert_array_equal(whole, parts)  # the same program, point by point: bit for bit
    assert whole.shape == (JET_ORDER + 1, 2, JET_BLOCK + 37)
    assert coefficient_jets(k4, np.zeros(0)).shape == (JET_ORDER + 1, 2, 0)


@pytest.mark.parametrize("order", [-1, 4, 1.5, True, "2"])
def test_bad_order_is_refused(paper_l, order):
    with pytest.raises(ValueError, match="order must be 0 to 3"):
        coefficient_jets(paper_l, np.zeros(3), order=order)


def test_cos_and_sin_of_different_sizes_are_refused(paper_l):
    with pytest.raises(ValueError, match="cos_b and sin_b differ in size"):
        coefficient_jets_cs(paper_l, np.ones(3), np.zeros(4))
