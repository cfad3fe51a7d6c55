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

__all__ = ["save_figure", "figure_png_bytes", "bbox_for", "bode_figure", "root_locus_figure", "migration_figure",
           "plot_branch", "bifurcation_figure", "study_figure", "branches_for_plot", "styled", "STYLE",
           "schedule_figure", "overlapping_texts", "shade_validity", "number_special_points"]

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
    fig.savefig(buf, format=fmt, bbox_inches=bbox_for(fig), dpi=SAVE_DPI)
    plt.close(fig)
    write_atomic(path, buf.getvalue())
    return path


def figure_png_bytes(fig):
    buf = io.BytesIO()
    fig.savefig(buf, format="png", bbox_inches=bbox_for(fig), dpi=SAVE_DPI)
    return buf.getvalue()


def bbox_for(fig):
    """``bbox_inches`` for saving ``fig``: None for a constrained-layout figure, else "tight".

    Constrained layout already keeps everything it manages a padding (3/72 in) inside the canvas,
    and a tight box costs savefig a second layout-and-draw pass (on the paper's 14 constrained
    figures 6.0 s of saving with it, 4.8 s without). Texts it does not manage are checked: :func:`overlapping_texts` with
    ``outside=`` lists those beyond the canvas, and the report records them
    (:meth:`b1ctrl.report.document.Report.clipped_texts`).
    """
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    return None if isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine) else "tight"


@styled
def bode_figure(results, title=""):
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for r in results:
        a1.semilogx(r.omega, r.mag_db, label=r.label)
        a2.semilogx(r.omega, r.phase_deg, label=r.label)
    a1.set_ylabel("magnitude [dB]")
    a2.set_ylabel("phase [deg]")
    a2.set_xlabel("frequency [rad/s]")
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
    ax.set_xlabel("real [1/s]")
    ax.set_ylabel("imag [rad/s]")
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="gain k [SI]")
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
    ax.set_xlabel("real [1/s]")
    ax.set_ylabel("imag [rad/s]")
    if xlim:
        ax.set_xlim(xlim)
    if ylim:
        ax.set_ylim(ylim)
    ax.set_title(title)
    return fig


