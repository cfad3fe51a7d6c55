"""Tests of b1ctrl.laws.ea: eigenstructure assignment.

Cross-checks against control.place / scipy.signal.place_poles, Hypothesis property tests on
random controllable systems, eigenvector shaping (exact, least squares, zero outputs), output
feedback, an aircraft-like lateral decoupling example, and every error path.
"""
import doctest
import os
import sys
import warnings

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as ss

try:
    from b1ctrl import ea
except ImportError:  # package not installed and b1ctrl/__init__.py may not exist yet
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    from b1ctrl import ea

control = pytest.importorskip("control")
hyp = pytest.importorskip("hypothesis")
from hypothesis import assume, given, settings  # noqa: E402
from hypothesis import strategies as st

EPS = np.finfo(float).eps


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------

def random_targets(rng, k):
    """k stable targets, closed under conjugation, well separated."""
    lams = []
    while len(lams) < k:
        if k - len(lams) >= 2 and rng.random() < 0.5:
            z = complex(-rng.uniform(0.5, 5.0), rng.uniform(0.5, 5.0))
            lams += [z, z.conjugate()]
        else:
            lams.append(-rng.uniform(0.5, 5.0))
    return np.array(lams, dtype=complex)


def random_plant(seed, n, m):
    rng = np.random.default_rng(seed)
    return rng, rng.normal(size=(n, n)), rng.normal(size=(n, m))


def perturbation_bound(res, A=None, B=None):
    """First-order eigenvalue perturbation bound eps * cond(V) * ||E|| / |lambda|.

    ``E`` is the rounding error of the computed closed loop. Forming ``A - B K`` in floating point
    costs ``eps (||A|| + ||B|| ||K||)`` before the eigensolver adds ``eps ||A_cl||``: with large gains
    the first term dominates (K ~ 300 gave ||A_cl|| ~ 1 after cancellation and errors 1e-12 that a
    bound on ||A_cl|| alone called impossible), so both are counted when A and B are given.
    """
    size = np.linalg.norm(res.closed_loop, 2)
    if A is not None and B is not None:
        size += np.linalg.norm(A, 2) + np.linalg.norm(B, 2) * np.linalg.norm(res.K, 2)
    return EPS * res.condition * size / np.abs(res.targets)


def null_basis(A, B, lam):
    n = A.shape[0]
    Z = sla.null_space(np.hstack([lam * np.eye(n) - A, B]))
    return Z[:n]


def lateral_plant():
    """Aircraft-like lateral-directional model, states [beta, p, r, phi], inputs [da, dr].

    Constructed (stability-axis, rad, s) with the usual structure: weakly damped Dutch roll,
    fast roll subsidence, slow spiral, strong aileron-roll and rudder-yaw coupling.
    """
    A = np.array([
        [-0.10, 0.00, -1.00, 0.049],
        [-4.00, -1.20, 0.40, 0.000],
        [1.50, -0.05, -0.15, 0.000],
        [0.00, 1.00, 0.00, 0.000],
    ])
    B = np.array([
        [0.00, 0.02],
        [-4.50, 1.20],
        [-0.20, -1.80],
        [0.00, 0.00],
    ])
    return A, B


# ------------------------------------------------------------------------------------------
# cross-checks with pole placement
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(6))
def test_single_input_gain_unique_matches_place(seed):
    rng, A, B = random_plant(seed, 4, 1)
    lams = random_targets(rng, 4)
    res = ea.assign(A, B, lams)
    K_ctrl = np.asarray(control.place(A, B, lams))
    K_scipy = ss.place_poles(A, B, lams).gain_matrix
    for K_ref in (K_ctrl, K_scipy):
        assert np.linalg.norm(res.K - K_ref) <= 1e-8 * np.linalg.norm(K_ref)
    assert np.max(res.eigenvalue_errors) < 1e-10


