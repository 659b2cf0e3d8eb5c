"""Energy-optimal manoeuvres: the trust-region subproblem, the solvers on a known problem, a short manoeuvre."""

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import minimize

from jaxprop.optimal import (
    Manoeuvre,
    _trust_region_step,
    convergence_order,
    lbfgs,
    newton_trust_region,
    quadratic_steps,
)
from jaxprop.thruster import Thruster
from jaxprop.vehicle import SurgeVehicle


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_trust_region_step_is_the_constrained_minimiser(seed):
    # Oracle: SciPy's SLSQP on min g.p + p.H.p/2 subject to |p|^2 <= radius^2, with an indefinite H.
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(5, 5))
    H = a + a.T
    g = rng.normal(size=5)
    radius = 0.7
    p = _trust_region_step(g, H, radius)

    def model(x):
        return g @ x + 0.5 * x @ H @ x

    best = min(
        (
            minimize(model, x0, constraints=[{"type": "ineq", "fun": lambda x: radius**2 - x @ x}], method="SLSQP")
            for x0 in rng.normal(size=(8, 5)) * 0.2
        ),
        key=lambda r: r.fun,
    )
    # SLSQP may end a hair outside the ball: project its answer back before comparing.
    x_best = best.x * min(1.0, radius / np.linalg.norm(best.x))
    assert np.linalg.norm(p) <= radius * (1 + 1e-9)
    assert model(p) <= model(x_best) + 1e-9


def test_trust_region_step_is_newton_inside():
    H = np.diag([2.0, 5.0, 9.0])
    g = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(_trust_region_step(g, H, 10.0), -np.linalg.solve(H, g), rtol=1e-14)


def rosenbrock(x):
    return jnp.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2)


def test_solvers_on_rosenbrock():
    # Minimum at (1, 1). Newton converges quadratically there, in fewer iterations than L-BFGS (which, in two
    # dimensions with a memory of 10, is full BFGS and superlinear: it may also pass the quadratic-step test).
    x0 = np.array([-1.2, 1.0])  # the classic start
    newton = newton_trust_region(rosenbrock, x0, gtol=1e-10)
    quasi = lbfgs(rosenbrock, x0, gtol=1e-8)
    for r in (newton, quasi):
        assert r.converged
        np.testing.assert_allclose(r.x, np.ones(2), atol=1e-6)
    assert newton.quadratic
    assert newton.iterations < quasi.iterations


def test_convergence_detectors():
    quadratic = [1.0, 0.3, 0.05, 2.5e-3, 6e-6, 4e-11]
    linear = [1.0 * 0.5**k for k in range(40)]
    assert quadratic_steps(quadratic) >= 2 and quadratic_steps(linear) == 0
    assert convergence_order(linear) == pytest.approx(1.0, abs=1e-9)
    assert convergence_order(quadratic) > 1.5


@pytest.fixture(scope="module")
def short_manoeuvre(paper_l):
    # 1.5 m in 4 s, rest to rest: 8 voltage intervals, 25 RK4 steps of 20 ms each.
    return Manoeuvre(
        SurgeVehicle.medusa(),
        [Thruster.t200(paper_l)],
        [1.5],
        horizon=4.0,
        intervals=8,
        substeps=25,
        penalty=1.0,
        pose_scale=0.05,
        speed_scale=0.05,
    )


def test_short_manoeuvre_converges(short_manoeuvre):
    # Stated start: 0.3 V_max for the first half, -0.05 V_max for the second.
    z0 = np.array([0.3] * 4 + [-0.05] * 4)
    newton = newton_trust_region(short_manoeuvre.objective, z0, max_iter=60)
    assert newton.converged and newton.grad_norm < 1e-9
    assert newton.quadratic  # the L-model gives Newton its quadratic convergence
    report = short_manoeuvre.report(newton.x)
    # The penalty leaves the terminal conditions met to about a centimetre (pose_scale^2 / penalty x dE/dx).
    assert report["pose_error"] < 0.02 and report["final_speed"] < 0.02
    assert report["voltage_excess_V"] == 0.0
    assert report["energy_J"] > 0
    assert report["energy_balance_J"] < 1e-3 * report["energy_J"]
    # L-BFGS from the same start reaches the same minimum.
    quasi = lbfgs(short_manoeuvre.objective, z0, max_iter=2000)
    assert quasi.converged
    assert quasi.value == pytest.approx(newton.value, rel=1e-8)
    np.testing.assert_allclose(quasi.x, newton.x, atol=1e-5)
    # Braking at the end: the last intervals reverse the motor (the shaft passes through n = 0).
    trajectory = short_manoeuvre.rollout(newton.x)
    assert float(jnp.min(trajectory.shaft_speed)) < 0 < float(jnp.max(trajectory.shaft_speed))


def test_manoeuvre_errors(paper_l):
    thrusters = [Thruster.t200(paper_l)]
    with pytest.raises(ValueError, match="target"):
        Manoeuvre(SurgeVehicle.medusa(), thrusters, [1.0, 2.0], horizon=4.0, intervals=4, substeps=2)
    with pytest.raises(ValueError, match="horizon"):
        Manoeuvre(SurgeVehicle.medusa(), thrusters, [1.0], horizon=-4.0, intervals=4, substeps=2)
    with pytest.raises(ValueError, match="intervals"):
        Manoeuvre(SurgeVehicle.medusa(), thrusters, [1.0], horizon=4.0, intervals=0, substeps=2)
