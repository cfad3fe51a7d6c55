"""Eigenstructure assignment (EA): place closed-loop eigenvalues *and* shape their eigenvectors.

python-control offers pole placement (:func:`control.place`), which fixes the eigenvalues only;
for a multi-input plant the remaining freedom in the gain is spent by an internal criterion the
user cannot steer. Eigenstructure assignment spends that freedom on the eigenvectors, which is
what a flight-control engineer wants for mode decoupling ("the Dutch roll must not show up in
bank angle", "the pitch-rate component of this mode is zero").

Method
------
The achievable-subspace method of Moore (1976) and Andry, Shapiro & Chung (1983):

* B. C. Moore, "On the flexibility offered by state feedback in multivariable systems beyond
  closed loop eigenvalue assignment", IEEE Trans. Automatic Control 21(5):689-692, 1976.
* A. N. Andry, E. Y. Shapiro, J. C. Chung, "Eigenstructure assignment for linear systems",
  IEEE Trans. Aerospace and Electronic Systems 19(5):711-729, 1983.

For the closed loop ``A - B K C`` (``u = -K y``, ``y = C x``) a pair ``(lambda_i, v_i)`` is an
eigenpair iff ``(lambda_i I - A) v_i + B w_i = 0`` with ``w_i = K C v_i``. Hence every eigenvector
lies in the *achievable subspace* ``span(N_i)`` where ``[N_i; M_i]`` spans the null space of
``[lambda_i I - A, B]``; its dimension is ``rank(B) = m`` when ``lambda_i`` is a controllable
value (PBH test), whether or not ``lambda_i`` is also an eigenvalue of ``A``. Each eigenvector
is then chosen in that subspace:

* **specified entries** (``vectors``/``masks``): least-squares projection
  ``min_z || S_i D_i (N_i z - v_d) ||`` (``D_i`` selects the specified rows, ``S_i`` the optional
  ``weights``); exact when the number of specified entries does not exceed the subspace
  dimension (rank permitting), the minimum-norm exact solution when it is smaller;
* **zero-output constraints** (``zero_outputs``: ``G_i v_i = 0``): imposed exactly by restricting
  ``z`` to the null space of ``G_i N_i`` when that null space is non-trivial, otherwise appended
  to the least-squares problem (and reported in ``zero_output_exact``);
* **nothing specified**: a well-conditioned choice. The free vectors are chosen one at a time as
  the unit vector of their (admissible) subspace that is most orthogonal to the span of all
  other assigned eigenvectors, and the sweep is repeated while ``cond(V)`` decreases. This is the
  rank-one-update idea of Kautsky, Nichols & Van Dooren (1985, Int. J. Control 41:1129,
  "method 0/1"), simplified; it is a heuristic, not a guaranteed optimum.

A complex pair is handled through the real columns ``[Re v, Im v]`` and ``[Re w, Im w]`` (the
conjugate eigenvalue gets the conjugate vector automatically), so that the gain solving
``K C V = W`` is real: ``K = W V^{-1}`` for full state feedback with ``k = n`` eigenvalues, and the
minimum-norm solution ``K = W (C V)^+`` for ``k < n`` (state feedback) or output feedback
(``k <= rank(C)``); ``K C V = W`` still holds exactly, so the requested pairs are eigenpairs and
the other ``n - k`` closed-loop eigenvalues are reported in ``unassigned``.

Example
-------
>>> import numpy as np
>>> from b1ctrl import ea
>>> A = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, -2.0, -3.0]])
>>> B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
>>> res = ea.assign(A, B, [-1.0, -2.0, -3.0],
...                 vectors=[[1.0, np.nan, 0.0], None, None])   # NaN = free entry
>>> bool(np.allclose(res.eigenvalues, [-1.0, -2.0, -3.0]))
True
>>> v = res.eigenvectors[:, 0]
>>> bool(abs(v[0] - 1.0) < 1e-12 and abs(v[2]) < 1e-12)
True
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from b1ctrl.errors import InputError

__all__ = ["assign", "AssignmentResult", "EAError", "achievable_subspace"]

# Relative tolerance below which a singular value counts as zero (rank decisions: PBH test,
# subspace dimensions). Generous compared to eps because the data are usually aircraft
# derivatives with a handful of significant digits.
_RANK_RTOL = 1e-10
# Two requested eigenvalues closer than this (relative) are a conjugate pair / a repeated value.
_EIG_RTOL = 1e-8
# Specified entries count as "matched exactly" below this relative residual.
_EXACT_RTOL = 1e-9
# Eigenvector matrices with a smaller reciprocal condition number (times n) are treated as
# singular: only numerically exact dependence is an error; merely ill-conditioned problems (a
# single-input n = 8 placement easily has cond(V) ~ 1e10) are solved, reported and warned about.
_SINGULAR_RCOND = 10.0 * np.finfo(float).eps
# Above this relative eigenvalue error a RuntimeWarning is issued.
_WARN_EIG_ERR = 1e-6


class EAError(InputError):
    """An eigenstructure-assignment problem that cannot be solved as posed.

    Raised for a set of eigenvalues not closed under conjugation, too many eigenvalues, an
    uncontrollable eigenvalue, linearly dependent eigenvectors, inconsistent conjugate data,
    shape mismatches and non-finite input. It is a :class:`b1ctrl.errors.InputError` (hence a
    ``B1ctrlError`` and a ``ValueError``); the message is one line naming the cause and the fix.
    """


@dataclass
class AssignmentResult:
    """Outcome of :func:`assign`: the gain and what it achieves.

    All per-eigenvalue arrays are ordered like the requested ``eigenvalues``.

    Attributes
    ----------
    K : ndarray, shape (m, p)
        Real gain, control law ``u = -K y`` (``y = x`` for state feedback).
    eigenvalues : ndarray, shape (k,)
        Achieved closed-loop eigenvalues (``numpy.linalg.eigvals`` of ``closed_loop``) matched
        one-to-one to the requested ones (minimum total distance).
    eigenvectors : ndarray, shape (n, k)
        The assigned eigenvectors (exact closed-loop eigenvectors up to rounding, see
        ``eigenvector_residuals``). Vectors with specified entries keep the scale fixed by those
        entries; free vectors have unit norm with their largest entry real positive.
    residuals : ndarray, shape (k,)
        ``|| v[mask] - v_desired[mask] ||_2`` (unweighted), 0 where nothing is specified.
    condition : float
        2-norm condition number of the assigned eigenvector matrix with unit-norm columns
        (``sigma_max / sigma_min``; for ``k < n`` the rectangular condition number).
    gain_norm : float
        ``||K||_2``.
    eigenvalue_errors : ndarray, shape (k,)
        ``|lambda_achieved - lambda_target| / |lambda_target|`` (absolute error if the target is 0).
    unassigned : ndarray, shape (n - k,)
        The closed-loop eigenvalues not requested (sorted by real part).
    closed_loop : ndarray, shape (n, n)
        ``A - B K C``.
    exact : ndarray of bool, shape (k,)
        Whether the specified entries were matched (relative residual below 1e-9); generically
        true iff the number of specified entries does not exceed the admissible subspace
        dimension. True where nothing is specified.
    targets : ndarray, shape (k,)
        The requested eigenvalues as used (conjugate pairs made exactly conjugate, tiny
        imaginary parts of real values removed).
    eigenvector_residuals : ndarray, shape (k,)
        ``|| (A - B K C) v - lambda v ||_2`` for the unit-norm assigned vector ``v``.
    zero_output_residuals : ndarray, shape (k,)
        ``|| G_i v_i || / || v_i ||`` for the zero-output constraints, 0 where none are given.
    zero_output_exact : ndarray of bool, shape (k,)
        Whether the zero-output constraints were imposed exactly (feasible) or only in the
        least-squares sense.
    subspace_dims : ndarray of int, shape (k,)
        Dimension of the achievable subspace of each eigenvalue (after exact zero-output
        constraints).
    """

    K: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray
    residuals: np.ndarray
    condition: float
    gain_norm: float
    eigenvalue_errors: np.ndarray
    unassigned: np.ndarray
    closed_loop: np.ndarray
    exact: np.ndarray
    targets: np.ndarray = field(default_factory=lambda: np.empty(0, complex))
    eigenvector_residuals: np.ndarray = field(default_factory=lambda: np.empty(0))
    zero_output_residuals: np.ndarray = field(default_factory=lambda: np.empty(0))
    zero_output_exact: np.ndarray = field(default_factory=lambda: np.empty(0, bool))
    subspace_dims: np.ndarray = field(default_factory=lambda: np.empty(0, int))

    def summary(self) -> str:
        """Readable multi-line report of gain, eigenvalues and eigenvector matching.

        Returns
        -------
        str
        """
        m, p = self.K.shape
        lines = [
            f"Eigenstructure assignment: n={self.closed_loop.shape[0]}, m={m}, p={p}, "
            f"k={self.targets.size} assigned",
            f"  ||K||_2 = {self.gain_norm:.4g}   cond(V) = {self.condition:.4g}   "
            f"max eigenvalue error = {np.max(self.eigenvalue_errors, initial=0.0):.2e}",
            "  #  target                achieved              rel.err   dim  vec.resid  exact"
            "  zero-out",
        ]
        for i, (lt, la) in enumerate(zip(self.targets, self.eigenvalues)):
            zo = "-" if self.zero_output_residuals[i] == 0 and self.zero_output_exact[i] else (
                f"{self.zero_output_residuals[i]:.1e}{'' if self.zero_output_exact[i] else ' LS'}")
            lines.append(
                f"  {i:<2d} {_fmt(lt):<21s} {_fmt(la):<21s} {self.eigenvalue_errors[i]:8.1e}  "
                f"{self.subspace_dims[i]:3d}  {self.residuals[i]:9.2e}  "
                f"{'yes' if self.exact[i] else 'no ':5s}  {zo}")
        if self.unassigned.size:
            lines.append("  unassigned: " + ", ".join(_fmt(x) for x in self.unassigned))
        return "\n".join(lines)


def _fmt(z: complex) -> str:
    z = complex(z)
    if z.imag == 0.0:
        return f"{z.real:.6g}"
    return f"{z.real:.6g}{z.imag:+.6g}j"


def _fail(msg: str) -> None:
    raise EAError(msg)


# ----------------------------------------------------------------------------------------------
# argument checking
# ----------------------------------------------------------------------------------------------

def _real_matrix(X, name: str) -> np.ndarray:
    try:
        X = np.asarray(X)
    except Exception as exc:  # ragged nested lists etc.
        raise EAError(f"{name} is not a numeric array ({exc}); pass a 2-D array") from None
    if X.dtype.kind not in "biuf":
        if X.dtype.kind == "c":
            if np.any(X.imag != 0):
                _fail(f"{name} is complex; eigenstructure assignment needs a real plant")
            X = X.real
        else:
            _fail(f"{name} has dtype {X.dtype}; pass a real numeric array")
    X = X.astype(float)
    if X.ndim != 2:
        _fail(f"{name} must be 2-D, got shape {X.shape}")
    if X.size == 0:
        _fail(f"{name} is empty (shape {X.shape})")
    if not np.all(np.isfinite(X)):
        _fail(f"{name} contains NaN or inf; pass finite values")
    return X


def _per_eigen_list(obj, k: int, name: str) -> list:
    if obj is None:
        return [None] * k
    if isinstance(obj, np.ndarray) and obj.ndim == 2 and name in ("vectors", "masks", "weights"):
        # a (n, k) array with one column per eigenvalue, the natural layout of an eigenvector
        # matrix
        obj = [obj[:, j] for j in range(obj.shape[1])]
    obj = list(obj)
    if len(obj) != k:
        _fail(f"{name} has {len(obj)} entries but {k} eigenvalues were given; pass one entry "
              f"(or None) per eigenvalue")
    return obj


def _is_real_target(lam: complex) -> bool:
    return abs(lam.imag) <= _EIG_RTOL * max(1.0, abs(lam))


def _pair_up(lams: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Snap eigenvalues to an exactly conjugate-closed set; return (snapped, partner index).

    ``partner[i] == -1`` for real values, else the index of the conjugate.
    """
    k = lams.size
    out = lams.astype(complex).copy()
    partner = np.full(k, -1, dtype=int)
    used = np.zeros(k, dtype=bool)
    for i in range(k):
        if used[i]:
            continue
        used[i] = True
        if _is_real_target(out[i]):
            out[i] = out[i].real
            continue
        cand = [j for j in range(k) if not used[j]
                and abs(out[j] - np.conj(out[i])) <= _EIG_RTOL * max(1.0, abs(out[i]))]
        if not cand:
            _fail(f"eigenvalue {_fmt(out[i])} has no conjugate in the requested set; add "
                  f"{_fmt(np.conj(out[i]))} (the closed loop of a real plant is real)")
        j = min(cand, key=lambda jj: abs(out[jj] - np.conj(out[i])))
        used[j] = True
        out[j] = np.conj(out[i])
        partner[i], partner[j] = j, i
    return out, partner


