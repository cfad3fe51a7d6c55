"""Sec. V: SCAS-C0 on C0/C1/C2 (Figs. 13-20, Table 5) and SCAS-C1 on C1/C2 (Figs. 21-22, Table 4)."""
from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from ..bifurcation import closed_loop_problem, run_bifurcation
from ..linear import modes
from ..model import aircraft
from ..plots import plot_branch
from ..scas import closed_loop, design_schedule
from ..simulate import Ramp, lco_from_history, simulate
from .common import study_figure
from .crosscheck import crosscheck_table

__all__ = ["scas_c0_study", "time_history_study", "scas_c1_study", "TABLE5", "mil_f_8785c_level"]

#: paper Table 5 (label, alpha_com deg, alpha deg, type)
TABLE5 = [(1, 15.05, 15.05, "Hopf"), (2, 15.08, 15.20, "Periodic fold"), (3, 11.71, 17.21, "Periodic fold"),
          (4, 11.76, 17.76, "Period doubling"), (5, 11.98, 19.30, "Period doubling"), (6, 12.02, 19.93, "Periodic fold"),
          (7, 12.01, 21.22, "Periodic fold"), (8, 11.87, 19.62, "Period doubling"), (9, 11.80, 18.52, "Period doubling"),
          (10, 15.40, 17.35, "Period doubling"), (11, 15.72, 17.36, "Period doubling")]
TYPE_NAMES = {"HB": "Hopf", "LP": "Fold", "BP": "Branch point", "LPC": "Periodic fold", "PD": "Period doubling",
              "NS": "Neimark-Sacker"}


def mil_f_8785c_level(zeta, wn, n_alpha):
    """Short-period level, MIL-F-8785C Cat. A: damping (Table IV) and CAP = wn^2/(n/alpha) (Fig. 1).

    Level 1: 0.35 <= zeta <= 1.30 and 0.28 <= CAP <= 3.6 (wn >= 1 rad/s); Level 2: 0.25 <= zeta <= 2.0
    and 0.16 <= CAP <= 10; Level 3: zeta >= 0.15; otherwise 4 (worse than Level 3).
    """
    cap = wn ** 2 / n_alpha
    if 0.35 <= zeta <= 1.30 and 0.28 <= cap <= 3.6 and wn >= 1.0:
        return 1
    if 0.25 <= zeta <= 2.0 and 0.16 <= cap <= 10.0:
        return 2
    if zeta >= 0.15:
        return 3
    return 4


def _gain_figure(sched, title):
    import matplotlib.pyplot as plt

    g = sched.gain_table()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    a = np.asarray(sched.alpha_com_deg)
    for c, v in g.items():
        if np.any(np.asarray(v) != 0):
            ax.plot(a, v, label=c)
    ax.set_xlabel("alpha_com, deg")
    ax.set_ylabel("gain (SI: rad/rad, rad/(rad/s), ...)")
    ax.legend(fontsize=6, ncol=2)
    ax.set_title(title)
    return fig


