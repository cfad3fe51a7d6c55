"""Orthogonal collocation for periodic orbits of ``dx/dt = f(x, p)``.

Time is rescaled to ``tau = t / T`` in ``[0, 1]``, so that ``x'(tau) = T f(x, p)``.
The interval is split into ``ntst`` mesh intervals; on each one the solution is a
Lagrange polynomial of degree ``ncol`` through ``ncol + 1`` equally spaced nodes, and
the ODE is imposed at the ``ncol`` Gauss--Legendre points (AUTO-07p's scheme, Doedel's
manual ch. 2; Ascher, Mattheij & Russell, *Numerical Solution of BVPs for ODEs*, 1995,
ch. 5). Continuity is built in because neighbouring intervals share their end node,
so the unknown is the node array ``Xn`` of shape ``(ntst*ncol + 1, n)``; periodicity
``x(0) = x(1)`` is a separate equation (kept separate so that the Jacobian keeps the
block-bidiagonal structure used for the Floquet multipliers).

Everything here is vectorised over the mesh: there is no Python loop over intervals.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from . import _kernels as krn
from ._common import ContinuationError, broadcasts, takes_parameter_arrays

__all__ = [
    "Basis",
    "ODEFunction",
    "uniform_mesh",
    "evaluate",
    "collocation_values",
    "node_weights",
    "phase_row",
    "block_indices",
    "assemble",
    "adapt_mesh",
    "remesh",
    "node_times",
    "interval_error_monitor",
    "error_estimate",
    "basis",
]


class Basis:
    """Lagrange basis of degree ``ncol`` on ``[0, 1]`` with Gauss--Legendre collocation points.

    Attributes
    ----------
    s : ndarray (ncol+1,)
        Equally spaced nodes ``i / ncol``.
    z, w : ndarray (ncol,)
        Gauss--Legendre points and weights on ``[0, 1]``.
    Lz, Dz : ndarray (ncol, ncol+1)
        ``L_i(z_k)`` and ``L_i'(z_k)``.
    wnode : ndarray (ncol+1,)
        ``int_0^1 L_i`` (closed Newton--Cotes weights, all positive for ncol <= 7).
    dm : ndarray (ncol+1,)
        ``d^m L_i / ds^m`` (a constant, ``m = ncol``), used by the mesh adaptation.
    """

    def __init__(self, ncol: int):
        if not (isinstance(ncol, (int, np.integer)) and 2 <= ncol <= 7):
            raise ContinuationError(f"ncol must be an integer in 2..7, got {ncol!r}")
        m = int(ncol)
        self.m = m
        self.s = np.linspace(0.0, 1.0, m + 1)
        x, w = np.polynomial.legendre.leggauss(m)
        self.z = 0.5 * (x + 1.0)
        self.w = 0.5 * w
        self.polys = []
        for i in range(m + 1):
            others = np.delete(self.s, i)
            c = np.poly(others) / np.prod(self.s[i] - others)
            self.polys.append(c)
        self.Lz = np.array([np.polyval(c, self.z) for c in self.polys]).T
        self.Dz = np.array([np.polyval(np.polyder(c), self.z) for c in self.polys]).T
        self.wnode = np.array([np.polyval(np.polyint(c), 1.0) for c in self.polys])
        self.dm = np.array([math.factorial(m) * c[0] for c in self.polys])
        # coefficients (highest power first) of all basis polynomials and their derivatives,
        # one column per basis function: Horner's scheme on all of them at once
        self._coef = np.array(self.polys).T
        self._dcoef = np.array([np.polyder(c) for c in self.polys]).T

    @staticmethod
    def _horner(coef, s):
        s = np.asarray(s, dtype=float)[..., None]
        out = np.broadcast_to(coef[0], s.shape[:-1] + coef.shape[1:]).copy()
        for c in coef[1:]:
            out *= s
            out += c
        return out

    def lagrange(self, s):
        """Basis values ``L_i(s)`` at local coordinates ``s`` (any shape) -> (..., ncol+1)."""
        return self._horner(self._coef, s)

    def lagrange_derivative(self, s):
        """``L_i'(s)`` -> (..., ncol+1)."""
        return self._horner(self._dcoef, s)


