"""SCAS-C0 / SCAS-C1: placed eigenvalues at every breakpoint, interpolation midpoints, eigenvector
constraints, closed-loop trims, the schedule CSV (round trip and every reader error), the CLI."""
import csv
import io
import json
import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import b1ctrl
from b1ctrl import laws as scas
from b1ctrl.aircraft.datafiles import default_data_dir
from b1ctrl.cli import main
from b1ctrl.errors import InputError, ScheduleError
from b1ctrl.laws.schedule import GainSchedule

def test_shipped_elastic_table_exists():
    """The package ships aero_elastic.csv: a missing file is a failure, never a skipped test."""
    assert (default_data_dir() / "aero_elastic.csv").stat().st_size > 100


def match(ev, targets):
    """Relative error of the closed-loop eigenvalues nearest (one-to-one) to the targets."""
    cost = np.abs(targets[:, None] - ev[None, :])
    r, c = linear_sum_assignment(cost)
    err = np.empty(targets.size)
    err[r] = np.abs(ev[c] - targets[r]) / np.abs(targets[r])
    return err


def closed_loop_eigs(cl, a_deg):
    x, res = cl.trim(a_deg)
    return np.linalg.eigvals(cl.jacobian(x, math.radians(a_deg))), x, res


@pytest.fixture(scope="module")
def c0():
    ac = b1ctrl.aircraft("C0")
    return ac, scas.design_schedule("scas-c0", ac)


@pytest.fixture(scope="module")
def c1(tmp_path_factory):
    """C1 design on the bundled data."""
    ac = b1ctrl.aircraft("C1")
    return ac, scas.design_schedule("scas-c1", ac)


# ---- placed eigenvalues ---------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["c0", "c1"])
def test_breakpoints_exact(which, request):
    ac, sch = request.getfixturevalue(which)
    cl = scas.closed_loop(ac, sch.law, sch)
    assert sch.alpha_com_deg[0] == -10.0 and sch.alpha_com_deg[-1] == 20.0
    worst = 0.0
    for a in sch.alpha_com_deg:
        ev, x, res = closed_loop_eigs(cl, a)
        assert res < 1e-9
        assert x[0] == pytest.approx(math.radians(a), abs=1e-12)      # integral action: alpha = alpha_com
        worst = max(worst, float(np.max(match(ev, sch.targets))))
        assert np.all(ev.real < 0)                                      # actuator roots stable too
    assert worst < 1e-8
    assert np.max(sch.max_eig_rel_err) < 1e-8
    # the unassigned eigenvalues are the actuators (one per actuator), fast
    assert sch.unassigned.shape[1] == len(scas.get_law(sch.law).actuators)
    assert np.all(sch.unassigned.real < -5.0)


@pytest.mark.parametrize("which", ["c0", "c1"])
def test_midpoints_within_one_and_a_quarter_percent(which, request):
    """Cubic gains at the 0.25-deg default step: measured worst 0.61 % (SCAS-C0) and 1.04 % (SCAS-C1), both in
    the last interval below 20 deg, where the rigid trim slope turns fastest (docs/control_laws.md)."""
    ac, sch = request.getfixturevalue(which)
    cl = scas.closed_loop(ac, sch.law, sch)
    mids = 0.5 * (sch.alpha_com_deg[1:] + sch.alpha_com_deg[:-1])
    errs = np.array([float(np.max(match(closed_loop_eigs(cl, a)[0], sch.targets))) for a in mids])
    assert errs.max() < 0.0125
    assert np.all(errs[mids < 19.0] < 0.01)          # within 1 % away from the table end


def test_sp_c0_values(c0):
    ac, sch = c0
    assert sch.targets[0] == complex(-1.5, 1.5) and sch.targets[-1] == scas.INTEGRATOR_EIG
    cols = sch.columns()
    np.testing.assert_allclose(cols["sp_zeta"], 1 / math.sqrt(2), rtol=1e-10)
    np.testing.assert_allclose(cols["sp_wn_radps"], 1.5 * math.sqrt(2), rtol=1e-10)
    # three gains, the integrator gain has the sign that makes the loop stable (CM_delta < 0)
    assert sch.K.shape == (sch.alpha_com_deg.size, 1, 3)
    assert sch.signals == ["alpha", "q", "integrator"]


