"""Calibrate the representative rigid aerodynamic tables (b1ctrl/data/b1/aero_rigid.csv).

The NASA B-1 tables are not public. This script generates smooth, physically plausible tables for
a 65-deg swept-wing bomber such that the unaugmented rigid model (C0, continuation parameter
delta_sht) reproduces what the paper reports:

* Table 3: folds at alpha = 5.19, 12.3, 15.1 deg with delta_sht = -8.75, -6.12, -6.75 deg and
  q = 1.89, 3.25, 3.52 deg/s;
* Sec. IV.A / Fig. 7: stable below fold 1, unstable to fold 2, stable to fold 3, unstable above;
  the short-period pair complex up to alpha = 4.98 deg, real between, complex again from
  12.4 deg until it splits just before fold 3 (15.1 deg).

Method. The trim curve of the short-period model is generated from two design functions of alpha:
the trim slope ``s = d(delta_sht)/d(alpha) = (a - a1)(a - a2)(a - a3) exp(h(a))`` (exactly three
folds by construction, ``h`` a natural cubic spline) and the trim lift coefficient
``CL(a) = q / k_z`` (a natural cubic spline). With constant control and damping derivatives
(CZ_delta_sht, CM_delta_sht, CZ_q, CM_q, ...), the trim equations give the tabulated
``CZ0 + CZ_alpha a`` and ``CM0 + CM_alpha a`` directly. The free design parameters are then
adjusted by least squares **on the shipped model itself** (tables sampled every 0.5 deg and
re-interpolated by the package's natural C2 splines), so the targets are met by what users load,
not by the design curves. CZ_alpha / CM_alpha columns carry the constant low-alpha slopes; CZ0/CM0
carry the nonlinear remainder (Eq. 4 form).

Run ``python studies/calibrate_rigid.py`` to regenerate the table (and ``--check`` to only report).

``studies/calibrate_joint.py`` refits the same design functions (:func:`design` with its finer
``h_knots``) jointly with the flexible and closed-loop targets (issue 11); its result is a candidate, not
the shipped table (docs/elastic_coupling.md, Sec. 9).
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.integrate import cumulative_trapezoid
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq, least_squares

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import b1ctrl  # noqa: E402
from b1ctrl.aircraft.datafiles import default_data_dir, write_csv_table  # noqa: E402
from b1ctrl.aircraft.trim import trim_folds, trim_sweep  # noqa: E402

# --- targets (paper Table 3, Sec. IV.A, Fig. 7) -------------------------------------------------
FOLDS = [(5.19, -8.75, 1.89), (12.3, -6.12, 3.25), (15.1, -6.75, 3.52)]  # alpha, delta_sht deg; q deg/s
SPLITS = [4.98, 12.4, 15.05]  # short-period pair: complex->real, real->complex, complex->real
LIFT_SLOPE = 2.7  # /rad, low-alpha lift-curve slope of a 65-deg swept wing (plausible 2-4)
DELTA_END_TARGETS = (2.0, -3.0)  # delta_sht at alpha = -10 and 20 deg (representative, not published)
OMEGA_SP_CRUISE = 1.40  # rad/s at alpha = 1.15 deg (representative; not published)

# --- fixed, physically motivated derivatives (per rad) -------------------------------------------
FIXED = {
    "CZ_delta_sht": -0.30,  # all-moving tail, lift per rad referred to the wing area
    "CM_delta_sht": -1.30,  # tail arm ~ 4.3 chords
    "CZ_delta_cv": -0.05,  # small canard-like vanes near the pilot station
    "CM_delta_cv": 0.16,  # ~ 15 m ahead of the c.g.
    "CZ_q": -3.0,
}
CZ_ALPHA_LIN = -2.70  # low-alpha slope carried in the CZ_alpha column
CM_ALPHA_LIN = -0.50
GRID = np.arange(-10.0, 20.0 + 1e-9, 0.5)  # table breakpoints, deg
H_KNOTS = np.array([-10.0, -2.0, 5.19, 8.7, 12.3, 13.7, 15.1, 17.5, 20.0])
CL_KNOTS = np.array([-10.0, 0.0, 5.19, 12.3, 15.1, 20.0])


def _constants():
    """k_z = qbar S / (M V) and c / (2 V) from aircraft.json (the table is not needed)."""
    from b1ctrl.aircraft.atmosphere import isa

    meta = json.loads((default_data_dir() / "aircraft.json").read_text())
    fc, geo, mass = meta["flight_condition"], meta["geometry"], meta["mass"]
    rho = isa(fc["altitude_m"])["rho_kgpm3"]
    qbar = 0.5 * rho * fc["V_T_mps"] ** 2
    return qbar * geo["S_m2"] / (mass["M_kg"] * fc["V_T_mps"]), geo["c_m"] / (2 * fc["V_T_mps"])


def design(params, h_knots=H_KNOTS):
    """Design curves -> table columns on GRID (deg) and the remaining constants.

    Parameters
    ----------
    params : array_like
        Values of ``h`` at ``h_knots``, then CL at -10, 0, 20 deg, then CM_q (1/rad).
    h_knots : ndarray
        Knots (deg) of the log-scale spline ``h``; studies/calibrate_joint.py uses a finer set.

    Returns
    -------
    dict
        Table columns on GRID.
    """
    h_knots = np.asarray(h_knots, dtype=float)
    nh = h_knots.size
    h_vals = params[:nh]
    cl_free = params[nh:nh + 3]  # CL at -10, 0, 20 deg
    cmq = params[nh + 3]
    a1, a2, a3 = FOLDS[0][0], FOLDS[1][0], FOLDS[2][0]
    fine = np.linspace(-10.0, 20.0, 6001)
    h = CubicSpline(h_knots, h_vals, bc_type="natural")(fine)
    s = (fine - a1) * (fine - a2) * (fine - a3) * np.exp(h)  # deg/deg
    delta = cumulative_trapezoid(s, fine, initial=0.0)
    delta += FOLDS[0][1] - np.interp(a1, fine, delta)
    kz, chat = _constants()
    cl_vals = np.array([cl_free[0], cl_free[1]] + [math.radians(q) / kz for _, _, q in FOLDS] + [cl_free[2]])
    CL = CubicSpline(CL_KNOTS, cl_vals, bc_type="natural")(fine)
    q = kz * CL  # rad/s
    d = np.radians(delta)
    CZ_tot = -q / kz - FIXED["CZ_delta_sht"] * d - FIXED["CZ_q"] * chat * q
    CM_tot = -FIXED["CM_delta_sht"] * d - cmq * chat * q
    a = np.radians(GRID)
    cols = {
        "alpha": GRID,
        "CZ0": np.interp(GRID, fine, CZ_tot) - CZ_ALPHA_LIN * a,
        "CZ_alpha": np.full(GRID.size, CZ_ALPHA_LIN),
        "CZ_delta_sht": np.full(GRID.size, FIXED["CZ_delta_sht"]),
        "CZ_delta_cv": np.full(GRID.size, FIXED["CZ_delta_cv"]),
        "CZ_q": np.full(GRID.size, FIXED["CZ_q"]),
        "CM0": np.interp(GRID, fine, CM_tot) - CM_ALPHA_LIN * a,
        "CM_alpha": np.full(GRID.size, CM_ALPHA_LIN),
        "CM_delta_sht": np.full(GRID.size, FIXED["CM_delta_sht"]),
        "CM_delta_cv": np.full(GRID.size, FIXED["CM_delta_cv"]),
        "CM_q": np.full(GRID.size, cmq),
    }
    return cols


UNITS = {"alpha": "deg", "CZ0": "1", "CZ_alpha": "1/rad", "CZ_delta_sht": "1/rad", "CZ_delta_cv": "1/rad",
         "CZ_q": "1/rad", "CM0": "1", "CM_alpha": "1/rad", "CM_delta_sht": "1/rad", "CM_delta_cv": "1/rad",
         "CM_q": "1/rad"}


def write_table(cols, path, comments=()):
    write_csv_table(path, cols, UNITS, comments=comments)


def model_with(cols, tmp: Path):
    write_table(cols, tmp / "aero_rigid.csv")
    return b1ctrl.aircraft("C0", data=tmp)


def short_period_discriminant(ac, alpha_deg):
    tp = ac.trim(alpha_deg=alpha_deg)
    A, _ = ac.jacobian(tp.x, tp.u)
    return np.trace(A) ** 2 - 4.0 * np.linalg.det(A)


def measure(ac):
    """What the shipped model does: folds, split points, stability pattern, cruise short period."""
    folds = trim_folds(ac)
    grid = np.linspace(-10, 20, 1201)
    sw = trim_sweep(ac, grid)
    A, _ = ac.jacobian(sw.x.T, sw.u.T)
    tr = np.trace(A, axis1=1, axis2=2)
    det = np.linalg.det(A)
    disc = tr ** 2 - 4 * det
    splits = []
    for i in np.flatnonzero(np.sign(disc[:-1]) * np.sign(disc[1:]) < 0):
        splits.append(brentq(lambda a: short_period_discriminant(ac, a), grid[i], grid[i + 1], xtol=1e-8))
    tp = ac.trim(alpha_deg=1.15)
    lam = np.linalg.eigvals(ac.jacobian(tp.x, tp.u)[0])
    # short-period frequency over the low-alpha (stable) range: keep it plausible, 1-2 rad/s
    wn_low = [float(np.sqrt(max(det[i], 0.0))) for i in (0, 160, 320)]  # alpha = -10, -6, -2 deg
    stable = np.all(np.linalg.eigvals(A).real < 0, axis=1)
    return {
        "folds": [(f.alpha_deg, f.delta_sht_deg, f.q_degps) for f in folds],
        "splits": splits,
        "omega_sp_1.15": float(abs(lam[0])),
        "zeta_sp_1.15": float(-lam[0].real / abs(lam[0])),
        "wn_low": wn_low,
        "delta_ends": [float(sw.delta_sht_deg[0]), float(sw.delta_sht_deg[-1])],
        "stable": stable,
        "grid": grid,
        # static lift-curve slope -dC_Z/d(alpha) at fixed controls, at alpha = -5, 0, 5 deg
        "lift_slope_low": [float(-A[i, 0, 0] / ac.kz) for i in (200, 400, 600)],
        "stability_changes_deg": [float(grid[i]) for i in np.flatnonzero(np.diff(stable.astype(int)))],
    }


def table3_residuals(m, h_vals):
    """Scaled residuals of Table 3, the Fig. 7 splits and the plausibility terms of a measured model.

    Parameters
    ----------
    m : dict
        :func:`measure` of the model.
    h_vals : ndarray
        Knot values of the log-scale spline (smoothness regularisation).
    """
    r = []
    if len(m["folds"]) != 3:
        return None
    for (a, d, q), (at, dt, qt) in zip(m["folds"], FOLDS):
        r += [(a - at) / 0.01, (d - dt) / 0.01, (q - qt) / 0.02]
    sp = m["splits"]
    if len(sp) != 3:
        r += [5.0, 5.0, 5.0]
    else:
        r += [(s - t) / 0.02 for s, t in zip(sp, SPLITS)]
    r.append((m["omega_sp_1.15"] - OMEGA_SP_CRUISE) / 0.05)
    r += [(ls - LIFT_SLOPE) / 0.1 for ls in m["lift_slope_low"]]
    r += [(w - OMEGA_SP_CRUISE) / 0.15 for w in m["wn_low"]]
    # keep the tail deflection needed at the table ends moderate (an all-moving tail has ~ +-25 deg)
    r += [(m["delta_ends"][0] - DELTA_END_TARGETS[0]) / 0.5, (m["delta_ends"][1] - DELTA_END_TARGETS[1]) / 0.5]
    # smoothness regularisation of the log-scale spline (keeps the tables physically smooth)
    r += list(0.05 * np.diff(np.asarray(h_vals), 2)) + [0.0, 0.0]
    return r


def residuals(params, tmp):
    cols = design(params)
    ac = model_with(cols, tmp)
    m = measure(ac)
    r = table3_residuals(m, params[:H_KNOTS.size])
    if r is None:
        return np.full(3 * 3 + 3 + 1 + 3 + 3 + 2 + H_KNOTS.size, 10.0)
    return np.asarray(r)


def initial_params():
    h0 = np.array([-9.8, -7.5, -5.5, -4.96, -4.2, -3.9, -4.5, -6.0, -7.0])
    cl0 = np.array([-0.43, 0.0, 0.48])
    return np.concatenate([h0, cl0, [-15.0]])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only measure the shipped table")
    ap.add_argument("--out", type=Path, default=default_data_dir() / "aero_rigid.csv")
    ap.add_argument("--params", type=Path, default=ROOT / "studies" / "calibrate_rigid_params.json",
                    help="start (and result) parameter file")
    args = ap.parse_args(argv)
    if args.check:
        m = measure(b1ctrl.aircraft("C0"))
        print(json.dumps({k: v for k, v in m.items() if k not in ("stable", "grid")}, indent=1))
        return 0
    p0 = json.loads(args.params.read_text())["params"] if args.params.exists() else initial_params()
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        shutil.copy(default_data_dir() / "aircraft.json", tmp / "aircraft.json")
        lb = np.concatenate([np.full(H_KNOTS.size, -20.0), [-1.2, -0.2, 0.3], [-40.0]])
        ub = np.concatenate([np.full(H_KNOTS.size, 2.0), [-0.2, 0.2, 0.8], [-5.0]])
        sol = least_squares(residuals, np.clip(p0, lb + 1e-9, ub - 1e-9), args=(tmp,), bounds=(lb, ub),
                            diff_step=1e-4, x_scale="jac", max_nfev=400, verbose=1)
        cols = design(sol.x)
        m = measure(model_with(cols, tmp))
    print("folds (alpha, delta_sht, q):", [tuple(round(v, 4) for v in f) for f in m["folds"]])
    print("short-period splits (deg):", [round(s, 4) for s in m["splits"]])
    print(f"cruise short period at 1.15 deg: wn = {m['omega_sp_1.15']:.3f} rad/s, zeta = {m['zeta_sp_1.15']:.3f}")
    print(f"lift-curve slope at -5/0/5 deg: {np.round(m['lift_slope_low'], 2)} /rad, CM_q = {sol.x[-1]:.2f} /rad")
    print("stability changes near (deg):", m["stability_changes_deg"])
    print("short-period wn at -10/-6/-2 deg:", np.round(m["wn_low"], 3))
    print("delta_sht at alpha = -10 / 20 deg:", np.round(m["delta_ends"], 3))
    comments = [
        "Representative rigid aerodynamic tables of a B-1-like vehicle (NOT the NASA data, which are not public).",
        "Generated by studies/calibrate_rigid.py to reproduce paper Table 3 and the Fig. 7 description.",
        "C_Z = CZ0 + CZ_alpha*alpha + CZ_delta_sht*delta_sht + CZ_delta_cv*delta_cv + CZ_q*q*c/(2V); C_M likewise (Eqs. 4-5).",
    ]
    write_table(cols, args.out, comments)
    args.params.write_text(json.dumps({"params": list(map(float, sol.x)), "cost": float(sol.cost)}, indent=1) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
