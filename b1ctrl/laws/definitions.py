"""Stability and control augmentation (SCAS) laws of the paper, Sec. V.A-B, by eigenstructure assignment.

Two idealized laws, both with the commanded angle of attack ``alpha_com`` as pilot input:

**SCAS-C0** (Sec. V.A, Fig. 12) — tail only, rigid-body-state feedback::

    delta_sht_cmd = -K_alpha alpha - K_q q + K_i xi,        xi_dot = alpha_com - alpha
    delta_sht     = 20/(s+20) delta_sht_cmd                  (actuator, unit DC gain)

In the ``u = -K y`` convention of :mod:`b1ctrl.laws.ea`: ``y = [alpha, q, integrator]`` and
``K = [K_alpha, K_q, -K_i]``. The paper prints the actuator as ``s/(s+20)``, a washout that would
block the trim deflection; a unit-DC-gain lag ``20/(s+20)`` is what is meant and what is used. Three
gains place three eigenvalues (output feedback): the short period at ``-1.50 +- 1.50i`` (Table 4)
and the integrator mode at ``-1.0`` (:data:`INTEGRATOR_EIG`; the paper does not give it: slower
than the short period, a decade away from the actuator). The fourth (actuator) eigenvalue is
unconstrained, as in the paper, and reported.

**SCAS-C1** (Sec. V.B) — tail and control vanes (``50/(s+50)``) with a scheduled trim
feed-forward and a washout ``s/(s+VANE_WASHOUT)`` in the vane command::

    u_cmd = u_trim(alpha_com) - K(alpha_com) (y - y_trim(alpha_com))
    delta_cv_cmd_to_actuator = u_cmd[cv] - z,   z_dot = w_w (u_cmd[cv] - z)     (washout)

with ``y = [alpha, q, eta_1..4, eta_1..4_dot, z, integrator]`` (the paper's "full-state feedback
including the generalized displacements"; the rates eta_dot are needed too, since with only the
displacements 2 inputs x 7 signals cannot place the elastic eigenvalues plus the rigid ones).
``u_trim``, ``y_trim`` are the C1 open-loop trim at ``alpha = alpha_com`` with ``delta_cv = 0``
(the tail trims, integrator and washout references 0): on C1 that trim *is* the closed-loop
equilibrium. The washout has zero DC gain, so ``delta_cv = 0`` at every equilibrium on every
configuration (flown on C2 the integrator and the tail take up the residual trim error). Without
both, one integrator and two effectors let the gains choose the trim split, and the vanes carried
+165..-339 deg of trim. The feed-forward terms depend on ``alpha_com`` only, so the Jacobian is
still ``A - B K C``.
The actuator states are **not** fed back (they are not sensed in an idealized SCAS either), so the
two actuator eigenvalues are unconstrained. Twelve eigenvalues are assigned by output feedback:
Table 4 (short period, four elastic pairs), the washout mode at ``-VANE_WASHOUT`` and the integrator
at ``-1.0``. The two-input freedom shapes the eigenvectors (Sec. V.B):

* elastic modes: zero pitch-rate component (``zero_outputs`` on ``q``), met exactly;
* short period: desired vector ``alpha = 1, eta = eta_dot = 0`` (minimal elastic content), in the
  least-squares sense (the residual is stored in the schedule);
* integrator: desired vector ``integrator = 1, eta = eta_dot = 0``, least squares.

Closed-loop state order (any configuration)::

    [alpha, q, eta_1..N, eta_1..N_dot, delta_sht, (delta_cv, delta_cv_washout), integrator]

— the aircraft states first (:attr:`b1ctrl.aircraft.model.Aircraft.states`), then the actuator and
washout states of the law, then the integrator ``xi = int (alpha_com - alpha) dt`` (rad s). SCAS-C0 holds
``delta_cv = 0`` (no vane actuator state). Flying a law on another configuration than its design
one simply leaves the aircraft states that are not among its signals unfed (SCAS-C0 on C1/C2:
the eta states are not fed back).

Design trim. Integral action makes ``alpha = alpha_com`` at every closed-loop equilibrium. The
design linearization is taken at the closed-loop equilibrium itself: for SCAS-C0 that is the
open-loop trim at ``alpha = alpha_com`` (``delta_sht`` trimmed, the integrator supplying it, as in
Fig. 12: no feed-forward); for SCAS-C1 it is the open-loop trim with ``delta_cv = 0``, which the
feed-forward makes the equilibrium for any K. Hence the closed-loop Jacobian at the breakpoints
has exactly the assigned eigenvalues.

Gains are scheduled on ``alpha_com`` only (see :mod:`b1ctrl.laws.schedule` for why), either from a
:class:`~b1ctrl.laws.schedule.GainSchedule` (look-up tables, interpolated) or computed on the fly at
each ``alpha_com`` (the paper's quasi-continuous scheme within AUTO).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from b1ctrl.errors import InputError

__all__ = ["ControlLaw", "LAWS", "INTEGRATOR_EIG", "VANE_WASHOUT", "SP_TARGET", "FLEX_TARGETS", "FLEX_TARGETS_C2", "FLEX_TARGETS_RB", "RB_DESIGN_STIFFNESS", "DEFAULT_RANGE_DEG",
           "DEFAULT_STEP_DEG", "get_law"]

#: Short-period target, Table 4 (Cooper-Harper level 1: w_n = 2.12 rad/s, zeta = 0.70).
SP_TARGET = complex(-1.50, 1.50)
#: Elastic-mode targets, Table 4 (modes 1-4 of C1 without SCAS at cruise).
FLEX_TARGETS = (complex(-0.52, 12.4), complex(-2.67, 17.8), complex(-0.44, 21.2), complex(-0.30, 22.0))
#: Elastic-mode targets of SCAS-C2 (docs/control_laws.md): the C2 modes without SCAS at the cruise
#: condition (alpha = 1.15 deg, as Table 4 takes C1's), omega_n kept, damping raised to at least
#: 0.05 (mode 3, zeta 0.009 open loop, is the one the paper finds under-damped on C2 + SCAS-C1) and
#: mode 4 to 0.07 so that the two nearly coincident 11.1 rad/s pairs are not assigned one repeated
#: eigenvalue (which would make the eigenvector matrix ill-conditioned). Mode 2 keeps its 0.22.
FLEX_TARGETS_C2 = (complex(-0.33, 6.54), complex(-2.36, 10.41), complex(-0.56, 11.10), complex(-0.78, 11.06))
#: SCAS-RB: design stiffness (C1 x k_d) and elastic targets, chosen by ``studies/design_scas_rb.py``
#: (exhaustive search over k_d, the damping floor, the integrator eigenvalue and the zero-pitch-rate
#: requirement; score = worst single-loop margin at the actuator inputs over k in [0.4, 1.0] and
#: alpha_com -10..20 deg relative to 6 dB / 45 deg). Targets: the C1 x 0.5 modes without SCAS at
#: cruise, omega_n kept, damping raised to at least 0.05. See docs/control_laws.md.
RB_DESIGN_STIFFNESS = 0.5
FLEX_TARGETS_RB = (complex(-0.328, 6.552), complex(-2.36, 10.412), complex(-0.556, 11.11), complex(-0.554, 11.072))
#: Integrator eigenvalue (1/s). Not given in the paper: chosen slower than the short period
#: (|Re| 1.5) so that alpha_com tracking is dominated by a first-order lag of ~1 s, and a decade
#: below the actuators (20 and 50 rad/s) so that the unconstrained actuator roots stay clear.
INTEGRATOR_EIG = -1.0
#: Corner frequency of the SCAS-C1 vane-command washout s/(s+w), rad/s; its closed-loop mode is
#: placed at -w. Below the short period (2.1 rad/s) and the elastic modes (12-22 rad/s), which the
#: vanes act on, and below the integrator (1 rad/s) so that steady trim is left to the tail.
VANE_WASHOUT = 0.5
#: Default alpha_com grid of the schedules, deg (Sec. V.C: target range -10..20 deg).
DEFAULT_RANGE_DEG = (-10.0, 20.0)
DEFAULT_STEP_DEG = 0.25


@dataclass(frozen=True)
class ControlLaw:
    """Static description of a SCAS law.

    Attributes
    ----------
    name : str
    design_config : str
        Configuration the paper designs the law on.
    actuators : tuple of (state name, plant input index, bandwidth rad/s)
        First-order unit-DC-gain actuators ``w/(s+w)``, commanded by ``<state>_cmd``.
    elastic_feedback : bool
        Whether eta and eta_dot are fed back.
    washouts : tuple of (actuator index, w rad/s)
        Command channels with a washout ``s/(s+w)`` (state ``<actuator>_washout``, fed back and its
        mode placed at ``-w``): the channel's surface deflection is zero at every equilibrium.
    flex_targets : tuple of complex
        Elastic-mode eigenvalue targets (upper half plane, mode 1..N): Table 4 for SCAS-C1,
        :data:`FLEX_TARGETS_C2` for SCAS-C2.
    design_stiffness : float or None
        Design on ``design_config`` with its modal frequencies scaled by this factor (SCAS-RB:
        C1 x k_d); None for the configuration itself.
    elastic_zero : tuple of str
        States required to be zero in the elastic eigenvectors (Sec. V.B: ``("q",)``, no pitch
        rate in the elastic modes); empty: the two-input freedom goes to conditioning instead.
    rigid_zero : tuple of str
        States required to be zero in the short-period and integrator eigenvectors (e.g.
        ``("delta_cv",)``: the tail alone flies the rigid body); default none.
    trim_feedforward : bool
        Whether the law schedules a trim feed-forward, ``u_cmd = u_trim - K (y - y_trim)`` with the
        design-configuration open-loop trim (``delta_cv = 0``) at ``alpha = alpha_com`` (SCAS-C1),
        or the integrator supplies the trim, ``u_cmd = -K y`` (SCAS-C0, Fig. 12).
    """

    name: str
    design_config: str
    actuators: tuple
    elastic_feedback: bool
    trim_feedforward: bool = False
    washouts: tuple = ()
    flex_targets: tuple = FLEX_TARGETS
    design_stiffness: float | None = None
    elastic_zero: tuple = ("q",)
    rigid_zero: tuple = ()

    @property
    def commands(self) -> list:
        """Command (input) names, rows of K."""
        return [f"{a[0]}_cmd" for a in self.actuators]

    def signals(self, n_modes: int) -> list:
        """Fed-back signals (columns of K) for an aircraft with ``n_modes`` elastic modes."""
        s = ["alpha", "q"]
        if self.elastic_feedback:
            s += [f"eta{i + 1}" for i in range(n_modes)] + [f"eta{i + 1}_dot" for i in range(n_modes)]
        s += [f"{self.actuators[j][0]}_washout" for j, _ in self.washouts]
        return s + ["integrator"]

    def targets(self, n_modes: int, integrator_eig: float = INTEGRATOR_EIG):
        """Requested eigenvalues and their labels (short period first, then elastic, integrator)."""
        lam = [SP_TARGET, SP_TARGET.conjugate()]
        lab = ["short period", "short period"]
        if self.elastic_feedback:
            if n_modes != len(self.flex_targets):
                raise InputError(f"{self.name} places {len(self.flex_targets)} elastic modes but the "
                                 f"design configuration has {n_modes}")
            for i, t in enumerate(self.flex_targets):
                lam += [t, t.conjugate()]
                lab += [f"elastic {i + 1}"] * 2
        for j, w in self.washouts:
            lam.append(complex(-w, 0.0))
            lab.append(f"{self.actuators[j][0]} washout")
        lam.append(complex(integrator_eig, 0.0))
        lab.append("integrator")
        return np.array(lam), lab


LAWS = {
    "scas-c0": ControlLaw("scas-c0", "C0", (("delta_sht", 0, 20.0),), False),
    "scas-c1": ControlLaw("scas-c1", "C1", (("delta_sht", 0, 20.0), ("delta_cv", 1, 50.0)), True, True,
                          ((1, VANE_WASHOUT),)),
    # the paper's suggested improvement (Sec. V.D, Conclusions): the SCAS-C1 structure designed on C2
    "scas-c2": ControlLaw("scas-c2", "C2", (("delta_sht", 0, 20.0), ("delta_cv", 1, 50.0)), True, True,
                          ((1, VANE_WASHOUT),), FLEX_TARGETS_C2),
    # robust to the stiffness family k in [0.4, 1.0] (issue 12): the same structure, free EA
    # parameters chosen for the worst-case margins over the family
    "scas-rb": ControlLaw("scas-rb", "C1", (("delta_sht", 0, 20.0), ("delta_cv", 1, 50.0)), True, True,
                          ((1, VANE_WASHOUT),), FLEX_TARGETS_RB, RB_DESIGN_STIFFNESS),
}


def get_law(law) -> ControlLaw:
    """The :class:`ControlLaw` of a name (``"scas-c0"``, ``"scas-c1"``) or the law itself.

    Parameters
    ----------
    law : str or ControlLaw
        A key of :data:`LAWS` (``"scas-c0"``, ``"scas-c1"``, ``"scas-c2"``, ...) or a law object
        (returned unchanged).
    """
    if isinstance(law, ControlLaw):
        return law
    key = str(law).lower()
    if key not in LAWS:
        raise InputError(f"unknown control law {law!r}; choose one of {', '.join(LAWS)}")
    return LAWS[key]




