"""Bundled data (Wageningen four-quadrant series, open-water polynomials), user files, validation."""

import warnings

import numpy as np
import pytest

import jaxprop as jp
from jaxprop.analysis import open_water_facts
from jaxprop.data import DataDefectWarning, DataFileError

# docs/provenance.md, cross-check table: series / polynomial for K_T(0), 10 K_Q(0), J(K_T = 0); max |dK_T|, max |d10K_Q|
# over 0 <= J <= 0.95 J0 (J0 of the polynomial).
CROSS_CHECK = {
    "b4-100-pd1.0": (0.5169, 0.5035, 0.7714, 0.7588, 1.148, 1.024, 0.0795, 0.0295),
    "b4-85-pd1.0": (0.4673, 0.4811, 0.7158, 0.7240, 1.035, 1.042, 0.0316, 0.0165),
    "b4-70-pd1.0": (0.4499, 0.4547, 0.6607, 0.6754, 1.030, 1.062, 0.0126, 0.0362),
    "b4-55-pd1.0": (0.4179, 0.4243, 0.5919, 0.6129, 1.090, 1.086, 0.0245, 0.0210),
    "b4-40-pd1.0": (0.3835, 0.3897, 0.5230, 0.5366, 1.038, 1.113, 0.0381, 0.0622),
    "b3-65-pd1.0": (0.4143, 0.4415, 0.6461, 0.6719, 1.056, 1.056, 0.0313, 0.0310),
    "b6-80-pd1.0": (0.4930, 0.4849, 0.7013, 0.7164, 1.056, 1.050, 0.0123, 0.0205),
    "b7-85-pd1.0": (0.5158, 0.5028, 0.7455, 0.7570, 1.052, 1.039, 0.0252, 0.0129),
    "b4-70-pd0.5": (0.1877, 0.1990, 0.1737, 0.1790, 0.560, 0.546, 0.0117, 0.0066),
    "b4-70-pd0.6": (0.2421, 0.2500, 0.2902, 0.2481, 0.652, 0.651, 0.0079, 0.0483),
    "b4-70-pd0.8": (0.3461, 0.3542, 0.4296, 0.4336, 0.851, 0.856, 0.0115, 0.0169),
    "b4-70-pd1.2": (0.5193, 0.5455, 0.9483, 0.9631, 1.243, 1.272, 0.0301, 0.0243),
    "b4-70-pd1.4": (0.5934, 0.6244, 1.2736, 1.2827, 1.469, 1.490, 0.0386, 0.0229),
}


def load_quiet(name, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataDefectWarning)
        return jp.data.load(name, **kwargs)


def test_names():
    assert jp.data.names() == sorted(CROSS_CHECK)
    assert "b4-70-pd1.4" in jp.data.names()


@pytest.mark.parametrize("name", sorted(CROSS_CHECK))
def test_cross_check_table(name):
    # Every bundled set reproduces docs/provenance.md's table to its printed digits (half a unit of the last digit).
    kt0, kt0_p, kq0, kq0_p, j0, j0_p, dkt, dkq = CROSS_CHECK[name]
    meta = jp.data.info(name)
    model = load_quiet(name)
    poly = jp.BSeriesPolynomial(meta["pitch_ratio"], meta["area_ratio"], meta["blades"], extrapolate=True)
    series, polynomial = open_water_facts(model), poly.facts()
    assert series.kt0 == pytest.approx(kt0, abs=5e-5)
    assert polynomial.kt0 == pytest.approx(kt0_p, abs=5e-5)
    assert 10 * series.kq0 == pytest.approx(kq0, abs=5e-5)
    assert 10 * polynomial.kq0 == pytest.approx(kq0_p, abs=5e-5)
    assert series.j_zero_thrust == pytest.approx(j0, abs=5e-4)
    assert polynomial.j_zero_thrust == pytest.approx(j0_p, abs=5e-4)
    J = np.linspace(0, 0.95 * polynomial.j_zero_thrust, 4001)
    a, b = jp.open_water(model, J), poly.open_water(J)
    assert np.max(np.abs(np.asarray(a[0] - b[0]))) == pytest.approx(dkt, abs=5e-5)
    assert np.max(np.abs(np.asarray(10 * (a[1] - b[1])))) == pytest.approx(dkq, abs=5e-5)


