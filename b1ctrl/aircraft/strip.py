"""Quasi-steady linearized strip theory for the elastic coefficients of Eqs. (4)-(6).

After Waszak & Schmidt (1988, J. Aircraft 25(6):563-571): every lifting surface is cut into
streamwise strips; each strip carries the lift of its local angle of attack, and the loads are
summed into the normal force, the pitching moment and (by virtual work through the mode
displacements) the generalized forces. The derivation, sign conventions and assumptions are in
``docs/elastic_coupling.md``; the short version (x forward of the c.g., phi up, z down)::

    alpha_k = (1 - eps_k) alpha + tau_k^sht delta_sht + tau_k^cv delta_cv
              - (2 x_k / c) q^ + eps_k (2 l_k / c) alpha_dot^
              + sum_j phi'_jk eta_j - sum_j (2 phi_jk / c) eta_dot_j^          (per-unit rates ^ = (.) c/(2V))
    L_k = qbar a_k dA_k alpha_k                       (up)
    C_Z = -sum L_k / (qbar S),  C_M = sum L_k x_k / (qbar S c),  C^eta_i = sum phi_ik L_k / (qbar S c)

Two layers:

* :func:`strip_coefficients` — the generator proper on plain arrays (strip positions, areas, lift
  slopes, controls, downwash, mode values and slopes); hand-checkable;
* :func:`build_strips` / :func:`generate` — a JSON aircraft description (planform panels,
  lumped masses, parametric mode shapes normalised to the datum and scaled to the Table 1
  generalized masses) turned into strips, then into the coefficients, with the "jig" constant
  ``C_0^eta`` that makes the modal loads vanish at a reference trim (label A of Fig. 10).

:func:`elastic_table_columns` / :func:`write_elastic_table` write the ``aero_elastic.csv`` format of
:mod:`b1ctrl.aircraft.datafiles`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from b1ctrl.aircraft.datafiles import write_csv_table
from b1ctrl.errors import DataError, InputError

__all__ = [
    "StripSet",
    "ElasticCoefficients",
    "strip_coefficients",
    "build_strips",
    "mode_values",
    "generalized_masses",
    "load_description",
    "jig_constants",
    "generate",
    "elastic_table_columns",
    "write_elastic_table",
    "RIGID_VARS",
]

#: generalized-force columns other than eta / eta_dot, in the order of the data format
RIGID_VARS = ("const", "alpha", "delta_sht", "delta_cv", "q", "alpha_dot")


@dataclass
class StripSet:
    """Strips of all lifting surfaces (both sides of a symmetric surface lumped in one strip).

    Attributes
    ----------
    x : ndarray (k,)
        Strip load point (quarter chord), m forward of the c.g.
    area : ndarray (k,)
        Strip area ``dA_k`` (both sides), m^2.
    lift_slope : ndarray (k,)
        Local lift-curve slope ``a_k`` used in ``L = qbar a dA alpha``, 1/rad (any sweep
        correction already applied).
    tau_sht, tau_cv : ndarray (k,)
        Control effectiveness d(alpha_k)/d(delta) of delta_sht / delta_cv (0 on other strips).
    deps : ndarray (k,)
        Downwash gradient d(eps)/d(alpha) at the strip (0 except on the tail).
    lag : ndarray (k,)
        Downwash travel distance ``l_k`` (m) of the lag term ``eps_k l_k alpha_dot / V``.
    phi : ndarray (n_modes, k)
        Mode displacement at the strip, m per unit eta, positive up.
    dphi : ndarray (n_modes, k)
        Streamwise mode slope d(phi)/dx at the strip (x forward), rad per unit eta; a positive
        slope raises the leading edge, i.e. increases the local angle of attack.
    surface : list of str
        Surface name of every strip.
    """

    x: np.ndarray
    area: np.ndarray
    lift_slope: np.ndarray
    tau_sht: np.ndarray
    tau_cv: np.ndarray
    deps: np.ndarray
    lag: np.ndarray
    phi: np.ndarray
    dphi: np.ndarray
    surface: list

    @property
    def n_modes(self) -> int:
        return int(self.phi.shape[0])


@dataclass
class ElasticCoefficients:
    """All coefficients of Eqs. (4)-(6) produced by the strip model (per rad; rates per unit c/(2V)).

    Attributes
    ----------
    Z, M : dict
        ``{"eta": (n,), "eta_dot": (n,)}`` — C_Z_eta_i, C_Z_eta_dot_i, C_M_eta_i, C_M_eta_dot_i.
    G : ndarray (n, 6 + 2n)
        Generalized-force rows, columns ``const, alpha, delta_sht, delta_cv, q, alpha_dot,
        eta_1..n, eta_1..n_dot`` (Eq. 6).
    rigid : dict
        Strip-theory rigid derivatives (``CZ_alpha``, ``CM_q`` ...), for plausibility checks against
        the rigid table; not written to the elastic file (the rigid table supplies them).
    """

    Z: dict
    M: dict
    G: np.ndarray
    rigid: dict

    @property
    def n_modes(self) -> int:
        return int(self.G.shape[0])


def strip_coefficients(strips: StripSet, c: float, S: float, incidence=None) -> ElasticCoefficients:
    """Coefficients of Eqs. (4)-(6) from strips (quasi-steady linearized strip theory).

    Parameters
    ----------
    strips : StripSet
    c : float
        Reference chord, m.
    S : float
        Reference area, m^2.
    incidence : array_like (k,), optional
        Strip incidence alpha_0k (rad) giving the constant column ``C_0^eta``; zero if None
        (:func:`jig_constants` replaces it by the jig condition).

    Returns
    -------
    ElasticCoefficients
    """
    s = strips
    k = s.x.size
    for name in ("area", "lift_slope", "tau_sht", "tau_cv", "deps", "lag"):
        if getattr(s, name).shape != (k,):
            raise InputError(f"strip array '{name}' must have shape ({k},)")
    if s.phi.shape != s.dphi.shape or s.phi.shape[1] != k:
        raise InputError("strip mode arrays phi/dphi must both have shape (n_modes, n_strips)")
    nm = s.n_modes
    inc = np.zeros(k) if incidence is None else np.asarray(incidence, dtype=float)
    w = s.lift_slope * s.area  # lift per qbar per rad of local angle, m^2
    # d(alpha_k)/d(variable), one row per variable (derivation: docs/elastic_coupling.md)
    dal = {
        "const": inc,
        "alpha": 1.0 - s.deps,
        "delta_sht": s.tau_sht,
        "delta_cv": s.tau_cv,
        "q": -2.0 * s.x / c,  # nose-up q raises a forward strip: relative wind from above
        "alpha_dot": 2.0 * s.deps * s.lag / c,  # the tail still sees the older, smaller downwash
    }
    d_eta = s.dphi  # (nm, k): elastic streamwise rotation
    d_etad = -2.0 * s.phi / c  # upward strip velocity phi*eta_dot -> relative wind from above

    def cz(d):
        return -(d * w).sum(axis=-1) / S

    def cm(d):
        return (d * w * s.x).sum(axis=-1) / (S * c)

    def cg(d):  # generalized force: virtual work of the (upward) strip lift through phi_i
        return (s.phi * (d * w)[..., None, :]).sum(axis=-1) / (S * c)

    Z = {"eta": cz(d_eta), "eta_dot": cz(d_etad)}
    M = {"eta": cm(d_eta), "eta_dot": cm(d_etad)}
    G = np.zeros((nm, 6 + 2 * nm))
    for j, v in enumerate(RIGID_VARS):
        G[:, j] = cg(dal[v])
    # C_eta_j^eta_i = sum phi_i a dA phi'_j / (S c): rows i, columns j
    G[:, 6:6 + nm] = (s.phi[:, None, :] * (d_eta * w)[None, :, :]).sum(axis=-1) / (S * c)
    G[:, 6 + nm:] = (s.phi[:, None, :] * (d_etad * w)[None, :, :]).sum(axis=-1) / (S * c)
    rigid = {}
    for v in ("alpha", "delta_sht", "delta_cv", "q", "alpha_dot"):
        rigid[f"CZ_{v}"] = float(cz(dal[v]))
        rigid[f"CM_{v}"] = float(cm(dal[v]))
    return ElasticCoefficients(Z=Z, M=M, G=G, rigid=rigid)


# ------------------------------------------------------------------------------------------
# description -> strips
# ------------------------------------------------------------------------------------------
def load_description(path) -> dict:
    """Read a strip-model aircraft description (JSON, schema ``b1ctrl-strip/1``)."""
    from b1ctrl.fileio import read_json

    path = Path(path)
    desc = read_json(path)
    if desc.get("schema") != "b1ctrl-strip/1":
        raise DataError(f"{path.name}: key 'schema' must be 'b1ctrl-strip/1'")
    for key in ("reference", "surfaces", "structure", "modes"):
        if key not in desc:
            raise DataError(f"{path.name}: missing key '{key}'")
    return desc


class _Fuselage:
    """Fuselage line displacement phi_F(x): natural cubic spline through the mode's knot values."""

    def __init__(self, knots_x, values):
        from scipy.interpolate import CubicSpline

        order = np.argsort(knots_x)
        self.sp = CubicSpline(np.asarray(knots_x, float)[order], np.asarray(values, float)[order],
                              bc_type="natural", extrapolate=True)
        self.d1 = self.sp.derivative(1)

    def __call__(self, x):
        return self.sp(x), self.d1(x)


