"""Trim (equilibrium) of the aircraft model by Newton's method on the analytic Jacobian.

A trim has ``alpha_dot = q_dot = 0`` and, for flexible configurations, ``eta_dot = 0`` and
``eta_ddot = 0`` (static aeroelastic deflection). Because Eq. (2) has no gravity term, ``q`` is an
unknown of the trim (steady pull-up), see :mod:`b1ctrl.aircraft.model`.

Two problems are solved:

* given alpha: unknowns ``(delta_sht, q, eta)``; the equations are linear in them for fixed alpha,
  so Newton converges in one step (kept as a loop for generality and for the residual check);
* given delta_sht: unknowns ``(alpha, q, eta)``; nonlinear. Where the trim curve folds (Table 3)
  several solutions exist; all of them in the scanned alpha range are found from sign changes of
  ``delta_sht(alpha) - target`` along a vectorized alpha sweep and Newton-refined.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from b1ctrl.errors import InputError, TrimError, finite_number

if TYPE_CHECKING:  # annotations only: the model imports this module
    from b1ctrl.aircraft.model import Aircraft

__all__ = ["TrimPoint", "trim", "trim_all", "trim_sweep", "trim_folds", "TrimSweep"]


@dataclass
class TrimPoint:
    """An equilibrium (trim) of the model.

    Attributes
    ----------
    x : ndarray
        State, SI (rad, rad/s).
    u : ndarray
        Inputs ``[delta_sht, delta_cv]``, rad.
    residual : float
        Max-norm of ``rhs(x, u)`` at the solution.
    iterations : int
        Newton iterations used.
    in_validity : bool
        Whether alpha lies inside the aerodynamic data validity range (-10..20 deg by default).
    """

    x: np.ndarray
    u: np.ndarray
    residual: float
    iterations: int
    states: list
    inputs: list
    in_validity: bool = True
    config: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def alpha_deg(self) -> float:
        return math.degrees(self.x[0])

    @property
    def q_degps(self) -> float:
        return math.degrees(self.x[1])

    @property
    def delta_sht_deg(self) -> float:
        return math.degrees(self.u[0])

    @property
    def delta_cv_deg(self) -> float:
        return math.degrees(self.u[1])

    def state_dict(self, degrees: bool = True) -> dict:
        """State name -> value (angles and rates in deg, deg/s if ``degrees``)."""
        out = {}
        for name, v in zip(self.states, self.x):
            out[name] = math.degrees(v) if degrees and name in ("alpha", "q") else float(v)
        return out

    def as_dict(self) -> dict:
        """JSON-ready summary (degrees at the user interface)."""
        return {
            "config": self.config,
            "alpha_deg": self.alpha_deg,
            "q_degps": self.q_degps,
            "delta_sht_deg": self.delta_sht_deg,
            "delta_cv_deg": self.delta_cv_deg,
            "residual": self.residual,
            "iterations": self.iterations,
            "in_validity_range": self.in_validity,
            "states": self.state_dict(),
        }


def _finite(name, v):
    return finite_number(name, v, allow_none=True)


def _rows_cols(ac: Aircraft, unknown_first: str):
    nm = ac.n_modes
    rows = [0, 1] + list(range(2 + nm, 2 + 2 * nm))
    return rows, nm


def _newton(ac: Aircraft, x, u, unknown: str, tol: float, max_iter: int):
    """Newton on the trim equations with ``unknown`` in {'delta_sht', 'alpha'} plus q, eta."""
    rows, nm = _rows_cols(ac, unknown)
    x = x.copy()
    u = u.copy()
    x[2 + nm:] = 0.0
    for it in range(max_iter + 1):
        f = ac.rhs(x, u)
        res = float(np.max(np.abs(f)))
        if res <= tol:
            return x, u, res, it
        if it == max_iter:
            break
        A, B = ac.jacobian(x, u)
        first = B[rows, 0] if unknown == "delta_sht" else A[rows, 0]
        J = np.column_stack([first, A[rows, 1]] + ([A[rows, 2:2 + nm]] if nm else []))
        try:
            dz = np.linalg.solve(J, -f[rows])
        except np.linalg.LinAlgError:
            raise TrimError(
                f"trim Jacobian singular at alpha = {math.degrees(x[0]):.4f} deg after {it} iterations "
                f"(residual {res:.3e}); the trim curve has a fold here, trim at a given alpha instead"
            ) from None
        # damp large alpha steps: the aerodynamic tables are only locally linear
        if unknown == "alpha" and abs(dz[0]) > math.radians(2.0):
            dz *= math.radians(2.0) / abs(dz[0])
        if unknown == "delta_sht":
            u[0] += dz[0]
        else:
            x[0] += dz[0]
        x[1] += dz[1]
        if nm:
            x[2:2 + nm] += dz[2:]
        if not np.all(np.isfinite(x)) or not np.all(np.isfinite(u)):
            break
    raise TrimError(
        f"trim did not converge: residual {res:.3e} > tol {tol:.1e} after {it} iterations "
        f"(alpha = {math.degrees(x[0]):.4f} deg, delta_sht = {math.degrees(u[0]):.4f} deg)"
    )


def _make_point(ac, x, u, res, it):
    return TrimPoint(x=x, u=u, residual=res, iterations=it, states=list(ac.states), inputs=list(ac.inputs),
                     in_validity=bool(ac.in_validity(x[0])), config=ac.config)


def trim(ac: Aircraft, alpha_deg=None, delta_sht_deg=None, *, delta_cv_deg=0.0, alpha_guess_deg=None,
         tol: float = 1e-12, max_iter: int = 30) -> TrimPoint:
    """Trim the aircraft at a given angle of attack or a given tail deflection.

    Parameters
    ----------
    ac : Aircraft
    alpha_deg : float, optional
        Trim angle of attack, deg (solves delta_sht, q, eta).
    delta_sht_deg : float, optional
        Tail deflection, deg (solves alpha, q, eta). Exactly one of the two must be given.
    delta_cv_deg : float
        Control-vane deflection, deg (held).
    alpha_guess_deg : float, optional
        With ``delta_sht_deg``: return the solution nearest this alpha. Default: the solution on
        the low-alpha branch (smallest alpha) found in the table range.
    tol : float
        Required max-norm of ``rhs`` at the solution.
    max_iter : int

    Returns
    -------
    TrimPoint

    Raises
    ------
    TrimError
        No convergence (message carries residual and iteration count) or no trim exists.
    InputError
        Bad arguments.
    """
    alpha_deg = _finite("alpha_deg", alpha_deg)
    delta_sht_deg = _finite("delta_sht_deg", delta_sht_deg)
    delta_cv_deg = _finite("delta_cv_deg", delta_cv_deg)
    if (alpha_deg is None) == (delta_sht_deg is None):
        raise InputError("give exactly one of alpha_deg or delta_sht_deg")
    for name, v in (("alpha", alpha_deg), ("delta_sht", delta_sht_deg), ("delta_cv", delta_cv_deg)):
        # beyond +-90 deg the small-angle longitudinal model (and any table) is meaningless
        if v is not None and abs(v) > 90.0:
            raise InputError(f"{name} = {v:g} deg is outside the accepted range -90..90 deg")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) or not 1 <= max_iter <= 1000:
        raise InputError(f"max_iter must be an integer in 1..1000, got {max_iter!r}")
    tol = finite_number("tol", tol)
    if not 0 < tol < 1:
        raise InputError(f"tol must be in (0, 1), got {tol!r}")
    if alpha_deg is not None:
        ac._check_alpha(math.radians(alpha_deg))
        x = np.zeros(ac.n)
        x[0] = math.radians(alpha_deg)
        u = np.array([0.0, math.radians(delta_cv_deg)])
        x, u, res, it = _newton(ac, x, u, "delta_sht", tol, max_iter)
        return _make_point(ac, x, u, res, it)
    sols = trim_all(ac, delta_sht_deg, delta_cv_deg=delta_cv_deg, tol=tol, max_iter=max_iter)
    if not sols:
        lo, hi = np.degrees(ac.data.alpha_rad[[0, -1]])
        raise TrimError(f"no trim with delta_sht = {delta_sht_deg:g} deg for alpha in {lo:g}..{hi:g} deg")
    if alpha_guess_deg is None:
        return sols[0]
    g = _finite("alpha_guess_deg", alpha_guess_deg)
    return min(sols, key=lambda s: abs(s.alpha_deg - g))


def trim_all(ac: Aircraft, delta_sht_deg, *, delta_cv_deg=0.0, alpha_range_deg=None, tol=1e-12, max_iter=30):
    """All trims with the given tail deflection in an alpha range (default: the table range).

    Returns a list of :class:`TrimPoint` sorted by alpha.

    Parameters
    ----------
    ac : Aircraft
        The model.
    delta_sht_deg : float
        Tail deflection, deg.
    delta_cv_deg : float
        Control-vane deflection, deg.
    alpha_range_deg : (float, float), optional
        Alpha range searched, deg (default: the tables' range).
    tol : float
        Newton tolerance on the max-norm residual (SI).
    max_iter : int
        Maximum Newton iterations.
    """
    delta_sht_deg = _finite("delta_sht_deg", delta_sht_deg)
    if alpha_range_deg is None:
        alpha_range_deg = tuple(np.degrees(ac.data.alpha_rad[[0, -1]]))
    grid = np.linspace(alpha_range_deg[0], alpha_range_deg[1], 601)
    sw = trim_sweep(ac, grid, delta_cv_deg=delta_cv_deg)
    g = sw.delta_sht_deg - delta_sht_deg
    idx = np.flatnonzero(np.sign(g[:-1]) * np.sign(g[1:]) <= 0)
    out = []
    for i in idx:
        if g[i] == 0 and i > 0 and g[i - 1] == 0:
            continue
        # linear interpolation for the start, then Newton at fixed delta_sht
        t = g[i] / (g[i] - g[i + 1]) if g[i] != g[i + 1] else 0.0
        x = sw.x[i] + t * (sw.x[i + 1] - sw.x[i])
        u = np.array([math.radians(delta_sht_deg), math.radians(delta_cv_deg)])
        try:
            x, u, res, it = _newton(ac, x, u, "alpha", tol, max_iter)
        except TrimError:
            continue
        if not any(abs(math.degrees(x[0]) - s.alpha_deg) < 1e-7 for s in out):
            out.append(_make_point(ac, x, u, res, it))
    return sorted(out, key=lambda s: s.alpha_deg)


class TrimSweep:
    """Trims along an alpha grid (vectorized), with the local slope d(delta_sht)/d(alpha).

    Attributes
    ----------
    alpha_deg, delta_sht_deg, q_degps : ndarray (k,)
    x : ndarray (k, n)
        States (SI).
    u : ndarray (k, 2)
        Inputs (rad).
    ddelta_dalpha : ndarray (k,)
        Slope of the trim curve; it vanishes at the folds (LP) of the delta_sht continuation.
    residual : ndarray (k,)
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)


