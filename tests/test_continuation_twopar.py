"""Validation of two-parameter fold and Hopf continuation (:mod:`b1ctrl.continuation.twopar`)
against analytic bifurcation loci of normal forms and the Brusselator (Kuznetsov 2004,
Elements of Applied Bifurcation Theory, 3rd ed., ch. 8; Lefever & Nicolis 1971)."""
import numpy as np
import pytest

from b1ctrl import continuation as cn
from b1ctrl.continuation import ContinuationError, Status


def cusp(x, a, b):
    return np.array([a + b * x[0] - x[0] ** 3])


def test_cusp_fold_curve_from_lp_row():
    """x' = a + b x - x^3: folds on 27 a^2 = 4 b^3 (parametrised by x: b = 3x^2, a = -2x^3),
    with the cusp point at a = b = 0 (Kuznetsov 2004, sec. 8.2)."""
    eq = cn.equilibria(lambda x, a: cusp(x, a, 3.0), [-2.0], -2.0,
                       p_min=-3.0, p_max=3.0)
    lp = eq.special[eq.special["type"] == "LP"]
    assert np.allclose(sorted(lp["p"]), [-2.0, 2.0], atol=1e-10)
    row = lp.iloc[0]
    fc = cn.fold_curve(cusp, row, 3.0, p1_range=(-3.0, 3.0), p2_range=(-1.0, 4.0))
    P = fc.points
    assert {"p1", "p2", "x0", "arclength", "residual"} <= set(P.columns)
    assert np.max(np.abs(27 * P["p1"] ** 2 - 4 * P["p2"] ** 3)) < 1e-8
    assert np.allclose(P["p2"], 3 * P["x0"] ** 2, atol=1e-9)
    assert P["p2"].min() < 1e-2 and P["x0"].min() < -0.9 and P["x0"].max() > 0.9
    assert fc.statuses == {"forward": Status.RANGE_LEFT, "backward": Status.RANGE_LEFT}
    cp = fc.special[fc.special["type"] == "CP"]
    assert len(cp) == 1
    assert abs(cp["p1"].iloc[0]) < 1e-8 and abs(cp["p2"].iloc[0]) < 1e-8
    assert cp["residual"].iloc[0] < 1e-8


def test_bogdanov_takens_on_fold_curve():
    """x' = y, y' = b1 + b2 x + x^2 - x y (Bogdanov-Takens normal form, Kuznetsov 2004,
    sec. 8.4): fold curve b1 = b2^2/4 at x = -b2/2; BT point at the origin where the fold's
    left and right null vectors become orthogonal."""
    bt = lambda x, b1, b2: np.array([x[1], b1 + b2 * x[0] + x[0] ** 2 - x[0] * x[1]])
    fc = cn.fold_curve(bt, ([-0.4, 0.0], 0.3), 1.0, p1_range=(-1.0, 2.0), p2_range=(-1.5, 1.5))
    P = fc.points
    assert np.allclose(P["p1"], P["p2"] ** 2 / 4, atol=1e-9)
    assert np.allclose(P["x0"], -P["p2"] / 2, atol=1e-9)
    assert P["p2"].iloc[0] == -1.5 and P["p2"].iloc[-1] == 1.5
    b = fc.special[fc.special["type"] == "BT"]
    assert len(b) == 1 and abs(b["p2"].iloc[0]) < 1e-8 and abs(b["p1"].iloc[0]) < 1e-8


def brusselator(x, B, A):
    u, v = x
    return np.array([A - (B + 1) * u + u * u * v, B * u - u * u * v])


def test_brusselator_hopf_curve():
    """Brusselator (Lefever & Nicolis 1971): Hopf locus B = 1 + A^2 with omega = A."""
    eq = cn.equilibria(lambda x, B: brusselator(x, B, 1.0), [1.0, 0.5], 0.5, p_min=0.0, p_max=3.0)
    hb = eq.special[eq.special["type"] == "HB"].iloc[0]
    hc = cn.hopf_curve(brusselator, hb, 1.0, p1_range=(0.0, 12.0), p2_range=(0.3, 3.0))
    P = hc.points
    assert {"p1", "p2", "x0", "x1", "omega", "period", "l1"} <= set(P.columns)
    assert np.max(np.abs(P["p1"] - 1 - P["p2"] ** 2)) < 1e-8
    assert np.max(np.abs(P["omega"] - P["p2"])) < 1e-8
    assert np.allclose(P["period"], 2 * np.pi / P["p2"], rtol=1e-8)
    assert P["p2"].min() == 0.3 and P["p2"].max() == 3.0
    assert (P["l1"] < 0).all()  # supercritical all along
    assert P["residual"].max() < 1e-8


