"""Sensitivity of the C2 + SCAS-C0 Hopf to alpha-dependent rigid columns (docs/elastic_coupling.md Sec. 13).

For each case a parameter file's tables are built with one column factor (calibrate_joint.apply_column_factors:
smoothstep from 1 at FROM deg to FACTOR at TO deg, trim curve kept), SCAS-C0 is redesigned on the new C0 as the
study does, and the static targets, the Hopf (location, l1), the closed-loop twins of C0's (Z_alpha, M_alpha) path
and the C2 + SCAS-C0 short period at the twin pair are printed. Deterministic (no random numbers).

    python studies/probe_column_factors.py [--params FILE] CASE ...     (CASE = COLUMN=FACTOR,FROM,TO or "none")
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "studies"))

import calibrate_joint as cj  # noqa: E402
from b1ctrl.laws import closed_loop  # noqa: E402


def sp_at(m, a):
    """C2 + SCAS-C0 short-period eigenvalue at the closed-loop trim alpha_com = a (deg)."""
    cl = closed_loop(m["acs"]["C2"], "scas-c0", schedule=m["schedule"])
    x, _ = cl.trim(a)
    lam = np.linalg.eigvals(cl.jacobian(x, np.radians(a)))
    lam = lam[(np.abs(lam.imag) > cj.SP_BAND[0]) & (np.abs(lam.imag) < cj.SP_BAND[1])]
    return complex(lam[np.argmax(lam.real)]) if lam.size else None


def run_case(meta, factors, periodic=False):
    cj.configure(meta)
    cj.COLUMN_FACTORS = factors
    p = np.asarray(meta["params"], dtype=float)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as td:
        cj.build(p, Path(td))
        m = cj.measure(Path(td))
        rows = cj.check_targets(m, periodic=periodic)
        hb = cj.hopf_point(m)
        tw = cj.closed_loop_twins(m["acs"]["C0"])
        gap = None if tw is None else (sp_at(m, tw[0]), sp_at(m, tw[1]))
        cmq = m["acs"]["C0"].table.values(np.radians([10.0, 15.0, 16.0, 20.0]))
    return {"factors": factors, "hopf": hb, "crossings": m["C2_scas_c0_crossings"], "twins": tw, "twin_sp": gap,
            "rows": rows, "below": float(m["cl_re_C2"][cj.CL_GRID <= 14.8].max()), "c1": float(m["cl_re_C1"].max()),
            "frozen": m["C2_frozen_real_root"], "seconds": time.perf_counter() - t0}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", type=Path, default=cj.SHIPPED)
    ap.add_argument("--periodic", action="store_true")
    ap.add_argument("cases", nargs="+")
    args = ap.parse_args(argv)
    meta = json.loads(args.params.read_text())
    base = dict(meta.get("column_factors", {}))
    for case in args.cases:
        factors = dict(base)
        if case != "none":
            for item in case.split(";"):
                name, spec = item.split("=")
                factors[name] = [float(v) for v in spec.split(",")]
        r = run_case(meta, factors, periodic=args.periodic)
        hb = r["hopf"]
        print(f"== {case}: Hopf {None if hb is None else (round(hb[0], 4), round(hb[1], 4))}, crossings "
              f"{[round(v, 3) for v in r['crossings']]}, max Re<14.8 {r['below']:.4f}, C1 max Re {r['c1']:.4f}, "
              f"frozen root {r['frozen']:.3f}, twins {None if r['twins'] is None else tuple(round(v, 3) for v in r['twins'])}, "
              f"C2+SCAS-C0 sp at twins {None if r['twin_sp'] is None else tuple(None if z is None else complex(round(z.real, 4), round(z.imag, 4)) for z in r['twin_sp'])}"
              f" ({r['seconds']:.1f} s)")
        for name, value, ok in r["rows"]:
            print(f"   [{'met' if ok else 'NOT met'}] {name}: {value}")
        sys.stdout.flush()


if __name__ == "__main__":
    sys.exit(main())
