"""Reading the JSON input files of runs (scripts, paths) with bounded work.

A file is refused before it is parsed when it is not a regular file (a FIFO would block the
reader), is larger than a byte limit, or nests arrays and objects deeper than a depth limit
(Python's parser would overflow its recursion). Whatever is wrong ends in one
:class:`~motiongraph.core.errors.ScriptError` line naming the file.
"""

from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np

from motiongraph.core.errors import ScriptError

#: Largest JSON input file read, bytes (a day-long script of dense live input fits).
MAX_JSON_BYTES = 32 * 1024 * 1024
#: Deepest nesting of arrays and objects accepted (a script needs 3 levels, a path 2).
MAX_JSON_DEPTH = 32


def read_json_file(path: str | os.PathLike[str], what: str,
                   max_bytes: int = MAX_JSON_BYTES) -> object:
    """The JSON data in ``path``, read with bounded size and nesting.

    Parameters
    ----------
    path : path-like
    what : str
        What the file is, for messages (``"script"``, ``"path"``).
    max_bytes : int
        Refuse larger files without reading them.

    Raises
    ------
    ScriptError
        One line naming the file: missing, not a regular file, too large, not UTF-8, not
        JSON, nested deeper than :data:`MAX_JSON_DEPTH`, or holding a number Python cannot
        convert.
    """
    p = Path(path)
    try:
        info = p.stat()
    except FileNotFoundError:
        raise ScriptError(f"{p}: no such {what} file") from None
    except OSError as exc:
        raise ScriptError(f"{p}: cannot read the {what} file: {exc.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise ScriptError(f"{p}: expected a {what} file, found "
                          f"{'a folder' if stat.S_ISDIR(info.st_mode) else 'a special file'}")
    if info.st_size > max_bytes:
        raise ScriptError(f"{p}: the {what} file is {info.st_size} bytes; at most {max_bytes}")
    try:
        with open(p, "rb") as handle:
            # read one byte more than allowed: a file grown since stat() is refused too
            raw = handle.read(max_bytes + 1)
        if len(raw) > max_bytes:
            raise ScriptError(f"{p}: the {what} file is over {max_bytes} bytes")
        text = raw.decode("utf-8-sig")
    except OSError as exc:
        raise ScriptError(f"{p}: cannot read the {what} file: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ScriptError(f"{p}: expected UTF-8 text, found byte {exc.start}: "
                          f"{raw[exc.start:exc.start + 1]!r}") from None
    depth = nesting_depth(text)
    if depth > MAX_JSON_DEPTH:
        raise ScriptError(f"{p}: the {what} nests {depth} levels deep; at most "
                          f"{MAX_JSON_DEPTH}")
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        line = exc.doc.splitlines()[exc.lineno - 1] if exc.doc.strip() else ""
        found = line[exc.colno - 1:][:40].strip()
        raise ScriptError(
            f"{p}:{exc.lineno}: expected JSON ({exc.msg.lower()} at column {exc.colno}), "
            f"found {found!r}" if found else
            f"{p}:{exc.lineno}: expected JSON ({exc.msg.lower()}), found the end of the file"
        ) from None
    except (ValueError, RecursionError) as exc:
        # e.g. an integer of more digits than Python converts
        raise ScriptError(f"{p}: cannot read the {what}: {str(exc)[:80]}") from None


def nesting_depth(text: str) -> int:
    """The deepest nesting of ``[`` and ``{`` in JSON text, outside strings (linear time).

    Brackets that do not balance are left for the parser to report.
    """
    codes = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
    if len(codes) == 0:
        return 0
    at = np.arange(len(codes))
    backslash = codes == ord("\\")
    # a quote ends or starts a string unless an odd run of backslashes escapes it
    last_other = np.maximum.accumulate(np.where(backslash, -1, at))
    run_before = np.concatenate([[0], at[:-1] - last_other[:-1]])
    quote = (codes == ord('"')) & (run_before % 2 == 0)
    inside = (np.cumsum(quote) % 2 == 1) | quote
    opens = ((codes == ord("[")) | (codes == ord("{"))) & ~inside
    closes = ((codes == ord("]")) | (codes == ord("}"))) & ~inside
    return int(max(np.cumsum(opens.astype(np.int64) - closes).max(), 0))
