"""Normal-form coefficients at bifurcations of equilibria: the first Lyapunov coefficient.

The multilinear forms ``B`` and ``C`` of the Taylor expansion
``f(x0 + u) = A u + B(u, u)/2 + C(u, u, u)/6 + ...`` are obtained from finite differences of
``f`` along the (real and imaginary parts of the) critical eigenvectors, and mixed terms by
polarisation, so only ``O(1)`` evaluations of ``f`` are needed whatever the dimension.

References
----------
Kuznetsov, Yu. A. (2004). *Elements of Applied Bifurcation Theory*, 3rd ed., Springer:
eq. (3.20) (planar) and its n-dimensional form in sec. 5.4 (projection formula).
"""
from __future__ import annotations

import numpy as np

from ._common import ContinuationError
from .testfunctions import FunctionSystem, critical_pair, hopf_normalise

__all__ = ["first_lyapunov", "lyapunov_from_system", "MultilinearForms"]

_EPS = np.finfo(float).eps


class MultilinearForms:
    """Finite-difference ``B(u, v)`` and ``C(u, u, u)`` of ``f`` at ``(x0, pr)``.

    Parameters
    ----------
    sys : FunctionSystem
    x0 : ndarray (n,)
    pr : ndarray (m,)
    """

    def __init__(self, sys, x0, pr):
        self.sys = sys
        self.x0 = np.asarray(x0, dtype=float)
        self.pr = np.asarray(pr, dtype=float)
        s = max(1.0, float(np.max(np.abs(self.x0))))
        # Fourth-order stencils; eps^(1/6) balances O(h^4) truncation against eps/h^2 rounding
        # for second differences, eps^(1/7) against eps/h^3 for third differences.
        self.h2 = _EPS ** (1 / 6) * s
        self.h3 = _EPS ** (1 / 7) * s
        self.f0 = sys.F(self.x0, self.pr)

    def _eval(self, cols):
        return self.sys.F_batch(np.array(cols).T, self.pr)

    def B2(self, *us):
        """``B(u, u)`` for each real direction ``u`` (returns list)."""
        h = self.h2
        cols = []
        for u in us:
            cols += [self.x0 + k * h * u for k in (2, 1, -1, -2)]
        Y = self._eval(cols)
        out = []
        for i in range(len(us)):
            y2, y1, ym1, ym2 = (Y[:, 4 * i + j] for j in range(4))
            out.append((-y2 + 16 * y1 - 30 * self.f0 + 16 * ym1 - ym2) / (12 * h**2))
        return out

    def B(self, u, v):
        """Symmetric bilinear form for real or complex ``u, v`` by polarisation."""
        u = np.asarray(u)
        v = np.asarray(v)
        ur, ui = u.real.astype(float), np.imag(u).astype(float)
        vr, vi = v.real.astype(float), np.imag(v).astype(float)

        def bil(a, b):
            if not np.any(a) or not np.any(b):
                return np.zeros_like(self.f0)
            p, m = self.B2(a + b, a - b)
            return (p - m) / 4.0

        return bil(ur, vr) - bil(ui, vi) + 1j * (bil(ur, vi) + bil(ui, vr))

    def B_many(self, *pairs):
        """``[B(u, v) for (u, v) in pairs]`` with every stencil point in one batched call of ``f``.

        The same polarisation as :meth:`B`; each complex pair needs up to four real bilinear terms,
        each two second differences, so evaluating pairs one by one costs several calls of ``f``
        where one block call does.
        """
        terms = []   # per pair: list of (weight, index into dirs or None)
        dirs = []
        for u, v in pairs:
            u = np.asarray(u)
            v = np.asarray(v)
            ur, ui = u.real.astype(float), np.imag(u).astype(float)
            vr, vi = v.real.astype(float), np.imag(v).astype(float)
            t = []
            for w, a, b in ((1.0, ur, vr), (-1.0, ui, vi), (1j, ur, vi), (1j, ui, vr)):
                if np.any(a) and np.any(b):
                    t.append((w, len(dirs)))
                    dirs += [a + b, a - b]
            terms.append(t)
        vals = self.B2(*dirs) if dirs else []
        out = []
        for t in terms:
            acc = np.zeros(self.f0.shape, dtype=complex)
            for w, i in t:
                acc += w * (vals[i] - vals[i + 1]) / 4.0
            out.append(acc)
        return out

    def C3(self, *us):
        """``C(u, u, u)`` for each real direction ``u`` (returns list)."""
        h = self.h3
        ks = (3, 2, 1, -1, -2, -3)
        wts = np.array([-1.0, 8.0, -13.0, 13.0, -8.0, 1.0]) / (8 * h**3)
        cols = []
        for u in us:
            cols += [self.x0 + k * h * u for k in ks]
        Y = self._eval(cols)
        return [Y[:, 6 * i:6 * i + 6] @ wts for i in range(len(us))]

    def C_qqqbar(self, q):
        """``C(q, q, conj(q))`` for complex ``q = a + i b`` from four diagonal cubes.

        Multilinearity gives ``C(q,q,qbar) = C(a,a,a) + C(a,b,b) + i (C(a,a,b) + C(b,b,b))`` and
        polarisation ``C(a,b,b) = [C3(a+b) + C3(a-b) - 2 C3(a)] / 6``,
        ``C(a,a,b) = [C3(a+b) - C3(a-b) - 2 C3(b)] / 6``.
        """
        a, b = q.real.copy(), q.imag.copy()
        ca, cb, cp, cm = self.C3(a, b, a + b, a - b)
        cabb = (cp + cm - 2 * ca) / 6.0
        caab = (cp - cm - 2 * cb) / 6.0
        return ca + cabb + 1j * (caab + cb)