@lru_cache(maxsize=16)
def basis(ncol: int) -> Basis:
    """Cached :class:`Basis` for ``ncol``."""
    return Basis(ncol)


class ODEFunction:
    """Uniform vectorised access to the user's vector field.

    Internally states are stored column-wise, ``X`` of shape ``(n, k)``.

    Parameters
    ----------
    f : callable
        ``f(x, p)``; with ``vectorized=True`` it must accept ``X (n, k)`` and return ``(n, k)``.
    n : int
        State dimension.
    vectorized : bool
        ``f`` accepts a block of states. When False, the first block evaluation checks
        whether ``f`` broadcasts anyway (:func:`broadcasts`) and then uses block calls.
    jac : callable, optional
        ``jac(x, p) -> (n, n)``, or with ``vectorized=True`` ``jac(X, p) -> (k, n, n)`` (a
        user Jacobian is only called on blocks when ``vectorized=True`` is declared).
        Without it, central finite differences are used (central rather than forward
        because the Floquet multipliers are computed from this Jacobian, and forward
        differences would limit the trivial multiplier to ~1e-7).
    """

    def __init__(self, f, n, vectorized=False, jac=None):
        if not callable(f):
            raise ContinuationError("f must be callable f(x, p)")
        if jac is not None and not callable(jac):
            raise ContinuationError("jac must be callable jac(x, p) or None")
        self.f = f
        self.n = int(n)
        self.vectorized = bool(vectorized)
        self.jac_vectorized = bool(vectorized)
        self._probed = self.vectorized
        self._auto = False  # vectorized by detection, not by declaration
        self.jac_user = jac
        self.nfev = 0
        # does a vectorized f take one parameter value per column (probed on first use)?
        self._param_cols = None

    def __call__(self, X, p):
        """Evaluate ``f`` at the columns of ``X (n, k)`` -> ``(n, k)``."""
        X = np.asarray(X, dtype=float)
        k = X.shape[1]
        self.nfev += k
        if not self._probed and k > 1:
            self._probed = True
            self.vectorized = self._auto = broadcasts(self.f, X, (p,), self.n)
        if self.vectorized:
            F = np.asarray(self.f(X, p), dtype=float)
            if F.shape != X.shape and self._auto:
                self.vectorized = False  # broadcast on the probe but not here: point-wise
                return self(X, p)
            if F.shape != X.shape:
                raise ContinuationError(
                    f"vectorized f returned shape {F.shape}, expected {X.shape}")
            return F
        # not vectorised: the only loop is over function calls
        F = np.empty_like(X)
        for j in range(k):
            F[:, j] = np.asarray(self.f(X[:, j], p), dtype=float).reshape(-1)
        return F

    def blocks(self, parts):
        """``f`` on several blocks of columns, each with its own scalar parameter.

        Parameters
        ----------
        parts : list of (X (n, k_i), p_i)

        Returns
        -------
        list of ndarray (n, k_i)
            The values :meth:`__call__` gives block by block (the same columns), from as few
            calls of ``f`` as it allows: each call costs the user's ``f`` its Python overhead,
            several per Newton iteration (values, difference Jacobian, parameter steps).
            Blocks of one parameter value are evaluated together; an ``f`` that also takes a
            parameter array (one value per column, probed once) gets all blocks in one call.
        """
        if not (self._probed and self.vectorized):
            return [self(X, p) for X, p in parts]
        ps = [float(p) for _, p in parts]
        if self._param_cols and len(set(ps)) > 1:
            X = np.concatenate([X for X, _ in parts], axis=1)
            P = np.empty(X.shape[1])
            cuts, a = [], 0
            for (Xi, _), v in zip(parts, ps):
                b = a + Xi.shape[1]
                P[a:b] = v
                cuts.append((a, b))
                a = b
            self.nfev += X.shape[1]
            try:
                F = np.asarray(self.f(X, P), dtype=float)
            except Exception:  # noqa: BLE001 - passed the probe, not this block: grouped
                F = None
            if F is not None and F.shape == X.shape:
                return [F[:, a:b] for a, b in cuts]
            self._param_cols = False
        out = [None] * len(parts)
        for v in sorted(set(ps)):
            idx = [i for i, q in enumerate(ps) if q == v]
            if len(idx) == 1:
                out[idx[0]] = self(parts[idx[0]][0], v)
                continue
            F = self(np.concatenate([parts[i][0] for i in idx], axis=1), v)
            a = 0
            for i in idx:
                b = a + parts[i][0].shape[1]
                out[i] = F[:, a:b]
                a = b
        if self._param_cols is None and len(set(ps)) > 1:
            self._param_cols = self._param_columns(parts, ps, out)
        return out

    def _param_columns(self, parts, ps, ref):
        """Whether ``f(X, P)`` with a parameter array ``P`` (one value per column) gives the
        block-wise values ``ref`` on blocks of different parameter values (see
        :meth:`blocks`). Any exception, a wrong shape or different values mean "no"."""
        X = np.concatenate([X for X, _ in parts], axis=1)
        P = np.repeat(np.array(ps), [Xi.shape[1] for Xi, _ in parts])
        return takes_parameter_arrays(self.f, X, (P,), np.concatenate(ref, axis=1),
                                      exact_shape=True)

    def jacobian(self, X, p, F=None):
        """``f_x`` at the columns of ``X (n, k)`` -> ``(k, n, n)``."""
        X = np.asarray(X, dtype=float)
        n, k = X.shape
        if self.jac_user is not None:
            if self.jac_vectorized:
                J = np.asarray(self.jac_user(X, p), dtype=float)
            else:
                J = np.array([np.asarray(self.jac_user(X[:, j], p), dtype=float)
                              for j in range(k)])
            if J.shape != (k, n, n):
                raise ContinuationError(f"jac returned shape {J.shape}, expected {(k, n, n)}")
            return J
        # central differences, all n perturbations of all k points in one call
        kn = krn.get()
        if kn is not None:          # the same points and quotients, in compiled loops
            Xpm, h = kn.fd_points(np.ascontiguousarray(X), 6e-6)
            return kn.fd_jacobian(np.ascontiguousarray(self(Xpm, p), dtype=float), h)
        h = 6e-6 * np.maximum(1.0, np.abs(X))                # (n, k), ~eps^(1/3)
        E = np.eye(n)[:, :, None] * h[None, :, :]            # (n_comp, n_dir, k)
        Xp = (X[:, None, :] + E).reshape(n, n * k)
        Xm = (X[:, None, :] - E).reshape(n, n * k)
        Fp = self(np.concatenate([Xp, Xm], axis=1), p)
        dF = (Fp[:, : n * k] - Fp[:, n * k:]).reshape(n, n, k)  # (comp, dir, k)
        J = dF / (2.0 * h[None, :, :])
        return np.transpose(J, (2, 0, 1))

    def dfdp(self, X, p, F=None):
        """``f_p`` at the columns of ``X`` by a central difference -> ``(n, k)``."""
        hp = 6e-6 * max(1.0, abs(p))
        Fpl = self(X, p + hp)
        Fmi = self(X, p - hp)
        return (Fpl - Fmi) / (2.0 * hp)


