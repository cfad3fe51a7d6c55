"""Adversarial inputs (issue 10): every bad input gets one clear error, nothing silently wrong.

Tables of bad inputs across the command line, the data directory, the gain-schedule files and the
library API. Each case asserts the error type (library: a :class:`b1ctrl.B1ctrlError` subclass) or
the clean command-line failure (exit status 2, exactly one ``b1ctrl: error:`` line on stderr, no
traceback, no internal temporary file named). The CLI runs in-process (``main([...])``); only the
closed-pipe and SIGTERM cases need a real process. Cases the issue lists by name are marked
``issue`` in their id.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import b1ctrl
from b1ctrl.aircraft.datafiles import default_data_dir
from b1ctrl.cli import main
from b1ctrl.errors import B1ctrlError, DataError, InputError, ScheduleError
from b1ctrl.fileio import check_output_path, json_dumps, read_json, write_atomic
from b1ctrl.laws import GainSchedule, closed_loop, default_grid, design_schedule

REPO = Path(__file__).resolve().parent.parent


# ---- helpers ------------------------------------------------------------------------------------
def cli_error(capsys, argv):
    """Run the CLI in-process; assert exit status 2 and one clean error line; return it."""
    try:
        rc = main(list(argv))
    except SystemExit as exc:   # argparse errors exit from inside parse_args
        rc = exc.code
    out, err = capsys.readouterr()
    assert rc == 2, f"exit {rc} for {argv}: {err!r}"
    lines = err.strip().splitlines()
    assert len(lines) == 1, f"{argv}: stderr is not one line: {err!r}"
    assert lines[0].startswith("b1ctrl: error: "), lines[0]
    assert "Traceback" not in err and ".tmp" not in err
    return lines[0]


def cli_ok(capsys, argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    assert rc == 0, f"exit {rc} for {argv}: {err!r}"
    return out, err


@pytest.fixture(scope="module")
def sched_dir(tmp_path_factory):
    """A coarse SCAS-C0 schedule (2 deg grid) designed on C0: CSV + sidecar."""
    d = tmp_path_factory.mktemp("sched")
    sch = design_schedule("scas-c0", b1ctrl.aircraft("C0"), default_grid(-10.0, 20.0, 2.0))
    sch.to_csv(d / "ok.csv")
    return d


@pytest.fixture
def full_copy(tmp_path):
    """Copy of the bundled data directory, elastic table included."""
    d = tmp_path / "data"
    shutil.copytree(default_data_dir(), d, ignore=shutil.ignore_patterns("*.py", "__pycache__", "b1_description.json"))
    return d


def _edit_json(d, fn):
    p = d / "aircraft.json"
    meta = json.loads(p.read_text())
    fn(meta)
    p.write_text(json.dumps(meta))


def _set(path, value):
    def fn(meta):
        o = meta
        for k in path[:-1]:
            o = o[k]
        if value is _DELETE:
            o.pop(path[-1], None)
        else:
            o[path[-1]] = value
    return fn


_DELETE = object()


# ---- 1. command line: ranges (refused by the parser before any work) ----------------------------
ANGLE_BAD = ["abc", "nan", "inf", "-inf", "-1e5", "1e5", "91", "-90.5", "", "1,5"]
ANGLE_OPTIONS = [
    ("trim", "--alpha", []), ("trim", "--delta-sht", []), ("trim", "--delta-cv", ["--alpha", "5"]),
    ("linearize", "--alpha", []), ("modes", "--alpha", []), ("bode", "--alpha", []),
    ("rlocus", "--alpha", []), ("migration", "--alpha-min", []), ("migration", "--alpha-max", []),
    ("simulate", "--alpha-com", ["--law", "scas-c0", "--t-end", "1"]),
    ("linearize", "--alpha-com", ["--law", "scas-c0"]),
    ("schedule", "--alpha-min", ["--law", "scas-c0"]),
    ("bifurcate", "--cp-max", ["--law", "scas-c0", "--cp", "alpha_com"]),
]


@pytest.mark.parametrize("cmd,opt,pre", ANGLE_OPTIONS, ids=[f"{c}{o}" for c, o, _ in ANGLE_OPTIONS])
@pytest.mark.parametrize("bad", ANGLE_BAD, ids=[f"v{i}" for i in range(len(ANGLE_BAD))])
def test_cli_angle_ranges(capsys, cmd, opt, pre, bad):
    line = cli_error(capsys, [cmd, *pre, opt, bad])
    assert opt in line


COUNT_CASES = [
    (["rlocus", "--alpha", "1", "--n"], v) for v in ["0", "-1", "1", "20001", "1000000000", "abc", "2.5", "-5"]
] + [
    (["migration", "--n"], v) for v in ["0", "-3", "1", "2002", "10000000", "x", "1e3"]
] + [
    (["bifurcate", "--law", "scas-c0", "--cp", "alpha_com", "--periodic", "--ntst"], v)
    for v in ["100000", "3", "0", "-4", "401", "forty"]
] + [
    (["bifurcate", "--law", "scas-c0", "--cp", "alpha_com", "--periodic", "--pd-depth"], v) for v in ["-1", "5", "99"]
] + [
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end"], v)
    for v in ["0", "-1", "1e7", "nan", "inf", "1e300", "-1e-3"]
] + [
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--rtol"], v)
    for v in ["0", "1", "1e-20", "-1e-8", "nan", "0.5"]
] + [
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--atol"], v)
    for v in ["0", "1", "1e-30", "-1e-10", "inf"]
] + [
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--max-steps"], v)
    for v in ["0", "10", "1e12", "-5"]
] + [
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--max-wall"], v)
    for v in ["0", "-1", "1e9"]
] + [
    (["modes", "--config", "C1", "--alpha", "5", "--stiffness"], v) for v in ["0", "-0.5", "1e3", "nan", "abc", "0.001"]
] + [
    (["schedule", "--law", "scas-c0", "--step"], v) for v in ["0", "-0.25", "1e-4", "100"]
] + [
    (["schedule", "--law", "scas-c0", "--integrator-eig"], v) for v in ["1", "-1e3", "nan"]
] + [
    (["rlocus", "--alpha", "1", "--k-min"], v) for v in ["-1e7", "nan"]
]


@pytest.mark.parametrize("argv,bad", COUNT_CASES, ids=[f"{a[0]}{a[-1]}={v}" for a, v in COUNT_CASES])
def test_cli_size_duration_tolerance_ranges(capsys, argv, bad):
    line = cli_error(capsys, [*argv, bad])
    assert argv[-1] in line and ("range" in line or "number" in line or "integer" in line)


# ---- 2. command line: conflicting or inapplicable options --------------------------------------
CONFLICTS = [
    (["modes", "--config", "C0", "--alpha", "5", "--stiffness", "0.5"], "does not apply to --config C0"),
    (["trim", "--config", "C0", "--alpha", "5", "--stiffness", "2"], "does not apply to --config C0"),
    (["linearize", "--config", "C2", "--alpha", "5", "--stiffness", "0.5"], "does not apply to --config C2"),
    (["bode", "--config", "C0", "C1", "--alpha", "1", "--stiffness", "0.5"], "does not apply"),
    (["linearize", "--law", "scas-c0", "--alpha-com", "5", "--alpha", "3"], "--alpha does not apply with --law"),
    (["modes", "--law", "scas-c0", "--alpha-com", "5", "--delta-sht", "-3"], "--delta-sht does not apply"),
    (["modes", "--law", "scas-c0", "--alpha-com", "5", "--delta-cv", "1"], "--delta-cv does not apply"),
    (["linearize", "--alpha", "3", "--alpha-com", "5"], "--alpha-com applies only to the closed loop"),
    (["linearize", "--alpha", "3", "--schedule", "s.csv"], "--schedule applies only to the closed loop"),
    (["modes", "--alpha", "3", "--schedule", "s.csv"], "--schedule applies only"),
    (["linearize", "--law", "scas-c0"], "needs --alpha-com"),
    (["modes"], "needs --alpha or --delta-sht"),
    (["trim", "--alpha", "5", "--alpha-guess", "4"], "--alpha-guess"),
    (["linearize", "--alpha", "5", "--alpha-guess", "4"], "--alpha-guess"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--ramp", "1:2:0.1"], "not both"),
    (["simulate", "--law", "scas-c0"], "needs --alpha-com"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5"], "needs --t-end"),
    (["bifurcate", "--cp-min", "0"], "--cp-min applies only to the closed loop"),
    (["bifurcate", "--cp-max", "10"], "--cp-max applies only"),
    (["bifurcate", "--schedule", "s.csv"], "--schedule applies only"),
    (["bifurcate", "--cp", "alpha_com"], "needs a control law"),
    (["bifurcate", "--law", "scas-c0"], "add --cp alpha_com"),
    (["bifurcate", "--law", "scas-c0", "--cp", "alpha_com", "--cp-min", "10", "--cp-max", "5"], "must be below"),
    (["bifurcate", "--ntst", "40"], "applies only to periodic branches"),
    (["bifurcate", "--pd-depth", "2"], "applies only to periodic branches"),
    (["bifurcate", "--period-max", "30"], "applies only to periodic branches"),
    (["bifurcate", "--periodic", "--period-max", "0"], "outside the accepted range"),
    (["bifurcate", "--homoclinic-tol", "0.01"], "applies only to periodic branches"),
    (["bifurcate", "--periodic", "--homoclinic-tol", "-1"], "outside the accepted range"),
    (["bifurcate", "--periodic", "--homoclinic-tol", "nan"], "--homoclinic-tol"),
    (["rlocus", "--alpha", "1", "--k-min", "3", "--k-max", "1"], "must be below"),
    (["migration", "--alpha-min", "10", "--alpha-max", "-5"], "must be below"),
    (["schedule", "--law", "scas-c0", "--alpha-min", "5", "--alpha-max", "5"], "must be below"),
    (["schedule", "--law", "scas-c0", "--step", "0.01", "--alpha-min", "-90", "--alpha-max", "90"], "breakpoints"),
    (["schedule", "--law", "scas-c1", "--design", "C2", "--stiffness", "0.5"], "does not apply to --design C2"),
    (["schedule", "--law", "scas-c1", "--design", "C0"], "design it on a flexible configuration"),
    (["trim", "--config", "C9", "--alpha", "5"], "unknown configuration"),
    (["trim", "--config", "", "--alpha", "5"], "unknown configuration"),
    (["trim", "--alpha", "5", "--delta-sht", "-7"], "not allowed with"),
    (["trim"], "required"),
    (["frobnicate"], "invalid choice"),
    (["simulate", "--law", "pid", "--alpha-com", "5"], "invalid choice"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--method", "Euler"], "invalid choice"),
]


@pytest.mark.parametrize("argv,pat", CONFLICTS, ids=[" ".join(a)[:60] for a, _ in CONFLICTS])
def test_cli_conflicts(capsys, argv, pat):
    assert pat in cli_error(capsys, argv)


# ---- 3. command line: values that pass the parser and reach the library --------------------------
def test_cli_negative_numbers_are_values(capsys):
    out, _ = cli_ok(capsys, ["trim", "--alpha", "-1e0", "--json"])
    assert json.loads(out)["alpha_deg"] == pytest.approx(-1.0)
    out, _ = cli_ok(capsys, ["rlocus", "--alpha", "1", "--k-min", "-2e0", "--k-max", "-.5e0", "--n", "3", "--json"])
    assert json.loads(out)["gains"][0] == pytest.approx(-2.0)
    assert "-100000" in cli_error(capsys, ["trim", "--alpha", "-100000"])       # issue: our error, not argparse's


LIBRARY_REACHED = [
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--x0", "1,2"], "--x0 has 2 values"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--x0", "a,b,c,d"], "comma-separated"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--x0", "1e300,0,0,0"], "x0: |alpha|"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--x0", "0,0,0,1e9"], "x0: |integrator|"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--x0", "nan,0,0,0"], "not finite"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--perturb", "alpha"], "NAME=VALUE"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--perturb", "beta=1"], "unknown state"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--perturb", "alpha=1e6"], "at most"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--perturb", "alpha=nan"], "finite"),
    (["simulate", "--law", "scas-c0", "--ramp", "1:2"], "START:END:RATE"),
    (["simulate", "--law", "scas-c0", "--ramp", "1:2:0"], "RATE non-zero"),
    (["simulate", "--law", "scas-c0", "--ramp", "-1e5:2:0.1"], "START and END"),
    (["simulate", "--law", "scas-c0", "--ramp", "1:2:1e-12"], "|RATE|"),
    (["simulate", "--law", "scas-c0", "--ramp", "-80:80:1e-8"], "lasts"),
    (["simulate", "--law", "scas-c0", "--ramp", "a:b:c"], "START:END:RATE"),
    (["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "1", "--schedule", "missing.csv"], "not found"),
    (["linearize", "--law", "scas-c0", "--alpha-com", "5", "--schedule", "missing.csv"], "not found"),
    (["trim", "--alpha", "5", "--data", "/nonexistent/dir"], "not a directory"),
    (["trim", "--alpha", "5", "--no-extrapolate", "--alpha", "25"], "outside the aerodynamic tables"),
    (["bode", "--alpha", "1", "--out", "fig.jpg"], "unsupported suffix"),
    (["bifurcate", "--config", "C2", "--plot", "diagram.gif"], "unsupported suffix"),
    (["migration", "--out", "fig"], "unsupported suffix"),
    (["bode", "--alpha", "1", "--input", "thrust"], ""),
    (["modes", "--config", "C1", "--alpha", "5", "--stiffness", "0.5", "--data", "/nonexistent"], "not a directory"),
]


@pytest.mark.parametrize("argv,pat", LIBRARY_REACHED, ids=[" ".join(a[-3:])[:50] for a, _ in LIBRARY_REACHED])
def test_cli_library_errors(capsys, tmp_path, monkeypatch, argv, pat):
    monkeypatch.chdir(tmp_path)
    assert pat in cli_error(capsys, argv)


# ---- 4. command line: output paths, checked before the computation ------------------------------
def test_cli_output_paths(capsys, tmp_path):
    d = tmp_path / "adir"
    d.mkdir()
    t0 = time.perf_counter()
    assert "is a directory" in cli_error(capsys, ["migration", "--n", "2001", "--csv", str(d)])
    assert time.perf_counter() - t0 < 5.0                        # refused before 2001 trims are computed
    f = tmp_path / "file"
    f.write_text("x")
    assert "not a directory" in cli_error(capsys, ["migration", "--csv", str(f / "sub.csv")])
    assert "must be a folder" in cli_error(capsys, ["study", "rigid", "--out", str(f)])
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    assert "not a regular file" in cli_error(capsys, ["migration", "--csv", str(fifo)])
    assert "sidecar" in cli_error(capsys, ["schedule", "--law", "scas-c0", "--out", str(tmp_path / "x.csv.meta.json")])


def test_study_creates_no_folder_for_bad_data(capsys, tmp_path):
    out = tmp_path / "never"
    assert "not a directory" in cli_error(capsys, ["study", "rigid", "--out", str(out), "--data", str(tmp_path / "no")])
    assert not out.exists()
    assert "not a directory" in cli_error(capsys, ["paper", "--out", str(out), "--data", str(tmp_path / "no")])
    assert not out.exists()


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs /dev/full")
def test_cli_dev_full_is_written_in_place_not_replaced(capsys):
    line = cli_error(capsys, ["migration", "--n", "2", "--csv", "/dev/full"])          # issue
    assert "/dev/full" in line and "space" in line.lower()
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_cli_dev_null_output(capsys):
    cli_ok(capsys, ["migration", "--n", "2", "--csv", "/dev/null"])
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


# ---- 5. names, numbers, JSON ----------------------------------------------------------------------
@pytest.mark.parametrize("k", ["0.5", "0.75", "1.25", "0.333"])
def test_non_integer_stiffness_works_everywhere(capsys, k):                        # issue
    out, _ = cli_ok(capsys, ["modes", "--config", "C1", "--alpha", "5", "--stiffness", k, "--json"])
    assert len(json.loads(out)["modes"]) >= 5                # one row per oscillatory pair
    out, _ = cli_ok(capsys, ["linearize", "--alpha", "5", "--stiffness", k, "--json"])
    assert len(json.loads(out)["A"]) == 10
    ac = b1ctrl.aircraft("C1", stiffness=float(k))
    sys_ = ac.linearize(ac.trim(alpha_deg=5.0))
    assert "." not in sys_.name and ac.config == f"C1x{float(k):g}"
    cl = closed_loop(ac, "scas-c0", "on-the-fly")
    assert "." not in cl.linearize(5.0).name
    from b1ctrl.aircraft import OpenLoop

    assert "." not in OpenLoop(ac).linearize(-7.0).name


@pytest.mark.parametrize("argv", [
    ["trim", "--alpha", "5"], ["rlocus", "--alpha", "1", "--n", "3"], ["migration", "--n", "3"], ["folds"],
    ["bode", "--alpha", "1"], ["simulate", "--law", "scas-c0", "--alpha-com", "3", "--t-end", "1"],
    ["linearize", "--law", "scas-c0", "--alpha-com", "3"],
], ids=lambda a: a[0])
def test_stiffness_half_on_every_command(capsys, argv):                             # issue: works on every command
    out, _ = cli_ok(capsys, [*argv, "--stiffness", "0.5", "--json"])
    _strict_json(out)


def test_stiffness_closed_loop_cli(capsys):
    out, _ = cli_ok(capsys, ["modes", "--config", "C1", "--stiffness", "0.5", "--law", "scas-c0", "--alpha-com", "5",
                             "--json"])
    assert json.loads(out)["trim"]["config"] == "C1x0.5"


def _strict_json(text):
    def bad(c):
        raise AssertionError(f"non-JSON constant {c}")
    return json.loads(text, parse_constant=bad)


def test_simulate_json_is_strict(capsys):                                           # issue
    out, _ = cli_ok(capsys, ["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "2", "--json"])
    d = _strict_json(out)
    assert d["last30pct_period_s"] is None          # a settled trim has no period: null, not NaN


@pytest.mark.parametrize("argv", [
    ["trim", "--alpha", "5", "--json"], ["modes", "--alpha", "1.15", "--json"],
    ["linearize", "--config", "C1", "--alpha", "5", "--json"], ["folds", "--json"],
    ["rlocus", "--alpha", "1.15", "--n", "5", "--json"], ["migration", "--n", "3", "--json"],
    ["bode", "--alpha", "1", "--json"], ["trim", "--alpha", "25", "--json"],
])
def test_json_outputs_are_strict(capsys, argv):
    _strict_json(cli_ok(capsys, argv)[0])


def test_json_dumps_maps_non_finite_to_null():
    s = json_dumps({"a": float("nan"), "b": [np.inf, -np.inf, np.float64(1.5)], "c": np.array([np.nan, 2.0]),
                    "d": complex(1, float("nan")), "e": np.int64(3), "f": np.bool_(True), "g": Path("x")})
    assert json.loads(s) == {"a": None, "b": [None, None, 1.5], "c": [None, 2.0], "d": [1.0, None], "e": 3,
                             "f": True, "g": "x"}


def test_validity_window_exposed():
    ac = b1ctrl.aircraft("C0")
    assert ac.alpha_valid_deg == pytest.approx((-10.0, 20.0))
    lo, hi = ac.alpha_table_deg
    assert lo <= ac.alpha_valid_deg[0] < ac.alpha_valid_deg[1] <= hi


# ---- 6. data directory ----------------------------------------------------------------------------
NUMERIC_FIELDS = [("flight_condition", "V_T_mps"), ("geometry", "c_m"), ("geometry", "S_m2"), ("mass", "M_kg"),
                  ("mass", "Iyy_kgm2")]
BAD_NUMBERS = [None, "200", -1.0, 0.0, True, [], {}, 1e30]
DATA_CASES = [((sec, key), v, key) for sec, key in NUMERIC_FIELDS for v in BAD_NUMBERS]
DATA_CASES += [
    (("flight_condition", "rho_kgpm3"), -1.0555, "rho_kgpm3"),                    # issue: negative density
    (("flight_condition", "rho_kgpm3"), 0.0, "rho_kgpm3"),                        # issue: zero density
    (("flight_condition", "rho_kgpm3"), 1055.5, "rho_kgpm3"),                     # g/m^3 slip
    (("flight_condition", "rho_kgpm3"), "1.0", "rho_kgpm3"),
    (("flight_condition", "altitude_m"), -5.0, "altitude_m"),
    (("flight_condition", "altitude_m"), 5e4, "altitude_m"),
    (("flight_condition", "altitude_m"), [1524], "altitude_m"),
    (("flight_condition", "mach"), -0.6, "mach"),
    (("geometry", "sweep_deg"), 400.0, "sweep_deg"),
    (("geometry", "b_m"), -21.3, "b_m"),
    (("modes", "damping_ratio"), [-0.02, 0.02, 0.02, 0.02], "damping_ratio"),    # issue: negative damping
    (("modes", "damping_ratio"), [0.02, 0.02, 0.02], "damping_ratio"),
    (("modes", "damping_ratio"), [0.02, 0.02, 0.02, 7.0], "damping_ratio"),
    (("modes", "damping_ratio"), "0.02", "damping_ratio"),
    (("modes", "generalized_mass_kgm2"), [249.0, -13000.0, 1810.0, 5910.0], "generalized_mass"),
    (("modes", "generalized_mass_kgm2"), [249.0, 0.0, 1810.0, 5910.0], "generalized_mass"),
    (("modes", "frequency_radps"), {"C1": [12.6, 14.1, -21.2, 22.0], "C2": [6.29, 7.04, 10.6, 11.0]}, "frequency"),
    (("modes", "frequency_radps"), {"C2": [6.29, 7.04, 10.6, 11.0]}, "frequency"),
    (("modes", "frequency_radps"), [12.6, 14.1, 21.2, 22.0], "frequency"),
    (("modes", "frequency_radps"), {"C1": [12.6, 14.1, 21.2, 1e9], "C2": [6.29, 7.04, 10.6, 11.0]}, "frequency"),
    (("modes", "names"), [], "names"),
    (("modes", "names"), ["a", "a", "b", "c"], "distinct"),
    (("modes",), 5, "modes"),
    (("modes",), [], "modes"),
    (("validity", "alpha_min_deg"), -30.0, "validity"),                          # issue: window wider than tables
    (("validity", "alpha_max_deg"), 40.0, "validity"),
    (("validity", "alpha_min_deg"), 25.0, "alpha_min_deg"),
    (("validity", "alpha_max_deg"), None, "alpha_max_deg"),
    (("validity",), "wide", "validity"),
    (("flight_condition",), None, "flight_condition"),                              # issue: null where an object belongs
    (("flight_condition",), 5, "flight_condition"),                                 # issue: number where an object belongs
    (("geometry",), None, "geometry"),
    (("geometry",), [4.66], "geometry"),
    (("mass",), 131000.0, "mass"),
    (("mass",), _DELETE, "mass"),
    (("tables",), None, "tables"),
    (("tables",), "aero_rigid.csv", "tables"),
    (("tables", "rigid"), None, "tables.rigid"),
    (("tables", "rigid"), 5, "tables.rigid"),
    (("tables", "rigid"), "/etc/passwd", "tables.rigid"),                         # issue: table anywhere on disk
    (("tables", "rigid"), "../../../../etc/passwd", "tables.rigid"),
    (("tables", "rigid"), "missing.csv", "missing.csv"),
    (("tables", "elastic"), "/etc/hostname", "tables.elastic"),
    (("schema",), "b1ctrl-aircraft/2", "schema"),
    (("schema",), None, "schema"),
    (("name",), 7, "name"),
    (("units",), 5, "units"),
]


@pytest.mark.parametrize("path,value,pat", DATA_CASES,
                         ids=[f"{'.'.join(p)}={str(v)[:14]}" for p, v, _ in DATA_CASES])
def test_bad_aircraft_json(full_copy, path, value, pat):
    _edit_json(full_copy, _set(path, value))
    cfg = "C1" if path[0] in ("modes", "tables") else "C0"
    with pytest.raises(DataError) as ei:
        b1ctrl.aircraft(cfg, data=full_copy)
    msg = str(ei.value)
    assert "\n" not in msg and pat in msg
    assert "root:" not in msg                       # never echoes a foreign file (/etc/passwd)


def test_negative_density_refused_by_cli(capsys, full_copy):                     # issue
    _edit_json(full_copy, _set(("flight_condition", "rho_kgpm3"), -1.0555))
    line = cli_error(capsys, ["trim", "--alpha", "5", "--data", str(full_copy)])
    assert "rho_kgpm3" in line and "0 < rho_kgpm3 <= 2 kg/m^3" in line


def test_json_top_level_and_size(full_copy):
    p = full_copy / "aircraft.json"
    for text, pat in [("[]", "top level must be an object"), ("null", "top level"), ("5", "top level"),
                      ('{"schema": NaN}', "NaN is not valid JSON"), ("{" * 5000 + "}" * 5000, "nested deeper"),
                      ("[" * 100000, "nested deeper"), ("\xff\xfe", "UTF-8")]:
        if text == "\xff\xfe":
            p.write_bytes(b"\xff\xfe{}")
        else:
            p.write_text(text)
        with pytest.raises(DataError, match=pat):
            b1ctrl.aircraft("C0", data=full_copy)
    p.write_text('{"schema": "' + "x" * 2_000_000 + '"}')
    with pytest.raises(DataError, match="larger than"):
        b1ctrl.aircraft("C0", data=full_copy)
    p.unlink()
    p.mkdir()
    with pytest.raises(DataError, match="not a regular file"):
        b1ctrl.aircraft("C0", data=full_copy)


def test_fifo_and_foreign_tables_refused(full_copy, tmp_path):                   # issue
    rigid = full_copy / "aero_rigid.csv"
    rigid.unlink()
    os.mkfifo(rigid)
    t0 = time.perf_counter()
    with pytest.raises(DataError, match="not a regular file"):
        b1ctrl.aircraft("C0", data=full_copy)
    assert time.perf_counter() - t0 < 2.0            # refused, not blocked on open()
    rigid.unlink()
    secret = tmp_path / "secret.csv"
    secret.write_text("TOP SECRET first line\n")
    rigid.symlink_to(secret)                           # a link pointing out of the data directory
    with pytest.raises(DataError, match="outside the data directory") as ei:
        b1ctrl.aircraft("C0", data=full_copy)
    assert "SECRET" not in str(ei.value)
    rigid.unlink()
    rigid.mkdir()
    with pytest.raises(DataError, match="not a regular file"):
        b1ctrl.aircraft("C0", data=full_copy)


def _rigid_lines(d):
    return (d / "aero_rigid.csv").read_text().splitlines()


def _write_rigid(d, lines):
    (d / "aero_rigid.csv").write_text("\n".join(lines) + "\n")


def test_alpha_unit_plausibility(full_copy):                                      # issue
    L = _rigid_lines(full_copy)
    _write_rigid(full_copy, [ln.replace("alpha [deg]", "alpha [rad]") for ln in L])
    with pytest.raises(DataError, match=r"headed \[rad\].*look like degrees"):
        b1ctrl.aircraft("C0", data=full_copy)
    # the same table genuinely in radians is accepted and gives the same model
    hdr = next(i for i, ln in enumerate(L) if ln.startswith("alpha"))
    rad = L[:hdr] + [L[hdr].replace("alpha [deg]", "alpha [rad]")]
    for ln in L[hdr + 1:]:
        c = ln.split(",")
        rad.append(",".join([repr(math.radians(float(c[0])))] + c[1:]))
    _write_rigid(full_copy, rad)
    ac = b1ctrl.aircraft("C0", data=full_copy)
    assert ac.trim(alpha_deg=5).delta_sht_deg == pytest.approx(b1ctrl.aircraft("C0").trim(alpha_deg=5).delta_sht_deg,
                                                              abs=1e-9)
    # radians under a [deg] header
    _write_rigid(full_copy, [ln.replace("alpha [rad]", "alpha [deg]") for ln in rad])
    with pytest.raises(DataError, match="look like radians"):
        b1ctrl.aircraft("C0", data=full_copy)


CSV_EDITS = [
    (lambda L, h: L[:h + 3], "at least 4"),
    (lambda L, h: L[:h] + [L[h].replace("CZ_alpha [1/rad]", "CZ_alpha [1/deg]")] + L[h + 1:], "unit"),
    (lambda L, h: L[:h] + [L[h].replace("CZ0 [1]", "CZ0 1]")] + L[h + 1:], "not of the form"),
    (lambda L, h: L[:h + 1] + [L[h + 1].replace(",", ",x", 1)] + L[h + 2:], "is not a number"),
    (lambda L, h: L[:h + 1] + [L[h + 1] + ",9"] + L[h + 2:], "cells"),
    (lambda L, h: L[:h + 1] + [L[h + 2], L[h + 1]] + L[h + 3:], "strictly increasing"),
    (lambda L, h: L[:h + 1] + ["inf" + L[h + 1][L[h + 1].index(","):]] + L[h + 2:], "non-finite"),
    (lambda L, h: L[:h + 1] + [L[h + 1].split(",", 1)[0] + ",," + L[h + 1].split(",", 2)[2]] + L[h + 2:], "empty"),
    (lambda L, h: L[:h], "no header"),
    (lambda L, h: ["\u00e9" * 80 + "," + L[h]] + L[h + 1:], "not of the form"),
    (lambda L, h: L[:h + 1] + [("9" * 500) + L[h + 1][L[h + 1].index(","):]] + L[h + 2:], "non-finite"),
    (lambda L, h: L[:h + 1] + [("7" * 200_000) + L[h + 1][L[h + 1].index(","):]] + L[h + 2:], "readable CSV"),
    (lambda L, h: L[:h + 1] + ['"unterminated' + L[h + 1]] + L[h + 2:], "cells|readable|not a number"),
]


@pytest.mark.parametrize("edit,pat", CSV_EDITS, ids=[f"csv{i}" for i in range(len(CSV_EDITS))])
def test_bad_rigid_table(full_copy, edit, pat):
    L = _rigid_lines(full_copy)
    h = next(i for i, ln in enumerate(L) if ln.startswith("alpha"))
    _write_rigid(full_copy, edit(L, h))
    with pytest.raises(DataError, match=pat) as ei:
        b1ctrl.aircraft("C0", data=full_copy)
    assert len(str(ei.value)) < 400               # echoes are shortened


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(row=st.integers(0, 30), col=st.integers(0, 10),
       cell=st.one_of(st.text(max_size=12), st.sampled_from(["nan", "inf", "-inf", "1e999", "", "0x10", "--1"])))
def test_hypothesis_corrupt_rigid_cell(full_copy, row, col, cell):
    """Any cell replaced by arbitrary text: either a valid model or a DataError, never another exception."""
    L = _rigid_lines(full_copy)
    h = next(i for i, ln in enumerate(L) if ln.startswith("alpha"))
    rows = L[h + 1:]
    r = row % len(rows)
    cells = rows[r].split(",")
    cells[col % len(cells)] = cell.replace("\n", " ").replace("\r", " ")
    import csv as _csv
    import io as _io

    buf = _io.StringIO()
    _csv.writer(buf, lineterminator="").writerow(cells)
    _write_rigid(full_copy, L[:h + 1] + rows[:r] + [buf.getvalue()] + rows[r + 1:])
    try:
        ac = b1ctrl.aircraft("C0", data=full_copy)
    except DataError as exc:
        assert "\n" not in str(exc)
        return
    tp = ac.trim(alpha_deg=5.0)                     # accepted tables give a finite model
    assert np.all(np.isfinite(tp.x))


# ---- 7. gain schedules ----------------------------------------------------------------------------
def _pair(src_dir, dst_dir, body=None, meta=None):
    raw = (src_dir / "ok.csv").read_bytes() if body is None else body
    m = json.loads((src_dir / "ok.csv.meta.json").read_text()) if meta is None else meta
    p = dst_dir / "s.csv"
    p.write_bytes(raw)
    (dst_dir / "s.csv.meta.json").write_text(json.dumps(m) if isinstance(m, dict) else m)
    return p


def test_truncated_schedule_refused(sched_dir, tmp_path, capsys):                  # issue
    raw = (sched_dir / "ok.csv").read_bytes()
    lines = raw.split(b"\n")
    for k in range(3, len(lines) - 1, 4):            # cut at row boundaries
        p = _pair(sched_dir, tmp_path, body=b"\n".join(lines[:k]) + b"\n")
        with pytest.raises(ScheduleError, match="truncated or edited"):
            GainSchedule.from_csv(p, law="scas-c0")
    line = cli_error(capsys, ["linearize", "--config", "C2", "--law", "scas-c0", "--schedule", str(p),
                              "--alpha-com", "5"])
    assert "truncated" in line


SCHED_META_EDITS = [
    ("signals", ["alpha", "integrator"]),                                        # issue: a feedback signal dropped
    ("signals", ["alpha", "q", "eta1", "integrator"]),
    ("commands", ["delta_sht_cmd", "delta_cv_cmd"]),
    ("law", "scas-c1"),
    ("law", "pid"),
    ("design_config", "C2"),
    ("targets", [[-1.5, 1.5]]),
    ("interpolation", "linear"),
    ("trim_feedforward", True),
]


@pytest.mark.parametrize("key,val", SCHED_META_EDITS, ids=[f"{k}={str(v)[:20]}" for k, v in SCHED_META_EDITS])
def test_edited_schedule_metadata_refused(sched_dir, tmp_path, key, val):
    m = json.loads((sched_dir / "ok.csv.meta.json").read_text())
    m[key] = val
    p = _pair(sched_dir, tmp_path, meta=m)
    with pytest.raises(ScheduleError, match="metadata checksum mismatch|not those of law|not 'scas-c0'"):
        GainSchedule.from_csv(p, law="scas-c0")
    with pytest.raises(ScheduleError):
        GainSchedule.from_csv(p)


def _resigned(m):
    from b1ctrl.laws.schedule import _canonical, _sha256

    m["integrity"]["meta_sha256"] = _sha256(_canonical(m))
    return m


@pytest.mark.parametrize("key,val,pat", [
    ("signals", ["alpha", "integrator"], "not those of law"),
    ("commands", ["delta_cv_cmd"], "not those of law"),
    ("law", "pid", "unknown law"),
], ids=["signals", "commands", "law"])
def test_resigned_but_inconsistent_metadata_refused(sched_dir, tmp_path, key, val, pat):
    """Even with a recomputed metadata checksum, signals/commands must be the law's."""
    m = json.loads((sched_dir / "ok.csv.meta.json").read_text())
    m[key] = val
    p = _pair(sched_dir, tmp_path, meta=_resigned(m))
    with pytest.raises(ScheduleError, match=pat):
        GainSchedule.from_csv(p)


