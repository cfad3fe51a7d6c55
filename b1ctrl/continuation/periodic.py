"""Continuation of periodic orbits of ``dx/dt = f(x, p)`` (AUTO-07p-like).

Orthogonal collocation (:mod:`.collocation`) with an integral phase condition and
pseudo-arclength continuation in ``(x(.), T, p)``; Floquet multipliers from the
condensed collocation Jacobian (:mod:`.floquet`); detection and location of LPC, PD,
NS and BP points; starts from a Hopf point, from a simulated orbit, or by switching
onto the period-doubled branch at a PD point.

References
----------
E. J. Doedel et al., *AUTO-07p: Continuation and bifurcation software for ODEs*
(manual), ch. 2 and 10.
U. M. Ascher, R. M. M. Mattheij, R. D. Russell, *Numerical Solution of Boundary Value
Problems for ODEs*, SIAM 1995.
Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., Springer 2004,
ch. 10.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
import scipy.sparse as sp
from scipy.interpolate import CubicSpline
from scipy.sparse.linalg import splu
from functools import lru_cache
from dataclasses import replace

from . import collocation as col
from . import condensation as cnd
from . import floquet as flq
from . import _kernels as krn
from ._common import ContinuationError, Status, fd_jacobian
from .driver import ContinuationOptions, Crossing, Driver, Point, Problem, Run, join_runs, resolve_direction
from .results import SpecialPoint, special_frame

__all__ = ["periodic", "PeriodicBranch"]


@dataclass
class _Sol:
    """One orbit on its mesh: nodes ``Xn`` (N*m+1, n), period ``T``, parameter ``p``."""

    mesh: np.ndarray
    Xn: np.ndarray
    T: float
    p: float

    def y(self):
        return np.concatenate([self.Xn.ravel(), [self.T, self.p]])


PO_COLUMNS = ["type", "p", "period", "x", "index", "multiplier", "residual", "test_value", "l1",
              "label"]


class PeriodicBranch:
    """A computed branch of periodic orbits.

    Attributes
    ----------
    points : pandas.DataFrame
        One row per orbit: ``p``, ``period``, ``stable``, ``n_unstable``, ``amplitude``
        (max over states of (max - min)/2), ``max_<s>``, ``min_<s>``, ``multipliers``
        (complex ndarray, decreasing modulus), ``trivial_multiplier_error`` (|mu_triv - 1|),
        ``error_estimate`` (estimated relative profile error, see
        :func:`collocation.error_estimate`), ``type`` ('' or the special-point type).
    special : pandas.DataFrame
        ``type`` in {'LPC', 'PD', 'NS', 'BP'} or a user event's label, ``p``, ``period``,
        ``x`` (the located orbit's node values), ``index`` (row of ``points``), ``multiplier``
        (the critical one), ``residual`` (max-norm of the collocation system there),
        ``test_value`` (the test function there), ``l1`` (NaN), ``label`` ('PD1', ...).
    special_points : list of SpecialPoint
        The same points as objects (``periodic(f, branch, point)`` accepts them).
    status : Status
        Status of the first direction (``statuses`` holds one per direction).
    statuses : dict
        ``{'forward': Status, 'backward': Status}`` for the directions that were run.
    refinements : list of (float, int)
        Parameter value and new ``ntst`` of each mesh refinement (see ``mesh_tol``).
    message : str
    state_names : list of str
    ntst, ncol : int
    """

    def __init__(self, state_names, ncol):
        self.state_names = list(state_names)
        self.ncol = ncol
        self._rows = []
        self._sols = []
        self.special_points = []
        self.refinements = []
        self.statuses = {}
        self.status = None
        self.message = ""
        self.points = None
        self.special = None

    @property
    def ntst(self):
        return self._sols[-1].mesh.size - 1 if self._sols else None

    def _finish(self, status, message):
        self.status = status
        self.message = message
        cols = (["p", "period", "stable", "n_unstable", "amplitude"]
                + [f"max_{s}" for s in self.state_names]
                + [f"min_{s}" for s in self.state_names]
                + ["multipliers", "trivial_multiplier_error", "error_estimate", "type"])
        self.points = pd.DataFrame(self._rows, columns=cols)
        self.special = self.to_pandas()

    def to_pandas(self):
        """The special points as a DataFrame (the table :attr:`special`)."""
        return special_frame(self.special_points, PO_COLUMNS, floats=("p", "period", "l1"))

    def orbit(self, i, n_points=None):
        """Profile of orbit ``i`` (a row position of ``points``).

        Parameters
        ----------
        i : int
        n_points : int, optional
            If given, a uniform grid of that many times; default: the collocation nodes.

        Returns
        -------
        t : ndarray (k,)
            Time in ``[0, T]``.
        X : ndarray (k, n)
        """
        s = self._sols[i]
        if n_points is None:
            tau = col.node_times(s.mesh, self.ncol)
            return tau * s.T, s.Xn.copy()
        tau = np.linspace(0.0, 1.0, int(n_points))
        return tau * s.T, col.evaluate(s.mesh, s.Xn, tau, self.ncol)

    def __repr__(self):
        n = 0 if self.points is None else len(self.points)
        return (f"<PeriodicBranch: {n} orbits, special={list(self.special['type'])}, "
                f"status={self.status}>")



# ----------------------------------------------------------------------------------
class _SparseFactor:
    """Sparse LU of the full bordered collocation matrix (``solve`` and the sign of its
    determinant): the fallback of :func:`condensation.condense`."""

    def __init__(self, lu):
        self.lu = lu

    def solve(self, rhs):
        return self.lu.solve(rhs)

    def det_sign(self):
        """Sign of det(A) from ``Pr A Pc = L U`` (L unit lower triangular)."""
        lu = self.lu
        s = -1.0 if np.count_nonzero(lu.U.diagonal() < 0) % 2 else 1.0
        if cnd.permutation_parity(lu.perm_r) ^ cnd.permutation_parity(lu.perm_c):
            s = -s
        return s


class _PeriodicProblem(Problem):
    """Collocation + periodicity + integral phase condition in ``z = (x(.), T, p)``.

    The phase condition refers to the orbit a correction starts from (:meth:`prepare`), as in
    AUTO; the mesh is adapted every ``adapt_every`` steps (:meth:`adapt`).
    """

    chord = False          # the Jacobian comes with the residual: full Newton
    insert_special = True  # located orbits are rows of ``points``
    closure = True         # tested on closure_coords: closed families (isolas, PD loops) end
    p_index = -1

    def __init__(self, fun, n, ncol, mesh, o):
        o["detect"] = _detect_types(o.get("detect", True))
        self.fun, self.n, self.m, self.o = fun, n, ncol, o
        self.set_mesh(mesh)
        self.bounds = [(-1, o["p_min"], o["p_max"])]
        self._phase_of = None
        self._refine = False
        self.refinements = []  # (p, new ntst) of every mesh refinement
        self.hopf_level = None  # amplitude of the first orbit of a branch from a Hopf point

    # ---- mesh and phase ---------------------------------------------------------------
    def set_mesh(self, mesh):
        self.mesh = np.asarray(mesh, dtype=float)
        N = self.mesh.size - 1
        self.Nn = N * self.m + 1
        self.nx = self.Nn * self.n
        W = col.node_weights(self.mesh, self.m)
        self.w = np.concatenate([np.repeat(W, self.n), [self.o["period_weight"], 1.0]])
        self._pattern = _pattern(N, self.m, self.n)

    def set_phase(self, src, base):
        """Phase condition ``int <x - base, src'> = 0`` (src, base: node arrays)."""
        self.cphase = col.phase_row(self.mesh, src, self.m).ravel()
        self.phase_const = float(self.cphase @ base.ravel())
        self._phase_of = None

    def prepare(self, P):
        if self._phase_of is not P:
            X = P.z[:self.nx].reshape(self.Nn, self.n)
            self.set_phase(X, X)
            self._phase_of = P

    def adapt(self, P, steps):
        o = self.o
        if self._refine:
            # the last orbit's error estimate exceeded mesh_tol: twice the intervals
            self._refine = False
            return self.refined(P)
        if not (o["adapt_mesh"] and steps > 0 and steps % o["adapt_every"] == 0):
            return P
        Q = self.remesh(P)
        # The branch-point test compares determinant signs of bordered matrices of one size
        # and mesh: the sign carried over from the old mesh would show a spurious BP on the
        # next step (located at its start). One factorisation on the new mesh renews it,
        # when the test asks for it (_det_sign): near a homoclinic orbit most steps skip it.
        Q.data["det_pending"] = self.mesh
        return Q

    def _det_sign(self, P):
        """``P.data["det_sign"]``, first renewed on the current mesh if :meth:`adapt` moved
        ``P`` to it (the factorisation as it would have been at the remeshing: the mesh and
        ``P``'s phase reference are unchanged until the next step's crossings)."""
        mesh = P.data.pop("det_pending", None)
        if mesh is not None and mesh is self.mesh:
            self.prepare(P)
            F = self.factor(self.jacobian(P.z), self.w * P.t)
            if F is not None:
                P.data["det_sign"] = F.det_sign()
        return P.data["det_sign"]

    def can_refine(self):
        return 2 * (self.mesh.size - 1) <= self.o["ntst_max"]

    def refined(self, P):
        """``P`` on an equidistributed mesh of twice the intervals, to be corrected there."""
        Q = self.remesh(P, 2 * (self.mesh.size - 1))
        Q.data["uncorrected"] = True
        self.refinements.append((float(P.z[-1]), self.mesh.size - 1))
        return Q

    def rescue(self, P, reason):
        """A step collapsed at ``P``: refine the mesh if the orbit is under-resolved there."""
        row = P.data.get("row")
        if row is not None and row[-2] > 0.1 * self.o["mesh_tol"] and self.can_refine():
            return self.refined(P)
        return None

    def remesh(self, P, ntst=None):
        """Equidistribute the mesh of ``P`` (with ``ntst`` intervals, default unchanged);
        interpolate its orbit and tangent onto it."""
        n, m = self.n, self.m
        X = P.z[:self.nx].reshape(self.Nn, n)
        new = col.adapt_mesh(self.mesh, X, m, ntst)
        Xn = col.remesh(self.mesh, X, m, new)
        tx = col.remesh(self.mesh, P.t[:self.nx].reshape(self.Nn, n), m, new)
        self.set_mesh(new)
        t = np.concatenate([tx.ravel(), P.t[-2:]])
        t /= math.sqrt(t @ (self.w * t)) or float(np.linalg.norm(t))
        return Point(np.concatenate([Xn.ravel(), P.z[-2:]]), t, None, P.iters, dict(P.data))

    # ---- the curve --------------------------------------------------------------------
    def _split(self, z):
        return z[:self.nx].reshape(self.Nn, self.n), z[self.nx], z[self.nx + 1]

    def _rest(self, Xn, z):
        return [Xn[-1] - Xn[0], [self.cphase @ z[:self.nx] - self.phase_const]]

    def residual(self, z):
        Xn, T, p = self._split(z)
        r, *_ = col.assemble(self.fun, self.mesh, Xn, T, p, self.m, need_jac=False)
        return np.concatenate([r, *self._rest(Xn, z)])

    def linearize(self, z):
        Xn, T, p = self._split(z)
        r, blocks, dT, dp, _ = col.assemble(self.fun, self.mesh, Xn, T, p, self.m)
        # the collocation residual travels with the Jacobian: factor() solves its interval
        # systems together with the blocks' (the Newton right-hand side that follows)
        return np.concatenate([r, *self._rest(Xn, z)]), (blocks, dT, dp, r)

    def jacobian(self, z):
        return self.linearize(z)[1]

    def factor(self, J, row):
        blocks, dT, dp, r = J
        # Condensation of parameters first (interior nodes eliminated interval by interval,
        # a reduced system in the mesh-point values): 1/m^2 of the unknowns of the global
        # factorisation, and the Floquet transfer matrices come with it.
        F = cnd.condense(blocks, dT, dp, self.cphase, row, rc=r)
        if F is not None:
            return F
        # An interval block can be singular where the whole matrix is not (a mesh far too
        # coarse for the orbit): the sparse LU of the full matrix pivots globally.
        A = self.full_matrix(J, row)
        try:
            # Minimum degree on A^T + A suits this almost structurally symmetric matrix (block
            # bidiagonal plus borders): measured 2-9x faster and 1/4-1/10 of the fill of COLAMD
            # on the validation problems and the aircraft closed loop, same residuals.
            # Threshold pivoting (0.1, as UMFPACK's default) keeps that order largely intact;
            # 0.01 lost accuracy (residual 1e-9 instead of 1e-13).
            return _SparseFactor(splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1))
        except RuntimeError:
            return None

    def full_matrix(self, J, row):
        """The whole bordered collocation matrix (CSC), last row ``row``."""
        blocks, dT, dp, _ = J
        n = self.n
        order, indices, indptr, shape = self._pattern
        d = np.concatenate([blocks.ravel(), dT, dp, np.ones(n), -np.ones(n), self.cphase, row])
        return sp.csc_matrix((d[order], indices, indptr), shape=shape)

    def weights(self, z):
        return self.w

    def check(self, z):
        return "period became non-positive" if z[self.nx] <= 0 else None

    def finish(self, P, factor):
        # the multipliers are computed when a test or the record asks for them (mu()): the
        # trial points of a fold or user-event location never need them
        if isinstance(factor, cnd.CondensedFactor):
            P.data["transfer"] = factor.transfer_matrices()
        else:
            P.data["blocks"] = P.J[0]
        P.data["det_sign"] = factor.det_sign()

    @staticmethod
    def mu(P):
        """Floquet multipliers of the orbit at ``P`` (computed once, on demand)."""
        d = P.data
        if "mu" not in d:
            Pj = d.pop("transfer", None)
            if Pj is None:
                _, Pj = flq.transfer_matrices(d.pop("blocks"))
            d["mu"] = flq.multipliers(Pj)
        return d["mu"]

    def describe(self, P):
        Xn, T, p = self._split(P.z)
        sol = _Sol(self.mesh.copy(), Xn.copy(), float(T), float(p))
        mu = self.mu(P)
        P.J = None  # not needed any more (full Newton): keep long branches small in memory
        nt, terr = _nontrivial(mu)
        mx, mn = _extrema(sol, self.m)
        P.data["sol"] = sol
        a = np.abs(nt)
        P.data["row"] = ([sol.p, sol.T, bool((a < 1.0).all()),
                          int((a > 1.0).sum()), float((mx - mn).max() / 2.0)]
                         + list(mx) + list(mn)
                         + [mu, float(terr), col.error_estimate(sol.mesh, sol.Xn, self.m), P.kind])

    @staticmethod
    def closure_coords(P):
        """Phase- and mesh-free coordinates of an orbit for the loop-closure test: ``p``, ``T``
        and the extrema of every state (a closed branch returns to the same values)."""
        row = P.data["row"]
        n = (len(row) - 9) // 2
        return np.asarray([row[0], row[1]] + list(row[5:5 + 2 * n]), dtype=float)

    def event_args(self, P):
        Xn, _, p = self._split(P.z)
        return Xn.copy(), float(p)

    def label(self, z):
        return f"p={z[-1]:.8g}, T={z[self.nx]:.6g}"

    # ---- test functions ---------------------------------------------------------------
    def crossings(self, A, B, first):
        if not self.o["detect"]:
            return []
        out = []
        pA, pB = A.t[-1], B.t[-1]
        # a sign change of dp/ds at noise level (|t_p| ~ 1e-10 on the almost vertical branch
        # near a homoclinic orbit) is not a fold
        fold = pA * pB < 0 and max(abs(pA), abs(pB)) > self.o["fold_tol"]
        det = self.o["detect"]
        if fold and "LPC" in det:
            out.append(Crossing("LPC", lambda Z: Z.t[-1], pA, pB, warm=True, stall=True))
        # Multiplier-based tests only where the multipliers can be trusted: near a homoclinic
        # orbit the discrete monodromy matrix spans 1e+-60 and its middle multipliers are noise
        # (the trivial one shows it), which would give false PD/NS.
        # PD and NS are searched for up to _FLOQUET_LOOSE x floquet_tol: on the aircraft's LCO
        # branch, ends at 1e-3..1e-2 hid PDs that a 4x finer mesh (every end below floquet_tol)
        # finds at the same place; AUTO-07p stops its detection above 5e-2 only.
        terr = max(self._test(A, "terr", _trivial_error), self._test(B, "terr", _trivial_error))
        if terr > _FLOQUET_LOOSE * self.o["floquet_tol"]:
            return out
        # det [J; w t] keeps its sign through a fold (the tangent turns with the branch), so a
        # sign change across a step with an LPC is a branch point in that step as well (on a
        # snake towards a homoclinic orbit they come in LPC/BP pairs 1e-6 apart in p)
        bp = "BP" in det and terr <= self.o["floquet_tol"]
        sa, sb = (self._det_sign(A), self._det_sign(B)) if bp else (None, None)
        if sa != sb:
            out.append(Crossing("BP", lambda Z: Z.data["det_sign"], sa, sb, tol=1e-9,
                                sign_only=True))
        for kind, psi in (("PD", _psi_pd), ("NS", _psi_ns)):
            if kind not in det:
                continue
            a, b = self._test(A, kind, psi), self._test(B, kind, psi)
            # both ends at +-1 to 1e-6: every factor saturated, i.e. huge multipliers whose
            # sign is rounding noise near a homoclinic orbit: a jump, not a crossing of -1
            if a * b < 0 and min(abs(a), abs(b)) < 1.0 - 1e-6:
                out.append(Crossing(kind, lambda Z, kind=kind, psi=psi: self._test(Z, kind, psi),
                                    a, b, warm=True, stall=True))
        return out

    def _test(self, P, key, fn):
        """``fn(mu)`` at ``P``, computed once per point (a step's end is the next one's start)."""
        mu = self.mu(P)
        cache = P.data.get("tests")
        if cache is None or cache[0] is not mu:      # (a copied point may share P.data's items)
            cache = P.data["tests"] = (mu, {})
        if key not in cache[1]:
            cache[1][key] = fn(mu)
        return cache[1][key]

    def refine(self, c, Z, A, B):
        if c.kind in ("PD", "NS", "LPC"):
            val = c.psi(Z)
            # a genuine zero, not a jump of the test function: multipliers reordered or through
            # infinity (PD, NS), or a tangent whose p component changes sign with the phase
            # reference near a homoclinic orbit (LPC: the location closes in on the step's
            # start, where dp/ds keeps the sign of the step's end)
            if abs(val) > 1e-3 * max(abs(c.a), abs(c.b)):
                return None
        if self.hopf_level is not None:
            mx, mn = _extrema(_Sol(self.mesh, *self._split(Z.z)), self.m)
            amp = np.max(mx - mn) / 2.0
            ends = max(A.data["row"][4], B.data["row"][4])
            if amp < 4.0 * self.hopf_level or amp < 0.5 * ends:
                # the branch passing through a Hopf point at its end: the amplitude is back at
                # the level of the first orbit, or dips towards zero within the step (a genuine
                # fold or branch point lies between the two amplitudes, which differ little)
                return None
        mu = self.mu(Z)
        crit = complex(_critical_multiplier(c.kind, mu))
        if c.kind == "NS" and abs(crit.imag) < 1e-6:
            return None  # neutral saddle (real mu1*mu2 = 1): not a bifurcation
        Xn, T, p = self._split(Z.z)
        self.prepare(Z)
        res = float(np.max(np.abs(self.residual(Z.z))))
        return SpecialPoint(type=c.kind, p=float(p), x=Xn.copy(), period=float(T), residual=res,
                            eigenvalues=mu, multiplier=crit, z=Z.z.copy())

    def special_point(self, kind, P, **kw):
        Xn, T, p = self._split(P.z)
        return SpecialPoint(type=kind, p=float(p), x=Xn.copy(), period=float(T),
                            eigenvalues=self.mu(P), z=P.z.copy(), **kw)

    # ---- stops ------------------------------------------------------------------------
    def stop(self, Q, pts):
        o = self.o
        amps = [P.data["row"][4] for P in pts]
        # a branch that grew from a Hopf point and shrinks back to zero amplitude has reached
        # a (possibly other) Hopf point; continuing would retrace the same orbits backwards:
        # back at the Hopf level, or past it (a local amplitude minimum far below the maximum)
        back = amps[-1] < 4 * amps[0] or (amps[-1] > amps[-2] and amps[-2] < 0.1 * max(amps))
        _, T, p = self._split(Q.z)
        if o["stop_at_hopf"] and len(amps) > 3 and max(amps) > 40 * amps[0] and back:
            return Status.HOPF_REACHED, (f"amplitude {amps[-1]:.3g} back to the Hopf level at "
                                         f"p={p:.10g}: the branch ends on a Hopf point")
        tmax = o["period_max"]
        if tmax is None:
            tmax = 100.0 * pts[0].data["sol"].T
        if T > tmax:
            return Status.PERIOD_LIMIT, (f"period {T:.6g} > period_max={tmax:g} at "
                                         f"p={p:.10g}: approaching a homoclinic orbit")
        hom = self._homoclinic_end(T, p, pts)
        if hom is not None:
            return Status.HOMOCLINIC, hom
        est = Q.data["row"][-2]
        if est > o["mesh_tol"] and self.can_refine():
            self._refine = True  # go on with a finer mesh (adapt() before the next step)
        elif est > o["mesh_tol"]:
            return Status.MESH_TOO_COARSE, (
                f"estimated discretisation error {est:.1e} > mesh_tol={o['mesh_tol']:g} at "
                f"p={p:.8g} (T={T:.6g}) with ntst={self.mesh.size - 1} = ntst_max: increase ntst "
                "or ntst_max")
        return None

    def _homoclinic_end(self, T, p, pts):
        """The stop message if the period has grown by ``homoclinic_growth`` over the trailing
        points while ``p`` stayed in a band of ``homoclinic_tol * max(1, |p|)``, else None.

        A family that ends at a homoclinic orbit (a saddle-focus one: Shilnikov) snakes there,
        with a fold per extra turn near the saddle, all at about the same parameter, and only
        the period limit ends it. Where the folds have closed in on one parameter the end is
        known: the band's midpoint, to the band's width.
        """
        tol = self.o.get("homoclinic_tol")
        if tol is None:
            return None
        band = tol * max(1.0, abs(p))
        lo = hi = p
        t_low = T / self.o["homoclinic_growth"]
        nx = self.nx
        for k in range(len(pts) - 1, -1, -1):
            z = pts[k].z
            pk = z[-1]
            lo, hi = min(lo, pk), max(hi, pk)
            if hi - lo > band:
                return None
            if z[nx] <= t_low:
                return (f"period {z[nx]:.6g} -> {T:.6g} with p in [{lo:.10g}, {hi:.10g}] "
                        f"(band {hi - lo:.2g} <= homoclinic_tol x max(1, |p|) = {band:.2g}): "
                        f"a homoclinic orbit at p = {0.5 * (lo + hi):.10g} +- {0.5 * (hi - lo):.2g}")
        return None

    def failure(self, P, reason):
        if P.data.get("row") is not None and P.data["row"][-2] > 0.1 * self.o["mesh_tol"]:
            return Status.MESH_TOO_COARSE
        return Status.NEWTON_DIVERGED if "diverg" in reason else Status.STEP_COLLAPSED


