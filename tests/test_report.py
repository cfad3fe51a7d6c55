"""The report as a document: PDF (reportlab) tables, TOC, bookmarks, header; HTML (Jinja2 + plotly)
self-contained; cell formatting; CSV data products; figures without colliding text."""
import io
import re
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from b1ctrl.report import Report  # noqa: E402
from b1ctrl.report import figures as F  # noqa: E402
from b1ctrl.report.dataproducts import HEADER_RE, DataProducts, unit_header  # noqa: E402
from b1ctrl.report.document import data_provenance, table_cells  # noqa: E402
from b1ctrl.report.formatting import MISSING, fmt_range  # noqa: E402

pypdf = pytest.importorskip("pypdf")

PLOTLY_MARK = "plotly.js v"  # the bundle's banner: appears once per inlined copy


def _wide_table(n=150):
    return pd.DataFrame({
        "item": [f"Table 5 #{i} periodic fold of the LCO branch" for i in range(n)],
        "paper": [f"alpha_com {i / 7:.2f} / alpha {i / 3:.2f}" for i in range(n)],
        "workbench": [f"WB{i:03d}" for i in range(n)],
        "alpha_com_deg": np.linspace(-10, 25, n),
        "l1": [None if i % 5 == 0 else -0.01 * i for i in range(n)],
        "stable": [bool(i % 2) for i in range(n)],
        "reason if different": ["representative strip-theory coefficients, see docs/elastic_coupling.md"] * n,
    })


def _demo_report():
    r = Report("demo report", "subtitle", provenance="b1ctrl 0.1.0; data: b1 (demo, schema b1ctrl-aircraft/1)")
    r.section("First section")
    r.text("A paragraph with a range " + fmt_range(-0.26, 0.32) + ".\n\nA second one.")
    r.table(_wide_table(), "Paper vs workbench (wide, long)")
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    ax.set_xlabel("alpha_com [deg]")
    r.figure(fig, "A figure caption below the image")
    r.section("Second section")
    r.bullets(["finding one", "finding two"])
    return r


@pytest.fixture(scope="module")
def pdf(tmp_path_factory):
    path = tmp_path_factory.mktemp("pdf") / "demo.pdf"
    n = _demo_report().write_pdf(path)
    reader = pypdf.PdfReader(str(path))
    return n, reader, [p.extract_text() for p in reader.pages]


def test_pdf_draws_everything_in_its_last_pass(pdf):
    """The first layout pass draws nothing (document._build_pdf): the saved pass has the figure, the
    bullets, the paragraphs and the filled contents."""
    n, reader, texts = pdf
    assert sum(len(p.images) for p in reader.pages) == 1
    joined = "\n".join(texts)
    for s in ("finding two", "A second one.", "A figure caption below the image", "1. First section"):
        assert s in joined
    assert "Placeholder for table of contents" not in joined


def test_pdf_tables_keep_every_column_and_repeat_the_header(pdf):
    n, reader, texts = pdf
    assert n == len(reader.pages) >= 4
    body_pages = [t for t in texts if re.search(r"WB\d{3}", t)]
    assert len(body_pages) >= 2  # the table spans pages
    for t in body_pages:
        # the header (every column, the last one included) is on every page holding table rows
        for h in ("item", "paper", "workbench", "alpha_com_deg", "reason if different"):
            assert h in t
    found = set(int(m) for t in texts for m in re.findall(r"WB(\d{3})", t))
    assert found == set(range(150))  # no row lost at a page break or the right margin
    joined = "\n".join(texts)
    assert "None" not in joined and "nan" not in joined and "True" not in joined
    assert MISSING in joined and "yes" in joined
    assert "\u22120.26 to 0.32" in joined


