"""Closed loop in diffrax (jaxprop.sim.control): vector fields against the built-in RK4 of jaxprop.sim.simulate and
against steady states found by bisection, the smooth voltage limit against its closed-form slope, the thrust
allocator against the thruster's steady state, the closed loop against the plant's equation of motion and the
energy drawn, and the gradient of the closed-loop cost against central finite differences.

Runtime is dominated by compilation (one thruster where the physics does not need two)."""

import json

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import steady_speed

import jaxprop as jp
from jaxprop import sim as control
from jaxprop.data import dumps_strict
from jaxprop.sim import SurgeVehicle, Thruster, initial_state, simulate

FIELDS = ("pose", "velocity", "shaft_speed", "energy")


@pytest.fixture(scope="module")
def pair(k4):
    # Counter-rotating T200 pair: port left-handed (ahead at n < 0, V < 0), starboard right-handed.
    return [Thruster.t200(k4, handedness="left"), Thruster.t200(k4)]


@pytest.fixture(scope="module")
def single(k4):
    return [Thruster.t200(k4)]


@pytest.fixture(scope="module")
def gradient_loop(single):
    """A short closed loop (2 s, the reference up to 0.6 m/s and partly back) with poor gains, so that the cost is
    far from a stationary point and its gradient is well above the finite-difference noise."""
    profile = control.SpeedProfile(speed=0.6, start=0.2, rise=1.0, hold=0.3, fall=1.0)
    return control.ClosedLoop(SurgeVehicle.medusa(), single, control.SpeedController(50.0, 10.0, 0.5), profile)


# A voltage step from rest (ahead), then a full reversal (crash back) after 0.5 s.
REVERSAL = np.array([[12.0], [-12.0]])
INTERVAL = 0.5
DT = 0.001
SUBSTEPS = 500


@pytest.fixture(scope="module")
def rk4_runs(single):
    """simulate's RK4 of the reversal at DT and at DT / 2 (MEDUSA's surge axis, one T200)."""
    vehicle = SurgeVehicle.medusa()
    return vehicle, [simulate(vehicle, single, REVERSAL, dt, substeps=k * SUBSTEPS) for k, dt in ((1, DT), (2, DT / 2))]


def test_rk4_in_diffrax_reproduces_simulate_step_for_step(single, rk4_runs):
    """The vehicle's vector field stepped by `control.RK4` with the step of `simulate` (per control interval, so
    that each voltage is held over whole steps as `simulate` holds it) gives simulate's states to rounding: every
    state and energy account within 1e-12 relative (measured 1e-14), at the switch and at the end."""
    vehicle, (rk4, _) = rk4_runs
    field = control.VehicleField(vehicle, single)

    @eqx.filter_jit
    def interval(y, voltage, t0):
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(field),
            control.RK4(),
            t0,
            t0 + INTERVAL,
            DT,
            y,
            args=voltage,
            stepsize_controller=diffrax.ConstantStepSize(),
            saveat=diffrax.SaveAt(t1=True),
            max_steps=SUBSTEPS + 1,
        )
        return jax.tree.map(lambda a: a[-1], sol.ys), sol.stats["num_steps"]

    y = initial_state(vehicle, single)
    for k, voltage in enumerate(REVERSAL):
        # t0 as an array, traced: a Python float would be a static argument of filter_jit, one compilation per k.
        y, steps = interval(y, jnp.asarray(voltage), jnp.asarray(k * INTERVAL))
        assert int(steps) == SUBSTEPS
        sample = jax.tree.map(lambda a: a[(k + 1) * SUBSTEPS], rk4)  # noqa: B023
        for name in FIELDS:
            a, b = np.asarray(getattr(y, name)), np.asarray(getattr(sample, name))
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=name)
    # The reversal did happen: the shaft ended turning the other way, at full speed.
    assert float(y.shaft_speed[0]) < -45.0


def test_tsit5_agrees_with_rk4_to_rk4s_own_error(single, rk4_runs):
    """Tsit5 (rtol = atol = 1e-10, the voltage switch given as a jump time) against simulate's RK4 at dt = 1 ms,
    sampled at every RK4 step: the difference is RK4's truncation error, estimated by Richardson extrapolation as
    (16/15) |RK4(dt) - RK4(dt/2)|. Measured (counter-rotating pair, same reversal): shaft speed 1.12e-5 rev/s
    against an estimate of 1.13e-5 (out of 52 rev/s), speed 6.8e-9 m/s against 6.7e-9; the difference with
    RK4(dt/2) is 16 to 19 times smaller. Asserted: within 10 % of the estimate, and 10 times smaller against RK4(dt/2),
    for every state and account that moves."""
    vehicle, (coarse_run, fine_run) = rk4_runs
    hold = control.PiecewiseConstant([0.0, INTERVAL], REVERSAL)
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(control.VehicleField(vehicle, single)),
        diffrax.Tsit5(),
        0.0,
        2 * INTERVAL,
        1e-4,
        initial_state(vehicle, single),
        args=hold,
        saveat=diffrax.SaveAt(ts=coarse_run.time),
        max_steps=100_000,
        stepsize_controller=diffrax.ClipStepSizeController(
            diffrax.PIDController(rtol=1e-10, atol=1e-10), jump_ts=hold.times[1:]
        ),
    )
    for name in FIELDS:
        tsit5 = np.asarray(getattr(sol.ys, name))
        coarse = np.asarray(getattr(coarse_run, name))
        fine = np.asarray(getattr(fine_run, name))[::2]
        difference = np.max(np.abs(tsit5 - coarse), axis=0)
        estimate = 16.0 / 15.0 * np.max(np.abs(coarse - fine), axis=0)
        moving = np.max(np.abs(coarse), axis=0) > 1e-9  # the wake account stays 0 (w = 0)
        assert np.all(moving[:-1] if name == "energy" else moving)
        np.testing.assert_allclose(difference[moving], estimate[moving], rtol=0.1, err_msg=name)
        assert np.all(np.max(np.abs(tsit5 - fine), axis=0)[moving] < 0.1 * difference[moving]), name


def test_thruster_field_reaches_the_steady_speeds_of_a_step_and_a_reversal(single):
    """One thruster at v_a = 0.5 m/s: +12 V from rest, then -12 V after 0.5 s. The shaft settles (time constant about
    10 ms) on the speeds where dn/dt = 0, found independently by SciPy's brentq: within 1e-7
    rev/s at the end of each interval; and the voltage and advance speed may be functions of time."""
    thruster = single[0]
    v_a = 0.5
    hold = control.PiecewiseConstant([0.0, INTERVAL], [12.0, -12.0])
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(control.ThrusterField(thruster)),
        diffrax.Tsit5(),
        0.0,
        2 * INTERVAL,
        1e-4,
        jnp.asarray(0.0),
        args=(hold, lambda t: v_a + 0.0 * t),
        saveat=diffrax.SaveAt(ts=[INTERVAL, 2 * INTERVAL]),
        max_steps=10_000,
        stepsize_controller=diffrax.ClipStepSizeController(
            diffrax.PIDController(rtol=1e-10, atol=1e-10), jump_ts=hold.times[1:]
        ),
    )
    ahead, astern = (steady_speed(thruster, v, v_a) for v in (12.0, -12.0))
    assert ahead > 40.0 and astern < -40.0
    np.testing.assert_allclose(np.asarray(sol.ys), [ahead, astern], rtol=0.0, atol=1e-7)
    with pytest.raises(TypeError, match="ThrusterField: thruster must be a Thruster"):
        control.ThrusterField("T200")  # pyright: ignore[reportArgumentType]


