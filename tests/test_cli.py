"""The `jaxprop` command: output, exit status, and clear errors for bad input."""

from pathlib import Path

import numpy as np
import pytest

import jaxprop as jp
from jaxprop.cli import main


def test_report_prints_paper_numbers(capsys):
    assert main(["report"]) == 0
    out = capsys.readouterr().out
    # The open-water row J = 0.70 of the paper's L-model (docs/derivations.md, "Check numbers": peak eta_0 0.561 at J =
    # 0.70).
    row = next(line for line in out.splitlines() if line.strip().startswith("0.70"))
    _, k_t, kq10, eta = (float(x) for x in row.split())
    assert eta == pytest.approx(0.561, abs=5e-4)
    ref = jp.open_water(jp.LModel.paper(), 0.7)
    assert k_t == pytest.approx(float(ref[0]), abs=5e-5) and kq10 == pytest.approx(10 * float(ref[1]), abs=5e-5)
    # All four quadrants appear, with the right names.
    for name in ("ahead", "crash back", "back", "crash ahead"):
        assert name in out


def test_report_left_handed_signs(capsys):
    # Left-handed: ahead is n < 0; thrust T > 0 there and the shaft power 2 pi n Q > 0.
    assert main(["report", "--handedness", "left"]) == 0
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.strip().startswith("-20.0")]
    ahead = next(r for r in rows if r[1] == "0.00")
    assert float(ahead[-3]) > 0 and float(ahead[-1]) > 0 and float(ahead[-2]) < 0


def test_data_list(capsys):
    assert main(["data", "list"]) == 0
    out = capsys.readouterr().out
    assert all(name in out for name in jp.data.names())


def test_data_show_numbers(capsys):
    assert main(["data", "show", "b4-70-pd1.0"]) == 0
    out = capsys.readouterr().out
    # docs/provenance.md, cross-check table: K_T(0) 0.4499, 10 K_Q(0) 0.6607, zero thrust at 25.11 deg, zero torque at
    # 26.62 deg.
    assert "K_T(0) = 0.4499, 10 K_Q(0) = 0.6607" in out
    assert "beta = 25.11 deg" in out and "beta = 26.62 deg" in out


def test_data_check_exit_status(capsys):
    assert main(["data", "check", "b4-70-pd1.0"]) == 0
    assert main(["data", "check", "b4-100-pd1.0"]) == 1
    captured = capsys.readouterr()
    assert "B_T[29]" in captured.out
    assert "known defect" in captured.err  # the load warning goes to stderr


def test_data_check_published_file(capsys):
    path = str(jp.data.example_path("fourier_b4-70-pd1.0_published.csv"))
    assert main(["data", "check", path, "--scaling", "published"]) == 0
    # Read as plain, the same file has C_Q < 0 in ahead running: the torque-sign check catches the missing scaling.
    assert main(["data", "check", path]) == 1
    assert "torque_sign" in capsys.readouterr().out


def test_errors_are_one_line(capsys, tmp_path):
    assert main(["data", "show", "b4-70-pd1.7"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("jaxprop data: error: unknown source") and "Traceback" not in err
    bad = tmp_path / "bad.csv"
    bad.write_text("k,A_T,B_T,A_Q,B_Q\n0,1,0,oops,0\n")
    assert main(["data", "show", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}, line 2, column 'A_Q': not a number" in err


def test_cli_matches_library(capsys):
    # Every number printed comes from a library call: thrust at (20 rev/s, 1 m/s) of the report's propeller.
    main(["report", "--diameter", "0.2"])
    row = next(line.split() for line in capsys.readouterr().out.splitlines() if line.split()[:2] == ["20.0", "1.00"])
    t = float(jp.Propeller(jp.LModel.paper(), 0.2).thrust(20.0, 1.0))
    assert float(row[4]) == pytest.approx(t, abs=5e-4)
    assert np.isfinite(t)


def test_version(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"jaxprop {jp.__version__}"


def test_harmonic_result_file_everywhere(tmp_path, capsys):
    # A fitted harmonic model from the atlas goes through check and grid like any model: passive by construction
    # (check says yes), exit 1 because, like every unsmoothed model, it is not C^2 at the origin; the grid's thrust
    # equals the library's Propeller at the same points (1e-12 relative).
    path = str(Path(__file__).resolve().parents[1] / "fits" / "results" / "harmonic-4" / "b4-70-pd1.4.json")
    assert main(["check", path, "--points", "11"]) == 1
    out = capsys.readouterr().out
    assert "passive (c_D >= 0)" in out and "C^2 at the origin" in out
    assert next(line for line in out.splitlines() if "passive (c_D >= 0)" in line).split()[4] == "yes"
    grid = tmp_path / "g.npz"
    assert main(["grid", path, "--n", "-10", "10", "5", "--va", "-1", "1", "3", "--out", str(grid)]) == 0
    with np.load(grid) as f:
        n, v, thrust = f["n"], f["v_a"], f["thrust"]
    prop = jp.Propeller(jp.load_fit(path), 0.1)
    assert np.allclose(thrust, np.asarray(prop.thrust(n, v)), rtol=1e-12, atol=0)
