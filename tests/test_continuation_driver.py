"""The shared arclength driver: option vocabulary, typed special points, user events, both
directions from an orbit start (:mod:`b1ctrl.continuation.driver`, :mod:`.results`).

Reference values are closed-form (normal forms) or, for the Lorenz period doubling at
rho = 229.407, the value AUTO-07p's demo 'lor' reports (and the issue that asked for it).
"""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from b1ctrl import continuation as cn
from b1ctrl.continuation import ContinuationError, ContinuationOptions, Event, SpecialPoint, Status
from b1ctrl.errors import B1ctrlError

# the product system with an NS at p = 1/2 and a BP at p = 0.7 on its orbit (exact by construction)
from test_continuation_periodic import ns_bp


def fold(x, p):
    return np.array([p - x[0] ** 2])


def hopf_nf(X, p):
    r2 = X[0] ** 2 + X[1] ** 2
    return np.array([p * X[0] - X[1] - X[0] * r2, X[0] + p * X[1] - X[1] * r2])


def lorenz(X, rho, s=10.0, b=8.0 / 3.0):
    return np.array([s * (X[1] - X[0]), rho * X[0] - X[1] - X[0] * X[2], X[0] * X[1] - b * X[2]])


@pytest.fixture(scope="module")
def hopf_eq():
    return cn.equilibria(hopf_nf, [0.0, 0.0], -0.5, p_min=-1, p_max=1)


# ------------------------------------------------------------------------------ options
def test_error_family_and_options():
    """ContinuationError belongs to the package's error family; options are one vocabulary."""
    assert issubclass(ContinuationError, B1ctrlError)
    with pytest.raises(ContinuationError, match="unknown continuation option"):
        ContinuationOptions.build(step=0.1)
    o = ContinuationOptions.build(newton_maxiter=7, directions="forward")
    assert o.max_newton == 7 and o.direction == "forward"
    with pytest.raises(ContinuationError, match="direction"):
        cn.equilibria(fold, [1.0], 1.0, p_min=0, p_max=2, direction="sideways")
    a = cn.equilibria(fold, [1.0], 1.0, p_min=0.0, p_max=3.0, direction="forward")
    b = cn.equilibria(fold, [1.0], 1.0, p_min=0.0, p_max=3.0, directions="forward")
    c = cn.equilibria(fold, [1.0], 1.0, p_min=0.0, p_max=3.0, direction=1)
    assert np.array_equal(a.p, b.p) and np.array_equal(a.p, c.p) and a.p.min() == 1.0
    d = cn.equilibria(fold, [1.0], 1.0, p_min=0.0, p_max=3.0,
                      options=ContinuationOptions(ds=0.05, ds_max=0.05, direction="forward"))
    assert d.p.min() == 1.0 and np.diff(d.points.arclength).max() <= 0.05 * (1 + 1e-4)
    assert np.diff(a.points.arclength).max() > 0.05  # the keyword default ds_max=0.5


# ------------------------------------------------------------------------------ typed results
def test_special_points_are_typed_and_tabulated(hopf_eq):
    """special_points holds SpecialPoint objects; .special/to_pandas() is the same table."""
    sps = hopf_eq.special_points
    assert [type(s) for s in sps] == [SpecialPoint] and sps[0].type == "HB"
    assert sps[0].label == "HB1" and sps[0].eigenvalues.shape == (2,)
    assert abs(sps[0].p) < 1e-10 and abs(sps[0].period - 2 * np.pi) < 1e-9
    df = hopf_eq.to_pandas()
    assert list(df.columns) == list(hopf_eq.special.columns)
    assert {"type", "p", "x", "period", "index", "l1", "residual"} <= set(df.columns)
    # a SpecialPoint starts a periodic branch exactly as its row does
    kw = dict(p_min=-1, p_max=0.3, ntst=12, vectorized=True)
    a = cn.periodic(hopf_nf, hopf_eq, sps[0], **kw)
    b = cn.periodic(hopf_nf, hopf_eq, hopf_eq.special.iloc[0], **kw)
    assert np.allclose(a.points.p, b.points.p) and len(a.points) == len(b.points)


