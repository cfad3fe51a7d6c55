"""Summary of a sweep: Hopf-onset distributions, fraction with a Hopf in the envelope, sensitivities.

Everything is computed from the results table alone (the spec only names the varied quantities),
so a summary of a resumed or merged sweep is the same as that of one uninterrupted run.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from b1ctrl.report.figures import styled

__all__ = [
    "add_to_report",
    "distribution",
    "fraction_figure",
    "onset_histogram",
    "sensitivity",
    "summarize",
    "tornado_figure",
    "write_report",
]


def distribution(values):
    """Sample statistics of a 1-D array with NaNs dropped (n, mean, std, min, p05, median, p95, max).

    Parameters
    ----------
    values : array_like
        Samples.

    Returns
    -------
    dict
        Floats (None where there are no samples; std None below two samples).

    Examples
    --------
    >>> distribution([1.0, 2.0, float("nan"), 3.0])["median"]
    2.0
    """
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    out = {"n": int(v.size)}
    keys = ("mean", "std", "min", "p05", "median", "p95", "max")
    if not v.size:
        return {**out, **{k: None for k in keys}}
    q = np.percentile(v, [5, 50, 95])
    return {**out, "mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else None,
            "min": float(v.min()), "p05": float(q[0]), "median": float(q[1]), "p95": float(q[2]), "max": float(v.max())}


def sensitivity(df, parameter_names, response="hopf_onset_deg"):
    """Linear-regression slopes of a response on every varied quantity (least squares with intercept).

    Only rows with a finite response take part (for the Hopf onset: samples with a Hopf point in the
    envelope). The tornado effect of a quantity is its slope times the distance from its median to its
    5th and 95th percentile in the sweep.

    Parameters
    ----------
    df : pandas.DataFrame
        Results (columns ``p_<name>`` and ``response``).
    parameter_names : list of str
        Varied quantities.
    response : str
        Column regressed.

    Returns
    -------
    dict
        ``n``, ``r2`` and ``slopes``: a list of ``{name, slope, p05, median, p95, effect_low, effect_high}``
        (response units per unit of the quantity; None when the fit is under-determined).
    """
    ok = df[np.isfinite(df[response].astype(float))] if len(df) else df
    names = [n for n in parameter_names if f"p_{n}" in ok.columns and ok[f"p_{n}"].nunique() > 1]
    out = {"response": response, "n": len(ok), "r2": None, "slopes": []}
    if not names or len(ok) < len(names) + 2:
        return out
    X = np.column_stack([np.ones(len(ok))] + [ok[f"p_{n}"].to_numpy(float) for n in names])
    y = ok[response].to_numpy(float)
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    res = y - X @ coef
    ss = float(np.sum((y - y.mean()) ** 2))
    out["r2"] = 1.0 - float(res @ res) / ss if ss > 0 else None
    for n, b in zip(names, coef[1:]):
        q = np.percentile(ok[f"p_{n}"].to_numpy(float), [5, 50, 95])
        out["slopes"].append({"name": n, "slope": float(b), "p05": float(q[0]), "median": float(q[1]),
                              "p95": float(q[2]), "effect_low": float(b * (q[0] - q[1])),
                              "effect_high": float(b * (q[2] - q[1]))})
    return out


def summarize(df, spec):
    """The sweep summary (JSON-able).

    Parameters
    ----------
    df : pandas.DataFrame
        Results of :func:`b1ctrl.sweep.run`.
    spec : SweepSpec
        The sweep.

    Returns
    -------
    dict
        ``tasks``, ``ok``, ``failed``, ``failures`` (first 20: index, message), ``hopf_fraction`` (of the
        ok tasks, the fraction with a Hopf point in the envelope), ``hopf_onset_deg`` (distribution),
        ``periodic_fold_deg`` (distribution, with ``periodic``), ``margin_stiffness`` (with ``margin``),
        ``by_grid`` (the same per grid point), ``sensitivity`` (:func:`sensitivity`).
    """
    ok = df[df["status"] == "ok"]
    grid_names = [a.name for a in spec.vary]

    def block(sub):
        d = {"tasks": len(sub), "ok": int((sub["status"] == "ok").sum())}
        good = sub[sub["status"] == "ok"]
        d["hopf_fraction"] = float(good["hopf_in_envelope"].mean()) if len(good) else None
        d["hopf_onset_deg"] = distribution(good["hopf_onset_deg"])
        if spec.periodic:
            d["periodic_fold_deg"] = distribution(good["periodic_fold_deg"])
        if spec.margin:
            d["margin_stiffness"] = distribution(good["margin_stiffness"])
        return d

    out = {"config": spec.config, "law": spec.law, "cp": spec.cp, "envelope_deg": list(spec.envelope_deg),
           "parameters": spec.parameter_names, **block(df), "failed": int((df["status"] != "ok").sum())}
    out["failures"] = [{"index": int(r.index), "message": r.message}
                       for r in df[df["status"] != "ok"].head(20).itertuples()]
    out["by_grid"] = []
    if grid_names and len(df):
        for gi, sub in df.groupby("grid_index", sort=True):
            out["by_grid"].append({**{n: float(sub[f"p_{n}"].iloc[0]) for n in grid_names}, **block(sub)})
    out["sensitivity"] = sensitivity(ok, spec.parameter_names)
    if spec.periodic:
        out["sensitivity_periodic_fold"] = sensitivity(ok, spec.parameter_names, "periodic_fold_deg")
    return out


# ---- figures -------------------------------------------------------------------------------------
@styled
def onset_histogram(df, spec, column="hopf_onset_deg", title=""):
    """Histogram of the Hopf onset (or another column), one outline per grid point when there are few.

    Parameters
    ----------
    df : pandas.DataFrame
        Results.
    spec : SweepSpec
        The sweep (names the grid axes).
    column : str
        Column shown, deg.
    title : str
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    ok = df[(df["status"] == "ok") & np.isfinite(df[column].astype(float))]
    v = ok[column].to_numpy(float)
    if not v.size:
        ax.text(0.5, 0.5, "no sample has a Hopf point in the envelope", ha="center", transform=ax.transAxes)
    else:
        bins = np.histogram_bin_edges(v, bins=min(40, max(12, 2 * int(math.sqrt(v.size)))))
        groups = list(ok.groupby("grid_index")) if spec.vary else []
        if 1 < len(groups) <= 8:
            for gi, sub in groups:
                lab = ", ".join(f"{a.name} = {sub[f'p_{a.name}'].iloc[0]:.3g}" for a in spec.vary)
                ax.hist(sub[column].to_numpy(float), bins=bins, histtype="step", lw=1.4, label=lab)
            ax.legend(fontsize=7)
        else:
            ax.hist(v, bins=bins, color="tab:blue", alpha=0.8)
        ax.axvline(np.median(v), color="k", ls="--", lw=0.8)
    ax.set_xlabel(f"{column.replace('_deg', '')} ({spec.cp}), deg")
    ax.set_ylabel("samples")
    ax.set_title(title or f"{spec.config}+{(spec.law or 'open loop').upper()}: {column}")
    return fig


