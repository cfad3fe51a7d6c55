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
from b1ctrl.fileio import check_regular_file, read_json, write_atomic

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
    "FIELD_RANGES",
    "MAX_TABLE_BYTES",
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
            raise DataError(f"{fname}: header column {j + 1} {_short(cell)} is not of the form 'name [unit]'")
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
    _check_regular(path, "table")
    try:
        raw = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(f"{path}: cannot read ({exc})") from None
    lines = [ln for ln in raw.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise DataError(f"{fname}: no header row")
    try:
        rows = list(csv.reader(lines))
    except csv.Error as exc:   # e.g. a cell beyond the csv module's field size limit
        raise DataError(f"{fname}: not a readable CSV table ({exc})") from None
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
                raise DataError(f"{fname}: column '{n}', data row {i + 1}: {_short(cell)} is not a number") from None
            if not math.isfinite(v):
                raise DataError(f"{fname}: column '{n}', data row {i + 1}: non-finite value {_short(cell)}")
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


#: Accepted physical ranges of the numeric fields of ``aircraft.json``: (section, key) ->
#: (low, high, low_inclusive, unit). Wide enough for any airplane, narrow enough to catch a sign
#: error or a unit slip (a density of 1055 is g/m^3, an inertia < 0 is a typo).
FIELD_RANGES = {
    ("flight_condition", "V_T_mps"): (0.0, 1500.0, False, "m/s"),
    ("flight_condition", "mach"): (0.0, 5.0, False, "(dimensionless)"),
    ("flight_condition", "altitude_m"): (0.0, 11000.0, True, "m (ISA troposphere)"),
    ("flight_condition", "rho_kgpm3"): (0.0, 2.0, False, "kg/m^3"),
    ("geometry", "c_m"): (0.0, 100.0, False, "m"),
    ("geometry", "S_m2"): (0.0, 5000.0, False, "m^2"),
    ("geometry", "b_m"): (0.0, 200.0, False, "m"),
    ("geometry", "sweep_deg"): (-90.0, 90.0, True, "deg"),
    ("mass", "M_kg"): (0.0, 1e7, False, "kg"),
    ("mass", "Iyy_kgm2"): (0.0, 1e11, False, "kg m^2"),
    ("validity", "alpha_min_deg"): (-90.0, 90.0, True, "deg"),
    ("validity", "alpha_max_deg"): (-90.0, 90.0, True, "deg"),
    ("modes", "generalized_mass_kgm2"): (0.0, 1e9, False, "kg m^2"),
    ("modes", "damping_ratio"): (0.0, 2.0, True, "(dimensionless)"),
    ("modes", "frequency_radps"): (0.0, 1e4, False, "rad/s"),
}
#: Largest CSV table accepted, bytes (the bundled tables are a few kB).
MAX_TABLE_BYTES = 10_000_000


def _range_text(section, key):
    lo, hi, inc, unit = FIELD_RANGES[(section, key)]
    return f"{lo:g} {'<=' if inc else '<'} {key} <= {hi:g} {unit}"


def _is_number(v):
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _in_range(v, section, key):
    lo, hi, inc, _ = FIELD_RANGES[(section, key)]
    return (v >= lo if inc else v > lo) and v <= hi


def _require(d, key, where, kind=None):
    if not isinstance(d, dict):
        raise DataError(f"{where}: must be a JSON object, got {type(d).__name__}")
    if key not in d:
        raise DataError(f"{where}: missing key '{key}'")
    v = d[key]
    if kind == "object" and not isinstance(v, dict):
        raise DataError(f"{where}: key '{key}' must be a JSON object, got {_jtype(v)}")
    if kind == "number":
        if not _is_number(v):
            raise DataError(f"{where}: key '{key}' must be a finite number, got {_short(v)}")
    if kind == "positive":
        if not _is_number(v) or v <= 0:
            raise DataError(f"{where}: key '{key}' must be a positive number, got {_short(v)}")
    return v


def _jtype(v):
    return {dict: "an object", list: "an array", str: "a string", bool: "a boolean", type(None): "null",
            int: "a number", float: "a number"}.get(type(v), type(v).__name__)


def _short(v, n=40):
    r = repr(v)
    return r if len(r) <= n else r[:n] + "..."


def _ranged(d, section, key, where, optional=False):
    """A number of ``FIELD_RANGES`` checked for type and range (None if optional and absent)."""
    if optional and (key not in d or d[key] is None):
        return None
    v = _require(d, key, where)
    lo, hi, inc, unit = FIELD_RANGES[(section, key)]
    if not _is_number(v):
        raise DataError(f"{where}: key '{key}' must be a finite number ({_range_text(section, key)}), "
                        f"got {_short(v)}")
    if not _in_range(v, section, key):
        kind = "a positive number" if lo == 0.0 and not inc else "a number"
        raise DataError(f"{where}: key '{key}' must be {kind} in the accepted range {_range_text(section, key)}, "
                        f"got {v!r}")
    return float(v)


def _number_list(v, where, n=None, positive=False, section_key=None):
    if not isinstance(v, list) or any(isinstance(e, bool) or not isinstance(e, (int, float)) for e in v):
        raise DataError(f"{where}: expected a list of numbers, got {_short(v)}")
    arr = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise DataError(f"{where}: non-finite entry in {_short(v)}")
    if positive and np.any(arr <= 0):
        raise DataError(f"{where}: entries must be positive, got {_short(v)}")
    if section_key is not None:
        bad = [x for x in v if not _in_range(x, *section_key)]
        if bad:
            raise DataError(f"{where}: entry {bad[0]!r} outside the accepted range {_range_text(*section_key)}")
    if n is not None and arr.size != n:
        raise DataError(f"{where}: expected {n} entries, got {arr.size}")
    return arr


def _table_path(ddir: Path, rel, where) -> Path:
    """A table file named in ``aircraft.json``: relative, inside the data directory, a regular file.

    Confinement keeps a data directory self-contained (a copy of it is a valid ``--data``) and stops
    a hostile file from making the loader open, and echo, arbitrary files (``/etc/...``, FIFOs).
    """
    if not isinstance(rel, str) or not rel.strip():
        raise DataError(f"{where}: must be a file name (string) inside the data directory, got {_short(rel)}")
    p = Path(rel)
    if p.is_absolute() or ".." in p.parts:
        raise DataError(f"{where}: {rel!r} must be a relative path inside the data directory "
                        "(no absolute path, no '..')")
    full = ddir / p
    try:
        real = full.resolve()
        inside = real.is_relative_to(ddir.resolve())
    except (OSError, RuntimeError):
        inside = False
    if not inside:
        raise DataError(f"{where}: {rel!r} resolves outside the data directory {ddir}")
    return full


def _check_regular(path: Path, where):
    check_regular_file(path, MAX_TABLE_BYTES, what="table", hint=f" ({where})")


_TEXT_SECTIONS = ("units", "sign_conventions", "provenance")


def _load_meta(ddir: Path) -> dict:
    jpath = ddir / "aircraft.json"
    meta = read_json(jpath, " (a data directory needs aircraft.json)")
    if not isinstance(meta, dict):
        raise DataError(f"{jpath.name}: top level must be an object, got {_jtype(meta)}")
    if meta.get("schema") != SCHEMA:
        raise DataError(f"{jpath.name}: key 'schema' must be '{SCHEMA}', got {_short(meta.get('schema'))}")
    w = "aircraft.json"
    if "name" in meta and not isinstance(meta["name"], str):
        raise DataError(f"{w}: key 'name' must be a string, got {_jtype(meta['name'])}")
    for sec in _TEXT_SECTIONS:
        if sec in meta and not isinstance(meta[sec], (dict, str)):
            raise DataError(f"{w}: key '{sec}' must be an object (or a string), got {_jtype(meta[sec])}")
    fc = _require(meta, "flight_condition", w, "object")
    wf = f"{w} flight_condition"
    if not _is_number(fc.get("V_T_mps")):
        raise DataError(f"{wf}: key 'V_T_mps' must be a positive number ({_range_text('flight_condition', 'V_T_mps')}), "
                        f"got {_short(fc.get('V_T_mps'))}")
    _ranged(fc, "flight_condition", "V_T_mps", wf)
    _ranged(fc, "flight_condition", "mach", wf, optional=True)
    if fc.get("rho_kgpm3") is None and fc.get("altitude_m") is None:
        raise DataError(f"{wf}: give 'altitude_m' (ISA density) or 'rho_kgpm3'")
    _ranged(fc, "flight_condition", "altitude_m", wf, optional=True)
    _ranged(fc, "flight_condition", "rho_kgpm3", wf, optional=True)
    geo = _require(meta, "geometry", w, "object")
    for k in ("c_m", "S_m2"):
        _require(geo, k, f"{w} geometry", "positive")
        _ranged(geo, "geometry", k, f"{w} geometry")
    for k in ("b_m", "sweep_deg"):
        _ranged(geo, "geometry", k, f"{w} geometry", optional=True)
    mass = _require(meta, "mass", w, "object")
    for k in ("M_kg", "Iyy_kgm2"):
        _require(mass, k, f"{w} mass", "positive")
        _ranged(mass, "mass", k, f"{w} mass")
    val = meta.get("validity", {"alpha_min_deg": -10.0, "alpha_max_deg": 20.0})
    if not isinstance(val, dict):
        raise DataError(f"{w}: key 'validity' must be a JSON object, got {_jtype(val)}")
    _ranged(val, "validity", "alpha_min_deg", f"{w} validity")
    _ranged(val, "validity", "alpha_max_deg", f"{w} validity")
    if not val["alpha_min_deg"] < val["alpha_max_deg"]:
        raise DataError(f"{w} validity: alpha_min_deg ({val['alpha_min_deg']:g}) must be below alpha_max_deg "
                        f"({val['alpha_max_deg']:g})")
    meta["validity"] = val
    tables = _require(meta, "tables", w, "object")
    _require(tables, "rigid", f"{w} tables")
    _table_path(ddir, tables["rigid"], f"{w} tables.rigid")
    if tables.get("elastic") is not None:
        _table_path(ddir, tables["elastic"], f"{w} tables.elastic")
    modes = meta.get("modes")
    if modes is not None:
        if not isinstance(modes, dict):
            raise DataError(f"{w}: key 'modes' must be a JSON object, got {_jtype(modes)}")
        names = modes.get("names")
        if not isinstance(names, list) or not names or not all(isinstance(s, str) for s in names):
            raise DataError(f"{w} modes: 'names' must be a non-empty list of strings")
        if len(set(names)) != len(names):
            raise DataError(f"{w} modes: 'names' must be distinct")
        if len(names) > 50:
            raise DataError(f"{w} modes: {len(names)} modes; at most 50 are accepted")
        nm = len(names)
        _number_list(_require(modes, "generalized_mass_kgm2", f"{w} modes"), f"{w} modes.generalized_mass_kgm2", nm,
                     True, ("modes", "generalized_mass_kgm2"))
        _number_list(_require(modes, "damping_ratio", f"{w} modes"), f"{w} modes.damping_ratio", nm,
                     section_key=("modes", "damping_ratio"))
        freqs = _require(modes, "frequency_radps", f"{w} modes")
        if not isinstance(freqs, dict) or "C1" not in freqs:
            raise DataError(f"{w} modes.frequency_radps: must map configuration names to lists and contain 'C1'")
        for cfg, fl in freqs.items():
            _number_list(fl, f"{w} modes.frequency_radps.{cfg}", nm, True, ("modes", "frequency_radps"))
    return meta


def _load_rigid(ddir: Path, fname: str):
    _check_regular(ddir / fname, "aircraft.json tables.rigid")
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
    unit = units[names.index("alpha")]
    # unit plausibility: an angle-of-attack table beyond +-90 deg is not an aircraft table, so
    # [rad] values beyond pi/2 are degrees; a [deg] table spanning < 1 deg holds radians
    if unit == "rad" and np.max(np.abs(a)) > math.pi / 2:
        raise DataError(f"{fname}: column 'alpha' is headed [rad] but reaches {np.max(np.abs(a)):g} "
                        "(beyond pi/2): the values look like degrees; head the column 'alpha [deg]'")
    if unit == "deg" and (np.max(np.abs(a)) > 90.0):
        raise DataError(f"{fname}: column 'alpha [deg]' reaches {np.max(np.abs(a)):g} deg, beyond the accepted "
                        "-90..90 deg")
    if unit == "deg" and a[-1] - a[0] < 1.0:
        raise DataError(f"{fname}: column 'alpha [deg]' spans only {a[-1] - a[0]:g} deg: the values look like "
                        "radians; head the column 'alpha [rad]'")
    alpha_rad = np.deg2rad(a) if unit == "deg" else a.copy()
    return alpha_rad, {k: cols[k] for k in RIGID_COLUMNS if k != "alpha"}


def _load_elastic(ddir: Path, fname: str, mode_names):
    nm = len(mode_names)
    _check_regular(ddir / fname, "aircraft.json tables.elastic")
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
    val = meta["validity"]
    lo, hi = math.degrees(alpha_rad[0]), math.degrees(alpha_rad[-1])
    if val["alpha_min_deg"] < lo - 1e-9 or val["alpha_max_deg"] > hi + 1e-9:
        raise DataError(f"aircraft.json validity: window {val['alpha_min_deg']:g}..{val['alpha_max_deg']:g} deg must "
                        f"lie inside the tabulated alpha range {lo:g}..{hi:g} deg of {meta['tables']['rigid']}")
    mode_names = list(meta["modes"]["names"]) if meta.get("modes") else []
    elastic = None
    efile = meta["tables"].get("elastic")
    # the elastic table is read when a flexible configuration needs it or when it is present
    # (so a rigid-only user directory may name a table it does not ship yet)
    if efile and (need_elastic or (ddir / efile).exists() or (ddir / efile).is_symlink()):
        if not mode_names:
            raise DataError("aircraft.json: 'tables.elastic' is given but 'modes' is missing")
        elastic = _load_elastic(ddir, efile, mode_names)
    elif need_elastic:
        raise DataError(f"{ddir / 'aircraft.json'}: no 'tables.elastic' entry; flexible configurations need one")
    return AircraftData(data_dir=ddir.resolve(), meta=meta, alpha_rad=alpha_rad, rigid=rigid, elastic=elastic,
                        mode_names=mode_names)
