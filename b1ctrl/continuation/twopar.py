"""Two-parameter continuation of fold (LP) and Hopf (HB) points of ``dx/dt = f(x, p1, p2)``.

* Fold curves: the minimally augmented system ``f = 0, g = 0`` in ``(x, p1, p2)``, ``g`` the
  scalar of a bordered matrix whose borders are refreshed at every accepted point (Govaerts
  2000, sec. 4.3; Kuznetsov 2004, sec. 10.2.1). Cusp (CP, ``<w, B(v, v)> = 0``) and
  Bogdanov-Takens points (BT, ``<w, v> = 0``) are located on the curve.
* Hopf curves: the extended system ``f = 0, A q = i omega q, <c, q> = 1`` in
  ``(x, p1, p2, omega, q)`` (Kuznetsov 2004, sec. 10.2.2), the normalising vector ``c`` refreshed
  at every accepted point; the eigenvector does not count in the arclength. Generalised Hopf
  points (GH, ``l1 = 0``) are located when the first Lyapunov coefficient is computed.

References
----------
Kuznetsov, Yu. A. (2004). *Elements of Applied Bifurcation Theory*, 3rd ed., ch. 8 and 10.
Govaerts, W. (2000). *Numerical Methods for Bifurcations of Dynamical Equilibria*. SIAM.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from ._common import ContinuationError, Status
from .driver import ContinuationOptions, Crossing, DenseProblem, Driver, Run, join_runs, resolve_direction
from .results import BranchResult, SpecialPoint
from .normal_forms import MultilinearForms, lyapunov_from_system
from .testfunctions import (FunctionSystem, critical_pair, fold_bordered, fold_borders,
                            fold_system, hopf_normalise, hopf_system, newton_square)

__all__ = ["fold_curve", "hopf_curve", "TwoParameterCurve"]


@dataclass
class TwoParameterCurve(BranchResult):
    """A curve of codimension-one points in the ``(p1, p2)`` plane.

    Attributes
    ----------
    kind : str
        'LP' or 'HB'.
    points : pandas.DataFrame
        ``p1``, ``p2``, the states, ``arclength``, ``residual`` (max-norm of the defining
        system; on Hopf curves of ``f`` and of ``A q - i omega q`` per unit ``|q|``, without the
        eigenvector's normalisation rows); Hopf curves add ``omega``, ``period`` and ``l1``.
    special : pandas.DataFrame
        Codimension-two points: ``type`` ('CP', 'BT' on fold curves, 'GH' on Hopf curves),
        ``p1``, ``p2``, ``x``, ``residual``, ``test_value``, ``index``.
    status : Status
        Status of the first direction (``statuses`` holds one per direction).
    """

    kind: str
    x: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    state_names: list
    omega: np.ndarray = None
    warnings: list = field(default_factory=list)
    special_points: list = field(default_factory=list)

    def to_pandas(self):
        """The special points as a DataFrame (the same table as :attr:`special`)."""
        return self.special

    def __len__(self):
        return self.p1.size

    def __repr__(self):
        sp = ", ".join(f"{t}@({a:.5g},{b:.5g})" for t, a, b in
                       zip(self.special.get("type", []), self.special.get("p1", []),
                           self.special.get("p2", [])))
        return (f"TwoParameterCurve({self.kind}, {self.p1.size} points, special: [{sp}], "
                f"status: {self.message})")


# ------------------------------------------------------------------------------ shared parts
def _parse_start(start, n_hint=None):
    if isinstance(start, tuple) and len(start) == 2:
        x, p1 = start
        row = {}
    else:
        try:
            x, p1 = start["x"], start["p"]
        except (KeyError, TypeError, IndexError):
            raise ContinuationError(
                "start must be a special-point row (with 'x' and 'p') or a tuple (x, p1)") from None
        row = start
    x = np.asarray(x, dtype=float).reshape(-1)
    if x.size == 0 or not np.all(np.isfinite(x)) or not np.isfinite(float(p1)):
        raise ContinuationError("start point must be finite and non-empty")
    return x, float(p1), row


def _check_common(p1, p2, p1_range, p2_range, scale, n):
    if not (p1_range[0] <= p1 <= p1_range[1]):
        raise ContinuationError(f"p1={p1:g} lies outside p1_range={tuple(p1_range)}")
    if not (p2_range[0] <= p2 <= p2_range[1]):
        raise ContinuationError(f"p2={p2:g} lies outside p2_range={tuple(p2_range)}")
    if scale is None:
        return np.ones(n + 2)
    sc = np.asarray(scale, dtype=float).reshape(-1)
    if sc.size != n + 2 or np.any(sc <= 0):
        raise ContinuationError(f"scale must hold {n + 2} positive numbers (x, p1, p2)")
    return sc


class _CurveProblem(DenseProblem):
    """A codimension-one curve in ``(x, p1, p2, ...)`` whose defining system has auxiliary data
    (borders, a normalising vector) refreshed at every accepted point and restored from the
    point a correction starts at, so that stepping and locating use the same system."""

    def __init__(self, res, jac, weights, bounds, n, refresh, restore, label):
        super().__init__(res, jac, weights, bounds, p_index=n + 1)
        self.n = n
        self._refresh, self._restore, self._label = refresh, restore, label

    def accept(self, P):
        z, aux = self._refresh(P.z)
        P.z = z
        P.data.update(aux=aux, stale=True)  # the driver re-linearises with the refreshed system
        return P

    def prepare(self, P):
        if "aux" in P.data:
            self._restore(P.data["aux"])

    def event_args(self, P):
        n = self.n
        return P.z[:n].copy(), (float(P.z[n]), float(P.z[n + 1]))

    def special_point(self, kind, P, **kw):
        n = self.n
        return SpecialPoint(type=kind, p=float(P.z[n]), p2=float(P.z[n + 1]), x=P.z[:n].copy(),
                            z=P.z.copy(), **kw)

    def label(self, z):
        return self._label(z)


def _run_both(drv, pb, z0, direction):
    """Start point (auxiliary data refreshed), the runs ``direction`` asks for, joined."""
    z, aux = pb._refresh(z0)
    J0 = pb.jacobian(z)
    P0 = drv.start(z, _orient_forward(pb.null_tangent(J0), pb.n + 1), J0)
    P0.data["aux"] = aux
    runs = {}
    order = resolve_direction(direction)
    for d in order:
        if d == -1 and 1 in runs and runs[1].closed:
            runs[d] = Run([P0], [], Status.LOOP_CLOSED,
                          "not needed: curve closed in the forward direction")
            continue
        runs[d] = drv.run(replace(P0, t=d * P0.t, data=dict(P0.data)))
    pts, sps, _ = join_runs(runs)
    names = {1: "forward", -1: "backward"}
    statuses = {names[d]: runs[d].status for d in order}
    message = "; ".join(f"{names[d]}: {runs[d].status.value} ({runs[d].message})" for d in order)
    return pts, sps, statuses, message, [names[d] for d in order]


def _options(ds, ds_min, ds_max, max_points, newton_tol, max_newton, direction, directions):
    if direction is None:
        direction = directions if directions is not None else "both"
    return ContinuationOptions.build(ds=ds, ds_min=ds_min, ds_max=ds_max, max_points=max_points,
                                     newton_tol=newton_tol, max_newton=max_newton,
                                     direction=direction)


def _arclength(pb, Z):
    return np.concatenate([[0.0], np.cumsum(np.sqrt(np.sum(pb.w * np.diff(Z, axis=0) ** 2,
                                                          axis=1)))])


CURVE_COLUMNS = ["type", "p1", "p2", "x", "residual", "test_value", "refined", "index"]


def _result(kind, sps, points, statuses, message, order, Z, n, names, omega=None):
    sps = sorted(sps, key=lambda s: s.index)
    for s in sps:
        s.p2 = float(s.z[n + 1]) if s.z is not None else s.p2
    rows = [dict(type=s.type, p1=s.p, p2=s.p2, x=s.x, residual=s.residual,
                 test_value=s.test_value, refined=s.refined, index=s.index) for s in sps]
    df = pd.DataFrame(rows, columns=CURVE_COLUMNS).astype(
        {"p1": float, "p2": float, "residual": float, "test_value": float})
    return TwoParameterCurve(points=points, special=df, status=statuses[order[0]],
                             statuses=statuses, message=message, kind=kind, x=Z[:, :n].copy(),
                             p1=Z[:, n].copy(), p2=Z[:, n + 1].copy(), state_names=names,
                             omega=omega, special_points=sps)


def _orient_forward(t0, k):
    ref = t0[k] if abs(t0[k]) > 1e-12 else t0[np.argmax(np.abs(t0))]
    return -t0 if ref < 0 else t0


def _scan(drv, pts, psis, name, residual_fn, n, vals=None, rel_floor=0.0):
    """Locate every sign change of the sampled test function ``psis(z, J, i)`` with the driver.

    Each location starts from ``pts[i]``, whose auxiliary data (borders, normalising vector) the
    problem restores, so the defining system used while locating is the one used while stepping.
    ``vals`` are the samples if already computed. Samples below ``rel_floor`` times the largest
    |sample| are "tiny": rounding noise where the test function may vanish identically (a Hopf
    point of a system affine in x has l1 = 0 all along). A sign change counts only where the
    samples on both sides of the tiny ones agree: between two tiny samples it never does.
    """
    out = []
    if vals is None:
        vals = np.array([psis(P.z, P.J, i) for i, P in enumerate(pts)])
    vals = np.asarray(vals, dtype=float)
    fin = np.isfinite(vals)
    floor = rel_floor * float(np.max(np.abs(vals[fin]))) if rel_floor > 0 and fin.any() else 0.0
    tiny = ~(np.abs(vals) > floor) if floor > 0 else np.zeros(vals.size, bool)
    last = len(pts) - 1
    for i in range(last):
        if tiny[i] and tiny[i + 1]:
            continue
        # one tiny sample: the next sample beyond it must confirm the change of sign
        if tiny[i + 1] and not (i + 2 <= last and not tiny[i + 2] and vals[i] * vals[i + 2] < 0):
            continue
        if tiny[i] and not (i >= 1 and not tiny[i - 1] and vals[i - 1] * vals[i + 1] < 0):
            continue
        if np.isfinite(vals[i]) and np.isfinite(vals[i + 1]) and vals[i] * vals[i + 1] < 0:
            c = Crossing(name, lambda Z, i=i: psis(Z.z, Z.J, i), vals[i], vals[i + 1], tol=1e-9)
            loc = drv.locate(pts[i], pts[i + 1], c)
            if loc is None:
                continue
            Z, val, _ = loc
            out.append(drv.pb.special_point(name, Z, residual=residual_fn(Z.z),
                                            test_value=float(val), refined=True, index=i))
    return out


def _p2_turns(drv, pts, residual_fn, n):
    """Locate every extremum of ``p2`` along the curve (the tangent's ``p2`` component changes
    sign) with the driver: rows ``P2MAX`` / ``P2MIN``.

    The joined points' tangents point along their own run (a backward run's against the array
    order), so each is signed along the array order first; a location's trial points are
    oriented like the point it starts from.
    """
    k = n + 1
    if len(pts) < 3:
        return []
    sig = []
    for i, P in enumerate(pts):
        d = (pts[i + 1].z - P.z) if i + 1 < len(pts) else (P.z - pts[i - 1].z)
        sig.append(1.0 if float(np.sum(drv.pb.weights(P.z) * P.t * d)) >= 0 else -1.0)
    vals = np.array([sig[i] * P.t[k] for i, P in enumerate(pts)])
    out = []
    for i in range(len(pts) - 1):
        if not (np.isfinite(vals[i]) and np.isfinite(vals[i + 1]) and vals[i] * vals[i + 1] < 0):
            continue
        name = "P2MAX" if vals[i] > 0 else "P2MIN"
        c = Crossing(name, lambda Z, s=sig[i]: s * float(Z.t[k]), vals[i], vals[i + 1], tol=1e-9, warm=True)
        loc = drv.locate(pts[i], pts[i + 1], c)
        if loc is None:
            continue
        Z, val, _ = loc
        out.append(drv.pb.special_point(name, Z, residual=residual_fn(Z.z), test_value=float(val),
                                        refined=True, index=i))
    return out


# ------------------------------------------------------------------------------ fold curves
def _start(f2, start, p2_0, p1_range, p2_range, jac, state_names, vectorized, scale):
    """Shared start of fold and Hopf curves: parse, check, build the system, check f and f_x there."""
    x0, p1, row = _parse_start(start)
    n = x0.size
    p2_0 = float(p2_0)
    sc = _check_common(p1, p2_0, p1_range, p2_range, scale, n)
    names = list(state_names) if state_names is not None else [f"x{i}" for i in range(n)]
    sys = FunctionSystem(f2, n, 2, jac=jac, vectorized=vectorized)
    f0 = sys.F(x0, [p1, p2_0])
    if not np.all(np.isfinite(f0)):
        raise ContinuationError(f"f is not finite at the start point: {f0}")
    A0 = sys.jac(x0, [p1, p2_0])[:, :n]
    if not np.all(np.isfinite(A0)):
        raise ContinuationError("the Jacobian is not finite at the start point")
    return x0, p1, row, n, p2_0, sc, names, sys, A0


def fold_curve(f2, start, p2_0, p1_range=(-np.inf, np.inf), p2_range=(-np.inf, np.inf),
               jac=None, state_names=None, *, vectorized=False, ds=0.01, ds_min=1e-8,
               ds_max=0.5, max_points=2000, newton_tol=1e-10, max_newton=12,
               direction=None, directions=None, scale=None, detect=("CP", "BT"), events=None):
    """Continue a fold (limit point) of equilibria in two parameters.

    Parameters
    ----------
    f2 : callable
        ``f2(x, p1, p2) -> (n,)`` (``(n, k)`` for ``X`` of shape ``(n, k)`` if ``vectorized``).
    start : pandas.Series or dict or tuple
        An 'LP' row of :attr:`EquilibriumBranch.special` (uses ``x`` and ``p``) or ``(x, p1)``
        near a fold at ``p2 = p2_0``; corrected by Newton at fixed ``p2_0`` first.
    p2_0 : float
        Value of the second parameter at the start.
    p1_range, p2_range : (float, float)
        The curve stops on the boundary of this box (:attr:`Status.RANGE_LEFT`).
    jac : callable, optional
        ``jac(x, p1, p2) -> (n, n)``.
    state_names : list of str, optional
        Names of the states (columns of ``points``).
    vectorized : bool
        ``f2`` accepts ``X`` of shape ``(n, k)`` (finite-difference Jacobians in one call).
    ds, ds_min, ds_max, max_points, newton_tol, max_newton, scale
        As in :func:`~b1ctrl.continuation.equilibria`; ``scale`` has ``n + 2`` entries
        ``(x, p1, p2)``.
    direction : {'both', 'forward', 'backward', 1, -1}
        Default 'both'; 'forward' is increasing ``p2``.
    directions : str, optional
        Alias of ``direction``.
    detect : sequence of {'CP', 'BT'}
        Codimension-two points to locate.
    events : sequence of Event or dict, optional
        User events ``fun(x, (p1, p2)) -> float``, located along the curve and reported in
        ``special`` with ``type`` the label; terminal ones end the curve.

    Returns
    -------
    TwoParameterCurve
    """
    x0, p1, row, n, p2_0, sc, names, sys, A0 = _start(f2, start, p2_0, p1_range, p2_range, jac, state_names,
                                                      vectorized, scale)
    bord = dict(zip("bc", fold_borders(A0)))

    def rj_fixed(y):  # (x, p1) at fixed p2: square start problem
        G, J, _, _ = fold_system(sys, y[:n], [y[n], p2_0], bord["b"], bord["c"])
        return G, J[:, :n + 1]

    y, ok, r = newton_square(rj_fixed, np.concatenate([x0, [p1]]), tol=newton_tol, maxit=30)
    if not ok:
        raise ContinuationError(f"no fold point found near the start (p2={p2_0:g}, residual {r:.3g})")

    def res(z):
        A = sys.jac_x(z[:n], z[n:])
        _, _, g = fold_bordered(A, bord["b"], bord["c"])
        return np.concatenate([sys.F(z[:n], z[n:]), [g]])

    def jacz(z):
        return fold_system(sys, z[:n], z[n:], bord["b"], bord["c"])[1]

    def refresh(z):
        A = sys.jac_x(z[:n], z[n:])
        v, w, _ = fold_bordered(A, bord["b"], bord["c"])
        bord["b"], bord["c"] = w / np.linalg.norm(w), v / np.linalg.norm(v)
        return z, (bord["b"], bord["c"])

    def restore(aux):
        bord["b"], bord["c"] = aux

    pb = _CurveProblem(res, jacz, 1.0 / sc**2, [(n, *p1_range), (n + 1, *p2_range)], n, refresh,
                       restore, lambda z: f"(p1, p2)=({z[n]:.8g}, {z[n + 1]:.8g})")
    drv = Driver(pb, _options(ds, ds_min, ds_max, max_points, newton_tol, max_newton,
                              direction, directions), events)
    pts, events_found, statuses, message, order = _run_both(drv, pb, np.concatenate([y, [p2_0]]),
                                                            drv.o.direction)
    Z = np.array([P.z for P in pts])
    Js = [P.J for P in pts]
    residual_fn = lambda z: float(np.max(np.abs(res(z))))
    resid = np.empty(len(Z))
    for i, z in enumerate(Z):
        U, _, Vt = np.linalg.svd(Js[i][:n, :n])
        bord["b"], bord["c"] = U[:, -1], Vt[-1]  # borders local to the point
        resid[i] = residual_fn(z)
    points = pd.DataFrame({"p1": Z[:, n], "p2": Z[:, n + 1]})
    for i, nm in enumerate(names):
        points[nm] = Z[:, i]
    points["arclength"] = _arclength(pb, Z)
    points["residual"] = resid

    # Null vectors oriented continuously along the curve, for the codimension-two tests.
    V, W = [], []
    for i, z in enumerate(Z):
        U, _, Vt = np.linalg.svd(Js[i][:n, :n])
        v, w = Vt[-1], U[:, -1]
        if V and v @ V[-1] < 0:
            v = -v
        if W and w @ W[-1] < 0:
            w = -w
        V.append(v); W.append(w)

    def nullvecs(z, J, i):
        U, _, Vt = np.linalg.svd(J[:n, :n])
        v, w = Vt[-1], U[:, -1]
        return (v if v @ V[i] >= 0 else -v), (w if w @ W[i] >= 0 else -w)

    def psi_bt(z, J, i):
        v, w = nullvecs(z, J, i)
        return float(w @ v)

    def psi_cp(z, J, i):
        v, w = nullvecs(z, J, i)
        return float(w @ MultilinearForms(sys, z[:n], z[n:]).B2(v)[0])

    rows = []
    detect = tuple(d.upper() for d in detect)
    if "BT" in detect:
        rows += _scan(drv, pts, psi_bt, "BT", residual_fn, n)
    if "CP" in detect:
        rows += _scan(drv, pts, psi_cp, "CP", residual_fn, n)
    return _result("LP", rows + events_found, points, statuses, message, order, Z, n, names)


# ------------------------------------------------------------------------------ Hopf curves
#: A sign change of l1 is a GH point only where |l1| exceeds this fraction of its largest value
#: along the curve (below it l1 is rounding noise about an identically vanishing coefficient).
GH_NOISE_FLOOR = 1e-7


def hopf_curve(f2, start, p2_0, p1_range=(-np.inf, np.inf), p2_range=(-np.inf, np.inf),
               jac=None, state_names=None, *, vectorized=False, ds=0.01, ds_min=1e-8,
               ds_max=0.5, max_points=2000, newton_tol=1e-10, max_newton=12,
               direction=None, directions=None, scale=None, lyapunov=True, detect=("GH",),
               events=None):
    """Continue a Hopf point of equilibria in two parameters.

    Parameters
    ----------
    f2 : callable
        ``f2(x, p1, p2) -> (n,)``.
    start : pandas.Series or dict or tuple
        An 'HB' row of :attr:`EquilibriumBranch.special` (``x``, ``p``, optionally ``omega``
        and ``eigenvector``) or ``(x, p1)`` near a Hopf point at ``p2 = p2_0``.
    p2_0 : float
        Value of the second parameter at the start.
    p1_range, p2_range, jac, state_names, vectorized, ds, ds_min, ds_max, max_points,
    newton_tol, max_newton, direction, directions, scale, events
        As in :func:`fold_curve`.
    lyapunov : bool
        Compute the first Lyapunov coefficient at every point (column ``l1``) and locate
        generalised Hopf points where it changes sign.
    detect : sequence of {'GH', 'P2EXT'}
        ``'P2EXT'``: also locate the extrema of ``p2`` along the curve (rows ``P2MAX`` and
        ``P2MIN``, where the tangent's ``p2`` component vanishes), e.g. the largest stiffness
        at which a Hopf point exists.

    Returns
    -------
    TwoParameterCurve
        ``points`` has ``omega`` (rad per time unit) and ``period = 2 pi / omega``.
    """
    x0, p1, row, n, p2_0, sc, names, sys, A0 = _start(f2, start, p2_0, p1_range, p2_range, jac, state_names,
                                                      vectorized, scale)
    lam, Vec = np.linalg.eig(A0)
    itol = 1e-8 * max(1.0, np.linalg.norm(A0, np.inf))
    k = critical_pair(lam, itol)
    if k is None:
        raise ContinuationError("no complex eigenvalue pair at the start: not near a Hopf point")
    omega0, q0 = float(lam[k].imag), Vec[:, k]
    q0 = hopf_normalise(q0)
    nrm = dict(c=q0.real / (q0.real @ q0.real))
    M = 3 * n + 3  # unknowns: x (n), p1, p2, omega, qr (n), qi (n)

    def unpack(z):
        return z[:n], z[n:n + 2], z[n + 2], z[n + 3:2 * n + 3], z[2 * n + 3:]

    def res(z):
        x, pr, om, qr, qi = unpack(z)
        A = sys.jac_x(x, pr)
        c = nrm["c"]
        return np.concatenate([sys.F(x, pr), A @ qr + om * qi, A @ qi - om * qr,
                               [c @ qr - 1.0, c @ qi]])

    def jacz(z):
        x, pr, om, qr, qi = unpack(z)
        return hopf_system(sys, x, pr, om, qr, qi, nrm["c"])[1]

    def refresh(z):
        x, pr, om, qr, qi = unpack(z)
        q = hopf_normalise(qr + 1j * qi)
        nrm["c"] = q.real / (q.real @ q.real)
        z = z.copy()
        z[n + 3:2 * n + 3], z[2 * n + 3:] = q.real, q.imag
        return z, nrm["c"]

    def restore(c):
        nrm["c"] = c

    def rj_fixed(y):  # drop the p2 column: square start problem at fixed p2
        z = np.concatenate([y[:n + 1], [p2_0], y[n + 1:]])
        G, J = hopf_system(sys, z[:n], z[n:n + 2], z[n + 2], z[n + 3:2 * n + 3], z[2 * n + 3:],
                           nrm["c"])
        return G, np.delete(J, n + 1, axis=1)

    y0 = np.concatenate([x0, [p1, omega0], q0.real, q0.imag])
    y, ok, r = newton_square(rj_fixed, y0, tol=newton_tol, maxit=30)
    if not ok or y[n + 1] <= itol:
        raise ContinuationError(f"no Hopf point found near the start (p2={p2_0:g}, residual {r:.3g})")
    z0 = np.concatenate([y[:n + 1], [p2_0], y[n + 1:]])
    w = np.zeros(M)
    w[:n + 2] = 1.0 / sc**2
    w[n + 2] = 1.0  # omega counts in the arclength; the eigenvector does not
    pb = _CurveProblem(res, jacz, w, [(n, *p1_range), (n + 1, *p2_range)], n, refresh, restore,
                       lambda z: f"(p1, p2)=({z[n]:.8g}, {z[n + 1]:.8g}), omega={z[n + 2]:.6g}")
    drv = Driver(pb, _options(ds, ds_min, ds_max, max_points, newton_tol, max_newton,
                              direction, directions), events)
    pts, events_found, statuses, message, order = _run_both(drv, pb, z0, drv.o.direction)
    Z = np.array([P.z for P in pts])

    def residual_fn(z):
        # |f| and the eigen-equation residual per unit |q|: the normalisation rows are a gauge
        # (the normalising vector in force when the point was found), not part of the answer
        x, pr, om, qr, qi = unpack(z)
        A = sys.jac_x(x, pr)
        s = 1.0 / math.sqrt(float(qr @ qr + qi @ qi))
        return max(float(np.max(np.abs(sys.F(x, pr)))), s * float(np.max(np.abs(A @ qr + om * qi))),
                   s * float(np.max(np.abs(A @ qi - om * qr))))

    om = Z[:, n + 2]
    points = pd.DataFrame({"p1": Z[:, n], "p2": Z[:, n + 1]})
    for i, nm in enumerate(names):
        points[nm] = Z[:, i]
    points["omega"] = om
    points["period"] = 2 * np.pi / om
    points["arclength"] = _arclength(pb, Z)
    points["residual"] = [residual_fn(z) for z in Z]

    def l1_at(z, J=None, i=None):
        x, pr, omz, qr, qi = unpack(z)
        try:
            return lyapunov_from_system(sys, x, pr, omega=omz, q=qr + 1j * qi)
        except (np.linalg.LinAlgError, ContinuationError):
            return np.nan

    rows = []
    detect = tuple(d.upper() for d in detect)
    if "P2EXT" in detect:
        rows += _p2_turns(drv, pts, residual_fn, n)
    if lyapunov:
        points["l1"] = [l1_at(z) for z in Z]
        if "GH" in detect:
            # beyond the data's tables the aircraft is affine in x (tangent continuation, gains held):
            # l1 vanishes identically there and its rounding noise changes sign at every other point
            rows += _scan(drv, pts, l1_at, "GH", residual_fn, n, vals=points["l1"].to_numpy(dtype=float),
                         rel_floor=GH_NOISE_FLOOR)
    return _result("HB", rows + events_found, points, statuses, message, order, Z, n, names,
                   omega=om.copy())
