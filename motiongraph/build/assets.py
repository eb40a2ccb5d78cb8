"""Where the bundled data lives, for a source checkout and for an installed package."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from motiongraph.core.errors import MotionGraphError

#: Environment variable that overrides the assets folder.
ENV = "MOTIONGRAPH_ASSETS"


def assets_dir() -> Path:
    """The folder holding ``mocap/default.toml``.

    Looked up in order: ``$MOTIONGRAPH_ASSETS``; ``assets/`` beside the package (a source
    checkout or an editable install); ``<prefix>/share/motiongraph/assets`` (a regular
    ``pip install``).

    Raises
    ------
    MotionGraphError
        When none of them holds the bundled data.
    """
    candidates = []
    if os.environ.get(ENV):
        candidates.append(Path(os.environ[ENV]))
    candidates.append(Path(__file__).resolve().parents[2] / "assets")
    for prefix in {sys.prefix, sys.base_prefix, os.path.expanduser("~/.local")}:
        candidates.append(Path(prefix) / "share" / "motiongraph" / "assets")
    for c in candidates:
        if (c / "mocap" / "default.toml").is_file():
            return c
    raise MotionGraphError(
        "the bundled mocap data was not found (looked in "
        + ", ".join(str(c) for c in candidates)
        + f"); reinstall motiongraph or set {ENV}"
    )


def default_manifest() -> Path:
    """The bundled clip manifest of the default character, ``mocap/default.toml``:
    subject 16's trials (``mocap/cmu16.toml``) and actions of three more actors."""
    return assets_dir() / "mocap" / "default.toml"
