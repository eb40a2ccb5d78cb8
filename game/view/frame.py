"""One frame of mgview for the renderer: the scene of figures, camera framing, the sidecar.

Shared by the window (:mod:`game.view.app`) and the export (:mod:`game.view.export`), so
both draw the same picture of the same viewer state.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from game.render.camera import camera_record
from game.view.show import GHOST_RADIUS
from game.view.viewer import Viewer

#: Camera yaw of the default view: looking towards -Z (at figures facing +Z), turned 0.5 rad
#: so that side-by-side figures are seen from the front-right, not flat on.
VIEW_YAW = math.pi - 0.5


def figure_scene(viewer: Viewer, scene_cls: Any, t: float) -> Any:
    """The renderer scene of the viewer's current frame.

    Parameters
    ----------
    viewer : Viewer
    scene_cls : type
        :class:`game.render.renderer.Scene`.
    t : float
        Seconds, for the renderer's marker animation.

    Returns
    -------
    Scene
        Figure 0 (the main track), with the other tracks as its ``figures``; ghosts get
        thinner joint spheres as well as their thinner bones.
    """
    scenes = []
    for tr, pos, tint in viewer.figures():
        colours = None if tr.colour is None else np.tile(tr.colour, (pos.shape[0], 1))
        # bone_radii sets the bones; bone_radius still sizes the joint spheres
        thin = {"bone_radius": scene_cls.bone_radius * GHOST_RADIUS} if tr.ghost else {}
        scenes.append(scene_cls(positions=pos, parents=tr.parents, colours=colours,
                                bone_radii=tr.radii, in_transition=tint, time=t, **thin))
    main = scenes[0]
    main.figures = tuple(scenes[1:])
    return main


def frame_camera(camera: Any, viewer: Viewer, yaw: float | None) -> None:
    """Snap the camera to the figures, far enough back to see the whole row.

    Parameters
    ----------
    camera : game.render.camera.FollowCamera
    viewer : Viewer
    yaw : float or None
        Camera yaw to snap to, radians (e.g. :data:`VIEW_YAW`); None keeps the current one.
    """
    # half the horizontal field of view covers about 0.8 distance units at 16:9
    want = max(camera.params.distance, (viewer.extent() + 1.2) / 0.8)
    steps = -math.log(want / camera.distance_goal) / math.log(camera.params.zoom_step)
    camera.zoom(steps)
    camera.snap(viewer.focus(), yaw)


def sidecar(viewer: Viewer, camera: Any, size: tuple[int, int]) -> dict[str, Any]:
    """What a frame shows, as JSON-ready values: :meth:`Viewer.state`, the joints drawn and
    the camera.

    Parameters
    ----------
    viewer : Viewer
    camera : game.render.camera.FollowCamera
    size : (int, int)
        Viewport width and height, pixels.

    Returns
    -------
    dict
        :meth:`Viewer.state` plus ``joints`` ((N, 3) world positions, metres, rounded to
        10 µm: all figures' joints concatenated), ``figure_joints`` (each figure's joint
        count) and the camera's matrices as :func:`game.render.camera.camera_record` writes
        them.
    """
    figs = viewer.figures()
    out = viewer.state()
    out.update(camera_record(camera, size))
    out["joints"] = np.round(np.concatenate([p for _, p, _ in figs]), 5).tolist()
    out["figure_joints"] = [int(p.shape[0]) for _, p, _ in figs]
    return out
