"""Reading text files for the parsers: decoding, line endings, and clear errors."""

from __future__ import annotations

import codecs
import os
import re
from collections.abc import Iterator
from pathlib import Path

from motiongraph.core.errors import FormatError
from motiongraph.mocap.limits import MAX_ABS_VALUE, MAX_INT_DIGITS, MAX_LINE_CHARS, QUOTE_CHARS

_UTF8_BOM = b"\xef\xbb\xbf"
#: An integer token: ASCII digits with an optional sign ("--5" and "²" are not numbers).
_INT = re.compile(r"[-+]?[0-9]+")


#: Characters of text in one block of :func:`text_blocks` (before it is cut at a line end).
BLOCK_CHARS = 1 << 22
#: Bytes read at a time while a file is checked.
_SCAN_BYTES = 1 << 20
#: Bytes that ``bytes.strip()`` removes: a file of only these is empty.
_WHITESPACE = b" \t\n\r\x0b\x0c"


def _open_error(p: Path, what: str, exc: OSError) -> FormatError:
    if isinstance(exc, FileNotFoundError):
        return FormatError(p, None, f"{what} file", "no such file")
    if isinstance(exc, IsADirectoryError):
        return FormatError(p, None, f"{what} file", "a directory")
    if isinstance(exc, PermissionError):
        return FormatError(p, None, f"{what} file", "permission denied")
    return FormatError(p, None, f"{what} file", f"unreadable ({exc.strerror})")


def _scan(p: Path, what: str) -> tuple[str, bool]:
    """Check a text file a megabyte at a time: (its encoding, whether it starts with a BOM).

    The checks, and their order, are those a reader of the whole file would make: an empty
    file (nothing but whitespace once the BOM is dropped), then a NUL byte (binary data, at
    its line), then the encoding (UTF-8, else Latin-1, which decodes every byte).
    """
    decoder = codecs.getincrementaldecoder("utf-8")()
    utf8 = True
    content = False
    nul_line: int | None = None
    lines = 0
    first = True
    bom = False
    try:
        with open(p, "rb") as f:
            while True:
                chunk = f.read(_SCAN_BYTES)
                if first:
                    first = False
                    bom = chunk.startswith(_UTF8_BOM)
                    if bom:
                        chunk = chunk[len(_UTF8_BOM):]
                if not chunk:
                    break
                if not content and chunk.translate(None, _WHITESPACE):
                    content = True
                if nul_line is None:
                    at = chunk.find(b"\x00")
                    if at >= 0:
                        nul_line = 1 + lines + chunk.count(b"\n", 0, at)
                    else:
                        lines += chunk.count(b"\n")
                if utf8:
                    try:
                        decoder.decode(chunk)
                    except UnicodeDecodeError:
                        utf8 = False
            if utf8:
                try:
                    decoder.decode(b"", final=True)
                except UnicodeDecodeError:
                    utf8 = False
    except OSError as exc:
        raise _open_error(p, what, exc) from None
    if not content:
        raise FormatError(p, None, f"{what} file", "an empty file")
    if nul_line is not None:
        raise FormatError(p, nul_line, what, "binary data")
    return ("utf-8" if utf8 else "latin-1"), bom


def text_blocks(
    path: str | os.PathLike[str], what: str, block_chars: int = BLOCK_CHARS,
    max_line_chars: int = MAX_LINE_CHARS,
) -> Iterator[tuple[int, str]]:
    """The file's text in blocks of whole lines, CRLF/CR turned into LF, in bounded memory.

    The file is checked first, as :func:`read_text` checks it, a megabyte at a time; it is
    then decoded ``block_chars`` characters at a time and cut after the last line end, so
    a reader works on one block while the rest stays on disk.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should be, for messages (e.g. ``"an AMC motion"``).
    block_chars : int
        Characters decoded at a time; a block is longer only when one line is.
    max_line_chars : int
        Longest line accepted, measured as a line runs on from one block into the next (a
        line inside one block is bounded by the block).

    Yields
    ------
    first_line : int
        The 1-based number of the block's first line.
    text : str
        Whole lines, each ending in ``"\\n"`` (the file's last line may not), without a
        leading UTF-8 byte-order mark. The blocks joined are :func:`read_text`'s text.

    Raises
    ------
    FormatError
        Missing, unreadable, empty, binary or non-text files (before the first block); a
        line longer than ``max_line_chars`` (at the block that holds it).
    """
    p = Path(path)
    encoding, bom = _scan(p, what)
    line = 1
    parts: list[str] = []
    held = 0
    checked = False
    try:
        f = open(p, encoding=encoding, newline=None)
    except OSError as exc:
        raise _open_error(p, what, exc) from None
    with f:
        if bom:
            f.read(len(_UTF8_BOM) if encoding == "latin-1" else 1)
        while True:
            try:
                more = f.read(block_chars)
            except OSError as exc:
                raise _open_error(p, what, exc) from None
            if not checked:
                checked = True
                if any(ord(ch) < 32 and ch not in "\t\r\n\f\v" for ch in more[:4096]):
                    raise FormatError(p, None, what, "binary data")
            if not more:
                if parts:
                    yield line, "".join(parts)
                return
            cut = more.rfind("\n") + 1
            if cut == 0:
                held += len(more)
                if held > max_line_chars:
                    raise FormatError(p, line, f"lines of at most {max_line_chars} characters",
                                      f"a line of over {max_line_chars}")
                parts.append(more)
                continue
            if held + more.find("\n") > max_line_chars:
                raise FormatError(p, line, f"lines of at most {max_line_chars} characters",
                                  f"a line of over {max_line_chars}")
            parts.append(more[:cut])
            block = "".join(parts)
            parts = [more[cut:]] if cut < len(more) else []
            held = len(more) - cut
            yield line, block
            line += block.count("\n")


def read_text(path: str | os.PathLike[str], what: str, max_chars: int | None = None) -> str:
    """The file's text with CRLF/CR turned into LF.

    Parameters
    ----------
    path : path-like
    what : str
        What the file should be, for messages (e.g. ``"an ASF skeleton"``).
    max_chars : int, optional
        Refuse a file of more characters, as soon as a block takes it over.

    Returns
    -------
    str
        The text without a leading UTF-8 byte-order mark (some Windows exporters write one).
        Old exporters write Latin-1 comments: a file that is not UTF-8 is read as Latin-1,
        which decodes every byte.

    Raises
    ------
    FormatError
        Missing, unreadable, empty, binary or non-text files, and files over ``max_chars``.
    """
    parts: list[str] = []
    held = 0
    for first, block in text_blocks(path, what):
        held += len(block)
        if max_chars is not None and held > max_chars:
            raise FormatError(path, first, f"{what} of at most {max_chars} characters",
                              "more text")
        parts.append(block)
    return "".join(parts)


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
