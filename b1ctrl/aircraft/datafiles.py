"""Aircraft data directories: format, validating loader and atomic writer.

A data directory holds

``aircraft.json``
    Geometry, mass, flight condition, modal data, sign conventions, provenance and the names of
    the two tables below (schema ``b1ctrl-aircraft/1``).
``aero_rigid.csv``
    Rigid-body aerodynamic coefficients of Eqs. (4)-(5) tabulated against angle of attack. Header
    cells are ``name [unit]``; required columns::

        alpha [deg], CZ0 [1], CZ_alpha [1/rad], CZ_delta_sht [1/rad], CZ_delta_cv [1/rad],
        CZ_q [1/rad], CM0 [1], CM_alpha [1/rad], CM_delta_sht [1/rad], CM_delta_cv [1/rad],
        CM_q [1/rad]

    The model uses ``C_Z = CZ0(a) + CZ_alpha(a)*a + CZ_delta_sht(a)*d_sht + ...`` exactly as
    Eq. (4) is printed, with ``a`` in rad and ``q`` entering through ``q c / (2 V_T)``.
``aero_elastic.csv`` (flexible configurations only)
    Generalized (constant in alpha, as in the paper) coefficients of Eqs. (4)-(6): one row per
    equation (``Z``, ``M``, ``eta1`` ... ``etaN``) and one column per variable (``const``,
    ``alpha``, ``delta_sht``, ``delta_cv``, ``q``, ``alpha_dot``, ``eta1``.. ``etaN``,
    ``eta1_dot`` .. ``etaN_dot``). Rows ``Z``/``M`` may only fill the ``eta`` columns (their
    rigid terms come from ``aero_rigid.csv``; Eqs. (4)-(5) have no alpha_dot term).

Every problem is reported as :class:`~b1ctrl.errors.DataError` naming file, column and row.
"""
from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from b1ctrl.errors import DataError
from b1ctrl.fileio import read_json, write_atomic

__all__ = [
    "AircraftData",
    "load_data",
    "default_data_dir",
    "write_atomic",
    "read_csv_table",
    "write_csv_table",
    "read_json",
    "RIGID_COLUMNS",
    "SCHEMA",
]

SCHEMA = "b1ctrl-aircraft/1"

#: required rigid columns and their units (alpha may also be given in rad)
RIGID_COLUMNS = {
    "alpha": "deg",
    "CZ0": "1",
    "CZ_alpha": "1/rad",
    "CZ_delta_sht": "1/rad",
    "CZ_delta_cv": "1/rad",
    "CZ_q": "1/rad",
    "CM0": "1",
    "CM_alpha": "1/rad",
    "CM_delta_sht": "1/rad",
    "CM_delta_cv": "1/rad",
    "CM_q": "1/rad",
}
_HEADER_RE = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(?:\[([^\]]*)\])?\s*$")


def default_data_dir() -> Path:
    """The bundled B-1-like data directory (``b1ctrl/data/b1``)."""
    return Path(__file__).resolve().parent.parent / "data" / "b1"


def _parse_header(cells, fname):
    names, units = [], []
    for j, cell in enumerate(cells):
        m = _HEADER_RE.match(cell)
        if not m:
            raise DataError(f"{fname}: header column {j + 1} {cell!r} is not of the form 'name [unit]'")
        names.append(m.group(1))
        units.append((m.group(2) or "").strip())
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise DataError(f"{fname}: duplicate column(s) {', '.join(dup)}")
    return names, units


