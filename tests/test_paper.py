"""End-to-end: the main job on a reduced grid; report contents; cross-checks; LCO vs periodic branch."""
import re

import numpy as np
import pytest

# the ``paper`` fixture (the quick main job, run once per session) is in conftest.py


def test_reports_and_csvs_exist(paper):
    out, _r = paper
    for f in ("b1ctrl_report.html", "b1ctrl_report.pdf", "schedule_scas_c0.csv", "schedule_scas_c1.csv",
              "branch_c2_scas_c0.csv", "special_points.csv", "crosscheck.csv", "paper_vs_workbench.csv"):
        assert (out / f).stat().st_size > 100, f


def _outside_plotly(html):
    """The HTML without the inlined plotly.js bundle (asserted to be there exactly once)."""
    assert html.count("plotly.js v") == 1
    start = html.index("plotly.js v")
    return html[:html.rfind("<script>", 0, start)] + html[html.index("</script>", start):]


def test_html_is_self_contained(paper):
    out, _ = paper
    html = (out / "b1ctrl_report.html").read_text()
    outside = _outside_plotly(html)
    assert not re.search(r"""(src|href)\s*=\s*['"]?(https?:)?//""", outside)
    assert not re.search(r"https?://", outside) and "@import" not in outside
    assert html.count("data:image/png;base64,") >= 5
    for title in ("Unaugmented rigid model C0", "Unaugmented flexible models", "SCAS-C0", "Time histories",
                  "SCAS-C1", "Linear prediction vs continuation", "Efficiency", "Paper vs workbench",
                  "Appendix: data dictionary"):
        assert title in html


def test_html_has_interactive_diagrams_and_clean_cells(paper):
    out, _ = paper
    html = (out / "b1ctrl_report.html").read_text()
    assert html.count("Plotly.newPlot(") >= 10
    for what in ("C0 open loop: alpha vs delta_sht", "C2+SCAS-C0: alpha vs alpha_com", "eigenvalue migration",
                 "gain schedule", "time histories", "Floquet multipliers", "eigenvalues: "):
        assert what in html, what
    cells = re.findall(r"<td>(.*?)</td>", html)
    assert len(cells) > 500
    assert not {"None", "nan", "NaN", "True", "False", "inf"} & set(cells)
    # ranges read "a to b", never "-0.26-0.32"
    assert not any(re.fullmatch(r"[\u2212-]?\d+\.\d+-\d+\.\d+", c) for c in cells)


def _pdf_pages(out):
    pypdf = pytest.importorskip("pypdf")
    return [p.extract_text() for p in pypdf.PdfReader(str(out / "b1ctrl_report.pdf")).pages]


def _squash(text):
    return re.sub(r"\s+", "", text)


def test_pdf_shows_every_column_of_every_table(paper):
    from b1ctrl.report.document import table_cells

    out, r = paper
    pages = _pdf_pages(out)
    assert len(pages) == r.pages >= 15
    flat = _squash("".join(pages))
    n_tables = 0
    for sec in r.report.sections:
        for kind, payload, cap in sec.items:
            if kind != "table":
                continue
            header, rows = table_cells(*payload)
            n_tables += 1
            assert _squash(header[-1]) in flat, (cap, header[-1])
            if rows:
                assert _squash(rows[-1][-1]) in flat, (cap, rows[-1][-1])
    assert n_tables >= 15
    # the paper-versus-workbench page shows the workbench values, not just item and paper
    pvw = r.report.sections[[s.title for s in r.report.sections].index("Paper vs workbench")]
    df = [p for k, p, _ in pvw.items if k == "table"][0][0]
    for v in df["workbench"]:
        assert _squash(str(v)) in flat, v


def test_pdf_multi_page_tables_repeat_their_header(paper):
    out, r = paper
    pages = _pdf_pages(out)
    start = next(i for i, t in enumerate(pages) if "Columns of every CSV file" in t)
    assert len(pages) - start >= 2  # the data dictionary spans pages
    for t in pages[start:]:  # no page holds a tail of the table without its header row
        assert "column" in t and "meaning" in t and "files" in t


def test_pdf_bookmarks_and_running_header(paper):
    pypdf = pytest.importorskip("pypdf")
    out, r = paper
    rd = pypdf.PdfReader(str(out / "b1ctrl_report.pdf"))
    titles = [o["/Title"] for o in rd.outline]
    assert titles == [f"{i + 1}. {s.title}" for i, s in enumerate(r.report.sections)]
    for t in _pdf_pages(out):
        assert "data: b1 (" in t


