"""Validation of one-parameter equilibrium continuation (:mod:`b1ctrl.continuation.equilibria`).

Reference values come from the AUTO-07p demo 'ab' (Doedel et al., AUTO-07p manual, demo ab),
from closed-form analysis of the Lorenz system (Lorenz 1963; Sparrow 1982), of the Brusselator
(Lefever & Nicolis 1971; Kuznetsov 2004, ex. 3.5 style computation) and of normal forms
(Kuznetsov 2004, Elements of Applied Bifurcation Theory, 3rd ed., ch. 3).
"""

import numpy as np
import pytest

from b1ctrl import continuation as cn
from b1ctrl.continuation import ContinuationError, Status
from b1ctrl.continuation.normal_forms import first_lyapunov


def rel(a, b):
    return abs(a - b) / abs(b)


# ----------------------------------------------------------------------------- AUTO demo 'ab'
def ab(u, p1, p2=14.0, p3=2.0):
    """AUTO-07p demo 'ab' (works for u of shape (2,) and (2, k))."""
    u1, u2 = u[0], u[1]
    e = np.exp(u2)
    return np.array([-u1 + p1 * (1 - u1) * e, -u2 + p1 * p2 * (1 - u1) * e - p3 * u2])


@pytest.fixture(scope="module")
def ab_branch():
    return cn.equilibria(ab, [0.0, 0.0], 0.0, p_min=0.0, p_max=0.2, vectorized=True,
                         state_names=["u1", "u2"])


def test_ab_special_points_match_auto(ab_branch):
    """AUTO-07p demo 'ab' (p2=14, p3=2): LP at p1=0.105739 and 0.0889318, HB at 0.130900 with
    period 1.56775 (AUTO-07p manual, demo ab, output b.ab / d.ab)."""
    sp = ab_branch.special
    assert sp["type"].tolist() == ["LP", "LP", "HB"]
    assert rel(sp["p"][0], 0.105739) < 1e-5
    assert rel(sp["p"][1], 0.0889318) < 1e-5
    assert rel(sp["p"][2], 0.130900) < 1e-5
    assert rel(sp["period"][2], 1.56775) < 1e-4
    assert np.isnan(sp["period"][0]) and np.isnan(sp["l1"][0])
    assert (sp["residual"] < 1e-8).all() and sp["refined"].all()


def test_ab_neutral_saddle_not_reported(ab_branch):
    """AUTO-07p demo 'ab' has a neutral saddle (real pair +-lambda) near p1=0.105711, where the
    bialternate Hopf test also vanishes; it must not be reported as a Hopf point."""
    hb = ab_branch.special[ab_branch.special["type"] == "HB"]
    assert len(hb) == 1
    assert (np.abs(hb["p"] - 0.105711) > 1e-3).all()


def test_ab_hopf_row_is_complete(ab_branch):
    """The HB row carries everything a periodic-orbit start needs: x, p, omega, period and a
    unit eigenvector with A q = i omega q (Kuznetsov 2004, sec. 3.4)."""
    hb = ab_branch.special[ab_branch.special["type"] == "HB"].iloc[0]
    x, p, om, q = hb["x"], hb["p"], hb["omega"], hb["eigenvector"]
    assert isinstance(x, np.ndarray) and x.shape == (2,)
    assert np.iscomplexobj(q) and abs(np.linalg.norm(q) - 1) < 1e-12
    assert abs(hb["period"] - 2 * np.pi / om) < 1e-12
    assert np.max(np.abs(ab(x, p))) < 1e-9
    A = cn._common.fd_jacobian(ab, x, p)
    assert np.max(np.abs(A @ q - 1j * om * q)) < 1e-5


