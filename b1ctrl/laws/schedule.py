"""Gain schedules of the SCAS control laws: interpolation in alpha_com, CSV file format.

A :class:`GainSchedule` holds the eigenstructure-assignment gains of one control law
(:mod:`b1ctrl.laws`) at breakpoints of the commanded angle of attack ``alpha_com`` (paper
Sec. V.A: "the calculated gains were then stored in look-up tables to form a gain-scheduled
controller"), together with the design trim and the achieved closed-loop eigenstructure at every
breakpoint.

Why the schedule variable is alpha_com and never a plant state
--------------------------------------------------------------
The gains are a function of the *reference* ``alpha_com`` only. If they were scheduled on a
fast-varying plant state (alpha, say), the control law ``u = -K(alpha) y`` would linearize to
``-K y - (dK/dalpha) y alpha``: a hidden feedback term ``dK/dalpha * y`` that the point design
never saw, which moves the closed-loop eigenvalues away from the assigned ones wherever the gains
vary quickly (exactly where the aircraft is most nonlinear, Fig. 21). With ``alpha_com`` as the
schedule variable ``dK/dx = 0`` identically, so the Jacobian of the closed loop at a trim *is* the
design model ``A - B K C`` and the assigned eigenvalues are exact at the breakpoints.

Interpolation
-------------
Each gain entry (and each trim feed-forward entry ``u_trim``, ``y_trim``, by the same method) is
interpolated against ``alpha_com`` (deg) by

* ``"cubic"`` (default): C2 cubic spline (not-a-knot end conditions), so the closed-loop vector
  field is C2 in the continuation parameter and ``dK/dalpha_com`` is continuous;
* ``"pchip"``: monotone (shape-preserving) piecewise cubic Hermite, C1, never overshoots the
  breakpoint values;
* ``"linear"``: piecewise linear (C0; its derivative jumps at breakpoints).

Outside the breakpoint range the gains are **clipped** (held at the end values; the derivative
is then zero). The default grid (0.25 deg, cubic) keeps every assigned closed-loop eigenvalue
within 1 % of its target at all interval midpoints: measured 0.39 % worst for C0+SCAS-C0 and
0.53 % for C1+SCAS-C1 on the bundled data (SCAS-C0: 0.5 deg gives 0.70 %; pchip 1.3-1.6 % and linear 2.4 % at 0.25 deg,
because the aerodynamic tables have sharp features at alpha = 15-18 deg), see
``tests/test_scas.py``.

File format (schema ``b1ctrl-gain-schedule/3``): a CSV table and a sidecar JSON
----------------------------------------------------------------------------------
``F.csv`` is a plain CSV table (one header row, one row per breakpoint, no comment lines), so
``pandas.read_csv(F.csv)`` and a spreadsheet open it without options. ``F.csv.meta.json`` holds
the metadata: ``schema``, ``law``, ``design_config``, ``package_version``, ``sign_convention``,
``interpolation``, ``extrapolation``, ``commands``, ``signals``, ``targets`` (list of ``[re, im]``),
``target_labels``, ``trim_feedforward``, ``actuators``, ``units`` and ``integrity``:

* ``csv_file`` (the CSV's name), ``csv_sha256`` and ``csv_bytes`` of the exact CSV bytes;
* ``columns`` (the header row), ``grid``: ``count``, ``first_deg``, ``last_deg``, ``spacing_deg``
  (the uniform breakpoint step, or null if the grid is not uniform);
* ``meta_sha256``: SHA-256 of the canonical JSON (sorted keys) of the metadata without
  ``integrity``, so that an edited law, signal list or target list is detected too.

Both files are written atomically (CSV first, then the sidecar); a crash between the two leaves
a pair whose checksum does not match, which the reader refuses. The reader verifies every
integrity entry, that the commands and signals are exactly those of the law (for the schedule's
mode count) and, with ``law=``, the law; a truncated, edited or mismatched schedule is a
:class:`~b1ctrl.errors.ScheduleError`. Schema 1 and 2 files (metadata in a ``# meta:`` comment
line) are refused with a message asking to regenerate them. CSV columns:

* ``alpha_com_deg`` — strictly increasing;
* ``trim:<state>`` — the closed-loop equilibrium at the breakpoint on the design configuration
  (SI: rad, rad/s, eta, integrator in rad s);
* ``u_trim[<command>]``, ``y_trim[<signal>]`` — the scheduled trim feed-forward of
  ``u_cmd = u_trim - K (y - y_trim)`` (SI). For SCAS-C1 this is the design-configuration open-loop
  trim at ``alpha = alpha_com`` with ``delta_cv = 0`` (``y_trim[integrator] = 0``); for SCAS-C0 the
  columns are all zero (no feed-forward: the integrator supplies the trim, as in Fig. 12);
  meta key ``trim_feedforward`` says which;
* ``K[<command>,<signal>]`` — gain entries of ``u_cmd = u_trim - K (y - y_trim)`` (SI units, see
  ``units``);
* ``eig<i>_re``, ``eig<i>_im`` — achieved assigned eigenvalues, ordered like ``targets``;
* ``act<j>_re``, ``act<j>_im`` — the unassigned (actuator) closed-loop eigenvalues;
* ``sp_zeta``, ``sp_wn_radps`` — short-period damping ratio and natural frequency;
* ``cond_V`` — condition number of the assigned eigenvector matrix, ``gain_norm`` — ``||K||_2``;
* ``max_eig_rel_err`` and ``vec_res<i>`` — eigenvalue error and eigenvector least-squares
  residual of every assigned eigenvalue.
"""
from __future__ import annotations

