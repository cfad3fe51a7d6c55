"""Derivatives, defining systems and test functions for equilibrium bifurcations.

This module holds the pieces shared by one- and two-parameter continuation of equilibria:

* :class:`FunctionSystem` wraps a user right-hand side ``f(x, *params)`` and evaluates it on
  batches of points (one call per distinct parameter vector when ``vectorized=True``), with
  central finite-difference first derivatives and mixed second derivatives.
* Defining systems (residual and Jacobian) for fold (LP), Hopf (HB) and branch points (BP):
  the minimally augmented fold system with a bordered-matrix scalar ``g`` (Govaerts 2000,
  ch. 3; Kuznetsov 2004, sec. 10.2), the standard extended Hopf system
  ``f = 0, (A - i omega I) q = 0`` with a linear normalisation of ``q`` (Kuznetsov 2004,
  sec. 10.2.2), and Moore's regularised branch-point system (Allgower & Georg 1990, sec. 8.3).
* A plain Newton solver for those square systems.

References
----------
Kuznetsov, Yu. A. (2004). *Elements of Applied Bifurcation Theory*, 3rd ed. Springer.
Govaerts, W. (2000). *Numerical Methods for Bifurcations of Dynamical Equilibria*. SIAM.
Allgower, E. L. & Georg, K. (1990). *Numerical Continuation Methods*. Springer.
"""
from __future__ import annotations

import numpy as np

from ._common import ContinuationError, broadcasts, takes_parameter_arrays

__all__ = [
    "FunctionSystem",
    "newton_square",
    "fold_borders",
    "fold_bordered",
    "fold_system",
    "hopf_system",
    "hopf_normalise",
    "bp_system",
    "critical_pair",
]

_EPS = np.finfo(float).eps
# Optimal central-difference steps: eps**(1/3) for first, eps**(1/4) for second derivatives.
_H1 = _EPS ** (1.0 / 3.0)
_H2 = _EPS ** (1.0 / 4.0)