def uniform_mesh(ntst: int) -> np.ndarray:
    """Uniform mesh ``0 = tau_0 < ... < tau_ntst = 1``."""
    return np.linspace(0.0, 1.0, int(ntst) + 1)


@lru_cache(maxsize=64)
def _interval_nodes(N, m):
    """Global node index of local node i of interval j -> (N, m+1) (cached, read-only)."""
    idx = np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]
    idx.flags.writeable = False
    return idx


@lru_cache(maxsize=32)
def _d_identity(m, n):
    """``D[k, i] delta_cd`` as an (m, n, m+1, n) array: the mesh-independent part of the
    collocation blocks (cached, read-only)."""
    B = basis(m)
    out = B.Dz[:, None, :, None] * np.eye(n)[None, :, None, :]
    out.flags.writeable = False
    return out


def evaluate(mesh, Xn, tau, ncol, derivative=False):
    """Evaluate the piecewise polynomial (or its tau-derivative) at times ``tau`` in [0, 1].

    Parameters
    ----------
    mesh : ndarray (N+1,)
    Xn : ndarray (N*ncol+1, n)
    tau : array_like (q,)
    ncol : int
    derivative : bool

    Returns
    -------
    ndarray (q, n)
    """
    B = basis(ncol)
    m = B.m
    tau = np.asarray(tau, dtype=float)
    N = mesh.size - 1
    j = np.clip(np.searchsorted(mesh, tau, side="right") - 1, 0, N - 1)
    h = mesh[j + 1] - mesh[j]
    s = (tau - mesh[j]) / h
    L = B.lagrange_derivative(s) / h[:, None] if derivative else B.lagrange(s)
    idx = j[:, None] * m + np.arange(m + 1)[None, :]
    return np.einsum("qi,qic->qc", L, Xn[idx])


