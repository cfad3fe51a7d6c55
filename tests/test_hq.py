"""Handling qualities (b1ctrl.linear.hq): short-period identification and MIL-F-8785C levels."""
import math

import numpy as np
import pytest

import b1ctrl
from b1ctrl.errors import InputError
from b1ctrl.laws import closed_loop
from b1ctrl.linear.hq import hq_table, sp_levels, track_short_period


def test_c2_scas_c1_short_period_is_the_complex_pair_not_the_real_root():
    cl = closed_loop(b1ctrl.aircraft("C2"), "scas-c1")
    h = hq_table(cl, np.arange(-10.0, 20.001, 2.0))
    r = h[h["alpha_com_deg"] == 0.0].iloc[0]
    assert r["sp_kind"] == "complex"
    # shipped data (studies/calibrate_joint.py): C2 + SCAS-C1 short period at alpha_com 0; it is an eigenvalue
    # of the closed loop's StateSpace model
    assert r["sp_real"] == pytest.approx(-1.213, abs=2e-3)
    assert r["sp_imag"] == pytest.approx(1.760, abs=2e-3)
    lam = np.linalg.eigvals(np.asarray(cl.linearize(0.0).A))
    assert np.min(np.abs(lam - complex(r["sp_real"], r["sp_imag"]))) < 1e-9
    # the tracked pair is the same mode along the sweep (subspace MAC close to 1)
    assert h["sp_mac"].min() > 0.9
    assert set(h.columns) >= {"alpha_com_deg", "sp_wn_radps", "sp_zeta", "cap", "level", "limiting_criterion"}


def test_tracking_follows_a_pair_that_splits_on_the_real_axis():
    # a 2-state short period whose pair goes real, next to a faster real "actuator" root
    A_list = []
    for c in np.linspace(-1.0, 0.8, 19):
        A_list.append(np.array([[-1.0, 1.0, 0.0], [-1.0 + 2.0 * c, -1.0, 0.1], [0.0, 0.0, -1.05]]))
    sp = track_short_period(A_list, ["alpha", "q", "delta_sht"])
    assert sp["sp_kind"].iloc[0] == "complex"
    assert sp["sp_kind"].iloc[-1] == "real pair"
    last = sp.iloc[-1]
    ref = np.sort(np.linalg.eigvals(A_list[-1][:2, :2]).real)
    # the pair of the (alpha, q) block, not the -1.05 root
    assert sorted([last["sp_real"], last["sp_real2"]]) == pytest.approx(list(ref), abs=1e-6)
    assert last["sp_zeta"] >= 1.0


@pytest.mark.parametrize("zeta, wn, na, cat, level, lim", [
    (0.70, 2.12, 3.0, "A", 1, "zeta_sp"),          # Table 4 target, CAP 1.50
    (0.30, 2.12, 3.0, "A", 2, "zeta_sp"),
    (0.30, 2.12, 3.0, "B", 1, "zeta_sp"),          # Category B allows 0.30
    (0.70, 0.8, 3.0, "A", 2, "CAP"),               # CAP 0.213 (L2) and wn below 1.0 (L2): CAP closer
    (0.70, 0.8, 0.3, "C", 1, "wn_sp"),             # Class III Cat. C floor 0.7 (closest), CAP 2.13
    (0.10, 2.12, 3.0, "A", 4, "zeta_sp"),
    (0.70, 6.0, 3.0, "A", 3, "CAP"),               # CAP 12 > 10
])
def test_mil_f_8785c_levels(zeta, wn, na, cat, level, lim):
    r = sp_levels(zeta, wn, na, cat, "III")
    assert r["level"] == level
    assert r["limiting_criterion"] == lim
    assert r["cap"] == pytest.approx(wn ** 2 / na)


def test_category_and_class_are_checked():
    with pytest.raises(InputError):
        sp_levels(0.7, 2.0, 3.0, "D")
    with pytest.raises(InputError):
        sp_levels(0.7, 2.0, 3.0, "A", "V")
    assert math.isnan(sp_levels(0.7, 2.0, -1.0)["cap"])
