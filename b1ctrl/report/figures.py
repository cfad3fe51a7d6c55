"""Figures (matplotlib; headless, no LaTeX) in the paper's conventions.

Bifurcation diagrams: solid stable / dashed unstable equilibria, filled / empty circles for stable
/ unstable periodic-orbit maxima (Fig. 5), labelled special points.
"""
from __future__ import annotations

import io
from pathlib import Path

import functools

import matplotlib.pyplot as plt
import numpy as np

from b1ctrl.errors import InputError
from b1ctrl.fileio import write_atomic

__all__ = ["save_figure", "figure_png_bytes", "bode_figure", "root_locus_figure", "migration_figure",
           "plot_branch", "bifurcation_figure", "study_figure", "branches_for_plot", "styled", "STYLE"]

#: The house style, applied inside each figure function with ``plt.rc_context`` (global rcParams and the
#: backend are left alone; the CLI entry point selects Agg).
STYLE = {"figure.dpi": 100, "savefig.dpi": 110, "font.size": 9, "axes.grid": True, "grid.alpha": 0.3,
         "text.usetex": False}
#: Resolution of saved raster figures, dpi.
SAVE_DPI = 110


def styled(func):
    """Run a figure function inside ``plt.rc_context(STYLE)``."""
    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        with plt.rc_context(STYLE):
            return func(*args, **kwargs)
    return wrapper


def save_figure(fig, path):
    """Save a figure atomically; the format follows the suffix (.png, .pdf, .svg)."""
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("png", "pdf", "svg"):
        raise InputError(f"figure file {path}: unsupported suffix '.{fmt}' (use .png, .pdf or .svg)")
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, bbox_inches="tight", dpi=SAVE_DPI)
    plt.close(fig)
    write_atomic(path, buf.getvalue())
    return path


def figure_png_bytes(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches="tight", dpi=SAVE_DPI)
    return buf.getvalue()


@styled
def bode_figure(results, title=""):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for r in results:
        a1.semilogx(r.omega, r.mag_db, label=r.label)
        a2.semilogx(r.omega, r.phase_deg, label=r.label)
    a1.set_ylabel("magnitude, dB")
    a2.set_ylabel("phase, deg")
    a2.set_xlabel("frequency, rad/s")
    a1.legend()
    a1.set_title(title)
    return fig


@styled
def root_locus_figure(k, roots, title=""):
    fig, ax = plt.subplots(figsize=(6, 5))
    sc = None
    for j in range(roots.shape[1]):
        sc = ax.scatter(roots[:, j].real, roots[:, j].imag, c=k, s=4, cmap="viridis")
    ax.plot(roots[0].real, roots[0].imag, "kx", label="k = %.3g" % k[0])
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("real, 1/s")
    ax.set_ylabel("imag, rad/s")
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="gain k")
    ax.legend()
    ax.set_title(title)
    return fig


@styled
def migration_figure(df, title="", cp_label="continuation parameter", xlim=None, ylim=None):
    """Eigenvalue migration coloured by the continuation parameter (Fig. 7 style)."""
    fig, ax = plt.subplots(figsize=(6.5, 5))
    sc = ax.scatter(df["real"], df["imag"], c=df["cp"], s=6, cmap="viridis")
    fig.colorbar(sc, ax=ax, label=cp_label)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("real, 1/s")
    ax.set_ylabel("imag, rad/s")
    if xlim:
        ax.set_xlim(xlim)
    if ylim:
        ax.set_ylim(ylim)
    ax.set_title(title)
    return fig


def plot_branch(ax, cp, y, stable, color="C0", label=None):
    """Equilibrium branch: solid where stable, dashed where unstable."""
    cp = np.asarray(cp)
    y = np.asarray(y)
    st = np.asarray(stable, dtype=bool)
    first = True
    start = 0
    for i in range(1, len(cp) + 1):
        if i == len(cp) or st[i] != st[start]:
            seg = slice(start, min(i + 1, len(cp)))
            ax.plot(cp[seg], y[seg], "-" if st[start] else "--", color=color,
                    label=label if first else None, lw=1.4)
            first = False
            start = i
    return ax


@styled
def bifurcation_figure(branches, special=(), ylabel="alpha, deg", xlabel="continuation parameter, deg",
                       title="", y_key="alpha_deg", xlim=None, ylim=None, ax=None):
    """Bifurcation diagram in the paper's convention (Fig. 5).

    Parameters
    ----------
    branches : list of dict
        Each ``{"kind": "equilibrium"|"periodic", "points": DataFrame-like with 'cp', y_key,
        'stable'}`` (periodic: y is the orbit maximum).
    special : list of dict
        ``{"type", "cp", y_key, "label"}``.
    """
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(7, 4.8))
    else:
        fig = ax.figure
    ci = 0
    for br in branches:
        pts = br["points"]
        cp = np.asarray(pts["cp"], dtype=float)
        y = np.asarray(pts[y_key], dtype=float)
        st = np.asarray(pts["stable"], dtype=bool)
        col = br.get("color", f"C{ci % 10}")
        ci += 1
        if br["kind"] == "equilibrium":
            plot_branch(ax, cp, y, st, color=col, label=br.get("label"))
        else:
            ax.scatter(cp[st], y[st], s=10, facecolors=col, edgecolors=col, label=br.get("label"))
            ax.scatter(cp[~st], y[~st], s=10, facecolors="none", edgecolors=col)
    for sp in special:
        ax.plot(sp["cp"], sp[y_key], "k^" if sp["type"] in ("LP", "LPC") else "ks", ms=5)
        ax.annotate(sp.get("label", sp["type"]), (sp["cp"], sp[y_key]), textcoords="offset points",
                    xytext=(4, 4), fontsize=8)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if xlim:
        ax.set_xlim(xlim)
    if ylim:
        ax.set_ylim(ylim)
    if title:
        ax.set_title(title)
    if any(br.get("label") for br in branches):
        ax.legend(fontsize=8)
    return fig

def branches_for_plot(study, y_key="alpha_deg"):
    eqp = study.equilibrium_points()
    br = [{"kind": "equilibrium", "points": eqp, "label": "equilibria", "color": "C0"}]
    for k, (label, po, _parent) in enumerate(study.periodic):
        br.append({"kind": "periodic", "points": study.periodic_points(po), "label": label, "color": f"C{k + 1}"})
    sp = [dict(s, label=f"{i + 1} {s['type']}") for i, s in enumerate(study.special_points())
          if s.get(y_key) is not None and np.isfinite(s[y_key])]
    return br, sp


@styled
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
