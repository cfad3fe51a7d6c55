"""The main job, ``b1ctrl paper``: every study on the bundled data, HTML + PDF reports and CSVs."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .report import Report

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


def run_paper(out_dir="reports", quick=False, data=None):
    """Run the studies and write ``b1ctrl_report.html``, ``b1ctrl_report.pdf`` and CSV data to out_dir."""
    from . import __version__
    from .datafiles import write_atomic
    from .studies.unaugmented import rigid_study

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rep = Report("b1ctrl: flexible B-1-like aircraft, bifurcation and control-law study",
                 f"b1ctrl {__version__}; representative data (see README: published vs representative)")
    steps = [("unaugmented C0 (Table 3, Figs. 6-7)", lambda: rigid_study(rep, data=data, n_grid=121 if quick else 301))]
    prog = Progress(len(steps) + 1)
    results = {}
    for name, fn in steps:
        prog.step(name)
        results[name] = fn()
    r0 = results[steps[0][0]]
    write_atomic(out / "c0_folds.csv", r0["folds"].to_csv(index=False))
    prog.step("writing reports")
    rep.write_html(out / "b1ctrl_report.html")
    n = rep.write_pdf(out / "b1ctrl_report.pdf")
    sys.stderr.write(f"wrote {out / 'b1ctrl_report.html'}, {out / 'b1ctrl_report.pdf'} ({n} pages)\n")
    return results
