"""Run a sweep through ``dask.distributed``: local worker processes or an existing cluster.

Local runs start a ``LocalCluster(processes=True, threads_per_worker=1)`` with the BLAS/OpenMP
thread pools of every worker pinned to one thread (environment set before the worker process
starts, so two workers on two cores do not oversubscribe them with 2 x 2 BLAS threads). A
cluster address (``tcp://HOST:PORT``) or a ``Client`` takes exactly the same path: tasks are
submitted with ``client.submit`` and collected with ``as_completed``, and each result is written
to the store the moment it arrives. Nothing here schedules work; Dask does.
"""
from __future__ import annotations

import contextlib
import logging
import os
import sys
import time
from pathlib import Path

import pandas as pd

from b1ctrl.errors import InputError

__all__ = ["BLAS_ENV", "run"]

#: Environment of local worker processes: one thread per BLAS / OpenMP pool.
BLAS_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "MKL_NUM_THREADS": "1",
            "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1"}


def _as_spec(spec):
    from b1ctrl.sweep.spec import SweepSpec, load_spec

    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, dict):
        return SweepSpec.from_dict(spec)
    if isinstance(spec, (str, Path)):
        return load_spec(spec)
    raise InputError(f"spec must be a SweepSpec, a dict or a spec file path, got {type(spec).__name__}")


@contextlib.contextmanager
def _client(client, scheduler, workers):
    """The ``dask.distributed.Client`` to use (one we start is closed afterwards)."""
    if client is not None:
        yield client
        return
    import dask
    from dask.distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            c = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise InputError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
        try:
            yield c
        finally:
            c.close()
        return
    pre = dict(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    pre.update(BLAS_ENV)
    with dask.config.set({"distributed.nanny.pre-spawn-environ": pre}):
        # no dashboard (its fixed port would clash between concurrent sweeps), no memory manager
        # (tasks are small; pausing a worker under a neighbour's memory load would only stall it)
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               memory_limit=0, silence_logs=logging.ERROR)
        c = Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


def _lost_record(task, exc):
    """Record of a task that produced no result of its own (worker died, task lost by the cluster)."""
    from b1ctrl.sweep.task import RECORD_FIELDS
    from b1ctrl.version import __version__

    rec = {k: None for k in RECORD_FIELDS}
    rec.update(index=task["index"], key=task["key"], grid_index=task["grid_index"], sample=task["sample"],
               seed=task["seed"], status="lost", n_hopf=0, n_fold=0, n_points=0, hopf_in_envelope=False,
               special_points="[]", b1ctrl_version=__version__,
               message=f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''} (no result from the worker)")
    for name, v in task["values"].items():
        rec[f"p_{name}"] = float(v)
    return rec


def records_frame(spec, tasks, records):
    """The results table of a sweep run in memory: one row per task of ``tasks`` that has a record.

    Parameters
    ----------
    spec : SweepSpec
    tasks : list of dict
        Tasks of ``spec.tasks()``, in task order.
    records : dict
        Task key -> record (:func:`b1ctrl.sweep.task.run_task`).

    Returns
    -------
    pandas.DataFrame
        Record columns of :mod:`b1ctrl.sweep.store`, in task order.
    """
    import pyarrow as pa

    from b1ctrl.sweep.store import record_schema

    schema = record_schema(spec.parameter_names)
    rows = [records[t["key"]] for t in tasks if t["key"] in records]
    return pa.Table.from_pylist(rows, schema=schema).to_pandas() if rows else schema.empty_table().to_pandas()