def scas_c0_study(report=None, data=None, periodic=True, pd_depth=1, cp_range=(-10.0, 25.0), quick=False):
    """C0/C1/C2 + SCAS-C0 in alpha_com (Figs. 13-16, Table 5)."""
    t0 = time.perf_counter()
    sched = design_schedule("scas-c0", aircraft("C0", data=data),
                            alpha_com_deg=np.arange(-10, 20.001, 0.5 if quick else 0.25))
    t_sched = time.perf_counter() - t0
    studies = {}
    for cfg in ("C0", "C1", "C2"):
        cl = closed_loop(aircraft(cfg, data=data), "scas-c0", schedule=sched)
        studies[cfg] = run_bifurcation(closed_loop_problem(cl, cp_range_deg=cp_range, label=f"{cfg}+SCAS-C0"),
                                       periodic=periodic and cfg == "C2", pd_depth=pd_depth,
                                       po_p_window_deg=(cp_range[0], cp_range[1] + 5))
    # placed eigenvalues of C0+SCAS-C0 at every breakpoint
    cl0 = closed_loop(aircraft("C0", data=data), "scas-c0", schedule=sched)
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
    cross = pd.concat([crosscheck_table(st.equilibrium, f"{c}+SCAS-C0", "alpha_com") for c, st in studies.items()],
                      ignore_index=True)
    out = {"schedule": sched, "studies": studies, "table5": t5, "sp_errors": np.asarray(errs), "crosscheck": cross,
           "seconds": {"schedule": t_sched, **{c: sum(st.seconds.values()) for c, st in studies.items()}}}
    if report is not None:
        import matplotlib.pyplot as plt

        report.section("SCAS-C0 (rigid-body EA law) on C0, C1 and C2 (Sec. V.A/V.C, Figs. 12-16, Table 5)")
        report.text(
            f"Gains designed by eigenstructure assignment on C0 at {len(sched.alpha_com_deg)} alpha_com breakpoints "
            f"({t_sched:.2f} s); short period placed at -1.5 +- 1.5i, integrator at -1.0, actuator 20/(s+20) free. "
            f"Placed short period on C0 + SCAS-C0 at the breakpoints: max relative error {max(errs):.1e}. "
            "Continuation in alpha_com from -10 deg, extended to 25 deg past the data range (as the paper does).")
        report.figure(_gain_figure(sched, "Fig. 14: SCAS-C0 gains vs alpha_com"), "Fig. 14 analogue: SCAS-C0 gain schedule")
        fig, axs = plt.subplots(1, 3, figsize=(13, 4))
        for ax, (cfg, st) in zip(axs, studies.items()):
            study_figure(st, f"{cfg}+SCAS-C0", ax=ax)
        report.figure(fig, "Figs. 13/15 analogues: alpha vs alpha_com (solid stable, dashed unstable; circles: LCO "
                           "maxima, filled stable / empty unstable)")
        if len(studies["C2"].periodic):
            fig, ax = plt.subplots(figsize=(7, 4.5))
            hb = [s["cp"] for s in studies["C2"].special_points() if s["type"] == "HB"]
            lo, hi = (min(hb) - 1.0, max(hb) + 1.0) if hb else (10, 20)
            study_figure(studies["C2"], "Fig. 16: C2+SCAS-C0, magnified", ax=ax, xlim=(lo, hi))
            report.figure(fig, "Fig. 16 analogue: magnified view of the Hopf/LCO region")
        report.table(t5, "Table 5 analogue: every special point of the SCAS-C0 closed loops (alpha of periodic "
                         "points = orbit maximum)")
        report.table(pd.DataFrame(TABLE5, columns=["label", "alpha_com_deg", "alpha_deg", "type"]),
                     "Paper Table 5 (for comparison)")
    return out


