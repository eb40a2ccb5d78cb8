"""Where a run's commands come from, tick by tick: a script, or (in the game) live input."""

from __future__ import annotations

import math
from typing import Protocol

from motiongraph.runtime.controller import Command
from motiongraph.sim.script import Script


class CommandSource(Protocol):
    """Anything that can say what the player wants at a tick."""

    def command(self, t: float, camera_heading: float) -> Command:
        """The command at simulation time ``t`` seconds.

        ``camera_heading`` (radians) is the camera yaw the run offers this tick; a source may
        override it (a script's ``camera_heading`` event does).
        """
        ...


class ScriptPlayer:
    """Feeds a script's events to a run tick by tick.

    Parameters
    ----------
    script : Script
        The input to play; its events are consumed in order and never replayed.
    """

    def __init__(self, script: Script) -> None:
        self.script = script
        self.next = 0
        self.keys: set[str] = set()
        self.camera: float | None = None

    def command(self, t: float, camera_heading: float) -> Command:
        """The command at simulation time ``t`` (events up to and including ``t``).

        ``camera_heading`` (radians) is used until a ``camera_heading`` event overrides it.
        """
        click = None
        events = self.script.events
        # 1e-6: script times are printed to 6 decimals; a tick is 1/60 s, so no ambiguity
        while self.next < len(events) and events[self.next].t <= t + 1e-6:
            ev = events[self.next]
            self.next += 1
            if ev.camera is not None:
                self.camera = math.radians(ev.camera)
            elif ev.click is not None:
                click = ev.click
            elif ev.down:
                self.keys.add(ev.key)
            else:
                self.keys.discard(ev.key)
        cam = camera_heading if self.camera is None else self.camera
        return Command(frozenset(self.keys), click, cam)
