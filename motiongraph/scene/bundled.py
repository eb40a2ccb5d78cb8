"""The bundled scenes (``assets/scenes``) and what ``--scene`` names.

``--scene default`` is the bundled room, ``assets/scenes/room.json``; any other value is a
scene file's path. The folder is found as the bundled mocap is
(:func:`motiongraph.build.assets.assets_dir`), without importing the build side:
``$MOTIONGRAPH_ASSETS``, then ``assets/`` beside the package (a source checkout or an editable
install), then ``<prefix>/share/motiongraph/assets`` (a regular ``pip install``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from motiongraph.core.errors import MotionGraphError
from motiongraph.scene.room import Room
from motiongraph.scene.roomfile import load_room

#: Environment variable that overrides the assets folder (as for the bundled mocap).
ENV = "MOTIONGRAPH_ASSETS"
#: What ``--scene`` takes for the bundled room.
DEFAULT = "default"
#: The bundled room's file inside the assets folder.
DEFAULT_ROOM = Path("scenes") / "room.json"


def scenes_dir() -> Path:
    """The folder of the bundled scenes.

    Raises
    ------
    MotionGraphError
        When no candidate folder holds ``scenes/room.json``.
    """
    candidates = []
    if os.environ.get(ENV):
        candidates.append(Path(os.environ[ENV]))
    candidates.append(Path(__file__).resolve().parents[2] / "assets")
    for prefix in dict.fromkeys((sys.prefix, sys.base_prefix,
                                 os.path.expanduser("~/.local"))):
        candidates.append(Path(prefix) / "share" / "motiongraph" / "assets")
    for c in candidates:
        if (c / DEFAULT_ROOM).is_file():
            return c / "scenes"
    raise MotionGraphError(
        "the bundled scenes were not found (looked in "
        + ", ".join(str(c / "scenes") for c in candidates)
        + f"); reinstall motiongraph or set {ENV}"
    )


def scene_path(arg: str | os.PathLike[str]) -> Path:
    """The scene file ``--scene ARG`` names: the bundled room for ``default``, else ARG."""
    if str(arg) == DEFAULT:
        return scenes_dir() / DEFAULT_ROOM.name
    return Path(arg)


def load_scene(arg: str | os.PathLike[str]) -> Room:
    """Read the room ``--scene ARG`` names (see :func:`scene_path`).

    Raises
    ------
    FormatError
        The file is missing or malformed (one line naming it).
    MotionGraphError
        ``default`` and the bundled scenes are not installed.
    """
    return load_room(scene_path(arg))
