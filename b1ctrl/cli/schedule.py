"""Subcommands of the control-law (and later continuation/simulation) layers.

:func:`register` is called by :func:`b1ctrl.cli.build_parser`; each layer adds its subparsers in
its own ``_register_<name>`` function so the file merges trivially.
"""
from __future__ import annotations

import time
from pathlib import Path

from b1ctrl.cli.contract import bounded_float
from b1ctrl.fileio import json_dumps

__all__ = ["register"]


def register(sub, add_model_args, finite_float, positive_float):
    """Add the subcommands of this module to the ``b1ctrl`` subparsers ``sub``."""
    _register_schedule(sub, add_model_args, finite_float, positive_float)


# ---- schedule -----------------------------------------------------------------------------------
def _register_schedule(sub, add_model_args, finite_float, positive_float):
    from b1ctrl.laws import DEFAULT_RANGE_DEG, DEFAULT_STEP_DEG, INTEGRATOR_EIG, LAWS
    from b1ctrl.laws.schedule import INTERPOLATIONS

    s = sub.add_parser("schedule", help="design a SCAS gain schedule over alpha_com (eigenstructure assignment)",
                       description="Eigenstructure-assignment gains of SCAS-C0 (Sec. V.A) or SCAS-C1 (Sec. V.B) "
                                   "at alpha_com breakpoints, written as a gain-schedule CSV "
                                   "(docs/control_laws.md).")
    s.add_argument("--law", required=True, choices=list(LAWS), help="control law")
    s.add_argument("--design", default=None, metavar="CFG",
                   help="design configuration (default: the law's, C0 / C1 / C2 / C1 x k_d for scas-rb)")
    s.add_argument("--out", type=Path, default=None, metavar="FILE.csv", help="schedule file to write (atomic)")
    s.add_argument("--alpha-min", type=bounded_float("angle"), default=DEFAULT_RANGE_DEG[0], metavar="DEG",
                   help=f"first alpha_com breakpoint, deg (-90..90, default {DEFAULT_RANGE_DEG[0]:g})")
    s.add_argument("--alpha-max", type=bounded_float("angle"), default=DEFAULT_RANGE_DEG[1], metavar="DEG",
                   help=f"last alpha_com breakpoint, deg (-90..90, default {DEFAULT_RANGE_DEG[1]:g})")
    s.add_argument("--step", type=bounded_float("step"), default=DEFAULT_STEP_DEG, metavar="DEG",
                   help=f"breakpoint spacing, deg (0.01..30, at most 3001 breakpoints; default {DEFAULT_STEP_DEG:g})")
    s.add_argument("--interpolation", choices=list(INTERPOLATIONS), default="cubic",
                   help="interpolation of the gains in alpha_com recorded in the file (default cubic)")
    s.add_argument("--integrator-eig", type=bounded_float("integrator_eig"), default=INTEGRATOR_EIG, metavar="1/S",
                   help=f"integrator eigenvalue, -100..0 exclusive (default {INTEGRATOR_EIG:g})")
    s.add_argument("--stiffness", type=bounded_float("stiffness"), default=None,
                   help="design on C1 with the modal frequencies scaled by this factor (0.01..100)")
    s.add_argument("--data", type=Path, default=None, metavar="DIR",
                   help="data directory to load instead of the bundled B-1-like data")
    s.add_argument("--no-extrapolate", dest="extrapolate", action="store_false",
                   help="refuse alpha outside the aerodynamic tables instead of extrapolating linearly")
    s.add_argument("--json", action="store_true", help="machine-readable summary")
    s.set_defaults(func=cmd_schedule)


def cmd_schedule(args):
    """``b1ctrl schedule``: design, write, summarise."""
    from b1ctrl.aircraft.model import aircraft
    from b1ctrl.errors import InputError
    from b1ctrl.laws import default_grid, design_schedule, get_law

    law = get_law(args.law)
    cfg = (args.design or law.design_config).upper()
    if law.elastic_feedback and cfg == "C0":
        raise InputError(f"{law.name} feeds back the elastic states; design it on a flexible configuration "
                         f"(--design C1 or C2), not C0")
    stiff = args.stiffness
    if stiff is None and args.design is None:
        stiff = law.design_stiffness              # SCAS-RB is designed on C1 x k_d
    ac = aircraft(cfg, stiffness=stiff, data=args.data, extrapolate=args.extrapolate)
    grid = default_grid(args.alpha_min, args.alpha_max, args.step)
    t0 = time.perf_counter()
    sch = design_schedule(law, ac, grid, integrator_eig=args.integrator_eig, interpolation=args.interpolation)
    dt = time.perf_counter() - t0
    if args.out is not None:
        sch.to_csv(args.out)
    summ = sch.summary()
    summ["build_seconds"] = dt
    summ["out"] = str(args.out) if args.out is not None else None
    if args.json:
        print(json_dumps(summ))
        return
    lines = [f"{law.name} designed on {ac.config}: {summ['n_breakpoints']} breakpoints, alpha_com "
             f"{grid[0]:g}..{grid[-1]:g} deg, {dt:.2f} s",
             f"  max relative eigenvalue error {summ['max_eig_rel_err']:.2e}, cond(V) <= {summ['cond_V_max']:.4g}, "
             f"||K|| <= {summ['gain_norm_max']:.4g}, actuator roots Re <= {summ['max_unassigned_real']:.4g}"]
    for k, (lo, hi) in summ["gain_ranges"].items():
        lines.append(f"  {k:<34s} {lo: .5g} .. {hi: .5g}")
    if args.out is not None:
        lines.append(f"wrote {args.out}")
    print("\n".join(lines))
