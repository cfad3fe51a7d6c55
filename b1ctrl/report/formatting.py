"""Numbers as a reader should see them: no ``None``/``nan``/``True`` cells, ranges in words.

One place for the report's number formatting, so tables and sentences agree.
"""
from __future__ import annotations

import math

__all__ = ["MISSING", "fmt_number", "fmt_range", "fmt_bool", "fmt_cell"]

#: What a table cell shows where there is no value.
MISSING = "\u2014"


def _finite(v) -> bool:
    try:
        return v is not None and not isinstance(v, bool) and math.isfinite(float(v))
    except (TypeError, ValueError):
        return False


def fmt_number(v, digits: int = 3, unit: str = "") -> str:
    """A number with ``digits`` significant decimals, or an em dash when it is missing or not finite.

    Parameters
    ----------
    v : float or None
        The value.
    digits : int
        Decimals after the point.
    unit : str
        Appended after a space when given.

    Returns
    -------
    str

    Examples
    --------
    >>> fmt_number(-0.2631, 2), fmt_number(float("nan")), fmt_number(15.05, 2, "deg")
    ('\u22120.26', '\u2014', '15.05 deg')
    """
    if not _finite(v):
        return MISSING
    s = f"{float(v):.{digits}f}".replace("-", "\u2212")
    if s.lstrip("\u2212").strip("0.") == "":
        s = s.lstrip("\u2212")  # no "-0.00"
    return f"{s} {unit}" if unit else s


def fmt_range(lo, hi, digits: int = 2, unit: str = "") -> str:
    """A range written as ``"−0.26 to 0.32"`` (never ``"-0.26-0.32"``).

    Parameters
    ----------
    lo, hi : float
        Ends of the range.
    digits : int
        Decimals after the point.
    unit : str
        Appended once after the range.

    Returns
    -------
    str

    Examples
    --------
    >>> fmt_range(-0.26, 0.32)
    '\u22120.26 to 0.32'
    """
    if not (_finite(lo) and _finite(hi)):
        return MISSING
    s = f"{fmt_number(lo, digits)} to {fmt_number(hi, digits)}"
    return f"{s} {unit}" if unit else s


def fmt_bool(v, yes: str = "yes", no: str = "no") -> str:
    """A truth value in words.

    Parameters
    ----------
    v : bool or None
        The value (None: missing).
    yes, no : str
        The words.

    Returns
    -------
    str
    """
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return MISSING
    return yes if bool(v) else no


def fmt_cell(v, digits: int = 3) -> str:
    """Any table cell: numbers formatted, booleans in words, missing values as an em dash.

    Parameters
    ----------
    v : object
        The cell.
    digits : int
        Decimals of floating-point numbers.

    Returns
    -------
    str
    """
    if v is None:
        return MISSING
    if isinstance(v, bool) or type(v).__name__ == "bool_":
        return fmt_bool(bool(v))
    if isinstance(v, int) or type(v).__name__.startswith("int"):
        return str(int(v))
    if isinstance(v, float) or type(v).__name__.startswith("float"):
        return fmt_number(v, digits)
    s = str(v)
    return MISSING if s.strip().lower() in ("", "none", "nan") else s
