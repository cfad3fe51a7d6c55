"""The numba kernel of :mod:`b1ctrl.interp` (imported on the first array evaluation: importing
numba costs most of a second, which a scalar-only caller such as a trim never pays)."""
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True)
def horner_columns(xi, x, c, a):
    """Every trailing column of a piecewise polynomial at the points ``a``.

    ``xi`` the interior breakpoints, ``x`` all breakpoints, ``c`` (k + 1, m, T) the power-basis
    coefficients (highest power first), ``a`` (N,) -> (N, T). The piece is the one
    ``numpy.searchsorted(xi, a, side="right")`` picks and Horner's rule runs in numpy's order
    (multiply, then add), so the values equal :meth:`PiecewisePolynomial._array_numpy`'s to the
    last bit; the gather of coefficient rows that the numpy path makes (the cost there) is not
    needed.
    """
    n_pts = a.shape[0]
    n_col = c.shape[2]
    k1 = c.shape[0]
    m = xi.shape[0]
    out = np.empty((n_pts, n_col))
    for p in range(n_pts):
        v = a[p]
        lo = 0
        hi = m
        while lo < hi:              # first interior breakpoint > v (NaN: past the end, as numpy)
            mid = (lo + hi) // 2
            if v < xi[mid]:
                hi = mid
            else:
                lo = mid + 1
        dx = v - x[lo]
        for t in range(n_col):
            s = c[0, lo, t]
            for j in range(1, k1):
                s = s * dx + c[j, lo, t]
            out[p, t] = s
    return out