def collocation_values(mesh, Xn, ncol):
    """Values and tau-derivatives at all collocation points -> two arrays (N, m, n)."""
    B = basis(ncol)
    N = mesh.size - 1
    h = np.diff(mesh)
    Xj = Xn[_interval_nodes(N, B.m)]
    Xc = np.einsum("ki,jic->jkc", B.Lz, Xj)
    dXc = np.einsum("ki,jic->jkc", B.Dz, Xj) / h[:, None, None]
    return Xc, dXc


def node_weights(mesh, ncol):
    """Quadrature weights on the nodes so that ``sum_g W_g u(tau_g) = int_0^1 u`` -> (N*m+1,)."""
    B = basis(ncol)
    N = mesh.size - 1
    h = np.diff(mesh)
    return _scatter_intervals(h[:, None] * B.wnode[None, :], N, B.m)


def phase_row(mesh, Xref, ncol):
    """Coefficients ``c`` (N*m+1, n) with ``sum c*x = int_0^1 <x, x_ref'> dtau`` (Gauss quadrature).

    This is AUTO's integral phase condition (Doedel's AUTO-07p manual, sec. 2.2.2):
    ``int <x - x_ref, x_ref'> = 0`` selects the phase that minimises the L2 distance
    to the reference orbit.
    """
    B = basis(ncol)
    N = mesh.size - 1
    m = B.m
    Xj = Xref[_interval_nodes(N, m)]
    dX = np.einsum("ki,jic->jkc", B.Dz, Xj)          # h_j cancels against the quadrature h_j
    coef = np.einsum("k,ki,jkc->jic", B.w, B.Lz, dX)  # (N, m+1, n)
    return _scatter_intervals(coef, N, m)


def _scatter_intervals(v, N, m):
    """Sum per-interval node values ``v (N, m+1, ...)`` onto the global nodes (neighbouring
    intervals share their end node): ``np.add.at`` on the interval nodes, without its cost.
    Each shared node gets its two terms in one addition, the same sum in either order."""
    out = np.zeros((N * m + 1,) + v.shape[2:])
    out[:N * m].reshape((N, m) + v.shape[2:])[...] = v[:, :m]
    out[m::m] += v[:, m]
    return out


@lru_cache(maxsize=32)
def block_indices(N, m, n):
    """Row/column index arrays of the collocation blocks, shape (N, m, n, m+1, n) each.

    Row ``(j*m + k)*n + c`` is the c-th component of the equation at collocation point k
    of interval j; column ``(j*m + i)*n + d`` is component d of node i of interval j.
    """
    j = np.arange(N)[:, None, None, None, None]
    k = np.arange(m)[None, :, None, None, None]
    c = np.arange(n)[None, None, :, None, None]
    i = np.arange(m + 1)[None, None, None, :, None]
    d = np.arange(n)[None, None, None, None, :]
    rows = np.broadcast_to((j * m + k) * n + c, (N, m, n, m + 1, n)).ravel()
    cols = np.broadcast_to((j * m + i) * n + d, (N, m, n, m + 1, n)).ravel()
    return rows, cols


