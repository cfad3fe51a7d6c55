"""Tests of periodic-orbit continuation (:mod:`b1ctrl.continuation.periodic`).

Reference values and where they come from are given in each test's docstring.
Independent cross-checks use scipy's ``solve_ivp`` (simulation and variational
equations) rather than the collocation code under test.
"""
import numpy as np
import pandas as pd
import pytest
from scipy.integrate import solve_ivp

from b1ctrl import continuation as cn
from b1ctrl.continuation import ContinuationError, Status


# ------------------------------------------------------------------ test systems
def hopf_nf(X, p):
    """Hopf normal form x' = p x - y - x r^2, y' = x + p y - y r^2 (works on (2,) and (2,k))."""
    x, y = X[0], X[1]
    r2 = x * x + y * y
    return np.array([p * x - y - x * r2, x + p * y - y * r2])


def hopf_nf_jac(X, p):
    x, y = X[0], X[1]
    J = np.array([[p - 3 * x * x - y * y, -1 - 2 * x * y],
                  [1 - 2 * x * y, p - x * x - 3 * y * y]])
    return np.moveaxis(J, (0, 1), (-2, -1)) if J.ndim == 3 else J


def quintic(X, p):
    """Subcritical Hopf with restabilisation: r' = r (p + r^2 - r^4), theta' = 1."""
    x, y = X[0], X[1]
    r2 = x * x + y * y
    g = p + r2 - r2 * r2
    return np.array([g * x - y, x + g * y])


def ns_bp(X, p):
    """Hopf normal form in (x, y) times a linear focus (u, v) and a pitchfork in w.

    On the orbit u = v = w = 0 the Floquet multipliers are exp(2 pi (p - 1/2 +- i sqrt 2))
    (NS at p = 1/2) and exp(2 pi (p - 0.7)) (BP at p = 0.7, no fold).
    """
    x, y, u, v, w = X
    r2 = x * x + y * y
    s, w2 = p - 0.5, np.sqrt(2.0)
    return np.array([p * x - y - x * r2, x + p * y - y * r2,
                     s * u - w2 * v, w2 * u + s * v, (p - 0.7) * w - w ** 3])


def ab(X, p1, p2=14.0, p3=2.0):
    """AUTO-07p demo 'ab' (Doedel's manual, 'ab: a chemical reactor')."""
    u1, u2 = X[0], X[1]
    e = np.exp(u2)
    return np.array([-u1 + p1 * (1 - u1) * e, -u2 + p1 * p2 * (1 - u1) * e - p3 * u2])


def lorenz(X, rho, s=10.0, b=8.0 / 3.0):
    x, y, z = X[0], X[1], X[2]
    return np.array([s * (y - x), rho * x - y - x * z, x * y - b * z])


def rossler(X, c, a=0.2, b=0.2):
    x, y, z = X[0], X[1], X[2]
    return np.array([-y - z, x + a * y, b + z * (x - c)])


def _flow(f, p):
    return lambda t, x: np.asarray(f(x, p), dtype=float)


def _monodromy(f, p, x0, T, n):
    """Monodromy matrix by the variational equations (central-FD Jacobian, solve_ivp)."""
    def rhs(t, z):
        x = z[:n]
        Phi = z[n:].reshape(n, n)
        J = np.empty((n, n))
        for j in range(n):
            h = 1e-6 * max(1.0, abs(x[j]))
            e = np.zeros(n)
            e[j] = h
            J[:, j] = (f(x + e, p) - f(x - e, p)) / (2 * h)
        return np.concatenate([f(x, p), (J @ Phi).ravel()])
    z0 = np.concatenate([x0, np.eye(n).ravel()])
    s = solve_ivp(rhs, [0, T], z0, rtol=1e-11, atol=1e-12, method="DOP853")
    return s.y[:n, -1], s.y[n:, -1].reshape(n, n)


def _section_period(f, p, x0, t_end, comp=0):
    """Mean return time to the section x_comp = x0_comp (upward) from a simulation."""
    fl = _flow(f, p)
    c0 = x0[comp]
    up = np.sign(fl(0, x0)[comp])
    ev = lambda t, x: x[comp] - c0
    ev.direction = up
    s = solve_ivp(fl, [0, t_end], x0, rtol=1e-11, atol=1e-12, events=ev, method="DOP853")
    te = s.t_events[0]
    te = te[te > 1e-6]
    return np.diff(te)


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def hopf_eq():
    return cn.equilibria(hopf_nf, [0.0, 0.0], -0.5, p_min=-1, p_max=1, state_names=["x", "y"])


@pytest.fixture(scope="module")
def ab_eq():
    return cn.equilibria(ab, [0.0, 0.0], 0.0, p_min=0.0, p_max=0.3, state_names=["u1", "u2"])


