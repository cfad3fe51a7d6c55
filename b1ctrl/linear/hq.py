"""Short-period handling qualities along alpha_com: mode identification and MIL-F-8785C levels.

**Which eigenvalues are the short period.** On a flexible closed loop the rigid-body pair couples with
the first elastic mode and with the controller modes (integrator, washout), and participation alone
can name a real controller root "short period" (C2 + SCAS-C1 at alpha_com = 0 deg: the real root at
-1.675 instead of the -1.30 +- 1.74i pair). :func:`track_short_period` therefore

1. lists the candidates at every point: each complex-conjugate pair and each pair of real roots (a
   short period that has split on the real axis, Fig. 7);
2. *anchors* at the point where one complex pair has the largest participation share in
   ``alpha, q`` (the least ambiguous point of the sweep);
3. follows that pair point by point in both directions by the similarity of its 2-D invariant
   subspace (MAC generalised to a pair: mean squared cosine of the principal angles between the real
   bases ``[Re v, Im v]`` or ``[v1, v2]``), so a mode is never swapped for an elastic or controller
   mode where eigenvalues come close.

A real pair is taken only when the tracked pair splits on the real axis (then ``wn = sqrt(l1 l2)``,
``zeta = -(l1 + l2) / (2 wn) >= 1``, the equivalent over-damped second-order system).

**Criteria** (MIL-F-8785C, 3.2.2.1.1 Fig. 1-3 and 3.2.2.1.2 Table IV), by flight-phase Category and
aircraft Class (the B-1 is Class III, large heavy aircraft):

=========  ========================  =======================  ==============================
Category   zeta_sp L1 / L2 / L3       CAP L1 / L2 (g^-1 s^-2)  wn_sp floor L1 / L2 (rad/s)
=========  ========================  =======================  ==============================
A          0.35-1.30 / 0.25-2.0 / .15  0.28-3.6 / 0.16-10     1.0 / 0.6
B          0.30-2.0 / 0.20-2.0 / .15   0.085-3.6 / 0.038-10   none
C          0.35-1.30 / 0.25-2.0 / .15  0.16-3.6 / 0.096-10    Class I, II-C, IV 0.87 / 0.6; II-L, III 0.7 / 0.4
=========  ========================  =======================  ==============================

``CAP = wn_sp^2 / (n/alpha)``; ``n/alpha`` is the quasi-static normal-load factor per radian,
``-(V/g) d(alpha_dot)/d(alpha)`` with the elastic states residualised (static aeroelastic
correction: ``A_rr - A_re A_ee^-1 A_er``). A criterion outside its Level-2 bounds gives Level 3 if
``zeta_sp >= 0.15``; Level 4 means worse than Level 3 (``zeta_sp < 0.15`` or an unstable short
period). The level of a point is the worst criterion level; the *limiting criterion* is that
criterion (among equals, the one closest to its boundary on a log scale). MIL-STD-1797A is not
implemented.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd

from b1ctrl.errors import InputError
from b1ctrl.linear.modal import _participation

__all__ = ["CATEGORIES", "CLASSES", "track_short_period", "n_alpha", "sp_levels", "hq_table"]

G0 = 9.80665
CATEGORIES = ("A", "B", "C")
CLASSES = ("I", "II-C", "II-L", "III", "IV")
_RIGID = ("alpha", "q")

#: zeta limits per category: ((L1 lo, L1 hi), (L2 lo, L2 hi), L3 lo)
_ZETA = {"A": ((0.35, 1.30), (0.25, 2.0), 0.15), "B": ((0.30, 2.0), (0.20, 2.0), 0.15),
         "C": ((0.35, 1.30), (0.25, 2.0), 0.15)}
#: CAP limits per category: ((L1 lo, L1 hi), (L2 lo, L2 hi))
_CAP = {"A": ((0.28, 3.6), (0.16, 10.0)), "B": ((0.085, 3.6), (0.038, 10.0)), "C": ((0.16, 3.6), (0.096, 10.0))}


def _wn_floor(category, aircraft_class):
    if category == "A":
        return 1.0, 0.6
    if category == "C":
        return (0.7, 0.4) if aircraft_class in ("II-L", "III") else (0.87, 0.6)
    return 0.0, 0.0


def _real_basis(V):
    """Orthonormal real basis of the invariant subspace spanned by the columns of V."""
    M = np.hstack([V.real, V.imag]) if np.iscomplexobj(V) else V
    U, s, _ = np.linalg.svd(M, full_matrices=False)
    return U[:, s > 1e-10 * max(s[0], 1e-300)][:, :2]


def _similarity(Q1, Q2):
    s = np.linalg.svd(Q1.T @ Q2, compute_uv=False)
    return float(np.mean(np.clip(s, 0.0, 1.0) ** 2))


def _candidates(A, states):
    """Candidate pairs at one point: (eigenvalue pair, real subspace basis, rigid participation share)."""
    w, V = np.linalg.eig(np.asarray(A, dtype=float))
    P = _participation(A, w, V)
    rig = [i for i, s in enumerate(states) if s in _RIGID]
    share = P[rig].sum(axis=0)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(w))))
    out = []
    cplx = [k for k in range(len(w)) if w[k].imag > tol]
    real = [k for k in range(len(w)) if abs(w[k].imag) <= tol]
    for k in cplx:
        out.append((np.array([w[k], np.conj(w[k])]), _real_basis(V[:, [k]]), float(share[k]), "complex"))
    for i, j in itertools.combinations(real, 2):
        out.append((np.array([w[i].real, w[j].real], dtype=complex), _real_basis(V[:, [i, j]].real),
                    0.5 * float(share[i] + share[j]), "real pair"))
    return out


def track_short_period(A_list, states):
    """Short-period eigenvalue pair at every point of a sweep, by participation anchor + subspace MAC.

    Parameters
    ----------
    A_list : sequence of ndarray (n, n)
        State matrices along the sweep (ordered, e.g. by alpha_com), SI.
    states : list of str
        State names (must contain ``alpha`` and ``q``).

    Returns
    -------
    pandas.DataFrame
        One row per point: ``sp_real``, ``sp_imag`` (>= 0; for a real pair ``sp_real2`` is the second
        root), ``sp_wn_radps``, ``sp_zeta``, ``sp_kind`` ("complex" | "real pair"),
        ``sp_rigid_share`` (participation of alpha, q), ``sp_mac`` (subspace similarity with the
        previous point toward the anchor; 1 at the anchor), ``anchor`` (bool).
    """
    states = list(states)
    if not all(s in states for s in _RIGID):
        raise InputError(f"short-period tracking needs states alpha and q, got {states}")
    cands = [_candidates(A, states) for A in A_list]
    if not cands:
        return pd.DataFrame()
    best = [max((c for c in cs if c[3] == "complex"), key=lambda c: c[2], default=None) for cs in cands]
    scores = [b[2] if b is not None else -1.0 for b in best]
    i0 = int(np.argmax(scores))
    if best[i0] is None:
        raise InputError("no complex eigenvalue pair anywhere along the sweep: no short-period oscillation")
    chosen = [None] * len(cands)
    mac = [1.0] * len(cands)
    chosen[i0] = best[i0]
    for step in (1, -1):
        prev = best[i0]
        i = i0 + step
        while 0 <= i < len(cands):
            sims = [_similarity(prev[1], c[1]) if c[1].shape[1] == 2 else -1.0 for c in cands[i]]
            k = int(np.argmax(sims))
            chosen[i], mac[i], prev = cands[i][k], sims[k], cands[i][k]
            i += step
    rows = []
    for i, (lam, _, share, kind) in enumerate(chosen):
        if kind == "complex":
            lam0 = lam[0]
            wn = abs(lam0)
            rows.append({"sp_real": float(lam0.real), "sp_imag": float(abs(lam0.imag)), "sp_real2": float(lam0.real),
                         "sp_wn_radps": wn, "sp_zeta": float(-lam0.real / wn)})
        else:
            l1, l2 = sorted(lam.real)
            prod = l1 * l2
            wn = math.sqrt(prod) if prod > 0 else math.nan
            rows.append({"sp_real": float(l2), "sp_imag": 0.0, "sp_real2": float(l1), "sp_wn_radps": wn,
                         "sp_zeta": float(-(l1 + l2) / (2 * wn)) if prod > 0 else math.nan})
        rows[-1].update(sp_kind=kind, sp_rigid_share=share, sp_mac=mac[i], anchor=i == i0)
    return pd.DataFrame(rows)


def n_alpha(ac, x, u):
    """Quasi-static normal load factor per unit angle of attack, g/rad, at a trim.

    Parameters
    ----------
    ac : Aircraft
        The flown configuration.
    x : array_like
        Aircraft state (SI, ``ac.states`` order).
    u : array_like
        Inputs ``[delta_sht, delta_cv]``, rad.

    Returns
    -------
    float
        ``-(V/g) * d(alpha_dot)/d(alpha)`` with the elastic states residualised (static
        aeroelastic deformation follows alpha), g per rad.
    """
    A, _ = ac.jacobian(np.asarray(x, dtype=float), np.asarray(u, dtype=float))
    A = np.asarray(A)
    A = A[0] if A.ndim == 3 else A
    r = [0, 1]
    e = list(range(2, A.shape[0]))
    Ares = A[np.ix_(r, r)]
    if e:
        Ares = Ares - A[np.ix_(r, e)] @ np.linalg.solve(A[np.ix_(e, e)], A[np.ix_(e, r)])
    return float(-Ares[0, 0] * ac.V / G0)


def _band_level(v, l1, l2, floor3=None):
    """Level of a value against Level-1 and Level-2 intervals (3 beyond), and its log margin."""
    def margin(lo, hi):
        return min(math.log(v / lo), math.log(hi / v)) if v > 0 else -math.inf

    if not math.isfinite(v):
        return 4, -math.inf
    if l1[0] <= v <= l1[1]:
        return 1, margin(*l1)
    if l2[0] <= v <= l2[1]:
        return 2, margin(*l2)
    if floor3 is not None and v < floor3:
        return 4, math.log(v / floor3) if v > 0 else -math.inf
    return 3, margin(*l2)


def sp_levels(zeta, wn_radps, n_alpha_g_per_rad, category: str = "A", aircraft_class: str = "III") -> dict:
    """MIL-F-8785C short-period levels of one point.

    Parameters
    ----------
    zeta : float
        Short-period damping ratio.
    wn_radps : float
        Short-period undamped natural frequency, rad/s.
    n_alpha_g_per_rad : float
        Normal load factor per angle of attack, g/rad.
    category : {"A", "B", "C"}
        Flight-phase category.
    aircraft_class : {"I", "II-C", "II-L", "III", "IV"}
        Aircraft class (B-1: III).

    Returns
    -------
    dict
        ``cap`` (1/(g s^2)), ``level_zeta``, ``level_cap``, ``level_wn``, ``level`` (worst),
        ``limiting_criterion`` ("zeta_sp" | "CAP" | "wn_sp").

    Examples
    --------
    >>> sp_levels(0.70, 2.12, 3.0)["level"]      # Table 4 target, CAP = 1.5
    1
    >>> sp_levels(0.20, 2.12, 3.0)["limiting_criterion"]
    'zeta_sp'
    """
    cat = str(category).upper()
    cls = str(aircraft_class).upper()
    if cat not in CATEGORIES:
        raise InputError(f"unknown flight-phase category {category!r}; choose A, B or C")
    if cls not in CLASSES:
        raise InputError(f"unknown aircraft class {aircraft_class!r}; choose one of {', '.join(CLASSES)}")
    z1, z2, z3 = _ZETA[cat]
    lz, mz = _band_level(float(zeta), z1, z2, floor3=z3)
    if not (math.isfinite(wn_radps) and math.isfinite(n_alpha_g_per_rad) and n_alpha_g_per_rad > 0):
        cap = math.nan
        lc, mc = 4, -math.inf
    else:
        cap = wn_radps ** 2 / n_alpha_g_per_rad
        lc, mc = _band_level(cap, *_CAP[cat])
    f1, f2 = _wn_floor(cat, cls)
    if not math.isfinite(wn_radps):
        lw, mw = 4, -math.inf
    elif f1 == 0.0:
        lw, mw = 1, math.inf
    elif wn_radps >= f1:
        lw, mw = 1, math.log(wn_radps / f1)
    elif wn_radps >= f2:
        lw, mw = 2, math.log(wn_radps / f2)
    else:
        lw, mw = 3, math.log(wn_radps / f2)
    # a point whose damping is below Level 3 stays Level 4 whatever the frequency says
    crit = [("zeta_sp", lz, mz), ("CAP", lc, mc), ("wn_sp", lw, mw)]
    worst = max(c[1] for c in crit)
    lim = min((c for c in crit if c[1] == worst), key=lambda c: c[2])
    return {"cap": cap, "level_zeta": lz, "level_cap": lc, "level_wn": lw, "level": worst,
            "limiting_criterion": lim[0]}


def hq_table(cl, alpha_com_deg=None, *, category: str = "A", aircraft_class: str = "III") -> pd.DataFrame:
    """Short-period handling qualities of a closed loop along ``alpha_com``.

    Parameters
    ----------
    cl : ClosedLoop
        Aircraft + SCAS closed loop (:func:`b1ctrl.laws.closed_loop`).
    alpha_com_deg : array_like, optional
        Commanded alpha values, deg, increasing (default -10..20 step 1).
    category : {"A", "B", "C"}
        Flight-phase category (MIL-F-8785C; terrain following at cruise is A).
    aircraft_class : str
        Aircraft class (the B-1 is "III").

    Returns
    -------
    pandas.DataFrame
        Per alpha_com: ``alpha_com_deg``, the :func:`track_short_period` columns,
        ``n_alpha_g_per_rad``, the :func:`sp_levels` columns, ``category``, ``class``.
    """
    if alpha_com_deg is None:  # 1 deg steps over the data's validity window
        lo, hi = cl.aircraft.alpha_valid_deg
        alpha_com_deg = np.arange(lo, hi + 1e-9, 1.0)
    a = np.asarray(alpha_com_deg, dtype=float)
    if a.ndim != 1 or a.size < 1 or not np.all(np.isfinite(a)):
        raise InputError("alpha_com values must be a 1-D array of finite numbers")
    if a.size > 1 and not np.all(np.diff(a) > 0):
        raise InputError("alpha_com values must be strictly increasing (the short period is tracked along them)")
    ac = cl.aircraft
    A_list, na = [], []
    for v in a:
        x = cl.trim(float(v)).x
        A_list.append(cl.jacobian(x, math.radians(float(v))))
        u = np.zeros(len(ac.inputs))
        u[cl.act_in] = x[cl.act_idx]
        na.append(n_alpha(ac, x[:cl.n_plant], u))
    sp = track_short_period(A_list, cl.states)
    rows = []
    for i, v in enumerate(a):
        r = sp.iloc[i].to_dict()
        lv = sp_levels(r["sp_zeta"], r["sp_wn_radps"], na[i], category, aircraft_class)
        rows.append({"alpha_com_deg": float(v), **r, "n_alpha_g_per_rad": na[i], **lv,
                     "category": str(category).upper(), "class": str(aircraft_class).upper()})
    return pd.DataFrame(rows)
