"""Sec. IV: unaugmented aircraft, continuation parameter delta_sht (Figs. 6-11, Table 3)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from b1ctrl.aircraft import as_fleet
from b1ctrl.aircraft.trim import trim_sweep
from b1ctrl.analysis.bifurcation import open_loop_problem, run_bifurcation
from b1ctrl.analysis.crosscheck import DEFAULT_GRID_STEP_DEG, crosscheck, linear_prediction
from b1ctrl.linear import bode, eigenvalue_migration, modes
from b1ctrl.paper.reference import TABLE3
from b1ctrl.paper.results import FlexibleStudyResult, RigidStudyResult
from b1ctrl.report.figures import (bode_figure, migration_figure, plot_branch, shade_validity, study_figure,
                                   styled)
from b1ctrl.report.interactive import migration_plotly, study_plotly

__all__ = ["rigid_study", "flexible_study", "TABLE3", "point_A"]

#: paper Table 3 (type, delta_sht deg, alpha deg, q deg/s)


def _in_window(df):
    return df[df["in_validity"]]


@styled
def rigid_study(report=None, data=None, n_grid=301):
    """C0, delta_sht continuation: folds vs Table 3, stability along the branch, Fig. 7 migration."""
    fleet = as_fleet(data)
    import matplotlib.pyplot as plt

    ac = fleet["C0"]
    study = run_bifurcation(open_loop_problem(ac))
    eqp = _in_window(study.equilibrium_points())
    lo, hi = fleet.alpha_valid_deg
    sp = [s for s in study.special_points() if lo <= s["alpha_deg"] <= hi]
    sp.sort(key=lambda s: s["alpha_deg"])
    rows = []
    for k, s in enumerate(sp):
        ref = TABLE3[k] if k < len(TABLE3) else (None, np.nan, np.nan, np.nan)
        rows.append({"label": k + 1, "type": s["type"], "delta_sht_deg": s["cp"], "paper_delta_sht_deg": ref[1],
                     "alpha_deg": s["alpha_deg"], "paper_alpha_deg": ref[2], "q_degps": s["q_degps"],
                     "paper_q_degps": ref[3], "residual": s["residual"]})
    tab = pd.DataFrame(rows)
    grid = np.linspace(*fleet.alpha_valid_deg, n_grid)
    mig = eigenvalue_migration(ac, grid)
    mt = modes(ac.linearize(ac.trim(alpha_deg=1.15)))
    cross = crosscheck(linear_prediction(ac, "delta_sht", grid_step_deg=DEFAULT_GRID_STEP_DEG), study)
    out = RigidStudyResult(folds=tab, study=study, migration=mig, modes_at_1_15deg=mt, crosscheck=cross)
    if report is not None:
        report.section("Unaugmented rigid model C0 (Sec. IV.A, Fig. 6, Table 3, Fig. 7)")
        report.text(
            "Trim branch of the short-period model with delta_sht as continuation parameter (pseudo-arclength "
            "continuation, b1ctrl.continuation). Folds are detected on the tangent and Newton-refined; the residual "
            "column is the max-norm of f at the refined point. The rigid aerodynamic tables are representative "
            "(calibrated by studies/calibrate_rigid.py), so agreement with Table 3 is by calibration, not by the "
            "NASA data. Between folds 1 and 2 one real root is in the right half plane (saddle); between 2 and 3 the "
            "short period is a stable complex pair again; above fold 3 a real root stays unstable (Fig. 7).")
        report.table(tab, "Table 3: special points of the unaugmented C0 model, workbench vs paper")
        fig, axs = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
        plot_branch(axs[0], eqp["cp"], eqp["alpha_deg"], eqp["stable"])
        plot_branch(axs[1], eqp["cp"], eqp["q_degps"], eqp["stable"])
        shade_validity(axs[0], fleet.alpha_valid_deg)
        for ax, key in zip(axs, ("alpha_deg", "q_degps")):
            ax.plot(tab["delta_sht_deg"], tab[key], "k^")
            for _, r in tab.iterrows():
                ax.annotate(str(r["label"]), (r["delta_sht_deg"], r[key]), xytext=(4, 4), textcoords="offset points")
            ax.set_xlabel("delta_sht [deg]")
        axs[0].set_ylabel("alpha [deg]")
        axs[1].set_ylabel("q [deg/s]")
        fig.suptitle("Fig. 6: C0 bifurcation diagrams (solid stable, dashed unstable)")
        report.figure(fig, "Fig. 6 analogue: C0 trim branch in delta_sht inside the data's validity window (shaded); "
                           "folds numbered as in Table 3 (ascending alpha)",
                      interactive=study_plotly(study, title="C0 open loop: alpha vs delta_sht",
                                               x_range=(float(eqp["cp"].min()) - 0.5, float(eqp["cp"].max()) + 0.5)))
        report.figure(migration_figure(mig, "Fig. 7: C0 short-period roots along the trim branch", "alpha [deg]",
                                       xlim=(-3, 3), ylim=(-2.5, 2.5)),
                      "Fig. 7 analogue: eigenvalue migration coloured by alpha",
                      interactive=migration_plotly(mig, title="C0 eigenvalue migration along the trim branch"))
        report.table(mt.drop(columns=["participation"]), "Modes of C0 at alpha = 1.15 deg")
    return out


def point_A(ac, grid=None):
    """Trim where every eta_i = 0 (label A of Fig. 10): the aerodynamic loading balances the structure.

    Located as the minimum of |eta| along a trim sweep, refined by Brent on the dominant component.
    """
    from scipy.optimize import minimize_scalar

    grid = np.linspace(*ac.alpha_valid_deg, 601) if grid is None else grid
    sw = trim_sweep(ac, grid)
    nm = ac.n_modes
    norm = np.linalg.norm(sw.x[:, 2:2 + nm], axis=1)
    i = int(np.argmin(norm))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    r = minimize_scalar(lambda a: float(np.linalg.norm(ac.trim(alpha_deg=a).x[2:2 + nm])), bounds=(lo, hi),
                        method="bounded", options={"xatol": 1e-10})
    tp = ac.trim(alpha_deg=r.x)
    return tp, float(np.linalg.norm(tp.x[2:2 + nm]))


@styled
def flexible_study(report=None, data=None):
    """C1 and C2 vs C0 (Figs. 8-11): folds, elastic states, point A, stability, Bode at 1.15 deg."""
    fleet = as_fleet(data)
    import matplotlib.pyplot as plt

    cfgs = {c: fleet[c] for c in ("C0", "C1", "C2")}
    studies = {c: run_bifurcation(open_loop_problem(ac)) for c, ac in cfgs.items()}
    rows = []
    lo, hi = fleet.alpha_valid_deg
    for c, st in studies.items():
        for s in st.special_points():
            if lo <= s["alpha_deg"] <= hi:
                rows.append({"config": c, "type": s["type"], "delta_sht_deg": s["cp"], "alpha_deg": s["alpha_deg"],
                             "q_degps": s["q_degps"], "period_s": s["period_s"], "l1": s["l1"],
                             "residual": s["residual"]})
    sp = pd.DataFrame(rows).sort_values(["config", "alpha_deg"]) if rows else pd.DataFrame()
    # first loss of stability along increasing alpha
    onset = {}
    for c, st in studies.items():
        # first loss of stability: the lowest-alpha special point (LP/HB) above a stable low-alpha branch
        e = _in_window(st.equilibrium_points()).sort_values("alpha_deg")
        sps = sorted(s["alpha_deg"] for s in st.special_points() if s["type"] in ("LP", "HB")
                     and lo <= s["alpha_deg"] <= hi)
        if len(e) and bool(e["stable"].iloc[0]) and sps:
            onset[c] = float(sps[0])
        else:
            unst = e[~e["stable"]]
            onset[c] = float(unst["alpha_deg"].iloc[0]) if len(unst) else float("nan")
    tpA, resA = point_A(cfgs["C1"])
    tp0 = cfgs["C0"].trim(alpha_deg=tpA.alpha_deg)
    tp2 = cfgs["C2"].trim(alpha_deg=tpA.alpha_deg)
    A_tab = pd.DataFrame([
        {"config": "C1", "alpha_deg": tpA.alpha_deg, "delta_sht_deg": tpA.delta_sht_deg, "|eta|": resA},
        {"config": "C2", "alpha_deg": tp2.alpha_deg, "delta_sht_deg": tp2.delta_sht_deg,
         "|eta|": float(np.linalg.norm(tp2.x[2:6]))},
        {"config": "C0", "alpha_deg": tp0.alpha_deg, "delta_sht_deg": tp0.delta_sht_deg, "|eta|": 0.0},
    ])
    # Sec. IV.B "the flexible models trim at relatively higher alpha": at equal delta_sht on either side of A
    # (the branches cross there, so the order can only hold on one side)
    dA = float(tp0.delta_sht_deg)
    order_rows = []
    for side, d in (("TED side of A (delta_sht above A)", dA + 0.5), ("beyond A (delta_sht below A)", dA - 1.5)):
        al = {c: float(cfgs[c].trim(delta_sht_deg=d, alpha_guess_deg=tpA.alpha_deg).alpha_deg) for c in ("C0", "C1", "C2")}
        order_rows.append({"side": side, "delta_sht_deg": d, **{f"alpha_{c}_deg": v for c, v in al.items()},
                           "flexible_higher": bool(al["C0"] < al["C1"] < al["C2"])})
    trim_order = pd.DataFrame(order_rows)
    bodes = [bode(ac.linearize(ac.trim(alpha_deg=1.15)), "delta_sht", "q", label=c) for c, ac in cfgs.items()]
    mtabs = {c: modes(ac.linearize(ac.trim(alpha_deg=1.15))) for c, ac in cfgs.items()}
    # C0 is cross-checked by the rigid study; listing it here too would repeat its rows in the report
    cross = pd.concat([crosscheck(linear_prediction(cfgs[c], "delta_sht", grid_step_deg=DEFAULT_GRID_STEP_DEG), st)
                       for c, st in studies.items() if c != "C0"], ignore_index=True)
    out = FlexibleStudyResult(special=sp, onset=onset, point_A=A_tab, bode=bodes, modes=mtabs, studies=studies,
                              crosscheck=cross, trim_order=trim_order)
    if report is not None:
        report.section("Unaugmented flexible models C1 and C2 (Sec. IV.B, Figs. 8-11)")
        report.text(
            "Same continuation for the baseline flexible (C1) and more flexible (C2) configurations. The elastic "
            "coefficients are representative (quasi-steady strip theory, docs/elastic_coupling.md). First loss of "
            "stability along increasing alpha: " + ", ".join(f"{c}: {v:.2f} deg" for c, v in onset.items())
            + f". Point A (all eta_i = 0) at alpha = {tpA.alpha_deg:.3f} deg, delta_sht = {tpA.delta_sht_deg:.3f} deg "
            f"(|eta| = {resA:.1e}); C0 trims at the same alpha with delta_sht = {tp0.delta_sht_deg:.3f} deg.")
        if len(sp):
            report.table(sp, f"Special points of the unaugmented configurations (alpha in the validity window "
                             f"{lo:g} to {hi:g} deg)")
        report.table(A_tab, "Point A of Fig. 10: trims at the alpha where the C1 elastic deflections vanish")
        from matplotlib.lines import Line2D

        fig, axs = plt.subplots(1, 2, figsize=(10, 4.6), layout="constrained")
        markers = {"C0": None, "C1": "o", "C2": "s"}
        for k, (c, st) in enumerate(studies.items()):
            e = _in_window(st.equilibrium_points())
            plot_branch(axs[0], e["cp"], e["alpha_deg"], e["stable"], color=f"C{k}", marker=markers.get(c))
        shade_validity(axs[0], fleet.alpha_valid_deg)
        axs[0].plot(tpA.delta_sht_deg, tpA.alpha_deg, "ko")
        axs[0].annotate("A", (tpA.delta_sht_deg, tpA.alpha_deg), xytext=(5, -10), textcoords="offset points")
        axs[0].set_xlabel("delta_sht [deg]")
        axs[0].set_ylabel("alpha [deg]")
        # legend by configuration (colour + marker) and by stability (line style), not by first segment
        handles = [Line2D([], [], color=f"C{k}", marker=markers.get(c), ms=4, lw=1.4, label=c)
                   for k, c in enumerate(studies)]
        handles += [Line2D([], [], color="k", ls="-", label="stable"), Line2D([], [], color="k", ls="--",
                                                                            label="unstable")]
        axs[0].legend(handles=handles, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=5)
        axs[0].set_title("Fig. 10: alpha vs delta_sht, C0/C1/C2", fontsize=9)
        e1 = _in_window(studies["C1"].equilibrium_points())
        styles = ["o", "s", "^", "v"]
        for i in range(4):
            plot_branch(axs[1], e1["cp"], e1[f"eta{i + 1}"], e1["stable"], color=f"C{i}", marker=styles[i])
        h2 = [Line2D([], [], color=f"C{i}", marker=styles[i], ms=4, lw=1.4, label=f"eta{i + 1}") for i in range(4)]
        h2 += [Line2D([], [], color="k", ls="-", label="stable"), Line2D([], [], color="k", ls="--", label="unstable")]
        axs[1].legend(handles=h2, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=6)
        axs[1].set_xlabel("delta_sht [deg]")
        axs[1].set_ylabel("eta [1] (datum-normalised)")
        axs[1].set_title("Fig. 9: C1 elastic states", fontsize=9)
        report.figure(fig, "Figs. 9-10 analogues inside the data's validity window (solid stable, dashed unstable; "
                           "configurations and elastic states by colour and marker)")
        report.figure(study_figure(studies["C1"], "Fig. 8: C1 rigid-body states", ylim=(-12, 22)),
                      "Fig. 8 analogue: C1 alpha vs delta_sht with special points, numbered by ascending alpha as in "
                      "Table 3; the validity window is shaded, extrapolated parts are lighter",
                      interactive=study_plotly(studies["C1"], title="C1 open loop: alpha vs delta_sht",
                                               x_range=(float(e1["cp"].min()) - 0.5, float(e1["cp"].max()) + 0.5)))
        e2 = _in_window(studies["C2"].equilibrium_points())
        report.interactive(study_plotly(studies["C2"], title="C2 open loop: alpha vs delta_sht",
                                        x_range=(float(e2["cp"].min()) - 0.5, float(e2["cp"].max()) + 0.5)),
                           "C2 open loop: alpha vs delta_sht (interactive; the PDF shows C2 in Fig. 10)")
        report.figure(bode_figure(bodes, "Fig. 11: q/delta_sht at alpha = 1.15 deg"),
                      "Fig. 11 analogue: Bode overlay on a grid refined at the lightly damped modes")
        for c, mt in mtabs.items():
            report.table(mt.drop(columns=["participation"]), f"Modes of {c} at alpha = 1.15 deg")
    return out
