"""Joint calibration of the rigid tables against Table 3, Fig. 7, Sec. IV.B and the Table 5 Hopf.

``studies/calibrate_rigid.py`` fits the rigid design functions to Table 3 and Fig. 7 only, and
``studies/calibrate_elastic.py`` fits the mode shapes with the rigid tables held fixed. With
constant generalized coefficients (as in the paper) the shape of the C2 + SCAS-C0 closed-loop
damping along the trims and the position of the C2 open-loop fold come mostly from the rigid
tables (docs/elastic_coupling.md, Secs. 6 and 8). This script therefore refits the rigid design
functions of :func:`calibrate_rigid.design` on a finer knot set (free where Table 3 and Fig. 7
leave them free: below fold 1, across the 12.3-15.1 deg pocket, above fold 3) with the strip
description held at the shipped ``b1_description.json`` (only its jig constants follow the new
point A), against:

* Table 3 and the Fig. 7 split angles, with the plausibility terms of calibrate_rigid (low-alpha
  lift-curve slope 2.7 /rad, cruise short period 1.4 rad/s, moderate tail deflection at the ends);
* C2 open loop: the fold (instability onset) at 4.5 deg, and no folds 2 and 3 (slope >= 0.04
  above 5.5 deg); C1 keeps three folds (slope <= -0.08 in the pocket);
* C2 + SCAS-C0 (schedule designed on the refitted C0): the closed-loop short period crosses at
  alpha_com = 15.05 deg, every mode damped (Re <= -0.03 1/s) below 14.8 deg, the short period
  unstable (Re >= +0.05 1/s) from 15.55 deg to 20 deg, so the Hopf's LCO does not close on a second
  Hopf in the envelope; C1 + SCAS-C0 stable everywhere (Re <= -0.05 1/s);
* a restoring region for large orbits (docs/elastic_coupling.md Sec. 10): with the gains frozen at
  alpha_com = 12.5 and 13 deg, the C2 + SCAS-C0 Jacobian at any alpha in 15.5-30 deg (past 20 deg the
  tables are extrapolated linearly) has no real root above -0.5 1/s, so an orbit sweeping alpha over
  many degrees is bounded instead of diverging (a sufficient condition for the large stable LCO).

The closed-loop terms are measured on the closed-loop Jacobian along the trims (the same scan as
calibrate_elastic.closed_loop_scan). Criticality, periodic folds and period doublings are
measured afterwards with the continuation engine (``--check --periodic``), because a periodic branch
per evaluation is too slow for a least-squares loop: the branch from the Hopf point, and the large LCO
found by a simulation at alpha_com = 13 deg from a large start, continued from that orbit (it may be an
isola, not reachable from the Hopf point).

The shipped tables: ``python studies/calibrate_joint.py --write-only`` writes aero_rigid.csv from
``studies/calibrate_joint_params_mq.json`` (the fit with two knots above fold 3 changed by hand,
docs/elastic_coupling.md Sec. 11, ``studies/calibrate_joint_params_shipped.json``, plus a 4 % loss of tail
effectiveness from 14 to 16 deg on the CM_delta_sht / CZ_delta_sht columns, Sec. 13) and regenerates
aero_elastic.csv with the new jig constants.
``python studies/calibrate_joint.py`` continues the fit (least squares from calibrate_joint_params.json
or the calibrate_rigid start; deterministic, no random numbers; ``--no-write`` keeps the shipped
tables), ``--check [--periodic]`` measures the shipped data against every issue-11 target, and
``--check [--periodic] --params FILE`` measures a candidate (tables built in a temporary directory;
``studies/calibrate_joint_params_lco.json`` is the Sec. 10 candidate).

Sec. 12 options (docs/elastic_coupling.md): a parameter file may carry its own ``h_knots_deg`` (a finer
knot set, ``--insert-knots``), ``table_step_deg`` (breakpoint spacing of the written aero_rigid.csv,
``--table-step``), ``modes`` (the 36 mode-shape parameters of calibrate_elastic, fitted with
``--fit-modes`` jointly with the rigid parameters) and ``options`` (``--below-margin``, ``--hopf-scale``,
``--above-from``, ``--re-sp-term``), so a refit from it uses the same residuals. ``--check`` also reports
the closed-loop twins of the rigid table (:func:`closed_loop_twins`), a lower bound on the C2 + SCAS-C0
Hopf that no elastic data can beat. ``studies/calibrate_joint_params_hopf.json`` is the Sec. 12 candidate.
"""
from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import brentq, least_squares

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "studies"))

import b1ctrl  # noqa: E402
import calibrate_rigid as cr  # noqa: E402
from b1ctrl.aircraft import strip  # noqa: E402
from b1ctrl.aircraft.datafiles import default_data_dir  # noqa: E402
from b1ctrl.aircraft.trim import trim_folds, trim_sweep  # noqa: E402
from b1ctrl.continuation.normal_forms import first_lyapunov  # noqa: E402
from b1ctrl.laws import closed_loop, design_schedule  # noqa: E402

