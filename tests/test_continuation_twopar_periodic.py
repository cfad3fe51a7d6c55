"""Two-parameter curves of periodic-orbit bifurcations (:func:`cn.lpc_curve`, :func:`cn.pd_curve`)
on systems whose curves are known in closed form."""
import numpy as np
import pytest

from b1ctrl import continuation as cn
from b1ctrl.continuation import ContinuationError, Status


def bautin(X, p1, p2):
    """r' = r (p1 + p2 r^2 - r^4), theta' = 1 (Bautin normal form, Kuznetsov 2004, sec. 8.3):
    the cycles fold where p1 + p2 r^2 - r^4 = 0 = p2 - 2 r^2, i.e. on p1 = -p2^2 / 4 with
    r^2 = p2 / 2 and T = 2 pi."""
    x, y = X[0], X[1]
    r2 = x * x + y * y
    g = p1 + p2 * r2 - r2 * r2
    return np.array([g * x - y, x + g * y])


def half_twist(X, p1, p2):
    """A stable unit circle (T = 2 pi) carrying a linear bundle (u, v) that turns half a
    revolution per period: w = R(theta/2) w_hat, w_hat' = diag(l1, -1) w_hat with
    l1 = p1 - p2^2, so the bundle's multipliers are -exp(2 pi l1), -exp(-2 pi): a period
    doubling exactly on p1 = p2^2 (constructed here; Kuznetsov 2004, sec. 10.3 for PD)."""
    x, y, u, v = X
    r2 = x * x + y * y
    r = np.sqrt(r2)
    c, s = x / r, y / r
    lm, dl = 0.5 * (p1 - p2 ** 2 - 1.0), 0.5 * (p1 - p2 ** 2 + 1.0)
    return np.array([x * (1 - r2) - y, y * (1 - r2) + x,
                     (lm + dl * c) * u + (dl * s - 0.5) * v,
                     (dl * s + 0.5) * u + (lm - dl * c) * v])


def test_lpc_curve_bautin():
    eq = cn.equilibria(lambda x, p: bautin(x, p, 1.0), [0.0, 0.0], -0.5, p_min=-1, p_max=1)
    po = cn.periodic(lambda x, p: bautin(x, p, 1.0), eq, eq.special.iloc[0], p_min=-1,
                     p_max=0.5, ntst=20, ds=0.05, ds_max=0.2)
    lpc = po.special_points[0]
    assert lpc.type == "LPC"
    c = cn.lpc_curve(bautin, po, lpc, 1.0, p1_range=(-2.0, 0.0), p2_range=(0.8, 1.3))
    P = c.points
    assert {"p1", "p2", "period"} <= set(P.columns) and len(P) >= 5
    assert P.p2.min() == pytest.approx(0.8) and P.p2.max() == pytest.approx(1.3)
    assert np.max(np.abs(P.p1 + P.p2 ** 2 / 4)) < 1e-9
    assert np.max(np.abs(P.period - 2 * np.pi)) < 1e-8
    assert c.statuses == {"forward": Status.RANGE_LEFT, "backward": Status.RANGE_LEFT}
    assert np.all(np.diff(P.p2) > 0)


def test_pd_curve_half_twist():
    t = np.linspace(0.0, 2 * np.pi * 1.1, 300)
    X = np.c_[np.cos(t), np.sin(t), 0 * t, 0 * t]
    po = cn.periodic(lambda x, p: half_twist(x, p, 0.5), orbit=(t, X), p0=-0.5, p_min=-1,
                     p_max=1, ntst=16)
    pd_pt = next(s for s in po.special_points if s.type == "PD")
    assert abs(pd_pt.p - 0.25) < 1e-9
    c = cn.pd_curve(half_twist, po, pd_pt, 0.5, p1_range=(-1, 1), p2_range=(0.45, 0.65))
    P = c.points
    assert len(P) >= 4 and P.p2.max() == pytest.approx(0.65)
    assert np.max(np.abs(P.p1 - P.p2 ** 2)) < 1e-9
    assert np.max(np.abs(P.period - 2 * np.pi)) < 1e-8
    assert np.max(np.abs(np.array(list(P.multiplier)) + 1)) < 1e-7
    with pytest.raises(ContinuationError):
        cn.pd_curve(half_twist, po, po.special_points[0], 5.0, p2_range=(0.0, 1.0))


def bautin_ring(X, p1, p2):
    """The Bautin cycles with mu = p1^2 + p2^2 - 5/4 and the quartic coefficient 1: the cycles fold
    where mu = -1/4, i.e. on the unit circle p1^2 + p2^2 = 1 (r^2 = 1/2, T = 2 pi), a curve that turns
    in both parameters."""
    return bautin(X, p1 * p1 + p2 * p2 - 1.25, 1.0)


