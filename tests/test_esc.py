"""The ESC model (jaxprop.sim.esc): its laws, smoothness, inverse, the bench-file reader and the fit to the T200
test."""

import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import to_float32

import jaxprop as jp
from jaxprop import sim as E
from jaxprop.data import dumps_strict, read_bench_csv
from jaxprop.sim import T200_BOLLARD_16V, DCMotor, Thruster

# A T200-like ESC: dead band +-22 us with 4 us corners, asymmetric gains, saturation corner 0.25 % of 16 V.
ESC_T200 = E.ESC.from_pwm(16.0, deadband_us=22.0, forward_gain=1.06, reverse_gain=1.04)
ESC_EVEN = E.ESC.from_pwm(16.0, deadband_us=22.0)  # equal gains 1 / (1 - d)
D, S = 22.0 / 400.0, 4.0 / 400.0


@pytest.fixture(scope="module")
def bench():
    return read_bench_csv()


@pytest.fixture(scope="module")
def fit16(bench):
    return E.fit_esc(bench, 16.0)


def _voltage(u, esc):
    return esc.command_to_voltage(u)


# One compilation per dtype and shape: the ESC is a traced argument, not a constant of the function.
_grad1 = jax.jit(jax.vmap(jax.grad(_voltage), in_axes=(0, None)))
_grad2 = jax.jit(jax.vmap(jax.grad(jax.grad(_voltage)), in_axes=(0, None)))


def grad1(esc):
    """u -> V'(u), elementwise."""
    return lambda u: _grad1(u, esc)


def grad2(esc):
    """u -> V''(u), elementwise."""
    return lambda u: _grad2(u, esc)


def saturation_corner(esc, sign=1.0):
    """The command where the dead-zone stage reaches the supply voltage (x = V_s), for either side."""
    gain = esc.forward_gain if sign > 0 else esc.reverse_gain
    return float(sign * (esc.deadband + 1.0 / gain))


# ---------------------------------------------------------------------------------------------------------------
# The laws of the map: zero, symmetry, monotonicity, saturation, the linear branch, the dead band
# ---------------------------------------------------------------------------------------------------------------


def test_zero_command_gives_zero_voltage_for_any_gains():
    # x(0) = 0 by construction (the offset sp(-d/s) is subtracted on both sides): exactly, not approximately.
    for esc in (ESC_T200, ESC_EVEN, E.ESC.from_pwm(12.0, 40.0, 2.0, 0.5)):
        assert float(esc.command_to_voltage(0.0)) == 0.0


def test_odd_symmetry_with_equal_gains_and_its_breaking():
    u = jnp.linspace(0.0, 3.0, 601)
    v = np.asarray(ESC_EVEN(u))
    assert np.allclose(np.asarray(ESC_EVEN(-u)), -v, rtol=0, atol=1e-14)
    # Unequal gains: forward/reverse voltages at +-0.5 differ by the gain ratio (both below saturation): V(0.5) /
    # -V(-0.5) = 1.06 / 1.04 to within the corner terms s e^(-d/s) (< 1e-4 relative here).
    ratio = float(ESC_T200(0.5) / -ESC_T200(-0.5))
    assert ratio == pytest.approx(1.06 / 1.04, rel=1e-4)


def test_strictly_increasing_everywhere():
    # V' > 0 by autodiff out to u = +-2 (deep in saturation V' ~ e^(-(x - V_s)/w) is tiny but positive in float64);
    # the values themselves increase strictly wherever they are not yet rounded to V_s (|u| <= 1).
    u = jnp.linspace(-2.0, 2.0, 40001)
    band = jnp.linspace(-D, D, 1001)
    for esc in (ESC_T200, ESC_EVEN):
        assert np.all(np.asarray(grad1(esc)(u)) > 0)
        # Inside the band the slope is at least 2 sigmoid(-d/s) V_s min(g) / 2: 0.4 % of the outer one, d/s = 5.5.
        assert np.asarray(grad1(esc)(band)).min() >= float(jax.nn.sigmoid(-D / S)) * 16.0 * 1.04
        assert np.all(np.diff(np.asarray(esc(jnp.linspace(-1.0, 1.0, 20001)))) > 0)


