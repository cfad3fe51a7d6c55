"""Choose the free eigenstructure-assignment parameters of SCAS-RB (docs/control_laws.md, "SCAS-RB").

SCAS-RB keeps the SCAS-C1 structure (tail + vanes, full-state feedback, washout, integrator, Table 4
short period) and chooses by a small exhaustive search

* the design stiffness k_d (the EA model is C1 with its modal frequencies scaled by k_d),
* the elastic targets: the design model's own modes without SCAS at cruise (alpha = 1.15 deg),
  omega_n kept, damping raised to at least zeta_min,
* the integrator eigenvalue (-1.0 kept after a first search: -0.5 was never better),
* whether the elastic eigenvectors keep the zero-pitch-rate requirement of Sec. V.B,

to maximise the worst case, over the stiffness family k in [0.4, 1.0] and alpha_com in -10..20 deg,
of the single-loop margins at the actuator inputs relative to MIL-F-8785C's companion MIL-F-9490D
(6 dB, 45 deg): score = min over loops/points of min(|GM| / 6 dB, |PM| / 45 deg), 0 if a closed loop
is unstable. Run: ``python studies/design_scas_rb.py`` (a few minutes; prints the ranking).
"""
from __future__ import annotations

import itertools
import math
import sys
import time

import numpy as np

import b1ctrl
from b1ctrl.laws import closed_loop, design_schedule
from b1ctrl.laws.definitions import LAWS, ControlLaw
from b1ctrl.linear import modes
from b1ctrl.linear.margins import loop_frd, loop_model, single_loop_margins

K_FAMILY = (0.4, 0.55, 0.7, 0.85, 1.0)
ALPHA = (-10.0, 0.0, 5.0, 10.0, 15.0, 20.0)


def cruise_elastic_targets(k_d, zeta_min):
    ac = b1ctrl.aircraft("C1", stiffness=k_d)
    m = modes(ac.linearize(ac.trim(alpha_deg=1.15)))
    el = m[m["name"].str.startswith("elastic")].sort_values("name")
    out = []
    for _, r in el.iterrows():
        z = max(r["zeta"], zeta_min)
        out.append(complex(round(-z * r["wn"], 3), round(r["wn"] * math.sqrt(1 - z * z), 3)))
    return tuple(out)


def candidate(k_d, zeta_min, zero_q=True):
    base = LAWS["scas-c1"]
    return ControlLaw("scas-rb", "C1", base.actuators, True, True, base.washouts,
                      cruise_elastic_targets(k_d, zeta_min), k_d, ("q",) if zero_q else ())


def score(law, integrator_eig):
    sch = design_schedule(law, b1ctrl.aircraft("C1", stiffness=law.design_stiffness), np.array(ALPHA),
                          integrator_eig=integrator_eig)
    worst = math.inf
    for k in K_FAMILY:
        cl = closed_loop(b1ctrl.aircraft("C1", stiffness=k), law, sch)
        for a in ALPHA:
            lm = loop_model(cl, a)
            if not lm.stable:
                return 0.0
            for frd in loop_frd(lm, "input", "closed").values():
                m = single_loop_margins(frd)
                worst = min(worst, abs(m["gain_margin_db"]) / 6.0, abs(m["phase_margin_deg"]) / 45.0)
    return worst


def main(argv=None):
    rows = []
    grid = itertools.product((0.4, 0.45, 0.5, 0.55, 0.6, 0.7, 1.0), (0.0, 0.03, 0.05, 0.07, 0.1), (-1.0,),
                             (True, False))
    for k_d, zmin, ie, zq in grid:
        t0 = time.perf_counter()
        try:
            s = score(candidate(k_d, zmin, zq), ie)
        except b1ctrl.B1ctrlError as e:
            s = float("nan")
            print(f"k_d={k_d} zeta_min={zmin} int={ie}: {e}", file=sys.stderr)
        rows.append((s, k_d, zmin, ie, zq))
        print(f"k_d={k_d:4.2f} zeta_min={zmin:4.2f} integrator={ie:5.2f} zero_q={zq}: score {s:.3f} "
              f"({time.perf_counter() - t0:.1f} s)", flush=True)
    rows.sort(key=lambda r: -np.nan_to_num(r[0]))
    print("best:", rows[0], "targets", cruise_elastic_targets(rows[0][1], rows[0][2]))


if __name__ == "__main__":
    main()