def _mode_shape(desc, mode, xs, ys, on_wing):
    """Datum-normalised mode shape f (f(datum) = 1) and its x-slope at points (xs, ys).

    Fuselage line: natural cubic spline through the knot values. Wing: the root section moves
    with the fuselage at the attachment (plunge + rotation) and the swept beam adds bending
    ``B(s)``, ``s`` measured along the elastic axis (so the chord is rigid perpendicular to the
    axis); its streamwise slope is ``-sin(Lambda) dB/ds``: upward bending of a swept-back wing
    washes out the aft, outboard sections.
    """
    ref, st = desc["reference"], desc["structure"]
    kx = np.asarray(st["fuselage_knots_x_m"], dtype=float)
    vals = np.asarray(mode["fuselage_values"], dtype=float)
    if vals.size != kx.size:
        raise DataError(f"mode '{mode.get('name')}': {vals.size} fuselage values for {kx.size} knots")
    idat = int(np.argmin(np.abs(kx - ref["x_datum_m"])))
    if abs(kx[idat] - ref["x_datum_m"]) > 1e-9 or abs(vals[idat] - 1.0) > 1e-12:
        raise DataError(f"mode '{mode.get('name')}': the shape must be normalised to the datum "
                        "(a fuselage knot at x_datum_m with value 1)")
    ea = st["wing_elastic_axis"]
    xr, lam = float(ea["x_root_m"]), math.radians(float(ea["sweep_deg"]))
    s_ref = float(ea["semispan_m"]) / math.cos(lam)
    fus = _Fuselage(kx, vals)
    f, df = fus(xs)
    f0, df0 = fus(xr)
    sw = np.clip(-(xs - xr) * math.sin(lam) + ys * math.cos(lam), 0.0, None)
    B = np.zeros_like(xs)
    dB = np.zeros_like(xs)
    for p, b in zip(mode.get("wing_bending_powers", [2, 3]), mode.get("wing_bending", [])):
        B += b * (sw / s_ref) ** p
        dB += b * p * (sw / s_ref) ** (p - 1) / s_ref
    fw = f0 + df0 * (xs - xr) + B
    dfw = df0 - math.sin(lam) * dB
    return np.where(on_wing, fw, f), np.where(on_wing, dfw, df)


