#!/usr/bin/env bash
# Set everything up, check lint and formatting, and run the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/ruff check .
.venv/bin/ruff format --check .
.venv/bin/basedpyright
.venv/bin/python -m pytest --durations=15
# The benchmark is not a test: a tiny smoke run keeps it working.
.venv/bin/python benchmarks/bench.py --smoke
.venv/bin/python benchmarks/inverse_bench.py --smoke