def test_soft_limit_is_odd_bounded_and_has_its_closed_form_slope():
    """`x / (1 + |x|^8)^(1/8)` (x = V / limit): odd, strictly inside (-limit, limit), slope 1 at 0 and
    `(1 + |x|^8)^(-9/8)` elsewhere (autodiff against the closed form, 1e-12), values within 0.05 % of the input up to
    half the limit, finite and signed for huge inputs (no overflow), the same value on both sides of |x| = 1."""
    limit = 16.0
    v = np.concatenate([np.linspace(-40.0, 40.0, 801), [1e300, -1e300, limit, -limit]])
    out = np.asarray(control.soft_limit(v, limit))
    np.testing.assert_allclose(out, -np.asarray(control.soft_limit(-v, limit)), rtol=0, atol=0)
    # Strictly inside the limit wherever that is representable (at 1e300 the value rounds to the limit itself).
    assert np.all(np.abs(out) <= limit) and np.all(np.abs(out[:801]) < limit) and np.all(np.sign(out) == np.sign(v))
    np.testing.assert_allclose(out[-4:], [limit, -limit, limit / 2 ** (1 / 8), -limit / 2 ** (1 / 8)], rtol=1e-15)
    x = v[:801] / limit
    np.testing.assert_allclose(out[:801], limit * x / (1 + x**8) ** (1 / 8), rtol=1e-14)
    slope = np.asarray(jax.vmap(jax.grad(lambda v: control.soft_limit(v, limit)))(jnp.asarray(v[:801])))
    np.testing.assert_allclose(slope, (1 + x**8) ** (-9 / 8), rtol=1e-12)
    half = (np.abs(x) <= 0.5) & (x != 0)
    assert np.max(np.abs(out[:801][half] / v[:801][half] - 1.0)) < 5e-4
    with pytest.raises(ValueError, match="order must be an even integer"):
        control.soft_limit(1.0, 2.0, order=3)


def test_allocator_voltages_give_the_demanded_thrust_at_steady_state(pair):
    """Jitted allocation of a total demand between the counter-rotating pair (shares 0.4, 0.6), at 0.8 m/s: each
    thruster, held at its unlimited setpoint voltage, settles (SciPy's brentq) on the shaft speed
    whose thrust is its share, to 1e-6 N; the left-handed thruster gets the negative voltage; below half the limit
    the allocated (soft-limited) voltage is within 0.05 % of that setpoint. Near the limit the voltage keeps
    increasing with the demand and stays below max_voltage."""
    allocator = control.ThrustAllocator(pair, shares=[0.4, 0.6])
    v_a = jnp.asarray([0.8, 0.8])

    @jax.jit
    def allocate(demand, v_a):  # the control step: limited voltages, and the unlimited setpoints they come from
        return allocator(demand, v_a), jnp.stack([s.voltage for s in allocator.setpoints(demand, v_a)])

    for demand in (-15.0, 4.0, 20.0):
        voltages, setpoints = (np.asarray(a) for a in allocate(demand, v_a))
        assert np.sign(voltages[0]) == -np.sign(voltages[1]) == -np.sign(demand)
        for i, (share, thruster) in enumerate(zip((0.4, 0.6), pair, strict=True)):
            exact = float(setpoints[i])
            assert abs(exact) < 8.0 and abs(voltages[i] / exact - 1.0) < 5e-4
            n = steady_speed(thruster, exact, 0.8)
            assert abs(float(thruster.propeller.thrust(n, 0.8)) - share * demand) < 1e-6
    high = np.asarray([allocate(d, v_a)[0][1] for d in (60.0, 90.0, 200.0)])
    assert np.all(np.diff(high) > 0) and np.all(high < 16.0)


def test_allocator_refusals(b4_70, pair):
    with pytest.raises(ValueError, match=r"ThrustAllocator: thruster 0: .*not monotone"):
        control.ThrustAllocator([Thruster.t200(b4_70)])
    with pytest.raises(ValueError, match="shares must sum to 1"):
        control.ThrustAllocator(pair, shares=[0.5, 0.6])
    with pytest.raises(ValueError, match=r"shares must have shape \(2,\)"):
        control.ThrustAllocator(pair, shares=[1.0])
    with pytest.raises(TypeError, match="ClosedLoop: vehicle must be a SurgeVehicle"):
        control.ClosedLoop(jp.sim.PlanarVehicle.medusa(), pair, control.SpeedController(), control.SpeedProfile())  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match="SpeedProfile: rise must be > 0"):
        control.SpeedProfile(rise=0.0)
    with pytest.raises(ValueError, match="PiecewiseConstant: times must be strictly increasing"):
        control.PiecewiseConstant([0.0, 0.0], [1.0, 2.0])