def test_saturation_bounds_the_voltage_by_the_supply():
    big = jnp.array([1.0, 1.5, 3.0, 1e3, 1e6, 1e30])
    for esc in (ESC_T200, ESC_EVEN):
        v = np.asarray(esc(jnp.concatenate([big, -big])))
        assert np.all(np.abs(v) <= 16.0)
        # Far out the limit is reached to rounding; at 1e30 the cancellation-free form still gives 16, not 0 or NaN.
        assert np.allclose(np.abs(v[[4, 5, 10, 11]]), 16.0, rtol=0, atol=1e-12)
    # With the ideal gains 1 / (1 - d) the corner is at u = 1, where c(L) = L - w log 2 (w = 0.25 % of 16 V) up to
    # the far-side terms (< 1e-12 V).
    assert float(ESC_EVEN(1.0)) == pytest.approx(16.0 - 0.0025 * 16.0 * np.log(2.0), abs=1e-9)


def test_linear_branch_and_dead_band_against_their_closed_forms():
    # Outside the band and below saturation V = g V_s (|u| - d) to within g V_s s (e^(-d/s) + e^(-(|u|-d)/s)) and the
    # saturation tail w e^(-(L - |x|)/w): at |u| = 0.3 and 0.5 the bound is 16 * 1.06 * 0.01 * 2 * e^(-5.5) < 2e-3 V.
    for u in (0.3, 0.5):
        bound = 16.0 * 1.06 * S * (np.exp(-D / S) + np.exp(-(u - D) / S)) + 1e-12
        assert abs(float(ESC_T200(u)) - 16.0 * 1.06 * (u - D)) <= bound
        assert abs(float(ESC_T200(-u)) + 16.0 * 1.04 * (u - D)) <= bound
    # Deep inside the band (|u| <= d - 3 s) |V| <= g V_s s e^((|u| - d)/s): at most 16 * 1.06 * 0.01 * e^-3 = 8 mV.
    u = jnp.linspace(-(D - 3 * S), D - 3 * S, 201)
    bound = 16.0 * 1.06 * S * np.exp((np.abs(np.asarray(u)) - D) / S)
    assert np.all(np.abs(np.asarray(ESC_T200(u))) <= bound + 1e-15)
    # No dead band: the dead-zone stage is exactly linear (sp(y) - sp(-y) = y) and V = V_s u below saturation.
    linear = E.ESC(16.0, 0.0, 1.0, 1.0)
    u = jnp.linspace(-0.8, 0.8, 17)
    assert np.allclose(np.asarray(linear(u)), 16.0 * np.asarray(u), rtol=0, atol=1e-12)


def test_pwm_map():
    assert np.allclose(np.asarray(E.pwm_to_command(jnp.array([1100.0, 1500.0, 1900.0]))), [-1.0, 0.0, 1.0])
    assert float(E.command_to_pwm(E.pwm_to_command(1234.5))) == pytest.approx(1234.5, abs=1e-12)
    assert float(ESC_T200.pwm_to_voltage(1900.0)) == float(ESC_T200(1.0))
    assert float(ESC_T200.deadband_us) == pytest.approx(22.0, abs=1e-12)


# ---------------------------------------------------------------------------------------------------------------
# Smoothness: derivatives against finite differences, continuity of the second derivative, finiteness
# ---------------------------------------------------------------------------------------------------------------


def critical_points(esc):
    """The dead-band edges and their corners, neutral, the saturation corners, full command, far out."""
    d, s = float(esc.deadband), float(esc.smoothing)
    pts = [0.0, 1.0, 2.0]
    for edge in (d - 3 * s, d - s, d, d + s, d + 3 * s):
        pts.append(edge)
    pts = pts + [-p for p in pts]
    for sign in (1.0, -1.0):
        c = saturation_corner(esc, sign)
        pts += [c - 0.003, c, c + 0.003]
    return jnp.array(sorted(pts))


