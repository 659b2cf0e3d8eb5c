"""jaxprop.data.read_polynomial: user regression polynomials against the bundled B-series and Ka polynomials, a
direct NumPy sum of the file's terms, CSV/JSON round trips, refusals, and a fit."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import jaxprop as jp
from jaxprop.data import (
    BSeriesPolynomial,
    KaNozzlePolynomial,
    OpenWaterRangeError,
    RegressionPolynomial,
    read_polynomial,
    write_polynomial,
)

DATA = Path(__file__).resolve().parents[1] / "data" / "openwater"
BSERIES = DATA / "wageningen-b-1975.json"
KA = DATA / "ka4-70-19a-1970.json"
# (Z, A_E/A_0, P/D): corners and the middle of the B-series range.
DESIGNS = [(4, 0.70, 1.0), (3, 0.50, 0.8), (5, 1.00, 1.4), (7, 0.30, 0.5), (2, 1.05, 1.2)]


def _numpy_sum(rows, J, pd, ae, z):
    """The oracle: K = sum C J^s (P/D)^t (A_E/A_0)^u Z^v summed directly in NumPy."""
    return sum(c * J**s * pd**t * ae**u * z**v for c, s, t, u, v in rows)


def _write_csv(path, doc, quantities=("K_T", "K_Q"), header="quantity,C,s,t,u,v", extra=()):
    lines = ["# pitch_ratio: 0.5 1.4", "# area_ratio: 0.3 1.05", "# blades: 2 7", *extra, header]
    for q in quantities:
        lines += [f"{q},{c!r},{s},{t},{u},{v}" for c, s, t, u, v in doc[q]]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def bseries_doc():
    return json.loads(BSERIES.read_text())


@pytest.mark.parametrize(("z", "ae", "pd"), DESIGNS)
def test_bundled_bseries_file_equals_bseries_polynomial(bseries_doc, z, ae, pd):
    poly = read_polynomial(BSERIES, pitch_ratio=pd, area_ratio=ae, blades=z)
    ref = BSeriesPolynomial(pd, ae, z)
    J = np.linspace(0.0, ref.j_max, 101)
    k_t, k_q, eta = (np.asarray(x) for x in poly.open_water(J))
    r_t, r_q, r_eta = (np.asarray(x) for x in ref.open_water(J))
    np.testing.assert_allclose(k_t, r_t, rtol=0, atol=1e-14)
    np.testing.assert_allclose(k_q, r_q, rtol=0, atol=1e-14)
    np.testing.assert_allclose(eta[1:-1], r_eta[1:-1], rtol=1e-13)
    assert abs(poly.j_max - ref.j_max) <= 1e-14
    # Against the terms summed directly (an oracle independent of both classes), to rounding.
    np.testing.assert_allclose(k_t, _numpy_sum(bseries_doc["K_T"], J, pd, ae, z), rtol=0, atol=1e-13)
    np.testing.assert_allclose(k_q, _numpy_sum(bseries_doc["K_Q"], J, pd, ae, z), rtol=0, atol=1e-13)


def test_bseries_facts_and_samples_equal(bseries_doc):
    poly = read_polynomial(BSERIES, 1.0, 0.7, 4)
    ref = BSeriesPolynomial(1.0, 0.7, 4)
    mine, theirs = poly.facts().to_json(), ref.facts().to_json()
    for key, value in theirs.items():
        assert mine[key] == pytest.approx(value, rel=1e-12, abs=1e-14), key
    for a, b in zip(poly.samples(40), ref.samples(40), strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-14)
    assert poly.pitch_ratio == 1.0 and poly.area_ratio == 0.7 and poly.blades == 4
    assert poly.metadata["name"] == "wageningen-b-1975"
    assert len(poly.terms) == len(bseries_doc["K_T"]) + len(bseries_doc["K_Q"]) == 39 + 47


@pytest.mark.parametrize("pd", [0.6, 1.0, 1.4])
def test_bundled_ka_file_equals_ka_polynomial(pd):
    doc = json.loads(KA.read_text())
    poly = read_polynomial(KA, pitch_ratio=pd)
    ref = KaNozzlePolynomial(pd)
    J = np.linspace(0.0, ref.j_max, 81)
    for mine, theirs in zip(poly.open_water(J)[:2], ref.open_water(J)[:2], strict=True):
        np.testing.assert_allclose(np.asarray(mine), np.asarray(theirs), rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.asarray(poly.nozzle_thrust(J)), np.asarray(ref.nozzle_thrust(J)), rtol=0, atol=1e-14)
    # Ka rows are [coef, x, y] = coef (P/D)^x J^y.
    oracle = sum(c * pd**x * J**y for c, x, y in doc["K_Tn"])
    np.testing.assert_allclose(np.asarray(poly.nozzle_thrust(J)), oracle, rtol=0, atol=1e-13)
    assert poly.has_nozzle_thrust and abs(poly.j_max - ref.j_max) <= 1e-14


def test_csv_written_from_the_terms_equals_bseries(tmp_path, bseries_doc):
    path = _write_csv(tmp_path / "b.csv", bseries_doc)
    for z, ae, pd in DESIGNS[:3]:
        poly = read_polynomial(path, pd, ae, z)
        ref = BSeriesPolynomial(pd, ae, z)
        J = np.linspace(0.0, ref.j_max, 61)
        for mine, theirs in zip(poly.open_water(J)[:2], ref.open_water(J)[:2], strict=True):
            np.testing.assert_allclose(np.asarray(mine), np.asarray(theirs), rtol=0, atol=1e-14)
        assert dict((n, (lo, hi)) for n, lo, hi in poly.validity) == {
            "pitch_ratio": (0.5, 1.4),
            "area_ratio": (0.3, 1.05),
            "blades": (2.0, 7.0),
        }


@pytest.mark.parametrize("suffix", [".csv", ".json"])
@pytest.mark.parametrize("source", [BSERIES, KA])
def test_write_read_round_trip(tmp_path, suffix, source):
    def read(where):  # the B-series needs its design, the Ka series the pitch ratio only
        return read_polynomial(where, 1.2, 0.55, 5) if source == BSERIES else read_polynomial(where, 1.2)

    poly = read(source)
    path = write_polynomial(poly, tmp_path / f"p{suffix}")
    back = read(path)
    # Coefficients are written with round-trip digits: the terms and the polynomials come back bit for bit.
    assert back.terms == poly.terms
    assert back.kt_poly == poly.kt_poly and back.kq_poly == poly.kq_poly and back.ktn_poly == poly.ktn_poly
    assert back.validity == poly.validity
    assert back.metadata["name"] == poly.metadata["name"]


def test_simple_polynomial_against_closed_form(tmp_path):
    # K_T = 0.4 (1 - J) P/D, K_Q = 0.05 - 0.02 J^2: zero thrust at J = 1, eta_0 = J K_T / (2 pi K_Q).
    path = tmp_path / "simple.csv"
    path.write_text("quantity,C,s,t,u,v\nK_T,0.4,0,1,0,0\nK_T,-0.4,1,1,0,0\nK_Q,0.05,0,0,0,0\nK_Q,-0.02,2,0,0,0\n")
    poly = read_polynomial(path, pitch_ratio=1.0)
    assert poly.j_max == pytest.approx(1.0, abs=1e-12)
    J = np.linspace(0.05, 0.95, 19)
    k_t, k_q, eta = (np.asarray(x) for x in poly.open_water(J))
    np.testing.assert_allclose(k_t, 0.4 * (1 - J), rtol=1e-14)
    np.testing.assert_allclose(k_q, 0.05 - 0.02 * J**2, rtol=1e-14)
    np.testing.assert_allclose(eta, J * 0.4 * (1 - J) / (2 * np.pi * (0.05 - 0.02 * J**2)), rtol=1e-13)
    facts = poly.facts()
    assert facts.j_zero_thrust == pytest.approx(1.0, abs=1e-12)
    assert facts.j_zero_torque == pytest.approx(math.sqrt(2.5), abs=1e-9)  # 0.05 = 0.02 J^2
    assert poly.area_ratio is None and poly.blades is None
    with pytest.raises(OpenWaterRangeError, match=r"J must lie in \[0, 1.0000\]"):
        poly.open_water(np.array([1.1]))


# ---------------------------------------------------------------------------------------------------------------
# Refusals
# ---------------------------------------------------------------------------------------------------------------


def _csv(tmp_path, body, name="p.csv"):
    path = tmp_path / name
    path.write_text("quantity,C,s,t,u,v\nK_T,0.4,0,0,0,0\nK_T,-0.4,1,0,0,0\nK_Q,0.05,0,0,0,0\n" + body)
    return path


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("K_Q,0.01,1.5,0,0,0", r"line 5: exponent s must be a whole number 0..10, got 1.5"),
        ("K_Q,0.01,-1,0,0,0", r"line 5: exponent s must be a whole number 0..10, got -1"),
        ("K_Q,0.01,11,0,0,0", r"line 5: exponent s must be a whole number 0..10, got 11"),
        ("K_Q,0.01,1,0,0,12", r"line 5: exponent v must be a whole number 0..10, got 12"),
        ("K_Q,nan,1,0,0,0", r"line 5, column 'C': value must be finite"),
        ("K_Q,0.01,inf,0,0,0", r"line 5, column 's': value must be finite"),
        ("K_Qn,0.01,1,0,0,0", r"line 5, column 'quantity': unknown quantity 'K_Qn'"),
        ("K_Q,0.01,0,0,0,0", r"line 5: K_Q has the term J\^0 .* twice \(first at .*line 4\)"),
    ],
)
def test_csv_refusals_name_the_line(tmp_path, row, message):
    path = _csv(tmp_path, row + "\n")
    with pytest.raises(ValueError, match=message) as info:
        read_polynomial(path, pitch_ratio=1.0)
    assert str(path) in str(info.value)


def test_json_refusals_name_the_row(tmp_path, bseries_doc):
    def write(doc):
        path = tmp_path / "p.json"
        path.write_text(json.dumps(doc))
        return path

    bad = json.loads(json.dumps(bseries_doc))
    bad["K_T"][3][2] = 2.5
    with pytest.raises(ValueError, match=r"p.json: K_T\[3\]: exponent t must be a whole number 0..10, got 2.5"):
        read_polynomial(write(bad), 1.0, 0.7, 4)
    bad = json.loads(json.dumps(bseries_doc))
    bad["K_Q"][5][0] = None
    with pytest.raises(ValueError, match=r"K_Q\[5\]: coefficient C must be a finite number, got None"):
        read_polynomial(write(bad), 1.0, 0.7, 4)
    bad = json.loads(json.dumps(bseries_doc))
    bad["K_q"] = bad.pop("K_Q")
    with pytest.raises(ValueError, match=r"unknown quantity 'K_q' \(expected one of K_T, K_Q, K_Tn\)"):
        read_polynomial(write(bad), 1.0, 0.7, 4)
    bad = json.loads(json.dumps(bseries_doc))
    bad["K_T"][0] = [0.1, 0, 0, 0]
    with pytest.raises(ValueError, match=r"K_T\[0\]: a row must be \[C, s, t, u, v\]"):
        read_polynomial(write(bad), 1.0, 0.7, 4)
    path = tmp_path / "nan.json"
    path.write_text(BSERIES.read_text().replace("0.00880496", "NaN", 1))
    with pytest.raises(ValueError, match=r"nan.json: not strict JSON \(NaN is not a JSON number"):
        read_polynomial(path, 1.0, 0.7, 4)
    bad = json.loads(json.dumps(bseries_doc))
    bad["form"] = "K = sum C J^a"
    with pytest.raises(ValueError, match=r"unknown 'form'"):
        read_polynomial(write(bad), 1.0, 0.7, 4)


def test_out_of_range_design_like_bseries(tmp_path, bseries_doc):
    csv = _write_csv(tmp_path / "b.csv", bseries_doc)
    for path in (BSERIES, csv):
        with pytest.raises(OpenWaterRangeError) as mine:
            read_polynomial(path, pitch_ratio=1.6, area_ratio=0.7, blades=4)
        with pytest.raises(OpenWaterRangeError) as ref:
            BSeriesPolynomial(1.6, 0.7, 4)
        # The same message, with the file in place of the class name.
        assert str(mine.value) == str(ref.value).replace("BSeriesPolynomial", str(path))
        assert "pitch_ratio = 1.6 is outside the regression's range [0.5, 1.4]" in str(mine.value)
        with pytest.raises(OpenWaterRangeError, match=r"blades = 8.0 is outside the regression's range \[2.*7"):
            read_polynomial(path, 1.0, 0.7, 8)
    # extrapolate=True evaluates anyway, as BSeriesPolynomial does.
    poly = read_polynomial(BSERIES, 1.5, 0.7, 4, extrapolate=True)
    ref = BSeriesPolynomial(1.5, 0.7, 4, extrapolate=True)
    assert poly.kt_poly == ref.kt_poly and poly.kq_poly == ref.kq_poly


def test_missing_design_arguments_are_named(tmp_path):
    with pytest.raises(ValueError, match=r"blades is required \(.*K_T\[7\] uses Z\); pass blades=\.\.\.") as info:
        read_polynomial(BSERIES, pitch_ratio=1.0, area_ratio=0.7)
    assert str(BSERIES) in str(info.value)
    with pytest.raises(ValueError, match=r"area_ratio is required \(.*K_T\[4\] uses A_E/A_0\)"):
        read_polynomial(BSERIES, pitch_ratio=1.0, blades=4)
    with pytest.raises(ValueError, match=r"pitch_ratio is required"):
        read_polynomial(KA, pitch_ratio=None)  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match=r"blades must be a whole number >= 1, got 4.5"):
        read_polynomial(BSERIES, 1.0, 0.7, 4.5)  # pyright: ignore[reportArgumentType]
    with pytest.raises(ValueError, match=r"area_ratio must be a finite number, got nan"):
        read_polynomial(BSERIES, 1.0, float("nan"), 4)


def test_other_refusals(tmp_path):
    bad_range = tmp_path / "r.csv"
    bad_range.write_text(
        "# pitch_ratio: 1.0\nquantity,C,s,t,u,v\nK_T,0.4,0,0,0,0\nK_T,-0.4,1,0,0,0\nK_Q,0.05,0,0,0,0\n"
    )
    with pytest.raises(ValueError, match=r"r.csv, line 1: metadata 'pitch_ratio' .* validity range: two numbers"):
        read_polynomial(bad_range, 1.0)
    no_torque = tmp_path / "q.csv"
    no_torque.write_text("quantity,C,s,t,u,v\nK_T,0.4,0,0,0,0\nK_T,-0.4,1,0,0,0\n")
    with pytest.raises(ValueError, match=r"no K_Q terms"):
        read_polynomial(no_torque, 1.0)
    negative = _csv(tmp_path, "K_Q,-0.1,0,1,0,0\n", "n.csv")  # K_Q(0) = 0.05 - 0.1 P/D
    with pytest.raises(ValueError, match=r"K_Q\(J = 0\) = -0.05 must be > 0"):
        read_polynomial(negative, 1.0)
    rising = tmp_path / "up.csv"
    rising.write_text("quantity,C,s,t,u,v\nK_T,0.4,0,0,0,0\nK_T,0.1,1,0,0,0\nK_Q,0.05,0,0,0,0\n")
    with pytest.raises(ValueError, match=r"K_T has no zero in 0 < J <= 3"):
        read_polynomial(rising, 1.0)
    wrong_columns = tmp_path / "w.csv"
    wrong_columns.write_text("quantity,C,s,t,u\nK_T,0.4,0,0,0\n")
    with pytest.raises(ValueError, match=r"missing column"):
        read_polynomial(wrong_columns, 1.0)
    with pytest.raises(ValueError, match=r"must be a .json or .csv file"):
        read_polynomial(tmp_path / "p.txt", 1.0)
    with pytest.raises(ValueError, match=r"no such file"):
        read_polynomial(tmp_path / "absent.json", 1.0)


def test_constructor_validates_terms_too():
    with pytest.raises(ValueError, match=r"RegressionPolynomial: term 1: exponent s must be a whole number"):
        RegressionPolynomial([("K_T", 0.4, 0, 0, 0, 0), ("K_Q", 0.05, True, 0, 0, 0)], pitch_ratio=1.0)


# ---------------------------------------------------------------------------------------------------------------
# A fit
# ---------------------------------------------------------------------------------------------------------------


def test_fit_of_read_polynomial_equals_fit_of_bseries_source():
    mine = jp.fit(read_polynomial(BSERIES, pitch_ratio=1.0, area_ratio=0.7, blades=4))
    ref = jp.fit(jp.resolve("bseries-4-0.70-pd1.0"))
    assert mine.success and ref.success
    assert set(mine.params) == set(ref.params)
    for name, value in ref.params.items():
        assert mine.params[name] == pytest.approx(value, rel=0, abs=1e-8), name


def test_source_grammar_names_a_polynomial_file_at_a_design():
    # jaxprop.resolve: PATH.json:z<Z>-ae<AE>-pd<P/D> is the file's polynomial at that design: the same K_T, K_Q as
    # the bundled B-series source (exactly, 0.0), with the file's checksum; :openwater makes it a model; a design
    # that the terms need but the source omits is refused naming the argument.
    from jaxprop.fitting import resolve

    path = BSERIES
    mine = resolve(f"{path}:z4-ae0.70-pd1.0")
    theirs = resolve("bseries-4-0.70-pd1.0")
    assert mine.kind == "polynomial" and mine.checksum and mine.pitch_ratio == 1.0
    j = np.linspace(0.0, 0.9, 19)
    for a, b in zip(mine.obj.open_water(j)[:2], theirs.obj.open_water(j)[:2], strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    assert resolve(f"{path}:z4-ae0.70-pd1.0:openwater").kind == "model"
    with pytest.raises(ValueError, match="area_ratio is required"):
        resolve(f"{path}:z4-pd1.0")
