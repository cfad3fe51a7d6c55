"""Linear analysis at trims, built on python-control.

* :func:`linearize` — named ``control.StateSpace`` from the analytic Jacobians;
* :func:`modes` — modal table (eigenvalue, w_n, zeta, period, mode identity from participation);
* :class:`ModeTracker` / :func:`eigenvalue_migration` — labels kept consistent along a branch of
  trims by eigenvector correlation (MAC), so they do not swap where modes cross (Fig. 7);
* :func:`bode` — frequency response on a grid refined around lightly damped modes;
* :func:`root_locus` — closed-loop eigenvalues of a scalar loop over a gain grid (no polynomial
  roots: works for high-order, lightly damped systems).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from .errors import InputError

__all__ = [
    "linearize",
    "modes",
    "mode_groups",
    "ModeTracker",
    "eigenvalue_migration",
    "bode",
    "frequency_grid",
    "root_locus",
    "BodeResult",
]


def linearize(ac, tp, *, outputs=None):
    """Linearize the aircraft at a trim point.

    Parameters
    ----------
    ac : Aircraft
    tp : TrimPoint or tuple (x, u)
        Operating point (SI).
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

    x, u = (tp.x, tp.u) if hasattr(tp, "x") else (np.asarray(tp[0], float), np.asarray(tp[1], float))
    A, B = ac.jacobian(x, u)
    n = A.shape[0]
    C = np.eye(n)
    D = np.zeros((n, B.shape[1]))
    return control.ss(A, B, C, D, states=list(ac.states), inputs=list(ac.inputs),
                      outputs=[f"{s}" for s in ac.states], name=f"{ac.config}")


def mode_groups(states):
    """Map state names to mode groups: 'rigid', 'elastic i', 'actuator', 'integrator'."""
    groups = {}
    for s in states:
        if s in ("alpha", "q"):
            groups[s] = "short period"
        elif s.startswith("eta"):
            i = s[3:].split("_")[0]
            groups[s] = f"elastic {i}"
        elif s.startswith("act") or s.startswith("delta"):
            groups[s] = "actuator " + s.split("_", 1)[-1] if s.count("_") else "actuator"
        elif s.startswith("int") or s.startswith("xi"):
            groups[s] = "integrator"
        else:
            groups[s] = s
    return groups


def _participation(A, w, V):
    """Participation factors |l_k,i r_k,i| normalised per mode (rows: states, cols: modes)."""
    try:
        L = np.linalg.inv(V)  # rows are left eigenvectors scaled so L V = I
    except np.linalg.LinAlgError:
        L = np.linalg.pinv(V)
    P = np.abs(L.T * V)
    return P / np.maximum(P.sum(axis=0, keepdims=True), 1e-300)


def _sort_eigs(w, V):
    # one representative per conjugate pair (positive imaginary part first), then reals; by |w|
    order = np.lexsort((-w.imag, np.abs(w)))
    return w[order], V[:, order]


def modes(sys_or_A, states=None, *, labels="participation"):
    """Modal table of a linear system.

    Parameters
    ----------
    sys_or_A : control.StateSpace or ndarray
    states : list of str, optional
        State names (taken from the StateSpace if omitted).

    Returns
    -------
    pandas.DataFrame
        One row per eigenvalue with ``imag >= 0`` (conjugate pairs listed once, real roots each):
        ``name`` (short period / elastic i / actuator ... from the dominant participation group;
        a split real short-period pair gives two rows named "short period"), ``real``, ``imag``,
        ``wn`` (rad/s), ``zeta``, ``period`` (s, 2 pi / imag, inf for real roots),
        ``time_constant`` (s, -1/real), ``participation`` (dict group -> share).
    """
    if hasattr(sys_or_A, "A"):
        A = np.asarray(sys_or_A.A, dtype=float)
        states = list(sys_or_A.state_labels) if states is None else states
    else:
        A = np.asarray(sys_or_A, dtype=float)
        states = states or [f"x{i}" for i in range(A.shape[0])]
    w, V = np.linalg.eig(A)
    P = _participation(A, w, V)
    grp = mode_groups(states)
    gnames = list(dict.fromkeys(grp[s] for s in states))
    share = np.array([[sum(P[i, k] for i, s in enumerate(states) if grp[s] == g) for k in range(len(w))]
                      for g in gnames])
    names = _assign_names(w, share, gnames, [sum(1 for s in states if grp[s] == g) for g in gnames])
    rows = []
    for k in np.argsort(np.abs(w)):
        if w[k].imag < -1e-12 * max(1.0, abs(w[k])):
            continue
        lam = w[k]
        wn = abs(lam)
        rows.append({
            "name": names[k],
            "real": float(lam.real),
            "imag": float(abs(lam.imag)) if abs(lam.imag) > 1e-12 * max(1, wn) else 0.0,
            "wn": float(wn),
            "zeta": float(-lam.real / wn) if wn > 0 else float("nan"),
            "period": float(2 * math.pi / abs(lam.imag)) if abs(lam.imag) > 1e-12 * max(1, wn) else float("inf"),
            "time_constant": float(-1.0 / lam.real) if lam.real != 0 else float("inf"),
            "participation": {g: float(share[j, k]) for j, g in enumerate(gnames)},
        })
    return pd.DataFrame(rows)