def assemble(fun, mesh, Xn, T, p, ncol, need_jac=True):
    """Collocation residuals and Jacobian blocks.

    Rows are scaled by the interval length ``h_j`` (AUTO does the same) so that the
    entries are O(1) whatever the mesh.

    Returns
    -------
    r : ndarray (N*m*n,)
        ``sum_i D_ki x_ji - h_j T f(x(z_jk), p)``.
    blocks : ndarray (N, m, n, m+1, n) or None
        ``d r / d x_nodes``.
    dT : ndarray (N*m*n,) or None
        ``d r / d T``.
    dp : ndarray (N*m*n,) or None
        ``d r / d p``.
    Fc : ndarray (N, m, n)
        ``f`` at the collocation points.
    """
    B = basis(ncol)
    m = B.m
    N = mesh.size - 1
    n = Xn.shape[1]
    h = mesh[1:] - mesh[:-1]      # np.diff's numbers, without its dispatch (every iteration)
    k = krn.get()
    if k is not None:
        return _assemble_compiled(k, fun, B, h, np.ascontiguousarray(Xn, dtype=float), T, p,
                                  need_jac)
    Xj = Xn[_interval_nodes(N, m)]
    Xc = B.Lz @ Xj                    # (N, m, n): batched products, cheaper than einsum here
    dXc = B.Dz @ Xj
    Xcol = Xc.reshape(N * m, n).T
    F = fun(Xcol, p)
    if not np.all(np.isfinite(F)):
        raise FloatingPointError("f returned non-finite values on the orbit")
    Fc = F.T.reshape(N, m, n)
    hT = (h * T)[:, None, None]
    r = (dXc - hT * Fc).ravel()
    if not need_jac:
        return r, None, None, None, Fc
    A = fun.jacobian(Xcol, p, F).reshape(N, m, n, n)        # f_x at (j, k)
    # blocks[j,k,c,i,d] = D[k,i] delta_cd - h_j T L[k,i] A_jk[c,d]
    hTL = hT * B.Lz[None]                                     # (N, m, m+1)
    blocks = _d_identity(m, n)[None] - hTL[:, :, None, :, None] * A[:, :, :, None, :]
    dT = (-h[:, None, None] * Fc).ravel()
    Fp = fun.dfdp(Xcol, p).T.reshape(N, m, n)
    dp = (-hT * Fp).ravel()
    return r, blocks, dT, dp, Fc


def _assemble_compiled(k, fun, B, h, Xn, T, p, need_jac):
    """:func:`assemble` with the per-point products in compiled loops (:mod:`._kernels`); the
    user's ``f`` (and Jacobian) are called exactly as on the numpy path."""
    m = B.m
    N, n = h.size, Xn.shape[1]
    Xcol = k.colloc_points(Xn, B.Lz, m)
    T = float(T)
    if not need_jac:
        F = fun(Xcol, p)
        if not np.isfinite(F).all():
            raise FloatingPointError("f returned non-finite values on the orbit")
        F = np.ascontiguousarray(F)
        r, _, _, _ = k.colloc_blocks(Xn, F, np.empty((0, n, n)), F, h, T, B.Lz, B.Dz, m,
                                       False)
        return r, None, None, None, F.T.reshape(N, m, n)
    # the values, the difference Jacobian's points (unless the user gives f_x) and the two
    # parameter steps of ODEFunction.dfdp in as few calls of f as it allows (ODEFunction.blocks):
    # the same columns as ODEFunction.jacobian and .dfdp evaluate, hence the same numbers
    hp = 6e-6 * max(1.0, abs(p))
    fd = fun.jac_user is None
    if fd:
        Xpm, hx = k.fd_points(Xcol, 6e-6)
        F, Fpm, Fpl, Fmi = fun.blocks([(Xcol, p), (Xpm, p), (Xcol, p + hp), (Xcol, p - hp)])
    else:
        F, Fpl, Fmi = fun.blocks([(Xcol, p), (Xcol, p + hp), (Xcol, p - hp)])
    if not np.isfinite(F).all():
        raise FloatingPointError("f returned non-finite values on the orbit")
    F = np.ascontiguousarray(F)
    if fd:
        A = k.fd_jacobian(np.ascontiguousarray(Fpm, dtype=float), hx)
    else:
        A = np.ascontiguousarray(fun.jacobian(Xcol, p, F), dtype=float)
    Fp = np.ascontiguousarray((Fpl - Fmi) / (2.0 * hp), dtype=float)
    r, blocks, dT, dp = k.colloc_blocks(Xn, F, A, Fp, h, T, B.Lz, B.Dz, m, True)
    return r, blocks, dT, dp, F.T.reshape(N, m, n)


