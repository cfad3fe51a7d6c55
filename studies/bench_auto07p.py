"""Benchmark of b1ctrl's continuation engine against AUTO-07p on AUTO-07p's own demos.

A benchmark, not a test: nothing in the test suite imports it or needs AUTO.

For each demo the same equations, parameter windows, NTST/NCOL, step-size limits and
step counts are run in AUTO-07p and in ``b1ctrl.continuation``, one thread each, in the
same invocation, and the script prints

* the special points of both side by side (type, parameter, and the first state U(1)
  for equilibria or the period for periodic orbits) with their relative differences
  ``|b1ctrl - AUTO| / max(|AUTO|, |b1ctrl|, 1e-3)`` (values below 1e-3 in magnitude,
  e.g. a branch point at p = 0, are thus compared absolutely, times 1e3), and the end
  point of every branch (type ``end``) with b1ctrl's reason for stopping;
* the compute time of both and the ratio b1ctrl / AUTO;
* with ``--auto-tight``, a second pass of AUTO at tight tolerances (EPSL = EPSU = 1e-9,
  EPSS = 1e-7), timed like the first, with b1ctrl's relative difference to it and the ratio of
  the times at (about) equal accuracy: the demos' own tolerances locate AUTO's points to about
  1e-5 (abc's LPC period: AUTO 6.5255103, b1ctrl 6.5253105, tight AUTO 6.5253106, b1ctrl at
  NTST 100 6.52531055);
* with ``--converged F`` (untimed), b1ctrl's periodic branches recomputed on F times AUTO's
  NTST: the discretisation-converged value of every periodic special point, and the distance of
  AUTO's and of b1ctrl's demo-NTST values to it. Where the two codes differ by more than their
  location tolerances, this says which discretisation is closer (on ``tor``'s snake beyond
  T = 35 both NTST-25 meshes are off by 1e-4). Where AUTO runs, AUTO's periodic branches are
  recomputed too, on the same finer mesh at the tight tolerances (untimed), and the two codes'
  converged values are compared (column "converged: AUTO vs b1ctrl"): the comparison free of
  both codes' demo-NTST discretisation errors;
* with ``--user-time`` (separate passes, untimed by the comparison), the time b1ctrl spends
  inside the demo's own numpy right-hand side and Jacobian, and that time as a multiple of
  AUTO's whole run: where it approaches 1, no engine around a numpy ``f`` can match AUTO's time;
* for every periodic special point that b1ctrl reports and AUTO does not, an independent check
  (untimed): the monodromy matrix integrated over one period from b1ctrl's orbit (scipy DOP853,
  rtol 1e-12; :func:`ivp_check`), its closure error and the distance of the multiplier the
  type asserts (PD: -1) from its critical value.

Demos: ``ab``, ``abc``, ``lrz``, ``pp2``, ``tor`` (Hopf, folds, branch points, the
periodic branch of ``tor`` with its branch point), ``lor`` (period doublings, started
from AUTO's simulated orbit ``lor.dat``, switched twice) and ``chu`` (Chua's circuit:
equilibria and the periodic family from the first Hopf point).  The right-hand sides
are written in numpy below from the equations of the demos; AUTO's files are not part
of b1ctrl.

Getting AUTO-07p
----------------
* The Fortran library and the Python CLUI: Debian/Ubuntu ``apt-get install auto-07p
  gfortran`` (installs ``/usr/lib/auto-07p``; the script imports its ``python/auto``
  package with the system ``python3``).  Another install is found through ``$AUTO_DIR``
  or ``--auto-dir``.
* The demos (equation files ``*.f90``, constants files ``c.*``, ``lor.dat``) are not in
  the Debian package: take them from AUTO-07p's source, e.g.
  ``git clone https://github.com/auto-07p/auto-07p`` and pass
  ``--auto-demos auto-07p/demos`` (default: ``$AUTO_DIR/demos`` if it exists); a git
  clone or bare mirror of AUTO-07p can be given instead (read with ``git show``); last
  fallback: this workspace's mirror ``/work/.mirror/auto-07p+auto-07p/repo``.

How the times are measured
--------------------------
* AUTO: each demo's files are copied to a scratch directory and its sequence of runs
  (the runs of the demo's ``.auto`` script that have a b1ctrl counterpart) is executed
  through AUTO's CLUI (``auto.run``) in a ``python3`` subprocess with
  ``OMP_NUM_THREADS=1``.  The first pass compiles the equation file (gfortran + link
  against AUTO's library) and is not timed; then the sequence is run ``--repeat`` times
  and the best pass is kept.  Two figures are reported: ``AUTO`` is the sum of the
  "Total Time" that AUTO's Fortran prints for each run (its own wall clock of the
  computation), ``AUTO wall`` the wall time of the ``auto.run`` calls (adds process
  start, writing the constants, reading the output files back into Python).  The
  ratio is taken against ``AUTO`` (the stricter figure).
* b1ctrl: the demo's branches are computed once untimed (warm-up: imports, caches), then
  ``--repeat`` times; the best wall time (``time.perf_counter``) is kept.
  ``OMP/OPENBLAS/MKL_NUM_THREADS=1`` is set before numpy is imported.

Runs of a demo that b1ctrl cannot do are run in AUTO as reference only (``ref_only``: their
points listed as AUTO-only, their time not counted); since periodic branch switching exists
(``tor``'s third run, ISW=-1 at a periodic BP) there are none.

How AUTO's constants are mapped
-------------------------------
NTST, NCOL, DS, DSMAX and NMX (as ``max_points``) are passed as they are.  The mesh is
kept at NTST intervals as in AUTO, which only redistributes its mesh points (IAD) and never
changes NTST: every periodic branch is run with ``ntst_max=ntst`` (no refinement) and
``mesh_tol=inf`` (b1ctrl's error estimate is recorded per orbit, ``points["error_estimate"]``,
but neither refines nor ends the branch; AUTO has no such stop either), while b1ctrl's own
equidistribution every ``adapt_every=3`` steps stays on (AUTO: IAD=3).  ``--refine-mesh``
runs b1ctrl's default instead (mesh doubled up to 4 NTST whenever the estimate exceeds
``mesh_tol=0.1``, branch ended at 4 NTST), which is not the same discretisation as AUTO's
(the ``ab`` families near their homoclinic orbits then reach ntst = 280).  A UZSTOP value
of the principal parameter becomes the window edge on the side of the start
(``p_min``/``p_max``), a PERIOD stop ``period_max``; ISW/MXBF branch switching at
equilibrium BPs becomes ``branch.switch`` at the first |MXBF| branch points, both ways for
MXBF > 0 and 'forward' only for MXBF < 0 (AUTO: one way), and ISW=-1 at a periodic BP a switch
followed 'forward' (AUTO: one way); b1ctrl's 'forward' on a switched branch is increasing p, or
along the largest component where the branch leaves at constant p;
special-point types AUTO's ILP/ISP switch off are not searched for by b1ctrl either (``detect=``;
the same work) and dropped from its rows.  Every
demo's constants give the period zero weight in the arclength (THL = {11: 0}); b1ctrl's
``period_weight=0`` is the same norm and is passed on every periodic branch
(``--period-weight W`` to change it; ``--po-points-factor F`` gives b1ctrl F times NMX on
periodic branches).  With no b1ctrl counterpart: stops on a state (pp2's UZSTOP on U(1)) or
on the L2 norm (chu's A1).

Usage::

    python studies/bench_auto07p.py [--demos ab,abc,...] [--repeat 3]
        [--auto-demos DIR] [--auto-dir DIR] [--python PYTHON3] [--json FILE]
        [--markdown FILE] [--po-points-factor F] [--period-weight W] [--refine-mesh] [--auto-tight]
        [--converged F] [--user-time] [--b1ctrl-only]

Exit status 2 (with a one-line message) when AUTO-07p or the demo files are not found,
unless ``--b1ctrl-only`` is given (b1ctrl's side alone; its points are printed).
"""
from __future__ import annotations

