"""Report builder: one self-contained HTML file and one PDF, from the same content.

* HTML is rendered from a Jinja2 template (package data ``b1ctrl/report/templates``). Interactive
  figures are plotly figures; plotly.js is inlined once, so the file opens offline. Static figures
  are embedded as base64 PNG.
* The PDF is built with reportlab's Platypus: flowing text, tables whose cells wrap and whose header
  row repeats on every page, figures with their caption below, a table of contents with page
  numbers, PDF bookmarks per section, page numbers and a running header naming the data provenance.

Every table cell goes through :func:`b1ctrl.report.formatting.fmt_cell` (no ``None``/``nan``/``True``
cells) and rendered duplicate rows are dropped. Both files are written atomically.
"""
from __future__ import annotations

import base64
import io
import json
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from b1ctrl.fileio import write_atomic
from b1ctrl.report.formatting import fmt_cell

__all__ = ["Report", "Section", "data_provenance", "table_cells"]

#: Matplotlib ships DejaVu Sans; reportlab's built-in Helvetica has no U+2212 minus sign, so the PDF
#: embeds DejaVu (offline, no system font needed).
_FONT = "B1Sans"
_FONT_BOLD = "B1Sans-Bold"


@dataclass
class Section:
    """A titled part of the report; ``items`` are ``(kind, payload, caption)`` tuples."""

    title: str
    items: list = field(default_factory=list)


def data_provenance(data) -> str:
    """One line naming where the data came from, without any absolute path of this machine.

    Parameters
    ----------
    data : Fleet, AircraftData or Aircraft
        Anything with a ``data`` (``AircraftData``) or ``meta``/``data_dir`` attribute.

    Returns
    -------
    str
        ``"data: <directory name> (<name>, schema <schema>[, version <v>])"``.
    """
    d = getattr(data, "data", data)
    meta = getattr(d, "meta", {}) or {}
    dd = getattr(d, "data_dir", None)
    parts = [str(meta.get("name", "unnamed data"))]
    if meta.get("schema"):
        parts.append(f"schema {meta['schema']}")
    for key in ("version", "data_version"):
        v = meta.get(key) or (meta.get("provenance") or {}).get(key)
        if v:
            parts.append(f"version {v}")
            break
    name = Path(dd).name if dd is not None else "unknown"
    return f"data: {name} ({', '.join(parts)})"


def table_cells(df: pd.DataFrame, digits: int = 3) -> tuple[list[str], list[list[str]]]:
    """Header and body of a table as display strings; duplicated rows are dropped.

    Parameters
    ----------
    df : DataFrame
        The table.
    digits : int
        Decimals of floating-point cells.

    Returns
    -------
    (list of str, list of list of str)
        Column headers and rows.

    Examples
    --------
    >>> h, rows = table_cells(pd.DataFrame({"a": [1.0, 1.0, None], "ok": [True, True, False]}))
    >>> h, rows
    (['a', 'ok'], [['1.000', 'yes'], ['\u2014', 'no']])
    """
    header = [str(c) for c in df.columns]
    rows, seen = [], set()
    for rec in df.itertuples(index=False, name=None):
        cells = [fmt_cell(v, digits) for v in rec]
        key = tuple(cells)
        if key in seen:
            continue
        seen.add(key)
        rows.append(cells)
    return header, rows


def _plotly_json(pfig) -> str:
    if hasattr(pfig, "to_plotly_json"):
        import plotly.io as pio

        return pio.to_json(pfig, validate=False, pretty=False)
    return json.dumps(pfig, allow_nan=False, default=float)


