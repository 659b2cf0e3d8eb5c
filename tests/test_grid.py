"""Batch evaluation: grids equal point-wise evaluation, chunking changes nothing, bounded memory."""

import subprocess
import sys
import textwrap

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop import analysis as grid


@pytest.fixture(scope="module")
def prop(b4_70):
    return jp.Propeller(b4_70, 0.15)


# One n-v_a grid for the tests that need all four quantities with Hessians: the kernel with derivatives=2 is the
# slowest compilation of this module (~10 s each), so they share one evaluation of it (the claims do not depend on
# the grid's size). The axes pass through n = 0 and v_a = 0 (efficiency 0/0 and x/0 there).
N_AXIS, V_AXIS = np.linspace(-20, 20, 11), np.linspace(-2, 2, 9)
ALL = ("thrust", "torque", "power", "efficiency")


@pytest.fixture(scope="module")
def grid2(prop):
    """evaluate_grid of all quantities with gradients and Hessians on N_AXIS x V_AXIS (one chunk of 99 points)."""
    return grid.evaluate_grid(prop, N_AXIS, V_AXIS, ALL, derivatives=2)


def test_grid_equals_pointwise(prop, grid2):
    out = grid2
    assert out["thrust"].shape == (11, 9) and out["hess_torque"].shape == (11, 9, 2, 2)

    # The point-wise oracle, compiled once for all points (a fresh lambda per point would be traced again each time):
    # the scalar methods and autodiff of one scalar function at one point, not the grid's vectorised kernel.
    def torque(x):
        return prop.torque(x[0], x[1])

    def thrust(x):
        return prop.thrust(x[0], x[1])

    @jax.jit
    def pointwise(x):
        n, v = x[0], x[1]
        return thrust(x), prop.power(n, v), prop.efficiency(n, v), jax.grad(torque)(x), jax.hessian(thrust)(x)

    # Both ends of each axis, n = 0 (i = 5) and v_a = 0 (j = 4), and points in between.
    for i in (0, 3, 5, 10):
        for j in (0, 3, 4, 8):
            n, v = float(N_AXIS[i]), float(V_AXIS[j])
            t, power, eta, g, h = (np.asarray(a) for a in pointwise(jnp.array([n, v])))
            assert out["thrust"][i, j] == pytest.approx(float(t), rel=1e-13, abs=1e-13)
            assert out["power"][i, j] == pytest.approx(float(power), rel=1e-13, abs=1e-13)
            eta = float(eta)
            assert out["efficiency"][i, j] == pytest.approx(eta, rel=1e-12) or (
                np.isinf(eta) and np.isinf(out["efficiency"][i, j])
            )
            assert np.allclose(out["grad_torque"][i, j], g, rtol=1e-12, atol=1e-14)
            assert np.allclose(out["hess_thrust"][i, j], h, rtol=1e-12, atol=1e-12)


def test_chunked_equals_unchunked(prop):
    # 99 random points in one chunk against chunks of 7 (the last one padded: 99 = 14 x 7 + 1), bit for bit. The
    # claim is per point, so the count is free: 99 points and chunks of 7 are the kernel shapes that
    # test_write_block_of_one_process_is_the_whole_grid compiles too (one compilation each, not two).
    rng = np.random.default_rng(9)
    n, v = rng.uniform(-30, 30, 99), rng.uniform(-2, 2, 99)
    whole = grid.evaluate(prop, n, v, ("thrust", "torque"), derivatives=1, chunk_size=4096)
    pieces = grid.evaluate(prop, n, v, ("thrust", "torque"), derivatives=1, chunk_size=7)
    for key in whole:
        assert np.array_equal(whole[key], pieces[key])
    # The summary reduces chunk by chunk to the statistics of the full array.
    n_axis, v_axis = np.linspace(-30, 30, 101), np.linspace(-2, 2, 51)
    full = grid.evaluate_grid(prop, n_axis, v_axis)
    s = grid.summary(prop, n_axis, v_axis, chunk_size=1000)
    assert s["thrust"]["min"] == pytest.approx(full["thrust"].min(), rel=1e-14)
    assert s["torque"]["max"] == pytest.approx(full["torque"].max(), rel=1e-14)
    assert s["thrust"]["mean"] == pytest.approx(full["thrust"].mean(), rel=1e-10)
    assert s["thrust"]["non_finite"] == 0 and s["thrust"]["points"] == 101 * 51


def test_beta_va_points(prop):
    # A beta-v_a grid: every point has the requested advance angle.
    beta = np.deg2rad(np.array([10.0, 45.0, 120.0]))[:, None]
    v_a = np.array([0.5, 1.0, 2.0])[None, :]
    n, v = grid.beta_va_points(beta, v_a, 0.15)
    assert np.allclose(np.asarray(jp.advance_angle(n, v, 0.15)), np.broadcast_to(beta, n.shape), atol=1e-13)
    with pytest.raises(ValueError, match="not reached"):
        grid.beta_va_points(np.deg2rad(200.0), 1.0, 0.15)


