"""The default graph: built from the bundled data on first use, then cached.

The cache key hashes what determines the graph file's bytes: the source of the packages
the build runs (:data:`BUILD_PACKAGES` of motiongraph), the motiongraph, NumPy and SciPy
versions, the build parameters, the manifest and every clip and skeleton file. A change
to any of them builds a new graph under a new name.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import scipy

import motiongraph
from motiongraph import __version__
from motiongraph.build.assets import default_manifest
from motiongraph.build.progress import ProgressBars
from motiongraph.core.graphfile import file_sha256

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


def source_digest(package_root: Path | None = None) -> str:
    """SHA-256 (hex) of the Python sources of :data:`BUILD_PACKAGES`.

    Parameters
    ----------
    package_root : Path, optional
        The ``motiongraph`` package folder; default the one imported.

    Every ``.py`` file under each package is hashed with its path relative to
    ``package_root``, in sorted order, so an edit, a new module or a rename changes the
    digest.
    """
    root = Path(motiongraph.__file__).parent if package_root is None else Path(package_root)
    h = hashlib.sha256()
    for package in BUILD_PACKAGES:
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
    rebuild: bool = False, announce: Callable[[str], None] | None = None
) -> Path:
    """Path of the cached default graph, building it first when needed.

    Parameters
    ----------
    rebuild : bool
        Build even when a cached graph exists.
    announce : callable(str), optional
        Told what is happening (e.g. print), before a build starts.
    """
    from motiongraph.build.manifest import read_manifest
    from motiongraph.build.pipeline import BuildParams, build

    params = BuildParams()
    key = default_graph_key(params.as_dict())
    folder = cache_dir()
    path = folder / f"default-{key}.bin"
    if path.is_file() and not rebuild:
        return path
    folder.mkdir(parents=True, exist_ok=True)
    if announce:
        announce(f"building the default motion graph (first run only) into {path}")
    progress = ProgressBars(True)
    try:
        build(read_manifest(default_manifest()), params, path, progress=progress)
    finally:
        progress.close()
    return path
