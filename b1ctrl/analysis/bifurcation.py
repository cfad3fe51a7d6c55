"""Aircraft front end of the generic continuation engine (:mod:`b1ctrl.continuation`).

Builds ``f(x, p)`` for the open loop (p = delta_sht, rad) or a closed loop (p = alpha_com, rad),
runs equilibrium continuation with LP/HB/BP detection, optionally periodic branches from every
Hopf point with period-doubling switching, and converts everything to the paper's units and to
the JSON layout of ``b1ctrl bifurcate``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from b1ctrl import continuation as cn
from b1ctrl.errors import InputError, finite_number, float_or_none

__all__ = ["Problem", "BifurcationStudy", "system_problem", "open_loop_problem", "closed_loop_problem", "run_bifurcation",
           "window_events", "largest_p2_in_window"]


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
    alpha_window_deg: tuple = (-10.0, 20.0)  # replaced by the model's validity window by the builders
    system: object = None  # the ParametrizedSystem behind f (simulation probes need it)


def system_problem(system, x0, p0_deg, p_range_deg, *, label="", alpha_window_deg=None):
    """Continuation problem of any one-parameter model (:class:`~b1ctrl.linear.ParametrizedSystem`).

    Parameters
    ----------
    system : ParametrizedSystem
        :class:`~b1ctrl.aircraft.OpenLoop` or :class:`~b1ctrl.laws.ClosedLoop`.
    x0 : array_like
        Equilibrium at ``p0_deg`` (SI).
    p0_deg : float
        Start value of the parameter, deg.
    p_range_deg : (float, float)
        Parameter window, deg.
    label : str
        Name of the model in tables and plots (default: the system's name).
    alpha_window_deg : (float, float), optional
        Alpha validity window used to flag points, deg (default: the aircraft's, from its data).

    Returns
    -------
    Problem
    """
    window = tuple(system.aircraft.alpha_valid_deg) if alpha_window_deg is None else tuple(alpha_window_deg)
    # rhs/jacobian accept (n, k) state blocks: the same callables serve point-wise and vectorized use
    return Problem(system.rhs, system.jacobian, system.dfdp, np.asarray(x0, dtype=float), math.radians(p0_deg),
                   math.radians(p_range_deg[0]), math.radians(p_range_deg[1]), list(system.states), system.cp_name,
                   label or getattr(system, "name", ""), system.rhs, system.jacobian, window, system)


def open_loop_problem(ac, *, cp="delta_sht", delta_cv_deg=0.0, alpha_window_deg=None, margin_deg=1.0):
    """Unaugmented aircraft with delta_sht as continuation parameter (Sec. IV).

    The parameter window covers every delta_sht met on the trim branch for alpha in the
    window (found on a vectorized trim sweep) plus a margin; the branch starts at the lower
    alpha end.

    Parameters
    ----------
    ac : Aircraft
        The model.
    cp : {"delta_sht"}
        Continuation parameter (the open loop has only delta_sht).
    delta_cv_deg : float
        Control-vane deflection, deg.
    alpha_window_deg : (float, float), optional
        Alpha window whose trims the delta_sht window must cover, deg (default: the aircraft's
        validity window, from its data files).
    margin_deg : float
        Margin added to both ends of the delta_sht window, deg.
    """
    from b1ctrl.aircraft import OpenLoop
    from b1ctrl.aircraft.trim import trim_sweep

    if cp != "delta_sht":
        raise InputError(f"open-loop continuation parameter must be delta_sht, got {cp!r} (alpha_com needs --law)")
    alpha_window_deg = tuple(ac.alpha_valid_deg) if alpha_window_deg is None else tuple(alpha_window_deg)
    sw = trim_sweep(ac, np.linspace(alpha_window_deg[0], alpha_window_deg[1], 301), delta_cv_deg=delta_cv_deg)
    lo, hi = sw.delta_sht_deg.min() - margin_deg, sw.delta_sht_deg.max() + margin_deg
    return system_problem(OpenLoop(ac, delta_cv_deg), sw.x[0], math.degrees(sw.u[0, 0]), (lo, hi), label=ac.config,
                          alpha_window_deg=alpha_window_deg)


def closed_loop_problem(cl, *, cp_range_deg=None, start_deg=None, label=""):
    """Closed loop (aircraft + control law) with alpha_com as continuation parameter (Sec. V).

    Parameters
    ----------
    cl : ClosedLoop
        Aircraft + control law (:func:`b1ctrl.laws.closed_loop`).
    cp_range_deg : (float, float), optional
        alpha_com window, deg (default: the aircraft's alpha validity window, from its data files).
    start_deg : float, optional
        alpha_com of the first trim, deg (default: the window's lower end).
    label : str
        Name of the model in tables and plots.
    """
    cp_range_deg = tuple(cl.aircraft.alpha_valid_deg) if cp_range_deg is None else tuple(cp_range_deg)
    a0 = cp_range_deg[0] if start_deg is None else start_deg
    return system_problem(cl, cl.trim(a0).x, a0, cp_range_deg, label=label)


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
                "q_degps": math.degrees(x[1]), "period_s": float_or_none(r.get("period")), "l1": float_or_none(r.get("l1")),
                "residual": float_or_none(r.get("residual")), "branch": "equilibrium",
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
                    "period_s": float_or_none(r.get("period")), "l1": None, "residual": float_or_none(r.get("residual")),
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


def lco_probe(prob: Problem, alpha_com_deg, kick_deg, t_s=300.0):
    """One period of the cycle a closed loop settles on from its trim plus an alpha kick, or None.

    Continuation from Hopf points finds only the periodic families attached to them; a large
    cycle on an isola (issue 11: the large LCO of the candidate tables) is reached by simulating
    from a large perturbation and continuing the settled orbit (Fig. 20's experiment).

    Parameters
    ----------
    prob : Problem
        A closed-loop problem (:func:`closed_loop_problem`).
    alpha_com_deg : float
        Command, deg, inside the problem's window.
    kick_deg : float
        Alpha added to the trim at t = 0, deg (|kick| <= 30).
    t_s : float
        Simulated time, s (the last 30 % decides).

    Returns
    -------
    ((t, X), float, str) or (None, None, str)
        One period (``t`` from 0, ``X`` (N, n) SI), the command in rad, and a one-line verdict.
    """
    from b1ctrl.analysis.efficiency import envelope_trend
    from b1ctrl.analysis.simulation import lco_from_history, simulate

    sysm = prob.system
    if sysm is None or prob.cp_name != "alpha_com" or not hasattr(sysm, "trim"):
        raise InputError("LCO probes need a closed-loop problem (a law): they simulate alpha_com commands")
    a = finite_number("probe alpha_com_deg", alpha_com_deg)
    k = finite_number("probe kick_deg", kick_deg)
    lo, hi = math.degrees(prob.p_min), math.degrees(prob.p_max)
    if not (lo <= a <= hi):
        raise InputError(f"LCO probe at alpha_com = {a:g} deg lies outside the window {lo:g}..{hi:g} deg")
    if abs(k) > 30.0:
        raise InputError(f"LCO probe kick {k:g} deg: at most 30 deg in magnitude")
    x0 = np.array(sysm.trim(a).x, dtype=float)
    x0[0] += math.radians(k)
    r = simulate(sysm, alpha_com_deg=a, t_end=float(t_s), x0=x0)
    if r.status != 0:
        return None, None, f"probe {a:g} deg, kick {k:g} deg: {r.message}"
    t, al = r.t, r.x[0]
    tr = envelope_trend(t, np.degrees(al), t_min=0.7 * t_s)
    if tr["verdict"] != "steady":
        return None, None, f"probe {a:g} deg, kick {k:g} deg: no settled cycle ({tr['verdict']})"
    lc = lco_from_history(t, al, t_min=0.7 * t_s)
    mean = 0.5 * (lc["max"] + lc["min"])
    up = np.flatnonzero((al[:-1] < mean) & (al[1:] >= mean))
    if up.size < 2 or not math.isfinite(lc["period"]):
        return None, None, f"probe {a:g} deg, kick {k:g} deg: no settled cycle (too few crossings)"
    i0, i1 = int(up[-2]), int(up[-1]) + 1
    t1 = t[i0:i1 + 1] - t[i0]
    X1 = r.x[:, i0:i1 + 1].T
    return (t1, X1), math.radians(a), (f"probe {a:g} deg, kick {k:g} deg: cycle of period {lc['period']:.4g} s, "
                                       f"alpha {math.degrees(lc['min']):.2f}..{math.degrees(lc['max']):.2f} deg")


#: Band of the parameter (rad, 0.0057 deg) within which a periodic branch whose period grows by half
#: is taken to end at a homoclinic orbit. C2+SCAS-C0's period-2 families end so at alpha_com 16.894 deg:
#: past the band their folds (one per extra turn, 40 of them up to the period limit) lie within
#: 3.5e-4 deg of each other, which is the collocation mesh's resolution of the homoclinic orbit.
HOMOCLINIC_TOL = 1e-4


def run_bifurcation(prob: Problem, *, periodic=False, pd_depth=1, ntst=40, ncol=4, max_points_po=200,
                    ds_max=None, period_max=200.0, po_p_window_deg=None, progress=None, lco_probes=(),
                    probe_t_s=300.0, homoclinic_tol=HOMOCLINIC_TOL):
    """Bifurcation diagram of an aircraft problem: equilibria, periodic branches from every HB, PD switching.

    Parameters
    ----------
    prob : Problem
        From :func:`open_loop_problem` or :func:`closed_loop_problem`.
    periodic : bool
        Continue periodic orbits from every Hopf point found.
    pd_depth : int
        Levels of period-doubling branch switching (0: none).
    ntst, ncol : int
        Collocation mesh intervals and points per interval of the periodic branches.
    max_points_po : int
        Maximum number of orbits per periodic branch.
    ds_max : float, optional
        Largest equilibrium step: pseudo-arclength in (x, p), the states in their SI units and the
        parameter in rad. Default 10 % of the parameter window. The states (the modal coordinates
        above all) move 10-40 times faster than the parameter along these branches, so on the
        shipped data a step moves the parameter by 0.07-0.4 deg (median over a branch) and by at
        most 1.5 deg; the step control shortens it at folds.
    period_max : float
        Periodic branches stop beyond this period, s.
    homoclinic_tol : float or None
        Periodic branches end at a homoclinic orbit where their period grows by half while the
        parameter stays within ``homoclinic_tol`` rad (:data:`HOMOCLINIC_TOL`; None: only
        ``period_max`` ends them).
    po_p_window_deg : (float, float), optional
        Parameter window for periodic branches, deg (default: the equilibrium window).
    progress : callable, optional
        Called with one-line progress messages.
    lco_probes : sequence of (float, float)
        ``(alpha_com_deg, kick_deg)``: simulate from the trim plus the alpha kick and continue the
        settled cycle (:func:`lco_probe`; closed loops, with ``periodic``), e.g. to find isolas.
    probe_t_s : float
        Simulated time of each probe, s.

    Returns
    -------
    BifurcationStudy
    """
    window = None if po_p_window_deg is None else tuple(map(math.radians, po_p_window_deg))
    say = progress or (lambda msg: None)
    starts = []
    for a, k in lco_probes:
        orbit, p_start, verdict = lco_probe(prob, a, k, probe_t_s)
        say(verdict)
        if orbit is not None:
            starts.append((f"LCO from probe at {a:g} deg", orbit, p_start))
    p_span = max(prob.p_max - prob.p_min, 0.1)
    d = cn.diagram(prob.f, prob.x0, prob.p0, p_min=prob.p_min, p_max=prob.p_max, jac=prob.jac, dfdp=prob.dfdp,
                   f_vec=prob.f_vec, jac_vec=prob.jac_vec, state_names=prob.states, ds=0.002 * p_span,
                   ds_max=ds_max or 0.1 * p_span, periodic=periodic, pd_depth=pd_depth, ntst=ntst, ncol=ncol,
                   max_points_po=max_points_po, period_max=period_max, po_p_window=window, progress=progress,
                   orbit_starts=starts if periodic else (), homoclinic_tol=homoclinic_tol)
    return BifurcationStudy(prob, d.equilibrium, d.periodic, d.seconds)


def window_events(lo_deg, hi_deg, label="alpha_com"):
    """Events of a two-parameter curve at the edges of a window of its first parameter.

    Parameters
    ----------
    lo_deg, hi_deg : float
        Window of ``p1``, deg (e.g. the data's validity window of alpha_com).
    label : str
        Prefix of the event labels (``{label}_window_min`` / ``_max``).

    Returns
    -------
    list of dict
        For ``events=`` of :func:`b1ctrl.continuation.hopf_curve` (``p = (p1, p2)``, rad).
    """
    lo, hi = math.radians(lo_deg), math.radians(hi_deg)
    return [{"label": f"{label}_window_min", "fun": lambda x, p: p[0] - lo, "terminal": False},
            {"label": f"{label}_window_max", "fun": lambda x, p: p[0] - hi, "terminal": False}]


def largest_p2_in_window(curve, lo_deg, hi_deg, label="alpha_com"):
    """Largest ``p2`` of a two-parameter curve over a window of ``p1``, from located points.

    A maximum over a closed window lies at an interior extremum of ``p2`` (a ``P2MAX`` row,
    ``detect=("P2EXT",)``), at a window edge (the :func:`window_events` rows) or at an end of the
    curve (a point of the branch, exact where a range stopped it); the largest of these inside
    the window is returned, with where it was found. The sampled maximum over the curve's points
    is a lower bound and a fallback.

    Parameters
    ----------
    curve : TwoParameterCurve
        From :func:`b1ctrl.continuation.hopf_curve` (or ``fold_curve``).
    lo_deg, hi_deg : float
        Window of ``p1``, deg.
    label : str
        As in :func:`window_events`.

    Returns
    -------
    (float, str)
        ``p2`` (NaN if the curve has no point inside the window) and ``'P2MAX'``, an event label
        or ``'sampled'``.
    """
    lo, hi = math.radians(lo_deg), math.radians(hi_deg)
    pts = curve.points
    inside = pts[(pts["p1"] >= lo - 1e-12) & (pts["p1"] <= hi + 1e-12)]
    best, where = (float(inside["p2"].max()), "sampled") if len(inside) else (math.nan, "sampled")
    sp = curve.special
    if len(sp):
        ok = sp["type"].isin(["P2MAX", f"{label}_window_min", f"{label}_window_max"])
        ok &= (sp["p1"] >= lo - 1e-9) & (sp["p1"] <= hi + 1e-9)
        for _, row in sp[ok].iterrows():
            if not (float(row["p2"]) <= best):     # also replaces a NaN
                best, where = float(row["p2"]), str(row["type"])
    return best, where
