"""The platform edge: the only module that touches ``pygame.display`` and ``pygame.event``.

It creates the OpenGL window (or an offscreen GL surface), drains pygame's event queue into
the small :data:`~game.events.InputEvent` dataclasses of :mod:`game.events` (keys named from
one namespace, :data:`KEY_NAMES`; gamepads as named axes and buttons, opened as they
connect), toggles fullscreen (F11), swaps buffers and reads pixels back.

Platform selection
------------------
PyOpenGL chooses GLX or EGL once, when ``OpenGL.GL`` is first imported, from
``PYOPENGL_PLATFORM``; SDL chooses its video driver from ``SDL_VIDEODRIVER`` when the display
starts. Both must agree, so :func:`configure_platform` sets the environment and must run before
anything imports ``OpenGL.GL``. :class:`Window` calls it itself, and
:mod:`game.render.renderer` and :mod:`game.render.hud` import OpenGL lazily, so an app that
creates its ``Window`` before drawing needs nothing more. An app that imports OpenGL earlier
must call ``configure_platform(offscreen)`` first. pygame and OpenGL are imported lazily here
too, after the environment is set (pygame reads ``PYGAME_HIDE_SUPPORT_PROMPT`` at import).

Offscreen mode (``offscreen=True`` or ``SDL_VIDEODRIVER=offscreen`` in the environment) uses
SDL's offscreen driver with EGL: a real GL context and framebuffer with no X server, for tests,
benchmarks and screenshots.
"""

from __future__ import annotations

import contextlib
import glob
import logging
import os
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from game.events import (  # noqa: F401  (re-exported: the window's event vocabulary)
    KEY_NAMES,
    EventTranslator,
    FileDropEvent,
    GamepadAxisEvent,
    GamepadButtonEvent,
    InputEvent,
    KeyEvent,
    MouseButtonEvent,
    MouseMotionEvent,
    QuitEvent,
    ResizeEvent,
    WheelEvent,
)
from motiongraph.core.errors import MotionGraphError

log = logging.getLogger(__name__)

#: The remedy appended to every :class:`DisplayUnavailable` message.
DISPLAY_HINT = ("set SDL_VIDEODRIVER=offscreen PYOPENGL_PLATFORM=egl for offscreen rendering, "
                "or run under Xvfb (xvfb-run -a mgplay)")


class DisplayUnavailable(MotionGraphError):
    """No usable OpenGL display. The message is one line and ends with :data:`DISPLAY_HINT`.

    Examples
    --------
    >>> str(DisplayUnavailable("no DISPLAY is set"))  # doctest: +ELLIPSIS
    'no usable OpenGL display (no DISPLAY is set); set SDL_VIDEODRIVER=offscreen ...'
    """

    def __init__(self, reason: str, hint: str = DISPLAY_HINT) -> None:
        self.reason = " ".join(str(reason).split())  # one line, whatever the driver said
        super().__init__(f"no usable OpenGL display ({self.reason}); {hint}")

    def with_hint(self, hint: str) -> DisplayUnavailable:
        """The same error with a tool's own advice (what it can do without a display)."""
        return DisplayUnavailable(self.reason, hint)


#: GL_RENDERER substrings of CPU rasterisers, where ``samples="auto"`` turns MSAA off.
SOFTWARE_RENDERERS = ("llvmpipe", "softpipe", "swrast", "software rasterizer")
#: Times SDL's video driver is started before a silent fallback is reported.
DISPLAY_ATTEMPTS = 3
#: Pause between those attempts, seconds.
DISPLAY_RETRY_S = 0.2


# --------------------------------------------------------------------------- platform
def _opengl_platform_name() -> str | None:
    """Name of PyOpenGL's already chosen platform class, or None if not chosen yet."""
    mod = sys.modules.get("OpenGL.platform")
    plat = getattr(mod, "PLATFORM", None)
    return type(plat).__name__ if plat is not None else None


