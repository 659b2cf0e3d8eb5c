"""The thruster FMU (jaxprop.export.export_fmu) in FMPy against jaxprop's own simulation and an adaptive ODE solver."""

import shutil
import zipfile
from pathlib import Path

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop import export as ex, sim as jv
from jaxprop.sim import Thruster

fmpy = pytest.importorskip("fmpy")
validation = pytest.importorskip("fmpy.validation")

if shutil.which("cc") is None and shutil.which("gcc") is None:
    pytest.skip("no C compiler (cc or gcc) on PATH: the FMU cannot be built", allow_module_level=True)

HEADERS = Path(fmpy.__file__).parent / "c-code"
INTERVAL, MAX_STEP, V_A = 1e-3, 1e-4, 0.6
#: A voltage step (0 -> 12 V at 20 ms) and a reversal (12 -> -12 V at 120 ms): repeated times make steps in FMPy.
SIGNAL = [(0.0, 0.0), (0.02, 0.0), (0.02, 12.0), (0.12, 12.0), (0.12, -12.0), (0.25, -12.0)]
STOP = 0.25


@pytest.fixture(scope="module")
def thruster(models):
    return Thruster.t200(models["O"])


@pytest.fixture(scope="module")
def fmu(thruster, tmp_path_factory):
    return ex.export_fmu(thruster, tmp_path_factory.mktemp("fmu") / "t200.fmu", max_step=MAX_STEP, fmi_headers=HEADERS)


@pytest.fixture(scope="module")
def fmpy_result(fmu):
    signal = np.array(
        [(t, v, V_A) for t, v in SIGNAL], dtype=[("time", float), ("voltage", float), ("advance_speed", float)]
    )
    outputs = ["shaft_speed", "thrust", "torque", "current", "electrical_power", "shaft_power"]
    return fmpy.simulate_fmu(
        str(fmu), start_time=0.0, stop_time=STOP, output_interval=INTERVAL, input=signal, output=outputs
    )


def voltage_after(t):
    """The signal's value just after time t (the value FMPy applies at a communication point)."""
    value = SIGNAL[0][1]
    for time, v in SIGNAL:
        if time <= t + 1e-12:
            value = v
    return value


def test_fmu_validates(fmu):
    assert validation.validate_fmu(str(fmu)) == []
    with zipfile.ZipFile(fmu) as zf:
        names = set(zf.namelist())
    assert {"modelDescription.xml", "binaries/linux64/jaxprop_thruster.so", "sources/jaxprop_thruster.c"} <= names
    md = fmpy.read_model_description(str(fmu))
    causality = {v.name: v.causality for v in md.modelVariables}
    assert causality["voltage"] == causality["advance_speed"] == "input"
    assert {k for k, c in causality.items() if c == "output"} == {
        "shaft_speed",
        "thrust",
        "torque",
        "current",
        "electrical_power",
        "shaft_power",
    }


def test_fmu_matches_jaxprop_simulation(thruster, fmpy_result):
    """Same RK4 and the same step as jaxprop.sim.simulate (a surge vehicle so heavy that its speed, hence v_a,
    stays constant): the shaft speed agrees to rounding (1e-10 of its range), the outputs likewise."""
    res = fmpy_result
    steps = round(STOP / INTERVAL)
    assert res.size == steps + 1 and np.allclose(res["time"], INTERVAL * np.arange(steps + 1), atol=1e-12)
    voltages = np.array([voltage_after(k * INTERVAL) for k in range(steps)])[:, None]
    vehicle = jv.SurgeVehicle(mass=1e300)
    state = jv.initial_state(vehicle, [thruster], velocity=[V_A])
    traj = jv.simulate(vehicle, [thruster], voltages, MAX_STEP, substeps=round(INTERVAL / MAX_STEP), state=state)
    n_ref = np.asarray(traj.shaft_speed[:: round(INTERVAL / MAX_STEP), 0])
    assert np.all(np.asarray(traj.velocity) == V_A)  # v_a held exactly
    span = np.max(np.abs(n_ref))
    assert span > 50  # the step spins the shaft up to ~50 rev/s, the reversal to the opposite sign
    assert n_ref[-1] < -0.9 * span / 1.1 and np.max(n_ref) > 0.9 * span / 1.1
    assert np.max(np.abs(res["shaft_speed"] - n_ref)) <= 1e-10 * span
    # Outputs at each sample: from n there and the voltage held over the step that led to it.
    applied = np.concatenate([voltages[:1, 0], voltages[:, 0]])
    _, flows = thruster.rates(applied, n_ref, V_A)
    torque = np.asarray(thruster.propeller.torque(n_ref, V_A))
    for name, ref in (
        ("thrust", flows.thrust),
        ("current", flows.current),
        ("electrical_power", flows.electrical),
        ("shaft_power", flows.shaft),
        ("torque", torque),
    ):
        ref = np.asarray(ref)
        assert np.max(np.abs(res[name] - ref)) <= 1e-9 * np.max(np.abs(ref)), name