import functools

import csv
import hashlib
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from b1ctrl.errors import B1ctrlError, ScheduleError
from b1ctrl.fileio import check_regular_file, write_atomic

__all__ = ["GainSchedule", "SCHEMA", "INTERPOLATIONS", "META_SUFFIX", "gain_column", "u_trim_column",
           "y_trim_column", "meta_path"]

SCHEMA = "b1ctrl-gain-schedule/3"
#: Older schemas and why they are no longer read.
_OLD_SCHEMAS = {"b1ctrl-gain-schedule/1": "it predates the trim feed-forward columns u_trim[...], y_trim[...]",
                "b1ctrl-gain-schedule/2": "it keeps its metadata in a '# meta:' comment line without checksums"}
#: Suffix of the metadata sidecar: ``F.csv`` -> ``F.csv.meta.json``.
META_SUFFIX = ".meta.json"
#: Largest schedule CSV accepted, bytes (121 SCAS-C1 breakpoints are ~150 kB).
MAX_SCHEDULE_BYTES = 20_000_000
INTERPOLATIONS = ("cubic", "pchip", "linear")
SIGN_CONVENTION = ("u_cmd = u_trim(alpha_com) - K (y - y_trim(alpha_com)), y = [signals]; u_cmd drives "
                   "first-order unit-DC-gain actuators w/(s+w); the integrator state is "
                   "int(alpha_com - alpha) dt, so the paper's integral gain is K_i = -K[cmd,integrator]")


def gain_column(cmd: str, sig: str) -> str:
    """CSV column name of one gain entry.

    Parameters
    ----------
    cmd : str
        Command (actuator input) name, e.g. ``"delta_sht"``.
    sig : str
        Feedback signal name, e.g. ``"alpha"``.
    """
    return f"K[{cmd},{sig}]"


def u_trim_column(cmd: str) -> str:
    """CSV column name of one command feed-forward entry.

    Parameters
    ----------
    cmd : str
        Command (actuator input) name, e.g. ``"delta_sht"``.
    """
    return f"u_trim[{cmd}]"


def y_trim_column(sig: str) -> str:
    """CSV column name of one signal reference entry.

    Parameters
    ----------
    sig : str
        Feedback signal name, e.g. ``"alpha"``.
    """
    return f"y_trim[{sig}]"


def meta_path(path) -> Path:
    """The metadata sidecar of a schedule CSV (``F.csv`` -> ``F.csv.meta.json``).

    Parameters
    ----------
    path : path-like
        The schedule CSV.
    """
    p = Path(path)
    return p.with_name(p.name + META_SUFFIX)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _canonical(meta: dict) -> bytes:
    return json.dumps({k: v for k, v in meta.items() if k != "integrity"}, sort_keys=True,
                      allow_nan=False).encode("utf-8")


def _grid_record(a) -> dict:
    d = np.diff(a)
    uniform = d.size > 0 and bool(np.all(np.abs(d - d[0]) <= 1e-9 * max(1.0, abs(d[0]))))
    return {"count": int(a.size), "first_deg": float(a[0]), "last_deg": float(a[-1]),
            "spacing_deg": float(d[0]) if uniform else None}


def _signal_unit(sig: str) -> str:
    if sig == "alpha" or (sig.startswith("eta") and not sig.endswith("_dot")):
        return "rad/rad" if sig == "alpha" else "rad per unit eta"
    if sig == "q":
        return "rad/(rad/s) = s"
    if sig == "integrator":
        return "rad/(rad s) = 1/s"
    if sig.endswith("_dot"):
        return "rad per unit eta/s = s"
    return ""