def _next(a):
    """``np.roll(a, -1, axis=0)`` (the next interval's values, periodically) by slicing: the
    same array without np.roll's generality, which costs more than the copy here."""
    return np.concatenate((a[1:], a[:1]))


def interval_error_monitor(mesh, Xn, ncol):
    """Per-interval equidistribution density ``|x^(m+1)|^(1/(m+1))`` (AUTO-style).

    The m-th derivative of the local polynomial is constant on each interval; its
    jumps between neighbouring intervals approximate ``x^(m+1)`` (Russell & Christiansen
    1978; Doedel's AUTO-07p manual, "adaptive mesh selection").
    """
    B = basis(ncol)
    m = B.m
    N = mesh.size - 1
    h = np.diff(mesh)
    Xj = Xn[_interval_nodes(N, m)]
    d = np.einsum("i,jic->jc", B.dm, Xj) / h[:, None] ** m       # (N, n)
    dn = _next(d)
    hn = _next(h)
    e = np.linalg.norm(dn - d, axis=1) / (0.5 * (h + hn))          # at right end of j (periodic)
    e_int = 0.5 * (e + np.concatenate((e[-1:], e[:-1])))
    return e_int ** (1.0 / (m + 1))


def error_estimate(mesh, Xn, ncol):
    """Estimated max local discretisation error relative to ``max(1, max|x|)``.

    ``h^m |[x^(m)]| / m!`` at each mesh point, where ``[x^(m)]`` is the jump of the
    (piecewise constant) m-th derivative, ``h^m |[x^(m)]| ~ h^(m+1) |x^(m+1)|``, and h is
    the geometric mean of the two adjacent intervals (robust where the mesh grades
    quickly). It bounds the profile error between the nodes, which is O(h^(m+1)); the
    period, the node values and the multipliers are superconvergent and usually far more
    accurate. Conservative by a factor of about 10 on the test problems.
    """
    B = basis(ncol)
    m = B.m
    N = mesh.size - 1
    h = np.diff(mesh)
    Xj = Xn[_interval_nodes(N, m)]
    d = np.einsum("i,jic->jc", B.dm, Xj) / h[:, None] ** m
    jump = np.linalg.norm(_next(d) - d, axis=1)
    hg = np.sqrt(h * _next(h))
    est = hg ** m * jump / math.factorial(m)
    return float(np.max(est) / max(1.0, np.max(np.abs(Xn))))


def adapt_mesh(mesh, Xn, ncol, ntst=None):
    """New mesh equidistributing ``int |x^(m+1)|^(1/(m+1)) dtau``.

    Parameters
    ----------
    mesh, Xn : current mesh and nodes.
    ncol : int
    ntst : int, optional
        Number of intervals of the new mesh (default: unchanged).

    Returns
    -------
    new_mesh : ndarray (ntst+1,)
    """
    N = mesh.size - 1
    ntst = N if ntst is None else int(ntst)
    theta = interval_error_monitor(mesh, Xn, ncol)
    # a floor keeps intervals from growing without bound where the solution is flat
    theta = theta + 0.05 * max(np.mean(theta), 1e-300)
    if not np.all(np.isfinite(theta)) or theta.sum() <= 0:
        return uniform_mesh(ntst)
    cum = np.concatenate([[0.0], np.cumsum(theta * np.diff(mesh))])
    cum /= cum[-1]
    new = np.interp(np.linspace(0.0, 1.0, ntst + 1), cum, mesh)
    new[0], new[-1] = 0.0, 1.0
    return new


def remesh(mesh, Xn, ncol, new_mesh):
    """Interpolate a node array onto ``new_mesh`` (same ncol) -> (len(new_mesh)-1)*ncol+1 nodes."""
    B = basis(ncol)
    h = np.diff(new_mesh)
    tau = (new_mesh[:-1, None] + h[:, None] * B.s[None, :-1]).ravel()
    tau = np.concatenate([tau, [1.0]])
    return evaluate(mesh, Xn, tau, ncol)


def node_times(mesh, ncol):
    """Times in [0, 1] of all nodes -> (N*m+1,)."""
    B = basis(ncol)
    h = np.diff(mesh)
    tau = (mesh[:-1, None] + h[:, None] * B.s[None, :-1]).ravel()
    return np.concatenate([tau, [1.0]])