SCHED_FILE_CASES = [
    ("sidecar missing", lambda d: (d / "s.csv.meta.json").unlink(), "sidecar"),
    ("sidecar not json", lambda d: (d / "s.csv.meta.json").write_text("{oops"), "not valid JSON"),
    ("sidecar list", lambda d: (d / "s.csv.meta.json").write_text("[]"), "must be a JSON object"),
    ("sidecar deep", lambda d: (d / "s.csv.meta.json").write_text("[" * 100000), "not valid JSON|RecursionError"),
    ("csv empty", lambda d: (d / "s.csv").write_bytes(b""), "checksum|no column"),
    ("csv comment", lambda d: (d / "s.csv").write_bytes(b"# x\n" + (d / "s.csv").read_bytes()), "no longer supported"),
    ("csv byte flipped", lambda d: (d / "s.csv").write_bytes((d / "s.csv").read_bytes().replace(b"1", b"2", 1)),
     "checksum"),
    ("csv appended row", lambda d: (d / "s.csv").write_bytes((d / "s.csv").read_bytes() + b"1,2,3\n"), "checksum"),
    ("csv dir", lambda d: ((d / "s.csv").unlink(), (d / "s.csv").mkdir()), "not a regular file"),
    ("csv fifo", lambda d: ((d / "s.csv").unlink(), os.mkfifo(d / "s.csv")), "not a regular file"),
    ("csv latin1", lambda d: (d / "s.csv").write_bytes(b"\xff\xfe"), "cannot read"),
    ("no integrity", lambda d: (d / "s.csv.meta.json").write_text(json.dumps(
        {k: v for k, v in json.loads((d / "s.csv.meta.json").read_text()).items() if k != "integrity"})),
     "lacks the key 'integrity'"),
    ("schema 2", lambda d: (d / "s.csv.meta.json").write_text(json.dumps(
        {**json.loads((d / "s.csv.meta.json").read_text()), "schema": "b1ctrl-gain-schedule/2"})),
     "no longer supported"),
    ("NaN in meta", lambda d: (d / "s.csv.meta.json").write_text(
        (d / "s.csv.meta.json").read_text().replace('"integrator_eig": -1.0', '"integrator_eig": NaN')),
     "NaN|checksum"),
]


