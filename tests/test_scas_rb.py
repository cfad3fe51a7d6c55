"""SCAS-RB (robust to the stiffness family) and the control-law comparison study."""
import math

import numpy as np
import pytest

import b1ctrl
from b1ctrl.laws import closed_loop, design_schedule, get_law
from b1ctrl.linear.hq import hq_table
from b1ctrl.paper.control_laws_comparison import flexibility_margin


@pytest.fixture(scope="module")
def rb():
    # 0.5-deg breakpoints (production: 0.25): gains interpolated across 2.5 deg miss the change of static
    # stability at C1's fold 1 (4.7 deg) and leave a real root of +0.004 1/s at 3.75 deg
    law = get_law("scas-rb")
    return design_schedule(law, b1ctrl.aircraft("C1", stiffness=law.design_stiffness),
                           np.arange(-10.0, 20.001, 0.5))


def test_rb_design_model_is_the_documented_stiffness(rb):
    assert rb.design_config == f"C1x{get_law('scas-rb').design_stiffness:g}"
    assert float(np.max(rb.max_eig_rel_err)) < 1e-8


@pytest.mark.parametrize("k", [0.4, 0.7, 1.0])
def test_rb_stable_and_level1_damping_across_the_family(rb, k):
    cl = closed_loop(b1ctrl.aircraft("C1", stiffness=k), "scas-rb", rb)
    h = hq_table(cl, np.arange(-10.0, 20.001, 2.5))
    bad = h[h["level_zeta"] != 1]
    if k < 1.0:
        assert bad.empty
    else:
        # on C1 itself the short period splits into an overdamped real pair at 2.5 deg (zeta > 2: Level 3
        # by its upper bound), between the splits of Fig. 7 (docs/control_laws.md, SCAS-RB)
        assert bad["alpha_com_deg"].tolist() == [2.5] and (bad["sp_kind"] == "real pair").all()
        assert (bad["sp_zeta"] > 2.0).all()
    for a in (-10.0, 3.75, 16.25):
        assert np.max(np.linalg.eigvals(cl.linearize(a).A).real) < 0


def test_rb_flexibility_no_instability_and_continuation_confirms(rb):
    fm = flexibility_margin("scas-rb", rb, k_scan=[1.0, 0.7, 0.4], k_check=(0.4,))
    assert fm["status"] == "no instability" and math.isnan(fm["k_margin"])
    assert fm["continuation_check"] == "k=0.4: 0 HB/LP, all stable"


@pytest.mark.slow
def test_scas_c0_flexibility_margin_by_hopf_curve():
    s = design_schedule("scas-c0", b1ctrl.aircraft("C0"))
    fm = flexibility_margin("scas-c0", s, k_scan=[0.7, 0.6])
    # the README value of the flexibility-margin study (same Hopf curve, different start)
    assert fm["k_margin"] == pytest.approx(0.8910, abs=2e-3)
    assert fm["curve"] is not None and len(fm["curve"]) > 10