def test_b4_70_zero_angles():
    # docs/provenance.md: B4-70 P/D 1.0 zero thrust at beta = 25.11 deg, zero torque at 26.62 deg.
    facts = open_water_facts(jp.data.load("b4-70-pd1.0"))
    assert facts.beta_zero_thrust_deg == pytest.approx(25.11, abs=0.005)
    assert facts.beta_zero_torque_deg == pytest.approx(26.62, abs=0.005)


def test_info_metadata():
    meta = jp.data.info("b4-70-pd1.4")
    assert (meta["blades"], meta["area_ratio"], meta["pitch_ratio"], meta["nozzle"]) == (4, 0.7, 1.4, None)
    assert meta["harmonics"] == 30
    assert "NSWCCD-50-TR-2006/004" in meta["publication"]
    assert "-1000" in meta["scaling_undone"]
    # eq. 6: phi = atan(1.4 / pi) = 24.02 deg
    assert meta["pitch_angle_deg"] == pytest.approx(24.02, abs=0.005)
    assert meta["pitch_angle"] == pytest.approx(np.arctan(1.4 / np.pi), rel=1e-15)
    assert [d["coefficient"] for d in jp.data.info("b4-100-pd1.0")["defects"]] == ["B_T[29]"]


def test_unknown_name_lists_close_matches():
    with pytest.raises(KeyError, match=r"close matches: b4-70-pd1\.4"):
        jp.data.load("B4-70-PD1.45")


def test_known_defect_warns_and_correction_is_explicit():
    with pytest.warns(DataDefectWarning, match=r"B_T\[29\]"):
        published = jp.data.load("b4-100-pd1.0")
    assert float(published.b_t[29]) == 0.031461  # the published value is kept
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        corrected = jp.data.load("b4-100-pd1.0", corrected=True)
    assert float(corrected.b_t[29]) == 0.0
    # docs/provenance.md, known defect 1: zeroing B_T[29] gives J0 = 1.046.
    assert open_water_facts(corrected).j_zero_thrust == pytest.approx(1.046, abs=5e-4)
    with pytest.raises(ValueError, match="no documented correction"):
        jp.data.load("b4-70-pd1.0", corrected=True)


# --- validation --------------------------------------------------------------------------------------------------


def test_validate_finds_b4_100_defect():
    findings = jp.data.validate("b4-100-pd1.0")
    assert "B_T[29]" in [f.where for f in findings]
    outlier = next(f for f in findings if f.where == "B_T[29]")
    assert outlier.check == "harmonic_outlier" and outlier.value > outlier.limit
    corrected = jp.data.validate(load_quiet("b4-100-pd1.0", corrected=True), jp.data.info("b4-100-pd1.0"))
    assert corrected == []


def test_validate_clean_set():
    assert jp.data.validate("b4-70-pd1.0") == []


def test_validate_flags_exactly_the_known_defects():
    # docs/provenance.md lists three defects: B4-100 (B_T[29]), B4-70 P/D 0.6 (K_Q(0)), B4-40 (zero-thrust J).
    flagged = {name: {f.check for f in jp.data.validate(name)} for name in jp.data.names()}
    assert {name for name, checks in flagged.items() if checks} == {"b4-100-pd1.0", "b4-70-pd0.6", "b4-40-pd1.0"}
    assert "polynomial_kq0" in flagged["b4-70-pd0.6"]
    assert "polynomial_j0" in flagged["b4-40-pd1.0"]


def test_validate_zero_thrust_and_torque_sign():
    # A model with no zero thrust in the first quadrant, and one whose torque is negative in ahead running.
    no_zero = jp.FourierModel([0.5, 0.0], [0.0, 0.0], [0.05, 0.0], [0.0, 0.0])
    assert [f.check for f in jp.data.validate(no_zero)] == ["zero_thrust"]
    wrong_sign = jp.FourierModel([0.0, 0.3], [0.0, -0.5], [0.0, -0.04], [0.0, 0.0])
    checks = [f.check for f in jp.data.validate(wrong_sign)]
    assert checks == ["torque_sign"]


