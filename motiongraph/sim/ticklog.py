"""The per-tick JSON-lines log of a run (``mgplay --log``): one compact JSON object a line.

A scripted run writes its log to a temporary file beside the target and renames it at the end,
so a reader never sees half a log and a failed run leaves none. A live run in the window writes
in place and flushes every line instead, so that the log can be followed while the game plays
(``tail -f``, or a test reading the camera matrices of the frame on screen).

In a room (``--scene``) each record also holds ``clearance``: the distance in metres from the
root, on the floor, to the nearest obstacle surface (walls of the bounds included), negative
when the root is inside an obstacle; without a scene the field is absent.
"""

from __future__ import annotations

import json
import os
from types import TracebackType
from typing import IO, TYPE_CHECKING

from motiongraph.core.atomic import atomic_open

if TYPE_CHECKING:
    import numpy as np

    from motiongraph.scene.floormap import FloorMap


class TickLog:
    """A JSON-lines file written one record at a time.

    Parameters
    ----------
    path : path-like
        Where the log goes; its folder must exist.
    follow : bool
        False: write to a temporary file and rename it over ``path`` on :meth:`close`
        (atomic). True: write to ``path`` itself and flush every line, so that the file can be
        read while the run goes on.

    Examples
    --------
    >>> with TickLog("run.jsonl") as log:  # doctest: +SKIP
    ...     log.write({"t": 0.0})
    """

    def __init__(self, path: str | os.PathLike[str], follow: bool = False) -> None:
        self.path = path
        self.follow = follow
        self._atomic = None if follow else atomic_open(path, "w", newline="\n")
        self._file: IO[str] = (
            open(path, "w", encoding="utf-8", newline="\n")  # closed in close()
            if follow
            else self._atomic.__enter__()
        )
        self._closed = False

    def write(self, record: dict) -> None:
        """Append one record as a line of compact JSON.

        Raises
        ------
        OSError
            Writing failed (e.g. the disk is full); its ``filename`` is the log's path, not
            the temporary file's.
        """
        try:
            self._file.write(json.dumps(record, separators=(",", ":")) + "\n")
            if self.follow:
                self._file.flush()
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror or str(exc), str(self.path)) from None

    def close(self, error: BaseException | None = None) -> None:
        """Finish the file; idempotent.

        Parameters
        ----------
        error : BaseException, optional
            The exception that ended the run, if any: an atomic log is then discarded (no file
            is left at ``path``); a followed log keeps the lines written so far.
        """
        if self._closed:
            return
        self._closed = True
        if self._atomic is None:
            self._file.close()
        elif error is None:
            self._atomic.__exit__(None, None, None)
        else:
            self._atomic.__exit__(type(error), error, error.__traceback__)

    def __enter__(self) -> TickLog:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close(error)


def clearance(scene: FloorMap, root: np.ndarray) -> float:
    """A log record's ``clearance``: the exact distance from the root's floor point to the
    nearest obstacle surface, metres, rounded to 0.1 mm (negative inside an obstacle).

    Parameters
    ----------
    scene : FloorMap
    root : (3,) float
        Root position, metres (its x and z are used).
    """
    return round(float(scene.clearance(root[[0, 2]])), 4)