def test_branch_switch_accepts_special_point():
    """Lorenz: switching at the pitchfork rho = 1 from its SpecialPoint gives the Hopf points
    at rho = 470/19 (Sparrow 1982)."""
    triv = cn.equilibria(lorenz, [0.0, 0.0, 0.0], 0.5, p_min=0.0, p_max=30.0, ds=0.1,
                         ds_max=2.0)
    bp = next(s for s in triv.special_points if s.type == "BP")
    other = triv.switch(bp)
    hb = other.special[other.special.type == "HB"]
    assert len(hb) == 2 and np.allclose(hb.p, 470 / 19, rtol=1e-8)


# ------------------------------------------------------------------------------ user events
def test_events_on_equilibria():
    """x' = p - x^2 from (1, 1): the event x = 1.5 is at p = 2.25 exactly; a terminal event
    ends the branch there with its status."""
    ev = [{"label": "x15", "fun": lambda x, p: x[0] - 1.5}]
    eq = cn.equilibria(fold, [1.0], 1.0, p_min=-1.0, p_max=3.0, events=ev)
    r = eq.special[eq.special.type == "x15"]
    assert len(r) == 1
    assert abs(r.p.iloc[0] - 2.25) < 1e-9 and abs(r.x.iloc[0][0] - 1.5) < 1e-9
    assert list(eq.special.type) == ["LP", "x15"]
    stop = cn.equilibria(fold, [1.0], 1.0, p_min=-1.0, p_max=3.0, direction="forward",
                         events=[Event("x15", lambda x, p: x[0] - 1.5, terminal=True)])
    assert stop.status == Status.TERMINAL_EVENT and "x15" in stop.message
    assert abs(stop.p[-1] - 2.25) < 1e-9 and stop.p.max() <= 2.25 + 1e-9
    with pytest.raises(ContinuationError, match="label"):
        cn.equilibria(fold, [1.0], 1.0, events=[{"fun": lambda x, p: 1.0}])


def test_events_on_periodic_orbits(hopf_eq):
    """Hopf normal form: the orbit's mean r^2 equals p; the event r^2 = 1/4 is at p = 1/4,
    located and reported with the orbit; terminal, it ends the branch there."""
    fun = lambda X, p: np.mean(X[:, 0] ** 2 + X[:, 1] ** 2) - 0.25
    kw = dict(p_min=-1, p_max=0.6, ntst=16, vectorized=True)
    po = cn.periodic(hopf_nf, hopf_eq, hopf_eq.special.iloc[0],
                     events=[{"label": "r_half", "fun": fun}], **kw)
    r = po.special[po.special.type == "r_half"]
    assert len(r) == 1 and abs(r.p.iloc[0] - 0.25) < 1e-8
    i = int(r["index"].iloc[0])
    assert po.points.type.iloc[i] == "r_half" and abs(po.points.p.iloc[i] - 0.25) < 1e-8
    assert r.x.iloc[0].shape[1] == 2 and po.status == Status.RANGE_LEFT
    po = cn.periodic(hopf_nf, hopf_eq, hopf_eq.special.iloc[0],
                     events=[Event("r_half", fun, terminal=True)], **kw)
    assert po.status == Status.TERMINAL_EVENT and abs(po.points.p.iloc[-1] - 0.25) < 1e-8


def test_events_on_fold_curve():
    """Cusp x' = a + b x - x^3: on the fold curve b = 3 x^2, so the event b = 0.75 is at
    x = -1/2, a = -2 x^3 = 1/4 (Kuznetsov 2004, sec. 8.2)."""
    cusp = lambda x, a, b: np.array([a + b * x[0] - x[0] ** 3])
    eq = cn.equilibria(lambda x, a: cusp(x, a, 3.0), [-2.0], -2.0, p_min=-3.0, p_max=3.0)
    lp = eq.special[eq.special.type == "LP"].iloc[0]
    fc = cn.fold_curve(cusp, lp, 3.0, p1_range=(-3.0, 3.0), p2_range=(-1.0, 4.0),
                       events=[{"label": "b34", "fun": lambda x, p: p[1] - 0.75}])
    ev = fc.special[fc.special.type == "b34"]
    assert len(ev) == 2
    assert np.allclose(sorted(ev.p1), [-0.25, 0.25], atol=1e-8)
    assert np.allclose(ev.p2, 0.75, atol=1e-10)


