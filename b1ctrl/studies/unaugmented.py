"""Sec. IV: unaugmented aircraft, continuation parameter delta_sht (Figs. 6-11, Table 3)."""
from __future__ import annotations

import numpy as np
import pandas as pd

from ..linear import bode, eigenvalue_migration, modes
from ..model import aircraft
from ..plots import bode_figure, migration_figure, plot_branch
from ..trim import trim_folds, trim_sweep

__all__ = ["rigid_study", "TABLE3"]

#: paper Table 3 (type, delta_sht deg, alpha deg, q deg/s)
TABLE3 = [("Fold", -8.75, 5.19, 1.89), ("Fold", -6.12, 12.3, 3.25), ("Fold", -6.75, 15.1, 3.52)]


def rigid_study(report=None, data=None, n_grid=301):
    """C0, delta_sht continuation: folds vs Table 3, stability along the branch, Fig. 7 migration."""
    import matplotlib.pyplot as plt

    ac = aircraft("C0", data=data)
    grid = np.linspace(-10, 20, n_grid)
    sw = trim_sweep(ac, grid)
    A, _ = ac.jacobian(sw.x.T, sw.u.T)
    lam = np.linalg.eigvals(A)
    stable = np.all(lam.real < 0, axis=1)
    folds = trim_folds(ac)
    rows = []
    for k, f in enumerate(folds):
        ref = TABLE3[k] if k < len(TABLE3) else (None, np.nan, np.nan, np.nan)
        rows.append({"label": k + 1, "type": "Fold", "delta_sht_deg": f.delta_sht_deg, "paper_delta_sht_deg": ref[1],
                     "alpha_deg": f.alpha_deg, "paper_alpha_deg": ref[2], "q_degps": f.q_degps,
                     "paper_q_degps": ref[3], "residual": f.residual})
    tab = pd.DataFrame(rows)
    mig = eigenvalue_migration(ac, grid)
    tp = ac.trim(alpha_deg=1.15)
    mt = modes(ac.linearize(tp))
    out = {"folds": tab, "sweep": sw, "stable": stable, "migration": mig, "modes_1.15": mt}
    if report is not None:
        report.section("Unaugmented rigid model C0 (Sec. IV.A, Fig. 6, Table 3, Fig. 7)")
        report.text(
            "Trim branch of the short-period model with delta_sht as continuation parameter. The folds are "
            "located as roots of d(delta_sht)/d(alpha) on the analytic Jacobian (b1ctrl.trim.trim_folds) and "
            "compared with Table 3. The rigid aerodynamic tables are representative (calibrated by "
            "studies/calibrate_rigid.py), so agreement with Table 3 is by calibration, not by the NASA data.")
        report.table(tab, "Table 3: folds of the unaugmented C0 model, workbench vs paper")
        fig, axs = plt.subplots(1, 2, figsize=(10, 4))
        plot_branch(axs[0], sw.delta_sht_deg, sw.alpha_deg, stable)
        plot_branch(axs[1], sw.delta_sht_deg, sw.q_degps, stable)
        for ax, key in zip(axs, ("alpha_deg", "q_degps")):
            ax.plot(tab["delta_sht_deg"], tab[key], "k^")
            for _, r in tab.iterrows():
                ax.annotate(str(r["label"]), (r["delta_sht_deg"], r[key]), xytext=(4, 4), textcoords="offset points")
            ax.set_xlabel("delta_sht, deg")
        axs[0].set_ylabel("alpha, deg")
        axs[1].set_ylabel("q, deg/s")
        fig.suptitle("Fig. 6: C0 bifurcation diagrams (solid stable, dashed unstable)")
        report.figure(fig, "Fig. 6 analogue: C0 trim branch in delta_sht")
        report.figure(migration_figure(mig, "Fig. 7: C0 short-period roots along the trim branch", "alpha, deg",
                                       xlim=(-3, 3), ylim=(-2.5, 2.5)),
                      "Fig. 7 analogue: eigenvalue migration coloured by alpha")
        report.table(mt.drop(columns=["participation"]), "Modes of C0 at alpha = 1.15 deg")
    return out
