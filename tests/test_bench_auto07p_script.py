"""studies/bench_auto07p.py without AUTO: the user-function timing and its result files.

The benchmark itself (AUTO against b1ctrl) is not a test; these check the script's plumbing on
b1ctrl's side alone, on the cheapest demo. The files are written by ``b1ctrl.fileio.write_atomic``
(tested in test_adversarial.py).
"""
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "studies"))

bench = pytest.importorskip("bench_auto07p")


def test_user_time_is_measured_and_the_wrappers_are_removed(tmp_path):
    before = {name: getattr(bench, name) for name in bench._RHS_FACTORIES}
    out = tmp_path / "bench.json"
    md = tmp_path / "bench.md"
    assert bench.main(["--b1ctrl-only", "--demos", "lrz", "--repeat", "1", "--user-time",
                       "--json", str(out), "--markdown", str(md)]) == 0
    (row,) = json.loads(out.read_text())
    assert row["demo"] == "lrz" and row["b1ctrl_message"] == ""
    # the demo calls its numpy right-hand side hundreds of times, and spends a fraction of
    # b1ctrl's time there
    assert row["b1ctrl_user_calls"] > 100
    assert 0.0 < row["b1ctrl_user_seconds"] < row["b1ctrl_seconds"] * 1.5
    assert "in the demo's f/jac" in md.read_text()
    # the timing wrappers are gone after the pass, and no temporary file is left behind
    assert {name: getattr(bench, name) for name in bench._RHS_FACTORIES} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bench.json", "bench.md"]
