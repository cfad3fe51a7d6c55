"""studies/calibrate_joint.py column factors (docs/elastic_coupling.md Sec. 13): fast checks, no fit."""
import json
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "studies"))

import calibrate_joint as cj  # noqa: E402
import calibrate_rigid as cr  # noqa: E402
from b1ctrl.aircraft.datafiles import default_data_dir  # noqa: E402


@pytest.fixture
def sec11():
    """Columns of the Sec. 11 parameters (no factors) on their knot set; module state restored after."""
    meta = json.loads((ROOT / "studies" / "calibrate_joint_params_shipped.json").read_text())
    cj.configure(meta)
    yield meta, cr.design(np.asarray(meta["params"]), cj.H_KNOTS)
    cj.configure({})


def test_no_factors_is_identity(sec11):
    _, cols = sec11
    assert cj.COLUMN_FACTORS == {}
    assert cj.apply_column_factors(cols) is cols


def test_factors_keep_the_trim_and_act_only_above_the_ramp(sec11):
    _, cols = sec11
    fac = {"CM_delta_sht": [0.96, 14.0, 16.0], "CZ_delta_sht": [0.96, 14.0, 16.0], "CM_q": [1.2, 14.0, 16.0]}
    new = cj.apply_column_factors(cols, fac)
    kz, chat = cr._constants()
    a = np.radians(cols["alpha"])
    # the design's trim (d, q) solves both sets of trim equations: same C_Z, C_M totals at the trim
    A = np.array([[cols["CZ_delta_sht"], 1 / kz + cols["CZ_q"] * chat], [cols["CM_delta_sht"], cols["CM_q"] * chat]])
    b = -np.array([cols["CZ0"] + cols["CZ_alpha"] * a, cols["CM0"] + cols["CM_alpha"] * a])
    d, q = np.linalg.solve(A.transpose(2, 0, 1), b.T[..., None])[..., 0].T
    for c in (cols, new):
        cz = c["CZ0"] + c["CZ_alpha"] * a + c["CZ_delta_sht"] * d + c["CZ_q"] * chat * q
        cm = c["CM0"] + c["CM_alpha"] * a + c["CM_delta_sht"] * d + c["CM_q"] * chat * q
        np.testing.assert_allclose(cz, -q / kz, rtol=0, atol=1e-12)
        np.testing.assert_allclose(cm, 0.0, rtol=0, atol=1e-12)
    low = cols["alpha"] <= 14.0
    for k in cols:
        np.testing.assert_allclose(new[k][low], cols[k][low], rtol=0, atol=1e-13)
    hi = cols["alpha"] >= 16.0
    assert np.allclose(new["CM_delta_sht"][hi], 0.96 * cols["CM_delta_sht"][hi], rtol=1e-14)
    assert cj.smoothstep(15.0, 14.0, 16.0) == pytest.approx(0.5)


def test_cmq_plausibility_bound():
    meta = json.loads((ROOT / "studies" / "calibrate_joint_params_shipped.json").read_text())
    cj.configure(meta)
    try:
        cj.COLUMN_FACTORS = {"CM_q": [1.5, 15.0, 16.0]}  # -31.6 /rad: more than 40 % from the strip model's -19.7
        with pytest.raises(SystemExit):
            cj.check_column_factors(np.asarray(meta["params"]))
        cj.COLUMN_FACTORS = {"CM_q": [1.3, 15.0, 16.0]}
        cj.check_column_factors(np.asarray(meta["params"]))
    finally:
        cj.configure({})


def test_shipped_table_is_written_by_the_shipped_parameters(tmp_path):
    """aero_rigid.csv is `calibrate_joint.py --write-only` of SHIPPED (the Sec. 13 parameters)."""
    meta = json.loads(cj.SHIPPED.read_text())
    assert meta.get("column_factors")
    cj.configure(meta)
    try:
        cr.write_table(cj.design_columns(np.asarray(meta["params"])), tmp_path / "aero_rigid.csv")
    finally:
        cj.configure({})
    strip_comments = lambda p: [ln for ln in p.read_text().splitlines() if not ln.startswith("#")]  # noqa: E731
    assert strip_comments(tmp_path / "aero_rigid.csv") == strip_comments(default_data_dir() / "aero_rigid.csv")
