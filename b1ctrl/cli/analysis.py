"""CLI subcommands of the analysis layer: ``bifurcate`` and ``simulate``."""
from __future__ import annotations

import math
import sys
from pathlib import Path

from b1ctrl.cli.contract import bounded_float, bounded_int, probe_spec
from b1ctrl.fileio import json_dumps

__all__ = ["register"]


def _homoclinic_tol_rad(deg):
    """``--homoclinic-tol`` (deg; None: the default, 0: off) as run_bifurcation's ``homoclinic_tol`` (rad)."""
    from b1ctrl.analysis.bifurcation import HOMOCLINIC_TOL

    if deg is None:
        return HOMOCLINIC_TOL
    return math.radians(deg) if deg > 0 else None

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

    if args.law is None:
        ac = aircraft(args.config, stiffness=args.stiffness, data=args.data, extrapolate=args.extrapolate)
        prob = open_loop_problem(ac)
    else:
        ac, cl = _closed_loop(args)
        cp_max = 25.0 if args.cp_max is None else args.cp_max
        prob = closed_loop_problem(cl, cp_range_deg=(args.cp_min, cp_max), label=f"{ac.config}+{args.law.upper()}")
    win = None if args.law is None else (args.cp_min, cp_max + 5.0)
    study = run_bifurcation(prob, periodic=args.periodic, pd_depth=args.pd_depth, ntst=args.ntst,
                            period_max=args.period_max, homoclinic_tol=_homoclinic_tol_rad(args.homoclinic_tol),
                            progress=None if args.json else _say, po_p_window_deg=win,
                            lco_probes=args.lco_probe or ())
    d = study.to_json()
    if args.plot:
        from b1ctrl.report.figures import save_figure, study_figure

        save_figure(study_figure(study, title=f"{prob.label}: bifurcation diagram"), args.plot)
    if args.json:
        print(json_dumps(d))
        return
    print(f"{prob.label}: continuation in {prob.cp_name} ({d['branches'][0]['status']})")
    for s in d["special_points"]:
        extra = ""
        if s["type"] == "HB":
            # a missing l1 (None/NaN) is no evidence of a subcritical Hopf
            l1 = s["l1"]
            crit = ("criticality not computed" if l1 is None or l1 != l1 else
                    "supercritical" if l1 < 0 else "subcritical")
            l1_txt = "-" if l1 is None or l1 != l1 else f"{l1:.3g}"
            per = "-" if s["period_s"] is None else f"{s['period_s']:.4g}"
            extra = f", period {per} s, l1 = {l1_txt} ({crit})"
        a = f"{s['alpha_deg']:.4f}" if s["alpha_deg"] is not None else "-"
        print(f"  {s['type']:<4s} {prob.cp_name} = {s['cp']:.4f} deg, alpha = {a} deg{extra}  [{s['branch']}]")
    if args.plot:
        print(f"wrote {args.plot}")


