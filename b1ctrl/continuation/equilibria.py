"""One-parameter continuation of equilibria of ``dx/dt = f(x, p)`` with LP/HB/BP detection.

Pseudo-arclength continuation (Keller 1977; Allgower & Georg 1990, ch. 2) of the curve
``f(x, p) = 0`` in ``(x, p)``: tangent from the null vector of ``[f_x, f_p]``, Newton corrector
on the bordered system, adaptive step. At every point the eigenvalues of ``f_x`` give stability;
test functions (tangent p-component for folds, determinant of the augmented Jacobian for branch
points, eigenvalue crossings for Hopf points) are monitored, and each sign change is located by
Brent's method along the branch and refined by Newton on a defining system
(:mod:`.testfunctions`). Hopf points carry the first Lyapunov coefficient (:mod:`.normal_forms`).

References
----------
Doedel, E. J. et al. *AUTO-07p: Continuation and bifurcation software for ODEs* (manual).
Kuznetsov, Yu. A. (2004). *Elements of Applied Bifurcation Theory*, 3rd ed., ch. 10.
Allgower, E. L. & Georg, K. (1990). *Numerical Continuation Methods*. Springer.
"""
from __future__ import annotations

import inspect
import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import pandas as pd

from ._common import ContinuationError, Status
from .driver import (ContinuationOptions, Crossing, DenseProblem, Driver, Point, Run, join_runs,
                     resolve_direction)
from .results import BranchResult, SpecialPoint, special_frame
from .normal_forms import lyapunov_from_system
from .testfunctions import (FunctionSystem, bp_system, critical_pair, fold_borders,
                            fold_system, hopf_normalise, hopf_system, newton_square)

__all__ = ["equilibria", "EquilibriumBranch"]


# =============================================================================== result
@dataclass
class EquilibriumBranch(BranchResult):
    """A branch of equilibria with stability and special points.

    Attributes
    ----------
    points : pandas.DataFrame
        One row per point in arclength order: ``p``, the states, ``stable``, ``n_unstable``,
        ``arclength``, ``residual``.
    special : pandas.DataFrame
        ``type`` ('LP', 'HB', 'BP'), ``p``, ``x`` (ndarray), ``period`` and ``omega`` (HB),
        ``l1`` (HB first Lyapunov coefficient), ``eigenvector`` (HB: complex ``q``, ``|q| = 1``,
        ``A q = i omega q``), ``null_vector`` (LP), ``tangents`` (BP: the two branch directions
        in ``(x, p)``), ``residual`` (max-norm of the defining system after refinement),
        ``refined``, ``index`` (last branch point before the special point), ``arclength``.
    special_points : list of SpecialPoint
        The same points as objects (branch switching accepts them).
    status : Status
        Status of the first direction run (``statuses`` holds one per direction).
    """

    x: np.ndarray
    p: np.ndarray
    eigenvalues: np.ndarray
    state_names: list
    residuals: np.ndarray
    tangents: np.ndarray
    warnings: list = field(default_factory=list)
    special_points: list = field(default_factory=list)
    _ctx: dict = field(default=None, repr=False)

    def to_pandas(self):
        """The special points as a DataFrame (the same table as :attr:`special`)."""
        return special_frame(self.special_points, EQ_COLUMNS)

    def __len__(self):
        return self.p.size

    def eigenvalues_at(self, i):
        """Eigenvalues of ``f_x`` at point ``i`` (sorted by real part, descending)."""
        return self.eigenvalues[i].copy()

    def switch(self, bp_row, **options):
        """Continue the other branch through a branch point.

        Parameters
        ----------
        bp_row : SpecialPoint or pandas.Series or int
            A 'BP' point of :attr:`special_points`, a row of :attr:`special`, or its position.
        **options
            Overrides of the options used for this branch (``p_min``, ``ds``, ...). The
            direction is not inherited: the new branch is followed on both sides of the branch
            point unless ``direction`` is given (the parent's direction refers to its own start).

        Returns
        -------
        EquilibriumBranch
        """
        ctx = dict(self._ctx)
        ctx["direction"] = "both"
        if "directions" in options and "direction" not in options:
            ctx.pop("direction")
        ctx.update(options)
        f = ctx.pop("f")
        return equilibria(f, branch=self, bp=bp_row, **ctx)

    def __repr__(self):
        kinds = ", ".join(f"{t}@{p:.6g}" for t, p in zip(self.special.get("type", []),
                                                         self.special.get("p", [])))
        return (f"EquilibriumBranch({self.p.size} points, p in [{self.p.min():.6g}, "
                f"{self.p.max():.6g}], special: [{kinds}], status: {self.message})")


# =============================================================================== helpers
def _sorted_eigs(Jx):
    """Eigenvalues of a stack (N, n, n), sorted by real part then imaginary part, descending."""
    lam = np.linalg.eigvals(Jx)
    order = np.lexsort((-lam.imag, -lam.real), axis=-1)
    return np.take_along_axis(lam, order, axis=-1)


def _check_start(sys, x0, p0, tol, maxit):
    """Newton in ``x`` at fixed ``p0``; raises :class:`ContinuationError` with a diagnosis."""
    n = sys.n
    pr = np.array([p0])
    x = x0.copy()
    f = sys.F(x, pr)
    if not np.all(np.isfinite(f)):
        raise ContinuationError(f"f(x0, p0) is not finite at p0={p0:g}: {f}")
    fscale = max(1.0, float(np.max(np.abs(f))))
    for _ in range(max(maxit, 30)):
        A = sys.jac(x, pr)[:, :n]
        if not np.all(np.isfinite(A)):
            raise ContinuationError(f"Jacobian of f is not finite near x={x} at p0={p0:g}")
        dx = np.linalg.lstsq(A, -f, rcond=None)[0]
        # Damp to a modest trust region: a start far from equilibrium should fail cleanly.
        lim = 1.0 + np.max(np.abs(x))
        if np.max(np.abs(dx)) > lim:
            dx *= lim / np.max(np.abs(dx))
        x = x + dx
        f = sys.F(x, pr)
        if not np.all(np.isfinite(f)):
            break
        if (np.max(np.abs(dx)) <= tol * (1 + np.max(np.abs(x)))
                or np.max(np.abs(f)) <= tol * 1e-2 * fscale):
            if np.max(np.abs(f)) <= 1e-6 * fscale:
                return x
    raise ContinuationError(
        f"Newton found no equilibrium near x0 at p0={p0:g} (last |f|={np.max(np.abs(f)):.3g}); "
        "give a better starting guess")