@pytest.mark.parametrize("name,edit,pat", SCHED_FILE_CASES, ids=[c[0] for c in SCHED_FILE_CASES])
def test_bad_schedule_files(sched_dir, tmp_path, name, edit, pat):
    p = _pair(sched_dir, tmp_path)
    edit(tmp_path)
    with pytest.raises(ScheduleError, match=pat) as ei:
        GainSchedule.from_csv(p, law="scas-c0")
    assert "\n" not in str(ei.value)


def test_schedule_passed_as_sidecar(sched_dir):
    with pytest.raises(ScheduleError, match="sidecar"):
        GainSchedule.from_csv(sched_dir / "ok.csv.meta.json")


def test_schedule_used_with_other_law(sched_dir, capsys):
    line = cli_error(capsys, ["simulate", "--config", "C1", "--law", "scas-c1", "--schedule", str(sched_dir / "ok.csv"),
                              "--alpha-com", "5", "--t-end", "1"])
    assert "for law 'scas-c0', not 'scas-c1'" in line


def test_schedule_round_trip_and_pandas(sched_dir):
    import pandas as pd

    df = pd.read_csv(sched_dir / "ok.csv")                 # no options needed
    back = GainSchedule.from_csv(sched_dir / "ok.csv", law="scas-c0")
    np.testing.assert_array_equal(df["alpha_com_deg"].to_numpy(), back.alpha_com_deg)
    assert back.alpha_com_deg.size == 16


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_hypothesis_corrupt_schedule_bytes(sched_dir, tmp_path, data):
    """Any change of the CSV bytes (cut, inserted, replaced) is a ScheduleError."""
    raw = (sched_dir / "ok.csv").read_bytes()
    i = data.draw(st.integers(0, len(raw) - 1))
    how = data.draw(st.sampled_from(["cut", "insert", "replace", "delete"]))
    if how == "cut":
        body = raw[:i]
    else:
        b = data.draw(st.binary(min_size=1, max_size=4))
        if how == "insert":
            body = raw[:i] + b + raw[i:]
        elif how == "replace":
            body = raw[:i] + b + raw[i + len(b):]
        else:
            body = raw[:i] + raw[i + len(b):]
    if body == raw:
        return
    p = _pair(sched_dir, tmp_path, body=body)
    with pytest.raises(ScheduleError):
        GainSchedule.from_csv(p, law="scas-c0")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(key=st.sampled_from(["law", "signals", "commands", "targets", "trim_states", "integrity", "schema",
                            "design_config", "trim_feedforward"]),
       val=st.one_of(st.none(), st.integers(), st.text(max_size=8), st.lists(st.text(max_size=5), max_size=4),
                     st.dictionaries(st.text(max_size=4), st.integers(), max_size=3)))