# ------------------------------------------------------------------------------ directions
def test_orbit_start_both_directions_hopf_nf():
    """Orbit start at p = 0.25 with the default direction covers [0.2, 0.3] on both sides,
    with the start once and no special point anywhere (exact: r = sqrt(p))."""
    t = np.linspace(0.0, 2 * np.pi * 1.05, 200)
    X = 0.5 * np.c_[np.cos(t), np.sin(t)]
    po = cn.periodic(hopf_nf, orbit=(t, X), p0=0.25, p_min=0.2, p_max=0.3, ntst=16, ds=0.02,
                     ds_max=0.05)
    P = po.points
    assert P.p.iloc[0] == pytest.approx(0.2, abs=1e-10)
    assert P.p.iloc[-1] == pytest.approx(0.3, abs=1e-10)
    assert np.all(np.diff(P.p) > 0) and np.sum(np.abs(P.p - 0.25) < 1e-12) == 1
    assert np.allclose(P.amplitude, np.sqrt(P.p), atol=1e-8)
    assert po.special.empty
    assert po.statuses == {"forward": Status.RANGE_LEFT, "backward": Status.RANGE_LEFT}


def test_lorenz_orbit_start_reaches_period_doubling():
    """Lorenz at rho = 280 from a simulated orbit: with the default direction the branch is
    followed down to the period doubling at rho = 229.407 (AUTO-07p demo 'lor'), and no
    special point is reported at the start."""
    s = solve_ivp(lambda t, x: lorenz(x, 280.0), [0, 60], [1.0, 1.0, 250.0], rtol=1e-10,
                  atol=1e-10, dense_output=True)
    t = np.linspace(50.0, 52.0, 2000)
    po = cn.periodic(lorenz, orbit=(t, s.sol(t).T), p0=280.0, p_min=200.0, p_max=290.0,
                     vectorized=True)
    sp = po.special
    assert list(sp.type) == ["PD"]
    assert abs(sp.p.iloc[0] - 229.407) < 2e-3
    assert abs(sp.multiplier.iloc[0] + 1) < 1e-6
    assert po.points.p.min() == pytest.approx(200.0) and po.points.p.max() == pytest.approx(290.0)


# ------------------------------------------------------------------------------ location
@pytest.mark.parametrize("ds_max", [0.05, 0.5])
def test_periodic_points_located_independently_of_steps(ds_max):
    """NS and BP on a periodic branch are located on their test functions, not at a step end:
    the same values (exact 0.5 and 0.7) whatever ds_max, with the collocation residual there."""
    eq = cn.equilibria(ns_bp, np.zeros(5), -0.5, p_min=-1, p_max=0.2)
    po = cn.periodic(ns_bp, eq, eq.special_points[0], p_min=-1, p_max=1.0, ntst=20,
                     vectorized=True, ds=0.05, ds_max=ds_max)
    sp = po.special.set_index("type")
    assert abs(sp.loc["NS", "p"] - 0.5) < 1e-9 and abs(sp.loc["BP", "p"] - 0.7) < 1e-8
    assert (po.special.residual < 1e-10).all()
    for s in po.special_points:
        i = s.index
        assert po.points.type.iloc[i] == s.type and po.points.p.iloc[i] == s.p


# ------------------------------------------------------------------------------ vectorisation
def _ab(u, p1, p2=14.0, p3=2.0):
    e = np.exp(u[1])
    return np.array([-u[0] + p1 * (1 - u[0]) * e, -u[1] + p1 * p2 * (1 - u[0]) * e - p3 * u[1]])


def _ab_scalar(u, p1, p2=14.0, p3=2.0):
    """The same field written for one state only (float() fails on a block of states)."""
    import math
    u1, u2 = float(u[0]), float(u[1])
    e = math.exp(u2)
    return np.array([-u1 + p1 * (1 - u1) * e, -u2 + p1 * p2 * (1 - u1) * e - p3 * u2])


