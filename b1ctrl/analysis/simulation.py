"""Time histories of the closed loop (Figs. 17-20): a compiled DOP853, or scipy's solvers.

Integrator choice. The closed loops are only mildly stiff (actuator poles at -20 and -50 rad/s,
lightly damped elastic modes up to ~22 rad/s), and the long runs (the Fig. 19 ramp: 46,700 s of
flight) are dominated by the cost of a right-hand-side call. The default (``method="auto"``) runs
DOP853 (explicit Runge-Kutta 8(5,3)) and the closed loop's right-hand side in one numba loop
(:mod:`b1ctrl.dop853`, :mod:`b1ctrl.laws.compiled`): about 0.2 microseconds a call against 20 through
Python, so the ramp takes 4.9 s at rtol 1e-8 (on the earlier data's window 3.7 s, where LSODA through
Python took 54 s at 1e-6). Where there
is no compiled form (numba off, gains designed on the fly) it falls back to ``LSODA`` (ODEPACK:
Adams/BDF switching, one or two f-evaluations per step); ``Radau`` and the other scipy solvers are
available for checks. Default tolerances ``rtol = 1e-8``, ``atol = 1e-10`` (rad, rad/s): the LCO
amplitude and period converge to better than 1e-5 relative under a tenfold tightening (see the tests).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from b1ctrl.errors import InputError

__all__ = ["simulate", "SimulationResult", "Ramp", "parse_perturb", "lco_from_history", "LIMITS"]

#: Accepted ranges of the simulation arguments (README "Error handling"); checked before the run.
LIMITS = {
    "t_end_s": (0.0, 1e6),            # (exclusive, inclusive)
    "rtol": (1e-13, 1e-2),
    "atol": (1e-16, 1e-2),
    "max_steps": (1, 100_000_000),
    "max_wall_s": (0.0, 86400.0),
    "ramp_rate_degps": (1e-9, 100.0),
    "angle_deg": (-90.0, 90.0),       # commands, perturbations of alpha, q (deg/s), surfaces
    "state_si": 1e3,                  # |x0| bound of the other states (eta, eta_dot, integrator)
}
#: Default guards: steps of the integrator and wall-clock seconds.
MAX_STEPS = 5_000_000
MAX_WALL_S = 600.0
_METHODS = ("auto", "LSODA", "Radau", "BDF", "DOP853", "RK45", "RK23")


@dataclass
class Ramp:
    """alpha_com(t) = start + rate * t until end (deg, deg/s)."""

    start_deg: float
    end_deg: float
    rate_degps: float

    @property
    def duration_s(self) -> float:
        return abs(self.end_deg - self.start_deg) / abs(self.rate_degps)

    def __call__(self, t):
        sgn = 1.0 if self.end_deg >= self.start_deg else -1.0
        a = self.start_deg + sgn * abs(self.rate_degps) * t
        return np.minimum(a, self.end_deg) if sgn > 0 else np.maximum(a, self.end_deg)

    @classmethod
    def parse(cls, text):
        """Parse ``START:END:RATE`` (deg, deg, deg/s)."""
        try:
            a, b, r = (float(v) for v in str(text).split(":"))
        except ValueError:
            raise InputError(f"--ramp {text!r}: expected START:END:RATE in deg, deg, deg/s (e.g. 14.8:15.5:15e-6)") from None
        if not all(math.isfinite(v) for v in (a, b, r)) or r == 0:
            raise InputError(f"--ramp {text!r}: values must be finite and RATE non-zero")
        lo, hi = LIMITS["angle_deg"]
        if not (lo <= a <= hi and lo <= b <= hi):
            raise InputError(f"--ramp {text!r}: START and END must be in {lo:g}..{hi:g} deg")
        rlo, rhi = LIMITS["ramp_rate_degps"]
        if not rlo <= abs(r) <= rhi:
            raise InputError(f"--ramp {text!r}: |RATE| must be in {rlo:g}..{rhi:g} deg/s")
        ramp = cls(a, b, r)
        if ramp.duration_s > LIMITS["t_end_s"][1]:
            raise InputError(f"--ramp {text!r}: lasts {ramp.duration_s:.3g} s, more than the "
                             f"{LIMITS['t_end_s'][1]:g} s accepted; raise RATE or narrow START:END")
        return ramp


def parse_perturb(items, states):
    """``["alpha=0.5", "q=1"]`` -> dict state -> SI increment (angles and rates given in deg, deg/s).

    Parameters
    ----------
    items : list of str
        ``NAME=VALUE`` increments (angles deg, rates deg/s, other states SI).
    states : list of str
        State names of the model.
    """
    out = {}
    for it in items or []:
        if "=" not in it:
            raise InputError(f"--perturb {it!r}: expected NAME=VALUE (e.g. alpha=0.5)")
        k, v = it.split("=", 1)
        k = k.strip()
        if k not in states:
            raise InputError(f"--perturb {it!r}: unknown state {k!r}; states are {', '.join(states)}")
        try:
            val = float(v)
        except ValueError:
            raise InputError(f"--perturb {it!r}: {v!r} is not a number") from None
        if not math.isfinite(val):
            raise InputError(f"--perturb {it!r}: value must be finite")
        is_angle = k in ("alpha", "q") or k.startswith("delta")
        bound = LIMITS["angle_deg"][1] if is_angle else LIMITS["state_si"]
        if abs(val) > bound:
            raise InputError(f"--perturb {it!r}: |value| must be at most {bound:g} "
                             f"{'deg (deg/s for q)' if is_angle else '(SI)'}")
        out[k] = math.radians(val) if (k in ("alpha", "q") or k.startswith("delta")) else val
    return out


@dataclass
class SimulationResult:
    """A closed-loop time history and how the integration ended (in the manner of scipy's ``OdeResult``).

    Attributes
    ----------
    t : ndarray (k,)
        Output times, s.
    x : ndarray (n, k)
        States (SI, closed-loop order) at ``t``.
    state_names : list of str
        Names of the rows of ``x``.
    alpha_com_deg : ndarray (k,)
        Command at ``t``, deg.
    status : int
        0 reached t_end, -1 the solver failed, -2 a guard stopped the run (steps, wall clock) or the
        state diverged; the samples up to the stop are kept.
    message : str
        Why the run ended.
    nfev, njev, nlu : int
        Right-hand-side and Jacobian evaluations, LU decompositions.
    wall_s : float
        Wall-clock time of the integration, s.
    method : str
        Integration method.
    rtol, atol : float
        Tolerances used.
    steps : int
        Integrator steps taken.
    """

    t: np.ndarray
    x: np.ndarray
    state_names: list
    alpha_com_deg: np.ndarray
    status: int
    message: str
    nfev: int
    njev: int
    nlu: int
    wall_s: float
    method: str
    rtol: float
    atol: float
    steps: int = 0

    @property
    def success(self) -> bool:
        """True when the integration reached its final time."""
        return self.status == 0

    def to_pandas(self) -> pd.DataFrame:
        """History in user units: ``t``, ``alpha_com_deg``, ``alpha_deg``, ``q_degps``, ``delta_sht_deg``,
        then the other states (SI); ``attrs`` holds the solver statistics."""
        idx = {s: i for i, s in enumerate(self.state_names)}
        df = pd.DataFrame({"t": self.t, "alpha_com_deg": self.alpha_com_deg})
        df["alpha_deg"] = np.degrees(self.x[idx["alpha"]])
        df["q_degps"] = np.degrees(self.x[idx["q"]])
        if "delta_sht" in idx:
            df["delta_sht_deg"] = np.degrees(self.x[idx["delta_sht"]])
        for s, i in idx.items():
            if s not in ("alpha", "q", "delta_sht"):
                df[s] = self.x[i]
        df.attrs.update({"nfev": self.nfev, "status": self.status, "message": self.message, "wall_s": self.wall_s,
                         "method": self.method, "rtol": self.rtol, "atol": self.atol,
                         "steps": self.steps})
        if not self.success:
            df.attrs["failed"] = True
        return df


def _check_x0(x0, states):
    for name, v in zip(states, x0):
        if not math.isfinite(v):
            raise InputError(f"x0: {name} = {v!r} is not finite")
        if name in ("alpha", "q") or name.startswith("delta"):
            bound = math.radians(LIMITS["angle_deg"][1])
            if abs(v) > bound:
                raise InputError(f"x0: |{name}| = {abs(v):.4g} exceeds {bound:.4g} (SI: rad, rad/s; 90 deg)")
        elif abs(v) > LIMITS["state_si"]:
            raise InputError(f"x0: |{name}| = {abs(v):.4g} exceeds {LIMITS['state_si']:g} (SI)")


def _check_range(name, v, lo, hi, lo_open=False):
    v = float(v)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and v <= hi
    if not ok:
        raise InputError(f"{name} = {v!r} outside the accepted range {lo:g} {'<' if lo_open else '<='} {name} <= {hi:g}")
    return v


def _diverged(t):
    """``(status, message)`` of a run stopped by the divergence check at t (and the two guards below)."""
    return -2, (f"the state diverged at t = {t:.6g} s (alpha beyond 180 deg or not finite); "
                "the closed loop is unstable from this start")


def _step_guard(steps, t, t_end):
    return -2, (f"step guard: stopped after {steps} steps at t = {t:.6g} s of {t_end:g} s "
                "(raise max_steps, loosen rtol/atol or shorten t_end)")


def _wall_guard(max_wall_s, t, t_end):
    return -2, (f"wall-clock guard: stopped after {max_wall_s:g} s at t = {t:.6g} s of "
                f"{t_end:g} s (raise max_wall_s, loosen rtol/atol or shorten t_end)")


def simulate(cl, *, alpha_com_deg=None, ramp: Ramp | None = None, t_end=None, x0=None, perturb=None,
             method="auto", rtol=1e-8, atol=1e-10, max_step=np.inf, n_out=None, dt_out=None,
             max_steps=MAX_STEPS, max_wall_s=MAX_WALL_S):
    """Simulate the closed loop ``cl`` (from :func:`b1ctrl.laws.closed_loop`).

    Parameters
    ----------
    cl : closed-loop model
        ``cl.rhs(x, alpha_com_rad)``, ``cl.states``, ``cl.trim(alpha_com_deg)``.
    alpha_com_deg : float, optional
        Constant command, deg (-90..90).
    ramp : Ramp, optional
        Slowly varying command instead (t_end defaults to its duration).
    t_end : float
        Final time, s (0 < t_end <= 1e6).
    x0 : array_like, optional
        Initial state (SI; angles and rates within 90 deg, other states within 1e3). Default: the
        trim at the initial command plus ``perturb``.
    perturb : dict, optional
        State name -> SI increment added to the start.
    method : str
        ``"auto"`` (default): DOP853 compiled with the closed loop's right-hand side
        (:mod:`b1ctrl.dop853`, 15-20x faster than LSODA through Python on these loops) where the
        loop has a compiled form and numba is on, else LSODA. Or a :mod:`scipy.integrate` solver:
        LSODA, Radau, BDF, DOP853 (compiled where possible: the same method), RK45, RK23. The
        result's ``method`` names the one used.
    rtol, atol : float
        Tolerances (1e-13..1e-2 and 1e-16..1e-2).
    max_step : float
        Largest step, s.
    n_out, dt_out : optional
        Output sampling (default: every 0.02 s up to 20,000 samples, then uniform).
    max_steps : int
        Guard: the run stops after this many integrator steps (default 5,000,000).
    max_wall_s : float
        Guard: the run stops after this many wall-clock seconds (default 600).

    Returns
    -------
    SimulationResult
        Time, states with their names, status and solver statistics; ``.to_pandas()`` gives the
        history in user units. ``status`` is 0 (reached t_end), -1 (solver failure), or -2 (a
        guard stopped the run, or the state diverged); the samples up to the stop are kept.

    Raises
    ------
    InputError
        An argument outside its accepted range.
    """
    import time

    from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, Radau

    METHODS = {"LSODA": LSODA, "Radau": Radau, "BDF": BDF, "DOP853": DOP853, "RK45": RK45, "RK23": RK23}

    if (alpha_com_deg is None) == (ramp is None):
        raise InputError("give exactly one of alpha_com_deg or ramp")
    if ramp is not None:
        if not isinstance(ramp, Ramp):
            raise InputError(f"ramp must be a Ramp, got {type(ramp).__name__}")
        t_end = ramp.duration_s if t_end is None else t_end
        cmd = ramp
        a0 = ramp.start_deg
    else:
        a0 = _check_range("alpha_com_deg", _num("alpha_com_deg", alpha_com_deg), *LIMITS["angle_deg"])

        def cmd(t):
            return a0

    if t_end is None:
        raise InputError("t_end must be a positive number of seconds, got None")
    t_end = _check_range("t_end", _num("t_end", t_end), *LIMITS["t_end_s"], lo_open=True)
    rtol = _check_range("rtol", _num("rtol", rtol), *LIMITS["rtol"])
    atol = _check_range("atol", _num("atol", atol), *LIMITS["atol"])
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)):
        raise InputError(f"max_steps must be an integer, got {max_steps!r}")
    _check_range("max_steps", max_steps, *LIMITS["max_steps"])
    max_wall_s = _check_range("max_wall_s", _num("max_wall_s", max_wall_s), *LIMITS["max_wall_s"], lo_open=True)
    if method not in _METHODS:
        raise InputError(f"unknown method {method!r}; choose one of {', '.join(_METHODS)}")
    n = len(cl.states)
    if x0 is None:
        r = cl.trim(a0)
        x0 = np.array(r[0] if isinstance(r, tuple) else getattr(r, "x", r), dtype=float)
    else:
        try:
            x0 = np.asarray(x0, dtype=float)
        except (TypeError, ValueError):
            raise InputError("x0 must be an array of numbers") from None
        if x0.shape != (n,):
            raise InputError(f"x0 has shape {x0.shape}, the closed loop has {n} states ({', '.join(cl.states)})")
        _check_x0(x0, cl.states)
    x0 = x0.copy()
    for k, v in (perturb or {}).items():
        if k not in cl.states:
            raise InputError(f"perturb: unknown state {k!r}; states are {', '.join(cl.states)}")
        x0[cl.states.index(k)] += v
    _check_x0(x0, cl.states)

    # the command alpha_com(t) = r0 + rate t held at r1, in plain floats (Ramp.__call__ in rad): the
    # Python right-hand side evaluates it on every call, the compiled one takes the three numbers
    if ramp is not None:
        r0, r1 = math.radians(ramp.start_deg), math.radians(ramp.end_deg)
        rate = math.copysign(math.radians(abs(ramp.rate_degps)), r1 - r0)
    else:
        r0 = r1 = math.radians(a0)
        rate = 0.0

    def cmd_rad(t):
        a = r0 + rate * t
        return min(a, r1) if rate > 0 else (max(a, r1) if rate < 0 else r0)

    # closed loops have a one-point path without argument checks (x comes from the integrator)
    point = getattr(cl, "rhs_point", None)
    if point is not None:
        def rhs(t, x):
            return point(x, cmd_rad(t))
    else:
        def rhs(t, x):
            return cl.rhs(x, cmd_rad(t))

    if dt_out is None and n_out is None:
        dt_out = 0.02 if t_end <= 400 else t_end / 20000
    t_eval = np.arange(0.0, t_end + 0.5 * dt_out, dt_out) if dt_out else np.linspace(0, t_end, n_out)
    t_eval = t_eval[t_eval <= t_end]
    kw = {}
    if method in ("LSODA", "BDF", "Radau") and hasattr(cl, "jacobian"):
        # the analytic closed-loop Jacobian: implicit steps without finite-difference columns
        kw["jac"] = lambda t, x: cl.jacobian(x, cmd_rad(t))
    t0 = time.perf_counter()
    prm = _compiled_params(cl, r0, r1, rate) if method in ("auto", "DOP853") else None
    if method == "auto" and prm is None:
        method = "LSODA"
    if prm is not None:
        T, X, status, message, stats = _dop853_compiled(prm, x0, t_eval, t_end, rtol, atol, max_step, max_steps,
                                                        max_wall_s, t0)
        return SimulationResult(t=T, x=X, state_names=list(cl.states),
                                alpha_com_deg=np.array([float(cmd(t)) for t in T]) if ramp else np.full(T.shape, a0),
                                status=status, message=message, wall_s=time.perf_counter() - t0,
                                method="DOP853 (compiled)", rtol=rtol, atol=atol, **stats)
    if method == "LSODA" and _lsoda_outputs_available():
        T, X, status, message, stats = _lsoda_outputs(rhs, kw.get("jac"), x0, t_eval, t_end, rtol, atol, max_step,
                                                      max_steps, max_wall_s, t0)
        return SimulationResult(t=T, x=X, state_names=list(cl.states),
                                alpha_com_deg=np.array([float(cmd(t)) for t in T]) if ramp else np.full(T.shape, a0),
                                status=status, message=message, wall_s=time.perf_counter() - t0, method=method,
                                rtol=rtol, atol=atol, **stats)
    # solve_ivp's own loop, written out so that the step and wall-clock guards can stop the run
    # between steps and keep what was computed (solve_ivp offers neither)
    solver = METHODS[method](rhs, 0.0, x0, t_end, rtol=rtol, atol=atol, max_step=max_step, **kw)
    ts, ys = [], []
    if t_eval.size and t_eval[0] == 0.0:
        ts.append(np.array([0.0]))
        ys.append(x0[:, None])
        k_eval = 1
    else:
        k_eval = 0
    status, message, steps = None, "", 0
    while status is None:
        msg = solver.step()
        steps += 1
        if solver.status == "failed":
            status, message = -1, msg or "solver failed"
            break
        t_new = solver.t
        j = int(np.searchsorted(t_eval, t_new, side="right"))
        if j > k_eval:
            sol = solver.dense_output()
            ts.append(t_eval[k_eval:j])
            ys.append(np.atleast_2d(sol(t_eval[k_eval:j])))
            k_eval = j
        if solver.status == "finished":
            status, message = 0, "reached t_end"
        elif not np.all(np.isfinite(solver.y)) or abs(solver.y[0]) > math.pi:
            status, message = _diverged(t_new)
        elif steps >= max_steps:
            status, message = _step_guard(steps, t_new, t_end)
        elif time.perf_counter() - t0 > max_wall_s:
            status, message = _wall_guard(max_wall_s, t_new, t_end)
    wall = time.perf_counter() - t0
    T = np.concatenate(ts) if ts else np.zeros(0)
    X = np.concatenate(ys, axis=1) if ys else np.zeros((n, 0))
    return SimulationResult(t=T, x=X, state_names=list(cl.states),
                            alpha_com_deg=np.array([float(cmd(t)) for t in T]) if ramp else np.full(T.shape, a0),
                            status=int(status), message=message, nfev=int(solver.nfev),
                            njev=int(getattr(solver, "njev", 0) or 0), nlu=int(getattr(solver, "nlu", 0) or 0),
                            wall_s=wall, method=method, rtol=rtol, atol=atol, steps=steps)


def _compiled_params(cl, r0, r1, rate):
    """Parameters of the compiled closed-loop right-hand side for the command ``r0 + rate t`` held at
    ``r1`` (rad, rad/s), or None (numba off, or the loop has no compiled form)."""
    from b1ctrl.continuation._kernels import AVAILABLE

    if not AVAILABLE or type(cl).__name__ != "ClosedLoop":
        return None
    from b1ctrl.laws.compiled import closed_loop_params

    return closed_loop_params(cl, r0, r1, rate)


#: Output samples per compiled chunk: Python (and the wall-clock guard) is entered between chunks.
_CHUNK = 500


def _dop853_compiled(prm, x0, t_eval, t_end, rtol, atol, max_step, max_steps, max_wall_s, t0):
    """DOP853 and the closed-loop right-hand side in one compiled loop (:mod:`b1ctrl.dop853`).

    Returns the same ``T, X, status, message, stats`` as :func:`_lsoda_outputs`; the wall-clock
    guard is checked every ``_CHUNK`` output samples (and at least every 100,000 steps).
    """
    import time

    from b1ctrl.dop853 import TABLEAU
    from b1ctrl.laws.compiled import closed_loop_chunk, closed_loop_initial_step, closed_loop_rhs

    n = x0.size
    y = np.array(x0, dtype=float)
    f = np.empty(n)
    closed_loop_rhs(0.0, y, prm, f)
    ms = float(max_step) if math.isfinite(max_step) else np.inf
    h0 = closed_loop_initial_step(prm, 0.0, y, f, float(t_end), float(rtol), float(atol), ms)
    state = np.array([0.0, h0, 0.0, 2.0])   # t, |h|, steps, nfev (two calls so far)
    te = np.ascontiguousarray(t_eval, dtype=float)
    out = np.empty((n, te.size))
    k = 0
    status, message = None, ""
    while status is None:
        i1 = min(k + _CHUNK, te.size)
        # at most 100,000 steps per chunk, so that the wall-clock guard is looked at
        cap = min(int(max_steps), int(state[2]) + 100_000)
        code, k = closed_loop_chunk(prm, state, y, f, te, k, i1, float(t_end), float(rtol), float(atol), ms,
                            cap, 0, math.pi, TABLEAU, out)
        t_now = state[0]
        if code == 1:
            status, message = 0, "reached t_end"
        elif code == -1:
            status, message = -1, (f"DOP853 failed at t = {t_now:.6g} s: the step size fell below the resolution of t "
                                   "(the closed loop is too stiff here for an explicit method: use LSODA or Radau)")
        elif code == -2:
            status, message = _diverged(t_now)
        elif code == -3 and int(state[2]) >= max_steps:
            status, message = _step_guard(int(state[2]), t_now, t_end)
        elif time.perf_counter() - t0 > max_wall_s:
            status, message = _wall_guard(max_wall_s, t_now, t_end)
    T = te[:k].copy()
    X = out[:, :k].copy()
    stats = {"nfev": int(state[3]), "njev": 0, "nlu": 0, "steps": int(state[2])}
    return T, X, int(status), message, stats


@functools.lru_cache(maxsize=1)
def _lsoda_outputs_available():
    """Whether scipy's ``ode('lsoda')`` exposes the work arrays the exact step guard needs.

    They are scipy internals (``iwork``, ``call_args``); should a scipy release drop them, the
    simulation falls back to the solve_ivp step loop (same solver, slower).
    """
    try:
        from scipy.integrate import ode

        s = ode(lambda t, y: -y).set_integrator("lsoda")
        s.set_initial_value(np.ones(1), 0.0)
        it = s._integrator
        return len(it.iwork) > 12 and len(it.call_args) > 3
    except Exception:  # noqa: BLE001 - any difference in the internals: use the other path
        return False


def _lsoda_outputs(rhs, jac, x0, t_eval, t_end, rtol, atol, max_step, max_steps, max_wall_s, t0):
    """LSODA driven from one output time to the next (``scipy.integrate.ode``, ``itask=1``).

    solve_ivp's LSODA returns to Python after every internal step and builds a dense-output
    object for every step that passes an output time; on a long run that bookkeeping costs as
    much as the right-hand side. Here Python is entered only per output sample (the ramp: 20,000
    samples for about a million steps), and the guards are checked there, so they stop the run
    at most one output interval late. Same Fortran solver, same tolerances and Jacobian.

    Returns
    -------
    T, X, status, message, stats
        Sampled times and states (n, len(T)), status (0 / -1 / -2 as :func:`simulate`), message,
        and ``nfev``, ``njev``, ``nlu`` (LSODA factorises once per Jacobian), ``steps``.
    """
    import time
    import warnings

    from scipy.integrate import ode

    n = x0.size
    solver = ode(rhs, jac).set_integrator("lsoda", rtol=rtol, atol=atol,
                                          max_step=0.0 if not math.isfinite(max_step) else max_step,
                                          nsteps=min(max_steps, 500_000))  # per output interval
    solver.set_initial_value(x0, 0.0)
    it = solver._integrator
    ts, ys = [], []
    status, message = None, ""
    n_rec = t_eval.size
    targets = t_eval if n_rec and t_eval[-1] >= t_end else np.append(t_eval, t_end)
    for k, t_out in enumerate(targets.tolist()):
        if t_out <= 0.0:
            ts.append(0.0)
            ys.append(x0.copy())
            continue
        remaining = max_steps - int(it.iwork[10])
        if remaining < it.iwork[5]:
            # the step guard is exact: lower this call's step limit (istate 3 re-reads the
            # optional inputs without restarting the method)
            it.iwork[5] = remaining
            it.call_args[3] = 3
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            y = solver.integrate(t_out)
        steps = int(it.iwork[10])
        if not solver.successful() and steps >= max_steps:
            status, message = _step_guard(steps, solver.t, t_end)
            break
        if not solver.successful():
            why = {-1: "too many steps in one output interval", -2: "tolerances too tight for machine precision",
                   -3: "illegal input", -4: "repeated error-test failures", -5: "repeated convergence failures",
                   -6: "a solution component vanished with pure relative tolerance",
                   -7: "work space too small"}.get(int(it.istate), "unknown")
            status, message = -1, f"LSODA failed at t = {solver.t:.6g} s: {why} (istate {it.istate})"
            break
        if not np.all(np.isfinite(y)) or abs(y[0]) > math.pi:
            status, message = _diverged(t_out)
            break
        if k < n_rec:
            ts.append(t_out)
            ys.append(np.array(y))
        if t_out >= t_end:
            status, message = 0, "reached t_end"
            break
        if steps >= max_steps:
            status, message = _step_guard(steps, t_out, t_end)
            break
        if time.perf_counter() - t0 > max_wall_s:
            status, message = _wall_guard(max_wall_s, t_out, t_end)
            break
    if status is None:
        status, message = 0, "reached t_end"
    T = np.array(ts, dtype=float)
    X = np.array(ys, dtype=float).T if ys else np.zeros((n, 0))
    stats = {"nfev": int(it.iwork[11]), "njev": int(it.iwork[12]), "nlu": int(it.iwork[12]),
             "steps": int(it.iwork[10])}
    return T, X, int(status), message, stats


def _num(name, v):
    from b1ctrl.errors import finite_number

    return finite_number(name, v)


def lco_from_history(t, y, t_min=None):
    """Amplitude (max, min) and period of a settled oscillation from the last part of a signal.

    The period is the mean spacing of upward mean-crossings (linearly interpolated) over the
    analysed window; returns NaN period if fewer than 3 crossings.

    Parameters
    ----------
    t : array_like
        Time, s.
    y : array_like
        Signal at ``t``.
    t_min : float, optional
        Start of the analysed window, s (default: the last half of the record).
    """
    t = np.asarray(t)
    y = np.asarray(y)
    if t_min is not None:
        m = t >= t_min
        t, y = t[m], y[m]
    mean = 0.5 * (y.max() + y.min())
    s = y - mean
    idx = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    tc = t[idx] - s[idx] * (t[idx + 1] - t[idx]) / (s[idx + 1] - s[idx])
    period = float(np.mean(np.diff(tc))) if tc.size >= 3 else float("nan")
    return {"max": float(y.max()), "min": float(y.min()), "period": period, "n_cycles": int(max(tc.size - 1, 0))}