def test_ab_branch_structure(ab_branch):
    """Points in arclength order with stability from eigenvalues; the trivial state at p1=0 is
    stable (eigenvalues -1, -3), the branch is clipped exactly at p_max."""
    pts = ab_branch.points
    assert list(pts.columns[:4]) == ["p", "u1", "u2", "stable"]
    assert pts["p"].iloc[0] == 0.0 and pts["stable"].iloc[0]
    assert pts["p"].iloc[-1] == 0.2
    assert np.all(np.diff(pts["arclength"]) > 0)
    assert ab_branch.statuses == {"forward": Status.RANGE_LEFT, "backward": Status.RANGE_LEFT}
    assert ab_branch.eigenvalues.shape == (len(pts), 2)
    assert np.max(ab_branch.residuals) < 1e-8  # terms of f reach ~1e3 on the upper branch
    lam = ab_branch.eigenvalues_at(0)
    assert np.allclose(np.sort(lam.real), [-3.0, -1.0], atol=1e-8)
    # stability changes exactly at the special points: stable up to the first fold
    i_lp = ab_branch.special["index"].iloc[0]
    assert pts["stable"].iloc[: i_lp + 1].all() and not pts["stable"].iloc[i_lp + 1]


# ----------------------------------------------------------------------------- Lorenz
SIGMA, BETA = 10.0, 8.0 / 3.0


def lorenz(x, rho):
    return np.array([SIGMA * (x[1] - x[0]), rho * x[0] - x[1] - x[0] * x[2],
                     x[0] * x[1] - BETA * x[2]])


@pytest.fixture(scope="module")
def lorenz_branches():
    triv = cn.equilibria(lorenz, [0.0, 0.0, 0.0], 0.5, p_min=0.0, p_max=30.0, ds=0.1,
                         ds_max=2.0)
    bp = triv.special[triv.special["type"] == "BP"].iloc[0]
    return triv, triv.switch(bp)


def test_lorenz_pitchfork_at_rho_1(lorenz_branches):
    """Lorenz (1963): the origin loses stability in a pitchfork at rho = 1 (det f_x = 0)."""
    triv, _ = lorenz_branches
    sp = triv.special
    assert sp["type"].tolist() == ["BP"]
    assert abs(sp["p"][0] - 1.0) < 1e-8
    assert np.max(np.abs(sp["x"][0])) < 1e-8
    assert triv.points.loc[triv.points["p"] < 1, "stable"].all()
    assert not triv.points.loc[triv.points["p"] > 1, "stable"].any()


def test_lorenz_switch_and_subcritical_hopf(lorenz_branches):
    """Switching at the BP gives C+- = (+-sqrt(beta(rho-1)), ., rho-1); they lose stability in a
    subcritical Hopf bifurcation at rho = sigma(sigma+beta+3)/(sigma-beta-1) = 470/19, where the
    characteristic polynomial lambda^3 + (sigma+beta+1) lambda^2 + beta(sigma+rho) lambda
    + 2 sigma beta (rho-1) has roots +-i omega, omega^2 = beta (sigma + rho) (Sparrow 1982,
    app. C); x = +-7.95602, period 0.652830."""
    _, nontriv = lorenz_branches
    x = nontriv.points["x0"].to_numpy()
    p = nontriv.points["p"].to_numpy()
    assert np.allclose(x**2, BETA * (p - 1), atol=1e-8)
    hb = nontriv.special[nontriv.special["type"] == "HB"]
    assert len(hb) == 2
    omega = np.sqrt(BETA * (SIGMA + 470 / 19))
    for _, r in hb.iterrows():
        assert rel(r["p"], 470 / 19) < 1e-8
        assert rel(abs(r["x"][0]), 7.95602) < 1e-5
        assert rel(r["period"], 0.652830) < 1e-5
        assert rel(r["omega"], omega) < 1e-8
        assert r["l1"] > 0  # subcritical
    assert sorted(np.sign([r[0] for r in hb["x"]])) == [-1.0, 1.0]


def test_switch_via_function_call(lorenz_branches):
    """``equilibria(f, branch=eq, bp=row)`` is the functional form of ``eq.switch(row)``."""
    triv, nontriv = lorenz_branches
    bp = triv.special.iloc[0]
    other = cn.equilibria(lorenz, branch=triv, bp=bp, p_min=0.0, p_max=30.0, ds=0.1, ds_max=2.0)
    assert len(other.special) == 2 and (other.special["type"] == "HB").all()
    assert np.allclose(sorted(other.special["p"]), sorted(nontriv.special["p"]))