def time_history_study(report=None, data=None, c2=None, quick=False):
    """Figs. 17-20 time histories of C2+SCAS-C0 and the Fig. 19 slow ramp; LCO vs periodic branch."""
    import matplotlib.pyplot as plt

    cl = closed_loop(aircraft("C2", data=data), "scas-c0", schedule=c2["schedule"] if c2 else None)
    runs = {}
    t_end = 150.0 if quick else 300.0
    runs["A (3.45 deg)"] = simulate(cl, alpha_com_deg=3.45, t_end=t_end, perturb={"alpha": math.radians(2.0)})
    runs["B (16.5 deg)"] = simulate(cl, alpha_com_deg=16.5, t_end=t_end, perturb={"alpha": math.radians(0.5)})
    runs["C (12.5 deg)"] = simulate(cl, alpha_com_deg=12.5, t_end=t_end, perturb={"alpha": math.radians(3.0)})
    ramp = Ramp(14.8, 15.5, 15e-6) if not quick else Ramp(14.8, 14.81, 15e-6)
    t0 = time.perf_counter()
    rdf = simulate(cl, ramp=ramp, method="Radau", rtol=1e-8, atol=1e-10)
    t_ramp = time.perf_counter() - t0
    # LCO at B vs periodic branch (interpolated at alpha_com = 16.5 on the stable part)
    cmp = None
    if c2 and c2["studies"]["C2"].periodic:
        st = c2["studies"]["C2"]
        df = st.periodic_points(st.periodic[0][1])
        df = df[df["stable"]].sort_values("cp")
        b = runs["B (16.5 deg)"]
        lco = lco_from_history(b["t"], b["alpha_deg"], t_min=0.6 * t_end)
        if len(df) >= 2 and df["cp"].min() <= 16.5 <= df["cp"].max():
            amax = float(np.interp(16.5, df["cp"], df["alpha_deg"]))
            amin = float(np.interp(16.5, df["cp"], df["alpha_min_deg"]))
            per = float(np.interp(16.5, df["cp"], df["period_s"]))
            cmp = pd.DataFrame([
                {"quantity": "max alpha, deg", "simulation": lco["max"], "periodic branch": amax},
                {"quantity": "min alpha, deg", "simulation": lco["min"], "periodic branch": amin},
                {"quantity": "amplitude (max-min), deg", "simulation": lco["max"] - lco["min"], "periodic branch": amax - amin},
                {"quantity": "period, s", "simulation": lco["period"], "periodic branch": per},
            ])
            cmp["relative difference"] = (cmp["simulation"] - cmp["periodic branch"]) / cmp["periodic branch"]
    out = {"runs": runs, "ramp": rdf, "ramp_seconds": t_ramp, "lco_compare": cmp, "ramp_spec": ramp}
    if report is not None:
        report.section("Time histories of C2+SCAS-C0 (Figs. 17-20)")
        report.text(
            "scipy solve_ivp, LSODA (Adams/BDF switching) at rtol 1e-8, atol 1e-10 for the constant-command runs; "
            f"the slow ramp (alpha_com {ramp.start_deg} -> {ramp.end_deg} deg at {ramp.rate_degps:g} deg/s, "
            f"{ramp.duration_s:.0f} s of flight) with Radau and the analytic closed-loop Jacobian, {t_ramp:.1f} s wall. "
            "Points: A = 3.45 deg (started 2 deg off trim), B = 16.5 deg (0.5 deg off trim), C = 12.5 deg "
            "(3 deg off trim).")
        fig, axs = plt.subplots(len(runs), 1, figsize=(8, 2.4 * len(runs)), sharex=True)
        for ax, (k, df) in zip(axs, runs.items()):
            ax.plot(df["t"], df["alpha_deg"], lw=0.8)
            ax.set_ylabel("alpha, deg")
            ax.set_title(f"alpha_com = {k}", fontsize=8)
        axs[-1].set_xlabel("t, s")
        report.figure(fig, "Figs. 17, 18, 20 analogues: responses at points A, B and C")
        fig, ax = plt.subplots(figsize=(8, 3))
        ax.plot(rdf["alpha_com_deg"], rdf["alpha_deg"], lw=0.5)
        ax.set_xlabel("alpha_com, deg")
        ax.set_ylabel("alpha, deg")
        ax.set_title("Fig. 19: slow ramp of alpha_com")
        report.figure(fig, "Fig. 19 analogue: alpha during the quasi-steady alpha_com ramp")
        if cmp is not None:
            report.table(cmp, "LCO at point B: simulation (last 40% of the run) vs periodic branch")
    return out


