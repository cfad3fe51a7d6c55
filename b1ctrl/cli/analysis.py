"""CLI subcommands of the analysis layer: ``bifurcate`` and ``simulate``."""
from __future__ import annotations

import json
import sys
from pathlib import Path

__all__ = ["register"]


def _say(msg):
    sys.stderr.write(f"  {msg}\n")


def _closed_loop(args):
    from b1ctrl.aircraft.model import aircraft
    from b1ctrl.laws import closed_loop

    ac = aircraft(args.config, stiffness=args.stiffness, data=args.data, extrapolate=args.extrapolate)
    sched = None
    if args.schedule is not None:
        from b1ctrl.laws import GainSchedule

        sched = GainSchedule.from_csv(args.schedule)
    return ac, closed_loop(ac, args.law, schedule=sched)


def cmd_bifurcate(args):
    from b1ctrl.aircraft.model import aircraft
    from b1ctrl.analysis.bifurcation import closed_loop_problem, open_loop_problem, run_bifurcation
    from b1ctrl.errors import InputError

    if args.law is None:
        if args.cp != "delta_sht":
            raise InputError("--cp alpha_com needs a control law (--law scas-c0 or scas-c1)")
        ac = aircraft(args.config, stiffness=args.stiffness, data=args.data, extrapolate=args.extrapolate)
        prob = open_loop_problem(ac)
    else:
        if args.cp != "alpha_com":
            raise InputError("with --law the continuation parameter is alpha_com (--cp alpha_com)")
        ac, cl = _closed_loop(args)
        cp_max = 25.0 if args.cp_max is None else args.cp_max
        if not args.cp_min < cp_max:
            raise InputError(f"--cp-min ({args.cp_min}) must be below --cp-max ({cp_max})")
        prob = closed_loop_problem(cl, cp_range_deg=(args.cp_min, cp_max), label=f"{ac.config}+{args.law.upper()}")
    if args.pd_depth < 0 or args.ntst < 4:
        raise InputError("--pd-depth must be >= 0 and --ntst >= 4")
    win = None if args.law is None else (args.cp_min, cp_max + 5.0)
    study = run_bifurcation(prob, periodic=args.periodic, pd_depth=args.pd_depth, ntst=args.ntst,
                            progress=None if args.json else _say, po_p_window_deg=win)
    d = study.to_json()
    if args.plot:
        from b1ctrl.report.figures import save_figure, study_figure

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


def cmd_simulate(args):
    import numpy as np

    from b1ctrl.analysis.simulation import Ramp, lco_from_history, parse_perturb, simulate
    from b1ctrl.errors import InputError
    from b1ctrl.fileio import write_atomic

    ac, cl = _closed_loop(args)
    ramp = Ramp.parse(args.ramp) if args.ramp else None
    if ramp is None and args.alpha_com is None:
        raise InputError("simulate needs --alpha-com DEG or --ramp START:END:RATE")
    x0 = None
    if args.x0:
        try:
            x0 = np.array([float(v) for v in args.x0.split(",")])
        except ValueError:
            raise InputError(f"--x0 {args.x0!r}: expected comma-separated numbers (SI) for {', '.join(cl.states)}") from None
    df = simulate(cl, alpha_com_deg=None if ramp else args.alpha_com, ramp=ramp, t_end=args.t_end, x0=x0,
                  perturb=parse_perturb(args.perturb, cl.states), method=args.method, rtol=args.rtol, atol=args.atol).to_pandas()
    if args.csv:
        write_atomic(args.csv, df.to_csv(index=False))
    tail = df["t"] >= 0.7 * df["t"].iloc[-1]
    lco = lco_from_history(df["t"][tail], df["alpha_deg"][tail])
    summary = {"t_end": float(df["t"].iloc[-1]), "samples": len(df), "nfev": df.attrs["nfev"],
               "wall_s": df.attrs["wall_s"], "method": args.method, "final_alpha_deg": float(df["alpha_deg"].iloc[-1]),
               "last30pct_alpha_max_deg": lco["max"], "last30pct_alpha_min_deg": lco["min"],
               "last30pct_period_s": lco["period"], "csv": str(args.csv) if args.csv else None}
    if args.json:
        print(json.dumps(summary, indent=1, default=float))
    else:
        print(f"{ac.config}+{args.law.upper()}: {summary['t_end']:.6g} s simulated ({args.method}, "
              f"{summary['nfev']} f-evals, {summary['wall_s']:.2f} s wall); final alpha {summary['final_alpha_deg']:.4f} deg; "
              f"last 30%: alpha in [{lco['min']:.4f}, {lco['max']:.4f}] deg, period {lco['period']:.4g} s"
              + (f"\nwrote {args.csv}" if args.csv else ""))


