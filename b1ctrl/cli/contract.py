"""The command-line option contract: accepted ranges, and which options go together.

Every size, count, duration, tolerance and angle option has a documented range (:data:`RANGES`,
also in README "Error handling"), checked by the argument parser before any work starts. Options
that conflict or that a command would silently ignore are refused by :func:`check`, which
:func:`b1ctrl.cli.main` calls right after parsing. Both give one line on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

from b1ctrl.errors import InputError

__all__ = ["RANGES", "bounded_float", "bounded_int", "check", "resolve_defaults", "check_outputs"]

#: option -> (low, high, low exclusive, unit). Angles span the model's +-90 deg; counts are sized
#: so that the largest request runs in seconds and megabytes, not hours and gigabytes.
RANGES = {
    "angle": (-90.0, 90.0, False, "deg"),
    "stiffness": (0.01, 100.0, False, "factor on the C1 frequencies"),
    "rlocus_n": (2, 20000, False, "gains"),
    "migration_n": (2, 2001, False, "trims"),
    "gain": (-1e6, 1e6, False, "feedback gain (SI)"),
    "ntst": (4, 400, False, "collocation intervals"),
    "pd_depth": (0, 4, False, "levels"),
    "period_max": (0.0, 1e4, True, "s"),
    "homoclinic_tol": (0.0, 10.0, False, "deg (0: off)"),
    "t_end": (0.0, 1e6, True, "s"),
    "rtol": (1e-13, 1e-2, False, ""),
    "atol": (1e-16, 1e-2, False, ""),
    "max_steps": (1000, 100_000_000, False, "integrator steps"),
    "max_wall": (0.0, 86400.0, True, "s"),
    "step": (0.01, 30.0, False, "deg"),
    "integrator_eig": (-100.0, 0.0, False, "1/s (negative)"),
}
#: most breakpoints a schedule grid may have (0.01 deg over -10..20 deg is 3001)
MAX_BREAKPOINTS = 3001


def _describe(key):
    lo, hi, open_lo, unit = RANGES[key]
    span = f"> {lo:g} and <= {hi:g}" if open_lo else f"in {lo:g}..{hi:g}"
    return f"{span}{' ' + unit if unit else ''}"


def finite_float(text):
    """argparse type: a finite float (rejects nan, inf and non-numbers with a clear message).

    Parameters
    ----------
    text : str
        The option's value.
    """
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def probe_spec(text):
    """argparse type: ``ALPHA_COM[:KICK]`` in deg (kick default 8, |kick| <= 30), both finite.

    Parameters
    ----------
    text : str
        The option's value.
    """
    parts = str(text).split(":")
    if len(parts) not in (1, 2) or not all(parts):
        raise argparse.ArgumentTypeError(f"{text!r}: expected ALPHA_COM or ALPHA_COM:KICK (deg), e.g. 13:8")
    a = finite_float(parts[0])
    k = finite_float(parts[1]) if len(parts) == 2 else 8.0
    if abs(a) > 90.0:
        raise argparse.ArgumentTypeError(f"{text!r}: alpha_com must lie within -90..90 deg")
    if abs(k) > 30.0:
        raise argparse.ArgumentTypeError(f"{text!r}: the alpha kick must lie within -30..30 deg")
    return (a, k)


def bounded_float(key):
    """argparse type: a finite float inside ``RANGES[key]``.

    Parameters
    ----------
    key : str
        Entry of :data:`RANGES`.
    """
    lo, hi, open_lo, unit = RANGES[key]

    def conv(text):
        v = finite_float(text)
        if (v <= lo if open_lo else v < lo) or v > hi:
            raise argparse.ArgumentTypeError(f"{text} outside the accepted range: must be {_describe(key)}")
        return v

    conv.__name__ = f"number ({_describe(key)})"
    return conv


def bounded_int(key):
    """argparse type: an integer inside ``RANGES[key]``.

    Parameters
    ----------
    key : str
        Entry of :data:`RANGES`.
    """
    lo, hi, _, unit = RANGES[key]

    def conv(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{text} outside the accepted range: must be {_describe(key)}")
        return v

    conv.__name__ = f"integer ({_describe(key)})"
    return conv


def _given(args, name):
    return getattr(args, name, None) is not None


def _refuse(msg):
    raise InputError(msg)


def resolve_defaults(args):
    """Fill the defaults that depend on other options (after :func:`check`).

    ``--config`` defaults to C0, or C1 when ``--stiffness`` is given; ``--delta-cv`` to 0; the
    periodic-branch options to their documented defaults.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments (modified in place).
    """
    if hasattr(args, "config") and args.config is None:
        cfg = "C1" if getattr(args, "stiffness", None) is not None else "C0"
        args.config = [cfg] if getattr(args, "multi_config", False) else cfg
    if hasattr(args, "delta_cv") and args.delta_cv is None:
        args.delta_cv = 0.0
    if getattr(args, "command", None) == "bifurcate":
        args.pd_depth = 1 if args.pd_depth is None else args.pd_depth
        args.ntst = 40 if args.ntst is None else args.ntst
        args.period_max = 200.0 if args.period_max is None else args.period_max
        args.cp_min = -10.0 if args.cp_min is None else args.cp_min
    return args


def check(args):
    """Refuse conflicting or inapplicable options (:class:`InputError`, one line).

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments of one subcommand.
    """
    cmd = getattr(args, "command", None)
    cfgs = args.config if isinstance(getattr(args, "config", None), list) else [getattr(args, "config", None)]
    if _given(args, "stiffness"):
        for c in cfgs:
            if c is not None and str(c).upper() in ("C0", "C2"):
                _refuse(f"--stiffness scales the C1 modal frequencies; it does not apply to --config {c} "
                        "(use --config C1, or drop --stiffness)")
    if cmd in ("trim", "bode", "rlocus") and _given(args, "alpha_guess") and not _given(args, "delta_sht"):
        _refuse("--alpha-guess picks among the trims of a given --delta-sht; it does not apply with --alpha")
    if cmd in ("linearize", "modes"):
        if _given(args, "law"):
            for opt in ("alpha", "delta_sht", "alpha_guess", "delta_cv"):
                if _given(args, opt):
                    _refuse(f"--{opt.replace('_', '-')} does not apply with --law: the closed-loop operating point "
                            "is set by --alpha-com")
            if not _given(args, "alpha_com"):
                _refuse(f"--law {args.law} needs --alpha-com DEG (the commanded angle of attack)")
        else:
            for opt in ("alpha_com", "schedule"):
                if _given(args, opt):
                    _refuse(f"--{opt.replace('_', '-')} applies only to the closed loop (add --law scas-c0 or "
                            "scas-c1)")
            if not (_given(args, "alpha") or _given(args, "delta_sht")):
                _refuse(f"{cmd} needs --alpha or --delta-sht (or --law with --alpha-com)")
            if _given(args, "alpha_guess") and not _given(args, "delta_sht"):
                _refuse("--alpha-guess picks among the trims of a given --delta-sht; it does not apply with --alpha")
    if cmd == "simulate":
        if _given(args, "ramp") and _given(args, "alpha_com"):
            _refuse("give --alpha-com (constant command) or --ramp START:END:RATE, not both")
        if not (_given(args, "ramp") or _given(args, "alpha_com")):
            _refuse("simulate needs --alpha-com DEG or --ramp START:END:RATE")
        if _given(args, "alpha_com") and not _given(args, "t_end"):
            _refuse("simulate --alpha-com needs --t-end S (seconds to simulate)")
    if cmd == "bifurcate":
        if not _given(args, "law"):
            for opt in ("cp_min", "cp_max", "schedule"):
                if _given(args, opt):
                    _refuse(f"--{opt.replace('_', '-')} applies only to the closed loop (--law ... --cp alpha_com); "
                            "the open-loop continuation in delta_sht runs over the whole table")
            if args.cp != "delta_sht":
                _refuse("--cp alpha_com needs a control law (--law scas-c0 or scas-c1)")
        elif args.cp != "alpha_com":
            _refuse("with --law the continuation parameter is alpha_com (add --cp alpha_com)")
        if _given(args, "law"):
            lo = -10.0 if args.cp_min is None else args.cp_min
            hi = 25.0 if args.cp_max is None else args.cp_max
            if not lo < hi:
                _refuse(f"--cp-min ({lo:g}) must be below --cp-max ({hi:g})")
        if getattr(args, "lco_probe", None) and not _given(args, "law"):
            _refuse("--lco-probe simulates a closed loop: add --law (and --cp alpha_com)")
        if not args.periodic:
            for opt in ("pd_depth", "ntst", "lco_probe", "period_max", "homoclinic_tol"):
                if _given(args, opt):
                    _refuse(f"--{opt.replace('_', '-')} applies only to periodic branches (add --periodic)")
    if cmd == "rlocus" and not args.k_min < args.k_max:
        _refuse(f"--k-min ({args.k_min:g}) must be below --k-max ({args.k_max:g})")
    if cmd in ("migration", "schedule") and not args.alpha_min < args.alpha_max:
        _refuse(f"--alpha-min ({args.alpha_min:g}) must be below --alpha-max ({args.alpha_max:g})")
    if cmd == "schedule":
        n = math.floor((args.alpha_max - args.alpha_min) / args.step + 1e-9) + 1
        if n + 1 > MAX_BREAKPOINTS:
            _refuse(f"--step {args.step:g} over {args.alpha_min:g}..{args.alpha_max:g} deg gives {n} breakpoints; "
                    f"at most {MAX_BREAKPOINTS} are accepted (raise --step)")
        if _given(args, "stiffness") and args.design is not None and args.design.upper() != "C1":
            _refuse(f"--stiffness scales the C1 modal frequencies; it does not apply to --design {args.design}")
    return args


def check_outputs(args):
    """Check every output path of a command before the computation starts.

    Parameters
    ----------
    args : argparse.Namespace
        Parsed arguments; ``out``, ``csv`` and ``plot`` are files except for ``study``/``paper``/``sweep``,
        whose ``--out`` is a folder (created only after the inputs validated).
    """
    from b1ctrl.fileio import check_output_path

    cmd = getattr(args, "command", None)
    if cmd in ("study", "paper", "sweep"):  # sweep: --out is its results folder (resumed when it exists)
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise OSError(20, "--out must be a folder, this is a file", str(out))
        parent = out
        while not parent.exists():
            parent = parent.parent
        if not parent.is_dir():
            raise OSError(20, "--out: a path component is not a directory", str(out))
        import os

        if not os.access(parent, os.W_OK | os.X_OK):
            raise OSError(13, "--out: folder is not writable", str(out))
        return
    figure_opts = {"bode": "out", "rlocus": "out", "migration": "out", "bifurcate": "plot", "margins": "plot"}
    fig = figure_opts.get(cmd)
    if fig and getattr(args, fig, None) is not None:
        suffix = Path(getattr(args, fig)).suffix.lower()
        if suffix not in (".png", ".pdf", ".svg"):
            _refuse(f"--{fig} {getattr(args, fig)}: unsupported suffix '{suffix}' for a figure (use .png, .pdf or .svg)")
    for opt in ("out", "csv", "plot"):
        p = getattr(args, opt, None)
        if p is not None:
            check_output_path(p, f"--{opt}")
            if cmd == "schedule" and opt == "out":
                from b1ctrl.laws.schedule import META_SUFFIX

                if str(p).endswith(META_SUFFIX):
                    _refuse(f"--out {p}: give the schedule CSV name; the metadata sidecar is written next to it")
                check_output_path(Path(str(p) + META_SUFFIX), "--out (metadata sidecar)")