def test_c1_eigenvectors(c1):
    ac, sch = c1
    cl = scas.closed_loop(ac, "scas-c1", sch)
    assert len(cl.states) == 14
    assert cl.states[:2] == ["alpha", "q"]
    assert cl.states[-4:] == ["delta_sht", "delta_cv", "delta_cv_washout", "integrator"]
    iq = cl.states.index("q")
    for a in (-10.0, 0.0, 5.0, 12.5, 20.0):
        d = scas.design_point(ac, "scas-c1", a)
        r = d.result
        # elastic modes: no pitch rate, exactly (zero_outputs feasible with 2 inputs)
        assert np.all(r.zero_output_exact)
        assert np.max(r.zero_output_residuals) < 1e-8
        Acl = cl.jacobian(d.x, math.radians(a))
        w, V = np.linalg.eig(Acl)
        for t in sch.targets[2:10]:
            i = int(np.argmin(np.abs(w - t)))
            v = V[:, i] / np.linalg.norm(V[:, i])
            assert abs(v[iq]) < 1e-8
        # short period / integrator: least squares, residual reported (finite, and in the schedule)
        assert np.all(np.isfinite(r.residuals))
    assert np.all(np.isfinite(sch.vec_res))
    assert np.max(sch.vec_res[:, 2:10]) < 1e-8


def test_c1_table4(c1):
    ac, sch = c1
    t = sch.targets
    for lam in (complex(-0.52, 12.4), complex(-2.67, 17.8), complex(-0.44, 21.2), complex(-0.30, 22.0)):
        assert np.min(np.abs(t - lam)) == 0 and np.min(np.abs(t - lam.conjugate())) == 0
    assert t.size == 12 and t[10] == -scas.VANE_WASHOUT and t[11] == scas.INTEGRATOR_EIG


def test_synthetic_c1_design(synthetic_dir):
    ac = b1ctrl.aircraft("C1", data=synthetic_dir)
    sch = scas.design_schedule("scas-c1", ac, [-5.0, 0.0, 5.0])
    assert np.max(sch.max_eig_rel_err) < 1e-8


# ---- closed-loop model ----------------------------------------------------------------------------
@pytest.mark.parametrize("cfg,law", [("C1", "scas-c0"), ("C2", "scas-c0"), ("C2", "scas-c1"), ("C0", "scas-c0")])
def test_closed_loop_on_other_configurations(cfg, law, c0, c1):
    sch = c0[1] if law == "scas-c0" else c1[1]
    ac = b1ctrl.aircraft(cfg)
    cl = scas.closed_loop(ac, law, sch)
    n_act = len(scas.get_law(law).actuators)
    assert len(cl.states) == ac.n + n_act + len(scas.get_law(law).washouts) + 1
    for a in (-5.0, 3.45, 12.5):
        x, res = cl.trim(a)
        assert res < 1e-9 and x[0] == pytest.approx(math.radians(a), abs=1e-12)


def _surfaces_deg(cl, x):
    return (math.degrees(x[cl.states.index("delta_sht")]), math.degrees(x[cl.states.index("delta_cv")]))


def test_scas_c1_trims_at_design_trim_on_c1(c1):
    """Trim feed-forward + vane washout: on C1 the equilibrium is the open-loop trim with delta_cv = 0."""
    ac, sch = c1
    assert sch.trim_feedforward and np.all(sch.y_trim[:, -1] == 0) and np.all(sch.u_trim[:, 1] == 0)
    cl = scas.closed_loop(ac, "scas-c1", sch)
    iw, ii = cl.states.index("delta_cv_washout"), cl.states.index("integrator")
    mids = 0.5 * (sch.alpha_com_deg[1:] + sch.alpha_com_deg[:-1])
    for a in np.concatenate([sch.alpha_com_deg[::4], mids[::8]]):
        x, res = cl.trim(a)
        tp = ac.trim(alpha_deg=float(a))
        sht, cv = _surfaces_deg(cl, x)
        assert x[0] == pytest.approx(math.radians(a), abs=1e-12)
        assert abs(cv) < 1e-9
        assert sht == pytest.approx(tp.delta_sht_deg, abs=1e-9)
        np.testing.assert_allclose(x[:ac.n], tp.x, atol=1e-9)
        if a in sch.alpha_com_deg:   # exactly the design point: filter and integrator at rest
            assert abs(x[iw]) < 1e-9 and abs(x[ii]) < 1e-9
    # the old law put the trim on the vanes (+165 .. -339 deg); now the tail carries it
    lo, hi = sch.summary()["trim_ranges_deg"]["delta_cv"]
    assert abs(lo) < 1e-9 and abs(hi) < 1e-9


