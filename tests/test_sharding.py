"""Scale-out: grids, batch fits and bootstraps split over devices (forced host devices) and over two processes
(jax.distributed on 127.0.0.1) give the single-device results."""

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

import jaxprop as jp
from jaxprop import analysis as grid
from jaxprop.analysis import device_mesh, pad_rows

WORKER = Path(__file__).with_name("sharding_worker.py")


def run_worker(args, env_extra, timeout=240):
    env = {**os.environ, "JAX_PLATFORMS": "cpu", **env_extra}
    result = subprocess.run(
        [sys.executable, str(WORKER), *args], capture_output=True, text=True, env=env, timeout=timeout, check=False
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])


# In this process (one device) --------------------------------------------------------------------------------------


def test_one_device_mesh_is_the_plain_run():
    # A mesh of this process's single device: the same compiled kernel on the same numbers, bit for bit.
    prop = jp.Propeller(jp.LModel.paper(), 0.2)
    n, v = np.linspace(-20.0, 20.0, 41), np.linspace(-2.0, 2.0, 5)
    a = grid.evaluate_grid(prop, n, v, derivatives=1, chunk_size=64)
    b = grid.evaluate_grid(prop, n, v, derivatives=1, chunk_size=64, mesh=device_mesh())
    for key in a:
        assert np.array_equal(a[key], b[key]), key


def test_pad_rows():
    mesh = device_mesh()
    assert pad_rows(0, mesh) == mesh.size and pad_rows(5, mesh) % mesh.size == 0 and pad_rows(5, mesh) >= 5


def test_bad_meshes_are_refused():
    prop = jp.Propeller(jp.LModel.paper(), 0.2)
    with pytest.raises(ValueError, match=r"mesh must be a 1-D jax\.sharding\.Mesh"):
        grid.evaluate(prop, [1.0], [0.0], mesh="all")  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match="devices must be 'all', 'local'"):
        device_mesh("gpu")
    with pytest.raises(ValueError, match="listed twice"):
        device_mesh([jax.devices()[0]] * 2)


# Forced host devices (a subprocess with XLA_FLAGS) ------------------------------------------------------------------


@pytest.fixture(scope="module")
def reference():
    """This process's single-device results of what the workers compute sharded."""
    sys.path.insert(0, str(WORKER.parent))
    import sharding_worker as w

    return {"grid": w.grid_values(), "fit": w.fit_values(), "summary": w.summary_values()}


def grid_difference(got, want):
    # Thrust and torque cross zero: differences relative to each quantity's largest magnitude.
    return max(
        float(np.max(np.abs(np.asarray(got[k]) - np.asarray(want[k]))) / np.max(np.abs(np.asarray(want[k]))))
        for k in want
    )


def fit_difference(got, want):
    return max(abs(a[k] - b[k]) / abs(b[k]) for a, b in zip(got, want, strict=True) for k in b if b[k] != 0)


@pytest.fixture(scope="module")
def eight_devices(tmp_path_factory):
    folder = tmp_path_factory.mktemp("eight_devices")
    report = run_worker(["devices", str(folder)], {"XLA_FLAGS": "--xla_force_host_platform_device_count=8"})
    return {**report, "folder": folder}


def read_grid(path):
    with np.load(path) as f:
        return {k: f[k] for k in f.files}


def test_write_grid_over_8_devices(eight_devices, reference):
    # write_grid with every chunk split over 8 devices: the file holds the single-device values and gradients to
    # 1e-12 (grid_difference), and nothing else was left in the folder (no temporary parts).
    got = read_grid(eight_devices["folder"] / "grid-8.npz")
    assert grid_difference({k: got[k] for k in reference["grid"]}, reference["grid"]) < 1e-12
    assert [p.name for p in eight_devices["folder"].iterdir()] == ["grid-8.npz"]


def test_grid_over_1_2_4_8_devices(eight_devices, reference):
    # The grid on meshes of 1, 2, 4 and 8 devices: values and gradients equal the single-device run to 1e-12 of
    # each quantity's largest magnitude (measured: 1e-15; XLA compiles each shard's shape separately).
    assert eight_devices["devices"] == 8
    assert set(eight_devices["grid"]) == {"1", "2", "4", "8"}
    for k, got in eight_devices["grid"].items():
        assert grid_difference(got, reference["grid"]) < 1e-12, k


def test_batch_fit_over_devices(eight_devices, reference):
    # fit_batch over 8 devices (3 sets, so 5 devices carry padding copies): the same parameters to 1e-9 relative, the
    # solver's tolerance (its stopping test sees roundings of 1e-16 differently).
    assert fit_difference(eight_devices["fit"], reference["fit"]) < 1e-9


def summary_difference(got, want):
    # Min, max and counts are exact; the mean is a sum in another order: 1e-12 relative to the largest magnitude.
    worst = 0.0
    for q in want:
        assert got[q]["non_finite"] == want[q]["non_finite"] == 0 and got[q]["points"] == want[q]["points"], q
        assert got[q]["min"] == want[q]["min"] and got[q]["max"] == want[q]["max"], q
        scale = max(abs(want[q]["min"]), abs(want[q]["max"]))
        worst = max(worst, abs(got[q]["mean"] - want[q]["mean"]) / scale)
    return worst


