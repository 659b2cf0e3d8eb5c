"""The planar closed loop of jaxprop.sim.control (differential thrust, no rudder): the allocator against NumPy's
pseudo-inverse and the thrusters' steady states found by bisection, the closed-loop turn against its references,
the plant's yaw equation and energy balance, the cost gradient against central finite differences, and the
compile cache against a change of gains.

Runtime is dominated by compilation: one turn (fixed-step RK4, 10 ms) reused by three tests, one gradient."""

import json

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import CompileCounter, steady_speed

from jaxprop import sim as control
from jaxprop.data import dumps_strict
from jaxprop.sim import PlanarVehicle, SurgeVehicle, Thruster

RK4_10MS = control.SolveOptions.fixed(0.01)


@pytest.fixture(scope="module")
def pair(k4):
    # Counter-rotating T200 pair, as in tests/test_vehicle.py: port (y = -0.25) left-handed, starboard right-handed.
    return [Thruster.t200(k4, handedness="left"), Thruster.t200(k4)]


def _gains(loop, gains):
    """`loop` with (surge kp, ki, kff, yaw kp, ki, kff) replaced (the same allocator object: no new constants)."""
    return eqx.tree_at(
        lambda c: (
            c.surge_controller.kp,
            c.surge_controller.ki,
            c.surge_controller.kff,
            c.yaw_controller.kp,
            c.yaw_controller.ki,
            c.yaw_controller.kff,
        ),
        loop,
        tuple(jnp.asarray(g, dtype=float) for g in gains),
    )


@pytest.fixture(scope="module")
def turn(pair):
    """MEDUSA accelerates to 0.6 m/s (from 0.2 s, over 1.5 s) and turns to starboard at 0.3 rad/s (from 1.5 s, over
    1.5 s), both held to the end (7 s): RK4 at 10 ms, sampled every 10 ms (on the steps)."""
    loop = control.PlanarClosedLoop(
        PlanarVehicle.medusa(),
        pair,
        control.SpeedController(300.0, 600.0, 1.0),
        control.SpeedController(40.0, 120.0, 1.0),
        control.SpeedProfile(0.6, start=0.2, rise=1.5, hold=10.0),
        control.SpeedProfile(0.3, start=1.5, rise=1.5, hold=10.0),
    )
    return loop, control.simulate_closed_loop(loop, 7.0, samples=701, options=RK4_10MS)


def test_allocator_thrusts_are_the_minimum_norm_solution(pair, k4):
    """The thrusts reproduce (X, N) through [1 ... 1; -y_1 ... -y_M] to 1e-10 and equal NumPy's pseudo-inverse
    solution to 1e-10 (three thrusters: the minimum-norm one of many); for the pair at -+0.25 m they are
    X/2 +- 2N (port first). Zero yaw demand on the symmetric pair: equal thrusts to 1e-12."""
    cases = [((-0.25, 0.25), pair), ((-0.3, 0.05, 0.4), [Thruster.t200(k4) for _ in range(3)])]
    for positions, thrusters in cases:
        allocator = control.DifferentialAllocator(thrusters, positions)
        a = np.stack([np.ones(len(positions)), -np.asarray(positions)])
        thrusts_of = eqx.filter_jit(allocator.thrusts)
        for force, moment in ((20.0, 0.0), (-15.0, 1.5), (3.0, -4.0)):
            # Arrays, traced: Python floats would be static arguments of filter_jit, one compilation per demand.
            thrusts = np.asarray(thrusts_of(jnp.asarray(force), jnp.asarray(moment)))
            np.testing.assert_allclose(a @ thrusts, [force, moment], rtol=0, atol=1e-10)
            np.testing.assert_allclose(thrusts, np.linalg.pinv(a) @ [force, moment], rtol=0, atol=1e-10)
            if len(positions) == 2:
                np.testing.assert_allclose(thrusts, [force / 2 + 2 * moment, force / 2 - 2 * moment], atol=1e-12)
    symmetric = np.asarray(control.DifferentialAllocator(pair, (-0.25, 0.25)).thrusts(17.0, 0.0))
    assert abs(symmetric[0] - symmetric[1]) < 1e-12 and abs(symmetric[0] - 8.5) < 1e-12


