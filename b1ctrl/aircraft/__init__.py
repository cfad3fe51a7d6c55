"""The aircraft: data files and their validation, atmosphere, the model (paper Eqs. 1-6), trim, strip theory.

Ground layer of the aircraft side: imports only :mod:`b1ctrl.errors` and :mod:`b1ctrl.fileio`.
"""
from b1ctrl.aircraft.atmosphere import FT_TO_M, isa
from b1ctrl.aircraft.datafiles import AircraftData, default_data_dir, load_data
from b1ctrl.aircraft.fleet import Fleet, as_fleet
from b1ctrl.aircraft.model import CONFIGURATIONS, Aircraft, aircraft
from b1ctrl.aircraft.open_loop import OpenLoop, OpenLoopTrim
from b1ctrl.aircraft.trim import TrimPoint, TrimSweep, trim, trim_all, trim_folds, trim_sweep

__all__ = ["aircraft", "Aircraft", "CONFIGURATIONS", "Fleet", "as_fleet", "OpenLoop", "OpenLoopTrim", "TrimPoint", "TrimSweep", "trim", "trim_all", "trim_sweep",
           "trim_folds", "AircraftData", "load_data", "default_data_dir", "isa", "FT_TO_M"]
