"""Model Eqs. (1)-(6): Jacobians, trims, Table 3 targets, vectorization."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import b1ctrl
from b1ctrl.aircraft.trim import trim_all, trim_folds, trim_sweep

TABLE3 = [(5.19, -8.75, 1.89), (12.3, -6.12, 3.25), (15.1, -6.75, 3.52)]


def central_jac(f, x, h=1e-6):
    n = x.size
    J = np.empty((f(x).size, n))
    for j in range(n):
        e = np.zeros(n)
        e[j] = h * max(1.0, abs(x[j]))
        J[:, j] = (f(x + e) - f(x - e)) / (2 * e[j])
    return J


def _rel_err(J, Jfd):
    return np.max(np.abs(J - Jfd)) / max(np.max(np.abs(Jfd)), 1e-12)


@pytest.fixture(scope="module")
def c0():
    return b1ctrl.aircraft("C0")


def test_isa_density_table1(c0):
    # 5000 ft ISA density ~ 1.0555 kg/m^3; V_T = 200 m/s (Table 1)
    assert c0.rho == pytest.approx(1.05555, abs=2e-4)
    assert c0.V == 200.0


@settings(max_examples=25, deadline=None)
@given(a=st.floats(-14, 24), q=st.floats(-0.2, 0.2), d=st.floats(-0.3, 0.2), cv=st.floats(-0.2, 0.2))
def test_rigid_jacobian_matches_central_differences(c0, a, q, d, cv):
    x = np.array([math.radians(a), q])
    u = np.array([d, cv])
    A, B = c0.jacobian(x, u)
    assert _rel_err(A, central_jac(lambda z: c0.rhs(z, u), x)) <= 1e-7
    assert _rel_err(B, central_jac(lambda z: c0.rhs(x, z), u)) <= 1e-7


def test_flexible_jacobian_matches_central_differences(synthetic_dir):
    ac = b1ctrl.aircraft("C1", data=synthetic_dir, thrust_moment_Nm=1e4)
    rng = np.random.default_rng(3)
    for _ in range(10):
        x = rng.normal(0, 0.05, ac.n)
        x[0] = rng.uniform(-0.2, 0.4)
        u = rng.normal(0, 0.1, 2)
        A, B = ac.jacobian(x, u)
        assert _rel_err(A, central_jac(lambda z: ac.rhs(z, u), x)) <= 1e-7
        assert _rel_err(B, central_jac(lambda z: ac.rhs(x, z), u)) <= 1e-7


def test_vectorized_rhs_and_jacobian(synthetic_dir):
    ac = b1ctrl.aircraft("C2", data=synthetic_dir)
    rng = np.random.default_rng(1)
    X = rng.normal(0, 0.05, (ac.n, 7))
    U = rng.normal(0, 0.05, (2, 7))
    F = ac.rhs(X, U)
    A, B = ac.jacobian(X, U)
    for k in range(7):
        np.testing.assert_allclose(F[:, k], ac.rhs(X[:, k], U[:, k]), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(A[k], ac.jacobian(X[:, k], U[:, k])[0], rtol=1e-13, atol=1e-15)


def test_states_inputs_names(synthetic_dir):
    c0 = b1ctrl.aircraft("C0")
    assert c0.states == ["alpha", "q"] and c0.inputs == ["delta_sht", "delta_cv"]
    c1 = b1ctrl.aircraft("C1", data=synthetic_dir)
    assert c1.states == ["alpha", "q", "eta1", "eta2", "eta3", "eta4",
                         "eta1_dot", "eta2_dot", "eta3_dot", "eta4_dot"]
    np.testing.assert_allclose(c1.omega, [12.6, 14.1, 21.2, 22.0])
    c2 = b1ctrl.aircraft("C2", data=synthetic_dir)
    np.testing.assert_allclose(c2.omega, [6.29, 7.04, 10.6, 11.0])
    cs = b1ctrl.aircraft(stiffness=0.5, data=synthetic_dir)
    np.testing.assert_allclose(cs.omega, 0.5 * c1.omega)
    assert str(c0.data_dir).endswith("b1")


def test_trim_at_alpha_and_delta(c0):
    tp = c0.trim(alpha_deg=5.0)
    assert tp.residual < 1e-12 and tp.iterations <= 3
    # steady pull-up: q = -Q_Z/(M V) (Eq. 2 without gravity)
    co = c0.coefficients(tp.x, tp.u)
    assert tp.x[1] == pytest.approx(-c0.kz * co["CZ"], rel=1e-10)
    tp2 = c0.trim(delta_sht_deg=tp.delta_sht_deg, alpha_guess_deg=5.0)
    assert tp2.alpha_deg == pytest.approx(5.0, abs=1e-8)
    assert tp2.residual < 1e-10


def test_trim_all_finds_multiple_solutions_between_folds(c0):
    sols = trim_all(c0, -7.0)
    assert len(sols) >= 2
    for s in sols:
        assert s.residual < 1e-10 and s.delta_sht_deg == pytest.approx(-7.0, abs=1e-10)


def test_trim_failure_is_reported(c0):
    with pytest.raises(b1ctrl.TrimError, match="no trim"):
        c0.trim(delta_sht_deg=-40.0)


def test_trim_bad_args(c0):
    with pytest.raises(b1ctrl.InputError):
        c0.trim(alpha_deg=float("nan"))
    with pytest.raises(b1ctrl.InputError):
        c0.trim(alpha_deg=1.0, delta_sht_deg=1.0)
    ac = b1ctrl.aircraft("C0", extrapolate=False)
    with pytest.raises(b1ctrl.InputError, match="outside the aerodynamic tables"):
        ac.trim(alpha_deg=25.0)


def test_table3_folds_within_tolerance(c0):
    """Table 3: alpha +-0.03 deg, delta_sht +-0.03 deg, q +-0.05 deg/s."""
    folds = trim_folds(c0)
    assert len(folds) == 3
    for f, (a, d, q) in zip(folds, TABLE3):
        assert abs(f.alpha_deg - a) <= 0.03
        assert abs(f.delta_sht_deg - d) <= 0.03
        assert abs(f.q_degps - q) <= 0.05
        assert abs(f.extra["ddelta_dalpha"]) < 1e-8


def test_table3_via_contract_api(c0):
    # what ac.trim returns at the Table 3 alphas
    for a, d, q in TABLE3:
        tp = c0.trim(alpha_deg=a)
        assert abs(tp.delta_sht_deg - d) <= 0.03 and abs(tp.q_degps - q) <= 0.05


def test_stability_pattern_and_short_period_split(c0):
    """Sec. IV.A / Fig. 7: stable < 5.19, unstable to 12.3, stable to 15.1, unstable above;
    short period complex up to ~4.98 deg, then real, complex again 12.4..~15.1."""
    grid = np.linspace(-10, 20, 3001)
    sw = trim_sweep(c0, grid)
    A, _ = c0.jacobian(sw.x.T, sw.u.T)
    lam = np.linalg.eigvals(A)
    stable = np.all(lam.real < 0, axis=1)
    changes = grid[np.flatnonzero(np.diff(stable.astype(int))) + 1]
    np.testing.assert_allclose(changes, [5.19, 12.3, 15.1], atol=0.03)
    assert stable[grid < 5.1].all() and not stable[(grid > 5.3) & (grid < 12.2)].any()
    assert stable[(grid > 12.4) & (grid < 15.0)].all() and not stable[grid > 15.2].any()
    cplx = np.abs(lam.imag).max(axis=1) > 1e-9
    edges = grid[np.flatnonzero(np.diff(cplx.astype(int))) + 1]
    np.testing.assert_allclose(edges[:2], [4.98, 12.4], atol=0.02)
    assert 14.9 < edges[2] <= 15.1


def test_rigid_data_physically_plausible(c0):
    tp = c0.trim(alpha_deg=0.0)
    A, _ = c0.jacobian(tp.x, tp.u)
    lift_slope = -A[0, 0] / c0.kz
    assert 2.0 <= lift_slope <= 4.0
    assert np.all(c0.data.rigid["CM_q"] < 0)


def test_spline_extrapolation_is_c2_continuous(c0):
    """Natural spline (S'' = 0 at both ends) + tangent-line extrapolation is C2 at the ends."""
    t = c0.table
    d2 = t.spline.derivative(2)
    for a_end, sgn in ((-10.0, -1.0), (20.0, 1.0)):
        a = math.radians(a_end)
        scale = np.abs(d2(np.radians(np.linspace(-10, 20, 301)))).max(axis=0)
        assert np.all(np.abs(d2(a)) <= 1e-10 * np.maximum(scale, 1.0))
        v_in, d_in = t(a - sgn * 1e-12)
        v_out, d_out = t(a + sgn * 1e-3)
        np.testing.assert_allclose(d_out, d_in, rtol=1e-9, atol=1e-12)  # slope continues exactly
        np.testing.assert_allclose(v_out, v_in + sgn * 1e-3 * d_in, rtol=1e-9, atol=1e-12)
