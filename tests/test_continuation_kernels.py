"""The compiled kernels (:mod:`b1ctrl.continuation._kernels`, numba) against the numpy path.

Every kernel has a numpy counterpart that computes the same quantities; these tests run both
on the same input and require agreement to ~1e-12 (relative), then follow whole branches with
each path. Without numba the compiled half is skipped and the numpy path is all there is.
"""
import importlib

import numpy as np
import pytest

from b1ctrl import continuation as cn

# the systems with known NS / BP / PD points of the periodic-branch tests
from test_continuation_equilibria import counting, scalar_parameter
from test_continuation_periodic import ns_bp as _ns_bp, rossler as _rossler

krn = importlib.import_module("b1ctrl.continuation._kernels")
col = importlib.import_module("b1ctrl.continuation.collocation")
cnd = importlib.import_module("b1ctrl.continuation.condensation")
flq = importlib.import_module("b1ctrl.continuation.floquet")
per = importlib.import_module("b1ctrl.continuation.periodic")

needs_numba = pytest.mark.skipif(not krn.AVAILABLE, reason="numba not installed")


@pytest.fixture
def numpy_path(monkeypatch):
    """Switch the kernels off for the test (and back on afterwards)."""
    monkeypatch.setattr(krn, "ENABLED", False)


def _both(fn):
    """``fn()`` on the numpy path, then on the compiled one."""
    old = krn.ENABLED
    try:
        krn.ENABLED = False
        a = fn()
        krn.ENABLED = True
        b = fn()
    finally:
        krn.ENABLED = old
    return a, b


def _close(a, b, rtol=1e-12):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    if a.size == 0:
        return
    scale = max(float(np.max(np.abs(a))), 1e-300)
    assert float(np.max(np.abs(a - b))) <= rtol * scale


def _lorenz(X, rho):
    return np.array([10.0 * (X[1] - X[0]), rho * X[0] - X[1] - X[0] * X[2],
                     X[0] * X[1] - 8.0 / 3.0 * X[2]])


def _vdp(X, p):
    return np.array([X[1], p * (1 - X[0] ** 2) * X[1] - X[0]])


def _vdp_jac(X, p):
    x, y = X[0], X[1]
    J = np.array([[np.zeros_like(x), np.ones_like(x)], [-2 * p * x * y - 1, p * (1 - x * x)]])
    return np.moveaxis(J, (0, 1), (-2, -1)) if J.ndim == 3 else J


def _orbit(n, N, m, seed):
    rng = np.random.default_rng(seed)
    mesh = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.02, 0.98, N - 1)]))
    tau = col.node_times(mesh, m)
    Xn = np.stack([np.cos(2 * np.pi * tau + k) * (1 + k) for k in range(n)], axis=1)
    return mesh, Xn, rng


def test_get_is_none_on_the_numpy_path(numpy_path):
    assert krn.get() is None


def test_get_is_none_without_numba(monkeypatch):
    monkeypatch.setattr(krn, "AVAILABLE", False)
    assert krn.get() is None and krn.warm_up() == 0.0


@needs_numba
@pytest.mark.parametrize("f,jac,n,N,m", [(_lorenz, None, 3, 12, 4), (_vdp, _vdp_jac, 2, 9, 3),
                                         (_vdp, None, 2, 5, 7)])
def test_assemble_both_paths(f, jac, n, N, m):
    """Residual and f at the collocation points agree to 1e-12; the blocks, T and p columns
    too where they are exact, to 1e-9 where they come from central differences (which turn the
    1e-16 rounding differences of the collocation-point states into 1e-11 ones)."""
    mesh, Xn, _ = _orbit(n, N, m, seed=N)
    fun = col.ODEFunction(f, n, vectorized=True, jac=jac)
    a, b = _both(lambda: col.assemble(fun, mesh, Xn, 1.7, 1.3, m))
    r_a, blocks_a, dT_a, dp_a, Fc_a = a
    r_b, blocks_b, dT_b, dp_b, Fc_b = b
    _close(r_a, r_b)
    _close(Fc_a, Fc_b)
    _close(dT_a, dT_b)
    _close(blocks_a, blocks_b, 1e-12 if jac is not None else 1e-9)
    _close(dp_a, dp_b, 1e-9)
    a, b = _both(lambda: col.assemble(fun, mesh, Xn, 1.7, 1.3, m, need_jac=False))
    _close(a[0], b[0])
    _close(a[4], b[4])
    assert b[1] is None and b[2] is None