class FunctionSystem:
    """Right-hand side ``f(x, *params)`` with batched evaluation and finite-difference derivatives.

    Parameters
    ----------
    f : callable
        ``f(x, *params) -> (n,)``; with ``vectorized=True`` also ``f(X, *params) -> (n, k)`` for
        ``X`` of shape ``(n, k)``.
    n : int
        State dimension.
    m : int
        Number of scalar parameters passed after ``x``.
    jac : callable, optional
        ``jac(x, *params) -> (n, n)``, the exact state Jacobian.
    dfdp : callable, optional
        Only for ``m == 1``: ``dfdp(x, p) -> (n,)``.
    vectorized : bool
        Whether ``f`` accepts a matrix of states; when False, the first batched evaluation
        checks whether it broadcasts anyway and then uses block calls (silent fallback).
    """

    def __init__(self, f, n, m=1, jac=None, dfdp=None, vectorized=False):
        self.f = f
        self.n = int(n)
        self.m = int(m)
        self.user_jac = jac
        self.user_dfdp = dfdp if m == 1 else None
        self.vectorized = bool(vectorized)
        self._probed = self.vectorized
        self._auto = False  # vectorized by detection, not by declaration
        self._jac_cols = None  # does the user jac take state columns? (probed on first use)
        # does a vectorized f take one parameter value per column (probed on first use)?
        self._param_cols = None
        self._fd_index = None  # index arrays of jac's difference columns (built on first use)
        self.nfev = 0

    # ------------------------------------------------------------------ evaluation
    def F(self, x, pr):
        """``f`` at one point; ``pr`` is the parameter vector of length ``m``."""
        self.nfev += 1
        y = np.asarray(self.f(np.asarray(x, dtype=float), *[float(v) for v in pr]), dtype=float)
        if y.shape != (self.n,):
            y = y.reshape(-1)
            if y.size != self.n:
                raise ContinuationError(
                    f"f returned {y.size} values, expected {self.n} (one per state)")
        return y

    def F_batch(self, X, PR):
        """``f`` at the columns of ``X`` (n, k) with parameters ``PR`` (m, k) or (m,).

        Columns are grouped by parameter vector, one call of a vectorized ``f`` per group;
        an ``f`` that also takes parameter arrays (one value per column, probed once by
        :meth:`_param_columns`) is called once for all columns.
        """
        X = np.asarray(X, dtype=float)
        k = X.shape[1]
        PR = np.asarray(PR, dtype=float)
        if PR.ndim == 2 and k > 1 and self._param_cols and self.vectorized:
            Y = self._call_param_columns(X, PR)
            if Y is not None:
                return Y
        if PR.ndim == 1:
            groups = [(np.arange(k), PR)]
        elif PR.shape[0] == 1 and k <= 64 and np.all(np.isfinite(PR)):
            # one parameter (the usual case) and a few columns (a difference Jacobian): the
            # groups np.unique would give (values ascending, columns in order), from a dict
            cols = {}
            for j, v in enumerate(PR[0].tolist()):
                cols.setdefault(v, []).append(j)
            groups = [(np.array(cols[v]), np.array([v])) for v in sorted(cols)]
        elif k <= 64 and np.all(np.isfinite(PR)):
            # several parameters (a two-parameter curve's difference Jacobian), a few columns: the
            # groups np.unique(axis=0) would give (lexicographic order), from a dict of tuples,
            # without unique's sorting of structured views
            cols = {}
            for j, v in enumerate(zip(*PR.tolist())):
                cols.setdefault(v, []).append(j)
            groups = [(np.array(cols[v]), np.array(v)) for v in sorted(cols)]
        elif PR.shape[0] == 1:
            # one parameter: a plain 1-D unique, far cheaper than axis=0
            uniq, inv = np.unique(PR[0], return_inverse=True)
            groups = [(np.flatnonzero(inv == g), uniq[g:g + 1]) for g in range(uniq.size)]
        else:
            uniq, inv = np.unique(PR.T, axis=0, return_inverse=True)
            inv = np.asarray(inv).reshape(-1)
            groups = [(np.flatnonzero(inv == g), uniq[g]) for g in range(uniq.shape[0])]
        out = np.empty((self.n, k))
        for idx, pv in groups:
            args = [float(v) for v in pv]
            if not self._probed and idx.size > 1:
                # does f broadcast over a block although not declared vectorized?
                self._probed = True
                self.vectorized = self._auto = broadcasts(self.f, X[:, idx], tuple(args), self.n)
            Y = None
            if self.vectorized:
                self.nfev += idx.size
                Y = np.asarray(self.f(X[:, idx], *args), dtype=float)
                if Y.size != self.n * idx.size and self._auto:
                    # an f that broadcast on the probe but not here: point-wise from now on
                    self.vectorized, Y = False, None
            if Y is not None:
                out[:, idx] = Y.reshape(self.n, idx.size)
            else:
                for j in idx:
                    out[:, j] = self.F(X[:, j], args)
        if self._param_cols is None and self.vectorized and len(groups) > 1:
            self._param_cols = self._param_columns(X, PR, out)
        return out

    def _call_param_columns(self, X, PR):
        """``f(X, *PR)`` with one parameter value per column: (n, k), or None (and the
        grouped calls from now on) if ``f`` does not give that shape or fails."""
        k = X.shape[1]
        self.nfev += k
        try:
            Y = np.asarray(self.f(X, *PR), dtype=float)
        except Exception:  # noqa: BLE001 - passed the probe, not this block: grouped calls
            Y = None
        if Y is None or Y.size != self.n * k:
            self._param_cols = False
            return None
        return Y.reshape(self.n, k)

    def _param_columns(self, X, PR, ref):
        """Whether ``f(X, *PR)`` with parameter arrays (one value per column) gives ``ref``,
        the values of the grouped calls, on a block with several parameter values.

        A difference Jacobian's columns fall into three groups (the state columns and the two
        parameter steps), i.e. three calls of ``f`` and their bookkeeping; an ``f`` written
        with array operations usually broadcasts a parameter array as well, and then one
        call does. Any exception, a wrong shape or different values mean "no" (the grouped
        calls, silently).
        """
        return takes_parameter_arrays(self.f, X, tuple(PR), ref)

    # ------------------------------------------------------------------ first derivatives
    def jac(self, x, pr):
        """Jacobian ``[f_x, f_p]`` of shape (n, n + m), exact where user derivatives are given."""
        x = np.asarray(x, dtype=float)
        pr = np.asarray(pr, dtype=float)
        n, m = self.n, self.m
        if self.user_jac is None and self.user_dfdp is None:
            return self._jac_all(x, pr)
        J = np.empty((n, n + m))
        need_x = self.user_jac is None
        need_p = self.user_dfdp is None
        cols = []
        if need_x:
            cols += list(range(n))
        else:
            J[:, :n] = np.asarray(self.user_jac(x, *pr), dtype=float).reshape(n, n)
        if need_p:
            cols += list(range(n, n + m))
        else:
            J[:, n] = np.asarray(self.user_dfdp(x, pr[0]), dtype=float).reshape(n)
        if cols:
            if self._fd_index is None:
                # the index arrays of the perturbed entries (fixed per system: which columns
                # are differenced), built once instead of at every Jacobian
                k = len(cols)
                c = np.array(cols)
                self._fd_index = (c, np.arange(k), k + np.arange(k), len(cols) == n + m)
            c, plus, minus, every = self._fd_index
            k = c.size
            u = np.concatenate([x, pr])
            h = _H1 * np.maximum(1.0, np.abs(u if every else u[c]))
            U = np.repeat(u[:, None], 2 * k, axis=1)
            U[c, plus] += h
            U[c, minus] -= h
            Y = self.F_batch(U[:n], U[n:])
            D = (Y[:, :k] - Y[:, k:]) / (2.0 * h)
            if every:
                return D
            J[:, c] = D
        return J

    def _jac_all(self, x, pr):
        """:meth:`jac` without user derivatives: all ``n + m`` columns by central differences.

        The same points and quotients as the general case (``u +- h_j e_j`` in columns ``j``
        and ``N + j``), with the perturbed entries reached through strided views of the flat
        block instead of fancy indexing: a Jacobian per Newton step and per point, where the
        bookkeeping cost as much as the user's ``f``.
        """
        u = np.concatenate([x, pr])
        N = u.size
        h = _H1 * np.maximum(1.0, np.abs(u))
        U = np.empty((N, 2 * N))
        U[:] = u[:, None]
        flat = U.reshape(-1)
        flat[:N * (2 * N + 1):2 * N + 1] += h       # U[j, j], j < N
        flat[N::2 * N + 1] -= h                      # U[j, N + j]
        Y = self.F_batch(U[:self.n], U[self.n:])
        return (Y[:, :N] - Y[:, N:]) / (2.0 * h)

    def jac_columns(self, X, pr):
        """User ``jac`` at the columns of ``X`` (n, k) with one parameter vector: (k, n, n).

        A ``jac`` that accepts an (n, k) state and returns (k, n, n) is called once (checked on
        the first use against point calls, silent fallback to point calls otherwise).
        """
        n, k = self.n, X.shape[1]
        args = [float(v) for v in pr]
        if self._jac_cols is None:
            self._jac_cols = False
            if k >= 2:
                try:
                    Jb = np.asarray(self.user_jac(X[:, :2], *args), dtype=float)
                    J0 = np.asarray(self.user_jac(X[:, 0], *args), dtype=float).reshape(n, n)
                    J1 = np.asarray(self.user_jac(X[:, 1], *args), dtype=float).reshape(n, n)
                    self._jac_cols = bool(Jb.shape == (2, n, n) and np.allclose(Jb[0], J0, rtol=1e-12, atol=0)
                                          and np.allclose(Jb[1], J1, rtol=1e-12, atol=0))
                except Exception:  # noqa: BLE001 - any failure means: not column-capable
                    self._jac_cols = False
        if self._jac_cols:
            return np.asarray(self.user_jac(X, *args), dtype=float).reshape(k, n, n)
        return np.stack([np.asarray(self.user_jac(X[:, j], *args), dtype=float).reshape(n, n) for j in range(k)])

    def jac_x(self, x, pr):
        """State Jacobian ``f_x`` (n, n): the user's ``jac`` when given (no parameter
        differences, which :meth:`jac` adds), else the first ``n`` columns of :meth:`jac`."""
        if self.user_jac is None:
            return self.jac(x, pr)[:, :self.n]
        x = np.asarray(x, dtype=float)
        pr = np.asarray(pr, dtype=float)
        return np.asarray(self.user_jac(x, *pr), dtype=float).reshape(self.n, self.n)

    # ------------------------------------------------------------------ second derivatives
    def dAv(self, x, pr, v):
        """Derivative of ``f_x(x, pr) v`` with respect to ``(x, pr)``, shape (n, n + m).

        Uses the four-point mixed central difference (error O(h^2)); with a user ``jac`` the
        central difference of ``jac(.) @ v``.
        """
        return self.dAv_many(x, pr, [v])[0]

    def dAv_many(self, x, pr, vs):
        """:meth:`dAv` for several vectors ``vs`` at one point -> list of (n, n + m).

        With a user ``jac`` the perturbed Jacobians are evaluated once for all vectors (the
        Hopf system needs the derivative along ``Re q`` and ``Im q``); each result is the same
        number, to the last bit, as a separate :meth:`dAv` of that vector.
        """
        x = np.asarray(x, dtype=float)
        n, m = self.n, self.m
        u = np.concatenate([x, np.asarray(pr, dtype=float)])
        N = n + m
        h = _H2 * np.maximum(1.0, np.abs(u))
        vs = [np.asarray(v, dtype=float) for v in vs]
        if self.user_jac is not None:
            outs = [np.empty((n, N)) for _ in vs]
            # the n state directions share the parameters: one block call of a jac that takes
            # columns (probed once), else 2n point calls
            hx = h[:n]
            Xs = np.concatenate([x[:, None] + np.diag(hx), x[:, None] - np.diag(hx)], axis=1)
            Js = self.jac_columns(Xs, u[n:])
            D = Js[:n] - Js[n:]
            for out, v in zip(outs, vs):
                out[:, :n] = (D @ v).T / (2.0 * hx)
            for k in range(n, N):
                up = u.copy(); up[k] += h[k]
                um = u.copy(); um[k] -= h[k]
                Jp = np.asarray(self.user_jac(up[:n], *up[n:]))
                Jm = np.asarray(self.user_jac(um[:n], *um[n:]))
                for out, v in zip(outs, vs):
                    out[:, k] = (Jp @ v - Jm @ v) / (2 * h[k])
            return outs
        return [self._dAv_differences(u, h, v) for v in vs]

    def _dAv_differences(self, u, h, v):
        """:meth:`dAv` without a user ``jac``: the mixed central difference of ``f``."""
        n, m = self.n, self.m
        N = n + m
        x = u[:n]
        nv = np.linalg.norm(v)
        if nv == 0.0:
            return np.zeros((n, N))
        eps = _H2 * max(1.0, np.linalg.norm(x)) / nv
        V = np.concatenate([v, np.zeros(m)]) * eps
        E = np.diag(h)
        base = u[:, None]
        U = np.concatenate([base + E + V[:, None], base + E - V[:, None],
                            base - E + V[:, None], base - E - V[:, None]], axis=1)
        Y = self.F_batch(U[:n], U[n:])
        Y = Y.reshape(n, 4, N)
        return (Y[:, 0] - Y[:, 1] - Y[:, 2] + Y[:, 3]) / (4.0 * h[None, :] * eps)

    def hess_proj(self, x, pr, phi):
        """Hessian of the scalar ``phi . f`` with respect to ``(x, pr)``, shape (n+m, n+m)."""
        x = np.asarray(x, dtype=float)
        u = np.concatenate([x, np.asarray(pr, dtype=float)])
        N = u.size
        n = self.n
        h = _H2 * np.maximum(1.0, np.abs(u))
        pts = [u]
        idx = {}
        for j in range(N):
            for k in range(j, N):
                for sj in (1, -1):
                    for sk in (1, -1):
                        w = u.copy()
                        w[j] += sj * h[j]
                        w[k] += sk * h[k]
                        idx[(j, k, sj, sk)] = len(pts)
                        pts.append(w)
        U = np.array(pts).T
        s = phi @ self.F_batch(U[:n], U[n:])
        H = np.empty((N, N))
        for j in range(N):
            for k in range(j, N):
                val = (s[idx[(j, k, 1, 1)]] - s[idx[(j, k, 1, -1)]]
                       - s[idx[(j, k, -1, 1)]] + s[idx[(j, k, -1, -1)]]) / (4 * h[j] * h[k])
                H[j, k] = H[k, j] = val
        return H


