"""Per-frame geometry of a :class:`~game.render.renderer.Scene`, computed with numpy (no GL).

The renderer builds these each frame, as whole arrays so no Python runs per vertex:

- instance rows for the lit shader (``shaders/lit.vert``), one per bone capsule and one per
  visible joint sphere (:func:`figure_instances`);
- decal vertices (:data:`game.render.meshes.DECAL_STRIDE` floats each) for what lies on the
  floor: blob shadows, the trail, the dashed path, the target ring, and the flag's pennant
  (:func:`floor_decals`);
- the screen row down to which the sky band is drawn (:func:`sky_bottom`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from game.render import meshes

if TYPE_CHECKING:
    from game.render.renderer import RenderParams, Scene

#: Floats per instance row: start xyz, radius, end xyz, unused, linear rgb, glow.
INSTANCE_FLOATS = 12


def _rgb(values: tuple[float, float, float]) -> np.ndarray:
    return np.asarray(values, dtype=np.float64)


def figure_instances(scene: Scene, positions: np.ndarray,
                     params: RenderParams) -> tuple[np.ndarray, np.ndarray]:
    """Instance rows for the bone capsules and for the spheres of one figure.

    Parameters
    ----------
    scene : Scene
        The figure (its parents, colours, radii, target and ``in_transition``).
    positions : (J, 3) float64
        ``scene.positions`` as float64, metres.
    params : RenderParams
        Default colours, the transition tint and the flag pole's look.

    Returns
    -------
    bones : (B, 12) float32
        One row per drawable bone (see :func:`game.render.meshes.drawable_bones`).
    spheres : (S, 12) float32
        The joints not buried inside a bone plus, with a target, the flag pole (a long thin
        capsule) and its knob.

    Notes
    -----
    Row layout (:data:`INSTANCE_FLOATS`): start xyz, radius, end xyz, unused, linear rgb,
    glow. Colours are linearised with gamma 2 (squared) for ``shaders/lit.frag``.
    """
    p = params
    parents = np.asarray(scene.parents)
    j = positions.shape[0]
    if scene.colours is not None:
        bone_col = np.clip(np.asarray(scene.colours, dtype=np.float64), 0.0, 1.0)
        joint_col = bone_col * 0.8
    else:
        bone_col = np.broadcast_to(_rgb(p.character), (j, 3))
        joint_col = np.broadcast_to(_rgb(p.joint), (j, 3))
    glow = 0.0
    tint = 0.5 * min(1.0, max(0.0, float(scene.in_transition)))  # a bool or a fade in [0, 1]
    if tint > 0.0:
        bone_col = (1.0 - tint) * bone_col + tint * _rgb(p.transition)
        joint_col = (1.0 - tint) * joint_col + tint * _rgb(p.transition)
        glow = 0.2 * tint
    radii = (np.full(j, float(scene.bone_radius)) if scene.bone_radii is None
             else np.asarray(scene.bone_radii, dtype=np.float64))
    joint_r = (scene.joint_radius if scene.joint_radius is not None
               else 1.25 * scene.bone_radius)

    child = meshes.drawable_bones(positions, parents)
    bones = np.zeros((child.size, INSTANCE_FLOATS), dtype=np.float32)
    bones[:, 0:3] = positions[parents[child]]
    bones[:, 3] = radii[child]
    bones[:, 4:7] = positions[child]
    bones[:, 8:11] = bone_col[child] ** 2  # sRGB -> linear, gamma 2 (see shaders/lit.frag)
    bones[:, 11] = glow

    # A capsule contains a full sphere of its radius at each end, so a joint sphere no
    # larger than the thickest bone touching that joint is invisible: skip it, which saves
    # a third of the triangles on skeletons with per-bone radii.
    covered = np.zeros(j)
    np.maximum.at(covered, child, radii[child])
    np.maximum.at(covered, parents[child], radii[child])
    shown = np.flatnonzero(joint_r > covered * (1.0 + 1e-6))
    k = shown.size
    extra = 2 if scene.target is not None else 0
    spheres = np.zeros((k + extra, INSTANCE_FLOATS), dtype=np.float32)
    spheres[:k, 0:3] = positions[shown]
    spheres[:k, 3] = joint_r
    spheres[:k, 4:7] = positions[shown]
    spheres[:k, 8:11] = joint_col[shown] ** 2
    spheres[:k, 11] = glow
    if extra:
        x, z = scene.target
        top = p.pole_height
        spheres[k, 0:7] = (x, 0.0, z, 0.018, x, top, z)
        spheres[k, 8:11] = _rgb(p.pole) ** 2
        spheres[k + 1, 0:7] = (x, top, z, 0.045, x, top, z)
        spheres[k + 1, 8:11] = _rgb(p.target) ** 2
        spheres[k + 1, 11] = 0.25
    return bones, spheres


def floor_decals(scene: Scene, positions: np.ndarray,
                 params: RenderParams) -> tuple[np.ndarray, np.ndarray]:
    """Decal vertices of one figure: blended floor decals and the depth-tested pennant.

    Parameters
    ----------
    scene : Scene
        The figure (its trail, path, target and time).
    positions : (J, 3) float64
        ``scene.positions`` as float64, metres.
    params : RenderParams
        Shadow, ribbon and target looks.

    Returns
    -------
    flat : (V, DECAL_STRIDE) float32
        Triangles alpha-blended onto the floor with no depth test: the root's blob shadow,
        contact blobs under low joints, the trail, the dashed path and the target rings.
    solid : (W, DECAL_STRIDE) float32
        The target flag's waving pennant (empty without a target), drawn depth-tested.
    """
    p = params
    parts = []
    # Blob shadow at the root plus contact blobs under low joints: the root blob anchors the
    # figure, the contact blobs make feet visibly touch the floor.
    root = positions[0]
    heights = positions[:, 1]
    low = heights < p.contact_height
    fade = np.clip(1.0 - heights[low] / p.contact_height, 0.0, 1.0)
    centres = np.concatenate([root[None, [0, 2]], positions[low][:, [0, 2]]])
    radii = np.concatenate([[p.shadow_radius], 0.12 + 0.1 * (1.0 - fade)])
    # The root blob lightens as the hips rise above 1 m (a jump), like a real shadow.
    alphas = np.concatenate([[p.shadow_alpha * (1.0 - 0.5 * np.clip(root[1] - 1.0, 0, 1))],
                             0.35 * fade])
    parts.append(meshes.blobs(centres, radii, alphas))
    if scene.trail is not None and len(scene.trail) >= 2:
        trail = np.asarray(scene.trail, dtype=np.float64)
        age = np.linspace(0.0, 1.0, trail.shape[0])  # 0 = oldest
        parts.append(meshes.ribbon(trail, p.trail_width, _rgb(p.trail), 0.75 * age**1.5,
                                   height=0.002))
    if scene.path is not None and len(scene.path) >= 2:
        parts.append(meshes.ribbon(np.asarray(scene.path, dtype=np.float64), p.path_width,
                                   _rgb(p.path), 0.9, height=0.003, dashed=True))
    solid = np.zeros((0, meshes.DECAL_STRIDE), dtype=np.float32)
    if scene.target is not None:
        x, z = scene.target
        pulse = 0.5 + 0.5 * np.sin(4.0 * scene.time)
        parts.append(meshes.ring((x, z), 0.30, 0.40, _rgb(p.target), 0.95))
        # An expanding ripple that loops every 1.2 s draws the eye to the target.
        phase = (scene.time / 1.2) % 1.0
        r = 0.4 + 0.5 * phase
        parts.append(meshes.ring((x, z), r, r + 0.05, _rgb(p.target), 0.6 * (1.0 - phase)))
        parts.append(meshes.blobs(np.array([[x, z]]), np.array([0.32]),
                                  np.array([0.15 + 0.1 * pulse])))
        solid = meshes.pennant(np.array([x, 0.0, z]), p.pole_height - 0.02, 0.45,
                               _rgb(p.target), scene.time)
    flat = np.concatenate(parts) if parts else np.zeros((0, meshes.DECAL_STRIDE), np.float32)
    return np.ascontiguousarray(flat, dtype=np.float32), solid


def sky_bottom(camera: Any, vp: np.ndarray, floor_half_size: float) -> float:
    """NDC y down to which the sky band must reach so that it meets the floor's far edge.

    The floor quad ends ``floor_half_size`` metres from the eye, slightly below the true
    horizon; the band reaches a little past that edge (the floor, drawn later, covers the
    overlap) so no pixel is left unpainted and the colour buffer needs no clear.

    Parameters
    ----------
    camera : game.render.camera.FollowCamera
        Anything with ``position`` (3,) metres and ``yaw`` radians.
    vp : (4, 4) float
        Projection @ view matrix.
    floor_half_size : float
        Half the floor quad's edge, metres.

    Returns
    -------
    float
        In [-1, 1]; -1 when the floor's far edge is behind the eye.
    """
    yaw = camera.yaw
    ahead = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
    edge = np.asarray(camera.position, dtype=np.float64) * [1.0, 0.0, 1.0]
    edge = edge + 0.97 * floor_half_size * ahead
    clip = vp.astype(np.float64) @ np.append(edge, 1.0)
    if clip[3] <= 1e-6:
        return -1.0
    return float(np.clip(clip[1] / clip[3] - 0.03, -1.0, 1.0))