def plot_branch(ax, cp, y, stable, color="C0", label=None, inside=None, marker=None):
    """Equilibrium branch: solid where stable, dashed where unstable (Fig. 5), lighter outside the data.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    cp, y : array_like
        Continuation parameter and plotted state along the branch.
    stable : array_like of bool
        Stability of each point.
    color : str
        Line colour.
    label : str, optional
        Legend label (given once).
    inside : array_like of bool, optional
        Point lies inside the data's validity window; points outside are drawn at 35 % opacity.
    marker : str, optional
        Marker drawn sparsely along the line (distinguishes configurations in black-and-white print).

    Returns
    -------
    matplotlib.axes.Axes
    """
    cp = np.asarray(cp)
    y = np.asarray(y)
    st = np.asarray(stable, dtype=bool)
    ins = np.ones(len(cp), bool) if inside is None else np.asarray(inside, dtype=bool)
    first = True
    start = 0
    for i in range(1, len(cp) + 1):
        if i == len(cp) or st[i] != st[start] or ins[i] != ins[start]:
            seg = slice(start, min(i + 1, len(cp)))
            n = seg.stop - seg.start
            ax.plot(cp[seg], y[seg], "-" if st[start] else "--", color=color, alpha=1.0 if ins[start] else 0.35,
                    label=label if first else None, lw=1.4, marker=marker,
                    markevery=max(n // 6, 1) if marker else None, ms=4)
            first = False
            start = i
    return ax


def shade_validity(ax, validity_deg, *, y=True, x=False):
    """Shade the data's alpha validity window on an axis (bifurcation diagrams).

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Target axes.
    validity_deg : (float, float)
        The window, deg (``Aircraft.alpha_valid_deg``).
    y, x : bool
        Shade on the y axis (alpha) and/or the x axis (alpha_com).
    """
    lo, hi = validity_deg
    if y:
        ax.axhspan(lo, hi, color="tab:green", alpha=0.07, lw=0, zorder=0)
    if x:
        ax.axvspan(lo, hi, color="tab:green", alpha=0.07, lw=0, zorder=0)


def number_special_points(special, y_key="alpha_deg"):
    """Label special points as Table 3 does: equilibrium points by ascending alpha, then periodic ones.

    Parameters
    ----------
    special : list of dict
        From ``BifurcationStudy.special_points()``.
    y_key : str
        Key whose ascending order numbers the equilibrium points.

    Returns
    -------
    list of dict
        Copies with a ``label`` ``"<n> <type>"``, in numbering order.
    """
    def key(s):
        v = s.get(y_key)
        v = v if v is not None and np.isfinite(v) else np.inf
        return (s.get("branch", "equilibrium") != "equilibrium", v if s.get("branch", "equilibrium") == "equilibrium"
                else s["cp"])

    ordered = sorted(special, key=key)
    return [dict(s, label=f"{i + 1} {s['type']}") for i, s in enumerate(ordered)]


@styled
def bifurcation_figure(branches, special=(), ylabel="alpha [deg]", xlabel="continuation parameter [deg]",
                       title="", y_key="alpha_deg", xlim=None, ylim=None, ax=None, validity_deg=None,
                       x_is_alpha=False):
    """Bifurcation diagram in the paper's convention (Fig. 5).

    Parameters
    ----------
    branches : list of dict
        Each ``{"kind": "equilibrium"|"periodic", "points": DataFrame-like with 'cp', y_key,
        'stable'}`` (periodic: y is the orbit maximum).
    special : list of dict
        ``{"type", "cp", y_key, "label"}``.
    ylabel, xlabel : str
        Axis labels with units.
    title : str
        Axes title.
    y_key : str
        Plotted column.
    xlim, ylim : (float, float), optional
        Axis limits.
    ax : matplotlib.axes.Axes, optional
        Draw into these axes (default: a new figure).
    validity_deg : (float, float), optional
        The data's alpha window, shaded; branch points flagged ``in_validity = False`` are drawn lighter.
    x_is_alpha : bool
        The continuation parameter is alpha_com: shade the window on x too.

    Returns
    -------
    matplotlib.figure.Figure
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
            ins = np.asarray(pts["in_validity"], dtype=bool) if "in_validity" in pts else None
            plot_branch(ax, cp, y, st, color=col, label=br.get("label"), inside=ins)
        else:
            ax.scatter(cp[st], y[st], s=10, facecolors=col, edgecolors=col, label=br.get("label"))
            ax.scatter(cp[~st], y[~st], s=10, facecolors="none", edgecolors=col)
    for sp in special:
        ax.plot(sp["cp"], sp[y_key], "k^" if sp["type"] in ("LP", "LPC") else "ks", ms=5)
    if validity_deg is not None:
        shade_validity(ax, validity_deg, y=y_key.startswith("alpha"), x=x_is_alpha)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if xlim:
        ax.set_xlim(xlim)
    if ylim:
        ax.set_ylim(ylim)
    if title:
        ax.set_title(title)
    if any(br.get("label") for br in branches):
        from matplotlib.lines import Line2D

        # one entry per branch by colour, and the Fig. 5 line/marker conventions once
        handles = []
        for k, br in enumerate(branches):
            col = br.get("color", f"C{k % 10}")
            if br["kind"] == "equilibrium":
                handles.append(Line2D([], [], color=col, lw=1.4, label=br.get("label") or "equilibria"))
            else:
                handles.append(Line2D([], [], color=col, marker="o", ls="none", ms=4,
                                      label=br.get("label") or "periodic"))
        handles += [Line2D([], [], color="k", ls="-", label="stable"), Line2D([], [], color="k", ls="--",
                                                                            label="unstable")]
        if any(br["kind"] == "periodic" for br in branches):
            handles += [Line2D([], [], color="k", marker="o", ls="none", ms=4, label="stable LCO max"),
                        Line2D([], [], color="k", marker="o", mfc="none", ls="none", ms=4, label="unstable LCO max")]
        ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    _place_labels(ax, [(sp.get("label", sp["type"]), sp["cp"], sp[y_key]) for sp in special])
    return fig


#: Offsets (points) tried in turn for a special-point label until it collides with no other text.
_LABEL_OFFSETS = [(4, 4), (4, -11), (-4, 4), (-4, -11), (6, 12), (6, -19), (-6, 12), (-6, -19), (12, 0), (-12, 0)]


def _place_labels(ax, labels):
    """Annotate points, moving each label to the first offset where it overlaps no other text.

    A label that fits nowhere is left out (the marker stays; tables and the interactive figure
    carry every point).
    """
    if not labels:
        return
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    fig = ax.figure
    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.draw_without_rendering()  # settle the layout so extents are final (no pixels needed)
    r = fig.canvas.get_renderer()
    taken = [t.get_window_extent(r) for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]
    box = ax.get_window_extent(r)
    px_per_pt = fig.dpi / 72.0
    for text, x, y in labels:
        # a label's box at one offset is its box at another, translated (same text, same
        # alignment): one layout per alignment instead of one per offset tried
        ref = {}    # ha -> (annotation, its offset, its box)
        chosen = None
        for dx, dy in _LABEL_OFFSETS:
            ha = "left" if dx >= 0 else "right"
            if ha not in ref:
                a = ax.annotate(text, (x, y), textcoords="offset points", xytext=(dx, dy), fontsize=8, ha=ha)
                ref[ha] = (a, (dx, dy), a.get_window_extent(r))
            a, (rx, ry), rb = ref[ha]
            bb = rb.translated((dx - rx) * px_per_pt, (dy - ry) * px_per_pt)
            inside = box.contains(bb.x0, bb.y0) and box.contains(bb.x1, bb.y1)
            if inside and not any(bb.overlaps(o) for o in taken):
                taken.append(bb)
                chosen = (ha, dx, dy)
                break
        for ha, (a, (rx, ry), _) in ref.items():
            if chosen is None or chosen[0] != ha:
                a.remove()
            elif (chosen[1], chosen[2]) != (rx, ry):
                a.xyann = (chosen[1], chosen[2])   # the kept annotation moved to the offset chosen


def branches_for_plot(study, y_key="alpha_deg"):
    eqp = study.equilibrium_points()
    br = [{"kind": "equilibrium", "points": eqp, "label": "equilibria", "color": "C0"}]
    for k, (label, po, _parent) in enumerate(study.periodic):
        br.append({"kind": "periodic", "points": study.periodic_points(po), "label": label, "color": f"C{k + 1}"})
    sp = [s for s in number_special_points(study.special_points(), y_key)
          if s.get(y_key) is not None and np.isfinite(s[y_key])]
    return br, sp


@styled
def study_figure(study, title="", y_key="alpha_deg", ylabel="alpha [deg]", xlim=None, ylim=None, ax=None):
    """Bifurcation diagram of a study, the data's validity window shaded (see :func:`bifurcation_figure`).

    Parameters
    ----------
    study : BifurcationStudy
        The study.
    title : str
        Axes title.
    y_key, ylabel : str
        Plotted column and its label.
    xlim, ylim : (float, float), optional
        Axis limits (with ``xlim`` only, y zooms on what is inside).
    ax : matplotlib.axes.Axes, optional
        Target axes.

    Returns
    -------
    matplotlib.figure.Figure
    """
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
    return bifurcation_figure(br, sp, ylabel=ylabel, xlabel=f"{study.problem.cp_name} [deg]", title=title,
                              y_key=y_key, xlim=xlim, ylim=ylim, ax=ax,
                              validity_deg=tuple(study.problem.alpha_window_deg),
                              x_is_alpha=study.problem.cp_name == "alpha_com")


@styled
def schedule_figure(sched, title=""):
    """Gain schedule as grouped panels: one panel per command, one line style per fed-back signal.

    Legends sit outside the axes; zero gains are omitted.

    Parameters
    ----------
    sched : GainSchedule
        The schedule (``alpha_com_deg``, ``K`` of shape (N, commands, signals)).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    a = np.asarray(sched.alpha_com_deg, float)
    K = np.asarray(sched.K, float)
    cmds, sigs = list(sched.commands), list(sched.signals)
    styles = ["-", "--", ":", "-."]
    fig, axs = plt.subplots(len(cmds), 1, figsize=(8, 2.6 * len(cmds) + 0.6), sharex=True, squeeze=False,
                            layout="constrained")
    for i, c in enumerate(cmds):
        ax = axs[i, 0]
        for j, s in enumerate(sigs):
            v = K[:, i, j]
            if np.any(v != 0):
                ax.plot(a, v, styles[(j // 10) % 4], color=f"C{j % 10}", lw=1.3, label=s)
        ax.set_ylabel("gain [SI]")
        ax.set_title(f"command {c}", fontsize=9, loc="left")
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, ncol=2, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0,
                      title="signal", title_fontsize=7)
    axs[-1, 0].set_xlabel("alpha_com [deg]")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def overlapping_texts(fig, pad_px=0.0, renderer=None, outside=None):
    """Pairs of visible, non-empty text artists of a figure whose bounding boxes overlap.

    Tick labels of one axis are compared with the other texts but not among themselves (matplotlib
    spaces them); legend texts are compared with texts outside their legend.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A drawn or undrawn figure (it is drawn on an Agg canvas).
    pad_px : float
        Shrink each box by this many pixels before testing (tolerance for touching boxes).
    renderer : matplotlib.backend_bases.RendererBase, optional
        The renderer of a draw in progress (a ``draw_event`` handler): the figure is tested as
        that draw laid it out, without drawing it again.
    outside : list, optional
        Filled with the texts that reach more than a pixel beyond the figure's canvas (clipped in
        the image): what a figure saved without ``bbox_inches="tight"`` must not have.

    Returns
    -------
    list of (str, str)
        Texts of the overlapping pairs.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.text import Text

    if renderer is None:
        if not isinstance(fig.canvas, FigureCanvasAgg):
            FigureCanvasAgg(fig)
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
    r = renderer
    ticks, stale, legend_of = set(), set(), {}
    for ax_ in fig.axes:
        # each axis's labels fetched once: get_*ticklabels updates the ticks, and calling it per label
        # made this check quadratic in the number of ticks
        for k, labels, lim in ((0, ax_.get_xticklabels(), ax_.get_xlim()), (1, ax_.get_yticklabels(), ax_.get_ylim())):
            lo, hi = min(lim), max(lim)
            for t in labels:
                pos = t.get_position()[k]
                # labels of ticks outside the view interval are kept by matplotlib but never drawn
                (ticks if lo - 1e-9 * (hi - lo) <= pos <= hi + 1e-9 * (hi - lo) else stale).add(id(t))
        lg = ax_.get_legend()
        if lg is not None:
            for t in lg.get_texts() + [lg.get_title()]:
                legend_of.setdefault(id(t), id(lg))
    canvas = fig.bbox
    items = []
    for t in fig.findobj(Text):
        if not t.get_visible() or not t.get_text().strip() or id(t) in stale:
            continue
        bb = t.get_window_extent(r)
        if bb.width <= 0 or bb.height <= 0:
            continue
        parent = t.axes
        group = "tick" if id(t) in ticks else "text"
        leg = legend_of.get(id(t))
        if outside is not None and not (bb.x0 >= canvas.x0 - 1 and bb.y0 >= canvas.y0 - 1
                                        and bb.x1 <= canvas.x1 + 1 and bb.y1 <= canvas.y1 + 1):
            outside.append(t.get_text())
        items.append((t.get_text(), bb.expanded(1, 1).padded(-pad_px), group, id(parent), leg))
    out = []
    for i in range(len(items)):
        for j in range(i + 1, len(items)):
            a, b = items[i], items[j]
            if a[2] == b[2] == "tick":
                continue
            if a[4] is not None and a[4] == b[4]:
                continue
            if a[1].overlaps(b[1]):
                out.append((a[0], b[0]))
    return out