def test_fmu_matches_an_adaptive_solver(thruster, fmpy_result):
    """Against diffrax's Tsit5 at rtol = atol = 1e-11 on each constant-voltage piece: the FMU's RK4 with 0.1 ms
    steps (the shaft time constant is about 10 ms) is within 1e-7 of the range of n."""
    f = jax.jit(lambda t, n, v: thruster.shaft_acceleration(v, n, V_A))
    times = INTERVAL * np.arange(round(STOP / INTERVAL) + 1)
    n_ref = np.zeros_like(times)
    pieces = [(0.0, 0.02, 0.0), (0.02, 0.12, 12.0), (0.12, STOP, -12.0)]
    n0 = jnp.asarray(0.0)
    for start, end, volt in pieces:
        at = times[(times >= start - 1e-12) & (times <= end + 1e-12)]
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(f),
            diffrax.Tsit5(),
            start,
            end,
            1e-5,
            n0,
            args=jnp.asarray(volt),
            saveat=diffrax.SaveAt(ts=jnp.asarray(at)),
            max_steps=100_000,
            stepsize_controller=diffrax.PIDController(rtol=1e-11, atol=1e-11),
        )
        assert sol.ys is not None
        n_ref[(times >= start - 1e-12) & (times <= end + 1e-12)] = np.asarray(sol.ys)
        n0 = sol.ys[-1]
    err = np.max(np.abs(fmpy_result["shaft_speed"] - n_ref))
    assert err <= 1e-7 * np.max(np.abs(n_ref))
    # The steady speed at 12 V (Thruster.steady_speed, bisection) is nearly reached before the reversal: 100 ms
    # are about 8 time constants of the shaft (measured: 2.8e-4 short).
    steady = thruster.steady_speed(12.0, V_A)
    k = round(0.12 / INTERVAL)
    assert fmpy_result["shaft_speed"][k] == pytest.approx(steady, rel=1e-3)
    assert fmpy_result["shaft_speed"][k] < steady


def test_default_preset_and_bad_input(tmp_path):
    paper = jp.resolve("paper")
    path = ex.export(
        paper, "fmu", tmp_path / "paper.fmu", fmi_headers=HEADERS, model_identifier="paper_t200", preset="t200"
    )
    assert validation.validate_fmu(str(path)) == []
    assert "L-model" in fmpy.read_model_description(str(path)).description
    with pytest.raises(FileNotFoundError, match=r"fmi2Functions\.h"):
        ex.export_fmu(paper, tmp_path / "a.fmu", fmi_headers=tmp_path, preset="t200")
    with pytest.raises(FileNotFoundError, match="compiler"):
        ex.export_fmu(paper, tmp_path / "a.fmu", fmi_headers=HEADERS, compiler="no-such-cc-jaxprop", preset="t200")
    with pytest.raises(ValueError, match="max_step"):
        ex.export_fmu(paper, tmp_path / "a.fmu", max_step=0.0, preset="t200")
    with pytest.raises(ValueError, match="model_identifier"):
        ex.export_fmu(paper, tmp_path / "a.fmu", model_identifier="my thruster", preset="t200")
    with pytest.raises(ValueError, match="motor"):
        ex.export_fmu(jp.Propeller(jp.LModel.paper(), 0.076), tmp_path / "a.fmu")
    with pytest.raises(ValueError, match=r"\.fmu"):
        ex.export_fmu(paper, tmp_path / "a.zip", preset="t200")
    with pytest.raises(ValueError, match="preset"):
        ex.export_fmu(paper, tmp_path / "a.fmu", fmi_headers=HEADERS)  # a model alone: no thruster invented
    assert not list(tmp_path.glob("a.*"))


def test_fmu_refuses_a_substep_out_of_range(fmu):
    """A master setting max_step outside [1e-6, 1] s (1e-300 froze the shaft with fmi2OK, 1e-12 hung), or a
    communication step of more than 10^8 substeps, gets an error from the FMU, not a frozen or endless run."""
    variable = next(v for v in fmpy.read_model_description(str(fmu)).modelVariables if v.name == "max_step")
    assert (float(variable.min), float(variable.max)) == (1e-6, 1.0)
    for value in (1e-300, 1e-12, 2.0):
        with pytest.raises(fmpy.fmi1.FMICallException, match="fmi2ExitInitializationMode failed"):
            fmpy.simulate_fmu(
                str(fmu), stop_time=1e-3, output_interval=1e-3, start_values={"max_step": value}, validate=False
            )
    # 1e-6 s substeps and a 200 s communication step: 2e8 substeps, refused by fmi2DoStep.
    with pytest.raises(fmpy.fmi1.FMICallException, match="fmi2DoStep failed"):
        fmpy.simulate_fmu(
            str(fmu), stop_time=200.0, output_interval=200.0, start_values={"max_step": 1e-6}, validate=False
        )
