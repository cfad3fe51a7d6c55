"""Helpers shared by the studies: bifurcation figures from a BifurcationStudy."""
from __future__ import annotations

import numpy as np

from ..plots import bifurcation_figure

__all__ = ["study_figure", "branches_for_plot"]


def branches_for_plot(study, y_key="alpha_deg"):
    eqp = study.equilibrium_points()
    br = [{"kind": "equilibrium", "points": eqp, "label": "equilibria", "color": "C0"}]
    for k, (label, po, _parent) in enumerate(study.periodic):
        br.append({"kind": "periodic", "points": study.periodic_points(po), "label": label, "color": f"C{k + 1}"})
    sp = [dict(s, label=f"{i + 1} {s['type']}") for i, s in enumerate(study.special_points())
          if s.get(y_key) is not None and np.isfinite(s[y_key])]
    return br, sp


def study_figure(study, title="", y_key="alpha_deg", ylabel="alpha, deg", xlim=None, ylim=None, ax=None):
    br, sp = branches_for_plot(study, y_key)
    if xlim is not None and ylim is None:
        # zoom the y axis on what is inside the x window
        ys = np.concatenate([np.asarray(b["points"][y_key], float)[(np.asarray(b["points"]["cp"]) >= xlim[0])
                                                                   & (np.asarray(b["points"]["cp"]) <= xlim[1])]
                             for b in br] + [np.array([np.nan])])
        if np.isfinite(ys).any():
            lo, hi = np.nanmin(ys), np.nanmax(ys)
            pad = 0.1 * max(hi - lo, 0.5)
            ylim = (lo - pad, hi + pad)
    return bifurcation_figure(br, sp, ylabel=ylabel, xlabel=f"{study.problem.cp_name}, deg", title=title,
                              y_key=y_key, xlim=xlim, ylim=ylim, ax=ax)
