"""Closed loop in diffrax: thruster and vehicle vector fields, a speed controller with a thrust allocator built on the
inverse thrust map, and gradients of a closed-loop cost through the whole simulation.

Conventions (docs/conventions.md): SI units; n in rev/s and the motor voltage V in V, both signed (a left-handed
thruster runs ahead with n < 0 and V < 0); thrust T in N, positive ahead; surge speed u in m/s; energies in J.

**Vector fields.** `ThrusterField` and `VehicleField` are diffrax vector fields `f(t, y, args)` (use them as
`diffrax.ODETerm(field)`). They call the dynamics of `jaxprop.sim.Thruster.rates` and of the vehicle module (the
same function `jaxprop.sim.simulate` steps with RK4), so a diffrax solution and `simulate` integrate one set of
equations, energy accounts included. `RK4` is the classic fixed-step Runge-Kutta method as a diffrax solver: with
`diffrax.ConstantStepSize` it reproduces `simulate` step for step (tests/test_control.py).

**Closed loop.** `ClosedLoop` is the vector field of a `SurgeVehicle`, its thrusters and a `SpeedController`: at
every evaluation the controller demands a total thrust from the speed error (PI plus a model-based feed-forward
of the reference's acceleration and drag), the `ThrustAllocator` shares it among the thrusters and turns each share
into the steady-state voltage that gives it at the thruster's current advance speed (`jaxprop.sim.
voltage_for_thrust`), and a smooth saturation (`soft_limit`) keeps the voltage within the motor's limit while keeping
every derivative. The shaft dynamics are simulated, not assumed: the allocator's voltage is the steady-state one, the
shaft reaches it with its own time constant (about 10 ms for a T200).

**One core.** Every kind of closed loop (this surge loop, the planar one) is an `AbstractClosedLoop`
(`_loop.py`) and goes through the one `simulate_closed_loop` and the one `closed_loop_cost`, integrated as
the one `SolveOptions` says (default Tsit5 with a PID step-size controller; `SolveOptions.fixed(dt)` for RK4).

**Gradients.** `closed_loop_cost` (integrated squared speed errors plus a weight times the electrical energy) is
differentiable with respect to the controller's gains, the vehicle, the plant's thrusters and the reference through
`diffrax.diffeqsolve` (`diffrax.RecursiveCheckpointAdjoint` by default). The allocator's thrusters are constants of
the compiled program (see `ThrustAllocator`), not differentiable parameters.

**Planar closed loop** (differential thrust, no rudder). `PlanarClosedLoop` is the vector field of a
`jaxprop.sim.PlanarVehicle`, its thrusters, a surge-speed and a yaw-rate `SpeedController` (each PI plus the
feed-forward of its reference: `(m + X_a) du_ref/dt + X(u_ref)` in N, `(I_z + N_a) dr_ref/dt + N(r_ref)` in N m)
and two `SpeedProfile` references (m/s and rad/s). The `DifferentialAllocator` turns the force and moment demands
into per-thruster thrusts, the minimum-norm solution of `[1 ... 1; -y_1 ... -y_M] T = [X; N]`, then into voltages
as `ThrustAllocator` does. `simulate_closed_loop` of a `PlanarClosedLoop` returns a `PlanarClosedLoopResult`;
its `closed_loop_cost` weighs the integrated squared surge and yaw-rate errors by `error_weights`.
"""

from ._fields import (
    PiecewiseConstant as PiecewiseConstant,
    ThrusterField as ThrusterField,
    VehicleField as VehicleField,
)
from ._law import (
    SpeedController as SpeedController,
    SpeedProfile as SpeedProfile,
    ThrustAllocator as ThrustAllocator,
    soft_limit as soft_limit,
)
from ._loop import (
    AbstractClosedLoop as AbstractClosedLoop,
    ClosedLoopOutputs as ClosedLoopOutputs,
    ClosedLoopState as ClosedLoopState,
    ControlStep as ControlStep,
    SolveOptions as SolveOptions,
    closed_loop_cost as closed_loop_cost,
    simulate_closed_loop as simulate_closed_loop,
)
from ._planar import (
    DifferentialAllocator as DifferentialAllocator,
    PlanarClosedLoop as PlanarClosedLoop,
    PlanarClosedLoopResult as PlanarClosedLoopResult,
)
from ._surge import ClosedLoop as ClosedLoop, ClosedLoopResult as ClosedLoopResult

__all__ = [
    "AbstractClosedLoop",
    "ClosedLoop",
    "ClosedLoopOutputs",
    "ClosedLoopResult",
    "ClosedLoopState",
    "ControlStep",
    "DifferentialAllocator",
    "PiecewiseConstant",
    "PlanarClosedLoop",
    "PlanarClosedLoopResult",
    "SolveOptions",
    "SpeedController",
    "SpeedProfile",
    "ThrustAllocator",
    "ThrusterField",
    "VehicleField",
    "closed_loop_cost",
    "simulate_closed_loop",
    "soft_limit",
]