def test_scas_c1_on_the_fly_design_trim(c1):
    ac, _ = c1
    cl = scas.closed_loop(ac, "scas-c1", "on-the-fly")
    x, res = cl.trim(5.13)
    tp = ac.trim(alpha_deg=5.13)
    sht, cv = _surfaces_deg(cl, x)
    assert abs(cv) < 1e-9 and sht == pytest.approx(tp.delta_sht_deg, abs=1e-9)
    assert abs(x[cl.states.index("integrator")]) < 1e-9


def test_scas_c1_vane_trim_on_c2(c1):
    """Flown off-design on C2 the integrator takes the residual error; the washout keeps the vanes at 0."""
    ac2 = b1ctrl.aircraft("C2")
    cl = scas.closed_loop(ac2, "scas-c1", c1[1])
    cvs = []
    for a in np.arange(-10.0, 20.001, 0.5):
        x, res = cl.trim(a)
        assert res < 1e-9 and x[0] == pytest.approx(math.radians(a), abs=1e-12)
        sht, cv = _surfaces_deg(cl, x)
        cvs.append(abs(cv))
        assert sht == pytest.approx(ac2.trim(alpha_deg=float(a)).delta_sht_deg, abs=1e-8)
        assert np.max(np.linalg.eigvals(cl.jacobian(x, math.radians(a))).real) < 0
    assert max(cvs) < 10.0
    assert max(cvs) < 1e-9          # measured: 0 to rounding (DC gain of the washout is zero)


def test_scas_c0_has_no_feedforward(c0):
    _, sch = c0
    assert not sch.trim_feedforward and not scas.get_law("scas-c0").washouts
    assert np.all(sch.u_trim == 0) and np.all(sch.y_trim == 0)
    assert np.all(sch.trim[:, -1] != 0)          # the integrator supplies the trim (Fig. 12)


def test_dfdp_includes_feedforward_slope(c1):
    ac, sch = c1
    cl = scas.closed_loop(b1ctrl.aircraft("C2"), "scas-c1", sch)
    for a in (-7.3, 4.1, 16.6):
        p = math.radians(a)
        x = cl.trim(a).x
        g = cl.dfdp(x, p)
        h = 1e-6
        gfd = (cl.rhs(x, p + h) - cl.rhs(x, p - h)) / (2 * h)
        assert np.max(np.abs(g - gfd)) <= 1e-6 * np.max(np.abs(g))
    # the feed-forward part alone: zero the gains' slope, the difference must be the trim slope
    du, dy = sch.dfeedforward(4.1)
    assert np.max(np.abs(du[0])) > 0 and np.max(np.abs(dy)) > 0