# finer knots than calibrate_rigid.H_KNOTS: 3.5 and 4.6 deg (slope just below fold 1, which sets the C2 fold),
# 13.7 deg split in two (a flat pocket bottom), 16 deg (the rise of the static instability above fold 3)
H_KNOTS = np.array([-10.0, -2.0, 3.5, 4.6, 5.19, 8.7, 12.3, 13.2, 14.2, 15.1, 16.0, 17.5, 20.0])
PARAMS = ROOT / "studies" / "calibrate_joint_params.json"
#: The parameters of the shipped aero_rigid.csv: the fit (PARAMS) with the two knot changes of
#: docs/elastic_coupling.md Sec. 11 (``calibrate_joint_params_shipped.json``, kept as the Sec. 11 record) and the
#: tail-effectiveness column factors of Sec. 13; ``--write-only`` writes them.
SHIPPED = ROOT / "studies" / "calibrate_joint_params_mq.json"
C2_FOLD = 4.5  # deg, "unstable above 4.5 deg" (Sec. IV.B)
C2_FOLD_SCALE = 0.01  # scale of the C2 trim slope at C2_FOLD (-> 0)
BELOW_SCALE = 0.002  # 1/s: no Hopf below 14.8 deg wins over the C2 fold when they conflict
HOPF = 15.05  # deg alpha_com, Table 5 label 1
CL_GRID = np.arange(-10.0, 20.0 + 1e-9, 0.05)
SP_BAND = (0.3, 4.0)  # rad/s, closed-loop short period (the C2 elastic modes sit above 6 rad/s)
MARGIN_BELOW = 0.03  # 1/s, every C2 + SCAS-C0 mode damped below HOPF - 0.25 deg
MARGIN_ABOVE = 0.05  # 1/s, C2 + SCAS-C0 short period unstable from HOPF + 0.5 deg to 20 deg
MARGIN_C1 = 0.05  # 1/s, C1 + SCAS-C0 stable everywhere (Sec. V.C)
# Large-amplitude (bistability) proxy, docs/elastic_coupling.md Sec. 10: with the gains frozen at a
# command inside the bistable window, the closed loop linearized at any alpha above the pocket must
# have no real (divergent) root, so that an orbit sweeping alpha over many degrees is bounded (a
# restoring region) instead of running off through the extrapolated tables.
RESTORE_COMMANDS = (12.5, 13.0)  # deg alpha_com (gains K(alpha_com) frozen)
RESTORE_GRID = np.arange(15.5, 30.0 + 1e-9, 0.5)  # deg alpha visited by the large orbit (past 20: extrapolated)
MARGIN_RESTORE = 0.5  # 1/s: largest real closed-loop root there <= -MARGIN_RESTORE
LCO_PROBE = 13.0  # deg alpha_com of the simulated large-LCO probe (--check --periodic)
L1_TARGET = -0.03  # first Lyapunov coefficient at the Hopf: supercritical but close to degenerate
L1_SCALE = 0.1  # soft: l1 trades against the C2 fold targets (docs/elastic_coupling.md)
WN_BAND = (1.2, 2.0)  # rad/s, plausible short-period frequency of the rigid aircraft at low alpha
SLOPE_GRID = np.arange(-10.0, 20.0 + 1e-9, 0.05)
# plausibility bounds of the design parameters: log-scale spline h, trim CL at -10 / 0 / 20 deg, CM_q
# (CM_q within 10 % of the strip model's -19.7 /rad, the consistency tests/test_strip.py checks)
LB = np.concatenate([np.full(H_KNOTS.size, -20.0), [-1.2, -0.2, 0.3], [-21.5]])
UB = np.concatenate([np.full(H_KNOTS.size, 2.0), [-0.2, 0.2, 1.0], [-18.0]])
TABLE_STEP = 0.5  # deg, breakpoint spacing of the written aero_rigid.csv (calibrate_rigid.GRID)
# Options of the joint fit (docs/elastic_coupling.md Sec. 12). The defaults reproduce the Sec. 9 / 10 fits;
# a parameter file may override the knot set and the table spacing, and may carry mode-shape values.
OPTS = {
    "fit_modes": False,  # also free the 36 mode-shape parameters of calibrate_elastic (strip description)
    "modes": None,  # stored mode-shape parameters (calibrate_elastic.pack order) or None: the shipped description
    "below_margin": MARGIN_BELOW,  # 1/s, every C2 + SCAS-C0 mode Re <= -margin below HOPF - 0.25 deg
    "hopf_scale": None,  # deg: residual (Hopf - HOPF) / scale (None: the Re_sp(HOPF) -> 0 residual only)
    "above_from": HOPF + 0.5,  # deg: the slow closed-loop roots unstable from here to 20 deg (no second Hopf)
    "re_sp_term": None,  # the Re_sp(15.05) -> 0 residual: None = on unless hopf_scale is set; True / False forces it
}


_DEFAULT_OPTS = dict(OPTS)

#: Alpha-dependent factors on rigid derivative columns (docs/elastic_coupling.md Sec. 13), stored in a
#: parameter file as ``"column_factors": {"CM_q": [factor, from_deg, to_deg], ...}``: the column is
#: multiplied by ``1 + (factor - 1) S(alpha)``, ``S`` a quintic smoothstep from 0 at ``from_deg`` to 1 at
#: ``to_deg`` (C2, constant outside). CZ0 / CM0 are recomputed so that the trim curve of the design
#: (delta_sht and q along alpha, hence Table 3) is unchanged; only the linearization changes. With no
#: factors (the default, and every parameter file before Sec. 13) the table is bit-identical.
COLUMN_FACTORS: dict = {}
FACTOR_COLUMNS = ("CM_q", "CM_delta_sht", "CZ_delta_sht", "CZ_alpha")
#: plausibility of the factored CM_q (/rad): negative and within 40 % of the strip model's -19.7 /rad
CMQ_STRIP = -19.7
CMQ_BAND = (1.4 * CMQ_STRIP, 0.6 * CMQ_STRIP)


def smoothstep(a, a0, a1):
    """Quintic smoothstep of ``a`` (deg): 0 below ``a0``, 1 above ``a1``, C2 in between."""
    t = np.clip((np.asarray(a, dtype=float) - a0) / (a1 - a0), 0.0, 1.0)
    return t * t * t * (t * (6.0 * t - 15.0) + 10.0)


def apply_column_factors(cols, factors=None):
    """Table columns with the alpha-dependent factors of ``factors`` (default COLUMN_FACTORS), trim kept.

    The design's trim (delta_sht, q) at each breakpoint is recovered from its own trim equations
    (calibrate_rigid.design: ``CZ0 + CZ_alpha a = -q/k_z - CZ_d d - CZ_q c^ q`` and
    ``CM0 + CM_alpha a = -CM_d d - CM_q c^ q``), the columns are scaled, and CZ0 / CM0 are recomputed from the
    same equations so the trim totals are unchanged. A factor on CZ_alpha therefore only moves the split
    between CZ0 and CZ_alpha a (the model uses their sum): it is a no-op up to the table interpolation."""
    factors = COLUMN_FACTORS if factors is None else factors
    if not factors:
        return cols
    unknown = set(factors) - set(FACTOR_COLUMNS)
    if unknown:
        raise ValueError(f"column_factors: unsupported columns {sorted(unknown)} (supported: {FACTOR_COLUMNS})")
    kz, chat = cr._constants()
    a = np.radians(cols["alpha"])
    cz_tot = cols["CZ0"] + cols["CZ_alpha"] * a
    cm_tot = cols["CM0"] + cols["CM_alpha"] * a
    # [CZ_d, 1/kz + CZ_q c^; CM_d, CM_q c^] [d; q] = -[CZ_tot; CM_tot]
    a11, a12 = cols["CZ_delta_sht"], 1.0 / kz + cols["CZ_q"] * chat
    a21, a22 = cols["CM_delta_sht"], cols["CM_q"] * chat
    det = a11 * a22 - a12 * a21
    d = (-cz_tot * a22 + cm_tot * a12) / det
    q = (-cm_tot * a11 + cz_tot * a21) / det
    out = {k: np.array(v, dtype=float, copy=True) for k, v in cols.items()}
    for name, (fac, a0, a1) in factors.items():
        out[name] = out[name] * (1.0 + (float(fac) - 1.0) * smoothstep(cols["alpha"], float(a0), float(a1)))
    out["CZ0"] = -q / kz - out["CZ_delta_sht"] * d - out["CZ_q"] * chat * q - out["CZ_alpha"] * a
    out["CM0"] = -out["CM_delta_sht"] * d - out["CM_q"] * chat * q - out["CM_alpha"] * a
    return out


