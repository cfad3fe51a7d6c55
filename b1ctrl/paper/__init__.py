"""The paper's studies, one module per section (Sec. IV unaugmented, Sec. V augmented), its reference values
(Tables 3-5) and the main job :func:`run_paper`.
"""
from b1ctrl.paper.job import run_paper
from b1ctrl.paper.reference import TABLE3, TABLE5

__all__ = ["run_paper", "TABLE3", "TABLE5"]
