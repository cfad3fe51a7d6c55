"""The numba kernels of :mod:`._kernels` (imported only when they are used: importing numba
costs most of a second)."""
from __future__ import annotations

import math

import numpy as np
from numba import njit

_jit = njit(cache=True, nogil=True)

# ------------------------------------------------------------------ small dense LU
@_jit
def _pivot_eliminate(M, k_n, piv):
    """Gaussian elimination with partial pivoting (LAPACK getf2's pivot choice) of the leading
    ``k_n`` columns of ``M`` (rows, w), pivots chosen among all rows, the trailing columns
    transformed along. Returns (status, sign of the row permutation times the pivots' signs):
    status 1 when a pivot is exactly zero."""
    rows = M.shape[0]
    w = M.shape[1]
    sgn = 1.0
    for k in range(k_n):
        p = k
        mx = abs(M[k, k])
        for i in range(k + 1, rows):
            v = abs(M[i, k])
            if v > mx:
                mx = v
                p = i
        piv[k] = p
        if M[p, k] == 0.0:
            return 1, 0.0
        if p != k:
            sgn = -sgn
            for c in range(w):
                t = M[k, c]
                M[k, c] = M[p, c]
                M[p, c] = t
        d = M[k, k]
        if d < 0.0:
            sgn = -sgn
        inv = 1.0 / d
        # Rows updated two at a time, through row views: each pivot-row value loaded once for
        # two rows, and the views let LLVM vectorise the inner loop (2.4x on the aircraft's
        # 48 x 63 interval blocks). The operations, and so the results, are those of one row at
        # a time, to the last bit.
        rk = M[k, k + 1:]
        nc = w - k - 1
        i = k + 1
        while i < rows:
            l1 = M[i, k] * inv
            M[i, k] = l1
            if i + 1 < rows:
                l2 = M[i + 1, k] * inv
                M[i + 1, k] = l2
            else:
                l2 = 0.0
            r1 = M[i, k + 1:]
            if l1 != 0.0 and l2 != 0.0:
                r2 = M[i + 1, k + 1:]
                for c in range(nc):
                    v = rk[c]
                    r1[c] -= l1 * v
                    r2[c] -= l2 * v
            else:
                if l1 != 0.0:
                    for c in range(nc):
                        r1[c] -= l1 * rk[c]
                if l2 != 0.0:
                    r2 = M[i + 1, k + 1:]
                    for c in range(nc):
                        r2[c] -= l2 * rk[c]
            i += 2
    return 0, sgn


@_jit
def _lu(a, piv):
    """In-place LU with partial pivoting of a small square matrix. Returns (status, sign of
    det): status 1 when a pivot is exactly zero."""
    return _pivot_eliminate(a, a.shape[0], piv)

@_jit
def _lu_solve_cols(a, piv, b):
    """Solve ``a x = b`` in place for the columns of ``b`` (k_n, r) from :func:`_lu`."""
    k_n = a.shape[0]
    r = b.shape[1]
    for k in range(k_n):
        p = piv[k]
        if p != k:
            for c in range(r):
                t = b[k, c]
                b[k, c] = b[p, c]
                b[p, c] = t
    for i in range(k_n):
        for k in range(i):
            l = a[i, k]
            if l != 0.0:
                for c in range(r):
                    b[i, c] -= l * b[k, c]
    for i in range(k_n - 1, -1, -1):
        for k in range(i + 1, k_n):
            u = a[i, k]
            if u != 0.0:
                for c in range(r):
                    b[i, c] -= u * b[k, c]
        inv = 1.0 / a[i, i]
        for c in range(r):
            b[i, c] *= inv

@_jit
def _interchange(b, piv, k_n):
    """Apply the first ``k_n`` row interchanges of ``piv`` to the vector ``b`` in place, in order
    (LAPACK getrs' convention: row ``k`` with row ``piv[k]``)."""
    for k in range(k_n):
        p = piv[k]
        if p != k:
            t = b[k]
            b[k] = b[p]
            b[p] = t


@_jit
def _lu_solve_vec(a, piv, b):
    """Solve ``a x = b`` in place for a vector ``b`` (LAPACK getrs' convention for ``piv``:
    row ``k`` interchanged with row ``piv[k]``, in order)."""
    k_n = a.shape[0]
    _interchange(b, piv, k_n)
    for i in range(k_n):
        s = b[i]
        for k in range(i):
            s -= a[i, k] * b[k]
        b[i] = s
    for i in range(k_n - 1, -1, -1):
        s = b[i]
        for k in range(i + 1, k_n):
            s -= a[i, k] * b[k]
        b[i] = s / a[i, i]