def check_column_factors(params):
    """Plausibility of the stored column factors: CM_q stays in CMQ_BAND, the ramp starts above 10 deg."""
    for name, (fac, a0, a1) in COLUMN_FACTORS.items():
        if not (10.0 <= a0 < a1 <= 20.0) or not (0.5 <= fac <= 1.5):
            raise SystemExit(f"column factor {name}: {fac} over {a0}-{a1} deg outside 0.5-1.5 over 10-20 deg")
        if name == "CM_q":
            cmq = float(params[H_KNOTS.size + 3]) * fac
            if not (CMQ_BAND[0] <= cmq <= CMQ_BAND[1]):
                raise SystemExit(f"CM_q x {fac} = {cmq:.2f} /rad outside {CMQ_BAND} (strip model {CMQ_STRIP} +- 40 %)")


def design_columns(rigid):
    """Table columns of the rigid design parameters on the current knot set, with COLUMN_FACTORS."""
    return apply_column_factors(cr.design(rigid, H_KNOTS))


def configure(meta=None, **opts):
    """Knot set, table spacing and mode values of a parameter file (``meta``), plus fit options.

    A file without ``h_knots_deg`` / ``table_step_deg`` / ``modes`` keeps the module defaults, so the
    Sec. 9 / Sec. 10 parameter files give the tables they gave before."""
    global H_KNOTS, LB, UB, TABLE_STEP, COLUMN_FACTORS
    meta = {} if meta is None else meta
    COLUMN_FACTORS = {k: [float(v) for v in val] for k, val in meta.get("column_factors", {}).items()}
    H_KNOTS = np.asarray(meta.get("h_knots_deg", H_KNOTS), dtype=float)
    TABLE_STEP = float(meta.get("table_step_deg", TABLE_STEP))
    cr.GRID = np.round(np.arange(-10.0, 20.0 + 1e-9, TABLE_STEP), 9)
    LB = np.concatenate([np.full(H_KNOTS.size, -20.0), [-1.2, -0.2, 0.3], [-21.5]])
    UB = np.concatenate([np.full(H_KNOTS.size, 2.0), [-0.2, 0.2, 1.0], [-18.0]])
    if meta.get("modes") is not None:
        OPTS["modes"] = np.asarray(meta["modes"], dtype=float)
    OPTS.update({k: v for k, v in opts.items() if v is not None})


def _description(modes):
    """The shipped strip description, with ``modes`` (calibrate_elastic.pack order) if given."""
    import calibrate_elastic as ce

    desc = strip.load_description(default_data_dir() / "b1_description.json")
    return desc if modes is None else ce.unpack(desc, np.asarray(modes, dtype=float))


def split_params(x):
    """(rigid design parameters, mode values or None) of a fit vector."""
    nr = H_KNOTS.size + 4
    x = np.asarray(x, dtype=float)
    if OPTS["fit_modes"]:
        return x[:nr], x[nr:]
    return x[:nr], OPTS["modes"]


def initial_params():
    """The calibrate_rigid solution re-expressed on H_KNOTS (same curves up to the spline change)."""
    p = np.asarray(json.loads(cr.ROOT.joinpath("studies", "calibrate_rigid_params.json").read_text())["params"])
    h = CubicSpline(cr.H_KNOTS, p[:cr.H_KNOTS.size], bc_type="natural")(H_KNOTS)
    return np.concatenate([h, p[cr.H_KNOTS.size:]])


def build(params, tmp: Path, desc=None):
    """Data directory with the rigid table of ``params`` and the strip coefficients (jig at the new A).

    ``params`` is a fit vector (:func:`split_params`: rigid parameters, then the mode values when
    the modes are fitted); ``desc`` overrides the strip description."""
    dd = default_data_dir()
    shutil.copy(dd / "aircraft.json", tmp / "aircraft.json")
    rigid, modes = split_params(params)
    cols = design_columns(rigid)
    cr.write_table(cols, tmp / "aero_rigid.csv")
    desc = _description(modes) if desc is None else desc
    c0 = b1ctrl.aircraft("C0", data=tmp)
    tp = c0.trim(alpha_deg=desc["jig"]["alpha_deg"])
    coef = strip.generate(desc, jig_trim=(tp.x[0], tp.u[0], tp.x[1]), chat_s=c0.chat)
    strip.write_elastic_table(tmp / "aero_elastic.csv", coef, [])
    return cols, coef


def closed_loop_scan(ac, schedule, grid=CL_GRID):
    """Largest real part (all modes; short period only) of ac + SCAS-C0 on the trims alpha = alpha_com."""
    cl = closed_loop(ac, "scas-c0", schedule=schedule)
    sw = trim_sweep(ac, grid)
    X = np.zeros((cl.n, grid.size))
    X[:cl.n_plant] = sw.x.T
    X[cl.act_idx] = sw.u.T[cl.act_in]
    lam = np.linalg.eigvals(cl.jacobian(X, np.radians(grid)))
    sp = np.where((np.abs(lam.imag) > SP_BAND[0]) & (np.abs(lam.imag) < SP_BAND[1]), lam.real, -np.inf)
    # rigid-body, actuator and integrator roots (everything below the elastic band, real roots included):
    # the elastic modes sit at a nearly constant Re and would hide these in the overall maximum
    slow = np.where(np.abs(lam.imag) < SP_BAND[1], lam.real, -np.inf)
    return lam.real.max(axis=1), sp.max(axis=1), slow.max(axis=1)


def frozen_real_root(ac, schedule, commands=RESTORE_COMMANDS, grid=RESTORE_GRID):
    """Largest real root of ac + SCAS-C0 linearized at alpha (deg, ``grid``) with the gains of ``commands``.

    The model is nonlinear in alpha only (the tables), so the Jacobian at any state with that alpha is
    the frozen-gain linearization an orbit sweeping alpha passes through. A positive real root means
    static divergence of the loop there: a large orbit is not bounded by the tables (no large stable
    LCO). Returns the maximum over the commands and the grid (1/s)."""
    cl = closed_loop(ac, "scas-c0", schedule=schedule)
    worst = -np.inf
    for a_c in commands:
        x, _ = cl.trim(a_c)
        X = np.repeat(x[:, None], grid.size, axis=1)
        X[0] = np.radians(grid)
        lam = np.linalg.eigvals(cl.jacobian(X, np.radians(a_c)))
        real = np.where(np.abs(lam.imag) < 1e-9, lam.real, -np.inf)
        worst = max(worst, float(real.max()))
    return worst