# ----------------------------------------------------------------------------- normal forms
def test_saddle_node_normal_form():
    """x' = p - x^2: fold at (x, p) = (0, 0); x = +sqrt(p) stable, -sqrt(p) unstable
    (Kuznetsov 2004, sec. 3.2)."""
    eq = cn.equilibria(lambda x, p: np.array([p - x[0] ** 2]), [1.0], 1.0, p_min=-1.0, p_max=2.0)
    sp = eq.special
    assert sp["type"].tolist() == ["LP"]
    assert abs(sp["p"][0]) < 1e-10 and abs(sp["x"][0][0]) < 1e-6
    pts = eq.points
    away = pts["x0"].abs() > 1e-3
    assert (pts.loc[away, "stable"] == (pts.loc[away, "x0"] > 0)).all()
    assert np.allclose(pts["x0"] ** 2, pts["p"], atol=1e-10)
    assert pts["p"].iloc[0] == 2.0 and pts["p"].iloc[-1] == 2.0


def test_cubic_folds_and_isola_closure():
    """x' = p + x^2 - x^3 has folds at x = 0 (p = 0) and x = 2/3 (p = -4/27); the circle
    x^2 + p^2 = 1 is an isola: the branch closes on itself with folds at p = +-1."""
    eq = cn.equilibria(lambda x, p: np.array([p + x[0] ** 2 - x[0] ** 3]), [2.0], 4.0,
                       p_min=-1.0, p_max=5.0)
    lp = eq.special[eq.special["type"] == "LP"]
    assert np.allclose(sorted(lp["p"]), [-4 / 27, 0.0], atol=1e-10)
    circ = cn.equilibria(lambda x, p: np.array([x[0] ** 2 + p ** 2 - 1.0]), [1.0], 0.0,
                         p_min=-2.0, p_max=2.0, ds=0.05)
    assert circ.status == Status.LOOP_CLOSED
    assert np.allclose(sorted(circ.special["p"]), [-1.0, 1.0], atol=1e-10)
    assert (circ.special["type"] == "LP").all()


@pytest.mark.parametrize("s", [-1.0, 0.5])
def test_hopf_normal_form_lyapunov(s):
    """x' = p x - y + s x r^2, y' = x + p y + s y r^2 (Kuznetsov 2004, eq. (3.4)): HB at p = 0
    with omega = 1. With Kuznetsov's normalisation <q, q> = 1, <p, q> = 1 (eq. (3.20)),
    q = (1, -i)/sqrt(2) and C(q, q, qbar) = 4 s q, so l1 = 2 s: negative = supercritical."""
    def f(x, p):
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([p * x[0] - x[1] + s * x[0] * r2, x[0] + p * x[1] + s * x[1] * r2])

    eq = cn.equilibria(f, [0.0, 0.0], -0.5, p_min=-0.5, p_max=0.5)
    hb = eq.special
    assert hb["type"].tolist() == ["HB"]
    assert abs(hb["p"][0]) < 1e-10
    assert rel(hb["omega"][0], 1.0) < 1e-10
    assert rel(hb["l1"][0], 2 * s) < 1e-6


def test_first_lyapunov_matches_planar_formula():
    """Random planar system x' = -w y + f(x, y), y' = w x + g(x, y) with quadratic and cubic
    terms: l1 (Kuznetsov eq. (3.20), |q| = 1) equals 2 a / w with Guckenheimer & Holmes'
    coefficient a (Guckenheimer & Holmes 1983, eq. (3.4.11))."""
    rng = np.random.default_rng(7)
    c = rng.normal(size=14)
    w = 1.7

    def f(x, p):
        X, Y = x
        fx = c[0] * X * X + c[1] * X * Y + c[2] * Y * Y + c[3] * X**3 + c[4] * X * X * Y \
            + c[5] * X * Y * Y + c[6] * Y**3
        gx = c[7] * X * X + c[8] * X * Y + c[9] * Y * Y + c[10] * X**3 + c[11] * X * X * Y \
            + c[12] * X * Y * Y + c[13] * Y**3
        return np.array([-w * Y + fx, w * X + gx])

    fxx, fxy, fyy, gxx, gxy, gyy = 2 * c[0], c[1], 2 * c[2], 2 * c[7], c[8], 2 * c[9]
    a = (6 * c[3] + 2 * c[5] + 2 * c[11] + 6 * c[13]) / 16 + (
        fxy * (fxx + fyy) - gxy * (gxx + gyy) - fxx * gxx + fyy * gyy) / (16 * w)
    assert rel(first_lyapunov(f, [0.0, 0.0], 0.0), 2 * a / w) < 1e-6