def scas_c1_study(report=None, data=None, quick=False):
    """C1/C2 + SCAS-C1 (Figs. 21-22): stability over alpha_com, handling qualities vs Table 4 / MIL-F-8785C."""
    import matplotlib.pyplot as plt

    t0 = time.perf_counter()
    sched = design_schedule("scas-c1", aircraft("C1", data=data),
                            alpha_com_deg=np.arange(-10, 20.001, 1.0 if quick else 0.25))
    t_sched = time.perf_counter() - t0
    studies, hq = {}, []
    for cfg in ("C1", "C2"):
        ac = aircraft(cfg, data=data)
        cl = closed_loop(ac, "scas-c1", schedule=sched)
        studies[cfg] = run_bifurcation(closed_loop_problem(cl, cp_range_deg=(-10.0, 20.0), label=f"{cfg}+SCAS-C1"))
        # n/alpha (g per rad) at the trim, for the CAP criterion
        for a in np.arange(-10, 20.001, 2.5 if quick else 1.0):
            sysl = cl.linearize(float(a))
            mt = modes(sysl)
            sp = mt[mt["name"] == "short period"]
            if not len(sp):
                continue
            r = sp.iloc[0]
            tp = ac.trim(alpha_deg=float(a))
            A, _ = ac.jacobian(tp.x, tp.u)
            n_alpha = -A[0, 0] * ac.V / 9.80665  # (qbar S CL_alpha / M) / g, per rad
            e1 = mt[mt["name"] == "elastic 3"]
            hq.append({"config": cfg, "alpha_com_deg": float(a), "sp_real": r["real"], "sp_imag": r["imag"],
                       "sp_wn": r["wn"], "sp_zeta": r["zeta"], "CAP": r["wn"] ** 2 / n_alpha,
                       "level": mil_f_8785c_level(r["zeta"], r["wn"], n_alpha),
                       "elastic3_zeta": float(e1["zeta"].iloc[0]) if len(e1) else np.nan,
                       "max_real_part": float(np.max(np.linalg.eigvals(np.asarray(sysl.A)).real))})
    hq = pd.DataFrame(hq)
    stab = {c: bool(st.equilibrium_points()["stable"].all()) for c, st in studies.items()}
    out = {"schedule": sched, "studies": studies, "hq": hq, "stable_everywhere": stab, "schedule_seconds": t_sched}
    if report is not None:
        report.section("SCAS-C1 (full-state EA law) on C1 and C2 (Sec. V.B/V.D, Figs. 21-22, Table 4)")
        report.text(
            "Gains by eigenstructure assignment on C1 (Table 4 eigenvalues; elastic eigenvectors with zero pitch-rate "
            f"component; short-period eigenvector with least elastic content), {t_sched:.1f} s for the schedule. "
            "Stable over the whole alpha_com range: " + ", ".join(f"{c}: {'yes' if v else 'NO'}" for c, v in stab.items())
            + ". Handling qualities: short-period damping and CAP against MIL-F-8785C Category A levels.")
        report.figure(_gain_figure(sched, "Fig. 21: SCAS-C1 gains vs alpha_com"), "Fig. 21 analogue: SCAS-C1 gains")
        fig, axs = plt.subplots(1, 2, figsize=(11, 4))
        for k, (cfg, st) in enumerate(studies.items()):
            e = st.equilibrium_points()
            plot_branch(axs[0], e["cp"], e["alpha_deg"], e["stable"], color=f"C{k}", label=cfg)
            h = hq[hq["config"] == cfg]
            axs[1].plot(h["alpha_com_deg"], h["sp_zeta"], "o-", ms=3, label=f"{cfg} zeta_sp")
        axs[0].set_xlabel("alpha_com, deg")
        axs[0].set_ylabel("alpha, deg")
        axs[0].legend()
        axs[0].set_title("Fig. 22: C1/C2 + SCAS-C1")
        axs[1].axhline(0.35, color="k", ls=":", label="Level 1 min (0.35)")
        axs[1].set_xlabel("alpha_com, deg")
        axs[1].set_ylabel("short-period damping ratio")
        axs[1].legend(fontsize=7)
        report.figure(fig, "Fig. 22 analogue and short-period damping along alpha_com")
        report.table(hq, "Handling-qualities check along alpha_com (Table 4 target: -1.5 +- 1.5i, zeta 0.70)")
    return out