class Report:
    """Collects sections of text, tables and figures; writes HTML and PDF.

    Parameters
    ----------
    title : str
        Document title.
    subtitle : str
        Line under the title.
    provenance : str
        Running header of every PDF page and line under the HTML title (see :func:`data_provenance`).
    check_overlaps : bool
        Record colliding text artists of every figure (:meth:`text_overlaps`) and texts beyond its
        canvas (:meth:`clipped_texts`).

    Examples
    --------
    >>> r = Report("demo")
    >>> s = r.section("One")
    >>> r.text("hello")
    >>> "hello" in r.to_html()
    True
    """

    def __init__(self, title: str, subtitle: str = "", provenance: str = "", check_overlaps: bool = True):
        self.title = title
        self.check_overlaps = check_overlaps
        self.subtitle = subtitle
        self.provenance = provenance
        self.sections: list[Section] = []

    def section(self, title: str, position: int | None = None) -> Section:
        """Start a section (appended, or inserted at ``position``); later items go into it.

        Parameters
        ----------
        title : str
            Section heading.
        position : int, optional
            Index to insert at (default: append).

        Returns
        -------
        Section
        """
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
        """Add paragraphs (separated by blank lines).

        Parameters
        ----------
        text : str
            The text.
        """
        self._cur().items.append(("text", text, ""))

    def bullets(self, lines):
        """Add a list of sentences (findings).

        Parameters
        ----------
        lines : list of str
            One item per sentence.
        """
        self._cur().items.append(("bullets", [str(s) for s in lines], ""))

    def table(self, df: pd.DataFrame, caption: str = "", float_format=None, digits: int = 3):
        """Add a table; cells are formatted by :func:`fmt_cell` when rendered.

        Parameters
        ----------
        df : DataFrame
            The table (copied).
        caption : str
            Caption above the table.
        float_format : str, optional
            Ignored (kept for callers of the earlier API); use ``digits``.
        digits : int
            Decimals of floating-point cells.
        """
        self._cur().items.append(("table", (df.copy(), digits), caption))

    def figure(self, fig, caption: str = "", interactive=None):
        """Add a matplotlib figure (PNG in the PDF) and optionally its interactive twin for the HTML.

        Parameters
        ----------
        fig : matplotlib.figure.Figure
            Static figure; closed after it is rasterised.
        caption : str
            Caption below the figure.
        interactive : plotly.graph_objects.Figure or dict, optional
            Shown in the HTML instead of the PNG.
        """
        import matplotlib.pyplot as plt

        from b1ctrl.report.figures import SAVE_DPI, bbox_for, overlapping_texts

        buf = io.BytesIO()
        # recorded so tests can check every figure of a whole report for colliding labels; tested
        # on savefig's own last draw (what the PNG shows) instead of a draw of its own
        overlaps, outside = [], []
        cid = None
        if self.check_overlaps:
            def _check(event):
                # savefig lays the figure out once with the renderer's draw methods switched off
                # (instance no-ops shadowing them) and then draws it: test the draw only
                if "draw_path" not in vars(event.renderer):
                    outside.clear()
                    overlaps[:] = overlapping_texts(fig, renderer=event.renderer, outside=outside)
            cid = fig.canvas.mpl_connect("draw_event", _check)
        try:
            # zlib level 1: on the paper's 21 figures 0.7 s less CPU than the default 6 for 15 %
            # more bytes, in the HTML only (the PDF re-compresses the decoded pixels anyway)
            fig.savefig(buf, format="png", bbox_inches=bbox_for(fig), dpi=SAVE_DPI,
                        pil_kwargs={"compress_level": 1})
        finally:
            if cid is not None:
                fig.canvas.mpl_disconnect(cid)
        w, h = fig.get_size_inches()
        plt.close(fig)
        self._cur().items.append(("figure", {"png": buf.getvalue(), "size_in": (float(w), float(h)),
                                             "plotly": interactive, "overlaps": overlaps,
                                             "outside": outside}, caption))

    def text_overlaps(self) -> list:
        """Figures whose text artists overlap: list of (caption, [(text, text), ...]).

        Returns
        -------
        list
        """
        return self._figure_findings("overlaps")

    def clipped_texts(self) -> list:
        """Figures with texts beyond their canvas (cut off in the image): list of (caption, [text, ...]).

        Returns
        -------
        list
        """
        return self._figure_findings("outside")

    def _figure_findings(self, key):
        return [(cap, p[key]) for s in self.sections for kind, p, cap in s.items if kind == "figure" and p.get(key)]

    def interactive(self, pfig, caption: str = ""):
        """Add an HTML-only interactive figure (the PDF carries its static counterpart elsewhere).

        Parameters
        ----------
        pfig : plotly.graph_objects.Figure or dict
            The figure.
        caption : str
            Caption below it.
        """
        self._cur().items.append(("interactive", pfig, caption))

    # ---- HTML ---------------------------------------------------------------------------------
    def _html_context(self):
        secs, n_plotly = [], 0
        for i, s in enumerate(self.sections):
            items = []
            for kind, payload, cap in s.items:
                if kind == "text":
                    items.append({"kind": "text", "paras": [p for p in payload.split("\n\n") if p.strip()]})
                elif kind == "bullets":
                    items.append({"kind": "bullets", "lines": payload})
                elif kind == "table":
                    h, rows = table_cells(*payload)
                    items.append({"kind": "table", "header": h, "rows": rows, "caption": cap})
                elif kind in ("figure", "interactive"):
                    pfig = payload.get("plotly") if kind == "figure" else payload
                    if pfig is not None:
                        n_plotly += 1
                        items.append({"kind": "plotly", "id": f"fig{n_plotly}", "json": _plotly_json(pfig),
                                      "caption": cap})
                    else:
                        items.append({"kind": "png", "caption": cap,
                                      "b64": base64.b64encode(payload["png"]).decode("ascii")})
            secs.append({"anchor": f"s{i}", "number": i + 1, "title": s.title, "content": items})
        return secs, n_plotly

    def to_html(self) -> str:
        """The whole report as one self-contained HTML string (plotly.js inlined once if needed).

        Returns
        -------
        str
        """
        from jinja2 import Environment, PackageLoader, select_autoescape

        env = Environment(loader=PackageLoader("b1ctrl.report", "templates"),
                          autoescape=select_autoescape(["html", "j2"]), trim_blocks=True, lstrip_blocks=True)
        secs, n_plotly = self._html_context()
        plotly_js = ""
        if n_plotly:
            from plotly.offline import get_plotlyjs

            # the bundle's script terminator cannot occur in its own text; guard anyway
            plotly_js = get_plotlyjs().replace("</script", "<\\/script")
        return env.get_template("report.html.j2").render(
            title=self.title, subtitle=self.subtitle, provenance=self.provenance, sections=secs,
            plotly_js=plotly_js)

    def write_html(self, path):
        """Write the HTML atomically.

        Parameters
        ----------
        path : path-like
            Target file.

        Returns
        -------
        Path
        """
        return write_atomic(path, self.to_html())

    # ---- PDF ----------------------------------------------------------------------------------
    def write_pdf(self, path) -> int:
        """Write the PDF (reportlab Platypus); returns the number of pages.

        Parameters
        ----------
        path : path-like
            Target file.

        Returns
        -------
        int
        """
        data, pages = _build_pdf(self)
        write_atomic(path, data)
        return pages