def test_closed_loop_tracks_and_obeys_the_plant_equations(pair):
    """The counter-rotating pair tracks 0 -> 1 m/s -> 0 (rise, hold and fall of 1.5 s) with the default gains and
    Tsit5. Checked against independent oracles on 3001 samples (1 ms apart):

    * the surge equation `(m + X_a) du/dt = sum T - X(u)`, du/dt by central differences: within 5e-5 of the peak
      thrust (measured 6.8e-6: the differences' own error, O(h^2) times the third derivative of u),
    * the electrical energy integrated with the state against the trapezoidal integral of `sum V i` over the
      samples: within 1e-6 relative (measured 2.2e-8),
    * the tracking: rms error below 5 mm/s (measured 3.5), largest below 1 cm/s (measured 7.9 mm/s); the voltages
      stay below 0.9 of the limit (measured 0.60).
    """
    profile = control.SpeedProfile(speed=1.0, start=0.2, rise=1.5, hold=1.5, fall=1.5)
    vehicle = SurgeVehicle.medusa()
    loop = control.ClosedLoop(vehicle, pair, control.SpeedController(), profile)
    result = control.simulate_closed_loop(loop, 3.0, samples=3001)
    t = result.time
    h = t[1] - t[0]
    du = (result.speed[2:] - result.speed[:-2]) / (2 * h)
    drag = np.asarray(jax.vmap(lambda u: vehicle.drag_force(u[None])[0])(jnp.asarray(result.speed[1:-1])))
    force = np.sum(result.thrust[1:-1], axis=1) - drag
    mass = float(vehicle.mass + vehicle.added_mass)
    assert np.max(np.abs(mass * du - force)) < 5e-5 * np.max(np.abs(result.thrust))
    power = np.sum(result.voltage * result.current, axis=1)
    trapezoid = float(np.sum(0.5 * (power[1:] + power[:-1]) * h))
    assert abs(trapezoid - result.electrical_energy) < 1e-6 * abs(result.electrical_energy)
    assert result.rms_error < 0.005 and result.max_abs_error < 0.01
    assert result.peak_voltage_fraction < 0.9
    # Port (left-handed) runs ahead with negative voltage: opposite signs while both push.
    pushing = np.sum(result.thrust, axis=1) > 1.0
    assert np.all(np.sign(result.voltage[pushing, 0]) == -np.sign(result.voltage[pushing, 1]))
    doc = json.loads(dumps_strict(result.to_json()))
    assert doc["summary"]["steps"] == result.steps > 0
    assert len(doc["voltage"]) == 3001 and doc["summary"]["electrical_energy_J"] == result.electrical_energy


def test_cost_gradient_matches_central_differences(gradient_loop):
    """d cost / d (kp, ki, kff) through diffeqsolve (RecursiveCheckpointAdjoint, fixed-step RK4, dt = 20 ms, so that
    the cost is one smooth function of the gains) against central differences with relative steps 1e-4 (error
    O(h^2): measured at most 3.8e-7 at 1e-3 and 3.8e-9 at 1e-4, relative). Asserted: 1e-6 relative per gain."""
    options = control.SolveOptions(solver=control.RK4(), stepsize_controller=diffrax.ConstantStepSize(), dt0=0.02)
    weight = 1e-7

    def cost(gains):
        loop = eqx.tree_at(lambda c: (c.controller.kp, c.controller.ki, c.controller.kff), gradient_loop, tuple(gains))
        return control.closed_loop_cost(loop, 2.0, weight, options=options)

    gains = jnp.asarray([50.0, 10.0, 0.5])
    value, grad = jax.jit(jax.value_and_grad(cost))(gains)
    forward = jax.jit(cost)
    np.testing.assert_allclose(float(forward(gains)), float(value), rtol=1e-13)
    h = 1e-4
    fd = np.array(
        [
            (forward(gains * (1 + h * e)) - forward(gains * (1 - h * e))) / (2 * h * gains[i])
            for i, e in enumerate(jnp.eye(3))
        ]
    )
    np.testing.assert_allclose(np.asarray(grad), fd, rtol=1e-6)
    # More feed-forward helps (the poor start is well below the model's 1), the cost is mostly tracking error.
    assert grad[2] < 0 and float(value) > 0
