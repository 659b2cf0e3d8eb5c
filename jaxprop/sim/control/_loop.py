"""The one closed-loop core of `jaxprop.sim.control`: the solver options (`SolveOptions`), the state and the typed
outputs of a closed loop (`ClosedLoopState`, `ControlStep`, `ClosedLoopOutputs`), the abstract closed loop
(`AbstractClosedLoop`) and the one simulation (`simulate_closed_loop`) and one differentiable cost
(`closed_loop_cost`) that every kind of loop (surge `ClosedLoop`, planar `PlanarClosedLoop`) goes through.

A kind of loop is data to this core: its vehicle, thrusters and allocator, its `control` step (references, errors,
demands, allocated thrusts and voltages), its initial state, the names of its tracked errors (`errors`) and the
result type it is sampled into (`result_type`). Conventions as in `jaxprop.sim` (SI units; n in rev/s, V in V, both
signed; thrust in N, positive ahead; energies in J).
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from typing import Any, ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ..._core import Array, check_positive
from .._thruster import Thruster
from .._vehicle import ENERGY_TERMS, RK4, State, Vehicle, _rates, kinetic_energy

_ELECTRICAL = ENERGY_TERMS.index("electrical")


class SolveOptions(eqx.Module):
    """How a closed loop is integrated: the diffrax solver, its step-size controller, the first step, the step
    budget and the adjoint used when the cost is differentiated.

    **Arguments:**

    - `solver`: a `diffrax.AbstractSolver` (default `diffrax.Tsit5()`).
    - `stepsize_controller`: default `diffrax.PIDController(rtol, atol)` (the state mixes m, m/s, rev/s and J:
      `atol` applies to each). With `diffrax.ConstantStepSize()`, `dt0` is required.
    - `dt0`: the first (or, with a constant step size, every) step in s, > 0; None lets diffrax choose.
    - `rtol`, `atol`: tolerances of the default PID controller (> 0; unused when a controller is given).
    - `max_steps`: the solver's step budget (an integer >= 1).
    - `adjoint`: a `diffrax.AbstractAdjoint` (default `diffrax.RecursiveCheckpointAdjoint()`).

    `SolveOptions.fixed(dt)` is the fixed-step RK4 at dt s (stable below about 2.8 shaft time constants: 20 ms for a
    T200). Validated once, here: a ValueError or TypeError names the argument.
    """

    solver: diffrax.AbstractSolver
    stepsize_controller: diffrax.AbstractStepSizeController
    adjoint: diffrax.AbstractAdjoint
    dt0: float | None = eqx.field(static=True)
    max_steps: int = eqx.field(static=True)

    def __init__(
        self,
        solver: diffrax.AbstractSolver | None = None,
        stepsize_controller: diffrax.AbstractStepSizeController | None = None,
        dt0: float | None = None,
        rtol: float = 1e-7,
        atol: float = 1e-9,
        max_steps: int = 16384,
        adjoint: diffrax.AbstractAdjoint | None = None,
    ):
        kinds = (
            ("solver", solver, diffrax.AbstractSolver),
            ("stepsize_controller", stepsize_controller, diffrax.AbstractStepSizeController),
            ("adjoint", adjoint, diffrax.AbstractAdjoint),
        )
        for name, value, kind in kinds:
            if value is not None and not isinstance(value, kind):
                raise TypeError(f"SolveOptions: {name} must be a {kind.__name__}, got {type(value).__name__}")
        for name, value in (("rtol", rtol), ("atol", atol)):
            check_positive(f"SolveOptions: {name}", value)
        if dt0 is not None:
            check_positive("SolveOptions: dt0", dt0)
        if not (isinstance(max_steps, int) and max_steps >= 1):
            raise ValueError(f"SolveOptions: max_steps must be an integer >= 1, got {max_steps!r}")
        if stepsize_controller is None:
            stepsize_controller = diffrax.PIDController(rtol=rtol, atol=atol)
        if dt0 is None and isinstance(stepsize_controller, diffrax.ConstantStepSize):
            raise ValueError("SolveOptions: dt0 is needed with a constant step size")
        self.solver = diffrax.Tsit5() if solver is None else solver
        self.stepsize_controller = stepsize_controller
        self.adjoint = diffrax.RecursiveCheckpointAdjoint() if adjoint is None else adjoint
        self.dt0 = None if dt0 is None else float(dt0)
        self.max_steps = max_steps

    @classmethod
    def fixed(cls, dt: float, max_steps: int = 16384, adjoint: diffrax.AbstractAdjoint | None = None) -> SolveOptions:
        """The classic RK4 (`jaxprop.sim.RK4`) with a constant step of `dt` s."""
        return cls(RK4(), diffrax.ConstantStepSize(), dt0=dt, max_steps=max_steps, adjoint=adjoint)


class ClosedLoopState(eqx.Module):
    """The state of a closed loop with E tracked errors (surge: 1; planar: 2, surge speed then yaw rate).

    **Fields:** `plant` a `jaxprop.sim.State` (pose, velocity, shaft speeds in rev/s, energy accounts in J);
    `integral` (E,) the integrals of the errors, the PI states (m for a speed error, rad for a yaw-rate error);
    `squared_error` (E,) the integrals of their squares (m^2/s, rad^2/s), the tracking part of the cost.
    """

    plant: State
    integral: Array
    squared_error: Array


class ControlStep(eqx.Module):
    """One evaluation of a loop's control law (E tracked errors, M thrusters).

    **Fields:** `reference` (E,) the references (m/s for a speed, rad/s for a yaw rate); `error` (E,) reference
    minus actual, same units; `demand` (E,) the controllers' demands (N for a force, N m for a moment);
    `thrust_demand` (M,) the thrusts the allocator asks of each thruster in N; `voltage` (M,) the allocator's
    (soft-limited) motor voltages in V.
    """

    reference: Array
    error: Array
    demand: Array
    thrust_demand: Array
    voltage: Array


class ClosedLoopOutputs(eqx.Module):
    """What a closed loop does at (t, y): `control` the `ControlStep`, with the plant's `thrust` (M,) in N, its
    armature `current` (M,) in A and `kinetic` the kinetic energy of hull (with added mass) and rotors in J."""

    control: ControlStep
    thrust: Array
    current: Array
    kinetic: Array


class AbstractClosedLoop(eqx.Module):
    """A vehicle, its thrusters and a control law, as one diffrax vector field `f(t, y, args)` on a
    `ClosedLoopState` (`args` unused): at each evaluation the control step's voltages drive the plant's rates (those
    of `jaxprop.sim.simulate`), and the errors and their squares are integrated with the state.

    A concrete kind defines the fields `vehicle` and `thrusters`, the methods `control` and `initial_state`, and the
    class variables `errors` (the names of its E tracked errors) and `result_type` (the result
    `simulate_closed_loop` returns, built by its `from_run(loop, time, states, outputs, steps)`).
    """

    vehicle: eqx.AbstractVar[Vehicle]
    thrusters: eqx.AbstractVar[tuple[Thruster, ...]]
    errors: ClassVar[tuple[str, ...]]
    result_type: ClassVar[type]

    @abc.abstractmethod
    def control(self, t: ArrayLike, y: ClosedLoopState) -> ControlStep:
        """The control step at time t (s) and state y. Pure and jittable."""

    @abc.abstractmethod
    def initial_state(self) -> ClosedLoopState:
        """The state the loop starts from by default (at rest, zero integrals)."""

    def __call__(self, t: ArrayLike, y: ClosedLoopState, args: Any = None) -> ClosedLoopState:
        step = self.control(t, y)
        rates, _ = _rates(self.vehicle, self.thrusters, y.plant, step.voltage)
        return ClosedLoopState(plant=rates, integral=step.error, squared_error=step.error * step.error)

    def outputs(self, t: ArrayLike, y: ClosedLoopState) -> ClosedLoopOutputs:
        """`control(t, y)` with the plant's thrust, current and kinetic energy (a `ClosedLoopOutputs`)."""
        step = self.control(t, y)
        _, extras = _rates(self.vehicle, self.thrusters, y.plant, step.voltage)
        kinetic = kinetic_energy(self.vehicle, self.thrusters, y.plant)
        return ClosedLoopOutputs(control=step, thrust=extras["thrust"], current=extras["current"], kinetic=kinetic)