# ---- reportlab ----------------------------------------------------------------------------------

def _register_fonts():
    from matplotlib import get_data_path
    from reportlab.lib.fonts import addMapping
    from reportlab.pdfbase import pdfmetrics
    from reportlab.pdfbase.ttfonts import TTFont

    if _FONT in pdfmetrics.getRegisteredFontNames():
        return
    base = Path(get_data_path()) / "fonts" / "ttf"
    pdfmetrics.registerFont(TTFont(_FONT, str(base / "DejaVuSans.ttf")))
    pdfmetrics.registerFont(TTFont(_FONT_BOLD, str(base / "DejaVuSans-Bold.ttf")))
    addMapping(_FONT, 0, 0, _FONT)
    addMapping(_FONT, 1, 0, _FONT_BOLD)
    addMapping(_FONT, 0, 1, _FONT)
    addMapping(_FONT, 1, 1, _FONT_BOLD)


def _esc(s: str) -> str:
    return str(s).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _col_widths(header, rows, total, font_size):
    """Column widths for a table of ``total`` points.

    Every column gets at least the width of its longest word (cells wrap between words only, so a
    narrower column would split numbers), capped at a quarter of the page; the rest is shared in
    proportion to the typical (90th-percentile) cell length.
    """
    from reportlab.pdfbase.pdfmetrics import stringWidth

    n = len(header)
    pad = 5.0
    floor, need = [], []
    for j in range(n):
        cells = [r[j] for r in rows]
        words = [w for c in cells for w in c.split()] + header[j].split()
        wmax = max([stringWidth(w, _FONT, font_size) for w in words] + [stringWidth("0000", _FONT, font_size)])
        hmax = max([stringWidth(w, _FONT_BOLD, font_size) for w in header[j].split()] + [0.0])
        floor.append(min(max(wmax, hmax) + pad, total / 4))
        lens = sorted(stringWidth(c, _FONT, font_size) for c in cells) or [0.0]
        need.append(max(lens[int(0.9 * (len(lens) - 1))] + pad, floor[-1]))
    if sum(need) <= total:
        return [w * total / sum(need) for w in need]
    if sum(floor) >= total:
        return [w * total / sum(floor) for w in floor]
    spare = total - sum(floor)
    extra = [nd - fl for nd, fl in zip(need, floor)]
    return [fl + spare * e / sum(extra) for fl, e in zip(floor, extra)]


def _fits_one_line(header, rows, widths, font_size, pad):
    """Whether every cell (header in the bold font) fits its column on one line, ``pad`` points of
    cell padding taken off each width (a paragraph there would not wrap)."""
    from reportlab.pdfbase.pdfmetrics import stringWidth

    for j, w in enumerate(widths):
        room = w - pad
        h = header[j]
        if "\n" in h or stringWidth(h, _FONT_BOLD, font_size) > room:
            return False
        for r in rows:
            c = r[j]
            if "\n" in c or stringWidth(c, _FONT, font_size) > room:
                return False
    return True