@pytest.mark.parametrize("esc", [ESC_T200, ESC_EVEN], ids=["asymmetric", "even"])
def test_gradient_and_hessian_match_finite_differences(esc):
    # Central differences with h = 1e-7 (in u): truncation h^2 |V'''| / 6 (|V'''| < 4e6 V at the 0.04 V saturation
    # corner: < 1e-8) plus rounding 1e-16 * 16 V / h (2e-8): tolerance 1e-6 of the largest slope (17 V), and of the
    # largest second derivative (2e3 V at the saturation corner) for the Hessian.
    u = critical_points(esc)
    h = 1e-7
    g1, g2 = grad1(esc), grad2(esc)
    fd1 = (np.asarray(esc(u + h)) - np.asarray(esc(u - h))) / (2 * h)
    fd2 = (np.asarray(g1(u + h)) - np.asarray(g1(u - h))) / (2 * h)
    d1, d2 = np.asarray(g1(u)), np.asarray(g2(u))
    assert np.allclose(d1, fd1, rtol=0, atol=1e-6 * np.abs(d1).max())
    assert np.allclose(d2, fd2, rtol=0, atol=1e-6 * np.abs(d2).max())
    # The full Hessian with respect to the command of a vector of commands is diagonal and equals these.
    hess = jax.hessian(lambda x: jnp.sum(esc(x)))(u)
    assert np.allclose(np.diag(np.asarray(hess)), d2, rtol=1e-12, atol=1e-9)


def c2_jump(f2, centre: float, width: float, points: int = 4001) -> float:
    """Largest change of a second derivative between neighbouring points of a grid of spacing 2 width / points,
    relative to its largest magnitude there."""
    x = jnp.linspace(centre - width, centre + width, points)
    y = np.asarray(f2(x))
    return float(np.abs(np.diff(y)).max() / np.abs(y).max())


def test_second_derivative_is_continuous_at_the_edges():
    # C^2: on a grid 2000 times finer than each corner, V'' changes by at most a few 0.1 % between neighbours (a
    # continuous V'' with bounded V''' moves by |V'''| h). A C^1 construction with a jump of V'' at its knots fails
    # this check by a jump of 100 %: shown on a quadratic-corner dead zone below.
    g2 = grad2(ESC_T200)
    d, s = float(ESC_T200.deadband), float(ESC_T200.smoothing)
    for edge in (d, -d):
        assert c2_jump(g2, edge, 10 * s) < 5e-3
    for sign in (1.0, -1.0):
        width = 10 * 0.0025 * 16.0 / (16.0 * 1.06)  # ten saturation-corner widths in units of u
        assert c2_jump(g2, saturation_corner(ESC_T200, sign), width) < 5e-3

    def quadratic_corner(u):  # C^1 but not C^2: x^2 / (4 s) on |u - d| < s, linear beyond, 0 before
        y = u - d
        return jnp.where(y < -s, 0.0, jnp.where(y > s, y, (y + s) ** 2 / (4 * s)))

    assert c2_jump(jax.vmap(jax.grad(jax.grad(quadratic_corner))), d, 10 * s) > 0.9
    # Third derivatives exist and are finite across the same ranges (C^3 and beyond).
    g3 = jax.jit(jax.vmap(jax.grad(jax.grad(jax.grad(ESC_T200.command_to_voltage)))))
    assert np.all(np.isfinite(np.asarray(g3(jnp.linspace(-1.2, 1.2, 20001)))))


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
def test_finite_values_gradients_and_hessians_everywhere(dtype):
    esc = to_float32(ESC_T200) if dtype == jnp.float32 else ESC_T200
    extreme = [0.0, D, -D, 1.0, -1.0, 1e3, -1e3, 1e30, -1e30, 1e-30, -1e-30]
    u = jnp.concatenate([jnp.linspace(-3.0, 3.0, 1201, dtype=dtype), jnp.array(extreme, dtype=dtype)])
    v, g, h = esc(u), grad1(esc)(u), grad2(esc)(u)
    for x in (v, g, h):
        assert x.dtype == dtype
        assert np.all(np.isfinite(np.asarray(x)))
    # Gradient and Hessian with respect to every parameter, at every command: finite too.

    def total(e):
        return jnp.sum(e.command_to_voltage(u))

    leaves = jax.tree.leaves(eqx.filter_jit(eqx.filter_grad(total))(esc))
    if dtype == jnp.float64:  # the Hessian in the parameters (what a fit of the ESC itself needs), once
        leaves += jax.tree.leaves(jax.jit(jax.hessian(total))(esc))
    for leaf in leaves:
        assert np.all(np.isfinite(np.asarray(leaf)))


