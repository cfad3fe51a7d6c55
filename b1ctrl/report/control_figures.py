"""Loop-margin figures: Bode and Nichols plots of broken loops with the margins and the MIL-F-9490D lines."""
from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np

from b1ctrl.linear.margins import MIL_F_9490D_GAIN_DB, MIL_F_9490D_PHASE_DEG
from b1ctrl.report.figures import styled

__all__ = ["margins_figure"]


def _phase_deg(H):
    return np.degrees(np.unwrap(np.angle(H)))


@styled
def margins_figure(frds, margins, title=""):
    """Bode (magnitude, phase) and Nichols chart of each single loop, margins marked.

    Parameters
    ----------
    frds : dict
        Loop name -> ``control.FrequencyResponseData`` (:func:`b1ctrl.linear.margins.loop_frd`).
    margins : list of dict
        Rows of :func:`b1ctrl.linear.margins.loop_margins` ``["loops"]`` (matched by ``break``).
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        Left: |L| in dB and phase vs frequency with the gain/phase crossovers; right: Nichols chart
        with the critical point, the 6 dB / 45 deg requirement box around it and each loop's margins.
    """
    fig = plt.figure(figsize=(11, 5.5))
    ax_m = fig.add_subplot(2, 2, 1)
    ax_p = fig.add_subplot(2, 2, 3, sharex=ax_m)
    ax_n = fig.add_subplot(1, 2, 2)
    by_name = {m["break"]: m for m in margins}
    for k, (name, f) in enumerate(frds.items()):
        w = np.asarray(f.omega)
        H = np.asarray(f.complex).reshape(-1)
        mag = 20 * np.log10(np.maximum(np.abs(H), 1e-300))
        ph = _phase_deg(H)
        # wrap so that the curve sits around the -180 deg critical line
        ph = ph - 360.0 * np.round((np.median(ph) + 180.0) / 360.0)
        c = f"C{k}"
        ax_m.semilogx(w, mag, color=c, lw=1, label=name)
        ax_p.semilogx(w, ph, color=c, lw=1)
        ax_n.plot(ph, mag, color=c, lw=1, label=name)
        m = by_name.get(name)
        if m is None:
            continue
        if math.isfinite(m["gain_crossover_radps"]):
            ax_m.axvline(m["gain_crossover_radps"], color=c, ls=":", lw=0.8)
        if math.isfinite(m["phase_crossover_radps"]):
            ax_p.axvline(m["phase_crossover_radps"], color=c, ls=":", lw=0.8)
        txt = (f"{name}: GM {m['gain_margin_db']:.1f} dB, PM {m['phase_margin_deg']:.1f} deg, "
               f"delay {m['delay_margin_s']:.3f} s")
        ax_n.text(0.02, 0.97 - 0.05 * k, txt, transform=ax_n.transAxes, fontsize=7, color=c, va="top")
    ax_m.axhline(0.0, color="k", lw=0.6)
    for v in (MIL_F_9490D_GAIN_DB, -MIL_F_9490D_GAIN_DB):
        ax_m.axhline(v, color="r", ls="--", lw=0.6)
    ax_p.axhline(-180.0, color="k", lw=0.6)
    for v in (-180.0 + MIL_F_9490D_PHASE_DEG, -180.0 - MIL_F_9490D_PHASE_DEG):
        ax_p.axhline(v, color="r", ls="--", lw=0.6)
    ax_m.set_ylabel("|L|, dB")
    ax_p.set_ylabel("phase, deg")
    ax_p.set_xlabel("frequency, rad/s")
    ax_m.legend(fontsize=7)
    g, p = MIL_F_9490D_GAIN_DB, MIL_F_9490D_PHASE_DEG
    ax_n.plot([-180 - p, -180 + p, -180 + p, -180 - p, -180 - p], [-g, -g, g, g, -g], "r--", lw=0.8,
              label="MIL-F-9490D 6 dB / 45 deg")
    ax_n.plot([-180.0], [0.0], "k+", ms=10)
    ax_n.set_xlabel("phase, deg")
    ax_n.set_ylabel("|L|, dB")
    ax_n.set_ylim(-40, 40)
    ax_n.legend(fontsize=7, loc="lower right")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