@styled
def fraction_figure(summary, spec):
    """Fraction of samples with a Hopf point in the envelope and onset band against the first grid axis.

    Parameters
    ----------
    summary : dict
        From :func:`summarize` (uses ``by_grid``).
    spec : SweepSpec
        The sweep.

    Returns
    -------
    matplotlib.figure.Figure or None
        None without a grid.
    """
    import matplotlib.pyplot as plt

    if not summary["by_grid"]:
        return None
    g = pd.DataFrame([{**{k: v for k, v in b.items() if not isinstance(v, dict)},
                       **{f"onset_{k}": v for k, v in b["hopf_onset_deg"].items()}} for b in summary["by_grid"]])
    x = spec.vary[0].name
    g = g.groupby(x, sort=True).agg({"hopf_fraction": "mean", "onset_p05": "min", "onset_median": "median",
                                      "onset_p95": "max"}).reset_index()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
    a1.plot(g[x], g["hopf_fraction"], "o-")
    a1.set_ylim(-0.05, 1.05)
    a1.set_xlabel(x)
    a1.set_ylabel("fraction with a Hopf point in the envelope")
    has = g["onset_median"].notna()
    a2.fill_between(g[x][has], g["onset_p05"][has].astype(float), g["onset_p95"][has].astype(float), alpha=0.3,
                    label="5-95 %")
    a2.plot(g[x][has], g["onset_median"][has].astype(float), "o-", label="median")
    a2.set_xlabel(x)
    a2.set_ylabel(f"Hopf onset ({spec.cp}), deg")
    a2.legend(fontsize=7)
    return fig


