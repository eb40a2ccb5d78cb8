"""The files a tool writes: one writer at a time per target, no temp files left behind.

A graph file is written to a temporary file beside the target and renamed over it
(:func:`motiongraph.core.atomic.atomic_open`), named ``.NAME.XXXXXXXX.tmp`` for a target
``NAME``. A build killed while writing (``kill -9``, a power cut) leaves that file, often
megabytes. :func:`claim_target` makes the next build of the same target remove them: it
holds an exclusive ``flock`` on ``.NAME.mgbuild.lock`` beside the target for the whole
build, so while a build holds it, a temp file of that target can only be left by a build
that is no longer running. The kernel drops the lock of a killed process; the lock file
is removed when a build ends. ``mgconvert`` claims its outputs the same way
(:func:`claim_targets`), with its own lock name.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path

from motiongraph.core.errors import BuildError


def lock_path(target: Path, tool: str = "mgbuild") -> Path:
    """``.NAME.TOOL.lock`` beside ``target`` (``.NAME.mgbuild.lock`` for builds)."""
    return target.with_name(f".{target.name}.{tool}.lock")


def stale_temp_files(target: Path) -> list[Path]:
    """The temporary files of ``target`` in its folder, by the atomic writer's pattern.

    Returns
    -------
    list of Path
        Files named ``.NAME.`` + 8 characters of ``[a-z0-9_]`` + ``.tmp``, sorted.
    """
    pattern = re.compile(re.escape(f".{target.name}.") + r"[a-z0-9_]{8}\.tmp")
    try:
        names = os.listdir(target.parent)
    except OSError:
        return []
    return sorted(target.parent / n for n in names if pattern.fullmatch(n))


@contextlib.contextmanager
def claim_targets(
    targets: Sequence[str | os.PathLike[str]], tool: str
) -> Iterator[list[Path]]:
    """:func:`claim_target` for several files at once (taken in sorted order).

    Yields
    ------
    list of Path
        The stale temp files of all targets that were removed.
    """
    with contextlib.ExitStack() as stack:
        removed: list[Path] = []
        for target in sorted({Path(t).resolve() for t in targets}):
            removed += stack.enter_context(claim_target(target, tool))
        yield removed


@contextlib.contextmanager
def claim_target(
    target: str | os.PathLike[str], tool: str = "mgbuild"
) -> Iterator[list[Path]]:
    """Hold the write lock of ``target`` and remove temp files left by dead writers.

    Parameters
    ----------
    target : path-like
        The file about to be written; its folder must exist.
    tool : str
        The writing tool, for the lock's name and the message.

    Yields
    ------
    list of Path
        The stale temp files that were removed.

    Raises
    ------
    BuildError
        Another run of ``tool`` is writing the same target, or the lock cannot be created
        (the message names the target, not the lock file).
    """
    target = Path(target)
    lock = lock_path(target, tool)
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as exc:
            raise BuildError(f"{target}: cannot write there: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise BuildError(
                    f"{target}: another {tool} is writing this file; wait for it to finish"
                ) from None
            raise BuildError(f"{target}: cannot lock for writing: {exc.strerror}") from None
        # The lock file may have been replaced between open and flock: only a lock on the
        # file that the name still points to excludes other builds.
        try:
            same = os.path.samestat(os.fstat(fd), os.stat(lock))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        removed = []
        for tmp in stale_temp_files(target):
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
                removed.append(tmp)
        yield removed
    finally:
        # Removed while still locked: a build that opened this inode meanwhile sees that
        # the name no longer points to it and takes a fresh lock file.
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)
        os.close(fd)