def read_csv_table(path, *, text_columns=()):
    """Read a ``name [unit]`` CSV table.

    Lines starting with ``#`` are comments. Numeric cells must be finite; an empty cell is read as
    NaN only in the columns listed in ``allow_blank`` by the caller (checked there).

    Returns
    -------
    names : list of str
    units : list of str
    columns : dict of name -> list of str (raw cells) for ``text_columns``, ndarray otherwise
    """
    path = Path(path)
    fname = path.name
    try:
        raw = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{path}: cannot read ({exc})") from None
    lines = [ln for ln in raw.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise DataError(f"{fname}: no header row")
    rows = list(csv.reader(lines))
    names, units = _parse_header(rows[0], fname)
    cols = {n: [] for n in names}
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(names):
            raise DataError(f"{fname}: data row {i - 1} has {len(row)} cells, header has {len(names)}")
        for n, cell in zip(names, row):
            cols[n].append(cell.strip())
    out = {}
    for j, n in enumerate(names):
        if n in text_columns:
            out[n] = cols[n]
            continue
        vals = np.empty(len(cols[n]))
        for i, cell in enumerate(cols[n]):
            if cell == "":
                vals[i] = np.nan
                continue
            try:
                v = float(cell)
            except ValueError:
                raise DataError(f"{fname}: column '{n}', data row {i + 1}: {cell!r} is not a number") from None
            if not math.isfinite(v):
                raise DataError(f"{fname}: column '{n}', data row {i + 1}: non-finite value {cell!r}")
            vals[i] = v
        out[n] = vals
    return names, units, out


def write_csv_table(path, columns: dict, units: dict, comments=(), fmt="{:.12g}"):
    """Write a ``name [unit]`` CSV table atomically. ``columns``: name -> sequence."""
    buf = io.StringIO()
    for c in comments:
        buf.write(f"# {c}\n")
    names = list(columns)
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([f"{n} [{units.get(n, '')}]" for n in names])
    nrow = len(next(iter(columns.values())))
    for i in range(nrow):
        row = []
        for n in names:
            v = columns[n][i]
            if isinstance(v, str):
                row.append(v)
            elif v is None or (isinstance(v, float) and math.isnan(v)):
                row.append("")
            else:
                row.append(fmt.format(float(v)))
        w.writerow(row)
    return write_atomic(path, buf.getvalue())


@dataclass
class AircraftData:
    """Validated content of a data directory (SI units throughout).

    Attributes
    ----------
    data_dir : Path
    meta : dict
        The parsed ``aircraft.json``.
    alpha_rad : ndarray
        Table breakpoints, rad, strictly increasing.
    rigid : dict of str -> ndarray
        Rigid coefficient columns at the breakpoints.
    elastic : dict or None
        ``Z``, ``M`` (dicts of eta / eta_dot rows) and ``G`` (n_modes x (6 + 2 n_modes)) for
        the modal equations; None if the directory has no elastic table.
    """

    data_dir: Path
    meta: dict
    alpha_rad: np.ndarray
    rigid: dict
    elastic: dict | None = None
    mode_names: list = field(default_factory=list)

    # convenience accessors -------------------------------------------------------------
    @property
    def n_modes(self) -> int:
        return len(self.mode_names)


def _require(d, key, where, kind=None):
    if key not in d:
        raise DataError(f"{where}: missing key '{key}'")
    v = d[key]
    if kind == "number":
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise DataError(f"{where}: key '{key}' must be a finite number, got {v!r}")
    if kind == "positive":
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
            raise DataError(f"{where}: key '{key}' must be a positive number, got {v!r}")
    return v


def _number_list(v, where, n=None, positive=False):
    if not isinstance(v, list) or any(isinstance(e, bool) or not isinstance(e, (int, float)) for e in v):
        raise DataError(f"{where}: expected a list of numbers, got {v!r}")
    arr = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise DataError(f"{where}: non-finite entry in {v!r}")
    if positive and np.any(arr <= 0):
        raise DataError(f"{where}: entries must be positive, got {v!r}")
    if n is not None and arr.size != n:
        raise DataError(f"{where}: expected {n} entries, got {arr.size}")
    return arr


def _load_meta(ddir: Path) -> dict:
    jpath = ddir / "aircraft.json"
    meta = read_json(jpath, " (a data directory needs aircraft.json)")
    if not isinstance(meta, dict):
        raise DataError(f"{jpath.name}: top level must be an object")
    if meta.get("schema") != SCHEMA:
        raise DataError(f"{jpath.name}: key 'schema' must be '{SCHEMA}', got {meta.get('schema')!r}")
    w = "aircraft.json"
    fc = _require(meta, "flight_condition", w)
    _require(fc, "V_T_mps", f"{w} flight_condition", "positive")
    if "rho_kgpm3" not in fc and "altitude_m" not in fc:
        raise DataError(f"{w} flight_condition: give 'altitude_m' (ISA density) or 'rho_kgpm3'")
    for k in ("altitude_m", "rho_kgpm3"):
        if k in fc and fc[k] is not None:
            _require(fc, k, f"{w} flight_condition", "number")
    geo = _require(meta, "geometry", w)
    for k in ("c_m", "S_m2"):
        _require(geo, k, f"{w} geometry", "positive")
    mass = _require(meta, "mass", w)
    for k in ("M_kg", "Iyy_kgm2"):
        _require(mass, k, f"{w} mass", "positive")
    val = meta.get("validity", {"alpha_min_deg": -10.0, "alpha_max_deg": 20.0})
    _require(val, "alpha_min_deg", f"{w} validity", "number")
    _require(val, "alpha_max_deg", f"{w} validity", "number")
    if not val["alpha_min_deg"] < val["alpha_max_deg"]:
        raise DataError(f"{w} validity: alpha_min_deg must be below alpha_max_deg")
    meta["validity"] = val
    tables = _require(meta, "tables", w)
    _require(tables, "rigid", f"{w} tables")
    modes = meta.get("modes")
    if modes is not None:
        names = modes.get("names")
        if not isinstance(names, list) or not names or not all(isinstance(s, str) for s in names):
            raise DataError(f"{w} modes: 'names' must be a non-empty list of strings")
        nm = len(names)
        _number_list(_require(modes, "generalized_mass_kgm2", f"{w} modes"), f"{w} modes.generalized_mass_kgm2", nm, True)
        _number_list(_require(modes, "damping_ratio", f"{w} modes"), f"{w} modes.damping_ratio", nm)
        freqs = _require(modes, "frequency_radps", f"{w} modes")
        if not isinstance(freqs, dict) or "C1" not in freqs:
            raise DataError(f"{w} modes.frequency_radps: must map configuration names to lists and contain 'C1'")
        for cfg, fl in freqs.items():
            _number_list(fl, f"{w} modes.frequency_radps.{cfg}", nm, True)
    return meta


def _load_rigid(ddir: Path, fname: str):
    names, units, cols = read_csv_table(ddir / fname)
    for col, unit in RIGID_COLUMNS.items():
        if col not in names:
            raise DataError(f"{fname}: missing required column '{col} [{unit}]'")
        got = units[names.index(col)]
        if col == "alpha":
            if got not in ("deg", "rad"):
                raise DataError(f"{fname}: column 'alpha' has unit [{got}], expected [deg] or [rad]")
        elif got != unit:
            raise DataError(f"{fname}: column '{col}' has unit [{got}], expected [{unit}]")
        if np.any(np.isnan(cols[col])):
            i = int(np.flatnonzero(np.isnan(cols[col]))[0])
            raise DataError(f"{fname}: column '{col}', data row {i + 1}: empty cell")
    a = cols["alpha"]
    if a.size < 4:
        raise DataError(f"{fname}: at least 4 alpha breakpoints are needed for cubic splines, got {a.size}")
    d = np.diff(a)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        raise DataError(
            f"{fname}: column 'alpha' must be strictly increasing; data row {i + 2} "
            f"({a[i + 1]:g}) does not exceed row {i + 1} ({a[i]:g})"
        )
    alpha_rad = np.deg2rad(a) if units[names.index("alpha")] == "deg" else a.copy()
    return alpha_rad, {k: cols[k] for k in RIGID_COLUMNS if k != "alpha"}


def _load_elastic(ddir: Path, fname: str, mode_names):
    nm = len(mode_names)
    names, units, cols = read_csv_table(ddir / fname, text_columns=("equation",))
    if "equation" not in names:
        raise DataError(f"{fname}: missing column 'equation'")
    eta = [f"eta{i + 1}" for i in range(nm)]
    etad = [f"eta{i + 1}_dot" for i in range(nm)]
    rigid_vars = ["const", "alpha", "delta_sht", "delta_cv", "q", "alpha_dot"]
    expected_units = {"const": "1", "alpha": "1/rad", "delta_sht": "1/rad", "delta_cv": "1/rad",
                      "q": "1/rad", "alpha_dot": "1/rad"}
    expected_units.update({e: "1" for e in eta + etad})
    for v in rigid_vars + eta + etad:
        if v not in names:
            raise DataError(f"{fname}: missing required column '{v} [{expected_units[v]}]'")
        if units[names.index(v)] != expected_units[v]:
            raise DataError(f"{fname}: column '{v}' has unit [{units[names.index(v)]}], expected [{expected_units[v]}]")
    rows = cols["equation"]
    wanted = ["Z", "M"] + eta
    for r in wanted:
        if rows.count(r) != 1:
            raise DataError(f"{fname}: column 'equation' must contain row '{r}' exactly once")
    extra = [r for r in rows if r not in wanted]
    if extra:
        raise DataError(f"{fname}: column 'equation': unknown row '{extra[0]}' (expected {', '.join(wanted)})")
    idx = {r: rows.index(r) for r in wanted}

    def cell(r, v, blank_ok):
        x = cols[v][idx[r]]
        if np.isnan(x):
            if blank_ok:
                return 0.0
            raise DataError(f"{fname}: column '{v}', row '{r}': empty cell")
        return float(x)

    out = {}
    for r in ("Z", "M"):
        for v in rigid_vars:
            x = cols[v][idx[r]]
            if not np.isnan(x) and x != 0.0:
                raise DataError(
                    f"{fname}: column '{v}', row '{r}': must be blank (rigid {r} terms come from the rigid "
                    "table; Eqs. (4)-(5) have no alpha_dot term)"
                )
        out[r] = {
            "eta": np.array([cell(r, v, False) for v in eta]),
            "eta_dot": np.array([cell(r, v, False) for v in etad]),
        }
    G = np.array([[cell(r, v, False) for v in rigid_vars + eta + etad] for r in eta])
    out["G"] = G
    out["columns"] = rigid_vars + eta + etad
    return out


def load_data(data_dir=None, *, need_elastic: bool = False) -> AircraftData:
    """Load and validate an aircraft data directory.

    Parameters
    ----------
    data_dir : path-like, optional
        Directory with ``aircraft.json`` and the CSV tables; the bundled B-1-like data if None.
    need_elastic : bool
        Raise if the directory has no elastic table (flexible configurations).

    Raises
    ------
    DataError
        With file, column and row of the first problem found.
    """
    ddir = Path(data_dir) if data_dir is not None else default_data_dir()
    if not ddir.is_dir():
        raise DataError(f"{ddir}: not a directory (expected a data directory with aircraft.json)")
    meta = _load_meta(ddir)
    alpha_rad, rigid = _load_rigid(ddir, meta["tables"]["rigid"])
    mode_names = list(meta["modes"]["names"]) if meta.get("modes") else []
    elastic = None
    efile = meta["tables"].get("elastic")
    # the elastic table is read when a flexible configuration needs it or when it is present
    # (so a rigid-only user directory may name a table it does not ship yet)
    if efile and (need_elastic or (ddir / efile).exists()):
        if not mode_names:
            raise DataError("aircraft.json: 'tables.elastic' is given but 'modes' is missing")
        elastic = _load_elastic(ddir, efile, mode_names)
    elif need_elastic:
        raise DataError(f"{ddir / 'aircraft.json'}: no 'tables.elastic' entry; flexible configurations need one")
    return AircraftData(data_dir=ddir.resolve(), meta=meta, alpha_rad=alpha_rad, rigid=rigid, elastic=elastic,
                        mode_names=mode_names)