@pytest.mark.parametrize("seed", range(6))
def test_multi_input_same_eigenvalues_as_place(seed):
    rng, A, B = random_plant(100 + seed, 6, 2)
    lams = random_targets(rng, 6)
    res = ea.assign(A, B, lams)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = ss.place_poles(A, B, lams)
    ev_ref = np.linalg.eigvals(A - B @ ref.gain_matrix)
    ev_ea = np.linalg.eigvals(res.closed_loop)
    key = lambda z: (round(z.real, 5), round(z.imag, 5))  # noqa: E731
    # same spectrum; place_poles itself is only good to ~1e-7 on some of these (its own
    # computed_poles show it), so the tight check is against the targets
    np.testing.assert_allclose(sorted(ev_ea, key=key), sorted(ev_ref, key=key), rtol=1e-6)
    np.testing.assert_allclose(sorted(ev_ea, key=key), sorted(lams, key=key), rtol=1e-10)
    assert np.isrealobj(res.K) and res.K.shape == (2, 6)
    # the conditioning choice is competitive with the KNV/Tits-Yang choice of place_poles
    Vp = ref.X / np.linalg.norm(ref.X, axis=0)
    assert res.condition <= 3.0 * np.linalg.cond(Vp)


def test_open_loop_eigenvalue_as_target():
    A = np.diag([-1.0, -2.0, 0.5])
    B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    res = ea.assign(A, B, [-1.0, -2.0, -3.0])
    assert np.max(res.eigenvalue_errors) < 1e-12
    assert res.subspace_dims.tolist() == [2, 2, 2]


def test_repeated_eigenvalue_up_to_m_times():
    rng, A, B = random_plant(7, 4, 2)
    res = ea.assign(A, B, [-2.0, -2.0, -3.0, -3.0])
    assert np.max(res.eigenvalue_errors) < 1e-8
    assert res.condition < 1e6
    assert np.linalg.matrix_rank(res.eigenvectors) == 4   # non-defective: independent vectors
    assert np.max(res.eigenvector_residuals) < 1e-10


# ------------------------------------------------------------------------------------------
# Hypothesis property tests
# ------------------------------------------------------------------------------------------

MAX_ERR = {"eig": 0.0, "exact": 0.0, "ls": 0.0}   # measured accuracies (printed at the end)

systems = st.tuples(st.integers(0, 2**32 - 1), st.integers(2, 8), st.integers(1, 3))


