"""Two-parameter curves of periodic-orbit bifurcations: folds of cycles (LPC) and period
doublings (PD) of ``dx/dt = f(x, p1, p2)``.

The curve is followed in ``p2`` with a step-size control of its own; at every ``p2`` the point
is found on the one-parameter branch in ``p1`` by the engine's own machinery: the previous
point is corrected onto the new branch on the hyperplane orthogonal to the previous branch
tangent (well posed at a fold, where ``p1`` cannot be fixed), and short runs of the shared
driver (:mod:`.driver`) in both directions locate and refine the LPC (or PD) there, the
nearest one being taken. This is continuation in ``p2`` with an arclength corrector in
``(x, T, p1)``: it follows the curve as long as ``p2`` is monotone along it and reports a
step collapse where the curve turns in ``p2`` (a cusp of cycles) or the point is lost.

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
        'forward' = increasing p2, 'backward'), ``ds``, ``ds_max`` (steps of the local runs in
        ``p1``), ``newton_tol``, ``mesh_tol``, ``jac``.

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
                 ds=0.02, ds_max=0.2, newton_tol=1e-9, mesh_tol=0.1, jac=None)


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
    tracer = _Tracer(kind, f2, n, ncol, p1_range, o)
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
        pts, status, msg = _follow(tracer, start, d, p2_range, h0, h_min, h_max, o["max_points"])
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


def _follow(tracer, start, d, p2_range, h, h_min, h_max, max_points):
    """Follow the curve from ``start`` with ``p2`` moving in direction ``d``."""
    pts = [start]
    while len(pts) < max_points:
        last = pts[-1]
        p2 = last[0]["p2"]
        bound = p2_range[1] if d > 0 else p2_range[0]
        if (bound - p2) * d <= 1e-12 * max(1.0, abs(p2)):
            return pts, Status.RANGE_LEFT, f"p2 reached {bound:g}"
        p2n = p2 + d * h
        hit = (bound - p2n) * d < 0
        if hit:
            p2n = bound
        # secant predictor for p1 (the orbit itself is corrected from the last one)
        z = last[2].copy()
        if len(pts) > 1:
            prev = pts[-2][0]
            slope = (last[0]["p1"] - prev["p1"]) / (last[0]["p2"] - prev["p2"])
            z[-1] = last[0]["p1"] + slope * (p2n - p2)
        new = tracer.locate(last[1][0], z, last[3], p2n)
        if new is None or abs(new[0]["p1"] - last[0]["p1"]) > 20 * max(h, 1e-12) * (
                1 + abs(_slope(pts))):
            h *= 0.5
            if h < h_min:
                return pts, Status.STEP_COLLAPSED, (
                    f"the {tracer.kind} point was lost after p2={p2:.8g} (the curve may turn in "
                    "p2 there)")
            continue
        if not (tracer.p1_range[0] <= new[0]["p1"] <= tracer.p1_range[1]):
            return pts, Status.RANGE_LEFT, f"p1 left {tuple(tracer.p1_range)} at p2={p2n:.8g}"
        pts.append(new)
        h = min(1.5 * h, h_max)
    return pts, Status.POINT_LIMIT, f"max_points={max_points} reached"


def _slope(pts):
    if len(pts) < 2:
        return 0.0
    a, b = pts[-2][0], pts[-1][0]
    return (b["p1"] - a["p1"]) / (b["p2"] - a["p2"])


class _Tracer:
    """Finds the LPC/PD point on the one-parameter branch in ``p1`` at a given ``p2``."""

    def __init__(self, kind, f2, n, ncol, p1_range, o):
        self.kind, self.f2, self.n, self.ncol = kind, f2, n, ncol
        self.p1_range = tuple(p1_range)
        self.o = o

    def locate(self, mesh, z, direction, p2, search=True):
        """The point near ``z`` (on ``mesh``) at ``p2``: ``(row, (mesh, nodes), z, tangent)``.

        ``search=False``: ``z`` is the point already (the start); only its tangent and data
        are computed (a run from exactly the point could not see its test function change
        sign on the first step)."""
        f2 = self.f2
        fun = col.ODEFunction(lambda x, p: f2(x, p, p2), self.n, False, None)
        o = dict(p_min=self.p1_range[0], p_max=self.p1_range[1], adapt_mesh=False,
                 adapt_every=3, detect=True, mesh_tol=self.o["mesh_tol"], floquet_tol=1e-3,
                 fold_tol=1e-9, stop_at_hopf=False, period_max=np.inf,
                 ntst_max=mesh.size - 1, period_weight=1.0)
        pb = _PeriodicProblem(fun, self.n, self.ncol, mesh, o)
        pb.terminal_kinds = (self.kind,)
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
        if not search:
            Xs = P0.z[:pb.nx].reshape(pb.Nn, self.n)
            mu = pb.mu(P0)
            crit = complex(_critical_multiplier(self.kind, mu))
            psi = P0.t[-1] if self.kind == "LPC" else _psi_pd(mu)
            row = dict(p1=float(P0.z[-1]), p2=float(p2), period=float(P0.z[pb.nx]),
                       amplitude=float(P0.data["row"][4]), multiplier=crit,
                       residual=float(np.max(np.abs(pb.residual(P0.z)))), test_value=psi)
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
            if best is not None:
                break  # found going one way: the other way would only find a farther one
        if best is None:
            return None
        _, sp, Z = best
        row = dict(p1=sp.p, p2=float(p2), period=sp.period,
                   amplitude=float(Z.data["row"][4]), multiplier=sp.multiplier,
                   residual=sp.residual, test_value=sp.test_value)
        return row, (pb.mesh.copy(), sp.x.copy()), Z.z.copy(), Z.t.copy()
