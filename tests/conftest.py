"""Shared fixtures: synthetic flexible data directories for testing the C1/C2 code paths."""
import json
import shutil

import numpy as np
import pytest

from b1ctrl.aircraft.datafiles import default_data_dir, write_csv_table


def write_synthetic_elastic(ddir, seed=0, scale=1.0):
    """Random but well-behaved generalized coefficients (4 modes) in the documented format."""
    rng = np.random.default_rng(seed)
    nm = 4
    eta = [f"eta{i + 1}" for i in range(nm)]
    etad = [f"eta{i + 1}_dot" for i in range(nm)]
    cols = {"equation": ["Z", "M"] + eta}
    rigid = ["const", "alpha", "delta_sht", "delta_cv", "q", "alpha_dot"]
    for v in rigid:
        cols[v] = [None, None] + list(scale * rng.normal(0, 0.02, nm))
    for v in eta:
        cols[v] = list(scale * rng.normal(0, 0.01, 2 + nm))
    for v in etad:
        cols[v] = list(scale * rng.normal(0, 0.01, 2 + nm))
    units = {"equation": "", **{v: "1/rad" for v in rigid}, "const": "1", **{v: "1" for v in eta + etad}}
    write_csv_table(ddir / "aero_elastic.csv", cols, units)


@pytest.fixture(scope="session", autouse=True)
def _one_blas_thread():
    """The suite runs with one BLAS thread, as the command line does (b1ctrl.runtime)."""
    from b1ctrl.runtime import limit_blas_threads

    with limit_blas_threads(1):
        yield


@pytest.fixture
def synthetic_dir(tmp_path):
    """Copy of the bundled data with synthetic elastic coefficients."""
    d = tmp_path / "data"
    d.mkdir()
    src = default_data_dir()
    shutil.copy(src / "aircraft.json", d / "aircraft.json")
    shutil.copy(src / "aero_rigid.csv", d / "aero_rigid.csv")
    write_synthetic_elastic(d)
    return d


@pytest.fixture
def data_copy(tmp_path):
    """Copy of the bundled rigid data (for malformed-file tests)."""
    d = tmp_path / "copy"
    d.mkdir()
    src = default_data_dir()
    for f in ("aircraft.json", "aero_rigid.csv"):
        shutil.copy(src / f, d / f)
    meta = json.loads((d / "aircraft.json").read_text())
    meta["tables"].pop("elastic", None)
    (d / "aircraft.json").write_text(json.dumps(meta))
    return d


@pytest.fixture(scope="session")
def paper(tmp_path_factory):
    """The quick main job, run once per session: (output folder, PaperResults)."""
    from b1ctrl.paper import run_paper

    out = tmp_path_factory.mktemp("reports")
    return out, run_paper(out_dir=out, quick=True)