def test_broadcasting_detected_and_fallback_gives_same_branch():
    """An f that broadcasts over (n, k) is evaluated in blocks without being declared
    vectorized; one that does not falls back silently to point-wise calls; both give the same
    equilibrium and periodic branches (AUTO demo 'ab': HB at p1 = 0.1309)."""
    calls = {"block": 0, "scalar": 0}

    def counted(f, key):
        def g(u, p):
            calls[key] += 1
            return f(u, p)
        return g

    fb, fs = counted(_ab, "block"), counted(_ab_scalar, "scalar")
    eqb = cn.equilibria(fb, [0.0, 0.0], 0.0, p_min=0.0, p_max=0.2)
    eqs = cn.equilibria(fs, [0.0, 0.0], 0.0, p_min=0.0, p_max=0.2)
    assert np.allclose(eqb.p, eqs.p, atol=1e-10) and list(eqb.special.type) == ["LP", "LP", "HB"]
    assert np.allclose(eqb.special.p, eqs.special.p, atol=1e-10)
    hb_b, hb_s = eqb.special.iloc[2], eqs.special.iloc[2]
    calls.update(block=0, scalar=0)
    kw = dict(p_min=0.0, p_max=0.3, ntst=20, ds=0.05, period_max=4.0)
    pb = cn.periodic(fb, eqb, hb_b, **kw)
    ps = cn.periodic(fs, eqs, hb_s, **kw)
    assert len(pb.points) == len(ps.points) and pb.status == ps.status
    assert np.allclose(pb.points.p, ps.points.p, atol=1e-9)
    assert np.allclose(pb.points.period, ps.points.period, atol=1e-8)
    # the block version calls f about once per block, the point-wise one once per state
    assert calls["block"] * 20 < calls["scalar"]


# ------------------------------------------------------------------------------ robust defaults
def _readme_ab(x, p):
    u1, u2 = x
    e = np.exp(u2)
    return np.array([-u1 + p * (1 - u1) * e, -u2 + p * 14 * (1 - u1) * e - 2 * u2])


def test_readme_ab_snippet_reaches_period_limit():
    """README's 'ab' snippet (ntst=40, period_max=20, no other option) runs to T = 20 near the
    homoclinic end p1 = 0.105507 (AUTO-07p demo 'ab'), refining the mesh where the error
    estimate asks for it, instead of stopping with 'mesh too coarse' at T = 6.3."""
    eq = cn.equilibria(_readme_ab, [0.0, 0.0], 0.0, p_min=0.0, p_max=0.2, ds_max=0.05)
    hb = eq.special[eq.special.type == "HB"].iloc[0]
    po = cn.periodic(_readme_ab, eq, hb, p_min=0.0, p_max=0.2, ntst=40, ncol=4, period_max=20)
    assert po.status == Status.PERIOD_LIMIT and po.points.period.iloc[-1] > 20
    assert abs(po.points.p.iloc[-1] - 0.105507) < 2e-5
    assert po.refinements and po.ntst == 80


def test_lorenz_default_options_reach_homoclinic():
    """Lorenz from its subcritical Hopf point with default options: the unstable orbits end
    at the homoclinic orbit rho = 13.9266 (Sparrow 1982), reported as a period limit."""
    xe = np.sqrt(8.0 / 3.0 * 19)
    eq = cn.equilibria(lorenz, [xe, xe, 19.0], 20.0, p_min=1.5, p_max=30)
    hb = eq.special[eq.special.type == "HB"].iloc[0]
    po = cn.periodic(lorenz, eq, hb, p_min=5, p_max=30)
    assert po.status == Status.PERIOD_LIMIT and "homoclinic" in po.message
    assert abs(po.points.p.iloc[-1] - 13.9266) < 1e-3