def assign_random_draw(A, B, lams, **kw):
    """``ea.assign`` on a random draw. Ill-conditioned draws warn by design (a test below checks
    the warning); the property tests' perturbation bounds cover them."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return ea.assign(A, B, lams, **kw)


@settings(max_examples=80, deadline=None)
@given(systems)
def test_property_eigenvalues_assigned(sys_):
    seed, n, m = sys_
    rng, A, B = random_plant(seed, n, m)
    lams = random_targets(rng, n)
    res = assign_random_draw(A, B, lams)
    assert np.isrealobj(res.K) and res.K.shape == (m, n)
    # always: within the first-order perturbation bound of the computed eigenvalues
    bound = perturbation_bound(res, A, B)
    assert np.all(res.eigenvalue_errors <= 1e3 * bound + 1e-13)
    assert np.max(res.eigenvector_residuals) <= 1e-9 * max(1.0, np.linalg.norm(res.closed_loop))
    # well-conditioned problems (most of them; single-input n=8 often is not): 1e-8 relative
    assume(np.max(bound) < 1e-11)
    assert np.max(res.eigenvalue_errors) < 1e-8
    MAX_ERR["eig"] = max(MAX_ERR["eig"], float(np.max(res.eigenvalue_errors)))


@settings(max_examples=80, deadline=None)
@given(systems, st.data())
def test_property_exact_entries(sys_, data):
    seed, n, m = sys_
    rng, A, B = random_plant(seed, n, m)
    lams = random_targets(rng, n)
    vectors, masks = [], []
    for lam in lams:
        s = data.draw(st.integers(0, min(m, n)))
        mk = np.zeros(n, dtype=bool)
        mk[rng.choice(n, size=s, replace=False)] = True
        vd = rng.normal(size=n) + (1j * rng.normal(size=n) if lam.imag else 0.0)
        vectors.append(vd)
        masks.append(mk)
    # conjugate partner: same data, conjugated (consistent input)
    for i, lam in enumerate(lams):
        if lam.imag < 0:
            vectors[i], masks[i] = np.conj(vectors[i - 1]), masks[i - 1].copy()
    try:
        res = assign_random_draw(A, B, lams, vectors=vectors, masks=masks)
    except ea.EAError as exc:
        # random specifications may make V singular; that must be the reported cause
        assert "linearly dependent" in str(exc)
        assume(False)
    for i in range(n):
        mk = masks[i]
        err = np.max(np.abs(res.eigenvectors[mk, i] - vectors[i][mk]), initial=0.0)
        assert err <= 1e-8 * max(1.0, np.max(np.abs(vectors[i][mk]), initial=0.0))
        assert res.exact[i]
        MAX_ERR["exact"] = max(MAX_ERR["exact"], float(err) / max(1.0, np.max(np.abs(vectors[i][mk]), initial=0.0)))
    assert np.isrealobj(res.K)
    assert np.all(res.eigenvalue_errors <= 1e3 * perturbation_bound(res, A, B) + 1e-13)


@settings(max_examples=60, deadline=None)
@given(systems, st.data())
def test_property_least_squares_residual_is_optimal(sys_, data):
    seed, n, m = sys_
    assume(m < n)
    rng, A, B = random_plant(seed, n, m)
    lams = random_targets(rng, n)
    i = data.draw(st.integers(0, n - 1))
    s = data.draw(st.integers(m + 1, n))
    mk = np.zeros(n, dtype=bool)
    mk[rng.choice(n, size=s, replace=False)] = True
    vd = rng.normal(size=n) + (1j * rng.normal(size=n) if lams[i].imag else 0.0)
    vectors = [None] * n
    masks = [None] * n
    vectors[i], masks[i] = vd, mk
    try:
        res = assign_random_draw(A, B, lams, vectors=vectors, masks=masks)
    except ea.EAError as exc:
        assert "linearly dependent" in str(exc)
        assume(False)
    # direct least squares in the achievable subspace, computed independently
    N = null_basis(A, B, lams[i])
    if lams[i].imag == 0:
        N = N.real
    z = np.linalg.lstsq(N[mk], vd[mk], rcond=None)[0]
    r_opt = np.linalg.norm(N[mk] @ z - vd[mk])
    assert res.residuals[i] == pytest.approx(r_opt, rel=1e-8, abs=1e-12)
    assert abs(np.linalg.norm(res.eigenvectors[mk, i] - vd[mk]) - res.residuals[i]) < 1e-12
    others = np.delete(res.residuals, [i] + ([int(np.argmin(np.abs(lams - np.conj(lams[i]))))]
                                             if lams[i].imag else []))
    assert np.all(others == 0.0)
    MAX_ERR["ls"] = max(MAX_ERR["ls"], abs(res.residuals[i] - r_opt) / max(r_opt, 1e-300))


def test_weighted_projection_matches_weighted_lstsq():
    rng, A, B = random_plant(11, 5, 2)
    lams = [-1.0, -2.0, -3.0, -4.0, -5.0]
    vd = rng.normal(size=5)
    w = np.array([1.0, 10.0, 0.1, 3.0, 1.0])
    res = ea.assign(A, B, lams, vectors=[vd, None, None, None, None],
                    weights=[w, None, None, None, None])
    N = null_basis(A, B, -1.0)
    z = np.linalg.lstsq(w[:, None] * N, w * vd, rcond=None)[0]
    np.testing.assert_allclose(res.eigenvectors[:, 0], N @ z, rtol=1e-9, atol=1e-12)
    assert res.residuals[0] == pytest.approx(np.linalg.norm(N @ z - vd), rel=1e-9)


def test_nan_marks_free_entries_and_matrix_layout():
    rng, A, B = random_plant(12, 4, 2)
    lams = [-1.0, -2.0, -3.0 + 1.0j, -3.0 - 1.0j]
    Vd = np.full((4, 4), np.nan, dtype=complex)
    Vd[[0, 3], 0] = [1.0, 0.0]
    Vd[[1, 2], 2] = [1.0, 0.5j]
    res = ea.assign(A, B, lams, vectors=Vd)
    assert abs(res.eigenvectors[0, 0] - 1.0) < 1e-12 and abs(res.eigenvectors[3, 0]) < 1e-12
    # derived conjugate for the partner of the pair
    np.testing.assert_allclose(res.eigenvectors[[1, 2], 3], [1.0, -0.5j], atol=1e-12)
    np.testing.assert_allclose(res.eigenvectors[:, 3], np.conj(res.eigenvectors[:, 2]))
    assert res.exact.all() and np.max(res.residuals) < 1e-12


# ------------------------------------------------------------------------------------------
# zero-output constraints and an aircraft-like decoupling example
# ------------------------------------------------------------------------------------------

def test_zero_output_component_exact():
    rng, A, B = random_plant(21, 6, 3)
    lams = random_targets(np.random.default_rng(3), 6)
    j = 2
    res = ea.assign(A, B, lams, zero_outputs=[[j]] + [None] * 5)
    assert abs(res.eigenvectors[j, 0]) / np.linalg.norm(res.eigenvectors[:, 0]) < 1e-10
    assert res.zero_output_exact[0] and res.zero_output_residuals[0] < 1e-10
    assert res.subspace_dims[0] == 2
    # same constraint as a matrix G (component j minus component j+1 of the mode is 0)
    G = np.zeros((1, 6))
    G[0, j], G[0, j + 1] = 1.0, -1.0
    res2 = ea.assign(A, B, lams, zero_outputs=[G] + [None] * 5)
    v = res2.eigenvectors[:, 0]
    assert abs(v[j] - v[j + 1]) < 1e-10 * np.linalg.norm(v)


def test_zero_output_infeasible_falls_back_to_least_squares():
    rng, A, B = random_plant(22, 5, 2)
    lams = [-1.0, -2.0, -3.0, -4.0, -5.0]
    res = ea.assign(A, B, lams, zero_outputs=[[0, 1, 2], None, None, None, None])
    assert not res.zero_output_exact[0]
    # least-squares optimum: smallest singular value of G N over the orthonormal subspace
    N = np.linalg.qr(null_basis(A, B, -1.0).real)[0]
    s_min = np.linalg.svd(N[[0, 1, 2]], compute_uv=False)[-1]
    assert res.zero_output_residuals[0] == pytest.approx(s_min, rel=1e-8)
    assert "LS" in res.summary()


def test_lateral_decoupling_example():
    """Dutch roll free of roll rate and bank; roll and spiral modes free of sideslip.

    Mode-decoupling goals in the style of Andry, Shapiro & Chung (1983), within what m = 2
    inputs allow (2 exact conditions per eigenvector): the Dutch roll has p = phi = 0 (one
    condition really, since phi' = p forces p = lambda phi), roll subsidence and spiral have
    beta = 0 with phi = 1 as normalisation.
    """
    A, B = lateral_plant()
    dr = complex(-1.2, 1.5)
    lams = [dr, dr.conjugate(), -3.0, -0.1]
    vectors = [None, None, [0.0, np.nan, np.nan, 1.0], [0.0, np.nan, np.nan, 1.0]]
    res = ea.assign(A, B, lams, vectors=vectors,
                    zero_outputs=[[1, 3], None, None, None])
    assert np.max(res.eigenvalue_errors) < 1e-12
    assert res.exact.all() and res.zero_output_exact.all()
    V = res.eigenvectors
    assert np.max(np.abs(V[[1, 3], 0])) < 1e-12 and np.max(np.abs(V[[1, 3], 1])) < 1e-12
    assert res.subspace_dims.tolist() == [1, 1, 2, 2]
    for j in (2, 3):
        assert abs(V[0, j]) < 1e-12 and abs(V[3, j] - 1.0) < 1e-12
    # roll mode: the dynamics force p = lambda * phi
    assert V[1, 2] == pytest.approx(-3.0 * V[3, 2], rel=1e-10)
    # three sideslip/bank conditions on a 2-D subspace cannot all hold: least squares, reported
    over = ea.assign(A, B, lams, zero_outputs=[[1, 3], None, None, None],
                     vectors=[None, None, [0.0, 1.0, 0.0, np.nan], vectors[3]])
    assert not over.exact[2] and over.residuals[2] > 1e-6
    # physical check: a Dutch roll initial condition never shows up in bank angle or roll rate
    x0 = V[:, 0].real
    for t in (0.5, 1.0, 3.0, 10.0):
        x = sla.expm(res.closed_loop * t) @ x0
        assert np.max(np.abs(x[[1, 3]])) < 1e-10 * np.linalg.norm(x0)
    assert np.isrealobj(res.K) and res.K.shape == (2, 4)
    assert np.all(np.linalg.eigvals(res.closed_loop).real < 0)
    text = res.summary()
    assert "cond(V)" in text and "-1.2+1.5j" in text


# ------------------------------------------------------------------------------------------
# output feedback and partial assignment
# ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("seed", range(5))
def test_output_feedback_places_p_eigenvalues(seed):
    rng, A, B = random_plant(300 + seed, 6, 2)
    C = rng.normal(size=(3, 6))
    lams = [-1.0, -2.0 + 1.0j, -2.0 - 1.0j]
    res = ea.assign(A, B, lams, C=C)
    assert res.K.shape == (2, 3) and np.isrealobj(res.K)
    np.testing.assert_allclose(res.closed_loop, A - B @ res.K @ C)
    assert np.max(res.eigenvalue_errors) < 1e-8
    assert res.unassigned.size == 3
    allev = np.concatenate([res.eigenvalues, res.unassigned])
    ref = np.linalg.eigvals(res.closed_loop)
    key = lambda z: (round(z.real, 8), round(z.imag, 8))  # noqa: E731
    np.testing.assert_allclose(sorted(allev, key=key), sorted(ref, key=key), atol=1e-10)
    # fewer than p: minimum-norm gain, still exact
    res2 = ea.assign(A, B, [-1.0, -2.0], C=C)
    assert np.max(res2.eigenvalue_errors) < 1e-8 and res2.unassigned.size == 4


def test_partial_state_feedback_minimum_norm():
    rng, A, B = random_plant(31, 5, 2)
    res = ea.assign(A, B, [-1.0, -2.0])
    assert res.unassigned.size == 3 and np.max(res.eigenvalue_errors) < 1e-10
    # K V = W holds with the minimum-norm K: rows of K lie in the span of the real columns of V
    Vr = res.eigenvectors.real
    P = Vr @ np.linalg.pinv(Vr)
    np.testing.assert_allclose(res.K @ P, res.K, atol=1e-10)


def test_ill_conditioned_single_input_is_solved_and_warned():
    """K is unique for m = 1; a huge cond(V) is reported (and warned about), not an error."""
    rng, A, B = random_plant(27, 8, 1)          # found by Hypothesis: cond(V) ~ 6e10
    lams = random_targets(rng, 8)
    with pytest.warns(RuntimeWarning, match="ill-conditioned"):
        res = ea.assign(A, B, lams)
    assert res.condition > 1e8
    K_ref = np.asarray(control.place(A, B, lams))
    assert np.linalg.norm(res.K - K_ref) <= 1e-5 * np.linalg.norm(K_ref)
    # no less accurate than control.place on the same (intrinsically sensitive) problem
    ev_ref = np.linalg.eigvals(A - B @ K_ref)
    err_ref = np.max(np.min(np.abs(ev_ref[:, None] - lams[None, :]), axis=0) / np.abs(lams))
    assert np.max(res.eigenvalue_errors) <= 2.0 * err_ref


def test_doctests():
    failed, attempted = doctest.testmod(ea, optionflags=doctest.ELLIPSIS)[:2]
    assert attempted > 0 and failed == 0


# ------------------------------------------------------------------------------------------
# errors
# ------------------------------------------------------------------------------------------

A3 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -2.0, -3.0]])
B3 = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])


@pytest.mark.parametrize("kwargs, pattern", [
    (dict(eigenvalues=[-1.0, -2.0 + 1j, -3.0]), "no conjugate"),
    (dict(eigenvalues=[-1.0, -2.0, -3.0, -4.0]), "only n=3 states"),
    (dict(eigenvalues=[-1.0, -2.0, -3.0], C=np.eye(2, 3)), r"rank\(C\)=2"),
    (dict(eigenvalues=[-1.0, -1.0, -1.0]), "requested 3 times"),
    (dict(eigenvalues=[]), "no eigenvalues"),
    (dict(eigenvalues=[np.nan, -1.0]), "NaN or inf"),
    (dict(B=np.ones((2, 2)), eigenvalues=[-1.0]), "B has 2 rows"),
    (dict(C=np.ones((2, 4)), eigenvalues=[-1.0]), "C has 4 columns"),
    (dict(A=np.ones((3, 2)), eigenvalues=[-1.0]), "square"),
    (dict(A=np.array([[np.inf, 0, 0], [0, 0, 1], [0, 0, 0]]), eigenvalues=[-1.0]),
     "A contains NaN or inf"),
    (dict(B=np.zeros((3, 2)), eigenvalues=[-1.0]), "B is zero"),
    (dict(eigenvalues=[-1.0, -2.0], vectors=[[1.0, 0.0], None]), "2 entries but the plant"),
    (dict(eigenvalues=[-1.0, -2.0], vectors=[[1.0, 0.0, 0.0]]), "1 entries but 2 eigenvalues"),
    (dict(eigenvalues=[-1.0], vectors=[[1.0j, 0.0, 0.0]]), "complex but eigenvalue -1 is real"),
    (dict(eigenvalues=[-1.0], masks=[[True, False, False]]), "masks given without vectors"),
    (dict(eigenvalues=[-1.0], vectors=[[1.0, 0.0, 0.0]], masks=[[1.0, 0.0, 0.0]]),
     "boolean array"),
    (dict(eigenvalues=[-1 + 1j, -1 - 1j], vectors=[[1.0, 1j, np.nan], [1.0, 1j, np.nan]]),
     "not complex conjugates"),
    (dict(eigenvalues=[-1 + 1j, -1 - 1j], vectors=[[1.0, 1j, np.nan], [1.0, np.nan, -1j]]),
     "different entries"),
    (dict(eigenvalues=[-1 + 1j, -1 - 1j], zero_outputs=[[0], [1]]), "not conjugate constraints"),
    (dict(eigenvalues=[-1.0], zero_outputs=[[5]]), "out of range"),
    (dict(eigenvalues=[-1.0], zero_outputs=[np.ones((1, 2))]), "r x n matrix"),
    (dict(eigenvalues=[-1.0], vectors=[[1.0, 0, 0]], weights=[[-1.0, 1.0, 1.0]]),
     "non-negative"),
])
def test_errors(kwargs, pattern):
    args = dict(A=A3, B=B3)
    args.update(kwargs)
    with pytest.raises(ea.EAError, match=pattern) as info:
        ea.assign(**args)
    msg = str(info.value)
    assert "\n" not in msg
    # the error types are the project's user-facing ones
    assert isinstance(info.value, ValueError)
    from b1ctrl.errors import B1ctrlError, InputError
    assert isinstance(info.value, (B1ctrlError, InputError))


def test_error_uncontrollable_eigenvalue():
    A = np.diag([-1.0, 2.0, 3.0])
    B = np.array([[0.0], [1.0], [1.0]])       # mode -1 is uncontrollable
    with pytest.raises(ea.EAError, match="uncontrollable mode"):
        ea.assign(A, B, [-1.0])
    # assigning all n is impossible: V singular, message names the uncontrollable mode
    with pytest.raises(ea.EAError, match=r"not controllable \(uncontrollable mode\(s\) -1\)"):
        ea.assign(A, B, [-4.0, -5.0, -6.0])
    # fewer than n, leaving the uncontrollable mode alone, works
    res = ea.assign(A, B, [-4.0, -5.0])
    assert np.max(res.eigenvalue_errors) < 1e-10
    assert np.min(np.abs(res.unassigned + 1.0)) < 1e-10


def test_error_singular_eigenvectors():
    A = np.array([[0.0, 1.0], [2.0, -1.0]])
    B = np.eye(2)                              # every vector is achievable
    with pytest.raises(ea.EAError, match="linearly dependent"):
        ea.assign(A, B, [-1.0, -2.0], vectors=[[1.0, 1.0], [2.0, 2.0]])


def test_error_underspecified_min_norm_vector_parallel_to_conjugate():
    A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -2.0, -3.0]])
    lam = complex(-1.4, 4.9)
    with pytest.raises(ea.EAError, match="minimum-norm vector"):
        ea.assign(A, np.eye(3), [lam, lam.conjugate(), -2.4],
                  vectors=[[np.nan, 0.24 + 0.45j, np.nan], None, None])


def test_error_output_feedback_singular_CV():
    A = np.diag([-1.0, -2.0, -3.0]) + np.diag([1.0, 1.0], 1)
    B = np.eye(3)[:, :2]
    C = np.array([[0.0, 0.0, 1.0]])
    # requested eigenvector has no component in the measured state
    with pytest.raises(ea.EAError, match="C V is singular"):
        ea.assign(A, B, [-5.0], C=C, zero_outputs=[[2]])


def test_report_measured_accuracy():
    """Runs last in this file: the maxima found by the property tests are within the bounds they assert
    case by case (a value above them would mean a case slipped through), printed with pytest -s."""
    assert 0.0 <= MAX_ERR["eig"] < 1e-8
    assert 0.0 <= MAX_ERR["exact"] <= 1e-8  # relative to max(1, max |requested entry|), as asserted per case
    assert 0.0 <= MAX_ERR["ls"] < 1e-8
    print(f"\nEA measured: max eigenvalue rel. error (well-conditioned) {MAX_ERR['eig']:.2e}, "
          f"max exact-entry error {MAX_ERR['exact']:.2e}, "
          f"max rel. deviation from lstsq optimum {MAX_ERR['ls']:.2e}")
