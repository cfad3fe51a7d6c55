"""A fair efficiency benchmark: the simulations a user needs to establish what one continuation run gives.

The facts are those of the C2 + SCAS-C0 diagram the paper's efficiency claim is about (Sec. V.C): where
the trim loses stability (the Hopf onset), whether the onset is soft or hard (criticality), and whether a
large oscillation coexists with a stable trim (the bistable window). By simulation:

* **onset**: bisection in alpha_com on constant-command responses from the trim plus a small
  perturbation; each response is classified as growing or decaying from the trend of its envelope
  (the peaks of |alpha - alpha_trim| over the second half of the run, see :func:`envelope_trend`). A
  response too close to the onset to decide is run again twice as long.
* **tolerances by a convergence check**: the integrator tolerance is the loosest of a ladder whose
  growth rate at a test point agrees with the next tighter one to 5 %; once the bracket is narrower
  than ``tol_deg`` its two ends are re-decided with twice the horizon and a ten times tighter rtol,
  and the bisection resumes if a verdict changes.
* **criticality**: starts just outside the onset (at two distances) must settle on oscillations whose
  amplitude shrinks with the distance (soft, supercritical), and a start just inside with a larger
  perturbation must decay (no coexisting large cycle); a jump to a large oscillation means subcritical.
  When the farther start lands on a much larger oscillation (the small cycle's range has ended, e.g. at a
  period doubling 0.2 deg after the onset), both distances are halved, up to twice.
* **bistable window**: the settled oscillation is used as initial state at commands below the onset;
  if it persists there, a large cycle coexists with the stable trim.

Nothing here calls the continuation engine; the continuation side is timed where it runs.
"""
from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from b1ctrl.analysis.simulation import LIMITS, simulate
from b1ctrl.errors import InputError

__all__ = ["SimulationOnsetResult", "envelope_trend", "simulation_onset_study"]