def test_float32_agrees_with_float64():
    # float32 rounding: eps32 * 16 V ~ 2e-6 V per operation, a few operations: 2e-5 V; slopes to 1e-4 relative.
    u = np.linspace(-1.2, 1.2, 2401)
    esc32 = to_float32(ESC_T200)
    v32 = np.asarray(esc32(jnp.asarray(u, dtype=jnp.float32)))
    assert np.allclose(v32, np.asarray(ESC_T200(jnp.asarray(u))), rtol=0, atol=2e-5)
    g32 = np.asarray(grad1(esc32)(jnp.asarray(u, dtype=jnp.float32)))
    g64 = np.asarray(grad1(ESC_T200)(jnp.asarray(u)))
    assert np.allclose(g32, g64, rtol=0, atol=1e-4 * g64.max())


def test_jit_and_vmap_without_retrace_when_the_command_changes():
    traces = []

    @jax.jit
    def run(esc, u):
        traces.append(1)
        return esc.command_to_voltage(u), esc.voltage_to_command(esc.command_to_voltage(u))

    for u in (0.3, -0.7, 0.0, 0.95):
        v, back = run(ESC_T200, jnp.asarray(u))
        assert float(v) == pytest.approx(float(ESC_T200(u)), abs=1e-12)
        assert float(back) == pytest.approx(u, abs=1e-12)
    # Another ESC with the same structure (other parameter values) is a new argument value, not a new trace.
    run(ESC_EVEN, jnp.asarray(0.5))
    assert len(traces) == 1
    batched = jax.vmap(ESC_T200.command_to_voltage)(jnp.array([0.1, 0.5]))
    assert np.allclose(np.asarray(batched), [float(ESC_T200(0.1)), float(ESC_T200(0.5))], rtol=0, atol=1e-12)


# ---------------------------------------------------------------------------------------------------------------
# The inverse
# ---------------------------------------------------------------------------------------------------------------


def test_inverse_round_trip_outside_the_dead_band():
    # Bisection to the float spacing: u back to 1e-12 (the slope is >= 16 V per unit u there, so the voltage error of
    # one ulp of u is 4e-15 V) and V back to 1e-12 V.
    u = jnp.concatenate([jnp.linspace(-0.999, -(D + 3 * S), 200), jnp.linspace(D + 3 * S, 0.999, 200)])
    assert np.allclose(np.asarray(ESC_T200.voltage_to_command(ESC_T200(u))), np.asarray(u), rtol=0, atol=1e-12)
    v = jnp.linspace(float(ESC_T200(-1.0)) + 1e-6, float(ESC_T200(1.0)) - 1e-6, 401)
    assert np.allclose(np.asarray(ESC_T200(ESC_T200.voltage_to_command(v))), np.asarray(v), rtol=0, atol=1e-12)
    assert np.allclose(np.asarray(ESC_T200.voltage_to_pwm(ESC_T200(u))), np.asarray(E.command_to_pwm(u)), atol=1e-9)


def test_inverse_float32_round_trip():
    esc32 = to_float32(ESC_T200)
    u = jnp.linspace(D + 3 * S, 0.99, 50, dtype=jnp.float32)
    back = esc32.voltage_to_command(esc32(u))
    assert back.dtype == jnp.float32
    assert np.allclose(np.asarray(back), np.asarray(u), rtol=0, atol=1e-5)