def test_allocator_voltages_give_the_thrusts_at_steady_state(pair):
    """The allocator's voltages for (X, N) at the advance speeds of a vehicle turning (0.8 m/s, r = 0.4 rad/s:
    v_a = u - y r): each thruster held at its (unlimited) setpoint voltage settles (SciPy's brentq) on the shaft
    speed whose thrust is its allocated thrust, to 1e-6 N; below half the limit the soft-limited voltage is
    within 0.05 % of the setpoint; the left-handed port thruster runs ahead at negative voltage. With N = 0 the
    counter-rotating pair gets opposite voltages, equal in magnitude to 1e-9 relative."""
    allocator = control.DifferentialAllocator(pair, (-0.25, 0.25))
    v_a = jnp.asarray([0.8 + 0.25 * 0.4, 0.8 - 0.25 * 0.4])

    @jax.jit
    def allocate(force, moment, v_a):
        thrusts = allocator.thrusts(force, moment)
        setpoints = jnp.stack([s.voltage for s in allocator.setpoints(thrusts, v_a)])
        return thrusts, allocator(force, moment, v_a), setpoints

    for force, moment in ((20.0, 1.5), (12.0, -2.0), (-10.0, 0.5)):
        thrusts, voltages, setpoints = (np.asarray(a) for a in allocate(force, moment, v_a))
        for i, thruster in enumerate(pair):
            assert abs(setpoints[i]) < 8.0 and abs(voltages[i] / setpoints[i] - 1.0) < 5e-4
            n = steady_speed(thruster, float(setpoints[i]), float(v_a[i]))
            assert abs(float(thruster.propeller.thrust(n, v_a[i])) - thrusts[i]) < 1e-6
        if thrusts[0] > 0:
            assert voltages[0] < 0
    _, voltages, _ = allocate(16.0, 0.0, jnp.asarray([0.7, 0.7]))
    assert voltages[0] < 0 < voltages[1] and abs(float(voltages[0] + voltages[1])) < 1e-9 * float(voltages[1])


def test_closed_loop_turn_tracks_the_surge_and_yaw_rate_steps(turn):
    """The turn of the `turn` fixture. Measured: final errors 4.0e-5 m/s and 6.4e-5 rad/s, rms 1.4 mm/s and 2.3
    mrad/s, peak voltage 0.38 of the limit. Asserted: final errors below 1e-3 (m/s, rad/s), rms below 5e-3, peak
    voltage below 0.9. Signs (docs/conventions.md): turning to starboard (r > 0) the port thruster pushes harder,
    the hull skids outward to port (v < 0: the sway drag then supplies the centripetal force), and psi(t) is the
    trapezoidal integral of r within 1e-5 rad (measured 3.3e-6)."""
    _, result = turn
    final_u, final_r = result.final_errors
    assert abs(final_u) < 1e-3 and abs(final_r) < 1e-3
    assert max(result.rms_errors) < 5e-3 and result.peak_voltage_fraction < 0.9
    assert result.surge_reference[-1] == pytest.approx(0.6, abs=1e-12)
    assert result.yaw_rate_reference[-1] == pytest.approx(0.3, abs=1e-12)
    late = result.time > 4.0
    assert np.all(result.thrust[late, 0] > result.thrust[late, 1]) and np.all(result.velocity[late, 1] < 0)
    r = result.velocity[:, 2]
    psi = np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) * np.diff(result.time))])
    np.testing.assert_allclose(result.pose[:, 2], psi, rtol=0, atol=1e-5)
    doc = json.loads(dumps_strict(result.to_json()))
    assert doc["summary"]["steps"] == result.steps == 700
    assert len(doc["voltage"]) == 701 and doc["summary"]["electrical_energy_J"] == result.electrical_energy


