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
