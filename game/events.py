"""Input events of the game windows: small dataclasses with key names from one namespace.

:class:`game.window.Window` turns pygame's events into these with :class:`EventTranslator`
(used by the window alone: it reads the window size on a resize and opens pads as they
connect), so the rest of the game never sees a pygame constant. Keys are named by :data:`KEY_NAMES`;
gamepads are read through SDL's joystick events (``JOYAXISMOTION``, ``JOYBUTTONDOWN``/``UP``)
and, where SDL knows the pad as a game controller, its controller events
(``CONTROLLERAXISMOTION``, ``CONTROLLERBUTTONDOWN``/``UP``), both normalised to
:class:`GamepadAxisEvent` and :class:`GamepadButtonEvent` in one layout
(:data:`PAD_AXES`, :data:`PAD_BUTTONS`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class KeyEvent:
    """A key went down or up. ``key`` is a name from :data:`KEY_NAMES`."""

    key: str
    down: bool


@dataclass(frozen=True)
class MouseButtonEvent:
    """A mouse button went down or up at ``pos`` (pixels, origin top-left).

    ``button`` is ``'left'``, ``'middle'`` or ``'right'``.
    """

    button: str
    down: bool
    pos: tuple[int, int]


@dataclass(frozen=True)
class MouseMotionEvent:
    """The mouse moved to ``pos`` by ``rel`` pixels (y down) with ``buttons`` held."""

    pos: tuple[int, int]
    rel: tuple[int, int]
    buttons: frozenset[str]


@dataclass(frozen=True)
class WheelEvent:
    """Mouse wheel turned by ``steps`` notches; positive is away from the user (zoom in)."""

    steps: float


@dataclass(frozen=True)
class ResizeEvent:
    """The drawable area is now ``size`` = (width, height) pixels."""

    size: tuple[int, int]


@dataclass(frozen=True)
class QuitEvent:
    """The user closed the window."""


@dataclass(frozen=True)
class FileDropEvent:
    """A file was dropped on the window."""

    path: str


@dataclass(frozen=True)
class GamepadAxisEvent:
    """A gamepad axis moved to ``value`` in [-1, 1].

    ``axis`` is a name from :data:`PAD_AXES`: ``'left_x'``, ``'left_y'``, ``'right_x'``,
    ``'right_y'`` (x positive right, y positive *down*, as SDL reports sticks),
    ``'trigger_left'`` or ``'trigger_right'``. ``pad`` is SDL's instance id.
    """

    axis: str
    value: float
    pad: int = 0


@dataclass(frozen=True)
class GamepadButtonEvent:
    """A gamepad button went down or up; ``button`` is a name from :data:`PAD_BUTTONS`."""

    button: str
    down: bool
    pad: int = 0


InputEvent = (KeyEvent | MouseButtonEvent | MouseMotionEvent | WheelEvent | ResizeEvent
              | QuitEvent | FileDropEvent | GamepadAxisEvent | GamepadButtonEvent)

#: Every key name :class:`KeyEvent` can carry. Left and right modifiers share one name.
KEY_NAMES: tuple[str, ...] = (
    "up", "down", "left", "right", "shift", "ctrl", "alt", "space", "return", "escape",
    "tab", "backspace", "delete", "insert", "home", "end", "pageup", "pagedown",
    "period", "comma", "slash", "minus", "equals", "plus", "[", "]",
    *(chr(c) for c in range(ord("a"), ord("z") + 1)),
    *(str(d) for d in range(10)),
    *(f"f{i}" for i in range(1, 13)),
)

#: Gamepad axis names, indexed by SDL's game-controller axis number.
PAD_AXES: tuple[str, ...] = ("left_x", "left_y", "right_x", "right_y", "trigger_left",
                             "trigger_right")
#: Gamepad button names, indexed by SDL's game-controller button number (Xbox labels; on a
#: PlayStation pad ``a`` is the cross, ``b`` the circle).
PAD_BUTTONS: tuple[str, ...] = ("a", "b", "x", "y", "back", "guide", "start", "left_stick",
                                "right_stick", "left_shoulder", "right_shoulder", "dpad_up",
                                "dpad_down", "dpad_left", "dpad_right")
#: Raw joystick axis number -> axis name: the layout Linux's evdev drivers give Xbox and
#: PlayStation pads (xpad, hid-sony: left stick 0/1, left trigger 2, right stick 3/4, right
#: trigger 5). Pads SDL recognises send controller events instead, in :data:`PAD_AXES` order.
JOY_AXES: dict[int, str] = {0: "left_x", 1: "left_y", 2: "trigger_left", 3: "right_x",
                            4: "right_y", 5: "trigger_right"}
#: Raw joystick button number -> button name (the same drivers' order).
JOY_BUTTONS: dict[int, str] = {0: "a", 1: "b", 2: "x", 3: "y", 4: "left_shoulder",
                               5: "right_shoulder", 6: "back", 7: "start", 8: "guide",
                               9: "left_stick", 10: "right_stick"}

_MOUSE_BUTTONS = {1: "left", 2: "middle", 3: "right"}


def key_table(pg: Any) -> dict[int, str]:
    """pygame key code -> name in :data:`KEY_NAMES`."""
    table = {
        pg.K_UP: "up", pg.K_DOWN: "down", pg.K_LEFT: "left", pg.K_RIGHT: "right",
        pg.K_LSHIFT: "shift", pg.K_RSHIFT: "shift", pg.K_LCTRL: "ctrl", pg.K_RCTRL: "ctrl",
        pg.K_LALT: "alt", pg.K_RALT: "alt", pg.K_SPACE: "space", pg.K_RETURN: "return",
        pg.K_KP_ENTER: "return", pg.K_ESCAPE: "escape", pg.K_TAB: "tab",
        pg.K_BACKSPACE: "backspace", pg.K_DELETE: "delete", pg.K_INSERT: "insert",
        pg.K_HOME: "home", pg.K_END: "end", pg.K_PAGEUP: "pageup", pg.K_PAGEDOWN: "pagedown",
        pg.K_PERIOD: "period", pg.K_KP_PERIOD: "period", pg.K_COMMA: "comma",
        pg.K_SLASH: "slash", pg.K_MINUS: "minus", pg.K_KP_MINUS: "minus",
        pg.K_EQUALS: "equals", pg.K_PLUS: "plus", pg.K_KP_PLUS: "plus",
        pg.K_LEFTBRACKET: "[", pg.K_RIGHTBRACKET: "]",
    }
    for c in range(ord("a"), ord("z") + 1):
        table[getattr(pg, f"K_{chr(c)}")] = chr(c)
    for d in range(10):
        table[getattr(pg, f"K_{d}")] = str(d)
        table[getattr(pg, f"K_KP{d}")] = str(d)
    for i in range(1, 13):
        table[getattr(pg, f"K_F{i}")] = f"f{i}"
    return table


class EventTranslator:
    """Turns pygame events into :data:`InputEvent` values and tracks the keys held.

    Parameters
    ----------
    pg : module
        The ``pygame`` module (display started).

    Notes
    -----
    A pad that SDL knows as a game controller sends both joystick and controller events for
    each change; only the controller ones are used for such a pad (SDL's instance ids of the
    controllers opened are in :attr:`controllers`).
    """

    def __init__(self, pg: Any) -> None:
        self._pg = pg
        self._keys = key_table(pg)
        #: key names held now (cleared when the window loses focus)
        self.held: set[str] = set()
        #: SDL instance ids of pads that send controller events
        self.controllers: set[int] = set()
        self._size: tuple[int, int] = (0, 0)
        self._controller_types = {
            getattr(pg, n) for n in ("CONTROLLERAXISMOTION", "CONTROLLERBUTTONDOWN",
                                     "CONTROLLERBUTTONUP") if hasattr(pg, n)}

    @property
    def size(self) -> tuple[int, int]:
        """The drawable size last seen, pixels."""
        return self._size

    def set_size(self, size: tuple[int, int]) -> None:
        """The drawable size now, pixels (a :class:`ResizeEvent` is made when it changes)."""
        self._size = size

    def translate(self, e: Any) -> list[InputEvent]:
        """The input events for one pygame event (none for events the game ignores)."""
        pg = self._pg
        t = e.type
        if t == pg.QUIT:
            return [QuitEvent()]
        if t in (pg.KEYDOWN, pg.KEYUP):
            name = self._keys.get(e.key)
            if name is None:
                return []
            down = t == pg.KEYDOWN
            (self.held.add if down else self.held.discard)(name)
            return [KeyEvent(name, down)]
        if t in (pg.MOUSEBUTTONDOWN, pg.MOUSEBUTTONUP):
            button = _MOUSE_BUTTONS.get(e.button)  # 4/5 are legacy wheel events
            if button is None:
                return []
            return [MouseButtonEvent(button, t == pg.MOUSEBUTTONDOWN,
                                     (int(e.pos[0]), int(e.pos[1])))]
        if t == pg.MOUSEMOTION:
            held = frozenset(name for i, name in enumerate(("left", "middle", "right"))
                             if e.buttons[i])
            return [MouseMotionEvent((int(e.pos[0]), int(e.pos[1])),
                                     (int(e.rel[0]), int(e.rel[1])), held)]
        if t == pg.MOUSEWHEEL:
            steps = float(getattr(e, "precise_y", e.y))
            if getattr(e, "flipped", False):
                steps = -steps
            return [WheelEvent(steps)] if steps else []
        if t in (pg.VIDEORESIZE, pg.WINDOWRESIZED, pg.WINDOWSIZECHANGED):
            size = tuple(int(v) for v in pg.display.get_window_size())
            if size != self._size and size[0] > 0 and size[1] > 0:
                self._size = size
                return [ResizeEvent(size)]
            return []
        if t == pg.WINDOWFOCUSLOST:
            out: list[InputEvent] = [KeyEvent(name, False) for name in sorted(self.held)]
            self.held.clear()
            return out
        if t == pg.DROPFILE:
            return [FileDropEvent(str(e.file))]
        return self._pad(e)

    def _pad(self, e: Any) -> list[InputEvent]:
        """Joystick and game-controller events; device arrival opens the pad."""
        pg = self._pg
        t = e.type
        pad = int(getattr(e, "instance_id", getattr(e, "joy", 0)))
        if t in self._controller_types:
            if t == pg.CONTROLLERAXISMOTION:
                if not 0 <= e.axis < len(PAD_AXES):
                    return []
                # SDL's controller axes are int16; triggers run 0..32767
                return [GamepadAxisEvent(PAD_AXES[e.axis], _unit(e.value / 32767.0), pad)]
            if not 0 <= e.button < len(PAD_BUTTONS):
                return []
            return [GamepadButtonEvent(PAD_BUTTONS[e.button],
                                       t == pg.CONTROLLERBUTTONDOWN, pad)]
        if t == pg.JOYAXISMOTION and pad not in self.controllers:
            name = JOY_AXES.get(int(e.axis))
            return [GamepadAxisEvent(name, _unit(float(e.value)), pad)] if name else []
        if t in (pg.JOYBUTTONDOWN, pg.JOYBUTTONUP) and pad not in self.controllers:
            name = JOY_BUTTONS.get(int(e.button))
            return [GamepadButtonEvent(name, t == pg.JOYBUTTONDOWN, pad)] if name else []
        if t == getattr(pg, "JOYDEVICEADDED", None):
            self._open_pad(int(e.device_index))
        return []

    def _open_pad(self, index: int) -> None:
        """Open a newly connected pad so that SDL sends its events (kept open for good)."""
        pg = self._pg
        try:
            from pygame._sdl2 import controller

            controller.init()
            if controller.is_controller(index):
                pad = controller.Controller(index)
                self.controllers.add(int(pad.as_joystick().get_instance_id()))
                self._open = [*getattr(self, "_open", []), pad]
                return
        except (ImportError, pg.error):
            pass
        try:
            self._open = [*getattr(self, "_open", []), pg.joystick.Joystick(index)]
        except pg.error:
            pass


def _unit(v: float) -> float:
    """``v`` clipped to [-1, 1]."""
    return max(-1.0, min(1.0, float(v)))
