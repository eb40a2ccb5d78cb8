"""The game loop of mgplay: input → fixed-step controller → interpolated rendering.

The simulation runs at a fixed rate with an accumulator and a catch-up cap (STYLE §12); the
renderer draws the pose interpolated between the last two ticks. Only
:mod:`game.window` touches pygame's display and events.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

import numpy as np

from game.input import InputState
from game.render.camera import camera_record
from game.render.figure import bone_radii
from motiongraph.runtime.controller import Command, Controller
from motiongraph.runtime.graph import MotionGraph
from motiongraph.sim.commands import ScriptPlayer
from motiongraph.sim.loop import TICK_HZ
from motiongraph.sim.script import Event, Script

log = logging.getLogger(__name__)

#: At most this many simulation ticks per rendered frame (the catch-up cap).
MAX_CATCH_UP = 5

HELP = [
    ("Arrow keys", "steer (relative to the camera)"),
    ("Shift", "run"),
    ("Space", "jump"),
    ("Left click", "walk to that floor point"),
    ("Right drag", "orbit the camera"),
    ("Middle drag", "pan"),
    ("Wheel", "zoom"),
    ("F", "camera follow / free"),
    ("P / .", "pause / step one frame"),
    ("[ / ]", "slower / faster time"),
    ("R", "reset"),
    ("Tab", "toggle the HUD"),
    ("H", "this help"),
    ("F12", "screenshot"),
    ("Esc", "quit"),
]


class GameApp:
    """mgplay's window application.

    Parameters
    ----------
    graph : MotionGraph
    size : (width, height) pixels
    fullscreen, offscreen : bool
    script : Script, optional
        Replay this input instead of reading the keyboard and mouse.
    duration : float, optional
        Quit after this many simulated seconds (default: the script's duration).
    log_path, record_path, save_script : str, optional
    screenshot_every : int
        Save every N-th frame into ``out_dir`` (0: never).
    clock : callable
        Wall clock, seconds (injectable for tests).
    """

    def __init__(
        self,
        graph: MotionGraph,
        size: tuple[int, int] = (1280, 720),
        fullscreen: bool = False,
        offscreen: bool = False,
        script: Script | None = None,
        duration: float | None = None,
        log_path: str | None = None,
        record_path: str | None = None,
        save_script: str | None = None,
        screenshot_every: int = 0,
        out_dir: str = "frames",
        clock: Callable[[], float] = time.perf_counter,
        stats_path: str | None = None,
        params=None,
    ) -> None:
        self.graph = graph
        self.size = size
        self.fullscreen = fullscreen
        self.offscreen = offscreen
        self.script = script
        self.duration = duration if duration is not None else (script.duration if script else None)
        self.log_path = log_path
        self.record_path = record_path
        self.save_script_path = save_script
        self.screenshot_every = screenshot_every
        self.out_dir = Path(out_dir)
        self.clock = clock
        self.stats_path = stats_path
        from motiongraph.runtime.controller import ControllerParams

        self.params = params if params is not None else ControllerParams()
        self.initial_camera: float | None = None
        self.recorded_held: set[str] = set()
        self.last_camera = 0.0
        self.all_frame_times: list[float] = []
        self.frame_sim_times: list[float] = []
        self.parents = graph.skeleton.parents
        self.radii = bone_radii(graph.skeleton)

    def run(self) -> int:
        """Open the window and play until Esc, the window closes or the duration ends."""
        from game.render.camera import FollowCamera
        from game.render.hud import Hud
        from game.render.renderer import Renderer, Scene
        from game.window import FileDropEvent, Window

        self._Scene = Scene
        window = Window(size=self.size, fullscreen=self.fullscreen, offscreen=self.offscreen,
                        title="motiongraph — arrows steer, click to go, H for help")
        try:
            renderer = Renderer()
            renderer.init_gl()
            renderer.resize(*window.size)
            hud = Hud()
            hud.init_gl()
            hud.set_help(HELP)
            return self._loop(window, renderer, hud, FollowCamera(), FileDropEvent)
        finally:
            window.close()

    # -- the loop --------------------------------------------------------------------------
    def _reset(self, camera) -> None:
        self.tick_clock = None
        if self.save_script_path or self.script is not None:
            # replayable runs: search bounded by expansions, not wall time
            from motiongraph.sim.loop import deterministic_setup

            params, self.tick_clock = deterministic_setup(self.params)
            self.controller = Controller(self.graph, params, clock=self.tick_clock)
        else:
            self.controller = Controller(self.graph, self.params)
        self.ticks = 0
        pose = self.controller.pose
        camera.snap(pose.root, pose.heading)
        self.prev_positions = pose.positions.copy()
        self.trail: deque[np.ndarray] = deque(maxlen=240)
        self.sim_time = 0.0

    def _loop(self, window, renderer, hud, camera, drop_event) -> int:
        self._reset(camera)
        inputs = InputState()
        player = ScriptPlayer(self.script) if self.script else None
        recorded: list[Event] = []
        log_file = open(self.log_path, "w", newline="\n") if self.log_path else None
        roots, rots = [], []
        dt = 1.0 / TICK_HZ
        acc = 0.0
        last = self.clock()
        frame_times: deque[float] = deque(maxlen=120)
        frames = 0
        self._frame_start = last
        paused = False
        step_once = False
        time_scale = 1.0
        cam_fixed = None
        if self.script is not None and self.script.camera_heading is not None:
            cam_fixed = math.radians(self.script.camera_heading)
        if self.screenshot_every:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        try:
            while True:
                now = self.clock()
                frame_dt = min(now - last, 0.25)
                last = now
                frame_times.append(frame_dt)
                if self.stats_path and frames > 0:
                    self.all_frame_times.append(now - self._frame_start)
                    self.frame_sim_times.append(self.sim_time)
                self._frame_start = now
                for ev in window.poll_events():
                    action = inputs.handle(ev, window.size)
                    if action == "quit":
                        return 0
                    if isinstance(ev, drop_event):
                        log.info("dropped file ignored by mgplay: %s", ev.path)
                    if action == "pause":
                        paused = not paused
                    elif action == "step":
                        step_once = True
                    elif action == "slower":
                        time_scale = max(0.125, time_scale / 2)
                    elif action == "faster":
                        time_scale = min(4.0, time_scale * 2)
                    elif action == "reset":
                        self._reset(camera)
                    elif action == "help":
                        hud.toggle_help()
                    elif action == "hud":
                        hud.toggle()
                    elif action == "follow":
                        camera.toggle_follow()
                    elif action == "screenshot":
                        self._screenshot(window)
                for kind, value in inputs.camera_moves():
                    getattr(camera, kind)(*value)
                if not paused or step_once:
                    acc += dt if (paused and step_once) else frame_dt * time_scale
                step_once = False
                ticks = 0
                while acc >= dt and ticks < MAX_CATCH_UP:
                    cam_h = cam_fixed if cam_fixed is not None else camera.yaw
                    if player is not None:
                        command = player.command(self.sim_time, cam_h)
                    else:
                        click = None
                        if inputs.pending_click is not None:
                            w, h = window.size
                            click = camera.pick_floor(*inputs.pending_click, w, h)
                            inputs.pending_click = None
                        if self.save_script_path:
                            # the controller gets exactly what the script file will say
                            # (6 decimals), so that the replay is exact: the turn assist
                            # responds to the camera heading continuously
                            cam_deg = round(math.degrees(cam_h), 6)
                            cam_h = math.radians(cam_deg)
                            if click is not None:
                                click = (round(float(click[0]), 6), round(float(click[1]), 6))
                        command = Command(inputs.game_keys(), click, cam_h)
                        if self.save_script_path:
                            if self.initial_camera is None:
                                self.initial_camera = cam_deg
                                self.last_camera = cam_deg
                            _record_input(recorded, self.recorded_held, self.sim_time, command)
                            steering = command.keys & {"up", "down", "left", "right"}
                            if steering and cam_deg != self.last_camera:
                                recorded.append(Event(round(self.sim_time, 6), camera=cam_deg))
                                self.last_camera = cam_deg
                    if self.tick_clock is not None:
                        self.tick_clock.tick()
                    self.prev_positions = self.controller.pose.positions.copy()
                    pose = self.controller.step(dt, command)
                    for m in self.controller.messages:
                        log.warning("%s", m)
                    self.controller.messages.clear()
                    self.trail.append(pose.root.copy())
                    if log_file is not None:
                        rec = self.controller.log_record()
                        rec["camera_heading"] = round(math.degrees(cam_h), 4)
                        rec.update(camera_record(camera, window.size))
                        rec["joints"] = np.round(pose.positions, 5).tolist()
                        if command.click is not None:
                            rec["click"] = [round(float(v), 6) for v in command.click]
                        log_file.write(json.dumps(rec, separators=(",", ":")) + "\n")
                        log_file.flush()
                    if self.record_path:
                        roots.append(pose.root.copy())
                        rots.append(pose.rotations.copy())
                    self.ticks += 1
                    self.sim_time = self.ticks * dt  # as a replay counts it, no drift
                    acc -= dt
                    ticks += 1
                if ticks == MAX_CATCH_UP:
                    acc = 0.0  # too slow to catch up: drop time rather than spiral
                # paused: draw exactly the last tick's pose (what the log's last line holds)
                alpha = 1.0 if paused else min(acc / dt, 1.0)
                pose = self.controller.pose
                positions = self.prev_positions * (1 - alpha) + pose.positions * alpha
                if not paused:
                    camera.update(frame_dt, positions[0], pose.heading)
                self._render(window, renderer, hud, camera, positions, frame_times)
                frames += 1
                if self.screenshot_every and frames % self.screenshot_every == 0:
                    shot = self.out_dir / f"frame_{frames:06d}.png"
                    window.save_screenshot(shot)
                    side = camera_record(camera, window.size)
                    side["joints"] = np.round(positions, 5).tolist()
                    side["t"] = round(self.sim_time, 6)
                    _write_json(shot.with_suffix(".json"), side)
                window.swap()
                if self.duration is not None and self.sim_time >= self.duration:
                    return 0
        finally:
            if log_file is not None:
                log_file.close()
            self._finish(roots, rots, recorded)

    def _render(self, window, renderer, hud, camera, positions, frame_times) -> None:
        w, h = window.size
        renderer.resize(w, h)
        ctl = self.controller
        rec = ctl.log_record()
        target = ctl.target
        path = ctl.planned_path()
        scene = self._Scene(
            positions=positions,
            parents=self.parents,
            bone_radii=self.radii,
            trail=np.array(self.trail) if len(self.trail) > 1 else None,
            target=target,
            path=path,
            in_transition=rec["in_transition"],
            time=self.sim_time,
        )
        renderer.render(camera, scene)
        ft = np.array(frame_times) if frame_times else np.array([1 / 60])
        fps = 1.0 / max(float(np.mean(ft)), 1e-6)
        lines = [
            f"{fps:5.1f} fps  {np.mean(ft) * 1e3:5.1f} ms/frame  "
            f"(p99 {np.percentile(ft, 99) * 1e3:.1f} ms)",
            f"gait {rec['gait']}   speed {rec['speed']:.2f} m/s",
            f"clip {rec['clip']} frame {rec['frame']:.0f}"
            + ("   [transition]" if rec["in_transition"] else ""),
            f"search {rec['search_ms']:.2f} ms",
        ]
        if target is not None:
            d = math.hypot(target[0] - positions[0][0], target[1] - positions[0][2])
            lines.append(f"target {d:.2f} m away")
        lines.append(f"actions: {', '.join(ctl.actions)}   H: help")
        hud.set_lines(lines)
        hud.draw(w, h)

    def _screenshot(self, window) -> None:
        name = Path(f"mgplay-{time.strftime('%Y%m%d-%H%M%S')}.png")
        window.save_screenshot(name)
        log.warning("saved screenshot %s", name)

    def _finish(self, roots, rots, recorded) -> None:
        if self.stats_path:
            ft = np.array(self.all_frame_times) if self.all_frame_times else np.zeros(1)
            _write_json(Path(self.stats_path), {
                "frames": len(self.all_frame_times),
                "seconds": float(ft.sum()),
                "fps_mean": float(len(ft) / max(ft.sum(), 1e-9)),
                "frame_ms_p50": float(np.percentile(ft, 50) * 1e3),
                "frame_ms_p99": float(np.percentile(ft, 99) * 1e3),
                "frame_ms_max": float(ft.max() * 1e3),
                # when the longest frame ended, in simulation seconds (what the run did then)
                "frame_max_at_s": (round(float(self.frame_sim_times[int(ft.argmax())]), 3)
                                   if self.frame_sim_times else 0.0),
                "sim_seconds": round(self.sim_time, 6),
            })
        if self.record_path and roots:
            from motiongraph.core.motion import Motion
            from motiongraph.mocap.save import save_motion

            motion = Motion(self.graph.skeleton, np.array(roots), np.array(rots), TICK_HZ,
                            name="mgplay")
            save_motion(self.record_path, motion)
        if self.save_script_path:
            script = Script(max(self.sim_time, 1.0 / TICK_HZ), self.initial_camera,
                            tuple(recorded))
            if self.script is not None:
                script = self.script
            script.save(self.save_script_path)


def _write_json(path: Path, data: dict) -> None:
    from motiongraph.core.atomic import atomic_write_text

    atomic_write_text(path, json.dumps(data, separators=(",", ":")) + "\n")


def _record_input(recorded: list[Event], held: set[str], t: float, command: Command) -> None:
    """Append the changes in ``command`` since the last tick, for --save-script.

    ``held`` is the set of keys the recorded events leave held; it is updated in place.
    """
    for k in sorted(command.keys - held):
        recorded.append(Event(round(t, 6), key=k, down=True))
    for k in sorted(held - command.keys):
        recorded.append(Event(round(t, 6), key=k, down=False))
    held.clear()
    held.update(command.keys)
    if command.click is not None:
        x, z = float(command.click[0]), float(command.click[1])
        recorded.append(Event(round(t, 6), click=(x, z)))