@pytest.fixture(scope="module")
def ab_po(ab_eq):
    hb = ab_eq.special[ab_eq.special.type == "HB"].iloc[0]
    return cn.periodic(ab, ab_eq, hb, p_min=0.0, p_max=0.3, ntst=80, ncol=4, vectorized=True,
                       ds=0.05, ds_max=1.0, period_max=25.0)


@pytest.fixture(scope="module")
def rossler_po():
    c0 = 2.5
    s = solve_ivp(_flow(rossler, c0), [0, 300], [1.0, 1.0, 0.0], rtol=1e-10, atol=1e-12,
                  dense_output=True)
    t = np.linspace(250.0, 257.0, 1401)
    return cn.periodic(rossler, orbit=(t, s.sol(t).T), p0=c0, p_min=2.0, p_max=4.0, ntst=40,
                       vectorized=True, ds=0.05, ds_max=0.5, state_names=["x", "y", "z"])


# ------------------------------------------------------------------ tests
def test_hopf_normal_form_exact(hopf_eq):
    """Exact orbits r = sqrt(p), T = 2 pi, multipliers {1, exp(-4 pi p)}.

    Reference: Kuznetsov, Elements of Applied Bifurcation Theory, 3rd ed., sec. 3.4
    (normal form of the Hopf bifurcation; radial linearisation -2p).
    Non-vectorised f with the finite-difference Jacobian.
    """
    hb = hopf_eq.special.index[hopf_eq.special.type == "HB"][0]
    po = cn.periodic(hopf_nf, hopf_eq, hb, p_min=-1, p_max=1.0, ntst=20, ncol=4, ds=0.05,
                     ds_max=0.2)
    P = po.points
    assert po.status == Status.RANGE_LEFT
    assert abs(P.p.iloc[-1] - 1.0) < 1e-10
    assert len(P) > 8 and P.p.min() > 0
    assert np.max(np.abs(P.amplitude - np.sqrt(P.p))) < 1e-8
    assert np.max(np.abs(P.period - 2 * np.pi)) < 1e-9
    assert np.allclose(P.max_x, np.sqrt(P.p), atol=1e-8)
    assert np.allclose(P.min_y, -np.sqrt(P.p), atol=1e-8)
    mu2 = np.array([m[1] for m in P.multipliers])
    assert np.max(np.abs(mu2 - np.exp(-4 * np.pi * P.p))) < 1e-7
    assert P.trivial_multiplier_error.max() < 1e-6
    assert P.stable.all() and (P.n_unstable == 0).all()
    assert po.special.empty
    t, X = po.orbit(len(P) - 1)
    assert abs(t[-1] - 2 * np.pi) < 1e-9 and X.shape == (t.size, 2)
    assert np.allclose(np.hypot(X[:, 0], X[:, 1]), 1.0, atol=1e-9)
    t2, X2 = po.orbit(3, n_points=50)
    assert t2.shape == (50,) and X2.shape == (50, 2)
    assert po.state_names == ["x", "y"] and "max_x" in P and "min_y" in P


def test_vectorized_and_jac_agree(hopf_eq):
    """vectorized f, analytic jac and FD Jacobian give the same branch (to Newton tolerance)."""
    hb = hopf_eq.special.iloc[0]
    kw = dict(p_min=-1, p_max=0.5, ntst=16, ds=0.05, ds_max=0.2, adapt_mesh=False)
    a = cn.periodic(hopf_nf, hopf_eq, hb, **kw)
    b = cn.periodic(hopf_nf, hopf_eq, hb, vectorized=True, **kw)
    c = cn.periodic(hopf_nf, hopf_eq, hb, vectorized=True, jac=hopf_nf_jac, **kw)
    d = cn.periodic(hopf_nf, hopf_eq, hb, jac=hopf_nf_jac, **kw)
    for o in (b, c, d):
        assert len(o.points) == len(a.points)
        assert np.allclose(o.points.p, a.points.p, atol=1e-8)
        assert np.allclose(o.points.amplitude, a.points.amplitude, atol=1e-8)


def test_lpc_quintic_exact():
    """LPC of r' = r (p + r^2 - r^4): fold at p = -1/4, r^2 = 1/2, T = 2 pi (exact).

    Subcritical Hopf at p = 0 (l1 > 0), unstable small orbits for -1/4 < p < 0 that fold
    into the stable large orbits (Kuznetsov, 3rd ed., sec. 8.3, Bautin normal form).
    """
    eq = cn.equilibria(quintic, [0.0, 0.0], -0.5, p_min=-1, p_max=1, state_names=["x", "y"])
    po = cn.periodic(quintic, eq, eq.special.iloc[0], p_min=-1, p_max=0.5, ntst=30,
                     vectorized=True, ds=0.05, ds_max=0.2)
    sp = po.special
    assert list(sp.type) == ["LPC"]
    assert abs(sp.p.iloc[0] + 0.25) < 1e-8
    assert abs(sp.period.iloc[0] - 2 * np.pi) < 1e-8
    i = int(sp["index"].iloc[0])
    assert abs(po.points.amplitude.iloc[i] - np.sqrt(0.5)) < 1e-6
    P = po.points
    assert not P.stable.iloc[1] and P.stable.iloc[-1]
    assert po.points.type.iloc[i] == "LPC"