import os

for _v in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
           "NUMEXPR_NUM_THREADS", "VECLIB_MAXIMUM_THREADS"):
    os.environ[_v] = "1"

import argparse
import contextlib
import json
import math
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

# AUTO's special-point types and b1ctrl's names for them, per branch kind
_TYPES = {"eq": {"LP": "LP", "HB": "HB", "BP": "BP"},
          "po": {"LP": "LPC", "BP": "BP", "PD": "PD", "TR": "NS"}}
INF = math.inf


# ================================================================ the right-hand sides
def rhs_ab(p2, p3=3.0):
    def f(X, p1):
        e = np.exp(X[1])
        return np.array([-X[0] + p1 * (1 - X[0]) * e,
                         -X[1] + p1 * p2 * (1 - X[0]) * e - p3 * X[1]])
    return f


def rhs_abc(alpha=1.0, beta=1.55, B=8.0, s=0.04):
    def f(X, d):
        e = np.exp(X[2])
        c = 1 - X[0]
        return np.array([-X[0] + d * c * e,
                         -X[1] + d * e * (c - s * X[1]),
                         -X[2] - beta * X[2] + d * B * e * (c + alpha * s * X[1])])
    return f


def rhs_lorenz(beta=8.0 / 3.0, sigma=10.0):
    def f(X, rho):
        return np.array([sigma * (X[1] - X[0]), rho * X[0] - X[1] - X[0] * X[2],
                         X[0] * X[1] - beta * X[2]])
    return f


def rhs_pp2(p2=3.0, p3=5.0, p4=3.0):
    def f(X, quota):
        return np.array([p2 * X[0] * (1 - X[0]) - X[0] * X[1] - quota * (1 - np.exp(-p3 * X[0])),
                         -X[1] + p4 * X[0] * X[1]])
    return f


def rhs_tor(be=0.5, ga=-0.6, r=0.6, a3=0.328578, b3=0.933578):
    def f(X, rn):
        x, y = X[0], X[1]
        c = b3 * (y - x) ** 3
        return np.array([(-(be + rn) * x + be * y - a3 * x ** 3 + c) / r,
                         be * x - (be + ga) * y - X[2] - c,
                         y])

    def jac(X, rn):
        X = np.asarray(X, dtype=float)
        x, y = X[0], X[1]
        q = 3 * b3 * (y - x) ** 2
        z, one = np.zeros_like(x), np.ones_like(x)
        J = np.array([[(-(be + rn) - 3 * a3 * x ** 2 - q) / r, (be + q) / r, z],
                      [be + q, -(be + ga) - q, -one],
                      [z, one, z]])
        return J if X.ndim == 1 else np.moveaxis(J, -1, 0)
    return f, jac


def rhs_chua(beta=14.3, rk=10.0, a0=-1.0 / 7.0, a1=2.0 / 7.0):
    def ab(x):
        return 2 * x * np.arctan(rk * x) / np.pi

    def f(X, alpha):
        x = X[0]
        h = a1 * x + 0.5 * (a0 - a1) * (ab(x + 1) - ab(x - 1))
        return np.array([alpha * (X[1] - h), x - X[1] + X[2], -beta * X[1]])
    return f


# ================================================================ the demos
# Each demo: the files AUTO needs, the AUTO run sequence (CLUI code run by the driver
# below; R(kind, group, ...) wraps auto.run), and the b1ctrl counterpart, which returns
# a list of (kind, group, type, p, q, status) rows (status only on 'EP' rows).
#
# The AUTO sequences restate, as calls, the runs of each demo's .auto script.
DEMOS = {}


_NO_PO_BIF = {("po", "PD"), ("po", "NS"), ("po", "BP")}     # AUTO's ISP=1 on periodic runs


def demo(name, files, auto_code, off=(), tight=None):
    """Register a demo; ``off``: (kind, type) pairs the demo's constants switch off in AUTO
    (ILP=0: no LP/LPC; ISP=0/1: no PD/TR/BP on periodic branches), dropped from b1ctrl's
    side as well; ``tight``: this demo's changes to :data:`AUTO_TIGHT`."""
    def deco(fn):
        DEMOS[name] = {"files": files, "auto": auto_code, "b1ctrl": fn, "off": set(off),
                       "tight": dict(tight or {})}
        return fn
    return deco


_PO_FACTOR = [1.0]  # --po-points-factor: b1ctrl's max_points on periodic branches = factor*NMX


def _mp(nmx):
    return max(1, round(_PO_FACTOR[0] * nmx))


_PERIOD_WEIGHT = [0.0]  # --period-weight: weight of T in the arclength (AUTO's THL {11: 0} -> 0)
_REFINE = [False]   # --refine-mesh: b1ctrl's adaptive refinement instead of AUTO's fixed NTST


_OFF = [set()]      # the current demo's (kind, type) pairs AUTO's ILP/ISP switch off
_NTST_FACTOR = [1]  # --converged: the reference pass runs every periodic branch on F * NTST


def _mesh(ntst):
    """Options of a periodic branch from AUTO's constants: the mesh, fixed at ``ntst``
    intervals (AUTO only redistributes) or with ``--refine-mesh`` b1ctrl's default refinement,
    and ``detect``: the special-point types AUTO searches for (its ILP/ISP), so that b1ctrl
    does not locate points AUTO does not look for."""
    det = tuple(t for t in ("LPC", "PD", "NS", "BP") if ("po", t) not in _OFF[0])
    ntst = ntst * _NTST_FACTOR[0]
    if _REFINE[0]:
        return {"ntst": ntst, "period_weight": _PERIOD_WEIGHT[0], "detect": det}
    return {"ntst": ntst, "ntst_max": ntst, "mesh_tol": INF, "period_weight": _PERIOD_WEIGHT[0],
            "detect": det}


_NPOINTS = [0]      # points computed by b1ctrl in the current pass (all branches)
#: (kind, group, type, p, T) -> (f, jac, x0) of b1ctrl's located periodic special points: the
#: ones AUTO does not report are checked afterwards by an integrated monodromy (untimed)
_ORBITS = {}
_RECORD = [False]   # keep the orbits (the untimed warm-up pass only)


