"""The intent stage: keys and clicks in, a wanted heading and a floor target out.

Arrow keys are relative to the camera: Up walks away from the camera, Left goes
screen-left. Headings are radians, 0 facing +Z and +π/2 facing +X.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from motiongraph.core.spring import critical_spring

#: Action keys: "1" asks for the graph's first action (:attr:`Controller.actions` after
#: walk, run and jump), "2" the second, and so on.
ACTION_KEYS = tuple(str(n) for n in range(1, 10))

#: The keys a command may hold.
KEYS = ("up", "down", "left", "right", "shift", "space", *ACTION_KEYS)

#: Arrow keys and the heading each asks for, degrees relative to the camera.
_ARROWS = {"up": 0.0, "left": 90.0, "down": 180.0, "right": -90.0}


@dataclass
class Command:
    """What the player wants this tick.

    Attributes
    ----------
    keys : frozenset of str
        Held keys among :data:`KEYS`.
    click : (x, z) or None
        A new floor target (metres), this tick only.
    camera_heading : float
        The steering frame the arrows are relative to, radians: the camera yaw (the floor
        direction the camera looks along). The game latches it while the same arrows are
        held, so that a follow camera swinging behind the character does not move it.
    """

    keys: frozenset[str] = frozenset()
    click: tuple[float, float] | None = None
    camera_heading: float = 0.0


@dataclass(frozen=True)
class Reading:
    """One tick's command, read.

    Attributes
    ----------
    space_pressed : bool
        Space went down this tick.
    arrows_held : bool
        Some arrow key is held (even if opposite ones cancel out).
    steering : bool
        The held arrows ask for a heading (it is then :attr:`Intent.hold_heading`).
    released : bool
        The arrows asked for a heading last tick and no longer do.
    click : (x, z) or None
        A new floor target, metres.
    action_pressed : int or None
        An action key went down this tick: the action's index (0 for key "1").
    action_held : int or None
        The action whose key is held (the last one pressed, of those held), or None.
    """

    space_pressed: bool
    arrows_held: bool
    steering: bool
    released: bool
    click: tuple[float, float] | None
    action_pressed: int | None = None
    action_held: int | None = None


class Intent:
    """Keys and clicks to a wanted heading, smoothed by a critically damped spring.

    Parameters
    ----------
    heading : float
        Start heading, radians (held until a key asks for another).
    halflife_s : float
        Half-life of the spring that smooths the wanted velocity, seconds.
    settle_s : float
        A change of input is settled once the keys have been steady this long, seconds.
    has_jump, has_run : bool
        Whether the graph can jump and run (Space and Shift are ignored, with one message
        each, when it cannot).
    num_actions : int
        How many action keys the graph answers ("1" … this; the others are ignored with
        one message).
    """

    def __init__(self, heading: float, halflife_s: float, settle_s: float,
                 has_jump: bool, has_run: bool, num_actions: int = 0) -> None:
        self.halflife_s = halflife_s
        self.settle_s = settle_s
        self.has_jump = has_jump
        self.has_run = has_run
        self.num_actions = num_actions
        #: the action keys held, in the order they went down
        self._action_order: list[int] = []
        #: heading the arrows ask for (or the last one asked for), radians
        self.hold_heading = heading
        #: (2,) spring-smoothed wanted velocity (unit when settled) and its rate, 1/s
        self.wanted_v = np.zeros(2)
        self.wanted_dv = np.zeros(2)
        self.steering = False
        self.running = False
        #: an input change not yet searched for (taken up once it has settled)
        self.pending = False
        self._changed_t = 0.0
        self._last_keys: frozenset[str] = frozenset()
        self._warned: set[str] = set()

    def read(self, command: Command, now: float) -> tuple[Reading, list[str]]:
        """Read this tick's command at time ``now`` (seconds).

        Returns
        -------
        reading : Reading
        messages : list of str
            One-time notes for the player (a key the graph cannot act on).
        """
        messages = []
        keys = frozenset(k for k in command.keys if k in KEYS)
        space = "space" in keys and "space" not in self._last_keys
        if space and not self.has_jump:
            space = False
            if "no-jump" not in self._warned:
                self._warned.add("no-jump")
                messages.append("this graph has no jump motion: Space is ignored")
        if keys != self._last_keys:
            self._changed_t = now
            self.pending = True
        self._last_keys = keys
        vx = vz = 0.0  # the held arrows' directions summed, in floats
        for k, deg in _ARROWS.items():
            if k in keys:
                h = command.camera_heading + math.radians(deg)
                vx += math.sin(h)
                vz += math.cos(h)
        steering = math.hypot(vx, vz) > 1e-9
        if steering:
            self.hold_heading = math.atan2(vx, vz)
        released = self.steering and not steering
        self.steering = steering
        self.running = "shift" in keys and self.has_run
        if "shift" in keys and not self.has_run and "no-run" not in self._warned:
            self._warned.add("no-run")
            messages.append("this graph has no run motion: Shift is ignored")
        click = None
        if command.click is not None:
            click = (float(command.click[0]), float(command.click[1]))
        arrows = bool(keys & _ARROWS.keys())
        pressed, held = self._read_actions(keys, messages)
        return Reading(space, arrows, steering, released, click, pressed, held), messages

    def _read_actions(self, keys: frozenset[str],
                      messages: list[str]) -> tuple[int | None, int | None]:
        """(pressed, held) action indices from the held action keys."""
        down = [ACTION_KEYS.index(k) for k in ACTION_KEYS if k in keys]
        pressed = None
        for i in down:
            if i in self._action_order:
                continue
            self._action_order.append(i)
            if i < self.num_actions:
                pressed = i
            elif f"no-action-{i}" not in self._warned:
                self._warned.add(f"no-action-{i}")
                messages.append(
                    f"this graph has {self.num_actions} action(s): key {i + 1} is ignored"
                    if self.num_actions else
                    f"this graph has no actions beyond walk, run and jump: key {i + 1} is "
                    "ignored")
        self._action_order = [i for i in self._action_order if i in down]
        usable = [i for i in self._action_order if i < self.num_actions]
        return pressed, (usable[-1] if usable else None)

    def take_click(self) -> None:
        """Count this tick's click as an input change for the steering search (once the
        mode has taken it: a click the room refuses changes nothing)."""
        self.pending = True

    def smooth(self, dt: float) -> None:
        """Move the wanted velocity toward :attr:`hold_heading` by ``dt`` seconds."""
        h = self.hold_heading
        goal = np.array([math.sin(h), math.cos(h)])
        self.wanted_v, self.wanted_dv = critical_spring(
            self.wanted_v, self.wanted_dv, goal, self.halflife_s, dt
        )

    def hold(self, heading: float) -> None:
        """Want ``heading`` (radians) from now on, as if the spring had settled there."""
        self.hold_heading = heading
        self.wanted_v = np.array([math.sin(heading), math.cos(heading)])
        self.wanted_dv = np.zeros(2)

    def settled(self, now: float) -> bool:
        """Whether an input change waits for a search and has been steady long enough."""
        return self.pending and now - self._changed_t >= self.settle_s

    def wanted_heading(self) -> float:
        """The smoothed wanted heading, radians (the held one while the spring is at rest
        at zero velocity)."""
        v = self.wanted_v
        if np.hypot(*v) < 1e-6:
            return self.hold_heading
        return math.atan2(v[0], v[1])