def _build_pdf(rep: Report):
    from reportlab.lib import colors
    from reportlab.lib.pagesizes import A4
    from reportlab.lib.styles import ParagraphStyle, getSampleStyleSheet
    from reportlab.lib.units import mm
    from reportlab.platypus import Image as _Image
    from reportlab.platypus import KeepTogether, ListItem, PageBreak, Spacer, TableStyle
    from reportlab.platypus import ListFlowable as _ListFlowable
    from reportlab.platypus import LongTable as _LongTable
    from reportlab.platypus import Paragraph as _Paragraph
    from reportlab.platypus.doctemplate import BaseDocTemplate, Frame, PageTemplate
    from reportlab.platypus.tableofcontents import TableOfContents

    _register_fonts()
    ss = getSampleStyleSheet()
    body = ParagraphStyle("b1body", parent=ss["BodyText"], fontName=_FONT, fontSize=9, leading=11.5, spaceAfter=4)
    h1 = ParagraphStyle("b1h1", parent=ss["Heading1"], fontName=_FONT_BOLD, fontSize=13, leading=16,
                        spaceBefore=6, spaceAfter=6)
    cap_style = ParagraphStyle("b1cap", parent=body, fontSize=8, leading=10, textColor=colors.HexColor("#333333"),
                               spaceBefore=2, spaceAfter=8)
    title_style = ParagraphStyle("b1title", parent=h1, fontSize=18, leading=22, spaceAfter=10)
    toc_styles = [ParagraphStyle("toc1", parent=body, fontSize=9.5, leading=13, leftIndent=12, firstLineIndent=-12)]
    page_w, page_h = A4
    margin = 16 * mm
    frame_w = page_w - 2 * margin
    frame_h = page_h - 2 * margin - 8 * mm
    state = {"pages": 0, "passes": 0, "draft": False}

    # multiBuild lays the document out twice (the second pass with the table of contents' page
    # numbers), and the first pass is never the last while there is a section heading (the contents
    # go from empty to filled). So the first pass only lays out: these flowables skip drawing then,
    # which was about a third of writing the PDF. Splits keep the class (reportlab splits with
    # self.__class__), and table cells and list items are drawn by their (skipped) container.
    class _Draft:
        def drawOn(self, canvas, x, y, _sW=0):
            if not state["draft"]:
                super().drawOn(canvas, x, y, _sW=_sW)

    class Paragraph(_Draft, _Paragraph):
        pass

    class LongTable(_Draft, _LongTable):
        pass

    class Image(_Draft, _Image):
        pass

    class ListFlowable(_Draft, _ListFlowable):
        pass

    def decorate(canvas, doc):
        canvas.saveState()
        canvas.setFont(_FONT, 7)
        canvas.setFillColor(colors.HexColor("#555555"))
        head = rep.provenance or rep.title
        canvas.drawString(margin, page_h - margin + 4 * mm, head[:160])
        canvas.line(margin, page_h - margin + 2.5 * mm, page_w - margin, page_h - margin + 2.5 * mm)
        canvas.drawRightString(page_w - margin, margin - 8 * mm, f"page {doc.page}")
        canvas.drawString(margin, margin - 8 * mm, rep.title[:110])
        canvas.restoreState()
        state["pages"] = doc.page

    class Doc(BaseDocTemplate):
        def build(self, *args, **kwargs):
            state["passes"] += 1
            state["draft"] = state["passes"] == 1 and bool(rep.sections)
            try:
                super().build(*args, **kwargs)
            finally:
                state["draft"] = False

        def afterFlowable(self, fl):
            key = getattr(fl, "_b1_key", None)
            if key:
                text = fl.getPlainText()
                self.canv.bookmarkPage(key)
                self.canv.addOutlineEntry(text, key, level=0, closed=False)
                self.notify("TOCEntry", (0, text, self.page, key))

    buf = io.BytesIO()
    doc = Doc(buf, pagesize=A4, leftMargin=margin, rightMargin=margin, topMargin=margin + 4 * mm,
              bottomMargin=margin, title=rep.title, author="b1ctrl", subject=rep.provenance)
    frame = Frame(margin, margin, frame_w, frame_h, id="body", leftPadding=0, rightPadding=0)
    doc.addPageTemplates([PageTemplate(id="page", frames=[frame], onPage=decorate)])

    story = [Paragraph(_esc(rep.title), title_style)]
    if rep.subtitle:
        story.append(Paragraph(_esc(rep.subtitle), body))
    if rep.provenance:
        story.append(Paragraph(_esc(rep.provenance), body))
    story.append(Spacer(1, 6))
    story.append(Paragraph("Contents", ParagraphStyle("b1toch", parent=h1, fontSize=11)))
    toc = TableOfContents()
    toc.levelStyles = toc_styles
    story += [toc, PageBreak()]

    for i, s in enumerate(rep.sections):
        head = Paragraph(_esc(f"{i + 1}. {s.title}"), h1)
        head._b1_key = f"sec{i}"
        head.keepWithNext = True
        story.append(head)
        for kind, payload, cap in s.items:
            if kind == "text":
                story += [Paragraph(_esc(p), body) for p in payload.split("\n\n") if p.strip()]
            elif kind == "bullets":
                story.append(ListFlowable([ListItem(Paragraph(_esc(t), body), leftIndent=12) for t in payload],
                                          bulletType="bullet", start="\u2022", leftIndent=12))
            elif kind == "table":
                header, rows = table_cells(*payload)
                if not header:
                    continue
                n = len(header)
                fs = 8 if n <= 5 else 7 if n <= 8 else 6
                cs = ParagraphStyle(f"cell{fs}", parent=body, fontSize=fs, leading=fs + 2, spaceAfter=0)
                hs = ParagraphStyle(f"head{fs}", parent=cs, fontName=_FONT_BOLD)
                widths = _col_widths(header, rows, frame_w, fs)
                # a table whose every cell fits its column on one line is laid out as plain strings
                # in the cell font: the same rows and heights as paragraphs, without line-breaking
                # every cell in every build pass (most of the PDF's time, in the numeric tables)
                plain = bool(rows) and _fits_one_line(header, rows, widths, fs, 4.0)
                if plain:
                    data = [list(header)] + [list(r) for r in rows]
                else:
                    data = [[Paragraph(_esc(h), hs) for h in header]]
                    data += [[Paragraph(_esc(c), cs) for c in r] for r in rows]
                if not rows:
                    data.append([Paragraph("(no rows)", cs)] + [Paragraph("", cs)] * (n - 1))
                t = LongTable(data, colWidths=widths, repeatRows=1, hAlign="LEFT")
                t.setStyle(TableStyle(([
                    ("FONTNAME", (0, 0), (-1, 0), _FONT_BOLD), ("FONTNAME", (0, 1), (-1, -1), _FONT),
                    ("FONTSIZE", (0, 0), (-1, -1), fs), ("LEADING", (0, 0), (-1, -1), fs + 2),
                ] if plain else []) + [
                    ("GRID", (0, 0), (-1, -1), 0.3, colors.HexColor("#999999")),
                    ("BACKGROUND", (0, 0), (-1, 0), colors.HexColor("#e8e8e8")),
                    ("VALIGN", (0, 0), (-1, -1), "TOP"),
                    ("LEFTPADDING", (0, 0), (-1, -1), 2), ("RIGHTPADDING", (0, 0), (-1, -1), 2),
                    ("TOPPADDING", (0, 0), (-1, -1), 1), ("BOTTOMPADDING", (0, 0), (-1, -1), 1),
                ]))
                if cap:
                    cp = Paragraph(_esc(cap), ParagraphStyle("tcap", parent=cap_style, fontName=_FONT_BOLD,
                                                             spaceBefore=6, spaceAfter=3))
                    cp.keepWithNext = True
                    story.append(cp)
                story += [t, Spacer(1, 6)]
            elif kind == "figure":
                w_in, h_in = payload["size_in"]
                img = Image(io.BytesIO(payload["png"]))
                # scale to the frame, leaving room for the caption under it
                scale = min(frame_w / img.imageWidth, (frame_h - 60) / img.imageHeight, 72 / 110)
                img.drawWidth, img.drawHeight = img.imageWidth * scale, img.imageHeight * scale
                items = [img]
                if cap:
                    items.append(Paragraph(_esc(cap), cap_style))
                story.append(KeepTogether(items))
    from reportlab import rl_config

    # images as binary Flate streams: reportlab's pure-Python ASCII85 encoder of every figure was
    # the largest single cost of writing the PDF (text-safe encoding a file on disk does not need)
    old_a85 = rl_config.useA85
    rl_config.useA85 = 0
    try:
        if doc.multiBuild(story) == 1 and rep.sections:   # pragma: no cover - see _Draft
            # the drawn-nothing pass was the last one after all: build again, drawing every pass
            buf.seek(0)
            buf.truncate()
            doc.multiBuild(story)
    finally:
        rl_config.useA85 = old_a85
    return buf.getvalue(), state["pages"]