#: CSV files of the main job with formats owned elsewhere (not yet in the unit-header data dictionary).
FOREIGN_FORMATS = ("schedule_",)


def test_every_csv_has_units_and_no_machine_path(paper):
    from pathlib import Path

    import pandas as pd

    from b1ctrl.report.dataproducts import HEADER_RE

    out, r = paper
    csvs = sorted(out.glob("*.csv"))
    names = {p.name for p in csvs}
    for f in ("branch_c0_open_loop.csv", "branch_c1_open_loop.csv", "branch_c2_open_loop.csv",
              "branch_c1_scas_c1.csv", "branch_c2_scas_c1.csv", "hopf_curve_stiffness.csv", "history_ramp.csv",
              "history_a.csv", "hq_scas_c1.csv", "special_points.csv", "data_dictionary.csv",
              "fold_back_stiffness.csv", "fold_back_cusps.csv"):
        assert f in names, f
    assert any(n.startswith("branch_c1x") for n in names)
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    for p in csvs:
        if p.name.startswith(FOREIGN_FORMATS):
            continue  # the gain schedules have their own documented format (docs/control_laws.md)
        df = pd.read_csv(p)
        bad = [c for c in df.columns if not HEADER_RE.match(c)]
        assert not bad, (p.name, bad)
        assert p.name.split("_")[0] in readme, p.name
        if p.name.startswith("branch_") and "periodic" not in p.name:
            assert "in_validity_range [-]" in df.columns
    c0 = pd.read_csv(out / "branch_c0_open_loop.csv")
    assert c0["alpha [deg]"].max() < 30 and c0["in_validity_range [-]"].mean() > 0.5
    dd = pd.read_csv(out / "data_dictionary.csv")
    assert set(dd["file [-]"]) >= {n for n in names if not n.startswith(FOREIGN_FORMATS)} - {"data_dictionary.csv"}
    forbidden = [str(out), str(Path.cwd()), str(Path.home()) + "/", "/tmp/", "/work/"]
    for p in list(out.iterdir()):
        if p.suffix in (".csv", ".html", ".json"):
            text = p.read_text(errors="replace")
            if p.suffix == ".html":
                text = _outside_plotly(text)
            for s in forbidden:
                assert s not in text, (p.name, s)


def test_crosscheck_has_no_duplicate_rows(paper):
    import pandas as pd

    from b1ctrl.report.document import table_cells

    out, r = paper
    cc = pd.read_csv(out / "crosscheck.csv")
    assert len(cc) and not cc.duplicated().any()
    sec = r.report.sections[[s.title for s in r.report.sections].index("Linear prediction vs continuation "
                                                                          "(cross-check)")]
    payload = [p for k, p, _ in sec.items if k == "table"][0]
    assert len(table_cells(*payload)[1]) == len(cc)  # what is rendered is what is exported


def test_report_figures_have_no_colliding_text(paper):
    _, r = paper
    assert r.report.text_overlaps() == []
    assert r.report.clipped_texts() == []     # constrained figures are saved without a tight box


def test_pdf_has_expected_pages(paper):
    out, r = paper
    data = (out / "b1ctrl_report.pdf").read_bytes()
    assert data[:5] == b"%PDF-"
    assert len(re.findall(rb"/Type\s*/Page[^s]", data)) == r.pages >= 15


def test_linear_prediction_brackets_every_refined_point(paper):
    """Every LP/HB of every equilibrium branch in the grid range has an independent linear prediction (trims on a
    grid, eigenvalues of their StateSpace models) within half a grid step, and no prediction is unconfirmed."""
    _, r = paper
    for key in ("rigid", "flex", "scas_c0"):
        cr = getattr(r, key).crosscheck
        assert len(cr) > 0 and set(cr["type"]) <= {"LP", "HB"}, cr
        assert np.all(np.abs(cr["difference"].to_numpy()) < cr["grid_step"].to_numpy() / 2), cr


def test_lco_at_point_B_matches_periodic_branch(paper):
    _, r = paper
    cmp = r.th.lco_compare
    assert cmp is not None
    amp = cmp[cmp["quantity"] == "amplitude (max-min), deg"].iloc[0]
    assert abs(amp["relative difference"]) < 0.02
    per = cmp[cmp["quantity"] == "period, s"].iloc[0]
    assert abs(per["relative difference"]) < 0.01