@pytest.mark.parametrize("A", [1.0, 2.0])
def test_brusselator_hopf(A):
    """Brusselator u' = A - (B+1) u + u^2 v, v' = B u - u^2 v (Lefever & Nicolis 1971):
    equilibrium (A, B/A), trace B - 1 - A^2, det A^2, hence HB at B = 1 + A^2 with
    omega = A, period 2 pi / A; the bifurcation is supercritical (l1 < 0)."""
    def f(x, B):
        u, v = x
        return np.array([A - (B + 1) * u + u * u * v, B * u - u * u * v])

    eq = cn.equilibria(f, [A, 0.1], 0.1 * A, p_min=0.0, p_max=2 + A * A)
    hb = eq.special[eq.special["type"] == "HB"]
    assert len(hb) == 1 and len(eq.special) == 1
    assert rel(hb["p"].iloc[0], 1 + A * A) < 1e-8
    assert rel(hb["period"].iloc[0], 2 * np.pi / A) < 1e-8
    assert hb["l1"].iloc[0] < 0
    assert np.allclose(eq.points["x0"], A) and np.allclose(eq.points["x1"], eq.points["p"] / A)


# ----------------------------------------------------------------------------- options, limits
def test_directions_and_point_limit():
    """'forward' follows increasing p only; max_points ends the run with POINT_LIMIT and keeps
    the partial branch."""
    f = lambda x, p: np.array([p - x[0] ** 2])
    fw = cn.equilibria(f, [1.0], 1.0, p_min=0.0, p_max=3.0, directions="forward")
    assert fw.p.min() == 1.0 and fw.p[-1] == 3.0 and list(fw.statuses) == ["forward"]
    short = cn.equilibria(f, [1.0], 1.0, p_min=-1.0, p_max=3.0, max_points=5, ds=0.01)
    assert short.statuses["forward"] == Status.POINT_LIMIT and len(short) == 9
    assert "point limit" in short.message


def test_mid_branch_failure_keeps_partial_result():
    """f becomes NaN beyond p = 0.5: the branch ends with a status, not an exception."""
    def f(x, p):
        return np.array([p - x[0]]) if p < 0.5 else np.array([np.nan])

    eq = cn.equilibria(f, [0.0], 0.0, p_min=-1.0, p_max=1.0)
    assert eq.statuses["forward"] == Status.STEP_COLLAPSED
    assert eq.statuses["backward"] == Status.RANGE_LEFT
    assert 0.49 < eq.p.max() < 0.5 and eq.p.min() == -1.0
    assert "ds_min" in eq.message


def test_scale_and_exact_jacobian_give_same_points():
    """User Jacobian and dfdp, and arclength scaling, do not change the located points."""
    jac = lambda u, p: np.array([[-1 - p * np.exp(u[1]), p * (1 - u[0]) * np.exp(u[1])],
                                 [-14 * p * np.exp(u[1]), -1 + 14 * p * (1 - u[0]) * np.exp(u[1]) - 2]])
    dfdp = lambda u, p: np.array([(1 - u[0]) * np.exp(u[1]), 14 * (1 - u[0]) * np.exp(u[1])])
    eq = cn.equilibria(ab, [0.0, 0.0], 0.0, p_min=0.0, p_max=0.2, jac=jac, dfdp=dfdp,
                       scale=[1.0, 5.0, 0.1])
    assert eq.special["type"].tolist() == ["LP", "LP", "HB"]
    assert np.allclose(eq.special["p"], [0.105739, 0.0889318, 0.130900], rtol=1e-5)


