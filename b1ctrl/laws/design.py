"""Eigenstructure-assignment design of the SCAS gains and their schedules (Sec. V.A-B, Table 4).

See :mod:`b1ctrl.laws.definitions` for the laws; :mod:`b1ctrl.laws.schedule` for the CSV format.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from b1ctrl.aircraft.model import aircraft
from b1ctrl.errors import InputError, ScheduleError, TrimError, finite_number
from b1ctrl.laws import ea
from b1ctrl.laws.closed_loop import ClosedLoop, _ConstantGains
from b1ctrl.laws.definitions import (
    DEFAULT_RANGE_DEG,
    DEFAULT_STEP_DEG,
    INTEGRATOR_EIG,
    ControlLaw,
    get_law,
)
from b1ctrl.laws.schedule import GainSchedule

__all__ = ["DesignPoint", "design_point", "design_schedule", "default_grid", "OnTheFlyGains", "closed_loop"]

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
    ez = [s for s in law.elastic_zero if s in states]
    for i in range(2, 2 + 2 * len(law.flex_targets), 2):  # elastic pairs: no pitch rate (Sec. V.B)
        if ez:
            zero[i] = [states.index(s) for s in ez]
    vectors[k - 1], weights[k - 1] = spec("integrator")
    rz = [s for s in law.rigid_zero if s in states]
    if rz:
        # e.g. the vane actuator state zero in the rigid-body modes: they are flown by the tail alone
        zero[0] = [states.index(s) for s in rz]
        zero[k - 1] = [states.index(s) for s in rz]
    return {"vectors": vectors, "weights": weights, "zero_outputs": zero}


def design_point(ac, law, alpha_com_deg, *, integrator_eig: float = INTEGRATOR_EIG, tol: float = 1e-13,
                 max_iter: int = 40, x0=None) -> DesignPoint:
    """Eigenstructure-assignment gain at one ``alpha_com`` on the design configuration ``ac``.

    The plant is linearized at the closed-loop equilibrium (``alpha = alpha_com``) and gains are
    assigned with :func:`b1ctrl.laws.ea.assign` (output feedback ``u_cmd = -K C x``).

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
    max_iter : int
        Maximum Newton iterations.
    x0 : array_like, optional
        Initial guess of the closed-loop equilibrium (SI, closed-loop order).

    Returns
    -------
    DesignPoint

    Raises
    ------
    InputError, ea.EAError, TrimError
    """
    law = get_law(law)
    a = finite_number("alpha_com_deg", alpha_com_deg)
    ie = finite_number("integrator_eig", integrator_eig)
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
    """Breakpoints ``alpha_min, alpha_min + step, ..., alpha_max`` (the end point always included).

    Parameters
    ----------
    alpha_min_deg : float
        First breakpoint, deg.
    alpha_max_deg : float
        Last breakpoint, deg (always included).
    step_deg : float
        Breakpoint spacing, deg (positive).
    """
    lo = finite_number("alpha_min", alpha_min_deg)
    hi = finite_number("alpha_max", alpha_max_deg)
    st = finite_number("step", step_deg)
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
    law = get_law(law)
    if ac is None:
        ac = aircraft(law.design_config, stiffness=law.design_stiffness, data=data)
    grid = (default_grid(*ac.alpha_valid_deg) if alpha_com_deg is None
            else np.asarray(alpha_com_deg, dtype=float))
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
              # the directory name only: no output carries a path of the machine that made it
              "data_dir": Path(ac.data_dir).name})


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
    >>> from b1ctrl.laws import closed_loop
    >>> cl = closed_loop(b1ctrl.aircraft("C0"), "scas-c0", "on-the-fly")
    >>> cl.states
    ['alpha', 'q', 'delta_sht', 'integrator']
    >>> x, res = cl.trim(5.0)
    >>> bool(abs(np.degrees(x[0]) - 5.0) < 1e-9)
    True
    """
    law = get_law(law)

    def design_ac():
        if design is not None:
            return design
        if law.design_stiffness is None and ac.config == law.design_config and (law.design_config == "C0"
                                                                                 or ac.flexible):
            return ac
        return aircraft(law.design_config, stiffness=law.design_stiffness, data=ac.data_dir,
                        extrapolate=ac.extrapolate)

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


