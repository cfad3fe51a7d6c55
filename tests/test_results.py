"""Typed results: simulation result object, the fleet built once, data-driven validity limits."""
from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pytest

import b1ctrl
from b1ctrl.aircraft import Fleet, default_data_dir
from b1ctrl.analysis import SimulationResult, closed_loop_problem, simulate
from b1ctrl.laws import closed_loop


@pytest.fixture(scope="module")
def cl0():
    return closed_loop(b1ctrl.aircraft("C0"), "scas-c0", "on-the-fly")


def test_simulation_result_has_labels_status_and_statistics(cl0):
    res = simulate(cl0, alpha_com_deg=5.0, t_end=2.0, perturb={"alpha": np.radians(0.5)})
    assert isinstance(res, SimulationResult)
    assert res.success and res.status == 0 and res.message
    assert res.state_names == cl0.states and res.x.shape == (len(cl0.states), res.t.size)
    assert res.nfev > 0 and res.wall_s > 0
    df = res.to_pandas()
    assert list(df.columns[:5]) == ["t", "alpha_com_deg", "alpha_deg", "q_degps", "delta_sht_deg"]
    # the perturbation shows at t = 0 and decays towards alpha_com (integral action)
    assert df["alpha_deg"].iloc[0] == pytest.approx(5.5, abs=1e-9)
    assert abs(df["alpha_deg"].iloc[-1] - 5.0) < abs(df["alpha_deg"].iloc[0] - 5.0)


def test_fleet_builds_each_configuration_once():
    fleet = Fleet()
    assert fleet["C2"] is fleet["c2"]
    assert fleet["C1"].data is fleet["C0"].data is fleet.data
    a, b = fleet.stiffness(0.5), fleet.stiffness(0.5)
    assert a is not b and np.allclose(a.omega, 0.5 * fleet["C1"].omega)
    assert np.allclose(fleet["C2"].omega, fleet.data.meta["modes"]["frequency_radps"]["C2"])


def test_validity_window_comes_from_the_data(tmp_path):
    d = tmp_path / "data"
    shutil.copytree(default_data_dir(), d)
    meta = json.loads((d / "aircraft.json").read_text())
    meta["validity"]["alpha_min_deg"], meta["validity"]["alpha_max_deg"] = -5.0, 15.0
    (d / "aircraft.json").write_text(json.dumps(meta))
    fleet = Fleet(d)
    assert fleet.alpha_valid_deg == (-5.0, 15.0) == fleet["C0"].alpha_valid_deg
    grid = fleet.alpha_grid_deg(2.5)
    assert grid[0] == -5.0 and grid[-1] == 15.0
    prob = closed_loop_problem(closed_loop(fleet["C0"], "scas-c0", "on-the-fly"))
    assert np.degrees([prob.p_min, prob.p_max]) == pytest.approx([-5.0, 15.0])
    assert prob.alpha_window_deg == (-5.0, 15.0)


def test_study_results_are_dataclasses():
    from b1ctrl.paper import results

    for name in results.__all__:
        assert dataclasses.is_dataclass(getattr(results, name)), name


def test_open_and_closed_loop_follow_one_protocol(cl0):
    from b1ctrl.aircraft import OpenLoop
    from b1ctrl.linear import ParametrizedSystem

    ac = b1ctrl.aircraft("C1")
    ol = OpenLoop(ac)
    # 5.13 deg, not a table breakpoint: the tables' derivative columns are piecewise linear, so at a
    # breakpoint the gains have a kink and dfdp (a central difference) is not a derivative
    for sysm, p_deg, guess in ((ol, -7.0, {"alpha_guess_deg": 9.0}), (cl0, 5.13, {})):
        assert isinstance(sysm, ParametrizedSystem)
        eq = sysm.trim(p_deg, **guess)
        assert eq.residual < 1e-9
        p = np.radians(p_deg)
        X = np.column_stack([eq.x, eq.x])  # vectorized over points
        assert np.allclose(sysm.rhs(X, p)[:, 0], sysm.rhs(eq.x, p))
        # dfdp against a central difference in the parameter (the on-the-fly gains differentiate their own
        # point designs with a 1e-3 deg step, so agreement is to ~1e-5 relative, not to round-off)
        h = 1e-6
        fd = (sysm.rhs(eq.x, p + h) - sysm.rhs(eq.x, p - h)) / (2 * h)
        assert np.allclose(sysm.dfdp(eq.x, p), fd, rtol=1e-4, atol=1e-7)
        ss = sysm.linearize(p_deg, x=eq.x)
        assert ss.ninputs == 1 and ss.nstates == len(sysm.states)
        assert np.allclose(ss.A, sysm.jacobian(eq.x, p))
