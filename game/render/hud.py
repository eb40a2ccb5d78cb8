"""Heads-up display: text panels rendered with pygame.font and drawn as textured quads.

Two panels: the status lines in a corner (:meth:`Hud.set_lines`) and a centred help overlay
listing the keys (:meth:`Hud.set_help`, shown with :meth:`Hud.toggle_help`). Each panel is
rasterised into an RGBA texture only when its text changes, so an unchanged HUD costs one
textured quad per frame.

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

from game.render.glsl import RendererError, gl, load_program, uniform_locations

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
        self._help: tuple[tuple[str, str], ...] = ()
        self._status = _Panel()
        self._help_panel = _Panel()
        self._ready = False

    # ----------------------------------------------------------------- content
    def set_lines(self, lines: Sequence[str]) -> None:
        """Set the status lines (cheap when they equal the current ones)."""
        self._lines = tuple(str(s) for s in lines)

    def set_help(self, entries: Sequence[tuple[str, str] | str]) -> None:
        """Set the help overlay entries.

        Parameters
        ----------
        entries : sequence of (key, description) pairs or plain strings
            E.g. ``[("arrows", "steer"), ("click", "walk to a point"), ("h", "help")]``.
        """
        out = []
        for e in entries:
            out.append((str(e[0]), str(e[1])) if isinstance(e, tuple) else ("", str(e)))
        self._help = tuple(out)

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
        for panel in (self._status, self._help_panel):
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

    def _status_surface(self) -> Any:
        pg = self._pygame
        lines = self._lines or ("",)
        rendered = [self._font.render(s, True, (240, 244, 250)) for s in lines]
        shadows = [self._font.render(s, True, (0, 0, 0)) for s in lines]
        pad = 10
        line_h = self._font.get_linesize()
        # Widths step in 24 px so the panel does not twitch (nor the texture reallocate)
        # every time a digit in an fps counter changes.
        w = -(-(max(r.get_width() for r in rendered) + 2 * pad) // 24) * 24
        h = line_h * len(lines) + 2 * pad
        surf = pg.Surface((w, h), pg.SRCALPHA)
        pg.draw.rect(surf, (18, 24, 34, 165), surf.get_rect(), border_radius=8)
        for i, (text, shadow) in enumerate(zip(rendered, shadows, strict=True)):
            surf.blit(shadow, (pad + 1, pad + i * line_h + 1))
            surf.blit(text, (pad, pad + i * line_h))
        return surf

    def _help_surface(self) -> Any:
        pg = self._pygame
        pad, gap = 22, 28
        title = self._title_font.render("Controls", True, (255, 255, 255))
        keys = [self._help_font.render(k, True, (255, 205, 120)) for k, _ in self._help]
        descs = [self._help_font.render(d, True, (235, 240, 248)) for _, d in self._help]
        line_h = self._help_font.get_linesize() + 4
        key_w = max((k.get_width() for k in keys), default=0)
        desc_w = max((d.get_width() for d in descs), default=0)
        w = max(title.get_width(), key_w + gap + desc_w) + 2 * pad
        h = 2 * pad + title.get_height() + 14 + line_h * len(keys)
        surf = pg.Surface((w, h), pg.SRCALPHA)
        pg.draw.rect(surf, (14, 18, 28, 215), surf.get_rect(), border_radius=12)
        pg.draw.rect(surf, (255, 205, 120, 140), surf.get_rect(), width=2, border_radius=12)
        surf.blit(title, ((w - title.get_width()) // 2, pad))
        y0 = pad + title.get_height() + 14
        for i, (k, d) in enumerate(zip(keys, descs, strict=True)):
            surf.blit(k, (pad + key_w - k.get_width(), y0 + i * line_h))  # keys right-aligned
            surf.blit(d, (pad + key_w + gap, y0 + i * line_h))
        return surf

    def draw(self, width: int, height: int) -> None:
        """Draw the visible panels over the current frame.

        Parameters
        ----------
        width, height : int
            Viewport size, pixels.
        """
        if not self._ready:
            raise RendererError("Hud.draw called before init_gl()")
        if not (self.visible and self._lines) and not self.show_help:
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
        if self.visible and self._lines:
            key = ("status", self._lines)
            if key != self._status.key:
                self._upload(self._status, self._status_surface())
                self._status.key = key
            w, h = self._status.size
            m = self.margin
            x0 = m if self.corner.endswith("left") else width - m - w
            y0 = m if self.corner.startswith("top") else height - m - h
            self._quad(x0, y0, w, h, self._status.texture)
        if self.show_help:
            # Dim the scene so the help reads as a modal overlay.
            g.glUniform1f(self._u["u_textured"], 0.0)
            g.glUniform4f(self._u["u_colour"], 0.0, 0.0, 0.0, 0.45)
            g.glUniform4f(self._u["u_rect"], 0.0, 0.0, float(width), float(height))
            g.glDrawArrays(g.GL_TRIANGLE_STRIP, 0, 4)
            key = ("help", self._help)
            if key != self._help_panel.key:
                self._upload(self._help_panel, self._help_surface())
                self._help_panel.key = key
            w, h = self._help_panel.size
            self._quad((width - w) // 2, (height - h) // 2, w, h, self._help_panel.texture)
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
