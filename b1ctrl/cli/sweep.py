"""``b1ctrl sweep``: a grid and/or Monte Carlo family of continuation studies on Dask."""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path

__all__ = ["register"]


def register(sub, finite_float, positive_float):
    """Add ``sweep`` to the ``b1ctrl`` subparsers ``sub``.

    Parameters
    ----------
    sub : argparse subparsers action
        From :func:`b1ctrl.cli.main.build_parser`.
    finite_float, positive_float : callable
        The argparse number types of the CLI.
    """
    s = sub.add_parser(
        "sweep", help="parameter / uncertainty sweep of continuation studies (Dask)",
        description="Runs one continuation study per perturbed model: every combination of the --vary grids, "
                    "times --samples Monte Carlo draws of the spec's uncertain quantities. Results are written to "
                    "DIR/results.parquet as tasks finish (a rerun resumes), with DIR/sweep_report.html and .pdf. "
                    "Command-line options override the spec file.")
    s.add_argument("--spec", type=Path, default=None, metavar="FILE", help="spec file (.json or .toml; README)")
    # its own dest: the shared option contract defaults a missing --config to C0, but a sweep's default is
    # the spec file's configuration (C2 without a spec)
    s.add_argument("--config", dest="sweep_config", default=None, metavar="CFG",
                   help="flown configuration C0, C1, C2 (default: the spec's, else C2)")
    s.add_argument("--law", default=None, choices=["scas-c0", "scas-c1", "none"],
                   help="control law (default scas-c0; none: open loop in delta_sht)")
    s.add_argument("--cp", default=None, choices=["alpha_com", "delta_sht"], help="continuation parameter")
    s.add_argument("--cp-min", type=finite_float, default=None, metavar="DEG", help="window start, deg (default -10)")
    s.add_argument("--cp-max", type=finite_float, default=None, metavar="DEG", help="window end, deg (default 20)")
    s.add_argument("--ds-max", type=positive_float, default=None, help="largest continuation step (default 0.1)")
    s.add_argument("--periodic", action="store_true", default=None, help="also continue the periodic branches")
    s.add_argument("--margin", action="store_true", default=None,
                   help="also continue the first Hopf point in stiffness (flexibility margin per sample)")
    s.add_argument("--vary", action="append", default=None, metavar="NAME=START:STOP:COUNT",
                   help="grid axis (repeatable; replaces the spec's grid), e.g. stiffness=0.4:1.0:13")
    s.add_argument("--samples", type=int, default=None, metavar="N", help="Monte Carlo samples of the spec")
    s.add_argument("--seed", type=int, default=None, metavar="S", help="random seed (default 1)")
    s.add_argument("--data", type=Path, default=None, metavar="DIR", help="data directory (default: bundled)")
    g = s.add_mutually_exclusive_group()
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="local worker processes (default: CPU count; 0: in this process, no Dask)")
    g.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT", help="running Dask scheduler")
    s.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder (resumed if present)")
    s.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar on stderr")
    s.add_argument("--json", action="store_true", help="print the summary as JSON")
    s.set_defaults(func=cmd_sweep)


def _spec(args):
    from b1ctrl.errors import InputError
    from b1ctrl.sweep import SweepSpec, load_spec, parse_vary

    d = load_spec(args.spec).to_dict() if args.spec is not None else {}
    d.pop("schema", None)
    if args.sweep_config is not None:
        d["config"] = args.sweep_config
    if args.law is not None:
        d["law"] = None if args.law == "none" else args.law
    if args.cp is not None:
        d["cp"] = args.cp
    # the open loop has only delta_sht, a law only alpha_com: one of the two options implies the other
    if "law" in d and d["law"] is None:
        d.setdefault("cp", "delta_sht")
    if d.get("cp") == "delta_sht":
        d.setdefault("law", None)
    lo, hi = d.get("cp_range_deg", (-10.0, 20.0))
    d["cp_range_deg"] = (lo if args.cp_min is None else args.cp_min, hi if args.cp_max is None else args.cp_max)
    for name in ("ds_max", "periodic", "margin", "samples", "seed"):
        v = getattr(args, name)
        if v is not None:
            d[name] = v
    if args.data is not None:
        d["data"] = str(args.data)
    if args.vary is not None:
        d["vary"] = [parse_vary(v) for v in args.vary]
    if d.get("samples") and not d.get("uncertain"):
        raise InputError("--samples needs uncertain quantities: give a spec file with an 'uncertain' list (--spec)")
    return SweepSpec(**d)


def cmd_sweep(args):
    """``b1ctrl sweep``: run (or resume), write results and the report, print the summary."""
    from b1ctrl import sweep
    from b1ctrl.sweep.summary import summarize, write_report

    spec = _spec(args)
    df = sweep.run(spec, out_dir=args.out, workers=args.workers, scheduler=args.scheduler, progress=args.progress)
    summ = summarize(df, spec)
    html, pdf = write_report(args.out, df, spec, summ)
    a = df.attrs
    summ["run"] = {"computed": a["computed"], "reused": a["reused"], "seconds": a["seconds"], "workers": a["workers"],
                   "results": str(args.out / "results.parquet"), "report_html": str(html), "report_pdf": str(pdf)}
    sys.stderr.write(f"sweep: {a['computed']} computed, {a['reused']} reused from {args.out}, {summ['failed']} failed, "
                     f"{a['seconds']:.1f} s\n")
    if args.json:
        print(json.dumps(_clean(summ), indent=1, allow_nan=False))
        return
    on = summ["hopf_onset_deg"]
    lines = [(f"{spec.config}+{(spec.law or 'open loop').upper()}: {summ['tasks']} tasks, {summ['ok']} ok, "
              f"{summ['failed']} failed")]
    if summ["hopf_fraction"] is not None:
        lines.append(f"  Hopf point in the envelope: {100 * summ['hopf_fraction']:.1f} % of the ok samples")
    if on["n"]:
        lines.append(f"  Hopf onset: median {on['median']:.3f} deg, 5-95 % {on['p05']:.3f}..{on['p95']:.3f}, "
                     f"range {on['min']:.3f}..{on['max']:.3f} deg")
    for r in summ["sensitivity"]["slopes"]:
        lines.append(f"  d onset / d {r['name']}: {r['slope']:+.4g} deg per unit (5-95 % effect "
                     f"{r['effect_low']:+.3f} / {r['effect_high']:+.3f} deg)")
    lines.append(f"wrote {args.out / 'results.parquet'}, {html}, {pdf}")
    print("\n".join(lines))


def _clean(v):
    """NaN becomes null (JSON has no NaN); containers are walked."""
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_clean(x) for x in v]
    if isinstance(v, float) and math.isnan(v):
        return None
    return v