@styled
def tornado_figure(sens, title="Sensitivity of the Hopf onset"):
    """Tornado chart: change of the response between each quantity's median and its 5 / 95 % values.

    Parameters
    ----------
    sens : dict
        From :func:`sensitivity`.
    title : str
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure or None
        None when there are no slopes.
    """
    import matplotlib.pyplot as plt

    s = sorted(sens["slopes"], key=lambda r: abs(r["effect_high"] - r["effect_low"]))
    if not s:
        return None
    fig, ax = plt.subplots(figsize=(7, 0.5 * len(s) + 1.6))
    y = np.arange(len(s))
    ax.barh(y, [r["effect_low"] for r in s], color="tab:blue", label="quantity at its 5 %")
    ax.barh(y, [r["effect_high"] for r in s], color="tab:orange", label="quantity at its 95 %")
    ax.set_yticks(y, [r["name"] for r in s])
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel(f"change of {sens['response']} from the median, deg (linear fit, R^2 = "
                  + (f"{sens['r2']:.2f})" if sens["r2"] is not None else "n/a)"))
    ax.set_title(title)
    ax.legend(fontsize=7)
    return fig


def _dist_rows(label, d):
    return {"": label, **{k: d[k] for k in ("n", "mean", "std", "min", "p05", "median", "p95", "max")}}


