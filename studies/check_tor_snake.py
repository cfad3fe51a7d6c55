"""Are the period doublings b1ctrl reports on the snaking branch of AUTO-07p's ``tor`` demo real?

On the branch switched at the first periodic branch point of ``tor`` (the asymmetric orbits,
approaching a homoclinic orbit as it snakes), b1ctrl locates a period doubling (PD) next to
each periodic fold (LPC); AUTO-07p reports the folds only. This script recomputes that branch
with the benchmark's settings (NTST 25, NCOL 4, AUTO's step limits) and on a four times finer
mesh (NTST 100), and checks each located PD and LPC independently of the collocation system:
the monodromy matrix integrated from the located orbit by scipy (``bench_auto07p.ivp_check``).

Where AUTO-07p and its demo files are found (as ``bench_auto07p.py`` finds them), AUTO's own
periodic folds on both branches are listed at each NTST as well: at NTST 25 AUTO's first branch
has a fold at T = 42.3 that its NTST-100 run does not have (there: T = 39.4, 49.4, 59.3, as
b1ctrl's at NTST 25).

Usage::

    PYTHONPATH=. python studies/check_tor_snake.py [--ntst 25,100] [--no-auto]

Prints per point: type, p, T, closure of the integrated orbit, and the distance of the critical
multiplier (PD: -1, LPC: +1) from its value. Where the closure is small the distance is the
check; a PD confirmed this way is a bifurcation AUTO's single test function (the multiplier
closest to the unit circle, ignored when real positive) steps over.
"""
from __future__ import annotations

import argparse
import os
import sys

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS"):
    os.environ.setdefault(_v, "1")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402

import bench_auto07p as bench  # noqa: E402
from b1ctrl import continuation as cn  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ntst", default="25,100", help="comma-separated meshes (default 25,100)")
    ap.add_argument("--no-auto", action="store_true", help="do not run AUTO-07p")
    a = ap.parse_args(argv)
    auto_dir = None if a.no_auto else bench.find_auto(None)
    demos_dir = bench.find_demos(None, auto_dir) if auto_dir else None
    f, jac = bench.rhs_tor()
    opts = {"p_min": -0.9, "p_max": -0.4, "jac": jac, "vectorized": True}
    eq = cn.equilibria(f, [0.0, 0.0, 0.0], -0.9, directions="forward", ds=0.001, ds_max=0.01,
                       max_points=125, **opts)
    hb = next(s for s in eq.special_points if s.type == "HB")
    for ntst in (int(v) for v in a.ntst.split(",")):
        mesh = {"ntst": ntst, "ntst_max": ntst, "mesh_tol": np.inf, "period_weight": 0.0}
        po = cn.periodic(f, eq, hb, ncol=4, ds=0.001, ds_max=0.01, max_points=125, **mesh, **opts)
        bp = next(s for s in po.special_points if s.type == "BP")
        sw = cn.periodic(f, po, bp, ncol=4, ds=0.001, ds_max=0.01, max_points=90,
                         direction="forward", **mesh, **opts)
        print(f"NTST {ntst}: branch switched at BP p={bp.p:.8f} ({sw.status.value})")
        print(f"  {'type':4s} {'p':>14s} {'T':>11s} {'closure':>9s} {'|mu-crit|':>9s}")
        for _, r in sw.special.iterrows():
            if r["type"] not in ("PD", "LPC"):
                continue
            _, X = sw.orbit(int(r["index"]))
            closure, dist = bench.ivp_check(r["type"], float(r["p"]), float(r["period"]), f, jac,
                                            np.array(X[0], dtype=float))
            print(f"  {r['type']:4s} {r['p']:14.9f} {r['period']:11.6f} {closure:9.1e} {dist:9.1e}")
        if demos_dir is not None:
            au, msg = bench.run_auto("tor", auto_dir, demos_dir, 0, extra={"NTST": ntst})
            if au is None:
                print(f"  AUTO-07p failed: {msg}")
                continue
            for group in ("", "BP switch"):
                rows = [r for r in au["rows"] if r[0] == "po" and r[1] == group and r[2] != "end"]
                txt = ", ".join(f"{r[2]} {r[3]:.8f} (T {r[4]:.4f})" for r in rows)
                print(f"  AUTO-07p NTST {ntst}, {'first periodic branch' if not group else 'switched branch'}: {txt}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