def test_pdf_has_toc_bookmarks_page_numbers_and_provenance_header(pdf):
    n, reader, texts = pdf
    titles = [o["/Title"] for o in reader.outline]
    assert titles == ["1. First section", "2. Second section"]
    second = reader.get_destination_page_number(reader.outline[1]) + 1
    # the TOC lists the section with the page its bookmark points to (text order varies with the extractor)
    assert re.search(rf"(2\. Second section\s*{second}\b|\b{second}\s*2\. Second section)", texts[0])
    for k, t in enumerate(texts, start=1):
        assert "data: b1 (demo" in t
        assert f"page {k}" in t


def test_figure_caption_is_text_below_the_image(pdf):
    _, _, texts = pdf
    page = next(t for t in texts if "A figure caption below the image" in t)
    assert page  # a Paragraph, not drawn into the figure


def test_html_self_contained_plotly_once_and_clean_cells():
    go = pytest.importorskip("plotly.graph_objects")
    r = _demo_report()
    r.interactive(go.Figure(go.Scatter(x=[1, 2], y=[3, 4])), "one")
    r.interactive(go.Figure(go.Scatter(x=[1, 2], y=[4, 3])), "two")
    html = r.to_html()
    assert html.count(PLOTLY_MARK) == 1
    assert html.count("Plotly.newPlot(") == 2
    # The only http(s) strings are inside the unmodified plotly.js bundle (XML namespaces, the logo link
    # that displaylogo:false removes, tile servers of map traces the report never uses); outside it there
    # is no reference a browser would fetch, nor any http(s) string at all.
    start = html.index(PLOTLY_MARK)
    script_open = html.rfind("<script>", 0, start)
    script_close = html.index("</script>", start)
    outside = html[:script_open] + html[script_close:]
    assert not re.search(r"""(src|href)\s*=\s*['"]?\s*(https?:)?//""", outside, re.I)
    assert not re.search(r"""url\(\s*['"]?https?:""", outside, re.I) and "@import" not in outside
    assert not re.search(r"https?://", outside)
    assert "displaylogo:false" in outside and 'topojsonURL:""' in outside
    cells = re.findall(r"<td>(.*?)</td>", html)
    assert cells and not {"None", "nan", "NaN", "True", "False"} & set(cells)


def test_table_cells_words_em_dash_and_no_duplicate_rows():
    df = pd.DataFrame({"type": ["LP", "LP", "HB"], "alpha_deg": [5.19, 5.19, np.nan], "ok": [True, True, None]})
    h, rows = table_cells(df, digits=2)
    assert rows == [["LP", "5.19", "yes"], ["HB", MISSING, MISSING]]


def test_data_products_headers_have_units(tmp_path):
    dp = DataProducts(tmp_path)
    df = pd.DataFrame({"cp": [1.0], "p": [0.01], "alpha_deg": [2.0], "q_degps": [0.5], "period_s": [3.0],
                       "eta1": [0.1], "eta1_dot": [0.0], "stable": [True], "in_validity": [False],
                       "xi_int": [0.2], "type": ["HB"], "x": [[1.0, 2.0]]})
    dp.write("demo.csv", df, "demo", cp_name="alpha_com")
    back = pd.read_csv(tmp_path / "demo.csv")
    assert all(HEADER_RE.match(c) for c in back.columns), list(back.columns)
    assert {"alpha_com [deg]", "q [deg/s]", "period [s]", "in_validity_range [-]", "eta1_dot [1/s]",
            "xi_int [SI]"} <= set(back.columns)
    assert "x [-]" not in back.columns  # array columns are dropped
    assert set(dp.dictionary()["column"]) == set(back.columns)
    assert unit_header("alpha_com [deg]")[0] == "alpha_com [deg]"


def test_data_provenance_names_no_absolute_path():
    from b1ctrl.aircraft import Fleet

    fleet = Fleet()
    line = data_provenance(fleet)
    assert line.startswith("data: b1 (") and "schema b1ctrl-aircraft/1" in line
    assert str(fleet.data_dir) not in line and "/" not in line.split("(")[0]


# ---- figures: no two text artists overlap ------------------------------------------------------

def test_overlap_detector_finds_a_collision():
    fig, ax = plt.subplots()
    ax.text(0.5, 0.5, "colliding text one")
    ax.text(0.5, 0.5, "colliding text two")
    assert F.overlapping_texts(fig)
    plt.close(fig)


