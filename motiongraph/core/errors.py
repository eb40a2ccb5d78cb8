"""Error types. Every input problem is reported as one of these, never a bare Exception.

The command-line tools catch :class:`MotionGraphError` and print its one-line message,
with exit code 2 and no traceback (see :func:`motiongraph.cli.common.run_cli`).
"""

from __future__ import annotations

from os import PathLike


class MotionGraphError(Exception):
    """Base class of every error that motiongraph reports to users as one line."""


class FormatError(MotionGraphError, ValueError):
    """A malformed input file.

    Parameters
    ----------
    path : str or PathLike
        The file that is malformed.
    line : int or None
        1-based line number, when known.
    expected : str
        What the reader expected there.
    found : str
        What it found instead (shortened to 60 characters).

    Examples
    --------
    >>> str(FormatError("walk.amc", 12, "3 numbers for bone 'lfemur'", "2 numbers"))
    "walk.amc:12: expected 3 numbers for bone 'lfemur', found 2 numbers"
    """

    def __init__(
        self,
        path: str | PathLike[str],
        line: int | None,
        expected: str,
        found: str,
    ) -> None:
        self.path = str(path)
        self.line = line
        self.expected = expected
        self.found = _shorten(found)
        where = self.path if line is None else f"{self.path}:{line}"
        super().__init__(f"{where}: expected {expected}, found {self.found}")

    def __reduce__(self) -> tuple[type, tuple[str, int | None, str, str]]:
        # Exceptions pickle as ``cls(*args)`` by default, which this signature does not
        # take; builds that read clips in worker processes send these back.
        return (type(self), (self.path, self.line, self.expected, self.found))


class GraphFileError(MotionGraphError):
    """A graph file that cannot be used (wrong magic, newer version, truncated, corrupt)."""


class BuildError(MotionGraphError):
    """A graph build that cannot proceed; the message names the fix."""


class ScriptError(MotionGraphError):
    """A malformed input script or path file for mgplay / mgsynth."""


def _shorten(text: str, limit: int = 60) -> str:
    text = text.replace("\n", "\\n").replace("\r", "\\r")
    if len(text) > limit:
        return text[: limit - 3] + "..."
    return text