def test_point_limit_counts_steps_not_inserted_special_points():
    """max_points counts continuation steps, as AUTO's NMX: a located LPC is an extra row
    of the branch and does not shorten it (the same steps with and past the fold)."""
    eq = cn.equilibria(quintic, [0.0, 0.0], -0.5, p_min=-1, p_max=1, state_names=["x", "y"])
    hb = eq.special.iloc[0]
    opts = dict(p_min=-1, p_max=0.5, ntst=30, vectorized=True, ds=0.05, ds_max=0.2)
    full = cn.periodic(quintic, eq, hb, **opts)
    i = int(full.special["index"].iloc[0])
    n = i + 2  # steps: two past the fold, short of the range end
    assert n + 2 < len(full.points)
    po = cn.periodic(quintic, eq, hb, max_points=n, **opts)
    assert po.status == Status.POINT_LIMIT
    assert list(po.special.type) == ["LPC"]
    assert len(po.points) == n + 2  # the start, n steps, the inserted LPC
    assert (po.points.type == "LPC").sum() == 1
    np.testing.assert_allclose(po.points.p.values, full.points.p.values[:n + 2], rtol=0, atol=1e-12)


def quintic_w(X, p, rc2=0.51):
    """:func:`quintic` times a pitchfork in w whose coefficient r^2 - rc2 vanishes on the
    orbit r^2 = rc2, just past the fold r^2 = 1/2: a periodic branch point at
    p = -rc2 + rc2^2 (= -0.2499), 1e-4 in p and 0.007 in amplitude from the LPC at -1/4."""
    x, y, w = X[0], X[1], X[2]
    r2 = x * x + y * y
    g = p + r2 - r2 * r2
    return np.array([g * x - y, x + g * y, (r2 - rc2) * w - w ** 3])


@pytest.mark.parametrize("ds_max", [0.05, 0.2])
def test_branch_point_in_the_same_step_as_a_fold(ds_max):
    """A BP next to an LPC is located too, not hidden by the fold in the same step."""
    eq = cn.equilibria(quintic_w, [0.0, 0.0, 0.0], -0.5, p_min=-1, p_max=1)
    hb = eq.special[eq.special.type == "HB"].iloc[0]
    po = cn.periodic(quintic_w, eq, hb, p_min=-1, p_max=0.5, ntst=30, vectorized=True, ds=0.05,
                     ds_max=ds_max)
    sp = po.special
    assert list(sp.type) == ["LPC", "BP"]
    lpc, bp = sp.iloc[0], sp.iloc[1]
    assert abs(lpc.p + 0.25) < 1e-8
    assert abs(bp.p - (-0.51 + 0.51 ** 2)) < 1e-8
    assert abs(bp.period - 2 * np.pi) < 1e-8 and bp.residual < 1e-10
    i = int(bp["index"])
    assert abs(po.points.amplitude.iloc[i] - np.sqrt(0.51)) < 1e-6


@pytest.mark.parametrize("terr_end, found", [(5e-4, True), (4e-3, True), (2e-2, False)])
def test_pd_is_searched_for_where_the_trivial_multiplier_is_off_by_less_than_ten_tolerances(
        terr_end, found):
    """A multiplier crossing -1 between two ends whose trivial multipliers are off by up to
    10 x floquet_tol is a PD crossing (next to a fold of the aircraft's LCO branch an end at
    1.1e-3 hid a PD that a 4x finer mesh finds at the same place); beyond it is not searched
    for (near a homoclinic orbit the multipliers are noise), and no BP is searched for unless
    both ends are within floquet_tol."""
    from types import SimpleNamespace
    from b1ctrl.continuation.periodic import _PeriodicProblem

    def end(mu_pd, terr, det_sign):
        mu = np.array([1.0 + terr, mu_pd, 0.3 + 0.2j, 0.3 - 0.2j])
        return SimpleNamespace(t=np.array([0.0, 1.0]), data={"mu": mu, "det_sign": det_sign})

    pb = object.__new__(_PeriodicProblem)
    pb.o = {"detect": ("LPC", "PD", "NS", "BP"), "fold_tol": 1e-6, "floquet_tol": 1e-3}
    A, B = end(-0.9, 2e-4, 1), end(-1.1, terr_end, -1)
    kinds = [c.kind for c in pb.crossings(A, B, False)]
    assert ("PD" in kinds) is found
    assert ("BP" in kinds) is (terr_end <= 1e-3)


