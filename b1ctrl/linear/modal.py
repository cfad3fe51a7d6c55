"""Modal analysis at trims, built on python-control.

* :func:`modes` — modal table (eigenvalue, w_n, zeta, period, mode identity from participation);
* :class:`ModeTracker` / :func:`eigenvalue_migration` — labels kept consistent along a branch of
  trims by eigenvector correlation (MAC), so they do not swap where modes cross (Fig. 7);
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from b1ctrl.errors import InputError

__all__ = ["modes", "mode_groups", "ModeTracker", "eigenvalue_migration"]


def mode_groups(states):
    """Map state names to mode groups: 'rigid', 'elastic i', 'actuator', 'integrator'.

    Parameters
    ----------
    states : list of str
        State names (b1ctrl naming: alpha, q, eta_i, eta_i_dot, actuator and integrator states).
    """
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
    labels : {"participation"}
        How modes are named (dominant participation group).

    Returns
    -------
    pandas.DataFrame
        One row per eigenvalue with ``imag >= 0`` (conjugate pairs listed once, real roots each):
        ``name`` (short period / elastic i / actuator ... from the dominant participation group;
        a split real short-period pair gives two rows named "short period"), ``real``, ``imag``,
        ``wn`` (rad/s), ``zeta``, ``period`` (s, 2 pi / imag, inf for real roots),
        ``time_constant`` (s, -1/real), ``participation`` (dict group -> share).
    """
    try:
        if hasattr(sys_or_A, "A"):
            A = np.asarray(sys_or_A.A, dtype=float)
            states = list(sys_or_A.state_labels) if states is None else states
        else:
            A = np.asarray(sys_or_A, dtype=float)
            states = states or [f"x{i}" for i in range(A.shape[0] if A.ndim else 0)]
    except (TypeError, ValueError):
        raise InputError("modes needs a StateSpace or a square matrix of numbers") from None
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] == 0:
        raise InputError(f"modes needs a square state matrix, got shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise InputError("modes: the state matrix has non-finite entries")
    if len(states) != A.shape[0]:
        raise InputError(f"modes: {len(states)} state names for a {A.shape[0]}-state matrix")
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
    states : list of str, optional
        State names with ``A_list``.

    Returns
    -------
    pandas.DataFrame
        Long format: ``index``, ``cp``, ``mode``, ``branch`` (column index followed continuously),
        ``real``, ``imag``.
    """
    from b1ctrl.aircraft.trim import trim_sweep

    if A_list is None:
        if trims is None:
            if ac is None or alpha_deg is None:
                raise InputError("eigenvalue_migration needs (ac, alpha_deg), trims, or A_list")
            try:
                a = np.asarray(alpha_deg, dtype=float)
            except (TypeError, ValueError):
                raise InputError("eigenvalue_migration alpha_deg must be numbers") from None
            if a.ndim != 1 or not 1 <= a.size <= 100_001 or not np.all(np.isfinite(a)):
                raise InputError(f"eigenvalue_migration alpha_deg must be 1..100001 finite values, got shape {a.shape}")
            sw = trim_sweep(ac, a)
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


