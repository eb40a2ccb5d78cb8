"""Third-person follow camera: critically damped springs, orbit, zoom, pan, picking.

Pure numpy: no OpenGL, no pygame and no wall clock, so every behaviour is unit-testable with an
injected ``dt``. Matrices follow the OpenGL column-vector convention (``clip = P @ V @ [x, 1]``);
upload them to GL transposed (row-major numpy -> column-major GL) or with ``transpose=True``.

Angles
------
``yaw`` uses the project's heading convention (:mod:`motiongraph.core.conventions`): it is the
heading of the direction the camera *looks*, projected onto the floor. Yaw 0 looks towards +Z,
yaw pi/2 towards +X. A camera behind a character with heading h therefore has yaw h, and
"Up = away from the camera" means "walk towards heading ``camera.yaw``".

``pitch`` is how far the camera looks *down* below the horizon (radians, positive = down).

Looking towards +Z with Y up, screen-right is world -X (the character's right when it faces +Z,
since +X is its left). Hence dragging the mouse right (``orbit(dx > 0, 0)``) turns the view to
the right, which *decreases* yaw.

Pixels
------
Pixel coordinates are continuous with the origin at the top-left corner of the window and y
down, like mouse coordinates: pixel (i, j) covers [i, i + 1) x [j, j + 1), so the exact centre
of a 1280 x 720 view is (640.0, 360.0).

Panning
-------
Middle-drag panning moves the focus point in the camera's ground plane and switches the camera
to *free* mode, so the view stays where the user put it instead of springing back to the
character. ``toggle_follow()`` (or ``follow = True``) returns to following; the focus then
glides back to the character with the follow spring.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from game.render.lens import Lens
from motiongraph.core.spring import critical_spring

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class CameraParams:
    """Camera tuning, built once.

    Attributes
    ----------
    fov_y_deg : float
        Vertical field of view, degrees.
    near, far : float
        Clip planes, metres.
    focus_height : float
        Height above the floor the camera aims at while following, metres. Fixed rather than
        taken from the root height so that the bob of a walk cycle does not shake the view.
    distance : float
        Initial distance from the focus, metres.
    min_distance, max_distance : float
        Zoom limits, metres.
    pitch_deg : float
        Initial downward pitch, degrees.
    min_pitch_deg, max_pitch_deg : float
        Orbit limits on the pitch, degrees (keep the eye above the floor).
    follow_halflife : float
        Halflife of the focus spring, seconds (>= 0; 0 follows rigidly).
    yaw_halflife : float
        Halflife of the automatic swing behind the character, seconds.
    zoom_halflife : float
        Halflife of the distance spring (zoom smoothing), seconds.
    orbit_speed : float
        Radians per pixel of right-drag.
    pan_speed : float
        Metres of pan per pixel of middle-drag, per metre of camera distance (so a drag moves
        the floor under the cursor at about the same speed whatever the zoom).
    zoom_step : float
        Distance factor per wheel step (> 1).
    manual_yaw_hold : float
        Seconds after an orbit during which the camera does not swing back behind the
        character, so a user's orbit is not immediately undone.
    """

    fov_y_deg: float = 50.0
    near: float = 0.05
    far: float = 500.0
    focus_height: float = 1.0
    distance: float = 5.0
    min_distance: float = 1.0
    max_distance: float = 60.0
    pitch_deg: float = 17.0
    min_pitch_deg: float = 2.0
    max_pitch_deg: float = 85.0
    follow_halflife: float = 0.25
    yaw_halflife: float = 0.9
    zoom_halflife: float = 0.08
    orbit_speed: float = 0.006
    pan_speed: float = 0.0015
    zoom_step: float = 1.15
    manual_yaw_hold: float = 2.5

    def __post_init__(self) -> None:
        if not 1.0 < self.fov_y_deg < 179.0:
            raise ValueError(f"fov_y_deg must be in (1, 179), got {self.fov_y_deg}")
        if not 0.0 < self.near < self.far:
            raise ValueError(f"need 0 < near < far, got near={self.near}, far={self.far}")
        if not 0.0 < self.min_distance <= self.distance <= self.max_distance:
            raise ValueError("need 0 < min_distance <= distance <= max_distance, got "
                             f"{self.min_distance}, {self.distance}, {self.max_distance}")
        for name in ("follow_halflife", "yaw_halflife", "zoom_halflife"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0 seconds, got {getattr(self, name)}")
        if self.zoom_step <= 1.0:
            raise ValueError(f"zoom_step must be > 1, got {self.zoom_step}")


def _wrap_angle(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


class FollowCamera(Lens):
    """A third-person camera that follows a character on the floor.

    State: yaw, pitch, distance and the focus point (the point the camera looks at). The eye
    sits at ``focus - distance * forward``. Its matrices, projection and floor picking come
    from :class:`~game.render.lens.Lens`.

    Parameters
    ----------
    params : CameraParams or None
        Tuning; defaults to :class:`CameraParams()`.

    Examples
    --------
    >>> cam = FollowCamera()
    >>> cam.snap(np.zeros(3), heading=0.0)   # behind a character facing +Z
    >>> round(cam.yaw, 6), bool(cam.position[2] < 0)
    (0.0, True)
    """

    def __init__(self, params: CameraParams | None = None) -> None:
        self.params = params if params is not None else CameraParams()
        p = self.params
        self._yaw = 0.0
        self._yaw_vel = 0.0
        self._pitch = math.radians(p.pitch_deg)
        self._distance = p.distance
        self._distance_goal = p.distance
        self._distance_vel = 0.0
        self._focus = np.array([0.0, p.focus_height, 0.0])
        self._focus_vel = np.zeros(3)
        self._follow = True
        self._manual_hold = 0.0

    # ----------------------------------------------------------------- state
    @property
    def yaw(self) -> float:
        """Heading of the view direction on the floor, radians in [-pi, pi); 0 looks at +Z."""
        return _wrap_angle(self._yaw)

    @property
    def pitch(self) -> float:
        """Downward pitch of the view, radians (positive looks down)."""
        return self._pitch

    @property
    def distance(self) -> float:
        """Current eye-to-focus distance, metres (springs towards the zoom goal)."""
        return self._distance

    @property
    def distance_goal(self) -> float:
        """Distance the zoom spring is heading to, metres."""
        return self._distance_goal

    @property
    def focus(self) -> np.ndarray:
        """(3,) point the camera looks at, metres (a copy)."""
        return self._focus.copy()

    @property
    def follow(self) -> bool:
        """True while the focus follows the character; False in free mode."""
        return self._follow

    @follow.setter
    def follow(self, value: bool) -> None:
        self._follow = bool(value)

    @property
    def forward(self) -> np.ndarray:
        """(3,) unit view direction."""
        cp = math.cos(self._pitch)
        return np.array([math.sin(self._yaw) * cp, -math.sin(self._pitch),
                         math.cos(self._yaw) * cp])

    @property
    def position(self) -> np.ndarray:
        """(3,) eye position, metres."""
        return self._focus - self._distance * self.forward

    # ----------------------------------------------------------------- control
    def snap(self, target_position: np.ndarray, heading: float | None = None) -> None:
        """Jump to the follow pose of a target, with no spring motion.

        Parameters
        ----------
        target_position : (3,) float
            Character root, metres (only x and z are used).
        heading : float or None
            Character heading, radians; when given the camera goes behind it.
        """
        t = np.asarray(target_position, dtype=np.float64)
        self._focus = np.array([t[0], self.params.focus_height, t[2]])
        self._focus_vel = np.zeros(3)
        if heading is not None:
            self._yaw = float(heading)
        self._yaw_vel = 0.0
        self._distance = self._distance_goal
        self._distance_vel = 0.0

    def reset(self, target_position: np.ndarray, heading: float | None = None) -> None:
        """Back to the initial framing: follow mode, default pitch and distance, snapped.

        Parameters
        ----------
        target_position : (3,) float
            Character root, metres.
        heading : float or None
            Character heading, radians; the camera goes behind it when given.
        """
        p = self.params
        self._follow = True
        self._pitch = math.radians(p.pitch_deg)
        self._distance_goal = p.distance
        self._manual_hold = 0.0
        self.snap(target_position, heading)

    def toggle_follow(self) -> bool:
        """Switch between follow and free mode; returns True if now following."""
        self._follow = not self._follow
        log.debug("camera follow=%s", self._follow)
        return self._follow

    def orbit(self, dx_pixels: float, dy_pixels: float) -> None:
        """Orbit about the focus by a mouse drag (right button).

        Dragging right turns the view right (yaw decreases); dragging down tilts the view down
        (pitch increases). Suspends the automatic swing behind the character for
        ``params.manual_yaw_hold`` seconds.

        Parameters
        ----------
        dx_pixels, dy_pixels : float
            Mouse motion, pixels (y down).
        """
        p = self.params
        self._yaw -= dx_pixels * p.orbit_speed
        self._yaw_vel = 0.0
        self._pitch = float(np.clip(self._pitch + dy_pixels * p.orbit_speed,
                                    math.radians(p.min_pitch_deg), math.radians(p.max_pitch_deg)))
        self._manual_hold = p.manual_yaw_hold

    def zoom(self, wheel_steps: float) -> None:
        """Zoom by mouse-wheel steps: positive (wheel away from the user) moves closer.

        Sets the distance goal to ``goal * zoom_step ** -wheel_steps`` within the limits; the
        distance reaches it through a short spring in :meth:`update`.
        """
        p = self.params
        self._distance_goal = float(np.clip(self._distance_goal * p.zoom_step ** (-wheel_steps),
                                            p.min_distance, p.max_distance))

    def pan(self, dx_pixels: float, dy_pixels: float) -> None:
        """Pan the focus in the camera's ground plane (middle-drag) and enter free mode.

        "Grab the floor" feel: dragging right slides the world right (the focus moves
        screen-left), dragging down pulls the floor towards the viewer (the focus moves away).

        Parameters
        ----------
        dx_pixels, dy_pixels : float
            Mouse motion, pixels (y down).
        """
        scale = self.params.pan_speed * self._distance
        yaw = self._yaw
        ahead = np.array([math.sin(yaw), 0.0, math.cos(yaw)])
        right = np.array([-math.cos(yaw), 0.0, math.sin(yaw)])  # ahead x up
        self._focus = self._focus + scale * (-dx_pixels * right + dy_pixels * ahead)
        self._focus_vel = np.zeros(3)
        self._follow = False

    def update(
        self, dt: float, target_position: np.ndarray, target_heading: float | None = None
    ) -> None:
        """Advance the springs by ``dt`` seconds.

        Parameters
        ----------
        dt : float
            Time step, seconds (>= 0). Injected: the camera never reads a clock.
        target_position : (3,) float
            Character root, metres. Followed in follow mode (x and z; the focus height is
            ``params.focus_height``); ignored in free mode.
        target_heading : float or None
            Character heading, radians. When given, in follow mode and not within the hold
            after an orbit, the camera swings behind the character. None leaves yaw alone.
        """
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt must be a finite number >= 0, got {dt}")
        p = self.params
        self._manual_hold = max(0.0, self._manual_hold - dt)
        if self._follow:
            t = np.asarray(target_position, dtype=np.float64)
            goal = np.array([t[0], p.focus_height, t[2]])
            self._focus, self._focus_vel = critical_spring(
                self._focus, self._focus_vel, goal, p.follow_halflife, dt)
            if target_heading is not None and self._manual_hold <= 0.0:
                # Unwrap the goal next to the current yaw so the camera takes the short way.
                goal_yaw = self._yaw + _wrap_angle(float(target_heading) - self._yaw)
                y, v = critical_spring(self._yaw, self._yaw_vel, goal_yaw, p.yaw_halflife, dt)
                self._yaw, self._yaw_vel = float(y), float(v)
        else:
            self._focus_vel = np.zeros(3)
        d, dv = critical_spring(self._distance, self._distance_vel, self._distance_goal,
                                p.zoom_halflife, dt)
        self._distance, self._distance_vel = float(d), float(dv)


def camera_record(camera: FollowCamera, size: tuple[int, int]) -> dict:
    """The camera as the log records it: yaw and pitch (degrees), zoom goal (metres), follow
    or free, view and projection matrices and the window size, so that a test can project
    joints to pixels and cast click rays independently."""
    w, h = size
    return {
        "camera_yaw": round(math.degrees(camera.yaw), 4),
        "camera_pitch": round(math.degrees(camera.pitch), 4),
        "camera_distance": round(camera.distance_goal, 4),
        "camera_follow": camera.follow,
        "view": np.round(camera.view_matrix(), 6).ravel().tolist(),
        "proj": np.round(camera.projection_matrix(w / max(h, 1)), 6).ravel().tolist(),
        "size": [int(w), int(h)],
    }
