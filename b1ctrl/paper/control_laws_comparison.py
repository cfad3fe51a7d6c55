"""SCAS-C0, SCAS-C1, SCAS-C2 and SCAS-RB compared on C0/C1/C2: margins, handling qualities, flexibility margin.

The paper stops at SCAS-C1 and asks (Sec. V.D, Conclusions) for a law designed on C2 that keeps the
desired eigenstructure over the alpha_com range; this study puts the four laws side by side:

* loop margins at the actuator inputs (:mod:`b1ctrl.linear.margins`, loop-at-a-time and the balanced
  disk margin) against MIL-F-9490D's 6 dB / 45 deg;
* short-period handling qualities (:mod:`b1ctrl.linear.hq`, MIL-F-8785C Class III, Category A);
* the **flexibility margin** of each law by two-parameter continuation: the Hopf curve in
  (alpha_com, k), k the factor on the C1 modal frequencies; the margin is the largest k of the
  curve inside alpha_com = -10..20 deg, i.e. the lowest stiffness above which no Hopf point is left
  in the envelope;
* each law's equilibrium bifurcation diagram in alpha_com on C2.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from b1ctrl.aircraft import as_fleet
from b1ctrl.aircraft.model import aircraft
from b1ctrl.analysis.bifurcation import closed_loop_problem, largest_p2_in_window, run_bifurcation, window_events
from b1ctrl.errors import B1ctrlError
from b1ctrl.laws import closed_loop, design_schedule, get_law
from b1ctrl.linear.hq import hq_table
from b1ctrl.linear.margins import MIL_F_9490D_GAIN_DB, MIL_F_9490D_PHASE_DEG, loop_frd, loop_margins, loop_model
from b1ctrl.report.control_figures import margins_figure
from b1ctrl.report.figures import plot_branch, styled

__all__ = ["LAW_NAMES", "ComparisonResult", "law_schedules", "flexibility_margin", "flexibility_job", "merge_flexibility",
           "control_laws_comparison",
           "control_laws_job", "merge_known", "report_comparison"]

LAW_NAMES = ("scas-c0", "scas-c1", "scas-c2", "scas-rb")


def _envelope(data):
    """The data's alpha validity window, deg (``data`` a Fleet, AircraftData or path)."""
    return as_fleet(data).alpha_valid_deg


@dataclass
class ComparisonResult:
    """Tables of :func:`control_laws_comparison` (all angles deg, frequencies rad/s).

    Attributes
    ----------
    margins : pandas.DataFrame
        Per law, configuration and alpha_com: worst single-loop gain/phase/delay margins over the
        actuator loops, the disk margin, closed-loop stability, MIL-F-9490D pass/fail.
    margins_summary : pandas.DataFrame
        Per law and configuration: the worst of ``margins`` over alpha_com.
    hq : pandas.DataFrame
        :func:`b1ctrl.linear.hq.hq_table` rows with ``law``, ``config``.
    hq_summary : pandas.DataFrame
        Per law and configuration: worst level, damping range, where the worst level occurs.
    flexibility : pandas.DataFrame
        Per law: flexibility margin ``k_margin`` (NaN: no Hopf point found at any k scanned), the
        start of the Hopf curve, its status, timing.
    hopf_curves : dict
        Law -> DataFrame of the Hopf curve (``alpha_com_deg``, ``stiffness``, ``l1``).
    diagrams : dict
        Law -> ``{"points": DataFrame, "special": DataFrame}`` of the equilibrium branch on C2
        (``cp`` = alpha_com deg, ``alpha_deg``, ``stable``, ``max_real_part`` 1/s; special points).
    seconds : dict
        Wall time per part (s; other load on the machine inflates it).
    schedules : dict
        Law -> GainSchedule used.
    data : path-like or None
        Data directory used.
    """

    margins: pd.DataFrame
    margins_summary: pd.DataFrame
    hq: pd.DataFrame
    hq_summary: pd.DataFrame
    flexibility: pd.DataFrame
    hopf_curves: dict = field(default_factory=dict)
    diagrams: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)
    schedules: dict = field(default_factory=dict)
    data: object = None