def software_gl_expected() -> bool:
    """Whether OpenGL will run on the CPU (Mesa's llvmpipe), as far as can be told before a
    context exists: on Linux, when ``LIBGL_ALWAYS_SOFTWARE`` is set, or when the machine has
    neither a DRM render node (``/dev/dri/renderD*``) nor an NVIDIA device, which every
    hardware driver needs. Elsewhere False (the renderer string decides after the first
    context)."""
    if not sys.platform.startswith("linux"):
        return False
    if os.environ.get("LIBGL_ALWAYS_SOFTWARE", "0") not in ("", "0"):
        return True
    return not (glob.glob("/dev/dri/renderD*") or os.path.exists("/dev/nvidia0"))


def configure_platform(offscreen: bool | None = None) -> bool:
    """Set the environment for SDL and PyOpenGL. Call before anything imports ``OpenGL.GL``.

    Parameters
    ----------
    offscreen : bool or None
        True: SDL's offscreen driver with EGL (``SDL_VIDEODRIVER=offscreen``,
        ``PYOPENGL_PLATFORM=egl``). False: a real window on the current display. None:
        offscreen if the environment already says ``SDL_VIDEODRIVER=offscreen``, else a real
        window.

    Returns
    -------
    bool
        Whether rendering will be offscreen.

    Raises
    ------
    DisplayUnavailable
        A window was asked for with no display to show it on, or OpenGL was already imported
        with a platform that cannot work with the chosen SDL driver.

    Notes
    -----
    With ``DISPLAY`` and no Wayland display or ``SDL_VIDEODRIVER``, it sets
    ``SDL_VIDEODRIVER=x11``. Always sets ``PYGAME_HIDE_SUPPORT_PROMPT=1`` and, unless set,
    ``SDL_AUDIODRIVER=dummy``
    (else ``pygame`` prints ALSA errors on machines with no sound card). With EGL under X11 it
    also sets ``SDL_VIDEO_X11_FORCE_EGL=1`` so SDL creates the EGL context PyOpenGL expects.
    """
    env = os.environ
    env.setdefault("SDL_AUDIODRIVER", "dummy")
    env["PYGAME_HIDE_SUPPORT_PROMPT"] = "1"
    driver = env.get("SDL_VIDEODRIVER", "").strip().lower()
    if offscreen is None:
        offscreen = driver == "offscreen"
    if offscreen:
        env["SDL_VIDEODRIVER"] = "offscreen"
        env["PYOPENGL_PLATFORM"] = "egl"
        want = "EGLPlatform"
    else:
        if driver in ("offscreen", "dummy"):
            raise DisplayUnavailable(f"SDL_VIDEODRIVER={driver} cannot show a window")
        unix = sys.platform.startswith(("linux", "freebsd", "openbsd", "netbsd"))
        has_x = bool(env.get("DISPLAY"))
        has_wayland = bool(env.get("WAYLAND_DISPLAY"))
        if unix and not driver and not has_x and not has_wayland:
            raise DisplayUnavailable("no DISPLAY is set and offscreen rendering was not asked for")
        if unix and not driver and has_x and not has_wayland:
            # X only: name the driver, so that SDL neither probes Wayland first (which
            # prints "XDG_RUNTIME_DIR is invalid" where that is unset) nor falls back to a
            # driver with no window when the X server cannot be reached
            env["SDL_VIDEODRIVER"] = "x11"
        if has_wayland and not has_x:
            env.setdefault("PYOPENGL_PLATFORM", "egl")  # Wayland has no GLX
        if env.get("PYOPENGL_PLATFORM", "").lower() == "egl" and has_x:
            env.setdefault("SDL_VIDEO_X11_FORCE_EGL", "1")
        want = "EGLPlatform" if env.get("PYOPENGL_PLATFORM", "").lower() == "egl" else None
    chosen = _opengl_platform_name()
    if chosen is not None and want is not None and chosen != want:
        raise DisplayUnavailable(
            f"OpenGL was imported with {chosen} before configure_platform(); "
            "call configure_platform() before anything imports OpenGL.GL")
    log.debug("platform: offscreen=%s SDL_VIDEODRIVER=%s PYOPENGL_PLATFORM=%s", offscreen,
              env.get("SDL_VIDEODRIVER"), env.get("PYOPENGL_PLATFORM"))
    return bool(offscreen)