def test_report_records_the_overlaps_of_the_drawn_png():
    """Report.figure tests the texts on savefig's own draw: a collision is recorded, a clean
    figure records none, and the figures agree with a separate draw of the detector."""
    from b1ctrl.report import Report

    rep = Report("overlaps")
    fig, ax = plt.subplots()
    ax.text(0.5, 0.5, "colliding text one")
    ax.text(0.5, 0.5, "colliding text two")
    rep.figure(fig, "collision")
    clean = FIGURES["study"]()
    rep.figure(clean, "clean")
    assert rep.text_overlaps() == [("collision", [("colliding text one", "colliding text two")])]
    again = FIGURES["study"]()
    try:
        assert F.overlapping_texts(again) == []
    finally:
        plt.close(again)


def test_report_records_texts_beyond_the_canvas():
    """A constrained-layout figure is saved without a tight box (bbox_for), so a text the layout does
    not manage can be cut off: the report records it; a constrained figure whose texts fit records none."""
    from b1ctrl.report import Report

    rep = Report("clipping")
    fig, ax = plt.subplots(layout="constrained")
    fig.text(0.98, 0.5, "text beyond the right edge")
    assert F.bbox_for(fig) is None
    rep.figure(fig, "clipped")
    fig, ax = plt.subplots(layout="constrained")
    ax.set_title("a title that fits")
    rep.figure(fig, "fits")
    loose, _ = plt.subplots()
    assert F.bbox_for(loose) == "tight"      # without a layout engine the tight box does the fitting
    loose.text(0.98, 0.5, "text the tight box takes in")
    rep.figure(loose, "tight")
    assert rep.clipped_texts() == [("clipped", ["text beyond the right edge"])]


def _fake_study(cp_name="alpha_com"):
    cp = np.linspace(-10, 25, 200)
    alpha = cp + 0.2 * np.sin(cp / 3)
    eq = pd.DataFrame({"cp": cp, "alpha_deg": alpha, "q_degps": 0.1 * alpha, "stable": cp < 15,
                       "in_validity": alpha <= 20})
    po = pd.DataFrame({"cp": np.linspace(15, 18, 30), "alpha_deg": np.linspace(15, 19, 30), "stable": True,
                       "period_s": 0.5})
    specials = [{"type": "HB", "cp": 15.0, "alpha_deg": 15.1, "branch": "equilibrium", "l1": -0.1},
                {"type": "LP", "cp": 5.0, "alpha_deg": 5.1, "branch": "equilibrium"}]
    return SimpleNamespace(problem=SimpleNamespace(cp_name=cp_name, alpha_window_deg=(-10.0, 20.0), label="demo"),
                           equilibrium_points=lambda: eq, periodic=[("LCO 1", po, "equilibrium")],
                           periodic_points=lambda p: p, special_points=lambda: specials)


def _schedule():
    a = np.arange(-10, 20.5, 1.0)
    sigs = ["alpha", "q", "eta1", "eta2", "eta3", "eta4", "eta1_dot", "eta2_dot", "eta3_dot", "eta4_dot",
            "delta_sht", "xi"]
    K = np.stack([np.sin(a[:, None] / 5 + np.arange(len(sigs))[None, :]) * (1 + k) for k in range(2)], axis=1)
    return SimpleNamespace(alpha_com_deg=a, K=K, commands=["delta_sht_cmd", "delta_cv_cmd"], signals=sigs)


def _bode_results():
    w = np.logspace(-1, 2, 100)
    return [SimpleNamespace(omega=w, mag_db=-20 * np.log10(w) + k, phase_deg=-90 + 0 * w, label=c)
            for k, c in enumerate(("C0", "C1", "C2"))]


