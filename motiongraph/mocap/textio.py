"""Reading text files for the parsers: decoding, line endings, and clear errors."""

from __future__ import annotations

import os
import re
from pathlib import Path

from motiongraph.core.errors import FormatError
from motiongraph.mocap.limits import MAX_ABS_VALUE, MAX_INT_DIGITS, QUOTE_CHARS

_UTF8_BOM = b"\xef\xbb\xbf"
#: An integer token: ASCII digits with an optional sign ("--5" and "²" are not numbers).
_INT = re.compile(r"[-+]?[0-9]+")


def read_text(path: str | os.PathLike[str], what: str) -> str:
    """The file's text with CRLF/CR turned into LF.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should be, for messages (e.g. ``"an ASF skeleton"``).

    Returns
    -------
    str
        The text without a leading UTF-8 byte-order mark (some Windows exporters write one).

    Raises
    ------
    FormatError
        Missing, unreadable, empty, binary or non-text files.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise FormatError(p, None, f"{what} file", "no such file") from None
    except IsADirectoryError:
        raise FormatError(p, None, f"{what} file", "a directory") from None
    except PermissionError:
        raise FormatError(p, None, f"{what} file", "permission denied") from None
    except OSError as exc:
        raise FormatError(p, None, f"{what} file", f"unreadable ({exc.strerror})") from None
    if data.startswith(_UTF8_BOM):
        data = data[len(_UTF8_BOM) :]
    if not data.strip():
        raise FormatError(p, None, f"{what} file", "an empty file")
    if b"\x00" in data:
        raise FormatError(p, 1 + data[: data.index(b"\x00")].count(b"\n"), what, "binary data")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        # Old exporters write Latin-1 comments; latin-1 decodes every byte.
        text = data.decode("latin-1")
    if any(ord(ch) < 32 and ch not in "\t\r\n\f\v" for ch in text[:4096]):
        raise FormatError(p, None, what, "binary data")
    return text.replace("\r\n", "\n").replace("\r", "\n")


def quote(text: str, limit: int = QUOTE_CHARS) -> str:
    """``text`` cut to ``limit`` characters (ending in "..." when cut), for messages."""
    text = text.replace("\n", "\\n").replace("\r", "\\r")
    if len(text) > limit:
        return text[: limit - 3] + "..."
    return text


def is_int_token(token: str) -> bool:
    """Whether ``token`` is written as an integer (ASCII digits, optional sign), any length."""
    return _INT.fullmatch(token) is not None


def parse_int(
    token: str,
    path: str | os.PathLike[str],
    line: int | None,
    what: str,
    low: int | None = None,
    high: int | None = None,
    digits: int = MAX_INT_DIGITS,
) -> int:
    """``int(token)`` for a token of at most ``digits`` digits, in [low, high].

    The length is checked before conversion, so a digit string of any length gives a
    FormatError (never Python's own digit-limit ValueError).

    Raises
    ------
    FormatError
        Naming the place, ``what`` was expected and the (shortened) token.
    """
    if not is_int_token(token):
        raise FormatError(path, line, what, quote(repr(token)))
    written = token.lstrip("+-")
    if len(written.lstrip("0")) > digits:
        raise FormatError(path, line, f"{what} of at most {digits} digits",
                          f"{len(written)} digits")
    value = int(token)
    if (low is not None and value < low) or (high is not None and value > high):
        bounds = f"from {low} to {high}" if low is not None and high is not None else (
            f"at least {low}" if low is not None else f"at most {high}")
        raise FormatError(path, line, f"{what} {bounds}", quote(token))
    return value


def parse_float(
    token: str,
    path: str | os.PathLike[str],
    line: int | None,
    what: str,
    limit: float = MAX_ABS_VALUE,
) -> float:
    """``float(token)``: finite and within ±``limit``, with a FormatError naming the place."""
    try:
        value = float(token)
    except ValueError:
        raise FormatError(path, line, what, quote(repr(token))) from None
    if value != value or value in (float("inf"), float("-inf")):
        raise FormatError(path, line, f"{what} (finite)", quote(repr(token)))
    if abs(value) > limit:
        raise FormatError(path, line, f"{what} within ±{limit:g}", quote(token))
    return value


def check_range(
    value: float, low: float, high: float, path: str | os.PathLike[str], line: int | None,
    what: str, shown: str,
) -> float:
    """``value`` if ``low <= value <= high``, else a FormatError quoting ``shown``."""
    if not low <= value <= high:
        raise FormatError(path, line, f"{what} from {low:g} to {high:g}", quote(shown))
    return value
