"""Shared pieces of the continuation engine: status codes, errors, argument checks.

The engine is generic: nothing in :mod:`b1ctrl.continuation` knows about aircraft.
"""
from __future__ import annotations

import enum

import numpy as np

from b1ctrl.errors import B1ctrlError

__all__ = ["Status", "ContinuationError", "fd_jacobian", "broadcasts"]


class ContinuationError(B1ctrlError, ValueError):
    """Bad arguments to a continuation routine (wrong shapes, non-finite f, no equilibrium near x0).

    Part of the package's one error family (:class:`b1ctrl.errors.B1ctrlError`); still a
    ``ValueError`` for callers that catch that.
    """


class Status(str, enum.Enum):
    """Why a branch ended. The value is a short human-readable phrase."""

    RANGE_LEFT = "range left"
    STEP_COLLAPSED = "step collapsed"
    NEWTON_DIVERGED = "Newton diverged"
    MESH_TOO_COARSE = "mesh too coarse"
    POINT_LIMIT = "point limit"
    LOOP_CLOSED = "branch closed on itself"
    PERIOD_LIMIT = "period limit (homoclinic approach)"
    HOMOCLINIC = "homoclinic orbit (period growing at a fixed parameter)"
    HOPF_REACHED = "reached a Hopf point (amplitude collapsed)"
    TERMINAL_EVENT = "terminal event"
    CUSP = "cusp of cycles"

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.value


def fd_jacobian(f, x, p, fx=None, rel_step=1e-7):
    """Forward-difference Jacobian of ``f(x, p)`` with respect to ``x``.

    Parameters
    ----------
    f : callable
        ``f(x, p) -> ndarray (n,)``.
    x : ndarray, shape (n,)
    p : float
    fx : ndarray, optional
        ``f(x, p)`` if already known.
    rel_step : float
        Relative step; the absolute step is ``rel_step * max(1, |x_j|)``.

    Returns
    -------
    J : ndarray, shape (n, n)
    """
    x = np.asarray(x, dtype=float)
    if fx is None:
        fx = np.asarray(f(x, p), dtype=float)
    n = x.size
    J = np.empty((fx.size, n))
    for j in range(n):
        h = rel_step * max(1.0, abs(x[j]))
        xp = x.copy()
        xp[j] += h
        J[:, j] = (np.asarray(f(xp, p), dtype=float) - fx) / h
    return J


def broadcasts(f, X, args, n):
    """Whether ``f(X, *args)`` on a block of states ``X`` (n, k) gives the point-wise values.

    Called once per problem on a few columns of a real evaluation block, so that a user ``f``
    written with array operations is evaluated for all collocation points (or finite-difference
    columns) in one call without the user declaring it. The block has ``k != n`` columns, so an
    ``f`` that would mix up the two axes fails loudly here instead of silently later. Any
    exception, a wrong shape or values different from point-wise calls means "no"; the caller
    then falls back silently to point-wise calls.

    Parameters
    ----------
    f : callable
        ``f(x, *args)``.
    X : ndarray (n, k)
        Sample states; up to ``n + 1`` (at least 2) distinct columns are used.
    args : tuple
        The remaining arguments (parameters).
    n : int
        State dimension.

    Returns
    -------
    bool
    """
    k = min(X.shape[1], n + 1)
    if k < 2 or k == n:
        return False
    B = np.array(X[:, :k], dtype=float)
    try:
        with np.errstate(all="ignore"):
            Fb = np.asarray(f(B, *args), dtype=float)
            if Fb.shape != (n, k):
                return False
            Fp = np.stack([np.asarray(f(B[:, j].copy(), *args), dtype=float).reshape(-1)
                           for j in range(k)], axis=1)
    except Exception:  # the user's f does not accept a block: evaluate point-wise
        return False
    if Fp.shape != (n, k) or not np.all(np.isfinite(Fp)):
        return False
    scale = max(1.0, float(np.max(np.abs(Fp))))
    return bool(np.allclose(Fb, Fp, rtol=1e-10, atol=1e-12 * scale))


def takes_parameter_arrays(f, X, args, ref, exact_shape=False):
    """Whether ``f(X, *args)``, with parameter arrays in ``args`` (one value per column of
    ``X``), gives ``ref``: the values of calls grouped by parameter value (to 1e-12).

    The probe behind the one-call difference Jacobians of :mod:`.testfunctions` and
    :mod:`.collocation`. Any exception, a wrong size (with ``exact_shape``: shape) or
    different values mean "no"; the caller then keeps the grouped calls, silently.
    """
    try:
        with np.errstate(all="ignore"):
            Y = np.asarray(f(X, *args), dtype=float)
    except Exception:  # noqa: BLE001 - any failure means: no parameter arrays
        return False
    if (Y.shape != ref.shape if exact_shape else Y.size != ref.size) \
            or not np.all(np.isfinite(ref)):
        return False
    scale = max(1.0, float(np.max(np.abs(ref))))
    return bool(np.allclose(Y.reshape(ref.shape), ref, rtol=1e-12, atol=1e-14 * scale))
