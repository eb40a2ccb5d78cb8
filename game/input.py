"""Input handling for mgplay in one place: window events to game keys, clicks and camera moves.

The keys the character obeys are the controller's :data:`~motiongraph.runtime.controller.KEYS`
(the same names a script uses); other keys are one-shot :data:`ACTIONS` of the game.
"""

from __future__ import annotations

from collections.abc import Iterable

from game.events import (
    GamepadAxisEvent,
    GamepadButtonEvent,
    InputEvent,
    KeyEvent,
    MouseButtonEvent,
    MouseMotionEvent,
    QuitEvent,
    WheelEvent,
)
from game.play.gamepad import Gamepad
from motiongraph.runtime.controller import ACTION_KEYS, KEYS

#: One-shot actions by key. ``back`` closes the help if it is open, else quits.
ACTIONS = {
    "escape": "back",
    "p": "pause",
    "period": "step",
    "[": "slower",
    "]": "faster",
    "r": "reset",
    "h": "help",
    "tab": "hud",
    "f": "follow",
    "f11": "fullscreen",
    "f12": "screenshot",
}
#: One-shot actions by gamepad button (:data:`game.events.PAD_BUTTONS`).
PAD_ACTIONS = {
    "start": "pause",
    "back": "help",
    "y": "reset",
}
#: The game keys that steer; the steering frame is latched while the set held stays the same.
ARROW_KEYS = frozenset({"up", "down", "left", "right"})
#: Game keys whose press counts even if let go before the next tick (a tap shorter than a
#: frame): Space and the action keys 1-9.
ONE_SHOT_KEYS = frozenset({"space", *ACTION_KEYS})
#: A press shorter than this many pixels of travel is a click, not a drag.
CLICK_SLOP_PX = 4


class InputState:
    """What the player is holding and has just done."""

    def __init__(self) -> None:
        self.held: set[str] = set()
        #: one-shot keys pressed since the last tick, held for that tick even if let go
        self.tapped: set[str] = set()
        self.pending_click: tuple[int, int] | None = None
        self._press: tuple[int, int] | None = None
        self._moves: list[tuple[str, tuple[float, ...]]] = []
        #: the gamepads' sticks and buttons
        self.pad = Gamepad()

    def handle(self, ev: InputEvent, window_size: tuple[int, int]) -> str | None:
        """Update from one window event; return a one-shot action name, if any."""
        if isinstance(ev, QuitEvent):
            return "quit"
        if isinstance(ev, KeyEvent):
            if ev.key in KEYS:
                (self.held.add if ev.down else self.held.discard)(ev.key)
                if ev.down and ev.key in ONE_SHOT_KEYS:
                    self.tapped.add(ev.key)
                return None
            if ev.down:
                return ACTIONS.get(ev.key)
            return None
        if isinstance(ev, MouseButtonEvent) and ev.button == "left":
            if ev.down:
                self._press = ev.pos
            elif self._press is not None:
                dx = ev.pos[0] - self._press[0]
                dy = ev.pos[1] - self._press[1]
                if dx * dx + dy * dy <= CLICK_SLOP_PX**2:
                    self.pending_click = ev.pos
                self._press = None
            return None
        if isinstance(ev, MouseMotionEvent):
            if "right" in ev.buttons:
                self._moves.append(("orbit", (float(ev.rel[0]), float(ev.rel[1]))))
            elif "middle" in ev.buttons:
                self._moves.append(("pan", (float(ev.rel[0]), float(ev.rel[1]))))
            return None
        if isinstance(ev, WheelEvent):
            self._moves.append(("zoom", (float(ev.steps),)))
            return None
        if isinstance(ev, GamepadAxisEvent | GamepadButtonEvent):
            self.pad.handle(ev)
            if isinstance(ev, GamepadButtonEvent) and ev.down:
                if ev.button == self.pad.params.jump_button:
                    self.tapped.add("space")
                return PAD_ACTIONS.get(ev.button)
        return None

    def camera_moves(self) -> list[tuple[str, tuple[float, ...]]]:
        """Camera method calls gathered since the last call: (name, args)."""
        moves, self._moves = self._moves, []
        return moves

    def game_keys(self) -> frozenset[str]:
        """The keys the controller reads this tick (:data:`motiongraph.runtime.controller.KEYS`):
        those held, and the :data:`ONE_SHOT_KEYS` pressed since the last call even if let go
        since (a press and release between two ticks would otherwise never be seen). Call it
        once per tick."""
        keys = frozenset(self.held.union(self.tapped).intersection(KEYS))
        self.tapped.clear()
        return keys

    def held_names(self) -> list[str]:
        """What the player holds, for the HUD's held-key indicator: the keys
        (:func:`key_caps`), then the gamepad's sticks and buttons."""
        return key_caps(self.held) + self.pad.held_names()


def key_caps(keys: Iterable[str]) -> list[str]:
    """Key names as the held-key indicator shows them: capitalised, modifiers first, then
    the arrows in a fixed order, then the rest alphabetically."""
    order = {k: i for i, k in enumerate(("ctrl", "alt", "shift", "up", "down", "left",
                                         "right", "space"))}
    return [k.capitalize() for k in sorted(keys, key=lambda k: (order.get(k, 99), k))]
