"""The main job, ``b1ctrl paper``: every study on the bundled data, HTML + PDF reports and CSVs."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from b1ctrl.paper.reference import TABLE5
from b1ctrl.aircraft import Fleet
from b1ctrl.paper.results import PaperResults
from b1ctrl.report import Report

__all__ = ["run_paper"]


class Progress:
    """Terminal progress lines with elapsed time (stderr, so stdout stays clean)."""

    def __init__(self, total):
        self.total = total
        self.k = 0
        self.t0 = time.perf_counter()

    def step(self, what):
        self.k += 1
        sys.stderr.write(f"[{self.k}/{self.total}] {time.perf_counter() - self.t0:6.1f} s  {what}\n")
        sys.stderr.flush()


def _paper_vs_workbench(r):
    rows = []
    for _, f in r.rigid.folds.iterrows():
        rows.append({"item": f"Table 3 fold {f['label']}: delta_sht / alpha / q",
                     "paper": f"{f['paper_delta_sht_deg']} / {f['paper_alpha_deg']} / {f['paper_q_degps']}",
                     "workbench": f"{f['delta_sht_deg']:.3f} / {f['alpha_deg']:.3f} / {f['q_degps']:.3f}",
                     "reason if different": "rigid tables calibrated to Table 3 (representative data)"})
    fl = r.flex
    rows.append({"item": "C2 unstable above alpha (Sec. IV.B)", "paper": "4.5 deg",
                 "workbench": f"{fl.onset['C2']:.2f} deg",
                 "reason if different": "constant strip-theory coefficients cannot remove folds 2-3 and keep fold 1 at 4.5 deg "
                                        "(docs/elastic_coupling.md)"})
    for k, (lam_p, name) in enumerate(zip(["-0.52+12.4i", "-2.67+17.8i", "-0.44+21.2i", "-0.30+22.0i"],
                                          ["elastic 1", "elastic 2", "elastic 3", "elastic 4"])):
        m = fl.modes["C1"]
        m = m[m["name"] == name]
        got = f"{m['real'].iloc[0]:.2f}+{m['imag'].iloc[0]:.2f}i" if len(m) else "-"
        rows.append({"item": f"Table 4 {name} (C1 open loop, cruise)", "paper": lam_p, "workbench": got,
                     "reason if different": "representative mode shapes; Table 4 values are placed exactly by SCAS-C1"})
    rows.append({"item": "Table 4 short period (SCAS-C1 on C1)", "paper": "-1.50+1.50i, zeta 0.70",
                 "workbench": "placed exactly at every breakpoint (tests/test_scas.py)", "reason if different": ""})
    c2 = r.scas_c0.table5
    c2 = c2[c2["model"] == "C2+SCAS-C0"]
    hb = c2[c2["type"] == "Hopf"]
    for lab, acom, a, typ in TABLE5:
        match = c2[c2["type"] == typ]
        got = "; ".join(f"{v:.2f}" for v in match["alpha_com_deg"]) if len(match) else "not found"
        rows.append({"item": f"Table 5 #{lab} {typ}", "paper": f"alpha_com {acom} / alpha {a}", "workbench": got,
                     "reason if different": "" if len(match) else "structure differs with the representative data"})
    so = r.softer
    if so is not None:
        t = so.table
        rows.append({"item": f"Table 5 #1-#3 on C1x{so.k:g}+SCAS-C0 (near the GH point)",
                     "paper": "Hopf 15.05; periodic folds 15.08, 11.71",
                     "workbench": "Hopf " + ", ".join(f"{v:.2f}" for v in t[t["type"] == "Hopf"]["alpha_com_deg"])
                     + "; folds " + ", ".join(f"{v:.2f}" for v in t[t["type"] == "Periodic fold"]["alpha_com_deg"]
                                               .drop_duplicates().round(3)),
                     "reason if different": "stiffness 10 % below C2: the shipped C2 is further from the GH point"})
    if len(hb):
        rows.append({"item": "C2+SCAS-C0 Hopf criticality", "paper": "supercritical",
                     "workbench": ", ".join("supercritical" if v < 0 else "subcritical" for v in hb["l1"]),
                     "reason if different": ""})
    return pd.DataFrame(rows).drop_duplicates(subset=["item"])


def _findings(rep, r):
    """Executive summary computed from the results: where each design degrades and why."""
    lines = []
    c0 = r.rigid.folds
    lines.append(f"Unaugmented C0: {len(c0)} folds at alpha = " + ", ".join(f"{a:.2f}" for a in c0["alpha_deg"])
                 + " deg (Table 3: 5.19, 12.3, 15.1); unstable over most of the range above the first fold.")
    on = r.flex.onset
    lines.append("Unaugmented flexible models lose stability earlier: first unstable trim at alpha = "
                 + ", ".join(f"{c} {v:.2f} deg" for c, v in on.items()) + ".")
    t5 = r.scas_c0.table5
    for mdl in ("C0+SCAS-C0", "C1+SCAS-C0", "C2+SCAS-C0"):
        sub = t5[(t5["model"] == mdl) & (t5["branch"] == "equilibrium")] if len(t5) else t5
        hb = sub[sub["type"] == "Hopf"] if len(sub) else sub
        if len(hb):
            txt = ", ".join(f"{a:.2f} deg ({'supercritical' if l1 < 0 else 'subcritical'}, l1 = {l1:.3g})"
                            for a, l1 in zip(hb["alpha_com_deg"], hb["l1"]))
            lines.append(f"{mdl}: the equilibrium loses stability through Hopf bifurcation(s) at alpha_com = {txt}: "
                         "the rigid-body design does not account for the low-frequency elastic mode.")
        else:
            lines.append(f"{mdl}: stable equilibria over the whole alpha_com window (no bifurcation).")
    spt = r.scas_c0.sp_track
    for mdl, g in spt.groupby("model"):
        g = g[(g["alpha_com_deg"] >= -10) & (g["alpha_com_deg"] <= 20)]
        if len(g):
            k = int(np.argmin(g["sp_zeta"].to_numpy()))
            lines.append(f"{mdl}: short-period damping ranges {g['sp_zeta'].min():.2f}-{g['sp_zeta'].max():.2f} "
                         f"(design 0.707), lowest at alpha_com = {g['alpha_com_deg'].iloc[k]:.1f} deg.")
    po = r.scas_c0.studies["C2"].periodic
    if po:
        st = r.scas_c0.studies["C2"]
        df = st.periodic_points(po[0][1])
        lines.append(f"C2+SCAS-C0 LCO: up to {df['alpha_deg'].max():.2f} deg maximum alpha "
                     f"(amplitude {(df['alpha_deg'] - df['alpha_min_deg']).max():.2f} deg), period "
                     f"{df['period_s'].min():.2f}-{df['period_s'].max():.2f} s; stable on "
                     f"{100 * df['stable'].mean():.0f} % of the branch.")
    m = r.margin
    if m is not None and np.isfinite(m.margin_k):
        gh = m.gh
        lines.append(f"Flexibility margin of SCAS-C0: Hopf points inside alpha_com -10..20 deg exist only for stiffness "
                     f"factors k <= {m.margin_k:.3f} on the C1 frequencies (C2 is k = 0.5)"
                     + (f"; the Hopf turns subcritical below k = {gh['stiffness'].max():.3f} (GH point)" if len(gh) else "")
                     + ".")
    so = r.softer
    if so is not None:
        t = so.table
        fl = t[(t["type"] == "Periodic fold")]
        lines.append(f"At stiffness k = {so.k:g} (just on the supercritical side of the GH point k = {so.k_gh:.3f}) "
                     "SCAS-C0 shows the paper's Table 5 structure: Hopf at "
                     + ", ".join(f"{v:.2f}" for v in t[t["type"] == "Hopf"]["alpha_com_deg"]) + " deg, periodic folds at "
                     + ", ".join(f"{v:.2f}" for v in fl["alpha_com_deg"].drop_duplicates().round(3)) + " deg; " + so.note + ".")
    hq = r.scas_c1.hq
    for cfg, g in hq.groupby("config"):
        worst = g.loc[g["sp_zeta"].idxmin()]
        lines.append(f"{cfg}+SCAS-C1: stable everywhere = {r.scas_c1.stable_everywhere[cfg]}; short-period "
                     f"damping {g['sp_zeta'].min():.2f}-{g['sp_zeta'].max():.2f}, MIL-F-8785C level "
                     f"{int(g['level'].min())}-{int(g['level'].max())} (worst at alpha_com = {worst['alpha_com_deg']:.1f} deg).")
    rep.section("Findings: where the designs degrade and why", position=0)
    rep.text("\n\n".join(lines))


def run_paper(out_dir="reports", quick=False, data=None):
    """Run the studies and write ``b1ctrl_report.html``, ``b1ctrl_report.pdf`` and CSV data to out_dir.

    Parameters
    ----------
    out_dir : path-like
        Output folder.
    quick : bool
        Coarser grids and shorter runs (tests, smoke runs).
    data : path-like, optional
        Data directory (default: the bundled B-1-like data).
    """
    from b1ctrl.version import __version__
    from b1ctrl.fileio import write_atomic
    from b1ctrl.paper.augmented import scas_c0_study, scas_c1_study, time_history_study
    from b1ctrl.paper.unaugmented import flexible_study, rigid_study

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    rep = Report("b1ctrl: flexible B-1-like aircraft, bifurcation and control-law study",
                 f"b1ctrl {__version__}; representative data (README: published vs representative)")
    from concurrent.futures import ProcessPoolExecutor

    from b1ctrl.paper.augmented import flexibility_margin_study, ramp_job, simulation_grid, softer_c2_study

    fleet = Fleet(data)  # the data directory is read and validated once for every study
    prog = Progress(11)
    r = PaperResults()
    # the 46,700 s Fig. 19 ramp is the longest single task: run it on the second core meanwhile
    pool = ProcessPoolExecutor(max_workers=1)
    ramp_future = pool.submit(ramp_job, data, quick)
    prog.step("unaugmented C0 (Table 3, Figs. 6-7); Fig. 19 ramp started in a worker process")
    r.rigid = rigid_study(rep, data=fleet)
    prog.step("unaugmented C1/C2 (Figs. 8-11)")
    r.flex = flexible_study(rep, data=fleet)
    prog.step("SCAS-C0 on C0/C1/C2, periodic orbits, PD switching (Figs. 13-16, Table 5)")
    r.scas_c0 = scas_c0_study(rep, data=fleet, quick=quick)
    prog.step("flexibility margin: two-parameter Hopf curve in (alpha_com, stiffness)")
    r.margin = flexibility_margin_study(rep, data=fleet, c2=r.scas_c0)
    prog.step("Table 5 structure near the generalised-Hopf point of the stiffness family")
    r.softer = softer_c2_study(rep, data=fleet, c2=r.scas_c0, margin=r.margin,
                                  t_end=150.0 if quick else 300.0)
    prog.step("SCAS-C1 on C1/C2 (Figs. 21-22, handling qualities)")
    r.scas_c1 = scas_c1_study(rep, data=fleet, quick=quick)
    prog.step("control laws compared: SCAS-C0/C1/C2/RB margins, handling qualities, flexibility margin")
    from b1ctrl.paper.control_laws_comparison import control_laws_comparison

    m0 = r.margin
    r.laws = control_laws_comparison(
        rep, data=data, quick=quick, schedules={"scas-c0": r.scas_c0.schedule, "scas-c1": r.scas_c1.schedule},
        known={"scas-c0": {"k_margin": m0.margin_k, "curve": m0.curve, "status": m0.status, "seconds": m0.seconds}},
        c2_studies={"scas-c0": r.scas_c0.studies["C2"], "scas-c1": r.scas_c1.studies["C2"]})
    prog.step("grid of constant-alpha_com simulations (efficiency comparison)")
    grid = fleet.alpha_grid_deg(6.0 if quick else 2.0)
    r.grid, t_grid = simulation_grid(fleet, r.scas_c0, grid, t_end=60.0 if quick else 120.0)
    prog.step("time histories; waiting for the Fig. 19 ramp")
    ramp_result = ramp_future.result()
    pool.shutdown()
    r.th = time_history_study(rep, data=fleet, c2=r.scas_c0, quick=quick, ramp_result=ramp_result)
    prog.step("cross-checks, efficiency, tables")
    rep.section("Linear prediction vs continuation (cross-check)")
    cross = pd.concat([r.rigid.crosscheck, r.flex.crosscheck, r.scas_c0.crosscheck], ignore_index=True)
    rep.text("For each special point of an equilibrium branch: where an eigenvalue of the linearizations along the "
             "branch crosses the imaginary axis (interpolated between branch points: what a classical analysis on a "
             "grid of trims predicts) beside the refined continuation result. What only the nonlinear analysis adds: "
             "Hopf criticality (l1), LCO amplitudes and periods, folds of periodic orbits and bistable ranges, "
             "period doubling.")
    rep.table(cross, "Cross-check: linear prediction vs continuation (deg)")
    # efficiency (Sec. V.C claim)
    c2s = r.scas_c0.studies["C2"]
    t_cont = sum(c2s.seconds.values())
    th = r.th
    ratio = (th.ramp_seconds + t_grid) / t_cont
    eff = pd.DataFrame([
        {"task": "continuation of the C2+SCAS-C0 diagram (equilibria + periodic + PD)", "seconds": t_cont},
        {"task": f"Fig. 19 ramp simulation ({th.ramp_spec.duration_s:.0f} s of flight)", "seconds": th.ramp_seconds},
        {"task": f"grid of {len(grid)} constant-alpha_com simulations ({'60' if quick else '120'} s of flight each)",
         "seconds": t_grid},
        {"task": "ratio simulation effort / continuation", "seconds": ratio},
    ])
    rep.section("Efficiency: continuation vs simulation (Sec. V.C, Conclusions)")
    rep.text(f"Measured in this run. The simulations together cost {ratio:.1f} times the continuation, and still "
             "show only the attracting solutions: unstable equilibria and unstable LCOs are invisible to them.")
    rep.table(eff, "Wall-clock seconds on this machine")
    rep.table(r.grid, "What the simulation grid sees: attractor extent after 70 % of each run")
    _findings(rep, r)
    rep.section("Paper vs workbench")
    rep.text("Every number of Tables 3-5 beside the workbench's, with the reason wherever they differ. The bundled data "
             "are representative (the NASA B-1 tables are not public).")
    pvw = _paper_vs_workbench(r)
    rep.table(pvw, "Paper vs workbench")
    # CSV outputs
    r.scas_c0.schedule.to_csv(out / "schedule_scas_c0.csv")
    r.scas_c1.schedule.to_csv(out / "schedule_scas_c1.csv")
    for name, st in [("c0_open_loop", r.rigid.study)] + \
            [(f"{c.lower()}_scas_c0", s) for c, s in r.scas_c0.studies.items()]:
        write_atomic(out / f"branch_{name}.csv", st.equilibrium_points().to_csv(index=False))
        for k, (label, po, _p) in enumerate(st.periodic):
            write_atomic(out / f"branch_{name}_periodic{k + 1}.csv", st.periodic_points(po).to_csv(index=False))
    write_atomic(out / "special_points.csv", r.scas_c0.table5.to_csv(index=False))
    write_atomic(out / "crosscheck.csv", cross.to_csv(index=False))
    write_atomic(out / "paper_vs_workbench.csv", pvw.to_csv(index=False))
    for name in ("margins", "hq", "flexibility"):
        write_atomic(out / f"control_laws_{name}.csv", getattr(r.laws, name).to_csv(index=False))
    prog.step("writing reports")
    total = time.perf_counter() - t_start
    rep.subtitle += f"; generated in {total:.0f} s"
    rep.write_html(out / "b1ctrl_report.html")
    n = rep.write_pdf(out / "b1ctrl_report.pdf")
    sys.stderr.write(f"wrote {out / 'b1ctrl_report.html'}, {out / 'b1ctrl_report.pdf'} ({n} pages) in "
                     f"{time.perf_counter() - t_start:.0f} s\n")
    r.pages = n
    r.seconds = total
    return r