def register(sub, add_model_args, finite_float, positive_float):
    register_study(sub)
    s = sub.add_parser("simulate", help="closed-loop time history (solve_ivp)")
    add_model_args(s)
    s.add_argument("--law", choices=["scas-c0", "scas-c1"], required=True)
    s.add_argument("--schedule", type=Path, default=None, metavar="CSV")
    s.add_argument("--alpha-com", type=finite_float, default=None, metavar="DEG")
    s.add_argument("--ramp", default=None, metavar="START:END:RATE", help="slowly varying alpha_com, deg, deg, deg/s")
    s.add_argument("--t-end", type=positive_float, default=None, metavar="S")
    s.add_argument("--perturb", action="append", default=[], metavar="NAME=VALUE",
                   help="initial perturbation of a state (deg / deg/s for angles and rates); repeatable")
    s.add_argument("--x0", default=None, help="initial state, comma-separated SI values (overrides the trim start)")
    s.add_argument("--method", default="LSODA", choices=["LSODA", "Radau", "BDF", "DOP853", "RK45"])
    s.add_argument("--rtol", type=positive_float, default=1e-8)
    s.add_argument("--atol", type=positive_float, default=1e-10)
    s.add_argument("--csv", type=Path, default=None)
    s.set_defaults(func=cmd_simulate)

    s = sub.add_parser("bifurcate", help="continuation and bifurcation diagram (open or closed loop)")
    add_model_args(s)
    s.add_argument("--cp", choices=["delta_sht", "alpha_com"], default="delta_sht",
                   help="continuation parameter (deg); alpha_com needs --law")
    s.add_argument("--law", choices=["scas-c0", "scas-c1"], default=None)
    s.add_argument("--schedule", type=Path, default=None, metavar="CSV")
    s.add_argument("--cp-min", type=finite_float, default=-10.0, help="alpha_com window start, deg")
    s.add_argument("--cp-max", type=finite_float, default=None,
                   help="alpha_com window end, deg (default 25: past the data range, as the paper does)")
    s.add_argument("--periodic", action="store_true", help="periodic branches from every Hopf point")
    s.add_argument("--pd-depth", type=int, default=1, help="levels of period-doubling switching (default 1)")
    s.add_argument("--ntst", type=int, default=40, help="collocation mesh intervals")
    s.add_argument("--plot", type=Path, default=None, help="bifurcation diagram figure (.png/.pdf)")
    s.set_defaults(func=cmd_bifurcate)


STUDIES = ("rigid", "flexible", "scas-c0", "time-histories", "scas-c1")


def cmd_study(args):
    """One study of the paper, with its own HTML + PDF report (``report_<name>.html/.pdf``)."""
    from b1ctrl.fileio import write_atomic
    from b1ctrl.paper import augmented, unaugmented
    from b1ctrl.report import Report

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rep = Report(f"b1ctrl study: {args.name}")
    if args.name == "rigid":
        res = unaugmented.rigid_study(rep, data=args.data)
        write_atomic(out / "c0_folds.csv", res.folds.to_csv(index=False))
    elif args.name == "flexible":
        res = unaugmented.flexible_study(rep, data=args.data)
        write_atomic(out / "flexible_special_points.csv", res.special.to_csv(index=False))
    elif args.name == "scas-c0":
        res = augmented.scas_c0_study(rep, data=args.data, quick=args.quick)
        write_atomic(out / "special_points.csv", res.table5.to_csv(index=False))
        res.schedule.to_csv(out / "schedule_scas_c0.csv")
    elif args.name == "time-histories":
        c2 = augmented.scas_c0_study(None, data=args.data, quick=args.quick)
        res = augmented.time_history_study(rep, data=args.data, c2=c2, quick=args.quick)
        for k, df in res.runs.items():
            write_atomic(out / f"history_{k.split()[0]}.csv", df.to_csv(index=False))
        write_atomic(out / "history_ramp.csv", res.ramp.to_csv(index=False))
    else:
        res = augmented.scas_c1_study(rep, data=args.data, quick=args.quick)
        write_atomic(out / "scas_c1_handling_qualities.csv", res.hq.to_csv(index=False))
        res.schedule.to_csv(out / "schedule_scas_c1.csv")
    stem = f"report_{args.name.replace('-', '_')}"
    rep.write_html(out / f"{stem}.html")
    n = rep.write_pdf(out / f"{stem}.pdf")
    print(f"wrote {out / (stem + '.html')} and {out / (stem + '.pdf')} ({n} pages)")


def register_study(sub):
    s = sub.add_parser("study", help="run one study of the paper (its own HTML + PDF report)")
    s.add_argument("name", choices=STUDIES)
    s.add_argument("--out", type=Path, default=Path("reports"), metavar="DIR")
    s.add_argument("--data", type=Path, default=None, metavar="DIR")
    s.add_argument("--quick", action="store_true", help="reduced grids")
    s.set_defaults(func=cmd_study)