# =============================================================================== the problem
class _EquilibriumProblem(DenseProblem):
    """``f(x, p) = 0`` in ``z = (x, p)`` for the driver: LP, BP and HB test functions."""

    def __init__(self, sys, weights, bounds, detect, stability_tol, newton_tol, lyapunov,
                 switching):
        n = sys.n
        super().__init__(lambda z: sys.F(z[:n], z[n:]), lambda z: sys.jac(z[:n], z[n:]),
                         weights, bounds, p_index=n)
        self.sys, self.n = sys, n
        self.detect = detect
        self.stability_tol = stability_tol
        self.newton_tol = newton_tol
        self.lyapunov = lyapunov
        self.switching = switching
        self.warnings = []

    def describe(self, P):
        n = self.n
        A = P.J[:, :n]
        lam = np.linalg.eigvals(A)
        lam = lam[np.lexsort((-lam.imag, -lam.real))]  # by real part, then imaginary, descending
        # array methods rather than np.max/np.sum/np.vstack: the same numbers without numpy's
        # dispatch wrappers, which cost more than the work on an n x n matrix (every point)
        anorm = float(np.abs(A).sum(axis=1).max())
        rtol = self.stability_tol * max(1.0, anorm)
        itol = 1e-8 * max(1.0, anorm)
        unst = lam.real > rtol
        M = np.empty((n + 1, n + 1))
        M[:n] = P.J
        M[n] = P.t
        P.data.update(lam=lam, itol=itol, n_unst=int(unst.sum()),
                      n_cplx=int((unst & (np.abs(lam.imag) > itol)).sum()),
                      bpdet=float(np.linalg.det(M)))

    def event_args(self, P):
        return P.z[:self.n].copy(), float(P.z[self.n])

    def crossings(self, A, B, first):
        n, out = self.n, []
        # The start of a switched branch is the branch point itself (reported on the parent
        # branch): both the fold and the branch-point tests are degenerate there.
        skip = self.switching and first
        if "LP" in self.detect and not skip and A.t[n] * B.t[n] < 0:
            out.append(Crossing("LP", lambda Z: Z.t[n], A.t[n], B.t[n], tol=1e-6, warm=True))
        a, b = A.data["bpdet"], B.data["bpdet"]
        if "BP" in self.detect and not skip and a * b < 0:
            out.append(Crossing("BP", lambda Z: float(np.linalg.det(np.vstack([Z.J, Z.t]))),
                                a, b, tol=1e-8))
        da, db = A.data, B.data
        if "HB" in self.detect and da["n_cplx"] != db["n_cplx"] and \
                np.sign(db["n_cplx"] - da["n_cplx"]) == np.sign(db["n_unst"] - da["n_unst"]):
            ka = critical_pair(da["lam"], da["itol"])
            kb = critical_pair(db["lam"], da["itol"])
            pa = np.nan if ka is None else float(da["lam"][ka].real)
            pb = np.nan if kb is None else float(db["lam"][kb].real)
            if ka is None or kb is None or pa * pb > 0:
                self.warnings.append(f"possible Hopf point between p={A.z[n]:.8g} and "
                                     f"{B.z[n]:.8g} could not be refined")
            else:
                itol = da["itol"]

                def psi(Z):
                    lam = np.linalg.eigvals(Z.J[:, :n])
                    k = critical_pair(lam, itol)
                    return np.nan if k is None else float(lam[k].real)

                out.append(Crossing("HB", psi, pa, pb, tol=1e-6, warm=True))
        return out

    def refine(self, c, Z, A, B):
        span = math.sqrt(float(np.sum(self.w * (B.z - A.z) ** 2)))
        if c.kind == "LP":
            return _refine_lp(self.sys, Z.z, Z.J, span, self.w, self.newton_tol)
        if c.kind == "BP":
            return _refine_bp(self.sys, Z.z, Z.J, A.z, B.z, span, self.w, self.newton_tol)
        sp = _refine_hb(self.sys, Z.z, Z.J, A.data["itol"], span, self.w, self.newton_tol,
                        self.lyapunov)
        if sp is None:
            self.warnings.append(f"possible Hopf point between p={A.z[self.n]:.8g} and "
                                 f"{B.z[self.n]:.8g} could not be refined")
        return sp


EQ_COLUMNS = ["type", "p", "x", "period", "omega", "l1", "residual", "refined", "index",
              "arclength", "eigenvector", "null_vector", "tangents"]


def _as_row(row, branch, kind):
    """A special point given as a SpecialPoint, a pandas row or a positional index."""
    if isinstance(row, (int, np.integer)):
        if branch is None:
            raise ContinuationError(f"a positional {kind} index needs the branch")
        sps = getattr(branch, "special_points", None)
        row = sps[int(row)] if sps else branch.special.iloc[int(row)]
    return row


