"""CSV data products: ``name [unit]`` headers, validity flags and a data dictionary.

Every table a study writes goes through :class:`DataProducts`, which renames its columns to
``name [unit]`` headers (``alpha_com [deg]``, ``q [deg/s]``, ``period [s]``; ``[1]`` for
dimensionless numbers, ``[-]`` for words and flags), drops columns that hold arrays, writes the file
atomically and records each column's meaning for the report's data-dictionary appendix.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd

from b1ctrl.fileio import write_atomic

__all__ = ["COLUMNS", "unit_header", "with_units", "branch_table", "DataProducts", "HEADER_RE", "csv_text"]


def csv_text(df: pd.DataFrame) -> str:
    """``df`` as CSV text without its index: the table ``DataFrame.to_csv(index=False)`` writes.

    All-numeric tables (the time histories: 28 MB of a paper run) are written by pyarrow's CSV
    writer, ten times faster than pandas'. Its numbers read back to the same doubles but are
    spelled differently (``1`` for ``1.0``, ``0.0000940955`` for ``9.40955e-05``); the header
    is pandas' own. Tables with other columns (flags, words) go through pandas.

    Parameters
    ----------
    df : DataFrame

    Returns
    -------
    str
    """
    if len(df) < 1000 or not all(dt.kind in "fiu" for dt in df.dtypes):
        return df.to_csv(index=False)
    import io

    import pyarrow as pa
    import pyarrow.csv as pacsv

    body = io.BytesIO()
    table = pa.Table.from_pandas(df.set_axis([str(k) for k in range(df.shape[1])], axis=1), preserve_index=False)
    pacsv.write_csv(table, body, pacsv.WriteOptions(include_header=False, quoting_style="needed"))
    return df.iloc[:0].to_csv(index=False) + body.getvalue().decode()


#: A header cell with its unit: ``name [unit]``.
HEADER_RE = re.compile(r"^\S.* \[[^\]]+\]$")

#: Known column names -> (header, description). ``{cp}`` is replaced by the continuation parameter.
COLUMNS = {
    "cp": ("{cp} [deg]", "continuation parameter"),
    "p": ("{cp} [rad]", "continuation parameter, SI"),
    "alpha": ("alpha [rad]", "angle of attack, SI"),
    "q": ("q [rad/s]", "pitch rate, SI"),
    "alpha_deg": ("alpha [deg]", "angle of attack (periodic branches: maximum over the orbit)"),
    "alpha_min_deg": ("alpha_min [deg]", "minimum angle of attack over the orbit"),
    "q_degps": ("q [deg/s]", "pitch rate (periodic branches: maximum over the orbit)"),
    "stable": ("stable [-]", "true where every eigenvalue (Floquet multiplier) is stable"),
    "n_unstable": ("n_unstable [1]", "number of unstable eigenvalues or multipliers"),
    "arclength": ("arclength [1]", "pseudo-arclength along the branch (scaled units of the engine)"),
    "residual": ("residual [SI]", "max-norm of f at the point (state derivatives, SI)"),
    "newton_iterations": ("newton_iterations [1]", "Newton iterations of the corrector"),
    "in_validity": ("in_validity_range [-]", "alpha inside the data's validity window (aircraft.json)"),
    "in_validity_range": ("in_validity_range [-]", "alpha inside the data's validity window (aircraft.json)"),
    "period": ("period [s]", "orbit period"),
    "period_s": ("period [s]", "orbit period (Hopf points: 2 pi / omega)"),
    "amplitude": ("amplitude [1]", "orbit amplitude in the engine's norm (SI states)"),
    "max_alpha": ("alpha_max [rad]", "maximum alpha over the orbit, SI"),
    "min_alpha": ("alpha_min [rad]", "minimum alpha over the orbit, SI"),
    "max_q": ("q_max [rad/s]", "maximum q over the orbit, SI"),
    "min_q": ("q_min [rad/s]", "minimum q over the orbit, SI"),
    "l1": ("l1 [1]", "first Lyapunov coefficient at a Hopf point: negative supercritical, positive subcritical"),
    "type": ("type [-]", "special-point type (LP fold, HB Hopf, LPC periodic fold, PD period doubling, GH)"),
    "branch": ("branch [-]", "branch the point lies on"),
    "model": ("model [-]", "configuration + control law"),
    "config": ("config [-]", "configuration (C0 rigid, C1 baseline, C2 more flexible)"),
    "label": ("label [-]", "label in the figures and tables"),
    "alpha_com_deg": ("alpha_com [deg]", "commanded angle of attack"),
    "delta_sht_deg": ("delta_sht [deg]", "symmetric horizontal-tail deflection"),
    "paper_delta_sht_deg": ("paper_delta_sht [deg]", "paper Table 3 value"),
    "paper_alpha_deg": ("paper_alpha [deg]", "paper Table 3 value"),
    "paper_q_degps": ("paper_q [deg/s]", "paper Table 3 value"),
    "t": ("t [s]", "time"),
    "stiffness": ("stiffness [1]", "factor on the C1 modal frequencies (1: C1, 0.5: C2)"),
    "stiffness_tol": ("stiffness_tol [1]", "location tolerance of the point in the stiffness factor"),
    "collocation_residual": ("collocation_residual [SI]", "max-norm of the orbits' collocation system"),
    "p1": ("alpha_com [rad]", "first parameter of the two-parameter curve, SI"),
    "p2": ("stiffness [1]", "second parameter of the two-parameter curve"),
    "omega": ("omega [rad/s]", "Hopf frequency"),
    "real": ("real [1/s]", "real part of the eigenvalue"),
    "imag": ("imag [rad/s]", "imaginary part of the eigenvalue"),
    "wn": ("wn [rad/s]", "natural frequency"),
    "zeta": ("zeta [1]", "damping ratio"),
    "mode": ("mode [-]", "mode name (MAC-tracked)"),
    "name": ("mode [-]", "mode name"),
    "index": ("index [1]", "point index along the branch"),
    "sp_real": ("sp_real [1/s]", "short-period eigenvalue, real part"),
    "sp_imag": ("sp_imag [rad/s]", "short-period eigenvalue, imaginary part"),
    "sp_wn": ("sp_wn [rad/s]", "short-period natural frequency"),
    "sp_zeta": ("sp_zeta [1]", "short-period damping ratio"),
    "CAP": ("CAP [1/(g s^2)]", "control anticipation parameter wn^2 / (n/alpha)"),
    "level": ("level [1]", "MIL-F-8785C Category A short-period level (4: worse than Level 3)"),
    "elastic3_zeta": ("elastic3_zeta [1]", "damping ratio of elastic mode 3"),
    "max_real_part": ("max_real_part [1/s]", "largest real part of the closed-loop eigenvalues"),
    "alpha_max_deg": ("alpha_max [deg]", "maximum alpha over the last 30 % of the run"),
    "nfev": ("nfev [1]", "right-hand-side evaluations of the integrator"),
    "quantity": ("quantity [-]", "compared quantity"),
    "simulation": ("simulation [as quantity]", "value from the time history"),
    "continuation": ("continuation [as quantity]", "value from the periodic branch"),
    "relative difference": ("relative_difference [1]", "(simulation - continuation) / continuation"),
    "difference_deg": ("difference [deg]", "linear prediction minus continuation"),
    "seconds": ("seconds [s]", "wall-clock time in this run (other load on the machine inflates it)"),
    "task": ("task [-]", "what was timed"),
    "step": ("step [1]", "step of the main job (0: the Fig. 19 ramp in the worker process)"),
    "study": ("study [-]", "what the step computes"),
    "time_constant": ("time_constant [s]", "time constant of a real mode"),
    "period_s_mode": ("period [s]", "period of an oscillatory mode"),
    "|eta|": ("eta_norm [1]", "Euclidean norm of the generalized displacements"),
}

_SUFFIX = [("_degps", "deg/s"), ("_deg", "deg"), ("_radps", "rad/s"), ("_rad", "rad"), ("_s", "s"), ("_db", "dB"),
           ("_g_per_rad", "g/rad"), ("_pct", "%")]


def unit_header(col: str, cp_name: str = "cp") -> tuple[str, str]:
    """Header ``name [unit]`` and description for one column name.

    Parameters
    ----------
    col : str
        Column name as the studies produce it (``alpha_deg``, ``q_degps``, ``eta1``, ...).
    cp_name : str
        Name of the continuation parameter (``delta_sht`` or ``alpha_com``).

    Returns
    -------
    (str, str)
        Header and description.

    Examples
    --------
    >>> unit_header("cp", "alpha_com")[0], unit_header("q_degps")[0], unit_header("eta2_dot")[0]
    ('alpha_com [deg]', 'q [deg/s]', 'eta2_dot [1/s]')
    """
    col = str(col)
    if HEADER_RE.match(col):
        return col, ""
    if col in COLUMNS:
        h, d = COLUMNS[col]
        return h.format(cp=cp_name), d
    m = re.fullmatch(r"(eta\d+)(_dot)?", col)
    if m:
        return (f"{col} [1/s]", f"rate of generalized displacement {m.group(1)}, SI") if m.group(2) else \
            (f"{col} [1]", "generalized displacement (datum-normalised)")
    m = re.fullmatch(r"(max|min)_(.+)", col)
    if m:
        return f"{m.group(2)}_{m.group(1)} [SI]", f"{m.group(1)}imum of state {m.group(2)} over the orbit, SI"
    for suf, unit in _SUFFIX:
        if col.endswith(suf) and len(col) > len(suf):
            return f"{col[:-len(suf)]} [{unit}]", ""
    if col.startswith("K_") or col.startswith("k_"):
        return f"{col} [SI]", "feedback gain (SI units of command per signal)"
    return f"{col} [-]", ""


def _header_for(series, col, cp_name):
    h, d = unit_header(col, cp_name)
    if h.endswith(" [-]") and str(col) not in COLUMNS and pd.api.types.is_numeric_dtype(series) \
            and not pd.api.types.is_bool_dtype(series):
        return h[:-4] + " [SI]", "model state in SI units (rad, rad/s; eta dimensionless)"
    return h, d


def with_units(df: pd.DataFrame, cp_name: str = "cp") -> pd.DataFrame:
    """The table with ``name [unit]`` headers; columns holding arrays or lists are dropped.

    Parameters
    ----------
    df : DataFrame
        A study's table.
    cp_name : str
        Name of the continuation parameter for a ``cp`` column.

    Returns
    -------
    DataFrame
    """
    keep = [c for c in df.columns
            if not (df[c].dtype == object and df[c].map(lambda v: isinstance(v, (list, tuple, np.ndarray))).any())]
    out = df[keep].copy()
    headers = [_header_for(out[c], c, cp_name)[0] for c in keep]
    seen = {}
    for i, h in enumerate(headers):  # "p" and "p1" can map to one header: keep both, distinguishable
        if h in seen:
            headers[i] = h.replace(" [", f"_{seen[h] + 1} [", 1)
        seen[h] = seen.get(h, 0) + 1
    out.columns = headers
    return out


def branch_table(study, keep_window_deg=None) -> pd.DataFrame:
    """Equilibrium points of a study with an ``in_validity`` flag, optionally kept inside an alpha window.

    Parameters
    ----------
    study : BifurcationStudy
        The study.
    keep_window_deg : (float, float), optional
        Keep only points whose alpha lies in this window, deg (default: all points). Points outside
        the data's validity window but inside this one stay, flagged ``in_validity = False``.

    Returns
    -------
    DataFrame
    """
    e = study.equilibrium_points()
    if keep_window_deg is not None:
        lo, hi = keep_window_deg
        e = e[(e["alpha_deg"] >= lo) & (e["alpha_deg"] <= hi)]
    return e.reset_index(drop=True)


class DataProducts:
    """Writes a study's CSV files and keeps their data dictionary.

    Parameters
    ----------
    out_dir : path-like
        Folder of the CSV files.

    Examples
    --------
    >>> import tempfile
    >>> dp = DataProducts(tempfile.mkdtemp())
    >>> _ = dp.write("demo.csv", pd.DataFrame({"alpha_deg": [1.0], "stable": [True]}), "a demo")
    >>> list(dp.dictionary()["column"])
    ['alpha [deg]', 'stable [-]']
    """

    def __init__(self, out_dir):
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.files: list[dict] = []

    def write(self, name: str, df: pd.DataFrame, description: str, cp_name: str = "cp") -> Path:
        """Write ``df`` as CSV with unit headers and record it.

        Parameters
        ----------
        name : str
            File name (inside ``out_dir``).
        df : DataFrame
            The table.
        description : str
            What the file holds (one sentence).
        cp_name : str
            Continuation parameter of a ``cp`` column.

        Returns
        -------
        Path
        """
        t = with_units(df, cp_name)
        descs = {}
        for c in df.columns:
            h, d = _header_for(df[c], c, cp_name)
            descs[h] = d
        self.files.append({"file": name, "description": description, "rows": len(t),
                           "columns": [(h, descs.get(h, "")) for h in t.columns]})
        return write_atomic(self.out / name, csv_text(t))

    def dictionary(self) -> pd.DataFrame:
        """One row per file and column: file, description, column header, column meaning.

        Returns
        -------
        DataFrame
        """
        rows = []
        for f in self.files:
            for h, d in f["columns"]:
                rows.append({"file": f["file"], "column": h, "meaning": d or "see the file's description",
                             "file description": f["description"]})
        return pd.DataFrame(rows, columns=["file", "column", "meaning", "file description"])

    def column_table(self) -> pd.DataFrame:
        """One row per distinct column header and meaning, with the files that have it (report appendix).

        More than four files are summarised as a count and three examples.

        Returns
        -------
        DataFrame
        """
        d = self.dictionary()
        if not len(d):
            return pd.DataFrame(columns=["column", "meaning", "files"])
        def files(f):
            f = list(dict.fromkeys(f))
            # long lists belong to data_dictionary.csv; the appendix names a few and the count
            return ", ".join(f) if len(f) <= 4 else f"{len(f)} files, e.g. {', '.join(f[:3])}"

        g = d.groupby(["column", "meaning"], sort=True)["file"].apply(files)
        return g.reset_index().rename(columns={"file": "files"})

    def file_table(self) -> pd.DataFrame:
        """One row per file: name, rows, description.

        Returns
        -------
        DataFrame
        """
        return pd.DataFrame([{"file": f["file"], "rows": f["rows"], "description": f["description"]}
                             for f in self.files], columns=["file", "rows", "description"])
