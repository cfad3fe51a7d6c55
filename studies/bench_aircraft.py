"""Benchmark of the aircraft workbench (not a test): model evaluation, trims, continuation, simulation.

Usage: python studies/bench_aircraft.py [--json FILE]
Prints best-of-3 wall times on this machine.
"""
import argparse
import json
import math
import time

import numpy as np

import b1ctrl
from b1ctrl.aircraft.trim import trim_sweep
from b1ctrl.analysis.bifurcation import closed_loop_problem, open_loop_problem, run_bifurcation
from b1ctrl.analysis.simulation import simulate
from b1ctrl.laws import closed_loop, design_schedule


def best(fn, n=3):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    c2 = b1ctrl.aircraft("C2")
    x = c2.trim(alpha_deg=5.0)
    X = np.repeat(x.x[:, None], 1000, axis=1)
    U = np.repeat(x.u[:, None], 1000, axis=1)
    rows = []
    t, _ = best(lambda: [c2.rhs(x.x, x.u) for _ in range(1000)])
    rows.append(("C2 rhs, one point (per call)", t / 1000, "s"))
    t, _ = best(lambda: c2.rhs(X, U))
    rows.append(("C2 rhs, 1000 points vectorized (per point)", t / 1000, "s"))
    t, _ = best(lambda: c2.jacobian(X, U))
    rows.append(("C2 analytic Jacobian, 1000 points (per point)", t / 1000, "s"))
    t, _ = best(lambda: trim_sweep(c2, np.linspace(-10, 20, 601)))
    rows.append(("C2 trim sweep, 601 alphas", t, "s"))
    t, st = best(lambda: run_bifurcation(open_loop_problem(b1ctrl.aircraft("C0"))))
    rows.append((f"C0 delta_sht continuation ({len(st.equilibrium.points)} points)", t, "s"))
    t, sched = best(lambda: design_schedule("scas-c0", b1ctrl.aircraft("C0")))
    rows.append(("SCAS-C0 schedule, 121 breakpoints", t, "s"))
    t, sched1 = best(lambda: design_schedule("scas-c1", b1ctrl.aircraft("C1")), n=1)
    rows.append(("SCAS-C1 schedule, 121 breakpoints", t, "s"))
    cl = closed_loop(c2, "scas-c0", schedule=sched)
    xc, _ = cl.trim(10.0)
    t, _ = best(lambda: [cl.rhs(xc, math.radians(10.0)) for _ in range(1000)])
    rows.append(("C2+SCAS-C0 rhs, one point (per call)", t / 1000, "s"))
    t, st = best(lambda: run_bifurcation(closed_loop_problem(cl, cp_range_deg=(-10, 25))), n=1)
    rows.append((f"C2+SCAS-C0 alpha_com equilibria ({len(st.equilibrium.points)} points)", t, "s"))
    t, st = best(lambda: run_bifurcation(closed_loop_problem(cl, cp_range_deg=(-10, 25)), periodic=True,
                                         po_p_window_deg=(-10, 30)), n=1)
    npo = sum(len(po.points) for _, po, _ in st.periodic)
    rows.append((f"C2+SCAS-C0 equilibria + periodic branches ({npo} orbits, ntst=40, ncol=4)", t, "s"))
    t, df = best(lambda: simulate(cl, alpha_com_deg=16.5, t_end=300.0, perturb={"alpha": 0.01}).to_pandas(), n=1)
    rows.append((f"C2+SCAS-C0 simulation, 300 s at 16.5 deg ({df.attrs['nfev']} f-evals)", t, "s"))
    for name, v, unit in rows:
        print(f"{name:<75s} {v:10.3g} {unit}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump([{"task": a, "seconds": b} for a, b, _ in rows], fh, indent=1)


if __name__ == "__main__":
    main()
