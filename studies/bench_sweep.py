"""Benchmark: the same sweep on 1 and on 2 local Dask worker processes; prints the speed-up and the conditions.

    python studies/bench_sweep.py [--stiffness 5] [--samples 20] [--cp-min -10] [--cp-max 20]

The default is the 100-task stiffness x uncertainty sweep of the tests (5 stiffness values x 20 samples of
studies/uncertainty_example.json), equilibria over the whole envelope. Two times are reported per run: the
wall clock of ``sweep.run`` (with the LocalCluster start-up) and the task phase (workers ready to last
result). A speed-up measured while other programs use the cores means nothing: the script prints the load
average and the busiest other processes before and after, so read them first. The summed CPU time of the
tasks should be about the same for 1 and 2 workers; if their summed wall time grows much more, the
workers waited for a core (other load), which is not the runner's doing.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))


def conditions():
    """Machine state: cores, load average, CPU model, versions, BLAS thread settings, busy processes."""
    import dask
    import numpy as np

    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    busy = []
    try:
        import subprocess

        out = subprocess.run(["ps", "-eo", "pcpu,comm", "--sort=-pcpu"], capture_output=True, text=True,
                             check=False).stdout.splitlines()[1:6]
        busy = [ln.strip() for ln in out]
    except OSError:
        pass
    return {"cores": os.cpu_count(), "load_avg_1_5_15": os.getloadavg(), "cpu": cpu, "python": platform.python_version(),
            "numpy": np.__version__, "dask": dask.__version__,
            "blas_env_of_this_process": {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                                         "MKL_NUM_THREADS")},
            "busiest_processes_pcpu": busy}


def main(argv=None):
    from b1ctrl import sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--stiffness", type=int, default=5, help="stiffness grid values (0.45..0.75)")
    ap.add_argument("--samples", type=int, default=20, help="Monte Carlo samples per stiffness value")
    ap.add_argument("--cp-min", type=float, default=-10.0)
    ap.add_argument("--cp-max", type=float, default=20.0)
    args = ap.parse_args(argv)
    d = sweep.load_spec(ROOT / "studies" / "uncertainty_example.json").to_dict()
    d.update(samples=args.samples, cp_range_deg=[args.cp_min, args.cp_max],
             vary=[{"name": "stiffness", "start": 0.45, "stop": 0.75, "count": args.stiffness}])
    spec = sweep.SweepSpec.from_dict(d)
    n = len(spec.tasks())
    print(json.dumps({"before": conditions()}, indent=1))
    res = {}
    for w in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            df = sweep.run(spec, workers=w, out_dir=tmp, progress=True)
        res[w] = df
        print(f"{w} worker(s): {n} tasks, wall {df.attrs['seconds']:.2f} s, task phase {df.attrs['task_seconds']:.2f} s, "
              f"sum of task wall times {df['run_time_s'].sum():.2f} s, of task CPU times {df['cpu_time_s'].sum():.2f} s, "
              f"failed {df.attrs['failed']}; the workers got {100 * df['cpu_time_s'].sum() / (w * df.attrs['task_seconds']):.0f} % "
              "of their cores (near 100 % on an idle machine)", flush=True)
    cols = [c for c in res[1].columns if c not in ("run_time_s", "cpu_time_s", "worker")]
    same = res[1][cols].equals(res[2][cols])
    t1, t2 = res[1].attrs, res[2].attrs
    print(json.dumps({"after": conditions()}, indent=1))
    print(f"speed-up 2 vs 1 worker: task phase {t1['task_seconds'] / t2['task_seconds']:.2f}x, "
          f"wall clock {t1['seconds'] / t2['seconds']:.2f}x; identical results: {same}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
