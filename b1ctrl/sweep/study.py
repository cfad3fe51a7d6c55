"""The uncertainty study of the main job: Hopf onset of C2 + SCAS-C0 when the model is off.

The gains are designed on the nominal C0 (as in the paper); the flown C2 has its rigid
aerodynamics, elastic coefficients, modal frequencies and pitch inertia drawn from the
distributions of :data:`UNCERTAIN` (also ``studies/uncertainty_example.json``, whose full-size
version is a ``b1ctrl sweep`` command in the README).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import pandas as pd

from b1ctrl.sweep.runner import records_frame, run
from b1ctrl.sweep.spec import SweepSpec
from b1ctrl.sweep.summary import add_to_report, summarize

__all__ = ["UNCERTAIN", "uncertainty_study", "uncertainty_job", "uncertainty_chunk_job", "uncertainty_from_records",
           "uncertainty_section"]

#: Uncertain quantities of the study: realistic 1-sigma levels for a wind-tunnel based model
#: (a few % on the static derivatives, 10 % on damping and elastic coupling, 5 % on frequencies).
UNCERTAIN = [
    {"name": "CM_alpha", "target": "rigid:CM_alpha", "kind": "scale",
     "dist": {"type": "normal", "mean": 1.0, "std": 0.05}},
    {"name": "CM_q", "target": "rigid:CM_q", "kind": "scale",
     "dist": {"type": "truncnorm", "mean": 1.0, "std": 0.1, "low": 0.8, "high": 1.2}},
    {"name": "CZ_alpha", "target": "rigid:CZ_alpha", "kind": "scale",
     "dist": {"type": "normal", "mean": 1.0, "std": 0.03}},
    {"name": "CM0_stall", "target": "rigid:CM0", "kind": "offset",
     "dist": {"type": "uniform", "low": -0.004, "high": 0.004}, "alpha_bump_deg": {"center": 15.0, "width": 3.0}},
    {"name": "elastic_M", "target": "elastic:M:*", "kind": "scale",
     "dist": {"type": "normal", "mean": 1.0, "std": 0.1}},
    {"name": "elastic_eta", "target": "elastic:*:alpha", "kind": "scale",
     "dist": {"type": "normal", "mean": 1.0, "std": 0.1}},
    {"name": "frequencies", "target": "modes:frequency", "kind": "scale",
     "dist": {"type": "truncnorm", "mean": 1.0, "std": 0.05, "low": 0.85, "high": 1.15}},
    {"name": "Iyy", "target": "mass:Iyy", "kind": "scale",
     "dist": {"type": "uniform", "low": 0.95, "high": 1.05}},
]


@dataclass
class UncertaintyStudyResult:
    """The main job's uncertainty study.

    Attributes
    ----------
    spec : SweepSpec
        The sweep that was run.
    results : DataFrame
        One row per sample (record columns of :mod:`b1ctrl.sweep.store`).
    summary : dict
        :func:`b1ctrl.sweep.summary.summarize` of the results.
    seconds : float
        Wall-clock time, s.
    """

    spec: SweepSpec
    results: pd.DataFrame
    summary: dict
    seconds: float


def uncertainty_study(report=None, data=None, quick=False, samples=None, seed=1):
    """Monte Carlo sample of C2 + SCAS-C0 equilibrium continuations; a report section with its figures.

    :func:`uncertainty_job`, then :func:`uncertainty_section` when ``report`` is given.

    Parameters
    ----------
    report : b1ctrl.report.Report, optional
        Report to add the section to.
    data : path-like, AircraftData or Fleet, optional
        Data directory (default: the bundled data); loaded data stand for the directory they came from.
    quick : bool
        8 samples instead of 24.
    samples : int, optional
        Number of samples (overrides ``quick``).
    seed : int
        Random seed.

    Returns
    -------
    UncertaintyStudyResult
    """
    res = uncertainty_job(data, quick, samples, seed)
    if report is not None:
        uncertainty_section(report, res)
    return res


def uncertainty_job(data=None, quick=False, samples=None, seed=1):
    """The computation of :func:`uncertainty_study`, without a report (picklable: the main job runs
    it in its worker process).

    Runs in this process (``workers=0``): a few dozen tasks of a fraction of a second are cheaper
    than starting worker processes. Continuation over alpha_com = -10..20 deg with ``ds_max = 0.3``
    (on the samples checked it finds the same Hopf points as the sweep default 0.1, at about 80 % of the cost).

    Parameters
    ----------
    data, quick, samples, seed
        As :func:`uncertainty_study`.

    Returns
    -------
    UncertaintyStudyResult
    """
    spec = _spec(data, quick, samples, seed)
    t0 = time.perf_counter()
    df = run(spec, workers=0)
    secs = time.perf_counter() - t0
    return UncertaintyStudyResult(spec, df, summarize(df, spec), secs)


def _spec(data, quick, samples, seed):
    n = samples if samples is not None else (8 if quick else 24)
    return SweepSpec(config="C2", law="scas-c0", cp="alpha_com", cp_range_deg=(-10.0, 20.0), ds_max=0.3,
                     samples=n, seed=seed, uncertain=UNCERTAIN,
                     data=None if data is None else str(getattr(data, "data_dir", data)))


def uncertainty_chunk_job(data=None, quick=False, chunk=(0, 1), samples=None, seed=1):
    """Every ``chunk[1]``-th task of :func:`uncertainty_job`'s sweep from task ``chunk[0]`` on, run
    in this process (picklable): the main job splits the sweep so that its two processes share it.

    Returns
    -------
    list of dict
        The tasks' records (:func:`b1ctrl.sweep.task.run_task`).
    """
    from b1ctrl.sweep.task import run_task

    k, m = (int(v) for v in chunk)
    return [run_task(t) for t in _spec(data, quick, samples, seed).tasks()[k::m]]


def uncertainty_from_records(records, seconds, data=None, quick=False, samples=None, seed=1):
    """The :class:`UncertaintyStudyResult` of the records of :func:`uncertainty_chunk_job` calls that
    together cover the sweep (rows in task order, as :func:`uncertainty_job` gives them).

    Parameters
    ----------
    records : iterable of dict
    seconds : float
        Wall-clock time of the sweep, s.
    data, quick, samples, seed
        As given to the chunk jobs.
    """
    spec = _spec(data, quick, samples, seed)
    tasks = spec.tasks()
    recs = {r["key"]: r for r in records}
    missing = [t["index"] for t in tasks if t["key"] not in recs]
    if missing:
        raise ValueError(f"uncertainty sweep: no record for tasks {missing}")
    df = records_frame(spec, tasks, recs)
    df.attrs.update(computed=len(tasks), reused=0, failed=int((df["status"] != "ok").sum()), seconds=seconds,
                    workers=len({r["worker"] for r in recs.values()}), task_seconds=seconds)
    return UncertaintyStudyResult(spec, df, summarize(df, spec), seconds)


def uncertainty_section(report, res, position=None):
    """The uncertainty study's report section (setup, distributions, Hopf fraction, sensitivities).

    Parameters
    ----------
    report : b1ctrl.report.Report
        Report to add the section to.
    res : UncertaintyStudyResult
        From :func:`uncertainty_job`.
    position : int, optional
        Insert the section at this index of ``report.sections`` (default: append).
    """
    spec = res.spec
    note = (f"Robustness of the rigid-body design to model uncertainty (issue 13): {spec.samples} Monte Carlo samples "
            f"(seed {spec.seed}) of the flown C2 model, the gains designed on the nominal C0 as in the paper; "
            f"computed in {res.seconds:.1f} s. The full-size study is `b1ctrl sweep --spec "
            "studies/uncertainty_example.json --samples 200 --out DIR` (README, Sweeps).")
    add_to_report(report, res.results, spec, res.summary, title="Uncertainty: Hopf onset of C2 + SCAS-C0 under model "
                                                                  "uncertainty (Monte Carlo sweep)", note=note,
                  position=position)
