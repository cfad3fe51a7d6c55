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
        Empty (no codimension-two points are located on these curves yet).
    orbits : list of (mesh, nodes)
        The located orbits, ``orbits[i]`` belonging to ``points.iloc[i]``.
    """

    def __init__(self, kind, points, statuses, message, orbits, status):
        super().__init__(points=points, special=pd.DataFrame(columns=["type", "p1", "p2"]),
                         status=status, statuses=statuses, message=message)
        self.kind = kind
        self.orbits = orbits

    def __len__(self):
        return len(self.points)

    def __repr__(self):
        return f"PeriodicCurve({self.kind}, {len(self.points)} points, status: {self.message})"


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
        local runs), ``newton_tol``, ``mesh_tol``, ``jac``, ``p_scale`` (typical sizes of
        ``(p1, p2)``, default (1, 1): the parameter changing faster in these units is the one
        stepped; the step limits apply to it in its own units).

    Returns
    -------
    PeriodicCurve
        ``points`` with ``p1``, ``p2``, ``period``.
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
                 ds=0.02, ds_max=0.2, newton_tol=1e-9, mesh_tol=0.1, jac=None, p_scale=(1.0, 1.0))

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
    rows, statuses, messages = {}, {}, []
    names = {1: "forward", -1: "backward"}
    for d in resolve_direction(o["direction"]):
        pts, status, msg = _follow(tracer, start, d, p1_range, p2_range, h0, h_min, h_max, o["max_points"],
                                   o["p_scale"])
        rows[d], statuses[names[d]] = pts, status
        messages.append(f"{names[d]}: {status.value} ({msg})")
    seq = rows[-1][::-1] if -1 in rows else []
    seq += rows[1][1:] if seq and 1 in rows else rows.get(1, [])
    points = pd.DataFrame([r[0] for r in seq])
    first = next(iter(statuses.values()))
    return PeriodicCurve(kind, points, statuses, "; ".join(messages),
                         [r[1] for r in seq], first)


def _onto(sol, ncol_old, mesh, ncol):
    """Node values of the orbit ``sol`` on ``mesh`` with ``ncol`` collocation points."""
    return col.evaluate(sol.mesh, sol.Xn, col.node_times(mesh, ncol), ncol_old)


def _follow(tracer, start, d, p1_range, p2_range, h, h_min, h_max, max_points, p_scale):
    """Follow the curve from ``start``, first with ``p2`` stepped in direction ``d``.

    ``k`` is the stepped parameter (0: p1, 1: p2) and ``d`` its direction; after every point the
    chord to the previous one decides whether the other parameter now changes faster (scaled by
    ``p_scale``), in which case the roles switch (the step converted by the chord's slope).
    """
    pts = [start]
    rng = (tuple(p1_range), tuple(p2_range))
    sc = np.asarray(p_scale, dtype=float)
    k = 1
    while len(pts) < max_points:
        last = pts[-1][0]
        pv = np.array([last["p1"], last["p2"]])
        if len(pts) > 1:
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
            return pts, Status.RANGE_LEFT, f"p{k + 1} reached {bound:g}"
        new_k = pv[k] + d * h
        if (bound - new_k) * d < 0:
            new_k = bound
        # secant predictor for the branch parameter (the orbit itself is corrected from the last one)
        z = pts[-1][2].copy()
        o = 1 - k
        slope = 0.0
        if len(pts) > 1:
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
        new = tracer.locate(pts[-1][1][0], z, pts[-1][3], new_k, fixed=k)
        got = None if new is None else (new[0]["p1"], new[0]["p2"])[o]
        # a point on another orbit family (a fold reported where a branch collapses onto its Hopf
        # point, say) is not the curve's next point: the amplitude along the curve changes smoothly
        amp0 = float(pts[-1][0]["amplitude"])
        jump = new is not None and abs(float(new[0]["amplitude"]) - amp0) > 0.5 * abs(amp0)
        if new is None or jump or abs(got - pv[o]) > 20 * max(h, 1e-12) * (1 + abs(slope)):
            h *= 0.5
            if h < h_min:
                return pts, Status.STEP_COLLAPSED, (
                    f"the {tracer.kind} point was lost after (p1, p2) = ({pv[0]:.8g}, {pv[1]:.8g})")
            continue
        if not (rng[o][0] <= got <= rng[o][1]):
            return pts, Status.RANGE_LEFT, f"p{o + 1} left {rng[o]} at p{k + 1}={new_k:.8g}"
        pts.append(new)
        h = min(1.5 * h, h_max)
    return pts, Status.POINT_LIMIT, f"max_points={max_points} reached"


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

    def locate(self, mesh, z, direction, value, search=True, fixed=1):
        """The point near ``z`` (on ``mesh``) with parameter ``fixed`` (0: p1, 1: p2) held at
        ``value``, on the branch in the other one (``z[-1]``): ``(row, (mesh, nodes), z, tangent)``.

        ``search=False``: ``z`` is the point already (the start); only its tangent and data
        are computed (a run from exactly the point could not see its test function change
        sign on the first step)."""
        f2 = self.f2
        if fixed == 1:
            fun = col.ODEFunction(lambda x, p: f2(x, p, value), self.n, False, None)
        else:
            fun = col.ODEFunction(lambda x, p: f2(x, value, p), self.n, False, None)
        lo, hi = self.ranges[1 - fixed]

        def pair(p):
            return (float(p), float(value)) if fixed == 1 else (float(value), float(p))

        o = dict(p_min=lo, p_max=hi, adapt_mesh=False,
                 adapt_every=3, detect=True, mesh_tol=self.o["mesh_tol"], floquet_tol=1e-3,
                 fold_tol=1e-9, stop_at_hopf=False, period_max=np.inf,
                 ntst_max=mesh.size - 1, period_weight=1.0)
        pb = _PeriodicProblem(fun, self.n, self.ncol, mesh, o)
        pb.terminal_kinds = (self.kind,)
        if self.kind == "LPC":
            pb.stop = _receding_stop(pb.stop)
        opts = ContinuationOptions.build(ds=self.o["ds"], ds_min=1e-9, ds_max=self.o["ds_max"],
                                         max_points=12, newton_tol=self.o["newton_tol"],
                                         max_newton=10, cos_min=0.5, max_dist=np.inf)
        drv = Driver(pb, opts)
        t = direction / math.sqrt(direction @ (pb.w * direction))
        X = z[:pb.nx].reshape(pb.Nn, self.n)
        pb.set_phase(X, X)
        # on the hyperplane through z orthogonal to the branch direction: well posed at a fold
        P, _ = drv.correct(z, pb.w * t, 0.0, t_ref=t, max_newton=20)
        if P is None:
            return None
        try:
            P0 = drv.start(P.z, P.t, P.J)
        except ContinuationError:
            return None
        mu0 = pb.mu(P0)
        psi0 = P0.t[-1] if self.kind == "LPC" else _psi_pd(mu0)
        # the corrected point is the point itself when the hyperplane met the curve there (symmetric
        # curves): a run from it could not see its test function change sign, so take it
        if not search or abs(psi0) < _AT_POINT:
            Xs = P0.z[:pb.nx].reshape(pb.Nn, self.n)
            q1, q2 = pair(P0.z[-1])
            row = dict(p1=q1, p2=q2, period=float(P0.z[pb.nx]),
                       amplitude=float(P0.data["row"][4]),
                       multiplier=complex(_critical_multiplier(self.kind, mu0)),
                       residual=float(np.max(np.abs(pb.residual(P0.z)))), test_value=psi0)
            return row, (pb.mesh.copy(), Xs.copy()), P0.z.copy(), P0.t.copy()
        best = None
        for d in (1, -1):
            run = drv.run(replace(P0, t=d * P0.t, data=dict(P0.data)))
            for sp in run.special:
                if sp.type != self.kind:
                    continue
                Z = run.points[sp.index]
                dist = math.sqrt(float(np.sum(pb.w * (Z.z - P0.z) ** 2)))
                if best is None or dist < best[0]:
                    best = (dist, sp, Z)
                break
            if best is not None and best[0] <= 10.0 * self.o["ds_max"]:
                break  # found close by going one way: the other way would only find a farther one
        if best is None:
            return None
        _, sp, Z = best
        q1, q2 = pair(sp.p)
        row = dict(p1=q1, p2=q2, period=sp.period,
                   amplitude=float(Z.data["row"][4]), multiplier=sp.multiplier,
                   residual=sp.residual, test_value=sp.test_value)
        return row, (pb.mesh.copy(), sp.x.copy()), Z.z.copy(), Z.t.copy()
