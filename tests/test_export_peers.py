"""Beta tables as peers write and read them (issue 24, item 1): FrYDoM/acme's four-quadrant propeller reads the JSON
export unchanged, and a peer-written table (both -180 and +180 deg listed) imports with linear interpolation."""

import json
import math

import numpy as np
import pytest
import scipy.interpolate

import jaxprop as jp
from jaxprop import export as ex

RNG = np.random.default_rng(24)


class AcmeFPP4Q:
    """FrYDoM/acme's `FPP4Q` (four-quadrant fixed-pitch propeller), re-implemented from its logic: it parses the
    JSON keys `beta_deg`, `ct`, `cq` as they are (degrees to radians, nothing reordered), looks the coefficients up
    linearly in a 1-D table that needs ascending angles and refuses an angle outside the first-last range, at the
    advance angle `gamma = atan2(u_PA, 0.7 pi n D)` (in [-pi, pi]); T = 0.5 rho V_B^2 A_d C_T,
    Q = 0.5 rho V_B^2 A_d D C_Q, P = 2 pi n Q (right-handed, no corrections, no thrust deduction)."""

    def __init__(self, text: str, diameter: float):
        doc = json.loads(text)
        self.beta = np.deg2rad(np.asarray(doc["beta_deg"], dtype=float))
        self.ct = np.asarray(doc["ct"], dtype=float)
        self.cq = np.asarray(doc["cq"], dtype=float)
        if not self.beta.size == self.ct.size == self.cq.size:
            raise ValueError("beta_deg, ct and cq must have one length")
        if np.any(np.diff(self.beta) <= 0):
            raise ValueError("the lookup table's x must be strictly ascending")
        self.diameter = diameter

    def lookup(self, gamma: float) -> tuple[float, float]:
        x = self.beta
        if not x[0] <= gamma <= x[-1]:
            raise ValueError(f"gamma = {gamma!r} rad is outside the table [{x[0]!r}, {x[-1]!r}]")
        i = min(int(np.searchsorted(x, gamma, side="right")) - 1, x.size - 2)
        w = (gamma - x[i]) / (x[i + 1] - x[i])
        return (1 - w) * self.ct[i] + w * self.ct[i + 1], (1 - w) * self.cq[i] + w * self.cq[i + 1]

    def compute(self, rho: float, u_pa: float, n: float) -> tuple[float, float, float, float]:
        """`(C_T, thrust N, torque N m, power W)` at advance speed `u_pa` (m/s) and shaft speed `n` (rev/s)."""
        vp = 0.7 * math.pi * n * self.diameter
        gamma = math.atan2(u_pa, vp)
        vb2 = u_pa * u_pa + vp * vp
        ad = math.pi * self.diameter**2 / 4
        ct, cq = self.lookup(gamma)
        torque = 0.5 * rho * vb2 * ad * self.diameter * cq
        return ct, 0.5 * rho * vb2 * ad * ct, torque, 2 * math.pi * n * torque


def operating_points(count=400):
    """Shaft speeds (rev/s) and advance speeds (m/s) in all four quadrants, the crash-back line beta = +-180 deg
    included (v_a = 0, n < 0)."""
    n = RNG.uniform(-30.0, 30.0, count)
    v_a = RNG.uniform(-3.0, 3.0, count)
    v_a[:20] = 0.0
    n[:10] = -np.abs(n[:10])
    return n, v_a


@pytest.fixture(scope="module")
def fit_model():
    return jp.resolve("fits/results/b4-70-pd1.4.json").model("export")