@needs_numba
@pytest.mark.parametrize("f,n,N,m,T,p", [(_vdp, 2, 9, 4, 6.7, 1.0), (_vdp, 2, 30, 3, 7.5, 2.0),
                                         (_lorenz, 3, 12, 5, 1.5, 28.0),
                                         (_lorenz, 3, 1, 4, 0.9, 24.0),
                                         (_lorenz, 3, 70, 4, 1.5, 28.0)])
@pytest.mark.parametrize("dense_max", [None, 0])
def test_condense_both_paths(f, n, N, m, T, p, dense_max):
    """Solves (with and without the right-hand side announced in advance, and the tangent's
    ``e_last``), the sign of det and the transfer matrices agree with the numpy path's dense
    (and sparse, ``dense_max=0``) reduced factorisation."""
    mesh, Xn, rng = _orbit(n, N, m, seed=N + m)
    fun = col.ODEFunction(f, n, vectorized=True)
    r, blocks, dT, dp, _ = col.assemble(fun, mesh, Xn, T, p, m)
    cphase = col.phase_row(mesh, Xn, m).ravel()
    row = rng.standard_normal(Xn.size + 2)
    rhs = [np.concatenate([r, rng.standard_normal(n + 2)]), rng.standard_normal(r.size + n + 2),
           np.eye(r.size + n + 2)[-1]]
    for border in (row, -row):
        def run(border=border):
            F = cnd.condense(blocks, dT, dp, cphase, border, dense_max=dense_max, rc=r)
            return [F.solve(b) for b in rhs], F.det_sign(), F.transfer_matrices()
        (xa, sa, Pa), (xb, sb, Pb) = _both(run)
        for u, v in zip(xa, xb):
            _close(u, v, 1e-11)
        assert sa == sb
        _close(Pa, Pb)


@needs_numba
def test_structured_reduction_matches_the_dense_reduced_matrix():
    """The structured reduction solves the reduced matrix (built densely by the kernel) to
    1e-12 and gives the sign of its determinant."""
    k = krn.get()
    for N, n, seed in ((1, 2, 0), (2, 3, 1), (17, 2, 2), (40, 4, 3)):
        m = 3
        mesh, Xn, rng = _orbit(n, N, m, seed)
        fun = col.ODEFunction(_lorenz if n == 3 else _vdp, n, vectorized=True) if n < 4 else None
        if fun is None:
            A = rng.standard_normal((N, m * n, (m + 1) * n)) + 3 * np.eye(m * n, (m + 1) * n, n)
            dT, dp = rng.standard_normal((2, N * m * n))
        else:
            _, blocks, dT, dp, _ = col.assemble(fun, mesh, Xn, 2.0, 1.1, m)
            A = blocks.reshape(N, m * n, (m + 1) * n)
        nx = (N * m + 1) * n
        cph, row = rng.standard_normal(nx), rng.standard_normal(nx + 2)
        st, LU, piv, WA, cI, rI, Bx, Bg, _ = k._eliminate(A, dT, dp, dT, False, cph, row,
                                                          N, m, n, 1e8)
        assert st == 0
        R = k.reduced_dense(WA, Bx, Bg, N, m, n)
        st, PAN, PPIV, LB, FLU, FPIV, sign = k._reduce(WA, Bx, Bg, N, m, n)
        assert st == 0 and sign == np.linalg.slogdet(R)[0]
        red = rng.standard_normal(R.shape[0])
        _close(k._solve_reduced(PAN, PPIV, LB, FLU, FPIV, red, N, n), np.linalg.solve(R, red))


@needs_numba
def test_condense_declines_singular_blocks_on_both_paths():
    mesh, Xn, _ = _orbit(2, 6, 4, seed=0)
    fun = col.ODEFunction(_vdp, 2, vectorized=True)
    _, blocks, dT, dp, _ = col.assemble(fun, mesh, Xn, 6.0, 1.0, 4)
    cphase = col.phase_row(mesh, Xn, 4).ravel()
    row = np.ones(Xn.size + 2)
    blocks = blocks.copy()
    blocks[2, :, :, 1:, :] = 0.0
    assert _both(lambda: cnd.condense(blocks, dT, dp, cphase, row)) == (None, None)
    blocks[2, :, :, 1:, :] = 1e-12 * np.random.default_rng(1).standard_normal((4, 2, 4, 2))
    assert _both(lambda: cnd.condense(blocks, dT, dp, cphase, row)) == (None, None)