# ----------------------------------------------------------------------------------------------
# linear algebra building blocks
# ----------------------------------------------------------------------------------------------

def achievable_subspace(A, B, lam):
    """Orthonormal basis of the eigenvectors achievable for ``lam`` and the matching inputs.

    Null space of ``[lam I - A, B]`` (Moore 1976): every closed-loop eigenvector ``v`` of
    ``A - B K C`` for ``lam`` satisfies ``v = Q y`` and ``K C v = W y`` for some ``y``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    lam : complex

    Returns
    -------
    Q : ndarray, shape (n, d)
        Orthonormal basis of the achievable subspace (real if ``lam`` is real).
    W : ndarray, shape (m, d)
        ``K C (Q y) = W y`` is the condition on the gain.
    pbh_margin : float
        ``sigma_n([lam I - A, B]) / ||[A, B]||``; 0 (up to rounding) for an uncontrollable value.

    Example
    -------
    >>> import numpy as np
    >>> A = np.array([[0.0, 1.0], [-2.0, -3.0]]); B = np.array([[0.0], [1.0]])
    >>> Q, W, margin = achievable_subspace(A, B, -5.0)
    >>> Q.shape, bool(margin > 0.1)
    ((2, 1), True)
    >>> v, w = Q[:, 0], W[:, 0]
    >>> bool(np.allclose((-5.0 * np.eye(2) - A) @ v + B @ w, 0.0))
    True
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    n, m = B.shape
    real = complex(lam).imag == 0.0
    lam = complex(lam).real if real else complex(lam)
    S = np.hstack([lam * np.eye(n) - A, B])
    # full SVD: the trailing right singular vectors span the null space
    _, s, Vh = np.linalg.svd(S)
    scale = max(np.linalg.norm(np.hstack([A, B]), 2) + abs(lam), 1e-300)
    rank = int(np.sum(s > _RANK_RTOL * scale))
    pbh_margin = float(s[n - 1] / scale)
    Z = Vh[rank:].conj().T                         # (n+m, d0) orthonormal null-space basis
    N, M = Z[:n], Z[n:]
    # re-base on an orthonormal basis of span(N) so that ||v|| = ||y||; columns of Z with
    # N z = 0 (only when rank(B) < m) carry no eigenvector and are dropped.
    U, sn, Wh = np.linalg.svd(N, full_matrices=False)
    r = int(np.sum(sn > _RANK_RTOL * max(sn.max(initial=0.0), 1e-300)))
    Q = U[:, :r]
    T = Wh[:r].conj().T / sn[:r]                   # N T = Q
    W = M @ T
    if real:
        Q, W = Q.real, W.real
    return Q, W, pbh_margin


def _null(X: np.ndarray, rtol: float = _RANK_RTOL) -> np.ndarray:
    """Orthonormal null-space basis of X (columns)."""
    if X.shape[0] == 0:
        return np.eye(X.shape[1], dtype=X.dtype)
    _, s, Vh = np.linalg.svd(X)
    scale = max(s.max(initial=0.0), 1e-300)
    rank = int(np.sum(s > rtol * scale)) if s.max(initial=0.0) > 0 else 0
    return Vh[rank:].conj().T


def _unit_columns(V: np.ndarray) -> np.ndarray:
    return V / np.linalg.norm(V, axis=0, keepdims=True)


def _cond(V: np.ndarray) -> float:
    s = np.linalg.svd(_unit_columns(V), compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def _canonical_scale(v: np.ndarray, real: bool):
    """Factor c making c*v unit-norm with its largest-magnitude entry real positive."""
    j = int(np.argmax(np.abs(v)))
    c = np.conj(v[j]) / abs(v[j]) / np.linalg.norm(v)
    return float(np.sign(c.real)) / np.linalg.norm(v) if real else c


def _parse_vector(vec, mask, n: int, i: int, lam: complex):
    """Return (v_d, mask) with free entries zeroed, or None if nothing is specified."""
    if vec is None:
        if mask is not None and np.any(np.asarray(mask, dtype=bool)):
            _fail(f"masks[{i}] marks specified entries but vectors[{i}] is None; give the "
                  f"desired values")
        return None
    try:
        vd = np.asarray(vec, dtype=complex).reshape(-1)
    except (TypeError, ValueError):
        raise EAError(f"vectors[{i}] is not numeric; pass a length-{n} array (NaN = free)") \
            from None
    if vd.size != n:
        _fail(f"vectors[{i}] has {vd.size} entries but the plant has n={n} states")
    if mask is None:
        mk = ~(np.isnan(vd.real) | np.isnan(vd.imag))
    else:
        mk = np.asarray(mask)
        if mk.dtype.kind not in "biu" or mk.reshape(-1).size != n:
            _fail(f"masks[{i}] must be a boolean array of length n={n}, got dtype {mk.dtype} "
                  f"and {mk.size} entries")
        mk = mk.reshape(-1).astype(bool)
    if not np.all(np.isfinite(vd[mk])):
        _fail(f"vectors[{i}] has NaN or inf in specified entries; give finite values or mark "
              f"them free")
    if not np.any(mk):
        return None
    if _is_real_target(lam) and np.any(np.abs(vd[mk].imag) > 0):
        _fail(f"vectors[{i}] is complex but eigenvalue {_fmt(lam)} is real (its eigenvector is "
              f"real); give real desired entries")
    vd = np.where(mk, vd, 0.0)
    return vd, mk


def _parse_zero_outputs(zo, n: int, i: int):
    """Return the constraint matrix G (r x n) of ``G v = 0`` or None."""
    if zo is None:
        return None
    try:
        arr = np.asarray(zo)
    except Exception:
        raise EAError(f"zero_outputs[{i}] is neither a matrix nor a list of state indices") \
            from None
    if arr.size == 0:
        return None
    if arr.ndim == 1 and arr.dtype.kind in "iu":
        # state indices: rows of the identity
        if np.any(arr < 0) or np.any(arr >= n):
            _fail(f"zero_outputs[{i}] has state index out of range 0..{n - 1}: {arr.tolist()}")
        if np.unique(arr).size != arr.size:
            _fail(f"zero_outputs[{i}] repeats a state index: {arr.tolist()}")
        return np.eye(n)[arr]
    if arr.dtype.kind not in "fc" and arr.dtype.kind not in "b":
        _fail(f"zero_outputs[{i}] has dtype {arr.dtype}; pass state indices (int) or a matrix G")
    if arr.ndim == 1:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != n:
        _fail(f"zero_outputs[{i}] must be an r x n matrix (n={n}) or a list of state indices, "
              f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        _fail(f"zero_outputs[{i}] contains NaN or inf")
    arr = arr.astype(complex) if arr.dtype.kind == "c" else arr.astype(float)
    return arr


def _parse_weights(wt, n: int, i: int):
    if wt is None:
        return None
    try:
        w = np.asarray(wt, dtype=float)
    except (TypeError, ValueError):
        raise EAError(f"weights[{i}] is not numeric; pass a length-{n} array") from None
    if w.ndim == 0:
        w = np.full(n, float(w))
    w = w.reshape(-1)
    if w.size != n:
        _fail(f"weights[{i}] has {w.size} entries but the plant has n={n} states")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        _fail(f"weights[{i}] must be finite and non-negative")
    return w


def _conj_pair(di, dj, i: int, j: int, name: str):
    """Derive the conjugate partner's desired vector, or check the two given ones agree."""
    if di is None and dj is None:
        return None, None
    if dj is None:
        return di, (np.conj(di[0]), di[1].copy())
    if di is None:
        return (np.conj(dj[0]), dj[1].copy()), dj
    if not np.array_equal(di[1], dj[1]):
        _fail(f"{name}[{i}] and {name}[{j}] belong to conjugate eigenvalues but specify different "
              f"entries; give one of them only (the conjugate is derived)")
    tol = 1e-8 * max(1.0, float(np.max(np.abs(di[0]))))
    if np.max(np.abs(di[0] - np.conj(dj[0]))) > tol:
        _fail(f"{name}[{i}] and {name}[{j}] belong to conjugate eigenvalues but are not complex "
              f"conjugates; give one of them only (the conjugate is derived)")
    return di, (np.conj(di[0]), di[1].copy())


