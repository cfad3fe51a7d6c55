"""Strip-theory generator (b1ctrl.aircraft.strip) and the shipped elastic data (calibration targets).

Tolerances are stated per test; paper figures are those of Sec. IV.B, Tables 2-4.
"""
import shutil

import numpy as np
import pytest

import b1ctrl
from b1ctrl.aircraft import strip
from b1ctrl.aircraft.datafiles import default_data_dir
from b1ctrl.aircraft.trim import trim_folds, trim_sweep

C, S = 4.66, 181.0
TABLE4 = np.array([-0.52 + 12.4j, -2.67 + 17.8j, -0.44 + 21.2j, -0.30 + 22.0j])


def one_strip(x=-10.0, area=5.0, a=3.0, tau=0.9, deps=0.3, lag=8.0, phi=0.5, dphi=-0.05):
    return strip.StripSet(
        x=np.array([x]), area=np.array([area]), lift_slope=np.array([a]), tau_sht=np.array([tau]),
        tau_cv=np.array([0.0]), deps=np.array([deps]), lag=np.array([lag]), phi=np.array([[phi]]),
        dphi=np.array([[dphi]]), surface=["t"])


def test_one_strip_closed_form():
    x, A, a, tau, e, lag, p, dp = -10.0, 5.0, 3.0, 0.9, 0.3, 8.0, 0.5, -0.05
    co = strip.strip_coefficients(one_strip(), C, S)
    w = a * A
    # Z = -L, M = L x, Q = phi L, L = qbar a A alpha_k (docs/elastic_coupling.md Eqs. E1-E6)
    assert co.Z["eta"][0] == pytest.approx(-w * dp / S, rel=1e-14)
    assert co.Z["eta_dot"][0] == pytest.approx(-w * (-2 * p / C) / S, rel=1e-14)
    assert co.M["eta"][0] == pytest.approx(w * dp * x / (S * C), rel=1e-14)
    assert co.M["eta_dot"][0] == pytest.approx(w * (-2 * p / C) * x / (S * C), rel=1e-14)
    G = co.G[0]
    expect = [0.0, p * w * (1 - e), p * w * tau, 0.0, p * w * (-2 * x / C), p * w * 2 * e * lag / C, p * w * dp,
              p * w * (-2 * p / C)]
    np.testing.assert_allclose(G, np.array(expect) / (S * C), rtol=1e-14, atol=1e-18)
    assert co.rigid["CZ_alpha"] == pytest.approx(-w * (1 - e) / S)
    assert co.rigid["CM_q"] == pytest.approx(-2 * w * x * x / (S * C * C))


def many_strips(phi, dphi, deps=None):
    rng = np.random.default_rng(3)
    k = 9
    x = rng.uniform(-20, 15, k)
    return strip.StripSet(
        x=x, area=rng.uniform(1, 20, k), lift_slope=rng.uniform(2, 4, k), tau_sht=rng.uniform(0, 1, k),
        tau_cv=rng.uniform(0, 1, k), deps=np.zeros(k) if deps is None else deps, lag=rng.uniform(0, 20, k),
        phi=phi(x)[None, :], dphi=dphi(x)[None, :], surface=["s"] * k)


def test_plunge_mode_reproduces_plunge_derivatives():
    """phi = 1 m (rigid heave up): eta_dot acts as -h_dot/V, the load is -Z."""
    s = many_strips(lambda x: np.ones_like(x), lambda x: np.zeros_like(x))
    co = strip.strip_coefficients(s, C, S)
    assert co.Z["eta"][0] == 0.0 and co.M["eta"][0] == 0.0
    assert co.Z["eta_dot"][0] == pytest.approx(-2.0 / C * co.rigid["CZ_alpha"], rel=1e-12)
    assert co.M["eta_dot"][0] == pytest.approx(-2.0 / C * co.rigid["CM_alpha"], rel=1e-12)
    # generalized force of a unit heave is the upward force: C^eta = -C_Z (1 m) / c
    for j, v in enumerate(["alpha", "delta_sht", "delta_cv", "q"], start=1):
        assert co.G[0, j] == pytest.approx(-co.rigid[f"CZ_{v}"] / C, rel=1e-12)


def test_pitch_mode_reproduces_alpha_and_q_terms():
    """phi = x (rigid nose-up rotation, 1 rad per unit eta): eta acts as alpha, eta_dot as q."""
    s = many_strips(lambda x: x.copy(), lambda x: np.ones_like(x))
    co = strip.strip_coefficients(s, C, S)
    assert co.Z["eta"][0] == pytest.approx(co.rigid["CZ_alpha"], rel=1e-12)
    assert co.M["eta"][0] == pytest.approx(co.rigid["CM_alpha"], rel=1e-12)
    assert co.Z["eta_dot"][0] == pytest.approx(co.rigid["CZ_q"], rel=1e-12)
    assert co.M["eta_dot"][0] == pytest.approx(co.rigid["CM_q"], rel=1e-12)
    for j, v in enumerate(["alpha", "delta_sht", "delta_cv", "q"], start=1):
        assert co.G[0, j] == pytest.approx(co.rigid[f"CM_{v}"], rel=1e-12)  # pitch virtual work = moment
    assert co.G[0, 6] == pytest.approx(co.M["eta"][0], rel=1e-12)


