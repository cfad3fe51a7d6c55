"""Linear prediction vs continuation: where does an eigenvalue of the linearizations along the
branch cross the imaginary axis, compared with the refined LP/HB points of the continuation."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

__all__ = ["linear_crossings", "crosscheck_table"]


def linear_crossings(eq, imag_tol=1e-6):
    """Sign changes of the leading real / complex eigenvalue real parts between branch points.

    For every pair of consecutive points, the largest real part among real eigenvalues (LP-like)
    and among complex pairs (HB-like) is compared; a sign change is located by linear
    interpolation in the continuation parameter. This is what a classical linear analysis on a
    grid of trims predicts.

    Parameters
    ----------
    eq : EquilibriumBranch
        Equilibrium branch of the continuation engine.
    imag_tol : float
        Eigenvalues with ``|imag|`` below this count as real.

    Returns
    -------
    list of dict: type ('LP' | 'HB'), p (interpolated), index (segment start), omega (HB)
    """
    lam = np.asarray(eq.eigenvalues)
    p = np.asarray(eq.p)
    out = []
    for kind in ("LP", "HB"):
        if kind == "LP":
            # a real eigenvalue through zero <=> det(f_x) = prod(lambda) changes sign
            vals = np.prod(lam, axis=1).real
        else:
            vals = []
            for row in lam:
                sel = np.abs(row.imag) > imag_tol * max(1.0, np.abs(row).max())
                vals.append(row[sel].real.max() if np.any(sel) else np.nan)
            vals = np.asarray(vals)
        for i in range(len(vals) - 1):
            a, b = vals[i], vals[i + 1]
            if np.isnan(a) or np.isnan(b) or a == b or np.sign(a) == np.sign(b):
                continue
            t = a / (a - b)
            rec = {"type": kind, "p": p[i] + t * (p[i + 1] - p[i]), "index": i}
            if kind == "HB":
                row = lam[i]
                cplx = row[np.abs(row.imag) > imag_tol]
                rec["omega"] = float(np.abs(cplx[np.argmax(cplx.real)].imag))
            out.append(rec)
    return sorted(out, key=lambda r: r["index"])


def crosscheck_table(eq, model_label, cp_name):
    """Table: each LP/HB of the continuation beside the linear prediction and their difference (deg).

    Parameters
    ----------
    eq : EquilibriumBranch
        Equilibrium branch of the continuation engine.
    model_label : str
        Model name for the table's ``model`` column.
    cp_name : str
        Continuation-parameter name for the table.
    """
    lin = linear_crossings(eq)
    rows = []
    used = set()
    for _, s in eq.special.iterrows():
        if s["type"] not in ("LP", "HB"):
            continue
        # a linear crossing belongs to this point only if it lies within ~0.5 deg of it
        cands = [(abs(r["p"] - s["p"]), k) for k, r in enumerate(lin)
                 if r["type"] == s["type"] and k not in used and abs(r["p"] - s["p"]) < math.radians(0.5)]
        lp = None
        if cands:
            d, k = min(cands)
            used.add(k)
            lp = lin[k]["p"]
        x = np.asarray(s["x"])
        rows.append({
            "model": model_label, "type": s["type"], f"{cp_name}_continuation_deg": math.degrees(s["p"]),
            f"{cp_name}_linear_deg": math.degrees(lp) if lp is not None else np.nan,
            "difference_deg": math.degrees(s["p"] - lp) if lp is not None else np.nan,
            "alpha_deg": math.degrees(x[0]),
            "l1": s.get("l1", np.nan), "residual": s.get("residual", np.nan),
            "nonlinear_adds": ("criticality: " + ("supercritical" if s.get("l1", 0) < 0 else "subcritical"))
            if s["type"] == "HB" else "fold: jump / hysteresis, branch turning",
        })
    for k, r in enumerate(lin):
        if k not in used:
            rows.append({"model": model_label, "type": r["type"] + " (linear only)",
                         f"{cp_name}_continuation_deg": np.nan, f"{cp_name}_linear_deg": math.degrees(r["p"]),
                         "difference_deg": np.nan, "alpha_deg": np.nan, "l1": np.nan, "residual": np.nan,
                         "nonlinear_adds": "not confirmed by continuation"})
    return pd.DataFrame(rows)