def _conj_pair_G(Gi, Gj, i: int, j: int):
    """Same for zero-output constraints: the row spaces of G_i and conj(G_j) must agree."""
    if Gi is None and Gj is None:
        return None, None
    if Gj is None:
        return Gi, np.conj(Gi)
    if Gi is None:
        return np.conj(Gj), Gj
    ri = np.linalg.matrix_rank(Gi)
    rj = np.linalg.matrix_rank(Gj)
    rb = np.linalg.matrix_rank(np.vstack([Gi, np.conj(Gj)]))
    if not ri == rj == rb:
        _fail(f"zero_outputs[{i}] and zero_outputs[{j}] belong to conjugate eigenvalues but are "
              f"not conjugate constraints; give one of them only (the conjugate is derived)")
    return Gi, np.conj(Gi)


def _store(V, Wc, i: int, j: int, v, w) -> None:
    """Set eigenvector/input column i and, for a pair, its conjugate column j."""
    V[:, i] = v
    Wc[:, i] = w
    if j != -1:
        V[:, j] = np.conj(v)
        Wc[:, j] = np.conj(w)


def _most_orthogonal(Q: np.ndarray, O: np.ndarray, real: bool) -> np.ndarray:
    """Unit coefficient y minimising the component of Q y in span(O) (KNV-style update)."""
    if O.shape[1] == 0:
        return np.eye(Q.shape[1])[:, 0]
    U, s, _ = np.linalg.svd(_unit_columns(O), full_matrices=False)
    U = U[:, s > 1e-12 * s[0]]
    P = U.conj().T @ Q
    H = P.conj().T @ P
    if real:
        H = H.real          # y real: y^T H y = y^T Re(H) y
    _, vecs = np.linalg.eigh(H)
    return vecs[:, 0]