# =============================================================================== main API
def equilibria(f, x0=None, p0=None, p_min=-np.inf, p_max=np.inf, jac=None, state_names=None,
               *, vectorized=False, dfdp=None, ds=0.01, ds_min=1e-8, ds_max=0.5,
               max_points=2000, newton_tol=1e-10, max_newton=12, direction=None,
               directions=None, detect=("LP", "HB", "BP"), scale=None, lyapunov=True,
               stability_tol=1e-9, branch=None, bp=None, events=None, options=None):
    """Continue a branch of equilibria of ``dx/dt = f(x, p)`` in the scalar parameter ``p``.

    Parameters
    ----------
    f : callable
        ``f(x, p) -> (n,)``.
    x0 : array_like (n,)
        Guess of an equilibrium at ``p0`` (Newton-corrected first).
    p0 : float
        Starting parameter value, inside ``[p_min, p_max]``.
    p_min, p_max : float
        Parameter range; the branch stops (exactly on the boundary) when it leaves it.
    jac : callable, optional
        ``jac(x, p) -> (n, n)``; central differences otherwise.
    state_names : list of str, optional
        Column names of the states (default ``x0 .. x{n-1}``).
    vectorized : bool
        ``f`` accepts ``X`` of shape (n, k) and returns (n, k); used for batched differences.
    dfdp : callable, optional
        ``dfdp(x, p) -> (n,)``.
    ds, ds_min, ds_max : float
        Initial, minimal and maximal pseudo-arclength step (in the scaled metric).
    max_points : int
        Maximum number of points per direction (the start included).
    newton_tol : float
        Newton stops when the max-norm of the update is below ``newton_tol * (1 + |z|)``.
    max_newton : int
        Maximum Newton iterations per step.
    direction : {'both', 'forward', 'backward', 1, -1}
        Default 'both': both sides of ``p0``, joined into one branch. 'forward' (1) starts
        with increasing ``p`` (at a start on a fold: along the tangent). On a switched branch
        (``bp``) it starts along the second null direction (orthogonal to the parent branch)
        with its ``p`` component positive, or, where it has none (a pitchfork), its largest
        component; the branch itself may then turn to decreasing ``p`` where it crosses the
        parent obliquely.
    directions : str, optional
        Alias of ``direction`` (the name used before the option vocabulary was unified).
    detect : sequence of {'LP', 'HB', 'BP'}
        Built-in special points to locate.
    scale : array_like (n+1,), optional
        Typical magnitudes of ``(x, p)``; the arclength metric uses ``dz / scale``.
    lyapunov : bool
        Compute the first Lyapunov coefficient at Hopf points.
    stability_tol : float
        An eigenvalue is unstable if ``Re > stability_tol * max(1, |f_x|_inf)``.
    branch : EquilibriumBranch, optional
        Parent branch for branch switching (with ``bp``).
    bp : SpecialPoint or pandas.Series or int, optional
        Branch switching: start at this branch point of ``branch`` along the second tangent
        (orthogonal to the first within the null space of ``[f_x, f_p]``).
    events : sequence of Event or dict, optional
        User events ``{"label": str, "fun": fun(x, p) -> float, "terminal": bool}``: each sign
        change of ``fun`` along the branch is located (Brent's method on the branch) and reported
        in ``special`` with ``type`` the label and ``x`` the located state; a terminal event
        ends the branch there (:attr:`Status.TERMINAL_EVENT`).
    options : ContinuationOptions, optional
        Driver options as one object; explicit keywords given here override it.

    Returns
    -------
    EquilibriumBranch

    Raises
    ------
    ContinuationError
        Bad arguments, non-finite ``f`` at the start, ``p0`` outside the range, or no
        equilibrium near ``x0``.
    """
    if direction is None:
        direction = directions if directions is not None else "both"
    opts = dict(p_min=p_min, p_max=p_max, jac=jac, state_names=state_names,
                vectorized=vectorized, dfdp=dfdp, ds=ds, ds_min=ds_min, ds_max=ds_max,
                max_points=max_points, newton_tol=newton_tol, max_newton=max_newton,
                direction=direction, detect=detect, scale=scale, lyapunov=lyapunov,
                stability_tol=stability_tol, events=events)
    if not callable(f):
        raise ContinuationError("f must be callable as f(x, p)")
    switching = bp is not None
    if switching:
        if branch is None:
            raise ContinuationError("branch switching needs branch=<EquilibriumBranch> and bp=<row>")
        bp = _as_row(bp, branch, "BP")
        if bp["type"] != "BP":
            raise ContinuationError(f"branch switching needs a 'BP' row, got {bp['type']!r}")
        x0 = np.asarray(bp["x"], dtype=float)
        p0 = float(bp["p"])
        if state_names is None:
            state_names = branch.state_names
            opts["state_names"] = state_names
    if x0 is None or p0 is None:
        raise ContinuationError("x0 and p0 are required")
    x0 = np.asarray(x0, dtype=float)
    if x0.ndim != 1 or x0.size == 0:
        raise ContinuationError(f"x0 must be a non-empty 1-D array, got shape {x0.shape}")
    n = x0.size
    try:
        p0 = float(p0)
    except (TypeError, ValueError):
        raise ContinuationError(f"p0 must be a float, got {p0!r}") from None
    if not np.isfinite(p0) or not np.all(np.isfinite(x0)):
        raise ContinuationError("x0 and p0 must be finite")
    if not p_min <= p_max:
        raise ContinuationError(f"p_min={p_min} must not exceed p_max={p_max}")
    if not (p_min <= p0 <= p_max):
        raise ContinuationError(f"p0={p0:g} lies outside [p_min, p_max]=[{p_min:g}, {p_max:g}]")
    o = ContinuationOptions.build(
        None if options is None else asdict(options),
        **_explicit(equilibria, options, ds=ds, ds_min=ds_min, ds_max=ds_max,
                    max_points=max_points, newton_tol=newton_tol, max_newton=max_newton,
                    direction=None if direction == "both" and directions is None else direction))
    order = resolve_direction(o.direction)
    detect = tuple(d.upper() for d in detect)
    bad = set(detect) - {"LP", "HB", "BP"}
    if bad:
        raise ContinuationError(f"unknown special point types in detect: {sorted(bad)}")
    if state_names is None:
        state_names = [f"x{i}" for i in range(n)]
    state_names = list(state_names)
    if len(state_names) != n:
        raise ContinuationError(f"state_names has {len(state_names)} names for {n} states")
    if scale is None:
        sc = np.ones(n + 1)
    else:
        sc = np.asarray(scale, dtype=float).reshape(-1)
        if sc.size != n + 1 or np.any(sc <= 0) or not np.all(np.isfinite(sc)):
            raise ContinuationError(f"scale must hold {n + 1} positive numbers (x and p)")

    sys = FunctionSystem(f, n, 1, jac=jac, dfdp=dfdp, vectorized=vectorized)
    try:
        f0 = sys.F(x0, [p0])
    except ContinuationError:
        raise
    except Exception as exc:  # the user's f failed: report it as a bad argument
        raise ContinuationError(f"f(x0, p0) raised {type(exc).__name__}: {exc}") from exc
    if not np.all(np.isfinite(f0)):
        raise ContinuationError(f"f(x0, p0) is not finite at p0={p0:g}: {f0}")

    pb = _EquilibriumProblem(sys, 1.0 / sc**2, [(n, p_min, p_max)], detect, stability_tol,
                             newton_tol, lyapunov, switching)
    drv = Driver(pb, o, events)
    if switching:
        z0 = np.concatenate([x0, [p0]])
        t_second = np.asarray(bp["tangents"][1], dtype=float)
        t_second = t_second / drv.wnorm(t_second)
        # 'forward': the second null direction with a positive p component, or its largest
        # component positive where it has none (documented under ``direction``)
        ref = (t_second[n] if abs(t_second[n]) > 1e-12
               else t_second[np.argmax(np.abs(t_second))])
        J0 = pb.jacobian(z0)
        P0 = Point(z0, -t_second if ref < 0 else t_second, J0)
        pb.describe(P0)
    else:
        x0 = _check_start(sys, x0, p0, newton_tol, max_newton)
        z0 = np.concatenate([x0, [p0]])
        J0 = pb.jacobian(z0)
        t0 = pb.null_tangent(J0)
        # 'forward' means increasing p; at a fold use the sign of the largest component.
        ref = t0[n] if abs(t0[n]) > 1e-12 else t0[np.argmax(np.abs(t0))]
        P0 = drv.start(z0, -t0 if ref < 0 else t0, J0)

    runs = {}
    for d in order:
        if d == -1 and 1 in runs and runs[1].closed:
            # An isola is complete after one pass; the other direction would retrace it.
            runs[d] = Run([replace(P0, t=-P0.t)], [], Status.LOOP_CLOSED,
                          "not needed: branch closed in the forward direction")
            continue
        runs[d] = drv.run(replace(P0, t=d * P0.t, data=dict(P0.data)), free_first=switching)
    pts, sps, istart = join_runs(runs)

    Z = np.array([P.z for P in pts])
    T = np.array([P.t for P in pts])
    N = Z.shape[0]
    if switching and N > 1:
        # The start direction of a switched branch is not its tangent: report the chord.
        j = istart + 1 if istart + 1 < N else istart - 1
        chord = (Z[j] - Z[istart]) * (1 if j > istart else -1)
        T[istart] = chord / drv.wnorm(chord)
    lam = np.array([P.data["lam"] for P in pts])
    n_unst = np.array([P.data["n_unst"] for P in pts])
    residuals = np.array([float(np.max(np.abs(pb.residual(z)))) for z in Z])
    steps = np.sqrt(np.sum(pb.w * np.diff(Z, axis=0) ** 2, axis=1))
    arcl = np.concatenate([[0.0], np.cumsum(steps)])

    points = pd.DataFrame({"p": Z[:, n]})
    for i, name in enumerate(state_names):
        points[name] = Z[:, i]
    points["stable"] = n_unst == 0
    points["n_unstable"] = n_unst
    points["arclength"] = arcl
    points["residual"] = residuals
    points["newton_iterations"] = [P.iters for P in pts]

    for s in sps:
        s.arclength = arcl[s.index] + drv.wnorm(s.z - Z[s.index])
    sps.sort(key=lambda s: s.arclength)
    _label(sps)
    statuses = {_DIRNAME[d]: runs[d].status for d in order}
    message = "; ".join(f"{_DIRNAME[d]}: {runs[d].status.value} ({runs[d].message})"
                        for d in order)
    ctx = dict(opts, f=f)
    return EquilibriumBranch(points=points, special=special_frame(sps, EQ_COLUMNS),
                             status=statuses[_DIRNAME[order[0]]], statuses=statuses,
                             message=message, x=Z[:, :n].copy(), p=Z[:, n].copy(),
                             eigenvalues=lam, state_names=state_names, residuals=residuals,
                             tangents=T, warnings=pb.warnings, special_points=sps, _ctx=ctx)