@lru_cache(maxsize=16)
def _pattern(N, m, n):
    """Compressed-column pattern of the bordered collocation matrix (fixed for a mesh size).

    The entries come in the order blocks, T column, p column, periodicity, phase row, border
    row; ``order`` sorts them by column then row, so a matrix is ``csc_matrix((d[order],
    indices, indptr))`` without a COO-to-CSC conversion at every Newton iteration.
    """
    nx = (N * m + 1) * n
    nc = N * m * n
    brows, bcols = col.block_indices(N, m, n)
    ar = np.arange(nc)
    per_r = nc + np.arange(n)
    allx = np.arange(nx)
    r = np.concatenate([brows, ar, ar, per_r, per_r, np.full(nx, nc + n),
                        np.full(nx + 2, nc + n + 1)])
    c = np.concatenate([bcols, np.full(nc, nx), np.full(nc, nx + 1), nx - n + np.arange(n),
                        np.arange(n), allx, np.arange(nx + 2)])
    order = np.lexsort((r, c))
    indices = r[order].astype(np.int32)
    indptr = np.concatenate([[0], np.cumsum(np.bincount(c, minlength=nx + 2))]).astype(np.int32)
    key = c[order].astype(np.int64) * (nx + 2) + indices
    if np.any(np.diff(key) == 0):  # pragma: no cover - a structural invariant
        raise AssertionError("duplicate entries in the collocation pattern")
    return order, indices, indptr, (nx + 2, nx + 2)


