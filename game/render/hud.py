"""Heads-up display: text panels rendered with pygame.font and drawn as textured quads.

Panels: the status lines in a corner (:meth:`Hud.set_lines`); amber badges at the top centre
for states that are not normal play, such as pause, slow time or a free camera
(:meth:`Hud.set_badges`); messages for the player at the bottom centre
(:meth:`Hud.set_messages`); the keys held, as key caps at the bottom left
(:meth:`Hud.set_keys`); and a centred help overlay (:meth:`Hud.set_help`, with extra
sections such as a colour legend and :meth:`Hud.set_bindings`, shown with
:meth:`Hud.toggle_help`). The surfaces are drawn by :mod:`game.render.panels`. Each panel is
rasterised into an RGBA texture only when its content changes, so an unchanged HUD costs one
textured quad per panel per frame.

Only ``pygame.font`` and ``pygame.image``/``Surface`` are used here (no display or event
access), and OpenGL is imported lazily through :func:`game.render.glsl.gl`. The quad
shaders are ``shaders/hud.vert`` and ``shaders/hud.frag``.
"""

from __future__ import annotations

import ctypes
import logging
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from game.render import panels
from game.render.glsl import RendererError, gl, load_program, uniform_locations
from game.render.panels import HelpKey, HelpSection

log = logging.getLogger(__name__)

_CORNERS = ("top-left", "top-right", "bottom-left", "bottom-right")


class _Panel:
    """One text texture: its content key, GL name and pixel size."""

    def __init__(self) -> None:
        self.key: tuple | None = None
        self.texture: int | None = None
        self.size = (0, 0)


class Hud:
    """Text overlay drawn after the 3D scene.

    Parameters
    ----------
    font_size : int
        Status text size, pixels. The help overlay uses 1.15 x this.
    corner : {"top-left", "top-right", "bottom-left", "bottom-right"}
        Where the status panel sits.
    margin : int
        Distance of the panel from the window edges, pixels.
    font_path : str or None
        A TTF file; None uses pygame's bundled default font.

    Notes
    -----
    Call :meth:`init_gl` with a current context, then :meth:`draw` after the scene each frame.
    ``upload_count`` counts texture uploads (it only grows when the text changes).
    """

    def __init__(self, font_size: int = 18, corner: str = "top-left", margin: int = 12,
                 font_path: str | None = None) -> None:
        if corner not in _CORNERS:
            raise ValueError(f"corner must be one of {_CORNERS}, got {corner!r}")
        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame.font

        pygame.font.init()
        self._pygame = pygame
        self._font = pygame.font.Font(font_path, font_size)
        self._help_font = pygame.font.Font(font_path, round(font_size * 1.15))
        self._title_font = pygame.font.Font(font_path, round(font_size * 1.5))
        self.corner = corner
        self.margin = margin
        self.visible = True
        self.show_help = False
        self.upload_count = 0
        self._lines: tuple[str, ...] = ()
        self._help: tuple[tuple[HelpKey, str], ...] = ()
        self._sections: tuple[HelpSection, ...] = ()
        self._bindings: tuple[tuple[str, str], ...] = ()
        self._bindings_title = "Actions"
        self._footer = ""
        self._badges: tuple[str, ...] = ()
        self._messages: tuple[str, ...] = ()
        self._keys: tuple[str, ...] = ()
        self._panels = {name: _Panel() for name in
                        ("status", "help", "badges", "messages", "keys")}
        self._ready = False

    # ----------------------------------------------------------------- content
    def set_lines(self, lines: Sequence[str]) -> None:
        """Set the status lines (cheap when they equal the current ones)."""
        self._lines = tuple(str(s) for s in lines)

    def set_help(self, entries: Sequence[tuple[str, str] | str],
                 sections: Sequence[HelpSection] = (), footer: str = "") -> None:
        """Set the help overlay: the keys, further sections in a second column, a footer.

        Parameters
        ----------
        entries : sequence of (key, description) pairs or plain strings
            E.g. ``[("arrows", "steer"), ("click", "walk to a point"), ("h", "help")]``.
        sections : sequence of (title, entries)
            Drawn beside the keys. An entry's key may be an sRGB colour (r, g, b) in [0, 1],
            drawn as a swatch: a legend of the scene's colours.
        footer : str
            One line under the columns (e.g. how to close the help).
        """
        out = []
        for e in entries:
            out.append((str(e[0]), str(e[1])) if isinstance(e, tuple) else ("", str(e)))
        self._help = tuple(out)
        self._sections = tuple((str(t), tuple((k, str(d)) for k, d in rows))
                               for t, rows in sections)
        self._footer = str(footer)

    def set_bindings(self, entries: Sequence[tuple[str, str]], title: str = "Actions") -> None:
        """Extra key bindings (key, description), shown in the help under ``title`` after
        the other sections (an empty list removes the section)."""
        self._bindings = tuple((str(k), str(d)) for k, d in entries)
        self._bindings_title = str(title)

    def set_badges(self, badges: Sequence[str]) -> None:
        """The state badges at the top centre (empty: none)."""
        self._badges = tuple(str(b) for b in badges)

    def set_messages(self, messages: Sequence[str]) -> None:
        """The messages at the bottom centre, one per line (empty: none)."""
        self._messages = tuple(str(m) for m in messages)

    def set_keys(self, names: Sequence[str]) -> None:
        """The held-key indicator at the bottom left (empty: none)."""
        self._keys = tuple(str(n) for n in names)

    def help_columns(self) -> list[list[HelpSection]]:
        """The help's columns as drawn: the keys, then the other sections and the bindings."""
        columns: list[list[HelpSection]] = [[("Keys and mouse", self._help)]]
        extra = list(self._sections)
        if self._bindings:
            extra.append((self._bindings_title, self._bindings))
        if extra:
            columns.append(extra)
        return columns

    def toggle(self) -> bool:
        """Show or hide the status panel; returns the new visibility."""
        self.visible = not self.visible
        return self.visible

    def toggle_help(self) -> bool:
        """Show or hide the help overlay; returns True when now shown."""
        self.show_help = not self.show_help
        return self.show_help

    # ----------------------------------------------------------------- GL
    def init_gl(self) -> None:
        """Build the quad program and buffer. Needs a current GL context."""
        g = gl()
        self._prog = load_program("hud", {"a_corner": 0})
        self._u = uniform_locations(self._prog,
                                    ("u_rect", "u_screen", "u_tex", "u_colour", "u_textured"))
        self._vao = g.glGenVertexArrays(1)
        g.glBindVertexArray(self._vao)
        self._vbo = g.glGenBuffers(1)
        g.glBindBuffer(g.GL_ARRAY_BUFFER, self._vbo)
        corners = np.array([[0, 0], [1, 0], [0, 1], [1, 1]], dtype=np.float32)
        g.glBufferData(g.GL_ARRAY_BUFFER, corners.nbytes, corners, g.GL_STATIC_DRAW)
        g.glEnableVertexAttribArray(0)
        g.glVertexAttribPointer(0, 2, g.GL_FLOAT, g.GL_FALSE, 0, ctypes.c_void_p(0))
        g.glBindVertexArray(0)
        g.glBindBuffer(g.GL_ARRAY_BUFFER, 0)
        self._ready = True

    def release(self) -> None:
        """Delete GL objects."""
        if not self._ready:
            return
        g = gl()
        for panel in self._panels.values():
            if panel.texture is not None:
                g.glDeleteTextures([panel.texture])
                panel.texture, panel.key = None, None
        g.glDeleteBuffers(1, [self._vbo])
        g.glDeleteVertexArrays(1, [self._vao])
        g.glDeleteProgram(self._prog)
        self._ready = False

    def _upload(self, panel: _Panel, surface: Any) -> None:
        """Copy a pygame RGBA surface into the panel's texture (row 0 = top)."""
        g = gl()
        w, h = surface.get_size()
        data = self._pygame.image.tobytes(surface, "RGBA", False)
        if panel.texture is None:
            panel.texture = int(g.glGenTextures(1))
            g.glBindTexture(g.GL_TEXTURE_2D, panel.texture)
            for pname in (g.GL_TEXTURE_MIN_FILTER, g.GL_TEXTURE_MAG_FILTER):
                g.glTexParameteri(g.GL_TEXTURE_2D, pname, g.GL_NEAREST)  # 1:1 pixels
            for pname in (g.GL_TEXTURE_WRAP_S, g.GL_TEXTURE_WRAP_T):
                g.glTexParameteri(g.GL_TEXTURE_2D, pname, g.GL_CLAMP_TO_EDGE)
        else:
            g.glBindTexture(g.GL_TEXTURE_2D, panel.texture)
        g.glPixelStorei(g.GL_UNPACK_ALIGNMENT, 1)
        if (w, h) == panel.size:
            g.glTexSubImage2D(g.GL_TEXTURE_2D, 0, 0, 0, w, h, g.GL_RGBA, g.GL_UNSIGNED_BYTE, data)
        else:
            g.glTexImage2D(g.GL_TEXTURE_2D, 0, g.GL_RGBA8, w, h, 0, g.GL_RGBA,
                           g.GL_UNSIGNED_BYTE, data)
            panel.size = (w, h)
        self.upload_count += 1

    def _panel(self, name: str, content: tuple, build: Any) -> _Panel:
        """The panel ``name`` with its texture up to date for ``content``."""
        panel = self._panels[name]
        if content != panel.key:
            self._upload(panel, build())
            panel.key = content
        return panel

    def draw(self, width: int, height: int) -> None:
        """Draw the visible panels over the current frame.

        Parameters
        ----------
        width, height : int
            Viewport size, pixels.
        """
        if not self._ready:
            raise RendererError("Hud.draw called before init_gl()")
        shown = self.visible and (self._lines or self._badges or self._messages or self._keys)
        if not shown and not self.show_help:
            return
        g = gl()
        g.glDisable(g.GL_DEPTH_TEST)
        g.glDisable(g.GL_CULL_FACE)
        g.glDepthMask(g.GL_FALSE)
        g.glEnable(g.GL_BLEND)
        g.glBlendFunc(g.GL_SRC_ALPHA, g.GL_ONE_MINUS_SRC_ALPHA)
        g.glUseProgram(self._prog)
        g.glUniform2f(self._u["u_screen"], float(width), float(height))
        g.glUniform1i(self._u["u_tex"], 0)
        g.glActiveTexture(g.GL_TEXTURE0)
        g.glBindVertexArray(self._vao)
        pg, m = self._pygame, self.margin
        if self.visible and self._lines:
            p = self._panel("status", self._lines,
                            lambda: panels.status_surface(pg, self._font, self._lines))
            w, h = p.size
            x0 = m if self.corner.endswith("left") else width - m - w
            y0 = m if self.corner.startswith("top") else height - m - h
            self._quad(x0, y0, w, h, p.texture)
        bottom = height - m
        if self.visible and self._keys:
            p = self._panel("keys", self._keys,
                            lambda: panels.keys_surface(pg, self._font, self._keys))
            w, h = p.size
            self._quad(m, bottom - h, w, h, p.texture)
            bottom -= h + m
        if self.visible and self._messages:
            room = max(width - 2 * m, 80)
            p = self._panel("messages", (self._messages, room),
                            lambda: panels.messages_surface(pg, self._help_font, self._messages,
                                                            room))
            w, h = p.size
            self._quad((width - w) // 2, bottom - h, w, h, p.texture)
        top = m  # the help goes under the badges
        badges = None
        if self.visible and self._badges:
            badges = self._panel("badges", self._badges,
                                 lambda: panels.badges_surface(pg, self._help_font, self._badges))
            top += badges.size[1] + m
        if self.show_help:
            # Dim the scene so the help reads as a modal overlay.
            g.glUniform1f(self._u["u_textured"], 0.0)
            g.glUniform4f(self._u["u_colour"], 0.0, 0.0, 0.0, 0.45)
            g.glUniform4f(self._u["u_rect"], 0.0, 0.0, float(width), float(height))
            g.glDrawArrays(g.GL_TRIANGLE_STRIP, 0, 4)
            columns = self.help_columns()
            room = (max(width - 2 * m, 64), max(height - top - m, 64))
            p = self._panel("help", (tuple(map(tuple, columns)), self._footer, room),
                            lambda: panels.fit(pg, panels.help_surface(
                                pg, self._title_font, self._help_font, columns, self._footer),
                                *room))
            w, h = p.size
            self._quad((width - w) // 2, max(top, (height - h) // 2), w, h, p.texture)
        if badges is not None:  # over the help: the state stays readable
            w, h = badges.size
            self._quad((width - w) // 2, m, w, h, badges.texture)
        g.glBindVertexArray(0)
        g.glUseProgram(0)
        g.glDisable(g.GL_BLEND)
        g.glDepthMask(g.GL_TRUE)
        g.glEnable(g.GL_DEPTH_TEST)

    def draw_rects(
        self,
        rects: Sequence[tuple[Sequence[float], Sequence[float]]],
        width: int,
        height: int,
    ) -> None:
        """Draw flat, alpha-blended rectangles over the frame (e.g. mgview's time slider).

        Parameters
        ----------
        rects : sequence of ((x0, y0, x1, y1), (r, g, b, a))
            Pixel rectangles (origin top-left, y down) and sRGB colours in [0, 1], drawn in
            order, so later ones cover earlier ones.
        width, height : int
            Viewport size, pixels.
        """
        if not self._ready:
            raise RendererError("Hud.draw_rects called before init_gl()")
        if not rects:
            return
        g = gl()
        g.glDisable(g.GL_DEPTH_TEST)
        g.glDisable(g.GL_CULL_FACE)
        g.glDepthMask(g.GL_FALSE)
        g.glEnable(g.GL_BLEND)
        g.glBlendFunc(g.GL_SRC_ALPHA, g.GL_ONE_MINUS_SRC_ALPHA)
        g.glUseProgram(self._prog)
        g.glUniform2f(self._u["u_screen"], float(width), float(height))
        g.glUniform1f(self._u["u_textured"], 0.0)
        g.glBindVertexArray(self._vao)
        for (x0, y0, x1, y1), (r, gr, b, a) in rects:
            g.glUniform4f(self._u["u_colour"], float(r), float(gr), float(b), float(a))
            g.glUniform4f(self._u["u_rect"], float(x0), float(y0), float(x1), float(y1))
            g.glDrawArrays(g.GL_TRIANGLE_STRIP, 0, 4)
        g.glBindVertexArray(0)
        g.glUseProgram(0)
        g.glDisable(g.GL_BLEND)
        g.glDepthMask(g.GL_TRUE)
        g.glEnable(g.GL_DEPTH_TEST)

    def _quad(self, x: float, y: float, w: float, h: float, texture: int | None) -> None:
        g = gl()
        g.glBindTexture(g.GL_TEXTURE_2D, texture)
        g.glUniform1f(self._u["u_textured"], 1.0)
        g.glUniform4f(self._u["u_rect"], float(x), float(y), float(x + w), float(y + h))
        g.glDrawArrays(g.GL_TRIANGLE_STRIP, 0, 4)
