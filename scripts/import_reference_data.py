"""Write the project's own copies of the published propeller data (data/) from the reference CSVs (../shared/data).

Run once by a maintainer (`python scripts/import_reference_data.py [SHARED_DATA_DIR]`); the library and the tests
read only data/. Each output file is JSON: metadata (series, blades, blade-area ratio, P/D, nozzle, harmonics,
the original publication, the table scaling undone, known defects) and the coefficient columns. Numbers are copied
verbatim from the reference CSVs (which already undo the tables' 100 C_T* and -1000 C_Q* factors).
"""

from __future__ import annotations

import csv
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

ROD_2006 = (
    "R. F. Roddy, D. E. Hess, W. Faller, 'Neural Network Predictions of the 4-Quadrant Wageningen Propeller Series', "
    "NSWCCD-50-TR-2006/004, Naval Surface Warfare Center Carderock Division, April 2006"
)
VAN_LAMMEREN_1969 = (
    "W. P. A. van Lammeren, J. D. van Manen, M. W. C. Oosterveld, 'The Wageningen B-screw series', "
    "Transactions of SNAME 77, 1969, pp. 269-317"
)
TRANSCRIPTION = (
    "public transcription in the ShipSIM Modelica library (BasilioPV/ShipSIM, ShipSIM/Functions.mo, function "
    "WageningenB_4Q_Matrix, BSD-3 licence); table numbers of the report were not checked against it"
)
SCALING = (
    "The published tables list 100 C_T* and -1000 C_Q*; these coefficients were divided by 100 and by -1000, so "
    "that C_T > 0 and C_Q > 0 in ahead running."
)
DEFECTS = {
    "b4-100-pd1.0": [
        {
            "coefficient": "B_T[29]",
            "published": 0.031461,
            "corrected": 0.0,
            "description": (
                "B_T[29] = 0.031461 is about 55 times its neighbouring harmonics and moves zero thrust to J = 1.148 "
                "(B-series polynomial: 1.024); zeroing it gives J0 = 1.046 and max dK_T = 0.031 against the "
                "polynomial, in line with the other sets. Almost certainly a transcription error."
            ),
        }
    ],
    "b4-70-pd0.6": [
        {
            "coefficient": "A_Q",
            "description": (
                "10 K_Q(0) = 0.290 from the series against 0.248 from the B-series polynomial (+17 %), while the "
                "neighbouring pitch ratios agree within 1-3 %. Unresolved; no corrected variant."
            ),
        }
    ],
    "b4-40-pd1.0": [
        {
            "coefficient": "C_T",
            "description": (
                "Zero-thrust J = 1.038 against 1.113 from the B-series polynomial (the polynomial is weakest at low "
                "blade area). No corrected variant."
            ),
        }
    ],
}


def fourquadrant(src: Path, out: Path) -> None:
    m = re.fullmatch(r"wageningen_B(\d)-(\d+)_PD([\d.]+)_roddy2006\.csv", src.name)
    if m is None:
        raise SystemExit(f"{src}: unexpected file name")
    blades, area, pd = int(m.group(1)), int(m.group(2)), m.group(3)
    name = f"b{blades}-{area}-pd{pd}"
    with src.open() as f:
        rows = list(csv.DictReader(f))
    columns = {c: [float(r[c]) for r in rows] for c in ("A_T", "B_T", "A_Q", "B_Q")}
    ks = [int(r["k"]) for r in rows]
    if ks != list(range(len(ks))):
        raise SystemExit(f"{src}: harmonics are not 0..K")
    doc = {
        "format": "jaxprop-fourquadrant-1",
        "name": name,
        "title": f"Wageningen B{blades}-{area}, P/D {pd}, four-quadrant Fourier series",
        "series": "Wageningen B",
        "blades": blades,
        "area_ratio": area / 100.0,
        "pitch_ratio": float(pd),
        "nozzle": None,
        "handedness": "right",
        "harmonics": len(ks) - 1,
        "publication": ROD_2006,
        "original_tests": VAN_LAMMEREN_1969,
        "transcription": TRANSCRIPTION,
        "scaling_undone": SCALING,
        "convention": (
            "C_T(beta) = sum_k A_T[k] cos(k beta) + B_T[k] sin(k beta), C_Q likewise; beta = atan2(v_a, 0.7 pi n D) "
            "in radians; T = 0.5 rho C_T (v_a^2 + v_p^2) pi D^2 / 4, Q = 0.5 rho C_Q (v_a^2 + v_p^2) pi D^3 / 4"
        ),
        "defects": DEFECTS.get(name, []),
        "k": ks,
        **columns,
    }
    out.write_text(json.dumps(doc, indent=1) + "\n")


def main() -> None:
    shared = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT.parent / "shared" / "data"
    target = ROOT / "data" / "fourquadrant"
    target.mkdir(parents=True, exist_ok=True)
    for src in sorted((shared / "fourquadrant").glob("*.csv")):
        m = re.fullmatch(r"wageningen_B(\d)-(\d+)_PD([\d.]+)_roddy2006\.csv", src.name)
        assert m is not None, src
        fourquadrant(src, target / f"b{m.group(1)}-{m.group(2)}-pd{m.group(3)}.json")
        print("wrote", target / f"b{m.group(1)}-{m.group(2)}-pd{m.group(3)}.json")


if __name__ == "__main__":
    main()
