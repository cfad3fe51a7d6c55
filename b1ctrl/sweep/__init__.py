"""Parameter and uncertainty sweeps of continuation studies, run on Dask (local processes or a cluster).

>>> from b1ctrl import sweep
>>> spec = sweep.SweepSpec(config="C2", law="scas-c0", cp_range_deg=(14.0, 17.0),
...                        vary=[sweep.parse_vary("stiffness=0.5:0.9:2")])
>>> df = sweep.run(spec, workers=0)           # 0: in this process; default: local Dask workers
>>> [round(v, 2) for v in df["hopf_onset_deg"]], df["hopf_in_envelope"].tolist()
([15.07, nan], [True, False])
"""
from b1ctrl.sweep.perturb import RIGID_TARGETS, check_target, perturbed_aircraft
from b1ctrl.sweep.runner import BLAS_ENV, run
from b1ctrl.sweep.spec import (
           SPEC_SCHEMA,
           GridAxis,
           Perturbation,
           SweepSpec,
           load_spec,
           parse_vary,
           task_key,
)
from b1ctrl.sweep.store import ResultStore, read_results, record_schema
from b1ctrl.sweep.task import RECORD_FIELDS, run_task

__all__ = [
           "BLAS_ENV",
           "RECORD_FIELDS",
           "RIGID_TARGETS",
           "SPEC_SCHEMA",
           "GridAxis",
           "Perturbation",
           "ResultStore",
           "SweepSpec",
           "check_target",
           "load_spec",
           "parse_vary",
           "perturbed_aircraft",
           "read_results",
           "record_schema",
           "run",
           "run_task",
           "task_key",
]
