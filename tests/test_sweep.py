"""Sweeps (issue 13): spec and sampling, perturbations, failure records, worker-count independence, resume."""
from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import b1ctrl
from b1ctrl import sweep
from b1ctrl.errors import InputError

ROOT = Path(__file__).resolve().parent.parent
#: columns that legitimately differ between runs (who computed a task, and how long it took)
VOLATILE = ["run_time_s", "cpu_time_s", "worker"]


def _spec(n_stiff=4, samples=5, window=(12.0, 19.0)):
    """A stiffness x uncertainty sweep whose tasks cost ~0.1-0.2 s each (equilibria on a short window)."""
    return sweep.SweepSpec(
        config="C2", law="scas-c0", cp_range_deg=window, samples=samples, seed=7,
        vary=[sweep.GridAxis("stiffness", 0.55, 0.95, n_stiff, "stiffness")],   # across the margin (0.891)
        uncertain=[
            {"name": "CM_alpha", "target": "rigid:CM_alpha", "kind": "scale",
             "dist": {"type": "normal", "mean": 1.0, "std": 0.05}},
            {"name": "freq", "target": "modes:frequency", "kind": "scale",
             "dist": {"type": "truncnorm", "mean": 1.0, "std": 0.05, "low": 0.9, "high": 1.1}},
            {"name": "CM0_bump", "target": "rigid:CM0", "kind": "offset",
             "dist": {"type": "uniform", "low": -0.003, "high": 0.003}, "alpha_bump_deg": {"center": 15, "width": 3}},
        ])


def _stable(df):
    return df.drop(columns=VOLATILE).reset_index(drop=True)


# ---- spec and sampling ----------------------------------------------------------------------------
def test_tasks_are_reproducible_unique_and_keyed_by_content():
    a, b = _spec().tasks(), _spec().tasks()
    assert len(a) == 20
    assert [t["key"] for t in a] == [t["key"] for t in b]           # same seed, same sample, same keys
    assert len({t["key"] for t in a}) == 20
    c = sweep.SweepSpec(**{**_spec().__dict__, "seed": 8}).tasks()
    assert {t["key"] for t in c}.isdisjoint({t["key"] for t in a})   # another seed: other samples
    t = dict(a[3])
    t["index"] = 99                                                   # the index orders, it does not identify
    assert sweep.task_key(t) == a[3]["key"]
    freq = np.array([t["values"]["freq"] for t in a])
    assert freq.min() >= 0.9 and freq.max() <= 1.1                    # truncated normal stays in its bounds
    stiff = sorted({t["values"]["stiffness"] for t in a})
    assert stiff == pytest.approx(np.linspace(0.55, 0.95, 4))


def test_spec_round_trip_and_bad_specs(tmp_path):
    s = _spec()
    p = tmp_path / "s.json"
    p.write_text(json.dumps(s.to_dict()))
    assert [t["key"] for t in sweep.load_spec(p).tasks()] == [t["key"] for t in s.tasks()]
    bad = [
        ({"uncertain": [{"name": "x", "target": "rigid:CM_beta", "dist": {"type": "normal", "mean": 1, "std": 1}}],
          "samples": 2}, "unknown rigid column"),
        ({"uncertain": [{"name": "x", "target": "elastic:Z:alpha", "dist": {"type": "normal", "mean": 1, "std": 1}}],
          "samples": 2}, "rows Z and M"),
        ({"uncertain": [{"name": "x", "target": "mass:M", "dist": {"type": "normal", "mean": 1, "std": -1}}],
          "samples": 2}, "std must be positive"),
        ({"uncertain": [{"name": "x", "target": "mass:M", "dist": {"type": "normal", "mean": 1, "std": 1}}]},
         "samples is 0"),
        ({"colour": "red"}, "unknown key"),
        ({"cp_range_deg": [20, 10]}, "must be below"),
    ]
    for d, msg in bad:
        with pytest.raises(InputError, match=msg):
            sweep.SweepSpec.from_dict(d)
    for text in ("stiffness", "stiffness=0.4:1.0", "stiffness=0.4:1.0:x", "stiffness=0:1:3", "foo=1:2:3"):
        with pytest.raises(InputError):
            sweep.parse_vary(text)


# ---- perturbations --------------------------------------------------------------------------------
def _digest(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(Path(folder).iterdir())}


