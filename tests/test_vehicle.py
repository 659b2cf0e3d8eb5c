"""Vehicles: energy balance of a simulated manoeuvre, physical laws, derivatives against finite differences."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import CompileCounter

from jaxprop.sim import ENERGY_TERMS, PlanarVehicle, SurgeVehicle, Thruster, final_state, initial_state, simulate


@pytest.fixture(scope="module")
def pair(paper_l):
    # Counter-rotating pair: port left-handed, starboard right-handed.
    return [Thruster.t200(paper_l, handedness="left"), Thruster.t200(paper_l)]


def planar_voltages(count=8):
    # Port ahead is a negative voltage (left-handed); both shafts reverse half-way (crash back, n through 0).
    t = np.linspace(0.0, 1.0, count)
    return np.stack([-10.0 * np.cos(np.pi * t) - 2.0, 12.0 * np.cos(np.pi * t)], axis=1)


@pytest.mark.parametrize("planar", [False, True])
def test_energy_balance_to_integrator_accuracy(paper_l, pair, planar):
    # E_electrical = copper + friction + propeller dissipation + hull drag - wake gain + change of kinetic energy.
    # RK4 integrates the accounts with the state, so the balance error is O(dt^4): halving dt divides it by ~16.
    if planar:
        vehicle, thrusters, volts = PlanarVehicle.medusa(wake_fraction=0.1), pair, planar_voltages()
    else:
        vehicle, thrusters = SurgeVehicle.medusa(wake_fraction=0.1), [Thruster.t200(paper_l)]
        volts = np.array([[12.0], [12.0], [6.0], [-8.0], [-8.0], [0.0]])
    errors = []
    for substeps in (100, 200):  # 1 s intervals, dt = 0.01 s and 0.005 s
        tr = simulate(vehicle, thrusters, volts, 1.0 / substeps, substeps)
        e_in = float(tr.energy_term("electrical")[-1])
        errors.append(float(jnp.max(jnp.abs(tr.energy_balance()))))
        # Every loss is non-negative (passive L-model, drag opposes motion) and the wake gives energy back.
        for name in ("copper", "friction", "propeller", "hull"):
            assert np.all(np.diff(np.asarray(tr.energy_term(name))) >= -1e-12), name
    assert e_in > 100.0  # a real manoeuvre: hundreds of joules in
    assert errors[1] < 1e-5 * e_in
    assert 10.0 < errors[0] / errors[1] < 24.0  # fourth order


def test_coriolis_does_no_work(pair):
    # Without drag and with the motors off and shafts stopped, free planar motion keeps its kinetic energy
    # (the Coriolis and centripetal terms of a diagonal mass matrix are workless), to RK4 accuracy.
    vehicle = PlanarVehicle(17.0, 1.0, added_mass=(20.0, 30.0, 8.69))
    state = initial_state(vehicle, pair, velocity=[1.0, -0.3, 0.4])
    shafts_locked = [
        Thruster(t.propeller.__class__(t.propeller.model, t.propeller.diameter, 1e-9), t.motor) for t in pair
    ]
    tr = simulate(vehicle, shafts_locked, np.zeros((4, 2)), 0.01, 100, state=state)
    kinetic = np.asarray(tr.kinetic)
    assert np.max(np.abs(kinetic - kinetic[0])) < 1e-9 * kinetic[0]
    # ... while the velocity components do change (the vehicle turns).
    assert abs(float(tr.velocity[-1, 1]) - (-0.3)) > 0.05


def test_steady_surge_speed(paper_l):
    # Constant voltage for long enough: thrust balances drag, the shaft's torque balance holds.
    vehicle = SurgeVehicle.medusa()
    thruster = Thruster.t200(paper_l)
    tr = simulate(vehicle, [thruster], np.full((30, 1), 10.0), 0.01, 100)
    u, n = float(tr.velocity[-1, 0]), float(tr.shaft_speed[-1, 0])
    thrust = float(thruster.propeller.thrust(n, u))
    drag = float(vehicle.drag_force(jnp.array([u]))[0])
    assert thrust == pytest.approx(drag, rel=1e-6)
    assert float(thruster.shaft_acceleration(10.0, n, u)) == pytest.approx(0.0, abs=1e-6)
    assert 0.5 < u < 2.0  # a MEDUSA-class speed, m/s


def test_final_state_matches_trajectory(pair):
    vehicle = PlanarVehicle.medusa()
    volts = planar_voltages()
    tr = simulate(vehicle, pair, volts, 0.02, 10)
    final = final_state(vehicle, pair, volts, 0.02, 10)
    np.testing.assert_allclose(final.pose, tr.pose[-1], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(final.energy, tr.energy[-1], rtol=1e-13, atol=1e-13)
    # Both compile once per shape: other voltages, another step and other vehicle parameters (all traced) reuse the
    # compiled programs, tracing nothing (called outside jit, they once retraced their scan at every call).
    with CompileCounter() as counter:
        heavier = PlanarVehicle.medusa(mass=20.0)
        again = simulate(heavier, pair, -volts, 0.01, 10)
        again_final = final_state(heavier, pair, -volts, 0.01, 10)
    assert (counter.traces, counter.compiles) == (0, 0)
    np.testing.assert_allclose(again_final.pose, again.pose[-1], rtol=1e-13, atol=1e-13)


def test_rollout_gradient_against_finite_differences(pair):
    # d(final pose, energy)/d(voltages) by reverse mode against central differences, on a manoeuvre that starts at
    # rest with the shafts stopped and reverses both shafts (n crosses 0).
    vehicle = PlanarVehicle.medusa()
    volts = jnp.asarray(planar_voltages(6))

    def f(v):
        s = final_state(vehicle, pair, v, 0.02, 10)
        return jnp.concatenate([s.pose, s.energy[:1] / 100.0])

    tr = simulate(vehicle, pair, volts, 0.02, 10)
    assert np.min(np.asarray(tr.shaft_speed[:, 1])) < 0 < np.max(np.asarray(tr.shaft_speed[:, 1]))
    jac = np.asarray(jax.jit(jax.jacrev(f))(volts)).reshape(4, -1)
    h = 1e-5
    flat = np.asarray(volts).ravel()
    # All central differences in one jitted, vmapped call.
    steps = h * np.eye(flat.size)
    both = jax.jit(jax.vmap(lambda x: f(x.reshape(volts.shape))))(
        jnp.asarray(np.concatenate([flat + steps, flat - steps]))
    )
    plus, minus = np.split(np.asarray(both), 2)
    fd = ((plus - minus) / (2 * h)).T
    np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-8)


def test_derivatives_finite_at_rest(paper_l):
    # All voltages 0 from rest: n = 0 and v_a = 0 at every step. Gradient and Hessian of the final speed and energy
    # are finite (no NaN from atan2 or sqrt at the origin), and the gradient is the linear response.
    vehicle = SurgeVehicle.medusa()
    thrusters = [Thruster.t200(paper_l)]

    def f(v):
        s = final_state(vehicle, thrusters, v, 0.02, 5)
        return jnp.stack([s.velocity[0], s.energy[0]])

    zero = jnp.zeros((4, 1))

    @jax.jit
    def derivatives(v):
        # jax.hessian is jacfwd of jacrev: the same forward-over-reverse Hessian, with the reverse-mode Jacobian as
        # its aux, so that both come from one compiled program instead of two op-by-op transformations.
        def jacobian(x):
            j = jax.jacrev(f)(x)
            return j, j

        return jax.jacfwd(jacobian, has_aux=True)(v)

    hess, jac = (np.asarray(a) for a in derivatives(zero))
    assert np.all(np.isfinite(jac)) and np.all(np.isfinite(hess))
    # At rest the thrust is quadratic in n: to first order a voltage moves the shaft but not the vehicle.
    assert np.max(np.abs(jac[0])) < 1e-12
    # Energy V i with i = V / R at rest: d^2 E / dV^2 > 0 on the diagonal.
    assert np.all(np.diag(hess[1].reshape(4, 4)) > 0)


def test_parameter_gradient(paper_l):
    # Differentiable with respect to the vehicle's parameters: d(final x)/d(mass) against central differences.
    thrusters = [Thruster.t200(paper_l)]
    volts = np.full((5, 1), 8.0)

    def x_final(vehicle):
        return final_state(vehicle, thrusters, volts, 0.02, 10).pose[0]

    vehicle = SurgeVehicle.medusa()
    grad = eqx.filter_grad(x_final)(vehicle).mass
    h = 1e-4
    fd = (float(x_final(SurgeVehicle.medusa(mass=17.0 + h))) - float(x_final(SurgeVehicle.medusa(mass=17.0 - h)))) / (
        2 * h
    )
    assert float(grad) == pytest.approx(fd, rel=1e-6)
    assert float(grad) < 0  # heavier is slower


def test_errors_name_the_argument(paper_l, pair):
    vehicle = PlanarVehicle.medusa()
    with pytest.raises(ValueError, match="voltages"):
        simulate(vehicle, pair, np.zeros((4, 3)), 0.01, 2)
    with pytest.raises(ValueError, match="substeps"):
        simulate(vehicle, pair, np.zeros((4, 2)), 0.01, 0)
    with pytest.raises(ValueError, match="dt"):
        simulate(vehicle, pair, np.zeros((4, 2)), -0.01, 2)
    with pytest.raises(ValueError, match="thruster_y"):
        simulate(vehicle, pair[:1], np.zeros((4, 1)), 0.01, 2)
    with pytest.raises(ValueError, match="wake_fraction"):
        SurgeVehicle(17.0, wake_fraction=1.0)
    with pytest.raises(ValueError, match="added_mass"):
        PlanarVehicle(17.0, 1.0, added_mass=(1.0, 2.0))
    with pytest.raises(ValueError, match="energy term"):
        simulate(vehicle, pair, np.zeros((2, 2)), 0.01, 2).energy_term("heat")
    assert len(ENERGY_TERMS) == 6


@pytest.mark.parametrize("kind", ["O", "O-harmonic", "H", "1Q"])
def test_any_model_balances_energy(models, kind):
    # The energy identity holds for any coefficient model (it does not need passivity), both handednesses.
    from jaxprop.analysis import open_water_extension

    base = models["O"]
    model = {
        "O": base,
        "O-harmonic": base.with_evaluation("harmonic"),
        "H": models["H"],
        "1Q": open_water_extension(base),
    }[kind]
    thrusters = [Thruster.t200(model, handedness="left"), Thruster.t200(model)]
    tr = simulate(PlanarVehicle.medusa(), thrusters, planar_voltages(), 0.01, 100)
    e_in = float(tr.energy_term("electrical")[-1])
    assert e_in > 100.0
    assert float(jnp.max(jnp.abs(tr.energy_balance()))) < 1e-4 * e_in
    assert np.all(np.isfinite(np.asarray(tr.pose)))


def test_float32_simulation_in_a_fresh_process():
    # Without x64 (the library never turns it on) the simulation runs in float32: finite gradients, also from rest,
    # and the energy balance to float32 accuracy (1e-3 of the energy in, against about 1e-4 observed).
    import subprocess
    import sys

    code = """
import jax, jax.numpy as jnp, numpy as np, jaxprop as jp
from jaxprop.sim import Thruster
from jaxprop.sim import PlanarVehicle, simulate, final_state
ths = [Thruster.t200(jp.LModel.paper(), handedness="left"), Thruster.t200(jp.LModel.paper())]
V = np.stack([np.linspace(-8, 4, 6), np.linspace(10, -4, 6)], axis=1)
tr = simulate(PlanarVehicle.medusa(), ths, V, 0.02, 25)
f = lambda v: final_state(PlanarVehicle.medusa(), ths, v, 0.02, 25).energy[0]
grad = jax.jit(jax.grad(f))  # one compilation for both points (same shapes)
g = grad(jnp.asarray(V, jnp.float32))
g0 = grad(jnp.zeros((6, 2), jnp.float32))
print(tr.pose.dtype, g.dtype, float(jnp.max(jnp.abs(tr.energy_balance()))) / float(tr.energy_term("electrical")[-1]),
      bool(jnp.all(jnp.isfinite(g)) and jnp.all(jnp.isfinite(g0))))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out[0] == "float32" and out[1] == "float32"
    assert float(out[2]) < 1e-3
    assert out[3] == "True"