def test_bad_arguments(prop):
    with pytest.raises(ValueError, match="unknown quantity 'drag'"):
        grid.evaluate(prop, 1.0, 1.0, ("drag",))
    with pytest.raises(ValueError, match="derivatives must be 0, 1 or 2"):
        grid.evaluate(prop, 1.0, 1.0, derivatives=3)


def test_hundred_million_points_in_bounded_memory():
    # The performance target of README.md ("Performance"): 10^8 points with a peak resident memory under 2 GiB. A fresh
    # process evaluates thrust and torque of the L-model on a 10^4 x 10^4 n-v_a grid chunk by chunk and reports its peak
    # resident memory: VmHWM of /proc/self/status, in kB (ru_maxrss would carry over the parent's peak through fork and
    # exec).
    code = textwrap.dedent(
        """
        import jax
        jax.config.update("jax_enable_x64", True)
        import numpy as np, jaxprop as jp
        from jaxprop import analysis as grid
        prop = jp.Propeller(jp.LModel.paper(), 0.1)
        s = grid.summary(prop, np.linspace(-30, 30, 10000), np.linspace(-2, 2, 10000))
        hwm = next(line for line in open("/proc/self/status") if line.startswith("VmHWM"))
        print(s["thrust"]["points"], s["thrust"]["non_finite"], hwm.split()[1])
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600)
    points, bad, peak_kib = (int(x) for x in out.stdout.split())
    assert points == 10**8 and bad == 0
    assert peak_kib * 1024 < 2 * 1024**3


def test_cli_grid_files(tmp_path, capsys):
    from jaxprop.cli import main

    npz = tmp_path / "g.npz"
    argv = ["grid", "paper", "--n", "-10", "10", "5", "--va", "-1", "1", "3", "--derivatives", "2", "--out", str(npz)]
    assert main(argv) == 0
    data = np.load(npz)
    assert data["thrust"].shape == (5, 3) and data["hess_thrust"].shape == (5, 3, 2, 2)
    prop = jp.Propeller(jp.LModel.paper(), 0.1)
    assert data["thrust"][4, 2] == pytest.approx(float(prop.thrust(10.0, 1.0)), rel=1e-14)
    csv = tmp_path / "g.csv"
    assert main(["grid", "paper", "--n", "-10", "10", "5", "--va", "-1", "1", "3", "--out", str(csv)]) == 0
    table = np.genfromtxt(csv, delimiter=",", names=True)
    assert table.size == 15 and table["thrust"][-1] == pytest.approx(float(prop.thrust(10.0, 1.0)), rel=1e-14)
    assert main(["grid", "paper", "--out", str(tmp_path / "g.txt")]) == 2
    assert "must end in .npz or .csv" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------------------------
# write_grid: streamed files, sizes checked first
# ---------------------------------------------------------------------------------------------------------------


def test_streamed_file_equals_in_memory_grid(prop, grid2, tmp_path):
    n_axis, v_axis, q, ref = N_AXIS, V_AXIS, ALL, grid2
    calls = []
    # chunk_size 7: 15 chunks, the last one padded (99 = 14 x 7 + 1).
    out = grid.write_grid(
        prop,
        n_axis,
        v_axis,
        tmp_path / "g.npz",
        q,
        2,
        chunk_size=7,
        progress=lambda done, total: calls.append((done, total)),
    )
    assert calls == [(min(7 * (i + 1), 99), 99) for i in range(15)]
    data = np.load(out.path)
    assert out.keys == tuple(data.files) and out.points == 99 and out.estimate.output_bytes == 99 * (2 + 4 * 7) * 8
    assert np.array_equal(data["n"], np.broadcast_to(n_axis[:, None], (11, 9)))
    assert np.array_equal(data["v_a"], np.broadcast_to(v_axis[None, :], (11, 9)))
    for key, value in ref.items():
        assert data[key].shape == value.shape
        finite = np.isfinite(value)
        assert np.array_equal(finite, np.isfinite(data[key])) and np.array_equal(value[~finite], data[key][~finite])
        scale = np.max(np.abs(value[finite]))
        assert np.max(np.abs(data[key][finite] - value[finite])) <= 1e-15 * scale, key
    # The CSV holds the same numbers (%.17g round-trips float64 exactly), one row per point, n major.
    # Chunks of 7 again (the last one padded), the kernel test_write_block_of_one_process_is_the_whole_grid uses.
    csv = grid.write_grid(prop, n_axis, v_axis, tmp_path / "g.csv", ("thrust", "torque"), 1, chunk_size=7)
    table = np.genfromtxt(csv.path, delimiter=",", names=True)
    assert table.size == 99
    assert np.array_equal(table["thrust"], data["thrust"].ravel())
    assert np.array_equal(table["grad_torque_v_a"], data["grad_torque"][..., 1].ravel())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.csv", "g.npz"]  # no temporaries left


def test_write_block_of_one_process_is_the_whole_grid(prop, tmp_path):
    # One process (no mesh, and a one-device mesh): the part is the whole grid, its flat arrays the evaluate_grid
    # values in n-major order, bit for bit (the same kernel); chunk_size 7 pads the last chunk.
    from jaxprop.analysis import device_mesh

    n_axis, v_axis = np.linspace(-20, 20, 11), np.linspace(-2, 2, 9)
    ref = grid.evaluate_grid(prop, n_axis, v_axis, derivatives=1)
    for name, mesh in (("plain.npz", None), ("mesh.npz", device_mesh())):
        part = grid.write_block(prop, n_axis, v_axis, tmp_path / name, derivatives=1, chunk_size=7, mesh=mesh)
        assert (part.start, part.stop, part.shape, part.points) == (0, 99, (11, 9), 99)
        with np.load(part.path) as f:
            assert tuple(f.files) == part.keys
            assert (int(f["start"]), int(f["stop"]), f["shape"].tolist()) == (0, 99, [11, 9])
            assert np.array_equal(f["n"], np.repeat(n_axis, 9)) and np.array_equal(f["v_a"], np.tile(v_axis, 11))
            for key, value in ref.items():
                assert np.array_equal(f[key], value.reshape(99, *value.shape[2:])), key
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mesh.npz", "plain.npz"]  # no temporaries left
    with pytest.raises(ValueError, match=r"write_block writes \.npz files"):
        grid.write_block(prop, n_axis, v_axis, tmp_path / "g.csv")
    with pytest.raises(ValueError, match="more than max_points = 50"):
        grid.write_block(prop, n_axis, v_axis, tmp_path / "g.npz", max_points=50)
    assert not (tmp_path / "g.npz").exists()


def test_estimate_and_memory_limit():
    est = grid.estimate_grid(1000, 2000, ("thrust", "torque", "power"), derivatives=1, fmt="npz")
    values = 2 + 3 * (1 + 2)  # n, v_a, and per quantity its value and gradient
    assert est.points == 2 * 10**6 and est.values_per_point == values
    assert est.output_bytes == 2 * 10**6 * values * 8 and est.disk_bytes >= 2 * est.output_bytes
    # A memory limit shrinks the chunk until its working set fits.
    small = grid.estimate_grid(1000, 2000, ("thrust",), 2, "csv", max_memory=50 * 1024**2)
    assert small.memory_bytes <= 50 * 1024**2 < grid.estimate_grid(1000, 2000, ("thrust",), 2, "csv").memory_bytes
    with pytest.raises(ValueError, match="more than max_memory"):
        grid.estimate_grid(1000, 2000, ("thrust",), 2, "csv", max_memory=1000)


def test_progress_only_on_a_terminal():
    import io

    assert grid.text_progress(io.StringIO()) is None

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    term = Terminal()
    show = grid.text_progress(term, width=10)
    assert show is not None
    show(5, 10)
    show(10, 10)
    assert term.getvalue().endswith("[##########] 100.0 % of 10 points\n")


def test_interrupted_write_leaves_nothing(prop, tmp_path):
    def stop(done, total):
        if done > 20:
            raise KeyboardInterrupt

    for name in ("g.npz", "g.csv"):
        with pytest.raises(KeyboardInterrupt):
            grid.write_grid(
                prop, np.linspace(-1, 1, 10), np.linspace(0, 1, 10), tmp_path / name, chunk_size=10, progress=stop
            )
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("options", "words"),
    [
        (["--n", "nan", "10", "5"], "--n: the bounds must be finite"),
        (["--va", "-1", "inf", "5"], "--va: the bounds must be finite"),
        (["--n", "3", "3", "5"], "LO must be < HI"),
        (["--n", "3", "-3", "5"], "LO must be < HI"),
        (["--n", "-3", "3", "0"], "COUNT must be a whole number >= 1"),
        (["--n", "-3", "3", "2.5"], "COUNT must be a whole number >= 1"),
        (["--n", "-3", "3", "nan"], "COUNT must be a whole number >= 1"),
        (["--n", "0", "10", "30000", "--va", "0", "1", "30000"], "more than max_points = 100,000,000"),
        (["--max-points", "100"], "more than max_points = 100"),
        (["--max-memory", "0.0001", "--derivatives", "2"], "more than max_memory"),
        (["--max-memory", "nan"], "max_memory must be a finite number"),
        (["--quantities", "thrust,drag"], "unknown quantity 'drag'"),
    ],
)
@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_cli_grid_bad_input(tmp_path, capsys, monkeypatch, options, words, suffix):
    from jaxprop.cli import main

    monkeypatch.setenv("JAXPROP_CACHE_DIR", "")
    out = tmp_path / f"g{suffix}"
    assert main(["grid", "paper", *options, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []
