"""The longitudinal flexible-aircraft model of the paper, Eqs. (1)-(6).

States (SI: rad, rad/s; eta dimensionless generalized coordinates)::

    x = [alpha, q, eta_1 .. eta_N, eta_1_dot .. eta_N_dot]     (C0: [alpha, q])

Inputs ``u = [delta_sht, delta_cv]`` (rad; positive trailing edge down, Fig. 4).

Equations (short-period form with cos(beta) = 1)::

    q_dot      = Q_M / I_yy + M_T / I_yy                                  (1), (5)
    alpha_dot  = q + Q_Z / (M V_T)                                        (2), (4)
    eta_i_ddot = -2 zeta_i w_i eta_i_dot - w_i^2 eta_i + Q_eta_i / m_i    (3), (6)

with ``Q_Z = qbar S C_Z``, ``Q_M = qbar S c C_M`` and ``Q_eta_i = qbar S c C^eta_i``, the
pitch-rate, eta_dot and alpha_dot terms entering through ``c / (2 V_T)`` (the ``rho V_T S c / 4``
factors of Eqs. 4-6). ``Z`` is positive down the body z axis, so lift makes ``C_Z`` negative.

Eq. (2) as printed has no gravity term: a trim (``alpha_dot = 0``) is therefore a steady pull-up
with ``q = -Q_Z / (M V_T)``, which is why Table 3 lists q != 0 at the folds. The model keeps that.
"""
from __future__ import annotations

import math

import numpy as np

from b1ctrl.aircraft.atmosphere import FT_TO_M, isa
from b1ctrl.aircraft.datafiles import AircraftData, load_data
from b1ctrl.aircraft.trim import TrimPoint
from b1ctrl.aircraft.trim import trim as _trim
from b1ctrl.errors import InputError

__all__ = ["Aircraft", "TrimPoint", "aircraft", "CONFIGURATIONS", "control_name"]

CONFIGURATIONS = ("C0", "C1", "C2")

# rigid column order inside the model
_RCOLS = ["CZ0", "CZ_alpha", "CZ_delta_sht", "CZ_delta_cv", "CZ_q",
          "CM0", "CM_alpha", "CM_delta_sht", "CM_delta_cv", "CM_q"]


def control_name(label: str) -> str:
    """A configuration label as a python-control system name (``C1x0.5`` -> ``C1x0p5``).

    python-control refuses ``.`` in system and signal names (it separates subsystem and signal in
    interconnections), and a non-integer stiffness factor puts one in the label.

    Parameters
    ----------
    label : str
        Configuration or closed-loop label, e.g. ``"C1x0.5+SCAS-C0"``.

    Examples
    --------
    >>> control_name("C1x0.5+SCAS-C0")
    'C1x0p5+SCAS-C0'
    """
    return str(label).replace(".", "p")


class _NaturalSplineTable:
    """C2 natural cubic splines of all rigid columns, with linear extrapolation.

    A natural spline has zero second derivative at both end breakpoints, so continuing it by the
    end tangent line keeps the function C2 everywhere: continuation may leave the table range
    (the paper extends branches past it) without a kink that would create spurious bifurcations.
    """

    def __init__(self, alpha_rad, values):
        from scipy.interpolate import CubicSpline

        from b1ctrl.interp import PiecewisePolynomial

        self.a0 = float(alpha_rad[0])
        self.a1 = float(alpha_rad[-1])
        self.spline = CubicSpline(alpha_rad, values, axis=0, bc_type="natural")
        # the right-hand side evaluates the table millions of times in a simulation: fast pieces
        self._pp = PiecewisePolynomial(self.spline)
        self.v_lo, self.v_hi = self.spline(self.a0), self.spline(self.a1)
        d1 = self.spline.derivative(1)
        self.s_lo, self.s_hi = d1(self.a0), d1(self.a1)

    def _extend(self, a, v, d):
        lo = a < self.a0
        hi = a > self.a1
        if lo.any():
            v[lo] = self.v_lo + np.outer(a[lo] - self.a0, self.s_lo)
            if d is not None:
                d[lo] = self.s_lo
        if hi.any():
            v[hi] = self.v_hi + np.outer(a[hi] - self.a1, self.s_hi)
            if d is not None:
                d[hi] = self.s_hi

    def values_point(self, a):
        """Values only at one float ``a``, shape (ncol,) (the single-point right-hand side)."""
        if a < self.a0:
            return self.v_lo + (a - self.a0) * self.s_lo
        if a > self.a1:
            return self.v_hi + (a - self.a1) * self.s_hi
        return self._pp(a)

    def point(self, a):
        """Values and alpha-derivatives at one float ``a``, shapes (ncol,) (the one-point
        Jacobian: the scalar pieces, a quarter of the cost of a one-element :meth:`__call__`)."""
        if a < self.a0:
            return self.v_lo + (a - self.a0) * self.s_lo, self.s_lo
        if a > self.a1:
            return self.v_hi + (a - self.a1) * self.s_hi, self.s_hi
        return self._pp(a), self._pp(a, 1)

    def values(self, alpha):
        """Values only, shape (k, ncol) (the right-hand side needs no derivatives)."""
        a = np.atleast_1d(np.asarray(alpha, dtype=float))
        v = self._pp(a)
        self._extend(a, v, None)
        return v

    def __call__(self, alpha):
        """Values and alpha-derivatives, shapes (k, ncol)."""
        a = np.atleast_1d(np.asarray(alpha, dtype=float))
        v = self._pp(a)
        d = self._pp(a, 1)
        self._extend(a, v, d)
        return v, d


class Aircraft:
    """Longitudinal (short period + symmetric elastic modes) model, paper Eqs. (1)-(6).

    Build with :func:`aircraft`. All methods take and return SI units (rad, rad/s).

    Parameters
    ----------
    data : AircraftData
        Validated data directory content.
    config : str
        Label (``"C0"``, ``"C1"``, ``"C2"`` or ``"C1x<factor>"``).
    frequencies_radps : array_like or None
        In-vacuo modal frequencies (Table 2); None for the rigid model C0.
    thrust_moment_Nm : float
        Constant thrust pitching moment M_T of Eq. (5), N m (default 0).
    extrapolate : bool
        If False, evaluating the model outside the alpha table raises :class:`InputError`.
    """

    def __init__(self, data: AircraftData, config: str, frequencies_radps=None, thrust_moment_Nm: float = 0.0,
                 extrapolate: bool = True):
        self.data = data
        self.config = config
        self.extrapolate = bool(extrapolate)
        meta = data.meta
        fc, geo, mass = meta["flight_condition"], meta["geometry"], meta["mass"]
        self.V = float(fc["V_T_mps"])
        if fc.get("rho_kgpm3") is not None:
            self.rho = float(fc["rho_kgpm3"])
        else:
            self.rho = isa(float(fc["altitude_m"]))["rho_kgpm3"]
        self.c = float(geo["c_m"])
        self.S = float(geo["S_m2"])
        self.M = float(mass["M_kg"])
        self.Iyy = float(mass["Iyy_kgm2"])
        self.M_T = float(thrust_moment_Nm)
        self.qbar = 0.5 * self.rho * self.V ** 2
        self.kz = self.qbar * self.S / (self.M * self.V)  # 1/s
        self.km = self.qbar * self.S * self.c / self.Iyy  # 1/s^2
        self.chat = self.c / (2.0 * self.V)  # s
        val = meta["validity"]
        self._alpha_valid_deg = (float(val["alpha_min_deg"]), float(val["alpha_max_deg"]))
        self.alpha_valid_rad = tuple(math.radians(v) for v in self._alpha_valid_deg)
        self.table = _NaturalSplineTable(data.alpha_rad, np.column_stack([data.rigid[k] for k in _RCOLS]))
        self.flexible = frequencies_radps is not None
        if self.flexible:
            if data.elastic is None:
                raise InputError(f"configuration {config} needs elastic coefficients, but {data.data_dir} has none")
            nm = data.n_modes
            self.n_modes = nm
            self.omega = np.asarray(frequencies_radps, dtype=float)
            if self.omega.shape != (nm,) or not np.all(np.isfinite(self.omega)) or np.any(self.omega <= 0):
                raise InputError(f"modal frequencies must be {nm} positive numbers, got {frequencies_radps!r}")
            modes = meta["modes"]
            self.mgen = np.asarray(modes["generalized_mass_kgm2"], dtype=float)
            self.zeta = np.asarray(modes["damping_ratio"], dtype=float)
            el = data.elastic
            self.Z_eta, self.Z_etad = el["Z"]["eta"], el["Z"]["eta_dot"]
            self.M_eta, self.M_etad = el["M"]["eta"], el["M"]["eta_dot"]
            G = el["G"]
            self.g0, self.ga, self.gd, self.gcv, self.gq, self.gad = (G[:, k] for k in range(6))
            self.G_eta = G[:, 6:6 + nm]
            self.G_etad = G[:, 6 + nm:6 + 2 * nm]
            self.s_eta = self.qbar * self.S * self.c / self.mgen  # 1/s^2 per unit coefficient
            ch = self.chat
            # Eqs. (4)-(6) regrouped for the right-hand side: the elastic C_Z/C_M increments and the
            # generalized force are linear in [eta; eta_dot] and in the basis [1, a, d, dcv, chat q]
            # (the frequencies, which stiffness studies change in place, stay out of these)
            self._W_el = np.vstack([np.concatenate([self.Z_eta, ch * self.Z_etad]),
                                    np.concatenate([self.M_eta, ch * self.M_etad])])
            self._G_basis = np.column_stack([self.g0, self.ga, self.gd, self.gcv, self.gq])
            self._G_el = np.hstack([self.G_eta, ch * self.G_etad])
            self._g_adot = ch * self.gad
            self._M_point = np.zeros((2 + nm, 5 + 2 * nm))
            self._M_point[:2, 5:] = self._W_el
            self._M_point[2:, :5] = self._G_basis
            self._M_point[2:, 5:] = self._G_el
            self.states = ["alpha", "q"] + [f"eta{i + 1}" for i in range(nm)] + [f"eta{i + 1}_dot" for i in range(nm)]
        else:
            self.n_modes = 0
            self.omega = np.zeros(0)
            self.states = ["alpha", "q"]
        self.inputs = ["delta_sht", "delta_cv"]
        self.n = len(self.states)

    #: the compiled one-point Jacobian's packed arguments (:meth:`_jacobian_kernel`), built on first use
    _jk = None

    def __getstate__(self):
        # the compiled kernel's bundle stays behind (a copy or another process builds its own)
        state = dict(self.__dict__)
        state.pop("_jk", None)
        return state

    # ------------------------------------------------------------------------------------
    @property
    def data_dir(self):
        """The data directory the model was loaded from (a copy of it is a valid ``--data``)."""
        return self.data.data_dir

    def __repr__(self) -> str:
        return f"Aircraft({self.config!r}, n_states={self.n}, data_dir='{self.data_dir}')"

    @property
    def alpha_valid_deg(self) -> tuple:
        """The aerodynamic data's alpha validity window ``(min, max)``, deg (``aircraft.json`` "validity")."""
        return self._alpha_valid_deg

    @property
    def alpha_valid_min_deg(self) -> float:
        """Lower end of the alpha validity window, deg."""
        return self.alpha_valid_deg[0]

    @property
    def alpha_valid_max_deg(self) -> float:
        """Upper end of the alpha validity window, deg."""
        return self.alpha_valid_deg[1]

    @property
    def alpha_table_deg(self) -> tuple:
        """Tabulated alpha range ``(first, last breakpoint)``, deg (beyond it: linear extrapolation)."""
        return math.degrees(self.data.alpha_rad[0]), math.degrees(self.data.alpha_rad[-1])

    def in_validity(self, alpha_rad) -> np.ndarray:
        """True where alpha (rad) lies inside the aerodynamic data validity range."""
        a = np.asarray(alpha_rad)
        return (a >= self.alpha_valid_rad[0] - 1e-12) & (a <= self.alpha_valid_rad[1] + 1e-12)

    def _check_alpha(self, alpha):
        if self.extrapolate:
            return
        a = np.asarray(alpha)
        lo, hi = self.data.alpha_rad[0], self.data.alpha_rad[-1]
        bad = (a < lo - 1e-12) | (a > hi + 1e-12)
        if np.any(bad):
            v = float(np.degrees(np.atleast_1d(a)[np.atleast_1d(bad)][0]))
            raise InputError(
                f"alpha = {v:.4g} deg is outside the aerodynamic tables ({math.degrees(lo):g}..{math.degrees(hi):g} deg) "
                "and extrapolation is off (drop --no-extrapolate, or pass extrapolate=True)"
            )

    def _check_xu(self, x, u):
        """Shapes and types of a state/input pair: (n,)|(n,k) and (2,)|(2,k), finite reals."""
        try:
            xa = np.asarray(x, dtype=float)
            ua = np.asarray(u, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"state and input must be arrays of real numbers (states {self.states}, inputs "
                             f"{self.inputs})") from None
        if xa.ndim not in (1, 2) or xa.shape[0] != self.n:
            raise InputError(f"state has shape {xa.shape}, configuration {self.config} needs ({self.n},) or "
                             f"({self.n}, k) ({', '.join(self.states)})")
        if ua.ndim not in (1, 2) or ua.shape[0] != 2:
            raise InputError(f"input has shape {ua.shape}, expected (2,) or (2, k) (delta_sht, delta_cv)")
        if xa.ndim == 2 and ua.ndim == 2 and ua.shape[1] not in (1, xa.shape[1]):
            raise InputError(f"state has {xa.shape[1]} columns but input {ua.shape[1]}")
        if ua.ndim == 2 and xa.ndim == 1:
            raise InputError("a 2-D input needs a 2-D state (one column per point)")

    def _columns(self, x, u):
        """Broadcast x (n,)|(n,k), u (2,)|(2,k) to 2-D columns; returns X, U, single."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        single = x.ndim == 1
        X = x[:, None] if single else x
        U = u[:, None] if u.ndim == 1 else u
        return X, np.broadcast_to(U, (2, X.shape[1])), single

    def _aero(self, X, U):
        """Total C_Z and C_M of Eqs. (4)-(5) (rigid tables + elastic terms) on validated columns."""
        CZM, _ = self._aero_basis(X, U)
        return CZM[0], CZM[1]

    def _aero_basis(self, X, U):
        """``[C_Z; C_M]`` (2, k) and the basis ``[1, a, d, dcv, chat q]`` (5, k) of Eqs. (4)-(5)."""
        a = X[0]
        self._check_alpha(a)
        v = self.table.values(a)  # (k, 10): CZ0, CZ_alpha, CZ_d, CZ_cv, CZ_q, then the CM columns
        basis = np.vstack((np.ones_like(a), a, U[0], U[1], self.chat * X[1]))
        CZM = np.einsum("kij,jk->ik", v.reshape(-1, 2, 5), basis)
        if self.flexible:
            CZM += self._W_el @ X[2:]
        return CZM, basis

    def coefficients(self, x, u):
        """Total ``C_Z`` and ``C_M`` at ``(x, u)`` (vectorized over the trailing axis of ``x``)."""
        self._check_xu(x, u)
        X, U, single = self._columns(x, u)
        CZ, CM = self._aero(X, U)
        out = {"CZ": CZ, "CM": CM}
        if single:
            out = {k: val[0] for k, val in out.items()}
        return out

    def rhs(self, x, u):
        """State derivative, Eqs. (1)-(6).

        Parameters
        ----------
        x : array_like, shape (n,) or (n, k)
            State (rad, rad/s, eta, 1/s); a 2-D array evaluates k points at once.
        u : array_like, shape (2,) or (2, k)
            ``[delta_sht, delta_cv]``, rad.

        Returns
        -------
        ndarray, shape like ``x``
        """
        self._check_xu(x, u)
        X, U, single = self._columns(x, u)
        if single:
            return self.rhs_point(X[:, 0], U[:, 0])
        return self.rhs_columns(X, U)

    def rhs_point(self, x, u):
        """:meth:`rhs` at one point already validated: ``x`` (n,), ``u`` (2,) float arrays.

        The same regrouped Eqs. (1)-(6) as :meth:`rhs_columns`, written for one point because an
        integrator calls it millions of times and every small-array operation costs a microsecond
        (tests/test_model.py checks both paths agree).
        """
        a = float(x[0])
        if not self.extrapolate:
            self._check_alpha(a)
        v = self.table.values_point(a)
        out = np.empty(self.n)
        if self.flexible:
            nm = self.n_modes
            # one product for [C_Z; C_M; C_eta without the alpha_dot term] on [basis; eta; eta_dot]:
            # the two table rows go into a copy of the constant elastic rows
            M = self._M_point.copy()
            M[:2, :5] = v.reshape(2, 5)
            z = np.concatenate(((1.0, a, u[0], u[1], self.chat * x[1]), x[2:]))
            y = M @ z
            adot = x[1] + self.kz * y[0]
            etad = x[2 + nm:]
            out[2:2 + nm] = etad
            w = self.omega
            out[2 + nm:] = self.s_eta * (y[2:] + self._g_adot * adot) - (2.0 * self.zeta * w) * etad - (w * w) * x[2:2 + nm]
            CM = y[1]
        else:
            CZ, CM = v.reshape(2, 5) @ np.array((1.0, a, u[0], u[1], self.chat * x[1]))
            adot = x[1] + self.kz * CZ
        out[0] = adot
        out[1] = self.km * CM + self.M_T / self.Iyy
        return out

    def rhs_columns(self, X, U):
        """:meth:`rhs` on columns already validated: ``X`` (n, k), ``U`` (2, k) float arrays.

        For callers that check their own arguments (the closed loop calls it on every
        integrator step); returns (n, k).
        """
        CZM, basis = self._aero_basis(X, U)
        out = np.empty_like(X, dtype=float)
        adot = X[1] + self.kz * CZM[0]
        out[0] = adot
        out[1] = self.km * CZM[1] + self.M_T / self.Iyy
        if self.flexible:
            nm = self.n_modes
            Ceta = self._G_basis @ basis + self._G_el @ X[2:] + self._g_adot[:, None] * adot
            out[2:2 + nm] = X[2 + nm:]
            out[2 + nm:] = (-2.0 * (self.zeta * self.omega)[:, None] * X[2 + nm:]
                            - (self.omega ** 2)[:, None] * X[2:2 + nm] + self.s_eta[:, None] * Ceta)
        return out

    def jacobian(self, x, u):
        """Analytic Jacobians ``A = df/dx`` and ``B = df/du``.

        Parameters
        ----------
        x : array_like, shape (n,) or (n, k)
        u : array_like, shape (2,) or (2, k)

        Returns
        -------
        A : ndarray, shape (n, n) or (k, n, n)
        B : ndarray, shape (n, 2) or (k, n, 2)
        """
        self._check_xu(x, u)
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        single = x.ndim == 1
        if single and u.ndim == 1:
            return self.jacobian_point(x, u)
        X = x[:, None] if single else x
        U = u[:, None] if u.ndim == 1 else u
        k = X.shape[1]
        U = np.broadcast_to(U, (2, k))
        a, q = X[0], X[1]
        self._check_alpha(a)
        v, dv = self.table(a)
        d, dcv = U[0], U[1]
        ch, kz, km = self.chat, self.kz, self.km
        dCZ_da = dv[:, 0] + dv[:, 1] * a + v[:, 1] + dv[:, 2] * d + dv[:, 3] * dcv + ch * dv[:, 4] * q
        dCM_da = dv[:, 5] + dv[:, 6] * a + v[:, 6] + dv[:, 7] * d + dv[:, 8] * dcv + ch * dv[:, 9] * q
        # the constant entries from jacobian_point's templates, then the alpha-dependent ones and
        # the frequencies (which stiffness studies change in place) as there
        A0, B0 = getattr(self, "_jt", None) or self._jacobian_templates()
        A = np.empty((k,) + A0.shape)
        A[:] = A0
        B = np.empty((k,) + B0.shape)
        B[:] = B0
        A[:, 0, 0] = kz * dCZ_da
        A[:, 0, 1] = 1.0 + kz * ch * v[:, 4]
        A[:, 1, 0] = km * dCM_da
        A[:, 1, 1] = km * ch * v[:, 9]
        B[:, 0, 0] = kz * v[:, 2]
        B[:, 0, 1] = kz * v[:, 3]
        B[:, 1, 0] = km * v[:, 7]
        B[:, 1, 1] = km * v[:, 8]
        if self.flexible:
            ied, c = slice(2 + self.n_modes, 2 + 2 * self.n_modes), self._jt_coupling
            A[:, ied, 0] += c * A[:, 0, 0][:, None]
            A[:, ied, 1] += c * A[:, 0, 1][:, None]
            # the two diagonals as strided views of the flattened blocks (fancy indexing costs
            # more than the rest of the Jacobian)
            n, nm = self.n, self.n_modes
            flat = A.reshape(k, n * n)
            b_ie = (2 + nm) * n + 2
            b_ied = (2 + nm) * n + 2 + nm
            flat[:, b_ie:b_ie + (nm - 1) * (n + 1) + 1:n + 1] -= self.omega ** 2
            flat[:, b_ied:b_ied + (nm - 1) * (n + 1) + 1:n + 1] -= 2.0 * self.zeta * self.omega
            B[:, ied, 0] += c * B[:, 0, 0][:, None]
            B[:, ied, 1] += c * B[:, 0, 1][:, None]
        if single:
            return A[0], B[0]
        return A, B

    def _jacobian_kernel(self):
        """``(aircraft_jacobian, packed table, plant scalars)`` for :meth:`jacobian_point`, or
        ``()`` without numba (``B1CTRL_NUMBA=0``); built once."""
        from b1ctrl.interp import _kernel

        self._jk = ()
        if _kernel() is not None:
            from b1ctrl.aircraft.compiled import aircraft_jacobian, packed_table, plant_scalars

            self._jk = (aircraft_jacobian, packed_table(self), plant_scalars(self))
        return self._jk

    def _jacobian_templates(self):
        """The alpha-independent entries of ``A`` and ``B`` (frequencies excluded), built once."""
        n = self.n
        A = np.zeros((n, n))
        B = np.zeros((n, 2))
        if self.flexible:
            nm = self.n_modes
            ie = slice(2, 2 + nm)
            ied = slice(2 + nm, 2 + 2 * nm)
            ch = self.chat
            A[0, ie] = self.kz * self.Z_eta
            A[0, ied] = self.kz * ch * self.Z_etad
            A[1, ie] = self.km * self.M_eta
            A[1, ied] = self.km * ch * self.M_etad
            A[ie, ied] = np.eye(nm)
            s = self.s_eta[:, None]
            c = ch * self.gad[:, None]
            A[ied, 0] = self.s_eta * self.ga
            A[ied, 1] = self.s_eta * ch * self.gq
            A[ied, ie] = s * (self.G_eta + c * A[0, ie][None, :])
            A[ied, ied] = s * (ch * self.G_etad + c * A[0, ied][None, :])
            B[ied, 0] = self.s_eta * self.gd
            B[ied, 1] = self.s_eta * self.gcv
            self._jt_coupling = self.s_eta * ch * self.gad   # d(eta_ddot)/d(alpha_dot)
            self._jt_ie = np.arange(2, 2 + nm)
            self._jt_ied = np.arange(2 + nm, 2 + 2 * nm)
        self._jt = (A, B)
        return self._jt

    def jacobian_point(self, x, u):
        """:meth:`jacobian` at one point already validated: ``x`` (n,), ``u`` (2,) float arrays.

        Fills only the alpha-dependent entries into a precomputed template, by a numba kernel
        (:func:`b1ctrl.aircraft.compiled.aircraft_jacobian`) or, without numba, by array operations
        (tests/test_fast_paths.py checks both against the column path). Returns ``A`` (n, n),
        ``B`` (n, 2).
        """
        A0, B0 = getattr(self, "_jt", None) or self._jacobian_templates()
        a = float(x[0])
        if not self.extrapolate:
            self._check_alpha(a)
        jk = self._jk if self._jk is not None else self._jacobian_kernel()
        if jk:
            # the compiled kernel: about 3 us against 50 for the array operations below, on a
            # call made once per point of every equilibrium branch and two-parameter curve
            fn, table, sc = jk
            A = np.empty_like(A0)
            B = np.empty_like(B0)
            if self.flexible:
                cpl, zeta = self._jt_coupling, self.zeta
            else:
                cpl = zeta = self.omega   # no modes: empty
            # work arrays per call: the kernel releases the GIL, so a model shared by threads must
            # not share them
            work = np.empty((2, table[2].shape[1]))
            fn(x, float(u[0]), float(u[1]), table, A0, B0, sc, cpl, self.omega, zeta, work[0], work[1], A, B)
            return A, B
        v, dv = self.table.point(a)
        v, dv = v.tolist(), dv.tolist()
        d, dcv, q = float(u[0]), float(u[1]), float(x[1])
        ch, kz, km = self.chat, self.kz, self.km
        dCZ_da = dv[0] + dv[1] * a + v[1] + dv[2] * d + dv[3] * dcv + ch * dv[4] * q
        dCM_da = dv[5] + dv[6] * a + v[6] + dv[7] * d + dv[8] * dcv + ch * dv[9] * q
        A = A0.copy()
        B = B0.copy()
        A[0, 0] = kz * dCZ_da
        A[0, 1] = 1.0 + kz * ch * v[4]
        A[1, 0] = km * dCM_da
        A[1, 1] = km * ch * v[9]
        B[0, 0] = kz * v[2]
        B[0, 1] = kz * v[3]
        B[1, 0] = km * v[7]
        B[1, 1] = km * v[8]
        if self.flexible:
            ie, ied, c = self._jt_ie, self._jt_ied, self._jt_coupling
            A[ied, 0] += c * A[0, 0]
            A[ied, 1] += c * A[0, 1]
            A[ied, ie] -= self.omega ** 2
            A[ied, ied] -= 2.0 * self.zeta * self.omega
            B[ied, 0] += c * B[0, 0]
            B[ied, 1] += c * B[0, 1]
        return A, B

    def trim(self, alpha_deg=None, delta_sht_deg=None, **options) -> TrimPoint:
        """Trim at a given alpha (solve delta_sht, q, eta) or a given delta_sht (solve alpha, q, eta).

        See :func:`b1ctrl.aircraft.trim.trim` for the options.
        """
        return _trim(self, alpha_deg=alpha_deg, delta_sht_deg=delta_sht_deg, **options)

    def linearize(self, tp, *, outputs=None):
        """Linearize at a trim point as a named ``control.StateSpace``.

        Parameters
        ----------
        tp : TrimPoint or tuple (x, u)
            Operating point (SI); a :class:`TrimPoint` of another configuration is refused.
        outputs : None
            Outputs are the states (C = I, D = 0), named like the states.

        Returns
        -------
        control.StateSpace
            States, inputs and outputs named; SI units (rad, rad/s). ``sys.A`` is the analytic
            Jacobian of Eqs. (1)-(6).

        Examples
        --------
        >>> import b1ctrl
        >>> ac = b1ctrl.aircraft("C0")
        >>> sys = ac.linearize(ac.trim(alpha_deg=1.15))
        >>> sys.state_labels
        ['alpha', 'q']
        """
        import control

        if outputs is not None:
            raise InputError("outputs: only None (C = I, outputs named like the states) is supported")
        if isinstance(tp, TrimPoint):
            if tp.config and tp.config != self.config:
                raise InputError(f"trim point of configuration {tp.config} given to the {self.config} model; "
                                 f"trim this model instead ({self.config}.trim(...))")
            if list(tp.states) != list(self.states):
                raise InputError(f"trim point has states {tp.states}, the {self.config} model {self.states}")
            x, u = tp.x, tp.u
        elif isinstance(tp, (tuple, list)) and len(tp) == 2:
            x, u = tp
        else:
            raise InputError(f"linearize needs a TrimPoint or a pair (x, u), got {type(tp).__name__}")
        self._check_xu(x, u)
        x, u = np.asarray(x, float), np.asarray(u, float)
        if x.ndim != 1 or u.ndim != 1:
            raise InputError(f"linearize needs one operating point: x ({self.n},), u (2,); got {x.shape}, {u.shape}")
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
            raise InputError("operating point has non-finite entries")
        A, B = self.jacobian(x, u)
        n = A.shape[0]
        return control.ss(A, B, np.eye(n), np.zeros((n, B.shape[1])), states=list(self.states),
                          inputs=list(self.inputs), outputs=list(self.states), name=control_name(self.config))


    def to_nlsys(self, name=None):
        """The model as a python-control ``NonlinearIOSystem`` (Eqs. 1-6, SI).

        States ``self.states``, inputs ``delta_sht, delta_cv`` (rad), outputs = the states, so
        ``control.find_operating_point``, ``control.linearize``, ``control.input_output_response``
        and ``control.interconnect`` work on it.

        Parameters
        ----------
        name : str, optional
            System name (default: :func:`control_name` of the configuration).

        Returns
        -------
        control.NonlinearIOSystem

        Examples
        --------
        >>> import b1ctrl, control
        >>> sys = b1ctrl.aircraft("C0").to_nlsys()
        >>> sys.state_labels, sys.input_labels
        (['alpha', 'q'], ['delta_sht', 'delta_cv'])
        """
        import control

        def updfcn(t, x, u, params):
            return self.rhs(np.asarray(x, dtype=float), np.asarray(u, dtype=float))

        def outfcn(t, x, u, params):
            return np.asarray(x, dtype=float)

        nm = name or control_name(self.config)
        return control.nlsys(updfcn, outfcn, states=list(self.states), inputs=list(self.inputs),
                             outputs=list(self.states), name=nm)


def aircraft(config: str | None = None, *, stiffness: float | None = None, data=None, thrust_moment_Nm: float = 0.0,
             extrapolate: bool = True) -> Aircraft:
    """Build the model of a configuration.

    Parameters
    ----------
    config : {"C0", "C1", "C2"}, optional
        Default C0, or C1 when ``stiffness`` is given. C0 rigid (alpha, q only), C1 baseline
        flexible, C2 more flexible (Table 2 frequencies).
    stiffness : float, optional
        Factor on the C1 (Table 2 baseline) modal frequencies; gives a flexible model labelled
        ``C1x<factor>`` (``config`` must then be "C1" or omitted; with "C0" or "C2" it is refused).
        Accepted range 0.01..100.
    data : path-like or AircraftData, optional
        Data directory to load instead of the bundled one (format: :mod:`b1ctrl.aircraft.datafiles`),
        or data already loaded by :func:`~b1ctrl.aircraft.load_data`.
    thrust_moment_Nm : float
        Thrust moment M_T of Eq. (5), N m.
    extrapolate : bool
        Allow linear extrapolation of the aerodynamic tables beyond their alpha range.

    Examples
    --------
    >>> import b1ctrl
    >>> ac = b1ctrl.aircraft("C0")
    >>> ac.states
    ['alpha', 'q']
    >>> tp = ac.trim(alpha_deg=5.0)
    >>> tp.residual < 1e-10
    True
    """
    if config is None:
        config = "C0" if stiffness is None else "C1"
    if not isinstance(config, str) or config.upper() not in CONFIGURATIONS:
        raise InputError(f"unknown configuration {config!r}; choose one of C0, C1, C2")
    config = config.upper()
    for name, val in (("thrust_moment_Nm", thrust_moment_Nm), ("stiffness", stiffness)):
        if val is not None and (isinstance(val, bool) or not isinstance(val, (int, float, np.floating, np.integer))
                                or not math.isfinite(val)):
            raise InputError(f"{name} must be a finite number, got {val!r}")
    if stiffness is not None and config == "C0":
        raise InputError("stiffness scales the modal frequencies of a flexible model; C0 is rigid: use "
                         "config 'C1' with stiffness (or drop stiffness)")
    if stiffness is not None and not 0.01 <= stiffness <= 100.0:
        raise InputError(f"stiffness factor must be in 0.01..100 (a factor on the C1 frequencies), got {stiffness!r}")
    if isinstance(data, AircraftData):  # already loaded and validated (a Fleet builds many models from one load)
        d = data
        if (config != "C0" or stiffness is not None) and d.elastic is None:
            raise InputError(f"configuration {config} needs elastic coefficients, but {d.data_dir} has none")
    else:
        d = load_data(data, need_elastic=(config != "C0" or stiffness is not None))
    if stiffness is not None:
        if config == "C2":
            raise InputError("stiffness scales the C1 (baseline) frequencies; use config 'C1' with stiffness")
        if stiffness <= 0:
            raise InputError(f"stiffness factor must be positive, got {stiffness!r}")
        w = float(stiffness) * np.asarray(d.meta["modes"]["frequency_radps"]["C1"], dtype=float)
        label = f"C1x{stiffness:g}"
        return Aircraft(d, label, w, thrust_moment_Nm, extrapolate)
    if config == "C0":
        return Aircraft(d, "C0", None, thrust_moment_Nm, extrapolate)
    freqs = d.meta["modes"]["frequency_radps"]
    if config not in freqs:
        raise InputError(f"{d.data_dir / 'aircraft.json'} has no modal frequencies for {config}")
    return Aircraft(d, config, freqs[config], thrust_moment_Nm, extrapolate)


_ = FT_TO_M  # re-exported for data tools