# --------------------------------------------------------------------------- window
class Window:
    """An OpenGL window (or offscreen GL surface) with normalised input events.

    Parameters
    ----------
    size : (int, int)
        Requested drawable size in pixels; ignored in fullscreen (desktop size is used).
    title : str
        Window caption.
    fullscreen : bool
        Open fullscreen at the desktop resolution.
    resizable : bool
        Let the user resize the window (a :class:`ResizeEvent` follows each change).
    offscreen : bool
        Render offscreen with EGL (see :func:`configure_platform`); also implied by
        ``SDL_VIDEODRIVER=offscreen`` in the environment.
    vsync : bool
        Ask for a swap interval of 1; silently falls back to 0 if refused.
    samples : int or "auto"
        Multisample antialiasing samples to ask for (0 disables); falls back to none when the
        driver refuses. The granted number is :attr:`samples`. ``"auto"`` asks for none where
        OpenGL will run on the CPU (:func:`software_gl_expected`), else for 4; if the context
        still turns out to be a CPU rasteriser (:data:`SOFTWARE_RENDERERS`, e.g. Mesa
        llvmpipe), it is re-created without MSAA, since per-sample fills and the resolve at
        every swap break a 60 fps budget there. Pass ``samples=4`` to insist.

    Raises
    ------
    DisplayUnavailable
        No display, no GL context, or a GL context PyOpenGL cannot use.

    Attributes
    ----------
    offscreen : bool
        Whether this is an offscreen EGL surface.
    samples : int
        MSAA samples granted (0 = none).
    renderer : str
        ``GL_RENDERER``, e.g. ``"llvmpipe (LLVM 15.0.6, 256 bits)"``.

    Examples
    --------
    >>> win = Window(size=(640, 360), offscreen=True)  # doctest: +SKIP
    >>> for event in win.poll_events(): ...             # doctest: +SKIP
    >>> win.save_screenshot("shot.png"); win.swap()     # doctest: +SKIP
    """

    def __init__(
        self,
        size: tuple[int, int] = (1280, 720),
        title: str = "motiongraph",
        fullscreen: bool = False,
        resizable: bool = True,
        offscreen: bool = False,
        vsync: bool = False,
        samples: int | str = "auto",
    ) -> None:
        self.offscreen = configure_platform(True if offscreen else None)
        import pygame

        self._pg = pygame
        self._start_display()
        flags = pygame.OPENGL | pygame.DOUBLEBUF
        if fullscreen:
            flags |= pygame.FULLSCREEN
            size = (0, 0)
        elif resizable and not self.offscreen:
            flags |= pygame.RESIZABLE
        if samples != "auto" and not (isinstance(samples, int) and samples >= 0):
            raise ValueError(f"samples must be an int >= 0 or 'auto', got {samples!r}")
        # On a CPU rasteriser 4x MSAA costs more than a frame's budget; where that is known
        # before the first window, ask for none, so that the window is never re-created.
        want = int(samples) if samples != "auto" else 0 if software_gl_expected() else 4
        self._surface = self._open(tuple(size), flags, want, vsync)
        self._check_gl()
        from OpenGL import GL

        self._gl = GL
        self.samples = int(GL.glGetIntegerv(GL.GL_SAMPLES))
        self.renderer = (GL.glGetString(GL.GL_RENDERER) or b"?").decode(errors="replace")
        if (samples == "auto" and self.samples
                and any(s in self.renderer.lower() for s in SOFTWARE_RENDERERS)):
            log.info("%s is a CPU rasteriser: re-creating the context without MSAA",
                     self.renderer)
            pygame.display.quit()
            self._start_display()
            self._surface = self._open(tuple(size), flags, 0, vsync)
            self._check_gl()
            self.samples = int(GL.glGetIntegerv(GL.GL_SAMPLES))
        pygame.display.set_caption(title)
        self._size = tuple(int(v) for v in pygame.display.get_window_size())
        self._events = EventTranslator(pygame)
        self._events.set_size(self._size)
        pygame.joystick.init()  # pads connected now and later arrive as JOYDEVICEADDED
        self._closed = False
        log.info("window %dx%d driver=%s offscreen=%s samples=%d", *self._size,
                 pygame.display.get_driver(), self.offscreen, self.samples)

    def _start_display(self) -> None:
        """Start SDL's video driver and make sure it is the one asked for.

        SDL falls back silently to its ``offscreen`` or ``dummy`` driver when it cannot open
        the display, which would leave a game running with no window. Starting the display
        right after it was closed can fail for a moment (the X connection is still being
        torn down), so a failure or a fallback is retried a few times before it is reported.

        Raises
        ------
        DisplayUnavailable
            No video driver, or only a fallback one when a real window was asked for.
        """
        pg = self._pg
        problem = ""
        for attempt in range(DISPLAY_ATTEMPTS):
            if attempt:
                pg.display.quit()
                time.sleep(DISPLAY_RETRY_S)
            try:
                pg.display.init()
            except pg.error as exc:
                problem = f"SDL could not start a video driver: {exc}"
                log.info("%s; starting the display again", problem)
                continue
            driver = pg.display.get_driver()
            if self.offscreen or driver not in ("offscreen", "dummy"):
                return
            problem = (f"SDL could not open DISPLAY={os.environ.get('DISPLAY', '')!r} and "
                       f"fell back to its {driver!r} driver")
            log.info("%s; starting the display again", problem)
        pg.display.quit()
        raise DisplayUnavailable(problem)

    def _open(self, size: tuple[int, int], flags: int, samples: int, vsync: bool) -> Any:
        """set_mode with MSAA and vsync, stepping down to neither if the driver refuses."""
        pg = self._pg
        pg.display.gl_set_attribute(pg.GL_DEPTH_SIZE, 24)
        attempts = []
        if samples > 0:
            attempts.append((samples, vsync))
        attempts.append((0, vsync))
        if vsync:
            attempts.append((0, False))
        last: Exception | None = None
        for ms, vs in attempts:
            pg.display.gl_set_attribute(pg.GL_MULTISAMPLEBUFFERS, 1 if ms else 0)
            pg.display.gl_set_attribute(pg.GL_MULTISAMPLESAMPLES, ms)
            try:
                return pg.display.set_mode(size, flags, vsync=1 if vs else 0)
            except pg.error as exc:
                log.info("set_mode(samples=%d, vsync=%s) failed: %s", ms, vs, exc)
                last = exc
        raise DisplayUnavailable(f"could not create an OpenGL context: {last}")

    def _check_gl(self) -> None:
        """Fail with DisplayUnavailable unless PyOpenGL can use the context SDL made."""
        try:
            from OpenGL import GL, contextdata
            from OpenGL import error as gl_error
        except ImportError as exc:  # e.g. PYOPENGL_PLATFORM names a missing library
            raise DisplayUnavailable(f"PyOpenGL could not load its platform: {exc}") from exc
        try:
            version = GL.glGetString(GL.GL_VERSION)
            if not version:
                raise DisplayUnavailable("glGetString(GL_VERSION) returned nothing")
            # A GLX PyOpenGL talking to an EGL context (or the reverse) passes glGetString but
            # fails later, on the first buffer call, with "Attempt to retrieve context when no
            # valid context". Ask for the context now so that failure happens here.
            contextdata.getContext()
        except (gl_error.Error, gl_error.NullFunctionError) as exc:
            raise DisplayUnavailable(
                f"{exc} (SDL driver {self._pg.display.get_driver()!r}, PyOpenGL "
                f"{_opengl_platform_name()})") from exc

    # ----------------------------------------------------------------- state
    @property
    def size(self) -> tuple[int, int]:
        """Current drawable size (width, height), pixels."""
        return self._size

    @property
    def keys_held(self) -> frozenset[str]:
        """Key names currently held down (cleared when the window loses focus)."""
        return frozenset(self._events.held)

    def set_title(self, title: str) -> None:
        """Change the window caption."""
        self._pg.display.set_caption(title)

    # ----------------------------------------------------------------- events
    def poll_events(self) -> list[InputEvent]:
        """Drain pygame's queue into normalised events, in order (see :mod:`game.events`).

        Unknown keys and mouse buttons beyond the first three are dropped. Losing focus
        releases every held key (a :class:`KeyEvent` up each), so steering never sticks after
        an alt-tab. Several resize notifications for one change yield one :class:`ResizeEvent`.
        Gamepads are opened as they connect.

        Returns
        -------
        list of InputEvent
        """
        out: list[InputEvent] = []
        for e in self._pg.event.get():
            out.extend(self._events.translate(e))
        self._size = self._events.size
        return out

    @property
    def fullscreen(self) -> bool:
        """Whether the window covers the screen."""
        return bool(self._pg.display.get_surface().get_flags() & self._pg.FULLSCREEN)

    def toggle_fullscreen(self) -> bool:
        """Switch between fullscreen and a window, keeping the GL context (F11).

        The drawable size changes: a :class:`ResizeEvent` follows on the next
        :meth:`poll_events`. Offscreen surfaces cannot go fullscreen and stay as they are.

        Returns
        -------
        bool
            Whether the window is fullscreen now.
        """
        if self.offscreen:
            return False
        pg = self._pg
        try:
            pg.display.toggle_fullscreen()
        except pg.error as exc:
            log.warning("fullscreen could not be toggled: %s", exc)
        return self.fullscreen

    # ----------------------------------------------------------------- output
    def swap(self) -> None:
        """Show the frame just drawn (buffer swap)."""
        self._pg.display.flip()

    def read_pixels(self) -> np.ndarray:
        """Read the frame being drawn. Call after rendering and *before* :meth:`swap`.

        Returns
        -------
        (H, W, 3) uint8
            RGB, row 0 at the top (GL's bottom-up rows are flipped).
        """
        g = self._gl
        w, h = self._size
        g.glPixelStorei(g.GL_PACK_ALIGNMENT, 1)
        g.glReadBuffer(g.GL_BACK)
        data = g.glReadPixels(0, 0, w, h, g.GL_RGB, g.GL_UNSIGNED_BYTE)
        if not isinstance(data, (bytes, bytearray)):
            data = np.asarray(data, dtype=np.uint8).tobytes()
        img = np.frombuffer(data, dtype=np.uint8).reshape(h, w, 3)
        return np.ascontiguousarray(img[::-1])

    def save_screenshot(self, path: str | os.PathLike[str]) -> Path:
        """Save the frame being drawn as an image (PNG by suffix), atomically.

        Call after rendering and before :meth:`swap`. The image is written to a temporary file
        beside ``path`` and renamed over it, so a viewer never sees half a file.

        Returns
        -------
        Path
            The written path.
        """
        target = Path(path)
        pixels = self.read_pixels()
        h, w = pixels.shape[:2]
        surface = self._pg.image.frombuffer(pixels.tobytes(), (w, h), "RGB")
        # Keep the suffix on the temporary name: pygame picks the format from it.
        fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=target.suffix or ".png",
                                   dir=target.parent)
        os.close(fd)
        try:
            self._pg.image.save(surface, tmp)
            os.chmod(tmp, 0o644)  # mkstemp makes 0600; a screenshot is an ordinary file
            os.replace(tmp, target)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise
        log.info("screenshot %s", target)
        return target

    def close(self) -> None:
        """Destroy the window and its GL context (safe to call twice)."""
        if not self._closed:
            self._closed = True
            self._pg.display.quit()

    def __enter__(self) -> Window:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