def test_hypothesis_corrupt_schedule_meta(sched_dir, tmp_path, key, val):
    """Any metadata value replaced by junk (re-signed or not): a ScheduleError, never another exception."""
    m = json.loads((sched_dir / "ok.csv.meta.json").read_text())
    m[key] = val
    for meta in (m, _resigned(json.loads(json.dumps(m))) if isinstance(m.get("integrity"), dict) else m):
        p = _pair(sched_dir, tmp_path, meta=meta)
        with pytest.raises(ScheduleError):
            GainSchedule.from_csv(p, law="scas-c0")


# ---- 8. library API: one error family, shapes and types -----------------------------------------
@pytest.fixture(scope="module")
def c0():
    return b1ctrl.aircraft("C0")


@pytest.fixture(scope="module")
def c1():
    return b1ctrl.aircraft("C1")


def _api_cases():
    ac0 = lambda: b1ctrl.aircraft("C0")                                      # noqa: E731
    ac1 = lambda: b1ctrl.aircraft("C1")                                      # noqa: E731
    from b1ctrl import continuation as cn
    from b1ctrl.analysis.simulation import Ramp, parse_perturb, simulate
    from b1ctrl.laws import ea, get_law

    def f2(x, p):
        return np.array([x[0] - p, -x[1]])

    cases = {
        "aircraft config int": lambda: b1ctrl.aircraft(5),
        "aircraft config C3": lambda: b1ctrl.aircraft("C3"),
        "aircraft config list": lambda: b1ctrl.aircraft(["C0"]),
        "aircraft stiffness str": lambda: b1ctrl.aircraft("C1", stiffness="0.5"),
        "aircraft stiffness bool": lambda: b1ctrl.aircraft("C1", stiffness=True),
        "aircraft stiffness nan": lambda: b1ctrl.aircraft("C1", stiffness=float("nan")),
        "aircraft stiffness negative": lambda: b1ctrl.aircraft("C1", stiffness=-1.0),
        "aircraft stiffness zero": lambda: b1ctrl.aircraft("C1", stiffness=0.0),
        "aircraft stiffness huge": lambda: b1ctrl.aircraft("C1", stiffness=1e9),
        "aircraft stiffness with C0": lambda: b1ctrl.aircraft("C0", stiffness=0.5),       # issue
        "aircraft stiffness with C2": lambda: b1ctrl.aircraft("C2", stiffness=0.5),
        "aircraft thrust str": lambda: b1ctrl.aircraft("C0", thrust_moment_Nm="1"),
        "aircraft data missing": lambda: b1ctrl.aircraft("C0", data="/nonexistent"),
        "rhs scalar x": lambda: ac0().rhs(1.0, [0, 0]),
        "rhs short x": lambda: ac0().rhs([0.1], [0, 0]),
        "rhs 3-D x": lambda: ac0().rhs(np.zeros((2, 2, 2)), [0, 0]),
        "rhs string x": lambda: ac0().rhs(["a", "b"], [0, 0]),
        "rhs scalar u": lambda: ac0().rhs([0.1, 0.0], 0.0),
        "rhs long u": lambda: ac0().rhs([0.1, 0.0], [0, 0, 0]),
        "rhs column mismatch": lambda: ac0().rhs(np.zeros((2, 3)), np.zeros((2, 4))),
        "rhs 2-D u with 1-D x": lambda: ac0().rhs(np.zeros(2), np.zeros((2, 3))),
        "jacobian scalar": lambda: ac0().jacobian(0.1, [0, 0]),
        "jacobian C1 with C0 state": lambda: ac1().jacobian([0.1, 0.0], [0, 0]),
        "coefficients wrong": lambda: ac0().coefficients(None, [0, 0]),
        "trim alpha str": lambda: ac0().trim(alpha_deg="five"),
        "trim alpha nan": lambda: ac0().trim(alpha_deg=float("nan")),
        "trim alpha 1e5": lambda: ac0().trim(alpha_deg=1e5),
        "trim alpha -1e5": lambda: ac0().trim(alpha_deg=-1e5),
        "trim both": lambda: ac0().trim(alpha_deg=1, delta_sht_deg=-7),
        "trim neither": lambda: ac0().trim(),
        "trim max_iter 0": lambda: ac0().trim(alpha_deg=1, max_iter=0),
        "trim max_iter float": lambda: ac0().trim(alpha_deg=1, max_iter=2.5),
        "trim tol negative": lambda: ac0().trim(alpha_deg=1, tol=-1),
        "trim no solution": lambda: ac0().trim(delta_sht_deg=80.0),
        "trim no-extrapolate": lambda: b1ctrl.aircraft("C0", extrapolate=False).trim(alpha_deg=30),
        "linearize other config": lambda: ac1().linearize(ac0().trim(alpha_deg=5)),              # issue
        "linearize C0 with C1 trim": lambda: ac0().linearize(ac1().trim(alpha_deg=5)),
        "linearize C1x0.5 with C1 trim": lambda: b1ctrl.aircraft("C1", stiffness=0.5).linearize(
            ac1().trim(alpha_deg=5)),
        "linearize string": lambda: ac0().linearize("trim"),
        "linearize tuple shapes": lambda: ac0().linearize((np.zeros(3), np.zeros(2))),
        "linearize tuple 2-D": lambda: ac0().linearize((np.zeros((2, 2)), np.zeros((2, 2)))),
        "linearize nan": lambda: ac0().linearize((np.array([np.nan, 0]), np.zeros(2))),
        "linearize outputs": lambda: ac0().linearize(ac0().trim(alpha_deg=5), outputs=["q"]),
        "law unknown": lambda: get_law("pid"),
        "closed loop unknown law": lambda: closed_loop(ac0(), "lqr"),
        "closed loop bad schedule": lambda: closed_loop(ac0(), "scas-c0", 5),
        "closed loop scas-c1 on C0": lambda: closed_loop(ac0(), "scas-c1", "on-the-fly"),
        "closed loop rhs scalar": lambda: closed_loop(ac0(), "scas-c0", "on-the-fly").rhs(0.1, 0.0),
        "closed loop rhs short": lambda: closed_loop(ac0(), "scas-c0", "on-the-fly").rhs(np.zeros(2), 0.0),
        "closed loop linearize nan": lambda: closed_loop(ac0(), "scas-c0", "on-the-fly").linearize(float("nan")),
        "closed loop schedule missing": lambda: closed_loop(ac0(), "scas-c0", "/nonexistent.csv"),
        "default_grid reversed": lambda: default_grid(5, 1, 0.5),
        "design point positive eig": lambda: b1ctrl.laws.design_point(ac0(), "scas-c0", 0.0, integrator_eig=0.5),
        "ea shapes": lambda: ea.assign(np.zeros((2, 3)), np.zeros((2, 1)), [-1, -2]),
        "ea too many targets": lambda: ea.assign(np.eye(2), np.ones((2, 1)), [-1, -2, -3]),
        "ea nan": lambda: ea.assign(np.array([[np.nan, 1], [0, 1]]), np.ones((2, 1)), [-1, -2]),
        "simulate t_end negative": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                                    alpha_com_deg=5, t_end=-1),
        "simulate t_end huge": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                                alpha_com_deg=5, t_end=1e12),
        "simulate rtol zero": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                               alpha_com_deg=5, t_end=1, rtol=0),
        "simulate atol str": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                              alpha_com_deg=5, t_end=1, atol="tiny"),
        "simulate x0 shape": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                              alpha_com_deg=5, t_end=1, x0=np.zeros(3)),
        "simulate x0 absurd": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                               alpha_com_deg=5, t_end=1, x0=[1e300, 0, 0, 0]),
        "simulate method": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                            alpha_com_deg=5, t_end=1, method="Euler"),
        "simulate both commands": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                                   alpha_com_deg=5, ramp=Ramp(1, 2, 0.1), t_end=1),
        "simulate ramp type": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"), ramp="1:2:3"),
        "simulate max_steps float": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                                     alpha_com_deg=5, t_end=1, max_steps=1.5),
        "simulate perturb unknown": lambda: simulate(closed_loop(ac0(), "scas-c0", "on-the-fly"),
                                                     alpha_com_deg=5, t_end=1, perturb={"beta": 1.0}),
        "ramp parse": lambda: Ramp.parse("1:2"),
        "perturb parse": lambda: parse_perturb(["q=abc"], ["alpha", "q"]),
        "schedule from dir": lambda: GainSchedule.from_csv("/"),
        "schedule none": lambda: GainSchedule.from_csv("/nonexistent.csv"),
        "continuation bad x0": lambda: cn.equilibria(f2, [0.0], 0.0, p_min=-1, p_max=1),
        "continuation bad range": lambda: cn.equilibria(f2, [0.0, 0.0], 0.0, p_min=1, p_max=-1),
        "continuation nan": lambda: cn.equilibria(f2, [np.nan, 0.0], 0.0, p_min=-1, p_max=1),
        "read_json missing": lambda: read_json("/nonexistent.json"),
        "modes non-square": lambda: b1ctrl.linear.modes(np.zeros((2, 3))),
        "modes nan": lambda: b1ctrl.linear.modes(np.array([[np.nan, 0], [0, 1.0]])),
        "modes names": lambda: b1ctrl.linear.modes(np.eye(2), states=["a"]),
        "modes string": lambda: b1ctrl.linear.modes("A"),
        "root_locus unknown input": lambda: b1ctrl.linear.root_locus(ac0().linearize(ac0().trim(alpha_deg=1)),
                                                                     "thrust", "q", [0, 1]),
        "root_locus unknown output": lambda: b1ctrl.linear.root_locus(ac0().linearize(ac0().trim(alpha_deg=1)),
                                                                      "delta_sht", "theta", [0, 1]),
        "root_locus huge gains": lambda: b1ctrl.linear.root_locus(ac0().linearize(ac0().trim(alpha_deg=1)),
                                                                  "delta_sht", "q", np.zeros(10**6)),
        "root_locus 2-D gains": lambda: b1ctrl.linear.root_locus(ac0().linearize(ac0().trim(alpha_deg=1)),
                                                                 "delta_sht", "q", np.zeros((2, 2))),
        "root_locus not a system": lambda: b1ctrl.linear.root_locus(np.eye(2), "delta_sht", "q", [0, 1]),
        "migration huge": lambda: b1ctrl.linear.eigenvalue_migration(ac0(), np.zeros(10**6)),
        "migration nan": lambda: b1ctrl.linear.eigenvalue_migration(ac0(), [0.0, np.nan]),
        "read_json dir": lambda: read_json("/"),
    }
    return cases