@_jit
def _lu_augmented(M, k_n, piv):
    """LU with partial pivoting of the leading ``k_n`` columns of ``M`` (k_n, k_n + r), the
    trailing ``r`` columns eliminated along (one pass), then solved by back-substitution:
    afterwards ``M[:, :k_n]`` holds L and U as :func:`_lu` leaves them and ``M[:, k_n:]`` the
    solution. Returns (status, sign of det) as :func:`_lu`."""
    status, sgn = _pivot_eliminate(M, k_n, piv)
    if status:
        return status, sgn
    # row-oriented (contiguous inner loop over the right-hand sides); per entry the same
    # subtractions in the same order as a dot product over q
    for i in range(k_n - 1, -1, -1):
        ri = M[i, k_n:]
        for q in range(i + 1, k_n):
            u = M[i, q]
            rq = M[q, k_n:]
            for c in range(ri.size):
                ri[c] -= u * rq[c]
        inv = 1.0 / M[i, i]
        for c in range(ri.size):
            ri[c] *= inv
    return 0, sgn


# ------------------------------------------------------------------ collocation
@_jit
def colloc_points(Xn, Lz, m):
    """States at the collocation points, column-wise ``(n, N*m)`` (the user's ``f`` input):
    ``Xc[:, j*m + k] = sum_i Lz[k, i] Xn[j*m + i]``."""
    n = Xn.shape[1]
    N = (Xn.shape[0] - 1) // m
    out = np.zeros((n, N * m))
    for j in range(N):
        for k in range(m):
            col = j * m + k
            for i in range(m + 1):
                l = Lz[k, i]
                node = j * m + i
                for c in range(n):
                    out[c, col] += l * Xn[node, c]
    return out

@_jit
def colloc_blocks(Xn, F, A, Fp, h, T, Lz, Dz, m, need_jac):
    """Residual ``sum_i D_ki x_ji - h_j T f(z_jk)`` and, with ``need_jac``, the blocks
    ``D_ki delta_cd - h_j T L_ki A_jk[c, d]`` and the ``T``, ``p`` columns
    (:func:`collocation.assemble`'s layout). ``F``, ``Fp``: (n, N*m); ``A``: (N*m, n, n)."""
    n = Xn.shape[1]
    N = h.shape[0]
    r = np.empty(N * m * n)
    if need_jac:
        blocks = np.empty((N, m, n, m + 1, n))
        dT = np.empty(N * m * n)
        dp = np.empty(N * m * n)
    else:
        blocks = np.empty((0, m, n, m + 1, n))
        dT = np.empty(0)
        dp = np.empty(0)
    for j in range(N):
        hT = h[j] * T
        for k in range(m):
            pt = j * m + k
            for c in range(n):
                s = 0.0
                for i in range(m + 1):
                    s += Dz[k, i] * Xn[j * m + i, c]
                row = pt * n + c
                r[row] = s - hT * F[c, pt]
                if need_jac:
                    dT[row] = -h[j] * F[c, pt]
                    dp[row] = -hT * Fp[c, pt]
                    for i in range(m + 1):
                        hl = hT * Lz[k, i]
                        dk = Dz[k, i]
                        for d in range(n):
                            v = -hl * A[pt, c, d]
                            if c == d:
                                v += dk
                            blocks[j, k, c, i, d] = v
    return r, blocks, dT, dp