def test_perturbations_act_on_the_model_and_never_on_the_shipped_files():
    nominal = b1ctrl.aircraft("C2")
    before = _digest(nominal.data_dir)
    task = {"config": "C2", "data": None,
            "values": {"a": 1.2, "b": 0.01, "z": 0.5, "m": 1.1, "w2": 2.0},
            "targets": {"a": ["rigid:CM_alpha", "scale", None], "b": ["rigid:CM0", "offset", [15.0, 2.0]],
                        "z": ["elastic:M:*", "scale", None], "m": ["mass:Iyy", "scale", None],
                        "w2": ["modes:frequency:2", "scale", None]}}
    ac = sweep.perturbed_aircraft(task)
    a_deg = np.degrees(nominal.data.alpha_rad)
    np.testing.assert_allclose(ac.data.rigid["CM_alpha"], 1.2 * nominal.data.rigid["CM_alpha"])
    bump = ac.data.rigid["CM0"] - nominal.data.rigid["CM0"]
    assert bump[np.argmin(abs(a_deg - 15.0))] == pytest.approx(0.01)     # full offset at the bump centre
    assert abs(bump[0]) < 1e-12                                           # nothing at -10 deg
    np.testing.assert_allclose(ac.M_eta, 0.5 * nominal.M_eta)
    np.testing.assert_allclose(ac.Z_eta, nominal.Z_eta)                   # only the M row
    assert ac.Iyy == pytest.approx(1.1 * nominal.Iyy)
    np.testing.assert_allclose(ac.omega, nominal.omega * [1, 2, 1, 1])
    # the model sees it: a 20 % larger CM_alpha changes the pitching moment derivative
    x = np.zeros(ac.n)
    assert ac.jacobian(x, [0, 0])[0][1, 0] != pytest.approx(nominal.jacobian(x, [0, 0])[0][1, 0])
    # the nominal data (cached per process) and the files are untouched
    again = b1ctrl.aircraft("C2")
    np.testing.assert_array_equal(again.data.rigid["CM_alpha"], nominal.data.rigid["CM_alpha"])
    np.testing.assert_array_equal(sweep.perturbed_aircraft({**task, "values": {}, "targets": {}}).M_eta,
                                  nominal.M_eta)
    assert _digest(nominal.data_dir) == before


def _c2_hopf_deg(k=0.5):
    """The first Hopf point of SCAS-C0 on C1 x k in 14..17 deg, by the closed-loop linear scan (no sweep)."""
    from b1ctrl.analysis.crosscheck import linear_prediction

    pred = linear_prediction(b1ctrl.aircraft("C1", stiffness=k), "alpha_com", law="scas-c0", grid_step_deg=0.05,
                             grid_range_deg=(14.0, 17.0))
    return float(pred.points[pred.points["type"] == "HB"]["cp_deg"].min())


def test_stiffness_axis_matches_the_aircraft_factory_and_finds_the_c2_hopf():
    df = sweep.run(sweep.SweepSpec(config="C2", law="scas-c0", cp_range_deg=(14.0, 17.0),
                                   vary=[sweep.parse_vary("stiffness=0.5:0.9:2")]), workers=0)
    assert df["status"].tolist() == ["ok", "ok"]
    # k = 0.5 is C2 to 0.2 %: its first Hopf point lies in the window (linear scan on a 0.05-deg grid: its
    # interpolated crossing is good to ~0.01 deg), k = 0.9 is above the flexibility margin (0.891) and has none
    assert df["hopf_onset_deg"].iloc[0] == pytest.approx(_c2_hopf_deg(), abs=0.01)
    assert df["hopf_onset_l1"].iloc[0] < 0
    assert not df["hopf_in_envelope"].iloc[1] and df["n_hopf"].iloc[1] == 0
    sp = json.loads(df["special_points"].iloc[0])
    assert [s["type"] for s in sp] == ["HB"] and sp[0]["branch"] == "equilibrium"


def test_a_failed_task_is_recorded_and_does_not_stop_the_sweep(tmp_path):
    spec = sweep.SweepSpec(config="C2", law="scas-c0", cp_range_deg=(14.0, 17.0),
                           vary=[sweep.GridAxis("Iyy_off", -1.0e7, 0.0, 2, "mass:Iyy", "offset")])
    df = sweep.run(spec, workers=0, out_dir=tmp_path)
    assert df["status"].tolist() == ["failed", "ok"]
    assert "Iyy" in df["message"].iloc[0] and "not positive" in df["message"].iloc[0]
    assert df["hopf_in_envelope"].iloc[1]
    again = sweep.run(spec, workers=0, out_dir=tmp_path)                 # failures are results too: not rerun
    assert again.attrs["computed"] == 0 and again.attrs["reused"] == 2
    on_disk = sweep.read_results(tmp_path / "results.parquet")
    pd.testing.assert_frame_equal(_stable(on_disk), _stable(df))


