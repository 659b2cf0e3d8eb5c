"""Energy-optimal manoeuvres: the trust-region subproblem, the solvers on a known problem, a short manoeuvre."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx
import pytest
from scipy.optimize import minimize

from jaxprop.data import dumps_strict
from jaxprop.sim import (
    LBFGS,
    AbstractMinimiser,
    ExactNewton,
    Manoeuvre,
    NewtonTrustRegion,
    SurgeVehicle,
    Thruster,
    convergence_order,
    lbfgs,
    newton_trust_region,
    quadratic_steps,
    trust_region_step,
)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_trust_region_step_is_the_constrained_minimiser(seed):
    # Oracle: SciPy's SLSQP on min g.p + p.H.p/2 subject to |p|^2 <= radius^2, with an indefinite H.
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(5, 5))
    H = a + a.T
    g = rng.normal(size=5)
    radius = 0.7
    p = np.asarray(trust_region_step(g, H, radius))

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
    np.testing.assert_allclose(trust_region_step(g, H, 10.0), -np.linalg.solve(H, g), rtol=1e-14)


def test_trust_region_step_hard_case():
    # g orthogonal to the lowest eigenvector of an indefinite H, in a rotated basis. Oracle: Moré and Sorensen's
    # characterisation of the global minimiser, (H + sigma I) p = -g with sigma = -lambda_min = 1 (H + sigma I
    # positive semidefinite) and |p| = radius, the free component along the lowest eigenvector.
    rotation, _ = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))
    H = rotation @ np.diag([-1.0, 2.0, 3.0]) @ rotation.T
    g = rotation @ np.array([0.0, 1.0, 1.0])
    radius = 2.0
    p = np.asarray(trust_region_step(g, H, radius))
    assert np.linalg.norm(p) == pytest.approx(radius, rel=1e-12)
    np.testing.assert_allclose((H + np.eye(3)) @ p, -g, atol=1e-12)


def rosenbrock(x):
    return jnp.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2)


def test_solvers_on_rosenbrock():
    # Minimum at (1, 1). Newton converges quadratically there, in fewer iterations than L-BFGS (which, in two
    # dimensions with a memory of 10, is full BFGS and superlinear: it may also pass the quadratic-step test).
    x0 = np.array([-1.2, 1.0])  # the classic start
    newton = newton_trust_region(rosenbrock, x0, gtol=1e-10)
    quasi = lbfgs(rosenbrock, x0, gtol=1e-8)
    for r in (newton, quasi):
        assert r.converged and r.status == "converged" and r.grad_norm < 1e-8
        np.testing.assert_allclose(r.x, np.ones(2), atol=1e-6)
        assert r.value == pytest.approx(float(rosenbrock(jnp.asarray(r.x))), abs=1e-15)
    assert newton.quadratic
    assert newton.iterations < quasi.iterations
    assert newton.hessians == newton.iterations + 1  # one per accepted point, the start included
    # The history starts at x0: its value and gradient norm (the gradient is 2 (-215.6, -88) there).
    assert newton.history[0]["value"] == pytest.approx(24.2, rel=1e-12)
    assert newton.history[0]["grad_norm"] == pytest.approx(215.6, rel=1e-12)
    # The record is plain JSON.
    doc = json.loads(dumps_strict(newton.to_json()))
    assert doc["method"] == "newton-tr" and doc["quadratic"] is True and len(doc["history"]) == len(newton.history)


def test_exact_newton_is_an_optimistix_minimiser():
    # The same solver through optx.minimise (optimistix's own loop) takes the same steps as the stepped driver.
    x0 = jnp.array([-1.2, 1.0])
    solution = optx.minimise(lambda y, args: rosenbrock(y), ExactNewton(rosenbrock, gtol=1e-10), x0, max_steps=100)
    stepped = newton_trust_region(rosenbrock, x0, gtol=1e-10)
    np.testing.assert_allclose(np.asarray(solution.value), stepped.x, rtol=0, atol=1e-14)
    assert int(solution.stats["num_steps"]) == stepped.evaluations
    assert float(jnp.max(jnp.abs(jax.grad(rosenbrock)(solution.value)))) < 1e-10


def test_newton_at_a_kink_and_at_a_wall():
    # |x| has no point with a zero gradient: the steps close in on the kink at 0, to its rounding level, and the
    # budget runs out without a claim of convergence.
    kink = newton_trust_region(lambda x: jnp.sum(jnp.abs(x)), [1.0], max_iter=300)
    assert kink.status == "max_iter" and not kink.converged
    assert kink.grad_norm == 1.0 and abs(kink.x[0]) < 1e-12
    # -x up to a NaN wall at x = 1: every step across it is rejected, so the radius collapses at the wall.
    wall = newton_trust_region(lambda x: jnp.where(x[0] < 1.0, -x[0], jnp.nan), [0.0], max_iter=1000)
    assert wall.status == "collapsed" and not wall.converged
    assert 0 < 1.0 - wall.x[0] < 1e-12 and wall.value == pytest.approx(-1.0, abs=1e-12)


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
    assert report.pose_error < 0.02 and report.final_speed < 0.02
    assert report.voltage_excess_V == 0.0
    assert report.energy_J > 0
    assert report.energy_balance_J < 1e-3 * report.energy_J
    assert set(report.to_json()) == {
        "energy_J",
        "pose_error",
        "final_speed",
        "final_shaft_speed",
        "voltage_excess_V",
        "energy_balance_J",
    }
    # The gradient the solvers use against central differences of the objective, along one direction at the start.
    # Values and gradient from one compiled reverse-mode program (the value is the objective's forward pass), not an
    # op-by-op jax.grad plus a separate compilation of the objective for the two differences.
    value_and_grad = jax.jit(jax.value_and_grad(short_manoeuvre.objective))
    direction = np.linspace(1.0, -1.0, 8)
    h = 1e-5
    difference = (value_and_grad(z0 + h * direction)[0] - value_and_grad(z0 - h * direction)[0]) / (2 * h)
    derivative = value_and_grad(jnp.asarray(z0))[1] @ direction
    assert float(derivative) == pytest.approx(float(difference), rel=1e-6)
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
    with pytest.raises(ValueError, match="pose_scale"):
        Manoeuvre(SurgeVehicle.medusa(), thrusters, [1.0], horizon=4.0, intervals=4, substeps=2, pose_scale=0.0)


def test_solver_argument_errors():
    with pytest.raises(ValueError, match="x0"):
        newton_trust_region(rosenbrock, np.ones((2, 2)))
    with pytest.raises(ValueError, match="x0"):
        lbfgs(rosenbrock, [np.nan, 1.0])
    with pytest.raises(ValueError, match="max_iter"):
        newton_trust_region(rosenbrock, [0.0, 0.0], max_iter=0)
    with pytest.raises(ValueError, match="gtol"):
        lbfgs(rosenbrock, [0.0, 0.0], gtol=-1.0)


def test_the_minimisers_are_alternatives_of_one_abstract_base():
    # Both solvers through the one call of AbstractMinimiser, each its function's result; settings checked at once.
    def rosenbrock(x):
        return (1.0 - x[0]) ** 2 + 100.0 * (x[1] - x[0] ** 2) ** 2

    x0 = np.array([-1.2, 1.0])
    for minimiser, function in ((NewtonTrustRegion(), newton_trust_region), (LBFGS(memory=5), lbfgs)):
        assert isinstance(minimiser, AbstractMinimiser)
        got = minimiser.minimise(rosenbrock, x0)
        ref = lbfgs(rosenbrock, x0, memory=5) if function is lbfgs else function(rosenbrock, x0)
        assert got.converged and got.method == ref.method and np.array_equal(got.x, ref.x)
        np.testing.assert_allclose(got.x, [1.0, 1.0], atol=1e-6)
    with pytest.raises(ValueError, match="NewtonTrustRegion: max_iter"):
        NewtonTrustRegion(max_iter=0)
    with pytest.raises(ValueError, match="LBFGS: gtol"):
        LBFGS(gtol=-1.0)
