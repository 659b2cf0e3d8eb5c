"""Thrust maps (jaxprop/export/thrust_map/): the inverse thrust map tabulated on a (T, v_a) grid, read back, and
its stated interpolation error checked against the exact inverse and SciPy's bilinear interpolation."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy.interpolate
import scipy.optimize

import jaxprop as jp
from jaxprop import export as ex
from jaxprop.cli import main
from jaxprop.sim import Thruster

REPO = Path(__file__).resolve().parents[1]
L_FIT = str(REPO / "fits" / "results" / "b4-70-pd1.4.json")
RNG = np.random.default_rng(16)


@pytest.fixture(scope="module")
def thruster():
    """The T200 preset of the bundled B4-70 P/D 1.4 L-fit (what `jaxprop export L_FIT --format thrust-map` maps)."""
    return Thruster.t200(jp.resolve(L_FIT).model())


@pytest.fixture(scope="module")
def maps(thruster, tmp_path_factory):
    """Default grids (41 x 21), both thrust axes, both file formats (one compiled inverse for all of them)."""
    folder = tmp_path_factory.mktemp("maps")
    out = {}
    fit = jp.resolve(L_FIT)
    for axis in ("linear", "sqrt"):
        for suffix in ("json", "csv"):
            path = ex.export(fit, "thrust-map", folder / f"{axis}.{suffix}", thrust_axis=axis, preset="t200")
            out[axis, suffix] = ex.read_thrust_map(path)
    return out


#: Every oracle evaluation is padded to this many points, so that the inverse compiles once for all of them.
ORACLE_POINTS = 2**15


def exact(thruster, thrust, v_a):
    """The exact inverse (the public `jaxprop.voltage_for_thrust`) at `(thrust, v_a)`, broadcast."""
    thrust, v_a = np.broadcast_arrays(np.asarray(thrust, dtype=float), np.asarray(v_a, dtype=float))
    shape, size = thrust.shape, thrust.size
    assert size <= ORACLE_POINTS
    pad = np.zeros(ORACLE_POINTS - size)
    s = jp.voltage_for_thrust(thruster, np.concatenate([thrust.ravel(), pad]), np.concatenate([v_a.ravel(), pad]))
    return {name: np.asarray(getattr(s, name))[:size].reshape(shape) for name in ("shaft_speed", "voltage", "current")}


def coordinate(thrust, axis):
    thrust = np.asarray(thrust, dtype=float)
    return thrust if axis == "linear" else np.sign(thrust) * np.sqrt(np.abs(thrust))


def random_points(tm, count=20000):
    """Points uniform in the map's interpolation coordinates (coordinate(T), v_a)."""
    lo, hi = coordinate([tm.thrust[0], tm.thrust[-1]], tm.thrust_axis)
    u = RNG.uniform(lo, hi, count)
    thrust = u if tm.thrust_axis == "linear" else np.sign(u) * u * u
    return thrust, RNG.uniform(tm.v_a[0], tm.v_a[-1], count)


def test_default_range_is_the_16v_bollard_thrust(thruster):
    # Oracle: the steady shaft speed at 16 V and v_a = 0 by SciPy's brentq on dn/dt, its thrust rounded down to 3
    # significant digits.
    n = scipy.optimize.brentq(lambda n: float(thruster.shaft_acceleration(16.0, n, 0.0)), 1.0, 200.0, xtol=1e-12)
    t_b = float(thruster.propeller.thrust(n, 0.0))
    assert 51.4 < t_b < 51.7  # the preset matches the measured 51.44 N at 23.83 A (the steady state is at 15.97 V)
    assert ex.default_thrust_range(thruster) == (-51.5, 51.5)