# ---- execution backends ---------------------------------------------------------------------------
def _run_backends(spec, tmp_path):
    from dask.distributed import Client, LocalCluster

    one = sweep.run(spec, workers=1, out_dir=tmp_path / "w1")
    two = sweep.run(spec, workers=2, out_dir=tmp_path / "w2")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        clu = sweep.run(spec, client=client, out_dir=tmp_path / "cluster")
    assert one.attrs["workers"] == 1 and two.attrs["workers"] == 2 and clu.attrs["workers"] == 2
    for df in (one, two, clu):
        assert len(df) == len(spec.tasks()) and df["key"].is_unique and (df["status"] == "ok").all()
    pd.testing.assert_frame_equal(_stable(one), _stable(two))
    pd.testing.assert_frame_equal(_stable(one), _stable(clu))
    # two workers really shared the work (who ran what is recorded, and is the only difference)
    assert two["worker"].nunique() == 2
    return one


def test_same_results_with_one_worker_two_workers_and_a_dask_cluster(tmp_path):
    one = _run_backends(_spec(), tmp_path)
    # and the results are physics, not constants: the onset moves with stiffness and some samples lose the Hopf
    assert one["hopf_in_envelope"].any() and not one["hopf_in_envelope"].all()
    assert one.groupby("grid_index")["hopf_onset_deg"].median().nunique() > 1


@pytest.mark.slow
def test_same_results_100_tasks(tmp_path):
    _run_backends(_spec(n_stiff=5, samples=20), tmp_path)


# ---- nothing lost ---------------------------------------------------------------------------------
def _cli(out, extra=()):
    env = {**os.environ, "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return [sys.executable, "-m", "b1ctrl", "sweep", "--config", "C2", "--law", "scas-c0", "--cp-min", "12",
            "--cp-max", "19", "--vary", "stiffness=0.55:0.95:20", "--workers", "1", "--out", str(out),
            "--no-progress", *extra], env