# ----------------------------------------------------------------------------------
#: PD and NS are searched for on steps whose ends have the trivial multiplier within this many
#: times floquet_tol of 1 (BP: within floquet_tol).
_FLOQUET_LOOSE = 10.0


def _nontrivial(mu):
    k = flq.trivial_index(mu)
    # slicing rather than np.delete (its generality costs more than the copy of n numbers)
    return np.concatenate((mu[:k], mu[k + 1:])), abs(mu[k] - 1.0)


def _trivial_error(mu):
    return _nontrivial(mu)[1]


def _psi_pd(mu):
    nt, _ = _nontrivial(mu)
    return float(np.real(np.prod((1.0 + nt) / (1.0 + np.abs(nt)))))


@lru_cache(maxsize=16)
def _pairs(k):
    """``np.triu_indices(k, 1)``, cached (read-only): the pairs of the NS test function."""
    i, j = np.triu_indices(k, 1)
    i.flags.writeable = j.flags.writeable = False
    return i, j


def _psi_ns(mu):
    nt, _ = _nontrivial(mu)
    k = nt.size
    if k < 2:
        return 1.0
    i, j = _pairs(k)
    pr = nt[i] * nt[j]
    return float(np.real(np.prod((pr - 1.0) / (1.0 + np.abs(pr)))))


def _critical_multiplier(kind, mu):
    nt, _ = _nontrivial(mu)
    if kind == "PD":
        return nt[np.argmin(np.abs(nt + 1.0))]
    if kind == "NS":
        cx = nt[np.abs(nt.imag) > 1e-8]
        pool = cx if cx.size else nt
        return pool[np.argmin(np.abs(np.abs(pool) - 1.0))]
    return nt[np.argmin(np.abs(nt - 1.0))] if nt.size else 1.0 + 0j


def _extrema(sol, ncol):
    """Max and min of each state over the orbit (dense evaluation + parabolic refinement)."""
    N = sol.mesh.size - 1
    k = 8 * N
    kn = krn.get()
    if kn is not None:
        return kn.orbit_extrema(np.ascontiguousarray(sol.mesh, dtype=float),
                                np.ascontiguousarray(sol.Xn, dtype=float),
                                col.basis(ncol)._coef, ncol, k)
    tau = np.arange(k) / k
    X = col.evaluate(sol.mesh, sol.Xn, tau, ncol)
    out = []
    for sgn in (1.0, -1.0):
        Y = sgn * X
        i = np.argmax(Y, axis=0)
        c = np.arange(X.shape[1])
        y0, ym, yp = Y[i, c], Y[(i - 1) % k, c], Y[(i + 1) % k, c]
        den = yp - 2 * y0 + ym
        with np.errstate(divide="ignore", invalid="ignore"):
            corr = np.where(den < 0, (yp - ym) ** 2 / (8.0 * den), 0.0)
        out.append(sgn * (y0 - corr))
    return out[0], out[1]