# --- open-water polynomials --------------------------------------------------------------------------------------


def test_b_series_spot_values():
    # docs/provenance.md, spot values: B4-70 at J = 0 / 0.4 / 0.8 (4 decimals).
    for pd, kt, kq in (
        (1.0, [0.4547, 0.3142, 0.1297], [0.6754, 0.4921, 0.2397]),
        (1.4, [0.6244, 0.5025, 0.3299], [1.2827, 1.0479, 0.7234]),
    ):
        k_t, k_q, _ = jp.BSeriesPolynomial(pd, 0.70, 4).open_water([0.0, 0.4, 0.8])
        assert np.allclose(np.asarray(k_t), kt, atol=5e-5)
        assert np.allclose(10 * np.asarray(k_q), kq, atol=5e-5)


@pytest.mark.parametrize(
    ("pd", "kt0", "kq0", "j0", "eta_max"),
    [
        (0.6, 0.234, 0.158, 0.51, 0.40),
        (0.8, 0.370, 0.271, 0.67, 0.52),
        (1.0, 0.526, 0.442, 0.83, 0.58),
        (1.2, 0.694, 0.668, 1.00, 0.61),
        (1.4, 0.866, 0.933, 1.14, 0.60),
    ],
)
def test_ka_nozzle_table(pd, kt0, kq0, j0, eta_max):
    # docs/provenance.md's Ka 4-70 / 19A table (3 and 2 decimals). J0 at P/D 1.2 is 0.994: the table's 1.00 is the
    # only entry off by more than half a unit (tolerance 0.01 for J0).
    facts = jp.KaNozzlePolynomial(pd).facts()
    assert facts.kt0 == pytest.approx(kt0, abs=5e-4)
    assert 10 * facts.kq0 == pytest.approx(kq0, abs=5e-4)
    assert facts.j_zero_thrust == pytest.approx(j0, abs=0.01)
    assert facts.eta_peak == pytest.approx(eta_max, abs=5e-3)
    # "the nozzle carries about half of the bollard thrust"
    ka = jp.KaNozzlePolynomial(pd)
    assert 0.3 < float(ka.nozzle_thrust(0.0)) / facts.kt0 < 0.7


def test_polynomial_ranges_enforced():
    with pytest.raises(jp.OpenWaterRangeError, match=r"pitch_ratio = 1\.6"):
        jp.BSeriesPolynomial(1.6, 0.7, 4)
    with pytest.raises(jp.OpenWaterRangeError, match="blades = 8"):
        jp.BSeriesPolynomial(1.0, 0.7, 8)
    with pytest.raises(jp.OpenWaterRangeError, match=r"pitch_ratio = 0\.5"):
        jp.KaNozzlePolynomial(0.5)
    poly = jp.BSeriesPolynomial(1.0, 0.7, 4)
    with pytest.raises(jp.OpenWaterRangeError, match="J must lie in"):
        poly.open_water(1.2)
    # The explicit opt-out evaluates anyway.
    k_t, _, _ = jp.BSeriesPolynomial(1.0, 0.7, 4, extrapolate=True).open_water(1.2)
    assert float(k_t) < 0


def test_polynomial_samples_are_four_quadrant_coefficients():
    # samples() converts K to C: K_T = (pi/8) C_T (J^2 + 0.49 pi^2) with J = 0.7 pi tan(beta).
    ka = jp.KaNozzlePolynomial(1.4)
    beta, c_t, c_q = ka.samples(30)
    J = 0.7 * np.pi * np.tan(beta)
    k_t, k_q, _ = ka.open_water(np.clip(J, 0, ka.zero_thrust_advance_ratio))
    scale = np.pi / 8 * (J**2 + 0.49 * np.pi**2)
    assert np.allclose(c_t * scale, np.asarray(k_t), atol=1e-12)
    assert np.allclose(c_q * scale, np.asarray(k_q), atol=1e-12)
    assert beta[0] == 0 and J[-1] == pytest.approx(ka.zero_thrust_advance_ratio, rel=1e-12)


# --- user files --------------------------------------------------------------------------------------------------


