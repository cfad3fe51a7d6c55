"""The one protocol the analysis layer uses for any model ``x_dot = f(x, p)`` of one scalar parameter.

Both the open-loop aircraft (:class:`b1ctrl.aircraft.OpenLoop`, ``p = delta_sht``) and an aircraft
with a control law (:class:`b1ctrl.laws.ClosedLoop`, ``p = alpha_com``) follow it, so continuation
problems, cross-checks and simulations are built without knowing which they have.
"""
from __future__ import annotations

from typing import Protocol, runtime_checkable

__all__ = ["ParametrizedSystem"]


@runtime_checkable
class ParametrizedSystem(Protocol):
    """A model ``x_dot = f(x, p)`` with a named scalar parameter (rad inside, deg at the interface).

    Attributes
    ----------
    states : list of str
        State names, in the order of ``x``.
    cp_name : str
        Name of the parameter ``p`` (``"delta_sht"``, ``"alpha_com"``).
    aircraft : Aircraft
        The flown configuration (for its validity window and data provenance).
    """

    states: list
    cp_name: str

    def rhs(self, x, p):
        """``f(x, p)``; ``x`` of shape ``(n,)`` or ``(n, k)``, ``p`` in rad."""

    def jacobian(self, x, p):
        """``df/dx`` of shape ``(n, n)`` (``(k, n, n)`` for ``x`` of shape ``(n, k)``)."""

    def dfdp(self, x, p):
        """``df/dp`` of shape ``(n,)``, per rad."""

    def trim(self, p_deg):
        """An equilibrium at ``p`` (deg): an object with ``x`` (SI) and ``residual``."""

    def linearize(self, p_deg, x=None):
        """``control.StateSpace`` at the equilibrium (input ``p``, outputs the states)."""
