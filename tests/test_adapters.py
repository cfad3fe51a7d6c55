"""python-control adapters: Aircraft.to_nlsys, ClosedLoop.to_nlsys, FrequencyResponseData."""
import math

import control
import numpy as np
import pytest

import b1ctrl
from b1ctrl.laws import closed_loop
from b1ctrl.linear.frequency import frd


def _rel(A, B):
    return np.linalg.norm(np.asarray(A) - np.asarray(B)) / np.linalg.norm(np.asarray(B))


@pytest.mark.parametrize("cfg", ["C0", "C2"])
def test_aircraft_nlsys_trim_and_linearization(cfg):
    ac = b1ctrl.aircraft(cfg)
    sys = ac.to_nlsys()
    assert isinstance(sys, control.NonlinearIOSystem)
    assert sys.state_labels == ac.states and sys.input_labels == ["delta_sht", "delta_cv"]
    tp = ac.trim(alpha_deg=5.0)
    x0 = tp.x + 0.01
    y0 = np.zeros(ac.n)
    y0[0] = math.radians(5.0)
    # python-control's own trim: all states and delta_sht free, delta_cv = 0, output alpha = 5 deg
    op = control.find_operating_point(sys, x0, [tp.u[0] + 0.01, 0.0], y0, input_indices=[1], output_indices=[0],
                                      root_method="lm", root_kwargs={"tol": 1e-14})
    np.testing.assert_allclose(op.states, tp.x, rtol=0, atol=1e-8)
    np.testing.assert_allclose(op.inputs, tp.u, rtol=0, atol=1e-8)
    # control.linearize is a forward difference: error ~ eps * curvature + 1e-16 / eps; eps = 1e-8
    # keeps both well below 1e-6
    lin = control.linearize(sys, tp.x, tp.u, eps=1e-8)
    ref = ac.linearize(tp)
    assert _rel(lin.A, ref.A) < 1e-6 and _rel(lin.B, ref.B) < 1e-6


@pytest.mark.parametrize("cfg, law", [("C1", "scas-c0"), ("C2", "scas-c1")])
def test_closed_loop_nlsys_trim_and_linearization(cfg, law):
    cl = closed_loop(b1ctrl.aircraft(cfg), law)
    sys = cl.to_nlsys()
    assert sys.state_labels == cl.states and sys.input_labels == ["alpha_com"]
    assert sys.output_labels == cl.states + cl.law.commands
    p = math.radians(5.0)
    tr = cl.trim(5.0)
    y0 = np.zeros(sys.noutputs)
    y0[0] = p
    # free alpha_com too and ask for alpha = 5 deg: integral action must give alpha_com = alpha
    op = control.find_operating_point(sys, cl.initial_guess(5.0), [p + 0.01], y0, output_indices=[0],
                                      root_method="lm", root_kwargs={"tol": 1e-15})
    np.testing.assert_allclose(op.states, tr.x, rtol=0, atol=1e-8)
    assert op.inputs[0] == pytest.approx(p, abs=1e-10)
    lin = control.linearize(sys, tr.x, [p], eps=1e-8)
    ref = cl.linearize(5.0)
    assert _rel(lin.A, ref.A) < 1e-6 and _rel(lin.B, ref.B) < 1e-6
    # the nonlinear adapter simulates like the model itself
    resp = control.input_output_response(sys, [0.0, 0.5], [p, p], tr.x)
    assert np.max(np.abs(resp.states[:, -1] - tr.x)) < 1e-8


def test_frd_on_the_peak_resolving_grid():
    ac = b1ctrl.aircraft("C2")
    sys = ac.linearize(ac.trim(alpha_deg=1.15))
    f = frd(sys)
    assert isinstance(f, control.FrequencyResponseData)
    # the first elastic peak (zeta 0.02) is on the grid: its magnitude matches the state-space value
    w = f.omega
    H = np.asarray(f.complex)
    i = np.argmax(np.abs(H[2, 0]))
    Hs = control.evalfr(sys, 1j * w[i])
    assert abs(H[2, 0, i] - Hs[2, 0]) < 1e-9 * abs(Hs[2, 0])


def test_interconnect_aircraft_with_actuator():
    # python-control's interconnect on the adapter: aircraft + 20/(s+20) tail actuator, vanes held at 0
    ac = b1ctrl.aircraft("C1")
    plant = ac.to_nlsys()
    act = control.ss([[-20.0]], [[20.0]], [[1.0]], [[0.0]], inputs="delta_sht_cmd", outputs="delta_sht",
                     states="act", name="act")
    zero = control.ss([], [], [], [[0.0]], inputs="u0", outputs="delta_cv", name="vanes")
    sys = control.interconnect([plant, act, zero], inputs=["delta_sht_cmd", "u0"], outputs=list(ac.states))
    tp = ac.trim(alpha_deg=3.0)
    x = np.concatenate([tp.x, [tp.u[0]]])
    dx = sys.dynamics(0.0, x, [tp.u[0], 0.0])
    assert np.max(np.abs(dx)) < 1e-9          # the trim with the actuator at its command is an equilibrium
    lin = control.linearize(sys, x, [tp.u[0], 0.0], eps=1e-8)
    A = np.asarray(ac.linearize(tp).A)
    assert _rel(np.asarray(lin.A)[:ac.n, :ac.n], A) < 1e-6