@pytest.mark.parametrize("axis", ["linear", "sqrt"])
def test_round_trip_at_the_nodes(maps, thruster, axis):
    tm = maps[axis, "json"]
    assert tm.thrust_axis == axis
    # The axes asked for: uniform in T or in sign(T) sqrt|T| (51.5 N ends), v_a uniform over [-2, 2]; 0 a node.
    u = np.linspace(-1.0, 1.0, 41) * (51.5 if axis == "linear" else math.sqrt(51.5))
    expected = u if axis == "linear" else np.sign(u) * u * u
    assert np.allclose(tm.thrust, expected, rtol=0, atol=1e-12)
    assert np.allclose(tm.v_a, np.linspace(-2.0, 2.0, 21), rtol=0, atol=1e-15)
    assert tm.thrust[20] == 0.0 and tm.v_a[10] == 0.0
    # Table values: the exact inverse (the public voltage_for_thrust, evaluated here) at the nodes, to 1e-12.
    tt, vv = np.meshgrid(tm.thrust, tm.v_a, indexing="ij")
    ref = exact(thruster, tt, vv)
    assert set(tm.tables) == {"shaft_speed", "voltage", "current"}
    for name, table in tm.tables.items():
        assert table.shape == (41, 21)
        assert np.max(np.abs(table - ref[name])) <= 1e-12
        # The reader's interpolant is the table at the nodes.
        assert np.max(np.abs(tm.interpolate(name, tt, vv) - table)) <= 1e-12
    # CSV (long format, 17 significant digits) and JSON read back to the same float64 values.
    back = maps[axis, "csv"]
    assert np.array_equal(back.thrust, tm.thrust) and np.array_equal(back.v_a, tm.v_a)
    for name in tm.tables:
        assert np.array_equal(back.tables[name], tm.tables[name])
    assert back.stated_error == tm.stated_error
    assert back.metadata["thrust_axis"] == axis and back.metadata["format"] == ex.THRUST_MAP_FORMAT
    # Sign conventions: ahead thrust at rest needs n > 0 (right-handed) and V > 0, i > 0.
    assert tm.shaft_speed(30.0, 0.0) > 0 and tm.voltage(30.0, 0.0) > 0 and tm.current(30.0, 0.0) > 0
    assert tm.shaft_speed(-30.0, 0.0) < 0 and tm.voltage(-30.0, 0.0) < 0


