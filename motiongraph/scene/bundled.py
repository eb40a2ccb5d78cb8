"""The bundled scenes (``assets/scenes``) and what ``--scene`` names.

``--scene default`` is the bundled room, ``assets/scenes/room.json``; any other value is a
scene file's path. The folder is found as the bundled mocap is
(:func:`motiongraph.core.assets.find_assets`).
"""

from __future__ import annotations

import os
from pathlib import Path

from motiongraph.core.assets import ENV, find_assets
from motiongraph.scene.room import Room
from motiongraph.scene.roomfile import load_room

__all__ = ["DEFAULT", "DEFAULT_ROOM", "ENV", "load_scene", "scene_path", "scenes_dir"]

#: What ``--scene`` takes for the bundled room.
DEFAULT = "default"
#: The bundled room's file inside the assets folder.
DEFAULT_ROOM = Path("scenes") / "room.json"


def scenes_dir() -> Path:
    """The folder of the bundled scenes (:func:`motiongraph.core.assets.find_assets`).

    Raises
    ------
    MotionGraphError
        When no candidate folder holds ``scenes/room.json``.
    """
    return find_assets(DEFAULT_ROOM, "the bundled scenes") / "scenes"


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