def _hopf_data(f_scalar, row, n):
    """x, omega, q from an HB row; q recomputed from a FD Jacobian if missing."""
    try:
        x = np.asarray(row["x"], dtype=float).reshape(-1)
        p = float(row["p"])
    except (KeyError, TypeError, ValueError):
        raise ContinuationError("the Hopf row needs 'p' and 'x'") from None
    if x.size != n:
        raise ContinuationError(f"Hopf row 'x' has {x.size} components, f has {n}")
    omega = None
    if "omega" in row.index and np.isfinite(row["omega"]):
        omega = float(row["omega"])
    elif "period" in row.index and np.isfinite(row["period"]):
        omega = 2 * np.pi / float(row["period"])
    q = row["eigenvector"] if "eigenvector" in row.index else None
    if q is None or omega is None or np.size(q) != n or not np.all(np.isfinite(q)):
        J = fd_jacobian(f_scalar, x, p)
        w, V = np.linalg.eig(J)
        cand = np.flatnonzero(w.imag > 1e-12)
        if cand.size == 0:
            raise ContinuationError("no complex eigenvalue at the Hopf point")
        k = cand[np.argmin(np.abs(w[cand].real))] if omega is None else \
            cand[np.argmin(np.abs(w[cand] - 1j * omega))]
        omega = float(w[k].imag) if omega is None else omega
        q = V[:, k]
    q = np.asarray(q, dtype=complex).reshape(-1)
    if omega < 0:  # q belongs to +i omega by contract; normalise sign conventions
        omega, q = -omega, np.conj(q)
    return x, p, omega, q / np.linalg.norm(q)


def _estimate_period(t, X):
    """Period of a simulated orbit from the first close return to its initial point."""
    scale = np.ptp(X, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    d = np.linalg.norm((X - X[0]) / scale, axis=1)
    if d.max() <= 0:
        raise ContinuationError("orbit is constant (an equilibrium?)")
    far = np.flatnonzero(d > 0.5 * d.max())
    if far.size == 0:
        raise ContinuationError("cannot estimate the period of the orbit")
    rest = np.arange(far[0], d.size)
    i = rest[np.argmin(d[rest])]
    if d[i] > 0.25 * d.max():
        raise ContinuationError(
            "the orbit does not return near its initial point: supply (t, X) covering "
            "at least one full period of a periodic (converged) solution")
    if 0 < i < d.size - 1:
        # parabolic refinement of the return time on d^2 (smooth near the minimum)
        y = d[i - 1:i + 2] ** 2
        tt = t[i - 1:i + 2]
        c = np.polyfit(tt - tt[1], y, 2)
        if c[0] > 0:
            dt = -c[1] / (2 * c[0])
            if abs(dt) <= abs(tt[2] - tt[0]):
                return float(t[i] + dt - t[0])
    return float(t[i] - t[0])


def _check_opts(o):
    for k in ("ntst", "max_points", "adapt_every"):
        if not (isinstance(o[k], (int, np.integer)) and o[k] >= (2 if k == "ntst" else 1)):
            raise ContinuationError(f"{k} must be a positive integer (ntst >= 2), got {o[k]!r}")
    if not (o["p_min"] < o["p_max"]):
        raise ContinuationError(f"need p_min < p_max, got {o['p_min']} >= {o['p_max']}")
    if not (0 < o["ds_min"] <= abs(o["ds"]) <= o["ds_max"]):
        raise ContinuationError("need 0 < ds_min <= |ds| <= ds_max")
    if not (o["newton_tol"] > 0):
        raise ContinuationError("newton_tol must be positive")
    if not (o["period_weight"] >= 0):
        raise ContinuationError("period_weight must be >= 0")
    if not (o["amplitude"] > 0):
        raise ContinuationError("amplitude must be positive")
    tol = o.get("homoclinic_tol")
    if tol is not None and not (math.isfinite(tol) and tol > 0):
        raise ContinuationError(f"homoclinic_tol must be a positive number or None, got {tol!r}")
    growth = o.get("homoclinic_growth", 1.5)
    if not (math.isfinite(growth) and growth > 1.0):
        raise ContinuationError(f"homoclinic_growth must be > 1, got {growth!r}")



def periodic(f, eq=None, hopf=None, *, orbit=None, p0=None, p_min=-np.inf, p_max=np.inf,
             ntst=None, ncol=4, ds=0.05, ds_min=1e-7, ds_max=1.0, max_points=300,
             amplitude=1e-3, period_max=None, adapt_mesh=True, adapt_every=3,
             state_names=None, newton_tol=1e-9, max_newton=None, newton_maxiter=None,
             vectorized=False, jac=None, direction=None, detect=True, mesh_tol=0.1,
             floquet_tol=1e-3, fold_tol=1e-6, stop_at_hopf=True, events=None, ntst_max=None,
             period_weight=1.0, newton="full", homoclinic_tol=None, homoclinic_growth=1.5):
    """Continue a branch of periodic orbits of ``dx/dt = f(x, p)``.

    Three ways to start:

    * ``periodic(f, eq, hopf)``: from a Hopf point, a :class:`SpecialPoint` of
      ``eq.special_points`` or a row (Series) or row label of ``eq.special`` with type 'HB'.
      Predictor ``x_hopf + eps Re(q e^{i omega t})``, ``T = 2 pi / omega``, corrected with
      ``p`` free (AUTO's Hopf start).
    * ``periodic(f, orbit=(t, X), p0=...)``: from a simulated orbit covering about one
      period; the period is estimated from the return to the first point and the orbit
      is Newton-corrected at ``p = p0`` before continuing (by default on both sides of p0).
    * ``periodic(f, branch, pd)``: at a 'PD' point of ``branch`` switch to the
      period-doubled branch (orbit traversed twice plus a multiple of the Floquet
      eigenfunction of the -1 multiplier, period 2T).
    * ``periodic(f, branch, bp)``: at a 'BP' point of ``branch`` switch to the other branch
      of periodic orbits through it (followed both ways unless ``direction`` is given).

    Parameters
    ----------
    f : callable
        ``f(x, p) -> (n,)``; with ``vectorized=True``, ``f(X (n,k), p) -> (n,k)``.
    eq : EquilibriumBranch or PeriodicBranch, optional
        Branch carrying the Hopf point (or, for switching, the PD point).
    hopf : SpecialPoint, pandas.Series or label, optional
        HB point of ``eq``, or PD or BP point of a periodic ``branch``.
    orbit : tuple (t (N,), X (N, n)), optional
        A simulated orbit covering at least one period.
    p0 : float
        Parameter of ``orbit``.
    p_min, p_max : float
        Parameter window; leaving it ends the branch (Status.RANGE_LEFT) with a last
        point located on the boundary.
    ntst, ncol : int
        Mesh intervals (default 40, or twice the parent's for PD switching) and
        collocation points per interval (2..7).
    ds, ds_min, ds_max : float
        Pseudo-arclength step in the norm ``sqrt(int |x|^2 dtau + period_weight T^2 + p^2)``.
    max_points : int
        Maximum number of continuation steps per direction (Status.POINT_LIMIT).
    amplitude : float
        Initial amplitude of the Hopf / PD predictor relative to ``max(1, |x|_inf)``.
    period_max : float, optional
        Stop when the period exceeds this (Status.PERIOD_LIMIT: homoclinic approach); default
        100 times the period of the first orbit (``np.inf``: no limit).
    homoclinic_tol : float, optional
        End the branch at a homoclinic orbit (Status.HOMOCLINIC) once its period has grown by
        the factor ``homoclinic_growth`` (> 1) while ``p`` stayed within a band of width
        ``homoclinic_tol * max(1, |p|)``: the snake of folds in which a family ends at a
        saddle-focus homoclinic orbit, cut where its folds have closed in on one parameter (the
        message gives the band). Default None: only ``period_max`` ends it, as in AUTO-07p.
    homoclinic_growth : float
        See ``homoclinic_tol``.
    adapt_mesh : bool
        Re-equidistribute the mesh every ``adapt_every`` steps.
    adapt_every : int
        Steps between mesh adaptations.
    state_names : list of str, optional
        Names of the states (columns ``max_<s>``, ``min_<s>``).
    newton_tol : float
        Relative tolerance on the Newton update.
    max_newton : int, optional
        Newton iterations per step (default 10).
    newton_maxiter : int, optional
        Alias of ``max_newton``.
    vectorized : bool
        ``f`` accepts ``X`` of shape (n, k).
    jac : callable, optional
        ``jac(x, p) -> (n, n)`` (``(k, n, n)`` when vectorized); default central FD.
    direction : {'both', 'forward', 'backward', 1, -1}, optional
        For an orbit start (default 'both'): which side(s) of ``p0`` to follow ('forward' or
        1: increasing p). Hopf and PD starts follow the new branch away from the bifurcation
        (default 'forward'; 'both' is not meaningful there and is read as 'forward'). A BP
        switch follows the new branch both ways by default; 'forward' starts it along the
        second null direction with its p component positive (where it has none, as at a
        symmetry-breaking pitchfork: its largest component), as for equilibria.
    detect : bool or sequence of {'LPC', 'PD', 'NS', 'BP'}
        Which special points to detect and locate (True: all four; False: none). A type left
        out is not searched for at all (AUTO's ILP = 0 is ``("PD", "NS", "BP")``).
    mesh_tol : float
        When the estimated relative discretisation error (:func:`collocation.error_estimate`)
        of an orbit exceeds this, the mesh is refined to twice the intervals (equidistributed)
        and the branch goes on; with ``ntst_max`` reached it stops with
        Status.MESH_TOO_COARSE. A step that collapses on an orbit whose estimate exceeds
        ``mesh_tol / 10`` is likewise retried on a refined mesh. (The trivial multiplier
        error is reported, not used: near a homoclinic orbit it is amplified by the huge
        unstable multiplier even when the orbit itself is accurate.) ``np.inf``: the estimate
        is only recorded (``points["error_estimate"]``), never refines nor ends the branch;
        with ``ntst_max=ntst`` the mesh keeps its number of intervals and is only
        redistributed, as in AUTO-07p.
    floquet_tol : float
        BP detection is skipped on steps where ``|mu_trivial - 1|`` exceeds this at an end,
        PD and NS detection where it exceeds 10 x this (the multipliers are not reliable
        there; near a homoclinic orbit it grows by orders of magnitude).
    fold_tol : float
        Sign changes of the p-component of the unit tangent are taken as LPC only if
        it exceeds this at one end of the step.
    stop_at_hopf : bool
        Stop with Status.HOPF_REACHED when a branch that grew from a Hopf point shrinks back to
        the starting amplitude (it has reached a Hopf point, e.g. the other end of an LCO bubble).
    newton : {'full', 'chord'}
        The steps' corrector (:class:`~.driver.ContinuationOptions`): 'full' Newton, a fresh
        collocation Jacobian at every iterate, or 'chord', one at the predictor and one at the
        solution (about half the condensations; the steps end elsewhere).
    period_weight : float
        Weight of the period in the arclength metric (AUTO's THL for the period; 0 lets
        branches whose period grows fast, e.g. towards a homoclinic orbit, take long steps).
    ntst_max : int, optional
        Largest number of mesh intervals refinement may reach (default ``4 * ntst``; ``ntst``
        disables refinement).
    events : sequence of Event or dict, optional
        User events ``fun(X, p) -> float`` where ``X`` is the orbit, the node values
        ``(k, n)`` on the collocation mesh (e.g. ``lambda X, p: X[:, 0].max() - 0.3``); sign
        changes are located on the branch and reported in ``special`` (``type`` the label,
        ``x`` the located orbit's nodes); a terminal event ends the branch there.

    Returns
    -------
    PeriodicBranch
    """
    o = dict(p_min=float(p_min), p_max=float(p_max), ncol=ncol, ds=float(ds),
             ds_min=float(ds_min), ds_max=float(ds_max), max_points=max_points,
             amplitude=float(amplitude), period_max=None if period_max is None else float(period_max),
             stop_at_hopf=bool(stop_at_hopf),
             adapt_mesh=bool(adapt_mesh), adapt_every=adapt_every,
             newton_tol=float(newton_tol), detect=_detect_types(detect), mesh_tol=float(mesh_tol),
             floquet_tol=float(floquet_tol), fold_tol=float(fold_tol),
             period_weight=float(period_weight),
             homoclinic_tol=None if homoclinic_tol is None else float(homoclinic_tol),
             homoclinic_growth=float(homoclinic_growth))
    if not callable(f):
        raise ContinuationError("f must be callable f(x, p)")
    if max_newton is None:
        max_newton = newton_maxiter if newton_maxiter is not None else 10
    starts_at_bifurcation = orbit is None
    direction_given = direction  # a BP switch defaults to both ways (below)
    if direction is None:
        direction = "forward" if starts_at_bifurcation else "both"
    order = resolve_direction(direction)
    if starts_at_bifurcation:
        order = (1,)
    col.Basis(ncol)  # validates ncol

    def f_scalar(x, p):
        x = np.asarray(x, dtype=float)
        if vectorized:
            return np.asarray(f(x[:, None], p), dtype=float)[:, 0]
        return np.asarray(f(x, p), dtype=float)

    def setup(n, ntst_default, mesh=None):
        o["ntst"] = ntst_default if ntst is None else ntst
        o["ntst_max"] = 4 * o["ntst"] if ntst_max is None else int(ntst_max)
        _check_opts(o)
        fun = col.ODEFunction(f, n, vectorized, jac)
        pb = _PeriodicProblem(fun, n, ncol, col.uniform_mesh(o["ntst"]) if mesh is None else mesh,
                              o)
        # max_points counts steps; the driver counts points with the start
        opts = ContinuationOptions.build(
            ds=ds, ds_min=ds_min, ds_max=ds_max, max_points=int(max_points) + 1,
            newton_tol=newton_tol, max_newton=max_newton, direction=direction, cos_min=0.5,
            max_dist=np.inf, newton=newton)
        return pb, Driver(pb, opts, events)

    # ---------------- starts ------------------------------------------------------
    if isinstance(eq, PeriodicBranch) and _row_type(eq.special, hopf) == "BP":
        return _switch_at_bp(eq, _get_row(eq.special, hopf, "BP"), setup, o, ncol,
                             resolve_direction(direction_given if direction_given is not None else "both"))
    if isinstance(eq, PeriodicBranch):
        parent = eq
        row = _get_row(parent.special, hopf, "PD")
        idx = int(row["index"])
        s0 = parent._sols[idx]
        n = s0.Xn.shape[1]
        names = parent.state_names
        pb, drv = setup(n, 2 * (s0.mesh.size - 1))
        r, blocks, *_ = col.assemble(pb.fun, s0.mesh, s0.Xn, s0.T, s0.p, ncol)
        S, P = flq.transfer_matrices(blocks)
        mu_pd, V = flq.eigenfunction(S, P, -1.0)
        if abs(mu_pd + 1.0) > 0.05:
            raise ContinuationError(f"no multiplier near -1 at this PD row (nearest {mu_pd:.4g})")
        mesh2 = np.concatenate([0.5 * s0.mesh, 0.5 + 0.5 * s0.mesh[1:]])
        X2 = np.vstack([s0.Xn[:-1], s0.Xn[:-1], s0.Xn[:1]])
        V2 = np.vstack([V[:-1], -V[:-1], V[:1]])
        if o["ntst"] != mesh2.size - 1:
            new = col.adapt_mesh(mesh2, X2, ncol, o["ntst"])
            X2 = col.remesh(mesh2, X2, ncol, new)
            V2 = col.remesh(mesh2, V2, ncol, new)
            mesh2 = new
        pb.set_mesh(mesh2)
        base = _Sol(mesh2, X2, 2.0 * s0.T, s0.p)
        eps = o["amplitude"] * max(1.0, float(np.max(np.abs(s0.Xn))))
        return _run_from_direction(drv, pb, names, ncol, base, V2, eps, phase_src=X2)

    if orbit is not None:
        if eq is not None or hopf is not None:
            raise ContinuationError("give either (eq, hopf), (branch, pd) or orbit=, not several")
        if p0 is None:
            raise ContinuationError("orbit= needs p0=")
        try:
            t, X = orbit
            t = np.asarray(t, dtype=float).reshape(-1)
            X = np.asarray(X, dtype=float)
        except (TypeError, ValueError):
            raise ContinuationError("orbit must be a tuple (t (N,), X (N, n))") from None
        if X.ndim != 2 or X.shape[0] != t.size or t.size < 8:
            raise ContinuationError("orbit must be (t (N,), X (N, n)) with N >= 8")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(X)) and np.all(np.diff(t) > 0)):
            raise ContinuationError("orbit times must be finite and increasing, X finite")
        n = X.shape[1]
        names = _names(state_names, n)
        pb, drv = setup(n, 40)
        p0 = float(p0)
        if not (o["p_min"] <= p0 <= o["p_max"]):
            raise ContinuationError(f"p0={p0} outside [p_min, p_max]")
        _check_f(f_scalar, X[0], p0, n)
        Test = _estimate_period(t, X)
        tau = col.node_times(pb.mesh, ncol)
        spl = CubicSpline(t, X, axis=0)
        Xn = spl(np.minimum(t[0] + tau * Test, t[-1]))
        Xn[-1] = Xn[0]
        return _run_from_orbit(drv, pb, names, ncol, _Sol(pb.mesh, Xn, Test, p0), order)

    if eq is None or hopf is None:
        raise ContinuationError(
            "call periodic(f, eq, hopf_row), periodic(f, branch, pd_row) or "
            "periodic(f, orbit=(t, X), p0=...)")
    special = getattr(eq, "special", None)
    if not isinstance(special, pd.DataFrame):
        raise ContinuationError("eq must have a .special DataFrame")
    row = _get_row(special, hopf, "HB")
    xh = np.asarray(row["x"], dtype=float).reshape(-1) if "x" in row.index else None
    if xh is None:
        raise ContinuationError("the Hopf row has no 'x'")
    n = xh.size
    names = _names(getattr(eq, "state_names", None) or state_names, n)
    pb, drv = setup(n, 40)
    _check_f(f_scalar, xh, float(row["p"]), n)
    xh, ph, omega, q = _hopf_data(f_scalar, row, n)
    tau = col.node_times(pb.mesh, ncol)
    # Re(q e^{i 2 pi tau}): the critical eigen-direction over one period
    D = np.real(q[None, :] * np.exp(2j * np.pi * tau)[:, None])
    base = _Sol(pb.mesh, np.tile(xh, (tau.size, 1)), 2 * np.pi / omega, ph)
    eps = o["amplitude"] * max(1.0, float(np.max(np.abs(xh))))
    return _run_from_direction(drv, pb, names, ncol, base, D, eps, phase_src=D, from_hopf=True)


def _names(names, n):
    if names is None:
        return [f"x{i}" for i in range(n)]
    names = list(names)
    if len(names) != n:
        raise ContinuationError(f"state_names has {len(names)} entries, the state has {n}")
    return names


def _check_f(f_scalar, x, p, n):
    try:
        fx = f_scalar(x, p)
    except Exception as e:  # the user's f failing is an argument error
        raise ContinuationError(f"f(x, p) raised {type(e).__name__}: {e}") from None
    if fx.shape != (n,):
        raise ContinuationError(f"f returned shape {fx.shape}, expected ({n},)")
    if not np.all(np.isfinite(fx)):
        raise ContinuationError("f returned non-finite values at the starting point")


def _row_type(special, key):
    """The ``type`` of a special-point key (SpecialPoint, row or label), or None."""
    try:
        row = _get_row(special, key, None)
    except ContinuationError:
        return None
    return row["type"] if "type" in row.index else None


def _switch_at_bp(parent, row, setup, o, ncol, order):
    """Start the second branch of periodic orbits through a branch point of ``parent``.

    At a simple branch point the collocation system ``G(z) = 0`` (orbit, period, parameter) has
    a two-dimensional null space; bordered with the parent's tangent ``t1`` the matrix
    ``[G_z; w t1]`` is singular with the other branch's direction as null vector. That vector
    is found by inverse iteration with the sparse LU of the bordered matrix (a few solves),
    then the first orbit is corrected at distance ``amplitude * max(1, |x|)`` along it and the
    new branch followed both ways (``order``) like any other.
    """
    idx = int(row["index"])
    s0 = parent._sols[idx]
    n = s0.Xn.shape[1]
    pb, drv = setup(n, s0.mesh.size - 1)
    mesh = s0.mesh
    X0 = s0.Xn
    if o["ntst"] != mesh.size - 1:
        new = col.adapt_mesh(mesh, X0, ncol, o["ntst"])
        X0 = col.remesh(mesh, X0, ncol, new)
        mesh = new
    pb.set_mesh(mesh)
    base = _Sol(mesh, X0, s0.T, s0.p)
    y0 = base.y()
    pb.set_phase(X0, X0)
    # the parent's tangent at the BP: its neighbours on the BP's mesh (central where possible)
    nb = [parent._sols[j] for j in (idx - 1, idx + 1) if 0 <= j < len(parent._sols)]
    if len(nb) < 1:
        raise ContinuationError("branch switching at a periodic BP needs a neighbouring orbit on the parent branch")
    ys = [np.concatenate([col.remesh(q.mesh, q.Xn, ncol, mesh).ravel(), [q.T, q.p]]) for q in nb]
    t1 = (ys[-1] - ys[0]) if len(ys) == 2 else (ys[0] - y0)
    t1 = t1 / math.sqrt(t1 @ (pb.w * t1))
    A = pb.full_matrix(pb.jacobian(y0), pb.w * t1)
    v = np.random.default_rng(0).standard_normal(A.shape[0])
    try:
        lu = splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A")
        for _ in range(4):
            v = lu.solve(v)
            v /= np.linalg.norm(v)
    except RuntimeError:
        # exactly singular in floating point: the null vector from a dense SVD
        v = np.linalg.svd(A.toarray())[2][-1]
    t2 = v / math.sqrt(v @ (pb.w * v))
    # 'forward' as for an equilibrium branch switched onto: a positive p component, or the
    # largest component positive where it has none
    ref = t2[-1] if abs(t2[-1]) > 1e-12 else t2[np.argmax(np.abs(t2))]
    if ref < 0:
        t2 = -t2
    eps = o["amplitude"] * max(1.0, float(np.max(np.abs(X0))))
    names = parent.state_names
    reason = ""
    for _ in range(6):
        Acorr, reason = drv.correct(y0 + eps * t2, pb.w * t2, 0.0, t_ref=t2)
        if Acorr is not None:
            break
        eps *= 0.5
    else:
        return _branch(names, ncol, {1: Run([], [], Status.NEWTON_DIVERGED,
                                             f"first orbit off the branch point did not converge: {reason}")})
    P0 = drv.start(Acorr.z, Acorr.t, Acorr.J)
    return _branch(names, ncol, _runs(drv, P0, order), pb.refinements)