# ------------------------------------------------------------------ condensation
@_jit
def _eliminate(A, dT, dp, rc, use_rc, cphase, row, N, m, n, growth_max):
    """Per-interval elimination of the interior and right nodes (see :mod:`.condensation`):
    ``WA[j] = A_j^{-1} [A_left, dT, dp (, rc)]`` with the interval LUs kept, and the phase and
    border rows with the interior nodes substituted, ``Bx (2, N+1, n)`` on the mesh points and
    ``Bg (2, 2)`` on ``(T, p)``.

    Returns ``(status, LU, piv, WA, cI, rI, Bx, Bg, sign_air)``; status 0 ok, 1 an interval
    block exactly singular, 2 growth beyond ``growth_max`` or non-finite values.
    """
    mn = m * n
    q = mn - n
    nx = (N * m + 1) * n
    nr = n + 3 if use_rc else n + 2
    LU = np.empty((N, mn, mn))
    piv = np.empty((N, mn), np.int64)
    WA = np.empty((N, mn, nr))
    cI = np.empty((N, q))
    rI = np.empty((N, q))
    Bx = np.empty((2, N + 1, n))
    Bg = np.zeros((2, 2))
    sign_air = 1.0
    M = np.empty((mn, mn + nr))
    for j in range(N):
        Lj = LU[j]
        Wj = WA[j]
        for r_ in range(mn):
            for c in range(mn):
                M[r_, c] = A[j, r_, n + c]
            for c in range(n):
                M[r_, mn + c] = A[j, r_, c]
            M[r_, mn + n] = dT[j * mn + r_]
            M[r_, mn + n + 1] = dp[j * mn + r_]
            if use_rc:
                M[r_, mn + n + 2] = rc[j * mn + r_]
        st, s = _lu_augmented(M, mn, piv[j])
        if st != 0:
            return 1, LU, piv, WA, cI, rI, Bx, Bg, 0.0
        sign_air *= s
        for r_ in range(mn):
            for c in range(mn):
                Lj[r_, c] = M[r_, c]
            for c in range(nr):
                Wj[r_, c] = M[r_, mn + c]
        for r_ in range(mn):
            for c in range(n + 2):
                v = abs(Wj[r_, c])
                if not (v <= growth_max):
                    return 2, LU, piv, WA, cI, rI, Bx, Bg, 0.0
            if use_rc and not np.isfinite(Wj[r_, n + 2]):
                return 2, LU, piv, WA, cI, rI, Bx, Bg, 0.0
    for j in range(N):
        base = j * m * n
        for t in range(q):
            cI[j, t] = cphase[base + n + t]
            rI[j, t] = row[base + n + t]
        for d in range(n):
            a0 = cphase[base + d]
            a1 = row[base + d]
            for t in range(q):
                w = WA[j, t, d]
                a0 -= cI[j, t] * w
                a1 -= rI[j, t] * w
            Bx[0, j, d] = a0
            Bx[1, j, d] = a1
        for t in range(q):
            Bg[0, 0] -= cI[j, t] * WA[j, t, n]
            Bg[0, 1] -= cI[j, t] * WA[j, t, n + 1]
            Bg[1, 0] -= rI[j, t] * WA[j, t, n]
            Bg[1, 1] -= rI[j, t] * WA[j, t, n + 1]
    for d in range(n):
        Bx[0, N, d] = cphase[N * m * n + d]
        Bx[1, N, d] = row[N * m * n + d]
    Bg[1, 0] += row[nx]
    Bg[1, 1] += row[nx + 1]
    for b in range(2):
        for c in range(2):
            if not np.isfinite(Bg[b, c]):
                return 2, LU, piv, WA, cI, rI, Bx, Bg, 0.0
        for j in range(N + 1):
            for d in range(n):
                if not np.isfinite(Bx[b, j, d]):
                    return 2, LU, piv, WA, cI, rI, Bx, Bg, 0.0
    return 0, LU, piv, WA, cI, rI, Bx, Bg, sign_air


@_jit
def reduced_dense(WA, Bx, Bg, N, m, n):
    """The reduced matrix of :mod:`.condensation` as a dense (K, K) array: interval rows
    ``[W^R_x | I | W^R_T W^R_p]``, periodicity rows ``x_N - x_0``, the two border rows."""
    q = (m - 1) * n
    K = (N + 1) * n + 2
    nb = K - 2
    R = np.zeros((K, K))
    for j in range(N):
        for c in range(n):
            rr = j * n + c
            for d in range(n):
                R[rr, j * n + d] = WA[j, q + c, d]
            R[rr, (j + 1) * n + c] = 1.0
            R[rr, nb] = WA[j, q + c, n]
            R[rr, nb + 1] = WA[j, q + c, n + 1]
    for c in range(n):
        R[N * n + c, N * n + c] = 1.0
        R[N * n + c, c] = -1.0
    for b in range(2):
        for j in range(N + 1):
            for d in range(n):
                R[nb + b, j * n + d] = Bx[b, j, d]
        R[nb + b, nb] = Bg[b, 0]
        R[nb + b, nb + 1] = Bg[b, 1]
    return R