def test_chord_corrector_finds_the_same_exact_points_with_fewer_condensations(monkeypatch):
    """``newton='chord'``: one condensation at the predictor and one at the solution per step
    instead of one per iterate; the LPC and the BP next to it are the exact ones all the same,
    and the step control follows full Newton's count (the same number of steps to 10 %)."""
    from b1ctrl.continuation import condensation as cnd
    calls = []
    orig = cnd.condense

    def counting(*a, **kw):
        calls.append(1)
        return orig(*a, **kw)

    monkeypatch.setattr(cnd, "condense", counting)
    eq = cn.equilibria(quintic_w, [0.0, 0.0, 0.0], -0.5, p_min=-1, p_max=1)
    hb = eq.special[eq.special.type == "HB"].iloc[0]
    opts = dict(p_min=-1, p_max=0.5, ntst=30, vectorized=True, ds=0.05, ds_max=0.05)
    runs = {}
    for newton in ("full", "chord"):
        calls.clear()
        po = cn.periodic(quintic_w, eq, hb, newton=newton, **opts)
        runs[newton] = (po, len(calls))
    (full, n_full), (chord, n_chord) = runs["full"], runs["chord"]
    assert list(chord.special.type) == list(full.special.type) == ["LPC", "BP"]
    lpc, bp = chord.special.iloc[0], chord.special.iloc[1]
    assert abs(lpc.p + 0.25) < 1e-8 and abs(lpc.period - 2 * np.pi) < 1e-8
    assert abs(bp.p - (-0.51 + 0.51 ** 2)) < 1e-8 and bp.residual < 1e-10
    assert abs(len(chord.points) - len(full.points)) <= 0.1 * len(full.points)
    assert n_chord < 0.85 * n_full      # 162 against 199 (steps of 2-3 iterations here)
    with pytest.raises(ContinuationError, match="newton must be 'chord' or 'full'"):
        cn.periodic(quintic_w, eq, hb, newton="quasi", **opts)


def test_newton_count_of_the_chord_follows_quadratic_convergence():
    """The step control's count from the chord's updates: d1 = C d0^2, then d_k+1 = C d_k^2."""
    from b1ctrl.continuation.driver import _newton_count
    # d0 = 1e-2, d1 = 1e-4 (C = 1): Newton's next updates 1e-8, 1e-16 -> 4 updates to 1e-10
    assert _newton_count([1e-2, 1e-4, 1e-6, 1e-8, 1e-10, 1e-12], 1e-10, 12) == 4
    assert _newton_count([1e-11], 1e-10, 12) == 1
    assert _newton_count([1e-3, 1e-11], 1e-10, 12) == 2
    # C = 5: Newton's 5e-2, 1.25e-2, 7.8e-4, 3.1e-6, 4.8e-11 -> 6; at most max_newton
    assert _newton_count([1e-1, 5e-2, 2.5e-2, 1e-11], 1e-10, 12) == 6
    assert _newton_count([1e-1, 5e-2, 2.5e-2, 1e-11], 1e-10, 5) == 5


def test_detect_selects_the_special_point_types():
    """``detect`` as a list of types: the others are not searched for (AUTO's ILP/ISP)."""
    eq = cn.equilibria(quintic_w, [0.0, 0.0, 0.0], -0.5, p_min=-1, p_max=1)
    hb = eq.special[eq.special.type == "HB"].iloc[0]
    opts = dict(p_min=-1, p_max=0.5, ntst=30, vectorized=True, ds=0.05, ds_max=0.2)
    assert list(cn.periodic(quintic_w, eq, hb, detect=("PD", "NS", "BP"), **opts).special.type) == ["BP"]
    assert list(cn.periodic(quintic_w, eq, hb, detect=["lpc"], **opts).special.type) == ["LPC"]
    assert len(cn.periodic(quintic_w, eq, hb, detect=False, **opts).special) == 0
    with pytest.raises(ContinuationError, match="unknown periodic special-point type"):
        cn.periodic(quintic_w, eq, hb, detect=("LP",), **opts)