def test_period_weight_lets_the_period_grow_faster():
    """period_weight=0 (AUTO's THL for the period) leaves T out of the arclength: with the same
    number of steps the 'ab' family gets closer to its homoclinic end (p1 = 0.105507)."""
    eq = cn.equilibria(_readme_ab, [0.0, 0.0], 0.0, p_min=0.0, p_max=0.2, ds_max=0.05)
    hb = eq.special[eq.special.type == "HB"].iloc[0]
    kw = dict(p_min=0.0, p_max=0.2, ntst=40, max_points=30, period_max=1000)
    a = cn.periodic(_readme_ab, eq, hb, **kw)
    b = cn.periodic(_readme_ab, eq, hb, period_weight=0.0, **kw)
    assert a.status == b.status == Status.POINT_LIMIT
    assert b.points.period.iloc[-1] > 1.5 * a.points.period.iloc[-1]
    assert b.points.p.iloc[-1] < a.points.p.iloc[-1]
    with pytest.raises(ContinuationError, match="period_weight"):
        cn.periodic(_readme_ab, eq, hb, period_weight=-1.0, **kw)


@pytest.mark.slow
def test_abc_families_with_default_options():
    """AUTO-07p demo 'abc' (alpha=1, beta=1.55, B=8, s=0.04): with default options every family
    from the four Hopf points runs to the Hopf point at its other end, with the folds of cycles
    AUTO reports (0.21369736, 0.21190327, 0.22496206) and no point at the Hopf ends."""
    def f(X, d, alpha=1.0, beta=1.55, B=8.0, s=0.04):
        e, c = np.exp(X[2]), 1 - X[0]
        return np.array([-X[0] + d * c * e, -X[1] + d * e * (c - s * X[1]),
                         -X[2] - beta * X[2] + d * B * e * (c + alpha * s * X[1])])

    eq = cn.equilibria(f, [0.0, 0.0, 0.0], 0.0, p_min=0.0, p_max=0.4)
    hbs = [s for s in eq.special_points if s.type == "HB"]
    assert len(hbs) == 4
    lpcs = []
    for hb in hbs:
        po = cn.periodic(f, eq, hb, p_min=0.0, p_max=0.4)
        assert po.status == Status.HOPF_REACHED
        assert set(po.special.type) <= {"LPC"}
        lpcs += list(po.special.p)
    for ref in (0.21369736, 0.21190327, 0.22496206):
        assert min(abs(np.array(lpcs) - ref)) < 1e-7


# ------------------------------------------------------------------------------ location
def _line_driver(res=None):
    """A straight branch ``x = 2 p`` (z = (x, p)) and a driver that counts its corrections;
    ``res`` replaces the residual (the same curve, e.g. one that fails somewhere)."""
    from b1ctrl.continuation.driver import DenseProblem, Driver

    pb = DenseProblem(res or (lambda z: np.array([z[0] - 2.0 * z[1]])),
                      lambda z: np.array([[1.0, -2.0]]), np.ones(2))
    drv = Driver(pb, ContinuationOptions.build())
    calls = {"n": 0}
    correct = drv.correct

    def counted(*a, **k):
        calls["n"] += 1
        return correct(*a, **k)

    drv.correct = counted
    t = np.array([2.0, 1.0]) / np.sqrt(5.0)
    A, _ = drv.finish(np.array([0.0, 0.0]), None, t)
    B, _ = drv.finish(np.array([2.0, 1.0]), None, t)
    return drv, A, B, calls


def test_location_by_brent_on_a_nonlinear_test_function():
    """A zero of a strongly nonlinear test function (exp(8 p) - exp(8 * 0.37)) is found to 1e-9 in
    p within 9 corrections (regula falsi with the Illinois rule took 15)."""
    from b1ctrl.continuation.driver import Crossing

    drv, A, B, calls = _line_driver()
    psi = lambda Z: float(np.exp(8.0 * Z.z[1]) - np.exp(8.0 * 0.37))
    Z, val, s = drv.locate(A, B, Crossing("X", psi, psi(A), psi(B), warm=True))
    assert abs(Z.z[1] - 0.37) < 1e-9 and abs(val) <= 1e-8 * abs(psi(B))
    assert calls["n"] <= 9


