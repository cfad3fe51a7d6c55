"""Command-line interface: ``b1ctrl <subcommand>`` (also ``python -m b1ctrl``).

Every subcommand prints a human-readable summary by default and JSON with ``--json``. User
mistakes (unknown configuration, a non-number, NaN, an alpha outside the tables with
extrapolation off, a malformed data file) print one line on stderr and exit with status 2.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

import numpy as np

from b1ctrl.cli.contract import bounded_float, bounded_int, finite_float
from b1ctrl.errors import B1ctrlError

__all__ = ["main", "build_parser"]

EXIT_USAGE = 2


#: A token starting with "-" and then a digit, "." or inf/nan is a (negative) number, never an
#: option: argparse's own test misses "-1e5" and "-.5e-3" and would report "expected one argument".
_NEGATIVE_NUMBER = re.compile(r"^-(\d|\.\d|inf|nan)", re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line (no usage block) with exit status 2."""

    def __init__(self, *a, **kw):
        super().__init__(*a, **kw)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(EXIT_USAGE, f"b1ctrl: error: {message} (see '{self.prog} --help')\n")




def positive_float(text):
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be positive")
    return v


def _add_model_args(p, multi=False):
    # --config defaults to None so that an explicit '--config C0 --stiffness 0.5' can be refused;
    # contract.resolve_defaults fills C0 (or C1 with --stiffness)
    if multi:
        p.add_argument("--config", nargs="+", default=None, metavar="CFG",
                       help="configurations C0 (rigid), C1 (baseline), C2 (more flexible); default C0")
        p.set_defaults(multi_config=True)
    else:
        p.add_argument("--config", default=None, metavar="CFG",
                       help="configuration C0 (rigid), C1 (baseline flexible), C2 (more flexible); default C0 "
                            "(C1 with --stiffness)")
    p.add_argument("--stiffness", type=bounded_float("stiffness"), default=None,
                   help="factor on the C1 modal frequencies (flexible model 'C1x<factor>'), 0.01..100")
    p.add_argument("--data", type=Path, default=None, metavar="DIR",
                   help="data directory to load instead of the bundled B-1-like data")
    p.add_argument("--no-extrapolate", dest="extrapolate", action="store_false",
                   help="refuse alpha outside the aerodynamic tables instead of extrapolating linearly")
    p.add_argument("--json", action="store_true", help="machine-readable output")


ANGLE = bounded_float("angle")


def _add_point_args(p):
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--alpha", type=ANGLE, metavar="DEG", help="trim angle of attack, deg (-90..90)")
    g.add_argument("--delta-sht", type=ANGLE, metavar="DEG", help="trim tail deflection, deg (-90..90)")
    p.add_argument("--alpha-guess", type=ANGLE, metavar="DEG",
                   help="with --delta-sht: pick the trim nearest this alpha (several may exist)")
    p.add_argument("--delta-cv", type=ANGLE, default=0.0, metavar="DEG", help="control vanes, deg (held)")


def _model(args, config=None):
    from b1ctrl.aircraft.model import aircraft

    return aircraft(config or args.config, stiffness=args.stiffness, data=args.data,
                    extrapolate=args.extrapolate)


def _trim(ac, args):
    kw = {"delta_cv_deg": args.delta_cv}
    if args.alpha is not None:
        return ac.trim(alpha_deg=args.alpha, **kw)
    return ac.trim(delta_sht_deg=args.delta_sht, alpha_guess_deg=args.alpha_guess, **kw)


def _emit(args, obj, human):
    from b1ctrl.fileio import json_dumps

    # strictly valid JSON: a missing number is null, never NaN/Infinity
    print(json_dumps(obj) if args.json else human)


def _validity_note(tp, ac=None):
    if tp.in_validity:
        return ""
    lo, hi = ac.alpha_valid_deg if ac is not None else (-10.0, 20.0)
    return f"  [alpha outside the aerodynamic validity range {lo:g}..{hi:g} deg]"


# ---- subcommands ------------------------------------------------------------------------------
def cmd_trim(args):
    ac = _model(args)
    tp = _trim(ac, args)
    d = tp.as_dict()
    lines = [f"trim of {ac.config}: alpha = {tp.alpha_deg:.6g} deg, q = {tp.q_degps:.6g} deg/s, "
             f"delta_sht = {tp.delta_sht_deg:.6g} deg, residual = {tp.residual:.2e}{_validity_note(tp, ac)}"]
    for k, v in d["states"].items():
        lines.append(f"  {k:>10s} = {v: .8g}")
    _emit(args, d, "\n".join(lines))


def _ss_json(sys_):
    return {
        "states": list(sys_.state_labels),
        "inputs": list(sys_.input_labels),
        "outputs": list(sys_.output_labels),
        "A": np.asarray(sys_.A).tolist(),
        "B": np.asarray(sys_.B).tolist(),
        "C": np.asarray(sys_.C).tolist(),
        "D": np.asarray(sys_.D).tolist(),
    }