def _condition_free(V, Wc, free, partner, Qs, Ws, sweeps: int) -> None:
    """Choose the free eigenvectors to reduce cond(V): greedy pass, then improvement sweeps."""
    k = V.shape[1]
    members = lambda i: {i} if partner[i] == -1 else {i, int(partner[i])}  # noqa: E731
    free_cols = set().union(*(members(i) for i in free))
    set_cols = [c for c in range(k) if c not in free_cols]

    def update(i, allowed):
        Q = Qs[i]
        if Q.shape[1] == 1:
            y = np.ones(1)
        else:
            others = [c for c in allowed if c not in members(i)]
            y = _most_orthogonal(Q, V[:, others], partner[i] == -1)
        _store(V, Wc, i, partner[i], Q @ y, Ws[i] @ y)

    # greedy pass: each free vector most orthogonal to those already fixed
    done = list(set_cols)
    for i in free:
        update(i, done)
        done += sorted(members(i))
    best = _cond(V)
    best_V, best_W = V.copy(), Wc.copy()
    for _ in range(max(int(sweeps), 0)):
        for i in free:
            update(i, range(k))
        c = _cond(V)
        if c < best * (1.0 - 1e-4):
            best, best_V, best_W = c, V.copy(), Wc.copy()
        else:
            break
    V[...] = best_V
    Wc[...] = best_W
    _polish(V, Wc, free, partner, Qs, Ws)


