"""b1ctrl — control-design and bifurcation workbench for flexible aircraft.

Reference: "Analysis of Flexible Aircraft Dynamics Using Bifurcation Methods" (B-1-like vehicle,
configurations C0 rigid, C1 baseline, C2 more flexible; paper Eqs. 1-6, Tables 1-5).

>>> import b1ctrl
>>> ac = b1ctrl.aircraft("C0")
>>> round(ac.trim(alpha_deg=5.19).delta_sht_deg, 2)
-8.75
"""
from b1ctrl.aircraft import Aircraft, TrimPoint, aircraft
from b1ctrl.errors import B1ctrlError, DataError, InputError, LimitError, ScheduleError, TrimError
from b1ctrl.laws import ea

from b1ctrl.version import __version__

__all__ = [
    "aircraft",
    "Aircraft",
    "TrimPoint",
    "B1ctrlError",
    "DataError",
    "InputError",
    "TrimError",
    "ScheduleError",
    "LimitError",
    "ea",
    "__version__",
]
