"""Benchmarks: the same as `jaxprop bench` (see jaxprop/bench.py for what is measured).

.venv/bin/python scripts/bench.py [--quick | --smoke] [--json OUT] [--dtype float64|float32|both]
"""

import sys

from jaxprop.bench import main

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
