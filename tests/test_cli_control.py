"""CLI: b1ctrl margins, b1ctrl hq, --law scas-c2 (JSON contract, null for non-finite, exit status 2)."""
import json
import math

import numpy as np
import pytest

import b1ctrl
from b1ctrl.cli import main
from b1ctrl.cli.control import json_clean
from b1ctrl.laws import closed_loop
from b1ctrl.linear.hq import hq_table


def test_margins_json_contract(capsys, tmp_path):
    png = tmp_path / "m.png"
    assert main(["margins", "--config", "C1", "--law", "scas-c0", "--alpha-com", "5", "--json",
                 "--plot", str(png)]) == 0
    raw = capsys.readouterr().out
    assert "NaN" not in raw and "Infinity" not in raw
    d = json.loads(raw)
    keys = {"break", "gain_margin_db", "phase_margin_deg", "delay_margin_s", "gain_crossover_radps",
            "phase_crossover_radps"}
    assert [lp["break"] for lp in d["loops"]] == ["delta_sht", "alpha", "q"]
    assert all(keys <= set(lp) for lp in d["loops"])
    assert {"alpha", "gain_db", "phase_deg"} <= set(d["disk_margin"])
    assert d["closed_loop_stable"] is True
    assert png.stat().st_size > 10000


def test_margins_two_effectors_sensor_breaks_null_for_no_crossing(capsys):
    assert main(["margins", "--config", "C1", "--law", "scas-c1", "--alpha-com", "5", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    inputs = [lp["break"] for lp in d["loops"] if lp["at"] == "input"]
    assert inputs == ["delta_sht", "delta_cv"]
    # some elastic-sensor loops never cross 0 dB: their phase margin is null, not NaN/inf
    assert any(lp["phase_margin_deg"] is None for lp in d["loops"])
    assert 0 < d["disk_margin"]["alpha"] < 2


def test_hq_json_rows(capsys):
    assert main(["hq", "--config", "C2", "--law", "scas-c1", "--category", "B", "--class", "III", "--step", "5",
                 "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    rows = d["rows"]
    assert [r["alpha_com_deg"] for r in rows] == [-10, -5, 0, 5, 10, 15, 20]
    r0 = next(r for r in rows if r["alpha_com_deg"] == 0)
    # the same short period as the library's table (tests/test_hq.py pins its value)
    h = hq_table(closed_loop(b1ctrl.aircraft("C2"), "scas-c1"), np.array([0.0]))
    assert r0["sp_real"] == pytest.approx(float(h["sp_real"].iloc[0]), abs=1e-9)
    assert r0["sp_imag"] == pytest.approx(float(h["sp_imag"].iloc[0]), abs=1e-9)
    assert {"sp_wn_radps", "sp_zeta", "cap", "level", "limiting_criterion"} <= set(r0)
    assert d["category"] == "B"


@pytest.mark.parametrize("argv", [
    ["hq", "--config", "C2", "--law", "scas-c1", "--category", "D"],
    ["margins", "--config", "C1", "--law", "scas-c9", "--alpha-com", "5"],
    ["margins", "--config", "C1", "--law", "scas-c0", "--alpha-com", "nan"],
    ["margins", "--config", "C0", "--law", "scas-c1", "--alpha-com", "5"],
    ["margins", "--config", "C1", "--law", "scas-c0", "--alpha-com", "5", "--plot", "m.txt"],
])
def test_bad_input_exit_2(argv, capsys):
    try:
        code = main(argv)             # library errors: one line, status 2
    except SystemExit as e:           # argparse errors
        code = e.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("b1ctrl: error:")


def test_json_clean():
    assert json_clean({"a": [1.0, math.nan, math.inf], "b": True}) == {"a": [1.0, None, None], "b": True}
