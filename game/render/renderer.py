"""Draw a skeleton pose on a fading checkered floor with OpenGL (GLSL 1.20, GL >= 3.3).

The renderer knows nothing about motion graphs: it receives a :class:`Scene` of arrays per
frame. Per frame it builds, with numpy, one row per bone/joint and one triangle list of floor
decals, uploads them to streaming buffers and issues at most six draw calls; no Python runs per
vertex. In drawing order:

1. sky: a band from the top of the screen down to just past the floor's far edge, coloured per
   vertex (zenith-to-horizon gradient);
2. floor: one large quad under the eye whose shader draws a box-filtered checker (it averages
   to flat grey with distance instead of moiré) fading into the horizon colour (fog);
3. decals, alpha-blended onto the floor with no depth test: soft blob shadows (one under the
   root, contact blobs under low joints), the fading trail, the dashed planned path and the
   pulsing target ring;
4. the target flag's waving pennant (depth-tested);
5. character: one instanced draw of a unit capsule per bone and one of a coarser unit sphere
   per visible joint, plus the flag pole (see :mod:`game.render.meshes` for the capsule trick).

Performance on Mesa llvmpipe (no GPU) shaped the design: with 4x MSAA its cost is mostly
per-sample writes and per-triangle setup, not shader arithmetic. So every pixel is filled about
once (no colour clear; the sky skips the floor's area; the floor writes no depth), the sky and
floor are drawn single-sampled (they are antialiased analytically), the meshes are modestly
tessellated, and joint spheres buried inside their bones are not drawn at all.

OpenGL is imported lazily (:func:`gl`), because PyOpenGL picks its platform (GLX or EGL) on first
import: :func:`game.window.configure_platform` must run before that, and importing this module
must not pre-empt it. Only call GL methods with a current context (after creating a
:class:`game.window.Window`).

Shaders are GLSL 1.20 with explicitly bound attribute locations, the most robust dialect on
Mesa llvmpipe's compatibility profile; instancing needs ``glVertexAttribDivisor`` (GL 3.3).
"""

from __future__ import annotations

import ctypes
import logging
from dataclasses import dataclass
from typing import Any

import numpy as np

from game.render import meshes
from motiongraph.core.errors import MotionGraphError

log = logging.getLogger(__name__)

_GL: Any = None


def gl() -> Any:
    """Return the ``OpenGL.GL`` module, importing it on first use.

    Deferred so that importing :mod:`game.render.renderer` or :mod:`game.render.hud` never
    fixes PyOpenGL's platform before :func:`game.window.configure_platform` has set
    ``PYOPENGL_PLATFORM``.
    """
    global _GL
    if _GL is None:
        from OpenGL import GL as module

        _GL = module
    return _GL


class RendererError(MotionGraphError):
    """The GL context cannot run the renderer (too old, or a shader failed to build)."""


def compile_program(vertex_src: str, fragment_src: str, attributes: dict[str, int]) -> int:
    """Compile and link a GLSL program with fixed attribute locations.

    Parameters
    ----------
    vertex_src, fragment_src : str
        Shader sources.
    attributes : dict of str to int
        Attribute name -> location, bound before linking.

    Returns
    -------
    int
        The program name.

    Raises
    ------
    RendererError
        With the driver's info log, if compiling or linking fails.
    """
    g = gl()
    shaders = []
    for kind, src in ((g.GL_VERTEX_SHADER, vertex_src), (g.GL_FRAGMENT_SHADER, fragment_src)):
        sh = g.glCreateShader(kind)
        g.glShaderSource(sh, src)
        g.glCompileShader(sh)
        if not g.glGetShaderiv(sh, g.GL_COMPILE_STATUS):
            info = g.glGetShaderInfoLog(sh).decode(errors="replace").strip()
            raise RendererError(f"shader compile failed: {info.splitlines()[0] if info else '?'}")
        shaders.append(sh)
    prog = g.glCreateProgram()
    for sh in shaders:
        g.glAttachShader(prog, sh)
    for name, loc in attributes.items():
        g.glBindAttribLocation(prog, loc, name)
    g.glLinkProgram(prog)
    if not g.glGetProgramiv(prog, g.GL_LINK_STATUS):
        info = g.glGetProgramInfoLog(prog).decode(errors="replace").strip()
        raise RendererError(f"shader link failed: {info.splitlines()[0] if info else '?'}")
    for sh in shaders:
        g.glDetachShader(prog, sh)
        g.glDeleteShader(sh)
    return int(prog)


