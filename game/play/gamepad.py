"""A gamepad for mgplay: the left stick steers in any direction, its tilt picks walk or run,
the south button (A, cross) jumps and the right stick orbits the camera.

The controller reads keys (:data:`motiongraph.runtime.controller.KEYS`) and a steering frame
(``Command.camera_heading``: Up walks toward it). A stick tilted by angle ``a`` from screen-up
is therefore "Up held" in a frame turned ``a`` from the camera's: every direction, not the
eight of the arrow keys, and a script recorded with ``--save-script`` replays it exactly
(the frame is recorded as camera heading events while steering). The camera part of the
frame is latched when the stick leaves its dead zone, as the arrow keys latch theirs, so
the follow camera swinging behind the character does not make the heading chase itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from game.events import GamepadAxisEvent, GamepadButtonEvent


@dataclass(frozen=True)
class GamepadParams:
    """Stick response, built once.

    Attributes
    ----------
    dead_zone : float
        Stick tilt (0..1) below which a stick counts as centred.
    run_tilt : float
        Left-stick tilt from which the character runs (Shift); below it, it walks.
    orbit_deg_s : float
        Camera orbit rate at full right-stick tilt, degrees per second (x: yaw, y: pitch).
    jump_button, run_button : str
        Button names (:data:`game.events.PAD_BUTTONS`) that press Space and hold Shift.
    """

    dead_zone: float = 0.2
    run_tilt: float = 0.85
    orbit_deg_s: float = 150.0
    jump_button: str = "a"
    run_button: str = "right_shoulder"

    def __post_init__(self) -> None:
        if not 0.0 <= self.dead_zone < self.run_tilt <= 1.0:
            raise ValueError("need 0 <= dead_zone < run_tilt <= 1, got "
                             f"{self.dead_zone}, {self.run_tilt}")


class Gamepad:
    """The state of the pads' sticks and buttons (all pads act as one).

    Parameters
    ----------
    params : GamepadParams, optional
    """

    def __init__(self, params: GamepadParams | None = None) -> None:
        self.params = params if params is not None else GamepadParams()
        self.axes: dict[str, float] = {}
        self.buttons: set[str] = set()
        #: buttons pressed since the last :meth:`take_presses`, even if let go since
        self._pressed: set[str] = set()

    def handle(self, ev: GamepadAxisEvent | GamepadButtonEvent) -> None:
        """Update from one gamepad event."""
        if isinstance(ev, GamepadAxisEvent):
            self.axes[ev.axis] = ev.value
        elif ev.down:
            self.buttons.add(ev.button)
            self._pressed.add(ev.button)
        else:
            self.buttons.discard(ev.button)

    def take_presses(self) -> set[str]:
        """Buttons pressed since the last call (a press shorter than a tick still counts)."""
        pressed, self._pressed = self._pressed, set()
        return pressed

    def _stick(self, side: str) -> tuple[float, float]:
        """(x, y) of a stick, y positive down, with the dead zone removed and rescaled so
        that tilt runs 0..1 from the edge of the dead zone (no jump at its edge)."""
        x = self.axes.get(f"{side}_x", 0.0)
        y = self.axes.get(f"{side}_y", 0.0)
        tilt = math.hypot(x, y)
        dz = self.params.dead_zone
        if tilt <= dz:
            return 0.0, 0.0
        scale = min(1.0, (tilt - dz) / (1.0 - dz)) / tilt
        return x * scale, y * scale

    def steering(self) -> tuple[float, float] | None:
        """The left stick's direction and tilt, or None when it is centred.

        Returns
        -------
        (angle, tilt) or None
            ``angle``: radians from screen-up, positive to screen-left (the heading
            convention: screen-left is the camera heading + pi/2); ``tilt`` in (0, 1].
        """
        x, y = self._stick("left")
        if x == 0.0 and y == 0.0:
            return None
        return math.atan2(-x, -y), min(1.0, math.hypot(x, y))

    def game_keys(self) -> frozenset[str]:
        """The controller keys the pad holds now: Up while the left stick is tilted, Shift
        from :attr:`GamepadParams.run_tilt` or while the run button is held."""
        keys = set()
        steer = self.steering()
        if steer is not None:
            keys.add("up")
            if steer[1] >= self.params.run_tilt:
                keys.add("shift")
        if self.params.run_button in self.buttons:
            keys.add("shift")
        return frozenset(keys)

    def orbit_pixels(self, dt: float, radians_per_pixel: float) -> tuple[float, float] | None:
        """The right stick's camera orbit over ``dt`` seconds, as the mouse drag in pixels
        that :meth:`game.render.camera.FollowCamera.orbit` takes, or None when centred."""
        x, y = self._stick("right")
        if x == 0.0 and y == 0.0:
            return None
        step = math.radians(self.params.orbit_deg_s) * dt / radians_per_pixel
        return x * step, y * step

    def held_names(self) -> list[str]:
        """Short names of what the pad holds, for the HUD's held-key indicator."""
        out = []
        steer = self.steering()
        if steer is not None:
            deg = math.degrees(steer[0])
            out.append(f"stick {deg:+.0f}° {steer[1]:.0%}")
        if self._stick("right") != (0.0, 0.0):
            out.append("camera stick")
        out.extend(f"pad {b.upper() if len(b) == 1 else b}" for b in sorted(self.buttons))
        return out