@pytest.mark.parametrize("axis", ["linear", "sqrt"])
def test_interpolation_within_the_stated_error_and_attained(maps, thruster, axis):
    tm = maps[axis, "json"]
    stated = tm.stated_error
    # Uniform in the interpolation coordinates, as the stated rms is.
    thrust, v_a = random_points(tm)
    ref = exact(thruster, thrust, v_a)
    for name in ("shaft_speed", "voltage", "current"):
        got = tm.interpolate(name, thrust, v_a)
        # Independent oracle of the interpolation: SciPy's bilinear interpolation in (coordinate(T), v_a).
        scipy_interp = scipy.interpolate.RegularGridInterpolator(
            (coordinate(tm.thrust, axis), tm.v_a), tm.tables[name], method="linear"
        )
        assert np.max(np.abs(got - scipy_interp(np.stack([coordinate(thrust, axis), v_a], -1)))) <= 1e-12
        err = np.abs(got - ref[name])
        # Within the stated max (measured on 8 x 8 parts of every cell: the max between those points exceeds it by
        # less than 2 %, measured on 10^5 random points), and not a loose bound: random points attain half of it.
        assert err.max() <= 1.02 * stated[name]["max_abs"]
        assert err.max() >= 0.5 * stated[name]["max_abs"]
        assert 0.5 * stated[name]["rms"] <= np.sqrt(np.mean(err**2)) <= 2.0 * stated[name]["rms"]
        # The stated location reproduces the stated max.
        at = stated[name]["at"]
        here = abs(
            float(tm.interpolate(name, at["thrust_N"], at["v_a_m_s"]))
            - float(exact(thruster, at["thrust_N"], at["v_a_m_s"])[name])
        )
        assert here == pytest.approx(stated[name]["max_abs"], rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("axis", ["linear", "sqrt"])
def test_thrust_error_statement(maps, thruster, axis):
    tm = maps[axis, "json"]
    stated = tm.stated_error["thrust"]
    prop = thruster.propeller
    at = stated["at"]
    n_at = tm.shaft_speed(at["thrust_N"], at["v_a_m_s"])
    assert abs(float(prop.thrust(n_at, at["v_a_m_s"])) - at["thrust_N"]) == pytest.approx(stated["max_abs"], rel=1e-9)
    thrust, v_a = random_points(tm)
    err = np.abs(np.asarray(prop.thrust(tm.shaft_speed(thrust, v_a), v_a)) - thrust)
    assert 0.5 * stated["max_abs"] <= err.max() <= 1.02 * stated["max_abs"]
    # First order, the thrust error is dT/dn times the shaft-speed error: bounded by the largest dT/dn on the grid's
    # nodes (at the largest |n|: dT/dn = 2 T / n at v_a = 0) times the stated shaft-speed error.
    slope = 2.0 * 51.5 / np.max(np.abs(tm.tables["shaft_speed"][:, 10]))
    assert stated["max_abs"] <= 1.5 * slope * tm.stated_error["shaft_speed"]["max_abs"]


def test_sqrt_axis_beats_linear_at_the_origin(maps, thruster):
    lin, sq = maps["linear", "json"], maps["sqrt", "json"]
    # Along v_a = 0, n = sign(T) sqrt(|T| / c) (c = 0.5 rho A (0.7 pi D)^2 C_T(0 or 180 deg)) is linear in
    # sign(T) sqrt|T| on either side of the node T = 0: the sqrt map interpolates it exactly (to rounding), the linear
    # map does not.
    thrust = np.concatenate([np.linspace(-3.0, 3.0, 2001), RNG.uniform(-51.5, 51.5, 2000)])
    ref = exact(thruster, thrust, 0.0)["shaft_speed"]
    assert np.max(np.abs(sq.shaft_speed(thrust, 0.0) - ref)) <= 1e-12 * np.max(np.abs(ref))
    assert np.max(np.abs(lin.shaft_speed(thrust, 0.0) - ref)) >= 0.5
    # In the cells next to (0, 0) (both sides of the nodes T = 0 and v_a = 0), measured on random points: the sqrt
    # axis is at least 3 times better (measured 5.9 times), and so says the metadata.
    for tm in (lin, sq):
        cells = tm.stated_error["next_to_origin"]["cells"]
        assert cells["v_a_m_s"] == pytest.approx([-0.2, 0.2], abs=1e-12)
    t_near = RNG.uniform(-2.575, 2.575, 20000)
    v_near = RNG.uniform(-0.2, 0.2, 20000)
    ref = exact(thruster, t_near, v_near)["shaft_speed"]
    err_lin = np.max(np.abs(lin.shaft_speed(t_near, v_near) - ref))
    err_sq = np.max(np.abs(sq.shaft_speed(t_near, v_near) - ref))
    assert err_sq <= err_lin / 3
    stated_lin = lin.stated_error["next_to_origin"]["max_abs"]["shaft_speed"]
    stated_sq = sq.stated_error["next_to_origin"]["max_abs"]["shaft_speed"]
    assert stated_sq <= stated_lin / 3
    assert 0.5 * stated_lin <= err_lin <= 1.02 * stated_lin
    # Over the whole grid too (measured: 4.9 rev/s linear, 1.3 rev/s sqrt), and the thrust error (0.79 N, 0.12 N).
    for name in ("shaft_speed", "voltage", "thrust"):
        assert sq.stated_error[name]["max_abs"] <= lin.stated_error[name]["max_abs"] / 2
    # The linear map's recommendation names the sqrt axis.
    assert "thrust_axis 'sqrt'" in lin.stated_error["recommendation"]


def test_propeller_map_and_handedness(thruster, tmp_path, capsys):
    """A bare propeller (the T200's, or by --diameter): the shaft speed only; a left-handed one turns the other way
    (n_left = -n_right exactly, the mirror symmetry of docs/conventions.md)."""
    prop = thruster.propeller
    path = ex.export_thrust_map(prop, tmp_path / "p.json", thrust_range=(-20.0, 20.0), thrust_count=5, v_a_count=3)
    tm = ex.read_thrust_map(path)
    assert set(tm.tables) == {"shaft_speed"}
    tt, vv = np.meshgrid(tm.thrust, tm.v_a, indexing="ij")
    assert np.max(np.abs(tm.tables["shaft_speed"] - exact(thruster, tt, vv)["shaft_speed"])) <= 1e-12
    with pytest.raises(ValueError, match="no 'voltage' table"):
        tm.voltage(1.0, 0.0)
    with pytest.raises(ValueError, match="thrust_range"):
        ex.export_thrust_map(prop, tmp_path / "x.json")
    maps = {}
    for hand in ("right", "left"):
        out = tmp_path / f"{hand}.csv"
        grid = ["--thrust-min", "-20", "--thrust-max", "20", "--thrust-count", "5", "--v-a-count", "3"]
        argv = ["export", L_FIT, "--format", "thrust-map", "--out", str(out), "--diameter", "0.1", "--handedness", hand]
        assert main(argv + grid) == 0
        maps[hand] = ex.read_thrust_map(out)
        assert maps[hand].metadata["propeller"] == {"diameter_m": 0.1, "rho_kg_m3": 1025.0, "handedness": hand}
    capsys.readouterr()
    ahead = maps["right"].tables["shaft_speed"]
    assert np.array_equal(maps["left"].tables["shaft_speed"], -ahead)
    assert np.all(ahead[tm.thrust > 0, 1] > 0)  # v_a = 0: ahead thrust, ahead rotation


def test_refuses_a_non_monotone_model(tmp_path):
    # The Wageningen B4-70 Fourier series (an O-model) has g(beta) < 0 somewhere: the inverse's own refusal.
    with pytest.raises(ValueError, match="FourierModel model is not monotone in shaft speed"):
        ex.export(jp.resolve("b4-70-pd1.0"), "thrust-map", tmp_path / "o.csv", diameter=0.2, thrust_range=(-10.0, 10.0))
    assert not list(tmp_path.iterdir())  # nothing written


def test_bad_options(tmp_path):
    for options, match in (
        ({"thrust_count": 1}, "thrust_count"),
        ({"thrust_axis": "log"}, "thrust_axis"),
        ({"v_a_range": (2.0, -2.0)}, "v_a_range"),
        ({"thrust_range": (0.0, float("nan"))}, r"thrust_range\[1\]"),
        ({"error_subdivisions": 1}, "error_subdivisions"),
    ):
        with pytest.raises(ValueError, match=match):
            ex.export_thrust_map(jp.resolve(L_FIT), tmp_path / "x.json", preset="t200", **options)  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match="diameter"):
        ex.export_thrust_map(Thruster.t200(jp.LModel.paper()), tmp_path / "x.json", diameter=0.1)


