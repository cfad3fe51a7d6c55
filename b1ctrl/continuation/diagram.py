"""Bifurcation-diagram driver: equilibria, the periodic branch from every Hopf point, period-doubling
switching to a given depth (the sequence of runs an AUTO session makes by hand, Sec. III.B).

Generic: ``f(x, p)`` with any state; the caller converts to its own units.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from b1ctrl.continuation._common import ContinuationError
from b1ctrl.continuation.equilibria import equilibria
from b1ctrl.continuation.periodic import periodic as periodic_branch

__all__ = ["Diagram", "diagram"]


@dataclass
class Diagram:
    """Result of :func:`diagram`.

    Attributes
    ----------
    equilibrium : EquilibriumBranch
    periodic : list of (str, PeriodicBranch, str)
        ``(label, branch, parent label)``; the parent of a branch from a Hopf point is ``"equilibrium"``.
    seconds : dict
        Wall-clock time of the ``"equilibria"`` and ``"periodic"`` stages, s.
    """

    equilibrium: object
    periodic: list = field(default_factory=list)
    seconds: dict = field(default_factory=dict)


class _BranchView:
    """A periodic branch cut at a given point count (points, special, status, message, orbit)."""

    def __init__(self, po, stop, message):
        self._po = po
        self.points = po.points.iloc[:stop].reset_index(drop=True)
        sp = po.special
        self.special = sp[sp["index"] < stop].reset_index(drop=True) if "index" in sp else sp
        self.status = "reached a Hopf point"
        self.message = message
        self.state_names = getattr(po, "state_names", None)

    def orbit(self, i, *args, **kwargs):
        return self._po.orbit(i, *args, **kwargs)

    def __getattr__(self, name):
        return getattr(self._po, name)


def _cut_at_hopf(po, tol_amp=4.0):
    """End a periodic branch where its amplitude collapses again (it has reached a Hopf point).

    The engine follows the branch through a Hopf point and back out along the same orbits; a
    branch from one Hopf that ends at another (an LCO "bubble") is cut at the first point after
    the growth phase whose amplitude is within ``tol_amp`` times the starting amplitude.
    """
    amp = po.points["amplitude"].to_numpy() if "amplitude" in po.points else None
    if amp is None or len(amp) < 4:
        return po, None
    a0 = max(amp[0], 1e-12)
    grown = np.flatnonzero(amp > 10 * tol_amp * a0)
    if not grown.size:
        return po, None
    idx = np.arange(len(amp))
    after = idx > grown[0]
    back = np.flatnonzero(after & (amp < tol_amp * a0))
    # or a local minimum far below the maximum (the branch passed through the Hopf point)
    mins = np.flatnonzero(after[1:-1] & (amp[1:-1] < amp[:-2]) & (amp[1:-1] < amp[2:])
                          & (amp[1:-1] < 0.1 * amp.max())) + 1
    cands = np.concatenate([back, mins])
    if not cands.size:
        return po, None
    stop = int(cands.min()) + 1
    p_end = float(po.points["p"].iloc[stop - 1])
    msg = f"amplitude collapsed at p = {p_end:.8g}: the branch ends on a Hopf point"
    return _BranchView(po, stop, msg), p_end


def diagram(f, x0, p0, *, p_min, p_max, jac=None, dfdp=None, f_vec=None, jac_vec=None, state_names=None,
            ds=None, ds_max=None, max_points=4000, periodic=False, pd_depth=1, ntst=40, ncol=4,
            max_points_po=200, period_max=200.0, po_p_window=None, progress=None, orbit_starts=(),
            homoclinic_tol=None) -> Diagram:
    """Equilibrium branch, periodic branches from every Hopf point, and PD switching.

    Parameters
    ----------
    f : callable
        ``f(x, p) -> ndarray (n,)``.
    x0 : array_like
        Equilibrium at ``p0`` (start of the branch).
    p0 : float
        Start parameter.
    p_min, p_max : float
        Parameter window of the equilibrium branch.
    jac, dfdp : callable, optional
        ``df/dx (n, n)`` and ``df/dp (n,)`` at a point (finite differences if omitted).
    f_vec, jac_vec : callable, optional
        Versions of ``f`` and ``jac`` over many points (``x`` of shape ``(k, n)``, ``p`` scalar) used
        for the collocation of periodic orbits; ``f`` is used point-wise when omitted.
    state_names : list of str, optional
        Names of the states (columns of the branch tables).
    ds, ds_max : float, optional
        Initial and largest equilibrium step (defaults: 0.2 % and 2 % of the window).
    max_points : int
        Maximum number of equilibrium points.
    periodic : bool
        Continue periodic orbits from every Hopf point.
    pd_depth : int
        Levels of period-doubling switching (0: none).
    ntst, ncol : int
        Collocation mesh intervals and points per interval.
    max_points_po : int
        Maximum number of orbits per periodic branch.
    period_max : float
        Periodic branches stop beyond this period (doubled on PD branches).
    homoclinic_tol : float, optional
        Periodic branches also end where their period grows at a fixed parameter (a homoclinic
        orbit; see :func:`~b1ctrl.continuation.periodic.periodic`).
    po_p_window : (float, float), optional
        Parameter window of the periodic branches (default ``(p_min, p_max)``).
    progress : callable, optional
        Called with one-line progress messages.
    orbit_starts : sequence of (str, (t, X), float)
        Periodic branches started from orbits found otherwise (e.g. a settled simulation), one
        period ``t`` (N,), ``X`` (N, n) at parameter ``p0``: ``(label, (t, X), p0)``. They reach
        families no Hopf point leads to (isolas); followed both ways, with PD switching.

    Returns
    -------
    Diagram

    Examples
    --------
    >>> import numpy as np
    >>> from b1ctrl import continuation as cn
    >>> f = lambda x, p: np.array([p * x[0] - x[1] - x[0] * (x[0]**2 + x[1]**2),
    ...                            x[0] + p * x[1] - x[1] * (x[0]**2 + x[1]**2)])
    >>> d = cn.diagram(f, [0.0, 0.0], -0.5, p_min=-0.5, p_max=0.5)
    >>> d.equilibrium.special["type"].tolist()
    ['HB']
    """
    say = progress or (lambda msg: None)
    span = max(p_max - p_min, 0.1)
    t0 = time.perf_counter()
    eq = equilibria(f, x0, p0, p_min=p_min, p_max=p_max, jac=jac, dfdp=dfdp, state_names=state_names,
                    ds=ds or 0.002 * span, ds_max=ds_max or 0.02 * span, max_points=max_points)
    out = Diagram(eq)
    out.seconds["equilibria"] = time.perf_counter() - t0
    say(f"equilibria: {len(eq.points)} points, {len(eq.special)} special points ({eq.status})")
    if not periodic:
        return out
    lo, hi = (p_min, p_max) if po_p_window is None else po_p_window
    fv, vec = (f_vec, True) if f_vec is not None else (f, False)
    common = dict(p_min=lo, p_max=hi, ncol=ncol, vectorized=vec, jac=jac_vec if vec else jac,
                  max_points=max_points_po, state_names=state_names, homoclinic_tol=homoclinic_tol)
    t1 = time.perf_counter()
    hbs = eq.special[eq.special["type"] == "HB"]
    reached = []  # Hopf parameters where an earlier periodic branch ended
    for k, (_, row) in enumerate(hbs.iterrows()):
        label = f"LCO from HB{k + 1}"
        if any(abs(row["p"] - pe) < 1e-4 * max(1.0, abs(pe)) + 1e-6 for pe in reached):
            say(f"{label}: skipped, it is the other end of an LCO branch already computed")
            continue
        try:
            po = periodic_branch(fv, eq, row, ntst=ntst, period_max=period_max, **common)
        except ContinuationError as exc:
            say(f"{label}: failed to start ({exc})")
            continue
        po, p_end = _cut_at_hopf(po)
        if p_end is not None:
            reached.append(p_end)
        out.periodic.append((label, po, "equilibrium"))
        say(f"{label}: {len(po.points)} orbits, special {list(po.special['type'])} ({po.status})")
        _switch_pds(out, fv, label, po, pd_depth, period_max, common, say)
    for label, orbit, p_start in orbit_starts:
        try:
            po = periodic_branch(fv, orbit=orbit, p0=p_start, ntst=ntst, period_max=period_max, **common)
        except ContinuationError as exc:
            say(f"{label}: failed to start ({exc})")
            continue
        out.periodic.append((label, po, "orbit"))
        say(f"{label}: {len(po.points)} orbits, special {list(po.special['type'])} ({po.status})")
        _switch_pds(out, fv, label, po, pd_depth, period_max, common, say)
    out.seconds["periodic"] = time.perf_counter() - t1
    return out


def _switch_pds(out, fv, label, po, pd_depth, period_max, common, say):
    """Period-doubling switching from ``po`` down to ``pd_depth`` levels (appends to ``out``)."""
    queue = [(label, po, 1)]
    while queue:
        plabel, pbr, depth = queue.pop(0)
        if depth > pd_depth:
            continue
        pds = pbr.special[pbr.special["type"] == "PD"]
        children = []
        for j, (_, prow) in enumerate(pds.iterrows()):
            lab2 = f"{plabel} / PD{j + 1}"
            twin = next((lab for lab, br in children if _passes_through_doubled(br, prow)), None)
            if twin is not None:
                # a period-2 family born at one PD often ends at the next one on the same parent:
                # switching there again would trace the same family a second time
                say(f"{lab2}: skipped, the doubled orbit at this PD lies on {twin}")
                continue
            try:
                po2 = periodic_branch(fv, pbr, prow, period_max=2 * period_max, **common)
            except ContinuationError as exc:
                say(f"{lab2}: switching failed ({exc})")
                continue
            out.periodic.append((lab2, po2, plabel))
            children.append((lab2, po2))
            say(f"{lab2}: {len(po2.points)} orbits, special {list(po2.special['type'])} ({po2.status})")
            queue.append((lab2, po2, depth + 1))


def _passes_through_doubled(branch, pd_row, p_tol=2e-4, period_rtol=2e-3):
    """Whether ``branch`` (a period-2 family) reaches the doubled orbit of the PD point ``pd_row``.

    Checked on the branch's special points and orbits: a parameter within ``p_tol`` and a period within
    ``period_rtol`` (relative) of twice the PD orbit's period.
    """
    p0, t2 = float(pd_row["p"]), 2.0 * float(pd_row["period"])
    for tab in (branch.special, branch.points):
        if not len(tab) or "period" not in tab:
            continue
        p = tab["p"].to_numpy(dtype=float)
        per = tab["period"].to_numpy(dtype=float)
        if np.any((np.abs(p - p0) <= p_tol) & (np.abs(per - t2) <= period_rtol * t2)):
            return True
    return False
