"""Loop margins of an aircraft + SCAS closed loop: single-loop gain / phase / delay margins and disk margins.

The closed loop of :class:`b1ctrl.laws.ClosedLoop` is split into a **plant** ``G`` and a **controller**
``D`` joined by negative feedback ``c = -D y``:

* ``G``: aircraft (Eqs. 1-6, linearized at the closed-loop equilibrium) + the first-order actuators
  ``w/(s+w)``; inputs = actuator commands ``c`` (the physical actuator inputs, rad); outputs = the
  sensed aircraft states the law feeds back (``alpha, q[, eta_i, eta_i_dot]``, SI);
* ``D``: the gain matrix ``K(alpha_com)`` with the controller states — the integrator
  ``xi_dot = alpha_com - alpha`` and, for SCAS-C1/C2/RB, the vane washout ``s/(s+w_w)``.

The trim feed-forward terms are constant at a fixed ``alpha_com`` and drop out of the linear loop.
The plant + controller are assembled here from the aircraft Jacobian and the law definition (not from
``ClosedLoop.jacobian``), and ``feedback(G, D)`` reproduces the closed-loop linearization (tested).

Loop transfer functions (negative-feedback convention, ``1 + L`` is the return difference):

* broken at actuator input ``j``: ``L_i = D G`` (m x m); single-loop ``l_j = L_jj`` with the other
  loops open (``others="open"``), or with them closed (``others="closed"``, loop-at-a-time):
  ``l_j = L_jj - L_jo (I + L_oo)^-1 L_oj``;
* broken at sensor ``i``: the same with ``L_o = G D`` (ns x ns).

Margins of each ``l_j`` come from python-control :func:`control.stability_margins` on a
:class:`control.FrequencyResponseData` evaluated on :func:`b1ctrl.linear.frequency.frequency_grid`
(dense around every lightly damped open- and closed-loop mode, so the elastic peaks are resolved);
the delay margin is ``min_k (PM_k mod 360 deg) / w_gc,k`` over all gain crossovers (the smallest pure
delay that puts the Nyquist curve on -1).

Disk margin (balanced, skew ``sigma = 0``; Seiler, Packard and Gahinet 2020): the largest ``alpha``
such that the loop stays stable for every simultaneous, independent complex perturbation of the
actuator inputs ``(1 + delta_j/2) / (1 - delta_j/2)``, ``|delta_j| < alpha``::

    alpha = 1 / max_w mu(S - I/2) = 2 / max_w mu(S - T),    S = (I + L_i)^-1, T = I - S

with mu over diagonal complex perturbations (slycot ``ab13md`` upper bound, exact for up to three
blocks, hence for the two effectors of SCAS-C1), the quantity :func:`control.disk_margins` computes
(cross-checked in the tests); here mu is evaluated only where its cheap bound ``sigma_max`` says the
worst case can lie. The
guaranteed simultaneous gain and phase variations are ``gain_db = 20 log10((2 + alpha)/(2 - alpha))``
and ``phase_deg = 2 atan(alpha / 2)``. For an unstable nominal closed loop the margin is 0.

Requirement lines: MIL-F-9490D (3.1.3.6) asks for 6 dB gain and 45 deg phase margin at each loop
below the first aeroelastic mode (:data:`MIL_F_9490D_GAIN_DB`, :data:`MIL_F_9490D_PHASE_DEG`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from b1ctrl.errors import InputError, finite_number
from b1ctrl.linear.frequency import frequency_grid

__all__ = ["MIL_F_9490D_GAIN_DB", "MIL_F_9490D_PHASE_DEG", "LoopModel", "loop_model", "loop_frd",
           "single_loop_margins", "disk_margin", "loop_margins", "margins_table"]

#: MIL-F-9490D single-loop gain-margin requirement, dB.
MIL_F_9490D_GAIN_DB = 6.0
#: MIL-F-9490D single-loop phase-margin requirement, deg.
MIL_F_9490D_PHASE_DEG = 45.0


@dataclass
class LoopModel:
    """Plant ``G`` and controller ``D`` (``c = -D y``) of a closed loop at one ``alpha_com``.

    Attributes
    ----------
    alpha_com_deg : float
    G, D : control.StateSpace
        Plant (inputs: actuator commands, outputs: sensors) and controller (inputs: sensors,
        outputs: actuator commands with the sign of negative feedback), SI.
    x : ndarray
        Closed-loop equilibrium the plant is linearized at (closed-loop state order, SI).
    commands, sensors : list of str
        Actuator-input names (``delta_sht``, ``delta_cv``) and sensor names.
    closed_loop_eig : ndarray of complex
        Eigenvalues of ``feedback(G, D)``.
    """

    alpha_com_deg: float
    G: object
    D: object
    x: np.ndarray
    commands: list
    sensors: list
    closed_loop_eig: np.ndarray

    @property
    def stable(self) -> bool:
        """Whether the nominal closed loop is asymptotically stable."""
        return bool(np.max(self.closed_loop_eig.real) < 0.0)

    def loop(self, at: str = "input"):
        """The MIMO loop transfer function ``D G`` (``at="input"``) or ``G D`` (``"output"``).

        Parameters
        ----------
        at : {"input", "output"}
            Where the loop is broken: actuator inputs or sensors.
        """
        if at == "input":
            return self.D * self.G
        if at == "output":
            return self.G * self.D
        raise InputError(f"loop break must be 'input' or 'output', got {at!r}")

    def frequency_grid(self):
        """Frequencies (rad/s) resolving every lightly damped plant and closed-loop mode."""
        cl = self.closed_loop_matrix()
        return np.unique(np.concatenate([frequency_grid(self.G.A), frequency_grid(cl)]))

    def broken_loop_unstable_poles(self, at: str, index: int, others: str = "closed") -> int:
        """Right-half-plane poles of a single broken loop (Nyquist: encirclements needed for stability).

        Parameters
        ----------
        at : {"input", "output"}
            Break point kind.
        index : int
            Actuator (``at="input"``) or sensor (``"output"``) index.
        others : {"closed", "open"}
            State of the loops not broken.
        """
        import control

        Dm = np.asarray(self.D.D, dtype=float).copy()
        Cm = np.asarray(self.D.C, dtype=float).copy()
        Bm = np.asarray(self.D.B, dtype=float).copy()
        if others == "open":
            if at == "input":
                keep = np.zeros(Dm.shape[0], dtype=bool)
                keep[index] = True
                Dm[~keep] = 0.0
                Cm[~keep] = 0.0
            else:
                keep = np.zeros(Dm.shape[1], dtype=bool)
                keep[index] = True
                Dm[:, ~keep] = 0.0
                Bm[:, ~keep] = 0.0
        # the loop broken at the chosen point: that channel's feedback removed, the rest as chosen
        if at == "input":
            Dm[index] = 0.0
            Cm[index] = 0.0
        else:
            Dm[:, index] = 0.0
            Bm[:, index] = 0.0
        Dk = control.ss(self.D.A, Bm, Cm, Dm)
        eig = np.linalg.eigvals(np.asarray(control.feedback(self.G, Dk, sign=-1).A))
        return int(np.sum(eig.real > 1e-9))

    def closed_loop_matrix(self):
        """State matrix of ``feedback(G, D)`` (plant states, then controller states)."""
        import control

        return np.asarray(control.feedback(self.G, self.D, sign=-1).A)


def loop_model(cl, alpha_com_deg, x=None) -> LoopModel:
    """Split a closed loop into plant and controller at its equilibrium for ``alpha_com``.

    Parameters
    ----------
    cl : ClosedLoop
        Aircraft + SCAS closed loop (:func:`b1ctrl.laws.closed_loop`).
    alpha_com_deg : float
        Commanded angle of attack, deg.
    x : array_like, optional
        Closed-loop equilibrium (default ``cl.trim(alpha_com_deg).x``).

    Returns
    -------
    LoopModel
    """
    import control

    a = finite_number("alpha_com_deg", alpha_com_deg)
    x = cl.trim(a).x if x is None else np.asarray(x, dtype=float)
    ac, law = cl.aircraft, cl.law
    npl = ac.n
    acts = list(law.actuators)
    na = len(acts)
    act_state = [cl.states.index(name) for name, _, _ in acts]
    u = np.zeros(len(ac.inputs))
    for (_, iu, _), i in zip(acts, act_state):
        u[iu] = x[i]
    Ap, Bp = ac.jacobian(x[:npl], u)
    Ap, Bp = np.asarray(Ap)[0] if np.ndim(Ap) == 3 else np.asarray(Ap), np.asarray(Bp)[0] if np.ndim(Bp) == 3 \
        else np.asarray(Bp)
    # plant: aircraft + actuators, input = actuator command c_j, d_j' = w_j (c_j - d_j)
    nG = npl + na
    AG = np.zeros((nG, nG))
    BG = np.zeros((nG, na))
    AG[:npl, :npl] = Ap
    for j, (_, iu, w) in enumerate(acts):
        AG[:npl, npl + j] = Bp[:, iu]
        AG[npl + j, npl + j] = -w
        BG[npl + j, j] = w
    signals = list(cl.provider.signals)
    K = np.asarray(cl.provider.gains(a), dtype=float)
    sensors = [s for s in signals if s in ac.states]
    CG = np.zeros((len(sensors), nG))
    for r, s in enumerate(sensors):
        CG[r, ac.states.index(s)] = 1.0
    # controller states: washouts z (command channel j, s/(s+ww)), then the integrator xi
    wos = list(law.washouts)
    nz = len(wos)
    nD = nz + 1
    Ks = K[:, [signals.index(s) for s in sensors]]
    Kz = np.zeros((na, nz))
    for k, (j, _) in enumerate(wos):
        name = f"{acts[j][0]}_washout"
        if name in signals:
            Kz[:, k] = K[:, signals.index(name)]
    Kxi = K[:, signals.index("integrator")] if "integrator" in signals else np.zeros(na)
    Ewo = np.zeros((na, nz))
    for k, (j, _) in enumerate(wos):
        Ewo[j, k] = 1.0
    # u_cmd = -(Ks y + Kz z + Kxi xi); the actuator sees c = u_cmd - Ewo z; z' = ww (u_cmd_j - z)
    CD = np.hstack([Kz + Ewo, Kxi[:, None]])          # -c = CD [z; xi] + Ks y
    AD = np.zeros((nD, nD))
    BD = np.zeros((nD, len(sensors)))
    for k, (j, ww) in enumerate(wos):
        AD[k, :nz] = -ww * Kz[j]
        AD[k, k] -= ww
        AD[k, nz] = -ww * Kxi[j]
        BD[k] = -ww * Ks[j]
    if "alpha" in sensors:
        BD[nz, sensors.index("alpha")] = -1.0           # xi' = alpha_com - alpha
    cmd_names = [name for name, _, _ in acts]
    G = control.ss(AG, BG, CG, np.zeros((len(sensors), na)), states=list(ac.states) + cmd_names,
                   inputs=[f"{c}_cmd" for c in cmd_names], outputs=sensors, name="plant")
    D = control.ss(AD, BD, CD, Ks, states=[f"{acts[j][0]}_washout" for j, _ in wos] + ["integrator"],
                   inputs=sensors, outputs=[f"{c}_cmd" for c in cmd_names], name="controller")
    eig = np.linalg.eigvals(np.asarray(control.feedback(G, D, sign=-1).A))
    return LoopModel(a, G, D, x, cmd_names, sensors, eig)


def _freqresp(sys, omega):
    """Complex response of ``sys`` at ``j omega``, shape (p, m, k)."""
    A, B, C, Dm = (np.asarray(M, dtype=complex) for M in (sys.A, sys.B, sys.C, sys.D))
    n = A.shape[0]
    s = 1j * np.asarray(omega, dtype=float)
    # one batched solve over all frequencies (vectorized hot path)
    M = s[:, None, None] * np.eye(n)[None] - A[None]
    X = np.linalg.solve(M, np.broadcast_to(B, (len(s),) + B.shape))
    H = np.einsum("pn,knm->kpm", C, X) + Dm[None]
    return np.moveaxis(H, 0, -1)


def _single_loops(H, others):
    """Single-loop responses ``l_j(jw)`` from the MIMO loop response H (m, m, k)."""
    m = H.shape[0]
    out = np.empty((m, H.shape[2]), dtype=complex)
    for j in range(m):
        if others == "open" or m == 1:
            out[j] = H[j, j]
            continue
        o = [i for i in range(m) if i != j]
        Hoo = np.moveaxis(H[np.ix_(o, o)], -1, 0)
        Hjo = np.moveaxis(H[np.ix_([j], o)], -1, 0)
        Hoj = np.moveaxis(H[np.ix_(o, [j])], -1, 0)
        corr = Hjo @ np.linalg.solve(np.eye(len(o))[None] + Hoo, Hoj)
        out[j] = H[j, j] - corr[:, 0, 0]
    return out


def loop_frd(lm: LoopModel, at: str = "input", others: str = "closed", omega=None) -> dict:
    """Single-loop transfer functions as :class:`control.FrequencyResponseData`, one per broken loop.

    Parameters
    ----------
    lm : LoopModel
        Plant/controller split (:func:`loop_model`).
    at : {"input", "output"}
        Break at the actuator inputs or at the sensors.
    others : {"closed", "open"}
        The loops not broken are closed (loop-at-a-time) or open.
    omega : array_like, optional
        Frequencies, rad/s (default :meth:`LoopModel.frequency_grid`).

    Returns
    -------
    dict
        Loop name -> ``control.FrequencyResponseData`` (negative-feedback convention).
    """
    import control

    if others not in ("closed", "open"):
        raise InputError(f"others must be 'closed' or 'open', got {others!r}")
    omega = lm.frequency_grid() if omega is None else np.asarray(omega, dtype=float)
    L = lm.loop(at)
    names = lm.commands if at == "input" else lm.sensors
    ls = _single_loops(_freqresp(L, omega), others)
    return {n: control.FrequencyResponseData(ls[j], omega, smooth=True) for j, n in enumerate(names)}


def _finite_or_none(v):
    v = float(v)
    return v if math.isfinite(v) else None


def _crossings(omega, l_grid, response):
    """Phase (-180 deg) and gain (0 dB) crossings of one loop, python-control's definitions.

    The same brackets and formulas as ``control.stability_margins`` on an FRD (sign changes of
    ``angle(-L)`` with ``Re L <= 0``, and of ``|L| - 1``, refined by Brent), but refined on
    ``response`` -- the loop's exact response -- instead of a spline through the grid, and without
    the stability-margin minimisations that function also runs and b1ctrl does not use (they were
    most of its cost: 0.1 s per loop).
    """
    from scipy.optimize import brentq

    def one(w):
        return complex(response(np.array([w]))[0])

    arg = np.angle(-l_grid)
    idx = np.flatnonzero(np.diff(np.sign(arg)))
    idx = idx[np.real(l_grid[idx]) <= 0]
    w180 = np.array([brentq(lambda w: np.angle(-one(w)), omega[i], omega[i + 1], xtol=1e-12 * omega[i])
                     for i in idx])
    mag = np.abs(l_grid) - 1.0
    idx = np.flatnonzero(np.diff(np.sign(mag)))
    wc = np.array([brentq(lambda w: abs(one(w)) - 1.0, omega[i], omega[i + 1], xtol=1e-12 * omega[i])
                   for i in idx])
    r180 = response(w180) if w180.size else np.zeros(0, dtype=complex)
    rc = response(wc) if wc.size else np.zeros(0, dtype=complex)
    with np.errstate(all="ignore"):  # |L| = 0 gives an infinite margin
        gm = 1.0 / np.abs(r180)
    pm = np.remainder(np.angle(rc, deg=True), 360.0) - 180.0
    return gm, pm, w180, wc


def single_loop_margins(frd, response=None) -> dict:
    """Gain, phase and delay margins of one loop, from its frequency response.

    Parameters
    ----------
    frd : control.FrequencyResponseData
        SISO loop transfer function (negative feedback) on a grid that brackets every crossing.
    response : callable, optional
        ``response(omega) -> complex array``: the loop's exact response, used to refine the
        crossings (default: interpolation of ``frd``, as python-control does).

    Returns
    -------
    dict
        ``gain_margin_db`` (the crossing of -180 deg closest to 0 dB; negative: a gain *reduction*
        destabilises), ``phase_margin_deg`` (smallest |PM| over gain crossovers),
        ``delay_margin_s`` (smallest destabilising pure delay), ``gain_crossover_radps``,
        ``phase_crossover_radps``; ``inf`` where there is no crossing on the grid.
    """
    omega = np.asarray(frd.omega, dtype=float)
    fr = frd.frdata if hasattr(frd, "frdata") else frd.fresp
    l_grid = np.asarray(fr, dtype=complex).reshape(-1, omega.size)[0]
    if response is None:
        def response(w):
            return np.asarray(frd(1j * np.asarray(w, dtype=float)), dtype=complex).reshape(-1)
    gm, pm, wpc, wgc = _crossings(omega, l_grid, response)
    gm, pm, wpc, wgc = (np.atleast_1d(np.asarray(v, dtype=float)) for v in (gm, pm, wpc, wgc))
    if gm.size and np.any(np.isfinite(gm) & (gm > 0)):
        ok = np.isfinite(gm) & (gm > 0)
        i = int(np.argmin(np.where(ok, np.abs(np.log(np.where(ok, gm, 1.0))), np.inf)))
        gm_db, w_pc = 20.0 * math.log10(gm[i]), float(wpc[i])
    else:
        gm_db, w_pc = math.inf, math.nan
    if pm.size:
        i = int(np.argmin(np.abs(pm)))
        pm_deg, w_gc = float(pm[i]), float(wgc[i])
        delays = np.radians(np.mod(pm, 360.0)) / np.maximum(wgc, 1e-300)
        dm = float(np.min(delays))
    else:
        pm_deg, w_gc, dm = math.inf, math.nan, math.inf
    return {"gain_margin_db": gm_db, "phase_margin_deg": pm_deg, "delay_margin_s": dm,
            "gain_crossover_radps": w_gc, "phase_crossover_radps": w_pc}


def disk_margin(lm: LoopModel, omega=None) -> dict:
    """Balanced (skew 0) multi-loop disk margin at the actuator inputs.

    Parameters
    ----------
    lm : LoopModel
        Plant/controller split.
    omega : array_like, optional
        Frequencies, rad/s (default :meth:`LoopModel.frequency_grid`).

    Returns
    -------
    dict
        ``alpha`` (disk size; 0 for an unstable nominal loop), ``gain_db`` (simultaneous gain
        variation tolerated at every input, +-dB), ``phase_deg`` (simultaneous phase variation, +-deg),
        ``frequency_radps`` (where the worst case occurs).
    """
    omega = lm.frequency_grid() if omega is None else np.asarray(omega, dtype=float)
    if not lm.stable:
        return {"alpha": 0.0, "gain_db": 0.0, "phase_deg": 0.0, "frequency_radps": math.nan}
    H = np.moveaxis(_freqresp(lm.loop("input"), omega), -1, 0)            # (k, m, m)
    m = H.shape[1]
    M = np.linalg.inv(np.eye(m)[None] + H) - 0.5 * np.eye(m)[None]       # S - I/2 (skew 0)
    # mu <= sigma_max, so 1/sigma_max bounds alpha(w) from below: evaluate mu (slycot ab13md, the
    # same bound python-control's disk_margins uses) in order of that bound and stop once no
    # remaining frequency can beat the best alpha found -- exact on the grid, ~10x fewer mu calls
    Ms = M
    if m == 2:
        # Osborne-type balancing D M D^-1, D = diag(1, d), |M12| / d = d |M21|: any D gives an
        # upper bound of mu, this one is close to the infimum (which mu equals for two blocks)
        d = np.sqrt(np.maximum(np.abs(M[:, 0, 1]), 1e-300) / np.maximum(np.abs(M[:, 1, 0]), 1e-300))
        Ms = M.copy()
        Ms[:, 0, 1] = M[:, 0, 1] / d
        Ms[:, 1, 0] = M[:, 1, 0] * d
    smax = np.linalg.svd(Ms, compute_uv=False)[:, 0]
    dm = np.full(len(omega), np.inf)
    if m == 1:
        dm = 1.0 / np.abs(M[:, 0, 0])
    else:
        from slycot import ab13md

        best = np.inf
        for i in np.argsort(-smax):
            if 1.0 / smax[i] >= best:
                break
            mu = ab13md(np.asarray(M[i], dtype=complex), np.ones(m, dtype=int), 2 * np.ones(m, dtype=int))[0]
            dm[i] = 1.0 / mu
            best = min(best, dm[i])
    i = int(np.argmin(dm))
    alpha = float(dm[i])
    if alpha >= 2.0:
        gain_db = math.inf
    else:
        gain_db = 20.0 * math.log10((2.0 + alpha) / (2.0 - alpha))
    return {"alpha": alpha, "gain_db": gain_db, "phase_deg": math.degrees(2.0 * math.atan(alpha / 2.0)),
            "frequency_radps": float(omega[i])}


def loop_margins(cl, alpha_com_deg, *, at=("input", "output"), others: str = "closed", x=None) -> dict:
    """All single-loop margins and the disk margin of a closed loop at one ``alpha_com``.

    Parameters
    ----------
    cl : ClosedLoop
        Aircraft + SCAS closed loop.
    alpha_com_deg : float
        Commanded angle of attack, deg.
    at : sequence of {"input", "output"}
        Break points: actuator inputs, sensors.
    others : {"closed", "open"}
        State of the loops not broken.
    x : array_like, optional
        Closed-loop equilibrium (default: trimmed).

    Returns
    -------
    dict
        ``loops``: list of dicts (``break``, ``at``, ``others``, the margins of
        :func:`single_loop_margins`, ``open_loop_unstable_poles`` (right-half-plane poles of the
        broken loop: the Nyquist curve must encircle -1 that often, so a negative phase margin is
        not by itself a defect), ``meets_mil_f_9490d``); ``disk_margin``: :func:`disk_margin`;
        ``closed_loop_stable``: bool; ``alpha_com_deg``.
    """
    lm = loop_model(cl, alpha_com_deg, x=x)
    omega = lm.frequency_grid()
    loops = []
    for where in at:
        L = lm.loop(where)
        for j, (name, frd) in enumerate(loop_frd(lm, where, others, omega).items()):
            m = single_loop_margins(frd, response=lambda w, j=j, L=L: _single_loops(_freqresp(L, w), others)[j])
            ok = (abs(m["gain_margin_db"]) >= MIL_F_9490D_GAIN_DB
                  and abs(m["phase_margin_deg"]) >= MIL_F_9490D_PHASE_DEG)
            loops.append({"break": name, "at": where, "others": others, **m,
                          "open_loop_unstable_poles": lm.broken_loop_unstable_poles(where, j, others),
                          "meets_mil_f_9490d": bool(ok and lm.stable)})
    return {"alpha_com_deg": lm.alpha_com_deg, "loops": loops, "disk_margin": disk_margin(lm, omega),
            "closed_loop_stable": lm.stable}


def margins_table(cl, alpha_com_deg=None, *, at=("input",), others: str = "closed") -> pd.DataFrame:
    """Margins along ``alpha_com`` (default: the breakpoints of the closed loop's gain schedule).

    Parameters
    ----------
    cl : ClosedLoop
        Aircraft + SCAS closed loop.
    alpha_com_deg : array_like, optional
        Commanded alpha values, deg (default: the schedule breakpoints, else -10..20 step 1).
    at : sequence of {"input", "output"}
        Break points.
    others : {"closed", "open"}
        State of the loops not broken.

    Returns
    -------
    pandas.DataFrame
        One row per (alpha_com, loop): ``alpha_com_deg``, ``break``, ``at``, margins, and the disk
        margin of that alpha_com (``disk_alpha``, ``disk_gain_db``, ``disk_phase_deg``),
        ``closed_loop_stable``.
    """
    if alpha_com_deg is None:
        alpha_com_deg = getattr(cl.provider, "alpha_com_deg", None)
        if alpha_com_deg is None:  # 1 deg steps over the data's validity window
            lo, hi = cl.aircraft.alpha_valid_deg
            alpha_com_deg = np.arange(lo, hi + 1e-9, 1.0)
    rows = []
    for a in np.asarray(alpha_com_deg, dtype=float):
        r = loop_margins(cl, float(a), at=at, others=others)
        d = r["disk_margin"]
        for lp in r["loops"]:
            rows.append({"alpha_com_deg": float(a), **lp, "disk_alpha": d["alpha"], "disk_gain_db": d["gain_db"],
                         "disk_phase_deg": d["phase_deg"], "closed_loop_stable": r["closed_loop_stable"]})
    return pd.DataFrame(rows)