def test_vectorized_n15_uses_block_calls():
    """A 15-state chain with a fold (x0' = p - x0^2 coupled into a stable chain) with a vectorized f:
    the finite-difference Jacobians take all 15 columns in one call, so the number of calls of f per
    branch point stays far below the 16 a point-wise Jacobian alone would need (speed itself is
    measured in studies/bench_continuation.py, not in a timed test)."""
    n = 15
    calls = {"n": 0}

    def f(X, p):
        calls["n"] += 1
        Y = -X.copy()
        Y[0] = p - X[0] ** 2
        Y[1:] += 0.5 * X[:-1] + 0.1 * X[:-1] ** 2
        return Y

    x0 = np.zeros(n)
    x0[0] = 2.0
    for i in range(1, n):
        x0[i] = 0.5 * x0[i - 1] + 0.1 * x0[i - 1] ** 2
    eq = cn.equilibria(f, x0, 4.0, p_min=-1.0, p_max=9.0, vectorized=True, ds=0.02, ds_max=0.05)
    assert len(eq) > 200
    assert eq.special["type"].tolist() == ["LP"] and abs(eq.special["p"][0]) < 1e-9
    per_point = calls["n"] / len(eq)
    assert per_point < 12, f"{calls['n']} calls of f for {len(eq)} points"


# ----------------------------------------------------------------------------- errors
@pytest.mark.parametrize("x0, msg", [(np.zeros((2, 2)), "1-D"), ([], "1-D")])
def test_bad_x0_shape(x0, msg):
    with pytest.raises(ContinuationError, match=msg):
        cn.equilibria(ab, x0, 0.0, p_min=0.0, p_max=0.2)


def test_f_wrong_size_nan_and_range_errors():
    with pytest.raises(ContinuationError, match="expected 3"):
        cn.equilibria(ab, [0.0, 0.0, 0.0], 0.0, p_min=0.0, p_max=0.2)
    with pytest.raises(ContinuationError, match="not finite"):
        cn.equilibria(lambda x, p: np.array([np.nan, 0.0]), [0.0, 0.0], 0.0)
    with pytest.raises(ContinuationError, match="outside"):
        cn.equilibria(ab, [0.0, 0.0], 0.5, p_min=0.0, p_max=0.2)
    with pytest.raises(ContinuationError, match="directions"):
        cn.equilibria(ab, [0.0, 0.0], 0.0, directions="up")


def test_start_far_from_any_equilibrium():
    """x' = 1 + x^2 has no equilibrium: Newton fails and the error says so."""
    with pytest.raises(ContinuationError, match="no equilibrium near x0"):
        cn.equilibria(lambda x, p: np.array([1.0 + x[0] ** 2 + p]), [3.0], 0.0)


def test_switch_needs_bp_row(ab_branch):
    with pytest.raises(ContinuationError, match="BP"):
        ab_branch.switch(ab_branch.special.iloc[0])


def test_switch_at_asymmetric_branch_points():
    """f = (x - p^2 + 1)(x - p)(1 + 0.3 x^2): the line x = p meets the parabola x = p^2 - 1 at
    p = (1 +- sqrt 5)/2 (transversal crossings, i.e. simple branch points; Allgower & Georg 1990,
    sec. 8.1); switching from the line at either point lands on the parabola."""
    f = lambda x, p: np.array([(x[0] - p * p + 1) * (x[0] - p) * (1 + 0.3 * x[0] ** 2)])
    eq = cn.equilibria(f, [-2.0], -2.0, p_min=-2.0, p_max=3.0)
    sp = eq.special
    assert sp["type"].tolist() == ["BP", "BP"]
    assert np.allclose(sp["p"], [(1 - 5**0.5) / 2, (1 + 5**0.5) / 2], rtol=1e-9)
    assert (sp["residual"] < 1e-10).all()
    for i in range(2):
        other = eq.switch(i)
        assert np.max(np.abs(other.x[:, 0] - other.p**2 + 1)) < 1e-8
        assert sorted([other.p[0], other.p[-1]]) == [-2.0, 3.0]
        assert "LP" not in other.special["type"].tolist()


