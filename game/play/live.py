"""Live input as a command source, and its recording as a replayable script (--save-script)."""

from __future__ import annotations

import math
from collections.abc import Callable

from game.input import ARROW_KEYS, InputState
from motiongraph.runtime.controller import Command
from motiongraph.sim.script import Event, Script

#: The steering state of a tilted left stick (as opposed to a set of arrow keys held).
STICK = frozenset({"stick"})


class ScriptRecorder:
    """Writes down a live run's commands as script events, so that the replay is exact.

    The controller must be given exactly what the script file will say (6 decimals), so the
    window passes camera headings through :meth:`exact_heading` and clicks through
    :meth:`exact_click` before they reach the controller: the turn assist responds to the
    camera heading continuously, so even the rounding would show in a replay.
    """

    def __init__(self) -> None:
        self.events: list[Event] = []
        #: Keys the recorded events leave held.
        self.held: set[str] = set()
        #: Camera heading at the first tick, degrees (the script's ``camera_heading``).
        self.initial_camera: float | None = None
        self._last_camera = 0.0

    @staticmethod
    def exact_heading(heading: float) -> float:
        """``heading`` (radians) as the script file stores it (degrees to 6 decimals)."""
        return math.radians(round(math.degrees(heading), 6))

    @staticmethod
    def exact_click(click: tuple[float, float] | None) -> tuple[float, float] | None:
        """A floor click (x, z) metres as the script file stores it (6 decimals)."""
        if click is None:
            return None
        return round(float(click[0]), 6), round(float(click[1]), 6)

    def record(self, t: float, command: Command) -> None:
        """Append the changes ``command`` makes at simulation time ``t`` seconds.

        Key presses and releases since the last tick, a click, and the camera heading when it
        has changed while an arrow key is held (only then does it steer).
        """
        at = round(t, 6)
        cam_deg = round(math.degrees(command.camera_heading), 6)
        if self.initial_camera is None:
            self.initial_camera = cam_deg
            self._last_camera = cam_deg
        for k in sorted(command.keys - self.held):
            self.events.append(Event(at, key=k, down=True))
        for k in sorted(self.held - command.keys):
            self.events.append(Event(at, key=k, down=False))
        self.held = set(command.keys)
        if command.click is not None:
            x, z = float(command.click[0]), float(command.click[1])
            self.events.append(Event(at, click=(x, z)))
        steering = command.keys & ARROW_KEYS
        if steering and cam_deg != self._last_camera:
            self.events.append(Event(at, camera=cam_deg))
            self._last_camera = cam_deg

    def script(self, duration: float) -> Script:
        """The recording as a script lasting ``duration`` seconds."""
        return Script(duration, self.initial_camera, tuple(self.events))


class LiveInput:
    """Commands from the keyboard and mouse (a :class:`~motiongraph.sim.commands.CommandSource`).

    The arrows steer relative to a steering frame that stands still while the same arrows
    are held: the camera heading latched on the tick the set of held arrows last changed.
    A follow camera swings behind the character as it turns, so steering by the camera of
    every tick would chase itself (Down would spin in place, Left would circle). The
    command carries the latched heading, so that is what ``--save-script`` records.

    Parameters
    ----------
    inputs : InputState
        What the player holds and has clicked.
    pick_floor : callable
        ``pick_floor(px, py)`` -> floor point (x, z) metres under window pixel (px, py), or
        None off the floor.
    recorder : ScriptRecorder, optional
        Records every command, and makes clicks exact as the script will hold them.
    """

    def __init__(
        self,
        inputs: InputState,
        pick_floor: Callable[[int, int], tuple[float, float] | None],
        recorder: ScriptRecorder | None = None,
    ) -> None:
        self.inputs = inputs
        self.pick_floor = pick_floor
        self.recorder = recorder
        #: arrows held at the last tick, and the camera heading latched when they changed
        self._arrows: frozenset[str] = frozenset()
        self._frame = 0.0

    def command(self, t: float, camera_heading: float) -> Command:
        """The game keys, the click since the last tick, and the steering frame: while arrows
        are held, ``camera_heading`` (radians) as it was when they were pressed. With no
        arrow held, a tilted gamepad stick holds Up (and Shift when tilted far) in that
        frame turned by the stick's angle (see :mod:`game.play.gamepad`)."""
        click = None
        if self.inputs.pending_click is not None:
            click = self.pick_floor(*self.inputs.pending_click)
            self.inputs.pending_click = None
        if self.recorder is not None:
            click = self.recorder.exact_click(click)
        keys = self.inputs.game_keys()
        arrows = keys & ARROW_KEYS
        pad = self.inputs.pad
        stick = None if arrows else pad.steering()
        if not arrows:
            keys = keys | pad.game_keys()
        # what steers: the arrows held, or the stick (the frame is latched when it changes)
        steering = arrows if stick is None else STICK
        if steering != self._arrows:
            self._arrows = steering
            self._frame = camera_heading
        heading = self._frame if steering else camera_heading
        if stick is not None:
            heading += stick[0]  # Up in a frame turned as the stick is: any direction
            if self.recorder is not None:
                heading = self.recorder.exact_heading(heading)
        command = Command(keys, click, heading)
        if self.recorder is not None:
            self.recorder.record(t, command)
        return command