def test_published_and_plain_csv_load_to_the_same_model(tmp_path):
    published = jp.data.read_fourier_csv(jp.data.example_path("fourier_b4-70-pd1.0_published.csv"), "published")
    bundled = jp.data.load("b4-70-pd1.0")
    plain = tmp_path / "plain.csv"
    rows = ["k,A_T,B_T,A_Q,B_Q"] + [
        f"{k},{bundled.a_t[k]!r},{bundled.b_t[k]!r},{bundled.a_q[k]!r},{bundled.b_q[k]!r}" for k in range(31)
    ]
    plain.write_text("\n".join(str(r) for r in rows).replace("Array(", "").replace(", dtype=float64)", "") + "\n")
    twin = jp.data.read_fourier_csv(plain)
    for a, b, c in zip(
        (published.a_t, published.b_t, published.a_q, published.b_q),
        (twin.a_t, twin.b_t, twin.a_q, twin.b_q),
        (bundled.a_t, bundled.b_t, bundled.a_q, bundled.b_q),
        strict=True,
    ):
        assert np.allclose(np.asarray(a), np.asarray(b), rtol=1e-12, atol=1e-15)
        assert np.allclose(np.asarray(a), np.asarray(c), rtol=1e-12, atol=1e-15)


def test_every_example_file_reads():
    assert isinstance(jp.data.read(jp.data.example_path("fourier_b4-70-pd1.0_published.csv")), jp.FourierModel)
    samples = jp.data.read(jp.data.example_path("samples_b4-70-pd1.4.csv"))
    assert samples.beta.size == 72 and samples.metadata["pitch_ratio"] == 1.4
    table = jp.data.read(jp.data.example_path("open_water_ka4-70-19a-pd1.4.csv"))
    assert table.k_t[0] == pytest.approx(0.866, abs=5e-4)
    thruster = jp.data.read(jp.data.example_path("thruster_t200_bollard_16V.csv"))
    assert (thruster.diameter, thruster.rho, thruster.torque) == (0.076, 1000.0, None)
    # docs/provenance.md, "The T200 bench data": T200 forward K_T = T / (rho n^2 D^4) about 0.43 (16 V: 0.428).
    ahead = thruster.n > 0
    k_t = thruster.thrust[ahead] / (1000.0 * thruster.n[ahead] ** 2 * 0.076**4)
    assert np.mean(k_t) == pytest.approx(0.428, abs=0.005)


def test_samples_conversions_are_consistent():
    # Thruster rows -> (beta, C_T): at v_a = 0, K_T = (pi/8) C_T 0.49 pi^2 = T / (rho n^2 D^4), and beta = 0 or pi.
    thruster = jp.data.read(jp.data.example_path("thruster_t200_bollard_16V.csv"))
    s = thruster.samples()
    k_t = thruster.thrust / (thruster.rho * thruster.n**2 * thruster.diameter**4)
    assert np.allclose(np.pi / 8 * s.c_t * 0.49 * np.pi**2, k_t, rtol=1e-12)
    assert set(np.round(np.abs(s.beta), 12)) <= {0.0, round(np.pi, 12)}
    # Open-water table of a model -> samples equal the model's coefficients at those beta.
    model = jp.LModel.paper()
    J = np.linspace(0, 1, 11)
    k_t, k_q, _ = (np.asarray(x) for x in jp.open_water(model, J))
    samples = jp.data.OpenWaterTable(J, k_t, k_q).samples()
    c_t, c_q = model.coefficients(samples.beta)
    assert samples.c_t is not None and samples.c_q is not None
    assert np.allclose(samples.c_t, np.asarray(c_t), atol=1e-14)
    assert np.allclose(samples.c_q, np.asarray(c_q), atol=1e-14)


