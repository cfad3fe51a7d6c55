"""The aircraft right-hand side (Eqs. 1-6) and its one-point Jacobian as numba functions.

:meth:`Aircraft.rhs_point` in a form a compiled loop can call: the model's constants and its
spline table are packed into arrays by :func:`point_params` (built per run: stiffness studies
change the modal frequencies in place), and :func:`aircraft_rhs` evaluates the same regrouped
equations. tests/test_simulation_compiled.py checks both agree to rounding.
:func:`aircraft_jacobian` is :meth:`Aircraft.jacobian_point`'s kernel (equilibrium branches and
two-parameter curves take one Jacobian per point; tests/test_fast_paths.py checks it).
"""
from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["point_params", "packed_table", "plant_scalars", "aircraft_rhs", "table_params", "table_values",
           "table_values_slopes", "aircraft_jacobian"]

_jit = njit(cache=True, nogil=True)


def table_params(pp, lo=None, hi=None, v_lo=None, v_hi=None, s_lo=None, s_hi=None):
    """A :class:`b1ctrl.interp.PiecewisePolynomial` as arrays for :func:`table_values`.

    Parameters
    ----------
    pp : PiecewisePolynomial
        The pieces (power basis, highest power first).
    lo, hi : float, optional
        Outside ``[lo, hi]`` the value is continued: by the tangent line ``v + (a - end) s``
        when ``v_lo, s_lo`` (``v_hi, s_hi``) are given, else held at the end value (clipping).

    Returns
    -------
    tuple
        ``(xi, x, cT, ends)``: interior breakpoints, breakpoints, coefficients (m, T, k + 1), and
        ``ends`` (5, T) rows ``[lo, hi] broadcast, v_lo, s_lo, v_hi, s_hi`` (slopes zero: clipping).
    """
    T = pp._cT.shape[1]
    x = np.ascontiguousarray(pp.x, dtype=float)
    lo = float(x[0]) if lo is None else float(lo)
    hi = float(x[-1]) if hi is None else float(hi)
    ends = np.zeros((5, T))
    ends[0, 0], ends[0, 1] = lo, hi
    ends[1] = pp(lo) if v_lo is None else np.asarray(v_lo, dtype=float).ravel()
    ends[3] = pp(hi) if v_hi is None else np.asarray(v_hi, dtype=float).ravel()
    if s_lo is not None:
        ends[2] = np.asarray(s_lo, dtype=float).ravel()
    if s_hi is not None:
        ends[4] = np.asarray(s_hi, dtype=float).ravel()
    return (np.ascontiguousarray(pp._xi, dtype=float), x, np.ascontiguousarray(pp._cT, dtype=float), ends)


@_jit
def table_values(a, tab, out):
    """Values of a packed piecewise polynomial at ``a`` into ``out`` (T,) (continued outside its ends)."""
    xi, x, cT, ends = tab
    lo = ends[0, 0]
    hi = ends[0, 1]
    T = out.size
    if a < lo:
        for j in range(T):
            out[j] = ends[1, j] + (a - lo) * ends[2, j]
        return
    if a > hi:
        for j in range(T):
            out[j] = ends[3, j] + (a - hi) * ends[4, j]
        return
    i = np.searchsorted(xi, a, side="right")
    dx = a - x[i]
    nc = cT.shape[2]
    for j in range(T):
        v = cT[i, j, 0]
        for p in range(1, nc):
            v = v * dx + cT[i, j, p]
        out[j] = v


def point_params(ac):
    """Pack an :class:`b1ctrl.aircraft.Aircraft` for :func:`aircraft_rhs`.

    Returns
    -------
    tuple or None
        ``(table, M, scalars, modal)``; None for a model with extrapolation off (its range check
        raises, which the compiled loop cannot).
    """
    if not ac.extrapolate:
        return None
    table = packed_table(ac)
    if ac.flexible:
        M = np.array(ac._M_point, dtype=float)
        modal = np.vstack([ac.omega, ac.zeta, ac.s_eta, ac._g_adot]).astype(float)
    else:
        M = np.zeros((2, 5))
        modal = np.zeros((4, 0))
    return (table, np.ascontiguousarray(M), plant_scalars(ac), np.ascontiguousarray(modal))


def packed_table(ac):
    """The aircraft's rigid-coefficient table for :func:`table_values` (continued by its end
    tangents, as :class:`~b1ctrl.aircraft.model._NaturalSplineTable`)."""
    tbl = ac.table
    return table_params(tbl._pp, tbl.a0, tbl.a1, v_lo=tbl.v_lo, v_hi=tbl.v_hi, s_lo=tbl.s_lo, s_hi=tbl.s_hi)