def test_bautin_point_on_hopf_curve():
    """Bautin normal form x' = b1 x - y + b2 x r^2 - x r^4 (and the rotated y equation),
    Kuznetsov 2004, sec. 8.3: Hopf curve b1 = 0 with l1 = 2 b2 (|q| = 1 normalisation), so a
    generalised Hopf (GH) point at b2 = 0."""
    def f(x, b1, b2):
        r2 = x[0] ** 2 + x[1] ** 2
        g = b2 * r2 - r2 * r2
        return np.array([b1 * x[0] - x[1] + g * x[0], x[0] + b1 * x[1] + g * x[1]])

    eq = cn.equilibria(lambda x, b1: f(x, b1, 1.0), [0.0, 0.0], -0.5, p_min=-0.5, p_max=0.5)
    hb = eq.special.iloc[0]
    assert hb["type"] == "HB" and abs(hb["l1"] - 2.0) < 1e-6
    hc = cn.hopf_curve(f, hb, 1.0, p1_range=(-1, 1), p2_range=(-1, 1))
    P = hc.points
    assert np.max(np.abs(P["p1"])) < 1e-10 and np.allclose(P["omega"], 1.0)
    assert np.allclose(P["l1"], 2 * P["p2"], atol=1e-5)
    gh = hc.special
    assert gh["type"].tolist() == ["GH"] and abs(gh["p2"].iloc[0]) < 1e-6
    assert gh["residual"].iloc[0] < 1e-10 and (P["residual"] < 1e-10).all()


def test_no_gh_where_l1_vanishes_identically():
    """The Bautin normal form with the cubic coefficient min(b2, 0): l1 = 2 min(b2, 0) is negative,
    reaches zero at b2 = 0 and stays zero (as beyond an aerodynamic table, where the model is affine
    in x). Its rounding noise there changes sign; that is no generalised Hopf point."""
    def f(x, b1, b2):
        r2 = x[0] ** 2 + x[1] ** 2
        g = min(b2, 0.0) * r2 - r2 * r2
        return np.array([b1 * x[0] - x[1] + g * x[0], x[0] + b1 * x[1] + g * x[1]])

    eq = cn.equilibria(lambda x, b1: f(x, b1, -0.5), [0.0, 0.0], -0.5, p_min=-0.5, p_max=0.5)
    hc = cn.hopf_curve(f, eq.special.iloc[0], -0.5, p1_range=(-1, 1), p2_range=(-1, 1))
    P = hc.points
    assert P["p2"].min() < -0.99 and P["p2"].max() > 0.99
    assert np.allclose(P["l1"], 2 * np.minimum(P["p2"], 0.0), atol=1e-5)
    assert len(hc.special) == 0


def test_twopar_errors():
    with pytest.raises(ContinuationError, match="outside"):
        cn.fold_curve(cusp, ([1.0], -2.0), 3.0, p2_range=(4.0, 5.0))
    with pytest.raises(ContinuationError, match="no complex eigenvalue pair"):
        cn.hopf_curve(cusp, ([1.0], -2.0), 3.0)
    with pytest.raises(ContinuationError, match="start must be"):
        cn.fold_curve(cusp, 3.0, 3.0)
    with pytest.raises(ContinuationError, match="no fold point"):
        cn.fold_curve(lambda x, a, b: np.array([x[0] - a + b]), ([0.0], 0.0), 0.0)