_DIRNAME = {1: "forward", -1: "backward"}


def _explicit(fun, options, **kw):
    """The keywords to lay over ``options``: all of them without an options object, else only
    those given a value other than ``fun``'s default (an options object is not overridden by
    defaults)."""
    if options is None:
        return kw
    sig = inspect.signature(fun).parameters
    return {k: v for k, v in kw.items() if v is not None and v != sig[k].default}


def _label(sps):
    """Running labels per type along the branch: LP1, LP2, HB1, ..."""
    count = {}
    for s in sps:
        count[s.type] = count.get(s.type, 0) + 1
        s.label = f"{s.type}{count[s.type]}"


# =============================================================================== refinements
def _base_point(kind, z, n, residual, refined, J=None):
    lam = None if J is None else _sorted_eigs(J[None, :, :n])[0]
    return SpecialPoint(type=kind, p=float(z[n]), x=z[:n].copy(), residual=float(residual),
                        refined=bool(refined), eigenvalues=lam, z=np.array(z))


def _wnorm(w, v):
    return math.sqrt(float(np.sum(w * v * v)))


def _refine_lp(sys, zl, Jl, span, w, tol):
    """Refine a located fold by Newton on the minimally augmented system ``f = 0, g = 0``."""
    n = sys.n
    b, c = fold_borders(Jl[:, :n])
    rj = lambda z: fold_system(sys, z[:n], z[n:], b, c)[:2]
    zr, ok, r = newton_square(rj, zl, tol=tol, maxit=20)
    if not ok or _wnorm(w, zr - zl) > 10 * span:
        zr = zl
        r = float(np.max(np.abs(rj(zl)[0])))
    _, _, v, _ = fold_system(sys, zr[:n], zr[n:], b, c)
    sp = _base_point("LP", zr, n, r, ok, sys.jac(zr[:n], zr[n:]))
    sp.null_vector = v / np.linalg.norm(v)
    return sp


