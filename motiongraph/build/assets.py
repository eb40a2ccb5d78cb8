"""Where the bundled data lives, for a source checkout and for an installed package."""

from __future__ import annotations

from pathlib import Path

from motiongraph.core.assets import ENV, find_assets

__all__ = ["ENV", "assets_dir", "default_manifest"]

def assets_dir() -> Path:
    """The folder holding ``mocap/default.toml``
    (:func:`motiongraph.core.assets.find_assets`).

    Raises
    ------
    MotionGraphError
        When no candidate folder holds the bundled data.
    """
    return find_assets(Path("mocap") / "default.toml", "the bundled mocap data")


def default_manifest() -> Path:
    """The bundled clip manifest of the default character, ``mocap/default.toml``:
    subject 16's trials (``mocap/cmu16.toml``) and actions of three more actors."""
    return assets_dir() / "mocap" / "default.toml"
