"""Interactive plotly figures for the HTML report (bifurcation diagrams, eigenvalue migration,
gain schedules, time histories).

Conventions as in the paper's Fig. 5: equilibria solid where stable and dashed where unstable,
periodic-orbit maxima as filled (stable) or empty (unstable) circles. The data's validity envelope is
shaded; points outside it are drawn lighter. Hover shows the continuation parameter, the state,
stability and, at special points, their type and eigenvalues (equilibria) or Floquet multipliers
(periodic orbits) where available. Long branches are decimated to keep the HTML small.
"""
from __future__ import annotations

import numpy as np

__all__ = ["bifurcation_plotly", "study_plotly", "migration_plotly", "schedule_plotly", "time_history_plotly",
           "MAX_POINTS"]

#: Largest number of points drawn per trace (branches are decimated evenly, keeping every stability change).
MAX_POINTS = 400

_COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#7f7f7f", "#17becf"]


def _decimate(n, keep_mask=None, max_points=MAX_POINTS):
    idx = np.arange(n)
    if n <= max_points:
        return idx
    sel = set(np.linspace(0, n - 1, max_points).round().astype(int))
    if keep_mask is not None:
        change = np.flatnonzero(np.diff(keep_mask.astype(int)) != 0)
        sel |= set(change) | set(change + 1)
    return np.array(sorted(sel))


def _go():
    import plotly.graph_objects as go

    return go


def _fmt_eigs(eigs, k=4):
    if eigs is None:
        return ""
    eigs = np.asarray(eigs, dtype=complex).ravel()
    eigs = eigs[np.argsort(-eigs.real)][:k]
    minus = "\u2212"
    return ", ".join(f"{e.real:.3g}{'+' if e.imag >= 0 else minus}{abs(e.imag):.3g}i" for e in eigs)


def _segments(st, ins):
    """Runs of constant (stable, inside-validity) along a branch: list of (start, stop, stable, inside)."""
    out, start = [], 0
    n = len(st)
    for i in range(1, n + 1):
        if i == n or st[i] != st[start] or ins[i] != ins[start]:
            out.append((start, min(i + 1, n), bool(st[start]), bool(ins[start])))
            start = i
    return out