def _linear_model(args, what):
    """Open-loop linearization at a trim, or the closed loop with ``--law`` at ``--alpha-com``."""
    if getattr(args, "law", None):
        from b1ctrl.cli.operating_point import closed_loop_cli_linearize

        return closed_loop_cli_linearize(args)
    ac = _model(args)
    tp = _trim(ac, args)
    return ac.linearize(tp), tp.as_dict()


def cmd_linearize(args):
    sys_, info = _linear_model(args, "linearize")
    d = _ss_json(sys_)
    d["trim"] = info
    with np.printoptions(precision=5, suppress=False, linewidth=160):
        # round-off (1e-17 deg) printed as 0: the human line shows what is physically there
        at = ", ".join(f"{k} = {0.0 if abs(info[k]) < 1e-9 else info[k]:.6g}" for k in info if k.endswith("_deg"))
        human = (f"linearization ({sys_.name}) at {at}\n"
                 f"states: {d['states']}\ninputs: {d['inputs']}\nA =\n{np.asarray(sys_.A)}\nB =\n{np.asarray(sys_.B)}")
    _emit(args, d, human)


def cmd_modes(args):
    from b1ctrl.linear import modes

    sys_, info = _linear_model(args, "modes")
    tab = modes(sys_)
    recs = [{k: r[k] for k in ("name", "real", "imag", "wn", "zeta", "period")} for r in tab.to_dict("records")]
    for r in recs:
        if not math.isfinite(r["period"]):
            r["period"] = None
    lines = [f"modes of {sys_.name} at alpha = {info['alpha_deg']:.4g} deg:",
             f"  {'mode':<16s}{'real':>10s}{'imag':>10s}{'wn rad/s':>10s}{'zeta':>8s}{'period s':>10s}"]
    for r in recs:
        per = f"{r['period']:10.3f}" if r["period"] else f"{'-':>10s}"
        lines.append(f"  {r['name']:<16s}{r['real']:10.4f}{r['imag']:10.4f}{r['wn']:10.4f}{r['zeta']:8.3f}{per}")
    _emit(args, {"trim": info, "modes": recs}, "\n".join(lines))


def cmd_bode(args):
    from b1ctrl.linear import bode
    from b1ctrl.report.figures import bode_figure, save_figure

    results = []
    for cfg in args.config:
        ac = _model(args, cfg)
        tp = _trim(ac, args)
        sys_ = ac.linearize(tp)
        results.append(bode(sys_, args.input, args.output, label=ac.config))
    # common grid for the CSV so the columns line up
    if args.csv:
        import pandas as pd

        from b1ctrl.fileio import write_atomic

        om = np.unique(np.concatenate([r.omega for r in results]))
        cols = {"omega_radps": om}
        for cfg in args.config:
            ac = _model(args, cfg)
            r = bode(ac.linearize(_trim(ac, args)), args.input, args.output, omega=om, label=ac.config)
            cols[f"{r.label}_mag_db"] = r.mag_db
            cols[f"{r.label}_phase_deg"] = r.phase_deg
        write_atomic(args.csv, pd.DataFrame(cols).to_csv(index=False))
    if args.out:
        fig = bode_figure(results, title=f"{args.output}/{args.input} at alpha = {tp.alpha_deg:.3g} deg")
        save_figure(fig, args.out)
    summ = []
    for r in results:
        k = int(np.argmax(r.mag))
        summ.append({"config": r.label, "peak_omega_radps": float(r.omega[k]), "peak_mag_db": float(r.mag_db[k]),
                     "n_points": int(r.omega.size)})
    human = "\n".join(f"{s['config']}: peak {s['peak_mag_db']:.2f} dB at {s['peak_omega_radps']:.3f} rad/s"
                      for s in summ)
    if args.out:
        human += f"\nwrote {args.out}"
    _emit(args, {"bode": summ, "out": str(args.out) if args.out else None,
                 "csv": str(args.csv) if args.csv else None}, human)


def cmd_rlocus(args):
    from b1ctrl.linear import root_locus
    from b1ctrl.report.figures import root_locus_figure, save_figure

    ac = _model(args)
    tp = _trim(ac, args)
    sys_ = ac.linearize(tp)
    gains = np.linspace(args.k_min, args.k_max, args.n)
    k, roots = root_locus(sys_, args.input, args.output, gains)
    if args.out:
        save_figure(root_locus_figure(k, roots, title=f"{ac.config}: u_{args.input} = -k {args.output}"), args.out)
    d = {"gains": k.tolist(), "roots_real": roots.real.tolist(), "roots_imag": roots.imag.tolist()}
    _emit(args, d, f"root locus of {args.output} -> {args.input} over k in [{args.k_min:g}, {args.k_max:g}]"
                   + (f"; wrote {args.out}" if args.out else ""))