def test_ns_and_bp_exact():
    """NS at p = 1/2 (multipliers exp(+-2 pi i sqrt 2)) and BP at p = 0.7 (mu = +1, no fold).

    Exact by construction of :func:`ns_bp` (product system).
    """
    eq = cn.equilibria(ns_bp, np.zeros(5), -0.5, p_min=-1, p_max=0.2)
    po = cn.periodic(ns_bp, eq, eq.special.iloc[0], p_min=-1, p_max=1.0, ntst=20,
                     vectorized=True, ds=0.05, ds_max=0.2)
    sp = po.special.set_index("type")
    assert set(sp.index) == {"NS", "BP"}
    assert abs(sp.loc["NS", "p"] - 0.5) < 1e-8
    mu = sp.loc["NS", "multiplier"]
    ref = np.exp(2j * np.pi * np.sqrt(2.0))
    assert min(abs(mu - ref), abs(mu - np.conj(ref))) < 1e-7
    assert abs(sp.loc["BP", "p"] - 0.7) < 1e-6
    assert po.points.trivial_multiplier_error.max() < 1e-6


def test_ab_demo_branch(ab_eq, ab_po):
    """AUTO-07p demo 'ab' (p2 = 14, p3 = 2): periodic branch from the HB at p1 = 0.130900.

    Reference: AUTO-07p demo 'ab' output (Doedel et al., AUTO-07p manual): HB at
    PAR(1) = 0.1309 with period 1.56775. Continuing in p1 the branch consists of stable
    orbits whose period grows monotonically while p1 decreases to p1 = 0.1055070...,
    where it ends at a homoclinic orbit (no LPC on this branch; computed here, see the
    report). Cross-check: solve_ivp simulations at three points of the branch give the
    same period to 1e-4 and confirm stability (the simulation stays on the orbit).
    """
    hb = ab_eq.special[ab_eq.special.type == "HB"].iloc[0]
    assert abs(hb.p - 0.130900) < 5e-6
    P = ab_po.points
    assert abs(P.period.iloc[0] - 1.56775) < 1e-4
    assert ab_po.status == Status.PERIOD_LIMIT
    assert abs(P.p.iloc[-1] - 0.105507) < 2e-6
    assert "LPC" not in set(ab_po.special.type)
    assert np.all(np.diff(P.p) < 1e-9)
    reg = P[P.period < 10]
    assert reg.trivial_multiplier_error.max() < 1e-6
    assert reg.stable.all()
    for T_target in (2.0, 3.0, 5.0):
        i = int(np.argmin(np.abs(P.period - T_target)))
        t, X = ab_po.orbit(i)
        T, p1 = P.period.iloc[i], P.p.iloc[i]
        dT = _section_period(ab, p1, X[0], 12 * T, comp=1)
        assert len(dT) >= 10
        assert np.max(np.abs(dT - T)) < 1e-4
        s = solve_ivp(_flow(ab, p1), [0, 10 * T], X[0], rtol=1e-11, atol=1e-12, method="DOP853")
        assert np.linalg.norm(s.y[:, -1] - X[0]) < 1e-4 * max(1, np.abs(X).max())


def test_lorenz_homoclinic():
    """Lorenz (sigma = 10, beta = 8/3): subcritical HB at rho = 470/19, T = 0.652830; the
    unstable orbits shrink in rho and end at the homoclinic orbit at rho = 13.9266
    (Sparrow, The Lorenz Equations, 1982: rho ~ 13.926; AUTO-07p demo 'lor').
    """
    rho0 = 20.0
    xe = np.sqrt(8.0 / 3.0 * (rho0 - 1))
    eq = cn.equilibria(lorenz, [xe, xe, rho0 - 1], rho0, p_min=1.5, p_max=30,
                       state_names=["x", "y", "z"])
    hb = eq.special[eq.special.type == "HB"].iloc[0]
    assert abs(hb.p - 470 / 19) < 1e-6
    po = cn.periodic(lorenz, eq, hb, p_min=5, p_max=30, ntst=80, vectorized=True, ds=0.1,
                     ds_max=2.0, period_max=25.0)
    P = po.points
    assert abs(P.period.iloc[0] - 0.652830) < 1e-5
    assert po.status == Status.PERIOD_LIMIT
    assert P.period.iloc[-1] > 25.0
    assert abs(P.p.iloc[-1] - 13.9266) < 1e-3
    assert (P.n_unstable >= 1).all()
    assert P[P.period < 3].trivial_multiplier_error.max() < 1e-6
    assert "max_z" in P