def _uniforms(prog: int, names: tuple[str, ...]) -> dict[str, int]:
    g = gl()
    return {n: g.glGetUniformLocation(prog, n) for n in names}


def _rgb(values: tuple[float, float, float]) -> np.ndarray:
    return np.asarray(values, dtype=np.float64)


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
    in_transition : bool
        Tint the figure with ``RenderParams.transition`` (e.g. while blending between clips).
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
    in_transition: bool = False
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


_LIT_VS = """
#version 120
attribute vec4 a_vert;   // unit-capsule normal (bone frame) and end flag
attribute vec4 i_p0r;    // bone start, radius
attribute vec4 i_p1;     // bone end
attribute vec4 i_col;    // linear colour, glow
uniform mat4 u_vp;
uniform vec3 u_eye;
uniform vec3 u_fwd;      // unit view direction: fog uses depth along it, like the floor
uniform vec2 u_fog;
varying vec3 v_world;
varying vec3 v_normal;
varying vec4 v_col;
varying float v_fog;
void main() {
    vec3 p0 = i_p0r.xyz;
    vec3 axis = i_p1.xyz - p0;
    float len = length(axis);
    vec3 z = len > 1e-6 ? axis / len : vec3(0.0, 1.0, 0.0);
    vec3 helper = abs(z.y) < 0.99 ? vec3(0.0, 1.0, 0.0) : vec3(1.0, 0.0, 0.0);
    vec3 x = normalize(cross(helper, z));
    vec3 y = cross(z, x);
    vec3 n = x * a_vert.x + y * a_vert.y + z * a_vert.z;
    v_world = mix(p0, i_p1.xyz, a_vert.w) + i_p0r.w * n;
    v_normal = n;
    v_col = i_col;
    v_fog = smoothstep(u_fog.x, u_fog.y, dot(v_world - u_eye, u_fwd));
    gl_Position = u_vp * vec4(v_world, 1.0);
}
"""

# llvmpipe evaluates pow() slowly, so the maths below avoids it: colours arrive linearised with
# gamma 2 (squared on the CPU) and leave through sqrt(); the specular power is repeated squaring.
_LIT_FS = """
#version 120
uniform vec3 u_eye;
uniform vec3 u_sun_dir;
uniform vec3 u_sun_col;
uniform vec3 u_sky_col;
uniform vec3 u_ground_col;
uniform vec3 u_fog_col;
varying vec3 v_world;
varying vec3 v_normal;
varying vec4 v_col;
varying float v_fog;
void main() {
    vec3 N = normalize(v_normal);
    vec3 V = normalize(u_eye - v_world);
    float ndl = dot(N, u_sun_dir);
    // Wrapped diffuse keeps the shadow side readable; hemisphere ambient gives sky-blue tops
    // and warm floor bounce underneath.
    float wrap = max((ndl + 0.35) * (1.0 / 1.35), 0.0);
    vec3 hemi = mix(u_ground_col, u_sky_col, 0.5 + 0.5 * N.y);
    // Cheap ambient occlusion: surfaces near the floor see less sky.
    float ao = mix(0.45, 1.0, clamp(v_world.y * (1.0 / 0.45), 0.0, 1.0));
    float sh = max(dot(N, normalize(u_sun_dir + V)), 0.0);
    sh *= sh; sh *= sh; sh *= sh; sh *= sh; sh *= sh;       // ^32
    float spec = ndl > 0.0 ? 0.4 * sh : 0.0;
    float rim = 1.0 - max(dot(N, V), 0.0);
    rim = 0.3 * rim * rim * rim;
    vec3 albedo = v_col.rgb;
    vec3 lin = albedo * (hemi * (0.55 * ao) + u_sun_col * (0.95 * wrap) + v_col.a)
             + u_sun_col * spec + u_sky_col * (rim * ao);
    gl_FragColor = vec4(mix(sqrt(lin), u_fog_col, v_fog), 1.0);
}
"""

