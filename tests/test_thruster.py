"""Thruster: DC motor + propeller; the T200 preset against its bench data, power balance, handedness, errors."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop.sim import T200_BOLLARD_16V, DCMotor, Thruster


@pytest.fixture(scope="module")
def t200(paper_l):
    return Thruster.t200(paper_l)


def test_kv_and_current():
    motor = DCMotor.from_kv(741.0, 0.47, 2e-5)
    # k = 60 / (2 pi Kv): 741 rev/min/V is 77.6 rad/s/V.
    assert float(motor.torque_constant) == pytest.approx(60.0 / (2 * np.pi * 741.0), rel=1e-15)
    # Ohm's law with the back EMF: at stall i = V / R, at the no-load speed V / k the current is 0.
    assert float(motor.current(12.0, 0.0)) == pytest.approx(12.0 / 0.47, rel=1e-15)
    assert float(motor.current(12.0, 12.0 / float(motor.torque_constant))) == pytest.approx(0.0, abs=1e-12)


def test_t200_reproduces_its_16v_bollard_point(t200):
    # Remark 1 correction: thrust 51.44 N at the measured 58.89 rev/s. The steady speed at 16 V follows from the
    # DC-equivalent motor (a fit over 6 voltages, residual <= 0.024 V): within 0.5 % of the measured speed.
    n = t200.steady_speed(16.0, 0.0)
    assert n == pytest.approx(T200_BOLLARD_16V["n"], rel=5e-3)
    flows = t200.powers(16.0, T200_BOLLARD_16V["n"], 0.0)
    assert float(flows.thrust) == pytest.approx(T200_BOLLARD_16V["thrust"], rel=1e-12)
    # Current at the measured speed: within 1 % of the measured 23.83 A; electrical power V i within 1 % of 381 W.
    assert float(flows.current) == pytest.approx(T200_BOLLARD_16V["current"], rel=1e-2)
    assert float(flows.electrical) == pytest.approx(381.28, rel=1e-2)


def test_power_balance_at_every_point(t200, paper_l):
    # V i = i^2 R + tau_f omega + Q omega + J omega domega/dt, exactly (an identity of the model), including at
    # n = 0 and v_a = 0; and Q omega - T v_a = dissipated power = 0.5 rho A r^3 c_D >= 0 for the passive L-model.
    rng = np.random.default_rng(3)
    voltage = np.concatenate([rng.uniform(-16, 16, 200), [0.0, 5.0, -5.0]])
    n = np.concatenate([rng.uniform(-60, 60, 200), [0.0, 0.0, 10.0]])
    v_a = np.concatenate([rng.uniform(-2, 2, 200), [0.0, 1.0, 0.0]])
    dn, flows = t200.rates(voltage, n, v_a)
    omega = 2 * np.pi * n
    rotor = float(t200.motor.inertia) * omega * 2 * np.pi * np.asarray(dn)
    balance = flows.copper + flows.friction + flows.shaft + rotor
    np.testing.assert_allclose(flows.electrical, balance, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(flows.dissipated, t200.propeller.dissipated_power(n, v_a), rtol=1e-10, atol=1e-9)
    assert np.all(np.asarray(flows.dissipated) >= -1e-12)
    assert np.all(np.asarray(flows.copper) >= 0)


def test_left_handed_mirror(paper_l):
    # A left-handed thruster at (-V, -n) gives the thrust of the right-handed one at (V, n), the opposite torque,
    # the same current magnitude and the same powers (docs/conventions.md, "Left-handed propeller").
    right = Thruster.t200(paper_l)
    left = Thruster.t200(paper_l, handedness="left")
    dn_r, fr = right.rates(9.0, 30.0, 0.7)
    dn_l, fl = left.rates(-9.0, -30.0, 0.7)
    assert float(fl.thrust) == pytest.approx(float(fr.thrust), rel=1e-13)
    assert float(dn_l) == pytest.approx(-float(dn_r), rel=1e-13)
    for key in ("electrical", "copper", "shaft", "dissipated"):
        assert float(getattr(fl, key)) == pytest.approx(float(getattr(fr, key)), rel=1e-13), key


def test_derivatives_finite_at_rest(t200):
    # At n = 0, v_a = 0 (thruster off and at rest) the shaft acceleration has finite gradients and Hessians.
    def f(x):
        return t200.rates(x[0], x[1], x[2])[0]

    x = jnp.zeros(3)
    assert np.all(np.isfinite(np.asarray(jax.grad(f)(x))))
    assert np.all(np.isfinite(np.asarray(jax.hessian(f)(x))))
    # dn/dV = k / (2 pi R J) at rest: the propeller has zero torque and zero torque gradient at the origin.
    m = t200.motor
    expected = float(m.torque_constant / (2 * np.pi * m.resistance * m.inertia))
    assert float(jax.grad(f)(x)[0]) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"resistance": -1.0}, "resistance"),
        ({"inertia": 0.0}, "inertia"),
        ({"viscous_friction": -1e-3}, "viscous_friction"),
        ({"max_voltage": float("nan")}, "max_voltage"),
    ],
)
def test_motor_errors_name_the_argument(kwargs, word):
    args = {"resistance": 0.5, "torque_constant": 0.01, "inertia": 1e-5, **kwargs}
    with pytest.raises(ValueError, match=word):
        DCMotor(**args)


def test_thruster_type_errors(paper_l):
    with pytest.raises(TypeError, match="propeller"):
        Thruster(paper_l, DCMotor(0.5, 0.01, 1e-5))
    with pytest.raises(TypeError, match="motor"):
        Thruster(jp.Propeller(paper_l, 0.076), None)  # pyright: ignore[reportArgumentType]


@pytest.mark.parametrize("handedness", ["right", "left"])
def test_bollard_correction_of_any_thruster(paper_l, handedness):
    # Remark 1 for a thruster of one's own: after the correction the propeller gives the stated bollard thrust and
    # torque at the stated ahead speed (n < 0 ahead for a left-handed propeller, and Q with the sign of n).
    sign = 1.0 if handedness == "right" else -1.0
    motor = DCMotor(0.3, 0.02, 3e-5)
    thruster = Thruster(jp.Propeller(paper_l, 0.1, 1025.0, handedness=handedness), motor)
    corrected = thruster.with_bollard_correction(sign * 40.0, 60.0, sign * 0.9)
    t, q = corrected.propeller.thrust_torque(sign * 40.0, 0.0)
    assert float(t) == pytest.approx(60.0, rel=1e-12)
    assert float(q) == pytest.approx(sign * 0.9, rel=1e-12)
    assert corrected.motor is motor
