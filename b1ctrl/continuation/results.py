"""Typed results of the continuation engine: special points and user events.

A branch carries its special points twice: as a list of :class:`SpecialPoint` objects
(``branch.special_points``) and, for the code that reads tables, as the pandas DataFrame
``branch.special`` built from that list by :func:`special_frame` (one column per field).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np
import pandas as pd

from ._common import ContinuationError

__all__ = ["SpecialPoint", "Event", "as_events", "special_frame", "BranchResult"]


@dataclass
class SpecialPoint:
    """A located and refined point of interest on a branch.

    Attributes
    ----------
    type : str
        'LP', 'HB', 'BP' (equilibria), 'LPC', 'PD', 'NS', 'BP' (periodic orbits), 'CP', 'BT',
        'GH' (two-parameter curves), or the label of a user event.
    p : float
        Parameter value (the first parameter ``p1`` on two-parameter curves).
    x : ndarray
        The refined state: ``(n,)`` for equilibria, the orbit's node values ``(k, n)`` on its
        collocation mesh for periodic orbits.
    period : float
        Period (Hopf points: ``2 pi / omega``; periodic orbits: the orbit's period), else NaN.
    residual : float
        Max-norm of the defining system at the refined point (for user events: ``|g|`` there).
    eigenvalues : ndarray, optional
        Eigenvalues of ``f_x`` (equilibria) or Floquet multipliers (periodic orbits).
    l1 : float
        First Lyapunov coefficient (Hopf points), else NaN.
    index : int
        Row of ``points`` where the point was found (equilibria and curves: the start of the
        step that contains it; periodic orbits: the row of the located orbit itself).
    label : str
        ``type`` and a running number on the branch, e.g. 'HB1'.
    omega, multiplier, refined, arclength, test_value, p2 : optional
        Hopf frequency, the critical Floquet multiplier, whether a Newton refinement
        converged, arclength along the branch, value of the test function at the point, and
        the second parameter on two-parameter curves.
    eigenvector, null_vector, tangents : optional
        Hopf eigenvector ``q`` (``f_x q = i omega q``), fold null vector, and the two branch
        directions at a branch point of equilibria (used for branch switching).
    """

    type: str
    p: float
    x: np.ndarray
    period: float = math.nan
    residual: float = math.nan
    eigenvalues: np.ndarray = None
    l1: float = math.nan
    index: int = -1
    label: str = ""
    omega: float = math.nan
    multiplier: complex = None
    refined: bool = True
    arclength: float = math.nan
    test_value: float = math.nan
    p2: float = math.nan
    eigenvector: np.ndarray = None
    null_vector: np.ndarray = None
    tangents: tuple = None
    z: np.ndarray = field(default=None, repr=False)
    inserted: bool = field(default=False, repr=False)

    def __getitem__(self, key):
        """Row-like access (``sp["p"]``), so a SpecialPoint can stand where a row did."""
        try:
            return getattr(self, key)
        except AttributeError:
            raise KeyError(key) from None

    def get(self, key, default=None):
        """``getattr(self, key, default)``, like ``pandas.Series.get``."""
        return getattr(self, key, default)

    def to_series(self):
        """The point as a pandas Series (one ``.special`` row)."""
        return pd.Series({f.name: getattr(self, f.name) for f in fields(self)
                          if f.name not in ("z", "inserted")},
                         dtype=object)


def special_frame(points, columns, floats=("p", "period", "l1", "omega")):
    """DataFrame of the special points, one row each, with exactly ``columns``.

    Parameters
    ----------
    points : list of SpecialPoint
    columns : list of str
        Fields to tabulate (the column set of the branch type; kept stable for readers).
    floats : sequence of str
        Columns cast to float (NaN where absent).

    Returns
    -------
    pandas.DataFrame
    """
    cast = {c: float for c in floats if c in columns}
    if not points:
        df = pd.DataFrame([], columns=columns)
        return df.astype(cast) if cast else df
    # column by column (a dict of lists builds faster than a list of row dicts), the float
    # columns cast as they are built
    data = {}
    for c in columns:
        vals = [getattr(s, c) for s in points]
        if c in cast:
            vals = np.asarray(vals, dtype=float)
        data[c] = vals
    return pd.DataFrame(data, columns=columns)


@dataclass
class BranchResult:
    """Fields every branch result of the engine has.

    Attributes
    ----------
    points : pandas.DataFrame
        One row per computed point.
    special : pandas.DataFrame
        One row per special point (the table form of ``special_points``).
    status : Status
        Why the (first direction of the) branch ended.
    statuses : dict
        One status per direction that was run ('forward', 'backward').
    message : str
        Human-readable account of how each direction ended.
    """

    points: pd.DataFrame
    special: pd.DataFrame
    status: object
    statuses: dict
    message: str


@dataclass
class Event:
    """A user event: a sign change of ``fun`` along the branch.

    Attributes
    ----------
    label : str
        Reported as the ``type`` of the located special point.
    fun : callable
        ``fun(x, p) -> float``. On equilibrium branches ``x`` is the state ``(n,)``; on periodic
        branches ``x`` is the orbit, the node values ``(k, n)`` of the collocation mesh (e.g.
        ``lambda X, p: X[:, 0].max() - 0.3``); on two-parameter curves ``p`` is ``(p1, p2)``.
    terminal : bool
        Stop the branch at the located point (status :attr:`Status.TERMINAL_EVENT`).
    """

    label: str
    fun: object
    terminal: bool = False

    def __post_init__(self):
        if not isinstance(self.label, str) or not self.label:
            raise ContinuationError("an event needs a non-empty string label")
        if not callable(self.fun):
            raise ContinuationError(f"event {self.label!r}: fun must be callable fun(x, p)")


def as_events(events):
    """Normalise ``events`` (None, Event objects or dicts with label/fun/terminal) to a list.

    Parameters
    ----------
    events : sequence of Event or dict, or None

    Returns
    -------
    list of Event

    Raises
    ------
    ContinuationError
        A dict without ``label`` or ``fun``, unknown keys, or duplicate labels.
    """
    if events is None:
        return []
    if isinstance(events, (Event, dict)):
        events = [events]
    out = []
    for e in events:
        if isinstance(e, dict):
            bad = set(e) - {"label", "fun", "terminal"}
            if bad or "label" not in e or "fun" not in e:
                raise ContinuationError(
                    "an event dict needs 'label' and 'fun' (and optionally 'terminal'), "
                    f"got keys {sorted(e)}")
            e = Event(e["label"], e["fun"], bool(e.get("terminal", False)))
        elif not isinstance(e, Event):
            raise ContinuationError(f"events must be Event objects or dicts, got {type(e).__name__}")
        out.append(e)
    labels = [e.label for e in out]
    if len(set(labels)) != len(labels):
        raise ContinuationError(f"event labels must be unique, got {labels}")
    return out