@_jit
def _reduce(WA, Bx, Bg, N, m, n):
    """Structured LU of the reduced system (block bidiagonal interval rows, periodicity rows,
    two dense border rows) in O(N n^3) instead of the dense O((N n)^3).

    The mesh-point values ``x_1 .. x_{N-1}`` are eliminated in turn, with partial pivoting
    over the ``2n`` rows that touch ``x_j`` (the ``n`` rows carried over from the previous
    step, which couple ``x_0`` and ``x_j``, and interval ``j``'s rows), as AUTO-07p's
    reduction of the condensed system does; the border rows are eliminated with the pivot rows
    (not pivoted themselves). What is left is a dense ``(2n+2)`` system in ``x_0, x_N, T, p``
    (carried rows, periodicity, borders), factored with partial pivoting.

    Panel ``PAN[j]`` (2n, 3n+2), columns ``[x_j | x_0 | x_{j+1} | T p]``: rows 0..n-1 the
    pivot rows (U and L11), rows n..2n-1 the multipliers L21 in the first n columns.
    Returns ``(status, PAN, PPIV, LB, FLU, FPIV, sign)``, sign that of det(reduced matrix).
    """
    n2 = 2 * n
    w = 3 * n + 2
    PAN = np.zeros((max(N, 1), n2, w))
    PPIV = np.zeros((max(N, 1), n), np.int64)
    LB = np.zeros((max(N, 1), 2, n))
    q = WA.shape[1] - n
    # carried rows C: [x_0 | x_cur | T p], starting with interval 0's rows
    C0 = np.empty((n, n))
    Cc = np.zeros((n, n))
    Cg = np.empty((n, 2))
    for c in range(n):
        for d in range(n):
            C0[c, d] = WA[0, q + c, d]
        Cc[c, c] = 1.0
        Cg[c, 0] = WA[0, q + c, n]
        Cg[c, 1] = WA[0, q + c, n + 1]
    B0 = np.empty((2, n))        # border rows on x_0
    Bn = np.empty((2, N + 1, n))  # border rows on x_1..x_N (updated as the steps fill them)
    BG = np.empty((2, 2))
    for b in range(2):
        for d in range(n):
            B0[b, d] = Bx[b, 0, d]
        for j in range(N + 1):
            for d in range(n):
                Bn[b, j, d] = Bx[b, j, d]
        BG[b, 0] = Bg[b, 0]
        BG[b, 1] = Bg[b, 1]
    sign = -1.0 if (n * (N - 1)) % 2 else 1.0      # the x_0 columns moved behind x_{N-1}
    for j in range(1, N):
        P = PAN[j]
        for c in range(n):
            for d in range(n):
                P[c, d] = Cc[c, d]
                P[c, n + d] = C0[c, d]
                P[c, 2 * n + d] = 0.0
                P[n + c, d] = WA[j, q + c, d]
                P[n + c, n + d] = 0.0
                P[n + c, 2 * n + d] = 0.0
            P[n + c, 2 * n + c] = 1.0
            P[c, 3 * n] = Cg[c, 0]
            P[c, 3 * n + 1] = Cg[c, 1]
            P[n + c, 3 * n] = WA[j, q + c, n]
            P[n + c, 3 * n + 1] = WA[j, q + c, n + 1]
        st, sg = _pivot_eliminate(P, n, PPIV[j])
        if st:
            return 1, PAN, PPIV, LB, C0, PPIV[0], 0.0
        sign *= sg
        # border rows: eliminate x_j with the pivot rows (U11, U12)
        for b in range(2):
            for k in range(n):
                v = Bn[b, j, k]
                for i in range(k):
                    v -= LB[j, b, i] * P[i, k]
                LB[j, b, k] = v / P[k, k]
            for i in range(n):
                l = LB[j, b, i]
                if l != 0.0:
                    for d in range(n):
                        B0[b, d] -= l * P[i, n + d]
                        Bn[b, j + 1, d] -= l * P[i, 2 * n + d]
                    BG[b, 0] -= l * P[i, 3 * n]
                    BG[b, 1] -= l * P[i, 3 * n + 1]
        for c in range(n):
            for d in range(n):
                C0[c, d] = P[n + c, n + d]
                Cc[c, d] = P[n + c, 2 * n + d]
            Cg[c, 0] = P[n + c, 3 * n]
            Cg[c, 1] = P[n + c, 3 * n + 1]
    # the final system in [x_0 | x_N | T p]: carried rows, periodicity, borders
    nf = n2 + 2
    FLU = np.zeros((nf, nf))
    for c in range(n):
        for d in range(n):
            FLU[c, d] = C0[c, d]
            FLU[c, n + d] = Cc[c, d]
        FLU[c, n2] = Cg[c, 0]
        FLU[c, n2 + 1] = Cg[c, 1]
        FLU[n + c, c] = -1.0
        FLU[n + c, n + c] = 1.0
    for b in range(2):
        for d in range(n):
            FLU[n2 + b, d] = B0[b, d]
            FLU[n2 + b, n + d] = Bn[b, N, d]
        FLU[n2 + b, n2] = BG[b, 0]
        FLU[n2 + b, n2 + 1] = BG[b, 1]
    FPIV = np.empty(nf, np.int64)
    st, s = _lu(FLU, FPIV)
    if st != 0:
        return 1, PAN, PPIV, LB, FLU, FPIV, 0.0
    return 0, PAN, PPIV, LB, FLU, FPIV, sign * s


