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

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ._common import ContinuationError, Status
from .equilibria import Curve, CurveRun
from .normal_forms import MultilinearForms, lyapunov_from_system
from .testfunctions import (FunctionSystem, critical_pair, fold_bordered, fold_borders,
                            fold_system, hopf_normalise, hopf_system, newton_square)

__all__ = ["fold_curve", "hopf_curve", "TwoParameterCurve"]


@dataclass
class TwoParameterCurve:
    """A curve of codimension-one points in the ``(p1, p2)`` plane.

    Attributes
    ----------
    kind : str
        'LP' or 'HB'.
    points : pandas.DataFrame
        ``p1``, ``p2``, the states, ``arclength``, ``residual`` (max-norm of the defining
        system); Hopf curves add ``omega``, ``period`` and ``l1``.
    special : pandas.DataFrame
        Codimension-two points: ``type`` ('CP', 'BT' on fold curves, 'GH' on Hopf curves),
        ``p1``, ``p2``, ``x``, ``residual``, ``test_value``, ``index``.
    status : Status
        Status of the first direction (``statuses`` holds one per direction).
    """

    kind: str
    points: pd.DataFrame
    special: pd.DataFrame
    status: Status
    statuses: dict
    message: str
    x: np.ndarray
    p1: np.ndarray
    p2: np.ndarray
    state_names: list
    omega: np.ndarray = None
    warnings: list = field(default_factory=list)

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


def _check_common(p1, p2, p1_range, p2_range, ds, ds_min, ds_max, directions, scale, n):
    if not (p1_range[0] <= p1 <= p1_range[1]):
        raise ContinuationError(f"p1={p1:g} lies outside p1_range={tuple(p1_range)}")
    if not (p2_range[0] <= p2 <= p2_range[1]):
        raise ContinuationError(f"p2={p2:g} lies outside p2_range={tuple(p2_range)}")
    if not (0 < ds_min <= ds <= ds_max):
        raise ContinuationError("need 0 < ds_min <= ds <= ds_max")
    if directions not in ("both", "forward", "backward"):
        raise ContinuationError(f"directions must be 'both', 'forward' or 'backward', got {directions!r}")
    if scale is None:
        return np.ones(n + 2)
    sc = np.asarray(scale, dtype=float).reshape(-1)
    if sc.size != n + 2 or np.any(sc <= 0):
        raise ContinuationError(f"scale must hold {n + 2} positive numbers (x, p1, p2)")
    return sc


def _run_both(curve, z0, t0, J0, directions):
    order = {"both": ("forward", "backward"), "forward": ("forward",),
             "backward": ("backward",)}[directions]
    runs = {}
    for d in order:
        if d == "backward" and "forward" in runs and runs["forward"].closed:
            runs[d] = CurveRun([z0], [-t0], [J0], [0], Status.LOOP_CLOSED,
                               "not needed: curve closed in the forward direction")
            continue
        runs[d] = curve.run(z0, t0 if d == "forward" else -t0, J0)
    zs, ts, Js = [], [], []
    if "backward" in runs:
        rb = runs["backward"]
        zs += rb.z[::-1]; Js += rb.J[::-1]; ts += [-t for t in rb.t[::-1]]
    if "forward" in runs:
        rf = runs["forward"]
        s = 1 if zs else 0
        zs += rf.z[s:]; Js += rf.J[s:]; ts += rf.t[s:]
    statuses = {d: runs[d].status for d in order}
    message = "; ".join(f"{d}: {runs[d].status.value} ({runs[d].message})" for d in order)
    return np.array(zs), np.array(ts), Js, statuses, message, order


def _orient_forward(t0, k):
    ref = t0[k] if abs(t0[k]) > 1e-12 else t0[np.argmax(np.abs(t0))]
    return -t0 if ref < 0 else t0


def _special_frame(rows):
    cols = ["type", "p1", "p2", "x", "residual", "test_value", "refined", "index"]
    df = pd.DataFrame([{c: r.get(c) for c in cols} for r in rows], columns=cols)
    return df.astype({"p1": float, "p2": float, "residual": float, "test_value": float})