def test_acme_reads_the_json_export(fit_model, tmp_path):
    """The 1-deg JSON export, read by acme's logic: ascending -180..+180 deg with both endpoints, every operating
    point inside its domain, and C_T within 1e-3 of the model (the issue's bar; below the stated linear error)."""
    path = ex.export(fit_model, "beta-table", tmp_path / "t.json", step_deg=1.0)
    doc = json.loads(path.read_text())
    assert doc["beta_deg"][0] == -180.0 and doc["beta_deg"][-1] == 180.0 and len(doc["beta_deg"]) == 361
    assert doc["ct"][0] == doc["ct"][-1] and doc["cq"][0] == doc["cq"][-1]  # one angle, one row of values
    diameter, rho = 0.076, 1025.0
    acme = AcmeFPP4Q(path.read_text(), diameter)
    prop = jp.Propeller(fit_model, diameter, rho)
    n, v_a = operating_points()
    got = np.array([acme.compute(rho, float(v), float(s)) for s, v in zip(n, v_a, strict=True)])
    ct_model = np.asarray(fit_model.coefficients(np.arctan2(v_a, 0.7 * np.pi * n * diameter))[0])
    thrust, torque = np.asarray(prop.thrust(n, v_a)), np.asarray(prop.torque(n, v_a))
    scale = 0.5 * rho * ((0.7 * np.pi * n * diameter) ** 2 + v_a**2) * np.pi * diameter**2 / 4
    stated = doc["interpolation_error"]["linear"]
    assert np.max(np.abs(got[:, 0] - ct_model)) <= min(1e-3, 1.01 * stated["ct"])
    assert np.max(np.abs(got[:, 1] - thrust) / scale) <= min(1e-3, 1.01 * stated["ct"])
    assert np.max(np.abs(got[:, 2] - torque) / (scale * diameter)) <= 1.01 * stated["cq"]
    # Power 2 pi n Q: the sign of the model's (no 40x outlier), to the torque's tolerance.
    power = 2 * np.pi * n * torque
    power_scale = 2 * np.pi * np.abs(n) * scale * diameter
    assert np.max(np.abs(got[:, 3] - power) / power_scale) <= 1.01 * stated["cq"]


def test_acme_refuses_a_table_from_0_to_360(fit_model, tmp_path):
    """Why the JSON layout matters: the CSV layout (0..359 deg) read by acme's logic refuses every negative
    advance angle (v_a < 0), and a descending table is refused outright."""
    ex.export(fit_model, "beta-table", tmp_path / "t.csv", step_deg=10.0)
    table = jp.data.read_beta_table(tmp_path / "t.csv")
    assert table.beta is not None and table.c_t is not None and table.c_q is not None
    beta_deg = np.rad2deg(table.beta)
    text = json.dumps({"beta_deg": list(beta_deg), "ct": list(table.c_t), "cq": list(table.c_q)})
    with pytest.raises(ValueError, match="outside the table"):
        AcmeFPP4Q(text, 0.076).compute(1025.0, -1.0, 10.0)
    reversed_text = json.dumps({"beta_deg": list(beta_deg[::-1]), "ct": list(table.c_t), "cq": list(table.c_q)})
    with pytest.raises(ValueError, match="ascending"):
        AcmeFPP4Q(reversed_text, 0.076)


def peer_rows(model):
    """A peer's table: 10 rows from -180 to +180 deg every 40 deg, both endpoints listed with the same values."""
    beta_deg = -180.0 + 40.0 * np.arange(10)
    c_t, c_q = (np.array(c) for c in model.coefficients(np.deg2rad(beta_deg)))
    c_t[-1], c_q[-1] = c_t[0], c_q[0]
    return beta_deg, c_t, c_q


