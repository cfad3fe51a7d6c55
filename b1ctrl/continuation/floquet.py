"""Floquet multipliers from the collocation Jacobian.

The linearised collocation equations of one mesh interval relate the nodes of that
interval; eliminating the interior nodes (block elimination, as in AUTO-07p's
condensation of parameters, Doedel's manual sec. 2.3; Fairgrieve & Jepson, SIAM J.
Numer. Anal. 28, 1991) gives the interval transfer matrix ``P_j`` with
``x(tau_{j+1}) = P_j x(tau_j)``. The monodromy matrix is ``M = P_{N-1} ... P_0``.

Forming ``M`` explicitly loses the small multipliers (and the trivial one) when the
orbit is strongly unstable, e.g. near a homoclinic orbit where the multipliers range
over ``exp(+-100)``. :func:`multipliers` therefore never forms it: the chain
``x_{j+1} = P_j x_j`` is reduced by orthogonal (Householder) eliminations, one interval at
a time, to a single relation ``A x_0 + B x_N = 0`` with bounded rows, and the multipliers
are the generalised eigenvalues of the ``n x n`` pencil ``(A, -B)`` (QZ). This is the
stable elimination of Fairgrieve & Jepson (SIAM J. Numer. Anal. 28, 1991) that AUTO-07p
uses: backward stable in the ``P_j``, with the cost of ``N`` small QR factorisations.

One pencil resolves multipliers up to about ``1/eps``: beyond, ``beta`` is at rounding level
(a multiplier of 1e15 comes back infinite), so it is used up to :data:`ROOT_MAX`. Near a
homoclinic orbit multipliers reach 1e36. There the chain is cut into ``K`` groups, each reduced
to its own pencil ``A_g x_g + B_g x_{g+1} = 0``, and the *cyclic pencil*
``A_g y_g = lambda (-B_g) y_{g+1}`` (``y_K = y_0``) of order ``nK`` is solved: its eigenvalues are
the K-th roots of the multipliers, so ``K`` is chosen (from the size of the roots of the previous
attempt) such that the largest root is below :data:`CYCLIC_ROOT_MAX` (the periodic-pencil idea of Bojanczyk, Golub & Van Dooren 1992 with a
dense QZ; a periodic QZ would not need the roots). On the 299 orbits of the C2 + SCAS-C0
closed loop with multipliers above 1e6 (up to 6e36) this gives the lifted problem's unstable
counts and its largest multiplier to a median 2.5e-11, in 1.7 s; the lifted problem had taken 54 s
for the 138 of them one pencil cannot resolve.

:func:`multipliers_lifted` is the earlier method, kept as a cross-check: consecutive
transfer matrices grouped while their product stays well conditioned, and the *lifted*
cyclic eigenproblem

    C = [[0, ..., 0, Q_{G-1}], [Q_0, 0, ...], ..., [..., Q_{G-2}, 0]],

whose eigenvalues are the G-th roots of the multipliers (Bojanczyk, Golub & Van Dooren
1992; Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., sec. 10.3.3). Both agree
to 2e-10 relative on the 383 orbits of the SCAS-C0 study (multipliers of modulus 1e-4..1e4);
the lifted problem costs ``(nG)^3`` (23 ms at n = 12, G = 20), the pencil 0.1 ms.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.linalg as sla

from . import _kernels as krn

__all__ = [
    "transfer_matrices",
    "multipliers",
    "multipliers_lifted",
    "monodromy",
    "trivial_index",
    "eigenfunction",
]


def transfer_matrices(blocks):
    """Interval transfer matrices by block elimination of the interior nodes.

    Parameters
    ----------
    blocks : ndarray (N, m, n, m+1, n)
        Collocation Jacobian blocks (see :func:`collocation.assemble`).

    Returns
    -------
    S : ndarray (N, m*n, n)
        ``[x_interior; x_right] = S_j x_left``.
    P : ndarray (N, n, n)
        ``x_right = P_j x_left``.
    """
    N, m, n, m1, _ = blocks.shape
    A = blocks.reshape(N, m * n, m1 * n)
    AL = A[:, :, :n]
    AR = A[:, :, n:]                      # interior and right nodes: square (m*n, m*n)
    S = -np.linalg.solve(AR, AL)
    return S, S[:, -n:, :]


def monodromy(P):
    """Plain product ``P_{N-1} ... P_0`` (only used where it is well conditioned).

    Multiplied pairwise, ``log2 N`` batched products instead of N small ones.
    """
    Q = np.asarray(P)
    if Q.shape[0] == 0:
        return np.eye(Q.shape[1])
    with np.errstate(over="ignore", invalid="ignore"):
        while Q.shape[0] > 1:
            h = Q.shape[0] // 2
            pairs = Q[1:2 * h:2] @ Q[0:2 * h:2]      # later interval on the left
            Q = np.concatenate([pairs, Q[2 * h:]]) if Q.shape[0] % 2 else pairs
    return Q[0]


def _prefix_products(P):
    """All partial products ``S_k = P_k ... P_0`` (k = 0..len-1) by recursive doubling.

    ``log2 len`` batched products (Hillis & Steele's scan): after the round with shift d,
    ``S_k`` is the product of ``P_k .. P_{k-2d+1}``.
    """
    S = np.array(P, dtype=float)
    d = 1
    with np.errstate(over="ignore", invalid="ignore"):
        while d < S.shape[0]:
            S[d:] = S[d:] @ S[:-d]
            d *= 2
    return S


def _conds(Q):
    """2-norm condition numbers of a stack of matrices, ``inf`` where not finite or singular.

    The ratio of extreme singular values, as :func:`numpy.linalg.cond` computes it, from one
    batched SVD without its per-call checks.
    """
    ok = np.isfinite(Q).all(axis=(1, 2))
    if not ok.all():
        out = np.full(Q.shape[0], np.inf)
        if ok.any():
            out[ok] = _conds(Q[ok])
        return out
    sv = np.linalg.svd(Q, compute_uv=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        c = sv[:, 0] / sv[:, -1]
    c[~(c >= 0)] = np.inf     # 0/0 (a zero matrix) is singular too
    return c


def _balanced(P):
    """``D^-1 P_j D`` with D from balancing the mean generator ``sum_j (P_j - I)``."""
    G = P.sum(axis=0) - P.shape[0] * np.eye(P.shape[1])
    if not np.isfinite(G).all() or not G.any():
        return P
    # LAPACK's gebal (scaling only) directly: scipy.linalg.matrix_balance(G, permute=False,
    # separate=True) calls the same routine, with a dozen microseconds of checks around it
    _, _, _, scale, info = sla.lapack.dgebal(G, scale=1, permute=0)
    if info != 0:
        return P
    if not np.isfinite(scale).all() or (scale <= 0).any():
        return P
    return P * scale[None, None, :] / scale[None, :, None]


def _grouped_products(P, cond_max=1e6, window=32):
    """Products of consecutive ``P_j`` kept while their condition number < cond_max.

    A group grows by one interval at a time as long as the product stays below
    ``cond_max``; the candidate products of the next ``window`` intervals are formed by one
    scan (:func:`_prefix_products`) and their condition numbers computed in one batched SVD,
    so the Python-level work is per window, not per interval.
    """
    # Most orbits are not strongly unstable: when the whole product is well conditioned it
    # is the only group, found with one condition number instead of one per interval.
    M = monodromy(P)
    if np.all(np.isfinite(M)) and np.linalg.cond(M) <= cond_max:
        return [M]
    groups = []
    N = P.shape[0]
    Q = P[0]
    j = 1
    w = window
    while j < N:
        with np.errstate(over="ignore", invalid="ignore"):
            C = _prefix_products(P[j:j + w]) @ Q    # C_k = P_{j+k} ... P_j Q
        bad = np.flatnonzero(_conds(C) > cond_max)
        if bad.size == 0:
            Q = C[-1]
            j += C.shape[0]
            w = min(2 * w, window)
            continue
        k = int(bad[0])
        groups.append(C[k - 1] if k > 0 else Q)
        # the products after the break are lost (they include the closed group): size the
        # next window on the group just closed, groups along one orbit being alike
        w = max(4, min(window, 2 * (k + 1)))
        Q = P[j + k]
        j += k + 1
    groups.append(Q)
    return groups


def _pencil(P):
    """The chain ``x_{j+1} = P_j x_j`` reduced to ``A x_0 + B x_N = 0`` (module docstring)."""
    N, n, _ = P.shape
    A = np.array(P[0], dtype=float)
    B = -np.eye(n)
    minus_eye = -np.eye(n)
    for j in range(1, N):
        # rows [A, B, 0] and [0, P_j, -I] in (x_0, x_j, x_{j+1}): the last n rows of Q^T are
        # orthogonal to the x_j columns, so they relate x_0 and x_{j+1} alone
        Q, _ = np.linalg.qr(np.vstack([B, P[j]]), mode="complete")
        Z = Q[:, n:].T
        A, B = Z[:, :n] @ A, Z[:, n:] @ minus_eye
        s = np.maximum(np.abs(A).max(axis=1), np.abs(B).max(axis=1))
        s[s == 0.0] = 1.0
        A, B = A / s[:, None], B / s[:, None]
    return A, B


def multipliers(P, cond_max=1e6):
    """Floquet multipliers sorted by decreasing modulus (stable elimination and a QZ pencil).

    Parameters
    ----------
    P : ndarray (N, n, n)
        Interval transfer matrices.
    cond_max : float
        Grouping threshold of :func:`multipliers_lifted`, the fallback where no pencil resolves
        the multipliers (a transfer matrix not finite).

    Returns
    -------
    mu : complex ndarray (n,)
    """
    # balancing (a diagonal similarity for all intervals) leaves the multipliers unchanged and
    # keeps badly scaled states (generalized coordinates with 1e5 1/s^2 couplings) from
    # dominating the eliminations
    Pb = np.ascontiguousarray(_balanced(P), dtype=float)
    if np.isfinite(Pb).all():
        AB = _chain_pencil(Pb)
        mu = None if AB is None else _pencil_eigvals(AB[0], -AB[1])
        if _resolved(mu):
            return mu[np.argsort(-np.abs(mu), kind="stable")]
        # as many groups as the largest multiplier needs (one pencil still resolves up to ~1e15;
        # a cyclic attempt that falls short tells by how much), doubled where nothing is known
        K, G_last = _groups_for(mu, 1, 2), 1
        while K <= Pb.shape[0]:
            mu, roots, G = _cyclic_pencil_multipliers(Pb, K)
            if mu is not None:
                return mu[np.argsort(-np.abs(mu), kind="stable")]
            if G <= G_last:
                break   # the growth sits in too few intervals to be cut further: lifted problem
            K, G_last = _groups_for(roots, G, 2 * G), G
    return multipliers_lifted(P, cond_max)


def _chain_pencil(P):
    """``(A, B)`` of :func:`_pencil` (compiled where numba is on), or None if not finite."""
    k = krn.get()
    A, B = k.floquet_pencil(P) if k is not None else _pencil(P)
    return (A, B) if np.isfinite(A).all() and np.isfinite(B).all() else None


def _groups_for(lam, K, fallback):
    """Number of groups that brings the largest of ``lam`` (roots of K groups) below
    :data:`CYCLIC_ROOT_MAX`, with 10 % to spare; ``fallback`` when ``lam`` is unknown."""
    big = float(np.abs(lam).max()) if lam is not None and np.size(lam) else math.nan
    if not (math.isfinite(big) and big > 1.0):
        return fallback
    need = math.ceil(1.1 * K * math.log(big) / math.log(CYCLIC_ROOT_MAX))
    return max(K + 1, need)


#: Largest modulus of a multiplier taken from the single pencil: its ``beta`` is then above 1e-6
#: of ``alpha``, so rounding costs it at most ~1e-10 relative.
ROOT_MAX = 1e6
#: Largest modulus of a root taken from the cyclic pencil of K groups. The K-th power multiplies
#: the root's rounding by K: at 1e3 the largest multipliers of the aircraft's homoclinic-snake
#: orbits (up to 6e36) agree with the lifted eigenproblem to a median 2.5e-11 (K from the size of
#: the roots: 1e-10 at 1e4, 3e-9 at 1e6 with K doubled; measured on 299 orbits).
CYCLIC_ROOT_MAX = 1e3


def _resolved(lam, bound=ROOT_MAX):
    return lam is not None and bool(np.isfinite(lam).all()) and float(np.abs(lam).max()) <= bound


def _group_edges(P, K):
    """Cuts of the chain into ``K`` groups of about equal growth (sum of ``log ||P_j||``), so
    that no group carries most of the orbit's expansion (it is concentrated near a saddle)."""
    N = P.shape[0]
    growth = np.log(np.maximum(np.abs(P).sum(axis=2).max(axis=1), 1.0))
    c = np.concatenate([[0.0], np.cumsum(growth)])
    if c[-1] > 0.0:
        cuts = np.searchsorted(c, c[-1] * np.arange(1, K) / K)
    else:
        cuts = np.arange(1, K) * N // K
    cuts = np.unique(np.clip(cuts, 1, N - 1))
    return np.concatenate([[0], cuts, [N]])


def _cyclic_pencil_multipliers(P, K):
    """Multipliers from the cyclic pencil of about ``K`` group pencils (module docstring) ->
    ``(mu, None, G)``, or ``(None, roots, G)`` where its roots are not resolved
    (:data:`CYCLIC_ROOT_MAX`; ``roots`` None where a group's pencil is not finite); ``G`` the
    number of groups (fewer than ``K`` where the cuts of equal growth coincide)."""
    n = P.shape[1]
    k = krn.get()
    edges = _group_edges(P, K)
    G = len(edges) - 1
    AA = np.zeros((G * n, G * n))
    BB = np.zeros((G * n, G * n))
    for g in range(G):
        AB = _chain_pencil(np.ascontiguousarray(P[edges[g]:edges[g + 1]]))
        if AB is None:
            return None, None, G
        A, B = AB
        h = ((g + 1) % G) * n
        AA[g * n:(g + 1) * n, g * n:(g + 1) * n] = A
        BB[g * n:(g + 1) * n, h:h + n] = -B
    lam = _pencil_eigvals(AA, BB)
    if not _resolved(lam, CYCLIC_ROOT_MAX):
        return None, lam, G
    lam = np.asarray(lam, dtype=complex)
    mu = k.cluster_roots(lam, G, n) if k is not None else _cluster_roots(lam, G, n)
    return np.asarray(mu, dtype=complex), None, G


_GGEV_LWORK = {}    # LAPACK's optimal workspace of dggev per matrix order


def _pencil_eigvals(A, B):
    """Generalised eigenvalues of the real pencil ``(A, B)``, as ``scipy.linalg.eigvals(A, B,
    check_finite=False)`` computes them (the same dggev call with the workspace of its query),
    without its checks and conversions: they cost ten times the QZ of these small pencils
    (once per orbit and per trial point of a location). An infinite or undefined eigenvalue
    (a zero ``beta``) comes back non-finite, as from scipy; a LAPACK failure is left to scipy
    to report."""
    n = A.shape[0]
    lwork = _GGEV_LWORK.get(n)
    if lwork is None:
        lwork = _GGEV_LWORK[n] = int(sla.lapack.dggev(A, B, lwork=-1)[-2][0].real)
    alphar, alphai, beta, _, _, _, info = sla.lapack.dggev(A, B, 0, 0, lwork, 0, 0)
    if info != 0:
        return sla.eigvals(A, B, check_finite=False)
    alpha = alphar + 1j * alphai
    if not beta.all():
        return np.full(n, np.nan, dtype=complex)
    return alpha / beta


def multipliers_lifted(P, cond_max=1e6):
    """Floquet multipliers sorted by decreasing modulus, from the lifted cyclic eigenproblem.

    Parameters
    ----------
    P : ndarray (N, n, n)
        Interval transfer matrices.
    cond_max : float
        Grouping threshold of the lifted eigenproblem.

    Returns
    -------
    mu : complex ndarray (n,)
    """
    n = P.shape[1]
    # Balance first: one diagonal similarity D^-1 P_j D for all intervals leaves the multipliers
    # unchanged, but badly scaled states (e.g. generalized coordinates with 1e5 1/s^2 couplings)
    # make every single transfer matrix look ill-conditioned and the grouping then degenerates to
    # one group per interval (a lifted eigenproblem N times larger than needed).
    P = _balanced(P)
    k = krn.get()
    if k is not None:   # the same grouping, one interval at a time in compiled loops
        Q = k.floquet_groups(np.ascontiguousarray(P, dtype=float), float(cond_max))
    else:
        Q = _grouped_products(P, cond_max)
    G = len(Q)
    if G == 1:
        mu = np.linalg.eigvals(Q[0])
    else:
        C = np.zeros((n * G, n * G))
        for g in range(G):
            r = ((g + 1) % G) * n
            C[r:r + n, g * n:(g + 1) * n] = Q[g]
        lam = sla.eigvals(C, overwrite_a=True, check_finite=False)
        if k is not None:
            mu = k.cluster_roots(np.asarray(lam, dtype=complex), G, n)
        else:
            mu = _cluster_roots(lam, G, n)
    mu = np.asarray(mu, dtype=complex)
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def _cluster_roots(lam, G, n):
    """Recover n multipliers from the n*G eigenvalues ``lam`` (G-th roots of each)."""
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        # G-th power through logs so that huge multipliers do not overflow early
        lam = lam.astype(complex)
        lam = np.where(np.abs(lam) < 1e-300, 1e-300, lam)
        logm = G * np.log(lam)
    free = np.ones(lam.size, bool)
    out = []
    for _ in range(n):
        i = int(np.flatnonzero(free)[0])
        # distance in (log|mu|, arg mu): relative distance of the multipliers
        dr = np.abs(logm.real - logm[i].real)
        da = np.abs(np.angle(np.exp(1j * (logm.imag - logm[i].imag))))
        dist = np.where(free, dr + da, np.inf)
        members = np.argsort(dist)[:G]
        free[members] = False
        # average in log space, angles around the seed's angle
        re = np.mean(logm.real[members])
        im = logm[i].imag + np.mean(np.angle(np.exp(1j * (logm.imag[members] - logm[i].imag))))
        out.append(np.exp(re + 1j * im))
    return np.array(out)


def trivial_index(mu):
    """Index of the multiplier closest to +1 (the trivial one)."""
    return int(np.argmin(np.abs(mu - 1.0)))


def eigenfunction(S, P, target):
    """Floquet eigenfunction for the multiplier nearest ``target``, on all nodes.

    Parameters
    ----------
    S, P : from :func:`transfer_matrices`.
    target : complex
        Typically -1 (period doubling).

    Returns
    -------
    mu : complex
        The multiplier used.
    V : ndarray (N*m+1, n)
        Real eigenfunction on the nodes, ``V[-1] = mu V[0]``, normalised to max |V| = 1.
    """
    N, mn, n = S.shape
    m = mn // n
    M = monodromy(P)
    w, vec = np.linalg.eig(M)
    k = int(np.argmin(np.abs(w - target)))
    v = vec[:, k]
    v = np.real(v * np.exp(-1j * np.angle(v[np.argmax(np.abs(v))])))
    V = np.empty((N * m + 1, n))
    x = v
    for j in range(N):  # propagation of one n-vector per interval; not part of Newton
        V[j * m] = x
        y = S[j] @ x
        V[j * m + 1:(j + 1) * m + 1] = y.reshape(m, n)
        x = y[-n:]
    V /= np.max(np.abs(V))
    return w[k], V