def plant_scalars(ac):
    """``[chat, kz, km, M_T / Iyy]`` (s, 1/s, 1/s^2, 1/s^2) of :func:`aircraft_rhs` and
    :func:`aircraft_jacobian`."""
    return np.array([ac.chat, ac.kz, ac.km, ac.M_T / ac.Iyy])


@_jit
def aircraft_rhs(x, u0, u1, prm, v, out):
    """Eqs. (1)-(6) at one point: ``out[:n_plant]`` from state ``x`` and surfaces ``u0, u1`` (rad).

    ``v`` is a work array of the table's width (10).
    """
    table, M0, sc, modal = prm
    chat, kz, km, mt = sc[0], sc[1], sc[2], sc[3]
    a = x[0]
    table_values(a, table, v)
    nm = modal.shape[1]
    basis0 = 1.0
    basis4 = chat * x[1]
    y0 = 0.0
    y1 = 0.0
    for r in range(2):
        acc = (v[5 * r] * basis0 + v[5 * r + 1] * a + v[5 * r + 2] * u0 + v[5 * r + 3] * u1
               + v[5 * r + 4] * basis4)
        for j in range(2 * nm):
            acc += M0[r, 5 + j] * x[2 + j]
        if r == 0:
            y0 = acc
        else:
            y1 = acc
    adot = x[1] + kz * y0
    out[0] = adot
    out[1] = km * y1 + mt
    for i in range(nm):
        r = 2 + i
        acc = M0[r, 0] * basis0 + M0[r, 1] * a + M0[r, 2] * u0 + M0[r, 3] * u1 + M0[r, 4] * basis4
        for j in range(2 * nm):
            acc += M0[r, 5 + j] * x[2 + j]
        w = modal[0, i]
        out[2 + i] = x[2 + nm + i]
        out[2 + nm + i] = (modal[2, i] * (acc + modal[3, i] * adot) - 2.0 * modal[1, i] * w * x[2 + nm + i]
                           - w * w * x[2 + i])


@_jit
def table_values_slopes(a, tab, v, d):
    """Values (:func:`table_values`) and alpha-derivatives of a packed piecewise polynomial at ``a``
    into ``v``, ``d`` (T,); outside its ends the slopes of the end tangents."""
    table_values(a, tab, v)
    xi, x, cT, ends = tab
    if a < ends[0, 0] or a > ends[0, 1]:
        row = 2 if a < ends[0, 0] else 4
        for j in range(d.size):
            d[j] = ends[row, j]
        return
    i = np.searchsorted(xi, a, side="right")
    dx = a - x[i]
    nc = cT.shape[2]
    for j in range(d.size):
        der = 0.0
        for p in range(nc - 1):
            der = der * dx + (nc - 1 - p) * cT[i, j, p]
        d[j] = der


@_jit
def aircraft_jacobian(x, u0, u1, table, A0, B0, sc, coupling, omega, zeta, v, d, A, B):
    """``A = df/dx`` (n, n) and ``B = df/du`` (n, 2) of Eqs. (1)-(6) at one point into ``A``, ``B``
    (:meth:`Aircraft.jacobian_point`: the alpha-independent template ``A0``, ``B0`` with the
    alpha-dependent entries and the modal frequencies filled in).

    ``sc`` is :func:`plant_scalars`, ``coupling`` d(eta_ddot)/d(alpha_dot) per mode, ``v``, ``d``
    work arrays of the table's width (10).
    """
    chat, kz, km = sc[0], sc[1], sc[2]
    a = x[0]
    q = x[1]
    table_values_slopes(a, table, v, d)
    A[:, :] = A0
    B[:, :] = B0
    dcz = d[0] + d[1] * a + v[1] + d[2] * u0 + d[3] * u1 + chat * d[4] * q
    dcm = d[5] + d[6] * a + v[6] + d[7] * u0 + d[8] * u1 + chat * d[9] * q
    A[0, 0] = kz * dcz
    A[0, 1] = 1.0 + kz * chat * v[4]
    A[1, 0] = km * dcm
    A[1, 1] = km * chat * v[9]
    B[0, 0] = kz * v[2]
    B[0, 1] = kz * v[3]
    B[1, 0] = km * v[7]
    B[1, 1] = km * v[8]
    nm = omega.size
    for i in range(nm):
        r = 2 + nm + i
        c = coupling[i]
        A[r, 0] += c * A[0, 0]
        A[r, 1] += c * A[0, 1]
        A[r, 2 + i] -= omega[i] ** 2
        A[r, r] -= 2.0 * zeta[i] * omega[i]
        B[r, 0] += c * B[0, 0]
        B[r, 1] += c * B[0, 1]