def envelope_trend(t, y, *, t_min=None, y_ref=None, steady_tol=0.02, floor=1e-9):
    """Growth or decay of an oscillation from the trend of its envelope.

    Parameters
    ----------
    t : array_like
        Time, s.
    y : array_like
        Signal (any unit) at ``t``.
    t_min : float, optional
        Start of the analysed window, s (default: the second half of the record).
    y_ref : float, optional
        Equilibrium the oscillation is measured from (default: the window's mean).
    steady_tol : float
        Relative envelope change over the window below which the oscillation counts as steady.
    floor : float
        Envelope below this (unit of ``y``) counts as no oscillation.

    Returns
    -------
    dict
        ``verdict`` ("growing" | "decaying" | "steady" | "none"), ``rate_per_s`` (exponential rate of
        the envelope, 1/s), ``rel_change`` (relative change of the envelope over the window),
        ``amplitude`` (last envelope value), ``omega_radps`` (from the peak spacing), ``zeta`` (damping
        ratio of the envelope, NaN when not decaying), ``n_peaks``.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if t_min is None:
        t_min = 0.5 * (t[0] + t[-1])
    m = t >= t_min
    t, y = t[m], y[m]
    ref = float(np.mean(y)) if y_ref is None else float(y_ref)
    a = np.abs(y - ref)
    # local maxima of |y - ref|: one per half-cycle
    k = np.flatnonzero((a[1:-1] >= a[:-2]) & (a[1:-1] > a[2:])) + 1
    nan = float("nan")
    if k.size < 3 or np.max(a[k]) < floor:
        # too few peaks: a monotone transient; judge on the end values
        amp = float(a[-1]) if a.size else 0.0
        if amp < floor:
            return {"verdict": "none", "rate_per_s": nan, "rel_change": 0.0, "amplitude": amp, "omega_radps": nan,
                    "zeta": nan, "n_peaks": int(k.size)}
        ratio = amp / max(float(a[0]), floor)
        verdict = "growing" if ratio > 1 + steady_tol else ("decaying" if ratio < 1 - steady_tol else "steady")
        return {"verdict": verdict, "rate_per_s": nan, "rel_change": ratio - 1.0, "amplitude": amp,
                "omega_radps": nan, "zeta": nan, "n_peaks": int(k.size)}
    tp, ap = t[k], np.log(np.maximum(a[k], floor))
    rate = float(np.polyfit(tp, ap, 1)[0])
    span = float(tp[-1] - tp[0])
    rel = math.expm1(rate * span)
    omega = math.pi / float(np.mean(np.diff(tp)))
    verdict = "steady" if abs(rel) < steady_tol else ("growing" if rel > 0 else "decaying")
    zeta = -rate / math.hypot(rate, omega) if rate < 0 else nan
    return {"verdict": verdict, "rate_per_s": rate, "rel_change": rel, "amplitude": float(np.exp(ap[-1])),
            "omega_radps": omega, "zeta": zeta, "n_peaks": int(k.size)}


@dataclass
class SimulationOnsetResult:
    """What the simulations established, and what they cost.

    Attributes
    ----------
    runs : DataFrame
        Every simulation: ``purpose``, ``alpha_com_deg``, ``t_end_s``, ``rtol``, ``verdict``,
        ``amplitude_deg``, ``rate_per_s``, ``nfev``, ``wall_s``.
    onset_deg : float
        Midpoint of the final bracket, deg (NaN when no growing response was found).
    bracket_deg : tuple
        Final bracket (last decaying, first growing), deg.
    tol_deg : float
        Requested bracket width, deg.
    rtol : float
        Integrator tolerance chosen by the convergence check.
    converged : bool
        The final bracket's verdicts held with twice the horizon and a tighter rtol.
    criticality : str
        "supercritical" | "subcritical" | "undetermined", with ``criticality_evidence``.
    criticality_evidence : str
        The amplitudes and inside-start result it rests on.
    bistable : bool or None
        Whether a large cycle persisted below the onset (None: not tested).
    bistable_tested_deg : list of float
        Commands where the settled cycle was tried below the onset, deg.
    seconds : float
        Wall-clock time of the whole procedure, s.
    criticality_distance_deg : float
        The nearest distance past the onset at which the settled cycle was measured, deg (the
        resolution of the criticality verdict: a soft onset whose small cycle exists over a
        shorter range looks hard).
    """

    runs: pd.DataFrame
    onset_deg: float
    bracket_deg: tuple
    tol_deg: float
    rtol: float
    converged: bool
    criticality: str
    criticality_evidence: str
    bistable: bool | None
    bistable_tested_deg: list = field(default_factory=list)
    seconds: float = 0.0
    criticality_distance_deg: float = float("nan")


def simulation_onset_study(cl, *, scan_deg, tol_deg=0.02, t_end_s=80.0, perturb_deg=0.2, delta_deg=0.15,
                           bistable_offsets_deg=(0.5, 2.0), rtol_ladder=(1e-4, 1e-5, 1e-6, 1e-7), max_doublings=2,
                           settle_s=300.0):
    """Locate the Hopf onset, its criticality and any bistable window of a closed loop by simulation only.

    Parameters
    ----------
    cl : ClosedLoop
        The closed loop (:func:`b1ctrl.laws.closed_loop`).
    scan_deg : array_like
        Increasing alpha_com values scanned until the first growing response, deg.
    tol_deg : float
        Width of the final onset bracket, deg.
    t_end_s : float
        Horizon of each onset decision, s (doubled, up to ``max_doublings`` times, when undecided).
    perturb_deg : float
        Initial alpha perturbation from the trim, deg.
    delta_deg : float
        Distance from the onset of the criticality starts, deg (also 2 x delta_deg). Small: the amplitude
        of a soft onset grows like the square root of the distance only close to the Hopf point.
    bistable_offsets_deg : sequence of float
        Distances below the onset where the settled cycle is started, deg.
    rtol_ladder : sequence of float
        Integrator tolerances tried, loosest first.
    max_doublings : int
        Horizon doublings allowed for an undecided response.
    settle_s : float
        Duration of the runs that must settle on a cycle (criticality, bistability), s.

    Returns
    -------
    SimulationOnsetResult

    Raises
    ------
    InputError
        Fewer than two scan points or non-positive tolerances.
    """
    scan = np.asarray(scan_deg, dtype=float)
    if scan.size < 2 or not np.all(np.diff(scan) > 0):
        raise InputError("scan_deg must hold at least two increasing alpha_com values")
    if not (tol_deg > 0 and t_end_s > 0 and settle_s > 0):
        raise InputError("tol_deg, t_end_s and settle_s must be positive")
    t0 = time.perf_counter()
    runs = []
    ia = cl.states.index("alpha")

    def run(purpose, a, t_end, rtol, dx=None, pert=perturb_deg, steady_tol=0.02):
        xe = cl.trim(float(a)).x
        # dx: a start displaced from this command's trim by a settled cycle's deviation from its own trim
        kw = {"x0": xe + dx} if dx is not None else {"perturb": {"alpha": math.radians(pert)}}
        res = simulate(cl, alpha_com_deg=float(a), t_end=t_end, rtol=rtol, atol=rtol * 1e-2, dt_out=0.05, **kw)
        y = np.degrees(res.x[ia])
        # below 1e-4 deg the envelope is integrator noise about the trim, not a trend
        tr = envelope_trend(res.t, y, y_ref=math.degrees(xe[ia]), steady_tol=steady_tol, floor=1e-4)
        if not res.success:
            tr["verdict"] = "growing"  # the integration blew up: certainly not decaying
        runs.append({"purpose": purpose, "alpha_com_deg": float(a), "t_end_s": float(t_end), "rtol": rtol,
                     "verdict": tr["verdict"], "amplitude_deg": tr["amplitude"], "rate_per_s": tr["rate_per_s"],
                     "nfev": res.nfev, "wall_s": res.wall_s})
        return tr, res

    def decide(purpose, a, rtol, t_end):
        for _ in range(max_doublings + 1):
            tr, _res = run(purpose, a, t_end, rtol)
            # a response that left the trim by more than its start has grown, even if it has since
            # saturated on a cycle (whose envelope then looks steady or, overshooting, decaying)
            if tr["amplitude"] > perturb_deg:
                runs[-1]["verdict"] = "growing (left the trim)"
                return "growing"
            if tr["verdict"] in ("growing", "decaying", "none"):
                return "growing" if tr["verdict"] == "growing" else "decaying"
            t_end *= 2.0
        return "growing" if tr["rel_change"] > 0 else "decaying"

    # 1. scan, at the tightest tolerance of the ladder (the loosest safe one is not known yet)
    rt_scan = rtol_ladder[-1]
    lo = hi = None
    prev = None
    for a in scan:
        v = decide("scan", a, rt_scan, t_end_s)
        if v == "growing" and prev is not None:
            lo, hi = prev, float(a)
            break
        prev = float(a) if v == "decaying" else None
    if lo is None:
        return SimulationOnsetResult(pd.DataFrame(runs), float("nan"), (float("nan"), float("nan")), tol_deg,
                                     rt_scan, False, "undetermined", "no growing response in the scan", None, [],
                                     time.perf_counter() - t0)
    # 2. integrator tolerance: loosest rung whose growth rate at the unstable end matches the next tighter
    rates = {}
    for rt in rtol_ladder[::-1]:
        rates[rt] = run("rtol check", hi, t_end_s, rt)[0]["rate_per_s"]
    rtol = rtol_ladder[-1]
    for a_, b_ in itertools.pairwise(rtol_ladder):
        ra, rb = rates[a_], rates[b_]
        if np.isfinite(ra) and np.isfinite(rb) and abs(ra - rb) <= 0.05 * abs(rb):
            rtol = a_
            break
    # 3. bisection with a convergence check of the final bracket
    converged = False
    horizon = t_end_s
    for _attempt in range(3):
        while hi - lo > tol_deg:
            mid = 0.5 * (lo + hi)
            if decide("bisection", mid, rtol, horizon) == "growing":
                hi = mid
            else:
                lo = mid
        v_lo = decide("convergence check", lo, rtol / 10, 2 * horizon)
        v_hi = decide("convergence check", hi, rtol / 10, 2 * horizon)
        if v_lo == "decaying" and v_hi == "growing":
            converged = True
            break
        # a verdict changed with the finer settings: widen the bracket and redo with them
        rtol, horizon = rtol / 10, 2 * horizon
        lo, hi = (lo - 4 * tol_deg, hi) if v_lo == "growing" else (lo, hi + 4 * tol_deg)
    onset = 0.5 * (lo + hi)
    # 4. criticality: settled amplitude at two distances outside, a larger start inside. A soft onset's
    # amplitude grows like the square root of the distance only near the Hopf point: when the farther start
    # lands on something much larger (the small cycle's range ended: a jump), both distances are halved
    # (up to twice) before anything is concluded
    d0 = delta_deg
    for attempt in range(3):
        amps = []
        last = None
        for d in (d0, 2 * d0):
            # a cycle near a soft onset settles slowly (rate ~ distance): 5 % over the second half is settled
            tr, res = run("criticality (outside)", onset + d, settle_s, rtol, steady_tol=0.05)
            amps.append(tr["amplitude"] if tr["verdict"] == "steady" else float("nan"))
            if last is None:
                last, a_last = res, onset + d
        jumped = all(np.isfinite(amps)) and amps[0] > 0 and amps[1] / amps[0] >= 2.5
        if not jumped or attempt == 2:
            break
        d0 = d0 / 2
    # the settled cycle's largest-alpha state starts the inside and bistability runs
    tail = last.t >= 0.8 * last.t[-1]
    k = int(np.flatnonzero(tail)[np.argmax(last.x[ia][tail])])
    dx_cycle = last.x[:, k] - cl.trim(float(a_last)).x
    # a start 50 % further out than the small cycle: a large cycle, if one coexists, would capture it. When even
    # the nearest outside start jumped (the small cycle exists over less than d0, as in the paper, whose periodic
    # fold is 0.03 deg past its Hopf), ``last`` is already on the large cycle: start on it (factor 1), and keep
    # every start inside the simulator's bounds on angles, rates and actuator states
    factor = 1.0 if jumped else 1.5

    def bounded(a, f):
        xe = cl.trim(float(a)).x
        lim = 0.95 * math.radians(LIMITS["angle_deg"][1])
        ang = np.array([n in ("alpha", "q") or n.startswith("delta") for n in cl.states])
        for _ in range(60):
            if np.all(np.abs((xe + f * dx_cycle)[ang]) <= lim):
                break
            f *= 0.9
        return f

    f_in = bounded(onset - d0, factor)
    tr_in, _ = run("criticality (inside)", onset - d0, settle_s, rtol, dx=f_in * dx_cycle, steady_tol=0.05)
    if all(np.isfinite(amps)) and amps[0] > 0:
        growth = amps[1] / amps[0]
        soft = 1.05 < growth < 2.5 and amps[0] < 5.0
        inside_decays = tr_in["verdict"] in ("decaying", "none")
        if soft and inside_decays:
            crit = "supercritical"
        elif not inside_decays:
            crit = "subcritical"
        else:
            crit = "undetermined"
        evidence = (f"settled amplitude {amps[0]:.3g} deg at +{d0:g} deg and {amps[1]:.3g} deg at "
                    f"+{2 * d0:g} deg (ratio {growth:.2f}; sqrt(2) = 1.41 for a soft onset"
                    + (f"; distances halved from {delta_deg:g} deg after a jump" if d0 < delta_deg else "")
                    + f"); a start {f_in:.3g} times the cycle {d0:g} deg inside "
                    + ("decays to the trim" if inside_decays else f"is {tr_in['verdict']}"))
    else:
        crit = "subcritical" if tr_in["verdict"] in ("steady", "growing") else "undetermined"
        evidence = "the responses outside the onset did not settle on a cycle within the run"
    # 5. bistability: does the cycle persist below the onset?
    tested, persists = [], []
    for d in bistable_offsets_deg:
        a = onset - d
        tr, _ = run("bistability", a, settle_s, rtol, dx=bounded(a, factor) * dx_cycle, steady_tol=0.05)
        tested.append(a)
        persists.append(tr["verdict"] in ("steady", "growing"))
    return SimulationOnsetResult(pd.DataFrame(runs), onset, (lo, hi), tol_deg, rtol, converged, crit, evidence,
                                 bool(any(persists) or tr_in["verdict"] in ("steady", "growing")),
                                 [onset - d0] + tested, time.perf_counter() - t0, d0)
