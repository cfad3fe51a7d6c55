"""Benchmark of the continuation engine on the validation problems.

Times the equilibrium branch of AUTO-07p's demo 'ab' and each periodic branch of the
validation set (Hopf normal form, 'ab', Lorenz to the homoclinic orbit, Rossler with
period-doubling switching), printing seconds per branch and points per second. Two rows
show the defaults: README's 'ab' snippet with an f that broadcasts but is not declared
vectorized (the engine detects it), and the same f written for one state only (point-wise).
Reference: AUTO-07p computes each periodic branch of its 'ab' demo in 0.05-0.45 s.

Usage::

    python studies/bench_continuation.py [--repeat 3] [--json results.json]
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
from scipy.integrate import solve_ivp

from b1ctrl import continuation as cn


def hopf_nf(X, p):
    r2 = X[0] ** 2 + X[1] ** 2
    return np.array([p * X[0] - X[1] - X[0] * r2, X[0] + p * X[1] - X[1] * r2])


def ab(X, p1, p2=14.0, p3=2.0):
    e = np.exp(X[1])
    return np.array([-X[0] + p1 * (1 - X[0]) * e, -X[1] + p1 * p2 * (1 - X[0]) * e - p3 * X[1]])


def lorenz(X, rho, s=10.0, b=8.0 / 3.0):
    return np.array([s * (X[1] - X[0]), rho * X[0] - X[1] - X[0] * X[2], X[0] * X[1] - b * X[2]])


def rossler(X, c, a=0.2, b=0.2):
    return np.array([-X[1] - X[2], X[0] + a * X[1], b + X[2] * (X[0] - c)])


def _timed(fn, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="best of N runs")
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    a = ap.parse_args(argv)
    res = []

    def record(name, seconds, br, kind="periodic"):
        n = len(br.points)
        sp = list(br.special["type"]) if len(br.special) else []
        res.append(dict(problem=name, kind=kind, seconds=seconds, points=n,
                        points_per_second=n / seconds, status=str(br.status), special=sp))
        print(f"{name:32s} {seconds:8.3f} s  {n:4d} pts  {n / seconds:8.1f} pts/s  "
              f"{str(br.status):36s} {sp}")

    t, eq_ab = _timed(lambda: cn.equilibria(ab, [0.0, 0.0], 0.0, p_min=0.0, p_max=0.3),
                      a.repeat)
    record("ab equilibria", t, eq_ab, "equilibria")
    hb = eq_ab.special[eq_ab.special.type == "HB"].iloc[0]

    eq_h = cn.equilibria(hopf_nf, [0.0, 0.0], -0.5, p_min=-1, p_max=1)
    t, po = _timed(lambda: cn.periodic(hopf_nf, eq_h, eq_h.special.iloc[0], p_min=-1,
                                       p_max=1.0, ntst=20, vectorized=True, ds=0.05,
                                       ds_max=0.2), a.repeat)
    record("Hopf normal form (ntst=20)", t, po)

    for N, Tmax in ((20, 20.0), (40, 20.0)):
        t, po = _timed(lambda: cn.periodic(ab, eq_ab, hb, p_min=0.0, p_max=0.3, ntst=N,
                                           vectorized=True, ds=0.05, ds_max=1.0,
                                           period_max=Tmax, mesh_tol=1.0), a.repeat)
        record(f"ab periodic (ntst={N}, T<{Tmax:g})", t, po)

    def ab_one_state(X, p1):
        """'ab' for one state only: float() fails on a block, so f is called point by point."""
        u1, u2 = float(X[0]), float(X[1])
        e = np.exp(u2)
        return np.array([-u1 + p1 * (1 - u1) * e, -u2 + p1 * 14.0 * (1 - u1) * e - 2.0 * u2])

    for name, fab in (("broadcasts, not declared", ab), ("one state only", ab_one_state)):
        t, po = _timed(lambda: cn.periodic(fab, eq_ab, hb, p_min=0.0, p_max=0.3, ntst=40,
                                           period_max=20), a.repeat)
        record(f"ab README defaults ({name})", t, po)

    eq_l = cn.equilibria(lorenz, [np.sqrt(8 / 3 * 19), np.sqrt(8 / 3 * 19), 19.0], 20.0,
                         p_min=1.5, p_max=30)
    hbl = eq_l.special[eq_l.special.type == "HB"].iloc[0]
    t, po = _timed(lambda: cn.periodic(lorenz, eq_l, hbl, p_min=5, p_max=30, ntst=80,
                                       vectorized=True, ds=0.1, ds_max=2.0,
                                       period_max=25.0), a.repeat)
    record("Lorenz to homoclinic (ntst=80)", t, po)

    s = solve_ivp(lambda t, x: rossler(x, 2.5), [0, 300], [1.0, 1.0, 0.0], rtol=1e-10,
                  atol=1e-12, dense_output=True)
    tt = np.linspace(250.0, 257.0, 1401)
    t, po = _timed(lambda: cn.periodic(rossler, orbit=(tt, s.sol(tt).T), p0=2.5, p_min=2.0,
                                       p_max=4.0, ntst=40, vectorized=True, ds=0.05,
                                       ds_max=0.5), a.repeat)
    record("Rossler period-1 (orbit start)", t, po)
    pdr = po.special[po.special.type == "PD"].iloc[0]
    t, po2 = _timed(lambda: cn.periodic(rossler, po, pdr, p_min=2.0, p_max=4.0,
                                        vectorized=True, ds=0.05, ds_max=0.5), a.repeat)
    record("Rossler period-2 (PD switch)", t, po2)

    if a.json:
        with open(a.json, "w") as fh:
            json.dump(res, fh, indent=2)
        print(f"wrote {a.json}")
    return res


if __name__ == "__main__":
    main()