def cmd_simulate(args):
    import numpy as np

    from b1ctrl.analysis.simulation import Ramp, lco_from_history, parse_perturb, simulate
    from b1ctrl.errors import InputError, LimitError
    from b1ctrl.fileio import write_atomic

    # every argument is checked before the (possibly long) model build and run
    ramp = Ramp.parse(args.ramp) if args.ramp else None
    x0 = None
    if args.x0:
        try:
            x0 = np.array([float(v) for v in args.x0.split(",")])
        except ValueError:
            raise InputError(f"--x0 {args.x0!r}: expected comma-separated numbers (SI), one per closed-loop "
                             "state") from None
    ac, cl = _closed_loop(args)
    if x0 is not None and x0.size != len(cl.states):
        raise InputError(f"--x0 has {x0.size} values, {ac.config}+{args.law.upper()} has {len(cl.states)} states "
                         f"({', '.join(cl.states)})")
    perturb = parse_perturb(args.perturb, cl.states)
    if ramp is None and args.t_end is None:
        raise InputError("simulate --alpha-com needs --t-end S (seconds to simulate)")
    df = simulate(cl, alpha_com_deg=None if ramp else args.alpha_com, ramp=ramp, t_end=args.t_end, x0=x0,
                  perturb=perturb, method=args.method, rtol=args.rtol, atol=args.atol,
                  max_steps=args.max_steps, max_wall_s=args.max_wall).to_pandas()
    if args.csv and len(df):
        write_atomic(args.csv, df.to_csv(index=False))
    if df.attrs["status"] != 0:
        kept = f"; the {len(df)} samples up to the stop were written to {args.csv}" if args.csv and len(df) else ""
        raise LimitError(f"simulation stopped: {df.attrs['message']}{kept}")
    tail = df["t"] >= 0.7 * df["t"].iloc[-1]
    lco = lco_from_history(df["t"][tail], df["alpha_deg"][tail])
    summary = {"t_end": float(df["t"].iloc[-1]), "samples": len(df), "nfev": df.attrs["nfev"],
               "steps": df.attrs["steps"], "wall_s": df.attrs["wall_s"], "method": df.attrs["method"],
               "final_alpha_deg": float(df["alpha_deg"].iloc[-1]),
               "last30pct_alpha_max_deg": lco["max"], "last30pct_alpha_min_deg": lco["min"],
               "last30pct_period_s": lco["period"], "csv": str(args.csv) if args.csv else None}
    if args.json:
        print(json_dumps(summary))
    else:
        per = f"{lco['period']:.4g} s" if lco["period"] == lco["period"] else "none (no oscillation)"
        print(f"{ac.config}+{args.law.upper()}: {summary['t_end']:.6g} s simulated ({summary['method']}, "
              f"{summary['nfev']} f-evals, {summary['wall_s']:.2f} s wall); final alpha {summary['final_alpha_deg']:.4f} deg; "
              f"last 30%: alpha in [{lco['min']:.4f}, {lco['max']:.4f}] deg, period {per}"
              + (f"\nwrote {args.csv}" if args.csv else ""))


def register(sub, add_model_args, finite_float, positive_float):
    from b1ctrl.laws.definitions import LAWS

    register_study(sub)
    s = sub.add_parser("simulate", help="closed-loop time history (solve_ivp)")
    add_model_args(s)
    s.add_argument("--law", choices=list(LAWS), required=True)
    s.add_argument("--schedule", type=Path, default=None, metavar="CSV")
    s.add_argument("--alpha-com", type=bounded_float("angle"), default=None, metavar="DEG",
                   help="constant commanded alpha, deg (-90..90)")
    s.add_argument("--ramp", default=None, metavar="START:END:RATE",
                   help="slowly varying alpha_com, deg, deg, deg/s (|RATE| 1e-9..100, duration <= 1e6 s)")
    s.add_argument("--t-end", type=bounded_float("t_end"), default=None, metavar="S",
                   help="simulated time, s (0 < S <= 1e6; default with --ramp: its duration)")
    s.add_argument("--perturb", action="append", default=[], metavar="NAME=VALUE",
                   help="initial perturbation of a state (deg / deg/s for angles and rates); repeatable")
    s.add_argument("--x0", default=None, help="initial state, comma-separated SI values (overrides the trim start; "
                                               "angles and rates within 90 deg, other states within 1e3)")
    s.add_argument("--method", default="auto", choices=["auto", "LSODA", "Radau", "BDF", "DOP853", "RK45"],
                   help="integrator (default auto: DOP853 compiled with the closed loop where numba is on, else LSODA)")
    s.add_argument("--rtol", type=bounded_float("rtol"), default=1e-8, help="relative tolerance, 1e-13..1e-2")
    s.add_argument("--atol", type=bounded_float("atol"), default=1e-10, help="absolute tolerance, 1e-16..1e-2")
    s.add_argument("--max-steps", type=bounded_int("max_steps"), default=5_000_000,
                   help="step guard: stop after this many integrator steps (1000..1e8, default 5e6)")
    s.add_argument("--max-wall", type=bounded_float("max_wall"), default=600.0, metavar="S",
                   help="wall-clock guard, s (0 < S <= 86400, default 600)")
    s.add_argument("--csv", type=Path, default=None)
    s.set_defaults(func=cmd_simulate)

    s = sub.add_parser("bifurcate", help="continuation and bifurcation diagram (open or closed loop)")
    add_model_args(s)
    s.add_argument("--cp", choices=["delta_sht", "alpha_com"], default="delta_sht",
                   help="continuation parameter (deg); alpha_com needs --law")
    s.add_argument("--law", choices=list(LAWS), default=None)
    s.add_argument("--schedule", type=Path, default=None, metavar="CSV")
    s.add_argument("--cp-min", type=bounded_float("angle"), default=None,
                   help="alpha_com window start, deg (with --law; default -10)")
    s.add_argument("--cp-max", type=bounded_float("angle"), default=None,
                   help="alpha_com window end, deg (with --law; default 25: past the data range, as the paper does)")
    s.add_argument("--periodic", action="store_true", help="periodic branches from every Hopf point")
    s.add_argument("--pd-depth", type=bounded_int("pd_depth"), default=None,
                   help="levels of period-doubling switching, 0..4 (with --periodic; default 1)")
    s.add_argument("--ntst", type=bounded_int("ntst"), default=None,
                   help="collocation mesh intervals, 4..400 (with --periodic; default 40)")
    s.add_argument("--period-max", type=bounded_float("period_max"), default=None, metavar="S",
                   help="periodic branches stop beyond this period, s (with --periodic; default 200: branches "
                        "snaking towards a homoclinic orbit fold again with every extra cycle; the paper job uses 30)")
    s.add_argument("--homoclinic-tol", type=bounded_float("homoclinic_tol"), default=None, metavar="DEG",
                   help="a periodic branch whose period grows by half while the parameter stays within this band "
                        "ends at a homoclinic orbit, deg (with --periodic; default 0.0057 = 1e-4 rad; 0: off, only "
                        "--period-max ends it)")
    s.add_argument("--lco-probe", type=probe_spec, action="append", default=None, metavar="ALPHA[:KICK]",
                   help="simulate the closed loop at alpha_com ALPHA from the trim plus an alpha kick (deg, default "
                        "8) for 300 s and continue the cycle it settles on (families no Hopf point leads to, "
                        "e.g. isolas); repeatable; with --periodic and --law")
    s.add_argument("--plot", type=Path, default=None, help="bifurcation diagram figure (.png/.pdf)")
    s.set_defaults(func=cmd_bifurcate)


STUDIES = ("rigid", "flexible", "scas-c0", "time-histories", "scas-c1", "control-laws")


def cmd_study(args):
    """One study of the paper, with its own HTML + PDF report (``report_<name>.html/.pdf``)."""
    from b1ctrl.aircraft import Fleet
    from b1ctrl.aircraft.datafiles import load_data
    from b1ctrl.fileio import write_atomic
    from b1ctrl.paper import augmented, products, unaugmented
    from b1ctrl.report import Report
    from b1ctrl.report.dataproducts import DataProducts
    from b1ctrl.report.document import data_provenance
    from b1ctrl.version import __version__

    out = Path(args.out)
    data = load_data(args.data, need_elastic=args.name != "rigid")   # inputs first: no empty folder for a typo
    out.mkdir(parents=True, exist_ok=True)
    fleet = Fleet(data)
    rep = Report(f"b1ctrl study: {args.name}", provenance=f"b1ctrl {__version__}; {data_provenance(fleet)}")
    dp = DataProducts(out)
    if args.name == "rigid":
        products.write_rigid(dp, unaugmented.rigid_study(rep, data=fleet), fleet)
    elif args.name == "flexible":
        products.write_flexible(dp, unaugmented.flexible_study(rep, data=fleet), fleet)
    elif args.name == "scas-c0":
        res = augmented.scas_c0_study(rep, data=fleet, quick=args.quick)
        products.write_scas_c0(dp, res)
        res.schedule.to_csv(out / "schedule_scas_c0.csv")
    elif args.name == "time-histories":
        c2 = augmented.scas_c0_study(None, data=fleet, quick=args.quick)
        products.write_time_histories(dp, augmented.time_history_study(rep, data=fleet, c2=c2, quick=args.quick))
    elif args.name == "control-laws":
        from b1ctrl.paper.control_laws_comparison import control_laws_comparison

        res = control_laws_comparison(rep, data=args.data, quick=args.quick)
        for name in ("margins", "hq", "flexibility"):
            write_atomic(out / f"control_laws_{name}.csv", getattr(res, name).to_csv(index=False))
    else:
        res = augmented.scas_c1_study(rep, data=fleet, quick=args.quick)
        products.write_scas_c1(dp, res)
        res.schedule.to_csv(out / "schedule_scas_c1.csv")
    rep.section("Appendix: data dictionary")
    rep.table(dp.column_table(), "Columns of every CSV file written by this study")
    write_atomic(out / "data_dictionary.csv",
                 dp.dictionary().rename(columns=lambda c: f"{c} [-]").to_csv(index=False))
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