def _check_loop(caller: str, loop: Any) -> None:
    if not isinstance(loop, AbstractClosedLoop):
        raise TypeError(
            f"{caller}: loop must be a closed loop (ClosedLoop, PlanarClosedLoop), got {type(loop).__name__}"
        )


def _solve(
    caller: str,
    loop: AbstractClosedLoop,
    t1: ArrayLike,
    saveat: diffrax.SaveAt,
    y0: ClosedLoopState | None,
    options: SolveOptions | None,
) -> diffrax.Solution:
    """`diffrax.diffeqsolve` of `loop` from t = 0 (default `loop.initial_state()`) to t1 s; errors name `caller`."""
    _check_loop(caller, loop)
    if options is None:
        options = SolveOptions()
    elif not isinstance(options, SolveOptions):
        raise TypeError(f"{caller}: options must be a SolveOptions, got {type(options).__name__}")
    check_positive(f"{caller}: t1", t1)
    return diffrax.diffeqsolve(
        diffrax.ODETerm(loop),
        options.solver,
        t0=0.0,
        t1=jnp.asarray(t1),
        dt0=options.dt0,
        y0=loop.initial_state() if y0 is None else y0,
        saveat=saveat,
        stepsize_controller=options.stepsize_controller,
        max_steps=options.max_steps,
        adjoint=options.adjoint,
    )