def _assign_names(w, share, gnames, counts):
    """Give each eigenvalue the name of a mode group.

    Groups with two states (a second-order mode) take exactly two eigenvalues (a conjugate pair or
    two real roots) by an optimal assignment on participation, so every group is represented once
    and names do not depend on round-off when participations are close.
    """
    from scipy.optimize import linear_sum_assignment

    n = len(w)
    # capacity: number of states per group (2 for second-order modes, 1 for actuators ...)
    slots = [g for g, c in zip(range(len(gnames)), counts) for _ in range(c)]
    if len(slots) != n:
        return [gnames[int(np.argmax(share[:, k]))] for k in range(n)]
    cost = -np.array([[share[g, k] for k in range(n)] for g in slots])
    r, c = linear_sum_assignment(cost)
    names = [""] * n
    for ri, ci in zip(r, c):
        names[ci] = gnames[slots[ri]]
    return names


def _mac(U, V):
    """Modal assurance criterion between columns of U and V (complex)."""
    num = np.abs(U.conj().T @ V) ** 2
    den = np.outer(np.sum(np.abs(U) ** 2, axis=0), np.sum(np.abs(V) ** 2, axis=0))
    return num / np.maximum(den, 1e-300)


class ModeTracker:
    """Keep eigenvalue labels consistent along a branch by eigenvector correlation (MAC).

    The first point is labelled by participation (:func:`modes`); each next point's eigenvectors
    are matched to the previous ones by an optimal assignment on 1 - MAC (plus a small
    eigenvalue-distance term), so labels follow the modes through crossings.
    """

    def __init__(self, states):
        self.states = list(states)
        self.prev_V = None
        self.prev_w = None
        self.labels = None

    def update(self, A):
        from scipy.optimize import linear_sum_assignment

        w, V = np.linalg.eig(np.asarray(A, dtype=float))
        V = V / np.linalg.norm(V, axis=0, keepdims=True)
        if self.prev_V is None:
            P = _participation(A, w, V)
            grp = mode_groups(self.states)
            gnames = list(dict.fromkeys(grp[s] for s in self.states))
            share = np.array([[sum(P[i, k] for i, s in enumerate(self.states) if grp[s] == g)
                               for k in range(len(w))] for g in gnames])
            labels = _assign_names(w, share, gnames, [sum(1 for s in self.states if grp[s] == g) for g in gnames])
        else:
            scale = max(1.0, float(np.max(np.abs(self.prev_w))))
            cost = (1.0 - _mac(self.prev_V, V)) + 0.1 * np.abs(self.prev_w[:, None] - w[None, :]) / scale
            r, c = linear_sum_assignment(cost)
            labels = [None] * len(w)
            for ri, ci in zip(r, c):
                labels[ci] = self.labels[ri]
            # reorder so column k of this point continues column k of the previous one
            order = np.empty(len(w), dtype=int)
            order[r] = c
            w, V, labels = w[order], V[:, order], [labels[i] for i in order]
        self.prev_V, self.prev_w, self.labels = V, w, labels
        return w, labels


def eigenvalue_migration(ac, alpha_deg=None, *, trims=None, A_list=None, cp=None, states=None):
    """Eigenvalues along a branch of trims, with consistent mode labels (Fig. 7).

    Parameters
    ----------
    ac : Aircraft, optional
        Model to trim along ``alpha_deg`` (deg) when ``trims``/``A_list`` are not given.
    alpha_deg : array_like, optional
    trims : list of TrimPoint, optional
    A_list : sequence of ndarray, optional
        State matrices along the branch (e.g. of a closed loop); with ``states`` and ``cp``.
    cp : array_like, optional
        Continuation-parameter value of each point (default: alpha, deg).

    Returns
    -------
    pandas.DataFrame
        Long format: ``index``, ``cp``, ``mode``, ``branch`` (column index followed continuously),
        ``real``, ``imag``.
    """
    from .trim import trim_sweep

    if A_list is None:
        if trims is None:
            if ac is None or alpha_deg is None:
                raise InputError("eigenvalue_migration needs (ac, alpha_deg), trims, or A_list")
            sw = trim_sweep(ac, np.asarray(alpha_deg, dtype=float))
            A_all, _ = ac.jacobian(sw.x.T, sw.u.T)
            cp = sw.alpha_deg if cp is None else cp
        else:
            A_all = [ac.jacobian(t.x, t.u)[0] for t in trims]
            cp = [t.alpha_deg for t in trims] if cp is None else cp
        states = ac.states
    else:
        A_all = A_list
        if states is None:
            raise InputError("eigenvalue_migration with A_list needs state names")
        if cp is None:
            cp = np.arange(len(A_all))
    tr = ModeTracker(states)
    rows = []
    for i, A in enumerate(A_all):
        w, labels = tr.update(A)
        for k, (lam, lab) in enumerate(zip(w, labels)):
            rows.append({"index": i, "cp": float(cp[i]), "mode": lab, "branch": k,
                         "real": float(lam.real), "imag": float(lam.imag)})
    return pd.DataFrame(rows)


