"""Each finding's wording against the table it was computed from; the paper-vs-workbench table; helpers."""
import math
import re

import numpy as np
import pandas as pd
import pytest

from b1ctrl.paper.findings import (
    C2_STIFFNESS,
    criticality_word,
    distinct_values,
    efficiency_comparison,
    hopf_mode,
    paper_vs_workbench,
    ratio_text,
)
from b1ctrl.report.formatting import fmt_number, fmt_range


@pytest.fixture(scope="module")
def fs(paper):
    _, r = paper
    return {f.key: f for f in r.findings}


def test_helpers():
    assert criticality_word(float("nan")) == "criticality not computed"
    assert criticality_word(None) == "criticality not computed"
    assert criticality_word(-0.2) == "supercritical" and criticality_word(0.1) == "subcritical"
    # de-duplicated after rounding: 15.6241 and 15.6249 are one number in the text
    assert distinct_values([15.6241, 15.6249, 11.78, float("nan")]) == [11.78, 15.62]


def test_no_raw_python_values_in_any_sentence(fs):
    for f in fs.values():
        assert not re.search(r"\b(nan|None|True|False|inf)\b", f.sentence), f.sentence
        assert f.source


def test_c0_folds(paper, fs):
    _, r = paper
    f = fs["c0_folds"]
    folds = r.rigid.folds.sort_values("alpha_deg")
    for a in folds["alpha_deg"]:
        assert fmt_number(a, 2) in f.sentence
    assert f.holds == bool(len(folds) == 3 and ((folds["alpha_deg"] - folds["paper_alpha_deg"]).abs() < 0.05).all())
    eq = r.rigid.study.equilibrium_points()
    eq = eq[eq["in_validity"] & (eq["alpha_deg"] > folds["alpha_deg"].min())]
    assert f"unstable on {fmt_number(100 * (~eq['stable']).mean(), 0)} %" in f.sentence


def test_open_loop_onset(paper, fs):
    _, r = paper
    f = fs["open_loop_onset"]
    on = r.flex.onset
    for c, v in on.items():
        assert f"{c} {fmt_number(v, 2)} deg" in f.sentence
    earlier = on["C1"] < on["C0"] and on["C2"] < on["C0"]
    assert f.holds == earlier
    assert ("lose stability earlier" in f.sentence) == earlier
    # the mechanism named is the type of the special point at the onset
    sp = r.flex.special
    c2 = sp[(sp["config"] == "C2") & ((sp["alpha_deg"] - on["C2"]).abs() < 1e-6)]
    if len(c2) and c2["type"].iloc[0] == "LP":
        assert "C2 " + fmt_number(on["C2"], 2) + " deg (at a fold" in f.sentence


@pytest.mark.parametrize("cfg", ["C0", "C1", "C2"])
def test_scas_c0_hopf(paper, fs, cfg):
    _, r = paper
    f = fs[f"hopf_{cfg}"]
    t5 = r.scas_c0.table5
    hb = t5[(t5["model"] == f"{cfg}+SCAS-C0") & (t5["type"] == "Hopf") & (t5["branch"] == "equilibrium")]
    if not len(hb):
        assert "no Hopf point" in f.sentence
        return
    for a, l1 in zip(hb["alpha_com_deg"], hb["l1"]):
        assert f"{fmt_number(a, 2)} deg ({criticality_word(l1)}, l1 = {fmt_number(l1, 3)})" in f.sentence
    # the named mode: its frequency is the Hopf point's own (2 pi / period of the continuation's HB row)
    first = hb.sort_values("alpha_com_deg").iloc[0]
    mode = hopf_mode(r.scas_c0.studies[cfg], float(first["alpha_com_deg"]))
    assert f"is the {mode['name']} mode" in f.sentence
    assert mode["omega_radps"] == pytest.approx(2 * math.pi / first["period_s"], rel=1e-6)
    assert f"omega = {fmt_number(mode['omega_radps'], 2)} rad/s" in f.sentence


def test_short_period_damping(paper, fs):
    _, r = paper
    for mdl, g in r.scas_c0.sp_track.groupby("model"):
        g = g[(g["alpha_com_deg"] >= -10) & (g["alpha_com_deg"] <= 20)]
        f = fs[f"sp_damping_{mdl.split('+')[0]}"]
        assert fmt_range(g["sp_zeta"].min(), g["sp_zeta"].max()) in f.sentence
        at = g["alpha_com_deg"].iloc[int(np.argmin(g["sp_zeta"].to_numpy()))]
        assert f"lowest at alpha_com = {fmt_number(at, 1)} deg" in f.sentence


