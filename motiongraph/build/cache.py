"""The cache folder: the default graph, built from the bundled data on first use, and the
work folders of builds in progress.

The default graph's key hashes what determines the graph file's bytes: the source of the
packages the build runs (:data:`BUILD_PACKAGES` of motiongraph), the motiongraph, NumPy
and SciPy versions, the build parameters, the manifest and every clip and skeleton file.
A change to any of them builds a new graph under a new name.

A build's work folder (:class:`BuildWork`, ``cache_dir()/builds/KEY``) holds its window
features (memory-mapped, :func:`motiongraph.build.windows.open_features`) and the part file
of every finished distance tile (:class:`motiongraph.build.tiles.TileParts`), so that a
killed build can resume (``mgbuild --resume``). ``KEY`` (:func:`work_key`) hashes the
loaded clip data, the parameters and the build's source, so a folder is only ever reused
by the very same build. A successful build removes its folder; opening one prunes the
folders no build holds that were left longer than :data:`STALE_WORK_DAYS` ago, and those
of same-key builds run side by side (``KEY.PID``), which no ``--resume`` finds.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import hashlib
import json
import logging
import os
import shutil
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import scipy

import motiongraph
from motiongraph import __version__
from motiongraph.build.assets import default_manifest
from motiongraph.build.progress import ProgressBars
from motiongraph.core.errors import BuildError
from motiongraph.core.graphfile import file_sha256

if TYPE_CHECKING:
    from motiongraph.build.pipeline import PolicyRequest

#: The subpackages of motiongraph whose code a build runs.
BUILD_PACKAGES = ("core", "mocap", "build")

log = logging.getLogger(__name__)


def cache_dir() -> Path:
    """The user cache folder: ``$MOTIONGRAPH_CACHE``, ``$XDG_CACHE_HOME/motiongraph`` or
    ``~/.cache/motiongraph``."""
    if os.environ.get("MOTIONGRAPH_CACHE"):
        return Path(os.environ["MOTIONGRAPH_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "motiongraph"


def builds_dir() -> Path:
    """Where build work folders live: ``cache_dir()/builds``."""
    return cache_dir() / "builds"


def source_digest(package_root: Path | None = None,
                  packages: Sequence[str] = BUILD_PACKAGES) -> str:
    """SHA-256 (hex) of the Python sources of ``packages`` (default
    :data:`BUILD_PACKAGES`).

    Parameters
    ----------
    package_root : Path, optional
        The ``motiongraph`` package folder; default the one imported.
    packages : sequence of str
        Subpackages of motiongraph to hash.

    Every ``.py`` file under each package is hashed with its path relative to
    ``package_root``, in sorted order, so an edit, a new module or a rename changes the
    digest.
    """
    root = Path(motiongraph.__file__).parent if package_root is None else Path(package_root)
    h = hashlib.sha256()
    for package in packages:
        for f in sorted((root / package).rglob("*.py")):
            h.update(f.relative_to(root).as_posix().encode())
            h.update(b"\0")
            h.update(file_sha256(f).encode())
    return h.hexdigest()


def default_graph_key(params_dict: dict, package_root: Path | None = None) -> str:
    """Hash (16 hex digits) of everything the default graph's bytes depend on.

    Parameters
    ----------
    params_dict : dict
        The build parameters (:meth:`motiongraph.build.pipeline.BuildParams.as_dict`).
    package_root : Path, optional
        Passed to :func:`source_digest`.
    """
    from motiongraph.build.manifest import read_manifest

    manifest = default_manifest()
    h = hashlib.sha256()
    h.update(__version__.encode())
    h.update(f"numpy {np.__version__} scipy {scipy.__version__}".encode())
    h.update(source_digest(package_root).encode())
    h.update(json.dumps(params_dict, sort_keys=True).encode())
    h.update(file_sha256(manifest).encode())
    files = set()
    for spec in read_manifest(manifest):
        files.add(spec.path)
        if spec.asf is not None:
            files.add(spec.asf)
    for f in sorted(files):
        h.update(f.name.encode())
        h.update(file_sha256(f).encode())
    return h.hexdigest()[:16]


def default_graph(
    rebuild: bool = False, announce: Callable[[str], None] | None = None,
    policies: PolicyRequest | None = None, policy_tag: str = "",
) -> Path:
    """Path of the cached default graph, building it first when needed.

    Parameters
    ----------
    rebuild : bool
        Build even when a cached graph exists.
    announce : callable(str), optional
        Told what is happening (e.g. print), before a build starts.
    policies : callable, optional
        The steering policies to bake (``build(policies=...)``); a graph with them is
        cached apart from one without.
    policy_tag : str
        What the policies' weights depend on (a digest of the code that makes them), part
        of the cache key.
    """
    from motiongraph.build.manifest import read_manifest
    from motiongraph.build.pipeline import BuildParams, build

    params = BuildParams()
    key_params = params.as_dict()
    if policies is not None:
        key_params = key_params | {"policies": policy_tag}
    key = default_graph_key(key_params)
    folder = cache_dir()
    path = folder / f"default-{key}.bin"
    if path.is_file() and not rebuild:
        return path
    folder.mkdir(parents=True, exist_ok=True)
    if announce:
        announce(f"building the default motion graph (first run only) into {path}")
    progress = ProgressBars(True)
    try:
        build(read_manifest(default_manifest()), params, path, progress=progress,
              policies=policies)
    finally:
        progress.close()
    return path


def work_key(
    params_dict: dict,
    arrays: Sequence[np.ndarray],
    texts: Sequence[str],
    package_root: Path | None = None,
) -> str:
    """Hash (24 hex digits) naming a build's work folder: everything its features and tile
    results depend on.

    Parameters
    ----------
    params_dict : dict
        The build parameters (:meth:`motiongraph.build.pipeline.BuildParams.as_dict`).
    arrays : sequence of ndarray
        The loaded clip data (joint positions, clip bounds, frame labels, …); each is
        hashed with its dtype and shape.
    texts : sequence of str
        Names the data carry (joints, labels).
    package_root : Path, optional
        Passed to :func:`source_digest`.
    """
    h = hashlib.sha256()
    h.update(f"{__version__} numpy {np.__version__} scipy {scipy.__version__}".encode())
    h.update(source_digest(package_root).encode())
    h.update(json.dumps(params_dict, sort_keys=True).encode())
    for arr in arrays:
        a = np.ascontiguousarray(arr)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(memoryview(a).cast("B"))
    h.update(json.dumps(list(texts)).encode())
    return h.hexdigest()[:24]


#: Work folders that no build holds and that nothing was written to for this many days are
#: removed when a build opens its own: a build killed and never resumed.
STALE_WORK_DAYS = 14.0


def prune_work(root: Path, keep: str, max_age_days: float = STALE_WORK_DAYS) -> list[Path]:
    """Remove stale work folders under ``root``: those no build holds (their lock is free)
    that were last written to more than ``max_age_days`` ago, and every free ``KEY.PID``
    folder (a same-key build's, which ``--resume`` never finds). ``keep`` (a folder name)
    is left alone.

    Returns
    -------
    list of Path
        The folders removed.
    """
    removed: list[Path] = []
    try:
        folders = [f for f in Path(root).iterdir() if f.is_dir() and f.name != keep]
    except OSError:
        return removed
    cutoff = time.time() - max_age_days * 86400.0
    for folder in folders:
        try:
            newest = max([folder.stat().st_mtime]
                         + [p.stat().st_mtime for p in folder.rglob("*")])
            fd = os.open(folder / BuildWork.LOCK, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue  # a build runs in it
        try:
            if "." in folder.name or newest < cutoff:
                shutil.rmtree(folder, ignore_errors=True)
                removed.append(folder)
                log.info("removed the stale build work folder %s", folder)
        finally:
            os.close(fd)
    return removed


class BuildWork:
    """The work folder of one build, locked for as long as the build runs.

    Open with :meth:`open`; end with :meth:`remove` (the build succeeded, or failed in a
    way a second try would repeat) or :meth:`release` (keep it for ``--resume``).

    Attributes
    ----------
    folder : Path
    features : Path
        The window features' folder.
    parts : Path
        The finished tiles' part files.
    found : bool
        Whether the folder held work of an earlier run of this build when opened with
        ``resume``.
    """

    #: The lock file inside the folder.
    LOCK = ".lock"

    def __init__(self, folder: Path, fd: int, found: bool) -> None:
        self.folder = folder
        self.features = folder / "features"
        self.parts = folder / "parts"
        self.found = found
        self._fd: int | None = fd

    @classmethod
    def open(cls, key: str, resume: bool, root: Path | None = None) -> BuildWork:
        """Lock the work folder of ``key`` under ``root`` (default :func:`builds_dir`).

        Without ``resume`` whatever an earlier run left there is removed first. When
        another build of the same key holds the folder (the same clips built twice at
        once), this one works in a folder of its own, ``KEY.PID``, which no later
        ``--resume`` finds.

        Raises
        ------
        BuildError
            The folder cannot be created or locked.
        """
        base = builds_dir() if root is None else Path(root)
        prune_work(base, keep=key)
        for name in (key, f"{key}.{os.getpid()}"):
            folder = base / name
            try:
                folder.mkdir(parents=True, exist_ok=True)
                fd = os.open(folder / cls.LOCK, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                raise BuildError(f"{folder}: cannot make the build's work folder: "
                                 f"{exc.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as exc:
                os.close(fd)
                if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN) and name == key:
                    log.info("%s is in use by another build of the same clips", folder)
                    continue
                raise BuildError(f"{folder}: cannot lock: {exc.strerror}") from None
            break
        work = cls(folder, fd, False)
        if resume:
            work.found = work.features.is_dir() or (
                work.parts.is_dir() and any(work.parts.rglob("*.npy")))
        else:
            work.clear()
        return work

    def clear(self) -> None:
        """Remove features and parts (the folder and its lock stay)."""
        for sub in (self.features, self.parts):
            shutil.rmtree(sub, ignore_errors=True)

    def release(self) -> None:
        """Unlock and keep the folder (a later ``--resume`` reuses it)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def remove(self) -> None:
        """Remove the folder and unlock. Open memory maps of its features stay valid (the
        system keeps unlinked files that are still mapped)."""
        if self._fd is None:
            return
        shutil.rmtree(self.folder, ignore_errors=True)
        self.release()
        with contextlib.suppress(OSError):
            self.folder.parent.rmdir()  # builds/ itself, when no other build is left
