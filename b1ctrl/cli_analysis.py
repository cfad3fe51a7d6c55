"""CLI subcommands of the analysis layer: ``bifurcate`` and ``simulate``."""
from __future__ import annotations

import json
import sys
from pathlib import Path

__all__ = ["register"]


def _say(msg):
    sys.stderr.write(f"  {msg}\n")


def _closed_loop(args):
    from .model import aircraft
    from .scas import closed_loop

    ac = aircraft(args.config, stiffness=args.stiffness, data=args.data, extrapolate=args.extrapolate)
    sched = None
    if args.schedule is not None:
        from .scas import GainSchedule

        sched = GainSchedule.from_csv(args.schedule)
    return ac, closed_loop(ac, args.law, schedule=sched, data=args.data)


def cmd_bifurcate(args):
    from .bifurcation import closed_loop_problem, open_loop_problem, run_bifurcation
    from .errors import InputError
    from .model import aircraft

    if args.law is None:
        if args.cp != "delta_sht":
            raise InputError("--cp alpha_com needs a control law (--law scas-c0 or scas-c1)")
        ac = aircraft(args.config, stiffness=args.stiffness, data=args.data, extrapolate=args.extrapolate)
        prob = open_loop_problem(ac)
    else:
        if args.cp != "alpha_com":
            raise InputError("with --law the continuation parameter is alpha_com (--cp alpha_com)")
        ac, cl = _closed_loop(args)
        prob = closed_loop_problem(cl, cp_range_deg=(args.cp_min, args.cp_max), label=f"{ac.config}+{args.law.upper()}")
    study = run_bifurcation(prob, periodic=args.periodic, pd_depth=args.pd_depth, ntst=args.ntst,
                            progress=None if args.json else _say)
    d = study.to_json()
    if args.plot:
        from .plots import save_figure
        from .studies.common import study_figure

        save_figure(study_figure(study, title=f"{prob.label}: bifurcation diagram"), args.plot)
    if args.json:
        print(json.dumps(d, indent=1, allow_nan=False, default=float))
        return
    print(f"{prob.label}: continuation in {prob.cp_name} ({d['branches'][0]['status']})")
    for s in d["special_points"]:
        extra = ""
        if s["type"] == "HB":
            crit = "supercritical" if (s["l1"] or 0) < 0 else "subcritical"
            extra = f", period {s['period_s']:.4g} s, l1 = {s['l1']:.3g} ({crit})"
        a = f"{s['alpha_deg']:.4f}" if s["alpha_deg"] is not None else "-"
        print(f"  {s['type']:<4s} {prob.cp_name} = {s['cp']:.4f} deg, alpha = {a} deg{extra}  [{s['branch']}]")
    if args.plot:
        print(f"wrote {args.plot}")


def register(sub, add_model_args, finite_float, positive_float):
    s = sub.add_parser("bifurcate", help="continuation and bifurcation diagram (open or closed loop)")
    add_model_args(s)
    s.add_argument("--cp", choices=["delta_sht", "alpha_com"], default="delta_sht",
                   help="continuation parameter (deg); alpha_com needs --law")
    s.add_argument("--law", choices=["scas-c0", "scas-c1"], default=None)
    s.add_argument("--schedule", type=Path, default=None, metavar="CSV")
    s.add_argument("--cp-min", type=finite_float, default=-10.0, help="alpha_com window start, deg")
    s.add_argument("--cp-max", type=finite_float, default=20.0, help="alpha_com window end, deg")
    s.add_argument("--periodic", action="store_true", help="periodic branches from every Hopf point")
    s.add_argument("--pd-depth", type=int, default=1, help="levels of period-doubling switching (default 1)")
    s.add_argument("--ntst", type=int, default=40, help="collocation mesh intervals")
    s.add_argument("--plot", type=Path, default=None, help="bifurcation diagram figure (.png/.pdf)")
    s.set_defaults(func=cmd_bifurcate)