def test_reader_refusals(maps, tmp_path):
    src = tmp_path / "m.csv"
    ex.export(jp.resolve(L_FIT), "thrust-map", src, preset="t200")
    lines = src.read_text().splitlines()
    missing = tmp_path / "missing.csv"
    missing.write_text("\n".join(lines[:-1]) + "\n")  # one node left out
    with pytest.raises(ValueError, match="full grid"):
        ex.read_thrust_map(missing)
    doc_path = tmp_path / "m.json"
    ex.export(jp.resolve(L_FIT), "thrust-map", doc_path, preset="t200")
    doc = json.loads(doc_path.read_text())
    for change, match in (
        (lambda d: d.update(format="jaxprop-beta-table-1"), "format"),
        (lambda d: d["tables"]["voltage_V"].pop(), "shape|regular"),
        (lambda d: d["axes"]["v_a_m_s"].reverse(), "increasing"),
    ):
        bad = json.loads(json.dumps(doc))
        change(bad)
        path = tmp_path / "bad.json"
        path.write_text(json.dumps(bad))
        with pytest.raises(ValueError, match=match):
            ex.read_thrust_map(path)


def test_cli(tmp_path, capsys):
    out = tmp_path / "t200.csv"
    assert main(["export", L_FIT, "--format", "thrust-map", "--out", str(out), "--thruster", "t200"]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {out}"
    tm = ex.read_thrust_map(out)
    assert tm.tables["shaft_speed"].shape == (41, 21) and tm.thrust_axis == "linear"
    assert tm.thrust[-1] == 51.5 and tm.v_a[0] == -2.0
    # The CSV states its conventions and units in its comment header.
    header = [line for line in out.read_text().splitlines() if line.startswith("#")]
    assert any("thrust_N (N)" in line and "shaft_speed_rev_s (rev/s)" in line for line in header)
    assert any(line.startswith("# interpolation_error: {") for line in header)
    out2 = tmp_path / "p.json"
    argv = [
        "export",
        L_FIT,
        "--format",
        "thrust-map",
        "--out",
        str(out2),
        "--thrust-min",
        "-40",
        "--thrust-max",
        "40",
        "--thrust-axis",
        "sqrt",
        "--v-a-min",
        "-1",
        "--v-a-max",
        "1",
        "--thruster",
        "t200",
    ]
    assert main(argv) == 0
    capsys.readouterr()
    back = ex.read_thrust_map(out2)
    assert back.thrust_axis == "sqrt" and (back.thrust[0], back.thrust[-1], back.v_a[-1]) == (-40.0, 40.0, 1.0)
    for bad, word in (
        (["--thrust-count", "1"], "thrust_count"),
        (["--thrust-min", "-5"], "--thrust-max"),
        (["--v-a-min", "3"], "v_a_range"),
    ):
        argv = ["export", L_FIT, "--format", "thrust-map", "--out", str(tmp_path / "b.csv"), "--thruster", "t200"]
        assert main([*argv, *bad]) == 2
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1 and word in err
    assert not (tmp_path / "b.csv").exists()
