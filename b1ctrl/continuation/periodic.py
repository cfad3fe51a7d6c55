"""Continuation of periodic orbits of ``dx/dt = f(x, p)`` (AUTO-07p-like).

Orthogonal collocation (:mod:`.collocation`) with an integral phase condition and
pseudo-arclength continuation in ``(x(.), T, p)``; Floquet multipliers from the
condensed collocation Jacobian (:mod:`.floquet`); detection and location of LPC, PD,
NS and BP points; starts from a Hopf point, from a simulated orbit, or by switching
onto the period-doubled branch at a PD point.

References
----------
E. J. Doedel et al., *AUTO-07p: Continuation and bifurcation software for ODEs*
(manual), ch. 2 and 10.
U. M. Ascher, R. M. M. Mattheij, R. D. Russell, *Numerical Solution of Boundary Value
Problems for ODEs*, SIAM 1995.
Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., Springer 2004,
ch. 10.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.sparse as sp
from scipy.interpolate import CubicSpline
from scipy.sparse.linalg import splu

from . import collocation as col
from . import floquet as flq
from ._common import ContinuationError, Status, fd_jacobian

__all__ = ["periodic", "PeriodicBranch"]


@dataclass
class _Sol:
    """One orbit on its mesh: nodes ``Xn`` (N*m+1, n), period ``T``, parameter ``p``."""

    mesh: np.ndarray
    Xn: np.ndarray
    T: float
    p: float

    def y(self):
        return np.concatenate([self.Xn.ravel(), [self.T, self.p]])


@dataclass
class _Step:
    """A converged point with everything computed at it."""

    sol: _Sol
    tan: np.ndarray          # unit tangent (W-norm), oriented along the branch
    mu: np.ndarray           # Floquet multipliers
    det_sign: float          # sign of det of the augmented Jacobian (BP test)
    iters: int
    blocks: np.ndarray


class PeriodicBranch:
    """A computed branch of periodic orbits.

    Attributes
    ----------
    points : pandas.DataFrame
        One row per orbit: ``p``, ``period``, ``stable``, ``n_unstable``, ``amplitude``
        (max over states of (max - min)/2), ``max_<s>``, ``min_<s>``, ``multipliers``
        (complex ndarray, decreasing modulus), ``trivial_multiplier_error`` (|mu_triv - 1|),
        ``error_estimate`` (estimated relative profile error, see
        :func:`collocation.error_estimate`), ``type`` ('' or the special-point type).
    special : pandas.DataFrame
        ``type`` in {'LPC', 'PD', 'NS', 'BP'}, ``p``, ``period``, ``index`` (row of
        ``points``), ``multiplier`` (the critical one), ``residual`` (test function).
    status : Status
    message : str
    state_names : list of str
    ntst, ncol : int
    """

    def __init__(self, state_names, ncol):
        self.state_names = list(state_names)
        self.ncol = ncol
        self._rows = []
        self._sols = []
        self._special = []
        self.status = None
        self.message = ""
        self.points = None
        self.special = None

    @property
    def ntst(self):
        return self._sols[-1].mesh.size - 1 if self._sols else None

    def _finish(self, status, message):
        self.status = status
        self.message = message
        cols = (["p", "period", "stable", "n_unstable", "amplitude"]
                + [f"max_{s}" for s in self.state_names]
                + [f"min_{s}" for s in self.state_names]
                + ["multipliers", "trivial_multiplier_error", "error_estimate", "type"])
        self.points = pd.DataFrame(self._rows, columns=cols)
        self.special = pd.DataFrame(
            self._special, columns=["type", "p", "period", "index", "multiplier", "residual"])

    def orbit(self, i, n_points=None):
        """Profile of orbit ``i`` (a row position of ``points``).

        Parameters
        ----------
        i : int
        n_points : int, optional
            If given, a uniform grid of that many times; default: the collocation nodes.

        Returns
        -------
        t : ndarray (k,)
            Time in ``[0, T]``.
        X : ndarray (k, n)
        """
        s = self._sols[i]
        if n_points is None:
            tau = col.node_times(s.mesh, self.ncol)
            return tau * s.T, s.Xn.copy()
        tau = np.linspace(0.0, 1.0, int(n_points))
        return tau * s.T, col.evaluate(s.mesh, s.Xn, tau, self.ncol)

    def __repr__(self):
        n = 0 if self.points is None else len(self.points)
        return (f"<PeriodicBranch: {n} orbits, special={list(self.special['type'])}, "
                f"status={self.status}>")


# ----------------------------------------------------------------------------------
class _Continuer:
    """Newton corrector, tangent, Floquet and the stepping loop for one branch."""

    def __init__(self, fun, n, ncol, opts):
        self.fun = fun
        self.n = n
        self.m = ncol
        self.o = opts

    # -- linear algebra -------------------------------------------------------------
    def _matrix(self, blocks, dT, dp, cphase, last_row, N):
        n, m = self.n, self.m
        nx = (N * m + 1) * n
        nc = N * m * n
        rows, cols = col.block_indices(N, m, n)
        ar = np.arange(nc)
        per_r = nc + np.arange(n)
        ph_r = nc + n
        arc_r = nc + n + 1
        allx = np.arange(nx)
        r = np.concatenate([rows, ar, ar, per_r, per_r,
                            np.full(nx, ph_r), np.full(nx + 2, arc_r)])
        c = np.concatenate([cols, np.full(nc, nx), np.full(nc, nx + 1),
                            nx - n + np.arange(n), np.arange(n), allx, np.arange(nx + 2)])
        d = np.concatenate([blocks.ravel(), dT, dp, np.ones(n), -np.ones(n),
                            cphase, last_row])
        return sp.csc_matrix((d, (r, c)), shape=(nx + 2, nx + 2))

    @staticmethod
    def _det_sign(lu):
        """Sign of det(A) from ``Pr A Pc = L U`` (L unit lower triangular)."""
        s = -1.0 if np.count_nonzero(lu.U.diagonal() < 0) % 2 else 1.0
        for perm in (lu.perm_r, lu.perm_c):
            seen = np.zeros(perm.size, bool)
            ncyc = 0
            for i in range(perm.size):  # cycle count: O(size), once per converged point
                if not seen[i]:
                    ncyc += 1
                    j = i
                    while not seen[j]:
                        seen[j] = True
                        j = perm[j]
            if (perm.size - ncyc) % 2:
                s = -s
        return s

    def weights(self, mesh):
        W = col.node_weights(mesh, self.m)
        return np.concatenate([np.repeat(W, self.n), [1.0, 1.0]])

    def correct(self, mesh, y0, phase_src, phase_base, arc_base=None, arc_tan=None,
                ds=0.0, fix_p=None, maxiter=None):
        """Newton's method for collocation + periodicity + phase + (arclength | p fixed).

        Returns ``(_Step, None)`` or ``(None, reason)``.
        """
        n, m = self.n, self.m
        N = mesh.size - 1
        Nn = N * m + 1
        nx = Nn * n
        W = self.weights(mesh)
        cphase = col.phase_row(mesh, phase_src, m).ravel()
        phase_const = cphase @ phase_base.ravel()
        if fix_p is None:
            last_row = W * arc_tan
        else:
            last_row = np.zeros(nx + 2)
            last_row[-1] = 1.0
        tol = self.o["newton_tol"]
        maxiter = self.o["newton_maxiter"] if maxiter is None else maxiter
        y = y0.copy()
        prev = np.inf
        for it in range(1, maxiter + 1):
            Xn = y[:nx].reshape(Nn, n)
            T, p = y[nx], y[nx + 1]
            try:
                r, blocks, dT, dp, _ = col.assemble(self.fun, mesh, Xn, T, p, m)
            except FloatingPointError as e:
                return None, str(e)
            if fix_p is None:
                arc = last_row @ (y - arc_base) - ds
            else:
                arc = p - fix_p
            R = np.concatenate([r, Xn[-1] - Xn[0], [cphase @ y[:nx] - phase_const, arc]])
            A = self._matrix(blocks, dT, dp, cphase, last_row, N)
            try:
                # threshold pivoting (0.1, as UMFPACK's default) keeps the fill-reducing
                # column order largely intact: half the fill and time of strict pivoting
                lu = splu(A, permc_spec="COLAMD", diag_pivot_thresh=0.1)
            except RuntimeError:
                return None, "singular Jacobian"
            dy = -lu.solve(R)
            if not np.all(np.isfinite(dy)):
                return None, "non-finite Newton update"
            y = y + dy
            err = np.max(np.abs(dy)) / (1.0 + np.max(np.abs(y)))
            if err < tol:
                if y[nx] <= 0:
                    return None, "period became non-positive"
                sol = _Sol(mesh, y[:nx].reshape(Nn, n).copy(), float(y[nx]), float(y[nx + 1]))
                # the tangent solves [F_y; row] t = e_last with the Jacobian of the last
                # iterate (|dy| < tol, so it is the Jacobian at the solution to O(tol))
                e = np.zeros(nx + 2)
                e[-1] = 1.0
                tan = lu.solve(e)
                tan /= math.sqrt(tan @ (W * tan))
                S, P = flq.transfer_matrices(blocks)
                mu = flq.multipliers(P)
                return _Step(sol, tan, mu, self._det_sign(lu), it, blocks), None
            if it > 2 and err > 2.0 * prev:
                return None, f"Newton diverging (update {err:.1e})"
            prev = err
        return None, f"no convergence in {maxiter} iterations (update {err:.1e})"

    def step(self, A, ds):
        """Pseudo-arclength step of length ``ds`` from point ``A`` (a _Step)."""
        y0 = A.sol.y()
        return self.correct(A.sol.mesh, y0 + ds * A.tan, A.sol.Xn, A.sol.Xn,
                            arc_base=y0, arc_tan=A.tan, ds=ds)

    def remesh_step(self, A):
        """Equidistribute the mesh of point A; interpolate solution and tangent."""
        s = A.sol
        new = col.adapt_mesh(s.mesh, s.Xn, self.m)
        n = self.n
        Nn_old = s.Xn.shape[0]
        Xn = col.remesh(s.mesh, s.Xn, self.m, new)
        tx = col.remesh(s.mesh, A.tan[:-2].reshape(Nn_old, n), self.m, new)
        tan = np.concatenate([tx.ravel(), A.tan[-2:]])
        W = self.weights(new)
        tan /= math.sqrt(tan @ (W * tan))
        return _Step(_Sol(new, Xn, s.T, s.p), tan, A.mu, A.det_sign, A.iters, None)


# ----------------------------------------------------------------------------------
def _nontrivial(mu):
    k = flq.trivial_index(mu)
    return np.delete(mu, k), abs(mu[k] - 1.0)


def _psi_pd(mu):
    nt, _ = _nontrivial(mu)
    return float(np.real(np.prod((1.0 + nt) / (1.0 + np.abs(nt)))))


def _psi_ns(mu):
    nt, _ = _nontrivial(mu)
    k = nt.size
    if k < 2:
        return 1.0
    i, j = np.triu_indices(k, 1)
    pr = nt[i] * nt[j]
    return float(np.real(np.prod((pr - 1.0) / (1.0 + np.abs(pr)))))


def _critical_multiplier(kind, mu):
    nt, _ = _nontrivial(mu)
    if kind == "PD":
        return nt[np.argmin(np.abs(nt + 1.0))]
    if kind == "NS":
        cx = nt[np.abs(nt.imag) > 1e-8]
        pool = cx if cx.size else nt
        return pool[np.argmin(np.abs(np.abs(pool) - 1.0))]
    return nt[np.argmin(np.abs(nt - 1.0))] if nt.size else 1.0 + 0j


def _extrema(sol, ncol):
    """Max and min of each state over the orbit (dense evaluation + parabolic refinement)."""
    N = sol.mesh.size - 1
    k = 8 * N
    tau = np.arange(k) / k
    X = col.evaluate(sol.mesh, sol.Xn, tau, ncol)
    out = []
    for sgn in (1.0, -1.0):
        Y = sgn * X
        i = np.argmax(Y, axis=0)
        c = np.arange(X.shape[1])
        y0, ym, yp = Y[i, c], Y[(i - 1) % k, c], Y[(i + 1) % k, c]
        den = yp - 2 * y0 + ym
        with np.errstate(divide="ignore", invalid="ignore"):
            corr = np.where(den < 0, (yp - ym) ** 2 / (8.0 * den), 0.0)
        out.append(sgn * (y0 - corr))
    return out[0], out[1]


def _hopf_data(f_scalar, row, n):
    """x, omega, q from an HB row; q recomputed from a FD Jacobian if missing."""
    try:
        x = np.asarray(row["x"], dtype=float).reshape(-1)
        p = float(row["p"])
    except (KeyError, TypeError, ValueError):
        raise ContinuationError("the Hopf row needs 'p' and 'x'") from None
    if x.size != n:
        raise ContinuationError(f"Hopf row 'x' has {x.size} components, f has {n}")
    omega = None
    if "omega" in row.index and np.isfinite(row["omega"]):
        omega = float(row["omega"])
    elif "period" in row.index and np.isfinite(row["period"]):
        omega = 2 * np.pi / float(row["period"])
    q = row["eigenvector"] if "eigenvector" in row.index else None
    if q is None or omega is None or np.size(q) != n or not np.all(np.isfinite(q)):
        J = fd_jacobian(f_scalar, x, p)
        w, V = np.linalg.eig(J)
        cand = np.flatnonzero(w.imag > 1e-12)
        if cand.size == 0:
            raise ContinuationError("no complex eigenvalue at the Hopf point")
        k = cand[np.argmin(np.abs(w[cand].real))] if omega is None else \
            cand[np.argmin(np.abs(w[cand] - 1j * omega))]
        omega = float(w[k].imag) if omega is None else omega
        q = V[:, k]
    q = np.asarray(q, dtype=complex).reshape(-1)
    if omega < 0:  # q belongs to +i omega by contract; normalise sign conventions
        omega, q = -omega, np.conj(q)
    return x, p, omega, q / np.linalg.norm(q)


def _estimate_period(t, X):
    """Period of a simulated orbit from the first close return to its initial point."""
    scale = np.ptp(X, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    d = np.linalg.norm((X - X[0]) / scale, axis=1)
    if d.max() <= 0:
        raise ContinuationError("orbit is constant (an equilibrium?)")
    far = np.flatnonzero(d > 0.5 * d.max())
    if far.size == 0:
        raise ContinuationError("cannot estimate the period of the orbit")
    rest = np.arange(far[0], d.size)
    i = rest[np.argmin(d[rest])]
    if d[i] > 0.25 * d.max():
        raise ContinuationError(
            "the orbit does not return near its initial point: supply (t, X) covering "
            "at least one full period of a periodic (converged) solution")
    if 0 < i < d.size - 1:
        # parabolic refinement of the return time on d^2 (smooth near the minimum)
        y = d[i - 1:i + 2] ** 2
        tt = t[i - 1:i + 2]
        c = np.polyfit(tt - tt[1], y, 2)
        if c[0] > 0:
            dt = -c[1] / (2 * c[0])
            if abs(dt) <= abs(tt[2] - tt[0]):
                return float(t[i] + dt - t[0])
    return float(t[i] - t[0])


def _check_opts(o):
    for k in ("ntst", "max_points", "adapt_every"):
        if not (isinstance(o[k], (int, np.integer)) and o[k] >= (2 if k == "ntst" else 1)):
            raise ContinuationError(f"{k} must be a positive integer (ntst >= 2), got {o[k]!r}")
    if not (o["p_min"] < o["p_max"]):
        raise ContinuationError(f"need p_min < p_max, got {o['p_min']} >= {o['p_max']}")
    if not (0 < o["ds_min"] <= abs(o["ds"]) <= o["ds_max"]):
        raise ContinuationError("need 0 < ds_min <= |ds| <= ds_max")
    if not (o["newton_tol"] > 0):
        raise ContinuationError("newton_tol must be positive")
    if not (o["amplitude"] > 0):
        raise ContinuationError("amplitude must be positive")


# ----------------------------------------------------------------------------------
def periodic(f, eq=None, hopf=None, *, orbit=None, p0=None, p_min=-np.inf, p_max=np.inf,
             ntst=None, ncol=4, ds=0.05, ds_min=1e-7, ds_max=1.0, max_points=300,
             amplitude=1e-3, period_max=np.inf, adapt_mesh=True, adapt_every=3,
             state_names=None, newton_tol=1e-9, newton_maxiter=10, vectorized=False,
             jac=None, direction=1, detect=True, mesh_tol=0.1, floquet_tol=1e-3,
             fold_tol=1e-6, stop_at_hopf=True):
    """Continue a branch of periodic orbits of ``dx/dt = f(x, p)``.

    Three ways to start:

    * ``periodic(f, eq, hopf)``: from a Hopf point, a row (Series) or row label of
      ``eq.special`` with type 'HB'. Predictor ``x_hopf + eps Re(q e^{i omega t})``,
      ``T = 2 pi / omega``, corrected with ``p`` free (AUTO's Hopf start).
    * ``periodic(f, orbit=(t, X), p0=...)``: from a simulated orbit covering about one
      period; the period is estimated from the return to the first point and the orbit
      is Newton-corrected at ``p = p0`` before continuing.
    * ``periodic(f, branch, pd)``: at a 'PD' row of ``branch.special`` switch to the
      period-doubled branch (orbit traversed twice plus a multiple of the Floquet
      eigenfunction of the -1 multiplier, period 2T).

    Parameters
    ----------
    f : callable
        ``f(x, p) -> (n,)``; with ``vectorized=True``, ``f(X (n,k), p) -> (n,k)``.
    eq : EquilibriumBranch or PeriodicBranch, optional
    hopf : pandas.Series or label, optional
        HB row of ``eq.special`` or PD row of ``branch.special``.
    orbit : tuple (t (N,), X (N, n)), optional
    p0 : float
        Parameter of ``orbit``.
    p_min, p_max : float
        Parameter window; leaving it ends the branch (Status.RANGE_LEFT) with a last
        point located on the boundary.
    ntst, ncol : int
        Mesh intervals (default 40, or twice the parent's for PD switching) and
        collocation points per interval (2..7).
    ds, ds_min, ds_max : float
        Pseudo-arclength step in the norm ``sqrt(int |x|^2 dtau + T^2 + p^2)``.
    max_points : int
        Maximum number of continuation steps (Status.POINT_LIMIT).
    amplitude : float
        Initial amplitude of the Hopf / PD predictor relative to ``max(1, |x|_inf)``.
    period_max : float
        Stop when the period exceeds this (Status.PERIOD_LIMIT: homoclinic approach).
    stop_at_hopf : bool
        Stop with Status.HOPF_REACHED when a branch that grew from a Hopf point shrinks back to
        the starting amplitude (it has reached a Hopf point, e.g. the other end of an LCO bubble).
    adapt_mesh : bool
        Re-equidistribute the mesh every ``adapt_every`` steps.
    adapt_every : int
        Steps between mesh re-distributions.
    state_names : list of str, optional
    newton_tol : float
        Relative tolerance on the Newton update.
    newton_maxiter : int
    vectorized : bool
    jac : callable, optional
        ``jac(x, p) -> (n, n)`` (``(k, n, n)`` when vectorized); default central FD.
    direction : {1, -1}
        Initial sign of dp for an orbit start.
    detect : bool
        Detect and locate LPC/PD/NS/BP.
    mesh_tol : float
        Stop with Status.MESH_TOO_COARSE when the estimated relative discretisation
        error (:func:`collocation.error_estimate`) exceeds this. (The trivial multiplier
        error is reported, not used: near a homoclinic orbit it is amplified by the huge
        unstable multiplier even when the orbit itself is accurate.)
    floquet_tol : float
        PD/NS/BP detection is skipped on steps where ``|mu_trivial - 1|`` exceeds this
        (the multipliers are not reliable there).
    fold_tol : float
        Sign changes of the p-component of the unit tangent are taken as LPC only if
        it exceeds this at one end of the step.

    Returns
    -------
    PeriodicBranch
    """
    o = dict(p_min=float(p_min), p_max=float(p_max), ncol=ncol, ds=float(ds),
             ds_min=float(ds_min), ds_max=float(ds_max), max_points=max_points,
             amplitude=float(amplitude), period_max=float(period_max), stop_at_hopf=bool(stop_at_hopf),
             adapt_mesh=bool(adapt_mesh), adapt_every=adapt_every,
             newton_tol=float(newton_tol), newton_maxiter=int(newton_maxiter),
             detect=bool(detect), mesh_tol=float(mesh_tol),
             floquet_tol=float(floquet_tol), fold_tol=float(fold_tol))
    if not callable(f):
        raise ContinuationError("f must be callable f(x, p)")
    if direction not in (1, -1):
        raise ContinuationError("direction must be +1 or -1")
    B = col.Basis(ncol)  # validates ncol
    del B

    def f_scalar(x, p):
        x = np.asarray(x, dtype=float)
        if vectorized:
            return np.asarray(f(x[:, None], p), dtype=float)[:, 0]
        return np.asarray(f(x, p), dtype=float)

    # ---------------- starts ------------------------------------------------------
    if isinstance(eq, PeriodicBranch):
        parent = eq
        row = _get_row(parent.special, hopf, "PD")
        idx = int(row["index"])
        s0 = parent._sols[idx]
        n = s0.Xn.shape[1]
        names = parent.state_names
        o["ntst"] = 2 * (s0.mesh.size - 1) if ntst is None else ntst
        _check_opts(o)
        fun = col.ODEFunction(f, n, vectorized, jac)
        cont = _Continuer(fun, n, ncol, o)
        r, blocks, *_ = col.assemble(fun, s0.mesh, s0.Xn, s0.T, s0.p, ncol)
        S, P = flq.transfer_matrices(blocks)
        mu_pd, V = flq.eigenfunction(S, P, -1.0)
        if abs(mu_pd + 1.0) > 0.05:
            raise ContinuationError(f"no multiplier near -1 at this PD row (nearest {mu_pd:.4g})")
        mesh2 = np.concatenate([0.5 * s0.mesh, 0.5 + 0.5 * s0.mesh[1:]])
        X2 = np.vstack([s0.Xn[:-1], s0.Xn[:-1], s0.Xn[:1]])
        V2 = np.vstack([V[:-1], -V[:-1], V[:1]])
        if o["ntst"] != mesh2.size - 1:
            new = col.adapt_mesh(mesh2, X2, ncol, o["ntst"])
            X2 = col.remesh(mesh2, X2, ncol, new)
            V2 = col.remesh(mesh2, V2, ncol, new)
            mesh2 = new
        base = _Sol(mesh2, X2, 2.0 * s0.T, s0.p)
        eps = o["amplitude"] * max(1.0, float(np.max(np.abs(s0.Xn))))
        br = PeriodicBranch(names, ncol)
        return _run_from_direction(cont, br, base, V2, eps, phase_src=X2)

    if orbit is not None:
        if eq is not None or hopf is not None:
            raise ContinuationError("give either (eq, hopf), (branch, pd) or orbit=, not several")
        if p0 is None:
            raise ContinuationError("orbit= needs p0=")
        try:
            t, X = orbit
            t = np.asarray(t, dtype=float).reshape(-1)
            X = np.asarray(X, dtype=float)
        except (TypeError, ValueError):
            raise ContinuationError("orbit must be a tuple (t (N,), X (N, n))") from None
        if X.ndim != 2 or X.shape[0] != t.size or t.size < 8:
            raise ContinuationError("orbit must be (t (N,), X (N, n)) with N >= 8")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(X)) and np.all(np.diff(t) > 0)):
            raise ContinuationError("orbit times must be finite and increasing, X finite")
        n = X.shape[1]
        names = _names(state_names, n)
        o["ntst"] = 40 if ntst is None else ntst
        _check_opts(o)
        p0 = float(p0)
        if not (o["p_min"] <= p0 <= o["p_max"]):
            raise ContinuationError(f"p0={p0} outside [p_min, p_max]")
        _check_f(f_scalar, X[0], p0, n)
        fun = col.ODEFunction(f, n, vectorized, jac)
        cont = _Continuer(fun, n, ncol, o)
        Test = _estimate_period(t, X)
        mesh = col.uniform_mesh(o["ntst"])
        tau = col.node_times(mesh, ncol)
        spl = CubicSpline(t, X, axis=0)
        Xn = spl(np.minimum(t[0] + tau * Test, t[-1]))
        Xn[-1] = Xn[0]
        br = PeriodicBranch(names, ncol)
        return _run_from_orbit(cont, br, _Sol(mesh, Xn, Test, p0), direction)

    if eq is None or hopf is None:
        raise ContinuationError(
            "call periodic(f, eq, hopf_row), periodic(f, branch, pd_row) or "
            "periodic(f, orbit=(t, X), p0=...)")
    special = getattr(eq, "special", None)
    if not isinstance(special, pd.DataFrame):
        raise ContinuationError("eq must have a .special DataFrame")
    row = _get_row(special, hopf, "HB")
    xh = np.asarray(row["x"], dtype=float).reshape(-1) if "x" in row.index else None
    if xh is None:
        raise ContinuationError("the Hopf row has no 'x'")
    n = xh.size
    names = _names(getattr(eq, "state_names", None) or state_names, n)
    o["ntst"] = 40 if ntst is None else ntst
    _check_opts(o)
    _check_f(f_scalar, xh, float(row["p"]), n)
    xh, ph, omega, q = _hopf_data(f_scalar, row, n)
    fun = col.ODEFunction(f, n, vectorized, jac)
    cont = _Continuer(fun, n, ncol, o)
    mesh = col.uniform_mesh(o["ntst"])
    tau = col.node_times(mesh, ncol)
    # Re(q e^{i 2 pi tau}): the critical eigen-direction over one period
    D = np.real(q[None, :] * np.exp(2j * np.pi * tau)[:, None])
    base = _Sol(mesh, np.tile(xh, (tau.size, 1)), 2 * np.pi / omega, ph)
    eps = o["amplitude"] * max(1.0, float(np.max(np.abs(xh))))
    br = PeriodicBranch(names, ncol)
    return _run_from_direction(cont, br, base, D, eps, phase_src=D)


def _names(names, n):
    if names is None:
        return [f"x{i}" for i in range(n)]
    names = list(names)
    if len(names) != n:
        raise ContinuationError(f"state_names has {len(names)} entries, the state has {n}")
    return names


def _check_f(f_scalar, x, p, n):
    try:
        fx = f_scalar(x, p)
    except Exception as e:  # the user's f failing is an argument error
        raise ContinuationError(f"f(x, p) raised {type(e).__name__}: {e}") from None
    if fx.shape != (n,):
        raise ContinuationError(f"f returned shape {fx.shape}, expected ({n},)")
    if not np.all(np.isfinite(fx)):
        raise ContinuationError("f returned non-finite values at the starting point")


def _get_row(special, key, kind):
    if isinstance(key, pd.Series):
        row = key
    else:
        try:
            row = special.loc[key]
        except (KeyError, TypeError):
            raise ContinuationError(f"no row {key!r} in .special") from None
        if isinstance(row, pd.DataFrame):
            raise ContinuationError(f"row label {key!r} is not unique")
    if "type" in row.index and row["type"] != kind:
        raise ContinuationError(f"row is of type {row['type']!r}, expected {kind!r}")
    return row


# ----------------------------------------------------------------------------------
def _run_from_direction(cont, br, base, D, eps, phase_src):
    """First point from ``base`` along the node direction ``D`` (Hopf or PD start)."""
    n = cont.n
    W = cont.weights(base.mesh)
    t0 = np.concatenate([D.ravel(), [0.0, 0.0]])
    t0 /= math.sqrt(t0 @ (W * t0))
    y0 = base.y()
    reason = ""
    for _ in range(5):
        # phase fixed against the direction (Hopf: base is constant) or the base orbit
        A, reason = cont.correct(base.mesh, y0 + eps * t0, phase_src, base.Xn,
                                 arc_base=y0, arc_tan=t0, ds=eps)
        if A is not None:
            break
        eps *= 0.5
    if A is None:
        br._finish(Status.NEWTON_DIVERGED, f"first orbit did not converge: {reason}")
        return br
    # the tangent from correct() is oriented along t0 (amplitude increasing)
    return _loop(cont, br, A)


def _run_from_orbit(cont, br, guess, direction):
    o = cont.o
    y0 = guess.y()
    A, reason = cont.correct(guess.mesh, y0, guess.Xn, guess.Xn, fix_p=guess.p, maxiter=20)
    if A is not None and o["adapt_mesh"]:
        for _ in range(2):
            R = cont.remesh_step(A)
            A2, reason = cont.correct(R.sol.mesh, R.sol.y(), R.sol.Xn, R.sol.Xn,
                                      fix_p=guess.p, maxiter=20)
            if A2 is None:
                break
            A = A2
    if A is None:
        br._finish(Status.NEWTON_DIVERGED, f"correction of the supplied orbit failed: {reason}")
        return br
    # tangent from the fixed-p system has t_p = 1/|.| > 0; orient by `direction`
    A.tan = direction * A.tan
    return _loop(cont, br, A)


def _record(br, cont, A, kind=""):
    mu = A.mu
    nt, terr = _nontrivial(mu)
    mx, mn = _extrema(A.sol, cont.m)
    row = ([A.sol.p, A.sol.T, bool(np.all(np.abs(nt) < 1.0)), int(np.sum(np.abs(nt) > 1.0)),
            float(np.max(mx - mn) / 2.0)] + list(mx) + list(mn)
           + [mu, float(terr), col.error_estimate(A.sol.mesh, A.sol.Xn, cont.m), kind])
    br._rows.append(row)
    br._sols.append(A.sol)
    return len(br._rows) - 1


def _locate(cont, A, ds, psi, psiA, psiB, maxit=14):
    """Illinois regula falsi on the arclength from A for a zero of ``psi(step)``."""
    lo, hi, flo, fhi = 0.0, ds, psiA, psiB
    best = None
    side = 0
    for _ in range(maxit):
        s = hi - fhi * (hi - lo) / (fhi - flo) if fhi != flo else 0.5 * (lo + hi)
        if not (min(lo, hi) < s < max(lo, hi)):
            s = 0.5 * (lo + hi)
        Z, _ = cont.step(A, s)
        if Z is None:
            return best
        fz = psi(Z)
        best = (Z, fz, s)
        if abs(hi - lo) < 1e-10 * (1 + abs(ds)) or fz == 0:
            break
        if np.sign(fz) == np.sign(fhi):
            hi, fhi = s, fz
            if side == -1:
                flo *= 0.5
            side = -1
        else:
            lo, flo = s, fz
            if side == 1:
                fhi *= 0.5
            side = 1
        if abs(fz) < 1e-10:
            break
    return best


def _bisect_sign(cont, A, ds, sgn, sA, maxit=30):
    """Bisection on a sign-valued test (BP: sign of the augmented determinant)."""
    lo, hi = 0.0, ds
    best = None
    for _ in range(maxit):
        s = 0.5 * (lo + hi)
        Z, _ = cont.step(A, s)
        if Z is None:
            break
        best = (Z, 0.0, s)
        if sgn(Z) == sA:
            lo = s
        else:
            hi = s
        if abs(hi - lo) < 1e-9 * (1 + abs(ds)):
            break
    return best


def _loop(cont, br, A):
    """Pseudo-arclength stepping with detection, mesh adaptation and stop criteria."""
    o = cont.o
    _record(br, cont, A)
    ds = o["ds"]
    steps = 0
    since_adapt = 0
    if not (o["p_min"] <= A.sol.p <= o["p_max"]):
        br._finish(Status.RANGE_LEFT, f"first orbit at p={A.sol.p:.6g} outside the window")
        return br
    while True:
        if steps >= o["max_points"]:
            br._finish(Status.POINT_LIMIT, f"max_points={o['max_points']} reached at "
                                           f"p={A.sol.p:.8g}, T={A.sol.T:.6g}")
            return br
        Bp, reason = cont.step(A, ds)
        if Bp is not None:
            cosang = Bp.tan @ (cont.weights(Bp.sol.mesh) * A.tan)
            if cosang < 0.5 and abs(ds) > 4 * o["ds_min"]:
                Bp, reason = None, f"tangent turned too fast (cos={cosang:.2f})"
        if Bp is None:
            ds *= 0.5
            if abs(ds) < o["ds_min"]:
                coarse = br._rows[-1][-2] > 0.1 * o["mesh_tol"]
                br._finish(Status.MESH_TOO_COARSE if coarse else Status.STEP_COLLAPSED
                           if "diverg" not in reason else Status.NEWTON_DIVERGED,
                           f"step collapsed below ds_min={o['ds_min']:g} at p={A.sol.p:.8g}, "
                           f"T={A.sol.T:.6g}: {reason}")
                return br
            continue
        steps += 1
        # ---- window: locate the boundary and stop
        for bound in (o["p_min"], o["p_max"]):
            if np.isfinite(bound) and (A.sol.p - bound) * (Bp.sol.p - bound) < 0:
                Z = _locate(cont, A, ds, lambda Z: Z.sol.p - bound, A.sol.p - bound,
                            Bp.sol.p - bound)
                if o["detect"] and Z is not None:
                    _detect(cont, br, A, Z[0], Z[2])
                if Z is not None:
                    _record(br, cont, Z[0])
                br._finish(Status.RANGE_LEFT, f"parameter left [{o['p_min']:g}, {o['p_max']:g}]"
                                              f" at p={bound:.8g}")
                return br
        if o["detect"]:
            _detect(cont, br, A, Bp, ds)
        _record(br, cont, Bp)
        est = br._rows[-1][-2]
        # a branch that grew from a Hopf point and shrinks back to zero amplitude has reached a
        # (possibly other) Hopf point; continuing would retrace the same orbits backwards
        amps = [r[4] for r in br._rows]
        # back at the Hopf level, or past it: a local amplitude minimum far below the maximum
        back = amps[-1] < 4 * amps[0] or (amps[-1] > amps[-2] and amps[-2] < 0.1 * max(amps))
        if o["stop_at_hopf"] and len(amps) > 3 and max(amps) > 40 * amps[0] and back:
            br._finish(Status.HOPF_REACHED, f"amplitude {amps[-1]:.3g} back to the Hopf level at "
                                            f"p={Bp.sol.p:.10g}: the branch ends on a Hopf point")
            return br
        if Bp.sol.T > o["period_max"]:
            br._finish(Status.PERIOD_LIMIT, f"period {Bp.sol.T:.6g} > period_max="
                                            f"{o['period_max']:g} at p={Bp.sol.p:.10g}: "
                                            f"approaching a homoclinic orbit")
            return br
        if est > o["mesh_tol"]:
            br._finish(Status.MESH_TOO_COARSE,
                       f"estimated discretisation error {est:.1e} > mesh_tol={o['mesh_tol']:g}"
                       f" at p={Bp.sol.p:.8g} (T={Bp.sol.T:.6g}): increase ntst")
            return br
        # ---- step size control (AUTO-like: by Newton iteration count)
        if Bp.iters <= 3:
            ds = math.copysign(min(abs(ds) * 1.5, o["ds_max"]), ds)
        elif Bp.iters >= 6:
            ds = math.copysign(max(abs(ds) * 0.6, o["ds_min"]), ds)
        A = Bp
        since_adapt += 1
        if o["adapt_mesh"] and since_adapt >= o["adapt_every"]:
            since_adapt = 0
            A = cont.remesh_step(A)


def _detect(cont, br, A, Bp, ds):
    """Check the test functions between A and Bp; locate and record special points."""
    events = []
    pA, pB = A.tan[-1], Bp.tan[-1]
    # a sign change of dp/ds at noise level (|t_p| ~ 1e-10 on the almost vertical branch
    # near a homoclinic orbit) is not a fold
    fold = pA * pB < 0 and max(abs(pA), abs(pB)) > cont.o["fold_tol"]
    if fold:
        Z = _locate(cont, A, ds, lambda Z: Z.tan[-1], pA, pB)
        if Z:
            events.append(("LPC", Z))
    # Multiplier-based tests only where the multipliers can be trusted: near a
    # homoclinic orbit the discrete monodromy matrix spans 1e+-60 and its middle
    # multipliers are noise (the trivial one shows it), which would give false PD/NS.
    trust = max(_nontrivial(A.mu)[1], _nontrivial(Bp.mu)[1]) <= cont.o["floquet_tol"]
    if trust and not fold and A.det_sign != Bp.det_sign:
        Z = _bisect_sign(cont, A, ds, lambda Z: Z.det_sign, A.det_sign)
        if Z:
            events.append(("BP", Z))
    for kind, psi in (("PD", _psi_pd), ("NS", _psi_ns)):
        a, b = psi(A.mu), psi(Bp.mu)
        if trust and a * b < 0:
            Z = _locate(cont, A, ds, lambda Z, psi=psi: psi(Z.mu), a, b)
            # a genuine zero, not a jump of the test function (multiplier reordering)
            if not Z or abs(Z[1]) > 1e-3 * max(abs(a), abs(b)):
                continue
            crit = _critical_multiplier(kind, Z[0].mu)
            if kind == "NS" and abs(crit.imag) < 1e-6:
                continue  # neutral saddle (real mu1*mu2 = 1): not a bifurcation
            events.append((kind, Z))
    order = sorted(events, key=lambda e: abs(e[1][2]))
    for kind, (Z, res, _) in order:
        idx = _record(br, cont, Z, kind)
        crit = _critical_multiplier(kind, Z.mu)
        br._special.append([kind, Z.sol.p, Z.sol.T, idx, complex(crit), float(res)])
