"""The one pseudo-arclength driver of the engine: predictor, corrector, step control, events.

Equilibria, periodic orbits and two-parameter curves are all curves ``G(z) = 0`` with
``G: R^{N+1} -> R^N``. A *problem* (:class:`Problem`) knows its curve: the residual, its
Jacobian, how to solve the bordered linear system, the arclength metric, its test functions
and how to refine a located special point. The :class:`Driver` owns everything else, in the
manner of scipy's ``OdeSolver``: the tangent predictor, the Newton corrector on the
pseudo-arclength hyperplane (Keller 1977), step-size control with retries of a failed step at
half the step before giving up, exact stops on parameter bounds, location of every sign change
of a test function or user event by Brent's method along the branch, loop closure, status and
message.

References
----------
Allgower, E. L. & Georg, K. (1990). *Numerical Continuation Methods*. Springer, ch. 2, 9.
Doedel, E. J. et al. *AUTO-07p: Continuation and bifurcation software for ODEs* (manual).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from ._common import ContinuationError, Status
from .results import SpecialPoint, as_events

__all__ = ["ContinuationOptions", "Problem", "DenseProblem", "Driver", "Point", "Crossing",
           "Run", "join_runs", "resolve_direction"]


#: Relative arclength (of the first step) next to the start of a run within which a located
#: zero is taken as the start point's own and dropped (see :meth:`Driver.detect`).
_START_ZONE = 1e-9
#: Consecutive location trials without halving the smallest |test value| after which the
#: location of a test function with a noise floor stops (:meth:`Driver.locate`), where that value
#: is below _STALL_LEVEL of the end values (or the bracket still ends at the step's end).
_STALL = 4
_STALL_LEVEL = 1e-4
#: |test value| below this fraction of its end values ends a location: the zero is then within
#: about 1e-8 of the step in arclength (the test functions are linear in s near their zeros).
_VALUE_TOL = 1e-8
#: At most this many chord iterations with a location's previous factorisation before a
#: trial's Newton takes fresh Jacobians (Driver.correct, F0).
_CHORD_MAX = 6
#: At most this many chord updates in a step's corrector (``newton="chord"``) before it gives the
#: step to full Newton.
_CHORD_STEP_MAX = 12


# =============================================================================== options
@dataclass
class ContinuationOptions:
    """Options of the arclength driver (one vocabulary for every branch type).

    Attributes
    ----------
    ds, ds_min, ds_max : float
        Initial, smallest and largest pseudo-arclength step (in the problem's metric).
    max_newton : int
        Newton iterations per corrector call (alias ``newton_maxiter``).
    newton_tol : float
        Newton converges when ``max|dz| <= newton_tol * (1 + max|z|)``.
    max_points : int
        Points per direction, the start included; located special points inserted as rows
        (periodic branches) are not counted, so that the limit counts steps as AUTO's NMX.
    direction : {'both', 'forward', 'backward', 1, -1}
        'forward' (or 1) starts towards increasing parameter, 'backward' (-1) towards
        decreasing; 'both' runs both and joins them into one branch (start point once).
    cos_min : float
        A step is retried smaller when the cosine between consecutive tangents falls below this
        (guards against jumping between branches).
    max_dist : float
        A step is retried smaller when the corrector moved more than ``max_dist * ds``.
    newton : {'full', 'chord'}
        Corrector of the steps of problems whose Jacobian comes with the residual (periodic
        orbits). 'full' (default): a fresh Jacobian at every iterate. 'chord': one Jacobian
        at the predictor, chord iterations with its factorisation, a fresh Jacobian at the
        solution (its tangent and test functions); the step size follows the iteration count
        full Newton would have needed, estimated from the first two updates, and a chord that
        contracts by less than half per update gives the step to full Newton. About half the
        Jacobians per step, but the steps end elsewhere, and on branches whose special points
        lie closer together than a step (a PD next to a fold) that can change what is found
        (see README). Problems with dense Jacobians (equilibria, two-parameter curves) always
        reuse theirs while Newton converges fast.
    """

    ds: float = 0.01
    ds_min: float = 1e-8
    ds_max: float = 0.5
    max_newton: int = 12
    newton_tol: float = 1e-10
    max_points: int = 2000
    direction: object = "both"
    cos_min: float = 0.9
    max_dist: float = 2.0
    newton: str = "full"

    ALIASES = {"newton_maxiter": "max_newton", "directions": "direction"}

    @classmethod
    def build(cls, defaults=None, **kw):
        """Options from keyword arguments, with aliases and validation.

        Parameters
        ----------
        defaults : dict, optional
            Branch-type defaults, overridden by ``kw``.
        **kw
            Option values; ``None`` means "the default"; ``newton_maxiter`` and ``directions``
            are accepted as aliases of ``max_newton`` and ``direction``.

        Returns
        -------
        ContinuationOptions

        Raises
        ------
        ContinuationError
            Unknown option or inconsistent step sizes.
        """
        vals = dict(defaults or {})
        names = {f.name for f in fields(cls)}
        for k, v in kw.items():
            k = cls.ALIASES.get(k, k)
            if k not in names:
                raise ContinuationError(f"unknown continuation option {k!r}")
            if v is not None:
                vals[k] = v
        o = cls(**vals)
        o.ds, o.ds_min, o.ds_max = float(o.ds), float(o.ds_min), float(o.ds_max)
        if not (0 < o.ds_min <= abs(o.ds) <= o.ds_max):
            raise ContinuationError("need 0 < ds_min <= ds <= ds_max")
        if not (o.newton_tol > 0):
            raise ContinuationError("newton_tol must be positive")
        if not (isinstance(o.max_points, (int, np.integer)) and o.max_points >= 1):
            raise ContinuationError(f"max_points must be a positive integer, got {o.max_points!r}")
        o.max_newton = int(o.max_newton)
        if o.newton not in ("chord", "full"):
            raise ContinuationError(f"newton must be 'chord' or 'full', got {o.newton!r}")
        resolve_direction(o.direction)
        return o


def resolve_direction(direction):
    """The runs a ``direction`` asks for: a tuple of +1 (increasing parameter) and/or -1.

    Parameters
    ----------
    direction : {'both', 'forward', 'backward', 1, -1}

    Returns
    -------
    tuple of int
        ``(1, -1)`` for 'both' (forward first), ``(1,)`` or ``(-1,)``.
    """
    table = {"both": (1, -1), "forward": (1,), "backward": (-1,), 1: (1,), -1: (-1,)}
    try:
        return table[direction]
    except (KeyError, TypeError):
        raise ContinuationError(
            "direction must be 'both', 'forward', 'backward', +1 or -1 "
            f"(directions= is an alias), got {direction!r}") from None


def _newton_count(updates, tol_abs, max_newton):
    """The iterations full Newton would have taken from the chord's update sizes.

    Newton's second update equals the chord's to leading order, ``d1 = C d0**2``; later ones
    follow ``d_{k+1} = C d_k**2`` until one is at most ``tol_abs`` (the convergence test of
    :meth:`Driver.correct`).
    """
    if len(updates) < 2:
        return len(updates)
    d0, d = updates[0], updates[1]
    k = 2
    if d <= tol_abs or d0 <= 0.0:
        return k
    C = d / (d0 * d0)
    while d > tol_abs and k < max_newton:
        d = C * d * d
        k += 1
    return k


# =============================================================================== problem
@dataclass
class Point:
    """A converged point of the curve: ``z``, unit tangent ``t``, Jacobian ``J``, extras."""

    z: np.ndarray
    t: np.ndarray
    J: object
    iters: int = 0
    data: dict = field(default_factory=dict)
    kind: str = ""


@dataclass
class Crossing:
    """A test function that changes sign between two points, to be located by the driver.

    ``psi(point) -> float``; ``a, b`` its values at the ends; ``sign_only``: only the sign of
    ``psi`` is meaningful (bisection instead of Brent's method); ``tol``: relative arclength
    tolerance of the location; ``warm``: the trial points may start Newton from their neighbour
    (a regular point of the curve's system: not a branch point or another zero where the Newton
    matrix is singular); ``stall``: stop the location when the test function stagnates (see
    :meth:`Driver.locate`), for test functions with a noise floor or jumps whose located
    point is checked afterwards (``Problem.refine``).
    """

    kind: str
    psi: object
    a: float
    b: float
    tol: float = 1e-10
    sign_only: bool = False
    warm: bool = False
    stall: bool = False


class Problem:
    """Interface between a curve and the :class:`Driver` (override what the curve needs).

    Required: :meth:`residual`, :meth:`jacobian`, :meth:`factor`, :meth:`weights`.
    Optional hooks have do-nothing defaults.

    Attributes
    ----------
    chord : bool
        Reuse the Jacobian of the previous iterate while Newton converges fast (dense problems);
        ``False``: a fresh Jacobian at every iterate (it comes with the residual anyway).
    bounds : list of (index, lo, hi)
        The branch stops exactly on ``z[index] = lo`` or ``hi``.
    p_index : int
        Index of the continuation parameter in ``z`` ('forward' means it increases).
    insert_special : bool
        Record located special points as points of the branch (periodic orbits do).
    closure : bool
        Check whether the branch closes on itself (isolas).
    terminal_kinds : collection of str
        Built-in special points that end the run (as a terminal user event does).
    """

    chord = True
    terminal_kinds = ()
    bounds = ()
    p_index = -1
    insert_special = False
    closure = True

    # ---- required ------------------------------------------------------------------
    def residual(self, z):
        """``G(z)``, shape (N,)."""
        raise NotImplementedError

    def jacobian(self, z):
        """``dG/dz`` at ``z`` in the problem's own representation (dense: (N, N+1))."""
        raise NotImplementedError

    def linearize(self, z):
        """``(G(z), dG/dz)`` together (override when they share work)."""
        return self.residual(z), self.jacobian(z)

    def factor(self, J, row):
        """A solver for ``[J; row] dz = rhs``: an object with ``solve(rhs)``, or None if singular."""
        raise NotImplementedError

    def weights(self, z):
        """Arclength metric ``|dz|^2 = sum(w dz^2)``, shape (N+1,)."""
        raise NotImplementedError

    # ---- optional hooks --------------------------------------------------------------
    def check(self, z):
        """Reason why a converged ``z`` is unacceptable (e.g. period <= 0), or None."""
        return None

    def finish(self, point, factor):
        """Fill ``point.data`` at a converged point (``factor`` solves its bordered system)."""

    def describe(self, point):
        """Compute what is recorded about a point of the branch (called once per point)."""

    def prepare(self, point):
        """Set the references a correction from ``point`` uses (e.g. the phase condition)."""

    def adapt(self, point, steps):
        """Before the next step from ``point``: return it, possibly on a new mesh."""
        return point

    def accept(self, point):
        """After a step is accepted (and its crossings located): return the point to keep; set
        ``point.data["stale"] = True`` if the defining system changed (borders refreshed)."""
        return point

    def crossings(self, A, B, first):
        """Test functions that change sign between consecutive points A and B (list of Crossing).

        ``first`` is True on the first step of a run.
        """
        return []

    def refine(self, crossing, located, A, B):
        """A :class:`SpecialPoint` from a located zero of ``crossing.psi``, or None to drop it."""
        return None

    def stop(self, point, points):
        """``(Status, message)`` to end the run after ``point``, or None to go on."""
        return None

    def rescue(self, point, reason):
        """A step collapsed at ``point``: a point to start again from (e.g. on a finer mesh,
        marked ``data["uncorrected"]``), or None to end the run."""
        return None

    def failure(self, point, reason):
        """Status for a run whose step collapsed at ``point`` for ``reason``."""
        return Status.STEP_COLLAPSED

    def event_args(self, point):
        """The arguments ``(x, p)`` a user event function receives at ``point``."""
        raise NotImplementedError

    def special_point(self, kind, point, **kw):
        """A :class:`SpecialPoint` at a located (unrefined) point."""
        x, p = self.event_args(point)
        return SpecialPoint(type=kind, p=float(np.atleast_1d(p)[0]), x=np.array(x), z=point.z.copy(), **kw)

    def label(self, z):
        """Short text locating ``z`` in messages."""
        return f"p={z[self.p_index]:.8g}"


class _DenseFactor:
    def __init__(self, M):
        self.M = M

    def solve(self, rhs):
        return np.linalg.solve(self.M, rhs)


class DenseProblem(Problem):
    """A curve with a small dense Jacobian ``(N, N+1)`` given by two callables.

    Parameters
    ----------
    res : callable
        ``z -> G(z)``.
    jac : callable
        ``z -> dG/dz``.
    weights : ndarray (N+1,)
        Arclength metric (zero weights exclude auxiliary unknowns such as eigenvectors).
    bounds : list of (index, lo, hi)
    p_index : int
        Which component of ``z`` 'forward' increases.
    """

    def __init__(self, res, jac, weights, bounds=(), p_index=-1):
        self.res = res
        self.jac = jac
        self.w = np.asarray(weights, dtype=float)
        self.bounds = list(bounds)
        self.p_index = p_index

    def residual(self, z):
        return self.res(z)

    def jacobian(self, z):
        return self.jac(z)

    def factor(self, J, row):
        # np.vstack's generality costs more than the copy of these few numbers
        M = np.empty((J.shape[0] + 1, J.shape[1]))
        M[:-1] = J
        M[-1] = row
        return _DenseFactor(M) if np.isfinite(M).all() else None

    def weights(self, z):
        return self.w

    def null_tangent(self, J):
        """Unit null vector of ``J`` (for a start without a reference direction)."""
        return np.linalg.svd(J)[2][-1]


# =============================================================================== runs
@dataclass
class Run:
    """One direction of a branch: its points, located special points, status and message."""

    points: list
    special: list
    status: Status
    message: str
    closed: bool = False


def join_runs(runs):
    """Join a backward and a forward run into one branch (start point once).

    Parameters
    ----------
    runs : dict {+1: Run, -1: Run}, either key optional

    Returns
    -------
    points : list of Point
        Backward run reversed (tangents re-oriented along the joined branch), then forward.
    special : list of SpecialPoint
        With ``index`` remapped to the joined list, in branch order.
    istart : int
        Position of the start point.
    """
    points, special = [], []
    istart = 0
    if -1 in runs:
        rb = runs[-1]
        L = len(rb.points)
        for P in rb.points[::-1]:
            points.append(replace(P, t=-P.t))
        istart = L - 1
        for s in sorted(rb.special, key=lambda s: -s.index):
            # inserted points keep their row; others mark the start of their (reversed) step
            s.index = L - 1 - s.index if s.inserted else L - 2 - s.index
            special.append(s)
    if 1 in runs:
        rf = runs[1]
        off = len(points) - 1 if points else 0
        points += rf.points[1:] if points else rf.points
        for s in rf.special:
            s.index += off
            special.append(s)
    return points, special, istart


# =============================================================================== driver
class Driver:
    """Pseudo-arclength continuation of a :class:`Problem`.

    Parameters
    ----------
    problem : Problem
    options : ContinuationOptions
    events : sequence of Event or dict, optional
        User events located along the branch (see :class:`~b1ctrl.continuation.results.Event`).
    """

    def __init__(self, problem, options, events=None):
        self.pb = problem
        self.o = options
        self.events = as_events(events)
        self._last_factor = None   # the factorisation of the last finish (see locate)

    # ---------------------------------------------------------------- linear algebra
    def wdot(self, a, b, w=None):
        w = self.pb.weights(a) if w is None else w
        # the method, not np.sum: the same reduction without the dispatch (per point, often)
        return float((w * a * b).sum())

    def wnorm(self, a, w=None):
        return math.sqrt(max(self.wdot(a, a, w), 0.0))

    def correct(self, zp, row, target=0.0, t_ref=None, J0=None, max_newton=None,
                border_is_tangent=False, z0=None, F0=None):
        """Newton on ``[G(z); row.(z - zp) - target] = 0`` from ``zp``.

        Parameters
        ----------
        zp : ndarray
            Predictor.
        row : ndarray
            The scalar constraint added to ``G``: pseudo-arclength ``w * t``, or a unit vector
            to fix one component.
        target : float
        t_ref : ndarray, optional
            Orientation of the tangent at the solution (default: ``row``).
        J0 : optional
            Jacobian to start a chord iteration with (dense problems).
        max_newton : int, optional
        border_is_tangent : bool
            ``row`` is ``w * t_ref``: the last factorisation also serves for the tangent and the
            problem data at the solution (otherwise they are computed from ``[J; w t]``, so that
            data such as a determinant sign always refer to the same kind of bordered matrix).
        z0 : ndarray, optional
            First iterate (default ``zp``): the equations, hence the solution, are those of
            ``zp``; only the start differs.
        F0 : optional
            A factorisation of the bordered matrix with this ``row`` at a nearby point (a
            problem with full Newton, ``pb.chord`` False): chord iterations with it first, at
            most ``_CHORD_MAX``, while each update falls to at most half the previous one;
            then full Newton from the last iterate (from the first one if the chord iterates
            grew). The converged point gets a fresh Jacobian and factorisation at the solution
            (:meth:`finish`), so its tangent and test functions are those of full Newton.

        Returns
        -------
        (Point, None) or (None, reason)
        """
        pb = self.pb
        tol = self.o.newton_tol
        maxit = self.o.max_newton if max_newton is None else max_newton
        z = np.array(zp if z0 is None else z0, dtype=float)
        J = J0 if pb.chord else None
        fresh = J is None
        last = np.inf
        F = None    # the factorisation of [J; row], kept while J is (chord iterations)
        # chord iterations with a given factorisation (location trials, full-Newton problems);
        # they do not count against max_newton
        chord0 = F0 is not None and not pb.chord
        if chord0:
            F, z_start, n_chord = F0, z.copy(), 0
        it = 0
        while it < maxit:
            try:
                if chord0:
                    n_chord += 1
                    G = pb.residual(z)
                else:
                    it += 1
                    if J is None or not pb.chord:
                        G, J = pb.linearize(z)
                        fresh = True
                        F = None
                    else:
                        G = pb.residual(z)
            except FloatingPointError as exc:
                if chord0:      # a chord iterate off the orbit's domain: Newton from the start
                    chord0, F, J, z, last = False, None, None, z_start, np.inf
                    continue
                return None, str(exc)
            # array methods rather than np.all/np.max: the same reductions without numpy's
            # dispatch wrappers, which cost more than the reductions on these small arrays
            if not np.isfinite(G).all():
                if chord0:
                    chord0, F, J, z, last = False, None, None, z_start, np.inf
                    continue
                return None, "Newton did not converge (non-finite residual)"
            if F is None:
                # a chord iteration keeps J and the row: its factorisation stays valid
                F = pb.factor(J, row)
                if F is None:
                    return None, "singular Jacobian"
            rhs = np.empty(G.size + 1)
            rhs[:-1] = G
            rhs[-1] = row @ (z - zp) - target
            try:
                dz = -F.solve(rhs)
            except (np.linalg.LinAlgError, RuntimeError):
                return None, "singular Jacobian"
            if not np.isfinite(dz).all():
                return None, "non-finite Newton update"
            z = z + dz
            step = float(np.abs(dz).max())
            if step <= tol * (1.0 + float(np.abs(z).max())):
                bad = pb.check(z)
                if bad:
                    return None, bad
                if chord0:
                    return self.finish(z, None, t_ref if t_ref is not None else row, n_chord)
                reuse = border_is_tangent and not pb.chord
                return self.finish(z, None if pb.chord else J,
                                   t_ref if t_ref is not None else row, it,
                                   factor=F if reuse else None)
            if chord0:
                if step > 0.5 * last or n_chord >= _CHORD_MAX:
                    # too slow for the chord: full Newton from here (from the start if the
                    # iterates grew)
                    chord0, F, J = False, None, None
                    if step > last:
                        z = z_start
                    last = np.inf
                else:
                    last = step
                continue
            if step > 0.5 * last:
                if pb.chord:
                    if not fresh:
                        J = None  # chord convergence too slow: refresh the Jacobian (once)
                elif it > 2 and step > 2.0 * last:
                    return None, f"Newton diverging (update {step:.1e})"
            last = step
        return None, f"Newton did not converge in {maxit} iterations"

    def finish(self, z, J, t_ref, iters=0, factor=None):
        """A :class:`Point` at a converged ``z``: Jacobian, unit tangent oriented along
        ``t_ref`` (the null vector of ``J`` from ``[J; w t_ref] t = e_last``), problem data."""
        pb = self.pb
        w = pb.weights(z)
        if J is None:
            try:
                J = pb.jacobian(z)
            except FloatingPointError as exc:
                return None, str(exc)
        if t_ref is None:
            t_ref = pb.null_tangent(J)
        if factor is None:
            factor = pb.factor(J, w * t_ref)
        t = None
        if factor is not None:
            e = np.zeros(z.size)
            e[-1] = 1.0
            try:
                t = factor.solve(e)
            except (np.linalg.LinAlgError, RuntimeError):
                t = None
        if t is None or not np.isfinite(t).all():
            if not hasattr(pb, "null_tangent"):
                return None, "singular Jacobian at the converged point"
            t = pb.null_tangent(J)
            factor = pb.factor(J, w * t)
        nt = self.wnorm(t, w) or float(np.linalg.norm(t))
        t = t / nt
        if t_ref is not None and (w * t * t_ref).sum() < 0:
            t = -t
        P = Point(z, t, J, iters)
        pb.finish(P, factor)
        # the bordered matrix at P with the border [w t_ref]: a location's next trial (same
        # border) starts its chord iterations with it (locate)
        self._last_factor = factor
        return P, None

    def start(self, z, t_guess, J=None):
        """The start point of a run: ``z`` converged, its tangent along ``t_guess``.

        The problem data at the start are computed with the same arclength border as every
        later point, so that a test function built from them (e.g. the sign of a determinant)
        does not change sign spuriously on the first step.
        """
        P, reason = self.finish(np.asarray(z, dtype=float), J, t_guess)
        if P is None:
            raise ContinuationError(f"cannot start: {reason}")
        P, reason = self.finish(P.z, P.J, P.t)
        if P is None:
            raise ContinuationError(f"cannot start: {reason}")
        self.pb.describe(P)
        return P

    def step(self, A, ds, near=None, F0=None):
        """Pseudo-arclength step of length ``ds`` from ``A`` (a :class:`Point`).

        ``near``: an optional ``(Z, s)``, a point already on the branch at arclength ``s`` from
        ``A`` (along ``A``'s tangent): Newton starts from ``Z``'s tangent predictor instead of
        ``A``'s, for the same equations (the location of special points, whose trial points
        close in on each other). ``F0``: a factorisation for chord iterations first
        (:meth:`correct`)."""
        # A fresh Jacobian at the predictor: quadratic convergence makes the iteration count a
        # reliable step-size signal, and at a branch point A's Jacobian is singular on the
        # hyperplane of the second branch.
        self.pb.prepare(A)
        w = self.pb.weights(A.z)
        z0 = None
        if near is not None:
            # along Z's tangent onto the hyperplane of the step (unless the branch turned)
            Z, s = near
            dot = float(np.sum(w * A.t * Z.t))
            if dot > 0.5:
                z0 = Z.z + ((ds - s) / dot) * Z.t
        if F0 is None and not self.pb.chord and self.o.newton == "chord":
            return self._correct_chord(A.z + ds * A.t, w * A.t, A.t, z0)
        return self.correct(A.z + ds * A.t, w * A.t, 0.0, t_ref=A.t, border_is_tangent=True,
                            z0=z0, F0=F0)

    def _correct_chord(self, zp, row, t_ref, z0=None):
        """A step's corrector with one Jacobian: chord iterations with its factorisation at the
        first iterate, full Newton (:meth:`correct`, from the same start) where they contract by
        less than half per update or leave the problem's domain.

        The converged point gets a fresh Jacobian (:meth:`finish`). Its ``iters`` is the count
        full Newton would have needed (:func:`_newton_count`): the chord's first two updates
        equal Newton's to leading order, and the step control reads that count, so the steps
        are full Newton's while the Jacobians per step fall from one per iterate to two.
        """
        pb = self.pb
        tol = self.o.newton_tol
        z = np.array(zp if z0 is None else z0, dtype=float)
        try:
            G, J = pb.linearize(z)
        except FloatingPointError as exc:
            return None, str(exc)
        if not np.isfinite(G).all():
            return None, "Newton did not converge (non-finite residual)"
        F = pb.factor(J, row)
        if F is None:
            return None, "singular Jacobian"
        updates = []
        rhs = np.empty(G.size + 1)
        while True:
            rhs[:-1] = G
            rhs[-1] = row @ (z - zp)
            try:
                dz = -F.solve(rhs)
            except (np.linalg.LinAlgError, RuntimeError):
                return None, "singular Jacobian"
            if not np.isfinite(dz).all():
                break
            z = z + dz
            d = float(np.abs(dz).max())
            updates.append(d)
            tol_abs = tol * (1.0 + float(np.abs(z).max()))
            if d <= tol_abs:
                bad = pb.check(z)
                if bad:
                    return None, bad
                return self.finish(z, None, t_ref,
                                   _newton_count(updates, tol_abs, self.o.max_newton))
            if len(updates) >= _CHORD_STEP_MAX or (len(updates) > 1 and d > 0.5 * updates[-2]):
                break
            try:
                G = pb.residual(z)
            except FloatingPointError:
                break
            if not np.isfinite(G).all():
                break
        # the chord does not contract fast enough: the step is full Newton's, from its start
        return self.correct(zp, row, 0.0, t_ref=t_ref, border_is_tangent=True, z0=z0)

    # ---------------------------------------------------------------- location
    def locate(self, A, B, c, first=False):
        """Zero of ``c.psi`` on the branch between ``A`` and ``B`` (a :class:`Crossing`).

        Brent's method (inverse quadratic interpolation and secant steps safeguarded by
        bisection; R. P. Brent, *Algorithms for Minimization without Derivatives*, 1973, ch. 4)
        in the arclength ``s`` measured along ``A``'s tangent, each trial point corrected onto
        the branch; bisection for sign-only test functions. Returns the trial point of smallest
        ``|psi|`` as ``(point, psi, s)``, or None.

        With ``first`` (``A`` starts the run) the change is first probed at the edge of the
        zone next to ``A`` where :meth:`detect` drops a zero: a change already there belongs to
        the start point (a test function that vanishes on it) and would only be located (the
        bracket's tolerance, relative to the step, cannot resolve the zone) in order to be
        dropped.
        """
        sb = self.wdot(A.t, B.z - A.z)
        if first:
            s0 = 0.5 * _START_ZONE * abs(sb)
            Z, _ = self.step(A, math.copysign(s0, sb))
            if Z is not None:
                f0 = c.psi(Z)
                if np.isfinite(f0) and np.sign(f0) == np.sign(c.b) != np.sign(c.a):
                    return Z, f0, math.copysign(s0, sb)
        if c.sign_only:
            return self._bisect(A, B, c, sb)
        span = abs(sb)      # the bracket's tolerance is relative to it where the zero nears A
        fend = max(abs(c.a), abs(c.b))
        # points on the branch to start a trial's Newton from (None: A's own predictor; a trial
        # next to A started from a point further away can land on another sheet of the curve)
        trials = [(0.0, None), (sb, B)]
        best = None
        # the factorisation at the last trial point (A's border and phase): the next trial's
        # chord iterations start with it, so a trial costs one factorisation (at its solution,
        # for the test function) instead of one per Newton iteration; regular zeros only
        F_last = None
        # stagnation at the noise floor: a test value already 1e-4 of its end values that no
        # longer falls by half per trial; after _STALL such trials the smallest one is the answer
        # (Brent's steps converge superlinearly on a smooth zero, so stagnation is noise; that
        # the zero is genuine is Problem.refine's to judge)
        fmin, stall = math.inf, 0
        a, fa, b, fb = 0.0, c.a, sb, c.b
        cc, fc = a, fa
        d = e = b - a
        for _ in range(40):
            if fb * fc > 0.0:
                cc, fc = a, fa
                d = e = b - a
            if abs(fc) < abs(fb):
                a, b, cc = b, cc, b
                fa, fb, fc = fb, fc, fb
            tol1 = 0.5 * c.tol * max(abs(b) + abs(cc), span)
            m = 0.5 * (cc - b)
            if abs(m) <= tol1 or fb == 0.0:
                break
            if abs(e) >= tol1 and abs(fa) > abs(fb):
                r3 = fb / fa
                if a == cc:
                    pn, qn = 2.0 * m * r3, 1.0 - r3             # secant
                else:
                    q1, r1 = fa / fc, fb / fc                   # inverse quadratic
                    pn = r3 * (2.0 * m * q1 * (q1 - r1) - (b - a) * (r1 - 1.0))
                    qn = (q1 - 1.0) * (r1 - 1.0) * (r3 - 1.0)
                if pn > 0.0:
                    qn = -qn
                else:
                    pn = -pn
                if 2.0 * pn < min(3.0 * m * qn - abs(tol1 * qn), abs(e * qn)):
                    e, d = d, pn / qn
                else:
                    d = e = m
            else:
                d = e = m
            a, fa = b, fb
            s = b + (d if abs(d) > tol1 else math.copysign(tol1, m))
            Z = self._trial(A, s, trials if c.warm else (), F_last if c.warm else None)
            if Z is None and best is None:
                s = b + m           # one retry at the bracket's midpoint before giving up
                Z = self._trial(A, s, ())
            if Z is None:
                break
            F_last = self._last_factor
            fs = c.psi(Z)
            if not np.isfinite(fs):
                break
            trials.append((s, Z))
            b, fb = s, fs
            if best is None or abs(fs) < abs(best[1]):
                best = (Z, fs, s)
            if c.stall:
                stall = 0 if abs(fs) < 0.5 * fmin else stall + 1
                fmin = min(fmin, abs(fs))
                # ... or a jump at an end of the step: the trials close in on it from one side
                # (the bracket still ends there) and the test value does not fall (a periodic
                # LPC near a homoclinic orbit, whose dp/ds flips with the phase reference).
                # The bracket's other end is cc, or a where Brent's swap made the end of
                # smaller |psi| (the step's end at a jump) the best point b before this trial.
                far = cc if fb * fc < 0.0 else a
                if stall >= _STALL and (fmin <= _STALL_LEVEL * fend or far in (0.0, sb)):
                    break
            if fs == 0.0 or abs(fs) <= _VALUE_TOL * fend:
                break
        return best

    def _trial(self, A, s, trials, F0=None):
        """The branch point at arclength ``s`` from ``A``: Newton from the tangent predictor of
        the nearest of ``trials`` (``(s_i, point)``, ``None`` for ``A``; the trial points of a
        location close in on each other), else from ``A``'s. ``trials`` is empty unless the zero
        is a regular point (``c.warm``): at a branch point the Newton matrix is singular, and an
        iterate started next to it jumps off. ``F0``: the previous trial's factorisation, for
        chord iterations first (:meth:`correct`)."""
        Z = None
        if len(trials):
            si, Zi = min(trials, key=lambda tr: abs(tr[0] - s))
            if Zi is not None:
                Z, _ = self.step(A, s, near=(Zi, si), F0=F0)
        if Z is None:
            Z, _ = self.step(A, s, F0=F0)
        return Z

    def _bisect(self, A, B, c, sb):
        """:meth:`locate` for a sign-only test function: bisection in ``s``."""
        sa = 0.0
        span = abs(sb)
        fa, fb = c.a, c.b
        best = None
        for _ in range(60):
            s = 0.5 * (sa + sb)
            Z, _ = self.step(A, s)
            if Z is None:
                break
            fs = c.psi(Z)
            if not np.isfinite(fs):
                break
            best = (Z, fs, s)
            if fs == 0.0 or abs(sb - sa) < c.tol * max(abs(sb) + abs(sa), span):
                break
            if np.sign(fs) == np.sign(fb):
                sb, fb = s, fs
            else:
                sa, fa = s, fs
        return best

    def _event_crossings(self, A, B):
        out = []
        for ev in self.events:
            a, b = self._event_value(A, ev), self._event_value(B, ev)
            if np.isfinite(a) and np.isfinite(b) and a * b < 0:
                out.append(Crossing(ev.label, lambda P, ev=ev: self._event_value(P, ev), a, b,
                                    tol=1e-12, warm=True))
        return out

    def _event_value(self, P, ev):
        cache = P.data.setdefault("events", {})
        if ev.label not in cache:
            x, p = self.pb.event_args(P)
            try:
                cache[ev.label] = float(ev.fun(x, p))
            except Exception as exc:  # the user's function failed: an argument error
                raise ContinuationError(
                    f"event {ev.label!r} raised {type(exc).__name__}: {exc}") from exc
        return cache[ev.label]

    def detect(self, A, B, first):
        """Locate and refine the special points between ``A`` and ``B``.

        Returns a list of ``(SpecialPoint, located Point, terminal)`` in branch order. No point
        is reported at ``A`` when ``A`` is the start of the run: a located zero closer to it
        than the location tolerance is dropped.
        """
        found = []
        user = {e.label: e for e in self.events}
        for c in list(self.pb.crossings(A, B, first)) + self._event_crossings(A, B):
            loc = self.locate(A, B, c, first)
            if loc is None:
                continue
            Z, val, s = loc
            if first and abs(s) <= _START_ZONE * max(abs(self.wdot(A.t, B.z - A.z)), 1e-300):
                continue
            if c.kind in user:
                sp = self.pb.special_point(c.kind, Z, residual=abs(val), test_value=val)
            else:
                sp = self.pb.refine(c, Z, A, B)
            if sp is None:
                continue
            sp.test_value = float(val) if not np.isfinite(sp.test_value) else sp.test_value
            terminal = (user[c.kind].terminal if c.kind in user
                        else c.kind in self.pb.terminal_kinds)
            found.append((s, sp, Z, terminal))
        found.sort(key=lambda e: abs(e[0]))
        return [(sp, Z, term) for _, sp, Z, term in found]

    # ---------------------------------------------------------------- the loop
    def _clip(self, A, B, k, bound):
        """Point of the branch on ``z[k] = bound`` from the linear interpolant of A and B."""
        lam = (bound - A.z[k]) / (B.z[k] - A.z[k])
        zi = A.z + lam * (B.z - A.z)
        zi[k] = bound
        row = np.zeros_like(zi)
        row[k] = 1.0
        self.pb.prepare(A)
        C, _ = self.correct(zi, row, 0.0, t_ref=A.t, J0=A.J)
        if C is not None:
            C.z[k] = bound
        return C

    def run(self, P0, free_first=False):
        """Follow the branch from the start point ``P0`` along ``P0.t``.

        Parameters
        ----------
        P0 : Point
        free_first : bool
            At a branch point ``P0.t`` is only a direction into the new branch: the first step
            is allowed to move further and turn.

        Returns
        -------
        Run
        """
        o, pb = self.o, self.pb
        pts, special = [P0], []  # P0 was described by start()
        P = P0
        ds = abs(o.ds)
        travelled = 0.0
        steps = 0
        status, message, closed = Status.POINT_LIMIT, "", False

        while True:
            # the limit counts steps (AUTO's NMX): located special points inserted as rows of
            # the branch (periodic orbits) do not use up the budget
            if len(pts) - sum(1 for s in special if s.inserted) >= o.max_points:
                status = Status.POINT_LIMIT
                message = f"point limit max_points={o.max_points} reached at {pb.label(P.z)}"
                break
            P = self._adapt(P, steps)
            Q, reason = self.step(P, ds)
            if Q is not None:
                w = pb.weights(Q.z)
                dist = self.wnorm(Q.z - P.z, w)
                cosang = float(np.sum(w * Q.t * P.t))
                if free_first and steps == 0:
                    if dist == 0.0 or dist > 10.0 * ds:
                        Q, reason = None, "corrector moved too far"
                elif dist > o.max_dist * ds or dist == 0.0:
                    Q, reason = None, "corrector moved too far"
                elif cosang < o.cos_min and ds > 10 * o.ds_min:
                    Q, reason = None, f"tangent turned too fast (cos={cosang:.2f})"
            if Q is None:
                ds *= 0.5  # retry the step at half the length before giving up
                if ds < o.ds_min:
                    R = pb.rescue(P, reason)
                    if R is not None:  # e.g. the same point on a finer mesh: start again
                        P, ds = self._recorrect(R), abs(o.ds)
                        continue
                    status = pb.failure(P, reason)
                    message = (f"step size fell below ds_min={o.ds_min:g} at {pb.label(P.z)} "
                               f"({reason})")
                    break
                continue
            steps += 1
            first = steps == 1
            pb.describe(Q)
            # ---- parameter bounds: stop exactly on the boundary
            out = next(((k, lo if Q.z[k] < lo else hi) for k, lo, hi in pb.bounds
                        if Q.z[k] < lo or Q.z[k] > hi), None)
            if out is not None:
                C = self._clip(P, Q, *out)
                if C is None and ds > 2 * o.ds_min:
                    ds *= 0.5  # the boundary correction failed from a long step: go slower
                    continue
                if C is not None and self.wnorm(C.z - P.z) > 1e-12 * (1 + self.wnorm(P.z)):
                    pb.describe(C)
                    stop = self._events_between(P, C, first, pts, special)
                    if stop:
                        status, message = stop
                        break
                    C = self._accept(C)
                    if C is not None:
                        pts.append(C)
                status = Status.RANGE_LEFT
                message = f"left the range at {pb.label(pts[-1].z)}"
                break
            stop = self._events_between(P, Q, first, pts, special)
            if stop:
                status, message = stop
                break
            dist = self.wnorm(Q.z - P.z)
            travelled += dist
            if pb.closure and travelled > 3.0 * ds and len(pts) > 3:
                coords = getattr(pb, "closure_coords", None)
                k = 0
                if coords is None:
                    c0, cP, cQ, dot = P0.z, P.z, Q.z, self.wdot
                    aligned = self.wdot(Q.t, P0.t) > 0.5
                else:
                    # representation-free coordinates (periodic orbits: a phase shift or a new
                    # mesh changes z but not the orbit): the step passes the reference going its
                    # way. The reference is the third point, not the start: a branch
                    # switched at a PD is even in its amplitude there (+a and -a are the same
                    # orbit half a period apart), so on its return it meets the start's
                    # coordinates only where it turns back, and a step can jump across them.
                    k = 2 if len(pts) > 5 else 0
                    c0, cP, cQ = coords(pts[k]), coords(P), coords(Q)
                    dot = np.dot
                    aligned = float(np.dot(cQ - cP, coords(pts[k + 1]) - c0)) > 0.0
                d = cQ - cP
                dd = float(dot(d, d))
                lam = float(dot(c0 - cP, d)) / max(dd, 1e-300)
                if 0.0 <= lam <= 1.0:
                    r = cP + lam * d - c0
                    perp = math.sqrt(max(float(dot(r, r)), 0.0))
                    if perp < 0.1 * math.sqrt(dd) + 1e-9 and aligned:
                        pts.append(replace(pts[k], iters=Q.iters))
                        status = Status.LOOP_CLOSED
                        message = f"branch closed on itself after {len(pts)} points"
                        closed = True
                        break
            Q = self._accept(Q)
            if Q is None:
                status, message = pb.failure(P, "re-linearisation failed"), (
                    f"the accepted point after {pb.label(P.z)} could not be re-linearised")
                break
            pts.append(Q)
            P = Q
            end = pb.stop(Q, pts)
            if end is not None:
                status, message = end
                break
            if Q.iters <= 3:
                ds = min(ds * 1.5, o.ds_max)
            elif Q.iters > o.max_newton // 2:
                ds = max(ds * 0.6, o.ds_min)
        return Run(pts, special, status, message, closed)

    def _adapt(self, P, steps):
        """The problem's adapt hook; a point returned with ``data["uncorrected"]`` (moved to a
        new mesh) is corrected there before it serves as the base of the next step."""
        P = self.pb.adapt(P, steps)
        return self._recorrect(P) if P.data.pop("uncorrected", False) else P

    def _recorrect(self, P):
        """Newton on the branch through an interpolated point (zero-length step along its
        tangent); the point itself if that fails."""
        P.data.pop("uncorrected", None)
        self.pb.prepare(P)
        R, _ = self.correct(P.z, self.pb.weights(P.z) * P.t, 0.0, t_ref=P.t,
                            border_is_tangent=True)
        if R is None:
            return P
        self.pb.describe(R)
        return R

    def _accept(self, Q):
        """The problem's accept hook; a point returned with ``data["stale"]`` set (its defining
        system changed) is re-linearised."""
        Q = self.pb.accept(Q)
        if Q.data.pop("stale", False):
            R, _ = self.finish(Q.z, None, Q.t, Q.iters)
            if R is None:
                return None
            R.data.update(Q.data)
            R.kind = Q.kind
            Q = R
            self.pb.describe(Q)
        return Q

    def _events_between(self, A, B, first, pts, special):
        """Detect between ``A = pts[-1]`` and ``B``; record what was found in ``special`` (and,
        where the problem inserts them or the event is terminal, the located point in ``pts``).
        Returns ``(status, message)`` at a terminal event, else None."""
        pb = self.pb
        ia = len(pts) - 1
        for sp, Z, terminal in self.detect(A, B, first):
            sp.inserted = bool(pb.insert_special or terminal)
            if sp.inserted:
                Z.kind = sp.type
                pb.describe(Z)
                pts.append(Z)
                sp.index = len(pts) - 1
            else:
                sp.index = ia
            special.append(sp)
            if terminal:
                return Status.TERMINAL_EVENT, f"terminal event {sp.type!r} at {pb.label(Z.z)}"
        return None