def _polish(V, Wc, free, partner, Qs, Ws) -> None:
    """Local smooth minimisation of ||V^+||_F^2 (unit columns) over the free coefficients.

    The orthogonality sweep ignores that a complex pair contributes both v and conj(v); this
    polish (BFGS, analytic gradient) captures that coupling. ``||V^+||_F^2 = sum 1/s_i^2``
    is a smooth surrogate of cond(V) for unit-norm columns; the result is kept only if the 2-norm
    condition number decreases.
    """
    from scipy.optimize import minimize

    opt = [i for i in free if Qs[i].shape[1] > 1]
    if not opt:
        return
    sizes = [Qs[i].shape[1] * (1 if partner[i] == -1 else 2) for i in opt]
    offs = np.concatenate([[0], np.cumsum(sizes)])

    def coeff(x, t):
        i, seg = opt[t], x[offs[t]:offs[t + 1]]
        d = Qs[i].shape[1]
        return seg if partner[i] == -1 else seg[:d] + 1j * seg[d:]

    def build(x):
        Vt = V.copy()
        for t, i in enumerate(opt):
            v = Qs[i] @ coeff(x, t)
            Vt[:, i] = v
            if partner[i] != -1:
                Vt[:, partner[i]] = np.conj(v)
        return Vt

    def f(x):
        # f = tr((X^H X)^-1) = ||X^+||_F^2, X = V with unit columns; analytic gradient:
        # df = Re tr(E^H dX), E = -2 X G^-2, G = X^H X; dx_j = (dv_j - x_j Re(x_j^H dv_j))/|v_j|,
        # and a conjugate partner column adds conj(E[:, partner]) to the leader's E column.
        Vt = build(x)
        nv = np.linalg.norm(Vt, axis=0)
        X = Vt / nv
        G = X.conj().T @ X
        try:
            Gi = np.linalg.inv(G)
        except np.linalg.LinAlgError:
            return 1e300, np.zeros_like(x)
        val = float(np.real(np.trace(Gi)))
        E = -2.0 * X @ (Gi @ Gi)
        grad = np.empty_like(x)
        for t, i in enumerate(opt):
            e = E[:, i] if partner[i] == -1 else E[:, i] + np.conj(E[:, partner[i]])
            xi = X[:, i]
            g = (e - xi * np.real(np.vdot(e, xi))) / nv[i]
            h = Qs[i].conj().T @ g
            grad[offs[t]:offs[t + 1]] = _pack(h, partner[i] == -1)
        if not np.isfinite(val) or val <= 0:
            return 1e300, np.zeros_like(x)
        return val, grad

    x0 = np.concatenate([_pack(Qs[i].conj().T @ V[:, i], partner[i] == -1) for i in opt])
    c0 = _cond(V)
    with np.errstate(all="ignore"):
        try:
            sol = minimize(f, x0, jac=True, method="BFGS", options={"maxiter": 200})
        except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - defensive
            return
    if not np.all(np.isfinite(sol.x)):
        return
    Vt = build(sol.x)
    if np.all(np.linalg.norm(Vt, axis=0) > 0) and _cond(Vt) < c0:
        for t, i in enumerate(opt):
            y = coeff(sol.x, t)
            _store(V, Wc, i, partner[i], Qs[i] @ y, Ws[i] @ y)


def _pack(y: np.ndarray, real: bool) -> np.ndarray:
    return np.real(y) if real else np.concatenate([y.real, y.imag])


def _uncontrollable_hint(A, B) -> str:
    bad = []
    for mu in np.linalg.eigvals(A):
        if mu.imag < 0:
            continue
        _, _, margin = achievable_subspace(A, B, mu if mu.imag != 0 else mu.real)
        if margin <= 1e3 * _RANK_RTOL:
            bad.append(_fmt(mu))
    if bad:
        return (f"; (A, B) is not controllable (uncontrollable mode(s) {', '.join(bad)}): assign "
                f"fewer than n eigenvalues, leaving those modes unassigned")
    return ""


