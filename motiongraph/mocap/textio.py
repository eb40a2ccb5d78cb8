"""Reading text files for the parsers: decoding, line endings, and clear errors."""

from __future__ import annotations

import os
from pathlib import Path

from motiongraph.core.errors import FormatError


def read_text(path: str | os.PathLike[str], what: str) -> str:
    """The file's text with CRLF/CR turned into LF.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should be, for messages (e.g. ``"an ASF skeleton"``).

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


def parse_float(token: str, path: str | os.PathLike[str], line: int, what: str) -> float:
    """``float(token)``, rejecting NaN and infinity, with a FormatError naming the place."""
    try:
        value = float(token)
    except ValueError:
        raise FormatError(path, line, what, repr(token)) from None
    if value != value or value in (float("inf"), float("-inf")):
        raise FormatError(path, line, f"{what} (finite)", repr(token))
    return value