@needs_numba
def test_branches_agree_on_both_paths():
    """Whole branches (NS and BP of a product system; Rossler's PD and the switch onto the
    doubled branch): the same points and special points on both paths, to 1e-9."""
    def ns_bp_branch():
        eq = cn.equilibria(_ns_bp, np.zeros(5), -0.5, p_min=-1, p_max=0.2)
        po = cn.periodic(_ns_bp, eq, eq.special.iloc[0], p_min=-1, p_max=1.0, ntst=20,
                         vectorized=True, ds=0.05, ds_max=0.2)
        return [po]

    def rossler_branches():
        from scipy.integrate import solve_ivp
        sol = solve_ivp(lambda t, x: _rossler(x, 2.5), (0, 300), [1.0, 1.0, 0.0], rtol=1e-10,
                        atol=1e-12, dense_output=True)
        t = np.linspace(250.0, 257.0, 1401)
        po = cn.periodic(_rossler, orbit=(t, sol.sol(t).T), p0=2.5, p_min=2.0, p_max=3.0,
                         ntst=40, vectorized=True, ds=0.05, ds_max=0.5)
        pd = po.special[po.special.type == "PD"]
        assert len(pd) == 1
        po2 = cn.periodic(_rossler, po, pd.iloc[0], p_min=2.0, p_max=3.0, vectorized=True,
                          ds=0.05, ds_max=0.5, max_points=15)
        return [po, po2]

    for make in (ns_bp_branch, rossler_branches):
        A, B = _both(make)
        assert len(A) == len(B)
        for a, b in zip(A, B):
            assert len(a.points) == len(b.points)
            _close(a.points[["p", "period"]].to_numpy(), b.points[["p", "period"]].to_numpy(),
                   1e-9)
            assert list(a.special.type) == list(b.special.type)
            _close(a.special[["p", "period"]].to_numpy(), b.special[["p", "period"]].to_numpy(),
                   1e-9)


@needs_numba
@pytest.mark.parametrize("spread,N", [(0.05, 20), (3.0, 25), (5.0, 60)])
def test_floquet_multipliers_both_paths(spread, N):
    """Multipliers from one pencil (well-conditioned monodromy) and from a cyclic pencil of
    several (multipliers spanning exp(+-spread N)): the same on both paths, relative to their
    modulus, to 1e-10 (the group pencils are reduced by LAPACK's QR on one path and by compiled
    reflections on the other; the K-th power of the roots multiplies that rounding by K)."""
    rng = np.random.default_rng(N)
    n = 3
    Sx = rng.standard_normal((n, n))
    D = np.diag([spread, 0.0, -spread])
    P = np.array([sla_expm(Sx @ (D + 0.1 * rng.standard_normal((n, n))) @ np.linalg.inv(Sx))
                  for _ in range(N)])
    a, b = _both(lambda: flq.multipliers(P))
    assert np.all(np.isfinite(a)) and np.all(np.abs(a - b) <= 1e-10 * np.maximum(np.abs(a), 1.0))


def sla_expm(A):
    import scipy.linalg as sla
    return sla.expm(A)


@needs_numba
@pytest.mark.parametrize("N,m", [(7, 4), (20, 3), (33, 6)])
def test_orbit_extrema_both_paths(N, m):
    """The max and min of each state over an orbit (dense evaluation, parabolic refinement)."""
    mesh, Xn, _ = _orbit(3, N, m, seed=N)
    sol = per._Sol(mesh, Xn, 1.0, 0.0)
    (amx, amn), (bmx, bmn) = _both(lambda: per._extrema(sol, m))
    _close(amx, bmx, 1e-14)
    _close(amn, bmn, 1e-14)


@needs_numba
def test_condition_numbers_of_the_grouping():
    """The grouping's 2-norm condition number (one-sided Jacobi) against numpy's, at any scale
    of the entries (products of transfer matrices reach 1e+-130), and inf where singular."""
    k = krn.get()
    rng = np.random.default_rng(1)
    for n in (2, 3, 5):
        for _ in range(100):
            A = (rng.standard_normal((n, n)) @ np.diag(10.0 ** rng.uniform(-3, 3, n))
                 @ rng.standard_normal((n, n)) * 10.0 ** rng.uniform(-150, 150))
            c = np.linalg.cond(A)
            assert abs(k._cond2(A) - c) <= 1e-8 * c
    assert k._cond2(np.zeros((3, 3))) == np.inf
    assert k._cond2(np.array([[1.0, np.nan], [0.0, 1.0]])) == np.inf


@needs_numba
def test_difference_jacobian_both_paths():
    """The central-difference Jacobian of ODEFunction: the same perturbed states and quotients
    on both paths, so the same numbers (to the last bit)."""
    X = np.random.default_rng(4).standard_normal((3, 17)) * [[1.0], [30.0], [0.01]]
    fun = col.ODEFunction(_lorenz, 3, vectorized=True)
    a, b = _both(lambda: fun.jacobian(X, 28.0))
    assert a.shape == b.shape == (17, 3, 3) and np.array_equal(a, b)


