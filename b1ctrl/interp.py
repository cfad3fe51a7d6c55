"""Fast evaluation of piecewise polynomials (aerodynamic tables, gain schedules).

scipy's ``PPoly.__call__`` costs about 13 microseconds per call on a one-point argument (argument
conversion, device checks, a generic C loop), and the closed-loop right-hand side calls four such
interpolants per evaluation; a time simulation makes millions of single-point calls. This module
evaluates the same polynomial pieces with ``bisect`` on a Python list of breakpoints for scalar
arguments and ``numpy.searchsorted`` plus Horner's rule on all trailing columns at once for
arrays. Values are those of the scipy object on ``[x[0], x[-1]]`` to rounding; outside, the caller
decides (clipping, tangent continuation), since every user here clips or extends explicitly.
"""
from __future__ import annotations

import bisect
import math

import numpy as np

__all__ = ["PiecewisePolynomial"]

#: Arrays of at least this many points are evaluated by the compiled kernel (numba, when
#: installed and not switched off by ``B1CTRL_NUMBA=0``): numpy's gather of one coefficient row
#: per point and column is the cost of the array path on the collocation meshes (e.g. 960
#: points x 10 columns: 375 us in numpy); below this size the call overheads are comparable.
_COMPILED_MIN_POINTS = 8

_KERNEL = []


def _kernel():
    """:func:`b1ctrl._interp_nb.horner_columns`, or None without numba (imported once)."""
    if not _KERNEL:
        import importlib.util
        import os

        # the switch of b1ctrl.continuation._kernels.AVAILABLE, written again: the engine imports
        # nothing of b1ctrl but its errors, and this base module nothing above it
        use = (os.environ.get("B1CTRL_NUMBA", "1").strip().lower() not in ("0", "false", "no", "off")
               and importlib.util.find_spec("numba") is not None)
        if use:
            from b1ctrl._interp_nb import horner_columns
            _KERNEL.append(horner_columns)
        else:
            _KERNEL.append(None)
    return _KERNEL[0]


class PiecewisePolynomial:
    """Piecewise polynomial in the power basis, evaluated fast for scalars and 1-D arrays.

    Parameters
    ----------
    spline : scipy PPoly-like or BSpline
        Anything with breakpoints ``x`` (m + 1,) and coefficients ``c`` (k + 1, m, ...) in
        scipy's ``PPoly`` layout (``CubicSpline``, ``PchipInterpolator``), or a ``BSpline``
        (converted to the power basis piece by piece).

    Notes
    -----
    Arguments are clamped to the first and last piece: inside ``[x[0], x[-1]]`` the result equals
    scipy's; outside it is the end polynomial continued, as scipy's ``extrapolate=True``.
    """

    def __init__(self, spline):
        from scipy.interpolate import BSpline

        if isinstance(spline, BSpline):
            # PPoly.from_spline handles one column only: take the Taylor coefficients at the left
            # end of every piece (BSpline evaluates right-continuously at a knot)
            k = spline.k
            t = spline.t
            x = np.unique(t[k:t.size - k])
            c = np.stack([spline(x[:-1], nu=k - j) / math.factorial(k - j) for j in range(k + 1)])
        else:
            x = np.asarray(spline.x, dtype=float)
            c = np.asarray(spline.c, dtype=float)
        self.trailing = c.shape[2:]
        self.x = x
        self._xl = x.tolist()
        # searching the interior breakpoints gives the piece index 0..m-1 directly, clamped at
        # both ends without a clip (np.clip alone costs more than the whole evaluation)
        self._xi = np.ascontiguousarray(x[1:-1])
        self._xil = self._xi.tolist()
        # (k + 1, m, T): every trailing column evaluated by one Horner pass
        self._c = np.ascontiguousarray(c.reshape(c.shape[0], c.shape[1], -1))
        k = c.shape[0] - 1
        if k >= 1:
            powers = np.arange(k, 0, -1, dtype=float)[:, None, None]
            self._dc = np.ascontiguousarray(self._c[:-1] * powers)
        else:
            self._dc = np.zeros((1,) + self._c.shape[1:])
        # per piece (m, T, k + 1) for the scalar path; powers highest first, as scipy's layout
        self._cT = np.ascontiguousarray(np.moveaxis(self._c, 0, -1))
        self._dcT = np.ascontiguousarray(np.moveaxis(self._dc, 0, -1))
        self._pow = list(range(self._c.shape[0] - 1, -1, -1))
        self._dpow = list(range(self._dc.shape[0] - 1, -1, -1))

    def _scalar(self, a, nu):
        i = bisect.bisect_right(self._xil, a)
        dx = a - self._xl[i]
        # one matrix-vector product with the powers of dx instead of a Horner loop of array ops
        if nu == 0:
            return (self._cT[i] @ [dx ** j for j in self._pow]).reshape(self.trailing)
        return (self._dcT[i] @ [dx ** j for j in self._dpow]).reshape(self.trailing)

    def _array(self, a, c):
        if a.size >= _COMPILED_MIN_POINTS:
            k = _kernel()
            if k is not None:
                return k(self._xi, self.x, c, a).reshape(a.shape + self.trailing)
        return self._array_numpy(a, c)

    def _array_numpy(self, a, c):
        i = np.searchsorted(self._xi, a, side="right")
        dx = (a - self.x[i])[:, None]
        cc = c[:, i]
        v = cc[0].copy()
        for j in range(1, cc.shape[0]):
            v *= dx
            v += cc[j]
        return v.reshape(a.shape + self.trailing)

    def __call__(self, a, nu=0):
        """Value (``nu=0``) or first derivative (``nu=1``) at ``a``.

        Parameters
        ----------
        a : float or array_like, shape (N,)
            Abscissa, in the unit of the breakpoints.
        nu : {0, 1}
            Derivative order.

        Returns
        -------
        ndarray
            Shape ``trailing`` for a scalar ``a``, else ``(N,) + trailing``.
        """
        if nu not in (0, 1):
            raise ValueError("nu must be 0 or 1")
        if isinstance(a, float) or (isinstance(a, np.ndarray) and a.ndim == 0) or isinstance(a, (int, np.floating)):
            return self._scalar(float(a), nu)
        a = np.asarray(a, dtype=float)
        c = self._c if nu == 0 else self._dc
        if a.shape == (1,):
            return self._scalar(float(a[0]), nu)[None]
        if a.ndim != 1:
            return self._array(a.ravel(), c).reshape(a.shape + self.trailing)
        return self._array(a, c)