def _refine_bp(sys, zl, Jl, za, zb, span, w, tol):
    """Refine a located branch point by Newton on Moore's system; the second branch direction
    is the null vector of ``[f_x f_p]`` orthogonal to the branch tangent."""
    n = sys.n
    U, _, _ = np.linalg.svd(Jl)
    phi = U[:, -1]
    y0 = np.concatenate([zl, phi, [0.0]])
    rj = lambda y: bp_system(sys, y[:n], y[n], y[n + 1:2 * n + 1], y[2 * n + 1])
    y, ok, r = newton_square(rj, y0, tol=tol, maxit=20)
    zr = y[:n + 1]
    if not ok or _wnorm(w, zr - zl) > 10 * span:
        zr, ok = zl, False
        r = float(np.max(np.abs(rj(y0)[0])))
    J = sys.jac(zr[:n], zr[n:])
    _, _, Vt = np.linalg.svd(J)
    Nsp = Vt[-2:].T  # basis of the (two-dimensional) null space at the branch point
    t1 = Nsp @ (Nsp.T @ (zb - za))
    t1 /= np.linalg.norm(t1)
    # Gram-Schmidt within the null space: the second direction is orthogonal to the branch.
    cand = [Nsp[:, 0], Nsp[:, 1]]
    cand.sort(key=lambda v: -abs(np.linalg.norm(v - (v @ t1) * t1)))
    t2 = cand[0] - (cand[0] @ t1) * t1
    t2 /= np.linalg.norm(t2)
    sp = _base_point("BP", zr, n, r, ok, J)
    sp.tangents = (t1, t2)
    return sp


