"""Closed-loop operating point of ``b1ctrl linearize/modes --law ... --alpha-com DEG``."""
from __future__ import annotations

import math

import numpy as np

from b1ctrl.aircraft import aircraft
from b1ctrl.errors import InputError
from b1ctrl.laws import GainSchedule, closed_loop

__all__ = ["closed_loop_cli_linearize"]


def closed_loop_cli_linearize(args):
    """Back end of ``b1ctrl linearize/modes --law ... --alpha-com DEG [--schedule FILE]``.

    Returns
    -------
    (control.StateSpace, dict)
        The closed-loop linearization (input alpha_com, outputs = states) and an info dict
        (``alpha_deg``, ``alpha_com_deg``, ``delta_sht_deg``, ``delta_cv_deg``, ``q_degps``, gains...).
    """
    if getattr(args, "alpha_com", None) is None:
        raise InputError(f"--law {args.law} needs --alpha-com DEG (the commanded angle of attack)")
    if getattr(args, "alpha", None) is not None or getattr(args, "delta_sht", None) is not None:
        raise InputError("with --law the operating point is set by --alpha-com; drop --alpha/--delta-sht")
    ac = aircraft(args.config, stiffness=args.stiffness, data=args.data, extrapolate=args.extrapolate)
    sched = getattr(args, "schedule", None)
    cl = closed_loop(ac, args.law, sched if sched is not None else "on-the-fly")
    a = float(args.alpha_com)
    x, res = cl.trim(a)
    sys_ = cl.linearize(a, x=x)
    st = cl.states
    u = np.zeros(2)
    u[cl.act_in] = x[cl.act_idx]
    prov = cl.provider
    info = {
        "config": ac.config,
        "law": cl.law.name,
        "design_config": getattr(prov, "design_config", None),
        "schedule": str(sched) if sched is not None else "on-the-fly",
        "alpha_com_deg": a,
        "alpha_deg": math.degrees(x[0]),
        "q_degps": math.degrees(x[1]),
        "delta_sht_deg": math.degrees(u[0]),
        "delta_cv_deg": math.degrees(u[1]),
        "integrator": float(x[st.index("integrator")]),
        "residual": res,
        "in_validity_range": bool(ac.in_validity(x[0])),
        "gains": cl.gains(a),
        "states": {s: (math.degrees(v) if s in ("alpha", "q", "delta_sht", "delta_cv") else float(v))
                   for s, v in zip(st, x)},
    }
    if isinstance(prov, GainSchedule):
        lo, hi = prov.range_deg
        if not lo <= a <= hi:
            info["note"] = f"alpha_com outside the schedule {lo:g}..{hi:g} deg: gains clipped"
    return sys_, info
