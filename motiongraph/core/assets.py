"""Where the bundled data lives, for a source checkout and for an installed package."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from motiongraph.core.errors import MotionGraphError

#: Environment variable that overrides the assets folder.
ENV = "MOTIONGRAPH_ASSETS"


def find_assets(marker: str | os.PathLike[str], what: str) -> Path:
    """The assets folder that holds ``marker`` (a path inside it).

    Looked up in order: ``$MOTIONGRAPH_ASSETS``; ``assets/`` beside the package (a source
    checkout or an editable install); ``<prefix>/share/motiongraph/assets`` (a regular
    ``pip install``).

    Parameters
    ----------
    marker : path-like
        A file the folder must hold, relative to it (``mocap/default.toml``).
    what : str
        What is looked for, for the message (``"the bundled mocap data"``).

    Raises
    ------
    MotionGraphError
        When none of them holds ``marker``.
    """
    candidates = []
    if os.environ.get(ENV):
        candidates.append(Path(os.environ[ENV]))
    candidates.append(Path(__file__).resolve().parents[2] / "assets")
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix, os.path.expanduser("~/.local"))):
        candidates.append(Path(prefix) / "share" / "motiongraph" / "assets")
    for c in candidates:
        if (c / marker).is_file():
            return c
    raise MotionGraphError(
        f"{what} was not found (looked in " + ", ".join(str(c) for c in candidates)
        + f"); reinstall motiongraph or set {ENV}"
    )