def lyapunov_from_system(sys, x0, pr, A=None, omega=None, q=None):
    """First Lyapunov coefficient of ``sys`` at a Hopf point ``(x0, pr)``.

    Parameters
    ----------
    sys : FunctionSystem
    x0 : ndarray (n,)
    pr : ndarray (m,)
    A : ndarray (n, n), optional
        State Jacobian at the point (computed if omitted).
    omega : float, optional
        Imaginary part of the critical eigenvalue (found from ``A`` if omitted).
    q : complex ndarray (n,), optional
        Critical eigenvector, ``A q = i omega q``.

    Returns
    -------
    l1 : float
        Kuznetsov's ``l1 = Re(c1)/omega`` with ``|q| = 1`` and ``<p, q> = 1``; negative means a
        supercritical (soft) Hopf bifurcation, positive subcritical.
    """
    n = sys.n
    x0 = np.asarray(x0, dtype=float)
    pr = np.asarray(pr, dtype=float)
    if A is None:
        A = sys.jac_x(x0, pr)
    if omega is None or q is None:
        lam, V = np.linalg.eig(A)
        k = critical_pair(lam, 1e-10 * max(1.0, np.linalg.norm(A, np.inf)))
        if k is None:
            raise ContinuationError("no complex eigenvalue pair at the supposed Hopf point")
        omega, q = float(lam[k].imag), V[:, k]
    q = hopf_normalise(q)
    # Adjoint eigenvector: A^T p = -i omega p, normalised so that <p, q> = conj(p).q = 1.
    _, _, Vh = np.linalg.svd(A.T + 1j * omega * np.eye(n))
    pv = Vh[-1].conj()
    pv = pv / np.conj(np.vdot(pv, q))
    mf = MultilinearForms(sys, x0, pr)
    Bqqb, Bqq = mf.B_many((q, q.conj()), (q, q))
    Bqqb = Bqqb.real
    r = np.linalg.solve(A, Bqqb)
    s = np.linalg.solve(2j * omega * np.eye(n) - A, Bqq)
    c = mf.C_qqqbar(q)
    Bqr, Bqbs = mf.B_many((q, r), (q.conj(), s))
    val = np.vdot(pv, c) - 2 * np.vdot(pv, Bqr) + np.vdot(pv, Bqbs)
    return float(val.real / (2 * omega))


def first_lyapunov(f, x, p, omega=None, q=None, jac=None, vectorized=False):
    """First Lyapunov coefficient of ``dx/dt = f(x, p)`` at a Hopf equilibrium.

    Kuznetsov (2004), eq. (3.20) in its n-dimensional form::

        l1 = 1/(2 omega) Re[<p, C(q,q,qbar)> - 2 <p, B(q, A^{-1} B(q,qbar))>
                            + <p, B(qbar, (2 i omega I - A)^{-1} B(q,q))>]

    with ``A q = i omega q``, ``A^T p = -i omega p``, ``<q, q> = 1``, ``<p, q> = 1``.

    Parameters
    ----------
    f : callable
        ``f(x, p) -> (n,)``.
    x : array_like (n,)
        Equilibrium at the Hopf point.
    p : float
        Parameter value at the Hopf point.
    omega, q : optional
        Critical frequency (rad per time unit) and eigenvector; found from the Jacobian if omitted.
    jac : callable, optional
        ``jac(x, p) -> (n, n)``.
    vectorized : bool
        Whether ``f`` accepts ``(n, k)`` state matrices.

    Returns
    -------
    float
        ``l1``; for ``x' = p x - y + s x r^2, y' = x + p y + s y r^2`` it equals ``2 s``.
    """
    x = np.asarray(x, dtype=float).reshape(-1)
    sys = FunctionSystem(lambda xx, pp: f(xx, pp), x.size, 1, jac=jac, vectorized=vectorized)
    return lyapunov_from_system(sys, x, np.array([float(p)]), omega=omega, q=q)