def cmd_migration(args):
    from b1ctrl.linear import eigenvalue_migration
    from b1ctrl.report.figures import migration_figure, save_figure

    ac = _model(args)
    grid = np.linspace(args.alpha_min, args.alpha_max, args.n)
    df = eigenvalue_migration(ac, grid)
    if args.csv:
        from b1ctrl.fileio import write_atomic

        write_atomic(args.csv, df.to_csv(index=False))
    if args.out:
        save_figure(migration_figure(df, title=f"{ac.config}: eigenvalues along the trim branch",
                                     cp_label="alpha, deg"), args.out)
    _emit(args, {"points": df.to_dict("records")}, f"{len(df)} eigenvalues along {args.n} trims"
          + (f"; wrote {args.out}" if args.out else ""))


def cmd_folds(args):
    from b1ctrl.aircraft.trim import trim_folds

    ac = _model(args)
    f = trim_folds(ac)
    recs = [{"type": "LP", "cp": t.delta_sht_deg, "alpha_deg": t.alpha_deg, "q_degps": t.q_degps,
             "residual": t.residual} for t in f]
    _emit(args, {"folds": recs}, "\n".join(
        f"LP: delta_sht = {r['cp']:.4f} deg, alpha = {r['alpha_deg']:.4f} deg, q = {r['q_degps']:.4f} deg/s"
        for r in recs) or "no folds")


def cmd_paper(args):
    from b1ctrl.aircraft.datafiles import load_data
    from b1ctrl.paper.job import run_paper

    load_data(args.data, need_elastic=True)   # inputs first: run_paper creates the output folder
    run_paper(out_dir=args.out, quick=args.quick, data=args.data)


def _law_names():
    from b1ctrl.laws.definitions import LAWS

    return list(LAWS)


def build_parser():
    p = _Parser(prog="b1ctrl", description="Control-design and bifurcation workbench for flexible aircraft.")
    from b1ctrl.version import __version__

    p.add_argument("--version", action="version", version=f"b1ctrl {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("trim", help="trim at a given alpha or delta_sht")
    _add_model_args(s)
    _add_point_args(s)
    s.set_defaults(func=cmd_trim)

    for name, fn, hlp in (("linearize", cmd_linearize, "state-space model at a trim (SI units)"),
                          ("modes", cmd_modes, "modal table at a trim")):
        s = sub.add_parser(name, help=hlp)
        _add_model_args(s)
        g = s.add_mutually_exclusive_group()
        g.add_argument("--alpha", type=ANGLE, metavar="DEG", help="trim angle of attack, deg (-90..90)")
        g.add_argument("--delta-sht", type=ANGLE, metavar="DEG", help="trim tail deflection, deg (-90..90)")
        s.add_argument("--alpha-guess", type=ANGLE, metavar="DEG", help="with --delta-sht: the trim nearest this alpha")
        s.add_argument("--delta-cv", type=ANGLE, default=None, metavar="DEG", help="control vanes, deg (default 0)")
        s.add_argument("--law", choices=_law_names(), help="close the loop with a control law")
        s.add_argument("--schedule", type=Path, metavar="CSV", help="gain schedule (with --law; default: computed)")
        s.add_argument("--alpha-com", type=ANGLE, metavar="DEG", help="commanded alpha, deg (with --law)")
        s.set_defaults(func=fn)

    s = sub.add_parser("bode", help="Bode overlay of several configurations (Fig. 11)")
    _add_model_args(s, multi=True)
    _add_point_args(s)
    s.add_argument("--input", default="delta_sht")
    s.add_argument("--output", default="q")
    s.add_argument("--out", type=Path, help="figure file (.png or .pdf)")
    s.add_argument("--csv", type=Path, help="also write the data as CSV")
    s.set_defaults(func=cmd_bode)

    s = sub.add_parser("rlocus", help="root locus of a scalar loop u_input = -k y_output")
    _add_model_args(s)
    _add_point_args(s)
    s.add_argument("--input", default="delta_sht")
    s.add_argument("--output", default="q")
    s.add_argument("--k-min", type=bounded_float("gain"), default=0.0, help="first gain (|k| <= 1e6)")
    s.add_argument("--k-max", type=bounded_float("gain"), default=5.0, help="last gain (|k| <= 1e6)")
    s.add_argument("--n", type=bounded_int("rlocus_n"), default=200, help="number of gains, 2..20000 (default 200)")
    s.add_argument("--out", type=Path)
    s.set_defaults(func=cmd_rlocus)

    s = sub.add_parser("migration", help="eigenvalue migration along the trim branch (Fig. 7)")
    _add_model_args(s)
    s.add_argument("--alpha-min", type=ANGLE, default=-10.0, help="first trim alpha, deg (default -10)")
    s.add_argument("--alpha-max", type=ANGLE, default=20.0, help="last trim alpha, deg (default 20)")
    s.add_argument("--n", type=bounded_int("migration_n"), default=121, help="number of trims, 2..2001 (default 121)")
    s.add_argument("--out", type=Path)
    s.add_argument("--csv", type=Path)
    s.set_defaults(func=cmd_migration)

    s = sub.add_parser("folds", help="folds of the delta_sht trim curve (direct, without continuation)")
    _add_model_args(s)
    s.set_defaults(func=cmd_folds)

    _register_later(sub)

    s = sub.add_parser("paper", help="the main job: every study on the bundled data, HTML + PDF report")
    s.add_argument("--out", type=Path, default=Path("reports"), metavar="DIR")
    s.add_argument("--data", type=Path, default=None, metavar="DIR")
    s.add_argument("--quick", action="store_true", help="reduced grids (for tests)")
    s.set_defaults(func=cmd_paper)
    return p


def _register_later(sub):
    """Subcommands of the continuation, control-law and simulation layers (imported lazily)."""
    from b1ctrl.cli.analysis import register as register_analysis

    register_analysis(sub, _add_model_args, finite_float, positive_float)
    from b1ctrl.cli.crosscheck import register as register_crosscheck  # issue 15: linear vs continuation

    register_crosscheck(sub, _add_model_args, finite_float, positive_float)
    from b1ctrl.cli.sweep import register as register_sweep  # b1ctrl sweep (issue 13)
    register_sweep(sub, finite_float, positive_float)
    try:
        from b1ctrl.cli.schedule import register
    except ImportError:  # control-law layer not present in this build
        return
    register(sub, _add_model_args, finite_float, positive_float)
    from b1ctrl.cli.control import register as register_control  # margins, hq

    register_control(sub, _add_model_args, finite_float, positive_float)


class _Terminated(BaseException):
    """Raised by the SIGTERM handler so that ``finally``/cleanup code (temporary files) runs."""


def _on_sigterm(signum, frame):
    raise _Terminated()


def _quiet_stdout():
    """After a closed pipe: point stdout at /dev/null so the interpreter's final flush is silent."""
    import os

    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)
    except (OSError, ValueError, AttributeError):  # stdout without a descriptor (tests' capture)
        pass


