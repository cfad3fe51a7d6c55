"""The CSV data products of every study (one function per study result, used by the main job and by
``b1ctrl study``). Headers are ``name [unit]`` (:mod:`b1ctrl.report.dataproducts`); branch files carry an
``in_validity_range [-]`` column; every file is listed in the data dictionary.
"""
from __future__ import annotations

import re

import pandas as pd

from b1ctrl.report.dataproducts import DataProducts, branch_table

__all__ = ["write_rigid", "write_flexible", "write_scas_c0", "write_time_histories", "write_scas_c1",
           "write_margin", "write_softer", "write_all", "OPEN_LOOP_KEEP_BEYOND_DEG", "MAX_HISTORY_ROWS"]

#: Time-history files keep at most this many samples (evenly thinned): the full Fig. 19 ramp has
#: 46,700 s of flight and would make a CSV of hundreds of MB.
MAX_HISTORY_ROWS = 50_000

#: Open-loop branch files keep points up to this far outside the data's alpha window, deg: the
#: continuation in delta_sht runs on to alpha of several hundred degrees, which no reader needs.
OPEN_LOOP_KEEP_BEYOND_DEG = 5.0


def _thin(df: pd.DataFrame):
    """Every k-th row so that at most MAX_HISTORY_ROWS remain (the last row always kept); k."""
    k = max(1, -(-len(df) // MAX_HISTORY_ROWS))
    if k == 1:
        return df, 1
    idx = sorted(set(range(0, len(df), k)) | {len(df) - 1})
    return df.iloc[idx], k


def _history(dp, name, df, what):
    thin, k = _thin(df)
    dp.write(name, thin, what + ("" if k == 1 else f" (every {k}th output sample)"))


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", text.lower()).strip("_")


def _branches(dp: DataProducts, name: str, study, what: str, keep_window_deg=None):
    cp = study.problem.cp_name
    dp.write(f"branch_{name}.csv", branch_table(study, keep_window_deg), f"{what}: equilibrium branch "
             + ("" if keep_window_deg is None else f"(alpha kept in {keep_window_deg[0]:g} to {keep_window_deg[1]:g} deg) "),
             cp_name=cp)
    for k, (label, po, parent) in enumerate(study.periodic):
        dp.write(f"branch_{name}_periodic{k + 1}.csv", study.periodic_points(po),
                 f"{what}: periodic branch '{label}' from {parent} (alpha, q: orbit maxima)", cp_name=cp)
    sp = pd.DataFrame(study.special_points())
    if len(sp):
        dp.write(f"special_points_{name}.csv", sp, f"{what}: special points (periodic points: orbit maxima)",
                 cp_name=cp)


def _open_loop_window(fleet):
    lo, hi = fleet.alpha_valid_deg
    return (lo - OPEN_LOOP_KEEP_BEYOND_DEG, hi + OPEN_LOOP_KEEP_BEYOND_DEG)


def write_rigid(dp: DataProducts, res, fleet):
    """Table 3, the C0 branch and its eigenvalue migration.

    Parameters
    ----------
    dp : DataProducts
        Target.
    res : RigidStudyResult
        The study.
    fleet : Fleet
        For the validity window.
    """
    dp.write("table3_folds_c0.csv", res.folds, "Table 3: folds of the unaugmented C0 model beside the paper's")
    _branches(dp, "c0_open_loop", res.study, "C0 open loop in delta_sht", _open_loop_window(fleet))
    dp.write("migration_c0_open_loop.csv", res.migration, "Fig. 7: C0 eigenvalues along the trim branch "
             "(cp = alpha)", cp_name="alpha")
    dp.write("modes_c0_alpha_1.15deg.csv", res.modes_at_1_15deg.drop(columns=["participation"], errors="ignore"),
             "modes of C0 at alpha = 1.15 deg")


def write_flexible(dp: DataProducts, res, fleet):
    """C1/C2 open-loop branches, their special points, point A and the modal tables.

    Parameters
    ----------
    dp : DataProducts
        Target.
    res : FlexibleStudyResult
        The study.
    fleet : Fleet
        For the validity window.
    """
    for c, st in res.studies.items():
        if c != "C0":
            _branches(dp, f"{c.lower()}_open_loop", st, f"{c} open loop in delta_sht", _open_loop_window(fleet))
    if len(res.special):
        dp.write("special_points_open_loop.csv", res.special, "special points of C0/C1/C2 open loop inside the "
                 "validity window", cp_name="delta_sht")
    dp.write("point_A.csv", res.point_A, "point A of Fig. 10 (C1 elastic deflections vanish)")
    for c, mt in res.modes.items():
        dp.write(f"modes_{c.lower()}_alpha_1.15deg.csv", mt.drop(columns=["participation"], errors="ignore"),
                 f"modes of {c} at alpha = 1.15 deg")


def write_scas_c0(dp: DataProducts, res):
    """SCAS-C0 closed-loop branches, Table 5 analogue, migration and short-period track.

    Parameters
    ----------
    dp : DataProducts
        Target.
    res : ScasC0StudyResult
        The study.
    """
    for c, st in res.studies.items():
        _branches(dp, f"{c.lower()}_scas_c0", st, f"{c}+SCAS-C0 in alpha_com")
    dp.write("special_points.csv", res.table5, "Table 5 analogue: special points of every SCAS-C0 closed loop")
    mig = pd.concat([m.assign(model=f"{c}+SCAS-C0") for c, m in res.migration.items()], ignore_index=True)
    dp.write("migration_scas_c0.csv", mig, "closed-loop eigenvalues along alpha_com (cp = alpha_com)",
             cp_name="alpha_com")
    dp.write("short_period_scas_c0.csv", res.sp_track, "short-period eigenvalue, wn and zeta along alpha_com")


def write_time_histories(dp: DataProducts, res):
    """Time histories at points A, B, C, the Fig. 19 ramp and the LCO comparison.

    Parameters
    ----------
    dp : DataProducts
        Target.
    res : TimeHistoryResult
        The study.
    """
    for k, df in res.runs.items():
        _history(dp, f"history_{_slug(k.split('(')[0])}.csv", df, f"time history of C2+SCAS-C0 at point {k}")
    _history(dp, "history_ramp.csv", res.ramp, "Fig. 19: the slow alpha_com ramp of C2+SCAS-C0")
    if res.lco_compare is not None:
        dp.write("lco_point_B.csv", res.lco_compare, "LCO at point B: simulation vs periodic branch")
    if getattr(res, "fig20", None) is not None and len(res.fig20):
        dp.write("fig20_starts.csv", res.fig20, "Fig. 20: starts inside / outside the unstable LCO and what they end on")


def write_scas_c1(dp: DataProducts, res):
    """SCAS-C1 closed-loop branches and the handling-qualities table.

    Parameters
    ----------
    dp : DataProducts
        Target.
    res : ScasC1StudyResult
        The study.
    """
    for c, st in res.studies.items():
        _branches(dp, f"{c.lower()}_scas_c1", st, f"{c}+SCAS-C1 in alpha_com")
    dp.write("hq_scas_c1.csv", res.hq, "short-period handling qualities of SCAS-C1 along alpha_com (MIL-F-8785C)")


def write_margin(dp: DataProducts, res):
    """The two-parameter Hopf curve in (alpha_com, stiffness) and its GH points.

    Parameters
    ----------
    dp : DataProducts
        Target.
    res : FlexibilityMarginResult
        The study.
    """
    if res is None or res.curve is None:
        return
    dp.write("hopf_curve_stiffness.csv", res.curve, "Hopf points of SCAS-C0 in (alpha_com, stiffness factor)")
    if len(res.gh):
        dp.write("gh_points.csv", res.gh, "generalised-Hopf points on the Hopf curve")
    fb = getattr(res, "fold_back", None)
    if fb is not None and len(fb):
        dp.write("fold_back_stiffness.csv", fb, "the fold-back periodic fold (LPC) of C2+SCAS-C0's LCO in "
                                                "(alpha_com, stiffness factor), cn.lpc_curve")
        cusps = fb.attrs.get("cusps", [])
        if cusps:
            dp.write("fold_back_cusps.csv", pd.DataFrame(cusps).rename(columns={"residual": "collocation_residual"}),
                     "cusps of cycles (CPC) where the fold-back periodic fold ends: its two folds meet")


def write_softer(dp: DataProducts, res):
    """The stiffness-family member near the GH point: branches, special points, Fig. 20-like history.

    Parameters
    ----------
    dp : DataProducts
        Target.
    res : SofterC2Result or None
        The study.
    """
    if res is None:
        return
    name = f"c1x{res.k:g}".replace(".", "p") + "_scas_c0"
    _branches(dp, name, res.study, f"C1x{res.k:g}+SCAS-C0 in alpha_com")
    if res.history is not None:
        _history(dp, f"history_{name}.csv", res.history, f"C1x{res.k:g}+SCAS-C0: start just outside the unstable LCO")


def write_all(dp: DataProducts, r, fleet):
    """Every study's CSV files of the main job.

    Parameters
    ----------
    dp : DataProducts
        Target.
    r : PaperResults
        The job's results.
    fleet : Fleet
        For the validity window.
    """
    write_rigid(dp, r.rigid, fleet)
    write_flexible(dp, r.flex, fleet)
    write_scas_c0(dp, r.scas_c0)
    write_margin(dp, r.margin)
    write_softer(dp, r.softer)
    write_scas_c1(dp, r.scas_c1)
    if r.th is not None:
        write_time_histories(dp, r.th)
    if r.grid is not None:
        dp.write("simulation_grid.csv", r.grid, "attractor extent seen by constant-alpha_com simulations")
