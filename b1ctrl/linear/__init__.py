"""Linear analysis at operating points, on python-control systems.

* :func:`linearize` — named ``control.StateSpace`` of any model that follows the model protocol
  (an :class:`~b1ctrl.aircraft.Aircraft` at a trim point, a closed loop at an ``alpha_com``);
* :func:`modes` — modal table (eigenvalue, w_n, zeta, period, mode identity from participation);
* :class:`ModeTracker` / :func:`eigenvalue_migration` — labels kept consistent along a branch by
  eigenvector correlation (MAC), so they do not swap where modes cross (Fig. 7);
* :func:`bode`, :func:`root_locus` — frequency response and root locus (Fig. 11);
* :mod:`~b1ctrl.linear.margins` — loop margins (gain, phase, delay, disk) of a closed loop split into
  plant and controller; :mod:`~b1ctrl.linear.hq` — short-period tracking and MIL-F-8785C levels.
"""
from b1ctrl.linear.frequency import BodeResult, bode, frequency_grid, root_locus
from b1ctrl.linear import hq, margins
from b1ctrl.linear.hq import hq_table
from b1ctrl.linear.margins import loop_margins, margins_table
from b1ctrl.linear.modal import ModeTracker, eigenvalue_migration, mode_groups, modes
from b1ctrl.linear.protocol import ParametrizedSystem

__all__ = ["ParametrizedSystem", "linearize", "modes", "mode_groups", "ModeTracker", "eigenvalue_migration", "bode",
           "frequency_grid", "root_locus", "BodeResult", "hq", "margins", "hq_table", "loop_margins", "margins_table"]


def linearize(model, point, **options):
    """Linearize a model at an operating point (the model's own ``linearize``).

    Parameters
    ----------
    model : Aircraft or ClosedLoop
        Anything with a ``linearize(point, **options)`` method returning a ``control.StateSpace``.
    point : TrimPoint, tuple or float
        The operating point the model understands (a trim point for an aircraft, ``alpha_com`` in
        deg for a closed loop).
    **options
        Passed on to the model's ``linearize``.

    Returns
    -------
    control.StateSpace

    Examples
    --------
    >>> import b1ctrl
    >>> from b1ctrl.linear import linearize
    >>> ac = b1ctrl.aircraft("C0")
    >>> linearize(ac, ac.trim(alpha_deg=1.15)).nstates
    2
    """
    return model.linearize(point, **options)