@_jit
def _solve_reduced(PAN, PPIV, LB, FLU, FPIV, red, N, n):
    """Solve the reduced system from :func:`_reduce`'s factors; ``red`` in the reduced
    matrix's row order (interval rows, periodicity, borders) -> solution in its column order
    ``[x_0 .. x_N, T, p]``."""
    n2 = 2 * n
    K = (N + 1) * n + 2
    nb = K - 2
    W = np.empty((max(N, 1), n2))
    cr = np.empty(n)
    for c in range(n):
        cr[c] = red[c]
    b0 = red[nb]
    b1 = red[nb + 1]
    for j in range(1, N):
        P = PAN[j]
        wj = W[j]
        for c in range(n):
            wj[c] = cr[c]
            wj[n + c] = red[j * n + c]
        _interchange(wj, PPIV[j], n)   # the row interchanges (whole rows, as in _lu), then L
        for k in range(n):
            v = wj[k]
            if v != 0.0:
                for i in range(k + 1, n2):
                    wj[i] -= P[i, k] * v
        for k in range(n):
            b0 -= LB[j, 0, k] * wj[k]
            b1 -= LB[j, 1, k] * wj[k]
        for c in range(n):
            cr[c] = wj[n + c]
    f = np.empty(n2 + 2)
    for c in range(n):
        f[c] = cr[c]
        f[n + c] = red[N * n + c]
    f[n2] = b0
    f[n2 + 1] = b1
    _lu_solve_vec(FLU, FPIV, f)
    out = np.empty(K)
    for d in range(n):
        out[d] = f[d]
        out[N * n + d] = f[n + d]
    out[nb] = f[n2]
    out[nb + 1] = f[n2 + 1]
    for j in range(N - 1, 0, -1):
        P = PAN[j]
        wj = W[j]
        for k in range(n - 1, -1, -1):
            v = wj[k]
            for c in range(k + 1, n):
                v -= P[k, c] * out[j * n + c]
            for d in range(n):
                v -= P[k, n + d] * out[d] + P[k, 2 * n + d] * out[(j + 1) * n + d]
            v -= P[k, 3 * n] * out[nb] + P[k, 3 * n + 1] * out[nb + 1]
            out[j * n + k] = v / P[k, k]
    return out


@_jit
def _yc(WA, use_rc, N, m, n):
    mn = m * n
    yc = np.zeros((N, mn))
    if use_rc:
        for j in range(N):
            for r_ in range(mn):
                yc[j, r_] = WA[j, r_, n + 2]
    return yc


@_jit
def condense_struct(A, dT, dp, rc, use_rc, cphase, row, N, m, n, growth_max):
    """Per-interval elimination and the structured reduction (:func:`_reduce`).

    Returns ``(status, LU, piv, WA, yc, cI, rI, PAN, PPIV, LB, FLU, FPIV, sign)``; ``sign``
    that of det(interval blocks) det(reduced matrix).
    """
    st, LU, piv, WA, cI, rI, Bx, Bg, sign_air = _eliminate(
        A, dT, dp, rc, use_rc, cphase, row, N, m, n, growth_max)
    if st == 0:
        st, PAN, PPIV, LB, FLU, FPIV, sr = _reduce(WA, Bx, Bg, N, m, n)
    else:
        st, PAN, PPIV, LB, FLU, FPIV, sr = st, np.empty((0, 0, 0)), piv, Bx, cI, piv[0], 0.0
    return (st, LU, piv, WA, _yc(WA, use_rc, N, m, n), cI, rI, PAN, PPIV, LB, FLU, FPIV,
            sign_air * sr)