# ----------------------------------------------------------------------------------------------
# main entry point
# ----------------------------------------------------------------------------------------------

def assign(A, B, eigenvalues, C=None, vectors=None, masks=None, zero_outputs=None,
           weights=None, sweeps: int = 10) -> AssignmentResult:
    """Eigenstructure assignment by state or output feedback (achievable-subspace method).

    Finds a real ``K`` such that ``A - B K C`` has the requested eigenvalues with eigenvectors
    as close as the plant allows to the desired ones (Moore 1976, IEEE TAC 21:689; Andry,
    Shapiro & Chung 1983, IEEE TAES 19:711). See the module docstring for the method.

    Parameters
    ----------
    A : array_like, shape (n, n)
        Real plant matrix.
    B : array_like, shape (n, m)
        Real input matrix (a 1-D array of length n is taken as a single column).
    eigenvalues : sequence of complex, length k
        Closed under conjugation (within relative 1e-8; the set is snapped to exact conjugates).
        ``k <= n`` for state feedback, ``k <= rank(C)`` for output feedback. A value may be
        repeated at most ``rank(B)`` times. Fewer than ``n`` (or ``p``) values: the gain is the
        minimum-norm one and the other closed-loop eigenvalues are reported as unassigned.
    C : array_like, shape (p, n), optional
        Output matrix for output feedback ``u = -K C x``; default identity (state feedback).
    vectors : list of (array_like of length n or None), optional
        Desired eigenvector entries, one entry per eigenvalue (an ``(n, k)`` array is accepted
        too). Without ``masks``, NaN entries are free and all others specified. For a complex
        pair give the vector of one member (the conjugate is derived) or conjugate vectors for
        both (checked). For a real eigenvalue the desired entries must be real.
    masks : list of (array_like of bool, length n, or None), optional
        True where the entry of ``vectors`` is specified.
    zero_outputs : list of (array_like or None), optional
        Per eigenvalue, either a matrix ``G`` (``r x n``) with ``G v = 0`` wanted, or a sequence of
        state indices that must be zero in the eigenvector (e.g. "no pitch rate in this mode").
        Imposed exactly when the achievable subspace leaves room (``rank(G N) < dim``), else in
        the least-squares sense together with the specified entries (reported in
        ``zero_output_exact`` / ``zero_output_residuals``). Conjugates are derived like
        ``vectors``.
    weights : list of (array_like of length n or None), optional
        Positive weights of the specified entries in the least-squares projection
        ``min || w * (v - v_d)[mask] ||``; default all ones.
    sweeps : int, optional
        Maximum number of conditioning sweeps for the free eigenvectors (default 10).

    Returns
    -------
    AssignmentResult

    Raises
    ------
    EAError
        Non-finite input or shape mismatch, a set not closed under conjugation, more eigenvalues
        than assignable, an eigenvalue repeated more than ``rank(B)`` times, an uncontrollable
        eigenvalue (PBH rank test) or empty achievable subspace, inconsistent conjugate data,
        linearly dependent eigenvectors (singular ``V`` or ``C V``).

    Notes
    -----
    * Exact specification: with ``s_i`` specified entries and an achievable subspace of
      dimension ``d_i`` (``= m`` generically), the entries are matched exactly when
      ``s_i <= d_i``; for ``s_i < d_i`` the minimum-norm coefficient vector is used (the remaining
      freedom is not spent on conditioning). This can make ``V`` singular, e.g. one entry
      specified for a complex mode when ``m = n`` gives ``v`` parallel to ``conj(v)``; the error
      message then says so.
    * For output feedback the free eigenvectors are conditioned with respect to ``cond(V)``, not
      ``cond(C V)``; a singular ``C V`` is reported as an error.
    * Robustness of the unassigned eigenvalues (output feedback / partial assignment) is not
      optimised; check ``unassigned`` for stability.

    Example
    -------
    Decouple a 2-input, 3-state plant: mode 1 must not appear in state 2.

    >>> import numpy as np
    >>> from b1ctrl import ea
    >>> A = np.array([[-1.0, 2.0, 0.0], [0.5, -2.0, 1.0], [0.0, 1.0, 0.3]])
    >>> B = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    >>> res = ea.assign(A, B, [-1.0, -2.0 + 1.0j, -2.0 - 1.0j], zero_outputs=[[2], None, None])
    >>> bool(abs(res.eigenvectors[2, 0]) < 1e-12), bool(res.zero_output_exact[0])
    (True, True)
    >>> bool(np.max(res.eigenvalue_errors) < 1e-10)
    True
    """
    # ---- plant ---------------------------------------------------------------------------
    A = _real_matrix(A, "A")
    n = A.shape[0]
    if A.shape != (n, n):
        _fail(f"A must be square, got shape {A.shape}")
    Bx = np.asarray(B) if not isinstance(B, np.ndarray) else B
    if getattr(Bx, "ndim", 0) == 1:
        Bx = np.reshape(Bx, (-1, 1))
    B = _real_matrix(Bx, "B")
    if B.shape[0] != n:
        _fail(f"B has {B.shape[0]} rows but A is {n}x{n}; B must be n x m")
    m = B.shape[1]
    rank_B = int(np.linalg.matrix_rank(B))
    if rank_B == 0:
        _fail("B is zero: no input acts on the plant, nothing can be assigned")
    state_feedback = C is None
    if state_feedback:
        C = np.eye(n)
    else:
        C = _real_matrix(C, "C")
        if C.shape[1] != n:
            _fail(f"C has {C.shape[1]} columns but A is {n}x{n}; C must be p x n")
    p = C.shape[0]
    rank_C = n if state_feedback else int(np.linalg.matrix_rank(C))

    # ---- eigenvalues ---------------------------------------------------------------------
    try:
        lams = np.atleast_1d(np.asarray(eigenvalues, dtype=complex))
    except (TypeError, ValueError):
        raise EAError("eigenvalues must be a sequence of numbers") from None
    if lams.ndim != 1:
        _fail(f"eigenvalues must be 1-D, got shape {lams.shape}")
    k = lams.size
    if k == 0:
        _fail("no eigenvalues given; pass at least one")
    if not np.all(np.isfinite(lams)):
        _fail("eigenvalues contain NaN or inf; pass finite values")
    if state_feedback and k > n:
        _fail(f"{k} eigenvalues requested but the plant has only n={n} states; pass at most {n}")
    if not state_feedback and k > rank_C:
        _fail(f"{k} eigenvalues requested but output feedback with rank(C)={rank_C} outputs can "
              f"assign at most {rank_C}; remove eigenvalues or measure more outputs")
    lams, partner = _pair_up(lams)
    # multiplicity: each repeated value needs its own independent vector from a rank(B)-dim
    # subspace
    for i in range(k):
        mult = int(np.sum(np.abs(lams - lams[i]) <= _EIG_RTOL * max(1.0, abs(lams[i]))))
        if mult > rank_B:
            _fail(f"eigenvalue {_fmt(lams[i])} is requested {mult} times but rank(B)={rank_B}: at "
                  f"most {rank_B} independent eigenvectors exist; perturb the repeated values")

    # ---- per-eigenvalue specifications ---------------------------------------------------
    vec_l = _per_eigen_list(vectors, k, "vectors")
    mask_l = _per_eigen_list(masks, k, "masks")
    wt_l = _per_eigen_list(weights, k, "weights")
    zo_l = _per_eigen_list(zero_outputs, k, "zero_outputs")
    if vectors is None and masks is not None and any(
            mk is not None and np.any(np.asarray(mk, dtype=bool)) for mk in mask_l):
        _fail("masks given without vectors; pass the desired entries in vectors")

    desired: list = [None] * k      # (v_d complex n-vector, mask bool n-vector) or None
    for i in range(k):
        desired[i] = _parse_vector(vec_l[i], mask_l[i], n, i, lams[i])
    G_l = [_parse_zero_outputs(zo_l[i], n, i) for i in range(k)]
    w_l = [_parse_weights(wt_l[i], n, i) for i in range(k)]

    # conjugate consistency: derive the partner's data, or check it
    for i in range(k):
        j = partner[i]
        if j < i:
            continue
        desired[i], desired[j] = _conj_pair(desired[i], desired[j], i, j, "vectors")
        G_l[i], G_l[j] = _conj_pair_G(G_l[i], G_l[j], i, j)
        if w_l[i] is None and w_l[j] is not None:
            w_l[i] = w_l[j]
        elif w_l[j] is None and w_l[i] is not None:
            w_l[j] = w_l[i]
        elif w_l[i] is not None and not np.allclose(w_l[i], w_l[j]):
            _fail(f"weights of conjugate eigenvalues #{i} and #{j} differ; give equal weights "
                  f"(or weights for one of them only)")

    # ---- achievable subspaces and projections -------------------------------------------
    leaders = [i for i in range(k) if partner[i] == -1 or partner[i] > i]
    Qs: dict = {}
    Ws: dict = {}
    V = np.zeros((n, k), dtype=complex)
    Wc = np.zeros((m, k), dtype=complex)
    residuals = np.zeros(k)
    exact = np.ones(k, dtype=bool)
    zo_exact = np.ones(k, dtype=bool)
    dims = np.zeros(k, dtype=int)
    coeffs: dict = {}
    free: list = []
    under: list = []     # specified on fewer entries than the subspace dimension (min-norm)
    for i in leaders:
        lam = lams[i]
        is_real = partner[i] == -1
        Q, W, margin = achievable_subspace(A, B, lam.real if is_real else lam)
        if Q.shape[1] == 0 or margin <= _RANK_RTOL:
            _fail(f"eigenvalue {_fmt(lam)} is an uncontrollable mode of (A, B) (PBH rank test, "
                  f"margin {margin:.1e}): its achievable subspace is degenerate; do not request it "
                  f"or change B")
        # exact zero-output constraints restrict the subspace
        G = G_l[i]
        if G is not None and is_real and np.iscomplexobj(G):
            G = np.vstack([G.real, G.imag])     # real v: G v = 0 iff Re G v = Im G v = 0
        if G is not None:
            GQ = G @ Q
            Z = _null(GQ)
            if Z.shape[1] > 0:
                Q, W = Q @ Z, W @ Z
            else:
                zo_exact[i] = False
        dims[i] = Q.shape[1]
        Qs[i], Ws[i] = Q, W
        spec = desired[i]
        if spec is not None:
            vd, mk = spec
            wt = np.ones(n) if w_l[i] is None else w_l[i]
            rows = [wt[mk, None] * Q[mk]]
            rhs = [wt[mk] * vd[mk]]
            if not zo_exact[i]:
                rows.append(G @ Q)
                rhs.append(np.zeros(G.shape[0], dtype=complex))
            Mx = np.vstack(rows)
            rh = np.concatenate(rhs)
            if is_real:
                y = np.linalg.lstsq(Mx.real, rh.real, rcond=None)[0]
            else:
                y = np.linalg.lstsq(Mx.astype(complex), rh, rcond=None)[0]
            if np.linalg.norm(y) == 0.0:
                _fail(f"desired eigenvector of eigenvalue #{i} ({_fmt(lam)}) projects to zero in "
                      f"its achievable subspace; specify a non-zero entry the subspace can reach")
            coeffs[i] = y
            if int(mk.sum()) < Q.shape[1]:
                under.append(i)
            v = Q @ y
            residuals[i] = float(np.linalg.norm(v[mk] - vd[mk]))
            exact[i] = residuals[i] <= _EXACT_RTOL * max(1.0, float(np.linalg.norm(vd[mk])))
        elif not zo_exact[i]:
            # least-squares zero outputs, nothing else asked: direction of smallest ||G v||
            _, _, Vh = np.linalg.svd(G @ Q)
            y = Vh[-1].conj()
            coeffs[i] = y.real if is_real else y
        else:
            free.append(i)
            # start from the first basis vector; the conditioning sweep below replaces it
            coeffs[i] = np.eye(Q.shape[1])[:, 0]
        _store(V, Wc, i, partner[i], Q @ coeffs[i], W @ coeffs[i])

    # ---- conditioning of the free eigenvectors ------------------------------------------
    if free:
        _condition_free(V, Wc, free, partner, Qs, Ws, sweeps)

    # normalisation of free vectors and of the least-squares-zero-output vectors: scaling the
    # coefficient y by c scales v and w alike, so (v, w) stays in the null space
    for i in leaders:
        if desired[i] is None:
            c = _canonical_scale(V[:, i], partner[i] == -1)
            _store(V, Wc, i, partner[i], c * V[:, i], c * Wc[:, i])

    # ---- gain -----------------------------------------------------------------------------
    # real columns: [Re v, Im v] for a pair, v for a real value; K (C Vr) = Wr
    Vr = np.zeros((n, k))
    Wr = np.zeros((m, k))
    for i in range(k):
        j = partner[i]
        if j == -1:
            Vr[:, i], Wr[:, i] = V[:, i].real, Wc[:, i].real
        elif j > i:
            Vr[:, i], Wr[:, i] = V[:, i].real, Wc[:, i].real
            Vr[:, j], Wr[:, j] = V[:, i].imag, Wc[:, i].imag
    sv = np.linalg.svd(_unit_columns(V), compute_uv=False)
    if sv[-1] <= _SINGULAR_RCOND * n * sv[0] or not np.all(np.isfinite(sv)):
        hint = _uncontrollable_hint(A, B) if state_feedback and k == n else ""
        if under:
            hint += (f"; eigenvalue(s) #{', #'.join(map(str, under))} specify fewer entries than "
                     f"their subspace dimension and use the minimum-norm vector, which can be "
                     f"parallel to another (or to its own conjugate): specify more entries")
        _fail(f"the assigned eigenvectors are linearly dependent (cond(V) = "
              f"{sv[0] / max(sv[-1], 1e-300):.1e}); relax the eigenvector specifications or "
              f"separate repeated eigenvalues{hint}")
    CV = C @ Vr
    if not state_feedback:
        # singular values of C V with unit eigenvectors, relative to ||C||: catches both
        # dependent measured vectors and eigenvectors (nearly) invisible in the outputs
        scv = np.linalg.svd(C @ _unit_columns(V), compute_uv=False)
        cnorm = np.linalg.norm(C, 2)
        if scv[-1] <= 1e-10 * cnorm:
            _fail(f"C V is singular (smallest singular value {scv[-1] / cnorm:.1e} relative to "
                  f"||C||): the assigned eigenvectors are not distinguishable through the "
                  f"outputs; change C, the eigenvalues or the eigenvector specifications")
    # minimum-norm solution of K (C Vr) = Wr; square and nonsingular for k = p (exact inverse)
    K = np.linalg.lstsq(CV.T, Wr.T, rcond=None)[0].T

    # ---- verification -------------------------------------------------------------------
    Acl = A - B @ K @ C
    ev = np.linalg.eigvals(Acl)
    cost = np.abs(lams[:, None] - ev[None, :])
    rows, cols = linear_sum_assignment(cost)
    achieved = np.empty(k, dtype=complex)
    achieved[rows] = ev[cols]
    rest = np.setdiff1d(np.arange(n), cols)
    unassigned = ev[rest]
    unassigned = unassigned[np.lexsort((unassigned.imag, unassigned.real))]
    denom = np.where(np.abs(lams) > 0, np.abs(lams), 1.0)
    ev_err = np.abs(achieved - lams) / denom
    Vn = _unit_columns(V)
    vres = np.linalg.norm(Acl @ Vn - Vn * lams[None, :], axis=0)
    if np.max(ev_err) > _WARN_EIG_ERR:
        warnings.warn(f"eigenstructure assignment is ill-conditioned (cond(V) = {_cond(V):.1e}): "
                      f"achieved eigenvalues differ from the targets by up to "
                      f"{np.max(ev_err):.1e} (relative)", RuntimeWarning, stacklevel=2)
    zres = np.zeros(k)
    for i in range(k):
        if G_l[i] is not None:
            zres[i] = float(np.linalg.norm(G_l[i] @ Vn[:, i]))
    for i in range(k):
        j = partner[i]
        if j > i:
            residuals[j], exact[j], zo_exact[j], dims[j] = (
                residuals[i], exact[i], zo_exact[i], dims[i])
    return AssignmentResult(
        K=K, eigenvalues=achieved, eigenvectors=V, residuals=residuals,
        condition=_cond(V), gain_norm=float(np.linalg.norm(K, 2)),
        eigenvalue_errors=ev_err, unassigned=unassigned, closed_loop=Acl, exact=exact,
        targets=lams, eigenvector_residuals=vres, zero_output_residuals=zres,
        zero_output_exact=zo_exact, subspace_dims=dims)
