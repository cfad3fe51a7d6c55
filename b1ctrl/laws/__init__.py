"""Control laws: eigenstructure assignment, the SCAS law definitions, the closed loop, schedule design and
the gain-schedule CSV format (paper Sec. V.A-B, Table 4, Figs. 12, 14, 21).
"""
from b1ctrl.laws import ea
from b1ctrl.laws.closed_loop import ClosedLoop, ClosedLoopTrim
from b1ctrl.laws.definitions import (
                                     DEFAULT_RANGE_DEG,
                                     DEFAULT_STEP_DEG,
                                     FLEX_TARGETS,
                                     FLEX_TARGETS_C2,
                                     INTEGRATOR_EIG,
                                     LAWS,
                                     SP_TARGET,
                                     VANE_WASHOUT,
                                     ControlLaw,
                                     get_law,
)
from b1ctrl.laws.design import DesignPoint, OnTheFlyGains, closed_loop, default_grid, design_point, design_schedule
from b1ctrl.laws.schedule import INTERPOLATIONS, SCHEMA, GainSchedule, gain_column, u_trim_column, y_trim_column

__all__ = ["ea", "ControlLaw", "LAWS", "INTEGRATOR_EIG", "VANE_WASHOUT", "SP_TARGET", "FLEX_TARGETS", "FLEX_TARGETS_C2",
           "DEFAULT_RANGE_DEG", "DEFAULT_STEP_DEG", "get_law", "DesignPoint", "design_point", "design_schedule",
           "default_grid", "ClosedLoop", "ClosedLoopTrim", "OnTheFlyGains", "closed_loop", "GainSchedule", "SCHEMA",
           "INTERPOLATIONS", "gain_column", "u_trim_column", "y_trim_column"]
