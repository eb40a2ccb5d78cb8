"""Safe output files: write to a temporary file beside the target, then rename; check targets
before work starts.

A reader never sees a half-written file, and a failed write leaves no file behind. The file
gets the mode a plain ``open(path, "w")`` would give it (``0o666`` less the umask), and every
error names the target, not the temporary file. :func:`check_output_path` lets a tool refuse
an output it could never write before it spends a run or a build on it.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from motiongraph.core.errors import MotionGraphError

_UMASK_LOCK = threading.Lock()


def _umask() -> int:
    """The process umask, read without changing it where Linux allows."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    # elsewhere the only way to read it is to set it; the lock keeps our threads from
    # creating files in between
    with _UMASK_LOCK:
        mask = os.umask(0o022)
        os.umask(mask)
    return mask


def failed_write(exc: BaseException) -> bool:
    """Whether ``exc`` is an atomic write's failure, reported on its target (so a tool can
    say "cannot write" rather than only what the system said)."""
    return bool(getattr(exc, "atomic_write_failed", False))


def _name_target(exc: OSError, target: Path, tmp: str) -> OSError:
    """``exc`` with the target as its file name when it names the temporary file or none.

    The new error keeps the subclass the error number gives (``FileNotFoundError`` …) and is
    marked for :func:`failed_write`."""
    if exc.filename not in (None, tmp):
        return exc
    out = OSError(exc.errno, exc.strerror or str(exc), str(target))
    out.atomic_write_failed = True
    return out


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **kwargs) -> Iterator[IO]:
    """Open a temporary file beside ``path``; on success rename it over ``path``.

    Parameters
    ----------
    path : path-like
        Final destination. Its folder must exist.
    mode : {"w", "wb"}
        Text or binary.
    **kwargs
        Passed to :func:`open` (e.g. ``encoding``, ``newline``).

    Raises
    ------
    OSError
        Creating, writing or renaming failed; its ``filename`` is ``path`` (the temporary
        file is removed).

    Examples
    --------
    >>> with atomic_open("out.bvh") as f:  # doctest: +SKIP
    ...     f.write("HIERARCHY\\n")
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode must be 'w' or 'wb', not {mode!r}")
    target = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        # the error names the temporary file mkstemp tried
        raise _name_target(exc, target, exc.filename) from None
    try:
        # mkstemp makes the file 0600; give it what open() would have
        os.fchmod(fd, 0o666 & ~_umask())
        if mode == "w":
            kwargs.setdefault("encoding", "utf-8")
        with os.fdopen(fd, mode, **kwargs) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _name_target(exc, target, tmp) from None
        raise


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as handle:
        handle.write(data)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8, LF line endings) to ``path`` atomically."""
    with atomic_open(path, "w", newline="\n") as handle:
        handle.write(text)


def check_output_path(path: str | os.PathLike[str], what: str = "output") -> Path:
    """Check that a file could be written at ``path``, before the work that makes it.

    Parameters
    ----------
    path : path-like
        The file to be written (atomically, so its folder needs write access).
    what : str
        What the file is, for the message (``"--log"``).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    MotionGraphError
        One line naming ``path``: its folder is missing, is not a folder or cannot be
        written to, or ``path`` is a folder or another non-regular file.
    """
    p = Path(path)
    folder = p.parent
    if not folder.is_dir():
        missing = "is not a folder" if folder.exists() else "does not exist"
        raise MotionGraphError(f"{what} {p}: the folder {folder} {missing}")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise MotionGraphError(f"{what} {p}: the folder {folder} is not writable")
    try:
        mode = p.stat().st_mode
    except FileNotFoundError:
        return p
    except OSError as exc:
        raise MotionGraphError(f"{what} {p}: {exc.strerror}") from None
    if stat.S_ISDIR(mode):
        raise MotionGraphError(f"{what} {p}: is a folder, expected a file name")
    if not stat.S_ISREG(mode):
        raise MotionGraphError(f"{what} {p}: is not a regular file")
    return p


def check_output_folder(path: str | os.PathLike[str], what: str = "output folder") -> Path:
    """Check that ``path`` is a writable folder or can be made one (its nearest existing
    ancestor is a writable folder).

    Raises
    ------
    MotionGraphError
        One line naming ``path``.
    """
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise MotionGraphError(f"{what} {p}: is not a folder")
        if not os.access(p, os.W_OK | os.X_OK):
            raise MotionGraphError(f"{what} {p}: the folder is not writable")
        return p
    base = p.absolute().parent
    while not base.exists():
        base = base.parent
    if not base.is_dir() or not os.access(base, os.W_OK | os.X_OK):
        raise MotionGraphError(f"{what} {p}: cannot be made inside {base}")
    return p