def _specials(kind, group, br, both_ends=False, f=None, jac=None):
    """Rows of the comparison from a b1ctrl branch: its .special, then its end point(s)
    (type 'end', carrying the branch's status message). With ``f`` (periodic branches) the
    start state of each located orbit is kept for :func:`ivp_check`."""
    rows = []
    try:
        _NPOINTS[0] += len(br.points)
    except Exception:  # noqa: BLE001, S110
        pass
    for _, r in br.special.iterrows():
        q = float(np.asarray(r["x"])[0]) if kind == "eq" else float(r["period"])
        rows.append((kind, group, str(r["type"]), float(r["p"]), q, ""))
        if f is not None and _RECORD[0] and kind == "po" and rows[-1][2] in ("PD", "NS", "LPC", "BP"):
            _, X = br.orbit(int(r["index"]))
            _ORBITS[rows[-1][:5]] = (f, jac, np.array(X[0], dtype=float))
    msg = str(getattr(br, "message", "") or br.status)
    try:
        if kind == "eq":
            P, Q = np.asarray(br.p, float), np.asarray(br.x, float)[:, 0]
        else:
            P, Q = br.points["p"].to_numpy(float), br.points["period"].to_numpy(float)
        idx = [0, len(P) - 1] if both_ends and len(P) > 1 else [len(P) - 1]
        rows += [(kind, group, "end", float(P[i]), float(Q[i]), msg) for i in idx]
    except Exception:  # noqa: BLE001
        rows.append((kind, group, "end", float("nan"), float("nan"), msg))
    return rows


#: closure |x(T) - x0| / max(1, |x0|) below which :func:`ivp_check`'s multiplier is a check
IVP_CLOSURE = 1e-8


def ivp_check(kind, p, T, f, jac, x0):
    """Independent check of a located periodic special point: the monodromy matrix from the
    variational equations integrated over one period from b1ctrl's start state (scipy DOP853,
    rtol 1e-12), not from the collocation system.

    Returns ``(closure, distance)``: ``|x(T) - x0| / max(1, |x0|)`` and the distance of the
    multiplier the type asserts from its critical value (PD: ``min |mu + 1|``; NS:
    ``min ||mu| - 1|`` over non-real mu; LPC/BP: ``|mu - 1|`` of the multiplier next closest
    to 1 after the trivial one). The distance means something only where the closure is small:
    a large closure says the collocation orbit (NTST) is not an orbit to integration accuracy,
    which strongly unstable orbits amplify."""
    from scipy.integrate import solve_ivp
    n = x0.size

    def J(x):
        if jac is not None:
            return np.asarray(jac(x, p), dtype=float).reshape(n, n)
        out = np.empty((n, n))
        for j in range(n):
            h = 1e-6 * max(1.0, abs(x[j]))
            e = np.zeros(n)
            e[j] = h
            out[:, j] = (np.asarray(f(x + e, p)) - np.asarray(f(x - e, p))) / (2 * h)
        return out

    def rhs(t, z):
        x = z[:n]
        return np.concatenate([np.asarray(f(x, p), dtype=float), (J(x) @ z[n:].reshape(n, n)).ravel()])

    sol = solve_ivp(rhs, (0.0, T), np.concatenate([x0, np.eye(n).ravel()]), method="DOP853",
                    rtol=1e-12, atol=1e-13)
    closure = float(np.linalg.norm(sol.y[:n, -1] - x0) / max(1.0, np.linalg.norm(x0)))
    mu = np.linalg.eigvals(sol.y[n:, -1].reshape(n, n))
    rest = np.delete(mu, int(np.argmin(np.abs(mu - 1.0))))   # drop the trivial multiplier
    if kind == "PD":
        dist = np.abs(rest + 1.0)
    elif kind == "NS":
        dist = np.abs(np.abs(rest[np.abs(rest.imag) > 1e-8]) - 1.0)
    else:
        dist = np.abs(rest - 1.0)
    return closure, (float(dist.min()) if dist.size else INF)


def _window(p_start, stop):
    """AUTO's UZSTOP value ``stop`` seen from a start at ``p_start``: the side it is on."""
    return (stop, INF) if p_start > stop else (-INF, stop)


def _hb_rows(eq):
    sp = eq.special
    return [r for _, r in sp.iterrows() if r["type"] == "HB"]


def _bp_rows(eq):
    sp = eq.special
    return [r for _, r in sp.iterrows() if r["type"] == "BP"]


def _eq_switch_all(cn, f, eq, out, group, mxbf, depth=0, seen=None, budget=None, **opts):
    """AUTO's MXBF: switch at the first |MXBF| BPs (recursively, new BPs only), both ways for
    MXBF > 0 and one way ('forward') for MXBF < 0, as AUTO traces them."""
    seen = [] if seen is None else seen
    budget = [abs(mxbf)] if budget is None else budget
    for bp in _bp_rows(eq):
        key = np.concatenate([[bp["p"]], np.asarray(bp["x"])])
        if any(np.max(np.abs(key - k)) < 1e-5 * (1 + np.max(np.abs(k))) for k in seen):
            continue
        if budget[0] <= 0:
            return
        budget[0] -= 1
        seen.append(key)
        try:
            br = eq.switch(bp, **dict(opts, directions="both" if mxbf > 0 else "forward"))
        except Exception as exc:  # noqa: BLE001
            out.append(("eq", group, "end", float("nan"), float("nan"),
                        f"switch failed: {exc}"))
            continue
        # the switched branch re-detects the BP it starts from: drop that row
        x0 = float(np.asarray(bp["x"])[0])
        out.extend(r for r in _specials("eq", group, br, both_ends=mxbf > 0)
                   if not (r[2] == "BP" and abs(r[3] - bp["p"]) < 1e-6 * (1 + abs(bp["p"]))
                           and abs(r[4] - x0) < 1e-6 * (1 + abs(x0))))
        yield br
        if depth < 3:
            yield from _eq_switch_all(cn, f, br, out, group, mxbf, depth + 1, seen, budget,
                                      **opts)


# ---------------------------------------------------------------------------- ab
@demo("ab", ["ab/ab.f90", "ab/c.ab.1", "ab/c.ab.2", "ab/c.ab.3"], """
start = R(None, None, e='ab', c='ab.1')          # starting data at PAR(2) = 8 (EP), 14..18 (UZ)
hbs = []
for s in start():
    g = 'p2=%g' % round(s['PAR(2)'], 3)
    r = R('eq', g, s, c='ab.2')
    hbs += [(g, h) for h in r('HB')]
for g, h in hbs:
    R('po', g, h, c='ab.3')
""", off={("po", "LPC")} | _NO_PO_BIF)
def b1_ab(cn):
    out = []
    for p2 in (8.0, 14.0, 15.0, 16.0, 17.0, 18.0):
        g = f"p2={p2:g}"
        f = rhs_ab(p2)
        eq = cn.equilibria(f, [0.0, 0.0], 0.0, p_max=0.25, directions="forward",
                           vectorized=True, ds=0.05, ds_max=0.05, max_points=400)
        out += _specials("eq", g, eq)
        for hb in _hb_rows(eq):
            lo, hi = _window(hb["p"], 0.25)
            po = cn.periodic(f, eq, hb, p_min=lo, p_max=hi, period_max=1000.0,
                             **_mesh(70), ncol=4, ds=0.01, ds_max=0.5, max_points=_mp(500),
                             vectorized=True)
            out += _specials("po", g, po, f=f)
    return out