def law_schedules(data=None, step_deg: float = 0.25, laws=LAW_NAMES, schedules=None) -> dict:
    """Gain schedules of the laws on their design configurations over -10..20 deg.

    Parameters
    ----------
    data : path-like, optional
        Data directory (default: bundled).
    step_deg : float
        Breakpoint spacing, deg.
    laws : sequence of str
        Law names.
    schedules : dict, optional
        Already designed schedules (law -> GainSchedule) to reuse.
    """
    data = as_fleet(data).data  # read and validated once; models below are built from it
    out = dict(schedules or {})
    grid = np.arange(_envelope(data)[0], _envelope(data)[1] + 1e-9, step_deg)
    for name in laws:
        if name in out:
            continue
        law = get_law(name)
        ac = aircraft(law.design_config, stiffness=law.design_stiffness, data=data)
        out[name] = design_schedule(law, ac, grid)
    return out


def _stiffness_loop(law, sched, data):
    """C1 closed loop whose modal frequencies are set by a stiffness factor (mutates the model)."""
    ac = aircraft("C1", data=data)
    w1 = np.asarray(ac.omega, dtype=float).copy()
    cl = closed_loop(ac, law, sched)

    def set_k(k):
        ac.omega = float(k) * w1    # the factor scales every in-vacuo frequency (Table 2 family)

    return cl, set_k


def flexibility_margin(law, sched, data=None, *, k_scan=None, k_range=(0.2, 1.5), ds_max=0.1,
                       lyapunov: bool = False, k_check=(0.4, 0.7, 1.0)) -> dict:
    """Flexibility margin of a law from the two-parameter Hopf curve in (alpha_com, k).

    The Hopf curve is started from a Hopf point of the one-parameter alpha_com continuation at the
    stiffest k of ``k_scan`` where the closed loop is unstable somewhere in the envelope (found by
    an eigenvalue scan; a scan only chooses where to start, the curve itself is continuation).

    Parameters
    ----------
    law : str
        Law name.
    sched : GainSchedule
        Its gain schedule.
    data : path-like, optional
        Data directory.
    k_scan : sequence of float, optional
        Stiffness factors scanned from stiff to soft (default 1.0 down to 0.2 by 0.05; below 0.2
        the first elastic mode falls under the short period and the model is far outside its
        data).
    k_range : (float, float)
        Window of the curve in k.
    ds_max : float
        Largest continuation step of the curve.
    lyapunov : bool
        Compute the first Lyapunov coefficient along the curve (super/subcritical; costly).
    k_check : sequence of float
        When no instability is found: stiffness factors at which a one-parameter continuation in
        alpha_com confirms that the equilibrium branch has no Hopf (HB) or fold (LP) point in the
        envelope.

    Returns
    -------
    dict
        ``k_margin`` (NaN when no Hopf point exists at any scanned k), ``k_start``, ``alpha_start_deg``,
        ``curve`` (DataFrame or None), ``status``, ``note``, ``continuation_check`` (special points
        found at each ``k_check`` when there is no curve), ``seconds``.
    """
    data = as_fleet(data).data  # read and validated once; models below are built from it
    from b1ctrl import continuation as cn

    t0 = time.perf_counter()
    cl, set_k = _stiffness_loop(law, sched, data)
    k_scan = np.round(np.arange(1.0, 0.1999, -0.05), 4) if k_scan is None else np.asarray(k_scan, dtype=float)
    grid = np.arange(_envelope(data)[0], _envelope(data)[1] + 1e-9, 1.0)
    out = {"law": law, "k_margin": math.nan, "k_start": math.nan, "alpha_start_deg": math.nan, "curve": None,
           "status": "", "note": "", "continuation_check": "", "seconds": 0.0}
    k_start = None
    for k in k_scan:
        set_k(k)
        try:
            mx = max(float(np.max(np.linalg.eigvals(cl.jacobian(cl.trim(float(a)).x, math.radians(a))).real))
                     for a in grid)
        except B1ctrlError:
            mx = math.inf
        if mx > 0:
            k_start = float(k)
            break
    if k_start is None:
        checks = []
        for k in k_check:
            set_k(k)
            st = run_bifurcation(closed_loop_problem(cl, cp_range_deg=_envelope(data), label=f"{law} k={k:g}"))
            sp = st.equilibrium.special
            n = int(sp["type"].isin(["HB", "LP"]).sum()) if len(sp) else 0
            stable = bool(st.equilibrium_points()["stable"].all())
            checks.append(f"k={k:g}: {n} HB/LP, {'all stable' if stable else 'UNSTABLE points'}")
        set_k(1.0)
        out.update(note=f"stable in the envelope for every k scanned down to {k_scan[-1]:g}: margin below it",
                   status="no instability", continuation_check="; ".join(checks),
                   seconds=time.perf_counter() - t0)
        return out
    st = run_bifurcation(closed_loop_problem(cl, cp_range_deg=_envelope(data), label=f"{law} k={k_start:g}"))
    hb = st.equilibrium.special[st.equilibrium.special["type"] == "HB"]
    if not len(hb):
        set_k(1.0)
        out.update(k_start=k_start, status="no Hopf", seconds=time.perf_counter() - t0,
                   note=f"at k = {k_start:g} stability is lost without a Hopf point (a real root: fold)")
        return out
    w1 = np.asarray(cl.aircraft.omega, dtype=float) / k_start

    def f2(x, p1, p2):
        cl.aircraft.omega = p2 * w1
        return cl.rhs(x, p1)

    def jac2(x, p1, p2):
        cl.aircraft.omega = p2 * w1
        return cl.jacobian(x, p1)

    curves = []
    status = []
    env_lo, env_hi = _envelope(data)
    margins = []   # (k, where) located on each curve (largest_p2_in_window)
    for _, row in hb.iterrows():
        try:
            hc = cn.hopf_curve(f2, row, k_start, p1_range=(math.radians(-15.0), math.radians(30.0)),
                               p2_range=k_range, jac=jac2, vectorized=True, ds_max=ds_max, state_names=cl.states,
                               lyapunov=lyapunov, detect=("GH", "P2EXT"), events=window_events(env_lo, env_hi))
        except B1ctrlError as e:
            status.append(f"curve failed: {str(e).splitlines()[0]}")
            continue
        pts = hc.points.copy()
        pts["alpha_com_deg"] = np.degrees(pts["p1"])
        pts["stiffness"] = pts["p2"]
        curves.append(pts[["alpha_com_deg", "stiffness", "l1"] if "l1" in pts else ["alpha_com_deg", "stiffness"]])
        status.append(str(hc.status))
        margins.append(largest_p2_in_window(hc, env_lo, env_hi))
        # one Hopf point's curve usually passes through the others (they lie on the same curve)
        inside = pts[(pts["alpha_com_deg"] >= env_lo) & (pts["alpha_com_deg"] <= env_hi)]
        if len(inside) and float(inside["stiffness"].max()) > k_start:
            break
    set_k(1.0)
    curve = pd.concat(curves, ignore_index=True) if curves else None
    found = [m for m, _ in margins if np.isfinite(m)]
    margin = max(found) if found else math.nan
    out.update(k_margin=margin, k_start=k_start, alpha_start_deg=float(np.degrees(hb.iloc[0]["p"])), curve=curve,
               status="; ".join(status), seconds=time.perf_counter() - t0)
    return out