def test_thruster_samples_with_torque_and_left_hand(tmp_path):
    # Measured (n, v_a, T, Q) of a left-handed propeller map to the model's curves (docs/conventions.md).
    model = jp.LModel.paper()
    prop = jp.Propeller(model, 0.15, 1000.0, handedness="left")
    n = np.array([-20.0, -15.0, 10.0, -5.0])
    v_a = np.array([0.0, 1.0, 0.5, -1.0])
    t, q = (np.asarray(x) for x in prop.thrust_torque(n, v_a))
    path = tmp_path / "left.csv"
    body = "\n".join(f"{a},{b},{c!r},{d!r}" for a, b, c, d in zip(n, v_a, t.tolist(), q.tolist(), strict=True))
    path.write_text(f"# diameter: 0.15\n# rho: 1000\n# handedness: left\nn,v_a,T,Q\n{body}\n")
    s = jp.data.read_thruster_csv(path).samples()
    c_t, c_q = model.coefficients(s.beta)
    assert s.c_t is not None and s.c_q is not None
    assert np.allclose(s.c_t, np.asarray(c_t), atol=1e-13)
    assert np.allclose(s.c_q, np.asarray(c_q), atol=1e-13)


BAD_FILES = [
    ("fourier", "k,A_T,B_T,A_Q\n0,1,0,1\n", "missing column", "B_Q", 1),
    ("fourier", "k,A_T,B_T,A_Q,BQ\n0,1,0,1,0\n", "did you mean 'B_Q'", "BQ", 1),
    ("fourier", "k,A_T,B_T,A_Q,B_Q\n0,1,0,1,0\n1,x1,0,1,0\n", "not a number: 'x1'", "A_T", 3),
    ("fourier", "k,A_T,B_T,A_Q,B_Q\n0,1,0,nan,0\n", "must be finite", "A_Q", 2),
    ("fourier", "k,A_T,B_T,A_Q,B_Q\n0,1,0,1,inf\n", "must be finite", "B_Q", 2),
    ("fourier", "k,A_T,B_T,A_Q,B_Q\n0,1,0,1,0\n1,1,0,1,0\n1,1,0,1,0\n", "k = 1 appears twice", "k", 4),
    ("fourier", "k,A_T,B_T,A_Q,B_Q\n0,1,0,1,0\n2,1,0,1,0\n", "missing harmonics k = 1", "k", None),
    ("fourier", "k,A_T,B_T,A_Q,B_Q\n0,1,0,1,0\n1,1,0,1\n", "expected 5 cells", None, 3),
    ("fourier", "k,A_T,B_T,A_Q,B_Q\n0,1,0,1,0\n1.5,1,0,1,0\n", "whole number", "k", 3),
    ("fourier", "k,A_T,B_T,A_Q,B_Q\n0,1,,1,0\n", "empty cell", "B_T", 2),
    ("fourier", "", "empty file", None, None),
    ("fourier", "# only a comment\n", "empty file", None, None),
    ("fourier", "k,A_T,B_T,A_Q,B_Q\n", "no data rows", None, 1),
    ("samples", "beta_deg,C_T,C_Q\n10,0.2,0.03\n400,0.1,0.01\n", "outside any period", "beta_deg", 3),
    ("samples", "beta_deg,C_T,C_Q\n10,0.2,0.03\n-350,0.1,0.01\n", "appears twice", "beta_deg", 3),
    ("open_water", "J,K_T,K_Q\n0,0.4,0.06\n-0.1,0.5,0.07\n", "must be >= 0", "J", 3),
    ("thruster", "# rho: 1000\nn,v_a,T\n10,0,5\n", "missing metadata line '# diameter", None, None),
    ("thruster", "# diameter: -1\n# rho: 1000\nn,v_a,T\n10,0,5\n", r"'diameter' must lie in 0\.005\.\.20 m", None, 1),
]


@pytest.mark.parametrize(("kind", "text", "message", "column", "line"), BAD_FILES)
def test_bad_files_name_file_line_and_column(tmp_path, kind, text, message, column, line):
    path = tmp_path / f"bad_{kind}.csv"
    path.write_text(text)
    reader = {
        "fourier": jp.data.read_fourier_csv,
        "samples": jp.data.read_samples_csv,
        "open_water": jp.data.read_open_water_csv,
        "thruster": jp.data.read_thruster_csv,
    }[kind]
    with pytest.raises(DataFileError, match=message) as info:
        reader(path)
    assert str(path) in str(info.value)
    assert info.value.column == column
    assert info.value.line == line