def closed_loop_twins(ac0, split=HOPF - 0.2, step=0.01):
    """Latest alpha_2 >= ``split`` whose C0 linearization equals the one at some alpha_1 < ``split`` (deg).

    All derivative columns of the rigid table except CZ0 / CM0 are constant and the elastic coefficients
    are constant (as in the paper), so the closed-loop Jacobian of any configuration + SCAS-C0 on the
    trim at alpha_com depends on alpha_com only through the pair (Z_alpha, M_alpha) = (A[0, 0], A[1, 0])
    of the C0 trim Jacobian: the design model of the gains and the only alpha-dependent plant entries.
    Where the path of that pair for alpha >= ``split`` crosses the path for alpha < ``split`` the two
    closed loops coincide (up to the gain-schedule interpolation), for every mode shape, strip
    description or CM_q. With C2 + SCAS-C0 stable below the Hopf window and unstable from the Hopf to
    20 deg, the Hopf must lie above every such alpha_2: a lower bound set by the rigid table alone
    (docs/elastic_coupling.md Sec. 12). Returns (alpha_1, alpha_2) of the latest crossing, or None.
    """
    G = np.arange(-10.0, 20.0 + 1e-9, step)
    sw = trim_sweep(ac0, G)
    A, _ = ac0.jacobian(sw.x.T, sw.u.T)
    pts = np.c_[A[:, 0, 0], A[:, 1, 0]]
    lo, hi = G < split, G >= split
    P, Q = pts[lo], pts[hi]
    p, r = P[:-1, None, :], (P[1:] - P[:-1])[:, None, :]
    q, u = Q[None, :-1, :], (Q[1:] - Q[:-1])[None, :, :]
    den = r[..., 0] * u[..., 1] - r[..., 1] * u[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((q - p)[..., 0] * u[..., 1] - (q - p)[..., 1] * u[..., 0]) / den
        v = ((q - p)[..., 0] * r[..., 1] - (q - p)[..., 1] * r[..., 0]) / den
    i, j = np.nonzero((t >= 0) & (t <= 1) & (v >= 0) & (v <= 1))
    if i.size == 0:
        return None
    k = np.argmax(j + v[i, j])
    return float(G[lo][i[k]] + step * t[i[k], j[k]]), float(G[hi][j[k]] + step * v[i[k], j[k]])


def crossings(grid, re):
    """alpha_com values (deg) where ``re`` changes sign, linearly interpolated."""
    # only between finite values: -inf marks "no short-period pair" (it split into real roots)
    fin = np.isfinite(re[:-1]) & np.isfinite(re[1:])
    k = np.nonzero(fin & (np.sign(re[:-1]) != np.sign(re[1:])))[0]
    return [float(grid[i] + (grid[i + 1] - grid[i]) * re[i] / (re[i] - re[i + 1])) for i in k]


def measure(data_dir):
    """Everything the residuals and the report need, on the models loaded from ``data_dir``."""
    acs = {k: b1ctrl.aircraft(k, data=data_dir) for k in ("C0", "C1", "C2")}
    m = cr.measure(acs["C0"])
    s1 = trim_sweep(acs["C1"], SLOPE_GRID).ddelta_dalpha
    s2 = trim_sweep(acs["C2"], SLOPE_GRID).ddelta_dalpha
    sched = design_schedule("scas-c0", acs["C0"])
    re2, sp2, slow2 = closed_loop_scan(acs["C2"], sched)
    re1, _, _ = closed_loop_scan(acs["C1"], sched)
    pocket = (SLOPE_GRID >= 11.5) & (SLOPE_GRID <= 16.0)
    m.update({
        "acs": acs, "schedule": sched,
        "C1_folds": [f.alpha_deg for f in trim_folds(acs["C1"])],
        "C2_folds": [f.alpha_deg for f in trim_folds(acs["C2"])],
        "C2_slope_roots": crossings(SLOPE_GRID, s2),
        "C2_min_slope_above": float(s2[SLOPE_GRID >= 5.5].min()),
        "C2_max_slope_low": float(s2[SLOPE_GRID <= 3.5].max()),
        "C2_slope_at_fold_target": float(np.interp(C2_FOLD, SLOPE_GRID, s2)),
        "C1_min_slope_pocket": float(s1[pocket].min()),
        "cl_re_C2": re2, "cl_sp_C2": sp2, "cl_slow_C2": slow2, "cl_re_C1": re1,
        "C2_scas_c0_crossings": crossings(CL_GRID, sp2),
        "C2_frozen_real_root": frozen_real_root(acs["C2"], sched),
    })
    return m


def hopf_point(m, window=(HOPF - 1.5, HOPF + 2.5)):
    """First short-period crossing of C2 + SCAS-C0 in ``window``: (alpha_com deg, l1) or None.

    Refined by Brent's method on the closed-loop short-period real part at the closed-loop trim,
    l1 from the engine's normal-form routine (the value ``b1ctrl bifurcate`` reports)."""
    cands = [c for c in m["C2_scas_c0_crossings"] if window[0] <= c <= window[1]]
    if not cands:
        return None
    cl = closed_loop(m["acs"]["C2"], "scas-c0", schedule=m["schedule"])

    def re_sp(a):
        x, _ = cl.trim(a)
        lam = np.linalg.eigvals(cl.jacobian(x, np.radians(a)))
        return lam[(np.abs(lam.imag) > SP_BAND[0]) & (np.abs(lam.imag) < SP_BAND[1])].real.max()

    c = cands[0]
    a = brentq(re_sp, c - 0.06, c + 0.06, xtol=1e-9)
    x, _ = cl.trim(a)
    return a, float(first_lyapunov(cl.rhs, x, np.radians(a), jac=cl.jacobian, vectorized=True))


def residuals(params, tmp, verbose=False):
    try:
        build(params, tmp)
        m = measure(tmp)
        hb = hopf_point(m)
    except Exception:  # a trial table whose trims fail (no trim solution, singular design)
        return np.full(_nres(), 30.0)
    if len(m["folds"]) != 3:
        return np.full(_nres(), 30.0)
    r = []
    # Table 3 and the Fig. 7 splits, tight: they are kept as calibrate_rigid has them (within 0.01 deg)
    for (a, d, q), (at, dt, qt) in zip(m["folds"], cr.FOLDS):
        r += [(a - at) / 0.002, (d - dt) / 0.005, (q - qt) / 0.01]
    sp = m["splits"]
    r += [(s - t) / 0.001 for s, t in zip(sp, cr.SPLITS)] if len(sp) == 3 else [30.0] * 3
    # plausibility: short period 1.2-2.0 rad/s at cruise and at low alpha, lift-curve slope 2.7 /rad
    for w in [m["omega_sp_1.15"]] + list(m["wn_low"]):
        r.append(max(0.0, WN_BAND[0] - w, w - WN_BAND[1]) / 0.02)
    r += [(ls - cr.LIFT_SLOPE) / 0.1 for ls in m["lift_slope_low"]]
    r.append((m["delta_ends"][0] - cr.DELTA_END_TARGETS[0]) / 0.5)
    r.append(max(0.0, abs(m["delta_ends"][1]) - 20.0) / 0.5)  # within the tail's authority
    r += list(0.05 * np.diff(np.asarray(params[:H_KNOTS.size]), 2))
    r += [0.0] * (_NRES_RIGID_KNOTS - (H_KNOTS.size - 2))  # fixed length for any knot set
    # C2 fold at 4.5 deg through the slope there (continuous, unlike the fold position itself)
    r.append(m["C2_slope_at_fold_target"] / C2_FOLD_SCALE)
    r.append(max(0.0, 0.04 - m["C2_min_slope_above"]) / 0.01)
    r.append(max(0.0, m["C1_min_slope_pocket"] + 0.08) / 0.01)
    g, re2, sp2, re1 = CL_GRID, m["cl_re_C2"], m["cl_sp_C2"], m["cl_re_C1"]
    # Re_sp(15.05 deg) -> 0 (Table 5 label 1); with the Hopf-location residual (hopf_scale) this term is
    # dropped: it also pulls the whole damping curve up, and the 8-10 deg hump binds first (Sec. 12)
    re_sp_on = OPTS["hopf_scale"] is None if OPTS["re_sp_term"] is None else bool(OPTS["re_sp_term"])
    r.append(float(np.interp(HOPF, g, sp2)) / 0.02 if re_sp_on else 0.0)
    r.append(0.0 if hb is None else (hb[1] - L1_TARGET) / L1_SCALE)
    r.append(max(0.0, float(re2[g <= HOPF - 0.25 + 1e-9].max()) + OPTS["below_margin"]) / BELOW_SCALE)
    # all modes here: far above the Hopf the closed-loop pair may split into real (divergent) roots
    slow2 = m["cl_slow_C2"]
    r.append(max(0.0, MARGIN_ABOVE - float(slow2[g >= OPTS["above_from"] - 1e-9].min())) / 0.01)
    r.append(max(0.0, float(re1.max()) + MARGIN_C1) / 0.01)
    r.append(max(0.0, m["C2_frozen_real_root"] + MARGIN_RESTORE) / 0.05)  # restoring region (Sec. 10)
    # Hopf location itself (option): the first crossing within the window of hopf_point, else 2.5 deg high
    hs = OPTS["hopf_scale"]
    r.append(0.0 if hs is None else ((HOPF + 2.5 if hb is None else hb[0]) - HOPF) / hs)
    # C2 keeps exactly one fold: its trim slope stays negative below 3.5 deg (it nearly touches 0 at -4 deg)
    r.append(max(0.0, m["C2_max_slope_low"] + 0.005) / 0.002)
    if OPTS["fit_modes"]:
        r += mode_residuals(m, split_params(params)[1])
    r = np.asarray(r)
    if verbose:
        print(np.round(r, 2))
    return r


_NRES_RIGID_KNOTS = 30  # smoothness entries reserved (a knot set may have up to 32 knots)
_NRES_MODES = 7 + 8 + 4 * 5  # mode_residuals: hinges, mean axes (2 per mode), fuselage smoothness (5 per mode)


def _nres():
    return 9 + 3 + 4 + 3 + 2 + _NRES_RIGID_KNOTS + 3 + 2 + 3 + 1 + 2 + (_NRES_MODES if OPTS["fit_modes"] else 0)


def mode_residuals(m, modes):
    """Terms of calibrate_elastic that hold the strip description plausible when its mode shapes are fitted.

    Table 4 (C1 elastic modes 1, 3, 4 within 0.75, mode 2 within 2.9: the measured limits of the shipped
    shapes), every elastic mode of C1 and C2 stable at cruise (Re <= -0.1; C2's mode 2 shipped at -0.095
    is held at its value), the C2 short period at most 0.8 x C0's (Fig. 11), near-mean-axes shapes and
    smooth fuselage lines (the soft terms of calibrate_elastic.residuals)."""
    import math

    import calibrate_elastic as ce

    desc = _description(modes)
    f1 = ce.cruise_modes(m["acs"]["C1"])[1]
    f2 = ce.cruise_modes(m["acs"]["C2"])[1]
    r = []
    if f1.size == 4 and f2.size == 4:
        d = np.abs(f1 - ce.TABLE4)
        r += [max(0.0, float(d[[0, 2, 3]].max()) - 0.75) / 0.01, max(0.0, float(d[1]) - 2.9) / 0.01,
              max(0.0, 0.1 + float(f1.real.max())) / 0.01, max(0.0, 0.09 + float(f2.real.max())) / 0.01]
    else:
        r += [20.0] * 4
    sp = {k: ce.cruise_modes(m["acs"][k])[0] for k in ("C0", "C1", "C2")}
    r.append(max(0.0, 0.1 + float(sp["C2"].real)) / 0.01)
    r.append(max(0.0, abs(sp["C2"]) / abs(sp["C0"]) - 0.8) / 0.02)
    r.append(max(0.0, abs(sp["C2"]) - abs(sp["C1"]) + 0.02) / 0.01)  # C2 < C1 (Fig. 11 ordering)
    gm = strip.generalized_masses(desc)
    M, Iyy = gm["mass_kg"], gm["Iyy_kgm2"]
    for mi, a, b in zip([md["generalized_mass_kgm2"] for md in desc["modes"]], gm["mean_axis_residuals"]["sum_m_phi_kgm"],
                        gm["mean_axis_residuals"]["sum_m_phi_x_kgm2"]):
        r += [a / math.sqrt(M * mi) / 0.2, b / math.sqrt(Iyy * mi) / 0.2]
    for md in desc["modes"]:
        r += list(0.5 * np.diff(np.asarray(md["fuselage_values"]), 2))
    return r


def report(m):
    """Printable summary of the measured targets."""
    twins = closed_loop_twins(m["acs"]["C0"])
    out = {
        "C0 folds (alpha, delta_sht, q)": [tuple(round(v, 4) for v in f) for f in m["folds"]],
        "C0 short-period splits (deg)": [round(s, 4) for s in m["splits"]],
        "C0 stability changes near (deg)": m["stability_changes_deg"],
        "lift-curve slope at -5/0/5 deg (/rad)": [round(v, 3) for v in m["lift_slope_low"]],
        "cruise short period wn (rad/s)": round(m["omega_sp_1.15"], 3),
        "delta_sht at -10 / 20 deg": [round(v, 3) for v in m["delta_ends"]],
        "C1 folds (deg)": [round(v, 3) for v in m["C1_folds"]],
        "C2 folds (deg)": [round(v, 3) for v in m["C2_folds"]],
        "C2+SCAS-C0 short-period crossings (deg)": [round(v, 3) for v in m["C2_scas_c0_crossings"]],
        "C2+SCAS-C0 max Re below 14.8 deg": round(float(m["cl_re_C2"][CL_GRID <= 14.8].max()), 4),
        "C1+SCAS-C0 max Re": round(float(m["cl_re_C1"].max()), 4),
        "C2+SCAS-C0 Hopf (alpha_com deg, l1)": hopf_point(m),
        "C2+SCAS-C0 min slow-root Re from 15.55 to 20 deg": round(float(m["cl_slow_C2"][CL_GRID >= HOPF + 0.5 - 1e-9].min()), 4),
        "C2+SCAS-C0 frozen-gain largest real root, alpha 15.5-30 deg (restoring if < 0)": round(m["C2_frozen_real_root"], 4),
        "closed-loop twins (alpha_1 < 14.85 <= alpha_2, same C0 (Z_alpha, M_alpha)): latest pair, deg "
        "(the Hopf lies above alpha_2 for any elastic data)": None if twins is None else tuple(round(v, 3) for v in twins),
    }
    return "\n".join(f"{k}: {v}" for k, v in out.items())


def _distinct(values, tol=0.01):
    """Sorted values with repeats closer than ``tol`` merged (a closed branch is traversed many times)."""
    out = []
    for v in sorted(values):
        if not out or v - out[-1] > tol:
            out.append(v)
    return out


def periodic_structure(m, ntst=30, probe=LCO_PROBE, max_points_probe=70):
    """Periodic structure of C2 + SCAS-C0 measured with the engine (Table 5).

    * The branch from the Hopf point (``run_bifurcation``, no PD switching): its LPC and PD points
      and its first stability change.
    * The large-LCO probe: a simulation at ``alpha_com = probe`` from the trim with alpha raised by
      8 deg; if it settles on an LCO (alpha swing > 3 deg over the last 30 s), that orbit is continued
      by the engine (``periodic(..., orbit=...)``, both directions, ``max_points_probe`` steps each; an
      isola is traversed repeatedly, so folds are merged to 0.01 deg). The bistable window is the
      widest run of consecutive stable orbits of amplitude >= 3 deg, clipped at the Hopf point: stable
      trims and a stable large LCO coexist there.
    """
    import time

    from b1ctrl.analysis.bifurcation import closed_loop_problem, run_bifurcation
    from b1ctrl.analysis.simulation import simulate
    from b1ctrl.continuation.periodic import periodic as periodic_branch

    cl = closed_loop(m["acs"]["C2"], "scas-c0", schedule=m["schedule"])
    t0 = time.perf_counter()
    st = run_bifurcation(closed_loop_problem(cl, cp_range_deg=(-10.0, 25.0), label="C2+SCAS-C0"),
                         periodic=True, pd_depth=0, ntst=ntst, po_p_window_deg=(-10.0, 30.0), period_max=30.0)
    sp = [s for s in st.special_points() if s["branch"] != "equilibrium" and -10 <= s["cp"] <= 20]
    hop = {"LPC": sorted(s["cp"] for s in sp if s["type"] == "LPC"), "PD": sorted(s["cp"] for s in sp if s["type"] == "PD"),
           "changes": sorted(((s["type"], s["cp"]) for s in sp if s["type"] in ("LPC", "PD", "NS")), key=lambda v: v[1]),
           "seconds": time.perf_counter() - t0,
           "status": [str(po.status) for _, po, _ in st.periodic]}
    # the first stability change met walking along the Hopf's branch from the Hopf (not the lowest-alpha one:
    # a branch that folds back reaches its fold near the Hopf first), named after the nearest detected point
    hop["first_along"] = None
    if st.periodic:
        pts = st.periodic[0][1].points
        stab = pts["stable"].to_numpy(dtype=bool)
        flip = np.flatnonzero(stab[1:] != stab[0])
        if flip.size and hop["changes"]:
            cp_change = float(np.degrees(pts["p"].to_numpy()[flip[0]]))
            hop["first_along"] = min(hop["changes"], key=lambda v: abs(v[1] - cp_change))
    t0 = time.perf_counter()
    big = {"LPC": [], "PD": [], "bistable_window": None, "status": None}
    r = simulate(cl, alpha_com_deg=probe, t_end=200.0, perturb={"alpha": np.radians(8.0)}, rtol=1e-9, atol=1e-11, dt_out=0.01)
    X = r.x.T if r.x.shape[0] == cl.n else r.x
    al = np.degrees(X[:, 0])
    tail = r.t > r.t[-1] - 30.0
    up = np.flatnonzero((al[:-1] < probe) & (al[1:] >= probe))
    if r.status == 0 and np.ptp(al[tail]) > 3.0 and up.size >= 3:
        # one period and a little more, so the engine's period estimate (closest return to the first
        # point) cannot pick the double cover (which would show the orbit's PDs as BPs); a period-2
        # attractor (no close return after one alpha cycle) is passed as two cycles instead
        i0, i1 = up[-2], min(up[-1] + (up[-1] - up[-2]) // 10, r.t.size - 1)
        kw = dict(p0=np.radians(probe), p_min=np.radians(-10.0), p_max=np.radians(30.0), ntst=ntst,
                  max_points=max_points_probe, vectorized=True, jac=cl.jacobian, state_names=list(cl.states),
                  period_max=200.0)
        try:
            try:
                br = periodic_branch(cl.rhs, orbit=(r.t[i0:i1 + 1] - r.t[i0], X[i0:i1 + 1]), **kw)
            except Exception:  # noqa: BLE001
                i0 = up[-3]
                br = periodic_branch(cl.rhs, orbit=(r.t[i0:i1 + 1] - r.t[i0], X[i0:i1 + 1]), **kw)
            big["period_at_probe"] = float(br.points["period"].iloc[0])
            spb = br.special
            big["LPC"] = _distinct(np.degrees(spb["p"][spb["type"] == "LPC"].to_numpy()).tolist())
            big["PD"] = _distinct([float(v) for v in np.degrees(spb["p"][spb["type"] == "PD"].to_numpy()) if -10 <= v <= 20])
            big["BP"] = _distinct([float(v) for v in np.degrees(spb["p"][spb["type"] == "BP"].to_numpy())])
            big["status"] = str(br.status)
            pts = br.points
            cp = np.degrees(pts["p"].to_numpy())
            stab = pts["stable"].to_numpy(dtype=bool)
            amp = np.degrees(pts["max_alpha"].to_numpy() - pts["min_alpha"].to_numpy())
            h = hopf_point(m)
            # the widest run of consecutive stable large orbits (>= 3 deg), clipped at the Hopf point: there
            # a stable large LCO and the stable trim coexist (between the isola's PDs its orbits are unstable)
            idx = np.flatnonzero(stab & (amp >= 3.0))
            for run in (np.split(idx, np.flatnonzero(np.diff(idx) > 1) + 1) if idx.size else []):
                lo = float(cp[run].min())
                hi = float(cp[run].max()) if h is None else min(float(cp[run].max()), h[0])
                w = big["bistable_window"]
                if hi > lo and (w is None or hi - lo > w[1] - w[0]):
                    big["bistable_window"] = (lo, hi)
        except Exception as exc:  # noqa: BLE001 - a failed probe is reported, not fatal
            big["status"] = f"continuation failed: {exc}"
    else:
        big["status"] = f"no large LCO at {probe} deg (simulation status {r.status}, swing {np.ptp(al[tail]):.2f} deg)"
    big["seconds"] = time.perf_counter() - t0
    return {"hopf_branch": hop, "large_lco": big}


def check_targets(m, periodic=False):
    """The issue-11 targets on a measured data set: list of (name, measured value, met?).

    Parameters
    ----------
    m : dict
        :func:`measure` of the data set.
    periodic : bool
        Also continue the LCO branch of C2 + SCAS-C0 (engine, about a minute) for the periodic
        folds and period doublings of Table 5.
    """
    rows = []
    folds = m["folds"]
    rows.append(("Table 3 folds within 0.01 deg of 5.19 / 12.3 / 15.1", [round(f[0], 4) for f in folds],
                 len(folds) == 3 and all(abs(f[0] - t[0]) <= 0.01 for f, t in zip(folds, cr.FOLDS))))
    rows.append(("Fig. 7 splits (4.98, 12.4, ~15.05) within 0.01 deg", [round(v, 4) for v in m["splits"]],
                 len(m["splits"]) == 3 and all(abs(a - b) <= 0.01 for a, b in zip(m["splits"], cr.SPLITS))))
    rows.append(("C1 three folds", [round(v, 3) for v in m["C1_folds"]], len(m["C1_folds"]) == 3))
    c2 = m["C2_folds"]
    rows.append(("C2 one fold within 0.3 deg of 4.5", [round(v, 3) for v in c2], len(c2) == 1 and abs(c2[0] - C2_FOLD) <= 0.3))
    rows.append(("C1 + SCAS-C0 no Hopf in -10..20 deg (max Re < 0)", round(float(m["cl_re_C1"].max()), 4),
                 float(m["cl_re_C1"].max()) < 0))
    cr2 = m["C2_scas_c0_crossings"]
    hb = hopf_point(m)
    rows.append(("C2 + SCAS-C0 one Hopf in the envelope", [round(v, 3) for v in cr2], len(cr2) == 1))
    rows.append(("C2 + SCAS-C0 Hopf within 0.2 deg of 15.05, supercritical",
                 None if hb is None else (round(hb[0], 3), round(hb[1], 4)),
                 hb is not None and abs(hb[0] - HOPF) <= 0.2 and hb[1] < 0))
    if periodic:
        lco = periodic_structure(m)
        h = hb[0] if hb is not None else np.nan
        hop, big = lco["hopf_branch"], lco["large_lco"]
        first = hop["first_along"]
        rows.append(("Hopf's LCO loses stability within 0.5 deg of the Hopf (first LPC/PD/NS along its branch)",
                     None if first is None else (first[0], round(first[1], 3)),
                     first is not None and abs(first[1] - h) <= 0.5))
        rows.append(("periodic fold within 0.5 deg of the Hopf on its branch (paper: LPC 15.08)",
                     [round(v, 3) for v in hop["LPC"]], any(abs(v - h) <= 0.5 for v in hop["LPC"])))
        win = big["bistable_window"]
        rows.append(("periodic fold >= 2 deg below the Hopf, bistable window >= 2 deg (any LCO branch)",
                     {"Hopf-branch LPC": [round(v, 3) for v in hop["LPC"]], "large-LCO LPC": [round(v, 3) for v in big["LPC"]],
                      "large-LCO BP": [round(v, 3) for v in big.get("BP", [])],
                      "window": None if win is None else [round(v, 3) for v in win]},
                     any(v <= h - 2.0 for v in hop["LPC"]) or (win is not None and win[0] <= h - 2.0 and win[1] - win[0] >= 2.0)))
        rows.append(("... the fold on the Hopf's own branch (paper's connected structure)", [round(v, 3) for v in hop["LPC"]],
                     any(v <= h - 2.0 for v in hop["LPC"])))
        rows.append(("at least two period doublings on the large-LCO branch",
                     {"large-LCO PD": [round(v, 3) for v in big["PD"]], "Hopf-branch PD": [round(v, 3) for v in hop["PD"]]},
                     len(big["PD"]) >= 2))
        rows.append(("(info) large-LCO branch: status, period at the probe (s); timing (s) Hopf branch / probe",
                     (big["status"], round(big.get("period_at_probe", float("nan")), 3), round(hop["seconds"], 1),
                      round(big["seconds"], 1)), True))
    return rows


def _start(args):
    """Parameter-file contents, configured module state and the start fit vector."""
    import calibrate_elastic as ce

    meta = json.loads(args.params.read_text()) if args.params.exists() else {}
    p0 = np.asarray(meta["params"], dtype=float) if meta else initial_params()
    if args.insert_knots:
        # the same h curve re-expressed on a finer knot set (values of the current spline at the new knots)
        knots = np.asarray(meta.get("h_knots_deg", H_KNOTS), dtype=float)
        new = np.unique(np.concatenate([knots, [float(v) for v in args.insert_knots.split(",")]]))
        h = CubicSpline(knots, p0[:knots.size], bc_type="natural")(new)
        p0 = np.concatenate([h, p0[knots.size:]])
        meta["h_knots_deg"] = new.tolist()
    if args.table_step is not None:
        meta["table_step_deg"] = args.table_step
    opts = {k: v for k, v in meta.get("options", {}).items() if k in OPTS}
    for k in ("below_margin", "hopf_scale", "above_from"):
        if getattr(args, k) is not None:
            opts[k] = getattr(args, k)
    if args.fit_modes:
        opts["fit_modes"] = True
    if args.re_sp_term is not None:
        opts["re_sp_term"] = args.re_sp_term == "on"
    configure(meta, **opts)
    for item in getattr(args, "column_factor", None) or []:  # Sec. 13 column factors, "COLUMN=FACTOR,FROM,TO"
        name, spec = item.split("=")
        vals = [float(t) for t in spec.split(",")]
        if name not in FACTOR_COLUMNS or len(vals) != 3:
            raise SystemExit(f"--column-factor: expected COLUMN=FACTOR,FROM,TO with COLUMN in {FACTOR_COLUMNS}")
        if vals[0] == 1.0:
            COLUMN_FACTORS.pop(name, None)
        else:
            COLUMN_FACTORS[name] = vals
    check_column_factors(p0)
    for item in args.set or []:  # hand edits of knot values, "KNOT=VALUE" (deg = log-scale value)
        k, v = (float(t) for t in item.split("="))
        i = int(np.argmin(np.abs(H_KNOTS - k)))
        if abs(H_KNOTS[i] - k) > 1e-9:
            raise SystemExit(f"--set: no knot at {k} deg")
        p0[i] = v
    if OPTS["fit_modes"]:
        modes = OPTS["modes"] if OPTS["modes"] is not None else ce.pack(_description(None))
        p0 = np.concatenate([p0, modes])
    return meta, p0


def _bounds():
    import calibrate_elastic as ce

    if not OPTS["fit_modes"]:
        return LB, UB
    lo, hi = ce.bounds(_description(None))
    return np.concatenate([LB, lo]), np.concatenate([UB, hi])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="only measure the shipped data")
    ap.add_argument("--periodic", action="store_true",
                    help="with --check: also continue the C2 + SCAS-C0 LCO branch (periodic folds, period doublings)")
    ap.add_argument("--strict", action="store_true", help="with --check: exit 1 if a target is not met")
    ap.add_argument("--candidate", action="store_true",
                    help="with --check: measure the tables built from --params instead of the shipped data "
                         "(implied when --params is not the default file)")
    ap.add_argument("--max-nfev", type=int, default=60)
    ap.add_argument("--no-write", action="store_true", help="fit and store the parameters only")
    ap.add_argument("--params", type=Path, default=None,
                    help="start (and result) parameter file (default: the fit's, "
                         "studies/calibrate_joint_params.json; with --write-only: the shipped set, "
                         "studies/calibrate_joint_params_mq.json)")
    ap.add_argument("--out", type=Path, default=None, help="result parameter file (default: --params)")
    ap.add_argument("--c2-fold-scale", type=float, default=0.01,
                    help="scale of the C2 fold residual (larger: weaker; for trade-off studies)")
    ap.add_argument("--write-only", action="store_true",
                    help="write the shipped tables from the stored parameters (no fit)")
    # Sec. 12 options (stored in the result file's "options", so a refit from it uses the same residuals)
    ap.add_argument("--fit-modes", action="store_true",
                    help="also fit the 36 mode-shape parameters of the strip description (stored as 'modes')")
    ap.add_argument("--below-margin", type=float, default=None,
                    help=f"1/s, C2 + SCAS-C0 damped below {HOPF - 0.25} deg (default {MARGIN_BELOW})")
    ap.add_argument("--hopf-scale", type=float, default=None,
                    help="deg: add the residual (Hopf - 15.05) / scale (default: none)")
    ap.add_argument("--above-from", type=float, default=None,
                    help=f"deg: C2 + SCAS-C0 unstable from here to 20 deg (default {HOPF + 0.5})")
    ap.add_argument("--table-step", type=float, default=None, help="deg, breakpoint spacing of aero_rigid.csv (default 0.5)")
    ap.add_argument("--insert-knots", default=None, help="comma-separated h knots (deg) added to the start file's set")
    ap.add_argument("--re-sp-term", choices=("on", "off"), default=None,
                    help="force the Re_sp(15.05) -> 0 residual on/off (default: on unless --hopf-scale)")
    ap.add_argument("--set", action="append", metavar="KNOT=VALUE", help="set the h value at a knot (repeatable)")
    ap.add_argument("--no-fit", action="store_true", help="store the (edited) start parameters in --out without fitting")
    ap.add_argument("--column-factor", action="append", metavar="COLUMN=FACTOR,FROM,TO",
                    help=f"alpha-dependent factor on a rigid column ({', '.join(FACTOR_COLUMNS)}): smoothstep from 1 at "
                         "FROM deg to FACTOR at TO deg, trim kept (Sec. 13; stored; FACTOR 1 removes it)")
    args = ap.parse_args(argv)
    if args.params is None:
        args.params = SHIPPED if args.write_only else PARAMS
    if args.check:
        if args.params != PARAMS or args.candidate:  # (the shipped data are measured with no --params)
            # a candidate parameter file: build its tables in a temporary directory (shipped data untouched)
            meta, p0 = _start(args)
            keep = tempfile.TemporaryDirectory(prefix="b1ctrl-candidate-")  # removed at exit
            td = keep.name
            build(p0, Path(td))
            m = measure(Path(td))
            print(f"candidate {args.params} built in {td}")
        else:
            m = measure(default_data_dir())
        print(report(m))
        rows = check_targets(m, periodic=args.periodic)
        for name, value, ok in rows:
            print(f"[{'met' if ok else 'NOT met'}] {name}: {value}")
        return 0 if (all(ok for *_, ok in rows) or not args.strict) else 1
    globals()["C2_FOLD_SCALE"] = args.c2_fold_scale  # read by residuals()
    meta, p0 = _start(args)
    if args.write_only:
        write_shipped(p0)
        return 0
    lb, ub = _bounds()
    with tempfile.TemporaryDirectory() as td:
        tmp = Path(td)
        if args.no_fit:
            class sol:  # noqa: N801 - the stored start, in the shape of a least_squares result
                x = p0
                cost = 0.5 * float(np.sum(residuals(p0, tmp) ** 2))
        else:
            sol = least_squares(residuals, np.clip(p0, lb + 1e-9, ub - 1e-9), args=(tmp,), bounds=(lb, ub),
                                diff_step=1e-4, x_scale=1.0, xtol=1e-10, max_nfev=args.max_nfev, verbose=2)
        residuals(sol.x, tmp, verbose=True)
        build(sol.x, tmp)
        print(report(measure(tmp)))
    rigid, modes = split_params(sol.x)
    out = {"h_knots_deg": H_KNOTS.tolist(), "params": list(map(float, rigid)), "cost": float(sol.cost)}
    if TABLE_STEP != 0.5:
        out["table_step_deg"] = TABLE_STEP
    if modes is not None:
        out["modes"] = list(map(float, modes))
    if COLUMN_FACTORS:
        out["column_factors"] = COLUMN_FACTORS
    opts = {k: (bool(v) if k == "fit_modes" else v) for k, v in OPTS.items() if k != "modes"}
    if any(opts[k] != v for k, v in _DEFAULT_OPTS.items() if k != "modes"):
        out["options"] = opts
    dest = args.out if args.out is not None else args.params
    dest.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {dest}")
    if not args.no_write:
        write_shipped(sol.x)
    return 0


def write_shipped(params):
    """Write aero_rigid.csv from ``params`` and regenerate aero_elastic.csv (new jig constants at A).

    The elastic table is regenerated by ``calibrate_elastic.py --no-fit`` in a fresh process, so that
    it reads the rigid table just written (point A and the strip rigid-derivative report)."""
    import subprocess

    comments = [
        "Representative rigid aerodynamic tables of a B-1-like vehicle (NOT the NASA data, which are not public).",
        "Generated by studies/calibrate_joint.py (design functions of studies/calibrate_rigid.py on a finer knot set) "
        "to reproduce paper Table 3, the Fig. 7 description, the C2 fold of Sec. IV.B and the Table 5 structure; "
        f"parameters studies/{SHIPPED.name}, written by `python studies/calibrate_joint.py --write-only` "
        "(docs/elastic_coupling.md Secs. 11 and 13).",
        "C_Z = CZ0 + CZ_alpha*alpha + CZ_delta_sht*delta_sht + CZ_delta_cv*delta_cv + CZ_q*q*c/(2V); C_M likewise (Eqs. 4-5).",
    ]
    out = default_data_dir() / "aero_rigid.csv"
    rigid, modes = split_params(params)
    cr.write_table(design_columns(rigid), out, comments)
    print(f"wrote {out}")
    if modes is not None:  # the fitted mode shapes go into the description the elastic table is generated from
        from b1ctrl.aircraft.datafiles import write_atomic

        dpath = default_data_dir() / "b1_description.json"
        write_atomic(dpath, json.dumps(_description(modes), indent=1) + "\n")
        print(f"wrote {dpath}")
    subprocess.run([sys.executable, str(ROOT / "studies" / "calibrate_elastic.py"), "--no-fit"], check=True)


if __name__ == "__main__":
    sys.exit(main())