# ---------------------------------------------------------------------------- abc
@demo("abc", ["abc/abc.f90", "abc/c.abc.1", "abc/c.abc.2"], """
eq = R('eq', '', e='abc', c='abc.1')
for h in eq('HB'):
    R('po', '', h, c='abc.2')
""", off=_NO_PO_BIF)
def b1_abc(cn):
    f = rhs_abc()
    eq = cn.equilibria(f, [0.0, 0.0, 0.0], 0.0, p_max=0.4, directions="forward",
                       vectorized=True, ds=0.02, ds_max=0.1, max_points=130)
    out = _specials("eq", "", eq)
    for hb in _hb_rows(eq):
        lo, hi = _window(hb["p"], 0.25)
        po = cn.periodic(f, eq, hb, p_min=lo, p_max=hi, **_mesh(25), ncol=4, ds=0.02, ds_max=0.1,
                         max_points=_mp(200), vectorized=True)
        out += _specials("po", "", po, f=f)
    return out


# ---------------------------------------------------------------------------- lrz
@demo("lrz", ["lrz/lrz.f90", "lrz/c.lrz"], """
eq = R('eq', '', 'lrz')                 # MXBF=10: AUTO switches at the BP itself
for h in eq('HB'):
    R('po', '', h, IPS=2, ICP=['rho', 'PERIOD'], NMX=35, NPR=2, DS=0.5)
""", off={("eq", "LP"), ("po", "LPC")})
def b1_lrz(cn):
    f = rhs_lorenz()
    opts = {"p_max": 30.0, "vectorized": True, "ds": 0.1, "ds_max": 5.0, "max_points": 50,
                "detect": ("HB", "BP")}
    eq = cn.equilibria(f, [0.0, 0.0, 0.0], 0.0, directions="forward", **opts)
    out = _specials("eq", "", eq)
    branches = list(_eq_switch_all(cn, f, eq, out, "", 10, **opts))
    for br in [eq] + branches:
        for hb in _hb_rows(br):
            po = cn.periodic(f, br, hb, p_max=30.0, **_mesh(35), ncol=4, ds=0.5, ds_max=5.0,
                             max_points=_mp(35), vectorized=True)
            out += _specials("po", "", po, f=f)
    return out


# ---------------------------------------------------------------------------- pp2
@demo("pp2", ["pp2/pp2.f90", "pp2/c.pp2"], """
eq = R('eq', '', 'pp2')                 # MXBF=10: AUTO switches at the BPs itself
R('po', '', eq('HB1'), ICP=['quota', 'PERIOD'], IPS=2, NPR=2,
  UZSTOP={'quota': [0.0, 1.0], 'PERIOD': 36.0})
""")
def b1_pp2(cn):
    f = rhs_pp2()
    opts = {"p_min": 0.0, "p_max": 1.0, "vectorized": True, "ds": 0.02, "ds_max": 0.06, "max_points": 100}
    eq = cn.equilibria(f, [0.0, 0.0], 0.0, directions="forward", **opts)
    out = _specials("eq", "", eq)
    branches = list(_eq_switch_all(cn, f, eq, out, "", 10, **opts))
    hbs = [(br, hb) for br in [eq] + branches for hb in _hb_rows(br)]
    if hbs:
        br, hb = hbs[0]
        po = cn.periodic(f, br, hb, p_min=0.0, p_max=1.0, period_max=36.0, **_mesh(90),
                         ncol=4, ds=0.02, ds_max=0.06, max_points=_mp(100), vectorized=True)
        out += _specials("po", "", po, f=f)
    return out


# ---------------------------------------------------------------------------- tor
@demo("tor", ["tor/tor.f90", "tor/c.tor"], """
eq = R('eq', '', e='tor', c='tor')
po = R('po', '', eq('HB1'), IPS=2, ICP=[1, 11])
R('po', 'BP switch', po('BP1'), ISW=-1, NMX=90)
""", tight={"EPSS": 1e-6})   # at EPSS 1e-7 AUTO's periodic run turns back at its first BP (T 8.69)
def b1_tor(cn):
    f, jac = rhs_tor()
    opts = {"p_min": -0.9, "p_max": -0.4, "jac": jac, "vectorized": True, "ds": 0.001, "ds_max": 0.01,
                "max_points": 125}
    eq = cn.equilibria(f, [0.0, 0.0, 0.0], -0.9, directions="forward", **opts)
    out = _specials("eq", "", eq)
    branches = list(_eq_switch_all(cn, f, eq, out, "", 10, **opts))   # AUTO: MXBF=10
    hbs = [hb for br in [eq] + branches for hb in _hb_rows(br)]
    if hbs:
        po = cn.periodic(f, eq, hbs[0], p_min=-0.9, p_max=-0.4, **_mesh(25), ncol=4,
                         ds=0.001, ds_max=0.01, max_points=_mp(125), vectorized=True, jac=jac)
        out += _specials("po", "", po, f=f, jac=jac)
        bps = [s for s in po.special_points if s.type == "BP"]
        if bps:
            # AUTO: ISW=-1 at BP1, one direction (the two directions of this symmetry-breaking
            # branch are images of each other: the same p, T and special points)
            sw = cn.periodic(f, po, bps[0], p_min=-0.9, p_max=-0.4, **_mesh(25), ncol=4,
                             ds=0.001, ds_max=0.01, max_points=_mp(90), vectorized=True, jac=jac,
                             direction="forward")
            out += _specials("po", "BP switch", sw, f=f, jac=jac)
    return out


# ---------------------------------------------------------------------------- lor
@demo("lor", ["lor/lor.f90", "lor/c.lor.1", "lor/c.lor.2", "lor/c.lor.3", "lor/lor.dat"], """
r1 = R('po', 'period 1', 'lor', c='lor.1')
r2 = R('po', 'period 2', r1('PD1'), c='lor.2')
pds = list(r1('PD')) + list(r2('PD'))
R('po', 'period 4', pds[1], c='lor.3')
""", off={("po", "LPC")})
def b1_lor(cn, demos_dir):
    f = rhs_lorenz()
    text = demos_dir.read("lor/lor.dat").decode().replace("D", "E").replace("d", "e")
    data = np.array([[float(v) for v in ln.split()] for ln in text.splitlines() if ln.strip()])
    t, X = data[:, 0] - data[0, 0], data[:, 1:]
    po1 = cn.periodic(f, orbit=(t, X), p0=280.0, p_min=200.0, direction=-1, **_mesh(20), ncol=4,
                      ds=0.5, ds_max=25.0, max_points=_mp(50), vectorized=True)
    out = _specials("po", "period 1", po1, f=f)
    pd1 = [r for _, r in po1.special.iterrows() if r["type"] == "PD"]
    if not pd1:
        return out
    po2 = cn.periodic(f, po1, pd1[0], p_min=200.0, **_mesh(40), ncol=4, ds=0.1, ds_max=25.0,
                      max_points=_mp(50), vectorized=True)
    out += _specials("po", "period 2", po2, f=f)
    pds = [(po1, r) for r in pd1] + [(po2, r) for _, r in po2.special.iterrows()
                                     if r["type"] == "PD"]
    if len(pds) > 1:
        po4 = cn.periodic(f, pds[1][0], pds[1][1], p_min=200.0, **_mesh(60), ncol=4, ds=0.1,
                          ds_max=25.0, max_points=_mp(50), vectorized=True)
        out += _specials("po", "period 4", po4, f=f)
    return out


