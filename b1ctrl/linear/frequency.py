"""Frequency response and root locus on python-control systems (Fig. 11).

* :func:`bode` — frequency response on a grid refined around lightly damped modes;
* :func:`root_locus` — closed-loop eigenvalues of a scalar loop over a gain grid (no polynomial
  roots: works for high-order, lightly damped systems).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pandas as pd

from b1ctrl.errors import InputError

__all__ = ["frequency_grid", "BodeResult", "bode", "root_locus", "frd"]


def frequency_grid(A, w_min=0.01, w_max=None, n=400, refine=60):
    """Log grid plus dense points around each lightly damped mode.

    A plain log grid misses the peaks of zeta = 0.02 modes (half-power bandwidth 2 zeta w_n);
    around each complex eigenvalue with zeta < 0.3 we add ``refine`` points spanning
    w_d +- 8 zeta w_n, clustered at the peak.

    Parameters
    ----------
    A : ndarray (n, n)
        State matrix whose lightly damped modes are resolved.
    w_min : float
        Lowest frequency, rad/s.
    w_max : float, optional
        Highest frequency, rad/s (default: 10 times the fastest mode).
    n : int
        Points of the base log grid.
    refine : int
        Extra points around each lightly damped mode.
    """
    w = np.linalg.eigvals(np.asarray(A, dtype=float))
    wn = np.abs(w)
    if w_max is None:
        w_max = max(100.0, 5 * float(np.max(wn)) if wn.size else 100.0)
    grid = [np.logspace(math.log10(w_min), math.log10(w_max), n)]
    for lam in w:
        if lam.imag <= 0:
            continue
        wn_k = abs(lam)
        z = -lam.real / wn_k
        if z < 0.3:
            half = max(8 * abs(z) * wn_k, 1e-3 * wn_k)
            t = np.sinh(np.linspace(-3, 3, refine)) / np.sinh(3)
            grid.append(np.clip(lam.imag + half * t, w_min, w_max))
    g = np.unique(np.concatenate(grid))
    return g[(g >= w_min) & (g <= w_max)]


@dataclass
class BodeResult:
    """Frequency response of one input/output pair.

    Attributes
    ----------
    omega : ndarray, rad/s
    mag : ndarray, absolute (output units per input unit; rad/s per rad = deg/s per deg for q/delta)
    mag_db : ndarray, dB
    phase_deg : ndarray, unwrapped, deg
    label : str
    """

    omega: np.ndarray
    mag: np.ndarray
    mag_db: np.ndarray
    phase_deg: np.ndarray
    label: str

    def to_frame(self):
        return pd.DataFrame({"omega_radps": self.omega, "mag": self.mag, "mag_db": self.mag_db,
                             "phase_deg": self.phase_deg})


def bode(sys, input="delta_sht", output="q", omega=None, label=None):
    """Bode data of one channel of a named StateSpace, on a peak-resolving grid.

    Parameters
    ----------
    sys : control.StateSpace
    input, output : str
        Signal names (e.g. ``"delta_sht"``, ``"q"``).
    omega : array_like, optional
        Frequencies, rad/s (default :func:`frequency_grid`).
    label : str, optional
        Legend label of the result (default: the system name).

    Returns
    -------
    BodeResult
    """
    import control

    if input not in sys.input_labels:
        raise InputError(f"unknown input {input!r}; choose one of {', '.join(sys.input_labels)}")
    if output not in sys.output_labels:
        raise InputError(f"unknown output {output!r}; choose one of {', '.join(sys.output_labels)}")
    i = sys.input_labels.index(input)
    o = sys.output_labels.index(output)
    siso = control.ss(sys.A, sys.B[:, [i]], sys.C[[o], :], sys.D[[o]][:, [i]])
    if omega is None:
        omega = frequency_grid(sys.A)
    omega = np.asarray(omega, dtype=float)
    resp = control.frequency_response(siso, omega)
    H = np.asarray(resp.complex).reshape(-1)
    mag = np.abs(H)
    phase = np.degrees(np.unwrap(np.angle(H)))
    return BodeResult(omega, mag, 20 * np.log10(np.maximum(mag, 1e-300)), phase, label or sys.name)


def frd(sys, omega=None):
    """Frequency response of a linear system as a ``control.FrequencyResponseData``.

    Parameters
    ----------
    sys : control.StateSpace
        Linear system (e.g. ``ac.linearize(tp)`` or a closed-loop linearization), SI.
    omega : array_like, optional
        Frequencies, rad/s (default :func:`frequency_grid` of ``sys.A``: lightly damped peaks
        resolved).

    Returns
    -------
    control.FrequencyResponseData
        All input/output channels, signal names kept.
    """
    import control

    omega = frequency_grid(sys.A) if omega is None else np.asarray(omega, dtype=float)
    resp = control.frequency_response(sys, omega)
    return control.FrequencyResponseData(np.asarray(resp.complex).reshape(sys.noutputs, sys.ninputs, -1), omega,
                                         inputs=list(sys.input_labels), outputs=list(sys.output_labels),
                                         name=sys.name)


#: Most gains :func:`root_locus` accepts in one call.
MAX_GAINS = 100_000


def root_locus(sys, input, output, gains, *, sort=True):
    """Closed-loop eigenvalues of the scalar loop ``u_input = -k * y_output`` over a gain grid.

    Computed as eigenvalues of ``A - k b c^T`` for each gain (batched), not as polynomial roots,
    so it stays accurate for high-order, lightly damped systems. Branches are ordered
    continuously from gain to gain by optimal matching.

    Parameters
    ----------
    sys : control.StateSpace
    input, output : str
    gains : array_like
        Feedback gains (output units per input unit), 1-D, finite, at most :data:`MAX_GAINS`.
    sort : bool
        Order the root branches continuously from gain to gain.

    Returns
    -------
    gains : ndarray (g,)
    roots : ndarray (g, n) complex
    """
    from scipy.optimize import linear_sum_assignment

    if not all(hasattr(sys, a) for a in ("A", "B", "C", "D", "input_labels", "output_labels")):
        raise InputError(f"root_locus needs a named control.StateSpace, got {type(sys).__name__}")
    if input not in list(sys.input_labels):
        raise InputError(f"unknown input {input!r}; choose one of {', '.join(sys.input_labels)}")
    if output not in list(sys.output_labels):
        raise InputError(f"unknown output {output!r}; choose one of {', '.join(sys.output_labels)}")
    i = list(sys.input_labels).index(input)
    o = list(sys.output_labels).index(output)
    try:
        k = np.asarray(gains, dtype=float)
    except (TypeError, ValueError):
        raise InputError("root_locus gains must be numbers") from None
    # one n x n eigenproblem per gain: cap the count so a typo cannot ask for gigabytes
    if k.ndim != 1 or not 1 <= k.size <= MAX_GAINS or not np.all(np.isfinite(k)):
        raise InputError(f"root_locus gains must be a 1-D array of 1..{MAX_GAINS} finite numbers, got shape {k.shape}")
    A = np.asarray(sys.A)
    b = np.asarray(sys.B)[:, i]
    c = np.asarray(sys.C)[o, :]
    d = float(np.asarray(sys.D)[o, i])
    if d != 0:
        raise InputError("root_locus needs a strictly proper channel (D = 0)")
    Acl = A[None] - k[:, None, None] * np.outer(b, c)[None]
    roots = np.linalg.eigvals(Acl)
    if sort:
        for j in range(1, len(k)):
            cost = np.abs(roots[j - 1][:, None] - roots[j][None, :])
            r, cc = linear_sum_assignment(cost)
            roots[j] = roots[j][cc[np.argsort(r)]]
    return k, roots
