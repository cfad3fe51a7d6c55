"""Results of a sweep on disk: one Parquet fragment per finished task, one consolidated table.

Layout of the output folder::

    DIR/sweep.json              the spec (b1ctrl-sweep/1)
    DIR/tasks/<key>.parquet     one row per finished task, written atomically when it completes
    DIR/results.parquet         every task of the sweep, sorted by task index (rewritten at the end)

A task's key is the hash of its inputs (:func:`b1ctrl.sweep.spec.task_key`), so a rerun of the
same sweep finds every finished task by name and recomputes nothing; a killed run loses at most
the tasks that were running (a fragment is renamed into place only once complete).

Schema (Parquet types): ``index, grid_index, sample, seed, n_points, n_hopf, n_fold`` int64
(``sample``/``seed`` null for a grid-only sweep); ``key, model, status`` ("ok" | "failed"),
``message, branch_status, special_points`` (JSON text: list of {type, cp_deg, alpha_deg, l1,
period_s, branch}), ``worker, b1ctrl_version`` string; ``hopf_onset_deg`` (continuation parameter
at the first Hopf point inside the envelope, deg), ``hopf_onset_alpha_deg``, ``hopf_onset_l1``,
``periodic_fold_deg`` (lowest periodic fold, deg), ``margin_stiffness``, ``run_time_s`` (wall clock),
``cpu_time_s`` (CPU time of the worker process) and every
input ``p_<name>`` float64; ``hopf_in_envelope`` bool.
"""
from __future__ import annotations

import io
import json
from pathlib import Path

from b1ctrl.errors import DataError
from b1ctrl.fileio import write_atomic

__all__ = ["ResultStore", "read_results", "record_schema"]

_INT = ("index", "grid_index", "sample", "seed", "n_points", "n_hopf", "n_fold")
_STR = ("key", "model", "status", "message", "branch_status", "special_points", "worker", "b1ctrl_version")
_FLOAT = ("hopf_onset_deg", "hopf_onset_alpha_deg", "hopf_onset_l1", "periodic_fold_deg", "margin_stiffness",
          "run_time_s", "cpu_time_s")
_BOOL = ("hopf_in_envelope",)


def record_schema(parameter_names):
    """The pyarrow schema of a results table.

    Parameters
    ----------
    parameter_names : list of str
        Varied quantities (columns ``p_<name>``).

    Returns
    -------
    pyarrow.Schema
    """
    import pyarrow as pa

    from b1ctrl.sweep.task import RECORD_FIELDS

    types = {**{k: pa.int64() for k in _INT}, **{k: pa.string() for k in _STR},
             **{k: pa.float64() for k in _FLOAT}, **{k: pa.bool_() for k in _BOOL}}
    fields = [pa.field(k, types[k]) for k in RECORD_FIELDS]
    fields += [pa.field(f"p_{n}", pa.float64()) for n in parameter_names]
    return pa.schema(fields)


def _to_bytes(table):
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


class ResultStore:
    """A sweep's output folder (see the module docstring for the layout).

    Parameters
    ----------
    out_dir : path-like
        Folder (created if missing).
    parameter_names : list of str
        Varied quantities of the sweep.
    """

    def __init__(self, out_dir, parameter_names):
        self.dir = Path(out_dir)
        self.parts = self.dir / "tasks"
        self.parts.mkdir(parents=True, exist_ok=True)
        self.schema = record_schema(parameter_names)

    @property
    def results_path(self):
        """``DIR/results.parquet``."""
        return self.dir / "results.parquet"

    def write_spec(self, spec_dict):
        """Write ``DIR/sweep.json`` (atomically)."""
        write_atomic(self.dir / "sweep.json", json.dumps(spec_dict, indent=1) + "\n")

    def done_keys(self):
        """Keys of every task with a result on disk."""
        return {p.name[:-len(".parquet")] for p in self.parts.glob("*.parquet")}

    def write(self, record):
        """Write one finished task's record as ``tasks/<key>.parquet`` (atomic rename)."""
        import pyarrow as pa

        row = {f.name: [record.get(f.name)] for f in self.schema}
        write_atomic(self.parts / f"{record['key']}.parquet", _to_bytes(pa.table(row, schema=self.schema)))

    def collect(self, tasks):
        """The records of ``tasks`` found on disk, one row per task, sorted by the task index.

        Parameters
        ----------
        tasks : list of dict
            The sweep's tasks; their current ``index`` replaces the stored one (the key identifies a
            task, the index only orders it within this sweep).

        Returns
        -------
        pandas.DataFrame
        """
        import pyarrow as pa
        import pyarrow.parquet as pq

        tabs = []
        for t in tasks:
            p = self.parts / f"{t['key']}.parquet"
            if not p.exists():
                continue
            try:
                tab = pq.read_table(p)
            except (OSError, pa.ArrowException) as exc:
                raise DataError(f"{p}: unreadable result fragment ({exc}); delete it to recompute the task") from None
            tab = tab.select([f.name for f in self.schema if f.name in tab.column_names])
            tabs.append(tab.cast(pa.schema([self.schema.field(n) for n in tab.column_names])))
        if not tabs:
            return self.schema.empty_table().to_pandas()
        df = pa.concat_tables(tabs, promote_options="default").to_pandas()
        index = {t["key"]: t["index"] for t in tasks}
        df["index"] = df["key"].map(index).astype("int64")
        return df.sort_values("index", kind="stable").reset_index(drop=True)

    def write_results(self, df):
        """Write the consolidated ``DIR/results.parquet`` (atomic); returns its path."""
        import pyarrow as pa

        tab = pa.Table.from_pandas(df, schema=self.schema, preserve_index=False)
        return write_atomic(self.results_path, _to_bytes(tab))


def read_results(path):
    """Read a ``results.parquet`` into a DataFrame (:class:`DataError` names an unreadable file).

    Parameters
    ----------
    path : path-like
        The Parquet file.

    Returns
    -------
    pandas.DataFrame
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        return pq.read_table(path).to_pandas()
    except FileNotFoundError:
        raise DataError(f"{path}: file not found") from None
    except (OSError, pa.ArrowException) as exc:
        raise DataError(f"{path}: not a readable Parquet file ({exc})") from None