@pytest.mark.parametrize("suffix", ["csv", "json"])
def test_peer_table_imports_linearly(models, suffix, tmp_path):
    beta_deg, c_t, c_q = peer_rows(models["O"])
    path = tmp_path / f"peer.{suffix}"
    if suffix == "csv":
        rows = "".join(f"{float(b)!r},{float(t)!r},{float(q)!r}\n" for b, t, q in zip(beta_deg, c_t, c_q, strict=True))
        path.write_text("beta_deg,C_T,C_Q\n" + rows)
    else:
        path.write_text(json.dumps({"beta_deg": list(beta_deg), "ct": list(c_t), "cq": list(c_q)}))
    table = jp.data.read_beta_table(path)
    report = table.report
    assert report is not None
    assert (report.interpolation, report.interpolation_from, report.points) == ("linear", "default", 9)
    assert report.spacing_deg == pytest.approx((40.0, 40.0), rel=0, abs=1e-9)
    assert report.repeated_deg == ((-180.0, 180.0),)
    # Linear interpolation: numpy.interp of the peer's rows, over the whole circle (to 1e-12).
    x_deg = RNG.uniform(-180.0, 180.0, 3000)
    for got, values in zip(table.model.coefficients(np.deg2rad(x_deg)), (c_t, c_q), strict=True):
        assert np.max(np.abs(np.asarray(got) - np.interp(x_deg, beta_deg, values))) <= 1e-12
    # The report's cubic-linear difference: SciPy's periodic spline minus numpy.interp on the same 16 points per
    # interval (to 1e-12); large at 40 deg spacing (more than 10 % of max |C_T|).
    fine = (beta_deg[:-1, None] + 40.0 * np.arange(16)[None, :] / 16).ravel()
    spline = scipy.interpolate.CubicSpline(np.deg2rad(beta_deg), c_t, bc_type="periodic")
    diff = np.abs(spline(np.deg2rad(fine)) - np.interp(fine, beta_deg, c_t))
    assert report.difference_ct == pytest.approx(np.max(diff), rel=0, abs=1e-12)
    assert report.difference_ct_relative == pytest.approx(np.max(diff) / np.max(np.abs(c_t)), rel=1e-12)
    assert report.difference_ct_relative is not None and report.difference_ct_relative > 0.1
    assert report.difference_at_deg == pytest.approx(fine[np.argmax(diff)] % 360.0, abs=1e-9)
    assert "every 40 deg" in report.summary() and "linear interpolation (default)" in report.summary()


def test_interpolation_from_the_file_or_the_argument(models, tmp_path):
    beta_deg, c_t, c_q = peer_rows(models["O"])
    rows = "".join(f"{float(b)!r},{float(t)!r},{float(q)!r}\n" for b, t, q in zip(beta_deg, c_t, c_q, strict=True))
    path = tmp_path / "cubic.csv"
    path.write_text("# interpolation: cubic\nbeta_deg,C_T,C_Q\n" + rows)
    table = jp.data.read_beta_table(path)
    assert table.report is not None
    assert (table.report.interpolation, table.report.interpolation_from) == ("cubic", "file")
    x = RNG.uniform(-np.pi, np.pi, 2000)
    spline = scipy.interpolate.CubicSpline(np.deg2rad(beta_deg), c_q, bc_type="periodic")
    assert np.max(np.abs(np.asarray(table.model.coefficients(x)[1]) - spline(x))) <= 1e-12
    table = jp.data.read_beta_table(path, interpolation="linear")
    assert table.report is not None
    assert (table.report.interpolation, table.report.interpolation_from) == ("linear", "argument")
    (tmp_path / "bad.csv").write_text("# interpolation: spline\nbeta_deg,C_T,C_Q\n" + rows)
    with pytest.raises(ValueError, match=r"bad\.csv: metadata 'interpolation' must be one of cubic, linear"):
        jp.data.read_beta_table(tmp_path / "bad.csv")


def test_disagreeing_endpoints_are_refused_with_both_values(models, tmp_path):
    beta_deg, c_t, c_q = peer_rows(models["O"])
    c_t[-1] = c_t[0] + 0.01
    path = tmp_path / "peer.json"
    path.write_text(json.dumps({"beta_deg": list(beta_deg), "ct": list(c_t), "cq": list(c_q)}))
    with pytest.raises(ValueError, match=r"180 deg appears twice .* as -180 and 180 deg") as info:
        jp.data.read_beta_table(path)
    assert repr(float(c_t[0])) in str(info.value) and repr(float(c_t[-1])) in str(info.value)


