"""A fleet: the configurations of one data directory, loaded and validated once.

The studies of the main job fly C0, C1, C2 and members of the stiffness family many times; a
:class:`Fleet` reads the data directory once and hands out models built from it, so no study
turns the directory into aircraft again.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from b1ctrl.aircraft.datafiles import AircraftData, load_data
from b1ctrl.aircraft.model import CONFIGURATIONS, Aircraft, aircraft
from b1ctrl.errors import InputError

__all__ = ["Fleet", "as_fleet"]


class Fleet:
    """C0, C1, C2 (and stiffness-family members) from one data directory, built once.

    Parameters
    ----------
    data : path-like or AircraftData, optional
        Data directory (default: the bundled B-1-like data) or data already loaded.
    extrapolate : bool
        Allow linear extrapolation of the aerodynamic tables beyond their alpha range.

    Examples
    --------
    >>> from b1ctrl.aircraft import Fleet
    >>> fleet = Fleet()
    >>> fleet["C2"] is fleet["C2"], fleet["C0"].states
    (True, ['alpha', 'q'])
    """

    def __init__(self, data=None, *, extrapolate: bool = True):
        self.data = data if isinstance(data, AircraftData) else load_data(data, need_elastic=False)
        self.extrapolate = bool(extrapolate)
        self._models: dict = {}

    @property
    def data_dir(self) -> Path:
        """The data directory every model of the fleet comes from."""
        return self.data.data_dir

    @property
    def alpha_valid_deg(self) -> tuple:
        """The alpha validity window of the data, deg (``aircraft.json`` "validity")."""
        v = self.data.meta["validity"]
        return (float(v["alpha_min_deg"]), float(v["alpha_max_deg"]))

    def alpha_grid_deg(self, step_deg: float, *, beyond_deg: float = 0.0):
        """Evenly spaced alpha (or alpha_com) values over the validity window, both ends included.

        Parameters
        ----------
        step_deg : float
            Spacing, deg.
        beyond_deg : float
            Extend the upper end by this much, deg (continuation past the data range).

        Returns
        -------
        ndarray
        """
        lo, hi = self.alpha_valid_deg
        return np.arange(lo, hi + beyond_deg + 1e-9 * step_deg, step_deg)

    def __getitem__(self, config: str) -> Aircraft:
        if not isinstance(config, str) or config.upper() not in CONFIGURATIONS:
            raise InputError(f"unknown configuration {config!r}; choose one of C0, C1, C2")
        key = config.upper()
        if key not in self._models:
            self._models[key] = aircraft(key, data=self.data, extrapolate=self.extrapolate)
        return self._models[key]

    def stiffness(self, k: float) -> Aircraft:
        """A new member of the stiffness family: the C1 modal frequencies times ``k``.

        A fresh model on every call (studies may vary its frequencies in place), built from the
        already loaded data.

        Parameters
        ----------
        k : float
            Stiffness factor on the C1 (Table 2 baseline) frequencies, positive.

        Returns
        -------
        Aircraft
        """
        return aircraft("C1", stiffness=k, data=self.data, extrapolate=self.extrapolate)


def as_fleet(data=None) -> Fleet:
    """The fleet of ``data``: ``data`` itself when it is a :class:`Fleet`, else a fleet built from it.

    Parameters
    ----------
    data : Fleet, path-like, AircraftData or None
        What a study was given.

    Returns
    -------
    Fleet
    """
    return data if isinstance(data, Fleet) else Fleet(data)