FIGURES = {
    "bode": lambda: F.bode_figure(_bode_results(), "Fig. 11"),
    "root_locus": lambda: F.root_locus_figure(np.linspace(0, 1, 20),
                                              np.array([[-1 + 1j * k, -1 - 1j * k] for k in np.linspace(0, 1, 20)]),
                                              "root locus"),
    "migration": lambda: F.migration_figure(pd.DataFrame({"real": [-1, -0.5], "imag": [1, 0.5], "cp": [0, 1]}),
                                            "Fig. 7", "alpha [deg]"),
    "study": lambda: F.study_figure(_fake_study(), "C2+SCAS-C0"),
    "schedule": lambda: F.schedule_figure(_schedule(), "Fig. 14: SCAS-C0 gains"),
}


@pytest.mark.parametrize("name", sorted(FIGURES))
def test_figure_has_no_overlapping_text(name):
    fig = FIGURES[name]()
    try:
        assert F.overlapping_texts(fig) == []
    finally:
        plt.close(fig)


def test_schedule_figure_groups_panels_by_command():
    fig = F.schedule_figure(_schedule())
    axes = [ax for ax in fig.axes if ax.get_lines()]
    assert len(axes) == 2 and all(len(ax.get_lines()) <= 12 for ax in axes)
    for ax in axes:  # legend outside the data area
        lg = ax.get_legend()
        fig.canvas.draw()
        assert not lg.get_window_extent().overlaps(ax.get_window_extent().shrunk(0.98, 0.98))
    plt.close(fig)


def test_special_points_numbered_by_ascending_alpha():
    sp = [{"type": "LP", "cp": -6.75, "alpha_deg": 15.1, "branch": "equilibrium"},
          {"type": "LP", "cp": -8.75, "alpha_deg": 5.19, "branch": "equilibrium"},
          {"type": "LPC", "cp": 15.08, "alpha_deg": 19.0, "branch": "LCO 1"},
          {"type": "LP", "cp": -6.12, "alpha_deg": 12.3, "branch": "equilibrium"}]
    labels = [(s["label"], s["alpha_deg"]) for s in F.number_special_points(sp)]
    assert labels == [("1 LP", 5.19), ("2 LP", 12.3), ("3 LP", 15.1), ("4 LPC", 19.0)]


def test_interactive_bifurcation_conventions():
    pytest.importorskip("plotly")
    from b1ctrl.report.interactive import study_plotly

    fig = study_plotly(_fake_study())
    lines = [t for t in fig.data if t.mode == "lines"]
    assert {t.line.dash for t in lines} == {"solid", "dash"}  # stable / unstable equilibria
    assert any(t.opacity < 1 for t in lines)  # extrapolated part lighter
    sym = {t.marker.symbol for t in fig.data if t.mode == "markers"}
    assert "circle" in sym  # stable LCO maxima filled
    sp = [t for t in fig.data if t.name == "special points"][0]
    assert any("HB" in h and "supercritical" in h for h in sp.hovertext)
    assert any(s["type"] == "rect" for s in fig.layout.shapes)  # validity window shaded


def test_column_table_lists_each_column_once(tmp_path):
    dp = DataProducts(tmp_path)
    for i in range(6):
        dp.write(f"branch_{i}.csv", pd.DataFrame({"alpha_deg": [1.0], "stable": [True]}), "demo")
    dp.write("other.csv", pd.DataFrame({"period_s": [2.0]}), "demo")
    t = dp.column_table()
    assert list(t["column"]) == ["alpha [deg]", "period [s]", "stable [-]"]
    assert t.set_index("column").loc["alpha [deg]", "files"].startswith("6 files, e.g. branch_0.csv")
    assert t.set_index("column").loc["period [s]", "files"] == "other.csv"
    assert len(dp.dictionary()) == 13  # the full listing keeps every file and column