_FLOOR_VS = """
#version 120
attribute vec2 a_xz;     // unit square corner
uniform vec3 u_eye;
uniform float u_half;
uniform mat4 u_vp;
varying vec2 v_xz;
void main() {
    // Centred under the eye, so the far edge is equally far in every direction.
    v_xz = u_eye.xz + a_xz * u_half;
    gl_Position = u_vp * vec4(v_xz.x, 0.0, v_xz.y, 1.0);
}
"""

# One big quad shaded per pixel; every operation here runs ~700k times a frame on the CPU, so
# it is kept to the checker and the fog. A finely tessellated floor with per-vertex fog was
# tried and is slower on llvmpipe (triangle setup costs more than the ALU work saved).
_FLOOR_FS = """
#version 120
uniform vec3 u_light;
uniform vec3 u_dark;
uniform vec3 u_fog_col;
uniform vec2 u_fog;
uniform float u_tile;
varying vec2 v_xz;
void main() {
    vec2 p = v_xz / u_tile;
    // Box-filtered checker: the pixel footprint (fwidth) is integrated exactly, so far tiles
    // average to grey instead of aliasing into moire.
    vec2 w = max(fwidth(p), vec2(1e-4));
    vec2 i = 2.0 * (abs(fract((p - 0.5 * w) * 0.5) - 0.5)
                  - abs(fract((p + 0.5 * w) * 0.5) - 0.5)) / w;
    vec3 col = mix(u_dark, u_light, 0.5 - 0.5 * i.x * i.y);
    // Fog by view depth (1 / w of the fragment), the same measure the other shaders use.
    float fog = smoothstep(u_fog.x, u_fog.y, 1.0 / gl_FragCoord.w);
    gl_FragColor = vec4(mix(col, u_fog_col, fog), 1.0);
}
"""

_SKY_VS = """
#version 120
attribute vec2 a_st;     // (0, 0) top-left .. (1, 1) just below the horizon
uniform mat4 u_inv_vp;   // inverse of projection @ rotation-only view
uniform float u_bottom;  // NDC y of the grid's lower edge
uniform vec3 u_zenith;
uniform vec3 u_horizon;
varying vec3 v_col;
void main() {
    vec2 ndc = vec2(a_st.x * 2.0 - 1.0, mix(1.0, u_bottom, a_st.y));
    vec4 far = u_inv_vp * vec4(ndc, 1.0, 1.0);
    vec3 dir = normalize(far.xyz / far.w);
    v_col = mix(u_horizon, u_zenith, pow(clamp(dir.y, 0.0, 1.0), 0.55));
    gl_Position = vec4(ndc, 0.0, 1.0);
}
"""

_SKY_FS = """
#version 120
varying vec3 v_col;
void main() {
    gl_FragColor = vec4(v_col, 1.0);
}
"""

_DECAL_VS = """
#version 120
attribute vec3 a_pos;
attribute vec4 a_col;
attribute vec3 a_uvm;    // u, v, mode (see game.render.meshes MODE_*)
uniform mat4 u_vp;
uniform vec3 u_eye;
uniform vec3 u_fwd;
uniform vec2 u_fog;
varying vec4 v_col;
varying vec3 v_uvm;
varying float v_fog;
void main() {
    v_col = a_col;
    v_uvm = a_uvm;
    v_fog = smoothstep(u_fog.x, u_fog.y, dot(a_pos - u_eye, u_fwd));
    gl_Position = u_vp * vec4(a_pos, 1.0);
}
"""