def test_signs_tail_strip():
    """A tail strip behind the c.g.: TE-down tail gives lift (C_Z < 0) and nose-down moment."""
    co = strip.strip_coefficients(one_strip(phi=0.0, dphi=0.0), C, S)
    assert co.rigid["CZ_delta_sht"] < 0 and co.rigid["CM_delta_sht"] < 0
    assert co.rigid["CM_q"] < 0 and co.rigid["CM_alpha_dot"] < 0 and co.rigid["CZ_q"] < 0


def test_round_trip_through_data_files(tmp_path):
    desc = strip.load_description(default_data_dir() / "b1_description.json")
    co = strip.generate(desc, jig_trim=(0.02, -0.1, 0.005), chat_s=0.01165)
    for f in ("aircraft.json", "aero_rigid.csv"):
        shutil.copy(default_data_dir() / f, tmp_path / f)
    strip.write_elastic_table(tmp_path / "aero_elastic.csv", co)
    ac = b1ctrl.aircraft("C1", data=tmp_path)
    np.testing.assert_allclose(ac.Z_eta, co.Z["eta"], rtol=1e-9)
    np.testing.assert_allclose(ac.Z_etad, co.Z["eta_dot"], rtol=1e-9)
    np.testing.assert_allclose(ac.M_eta, co.M["eta"], rtol=1e-9)
    np.testing.assert_allclose(ac.M_etad, co.M["eta_dot"], rtol=1e-9)
    np.testing.assert_allclose(np.column_stack([ac.g0, ac.ga, ac.gd, ac.gcv, ac.gq, ac.gad]), co.G[:, :6],
                               rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(ac.G_eta, co.G[:, 6:10], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(ac.G_etad, co.G[:, 10:], rtol=1e-9, atol=1e-15)


# ----------------------------------------------------------------------------------------------
# the shipped description and table
# ----------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def desc():
    return strip.load_description(default_data_dir() / "b1_description.json")


@pytest.fixture(scope="module")
def acs():
    return {k: b1ctrl.aircraft(k) for k in ("C0", "C1", "C2")}


def test_description_masses_and_normalisation(desc):
    gm = strip.generalized_masses(desc)
    np.testing.assert_allclose(gm["generalized_mass_kgm2"], [249.0, 13000.0, 1810.0, 5910.0], rtol=1e-12)
    assert gm["mass_kg"] == pytest.approx(131000.0, rel=1e-3)
    assert abs(gm["cg_x_m"]) < 0.05
    assert gm["Iyy_kgm2"] == pytest.approx(8.68e6, rel=0.1)
    ref = desc["reference"]
    assert (ref["c_m"], ref["S_m2"], ref["b_m"], ref["sweep_deg"]) == (4.66, 181.0, 21.3, 65.0)
    # datum normalisation of the shapes: f_i(datum) = 1, so phi_i(datum) = k_i
    phi, _ = strip.mode_values(desc, [ref["x_datum_m"]], [0.0], [False])
    np.testing.assert_allclose(phi[:, 0], gm["scale"], rtol=1e-12)


def test_shipped_table_is_reproducible(desc, acs):
    c0 = acs["C0"]
    tp = c0.trim(alpha_deg=desc["jig"]["alpha_deg"])
    co = strip.generate(desc, jig_trim=(tp.x[0], tp.u[0], tp.x[1]), chat_s=c0.chat)
    ac = acs["C1"]
    np.testing.assert_allclose(ac.M_eta, co.M["eta"], rtol=1e-8)
    np.testing.assert_allclose(ac.G_eta, co.G[:, 6:10], rtol=1e-8, atol=1e-14)
    np.testing.assert_allclose(ac.g0, co.G[:, 0], rtol=1e-7, atol=1e-12)


def test_strip_rigid_derivatives_consistent_with_rigid_table(desc, acs):
    """Plausibility: the strip model's rigid derivatives agree with aero_rigid.csv (10 %, CM_alpha 20 %)."""
    co = strip.generate(desc)
    r = acs["C0"].data.rigid
    for k in ("CZ_delta_sht", "CM_delta_sht", "CZ_delta_cv", "CM_delta_cv", "CM_q"):
        assert co.rigid[k] == pytest.approx(float(np.mean(r[k])), rel=0.1), k
    assert co.rigid["CZ_alpha"] == pytest.approx(float(np.mean(r["CZ_alpha"])), rel=0.1)


def test_point_A_all_branches_meet_with_zero_deflection(desc, acs):
    """Fig. 10 label A: C0, C1, C2 trim at the same (alpha, delta_sht) with every eta_i = 0."""
    a = desc["jig"]["alpha_deg"]
    t = {k: acs[k].trim(alpha_deg=a) for k in acs}
    for k in ("C1", "C2"):
        assert t[k].delta_sht_deg == pytest.approx(t["C0"].delta_sht_deg, abs=1e-9)
        assert np.max(np.abs(t[k].x[2:])) < 1e-10
    away = acs["C1"].trim(alpha_deg=8.0)
    assert np.max(np.abs(away.x[2:6])) > 1e-3  # deflections elsewhere are not zero


def test_C1_keeps_three_folds_slightly_moved(acs):
    """Sec. IV.B: C1 has the folds of C0 at slightly different alpha (tolerance: within 1.2 deg)."""
    f0 = [f.alpha_deg for f in trim_folds(acs["C0"])]
    f1 = [f.alpha_deg for f in trim_folds(acs["C1"])]
    assert len(f1) == 3
    for a0, a1 in zip(f0, f1):
        assert 0.02 < abs(a1 - a0) < 1.2


def test_C2_unstable_above_fold1_and_loses_folds_2_3(acs):
    """Sec. IV.B: C2 unstable above alpha ~ 4.5 deg; BPs 2, 3 absent (fold 1 accepted in 3..5 deg)."""
    f2 = trim_folds(acs["C2"])
    assert len(f2) == 1
    assert 3.0 < f2[0].alpha_deg < 5.0
    sw = trim_sweep(acs["C2"], np.array([-5.0, 0.0, 2.0, f2[0].alpha_deg - 0.3, 6.0, 10.0, 14.0, 18.0]))
    A, _ = acs["C2"].jacobian(sw.x.T, sw.u.T)
    stable = np.all(np.linalg.eigvals(A).real < 0, axis=1)
    assert stable[:4].all() and not stable[4:].any()


def test_flexible_trims_at_higher_alpha_on_the_ted_side_of_A(desc, acs):
    """Sec. IV.B "the flexible models trim at relatively higher alpha": the trim lines cross at A, so the order
    can hold on one side only. On the shipped data it holds on the trailing-edge-down side next to A and is
    reversed beyond A (docs/elastic_coupling.md Sec. 9, trade-off 6; the report's paper-versus-workbench row)."""
    dA = acs["C0"].trim(alpha_deg=desc["jig"]["alpha_deg"]).delta_sht_deg
    dmin = max(trim_folds(acs[k])[0].delta_sht_deg for k in ("C0", "C1", "C2"))  # all three still trim
    for d in np.linspace(dA + 0.1, dA + 0.6, 3):
        a = [acs[k].trim(delta_sht_deg=float(d)).alpha_deg for k in ("C0", "C1", "C2")]
        assert a[0] < a[1] < a[2]
    for d in np.linspace(dA - 0.1, dmin + 0.05, 5):
        a = [acs[k].trim(delta_sht_deg=float(d)).alpha_deg for k in ("C0", "C1", "C2")]
        assert a[0] > a[1] > a[2]


def _modes(ac, alpha=1.15):
    tp = ac.trim(alpha_deg=alpha)
    lam = np.linalg.eigvals(ac.jacobian(tp.x, tp.u)[0])
    up = lam[lam.imag > 1e-9]
    return lam, up[np.argsort(np.abs(up))]


def test_C1_modes_at_cruise_short_period_and_four_elastic(acs):
    lam, up = _modes(acs["C1"])
    assert lam.size == 10 and up.size == 5 and np.all(lam.real < 0)
    assert abs(up[0]) < 3.0  # short period
    d = np.abs(up[1:] - TABLE4)
    # measured distances (docs/elastic_coupling.md): modes 1, 3, 4 within 0.8; mode 2 (aero
    # damping/stiffening of Table 4 not reachable with plausible wing masses) within 3
    assert np.all(d[[0, 2, 3]] < 0.8) and d[1] < 3.0


def test_short_period_shift_and_resonances(acs):
    """Fig. 11: short period slower from C0 to C1 to C2, notably for C2; resonances near Table 2."""
    w = {k: abs(_modes(acs[k])[1][0]) for k in acs}
    assert w["C2"] < w["C1"] < w["C0"]
    assert w["C2"] < 0.85 * w["C0"]
    for k, tab in (("C1", [12.6, 14.1, 21.2, 22.0]), ("C2", [6.29, 7.04, 10.6, 11.0])):
        f = np.abs(_modes(acs[k])[1][1:])
        np.testing.assert_allclose(f[[0, 2, 3]], np.array(tab)[[0, 2, 3]], rtol=0.1)
        assert tab[1] * 0.95 < f[1] < tab[1] * 1.6  # wing bending is aerodynamically stiffened
