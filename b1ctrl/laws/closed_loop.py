"""Nonlinear aircraft + SCAS closed loop ``x_dot = f(x, alpha_com)`` (Sec. V, Figs. 12 and 22).

See :mod:`b1ctrl.laws.definitions` for the law structure and state order.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from b1ctrl.aircraft.model import control_name
from b1ctrl.errors import InputError, ScheduleError, TrimError, finite_number
from b1ctrl.laws.definitions import get_law

__all__ = ["ClosedLoop", "ClosedLoopTrim"]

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

    Follows :class:`b1ctrl.linear.protocol.ParametrizedSystem` (parameter ``alpha_com``), like
    :class:`b1ctrl.aircraft.OpenLoop` for the unaugmented aircraft.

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
        self._law_memo = None
        self._jac_template = None
        self._rhs_kernel = None   # (kernel, packed loop, omega and zeta packed) or (): see _compiled_rhs
        self._jac_kernel = None   # see _compiled_jacobian
        self._B = np.zeros((self.n, na))
        self._B[self.act_idx, np.arange(na)] = self.act_w
        self._B[self.wo_idx, self.wo_ch] = self.wo_w
        if list(provider.commands) != self.law.commands:
            raise ScheduleError(f"gain schedule commands {provider.commands} do not match law {self.law.name} "
                                f"({self.law.commands})")
        # a schedule edited to drop (or add) a feedback signal would fly a different law, unstable
        # as often as not: the signals must be exactly the law's for the schedule's mode count
        n_eta = sum(1 for s in provider.signals if s.startswith("eta") and s[3:].isdigit())
        expected = self.law.signals(n_eta)
        if list(provider.signals) != expected:
            raise ScheduleError(f"gain schedule signals {list(provider.signals)} do not match law {self.law.name} "
                                f"({expected})")
        missing = [s for s in provider.signals if s not in self.states]
        if missing:
            raise ScheduleError(f"the {self.law.name} gains feed back {', '.join(missing)}, which configuration "
                                f"{ac.config} does not have; fly it on a configuration with these states")
        self.sig_idx = np.array([self.states.index(s) for s in provider.signals])
        self.name = f"{ac.config}+{self.law.name.upper()}"
        self.cp_name = "alpha_com"

    def __repr__(self) -> str:
        return f"ClosedLoop({self.name}, n={self.n}, states={self.states})"

    # ---- vector field -------------------------------------------------------------------
    def _split(self, x):
        x = np.asarray(x, dtype=float)
        if x.ndim not in (1, 2) or x.shape[0] != self.n:
            raise InputError(f"closed-loop state has shape {x.shape}, {self.name} needs ({self.n},) or ({self.n}, k) "
                             f"({self.states})")
        single = x.ndim == 1
        X = x[:, None] if single else x
        U = np.zeros((2, X.shape[1]))
        U[self.act_in] = X[self.act_idx]
        return X, U, single

    def _one_point(self, x, p):
        """``x`` as a float (n,) array when ``(x, p)`` is one point and one command, else None.

        rhs, jacobian and dfdp take their one-point paths then; everything else (columns,
        vector commands, wrong shapes) goes through :meth:`_split` and its checks.
        """
        if isinstance(p, float) or np.ndim(p) == 0:
            xa = np.asarray(x, dtype=float)
            if xa.shape == (self.n,):
                return xa
        return None

    def _inputs_point(self, x):
        """Aircraft inputs (delta_sht, delta_cv) at one point: the actuator states, zero if absent."""
        u = np.zeros(2)
        u[self.act_in] = x[self.act_idx]
        return u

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
        xa = self._one_point(x, alpha_com_rad)
        if xa is not None:
            return self.rhs_point(xa, float(alpha_com_rad))
        X, U, single = self._split(x)
        p = np.asarray(alpha_com_rad, dtype=float)
        ker = self._compiled_rhs()
        if ker is not None and p.ndim <= 1 and p.size in (1, X.shape[1]):
            # the compiled loop (laws/compiled.py): a difference Jacobian's or a collocation
            # mesh's columns at about 0.3 us each, against 150 us a call for the array code
            F = np.empty(X.shape)
            ker[0](np.ascontiguousarray(X), np.ascontiguousarray(p.reshape(-1)), ker[1], F)
            return F[:, 0] if single else F
        F = np.empty_like(X)
        F[:self.n_plant] = self.aircraft.rhs_columns(X[:self.n_plant], U)  # shapes checked by _split
        uc = self.command(X, p)
        F[self.act_idx] = self.act_w[:, None] * (uc - X[self.act_idx])
        if self.wo_idx.size:
            Z = X[self.wo_idx]
            F[self.act_idx[self.wo_ch]] -= self.act_w[self.wo_ch, None] * Z
            F[self.wo_idx] = self.wo_w[:, None] * (uc[self.wo_ch] - Z)
        F[self.i_int] = p - X[0]
        return F[:, 0] if single else F

    def _compiled_rhs(self):
        """``(closed_loop_rhs_columns, packed loop)``, or None (numba off, gains designed on the
        fly, a plant that does not extrapolate); packed once, the modal frequencies and
        damping refreshed when a stiffness study has replaced them."""
        ker = self._rhs_kernel
        if ker is None:
            from b1ctrl.interp import _kernel

            ker = ()
            if _kernel() is not None:
                from b1ctrl.laws.compiled import closed_loop_params, closed_loop_rhs_columns

                prm = closed_loop_params(self, 0.0, 0.0, 0.0)
                if prm is not None:
                    ac = self.aircraft
                    ker = (closed_loop_rhs_columns, prm, ac.omega, getattr(ac, "zeta", None))
            self._rhs_kernel = ker
        if not ker:
            return None
        ac = self.aircraft
        if ac.omega is not ker[2] or getattr(ac, "zeta", None) is not ker[3]:
            modal = ker[1][0][3]   # point_params: rows omega, zeta, s_eta, g_adot
            if modal.shape[1]:
                modal[0] = ac.omega
                modal[1] = ac.zeta
            ker = self._rhs_kernel = (ker[0], ker[1], ac.omega, getattr(ac, "zeta", None))
        return ker

    def _compiled_jacobian(self):
        """``(closed_loop_jacobian_columns, packed loop, packed Jacobian data)`` or None (as
        :meth:`_compiled_rhs`, whose packed loop it shares)."""
        ker = self._compiled_rhs()
        if ker is None:
            return None
        jk = self._jac_kernel
        if jk is None or jk[1] is not ker[1]:
            from b1ctrl.laws.compiled import closed_loop_jacobian_columns

            ac = self.aircraft
            A0, B0 = getattr(ac, "_jt", None) or ac._jacobian_templates()
            if self._jac_template is None:
                self.jacobian_point(np.zeros(self.n), 0.0)   # builds the loop's template
            cpl = ac._jt_coupling if ac.flexible else np.zeros(0)
            jprm = tuple(np.ascontiguousarray(a, dtype=float) for a in (self._jac_template, self._B, A0, B0, cpl))
            jk = self._jac_kernel = (closed_loop_jacobian_columns, ker[1], jprm)
        return jk

    def _law_point(self, p):
        """``(K, u_trim, y_trim)`` at one alpha_com (rad), memoised on the last value.

        A constant-command simulation asks for the same command on every call; the memo holds
        one entry (the gains depend on alpha_com only, so a hit is exact).
        """
        memo = self._law_memo
        if memo is not None and memo[0] == p:
            return memo[1]
        at_point = getattr(self.provider, "at_point", None)
        if at_point is not None:
            law = at_point(p * (180.0 / math.pi))
        else:
            K = np.asarray(self._K(p), dtype=float)
            ut, yt = self._ff(p)
            law = (K, ut[:, 0], yt[:, 0])
        self._law_memo = (p, law)
        return law

    def rhs_point(self, x, p):
        """:meth:`rhs` at one point, arguments not checked: the integrators' path.

        Parameters
        ----------
        x : ndarray, shape (n,)
            Closed-loop state (SI), float.
        p : float
            Commanded angle of attack, rad.

        Returns
        -------
        ndarray, shape (n,)
        """
        K, ut, yt = self._law_point(p)
        ai = self.act_idx
        xa = x[ai]
        u = self._inputs_point(x)
        F = np.empty(self.n)
        npl = self.n_plant
        F[:npl] = self.aircraft.rhs_point(x[:npl], u)
        uc = ut - K @ (x[self.sig_idx] - yt)
        F[ai] = self.act_w * (uc - xa)
        if self.wo_idx.size:
            z = x[self.wo_idx]
            F[ai[self.wo_ch]] -= self.act_w[self.wo_ch] * z
            F[self.wo_idx] = self.wo_w * (uc[self.wo_ch] - z)
        F[self.i_int] = p - x[0]
        return F

    def jacobian(self, x, alpha_com_rad):
        """Analytic ``df/dx`` (exact: the gains depend on alpha_com only).

        Returns
        -------
        ndarray, shape (n, n) or (k, n, n)
        """
        xa = self._one_point(x, alpha_com_rad)
        if xa is not None:
            return self.jacobian_point(xa, float(alpha_com_rad))
        X, U, single = self._split(x)
        k = X.shape[1]
        p = np.asarray(alpha_com_rad, dtype=float)
        jk = self._compiled_jacobian()
        if jk is not None and p.ndim <= 1 and p.size in (1, k):
            # the compiled loop: a collocation mesh's 320 columns in about a fifth of the array code's time
            J = np.empty((k, self.n, self.n))
            jk[0](np.ascontiguousarray(X), np.ascontiguousarray(p.reshape(-1)), jk[1], jk[2], J)
            return J[0] if single else J
        J = self.open_loop_jacobian(X, U)
        K = np.asarray(self._K(alpha_com_rad))
        if K.ndim == 2:
            K = np.broadcast_to(K, (k,) + K.shape)
        J[:, :, self.sig_idx] -= np.einsum("nm,kms->kns", self._B, K)
        return J[0] if single else J

    def jacobian_point(self, x, p):
        """:meth:`jacobian` at one point, arguments not checked (a template filled in).

        Parameters
        ----------
        x : ndarray, shape (n,)
            Closed-loop state (SI), float.
        p : float
            Commanded angle of attack, rad.

        Returns
        -------
        ndarray, shape (n, n)
        """
        tmpl = self._jac_template
        if tmpl is None:
            tmpl = self._jac_template = self.open_loop_jacobian(np.zeros((self.n, 1)), np.zeros((2, 1)))[0]
            npl = self.n_plant
            tmpl[:npl, :npl] = 0.0
            tmpl[:npl, self.act_idx] = 0.0
        K = self._law_point(p)[0]
        u = self._inputs_point(x)
        npl = self.n_plant
        Ap, Bp = self.aircraft.jacobian_point(x[:npl], u)
        J = tmpl.copy()
        J[:npl, :npl] = Ap
        J[:npl, self.act_idx] = Bp[:, self.act_in]
        J[:, self.sig_idx] -= self._B @ K
        return J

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
        slopes = getattr(self.provider, "at_point_slopes", None)
        xa = self._one_point(x, alpha_com_rad) if slopes is not None else None
        if xa is not None:
            p = float(alpha_com_rad)
            K, _, yt = self._law_point(p)
            dK, dut, dyt = slopes(p * (180.0 / math.pi))
            duc = (dut - dK @ (xa[self.sig_idx] - yt) + K @ dyt) * (180.0 / math.pi)  # per rad
            G = self._B @ duc
            G[self.i_int] = 1.0
            return G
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
        a = finite_number("alpha_com_deg", alpha_com_deg)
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
        a = finite_number("alpha_com_deg", alpha_com_deg)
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

        a = finite_number("alpha_com_deg", alpha_com_deg)
        if x is None:
            x = self.trim(a).x
        p = math.radians(a)
        A = self.jacobian(x, p)
        B = self.dfdp(x, p)[:, None]
        return control.ss(A, B, np.eye(self.n), np.zeros((self.n, 1)), states=list(self.states),
                          inputs=["alpha_com"], outputs=list(self.states), name=control_name(self.name))

    def to_nlsys(self, name=None):
        """The closed loop as a python-control ``NonlinearIOSystem``.

        States ``self.states`` (SI), input ``alpha_com`` (**rad**), outputs the states followed by
        the actuator commands ``<actuator>_cmd`` (rad, before any washout).

        Parameters
        ----------
        name : str, optional
            System name (default: :func:`~b1ctrl.aircraft.model.control_name` of ``self.name``).

        Returns
        -------
        control.NonlinearIOSystem
        """
        import control

        def updfcn(t, x, u, params):
            return self.rhs(np.asarray(x, dtype=float), float(np.asarray(u, dtype=float).reshape(-1)[0]))

        def outfcn(t, x, u, params):
            x = np.asarray(x, dtype=float)
            return np.concatenate([x, self.command(x, float(np.asarray(u, dtype=float).reshape(-1)[0]))])

        nm = name or control_name(self.name)
        return control.nlsys(updfcn, outfcn, states=list(self.states), inputs=["alpha_com"],
                             outputs=list(self.states) + list(self.law.commands), name=nm)

    def gains(self, alpha_com_deg) -> dict:
        """Named gains ``K[cmd,signal]`` at ``alpha_com`` (deg)."""
        from b1ctrl.laws.schedule import gain_column

        K = np.asarray(self.provider.gains(float(alpha_com_deg)))
        return {gain_column(c, s): float(K[i, j]) for i, c in enumerate(self.provider.commands)
                for j, s in enumerate(self.provider.signals)}


