"""Compiled explicit Runge-Kutta integrator DOP853 (Dormand-Prince 8(5,3), Hairer et al.) for long runs.

The closed loops here are only mildly stiff, and the long simulations (the Fig. 19 ramp: 46,700 s of
flight) are dominated by the cost of a right-hand-side call. Through scipy every call crosses into
Python (about 20 microseconds a call with the solver's bookkeeping); here the solver and a compiled
right-hand side (:mod:`b1ctrl.laws.compiled`) run in one numba loop (generic: any numba
function ``rhs(t, y, prm, dydt)``), and Python is entered once per
chunk of output samples, where the wall-clock guard is checked.

The method is the one of ``scipy.integrate.DOP853`` (same tableau, read from scipy at import, same
error norm mixing the 5th- and 3rd-order estimates, same step-size controller and initial-step
heuristic, same 7th-order dense output), so on the same right-hand side the two give the same
steps to rounding (tests/test_simulation_compiled.py). Reference: E. Hairer, S. P. Norsett,
G. Wanner, *Solving Ordinary Differential Equations I*, 2nd ed., Sec. II.10.

A caller wraps :func:`run_chunk` and :func:`initial_step` in a numba function of its own that names its
right-hand side (as :func:`b1ctrl.laws.compiled.closed_loop_chunk` does): numba caches that wrapper on
disk (both are inlined there), whereas a function passed as a value is compiled anew in every process
(about 5 s).

Status codes of :func:`run_chunk`: 0 chunk done, 1 reached ``t_end``, -1 step size collapsed,
-2 the watched state left its bound or became non-finite, -3 step limit reached.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients as _coef

__all__ = ["TABLEAU", "run_chunk", "initial_step"]

_N_STAGES = _coef.N_STAGES                      # 12 stages of the 8th-order step
#: (A (16, 16), C (16,), B (12,), E3 (13,), E5 (13,), D (4, 16)): the method's constants.
TABLEAU = (np.ascontiguousarray(_coef.A, dtype=float), np.ascontiguousarray(_coef.C, dtype=float),
           np.ascontiguousarray(_coef.B, dtype=float), np.ascontiguousarray(_coef.E3, dtype=float),
           np.ascontiguousarray(_coef.E5, dtype=float), np.ascontiguousarray(_coef.D, dtype=float))

_SAFETY = 0.9
_MIN_FACTOR = 0.2
_MAX_FACTOR = 10.0
_ERR_EXP = -1.0 / 8.0                            # error estimator of order 7

_jit = njit(cache=True, nogil=True)
# the two entry points take the right-hand side as an argument: inlined into the caller's own numba
# wrapper, which then names a global function and is cached on disk (a call that passes a function
# value is not cacheable: numba treats it as a dynamic global)
_jit_inline = njit(inline="always")


@_jit
def _rms(v):
    return math.sqrt(np.sum(v * v) / v.size)


@_jit_inline
def initial_step(rhs, prm, t0, y0, f0, t_end, rtol, atol, max_step):
    """First step size (Hairer's heuristic, as ``scipy.integrate._ivp.common.select_initial_step``)."""
    n = y0.size
    length = abs(t_end - t0)
    if length == 0.0:
        return 0.0
    scale = atol + np.abs(y0) * rtol
    d0 = _rms(y0 / scale)
    d1 = _rms(f0 / scale)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, length)
    y1 = y0 + h0 * f0
    f1 = np.empty(n)
    rhs(t0 + h0, y1, prm, f1)
    d2 = _rms((f1 - f0) / scale) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / max(d1, d2)) ** (1.0 / 8.0)
    return min(100.0 * h0, h1, length, max_step)


@_jit_inline
def _stages(rhs, prm, t, y, h, A, C, K, ys, work, s0, s1):
    """Stages ``s0..s1-1`` of the step from ``(t, y)`` with size ``h`` into the rows of ``K``."""
    n = y.size
    for s in range(s0, s1):
        for i in range(n):
            acc = 0.0
            for j in range(s):
                acc += A[s, j] * K[j, i]
            ys[i] = y[i] + h * acc
        rhs(t + C[s] * h, ys, prm, work)
        for i in range(n):
            K[s, i] = work[i]


@_jit
def _dense(K, y_old, y_new, f_old, f_new, h, D, F):
    """The seven coefficient rows of the dense output of the last step (K holds all 16 stages)."""
    n = y_old.size
    for i in range(n):
        dy = y_new[i] - y_old[i]
        F[0, i] = dy
        F[1, i] = h * f_old[i] - dy
        F[2, i] = 2.0 * dy - h * (f_new[i] + f_old[i])
    for r in range(4):
        for i in range(n):
            s = 0.0
            for j in range(16):
                s += D[r, j] * K[j, i]
            F[3 + r, i] = h * s


@_jit
def _inside(y, watch, bound):
    """Whether ``y`` is finite and ``|y[watch]| <= bound``."""
    for i in range(y.size):
        if not math.isfinite(y[i]):
            return False
    return abs(y[watch]) <= bound


@_jit
def _interpolate(F, y_old, x, out):
    n = y_old.size
    for i in range(n):
        v = 0.0
        for k in range(6, -1, -1):
            v += F[k, i]
            if (6 - k) % 2 == 0:
                v *= x
            else:
                v *= 1.0 - x
        out[i] = v + y_old[i]