# ---------------------------------------------------------------------- Newton
def newton_square(resjac, z0, tol=1e-10, maxit=15, max_step=None):
    """Newton's method for a square system.

    Parameters
    ----------
    resjac : callable
        ``z -> (G, J)``.
    z0 : ndarray
    tol : float
        Convergence when ``max|dz| <= tol * (1 + max|z|)``.
    maxit : int
    max_step : float, optional
        Reject (fail) if a single update exceeds this max-norm (guards against wandering off).

    Returns
    -------
    z : ndarray
    ok : bool
    residual : float
        Max-norm of ``G`` at the returned ``z``.
    """
    z = np.array(z0, dtype=float)
    g0 = None
    for _ in range(maxit):
        G, J = resjac(z)
        if not np.all(np.isfinite(G)) or not np.all(np.isfinite(J)):
            return z, False, np.inf
        if g0 is None:
            g0 = float(np.max(np.abs(G)))
        try:
            dz = np.linalg.solve(J, -G)
        except np.linalg.LinAlgError:
            dz = np.linalg.lstsq(J, -G, rcond=None)[0]
        if max_step is not None and np.max(np.abs(dz)) > max_step:
            return z, False, float(np.max(np.abs(G)))
        z = z + dz
        if np.max(np.abs(dz)) <= tol * (1.0 + np.max(np.abs(z))):
            G, _ = resjac(z)
            r = float(np.max(np.abs(G)))
            # A vanishing update with a large residual means a singular Jacobian, not a root.
            return z, bool(np.isfinite(r) and r <= 1e-6 * (1.0 + g0)), r
    G, _ = resjac(z)
    return z, False, float(np.max(np.abs(G)))