def bifurcation_plotly(branches, special=(), *, x_label="continuation parameter [deg]", y_key="alpha_deg",
                       y_label="alpha [deg]", title="", validity_deg=None, x_is_alpha=False, x_range=None):
    """An interactive bifurcation diagram.

    Parameters
    ----------
    branches : list of dict
        ``{"kind": "equilibrium"|"periodic", "points": DataFrame with cp, y_key, stable[, in_validity,
        period_s], "label": str}``.
    special : list of dict
        ``{"type", "cp", y_key, "label"[, "eigenvalues", "l1", "period_s"]}``.
    x_label, y_label : str
        Axis titles with units.
    y_key : str
        Column plotted on the y axis.
    title : str
        Figure title.
    validity_deg : (float, float), optional
        The data's alpha validity window, deg: shaded on the alpha axis (y, and x when ``x_is_alpha``).
    x_is_alpha : bool
        The continuation parameter is an angle of attack (alpha_com): shade the window on x too.
    x_range : (float, float), optional
        Initial x range, deg.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    go = _go()
    fig = go.Figure()
    for k, br in enumerate(branches):
        pts = br["points"]
        col = br.get("color") or _COLORS[k % len(_COLORS)]
        cp = np.asarray(pts["cp"], float)
        y = np.asarray(pts[y_key], float)
        st = np.asarray(pts["stable"], bool)
        ins = np.asarray(pts["in_validity"], bool) if "in_validity" in pts else np.ones(len(cp), bool)
        label = br.get("label") or br["kind"]
        if br["kind"] == "equilibrium":
            first = True
            for a, b, s, inside in _segments(st, ins):
                idx = np.arange(a, b)[_decimate(b - a)]
                fig.add_trace(go.Scatter(
                    x=cp[idx], y=y[idx], mode="lines", name=label, legendgroup=label, showlegend=first,
                    line={"color": col, "dash": "solid" if s else "dash", "width": 2},
                    opacity=1.0 if inside else 0.35,
                    hovertemplate=(f"{label}<br>%{{x:.4g}} deg<br>{y_label}: %{{y:.4g}}<br>"
                                   f"{'stable' if s else 'unstable'}{'' if inside else ' (extrapolated data)'}"
                                   "<extra></extra>")))
                first = False
        else:
            per = np.asarray(pts["period_s"], float) if "period_s" in pts else np.full(len(cp), np.nan)
            idx = _decimate(len(cp))
            for s in (True, False):
                m = idx[st[idx] == s]
                if not len(m):
                    continue
                fig.add_trace(go.Scatter(
                    x=cp[m], y=y[m], mode="markers", name=f"{label} ({'stable' if s else 'unstable'} LCO max)",
                    legendgroup=label,
                    marker={"symbol": "circle" if s else "circle-open", "color": col, "size": 6},
                    customdata=per[m],
                    hovertemplate=(f"{label}<br>%{{x:.4g}} deg<br>{y_label} (orbit max): %{{y:.4g}}<br>"
                                   "period %{customdata:.4g} s<br>" + ("stable" if s else "unstable")
                                   + " periodic orbit<extra></extra>")))
    if special:
        xs, ys, texts, hov = [], [], [], []
        for sp in special:
            v = sp.get(y_key)
            if v is None or not np.isfinite(v):
                continue
            xs.append(sp["cp"])
            ys.append(v)
            texts.append(sp.get("label", sp["type"]))
            extra = []
            if sp.get("l1") is not None and np.isfinite(sp["l1"]):
                extra.append(f"l1 = {sp['l1']:.3g} ({'supercritical' if sp['l1'] < 0 else 'subcritical'})")
            if sp.get("period_s") is not None and np.isfinite(sp["period_s"]):
                extra.append(f"period {sp['period_s']:.4g} s")
            if sp.get("eigenvalues") is not None:
                extra.append(f"{sp.get('eig_name', 'eigenvalues')}: {_fmt_eigs(sp['eigenvalues'])}")
            hov.append(f"{sp.get('label', sp['type'])} ({sp['type']})<br>{sp['cp']:.4g} deg<br>{y_label}: {v:.4g}"
                       + "".join("<br>" + e for e in extra))
        fig.add_trace(go.Scatter(x=xs, y=ys, mode="markers+text", text=texts, textposition="top right",
                                 name="special points", marker={"symbol": "triangle-up", "color": "black", "size": 9},
                                 hovertext=hov, hoverinfo="text"))
    shapes = []
    if validity_deg is not None:
        lo, hi = validity_deg
        if y_key.startswith("alpha"):
            shapes.append({"type": "rect", "xref": "paper", "x0": 0, "x1": 1, "yref": "y", "y0": lo, "y1": hi,
                           "fillcolor": "rgba(120,180,120,0.10)", "line": {"width": 0}, "layer": "below"})
        if x_is_alpha:
            shapes.append({"type": "rect", "yref": "paper", "y0": 0, "y1": 1, "xref": "x", "x0": lo, "x1": hi,
                           "fillcolor": "rgba(120,180,120,0.10)", "line": {"width": 0}, "layer": "below"})
    fig.update_layout(title=title, xaxis_title=x_label, yaxis_title=y_label, shapes=shapes, template="plotly_white",
                      legend={"orientation": "v", "x": 1.02, "y": 1}, margin={"l": 60, "r": 20, "t": 50, "b": 50},
                      hovermode="closest")
    if x_range is not None:
        fig.update_xaxes(range=list(x_range))
    if validity_deg is not None:
        fig.add_annotation(text="shaded: data validity window", xref="paper", yref="paper", x=0, y=1.06,
                           showarrow=False, font={"size": 10, "color": "#4a7"})
    return fig


def _special_with_eigs(study):
    """Special points of a study, numbered as in Table 3 (ascending alpha), with the eigenvalues of the
    Jacobian (equilibrium points) or the Floquet multipliers (periodic points) where available."""
    from b1ctrl.report.figures import number_special_points

    sp = [dict(s) for s in study.special_points()]
    eq = getattr(getattr(study, "equilibrium", None), "special", None)
    jac = getattr(study.problem, "jac", None)
    eq_sp = [s for s in sp if s.get("branch") == "equilibrium"]
    # special_points() lists the equilibrium branch's special rows first and in order
    if eq is not None and jac is not None and len(eq) == len(eq_sp):
        for s, (_, row) in zip(eq_sp, eq.iterrows()):
            try:
                s["eigenvalues"] = np.linalg.eigvals(np.asarray(jac(np.asarray(row["x"], float), float(row["p"])),
                                                                float))
            except (ValueError, TypeError, np.linalg.LinAlgError):
                pass  # hover extras only: the point is still drawn
    for s in sp:
        if s.get("branch") == "equilibrium":
            continue
        for label, po, _parent in getattr(study, "periodic", []):
            pts = getattr(po, "points", None)
            if label != s["branch"] or pts is None or "multipliers" not in pts:
                continue
            j = int(np.argmin(np.abs(np.degrees(pts["p"].to_numpy()) - s["cp"])))
            mu = pts["multipliers"].iloc[j]
            if mu is not None:
                s["eigenvalues"] = mu
                s["eig_name"] = "Floquet multipliers"
    return number_special_points(sp)


def study_plotly(study, *, title="", y_key="alpha_deg", y_label="alpha [deg]", validity_deg=None, x_range=None):
    """Interactive bifurcation diagram of a :class:`~b1ctrl.analysis.BifurcationStudy`.

    Parameters
    ----------
    study : BifurcationStudy
        Equilibrium and periodic branches.
    title : str
        Figure title.
    y_key, y_label : str
        Plotted column and its axis title.
    validity_deg : (float, float), optional
        Data validity window of alpha, deg (default: the study's problem window).
    x_range : (float, float), optional
        Initial x range, deg.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    validity_deg = tuple(study.problem.alpha_window_deg) if validity_deg is None else validity_deg
    br = [{"kind": "equilibrium", "points": study.equilibrium_points(), "label": f"{study.problem.label} equilibria"}]
    for label, po, _parent in study.periodic:
        br.append({"kind": "periodic", "points": study.periodic_points(po), "label": label})
    return bifurcation_plotly(br, _special_with_eigs(study), x_label=f"{study.problem.cp_name} [deg]",
                              y_key=y_key, y_label=y_label, title=title, validity_deg=validity_deg,
                              x_is_alpha=study.problem.cp_name == "alpha_com", x_range=x_range)


def migration_plotly(df, *, title="", cp_label="alpha [deg]", group="mode"):
    """Eigenvalue migration: real vs imaginary part, coloured by the continuation parameter.

    Parameters
    ----------
    df : DataFrame
        Long format with ``real``, ``imag``, ``cp`` and ``mode`` (and optionally ``model``).
    title : str
        Figure title.
    cp_label : str
        Name and unit of ``cp`` for the colour bar and hover.
    group : str
        Column whose values become separate, toggleable traces.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    go = _go()
    fig = go.Figure()
    groups = df.groupby(group) if group in df else [("eigenvalues", df)]
    first = True
    for name, g in groups:
        idx = _decimate(len(g), max_points=2 * MAX_POINTS)
        g = g.iloc[idx]
        fig.add_trace(go.Scatter(
            x=g["real"], y=g["imag"], mode="markers", name=str(name),
            marker={"size": 5, "color": g["cp"], "colorscale": "Viridis", "showscale": first,
                    "colorbar": {"title": cp_label}},
            customdata=g["cp"],
            hovertemplate=(f"{name}<br>{cp_label}: %{{customdata:.4g}}<br>real %{{x:.4g}} 1/s<br>"
                           "imag %{y:.4g} rad/s<extra></extra>")))
        first = False
    fig.add_vline(x=0, line={"color": "black", "width": 1})
    fig.update_layout(title=title, xaxis_title="real [1/s]", yaxis_title="imag [rad/s]", template="plotly_white",
                      legend={"x": 1.15, "y": 1}, hovermode="closest")
    return fig


def schedule_plotly(sched, *, title=""):
    """Gain schedule as grouped panels: one panel per command, one trace per fed-back signal.

    Parameters
    ----------
    sched : GainSchedule
        The schedule (``alpha_com_deg``, ``K``, ``commands``, ``signals``).
    title : str
        Figure title.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    from plotly.subplots import make_subplots

    go = _go()
    a = np.asarray(sched.alpha_com_deg, float)
    K = np.asarray(sched.K, float)
    cmds = list(sched.commands)
    fig = make_subplots(rows=len(cmds), cols=1, shared_xaxes=True, subplot_titles=[f"command {c}" for c in cmds])
    dashes = ["solid", "dash", "dot", "dashdot", "longdash", "longdashdot"]
    for i, c in enumerate(cmds):
        for j, s in enumerate(sched.signals):
            v = K[:, i, j]
            if not np.any(v != 0):
                continue
            fig.add_trace(go.Scatter(x=a, y=v, mode="lines", name=f"{c} \u2190 {s}", legendgroup=c,
                                     line={"color": _COLORS[j % len(_COLORS)], "dash": dashes[(j // len(_COLORS)) % 6]},
                                     hovertemplate=f"{c} \u2190 {s}<br>alpha_com %{{x:.4g}} deg<br>gain %{{y:.4g}} SI"
                                                   "<extra></extra>"), row=i + 1, col=1)
        fig.update_yaxes(title_text="gain [SI]", row=i + 1, col=1)
    fig.update_xaxes(title_text="alpha_com [deg]", row=len(cmds), col=1)
    fig.update_layout(title=title, template="plotly_white", height=300 * len(cmds) + 80, hovermode="closest")
    return fig


def time_history_plotly(runs, *, title="", x="t", y="alpha_deg", x_label="t [s]", y_label="alpha [deg]"):
    """Time histories, one trace per run.

    Parameters
    ----------
    runs : dict
        Run name -> DataFrame with columns ``x`` and ``y``.
    title : str
        Figure title.
    x, y : str
        Plotted columns.
    x_label, y_label : str
        Axis titles with units.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    go = _go()
    fig = go.Figure()
    for k, (name, df) in enumerate(runs.items()):
        idx = _decimate(len(df), max_points=4 * MAX_POINTS)
        d = df.iloc[idx]
        fig.add_trace(go.Scatter(x=d[x], y=d[y], mode="lines", name=str(name),
                                 line={"color": _COLORS[k % len(_COLORS)], "width": 1.2},
                                 hovertemplate=f"{name}<br>{x_label}: %{{x:.5g}}<br>{y_label}: %{{y:.4g}}"
                                               "<extra></extra>"))
    fig.update_layout(title=title, xaxis_title=x_label, yaxis_title=y_label, template="plotly_white",
                      hovermode="x unified")
    return fig