def test_closed_loop_turn_obeys_the_yaw_equation_and_the_energy_balance(turn):
    """On the samples of the turn (10 ms apart):

    * the yaw equation `(I_z + N_a) dr/dt = (m_u - m_v) u v - N(r) - sum y_i T_i`, dr/dt by central differences:
      within 1e-3 of the peak thrust moment (measured 3.9e-4: the differences' O(h^2) error);
    * the energy accounts integrated with the state balance (`E_electrical = losses + Delta KE`, as
      `Trajectory.energy_balance`): within 1e-6 of the electrical energy (measured 2.5e-8 of 168 J);
    * the electrical account against the trapezoidal integral of `sum V i` over the samples: within 1e-5 relative
      (measured 1.5e-7: the trapezoid's O(h^2) error).
    """
    loop, result = turn
    vehicle = loop.vehicle
    h = result.time[1] - result.time[0]
    dr = (result.velocity[2:, 2] - result.velocity[:-2, 2]) / (2 * h)
    u, v, r = result.velocity[1:-1].T
    m_u, m_v, m_r = (
        float(vehicle.mass + vehicle.added_mass[0]),
        float(vehicle.mass + vehicle.added_mass[1]),
        float(vehicle.inertia + vehicle.added_mass[2]),
    )
    n_r, n_rr, s = float(vehicle.linear_drag[2]), float(vehicle.quadratic_drag[2]), float(vehicle.drag_smoothing)
    thrust_moment = -result.thrust[1:-1] @ np.asarray(vehicle.thruster_y)
    moment = (m_u - m_v) * u * v - (n_r * r + n_rr * r * np.sqrt(r * r + s * s)) + thrust_moment
    assert np.max(np.abs(m_r * dr - moment)) < 1e-3 * np.max(np.abs(thrust_moment))
    energy = result.electrical_energy
    assert energy > 100.0
    assert np.max(np.abs(result.energy_balance())) < 1e-6 * energy
    power = np.sum(result.voltage * result.current, axis=1)
    trapezoid = float(np.sum(0.5 * (power[1:] + power[:-1]) * h))
    assert abs(trapezoid - energy) < 1e-5 * energy


def test_changing_the_gains_does_not_recompile(turn):
    """After the turn, the same run with other gains of both loops traces and compiles nothing (0 of each,
    exactly: the gains are pytree leaves, traced), and the changed (softer) gains do change the run: rms errors
    twice those of the turn at least (measured 5.4 and 3.5 times)."""
    loop, result = turn
    with CompileCounter() as counter:
        other = control.simulate_closed_loop(
            _gains(loop, (150.0, 300.0, 0.8, 20.0, 60.0, 0.8)), 7.0, samples=701, options=RK4_10MS
        )
    assert (counter.traces, counter.compiles) == (0, 0)
    assert other.rms_errors[0] > 2 * result.rms_errors[0] and other.rms_errors[1] > 2 * result.rms_errors[1]


def test_cost_gradient_matches_central_differences(pair):
    """d cost / d (surge kp, ki, kff, yaw kp, ki, kff) through diffeqsolve (RecursiveCheckpointAdjoint, fixed-step
    RK4 at 20 ms, so that the cost is one smooth function of the gains) against central differences with relative
    steps 1e-4 (error O(h^2): measured at most 3.8e-7 at 1e-3 and 3.8e-9 at 1e-4, relative). Poor gains, so that
    the cost is far from stationary. Asserted: 1e-6 relative per gain; more feed-forward helps both loops."""
    loop = control.PlanarClosedLoop(
        PlanarVehicle.medusa(),
        pair,
        control.SpeedController(50.0, 10.0, 0.5),
        control.SpeedController(5.0, 2.0, 0.5),
        control.SpeedProfile(0.5, start=0.2, rise=1.0, hold=0.3, fall=1.0),
        control.SpeedProfile(0.3, start=0.3, rise=0.8, hold=1.0, fall=1.0),
    )
    # Every one of the 100 steps a checkpoint (no recomputation): the same gradient, 2 s less compilation.
    options = control.SolveOptions.fixed(
        0.02, max_steps=100, adjoint=diffrax.RecursiveCheckpointAdjoint(checkpoints=100)
    )

    def cost(gains):
        return control.closed_loop_cost(_gains(loop, gains), 2.0, 1e-6, error_weights=(1.0, 1.0), options=options)

    gains = jnp.asarray([50.0, 10.0, 0.5, 5.0, 2.0, 0.5])
    value, grad = jax.jit(jax.value_and_grad(cost))(gains)
    forward = jax.jit(cost)
    np.testing.assert_allclose(float(forward(gains)), float(value), rtol=1e-13)
    h = 1e-4
    fd = np.array(
        [
            (forward(gains * (1 + h * e)) - forward(gains * (1 - h * e))) / (2 * h * gains[i])
            for i, e in enumerate(jnp.eye(6))
        ]
    )
    np.testing.assert_allclose(np.asarray(grad), fd, rtol=1e-6)
    assert grad[2] < 0 and grad[5] < 0 and float(value) > 0


