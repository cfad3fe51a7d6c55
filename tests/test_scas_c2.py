"""SCAS-C2: the SCAS-C1 structure designed on C2 (paper Sec. V.D / Conclusions)."""
import numpy as np
import pytest

import b1ctrl
from b1ctrl.cli import main
from b1ctrl.laws import FLEX_TARGETS_C2, GainSchedule, closed_loop, design_schedule, get_law
from b1ctrl.linear import modes
from b1ctrl.linear.hq import hq_table


@pytest.fixture(scope="module")
def sched():
    return design_schedule("scas-c2", b1ctrl.aircraft("C2"), np.arange(-10.0, 20.001, 1.0))


def test_elastic_targets_are_c2_cruise_modes_with_a_damping_floor():
    ac = b1ctrl.aircraft("C2")
    m = modes(ac.linearize(ac.trim(alpha_deg=1.15)))
    el = m[m["name"].str.startswith("elastic")].sort_values("name")
    wn = el["wn"].to_numpy()
    tw = np.abs(np.array(FLEX_TARGETS_C2))
    # frequencies of the open-loop C2 modes kept (to the rounding of the documented targets)
    np.testing.assert_allclose(tw, wn, rtol=1e-2)
    zt = -np.array(FLEX_TARGETS_C2).real / tw
    assert np.all(zt >= np.minimum(el["zeta"].to_numpy(), 0.05) - 1e-3)
    assert get_law("scas-c2").design_config == "C2"


def test_scas_c2_level1_damping_on_c2_and_assigned_eigenvalues(sched):
    assert sched.design_config == "C2"
    assert float(np.max(sched.max_eig_rel_err)) < 1e-8
    cl = closed_loop(b1ctrl.aircraft("C2"), "scas-c2", sched)
    # between the breakpoints too (interpolated gains)
    h = hq_table(cl, np.arange(-10.0, 20.001, 0.5))
    assert (h["level_zeta"] == 1).all()
    assert (h["sp_kind"] == "complex").all()
    for a in (-10.0, 2.5, 17.5):
        assert np.max(np.linalg.eigvals(cl.linearize(a).A).real) < 0


def test_schedule_cli_scas_c2(tmp_path, capsys):
    out = tmp_path / "c2.csv"
    assert main(["schedule", "--law", "scas-c2", "--design", "C2", "--step", "5", "--out", str(out), "--json"]) == 0
    s = GainSchedule.from_csv(out, law="scas-c2")
    assert s.design_config == "C2" and s.alpha_com_deg[0] == -10 and s.alpha_com_deg[-1] == 20
    # flown through the file like any other schedule
    assert main(["modes", "--config", "C2", "--law", "scas-c2", "--schedule", str(out), "--alpha-com", "5",
                 "--json"]) == 0
