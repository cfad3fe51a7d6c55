"""Report builder: one self-contained HTML file and one PDF, from the same content.

HTML embeds every figure as a base64 PNG and uses inline CSS only — nothing is fetched from the
network. The PDF is built with matplotlib's PdfPages (no LaTeX): figure pages plus text/table
pages rendered in a monospace font. Both files are written atomically.
"""
from __future__ import annotations

import base64
import html
import io
import textwrap
from dataclasses import dataclass, field

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.backends.backend_pdf import PdfPages

from b1ctrl.fileio import write_atomic

__all__ = ["Report", "Section"]


@dataclass
class Section:
    title: str
    items: list = field(default_factory=list)  # (kind, payload, caption)


class Report:
    """Collects sections of text, tables and figures; writes HTML and PDF.

    Examples
    --------
    >>> r = Report("demo")
    >>> s = r.section("One")
    >>> r.text("hello")
    >>> "hello" in r.to_html()
    True
    """

    def __init__(self, title: str, subtitle: str = ""):
        self.title = title
        self.subtitle = subtitle
        self.sections: list[Section] = []

    def section(self, title: str, position: int | None = None) -> Section:
        """Start a section (appended, or inserted at ``position``); later items go into it."""
        s = Section(title)
        if position is None:
            self.sections.append(s)
        else:
            self.sections.insert(position, s)
        self._current = s
        return s

    def _cur(self):
        if not self.sections:
            self.section("")
        return getattr(self, "_current", self.sections[-1])

    def text(self, text: str):
        self._cur().items.append(("text", text, ""))

    def table(self, df: pd.DataFrame, caption: str = "", float_format="{:.4g}"):
        self._cur().items.append(("table", (df.copy(), float_format), caption))

    def figure(self, fig, caption: str = ""):
        buf = io.BytesIO()
        fig.savefig(buf, format="png", bbox_inches="tight", dpi=100)
        self._cur().items.append(("figure", (buf.getvalue(), fig), caption))

    # ---- HTML ---------------------------------------------------------------------------------
    def to_html(self) -> str:
        out = [
            "<!DOCTYPE html><html><head><meta charset='utf-8'>",
            f"<title>{html.escape(self.title)}</title>",
            "<style>body{font-family:sans-serif;max-width:1100px;margin:2em auto;line-height:1.4}"
            "table{border-collapse:collapse;font-size:0.85em;margin:0.5em 0}"
            "td,th{border:1px solid #bbb;padding:2px 6px;text-align:right}th{background:#eee}"
            "figure{margin:1em 0}figcaption{font-size:0.9em;color:#333}img{max-width:100%}"
            "pre{background:#f6f6f6;padding:0.5em;overflow-x:auto}</style></head><body>",
            f"<h1>{html.escape(self.title)}</h1>",
        ]
        if self.subtitle:
            out.append(f"<p>{html.escape(self.subtitle)}</p>")
        out.append("<h2>Contents</h2><ol>")
        for i, s in enumerate(self.sections):
            out.append(f"<li><a href='#s{i}'>{html.escape(s.title)}</a></li>")
        out.append("</ol>")
        for i, s in enumerate(self.sections):
            out.append(f"<h2 id='s{i}'>{html.escape(s.title)}</h2>")
            for kind, payload, cap in s.items:
                if kind == "text":
                    for para in payload.split("\n\n"):
                        out.append(f"<p>{html.escape(para)}</p>")
                elif kind == "table":
                    df, ff = payload
                    if cap:
                        out.append(f"<p><b>{html.escape(cap)}</b></p>")
                    out.append(df.to_html(index=False, float_format=lambda v: ff.format(v), border=0,
                                          na_rep="-", escape=True))
                elif kind == "figure":
                    b64 = base64.b64encode(payload[0]).decode("ascii")
                    out.append(f"<figure><img alt='{html.escape(cap)}' src='data:image/png;base64,{b64}'>"
                               f"<figcaption>{html.escape(cap)}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)

    def write_html(self, path):
        return write_atomic(path, self.to_html())

    # ---- PDF ----------------------------------------------------------------------------------
    def _text_pages(self, lines, title):
        per_page = 62
        for k in range(0, max(len(lines), 1), per_page):
            fig = plt.figure(figsize=(8.27, 11.69))
            fig.text(0.06, 0.965, title, fontsize=12, weight="bold", va="top")
            fig.text(0.06, 0.935, "\n".join(lines[k:k + per_page]), fontsize=7, family="monospace", va="top")
            yield fig

    def write_pdf(self, path) -> int:
        """Write the PDF; returns the number of pages."""
        buf = io.BytesIO()
        pages = 0
        with PdfPages(buf) as pdf:
            fig = plt.figure(figsize=(8.27, 11.69))
            fig.text(0.5, 0.6, self.title, ha="center", fontsize=18, weight="bold", wrap=True)
            fig.text(0.5, 0.55, self.subtitle, ha="center", fontsize=10, wrap=True)
            toc = "\n".join(f"{i + 1}. {s.title}" for i, s in enumerate(self.sections))
            fig.text(0.1, 0.45, toc, fontsize=9, va="top")
            pdf.savefig(fig)
            plt.close(fig)
            pages += 1
            for i, s in enumerate(self.sections):
                lines = []
                figs = []
                for kind, payload, cap in s.items:
                    if kind == "text":
                        for para in payload.split("\n\n"):
                            lines += textwrap.wrap(para, 110) + [""]
                    elif kind == "table":
                        df, ff = payload
                        if cap:
                            lines += textwrap.wrap(cap, 110)
                        txt = df.to_string(index=False, float_format=lambda v: ff.format(v), na_rep="-")
                        for ln in txt.splitlines():
                            lines.append(ln[:150])
                        lines.append("")
                    elif kind == "figure":
                        figs.append((payload[1], cap))
                if lines:
                    for f in self._text_pages(lines, f"{i + 1}. {s.title}"):
                        pdf.savefig(f)
                        plt.close(f)
                        pages += 1
                for f, cap in figs:
                    if cap:
                        f.text(0.01, 0.003, textwrap.shorten(cap, 160), fontsize=7, va="bottom")
                    pdf.savefig(f)
                    plt.close(f)
                    pages += 1
        write_atomic(path, buf.getvalue())
        return pages