def _margins_rows(law, cfg, cl, alphas):
    rows = []
    for a in alphas:
        try:
            r = loop_margins(cl, float(a), at=("input",))
        except B1ctrlError as e:
            rows.append({"law": law, "config": cfg, "alpha_com_deg": float(a), "note": str(e).splitlines()[0]})
            continue
        lp = r["loops"]
        gm = min(lp, key=lambda v: abs(v["gain_margin_db"]))
        pm = min(lp, key=lambda v: abs(v["phase_margin_deg"]))
        d = r["disk_margin"]
        rows.append({"law": law, "config": cfg, "alpha_com_deg": float(a), "stable": r["closed_loop_stable"],
                     "worst_gm_db": gm["gain_margin_db"], "worst_gm_loop": gm["break"],
                     "worst_pm_deg": pm["phase_margin_deg"], "worst_pm_loop": pm["break"],
                     "min_delay_s": min(v["delay_margin_s"] for v in lp),
                     "disk_alpha": d["alpha"], "disk_gain_db": d["gain_db"], "disk_phase_deg": d["phase_deg"],
                     "meets_6dB_45deg": bool(all(v["meets_mil_f_9490d"] for v in lp)), "note": ""})
    return rows


@styled
def control_laws_job(data=None, quick=False, pending=("scas-c0",), schedules=None):
    """:func:`control_laws_comparison` without a report as a self-contained job (picklable: the main
    job runs it in its worker process, while the main process runs the other studies).

    The SCAS-C0 and SCAS-C1 schedules are ``schedules`` (law -> GainSchedule) where given, else
    designed here exactly as the SCAS studies design theirs; the flexibility margins of ``pending``
    are left to :func:`merge_known` (the main process has SCAS-C0's from the flexibility-margin
    study). Render with :func:`report_comparison`.
    """
    from b1ctrl.paper.augmented import STUDY_SCHEDULES
    from b1ctrl.runtime import limit_blas_threads

    limit_blas_threads(1)
    fleet = as_fleet(data)
    schedules = dict(schedules or {})
    for law, design in STUDY_SCHEDULES.items():
        if law not in schedules:
            schedules[law] = design(fleet, quick)
    return control_laws_comparison(None, data=fleet, quick=quick, schedules=schedules, pending=pending)


