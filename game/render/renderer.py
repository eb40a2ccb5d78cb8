"""Draw a skeleton pose on a fading checkered floor with OpenGL (GLSL 1.20, GL >= 3.3).

The renderer knows nothing about motion graphs: it receives a :class:`Scene` of arrays per
frame. Per frame it builds, with numpy, one row per bone/joint and one triangle list of floor
decals, uploads them to streaming buffers and issues at most six draw calls; no Python runs per
vertex. In drawing order:

1. sky: a band from the top of the screen down to just past the floor's far edge, coloured per
   vertex (zenith-to-horizon gradient);
2. the room's obstacles, if any (:meth:`Renderer.set_room`): one draw of static lit
   triangles (:mod:`game.render.room`) that writes depth, cut away where they stand between
   the eye and the character;
3. floor: one large quad under the eye whose shader draws a box-filtered checker (it averages
   to flat grey with distance instead of moiré) fading into the horizon colour (fog); it
   writes no depth and is tested only against the room's, so it is not shaded behind walls;
4. decals, alpha-blended onto the floor writing no depth: the room's contact shadows (a
   static buffer), soft blob shadows (one under the root, contact blobs under low joints),
   the fading trail, the dashed planned path and the pulsing target ring; then the target
   flag's waving pennant (depth-tested and written);
5. character: one instanced draw of a unit capsule per bone and one of a coarser unit sphere
   per visible joint, plus the flag pole (see :mod:`game.render.meshes` for the capsule trick).

Performance on Mesa llvmpipe (no GPU) shaped the design: with 4x MSAA its cost is mostly
per-sample writes and per-triangle setup, not shader arithmetic. So every pixel is filled about
once (no colour clear; the sky skips the floor's area; the floor writes no depth), the sky and
floor are drawn single-sampled (they are antialiased analytically), the meshes are modestly
tessellated, and joint spheres buried inside their bones are not drawn at all.

The per-frame arrays come from :mod:`game.render.geometry`; the shaders are the files
``game/render/shaders/{sky,floor,decal,lit,solid}.{vert,frag}``, loaded and compiled through
:mod:`game.render.glsl`, which also imports OpenGL lazily (see there why). Only call GL
methods with a current context (after creating a :class:`game.window.Window`); instancing
needs ``glVertexAttribDivisor`` (GL 3.3).
"""

from __future__ import annotations

import ctypes
import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from game.render import meshes
from game.render.geometry import (
    INSTANCE_FLOATS,
    figure_instances,
    floor_decals,
    sky_bottom,
)
from game.render.glsl import RendererError, gl, load_program, uniform_locations
from game.render.room import SOLID_STRIDE, RoomDrawing

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RenderParams:
    """Look of the scene, built once. Colours are sRGB triples in [0, 1].

    Attributes
    ----------
    sky_zenith, sky_horizon : (3,) float
        Sky gradient; the horizon colour is also the fog colour, so the floor fades into it.
    floor_light, floor_dark : (3,) float
        Checker tile colours.
    tile_size : float
        Checker tile edge, metres.
    floor_half_size : float
        Half the edge of the floor quad, metres (it is centred under the eye).
    fog_start, fog_end : float
        View depth (metres in front of the eye) where the fade starts and where it is
        complete.
    character, joint, transition : (3,) float
        Default bone colour, default joint colour, and the colour the figure shifts to while
        ``Scene.in_transition`` is set.
    trail, path, target, pole : (3,) float
        Trail ribbon, planned path, target ring/flag and flag pole colours.
    shadow_radius, shadow_alpha : float
        Blob shadow under the root: radius in metres and peak darkening.
    contact_height : float
        Joints below this height (metres) also cast a small contact blob that fades with height.
    trail_width, path_width, path_dash : float
        Ribbon widths and the dash period of the path, metres.
    pole_height : float
        Height of the target flag pole, metres.
    cutaway_radius : float
        The room's obstacles are not drawn within this distance (metres) of the line from the
        eye to the character's root, between the two, so that they never hide it (0: never
        cut away).
    """

    sky_zenith: tuple[float, float, float] = (0.33, 0.53, 0.82)
    sky_horizon: tuple[float, float, float] = (0.80, 0.86, 0.92)
    floor_light: tuple[float, float, float] = (0.80, 0.81, 0.83)
    floor_dark: tuple[float, float, float] = (0.60, 0.63, 0.67)
    tile_size: float = 1.0
    floor_half_size: float = 300.0
    fog_start: float = 12.0
    fog_end: float = 75.0
    character: tuple[float, float, float] = (0.95, 0.52, 0.20)
    joint: tuple[float, float, float] = (0.82, 0.30, 0.12)
    transition: tuple[float, float, float] = (0.92, 0.30, 0.72)
    trail: tuple[float, float, float] = (1.0, 1.0, 1.0)
    path: tuple[float, float, float] = (0.10, 0.62, 0.95)
    target: tuple[float, float, float] = (0.05, 0.78, 0.85)
    pole: tuple[float, float, float] = (0.92, 0.92, 0.94)
    shadow_radius: float = 0.55
    shadow_alpha: float = 0.5
    contact_height: float = 0.35
    trail_width: float = 0.07
    path_width: float = 0.06
    path_dash: float = 0.35
    pole_height: float = 1.5
    cutaway_radius: float = 0.9