# ---------------------------------------------------------------------------- chu
@demo("chu", ["chu/chu.f90", "chu/c.chu"], """
eq = R('eq', '', e='chu', c='chu')
R('po', '', eq('HB1'), IPS=2, ICP=[1, 11])
""", off={("eq", "LP"), ("po", "LPC")})
def b1_chu(cn):
    f = rhs_chua()
    opts = {"vectorized": True, "ds": 0.01, "ds_max": 0.1, "max_points": 100, "detect": ("HB", "BP")}
    eq = cn.equilibria(f, [0.0, 0.0, 0.0], -1.0, directions="forward", **opts)
    out = _specials("eq", "", eq)
    branches = list(_eq_switch_all(cn, f, eq, out, "", -2, **opts))   # AUTO: MXBF=-2
    hbs = [(br, hb) for br in [eq] + branches for hb in _hb_rows(br)]
    if hbs:
        po = cn.periodic(f, hbs[0][0], hbs[0][1], **_mesh(25), ncol=4, ds=0.01, ds_max=0.1,
                         max_points=_mp(100), vectorized=True)
        out += _specials("po", "", po, f=f)
    return out


# ================================================================ the AUTO side
_DRIVER = r'''
import contextlib, io, json, sys, time
sys.path.insert(0, sys.argv[1])
with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
    import auto
TYPES = %(types)r
EXTRA = %(extra)r
NTST_F = %(ntst_f)r
REPEAT = int(sys.argv[2])

def one_pass(record):
    log = {"wall": 0.0, "fortran": 0.0, "ref_wall": 0.0, "rows": [], "runs": 0, "points": 0}

    def R(kind, group, *args, ref_only=False, **kw):
        buf = io.StringIO()
        t0 = time.perf_counter()
        kw = {**kw, **EXTRA}
        if NTST_F > 1 and kind == "po":
            # the constants this run would use (its c-file or the solution it starts from)
            with contextlib.redirect_stdout(io.StringIO()):
                kw["NTST"] = NTST_F * int(auto.load(*args, **kw).c["NTST"])
        with contextlib.redirect_stdout(buf):
            r = auto.run(*args, **kw)
        wall = time.perf_counter() - t0
        text = buf.getvalue()
        if "Total Time" not in text:
            tail = " | ".join(text.strip().splitlines()[-3:])
            raise RuntimeError("AUTO run printed no 'Total Time' (compilation failed?): " + tail)
        ft = sum(float(l.split()[-1]) for l in text.splitlines() if "Total Time" in l)
        if ref_only:
            log["ref_wall"] += wall
        else:
            log["wall"] += wall
            log["fortran"] += ft
            log["runs"] += 1
            log["points"] += sum(len(br) for br in r)
        if record and kind is not None:
            for br in r:              # the branch data (b-file) at each labelled point
                names = list(br.coordnames)
                last = max(br.labels.getIndices())
                for idx in br.labels.getIndices():
                    pt = br[idx]
                    ty = pt["TY name"]
                    if idx == last:
                        ty = "end"
                    elif ty not in TYPES[kind]:
                        continue
                    p = float(pt[names[0]])
                    if kind == "eq":
                        q = float(pt[names[2]])
                    else:
                        q = float(pt["PERIOD"] if "PERIOD" in names else pt["PAR(11)"])
                    log["rows"].append([kind, group + (" [AUTO only]" if ref_only else ""),
                                        TYPES[kind].get(ty, ty), p, q, pt["TY name"]])
        return r
    exec(compile(%(code)r, "demo", "exec"), {"R": R})
    return log

first = one_pass(True)            # compiles the equation file: not timed
best = first if REPEAT == 0 else None
for _ in range(REPEAT):
    log = one_pass(False)
    if best is None or log["fortran"] < best["fortran"]:
        best = log
best["rows"], best["points"] = first["rows"], first["points"]
print("@@JSON@@" + json.dumps(best))
'''


def find_auto(auto_dir):
    cands = [auto_dir, os.environ.get("AUTO_DIR"), "/usr/lib/auto-07p"]
    for d in cands:
        if d and os.path.isfile(os.path.join(d, "python", "auto", "AUTOclui.py")):
            return d
    return None


class DemoSource:
    """AUTO-07p's demos: a ``demos`` directory, or a git clone / bare mirror of AUTO-07p
    (files read with ``git show HEAD:demos/...``)."""

    def __init__(self, path, git=False):
        self.path, self.git = path, git

    def read(self, rel):
        if not self.git:
            with open(os.path.join(self.path, rel), "rb") as fh:
                return fh.read()
        return subprocess.run(["git", "--git-dir", self.path, "show", f"HEAD:demos/{rel}"],
                              capture_output=True, check=True).stdout

    def __str__(self):
        return self.path + (" (git)" if self.git else "")


def find_demos(demos_dir, auto_dir):
    cands = [demos_dir, os.path.join(os.environ["AUTO_DIR"], "demos")
             if os.environ.get("AUTO_DIR") else None,
             auto_dir and os.path.join(auto_dir, "demos"),
             "/work/.mirror/auto-07p+auto-07p/repo"]
    for d in cands:
        if not d:
            continue
        for dd in (d, os.path.join(d, "demos")):
            if os.path.isfile(os.path.join(dd, "ab", "ab.f90")):
                return DemoSource(dd)
        for gd in (d, os.path.join(d, ".git")):
            if os.path.isfile(os.path.join(gd, "HEAD")) and shutil.which("git"):
                src = DemoSource(gd, git=True)
                try:
                    src.read("ab/ab.f90")
                    return src
                except (subprocess.CalledProcessError, OSError):
                    pass
    return None


#: AUTO's convergence and special-point location tolerances for the reference pass
#: (``--auto-tight``): the demos' own EPSL/EPSU/EPSS (1e-4..1e-7) locate special points only
#: that well, so a b1ctrl point closer to the exact value differs from AUTO's by AUTO's error.
AUTO_TIGHT = {"EPSL": 1e-9, "EPSU": 1e-9, "EPSS": 1e-7, "ITNW": 12, "NWTN": 6}


def run_auto(name, auto_dir, demos_dir, repeat, python="python3", extra=None, ntst_factor=1):
    d = DEMOS[name]
    with tempfile.TemporaryDirectory(prefix=f"auto_{name}_") as tmp:
        for rel in d["files"]:
            with open(os.path.join(tmp, os.path.basename(rel)), "wb") as fh:
                fh.write(demos_dir.read(rel))
        drv = os.path.join(tmp, "_driver.py")
        with open(drv, "w") as fh:
            fh.write(_DRIVER % {"types": _TYPES, "code": d["auto"], "extra": dict(extra or {}),
                                "ntst_f": int(ntst_factor)})
        env = dict(os.environ, AUTO_DIR=auto_dir, OMP_NUM_THREADS="1")
        env.pop("PYTHONPATH", None)
        p = subprocess.run([python, drv, os.path.join(auto_dir, "python"), str(repeat)],
                           cwd=tmp, env=env, capture_output=True, text=True, timeout=1800, check=False)
        for line in p.stdout.splitlines():
            if line.startswith("@@JSON@@"):
                return json.loads(line[8:]), ""
        return None, (p.stderr.strip().splitlines() or ["no output"])[-1][:200]