API_CASES = _api_cases()


@pytest.mark.parametrize("name", list(API_CASES))
def test_library_errors_are_b1ctrl_errors(name):
    with pytest.raises(B1ctrlError) as ei:
        API_CASES[name]()
    assert str(ei.value) and "\n" not in str(ei.value).strip()


def test_error_family():
    from b1ctrl.continuation import ContinuationError
    from b1ctrl.laws.ea import EAError

    assert issubclass(ContinuationError, B1ctrlError) and issubclass(EAError, B1ctrlError)   # issue
    for cls in (DataError, InputError, ScheduleError, b1ctrl.TrimError, b1ctrl.LimitError):
        assert issubclass(cls, B1ctrlError)


def test_simulation_guards_keep_partial_results(capsys, tmp_path):
    from b1ctrl.analysis.simulation import simulate

    cl = closed_loop(b1ctrl.aircraft("C0"), "scas-c0", "on-the-fly")
    r = simulate(cl, alpha_com_deg=5.0, t_end=100.0, perturb={"alpha": 0.01}, max_steps=50)
    assert r.status == -2 and not r.success and "step guard" in r.message and 0 < r.t.size and r.t[-1] < 100
    assert r.steps == 50 and r.x.shape == (4, r.t.size) and len(r.to_pandas()) == r.t.size
    r = simulate(cl, alpha_com_deg=5.0, t_end=1e5, perturb={"alpha": 0.01}, max_step=1e-3, max_wall_s=0.2)
    assert r.status == -2 and "wall-clock guard" in r.message
    csv = tmp_path / "h.csv"
    line = cli_error(capsys, ["simulate", "--law", "scas-c0", "--alpha-com", "5", "--t-end", "100000", "--method", "RK45", "--perturb",
                              "alpha=1", "--max-steps", "1000", "--csv", str(csv)])
    assert "step guard" in line and "written to" in line and csv.stat().st_size > 0