def test_lpc_curve_follows_a_closed_curve_through_its_turning_points():
    # the stable outer cycle at p2 = 0, p1 = 1.1 (mu = -0.04), continued down to its fold at p1 = 1
    r = np.sqrt(0.5 * (1.0 + np.sqrt(1.0 - 0.16)))
    t = np.linspace(0.0, 2 * np.pi * 1.05, 200)
    po = cn.periodic(lambda x, p: bautin_ring(x, p, 0.0), orbit=(t, r * np.c_[np.cos(t), np.sin(t)]), p0=1.1,
                     p_min=0.5, p_max=1.2, ntst=20, ds=0.02, ds_max=0.05)
    lpc = next(s for s in po.special_points if s.type == "LPC")
    assert abs(lpc.p - 1.0) < 1e-8
    c = cn.lpc_curve(bautin_ring, po, lpc, 0.0, p1_range=(-1.5, 1.5), p2_range=(-0.6, 1.5),
                     direction="forward", dp2=0.05, dp2_max=0.2, max_points=400)
    P = c.points
    # round the top (a turn in p2 at p1 = 0), round the left (a turn in p1) and down to the p2 bound
    assert np.max(np.abs(P.p1 ** 2 + P.p2 ** 2 - 1.0)) < 1e-8
    assert np.max(np.abs(P.period - 2 * np.pi)) < 1e-8
    assert P.p2.max() > 0.98 and P.p1.min() < -0.98 and np.all(np.diff(np.arctan2(P.p2, P.p1) % (2 * np.pi)) > 0)
    assert P.p2.iloc[-1] == pytest.approx(-0.6) and P.p1.iloc[-1] == pytest.approx(-0.8, abs=1e-8)
    assert c.statuses == {"forward": Status.RANGE_LEFT}
    # consecutive points stay close (steps of at most dp2_max in the stepped parameter, which switches once
    # the other changes twice as fast): no jump across the circle
    assert np.max(np.hypot(np.diff(P.p1), np.diff(P.p2))) < 2.5 * 0.2
    # each point's search stops once the fold's test function recedes (_receding_stop), so none runs on
    # to the fold on the circle's far side, which the far-jump test rejected, halving the step: 243
    # points without it, 21 with it
    assert len(P) < 60


def test_pd_curve_through_a_turn_in_p2():
    """half_twist with its l1 = p2 + p1^2 - 1: the PD locus is the parabola p2 = 1 - p1^2, which
    turns in p2 at p1 = 0."""
    def twist(X, p1, p2):
        return half_twist(X, p2 + p1 * p1 - 1.0, 0.0)

    t = np.linspace(0.0, 2 * np.pi * 1.1, 300)
    X = np.c_[np.cos(t), np.sin(t), 0 * t, 0 * t]
    po = cn.periodic(lambda x, p: twist(x, p, 0.75), orbit=(t, X), p0=0.2, p_min=0.0, p_max=1.0, ntst=16)
    pd_pt = next(s for s in po.special_points if s.type == "PD")
    assert abs(pd_pt.p - 0.5) < 1e-8
    c = cn.pd_curve(twist, po, pd_pt, 0.75, p1_range=(-1.0, 1.0), p2_range=(0.5, 1.5), direction="forward",
                    dp2=0.02, max_points=300)
    P = c.points
    assert np.max(np.abs(P.p2 - (1.0 - P.p1 ** 2))) < 1e-8
    assert P.p2.max() > 0.99 and np.all(np.diff(P.p1) < 0) and c.statuses == {"forward": Status.RANGE_LEFT}
    assert P.p2.iloc[-1] == pytest.approx(0.5) and P.p1.iloc[-1] == pytest.approx(-np.sqrt(0.5), abs=1e-8)
    assert np.max(np.abs(np.array(list(P.multiplier)) + 1)) < 1e-7


def cusp_cycles(X, p1, p2):
    """Cycles r^2 = u with h(u) = p1 + p2 (u - 1) - (u - 1)^3 = 0 and angular speed 1 + u (so T =
    2 pi / (1 + u)): a cusp's normal form in the cycles' radius. For p2 > 0 they fold at
    u = 1 -+ sqrt(p2 / 3) on p1 = +-(2/3) p2 sqrt(p2 / 3), two arms that meet in a cusp of cycles at
    p1 = p2 = 0 (u = 1, T = pi); for p2 < 0 there is no fold."""
    x, y = X[0], X[1]
    u = x * x + y * y
    e = u - 1.0
    h = p1 + p2 * e - e ** 3
    w = 1.0 + u
    return np.array([h * x - w * y, h * y + w * x])


def _on_cusp_arms(P):
    s = (2.0 / 3.0) * P.p2 * np.sqrt(np.clip(P.p2, 0.0, None) / 3.0)
    return np.minimum(np.abs(P.p1 - s), np.abs(P.p1 + s))


