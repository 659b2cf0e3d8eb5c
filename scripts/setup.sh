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
# The C and FMU exports are compiled by the tests (gcc, -std=c99): install the Debian package if it is missing.
if ! command -v gcc >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  apt-get install -y -qq gcc >/dev/null 2>&1 || (apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq gcc >/dev/null 2>&1) \
    || echo "setup.sh: could not install gcc; the C and FMU export tests will be skipped" >&2
fi