def test_homoclinic_end_of_the_lorenz_family():
    """With ``homoclinic_tol`` the same Lorenz family ends as a homoclinic orbit once its period
    has grown by half within a band of rho (here 1e-3 relative): before the period limit, with
    the band's midpoint within the band of rho = 13.9266 (Sparrow 1982); without it the period
    limit ends it (test_lorenz_homoclinic), and bad values are refused."""
    rho0 = 20.0
    xe = np.sqrt(8.0 / 3.0 * (rho0 - 1))
    eq = cn.equilibria(lorenz, [xe, xe, rho0 - 1], rho0, p_min=1.5, p_max=30)
    hb = eq.special[eq.special.type == "HB"].iloc[0]
    po = cn.periodic(lorenz, eq, hb, p_min=5, p_max=30, ntst=80, vectorized=True, ds=0.1,
                     ds_max=2.0, period_max=25.0, homoclinic_tol=1e-3)
    assert po.status == Status.HOMOCLINIC, po.message
    T = po.points.period.to_numpy()
    assert T[-1] < 25.0
    # the trailing orbits whose period grew by half lie in the band the message gives
    lo, hi = [float(v) for v in po.message.split("p in [")[1].split("]")[0].split(",")]
    tail = po.points.p.to_numpy()[T >= T[-1] / 1.5 - 1e-12]
    assert hi - lo <= 1e-3 * 13.93 and lo <= tail.min() and tail.max() <= hi
    assert abs(0.5 * (lo + hi) - 13.9266) < 1e-3 * 13.93
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ContinuationError, match="homoclinic_tol"):
            cn.periodic(lorenz, eq, hb, p_min=5, p_max=30, homoclinic_tol=bad)
    with pytest.raises(ContinuationError, match="homoclinic_growth"):
        cn.periodic(lorenz, eq, hb, p_min=5, p_max=30, homoclinic_tol=1e-3, homoclinic_growth=1.0)


def test_rossler_period_doubling(rossler_po):
    """Rossler (a = b = 0.2) in c: first PD near c = 2.83, on the doubled branch the next
    PD near c = 3.84 (period-doubling cascade c = 2.83, 3.84, ...; Strogatz, Nonlinear
    Dynamics and Chaos, sec. 12.3; Kuznetsov 3rd ed. ch. 10 exercises).

    Values computed here: c_PD1 = 2.832445, c_PD2 = 3.837358. Independent cross-check:
    the variational equations integrated by solve_ivp along the located orbit give a
    multiplier -1 to 1e-6 (|d mu / dc| = O(1), so c is accurate to ~1e-6 relative).
    """
    po = rossler_po
    pd1 = po.special[po.special.type == "PD"]
    assert len(pd1) == 1
    r1 = pd1.iloc[0]
    assert abs(r1.p - 2.83) < 0.01 and abs(r1.multiplier + 1) < 1e-6
    _check_pd_with_ivp(po, r1)
    assert po.points.trivial_multiplier_error.max() < 1e-6
    # switch to the period-doubled branch
    po2 = cn.periodic(rossler, po, r1, p_min=2.0, p_max=3.95, vectorized=True, ds=0.05,
                      ds_max=0.5)
    P2 = po2.points
    assert abs(P2.period.iloc[0] - 2 * r1.period) < 1e-3
    assert P2.p.iloc[-1] > 3.9 and po2.status == Status.RANGE_LEFT
    pd2 = po2.special[po2.special.type == "PD"]
    assert len(pd2) == 1
    r2 = pd2.iloc[0]
    assert abs(r2.p - 3.84) < 0.01
    _check_pd_with_ivp(po2, r2)
    # the doubled orbit is not the original traversed twice: its max x differs
    i = int(np.argmin(np.abs(po.points.p - r2.p)))
    assert abs(P2.max_x.iloc[int(r2["index"])] - po.points.max_x.iloc[i]) > 0.05
    assert P2.trivial_multiplier_error.max() < 1e-6
    assert P2.stable.iloc[2]  # the period-2 orbit is born stable (supercritical PD)


def _check_pd_with_ivp(po, row):
    i = int(row["index"])
    t, X = po.orbit(i)
    xT, M = _monodromy(rossler, row.p, X[0], row.period, 3)
    assert np.linalg.norm(xT - X[0]) < 1e-6
    mu = np.linalg.eigvals(M)
    assert np.min(np.abs(mu + 1)) < 1e-6


def test_orbit_start_recovers_branch(ab_eq):
    """Start from a simulated stable 'ab' orbit at p1 = 0.12 and recover the Hopf branch.

    Reference: the branch started at the HB and stopped exactly on p_min (the boundary
    point is located by secant), compared at p1 = 0.12 and p1 = 0.118.
    """
    p1 = 0.12
    s = solve_ivp(_flow(ab, p1), [0, 200], [0.5, 2.0], rtol=1e-10, atol=1e-12,
                  dense_output=True)
    t = np.linspace(150.0, 153.0, 600)  # a bit more than one period (T ~ 2.67)
    po = cn.periodic(ab, orbit=(t, s.sol(t).T), p0=p1, p_min=0.118, p_max=0.125, ntst=40,
                     vectorized=True, ds=0.02, ds_max=0.2, direction=-1,
                     state_names=["u1", "u2"])
    P = po.points
    assert abs(P.p.iloc[0] - p1) < 1e-12
    assert po.status == Status.RANGE_LEFT and abs(P.p.iloc[-1] - 0.118) < 1e-10
    assert (P.n_unstable == 0).all()
    hb = ab_eq.special[ab_eq.special.type == "HB"].iloc[0]
    for pend, k in ((0.12, 0), (0.118, -1)):
        ref = cn.periodic(ab, ab_eq, hb, p_min=pend, p_max=0.3, ntst=40, vectorized=True,
                          ds=0.05, ds_max=0.5)
        assert ref.status == Status.RANGE_LEFT
        assert abs(ref.points.p.iloc[-1] - pend) < 1e-10
        assert abs(ref.points.period.iloc[-1] - P.period.iloc[k]) < 1e-6
        # profile extrema between nodes are only O(h^(m+1)) accurate: compare within the
        # reported error estimates (the period is superconvergent, checked above to 1e-6)
        tol = 3 * (ref.points.error_estimate.iloc[-1] + P.error_estimate.iloc[k]) * 10.0
        assert abs(ref.points.max_u2.iloc[-1] - P.max_u2.iloc[k]) < tol