_DECAL_FS = """
#version 120
uniform vec3 u_fog_col;
uniform float u_dash;
varying vec4 v_col;
varying vec3 v_uvm;
varying float v_fog;
float edge(float d, float w) {      // 1 inside, 0 outside, antialiased over ~1.5 px
    return clamp((1.0 - d) / max(1.5 * w, 1e-5), 0.0, 1.0);
}
void main() {
    float mode = floor(v_uvm.z + 0.5);
    float a = v_col.a;
    vec3 col = v_col.rgb;
    if (mode == 1.0 || mode == 2.0) {          // ribbon: soft side edges
        a *= edge(abs(v_uvm.y), fwidth(v_uvm.y));
        if (mode == 2.0) {                     // dashes along the arc length
            float s = fract(v_uvm.x / u_dash);
            float fw = max(fwidth(v_uvm.x / u_dash), 1e-4);
            a *= clamp((0.55 - s) / fw, 0.0, 1.0) * clamp(s / fw, 0.0, 1.0);
        }
    } else if (mode == 3.0) {                  // blob: smooth radial falloff
        float r = length(v_uvm.xy);
        a *= 1.0 - smoothstep(0.15, 1.0, r);
    } else if (mode == 4.0) {                  // ring: soft inner and outer edges
        float w = fwidth(v_uvm.y);
        a *= edge(abs(v_uvm.y - 0.5) * 2.0, 2.0 * w);
    }
    if (mode == 0.0) {
        gl_FragColor = vec4(mix(col, u_fog_col, v_fog), a);
    } else {
        gl_FragColor = vec4(col, a * (1.0 - v_fog));   // floor decals fade out, not to grey
    }
}
"""

# Sun direction (towards the light): high, from the front-left of a character facing +Z, so the
# figure is lit from the side the default camera sees.
_SUN_DIR = np.array([0.45, 0.85, -0.35]) / np.linalg.norm([0.45, 0.85, -0.35])
_SUN_COL = np.array([1.0, 0.96, 0.88])
_AMBIENT_SKY = np.array([0.62, 0.74, 0.95])
_AMBIENT_GROUND = np.array([0.55, 0.50, 0.45])