# ================================================================ the b1ctrl side
def _demo_call(name, demos_dir):
    """The demo's b1ctrl side as a call without arguments (its switched-off types set)."""
    from b1ctrl import continuation as cn
    fn = DEMOS[name]["b1ctrl"]
    _OFF[0] = set(DEMOS[name]["off"])
    return (lambda: fn(cn, demos_dir)) if name == "lor" else (lambda: fn(cn))


def run_b1ctrl(name, demos_dir, repeat, record=True):
    call = _demo_call(name, demos_dir)
    try:
        _NPOINTS[0] = 0
        _RECORD[0] = record
        try:
            rows = call()             # warm-up, untimed; its rows are reported
        finally:
            _RECORD[0] = False
        npts = _NPOINTS[0]
        off = DEMOS[name]["off"]
        rows = [r for r in rows if (r[0], r[2]) not in off]
    except Exception as exc:  # noqa: BLE001
        return None, [], f"{type(exc).__name__}: {exc}".splitlines()[0][:200], None
    best = INF
    for _ in range(repeat):
        t0 = time.perf_counter()
        call()
        best = min(best, time.perf_counter() - t0)
    return best, rows, "", npts


_RHS_FACTORIES = ("rhs_ab", "rhs_abc", "rhs_lorenz", "rhs_pp2", "rhs_tor", "rhs_chua")


@contextlib.contextmanager
def _timed_user_functions(acc):
    """Wrap every right-hand side and Jacobian the demos build so that ``acc`` collects the
    wall time spent inside them (``acc["seconds"]``) and their number of calls."""
    saved = {name: globals()[name] for name in _RHS_FACTORIES}

    def timed(g):
        def h(*args, **kw):
            t0 = time.perf_counter()
            try:
                return g(*args, **kw)
            finally:
                acc["seconds"] += time.perf_counter() - t0
                acc["calls"] += 1
        return h

    def factory(make):
        def build(*args, **kw):
            r = make(*args, **kw)
            return tuple(timed(g) for g in r) if isinstance(r, tuple) else timed(r)
        return build

    try:
        for name, make in saved.items():
            globals()[name] = factory(make)
        yield acc
    finally:
        globals().update(saved)


def user_function_time(name, demos_dir, repeat):
    """Time b1ctrl spends in the demo's own numpy right-hand side and Jacobian.

    Untimed by the benchmark proper (the wrappers add about 0.6 us a call): ``repeat``
    instrumented passes after a warm one; the pass with the least total time is kept.

    Returns ``(total_seconds, user_seconds, user_calls)`` or None when b1ctrl fails.
    """
    call = _demo_call(name, demos_dir)
    best = None
    acc = {"seconds": 0.0, "calls": 0}
    try:
        with _timed_user_functions(acc):
            call()
            for _ in range(max(1, repeat)):
                acc.update(seconds=0.0, calls=0)
                t0 = time.perf_counter()
                call()
                total = time.perf_counter() - t0
                if best is None or total < best[0]:
                    best = (total, acc["seconds"], acc["calls"])
    except Exception:  # noqa: BLE001 - the timed pass reports b1ctrl's failures
        return None
    return best


# ================================================================ comparison
def rel(a, b):
    if a is None or b is None or not (np.isfinite(a) and np.isfinite(b)):
        return None
    return abs(a - b) / max(abs(a), abs(b), 1e-3)


def match(auto_rows, b1_rows):
    """Pair points of equal (kind, group, type), nearest first."""
    A, B = list(auto_rows), list(b1_rows)
    used, pairs = set(), []
    for a in A:
        best, bi = INF, None
        for i, b in enumerate(B):
            if i in used or b[:3] != tuple(a[:3]):
                continue
            d = sum(abs(u - v) / max(abs(u), abs(v), 1e-3) for u, v in ((a[3], b[3]), (a[4], b[4]))
                    if np.isfinite(u) and np.isfinite(v))
            if d < best:
                best, bi = d, i
        if bi is not None and (best < 0.05 or a[2] == "end"):
            used.add(bi)
            pairs.append((a, B[bi]))
        else:
            pairs.append((a, None))
    pairs += [(None, b) for i, b in enumerate(B) if i not in used]
    return pairs


def _rel2(p, q, pc, qc):
    """max of the relative differences of (p, q) to the reference (pc, qc), None if any is missing."""
    if pc is None or p is None:
        return None
    r = [rel(p, pc), rel(q, qc)]
    return None if None in r else max(r)


def fmt(v, w=14):
    return f"{v:{w}.8g}" if v is not None and np.isfinite(v) else " " * (w - 1) + "-"


def fmtr(v):
    return f"{v:8.1e}" if v is not None else "       -"


