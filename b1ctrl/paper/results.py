"""Typed results of the paper's studies (one dataclass per study, and one for the main job).

Tables are pandas DataFrames in the paper's units (deg, deg/s, s); branches are
:class:`~b1ctrl.analysis.BifurcationStudy` objects.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

__all__ = ["RigidStudyResult", "FlexibleStudyResult", "ScasC0StudyResult", "TimeHistoryResult", "ScasC1StudyResult",
           "FlexibilityMarginResult", "SofterC2Result", "PaperResults"]


@dataclass
class RigidStudyResult:
    """Sec. IV.A, unaugmented C0 (Table 3, Figs. 6-7).

    Attributes
    ----------
    folds : DataFrame
        Table 3 beside the workbench's folds.
    study : BifurcationStudy
        The delta_sht continuation.
    migration : DataFrame
        Eigenvalue migration along the trims (Fig. 7).
    modes_at_1_15deg : DataFrame
        Modal table at alpha = 1.15 deg.
    crosscheck : DataFrame
        Linear prediction beside the continuation's special points.
    """

    folds: pd.DataFrame
    study: object
    migration: pd.DataFrame
    modes_at_1_15deg: pd.DataFrame
    crosscheck: pd.DataFrame


@dataclass
class FlexibleStudyResult:
    """Sec. IV.B, unaugmented C1/C2 (Figs. 8-11).

    Attributes
    ----------
    special : DataFrame
        Special points of C1 and C2.
    onset : dict
        Configuration -> alpha where the open loop first loses stability, deg.
    point_A : DataFrame
        Point A of Fig. 10 (all elastic deflections zero) per configuration.
    bode : list
        :class:`~b1ctrl.linear.BodeResult` of q/delta_sht at alpha = 1.15 deg (Fig. 11).
    modes : dict
        Configuration -> modal table at alpha = 1.15 deg.
    studies : dict
        Configuration -> BifurcationStudy.
    crosscheck : DataFrame
        Linear prediction beside the continuation's special points.
    trim_order : DataFrame or None
        Trim alpha of C0/C1/C2 at equal delta_sht on each side of point A (Sec. IV.B's "higher alpha").
    """

    special: pd.DataFrame
    onset: dict
    point_A: pd.DataFrame
    bode: list
    modes: dict
    studies: dict
    crosscheck: pd.DataFrame
    trim_order: pd.DataFrame | None = None


@dataclass
class ScasC0StudyResult:
    """Sec. V.A/V.C, SCAS-C0 on C0/C1/C2 (Figs. 13-16, Table 5).

    Attributes
    ----------
    schedule : GainSchedule
        SCAS-C0 gains designed on C0.
    studies : dict
        Configuration -> closed-loop BifurcationStudy.
    table5 : DataFrame
        Special points of every closed loop in the paper's units.
    sp_errors : ndarray
        Relative error of the placed short-period eigenvalue at the breakpoints (C0).
    crosscheck : DataFrame
        Linear prediction beside the continuation's special points.
    migration : DataFrame
        Closed-loop eigenvalue migration on C2.
    sp_track : DataFrame
        Short-period eigenvalue, w_n and zeta along alpha_com per configuration.
    seconds : dict
        Wall-clock time per stage, s.
    """

    schedule: object
    studies: dict
    table5: pd.DataFrame
    sp_errors: np.ndarray
    crosscheck: pd.DataFrame
    migration: pd.DataFrame
    sp_track: pd.DataFrame
    seconds: dict = field(default_factory=dict)


@dataclass
class TimeHistoryResult:
    """Sec. V.C time histories of C2 + SCAS-C0 (Figs. 17-20).

    Attributes
    ----------
    runs : dict
        Run name -> time-history DataFrame.
    ramp : DataFrame
        The Fig. 19 ramp history.
    ramp_seconds : float
        Wall-clock time of the ramp simulation, s.
    lco_compare : DataFrame
        Simulated LCO beside the periodic branch (amplitude, period).
    ramp_spec : Ramp
        The ramp that was flown.
    notes : list of str
        Observations computed from the runs.
    point_B_deg : float
        alpha_com of point B (Fig. 18), deg.
    ramp_end_lco : dict
        Amplitude and period of the oscillation at the end of the ramp.
    point_B_branch : str
        Label of the periodic branch point B was taken on ("" if none).
    fig20 : DataFrame or None
        The Fig. 20 starts just inside and just outside the unstable LCO: ``start``, ``alpha_com_deg``,
        ``alpha0_deg``, ``ends_on`` (trim / LCO / growing / decaying), alpha range over the last 30 %.
    """

    runs: dict
    ramp: pd.DataFrame
    ramp_seconds: float
    lco_compare: pd.DataFrame
    ramp_spec: object
    notes: list
    point_B_deg: float
    ramp_end_lco: dict
    point_B_branch: str = ""
    fig20: pd.DataFrame | None = None


@dataclass
class ScasC1StudyResult:
    """Sec. V.B/V.D, SCAS-C1 on C1/C2 (Figs. 21-22, handling qualities).

    Attributes
    ----------
    schedule : GainSchedule
        SCAS-C1 gains designed on C1.
    studies : dict
        Configuration -> closed-loop BifurcationStudy.
    hq : DataFrame
        Short-period handling qualities along alpha_com.
    stable_everywhere : dict
        Configuration -> whether every equilibrium in the envelope is stable.
    schedule_seconds : float
        Time to design the schedule, s.
    """

    schedule: object
    studies: dict
    hq: pd.DataFrame
    stable_everywhere: dict
    schedule_seconds: float


@dataclass
class FlexibilityMarginResult:
    """Two-parameter Hopf curve of SCAS-C0 in (alpha_com, stiffness factor k).

    Attributes
    ----------
    curve : DataFrame or None
        Points of the Hopf curve (alpha_com deg, stiffness, l1, ...).
    margin_k : float
        Lowest stiffness factor with no Hopf point in the envelope (NaN if not found): the largest
        k of the curve inside the validity window, located (:func:`b1ctrl.analysis.bifurcation.largest_p2_in_window`).
    margin_where : str
        Where it was located: ``'P2MAX'`` (the curve's turning point in k), a window-edge event, or
        ``'sampled'`` (a point of the curve, when neither was found).
    gh : DataFrame
        Generalised-Hopf points on the curve.
    seconds : float
        Wall-clock time, s.
    status : str
        How the curve ended.
    fold_back : DataFrame or None
        The periodic fold where C2's LCO branch folds back below the Hopf (the lower end of the
        bistable region) continued in (alpha_com, stiffness) with ``cn.lpc_curve``: columns
        ``alpha_com_deg``, ``stiffness`` (k on the C1 frequencies), ``period_s``; None when C2
        has no such fold.
    fold_back_status : str
        How that curve ended, and its time.
    """

    curve: object = None
    margin_k: float = float("nan")
    gh: pd.DataFrame = field(default_factory=pd.DataFrame)
    seconds: float = 0.0
    status: str = ""
    margin_where: str = ""
    fold_back: object = None
    fold_back_status: str = ""


@dataclass
class SofterC2Result:
    """The Table 5 structure on a softer aircraft of the stiffness family.

    Attributes
    ----------
    k : float
        Stiffness factor studied.
    k_gh : float
        Stiffness factor of the generalised-Hopf point.
    study : BifurcationStudy
        The closed-loop diagram at ``k``.
    table : DataFrame
        Its special points in the paper's units.
    history : DataFrame or None
        The Fig. 20-like start outside the unstable LCO.
    note : str
        What the history shows.
    seconds : float
        Wall-clock time, s.
    """

    k: float
    k_gh: float
    study: object
    table: pd.DataFrame
    history: object
    note: str
    seconds: float


@dataclass
class PaperResults:
    """Everything the main job computed (:func:`b1ctrl.paper.run_paper`).

    Attributes
    ----------
    rigid, flex, scas_c0, margin, softer, scas_c1, th : study results
        One per study (``softer`` may be None).
    laws : ComparisonResult or None
        SCAS-C0/C1/C2/RB compared (:mod:`b1ctrl.paper.control_laws_comparison`).
    uncertainty : UncertaintyStudyResult
        The Monte Carlo uncertainty sweep (:func:`b1ctrl.sweep.study.uncertainty_study`).
    grid : DataFrame
        Attractors seen by the grid of constant-alpha_com simulations (None: not run).
    efficiency : SimulationOnsetResult
        The simulation procedure of the efficiency benchmark (:mod:`b1ctrl.analysis.efficiency`).
    findings : list of Finding
        The report's findings (:mod:`b1ctrl.paper.findings`).
    pages : int
        Pages of the PDF report.
    seconds : float
        Wall-clock time of the job, s.
    report : Report or None
        The document the job rendered (its sections, tables and figures).
    """

    rigid: RigidStudyResult | None = None
    flex: FlexibleStudyResult | None = None
    scas_c0: ScasC0StudyResult | None = None
    margin: FlexibilityMarginResult | None = None
    softer: SofterC2Result | None = None
    scas_c1: ScasC1StudyResult | None = None
    grid: pd.DataFrame | None = None
    th: TimeHistoryResult | None = None
    laws: object = None
    efficiency: object = None
    findings: list = field(default_factory=list)
    uncertainty: object = None
    pages: int = 0
    seconds: float = 0.0
    report: object = None