def _warning_note(caught):
    """One stderr line for the numerical-library warnings of a run (instead of their tracebacks)."""
    if not caught:
        return
    first = caught[0]
    msg = str(first.message).splitlines()[0] if str(first.message) else ""
    more = f" (and {len(caught) - 1} more)" if len(caught) > 1 else ""
    sys.stderr.write(f"b1ctrl: note: numerical warning from {first.category.__name__}: {msg}{more}; "
                     "check the result (tighten tolerances or move away from singular points)\n")


def main(argv=None):
    """Entry point of ``b1ctrl``: parse ``argv``, run the command, map package errors to exit status 2.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 success (also when the reader of stdout closed the pipe early), 2 user
        error (one line on stderr), 130 interrupted (SIGINT), 143 terminated (SIGTERM).
    """
    import signal
    import threading
    import warnings

    import matplotlib

    from b1ctrl.cli.contract import check, check_outputs, resolve_defaults
    from b1ctrl.runtime import limit_blas_threads

    matplotlib.use("Agg")  # headless: the only place a backend is chosen
    parser = build_parser()
    args = parser.parse_args(argv)
    old_term = None
    if threading.current_thread() is threading.main_thread():
        old_term = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("default")
            check(args)
            resolve_defaults(args)
            check_outputs(args)
            with limit_blas_threads():  # small matrices, processes in parallel (b1ctrl.runtime)
                args.func(args)
            sys.stdout.flush()
        _warning_note([w for w in caught if issubclass(w.category, (RuntimeWarning, UserWarning))
                       and not issubclass(w.category, DeprecationWarning)])
    except BrokenPipeError:
        # the reader (e.g. 'b1ctrl ... | head -1') is gone: nothing left to say, to nobody
        _quiet_stdout()
        return 0
    except B1ctrlError as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        sys.stderr.write(f"b1ctrl: error: {msg}\n")
        return EXIT_USAGE
    except OSError as exc:
        # unwritable output path, missing file: a user problem, reported in one line
        where = f"{exc.filename}: " if exc.filename else ""
        sys.stderr.write(f"b1ctrl: error: {where}{exc.strerror or exc}\n")
        return EXIT_USAGE
    except KeyboardInterrupt:
        sys.stderr.write("b1ctrl: interrupted\n")
        return 130
    except _Terminated:
        sys.stderr.write("b1ctrl: terminated\n")
        return 143
    finally:
        if old_term is not None:
            signal.signal(signal.SIGTERM, old_term)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