def test_c2_lco(paper, fs):
    _, r = paper
    st = r.scas_c0.studies["C2"]
    df = st.periodic_points(st.periodic[0][1])
    f = fs["c2_lco"]
    assert f"maximum alpha up to {fmt_number(df['alpha_deg'].max(), 2)} deg" in f.sentence
    assert f"amplitude (max - min) up to {fmt_number((df['alpha_deg'] - df['alpha_min_deg']).max(), 2)} deg" in f.sentence
    assert "nan" not in f.sentence and f"stable on {fmt_number(100 * df['stable'].mean(), 0)} %" in f.sentence


def test_flexibility_margin(paper, fs):
    _, r = paper
    m, f = r.margin, fs["margin"]
    assert f"k <= {fmt_number(m.margin_k, 3)}" in f.sentence
    assert f"C1 (k = 1) is {fmt_number(abs(1 - m.margin_k), 3)} {'above' if m.margin_k < 1 else 'BELOW'}" in f.sentence
    assert f"{fmt_number(abs(m.margin_k - C2_STIFFNESS), 3)} {'below' if m.margin_k > C2_STIFFNESS else 'ABOVE'}" in f.sentence
    # every GH point once, each with one k value (the softer study's k_gh among them)
    ks = re.findall(r"k = (\d\.\d{3}) \(alpha_com", f.sentence)
    assert sorted(ks) == sorted(fmt_number(k, 3) for k in m.gh["stiffness"])
    assert fmt_number(r.softer.k_gh, 3) in ks


def test_softer_structure(paper, fs):
    _, r = paper
    so, f = r.softer, fs["softer_structure"]
    t = so.table
    lpc = distinct_values(t[t["type"] == "Periodic fold"]["alpha_com_deg"])
    listed = f.sentence.split("periodic folds at ")[1].split(" deg")[0].split(", ")
    assert listed == [fmt_number(v, 2) for v in lpc] and len(set(listed)) == len(listed)
    pct = 100 * (1 - so.k / C2_STIFFNESS)
    assert f"modal frequencies {fmt_number(abs(pct), 0)} % below C2's" in f.sentence
    assert f"generalised-Hopf point used is k = {fmt_number(so.k_gh, 3)}" in f.sentence
    # the claim is computed: structure <=> supercritical Hopf with a periodic fold after it and one folding back
    h = t[(t["type"] == "Hopf") & (t["branch"] == "equilibrium")]
    h = h.loc[(h["alpha_com_deg"] - f.values["hopf_deg"]).abs().idxmin()]
    folds = t[t["type"] == "Periodic fold"]["alpha_com_deg"]
    expect = bool(h["l1"] < 0 and (folds < h["alpha_com_deg"] - 0.5).any()
                  and ((folds - h["alpha_com_deg"]).abs() < 1.0).any())
    assert f.holds == expect
    assert ("NOT the paper's Table 5 structure" in f.sentence) == (not expect)


def test_fig20_experiment_is_not_called_an_attractor_when_decaying(paper, fs):
    _, r = paper
    if r.softer.history is None:
        assert "fig20_experiment" not in fs
        return
    f = fs["fig20_experiment"]
    if f.values["verdict"] == "decaying":
        assert "not an attractor" in f.sentence and f.holds is False
        assert f"damping ratio about {fmt_number(f.values['zeta'], 3)}" in f.sentence
    else:
        assert "not an attractor" not in f.sentence


def test_scas_c1_worst_point_is_the_argmax_of_level(paper, fs):
    _, r = paper
    for cfg, g in r.scas_c1.hq.groupby("config"):
        f = fs[f"scas_c1_{cfg}"]
        assert ("NOT stable" in f.sentence) == (not r.scas_c1.stable_everywhere[cfg])
        assert fmt_range(g["sp_zeta"].min(), g["sp_zeta"].max()) in f.sentence
        worst = g["level"].max()
        if worst != g["level"].min():
            at = distinct_values(g.loc[g["level"] == worst, "alpha_com_deg"], 1)
            assert f"level {worst} at alpha_com = {', '.join(fmt_number(a, 1) for a in at)} deg" in f.sentence


def test_lco_point_b(paper, fs):
    _, r = paper
    c = r.th.lco_compare.set_index("quantity")
    f = fs["lco_point_B"]
    ra = c.loc["amplitude (max-min), deg", "relative difference"]
    assert f"({fmt_number(100 * ra, 2)} %)" in f.sentence
    assert fmt_number(c.loc["amplitude (max-min), deg", "periodic branch"], 3) in f.sentence


