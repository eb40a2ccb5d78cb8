"""The default graph: built from the bundled data on first use, then cached.

The cache key hashes the manifest, every clip and skeleton file, the build parameters and
the motiongraph version, so a changed input or a new release rebuilds it.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
from collections.abc import Callable
from pathlib import Path

from motiongraph import __version__
from motiongraph.build.assets import default_manifest
from motiongraph.core.graphfile import file_sha256

log = logging.getLogger(__name__)


def cache_dir() -> Path:
    """The user cache folder: ``$MOTIONGRAPH_CACHE``, ``$XDG_CACHE_HOME/motiongraph`` or
    ``~/.cache/motiongraph``."""
    if os.environ.get("MOTIONGRAPH_CACHE"):
        return Path(os.environ["MOTIONGRAPH_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "motiongraph"


def default_graph_key(params_dict: dict) -> str:
    """Hash of everything the default graph depends on."""
    from motiongraph.build.manifest import read_manifest

    manifest = default_manifest()
    h = hashlib.sha256()
    h.update(__version__.encode())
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
    from motiongraph.build.pipeline import BuildParams, build
    from motiongraph.build.manifest import read_manifest

    params = BuildParams()
    key = default_graph_key(params.as_dict())
    folder = cache_dir()
    path = folder / f"default-{key}.bin"
    if path.is_file() and not rebuild:
        return path
    folder.mkdir(parents=True, exist_ok=True)
    if announce:
        announce(f"building the default motion graph (first run only) into {path}")
    progress = None
    try:
        from motiongraph.cli.build import _Bars

        progress = _Bars(True)
    except ImportError:  # pragma: no cover
        progress = None
    try:
        build(read_manifest(default_manifest()), params, path, progress=progress)
    finally:
        if progress is not None:
            progress.close()
    return path