def test_dav_block_jac_equals_point_jac():
    """A user jac that takes state columns is called once per dAv; same result as point calls."""
    from b1ctrl.continuation.testfunctions import FunctionSystem as System

    def f(x, p1, p2):
        return np.array([p1 * x[0] - x[1] ** 3 + p2 * x[0] * x[1], x[0] ** 2 * x[1] - p2 * x[1]])

    def jac_cols(x, p1, p2):
        x = np.asarray(x, float)
        X = x[:, None] if x.ndim == 1 else x
        J = np.empty((X.shape[1], 2, 2))
        J[:, 0, 0] = p1 + p2 * X[1]
        J[:, 0, 1] = -3 * X[1] ** 2 + p2 * X[0]
        J[:, 1, 0] = 2 * X[0] * X[1]
        J[:, 1, 1] = X[0] ** 2 - p2
        return J[0] if x.ndim == 1 else J

    calls = {"n": 0}

    def jac_point(x, p1, p2):
        calls["n"] += 1
        return jac_cols(np.asarray(x, float).reshape(2), p1, p2)

    x, pr, v = np.array([0.3, -0.7]), np.array([0.2, 1.1]), np.array([0.6, 0.8])
    a = System(f, 2, 2, jac=jac_cols).dAv(x, pr, v)
    sp = System(f, 2, 2, jac=jac_point)
    b = sp.dAv(x, pr, v)
    # analytic d(J v)/d(x, p1, p2)
    ref = np.array([[pr[1] * v[1], pr[1] * v[0] - 6 * x[1] * v[1], v[0], x[1] * v[0] + x[0] * v[1]],
                    [2 * x[1] * v[0] + 2 * x[0] * v[1], 2 * x[0] * v[0], 0.0, -v[1]]])
    np.testing.assert_allclose(a, ref, atol=1e-7)
    np.testing.assert_allclose(b, ref, atol=1e-7)
    assert sp._jac_cols is False and calls["n"] > 2 * 2
    # several vectors at one point: the perturbed Jacobians are shared, the numbers are those of
    # one dAv per vector (to the last bit), and the point calls are those of a single dAv
    w = np.array([-0.4, 1.3])
    calls["n"] = 0
    one = sp.dAv(x, pr, v), sp.dAv(x, pr, w)
    n_two = calls["n"]
    calls["n"] = 0
    both = sp.dAv_many(x, pr, (v, w))
    assert calls["n"] == n_two // 2
    assert all(np.array_equal(p, q) for p, q in zip(one, both))
    # the state Jacobian alone: the user's, no parameter differences of f
    sq = System(f, 2, 2, jac=jac_point)
    assert np.array_equal(sq.jac_x(x, pr), sq.jac(x, pr)[:, :2]) and np.array_equal(sq.jac_x(x, pr), jac_cols(x, *pr))
    nf = sq.nfev
    sq.jac_x(x, pr)
    assert sq.nfev == nf


def _hopf_family(sign):
    """Hopf normal form at x = 0 with mu = sign * p2 + p1^2 - 1: the Hopf curve is
    p2 = sign * (1 - p1^2), an extremum of p2 (max for sign +1, min for -1) at p1 = 0."""
    def f2(x, p1, p2):
        mu = sign * p2 + p1 ** 2 - 1.0
        r2 = x[0] ** 2 + x[1] ** 2
        return np.array([mu * x[0] - 2.0 * x[1] - x[0] * r2, 2.0 * x[0] + mu * x[1] - x[1] * r2, -x[2]])
    return f2


@pytest.mark.parametrize("sign, p1_start, kind", [(1.0, 0.5, "P2MAX"), (1.0, -0.6, "P2MAX"),
                                                  (-1.0, 0.5, "P2MIN"), (-1.0, -0.6, "P2MIN")])
def test_hopf_curve_locates_the_extremum_of_p2_on_either_side_of_the_start(sign, p1_start, kind):
    f2 = _hopf_family(sign)
    p2_start = sign * (1.0 - p1_start ** 2)
    hc = cn.hopf_curve(f2, (np.zeros(3), p1_start), p2_start, p1_range=(-1.0, 1.0), p2_range=(-2.0, 2.0),
                       detect=("P2EXT",), lyapunov=False, ds_max=0.05)
    sp = hc.special
    assert list(sp["type"]) == [kind]
    assert abs(sp["p1"].iloc[0]) < 1e-8 and abs(sp["p2"].iloc[0] - sign) < 1e-9  # newton_tol 1e-10
    assert sp["residual"].iloc[0] < 1e-10 and bool(sp["refined"].iloc[0])
    # the sampled extremum is coarser than the located one
    best = hc.points["p2"].max() if kind == "P2MAX" else hc.points["p2"].min()
    assert (sign * best) <= sign * sp["p2"].iloc[0] + 1e-15
    # not asked for, not reported
    plain = cn.hopf_curve(f2, (np.zeros(3), p1_start), p2_start, p1_range=(-1.0, 1.0), p2_range=(-2.0, 2.0),
                          lyapunov=False, ds_max=0.05)
    assert len(plain.special) == 0


@pytest.mark.parametrize("k", [12, 80])      # the dict grouping of a few columns, np.unique beyond
def test_batch_groups_columns_by_parameter_pair(k):
    """Columns sharing a parameter pair go to one call of a vectorized f, in np.unique's order, and
    every column gets its own value."""
    from b1ctrl.continuation.testfunctions import FunctionSystem as System

    calls = []

    def f(x, a, b):
        a, b = float(a), float(b)     # scalar parameters only: F_batch must group the columns
        calls.append((a, b))
        return np.stack([x[0] * a + b, x[1] - b * a])

    rng = np.random.default_rng(1)
    X = rng.standard_normal((2, k))
    PR = rng.integers(0, 3, (2, k)).astype(float)
    Y = System(f, 2, 2, vectorized=True).F_batch(X, PR)
    pairs = [tuple(r) for r in np.unique(PR.T, axis=0).tolist()]
    assert calls == pairs
    ref = np.stack([X[0] * PR[0] + PR[1], X[1] - PR[1] * PR[0]])
    np.testing.assert_array_equal(Y, ref)