def test_inverse_derivatives_are_those_of_the_implicit_function():
    # du/dv = 1 / V'(u) and d2u/dv2 = -V''(u) / V'(u)^3, checked against central differences of the inverse.
    inv = ESC_T200.voltage_to_command
    g_inv = jax.jit(jax.vmap(jax.grad(inv)))
    h_inv = jax.jit(jax.vmap(jax.grad(jax.grad(inv))))
    u = jnp.array([-0.9, -0.4, -(D + 2 * S), D + 2 * S, 0.2, 0.7, 0.99])
    v = ESC_T200(u)
    slope, curvature = np.asarray(grad1(ESC_T200)(u)), np.asarray(grad2(ESC_T200)(u))
    assert np.allclose(np.asarray(g_inv(v)), 1 / slope, rtol=1e-10)
    assert np.allclose(np.asarray(h_inv(v)), -curvature / slope**3, rtol=1e-8, atol=1e-14)
    h = 1e-5  # in V
    fd = (np.asarray(inv(v + h)) - np.asarray(inv(v - h))) / (2 * h)
    assert np.allclose(np.asarray(g_inv(v)), fd, rtol=1e-6)
    # With respect to a parameter: dV/dV_s at fixed u equals -V'(u) du/dV_s at fixed V (implicit function theorem).
    u0 = 0.6
    dv_dsupply = float(jax.grad(lambda vs: E.ESC(vs, D, 1.06, 1.04, S, 0.0025)(u0))(16.0))
    du_dsupply = float(jax.grad(lambda vs: E.ESC(vs, D, 1.06, 1.04, S, 0.0025).voltage_to_command(ESC_T200(u0)))(16.0))
    assert du_dsupply == pytest.approx(-dv_dsupply / float(grad1(ESC_T200)(jnp.array([u0]))[0]), rel=1e-9)


def test_inverse_saturates_at_full_command_with_zero_derivative():
    v = jnp.array([16.0, 15.999, 1e6, -16.0, -1e6])
    u = np.asarray(ESC_T200.voltage_to_command(v))
    assert np.array_equal(u, [1.0, 1.0, 1.0, -1.0, -1.0])
    assert np.all(np.asarray(jax.vmap(jax.grad(ESC_T200.voltage_to_command))(v)) == 0.0)
    assert float(ESC_T200.voltage_to_command(0.0)) == pytest.approx(0.0, abs=1e-15)


# ---------------------------------------------------------------------------------------------------------------
# The bench file and the fit to the T200 test
# ---------------------------------------------------------------------------------------------------------------


def test_bench_file_contents(bench):
    assert bench.supply_voltages == (12.0, 16.0, 20.0)
    rows = bench.at(16.0)
    assert rows.pwm_us.size == 201 and rows.pwm_us[0] == 1100.0 and rows.pwm_us[-1] == 1900.0
    # The 16 V full-forward point is the one the T200 preset is built on (same workbook, same conversions).
    last = rows.pwm_us == 1900.0
    assert float(rows.n[last][0]) == pytest.approx(T200_BOLLARD_16V["n"], abs=1e-6)
    assert float(rows.thrust[last][0]) == pytest.approx(T200_BOLLARD_16V["thrust"], abs=1e-6)
    assert float(rows.current[last][0]) == pytest.approx(T200_BOLLARD_16V["current"], abs=1e-9)
    # The rows with speed agree with the bundled bollard file (same sheet, n and T rounded to 6 digits there).
    bollard = jp.data.read_thruster_csv(jp.data.example_path("thruster_t200_bollard_16V.csv"))
    moving = rows.n != 0
    assert np.allclose(np.sort(rows.n[moving]), np.sort(bollard.n), rtol=1e-5)
    assert np.allclose(np.sort(rows.thrust[moving]), np.sort(bollard.thrust), rtol=1e-5)
    assert bench.metadata["diameter"] == 0.076 and bench.metadata["rho"] == 1000.0


