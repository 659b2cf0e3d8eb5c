#!/usr/bin/env bash
# Set everything up, check lint and formatting, and run the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/basedpyright
# One persistent compilation cache shared by the tests and the processes they start, for this run only (.ci/run
# makes the folder; a run by hand gets its own temporary one).
if [ -z "${JAXPROP_TEST_CACHE:-}" ]; then
  JAXPROP_TEST_CACHE=$(mktemp -d)
  trap 'rm -rf "$JAXPROP_TEST_CACHE"' EXIT
fi
export JAXPROP_TEST_CACHE
# Two workers (pytest-xdist), one per core: most tests are Python tracing and XLA compilation, one core each; the
# whole suite took 19 min this way against 34 min in one process (the same 990 tests, a quiet machine), and 13 min
# after the test-time work of issue 25 (995 tests). `--dist loadfile` keeps each file on one worker: a module's
# fixtures (fits, compiled solvers) are computed once, not once per worker, and its tests share the traced programs.
.venv/bin/python -m pytest -n 2 --dist loadfile --durations=20
# The benchmark is not a test: a tiny smoke run keeps it working.
.venv/bin/python benchmarks/bench.py --smoke
.venv/bin/python benchmarks/inverse_bench.py --smoke
