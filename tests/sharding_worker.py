"""Worker of tests/test_sharding.py, run in a subprocess (its device count or process group must be set before JAX
starts): evaluates a grid, a batch fit and a bootstrap on device meshes and prints the results as one JSON line, for
the test to compare with its own single-device run.

    python tests/sharding_worker.py devices FOLDER            # in a process with forced host devices (XLA_FLAGS)
    python tests/sharding_worker.py process ID PORT FOLDER    # one of two processes joined by jax.distributed

FOLDER receives the grid files that `write_grid` writes on a mesh.
"""

import json
import sys

import jax

jax.config.update("jax_enable_x64", True)

#: What both sides compute (the test imports these).
SETS = ["b4-70-pd1.4", "b4-70-pd1.0", "b4-55-pd1.0"]
BOOTSTRAP = {"resamples": 6, "model": "H", "seed": 1}


def grid_values(mesh=None):
    import numpy as np

    import jaxprop as jp
    from jaxprop import analysis as grid

    prop = jp.Propeller(jp.LModel.paper(), 0.2)
    n, v = np.linspace(-30.0, 30.0, 301), np.linspace(-3.0, 3.0, 37)
    out = grid.evaluate_grid(prop, n, v, derivatives=1, chunk_size=4096, mesh=mesh)
    return {k: v.tolist() for k, v in out.items()}


def write_values(mesh, path):
    """`write_grid` of the grid of `grid_values` on `mesh` into `path` (.npz); in the devices mode, the arrays read
    back. In several processes only process 0 writes; each returns what its `GridFile` says."""
    import numpy as np

    import jaxprop as jp
    from jaxprop import analysis as grid

    prop = jp.Propeller(jp.LModel.paper(), 0.2)
    n, v = np.linspace(-30.0, 30.0, 301), np.linspace(-3.0, 3.0, 37)
    written = grid.write_grid(prop, n, v, path, derivatives=1, chunk_size=4096, mesh=mesh)
    return {"shape": list(written.shape), "keys": list(written.keys)}


def write_part(mesh, path):
    """`write_block` of the grid of `grid_values` (thrust and torque, gradients) on `mesh` into `path`."""
    import numpy as np

    import jaxprop as jp
    from jaxprop import analysis as grid

    prop = jp.Propeller(jp.LModel.paper(), 0.2)
    n, v = np.linspace(-30.0, 30.0, 301), np.linspace(-3.0, 3.0, 37)
    part = grid.write_block(prop, n, v, path, derivatives=1, chunk_size=1000, mesh=mesh)
    # The same file named in both processes: refused in each, before anything is computed or written.
    shared = path.rsplit("/", 1)[0] + "/shared.npz"
    try:
        grid.write_block(prop, n, v, shared, mesh=mesh)
        refused = ""
    except ValueError as error:
        refused = str(error)
    return {"start": part.start, "stop": part.stop, "refused": refused}


def block_values(mesh=None):
    """This process's block of the grid of `grid_values` (thrust only), with its flat index range."""
    import numpy as np

    import jaxprop as jp
    from jaxprop import analysis as grid

    prop = jp.Propeller(jp.LModel.paper(), 0.2)
    n, v = np.linspace(-30.0, 30.0, 301), np.linspace(-3.0, 3.0, 37)
    b = grid.evaluate_block(prop, n[:, None], v[None, :], ("thrust",), chunk_size=1000, mesh=mesh)
    return {"shape": list(b.shape), "start": b.start, "stop": b.stop, "thrust": b.values["thrust"].tolist()}


def summary_values(mesh=None):
    import numpy as np

    import jaxprop as jp
    from jaxprop import analysis as grid

    prop = jp.Propeller(jp.LModel.paper(), 0.2)
    return grid.summary(prop, np.linspace(-30.0, 30.0, 301), np.linspace(-3.0, 3.0, 37), chunk_size=999, mesh=mesh)


def fit_values(mesh=None):
    import jaxprop as jp

    return [r.params for r in jp.fit_batch([jp.resolve(s) for s in SETS], model="H", mesh=mesh)]


def bootstrap_values(mesh=None):
    import jaxprop as jp

    b = jp.bootstrap(jp.resolve("b4-70-pd1.4"), **BOOTSTRAP, mesh=mesh)
    return {"converged": b.converged, "samples": {k: v.tolist() for k, v in b.samples.items()}}


def main() -> None:
    from jaxprop.analysis import device_mesh

    if sys.argv[1] == "devices":
        devices = jax.devices()
        report = {
            "devices": len(devices),
            "grid": {k: grid_values(device_mesh(devices[:k])) for k in (1, 2, 4, 8)},
            "fit": fit_values(device_mesh(devices)),
            "summary": {k: summary_values(device_mesh(devices[:k])) for k in (1, 2, 8)},
            "bootstrap": bootstrap_values(device_mesh(devices[:4])),
            "write": write_values(device_mesh(devices[:8]), f"{sys.argv[2]}/grid-8.npz"),
        }
    else:
        pid, port = int(sys.argv[2]), sys.argv[3]
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
        jax.distributed.initialize(f"127.0.0.1:{port}", num_processes=2, process_id=pid, initialization_timeout=60)
        mesh = device_mesh()
        report = {
            "process": jax.process_index(),
            "processes": jax.process_count(),
            "devices": jax.device_count(),
            "grid": grid_values(mesh),
            "fit": fit_values(mesh),
            "block": block_values(mesh),
            "summary": summary_values(mesh),
            "local": block_values(device_mesh("local")),
            "write": write_values(mesh, f"{sys.argv[4]}/grid-2p.npz"),
            "part": write_part(mesh, f"{sys.argv[4]}/part-{pid}.npz"),
        }
        jax.distributed.shutdown()
    print(json.dumps(report), flush=True)


if __name__ == "__main__":
    main()