def test_missing_file_and_unknown_kind(tmp_path):
    with pytest.raises(DataFileError, match="no such file"):
        jp.data.read(tmp_path / "absent.csv")
    other = tmp_path / "other.csv"
    other.write_text("x,y\n1,2\n")
    with pytest.raises(DataFileError, match="match no known kind"):
        jp.data.read(other)


# --- catalogue, one defect wording, data commands ------------------------------------------------------------------


def test_catalogue_lists_every_fittable_bundled_source():
    entries = {e.name: e for e in jp.data.catalogue()}
    assert set(jp.data.names()) < set(entries)
    assert jp.data.names(include_variants=True) == list(entries)
    corrected = entries["b4-100-pd1.0:corrected"]
    assert (corrected.kind, corrected.base, corrected.corrected, corrected.corrections, corrected.defects) == (
        "fourier",
        "b4-100-pd1.0",
        True,
        ("B_T[29]",),
        (),
    )
    # Only sets with a documented correction have a corrected variant (b4-40, b4-70-pd0.6 have none).
    assert [n for n in entries if n.endswith(":corrected")] == ["b4-100-pd1.0:corrected"]
    ka = entries["ka4-70-19a-pd1.4"]
    assert (ka.kind, ka.blades, ka.area_ratio, ka.pitch_ratio, ka.nozzle) == ("polynomial", 4, 0.70, 1.4, "19A")
    assert isinstance(ka.load(), jp.KaNozzlePolynomial)
    assert ka.info()["checksum"].startswith("sha256:")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the corrected variant loads without a defect warning
        model = jp.data.entry(" B4-100-PD1.0:corrected ").load()
    assert isinstance(model, jp.FourierModel) and float(model.b_t[29]) == 0.0
    with pytest.warns(DataDefectWarning, match=r"B_T\[29\]"):
        defective = jp.data.entry("b4-100-pd1.0").load()
    assert isinstance(defective, jp.FourierModel) and float(defective.b_t[29]) == 0.031461
    assert corrected.to_json()["corrections"] == ["B_T[29]"]
    with pytest.raises(KeyError, match=r"close matches: ka4-70-19a-pd1\.4"):
        jp.data.entry("ka4-70-19a-pd1.5")


def test_one_defect_wording_in_load_show_and_check():
    # The warning on load and the finding of validate (data check) give the same size ratio, measured one way:
    # |B_T[29]| over the median of |A_T|, |B_T| at k = 24..34 without 29 (independent NumPy computation here).
    import re

    doc = json_of("b4-100-pd1.0")
    a, b = np.abs(np.array(doc["A_T"])), np.abs(np.array(doc["B_T"]))
    window = [k for k in range(24, 35) if k != 29 and k < a.size]
    ratio = b[29] / np.median(np.concatenate([a[window], b[window]]))
    with pytest.warns(DataDefectWarning) as caught:
        jp.data.load("b4-100-pd1.0")
    finding = next(f for f in jp.data.validate("b4-100-pd1.0") if f.where == "B_T[29]")
    numbers = [re.findall(r"is ([0-9.]+) times", text) for text in (str(caught[0].message), finding.message)]
    assert numbers[0] == numbers[1] == [f"{ratio:.1f}"]
    assert finding.value == pytest.approx(ratio, rel=1e-12)
    described = jp.data.defect_description("b4-100-pd1.0", jp.data.info("b4-100-pd1.0")["defects"][0])
    assert f"{ratio:.1f} times" in described and "55 times" not in described


def json_of(name):
    import json

    folder = jp.data.example_path("fourier_b4-70-pd1.0_published.csv").parents[1] / "fourquadrant"
    return json.loads((folder / f"{name}.json").read_text())


def run_cli(capsys, monkeypatch, *argv):
    from jaxprop.cli import main

    monkeypatch.setenv("JAXPROP_CACHE_DIR", "")
    code = main(list(argv))
    out = capsys.readouterr()
    return code, out.out, out.err


