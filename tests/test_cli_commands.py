"""Every b1ctrl command in normal use, with one error path each (adversarial cases live in test_cli.py)."""
import json
import subprocess
import sys

import numpy as np
import pytest

import b1ctrl
from b1ctrl.cli import main


def _err(capsys, args):
    try:
        rc = main(args)
    except SystemExit as e:  # argparse-level errors
        rc = e.code
    err = capsys.readouterr().err
    assert rc == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    return err


def test_trim(capsys):
    assert main(["trim", "--config", "C2", "--alpha", "3", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    tp = b1ctrl.aircraft("C2").trim(alpha_deg=3.0)
    assert d["delta_sht_deg"] == pytest.approx(tp.delta_sht_deg, abs=1e-12) and d["residual"] < 1e-10
    assert "unknown configuration" in _err(capsys, ["trim", "--config", "C9", "--alpha", "1"])


def test_linearize_closed_loop(capsys):
    assert main(["linearize", "--config", "C0", "--law", "scas-c0", "--alpha-com", "5", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    lam = np.linalg.eigvals(np.array(d["A"]))
    # SCAS-C0 on its design model places the short period at -1.5 +- 1.5i
    assert np.min(np.abs(lam - complex(-1.5, 1.5))) < 1e-6
    assert "needs --alpha" in _err(capsys, ["linearize", "--config", "C0"])


def test_modes(capsys):
    assert main(["modes", "--config", "C1", "--alpha", "1.15", "--json"]) == 0
    names = [m["name"] for m in json.loads(capsys.readouterr().out)["modes"]]
    assert names.count("short period") >= 1 and sum(n.startswith("elastic") for n in names) == 4
    assert "needs --alpha" in _err(capsys, ["modes", "--config", "C1"])


def test_bode(tmp_path, capsys):
    csv = tmp_path / "b.csv"
    assert main(["bode", "--config", "C0", "C2", "--alpha", "1.15", "--csv", str(csv)]) == 0
    head = csv.read_text().splitlines()[0].split(",")
    assert head[:3] == ["omega_radps", "C0_mag_db", "C0_phase_deg"] and "C2_mag_db" in head
    capsys.readouterr()
    assert "unknown output" in _err(capsys, ["bode", "--alpha", "1", "--output", "nz"])


def test_rlocus(capsys):
    assert main(["rlocus", "--config", "C0", "--alpha", "1.15", "--k-min", "0", "--k-max", "1", "--n", "5",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert len(d["gains"]) == 5 and d["gains"][0] == 0.0
    # at k = 0 the roots are the open-loop eigenvalues
    ac = b1ctrl.aircraft("C0")
    lam = np.sort_complex(np.linalg.eigvals(np.asarray(ac.linearize(ac.trim(alpha_deg=1.15)).A)))
    got = np.sort_complex(np.array(d["roots_real"][0]) + 1j * np.array(d["roots_imag"][0]))
    np.testing.assert_allclose(got, lam, atol=1e-10)
    # the example: an output the model does not have is a one-line error, not a traceback
    assert "unknown output 'nz'" in _err(capsys, ["rlocus", "--alpha", "1.15", "--input", "delta_sht",
                                                  "--output", "nz"])


def test_migration(tmp_path, capsys):
    csv = tmp_path / "m.csv"
    assert main(["migration", "--config", "C0", "--alpha-min", "0", "--alpha-max", "10", "--n", "6", "--csv", str(csv),
                 "--json"]) == 0
    pts = json.loads(capsys.readouterr().out)["points"]
    assert len(pts) == 12 and csv.read_text().count("\n") == 13  # 2 roots x 6 trims + header
    assert "not a number" in _err(capsys, ["migration", "--alpha-min", "x"])


def test_folds(capsys):
    assert main(["folds", "--config", "C0", "--json"]) == 0
    f = json.loads(capsys.readouterr().out)["folds"]
    assert [round(r["alpha_deg"], 1) for r in f] == [5.2, 12.3, 15.1] and max(r["residual"] for r in f) < 1e-10
    assert "unknown configuration" in _err(capsys, ["folds", "--config", "C5"])


def test_bifurcate_open_loop(capsys):
    assert main(["bifurcate", "--config", "C0", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    lp = sorted(s["alpha_deg"] for s in d["special_points"] if s["type"] == "LP" and -10 <= s["alpha_deg"] <= 20)
    np.testing.assert_allclose(lp, sorted(t.alpha_deg for t in _folds()), atol=1e-6)
    assert "needs a control law" in _err(capsys, ["bifurcate", "--config", "C0", "--cp", "alpha_com"])


def _folds():
    from b1ctrl.aircraft.trim import trim_folds

    return trim_folds(b1ctrl.aircraft("C0"))


def test_simulate(tmp_path, capsys):
    csv = tmp_path / "s.csv"
    assert main(["simulate", "--config", "C0", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "10",
                 "--perturb", "alpha=0.5", "--csv", str(csv), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    # C0 + SCAS-C0 is stable at 5 deg: the 0.5-deg perturbation has decayed (short period -1.5: e^-15)
    assert d["final_alpha_deg"] == pytest.approx(5.0, abs=1e-3) and d["samples"] > 100
    assert "simulate needs --alpha-com" in _err(capsys, ["simulate", "--law", "scas-c0"])


def test_schedule(tmp_path, capsys):
    out = tmp_path / "s.csv"
    assert main(["schedule", "--law", "scas-c0", "--design", "C0", "--alpha-min", "0", "--alpha-max", "4",
                 "--step", "1", "--out", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["n_breakpoints"] == 5 and d["max_eig_rel_err"] < 1e-8 and out.stat().st_size > 100
    assert "feeds back the elastic states" in _err(capsys, ["schedule", "--law", "scas-c1", "--design", "C0"])


def test_study_error_path(capsys):
    # normal use of every study: tests/test_paper.py::test_each_study_runs_from_the_cli
    assert "invalid choice" in _err(capsys, ["study", "nonexistent"])


def test_paper_error_path(tmp_path, capsys):
    assert "not a directory" in _err(capsys, ["paper", "--quick", "--out", str(tmp_path), "--data", "/nonexistent/d"])


@pytest.mark.slow
def test_paper_quick_from_the_command_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "b1ctrl", "paper", "--quick", "--out", str(tmp_path)],
                       check=False, capture_output=True, text=True, timeout=3600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert (tmp_path / "b1ctrl_report.pdf").read_bytes()[:5] == b"%PDF-"
    assert (tmp_path / "findings.csv").read_text().count("\n") > 10


def test_crosscheck_error_path(capsys):
    # normal use and the JSON contract: tests/test_crosscheck.py
    assert "must be positive" in _err(capsys, ["crosscheck", "--grid-step", "-1"])


def test_lco_probe_continues_the_cycle_a_simulation_settles_on():
    """A probe at alpha_com = 14 deg with an 8-deg kick (inside the shipped C2+SCAS-C0 bistable window) simulates,
    extracts one period and continues it. On the shipped (docs/elastic_coupling.md Sec. 13) tables the large LCO
    lies on the Hopf point's own branch, as in the paper: continued from the probe, the branch folds back below
    13 deg and reaches the Hopf point (zero amplitude) after the periodic fold just above it. (On the Sec. 11
    tables it was a closed isola.) The outside start needs more than 300 s to settle, hence the 600-s probe."""
    import math

    import numpy as np

    import b1ctrl
    from b1ctrl.analysis.bifurcation import closed_loop_problem, lco_probe, run_bifurcation
    from b1ctrl.laws import closed_loop, design_schedule

    c0, c2 = b1ctrl.aircraft("C0"), b1ctrl.aircraft("C2")
    cl = closed_loop(c2, "scas-c0", schedule=design_schedule("scas-c0", c0, alpha_com_deg=np.arange(-10, 20.1, 0.5)))
    prob = closed_loop_problem(cl, cp_range_deg=(10.0, 15.0))
    (t, X), p0, verdict = lco_probe(prob, 14.0, 8.0, t_s=600.0)
    assert "cycle of period" in verdict and abs(p0 - math.radians(14.0)) < 1e-12
    # one period: the last sample is back at the first (to the sampling, per state)
    assert t[0] == 0.0 and X.shape == (t.size, cl.n)
    assert np.all(np.abs(X[-1] - X[0]) <= 0.05 * np.ptp(X, axis=0) + 1e-9)
    assert np.degrees(np.ptp(X[:, 0])) > 20.0                       # the large LCO
    st = run_bifurcation(prob, periodic=True, pd_depth=0, lco_probes=[(14.0, 8.0)], po_p_window_deg=(10.0, 20.0),
                         probe_t_s=600.0)
    br = dict((lab, po) for lab, po, _ in st.periodic)
    assert list(br) == ["LCO from probe at 14 deg"]                  # no Hopf point in 10..15 deg
    po = br["LCO from probe at 14 deg"]
    lpc = np.degrees(po.special[po.special["type"] == "LPC"]["p"].to_numpy())
    hopf = [s["cp"] for s in run_bifurcation(closed_loop_problem(cl, cp_range_deg=(10.0, 20.0))).special_points()
            if s["type"] == "HB"]
    assert len(hopf) == 1
    assert lpc.min() < 13.0 < hopf[0]                               # the fold-back, below the Hopf point
    assert np.any((lpc > hopf[0]) & (lpc < hopf[0] + 0.1))           # the periodic fold right after it
    cp = np.degrees(po.points["p"].to_numpy())
    amp = np.degrees(po.points["max_alpha"].to_numpy() - po.points["min_alpha"].to_numpy())
    k = int(np.argmin(amp))
    assert amp[k] < 0.5 and abs(cp[k] - hopf[0]) < 0.01              # the branch reaches the Hopf point


def test_lco_probe_options_are_checked():
    for argv, msg in ((["bifurcate", "--config", "C2", "--lco-probe", "13"], "add --law"),
                      (["bifurcate", "--config", "C2", "--law", "scas-c0", "--cp", "alpha_com", "--lco-probe", "13"],
                       "add --periodic"),
                      (["bifurcate", "--config", "C2", "--law", "scas-c0", "--cp", "alpha_com", "--periodic",
                        "--lco-probe", "13:40"], "kick"),
                      (["bifurcate", "--config", "C2", "--law", "scas-c0", "--cp", "alpha_com", "--periodic",
                        "--lco-probe", "40"], "outside the window")):
        r = subprocess.run([sys.executable, "-m", "b1ctrl", *argv], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and msg in r.stderr and r.stderr.count("\n") == 1, (argv, r.stderr)


def test_bifurcate_period_max_reaches_the_continuation(monkeypatch, capsys):
    """--period-max is passed to the periodic continuation (default 200 s when not given)."""
    import b1ctrl.analysis.bifurcation as bif

    seen = []
    real = bif.run_bifurcation

    def spy(prob, **kw):
        seen.append(kw.get("period_max"))
        return real(prob, **{**kw, "periodic": False})   # the option's route, without the periodic cost

    monkeypatch.setattr(bif, "run_bifurcation", spy)   # imported by the command at call time
    base = ["bifurcate", "--config", "C2", "--law", "scas-c0", "--cp", "alpha_com", "--periodic", "--json"]
    assert main(base + ["--period-max", "12.5"]) == 0
    assert main(base) == 0
    assert seen == [12.5, 200.0]
    capsys.readouterr()


def test_bifurcate_homoclinic_tol_is_degrees_with_zero_for_off():
    """``--homoclinic-tol`` (deg) reaches run_bifurcation in rad; 0 switches the homoclinic end off and
    leaving it out keeps the library's default."""
    import math

    from b1ctrl.analysis.bifurcation import HOMOCLINIC_TOL
    from b1ctrl.cli.analysis import _homoclinic_tol_rad

    assert _homoclinic_tol_rad(None) == HOMOCLINIC_TOL
    assert _homoclinic_tol_rad(0.0) is None
    assert _homoclinic_tol_rad(0.01) == math.radians(0.01)
