"""mgview's window: the loop that turns input into viewer actions and draws each frame.

Only :mod:`game.window` touches pygame's display and events; this module reads its events.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from game.view.export import IMAGE_FORMATS
from game.view.frame import VIEW_YAW, figure_scene, frame_camera, sidecar
from game.view.keys import HELP, KEY_ACTIONS, KeyRepeat, key_action
from game.view.slider import draw as draw_slider
from game.view.viewer import Viewer
from motiongraph.core.errors import MotionGraphError
from motiongraph.core.motion import Motion
from motiongraph.runtime.graph import MotionGraph
from motiongraph.scene.room import Room

log = logging.getLogger(__name__)


class ViewerApp:
    """mgview's window: the loop that turns input into viewer actions and draws.

    Parameters
    ----------
    viewer : Viewer
    size : (int, int)
    offscreen : bool
        Draw with no display (SDL offscreen + EGL), e.g. for tests with ``duration``.
    state_path : str, optional
        Write :meth:`Viewer.state` plus camera and joints here (JSON, atomically) whenever
        it changes.
    shot_format : {"png", "jpg"}
        Format of S screenshots.
    duration : float, optional
        Quit after this many wall seconds.
    loader : callable, optional
        ``loader(path)`` returns the content of a dropped file.
    clock, sleep : callables
        Injectable wall clock and sleep, seconds.
    max_fps : float
        Frame cap, so an idle viewer does not spin a core.
    scene : Room, optional
        A room drawn around the clips (``--scene``).
    """

    def __init__(self, viewer: Viewer, size: tuple[int, int] = (1280, 720),
                 offscreen: bool = False, state_path: str | None = None,
                 shot_format: str = "png", duration: float | None = None,
                 loader: Callable[[str], list[Motion] | MotionGraph] | None = None,
                 clock: Callable[[], float] = time.perf_counter,
                 sleep: Callable[[float], None] = time.sleep, max_fps: float = 60.0,
                 scene: Room | None = None) -> None:
        self.viewer = viewer
        self.scene = scene
        self.size = size
        self.offscreen = offscreen
        self.state_path = Path(state_path) if state_path else None
        self.shot_suffix = IMAGE_FORMATS[shot_format]
        self.duration = duration
        self.loader = loader
        self.clock = clock
        self.sleep = sleep
        self.max_fps = max_fps
        self._last_state = ""

    def run(self) -> int:
        """Open the window and run until Esc, the window closing or ``duration``."""
        from game.render.camera import FollowCamera
        from game.render.hud import Hud
        from game.render.renderer import Renderer, Scene
        from game.window import Window

        window = Window(size=self.size, offscreen=self.offscreen,
                        title="mgview — Space plays, drag the slider, H for help")
        try:
            renderer = Renderer()
            renderer.init_gl()
            if self.scene is not None:
                from game.render.room import room_drawing

                renderer.set_room(room_drawing(self.scene))
            hud = Hud()
            hud.init_gl()
            hud.set_help(HELP)
            clips_hud = Hud(font_size=16, corner="top-right")
            clips_hud.init_gl()
            return self._loop(window, renderer, hud, clips_hud, FollowCamera(), Scene)
        finally:
            window.close()

    def _loop(self, window: Any, renderer: Any, hud: Any, clips_hud: Any, camera: Any,
              scene_cls: Any) -> int:
        from game.input import InputState
        from game.window import (
            FileDropEvent,
            KeyEvent,
            MouseButtonEvent,
            MouseMotionEvent,
            QuitEvent,
            ResizeEvent,
            WheelEvent,
        )

        viewer = self.viewer
        viewer.resize(*window.size)
        frame_camera(camera, viewer, VIEW_YAW)
        inputs = InputState()  # mgplay's camera gestures: right-drag, middle-drag, wheel
        repeat = KeyRepeat(("left", "right"))
        start = last = self.clock()
        shot = False
        while True:
            now = self.clock()
            dt = min(now - last, 0.25)
            last = now
            shown = (viewer.show, viewer.overlay)
            for ev in window.poll_events():
                if isinstance(ev, QuitEvent):
                    return 0
                if isinstance(ev, KeyEvent):
                    if not ev.down:
                        repeat.release(ev.key)
                        continue
                    repeat.press(ev.key, now)
                    action = key_action(ev.key, "shift" in window.keys_held)
                    if action == "quit":
                        return 0
                    if action == "follow":
                        camera.toggle_follow()
                    elif action == "shot":
                        shot = True
                    elif action == "help":
                        hud.toggle_help()
                    elif action == "hud":
                        hud.toggle()
                        clips_hud.toggle()
                    elif action is not None:
                        viewer.act(action)
                elif isinstance(ev, MouseButtonEvent) and ev.button == "left":
                    frame = (viewer.slider.press(ev.pos) if ev.down
                             else viewer.slider.release(ev.pos))
                    if frame is not None:
                        (viewer.scrub_start if ev.down else viewer.scrub_end)(frame)
                elif isinstance(ev, MouseMotionEvent) and viewer.slider.dragging:
                    frame = viewer.slider.drag(ev.pos)
                    if frame is not None:
                        viewer.scrub(frame)
                elif isinstance(ev, (MouseMotionEvent, WheelEvent)):
                    inputs.handle(ev, window.size)
                elif isinstance(ev, ResizeEvent):
                    viewer.resize(*ev.size)
                elif isinstance(ev, FileDropEvent):
                    self._drop(ev.path)
            for key in repeat.due(now):
                viewer.act(KEY_ACTIONS[key])
            for kind, value in inputs.camera_moves():
                getattr(camera, kind)(*value)
            if (viewer.show, viewer.overlay) != shown:
                frame_camera(camera, viewer, None)  # new content: keep the user's yaw
            if not viewer.slider.dragging:
                viewer.playhead.advance(dt)
            camera.update(dt, viewer.focus(), None)
            w, h = window.size
            renderer.resize(w, h)
            renderer.render(camera, figure_scene(viewer, scene_cls, now - start))
            draw_slider(hud, viewer.slider, viewer.playhead.frame)
            clips_hud.set_lines(viewer.list_lines())
            clips_hud.draw(w, h)
            hud.set_lines(viewer.hud_lines())
            hud.draw(w, h)  # last: its help overlay dims everything else
            if shot:
                shot = False
                self._screenshot(window)
            self._write_state(viewer, camera, window.size)
            window.swap()
            if self.duration is not None and now - start >= self.duration:
                return 0
            spare = 1.0 / self.max_fps - (self.clock() - now)
            if spare > 0:
                self.sleep(spare)

    def _drop(self, path: str) -> None:
        """Show a dropped file; a bad one leaves the view as it was and says why."""
        if self.loader is None:
            return
        try:
            self.viewer.set_source(self.loader(path))
        except (MotionGraphError, OSError) as exc:
            self.viewer.message = f"cannot show {Path(path).name}: {exc}"
            log.warning("%s", self.viewer.message)

    def _screenshot(self, window: Any) -> None:
        stamp = time.strftime("%Y%m%d-%H%M%S")
        path = Path(f"mgview-{stamp}{self.shot_suffix}")
        n = 2
        while path.exists():
            path = Path(f"mgview-{stamp}-{n}{self.shot_suffix}")
            n += 1
        window.save_screenshot(path)
        self.viewer.message = f"saved {path}"
        log.warning("saved screenshot %s", path)

    def _write_state(self, viewer: Viewer, camera: Any, size: tuple[int, int]) -> None:
        if self.state_path is None:
            return
        text = json.dumps(sidecar(viewer, camera, size), separators=(",", ":"))
        if text != self._last_state:
            from motiongraph.core.atomic import atomic_write_text

            atomic_write_text(self.state_path, text + "\n")
            self._last_state = text
