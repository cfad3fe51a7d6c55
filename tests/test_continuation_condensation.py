"""Tests of the condensed factorisation of the collocation matrix
(:mod:`b1ctrl.continuation.condensation`).

The reference is the full bordered matrix, assembled densely here from the same blocks
(in the order documented in :func:`b1ctrl.continuation.periodic._pattern`) and solved with
``numpy.linalg``: the condensed solve, its determinant sign and its transfer matrices must
agree with it.
"""
import importlib

import numpy as np
import pytest

col = importlib.import_module("b1ctrl.continuation.collocation")
cnd = importlib.import_module("b1ctrl.continuation.condensation")
flq = importlib.import_module("b1ctrl.continuation.floquet")
per = importlib.import_module("b1ctrl.continuation.periodic")


def _vdp(X, p):
    """Van der Pol oscillator x'' - p (1 - x^2) x' + x = 0."""
    return np.array([X[1], p * (1 - X[0] ** 2) * X[1] - X[0]])


def _lorenz(X, rho):
    return np.array([10.0 * (X[1] - X[0]), rho * X[0] - X[1] - X[0] * X[2],
                     X[0] * X[1] - 8.0 / 3.0 * X[2]])


def _system(f, n, N, m, T, p, seed):
    """Blocks, phase row and a random border row on a non-uniform mesh, and the full matrix."""
    rng = np.random.default_rng(seed)
    mesh = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0.02, 0.98, N - 1)]))
    tau = col.node_times(mesh, m)
    Xn = np.stack([np.cos(2 * np.pi * tau + k) * (1 + k) for k in range(n)], axis=1)
    fun = col.ODEFunction(f, n, vectorized=True)
    _, blocks, dT, dp, _ = col.assemble(fun, mesh, Xn, T, p, m)
    cphase = col.phase_row(mesh, Xn, m).ravel()
    row = rng.standard_normal(Xn.size + 2)
    order, indices, indptr, shape = per._pattern(N, m, n)
    d = np.concatenate([blocks.ravel(), dT, dp, np.ones(n), -np.ones(n), cphase, row])
    import scipy.sparse as sp
    M = sp.csc_matrix((d[order], indices, indptr), shape=shape).toarray()
    return blocks, dT, dp, cphase, row, M, rng


@pytest.mark.parametrize("f,n,N,m,T,p", [(_vdp, 2, 9, 4, 6.7, 1.0), (_vdp, 2, 30, 3, 7.5, 2.0),
                                         (_lorenz, 3, 12, 5, 1.5, 28.0),
                                         (_lorenz, 3, 7, 2, 0.9, 24.0)])
@pytest.mark.parametrize("dense_max", [10 ** 6, 0])
def test_condensed_solve_and_det_sign_match_the_full_matrix(f, n, N, m, T, p, dense_max):
    """Dense and sparse reduced systems: the solution to 1e-10 of the dense solve of the full
    matrix (also for a right-hand side solved in advance, ``rc``), the sign of det (also after
    flipping it through the border row), and the transfer matrices of
    :func:`floquet.transfer_matrices`."""
    blocks, dT, dp, cphase, row, M, rng = _system(f, n, N, m, T, p, seed=N + m)
    F = cnd.condense(blocks, dT, dp, cphase, row, dense_max=dense_max)
    assert F is not None
    for _ in range(3):
        rhs = rng.standard_normal(M.shape[0])
        x = np.linalg.solve(M, rhs)
        assert np.max(np.abs(F.solve(rhs) - x)) <= 1e-10 * np.max(np.abs(x))
    e = np.zeros(M.shape[0])
    e[-1] = 1.0                               # the tangent's right-hand side (no collocation part)
    assert np.allclose(F.solve(e), np.linalg.solve(M, e), rtol=0, atol=1e-10)
    assert F.det_sign() == np.linalg.slogdet(M)[0]
    # a right-hand side announced in advance (Newton's residual) gives the same solution
    rhs = rng.standard_normal(M.shape[0])
    nc = blocks.shape[0] * blocks.shape[1] * blocks.shape[2]
    Fr = cnd.condense(blocks, dT, dp, cphase, row, dense_max=dense_max, rc=rhs[:nc].copy())
    x = np.linalg.solve(M, rhs)
    assert np.max(np.abs(Fr.solve(rhs) - x)) <= 1e-10 * np.max(np.abs(x))
    other = rng.standard_normal(M.shape[0])
    xo = np.linalg.solve(M, other)
    assert np.max(np.abs(Fr.solve(other) - xo)) <= 1e-10 * np.max(np.abs(xo))
    F2 = cnd.condense(blocks, dT, dp, cphase, -row, dense_max=dense_max)
    assert F2.det_sign() == -F.det_sign()
    _, P = flq.transfer_matrices(blocks)
    assert np.allclose(F.transfer_matrices(), P, rtol=1e-12, atol=1e-14)


def test_condense_declines_singular_interval_blocks():
    """An exactly singular or a nearly singular interval block: None (the caller falls back to
    the full LU)."""
    blocks, dT, dp, cphase, row, _, _ = _system(_vdp, 2, 6, 4, 6.0, 1.0, seed=0)
    blocks = blocks.copy()
    blocks[2, :, :, 1:, :] = 0.0               # interior and right-node columns of interval 2
    assert cnd.condense(blocks, dT, dp, cphase, row) is None
    blocks[2, :, :, 1:, :] = 1e-12 * np.random.default_rng(1).standard_normal((4, 2, 4, 2))
    assert cnd.condense(blocks, dT, dp, cphase, row) is None


def test_permutation_parity():
    rng = np.random.default_rng(3)
    for k in (1, 2, 5, 17, 64):
        perm = rng.permutation(k)
        # reference: parity from sorting by transpositions
        q, swaps = list(perm), 0
        for i in range(k):
            while q[i] != i:
                j = q[i]
                q[i], q[j] = q[j], q[i]
                swaps += 1
        assert cnd.permutation_parity(perm) == swaps % 2