@_jit
def _interval_rhs(LU, piv, WA, cI, rI, yc, rc_known, rhs, N, m, n):
    """Interval solves of a right-hand side and its reduced right-hand side -> (y, red)."""
    mn = m * n
    q = mn - n
    K = (N + 1) * n + 2
    nb = K - 2
    nc = N * mn
    y = np.zeros((N, mn))
    reuse = rc_known.shape[0] == nc
    if reuse:
        for i in range(nc):
            if rhs[i] != rc_known[i]:
                reuse = False
                break
    if reuse:
        for j in range(N):
            for r_ in range(mn):
                y[j, r_] = yc[j, r_]
    else:
        anynz = False
        for i in range(nc):
            if rhs[i] != 0.0:
                anynz = True
                break
        if anynz:
            for j in range(N):
                for r_ in range(mn):
                    y[j, r_] = rhs[j * mn + r_]
                _lu_solve_vec(LU[j], piv[j], y[j])
    red = np.empty(K)
    s0 = 0.0
    s1 = 0.0
    for j in range(N):
        for c in range(n):
            red[j * n + c] = y[j, q + c]
        for t in range(q):
            s0 += cI[j, t] * y[j, t]
            s1 += rI[j, t] * y[j, t]
    for c in range(n):
        red[N * n + c] = rhs[nc + c]
    red[nb] = rhs[nc + n] - s0
    red[nb + 1] = rhs[nc + n + 1] - s1
    return y, red


@_jit
def _back_substitute(WA, y, red, N, m, n):
    """Interior nodes from the mesh-point values and ``(T, p)`` -> the full solution."""
    mn = m * n
    q = mn - n
    nb = (N + 1) * n
    T = red[nb]
    p = red[nb + 1]
    z = np.empty((N * m + 1) * n + 2)
    for j in range(N):
        for d in range(n):
            z[j * mn + d] = red[j * n + d]
        for t in range(q):
            v = y[j, t] - WA[j, t, n] * T - WA[j, t, n + 1] * p
            for d in range(n):
                v -= WA[j, t, d] * red[j * n + d]
            z[j * mn + n + t] = v
    for d in range(n):
        z[N * mn + d] = red[N * n + d]
    z[N * mn + n] = T
    z[N * mn + n + 1] = p
    return z


@_jit
def struct_solve(LU, piv, WA, cI, rI, yc, rc_known, rhs, PAN, PPIV, LB, FLU, FPIV, N, m, n):
    """Solution of the full bordered system from :func:`condense_struct`'s factors."""
    y, red = _interval_rhs(LU, piv, WA, cI, rI, yc, rc_known, rhs, N, m, n)
    sol = _solve_reduced(PAN, PPIV, LB, FLU, FPIV, red, N, n)
    return _back_substitute(WA, y, sol, N, m, n)


# ------------------------------------------------------------------ Floquet multipliers
@_jit
def _cond2(C):
    """2-norm condition number, inf where not finite or singular (as floquet._conds), from the
    singular values by one-sided Jacobi rotations (Hestenes; relative accuracy, small n)."""
    n = C.shape[0]
    for v in C.ravel():
        if not np.isfinite(v):
            return np.inf
    big = 0.0
    for v in C.ravel():
        big = max(big, abs(v))
    if big == 0.0:
        return np.inf
    U = C / big            # the condition number is scale-free; no overflow in the sums below
    for sweep in range(60):
        off = 0.0
        for i in range(n - 1):
            for j in range(i + 1, n):
                a = 0.0
                b = 0.0
                g = 0.0
                for k in range(n):
                    a += U[k, i] * U[k, i]
                    b += U[k, j] * U[k, j]
                    g += U[k, i] * U[k, j]
                ab = np.sqrt(a) * np.sqrt(b)
                if g == 0.0 or abs(g) <= 1e-15 * ab:
                    continue
                off = max(off, abs(g) / ab)
                zeta = (b - a) / (2.0 * g)
                t = (1.0 if zeta >= 0.0 else -1.0) / (abs(zeta) + np.sqrt(1.0 + zeta * zeta))
                cs = 1.0 / np.sqrt(1.0 + t * t)
                sn = cs * t
                for k in range(n):
                    ui = U[k, i]
                    uj = U[k, j]
                    U[k, i] = cs * ui - sn * uj
                    U[k, j] = sn * ui + cs * uj
        if off <= 1e-15:
            break
    smax = 0.0
    smin = np.inf
    for i in range(n):
        sv = 0.0
        for k in range(n):
            sv += U[k, i] * U[k, i]
        sv = np.sqrt(sv)
        smax = max(smax, sv)
        smin = min(smin, sv)
    if not (smin > 0.0):
        return np.inf
    c = smax / smin
    return c if c >= 0.0 else np.inf


