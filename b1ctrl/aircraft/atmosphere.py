"""International Standard Atmosphere (troposphere), used for the Table 1 flight condition.

Reference: ISO 2533:1975 / U.S. Standard Atmosphere 1976, troposphere (0-11 km).
"""
from __future__ import annotations

import math

from b1ctrl.errors import InputError

__all__ = ["isa", "FT_TO_M"]

FT_TO_M = 0.3048
_T0 = 288.15  # K, sea-level temperature
_P0 = 101325.0  # Pa
_L = 0.0065  # K/m, lapse rate
_R = 287.05287  # J/(kg K), specific gas constant of dry air
_G0 = 9.80665  # m/s^2
_GAMMA = 1.4


def isa(altitude_m: float) -> dict:
    """ISA temperature, pressure, density and speed of sound in the troposphere.

    Parameters
    ----------
    altitude_m : float
        Geopotential altitude, m, in [0, 11000].

    Returns
    -------
    dict
        ``T_K``, ``p_Pa``, ``rho_kgpm3``, ``a_mps``.

    Examples
    --------
    >>> round(isa(1524.0)["rho_kgpm3"], 4)   # Table 1: 5000 ft
    1.0555
    """
    h = float(altitude_m)
    if not math.isfinite(h) or h < 0.0 or h > 11000.0:
        raise InputError(f"altitude {altitude_m!r} m outside the ISA troposphere 0..11000 m")
    T = _T0 - _L * h
    p = _P0 * (T / _T0) ** (_G0 / (_L * _R))
    rho = p / (_R * T)
    a = math.sqrt(_GAMMA * _R * T)
    return {"T_K": T, "p_Pa": p, "rho_kgpm3": rho, "a_mps": a}