def test_orbit_start_hopf_nf_exact():
    """Orbit start on the Hopf normal form at p = 0.25 (r = 0.5, T = 2 pi), default names."""
    t = np.linspace(0.0, 2 * np.pi * 1.05, 200)
    X = 0.5 * np.c_[np.cos(t), np.sin(t)] * (1 + 0.01 * np.sin(3 * t))[:, None]
    po = cn.periodic(hopf_nf, orbit=(t, X), p0=0.25, p_min=0.2, p_max=0.3, ntst=16,
                     ds=0.02, ds_max=0.05, direction=1)
    assert po.state_names == ["x0", "x1"]
    P = po.points
    assert abs(P.amplitude.iloc[0] - 0.5) < 1e-9 and abs(P.period.iloc[0] - 2 * np.pi) < 1e-9
    assert P.p.iloc[-1] == pytest.approx(0.3, abs=1e-10)


def test_status_and_partial_results(hopf_eq):
    """Point limit and period limit end the branch with a status; partial results stay."""
    hb = hopf_eq.special.iloc[0]
    po = cn.periodic(hopf_nf, hopf_eq, hb, p_min=-1, p_max=1, ntst=10, max_points=3,
                     vectorized=True)
    assert po.status == Status.POINT_LIMIT and len(po.points) == 4
    assert "max_points" in po.message
    eq = cn.equilibria(ab, [0.0, 0.0], 0.0, p_min=0.0, p_max=0.3)
    hb = eq.special[eq.special.type == "HB"].iloc[0]
    po = cn.periodic(ab, eq, hb, p_min=0.0, p_max=0.3, ntst=40, vectorized=True, ds=0.05,
                     period_max=4.0)
    assert po.status == Status.PERIOD_LIMIT and po.points.period.iloc[-1] > 4.0
    assert "period" in po.message
    assert po.state_names == ["x0", "x1"] or po.state_names == eq.state_names
    assert isinstance(repr(po), str)
    coarse = cn.periodic(ab, eq, hb, p_min=0.0, p_max=0.3, ntst=8, vectorized=True, ds=0.05,
                         period_max=40.0, mesh_tol=1e-3)
    assert coarse.status == Status.MESH_TOO_COARSE and "ntst" in coarse.message
    assert len(coarse.points) > 0


def test_errors(hopf_eq, rossler_po):
    """Bad arguments raise ContinuationError with a one-line message."""
    hb = hopf_eq.special.iloc[0]
    bad = [
        dict(f=hopf_nf, eq=hopf_eq, hopf=hb, ncol=1),
        dict(f=hopf_nf, eq=hopf_eq, hopf=hb, ntst=1),
        dict(f=hopf_nf, eq=hopf_eq, hopf=hb, p_min=1.0, p_max=0.0),
        dict(f=hopf_nf, eq=hopf_eq, hopf=12345),
        dict(f=hopf_nf, eq=hopf_eq),
        dict(f=hopf_nf, orbit=(np.arange(10.0), np.zeros((10, 2)))),          # no p0
        dict(f=hopf_nf, orbit=(np.arange(10.0), np.zeros((9, 2))), p0=0.1),   # shapes
        dict(f=hopf_nf, orbit=(np.linspace(0, 1, 50),
                               np.c_[np.linspace(0, 1, 50), np.zeros(50)]), p0=0.1),
        dict(f=lambda x, p: np.zeros(3), eq=hopf_eq, hopf=hb),                # wrong shape
        dict(f="not callable", eq=hopf_eq, hopf=hb),
        dict(f=hopf_nf, eq=hopf_eq, hopf=hb, direction=0),
        dict(f=rossler, eq=rossler_po, hopf=pd.Series({"type": "LPC", "index": 0})),
    ]
    for kw in bad:
        f = kw.pop("f")
        with pytest.raises(ContinuationError) as e:
            cn.periodic(f, **kw)
        assert "\n" not in str(e.value)