def test_location_gives_up_on_a_jump_at_the_step_start():
    """A test function with a noise floor (``stall``) whose sign change is a jump at the step's
    start (no zero inside the step: periodic LPCs near a homoclinic orbit) ends after a few
    trials (5; the Illinois location took 12), with a value far from zero, which Problem.refine
    rejects."""
    from b1ctrl.continuation.driver import Crossing

    drv, A, B, calls = _line_driver()
    psi = lambda Z: 0.5 + 0.1 * Z.z[1]          # positive on the whole step
    Z, val, s = drv.locate(A, B, Crossing("LPC", psi, -1.0, psi(B), warm=True, stall=True))
    assert calls["n"] <= 8 and val > 0.4


def test_location_gives_up_on_a_jump_next_to_a_smaller_end_value():
    """The same jump where the step's start has the smaller |psi| (here -0.1 against about 0.5
    inside): Brent's swap makes the start the best point, the bracket's far end is then ``a``,
    not ``cc``, and the location still ends after the stall trials (the bug this guards
    against: 17 trials on the C2+SCAS-C0 period-2 snake, 13 corrections here)."""
    from b1ctrl.continuation.driver import Crossing

    drv, A, B, calls = _line_driver()
    psi = lambda Z: 0.5 + 0.1 * Z.z[1]
    Z, val, s = drv.locate(A, B, Crossing("LPC", psi, -0.1, psi(B), warm=True, stall=True))
    assert calls["n"] <= 8 and val > 0.4


def test_location_retries_a_failed_trial_at_the_midpoint():
    """A trial point whose Newton fails (here: the residual raises for 0.03 < p < 0.045, where the
    first secant step lands) is retried at the bracket's midpoint, and the zero is still found."""
    from b1ctrl.continuation.driver import Crossing

    failed = []

    def res(z):
        if 0.03 < z[1] < 0.045:
            failed.append(z[1])
            raise FloatingPointError("overflow in the model")
        return np.array([z[0] - 2.0 * z[1]])

    drv, A, B, _ = _line_driver(res)
    psi = lambda Z: float(Z.z[1] - 0.3) * (1.0 + 10.0 * Z.z[1] ** 2)
    # the secant between psi(A) = -0.3 and psi(B) = 7.7 lands at p = 0.0375
    Z, val, s = drv.locate(A, B, Crossing("X", psi, psi(A), psi(B), warm=True))
    assert failed and abs(Z.z[1] - 0.3) < 1e-9


def test_location_trials_start_with_the_previous_trials_factorisation():
    """On a full-Newton problem (``chord`` False, as periodic orbits) a location's trials after
    the first take chord iterations with the previous trial's factorisation (same border, a
    nearby point) and one fresh Jacobian at their solution: the same zero (here p = 0.6 on the
    unit circle, to the location's tolerance) with fewer Jacobians than full Newton in every
    trial."""
    from b1ctrl.continuation.driver import Crossing, DenseProblem, Driver

    def run(chord):
        pb = DenseProblem(lambda z: np.array([z[0] ** 2 + z[1] ** 2 - 1.0]),
                          lambda z: np.array([[2.0 * z[0], 2.0 * z[1]]]), np.ones(2))
        pb.chord = False
        n = {"jac": 0}
        jac = pb.jacobian

        def counted(z):
            n["jac"] += 1
            return jac(z)

        pb.jacobian = counted
        drv = Driver(pb, ContinuationOptions.build())
        if not chord:
            step = drv.step
            drv.step = lambda A, ds, near=None, F0=None: step(A, ds, near)
        pts = []
        for th in (0.3, 1.2):
            z = np.array([np.cos(th), np.sin(th)])
            pts.append(drv.finish(z, None, np.array([-np.sin(th), np.cos(th)]))[0])
        psi = lambda Z: float(Z.z[1] - 0.6)
        n["jac"] = 0
        Z, val, _ = drv.locate(pts[0], pts[1], Crossing("X", psi, psi(pts[0]), psi(pts[1]), warm=True))
        return Z, n["jac"]

    Zc, jc = run(True)
    Zn, jn = run(False)
    for Z in (Zc, Zn):
        assert abs(Z.z[1] - 0.6) < 1e-8 and abs(Z.z[0] - 0.8) < 1e-8
        assert abs(Z.z[0] ** 2 + Z.z[1] ** 2 - 1.0) < 1e-12     # on the curve
    assert jc < jn, (jc, jn)
