"""Loop margins (b1ctrl.linear.margins): plant/controller split, single-loop and disk margins."""
import math

import control
import numpy as np
import pytest

import b1ctrl
from b1ctrl.laws import closed_loop
from b1ctrl.linear.margins import loop_frd, loop_margins, loop_model, single_loop_margins


@pytest.fixture(scope="module")
def c1_c0():
    return closed_loop(b1ctrl.aircraft("C1"), "scas-c0")


@pytest.fixture(scope="module")
def c2_c1():
    return closed_loop(b1ctrl.aircraft("C2"), "scas-c1")


@pytest.mark.parametrize("alpha_com", [-5.0, 5.0, 16.0])
def test_reclosed_loop_matches_closed_loop_linearization(c1_c0, c2_c1, alpha_com):
    for cl in (c1_c0, c2_c1):
        lm = loop_model(cl, alpha_com)
        ref = np.linalg.eigvals(np.asarray(cl.linearize(alpha_com).A))
        got = lm.closed_loop_eig
        # every eigenvalue of feedback(G, D) has a partner in the closed-loop linearization
        d = np.abs(got[:, None] - ref[None, :]).min(axis=1)
        assert got.size == ref.size == cl.n
        assert np.max(d / np.maximum(1.0, np.abs(got))) < 1e-9


def test_margins_agree_with_polynomial_path_on_known_loop():
    # L = 2 / (s (s+1) (s+2)): GM = 3 at w = sqrt 2 (exact), PM from python-control's polynomial path
    L = control.tf([2.0], [1.0, 3.0, 2.0, 0.0])
    w = np.logspace(-2, 2, 2000)
    m = single_loop_margins(control.FrequencyResponseData(L, w, smooth=True))
    gm, pm, _, wpc, wgc, _ = control.stability_margins(L, method="poly")
    assert m["gain_margin_db"] == pytest.approx(20 * math.log10(3.0), abs=1e-3)
    assert m["phase_crossover_radps"] == pytest.approx(math.sqrt(2.0), rel=1e-4)
    assert m["phase_margin_deg"] == pytest.approx(pm, abs=1e-2)
    assert m["gain_crossover_radps"] == pytest.approx(wgc, rel=1e-4)
    # the delay margin puts the Nyquist curve on -1 at the gain crossover
    tau, wc = m["delay_margin_s"], m["gain_crossover_radps"]
    h = complex(L(1j * wc)) * np.exp(-1j * wc * tau)
    assert abs(h + 1.0) < 1e-3


def test_exact_refinement_matches_polynomial_path_tighter_than_the_spline():
    # L = 2 / (s (s+1) (s+2)) on a coarse grid: refining on the exact response gives the exact
    # crossings; refining on the FRD's spline (python-control's way) is only as good as the spline
    L = control.tf([2.0], [1.0, 3.0, 2.0, 0.0])
    w = np.logspace(-2, 2, 60)
    frd = control.FrequencyResponseData(L, w, smooth=True)
    exact = single_loop_margins(frd, response=lambda om: np.asarray(L(1j * np.asarray(om)), complex).reshape(-1))
    _, pm, _, _, wgc, _ = control.stability_margins(L, method="poly")
    assert exact["phase_crossover_radps"] == pytest.approx(math.sqrt(2.0), rel=1e-10)
    assert exact["gain_margin_db"] == pytest.approx(20 * math.log10(3.0), abs=1e-9)
    assert exact["gain_crossover_radps"] == pytest.approx(float(np.atleast_1d(wgc)[0]), rel=1e-9)
    assert exact["phase_margin_deg"] == pytest.approx(float(np.atleast_1d(pm)[0]), abs=1e-7)
    # the FRD path of python-control and ours without a response agree (same spline, same brackets)
    gm_c, pm_c, _, wpc_c, wgc_c, _ = control.stability_margins(frd, returnall=True)
    spline = single_loop_margins(frd)
    assert spline["phase_margin_deg"] == pytest.approx(float(np.atleast_1d(pm_c)[0]), abs=1e-9)
    assert spline["gain_margin_db"] == pytest.approx(20 * math.log10(float(np.atleast_1d(gm_c)[0])), abs=1e-9)


def _eig_with_gain(lm, j, g):
    S = np.ones(lm.D.noutputs)
    S[j] = g
    Dg = control.ss(lm.D.A, lm.D.B, np.diag(S) @ lm.D.C, np.diag(S) @ lm.D.D)
    return np.linalg.eigvals(np.asarray(control.feedback(lm.G, Dg, sign=-1).A))