def _scan(curve, Z, T, Js, psis, name, residual_fn, n, prepare=None):
    """Locate every sign change of the sampled test function ``psis(z, J, i)``.

    ``prepare(i)`` restores interval-local auxiliary data (borders, normalising vectors) so the
    defining system used while locating is the one that was used while stepping there.
    """
    rows = []
    vals = np.array([psis(Z[i], Js[i], i) for i in range(len(Z))])
    for i in range(len(Z) - 1):
        if np.isfinite(vals[i]) and np.isfinite(vals[i + 1]) and vals[i] * vals[i + 1] < 0:
            if prepare is not None:
                prepare(i)
            fun = lambda z, J: psis(z, J, i)
            zl, Jl, val = curve.locate(Z[i], T[i], Js[i], Z[i + 1], fun, vals[i], vals[i + 1],
                                       rel_tol=1e-9)
            rows.append(dict(type=name, p1=float(zl[n]), p2=float(zl[n + 1]), x=zl[:n].copy(),
                             residual=residual_fn(zl), test_value=float(val), refined=True,
                             index=i))
    return rows


# ------------------------------------------------------------------------------ fold curves
def _start(f2, start, p2_0, p1_range, p2_range, jac, state_names, vectorized, ds, ds_min, ds_max,
           directions, scale):
    """Shared start of fold and Hopf curves: parse, check, build the system, check f and f_x there."""
    x0, p1, row = _parse_start(start)
    n = x0.size
    p2_0 = float(p2_0)
    sc = _check_common(p1, p2_0, p1_range, p2_range, ds, ds_min, ds_max, directions, scale, n)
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
               directions="both", scale=None, detect=("CP", "BT")):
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
    ds, ds_min, ds_max, max_points, newton_tol, max_newton, directions, scale
        As in :func:`~b1ctrl.continuation.equilibria`; 'forward' is increasing ``p2``;
        ``scale`` has ``n + 2`` entries ``(x, p1, p2)``.
    detect : sequence of {'CP', 'BT'}

    Returns
    -------
    TwoParameterCurve
    """
    x0, p1, row, n, p2_0, sc, names, sys, A0 = _start(f2, start, p2_0, p1_range, p2_range, jac, state_names,
                                                      vectorized, ds, ds_min, ds_max, directions, scale)
    bord = dict(zip("bc", fold_borders(A0)))

    def rj_fixed(y):  # (x, p1) at fixed p2: square start problem
        G, J, _, _ = fold_system(sys, y[:n], [y[n], p2_0], bord["b"], bord["c"])
        return G, J[:, :n + 1]

    y, ok, r = newton_square(rj_fixed, np.concatenate([x0, [p1]]), tol=newton_tol, maxit=30)
    if not ok:
        raise ContinuationError(f"no fold point found near the start (p2={p2_0:g}, residual {r:.3g})")

    def res(z):
        A = sys.jac(z[:n], z[n:])[:, :n]
        _, _, g = fold_bordered(A, bord["b"], bord["c"])
        return np.concatenate([sys.F(z[:n], z[n:]), [g]])

    def jacz(z):
        return fold_system(sys, z[:n], z[n:], bord["b"], bord["c"])[1]

    def accept(z):
        A = sys.jac(z[:n], z[n:])[:, :n]
        v, w, _ = fold_bordered(A, bord["b"], bord["c"])
        bord["b"], bord["c"] = w / np.linalg.norm(w), v / np.linalg.norm(v)
        return z, True

    curve = Curve(res, jacz, 1.0 / sc**2, [(n, *p1_range), (n + 1, *p2_range)], ds=ds,
                  ds_min=ds_min, ds_max=ds_max, max_points=max_points, newton_tol=newton_tol,
                  max_newton=max_newton, accept=accept,
                  label=lambda z: f"(p1, p2)=({z[n]:.8g}, {z[n + 1]:.8g})")
    z0 = np.concatenate([y, [p2_0]])
    accept(z0)
    J0 = jacz(z0)
    t0 = _orient_forward(curve.tangent(J0), n + 1)
    Z, T, Js, statuses, message, order = _run_both(curve, z0, t0, J0, directions)

    residual_fn = lambda z: float(np.max(np.abs(res(z))))
    resid = np.empty(len(Z))
    for i, z in enumerate(Z):
        U, _, Vt = np.linalg.svd(Js[i][:n, :n])
        bord["b"], bord["c"] = U[:, -1], Vt[-1]  # borders local to the point
        resid[i] = residual_fn(z)
    points = pd.DataFrame({"p1": Z[:, n], "p2": Z[:, n + 1]})
    for i, nm in enumerate(names):
        points[nm] = Z[:, i]
    points["arclength"] = np.concatenate(
        [[0.0], np.cumsum([curve.wnorm(Z[i + 1] - Z[i]) for i in range(len(Z) - 1)])])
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

    def prepare(i):
        bord["b"], bord["c"] = W[i].copy(), V[i].copy()

    rows = []
    detect = tuple(d.upper() for d in detect)
    if "BT" in detect:
        rows += _scan(curve, Z, T, Js, psi_bt, "BT", residual_fn, n, prepare)
    if "CP" in detect:
        rows += _scan(curve, Z, T, Js, psi_cp, "CP", residual_fn, n, prepare)
    special = _special_frame(sorted(rows, key=lambda r: r["index"]))
    return TwoParameterCurve("LP", points, special, statuses[order[0]], statuses, message,
                             Z[:, :n].copy(), Z[:, n].copy(), Z[:, n + 1].copy(), names)


# ------------------------------------------------------------------------------ Hopf curves
def hopf_curve(f2, start, p2_0, p1_range=(-np.inf, np.inf), p2_range=(-np.inf, np.inf),
               jac=None, state_names=None, *, vectorized=False, ds=0.01, ds_min=1e-8,
               ds_max=0.5, max_points=2000, newton_tol=1e-10, max_newton=12,
               directions="both", scale=None, lyapunov=True, detect=("GH",)):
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
    p1_range, p2_range, jac, state_names, vectorized, ds, ds_min, ds_max, max_points, newton_tol,
    max_newton, directions, scale
        As in :func:`fold_curve`.
    lyapunov : bool
        Compute the first Lyapunov coefficient at every point (column ``l1``) and locate
        generalised Hopf points where it changes sign.
    detect : sequence of {'GH'}

    Returns
    -------
    TwoParameterCurve
        ``points`` has ``omega`` (rad per time unit) and ``period = 2 pi / omega``.
    """
    x0, p1, row, n, p2_0, sc, names, sys, A0 = _start(f2, start, p2_0, p1_range, p2_range, jac, state_names,
                                                      vectorized, ds, ds_min, ds_max, directions, scale)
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
        A = sys.jac(x, pr)[:, :n]
        c = nrm["c"]
        return np.concatenate([sys.F(x, pr), A @ qr + om * qi, A @ qi - om * qr,
                               [c @ qr - 1.0, c @ qi]])

    def jacz(z):
        x, pr, om, qr, qi = unpack(z)
        return hopf_system(sys, x, pr, om, qr, qi, nrm["c"])[1]

    def accept(z):
        x, pr, om, qr, qi = unpack(z)
        q = hopf_normalise(qr + 1j * qi)
        nrm["c"] = q.real / (q.real @ q.real)
        z = z.copy()
        z[n + 3:2 * n + 3], z[2 * n + 3:] = q.real, q.imag
        return z, True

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
    curve = Curve(res, jacz, w, [(n, *p1_range), (n + 1, *p2_range)], ds=ds, ds_min=ds_min,
                  ds_max=ds_max, max_points=max_points, newton_tol=newton_tol,
                  max_newton=max_newton, accept=accept,
                  label=lambda z: f"(p1, p2)=({z[n]:.8g}, {z[n + 1]:.8g}), omega={z[n + 2]:.6g}")
    z0, _ = accept(z0)
    J0 = jacz(z0)
    t0 = _orient_forward(curve.tangent(J0), n + 1)
    Z, T, Js, statuses, message, order = _run_both(curve, z0, t0, J0, directions)

    def residual_fn(z):
        qr = z[n + 3:2 * n + 3]
        nrm["c"] = qr / (qr @ qr)  # normalisation local to the point
        return float(np.max(np.abs(res(z))))

    om = Z[:, n + 2]
    points = pd.DataFrame({"p1": Z[:, n], "p2": Z[:, n + 1]})
    for i, nm in enumerate(names):
        points[nm] = Z[:, i]
    points["omega"] = om
    points["period"] = 2 * np.pi / om
    points["arclength"] = np.concatenate(
        [[0.0], np.cumsum([curve.wnorm(Z[i + 1] - Z[i]) for i in range(len(Z) - 1)])])
    points["residual"] = [residual_fn(z) for z in Z]

    def l1_at(z, J=None, i=None):
        x, pr, omz, qr, qi = unpack(z)
        try:
            return lyapunov_from_system(sys, x, pr, omega=omz, q=qr + 1j * qi)
        except (np.linalg.LinAlgError, ContinuationError):
            return np.nan

    rows = []
    if lyapunov:
        points["l1"] = [l1_at(z) for z in Z]
        if "GH" in tuple(d.upper() for d in detect):
            def prepare(i):
                qr = Z[i, n + 3:2 * n + 3]
                nrm["c"] = qr / (qr @ qr)

            rows = _scan(curve, Z, T, Js, l1_at, "GH", residual_fn, n, prepare)
    special = _special_frame(rows)
    return TwoParameterCurve("HB", points, special, statuses[order[0]], statuses, message,
                             Z[:, :n].copy(), Z[:, n].copy(), Z[:, n + 1].copy(), names,
                             omega=om.copy())