@dataclass
class Scene:
    """What to draw in one frame.

    Attributes
    ----------
    positions : (J, 3) float
        World joint positions, metres; joint 0 is the root.
    parents : (J,) int
        Parent of each joint, -1 for the root; parents come before children. Each non-root
        joint j is drawn as a capsule from ``positions[parents[j]]`` to ``positions[j]``
        (skipped when shorter than 0.1 mm) and every joint as a sphere (left out where it
        would be buried inside a bone at least as thick).
    colours : (J, 3) float or None
        sRGB colour per joint in [0, 1]; the bone ending at joint j takes colour j. None uses
        ``RenderParams.character`` / ``.joint``.
    bone_radius : float
        Capsule radius, metres.
    bone_radii : (J,) float or None
        Per-bone radius override (the bone ending at joint j), metres, e.g. a thick torso and
        a round head. None uses ``bone_radius`` everywhere.
    joint_radius : float or None
        Joint sphere radius, metres; None means ``1.25 * bone_radius``.
    trail : (T, 3) float or None
        Recent root positions, oldest first, metres; drawn on the floor fading towards the
        oldest end.
    target : (float, float) or None
        Walk target (x, z) on the floor, metres: drawn as a pulsing ring and a flag.
    path : (P, 3) float or None
        Planned path polyline, metres, drawn dashed on the floor.
    in_transition : bool or float
        Tint the figure with ``RenderParams.transition`` (e.g. while blending between clips):
        True, or how much in [0, 1] (1 = True), so that a tint can fade in and out.
    time : float
        Seconds, for the marker animation only (injected: the renderer reads no clock).
    figures : tuple of Scene
        More figures drawn in the same frame (e.g. clips side by side), each with its own
        positions, parents, colours, radii, shadows and ``in_transition``; their ``figures``
        are ignored. The camera and sky come from this scene.
    """

    positions: np.ndarray
    parents: np.ndarray
    colours: np.ndarray | None = None
    bone_radius: float = 0.035
    bone_radii: np.ndarray | None = None
    joint_radius: float | None = None
    trail: np.ndarray | None = None
    target: tuple[float, float] | None = None
    path: np.ndarray | None = None
    in_transition: bool | float = False
    time: float = 0.0
    figures: tuple[Scene, ...] = ()

    def validate(self) -> None:
        """Check shapes at the boundary; raise ValueError naming the field."""
        pos = np.asarray(self.positions)
        par = np.asarray(self.parents)
        if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 1:
            raise ValueError(f"Scene.positions must have shape (J, 3), got {pos.shape}")
        j = pos.shape[0]
        if par.shape != (j,):
            raise ValueError(f"Scene.parents must have shape ({j},), got {par.shape}")
        if par[0] != -1 or (par[1:] >= np.arange(1, j)).any() or (par[1:] < 0).any():
            raise ValueError("Scene.parents must have -1 for joint 0 only and each parent "
                             "before its child")
        for name, arr, width in (("colours", self.colours, 3), ("trail", self.trail, 3),
                                 ("path", self.path, 3)):
            if arr is None:
                continue
            a = np.asarray(arr)
            if a.ndim != 2 or a.shape[1] != width or (name == "colours" and a.shape[0] != j):
                want = f"({j}, 3)" if name == "colours" else "(N, 3)"
                raise ValueError(f"Scene.{name} must have shape {want}, got {a.shape}")
        if self.bone_radii is not None and np.shape(self.bone_radii) != (j,):
            raise ValueError(f"Scene.bone_radii must have shape ({j},), "
                             f"got {np.shape(self.bone_radii)}")
        for fig in self.figures:
            fig.validate()


