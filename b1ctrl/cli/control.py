"""``b1ctrl margins`` and ``b1ctrl hq``: loop margins and short-period handling qualities of a closed loop."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

__all__ = ["register", "cmd_margins", "cmd_hq", "json_clean"]


def json_clean(obj):
    """Replace non-finite floats by None (JSON has no NaN/inf) and numpy scalars by Python ones.

    Parameters
    ----------
    obj : object
        Nested dicts/lists of numbers, strings, booleans.
    """
    if isinstance(obj, dict):
        return {str(k): json_clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_clean(v) for v in obj]
    if isinstance(obj, (np.bool_, bool)):
        return bool(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        return v if math.isfinite(v) else None
    return obj


def _closed_loop(args):
    from b1ctrl.aircraft.model import aircraft
    from b1ctrl.laws import closed_loop

    ac = aircraft(args.config, stiffness=args.stiffness, data=args.data, extrapolate=args.extrapolate)
    return closed_loop(ac, args.law, args.schedule if args.schedule is not None else "on-the-fly")


def register(sub, add_model_args, finite_float, positive_float):
    """Add the ``margins`` and ``hq`` subcommands.

    Parameters
    ----------
    sub : argparse subparsers action
        Where the commands are added.
    add_model_args : callable
        Adds ``--config --stiffness --data --no-extrapolate --json``.
    finite_float, positive_float : callable
        argparse types.
    """
    from b1ctrl.laws.definitions import LAWS
    from b1ctrl.linear.hq import CATEGORIES, CLASSES

    s = sub.add_parser("margins", help="loop margins (gain, phase, delay, disk) of a closed loop at one alpha_com",
                       description="Single-loop gain/phase/delay margins with the loop broken at each actuator "
                                   "input and each sensor, and the balanced disk margin at the actuator inputs "
                                   "(MIL-F-9490D: 6 dB / 45 deg).")
    add_model_args(s)
    s.add_argument("--law", choices=list(LAWS), required=True, help="control law")
    s.add_argument("--alpha-com", type=finite_float, required=True, metavar="DEG", help="commanded alpha, deg")
    s.add_argument("--schedule", type=Path, metavar="CSV", help="gain schedule (default: designed at alpha_com)")
    s.add_argument("--at", choices=["input", "output", "both"], default="both",
                   help="break the loop at the actuator inputs, the sensors, or both (default)")
    s.add_argument("--others", choices=["closed", "open"], default="closed",
                   help="state of the loops not broken (default closed: loop-at-a-time)")
    s.add_argument("--plot", type=Path, metavar="FILE", help="Bode + Nichols figure of the actuator loops")
    s.set_defaults(func=cmd_margins)

    s = sub.add_parser("hq", help="short-period handling qualities along alpha_com (MIL-F-8785C)",
                       description="Short period tracked along alpha_com (participation + subspace MAC), "
                                   "damping, CAP and frequency floor against MIL-F-8785C.")
    add_model_args(s)
    s.add_argument("--law", choices=list(LAWS), required=True, help="control law")
    s.add_argument("--category", choices=list(CATEGORIES), default="A", help="flight-phase category (default A)")
    s.add_argument("--class", dest="aircraft_class", choices=list(CLASSES), default="III",
                   help="aircraft class (default III, the B-1)")
    s.add_argument("--alpha-min", type=finite_float, default=-10.0, metavar="DEG")
    s.add_argument("--alpha-max", type=finite_float, default=20.0, metavar="DEG")
    s.add_argument("--step", type=positive_float, default=1.0, metavar="DEG")
    s.add_argument("--schedule", type=Path, metavar="CSV", help="gain schedule (default: designed at each alpha_com)")
    s.set_defaults(func=cmd_hq)


def cmd_margins(args):
    """``b1ctrl margins``."""
    from b1ctrl.linear.margins import loop_frd, loop_margins, loop_model

    cl = _closed_loop(args)
    at = ("input", "output") if args.at == "both" else (args.at,)
    lm = loop_model(cl, args.alpha_com)
    r = loop_margins(cl, args.alpha_com, at=at, others=args.others, x=lm.x)
    keys = ("break", "at", "others", "gain_margin_db", "phase_margin_deg", "delay_margin_s", "gain_crossover_radps",
            "phase_crossover_radps", "open_loop_unstable_poles", "meets_mil_f_9490d")
    out = {"config": cl.aircraft.config, "law": cl.law.name, "alpha_com_deg": float(args.alpha_com),
           "closed_loop_stable": r["closed_loop_stable"],
           "loops": [{k: lp[k] for k in keys} for lp in r["loops"]],
           "disk_margin": {k: r["disk_margin"][k] for k in ("alpha", "gain_db", "phase_deg", "frequency_radps")},
           "requirement": {"gain_margin_db": 6.0, "phase_margin_deg": 45.0, "source": "MIL-F-9490D"}}
    if args.plot is not None:
        from b1ctrl.report.control_figures import margins_figure
        from b1ctrl.report.figures import save_figure

        fig = margins_figure(loop_frd(lm, "input", args.others), [lp for lp in r["loops"] if lp["at"] == "input"],
                             f"{cl.name} at alpha_com = {args.alpha_com:g} deg, loops broken at the actuator inputs")
        save_figure(fig, args.plot)
        out["plot"] = str(args.plot)
    if args.json:
        print(json.dumps(json_clean(out), indent=1))
        return

    def f(v, fmt):
        return "-" if v is None or not math.isfinite(v) else format(v, fmt)

    lines = [f"loop margins of {cl.name} at alpha_com = {args.alpha_com:g} deg (others {args.others}; "
             f"closed loop {'stable' if r['closed_loop_stable'] else 'UNSTABLE'}); requirement 6 dB / 45 deg",
             f"  {'break':<10s} {'at':<6s} {'GM dB':>8s} {'w_pc':>8s} {'PM deg':>8s} {'w_gc':>8s} {'delay s':>8s}  ok"]
    for lp in r["loops"]:
        lines.append(f"  {lp['break']:<10s} {lp['at']:<6s} {f(lp['gain_margin_db'], '8.2f')} "
                     f"{f(lp['phase_crossover_radps'], '8.3f')} {f(lp['phase_margin_deg'], '8.2f')} "
                     f"{f(lp['gain_crossover_radps'], '8.3f')} {f(lp['delay_margin_s'], '8.4f')}  "
                     f"{'yes' if lp['meets_mil_f_9490d'] else 'no'}")
    d = r["disk_margin"]
    lines.append(f"  disk margin at the actuator inputs (balanced): alpha = {d['alpha']:.4f}, "
                 f"+-{f(d['gain_db'], '.2f')} dB, +-{d['phase_deg']:.2f} deg")
    if args.plot is not None:
        lines.append(f"wrote {args.plot}")
    print("\n".join(lines))


def cmd_hq(args):
    """``b1ctrl hq``."""
    from b1ctrl.laws import default_grid
    from b1ctrl.linear.hq import hq_table

    cl = _closed_loop(args)
    grid = default_grid(args.alpha_min, args.alpha_max, args.step)
    h = hq_table(cl, grid, category=args.category, aircraft_class=args.aircraft_class)
    cols = ["alpha_com_deg", "sp_real", "sp_imag", "sp_kind", "sp_wn_radps", "sp_zeta", "n_alpha_g_per_rad", "cap",
            "level_zeta", "level_cap", "level_wn", "level", "limiting_criterion", "sp_rigid_share", "sp_mac"]
    rows = h[cols].to_dict(orient="records")
    out = {"config": cl.aircraft.config, "law": cl.law.name, "category": args.category,
           "class": args.aircraft_class, "standard": "MIL-F-8785C", "rows": rows}
    if args.json:
        print(json.dumps(json_clean(out), indent=1))
        return
    lines = [f"short-period handling qualities of {cl.name}, MIL-F-8785C Class {args.aircraft_class}, "
             f"Category {args.category}",
             f"  {'alpha_com':>9s} {'eigenvalue':>20s} {'wn':>6s} {'zeta':>6s} {'CAP':>7s} level  limiting"]
    for r in rows:
        lam = f"{r['sp_real']:.3f} +- {r['sp_imag']:.3f}i" if r["sp_kind"] == "complex" else "real pair"
        cap = "-" if not math.isfinite(r["cap"]) else f"{r['cap']:.3f}"
        lines.append(f"  {r['alpha_com_deg']:9.2f} {lam:>20s} {r['sp_wn_radps']:6.3f} {r['sp_zeta']:6.3f} "
                     f"{cap:>7s} {int(r['level']):5d}  {r['limiting_criterion']}")
    print("\n".join(lines))
