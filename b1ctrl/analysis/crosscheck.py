"""The linear prediction a classical analysis makes, and what the nonlinear (continuation) analysis adds.

A classical linear analysis trims the aircraft on a grid of operating points, linearizes each trim into
a python-control ``StateSpace`` and watches its eigenvalues: a real eigenvalue through zero predicts a
fold (the trim curve turns back), a complex pair through the imaginary axis a Hopf point. Between grid
points the crossing is located by linear interpolation of the crossing eigenvalue's real part, so the
prediction is only as fine as the grid. Nothing here calls :mod:`b1ctrl.continuation`: the trims come
from the trim solvers (:meth:`Aircraft.trim`, :meth:`ClosedLoop.trim`) and the eigenvalues from the
state-space models, so comparing with the continuation's refined points is a real cross-check of two
independent computations.

What linear analysis cannot tell is listed as "not predicted": whether a Hopf point is super- or
subcritical, the amplitude of the limit cycles, folds of periodic orbits and the bistable window they
bound, period doubling. :func:`crosscheck` puts these beside each point from the continuation results.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from b1ctrl.errors import B1ctrlError, InputError

__all__ = ["CP_NAMES", "DEFAULT_GRID_STEP_DEG", "NOT_PREDICTED", "LinearPrediction", "crosscheck", "linear_prediction"]

#: Trim-grid spacing of the paper studies' cross-check, deg: what a classical analysis would tabulate.
DEFAULT_GRID_STEP_DEG = 0.5

#: What eigenvalues of linearizations cannot tell, whatever the grid.
NOT_PREDICTED = ("Hopf criticality (sub/supercritical)", "LCO amplitude and period away from the Hopf point",
                 "folds of periodic orbits and the bistable window", "period doubling")

#: Continuation parameters a prediction can be expressed in.
CP_NAMES = ("alpha", "delta_sht", "alpha_com")

#: A conjugate pair counts as complex when |imag| exceeds this fraction of its modulus (and 1e-9 1/s).
_COMPLEX_REL = 1e-7


@dataclass
class LinearPrediction:
    """Folds and Hopf points predicted from the eigenvalues of trims on a grid.

    Attributes
    ----------
    model : str
        Model label (``"C0"``, ``"C2+SCAS-C0"``).
    cp : str
        Parameter the predicted points are expressed in: ``alpha``, ``delta_sht`` (open loop) or
        ``alpha_com`` (closed loop).
    grid_name : str
        Parameter of the trim grid: ``alpha`` (open loop) or ``alpha_com``.
    grid_step_deg : float
        Spacing of the trim grid, deg.
    grid : DataFrame
        One row per grid point: ``grid_deg``, ``cp_deg``, ``alpha_deg``, ``trimmed``, ``residual``,
        ``max_real`` (1/s), ``stable``, ``eigenvalues`` (complex array, 1/s).
    points : DataFrame
        Predicted points: ``type`` (LP | HB), ``cp_deg``, ``grid_deg``, ``alpha_deg``, ``omega_radps``
        (HB; NaN for LP), ``bracket_deg`` (the two grid points around it).
    not_predicted : tuple of str
        What the linear analysis cannot tell.
    """

    model: str
    cp: str
    grid_name: str
    grid_step_deg: float
    grid: pd.DataFrame
    points: pd.DataFrame
    not_predicted: tuple = field(default=NOT_PREDICTED)


def _grid(lo, hi, step):
    if not (math.isfinite(step) and step > 0):
        raise InputError(f"grid step must be a positive number of degrees, got {step!r}")
    if not hi > lo:
        raise InputError(f"grid range must have its start below its end, got {lo!r} to {hi!r}")
    n = math.floor((hi - lo) / step + 1e-9)
    if n < 1 or n > 100000:
        raise InputError(f"grid step {step} deg gives {n + 1} points on {lo} to {hi} deg (need 2 to 100001)")
    return lo + step * np.arange(n + 1)


def _is_complex(lam):
    return np.abs(lam.imag) > np.maximum(_COMPLEX_REL * np.abs(lam), 1e-9)


def _crossings(grid_deg, eigs, ok):
    """Interpolated zero crossings between consecutive trimmed grid points.

    Folds: the real eigenvalue nearest zero changes sign together with det(A) (an odd number of real
    eigenvalues through zero). Hopf: each upper-half-plane complex eigenvalue is followed to the
    nearest complex eigenvalue at the next grid point (a pair that splits into two real roots between
    the points has no partner and is not a Hopf candidate); a sign change of its real part is a Hopf
    crossing. Returns a list of (type, t, i, omega) with t in [0, 1] along segment i.
    """
    out = []
    for i in range(len(grid_deg) - 1):
        if not (ok[i] and ok[i + 1]):
            continue
        la, lb = eigs[i], eigs[i + 1]
        da, db = np.prod(la).real, np.prod(lb).real
        ra, rb = la[~_is_complex(la)].real, lb[~_is_complex(lb)].real
        if np.sign(da) != np.sign(db):
            # two real roots can only merge into a pair with equal signs, so a sign change of det(A) is a
            # real root through zero; it is located on that root where it is real at both ends, else on
            # det(A) itself (the root met its partner inside the interval)
            sa = ra[np.argmin(np.abs(ra))] if ra.size else np.nan
            sb = rb[np.argmin(np.abs(rb))] if rb.size else np.nan
            if not (np.isfinite(sa) and np.isfinite(sb) and np.sign(sa) != np.sign(sb)):
                sa, sb = da, db
            out.append(("LP", sa / (sa - sb), i, float("nan")))
        ca, cb = la[_is_complex(la) & (la.imag > 0)], lb[_is_complex(lb) & (lb.imag > 0)]
        if not (ca.size and cb.size):
            continue
        for z in ca:
            w = cb[np.argmin(np.abs(cb - z))]
            # a partner must be the same pair moved a little, not another mode
            if abs(w - z) > 0.5 * max(abs(z.imag), abs(w.imag)):
                continue
            if np.sign(z.real) != np.sign(w.real) and z.real != w.real:
                t = z.real / (z.real - w.real)
                out.append(("HB", t, i, float(z.imag + t * (w.imag - z.imag))))
    return out


def linear_prediction(system, cp, *, grid_step_deg, grid_range_deg=None, law=None, schedule=None,
                      label=None):
    """Trim on a grid, linearize each trim and predict folds and Hopf points from the eigenvalues.

    Parameters
    ----------
    system : Aircraft, OpenLoop or ClosedLoop
        An open-loop aircraft (``cp`` alpha or delta_sht) or a closed loop (``cp`` alpha_com). With
        ``law`` given, ``system`` must be an aircraft and the closed loop is built here.
    cp : {"alpha", "delta_sht", "alpha_com"}
        Parameter the predicted points are reported in. The open loop is trimmed on a grid of alpha
        (the trim at a given alpha is unique, at a given delta_sht it is not); with ``delta_sht`` a
        fold's tail deflection is interpolated at the crossing.
    grid_step_deg : float
        Spacing of the trim grid, deg (alpha or alpha_com).
    grid_range_deg : (float, float), optional
        Grid range, deg (default: the data's alpha validity range).
    law : str, optional
        Control law (``"scas-c0"``, ``"scas-c1"``) to close around an aircraft.
    schedule : GainSchedule, optional
        Gains of ``law`` (default: designed by :func:`b1ctrl.laws.closed_loop`).
    label : str, optional
        Model label (default from the system).

    Returns
    -------
    LinearPrediction

    Raises
    ------
    InputError
        Unknown ``cp``, a ``cp`` that does not fit the system, or a bad grid.

    Examples
    --------
    >>> import b1ctrl
    >>> pred = linear_prediction(b1ctrl.aircraft("C0"), "alpha", grid_step_deg=0.5)
    >>> list(pred.points["type"])
    ['LP', 'LP', 'LP']
    """
    if cp not in CP_NAMES:
        raise InputError(f"unknown continuation parameter {cp!r}: use one of {', '.join(CP_NAMES)}")
    if law is not None:
        from b1ctrl.laws import closed_loop

        system = closed_loop(system, law, schedule=schedule)
    closed = hasattr(system, "law") and hasattr(system, "aircraft")
    if closed != (cp == "alpha_com"):
        raise InputError("alpha_com is the parameter of a closed loop (give a control law); an open-loop "
                         "aircraft takes alpha or delta_sht")
    # an open-loop adapter (b1ctrl.aircraft.OpenLoop) is trimmed through its aircraft, on the alpha grid
    ac = system.aircraft if hasattr(system, "aircraft") else system
    lo, hi = ac.alpha_valid_deg if grid_range_deg is None else map(float, grid_range_deg)
    g = _grid(lo, hi, float(grid_step_deg))
    rows, eigs, ok = [], [], []
    x_prev = None
    for a in g:
        try:
            if closed:
                # start from the previous grid point's trim: a plain homotopy, no arclength, no folds
                x, res = system.trim(float(a), x0=x_prev)
                x_prev = x
                sys_ = system.linearize(float(a), x=x)
                cp_v, alpha = float(a), math.degrees(float(x[0]))
            else:
                tp = ac.trim(alpha_deg=float(a))
                sys_, res = ac.linearize(tp), tp.residual
                cp_v = tp.delta_sht_deg if cp == "delta_sht" else tp.alpha_deg
                alpha = tp.alpha_deg
            lam = np.linalg.eigvals(np.asarray(sys_.A, dtype=float))
            good = bool(np.all(np.isfinite(lam)))
        except (B1ctrlError, np.linalg.LinAlgError):
            # a failed trim is a gap in the grid (reported by ``trimmed``), not the end of the analysis
            x_prev = None
            lam, good, res, cp_v, alpha = np.full(1, np.nan + 0j), False, np.nan, np.nan, np.nan
        eigs.append(lam)
        ok.append(good)
        rows.append({"grid_deg": float(a), "cp_deg": cp_v, "alpha_deg": alpha, "trimmed": good, "residual": res,
                     "max_real": float(np.max(lam.real)) if good else np.nan,
                     "stable": bool(np.max(lam.real) < 0) if good else None, "eigenvalues": lam})
    grid = pd.DataFrame(rows)
    pts = []
    for typ, t, i, om in _crossings(g, eigs, ok):
        r0, r1 = rows[i], rows[i + 1]
        pts.append({"type": typ, "cp_deg": r0["cp_deg"] + t * (r1["cp_deg"] - r0["cp_deg"]),
                    "grid_deg": r0["grid_deg"] + t * (r1["grid_deg"] - r0["grid_deg"]),
                    "alpha_deg": r0["alpha_deg"] + t * (r1["alpha_deg"] - r0["alpha_deg"]),
                    "omega_radps": om, "bracket_deg": (r0["grid_deg"], r1["grid_deg"])})
    points = pd.DataFrame(pts, columns=["type", "cp_deg", "grid_deg", "alpha_deg", "omega_radps", "bracket_deg"])
    name = label or (system.name if closed else ac.config)
    return LinearPrediction(model=name, cp=cp, grid_name="alpha_com" if closed else "alpha",
                            grid_step_deg=float(grid_step_deg), grid=grid, points=points)


def _deg(v):
    # plain two-decimal degrees: this layer sits below b1ctrl.report and cannot use its formatting
    return f"{v:.2f}"


def _criticality(l1):
    if l1 is None or not np.isfinite(l1):
        return "criticality not determined (first Lyapunov coefficient not computed)"
    if l1 < 0:
        return f"supercritical (l1 = {l1:.3g} < 0): a small stable LCO grows from it, no jump"
    if l1 > 0:
        return f"subcritical (l1 = {l1:.3g} > 0): an unstable LCO, a jump to a distant attractor"
    return "degenerate (l1 = 0)"


def _periodic_facts(study, hb_cp_deg):
    """Periodic folds and period doublings on the periodic branch born at the Hopf point near hb_cp_deg."""
    facts = []
    for label, po, parent in study.periodic:
        if parent != "equilibrium" or not len(po.points):
            continue
        start = math.degrees(float(po.points["p"].iloc[0]))
        if abs(start - hb_cp_deg) > 0.05:
            continue
        cps = np.degrees(po.points["p"].to_numpy())
        facts.append(f"LCO branch over alpha_com {_deg(cps.min())} to {_deg(cps.max())} deg, "
                     f"max alpha up to {_deg(np.degrees(po.points['max_alpha'].max()))} deg")
        for s in study.special_points():
            if s["branch"] == label and s["type"] in ("LPC", "PD", "NS"):
                name = {"LPC": "periodic fold", "PD": "period doubling", "NS": "torus (Neimark-Sacker)"}[s["type"]]
                extra = ""
                if s["type"] == "LPC" and s["cp"] < hb_cp_deg:
                    extra = f" (bistable window {_deg(s['cp'])} to {_deg(hb_cp_deg)} deg)"
                facts.append(f"{name} at {_deg(s['cp'])} deg{extra}")
        break
    return facts


def crosscheck(prediction, study, *, match_tol_deg=None):
    """Each fold / Hopf point of the continuation beside the linear prediction and what nonlinear analysis adds.

    Parameters
    ----------
    prediction : LinearPrediction
        From :func:`linear_prediction`.
    study : BifurcationStudy
        The continuation of the same model (:func:`b1ctrl.analysis.run_bifurcation`); its LP/HB
        points inside the prediction's grid range are compared.
    match_tol_deg : float, optional
        A linear point belongs to a continuation point of the same type within this distance in the
        parameter, deg (default: two grid steps plus 0.1 deg).

    Returns
    -------
    DataFrame
        Columns ``model``, ``type``, ``cp``, ``continuation_cp``, ``linear_cp``, ``difference``
        (continuation minus linear, deg), ``grid_step``, ``alpha_deg``, ``l1``, ``nonlinear_adds``.
        A continuation point without a linear partner has ``linear_cp`` NaN ("missed by the grid");
        a linear point without a continuation partner has type ``LP (linear only)`` etc.
    """
    pred = prediction
    tol = 2.0 * pred.grid_step_deg + 0.1 if match_tol_deg is None else float(match_tol_deg)
    lo, hi = float(pred.grid["grid_deg"].min()), float(pred.grid["grid_deg"].max())
    use_alpha = pred.cp == "alpha"
    cont = []
    seen = set()
    for s in study.special_points():
        if s["branch"] != "equilibrium" or s["type"] not in ("LP", "HB"):
            continue
        where = s["alpha_deg"] if pred.grid_name == "alpha" else s["cp"]
        if where is None or not (lo - 1e-9 <= where <= hi + 1e-9):
            continue
        val = s["alpha_deg"] if use_alpha else s["cp"]
        key = (s["type"], round(val, 6))
        if key in seen:  # a branch passing twice through the same point lists it once
            continue
        seen.add(key)
        cont.append({**s, "value": val})
    cont.sort(key=lambda s: s["alpha_deg"])  # ascending alpha, the numbering of Table 3
    lin = pred.points.to_dict("records")
    used = set()
    rows = []
    for s in cont:
        cands = [(abs(r["cp_deg"] - s["value"]), k) for k, r in enumerate(lin)
                 if r["type"] == s["type"] and k not in used and abs(r["cp_deg"] - s["value"]) <= tol]
        lv = np.nan
        if cands:
            _, k = min(cands)
            used.add(k)
            lv = lin[k]["cp_deg"]
        if s["type"] == "HB":
            adds = [_criticality(s["l1"])] + _periodic_facts(study, s["cp"])
        else:
            adds = [("the trim branch turns back: beyond it no nearby trim, the jump target and the hysteresis "
                    "loop are not given by the linearization")]
        if not np.isfinite(lv):
            adds.insert(0, f"missed by the {pred.grid_step_deg:g}-deg grid")
        rows.append({"model": pred.model, "type": s["type"], "cp": pred.cp, "continuation_cp": s["value"],
                     "linear_cp": lv, "difference": s["value"] - lv if np.isfinite(lv) else np.nan,
                     "grid_step": pred.grid_step_deg, "alpha_deg": s["alpha_deg"], "l1": s["l1"],
                     "nonlinear_adds": "; ".join(adds)})
    for k, r in enumerate(lin):
        if k not in used:
            rows.append({"model": pred.model, "type": f"{r['type']} (linear only)", "cp": pred.cp,
                         "continuation_cp": np.nan, "linear_cp": r["cp_deg"], "difference": np.nan,
                         "grid_step": pred.grid_step_deg, "alpha_deg": r["alpha_deg"], "l1": np.nan,
                         "nonlinear_adds": "not confirmed by the continuation"})
    cols = ["model", "type", "cp", "continuation_cp", "linear_cp", "difference", "grid_step", "alpha_deg", "l1",
            "nonlinear_adds"]
    return pd.DataFrame(rows, columns=cols)