def _mass_points(desc):
    st = desc["structure"]
    xs, ys, ms, wing = [], [], [], []
    for p in st["fuselage_masses"]:
        xs.append(p["x_m"]), ys.append(0.0), ms.append(p["mass_kg"]), wing.append(False)
    ea = st["wing_elastic_axis"]
    lam = math.radians(ea["sweep_deg"])
    for p in st["wing_masses"]:  # lumped on the elastic axis, both sides together
        xs.append(ea["x_root_m"] - p["y_m"] * math.tan(lam)), ys.append(p["y_m"]), ms.append(p["mass_kg"])
        wing.append(True)
    return np.array(xs), np.array(ys), np.array(ms), np.array(wing)


def mode_values(desc, xs, ys, on_wing, scales=None):
    """Mode displacements and x-slopes (n_modes, k) at points, mass-normalised.

    Parameters
    ----------
    desc : dict
        Description (see ``b1ctrl/data/b1/b1_description.json``).
    xs, ys : array_like
        Point coordinates, m (x forward of the c.g., y spanwise).
    on_wing : array_like of bool
        Points carried by the wing beam (else by the fuselage line).
    scales : sequence, optional
        Mass-scaling factors ``k_i``; computed by :func:`generalized_masses` if None.

    Returns
    -------
    phi, dphi : ndarray (n_modes, k)
    """
    xs = np.asarray(xs, dtype=float)
    ys = np.asarray(ys, dtype=float)
    on_wing = np.asarray(on_wing, dtype=bool)
    if scales is None:
        scales = generalized_masses(desc)["scale"]
    phis, dphis = [], []
    for mode, kf in zip(desc["modes"], scales):
        f, df = _mode_shape(desc, mode, xs, ys, on_wing)
        phis.append(kf * f)
        dphis.append(kf * df)
    return np.array(phis), np.array(dphis)


