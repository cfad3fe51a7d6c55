"""Sec. V: SCAS-C0 on C0/C1/C2 (Figs. 13-20, Table 5) and SCAS-C1 on C1/C2 (Figs. 21-22, Table 4)."""
from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from b1ctrl.aircraft import as_fleet
from b1ctrl.analysis.bifurcation import (HOMOCLINIC_TOL, closed_loop_problem, largest_p2_in_window, run_bifurcation,
                                         window_events)
from b1ctrl.analysis.crosscheck import DEFAULT_GRID_STEP_DEG, crosscheck, linear_prediction
from b1ctrl.analysis.efficiency import envelope_trend
from b1ctrl.analysis.simulation import Ramp, lco_from_history, simulate
from b1ctrl.errors import InputError
from b1ctrl.laws import GainSchedule, closed_loop, design_schedule
from b1ctrl.linear import eigenvalue_migration, modes
from b1ctrl.linear.hq import hq_table
from b1ctrl.paper.reference import TABLE5, TYPE_NAMES
from b1ctrl.paper.results import (FlexibilityMarginResult, ScasC0StudyResult, ScasC1StudyResult, SofterC2Result,
                                  TimeHistoryResult)
from b1ctrl.report.figures import plot_branch, schedule_figure, shade_validity, study_figure, styled
from b1ctrl.report.interactive import migration_plotly, schedule_plotly, study_plotly, time_history_plotly
from b1ctrl.report.formatting import fmt_number, fmt_range

__all__ = ["scas_c0_study", "time_history_study", "scas_c1_study", "ramp_job", "simulation_grid", "softer_c2_study",
           "flexibility_margin_study", "TABLE5", "scas_c0_schedule", "scas_c1_schedule", "STUDY_SCHEDULES", "fold_back_job",
           "fold_back_section"]



#: Closed-loop continuation runs this far past the upper end of the data's alpha window, deg: the paper
#: follows the LCO branch outside the envelope to see whether it re-enters (Sec. V.C).
BEYOND_ENVELOPE_DEG = 5.0


#: Large-LCO probe of the C2 + SCAS-C0 study, ``(alpha_com_deg, kick_deg)``: the Fig. 20 experiment as a
#: search. A kick well past the unstable LCO around the stable trim reaches the large stable LCO, which
#: no Hopf point led to on the Sec. 11 data (an isola, docs/elastic_coupling.md Sec. 11). 14 deg lies
#: inside the bistable window and away from that isola's period doublings (11.8, 12.7 deg). On the shipped
#: Sec. 13 tables the large LCO is on the Hopf point's own branch, so the probe adds no family there (its
#: 300-s run from the 8-deg kick has not settled yet: the outside start needs about 600 s).
C2_LCO_PROBES = ((14.0, 8.0),)

#: Periodic branches of the Table 5 study stop beyond this period, s (five times the natural 6-s period:
#: the Hopf branch of C2 snakes towards a homoclinic orbit above 16.7 deg, with a fold per extra cycle).
#: A family whose folds have closed in on one alpha_com ends there first (HOMOCLINIC_TOL).
PERIOD_MAX_S = 30.0

#: Integrator tolerance of the Fig. 19 ramp (see ramp_job): compiled DOP853, and LSODA where numba is off.
RAMP_RTOL = 1e-8
RAMP_RTOL_LSODA = 1e-6

#: The paper's Fig. 19 ramp window relative to its Hopf point (14.8 -> 15.5 deg around 15.05), deg.
RAMP_BEFORE_DEG, RAMP_AFTER_DEG = 0.25, 0.45


def scas_c0_schedule(fleet, quick=False):
    """The SCAS-C0 gain schedule of the studies: designed on C0, breakpoints every 0.25 deg (quick 0.5)."""
    return design_schedule("scas-c0", fleet["C0"], alpha_com_deg=fleet.alpha_grid_deg(0.5 if quick else 0.25))


def scas_c1_schedule(fleet, quick=False):
    """The SCAS-C1 gain schedule of the studies: designed on C1, breakpoints every 0.25 deg (quick 1.0)."""
    return design_schedule("scas-c1", fleet["C1"], alpha_com_deg=fleet.alpha_grid_deg(1.0 if quick else 0.25))


#: The SCAS studies' schedule designs by law name (the main job's worker designs them once per run).
STUDY_SCHEDULES = {"scas-c0": scas_c0_schedule, "scas-c1": scas_c1_schedule}


def _designed_or_design(designed, law, fleet, quick):
    """``(schedule, design seconds)``: ``designed`` checked, or the ``law``'s study schedule
    (:data:`STUDY_SCHEDULES`) designed and timed here."""
    if designed is None:
        t0 = time.perf_counter()
        return STUDY_SCHEDULES[law](fleet, quick), time.perf_counter() - t0
    sched, seconds = designed
    if not isinstance(sched, GainSchedule) or sched.law != law:
        raise InputError(f"designed= must be ({law} GainSchedule, seconds), got {designed!r:.80}")
    return sched, float(seconds)


def _closed_loop_window(fleet):
    lo, hi = fleet.alpha_valid_deg
    return (lo, hi + BEYOND_ENVELOPE_DEG)


def _gain_figure(sched, title):
    return schedule_figure(sched, title)


@styled
def periodic_ends(study):
    """One row per periodic family of a :class:`BifurcationStudy`: its extent and why it ended.

    Returns
    -------
    pandas.DataFrame
        ``family``, ``orbits``, ``alpha_com_min_deg``/``_max_deg``, ``period_min_s``/``_max_s``,
        ``end`` (the status of each direction run) and ``end_alpha_com_deg`` / ``end_period_s``
        (the last orbit).
    """
    rows = []
    for label, po, _ in study.periodic:
        pts = po.points
        cp = np.degrees(pts["p"].to_numpy(dtype=float))
        T = pts["period"].to_numpy(dtype=float)
        rows.append({"family": label, "orbits": len(pts), "alpha_com_min_deg": cp.min(), "alpha_com_max_deg": cp.max(),
                     "period_min_s": T.min(), "period_max_s": T.max(),
                     "end": " / ".join(str(st) for st in po.statuses.values()) or str(po.status),
                     "end_alpha_com_deg": cp[-1], "end_period_s": T[-1]})
    return pd.DataFrame(rows)


