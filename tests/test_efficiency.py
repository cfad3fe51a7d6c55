"""The envelope classifier the simulation side of the efficiency benchmark decides with."""
import math

import numpy as np
import pytest

from b1ctrl.analysis.efficiency import envelope_trend, simulation_onset_study
from b1ctrl.errors import InputError

T = np.arange(0.0, 200.0, 0.02)
W = 1.12  # rad/s, the C2+SCAS-C0 Hopf frequency


@pytest.mark.parametrize("sigma", [-0.02, -0.005])
def test_decaying_oscillation_and_its_damping_ratio(sigma):
    y = 3.0 + np.exp(sigma * T) * np.sin(W * T)
    tr = envelope_trend(T, y, y_ref=3.0)
    assert tr["verdict"] == "decaying"
    assert tr["rate_per_s"] == pytest.approx(sigma, rel=1e-3)
    assert tr["zeta"] == pytest.approx(-sigma / math.hypot(sigma, W), rel=1e-3)
    assert tr["omega_radps"] == pytest.approx(W, rel=1e-3)


def test_growing_steady_and_none():
    assert envelope_trend(T, np.exp(0.01 * T) * np.sin(W * T), y_ref=0.0)["verdict"] == "growing"
    st = envelope_trend(T, 1.5 * np.sin(W * T), y_ref=0.0)
    assert st["verdict"] == "steady" and st["amplitude"] == pytest.approx(1.5, rel=1e-3)
    assert envelope_trend(T, np.zeros_like(T), y_ref=0.0)["verdict"] == "none"
    # a slow decay (zeta 0.015 at 1.1 rad/s) is not steady over 100 s: it is a transient, not an attractor
    slow = envelope_trend(T, np.exp(-0.015 * 1.1 * T) * np.sin(1.1 * T), y_ref=0.0)
    assert slow["verdict"] == "decaying" and slow["zeta"] == pytest.approx(0.015, rel=1e-2)


def test_bad_scan_is_an_input_error():
    with pytest.raises(InputError, match="two increasing"):
        simulation_onset_study(None, scan_deg=[15.0])