def _solve_at_alpha(ac: Aircraft, alpha_rad, delta_cv_rad=0.0):
    """Vectorized exact trim at fixed alpha (the equations are affine in delta_sht, q, eta)."""
    a = np.atleast_1d(np.asarray(alpha_rad, dtype=float))
    k = a.size
    nm = ac.n_modes
    rows = [0, 1] + list(range(2 + nm, 2 + 2 * nm))
    X = np.zeros((ac.n, k))
    X[0] = a
    U = np.zeros((2, k))
    U[1] = delta_cv_rad
    for _ in range(2):  # affine: the second pass only polishes round-off
        F = ac.rhs(X, U)
        A, B = ac.jacobian(X, U)
        J = np.concatenate([B[:, rows, 0:1], A[:, rows][:, :, 1:2 + nm]], axis=2)
        dz = np.linalg.solve(J, -F[rows].T[..., None])[..., 0]
        U[0] += dz[:, 0]
        X[1] += dz[:, 1]
        X[2:2 + nm] += dz[:, 2:].T
    F = ac.rhs(X, U)
    A, B = ac.jacobian(X, U)
    J = np.concatenate([B[:, rows, 0:1], A[:, rows][:, :, 1:2 + nm]], axis=2)
    dz_da = np.linalg.solve(J, -A[:, rows, 0][..., None])[..., 0]
    return X, U, F, dz_da