def test_hopf_row_without_eigenvector(hopf_eq):
    """A Hopf row without 'eigenvector'/'omega' is completed from a FD Jacobian."""
    row = pd.Series({"type": "HB", "p": 0.0, "x": np.zeros(2)})
    po = cn.periodic(hopf_nf, hopf_eq, row, p_min=-1, p_max=0.3, ntst=12, vectorized=True)
    assert abs(po.points.period.iloc[0] - 2 * np.pi) < 1e-6
    assert np.allclose(po.points.amplitude, np.sqrt(po.points.p), atol=1e-8)


def test_branch_switching_at_a_periodic_branch_point():
    """Pitchfork of cycles: the circle r = 1 in (x, y) with z' = z (p - z^2). The z = 0 family has a
    BP at p = 0; the switched family has z = +-sqrt(p) (both halves), period 2 pi."""
    import numpy as np

    from b1ctrl import continuation as cn

    def f(X, p):
        x, y, z = X
        r2 = x * x + y * y
        return np.array([-y + x * (1 - r2), x + y * (1 - r2), z * (p - z * z)])

    t = np.linspace(0, 2 * np.pi, 200)
    X = np.column_stack([np.cos(t), np.sin(t), 0 * t])
    po = cn.periodic(f, orbit=(t, X), p0=-0.5, p_min=-0.5, p_max=0.5, ntst=20, ds=0.05, ds_max=0.05,
                     vectorized=True)
    bp = [s for s in po.special_points if s.type == "BP"]
    assert len(bp) == 1 and abs(bp[0].p) < 1e-8
    new = cn.periodic(f, po, bp[0], p_min=-0.5, p_max=0.5, ds=0.05, ds_max=0.05, vectorized=True)
    pts = new.points
    z = 0.5 * (pts["max_x2"] + pts["min_x2"]).to_numpy()
    assert np.max(np.abs(z ** 2 - pts["p"].to_numpy())) < 1e-9
    assert z.max() > 0.7 and z.min() < -0.7            # both halves, up to p = 0.5
    assert np.allclose(pts["period"], 2 * np.pi, rtol=1e-8)


def test_an_isola_of_periodic_orbits_closes_on_itself():
    """Circles of radius r with p^2 + (r^2 - 2)^2 = 1: a closed family in (p, r), away from any
    Hopf point. The branch from r = 1 at p = 0 goes round once and stops, two LPCs at p = +-1."""
    import numpy as np

    from b1ctrl import continuation as cn
    from b1ctrl.continuation import Status

    def f(X, p):
        x, y = X
        g = 1 - p * p - (x * x + y * y - 2) ** 2
        return np.array([-y + x * g, x + y * g])

    t = np.linspace(0, 2 * np.pi, 200)
    po = cn.periodic(f, orbit=(t, np.column_stack([np.cos(t), np.sin(t)])), p0=0.0, p_min=-2, p_max=2,
                     ntst=20, ds=0.05, ds_max=0.1, vectorized=True, max_points=500)
    assert po.status == Status.LOOP_CLOSED and len(po.points) < 100
    p, r2 = po.points["p"].to_numpy(), po.points["max_x0"].to_numpy() ** 2
    assert np.max(np.abs(p ** 2 + (r2 - 2) ** 2 - 1)) < 1e-6 and r2.max() > 2.99 and r2.min() < 1.01
    lpc = sorted(s.p for s in po.special_points if s.type == "LPC")
    assert len(lpc) == 2 and abs(lpc[0] + 1) < 1e-8 and abs(lpc[1] - 1) < 1e-8


def test_pd_switching_skips_a_pd_whose_doubled_orbit_lies_on_an_earlier_period_two_branch():
    """A period-2 family born at one PD that ends at the next PD of the same parent is traced once."""
    from types import SimpleNamespace

    import pandas as pd

    from b1ctrl.continuation.diagram import _passes_through_doubled

    child = SimpleNamespace(special=pd.DataFrame({"p": [0.2065, 0.22188], "period": [11.69, 13.962]}),
                            points=pd.DataFrame({"p": [0.21, 0.215], "period": [12.0, 13.0]}))
    assert _passes_through_doubled(child, {"p": 0.22188 + 1e-5, "period": 6.981})       # ends on the doubled orbit
    assert not _passes_through_doubled(child, {"p": 0.22188, "period": 6.5})            # another period
    assert not _passes_through_doubled(child, {"p": 0.2300, "period": 6.981})           # another parameter
    # orbits count as well as special points
    assert _passes_through_doubled(child, {"p": 0.215, "period": 6.5})
