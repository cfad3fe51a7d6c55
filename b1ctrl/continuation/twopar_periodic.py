"""Two-parameter curves of periodic-orbit bifurcations: folds of cycles (LPC) and period
doublings (PD) of ``dx/dt = f(x, p1, p2)``.

The curve is followed by natural continuation in one of the two parameters, with a step-size
control of its own: at every step the parameter that changes faster along the curve is stepped
and held fixed, and the point is found on the one-parameter branch in the other one by the
engine's own machinery: the previous point is corrected onto the new branch on the hyperplane
orthogonal to the previous branch tangent (well posed at a fold, where the branch parameter
cannot be fixed), and short runs of the shared driver (:mod:`.driver`) in both directions locate
and refine the LPC (or PD) there, the nearest one being taken. The LPC and PD conditions do not
depend on which parameter the branch is taken in, so the roles switch where the curve turns in
the stepped parameter (a curve closing on itself is followed round); the step collapses only
where the point is lost in both.

Where an LPC curve runs into a cusp of cycles (CPC: two folds of one branch meet and vanish, the
curve's two arms leaving the cusp tangent to each other), a step past it finds no fold while the
last point's branch still has a second fold close by, the other arm's point. The gap between the
two folds closes as the square root of the distance to the cusp, which locates it (:func:`_cusp`);
the curve then continues along the other arm, back the way it came (or stops, ``cusp="stop"``).

References
----------
Kuznetsov, Yu. A. (2004). *Elements of Applied Bifurcation Theory*, 3rd ed., sec. 10.3.
Doedel, E. J. et al. *AUTO-07p manual*, ch. 10 (two-parameter continuation of LPC and PD).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pandas as pd

from . import collocation as col
from ._common import ContinuationError, Status
from .driver import ContinuationOptions, Driver, resolve_direction
from .periodic import (PeriodicBranch, _PeriodicProblem, _critical_multiplier, _get_row,
                       _psi_pd)
from .results import BranchResult

__all__ = ["lpc_curve", "pd_curve", "PeriodicCurve"]


class PeriodicCurve(BranchResult):
    """A curve of LPC or PD points in the ``(p1, p2)`` plane.

    Attributes
    ----------
    kind : str
        'LPC' or 'PD'.
    points : pandas.DataFrame
        ``p1``, ``p2``, ``period``, ``amplitude``, ``multiplier`` (the critical one),
        ``residual`` (collocation system) and ``test_value`` (the test function), one row per
        point in curve order.
    special : pandas.DataFrame
        Codimension-two points: on LPC curves the cusps of cycles ('CPC'), with ``p1``, ``p2``
        (the cusp, located to ``p_tol`` in the stepped parameter ``stepped``), ``period`` and
        ``amplitude`` (of the two folds that meet there), ``fold_gap`` (the two folds' distance
        at the curve's last point before the cusp, in the branch's norm: it vanishes at the
        cusp as the square root of the distance), ``residual`` (the larger of those two folds'
        collocation residuals) and ``index`` (the row of :attr:`points` last before the cusp in
        the direction the curve was followed); see :func:`_cusp`.
    orbits : list of (mesh, nodes)
        The located orbits, ``orbits[i]`` belonging to ``points.iloc[i]``.
    """

    def __init__(self, kind, points, statuses, message, orbits, status, special=None):
        special = pd.DataFrame(special or [], columns=_SPECIAL_COLUMNS)
        super().__init__(points=points, special=special, status=status, statuses=statuses, message=message)
        self.kind = kind
        self.orbits = orbits

    def __len__(self):
        return len(self.points)

    def __repr__(self):
        sp = ", ".join(f"{t} at ({a:.6g}, {b:.6g})" for t, a, b in
                       zip(self.special["type"], self.special["p1"], self.special["p2"]))
        return f"PeriodicCurve({self.kind}, {len(self.points)} points, special: [{sp}], status: {self.message})"


_SPECIAL_COLUMNS = ["type", "p1", "p2", "period", "amplitude", "fold_gap", "residual", "stepped", "p_tol",
                    "index"]
#: Refinements (by 8 each) of the search runs' first step where a step of the curve finds no fold.
_FINER = 2


def lpc_curve(f2, po, point, p2_0, p1_range=(-np.inf, np.inf), p2_range=(-np.inf, np.inf),
              ntst=None, ncol=None, **options):
    """Continue a fold of periodic orbits (LPC) in two parameters.

    Parameters
    ----------
    f2 : callable
        ``f2(x, p1, p2) -> (n,)`` (a block ``(n, k)`` of states is used if ``f2`` broadcasts).
    po : PeriodicBranch
        The branch (in ``p1`` at ``p2 = p2_0``) that carries the LPC.
    point : SpecialPoint or pandas.Series or label
        Its 'LPC' point.
    p2_0 : float
        Value of ``p2`` on ``po``.
    p1_range, p2_range : (float, float)
        The curve stops when a point leaves this box (Status.RANGE_LEFT).
    ntst, ncol : int, optional
        Mesh of the orbits (default: those of ``po``; ``ntst`` remeshes the start orbit).
    **options
        ``dp2`` (first step in ``p2``, default 1 % of ``max(1, |p2_0|)``), ``dp2_min``,
        ``dp2_max``, ``max_points`` (per direction, default 200), ``direction`` ('both',
        'forward' = increasing p2 at the start, 'backward'), ``ds``, ``ds_max`` (steps of the
        local runs), ``newton_tol``, ``mesh_tol``, ``jac`` (``jac(x, p1, p2) -> (n, n)``, the
        state Jacobian, or with ``vectorized`` ``(k, n, n)`` on a block ``(n, k)``; default central
        differences of ``f2``), ``vectorized`` (``f2``, and ``jac`` if given, take state blocks
        ``(n, k)``: no probe of ``f2`` per search), ``p_scale`` (typical sizes of
        ``(p1, p2)``, default (1, 1): the parameter changing faster in these units is the one
        stepped; the step limits apply to it in its own units), ``cusp`` ('continue', the
        default: at a cusp of cycles the curve goes on along its other arm; 'stop': it ends
        there with :attr:`Status.CUSP`).

    Returns
    -------
    PeriodicCurve
        ``points`` with ``p1``, ``p2``, ``period``; ``special`` with the cusps of cycles ('CPC').
    """
    return _curve("LPC", f2, po, point, p2_0, p1_range, p2_range, ntst, ncol, options)


def pd_curve(f2, po, point, p2_0, p1_range=(-np.inf, np.inf), p2_range=(-np.inf, np.inf),
             ntst=None, ncol=None, **options):
    """Continue a period doubling of periodic orbits (PD) in two parameters.

    Parameters
    ----------
    f2 : callable
        ``f2(x, p1, p2) -> (n,)``.
    po : PeriodicBranch
        The branch (in ``p1`` at ``p2 = p2_0``) that carries the PD point.
    point : SpecialPoint or pandas.Series or label
        Its 'PD' point.
    p2_0 : float
        Value of ``p2`` on ``po``.
    p1_range, p2_range : (float, float)
        The curve stops when a point leaves this box.
    ntst, ncol : int, optional
        Mesh of the orbits (default: those of ``po``).
    **options
        As in :func:`lpc_curve`.

    Returns
    -------
    PeriodicCurve
        ``points`` with ``p1``, ``p2``, ``period``, ``multiplier`` (near -1).
    """
    return _curve("PD", f2, po, point, p2_0, p1_range, p2_range, ntst, ncol, options)


_DEFAULTS = dict(dp2=None, dp2_min=None, dp2_max=None, max_points=200, direction="both",
                 ds=0.02, ds_max=0.2, newton_tol=1e-9, mesh_tol=0.1, jac=None, vectorized=False,
                 p_scale=(1.0, 1.0), cusp="continue")

#: The stepped parameter switches when the other one changes this many times faster (scaled).
_SWITCH_RATIO = 2.0
#: A corrected point whose test function is below this is the LPC / PD point itself.
_AT_POINT = 1e-9


def _curve(kind, f2, po, point, p2_0, p1_range, p2_range, ntst, ncol, options):
    if not callable(f2):
        raise ContinuationError("f2 must be callable f2(x, p1, p2)")
    if not isinstance(po, PeriodicBranch):
        raise ContinuationError(f"{kind.lower()}_curve needs the PeriodicBranch carrying the point")
    bad = set(options) - set(_DEFAULTS)
    if bad:
        raise ContinuationError(f"unknown options {sorted(bad)}")
    o = dict(_DEFAULTS, **options)
    if o["cusp"] not in ("continue", "stop"):
        raise ContinuationError(f"cusp must be 'continue' or 'stop', got {o['cusp']!r}")
    if o["jac"] is not None and not callable(o["jac"]):
        raise ContinuationError("jac must be callable jac(x, p1, p2) or None")
    row = _get_row(po.special, point, kind)
    idx = int(row["index"])
    sol = po._sols[idx]
    p2_0 = float(p2_0)
    if not (p2_range[0] <= p2_0 <= p2_range[1] and p1_range[0] <= sol.p <= p1_range[1]):
        raise ContinuationError(f"the start (p1, p2) = ({sol.p:g}, {p2_0:g}) lies outside the box")
    ncol = po.ncol if ncol is None else ncol
    mesh = sol.mesh if ntst is None else col.adapt_mesh(sol.mesh, sol.Xn, po.ncol, ntst)
    X0 = _onto(sol, po.ncol, mesh, ncol)
    h0 = o["dp2"] or 0.01 * max(1.0, abs(p2_0))
    h_min = o["dp2_min"] or 1e-6 * h0
    h_max = o["dp2_max"] or 50.0 * h0
    n = sol.Xn.shape[1]
    tracer = _Tracer(kind, f2, n, ncol, p1_range, o, p2_range)
    # the branch direction at the start: the chord to the neighbouring orbit of po
    nb = po._sols[idx - 1 if idx > 0 else idx + 1]
    chord = np.concatenate([(X0 - _onto(nb, po.ncol, mesh, ncol)).ravel(),
                            [sol.T - nb.T, sol.p - nb.p]])
    start = tracer.locate(mesh, np.concatenate([X0.ravel(), [sol.T, sol.p]]), chord, p2_0,
                          search=False)
    if start is None:
        raise ContinuationError(f"the {kind} point could not be refined at p2={p2_0:g}")
    rows, cusps, statuses, messages = {}, {}, {}, []
    names = {1: "forward", -1: "backward"}
    for d in resolve_direction(o["direction"]):
        pts, found, status, msg = _follow(tracer, start, d, p1_range, p2_range, h0, h_min, h_max,
                                          o["max_points"], o["p_scale"], o["cusp"])
        rows[d], cusps[d], statuses[names[d]] = pts, found, status
        messages.append(f"{names[d]}: {status.value} ({msg})")
    seq = rows[-1][::-1] if -1 in rows else []
    # the special rows' indices in curve order (the last point before each cusp, in the direction it
    # was followed): the backward run is reversed
    special = [dict(c, index=len(seq) - 1 - c["index"]) for c in cusps.get(-1, [])][::-1]
    offset = len(seq) - 1 if seq and 1 in rows else 0
    special += [dict(c, index=c["index"] + offset) for c in cusps.get(1, [])]
    seq += rows[1][1:] if seq and 1 in rows else rows.get(1, [])
    points = pd.DataFrame([r[0] for r in seq])
    first = next(iter(statuses.values()))
    return PeriodicCurve(kind, points, statuses, "; ".join(messages),
                         [r[1] for r in seq], first, special=special)


def _onto(sol, ncol_old, mesh, ncol):
    """Node values of the orbit ``sol`` on ``mesh`` with ``ncol`` collocation points."""
    return col.evaluate(sol.mesh, sol.Xn, col.node_times(mesh, ncol), ncol_old)


def _follow(tracer, start, d, p1_range, p2_range, h, h_min, h_max, max_points, p_scale, cusp="continue"):
    """Follow the curve from ``start``, first with ``p2`` stepped in direction ``d``.

    ``k`` is the stepped parameter (0: p1, 1: p2) and ``d`` its direction; after every point the
    chord to the previous one decides whether the other parameter now changes faster (scaled by
    ``p_scale``), in which case the roles switch (the step converted by the chord's slope).
    Returns ``(points, cusps, status, message)``; ``cusps`` are the 'CPC' rows (LPC curves),
    ``index`` the position in ``points`` of the point before each.
    """
    pts = [start]
    cusps = []
    rng = (tuple(p1_range), tuple(p2_range))
    sc = np.asarray(p_scale, dtype=float)
    k = 1
    # right after a cusp the last two points lie on the two arms, at one value of the stepped
    # parameter: their chord says nothing about the curve's direction
    turned = False
    # the search runs' first step is refined (at most _FINER times by 8) where a step finds no
    # fold: near a cusp the two folds of a branch come closer than one search step, which then
    # passes both without seeing its test function change sign
    fine = 0
    checked, gaps = set(), {}   # points checked for a cusp ahead; other folds found (_cusp)
    while len(pts) < max_points:
        last = pts[-1][0]
        pv = np.array([last["p1"], last["p2"]])
        if len(pts) > 1 and not turned:
            prev = pts[-2][0]
            dp = (pv - np.array([prev["p1"], prev["p2"]])) / sc
            o = 1 - k
            if abs(dp[o]) > _SWITCH_RATIO * abs(dp[k]) and dp[o] != 0.0:
                # the curve turns in the stepped parameter: step the other one
                h = min(max(h * abs(dp[o]) / max(abs(dp[k]), 1e-300) * sc[o] / sc[k], h_min), h_max)
                k, d = o, (1 if dp[o] > 0 else -1)
            elif dp[k] != 0.0:
                d = 1 if dp[k] > 0 else -1
        bound = rng[k][1] if d > 0 else rng[k][0]
        if (bound - pv[k]) * d <= 1e-12 * max(1.0, abs(pv[k])):
            return pts, cusps, Status.RANGE_LEFT, f"p{k + 1} reached {bound:g}"
        new_k = pv[k] + d * h
        if (bound - new_k) * d < 0:
            new_k = bound
        # secant predictor for the branch parameter (the orbit itself is corrected from the last one)
        z = pts[-1][2].copy()
        o = 1 - k
        slope = 0.0
        if len(pts) > 1 and not turned:
            prev = pts[-2][0]
            dk = pv[k] - (prev["p1"], prev["p2"])[k]
            slope = (pv[o] - (prev["p1"], prev["p2"])[o]) / dk if dk != 0.0 else 0.0
        z[-1] = pv[o] + slope * (new_k - pv[k])
        lo_o, hi_o = rng[o]
        if not (lo_o <= z[-1] <= hi_o) and slope != 0.0:
            # the branch parameter would leave its range first: step it onto its bound instead
            b_o = hi_o if z[-1] > hi_o else lo_o
            z[-1] = pv[k] + (b_o - pv[o]) / slope   # the stepped one where the other meets its bound
            new_k = b_o
            k, o = o, k
            d = 1 if b_o > pv[k] else -1
        # past a cusp both arms are near: the nearest fold, searched both ways, is this arm's
        ds_run = tracer.o["ds"] / 8.0 ** fine
        new = tracer.locate(pts[-1][1][0], z, pts[-1][3], new_k, fixed=k, nearest=bool(cusps), ds=ds_run)
        got = None if new is None else (new[0]["p1"], new[0]["p2"])[o]
        # a point on another orbit family (a fold reported where a branch collapses onto its Hopf
        # point, say) is not the curve's next point: the amplitude along the curve changes smoothly
        amp0 = float(pts[-1][0]["amplitude"])
        jump = new is not None and abs(float(new[0]["amplitude"]) - amp0) > 0.5 * abs(amp0)
        if new is None or jump or abs(got - pv[o]) > 20 * max(h, 1e-12) * (1 + abs(slope)):
            no_fold = new is None and tracer.kind == "LPC" and tracer.failure == "no fold"
            if no_fold and fine < _FINER:
                fine += 1      # the same step again with finer searches first
                continue
            if no_fold and not turned and len(pts) not in checked:
                # no fold a step on: is it a cusp, i.e. has the last point's branch a second fold
                # close by, whose gap closes before the step's end? (checked once per point)
                checked.add(len(pts))
                found = _cusp(tracer, pts, k, ds_run, gaps)
                ahead = None if found is None else (found[0][f"p{k + 1}"] - pv[k]) * d
                if found is not None and 0.0 < ahead <= abs(new_k - pv[k]):
                    row, far = found
                    if row["p_tol"] > h_min:
                        # not yet located to h_min: the next point nine tenths of the way to it,
                        # closer to it than any before (the estimate improves with each)
                        h = 0.9 * ahead
                        continue
                    cusps.append(row)
                    if cusp == "stop":
                        return pts, cusps, Status.CUSP, f"CPC at (p1, p2) = ({row['p1']:.8g}, {row['p2']:.8g})"
                    # on along the other arm, back the way the curve came, from its fold at the
                    # last point's parameters
                    pts.append(far)
                    d, turned = -d, True
                    continue
            h *= 0.5
            if h < h_min:
                return pts, cusps, Status.STEP_COLLAPSED, (
                    f"the {tracer.kind} point was lost after (p1, p2) = ({pv[0]:.8g}, {pv[1]:.8g})")
            continue
        if not (rng[o][0] <= got <= rng[o][1]):
            return pts, cusps, Status.RANGE_LEFT, f"p{o + 1} left {rng[o]} at p{k + 1}={new_k:.8g}"
        pts.append(new)
        turned = False
        h = min(1.5 * h, h_max)
    return pts, cusps, Status.POINT_LIMIT, f"max_points={max_points} reached"


def _cusp(tracer, pts, k, ds, gaps):
    """Whether the LPC curve ``pts`` (stepped in ``p{k+1}``) runs into a cusp of cycles after its
    last point: ``(CPC row, the other arm's point at the last point's parameters)`` or None.

    At a cusp two folds of one branch meet, and their distance ``g`` (in the branch's norm)
    falls as the square root of the stepped parameter's distance from it (the cusp's normal
    form; Kuznetsov 2004, sec. 8.2). The other fold is searched for on the last point's branch
    (:meth:`_Tracer.other_fold`) and followed on its arm back to the parameters of the points
    before (``gaps`` caches them by position). A cusp needs it at the last two points, with the
    gap closing towards the last one; it is located where
    ``g**2``, a smooth function of the stepped parameter ``q``, extrapolates to zero: linearly
    from the last two points, and by a parabola through the last three where the third has a
    second fold as well. ``p_tol`` is then the two estimates' difference, otherwise ``|q_c - q1|``
    (the distance from the last point where both folds were seen). The other parameter,
    period and amplitude are the pairs' means, extrapolated linearly to ``q_c``.
    """
    def other(i):
        # gaps[i]: (the other fold and its gap, or None; whether it came from a search of the branch)
        top = i == len(pts) - 1
        if i in gaps and (gaps[i][0] is not None or not gaps[i][1] or top):
            return gaps[i][0]
        if top:
            gaps[i] = (tracer.other_fold(pts[i], k, ds, ref=pts[i - 1]), True)
        else:
            # farther from the cusp the other fold is farther along the branch, where a search
            # from the point may not reach: follow its arm from the level above
            gaps[i] = (None, False)
            above = other(i + 1)
            if above is not None:
                far, g_above = above
                got = tracer.locate(far[1][0], _with_p(far[2], pts[i], k), far[3], q(pts[i]), fixed=k,
                                    nearest=True, ds=ds)
                if got is not None and got[2].size == pts[i][2].size:
                    g = tracer.distance(far[1][0], q(pts[i]), k, got[2], pts[i][2])
                    if g > g_above:     # the arms part away from the cusp (not the point itself)
                        gaps[i] = ((got, g), False)
        return gaps[i][0]

    def q(r):
        return float((r[0]["p1"], r[0]["p2"])[k])

    n = len(pts)
    if n < 2:
        return None
    levels = []
    for i in (n - 1, n - 2, n - 3):
        if i < 0:
            break
        found = other(i)
        if found is None:
            break
        levels.append((q(pts[i]), found[1] ** 2, pts[i], found[0]))
    if len(levels) == 1:
        # the point before is too far from the cusp for its arm to be followed from the last one:
        # both arms a tenth of the curve's last step back instead (close, so each fold is found
        # from its own arm's point)
        q1, near1, far1 = levels[0][0], levels[0][2], levels[0][3]
        qv = q1 + 0.1 * (q(pts[-2]) - q1)
        a = tracer.locate(near1[1][0], _with_p(near1[2], near1, k), near1[3], qv, fixed=k, nearest=True, ds=ds)
        b = tracer.locate(far1[1][0], _with_p(far1[2], far1, k), far1[3], qv, fixed=k, nearest=True, ds=ds)
        if a is not None and b is not None and a[2].size == b[2].size:
            g = tracer.distance(a[1][0], qv, k, a[2], b[2])
            if g > math.sqrt(levels[0][1]):
                levels.append((qv, g * g, a, b))
    if len(levels) < 2:
        return None
    (q1, G1, near1, far1), (q0, G0, near0, far0) = levels[:2]
    if not (G0 > G1 > 0.0) or q1 == q0:
        return None
    qc = q1 - G1 * (q0 - q1) / (G0 - G1)
    p_tol = abs(qc - q1)
    if len(levels) > 2:
        qs = np.array([lv[0] for lv in levels])
        Gs = np.array([lv[1] for lv in levels])
        if np.unique(qs).size == 3:
            # the parabola through (q_i - q1, G_i): its root nearest the linear estimate
            a2, a1, a0 = np.polyfit(qs - q1, Gs, 2)
            roots = np.roots([a2, a1, a0]) if a2 != 0.0 else np.array([-a0 / a1])
            roots = roots[np.isreal(roots)].real + q1
            if roots.size:
                quad = float(roots[np.argmin(np.abs(roots - qc))])
                p_tol = abs(quad - qc)
                qc = quad
    lam = (qc - q1) / (q1 - q0)

    def mean(name, a, b):
        return 0.5 * (float(a[0][name]) + float(b[0][name]))

    o = "p2" if k == 0 else "p1"
    vals = {}
    for name in (o, "period", "amplitude"):
        m1, m0 = mean(name, near1, far1), mean(name, near0, far0)
        vals[name] = m1 + lam * (m1 - m0)
    p1, p2 = (qc, vals["p2"]) if k == 0 else (vals["p1"], qc)
    row = dict(type="CPC", p1=float(p1), p2=float(p2), period=vals["period"], amplitude=vals["amplitude"],
               fold_gap=math.sqrt(G1), residual=max(float(near1[0]["residual"]), float(far1[0]["residual"])),
               stepped=f"p{k + 1}", p_tol=float(p_tol), index=n - 1)
    return row, far1


def _with_p(z, point, k):
    """``z`` with its branch parameter (the last entry) set to ``point``'s other parameter
    (the one not stepped, ``k``): a predictor at a new value of the stepped one."""
    z = z.copy()
    z[-1] = float((point[0]["p1"], point[0]["p2"])[1 - k])
    return z


def _receding_stop(stop, n=3):
    """``stop`` of a search run for an LPC, ending it also once the fold's test function (the
    tangent's parameter component; the tangents are unit vectors of one metric) has grown in
    magnitude at ``n`` points in a row without a sign change: the run moves away from any fold
    near it. Where the LPC is lost (the curve's end) every search ran its full 12 points both ways,
    about two thirds of the fold-back curve's time."""
    def receding(Q, pts):
        end = stop(Q, pts)
        if end is not None or len(pts) < n + 1:
            return end
        v = [P.t[-1] for P in pts[-(n + 1):]]
        if all(a * b > 0 and abs(b) > abs(a) for a, b in zip(v, v[1:])):
            return Status.POINT_LIMIT, f"no fold ahead (its test function grew at {n} points in a row)"
        return None
    return receding


class _Tracer:
    """Finds the LPC/PD point on the one-parameter branch in ``p1`` at a given ``p2``."""

    def __init__(self, kind, f2, n, ncol, p1_range, o, p2_range=(-np.inf, np.inf)):
        self.kind, self.f2, self.n, self.ncol = kind, f2, n, ncol
        self.p1_range = tuple(p1_range)
        self.ranges = (tuple(p1_range), tuple(p2_range))
        self.o = o
        self.failure = ""

    def _driver(self, mesh, value, fixed, ds=None, max_points=12, receding=True):
        """The one-parameter problem on ``mesh`` with parameter ``fixed`` held at ``value``, its
        driver, and ``pair(p)``, the ``(p1, p2)`` of a branch parameter value ``p``."""
        f2, jac2, vec = self.f2, self.o["jac"], bool(self.o["vectorized"])
        if fixed == 1:
            jac = None if jac2 is None else (lambda x, p: jac2(x, p, value))
            fun = col.ODEFunction(lambda x, p: f2(x, p, value), self.n, vec, jac)
        else:
            jac = None if jac2 is None else (lambda x, p: jac2(x, value, p))
            fun = col.ODEFunction(lambda x, p: f2(x, value, p), self.n, vec, jac)
        lo, hi = self.ranges[1 - fixed]

        def pair(p):
            return (float(p), float(value)) if fixed == 1 else (float(value), float(p))

        o = dict(p_min=lo, p_max=hi, adapt_mesh=False,
                 adapt_every=3, detect=True, mesh_tol=self.o["mesh_tol"], floquet_tol=1e-3,
                 fold_tol=1e-9, stop_at_hopf=False, period_max=np.inf,
                 ntst_max=mesh.size - 1, period_weight=1.0)
        pb = _PeriodicProblem(fun, self.n, self.ncol, mesh, o)
        pb.terminal_kinds = (self.kind,)
        if self.kind == "LPC" and receding:
            pb.stop = _receding_stop(pb.stop)
        opts = ContinuationOptions.build(ds=self.o["ds"] if ds is None else ds, ds_min=1e-9,
                                         ds_max=self.o["ds_max"],
                                         max_points=max_points, newton_tol=self.o["newton_tol"],
                                         max_newton=10, cos_min=0.5, max_dist=np.inf)
        return pb, Driver(pb, opts), pair

    def _row(self, pb, pair, Z, sp=None):
        """The curve row, orbit, state and tangent of the located point ``sp`` at ``Z`` (``sp``
        None: ``Z`` is the point itself)."""
        if sp is None:
            mu = pb.mu(Z)
            q1, q2 = pair(Z.z[-1])
            row = dict(p1=q1, p2=q2, period=float(Z.z[pb.nx]),
                       amplitude=float(Z.data["row"][4]),
                       multiplier=complex(_critical_multiplier(self.kind, mu)),
                       residual=float(np.max(np.abs(pb.residual(Z.z)))),
                       test_value=Z.t[-1] if self.kind == "LPC" else _psi_pd(mu))
            X = Z.z[:pb.nx].reshape(pb.Nn, self.n)
        else:
            q1, q2 = pair(sp.p)
            row = dict(p1=q1, p2=q2, period=sp.period,
                       amplitude=float(Z.data["row"][4]), multiplier=sp.multiplier,
                       residual=sp.residual, test_value=sp.test_value)
            X = sp.x
        return row, (pb.mesh.copy(), X.copy()), Z.z.copy(), Z.t.copy()

    def locate(self, mesh, z, direction, value, search=True, fixed=1, nearest=False, ds=None):
        """The point near ``z`` (on ``mesh``) with parameter ``fixed`` (0: p1, 1: p2) held at
        ``value``, on the branch in the other one (``z[-1]``): ``(row, (mesh, nodes), z, tangent)``.

        ``search=False``: ``z`` is the point already (the start); only its tangent and data
        are computed (a run from exactly the point could not see its test function change
        sign on the first step). ``nearest``: search both ways even when one finds a point
        close by (next to a cusp, where the other arm's fold is close as well). ``ds``: the
        search runs' first step (default the ``ds`` option; a smaller one adds the points its
        steps need to grow to it, by 1.5 per step, so that the runs reach as far)."""
        extra = 0 if ds is None or ds >= self.o["ds"] else math.ceil(math.log(self.o["ds"] / ds) / math.log(1.5))
        pb, drv, pair = self._driver(mesh, value, fixed, ds=ds, max_points=12 + extra)
        t = direction / math.sqrt(direction @ (pb.w * direction))
        X = z[:pb.nx].reshape(pb.Nn, self.n)
        pb.set_phase(X, X)
        # why the last call found nothing: 'no orbit' (the predictor was not corrected onto a
        # branch) or 'no fold' (the branch was searched both ways; the one case a finer search
        # or a cusp can explain)
        self.failure = "no orbit"
        # on the hyperplane through z orthogonal to the branch direction: well posed at a fold
        P, _ = drv.correct(z, pb.w * t, 0.0, t_ref=t, max_newton=20)
        if P is None:
            return None
        try:
            P0 = drv.start(P.z, P.t, P.J)
        except ContinuationError:
            return None
        self.failure = "no fold"
        mu0 = pb.mu(P0)
        psi0 = P0.t[-1] if self.kind == "LPC" else _psi_pd(mu0)
        # the corrected point is the point itself when the hyperplane met the curve there (symmetric
        # curves): a run from it could not see its test function change sign, so take it
        if not search or abs(psi0) < _AT_POINT:
            return self._row(pb, pair, P0)
        best = None
        for d in (1, -1):
            found = self._first(drv.run(replace(P0, t=d * P0.t, data=dict(P0.data))), pb.w, P0)
            if found is not None and (best is None or found[0] < best[0]):
                best = found
            if not nearest and best is not None and best[0] <= 10.0 * self.o["ds_max"]:
                break  # found close by going one way: the other way would only find a farther one
        if best is None:
            return None
        _, sp, Z = best
        return self._row(pb, pair, Z, sp)

    def other_fold(self, L, fixed, ds, ref=None):
        """A second LPC on the branch through the curve point ``L`` (its ``fixed`` parameter held):
        ``(point, gap)``, the nearest one found and its distance from ``L`` in the branch's norm,
        or None.

        Next to a cusp of cycles the other arm's fold is this one. The runs start from ``L``
        itself both ways with the first step ``ds``, or a tenth of ``L``'s distance from the
        neighbouring curve point ``ref`` (a point tuple) where that is smaller: the curve's steps
        shrink towards the cusp with the folds' gap. They grow from it, without the receding
        stop: a run towards the other fold first sees the test function grow."""
        row, (mesh, X), z, t = L
        value = (row["p1"], row["p2"])[fixed]
        if ref is not None and ref[2].size == z.size:
            step = self.distance(mesh, value, fixed, z, ref[2])
            if step > 0.0:
                ds = max(min(ds, 0.1 * step), 1e-9)
        pb, drv, pair = self._driver(mesh, value, fixed, ds=ds, max_points=20, receding=False)
        pb.set_phase(X, X)
        try:
            P0 = drv.start(z, t)
        except ContinuationError:
            return None
        best = None
        for d in (1, -1):
            # the runs start one step away from L: from L itself the rounding of its own test value
            # could make a run find L again and stop there (its kind is terminal)
            P1, _ = drv.step(replace(P0, t=d * P0.t, data=dict(P0.data)), ds)
            if P1 is None:
                continue
            pb.describe(P1)
            found = self._first(drv.run(P1), pb.w, P0)
            if found is not None and found[0] > 0.5 * ds and (best is None or found[0] < best[0]):
                best = found
        if best is None:
            return None
        dist, sp, Z = best
        return self._row(pb, pair, Z, sp), dist

    def _first(self, run, w, P0):
        """``(distance from P0, special point, its branch point)`` of the run's first point of the
        curve's kind, or None."""
        sp = next((s for s in run.special if s.type == self.kind), None)
        if sp is None:
            return None
        Z = run.points[sp.index]
        return _wdist(w, Z.z, P0.z), sp, Z

    def distance(self, mesh, value, fixed, za, zb):
        """Distance of two branch points ``za``, ``zb`` (orbits on ``mesh``) in the norm of the
        branch's arclength."""
        return _wdist(self._driver(mesh, value, fixed)[0].w, za, zb)


def _wdist(w, a, b):
    """The weighted distance ``sqrt(sum w (a - b)^2)``."""
    return math.sqrt(float(np.sum(w * (a - b) ** 2)))