@_jit
def _mm_into(out, A, B):
    """out = A @ B for small square matrices (plain loops: no BLAS binding or array
    assignment machinery to compile); ``out`` must not overlap ``A`` or ``B``."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.0
        for k in range(n):
            a = A[i, k]
            for j in range(n):
                out[i, j] += a * B[k, j]


@_jit
def _copy_into(out, A):
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = A[i, j]


@_jit
def _monodromy(P):
    """floquet.monodromy: pairwise products, the later interval on the left."""
    N, n, _ = P.shape
    Q = np.empty((N, n, n))
    for g in range(N):
        _copy_into(Q[g], P[g])
    tmp = np.empty((n, n))
    k = N
    while k > 1:
        h = k // 2
        for i in range(h):
            _mm_into(tmp, Q[2 * i + 1], Q[2 * i])
            _copy_into(Q[i], tmp)
        if k % 2:
            _copy_into(Q[h], Q[k - 1])
            k = h + 1
        else:
            k = h
    M = np.empty((n, n))
    _copy_into(M, Q[0])
    return M


@_jit
def floquet_groups(P, cond_max):
    """Products of consecutive transfer matrices kept while their condition number stays
    below ``cond_max`` (floquet._grouped_products, one interval at a time) -> (G, n, n)."""
    N, n, _ = P.shape
    M = _monodromy(P)
    if _cond2(M) <= cond_max:
        out = np.empty((1, n, n))
        _copy_into(out[0], M)
        return out
    groups = np.empty((N, n, n))
    G = 0
    Q = np.empty((n, n))
    C = np.empty((n, n))
    _copy_into(Q, P[0])
    for j in range(1, N):
        _mm_into(C, P[j], Q)
        if _cond2(C) > cond_max:
            _copy_into(groups[G], Q)
            G += 1
            _copy_into(Q, P[j])
        else:
            _copy_into(Q, C)
    _copy_into(groups[G], Q)
    G += 1
    out = np.empty((G, n, n))
    for g in range(G):
        _copy_into(out[g], groups[g])
    return out


@_jit
def cluster_roots(lam, G, n):
    """floquet._cluster_roots: the n multipliers from the n*G eigenvalues of the lifted
    problem (G-th roots of each), grouped by distance in (log|mu|, arg mu)."""
    k = lam.size
    lr = np.empty(k)
    li = np.empty(k)
    for i in range(k):
        z = lam[i]
        if abs(z) < 1e-300:
            z = 1e-300 + 0j
        lz = np.log(z)
        lr[i] = G * lz.real
        li[i] = G * lz.imag
    free = np.ones(k, np.bool_)
    out = np.empty(n, np.complex128)
    dist = np.empty(k)
    for r in range(n):
        s = 0
        while not free[s]:
            s += 1
        for i in range(k):
            if free[i]:
                da = li[i] - li[s]
                dist[i] = abs(lr[i] - lr[s]) + abs(np.arctan2(np.sin(da), np.cos(da)))
            else:
                dist[i] = np.inf
        members = np.argsort(dist, kind="mergesort")[:G]
        re = 0.0
        im = 0.0
        for i in members:
            free[i] = False
            re += lr[i]
            da = li[i] - li[s]
            im += np.arctan2(np.sin(da), np.cos(da))
        out[r] = np.exp((re / G) + 1j * (li[s] + im / G))
    return out


# ------------------------------------------------------------------ orbit summaries
@_jit
def orbit_extrema(mesh, Xn, coef, m, k):
    """Max and min of each state over the orbit (periodic._extrema): the piecewise polynomial
    at ``k`` equally spaced times (basis values by Horner's scheme on ``coef``), the extreme
    samples refined by a parabola through their neighbours."""
    N = mesh.shape[0] - 1
    n = Xn.shape[1]
    X = np.zeros((k, n))
    L = np.empty(m + 1)
    j = 0
    for q in range(k):
        tau = q / k
        while j < N - 1 and mesh[j + 1] <= tau:
            j += 1
        h = mesh[j + 1] - mesh[j]
        s = (tau - mesh[j]) / h
        for i in range(m + 1):
            v = coef[0, i]
            for c in range(1, coef.shape[0]):
                v = v * s + coef[c, i]
            L[i] = v
        for c in range(n):
            acc = 0.0
            for i in range(m + 1):
                acc += L[i] * Xn[j * m + i, c]
            X[q, c] = acc
    mx = np.empty(n)
    mn = np.empty(n)
    for c in range(n):
        for side in range(2):
            sgn = 1.0 if side == 0 else -1.0
            ib = 0
            best = sgn * X[0, c]
            for q in range(1, k):
                v = sgn * X[q, c]
                if v > best:
                    best = v
                    ib = q
            y0 = best
            ym = sgn * X[(ib - 1) % k, c]
            yp = sgn * X[(ib + 1) % k, c]
            den = yp - 2 * y0 + ym
            corr = (yp - ym) ** 2 / (8.0 * den) if den < 0 else 0.0
            if side == 0:
                mx[c] = y0 - corr
            else:
                mn[c] = -(y0 - corr)
    return mx, mn


# ------------------------------------------------------------------ difference Jacobian
@_jit
def fd_points(X, rel):
    """The states of a central-difference Jacobian (collocation.ODEFunction.jacobian): for
    every point ``X[:, i]`` and direction ``d`` the points ``X +- h e_d``,
    ``h = rel * max(1, |X|)``, as columns ``[plus (d, i) | minus (d, i)]`` -> (n, 2 n k), h."""
    n, k = X.shape
    h = np.empty((n, k))
    out = np.empty((n, 2 * n * k))
    for c in range(n):
        for i in range(k):
            h[c, i] = rel * max(1.0, abs(X[c, i]))
    for c in range(n):
        for d in range(n):
            for i in range(k):
                col = d * k + i
                v = X[c, i]
                if c == d:
                    out[c, col] = v + h[d, i]
                    out[c, n * k + col] = v - h[d, i]
                else:
                    out[c, col] = v + 0.0
                    out[c, n * k + col] = v - 0.0
    return out, h


@_jit
def fd_jacobian(F2, h):
    """``J[i, c, d] = (F+[c, (d, i)] - F-[c, (d, i)]) / (2 h[d, i])`` from :func:`fd_points`."""
    n, k = h.shape
    J = np.empty((k, n, n))
    for c in range(n):
        for d in range(n):
            for i in range(k):
                col = d * k + i
                J[i, c, d] = (F2[c, col] - F2[c, n * k + col]) / (2.0 * h[d, i])
    return J


@_jit
def floquet_pencil(P):
    """floquet._pencil: the chain ``x_{j+1} = P_j x_j`` reduced to ``A x_0 + B x_N = 0`` by
    Householder reflections (one block row at a time) -> (A, B), rows scaled to max 1."""
    N, n, _ = P.shape
    W = np.zeros((2 * n, 3 * n))
    A = np.empty((n, n))
    B = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            A[i, j] = P[0, i, j]
            B[i, j] = 0.0
        B[i, i] = -1.0
    v = np.empty(2 * n)
    for k in range(1, N):
        # rows [A, B, 0] and [0, P_k, -I] in (x_0, x_k, x_{k+1})
        for i in range(n):
            for j in range(n):
                W[i, j] = A[i, j]
                W[i, n + j] = B[i, j]
                W[i, 2 * n + j] = 0.0
                W[n + i, j] = 0.0
                W[n + i, n + j] = P[k, i, j]
                W[n + i, 2 * n + j] = 0.0
            W[n + i, 2 * n + i] = -1.0
        # triangularise the x_k columns: the last n rows are then free of x_k
        for c in range(n):
            col = n + c
            norm = 0.0
            for r in range(c, 2 * n):
                norm += W[r, col] * W[r, col]
            norm = math.sqrt(norm)
            if norm == 0.0:
                continue
            alpha = -norm if W[c, col] >= 0.0 else norm
            vnorm2 = 0.0
            for r in range(c, 2 * n):
                v[r] = W[r, col]
            v[c] -= alpha
            for r in range(c, 2 * n):
                vnorm2 += v[r] * v[r]
            if vnorm2 == 0.0:
                continue
            for j in range(3 * n):
                s = 0.0
                for r in range(c, 2 * n):
                    s += v[r] * W[r, j]
                s *= 2.0 / vnorm2
                for r in range(c, 2 * n):
                    W[r, j] -= s * v[r]
        for i in range(n):
            big = 0.0
            for j in range(n):
                big = max(big, abs(W[n + i, j]), abs(W[n + i, 2 * n + j]))
            sc = 1.0 / big if big > 0.0 else 1.0
            for j in range(n):
                A[i, j] = W[n + i, j] * sc
                B[i, j] = W[n + i, 2 * n + j] * sc
    return A, B