# ---------------------------------------------------------------------- fold (LP)
def fold_borders(A):
    """Border vectors ``(b, c)``: left and right singular vectors of the smallest singular value."""
    U, _, Vt = np.linalg.svd(A)
    return U[:, -1].copy(), Vt[-1].copy()


def fold_bordered(A, b, c):
    """Solve the bordered systems of the minimally augmented fold formulation.

    ``[[A, b], [c^T, 0]] [v; g] = [0; 1]`` and ``[[A^T, c], [b^T, 0]] [w; g] = [0; 1]``; ``g``
    vanishes exactly where ``A`` is singular (Govaerts 2000, Prop. 3.2.1).

    Returns
    -------
    v, w : ndarray (n,)
        Approximate right and left null vectors.
    g : float
    """
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = b
    M[n, :n] = c
    rhs = np.zeros(n + 1)
    rhs[n] = 1.0
    y = np.linalg.solve(M, rhs)
    z = np.linalg.solve(M.T, rhs)
    return y[:n], z[:n], y[n]


def fold_system(sys, x, pr, b, c):
    """Residual ``[f; g]`` (n+1,) and Jacobian (n+1, n+m) of the minimally augmented fold system.

    ``g_z = -w^T (d/dz)(A v)`` (Govaerts 2000, eq. 3.2.6).
    """
    n = sys.n
    f = sys.F(x, pr)
    J = sys.jac(x, pr)
    v, w, g = fold_bordered(J[:, :n], b, c)
    dg = -w @ sys.dAv(x, pr, v)
    return np.concatenate([f, [g]]), np.vstack([J, dg]), v, w