def test_numeric_tables_are_written_by_arrow_and_read_back_to_the_same_doubles():
    from b1ctrl.report.dataproducts import csv_text

    rng = np.random.default_rng(3)
    df = pd.DataFrame({"t [s]": np.arange(3000) * 0.01, "alpha [deg]": rng.normal(size=3000) * 1e-5,
                       "n [1]": np.arange(3000)})
    df.loc[7, "alpha [deg]"] = np.nan
    df.loc[8, "alpha [deg]"] = -np.inf
    text = csv_text(df)
    assert text.splitlines()[0] == "t [s],alpha [deg],n [1]"
    back = pd.read_csv(io.StringIO(text))
    assert list(back.columns) == list(df.columns)
    for c in df.columns:
        assert np.array_equal(back[c].to_numpy(), df[c].to_numpy(), equal_nan=True)
    flags = df.assign(stable=True)            # a flag column: pandas writes the table
    assert csv_text(flags) == flags.to_csv(index=False)


def test_label_placement_equals_trying_every_offset():
    """_place_labels measures a label once per alignment and translates the box to the other
    offsets: the offsets chosen are those of laying the label out at every offset in turn, the
    labels kept overlap neither each other nor other text, and stay inside the axes."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.text import Annotation, Text

    from b1ctrl.report import figures as F

    rng = np.random.default_rng(5)
    pts = [(f"{i + 1} LPC", float(x), float(y)) for i, (x, y) in enumerate(rng.uniform(0, 1, (40, 2)) ** 2)]

    def brute(ax, labels):
        fig = ax.figure
        fig.draw_without_rendering()
        r = fig.canvas.get_renderer()
        taken = [t.get_window_extent(r) for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]
        box = ax.get_window_extent(r)
        for text, x, y in labels:
            for dx, dy in F._LABEL_OFFSETS:
                a = ax.annotate(text, (x, y), textcoords="offset points", xytext=(dx, dy), fontsize=8,
                                ha="left" if dx >= 0 else "right")
                bb = a.get_window_extent(r)
                if (box.contains(bb.x0, bb.y0) and box.contains(bb.x1, bb.y1)
                        and not any(bb.overlaps(o) for o in taken)):
                    taken.append(bb)
                    break
                a.remove()

    placed = []
    for place in (F._place_labels, brute):
        fig, ax = plt.subplots(figsize=(4, 3))
        ax.plot([p[1] for p in pts], [p[2] for p in pts], "o")
        ax.set_title("a title that takes room")
        place(ax, pts)
        fig.draw_without_rendering()
        r = fig.canvas.get_renderer()
        ann = fig.findobj(Annotation)
        placed.append([(a.get_text(), tuple(a.xyann), a.get_ha()) for a in ann])
        boxes = [a.get_window_extent(r) for a in ann]
        frame = ax.get_window_extent(r)
        assert all(frame.contains(b.x0, b.y0) and frame.contains(b.x1, b.y1) for b in boxes)
        assert not any(boxes[i].overlaps(boxes[j]) for i in range(len(boxes)) for j in range(i))
        plt.close(fig)
    assert placed[0] == placed[1]
    assert 5 < len(placed[0]) < len(pts)   # crowded: some labels fit, some are left out


def test_pdf_tables_without_wrapping_cells_take_the_string_path():
    """_fits_one_line: a cell wider than its column (less the padding) or holding a line break
    keeps the table on paragraphs (which wrap); the header is measured in the bold font."""
    from reportlab.pdfbase.pdfmetrics import stringWidth

    from b1ctrl.report import document as D

    D._register_fonts()
    header, rows = ["a", "b"], [["1.25", "x"], ["-3", "yy"]]
    w = stringWidth("1.25", D._FONT, 7) + 4.0
    assert D._fits_one_line(header, rows, [w, 50.0], 7, 4.0)
    assert not D._fits_one_line(header, rows, [w - 0.5, 50.0], 7, 4.0)
    assert not D._fits_one_line(header, [["1", "two\nlines"]], [50.0, 50.0], 7, 4.0)
    wide = "a header"
    wb = stringWidth(wide, D._FONT_BOLD, 7) + 4.0
    assert stringWidth(wide, D._FONT, 7) + 4.0 < wb    # bold is wider: measured as bold
    assert not D._fits_one_line([wide, "b"], rows, [wb - 0.1, 50.0], 7, 4.0)