def test_c2_scas_c0_has_supercritical_hopf(paper):
    _, r = paper
    t5 = r.scas_c0.table5
    hb = t5[(t5["model"] == "C2+SCAS-C0") & (t5["type"] == "Hopf")]
    assert len(hb) >= 1 and (hb["l1"] < 0).all()
    # the rigid design keeps C0 stable over the whole range (Fig. 13)
    assert r.scas_c0.studies["C0"].equilibrium_points().query("-10 <= cp <= 20")["stable"].all()
    assert r.scas_c0.sp_errors.max() < 1e-8


def test_scas_c1_stabilises_both(paper):
    _, r = paper
    assert r.scas_c1.stable_everywhere == {"C1": True, "C2": True}


@pytest.mark.parametrize("name", ["rigid", "flexible", "scas-c0", "time-histories", "scas-c1"])
def test_each_study_runs_from_the_cli(name, tmp_path, capsys):
    from b1ctrl.cli import main

    assert main(["study", name, "--quick", "--out", str(tmp_path)]) == 0
    stem = "report_" + name.replace("-", "_")
    assert (tmp_path / f"{stem}.html").stat().st_size > 2000
    assert (tmp_path / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"


def test_flexibility_margin_and_fold_back_structure(paper):
    """The Hopf curve in (alpha_com, stiffness) has a GH point; just on its supercritical side the LCO
    folds back to lower alpha_com than the Hopf (bistability, as in the paper's Table 5)."""
    _, r = paper
    m = r.margin
    assert 0.5 < m.margin_k < 1.0  # C2 (k = 0.5) below the margin, C1 (k = 1) above
    # located where the Hopf curve turns in k inside the window, not read off a curve point
    assert m.margin_where == "P2MAX"
    inside = m.curve[(m.curve["alpha_com_deg"] >= -10.0) & (m.curve["alpha_com_deg"] <= 20.0)]
    assert inside["stiffness"].max() <= m.margin_k < inside["stiffness"].max() + 1e-3
    so = r.softer
    assert so is not None and so.k < 0.5
    t = so.table
    hb = t[(t["type"] == "Hopf") & (t["branch"] == "equilibrium")]
    folds = t[t["type"] == "Periodic fold"]
    hb_main = hb[(hb["alpha_com_deg"] > 12) & (hb["alpha_com_deg"] < 20)]
    assert len(hb_main) and (hb_main["l1"].iloc[0] < 0)
    assert (folds["alpha_com_deg"] < hb_main["alpha_com_deg"].iloc[0] - 1.0).any()


def test_control_laws_comparison_in_main_job(paper):
    out, r = paper
    for f in ("control_laws_margins.csv", "control_laws_hq.csv", "control_laws_flexibility.csv"):
        assert (out / f).stat().st_size > 100, f
    c = r.laws
    fl = c.flexibility.set_index("law")
    assert list(fl.index) == ["scas-c0", "scas-c1", "scas-c2", "scas-rb"]
    assert fl.loc["scas-c0", "k_margin"] == r.margin.margin_k
    # the full-state laws designed soft are Hopf-free over the whole family; SCAS-C1 only above ~0.33
    assert fl.loc["scas-c1", "k_margin"] < 0.4
    assert fl.loc["scas-rb", "status"] == "no instability"
    # the margins computed as jobs of their own replaced every pending row
    assert "pending" not in set(fl["status"]) and c.seconds["flexibility"] > 0
    assert "Control laws compared" in (out / "b1ctrl_report.html").read_text()
    # every law x configuration has margins and HQ rows
    assert len(c.margins_summary) == len(c.hq_summary) == 9


def test_fold_back_curve_against_stiffness(paper):
    """The fold-back LPC of C2's LCO continued in (alpha_com, k) (cn.lpc_curve, in the worker): it passes
    through C2's own fold (k = 0.5) and its section is in the report."""
    out, r = paper
    fb = r.margin.fold_back
    assert fb is not None and len(fb) >= 5, r.margin.fold_back_status
    st = r.scas_c0.studies["C2"]
    h0 = min(s["cp"] for s in st.special_points() if s["type"] == "HB" and s["branch"] == "equilibrium")
    c2_lpc = [s["cp"] for s in st.special_points() if s["type"] == "LPC" and s["branch"] == "LCO from HB1"
              and s["cp"] < h0 - 0.5]
    k = fb["stiffness"].to_numpy()
    i = int(np.argmin(np.abs(k - 0.5)))     # the start: C2 itself (k = mean(w_C2 / w_C1) = 0.5 to 0.2 %)
    assert min(abs(fb["alpha_com_deg"].iloc[i] - a) for a in c2_lpc) < 0.05
    assert fb["stiffness"].min() < 0.5 < fb["stiffness"].max()
    assert "Bistable region against stiffness" in (out / "b1ctrl_report.html").read_text()
    # its soft end is a located cusp of cycles (lpc_curve's CPC, cusp="stop"), not a lost fold: at the
    # curve's softest point, within its location tolerance
    (cp,) = fb.attrs["cusps"]
    assert "cusp of cycles" in r.margin.fold_back_status and cp["stiffness_tol"] < 1e-4 and cp["residual"] < 1e-9
    assert abs(cp["stiffness"] - k.min()) < 1e-3 and 0.3 < cp["stiffness"] < 0.45
    assert "It ends at a cusp of cycles" in (out / "b1ctrl_report.html").read_text()
    import pandas as pd

    cusps = pd.read_csv(out / "fold_back_cusps.csv")
    assert len(cusps) == 1 and cusps["stiffness [1]"].iloc[0] == pytest.approx(cp["stiffness"], rel=1e-12)
    assert len(pd.read_csv(out / "fold_back_stiffness.csv")) == len(fb)


def test_run_time_appendix_lists_every_step(paper):
    import pandas as pd

    out, r = paper
    rt = pd.read_csv(out / "run_time.csv")
    main = rt[rt["step [1]"] > 0]
    assert len(main) == 9 and (main["wall [s]"] >= 0).all() and (main["main_cpu [s]"] >= 0).all()
    # the steps cover the job up to the report writing (which follows the table)
    assert 0.5 * r.seconds < main["wall [s]"].sum() <= r.seconds
    worker = rt[rt["step [1]"] == 0]
    # the schedules, the ramp, the control-law comparison, its flexibility margins, the efficiency
    # simulations, the fold-back LPC curve and the uncertainty sweep
    assert len(worker) == 7 and float(worker["worker_cpu [s]"].iloc[1]) > 0 and (worker["wall [s]"] > 0).all()
    assert worker["study [-]"].iloc[0].startswith("SCAS-C0 and SCAS-C1 gain schedules")
    # the jobs the main process may take back say where they ran, and every one ran somewhere
    for what, n in (("flexibility margins of SCAS-C1, SCAS-C2, SCAS-RB", 3), ("uncertainty sweep", 8)):
        row = worker[worker["study [-]"].str.startswith(what)]["study [-]"]
        assert len(row) == 1, what
        m = re.search(r"(\d+) in the worker process, (\d+) in the main process", row.iloc[0])
        assert m and int(m.group(1)) + int(m.group(2)) == n, row.iloc[0]
    # the sweep computed in the worker keeps its section's place: after the softer C2, before SCAS-C1
    titles = [s.title for s in r.report.sections]
    k = next(i for i, t in enumerate(titles) if t.startswith("Uncertainty: Hopf onset"))
    assert titles[k - 1].startswith("The paper's Table 5 structure in the stiffness family"), titles
    assert titles[k + 1].startswith("SCAS-C1"), titles


def test_fig20_start_inside_the_unstable_lco_returns_to_trim_and_outside_reaches_the_large_lco(paper):
    """Sec. V.C, Fig. 20 on the shipped C2: the bistable window has an unstable LCO around the stable trim."""
    _, r = paper
    f20 = r.th.fig20
    assert f20 is not None and list(f20["start"]) == ["inside", "outside"]
    ends = dict(zip(f20["start"], f20["ends_on"]))
    assert ends == {"inside": "trim", "outside": "LCO"}, f20
    out = f20.set_index("start").loc["outside"]
    assert out["alpha_max_last30_deg"] - out["alpha_min_last30_deg"] > 3.0       # the large LCO


@pytest.mark.slow
def test_fig19_ramp_jumps_to_large_amplitude_lcos():
    """The full Fig. 19 ramp (15e-6 deg/s across the workbench's Hopf): max alpha rises by more than 3 deg."""
    from b1ctrl.paper.augmented import ramp_job

    df, _, ramp = ramp_job(None, quick=False)
    assert ramp.start_deg < df.attrs["hopf_linear_deg"] < ramp.end_deg
    a = df["alpha_deg"].to_numpy()
    n = a.size // 20
    assert a[-n:].max() - a[:n].max() > 3.0


def test_studies_take_the_schedules_designed_in_the_worker(paper):
    """The SCAS studies of the main job use the schedules the worker designed (one design per law
    and run): the same gains as a design here, and the design time reported is the worker's."""
    from b1ctrl.aircraft import as_fleet
    from b1ctrl.paper.augmented import scas_c0_schedule, scas_c1_schedule

    _, r = paper
    fleet = as_fleet(None)
    for res, design in ((r.scas_c0, scas_c0_schedule), (r.scas_c1, scas_c1_schedule)):
        ref = design(fleet, quick=True)
        assert np.array_equal(res.schedule.alpha_com_deg, ref.alpha_com_deg)
        assert np.array_equal(res.schedule.K, ref.K)
    assert r.scas_c0.seconds["schedule"] > 0 and r.scas_c1.schedule_seconds > 0


def test_designed_schedule_of_the_wrong_law_is_refused():
    from b1ctrl.aircraft import as_fleet
    from b1ctrl.errors import InputError
    from b1ctrl.paper.augmented import scas_c0_schedule, scas_c1_study

    fleet = as_fleet(None)
    with pytest.raises(InputError, match="scas-c1 GainSchedule"):
        scas_c1_study(None, data=fleet, quick=True, designed=(scas_c0_schedule(fleet, quick=True), 1.0))


def test_worker_queue_hands_out_one_job_at_a_time_and_gives_waiting_ones_back():
    """The main job's WorkerQueue on a one-thread pool: nothing is handed to the worker before it is
    free, so a job pushed at position 0 runs next even though others were queued first, a job pushed
    ``before`` a kind goes ahead of the first waiting one of it, and steal() runs waiting jobs of the
    given kinds here, the last queued first, while keep_going() says so; errors reach the reader."""
    import threading
    import time
    from concurrent.futures import ThreadPoolExecutor

    from b1ctrl.paper.job import WorkerQueue

    order, gate = [], threading.Event()

    def work(name):
        if name == "busy":
            gate.wait(10)
        if name == "bad":
            raise ValueError("bad job")
        order.append(name)
        return name

    with ThreadPoolExecutor(max_workers=1) as pool:
        wq = WorkerQueue(pool)
        busy = wq.push(work, "busy")
        t0 = time.monotonic()
        while wq._pending and time.monotonic() - t0 < 10:
            time.sleep(0.001)       # until the feeder has handed "busy" over
        a = wq.push(work, "a")
        t = [wq.push(work, f"t{k}", kind="t", arg=k) for k in range(3)]
        first = wq.push(work, "first", position=0)
        u = wq.push(work, "u", kind="u", before="t")
        bad = wq.push(work, "bad")
        here = []
        wq.steal(lambda job: here.append(job.arg) or f"here{job.arg}", ("t",), lambda: len(here) < 2)
        assert here == [2, 1]
        gate.set()
        wq.close()
        assert [j.result() for j in t] == ["t0", "here1", "here2"]
        assert first.result() == "first" and u.result() == "u" and a.result() == "a"
        with pytest.raises(ValueError, match="bad job"):
            bad.result()
        assert [j.here for j in t] == [False, True, True]
    assert order == ["busy", "first", "a", "u", "t0"]


def test_periodic_families_say_how_they_end(paper):
    """The report's table of C2+SCAS-C0's periodic families: one row per family, its orbit count and
    the status of every direction run (e.g. a homoclinic end, HOMOCLINIC_TOL)."""
    from b1ctrl.continuation import Status
    from b1ctrl.paper.augmented import periodic_ends

    out, r = paper
    st = r.scas_c0.studies["C2"]
    ends = periodic_ends(st)
    assert len(ends) == len(st.periodic) > 0
    assert list(ends["orbits"]) == [len(po.points) for _, po, _ in st.periodic]
    values = {s.value for s in Status}
    assert all(part in values for e in ends["end"] for part in e.split(" / "))
    assert (ends["alpha_com_min_deg"] <= ends["end_alpha_com_deg"]).all()
    assert "How each periodic family of C2+SCAS-C0 ends" in (out / "b1ctrl_report.html").read_text()