def test_refusals(pair, k4, b4_70):
    vehicle = PlanarVehicle.medusa()
    surge, yaw = control.SpeedController(), control.SpeedController(40.0, 120.0)
    profile = control.SpeedProfile()
    with pytest.raises(TypeError, match="PlanarClosedLoop: vehicle must be a PlanarVehicle, got SurgeVehicle"):
        control.PlanarClosedLoop(SurgeVehicle.medusa(), pair, surge, yaw, profile, profile)  # pyright: ignore[reportArgumentType]
    with pytest.raises(TypeError, match="PlanarClosedLoop: yaw_controller must be a SpeedController"):
        control.PlanarClosedLoop(vehicle, pair, surge, 40.0, profile, profile)  # pyright: ignore[reportArgumentType]
    with pytest.raises(TypeError, match="PlanarClosedLoop: allocator must be a DifferentialAllocator"):
        control.PlanarClosedLoop(vehicle, pair, surge, yaw, profile, profile, control.ThrustAllocator(pair))  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match="PlanarClosedLoop: 3 thrusters given, the vehicle's thruster_y has 2"):
        control.PlanarClosedLoop(vehicle, [*pair, pair[1]], surge, yaw, profile, profile)
    three = control.DifferentialAllocator([*pair, pair[1]], (-0.25, 0.0, 0.25))
    with pytest.raises(ValueError, match="PlanarClosedLoop: the allocator has 3 thrusters, the plant 2"):
        control.PlanarClosedLoop(vehicle, pair, surge, yaw, profile, profile, three)
    with pytest.raises(ValueError, match=r"DifferentialAllocator: the map .* is singular .* positions \[0.1, 0.1\]"):
        control.DifferentialAllocator(pair, (0.1, 0.1))
    with pytest.raises(ValueError, match="is singular"):
        control.DifferentialAllocator(pair[:1], (0.25,))
    with pytest.raises(ValueError, match=r"DifferentialAllocator: positions must have shape \(2,\)"):
        control.DifferentialAllocator(pair, (-0.25, 0.0, 0.25))
    with pytest.raises(ValueError, match="DifferentialAllocator: positions must be finite"):
        control.DifferentialAllocator(pair, (-0.25, np.nan))
    with pytest.raises(ValueError, match=r"DifferentialAllocator: thruster 1: .*not monotone"):
        control.DifferentialAllocator([pair[0], Thruster.t200(b4_70)], (-0.25, 0.25))
    with pytest.raises(TypeError, match="thrusters must be a non-empty sequence of Thruster"):
        control.DifferentialAllocator(["T200", "T200"], (-0.25, 0.25))  # pyright: ignore[reportArgumentType]
    loop = control.PlanarClosedLoop(vehicle, pair, surge, yaw, profile, profile)
    with pytest.raises(ValueError, match="simulate_closed_loop: samples must be an integer >= 2"):
        control.simulate_closed_loop(loop, 1.0, samples=1)
    with pytest.raises(ValueError, match="SolveOptions: dt0 is needed with a constant step size"):
        control.SolveOptions(solver=control.RK4(), stepsize_controller=diffrax.ConstantStepSize())
    with pytest.raises(ValueError, match="SolveOptions: max_steps must be an integer >= 1"):
        control.SolveOptions(max_steps=0)
    with pytest.raises(TypeError, match="SolveOptions: solver must be a AbstractSolver, got str"):
        control.SolveOptions(solver="rk4")  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match="closed_loop_cost: t1 must be > 0"):
        control.closed_loop_cost(loop, -1.0, 0.0)
    with pytest.raises(ValueError, match=r"closed_loop_cost: error_weights must have shape \(2,\)"):
        control.closed_loop_cost(loop, 1.0, 0.0, error_weights=1.0)
    with pytest.raises(TypeError, match="closed_loop_cost: options must be a SolveOptions, got dict"):
        control.closed_loop_cost(loop, 1.0, 0.0, options={"dt0": 0.01})  # pyright: ignore[reportArgumentType]
    with pytest.raises(TypeError, match=r"simulate_closed_loop: loop must be a closed loop .*, got PlanarVehicle"):
        control.simulate_closed_loop(vehicle, 1.0)  # pyright: ignore[reportArgumentType]
