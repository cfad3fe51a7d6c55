"""Shared pieces of the continuation engine: status codes, errors, argument checks.

The engine is generic: nothing in :mod:`b1ctrl.continuation` knows about aircraft.
"""
from __future__ import annotations

import enum

import numpy as np

from b1ctrl.errors import B1ctrlError

__all__ = ["Status", "ContinuationError", "fd_jacobian"]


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
    HOPF_REACHED = "reached a Hopf point (amplitude collapsed)"
    TERMINAL_EVENT = "terminal event"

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
