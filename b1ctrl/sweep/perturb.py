"""Perturbed models: a copy of the nominal data with declared quantities scaled or offset.

The shipped data files are never touched: the nominal :class:`~b1ctrl.aircraft.AircraftData` is
read once per process and every task works on a deep copy of it in memory.

Targets (``kind`` is ``scale`` = multiply by the value, or ``offset`` = add the value, SI units)
--------------------------------------------------------------------------------------------------
``stiffness``
    Grid axes only: the flown modal frequencies are ``value x`` the C1 frequencies (Table 2), as
    ``b1ctrl.aircraft("C1", stiffness=value)``; the value is absolute, not a factor on the
    configuration's own frequencies.
``rigid:<column>``
    A rigid-table column (``CZ0``, ``CZ_alpha``, ``CZ_delta_sht``, ``CZ_delta_cv``, ``CZ_q``,
    ``CM0``, ``CM_alpha``, ``CM_delta_sht``, ``CM_delta_cv``, ``CM_q``) at every breakpoint. A
    constant factor or offset keeps the natural cubic splines exactly as smooth as the nominal
    ones; with ``alpha_bump_deg`` the change is weighted by a Gaussian in alpha (smooth, so the
    splines stay C2 and no kink can create a spurious bifurcation).
``elastic:<row>:<column>``
    A generalized coefficient of ``aero_elastic.csv``: ``row`` is ``Z``, ``M`` or ``eta1`` ...,
    ``column`` is ``const``, ``alpha``, ``delta_sht``, ``delta_cv``, ``q``, ``alpha_dot``,
    ``eta<j>``, ``eta<j>_dot``; ``*`` in either place means every cell the model uses (rows ``Z``
    and ``M`` have only the eta columns).
``mass:M``, ``mass:Iyy``
    Vehicle mass (kg) and pitch inertia (kg m^2).
``modes:frequency[:<i>]``, ``modes:generalized_mass[:<i>]``, ``modes:damping[:<i>]``
    Modal frequencies (rad/s), generalized masses (kg m^2), damping ratios, of every mode or of
    mode ``i`` (1-based).
"""
from __future__ import annotations

import copy
import functools
import math
import re
from dataclasses import replace

import numpy as np

from b1ctrl.errors import InputError

__all__ = ["RIGID_TARGETS", "check_target", "perturbed_aircraft"]

RIGID_TARGETS = ("CZ0", "CZ_alpha", "CZ_delta_sht", "CZ_delta_cv", "CZ_q",
                 "CM0", "CM_alpha", "CM_delta_sht", "CM_delta_cv", "CM_q")
_ELASTIC_RIGID_VARS = ("const", "alpha", "delta_sht", "delta_cv", "q", "alpha_dot")
_MODE_FIELDS = ("frequency", "generalized_mass", "damping")
_ELASTIC_RE = re.compile(r"^elastic:(\*|Z|M|eta[1-9][0-9]*):(\*|const|alpha|delta_sht|delta_cv|q|alpha_dot|"
                         r"eta[1-9][0-9]*|eta[1-9][0-9]*_dot)$")
_MODES_RE = re.compile(r"^modes:(frequency|generalized_mass|damping)(?::([1-9][0-9]*))?$")


def check_target(target, kind, where="target"):
    """Refuse a malformed target or kind with an :class:`InputError` naming ``where``.

    Parameters
    ----------
    target : str
        Address of the perturbed quantity (module docstring).
    kind : str
        ``"scale"`` or ``"offset"``.
    where : str
        Location in the spec for the message.
    """
    if kind not in ("scale", "offset"):
        raise InputError(f"{where}: kind must be 'scale' or 'offset', got {kind!r}")
    if target == "stiffness":
        return
    if target.startswith("rigid:"):
        if target[6:] not in RIGID_TARGETS:
            raise InputError(f"{where}: unknown rigid column {target[6:]!r} (one of {', '.join(RIGID_TARGETS)})")
        return
    m = _ELASTIC_RE.match(target)
    if m:
        if m.group(1) in ("Z", "M") and m.group(2) in _ELASTIC_RIGID_VARS:
            raise InputError(f"{where}: {target}: rows Z and M have only eta columns (their rigid terms are the "
                             "rigid tables: use rigid:CZ_... / rigid:CM_...)")
        return
    if _MODES_RE.match(target) or target in ("mass:M", "mass:Iyy"):
        return
    raise InputError(f"{where}: unknown target {target!r} (rigid:<column>, elastic:<row>:<column>, mass:M, "
                     "mass:Iyy, modes:frequency[:i], modes:generalized_mass[:i], modes:damping[:i], stiffness)")


@functools.lru_cache(maxsize=8)
def _nominal(data, need_elastic):
    from b1ctrl.aircraft.datafiles import load_data

    return load_data(data, need_elastic=need_elastic)


def _apply(v0, value, kind, weight=1.0):
    return v0 * (1.0 + (value - 1.0) * weight) if kind == "scale" else v0 + value * weight


