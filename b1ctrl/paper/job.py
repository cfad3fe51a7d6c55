"""The main job, ``b1ctrl paper``: every study on the bundled data, HTML + PDF reports and CSVs."""
from __future__ import annotations

import collections
import sys
import threading
import time
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pandas as pd

from b1ctrl.aircraft import Fleet
from b1ctrl.analysis.crosscheck import NOT_PREDICTED
from b1ctrl.paper.findings import efficiency_comparison, findings, paper_vs_workbench
from b1ctrl.paper.results import PaperResults
from b1ctrl.report import Report
from b1ctrl.report.formatting import fmt_number

__all__ = ["run_paper"]


class Progress:
    """Terminal progress lines with elapsed time (stderr, so stdout stays clean)."""

    def __init__(self, total):
        self.total = total
        self.k = 0
        self.t0 = time.perf_counter()
        self.marks = []  # (label, wall at start, main-process CPU at start)

    def step(self, what):
        self.k += 1
        now = time.perf_counter()
        self.marks.append((what, now, time.process_time()))
        sys.stderr.write(f"[{self.k}/{self.total}] {now - self.t0:6.1f} s  {what}\n")
        sys.stderr.flush()

    def table(self):
        """Wall and main-process CPU seconds of every step so far (the last one up to now)."""
        ends = self.marks[1:] + [("", time.perf_counter(), time.process_time())]
        return pd.DataFrame([{"step": k + 1, "study": m[0], "wall_s": e[1] - m[1], "main_cpu_s": e[2] - m[2]}
                             for k, (m, e) in enumerate(zip(self.marks, ends))])


def _findings(rep, r):
    """Executive summary: every sentence computed from its source (:mod:`b1ctrl.paper.findings`)."""
    fs = findings(r)
    rep.section("Findings: where the designs degrade and why", position=0)
    rep.bullets([f.sentence for f in fs])
    return fs


def _crosscheck_section(rep, r):
    """The linear-prediction cross-check section; returns its table."""
    rep.section("Linear prediction vs continuation (cross-check)")
    cross = pd.concat([r.rigid.crosscheck, r.flex.crosscheck, r.scas_c0.crosscheck], ignore_index=True)
    cross = cross.drop_duplicates(subset=["model", "type", "continuation_cp", "linear_cp"], ignore_index=True)
    steps = ", ".join(f"{m} {fmt_number(g, 2)} deg" for m, g in cross.groupby("model", sort=False)["grid_step"].first().items())
    rep.text("A classical linear analysis: trims on a grid (open loop: alpha; closed loop: alpha_com), each linearized "
             "into a StateSpace model; a fold is predicted where a real eigenvalue crosses zero and a Hopf point where "
             "a complex pair crosses the imaginary axis, located by linear interpolation between grid points. These "
             "trims and eigenvalues do not come from the continuation. Grid step: " + steps + ". The continuation's "
             "refined point, the linear prediction and their difference (deg) are listed per point (open loop in "
             "delta_sht, closed loop in alpha_com). Linear analysis does not predict: "
             + "; ".join(NOT_PREDICTED) + "; the last column gives what the nonlinear analysis adds.")
    rep.table(cross, "Cross-check: linear prediction on a trim grid vs continuation (deg)")
    return cross


def _efficiency_section(rep, r):
    """The efficiency benchmark's section (continuation against simulation)."""
    rep.section("Efficiency: continuation vs simulation (Sec. V.C, Conclusions)")
    eff_tab, eff_f = efficiency_comparison(r)
    sim = r.efficiency
    rep.text("The same three facts about C2+SCAS-C0 established twice, both timed in this run (wall clock: "
             "the simulations in the worker process, the continuation in the main process, side by side). Simulation: a scan of constant-alpha_com "
             "responses from the trim plus a " + fmt_number(SIM_PERTURB_DEG, 1) + "-deg alpha perturbation until one "
             "grows, then bisection on growth or decay of the envelope to a bracket of " + fmt_number(sim.tol_deg, 2)
             + " deg, the integrator tolerance chosen as the loosest of a ladder whose growth rate agrees with the next "
             "tighter to 5 %, the final bracket re-decided at twice the horizon and ten times tighter rtol; criticality "
             "from the settled amplitudes at two distances outside and a start 1.5 times the cycle inside; bistability "
             "from the settled cycle started below the onset. Continuation: the C2+SCAS-C0 run of the SCAS-C0 study "
             "(equilibria with Hopf detection, l1, periodic branch with fold and period-doubling detection). "
             + eff_f.sentence)
    rep.table(eff_tab, "What each procedure found, and its cost")
    rep.table(sim.runs, "Every simulation of the benchmark")