def add_to_report(rep, df, spec, summary, *, title=None, note="", position=None):
    """Add the sweep's section (setup, distributions, fraction, sensitivities, figures) to a Report.

    Parameters
    ----------
    rep : b1ctrl.report.Report
        Report to extend.
    df : pandas.DataFrame
        Results.
    spec : SweepSpec
        The sweep.
    summary : dict
        From :func:`summarize`.
    title : str, optional
        Section title.
    note : str
        Extra sentence(s) at the start of the section.
    position : int, optional
        Insert the section at this index of ``rep.sections`` (default: append).
    """
    law = (spec.law or "open loop").upper()
    rep.section(title or f"Sweep: {spec.config} + {law}, continuation in {spec.cp}", position=position)
    frac = summary["hopf_fraction"]
    on = summary["hopf_onset_deg"]
    text = (f"{summary['tasks']} tasks ({summary['ok']} ok, {summary['failed']} failed): equilibrium continuation in "
            f"{spec.cp} over {spec.cp_range_deg[0]:g}..{spec.cp_range_deg[1]:g} deg"
            + (" with periodic branches" if spec.periodic else "") + "; gains designed on the nominal model. "
            + (f"{100 * frac:.0f} % of the successful samples have a Hopf point with alpha inside "
               f"{spec.envelope_deg[0]:g}..{spec.envelope_deg[1]:g} deg. " if frac is not None else "")
            + (f"Hopf onset: median {on['median']:.2f} deg, 5-95 % {on['p05']:.2f}..{on['p95']:.2f} deg, range "
               f"{on['min']:.2f}..{on['max']:.2f} deg." if on["n"] else "No Hopf point in the envelope."))
    rep.text((note + "\n\n" if note else "") + text)
    setup = [{"quantity": a.name, "target": a.target, "kind": a.kind,
              "values": f"grid {a.start:g}..{a.stop:g}, {a.count} values"} for a in spec.vary]
    setup += [{"quantity": p.name, "target": p.target, "kind": p.kind,
               "values": ", ".join(f"{k} {v:g}" for k, v in p.dist.items() if k != "type") + f" ({p.dist['type']})"
               + (f"; alpha bump {p.alpha_bump_deg[0]:g} +- {p.alpha_bump_deg[1]:g} deg" if p.alpha_bump_deg else "")}
              for p in spec.uncertain]
    if setup:
        rep.table(pd.DataFrame(setup), f"Varied quantities ({spec.samples} Monte Carlo samples, seed {spec.seed})"
                  if spec.samples else "Varied quantities")
    rows = [_dist_rows("Hopf onset, deg", on)]
    if spec.periodic:
        rows.append(_dist_rows("periodic fold, deg", summary["periodic_fold_deg"]))
    if spec.margin:
        rows.append(_dist_rows("flexibility margin (stiffness factor)", summary["margin_stiffness"]))
    rep.table(pd.DataFrame(rows), "Distributions over the successful samples")
    if summary["by_grid"]:
        g = [{**{a.name: b[a.name] for a in spec.vary}, "tasks": b["tasks"], "ok": b["ok"],
              "Hopf in envelope": b["hopf_fraction"], "onset median": b["hopf_onset_deg"]["median"],
              "onset p05": b["hopf_onset_deg"]["p05"], "onset p95": b["hopf_onset_deg"]["p95"]}
             for b in summary["by_grid"]]
        rep.table(pd.DataFrame(g), "Per grid point")
    rep.figure(onset_histogram(df, spec, title=f"Hopf onset, {spec.config}+{law}"),
               "Distribution of the Hopf onset (first Hopf point along the branch inside the envelope; dashed: median)")
    fig = fraction_figure(summary, spec)
    if fig is not None:
        rep.figure(fig, "Fraction of samples with a Hopf point in the envelope, and the onset band, per grid value")
    sens = summary["sensitivity"]
    if sens["slopes"]:
        rep.table(pd.DataFrame(sens["slopes"]), f"Sensitivity of the Hopf onset (linear regression on {sens['n']} "
                  f"samples, R^2 = {sens['r2']:.3f}; slope in deg per unit of the quantity)"
                  if sens["r2"] is not None else "Sensitivity of the Hopf onset")
        rep.figure(tornado_figure(sens), "Tornado chart: onset change between each quantity's median and its 5 / 95 % "
                                         "values (linear regression)")
    if spec.periodic and summary["periodic_fold_deg"]["n"]:
        rep.figure(onset_histogram(df, spec, column="periodic_fold_deg", title="Lowest periodic fold"),
                   "Distribution of the lowest periodic fold (lower edge of the bistable range)")
    if summary["failed"]:
        rep.table(pd.DataFrame(summary["failures"]), "Failed tasks (first 20)")


def write_report(out_dir, df, spec, summary):
    """Write ``sweep_report.html`` and ``sweep_report.pdf`` into ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Folder.
    df : pandas.DataFrame
        Results.
    spec : SweepSpec
        The sweep.
    summary : dict
        From :func:`summarize`.

    Returns
    -------
    (Path, Path)
        The HTML and PDF paths.
    """
    from pathlib import Path

    from b1ctrl.report import Report
    from b1ctrl.version import __version__

    out = Path(out_dir)
    rep = Report(f"b1ctrl sweep: {spec.config} + {(spec.law or 'open loop').upper()}",
                 f"b1ctrl {__version__}; {summary['tasks']} tasks; results in results.parquet")
    add_to_report(rep, df, spec, summary)
    html, pdf = out / "sweep_report.html", out / "sweep_report.pdf"
    rep.write_html(html)
    rep.write_pdf(pdf)
    import matplotlib.pyplot as plt

    plt.close("all")
    return html, pdf