def _refine_hb(sys, zl, Jl, imag_tol, span, w, tol, lyapunov):
    """Refine a located Hopf point by Newton on the extended system; a neutral saddle (real
    pair) is never reported."""
    n = sys.n
    lam, V = np.linalg.eig(Jl[:, :n])
    k = critical_pair(lam, imag_tol)
    if k is None:
        return None
    omega = float(lam[k].imag)
    q = hopf_normalise(V[:, k])
    c = q.real / (q.real @ q.real)
    y0 = np.concatenate([zl, [omega], q.real, q.imag])

    def rj(y):
        return hopf_system(sys, y[:n], y[n:n + 1], y[n + 1], y[n + 2:2 * n + 2], y[2 * n + 2:], c)

    y, ok, r = newton_square(rj, y0, tol=tol, maxit=20)
    if not ok or y[n + 1] <= imag_tol or _wnorm(w, y[:n + 1] - zl) > 10 * span:
        # Keep the located (unrefined) point rather than losing the Hopf point altogether.
        y, ok = y0, False
        r = float(np.max(np.abs(rj(y0)[0])))
    zr = y[:n + 1]
    omega = float(y[n + 1])
    q = hopf_normalise(y[n + 2:2 * n + 2] + 1j * y[2 * n + 2:])
    sp = _base_point("HB", zr, n, r, ok, sys.jac(zr[:n], zr[n:]))
    sp.omega, sp.period, sp.eigenvector = omega, 2 * np.pi / omega, q
    if lyapunov:
        try:
            sp.l1 = lyapunov_from_system(sys, zr[:n], zr[n:], omega=omega, q=q)
        except (np.linalg.LinAlgError, ContinuationError):
            sp.l1 = np.nan
    return sp
