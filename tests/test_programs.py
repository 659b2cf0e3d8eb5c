"""The compiled programs of a fit: how many there are, that a warm process neither traces nor compiles them, that
settings are traced values, and that an exported program's cache entry is trusted only when it is whole and right."""

import json
import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxprop as jp
from jaxprop._core import ExportedProgram, exclusive_outputs, program_cache, set_program_cache

_COUNT = r"""
import collections, json, sys
import jax
import jaxprop as jp
from jaxprop.cli import configure_jax

configure_jax()
events = collections.Counter()
traced = []

def duration(event, seconds, **kw):
    events[event] += 1
    if event == "/jax/core/compile/jaxpr_trace_duration":
        traced.append(kw.get("fun_name", "?"))

jax.monitoring.register_event_duration_secs_listener(duration)
jax.monitoring.register_event_listener(lambda event, **kw: events.update([event]))
result = jp.fit(jp.resolve(sys.argv[1]))
print(json.dumps({"compilations": events["/jax/core/compile/backend_compile_duration"],
                  "misses": events["/jax/compilation_cache/cache_misses"], "traced": traced,
                  "params": result.params}))
"""


def _fit_in_fresh_process(cache, source="b4-70-pd1.4"):
    env = {
        **{k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION_CACHE")},
        "JAXPROP_CACHE_DIR": str(cache),
    }
    done = subprocess.run([sys.executable, "-c", _COUNT, source], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_a_warm_fit_traces_and_compiles_none_of_its_programs(tmp_path):
    cold = _fit_in_fresh_process(tmp_path / "cache")
    warm = _fit_in_fresh_process(tmp_path / "cache")
    # The same numbers from the exported programs as from the freshly traced ones (bit for bit: one program).
    assert warm["params"] == cold["params"]
    # Cold: every program is traced and compiled once. The fit's own are two, the solver and the identifiability
    # Jacobian (the curves of the source's Fourier series and of the fitted L-model are evaluated in NumPy), not the
    # 29 of the former per-analysis functions.
    assert cold["misses"] >= 2
    for name in ("program_fit_solve", "program_fit_jacobian"):
        assert cold["traced"].count(name) == 1, cold["traced"]
    assert "program_model_jets" not in cold["traced"]
    # Warm: nothing of the fit is traced (loaded from the exported programs) and nothing is compiled: the two
    # programs are two compilation requests, each a persistent-cache hit (issue 25: at most 3). What remains
    # traced is the `call` wrapper of each loaded program.
    assert warm["misses"] == 0
    assert warm["traced"] == ["call", "call"], warm["traced"]
    assert warm["compilations"] == 2
    # A new user's open-water table (23 rows, not 101 samples), first fitted with the caches that the default
    # propeller filled: its data fall into the same shape buckets, so it too traces and compiles none of them.
    table = _fit_in_fresh_process(tmp_path / "cache", str(jp.data.example_path("open_water_ka4-70-19a-pd1.4.csv")))
    assert table["misses"] == 0
    assert table["traced"] == ["call", "call"], table["traced"]


def test_settings_are_traced_not_compile_keys():
    # Two fits with other weights, tolerances and starts: no new trace of the solver or of any analysis program.
    jp.fit(jp.resolve("b4-70-pd1.4"))
    traced = []

    def listen(event, duration_secs, **kw):
        if event == "/jax/core/compile/jaxpr_trace_duration":
            traced.append(kw.get("fun_name", "?"))

    jax.monitoring.register_event_duration_secs_listener(listen)
    try:
        a = jp.fit(jp.resolve("b4-70-pd1.4"), thrust_weight=2.0, rtol=1e-9)
        b = jp.fit(jp.resolve("b4-70-pd1.2"))  # another propeller, the same shape buckets
        c = jp.fit(jp.resolve("b4-70-pd1.2"), samples=90)  # another number of points (101 and 90: bucket 128)
    finally:
        jax.monitoring.unregister_event_duration_listener(listen)
    assert a.success and b.success and c.success and c.metrics.points == 90
    assert traced == [], traced


@pytest.mark.parametrize("n, padded", [(1, 128), (23, 128), (101, 128), (128, 128), (129, 256), (1000, 1024)])
def test_shape_buckets(n, padded):
    assert jp.fitting.shape_bucket(n) == padded


@pytest.fixture
def cache_folder(tmp_path):
    before = program_cache()
    set_program_cache(tmp_path)
    try:
        yield tmp_path
    finally:
        set_program_cache(before)


def _double_plus(x, y):
    return 2.0 * x + y, jnp.sum(x * y)


def test_exported_program_round_trip(cache_folder):
    x, y = np.arange(5.0), np.linspace(0.0, 1.0, 5)
    first = ExportedProgram("t-double", _double_plus)
    out = first(x, y)
    assert first.builds == 1 and first.loads == 0
    (entry,) = cache_folder.glob("t-double-*.jaxexport")
    # A new process is a new program object: it loads the entry instead of tracing.
    second = ExportedProgram("t-double", _double_plus)
    again = second(x, y)
    assert second.loads == 1 and second.builds == 0
    np.testing.assert_array_equal(np.asarray(again[0]), 2.0 * x + y)  # exact
    assert float(again[1]) == pytest.approx(float(x @ y), rel=1e-15)
    np.testing.assert_array_equal(np.asarray(out[0]), np.asarray(again[0]))
    # Another shape is another entry.
    ExportedProgram("t-double", _double_plus)(np.arange(6.0), np.ones(6))
    assert len(list(cache_folder.glob("t-double-*.jaxexport"))) == 2
    assert entry.exists()


@pytest.mark.parametrize("damage", ["truncate", "flip", "garbage", "empty", "other-program", "huge"])
def test_a_damaged_or_stale_entry_is_rebuilt_never_trusted(cache_folder, damage):
    x, y = np.arange(5.0), np.linspace(0.0, 1.0, 5)
    ExportedProgram("t-double", _double_plus)(x, y)
    (entry,) = cache_folder.glob("t-double-*.jaxexport")
    blob = entry.read_bytes()
    if damage == "truncate":
        entry.write_bytes(blob[: len(blob) // 2])
    elif damage == "flip":
        entry.write_bytes(blob[:-10] + bytes([blob[-10] ^ 0xFF]) + blob[-9:])
    elif damage == "garbage":
        entry.write_bytes(os.urandom(len(blob)))
    elif damage == "empty":
        entry.write_bytes(b"")
    elif damage == "huge":  # a sparse 64 GB entry: sized, never read (reading it whole failed every later fit)
        with entry.open("r+b") as f:
            f.truncate(64 * 2**30)
    else:  # a whole, valid entry of another program (other shapes) under this key: stale
        ExportedProgram("t-other", lambda a: (a * 3.0,))(np.arange(7.0))
        (other,) = cache_folder.glob("t-other-*.jaxexport")
        entry.write_bytes(other.read_bytes())
    fresh = ExportedProgram("t-double", _double_plus)
    with exclusive_outputs():  # as under a command without --force: the cache entry is still rewritten
        out = fresh(x, y)
    assert fresh.rejected == 1 and fresh.builds == 1 and fresh.loads == 0
    np.testing.assert_array_equal(np.asarray(out[0]), 2.0 * x + y)
    # The rebuilt entry is whole again: the next program loads it.
    third = ExportedProgram("t-double", _double_plus)
    third(x, y)
    assert third.loads == 1 and third.rejected == 0


def test_no_cache_folder_means_nothing_written(tmp_path):
    before = program_cache()
    set_program_cache(None)
    try:
        program = ExportedProgram("t-double", _double_plus)
        out = program(np.arange(3.0), np.ones(3))
    finally:
        set_program_cache(before)
    assert program.builds == 0 and program.loads == 0
    np.testing.assert_array_equal(np.asarray(out[0]), [1.0, 3.0, 5.0])
    assert list(tmp_path.iterdir()) == []