_FLOAT = 4
_INSTANCE_FLOATS = 12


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
    depth, and fog, sky colour and the light pool are computed per vertex on tessellated
    meshes rather than per pixel.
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

        self._lit = compile_program(_LIT_VS, _LIT_FS,
                                    {"a_vert": 0, "i_p0r": 1, "i_p1": 2, "i_col": 3})
        self._lit_u = _uniforms(self._lit, ("u_vp", "u_eye", "u_fwd", "u_fog", "u_sun_dir",
                                            "u_sun_col", "u_sky_col", "u_ground_col",
                                            "u_fog_col"))
        self._floor = compile_program(_FLOOR_VS, _FLOOR_FS, {"a_xz": 0})
        self._floor_u = _uniforms(self._floor, (
            "u_eye", "u_half", "u_fog", "u_vp", "u_light", "u_dark", "u_fog_col", "u_tile"))
        self._sky = compile_program(_SKY_VS, _SKY_FS, {"a_st": 0})
        self._sky_u = _uniforms(self._sky, ("u_inv_vp", "u_bottom", "u_zenith", "u_horizon"))
        self._decal = compile_program(_DECAL_VS, _DECAL_FS, {"a_pos": 0, "a_col": 1, "a_uvm": 2})
        self._decal_u = _uniforms(self._decal, ("u_vp", "u_eye", "u_fwd", "u_fog_col", "u_fog",
                                                "u_dash"))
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
        stride = _INSTANCE_FLOATS * _FLOAT
        for loc in (1, 2, 3):
            g.glEnableVertexAttribArray(loc)
            g.glVertexAttribPointer(loc, 4, g.GL_FLOAT, g.GL_FALSE, stride,
                                    ctypes.c_void_p((loc - 1) * 4 * _FLOAT))
            g.glVertexAttribDivisor(loc, 1)
        return vao, inst, int(idx.size)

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
        for prog in (self._lit, self._floor, self._sky, self._decal):
            g.glDeleteProgram(prog)
        self._ready = False

    # ----------------------------------------------------------------- frame
    def _sky_bottom(self, camera: Any, vp: np.ndarray) -> float:
        """NDC y down to which the sky band must reach so that it meets the floor's far edge.

        The floor disc ends at ``floor_half_size`` metres, slightly below the true horizon;
        the band reaches a little past that edge (the floor, drawn later, covers the overlap)
        so no pixel is left unpainted and the colour buffer needs no clear.
        """
        yaw = camera.yaw
        ahead = np.array([np.sin(yaw), 0.0, np.cos(yaw)])
        edge = np.asarray(camera.position, dtype=np.float64) * [1.0, 0.0, 1.0]
        edge = edge + 0.97 * self.params.floor_half_size * ahead
        clip = vp.astype(np.float64) @ np.append(edge, 1.0)
        if clip[3] <= 1e-6:
            return -1.0
        return float(np.clip(clip[1] / clip[3] - 0.03, -1.0, 1.0))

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
        # nothing from multisampling; single-sample rasterisation fills ~20% faster on llvmpipe.
        g.glDisable(g.GL_MULTISAMPLE)

        # 1. Sky band above the horizon.
        bottom = self._sky_bottom(camera, vp)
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

        # 2. Floor: no depth test or writes (nothing is drawn under it); covers the rest.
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

        # 3. Floor decals, blended; everything drawn later stands above them.
        positions = np.asarray(scene.positions, dtype=np.float64)
        flat, solid = self._decals(scene, positions)
        extra = [(fig, np.asarray(fig.positions, dtype=np.float64)) for fig in scene.figures]
        if extra:
            decals = [self._decals(fig, pos) for fig, pos in extra]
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
        g.glBindVertexArray(self._decal_vao)
        g.glBindBuffer(g.GL_ARRAY_BUFFER, self._decal_vbo)
        if flat.shape[0]:
            g.glEnable(g.GL_BLEND)
            g.glBlendFunc(g.GL_SRC_ALPHA, g.GL_ONE_MINUS_SRC_ALPHA)
            g.glBufferData(g.GL_ARRAY_BUFFER, flat.nbytes, flat, g.GL_STREAM_DRAW)
            g.glDrawArrays(g.GL_TRIANGLES, 0, flat.shape[0])
            g.glDisable(g.GL_BLEND)
        g.glEnable(g.GL_DEPTH_TEST)
        g.glDepthMask(g.GL_TRUE)
        if solid.shape[0]:
            g.glBufferData(g.GL_ARRAY_BUFFER, solid.nbytes, solid, g.GL_STREAM_DRAW)
            g.glDrawArrays(g.GL_TRIANGLES, 0, solid.shape[0])

        # 4. Character and flag pole: two instanced draws.
        bones, joints = self._instances(scene, positions)
        if extra:
            inst = [self._instances(fig, pos) for fig, pos in extra]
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

    # ----------------------------------------------------------------- geometry
    def _instances(self, scene: Scene, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pack instance rows (K, 12) float32 for the bone capsules and for the spheres.

        Row layout: start xyz, radius, end xyz, unused, linear rgb, glow. The spheres are the
        joints plus, with a target, the flag pole (a long thin capsule) and its knob.
        """
        p = self.params
        parents = np.asarray(scene.parents)
        j = positions.shape[0]
        if scene.colours is not None:
            bone_col = np.clip(np.asarray(scene.colours, dtype=np.float64), 0.0, 1.0)
            joint_col = bone_col * 0.8
        else:
            bone_col = np.broadcast_to(_rgb(p.character), (j, 3))
            joint_col = np.broadcast_to(_rgb(p.joint), (j, 3))
        glow = 0.0
        if scene.in_transition:
            bone_col = 0.5 * bone_col + 0.5 * _rgb(p.transition)
            joint_col = 0.5 * joint_col + 0.5 * _rgb(p.transition)
            glow = 0.1
        radii = (np.full(j, float(scene.bone_radius)) if scene.bone_radii is None
                 else np.asarray(scene.bone_radii, dtype=np.float64))
        joint_r = (scene.joint_radius if scene.joint_radius is not None
                   else 1.25 * scene.bone_radius)

        child = meshes.drawable_bones(positions, parents)
        bones = np.zeros((child.size, _INSTANCE_FLOATS), dtype=np.float32)
        bones[:, 0:3] = positions[parents[child]]
        bones[:, 3] = radii[child]
        bones[:, 4:7] = positions[child]
        bones[:, 8:11] = bone_col[child] ** 2  # sRGB -> linear, gamma 2 (see _LIT_FS)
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
        spheres = np.zeros((k + extra, _INSTANCE_FLOATS), dtype=np.float32)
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

    def _decals(self, scene: Scene, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Build the blended floor decals and the depth-tested pennant (decal vertex arrays)."""
        p = self.params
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
