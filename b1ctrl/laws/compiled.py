"""The closed-loop right-hand side (aircraft + SCAS, Figs. 12 and 22) as a numba function.

:meth:`ClosedLoop.rhs_point` for compiled integrators (:mod:`b1ctrl.dop853`): the plant
(:mod:`b1ctrl.aircraft.compiled`), the gain schedule with its trim feed-forward (one packed piecewise
polynomial in alpha_com, deg, held at its end breakpoints like :meth:`GainSchedule.at_point`), the
actuators, washouts and integrator, and the command ``alpha_com(t)`` (constant or a ramp). Gains
designed on the fly (:class:`OnTheFlyGains`) have no compiled form; :func:`closed_loop_params`
returns None for them and the caller uses the Python right-hand side.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from b1ctrl.aircraft.compiled import aircraft_jacobian, aircraft_rhs, point_params, table_params, table_values
from b1ctrl.dop853 import initial_step, run_chunk

__all__ = ["closed_loop_params", "closed_loop_rhs", "closed_loop_rhs_columns", "closed_loop_jacobian_columns",
           "closed_loop_chunk", "closed_loop_initial_step"]

_jit = njit(cache=True, nogil=True)
_DEG = 180.0 / math.pi


def _drop_stale_cache():
    """Delete this module's numba cache when a module it compiles in has changed.

    numba keys a cached function on its own file only; the functions here inline the integrator
    (:mod:`b1ctrl.dop853`) and call the plant (:mod:`b1ctrl.aircraft.compiled`), so an edit there
    (a checkout in an editable install) would otherwise keep running the old machine code.
    """
    import hashlib
    from pathlib import Path

    from b1ctrl.aircraft import compiled as plant
    from b1ctrl import dop853 as integrator

    here = Path(__file__)
    try:
        digest = hashlib.sha1(b"".join(Path(m).read_bytes() for m in (here, integrator.__file__, plant.__file__)))
        cache = here.parent / "__pycache__"
        stamp = cache / f"{here.stem}.sources.sha1"
        if stamp.exists() and stamp.read_text() == digest.hexdigest():
            return
        for f in cache.glob(f"{here.stem}.*.nb[ic]"):
            f.unlink()
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:   # a read-only install: its files do not change under it
        pass


_drop_stale_cache()


def _law_table(provider):
    """The provider's gains and feed-forward as one packed table, or None."""
    fg = getattr(provider, "_fg", None)
    if fg is not None and hasattr(provider, "_lo"):
        # held at the end values outside the breakpoints (slopes zero), as at_point clips
        return table_params(fg, provider._lo, provider._hi), int(provider._nK), len(provider.commands)
    K = getattr(provider, "K", None)
    if K is None or np.ndim(K) != 2 or not hasattr(provider, "u_trim"):
        return None
    # constant gains: one piece of degree zero, valid everywhere
    vals = np.concatenate([np.ravel(K), np.ravel(provider.u_trim), np.ravel(provider.y_trim)]).astype(float)
    T = vals.size
    ends = np.zeros((5, T))
    ends[0, 0], ends[0, 1] = -np.inf, np.inf
    ends[1], ends[3] = vals, vals
    tab = (np.zeros(0), np.array([0.0, 1.0]), vals.reshape(1, T, 1).copy(), ends)
    return tab, int(np.size(K)), len(provider.commands)


def closed_loop_params(cl, start_rad, end_rad, rate_radps):
    """Pack a :class:`ClosedLoop` and its command for :func:`closed_loop_rhs`.

    Parameters
    ----------
    cl : ClosedLoop
    start_rad, end_rad, rate_radps : float
        ``alpha_com(t) = start + rate t``, held at ``end`` once reached (rate 0: constant).

    Returns
    -------
    tuple or None
        The parameters, or None when the loop has no compiled form (gains designed on the fly,
        a plant with extrapolation off).
    """
    acp = point_params(cl.aircraft)
    law = _law_table(cl.provider)
    if acp is None or law is None:
        return None
    tab, nK, m = law
    if m != cl.act_idx.size:
        return None
    s = cl.sig_idx.size
    dims = np.array([cl.n, cl.n_plant, cl.i_int, nK, m, s], dtype=np.int64)
    ints = lambda v: np.ascontiguousarray(v, dtype=np.int64)  # noqa: E731
    flts = lambda v: np.ascontiguousarray(v, dtype=float)  # noqa: E731
    cmd = np.array([start_rad, end_rad, rate_radps], dtype=float)
    work = (np.empty(10), np.empty(tab[2].shape[1]), np.empty(m))
    return (acp, tab, dims, ints(cl.act_idx), ints(cl.act_in), flts(cl.act_w), ints(cl.wo_idx), ints(cl.wo_ch),
            flts(cl.wo_w), ints(cl.sig_idx), cmd, work)


@_jit
def command_rad(t, cmd):
    """``alpha_com(t)``, rad: the ramp ``start + rate t`` held at its end."""
    a = cmd[0] + cmd[2] * t
    if cmd[2] > 0.0:
        return min(a, cmd[1])
    if cmd[2] < 0.0:
        return max(a, cmd[1])
    return cmd[0]


@_jit
def closed_loop_rhs(t, x, prm, out):
    """Closed-loop state derivative at time ``t`` into ``out`` (the signature of :mod:`b1ctrl.dop853`)."""
    _rhs_at(command_rad(t, prm[10]), x, prm, prm[11], out)