def main(argv=None):
    from b1ctrl.fileio import write_atomic     # b1ctrl is imported where used, as in run_b1ctrl
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--demos", default=",".join(DEMOS), help="comma-separated list")
    ap.add_argument("--repeat", type=int, default=3, help="best of N timed runs")
    ap.add_argument("--auto-dir", help="AUTO-07p install (default $AUTO_DIR, /usr/lib/auto-07p)")
    ap.add_argument("--auto-demos", help="AUTO-07p's demos directory (default $AUTO_DIR/demos)")
    ap.add_argument("--python", default="python3", help="Python that runs AUTO's CLUI")
    ap.add_argument("--b1ctrl-only", action="store_true", help="run b1ctrl's side only")
    ap.add_argument("--po-points-factor", type=float, default=1.0,
                    help="b1ctrl's max_points on periodic branches = factor * AUTO's NMX "
                         "(default 1: the same step count)")
    ap.add_argument("--auto-tight", action="store_true",
                    help="also run AUTO (timed) at EPSL=EPSU=1e-9, EPSS=1e-7 and compare b1ctrl's points and time with it")
    ap.add_argument("--period-weight", type=float, default=0.0,
                    help="weight of the period in b1ctrl's arclength (default 0, as AUTO's THL in every demo)")
    ap.add_argument("--refine-mesh", action="store_true",
                    help="b1ctrl refines the mesh beyond AUTO's NTST (its default) instead of "
                         "keeping NTST fixed as AUTO does")
    ap.add_argument("--converged", type=int, default=0, metavar="F",
                    help="also run b1ctrl's periodic branches, and AUTO's at the tight tolerances, "
                         "(untimed) on F times AUTO's NTST: the discretisation-converged reference "
                         "of the periodic special points")
    ap.add_argument("--user-time", action="store_true",
                    help="also measure (in separate, untimed passes) how much of b1ctrl's time "
                         "is spent in the demo's own numpy right-hand side and Jacobian")
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    ap.add_argument("--markdown", metavar="FILE", help="write the tables as Markdown")
    a = ap.parse_args(argv)
    names = [s.strip() for s in a.demos.split(",") if s.strip()]
    _PO_FACTOR[0] = a.po_points_factor
    _PERIOD_WEIGHT[0] = a.period_weight
    _REFINE[0] = a.refine_mesh
    bad = [n for n in names if n not in DEMOS]
    if bad:
        ap.error(f"unknown demos {bad}; available: {', '.join(DEMOS)}")

    auto_dir = find_auto(a.auto_dir)
    demos_dir = find_demos(a.auto_demos, auto_dir)
    with_auto = not a.b1ctrl_only
    if with_auto and (auto_dir is None or shutil.which(a.python) is None):
        print("AUTO-07p not found (apt-get install auto-07p gfortran, or set AUTO_DIR); "
              "use --b1ctrl-only to run b1ctrl's side alone")
        return 2
    if demos_dir is None and (with_auto or "lor" in names):
        print("AUTO-07p demos not found: pass --auto-demos DIR (AUTO-07p's source 'demos' "
              "folder, https://github.com/auto-07p/auto-07p)")
        if with_auto:
            return 2
        names = [n for n in names if n != "lor"]

    results, md = [], []
    for name in names:
        au, au_msg = (run_auto(name, auto_dir, demos_dir, a.repeat, a.python)
                      if with_auto else (None, "not run"))
        t_b1, b1_rows, b1_msg, n_b1 = run_b1ctrl(name, demos_dir, a.repeat)
        n_au = au["points"] if au else None
        auto_rows = au["rows"] if au else []
        pairs = match(auto_rows, b1_rows)
        tight, t_tight, n_tight = {}, None, None
        if with_auto and a.auto_tight:
            # AUTO at tight tolerances, timed as the demo pass: b1ctrl's rel. difference to it,
            # and the ratio at (about) equal accuracy
            au_t, _ = run_auto(name, auto_dir, demos_dir, a.repeat, a.python,
                               extra={**AUTO_TIGHT, **DEMOS[name]["tight"]})
            t_tight = au_t["fortran"] if au_t else None
            n_tight = au_t["points"] if au_t else None
            for xt, yt in match(au_t["rows"] if au_t else [], b1_rows):
                if xt is not None and yt is not None:
                    tight[id(yt)] = (xt[3], xt[4])
        conv, conv_auto = {}, {}     # b1ctrl row -> its converged (p, q); AUTO's converged (p, q)
        if a.converged > 1:
            # the same branches on a finer mesh, untimed: which demo-NTST value is closer
            row_of_conv = {}         # converged row -> the demo-NTST b1ctrl row it matches
            _NTST_FACTOR[0] = a.converged
            try:
                _, c_rows, _, _ = run_b1ctrl(name, demos_dir, 0, record=False)
            finally:
                _NTST_FACTOR[0] = 1
            for yb, zc in match(b1_rows, c_rows):
                if yb is not None and zc is not None and yb[0] == "po" and yb[2] != "end":
                    conv[id(yb)] = (zc[3], zc[4])
                    row_of_conv[id(zc)] = yb
            if with_auto:
                # AUTO on the same finer mesh at the tight tolerances (untimed): the two codes'
                # converged values side by side, free of both NTST-25 discretisation errors
                au_c, _ = run_auto(name, auto_dir, demos_dir, 0, a.python,
                                   extra={**AUTO_TIGHT, **DEMOS[name]["tight"]},
                                   ntst_factor=a.converged)
                for xc, zc in match(au_c["rows"] if au_c else [], c_rows):
                    if xc is not None and zc is not None and id(zc) in row_of_conv:
                        conv_auto[id(row_of_conv[id(zc)])] = (xc[3], xc[4])
        t_auto = au["fortran"] if au else None
        t_wall = au["wall"] if au else None
        ratio = t_b1 / t_auto if (t_b1 is not None and t_auto) else None
        ratio_t = t_b1 / t_tight if (t_b1 is not None and t_tight) else None
        head = (f"== {name}: AUTO {fmt(t_auto, 8).strip()} s (wall {fmt(t_wall, 8).strip()} s), "
                f"b1ctrl {fmt(t_b1, 8).strip()} s, ratio b1ctrl/AUTO "
                f"{'-' if ratio is None else f'{ratio:.1f}'}; points AUTO {n_au}, b1ctrl {n_b1}")
        if t_tight:
            head += f"; tight AUTO {t_tight:.3g} s ({n_tight} points), ratio {ratio_t:.1f}"
        lines = [head]
        user = user_function_time(name, demos_dir, a.repeat) if a.user_time else None
        if user is not None:
            total, t_user, n_user = user
            lines.append(f"   b1ctrl in the demo's own f/jac: {t_user:.3g} s in {n_user} calls "
                         f"({100 * t_user / total:.0f} % of its {total:.3g} s"
                         + (f"; {t_user / t_auto:.2f} x AUTO's whole time)" if t_auto else ")"))
        if au_msg:
            lines.append(f"   AUTO: {au_msg}")
        if b1_msg:
            lines.append(f"   b1ctrl failed: {b1_msg}")
        lines.append(f"   {'branch':24s} {'type':4s} {'p AUTO':>14s} {'p b1ctrl':>14s} "
                     f"{'rel':>8s} {'U1|T AUTO':>14s} {'U1|T b1ctrl':>14s} {'rel':>8s}")
        rows_out = []
        for x, y in pairs:
            r = x or y
            kind, grp, ty = r[0], r[1], r[2]
            pa, qa = (x[3], x[4]) if x else (None, None)
            pb, qb = (y[3], y[4]) if y else (None, None)
            rp, rq = rel(pa, pb), rel(qa, qb)
            lbl = f"{kind} {grp}".strip()
            lines.append(f"   {lbl[:24]:24s} {ty:4s} {fmt(pa)} {fmt(pb)} {fmtr(rp)} "
                         f"{fmt(qa)} {fmt(qb)} {fmtr(rq)}")
            pt, qt = tight.get(id(y), (None, None)) if y is not None else (None, None)
            pc, qc = conv.get(id(y), (None, None)) if y is not None else (None, None)
            pac, qac = conv_auto.get(id(y), (None, None)) if y is not None else (None, None)
            if pc is not None:
                lines.append(f"   {'':24s} {'':4s} converged ({a.converged} NTST): p {fmt(pc).strip()}, "
                             f"T {fmt(qc).strip()}; rel. diff AUTO "
                             f"{fmtr(_rel2(pa, qa, pc, qc)).strip()}, b1ctrl "
                             f"{fmtr(_rel2(pb, qb, pc, qc)).strip()}"
                             + (f"; AUTO on {a.converged} NTST: p {fmt(pac).strip()}, T "
                                f"{fmt(qac).strip()}, rel. diff {fmtr(_rel2(pac, qac, pc, qc)).strip()}"
                                if pac is not None else ""))
            check = None
            if x is None and y is not None and tuple(y[:5]) in _ORBITS:
                # a point AUTO does not report: the integrated monodromy decides
                closure, dist = ivp_check(ty, pb, qb, *_ORBITS[tuple(y[:5])])
                check = {"closure": closure, "distance": dist}
                lines.append(f"   {'':24s} {'':4s} IVP check: closure {closure:.1e}, "
                             f"multiplier {dist:.1e} from its critical value")
            rows_out.append({"branch": lbl, "type": ty, "p_auto": pa, "p_b1ctrl": pb, "rel_p": rp,
                                 "q_auto": qa, "q_b1ctrl": qb, "rel_q": rq,
                                 "q": "U(1)" if kind == "eq" else "period",
                                 "p_auto_tight": pt, "q_auto_tight": qt,
                                 "rel_p_tight": rel(pt, pb), "rel_q_tight": rel(qt, qb),
                                 "p_converged": pc, "q_converged": qc,
                                 "rel_auto_converged": _rel2(pa, qa, pc, qc),
                                 "rel_b1ctrl_converged": _rel2(pb, qb, pc, qc),
                                 "p_auto_converged": pac, "q_auto_converged": qac,
                                 "rel_converged": _rel2(pac, qac, pc, qc),
                                 "ivp_check": check})
        ends = [f"{r[0]} {r[1]}".strip() + ": " + r[5] for r in b1_rows if r[2] == "end"]
        if ends:
            lines.append("   b1ctrl branch ends: " + "; ".join(ends))
        print("\n".join(lines), flush=True)
        results.append({"demo": name, "auto_seconds": t_auto, "auto_wall_seconds": t_wall,
                            "auto_tight_seconds": t_tight, "ratio_tight": ratio_t,
                            "auto_tight_points": n_tight,
                            "auto_runs": au["runs"] if au else None, "b1ctrl_seconds": t_b1,
                            "auto_points": n_au, "b1ctrl_points": n_b1,
                            "ratio": ratio, "auto_message": au_msg,
                            "b1ctrl_user_seconds": user[1] if user else None,
                            "b1ctrl_user_calls": user[2] if user else None, "b1ctrl_message": b1_msg,
                            "points": rows_out, "b1ctrl_branch_ends": ends})
        md.append((name, t_auto, t_wall, t_b1, ratio, rows_out, ends, au_msg, b1_msg, n_au, n_b1,
                   t_tight, ratio_t, n_tight, user))

    if a.json:
        write_atomic(a.json, json.dumps(results, indent=2, default=str))
        print(f"wrote {a.json}")
    if a.markdown:
        write_atomic(a.markdown, markdown(md))
        print(f"wrote {a.markdown}")
    return 0