def test_summary_over_devices(eight_devices, reference):
    # The summary's chunks split over 1, 2 and 8 devices (one kernel per device): the same extremes, the mean to
    # 1e-12 of the range (another summation order).
    for k, got in eight_devices["summary"].items():
        assert summary_difference(got, reference["summary"]) < 1e-12, k


@pytest.fixture(scope="module")
def plain_bootstrap():
    sys.path.insert(0, str(WORKER.parent))
    import sharding_worker as w

    return w.bootstrap_values()


def same_bootstrap(got, want):
    # The same converged resamples, to 1e-9 relative (the solver's tolerance).
    assert got["converged"] == want["converged"] == 6
    for k in want["samples"]:
        assert np.allclose(got["samples"][k], want["samples"][k], rtol=1e-9, atol=0), k


def test_bootstrap_over_four_devices(eight_devices, plain_bootstrap):
    # 6 resamples over 4 devices, padded to 8 with copies of the last.
    same_bootstrap(eight_devices["bootstrap"], plain_bootstrap)


def test_bootstrap_on_a_one_device_mesh(plain_bootstrap):
    # The bootstrap's sharded path (placement, solve, gather) on this process's one device, no padding.
    import sharding_worker as w

    same_bootstrap(w.bootstrap_values(device_mesh()), plain_bootstrap)


# Two processes (jax.distributed, gloo) ------------------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes(reference, tmp_path):
    # Two CPU processes joined by jax.distributed (coordinator on 127.0.0.1): the mesh spans both, and the gathered
    # grid and batch fit equal this process's single-device run (grid 1e-12, fits 1e-9) in both processes. Bounded
    # in time; both processes are killed if either hangs.
    port = str(_free_port())
    folder = tmp_path
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    argv = [[sys.executable, str(WORKER), "process", str(i), port, str(folder)] for i in range(2)]
    procs = [subprocess.Popen(a, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env) for a in argv]
    try:
        outs = [p.communicate(timeout=240) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    for p, (_, err) in zip(procs, outs, strict=True):
        assert p.returncode == 0, err[-3000:]
    reports = [json.loads(out.strip().splitlines()[-1]) for out, _ in outs]
    assert sorted(r["process"] for r in reports) == [0, 1]
    for r in reports:
        assert r["processes"] == 2 and r["devices"] == 2
        assert grid_difference(r["grid"], reference["grid"]) < 1e-12
        assert fit_difference(r["fit"], reference["fit"]) < 1e-9
        assert summary_difference(r["summary"], reference["summary"]) < 1e-12
    # evaluate_block: each process holds its own contiguous block of the 301 x 37 points (no gather), the two blocks
    # tile the points exactly, and each equals the single-device values there to 1e-12. A mesh of this process's
    # devices only ("local") gives each process every point.
    want = np.asarray(reference["grid"]["thrust"]).reshape(-1)
    blocks = sorted((r["block"] for r in reports), key=lambda b: b["start"])
    assert [b["shape"] for b in blocks] == [[301, 37]] * 2
    assert blocks[0]["start"] == 0 and blocks[0]["stop"] == blocks[1]["start"] and blocks[1]["stop"] == want.size
    assert abs((blocks[0]["stop"] - blocks[0]["start"]) - (blocks[1]["stop"] - blocks[1]["start"])) <= 1
    for b in blocks + [r["local"] for r in reports]:
        got = np.asarray(b["thrust"])
        assert got.size == b["stop"] - b["start"]
        assert np.max(np.abs(got - want[b["start"] : b["stop"]])) < 1e-12 * np.max(np.abs(want))
    assert all(r["local"]["start"] == 0 and r["local"]["stop"] == want.size for r in reports)
    # write_grid over both processes: one file (process 0 writes it), the single-device values to 1e-12, no
    # temporary parts left by either process.
    assert all(r["write"]["shape"] == [301, 37] for r in reports)
    got = read_grid(folder / "grid-2p.npz")
    assert grid_difference({k: got[k] for k in reference["grid"]}, reference["grid"]) < 1e-12
    # write_block: each process writes its own part, without communication; the parts tile the grid, and put
    # together they hold the single-device values to 1e-12.
    parts = sorted((read_grid(folder / f"part-{i}.npz") for i in range(2)), key=lambda p: int(p["start"]))
    assert [(int(p["start"]), int(p["stop"])) for p in parts] == sorted(
        (r["part"]["start"], r["part"]["stop"]) for r in reports
    )
    assert int(parts[0]["start"]) == 0 and int(parts[0]["stop"]) == int(parts[1]["start"])
    assert int(parts[1]["stop"]) == want.size
    joined = {k: np.concatenate([p[k] for p in parts]) for k in reference["grid"]}
    flat = {k: np.asarray(v).reshape(want.size, *np.shape(v)[2:]) for k, v in reference["grid"].items()}
    assert grid_difference(joined, flat) < 1e-12
    assert sorted(p.name for p in folder.iterdir()) == ["grid-2p.npz", "part-0.npz", "part-1.npz"]
    assert all("several processes on one host would write this same file" in r["part"]["refused"] for r in reports)