def frequency_grid(A, w_min=0.01, w_max=None, n=400, refine=60):
    """Log grid plus dense points around each lightly damped mode.

    A plain log grid misses the peaks of zeta = 0.02 modes (half-power bandwidth 2 zeta w_n);
    around each complex eigenvalue with zeta < 0.3 we add ``refine`` points spanning
    w_d +- 8 zeta w_n, clustered at the peak.
    """
    w = np.linalg.eigvals(np.asarray(A, dtype=float))
    wn = np.abs(w)
    if w_max is None:
        w_max = max(100.0, 5 * float(np.max(wn)) if wn.size else 100.0)
    grid = [np.logspace(math.log10(w_min), math.log10(w_max), n)]
    for lam in w:
        if lam.imag <= 0:
            continue
        wn_k = abs(lam)
        z = -lam.real / wn_k
        if z < 0.3:
            half = max(8 * abs(z) * wn_k, 1e-3 * wn_k)
            t = np.sinh(np.linspace(-3, 3, refine)) / np.sinh(3)
            grid.append(np.clip(lam.imag + half * t, w_min, w_max))
    g = np.unique(np.concatenate(grid))
    return g[(g >= w_min) & (g <= w_max)]


@dataclass
class BodeResult:
    """Frequency response of one input/output pair.

    Attributes
    ----------
    omega : ndarray, rad/s
    mag : ndarray, absolute (output units per input unit; rad/s per rad = deg/s per deg for q/delta)
    mag_db : ndarray, dB
    phase_deg : ndarray, unwrapped, deg
    label : str
    """

    omega: np.ndarray
    mag: np.ndarray
    mag_db: np.ndarray
    phase_deg: np.ndarray
    label: str

    def to_frame(self):
        return pd.DataFrame({"omega_radps": self.omega, "mag": self.mag, "mag_db": self.mag_db,
                             "phase_deg": self.phase_deg})


def bode(sys, input="delta_sht", output="q", omega=None, label=None):
    """Bode data of one channel of a named StateSpace, on a peak-resolving grid.

    Parameters
    ----------
    sys : control.StateSpace
    input, output : str
        Signal names (e.g. ``"delta_sht"``, ``"q"``).
    omega : array_like, optional
        Frequencies, rad/s (default :func:`frequency_grid`).

    Returns
    -------
    BodeResult
    """
    import control

    if input not in sys.input_labels:
        raise InputError(f"unknown input {input!r}; choose one of {', '.join(sys.input_labels)}")
    if output not in sys.output_labels:
        raise InputError(f"unknown output {output!r}; choose one of {', '.join(sys.output_labels)}")
    i = sys.input_labels.index(input)
    o = sys.output_labels.index(output)
    siso = control.ss(sys.A, sys.B[:, [i]], sys.C[[o], :], sys.D[[o]][:, [i]])
    if omega is None:
        omega = frequency_grid(sys.A)
    omega = np.asarray(omega, dtype=float)
    resp = control.frequency_response(siso, omega)
    H = np.asarray(resp.complex).reshape(-1)
    mag = np.abs(H)
    phase = np.degrees(np.unwrap(np.angle(H)))
    return BodeResult(omega, mag, 20 * np.log10(np.maximum(mag, 1e-300)), phase, label or sys.name)


def root_locus(sys, input, output, gains, *, sort=True):
    """Closed-loop eigenvalues of the scalar loop ``u_input = -k * y_output`` over a gain grid.

    Computed as eigenvalues of ``A - k b c^T`` for each gain (batched), not as polynomial roots,
    so it stays accurate for high-order, lightly damped systems. Branches are ordered
    continuously from gain to gain by optimal matching.

    Parameters
    ----------
    sys : control.StateSpace
    input, output : str
    gains : array_like
        Feedback gains (output units per input unit).

    Returns
    -------
    gains : ndarray (g,)
    roots : ndarray (g, n) complex
    """
    from scipy.optimize import linear_sum_assignment

    i = list(sys.input_labels).index(input)
    o = list(sys.output_labels).index(output)
    A = np.asarray(sys.A)
    b = np.asarray(sys.B)[:, i]
    c = np.asarray(sys.C)[o, :]
    d = float(np.asarray(sys.D)[o, i])
    if d != 0:
        raise InputError("root_locus needs a strictly proper channel (D = 0)")
    k = np.asarray(gains, dtype=float)
    Acl = A[None] - k[:, None, None] * np.outer(b, c)[None]
    roots = np.linalg.eigvals(Acl)
    if sort:
        for j in range(1, len(k)):
            cost = np.abs(roots[j - 1][:, None] - roots[j][None, :])
            r, cc = linear_sum_assignment(cost)
            roots[j] = roots[j][cc[np.argsort(r)]]
    return k, roots