def markdown(md):
    g = lambda v, w=8: "-" if v is None or not np.isfinite(v) else f"{v:.{w}g}"
    e = lambda v: "-" if v is None else f"{v:.1e}"
    out = [("| demo | AUTO (s) | AUTO wall (s) | b1ctrl (s) | b1ctrl/AUTO | tight AUTO (s, points) "
            "| b1ctrl/tight AUTO | points AUTO / b1ctrl "
           "| special points matched | max rel. diff (matched) | max rel. diff to tight AUTO "
            "| periodic, to converged: AUTO / b1ctrl | converged: AUTO vs b1ctrl "
            "| b1ctrl only: IVP check | b1ctrl in the demo's f/jac: s (x AUTO's time) |"),
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, ta, tw, tb, ratio, rows, ends, am, bm, n_au, n_b1, tt, rt, nt, user in md:
        sp = [r for r in rows if r["type"] != "end"]
        both = [r for r in sp if r["p_auto"] is not None and r["p_b1ctrl"] is not None]
        na = sum(r["p_auto"] is not None for r in sp)
        nb = sum(r["p_b1ctrl"] is not None for r in sp)
        mx = max([max(r["rel_p"] or 0, r["rel_q"] or 0) for r in both], default=None)
        bt = [r for r in both if r.get("p_auto_tight") is not None]
        mt = max([max(r["rel_p_tight"] or 0, r["rel_q_tight"] or 0) for r in bt], default=None)
        bc = [r for r in both if r.get("rel_b1ctrl_converged") is not None]
        conv = (f"{e(max(r['rel_auto_converged'] for r in bc))} / "
                f"{e(max(r['rel_b1ctrl_converged'] for r in bc))} ({len(bc)} points)"
                if bc else "-")
        ba = [r for r in both if r.get("rel_converged") is not None]
        conv_ab = f"{e(max(r['rel_converged'] for r in ba))} ({len(ba)} points)" if ba else "-"
        checked = [r["ivp_check"] for r in sp if r.get("ivp_check")]
        # the distance is a check only where the integrated orbit closes (IVP_CLOSURE)
        chk = [c["distance"] for c in checked if c["closure"] <= IVP_CLOSURE]
        only = sum(r["p_auto"] is None for r in sp)
        out.append(f"| {name} | {g(ta, 3)} | {g(tw, 3)} | {g(tb, 3)} | "
                   f"{'-' if ratio is None else f'{ratio:.1f}'} | {g(tt, 3)}, {nt} | "
                   f"{'-' if rt is None else f'{rt:.1f}'} | {n_au} / {n_b1} | "
                   f"{len(both)} of {na} AUTO "
                   f"/ {nb} b1ctrl | {e(mx)} | {e(mt)} ({len(bt)} points) | {conv} | {conv_ab} | "
                   + (f"{only}: {len(chk)} with closure <= {IVP_CLOSURE:g}, multiplier within "
                      f"{e(max(chk))} |" if chk else f"{only}: none checked |")
                   + (f" {user[1]:.3g} ({user[1] / ta:.2f}) |" if user and ta
                      else f" {user[1]:.3g} |" if user else " - |"))
    out.append("")
    for name, ta, tw, tb, ratio, rows, ends, am, bm, *_ in md:
        out += [f"### {name}", ""]
        if am:
            out.append(f"AUTO: {am}  ")
        if bm:
            out.append(f"b1ctrl failed: {bm}  ")
        out += ["| branch | type | p AUTO | p b1ctrl | rel | U(1) or T, AUTO | b1ctrl | rel "
                "| p, U(1) or T, tight AUTO | rel | p, T converged | rel AUTO | rel b1ctrl "
                "| p, T converged, AUTO | rel | IVP check (b1ctrl only) |",
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for r in rows:
            tq = r.get("q_auto_tight")
            tr = max(r.get("rel_p_tight") or 0, r.get("rel_q_tight") or 0) if tq is not None else None
            out.append(f"| {r['branch']} | {r['type']} | {g(r['p_auto'])} | "
                       f"{g(r['p_b1ctrl'])} | {e(r['rel_p'])} | {g(r['q_auto'])} | "
                       f"{g(r['q_b1ctrl'])} | {e(r['rel_q'])} | "
                       f"{g(r.get('p_auto_tight'))}, {g(tq)} | {e(tr)} | "
                       f"{g(r.get('p_converged'))}, {g(r.get('q_converged'))} | "
                       f"{e(r.get('rel_auto_converged'))} | {e(r.get('rel_b1ctrl_converged'))} | "
                       f"{g(r.get('p_auto_converged'))}, {g(r.get('q_auto_converged'))} | "
                       f"{e(r.get('rel_converged'))} | "
                       + (f"closure {e(r['ivp_check']['closure'])}, multiplier "
                          f"{e(r['ivp_check']['distance'])} |" if r.get("ivp_check") else "- |"))
        if ends:
            out += ["", "b1ctrl branch ends: " + "; ".join(ends)]
        out.append("")
    return "\n".join(out)


if __name__ == "__main__":
    sys.exit(main())