def generalized_masses(desc) -> dict:
    """Mass scaling of the datum-normalised shapes to the target generalized masses (Table 1).

    ``phi_i = k_i f_i`` with ``f_i(datum) = 1`` and ``k_i = sqrt(m_i / sum_n m_n f_i(n)^2)`` over the
    lumped masses, so that ``sum_n m_n phi_i(n)^2 = m_i`` exactly; a unit ``eta_i`` then moves the
    datum by ``k_i`` metres (reported). The target is ``mode['generalized_mass_kgm2']``.

    Returns
    -------
    dict
        ``scale`` (k_i, m per unit eta at the datum), ``generalized_mass_kgm2`` (as reached),
        ``mean_axis_residuals`` (``sum m phi`` in kg m and ``sum m phi x`` in kg m^2: nonzero when the
        assumed shapes are not exactly orthogonal to the rigid-body motions), and ``mass_kg``,
        ``cg_x_m``, ``Iyy_kgm2`` of the lumped-mass model.
    """
    xs, ys, ms, wing = _mass_points(desc)
    scales, reached, lin, ang = [], [], [], []
    for mode in desc["modes"]:
        f, _ = _mode_shape(desc, mode, xs, ys, wing)
        target = float(mode["generalized_mass_kgm2"])
        m_f = float((ms * f ** 2).sum())
        if not (target > 0 and m_f > 0):
            raise DataError(f"mode '{mode.get('name')}': generalized mass target {target:g} or shape norm {m_f:g} "
                            "is not positive")
        kf = math.sqrt(target / m_f)
        phi = kf * f
        scales.append(kf)
        reached.append(float((ms * phi ** 2).sum()))
        lin.append(float((ms * phi).sum()))
        ang.append(float((ms * phi * xs).sum()))
    xc = float((ms * xs).sum() / ms.sum())
    return {
        "scale": scales,
        "generalized_mass_kgm2": reached,
        "mean_axis_residuals": {"sum_m_phi_kgm": lin, "sum_m_phi_x_kgm2": ang},
        "mass_kg": float(ms.sum()),
        "cg_x_m": xc,
        "Iyy_kgm2": float((ms * (xs - xc) ** 2).sum()),
    }


def _panel_strips(surf):
    """Cut a trapezoidal panel (root at y_root, straight leading edge) into equal-width strips."""
    n = int(surf["n_strips"])
    y0, span = float(surf.get("y_root_m", 0.0)), float(surf["semispan_m"])
    cr, ct = float(surf["root_chord_m"]), float(surf["tip_chord_m"])
    lam = math.radians(float(surf["le_sweep_deg"]))
    edges = np.linspace(0.0, span, n + 1)
    ym = 0.5 * (edges[1:] + edges[:-1])
    dy = np.diff(edges)
    chord = cr + (ct - cr) * ym / span
    x_le = float(surf["x_le_root_m"]) - ym * math.tan(lam)
    x_qc = x_le - 0.25 * chord
    factor = 2.0 if surf.get("symmetric", True) else 1.0
    area = factor * chord * dy
    # quarter-chord sweep, for the optional simple-sweep correction of the section slope
    lam_qc = math.atan(math.tan(lam) - (cr - ct) / (4.0 * span))
    a = float(surf["lift_slope_per_rad"]) * np.ones(n)
    if surf.get("sweep_correction", "none") == "cos":
        a = a * math.cos(lam_qc)
    elif surf.get("sweep_correction", "none") != "none":
        raise DataError(f"surface '{surf['name']}': sweep_correction must be 'none' or 'cos'")
    return x_qc, y0 + ym, area, a


