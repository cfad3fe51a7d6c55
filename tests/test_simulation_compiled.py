"""The compiled simulation path: closed-loop right-hand side in numba and the DOP853 loop (b1ctrl.dop853)."""
import math

import numpy as np
import pytest

import b1ctrl
from b1ctrl.analysis.simulation import Ramp, simulate
from b1ctrl.laws import closed_loop
from b1ctrl.laws.design import design_schedule

pytest.importorskip("numba")


@pytest.fixture(scope="module")
def loops():
    c0, c2 = b1ctrl.aircraft("C0"), b1ctrl.aircraft("C2")
    sched = design_schedule("scas-c0", c0, alpha_com_deg=np.arange(-10, 20.1, 1.0))
    return {"C0": closed_loop(c0, "scas-c0", schedule=sched), "C2": closed_loop(c2, "scas-c0", schedule=sched)}


@pytest.fixture(scope="module")
def scas_c1_loop():
    """SCAS-C1 on C2: two actuators, the vane washout, elastic feedback and a trim feed-forward."""
    c1 = b1ctrl.aircraft("C1")
    sched = design_schedule("scas-c1", c1, alpha_com_deg=np.arange(-10, 20.1, 2.0))
    return closed_loop(b1ctrl.aircraft("C2"), "scas-c1", schedule=sched)


@pytest.mark.parametrize("config", ["C0", "C2", "C2+SCAS-C1"])
def test_compiled_rhs_equals_python_point_path(loops, scas_c1_loop, config):
    from b1ctrl.laws.compiled import closed_loop_params, closed_loop_rhs

    cl = scas_c1_loop if config == "C2+SCAS-C1" else loops[config]
    if config == "C2+SCAS-C1":
        assert cl.wo_idx.size == 1 and cl.act_idx.size == 2
    x, _ = cl.trim(12.0)
    rng = np.random.default_rng(7)
    # a ramp from below the schedule's first breakpoint to beyond its last (gains held) and alpha
    # beyond the aero table (tangent continuation)
    r0, r1, rate = math.radians(-14.0), math.radians(26.0), math.radians(0.5)
    prm = closed_loop_params(cl, r0, r1, rate)
    out = np.empty(cl.n)
    for t in (0.0, 3.0, 9.0, 27.5, 41.0, 60.0, 80.0, 200.0):
        xx = x + rng.normal(0, 0.05, x.size)
        xx[0] = math.radians(rng.uniform(-30, 40))
        p = min(r0 + rate * t, r1)
        closed_loop_rhs(t, xx, prm, out)
        np.testing.assert_allclose(out, cl.rhs_point(xx, p), rtol=1e-12, atol=1e-12)


def test_compiled_dop853_takes_scipys_steps_and_meets_a_tight_reference(loops, monkeypatch):
    import b1ctrl.analysis.simulation as S

    cl = loops["C2"]
    kw = dict(alpha_com_deg=8.0, t_end=30.0, perturb={"alpha": math.radians(2.0)}, rtol=1e-8, atol=1e-10)
    fast = simulate(cl, method="DOP853", **kw)
    assert fast.method == "DOP853 (compiled)" and fast.status == 0
    with monkeypatch.context() as m:
        m.setattr(S, "_compiled_params", lambda *a: None)
        slow = simulate(cl, method="DOP853", **kw)
    assert slow.method == "DOP853"
    # the same method and controller: the same steps, the same samples to rounding
    assert fast.steps == slow.steps and fast.t.size == slow.t.size
    np.testing.assert_allclose(fast.x, slow.x, atol=1e-10)
    ref = simulate(cl, method="LSODA", **{**kw, "rtol": 1e-11, "atol": 1e-13})
    np.testing.assert_allclose(fast.x, ref.x, atol=2e-7)
    # a ramp: samples and command at the output times
    rr = simulate(cl, ramp=Ramp(6.0, 6.5, 0.05), rtol=1e-8, atol=1e-10)
    rref = simulate(cl, ramp=Ramp(6.0, 6.5, 0.05), method="LSODA", rtol=1e-11, atol=1e-13)
    assert rr.method == "DOP853 (compiled)" and abs(rr.t[-1] - 10.0) < 1e-9 and rr.t.size == rref.t.size
    np.testing.assert_allclose(rr.x, rref.x, atol=2e-7)


def test_compiled_path_guards_and_fallbacks(loops, monkeypatch):
    import b1ctrl.continuation._kernels as kernels

    cl = loops["C2"]
    g = simulate(cl, alpha_com_deg=8.0, t_end=500.0, perturb={"alpha": 0.01}, max_steps=37, dt_out=0.02)
    assert g.status == -2 and g.steps == 37 and "step guard" in g.message and 0 < g.t.size < 25001
    assert np.all(np.isfinite(g.x)) and g.t[-1] <= 37 * 1.0
    # every kept sample was integrated (none left from the output buffer)
    ref = simulate(cl, alpha_com_deg=8.0, t_end=g.t[-1], perturb={"alpha": 0.01}, dt_out=0.02)
    np.testing.assert_allclose(g.x, ref.x[:, :g.t.size], atol=1e-9)
    # constant gains (compiled as one piece) with the feedback's sign reversed: the run diverges, the
    # stop is reported and the samples up to it are kept
    from b1ctrl.laws.closed_loop import ClosedLoop, _ConstantGains

    prov = cl.provider
    K = -3.0 * prov.gains(5.0)
    u_t, y_t = prov.feedforward(5.0) if hasattr(prov, "feedforward") else (None, None)
    bad = ClosedLoop(cl.aircraft, "scas-c0", _ConstantGains(K, prov.commands, prov.signals, u_t, y_t))
    x0, _ = cl.trim(5.0)
    d = simulate(bad, alpha_com_deg=5.0, t_end=200.0, x0=x0 + 1e-3, rtol=1e-6, atol=1e-8)
    assert d.method == "DOP853 (compiled)" and d.status == -2 and "diverged" in d.message
    assert 0 < d.t.size and np.all(np.abs(d.x[0]) <= math.pi) and d.t[-1] < 200.0
    # gains designed on the fly have no compiled form: auto falls back to LSODA
    otf = closed_loop(b1ctrl.aircraft("C0"), "scas-c0", "on-the-fly")
    assert simulate(otf, alpha_com_deg=5.0, t_end=2.0, perturb={"alpha": 0.01}).method == "LSODA"
    # numba switched off: the same
    monkeypatch.setattr(kernels, "AVAILABLE", False)
    assert simulate(cl, alpha_com_deg=5.0, t_end=2.0, perturb={"alpha": 0.01}).method == "LSODA"