# Sun direction (towards the light): high, from the front-left of a character facing +Z, so the
# figure is lit from the side the default camera sees.
_SUN_DIR = np.array([0.45, 0.85, -0.35]) / np.linalg.norm([0.45, 0.85, -0.35])
_SUN_COL = np.array([1.0, 0.96, 0.88])
_AMBIENT_SKY = np.array([0.62, 0.74, 0.95])
_AMBIENT_GROUND = np.array([0.55, 0.50, 0.45])

#: Bytes per float in the vertex buffers.
_FLOAT = 4


class Renderer:
    """Draws :class:`Scene` frames with a camera from :mod:`game.render.camera`.

    Parameters
    ----------
    params : RenderParams or None
        Look; defaults to :class:`RenderParams()`.

    Notes
    -----
    Call :meth:`init_gl` once with a current context, :meth:`resize` on every window resize,
    then :meth:`render` each frame. Streaming buffers are re-specified each frame
    (``GL_STREAM_DRAW``), which lets the driver orphan the old storage instead of stalling.

    Fill rate is what llvmpipe runs out of first, so every screen pixel is shaded about once:
    the sky covers only the band above the horizon, the floor (which covers the rest) writes no
    depth, and the sky's colour is computed per vertex on a coarse screen grid rather than
    per pixel.
    """

    def __init__(self, params: RenderParams | None = None) -> None:
        self.params = params if params is not None else RenderParams()
        self.width = 1
        self.height = 1
        self._ready = False
        self.gl_info: dict[str, str] = {}

    # ----------------------------------------------------------------- setup
    def init_gl(self) -> None:
        """Build shaders, meshes and buffers. Needs a current GL (>= 3.3) context.

        Raises
        ------
        RendererError
            If the context is older than GL 3.3 or a shader does not build.
        """
        g = gl()
        version = g.glGetString(g.GL_VERSION)
        self.gl_info = {
            "version": (version or b"?").decode(errors="replace"),
            "renderer": (g.glGetString(g.GL_RENDERER) or b"?").decode(errors="replace"),
            "samples": str(int(g.glGetIntegerv(g.GL_SAMPLES))),
        }
        try:
            major, minor = self.gl_info["version"].split()[0].split(".")[:2]
            ver = (int(major), int(minor))
        except ValueError:
            ver = (0, 0)
        if ver < (3, 3):
            raise RendererError(f"need OpenGL 3.3 or newer, got {self.gl_info['version']!r}")
        log.info("GL %s on %s, %s samples", self.gl_info["version"], self.gl_info["renderer"],
                 self.gl_info["samples"])

        self._lit = load_program("lit", {"a_vert": 0, "i_p0r": 1, "i_p1": 2, "i_col": 3})
        self._lit_u = uniform_locations(self._lit, (
            "u_vp", "u_eye", "u_fwd", "u_fog", "u_sun_dir", "u_sun_col", "u_sky_col",
            "u_ground_col", "u_fog_col"))
        self._floor = load_program("floor", {"a_xz": 0})
        self._floor_u = uniform_locations(self._floor, (
            "u_eye", "u_half", "u_fog", "u_vp", "u_light", "u_dark", "u_fog_col", "u_tile"))
        self._sky = load_program("sky", {"a_st": 0})
        self._sky_u = uniform_locations(self._sky, ("u_inv_vp", "u_bottom", "u_zenith",
                                                    "u_horizon"))
        self._decal = load_program("decal", {"a_pos": 0, "a_col": 1, "a_uvm": 2})
        self._decal_u = uniform_locations(self._decal, ("u_vp", "u_eye", "u_fwd", "u_fog_col",
                                                        "u_fog", "u_dash"))
        self._solid = load_program("solid", {"a_pos": 0, "a_normal": 1, "a_col": 2})
        self._solid_u = uniform_locations(self._solid, (
            "u_vp", "u_eye", "u_fwd", "u_fog", "u_sun_dir", "u_sun_col", "u_sky_col",
            "u_ground_col", "u_fog_col", "u_focus", "u_cut"))
        self._buffers: list[int] = []
        self._vaos: list[int] = []

        # Character: bones and spheres use separate unit meshes (spheres coarser: they are
        # small and partly buried), each with its own VAO and streaming instance buffer.
        # Tessellation is modest because llvmpipe's per-triangle cost under MSAA dominates
        # the character's cost; per-pixel normals keep the shading smooth anyway.
        self._bone_vao, self._bone_inst, self._bone_count = self._instanced_mesh(
            *meshes.unit_capsule(segments=14, cap_rings=3))
        self._joint_vao, self._joint_inst, self._joint_count = self._instanced_mesh(
            *meshes.unit_capsule(segments=12, cap_rings=3))

        self._floor_vao = self._new_vao()
        quad = np.array([[-1, -1], [1, -1], [1, 1], [-1, -1], [1, 1], [-1, 1]], np.float32)
        self._static_buffer(g.GL_ARRAY_BUFFER, quad)
        g.glEnableVertexAttribArray(0)
        g.glVertexAttribPointer(0, 2, g.GL_FLOAT, g.GL_FALSE, 0, None)

        sky = meshes.screen_grid()
        self._sky_vao = self._new_vao()
        self._static_buffer(g.GL_ARRAY_BUFFER, sky)
        g.glEnableVertexAttribArray(0)
        g.glVertexAttribPointer(0, 2, g.GL_FLOAT, g.GL_FALSE, 0, None)
        self._sky_count = int(sky.shape[0])

        # Decals: one streaming buffer of DECAL_STRIDE floats per vertex.
        self._decal_vao = self._new_vao()
        self._decal_vbo = self._new_buffer()
        g.glBindBuffer(g.GL_ARRAY_BUFFER, self._decal_vbo)
        dstride = meshes.DECAL_STRIDE * _FLOAT
        for loc, size, offset in ((0, 3, 0), (1, 4, 3), (2, 3, 7)):
            g.glEnableVertexAttribArray(loc)
            g.glVertexAttribPointer(loc, size, g.GL_FLOAT, g.GL_FALSE, dstride,
                                    ctypes.c_void_p(offset * _FLOAT))

        # The room: static solids and their static floor shadows (filled by set_room).
        self._room_vao = self._new_vao()
        self._room_vbo = self._new_buffer()
        g.glBindBuffer(g.GL_ARRAY_BUFFER, self._room_vbo)
        sstride = SOLID_STRIDE * _FLOAT
        for loc in (0, 1, 2):
            g.glEnableVertexAttribArray(loc)
            g.glVertexAttribPointer(loc, 3, g.GL_FLOAT, g.GL_FALSE, sstride,
                                    ctypes.c_void_p(3 * loc * _FLOAT))
        self._room_shadow_vao = self._new_vao()
        self._room_shadow_vbo = self._new_buffer()
        g.glBindBuffer(g.GL_ARRAY_BUFFER, self._room_shadow_vbo)
        for loc, size, offset in ((0, 3, 0), (1, 4, 3), (2, 3, 7)):
            g.glEnableVertexAttribArray(loc)
            g.glVertexAttribPointer(loc, size, g.GL_FLOAT, g.GL_FALSE, dstride,
                                    ctypes.c_void_p(offset * _FLOAT))
        self._room_count = 0
        self._room_shadow_count = 0
        g.glBindVertexArray(0)
        g.glBindBuffer(g.GL_ARRAY_BUFFER, 0)

        g.glEnable(g.GL_MULTISAMPLE)
        g.glDepthFunc(g.GL_LEQUAL)
        g.glFrontFace(g.GL_CCW)
        g.glCullFace(g.GL_BACK)
        self._ready = True

    def _new_vao(self) -> int:
        g = gl()
        vao = int(g.glGenVertexArrays(1))
        g.glBindVertexArray(vao)
        self._vaos.append(vao)
        return vao

    def _new_buffer(self) -> int:
        buf = int(gl().glGenBuffers(1))
        self._buffers.append(buf)
        return buf

    def _static_buffer(self, target: int, data: np.ndarray) -> int:
        g = gl()
        buf = self._new_buffer()
        g.glBindBuffer(target, buf)
        g.glBufferData(target, data.nbytes, np.ascontiguousarray(data), g.GL_STATIC_DRAW)
        return buf

    def _instanced_mesh(self, verts: np.ndarray, idx: np.ndarray) -> tuple[int, int, int]:
        """VAO with a static unit mesh (attribute 0) and a streaming instance buffer (1-3)."""
        g = gl()
        vao = self._new_vao()
        self._static_buffer(g.GL_ARRAY_BUFFER, verts)
        g.glEnableVertexAttribArray(0)
        g.glVertexAttribPointer(0, 4, g.GL_FLOAT, g.GL_FALSE, 0, None)
        self._static_buffer(g.GL_ELEMENT_ARRAY_BUFFER, idx)
        inst = self._new_buffer()
        g.glBindBuffer(g.GL_ARRAY_BUFFER, inst)
        stride = INSTANCE_FLOATS * _FLOAT
        for loc in (1, 2, 3):
            g.glEnableVertexAttribArray(loc)
            g.glVertexAttribPointer(loc, 4, g.GL_FLOAT, g.GL_FALSE, stride,
                                    ctypes.c_void_p((loc - 1) * 4 * _FLOAT))
            g.glVertexAttribDivisor(loc, 1)
        return vao, inst, int(idx.size)

    def set_room(self, drawing: RoomDrawing | None) -> None:
        """Draw a room's obstacles and their shadows in every frame from now on (None: none).

        Parameters
        ----------
        drawing : RoomDrawing or None
            From :func:`game.render.room.room_drawing`; uploaded once to static buffers.
        """
        if not self._ready:
            raise RendererError("Renderer.set_room called before init_gl()")
        g = gl()
        solids = np.zeros((0, SOLID_STRIDE), np.float32) if drawing is None else drawing.solids
        shadows = (np.zeros((0, meshes.DECAL_STRIDE), np.float32) if drawing is None
                   else drawing.shadows)
        for buf, data in ((self._room_vbo, solids), (self._room_shadow_vbo, shadows)):
            g.glBindBuffer(g.GL_ARRAY_BUFFER, buf)
            data = np.ascontiguousarray(data, dtype=np.float32)
            g.glBufferData(g.GL_ARRAY_BUFFER, max(data.nbytes, 4), data if data.size else None,
                           g.GL_STATIC_DRAW)
        g.glBindBuffer(g.GL_ARRAY_BUFFER, 0)
        self._room_count = int(solids.shape[0])
        self._room_shadow_count = int(shadows.shape[0])

    def resize(self, width: int, height: int) -> None:
        """Set the viewport to ``width`` x ``height`` pixels (clamped to at least 1)."""
        self.width, self.height = max(1, int(width)), max(1, int(height))
        if self._ready:
            gl().glViewport(0, 0, self.width, self.height)

    def release(self) -> None:
        """Delete GL objects (optional: destroying the context frees them too)."""
        if not self._ready:
            return
        g = gl()
        g.glDeleteBuffers(len(self._buffers), self._buffers)
        g.glDeleteVertexArrays(len(self._vaos), self._vaos)
        for prog in (self._lit, self._floor, self._sky, self._decal, self._solid):
            g.glDeleteProgram(prog)
        self._ready = False

    # ----------------------------------------------------------------- frame
    def render(self, camera: Any, scene: Scene) -> None:
        """Draw one frame into the current framebuffer.

        Parameters
        ----------
        camera : game.render.camera.FollowCamera
            Anything with ``view_matrix()``, ``projection_matrix(aspect)``, ``position``,
            and ``yaw``.
        scene : Scene
            The frame's content; validated here.
        """
        if not self._ready:
            raise RendererError("Renderer.render called before init_gl()")
        scene.validate()
        g = gl()
        p = self.params
        view = camera.view_matrix()
        proj = camera.projection_matrix(self.width / self.height)
        vp = (proj @ view).astype(np.float32)
        eye = tuple(float(v) for v in camera.position)
        fwd = tuple(float(v) for v in -view[2, :3])  # the eye looks down its -Z
        fog = (p.fog_start, p.fog_end)

        g.glDepthMask(g.GL_TRUE)
        g.glClear(g.GL_DEPTH_BUFFER_BIT)  # sky + floor cover every pixel: no colour clear
        g.glDisable(g.GL_DEPTH_TEST)
        g.glDepthMask(g.GL_FALSE)
        g.glDisable(g.GL_BLEND)
        g.glDisable(g.GL_CULL_FACE)
        # The sky is smooth and the floor's checker is box-filtered in its shader, so they gain
        # nothing from multisampling; single-sample rasterisation fills faster on llvmpipe.
        g.glDisable(g.GL_MULTISAMPLE)

        # 1. Sky band above the horizon.
        bottom = sky_bottom(camera, vp, p.floor_half_size)
        if bottom < 1.0:
            rot_view = view.copy()
            rot_view[:3, 3] = 0.0
            inv_vp = np.linalg.inv(proj @ rot_view).astype(np.float32)
            u = self._sky_u
            g.glUseProgram(self._sky)
            g.glUniformMatrix4fv(u["u_inv_vp"], 1, g.GL_TRUE, inv_vp)
            g.glUniform1f(u["u_bottom"], bottom)
            g.glUniform3f(u["u_zenith"], *p.sky_zenith)
            g.glUniform3f(u["u_horizon"], *p.sky_horizon)
            g.glBindVertexArray(self._sky_vao)
            g.glDrawArrays(g.GL_TRIANGLES, 0, self._sky_count)

        positions = np.asarray(scene.positions, dtype=np.float64)
        room = self._room_count > 0
        if room:
            # 2. The room's obstacles first, writing depth, so that the floor and its decals
            # are not shaded where a wall stands in front of them (fill rate is what llvmpipe
            # runs out of); cut away between the eye and the character.
            g.glEnable(g.GL_MULTISAMPLE)
            g.glEnable(g.GL_DEPTH_TEST)
            g.glDepthMask(g.GL_TRUE)
            g.glEnable(g.GL_CULL_FACE)
            u = self._solid_u
            g.glUseProgram(self._solid)
            g.glUniformMatrix4fv(u["u_vp"], 1, g.GL_TRUE, vp)
            g.glUniform3f(u["u_eye"], *eye)
            g.glUniform3f(u["u_fwd"], *fwd)
            g.glUniform2f(u["u_fog"], *fog)
            g.glUniform3f(u["u_sun_dir"], *_SUN_DIR)
            g.glUniform3f(u["u_sun_col"], *_SUN_COL)
            g.glUniform3f(u["u_sky_col"], *_AMBIENT_SKY)
            g.glUniform3f(u["u_ground_col"], *_AMBIENT_GROUND)
            g.glUniform3f(u["u_fog_col"], *p.sky_horizon)
            g.glUniform3f(u["u_focus"], *(float(v) for v in positions[0]))
            g.glUniform1f(u["u_cut"], p.cutaway_radius)
            g.glBindVertexArray(self._room_vao)
            g.glDrawArrays(g.GL_TRIANGLES, 0, self._room_count)
            g.glDisable(g.GL_CULL_FACE)
            g.glDepthMask(g.GL_FALSE)  # the floor and the flat decals write no depth
            g.glDisable(g.GL_MULTISAMPLE)

        # 3. Floor: no depth writes (nothing is drawn under it), tested only against the room;
        # covers the rest.
        u = self._floor_u
        g.glUseProgram(self._floor)
        g.glUniformMatrix4fv(u["u_vp"], 1, g.GL_TRUE, vp)
        g.glUniform3f(u["u_eye"], *eye)
        g.glUniform1f(u["u_half"], p.floor_half_size)
        g.glUniform2f(u["u_fog"], *fog)
        g.glUniform3f(u["u_light"], *p.floor_light)
        g.glUniform3f(u["u_dark"], *p.floor_dark)
        g.glUniform3f(u["u_fog_col"], *p.sky_horizon)
        g.glUniform1f(u["u_tile"], p.tile_size)
        g.glBindVertexArray(self._floor_vao)
        g.glDrawArrays(g.GL_TRIANGLES, 0, 6)

        g.glEnable(g.GL_MULTISAMPLE)

        # 4. Floor decals, blended (the room's contact shadows first); everything drawn later
        # stands above them.
        flat, solid = floor_decals(scene, positions, p)
        extra = [(fig, np.asarray(fig.positions, dtype=np.float64)) for fig in scene.figures]
        if extra:
            decals = [floor_decals(fig, pos, p) for fig, pos in extra]
            flat = np.concatenate([flat, *(d[0] for d in decals)])
            solid = np.concatenate([solid, *(d[1] for d in decals)])
        g.glUseProgram(self._decal)
        u = self._decal_u
        g.glUniformMatrix4fv(u["u_vp"], 1, g.GL_TRUE, vp)
        g.glUniform3f(u["u_eye"], *eye)
        g.glUniform3f(u["u_fwd"], *fwd)
        g.glUniform3f(u["u_fog_col"], *p.sky_horizon)
        g.glUniform2f(u["u_fog"], *fog)
        g.glUniform1f(u["u_dash"], p.path_dash)
        g.glEnable(g.GL_BLEND)
        g.glBlendFunc(g.GL_SRC_ALPHA, g.GL_ONE_MINUS_SRC_ALPHA)
        if room:
            g.glBindVertexArray(self._room_shadow_vao)
            g.glDrawArrays(g.GL_TRIANGLES, 0, self._room_shadow_count)
        g.glBindVertexArray(self._decal_vao)
        g.glBindBuffer(g.GL_ARRAY_BUFFER, self._decal_vbo)
        if flat.shape[0]:
            g.glBufferData(g.GL_ARRAY_BUFFER, flat.nbytes, flat, g.GL_STREAM_DRAW)
            g.glDrawArrays(g.GL_TRIANGLES, 0, flat.shape[0])
        g.glDisable(g.GL_BLEND)
        g.glEnable(g.GL_DEPTH_TEST)
        g.glDepthMask(g.GL_TRUE)
        if solid.shape[0]:
            g.glBufferData(g.GL_ARRAY_BUFFER, solid.nbytes, solid, g.GL_STREAM_DRAW)
            g.glDrawArrays(g.GL_TRIANGLES, 0, solid.shape[0])

        # 5. Character and flag pole: two instanced draws.
        bones, joints = figure_instances(scene, positions, p)
        if extra:
            inst = [figure_instances(fig, pos, p) for fig, pos in extra]
            bones = np.concatenate([bones, *(i[0] for i in inst)])
            joints = np.concatenate([joints, *(i[1] for i in inst)])
        g.glEnable(g.GL_CULL_FACE)
        g.glUseProgram(self._lit)
        u = self._lit_u
        g.glUniformMatrix4fv(u["u_vp"], 1, g.GL_TRUE, vp)
        g.glUniform3f(u["u_eye"], *eye)
        g.glUniform3f(u["u_fwd"], *fwd)
        g.glUniform2f(u["u_fog"], *fog)
        g.glUniform3f(u["u_sun_dir"], *_SUN_DIR)
        g.glUniform3f(u["u_sun_col"], *_SUN_COL)
        g.glUniform3f(u["u_sky_col"], *_AMBIENT_SKY)
        g.glUniform3f(u["u_ground_col"], *_AMBIENT_GROUND)
        g.glUniform3f(u["u_fog_col"], *p.sky_horizon)
        for vao, buf, count, inst in ((self._bone_vao, self._bone_inst, self._bone_count, bones),
                                      (self._joint_vao, self._joint_inst, self._joint_count,
                                       joints)):
            if not inst.shape[0]:
                continue
            g.glBindVertexArray(vao)
            g.glBindBuffer(g.GL_ARRAY_BUFFER, buf)
            g.glBufferData(g.GL_ARRAY_BUFFER, inst.nbytes, inst, g.GL_STREAM_DRAW)
            g.glDrawElementsInstanced(g.GL_TRIANGLES, count, g.GL_UNSIGNED_INT, None,
                                      inst.shape[0])
        g.glDisable(g.GL_CULL_FACE)
        g.glBindVertexArray(0)
        g.glBindBuffer(g.GL_ARRAY_BUFFER, 0)
        g.glUseProgram(0)
