"""The game loop of mgplay: input → fixed-step simulation → interpolated rendering.

Each frame handles the window's events, moves the camera, runs the simulation ticks the
elapsed time calls for (:class:`~motiongraph.sim.loop.FixedStep`: an accumulator with a
catch-up cap), draws the pose interpolated between the last two ticks, and saves screenshots.
The ticks themselves (command, controller step, log record, recording) are
:class:`~motiongraph.sim.loop.Simulation`'s, as in a headless run; the window adds the camera
and the joints to each log record. Only :mod:`game.window` touches pygame's display and events.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections import deque
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from game.input import InputState, key_caps
from game.play import status
from game.play.frames import FrameTimer
from game.play.live import LiveInput, ScriptRecorder
from game.play.video import VideoWriter
from game.render.camera import FollowCamera, camera_record
from game.render.figure import bone_radii
from game.render.hud import Hud
from game.render.legend import scene_legend
from game.render.renderer import Renderer, Scene
from game.render.room import room_drawing
from game.window import FileDropEvent, Window
from motiongraph.core.atomic import atomic_write_text
from motiongraph.core.errors import MotionGraphError
from motiongraph.mocap.save import save_motion
from motiongraph.runtime.control.actions import offered_actions
from motiongraph.runtime.controller import ACTION_KEYS, Command, ControllerParams
from motiongraph.runtime.graph import MotionGraph
from motiongraph.sim.commands import CommandSource, ScriptPlayer
from motiongraph.sim.loop import DT, FixedStep, Simulation
from motiongraph.sim.script import Script

if TYPE_CHECKING:
    from motiongraph.runtime.controller import Pose
    from motiongraph.scene.floormap import FloorMap

log = logging.getLogger(__name__)

#: Root positions drawn as the trail on the floor (4 s at 60 Hz).
TRAIL_TICKS = 240
#: Wall seconds between updates of the status lines.
STATUS_S = 0.1
#: Time-scale limits of the [ and ] keys.
MIN_TIME_SCALE, MAX_TIME_SCALE = 0.125, 4.0

HELP = [
    ("Arrow keys", "steer (relative to the camera at the press)"),
    ("Shift", "run"),
    ("Space", "jump"),
    ("1 - 9", "the graph's actions (listed under Actions)"),
    ("Left click", "walk to that floor point"),
    ("Right drag", "orbit the camera"),
    ("Middle drag", "pan"),
    ("Wheel", "zoom"),
    ("F", "camera follow / free"),
    ("P / .", "pause / step one frame"),
    ("[ / ]", "slower / faster time"),
    ("R", "reset the character and the camera"),
    ("Tab", "toggle the HUD"),
    ("H", "this help (the game waits)"),
    ("F11", "fullscreen"),
    ("F12", "screenshot"),
    ("Esc", "close the help, or quit"),
    ("Drop a file", "play that graph"),
]
#: The gamepad's part of the help (see game.play.gamepad).
PAD_HELP = [
    ("Left stick", "steer any way; tilt far to run"),
    ("A / cross", "jump"),
    ("Right stick", "orbit the camera"),
    ("RB / R1", "run"),
    ("Start / Back / Y", "pause / help / reset"),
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
    log_path : str, optional
        Per-tick JSON-lines log, written as the game plays (it can be followed live).
    record_path : str, optional
        Save the motion played (.bvh, or .amc with .asf) on exit.
    save_script : str, optional
        Save the run's input as a replayable script on exit (the script itself when
        replaying one).
    screenshot_every : int
        Save every N-th frame into ``out_dir`` (0: never), with a JSON sidecar of the camera
        and the joints drawn.
    out_dir : str
    clock : callable
        Wall clock, seconds (injectable, so that tests can step frames deterministically).
    stats_path : str, optional
        Write frame-time statistics (JSON) on exit.
    params : ControllerParams, optional
    video : (path, ffmpeg program), optional
        Write the frames shown to this video file with this ffmpeg
        (:mod:`game.play.video`; ``--record-video``). A scripted run recorded to video
        advances one tick per frame, as fast as it renders rather than in real time, so that
        each video frame is a frame drawn (a live run repeats frames where it renders slower
        than the video's rate).
    bindings : sequence of (key, description), optional
        Extra key bindings listed in the help's "Actions" section.
    scene : FloorMap, optional
        The room (``--scene``): drawn, and handed to the simulation (the log's clearance).

    Notes
    -----
    :meth:`run` is :meth:`open`, :meth:`frame` until it returns False, then :meth:`close`;
    a test can call them itself and post window events between frames.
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
        params: ControllerParams | None = None,
        video: tuple[str, str] | None = None,
        bindings: list[tuple[str, str]] | None = None,
        scene: FloorMap | None = None,
    ) -> None:
        self.graph = graph
        self.scene = scene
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
        self.params = params if params is not None else ControllerParams()
        self.video_target = video
        self.bindings = list(bindings or [])
        self._set_graph(graph)

    def _set_graph(self, graph: MotionGraph) -> None:
        self.graph = graph
        self.parents = graph.skeleton.parents
        self.radii = bone_radii(graph.skeleton)
        keys = offered_actions(graph, self.params.action_min_s)[: len(ACTION_KEYS)]
        self.key_bindings = status.action_bindings(keys)

    def run(self) -> int:
        """Open the window and play until Esc, the window closes or the duration ends."""
        self.open()
        try:
            while self.frame():
                pass
        finally:
            self.close()
        return 0

    def open(self) -> None:
        """Open the window, set up drawing and start the session."""
        self.window = Window(size=self.size, fullscreen=self.fullscreen, offscreen=self.offscreen,
                             title="motiongraph — arrows steer, click to go, H for help")
        self.video: VideoWriter | None = None
        self.sim: Simulation | None = None
        try:
            self.renderer = Renderer()
            self.renderer.init_gl()
            self.renderer.resize(*self.window.size)
            if self.scene is not None:
                self.renderer.set_room(room_drawing(self.scene.room))
            self.hud = Hud()
            self.hud.init_gl()
            self.hud.set_help(HELP, [("Gamepad", PAD_HELP), ("On screen", scene_legend())],
                              footer="The game waits while this help is open. "
                                     "H or Esc closes it.")
            self.hud.set_bindings(self.key_bindings + self.bindings)
            self.camera = FollowCamera()
            self._start()
            if self.video_target is not None:
                self.video = VideoWriter(self.video_target[0], self.window.size,
                                         self.video_target[1])
        except BaseException:
            self.close()
            raise

    # -- the loop --------------------------------------------------------------------------
    def frame(self) -> bool:
        """Play one frame: events, camera, ticks, drawing, saving, swap. False when the game
        is over (the player quit or the duration was reached)."""
        frame_dt = self.frames.start_frame(self.sim.time)
        if self.video is not None and self.script is not None:
            frame_dt = DT  # a scripted video: one tick per frame, however long frames take
        if not self._handle_events():
            return False
        self._move_camera_by_input(frame_dt)
        self._simulate(frame_dt)
        positions = self._follow(frame_dt)
        self._render(positions, frame_dt)
        self.frames.end_frame()
        self._save_frame(positions)
        self.window.swap()
        return self.duration is None or self.sim.time < self.duration

    def close(self) -> None:
        """Finish the session's outputs and close the window (safe to call twice)."""
        try:
            if self.sim is not None:
                self.sim.close()
                try:
                    self._finish()
                finally:
                    self.sim = None
        finally:
            try:
                if self.video is not None:
                    self.video.close()
            finally:
                self.video = None
                self.window.close()

    def _start(self) -> None:
        """Set up the session: input, simulation, frame timer and the view of the character."""
        self.inputs = InputState()
        # live runs saved for replay record their input and make it exact
        self.recorder = ScriptRecorder() if self.save_script_path and not self.script else None
        source: CommandSource
        if self.script is not None:
            source = self.source = ScriptPlayer(self.script)
        else:
            source = LiveInput(self.inputs, self._pick_floor, self.recorder)
        # replayable runs (scripted, or saved for replay) bound search by expansions, not time
        self.sim = Simulation(
            self.graph, source, self.params,
            deterministic=bool(self.save_script_path or self.script is not None),
            log_path=self.log_path, follow_log=True, record=bool(self.record_path),
            scene=self.scene)
        self.fixed_camera = (math.radians(self.script.camera_heading)
                             if self.script is not None and self.script.camera_heading is not None
                             else None)
        self.steps = FixedStep()
        self.messages = status.Messages()
        self.tint = status.TransitionTint()
        self.search = status.SearchTimes()
        self._status_at = -math.inf
        self.paused = False
        self.step_once = False
        self.time_scale = 1.0
        self.frames = FrameTimer(self.clock, keep_all=bool(self.stats_path))
        if self.screenshot_every:
            self.out_dir.mkdir(parents=True, exist_ok=True)
        self.actions: dict[str, Callable[[], object]] = {
            "pause": self._toggle_pause,
            "step": self._step_once,
            "slower": partial(self._scale_time, 0.5),
            "faster": partial(self._scale_time, 2.0),
            "reset": self._reset,
            "help": self.hud.toggle_help,
            "hud": self.hud.toggle,
            "follow": self.camera.toggle_follow,
            "fullscreen": self._toggle_fullscreen,
            "screenshot": self._screenshot,
        }
        self._look_at_new_character()

    def _look_at_new_character(self) -> None:
        """Put the camera behind the character in its first framing (follow mode, default
        pitch and zoom) and clear its trail: at the start, on reset and on a new graph."""
        pose = self.sim.controller.pose
        self.camera.reset(pose.root, pose.heading)
        self.trail: deque[np.ndarray] = deque(maxlen=TRAIL_TICKS)

    # -- events ----------------------------------------------------------------------------
    def _handle_events(self) -> bool:
        """Apply this frame's window events; False when the player quits."""
        for ev in self.window.poll_events():
            action = self.inputs.handle(ev, self.window.size)
            if action == "quit":
                return False
            if action == "back":  # Esc: out of the help first, then out of the game
                if not self.hud.show_help:
                    return False
                action = "help"
            if isinstance(ev, FileDropEvent):
                self._load_dropped(ev.path)
            if action in self.actions:
                self.actions[action]()
        return True

    def _load_dropped(self, path: str) -> None:
        """Play the graph in a file dropped on the window; say on screen why not if it
        cannot be (the game goes on with the graph it has)."""
        name = Path(path).name
        if self.script is not None or self.save_script_path or self.record_path:
            self._say(f"{name} not loaded: a scripted, saved or recorded run keeps its graph")
            return
        try:
            graph = MotionGraph.load(path)
        except (MotionGraphError, OSError, ValueError) as exc:
            reason = " ".join(str(exc).split()).removeprefix(f"{path}: ")
            self._say(f"cannot play {name}: {reason[:160]}")
            return
        self._set_graph(graph)
        self.hud.set_bindings(self.key_bindings + self.bindings)
        self.sim.graph = graph
        self.sim.reset()
        self._look_at_new_character()
        self._say(f"playing {name} (motions: {', '.join(graph.labels)})")

    def _say(self, text: str) -> None:
        """Show a message on screen for a few seconds (and in the terminal)."""
        log.warning("%s", text)
        self.messages.add(text, self.clock())

    def _toggle_fullscreen(self) -> None:
        if self.window.offscreen:
            self._say("fullscreen needs a window: this run is offscreen")
        else:
            self.window.toggle_fullscreen()

    def _toggle_pause(self) -> None:
        self.paused = not self.paused

    def _step_once(self) -> None:
        self.step_once = True

    def _scale_time(self, factor: float) -> None:
        self.time_scale = min(MAX_TIME_SCALE, max(MIN_TIME_SCALE, self.time_scale * factor))

    def _reset(self) -> None:
        self.sim.reset()
        self._look_at_new_character()

    def _screenshot(self) -> None:
        name = Path(f"mgplay-{time.strftime('%Y%m%d-%H%M%S')}.png")
        self.window.save_screenshot(name)
        log.warning("saved screenshot %s", name)

    # -- camera ----------------------------------------------------------------------------
    def _move_camera_by_input(self, frame_dt: float) -> None:
        """Orbit, pan and zoom as the mouse asked since the last frame, and orbit by the
        gamepad's right stick over ``frame_dt`` seconds."""
        following = self.camera.follow
        for kind, value in self.inputs.camera_moves():
            getattr(self.camera, kind)(*value)
        orbit = self.inputs.pad.orbit_pixels(frame_dt, self.camera.params.orbit_speed)
        if orbit is not None:
            self.camera.orbit(*orbit)
        if following and not self.camera.follow:
            self._say("free camera: it stays where you panned it (F follows again)")

    def _pick_floor(self, px: int, py: int) -> tuple[float, float] | None:
        w, h = self.window.size
        return self.camera.pick_floor(px, py, w, h)

    def _camera_heading(self) -> float:
        """The camera yaw offered to the command source this tick, radians: the script's
        fixed heading, or the camera's (exact to the saved script's precision when saving)."""
        heading = self.fixed_camera if self.fixed_camera is not None else self.camera.yaw
        if self.recorder is not None:
            heading = self.recorder.exact_heading(heading)
        return heading

    def _follow(self, frame_dt: float) -> np.ndarray:
        """The joint positions to draw, (J, 3) metres, and the camera moved after them."""
        # paused: draw exactly the last tick's pose (what the log's last line holds)
        alpha = 1.0 if self.waiting else self.steps.alpha
        positions = self.sim.interpolated_positions(alpha)
        if not self.waiting:
            self.camera.update(frame_dt, positions[0], self.sim.controller.pose.heading)
        return positions

    # -- simulation ------------------------------------------------------------------------
    def _simulate(self, frame_dt: float) -> None:
        """Run the ticks due after ``frame_dt`` seconds of wall time (scaled, or one tick
        when stepping while paused)."""
        if not self.waiting or self.step_once:
            self.steps.add(DT if (self.waiting and self.step_once) else frame_dt * self.time_scale)
        self.step_once = False
        for _ in self.steps.due():
            heading = self._camera_heading()
            pose = self.sim.tick(heading, partial(self._log_extras, heading))
            messages = self.sim.controller.messages
            for m in messages:
                self._say(m)
            messages.clear()
            self.search.update(self.sim.time, self.sim.controller.search_ms)
            self.trail.append(pose.root.copy())

    @property
    def waiting(self) -> bool:
        """Whether the simulation stands still: paused, or the help is open."""
        return self.paused or self.hud.show_help

    def _log_extras(self, heading: float, record: dict, command: Command, pose: Pose) -> None:
        """Add the camera offered this tick, its matrices, the joints and the click to a log
        record, so that a test can check what the window showed against what happened."""
        record["camera_heading"] = round(math.degrees(heading), 4)
        record.update(camera_record(self.camera, self.window.size))
        record["joints"] = np.round(pose.positions, 5).tolist()
        if command.click is not None:
            record["click"] = [round(float(v), 6) for v in command.click]

    # -- rendering -------------------------------------------------------------------------
    def _render(self, positions: np.ndarray, frame_dt: float) -> None:
        w, h = self.window.size
        self.renderer.resize(w, h)
        ctl = self.sim.controller
        rec = ctl.log_record()
        target = ctl.target
        tint = self.tint.update(0.0 if self.waiting else frame_dt * self.time_scale,
                                rec["in_transition"], ctl.standing)
        scene = Scene(
            positions=positions,
            parents=self.parents,
            bone_radii=self.radii,
            trail=np.array(self.trail) if len(self.trail) > 1 else None,
            target=target,
            path=ctl.planned_path(),
            in_transition=tint,
            time=self.sim.time,
        )
        self.renderer.render(self.camera, scene)
        distance = (None if target is None else
                    math.hypot(target[0] - positions[0][0], target[1] - positions[0][2]))
        now = self.clock()
        if now - self._status_at >= STATUS_S:
            # text re-rendered at most 10 times a second, not at every frame
            self._status_at = now
            self.hud.set_lines(status.status_lines(
                self.frames.hud_line(), rec, self.search.line(self.sim.time),
                self.camera.follow, distance, ctl.actions))
        self.hud.set_badges(status.badges(self.paused, self.hud.show_help, self.time_scale,
                                          self.camera.follow))
        self.hud.set_messages(self.messages.current(now))
        self.hud.set_keys(self.inputs.held_names() if self.script is None
                          else key_caps(self.source.keys))
        self.hud.draw(w, h)

    # -- screenshots and the end -----------------------------------------------------------
    def _save_frame(self, positions: np.ndarray) -> None:
        """The video's frames due, and every ``screenshot_every`` frames a PNG and a sidecar
        with the camera and joints."""
        if self.video is not None:
            copies = self.video.frames_due(self.sim.time)
            if copies:
                self.video.write(self.window.read_pixels(), copies)
        n = self.frames.frames
        if not (self.screenshot_every and n % self.screenshot_every == 0):
            return
        shot = self.out_dir / f"frame_{n:06d}.png"
        self.window.save_screenshot(shot)
        side = camera_record(self.camera, self.window.size)
        side["joints"] = np.round(positions, 5).tolist()
        side["t"] = round(self.sim.time, 6)
        _write_json(shot.with_suffix(".json"), side)

    def _finish(self) -> None:
        """Write what the session asked for: --stats, --record and --save-script."""
        if self.stats_path:
            _write_json(Path(self.stats_path), self.frames.summary(self.sim.time))
        if self.record_path and self.sim.recorded_ticks:
            save_motion(self.record_path, self.sim.motion("mgplay"))
        if self.save_script_path:
            script = self.script
            if script is None:
                script = self.recorder.script(max(self.sim.time, DT))
            script.save(self.save_script_path)


def _write_json(path: Path, data: dict) -> None:
    atomic_write_text(path, json.dumps(data, separators=(",", ":")) + "\n")
