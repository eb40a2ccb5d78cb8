"""OpenGL access and GLSL programs: the lazy ``OpenGL.GL`` import, shader files, compiling.

The shaders live as files in ``game/render/shaders`` (``NAME.vert`` and ``NAME.frag``), read
with :mod:`importlib.resources` so they are found in a source checkout, an editable install
and a wheel alike (they ship as package data).

OpenGL is imported lazily (:func:`gl`), because PyOpenGL picks its platform (GLX or EGL) on
first import: :func:`game.window.configure_platform` must run before that, and importing a
drawing module must not pre-empt it. Only call GL functions with a current context (after
creating a :class:`game.window.Window`).

Shaders are GLSL 1.20 with explicitly bound attribute locations, the most robust dialect on
Mesa llvmpipe's compatibility profile.
"""

from __future__ import annotations

from importlib import resources
from typing import Any

from motiongraph.core.errors import MotionGraphError

#: Package holding the ``shaders`` folder.
SHADER_PACKAGE = "game.render"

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


def shader_source(filename: str) -> str:
    """The text of shader file ``filename`` (e.g. ``"lit.frag"``) from ``shaders/``.

    Raises
    ------
    RendererError
        No such shader file (an installation without the package data).
    """
    path = resources.files(SHADER_PACKAGE).joinpath("shaders", filename)
    try:
        return path.read_text(encoding="utf-8")
    except (FileNotFoundError, NotADirectoryError):
        raise RendererError(f"shader {filename} is missing from {SHADER_PACKAGE}/shaders "
                            "(reinstall the package)") from None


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


def load_program(name: str, attributes: dict[str, int]) -> int:
    """Compile ``shaders/NAME.vert`` and ``shaders/NAME.frag`` into a program.

    Parameters
    ----------
    name : str
        Shader pair, e.g. ``"lit"``.
    attributes : dict of str to int
        Attribute name -> location, bound before linking.

    Returns
    -------
    int
        The program name.

    Raises
    ------
    RendererError
        A shader file is missing, or compiling or linking fails.
    """
    return compile_program(shader_source(f"{name}.vert"), shader_source(f"{name}.frag"),
                           attributes)


def uniform_locations(prog: int, names: tuple[str, ...]) -> dict[str, int]:
    """Location of each uniform in ``names`` in program ``prog`` (-1 where unused)."""
    g = gl()
    return {n: g.glGetUniformLocation(prog, n) for n in names}