@dataclass
class GainSchedule:
    """Gains of a control law at ``alpha_com`` breakpoints, with interpolation.

    Build with :func:`b1ctrl.laws.design_schedule` or read with :meth:`from_csv`.

    Attributes
    ----------
    law : str
        ``"scas-c0"`` or ``"scas-c1"``.
    design_config : str
        Configuration the gains were designed on (``"C0"``, ``"C1"``, ...).
    alpha_com_deg : ndarray, shape (N,)
        Breakpoints, deg, strictly increasing.
    commands : list of str
        Actuator commands (rows of K), e.g. ``["delta_sht_cmd", "delta_cv_cmd"]``.
    signals : list of str
        Fed-back signals (columns of K), closed-loop state names.
    K : ndarray, shape (N, m, p)
        Gains at the breakpoints (SI units), ``u_cmd = u_trim - K (y - y_trim)``.
    trim_states : list of str
        Names of the design-trim state columns.
    trim : ndarray, shape (N, n)
        Closed-loop equilibrium at every breakpoint (SI).
    targets : ndarray of complex, shape (k,)
        Requested eigenvalues (1/s).
    target_labels : list of str
    eig : ndarray of complex, shape (N, k)
        Achieved assigned eigenvalues.
    unassigned : ndarray of complex, shape (N, n - k)
        The other closed-loop eigenvalues (actuators).
    cond_V, gain_norm, max_eig_rel_err : ndarray, shape (N,)
    vec_res : ndarray, shape (N, k)
        Eigenvector least-squares residuals (0 where the specification is met exactly).
    interpolation : {"cubic", "pchip", "linear"}
    meta : dict
        Extra header information (package version, actuators, design options).
    u_trim : ndarray, shape (N, m), optional
        Command feed-forward at the breakpoints (rad); default zeros (no feed-forward).
    y_trim : ndarray, shape (N, p), optional
        Signal references at the breakpoints (SI); default zeros.
    trim_feedforward : bool
        Whether the law uses a trim feed-forward (SCAS-C1) or the integrator trims (SCAS-C0).
    """

    law: str
    design_config: str
    alpha_com_deg: np.ndarray
    commands: list
    signals: list
    K: np.ndarray
    trim_states: list
    trim: np.ndarray
    targets: np.ndarray
    target_labels: list
    eig: np.ndarray
    unassigned: np.ndarray
    cond_V: np.ndarray
    gain_norm: np.ndarray
    max_eig_rel_err: np.ndarray
    vec_res: np.ndarray
    interpolation: str = "cubic"
    meta: dict = field(default_factory=dict)
    u_trim: np.ndarray | None = None
    y_trim: np.ndarray | None = None
    trim_feedforward: bool = False

    def __post_init__(self):
        self.alpha_com_deg = np.asarray(self.alpha_com_deg, dtype=float)
        self.K = np.asarray(self.K, dtype=float)
        N, m, p = self.alpha_com_deg.size, len(self.commands), len(self.signals)
        self.u_trim = np.zeros((N, m)) if self.u_trim is None else np.asarray(self.u_trim, dtype=float)
        self.y_trim = np.zeros((N, p)) if self.y_trim is None else np.asarray(self.y_trim, dtype=float)
        self.trim_feedforward = bool(self.trim_feedforward)
        if self.interpolation not in INTERPOLATIONS:
            raise ScheduleError(f"unknown interpolation {self.interpolation!r}; choose one of "
                                f"{', '.join(INTERPOLATIONS)}")
        a = self.alpha_com_deg
        if a.ndim != 1 or a.size < 2:
            raise ScheduleError("a gain schedule needs at least 2 alpha_com breakpoints")
        if not np.all(np.diff(a) > 0):
            raise ScheduleError("alpha_com breakpoints must be strictly increasing")
        if self.K.shape != (a.size, len(self.commands), len(self.signals)):
            raise ScheduleError(f"gain array has shape {self.K.shape}, expected "
                                f"{(a.size, len(self.commands), len(self.signals))}")
        if self.u_trim.shape != (N, m) or self.y_trim.shape != (N, p):
            raise ScheduleError(f"trim feed-forward arrays have shapes {self.u_trim.shape} and {self.y_trim.shape}, "
                                f"expected {(N, m)} and {(N, p)}")
        self._build_interpolant()

    # ---- interpolation -------------------------------------------------------------------
    def _build_interpolant(self):
        from scipy.interpolate import CubicSpline, PchipInterpolator, make_interp_spline

        a = self.alpha_com_deg

        def build(v):
            if self.interpolation == "linear" or a.size < 3:
                return make_interp_spline(a, v, k=1, axis=0)
            if self.interpolation == "pchip":
                return PchipInterpolator(a, v, axis=0)
            return CubicSpline(a, v, axis=0, bc_type="not-a-knot")

        from b1ctrl.interp import PiecewisePolynomial

        # evaluated on every right-hand-side call of a simulation: the fast piecewise evaluator
        # (same pieces as scipy's; arguments are clipped to the breakpoints before the call)
        f = PiecewisePolynomial(build(self.K))
        self._f = f
        self._df = functools.partial(f, nu=1)  # picklable (schedules travel to worker processes)
        m = len(self.commands)
        self._m = m
        g = PiecewisePolynomial(build(np.concatenate([self.u_trim, self.y_trim], axis=1)))   # same method as the gains
        self._g = g
        self._dg = functools.partial(g, nu=1)
        # gains and feed-forward in one table for the one-point path (columns are interpolated
        # independently, so the values equal those of _f and _g)
        N = a.size
        self._nK = self.K[0].size
        self._fg = PiecewisePolynomial(build(np.concatenate(
            [self.K.reshape(N, -1), self.u_trim, self.y_trim], axis=1)))
        self._lo, self._hi = float(a[0]), float(a[-1])

    def at_point_slopes(self, alpha_com_deg: float):
        """``(dK, du_trim, dy_trim)`` per **deg** at one ``alpha_com``; zero outside the breakpoints.

        Parameters
        ----------
        alpha_com_deg : float
            Commanded angle of attack, deg.
        """
        a = float(alpha_com_deg)
        if a < self._lo or a > self._hi:
            v = np.zeros(self._fg.trailing)
        else:
            v = self._fg(a, 1)
        nK, m = self._nK, self._m
        return v[:nK].reshape(self.K.shape[1:]), v[nK:nK + m], v[nK + m:]

    def at_point(self, alpha_com_deg: float):
        """``(K, u_trim, y_trim)`` at one ``alpha_com`` (deg, a float), clipped like :meth:`gains`.

        The integrators' path: one piecewise evaluation for all three.

        Parameters
        ----------
        alpha_com_deg : float
            Commanded angle of attack, deg.

        Returns
        -------
        (ndarray (m, p), ndarray (m,), ndarray (p,))
        """
        a = min(max(float(alpha_com_deg), self._lo), self._hi)
        v = self._fg(a)
        nK, m = self._nK, self._m
        return v[:nK].reshape(self.K.shape[1:]), v[nK:nK + m], v[nK + m:]

    @property
    def range_deg(self) -> tuple:
        """``(alpha_com_min, alpha_com_max)`` of the breakpoints, deg."""
        return float(self.alpha_com_deg[0]), float(self.alpha_com_deg[-1])

    def gains(self, alpha_com_deg):
        """Interpolated gain matrix at ``alpha_com`` (deg), clipped outside the breakpoints.

        Parameters
        ----------
        alpha_com_deg : float or array_like, shape (k,)

        Returns
        -------
        ndarray, shape (m, p) (scalar input) or (k, m, p)
        """
        a = np.asarray(alpha_com_deg, dtype=float)
        lo, hi = self.range_deg
        return self._f(np.clip(a, lo, hi))

    def dgains(self, alpha_com_deg):
        """Derivative ``dK/dalpha_com`` per **deg** (zero outside the breakpoints: clipping).

        Returns
        -------
        ndarray, shape (m, p) or (k, m, p)
        """
        a = np.asarray(alpha_com_deg, dtype=float)
        lo, hi = self.range_deg
        d = self._df(np.clip(a, lo, hi))
        out = (a < lo) | (a > hi)
        if np.any(out):
            d = np.array(d)
            d[out] = 0.0
        return d

    def feedforward(self, alpha_com_deg):
        """Interpolated trim feed-forward ``(u_trim, y_trim)`` at ``alpha_com`` (deg), clipped like the gains.

        Returns
        -------
        (ndarray, ndarray)
            Shapes (m,), (p,) for a scalar input, else (k, m), (k, p).
        """
        a = np.asarray(alpha_com_deg, dtype=float)
        lo, hi = self.range_deg
        v = self._g(np.clip(a, lo, hi))
        return v[..., :self._m], v[..., self._m:]

    def dfeedforward(self, alpha_com_deg):
        """Derivatives ``(du_trim, dy_trim)/dalpha_com`` per **deg** (zero outside the breakpoints)."""
        a = np.asarray(alpha_com_deg, dtype=float)
        lo, hi = self.range_deg
        d = np.array(self._dg(np.clip(a, lo, hi)))
        out = (a < lo) | (a > hi)
        if np.any(out):
            d[out] = 0.0
        return d[..., :self._m], d[..., self._m:]

    def gain_table(self):
        """Breakpoint gains as a dict ``column name -> ndarray (N,)``."""
        return {gain_column(c, s): self.K[:, i, j]
                for i, c in enumerate(self.commands) for j, s in enumerate(self.signals)}

    def summary(self) -> dict:
        """JSON-ready summary: grid, gain ranges, worst eigenvalue error, conditioning."""
        gt = self.gain_table()
        return {
            "law": self.law,
            "design_config": self.design_config,
            "n_breakpoints": int(self.alpha_com_deg.size),
            "alpha_com_deg": [float(self.alpha_com_deg[0]), float(self.alpha_com_deg[-1])],
            "interpolation": self.interpolation,
            "targets": [[float(t.real), float(t.imag)] for t in self.targets],
            "max_eig_rel_err": float(np.max(self.max_eig_rel_err)),
            "cond_V_max": float(np.max(self.cond_V)),
            "gain_norm_max": float(np.max(self.gain_norm)),
            "max_unassigned_real": float(np.max(self.unassigned.real)) if self.unassigned.size else None,
            "gain_ranges": {k: [float(v.min()), float(v.max())] for k, v in gt.items()},
            "trim_feedforward": self.trim_feedforward,
            "trim_ranges_deg": {s: [math.degrees(float(self.trim[:, j].min())),
                                    math.degrees(float(self.trim[:, j].max()))]
                                for j, s in enumerate(self.trim_states) if s in ("delta_sht", "delta_cv")},
        }

    # ---- CSV ------------------------------------------------------------------------------
    def _meta(self) -> dict:
        from b1ctrl.version import __version__

        units = {gain_column(c, s): _signal_unit(s) for c in self.commands for s in self.signals}
        units.update({u_trim_column(c): "rad" for c in self.commands})
        units.update({y_trim_column(s): {"alpha": "rad", "q": "rad/s", "integrator": "rad s"}.get(
            s, "eta/s" if s.endswith("_dot") else "eta") for s in self.signals})
        units.update({"alpha_com_deg": "deg", "trim:alpha": "rad", "trim:q": "rad/s",
                      "trim:delta_sht": "rad", "trim:delta_cv": "rad", "trim:integrator": "rad s",
                      "eigenvalues": "1/s", "sp_wn_radps": "rad/s"})
        m = dict(self.meta)
        m.update({
            "schema": SCHEMA,
            "law": self.law,
            "design_config": self.design_config,
            "package_version": __version__,
            "sign_convention": SIGN_CONVENTION,
            "interpolation": self.interpolation,
            "extrapolation": "clipped: gains held at the end breakpoint values outside the grid",
            "schedule_variable": "alpha_com (reference), never a plant state",
            "commands": list(self.commands),
            "signals": list(self.signals),
            "trim_states": list(self.trim_states),
            "trim_feedforward": self.trim_feedforward,
            "targets": [[float(t.real), float(t.imag)] for t in self.targets],
            "target_labels": list(self.target_labels),
            "units": units,
        })
        return m

    def columns(self) -> dict:
        """The CSV table as an ordered dict ``column -> ndarray (N,)``."""
        cols = {"alpha_com_deg": self.alpha_com_deg}
        for j, s in enumerate(self.trim_states):
            cols[f"trim:{s}"] = self.trim[:, j]
        for i, c in enumerate(self.commands):
            cols[u_trim_column(c)] = self.u_trim[:, i]
        for j, s in enumerate(self.signals):
            cols[y_trim_column(s)] = self.y_trim[:, j]
        cols.update(self.gain_table())
        for i in range(self.targets.size):
            cols[f"eig{i}_re"] = self.eig[:, i].real
            cols[f"eig{i}_im"] = self.eig[:, i].imag
        for j in range(self.unassigned.shape[1]):
            cols[f"act{j}_re"] = self.unassigned[:, j].real
            cols[f"act{j}_im"] = self.unassigned[:, j].imag
        sp = self.eig[:, 0]
        wn = np.abs(sp)
        cols["sp_zeta"] = -sp.real / np.where(wn > 0, wn, 1.0)
        cols["sp_wn_radps"] = wn
        cols["cond_V"] = self.cond_V
        cols["gain_norm"] = self.gain_norm
        cols["max_eig_rel_err"] = self.max_eig_rel_err
        for i in range(self.targets.size):
            cols[f"vec_res{i}"] = self.vec_res[:, i]
        return cols

    def to_csv(self, path) -> Path:
        """Write the schedule: ``path`` (plain CSV) and ``path.meta.json`` (metadata + checksums).

        Both are written atomically (temporary file + rename), the CSV first; see the module
        docstring for the format.

        Parameters
        ----------
        path : path-like
            The CSV file; the sidecar is :func:`meta_path` of it.

        Returns
        -------
        Path
            ``path``.
        """
        path = Path(path)
        if path.name.endswith(META_SUFFIX):
            raise ScheduleError(f"{path}: give the CSV name, not the metadata sidecar")
        buf = io.StringIO()
        cols = self.columns()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(list(cols))
        for r in range(self.alpha_com_deg.size):
            w.writerow([repr(float(v[r])) for v in cols.values()])
        body = buf.getvalue().encode("utf-8")
        meta = self._meta()
        meta["integrity"] = {"csv_file": path.name, "csv_sha256": _sha256(body), "csv_bytes": len(body),
                             "columns": list(cols), "grid": _grid_record(self.alpha_com_deg),
                             "meta_sha256": _sha256(_canonical(meta))}
        text = json.dumps(meta, indent=1, sort_keys=True, allow_nan=False) + "\n"
        write_atomic(path, body)
        write_atomic(meta_path(path), text)
        return path

    @classmethod
    def from_csv(cls, path, law: str | None = None, interpolation: str | None = None) -> "GainSchedule":
        """Read and validate a schedule file.

        Parameters
        ----------
        path : path-like
        law : str, optional
            Required law; a file of another law raises :class:`ScheduleError`.
        interpolation : str, optional
            Override the interpolation method recorded in the file.

        Raises
        ------
        ScheduleError
            Missing/unreadable file or sidecar, missing or unknown schema, checksum or grid
            mismatch (truncated or edited), law mismatch, commands/signals not those of the law, missing column,
            non-numeric or non-finite cell, breakpoints not strictly increasing (the message
            names the file, the column and the row).
        """
        path = Path(path)
        meta, body = _read_verified(path, law)
        interp = interpolation or meta.get("interpolation", "cubic")
        if interp not in INTERPOLATIONS:
            raise ScheduleError(f"{path}: interpolation {interp!r} unknown (use {', '.join(INTERPOLATIONS)})")
        try:
            rows = list(csv.reader(body))
        except csv.Error as exc:
            raise ScheduleError(f"{path}: not a readable CSV table ({exc})") from None
        names = [c.strip() for c in rows[0]]
        if "columns" in meta["integrity"] and meta["integrity"]["columns"] != names:
            raise ScheduleError(f"{path}: the header row differs from the columns recorded in the metadata")
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise ScheduleError(f"{path}: duplicate column(s) {', '.join(dup)}")
        commands, signals = list(meta["commands"]), list(meta["signals"])
        tstates = list(meta["trim_states"])
        try:
            targets = np.array([complex(float(t[0]), float(t[1])) for t in meta["targets"]])
        except (TypeError, ValueError, IndexError):
            raise ScheduleError(f"{path}: meta 'targets' must be a list of [re, im] pairs") from None
        k = targets.size
        if not all(isinstance(x, str) for x in commands + signals + tstates):
            raise ScheduleError(f"{path}: meta 'commands', 'signals' and 'trim_states' must be lists of names")
        required = (["alpha_com_deg"] + [f"trim:{s}" for s in tstates]
                    + [u_trim_column(c) for c in commands] + [y_trim_column(s) for s in signals]
                    + [gain_column(c, s) for c in commands for s in signals]
                    + [f"eig{i}_{p}" for i in range(k) for p in ("re", "im")])
        missing = [c for c in required if c not in names]
        if missing:
            raise ScheduleError(f"{path}: required column '{missing[0]}' is missing"
                                + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""))
        gains_in_file = [n for n in names if n.startswith("K[")]
        extra_k = sorted(set(gains_in_file) - {gain_column(c, s) for c in commands for s in signals})
        if extra_k:
            raise ScheduleError(f"{path}: gain column '{extra_k[0]}' is not among the meta's commands x signals")
        data = {n: [] for n in names}
        if len(rows) < 3:
            raise ScheduleError(f"{path}: needs at least 2 breakpoint rows, found {len(rows) - 1}")
        for r, row in enumerate(rows[1:], start=1):
            if len(row) != len(names):
                raise ScheduleError(f"{path}: row {r} has {len(row)} cells, header has {len(names)}")
            for n, cell in zip(names, row):
                try:
                    v = float(cell)
                except ValueError:
                    raise ScheduleError(f"{path}: column '{n}', row {r}: {cell.strip()!r} is not a number") from None
                if not math.isfinite(v):
                    raise ScheduleError(f"{path}: column '{n}', row {r}: non-finite value {cell.strip()!r}")
                data[n].append(v)
        col = {n: np.asarray(v) for n, v in data.items()}
        a = col["alpha_com_deg"]
        bad = np.flatnonzero(np.diff(a) <= 0)
        if bad.size:
            r = int(bad[0]) + 2
            raise ScheduleError(f"{path}: column 'alpha_com_deg', row {r}: breakpoints must be strictly "
                                f"increasing ({a[r - 2]:g} then {a[r - 1]:g})")
        N = a.size
        grid = meta["integrity"]["grid"]
        if not isinstance(grid, dict):
            raise ScheduleError(f"{path}: integrity 'grid' must be an object")
        want = _grid_record(a)
        for key in ("count", "first_deg", "last_deg"):
            g = grid.get(key)
            if not isinstance(g, (int, float)) or isinstance(g, bool) or abs(g - want[key]) > 1e-9 * max(1.0, abs(g)):
                raise ScheduleError(f"{path}: breakpoint grid {key} is {want[key]:g}, the metadata records {g!r} "
                                    "(truncated or edited table); regenerate it with 'b1ctrl schedule'")
        sp = grid.get("spacing_deg")
        if (sp is None) != (want["spacing_deg"] is None) or (
                sp is not None and abs(sp - want["spacing_deg"]) > 1e-9 * max(1.0, abs(sp))):
            raise ScheduleError(f"{path}: breakpoint spacing is {want['spacing_deg']!r} deg, the metadata records "
                                f"{sp!r} (edited table)")
        K = np.stack([np.stack([col[gain_column(c, s)] for s in signals], axis=-1) for c in commands], axis=1)
        eig = np.stack([col[f"eig{i}_re"] + 1j * col[f"eig{i}_im"] for i in range(k)], axis=1)
        j = 0
        un = []
        while f"act{j}_re" in col and f"act{j}_im" in col:
            un.append(col[f"act{j}_re"] + 1j * col[f"act{j}_im"])
            j += 1
        unassigned = np.stack(un, axis=1) if un else np.zeros((N, 0), complex)

        def opt(name, shape_k=None):
            if shape_k is None:
                return col.get(name, np.full(N, np.nan))
            return np.stack([col.get(f"{name}{i}", np.full(N, np.nan)) for i in range(shape_k)], axis=1)

        extra = {key: v for key, v in meta.items()
                 if key not in ("schema", "law", "design_config", "commands", "signals", "trim_states",
                                "targets", "target_labels", "interpolation", "units", "sign_convention",
                                "extrapolation", "schedule_variable", "trim_feedforward", "integrity")}
        extra["source"] = str(path)
        return cls(law=meta["law"], design_config=meta["design_config"], alpha_com_deg=a,
                   commands=commands, signals=signals, K=K, trim_states=tstates,
                   trim=np.stack([col[f"trim:{s}"] for s in tstates], axis=1),
                   targets=targets, target_labels=list(meta["target_labels"]), eig=eig,
                   unassigned=unassigned, cond_V=opt("cond_V"), gain_norm=opt("gain_norm"),
                   max_eig_rel_err=opt("max_eig_rel_err"), vec_res=opt("vec_res", k),
                   interpolation=interp, meta=extra,
                   u_trim=np.stack([col[u_trim_column(c)] for c in commands], axis=1),
                   y_trim=np.stack([col[y_trim_column(s)] for s in signals], axis=1),
                   trim_feedforward=bool(meta["trim_feedforward"]))


