"""CLI ``b1ctrl crosscheck``: the linear prediction on a trim grid beside the continuation's refined points."""
from __future__ import annotations

import json
import math
from pathlib import Path

__all__ = ["register"]


def _num(v):
    return float(v) if v is not None and math.isfinite(float(v)) else None


def cmd_crosscheck(args):
    from b1ctrl.aircraft.model import aircraft
    from b1ctrl.analysis.bifurcation import (
        closed_loop_problem,
        open_loop_problem,
        run_bifurcation,
    )
    from b1ctrl.analysis.crosscheck import crosscheck, linear_prediction
    from b1ctrl.errors import InputError

    cp = args.cp or ("alpha_com" if args.law else "delta_sht")
    if (cp == "alpha_com") != (args.law is not None):
        raise InputError("--cp alpha_com goes with a control law (--law scas-c0 | scas-c1); "
                         "the open loop takes --cp delta_sht or --cp alpha")
    ac = aircraft(args.config, stiffness=args.stiffness, data=args.data, extrapolate=args.extrapolate)
    rng = None
    if args.grid_min is not None or args.grid_max is not None:
        lo, hi = ac.alpha_valid_deg
        rng = (lo if args.grid_min is None else args.grid_min, hi if args.grid_max is None else args.grid_max)
    if args.law is None:
        system, prob = ac, open_loop_problem(ac)
    else:
        from b1ctrl.laws import GainSchedule, closed_loop

        sched = GainSchedule.from_csv(args.schedule) if args.schedule is not None else None
        system = closed_loop(ac, args.law, schedule=sched)
        lo, hi = ac.alpha_valid_deg
        # continuation runs a little past the grid so that points at its ends are refined, not cut off
        top = (hi if rng is None else rng[1]) + 5.0
        prob = closed_loop_problem(system, cp_range_deg=(lo if rng is None else min(lo, rng[0]), top),
                                   label=system.name)
    pred = linear_prediction(system, cp, grid_step_deg=args.grid_step, grid_range_deg=rng)
    periodic = args.law is not None and args.periodic
    win = (math.degrees(prob.p_min), math.degrees(prob.p_max) + 5.0) if periodic else None
    study = run_bifurcation(prob, periodic=periodic, pd_depth=0, po_p_window_deg=win)
    tab = crosscheck(pred, study)
    rows = [{"type": r["type"], "continuation_cp": _num(r["continuation_cp"]), "linear_cp": _num(r["linear_cp"]),
             "difference": _num(r["difference"]), "grid_step": float(r["grid_step"]),
             "alpha_deg": _num(r["alpha_deg"]), "l1": _num(r["l1"]), "nonlinear_adds": r["nonlinear_adds"]}
            for _, r in tab.iterrows()]
    if args.json:
        print(json.dumps({"model": pred.model, "cp": cp, "grid": pred.grid_name, "grid_step": pred.grid_step_deg,
                          "grid_range_deg": [float(pred.grid["grid_deg"].min()), float(pred.grid["grid_deg"].max())],
                          "rows": rows, "not_predicted": list(pred.not_predicted)}, indent=1, allow_nan=False))
        return
    print(f"{pred.model}: linear prediction on a {pred.grid_step_deg:g}-deg grid of {pred.grid_name} vs continuation "
          f"(values in {cp}, deg)")
    for r in rows:
        c = "-" if r["continuation_cp"] is None else f"{r['continuation_cp']:.4f}"
        lin = "-" if r["linear_cp"] is None else f"{r['linear_cp']:.4f}"
        d = "-" if r["difference"] is None else f"{r['difference']:+.4f}"
        print(f"  {r['type']:<4s} continuation {c:>9s}  linear {lin:>9s}  difference {d:>8s}  | {r['nonlinear_adds']}")
    if not rows:
        print("  no fold or Hopf point in the grid range")
    print("not predicted by linear analysis: " + "; ".join(pred.not_predicted))


def register(sub, add_model_args, finite_float, positive_float):
    """Add ``crosscheck`` to the subcommand parser ``sub``.

    Parameters
    ----------
    sub : argparse subparsers action
        Where the command is registered.
    add_model_args : callable
        Adds --config/--stiffness/--data/--no-extrapolate/--json.
    finite_float, positive_float : callable
        argparse types.
    """
    s = sub.add_parser("crosscheck", help="linear prediction on a trim grid vs the continuation's folds and Hopf points")
    add_model_args(s)
    s.add_argument("--law", choices=["scas-c0", "scas-c1"], default=None, help="close the loop (then --cp alpha_com)")
    s.add_argument("--schedule", type=Path, default=None, metavar="CSV", help="gain schedule (default: designed)")
    s.add_argument("--cp", choices=["alpha", "delta_sht", "alpha_com"], default=None,
                   help="parameter of the compared points (default delta_sht open loop, alpha_com closed loop)")
    s.add_argument("--grid-step", type=positive_float, default=0.5, metavar="DEG",
                   help="spacing of the trim grid in alpha (open loop) or alpha_com, deg (default 0.5)")
    s.add_argument("--grid-min", type=finite_float, default=None, metavar="DEG", help="grid start (default: data range)")
    s.add_argument("--grid-max", type=finite_float, default=None, metavar="DEG", help="grid end (default: data range)")
    s.add_argument("--no-periodic", dest="periodic", action="store_false",
                   help="closed loop: skip the periodic branches (criticality from l1 only)")
    s.set_defaults(func=cmd_crosscheck)