def test_efficiency_states_both_procedures_and_times(paper, fs):
    out, r = paper
    tab, f = efficiency_comparison(r)
    assert f.sentence == fs["efficiency"].sentence
    t_cont = sum(r.scas_c0.studies["C2"].seconds.values())
    assert fmt_number(r.efficiency.seconds, 1) + " s" in f.sentence and fmt_number(t_cont, 1) + " s" in f.sentence
    assert f"a ratio of {ratio_text(r.efficiency.seconds / t_cont)}" in f.sentence
    assert list(tab["fact"])[:3] == ["Hopf onset, alpha_com deg", "criticality",
                                     "bistable window (a large cycle coexisting with a stable trim below the onset)"]
    runs = r.efficiency.runs
    # every simulation is listed and the reported time covers at least their integration time
    assert len(runs) >= 6 and r.efficiency.seconds >= runs["wall_s"].sum()
    lo, hi = r.efficiency.bracket_deg
    assert hi - lo <= r.efficiency.tol_deg + 1e-12
    # the simulation procedure finds the Hopf inside its bracket and the bistability; its criticality is the
    # continuation's, or the sentence gives the measured reason: the stable small cycle ends closer to the
    # Hopf than the nearest distance the procedure tried (on the shipped data: 0.025 deg against 0.15 deg)
    hb = [s for s in r.scas_c0.studies["C2"].special_points() if s["type"] == "HB" and s["branch"] == "equilibrium"]
    first = min(hb, key=lambda s: s["cp"])
    assert lo <= first["cp"] <= hi and r.efficiency.converged and r.efficiency.bistable
    if r.efficiency.criticality != criticality_word(first["l1"]):
        assert f.values["criticality_explained"] and "less than the simulation procedure's nearest distance" in f.sentence
        assert not f.holds
    # the verdict of cost is the measured ratio (with the compiled integrator the simulations are cheaper)
    assert ("does NOT hold" in f.sentence) == (r.efficiency.seconds / t_cont <= 1.0)
    html = (out / "b1ctrl_report.html").read_text()
    assert "Every simulation of the benchmark" in html


def test_paper_vs_workbench_has_a_reason_everywhere(paper):
    out, r = paper
    pvw = paper_vs_workbench(r)
    assert pvw["reason"].str.len().min() > 5
    assert not pvw["item"].duplicated().any()
    assert set(pvw["calibration target"]) <= {"yes", "no"} and set(pvw["agrees"]) <= {"yes", "no"}
    for col in pvw.columns:
        assert not pvw[col].astype(str).str.fullmatch(r"(nan|None|True|False|)").any(), col
    hopf = pvw[pvw["item"].str.startswith("Table 5 #1 Hopf")].iloc[0]
    assert hopf["calibration target"] == "yes"
    t5 = r.scas_c0.table5
    hb = t5[(t5["model"] == "C2+SCAS-C0") & (t5["type"] == "Hopf")].sort_values("alpha_com_deg")
    for a in hb["alpha_com_deg"]:
        assert fmt_number(a, 2) in hopf["workbench"]
    if hopf["agrees"] == "no":
        h0 = float(hb["alpha_com_deg"].iloc[0])
        # inside the fitted 0.2-deg window, or a stated miss, with the measured distance either way
        assert ("inside the 0.2-deg window" in hopf["reason"]) == (abs(h0 - 15.05) <= 0.2)
        assert f"{h0 - 15.05:+.3f} deg" in hopf["reason"] or f"{h0 - 15.05:+.2f} deg" in hopf["reason"]
    # the csv written by the job is the same table (its headers carry units: 'name [unit]')
    pd.testing.assert_frame_equal(_plain_headers(pd.read_csv(out / "paper_vs_workbench.csv", keep_default_na=False)),
                                  pvw.astype(str), check_dtype=False)


def _plain_headers(df):
    """Column names without their ' [unit]' suffix (the job's CSVs have unit headers)."""
    return df.rename(columns=lambda c: re.sub(r"\s*\[[^\]]*\]$", "", c))


def test_report_crosscheck_table_has_no_duplicates(paper):
    out, _ = paper
    cr = _plain_headers(pd.read_csv(out / "crosscheck.csv"))
    assert not cr.duplicated(subset=["model", "type", "continuation_cp"]).any()
    assert (cr.groupby("model").size() > 0).all() and {"C0", "C1", "C2", "C2+SCAS-C0"} <= set(cr["model"])
