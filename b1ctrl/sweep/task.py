"""One task of a sweep: one continuation study on one perturbed model, returned as a flat record.

:func:`run_task` never raises for a problem of the task itself (a trim that does not converge, a
perturbation that makes the model meaningless, a continuation failure): it returns a record with
``status = "failed"`` and the one-line message, so one bad sample never stops a sweep.
"""
from __future__ import annotations

import functools
import json
import math
import os
import socket
import time

import numpy as np

from b1ctrl.errors import float_or_none

__all__ = ["RECORD_FIELDS", "run_task"]

#: Columns of every record besides the ``p_<name>`` inputs (see :mod:`b1ctrl.sweep.store` for types).
RECORD_FIELDS = ("index", "key", "grid_index", "sample", "seed", "model", "status", "message", "branch_status",
                 "n_points", "n_hopf", "n_fold", "hopf_onset_deg", "hopf_onset_alpha_deg", "hopf_onset_l1",
                 "hopf_in_envelope", "periodic_fold_deg", "margin_stiffness", "special_points", "run_time_s",
                 "cpu_time_s", "worker", "b1ctrl_version")


@functools.lru_cache(maxsize=4)
def _schedule(law, data):
    """The nominal gain schedule of a law (designed once per worker process on the nominal model)."""
    from b1ctrl.aircraft.model import aircraft
    from b1ctrl.laws import design_schedule, get_law

    return design_schedule(law, aircraft(get_law(law).design_config, data=data))


def _problem(task, ac):
    from b1ctrl.analysis.bifurcation import closed_loop_problem, open_loop_problem
    from b1ctrl.laws import closed_loop

    lo, hi = task["cp_range_deg"]
    if task["law"] is None:
        return open_loop_problem(ac, alpha_window_deg=(lo, hi)), None
    cl = closed_loop(ac, task["law"], schedule=_schedule(task["law"], task.get("data")))
    return closed_loop_problem(cl, cp_range_deg=(lo, hi), label=f"{ac.config}+{task['law'].upper()}"), cl


def _margin(task, ac, cl, hb_row):
    """Largest stiffness factor with a Hopf point inside the envelope, on the two-parameter Hopf curve.

    The second parameter scales every modal frequency of the perturbed model relative to its own
    (k = 1 is the task's model), as the paper's flexibility-margin study does for C1.
    """
    from b1ctrl import continuation as cn

    w0 = np.array(ac.omega, dtype=float)

    def f2(x, p1, p2):
        ac.omega = p2 * w0
        return cl.rhs(x, p1)

    def jac2(x, p1, p2):
        ac.omega = p2 * w0
        return cl.jacobian(x, p1)

    try:
        # Newton iterates of the curve corrector may try huge stiffness factors before the step is cut:
        # overflow there is expected and handled by the engine, not worth a warning per sample
        with np.errstate(over="ignore", invalid="ignore"):
            hc = cn.hopf_curve(f2, hb_row, 1.0, p1_range=(math.radians(task["cp_range_deg"][0]),
                                                         math.radians(task["cp_range_deg"][1] + 10.0)),
                               p2_range=(0.2, 3.0), jac=jac2, vectorized=True, ds_max=0.05, state_names=cl.states)
    finally:
        ac.omega = w0
    pts = hc.points
    if not len(pts):
        return math.nan
    a = np.degrees(pts["p1"].to_numpy())
    lo, hi = task["envelope_deg"]
    inside = (a >= lo) & (a <= hi)
    return float(pts["p2"].to_numpy()[inside].max()) if inside.any() else math.nan


def _worker_name():
    return f"{socket.gethostname()}:{os.getpid()}"


def run_task(task):
    """Run one task and return its record (a flat dict: inputs, status, special points, timings).

    Parameters
    ----------
    task : dict
        A task of :meth:`b1ctrl.sweep.SweepSpec.tasks`.

    Returns
    -------
    dict
        Keys :data:`RECORD_FIELDS` plus ``p_<name>`` for every varied quantity. Angles in deg.
        ``special_points`` is JSON text: a list of ``{type, cp_deg, alpha_deg, l1, period_s, branch}``.
    """
    from b1ctrl.version import __version__

    t0, c0 = time.perf_counter(), time.process_time()
    rec = {k: None for k in RECORD_FIELDS}
    rec.update(index=task["index"], key=task["key"], grid_index=task["grid_index"], sample=task["sample"],
               seed=task["seed"], n_hopf=0, n_fold=0, n_points=0, hopf_in_envelope=False, special_points="[]",
               worker=_worker_name(), b1ctrl_version=__version__, message="")
    for name, v in task["values"].items():
        rec[f"p_{name}"] = float(v)
    try:
        rec.update(_study(task))
        rec["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - any failure of one sample is recorded, the sweep goes on
        rec["status"] = "failed"
        rec["message"] = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
    rec["run_time_s"] = time.perf_counter() - t0
    # CPU time of the worker process: unlike the wall clock it does not grow when other programs share the cores
    rec["cpu_time_s"] = time.process_time() - c0
    return rec


def _study(task):
    from b1ctrl.analysis.bifurcation import run_bifurcation
    from b1ctrl.sweep.perturb import perturbed_aircraft

    ac = perturbed_aircraft(task)
    prob, cl = _problem(task, ac)
    lo, hi = task["cp_range_deg"]
    st = run_bifurcation(prob, periodic=task["periodic"], pd_depth=0, ds_max=task["ds_max"],
                         po_p_window_deg=(lo, hi + 5.0))
    eq = st.equilibrium
    out = {"model": prob.label, "branch_status": str(eq.status), "n_points": len(eq.points)}
    if str(eq.status) != "range left":
        out["message"] = str(eq.message or "")
    sp = st.special_points()
    out["special_points"] = json.dumps(
        [{"type": s["type"], "cp_deg": _r(s["cp"]), "alpha_deg": _r(s["alpha_deg"]), "l1": _r(s["l1"]),
          "period_s": _r(s["period_s"]), "branch": s["branch"]} for s in sp], sort_keys=True)
    spec = eq.special
    elo, ehi = task["envelope_deg"]
    hb = spec[spec["type"] == "HB"].sort_values("index") if len(spec) else spec
    out["n_hopf"] = len(hb)
    out["n_fold"] = int((spec["type"] == "LP").sum()) if len(spec) else 0
    # the onset is the first Hopf point met along the branch from the start of the window whose
    # equilibrium alpha lies inside the envelope (the data validity range by default)
    for _, r in hb.iterrows():
        a = math.degrees(float(np.asarray(r["x"])[0]))
        if elo - 1e-9 <= a <= ehi + 1e-9:
            out.update(hopf_onset_deg=math.degrees(float(r["p"])), hopf_onset_alpha_deg=a,
                       hopf_onset_l1=_r(r.get("l1")), hopf_in_envelope=True)
            if task.get("margin") and cl is not None and ac.flexible:
                out["margin_stiffness"] = _margin(task, ac, cl, r)
            break
    folds = [s["cp"] for s in sp if s["type"] == "LPC"]
    if folds:
        out["periodic_fold_deg"] = float(min(folds))
    return out


_r = float_or_none  # NaN and missing values become None: JSON and Parquet nulls