@_jit
def closed_loop_rhs_columns(X, P, prm, F):
    """:meth:`ClosedLoop.rhs` on columns: ``F[:, j]`` the derivative at state ``X[:, j]`` and
    command ``P[j]`` (rad; ``P`` of length 1: one command for every column)."""
    n, k = X.shape
    x = np.empty(n)
    out = np.empty(n)
    w = prm[11]
    # work arrays of its own: the caller's packed loop may be shared by threads (the GIL is released)
    work = (np.empty(w[0].size), np.empty(w[1].size), np.empty(w[2].size))
    one = P.size == 1
    for j in range(k):
        for i in range(n):
            x[i] = X[i, j]
        _rhs_at(P[0] if one else P[j], x, prm, work, out)
        for i in range(n):
            F[i, j] = out[i]


@_jit
def closed_loop_jacobian_columns(X, P, prm, jprm, J):
    """:meth:`ClosedLoop.jacobian` on columns: ``J[j]`` (n, n) at state ``X[:, j]`` and command
    ``P[j]`` (rad; ``P`` of length 1: one command for every column).

    ``jprm`` is ``(template, B, A0, B0, coupling)``: the loop's Jacobian with the plant block and
    its inputs zeroed, ``d f / d u_cmd``, the plant's templates and d(eta_ddot)/d(alpha_dot)
    (:meth:`ClosedLoop._compiled_jacobian`).
    """
    acp, tab, dims, act_idx, act_in = prm[0], prm[1], prm[2], prm[3], prm[4]
    sig_idx = prm[9]
    tmpl, Bu, A0, B0, cpl = jprm
    modal = acp[3]
    npl, m, s = dims[1], dims[4], dims[5]
    n, k = X.shape
    wl = np.empty(tab[2].shape[1])
    v = np.empty(acp[0][2].shape[1])
    d = np.empty(v.size)
    Ap = np.empty(A0.shape)
    Bp = np.empty(B0.shape)
    x = np.empty(n)
    one = P.size == 1
    for j in range(k):
        for i in range(n):
            x[i] = X[i, j]
        p = P[0] if one else P[j]
        table_values(p * _DEG, tab, wl)
        u0, u1 = _surfaces(x, act_idx, act_in)
        aircraft_jacobian(x, u0, u1, acp[0], A0, B0, acp[2], cpl, modal[0], modal[1], v, d, Ap, Bp)
        Jj = J[j]
        Jj[:, :] = tmpl
        for r in range(npl):
            for c in range(npl):
                Jj[r, c] = Ap[r, c]
            for a in range(act_idx.size):
                Jj[r, act_idx[a]] = Bp[r, act_in[a]]
        # u_cmd = u_trim - K (y - y_trim): d f / d y = -B K
        for r in range(n):
            for q in range(s):
                acc = 0.0
                for c in range(m):
                    acc += Bu[r, c] * wl[c * s + q]
                Jj[r, sig_idx[q]] -= acc


@njit(cache=True, nogil=True, inline="always")
def _surfaces(x, act_idx, act_in):
    """The plant's inputs ``(delta_sht, delta_cv)`` from the actuator states (zero if absent)."""
    u0 = 0.0
    u1 = 0.0
    for a in range(act_idx.size):
        if act_in[a] == 0:
            u0 = x[act_idx[a]]
        else:
            u1 = x[act_idx[a]]
    return u0, u1


@njit(cache=True, nogil=True, inline="always")
def _rhs_at(p, x, prm, work, out):
    """Closed-loop state derivative at command ``p`` (rad) into ``out``, ``work`` shaped as
    ``prm[11]`` (inlined into its callers: a call per integrator stage cost the Fig. 19 ramp a
    third more time)."""
    acp, tab, dims, act_idx, act_in, act_w, wo_idx, wo_ch, wo_w, sig_idx = prm[:10]
    wv, wl, wuc = work
    i_int, nK, m, s = dims[2], dims[3], dims[4], dims[5]
    table_values(p * _DEG, tab, wl)
    u0, u1 = _surfaces(x, act_idx, act_in)
    aircraft_rhs(x, u0, u1, acp, wv, out)
    for c in range(m):
        acc = 0.0
        for k in range(s):
            acc += wl[c * s + k] * (x[sig_idx[k]] - wl[nK + m + k])
        wuc[c] = wl[nK + c] - acc
    for j in range(act_idx.size):
        out[act_idx[j]] = act_w[j] * (wuc[j] - x[act_idx[j]])
    for w in range(wo_idx.size):
        z = x[wo_idx[w]]
        ch = wo_ch[w]
        out[act_idx[ch]] -= act_w[ch] * z
        out[wo_idx[w]] = wo_w[w] * (wuc[ch] - z)
    out[i_int] = p - x[0]


@_jit
def closed_loop_initial_step(prm, t0, y0, f0, t_end, rtol, atol, max_step):
    """:func:`b1ctrl.dop853.initial_step` on :func:`closed_loop_rhs` (cached on disk by numba)."""
    return initial_step(closed_loop_rhs, prm, t0, y0, f0, t_end, rtol, atol, max_step)


@_jit
def closed_loop_chunk(prm, state, y, f, t_eval, i0, i1, t_end, rtol, atol, max_step, max_steps, watch, bound, tab,
                      out):
    """:func:`b1ctrl.dop853.run_chunk` on :func:`closed_loop_rhs` (cached on disk by numba)."""
    return run_chunk(closed_loop_rhs, prm, state, y, f, t_eval, i0, i1, t_end, rtol, atol, max_step, max_steps,
                     watch, bound, tab, out)