def _elastic_cells(el, row, col, nm):
    """(container, index) pairs of every model cell the address names."""
    rows = ["Z", "M"] + [f"eta{i + 1}" for i in range(nm)] if row == "*" else [row]
    eta = [f"eta{i + 1}" for i in range(nm)]
    etad = [f"eta{i + 1}_dot" for i in range(nm)]
    cols = list(_ELASTIC_RIGID_VARS) + eta + etad if col == "*" else [col]
    out = []
    for r in rows:
        if r in ("Z", "M"):
            for c in cols:
                if c in eta:
                    out.append((el[r]["eta"], eta.index(c)))
                elif c in etad:
                    out.append((el[r]["eta_dot"], etad.index(c)))
                elif row != "*" and col != "*":
                    raise InputError(f"elastic:{r}:{c}: rows Z and M have only eta columns (their rigid terms are "
                                     "the rigid tables: use rigid:CZ_*/rigid:CM_*)")
        else:
            i = int(r[3:]) - 1
            if i >= nm:
                raise InputError(f"elastic:{r}: the model has {nm} modes")
            for c in cols:
                if c not in el["columns"]:
                    raise InputError(f"elastic:{r}:{c}: the model has {nm} modes")
                out.append((el["G"][i], el["columns"].index(c)))
    return out


def perturbed_aircraft(task):
    """The flown model of a task: nominal data, copied, with the task's perturbations applied.

    Parameters
    ----------
    task : dict
        A task of :meth:`b1ctrl.sweep.SweepSpec.tasks` (uses ``config``, ``data``, ``values``,
        ``targets``).

    Returns
    -------
    Aircraft
        Labelled ``<config>`` or ``C1x<stiffness>``, with ``"*"`` appended when perturbed.

    Examples
    --------
    >>> t = {"config": "C2", "data": None, "values": {"m": 1.1},
    ...      "targets": {"m": ["modes:frequency", "scale", None]}}
    >>> ac = perturbed_aircraft(t)
    >>> [round(float(w), 3) for w in ac.omega]
    [6.919, 7.744, 11.66, 12.1]
    """
    from b1ctrl.aircraft.model import Aircraft

    cfg = task["config"]
    values, targets = task.get("values", {}), task.get("targets", {})
    stiff = [values[n] for n, t in targets.items() if t[0] == "stiffness"]
    flexible = cfg != "C0" or bool(stiff)
    nom = _nominal(task.get("data"), flexible)
    meta = copy.deepcopy(nom.meta)
    rigid = {k: np.array(v, dtype=float) for k, v in nom.rigid.items()}
    elastic = copy.deepcopy(nom.elastic)
    freqs = None
    label = cfg
    if stiff:
        freqs = float(stiff[-1]) * np.asarray(meta["modes"]["frequency_radps"]["C1"], dtype=float)
        label = f"C1x{float(stiff[-1]):g}"
    elif cfg != "C0":
        if cfg not in meta["modes"]["frequency_radps"]:
            raise InputError(f"the data directory has no modal frequencies for {cfg}")
        freqs = np.asarray(meta["modes"]["frequency_radps"][cfg], dtype=float)
    alpha_deg = np.degrees(nom.alpha_rad)
    perturbed = False
    for name, (target, kind, bump) in targets.items():
        v = float(values[name])
        if target == "stiffness":
            continue
        perturbed = perturbed or v != (1.0 if kind == "scale" else 0.0)
        if target.startswith("rigid:"):
            w = 1.0 if bump is None else np.exp(-0.5 * ((alpha_deg - bump[0]) / bump[1]) ** 2)
            col = target[6:]
            rigid[col] = _apply(rigid[col], v, kind, w)
        elif target.startswith("elastic:"):
            if elastic is None:
                raise InputError(f"{name}: {target} needs a flexible configuration (C1 or C2)")
            _, row, col = target.split(":")
            for arr, j in _elastic_cells(elastic, row, col, nom.n_modes):
                arr[j] = _apply(arr[j], v, kind)
        elif target.startswith("mass:"):
            key = {"M": "M_kg", "Iyy": "Iyy_kgm2"}[target[5:]]
            meta["mass"][key] = _apply(float(meta["mass"][key]), v, kind)
        else:
            m = _MODES_RE.match(target)
            field_, idx = m.group(1), m.group(2)
            if not flexible:
                raise InputError(f"{name}: {target} needs a flexible configuration (C1 or C2)")
            nm = nom.n_modes
            sel = slice(None) if idx is None else int(idx) - 1
            if idx is not None and int(idx) > nm:
                raise InputError(f"{name}: {target}: the model has {nm} modes")
            if field_ == "frequency":
                freqs = np.array(freqs, dtype=float)
                freqs[sel] = _apply(freqs[sel], v, kind)
            else:
                key = {"generalized_mass": "generalized_mass_kgm2", "damping": "damping_ratio"}[field_]
                arr = np.asarray(meta["modes"][key], dtype=float)
                arr[sel] = _apply(arr[sel], v, kind)
                meta["modes"][key] = arr.tolist()
    for k, val in (("M_kg", meta["mass"]["M_kg"]), ("Iyy_kgm2", meta["mass"]["Iyy_kgm2"])):
        if not math.isfinite(val) or val <= 0:
            raise InputError(f"perturbed {k} = {val:g} is not positive")
    if flexible:
        for key in ("generalized_mass_kgm2", "damping_ratio"):
            if np.any(np.asarray(meta["modes"][key], dtype=float) <= 0):
                raise InputError(f"perturbed modes.{key} has a non-positive entry")
    data = replace(nom, meta=meta, rigid=rigid, elastic=elastic)
    return Aircraft(data, label + ("*" if perturbed else ""), freqs)
