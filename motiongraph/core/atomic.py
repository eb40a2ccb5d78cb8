"""Safe output files: write to a temporary file beside the target, then rename; check targets
before work starts.

A reader never sees a half-written file, and a failed write leaves no file behind. Files that
belong together (an ``.asf`` and the ``.amc`` that names it) are written as a group
(:func:`atomic_open_group`): all are written before any is renamed, in an order that never
shows a new file beside an old or missing one it depends on. A file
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
from collections.abc import Iterator, Sequence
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
    with atomic_open_group([path], mode, **kwargs) as (handle,):
        yield handle


@contextlib.contextmanager
def atomic_open_group(
    paths: Sequence[str | os.PathLike[str]], mode: str = "w", **kwargs
) -> Iterator[tuple[IO, ...]]:
    """Write several files that belong together (an ``.asf`` and its ``.amc``) as a group.

    Each file is written to a temporary file beside its target. Only when every one is
    written and synced are they renamed over their targets, one after the other in the
    order of ``paths``. At any moment the targets already replaced are the first ones of
    the list, so a file is never new beside an old or missing one before it: give the file
    the others depend on first (the ASF, then the AMC that names it).

    Parameters
    ----------
    paths : sequence of path-like
        The targets, distinct, in rename order. Their folders must exist.
    mode : {"w", "wb"}
        Text or binary, for all of them.
    **kwargs
        Passed to :func:`open` (e.g. ``encoding``, ``newline``).

    Yields
    ------
    tuple of file objects
        One open handle per target, in the order of ``paths``.

    Raises
    ------
    OSError
        Creating, writing or renaming failed; its ``filename`` is the target concerned, not
        a temporary file (the temporary files are made last target first, so a folder that
        refuses files is reported on the last). Any exception in the ``with`` body or in
        a rename leaves none of the new files and no temporary file behind (see Notes).
    ValueError
        A bad ``mode``, no paths, or the same target twice.

    Notes
    -----
    When the rename of target *k* fails, targets 0 … k-1 are put back: one that did not
    exist is removed, one that existed is restored from a hard link to the old file made
    just before its rename. Where the file system has no hard links, such a target keeps
    its new content (the only case that leaves a mix of old and new files, and only after
    a failed rename). A process killed (``kill -9``, power cut) during the renames leaves
    targets 0 … k-1 new and the rest old or missing, plus temporary files (names
    ``.NAME.XXXXXXXX.tmp``, like :func:`atomic_open`'s); killed while writing, it leaves
    every target as it was, plus the temporary files.

    Examples
    --------
    >>> with atomic_open_group(["walk.asf", "walk.amc"]) as (asf, amc):  # doctest: +SKIP
    ...     asf.write(asf_text)
    ...     amc.write(amc_text)
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode must be 'w' or 'wb', not {mode!r}")
    targets = [Path(p) for p in paths]
    if not targets:
        raise ValueError("atomic_open_group needs at least one path")
    if len({os.path.abspath(t) for t in targets}) != len(targets):
        raise ValueError("atomic_open_group got the same target twice: "
                         + " ".join(map(str, targets)))
    if mode == "w":
        kwargs.setdefault("encoding", "utf-8")
    # made last target first (the file a tool was asked for, by the order above), so a
    # folder that refuses new files is reported on it
    temps: list[str] = [""] * len(targets)  # temps[k] belongs to targets[k]
    handles: list[IO | None] = [None] * len(targets)
    try:
        for k in reversed(range(len(targets))):
            target = targets[k]
            try:
                fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp",
                                           dir=target.parent)
            except OSError as exc:
                exc.atomic_target = target  # it names the temporary file mkstemp tried
                raise
            temps[k] = tmp
            try:
                # mkstemp makes the file 0600; give it what open() would have
                os.fchmod(fd, 0o666 & ~_umask())
                handles[k] = os.fdopen(fd, mode, **kwargs)
            except BaseException:
                os.close(fd)
                raise
        yield tuple(handles)
        for target, handle in zip(targets, handles, strict=True):
            try:
                handle.flush()
                os.fsync(handle.fileno())
                handle.close()
            except OSError as exc:
                exc.atomic_target = target
                raise
        _replace_all(targets, temps)
    except BaseException as exc:
        for handle in handles:
            if handle is not None:
                with contextlib.suppress(OSError):
                    handle.close()
        for tmp in temps:
            if tmp:
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _named(exc, targets, temps) from None
        raise


def _named(exc: OSError, targets: list[Path], temps: list[str]) -> OSError:
    """``exc`` reported on its target, marked for :func:`failed_write`.

    The target is the one the error was marked with (``atomic_target``: creating, syncing
    or renaming its file), the one whose temporary file it names, or, for an error that
    names no file (a full disk while the body writes), the last target. An error about
    another file (one the body opened) passes through unchanged.
    """
    target = getattr(exc, "atomic_target", None)
    if target is None and exc.filename is not None:
        if not exc.filename or exc.filename not in temps:
            return exc
        target = targets[temps.index(exc.filename)]
    out = OSError(exc.errno, exc.strerror or str(exc), str(target or targets[-1]))
    out.atomic_write_failed = True
    return out


def _replace_all(targets: list[Path], temps: list[str]) -> None:
    """Rename each temporary file over its target in order; on a failure undo the renames
    done (see :func:`atomic_open_group`) and raise the error, marked with its target."""
    done: list[tuple[Path, str | None, bool]] = []  # (target, backup, existed)
    try:
        for k, (target, tmp) in enumerate(zip(targets, temps, strict=True)):
            backup, existed = None, os.path.lexists(target)
            if existed and k < len(targets) - 1:
                backup = _hard_link_beside(target)
            try:
                os.replace(tmp, target)
            except OSError as exc:
                exc.atomic_target = target
                if backup is not None:
                    os.unlink(backup)
                raise
            done.append((target, backup, existed))
            if k < len(targets) - 1:
                _sync_folder(target.parent)  # this rename reaches the disk before the next
    except BaseException:
        for target, backup, existed in reversed(done):
            with contextlib.suppress(OSError):
                if backup is not None:
                    os.replace(backup, target)
                elif not existed:
                    os.unlink(target)
        raise
    for _, backup, _ in done:
        if backup is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(backup)


def _hard_link_beside(target: Path) -> str | None:
    """A second name for ``target``'s current file, ``.NAME.XXXXXXXX.tmp`` beside it (None
    where the file system has no hard links)."""
    names = tempfile._get_candidate_names()  # the names mkstemp draws from
    for _ in range(100):
        backup = str(target.with_name(f".{target.name}.{next(names)}.tmp"))
        try:
            os.link(target, backup, follow_symlinks=False)
            return backup
        except FileExistsError:
            continue
        except OSError:
            return None
    return None


def _sync_folder(folder: Path) -> None:
    """fsync a folder, so the renames in it so far are on disk (where the system allows)."""
    try:
        fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        return
    try:
        with contextlib.suppress(OSError):
            os.fsync(fd)
    finally:
        os.close(fd)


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