def test_jacobian_and_dfdp_match_finite_differences(c1):
    ac, sch = c1
    cl = scas.closed_loop(ac, "scas-c1", sch)
    a = 7.3
    p = math.radians(a)
    x = cl.trim(a).x + 1e-3 * np.random.default_rng(1).normal(size=cl.n)
    J = cl.jacobian(x, p)
    h = 1e-7
    Jfd = np.column_stack([(cl.rhs(x + h * e, p) - cl.rhs(x - h * e, p)) / (2 * h) for e in np.eye(cl.n)])
    np.testing.assert_allclose(J, Jfd, rtol=1e-5, atol=1e-5 * np.max(np.abs(J)))
    g = cl.dfdp(x, p)
    gfd = (cl.rhs(x, p + h) - cl.rhs(x, p - h)) / (2 * h)
    np.testing.assert_allclose(g, gfd, rtol=1e-5, atol=1e-6 * np.max(np.abs(g)))
    # vectorized over columns
    X = np.column_stack([x, 2 * x, -x])
    F = cl.rhs(X, p)
    for j in range(3):
        np.testing.assert_allclose(F[:, j], cl.rhs(X[:, j], p), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(cl.jacobian(X, p)[1], cl.jacobian(X[:, 1], p), rtol=1e-13)


def test_on_the_fly_equals_schedule_at_breakpoint(c0):
    ac, sch = c0
    cl = scas.closed_loop(ac, "scas-c0", "on-the-fly")
    np.testing.assert_allclose(cl.provider.gains(5.0), sch.gains(5.0), rtol=1e-10)
    ev = np.linalg.eigvals(np.asarray(cl.linearize(5.13).A))       # exact anywhere, not only on the grid
    assert np.max(match(ev, sch.targets)) < 1e-8
    # dfdp includes dK/dalpha_com by central differences; compare with the spline derivative
    np.testing.assert_allclose(cl.provider.dgains(5.0), sch.dgains(5.0), rtol=2e-2, atol=1e-3)


def test_gains_clipped_outside_grid(c0):
    _, sch = c0
    # clipped: exactly the spline's end value; that equals the breakpoint gain to rounding (the spline
    # evaluated at its end knot is a polynomial sum, not a copy of K[-1])
    np.testing.assert_array_equal(sch.gains(-30.0), sch.gains(sch.alpha_com_deg[0]))
    np.testing.assert_array_equal(sch.gains(25.0), sch.gains(sch.alpha_com_deg[-1]))
    np.testing.assert_allclose(sch.gains(-30.0), sch.K[0], rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(sch.gains(25.0), sch.K[-1], rtol=1e-13, atol=1e-15)
    assert np.all(sch.dgains(25.0) == 0)
    assert sch.gains(np.array([0.0, 1.0])).shape == (2, 1, 3)


def test_scas_c1_on_rigid_is_refused(c1):
    with pytest.raises(ScheduleError, match="eta1"):
        scas.closed_loop(b1ctrl.aircraft("C0"), "scas-c1", c1[1])


def test_bad_arguments():
    with pytest.raises(InputError, match="unknown control law"):
        scas.get_law("pid")
    with pytest.raises(InputError, match="negative"):
        scas.design_point(b1ctrl.aircraft("C0"), "scas-c0", 0.0, integrator_eig=0.5)
    with pytest.raises(InputError, match="alpha-max"):
        scas.default_grid(5, 1, 0.5)
    g = scas.default_grid(-10, 20, 0.7)
    assert g[-1] == 20.0 and np.all(np.diff(g) > 0)


# ---- CSV ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("which", ["c0", "c1"])
def test_csv_round_trip(which, request, tmp_path):
    _, sch = request.getfixturevalue(which)
    f = sch.to_csv(tmp_path / "s.csv")
    back = GainSchedule.from_csv(f, law=sch.law)
    assert back.law == sch.law and back.design_config == sch.design_config
    assert back.signals == sch.signals and back.commands == sch.commands
    np.testing.assert_array_equal(back.K, sch.K)
    np.testing.assert_array_equal(back.trim, sch.trim)
    np.testing.assert_array_equal(back.eig, sch.eig)
    np.testing.assert_array_equal(back.targets, sch.targets)
    a = np.linspace(-12, 22, 57)
    np.testing.assert_array_equal(back.gains(a), sch.gains(a))
    np.testing.assert_array_equal(back.u_trim, sch.u_trim)
    np.testing.assert_array_equal(back.y_trim, sch.y_trim)
    assert back.trim_feedforward == sch.trim_feedforward
    for u, v in zip(back.feedforward(a), sch.feedforward(a)):
        np.testing.assert_array_equal(u, v)
    assert not list(tmp_path.glob(".*.tmp"))                                  # atomic: no leftovers


def _resign(meta):
    """Recompute the metadata checksum (to reach the reader's checks behind it)."""
    from b1ctrl.laws.schedule import _canonical, _sha256

    meta = json.loads(json.dumps(meta))
    meta["integrity"]["meta_sha256"] = _sha256(_canonical(meta))
    return meta


def _write_pair(tmp_path, body: bytes, meta: dict, resign_csv=True):
    from b1ctrl.laws.schedule import _sha256

    p = tmp_path / "bad.csv"
    p.write_bytes(body)
    meta = json.loads(json.dumps(meta))
    if resign_csv:
        meta["integrity"]["csv_sha256"] = _sha256(body)
        meta["integrity"]["csv_bytes"] = len(body)
    (tmp_path / "bad.csv.meta.json").write_text(json.dumps(_resign(meta)))
    return p


def _join(cells):
    buf = io.StringIO()
    csv.writer(buf, lineterminator="").writerow(cells)
    return buf.getvalue()


def test_csv_opens_in_pandas_without_options(c0, tmp_path):
    import pandas as pd

    _, sch = c0
    f = sch.to_csv(tmp_path / "s.csv")
    df = pd.read_csv(f)
    assert list(df.columns) == list(sch.columns()) and len(df) == sch.alpha_com_deg.size
    np.testing.assert_array_equal(df["alpha_com_deg"].to_numpy(), sch.alpha_com_deg)
    meta = json.loads((tmp_path / "s.csv.meta.json").read_text())
    assert meta["schema"] == "b1ctrl-gain-schedule/3" and meta["integrity"]["grid"]["count"] == len(df)


def test_reader_errors(c0, tmp_path):
    _, sch = c0
    sch.to_csv(tmp_path / "ok.csv")
    raw = (tmp_path / "ok.csv").read_bytes()
    meta = json.loads((tmp_path / "ok.csv.meta.json").read_text())
    L = raw.decode().splitlines()
    names = next(csv.reader([L[0]]))

    def body(lines):
        return ("\n".join(lines) + "\n").encode()

    def edit_meta(**kw):
        m = json.loads(json.dumps(meta))
        for k, v in kw.items():
            if v is None:
                m.pop(k)
            else:
                m[k] = v
        return m

    def edit_cell(row, col, val):
        M = list(L)
        cells = next(csv.reader([M[row]]))
        cells[names.index(col)] = val
        M[row] = _join(cells)
        return body(M)

    def drop_column(col):
        j = names.index(col)
        m = json.loads(json.dumps(meta))
        m["integrity"]["columns"] = [c for c in names if c != col]
        return body([_join([c for i, c in enumerate(next(csv.reader([ln]))) if i != j]) for ln in L]), m

    cases = [
        (raw, edit_meta(schema="b1ctrl-gain-schedule/99"), "schema"),
        (raw, edit_meta(schema="b1ctrl-gain-schedule/1"), "schema 'b1ctrl-gain-schedule/1' is no longer supported.*"
                                                          "regenerate"),
        (raw, edit_meta(trim_feedforward=None), "lacks the key 'trim_feedforward'"),
        (*drop_column("u_trim[delta_sht_cmd]"), r"required column 'u_trim\[delta_sht_cmd\]' is missing"),
        (raw, edit_meta(signals=None), "lacks the key 'signals'"),
        (raw, edit_meta(signals=["alpha", "integrator"]), "signals .* are not those of law scas-c0"),
        (raw, edit_meta(commands=["delta_cv_cmd"]), "are not those of law scas-c0"),
        (raw, edit_meta(interpolation="akima"), "interpolation"),
        (edit_cell(3, "K[delta_sht_cmd,q]", "abc"), meta, r"column 'K\[delta_sht_cmd,q\]', row 3: 'abc' is not a number"),
        (edit_cell(2, "eig0_re", "nan"), meta, "column 'eig0_re', row 2: non-finite"),
        (edit_cell(4, "alpha_com_deg", "-20"), meta,
         "column 'alpha_com_deg', row 4: breakpoints must be strictly increasing"),
        (body(L[:2]), meta, "at least 2 breakpoint rows"),
        (body(L[:3] + [L[3] + ",1.0"] + L[4:]), meta, "row 3 has"),
        (body(L[:-1]), meta, "grid count"),
        (*drop_column("K[delta_sht_cmd,alpha]"), r"required column 'K\[delta_sht_cmd,alpha\]' is missing"),
        (*drop_column("trim:q"), "required column 'trim:q' is missing"),
    ]
    for b, m, pat in cases:
        p = _write_pair(tmp_path, b, m)
        with pytest.raises(ScheduleError, match=pat) as ei:
            GainSchedule.from_csv(p, law="scas-c0")
        assert "\n" not in str(ei.value) and "bad.csv" in str(ei.value)
    # integrity: the same edits without re-signing are caught by the checksums
    p = tmp_path / "bad.csv"
    p.write_bytes(raw[: raw.rindex(b"\n", 0, len(raw) - 1) + 1])          # truncated at a row boundary
    (tmp_path / "bad.csv.meta.json").write_text(json.dumps(meta))
    with pytest.raises(ScheduleError, match="checksum mismatch.*truncated or edited"):
        GainSchedule.from_csv(p, law="scas-c0")
    p.write_bytes(raw)
    (tmp_path / "bad.csv.meta.json").write_text(json.dumps(edit_meta(signals=["alpha", "integrator"])))
    with pytest.raises(ScheduleError, match="metadata checksum mismatch"):
        GainSchedule.from_csv(p, law="scas-c0")
    (tmp_path / "bad.csv.meta.json").unlink()
    with pytest.raises(ScheduleError, match="sidecar bad.csv.meta.json not found"):
        GainSchedule.from_csv(p, law="scas-c0")
    p.write_text("# meta: {\"schema\": \"b1ctrl-gain-schedule/2\"}\nalpha_com_deg\n1\n")
    with pytest.raises(ScheduleError, match="schema 'b1ctrl-gain-schedule/2' is no longer supported.*regenerate"):
        GainSchedule.from_csv(p, law="scas-c0")
    with pytest.raises(ScheduleError, match="for law 'scas-c0', not 'scas-c1'"):
        GainSchedule.from_csv(tmp_path / "ok.csv", law="scas-c1")
    with pytest.raises(ScheduleError, match="not found"):
        GainSchedule.from_csv(tmp_path / "missing.csv")


# ---- CLI ------------------------------------------------------------------------------------------
def _eigs_from_json(out):
    d = json.loads(out)
    assert {"states", "inputs", "outputs", "A", "B", "C", "D", "trim"} <= set(d)
    return np.linalg.eigvals(np.array(d["A"])), d


def test_cli_schedule_then_linearize_c0(tmp_path, capsys):
    f = tmp_path / "c0.csv"
    assert main(["schedule", "--law", "scas-c0", "--design", "C0", "--out", str(f), "--step", "1", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["n_breakpoints"] == 31 and s["max_eig_rel_err"] < 1e-8
    assert main(["linearize", "--config", "C0", "--law", "scas-c0", "--schedule", str(f), "--alpha-com", "5",
                 "--json"]) == 0
    ev, d = _eigs_from_json(capsys.readouterr().out)
    assert d["states"] == ["alpha", "q", "delta_sht", "integrator"] and d["inputs"] == ["alpha_com"]
    assert np.max(match(ev, np.array([-1.5 + 1.5j, -1.5 - 1.5j, -1.0]))) < 1e-8
    for k in ("alpha_deg", "alpha_com_deg", "delta_sht_deg", "q_degps"):
        assert isinstance(d["trim"][k], float)
    assert d["trim"]["alpha_deg"] == pytest.approx(5.0)


def test_cli_schedule_then_linearize_c1(tmp_path, capsys):
    f = tmp_path / "c1.csv"
    assert main(["schedule", "--law", "scas-c1", "--design", "C1", "--out", str(f), "--alpha-min", "0",
                 "--alpha-max", "10", "--step", "1"]) == 0
    assert "wrote" in capsys.readouterr().out
    assert main(["linearize", "--config", "C1", "--law", "scas-c1", "--schedule", str(f), "--alpha-com", "4",
                 "--json"]) == 0
    ev, d = _eigs_from_json(capsys.readouterr().out)
    t = np.array([-1.5 + 1.5j, -0.52 + 12.4j, -2.67 + 17.8j, -0.44 + 21.2j, -0.30 + 22.0j])
    t = np.concatenate([t, t.conj(), [-scas.VANE_WASHOUT, -1.0]])
    assert np.max(match(ev, t)) < 1e-8 and len(d["states"]) == 14


def test_cli_linearize_c2_and_modes(capsys):
    assert main(["linearize", "--config", "C2", "--law", "scas-c0", "--alpha-com", "5", "--json"]) == 0
    ev, d = _eigs_from_json(capsys.readouterr().out)
    assert len(d["states"]) == 12 and d["trim"]["alpha_deg"] == pytest.approx(5.0)
    assert main(["modes", "--config", "C2", "--law", "scas-c1", "--alpha-com", "10", "--json"]) == 0
    m = json.loads(capsys.readouterr().out)
    assert len(m["modes"]) > 0 and m["trim"]["alpha_com_deg"] == 10.0


def test_cli_errors(tmp_path, capsys):
    assert main(["linearize", "--law", "scas-c0"]) == 2
    assert "--alpha-com" in capsys.readouterr().err
    assert main(["linearize", "--law", "scas-c0", "--alpha-com", "3", "--schedule", str(tmp_path / "no.csv")]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["schedule", "--law", "scas-c1", "--design", "C0"]) == 2
    assert "flexible" in capsys.readouterr().err
    assert main(["schedule", "--law", "scas-c0", "--alpha-min", "5", "--alpha-max", "0"]) == 2
    assert "alpha-max" in capsys.readouterr().err