def test_value_blocks_in_one_call_with_fallback():
    """ODEFunction.blocks: the values of several blocks of columns with their own parameters are
    those of one call per block, whether f takes a parameter array (one call for all) or not
    (float(p): probed once, then one call per parameter value)."""
    arrays, scalar_p = counting(_lorenz), scalar_parameter(_lorenz)
    rng = np.random.default_rng(3)
    X1, X2 = rng.standard_normal((3, 5)), rng.standard_normal((3, 7))
    parts = [(X1, 28.0), (X2, 28.0), (X1, 28.5), (X2, 27.5)]
    ref = [_lorenz(X, p) for X, p in parts]
    for f, expect in ((arrays, True), (scalar_p, False)):
        fun = col.ODEFunction(f, 3, vectorized=True)
        for _ in range(2):
            out = fun.blocks(parts)
            assert all(np.array_equal(a, b) for a, b in zip(out, ref))
        assert fun._param_cols is expect
    fun = col.ODEFunction(arrays, 3, vectorized=True)
    fun.blocks(parts)
    arrays.calls = 0
    fun.blocks(parts)
    assert arrays.calls == 1


def _diagonal_chain(d, N, seed=0):
    """Transfer matrices ``R diag(d) R^-1`` (N equal intervals): multipliers ``d**N``."""
    rng = np.random.default_rng(seed)
    R = rng.standard_normal((len(d), len(d))) + 3 * np.eye(len(d))
    return np.array([R @ np.diag(d) @ np.linalg.inv(R)] * N)


def test_multipliers_by_stable_elimination_equal_the_lifted_ones():
    P = _diagonal_chain([1.5, 1.0, -0.8, 0.3], 12)
    exact = np.array([1.5, 1.0, -0.8, 0.3]) ** 12
    exact = exact[np.argsort(-np.abs(exact))]
    for mu in (flq.multipliers(P), flq.multipliers_lifted(P)):
        assert np.allclose(mu, exact, rtol=1e-9, atol=0)



def test_multipliers_beyond_one_pencil_from_the_cyclic_pencil(monkeypatch):
    """Multipliers from 1.3e36 to 1e-120 (an orbit near a homoclinic one): one pencil loses the
    largest (its beta at rounding level), the cyclic pencil of grouped pencils resolves it and
    the unit one, without the lifted eigenproblem. Transfer matrices ``R_{j+1} D R_j^-1`` with
    random well-conditioned ``R_j`` (``R_N = R_0``): the monodromy is similar to ``D^N``."""
    d = np.array([8.0, -1.0, 0.3, 1e-3])
    N = 40
    rng = np.random.default_rng(7)
    R = [rng.standard_normal((4, 4)) + 4 * np.eye(4) for _ in range(N)]
    R.append(R[0])
    P = np.array([R[j + 1] @ np.diag(d) @ np.linalg.inv(R[j]) for j in range(N)])
    # it would be caught by the lifted problem as well, but 10-100x slower: not reached here
    monkeypatch.setattr(flq, "multipliers_lifted",
                        lambda *a, **k: pytest.fail("lifted eigenproblem used"))
    mu = flq.multipliers(P)
    exact = d ** N
    assert abs(mu[0] - exact[0]) <= 1e-9 * exact[0]
    assert abs(mu[1] - exact[1]) <= 1e-9
    assert np.all(np.abs(mu[2:]) < 1e-12)
    assert int((np.abs(mu) > 1.0 + 1e-6).sum()) == 1


def test_multipliers_when_the_growth_sits_in_one_interval():
    """All the growth (1e40) in one transfer matrix: the cuts of equal growth coincide, so more
    groups cannot help; at most three cyclic attempts are made before the lifted problem answers,
    with the largest multiplier right."""
    rng = np.random.default_rng(3)
    R = rng.standard_normal((3, 3)) + 3 * np.eye(3)
    P = np.array([np.eye(3)] * 30)
    P[7] = R @ np.diag([1e40, -1.0, 1e-40]) @ np.linalg.inv(R)
    calls = []
    cyclic = flq._cyclic_pencil_multipliers
    try:
        flq._cyclic_pencil_multipliers = lambda *a: calls.append(a[1]) or cyclic(*a)
        mu = flq.multipliers(P)
    finally:
        flq._cyclic_pencil_multipliers = cyclic
    assert len(calls) <= 3
    assert abs(mu[0] - 1e40) <= 1e-6 * 1e40
