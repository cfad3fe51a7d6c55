"""Time histories of the closed loop with scipy's ``solve_ivp`` (Figs. 17-20).

Integrator choice. The closed loops are only mildly stiff (actuator poles at -20 and -50 rad/s,
lightly damped elastic modes up to ~22 rad/s), and the long runs (the Fig. 19 ramp: 46,700 s of
flight) are dominated by the number of right-hand-side calls. ``LSODA`` (ODEPACK, compiled) switches
between Adams (non-stiff) and BDF (stiff) automatically and takes one or two f-evaluations per step,
which makes the real-time-scale ramp tractable without speeding it up; ``Radau`` is available for
checks. Default tolerances ``rtol = 1e-8``, ``atol = 1e-10`` (rad, rad/s): the LCO amplitude and
period converge to better than 1e-5 relative under a tenfold tightening (see the tests).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy.integrate import solve_ivp

from b1ctrl.errors import InputError

__all__ = ["simulate", "SimulationResult", "Ramp", "parse_perturb", "lco_from_history"]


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
        return cls(a, b, r)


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
        :func:`scipy.integrate.solve_ivp` status (0 reached t_end, < 0 failed).
    message : str
        The solver's message.
    nfev, njev, nlu : int
        Right-hand-side and Jacobian evaluations, LU decompositions.
    wall_s : float
        Wall-clock time of the integration, s.
    method : str
        Integration method.
    rtol, atol : float
        Tolerances used.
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

    @property
    def success(self) -> bool:
        """True when the integration reached its final time."""
        return self.status >= 0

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
                         "method": self.method, "rtol": self.rtol, "atol": self.atol})
        if not self.success:
            df.attrs["failed"] = True
        return df


def simulate(cl, *, alpha_com_deg=None, ramp: Ramp | None = None, t_end=None, x0=None, perturb=None,
             method="LSODA", rtol=1e-8, atol=1e-10, max_step=np.inf, n_out=None, dt_out=None):
    """Simulate the closed loop ``cl`` (from :func:`b1ctrl.laws.closed_loop`).

    Parameters
    ----------
    cl : closed-loop model
        ``cl.rhs(x, alpha_com_rad)``, ``cl.states``, ``cl.trim(alpha_com_deg)``.
    alpha_com_deg : float, optional
        Constant command, deg.
    ramp : Ramp, optional
        Slowly varying command instead (t_end defaults to its duration).
    t_end : float
        Final time, s.
    x0 : array_like, optional
        Initial state (SI). Default: the trim at the initial command plus ``perturb``.
    perturb : dict, optional
        State name -> SI increment added to the start.
    method, rtol, atol, max_step
        Passed to :func:`scipy.integrate.solve_ivp`.
    n_out, dt_out : optional
        Output sampling (default: every 0.02 s up to 20,000 samples, then uniform).

    Returns
    -------
    SimulationResult
        Time, states with their names, status and solver statistics; ``.to_pandas()`` gives the
        history in user units.
    """
    import time

    if (alpha_com_deg is None) == (ramp is None):
        raise InputError("give exactly one of alpha_com_deg or ramp")
    if ramp is not None:
        t_end = ramp.duration_s if t_end is None else t_end
        cmd = ramp
        a0 = ramp.start_deg
    else:
        if not math.isfinite(alpha_com_deg):
            raise InputError("alpha_com must be finite")
        a0 = float(alpha_com_deg)

        def cmd(t):
            return a0

    if t_end is None or not math.isfinite(t_end) or t_end <= 0:
        raise InputError(f"t_end must be a positive number of seconds, got {t_end!r}")
    n = len(cl.states)
    if x0 is None:
        r = cl.trim(a0)
        x0 = np.array(r[0] if isinstance(r, tuple) else getattr(r, "x", r), dtype=float)
    else:
        x0 = np.asarray(x0, dtype=float)
        if x0.shape != (n,):
            raise InputError(f"x0 has {x0.size} entries, the closed loop has {n} states ({', '.join(cl.states)})")
    x0 = x0.copy()
    for k, v in (perturb or {}).items():
        x0[cl.states.index(k)] += v

    def rhs(t, x):
        return cl.rhs(x, math.radians(float(cmd(t))))

    if dt_out is None and n_out is None:
        dt_out = 0.02 if t_end <= 400 else t_end / 20000
    t_eval = np.arange(0.0, t_end + 0.5 * dt_out, dt_out) if dt_out else np.linspace(0, t_end, n_out)
    t_eval = t_eval[t_eval <= t_end]
    kw = {}
    if method in ("LSODA", "BDF", "Radau") and hasattr(cl, "jacobian"):
        # the analytic closed-loop Jacobian: implicit steps without finite-difference columns
        kw["jac"] = lambda t, x: cl.jacobian(x, math.radians(float(cmd(t))))
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_end), x0, method=method, rtol=rtol, atol=atol, t_eval=t_eval, max_step=max_step,
                    **kw)
    wall = time.perf_counter() - t0
    return SimulationResult(t=sol.t, x=sol.y, state_names=list(cl.states),
                            alpha_com_deg=np.array([float(cmd(t)) for t in sol.t]) if ramp else np.full(sol.t.shape, a0),
                            status=int(sol.status), message=str(sol.message), nfev=int(sol.nfev),
                            njev=int(getattr(sol, "njev", 0) or 0), nlu=int(getattr(sol, "nlu", 0) or 0), wall_s=wall,
                            method=method, rtol=rtol, atol=atol)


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