@pytest.mark.parametrize("mode", ["continue", "stop"])
def test_lpc_curve_locates_a_cusp_of_cycles_and_turns_back_on_the_other_arm(mode):
    u0 = 1.0 + np.sqrt(0.3)   # a cycle at p1 = 0, p2 = 0.3, outside the fold's upper arm
    T = 2 * np.pi / (1 + u0)
    t = np.linspace(0.0, 1.05 * T, 200)
    X = np.sqrt(u0) * np.c_[np.cos(2 * np.pi * t / T), np.sin(2 * np.pi * t / T)]
    po = cn.periodic(lambda x, p: cusp_cycles(x, p, 0.3), orbit=(t, X), p0=0.0, p_min=-0.2, p_max=0.2, ntst=20,
                     ds=0.02, ds_max=0.05)
    lpc = next(s for s in po.special_points if s.type == "LPC" and s.p < 0)
    assert lpc.p == pytest.approx(-(2 / 3) * 0.3 * np.sqrt(0.1), abs=1e-9)
    c = cn.lpc_curve(cusp_cycles, po, lpc, 0.3, p1_range=(-0.5, 0.5), p2_range=(-0.1, 0.4), direction="backward",
                     dp2=0.02, cusp=mode)
    P = c.points
    assert np.max(_on_cusp_arms(P)) < 1e-9            # every point on one of the two arms
    assert len(c.special) == 1
    cp = c.special.iloc[0]
    # the cusp, located (the extrapolation's own estimate p_tol is honest) to 1e-8
    assert cp["type"] == "CPC" and cp["stepped"] == "p2"
    assert abs(cp["p2"]) < 1e-8 and abs(cp["p2"]) <= cp["p_tol"] + 2e-10 and abs(cp["p1"]) < 1e-10
    assert cp["period"] == pytest.approx(np.pi, abs=1e-7) and cp["amplitude"] == pytest.approx(1.0, abs=1e-6)
    assert cp["residual"] < 1e-10 and 0 < cp["fold_gap"] < 0.1
    i = int(cp["index"])   # the last point before the cusp, in the direction followed (backward: reversed)
    assert P.p2.iloc[i] < 0.02 and P.p1.iloc[i] < 0
    if mode == "stop":
        assert c.statuses == {"backward": Status.CUSP} and i == 0 and np.all(P.p1 < 0)
    else:
        # on along the other arm (p1 > 0), back up in p2 to its bound
        assert c.statuses == {"backward": Status.RANGE_LEFT}
        assert P.p2.iloc[0] == pytest.approx(0.4) and P.p1.iloc[0] > 0 and np.all(P.p1.iloc[:i] > 0)
        assert np.all(np.diff(P.p2.iloc[:i].to_numpy()) < 0) and np.all(np.diff(P.p2.iloc[i:].to_numpy()) > 0)


def test_lpc_curve_cusp_option_is_checked():
    eq = cn.equilibria(lambda x, p: bautin(x, p, 1.0), [0.0, 0.0], -0.5, p_min=-1, p_max=1)
    po = cn.periodic(lambda x, p: bautin(x, p, 1.0), eq, eq.special.iloc[0], p_min=-1, p_max=0.5, ntst=20)
    with pytest.raises(ContinuationError, match="cusp must be"):
        cn.lpc_curve(bautin, po, po.special_points[0], 1.0, cusp="yes")


def test_lpc_curve_uses_an_analytic_jacobian_on_blocks():
    calls = []

    def bautin_jac(X, p1, p2):
        x, y = X[0], X[1]
        r2 = x * x + y * y
        g = p1 + p2 * r2 - r2 * r2
        dg = 2.0 * (p2 - 2.0 * r2)
        J = np.array([[g + dg * x * x, dg * x * y - 1.0], [1.0 + dg * x * y, g + dg * y * y]])
        calls.append(np.ndim(x))
        return np.moveaxis(J, (0, 1), (-2, -1)) if J.ndim == 3 else J

    eq = cn.equilibria(lambda x, p: bautin(x, p, 1.0), [0.0, 0.0], -0.5, p_min=-1, p_max=1)
    po = cn.periodic(lambda x, p: bautin(x, p, 1.0), eq, eq.special.iloc[0], p_min=-1, p_max=0.5, ntst=20,
                     ds=0.05, ds_max=0.2)
    lpc = po.special_points[0]
    ref = cn.lpc_curve(bautin, po, lpc, 1.0, p1_range=(-2.0, 0.0), p2_range=(0.8, 1.3))
    c = cn.lpc_curve(bautin, po, lpc, 1.0, p1_range=(-2.0, 0.0), p2_range=(0.8, 1.3), jac=bautin_jac,
                     vectorized=True)
    # the user's Jacobian was called, on collocation blocks, and gives the curve of the differences
    assert calls and max(calls) == 1
    assert len(c.points) == len(ref.points)
    assert np.max(np.abs(c.points.p1 - ref.points.p1)) < 1e-9
    assert np.max(np.abs(c.points.p1 + c.points.p2 ** 2 / 4)) < 1e-9
    with pytest.raises(ContinuationError, match="jac must be callable"):
        cn.lpc_curve(bautin, po, lpc, 1.0, jac=3.0)
