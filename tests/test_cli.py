"""CLI: JSON round trips and exit codes for bad input (one line on stderr, status 2)."""
import json
import subprocess
import sys

import numpy as np
import pytest

import b1ctrl
from b1ctrl.cli import main


def run(*args):
    return subprocess.run([sys.executable, "-m", "b1ctrl", *args], capture_output=True, text=True, timeout=120)


def test_trim_json(capsys):
    assert main(["trim", "--config", "C0", "--alpha", "5", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {"alpha_deg", "q_degps", "delta_sht_deg", "residual", "states"} <= set(d)
    tp = b1ctrl.aircraft("C0").trim(alpha_deg=5)
    assert d["delta_sht_deg"] == pytest.approx(tp.delta_sht_deg, rel=1e-12)
    assert d["states"]["alpha"] == pytest.approx(5.0)


def test_trim_by_delta(capsys):
    assert main(["trim", "--delta-sht", "-7", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["delta_sht_deg"] == pytest.approx(-7.0) and d["residual"] < 1e-10


def test_linearize_json_round_trip(capsys):
    assert main(["linearize", "--config", "C0", "--alpha", "1.15", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert {"states", "inputs", "outputs", "A", "B", "C", "D"} <= set(d)
    ac = b1ctrl.aircraft("C0")
    sys_ = ac.linearize(ac.trim(alpha_deg=1.15))
    np.testing.assert_allclose(np.array(d["A"]), sys_.A, rtol=1e-14)
    np.testing.assert_allclose(np.array(d["B"]), sys_.B, rtol=1e-14)
    assert d["states"] == ["alpha", "q"]


def test_modes_json_shows_short_period(capsys):
    assert main(["modes", "--config", "C0", "--alpha", "1.15", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    sp = [m for m in d["modes"] if m["name"] == "short period"]
    assert len(sp) == 1 and sp[0]["imag"] > 0 and {"real", "imag", "wn", "zeta"} <= set(sp[0])


def test_bode_writes_figure_and_csv(tmp_path, capsys):
    out = tmp_path / "bode.png"
    csv = tmp_path / "bode.csv"
    assert main(["bode", "--config", "C0", "--alpha", "1.15", "--out", str(out), "--csv", str(csv)]) == 0
    assert out.stat().st_size > 5000 and out.read_bytes()[:4] == b"\x89PNG"
    head = csv.read_text().splitlines()[0]
    assert head.startswith("omega_radps,C0_mag_db,C0_phase_deg")


def test_data_option(data_copy, capsys):
    assert main(["trim", "--alpha", "2", "--data", str(data_copy), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["residual"] < 1e-10


@pytest.mark.parametrize("args,needle", [
    (["trim", "--config", "C7", "--alpha", "1"], "unknown configuration 'C7'"),
    (["trim", "--alpha", "abc"], "'abc' is not a number"),
    (["trim", "--alpha", "nan"], "'nan' is not a finite number"),
    (["trim", "--alpha", "25", "--no-extrapolate"], "outside the aerodynamic tables"),
    (["trim", "--alpha", "1", "--data", "/nonexistent/dir"], "not a directory"),
    (["trim"], "one of the arguments --alpha --delta-sht is required"),
    (["bode", "--alpha", "1", "--out", "x.gif"], "unsupported suffix"),
])
def test_bad_input_one_line_exit_2(args, needle, capsys):
    try:
        rc = main(args)
    except SystemExit as e:  # argparse-level errors exit through SystemExit
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2
    assert needle in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_argparse_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as e:
        main(["trim", "--alpha", "abc"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1


def test_malformed_data_file_via_subprocess(data_copy):
    (data_copy / "aero_rigid.csv").write_text("alpha [deg],CZ0 [1]\n1,2\n2,3\n3,4\n4,5\n")
    r = run("trim", "--alpha", "1", "--data", str(data_copy))
    assert r.returncode == 2
    assert "aero_rigid.csv: missing required column" in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_python_m_entry_point():
    r = run("trim", "--alpha", "1", "--json")
    assert r.returncode == 0 and json.loads(r.stdout)["alpha_deg"] == pytest.approx(1.0)