def test_switch_follows_the_new_branch_both_ways_whatever_the_parent_direction():
    import b1ctrl.continuation as cn

    def f(x, p):
        return np.array([p * x[0] - x[0] ** 3])

    eq = cn.equilibria(f, [0.0], -1.0, p_min=-1.0, p_max=1.0, directions="forward", ds=0.05, ds_max=0.05)
    bp = [s for s in eq.special_points if s.type == "BP"]
    assert len(bp) == 1 and abs(bp[0].p) < 1e-8
    new = eq.switch(bp[0])
    x = new.points["x0"].to_numpy()
    assert x.max() > 0.9 and x.min() < -0.9          # both halves of the pitchfork, up to p = 1
    one = eq.switch(bp[0], direction="forward")      # an explicit direction is kept
    xo = one.points["x0"].to_numpy()
    assert (xo.max() > 0.9) != (xo.min() < -0.9)


def test_forward_on_a_switched_branch_is_increasing_p_or_the_largest_component():
    """'forward' on a switched branch starts along the second null direction with a positive p
    component; where it has none (a pitchfork: the new branch leaves at constant p), with its
    largest component positive (here x increasing)."""
    import b1ctrl.continuation as cn

    pitch = lambda x, p: np.array([p * x[0] - x[0] ** 3])
    eq = cn.equilibria(pitch, [0.0], -1.0, p_min=-1.0, p_max=1.0, directions="forward",
                       ds=0.05, ds_max=0.05)
    bp = [s for s in eq.special_points if s.type == "BP"][0]
    up = eq.switch(bp, direction="forward").points["x0"].to_numpy()
    down = eq.switch(bp, direction="backward").points["x0"].to_numpy()
    assert up.max() > 0.9 and up.min() > -1e-6
    assert down.min() < -0.9 and down.max() < 1e-6
    # the vertical branch p = 0 of x' = x p, crossed by x = 0: forward along +p
    cross = lambda x, p: np.array([x[0] * p])
    eq = cn.equilibria(cross, [-1.0], 0.0, p_min=-1.0, p_max=1.0, directions="forward",
                       ds=0.05, ds_max=0.05, max_points=60)
    bps = [s for s in eq.special_points if s.type == "BP"]
    assert len(bps) == 1 and abs(bps[0].x[0]) < 1e-8
    fw = eq.switch(bps[0], direction="forward")
    assert abs(fw.p[-1] - 1.0) < 1e-12 and np.all(np.abs(fw.x[:, 0]) < 1e-8)


def counting(f):
    """``f(x, p)`` with a call counter ``.calls`` (also used by test_continuation_kernels)."""
    def g(x, p):
        g.calls += 1
        return f(x, p)
    g.calls = 0
    return g


def scalar_parameter(f):
    """``f(x, p)`` that only takes a scalar parameter (``float(p)`` fails on an array)."""
    return lambda x, p: f(x, float(p))


def test_parameter_arrays_probed_with_silent_fallback():
    """A vectorized f that broadcasts a parameter array (one value per column) gets a whole
    difference Jacobian in one call; one that needs a scalar parameter (float(p)) or mixes the
    columns is found out on the probe and keeps the grouped calls; the Jacobians and the branches
    agree exactly."""
    from b1ctrl.continuation.testfunctions import FunctionSystem

    arrays, scalar_p = counting(ab), scalar_parameter(ab)

    def mixing(u, p):    # a parameter array broadcasts, but against the wrong columns
        return ab(u, np.mean(p) if np.ndim(p) else p)

    x, pr = np.array([0.1, 0.4]), np.array([0.12])
    ref = FunctionSystem(scalar_p, 2, vectorized=True)
    J0 = ref.jac(x, pr)
    assert ref._param_cols is False
    for f, expect in ((arrays, True), (mixing, False)):
        sys = FunctionSystem(f, 2, vectorized=True)
        assert np.array_equal(sys.jac(x, pr), J0) and sys._param_cols is expect
        assert np.array_equal(sys.jac(x, pr), J0)
    sys = FunctionSystem(arrays, 2, vectorized=True)
    sys.jac(x, pr)
    arrays.calls = 0
    sys.jac(x, pr)
    assert arrays.calls == 1
    kw = dict(p_min=0.0, p_max=0.2, vectorized=True)
    a, b = cn.equilibria(arrays, [0.0, 0.0], 0.0, **kw), cn.equilibria(scalar_p, [0.0, 0.0], 0.0, **kw)
    assert np.array_equal(a.p, b.p) and np.array_equal(a.special.p, b.special.p)