@pytest.mark.parametrize("cfg_law, j", [(("C1", "scas-c0"), 0), (("C2", "scas-c1"), 0), (("C2", "scas-c1"), 1)])
def test_gain_margin_is_where_stability_is_lost(cfg_law, j, c1_c0, c2_c1):
    cl = c1_c0 if cfg_law[1] == "scas-c0" else c2_c1
    lm = loop_model(cl, 5.0)
    assert lm.stable
    m = single_loop_margins(list(loop_frd(lm, "input", "closed").values())[j])
    g = 10 ** (m["gain_margin_db"] / 20)
    # just inside the margin the loop is stable, just beyond it it is not
    inside = g ** 0.98
    beyond = g ** 1.02
    assert np.max(_eig_with_gain(lm, j, inside).real) < 0
    assert np.max(_eig_with_gain(lm, j, beyond).real) > 0


def test_disk_margin_siso_is_two_over_peak_of_s_minus_t(c1_c0):
    r = loop_margins(c1_c0, 5.0, at=("input",))
    lm = loop_model(c1_c0, 5.0)
    w = lm.frequency_grid()
    L = list(loop_frd(lm, "input", "open", w).values())[0]
    Lj = np.asarray(L.complex).reshape(-1)
    S = 1 / (1 + Lj)
    alpha = 2.0 / np.max(np.abs(S - (1 - S)))
    d = r["disk_margin"]
    assert d["alpha"] == pytest.approx(alpha, rel=1e-6)
    assert d["gain_db"] == pytest.approx(20 * math.log10((2 + alpha) / (2 - alpha)), rel=1e-9)
    assert d["phase_deg"] == pytest.approx(math.degrees(2 * math.atan(alpha / 2)), rel=1e-9)
    # a disk margin never exceeds the single-loop margins it bounds
    lp = r["loops"][0]
    assert d["gain_db"] <= abs(lp["gain_margin_db"]) + 1e-9
    assert d["phase_deg"] <= abs(lp["phase_margin_deg"]) + 1e-9


def test_mimo_disk_margin_below_each_single_loop(c2_c1):
    r = loop_margins(c2_c1, 5.0, at=("input",))
    d = r["disk_margin"]
    assert 0 < d["alpha"] < 2
    for lp in r["loops"]:
        assert d["gain_db"] <= abs(lp["gain_margin_db"]) + 1e-9
        assert d["phase_deg"] <= abs(lp["phase_margin_deg"]) + 1e-9


def test_mimo_disk_margin_equals_python_control_on_the_same_grid(c2_c1):
    from b1ctrl.linear.margins import disk_margin

    lm = loop_model(c2_c1, 5.0)
    w = lm.frequency_grid()
    ref = control.disk_margins(lm.loop("input"), w)[0]
    assert disk_margin(lm, w)["alpha"] == pytest.approx(ref, rel=1e-9)


def test_margins_table_over_schedule_breakpoints():
    from b1ctrl.laws import design_schedule
    from b1ctrl.linear.margins import margins_table

    s = design_schedule("scas-c0", b1ctrl.aircraft("C0"), np.array([-5.0, 0.0, 5.0]))
    cl = closed_loop(b1ctrl.aircraft("C0"), "scas-c0", s)
    t = margins_table(cl, others="open")
    assert list(t["alpha_com_deg"]) == [-5.0, 0.0, 5.0]
    assert (t["break"] == "delta_sht").all() and t["closed_loop_stable"].all()
    # single input: loop-at-a-time and all-open are the same loop
    t2 = margins_table(cl, others="closed")
    np.testing.assert_allclose(t["gain_margin_db"], t2["gain_margin_db"], rtol=1e-12)


def test_broken_loop_unstable_poles_match_nyquist(c2_c1):
    # closed loop stable => encirclements of -1 equal the broken loop's RHP poles (Nyquist);
    # count them on the frequency response: winding of 1 + l(jw) over -inf..inf
    lm = loop_model(c2_c1, 5.0)
    w = np.concatenate([np.logspace(-4, -2, 200), lm.frequency_grid(), np.logspace(np.log10(300), 4, 200)])
    w = np.unique(w)
    for j, frd in enumerate(loop_frd(lm, "input", "closed", w).values()):
        l = np.asarray(frd.complex).reshape(-1)
        full = np.concatenate([np.conj(l[::-1]), l])        # -w..w (real system)
        ang = np.unwrap(np.angle(1 + full))
        winding = (ang[-1] - ang[0]) / (2 * np.pi)
        P = lm.broken_loop_unstable_poles("input", j, "closed")
        # counter-clockwise encirclements of -1 = P (the integrator pole at 0 is in the loop only with
        # all loops open, not here: the others-closed loop keeps the integrator fed back)
        assert round(winding) == P
