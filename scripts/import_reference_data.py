"""Write the project's own copies of the published propeller data (data/) from reference CSV transcriptions.

The sources, transformations and cross-checks are described in docs/provenance.md. Run once by a maintainer
(`python scripts/import_reference_data.py [REFERENCE_DATA_DIR]`, a directory outside the repository holding the
reference CSVs in `fourquadrant/`, `openwater/` and `thrusters/`); the library and the tests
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


OOSTERVELD_1975 = (
    "M. W. C. Oosterveld, P. van Oossanen, 'Further computer-analyzed data of the Wageningen B-screw series', "
    "International Shipbuilding Progress 22 (251), 1975; as reprinted in M. M. Bernitsas, D. Ray, P. Kinley, "
    "'K_T, K_Q and efficiency curves for the Wageningen B-series propellers', University of Michigan, Dept. of Naval "
    "Architecture and Marine Engineering, Report 237, 1981"
)
OOSTERVELD_1970 = (
    "M. W. C. Oosterveld, 'Wake Adapted Ducted Propellers', PhD thesis, Delft University of Technology / NSMB "
    "publication 345, 1970 (also reprinted in J. Carlton, 'Marine Propellers and Propulsion')"
)


def openwater(shared: Path, target: Path) -> None:
    src = shared / "openwater"
    terms = {}
    for quantity, fname in (
        ("K_T", "wageningen_B_KT_39terms_oosterveld_vanoossanen1975.csv"),
        ("K_Q", "wageningen_B_KQ_47terms_oosterveld_vanoossanen1975.csv"),
    ):
        with (src / fname).open() as f:
            rows = list(csv.DictReader(f))
        terms[quantity] = [
            [
                float(r["C"]),
                int(r["s_J_exponent"]),
                int(r["t_PD_exponent"]),
                int(r["u_AEA0_exponent"]),
                int(r["v_Z_exponent"]),
            ]
            for r in rows
        ]
    doc = {
        "format": "jaxprop-openwater-polynomial-1",
        "name": "wageningen-b-1975",
        "title": "Wageningen B-series open-water regression polynomials (Rn = 2e6, no Reynolds correction)",
        "publication": OOSTERVELD_1975,
        "transcription": "MSS toolbox (cybergalactic/MSS, MIT licence); three public transcriptions agree term by term",
        "form": "K = sum C J^s (P/D)^t (A_E/A_0)^u Z^v; columns of each term: C, s, t, u, v",
        "validity": {"pitch_ratio": [0.5, 1.4], "area_ratio": [0.30, 1.05], "blades": [2, 7], "J": "0 to K_T = 0"},
        **terms,
    }
    (target / "wageningen-b-1975.json").write_text(json.dumps(doc, indent=1) + "\n")
    with (src / "ka4-70_nozzle19A_oosterveld1970_poly.csv").open() as f:
        rows = list(csv.DictReader(f))
    ka = {q: [] for q in ("KT", "KTn", "KQ")}
    for r in rows:
        ka[r["quantity"]].append([float(r["coef"]), int(r["x_PD_exponent"]), int(r["y_J_exponent"])])
    doc = {
        "format": "jaxprop-openwater-polynomial-1",
        "name": "ka4-70-19a-1970",
        "title": "Kaplan Ka 4-70 propeller in nozzle No. 19A, open-water regression polynomials",
        "publication": OOSTERVELD_1970,
        "transcription": "one public transcription; checked for physical plausibility only",
        "form": "K = sum coef (P/D)^x J^y; columns of each term: coef, x, y. K_T total (propeller + nozzle), "
        "K_Tn nozzle thrust, K_Q propeller torque",
        "validity": {"pitch_ratio": [0.6, 1.4], "J": "0 to K_T = 0"},
        "K_T": ka["KT"],
        "K_Tn": ka["KTn"],
        "K_Q": ka["KQ"],
    }
    (target / "ka4-70-19a-1970.json").write_text(json.dumps(doc, indent=1) + "\n")


def examples(shared: Path, target: Path) -> None:
    """Example user files, one of each kind (docs/data-formats.md), all from published numbers."""
    b470 = json.loads((ROOT / "data" / "fourquadrant" / "b4-70-pd1.0.json").read_text())
    lines = [
        "# Wageningen B4-70, P/D 1.0, four-quadrant Fourier series in the published scaling, that is with",
        "# the columns 100 C_T* and -1000 C_Q* as printed in the tables (read with scaling='published').",
        "# pitch_ratio: 1.0",
        f"# source: {ROD_2006}",
        "k,A_T,B_T,A_Q,B_Q",
    ]
    for i, k in enumerate(b470["k"]):
        a_t, b_t = 100 * b470["A_T"][i], 100 * b470["B_T"][i]
        a_q, b_q = -1000 * b470["A_Q"][i], -1000 * b470["B_Q"][i]
        lines.append(f"{k},{a_t:.10g},{b_t:.10g},{a_q:.10g},{b_q:.10g}")
    (target / "fourier_b4-70-pd1.0_published.csv").write_text("\n".join(lines) + "\n")

    # Thruster bench data: Blue Robotics T200 at 16 V, bollard (v_a = 0), no torque measured.
    with (shared / "thrusters" / "bluerobotics_T200_bollard_10-20V_2019-09.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["supply_voltage_V"] == "16" and float(r["rpm_signed"]) != 0]
    lines = [
        "# Blue Robotics T200 thruster, bollard test at 16 V (v_a = 0), forward and reverse; no torque measured.",
        "# source: Blue Robotics, 'T200 Public Performance Data 10-20V September 2019' (published workbook);",
        "# n = rpm / 60 (signed: reverse < 0), T = 9.80665 x force in kgf. Thrust of the whole ducted unit.",
        "# rho is not stated by the publisher: fresh water assumed.",
        "# diameter: 0.076",
        "# rho: 1000",
        "n,v_a,T",
    ]
    for r in rows:
        lines.append(f"{float(r['rpm_signed']) / 60:.6g},0,{float(r['thrust_N']):.6g}")
    (target / "thruster_t200_bollard_16V.csv").write_text("\n".join(lines) + "\n")


def derived_examples(target: Path) -> None:
    """Examples computed from the bundled published data with the library (run after the data files exist)."""
    import jax

    jax.config.update("jax_enable_x64", True)
    import numpy as np

    import jaxprop as jp

    model = jp.data.load("b4-70-pd1.4")
    beta_deg = np.arange(0.0, 360.0, 5.0)
    c_t, c_q = (np.asarray(x) for x in model.coefficients(np.deg2rad(beta_deg)))
    lines = [
        "# Four-quadrant samples of the Wageningen B4-70, P/D 1.4 series every 5 deg (plain C_T, C_Q).",
        f"# source: {ROD_2006}",
        "# pitch_ratio: 1.4",
        "beta_deg,C_T,C_Q",
    ]
    lines += [f"{b:g},{t:.6f},{q:.7f}" for b, t, q in zip(beta_deg, c_t, c_q, strict=True)]
    (target / "samples_b4-70-pd1.4.csv").write_text("\n".join(lines) + "\n")

    ka = jp.KaNozzlePolynomial(1.4)
    J = np.round(np.arange(0.0, ka.zero_thrust_advance_ratio, 0.05), 2)
    k_t, k_q, _ = (np.asarray(x) for x in ka.open_water(J))
    lines = [
        "# Open-water table of the Ka 4-70 propeller in nozzle 19A at P/D 1.4 (total thrust, propeller torque),",
        "# from the regression polynomials of the source below, J = 0 to zero thrust.",
        f"# source: {OOSTERVELD_1970}",
        "# pitch_ratio: 1.4",
        "J,K_T,K_Q",
    ]
    lines += [f"{j:g},{t:.5f},{q:.6f}" for j, t, q in zip(J, k_t, k_q, strict=True)]
    (target / "open_water_ka4-70-19a-pd1.4.csv").write_text("\n".join(lines) + "\n")


def main() -> None:
    shared = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT.parent / "shared" / "data"
    target = ROOT / "data" / "fourquadrant"
    target.mkdir(parents=True, exist_ok=True)
    for src in sorted((shared / "fourquadrant").glob("*.csv")):
        m = re.fullmatch(r"wageningen_B(\d)-(\d+)_PD([\d.]+)_roddy2006\.csv", src.name)
        assert m is not None, src
        fourquadrant(src, target / f"b{m.group(1)}-{m.group(2)}-pd{m.group(3)}.json")
        print("wrote", target / f"b{m.group(1)}-{m.group(2)}-pd{m.group(3)}.json")
    ow = ROOT / "data" / "openwater"
    ow.mkdir(parents=True, exist_ok=True)
    openwater(shared, ow)
    print("wrote", ow)
    ex = ROOT / "data" / "examples"
    ex.mkdir(parents=True, exist_ok=True)
    examples(shared, ex)
    derived_examples(ex)
    print("wrote", ex)


if __name__ == "__main__":
    main()