#: Initial alpha perturbation of the benchmark's onset simulations, deg.
SIM_PERTURB_DEG = 0.2


def efficiency_job(data, schedule=None, quick=False):
    """The simulation side of the efficiency benchmark as a self-contained job (picklable: it runs in
    the worker process, while the main process runs the studies). Without ``schedule`` the SCAS-C0
    schedule is designed here as the SCAS-C0 study designs it."""
    from b1ctrl.aircraft import as_fleet
    from b1ctrl.paper.augmented import scas_c0_schedule
    from b1ctrl.runtime import limit_blas_threads

    limit_blas_threads(1)
    fleet = as_fleet(data)
    return _simulation_benchmark(fleet, scas_c0_schedule(fleet, quick) if schedule is None else schedule, quick)


def _simulation_benchmark(fleet, schedule, quick):
    """The simulation side of the efficiency benchmark on C2+SCAS-C0 (quick: coarser bracket, shorter runs)."""
    from b1ctrl.analysis.efficiency import simulation_onset_study
    from b1ctrl.laws import closed_loop

    cl = closed_loop(fleet["C2"], "scas-c0", schedule=schedule)
    lo, hi = fleet.alpha_valid_deg
    if quick:
        return simulation_onset_study(cl, scan_deg=np.arange(lo + 22.5, hi + 1e-9, 2.5), tol_deg=0.1, t_end_s=40.0,
                                      settle_s=150.0, perturb_deg=SIM_PERTURB_DEG, rtol_ladder=(1e-5, 1e-6, 1e-7))
    # the user does not know where the onset is: scan the whole envelope
    return simulation_onset_study(cl, scan_deg=np.arange(lo, hi + 1e-9, 2.5), tol_deg=0.02, t_end_s=60.0,
                                  settle_s=200.0, perturb_deg=SIM_PERTURB_DEG)


#: The schedules :func:`schedules_job` designed in this process, for the worker's later jobs (the
#: pool lives for one ``run_paper`` call): (str(data), quick) -> {law: (GainSchedule, seconds)}.
_DESIGNED = {}


def schedules_job(data, quick=False):
    """The SCAS-C0 and SCAS-C1 schedules designed as the SCAS studies design them, as a job (the
    worker's first): ``{law: (GainSchedule, design seconds)}``, also kept for this process's later
    jobs, so that the ramp, the law comparison, the efficiency simulations and the fold-back curve
    do not design them again, and the main process takes them from the result."""
    from b1ctrl.aircraft import as_fleet
    from b1ctrl.paper.augmented import STUDY_SCHEDULES
    from b1ctrl.runtime import limit_blas_threads

    limit_blas_threads(1)
    fleet = as_fleet(data)
    out = {}
    for law, design in STUDY_SCHEDULES.items():
        t0 = time.perf_counter()
        out[law] = (design(fleet, quick), time.perf_counter() - t0)
    _DESIGNED[(str(data), bool(quick))] = out
    return out


def _designed(data, quick, law):
    """The ``law`` schedule :func:`schedules_job` (or, for the comparison's other laws, the
    comparison job) designed in this process; designed now if not."""
    got = _DESIGNED.get((str(data), bool(quick)))
    if got is None:
        got = schedules_job(data, quick)
    if law not in got:
        from b1ctrl.paper.control_laws_comparison import law_schedules

        t0 = time.perf_counter()
        got[law] = (law_schedules(data, laws=(law,))[law], time.perf_counter() - t0)
    return got[law][0]


