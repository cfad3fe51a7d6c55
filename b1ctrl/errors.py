"""Exception types of b1ctrl.

Every error a user can cause (bad data file, bad argument, non-converged trim) derives from
:class:`B1ctrlError`, so the command line can print one line and exit with status 2 instead of a
traceback.
"""

__all__ = ["B1ctrlError", "DataError", "InputError", "TrimError", "ScheduleError", "LimitError", "finite_number",
           "float_or_none"]


class B1ctrlError(Exception):
    """Base class of all user-facing b1ctrl errors."""


class DataError(B1ctrlError, ValueError):
    """A data file is missing, malformed or inconsistent (the message names file, column, row)."""


class InputError(B1ctrlError, ValueError):
    """A user argument is invalid (unknown configuration, non-finite number, out of range)."""


class TrimError(B1ctrlError, RuntimeError):
    """A trim (equilibrium) solve did not converge; the message carries residual and iterations."""


class ScheduleError(B1ctrlError, ValueError):
    """A gain schedule file is malformed or does not match the model it is used with."""


class LimitError(B1ctrlError, RuntimeError):
    """A resource guard stopped a computation (integrator steps, wall-clock time); partial results kept."""


def finite_number(name, v, *, allow_none=False):
    """``float(v)``, or :class:`InputError` naming ``name`` if it is not a finite number."""
    import math

    if v is None and allow_none:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number, got {v!r}") from None
    if not math.isfinite(f):
        raise InputError(f"{name} must be finite, got {v!r}")
    return f


def float_or_none(v):
    """``v`` as a float, or None where it is missing, not a number or NaN (JSON and Parquet nulls).

    Parameters
    ----------
    v : object
        The value.

    Returns
    -------
    float or None

    Examples
    --------
    >>> float_or_none("1.5"), float_or_none(float("nan")), float_or_none(None)
    (1.5, None, None)
    """
    import math

    if v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return None if math.isnan(f) else f
