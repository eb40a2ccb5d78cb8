"""Rows of numbers as text, a block at a time: the writers' fast path.

:func:`motiongraph.mocap.channel_values.format_rows` defines how a number is written:
``precision`` decimals for magnitudes of 1 or more (trailing zeros and a bare point
dropped), ``precision`` significant digits below 1, and 0 below ``10**-(precision + 3)``.
It formats one value at a time in Python. This module gives the same characters from one
``%`` operation per block: :func:`percent_codes` picks, per value, a ``%`` code that prints
it exactly as ``format_rows`` does, so a writer joins the codes of a block into one format
string (with its own separators and labels) and applies it to the block's numbers.

Why ``%.{p + d}g`` equals ``%.{p}f`` with its trailing zeros stripped, for a magnitude with
d integer digits and p ≥ 1: both round the same binary value at the same decimal place
(10⁻ᵖ), correctly; ``g`` then keeps the fixed notation (its exponent, d - 1, or d when
rounding carries into a new digit as 9.9999999 → 10, stays below p + d) and drops the
trailing zeros and the point itself. For magnitudes of 2⁵³ and more every double is an
integer, so any larger precision prints the same digits: those get ``%.400g``. With p = 0
``%.0f`` is used as is (it prints no point, so there is nothing to strip).
"""

from __future__ import annotations

import numpy as np

#: Magnitude from which every double is an integer (2**53).
_INTEGER_FLOATS = 2.0**53
#: Precision of ``g`` codes for those (more digits than any double has).
_ALL_DIGITS = 400


def percent_codes(values: np.ndarray, precision: int = 6) -> tuple[list[list[str]], list[float]]:
    """The ``%`` code of every value, and the numbers to format with them.

    Parameters
    ----------
    values : (F, C) float array
        Finite numbers.
    precision : int
        Digits after the decimal point, as in
        :func:`motiongraph.mocap.channel_values.format_rows`.

    Returns
    -------
    codes : list of F lists of C str
        ``"%.9g"``-style codes; ``codes[i][j] % numbers[i * C + j]`` is
        ``format_rows(values, precision)[i][j]``.
    numbers : list of F * C float
        The values in row order, magnitudes below ``10**-(precision + 3)`` replaced by 0.0
        (which every code prints as ``0``).

    Examples
    --------
    >>> codes, numbers = percent_codes(np.array([[20.0, -0.0628092, 4.5e-15]]))
    >>> codes, " ".join(codes[0]) % tuple(numbers)
    ([['%.8g', '%.6g', '%.6g']], '20 -0.0628092 0')
    """
    v = np.asarray(values, dtype=float)
    if v.ndim != 2:
        raise ValueError(f"values must be (F, C), got shape {v.shape}")
    mag = np.abs(v)
    big = mag >= 1.0
    v = np.where(mag < 10.0 ** -(precision + 3), 0.0, v)
    if precision == 0:
        table = np.array(["%.0g", "%.0f"], dtype=object)
        return table[big.astype(np.intp)].tolist(), v.ravel().tolist()
    # d = integer digits of the big values: 10**(d-1) <= |v| < 10**d, exact below 2**53
    # (the powers of ten up to 10**22 are exact doubles); larger ones print all digits
    with np.errstate(divide="ignore"):
        d = np.floor(np.log10(np.where(big, mag, 1.0))).astype(np.intp) + 1
    d = np.clip(d, 1, 17)
    d -= mag < 10.0 ** (d - 1)
    d += mag >= 10.0**d
    d = np.where(mag >= _INTEGER_FLOATS, _ALL_DIGITS, d)
    index = np.where(big, d, 0)
    table = np.array([f"%.{precision}g"] + [f"%.{precision + k}g"
                                            for k in range(1, _ALL_DIGITS + 1)], dtype=object)
    return table[index].tolist(), v.ravel().tolist()


def rows_text(values: np.ndarray, precision: int = 6) -> str:
    """``(F, C)`` values as F lines of C space-separated numbers, each line ending in
    ``\\n``: the characters of ``format_rows(values, precision)`` joined so.

    Examples
    --------
    >>> rows_text(np.array([[1.5, 0.25], [100.0, 1e-12]]))
    '1.5 0.25\\n100 0\\n'
    """
    codes, numbers = percent_codes(values, precision)
    if not codes:
        return ""
    return ("\n".join(" ".join(row) for row in codes) + "\n") % tuple(numbers)
