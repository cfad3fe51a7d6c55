"""The one-point fast paths (piecewise tables, aircraft and closed-loop right-hand sides, LSODA
driven per output sample) agree with the column paths and scipy."""
import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline, PchipInterpolator, make_interp_spline

import b1ctrl
from b1ctrl.analysis.simulation import Ramp, simulate
from b1ctrl.interp import PiecewisePolynomial, _kernel
from b1ctrl.laws import closed_loop, design_schedule


@pytest.mark.parametrize("kind", ["cubic", "pchip", "linear"])
def test_piecewise_polynomial_equals_scipy(kind):
    rng = np.random.default_rng(3)
    x = np.sort(rng.uniform(-1, 2, 9))
    y = rng.normal(size=(9, 3, 2))
    sp = {"cubic": CubicSpline(x, y, axis=0), "pchip": PchipInterpolator(x, y, axis=0),
          "linear": make_interp_spline(x, y, k=1, axis=0)}[kind]
    pp = PiecewisePolynomial(sp)
    pts = np.concatenate([rng.uniform(x[0], x[-1], 50), x])
    for nu in (0, 1):
        ref = sp(pts, nu)
        np.testing.assert_allclose(pp(pts, nu), ref, rtol=1e-12, atol=1e-12)
        for a, r in zip(pts[:10], ref[:10]):
            np.testing.assert_allclose(pp(float(a), nu), r, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(pp(pts[:1], nu), ref[:1], rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError):
        pp(0.0, 2)


def test_piecewise_polynomial_compiled_path_equals_numpy_path():
    pytest.importorskip("numba")
    from b1ctrl import interp

    rng = np.random.default_rng(5)
    x = np.sort(rng.uniform(-10, 30, 61))
    pp = PiecewisePolynomial(CubicSpline(x, rng.normal(size=(61, 10)), axis=0))
    # inside, outside on both sides, on breakpoints and NaN: the same piece and the same
    # arithmetic, so the same bits
    pts = np.concatenate([rng.uniform(-15, 35, 200), x, [np.nan]])
    assert pts.size >= interp._COMPILED_MIN_POINTS and interp._kernel() is not None
    for nu in (0, 1):
        c = pp._c if nu == 0 else pp._dc
        np.testing.assert_array_equal(pp(pts, nu), pp._array_numpy(pts, c).reshape(pts.shape + (10,)))


@pytest.mark.parametrize("config", ["C0", "C2"])
def test_aircraft_point_rhs_equals_columns(config):
    ac = b1ctrl.aircraft(config)
    rng = np.random.default_rng(1)
    X = rng.normal(0, 0.05, (ac.n, 40))
    X[0] = np.radians(rng.uniform(-25, 35, 40))   # inside and outside the tables (extrapolation)
    U = np.radians(rng.uniform(-20, 10, (2, 40)))
    cols = ac.rhs(X, U)
    for k in range(40):
        np.testing.assert_allclose(ac.rhs(X[:, k], U[:, k]), cols[:, k], rtol=1e-12, atol=1e-12)


def test_closed_loop_point_rhs_equals_columns():
    c0, c2 = b1ctrl.aircraft("C0"), b1ctrl.aircraft("C2")
    cl = closed_loop(c2, "scas-c0", schedule=design_schedule("scas-c0", c0, alpha_com_deg=np.arange(-10, 20.1, 1.0)))
    x, _ = cl.trim(12.0)
    rng = np.random.default_rng(2)
    for a_deg in (-15.0, -10.0, 3.3, 12.0, 12.0, 19.7, 20.0, 26.0):   # repeated: the gain memo
        xx = x + rng.normal(0, 0.01, x.size)
        p = math.radians(a_deg)
        np.testing.assert_allclose(cl.rhs(xx, p), cl.rhs(xx[:, None], np.array([p]))[:, 0], rtol=1e-12, atol=1e-12)


def test_lsoda_per_output_matches_tight_reference_and_guards():
    c0 = b1ctrl.aircraft("C0")
    cl = closed_loop(c0, "scas-c0", "on-the-fly")
    r = simulate(cl, alpha_com_deg=5.0, t_end=20.0, perturb={"alpha": 0.02}, rtol=1e-9, atol=1e-11)
    ref = simulate(cl, alpha_com_deg=5.0, t_end=20.0, perturb={"alpha": 0.02}, method="DOP853", rtol=1e-11,
                   atol=1e-13)
    assert r.status == 0 and r.t.size == ref.t.size and r.nfev > 0 and r.steps > 0
    np.testing.assert_allclose(r.x, ref.x, atol=1e-7)
    # a ramp passes through the one-point path with a changing command
    rr = simulate(cl, ramp=Ramp(4.0, 4.5, 0.05), rtol=1e-9, atol=1e-11)
    rref = simulate(cl, ramp=Ramp(4.0, 4.5, 0.05), method="DOP853", rtol=1e-11, atol=1e-13)
    assert rr.status == 0 and abs(rr.t[-1] - 10.0) < 1e-9 and rr.t.size == rref.t.size
    np.testing.assert_allclose(rr.x, rref.x, atol=1e-7)
    np.testing.assert_allclose(rr.alpha_com_deg, rref.alpha_com_deg, atol=1e-12)
    # the step guard stops exactly at its count and keeps the samples so far
    g = simulate(cl, alpha_com_deg=5.0, t_end=100.0, perturb={"alpha": 0.01}, max_steps=37)
    assert g.status == -2 and g.steps == 37 and "step guard" in g.message and 0 < g.t.size


@pytest.mark.parametrize("config", ["C0", "C2"])
def test_aircraft_point_jacobian_equals_columns(config):
    ac = b1ctrl.aircraft(config)
    rng = np.random.default_rng(4)
    X = rng.normal(0, 0.05, (ac.n, 12))
    X[0] = np.radians(rng.uniform(-25, 35, 12))
    U = np.radians(rng.uniform(-20, 10, (2, 12)))
    A, B = ac.jacobian(X, U)
    for k in range(12):
        a, b = ac.jacobian(X[:, k], U[:, k])
        np.testing.assert_allclose(a, A[k], rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(b, B[k], rtol=1e-12, atol=1e-12)
    if config == "C2":   # the frequencies may be changed in place by stiffness studies
        ac.omega = 0.7 * ac.omega
        A, _ = ac.jacobian(X, U)
        np.testing.assert_allclose(ac.jacobian(X[:, 0], U[:, 0])[0], A[0], rtol=1e-12, atol=1e-12)


def test_closed_loop_point_jacobian_and_dfdp_equal_columns():
    c0, c1, c2 = b1ctrl.aircraft("C0"), b1ctrl.aircraft("C1"), b1ctrl.aircraft("C2")
    # scas-c1: two actuators and washouts on the vanes (the wo_* paths of the one-point code)
    for law, ac, design in (("scas-c0", c2, c0), ("scas-c0", c0, c0), ("scas-c1", c2, c1)):
        cl = closed_loop(ac, law, schedule=design_schedule(law, design, alpha_com_deg=np.arange(-10, 20.1, 1.0)))
        assert law != "scas-c1" or cl.wo_idx.size > 0
        for a_deg in (-15.0, 4.0, 17.5):
            xx = cl.trim(min(max(a_deg, -10.0), 20.0))[0] + 0.01
            p = math.radians(a_deg)
            np.testing.assert_allclose(cl.rhs(xx, p), cl.rhs(xx[:, None], np.array([p]))[:, 0],
                                       rtol=1e-12, atol=1e-12)
        x, _ = cl.trim(12.0)
        rng = np.random.default_rng(5)
        for a_deg in (-15.0, 3.3, 12.0, 19.99, 26.0):
            xx = x + rng.normal(0, 0.01, x.size)
            p = math.radians(a_deg)
            np.testing.assert_allclose(cl.jacobian(xx, p), cl.jacobian(xx[:, None], np.array([p]))[0],
                                       rtol=1e-11, atol=1e-11)
            np.testing.assert_allclose(cl.dfdp(xx, p), cl.dfdp(xx[:, None], np.array([p]))[:, 0],
                                       rtol=1e-11, atol=1e-11)
            # and against central differences of the right-hand side
            h = 1e-7
            fd = (cl.rhs(xx, p + h) - cl.rhs(xx, p - h)) / (2 * h)
            np.testing.assert_allclose(cl.dfdp(xx, p), fd, rtol=1e-5, atol=1e-6)


def test_gain_schedule_pickles_with_its_fast_tables():
    """Schedules travel to worker processes (the main job's worker, Dask sweeps)."""
    import pickle

    sched = design_schedule("scas-c0", b1ctrl.aircraft("C0"), alpha_com_deg=np.arange(-10, 20.1, 2.0))
    back = pickle.loads(pickle.dumps(sched))
    for a in (-12.0, 3.3, 19.0):
        np.testing.assert_array_equal(back.gains(a), sched.gains(a))
        np.testing.assert_array_equal(back.dgains(a), sched.dgains(a))
        for u, v in zip(back.at_point(a), sched.at_point(a)):
            np.testing.assert_array_equal(u, v)


needs_numba = pytest.mark.skipif(_kernel() is None, reason="numba off or not installed")


@needs_numba
@pytest.mark.parametrize("config", ["C0", "C2"])
def test_compiled_point_jacobian_equals_the_array_code(config):
    """Aircraft.jacobian_point's numba kernel against its numpy code, inside the table, beyond
    both ends (the tangent continuation) and after a stiffness study replaced the frequencies."""
    ac = b1ctrl.aircraft(config)
    rng = np.random.default_rng(7)
    for a_deg in np.linspace(-60.0, 70.0, 27):
        x = rng.normal(0, 0.05, ac.n)
        x[0] = math.radians(a_deg)
        u = np.radians(rng.uniform(-20, 10, 2))
        A, B = ac.jacobian_point(x, u)
        assert ac._jk, "the compiled kernel is used when numba is on"
        kernel, ac._jk = ac._jk, ()        # () = no kernel: the numpy code
        A2, B2 = ac.jacobian_point(x, u)
        ac._jk = kernel
        np.testing.assert_allclose(A, A2, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(B, B2, rtol=1e-14, atol=1e-14)
    if config == "C2":
        ac.omega = 0.6 * ac.omega
        A, _ = ac.jacobian_point(x, u)
        kernel, ac._jk = ac._jk, ()
        np.testing.assert_allclose(A, ac.jacobian_point(x, u)[0], rtol=1e-14, atol=1e-14)
        # the rows of the modes: -omega^2 on eta, -2 zeta omega on eta_dot
        nm = ac.n_modes
        assert A[2 + nm, 2] != ac._jacobian_templates()[0][2 + nm, 2]


def _array_code(cl, method, *args):
    """``cl.<method>(*args)`` with the compiled loop switched off (the numpy code)."""
    kernel, cl._rhs_kernel = cl._rhs_kernel, ()
    try:
        return getattr(cl, method)(*args)
    finally:
        cl._rhs_kernel = kernel


def _per_column(cl, method, X, P):
    """The one-point code, column by column: (n, k) for rhs, (k, n, n) for jacobian."""
    cols = [getattr(cl, method)(np.ascontiguousarray(X[:, j]), float(P[j])) for j in range(X.shape[1])]
    return np.column_stack(cols) if method == "rhs" else np.stack(cols)


@needs_numba
@pytest.mark.parametrize("method", ["rhs", "jacobian"])
def test_compiled_closed_loop_columns_equal_the_array_code(method):
    """ClosedLoop.rhs and .jacobian on columns through the compiled loop equal the array code
    (one command per column and one for all) and the one-point code (also on a strided view),
    and follow a stiffness study's new frequencies."""
    c0, c1, c2 = b1ctrl.aircraft("C0"), b1ctrl.aircraft("C1"), b1ctrl.aircraft("C2")
    rng = np.random.default_rng(8)
    tol = {"rtol": 1e-13, "atol": 1e-13}
    for law, ac, design in (("scas-c0", c2, c0), ("scas-c0", c0, c0), ("scas-c1", c2, c1)):
        cl = closed_loop(ac, law, schedule=design_schedule(law, design, alpha_com_deg=np.arange(-10, 20.1, 2.0)))
        fn = getattr(cl, method)
        x, _ = cl.trim(12.0)
        X = x[:, None] + rng.normal(0, 0.05, (cl.n, 30))
        X[0] = np.radians(rng.uniform(-40, 50, 30))
        P = np.radians(rng.uniform(-20, 30, 30))
        for p in (P, float(P[4])):
            out = fn(X, p)
            assert cl._rhs_kernel and (method == "rhs" or cl._jac_kernel), "compiled when numba is on"
            np.testing.assert_allclose(out, _array_code(cl, method, X, p), **tol)
        np.testing.assert_allclose(fn(X[:, ::2], P[::2]), _per_column(cl, method, X[:, ::2], P[::2]), **tol)
        if ac.flexible:
            ac.omega = 0.5 * ac.omega
            np.testing.assert_allclose(fn(X, P), _array_code(cl, method, X, P), **tol)
            ac.omega = 2.0 * ac.omega
            np.testing.assert_allclose(fn(X, P), _per_column(cl, method, X, P), **tol)
