"""The headline figures of the report, pinned with tolerances derived from their numerical accuracy.

EXPECTED is the one place to update when the shipped data change (studies/calibrate_*.py): the values
are those of the quick main job (SCAS-C0 schedule on a 0.5-deg alpha_com grid) on the shipped data.
Each test states where its tolerance comes from; several also verify that accuracy independently.
"""
import math

import numpy as np
import pytest

import b1ctrl
from b1ctrl.analysis.simulation import lco_from_history

# ---------------------------------------------------------------------------------------------------------
#: Headline values on the shipped data (update here after a recalibration, nowhere else).
EXPECTED = {
    "table3_fold_alpha_deg": [5.192412, 12.300172, 15.095809],       # C0 folds, ascending alpha
    "table3_fold_delta_sht_deg": [-8.750381, -6.131562, -6.748583],
    "c2_scas_c0_hopf_alpha_com_deg": [15.057170],                    # the one equilibrium Hopf point
    "c2_scas_c0_hopf_l1": [-0.031275],
    "flexibility_margin_k": 0.890992,                                 # max stiffness of the Hopf curve in -10..20
    "gh_k_used": 0.429140,                                            # GH point next to C2's Hopf (softer study)
    "lco_point_B_amplitude_deg": 13.772487,                           # large-LCO orbit nearest 16.5 deg (Hopf branch)
}
# ---------------------------------------------------------------------------------------------------------


def test_table3_folds(paper):
    """Folds are Newton-refined to a residual of 1e-15 on an analytic Jacobian; the direct trim-curve
    solver (Brent, xtol 1e-10 deg) must agree: 1e-6 deg covers both."""
    from b1ctrl.aircraft.trim import trim_folds

    _, r = paper
    f = r.rigid.folds.sort_values("alpha_deg")
    assert f["residual"].max() < 1e-12
    np.testing.assert_allclose(f["alpha_deg"], EXPECTED["table3_fold_alpha_deg"], atol=1e-6)
    np.testing.assert_allclose(f["delta_sht_deg"], EXPECTED["table3_fold_delta_sht_deg"], atol=1e-6)
    direct = sorted(trim_folds(b1ctrl.aircraft("C0")), key=lambda t: t.alpha_deg)
    np.testing.assert_allclose([t.alpha_deg for t in direct], f["alpha_deg"], atol=1e-6)


def _hopf_rows(r):
    t5 = r.scas_c0.table5
    return t5[(t5["model"] == "C2+SCAS-C0") & (t5["type"] == "Hopf") & (t5["branch"] == "equilibrium")] \
        .sort_values("alpha_com_deg")


def test_c2_scas_c0_hopf_location(paper):
    """Tolerance 1e-4 deg, verified here: 1e-4 deg either side of each pinned Hopf point the leading
    complex pair of the closed-loop trim has real parts of opposite sign."""
    _, r = paper
    hb = _hopf_rows(r)
    np.testing.assert_allclose(hb["alpha_com_deg"], EXPECTED["c2_scas_c0_hopf_alpha_com_deg"], atol=1e-4)
    prob = r.scas_c0.studies["C2"].problem
    eq = r.scas_c0.studies["C2"].equilibrium
    sp = eq.special[eq.special["type"] == "HB"]
    for _, row in sp.iterrows():
        x = np.asarray(row["x"], dtype=float)
        re = []
        for d in (-1e-4, 1e-4):
            p = float(row["p"]) + math.radians(d)
            for _ in range(8):  # Newton from the Hopf state: the trim at p (integral action: unique)
                x = x - np.linalg.solve(prob.jac(x, p), prob.f(x, p))
            lam = np.linalg.eigvals(prob.jac(x, p))
            cplx = lam[np.abs(lam.imag) > 1e-6]
            re.append(cplx.real[np.argmin(np.abs(cplx.real))])
        assert re[0] * re[1] < 0, (math.degrees(row["p"]), re)


def test_c2_scas_c0_hopf_criticality(paper):
    """l1 from the normal form at a refined point; its finite-difference derivatives are good to ~1e-5
    relative, so 1e-3 relative leaves room for a different refinement, not for a different sign."""
    _, r = paper
    hb = _hopf_rows(r)
    np.testing.assert_allclose(hb["l1"], EXPECTED["c2_scas_c0_hopf_l1"], rtol=1e-3)


def test_flexibility_margin(paper):
    """margin_k is the largest stiffness among the curve's points inside the window: it is as accurate as
    the curve's discretisation there, so the tolerance is the stiffness step between the arg-max point and
    its neighbours."""
    _, r = paper
    pts = r.margin.curve.reset_index(drop=True)
    inside = pts[(pts["alpha_com_deg"] >= -10) & (pts["alpha_com_deg"] <= 20)]
    i = int(inside["stiffness"].idxmax())
    nb = pts["stiffness"].iloc[max(i - 1, 0):i + 2].to_numpy()
    tol = float(np.max(np.abs(np.diff(nb)))) + 1e-9
    assert tol < 0.05
    assert r.margin.margin_k == pytest.approx(EXPECTED["flexibility_margin_k"], abs=tol)
    assert 0.5 < r.margin.margin_k < 1.0  # C2 below the margin, C1 above it


def test_gh_point(paper):
    """GH points are refined on the curve: |f| and |A q - i omega q| / |q| below 1e-8 at every one (the
    residual without the eigenvector's normalisation rows, a gauge: with the point's own normalising
    vector in them it read 2e-6 to 6e-6); the stiffness is good to better than 1e-4."""
    _, r = paper
    gh = r.margin.gh
    assert len(gh) and (gh["residual"] < 1e-8).all(), gh["residual"].tolist()
    assert r.softer.k_gh == pytest.approx(EXPECTED["gh_k_used"], abs=1e-4)
    assert r.softer.k_gh in set(gh["stiffness"])  # one k value for the GH point everywhere


def test_lco_amplitude_at_point_B(paper):
    """Point B is a computed orbit of the diagram (the stable large LCO nearest the paper's 16.5 deg), so its
    amplitude is the collocation's: 1e-5 deg. The simulated amplitude agrees within the sampling error of its
    extrema (A (omega dt)^2 / 4 at dt = 0.02 s) plus the drift still present in the record (last 20 % vs the
    20 % before)."""
    _, r = paper
    th = r.th
    st = r.scas_c0.studies["C2"]
    po = next(po for lab, po, _ in st.periodic if lab == th.point_B_branch)
    df = st.periodic_points(po)
    row = df.iloc[int(np.argmin(np.abs(df["cp"].to_numpy() - th.point_B_deg)))]
    assert abs(row["cp"] - th.point_B_deg) < 1e-9 and bool(row["stable"])
    lin = float(row["alpha_deg"] - row["alpha_min_deg"])
    tol_branch = 1e-5
    assert lin == pytest.approx(EXPECTED["lco_point_B_amplitude_deg"], abs=1e-4)
    hist = next(v for key, v in th.runs.items() if key.startswith("B"))
    t_end = float(hist["t"].iloc[-1])
    last = lco_from_history(hist["t"], hist["alpha_deg"], t_min=0.8 * t_end)
    prev = lco_from_history(hist["t"][hist["t"] < 0.8 * t_end], hist["alpha_deg"][hist["t"] < 0.8 * t_end],
                            t_min=0.6 * t_end)
    a_sim = last["max"] - last["min"]
    omega = 2 * math.pi / last["period"]
    tol_sim = a_sim * (omega * 0.02) ** 2 / 4 + abs(a_sim - (prev["max"] - prev["min"])) + tol_branch
    assert a_sim == pytest.approx(lin, abs=tol_sim)
