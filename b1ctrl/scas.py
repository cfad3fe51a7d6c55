"""Stability and control augmentation (SCAS) laws of the paper, Sec. V.A-B, by eigenstructure assignment.

Two idealized laws, both with the commanded angle of attack ``alpha_com`` as pilot input:

**SCAS-C0** (Sec. V.A, Fig. 12) — tail only, rigid-body-state feedback::

    delta_sht_cmd = -K_alpha alpha - K_q q + K_i xi,        xi_dot = alpha_com - alpha
    delta_sht     = 20/(s+20) delta_sht_cmd                  (actuator, unit DC gain)

In the ``u = -K y`` convention of :mod:`b1ctrl.ea`: ``y = [alpha, q, integrator]`` and
``K = [K_alpha, K_q, -K_i]``. The paper prints the actuator as ``s/(s+20)``, a washout that would
block the trim deflection; a unit-DC-gain lag ``20/(s+20)`` is what is meant and what is used. Three
gains place three eigenvalues (output feedback): the short period at ``-1.50 +- 1.50i`` (Table 4)
and the integrator mode at ``-1.0`` (:data:`INTEGRATOR_EIG`; the paper does not give it: slower
than the short period, a decade away from the actuator). The fourth (actuator) eigenvalue is
unconstrained, as in the paper, and reported.

**SCAS-C1** (Sec. V.B) — tail and control vanes (``50/(s+50)``) with a scheduled trim
feed-forward and a washout ``s/(s+VANE_WASHOUT)`` in the vane command::

    u_cmd = u_trim(alpha_com) - K(alpha_com) (y - y_trim(alpha_com))
    delta_cv_cmd_to_actuator = u_cmd[cv] - z,   z_dot = w_w (u_cmd[cv] - z)     (washout)

with ``y = [alpha, q, eta_1..4, eta_1..4_dot, z, integrator]`` (the paper's "full-state feedback
including the generalized displacements"; the rates eta_dot are needed too, since with only the
displacements 2 inputs x 7 signals cannot place the elastic eigenvalues plus the rigid ones).
``u_trim``, ``y_trim`` are the C1 open-loop trim at ``alpha = alpha_com`` with ``delta_cv = 0``
(the tail trims, integrator and washout references 0): on C1 that trim *is* the closed-loop
equilibrium. The washout has zero DC gain, so ``delta_cv = 0`` at every equilibrium on every
configuration (flown on C2 the integrator and the tail take up the residual trim error). Without
both, one integrator and two effectors let the gains choose the trim split, and the vanes carried
+165..-339 deg of trim. The feed-forward terms depend on ``alpha_com`` only, so the Jacobian is
still ``A - B K C``.
The actuator states are **not** fed back (they are not sensed in an idealized SCAS either), so the
two actuator eigenvalues are unconstrained. Twelve eigenvalues are assigned by output feedback:
Table 4 (short period, four elastic pairs), the washout mode at ``-VANE_WASHOUT`` and the integrator
at ``-1.0``. The two-input freedom shapes the eigenvectors (Sec. V.B):

* elastic modes: zero pitch-rate component (``zero_outputs`` on ``q``), met exactly;
* short period: desired vector ``alpha = 1, eta = eta_dot = 0`` (minimal elastic content), in the
  least-squares sense (the residual is stored in the schedule);
* integrator: desired vector ``integrator = 1, eta = eta_dot = 0``, least squares.

Closed-loop state order (any configuration)::

    [alpha, q, eta_1..N, eta_1..N_dot, delta_sht, (delta_cv, delta_cv_washout), integrator]

— the aircraft states first (:attr:`b1ctrl.model.Aircraft.states`), then the actuator and
washout states of the law, then the integrator ``xi = int (alpha_com - alpha) dt`` (rad s). SCAS-C0 holds
``delta_cv = 0`` (no vane actuator state). Flying a law on another configuration than its design
one simply leaves the aircraft states that are not among its signals unfed (SCAS-C0 on C1/C2:
the eta states are not fed back).

Design trim. Integral action makes ``alpha = alpha_com`` at every closed-loop equilibrium. The
design linearization is taken at the closed-loop equilibrium itself: for SCAS-C0 that is the
open-loop trim at ``alpha = alpha_com`` (``delta_sht`` trimmed, the integrator supplying it, as in
Fig. 12: no feed-forward); for SCAS-C1 it is the open-loop trim with ``delta_cv = 0``, which the
feed-forward makes the equilibrium for any K. Hence the closed-loop Jacobian at the breakpoints
has exactly the assigned eigenvalues.

Gains are scheduled on ``alpha_com`` only (see :mod:`b1ctrl.schedule` for why), either from a
:class:`~b1ctrl.schedule.GainSchedule` (look-up tables, interpolated) or computed on the fly at
each ``alpha_com`` (the paper's quasi-continuous scheme within AUTO).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from . import ea
from .errors import InputError, ScheduleError, TrimError, finite_number
from .schedule import GainSchedule

__all__ = [
    "ControlLaw", "LAWS", "INTEGRATOR_EIG", "VANE_WASHOUT", "SP_TARGET", "FLEX_TARGETS", "get_law",
    "DesignPoint", "design_point", "design_schedule", "default_grid",
    "ClosedLoop", "ClosedLoopTrim", "OnTheFlyGains", "closed_loop", "closed_loop_cli_linearize",
]

#: Short-period target, Table 4 (Cooper-Harper level 1: w_n = 2.12 rad/s, zeta = 0.70).
SP_TARGET = complex(-1.50, 1.50)
#: Elastic-mode targets, Table 4 (modes 1-4 of C1 without SCAS at cruise).
FLEX_TARGETS = (complex(-0.52, 12.4), complex(-2.67, 17.8), complex(-0.44, 21.2), complex(-0.30, 22.0))
#: Integrator eigenvalue (1/s). Not given in the paper: chosen slower than the short period
#: (|Re| 1.5) so that alpha_com tracking is dominated by a first-order lag of ~1 s, and a decade
#: below the actuators (20 and 50 rad/s) so that the unconstrained actuator roots stay clear.
INTEGRATOR_EIG = -1.0
#: Corner frequency of the SCAS-C1 vane-command washout s/(s+w), rad/s; its closed-loop mode is
#: placed at -w. Below the short period (2.1 rad/s) and the elastic modes (12-22 rad/s), which the
#: vanes act on, and below the integrator (1 rad/s) so that steady trim is left to the tail.
VANE_WASHOUT = 0.5
#: Default alpha_com grid of the schedules, deg (Sec. V.C: target range -10..20 deg).
DEFAULT_RANGE_DEG = (-10.0, 20.0)
DEFAULT_STEP_DEG = 0.25


@dataclass(frozen=True)
class ControlLaw:
    """Static description of a SCAS law.

    Attributes
    ----------
    name : str
    design_config : str
        Configuration the paper designs the law on.
    actuators : tuple of (state name, plant input index, bandwidth rad/s)
        First-order unit-DC-gain actuators ``w/(s+w)``, commanded by ``<state>_cmd``.
    elastic_feedback : bool
        Whether eta and eta_dot are fed back.
    washouts : tuple of (actuator index, w rad/s)
        Command channels with a washout ``s/(s+w)`` (state ``<actuator>_washout``, fed back and its
        mode placed at ``-w``): the channel's surface deflection is zero at every equilibrium.
    trim_feedforward : bool
        Whether the law schedules a trim feed-forward, ``u_cmd = u_trim - K (y - y_trim)`` with the
        design-configuration open-loop trim (``delta_cv = 0``) at ``alpha = alpha_com`` (SCAS-C1),
        or the integrator supplies the trim, ``u_cmd = -K y`` (SCAS-C0, Fig. 12).
    """

    name: str
    design_config: str
    actuators: tuple
    elastic_feedback: bool
    trim_feedforward: bool = False
    washouts: tuple = ()

    @property
    def commands(self) -> list:
        """Command (input) names, rows of K."""
        return [f"{a[0]}_cmd" for a in self.actuators]

    def signals(self, n_modes: int) -> list:
        """Fed-back signals (columns of K) for an aircraft with ``n_modes`` elastic modes."""
        s = ["alpha", "q"]
        if self.elastic_feedback:
            s += [f"eta{i + 1}" for i in range(n_modes)] + [f"eta{i + 1}_dot" for i in range(n_modes)]
        s += [f"{self.actuators[j][0]}_washout" for j, _ in self.washouts]
        return s + ["integrator"]

    def targets(self, n_modes: int, integrator_eig: float = INTEGRATOR_EIG):
        """Requested eigenvalues and their labels (short period first, then elastic, integrator)."""
        lam = [SP_TARGET, SP_TARGET.conjugate()]
        lab = ["short period", "short period"]
        if self.elastic_feedback:
            if n_modes != len(FLEX_TARGETS):
                raise InputError(f"{self.name} places {len(FLEX_TARGETS)} elastic modes (Table 4) but the "
                                 f"design configuration has {n_modes}")
            for i, t in enumerate(FLEX_TARGETS):
                lam += [t, t.conjugate()]
                lab += [f"elastic {i + 1}"] * 2
        for j, w in self.washouts:
            lam.append(complex(-w, 0.0))
            lab.append(f"{self.actuators[j][0]} washout")
        lam.append(complex(integrator_eig, 0.0))
        lab.append("integrator")
        return np.array(lam), lab


LAWS = {
    "scas-c0": ControlLaw("scas-c0", "C0", (("delta_sht", 0, 20.0),), False),
    "scas-c1": ControlLaw("scas-c1", "C1", (("delta_sht", 0, 20.0), ("delta_cv", 1, 50.0)), True, True,
                          ((1, VANE_WASHOUT),)),
}


def get_law(law) -> ControlLaw:
    """The :class:`ControlLaw` of a name (``"scas-c0"``, ``"scas-c1"``) or the law itself."""
    if isinstance(law, ControlLaw):
        return law
    key = str(law).lower()
    if key not in LAWS:
        raise InputError(f"unknown control law {law!r}; choose one of {', '.join(LAWS)}")
    return LAWS[key]


def _finite(name, v):
    return finite_number(name, v)


# ---------------------------------------------------------------------------------------------
class _ConstantGains:
    """Gain provider with a fixed K and fixed trim feed-forward (design iterations, tests)."""

    def __init__(self, K, commands, signals, u_trim=None, y_trim=None):
        self.K = np.asarray(K, dtype=float)
        self.commands, self.signals = list(commands), list(signals)
        self.u_trim = np.zeros(len(self.commands)) if u_trim is None else np.asarray(u_trim, dtype=float)
        self.y_trim = np.zeros(len(self.signals)) if y_trim is None else np.asarray(y_trim, dtype=float)

    def feedforward(self, alpha_com_deg):
        a = np.asarray(alpha_com_deg, dtype=float)
        if a.ndim == 0:
            return self.u_trim, self.y_trim
        return (np.broadcast_to(self.u_trim, a.shape + self.u_trim.shape),
                np.broadcast_to(self.y_trim, a.shape + self.y_trim.shape))

    def dfeedforward(self, alpha_com_deg):
        u, y = self.feedforward(alpha_com_deg)
        return np.zeros_like(u), np.zeros_like(y)

    def gains(self, alpha_com_deg):
        a = np.asarray(alpha_com_deg, dtype=float)
        return self.K if a.ndim == 0 else np.broadcast_to(self.K, a.shape + self.K.shape)

    def dgains(self, alpha_com_deg):
        return np.zeros_like(self.gains(alpha_com_deg))


class ClosedLoopTrim(NamedTuple):
    """Closed-loop equilibrium: state (SI, closed-loop order) and max-norm residual of ``rhs``."""

    x: np.ndarray
    residual: float


class ClosedLoop:
    """Nonlinear aircraft + SCAS model ``x_dot = f(x, alpha_com)`` for continuation and simulation.

    Build with :func:`closed_loop`. The parameter ``p = alpha_com`` is in **rad** in
    :meth:`rhs`, :meth:`jacobian`, :meth:`dfdp`; ``alpha_com_deg`` in deg elsewhere.

    Attributes
    ----------
    aircraft : Aircraft
        The flown configuration.
    law : ControlLaw
    provider : GainSchedule or OnTheFlyGains
        Gain source (``.gains(deg)``, ``.dgains(deg)`` per deg, ``.commands``, ``.signals``).
    states : list of str
        ``aircraft.states + actuator states + ["integrator"]``.
    n : int
    """

    def __init__(self, ac, law, provider):
        self.aircraft = ac
        self.law = get_law(law)
        self.provider = provider
        npl = ac.n
        self.n_plant = npl
        na = len(self.law.actuators)
        self.states = (list(ac.states) + [a[0] for a in self.law.actuators]
                       + [f"{self.law.actuators[j][0]}_washout" for j, _ in self.law.washouts] + ["integrator"])
        self.n = len(self.states)
        self.i_int = self.n - 1
        self.act_idx = np.arange(npl, npl + na)
        self.act_in = np.array([a[1] for a in self.law.actuators])
        self.act_w = np.array([a[2] for a in self.law.actuators], dtype=float)
        # washout filters s/(s+w_w) in command channels: command = u_cmd - z, z_dot = w_w (u_cmd - z)
        self.wo_idx = np.arange(npl + na, npl + na + len(self.law.washouts), dtype=int)
        self.wo_ch = np.array([j for j, _ in self.law.washouts], dtype=int)
        self.wo_w = np.array([w for _, w in self.law.washouts], dtype=float)
        self._B = np.zeros((self.n, na))
        self._B[self.act_idx, np.arange(na)] = self.act_w
        self._B[self.wo_idx, self.wo_ch] = self.wo_w
        if list(provider.commands) != self.law.commands:
            raise ScheduleError(f"gain schedule commands {provider.commands} do not match law {self.law.name} "
                                f"({self.law.commands})")
        missing = [s for s in provider.signals if s not in self.states]
        if missing:
            raise ScheduleError(f"the {self.law.name} gains feed back {', '.join(missing)}, which configuration "
                                f"{ac.config} does not have; fly it on a configuration with these states")
        self.sig_idx = np.array([self.states.index(s) for s in provider.signals])
        self.name = f"{ac.config}+{self.law.name.upper()}"

    def __repr__(self) -> str:
        return f"ClosedLoop({self.name}, n={self.n}, states={self.states})"

    # ---- vector field -------------------------------------------------------------------
    def _split(self, x):
        x = np.asarray(x, dtype=float)
        if x.shape[0] != self.n:
            raise InputError(f"closed-loop state has {x.shape[0]} entries, {self.name} has {self.n} ({self.states})")
        single = x.ndim == 1
        X = x[:, None] if single else x
        U = np.zeros((2, X.shape[1]))
        U[self.act_in] = X[self.act_idx]
        return X, U, single

    def _K(self, p):
        """Gains at p (rad): (m, s) for scalar p, else (k, m, s)."""
        return self.provider.gains(np.degrees(p))

    def _ff(self, p, derivative=False):
        """Trim feed-forward at p (rad) as columns: u_trim (m, 1|k), y_trim (s, 1|k).

        With ``derivative`` the slopes per **rad**. Providers without a feed-forward give zeros.
        """
        p = np.asarray(p, dtype=float)
        m, s = len(self.act_idx), len(self.sig_idx)
        fn = getattr(self.provider, "dfeedforward" if derivative else "feedforward", None)
        if fn is None:
            shape = (1,) if p.ndim == 0 else p.shape
            return np.zeros((m,) + shape), np.zeros((s,) + shape)
        u, y = fn(np.degrees(p))
        u, y = np.asarray(u, dtype=float), np.asarray(y, dtype=float)
        if derivative:
            u, y = u * (180.0 / math.pi), y * (180.0 / math.pi)
        if p.ndim == 0:
            return u[:, None], y[:, None]
        return u.T, y.T

    def command(self, x, alpha_com_rad):
        """Actuator commands ``u_cmd = u_trim - K (y - y_trim)`` at ``alpha_com`` (rad), shape (m,) or (m, k)."""
        X, _, single = self._split(x)
        K = self._K(alpha_com_rad)
        ut, yt = self._ff(alpha_com_rad)
        E = X[self.sig_idx] - yt
        uc = ut - (K @ E if np.ndim(K) == 2 else np.einsum("kms,sk->mk", K, E))
        return uc[:, 0] if single else uc

    def rhs(self, x, alpha_com_rad):
        """Closed-loop state derivative.

        Parameters
        ----------
        x : array_like, shape (n,) or (n, k)
            Closed-loop state (SI), columns evaluated at once.
        alpha_com_rad : float or array_like (k,)
            Commanded angle of attack, rad.

        Returns
        -------
        ndarray, shape like ``x``
        """
        X, U, single = self._split(x)
        p = np.asarray(alpha_com_rad, dtype=float)
        F = np.empty_like(X)
        F[:self.n_plant] = self.aircraft.rhs(X[:self.n_plant], U)
        uc = self.command(X, p)
        F[self.act_idx] = self.act_w[:, None] * (uc - X[self.act_idx])
        if self.wo_idx.size:
            Z = X[self.wo_idx]
            F[self.act_idx[self.wo_ch]] -= self.act_w[self.wo_ch, None] * Z
            F[self.wo_idx] = self.wo_w[:, None] * (uc[self.wo_ch] - Z)
        F[self.i_int] = p - X[0]
        return F[:, 0] if single else F

    def jacobian(self, x, alpha_com_rad):
        """Analytic ``df/dx`` (exact: the gains depend on alpha_com only).

        Returns
        -------
        ndarray, shape (n, n) or (k, n, n)
        """
        X, U, single = self._split(x)
        k = X.shape[1]
        J = self.open_loop_jacobian(X, U)
        K = np.asarray(self._K(alpha_com_rad))
        if K.ndim == 2:
            K = np.broadcast_to(K, (k,) + K.shape)
        J[:, :, self.sig_idx] -= np.einsum("nm,kms->kns", self._B, K)
        return J[0] if single else J

    def open_loop_jacobian(self, X, U):
        """Jacobian of the augmented system with the loop open (K = 0), shape (k, n, n)."""
        npl, n = self.n_plant, self.n
        Ap, Bp = self.aircraft.jacobian(X[:npl], U)
        k = X.shape[1]
        J = np.zeros((k, n, n))
        J[:, :npl, :npl] = Ap
        for ia, ii, w in zip(self.act_idx, self.act_in, self.act_w):
            J[:, :npl, ia] = Bp[:, :, ii]
            J[:, ia, ia] = -w
        for iz, j, w in zip(self.wo_idx, self.wo_ch, self.wo_w):
            J[:, self.act_idx[j], iz] = -self.act_w[j]
            J[:, iz, iz] = -w
        J[:, self.i_int, 0] = -1.0
        return J

    def input_matrix(self):
        """``d f / d u_cmd`` of the augmented system (n, m): actuator (and washout) bandwidths."""
        return self._B.copy()

    def output_matrix(self):
        """Selection of the fed-back signals, ``y = C x`` (s, n)."""
        C = np.zeros((len(self.sig_idx), self.n))
        C[np.arange(len(self.sig_idx)), self.sig_idx] = 1.0
        return C

    def dfdp(self, x, alpha_com_rad):
        """``d f / d alpha_com`` (alpha_com in rad), including the schedule slopes.

        ``d u_cmd / d alpha_com = du_trim - dK (y - y_trim) + K dy_trim``.

        Returns
        -------
        ndarray, shape (n,) or (n, k)
        """
        X, _, single = self._split(x)
        p = np.asarray(alpha_com_rad, dtype=float)
        dK = np.asarray(self.provider.dgains(np.degrees(p))) * (180.0 / math.pi)  # per rad
        K = np.asarray(self._K(p))
        ut, yt = self._ff(p)
        dut, dyt = self._ff(p, derivative=True)
        E = X[self.sig_idx] - yt

        def mul(M, V):
            return M @ V if M.ndim == 2 else np.einsum("kms,sk->mk", M, V)

        G = np.zeros_like(X)
        duc = dut - mul(dK, E) + mul(K, dyt)
        G[:] = self._B @ duc
        G[self.i_int] = 1.0
        return G[:, 0] if single else G

    # ---- equilibria and linearization ---------------------------------------------------
    def initial_guess(self, alpha_com_deg):
        """Open-loop trim at ``alpha = alpha_com`` (vanes 0) with the integrator fitted to it."""
        a = _finite("alpha_com_deg", alpha_com_deg)
        tp = self.aircraft.trim(alpha_deg=a)
        x = np.zeros(self.n)
        x[:self.n_plant] = tp.x
        x[self.act_idx] = tp.u[self.act_in]
        K = np.asarray(self.provider.gains(a))
        ut, yt = (v[:, 0] for v in self._ff(math.radians(a)))
        kint = K[:, -1].copy()
        kint[self.wo_ch] = 0.0          # a washed-out channel has no steady command to match
        if np.any(kint != 0):
            # u_cmd = u_trim - K (y - y_trim) must reproduce the actuator states: least squares in xi
            rest = ut - K[:, :-1] @ (x[self.sig_idx[:-1]] - yt[:-1]) + K[:, -1] * yt[-1]
            x[self.i_int] = float(np.dot(kint, rest - x[self.act_idx]) / np.dot(kint, kint))
        if self.wo_idx.size:
            uc = self.command(x, math.radians(a))
            x[self.wo_idx] = uc[self.wo_ch] - x[self.act_idx[self.wo_ch]]
        return x

    def trim(self, alpha_com_deg, x0=None, tol: float = 1e-12, max_iter: int = 30) -> ClosedLoopTrim:
        """Closed-loop equilibrium at ``alpha_com`` by Newton on the analytic Jacobian.

        Parameters
        ----------
        alpha_com_deg : float
            Commanded alpha, deg.
        x0 : array_like, optional
            Start (default :meth:`initial_guess`).
        tol : float
            Required max-norm of :meth:`rhs`.

        Returns
        -------
        ClosedLoopTrim
            ``(x, residual)``; ``x[0] == alpha_com`` to rounding (integral action).

        Raises
        ------
        TrimError
            Newton did not converge (singular Jacobian: the closed loop has a fold here).
        """
        a = _finite("alpha_com_deg", alpha_com_deg)
        p = math.radians(a)
        x = self.initial_guess(a) if x0 is None else np.array(x0, dtype=float)
        last = math.inf
        for it in range(max_iter + 1):
            f = self.rhs(x, p)
            res = float(np.max(np.abs(f)))
            # large gains (SCAS-C1: |K| ~ 1e2) put the rounding floor of rhs above 1e-13: accept
            # a residual that has stopped decreasing once it is within 1e3 tol
            if res <= tol or (res <= 1e3 * tol and res >= 0.5 * last):
                return ClosedLoopTrim(x, res)
            if it == max_iter:
                break
            last = res
            try:
                dx = np.linalg.solve(self.jacobian(x, p), -f)
            except np.linalg.LinAlgError:
                raise TrimError(f"{self.name}: closed-loop Jacobian singular at alpha_com = {a:.4g} deg "
                                f"(residual {res:.2e}); a fold of the closed loop, use continuation") from None
            x = x + dx
            if not np.all(np.isfinite(x)):
                break
        raise TrimError(f"{self.name}: closed-loop trim at alpha_com = {a:.4g} deg did not converge in "
                        f"{max_iter} iterations (residual {res:.2e})")

    def linearize(self, alpha_com_deg, x=None):
        """Linearization at the closed-loop trim as a named ``control.StateSpace``.

        Input ``alpha_com`` (rad; ``B = dfdp``, including the schedule slope), outputs = states.

        Parameters
        ----------
        alpha_com_deg : float
        x : array_like, optional
            Operating point (default: :meth:`trim`).
        """
        import control

        a = _finite("alpha_com_deg", alpha_com_deg)
        if x is None:
            x = self.trim(a).x
        p = math.radians(a)
        A = self.jacobian(x, p)
        B = self.dfdp(x, p)[:, None]
        return control.ss(A, B, np.eye(self.n), np.zeros((self.n, 1)), states=list(self.states),
                          inputs=["alpha_com"], outputs=list(self.states), name=self.name)

    def gains(self, alpha_com_deg) -> dict:
        """Named gains ``K[cmd,signal]`` at ``alpha_com`` (deg)."""
        from .schedule import gain_column

        K = np.asarray(self.provider.gains(float(alpha_com_deg)))
        return {gain_column(c, s): float(K[i, j]) for i, c in enumerate(self.provider.commands)
                for j, s in enumerate(self.provider.signals)}


# ---------------------------------------------------------------------------------------------
@dataclass
class DesignPoint:
    """EA design at one alpha_com.

    Attributes
    ----------
    alpha_com_deg : float
    x : ndarray
        Closed-loop equilibrium (design point), SI, closed-loop state order.
    K : ndarray, shape (m, s)
    result : ea.AssignmentResult
    targets : ndarray of complex
    labels : list of str
    iterations : int
        Fixed-point iterations (design trim <-> gain); 1 for a trim feed-forward law.
    states, commands, signals : list of str
    u_trim, y_trim : ndarray, shapes (m,), (s,)
        Trim feed-forward of ``u_cmd = u_trim - K (y - y_trim)`` (zeros for SCAS-C0).
    """

    alpha_com_deg: float
    x: np.ndarray
    K: np.ndarray
    result: object
    targets: np.ndarray
    labels: list
    iterations: int
    states: list
    commands: list
    signals: list
    u_trim: np.ndarray | None = None
    y_trim: np.ndarray | None = None


def _ea_specs(law: ControlLaw, states: list, k: int):
    """Eigenvector specifications of Sec. V.B (SCAS-C1); none for single-input SCAS-C0."""
    if not law.elastic_feedback:
        return {}
    n = len(states)
    el = [i for i, s in enumerate(states) if s.startswith("eta")]
    vectors, weights, zero = [None] * k, [None] * k, [None] * k

    def spec(lead):
        v = np.full(n, np.nan)
        v[el] = 0.0
        v[states.index(lead)] = 1.0
        w = np.ones(n)
        # the normalising entry dominates so the remaining freedom minimises the elastic content
        w[states.index(lead)] = 1e3
        return v, w

    vectors[0], weights[0] = spec("alpha")          # short period (partner derived)
    for i in range(2, 2 + 2 * len(FLEX_TARGETS), 2):  # elastic pairs: no pitch rate
        zero[i] = [states.index("q")]
    vectors[k - 1], weights[k - 1] = spec("integrator")
    return {"vectors": vectors, "weights": weights, "zero_outputs": zero}


def design_point(ac, law, alpha_com_deg, *, integrator_eig: float = INTEGRATOR_EIG, tol: float = 1e-13,
                 max_iter: int = 40, x0=None) -> DesignPoint:
    """Eigenstructure-assignment gain at one ``alpha_com`` on the design configuration ``ac``.

    The plant is linearized at the closed-loop equilibrium (``alpha = alpha_com``) and gains are
    assigned with :func:`b1ctrl.ea.assign` (output feedback ``u_cmd = -K C x``).

    * Trim feed-forward law (SCAS-C1): the design point is the open-loop trim at
      ``alpha = alpha_com`` with ``delta_cv = 0`` (``delta_sht`` trims), integrator 0; it is also the
      feed-forward ``u_trim`` (actuator trim) and ``y_trim`` (trim signals, integrator 0), so it is
      the closed-loop equilibrium whatever K is, and one assignment suffices.
    * Integrator-trimmed law (SCAS-C0): the integrator value at equilibrium depends on K; trim and
      gain are iterated to a fixed point (one step in practice: alpha and delta_sht are fixed by the
      aircraft, only the integrator coordinate moves).

    Parameters
    ----------
    ac : Aircraft
        Design configuration.
    law : str or ControlLaw
    alpha_com_deg : float
    integrator_eig : float
        Integrator eigenvalue, 1/s (negative).
    tol : float
        Fixed-point tolerance on the equilibrium (max-norm, SI).

    Returns
    -------
    DesignPoint

    Raises
    ------
    InputError, ea.EAError, TrimError
    """
    law = get_law(law)
    a = _finite("alpha_com_deg", alpha_com_deg)
    ie = _finite("integrator_eig", integrator_eig)
    if ie >= 0:
        raise InputError(f"integrator eigenvalue must be negative (stable), got {ie:g}")
    signals = law.signals(ac.n_modes)
    lam, labels = law.targets(ac.n_modes, ie)
    prov = _ConstantGains(np.zeros((len(law.commands), len(signals))), law.commands, signals)
    cl = ClosedLoop(ac, law, prov)
    p = math.radians(a)
    B = cl.input_matrix()
    C = cl.output_matrix()
    specs = _ea_specs(law, cl.states, lam.size)
    if law.trim_feedforward:
        tp = ac.trim(alpha_deg=a)                       # delta_cv = 0: the tail trims the aircraft
        x = np.zeros(cl.n)
        x[:cl.n_plant] = tp.x
        x[cl.act_idx] = tp.u[cl.act_in]
        x[cl.i_int] = 0.0                               # integrator reference 0
        ut, yt = x[cl.act_idx].copy(), x[cl.sig_idx].copy()
        X, U, _ = cl._split(x)
        res = ea.assign(cl.open_loop_jacobian(X, U)[0], B, lam, C=C, **specs)
        prov.K, prov.u_trim, prov.y_trim = res.K, ut, yt
        r = float(np.max(np.abs(cl.rhs(x, p))))
        if not r <= 1e-9:
            raise TrimError(f"{law.name} design at alpha_com = {a:g} deg: the open-loop trim is not a closed-loop "
                            f"equilibrium (residual {r:.1e})")
        return DesignPoint(a, x, res.K, res, lam, labels, 1, list(cl.states), law.commands, signals, ut, yt)
    x = cl.initial_guess(a) if x0 is None else np.array(x0, dtype=float)
    x[0] = p
    for it in range(1, max_iter + 1):
        X, U, _ = cl._split(x)
        A = cl.open_loop_jacobian(X, U)[0]
        res = ea.assign(A, B, lam, C=C, **specs)
        prov.K = res.K
        if it == 1:
            x = cl.initial_guess(a)  # integrator consistent with the first gain
        x_new = cl.trim(a, x0=x, tol=1e-13).x  # the equilibrium this gain gives
        step = float(np.max(np.abs(x_new - x)))
        x = x_new
        if step <= tol:
            # recompute K at the converged point: it is the gain the equilibrium belongs to
            X, U, _ = cl._split(x)
            res = ea.assign(cl.open_loop_jacobian(X, U)[0], B, lam, C=C, **specs)
            return DesignPoint(a, x, res.K, res, lam, labels, it, list(cl.states), law.commands, signals,
                               np.zeros(len(law.commands)), np.zeros(len(signals)))
    raise TrimError(f"{law.name} design at alpha_com = {a:g} deg: design trim and gain did not converge "
                    f"in {max_iter} fixed-point iterations (last step {step:.1e})")


def default_grid(alpha_min_deg=DEFAULT_RANGE_DEG[0], alpha_max_deg=DEFAULT_RANGE_DEG[1],
                 step_deg=DEFAULT_STEP_DEG) -> np.ndarray:
    """Breakpoints ``alpha_min, alpha_min + step, ..., alpha_max`` (the end point always included)."""
    lo = _finite("alpha_min", alpha_min_deg)
    hi = _finite("alpha_max", alpha_max_deg)
    st = _finite("step", step_deg)
    if st <= 0:
        raise InputError(f"--step must be positive, got {st:g} deg")
    if hi <= lo:
        raise InputError(f"--alpha-max ({hi:g}) must exceed --alpha-min ({lo:g})")
    n = int(math.floor((hi - lo) / st + 1e-9)) + 1
    if n > 20001:
        raise InputError(f"{n} breakpoints for step {st:g} deg is too many; use a step >= {(hi - lo) / 20000:.3g} deg")
    g = lo + st * np.arange(n)
    if hi - g[-1] > 1e-9 * max(1.0, abs(hi)):
        g = np.append(g, hi)
    else:
        g[-1] = hi
    return g


def design_schedule(law, ac=None, alpha_com_deg=None, *, integrator_eig: float = INTEGRATOR_EIG,
                    interpolation: str = "cubic", data=None) -> GainSchedule:
    """Gain schedule of a law over an alpha_com grid.

    Parameters
    ----------
    law : str or ControlLaw
    ac : Aircraft, optional
        Design configuration (default: the law's, ``C0`` or ``C1``, from ``data``).
    alpha_com_deg : array_like, optional
        Breakpoints, deg, strictly increasing (default :func:`default_grid`: -10..20 step 0.25).
    integrator_eig : float
    interpolation : {"cubic", "pchip", "linear"}
    data : path-like, optional
        Data directory when ``ac`` is not given.

    Returns
    -------
    GainSchedule
    """
    from .model import aircraft

    law = get_law(law)
    if ac is None:
        ac = aircraft(law.design_config, data=data)
    grid = default_grid() if alpha_com_deg is None else np.asarray(alpha_com_deg, dtype=float)
    if grid.ndim != 1 or grid.size < 2 or not np.all(np.isfinite(grid)) or not np.all(np.diff(grid) > 0):
        raise InputError("alpha_com breakpoints must be at least 2 finite, strictly increasing values")
    t0 = time.perf_counter()
    pts = []
    for a in grid:
        pts.append(design_point(ac, law, a, integrator_eig=integrator_eig))
    build_s = time.perf_counter() - t0
    p0 = pts[0]
    res = [pt.result for pt in pts]
    return GainSchedule(
        law=law.name, design_config=ac.config, alpha_com_deg=grid, commands=p0.commands, signals=p0.signals,
        K=np.stack([pt.K for pt in pts]), trim_states=p0.states, trim=np.stack([pt.x for pt in pts]),
        targets=p0.targets, target_labels=p0.labels, eig=np.stack([r.eigenvalues for r in res]),
        unassigned=np.stack([r.unassigned for r in res]),
        cond_V=np.array([r.condition for r in res]), gain_norm=np.array([r.gain_norm for r in res]),
        max_eig_rel_err=np.array([float(np.max(r.eigenvalue_errors)) for r in res]),
        vec_res=np.stack([np.maximum(r.residuals, r.zero_output_residuals) for r in res]),
        interpolation=interpolation,
        u_trim=np.stack([pt.u_trim for pt in pts]), y_trim=np.stack([pt.y_trim for pt in pts]),
        trim_feedforward=law.trim_feedforward,
        meta={"integrator_eig": float(integrator_eig), "build_seconds": round(build_s, 3),
              "actuators": {a[0]: f"{a[2]:g}/(s+{a[2]:g})" for a in law.actuators},
              "data_dir": str(ac.data_dir)})


class OnTheFlyGains:
    """Gains designed at every requested alpha_com (the paper's quasi-continuous scheme).

    ``dgains`` and ``dfeedforward`` by central differences of the point designs (step ``h_deg``).
    Designs are cached. The trim feed-forward (SCAS-C1) is the exact design trim at every alpha_com.

    Parameters
    ----------
    design_ac : Aircraft
        Design configuration.
    law : str or ControlLaw
    integrator_eig : float
    h_deg : float
        Finite-difference step for dK/dalpha_com, deg.
    """

    def __init__(self, design_ac, law, integrator_eig: float = INTEGRATOR_EIG, h_deg: float = 1e-3):
        self.design_ac = design_ac
        self.law = get_law(law)
        self.integrator_eig = float(integrator_eig)
        self.h = float(h_deg)
        self.commands = self.law.commands
        self.signals = self.law.signals(design_ac.n_modes)
        self._cache = {}
        self.design_config = design_ac.config

    def design(self, alpha_com_deg) -> DesignPoint:
        key = float(alpha_com_deg)
        if key not in self._cache:
            if len(self._cache) > 4096:
                self._cache.clear()
            self._cache[key] = design_point(self.design_ac, self.law, key, integrator_eig=self.integrator_eig)
        return self._cache[key]

    def gains(self, alpha_com_deg):
        a = np.asarray(alpha_com_deg, dtype=float)
        if a.ndim == 0:
            return self.design(float(a)).K
        return np.stack([self.design(float(v)).K for v in a.ravel()]).reshape(a.shape + (len(self.commands),
                                                                                         len(self.signals)))

    def dgains(self, alpha_com_deg):
        a = np.asarray(alpha_com_deg, dtype=float)
        return (self.gains(a + self.h) - self.gains(a - self.h)) / (2.0 * self.h)

    def feedforward(self, alpha_com_deg):
        a = np.asarray(alpha_com_deg, dtype=float)
        if a.ndim == 0:
            d = self.design(float(a))
            return d.u_trim, d.y_trim
        ds = [self.design(float(v)) for v in a.ravel()]
        return (np.stack([d.u_trim for d in ds]).reshape(a.shape + (len(self.commands),)),
                np.stack([d.y_trim for d in ds]).reshape(a.shape + (len(self.signals),)))

    def dfeedforward(self, alpha_com_deg):
        a = np.asarray(alpha_com_deg, dtype=float)
        (up, yp), (um, ym) = self.feedforward(a + self.h), self.feedforward(a - self.h)
        return (up - um) / (2.0 * self.h), (yp - ym) / (2.0 * self.h)


_SCHEDULE_CACHE: dict = {}


def closed_loop(ac, law, schedule=None, *, design=None, integrator_eig: float = INTEGRATOR_EIG) -> ClosedLoop:
    """Aircraft + SCAS nonlinear model.

    Parameters
    ----------
    ac : Aircraft
        Flown configuration (any: C0, C1, C2, ``C1x<factor>``).
    law : {"scas-c0", "scas-c1"} or ControlLaw
    schedule : None, "on-the-fly", GainSchedule or path-like
        ``None``: the default schedule (-10..20 deg, step 0.25) designed on ``design`` (built once
        per process and cached); ``"on-the-fly"``: gains designed at each alpha_com; a
        :class:`GainSchedule` or the path of a schedule CSV.
    design : Aircraft, optional
        Design configuration (default: the law's, loaded from ``ac``'s data directory).
    integrator_eig : float
        For computed gains.

    Returns
    -------
    ClosedLoop

    Examples
    --------
    >>> import b1ctrl, numpy as np
    >>> from b1ctrl.scas import closed_loop
    >>> cl = closed_loop(b1ctrl.aircraft("C0"), "scas-c0", "on-the-fly")
    >>> cl.states
    ['alpha', 'q', 'delta_sht', 'integrator']
    >>> x, res = cl.trim(5.0)
    >>> bool(abs(np.degrees(x[0]) - 5.0) < 1e-9)
    True
    """
    from .model import aircraft

    law = get_law(law)

    def design_ac():
        if design is not None:
            return design
        if ac.config == law.design_config and (law.design_config == "C0" or ac.flexible):
            return ac
        return aircraft(law.design_config, data=ac.data_dir, extrapolate=ac.extrapolate)

    if isinstance(schedule, (GainSchedule, OnTheFlyGains, _ConstantGains)):
        prov = schedule
    elif isinstance(schedule, str) and schedule.lower() in ("on-the-fly", "onthefly", "continuous"):
        prov = OnTheFlyGains(design_ac(), law, integrator_eig)
    elif schedule is None:
        dac = design_ac()
        key = (law.name, str(dac.data_dir), dac.config, float(integrator_eig))
        if key not in _SCHEDULE_CACHE:
            _SCHEDULE_CACHE[key] = design_schedule(law, dac, integrator_eig=integrator_eig)
        prov = _SCHEDULE_CACHE[key]
    elif isinstance(schedule, (str, Path)):
        prov = GainSchedule.from_csv(schedule, law=law.name)
    else:
        raise InputError(f"schedule must be None, 'on-the-fly', a GainSchedule or a CSV path, got {schedule!r}")
    if isinstance(prov, GainSchedule) and prov.law != law.name:
        raise ScheduleError(f"schedule is for law {prov.law!r}, not {law.name!r}")
    return ClosedLoop(ac, law, prov)


def closed_loop_cli_linearize(args):
    """Back end of ``b1ctrl linearize/modes --law ... --alpha-com DEG [--schedule FILE]``.

    Returns
    -------
    (control.StateSpace, dict)
        The closed-loop linearization (input alpha_com, outputs = states) and an info dict
        (``alpha_deg``, ``alpha_com_deg``, ``delta_sht_deg``, ``delta_cv_deg``, ``q_degps``, gains...).
    """
    from .model import aircraft

    if getattr(args, "alpha_com", None) is None:
        raise InputError(f"--law {args.law} needs --alpha-com DEG (the commanded angle of attack)")
    if getattr(args, "alpha", None) is not None or getattr(args, "delta_sht", None) is not None:
        raise InputError("with --law the operating point is set by --alpha-com; drop --alpha/--delta-sht")
    ac = aircraft(args.config, stiffness=args.stiffness, data=args.data, extrapolate=args.extrapolate)
    sched = getattr(args, "schedule", None)
    cl = closed_loop(ac, args.law, sched if sched is not None else "on-the-fly")
    a = float(args.alpha_com)
    x, res = cl.trim(a)
    sys_ = cl.linearize(a, x=x)
    st = cl.states
    u = np.zeros(2)
    u[cl.act_in] = x[cl.act_idx]
    prov = cl.provider
    info = {
        "config": ac.config,
        "law": cl.law.name,
        "design_config": getattr(prov, "design_config", None),
        "schedule": str(sched) if sched is not None else "on-the-fly",
        "alpha_com_deg": a,
        "alpha_deg": math.degrees(x[0]),
        "q_degps": math.degrees(x[1]),
        "delta_sht_deg": math.degrees(u[0]),
        "delta_cv_deg": math.degrees(u[1]),
        "integrator": float(x[st.index("integrator")]),
        "residual": res,
        "in_validity_range": bool(ac.in_validity(x[0])),
        "gains": cl.gains(a),
        "states": {s: (math.degrees(v) if s in ("alpha", "q", "delta_sht", "delta_cv") else float(v))
                   for s, v in zip(st, x)},
    }
    if isinstance(prov, GainSchedule):
        lo, hi = prov.range_deg
        if not lo <= a <= hi:
            info["note"] = f"alpha_com outside the schedule {lo:g}..{hi:g} deg: gains clipped"
    return sys_, info
