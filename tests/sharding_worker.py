"""Worker of tests/test_sharding.py, run in a subprocess (its device count or process group must be set before JAX
starts): evaluates a grid, a batch fit and a bootstrap with and without a device mesh and prints the largest
differences as one JSON line.

    python tests/sharding_worker.py devices            # in a process with forced host devices (XLA_FLAGS)
    python tests/sharding_worker.py process ID PORT    # one of two processes joined by jax.distributed
"""

import json
import sys

import jax

jax.config.update("jax_enable_x64", True)

SETS = ["b4-70-pd1.4", "b4-70-pd1.0", "b4-55-pd1.0"]


def relative(a, b):
    import numpy as np

    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300))) if a.size else 0.0


def grid_difference(mesh):
    import numpy as np

    import jaxprop as jp
    from jaxprop import grid

    prop = jp.Propeller(jp.LModel.paper(), 0.2)
    n, v = np.linspace(-30.0, 30.0, 301), np.linspace(-3.0, 3.0, 37)
    ref = grid.evaluate_grid(prop, n, v, derivatives=1, chunk_size=4096)
    out = grid.evaluate_grid(prop, n, v, derivatives=1, chunk_size=4096, mesh=mesh)
    # Thrust and torque cross zero: differences relative to each quantity's largest magnitude.
    return max(float(np.max(np.abs(out[q] - ref[q])) / np.max(np.abs(ref[q]))) for q in ref)


def fit_difference(mesh):
    import jaxprop as jp

    ref = jp.fit_batch(SETS, model="H")
    out = jp.fit_batch(SETS, model="H", mesh=mesh)
    return max(relative(a.params[k], b.params[k]) for a, b in zip(out, ref, strict=True) for k in a.params)


def main() -> None:
    from jaxprop.sharding import device_mesh

    if sys.argv[1] == "devices":
        import numpy as np

        import jaxprop as jp

        report = {"devices": jax.device_count()}
        report["grid"] = {k: grid_difference(device_mesh(jax.devices()[:k])) for k in (1, 2, 4, 8)}
        report["fit"] = {8: fit_difference(device_mesh(jax.devices()))}
        a = jp.bootstrap("b4-70-pd1.4", resamples=6, model="H", seed=1)
        b = jp.bootstrap("b4-70-pd1.4", resamples=6, model="H", seed=1, mesh=device_mesh(jax.devices()[:4]))
        report["bootstrap"] = max(relative(b.samples[k], a.samples[k]) for k in a.samples)
        report["bootstrap_converged"] = [a.converged, b.converged]
        report["finite"] = bool(all(np.all(np.isfinite(v)) for v in a.samples.values()))
    else:
        pid, port = int(sys.argv[2]), sys.argv[3]
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
        jax.distributed.initialize(f"127.0.0.1:{port}", num_processes=2, process_id=pid, initialization_timeout=60)
        mesh = device_mesh()
        report = {"process": jax.process_index(), "processes": jax.process_count(), "devices": jax.device_count(),
                  "grid": grid_difference(mesh), "fit": fit_difference(mesh)}  # fmt: skip
        jax.distributed.shutdown()
    print(json.dumps(report), flush=True)


if __name__ == "__main__":
    main()