def _read_verified(path: Path, law) -> tuple:
    """Read a schedule CSV and its sidecar and verify schema, checksums and law; returns (meta, body lines)."""
    from b1ctrl.laws.definitions import LAWS

    hint = f"create it with 'b1ctrl schedule --law ... --out {path}'"
    check_regular_file(path, MAX_SCHEDULE_BYTES, error=ScheduleError, what="schedule file", hint=f"; {hint}")
    try:
        raw = path.read_bytes()
        text = raw.decode("utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScheduleError(f"{path}: cannot read schedule ({type(exc).__name__})") from None
    if path.name.endswith(META_SUFFIX):
        raise ScheduleError(f"{path}: this is the metadata sidecar; pass the schedule CSV "
                            f"{path.name[:-len(META_SUFFIX)]}")
    first = text.lstrip().splitlines()[0] if text.strip() else ""
    if first.startswith("#"):
        old = None
        for ln in text.splitlines():
            if ln.startswith("# meta:"):
                try:
                    old = json.loads(ln[7:]).get("schema")
                except (json.JSONDecodeError, AttributeError):
                    old = None
        why = _OLD_SCHEMAS.get(old, "it starts with comment lines")
        raise ScheduleError(f"{path}: schema {old!r} is no longer supported ({why}); regenerate the file with "
                            f"'b1ctrl schedule --law ... --out {path}' (schema {SCHEMA!r})")
    mp = meta_path(path)
    if not mp.exists():
        raise ScheduleError(f"{path}: metadata sidecar {mp.name} not found (schema {SCHEMA!r} keeps law, signals "
                            f"and checksums there); {hint}")
    try:
        if not mp.is_file() or mp.stat().st_size > 10_000_000:
            raise ScheduleError(f"{path}: metadata sidecar {mp.name} is not a regular file of at most 10 MB")
        meta = json.loads(mp.read_text(encoding="utf-8"), parse_constant=lambda c: float("nan"))
    except json.JSONDecodeError as exc:
        raise ScheduleError(f"{mp}: metadata is not valid JSON (line {exc.lineno}: {exc.msg})") from None
    except (OSError, UnicodeDecodeError, RecursionError) as exc:
        raise ScheduleError(f"{mp}: cannot read metadata ({type(exc).__name__})") from None
    if not isinstance(meta, dict):
        raise ScheduleError(f"{mp}: metadata must be a JSON object")
    if isinstance(meta.get("schema"), str) and meta["schema"] in _OLD_SCHEMAS:
        raise ScheduleError(f"{path}: schema {meta.get('schema')!r} is no longer supported "
                            f"({_OLD_SCHEMAS[meta.get('schema')]}); regenerate the file with "
                            f"'b1ctrl schedule --law {meta.get('law', '...')} --out {path}' (schema {SCHEMA!r})")
    if meta.get("schema") != SCHEMA:
        raise ScheduleError(f"{path}: schema {meta.get('schema')!r} is not supported (expected {SCHEMA!r})")
    for key in ("law", "design_config", "commands", "signals", "trim_states", "targets", "target_labels",
                "trim_feedforward", "integrity"):
        if key not in meta:
            raise ScheduleError(f"{path}: metadata lacks the key '{key}'")
    integ = meta["integrity"]
    if not isinstance(integ, dict) or not all(k in integ for k in ("csv_sha256", "csv_bytes", "grid", "meta_sha256")):
        raise ScheduleError(f"{path}: metadata 'integrity' must hold csv_sha256, csv_bytes, grid and meta_sha256")
    if not _finite_tree(meta):
        raise ScheduleError(f"{mp}: metadata holds NaN or Infinity, which is not JSON")
    if integ["meta_sha256"] != _sha256(_canonical(meta)):
        raise ScheduleError(f"{mp}: metadata checksum mismatch: the metadata was edited after it was written; "
                            "regenerate the schedule with 'b1ctrl schedule'")
    if integ["csv_bytes"] != len(raw) or integ["csv_sha256"] != _sha256(raw):
        raise ScheduleError(f"{path}: checksum mismatch ({len(raw)} bytes, the metadata records "
                            f"{integ['csv_bytes']!r}): the table was truncated or edited after it was written; "
                            "regenerate it with 'b1ctrl schedule'")
    if law is not None and meta["law"] != law:
        raise ScheduleError(f"{path}: schedule is for law {meta['law']!r}, not {law!r}; pass a "
                            f"{law} schedule or --law {meta['law']}")
    lw = LAWS.get(meta["law"]) if isinstance(meta["law"], str) else None
    if lw is None:
        raise ScheduleError(f"{path}: unknown law {meta['law']!r} in the metadata (known: {', '.join(LAWS)})")
    sigs = meta["signals"]
    if not isinstance(sigs, list) or not isinstance(meta["commands"], list):
        raise ScheduleError(f"{path}: metadata 'commands' and 'signals' must be lists")
    n_eta = sum(1 for x in sigs if isinstance(x, str) and x.startswith("eta") and x[3:].isdigit())
    if list(meta["commands"]) != lw.commands or list(sigs) != lw.signals(n_eta):
        raise ScheduleError(f"{path}: commands {meta['commands']} / signals {sigs} are not those of law {lw.name} "
                            f"({lw.commands} / {lw.signals(n_eta)})")
    _check_meta_types(path, meta, lw, n_eta)
    body = [ln for ln in text.splitlines() if ln.strip()]
    if not body:
        raise ScheduleError(f"{path}: no column header row")
    return meta, body


def _check_meta_types(path, meta, lw, n_eta):
    """Types and counts of the metadata entries the reader relies on (a re-signed but hand-made file)."""
    def names(key):
        v = meta[key]
        if not isinstance(v, list) or not all(isinstance(x, str) and x for x in v):
            raise ScheduleError(f"{path}: metadata '{key}' must be a list of names")
        return v

    import re

    if not isinstance(meta["design_config"], str) or not re.fullmatch(r"C[012](x[0-9.eE+-]+)?", meta["design_config"]):
        raise ScheduleError(f"{path}: metadata 'design_config' must be a configuration label (C0, C1, C2, C1x<k>), "
                            f"got {str(meta['design_config'])[:40]!r}")
    ts = names("trim_states")
    if ts[:2] != ["alpha", "q"] or ts[-1] != "integrator":
        raise ScheduleError(f"{path}: metadata 'trim_states' must start with alpha, q and end with integrator")
    labels = names("target_labels")
    t = meta["targets"]
    ok = isinstance(t, list) and t and all(
        isinstance(p, list) and len(p) == 2 and all(isinstance(c, (int, float)) and not isinstance(c, bool)
                                                     for c in p) for p in t)
    if not ok:
        raise ScheduleError(f"{path}: metadata 'targets' must be a non-empty list of [re, im] pairs")
    try:
        n_targets = lw.targets(n_eta)[0].size
    except B1ctrlError:
        n_targets = None
    if (n_targets is not None and len(t) != n_targets) or len(labels) != len(t):
        raise ScheduleError(f"{path}: metadata lists {len(t)} targets and {len(labels)} labels; law {lw.name} "
                            f"assigns {n_targets}")
    if meta["trim_feedforward"] is not lw.trim_feedforward:
        raise ScheduleError(f"{path}: metadata 'trim_feedforward' must be {str(lw.trim_feedforward).lower()} "
                            f"for law {lw.name}")


def _finite_tree(o) -> bool:
    """True if a parsed JSON value holds no NaN/Infinity (which the canonical form cannot encode)."""
    if isinstance(o, float):
        return math.isfinite(o)
    if isinstance(o, dict):
        return all(_finite_tree(v) for v in o.values())
    if isinstance(o, list):
        return all(_finite_tree(v) for v in o)
    return True