@eqx.filter_jit
def _simulate_jit(loop: AbstractClosedLoop, t1, ts, y0, options) -> tuple[diffrax.Solution, ClosedLoopOutputs]:
    sol = _solve("simulate_closed_loop", loop, t1, diffrax.SaveAt(ts=ts), y0, options)
    if sol.ts is None or sol.ys is None:  # SaveAt(ts=...) always saves both
        raise RuntimeError("simulate_closed_loop: diffrax returned no saved times or states")
    return sol, jax.vmap(loop.outputs)(sol.ts, sol.ys)


def simulate_closed_loop(
    loop: AbstractClosedLoop,
    t1: ArrayLike,
    *,
    samples: int = 201,
    y0: ClosedLoopState | None = None,
    options: SolveOptions | None = None,
) -> Any:
    """Integrate `loop` (a `ClosedLoop` or a `PlanarClosedLoop`) from t = 0 to `t1` (s) with diffrax and sample it
    at `samples` equally spaced times.

    **Arguments:** `samples` an integer >= 2; `y0` the initial `ClosedLoopState` (default `loop.initial_state()`);
    `options` a `SolveOptions` (default: Tsit5 with a PID step-size controller at rtol 1e-7, atol 1e-9;
    `SolveOptions.fixed(dt)` for fixed RK4 steps). The gains, references and vehicle are traced: changing them
    reuses the compiled solve.

    **Returns:** the loop's `result_type` (`ClosedLoopResult` for `ClosedLoop`, `PlanarClosedLoopResult` for
    `PlanarClosedLoop`).
    """
    if not (isinstance(samples, int) and samples >= 2):
        raise ValueError(f"simulate_closed_loop: samples must be an integer >= 2, got {samples!r}")
    _check_loop("simulate_closed_loop", loop)
    check_positive("simulate_closed_loop: t1", t1)
    sol, outputs = _simulate_jit(loop, t1, jnp.linspace(0.0, t1, samples), y0, options)
    states = jax.tree.map(np.asarray, sol.ys)
    outputs = jax.tree.map(np.asarray, outputs)
    return loop.result_type.from_run(loop, np.asarray(sol.ts), states, outputs, int(sol.stats["num_accepted_steps"]))


def closed_loop_cost(
    loop: AbstractClosedLoop,
    t1: ArrayLike,
    energy_weight: ArrayLike,
    *,
    error_weights: ArrayLike | Sequence[float] | None = None,
    y0: ClosedLoopState | None = None,
    options: SolveOptions | None = None,
) -> Array:
    """The scalar cost `sum_k w_k integral_0^t1 e_k^2 dt + energy_weight E_electrical(t1)` of a closed-loop run, in
    m^2/s, over the loop's tracked errors e_k (`loop.errors`: surge speed in m/s; planar: surge speed, then yaw rate
    in rad/s).

    **Arguments:** `energy_weight` in m^2/s per J; `error_weights` (E,) the w_k (default all 1; for the planar
    yaw rate in m^2/rad^2); `y0`, `options` as for `simulate_closed_loop`.

    Both integrals are integrated with the state, so the cost is read at t1 alone. Differentiable with respect to
    everything in `loop` but the allocator's thrusters (`eqx.filter_grad`, or `jax.grad` of a function of the gains)
    through `diffrax.diffeqsolve` with `options.adjoint`; jit it with `eqx.filter_jit` or `jax.jit` of a function
    of the gains.
    """
    _check_loop("closed_loop_cost", loop)
    count = len(loop.errors)
    if error_weights is None:
        weights = jnp.ones(count)
    else:
        weights = jnp.asarray(error_weights, dtype=float)
        if weights.shape != (count,):
            raise ValueError(
                f"closed_loop_cost: error_weights must have shape ({count},) (one per error of {loop.errors}), "
                f"got {weights.shape}"
            )
    sol = _solve("closed_loop_cost", loop, t1, diffrax.SaveAt(t1=True), y0, options)
    final = jax.tree.map(lambda a: a[-1], sol.ys)
    return jnp.sum(weights * final.squared_error) + energy_weight * final.plant.energy[_ELECTRICAL]
