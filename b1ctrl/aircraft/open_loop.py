"""The unaugmented aircraft as a one-parameter system ``x_dot = f(x, delta_sht)`` (Sec. IV).

Presents an :class:`~b1ctrl.aircraft.Aircraft` through the same protocol as a closed loop
(:class:`b1ctrl.linear.protocol.ParametrizedSystem`): ``rhs``/``jacobian``/``dfdp`` in the
parameter (rad), ``trim``/``linearize`` at a parameter value (deg).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from b1ctrl.errors import finite_number

__all__ = ["OpenLoop", "OpenLoopTrim"]


@dataclass
class OpenLoopTrim:
    """Open-loop equilibrium at a tail deflection: state (SI) and max-norm residual of ``rhs``."""

    x: np.ndarray
    residual: float


class OpenLoop:
    """The aircraft with the tail deflection as its parameter (control vanes held fixed).

    Parameters
    ----------
    ac : Aircraft
        The model.
    delta_cv_deg : float
        Fixed control-vane deflection, deg.

    Examples
    --------
    >>> import numpy as np, b1ctrl
    >>> from b1ctrl.aircraft import OpenLoop
    >>> ol = OpenLoop(b1ctrl.aircraft("C0"))
    >>> eq = ol.trim(-7.0, alpha_guess_deg=9.0)
    >>> bool(eq.residual < 1e-10), ol.linearize(-7.0, x=eq.x).ninputs
    (True, 1)
    """

    cp_name = "delta_sht"

    def __init__(self, ac, delta_cv_deg: float = 0.0):
        self.aircraft = ac
        self.delta_cv_rad = math.radians(finite_number("delta_cv_deg", delta_cv_deg))
        self.states = list(ac.states)
        self.n = len(self.states)
        self.name = ac.config

    def _u(self, x, p):
        x = np.asarray(x, dtype=float)
        if x.ndim == 1:
            return np.array([p, self.delta_cv_rad])
        k = x.shape[1]
        return np.vstack([np.full(k, p), np.full(k, self.delta_cv_rad)])

    def rhs(self, x, p):
        """State derivative at tail deflection ``p`` (rad); ``x`` of shape ``(n,)`` or ``(n, k)``.

        Parameters
        ----------
        x : array_like
            State(s), SI.
        p : float
            delta_sht, rad.
        """
        return self.aircraft.rhs(x, self._u(x, p))

    def jacobian(self, x, p):
        """``df/dx`` (analytic, Eqs. 1-6).

        Parameters
        ----------
        x : array_like
            State(s), SI.
        p : float
            delta_sht, rad.
        """
        return self.aircraft.jacobian(x, self._u(x, p))[0]

    def dfdp(self, x, p):
        """``df/d(delta_sht)``, per rad.

        Parameters
        ----------
        x : array_like (n,)
            State, SI.
        p : float
            delta_sht, rad.
        """
        return self.aircraft.jacobian(x, self._u(x, p))[1][..., 0]

    def trim(self, delta_sht_deg, alpha_guess_deg=None):
        """Equilibrium at a tail deflection (the one nearest ``alpha_guess_deg`` where the trim curve folds).

        Parameters
        ----------
        delta_sht_deg : float
            Tail deflection, deg.
        alpha_guess_deg : float, optional
            Picks one of several trims, deg.

        Returns
        -------
        OpenLoopTrim
        """
        tp = self.aircraft.trim(delta_sht_deg=delta_sht_deg, delta_cv_deg=math.degrees(self.delta_cv_rad),
                                alpha_guess_deg=alpha_guess_deg)
        return OpenLoopTrim(np.asarray(tp.x, dtype=float), float(tp.residual))

    def linearize(self, delta_sht_deg, x=None):
        """``control.StateSpace`` at the equilibrium: input delta_sht (rad), outputs the states.

        Parameters
        ----------
        delta_sht_deg : float
            Tail deflection, deg.
        x : array_like, optional
            Operating point (default: :meth:`trim`).
        """
        import control

        from b1ctrl.aircraft.model import control_name

        d = finite_number("delta_sht_deg", delta_sht_deg)
        if x is None:
            x = self.trim(d).x
        p = math.radians(d)
        return control.ss(self.jacobian(x, p), self.dfdp(x, p)[:, None], np.eye(self.n), np.zeros((self.n, 1)),
                          states=list(self.states), inputs=["delta_sht"], outputs=list(self.states),
                          name=control_name(f"{self.name}_open_loop"))
