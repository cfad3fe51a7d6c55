"""Numerical continuation and bifurcation analysis of ODEs ``dx/dt = f(x, p)``.

Generic (knows nothing about aircraft; imports nothing from b1ctrl but :mod:`b1ctrl.errors`).
One pseudo-arclength driver (:mod:`.driver`) serves every branch type. Equilibrium branches with LP/HB/BP detection,
periodic orbits by orthogonal collocation with Floquet multipliers and LPC/PD/NS/BP
detection, branch switching, and two-parameter continuation of LP and HB points and of
LPC and PD points of periodic orbits.

Example
-------
>>> import numpy as np
>>> from b1ctrl import continuation as cn
>>> f = lambda x, p: np.array([p - x[0]**2])
>>> eq = cn.equilibria(f, [1.0], 1.0, p_min=-1.0, p_max=2.0)
>>> eq.special["type"].tolist()
['LP']
"""
from ._common import ContinuationError, Status
from .driver import ContinuationOptions
from .equilibria import EquilibriumBranch, equilibria
from .results import Event, SpecialPoint
from .periodic import PeriodicBranch, periodic
from .twopar import fold_curve, hopf_curve
from .twopar_periodic import PeriodicCurve, lpc_curve, pd_curve
from .diagram import Diagram, diagram

__all__ = [
    "equilibria",
    "EquilibriumBranch",
    "periodic",
    "PeriodicBranch",
    "fold_curve",
    "hopf_curve",
    "lpc_curve",
    "pd_curve",
    "PeriodicCurve",
    "diagram",
    "Diagram",
    "ContinuationError",
    "ContinuationOptions",
    "Event",
    "SpecialPoint",
    "Status",
]