def _peer_csv(path, beta_deg, c_t, c_q, head=""):
    rows = "".join(f"{float(b)!r},{float(t)!r},{float(q)!r}\n" for b, t, q in zip(beta_deg, c_t, c_q, strict=True))
    path.write_text(head + "beta_deg,C_T,C_Q\n" + rows)
    return path


def test_a_peer_csv_from_minus_180_to_180_is_one_rule_everywhere(models, tmp_path):
    """The issue: a CSV with matching -180/+180 (or 0/360) rows was refused as a SOURCE ('angle 180 deg appears
    twice') although read_beta_table accepted it. One rule now: the samples reader, the SOURCE grammar and the
    beta-table reader drop the agreeing repeat alike; without the format tag the file is samples (data), with it a
    beta table (a model)."""
    beta_deg, c_t, c_q = peer_rows(models["O"])
    path = _peer_csv(tmp_path / "peer.csv", beta_deg, c_t, c_q)
    samples = jp.data.read_samples_csv(path)
    source = jp.resolve(str(path))
    assert source.kind == "samples" and jp.data.resolve(str(path)).kind == "samples"
    assert samples.c_t is not None
    assert np.array_equal(source.obj.beta, samples.beta) and np.array_equal(source.obj.c_t, samples.c_t)
    assert np.array_equal(samples.beta, np.deg2rad(beta_deg[:-1]))  # the +180 deg row dropped, the file's order kept
    assert samples.c_q is not None and np.array_equal(samples.c_q, c_q[:-1])
    report = jp.data.read_beta_table(path).report
    assert report is not None and report.points == samples.beta.size
    # 0 and 360 deg likewise.
    zero = _peer_csv(tmp_path / "zero.csv", [0.0, 120.0, 240.0, 360.0], [1.0, 2.0, 3.0, 1.0], [0.1, 0.2, 0.3, 0.1])
    assert np.array_equal(jp.data.read_samples_csv(zero).beta, np.deg2rad([0.0, 120.0, 240.0]))
    # Data are not evaluable: the message says how to make the file a beta table, and the tag does.
    with pytest.raises(ValueError, match="# format: jaxprop-beta-table-1"):
        source.model("check")
    tagged = _peer_csv(tmp_path / "tagged.csv", beta_deg, c_t, c_q, f"# format: {jp.data.BETA_TABLE_FORMAT}\n")
    model = jp.resolve(str(tagged)).model()
    assert isinstance(model, jp.models.TabulatedModel)
    for got, values in zip(model.coefficients(np.deg2rad(beta_deg)), (c_t, c_q), strict=True):
        assert np.max(np.abs(np.asarray(got) - values)) <= 1e-12


@pytest.mark.parametrize("suffix", ["csv", "json"])
def test_disagreeing_end_rows_are_refused_by_every_reader(models, suffix, tmp_path):
    beta_deg, c_t, c_q = peer_rows(models["O"])
    c_q[-1] = c_q[0] + 0.01
    if suffix == "csv":
        path = _peer_csv(tmp_path / "peer.csv", beta_deg, c_t, c_q)
        readers = [jp.data.read_samples_csv, lambda p: jp.resolve(str(p)), jp.data.read_beta_table]
    else:
        path = tmp_path / "peer.json"
        doc = {"format": jp.data.BETA_TABLE_FORMAT, "beta_deg": list(beta_deg), "ct": list(c_t), "cq": list(c_q)}
        path.write_text(json.dumps(doc))
        readers = [lambda p: jp.resolve(str(p)), jp.data.read_beta_table]
    for reader in readers:
        with pytest.raises(jp.data.DataFileError, match=r"180 deg appears twice .* as -180 and 180 deg") as info:
            reader(path)
        assert repr(float(c_q[0])) in str(info.value) and repr(float(c_q[-1])) in str(info.value)
        if suffix == "csv" and reader is jp.data.read_samples_csv:
            assert f"line {beta_deg.size + 1}, column 'beta_deg'" in str(info.value)
            assert f"(lines 2 and {beta_deg.size + 1})" in str(info.value)