def run(spec, client=None, *, out_dir=None, workers=None, scheduler=None, progress=False):
    """Run every task of a sweep that has no result yet; return all the sweep's task results.

    Parameters
    ----------
    spec : SweepSpec, dict or path-like
        The sweep (a dict or file in the spec format of :mod:`b1ctrl.sweep.spec`).
    client : dask.distributed.Client, optional
        An existing client (of any cluster); then ``workers`` and ``scheduler`` are ignored.
    out_dir : path-like, optional
        Output folder: each result is written there as it completes and a rerun resumes; without
        it results are kept in memory only.
    workers : int, optional
        Local worker processes (default: the number of CPUs, at most the number of tasks to run);
        0 runs the tasks one after the other in this process (no Dask; for embedding and debugging).
    scheduler : str, optional
        Address of a running Dask scheduler, ``tcp://HOST:PORT``.
    progress : bool
        Progress bar with throughput and ETA on stderr (tqdm).

    Returns
    -------
    pandas.DataFrame
        One row per task, sorted by task index (record columns of :mod:`b1ctrl.sweep.store`).
        ``status`` is "ok", "failed" (the task's own failure: stored, not retried) or "lost" (the
        worker died or the cluster lost the task: reported, not stored, retried by a rerun);
        ``df.attrs`` holds ``computed``, ``reused``, ``failed``, ``seconds`` (wall clock of the call),
        ``task_seconds`` (from the workers being ready to the last result: without cluster start-up)
        and ``workers``.

    Notes
    -----
    Local workers are started with ``spawn``, which re-imports the calling script: call ``run``
    with ``workers >= 1`` from under ``if __name__ == "__main__":``.
    """
    from tqdm import tqdm

    from b1ctrl.sweep.store import ResultStore, record_schema
    from b1ctrl.sweep.task import run_task

    spec = _as_spec(spec)
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise InputError(f"workers must be a non-negative integer, got {workers!r}")
    if scheduler is not None and workers:
        raise InputError("give either local workers or a scheduler address, not both")
    t0 = time.perf_counter()
    tasks = spec.tasks()
    store = ResultStore(out_dir, spec.parameter_names) if out_dir is not None else None
    records = {}
    if store is not None:
        store.write_spec(spec.to_dict())
        done = store.done_keys()
    else:
        done = set()
    todo = [t for t in tasks if t["key"] not in done]
    n_reused = len(tasks) - len(todo)
    bar = tqdm(total=len(tasks), initial=n_reused, unit="task", desc="sweep", file=sys.stderr,
               disable=not progress, smoothing=0.1, dynamic_ncols=True)
    n_failed = 0

    def finish(rec):
        nonlocal n_failed
        # a lost task is not a result of the task: it is reported but not stored, so a rerun retries it
        if store is not None and rec["status"] != "lost":
            store.write(rec)
        else:
            records[rec["key"]] = rec
        n_failed += rec["status"] != "ok"
        bar.update(1)
        if n_failed:
            bar.set_postfix(failed=n_failed)

    n_workers = 0
    t_ready = t_last = None
    try:
        if todo and workers == 0 and client is None and scheduler is None:
            t_ready = time.perf_counter()
            for t in todo:
                finish(run_task(t))
            t_last = time.perf_counter()
        elif todo:
            from dask.distributed import as_completed

            local = workers if workers is not None else max(1, min(os.cpu_count() or 1, len(todo)))
            with _client(client, scheduler, local) as c:
                n_workers = len(c.scheduler_info().get("workers", {}))
                t_ready = time.perf_counter()
                by_key = {f"b1ctrl-sweep-{t['key']}": t for t in todo}
                futs = [c.submit(run_task, t, key=k, pure=False) for k, t in by_key.items()]
                for fut in as_completed(futs):
                    t = by_key[fut.key]
                    try:
                        rec = fut.result()
                    except Exception as exc:  # noqa: BLE001 - the worker died, the cluster lost the task, ...
                        rec = _lost_record(t, exc)
                    fut.release()
                    finish(rec)
                t_last = time.perf_counter()
    finally:
        bar.close()
    if store is not None:
        df = store.collect(tasks)
        if records:
            import pyarrow as pa

            lost = pa.Table.from_pylist(list(records.values()),
                                        schema=record_schema(spec.parameter_names)).to_pandas()
            df = pd.concat([df, lost], ignore_index=True).sort_values("index", kind="stable").reset_index(drop=True)
        store.write_results(df)
    else:
        df = records_frame(spec, tasks, records)
    df.attrs.update(computed=len(todo), reused=n_reused, failed=int((df["status"] != "ok").sum()),
                    seconds=time.perf_counter() - t0, workers=n_workers,
                    task_seconds=(t_last - t_ready) if t_ready is not None and t_last is not None else 0.0)
    return df