def test_effective_voltage_balances_power(bench):
    # V i_m = V_s i_s with i_m = (V - k omega) / R: the lossless-ESC identity, to rounding.
    rows = bench.at(16.0)
    motor = DCMotor.from_kv(741.0, 0.47, 2e-5)
    v = E.effective_voltage(rows, motor)
    i_m = np.asarray(motor.current(v, 2 * np.pi * rows.n))
    assert np.allclose(v * i_m, 16.0 * rows.current, rtol=1e-12, atol=1e-12)
    assert np.all(np.sign(v) == np.sign(rows.n))


def test_fit_reproduces_the_t200_dead_band(bench, fit16):
    # Oracle: straight lines (NumPy least squares) through each side's moving rows cross 0 V at 1521.00 and
    # 1477.55 us, a half-width of 21.7 us on average (measured). The fitted ESC's half-width: 21.79 us; held to 1 us.
    rows = bench.at(16.0)
    u, v = np.asarray(E.pwm_to_command(rows.pwm_us)), E.effective_voltage(rows)
    crossings = []
    for side in (1, -1):
        m = (rows.n != 0) & (np.sign(u) == side)
        slope, intercept = np.polyfit(u[m], v[m], 1)
        crossings.append(-side * intercept / slope * 400)
    assert fit16.deadband_us == pytest.approx(np.mean(crossings), abs=1.0)
    # The data's zero rows (speed below 300 rev/min zeroed by the publisher) span 1472-1528 us: the fitted band lies
    # inside them and the fitted |V| at every zero row is below the slowest measured row's 0.856 V.
    assert fit16.zero_band_us == (1472.0, 1528.0)
    assert fit16.n_censored == 15 and fit16.n_points == 186
    assert 1472.0 < 1500.0 - fit16.deadband_us and 1500.0 + fit16.deadband_us < 1528.0
    assert fit16.censored_consistent
    assert fit16.censoring_voltage == pytest.approx(0.8555, abs=1e-3)
    # The dead band is the ESC's, not the supply's: 12 V gives the same half-width within 0.5 us (21.59 us).
    assert E.fit_esc(bench, 12.0).deadband_us == pytest.approx(fit16.deadband_us, abs=0.5)


def test_fit_quality_and_full_command_speed(fit16, b4_70):
    # Measured: rms 0.137 V (0.9 % of the supply), max 0.421 V (at 1532 us, the slowest row, 0.05 A current
    # resolution); gains 1.056 forward and 1.054 reverse.
    assert fit16.converged
    assert fit16.rms_error <= 0.15 and fit16.max_error <= 0.45
    assert fit16.forward_gain == pytest.approx(1.056, abs=0.003)
    assert fit16.reverse_gain == pytest.approx(1.054, abs=0.003)
    v_rev, v_fwd = fit16.full_command_voltage
    assert v_fwd == pytest.approx(fit16.measured_full_command_voltage[1], abs=0.05)  # 15.959 V vs 15.982 V
    # Reverse: the data imply -16.056 V, beyond the supply (the lossless-ESC, forward-fitted motor constants); the
    # fitted ESC stops at -15.931 V.
    assert -16.0 < v_rev < -15.9
    # Through the T200 thruster's steady state the full command gives the measured 16 V bollard speed: 58.869 against
    # 58.891 rev/s (-0.04 %), held to 0.2 %.
    thruster = Thruster.t200(b4_70)
    n_full = thruster.steady_speed(v_fwd)
    assert n_full == pytest.approx(T200_BOLLARD_16V["n"], rel=2e-3)


def test_fit_result_to_json(fit16):
    doc = json.loads(dumps_strict(fit16.to_json()))
    assert doc["parameters"]["deadband_us"] == fit16.deadband_us
    assert doc["n_points"] == 186 and doc["zero_band_us"] == [1472.0, 1528.0]
    assert doc["source"]["checksum"].startswith("sha256:")
    assert "esc" not in doc
    rebuilt = E.ESC.from_pwm(
        doc["parameters"]["supply_voltage"],
        doc["parameters"]["deadband_us"],
        doc["parameters"]["forward_gain"],
        doc["parameters"]["reverse_gain"],
        doc["parameters"]["smoothing_us"],
        doc["parameters"]["saturation_smoothing"],
    )
    assert float(rebuilt(0.7)) == pytest.approx(float(fit16.esc(0.7)), abs=1e-12)