def test_sigkill_halfway_then_rerun_completes_every_task_once_without_recomputing(tmp_path):
    out = tmp_path / "sw"
    cmd, env = _cli(out)
    # a session of its own, so SIGKILL reaches the sweep and its Dask worker processes alike
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    parts = out / "tasks"
    t_end = time.monotonic() + 300  # generous: a loaded machine starts Dask workers slowly
    try:
        while time.monotonic() < t_end and proc.poll() is None:
            if parts.exists() and len(list(parts.glob("*.parquet"))) >= 10:
                break
            time.sleep(0.02)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = {p.name: p.stat().st_mtime_ns for p in parts.glob("*.parquet")}
    assert 10 <= len(done) < 20, f"the sweep was not killed halfway ({len(done)} of 20 tasks done)"
    assert not (out / "results.parquet").exists()
    res = subprocess.run([*cmd, "--json"], check=False, env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    run = json.loads(res.stdout)["run"]
    assert run["computed"] == 20 - len(done) and run["reused"] == len(done)
    # no finished task was recomputed: its fragment is the very file written before the kill
    assert {n: (parts / n).stat().st_mtime_ns for n in done} == done
    df = sweep.read_results(out / "results.parquet")
    assert len(df) == 20 and df["key"].is_unique and df["index"].tolist() == list(range(20))
    assert (df["status"] == "ok").all()
    assert set(df["key"]) == {t["key"] for t in sweep.load_spec(out / "sweep.json").tasks()}


def test_cli_errors_are_one_line_with_status_2(tmp_path, capsys):
    from b1ctrl.cli import main

    (tmp_path / "file").write_text("x")
    for argv, msg in ((["sweep", "--vary", "stiffness=1:2", "--out", str(tmp_path)], "NAME=START:STOP:COUNT"),
                      (["sweep", "--samples", "3", "--out", str(tmp_path)], "needs uncertain quantities"),
                      (["sweep", "--spec", str(tmp_path / "missing.json"), "--out", str(tmp_path)], "not found"),
                      (["sweep", "--vary", "stiffness=0.5:0.6:2", "--out", str(tmp_path / "file")], "must be a folder")):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and msg in err[0], err


def test_cli_sweep_resumes_in_its_folder_and_takes_the_spec_configuration(tmp_path, capsys):
    from b1ctrl.cli import main

    spec = tmp_path / "s.json"
    spec.write_text(json.dumps({"config": "C2", "law": "scas-c0", "cp_range_deg": [14, 17]}))
    out = tmp_path / "out"
    argv = ["sweep", "--spec", str(spec), "--workers", "0", "--out", str(out), "--no-progress", "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["config"] == "C2"
    assert first["hopf_onset_deg"]["min"] == pytest.approx(_c2_hopf_deg(), abs=0.01)
    assert main(argv) == 0                                              # an existing --out folder is resumed
    again = json.loads(capsys.readouterr().out)
    assert again["run"]["computed"] == 0 and again["run"]["reused"] == 1
    for f in ("results.parquet", "sweep_report.html", "sweep_report.pdf"):
        assert (out / f).stat().st_size > 100


# ---- the main job's uncertainty section -----------------------------------------------------------
def test_uncertainty_study_section_and_the_shipped_example_agree():
    from b1ctrl.report import Report
    from b1ctrl.sweep.study import UNCERTAIN, uncertainty_study

    example = sweep.load_spec(ROOT / "studies" / "uncertainty_example.json")
    assert example.uncertain == sweep.SweepSpec(samples=1, uncertain=UNCERTAIN).uncertain
    rep = Report("t")
    r = uncertainty_study(rep, samples=4)
    df, summ = r.results, r.summary
    assert len(df) == 4 and (df["status"] == "ok").all()
    assert summ["hopf_fraction"] == pytest.approx(df["hopf_in_envelope"].mean())
    assert summ["hopf_onset_deg"]["n"] == int(df["hopf_in_envelope"].sum())
    html = rep.to_html()
    assert "Hopf onset of C2 + SCAS-C0" in html and html.count("data:image/png;base64,") >= 1
    assert f"{100 * summ['hopf_fraction']:.0f} % of the successful samples have a Hopf point" in html


def test_uncertainty_chunks_in_any_order_give_the_job_result():
    """The main job's split of the sweep: chunk jobs run in any order and merged give the rows and the
    summary of one uncertainty_job, and a missing chunk is an error, not a shorter table."""
    from b1ctrl.sweep.study import uncertainty_chunk_job, uncertainty_from_records, uncertainty_job

    ref = uncertainty_job(samples=5)
    recs = [rec for k in (2, 0, 1) for rec in uncertainty_chunk_job(samples=5, chunk=(k, 3))]
    got = uncertainty_from_records(recs, 1.0, samples=5)
    keep = [c for c in ref.results.columns if c not in ("run_time_s", "cpu_time_s", "worker")]
    pd.testing.assert_frame_equal(got.results[keep], ref.results[keep])
    assert repr(got.summary) == repr(ref.summary)
    with pytest.raises(ValueError, match="no record for tasks"):
        uncertainty_from_records(recs[1:], 1.0, samples=5)


@pytest.mark.slow
def test_margin_and_periodic_fold_agree_with_the_paper_studies():
    # flexibility margin: README / paper.augmented.flexibility_margin_study give k <= 0.891 on the C1 frequencies;
    # the sweep's margin is relative to the sample's own (C2) frequencies
    df = sweep.run(sweep.SweepSpec(config="C2", law="scas-c0", cp_range_deg=(10.0, 20.0), margin=True), workers=0)
    c = b1ctrl.aircraft("C2").omega[0] / b1ctrl.aircraft("C1").omega[0]
    assert df["margin_stiffness"].iloc[0] * c == pytest.approx(0.891, abs=0.005)
    # just on the supercritical side of the GH point (k = 0.439) the periodic branch folds back to 11.20 deg
    # (the report's softer-aircraft study)
    df = sweep.run(sweep.SweepSpec(config="C2", law="scas-c0", cp_range_deg=(-10.0, 25.0), periodic=True,
                                   vary=[sweep.parse_vary("stiffness=0.439:0.439:1")]), workers=0)
    assert df["periodic_fold_deg"].iloc[0] == pytest.approx(11.20, abs=0.05)


def test_a_task_whose_worker_dies_is_reported_lost_and_recomputed_by_a_rerun(tmp_path):
    import dask
    from dask.distributed import Client, LocalCluster, WorkerPlugin

    spec = sweep.SweepSpec(config="C2", law="scas-c0", cp_range_deg=(14.0, 17.0),
                           vary=[sweep.parse_vary("stiffness=0.5:0.7:3")])
    doomed = spec.tasks()[1]["key"]

    class KillOneTask(WorkerPlugin):  # local class: cloudpickle ships it by value to the worker process
        def setup(self, worker):
            import b1ctrl.sweep.task as task_module

            original = task_module.run_task

            def run_task(task):
                if task["key"] == doomed:
                    os._exit(3)  # the worker process dies as if killed by the OOM killer
                return original(task)

            task_module.run_task = run_task

    # no retry on another worker: the first death makes the task fail (KilledWorker)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.register_plugin(KillOneTask())
        df = sweep.run(spec, client=client, out_dir=tmp_path)
    assert len(df) == 3 and df["status"].iloc[1] == "lost" and "KilledWorker" in df["message"].iloc[1]
    # a task the scheduler had already handed to the dying worker may be lost with it (allowed-failures = 0)
    assert set(df["status"]) <= {"ok", "lost"}
    stored = {p.stem for p in (tmp_path / "tasks").glob("*.parquet")}
    assert stored == set(df.loc[df["status"] == "ok", "key"])         # a lost task is not kept as finished
    again = sweep.run(spec, workers=0, out_dir=tmp_path)
    assert again.attrs["computed"] == 3 - len(stored) and (again["status"] == "ok").all()