def build_strips(desc) -> StripSet:
    """Strips of all surfaces of a description, with mass-normalised mode values and slopes."""
    xs, ys, area, a, tsht, tcv, deps, lag, wing, names = ([] for _ in range(10))
    for surf in desc["surfaces"]:
        x, y, dA, ak = _panel_strips(surf)
        n = x.size
        ctl = surf.get("control") or {}
        tau = float(ctl.get("tau", 0.0))
        dw = surf.get("downwash") or {}
        xs.append(x), ys.append(y), area.append(dA), a.append(ak)
        tsht.append(np.full(n, tau if ctl.get("input") == "delta_sht" else 0.0))
        tcv.append(np.full(n, tau if ctl.get("input") == "delta_cv" else 0.0))
        deps.append(np.full(n, float(dw.get("deps_dalpha", 0.0))))
        # downwash is shed at the wing load point and reaches the strip after (x_src - x_k)/V
        lag.append(np.clip(float(dw.get("source_x_m", 0.0)) - x, 0.0, None) if dw else np.zeros(n))
        wing.append(np.full(n, surf.get("structure", "fuselage") == "wing"))
        names += [surf["name"]] * n
    cat = np.concatenate
    X, Y, W = cat(xs), cat(ys), cat(wing)
    phi, dphi = mode_values(desc, X, Y, W)
    return StripSet(x=X, area=cat(area), lift_slope=cat(a), tau_sht=cat(tsht), tau_cv=cat(tcv), deps=cat(deps),
                    lag=cat(lag), phi=phi, dphi=dphi, surface=names)


def jig_constants(coef: ElasticCoefficients, alpha_rad: float, delta_sht_rad: float, q_radps: float,
                  chat_s: float, delta_cv_rad: float = 0.0) -> np.ndarray:
    """``C_0^eta`` that makes every modal load vanish at a reference trim with eta = 0 (point A).

    The rigid tables describe the aircraft in its reference (flying) shape; the modal coordinates
    measure the deflection from it, so the aeroelastic load must be zero at the trim where that
    shape is flown: ``C_0 + C_alpha a_A + C_dsht d_A + C_dcv dcv_A + C_q q_A c/(2V) = 0`` (Eq. 6,
    alpha_dot = eta = eta_dot = 0). Then the rigid trim at A is also a flexible trim of every
    configuration, whatever its frequencies (Fig. 10, label A).
    """
    G = coef.G
    return -(G[:, 1] * alpha_rad + G[:, 2] * delta_sht_rad + G[:, 3] * delta_cv_rad + G[:, 4] * chat_s * q_radps)


def generate(desc, *, jig_trim=None, chat_s=None) -> ElasticCoefficients:
    """Coefficients of a description; the constant column from the jig condition if given.

    Parameters
    ----------
    desc : dict
        Strip-model description (:func:`load_description`).
    jig_trim : (alpha_rad, delta_sht_rad, q_radps) or None
        Reference trim A at which the modal loads vanish (:func:`jig_constants`); if None the
        constant column comes from the strip incidences (zero unless given).
    chat_s : float
        ``c / (2 V)`` of the flight condition, s (needed with ``jig_trim``).
    """
    ref = desc["reference"]
    strips = build_strips(desc)
    coef = strip_coefficients(strips, float(ref["c_m"]), float(ref["S_m2"]))
    if jig_trim is not None:
        if chat_s is None:
            raise InputError("chat_s (= c/(2V), s) is needed with jig_trim")
        a, d, q = jig_trim
        coef.G[:, 0] = jig_constants(coef, a, d, q, chat_s)
    return coef


def elastic_table_columns(coef: ElasticCoefficients):
    """Columns and units of the ``aero_elastic.csv`` format (rows Z, M, eta1..n)."""
    nm = coef.n_modes
    eta = [f"eta{i + 1}" for i in range(nm)]
    etad = [f"eta{i + 1}_dot" for i in range(nm)]
    rows = ["Z", "M"] + eta
    cols = {"equation": rows}
    units = {"equation": ""}
    for j, v in enumerate(RIGID_VARS):
        cols[v] = [None, None] + list(coef.G[:, j])  # Z/M rigid terms come from the rigid table
        units[v] = "1" if v == "const" else "1/rad"
    for j, v in enumerate(eta):
        cols[v] = [coef.Z["eta"][j], coef.M["eta"][j]] + list(coef.G[:, 6 + j])
        units[v] = "1"
    for j, v in enumerate(etad):
        cols[v] = [coef.Z["eta_dot"][j], coef.M["eta_dot"][j]] + list(coef.G[:, 6 + nm + j])
        units[v] = "1"
    return cols, units


def write_elastic_table(path, coef: ElasticCoefficients, comments=()):
    """Write ``aero_elastic.csv`` atomically (format: :mod:`b1ctrl.aircraft.datafiles`)."""
    cols, units = elastic_table_columns(coef)
    return write_csv_table(path, cols, units, comments=comments, fmt="{:.15g}")
