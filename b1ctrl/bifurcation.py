"""Aircraft front end of the generic continuation engine (:mod:`b1ctrl.continuation`).

Builds ``f(x, p)`` for the open loop (p = delta_sht, rad) or a closed loop (p = alpha_com, rad),
runs equilibrium continuation with LP/HB/BP detection, optionally periodic branches from every
Hopf point with period-doubling switching, and converts everything to the paper's units and to
the JSON layout of ``b1ctrl bifurcate``.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from . import continuation as cn
from .errors import InputError

__all__ = ["BifurcationStudy", "open_loop_problem", "closed_loop_problem", "run_bifurcation"]


@dataclass
class Problem:
    """A continuation problem in SI units: ``f(x, p)``, Jacobians, a start and a parameter window."""

    f: object
    jac: object
    dfdp: object
    x0: np.ndarray
    p0: float
    p_min: float
    p_max: float
    states: list
    cp_name: str
    label: str
    f_vec: object = None
    jac_vec: object = None
    alpha_window_deg: tuple = (-10.0, 20.0)


def open_loop_problem(ac, *, cp="delta_sht", delta_cv_deg=0.0, alpha_window_deg=(-10.0, 20.0), margin_deg=1.0):
    """Unaugmented aircraft with delta_sht as continuation parameter (Sec. IV).

    The parameter window covers every delta_sht met on the trim branch for alpha in the
    window (found on a vectorized trim sweep) plus a margin; the branch starts at the lower
    alpha end.
    """
    from .trim import trim_sweep

    if cp != "delta_sht":
        raise InputError(f"open-loop continuation parameter must be delta_sht, got {cp!r} (alpha_com needs --law)")
    cv = math.radians(delta_cv_deg)
    sw = trim_sweep(ac, np.linspace(alpha_window_deg[0], alpha_window_deg[1], 301), delta_cv_deg=delta_cv_deg)

    def f(x, p):
        return ac.rhs(x, np.array([p, cv]))

    def jac(x, p):
        return ac.jacobian(x, np.array([p, cv]))[0]

    def dfdp(x, p):
        return ac.jacobian(x, np.array([p, cv]))[1][:, 0]

    def f_vec(X, p):
        k = X.shape[1]
        return ac.rhs(X, np.vstack([np.full(k, p), np.full(k, cv)]))

    def jac_vec(X, p):
        k = X.shape[1]
        return ac.jacobian(X, np.vstack([np.full(k, p), np.full(k, cv)]))[0]

    lo, hi = sw.delta_sht_deg.min() - margin_deg, sw.delta_sht_deg.max() + margin_deg
    return Problem(f, jac, dfdp, sw.x[0], float(sw.u[0, 0]), math.radians(lo), math.radians(hi), list(ac.states),
                   "delta_sht", ac.config, f_vec, jac_vec, alpha_window_deg)


def closed_loop_problem(cl, *, cp_range_deg=(-10.0, 20.0), start_deg=None, label=""):
    """Closed loop (aircraft + control law) with alpha_com as continuation parameter (Sec. V)."""
    a0 = cp_range_deg[0] if start_deg is None else start_deg
    x0, _res = _cl_trim(cl, a0)

    def f_vec(X, p):
        return cl.rhs(X, p)

    def jac_vec(X, p):
        return cl.jacobian(X, p)

    return Problem(cl.rhs, cl.jacobian, getattr(cl, "dfdp", None), x0, math.radians(a0),
                   math.radians(cp_range_deg[0]), math.radians(cp_range_deg[1]), list(cl.states), "alpha_com",
                   label, f_vec, jac_vec, (-10.0, 20.0))


def _cl_trim(cl, alpha_com_deg):
    r = cl.trim(alpha_com_deg)
    if isinstance(r, tuple):
        return np.asarray(r[0], dtype=float), float(r[1])
    x = getattr(r, "x", r)
    return np.asarray(x, dtype=float), float(getattr(r, "residual", 0.0))


class _BranchView:
    """A periodic branch cut at a given point count (points, special, status, message, orbit)."""

    def __init__(self, po, stop, message):
        self._po = po
        self.points = po.points.iloc[:stop].reset_index(drop=True)
        sp = po.special
        self.special = sp[sp["index"] < stop].reset_index(drop=True) if "index" in sp else sp
        self.status = "reached a Hopf point"
        self.message = message
        self.state_names = getattr(po, "state_names", None)

    def orbit(self, i):
        return self._po.orbit(i)

    def __getattr__(self, name):
        return getattr(self._po, name)


def _cut_at_hopf(po, hb_p, tol_amp=4.0):
    """End a periodic branch where its amplitude collapses again (it has reached a Hopf point).

    The engine follows the branch through a Hopf point and back out along the same orbits; a
    branch from one Hopf that ends at another (an LCO "bubble") is cut at the first point after
    the growth phase whose amplitude is within ``tol_amp`` times the starting amplitude.
    """
    amp = po.points["amplitude"].to_numpy() if "amplitude" in po.points else None
    if amp is None or len(amp) < 4:
        return po, None
    a0 = max(amp[0], 1e-12)
    grown = np.flatnonzero(amp > 10 * tol_amp * a0)
    if not grown.size:
        return po, None
    idx = np.arange(len(amp))
    after = idx > grown[0]
    back = np.flatnonzero(after & (amp < tol_amp * a0))
    # or a local minimum far below the maximum (the branch passed through the Hopf point)
    mins = np.flatnonzero(after[1:-1] & (amp[1:-1] < amp[:-2]) & (amp[1:-1] < amp[2:])
                          & (amp[1:-1] < 0.1 * amp.max())) + 1
    cands = np.concatenate([back, mins])
    if not cands.size:
        return po, None
    stop = int(cands.min()) + 1
    p_end = float(po.points["p"].iloc[stop - 1])
    msg = f"amplitude collapsed at p = {p_end:.8g}: the branch ends on a Hopf point"
    return _BranchView(po, stop, msg), p_end


@dataclass
class BifurcationStudy:
    """Result of :func:`run_bifurcation`: equilibrium branch, periodic branches, timings."""

    problem: Problem
    equilibrium: object
    periodic: list = field(default_factory=list)  # list of (label, PeriodicBranch, parent label)
    seconds: dict = field(default_factory=dict)

    # ---- tables in user units ---------------------------------------------------------------
    def equilibrium_points(self):
        """DataFrame: cp (deg), alpha_deg, q_degps, stable, other states (SI), in_validity."""
        pts = self.equilibrium.points
        df = pts.copy()
        df.insert(0, "cp", np.degrees(pts["p"].to_numpy()))
        df["alpha_deg"] = np.degrees(pts["alpha"].to_numpy())
        df["q_degps"] = np.degrees(pts["q"].to_numpy())
        lo, hi = self.problem.alpha_window_deg
        df["in_validity"] = (df["alpha_deg"] >= lo - 1e-9) & (df["alpha_deg"] <= hi + 1e-9)
        return df

    def special_points(self):
        """List of dicts: type, cp (deg), alpha_deg, q_degps, period_s, l1, residual, branch."""
        out = []
        sp = self.equilibrium.special
        for _, r in sp.iterrows():
            x = np.asarray(r["x"], dtype=float)
            out.append({
                "type": r["type"], "cp": math.degrees(r["p"]), "alpha_deg": math.degrees(x[0]),
                "q_degps": math.degrees(x[1]), "period_s": _num(r.get("period")), "l1": _num(r.get("l1")),
                "residual": _num(r.get("residual")), "branch": "equilibrium",
            })
        for label, po, _parent in self.periodic:
            amp = po.points["amplitude"].to_numpy() if "amplitude" in po.points else None
            for _, r in po.special.iterrows():
                i = int(r["index"]) if "index" in r and not _isnan(r["index"]) else None
                if (amp is not None and i is not None and 0 < i < len(amp) and amp[i] < 4 * amp[0]
                        and _parent == "equilibrium"):
                    continue  # the branch turning through its end Hopf point, not a fold of orbits
                amax = None
                if i is not None and 0 <= i < len(po.points):
                    amax = math.degrees(po.points["max_alpha"].iloc[i])
                out.append({
                    "type": r["type"], "cp": math.degrees(r["p"]), "alpha_deg": amax,
                    "q_degps": (math.degrees(po.points["max_q"].iloc[i]) if i is not None else None),
                    "period_s": _num(r.get("period")), "l1": None, "residual": _num(r.get("residual")),
                    "branch": label,
                })
        return out

    def periodic_points(self, po):
        pts = po.points
        df = pts.drop(columns=[c for c in ("multipliers",) if c in pts.columns]).copy()
        df.insert(0, "cp", np.degrees(pts["p"].to_numpy()))
        df["alpha_deg"] = np.degrees(pts["max_alpha"].to_numpy())
        df["alpha_min_deg"] = np.degrees(pts["min_alpha"].to_numpy())
        df["q_degps"] = np.degrees(pts["max_q"].to_numpy())
        df["period_s"] = pts["period"].to_numpy()
        return df

    def to_json(self):
        eqp = self.equilibrium_points()
        branches = [{
            "kind": "equilibrium", "label": self.problem.label, "status": str(self.equilibrium.status),
            "message": self.equilibrium.message,
            "points": [{"cp": float(r.cp), "alpha_deg": float(r.alpha_deg), "q_degps": float(r.q_degps),
                        "stable": bool(r.stable), "in_validity": bool(r.in_validity)} for r in eqp.itertuples()],
        }]
        for label, po, parent in self.periodic:
            df = self.periodic_points(po)
            branches.append({
                "kind": "periodic", "label": label, "parent": parent, "status": str(po.status), "message": po.message,
                "points": [{"cp": float(r.cp), "alpha_deg": float(r.alpha_deg), "alpha_min_deg": float(r.alpha_min_deg),
                            "q_degps": float(r.q_degps), "period_s": float(r.period_s), "stable": bool(r.stable)}
                           for r in df.itertuples()],
            })
        return {"cp_name": self.problem.cp_name, "model": self.problem.label,
                "special_points": self.special_points(), "branches": branches, "seconds": self.seconds}


def _isnan(v):
    try:
        return v is None or (isinstance(v, float) and math.isnan(v))
    except TypeError:
        return False


def _num(v):
    if v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(f) else f


def run_bifurcation(prob: Problem, *, periodic=False, pd_depth=1, ntst=40, ncol=4, max_points_po=200,
                    ds_max=None, period_max=200.0, po_p_window_deg=None, progress=None):
    """Equilibrium continuation (+ periodic branches from every HB, + PD switching).

    Parameters
    ----------
    prob : Problem
    periodic : bool
        Continue periodic orbits from every Hopf point found.
    pd_depth : int
        Levels of period-doubling branch switching (0: none).
    po_p_window_deg : (float, float), optional
        Parameter window for periodic branches (default: the equilibrium window).

    Returns
    -------
    BifurcationStudy
    """
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    p_span = prob.p_max - prob.p_min
    eq = cn.equilibria(prob.f, prob.x0, prob.p0, p_min=prob.p_min, p_max=prob.p_max, jac=prob.jac, dfdp=prob.dfdp,
                       state_names=prob.states, ds=0.002 * max(p_span, 0.1), ds_max=ds_max or 0.02 * max(p_span, 0.1),
                       max_points=4000)
    study = BifurcationStudy(prob, eq)
    study.seconds["equilibria"] = time.perf_counter() - t0
    say(f"equilibria: {len(eq.points)} points, {len(eq.special)} special points ({eq.status})")
    if not periodic:
        return study
    lo, hi = (prob.p_min, prob.p_max) if po_p_window_deg is None else tuple(map(math.radians, po_p_window_deg))
    t1 = time.perf_counter()
    hbs = eq.special[eq.special["type"] == "HB"]
    reached = []  # Hopf parameters where an earlier periodic branch ended
    for k, (idx, row) in enumerate(hbs.iterrows()):
        label = f"LCO from HB{k + 1}"
        if any(abs(row["p"] - pe) < 1e-4 * max(1.0, abs(pe)) + 1e-6 for pe in reached):
            say(f"{label}: skipped, it is the other end of an LCO branch already computed")
            continue
        try:
            po = cn.periodic(prob.f_vec, eq, row, p_min=lo, p_max=hi, ntst=ntst, ncol=ncol, vectorized=True,
                             jac=prob.jac_vec, max_points=max_points_po, period_max=period_max,
                             state_names=prob.states)
        except cn.ContinuationError as exc:
            say(f"{label}: failed to start ({exc})")
            continue
        po, p_end = _cut_at_hopf(po, row["p"])
        if p_end is not None:
            reached.append(p_end)
        study.periodic.append((label, po, "equilibrium"))
        say(f"{label}: {len(po.points)} orbits, special {list(po.special['type'])} ({po.status})")
        queue = [(label, po, 1)]
        while queue:
            plabel, pbr, depth = queue.pop(0)
            if depth > pd_depth:
                continue
            pds = pbr.special[pbr.special["type"] == "PD"]
            for j, (_, prow) in enumerate(pds.iterrows()):
                lab2 = f"{plabel} / PD{j + 1}"
                try:
                    po2 = cn.periodic(prob.f_vec, pbr, prow, p_min=lo, p_max=hi, ncol=ncol, vectorized=True,
                                      jac=prob.jac_vec, max_points=max_points_po, period_max=2 * period_max,
                                      state_names=prob.states)
                except cn.ContinuationError as exc:
                    say(f"{lab2}: switching failed ({exc})")
                    continue
                study.periodic.append((lab2, po2, plabel))
                say(f"{lab2}: {len(po2.points)} orbits, special {list(po2.special['type'])} ({po2.status})")
                queue.append((lab2, po2, depth + 1))
    study.seconds["periodic"] = time.perf_counter() - t1
    return study