def _ramp_in_worker(data, quick):
    from b1ctrl.paper.augmented import ramp_job

    return ramp_job(data, quick, schedule=_designed(data, quick, "scas-c0"))


def _laws_in_worker(data, quick):
    """The law comparison without any flexibility margin (each is a job of its own: :func:`_flexibility`);
    the schedules it designs stay in this process for those jobs."""
    from b1ctrl.paper.augmented import STUDY_SCHEDULES
    from b1ctrl.paper.control_laws_comparison import LAW_NAMES, control_laws_job

    res = control_laws_job(data, quick, schedules={law: _designed(data, quick, law) for law in STUDY_SCHEDULES},
                           pending=LAW_NAMES)
    got = _DESIGNED.setdefault((str(data), bool(quick)), {})
    for law, sched in res.schedules.items():
        got.setdefault(law, (sched, res.seconds.get("schedules", 0.0)))
    return res


def _flexibility(data, quick, law, schedule=None):
    """One law's flexibility margin (:func:`flexibility_job`), with this process's schedule by default."""
    from b1ctrl.paper.control_laws_comparison import flexibility_job

    return flexibility_job(data, quick, law, schedule=_designed(data, quick, law) if schedule is None else schedule)


def _efficiency_in_worker(data, quick):
    return efficiency_job(data, _designed(data, quick, "scas-c0"), quick)


def _fold_back_in_worker(data, quick, periodic, hopf_deg):
    from b1ctrl.paper.augmented import fold_back_job

    return fold_back_job(data, quick, periodic, hopf_deg, schedule=_designed(data, quick, "scas-c0"))


#: The uncertainty sweep's tasks are queued for the worker in this many chunks (a task: about 0.2 s).
UNCERTAINTY_CHUNKS = 8


class _Job:
    """A job ``fn(*args)`` for the worker process; ``future`` holds its result wherever it ran
    (``here``: the main process ran it instead, :meth:`WorkerQueue.steal`)."""

    def __init__(self, kind, arg, fn, args):
        self.kind, self.arg, self.fn, self.args = kind, arg, fn, args
        self.future = Future()
        self.here = False

    def result(self):
        return self.future.result()


class WorkerQueue:
    """The worker process's jobs, handed to it one at a time by a feeder thread.

    ``concurrent.futures`` hands a process pool its next job before the running one ends, and a job
    handed over can no longer be cancelled; here the job the worker runs next is chosen when it is
    free, so that a job pushed at position 0 (the fold-back curve, once step 3 has given its start)
    overtakes every waiting job, and the main process can take any waiting job back (:meth:`steal`).
    """

    def __init__(self, pool):
        self._pool = pool
        # the pool forks its worker at its first job: from this thread, before the feeder exists (a
        # fork from the feeder thread copies locks other threads hold, e.g. an import lock the
        # main thread holds at that moment, into a worker that then waits on them forever)
        pool.submit(int).result()
        self._cv = threading.Condition()
        self._pending = collections.deque()
        self._closed = False
        self.jobs = []
        self._thread = threading.Thread(target=self._feed, name="b1ctrl-worker-feed", daemon=True)
        self._thread.start()

    def push(self, fn, *args, kind="", arg=None, position=None, before=None):
        """Queue ``fn(*args)`` for the worker: last, ``position``-th of the waiting jobs (0: next), or
        ahead of the first waiting job of kind ``before``; returns its :class:`_Job`. ``kind`` and
        ``arg`` say what it is (:meth:`steal`)."""
        job = _Job(kind, arg, fn, args)
        with self._cv:
            if before is not None:
                position = next((i for i, j in enumerate(self._pending) if j.kind == before), None)
            if position is None:
                self._pending.append(job)
            else:
                self._pending.insert(min(int(position), len(self._pending)), job)
            self.jobs.append(job)
            self._cv.notify()
        return job

    def _feed(self):
        while True:
            with self._cv:
                while not self._pending and not self._closed:
                    self._cv.wait()
                if not self._pending:
                    return
                job = self._pending.popleft()
            try:
                res = self._pool.submit(job.fn, *job.args).result()
            except BaseException as exc:  # noqa: BLE001 - handed to whoever waits for the job
                job.future.set_exception(exc)
            else:
                job.future.set_result(res)

    def steal(self, run_here, kinds, keep_going=lambda: True):
        """Run waiting jobs of ``kinds`` in this process, the last queued first, while ``keep_going()``."""
        while keep_going():
            with self._cv:
                job = next((j for j in reversed(self._pending) if j.kind in kinds), None)
                if job is None:
                    return
                self._pending.remove(job)
            job.here = True
            try:
                job.future.set_result(run_here(job))
            except Exception as exc:  # noqa: BLE001 - raised where the result is read
                job.future.set_exception(exc)

    def close(self):
        """Let the feeder finish the queued jobs and end."""
        with self._cv:
            self._closed = True
            self._cv.notify()
        self._thread.join()


