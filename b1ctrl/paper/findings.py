"""The report's findings and the paper-versus-workbench table, computed from the results they summarise.

Every finding is a :class:`Finding`: its sentence, whether the claim in it holds on these results, and
its source (the result field and the values the sentence was computed from). When a claim does not
hold the sentence says so instead of repeating the paper's wording. Numbers are written with
:mod:`b1ctrl.report.formatting`, so sentences and tables agree.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from b1ctrl.paper.reference import TABLE3, TABLE5, TYPE_NAMES
from b1ctrl.report.formatting import MISSING, fmt_number, fmt_range

__all__ = [
    "C2_STIFFNESS",
    "CALIBRATION_TARGETS",
    "Finding",
    "criticality_word",
    "distinct_values",
    "efficiency_comparison",
    "findings",
    "hopf_mode",
    "paper_vs_workbench",
    "ratio_text",
]

#: Stiffness factor of C2 on the C1 frequencies (Table 2: C2 = C1 / 2 to within 0.2 %).
C2_STIFFNESS = 0.5

#: Paper values the shipped data were fitted to (studies/calibrate_joint.py, which reuses the design functions
#: of studies/calibrate_rigid.py, and studies/calibrate_elastic.py): agreement there is by construction and is
#: no evidence for the model.
CALIBRATION_TARGETS = {
    "Table 3 folds": "studies/calibrate_joint.py (rigid tables fitted to Table 3 and Fig. 7)",
    "C2 unstable above alpha": "studies/calibrate_joint.py (C2 fold 1 pulled towards 4.5 deg, folds 2-3 removed)",
    "Table 4 elastic": "studies/calibrate_elastic.py (C1 elastic eigenvalues at 1.15 deg towards Table 4)",
    "Table 5 #1 Hopf": "studies/calibrate_joint.py (the tail-effectiveness factor above 14 deg places the C2+SCAS-C0 "
                       "Hopf; docs/elastic_coupling.md Sec. 13)",
}


@dataclass
class Finding:
    """One sentence of the report's findings.

    Attributes
    ----------
    key : str
        Stable identifier (tests look findings up by it).
    sentence : str
        The text in the report.
    holds : bool or None
        Whether the claim the sentence makes holds on these results (None: a plain measurement).
    source : str
        Where the numbers come from (result field, table, column).
    values : dict
        The values the sentence was computed from.
    """

    key: str
    sentence: str
    holds: bool | None
    source: str
    values: dict = field(default_factory=dict)


def ratio_text(ratio):
    """A ratio to two significant digits (0.032, 3.2, 32, 320), as a whole number from 10 on.

    >>> ratio_text(0.4 / 12.4), ratio_text(3.21), ratio_text(123.4)
    ('0.032', '3.2', '123')
    """
    if not (np.isfinite(ratio) and ratio > 0):
        return fmt_number(ratio, 1)
    return f"{ratio:.0f}" if ratio >= 10 else f"{ratio:.2g}"


def criticality_word(l1):
    """``supercritical`` (l1 < 0), ``subcritical`` (l1 > 0) or ``criticality not computed`` (missing / NaN).

    Parameters
    ----------
    l1 : float or None
        First Lyapunov coefficient.

    Returns
    -------
    str
    """
    try:
        v = float(l1)
    except (TypeError, ValueError):
        return "criticality not computed"
    if not math.isfinite(v):
        return "criticality not computed"
    return "supercritical" if v < 0 else ("subcritical" if v > 0 else "degenerate (l1 = 0)")


def distinct_values(values, digits=2):
    """The values rounded to ``digits`` decimals, duplicates (after rounding) removed, ascending.

    Parameters
    ----------
    values : iterable of float
        Values (NaN dropped).
    digits : int
        Decimals kept; de-duplication happens after rounding, so the text never repeats a number.

    Returns
    -------
    list of float
    """
    out = sorted({round(float(v), digits) for v in values if v is not None and np.isfinite(v)})
    return out


def _list(values, digits=2):
    vals = distinct_values(values, digits)
    return ", ".join(fmt_number(v, digits) for v in vals) if vals else MISSING


def hopf_mode(study, hb_cp_deg):
    """The mode that crosses the imaginary axis at an equilibrium Hopf point and its participation.

    Parameters
    ----------
    study : BifurcationStudy
        The continuation containing the Hopf point.
    hb_cp_deg : float
        Its parameter value, deg.

    Returns
    -------
    dict or None
        ``name`` (from :func:`b1ctrl.linear.modes`), ``omega_radps``, ``participation`` (group -> share).
    """
    from b1ctrl.linear import modes

    sp = study.equilibrium.special
    hb = sp[sp["type"] == "HB"]
    if not len(hb):
        return None
    i = int(np.argmin(np.abs(np.degrees(hb["p"].to_numpy(dtype=float)) - hb_cp_deg)))
    row = hb.iloc[i]
    A = study.problem.jac(np.asarray(row["x"], dtype=float), float(row["p"]))
    mt = modes(np.asarray(A), list(study.problem.states))
    k = int(np.argmin(np.abs(mt["real"].to_numpy()) + 1e3 * (mt["imag"].to_numpy() <= 0)))
    m = mt.iloc[k]
    return {"name": str(m["name"]), "omega_radps": float(m["imag"]), "participation": dict(m["participation"])}


def _hopf_rows(t5, model):
    if t5 is None or not len(t5):
        return t5
    return t5[(t5["model"] == model) & (t5["type"] == "Hopf") & (t5["branch"] == "equilibrium")]


def findings(r):
    """The executive summary of the main job, each sentence computed from its source.

    Parameters
    ----------
    r : PaperResults
        Everything the main job computed.

    Returns
    -------
    list of Finding
    """
    out = []
    # --- Table 3 ------------------------------------------------------------------------
    if r.rigid is not None:
        f = r.rigid.folds.sort_values("alpha_deg")
        diff = (f["alpha_deg"] - f["paper_alpha_deg"]).abs()
        ok = len(f) == len(TABLE3) and bool((diff < 0.05).all())
        eq = r.rigid.study.equilibrium_points()
        eq = eq[eq["in_validity"]]
        above = eq[eq["alpha_deg"] > float(f["alpha_deg"].min())] if len(f) else eq.iloc[:0]
        frac = float((~above["stable"]).mean()) if len(above) else float("nan")
        out.append(Finding(
            "c0_folds",
            f"Unaugmented C0: {len(f)} folds at alpha = {_list(f['alpha_deg'])} deg "
            f"(Table 3: {', '.join(str(t[2]) for t in TABLE3)}; largest difference {fmt_number(diff.max(), 3)} deg, "
            "by calibration); " + (f"unstable on {fmt_number(100 * frac, 0)} % of the trim curve between the first "
                                   f"fold and {fmt_number(eq['alpha_deg'].max(), 0)} deg." if np.isfinite(frac) else
                                   "no trim above the first fold."),
            ok, "rigid.folds (alpha_deg vs paper_alpha_deg); rigid.study equilibrium points (stable)",
            {"alpha_deg": f["alpha_deg"].tolist(), "unstable_fraction_above_fold1": frac}))
    # --- open-loop onset ----------------------------------------------------------------
    if r.flex is not None:
        on = r.flex.onset
        sp = r.flex.special
        how = {}
        for c, v in on.items():
            m = sp[(sp["config"] == c) & ((sp["alpha_deg"] - v).abs() < 1e-6)] if len(sp) else sp
            how[c] = (m["type"].iloc[0] if len(m) else None)
        words = {"LP": "at a fold, a real root through zero", "HB": "at a Hopf point, a complex pair through the axis"}
        earlier = all(np.isfinite(on.get(c, np.nan)) and on[c] < on.get("C0", np.nan) for c in ("C1", "C2"))
        sent = ("Unaugmented flexible models lose stability " + ("earlier" if earlier else "NOT earlier in every case")
                + " than the rigid C0: first unstable trim at alpha = "
                + ", ".join(f"{c} {fmt_number(v, 2)} deg" + (f" ({words[how[c]]})" if how.get(c) in words else "")
                            for c, v in on.items()) + ".")
        out.append(Finding("open_loop_onset", sent, earlier, "flex.onset; flex.special (type at the onset alpha)",
                           {"onset": dict(on), "type": how}))
    # --- SCAS-C0 Hopf points and their cause --------------------------------------------
    if r.scas_c0 is not None:
        t5 = r.scas_c0.table5
        for mdl in ("C0+SCAS-C0", "C1+SCAS-C0", "C2+SCAS-C0"):
            hb = _hopf_rows(t5, mdl)
            cfg = mdl.split("+")[0]
            if hb is None or not len(hb):
                out.append(Finding(f"hopf_{cfg}", f"{mdl}: no Hopf point on the equilibrium branch in the alpha_com "
                                   "window (no loss of stability through a complex pair).", None,
                                   f"scas_c0.table5 rows model == {mdl}, type Hopf", {"alpha_com_deg": []}))
                continue
            hb = hb.sort_values("alpha_com_deg")
            parts = [f"{fmt_number(a, 2)} deg ({criticality_word(l1)}, l1 = {fmt_number(l1, 3)})"
                     for a, l1 in zip(hb["alpha_com_deg"], hb["l1"])]
            mode = hopf_mode(r.scas_c0.studies[cfg], float(hb["alpha_com_deg"].iloc[0]))
            cause = ""
            if mode is not None:
                share = sorted(mode["participation"].items(), key=lambda kv: -kv[1])
                elastic = sum(v for g, v in mode["participation"].items() if g.startswith("elastic"))
                cause = (f" The pair that crosses first (omega = {fmt_number(mode['omega_radps'], 2)} rad/s) is the "
                         f"{mode['name']} mode; participation " + ", ".join(f"{g} {fmt_number(100 * v, 0)} %"
                                                                            for g, v in share[:3])
                         + f"; elastic states together {fmt_number(100 * elastic, 0)} %.")
            out.append(Finding(
                f"hopf_{cfg}",
                f"{mdl}: the equilibrium loses stability through Hopf point(s) at alpha_com = " + "; ".join(parts)
                + "." + cause,
                bool(np.all(np.isfinite(hb["l1"].to_numpy(dtype=float)))),
                f"scas_c0.table5 rows model == {mdl}, type Hopf (alpha_com_deg, l1); modes of the Jacobian at the "
                "first Hopf point",
                {"alpha_com_deg": hb["alpha_com_deg"].tolist(), "l1": hb["l1"].tolist(),
                 "mode": None if mode is None else mode["name"],
                 "elastic_participation": None if mode is None else sum(
                     v for g, v in mode["participation"].items() if g.startswith("elastic")),
                 "omega_radps": None if mode is None else mode["omega_radps"]}))
        spt = r.scas_c0.sp_track
        for mdl, g in spt.groupby("model"):
            g = g[(g["alpha_com_deg"] >= -10) & (g["alpha_com_deg"] <= 20)]
            if not len(g):
                continue
            k = int(np.argmin(g["sp_zeta"].to_numpy()))
            out.append(Finding(
                f"sp_damping_{mdl.split('+')[0]}",
                f"{mdl}: short-period damping ratio {fmt_range(g['sp_zeta'].min(), g['sp_zeta'].max())} along "
                f"alpha_com (design 0.707), lowest at alpha_com = {fmt_number(g['alpha_com_deg'].iloc[k], 1)} deg.",
                None, f"scas_c0.sp_track rows model == {mdl} (sp_zeta; argmin)",
                {"min": float(g["sp_zeta"].min()), "max": float(g["sp_zeta"].max()),
                 "argmin_alpha_com_deg": float(g["alpha_com_deg"].iloc[k])}))
        st = r.scas_c0.studies.get("C2")
        if st is not None and st.periodic:
            df = st.periodic_points(st.periodic[0][1])
            amp = (df["alpha_deg"] - df["alpha_min_deg"])
            per = df["period_s"][np.isfinite(df["period_s"])]
            out.append(Finding(
                "c2_lco",
                f"C2+SCAS-C0 LCO branch: maximum alpha up to {fmt_number(df['alpha_deg'].max(), 2)} deg, amplitude "
                f"(max - min) up to {fmt_number(amp.max(), 2)} deg, period {fmt_range(per.min(), per.max())} s; "
                f"stable on {fmt_number(100 * df['stable'].mean(), 0)} % of its orbits.",
                None, "scas_c0.studies['C2'] first periodic branch (alpha_deg, alpha_min_deg, period_s, stable)",
                {"alpha_max_deg": float(df["alpha_deg"].max()), "amplitude_max_deg": float(amp.max()),
                 "stable_fraction": float(df["stable"].mean())}))
        if st is not None and st.periodic:
            out.append(_c2_structure(st))
    # --- flexibility margin and the GH points --------------------------------------------
    m = r.margin
    if m is not None and np.isfinite(m.margin_k):
        gh = m.gh if m.gh is not None else pd.DataFrame()
        c1_above = 1.0 > m.margin_k
        c2_below = C2_STIFFNESS < m.margin_k
        sent = (f"Flexibility margin of SCAS-C0: Hopf points inside alpha_com -10 to 20 deg exist only for stiffness "
                f"factors k <= {fmt_number(m.margin_k, 3)} on the C1 frequencies; C1 (k = 1) is "
                f"{fmt_number(abs(1.0 - m.margin_k), 3)} {'above' if c1_above else 'BELOW'} it and C2 "
                f"(k = {C2_STIFFNESS:g}) {fmt_number(abs(m.margin_k - C2_STIFFNESS), 3)} "
                f"{'below' if c2_below else 'ABOVE'} it.")
        ghv = {}
        if len(gh):
            g = gh.sort_values("stiffness")
            sent += (" Generalised-Hopf points (l1 = 0) on the curve at " + "; ".join(
                f"k = {fmt_number(k, 3)} (alpha_com {fmt_number(a, 2)} deg)"
                for k, a in zip(g["stiffness"], g["alpha_com_deg"])) + ".")
            ghv = {"stiffness": g["stiffness"].tolist(), "alpha_com_deg": g["alpha_com_deg"].tolist()}
        out.append(Finding("margin", sent, c1_above and c2_below,
                           "margin.margin_k (max stiffness of the Hopf curve inside the window); margin.gh",
                           {"margin_k": float(m.margin_k), **{f"gh_{k}": v for k, v in ghv.items()}}))
    # --- the Table 5 structure on the softer aircraft ------------------------------------
    so = r.softer
    if so is not None:
        t = so.table
        hb = t[(t["type"] == "Hopf") & (t["branch"] == "equilibrium")].sort_values("alpha_com_deg")
        lpc = t[t["type"] == "Periodic fold"]
        pdp = t[t["type"] == "Period doubling"]
        # the Hopf of the softer aircraft that continues C2's loss of stability (the one the GH point was
        # chosen for): nearest in alpha_com to C2's first Hopf above 10 deg, not merely the lowest one
        ref = None
        if r.scas_c0 is not None:
            c2h = _hopf_rows(r.scas_c0.table5, "C2+SCAS-C0")
            c2h = c2h[c2h["alpha_com_deg"] >= 10] if c2h is not None and len(c2h) else c2h
            ref = float(c2h["alpha_com_deg"].min()) if c2h is not None and len(c2h) else None
        cand = hb[hb["alpha_com_deg"] >= 10] if ref is None else hb
        if ref is not None and len(cand):
            first = cand.loc[(cand["alpha_com_deg"] - ref).abs().idxmin()]
        else:
            first = cand.iloc[0] if len(cand) else None
        sup = first is not None and criticality_word(first["l1"]) == "supercritical"
        back = first is not None and bool((lpc["alpha_com_deg"] < first["alpha_com_deg"] - 0.5).any())
        after = first is not None and bool(((lpc["alpha_com_deg"] - first["alpha_com_deg"]).abs() < 1.0).any())
        structure = bool(sup and back and after)
        pct = 100.0 * (1.0 - so.k / C2_STIFFNESS)
        sent = (f"At stiffness k = {fmt_number(so.k, 3)} (modal frequencies {fmt_number(abs(pct), 0)} % "
                f"{'below' if pct >= 0 else 'above'} C2's; the generalised-Hopf point used is k = "
                f"{fmt_number(so.k_gh, 3)}) SCAS-C0 has a Hopf point at "
                + (f"{fmt_number(first['alpha_com_deg'], 2)} deg ({criticality_word(first['l1'])})" if first is not None
                   else "no alpha_com") + f", periodic folds at {_list(lpc['alpha_com_deg'])} deg and "
                + (f"period doublings at {_list(pdp['alpha_com_deg'])} deg" if len(pdp) else "no period doubling")
                + ": " + ("the paper's Table 5 structure (supercritical Hopf, a periodic fold right after it, the LCO "
                          "folding back below the Hopf: bistability)" if structure else
                          "NOT the paper's Table 5 structure (" + ", ".join(
                              w for w, ok in (("Hopf not supercritical", sup), ("no periodic fold next to the Hopf", after),
                                              ("no fold back below the Hopf", back)) if not ok) + ")") + ".")
        out.append(Finding("softer_structure", sent, structure,
                           "softer.table (Hopf l1, Periodic fold alpha_com_deg); softer.k, softer.k_gh",
                           {"k": so.k, "k_gh": so.k_gh, "hopf_deg": None if first is None else float(first["alpha_com_deg"]),
                            "periodic_folds_deg": distinct_values(lpc["alpha_com_deg"])}))
        if so.history is not None:
            from b1ctrl.analysis.efficiency import envelope_trend

            h = so.history
            tr = envelope_trend(h["t"].to_numpy(), h["alpha_deg"].to_numpy(), t_min=0.5 * float(h["t"].iloc[-1]))
            settled = tr["verdict"] == "steady"
            word = {"steady": "a sustained oscillation (an attractor: its envelope is constant to "
                              f"{fmt_number(100 * abs(tr['rel_change']), 1)} % over the last half)",
                    "decaying": f"a slowly decaying oscillation (envelope falls {fmt_number(100 * abs(tr['rel_change']), 0)} "
                                f"% over the last half, damping ratio about {fmt_number(tr['zeta'], 3)}): a transient, "
                                "not an attractor",
                    "growing": "a growing oscillation (envelope rising): no attractor reached",
                    "none": "no oscillation"}[tr["verdict"]]
            out.append(Finding("fig20_experiment", f"Fig. 20 experiment on k = {fmt_number(so.k, 3)}: {so.note.split(':')[0]}; "
                               f"the response is {word}.", settled, "softer.history (envelope of alpha over the last half)",
                               dict(tr)))
    # --- SCAS-C1 ------------------------------------------------------------------------
    if r.scas_c1 is not None:
        hq = r.scas_c1.hq
        for cfg, g in hq.groupby("config"):
            stable = bool(r.scas_c1.stable_everywhere.get(cfg))
            sent = (f"{cfg}+SCAS-C1: {'stable' if stable else 'NOT stable'} over the whole alpha_com range; "
                    f"short-period damping ratio {fmt_range(g['sp_zeta'].min(), g['sp_zeta'].max())}")
            vals = {"stable": stable, "zeta_min": float(g["sp_zeta"].min())}
            if "level" in g:
                worst = int(g["level"].max())
                at = g.loc[g["level"] == worst, "alpha_com_deg"]
                sent += (f"; MIL-F-8785C level {int(g['level'].min())}" + (f" to {worst}" if worst != g["level"].min() else "")
                         + (f", level {worst} at alpha_com = {_list(at, 1)} deg" if worst != g["level"].min() else ""))
                vals.update({"worst_level": worst, "worst_at_deg": at.tolist()})
            out.append(Finding(f"scas_c1_{cfg}", sent + ".", stable, "scas_c1.hq rows config == " + cfg +
                               " (sp_zeta; level, its argmax); scas_c1.stable_everywhere", vals))
    # --- LCO at point B and efficiency ----------------------------------------------------
    th = r.th
    if th is not None and th.ramp is not None and len(th.ramp) > 10:
        rdf = th.ramp
        dev = (rdf["alpha_deg"] - rdf["alpha_com_deg"]).to_numpy()
        acom = rdf["alpha_com_deg"].to_numpy()
        # the largest alpha over windows of 1/20 of the ramp: its rise is the jump of Fig. 19
        nb = 20
        edges = np.linspace(acom.min(), acom.max(), nb + 1)
        peak = [float(np.max(rdf["alpha_deg"].to_numpy()[(acom >= lo) & (acom <= hi)]))
                for lo, hi in zip(edges[:-1], edges[1:]) if np.any((acom >= lo) & (acom <= hi))]
        rise = peak[-1] - peak[0] if peak else float("nan")
        jumps = np.diff(peak) if len(peak) > 1 else np.array([0.0])
        k = int(np.argmax(jumps))
        at = 0.5 * (edges[k + 1] + edges[k + 2]) if len(peak) > 1 else float("nan")
        out.append(Finding(
            "ramp_jump",
            f"Fig. 19 ramp (alpha_com {fmt_number(th.ramp_spec.start_deg, 2)} -> {fmt_number(th.ramp_spec.end_deg, 2)} deg "
            f"at {th.ramp_spec.rate_degps:g} deg/s): the largest alpha rises from {fmt_number(peak[0], 2)} to "
            f"{fmt_number(max(peak), 2)} deg; the largest step between neighbouring 1/{nb} windows of the ramp is "
            f"{fmt_number(float(jumps[k]), 2)} deg near alpha_com {fmt_number(at, 2)} deg"
            + (" (a jump to a large-amplitude LCO, as in the paper)." if jumps[k] > 3.0 else " (no jump to a large LCO)."),
            (bool(max(peak) - peak[0] > 3.0) if abs(th.ramp_spec.end_deg - th.ramp_spec.start_deg) >= 0.1 else None),
            "th.ramp (alpha_deg per 1/20 of the alpha_com range)",
            {"peak_first_deg": peak[0], "peak_max_deg": max(peak), "rise_deg": rise, "largest_step_deg": float(jumps[k]),
             "step_at_deg": at, "deviation_max_deg": float(dev.max())}))
    f20 = getattr(th, "fig20", None) if th is not None else None
    if f20 is not None and len(f20):
        ends = dict(zip(f20["start"], f20["ends_on"]))
        ok = ends.get("inside") == "trim" and ends.get("outside") == "LCO"
        out.append(Finding(
            "fig20_starts",
            f"Fig. 20 experiment at alpha_com = {fmt_number(float(f20['alpha_com_deg'].iloc[0]), 2)} deg: a start 5 % "
            f"inside the unstable LCO ends on {ends.get('inside', 'not run')}, one 5 % outside on "
            f"{ends.get('outside', 'not run')}" + (" (the paper's bistability)." if ok else "."),
            bool(ok), "th.fig20 (ends_on)", {"ends": ends}))
    if th is not None and th.lco_compare is not None:
        c = th.lco_compare.set_index("quantity")
        ra = float(c.loc["amplitude (max-min), deg", "relative difference"])
        rp = float(c.loc["period, s", "relative difference"])
        out.append(Finding(
            "lco_point_B",
            f"Simulated LCO at point B (alpha_com = {fmt_number(th.point_B_deg, 2)} deg) against the periodic branch: "
            f"amplitude {fmt_number(c.loc['amplitude (max-min), deg', 'simulation'], 3)} vs "
            f"{fmt_number(c.loc['amplitude (max-min), deg', 'periodic branch'], 3)} deg ({fmt_number(100 * ra, 2)} %), "
            f"period {fmt_number(c.loc['period, s', 'simulation'], 3)} vs {fmt_number(c.loc['period, s', 'periodic branch'], 3)} s "
            f"({fmt_number(100 * rp, 2)} %).",
            bool(abs(ra) < 0.02 and abs(rp) < 0.01), "th.lco_compare (relative difference)",
            {"amplitude_rel": ra, "period_rel": rp}))
    if getattr(r, "efficiency", None) is not None and r.scas_c0 is not None:
        _tab, f = efficiency_comparison(r)
        out.append(f)
    # --- the uncertainty sweep (b1ctrl.sweep.study) --------------------------------------
    u = getattr(r, "uncertainty", None)
    if u is not None and u.summary["hopf_fraction"] is not None and u.summary["hopf_onset_deg"]["n"]:
        s, on = u.summary, u.summary["hopf_onset_deg"]
        out.append(Finding(
            "uncertainty",
            f"Under model uncertainty ({s['tasks']} Monte Carlo samples of the flown C2, gains designed on the nominal "
            f"C0) C2+SCAS-C0 has a Hopf point in the envelope in {fmt_number(100 * s['hopf_fraction'], 0)} % of the "
            f"samples; onset median {fmt_number(on['median'], 2)} deg, 5-95 % range "
            f"{fmt_range(on['p05'], on['p95'], 2, 'deg')}.",
            None, "uncertainty.summary (hopf_fraction, hopf_onset_deg)", {"hopf_fraction": s["hopf_fraction"], **on}))
    return out


def efficiency_comparison(r):
    """Both procedures of the efficiency benchmark side by side, and the finding on their cost.

    Parameters
    ----------
    r : PaperResults
        Needs ``r.efficiency`` (:class:`~b1ctrl.analysis.efficiency.SimulationOnsetResult`) and the
        C2 + SCAS-C0 continuation in ``r.scas_c0``, both measured in the same run.

    Returns
    -------
    (DataFrame, Finding)
        Rows ``fact`` with what ``continuation`` and ``simulation`` found; then the wall-clock times.
    """
    sim = r.efficiency
    st = r.scas_c0.studies["C2"]
    t_cont = float(sum(st.seconds.values()))
    sp = [s for s in st.special_points() if s["branch"] == "equilibrium" and s["type"] == "HB"]
    sp.sort(key=lambda s: s["cp"])
    hb = sp[0] if sp else None
    lpc = [s for s in st.special_points() if s["type"] == "LPC"]
    bist_cont = any(hb is not None and s["cp"] < hb["cp"] for s in lpc)
    n_sim = len(sim.runs)
    rows = [
        {"fact": "Hopf onset, alpha_com deg",
         "continuation": f"{fmt_number(hb['cp'], 4)} (Newton-refined test function)" if hb else "none",
         "simulation": f"{fmt_number(sim.onset_deg, 3)} (bracket {fmt_range(*sim.bracket_deg, digits=3)}, "
                       f"width {fmt_number(sim.tol_deg, 3)} requested)"},
        {"fact": "criticality",
         "continuation": f"{criticality_word(hb['l1'])} (l1 = {fmt_number(hb['l1'], 3)})" if hb else MISSING,
         "simulation": f"{sim.criticality}: {sim.criticality_evidence}"},
        {"fact": "bistable window (a large cycle coexisting with a stable trim below the onset)",
         "continuation": "yes (periodic fold below the Hopf)" if bist_cont else
                         "none (no periodic fold below the Hopf on the LCO branch)",
         "simulation": ("yes" if sim.bistable else "none") + " (cycle started at alpha_com "
                       + _list(sim.bistable_tested_deg, 2) + " deg)"},
        {"fact": "unstable trims and unstable cycles", "continuation": "computed along the branches",
         "simulation": "invisible (only attractors are reached)"},
        {"fact": "wall-clock time in this run, s", "continuation": fmt_number(t_cont, 1),
         "simulation": f"{fmt_number(sim.seconds, 1)} ({n_sim} simulations, rtol {sim.rtol:.0e} chosen by the "
                       f"convergence check; bracket verdicts {'held' if sim.converged else 'did NOT hold'} at twice "
                       "the horizon and ten times tighter rtol)"},
    ]
    ratio = sim.seconds / t_cont if t_cont > 0 else float("nan")
    agree = (hb is not None and np.isfinite(sim.onset_deg) and abs(sim.onset_deg - hb["cp"]) <= sim.tol_deg
             and sim.criticality == criticality_word(hb["l1"]) and bool(sim.bistable) == bist_cont)
    # why the criticality verdicts differ, measured: a supercritical Hopf whose stable small cycle ends
    # (periodic fold, PD) closer to the Hopf than the simulation's nearest distance looks hard to it
    why = ""
    first, loss = _small_cycle(st)
    d_sim = float(getattr(sim, "criticality_distance_deg", float("nan")))
    if (hb is not None and sim.criticality != criticality_word(hb["l1"]) and hb["l1"] < 0 and loss is not None
            and first is not None):
        span = float(loss["cp"] - first["cp"])
        why = (f" The criticality differs because the continuation's stable small cycle exists only over "
               f"{fmt_number(span, 3)} deg (Hopf {fmt_number(first['cp'], 3)} to the {TYPE_NAMES.get(loss['type'], loss['type']).lower()} "
               f"at {fmt_number(loss['cp'], 3)} deg)"
               + (f", less than the simulation procedure's nearest distance past the onset, {fmt_number(d_sim, 3)} deg: "
                  "every settled cycle it sees is the large one, so the soft onset looks hard"
                  if np.isfinite(d_sim) and span < d_sim else
                  f"; the simulation procedure measured its nearest cycle {fmt_number(d_sim, 3)} deg past the onset")
               + ".")
    sent = (f"Efficiency (C2+SCAS-C0, wall clock measured in this run): the simulation procedure took "
            f"{fmt_number(sim.seconds, 1)} s ({n_sim} runs) to locate the Hopf onset to {fmt_number(sim.tol_deg, 3)} deg, "
            f"decide its criticality and test for bistability; the continuation took {fmt_number(t_cont, 1)} s, "
            f"a ratio of {ratio_text(ratio)}: the paper's claim that continuation is the cheaper way "
            + ("holds" if ratio > 1.0 else "does NOT hold") + " in this run. The two procedures "
            + ("agree on all three facts" if agree else "do NOT agree on every fact (see the efficiency table)")
            + "; only the continuation also gives the unstable solutions." + why)
    f = Finding("efficiency", sent, bool(agree and ratio > 1.0),
                "efficiency.runs (wall_s), scas_c0.studies['C2'].seconds, efficiency vs continuation facts",
                {"ratio": ratio, "t_simulation_s": sim.seconds, "t_continuation_s": t_cont, "agree": agree,
                 "criticality_explained": bool(why) and "less than" in why})
    return pd.DataFrame(rows), f


def _small_cycle(st):
    """``(first Hopf point, the point where its own LCO loses stability)`` of a study (special-point
    dicts; None where absent): the first LPC, PD or NS on 'LCO from HB1' nearest the Hopf."""
    sp = st.special_points()
    hb = sorted((s for s in sp if s["type"] == "HB" and s["branch"] == "equilibrium"), key=lambda s: s["cp"])
    first = hb[0] if hb else None
    loss = next((s for s in sorted((s for s in sp if s["branch"] == "LCO from HB1" and s["type"] in ("LPC", "PD", "NS")),
                                   key=lambda s: abs(s["cp"] - first["cp"]) if first else 0)), None)
    return first, loss


def _c2_structure(st, large_deg=3.0):
    """The Table 5 structure of the shipped C2 + SCAS-C0, measured on its periodic branches (one Finding).

    Hopf point and criticality; how the Hopf's own LCO loses stability; the large-LCO family (orbits of
    amplitude >= ``large_deg``): its periodic folds and period doublings, and whether it is an isola; the
    bistable window (stable large LCO and stable trim at the same alpha_com, below the first Hopf point).
    """
    sp = st.special_points()
    first, loss = _small_cycle(st)
    fams, stable_big = [], []
    for lab, po, parent in st.periodic:
        if "/ PD" in lab:
            continue
        df = st.periodic_points(po)
        amp = (df["alpha_deg"] - df["alpha_min_deg"]).to_numpy()
        stab = df["stable"].to_numpy(bool)
        if not (stab & (amp >= large_deg)).any():
            continue
        stable_big.extend(df["cp"].to_numpy()[stab & (amp >= large_deg)].tolist())
        lpc = sorted(s["cp"] for s in sp if s["branch"] == lab and s["type"] == "LPC")
        pdp = sorted(s["cp"] for s in sp if s["branch"] == lab and s["type"] == "PD")
        pd2 = distinct_values([s["cp"] for s in sp if s["branch"].startswith(lab + " / PD") and s["type"] == "PD"], 3)
        fams.append((lab, parent, lpc, pdp, str(po.status), pd2))
    # the bistable window: the widest cluster of alpha_com where some stable large orbit exists (orbits at
    # most 0.5 deg apart; the branch tables are not ordered in alpha_com), clipped at the first Hopf point
    window = None
    cps = np.sort(np.asarray(stable_big, dtype=float))
    if cps.size:
        for grp in np.split(cps, np.flatnonzero(np.diff(cps) > 0.5) + 1):
            lo = float(grp.min())
            hi = float(grp.max()) if first is None else min(float(grp.max()), first["cp"])
            if hi > lo and (window is None or hi - lo > window[1] - window[0]):
                window = (lo, hi)
    parts = []
    if first is not None:
        parts.append(f"supercritical Hopf at {fmt_number(first['cp'], 3)} deg (l1 = {fmt_number(first['l1'], 3)})"
                     if first["l1"] < 0 else f"subcritical Hopf at {fmt_number(first['cp'], 3)} deg")
    if loss is not None:
        parts.append(f"its LCO loses stability at a {TYPE_NAMES.get(loss['type'], loss['type']).lower()} at "
                     f"{fmt_number(loss['cp'], 3)} deg ({loss['cp'] - first['cp']:+.3f} deg)")
    for lab, parent, lpc, pdp, status, pd2 in fams:
        kind = "an isola (closed branch, not connected to a Hopf point)" if (parent == "orbit" and "closed" in status) \
            else f"'{lab}'"
        parts.append(f"a stable large LCO (amplitude >= {large_deg:g} deg) on {kind}, periodic folds at "
                     + (", ".join(fmt_number(v, 3) for v in lpc) or "none") + " deg and period doublings at "
                     + (", ".join(fmt_number(v, 3) for v in pdp) or "none") + " deg"
                     + (" (on its period-2 branches: " + ", ".join(fmt_number(v, 3) for v in pd2) + " deg)" if pd2 else ""))
    if window is not None:
        parts.append(f"stable trims and the stable large LCO coexist for alpha_com {fmt_number(window[0], 2)}-"
                     f"{fmt_number(window[1], 2)} deg ({fmt_number(window[1] - window[0], 2)} deg wide, the widest "
                     "stretch of stable large orbits; paper 11.71-15.05)")
    n_pd = len(distinct_values([v for f in fams for v in list(f[3]) + list(f[5])], 2))
    holds = bool(first is not None and first["l1"] < 0 and window is not None and window[1] - window[0] >= 2.0
                 and n_pd >= 2)
    return Finding("c2_structure", "C2+SCAS-C0 (Table 5 structure): " + "; ".join(parts) + ".", holds,
                   "scas_c0.studies['C2'] special points and period-1 branches (stable, amplitude)",
                   {"hopf_deg": None if first is None else first["cp"], "loss": None if loss is None else
                    (loss["type"], loss["cp"]), "bistable_window_deg": window,
                    "families": [{"label": f[0], "LPC": f[2], "PD": f[3], "PD_period2": f[5]} for f in fams],
                    "n_period_doublings": n_pd})


def _close(a, b, tol):
    return a is not None and b is not None and np.isfinite(a) and np.isfinite(b) and abs(a - b) <= tol


def paper_vs_workbench(r):
    """Every compared number of the paper beside the workbench's, a reason for every difference.

    Parameters
    ----------
    r : PaperResults
        Everything the main job computed.

    Returns
    -------
    DataFrame
        Columns ``item``, ``paper``, ``workbench``, ``calibration target`` (yes / no: the shipped data
        were fitted to the paper value), ``agrees`` (yes / no, to the paper's printed digits) and
        ``reason`` (never empty).
    """
    rows = []

    def add(item, paper, work, target, agrees, reason_same, reason_diff):
        rows.append({"item": item, "paper": paper, "workbench": work,
                     "calibration target": "yes" if target else "no", "agrees": "yes" if agrees else "no",
                     "reason": reason_same if agrees else reason_diff})

    if r.rigid is not None:
        for _, f in r.rigid.folds.sort_values("alpha_deg").iterrows():
            ok = (_close(f["alpha_deg"], f["paper_alpha_deg"], 0.05) and _close(f["delta_sht_deg"], f["paper_delta_sht_deg"], 0.005)
                  and _close(f["q_degps"], f["paper_q_degps"], 0.005))
            add(f"Table 3 fold {f['label']}: delta_sht / alpha / q (deg, deg, deg/s)",
                f"{f['paper_delta_sht_deg']} / {f['paper_alpha_deg']} / {f['paper_q_degps']}",
                f"{fmt_number(f['delta_sht_deg'], 3)} / {fmt_number(f['alpha_deg'], 3)} / {fmt_number(f['q_degps'], 3)}",
                True, ok, "agrees to the paper's digits because the rigid tables were fitted to Table 3 ("
                + CALIBRATION_TARGETS["Table 3 folds"] + ")",
                "differs although the rigid tables were fitted to it: the fit did not reach the paper's digits")
    if r.flex is not None:
        v = r.flex.onset.get("C2", np.nan)
        add("C2 unstable above alpha (Sec. IV.B)", "4.5 deg", fmt_number(v, 2, "deg"), True, _close(v, 4.5, 0.05),
            "calibration target met", "calibration target (" + CALIBRATION_TARGETS["C2 unstable above alpha"] + ") not "
            "met to the paper's digits (docs/elastic_coupling.md Sec. 9)")
        to = getattr(r.flex, "trim_order", None)
        if to is not None and len(to):
            work = "; ".join(f"{row['side']}, delta_sht {fmt_number(row['delta_sht_deg'], 2)} deg: alpha C0 / C1 / C2 = "
                             f"{fmt_number(row['alpha_C0_deg'], 3)} / {fmt_number(row['alpha_C1_deg'], 3)} / "
                             f"{fmt_number(row['alpha_C2_deg'], 3)} deg" for _, row in to.iterrows())
            holds = to["flexible_higher"].to_numpy(dtype=bool)
            add("Sec. IV.B: the flexible models trim at relatively higher alpha (equal delta_sht)", "C0 < C1 < C2",
                work, False, bool(holds.any()),
                "holds on the " + " and ".join(to["side"][holds]) + (" (the branches cross at A, so it can hold on one "
                                                                      "side only)" if not holds.all() else ""),
                "does not hold on either side of A: the C2-fold calibration steepened the rigid slope below fold 1 "
                "(docs/elastic_coupling.md Sec. 9, trade-off 6)")
        m = r.flex.modes.get("C1")
        for lam_p, name in zip([complex(-0.52, 12.4), complex(-2.67, 17.8), complex(-0.44, 21.2), complex(-0.30, 22.0)],
                               ["elastic 1", "elastic 2", "elastic 3", "elastic 4"]):
            mm = m[m["name"] == name] if m is not None else None
            if mm is not None and len(mm):
                got = complex(mm["real"].iloc[0], mm["imag"].iloc[0])
                ok = abs(got.real - lam_p.real) <= 0.005 and abs(got.imag - lam_p.imag) <= 0.05
                work = f"{fmt_number(got.real, 2)} + {fmt_number(got.imag, 2)}i"
            else:
                ok, work = False, "mode not identified"
            add(f"Table 4 {name}, C1 open loop at alpha 1.15 deg (1/s)", f"{fmt_number(lam_p.real, 2)} + "
                f"{fmt_number(lam_p.imag, 1)}i", work, True, ok, "calibration target met",
                "calibration target (" + CALIBRATION_TARGETS["Table 4 elastic"] + ") approached, not met: the mode "
                "shapes are representative (strip theory on an assumed description); SCAS-C1 places the Table 4 "
                "values in closed loop")
    if r.scas_c1 is not None and len(r.scas_c1.hq) and {"sp_real", "sp_imag"} <= set(r.scas_c1.hq.columns):
        hq = r.scas_c1.hq
        hc1 = hq[hq["config"] == "C1"]
        err = (np.abs((hc1["sp_real"] + 1j * hc1["sp_imag"]) - complex(-1.5, 1.5)) / abs(complex(-1.5, 1.5))).to_numpy()
        bp = np.asarray(r.scas_c1.schedule.alpha_com_deg, dtype=float)
        at_bp = np.array([np.min(np.abs(bp - a)) < 1e-9 for a in hc1["alpha_com_deg"]], dtype=bool)
        e_bp = float(err[at_bp].max()) if at_bp.any() else float("nan")
        e_off = float(err[~at_bp].max()) if (~at_bp).any() else float("nan")
        work = (f"relative error at most {e_bp:.1e} at the {int(at_bp.sum())} breakpoints among the handling-qualities "
                "points" if at_bp.any() else "no handling-qualities point is a breakpoint")
        if (~at_bp).any():
            work += f"; up to {e_off:.1e} at the {int((~at_bp).sum())} points between breakpoints (interpolated gains)"
        add("Table 4 short period (SCAS-C1 on C1), 1/s", f"{fmt_number(-1.5, 2)} + 1.50i (zeta 0.71)", work, False,
            bool(np.isfinite(e_bp) and e_bp < 1e-6),
            "assigned by the eigenstructure-assignment design at each breakpoint, not fitted",
            "the placed eigenvalue is not met at the breakpoints on these data")
    if r.scas_c0 is not None:
        t5 = r.scas_c0.table5
        c2 = t5[t5["model"] == "C2+SCAS-C0"]
        hb = c2[(c2["type"] == "Hopf") & (c2["branch"] == "equilibrium")].sort_values("alpha_com_deg")
        for lab, acom, a, typ in TABLE5:
            match = c2[c2["type"] == typ]
            vals = distinct_values(match["alpha_com_deg"], 2)
            got = "; ".join(fmt_number(v, 2) for v in vals) if vals else "not found"
            ok = any(abs(v - acom) <= 0.005 for v in vals)
            target = lab == 1
            h0 = float(hb["alpha_com_deg"].iloc[0]) if typ == "Hopf" and len(hb) else float("nan")
            if vals and typ == "Hopf" and abs(h0 - acom) <= 0.2:
                why = (f"calibration target ({CALIBRATION_TARGETS['Table 5 #1 Hopf']}): the Hopf is at "
                       f"{fmt_number(h0, 3)} deg ({h0 - acom:+.3f} deg), inside the 0.2-deg window the data "
                       "were fitted to but not to the paper's printed digits (the factor moves it 0.18 deg per 1 %)")
            elif vals and typ == "Hopf":
                why = (f"calibration target not met: the joint calibration ({CALIBRATION_TARGETS['Table 5 #1 Hopf']}) "
                       f"leaves the Hopf at {fmt_number(vals[0], 2)} deg ({vals[0] - acom:+.2f} deg), outside the "
                       "0.2-deg window it was fitted to (docs/elastic_coupling.md Secs. 10-13: the trade-offs)")
            if vals and typ == "Hopf":
                if len(vals) > 1:
                    why += ("; the further Hopf point(s) at " + ", ".join(fmt_number(v, 2) for v in vals[1:])
                            + " deg have no counterpart in the paper")
            elif vals:
                near = match.iloc[int(np.argmin(np.abs(match["alpha_com_deg"].to_numpy(dtype=float) - acom)))]
                why = (f"found at a different alpha_com: nearest {fmt_number(near['alpha_com_deg'], 2)} deg "
                       f"({near['alpha_com_deg'] - acom:+.2f} deg, alpha {fmt_number(near['alpha_deg'], 2)} deg) on "
                       f"'{near['branch']}'; the representative tables place the structure elsewhere")
            else:
                why = (f"not found: the C2+SCAS-C0 diagram computed here has no {typ.lower()} "
                       + ("(no periodic branch was computed)" if not (c2["branch"] != "equilibrium").any() else
                          "on any of its periodic branches"))
            add(f"Table 5 #{lab} {typ} (alpha_com deg)", f"alpha_com {acom} / alpha {a}", got, target, ok,
                "agrees", why)
        if len(hb):
            words = [criticality_word(v) for v in hb["l1"]]
            add("C2+SCAS-C0 Hopf criticality", "supercritical", ", ".join(words), False,
                words[0] == "supercritical", "the first Lyapunov coefficient of the first Hopf point is negative",
                "the first Hopf point is not supercritical on these data")
    so = r.softer
    if so is not None:
        t = so.table
        hbs = distinct_values(t[(t["type"] == "Hopf") & (t["branch"] == "equilibrium")]["alpha_com_deg"])
        lpc = distinct_values(t[t["type"] == "Periodic fold"]["alpha_com_deg"])
        pct = 100.0 * (1.0 - so.k / C2_STIFFNESS)
        add(f"Table 5 #1-#3 on C1x{fmt_number(so.k, 3)}+SCAS-C0 (near the GH point)",
            "Hopf 15.05; periodic folds 15.08, 11.71",
            "Hopf " + (", ".join(fmt_number(v, 2) for v in hbs) or MISSING) + "; periodic folds "
            + (", ".join(fmt_number(v, 2) for v in lpc) or MISSING), False, False, "",
            f"a different aircraft: modal frequencies {fmt_number(abs(pct), 0)} % {'below' if pct >= 0 else 'above'} "
            f"C2's (k = {fmt_number(so.k, 3)} against C2's {C2_STIFFNESS:g}), chosen just on the supercritical side of "
            f"the generalised-Hopf point k = {fmt_number(so.k_gh, 3)}, where the paper's fold-back structure exists")
    return pd.DataFrame(rows, columns=["item", "paper", "workbench", "calibration target", "agrees", "reason"])
