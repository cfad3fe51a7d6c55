"""Aircraft analyses built on the generic engine: continuation problems and diagrams in the paper's units,
simulation, and the linear-versus-continuation cross-check.
"""
from b1ctrl.analysis.bifurcation import (BifurcationStudy, Problem, closed_loop_problem, open_loop_problem,
                                         run_bifurcation, system_problem)
from b1ctrl.analysis.crosscheck import LinearPrediction, crosscheck, linear_prediction
from b1ctrl.analysis.simulation import Ramp, SimulationResult, lco_from_history, parse_perturb, simulate

__all__ = ["Problem", "BifurcationStudy", "open_loop_problem", "closed_loop_problem", "system_problem", "run_bifurcation",
           "simulate", "SimulationResult", "Ramp", "parse_perturb", "lco_from_history", "LinearPrediction",
           "linear_prediction", "crosscheck"]
