#!/usr/bin/env bash
# Set everything up and run the main job: fit the L-model to the bundled default propeller (Wageningen B4-70,
# P/D 1.4), write the result to out/b4-70-pd1.4.json and print the report.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/jaxprop fit b4-70-pd1.4 --out out/b4-70-pd1.4.json
