"""Linear analysis: linearize, modal table, MAC tracking, Bode grid, root locus."""
import numpy as np
import pytest

import b1ctrl
from b1ctrl.linear import ModeTracker, bode, eigenvalue_migration, frequency_grid, modes, root_locus


def test_linearize_named_statespace(synthetic_dir):
    ac = b1ctrl.aircraft("C1", data=synthetic_dir)
    tp = ac.trim(alpha_deg=1.15)
    sys = ac.linearize(tp)
    assert sys.state_labels == ac.states and sys.input_labels == ac.inputs
    A, B = ac.jacobian(tp.x, tp.u)
    np.testing.assert_array_equal(sys.A, A)
    np.testing.assert_array_equal(sys.B, B)


def test_c0_modes_show_short_period():
    ac = b1ctrl.aircraft("C0")
    tab = modes(ac.linearize(ac.trim(alpha_deg=1.15)))
    assert list(tab["name"]) == ["short period"]
    r = tab.iloc[0]
    assert r["imag"] > 0.5 and 0 < r["zeta"] < 1
    assert r["wn"] == pytest.approx(np.hypot(r["real"], r["imag"]))


def test_flexible_modes_named_by_participation():
    """Block-diagonal-dominant system: each second-order block is identified."""
    rng = np.random.default_rng(0)
    w = [1.5, 12.6, 14.1, 21.2, 22.0]
    states = ["alpha", "q", "eta1", "eta2", "eta3", "eta4", "eta1_dot", "eta2_dot", "eta3_dot", "eta4_dot"]
    A = np.zeros((10, 10))
    A[0:2, 0:2] = [[-0.5, 1.0], [-w[0] ** 2, -0.5]]
    for i in range(4):
        A[2 + i, 6 + i] = 1.0
        A[6 + i, 2 + i] = -w[i + 1] ** 2
        A[6 + i, 6 + i] = -0.04 * w[i + 1]
    A += 1e-3 * rng.normal(size=A.shape)
    tab = modes(A, states)
    names = dict(zip(tab["name"], tab["wn"]))
    assert set(names) == {"short period", "elastic 1", "elastic 2", "elastic 3", "elastic 4"}
    for i in range(4):
        assert names[f"elastic {i + 1}"] == pytest.approx(w[i + 1], rel=1e-2)


def test_mode_tracker_follows_crossing_modes():
    """Two decoupled oscillators whose frequencies cross: labels must follow eigenvectors."""
    states = ["alpha", "q", "eta1", "eta1_dot"]
    tr = ModeTracker(states)
    seen = []
    for s in np.linspace(0, 1, 21):
        w_sp, w_e = 2.0 + 2.0 * s, 3.0 - 1.0 * s  # cross at s = 1/3
        A = np.zeros((4, 4))
        A[0:2, 0:2] = [[-0.3, 1.0], [-w_sp ** 2, -0.3]]
        A[2, 3] = 1.0
        A[3, 2] = -w_e ** 2
        A[3, 3] = -0.05
        w, labels = tr.update(A)
        sp = [abs(x) for x, l in zip(w, labels) if l == "short period"]
        seen.append((w_sp, np.mean(sp)))
    for true, got in seen:
        assert got == pytest.approx(np.hypot(0.3, true), rel=1e-9)  # |-0.3 +- i w_sp|


def test_migration_c0_dataframe():
    ac = b1ctrl.aircraft("C0")
    df = eigenvalue_migration(ac, np.linspace(-10, 20, 61))
    assert set(df.columns) >= {"cp", "mode", "real", "imag", "branch"}
    assert len(df) == 122 and set(df["mode"]) == {"short period"}


def test_frequency_grid_resolves_lightly_damped_peak():
    """A zeta = 0.02 mode: the refined grid finds the resonance peak within 0.1 %."""
    import control

    wn, z = 12.6, 0.02
    sys = control.ss(control.tf([wn ** 2], [1, 2 * z * wn, wn ** 2]))
    sys = control.ss(sys.A, sys.B, sys.C, sys.D, inputs=["delta_sht"], outputs=["q"])
    peak_true = 1 / (2 * z * np.sqrt(1 - z ** 2))
    r = bode(sys, "delta_sht", "q")
    assert r.mag.max() == pytest.approx(peak_true, rel=1e-3)
    coarse = np.logspace(-2, 2, 200)
    r2 = bode(sys, "delta_sht", "q", omega=coarse)
    assert r2.mag.max() < 0.9 * peak_true  # the plain log grid misses it
    assert frequency_grid(sys.A).size > 400


def test_bode_unknown_channel():
    ac = b1ctrl.aircraft("C0")
    sys = ac.linearize(ac.trim(alpha_deg=1))
    with pytest.raises(b1ctrl.InputError, match="unknown output"):
        bode(sys, "delta_sht", "nz")


def test_root_locus_matches_direct_eigenvalues():
    ac = b1ctrl.aircraft("C0")
    sys = ac.linearize(ac.trim(alpha_deg=1.15))
    k, roots = root_locus(sys, "delta_sht", "q", np.linspace(0, 2, 11))
    b = sys.B[:, 0]
    c = sys.C[1]
    for kk, r in zip(k, roots):
        ref = np.linalg.eigvals(sys.A - kk * np.outer(b, c))
        np.testing.assert_allclose(np.sort_complex(r), np.sort_complex(ref), rtol=1e-10, atol=1e-12)
    # pitch damper: q feedback increases short-period damping (u = -k q, B_q < 0 => negative k damps)
    k2, roots2 = root_locus(sys, "delta_sht", "q", [0.0, -0.5])
    assert roots2[1].real.max() < roots2[0].real.max()