def trim_sweep(ac: Aircraft, alpha_deg, *, delta_cv_deg=0.0) -> TrimSweep:
    """Trim at every alpha of a grid (deg), vectorized; see :class:`TrimSweep`.

    Parameters
    ----------
    ac : Aircraft
        The model.
    alpha_deg : array_like
        Alpha grid, deg.
    delta_cv_deg : float
        Control-vane deflection, deg.
    """
    a = np.radians(np.asarray(alpha_deg, dtype=float))
    X, U, F, dz = _solve_at_alpha(ac, a, math.radians(delta_cv_deg))
    return TrimSweep(
        alpha_deg=np.degrees(X[0]), q_degps=np.degrees(X[1]), delta_sht_deg=np.degrees(U[0]),
        x=X.T.copy(), u=U.T.copy(), ddelta_dalpha=dz[:, 0], residual=np.max(np.abs(F), axis=0),
    )


def trim_folds(ac: Aircraft, alpha_range_deg=None, *, delta_cv_deg=0.0, n_grid=1201, xtol_deg=1e-10):
    """Folds (limit points) of the trim curve in delta_sht: roots of d(delta_sht)/d(alpha).

    Located on a vectorized sweep and refined by Brent's method on the analytic slope (implicit
    differentiation of the trim equations), independently of the continuation engine, which must
    agree with it.

    Parameters
    ----------
    ac : Aircraft
        The model.
    alpha_range_deg : (float, float), optional
        Alpha range searched, deg (default: the tables' range).
    delta_cv_deg : float
        Control-vane deflection, deg.
    n_grid : int
        Points of the vectorized alpha sweep that brackets the roots.
    xtol_deg : float
        Root tolerance in alpha, deg.

    Returns
    -------
    list of TrimPoint
        Sorted by alpha; ``extra['ddelta_dalpha']`` holds the residual slope at the root.
    """
    from scipy.optimize import brentq

    if alpha_range_deg is None:
        alpha_range_deg = tuple(np.degrees(ac.data.alpha_rad[[0, -1]]))
    grid = np.linspace(alpha_range_deg[0], alpha_range_deg[1], n_grid)
    sw = trim_sweep(ac, grid, delta_cv_deg=delta_cv_deg)
    s = sw.ddelta_dalpha
    cv = math.radians(delta_cv_deg)

    def slope(a_deg):
        return float(_solve_at_alpha(ac, math.radians(a_deg), cv)[3][0, 0])

    out = []
    for i in np.flatnonzero(np.sign(s[:-1]) * np.sign(s[1:]) < 0):
        a = brentq(slope, grid[i], grid[i + 1], xtol=xtol_deg, rtol=1e-14)
        tp = trim(ac, alpha_deg=a, delta_cv_deg=delta_cv_deg)
        tp.extra["ddelta_dalpha"] = slope(a)
        out.append(tp)
    return out
