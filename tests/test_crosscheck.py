"""The linear prediction is independent of continuation, refines with the grid, and matches the refined points."""
import json

import numpy as np
import pytest

import b1ctrl
from b1ctrl import continuation as cn
from b1ctrl.aircraft.trim import trim_folds
from b1ctrl.analysis import (
    crosscheck,
    linear_prediction,
    open_loop_problem,
    run_bifurcation,
)
from b1ctrl.cli import main
from b1ctrl.errors import InputError


@pytest.fixture(scope="module")
def c0():
    return b1ctrl.aircraft("C0")


@pytest.fixture(scope="module")
def c0_study(c0):
    return run_bifurcation(open_loop_problem(c0))


def _engine_raises(monkeypatch):
    def boom(*a, **k):
        raise AssertionError("the linear prediction called the continuation engine")

    for name in cn.__all__:
        if callable(getattr(cn, name)):
            monkeypatch.setattr(cn, name, boom)


def test_prediction_does_not_call_continuation(monkeypatch, c0):
    _engine_raises(monkeypatch)
    pred = linear_prediction(c0, "alpha", grid_step_deg=0.5)
    assert list(pred.points["type"]) == ["LP", "LP", "LP"]
    # its trims come from the trim solver: every grid point trimmed to rounding
    assert pred.grid["trimmed"].all() and pred.grid["residual"].max() < 1e-10


def test_closed_loop_prediction_does_not_call_continuation(monkeypatch):
    _engine_raises(monkeypatch)
    pred = linear_prediction(b1ctrl.aircraft("C2"), "alpha_com", law="scas-c0", grid_step_deg=0.5,
                             grid_range_deg=(14.0, 19.0))
    hb = pred.points[pred.points["type"] == "HB"]
    # one Hopf crossing per change of stability through a complex pair on the grid (the shipped C2 has one)
    assert len(hb) >= 1
    # a Hopf crossing lies strictly between two grid points whose stability differs
    for _, p in hb.iterrows():
        lo, hi = p["bracket_deg"]
        assert hi - lo == pytest.approx(0.5) and lo < p["cp_deg"] < hi
        st = pred.grid.set_index("grid_deg")["stable"]
        assert st[lo] != st[hi]
    assert (hb["omega_radps"] > 0).all()


def test_folds_converge_to_the_refined_folds_as_the_grid_shrinks(c0, c0_study):
    """The error of the interpolated crossing falls with the grid step (2 deg -> 0.25 deg)."""
    exact = np.array(sorted(t.alpha_deg for t in trim_folds(c0)))
    errs = {}
    for h in (2.0, 0.25):
        tab = crosscheck(linear_prediction(c0, "alpha", grid_step_deg=h), c0_study)
        assert list(tab["type"]) == ["LP", "LP", "LP"] and (tab["grid_step"] == h).all()
        np.testing.assert_allclose(tab["continuation_cp"], exact, atol=1e-6)  # two refinements agree
        errs[h] = np.abs(tab["difference"].to_numpy())
    # visibly coarser at 2 deg; the worst error falls at least in proportion to the step (fold 1 sits just
    # above the complex -> real split of the short period at 4.98 deg, where the crossing root is not smooth,
    # so per-point errors are not monotone), and every prediction lies within half a grid step
    assert errs[2.0].max() > 0.1
    assert errs[0.25].max() <= errs[2.0].max() * 0.25 / 2.0
    assert np.all(errs[0.25] < 0.25 / 2)


def test_table_has_no_duplicates_and_is_in_table3_order(c0, c0_study):
    tab = crosscheck(linear_prediction(c0, "delta_sht", grid_step_deg=0.5), c0_study)
    assert not tab.duplicated(subset=["type", "continuation_cp"]).any()
    assert list(tab["alpha_deg"]) == sorted(tab["alpha_deg"])
    assert tab["nonlinear_adds"].str.len().min() > 20
    # delta_sht of a fold is interpolated at the crossing: close to the refined value
    assert np.abs(tab["difference"]).max() < 0.05


def test_bad_inputs_raise_input_errors(c0):
    with pytest.raises(InputError, match="grid step"):
        linear_prediction(c0, "alpha", grid_step_deg=0.0)
    with pytest.raises(InputError, match="unknown continuation parameter"):
        linear_prediction(c0, "beta", grid_step_deg=0.5)
    with pytest.raises(InputError, match="closed loop"):
        linear_prediction(c0, "alpha_com", grid_step_deg=0.5)


def test_cli_closed_loop_contract(capsys):
    assert main(["crosscheck", "--config", "C2", "--law", "scas-c0", "--cp", "alpha_com", "--grid-step", "0.5",
                 "--no-periodic", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    hb = [r for r in d["rows"] if r["type"] == "HB"]
    assert len(hb) >= 1
    for r in hb:
        assert {"type", "continuation_cp", "linear_cp", "difference", "grid_step", "nonlinear_adds"} <= set(r)
        assert r["grid_step"] == 0.5
        assert r["difference"] == pytest.approx(r["continuation_cp"] - r["linear_cp"], abs=1e-12)
        assert abs(r["difference"]) < 0.05
        assert r["nonlinear_adds"].startswith("supercritical" if r["l1"] < 0 else "subcritical")


def test_cli_open_loop_alpha_and_error_path(capsys):
    assert main(["crosscheck", "--config", "C0", "--cp", "alpha", "--grid-step", "1"]) == 0
    out = capsys.readouterr().out
    assert out.count("LP ") == 3 and "not predicted by linear analysis" in out
    assert main(["crosscheck", "--config", "C0", "--cp", "alpha_com"]) == 2
    err = capsys.readouterr().err
    assert "goes with a control law" in err and len(err.strip().splitlines()) == 1