# ---------------------------------------------------------------------------------------------------------------
# Refusals
# ---------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"supply_voltage": 0.0}, "supply_voltage"),
        ({"deadband": -0.1}, "deadband"),
        ({"deadband": 1.0}, "deadband"),
        ({"forward_gain": 0.0}, "forward_gain"),
        ({"reverse_gain": -1.0}, "reverse_gain"),
        ({"smoothing": 0.0}, "smoothing"),
        ({"saturation_smoothing": float("nan")}, "saturation_smoothing"),
    ],
)
def test_constructor_refusals_name_the_argument(kwargs, name):
    with pytest.raises(ValueError, match=f"ESC: {name}"):
        E.ESC(**kwargs)


def test_call_refusals_name_the_argument(bench):
    with pytest.raises(ValueError, match="command must be finite"):
        ESC_T200.command_to_voltage(jnp.array([0.1, jnp.nan]))
    with pytest.raises(ValueError, match="pwm_us must be finite"):
        ESC_T200.pwm_to_voltage(float("inf"))
    with pytest.raises(ValueError, match="voltage must be finite"):
        ESC_T200.voltage_to_command(float("nan"))
    with pytest.raises(ValueError, match="deadband_us"):
        E.ESC.from_pwm(16.0, deadband_us=-5.0)
    with pytest.raises(ValueError, match=r"supply_voltage 15 V is not in the bench data \(it has 12, 16, 20 V\)"):
        E.fit_esc(bench, 15.0)
    with pytest.raises(ValueError, match="fit_esc: supply_voltage"):
        E.fit_esc(bench, -16.0)
    with pytest.raises(TypeError, match="thruster must be a Thruster, a DCMotor or None"):
        E.fit_esc(bench, 16.0, thruster="t200")  # pyright: ignore[reportArgumentType]
    with pytest.raises(TypeError, match="bench must be BenchData"):
        E.fit_esc(42)  # pyright: ignore[reportArgumentType]


HEADER = "# diameter: 0.076\nsupply_voltage,pwm_us,n,T,current\n"


@pytest.mark.parametrize(
    ("body", "line", "column", "message"),
    [
        ("16,1900,58.9,51.4,abc\n", 3, "current", "not a number: 'abc'"),
        ("16,1900,58.9,51.4,-1\n", 3, "current", "supply current must be >= 0"),
        ("16,1900,58.9,51.4,1\n16,1100,57.0,-39.9,1\n", 4, "n", "sign of the command's side"),
        ("16,1500,3.0,0,0\n", 3, "n", "neutral command 1500 us must be 0"),
        ("16,3000,58.9,51.4,1\n", 3, "pwm_us", "pulse width must lie in 500..2500 us"),
        ("0,1900,58.9,51.4,1\n", 3, "supply_voltage", "supply voltage must be > 0"),
        ("16,1900,58.9,51.4,1\n16,1900,58.9,51.4,1\n", 4, "pwm_us", "appears twice"),
        ("16,1900,58.9,51.4,inf\n", 3, "current", "must be finite"),
    ],
)
def test_bench_reader_refusals_name_file_line_and_column(tmp_path, body, line, column, message):
    path = tmp_path / "bench.csv"
    path.write_text(HEADER + body)
    with pytest.raises(jp.data.DataFileError, match=message) as info:
        read_bench_csv(path)
    assert info.value.line == line and info.value.column == column and str(path) in str(info.value)


def test_bench_reader_refuses_wrong_columns(tmp_path):
    path = tmp_path / "bench.csv"
    path.write_text("supply_voltage,pwm_us,n,T\n16,1900,58.9,51.4\n")
    with pytest.raises(jp.data.DataFileError, match="missing column") as info:
        read_bench_csv(path)
    assert info.value.column == "current"
    path.write_text("supply_voltage,pwm,n,T,current\n16,1900,58.9,51.4,1\n")
    with pytest.raises(ValueError, match="unknown column 'pwm'; did you mean 'pwm_us'"):
        read_bench_csv(path)