# ---- 9. files: modes, devices, links, temporary files -------------------------------------------
@pytest.mark.parametrize("umask,mode", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_write_atomic_honours_umask(tmp_path, umask, mode):                         # issue
    old = os.umask(umask)
    try:
        p = write_atomic(tmp_path / "f.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE(p.stat().st_mode) == mode


def test_write_atomic_keeps_existing_mode_and_links(tmp_path):
    p = tmp_path / "f.txt"
    p.write_text("old")
    p.chmod(0o640)
    write_atomic(p, "new")
    assert p.read_text() == "new" and stat.S_IMODE(p.stat().st_mode) == 0o640
    link = tmp_path / "link.txt"
    link.symlink_to(p)
    write_atomic(link, "via link")
    assert link.is_symlink() and p.read_text() == "via link"


def test_write_atomic_refuses_non_regular(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for target in (fifo, tmp_path):
        with pytest.raises(OSError) as ei:
            write_atomic(target, "x")
        assert ei.value.filename == str(target)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    with pytest.raises(OSError):
        check_output_path(fifo)


def test_write_atomic_errors_name_the_target(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        if os.access(ro, os.W_OK):   # running as root: permissions are not enforced
            pytest.skip("root ignores directory permissions")
        with pytest.raises(OSError) as ei:
            write_atomic(ro / "out.csv", "x")
        assert ei.value.filename == str(ro / "out.csv") and ".tmp" not in str(ei.value)
    finally:
        ro.chmod(0o700)


def test_stale_temp_files_of_dead_writers_are_cleaned(tmp_path):                  # issue
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmp_path / f".out.csv.{dead.pid}.abc123.tmp"
    stale.write_text("half")
    alive = tmp_path / f".out.csv.{os.getppid()}.def456.tmp"       # a live writer's file is left alone
    alive.write_text("busy")
    other = tmp_path / f".other.csv.{dead.pid}.x.tmp"              # another target's file too
    other.write_text("x")
    write_atomic(tmp_path / "out.csv", "ok")
    assert not stale.exists() and alive.exists() and other.exists()
    assert (tmp_path / "out.csv").read_text() == "ok"


def test_keyboard_interrupt_removes_temp(tmp_path, monkeypatch):
    def boom(fd):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(KeyboardInterrupt):
        write_atomic(tmp_path / "x.csv", "data")
    assert list(tmp_path.iterdir()) == []


def _proc_env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def test_sigterm_removes_temp_file(tmp_path):                                       # issue (real process)
    code = ("import os, sys, time\n"
            "os.fsync = lambda fd: time.sleep(60)\n"           # hold the write open so the signal lands in it
            "from b1ctrl.cli import main\n"
            f"sys.exit(main(['migration', '--n', '2', '--csv', {str(tmp_path / 'out.csv')!r}]))\n")
    p = subprocess.Popen([sys.executable, "-c", code], env=_proc_env(), stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while not list(tmp_path.glob(".out.csv.*.tmp")):
        assert time.time() < deadline and p.poll() is None, "writer never started"
        time.sleep(0.05)
    p.send_signal(signal.SIGTERM)
    rc = p.wait(timeout=30)
    err = p.stderr.read()
    assert rc == 143 and err.strip() == "b1ctrl: terminated"
    assert list(tmp_path.iterdir()) == []


def test_closed_pipe_ends_quietly():                                                # issue (real process)
    p = subprocess.Popen([sys.executable, "-m", "b1ctrl", "migration", "--n", "200", "--json"], env=_proc_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    p.stdout.close()                                  # the reader is gone before the first line
    rc = p.wait(timeout=120)
    err = p.stderr.read().decode()
    assert rc == 0 and err == "", err


def test_numerical_warnings_become_one_note(capsys, monkeypatch):
    import warnings

    climain = sys.modules["b1ctrl.cli.main"]

    def noisy(args):
        for i in range(3):
            warnings.warn(f"overflow encountered in exp ({i})", RuntimeWarning, stacklevel=1)
        print("done")

    monkeypatch.setattr(climain, "cmd_folds", noisy)
    assert main(["folds"]) == 0
    out, err = capsys.readouterr()
    assert out == "done\n"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("b1ctrl: note: numerical warning") and "2 more" in lines[0]