def _get_row(special, key, kind):
    if isinstance(key, SpecialPoint):
        key = key.to_series()
    if isinstance(key, pd.Series):
        row = key
    else:
        try:
            row = special.loc[key]
        except (KeyError, TypeError):
            raise ContinuationError(f"no row {key!r} in .special") from None
        if isinstance(row, pd.DataFrame):
            raise ContinuationError(f"row label {key!r} is not unique")
    if kind is not None and "type" in row.index and row["type"] != kind:
        raise ContinuationError(f"row is of type {row['type']!r}, expected {kind!r}")
    return row



# ----------------------------------------------------------------------------------
_PO_TYPES = ("LPC", "PD", "NS", "BP")


def _detect_types(detect):
    """``detect`` as a tuple of periodic special-point types (True: all, False: none)."""
    if isinstance(detect, (bool, np.bool_)):
        return _PO_TYPES if detect else ()
    if isinstance(detect, str):
        detect = (detect,)
    try:
        out = tuple(str(d).upper() for d in detect)
    except TypeError:
        raise ContinuationError(f"detect must be True, False or a sequence of {_PO_TYPES}, "
                                f"got {detect!r}") from None
    bad = [d for d in out if d not in _PO_TYPES]
    if bad:
        raise ContinuationError(f"detect: unknown periodic special-point type(s) {bad}; "
                                f"use any of {', '.join(_PO_TYPES)}")
    return out


def _run_from_direction(drv, pb, names, ncol, base, D, eps, phase_src, from_hopf=False):
    """First orbit from ``base`` along the node direction ``D`` (Hopf or PD start)."""
    t0 = np.concatenate([D.ravel(), [0.0, 0.0]])
    t0 /= math.sqrt(t0 @ (pb.w * t0))
    y0 = base.y()
    reason = ""
    A = None
    for _ in range(5):
        # phase fixed against the direction (Hopf: base is constant) or the base orbit
        pb.set_phase(phase_src, base.Xn)
        A, reason = drv.correct(y0 + eps * t0, pb.w * t0, 0.0, t_ref=t0)
        if A is not None:
            break
        eps *= 0.5
    if A is None:
        return _branch(names, ncol, {1: Run([], [], Status.NEWTON_DIVERGED,
                                             f"first orbit did not converge: {reason}")})
    # the tangent is oriented along t0 (amplitude increasing)
    P0 = drv.start(A.z, A.t, A.J)
    if from_hopf:
        pb.hopf_level = P0.data["row"][4]
    return _branch(names, ncol, _runs(drv, P0, (1,)), pb.refinements)


def _run_from_orbit(drv, pb, names, ncol, guess, order):
    o = pb.o
    y0 = guess.y()
    row = np.zeros(y0.size)
    row[-1] = 1.0  # p fixed at p0

    def fixed_p(y):
        X = y[:pb.nx].reshape(pb.Nn, pb.n)
        pb.set_phase(X, X)
        return drv.correct(y, row, 0.0, t_ref=row, max_newton=20)

    A, reason = fixed_p(y0)
    if A is not None and o["adapt_mesh"]:
        for _ in range(2):
            A2, reason = fixed_p(pb.remesh(A).z)
            if A2 is None:
                break
            A = A2
    if A is None:
        return _branch(names, ncol, {order[0]: Run([], [], Status.NEWTON_DIVERGED,
                                                   f"correction of the supplied orbit failed: {reason}")})
    # the tangent of the fixed-p system has t_p > 0: 'forward' is increasing p
    P0 = drv.start(A.z, A.t, A.J)
    return _branch(names, ncol, _runs(drv, P0, order), pb.refinements)


def _runs(drv, P0, order):
    """One run per direction from the start ``P0`` (each on its own copy of the mesh state)."""
    pb = drv.pb
    mesh0 = pb.mesh.copy()
    runs = {}
    for d in order:
        pb.set_mesh(mesh0)
        runs[d] = drv.run(replace(P0, t=d * P0.t, data=dict(P0.data)))
        if runs[d].closed:
            break  # a closed family: the other direction would go round the same loop
    return runs


def _branch(names, ncol, runs, refinements=()):
    br = PeriodicBranch(names, ncol)
    if len(runs) == 1:
        # one direction: the points in the order they were computed, from the start on
        (r,) = runs.values()
        pts, sps = r.points, r.special
    else:
        pts, sps, _ = join_runs(runs)
    for P in pts:
        br._rows.append(P.data["row"])
        br._sols.append(P.data["sol"])
    counts = {}
    for s in sps:
        counts[s.type] = counts.get(s.type, 0) + 1
        s.label = f"{s.type}{counts[s.type]}"
    br.special_points = sps
    br.refinements = list(refinements)
    order = list(runs)
    names_ = {1: "forward", -1: "backward"}
    br.statuses = {names_[d]: runs[d].status for d in order}
    if len(order) == 1:
        message = runs[order[0]].message
    else:
        message = "; ".join(f"{names_[d]}: {runs[d].status.value} ({runs[d].message})"
                            for d in order)
    br._finish(runs[order[0]].status, message)
    return br
