#!/usr/bin/env bash
# Set everything up and run the main job: fit the L-model to the bundled default propeller (Wageningen B4-70,
# P/D 1.4), write the result to out/b4-70-pd1.4.json and its figure to out/b4-70-pd1.4-fit.png, and print the
# report. Running it again replaces the main job's own two outputs (--force), nothing else.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p out
.venv/bin/jaxprop fit b4-70-pd1.4 --out out/b4-70-pd1.4.json --plot out/ --force
