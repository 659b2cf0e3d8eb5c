#!/usr/bin/env bash
# Create (or reuse) the project's virtual environment in .venv and install jaxprop with its test extras.
# Used by scripts/main.sh, scripts/test.sh and .ci/run; needs only python3 (>= 3.11) with venv and pip.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --disable-pip-version-check --upgrade pip
.venv/bin/python -m pip install --quiet --disable-pip-version-check -e '.[test]'
