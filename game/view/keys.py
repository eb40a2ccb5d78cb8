"""mgview's keys: the help text, key-to-action bindings and held-key repeat."""

from __future__ import annotations

from collections.abc import Sequence

#: Seconds a key is held before Left/Right repeat, and the repeat interval.
REPEAT_DELAY, REPEAT_INTERVAL = 0.4, 1.0 / 30.0

#: Rows of the help overlay: (keys, what they do).
HELP = [
    ("Space", "play / pause"),
    ("Home / End", "stop and rewind / last frame"),
    ("Left / Right", "step one frame (hold to repeat)"),
    ("[ / ]", "slower / faster"),
    ("L", "loop on / off"),
    ("Left click, drag", "scrub on the time slider"),
    ("O", "side by side / overlaid"),
    ("PageDown, N / PageUp, B", "next / previous clip of a graph"),
    ("T / Shift+T", "next / previous transition from this clip"),
    ("C, Backspace", "back from a transition to its clip"),
    ("Right drag", "orbit the camera"),
    ("Middle drag", "pan"),
    ("Wheel", "zoom"),
    ("F", "camera follow / free"),
    ("S", "save this frame as an image"),
    ("Tab", "toggle the HUD"),
    ("H", "this help"),
    ("Esc", "quit"),
]

#: Key name (game.window.KEY_NAMES) to viewer action.
KEY_ACTIONS = {
    "space": "play", "home": "rewind", "end": "end", "left": "back", "right": "forward",
    "[": "slower", "]": "faster", "l": "loop", "o": "overlay",
    "pagedown": "next_clip", "n": "next_clip", "pageup": "prev_clip", "b": "prev_clip",
    "t": "next_transition", "c": "clip_view", "backspace": "clip_view",
    "f": "follow", "s": "shot", "tab": "hud", "h": "help", "escape": "quit",
}


def key_action(key: str, shift: bool = False) -> str | None:
    """The viewer action of a key press, or None.

    Examples
    --------
    >>> key_action("t"), key_action("t", shift=True), key_action("x")
    ('next_transition', 'prev_transition', None)
    """
    action = KEY_ACTIONS.get(key)
    if action == "next_transition" and shift:
        return "prev_transition"
    return action


class KeyRepeat:
    """Repeat held keys after a delay (SDL's own repeat is off in pygame).

    Parameters
    ----------
    keys : iterable of str
        Keys that repeat.
    delay, interval : float
        Seconds before the first repeat and between repeats.
    """

    def __init__(self, keys: Sequence[str], delay: float = REPEAT_DELAY,
                 interval: float = REPEAT_INTERVAL) -> None:
        self.keys = frozenset(keys)
        self.delay, self.interval = delay, interval
        self._next: dict[str, float] = {}

    def press(self, key: str, now: float) -> None:
        """``key`` went down at ``now`` seconds."""
        if key in self.keys:
            self._next[key] = now + self.delay

    def release(self, key: str) -> None:
        """``key`` went up."""
        self._next.pop(key, None)

    def due(self, now: float) -> list[str]:
        """Keys to repeat at ``now``, one entry per repeat owed (at most 5 each)."""
        out = []
        for key, t in self._next.items():
            n = 0
            while t <= now and n < 5:
                out.append(key)
                t += self.interval
                n += 1
            if t <= now:
                t = now + self.interval  # fell behind: do not spiral
            self._next[key] = t
        return out
