"""What mgplay's screen says about the game: status lines, state badges, messages for the
player, the transition tint and the search time, from the game's state each frame.

Pure Python with injected times: no pygame, no OpenGL and no clock, so each rule is testable
on its own. :class:`game.play.app.GameApp` feeds it and hands the results to the HUD.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction

#: Seconds a message stays on screen.
MESSAGE_S = 5.0
#: Messages shown at once (the newest).
MAX_MESSAGES = 3
#: Time constant of the transition tint's fade in and out, seconds: transitions of a few
#: ticks show as a soft pulse instead of a flicker.
TINT_TAU_S = 0.15


def time_scale_text(scale: float) -> str:
    """A time scale as players read it: ``x1/8``, ``x1/2``, ``x2``."""
    f = Fraction(scale).limit_denominator(64)
    return f"x{f.numerator}" if f.denominator == 1 else f"x{f.numerator}/{f.denominator}"


def badges(paused: bool, help_open: bool, time_scale: float, follow: bool) -> list[str]:
    """The amber badges: every state in which the game does not simply play.

    Parameters
    ----------
    paused : bool
        Paused by P.
    help_open : bool
        The help overlay is open (the game waits under it).
    time_scale : float
        Simulated seconds per wall second.
    follow : bool
        The camera follows the character (False: free camera).
    """
    out = []
    if paused:
        out.append("PAUSED  (P resumes, . steps)")
    elif help_open:
        out.append("PAUSED while the help is open  (H or Esc closes it)")
    if time_scale != 1.0:
        kind = "SLOW" if time_scale < 1.0 else "FAST"
        out.append(f"{kind} TIME {time_scale_text(time_scale)}  ([ / ] change)")
    if not follow:
        out.append("FREE CAMERA  (F follows)")
    return out


@dataclass
class Messages:
    """Messages for the player, each shown for :data:`MESSAGE_S` seconds.

    A message repeated while on screen is shown once, its time restarted.
    """

    shown_s: float = MESSAGE_S
    limit: int = MAX_MESSAGES
    _items: list[tuple[float, str]] = field(default_factory=list)

    def add(self, text: str, now: float) -> None:
        """Show ``text`` from wall time ``now`` (seconds)."""
        self._items = [(t, m) for t, m in self._items if m != text]
        self._items.append((now, str(text)))

    def current(self, now: float) -> list[str]:
        """The messages on screen at ``now``, oldest first, at most :attr:`limit`."""
        self._items = [(t, m) for t, m in self._items if now - t < self.shown_s]
        return [m for _, m in self._items[-self.limit:]]


class TransitionTint:
    """How strongly the figure is tinted as blending, in [0, 1], eased over
    :data:`TINT_TAU_S`. A standing character is not tinted: its idle loop's transitions are
    not the player's doing, and tinting them made a still figure blink."""

    def __init__(self, tau_s: float = TINT_TAU_S) -> None:
        self.tau_s = tau_s
        self.value = 0.0

    def update(self, dt: float, in_transition: bool, standing: bool) -> float:
        """Advance ``dt`` seconds toward 1 while a transition plays (moving), else toward 0."""
        goal = 1.0 if in_transition and not standing else 0.0
        self.value += (goal - self.value) * (1.0 - math.exp(-max(dt, 0.0) / self.tau_s))
        return self.value


class SearchTimes:
    """The last graph search's time, so the HUD does not read "0.00 ms" on the ticks that
    search nothing (most of them)."""

    def __init__(self) -> None:
        self.last_ms: float | None = None
        self.last_at = 0.0

    def update(self, t: float, search_ms: float) -> None:
        """Note tick time ``t`` (seconds) and its search time in ms (0: none this tick)."""
        if search_ms > 0.0:
            self.last_ms, self.last_at = float(search_ms), float(t)

    def line(self, t: float) -> str:
        """``search 1.23 ms (0.4 s ago)``, or that there was none yet, at time ``t``."""
        if self.last_ms is None:
            return "search: none yet"
        return f"last search {self.last_ms:.2f} ms ({max(t - self.last_at, 0.0):.1f} s ago)"


def status_lines(frame_line: str, record: dict, search: str, follow: bool,
                 target_m: float | None, actions: Sequence[str]) -> list[str]:
    """The status panel's lines.

    Parameters
    ----------
    frame_line : str
        The frame rate line.
    record : dict
        The controller's log record (gait, speed, clip, frame, in_transition).
    search : str
        :meth:`SearchTimes.line`.
    follow : bool
        Whether the camera follows.
    target_m : float or None
        Distance to the click target, metres.
    actions : sequence of str
        The graph's actions: walk, run and jump (Shift, Space) when it has them, then
        those of the keys 1, 2, … (:attr:`Controller.key_actions`, after them).
    """
    lines = [
        frame_line,
        f"gait {record['gait']}   speed {record['speed']:.2f} m/s",
        f"clip {record['clip']} frame {record['frame']:.0f}"
        + ("   [transition]" if record["in_transition"] else ""),
        search,
        "camera follows" if follow else "camera free (F follows)",
    ]
    if target_m is not None:
        lines.append(f"target {target_m:.2f} m away")
    keyed = [a for a in actions if a not in ("walk", "run", "jump")]
    moves = [a for a in actions if a in ("walk", "run", "jump")]
    lines.append(f"actions: {', '.join(moves) or 'none'}   H: help")
    if keyed:
        lines.append("keys: " + "  ".join(f"{i + 1} {a}" for i, a in enumerate(keyed)))
    return lines


def action_bindings(key_actions: Sequence[str]) -> list[tuple[str, str]]:
    """The help's "Actions" entries for the graph's action keys: ("1", "sneak (hold; tap
    plays it once)"), …"""
    return [(str(i + 1), f"{name} (hold it; a tap plays it once)")
            for i, name in enumerate(key_actions)]