def test_data_show_b4_100_prints_the_hump_peak(capsys, monkeypatch):
    # It printed "peak eta_0 = 169.68"; the peak of the published curve's hump is 0.7733 (open_water_facts, whose
    # dense-grid oracle is in test_open_water.py), and K_T(0) = 0.5169 as docs/provenance.md's cross-check table.
    code, out, _ = run_cli(capsys, monkeypatch, "data", "show", "b4-100-pd1.0")
    assert code == 0
    assert "peak eta_0 = 0.7733 at J = 0.6673" in out and "169.68" not in out
    assert "K_T(0) = 0.5169" in out


def test_data_list_and_show_cover_the_variants_and_the_ka_polynomial(capsys, monkeypatch):
    code, out, _ = run_cli(capsys, monkeypatch, "data", "list")
    assert code == 0
    rows = {line.split()[0]: line for line in out.splitlines()[1:]}
    assert set(rows) == set(jp.data.names(include_variants=True))
    assert "(B_T[29] corrected)" in rows["b4-100-pd1.0:corrected"] and "19A" in rows["ka4-70-19a-pd1.4"]
    code, out, _ = run_cli(capsys, monkeypatch, "data", "show", "b4-100-pd1.0:corrected")
    # docs/provenance.md: zeroing B_T[29] gives J0 = 1.046.
    assert code == 0 and "zero thrust: J = 1.0463" in out and "known defect" not in out
    code, out, _ = run_cli(capsys, monkeypatch, "data", "show", "ka4-70-19a-pd1.4")
    # docs/provenance.md's Ka 4-70 / 19A table at P/D 1.4: K_T(0) = 0.866, 10 K_Q(0) = 0.933, eta_max = 0.60.
    assert code == 0 and "K_T(0) = 0.8657, 10 K_Q(0) = 0.9330" in out and "peak eta_0 = 0.5996" in out
    code, out, _ = run_cli(capsys, monkeypatch, "data", "check", "b4-100-pd1.0:corrected")
    assert code == 0 and "no findings" in out


def test_data_show_table_says_what_the_table_does_not_reach(tmp_path, capsys, monkeypatch):
    path = tmp_path / "short.csv"
    path.write_text("# pitch_ratio: 1.0\nJ,K_T,K_Q\n0,0.4,0.06\n0.2,0.33,0.055\n0.4,0.26,0.048\n")
    code, out, _ = run_cli(capsys, monkeypatch, "data", "show", str(path))
    assert code == 0
    assert "zero thrust: not reached in the table" in out and "peak eta_0: not reached in the table" in out
    assert "K_T(0) = 0.4000, 10 K_Q(0) = 0.6000" in out


def test_data_show_refuses_bad_input_in_one_line(tmp_path, capsys, monkeypatch):
    path = tmp_path / "bad.csv"
    path.write_text("# pitch_ratio: -2\nJ,K_T,K_Q\n0,0.4,0.06\n")
    code, out, err = run_cli(capsys, monkeypatch, "data", "show", str(path))
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and f"{path}, line 1: metadata 'pitch_ratio' must lie in 0.1..3" in err


def test_data_kinds_answer_what_the_commands_ask():
    """Each data kind answers for itself (`DataSet`): its source kind, its facts, the samples a fit takes, its
    description; a model-only analysis refuses data with a TypeError that points to the kind's own answer."""
    table = jp.data.OpenWaterTable(np.array([0.0, 0.5, 1.0]), np.array([0.4, 0.2, -0.05]), np.array([0.05, 0.04, 0.02]))
    poly = jp.BSeriesPolynomial(1.0, 0.7, 4)
    assert [d.as_source().kind for d in (table, table.samples(), poly)] == ["open_water", "samples", "polynomial"]
    # The table's zero thrust by linear interpolation between its rows: 0.5 + 0.5 * 0.2 / 0.25 = 0.9.
    assert table.facts().j_zero_thrust == pytest.approx(0.9, abs=1e-12)
    assert table.fit_samples(7).beta.size == 3 and poly.fit_samples(7).beta.size == 7
    assert poly.facts().j_zero_thrust == pytest.approx(poly.zero_thrust_advance_ratio, abs=1e-12)
    assert table.describe()[0].startswith("open-water table, 3 rows") and table.curves() is None
    with pytest.raises(TypeError, match=r"\.facts\(\)"):
        jp.open_water_facts(poly)  # pyright: ignore[reportArgumentType]