def _where(jobs, kind):
    """Where the ``kind`` jobs ran: "n in the worker process, m in the main process"."""
    here = sum(j.here for j in jobs if j.kind == kind)
    return f"{sum(j.kind == kind for j in jobs) - here} in the worker process, {here} in the main process"


def _timed(fn, *args):
    """``(fn(*args), wall seconds)`` (for the worker's jobs)."""
    t0 = time.perf_counter()
    return fn(*args), time.perf_counter() - t0


def _preload_shared():
    """Import and load, before the worker process is forked, what both processes use, so that the
    worker inherits it instead of paying it again: python-control (1.5-1.9 s of CPU to import on the
    2-core benchmark machine) and the continuation engine's compiled kernels (numba's start-up and
    cache loads, 0.7-1.0 s). The main process needs both in its first steps anyway."""
    import control  # noqa: F401

    from b1ctrl.continuation import _kernels

    _kernels.warm_up()


def run_paper(out_dir="reports", quick=False, data=None):
    """Run the studies and write ``b1ctrl_report.html``, ``b1ctrl_report.pdf`` and CSV data to out_dir.

    Parameters
    ----------
    out_dir : path-like
        Output folder.
    quick : bool
        Coarser grids and shorter runs (tests, smoke runs).
    data : path-like, optional
        Data directory (default: the bundled B-1-like data).
    """
    from b1ctrl.fileio import write_atomic
    from b1ctrl.paper.augmented import scas_c0_study, scas_c1_study, time_history_study
    from b1ctrl.paper.unaugmented import flexible_study, rigid_study
    from b1ctrl.version import __version__

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    from b1ctrl.paper.products import write_all
    from b1ctrl.report.dataproducts import DataProducts
    from b1ctrl.report.document import data_provenance

    rep = Report("b1ctrl: flexible B-1-like aircraft, bifurcation and control-law study",
                 f"b1ctrl {__version__}; representative data (README: published vs representative)")
    from concurrent.futures import ProcessPoolExecutor

    from b1ctrl.paper.augmented import (
        flexibility_margin_study,
        softer_c2_study,
    )

    fleet = Fleet(data)  # the data directory is read and validated once for every study
    rep.provenance = f"b1ctrl {__version__}; {data_provenance(fleet)}"
    prog = Progress(10)
    r = PaperResults()
    # the 46,700 s Fig. 19 ramp is the longest single task: run it on the second core meanwhile
    from b1ctrl.runtime import limit_blas_threads

    from b1ctrl.paper.control_laws_comparison import LAW_NAMES, merge_flexibility, merge_known, report_comparison

    # the worker process takes, in order, the SCAS-C0 and SCAS-C1 schedules (which its later jobs
    # reuse, and the SCAS studies take from its result), the Fig. 19 ramp (46,700 s of flight), the
    # control-law comparison without the flexibility margins, and the simulation side of the
    # efficiency benchmark; then jobs only the report needs, which the fold-back curve overtakes once
    # step 3 has given its start and which the main process takes back from the end of the queue
    # where it would otherwise wait for the worker (WorkerQueue): the comparison's flexibility margins
    # (SCAS-C0's is the margin study's) and the uncertainty sweep
    _preload_shared()
    pool = ProcessPoolExecutor(max_workers=1, initializer=limit_blas_threads)
    wq = WorkerQueue(pool)
    sched_future = wq.push(schedules_job, data, quick).future
    ramp_future = wq.push(_ramp_in_worker, data, quick).future
    laws_future = wq.push(_timed, _laws_in_worker, data, quick).future
    eff_future = wq.push(_efficiency_in_worker, data, quick).future
    # the flexibility margins cheapest first (SCAS-C2, SCAS-RB: about 3 s; SCAS-C1, with its Hopf curve:
    # about 9 s): the worker takes them from the front, the main process from the back
    flex_laws = [law for law in LAW_NAMES if law != "scas-c0"]
    for law in ("scas-c2", "scas-rb", "scas-c1"):
        wq.push(_timed, _flexibility, data, quick, law, kind="flexibility", arg=law)
    prog.step("unaugmented C0 (Table 3, Figs. 6-7); Fig. 19 ramp, control-law comparison and efficiency "
              "simulations started in a worker process")
    r.rigid = rigid_study(rep, data=fleet)
    prog.step("unaugmented C1/C2 (Figs. 8-11)")
    r.flex = flexible_study(rep, data=fleet)
    prog.step("SCAS-C0 on C0/C1/C2, periodic orbits, PD switching (Figs. 13-16, Table 5)")
    designed = sched_future.result()
    r.scas_c0 = scas_c0_study(rep, data=fleet, quick=quick, designed=designed["scas-c0"])
    # the fold-back LPC curve in (alpha_com, stiffness) starts from the C2 study's LCO branch: the
    # worker runs it once its queue (ramp, comparison, efficiency) is done
    from b1ctrl.paper.augmented import _first_hopf, fold_back_section

    st2 = r.scas_c0.studies["C2"]
    fb_future = wq.push(_timed, _fold_back_in_worker, data, quick, st2.periodic[:1], _first_hopf(st2),
                        position=0).future
    # the uncertainty sweep in chunks right behind it, ahead of the flexibility margins still waiting:
    # the main process wants the sweep only when the report is put together, and where it would
    # otherwise wait for the worker it takes the large jobs from the end of the queue first, which
    # leaves the worker the small ones to finish on (WorkerQueue.steal)
    from b1ctrl.sweep.study import uncertainty_chunk_job, uncertainty_from_records, uncertainty_section

    for k in range(UNCERTAINTY_CHUNKS):
        wq.push(_timed, uncertainty_chunk_job, data, quick, (k, UNCERTAINTY_CHUNKS), kind="uncertainty", arg=k,
                before="flexibility")

    def run_here(job):
        if job.kind == "flexibility":   # the schedules of SCAS-C2 and SCAS-RB come from the comparison
            sched = laws_future.result()[0].schedules[job.arg]
            return _timed(_flexibility, data, quick, job.arg, sched)
        return _timed(uncertainty_chunk_job, data, quick, (job.arg, UNCERTAINTY_CHUNKS))
    prog.step("flexibility margin: two-parameter Hopf curve in (alpha_com, stiffness)")
    r.margin = flexibility_margin_study(rep, data=fleet, c2=r.scas_c0, fold_back=False)
    prog.step("Table 5 structure near the generalised-Hopf point of the stiffness family")
    r.softer = softer_c2_study(rep, data=fleet, c2=r.scas_c0, margin=r.margin,
                                  t_end=150.0 if quick else 300.0)
    unc_position = len(rep.sections)  # its section goes here, once it is computed
    prog.step("SCAS-C1 on C1/C2 (Figs. 21-22, handling qualities)")
    r.scas_c1 = scas_c1_study(rep, data=fleet, quick=quick, designed=designed["scas-c1"])
    # the studies that need nothing more from the worker come first (the Fig. 19 ramp and the
    # efficiency simulations are done by now): the comparison's and the fold-back curve's sections
    # are put in their place when they arrive
    laws_position = len(rep.sections)
    prog.step("time histories, cross-checks, efficiency (the Fig. 19 ramp and the efficiency simulations from "
              "the worker process)")
    ramp_result = ramp_future.result()
    r.th = time_history_study(rep, data=fleet, c2=r.scas_c0, quick=quick, ramp_result=ramp_result)
    cross = _crosscheck_section(rep, r)
    r.efficiency = eff_future.result()
    _efficiency_section(rep, r)
    prog.step("control laws compared: SCAS-C0/C1/C2/RB margins, handling qualities, flexibility margin "
              "(the comparison and the fold-back curve from the worker process)")
    m0 = r.margin
    # queued jobs instead of waiting for the comparison, its flexibility margins and the fold-back curve
    needed = [laws_future, fb_future] + [j.future for j in wq.jobs if j.kind == "flexibility"]
    wq.steal(run_here, ("flexibility", "uncertainty"), lambda: not all(f.done() for f in needed))
    r.laws, laws_s = laws_future.result()
    flex_s = 0.0
    for job in wq.jobs:
        if job.kind == "flexibility":
            fm, sec = job.result()
            merge_flexibility(r.laws, job.arg, fm)
            flex_s += sec
    merge_known(r.laws, {"scas-c0": {"k_margin": m0.margin_k, "curve": m0.curve, "status": m0.status,
                                     "seconds": m0.seconds}})
    report_comparison(rep, r.laws, position=laws_position)
    (r.margin.fold_back, r.margin.fold_back_status), fb_s = fb_future.result()
    fold_back_section(rep, r.margin, fleet, position=laws_position + 1)
    prog.step("findings, tables (the rest of the uncertainty sweep shared with the worker process)")
    wq.steal(run_here, ("uncertainty",))     # the rest of the sweep, shared with the worker
    unc_jobs = [j for j in wq.jobs if j.kind == "uncertainty"]
    unc_parts = [j.result() for j in unc_jobs]
    unc_s = sum(sec for _, sec in unc_parts)
    r.uncertainty = uncertainty_from_records([rec for recs, _ in unc_parts for rec in recs], unc_s, data, quick)
    wq.close()
    pool.shutdown()
    uncertainty_section(rep, r.uncertainty, position=unc_position)
    r.findings = _findings(rep, r)
    rep.section("Paper vs workbench")
    rep.text("Every number of Tables 3-5 beside the workbench's, with a reason in every row; 'calibration target' marks "
             "the paper values the shipped data were fitted to (agreement there is by construction). The bundled data "
             "are representative (the NASA B-1 tables are not public).")
    pvw = paper_vs_workbench(r)
    rep.table(pvw, "Paper vs workbench")
    # CSV outputs
    r.scas_c0.schedule.to_csv(out / "schedule_scas_c0.csv")
    r.scas_c1.schedule.to_csv(out / "schedule_scas_c1.csv")
    # every study's tables with unit headers, listed in the data dictionary (appendix)
    dp = DataProducts(out)
    write_all(dp, r, fleet)
    dp.write("crosscheck.csv", cross, "linear prediction vs continuation for every equilibrium special point")
    dp.write("paper_vs_workbench.csv", pvw, "every number of Tables 3-5 beside the workbench's")
    for name, what in (("margins", "single-loop and disk margins of every law and configuration along alpha_com"),
                       ("hq", "short-period handling qualities (MIL-F-8785C) of every law and configuration"),
                       ("flexibility", "flexibility margin of every law (lowest stiffness factor free of Hopf points)")):
        dp.write(f"control_laws_{name}.csv", getattr(r.laws, name), what, cp_name="alpha_com")
    dp.write("findings.csv", pd.DataFrame([{"key": f.key, "holds": f.holds, "sentence": f.sentence, "source": f.source}
                                           for f in r.findings]), "the report's findings with the source of each")
    dp.write("uncertainty_samples.csv", r.uncertainty.results, "Monte Carlo samples of the uncertainty study, one row per task")
    ramp_df = ramp_result[0]
    run_time = prog.table()
    run_time = pd.concat([run_time, pd.DataFrame([
        {"step": 0, "study": "SCAS-C0 and SCAS-C1 gain schedules (worker process, first: the SCAS studies and the "
                             "worker's later jobs take them from it)",
         "wall_s": float(sum(sec for _, sec in designed.values())), "main_cpu_s": float("nan")},
        {"step": 0, "study": "Fig. 19 ramp (worker process, in parallel with steps 1-9)",
         "wall_s": float(ramp_result[1]), "main_cpu_s": float("nan")},
        {"step": 0, "study": "control laws compared, without the flexibility margins (worker process, "
                             "after the ramp)", "wall_s": float(laws_s), "main_cpu_s": float("nan")},
        {"step": 0, "study": "flexibility margins of " + ", ".join(v.upper() for v in flex_laws)
                             + f" for the comparison ({_where(wq.jobs, 'flexibility')}; seconds summed)",
         "wall_s": float(flex_s), "main_cpu_s": float("nan")},
        {"step": 0, "study": "efficiency benchmark: Hopf onset, criticality and bistability of C2+SCAS-C0 by "
                             "simulation (worker process, after the comparison)",
         "wall_s": float(r.efficiency.seconds), "main_cpu_s": float("nan")},
        {"step": 0, "study": "fold-back periodic fold of C2+SCAS-C0 in (alpha_com, stiffness) (worker process, "
                             "from the end of step 3)", "wall_s": float(fb_s), "main_cpu_s": float("nan")},
        {"step": 0, "study": "uncertainty sweep: Hopf onset of C2+SCAS-C0 under model uncertainty, Monte Carlo "
                             f"({UNCERTAINTY_CHUNKS} chunks: {_where(wq.jobs, 'uncertainty')}; seconds summed)",
         "wall_s": float(unc_s),
         "main_cpu_s": float("nan")}])],
        ignore_index=True)
    run_time["worker_cpu_s"] = float("nan")
    run_time.loc[run_time["study"].str.startswith("Fig. 19 ramp"), "worker_cpu_s"] = float(
        ramp_df.attrs.get("cpu_s", float("nan")))
    rep.section("Appendix: run time")
    rep.text("Wall-clock and CPU seconds of every step of this run up to this table (writing the reports follows; "
             "the report's subtitle gives the total). The SCAS-C0 and SCAS-C1 gain schedules, the Fig. 19 ramp, the control-law comparison (without its flexibility "
             "margins), the simulations of the efficiency benchmark, the fold-back LPC curve, the flexibility margins of SCAS-C1, SCAS-C2 and SCAS-RB and the uncertainty "
             "sweep (in chunks) are queued for a worker process on the second core while the main process works through the studies; where the main process would "
             "otherwise wait for the worker it runs queued margins and sweep chunks itself, and the rows above say where each ran. The "
             "job's length is the longer of the two processes' shares.")
    rep.table(run_time, "Where the time went")
    dp.write("run_time.csv", run_time, "wall and CPU seconds of every step of this run")
    rep.section("Appendix: data dictionary")
    rep.text("Every CSV file this job wrote beside the report with unit headers, and every column. Headers are "
             "'name [unit]': [1] a dimensionless number, [-] a word or a flag, [SI] a model state in SI units. Branch "
             "files carry in_validity_range [-], false where alpha lies outside the data's validity window (the model "
             "extrapolates there). The gain schedules have their own format "
             "(docs/control_laws.md).")
    rep.table(dp.file_table(), "CSV files")
    rep.table(dp.column_table(), "Columns of every CSV file (data_dictionary.csv lists them file by file)")
    ddict = dp.dictionary()
    write_atomic(out / "data_dictionary.csv", ddict.rename(columns=lambda c: f"{c} [-]").to_csv(index=False))
    prog.step("writing reports")
    total = time.perf_counter() - t_start
    rep.subtitle += f"; generated in {total:.0f} s"
    rep.write_html(out / "b1ctrl_report.html")
    n = rep.write_pdf(out / "b1ctrl_report.pdf")
    sys.stderr.write(f"wrote {out / 'b1ctrl_report.html'}, {out / 'b1ctrl_report.pdf'} ({n} pages) in "
                     f"{time.perf_counter() - t_start:.0f} s\n")
    r.pages = n
    r.seconds = total
    r.report = rep
    return r