def flexibility_options(quick=False):
    """The comparison's ``k_scan``, ``k_check`` and ``ds_max`` of :func:`flexibility_margin` (``quick``:
    coarser scans).

    ``ds_max`` 0.3: the comparison reports each curve's margin, which is located (P2EXT) and refined;
    on SCAS-C1's curve it is the same to 12 digits as with the default 0.1, from 292 points instead
    of 582 (6.6 -> 3.8 s CPU). The SCAS-C0 margin study keeps its finer 0.05, which its GH points need.
    """
    return {"k_scan": np.round(np.arange(1.0, 0.1999, -0.1 if quick else -0.05), 4),
            "k_check": (0.4, 1.0) if quick else (0.4, 0.55, 0.7, 0.85, 1.0), "ds_max": 0.3}


def flexibility_job(data=None, quick=False, law="scas-c1", schedule=None):
    """One law's flexibility margin exactly as :func:`control_laws_comparison` computes it, as a job
    (picklable: the main job runs each law's as a job of its own; merge with :func:`merge_flexibility`).

    ``schedule``: the law's GainSchedule (default: designed here as :func:`law_schedules` does).
    """
    fleet = as_fleet(data)
    if schedule is None:
        schedule = law_schedules(fleet, laws=(law,))[law]
    return flexibility_margin(law, schedule, fleet, **flexibility_options(quick))


def merge_flexibility(res, law, fm):
    """Put a law's :func:`flexibility_job` result into a comparison result whose row for it is pending,
    in place (the ``flexibility`` seconds grow by the job's); returns it."""
    fm = dict(fm)
    _set_flexibility_row(res, law, fm)
    res.seconds["flexibility"] = res.seconds.get("flexibility", 0.0) + float(fm.get("seconds", 0.0))
    return res


def merge_known(res, known):
    """Put flexibility margins computed elsewhere (law -> dict as ``known`` of
    :func:`control_laws_comparison`) into a comparison result, in place; returns it."""
    for law, kn in known.items():
        _set_flexibility_row(res, law, _known_row(law, kn))
    return res


def _set_flexibility_row(res, law, fm):
    """The law's row of ``res.flexibility`` (added if missing) set from ``fm``, whose curve goes to
    ``res.hopf_curves`` (popped from ``fm``)."""
    res.hopf_curves[law] = fm.pop("curve")
    rows = res.flexibility
    i = rows.index[rows["law"] == law]
    if len(i):
        for k, v in fm.items():
            rows.at[i[0], k] = v
    else:
        rows.loc[len(rows)] = fm


def report_comparison(report, res, position=None):
    """The "Control laws compared" section of a comparison result (appended, or inserted as section
    ``position`` of the report)."""
    import matplotlib.pyplot as plt

    _report(report, res, plt, position)


def _known_row(law, kn):
    kn = dict(kn)
    return {"law": law, "k_margin": kn.get("k_margin", math.nan), "k_start": kn.get("k_start", math.nan),
            "alpha_start_deg": kn.get("alpha_start_deg", math.nan), "curve": kn.get("curve"),
            "status": kn.get("status", "reused"), "note": "from the flexibility-margin study",
            "continuation_check": "", "seconds": kn.get("seconds", 0.0)}


