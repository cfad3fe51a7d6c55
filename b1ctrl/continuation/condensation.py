"""Condensation of parameters: the bordered collocation system solved on the mesh points.

The Newton matrix of a periodic orbit (:mod:`.periodic`) has one row block per mesh
interval ``j`` (its ``m n`` collocation equations), touching only the ``m + 1`` nodes of
that interval and the two scalars ``T`` and ``p``, plus the periodicity rows, the phase
row and the pseudo-arclength row. The ``m - 1`` interior nodes of an interval appear in
no other interval's equations, so they can be eliminated interval by interval before
anything global is factored (AUTO-07p's *condensation of parameters*, Doedel's manual
sec. 2.3; Doedel, Keller & Kernevez 1991, sec. 5):

* per interval, one dense LU of the square block ``A_j`` of the interior and right-node
  columns, batched over all intervals (:func:`numpy.linalg.solve` on an ``(N, mn, mn)``
  stack), gives ``[x_interior; x_right] = -W_j [x_left; T; p] + y_j``;
* the right-node rows ``x_{j+1} + W_j^R [x_j; T; p] = y_j^R`` together with the
  periodicity, phase and arclength rows (with the interior nodes substituted) form the
  *reduced* system in the ``N + 1`` mesh-point values and ``(T, p)``: ``(N+1) n + 2``
  unknowns instead of ``(N m + 1) n + 2``, factored with partial pivoting (dense LU while
  it is small, sparse LU beyond);
* the interior nodes follow by back-substitution.

The blocks ``A_j = D - h_j T L (f_x)`` are a perturbation of the (non-singular) derivative
matrix of the Lagrange basis and are well conditioned on any mesh that resolves the orbit;
the reduced system keeps the global pivoting, so no product of transfer matrices is ever
formed (the reduced matrix is that of multiple shooting with one shooting interval per mesh
interval). The right-node part ``P_j = -W_j^R[:, :n]`` is the interval transfer matrix the
Floquet multipliers are computed from (:mod:`.floquet`), obtained here for free.

The sign of the determinant of the full bordered matrix (the branch-point test of
:mod:`.periodic`) is recovered exactly: ``det M = sigma prod_j det A_j det R`` with
``sigma = +-1`` the sign of the fixed row and column permutation that separates interior and
mesh-point unknowns.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from . import _kernels as krn

__all__ = ["CondensedFactor", "condense", "permutation_parity", "DENSE_MAX", "GROWTH_MAX"]

#: Largest reduced system factored densely. Measured on the AUTO demos (n = 2, 3;
#: ntst 20-90): up to a few hundred unknowns one LAPACK ``getrf`` beats SuperLU's
#: set-up; beyond, the O(K^3) dense cost overtakes the sparse factorisation of the
#: block-bidiagonal reduced matrix.
DENSE_MAX = 200

#: Largest entry of the local elimination multipliers ``W_j = A_j^{-1} [A_left, dT, dp]``
#: accepted for condensation (beyond it :func:`condense` declines and the caller factors the
#: full matrix with global pivoting). On resolved orbits |W| is O(1): the transfer
#: matrices are I + O(h).
GROWTH_MAX = 1e8


def permutation_parity(perm):
    """Parity (0 even, 1 odd) of a permutation array, from its number of cycles.

    The cycles are counted by pointer doubling (vectorised, O(k log k)): after r rounds
    ``lab[i]`` is the smallest index among the first ``2**r`` successors of ``i``, so after
    ``ceil(log2 k)`` rounds it is the smallest index of ``i``'s cycle, one label per cycle.

    Parameters
    ----------
    perm : ndarray of int (k,)

    Returns
    -------
    int
    """
    p = np.asarray(perm)
    k = p.size
    lab = np.arange(k)
    for _ in range(max(1, int(np.ceil(np.log2(max(k, 2)))) + 1)):
        lab = np.minimum(lab, lab[p])
        p = p[p]
    cycles = int(np.count_nonzero(lab == np.arange(k)))
    return (k - cycles) % 2


@lru_cache(maxsize=32)
def _layout(N, m, n):
    """Index arrays of one mesh size (cached: fixed along a branch between remeshes).

    Returns
    -------
    bnodes : ndarray (N+1,)
        Global node index of the mesh points ``tau_j`` (every m-th node).
    inodes : ndarray (N, m-1)
        Global node indices of the interior nodes of each interval.
    sigma : float
        Sign of the row and column permutations between the full system and the
        ``[interior | reduced]`` block-triangular form (see the module docstring).
    """
    q = (m - 1) * n
    mn = m * n
    bnodes = np.arange(N + 1) * m
    inodes = np.arange(N)[:, None] * m + np.arange(1, m)[None, :]
    nx = (N * m + 1) * n
    # rows: interior rows of every interval, then their right-node rows, then the others
    j = np.arange(N)[:, None]
    rows = np.concatenate([(j * mn + np.arange(q)[None, :]).ravel(),
                           (j * mn + q + np.arange(n)[None, :]).ravel(),
                           N * mn + np.arange(n + 2)])
    # columns: interior node values, then mesh-point values, then T and p
    d = np.arange(n)
    cols = np.concatenate([(inodes[:, :, None] * n + d).ravel(),
                           (bnodes[:, None] * n + d).ravel(), [nx, nx + 1]])
    par = permutation_parity(rows) ^ permutation_parity(cols)
    return bnodes, inodes, -1.0 if par else 1.0


@lru_cache(maxsize=16)
def _reduced_pattern(N, n):
    """Compressed-column pattern of the reduced matrix (entries in :func:`_reduced_entries`
    order), so that a sparse factorisation needs no COO-to-CSC conversion."""
    r, c = _reduced_index(N, n)
    K = (N + 1) * n + 2
    order = np.lexsort((r, c))
    indices = r[order].astype(np.int32)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(c, minlength=K))]).astype(np.int32)
    return order, indices, indptr, (K, K)


@lru_cache(maxsize=16)
def _dense_template(N, n):
    """The dense reduced matrix's constant entries (the identity blocks of the interval rows
    and the periodicity rows) and the linear indices of its ``W^R_x`` (N, n, n) and
    ``W^R_T, W^R_p`` (N, n, 2) entries (cached; the template is read-only)."""
    K = (N + 1) * n + 2
    nb = K - 2
    R0 = np.zeros((K, K))
    i = np.arange(N * n)
    R0[i, i + n] = 1.0                                     # x_{j+1} in interval row j
    R0[N * n + np.arange(n), N * n + np.arange(n)] = 1.0   # x_N - x_0
    R0[N * n + np.arange(n), np.arange(n)] = -1.0
    R0.flags.writeable = False
    j = np.arange(N)[:, None, None]
    c = np.arange(n)[None, :, None]
    rows = j * n + c
    fx = (rows * K + j * n + np.arange(n)[None, None, :]).ravel()
    ftp = (rows * K + nb + np.arange(2)[None, None, :]).ravel()
    return R0, fx, ftp


@lru_cache(maxsize=16)
def _reduced_index(N, n):
    """Row and column indices of the reduced matrix's entries, in the order of
    :func:`_reduced_entries`: interval blocks ``[W^R_x | I | W^R_T W^R_p]``, periodicity,
    then the phase and arclength rows (dense)."""
    K = (N + 1) * n + 2
    nb = (N + 1) * n
    j = np.arange(N)[:, None, None]
    c = np.arange(n)[None, :, None]
    d = np.arange(n + 3)[None, None, :]
    # block row j: columns x_j (n), x_{j+1} (the identity, one per row), T, p
    col = np.where(d < n, j * n + d, np.where(d == n, (j + 1) * n + c, nb + d - n - 1))
    r_int = np.broadcast_to(j * n + c, (N, n, n + 3)).ravel()
    c_int = np.broadcast_to(col, (N, n, n + 3)).ravel()
    per = nb - n + np.arange(n)                  # rows of x_N - x_0 = ...
    r_per = np.concatenate([per, per])
    c_per = np.concatenate([nb - n + np.arange(n), np.arange(n)])
    r_dense = np.repeat([K - 2, K - 1], K)
    c_dense = np.tile(np.arange(K), 2)
    rows = np.concatenate([r_int, r_per, r_dense])
    cols = np.concatenate([c_int, c_per, c_dense])
    # the periodicity rows are numbered after the interval rows (N n of them)
    return rows, cols


class CondensedFactor:
    """Factorisation of the bordered collocation matrix by condensation of parameters.

    Built by :func:`condense`; solves ``M z = rhs`` for the full system and gives the
    sign of ``det M`` and the interval transfer matrices.

    Attributes
    ----------
    N, m, n : int
        Mesh intervals, collocation points per interval, state dimension.
    """

    def __init__(self, AIR, W, cI, rI, lu, N, m, n, rc=None, yc=None):
        self.AIR, self.W, self.cI, self.rI, self.lu = AIR, W, cI, rI, lu
        self.N, self.m, self.n = N, m, n
        self.rc, self.yc = rc, yc
        self._sign_air = None

    def solve(self, rhs):
        """Solution of ``M z = rhs`` (rhs of the full system's size)."""
        N, m, n = self.N, self.m, self.n
        q, mn = (m - 1) * n, m * n
        rc = rhs[:N * mn]
        if self.rc is not None and np.array_equal(rc, self.rc):
            y = self.yc              # Newton's residual: solved with W in condense()
        elif np.any(rc):
            y = np.linalg.solve(self.AIR, rc.reshape(N, mn, 1))[:, :, 0]
        else:
            y = np.zeros((N, mn))    # e.g. the tangent's right-hand side e_last
        yI, yR = y[:, :q], y[:, q:]
        tail = rhs[N * mn:]
        red = np.concatenate([yR.ravel(), tail[:n],
                              [tail[n] - np.einsum("jq,jq->", self.cI, yI),
                               tail[n + 1] - np.einsum("jq,jq->", self.rI, yI)]])
        b = self._solve_reduced(red)
        xB = b[:-2].reshape(N + 1, n)
        Tp = b[-2:]
        # interior nodes by back-substitution
        WI = self.W[:, :q]
        xI = yI - np.einsum("jqd,jd->jq", WI[:, :, :n], xB[:-1]) - WI[:, :, n:] @ Tp
        bnodes, inodes, _ = _layout(N, m, n)
        X = np.empty((N * m + 1, n))
        X[bnodes] = xB
        X[inodes] = xI.reshape(N, m - 1, n)
        return np.concatenate([X.ravel(), Tp])

    def _solve_reduced(self, red):
        kind, f = self.lu
        if kind == "dense":
            return sla.lu_solve(f, red, check_finite=False)
        return f.solve(red)

    def det_sign(self):
        """Sign of the determinant of the full bordered matrix."""
        if self._sign_air is None:
            sgn, _ = np.linalg.slogdet(self.AIR)
            self._sign_air = float(np.prod(np.sign(sgn)))
        kind, f = self.lu
        if kind == "dense":
            lu, piv = f
            s = -1.0 if np.count_nonzero(np.diagonal(lu) < 0) % 2 else 1.0
            if np.count_nonzero(piv != np.arange(piv.size)) % 2:
                s = -s
        else:
            s = -1.0 if np.count_nonzero(f.U.diagonal() < 0) % 2 else 1.0
            if permutation_parity(f.perm_r) ^ permutation_parity(f.perm_c):
                s = -s
        return s * self._sign_air * _layout(self.N, self.m, self.n)[2]

    def transfer_matrices(self):
        """Interval transfer matrices ``P_j`` with ``x(tau_{j+1}) = P_j x(tau_j)`` -> (N, n, n)
        (as :func:`floquet.transfer_matrices`, from the same local solves)."""
        n = self.n
        return -self.W[:, -n:, :n]


class _CompiledFactor(CondensedFactor):
    """:class:`CondensedFactor` from the compiled kernels (:mod:`._kernels`).

    The reduced system is factored by a structured elimination of the mesh-point values in
    turn (:func:`._kernels_nb._reduce`, AUTO-07p's reduction), O(N n^3) instead of the dense
    LU's O((N n)^3); the interval LUs are kept and reused by :meth:`solve`.
    """

    def __init__(self, k, out, N, m, n, rc, sigma):
        _, LU, piv, WA, yc, cI, rI, PAN, PPIV, LB, FLU, FPIV, sign = out
        super().__init__(None, WA[:, :, :n + 2], cI, rI, None, N, m, n, rc=rc,
                         yc=yc if rc is not None else None)
        self._k, self._f = k, (LU, piv, WA, cI, rI, yc)
        self._r = (PAN, PPIV, LB, FLU, FPIV)
        self._rc_known = rc if rc is not None else np.empty(0)
        self._sign = sign * sigma

    def solve(self, rhs):
        return self._k.struct_solve(*self._f, self._rc_known,
                                    np.ascontiguousarray(rhs, dtype=float), *self._r,
                                    self.N, self.m, self.n)

    def det_sign(self):
        return self._sign


def _condense_compiled(k, blocks, dT, dp, cphase, row, rc):
    N, m, n, m1, _ = blocks.shape
    A = np.ascontiguousarray(blocks, dtype=float).reshape(N, m * n, m1 * n)
    use_rc = rc is not None
    out = k.condense_struct(A, np.ascontiguousarray(dT, dtype=float),
                            np.ascontiguousarray(dp, dtype=float),
                            np.ascontiguousarray(rc, dtype=float) if use_rc else dT, use_rc,
                            np.ascontiguousarray(cphase, dtype=float),
                            np.ascontiguousarray(row, dtype=float), N, m, n, GROWTH_MAX)
    if out[0] != 0:
        return None
    return _CompiledFactor(k, out, N, m, n, rc, _layout(N, m, n)[2])


def condense(blocks, dT, dp, cphase, row, dense_max=None, rc=None):
    """Condensed factorisation of the bordered collocation matrix.

    The full matrix is (in the order of :func:`periodic._pattern`) the collocation blocks
    with their ``T`` and ``p`` columns, the periodicity rows ``x_N - x_0``, the phase row
    ``cphase`` and the border row ``row``.

    Parameters
    ----------
    blocks : ndarray (N, m, n, m+1, n)
        Collocation Jacobian blocks (:func:`collocation.assemble`).
    dT, dp : ndarray (N*m*n,)
        Their ``T`` and ``p`` columns.
    cphase : ndarray ((N*m+1)*n,)
        Phase row (no ``T``, ``p`` entries).
    row : ndarray ((N*m+1)*n + 2,)
        Border row.
    dense_max : int, optional
        Largest reduced system factored densely (default :data:`DENSE_MAX`).
    rc : ndarray (N*m*n,), optional
        The collocation part of a right-hand side known in advance (Newton's residual, which
        comes with the blocks): its interval solves are done together with those of the
        blocks, and :meth:`CondensedFactor.solve` reuses them when given that right-hand side.

    Returns
    -------
    CondensedFactor or None
        None when an interval block or the reduced matrix is singular or not finite, or when
        the local elimination grows beyond :data:`GROWTH_MAX`.
    """
    N, m, n, m1, _ = blocks.shape
    mn, q = m * n, (m - 1) * n
    nx = (N * m + 1) * n
    k = krn.get()
    if k is not None:
        return _condense_compiled(k, blocks, dT, dp, cphase, row, rc)
    A = blocks.reshape(N, mn, m1 * n)
    AIR = A[:, :, n:]
    # one batched LU per interval block for W = A_j^{-1} [A_left, dT, dp] and, as one more
    # right-hand side, the residual's interval solves
    cols = [A[:, :, :n], dT.reshape(N, mn, 1), dp.reshape(N, mn, 1)]
    if rc is not None:
        cols.append(rc.reshape(N, mn, 1))
    try:
        WA = np.linalg.solve(AIR, np.concatenate(cols, axis=2))
    except np.linalg.LinAlgError:
        return None
    # Without pivoting across intervals the condensation is only as good as the interval
    # blocks. A nearly singular block (a mesh far too coarse for the orbit, h T |f_x| of
    # order one) shows as a huge W = A_j^{-1} [A_left, ...]: its left-node block A_left has
    # full rank (the derivative weights of the left node), so it cannot avoid A_j^{-1}'s
    # large directions in general. Leave those to the global sparse LU.
    W = WA[:, :, :n + 2]
    if not (np.abs(W).max() <= GROWTH_MAX):      # also catches inf / nan
        return None
    yc = None
    if rc is not None:
        yc = WA[:, :, n + 2]
        if not np.all(np.isfinite(yc)):
            return None
    bnodes, inodes, _ = _layout(N, m, n)
    WI, WR = W[:, :q], W[:, q:]

    # The phase and border rows with the interior nodes substituted: the same functionals of
    # the mesh-point values and (T, p) alone (both rows at once).
    C = np.stack([cphase, row[:nx]]).reshape(2, N * m + 1, n)
    cB = C[:, bnodes]
    cIr = C[:, inodes].reshape(2, N, q)
    cB[:, :-1] -= np.einsum("rjq,jqd->rjd", cIr, WI[:, :, :n])
    tp = -np.einsum("rjq,jqk->rk", cIr, WI[:, :, n:])
    tp[1] += row[nx:nx + 2]
    cI, rI = cIr
    K = (N + 1) * n + 2
    nb = K - 2
    if not (np.all(np.isfinite(cB)) and np.all(np.isfinite(tp))):   # W is finite already
        return None
    if K <= (DENSE_MAX if dense_max is None else dense_max):
        # the constant entries (identities, periodicity) come with a cached template
        R0, fx, ftp = _dense_template(N, n)
        R = R0.copy()
        R.flat[fx] = WR[:, :, :n]
        R.flat[ftp] = WR[:, :, n:]
        R[nb, :nb], R[nb, nb:] = cB[0].ravel(), tp[0]
        R[nb + 1, :nb], R[nb + 1, nb:] = cB[1].ravel(), tp[1]
        lu, piv = sla.lu_factor(R, check_finite=False, overwrite_a=True)
        if not np.all(np.diagonal(lu)):      # exactly singular: as SuperLU's RuntimeError
            return None
        fac = ("dense", (lu, piv))
    else:
        vals = np.concatenate([
            np.concatenate([WR[:, :, :n], np.ones((N, n, 1)), WR[:, :, n:]], axis=2).ravel(),
            np.ones(n), -np.ones(n), cB[0].ravel(), tp[0], cB[1].ravel(), tp[1]])
        order, indices, indptr, shape = _reduced_pattern(N, n)
        R = sp.csc_matrix((vals[order], indices, indptr), shape=shape)
        try:
            # as for the full matrix (periodic.py): minimum degree on A^T + A for this almost
            # structurally symmetric matrix, threshold pivoting
            fac = ("sparse", splu(R, permc_spec="COLAMD", diag_pivot_thresh=0.1))
        except RuntimeError:
            return None
    return CondensedFactor(AIR, W, cI, rI, fac, N, m, n, rc=rc, yc=yc)