# ---------------------------------------------------------------------- Hopf (HB)
def critical_pair(lam, imag_tol):
    """Index of the eigenvalue with ``Im > imag_tol`` closest to the imaginary axis, or None."""
    cand = np.flatnonzero(lam.imag > imag_tol)
    if cand.size == 0:
        return None
    return int(cand[np.argmin(np.abs(lam.real[cand]))])


def hopf_normalise(q):
    """Scale ``q`` to unit norm with ``Re q . Im q = 0`` and ``|Re q| >= |Im q|``."""
    q = np.asarray(q, dtype=complex)
    q = q / np.linalg.norm(q)
    # The phase maximising |Re(e^{i t} q)| makes real and imaginary parts orthogonal.
    a, b = q.real, q.imag
    t = 0.5 * np.arctan2(-2 * a @ b, a @ a - b @ b)
    q = q * np.exp(1j * t)
    if np.linalg.norm(q.real) < np.linalg.norm(q.imag):
        q = q * 1j
    return q


def hopf_system(sys, x, pr, omega, qr, qi, c):
    """Residual (3n+2,) and Jacobian (3n+2, 3n+m+1) of the extended Hopf system.

    Unknowns ``(x, pr, omega, Re q, Im q)``; equations ``f = 0``, ``A qr + omega qi = 0``,
    ``A qi - omega qr = 0`` (i.e. ``A q = i omega q``), ``c.qr = 1``, ``c.qi = 0``
    (Kuznetsov 2004, sec. 10.2.2).
    """
    n, m = sys.n, sys.m
    f = sys.F(x, pr)
    J = sys.jac(x, pr)
    A = J[:, :n]
    r1 = A @ qr + omega * qi
    r2 = A @ qi - omega * qr
    G = np.concatenate([f, r1, r2, [c @ qr - 1.0, c @ qi]])
    N = n + m
    JG = np.zeros((3 * n + 2, 3 * n + m + 1))
    I = np.eye(n)
    JG[:n, :N] = J
    dqr, dqi = sys.dAv_many(x, pr, (qr, qi))
    JG[n:2 * n, :N] = dqr
    JG[n:2 * n, N] = qi
    JG[n:2 * n, N + 1:N + 1 + n] = A
    JG[n:2 * n, N + 1 + n:] = omega * I
    JG[2 * n:3 * n, :N] = dqi
    JG[2 * n:3 * n, N] = -qr
    JG[2 * n:3 * n, N + 1:N + 1 + n] = -omega * I
    JG[2 * n:3 * n, N + 1 + n:] = A
    JG[3 * n, N + 1:N + 1 + n] = c
    JG[3 * n + 1, N + 1 + n:] = c
    return G, JG


# ---------------------------------------------------------------------- branch point (BP)
def bp_system(sys, x, p, phi, mu):
    """Moore's regularised branch-point system for one parameter, square of size 2n+2.

    Unknowns ``(x, p, phi, mu)``; equations ``f + mu phi = 0``, ``[f_x f_p]^T phi = 0``,
    ``phi.phi = 1``. At a simple branch point ``mu = 0`` and the Jacobian is regular
    (Allgower & Georg 1990, sec. 8.3).
    """
    n = sys.n
    pr = np.array([p])
    f = sys.F(x, pr)
    J = sys.jac(x, pr)
    G = np.concatenate([f + mu * phi, J.T @ phi, [phi @ phi - 1.0]])
    JG = np.zeros((2 * n + 2, 2 * n + 2))
    JG[:n, :n + 1] = J
    JG[:n, n + 1:2 * n + 1] = mu * np.eye(n)
    JG[:n, 2 * n + 1] = phi
    JG[n:2 * n + 1, :n + 1] = sys.hess_proj(x, pr, phi)
    JG[n:2 * n + 1, n + 1:2 * n + 1] = J.T
    JG[2 * n + 1, n + 1:2 * n + 1] = 2 * phi
    return G, JG