def control_laws_comparison(report=None, data=None, quick=False, schedules=None, laws=LAW_NAMES, known=None,
                            c2_studies=None, pending=()):
    """Compare the SCAS laws on C0/C1/C2 (margins, HQ, flexibility margin, C2 bifurcation diagrams).

    Parameters
    ----------
    report : b1ctrl.report.Report, optional
        A section "Control laws compared" is added when given.
    data : path-like, optional
        Data directory.
    quick : bool
        Coarser grids (alpha_com -10/0/10/20 deg for margins, step 5 deg for HQ, k scan step 0.1)
        for tests and the quick main job.
    schedules : dict, optional
        Already designed schedules to reuse (law -> GainSchedule).
    laws : sequence of str
        Laws to compare.
    known : dict, optional
        Flexibility margins already computed (law -> dict with ``k_margin``, ``curve`` and
        optionally ``status``, ``seconds``), e.g. SCAS-C0's from
        :func:`b1ctrl.paper.augmented.flexibility_margin_study`; not recomputed.
    c2_studies : dict, optional
        Law -> :class:`~b1ctrl.analysis.bifurcation.BifurcationStudy` of the law on C2 already run
        (same schedule), reused for the diagrams.
    pending : sequence of str
        Laws whose flexibility margin is not computed here but supplied later by
        :func:`merge_known` (their row has status "pending" until then).

    Returns
    -------
    ComparisonResult
    """
    data = as_fleet(data).data  # read and validated once; models below are built from it
    import matplotlib.pyplot as plt

    sec = {}
    t0 = time.perf_counter()
    sch = law_schedules(data, laws=laws, schedules=schedules)
    sec["schedules"] = time.perf_counter() - t0
    lo, hi = _envelope(data)
    m_alpha = np.linspace(lo, hi, 4) if quick else np.arange(lo, hi + 1e-9, 5.0)
    h_alpha = np.arange(lo, hi + 1e-9, 5.0 if quick else 1.0)
    mrows, hrows, diagrams = [], [], {}
    t0 = time.perf_counter()
    for law in laws:
        for cfg in ("C0", "C1", "C2"):
            if get_law(law).elastic_feedback and cfg == "C0":
                continue        # elastic-state feedback has nothing to measure on the rigid model
            cl = closed_loop(aircraft(cfg, data=data), law, sch[law])
            mrows += _margins_rows(law, cfg, cl, m_alpha)
    sec["margins"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for law in laws:
        for cfg in ("C0", "C1", "C2"):
            if get_law(law).elastic_feedback and cfg == "C0":
                continue
            cl = closed_loop(aircraft(cfg, data=data), law, sch[law])
            h = hq_table(cl, h_alpha)
            h.insert(0, "config", cfg)
            h.insert(0, "law", law)
            hrows.append(h)
    sec["hq"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    for law in laws:
        st = (c2_studies or {}).get(law)
        cl = closed_loop(aircraft("C2", data=data), law, sch[law])
        if st is None:
            st = run_bifurcation(closed_loop_problem(cl, cp_range_deg=_envelope(data), label=f"C2+{law.upper()}"))
        e = st.equilibrium_points()
        # integral action makes alpha = alpha_com on every branch, so the diagram that separates the
        # laws is the stability along it: the largest real part of the closed-loop eigenvalues
        X = e[list(cl.states)].to_numpy().T
        J = cl.jacobian(X, e["p"].to_numpy())
        e["max_real_part"] = np.linalg.eigvals(J).real.max(axis=1)
        diagrams[law] = {"points": e[["cp", "alpha_deg", "stable", "max_real_part"]].copy(),
                         "special": pd.DataFrame(st.special_points())}
    sec["diagrams"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    frows, curves = [], {}
    for law in laws:
        if known and law in known:
            fm = _known_row(law, known[law])
        elif law in pending:
            fm = {**_known_row(law, {"status": "pending"}), "note": "supplied by the flexibility-margin study"}
        else:
            fm = flexibility_margin(law, sch[law], data, **flexibility_options(quick))
        curves[law] = fm.pop("curve")
        frows.append(fm)
    sec["flexibility"] = time.perf_counter() - t0
    margins = pd.DataFrame(mrows)
    ok = margins.dropna(subset=["worst_gm_db"]) if "worst_gm_db" in margins else margins
    msum = (ok.assign(abs_gm=ok["worst_gm_db"].abs(), abs_pm=ok["worst_pm_deg"].abs())
              .groupby(["law", "config"], sort=False)
              .agg(all_stable=("stable", "all"), min_abs_gm_db=("abs_gm", "min"), min_abs_pm_deg=("abs_pm", "min"),
                   min_delay_s=("min_delay_s", "min"), min_disk_gain_db=("disk_gain_db", "min"),
                   min_disk_phase_deg=("disk_phase_deg", "min"), meets_6dB_45deg=("meets_6dB_45deg", "all"))
              .reset_index())
    hq = pd.concat(hrows, ignore_index=True)
    hsum = (hq.groupby(["law", "config"], sort=False)
              .agg(worst_level=("level", "max"), worst_level_zeta=("level_zeta", "max"),
                   zeta_min=("sp_zeta", "min"), zeta_max=("sp_zeta", "max"),
                   level1_share=("level", lambda v: float(np.mean(np.asarray(v) == 1))))
              .reset_index())
    flex = pd.DataFrame(frows)
    res = ComparisonResult(margins, msum, hq, hsum, flex, curves, diagrams, sec, sch, data)
    if report is not None:
        _report(report, res, plt)
    return res


def _report(report, res, plt, position=None):
    report.section("Control laws compared: SCAS-C0, SCAS-C1, SCAS-C2, SCAS-RB (margins, HQ, flexibility margin)",
                   position=position)
    fl = res.flexibility
    txt = []
    for _, r in fl.iterrows():
        if math.isfinite(r["k_margin"]):
            txt.append(f"{r['law'].upper()}: Hopf points inside alpha_com -10..20 deg only for "
                       f"k <= {r['k_margin']:.3f}")
        else:
            txt.append(f"{r['law'].upper()}: {r['note'] or r['status']}")
    report.text(
        "Loop margins with the loop broken at each actuator input (others closed), the balanced disk margin "
        f"at the actuator inputs, MIL-F-9490D requirement {MIL_F_9490D_GAIN_DB:g} dB / {MIL_F_9490D_PHASE_DEG:g} deg; "
        "short-period levels by MIL-F-8785C Class III, Category A (short period tracked along alpha_com). "
        "Flexibility margin from the two-parameter Hopf curve in (alpha_com, k), k the factor on the C1 modal "
        "frequencies (k = 0.5 is C2): " + "; ".join(txt) + ". Timings in s (wall clock; other load "
        "on the machine inflates them): " + ", ".join(f"{k} {v:.1f}" for k, v in res.seconds.items()) + ".")
    report.table(res.margins_summary, "Worst single-loop and disk margins over alpha_com (actuator inputs)")
    for law in [v for v in ("scas-c1", "scas-rb") if v in res.schedules]:
        cl = closed_loop(aircraft("C2", data=res.data), law, res.schedules[law])
        lm = loop_model(cl, 5.0)
        loops = loop_margins(cl, 5.0, at=("input",), x=lm.x)["loops"]
        report.figure(margins_figure(loop_frd(lm, "input", "closed"), loops,
                                     f"C2+{law.upper()} at alpha_com = 5 deg, loops broken at the actuator inputs"),
                      f"Bode and Nichols plots of the actuator loops of C2+{law.upper()} (alpha_com 5 deg) with the "
                      "margins and the MIL-F-9490D 6 dB / 45 deg lines")
    report.table(res.hq_summary, "Short-period handling qualities (worst level over alpha_com; level1_share = "
                                 "fraction of alpha_com points at Level 1)")
    report.table(fl[["law", "k_margin", "k_start", "alpha_start_deg", "status", "note", "continuation_check",
                     "seconds"]],
                 "Flexibility margin by continuation of the Hopf curve")
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    for i, (law, c) in enumerate(res.hopf_curves.items()):
        if c is not None and len(c):
            axs[0].plot(c["alpha_com_deg"], c["stiffness"], ".", ms=2, color=f"C{i}", label=law.upper())
    for v in _envelope(res.data):
        axs[0].axvline(v, color="gray", ls=":", lw=0.8)
    axs[0].axhline(0.4, color="k", ls="--", lw=0.6)
    axs[0].axhline(1.0, color="k", ls="--", lw=0.6)
    axs[0].set_xlabel("alpha_com, deg")
    axs[0].set_ylabel("stiffness factor k")
    axs[0].set_title("Hopf curves in (alpha_com, k)")
    if axs[0].get_legend_handles_labels()[0]:
        axs[0].legend(fontsize=7)
    for i, (law, d) in enumerate(res.diagrams.items()):
        e = d["points"]
        plot_branch(axs[1], e["cp"], e["max_real_part"], e["stable"], color=f"C{i}", label=law.upper())
        sp = d["special"]
        if len(sp):
            hb = sp[sp["type"] == "HB"]
            axs[1].plot(hb["cp"], np.zeros(len(hb)), "s", color=f"C{i}", ms=5)
    axs[1].axhline(0.0, color="k", lw=0.6)
    axs[1].set_xlabel("alpha_com, deg")
    axs[1].set_ylabel("max Re(eigenvalue), 1/s")
    axs[1].set_title("C2 equilibria (alpha = alpha_com): stability; squares HB")
    axs[1].legend(fontsize=7)
    report.figure(fig, "Flexibility margins (Hopf curves of every law) and each law's bifurcation diagram on C2")
