"""One-parameter continuation of equilibria of ``dx/dt = f(x, p)`` with LP/HB/BP detection.

Pseudo-arclength continuation (Keller 1977; Allgower & Georg 1990, ch. 2) of the curve
``f(x, p) = 0`` in ``(x, p)``: tangent from the null vector of ``[f_x, f_p]``, Newton corrector
on the bordered system, adaptive step. At every point the eigenvalues of ``f_x`` give stability;
test functions (tangent p-component for folds, determinant of the augmented Jacobian for branch
points, eigenvalue crossings for Hopf points) are monitored, and each sign change is located by
regula falsi along the branch and refined by Newton on a defining system
(:mod:`.testfunctions`). Hopf points carry the first Lyapunov coefficient (:mod:`.normal_forms`).

References
----------
Doedel, E. J. et al. *AUTO-07p: Continuation and bifurcation software for ODEs* (manual).
Kuznetsov, Yu. A. (2004). *Elements of Applied Bifurcation Theory*, 3rd ed., ch. 10.
Allgower, E. L. & Georg, K. (1990). *Numerical Continuation Methods*. Springer.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from ._common import ContinuationError, Status
from .normal_forms import lyapunov_from_system
from .testfunctions import (FunctionSystem, bp_system, critical_pair, fold_borders,
                            fold_system, hopf_normalise, hopf_system, newton_square)

__all__ = ["equilibria", "EquilibriumBranch", "Curve", "CurveRun"]


# =============================================================================== generic curve
@dataclass
class CurveRun:
    """Raw output of one direction of :class:`Curve` continuation."""

    z: list
    t: list
    J: list
    iters: list
    status: Status
    message: str
    closed: bool = False


class Curve:
    """Pseudo-arclength continuation of ``G(z) = 0``, ``G: R^{N+1} -> R^N``.

    Parameters
    ----------
    res : callable
        ``z -> G(z)`` (N,).
    jac : callable
        ``z -> dG/dz`` (N, N+1).
    weights : ndarray (N+1,)
        Arclength metric ``|dz|^2 = sum(weights * dz**2)``; zero weights exclude auxiliary
        unknowns (e.g. eigenvectors) from the step length.
    bounds : list of (index, lo, hi)
        Stop with :attr:`Status.RANGE_LEFT` when ``z[index]`` leaves ``[lo, hi]``; the last
        point is corrected exactly onto the boundary.
    accept : callable, optional
        ``z -> (z, changed)`` called on each accepted point (e.g. to update bordering vectors);
        if ``changed`` the Jacobian is re-evaluated.
    """

    def __init__(self, res, jac, weights, bounds, ds=0.01, ds_min=1e-8, ds_max=0.5,
                 max_points=2000, newton_tol=1e-10, max_newton=12, accept=None,
                 cos_min=0.9, label=lambda z: ""):
        self.res = res
        self.jac = jac
        self.w = np.asarray(weights, dtype=float)
        self.bounds = list(bounds)
        self.ds, self.ds_min, self.ds_max = float(ds), float(ds_min), float(ds_max)
        self.max_points = int(max_points)
        self.tol = float(newton_tol)
        self.max_newton = int(max_newton)
        self.accept = accept
        self.cos_min = cos_min
        self.label = label

    # --------------------------------------------------------------- basic operations
    def wdot(self, a, b):
        return float(np.sum(self.w * a * b))

    def wnorm(self, a):
        return math.sqrt(max(self.wdot(a, a), 0.0))

    def tangent(self, J, t_prev=None):
        """Unit (weighted) tangent: null vector of ``J``, oriented along ``t_prev``."""
        if t_prev is None:
            _, _, Vt = np.linalg.svd(J)
            t = Vt[-1]
        else:
            M = np.vstack([J, self.w * t_prev])
            rhs = np.zeros(M.shape[0])
            rhs[-1] = 1.0
            try:
                t = np.linalg.solve(M, rhs)
            except np.linalg.LinAlgError:
                _, _, Vt = np.linalg.svd(J)
                t = Vt[-1]
            if not np.all(np.isfinite(t)):
                _, _, Vt = np.linalg.svd(J)
                t = Vt[-1]
        nt = self.wnorm(t)
        if nt == 0.0:
            nt = np.linalg.norm(t)
        t = t / nt
        if t_prev is not None and self.wdot(t, t_prev) < 0:
            t = -t
        return t

    def correct(self, zp, t, J0=None, row=None, target=0.0):
        """Newton corrector on ``[G(z); row.(z - zp) - target] = 0``.

        ``row`` defaults to the pseudo-arclength row ``w * t``. The Jacobian ``J0`` (e.g. from
        the previous point) is reused as a chord while convergence is fast and refreshed
        otherwise. Returns ``(z, J, iters, ok, residual)`` with ``J`` evaluated at ``z``.
        """
        if row is None:
            row = self.w * t
        z = np.array(zp, dtype=float)
        J = self.jac(z) if J0 is None else J0
        fresh = J0 is None
        last = np.inf
        for it in range(1, self.max_newton + 1):
            G = self.res(z)
            if not np.all(np.isfinite(G)):
                return z, None, it, False, np.inf
            M = np.vstack([J, row])
            rhs = -np.concatenate([G, [row @ (z - zp) - target]])
            try:
                dz = np.linalg.solve(M, rhs)
            except np.linalg.LinAlgError:
                return z, None, it, False, np.inf
            if not np.all(np.isfinite(dz)):
                return z, None, it, False, np.inf
            z = z + dz
            step = float(np.max(np.abs(dz)))
            if step <= self.tol * (1.0 + float(np.max(np.abs(z)))):
                Jz = self.jac(z)
                G = self.res(z)
                r = float(np.max(np.abs(G))) if G.size else 0.0
                return z, Jz, it, bool(np.all(np.isfinite(Jz))), r
            if step > 0.5 * last and not fresh:
                J = self.jac(z)  # chord convergence too slow: refresh the Jacobian
                fresh = True
            last = step
        return z, None, self.max_newton, False, np.inf

    # --------------------------------------------------------------- main loop
    def _clip(self, za, zb, J, k, bound):
        """Correct onto ``z[k] = bound`` starting from the linear interpolant of ``za, zb``."""
        lam = (bound - za[k]) / (zb[k] - za[k])
        zi = za + lam * (zb - za)
        row = np.zeros_like(za)
        row[k] = 1.0
        zi[k] = bound
        z, Jz, _, ok, _ = self.correct(zi, None, J, row=row, target=0.0)
        if ok:
            z[k] = bound
        return z, Jz, ok

    def run(self, z0, t0, J0, skip_closure=False, free_first=False):
        """Follow the curve from ``z0`` along ``t0`` until a stopping condition.

        ``free_first`` skips the distance and angle checks on the first step: when switching
        at a branch point ``t0`` is only a direction into the new branch, not its tangent.
        """
        zs, ts, Js, its = [z0], [t0], [J0], [0]
        z, t, J = z0, t0, J0
        ds = self.ds
        travelled = 0.0
        status, message = Status.POINT_LIMIT, ""
        closed = False
        while True:
            if len(zs) >= self.max_points:
                status = Status.POINT_LIMIT
                message = f"point limit {self.max_points} reached at {self.label(z)}"
                break
            zp = z + ds * t
            # Full Newton from the predictor (fresh Jacobian): quadratic convergence makes the
            # iteration count a reliable step-size signal, and at a branch point J0 would be
            # singular on the pseudo-arclength hyperplane of the second branch.
            zn, Jn, it, ok, _ = self.correct(zp, t, None)
            reason = "Newton did not converge"
            if ok:
                dist = self.wnorm(zn - z)
                tn = self.tangent(Jn, t)
                cosang = self.wdot(tn, t)
                if free_first and len(zs) == 1:
                    if dist == 0.0 or dist > 10.0 * ds:
                        ok, reason = False, "corrector moved too far"
                elif dist > 2.0 * ds or dist == 0.0:
                    ok, reason = False, "corrector moved too far"
                elif cosang < self.cos_min and ds > 10 * self.ds_min:
                    ok, reason = False, "tangent turned too fast"
            if not ok:
                ds *= 0.5
                if ds < self.ds_min:
                    status = Status.STEP_COLLAPSED
                    message = (f"step size fell below ds_min={self.ds_min:g} at "
                               f"{self.label(z)} ({reason})")
                    break
                continue
            if self.accept is not None:
                zn, changed = self.accept(zn)
                if changed:
                    Jn = self.jac(zn)
                    tn = self.tangent(Jn, t)
            # range check with exact clipping at the boundary
            out = None
            for k, lo, hi in self.bounds:
                if zn[k] < lo or zn[k] > hi:
                    out = (k, lo if zn[k] < lo else hi)
                    break
            if out is not None:
                k, bound = out
                zc, Jc, okc = self._clip(z, zn, J, k, bound)
                if not okc and ds > self.ds_min * 2:
                    # The boundary correction failed from a long step: approach more slowly.
                    ds *= 0.5
                    continue
                if okc and self.wnorm(zc - z) > 1e-12 * (1 + self.wnorm(z)):
                    if self.accept is not None:
                        zc, changed = self.accept(zc)
                        if changed:
                            Jc = self.jac(zc)
                    zs.append(zc); Js.append(Jc); ts.append(self.tangent(Jc, t)); its.append(it)
                status = Status.RANGE_LEFT
                message = f"left the range at {self.label(zs[-1])}"
                break
            travelled += dist
            # loop closure: the chord z -> zn passes close to the start point
            if not skip_closure and travelled > 3.0 * ds and len(zs) > 3:
                d = zn - z
                lam = self.wdot(z0 - z, d) / max(self.wdot(d, d), 1e-300)
                if 0.0 <= lam <= 1.0:
                    perp = self.wnorm(z + lam * d - z0)
                    if perp < 0.1 * dist + 1e-9 and self.wdot(tn, t0) > 0.5:
                        zs.append(z0); ts.append(t0); Js.append(J0); its.append(it)
                        status = Status.LOOP_CLOSED
                        message = f"branch closed on itself after {len(zs)} points"
                        closed = True
                        break
            zs.append(zn); ts.append(tn); Js.append(Jn); its.append(it)
            z, t, J = zn, tn, Jn
            if it <= 3:
                ds = min(ds * 1.5, self.ds_max)
            elif it >= 7:
                ds = max(ds * 0.7, self.ds_min)
        return CurveRun(zs, ts, Js, its, status, message, closed)

    def point_at(self, za, ta, Ja, s):
        """Curve point at pseudo-arclength ``s`` from ``za`` along ``ta``; ``(z, J, ok)``."""
        z, J, _, ok, _ = self.correct(za + s * ta, ta, Ja)
        return z, J, ok

    def locate(self, za, ta, Ja, zb, psi_fun, psia, psib, rel_tol=1e-7, maxit=40):
        """Zero of a test function between two curve points by Illinois regula falsi.

        ``psi_fun(z, J) -> float``. Returns ``(z, J, psi)`` of the best point found.
        """
        sa, sb = 0.0, self.wdot(ta, zb - za)
        fa, fb = psia, psib
        best = None
        side = 0
        for _ in range(maxit):
            s = sb - fb * (sb - sa) / (fb - fa) if fb != fa else 0.5 * (sa + sb)
            if not (min(sa, sb) < s < max(sa, sb)):
                s = 0.5 * (sa + sb)
            z, J, ok = self.point_at(za, ta, Ja, s)
            if not ok:
                s = 0.5 * (sa + sb)
                z, J, ok = self.point_at(za, ta, Ja, s)
                if not ok:
                    break
            fs = psi_fun(z, J)
            best = (z, J, fs)
            if fs == 0.0 or abs(sb - sa) < rel_tol * (abs(sb) + 1e-300):
                break
            if np.sign(fs) == np.sign(fb):
                sb, fb = s, fs
                if side == -1:
                    fa *= 0.5
                side = -1
            else:
                sa, fa = s, fs
                if side == 1:
                    fb *= 0.5
                side = 1
        if best is None:
            return za, Ja, psia
        return best


# =============================================================================== result
@dataclass
class EquilibriumBranch:
    """A branch of equilibria with stability and special points.

    Attributes
    ----------
    points : pandas.DataFrame
        One row per point in arclength order: ``p``, the states, ``stable``, ``n_unstable``,
        ``arclength``, ``residual``.
    special : pandas.DataFrame
        ``type`` ('LP', 'HB', 'BP'), ``p``, ``x`` (ndarray), ``period`` and ``omega`` (HB),
        ``l1`` (HB first Lyapunov coefficient), ``eigenvector`` (HB: complex ``q``, ``|q| = 1``,
        ``A q = i omega q``), ``null_vector`` (LP), ``tangents`` (BP: the two branch directions
        in ``(x, p)``), ``residual`` (max-norm of the defining system after refinement),
        ``refined``, ``index`` (last branch point before the special point), ``arclength``.
    status : Status
        Status of the first direction run (``statuses`` holds one per direction).
    """

    points: pd.DataFrame
    special: pd.DataFrame
    status: Status
    statuses: dict
    message: str
    x: np.ndarray
    p: np.ndarray
    eigenvalues: np.ndarray
    state_names: list
    residuals: np.ndarray
    tangents: np.ndarray
    warnings: list = field(default_factory=list)
    _ctx: dict = field(default=None, repr=False)

    def __len__(self):
        return self.p.size

    def eigenvalues_at(self, i):
        """Eigenvalues of ``f_x`` at point ``i`` (sorted by real part, descending)."""
        return self.eigenvalues[i].copy()

    def switch(self, bp_row, **options):
        """Continue the other branch through a branch point.

        Parameters
        ----------
        bp_row : pandas.Series or int
            A 'BP' row of :attr:`special` (or its positional index).
        **options
            Overrides of the options used for this branch (``p_min``, ``ds``, ...).

        Returns
        -------
        EquilibriumBranch
        """
        ctx = dict(self._ctx)
        ctx.update(options)
        f = ctx.pop("f")
        return equilibria(f, branch=self, bp=bp_row, **ctx)

    def __repr__(self):
        kinds = ", ".join(f"{t}@{p:.6g}" for t, p in zip(self.special.get("type", []),
                                                         self.special.get("p", [])))
        return (f"EquilibriumBranch({self.p.size} points, p in [{self.p.min():.6g}, "
                f"{self.p.max():.6g}], special: [{kinds}], status: {self.message})")


# =============================================================================== helpers
def _sorted_eigs(Jx):
    """Eigenvalues of a stack (N, n, n), sorted by real part then imaginary part, descending."""
    lam = np.linalg.eigvals(Jx)
    order = np.lexsort((-lam.imag, -lam.real), axis=-1)
    return np.take_along_axis(lam, order, axis=-1)


def _orient_sign(v):
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


def _check_start(sys, x0, p0, tol, maxit):
    """Newton in ``x`` at fixed ``p0``; raises :class:`ContinuationError` with a diagnosis."""
    n = sys.n
    pr = np.array([p0])
    x = x0.copy()
    f = sys.F(x, pr)
    if not np.all(np.isfinite(f)):
        raise ContinuationError(f"f(x0, p0) is not finite at p0={p0:g}: {f}")
    fscale = max(1.0, float(np.max(np.abs(f))))
    for _ in range(max(maxit, 30)):
        A = sys.jac(x, pr)[:, :n]
        if not np.all(np.isfinite(A)):
            raise ContinuationError(f"Jacobian of f is not finite near x={x} at p0={p0:g}")
        dx = np.linalg.lstsq(A, -f, rcond=None)[0]
        # Damp to a modest trust region: a start far from equilibrium should fail cleanly.
        lim = 1.0 + np.max(np.abs(x))
        if np.max(np.abs(dx)) > lim:
            dx *= lim / np.max(np.abs(dx))
        x = x + dx
        f = sys.F(x, pr)
        if not np.all(np.isfinite(f)):
            break
        if (np.max(np.abs(dx)) <= tol * (1 + np.max(np.abs(x)))
                or np.max(np.abs(f)) <= tol * 1e-2 * fscale):
            if np.max(np.abs(f)) <= 1e-6 * fscale:
                return x
    raise ContinuationError(
        f"Newton found no equilibrium near x0 at p0={p0:g} (last |f|={np.max(np.abs(f)):.3g}); "
        "give a better starting guess")


# =============================================================================== main API
def equilibria(f, x0=None, p0=None, p_min=-np.inf, p_max=np.inf, jac=None, state_names=None,
               *, vectorized=False, dfdp=None, ds=0.01, ds_min=1e-8, ds_max=0.5,
               max_points=2000, newton_tol=1e-10, max_newton=12, directions="both",
               detect=("LP", "HB", "BP"), scale=None, lyapunov=True, stability_tol=1e-9,
               branch=None, bp=None):
    """Continue a branch of equilibria of ``dx/dt = f(x, p)`` in the scalar parameter ``p``.

    Parameters
    ----------
    f : callable
        ``f(x, p) -> (n,)``.
    x0 : array_like (n,)
        Guess of an equilibrium at ``p0`` (Newton-corrected first).
    p0 : float
        Starting parameter value, inside ``[p_min, p_max]``.
    p_min, p_max : float
        Parameter range; the branch stops (exactly on the boundary) when it leaves it.
    jac : callable, optional
        ``jac(x, p) -> (n, n)``; central differences otherwise.
    state_names : list of str, optional
        Column names of the states (default ``x0 .. x{n-1}``).
    vectorized : bool
        ``f`` accepts ``X`` of shape (n, k) and returns (n, k); used for batched differences.
    dfdp : callable, optional
        ``dfdp(x, p) -> (n,)``.
    ds, ds_min, ds_max : float
        Initial, minimal and maximal pseudo-arclength step (in the scaled metric).
    max_points : int
        Maximum number of points per direction.
    newton_tol : float
        Newton stops when the max-norm of the update is below ``newton_tol * (1 + |z|)``.
    max_newton : int
        Maximum Newton iterations per step.
    directions : {'both', 'forward', 'backward'}
        'forward' starts with increasing ``p`` (at a start on a fold: along the tangent).
    detect : sequence of {'LP', 'HB', 'BP'}
    scale : array_like (n+1,), optional
        Typical magnitudes of ``(x, p)``; the arclength metric uses ``dz / scale``.
    lyapunov : bool
        Compute the first Lyapunov coefficient at Hopf points.
    stability_tol : float
        An eigenvalue is unstable if ``Re > stability_tol * max(1, |f_x|_inf)``.
    branch, bp : EquilibriumBranch and its 'BP' row, optional
        Branch switching: start at the branch point ``bp`` of ``branch`` along the second
        tangent (orthogonal to the first within the null space of ``[f_x, f_p]``).

    Returns
    -------
    EquilibriumBranch

    Raises
    ------
    ContinuationError
        Bad arguments, non-finite ``f`` at the start, ``p0`` outside the range, or no
        equilibrium near ``x0``.
    """
    opts = dict(p_min=p_min, p_max=p_max, jac=jac, state_names=state_names,
                vectorized=vectorized, dfdp=dfdp, ds=ds, ds_min=ds_min, ds_max=ds_max,
                max_points=max_points, newton_tol=newton_tol, max_newton=max_newton,
                directions=directions, detect=detect, scale=scale, lyapunov=lyapunov,
                stability_tol=stability_tol)
    if not callable(f):
        raise ContinuationError("f must be callable as f(x, p)")
    switching = bp is not None
    if switching:
        if branch is None:
            raise ContinuationError("branch switching needs branch=<EquilibriumBranch> and bp=<row>")
        if isinstance(bp, (int, np.integer)):
            bp = branch.special.iloc[int(bp)]
        if bp["type"] != "BP":
            raise ContinuationError(f"branch switching needs a 'BP' row, got {bp['type']!r}")
        x0 = np.asarray(bp["x"], dtype=float)
        p0 = float(bp["p"])
        if state_names is None:
            state_names = branch.state_names
            opts["state_names"] = state_names
    if x0 is None or p0 is None:
        raise ContinuationError("x0 and p0 are required")
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 1 or x0.size == 0:
        raise ContinuationError(f"x0 must be a non-empty 1-D array, got shape {x0.shape}")
    n = x0.size
    try:
        p0 = float(p0)
    except (TypeError, ValueError):
        raise ContinuationError(f"p0 must be a float, got {p0!r}") from None
    if not np.isfinite(p0) or not np.all(np.isfinite(x0)):
        raise ContinuationError("x0 and p0 must be finite")
    if not p_min <= p_max:
        raise ContinuationError(f"p_min={p_min} must not exceed p_max={p_max}")
    if not (p_min <= p0 <= p_max):
        raise ContinuationError(f"p0={p0:g} lies outside [p_min, p_max]=[{p_min:g}, {p_max:g}]")
    if directions not in ("both", "forward", "backward"):
        raise ContinuationError(f"directions must be 'both', 'forward' or 'backward', got {directions!r}")
    detect = tuple(d.upper() for d in detect)
    bad = set(detect) - {"LP", "HB", "BP"}
    if bad:
        raise ContinuationError(f"unknown special point types in detect: {sorted(bad)}")
    if state_names is None:
        state_names = [f"x{i}" for i in range(n)]
    state_names = list(state_names)
    if len(state_names) != n:
        raise ContinuationError(f"state_names has {len(state_names)} names for {n} states")
    if scale is None:
        sc = np.ones(n + 1)
    else:
        sc = np.asarray(scale, dtype=float).reshape(-1)
        if sc.size != n + 1 or np.any(sc <= 0) or not np.all(np.isfinite(sc)):
            raise ContinuationError(f"scale must hold {n + 1} positive numbers (x and p)")
    if not (0 < ds_min <= ds <= ds_max):
        raise ContinuationError("need 0 < ds_min <= ds <= ds_max")

    sys = FunctionSystem(f, n, 1, jac=jac, dfdp=dfdp, vectorized=vectorized)
    try:
        f0 = sys.F(x0, [p0])
    except ContinuationError:
        raise
    except Exception as exc:  # the user's f failed: report it as a bad argument
        raise ContinuationError(f"f(x0, p0) raised {type(exc).__name__}: {exc}") from exc
    if not np.all(np.isfinite(f0)):
        raise ContinuationError(f"f(x0, p0) is not finite at p0={p0:g}: {f0}")

    weights = 1.0 / sc**2
    res = lambda z: sys.F(z[:n], z[n:])
    jacz = lambda z: sys.jac(z[:n], z[n:])
    label = lambda z: f"p={z[n]:.8g}"
    curve = Curve(res, jacz, weights, [(n, p_min, p_max)], ds=ds, ds_min=ds_min, ds_max=ds_max,
                  max_points=max_points, newton_tol=newton_tol, max_newton=max_newton,
                  label=label)

    if switching:
        z0 = np.concatenate([x0, [p0]])
        J0 = jacz(z0)
        t_second = np.asarray(bp["tangents"][1], dtype=float)
        t0 = t_second / curve.wnorm(t_second)
    else:
        x0 = _check_start(sys, x0, p0, newton_tol, max_newton)
        z0 = np.concatenate([x0, [p0]])
        J0 = jacz(z0)
        t0 = curve.tangent(J0)
        # 'forward' means increasing p; at a fold use the sign of the largest component.
        ref = t0[n] if abs(t0[n]) > 1e-12 else t0[np.argmax(np.abs(t0))]
        if ref < 0:
            t0 = -t0

    runs = {}
    order = {"both": ("forward", "backward"), "forward": ("forward",),
             "backward": ("backward",)}[directions]
    for d in order:
        if d == "backward" and "forward" in runs and runs["forward"].closed:
            # An isola is complete after one pass; the other direction would retrace it.
            runs[d] = CurveRun([z0], [-t0], [J0], [0], Status.LOOP_CLOSED,
                               "not needed: branch closed in the forward direction")
            continue
        runs[d] = curve.run(z0, t0 if d == "forward" else -t0, J0, free_first=switching)

    # Join: backward half reversed, then forward half (start point once).
    zs, ts, Js, its = [], [], [], []
    if "backward" in runs:
        rb = runs["backward"]
        zs += rb.z[::-1]; Js += rb.J[::-1]; its += rb.iters[::-1]
        ts += [-t for t in rb.t[::-1]]  # re-orient along the joined branch
    if "forward" in runs:
        rf = runs["forward"]
        start = 1 if zs else 0
        zs += rf.z[start:]; ts += rf.t[start:]; Js += rf.J[start:]; its += rf.iters[start:]
    Z = np.array(zs)
    if switching and len(zs) > 1:
        # The start direction of a switched branch is not its tangent; use the chord instead so
        # the fold test does not see a spurious sign change at the branch point.
        i0 = len(runs["backward"].z) - 1 if "backward" in runs else 0
        j = i0 + 1 if i0 + 1 < len(zs) else i0 - 1
        chord = (Z[j] - Z[i0]) * (1 if j > i0 else -1)
        ts[i0] = chord / curve.wnorm(chord)
    T = np.array(ts)
    JJ = np.array(Js)
    N = Z.shape[0]
    istart = len(runs["backward"].z) - 1 if "backward" in runs else 0

    Ax = JJ[:, :, :n]
    lam = _sorted_eigs(Ax)
    anorm = np.max(np.sum(np.abs(Ax), axis=2), axis=1)
    rtol = stability_tol * np.maximum(1.0, anorm)
    n_unst = np.sum(lam.real > rtol[:, None], axis=1)
    imag_tol = 1e-8 * np.maximum(1.0, anorm)
    n_cplx_unst = np.sum((lam.real > rtol[:, None]) & (np.abs(lam.imag) > imag_tol[:, None]),
                         axis=1)
    residuals = np.array([float(np.max(np.abs(res(z)))) for z in Z])
    arcl = np.concatenate([[0.0], np.cumsum([curve.wnorm(Z[i + 1] - Z[i]) for i in range(N - 1)])])

    points = pd.DataFrame({"p": Z[:, n]})
    for i, name in enumerate(state_names):
        points[name] = Z[:, i]
    points["stable"] = n_unst == 0
    points["n_unstable"] = n_unst
    points["arclength"] = arcl
    points["residual"] = residuals
    points["newton_iterations"] = its

    # ------------------------------------------------------------ special points
    warnings_ = []
    rows = []
    bpdet = np.array([np.linalg.det(np.vstack([JJ[i], T[i]])) for i in range(N)])
    # Intervals touching the start of a switched branch: the branch point itself (reported on
    # the parent branch) makes both test functions degenerate there.
    skip = {istart - 1, istart} if switching else set()
    for i in range(N - 1):
        za, zb, ta, Ja = Z[i], Z[i + 1], T[i], JJ[i]
        if "LP" in detect and i not in skip and T[i, n] * T[i + 1, n] < 0:
            row = _refine_lp(sys, curve, za, ta, Ja, zb, T[i, n], T[i + 1, n], newton_tol)
            rows.append(dict(row, index=i))
        if "BP" in detect and i not in skip and bpdet[i] * bpdet[i + 1] < 0:
            row = _refine_bp(sys, curve, za, ta, Ja, zb, T[i], bpdet[i], bpdet[i + 1], newton_tol)
            rows.append(dict(row, index=i))
        if "HB" in detect and n_cplx_unst[i] != n_cplx_unst[i + 1] \
                and np.sign(n_cplx_unst[i + 1] - n_cplx_unst[i]) == np.sign(n_unst[i + 1] - n_unst[i]):
            row = _refine_hb(sys, curve, za, ta, Ja, zb, lam[i], lam[i + 1], imag_tol[i],
                             newton_tol, lyapunov)
            if row is None:
                warnings_.append(f"possible Hopf point between p={za[n]:.8g} and {zb[n]:.8g} "
                                 "could not be refined")
            else:
                rows.append(dict(row, index=i))
    cols = ["type", "p", "x", "period", "omega", "l1", "residual", "refined", "index",
            "arclength", "eigenvector", "null_vector", "tangents"]
    for r in rows:
        r["arclength"] = arcl[r["index"]] + curve.wnorm(r["z"] - Z[r["index"]])
    special = pd.DataFrame([{c: r.get(c) for c in cols} for r in rows], columns=cols)
    if len(special):
        for c in ("period", "omega", "l1"):
            special[c] = special[c].astype(float)
        special = special.sort_values("arclength", kind="stable").reset_index(drop=True)
    else:
        special = special.astype({"p": float, "period": float, "omega": float, "l1": float})

    statuses = {d: runs[d].status for d in order}
    message = "; ".join(f"{d}: {runs[d].status.value} ({runs[d].message})" for d in order)
    ctx = dict(opts, f=f)
    return EquilibriumBranch(points=points, special=special, status=statuses[order[0]],
                             statuses=statuses, message=message, x=Z[:, :n].copy(),
                             p=Z[:, n].copy(), eigenvalues=lam, state_names=state_names,
                             residuals=residuals, tangents=T, warnings=warnings_, _ctx=ctx)


# =============================================================================== refinements
def _base_row(kind, z, n, residual, refined):
    return dict(type=kind, z=z, p=float(z[n]), x=z[:n].copy(), period=np.nan, omega=np.nan,
                l1=np.nan, residual=float(residual), refined=bool(refined), eigenvector=None,
                null_vector=None, tangents=None)


def _refine_lp(sys, curve, za, ta, Ja, zb, psia, psib, tol):
    """Locate a fold by the sign change of the tangent's p-component, then refine by Newton on
    the minimally augmented system ``f = 0, g = 0``."""
    n = sys.n
    psi = lambda z, J: curve.tangent(J, ta)[n]
    zl, Jl, _ = curve.locate(za, ta, Ja, zb, psi, psia, psib, rel_tol=1e-6)
    b, c = fold_borders(Jl[:, :n])
    rj = lambda z: fold_system(sys, z[:n], z[n:], b, c)[:2]
    zr, ok, r = newton_square(rj, zl, tol=tol, maxit=20)
    if not ok or curve.wnorm(zr - zl) > 10 * curve.wnorm(zb - za):
        zr = zl
        r = float(np.max(np.abs(rj(zl)[0])))
    _, _, v, _ = fold_system(sys, zr[:n], zr[n:], b, c)
    row = _base_row("LP", zr, n, r, ok)
    row["null_vector"] = v / np.linalg.norm(v)
    return row


def _refine_bp(sys, curve, za, ta, Ja, zb, tb, psia, psib, tol):
    """Locate a branch point by the sign change of ``det([f_x f_p; t^T])``, then refine by
    Newton on Moore's system; the second branch direction is the null vector of ``[f_x f_p]``
    orthogonal to the branch tangent."""
    n = sys.n

    def psi(z, J):
        return float(np.linalg.det(np.vstack([J, curve.tangent(J, ta)])))

    zl, Jl, _ = curve.locate(za, ta, Ja, zb, psi, psia, psib, rel_tol=1e-8)
    U, _, _ = np.linalg.svd(Jl)
    phi = U[:, -1]
    y0 = np.concatenate([zl, phi, [0.0]])
    rj = lambda y: bp_system(sys, y[:n], y[n], y[n + 1:2 * n + 1], y[2 * n + 1])
    y, ok, r = newton_square(rj, y0, tol=tol, maxit=20)
    zr = y[:n + 1]
    if not ok or curve.wnorm(zr - zl) > 10 * curve.wnorm(zb - za):
        zr, ok = zl, False
        r = float(np.max(np.abs(rj(y0)[0])))
    J = sys.jac(zr[:n], zr[n:])
    _, _, Vt = np.linalg.svd(J)
    Nsp = Vt[-2:].T  # basis of the (two-dimensional) null space at the branch point
    chord = zb - za
    t1 = Nsp @ (Nsp.T @ chord)
    t1 /= np.linalg.norm(t1)
    # Gram-Schmidt within the null space: the second direction is orthogonal to the branch.
    cand = [Nsp[:, 0], Nsp[:, 1]]
    cand.sort(key=lambda v: -abs(np.linalg.norm(v - (v @ t1) * t1)))
    t2 = cand[0] - (cand[0] @ t1) * t1
    t2 /= np.linalg.norm(t2)
    row = _base_row("BP", zr, n, r, ok)
    row["tangents"] = (t1, t2)
    return row


def _refine_hb(sys, curve, za, ta, Ja, zb, lama, lamb, imag_tol, tol, lyapunov):
    """Locate a Hopf point where a complex pair crosses the imaginary axis, then refine by
    Newton on the extended system; a neutral saddle (real pair) is never reported."""
    n = sys.n

    def psi(z, J):
        lam = np.linalg.eigvals(J[:, :n])
        k = critical_pair(lam, imag_tol)
        return np.nan if k is None else float(lam[k].real)

    ka, kb = critical_pair(lama, imag_tol), critical_pair(lamb, imag_tol)
    if ka is None or kb is None:
        return None
    pa, pb = float(lama[ka].real), float(lamb[kb].real)
    if pa * pb > 0:
        return None
    zl, Jl, _ = curve.locate(za, ta, Ja, zb, psi, pa, pb, rel_tol=1e-6)
    lam, V = np.linalg.eig(Jl[:, :n])
    k = critical_pair(lam, imag_tol)
    if k is None:
        return None
    omega = float(lam[k].imag)
    q = hopf_normalise(V[:, k])
    c = q.real / (q.real @ q.real)
    y0 = np.concatenate([zl, [omega], q.real, q.imag])

    def rj(y):
        return hopf_system(sys, y[:n], y[n:n + 1], y[n + 1], y[n + 2:2 * n + 2], y[2 * n + 2:], c)

    y, ok, r = newton_square(rj, y0, tol=tol, maxit=20)
    if not ok or y[n + 1] <= imag_tol or curve.wnorm(y[:n + 1] - zl) > 10 * curve.wnorm(zb - za):
        # Keep the located (unrefined) point rather than losing the Hopf point altogether.
        y, ok = y0, False
        r = float(np.max(np.abs(rj(y0)[0])))
    zr = y[:n + 1]
    omega = float(y[n + 1])
    q = hopf_normalise(y[n + 2:2 * n + 2] + 1j * y[2 * n + 2:])
    row = _base_row("HB", zr, n, r, ok)
    row.update(omega=omega, period=2 * np.pi / omega, eigenvector=q)
    if lyapunov:
        try:
            row["l1"] = lyapunov_from_system(sys, zr[:n], zr[n:], omega=omega, q=q)
        except (np.linalg.LinAlgError, ContinuationError):
            row["l1"] = np.nan
    return row
