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


def test_html_is_self_contained(paper):
    out, _ = paper
    html = (out / "b1ctrl_report.html").read_text()
    assert not re.search(r"""(src|href)\s*=\s*['"]?(https?:)?//""", html)
    assert "<script" not in html and "@import" not in html
    assert html.count("data:image/png;base64,") >= 10
    for title in ("Unaugmented rigid model C0", "Unaugmented flexible models", "SCAS-C0", "Time histories",
                  "SCAS-C1", "Linear prediction vs continuation", "Efficiency", "Paper vs workbench"):
        assert title in html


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
    assert "Control laws compared" in (out / "b1ctrl_report.html").read_text()
    # every law x configuration has margins and HQ rows
    assert len(c.margins_summary) == len(c.hq_summary) == 9