def scas_c0_study(report=None, data=None, periodic=True, pd_depth=1, cp_range=None, quick=False,
                  c2_lco_probes=C2_LCO_PROBES, designed=None):
    """C0/C1/C2 + SCAS-C0 in alpha_com (Figs. 13-16, Table 5).

    C2's periodic branches start from its Hopf points and from ``c2_lco_probes`` (see
    :data:`C2_LCO_PROBES`); every period doubling is switched ``pd_depth`` levels deep.
    ``designed``, optional: ``(GainSchedule, seconds)``, the schedule as :func:`scas_c0_schedule`
    designed it elsewhere (the main job's worker process) and its design time, s.
    """
    fleet = as_fleet(data)
    cp_range = _closed_loop_window(fleet) if cp_range is None else tuple(cp_range)
    sched, t_sched = _designed_or_design(designed, "scas-c0", fleet, quick)
    studies = {}
    for cfg in ("C0", "C1", "C2"):
        cl = closed_loop(fleet[cfg], "scas-c0", schedule=sched)
        studies[cfg] = run_bifurcation(closed_loop_problem(cl, cp_range_deg=cp_range, label=f"{cfg}+SCAS-C0"),
                                       periodic=periodic and cfg == "C2", pd_depth=pd_depth,
                                       po_p_window_deg=(cp_range[0], cp_range[1] + 5), period_max=PERIOD_MAX_S,
                                       lco_probes=tuple(c2_lco_probes) if (periodic and cfg == "C2") else ())
    # placed eigenvalues of C0+SCAS-C0 at every breakpoint
    cl0 = closed_loop(fleet["C0"], "scas-c0", schedule=sched)
    errs = []
    for a in sched.alpha_com_deg:
        lam = np.linalg.eigvals(np.asarray(cl0.linearize(float(a)).A))
        sp = lam[np.argmin(np.abs(lam - (-1.5 + 1.5j)))]
        errs.append(abs(sp - (-1.5 + 1.5j)) / abs(-1.5 + 1.5j))
    rows = []
    for cfg, st in studies.items():
        for s in st.special_points():
            rows.append({"model": f"{cfg}+SCAS-C0", "type": TYPE_NAMES.get(s["type"], s["type"]),
                         "alpha_com_deg": s["cp"], "alpha_deg": s["alpha_deg"], "period_s": s["period_s"],
                         "l1": s["l1"], "branch": s["branch"], "residual": s["residual"]})
    t5 = pd.DataFrame(rows)
    step = 2 * DEFAULT_GRID_STEP_DEG if quick else DEFAULT_GRID_STEP_DEG
    cross = pd.concat([crosscheck(linear_prediction(closed_loop(fleet[c], "scas-c0", schedule=sched), "alpha_com",
                                                    grid_step_deg=step), st) for c, st in studies.items()],
                      ignore_index=True)
    mig, sp_track = {}, []
    for cfg, st in studies.items():
        cl = closed_loop(fleet[cfg], "scas-c0", schedule=sched)
        e = st.equilibrium
        sel = np.flatnonzero((np.degrees(e.p) >= cp_range[0] - 1e-9) & (np.degrees(e.p) <= fleet.alpha_valid_deg[1] + 1e-9))
        sel = sel[np.argsort(e.p[sel])][:: max(1, len(sel) // 150)]
        A_list = [cl.jacobian(e.x[i], e.p[i]) for i in sel]
        mig[cfg] = eigenvalue_migration(None, A_list=A_list, cp=np.degrees(e.p[sel]), states=cl.states)
        m = mig[cfg]
        spm = m[(m["mode"] == "short period") & (m["imag"] >= 0)]
        for cp_v, grp in spm.groupby("cp"):
            lam = complex(grp["real"].iloc[0], grp["imag"].iloc[0])
            sp_track.append({"model": f"{cfg}+SCAS-C0", "alpha_com_deg": cp_v, "sp_real": lam.real, "sp_imag": lam.imag,
                             "sp_wn": abs(lam), "sp_zeta": -lam.real / abs(lam) if abs(lam) else np.nan})
    sp_track = pd.DataFrame(sp_track)
    out = ScasC0StudyResult(schedule=sched, studies=studies, table5=t5, sp_errors=np.asarray(errs), crosscheck=cross,
                            migration=mig, sp_track=sp_track,
                            seconds={"schedule": t_sched, **{c: sum(st.seconds.values()) for c, st in studies.items()}})
    if report is not None:
        import matplotlib.pyplot as plt

        report.section("SCAS-C0 (rigid-body EA law) on C0, C1 and C2 (Sec. V.A/V.C, Figs. 12-16, Table 5)")
        report.text(
            f"Gains designed by eigenstructure assignment on C0 at {len(sched.alpha_com_deg)} alpha_com breakpoints "
            f"({t_sched:.2f} s); short period placed at -1.5 +- 1.5i, integrator at -1.0, actuator 20/(s+20) free. "
            f"Placed short period on C0 + SCAS-C0 at the breakpoints: max relative error {max(errs):.1e}. "
            f"Continuation in alpha_com from {cp_range[0]:g} deg, extended to {cp_range[1]:g} deg past the data range "
            "(as the paper does); the data's validity window is shaded in the diagrams.")
        report.figure(_gain_figure(sched, "Fig. 14: SCAS-C0 gains vs alpha_com"),
                      "Fig. 14 analogue: SCAS-C0 gain schedule, one panel per command",
                      interactive=schedule_plotly(sched, title="SCAS-C0 gain schedule"))
        fig, axs = plt.subplots(3, 1, figsize=(8, 9.5), layout="constrained")
        for ax, (cfg, st) in zip(axs, studies.items()):
            study_figure(st, f"{cfg}+SCAS-C0", ax=ax)
        report.figure(fig, "Figs. 13/15 analogues: alpha vs alpha_com (solid stable, dashed unstable; circles: LCO "
                           "maxima, filled stable / empty unstable; shaded: data validity window)")
        for cfg, st in studies.items():
            report.interactive(study_plotly(st, title=f"{cfg}+SCAS-C0: alpha vs alpha_com"),
                               f"{cfg}+SCAS-C0 bifurcation diagram (interactive; hover: special-point type, "
                               "eigenvalues or Floquet multipliers)")
        if len(studies["C2"].periodic):
            fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
            hb = [s["cp"] for s in studies["C2"].special_points() if s["type"] == "HB"]
            lo, hi = (min(hb) - 1.0, max(hb) + 1.0) if hb else (10, 20)
            study_figure(studies["C2"], "Fig. 16: C2+SCAS-C0, magnified", ax=ax, xlim=(lo, hi))
            report.figure(fig, "Fig. 16 analogue: magnified view of the Hopf/LCO region")
        mig_all = pd.concat([m.assign(model=f"{c}+SCAS-C0") for c, m in mig.items()], ignore_index=True)
        report.interactive(migration_plotly(mig_all[(mig_all["real"] > -6) & (mig_all["imag"].abs() < 25)],
                                            title="SCAS-C0 closed-loop eigenvalue migration", cp_label="alpha_com [deg]",
                                            group="model"),
                           "Closed-loop eigenvalue migration along alpha_com, per configuration (toggle in the legend)")
        fig, axs = plt.subplots(1, 3, figsize=(14, 4.6), layout="constrained")
        for ax, (cfg, m) in zip(axs, mig.items()):
            sc = ax.scatter(m["real"], m["imag"], c=m["cp"], s=4, cmap="viridis")
            ax.axvline(0, color="k", lw=0.8)
            ax.set_xlim(-6, 1.5)
            ax.set_ylim(-25, 25)
            ax.set_xlabel("real [1/s]")
            ax.set_title(f"{cfg}+SCAS-C0")
        axs[0].set_ylabel("imag [rad/s]")
        fig.colorbar(sc, ax=axs, label="alpha_com [deg]")
        report.figure(fig, "Closed-loop eigenvalue migration along the alpha_com branch (colour: alpha_com); the "
                           "actuator root near -17 is off scale")
        fig, ax = plt.subplots(figsize=(8, 3.8), layout="constrained")
        for k, (mdl, g) in enumerate(sp_track.groupby("model")):
            g = g.sort_values("alpha_com_deg")
            ax.plot(g["alpha_com_deg"], g["sp_zeta"], ["-", "--", "-."][k % 3], label=mdl)
        ax.axhline(0.7071, color="k", ls=":", lw=0.8, label="design 0.707 (-1.5 +- 1.5i)")
        ax.axhline(0.35, color="r", ls=":", lw=0.8, label="MIL-F-8785C Level 1 min 0.35")
        shade_validity(ax, fleet.alpha_valid_deg, y=False, x=True)
        ax.set_xlabel("alpha_com [deg]")
        ax.set_ylabel("short-period damping ratio [1]")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        report.figure(fig, "Where the rigid-body design degrades: short-period damping of SCAS-C0 on C0/C1/C2")
        for cfg in ("C1", "C2"):
            clm = closed_loop(fleet[cfg], "scas-c0", schedule=sched)
            for a in (5.0, 15.0):
                mt = modes(clm.linearize(a)).drop(columns=["participation"])
                report.table(mt, f"Modes of {cfg}+SCAS-C0 at alpha_com = {a:g} deg (design: short period -1.5 +- 1.5i)")
        report.table(t5, "Table 5 analogue: every special point of the SCAS-C0 closed loops (alpha of periodic "
                         "points = orbit maximum)")
        if len(studies["C2"].periodic):
            report.table(periodic_ends(studies["C2"]),
                         "How each periodic family of C2+SCAS-C0 ends (a homoclinic orbit: the period grew by "
                         f"half while alpha_com stayed within {math.degrees(HOMOCLINIC_TOL):.2g} deg; its "
                         "folds would go on, one per extra turn, up to the period limit)")
        report.table(pd.DataFrame(TABLE5, columns=["label", "alpha_com_deg", "alpha_deg", "type"]),
                     "Paper Table 5 (for comparison)")
    return out


def ramp_job(data=None, quick=False, start_deg=None, end_deg=None, rate_degps=15e-6, schedule=None):
    """The Fig. 19 ramp of C2+SCAS-C0 as a self-contained job (picklable: run in a worker process).

    The paper ramps 14.8 -> 15.5 deg across its Hopf at 15.05 deg, at 15e-6 deg/s. By default the
    window is placed the same way around the workbench's Hopf point (``RAMP_BEFORE_DEG`` before,
    ``RAMP_AFTER_DEG`` after), located here by the linear closed-loop scan (the worker starts before
    the continuation has run): the real 46,700 s of flight. DOP853 compiled with the closed loop
    (:mod:`b1ctrl.dop853`) at rtol 1e-8: 7.9 million f-evaluations in 4.9 s on this machine (the
    Sec. 11 data's window: 3.7 s, against 54 s for LSODA through Python at rtol 1e-6). Without numba: LSODA (Adams/BDF switching, analytic
    Jacobian) at rtol 1e-6 where an LCO is present (on an LCO Radau needs ~4x more f-evaluations), Radau
    on a steady equilibrium (its long steps win), chosen by the stability at the two ends (``method`` in
    attrs). ``schedule``: the SCAS-C0 schedule if already designed (default: :func:`scas_c0_schedule`).
    """
    fleet = as_fleet(data)
    cl = closed_loop(fleet["C2"], "scas-c0", schedule=scas_c0_schedule(fleet, quick) if schedule is None else schedule)
    hopf_lin = None
    if start_deg is None or end_deg is None:
        lo, hi = fleet.alpha_valid_deg
        pred = linear_prediction(cl, "alpha_com", grid_step_deg=0.1, grid_range_deg=(max(lo, 5.0), hi))
        hb = pred.points[pred.points["type"] == "HB"]["cp_deg"].to_numpy(dtype=float)
        # the Hopf where the trims lose stability with increasing alpha_com (the paper's 15.05 deg)
        hopf_lin = float(hb.min()) if hb.size else 15.05
        start_deg = round(hopf_lin - RAMP_BEFORE_DEG, 2) if start_deg is None else start_deg
        end_deg = round(hopf_lin + RAMP_AFTER_DEG, 2) if end_deg is None else end_deg
    ramp = Ramp(start_deg, start_deg + 0.01, rate_degps) if quick else Ramp(start_deg, end_deg, rate_degps)
    t0 = time.perf_counter()
    c0 = time.process_time()
    lin = cl.linearize(start_deg)
    unstable = bool(np.max(np.linalg.eigvals(np.asarray(lin.A)).real) > 0)
    hb_inside = None
    method = "Radau"
    # an LCO will be present somewhere on the ramp if the equilibrium loses stability inside it
    lin_end = cl.linearize(ramp.end_deg)
    if unstable or np.max(np.linalg.eigvals(np.asarray(lin_end.A)).real) > 0:
        method = "LSODA"
        hb_inside = True
    # compiled DOP853 at rtol 1e-6, 1e-8 and 1e-10 jump in the same 0.05-deg window (15.11-15.16 deg on
    # the shipped data; 15.78-15.83 on the Sec. 11 data, where LSODA at 1e-6 and 1e-8 did too); the
    # largest alpha per 0.05 deg agrees to 0.05 deg outside the jump's window (within it, where the jump
    # falls decides: 33.6 / 35.1 / 34.2 deg)
    from b1ctrl.analysis.simulation import _compiled_params

    if _compiled_params(cl, 0.0, 0.0, 0.0) is not None:
        method, rtol = "DOP853", RAMP_RTOL
    else:
        rtol = RAMP_RTOL_LSODA
    df = simulate(cl, ramp=ramp, method=method, rtol=rtol, atol=rtol * 1e-2).to_pandas()
    df.attrs["hb_inside"] = bool(hb_inside)
    df.attrs["hopf_linear_deg"] = hopf_lin
    df.attrs["cpu_s"] = time.process_time() - c0
    return df, time.perf_counter() - t0, ramp


#: Length of the Fig. 20 runs, s: the outside start overshoots the large LCO and needs 400-500 s to settle
#: on it (measured at 13.1 deg: still decaying at 300 s, steady from 450 s to 900 s).
FIG20_T_S = 600.0

#: Orbits of at least this amplitude (max - min alpha, deg) form the "large LCO" of Table 5.
LARGE_LCO_DEG = 3.0


def _stable_runs(df):
    """Index arrays of the runs of consecutive stable orbits of a periodic branch table."""
    idx = np.flatnonzero(df["stable"].to_numpy(dtype=bool))
    if not idx.size:
        return []
    return [r for r in np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if r.size >= 3]


def _point_b(study, target_deg=16.5, inner=2):
    """Point B (Fig. 18): a computed stable orbit of a period-1 branch near the paper's 16.5 deg.

    Orbits on the large LCO (amplitude >= LARGE_LCO_DEG) are preferred, as in the paper; the orbit is at
    least ``inner`` orbits inside its stable run, so that a simulation started on it stays on it.

    Returns
    -------
    (label, PeriodicBranch, DataFrame, int) or None
        Branch label, the branch, its orbit table (``periodic_points``) and the row of point B.
    """
    cands = []
    for label, po, _parent in study.periodic:
        if "/ PD" in label:          # period-1 families only
            continue
        df = study.periodic_points(po).reset_index(drop=True)
        amp = (df["alpha_deg"] - df["alpha_min_deg"]).to_numpy()
        for run in _stable_runs(df):
            core = run[inner:-inner] if run.size > 2 * inner else run[run.size // 2:run.size // 2 + 1]
            i = int(core[np.argmin(np.abs(df["cp"].to_numpy()[core] - target_deg))])
            cands.append((amp[i] < LARGE_LCO_DEG, abs(float(df["cp"].iloc[i]) - target_deg), label, po, df, i))
    if not cands:
        return None
    return min(cands, key=lambda c: (c[0], c[1]))[2:]


def _bistable_start(c2, cl, alpha_com, study=None, factor=1.05):
    """A start ``factor`` times the way out to the smallest unstable LCO around the stable trim at alpha_com.

    The smallest unstable period-1 orbit within 0.05 deg of ``alpha_com`` is the basin boundary of the
    trim (Fig. 20); ``factor`` > 1 starts just outside it, < 1 just inside. None if there is none.
    """
    if study is None and not c2:
        return None
    st = study if study is not None else c2.studies["C2"]
    best = None
    for label, po, _parent in st.periodic:
        if "/ PD" in label:
            continue
        pts = po.points
        cp = np.degrees(pts["p"].to_numpy())
        unst = ~pts["stable"].to_numpy()
        amp = np.degrees(pts["max_alpha"].to_numpy() - pts["min_alpha"].to_numpy())
        for i in np.flatnonzero(unst & (np.abs(cp - alpha_com) < 0.05)):
            if best is None or amp[i] < best[0]:
                best = (amp[i], po, int(i), float(cp[i]))
    if best is None:
        return None
    _, po, i, cp_i = best
    t, X = po.orbit(i)
    xe, _ = cl.trim(cp_i)
    k = int(np.argmax(X[:, 0]))
    return cp_i, xe + factor * (X[k] - xe)


def _fig20_alpha_com(study, target_deg=12.5, inner=2):
    """alpha_com of the Fig. 20 experiment: nearest the paper's 12.5 deg where the trim is bistable.

    Bistable: below the first Hopf point (stable trims), a stable large LCO (amplitude >= LARGE_LCO_DEG, at
    least ``inner`` orbits inside its stable run) and a smaller unstable LCO (the basin boundary) within
    0.05 deg. The paper's 12.5 deg itself when it qualifies; None when nothing does.
    """
    hb = [s["cp"] for s in study.special_points() if s["type"] == "HB" and s["branch"] == "equilibrium"]
    first_hb = min(hb) if hb else -math.inf
    tabs = [study.periodic_points(po).reset_index(drop=True) for lab, po, _ in study.periodic if "/ PD" not in lab]
    unst = [(t["cp"].to_numpy()[~t["stable"].to_numpy(bool)],
             (t["alpha_deg"] - t["alpha_min_deg"]).to_numpy()[~t["stable"].to_numpy(bool)]) for t in tabs]
    best = None
    for t in tabs:
        amp = (t["alpha_deg"] - t["alpha_min_deg"]).to_numpy()
        cp = t["cp"].to_numpy()
        for run in _stable_runs(t):
            for i in (run[inner:-inner] if run.size > 2 * inner else []):
                if amp[i] < LARGE_LCO_DEG or cp[i] >= first_hb:
                    continue
                boundary = any(np.any((np.abs(c - cp[i]) < 0.05) & (a < amp[i])) for c, a in unst)
                if boundary and (best is None or abs(cp[i] - target_deg) < abs(best - target_deg)):
                    best = float(cp[i])
    return best


def _verdict(hist, t_end):
    """What a run ends on: ``trim``, ``LCO`` (steady envelope), or the envelope trend; and its last-30 % range."""
    tr = envelope_trend(hist["t"].to_numpy(), hist["alpha_deg"].to_numpy(), t_min=0.5 * t_end)
    tail = hist[hist["t"] > 0.7 * t_end]
    swing = float(tail["alpha_deg"].max() - tail["alpha_deg"].min())
    word = "trim" if swing < 0.05 or tr["verdict"] == "none" else {"steady": "LCO", "growing": "growing",
                                                                      "decaying": "decaying"}[tr["verdict"]]
    return word, float(tail["alpha_deg"].min()), float(tail["alpha_deg"].max())


@styled
def time_history_study(report=None, data=None, c2=None, quick=False, ramp_result=None):
    """Figs. 17-20 time histories of C2+SCAS-C0 and the Fig. 19 slow ramp; LCO vs periodic branch.

    Points follow the paper (A 3.45, B 16.5, C 12.5 deg) where the workbench's diagram has the same
    kind of solution there; otherwise the nearest alpha_com that does is used and the report says so.
    """
    fleet = as_fleet(data)
    import matplotlib.pyplot as plt

    cl = closed_loop(fleet["C2"], "scas-c0", schedule=c2.schedule if c2 else None)
    runs, notes = {}, []
    t_end = 150.0 if quick else 300.0
    runs["A (3.45 deg)"] = simulate(cl, alpha_com_deg=3.45, t_end=t_end, perturb={"alpha": math.radians(2.0)}).to_pandas()
    # point B (Fig. 18): a stable orbit of the diagram near the paper's 16.5 deg, the simulation started on it
    pb = _point_b(c2.studies["C2"]) if c2 and c2.studies["C2"].periodic else None
    b_cmd, b_branch, cmp = 16.5, "", None
    if pb is None:
        runs[f"B ({b_cmd} deg)"] = simulate(cl, alpha_com_deg=b_cmd, t_end=t_end,
                                            perturb={"alpha": math.radians(0.5)}).to_pandas()
        notes.append("point B: the diagram has no stable LCO, so B is flown from the trim at the paper's 16.5 deg")
    else:
        b_branch, po, bdf, ib = pb
        b_cmd = float(bdf["cp"].iloc[ib])
        tb, Xb = po.orbit(ib)
        x0 = np.array(Xb[int(np.argmax(Xb[:, 0]))], dtype=float)
        x0[0] += math.radians(0.2)   # off the orbit: the run must be attracted back to it
        hb_ = runs[f"B ({b_cmd:.2f} deg)"] = simulate(cl, alpha_com_deg=b_cmd, t_end=t_end, x0=x0).to_pandas()
        if abs(b_cmd - 16.5) > 0.05:
            notes.append(f"point B: the stable LCO nearest the paper's 16.5 deg is at alpha_com = {b_cmd:.2f} deg on "
                         f"'{b_branch}'")
        lco = lco_from_history(hb_["t"], hb_["alpha_deg"], t_min=0.6 * t_end)
        row = bdf.iloc[ib]
        cmp = pd.DataFrame([
            {"quantity": "max alpha, deg", "simulation": lco["max"], "periodic branch": float(row["alpha_deg"])},
            {"quantity": "min alpha, deg", "simulation": lco["min"], "periodic branch": float(row["alpha_min_deg"])},
            {"quantity": "amplitude (max-min), deg", "simulation": lco["max"] - lco["min"],
             "periodic branch": float(row["alpha_deg"] - row["alpha_min_deg"])},
            {"quantity": "period, s", "simulation": lco["period"], "periodic branch": float(row["period_s"])},
        ])
        cmp["relative difference"] = (cmp["simulation"] - cmp["periodic branch"]) / cmp["periodic branch"]
    # point C and the Fig. 20 experiment: just inside and just outside the unstable LCO around the trim
    fig20 = []
    c_target = _fig20_alpha_com(c2.studies["C2"]) if c2 and c2.studies["C2"].periodic else None
    for factor, where in ((0.95, "inside"), (1.05, "outside")):
        start = None if c_target is None else _bistable_start(c2, cl, c_target, factor=factor)
        if start is None:
            continue
        c_cmd, x0 = start
        key = f"C {where} ({c_cmd:.2f} deg)"
        # the same length in quick mode: the outside start needs several hundred seconds to settle
        runs[key] = simulate(cl, alpha_com_deg=c_cmd, t_end=FIG20_T_S, x0=x0).to_pandas()
        end, lo_, hi_ = _verdict(runs[key], FIG20_T_S)
        fig20.append({"start": where, "factor": factor, "alpha_com_deg": c_cmd, "alpha0_deg": math.degrees(x0[0]),
                      "ends_on": end, "alpha_min_last30_deg": lo_, "alpha_max_last30_deg": hi_})
    fig20 = pd.DataFrame(fig20)
    if len(fig20):
        notes.append("point C (Fig. 20): started 5 % inside and 5 % outside the unstable LCO around the stable trim at "
                     f"{fmt_number(float(fig20['alpha_com_deg'].iloc[0]), 2)} deg (the bistable alpha_com nearest the "
                     "paper's 12.5 deg: a stable large LCO exists there): the inside start ends on "
                     f"{fig20['ends_on'].iloc[0]}, the outside start on {fig20['ends_on'].iloc[-1]}")
    else:
        runs["C (12.5 deg)"] = simulate(cl, alpha_com_deg=12.5, t_end=t_end, perturb={"alpha": math.radians(3.0)}).to_pandas()
        notes.append("point C: this model has no unstable LCO around the stable trim at 12.5 deg (no bistability), so "
                     "the 3-deg perturbation decays back to trim; the paper's Fig. 20 behaviour cannot occur here")
    if ramp_result is None:
        ramp_result = ramp_job(data, quick)
    rdf, t_ramp, ramp = ramp_result
    # oscillation about the slowly moving command (not the drift of alpha with alpha_com)
    dev = rdf["alpha_deg"] - rdf["alpha_com_deg"]
    ramp_lco = lco_from_history(rdf["t"], dev, t_min=0.9 * rdf["t"].iloc[-1])
    out = TimeHistoryResult(runs=runs, ramp=rdf, ramp_seconds=t_ramp, lco_compare=cmp, ramp_spec=ramp, notes=notes,
                            point_B_deg=b_cmd, ramp_end_lco=ramp_lco, point_B_branch=b_branch, fig20=fig20)
    if report is not None:
        report.section("Time histories of C2+SCAS-C0 (Figs. 17-20)")
        report.text(
            "Integrator: " + ", ".join(sorted({str(d.attrs.get("method")) for d in runs.values()}))
            + " (DOP853 compiled with the closed loop's right-hand side, b1ctrl.dop853; LSODA where numba is off) at rtol 1e-8, "
            f"atol 1e-10 (the ramp at rtol {rdf.attrs['rtol']:g}, atol {rdf.attrs['atol']:g}). The slow ramp (alpha_com {ramp.start_deg} -> {ramp.end_deg} deg at {ramp.rate_degps:g} deg/s, "
            f"{ramp.duration_s:.0f} s of flight, no speed-up) used {rdf.attrs['method']} ({rdf.attrs['nfev']} "
            f"f-evaluations, {t_ramp:.1f} s wall in a worker process). Over the last 10 % of the ramp alpha - alpha_com "
            f"stays in [{ramp_lco['min']:.4f}, {ramp_lco['max']:.4f}] deg"
            + (" (no LCO: the ramp ends before the workbench's Hopf point). " if ramp_lco["max"] - ramp_lco["min"] < 0.05
               else (f" (an LCO of period {fmt_number(ramp_lco['period'], 3)} s). " if np.isfinite(ramp_lco["period"])
                     else " (an oscillation with fewer than three cycles in the window: its period is not measured). ")) + " ".join(n[0].upper() + n[1:] + "." for n in notes))
        fig, axs = plt.subplots(len(runs), 1, figsize=(8, 2.4 * len(runs)), sharex=True, layout="constrained")
        for ax, (k, df) in zip(axs, runs.items()):
            ax.plot(df["t"], df["alpha_deg"], lw=0.8)
            ax.set_ylabel("alpha [deg]")
            ax.set_title(f"point {k}", fontsize=8, loc="left")
        axs[-1].set_xlabel("t [s]")
        report.figure(fig, "Figs. 17, 18, 20 analogues: responses at points A, B and C",
                      interactive=time_history_plotly(runs, title="C2+SCAS-C0 time histories at points A, B, C"))
        fig, ax = plt.subplots(figsize=(8, 4.2), layout="constrained")
        if c2 is not None:
            # the ramp over the bifurcation diagram: where it leaves the trim and which LCO it lands on
            pad = 0.15 * (ramp.end_deg - ramp.start_deg)
            study_figure(c2.studies["C2"], "Fig. 19: slow ramp over the C2+SCAS-C0 diagram", ax=ax,
                         xlim=(min(ramp.start_deg, ramp.end_deg) - pad, max(ramp.start_deg, ramp.end_deg) + pad))
        ax.plot(rdf["alpha_com_deg"], rdf["alpha_deg"], lw=0.4, color="tab:red", alpha=0.7, label="ramp simulation")
        ax.set_xlabel("alpha_com [deg]")
        ax.set_ylabel("alpha [deg]")
        ax.legend(fontsize=7, loc="upper left")
        if c2 is None:
            ax.set_title("Fig. 19: slow ramp of alpha_com")
        report.figure(fig, "Fig. 19 analogue: alpha during the quasi-steady alpha_com ramp",
                      interactive=time_history_plotly({"ramp": rdf}, title="Fig. 19: slow ramp of alpha_com",
                                                      x="alpha_com_deg", x_label="alpha_com [deg]"))
        if cmp is not None:
            report.table(cmp, f"LCO at point B ({b_cmd:.2f} deg, on '{b_branch}'): simulation (last 40 % of the run) "
                              "vs the computed orbit")
        if fig20 is not None and len(fig20):
            report.table(fig20, "Fig. 20 experiment: starts 5 % inside and 5 % outside the unstable LCO around the "
                                "stable trim, and what each run ends on")
    return out


def simulation_grid(data=None, c2=None, grid_deg=None, t_end=120.0):
    """Constant-alpha_com simulations over a grid (the brute-force way to see the diagram's attractors)."""
    fleet = as_fleet(data)
    cl = closed_loop(fleet["C2"], "scas-c0", schedule=c2.schedule if c2 else None)
    grid_deg = fleet.alpha_grid_deg(2.0) if grid_deg is None else np.asarray(grid_deg)
    t0 = time.perf_counter()
    rows = []
    for a in grid_deg:
        df = simulate(cl, alpha_com_deg=float(a), t_end=t_end, perturb={"alpha": math.radians(1.0)}, dt_out=0.05).to_pandas()
        tail = df[df["t"] >= 0.7 * t_end]
        rows.append({"alpha_com_deg": float(a), "alpha_max_deg": float(tail["alpha_deg"].max()),
                     "alpha_min_deg": float(tail["alpha_deg"].min()), "nfev": df.attrs["nfev"]})
    return pd.DataFrame(rows), time.perf_counter() - t0


@styled
def scas_c1_study(report=None, data=None, quick=False, designed=None):
    """C1/C2 + SCAS-C1 (Figs. 21-22): stability over alpha_com, handling qualities vs Table 4 / MIL-F-8785C.

    ``designed``, optional: ``(GainSchedule, seconds)`` as :func:`scas_c1_schedule` designed it
    elsewhere, and its design time, s.
    """
    fleet = as_fleet(data)
    import matplotlib.pyplot as plt

    sched, t_sched = _designed_or_design(designed, "scas-c1", fleet, quick)
    studies, hq = {}, []
    for cfg in ("C1", "C2"):
        ac = fleet[cfg]
        cl = closed_loop(ac, "scas-c1", schedule=sched)
        studies[cfg] = run_bifurcation(closed_loop_problem(cl, label=f"{cfg}+SCAS-C1"))
        # short period tracked along alpha_com (participation anchor + subspace MAC), MIL-F-8785C
        # Class III, Category A (terrain following at cruise): b1ctrl.linear.hq
        h = hq_table(cl, fleet.alpha_grid_deg(2.5 if quick else 1.0), category="A", aircraft_class="III")
        h.insert(0, "config", cfg)
        h["max_real_part"] = [float(np.max(np.linalg.eigvals(np.asarray(cl.linearize(float(a)).A)).real))
                              for a in h["alpha_com_deg"]]
        hq.append(h[["config", "alpha_com_deg", "sp_real", "sp_imag", "sp_wn_radps", "sp_zeta", "sp_kind",
                     "n_alpha_g_per_rad", "cap", "level", "limiting_criterion", "max_real_part"]])
    hq = pd.concat(hq, ignore_index=True)
    stab = {c: bool(st.equilibrium_points()["stable"].all()) for c, st in studies.items()}
    out = ScasC1StudyResult(schedule=sched, studies=studies, hq=hq, stable_everywhere=stab, schedule_seconds=t_sched)
    if report is not None:
        report.section("SCAS-C1 (full-state EA law) on C1 and C2 (Sec. V.B/V.D, Figs. 21-22, Table 4)")
        report.text(
            "Gains by eigenstructure assignment on C1 (Table 4 eigenvalues; elastic eigenvectors with zero pitch-rate "
            f"component; short-period eigenvector with least elastic content), {t_sched:.1f} s for the schedule. "
            "Stable over the whole alpha_com range: " + ", ".join(f"{c}: {'yes' if v else 'NO'}" for c, v in stab.items())
            + ". Handling qualities: short period identified by participation and tracked along alpha_com by "
            "subspace MAC (b1ctrl.linear.hq); damping, CAP and frequency floor against MIL-F-8785C Class III, "
            "Category A; the level column is the worst criterion, limiting_criterion names it.")
        report.figure(_gain_figure(sched, "Fig. 21: SCAS-C1 gains vs alpha_com"),
                      "Fig. 21 analogue: SCAS-C1 gains, one panel per command, one line per fed-back signal",
                      interactive=schedule_plotly(sched, title="SCAS-C1 gain schedule"))
        fig, axs = plt.subplots(1, 2, figsize=(11, 4.6), layout="constrained")
        for k, (cfg, st) in enumerate(studies.items()):
            e = st.equilibrium_points()
            plot_branch(axs[0], e["cp"], e["alpha_deg"], e["stable"], color=f"C{k}", label=cfg,
                        inside=e["in_validity"], marker="os"[k % 2])
            h = hq[hq["config"] == cfg]
            axs[1].plot(h["alpha_com_deg"], h["sp_zeta"], "os"[k % 2] + "-", ms=3, label=f"{cfg} zeta_sp")
        shade_validity(axs[0], fleet.alpha_valid_deg, x=True)
        axs[0].set_xlabel("alpha_com [deg]")
        axs[0].set_ylabel("alpha [deg]")
        axs[0].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2)
        axs[0].set_title("Fig. 22: C1/C2 + SCAS-C1", fontsize=9)
        axs[1].axhline(0.35, color="k", ls=":", label="Level 1 min (0.35)")
        axs[1].set_xlabel("alpha_com [deg]")
        axs[1].set_ylabel("short-period damping ratio [1]")
        axs[1].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=3)
        report.figure(fig, "Fig. 22 analogue and short-period damping along alpha_com",
                      interactive=study_plotly(studies["C2"], title="C2+SCAS-C1: alpha vs alpha_com"))
        report.table(hq, "Handling-qualities check along alpha_com (Table 4 target: -1.5 +- 1.5i, zeta 0.70)")
    return out


@styled
def flexibility_margin_study(report=None, data=None, c2=None, k_range=(0.2, 1.5), fold_back=True):
    """Two-parameter continuation of the SCAS-C0 Hopf point in (alpha_com, stiffness factor).

    The flown model is C1 with its modal frequencies scaled by k (k = 1: C1; k ~ 0.5: C2). The curve
    of Hopf points tells, for each stiffness, where the rigid-body law loses stability, and its
    maximum k is the flexibility margin: above it SCAS-C0 has no Hopf point in the range. Generalised
    Hopf (GH) points mark where the Hopf changes from supercritical to subcritical (l1 = 0).
    With ``fold_back`` (and ``c2``) the fold-back periodic fold of C2's LCO branch is continued in
    stiffness too (:func:`fold_back_job`; the main job runs it in its worker process instead and
    renders it with :func:`fold_back_section`).
    """
    fleet = as_fleet(data)
    from b1ctrl import continuation as cn

    sched = c2.schedule if c2 else design_schedule("scas-c0", fleet["C0"])
    ac = fleet.stiffness(0.5)
    w1 = np.asarray(ac.data.meta["modes"]["frequency_radps"]["C1"], dtype=float)
    cl = closed_loop(ac, "scas-c0", schedule=sched)
    t0 = time.perf_counter()
    st = run_bifurcation(closed_loop_problem(cl, cp_range_deg=_closed_loop_window(fleet), label="C1x0.5+SCAS-C0"))
    hb = st.equilibrium.special[st.equilibrium.special["type"] == "HB"]
    out = FlexibilityMarginResult()
    if not len(hb):
        return out

    def f2(x, p1, p2):
        ac.omega = p2 * w1  # the stiffness factor scales every in-vacuo frequency (Table 2 family)
        return cl.rhs(x, p1)

    def jac2(x, p1, p2):
        ac.omega = p2 * w1
        return cl.jacobian(x, p1)

    lo, hi = _closed_loop_window(fleet)
    v_lo, v_hi = fleet.alpha_valid_deg
    # the margin is the largest k on the curve inside the validity window: located as the curve's
    # turning point in k or where it crosses the window's edges (largest_p2_in_window)
    hc = cn.hopf_curve(f2, hb.iloc[0], 0.5, p1_range=(math.radians(lo), math.radians(hi + BEYOND_ENVELOPE_DEG)), p2_range=k_range,
                       jac=jac2, vectorized=True, ds_max=0.05, state_names=cl.states, detect=("GH", "P2EXT"),
                       events=window_events(v_lo, v_hi))
    ac.omega = 0.5 * w1
    pts = hc.points.copy()
    pts["alpha_com_deg"] = np.degrees(pts["p1"])
    pts["stiffness"] = pts["p2"]
    gh = hc.special[hc.special["type"] == "GH"].copy() if len(hc.special) else pd.DataFrame()
    if len(gh):
        gh["alpha_com_deg"] = np.degrees(gh["p1"])
        gh["stiffness"] = gh["p2"]
    margin, where = largest_p2_in_window(hc, v_lo, v_hi)
    out = FlexibilityMarginResult(curve=pts, margin_k=margin, gh=gh, seconds=time.perf_counter() - t0, status=str(hc.status),
                                  margin_where=where)
    if c2 is not None and fold_back:
        st2 = c2.studies["C2"]
        out.fold_back, out.fold_back_status = _fold_back_curve(st2.problem.system, st2.periodic, _first_hopf(st2),
                                                               w1, k_range)
    if report is not None:
        import matplotlib.pyplot as plt

        report.section("Flexibility margin of SCAS-C0: Hopf curve in (alpha_com, stiffness)")
        report.text(
            "Two-parameter continuation (b1ctrl.continuation.hopf_curve) of the C2-like Hopf point of SCAS-C0 as the "
            "stiffness factor k on the C1 modal frequencies varies (k = 1 is C1, k = 0.5 is C2 to within 0.2 %). "
            f"Inside alpha_com = {v_lo:g} to {v_hi:g} deg (the data's validity window) the Hopf points exist only for k <= {fmt_number(margin, 4)}: that is the "
            f"flexibility margin of the rigid-body design; C1 (k = 1) is {fmt_number(abs(1 - margin), 3)} "
            f"{'above' if margin < 1 else 'below'} it and C2 (k = 0.5) {fmt_number(abs(margin - 0.5), 3)} "
            f"{'below' if margin > 0.5 else 'above'} it. "
            + (f"Generalised-Hopf points (l1 = 0) at k = {', '.join(f'{v:.3f}' for v in gh['stiffness'])}: for "
               "more flexible structures the Hopf turns subcritical, which is when LCOs fold back and coexist with "
               "stable trims (the structure of the paper's Table 5 appears near such a point)."
               if len(gh) else "No generalised-Hopf point on the curve: the Hopf stays supercritical.")
            + f" Computed in {out.seconds:.1f} s."
            + (_fold_back_words(out) if fold_back else ""))
        fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
        sup = pts["l1"] < 0
        ax.plot(pts["alpha_com_deg"][sup], pts["stiffness"][sup], "b.", ms=3, label="Hopf, supercritical (l1 < 0)")
        ax.plot(pts["alpha_com_deg"][~sup], pts["stiffness"][~sup], "r.", ms=3, label="Hopf, subcritical (l1 > 0)")
        if len(gh):
            ax.plot(gh["alpha_com_deg"], gh["stiffness"], "ks", label="GH (l1 = 0)")
        _plot_fold_back(ax, out.fold_back)
        ax.axhline(0.5, color="gray", ls=":", lw=0.8)
        ax.text(ax.get_xlim()[0], 0.505, " C2", fontsize=8)
        ax.axhline(margin, color="g", ls="--", lw=0.8, label=f"margin k = {margin:.3f}")
        shade_validity(ax, fleet.alpha_valid_deg, y=False, x=True)
        ax.set_xlabel("alpha_com [deg]")
        ax.set_ylabel("stiffness factor k on C1 frequencies [1]")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        report.figure(fig, "Flexibility margin: Hopf points of the SCAS-C0 closed loop vs structural stiffness")
        if len(gh):
            report.table(gh[["type", "alpha_com_deg", "stiffness"]], "Generalised Hopf points on the curve")
    return out


def _first_hopf(st):
    """alpha_com of the first equilibrium Hopf point of a study, deg (None if there is none)."""
    hb = [s["cp"] for s in st.special_points() if s["type"] == "HB" and s["branch"] == "equilibrium"]
    return min(hb) if hb else None


def _fold_back_curve(cl, periodic, hopf_deg, w1, k_range, ref_deg=11.71):
    """The LCO branch's fold-back LPC (the one below the Hopf nearest the paper's 11.71 deg)
    continued in (alpha_com, stiffness) by ``cn.lpc_curve``; returns (DataFrame or None, status).

    ``periodic`` are the study's ``(label, branch, parent)`` triples, the first one the Hopf's LCO.
    The second parameter scales the flown aircraft's own modal frequencies (the orbits come from
    its study); it is reported as k on the C1 frequencies, k = factor x mean(w / w_C1) (C2 = C1 / 2
    to 0.2 %).
    """
    from b1ctrl import continuation as cn

    if hopf_deg is None or not periodic:
        return None, "no Hopf point or no LCO branch"
    lab, po, _ = periodic[0]
    cand = [s for s in po.special_points if s.type == "LPC" and math.degrees(s.p) < hopf_deg - 0.5]
    if not cand:
        return None, f"no periodic fold below the Hopf on '{lab}'"
    lpc = min(cand, key=lambda s: abs(math.degrees(s.p) - ref_deg))
    ac = cl.aircraft
    w2 = np.array(ac.omega, dtype=float).copy()
    ratio = float(np.mean(w2 / w1))

    def f2(x, p1, p2):
        ac.omega = p2 * w2
        return cl.rhs(x, p1)

    def jac2(x, p1, p2):
        ac.omega = p2 * w2
        return cl.jacobian(x, p1)

    t0 = time.perf_counter()
    try:
        # dp2_min: the curve's soft end is a cusp of cycles, located until its tolerance is below dp2_min,
        # and every halving of a step that finds no fold costs two searches; a stiffness resolved to 1e-6
        # is plenty (the default went on to 2e-8)
        c = cn.lpc_curve(f2, po, lpc, 1.0, p1_range=(math.radians(-10.0), math.radians(25.0)),
                         p2_range=(k_range[0] / ratio, k_range[1] / ratio), dp2=0.02, dp2_max=0.1, dp2_min=1e-6,
                         max_points=25, cusp="stop", jac=jac2, vectorized=True)
    except cn.ContinuationError as exc:
        return None, f"not continued: {exc}"
    finally:
        ac.omega = w2
    P = c.points
    df = pd.DataFrame({"alpha_com_deg": np.degrees(P["p1"].to_numpy(dtype=float)),
                       "stiffness": ratio * P["p2"].to_numpy(dtype=float),
                       "period_s": P["period"].to_numpy(dtype=float)})
    # cusps of cycles where the curve ends (cusp="stop": beyond one, the curve's other arm bounds only a
    # sliver of three coexisting LCOs, not the bistable region)
    df.attrs["cusps"] = [{"alpha_com_deg": math.degrees(r.p1), "stiffness": ratio * r.p2,
                          "stiffness_tol": ratio * r.p_tol, "period_s": r.period, "residual": r.residual}
                         for r in c.special.itertuples() if r.type == "CPC"]
    return df, f"{c.message}; {time.perf_counter() - t0:.1f} s"


def fold_back_job(data, quick, periodic, hopf_deg, k_range=(0.2, 1.5), schedule=None):
    """:func:`_fold_back_curve` on C2+SCAS-C0 as a self-contained job (picklable: the main job runs it
    in its worker process). ``periodic`` and ``hopf_deg`` come from the SCAS-C0 study's C2 run; the
    closed loop is rebuilt here with the same schedule (``schedule``, or :func:`scas_c0_schedule`)."""
    from b1ctrl.runtime import limit_blas_threads

    limit_blas_threads(1)
    fleet = as_fleet(data)
    cl = closed_loop(fleet["C2"], "scas-c0", schedule=scas_c0_schedule(fleet, quick) if schedule is None else schedule)
    w1 = np.asarray(fleet.data.meta["modes"]["frequency_radps"]["C1"], dtype=float)
    return _fold_back_curve(cl, periodic, hopf_deg, w1, k_range)


def _plot_fold_back(ax, fb):
    if fb is not None and len(fb):
        ax.plot(fb["alpha_com_deg"], fb["stiffness"], "m-", lw=1.5,
                label="fold-back periodic fold (lower end of the bistable region)")
        for i, cp in enumerate(fb.attrs.get("cusps", [])):
            ax.plot(cp["alpha_com_deg"], cp["stiffness"], "mv", ms=7,
                    label="cusp of cycles (CPC): the fold-back fold ends" if i == 0 else None)


def fold_back_section(report, margin, fleet, position=None):
    """Report section of the fold-back LPC curve next to the flexibility-margin Hopf curve (appended, or
    inserted as section ``position``)."""
    import matplotlib.pyplot as plt

    report.section("Bistable region against stiffness: the fold-back periodic fold in (alpha_com, stiffness)",
                   position=position)
    report.text("Two-parameter continuation of a fold of cycles (b1ctrl.continuation.lpc_curve): the periodic fold "
                "where C2+SCAS-C0's LCO branch folds back below the Hopf, continued as the modal frequencies change "
                "(the same stiffness factor k as the Hopf curve; the curve turns in k where the two parameters "
                "exchange roles)." + _fold_back_words(margin))
    fb, pts = margin.fold_back, margin.curve
    if fb is None or not len(fb):
        return
    fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
    if pts is not None and len(pts):
        ax.plot(pts["alpha_com_deg"], pts["stiffness"], "b.", ms=2, label="Hopf curve (flexibility margin)")
    _plot_fold_back(ax, fb)
    ax.axhline(0.5, color="gray", ls=":", lw=0.8)
    shade_validity(ax, fleet.alpha_valid_deg, y=False, x=True)
    ax.set_xlabel("alpha_com [deg]")
    ax.set_ylabel("stiffness factor k on C1 frequencies [1]")
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    report.figure(fig, "The fold-back periodic fold of C2+SCAS-C0's LCO (where the bistable region begins) and the "
                       "Hopf curve, against the stiffness factor")


def _fold_back_words(out):
    """One sentence on the fold-back LPC curve of the margin study."""
    fb = out.fold_back
    if fb is None or not len(fb):
        return (" The fold-back periodic fold was not continued in stiffness (" + out.fold_back_status + ")."
                if out.fold_back_status else "")
    lo, hi = fb.iloc[int(fb["stiffness"].idxmin())], fb.iloc[int(fb["stiffness"].idxmax())]
    return (f" The periodic fold where C2's LCO folds back below the Hopf (where the large-LCO family begins; "
            f"bistability needs its orbits stable as well) continued in stiffness with lpc_curve: alpha_com "
            f"{fmt_number(lo['alpha_com_deg'], 2)} deg at k = {fmt_number(lo['stiffness'], 3)} to "
            f"{fmt_number(hi['alpha_com_deg'], 2)} deg at k = {fmt_number(hi['stiffness'], 3)} "
            f"({len(fb)} points; {out.fold_back_status})"
            + (": a softer structure moves it to lower alpha_com." if lo["alpha_com_deg"] < hi["alpha_com_deg"]
               else ": a softer structure moves it to higher alpha_com.")
            + "".join(f" It ends at a cusp of cycles (CPC: the branch's two folds meet and vanish) at alpha_com "
                      f"{fmt_number(cp['alpha_com_deg'], 4)} deg, k = {fmt_number(cp['stiffness'], 6)} (located to "
                      f"{cp['stiffness_tol']:.0e} in k; collocation residual {cp['residual']:.0e}): on a softer "
                      f"structure C2's LCO branch no longer folds back there." for cp in fb.attrs.get("cusps", [])))


def _structure_words(tab, ref_deg=None):
    """Whether a special-point table has the paper's Table 5 structure, in words (the Hopf nearest ref_deg)."""
    hb = tab[(tab["type"] == "Hopf") & (tab["branch"] == "equilibrium")].sort_values("alpha_com_deg")
    lpc = tab[tab["type"] == "Periodic fold"]
    if ref_deg is None:
        hb = hb[hb["alpha_com_deg"] >= 10]
    if not len(hb):
        return "no Hopf point, so not the paper's Table 5 structure"
    h = hb.iloc[0] if ref_deg is None else hb.loc[(hb["alpha_com_deg"] - ref_deg).abs().idxmin()]
    sup = np.isfinite(h["l1"]) and h["l1"] < 0
    back = bool((lpc["alpha_com_deg"] < h["alpha_com_deg"] - 0.5).any())
    folds = ", ".join(fmt_number(v, 2) for v in sorted({round(float(v), 2) for v in lpc["alpha_com_deg"]})) or "none"
    ok = sup and back
    return (f"Hopf at {fmt_number(h['alpha_com_deg'], 2)} deg (l1 = {fmt_number(h['l1'], 3)}), periodic folds at {folds} "
            "deg: " + ("the paper's Table 5 structure (supercritical Hopf, LCO folding back below it)" if ok else
                       "NOT the paper's Table 5 structure"))


@styled
def softer_c2_study(report=None, data=None, c2=None, margin=None, t_end=300.0):
    """SCAS-C0 on the stiffness family just on the supercritical side of its generalised-Hopf point.

    The paper's Table 5 structure (supercritical Hopf, a periodic fold right after it, an unstable LCO
    running back to lower alpha_com and a large stable LCO coexisting with stable trims) needs a
    Hopf close to degeneracy (l1 ~ 0). The flexibility-margin study locates the generalised-Hopf
    (GH) points of the model family; this study takes the GH point below C2's stiffness nearest (in
    alpha_com) to the Hopf point where C2 loses stability and flies SCAS-C0 at k = k_GH + 0.01 (supercritical side), then runs the
    Fig. 20 experiment: a start just outside the unstable LCO around the stable trim at 12.5 deg.
    """
    fleet = as_fleet(data)
    gh = margin.gh if margin is not None else pd.DataFrame()
    if not len(gh):
        return None
    cand = gh[(gh["stiffness"] < 0.5) & (gh["alpha_com_deg"] >= 10) & (gh["alpha_com_deg"] <= 20)]
    if not len(cand):
        return None
    # the GH point of the Hopf where C2 loses stability with increasing alpha_com (not of the one where
    # it regains it): nearest in alpha_com to C2's first Hopf point above 10 deg
    hb_c2 = None
    if c2 is not None:
        sp = [s["cp"] for s in c2.studies["C2"].special_points() if s["type"] == "HB" and s["cp"] >= 10]
        hb_c2 = min(sp) if sp else None
    if hb_c2 is not None:
        k_gh = float(cand.loc[(cand["alpha_com_deg"] - hb_c2).abs().idxmin(), "stiffness"])
    else:
        k_gh = float(cand["stiffness"].max())
    k = round(k_gh + 0.01, 3)
    sched = c2.schedule if c2 else design_schedule("scas-c0", fleet["C0"])
    ac = fleet.stiffness(k)
    cl = closed_loop(ac, "scas-c0", schedule=sched)
    t0 = time.perf_counter()
    lo, hi = _closed_loop_window(fleet)
    st = run_bifurcation(closed_loop_problem(cl, cp_range_deg=(lo, hi), label=f"{ac.config}+SCAS-C0"),
                         periodic=True, pd_depth=0, po_p_window_deg=(lo, hi + BEYOND_ENVELOPE_DEG),
                         period_max=PERIOD_MAX_S)   # PDs reported, not switched: the shipped C2 study switches them
    secs = time.perf_counter() - t0
    rows = [{"type": TYPE_NAMES.get(s["type"], s["type"]), "alpha_com_deg": s["cp"], "alpha_deg": s["alpha_deg"],
             "l1": s["l1"], "branch": s["branch"]} for s in st.special_points()]
    tab = pd.DataFrame(rows)
    # the Fig. 20 experiment: inside the bistable range, start just outside the unstable LCO
    hist, c_note = None, "no unstable LCO around the stable trim at 12.5 deg"
    start = _bistable_start(None, cl, 12.5, study=st)
    if start is None:
        for _label, po, _parent in st.periodic:
            pts = po.points
            unst = pts[~pts["stable"]]
            if len(unst):
                cp_u = np.degrees(unst["p"].to_numpy())
                target = float(cp_u[np.argmin(np.abs(cp_u - 12.5))])
                start = _bistable_start(None, cl, target, study=st)
                break
    if start is not None:
        c_cmd, x0 = start
        hist = simulate(cl, alpha_com_deg=c_cmd, t_end=t_end, x0=x0).to_pandas()
        xe, _ = cl.trim(c_cmd)
        tail = hist[hist["t"] > 0.7 * t_end]
        # an attractor only if the envelope has stopped changing; a slow decay is a transient
        tr = envelope_trend(hist["t"].to_numpy(), hist["alpha_deg"].to_numpy(), t_min=0.5 * t_end)
        what = {"steady": "settles on a sustained oscillation", "growing": "is still growing at the end of the run",
                "decaying": f"is a slowly decaying oscillation (damping ratio about {fmt_number(tr['zeta'], 3)}, "
                            "a transient, not an attractor)", "none": "returns to the trim"}[tr["verdict"]]
        c_note = (f"started at alpha_com = {fmt_number(c_cmd, 2)} deg, 5 % outside the unstable LCO (alpha "
                  f"{fmt_number(math.degrees(x0[0]), 2)} deg; stable trim at {fmt_number(math.degrees(xe[0]), 2)} deg): "
                  f"the response {what}; over the last 30 % alpha stays in "
                  f"{fmt_range(tail['alpha_deg'].min(), tail['alpha_deg'].max())} deg")
    out = SofterC2Result(k=k, k_gh=k_gh, study=st, table=tab, history=hist, note=c_note, seconds=secs)
    if report is not None:
        import matplotlib.pyplot as plt

        report.section(f"The paper's Table 5 structure in the stiffness family: SCAS-C0 on C1x{k:g}")
        report.text(
            f"The flexibility-margin curve has a generalised-Hopf point at k = {k_gh:.4f}; on its supercritical side "
            f"(k = {k:g}, i.e. modal frequencies {fmt_number(100 * (1 - k / 0.5), 0)} % below C2's) the special points "
            f"are: {_structure_words(tab, hb_c2)}; compare with Table 5 (Hopf 15.05, periodic folds 15.08 and 11.71 deg). "
            f"Fig. 20 experiment: {c_note}. Continuation: {secs:.1f} s.")
        report.table(tab, f"Special points of C1x{k:g}+SCAS-C0 (alpha of periodic points = orbit maximum)")
        fig, axs = plt.subplots(2 if hist is not None else 1, 1, figsize=(8, 7.5 if hist is not None else 4.3),
                                squeeze=False, layout="constrained")
        if hist is not None:
            # the lower panel first: the diagram's special-point labels are placed on the final layout
            axs[1, 0].plot(hist["t"], hist["alpha_deg"], lw=0.7)
            axs[1, 0].set_xlabel("t [s]")
            axs[1, 0].set_ylabel("alpha [deg]")
            axs[1, 0].set_title("Fig. 20 analogue: start just outside the unstable LCO", fontsize=9)
        study_figure(st, f"C1x{k:g}+SCAS-C0", ax=axs[0, 0], xlim=(8, 22))
        report.figure(fig, "Bistability: stable trims coexist with a large stable LCO between the periodic fold "
                           "and the Hopf point",
                      interactive=study_plotly(st, title=f"C1x{k:g}+SCAS-C0: alpha vs alpha_com", x_range=(8, 22)))
    return out
