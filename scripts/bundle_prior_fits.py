"""Copy the harmonic-4 fits of the bundled Wageningen sets (fits/results/harmonic-4/) into the package data
(data/atlas/harmonic4_fits.json), so that `jaxprop.fitting.wageningen_prior` works from an installed package too.

Run after scripts/regenerate_fits.py: `.venv/bin/python scripts/bundle_prior_fits.py`.
"""

import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    out = {}
    for path in sorted((ROOT / "fits" / "results" / "harmonic-4").glob("*.json")):
        doc = json.loads(path.read_text())
        if doc["model"] != "harmonic-4" or not doc["success"] or doc["source"].get("kind") != "fourier":
            continue
        if path.stem.startswith("ka"):  # the nozzle polynomial: first quadrant only, not a four-quadrant set
            continue
        params = {k: v for k, v in doc["params"].items() if not k.endswith("_deg")}
        out[path.stem] = {"source": doc["source"]["source"], "params": params}
    target = ROOT / "data" / "atlas" / "harmonic4_fits.json"
    target.write_text(
        json.dumps({"format": "jaxprop-harmonic4-fits-1", "model": "harmonic-4", "fits": out}, indent=1) + "\n"
    )
    print(f"wrote {target} ({len(out)} fits)")


if __name__ == "__main__":
    main()