@_jit_inline
def run_chunk(rhs, prm, state, y, f, t_eval, i0, i1, t_end, rtol, atol, max_step, max_steps,
              watch, bound, tab, out):
    """Advance from ``state[0]`` until the output samples ``t_eval[i0:i1]`` are written to ``out``.

    Parameters
    ----------
    rhs : numba function ``rhs(t, y, prm, dydt)``
        Right-hand side, writing ``dydt`` in place.
    prm : tuple
        Its parameters.
    state : ndarray (4,)
        ``t, h_abs, steps, nfev`` carried between chunks (updated in place).
    y, f : ndarray (n,)
        State and its derivative at ``state[0]`` (updated in place).
    t_eval : ndarray
        Increasing output times; samples ``i0..i1-1`` are due in this chunk.
    t_end, rtol, atol, max_step, max_steps
        Integration end, tolerances, largest step, step limit of the whole run.
    watch, bound : int, float
        The run stops (status -2) when ``|y[watch]| > bound`` or y is not finite.
    tab : tuple
        :data:`TABLEAU`.
    out : ndarray (n, len(t_eval))
        Samples, columns ``i0..`` written.

    Returns
    -------
    status, i_next : int, int
        Status (module docstring) and the index of the next sample still to write.
    """
    A, C, B, E3, E5, D = tab
    n = y.size
    K = np.empty((16, n))
    F = np.empty((7, n))
    ys = np.empty(n)
    y_new = np.empty(n)
    f_new = np.empty(n)
    scale = np.empty(n)
    t = state[0]
    h_abs = state[1]
    steps = int(state[2])
    nfev = int(state[3])
    k = i0
    ne = t_eval.size
    # samples at the current time need no step (every earlier one was written by an earlier chunk)
    while k < ne and t_eval[k] <= t:
        out[:, k] = y
        k += 1
    status = 0
    while k < i1 or (i1 == ne and t < t_end):
        if t >= t_end:
            status = 1
            break
        if steps >= max_steps:
            status = -3
            break
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs > max_step:
            h_abs = max_step
        elif h_abs < min_step:
            h_abs = min_step
        rejected = False
        while True:
            if h_abs < min_step:
                status = -1
                break
            t_new = t + h_abs
            if t_new > t_end:
                t_new = t_end
            h = t_new - t
            h_abs = abs(h)
            for i in range(n):
                K[0, i] = f[i]
            _stages(rhs, prm, t, y, h, A, C, K, ys, f_new, 1, _N_STAGES)
            for i in range(n):
                acc = 0.0
                for j in range(_N_STAGES):
                    acc += B[j] * K[j, i]
                y_new[i] = y[i] + h * acc
            rhs(t_new, y_new, prm, f_new)
            nfev += _N_STAGES
            for i in range(n):
                K[_N_STAGES, i] = f_new[i]
            e5 = 0.0
            e3 = 0.0
            for i in range(n):
                scale[i] = atol + max(abs(y[i]), abs(y_new[i])) * rtol
                a5 = 0.0
                a3 = 0.0
                for j in range(_N_STAGES + 1):
                    a5 += E5[j] * K[j, i]
                    a3 += E3[j] * K[j, i]
                e5 += (a5 / scale[i]) ** 2
                e3 += (a3 / scale[i]) ** 2
            if e5 == 0.0 and e3 == 0.0:
                err = 0.0
            else:
                err = h_abs * e5 / math.sqrt((e5 + 0.01 * e3) * n)
            if err < 1.0:
                if err == 0.0:
                    factor = _MAX_FACTOR
                else:
                    factor = min(_MAX_FACTOR, _SAFETY * err ** _ERR_EXP)
                if rejected:
                    factor = min(1.0, factor)
                h_abs *= factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * err ** _ERR_EXP)
            rejected = True
        if status != 0:
            break
        steps += 1
        # samples inside the step: the extra three stages of the dense output, once per step; every
        # sample of the step is written, also past i1 (a chunk ends only at a step's end)
        if k < ne and t_eval[k] <= t_new:
            _stages(rhs, prm, t, y, h, A, C, K, ys, f_new, _N_STAGES + 1, 16)
            nfev += 3
            for i in range(n):
                f_new[i] = K[_N_STAGES, i]
            _dense(K, y, y_new, f, f_new, h, D, F)
            while k < ne and t_eval[k] <= t_new:
                if t_eval[k] == t_new:
                    for i in range(n):
                        ys[i] = y_new[i]
                else:
                    _interpolate(F, y, (t_eval[k] - t) / h, ys)
                if not _inside(ys, watch, bound):
                    # a sample past the bound is not kept (the run ends at the last one inside)
                    status = -2
                    break
                out[:, k] = ys
                k += 1
            if status != 0:
                break
        for i in range(n):
            y[i] = y_new[i]
            f[i] = K[_N_STAGES, i]
        t = t_new
        if not _inside(y, watch, bound):
            status = -2
            break
        if t >= t_end:
            status = 1
            break
    state[0] = t
    state[1] = h_abs
    state[2] = steps
    state[3] = nfev
    return status, k
