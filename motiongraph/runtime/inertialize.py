"""Inertialization (Bollo, GDC 2016; Holden's Motion-Matching demo): switch at once, then
decay the difference.

At a switch from a source pose to a destination pose, :meth:`Inertializer.transition`
records the offset between them (root position, and one quaternion per joint) and the
offset between their velocities. :meth:`Inertializer.apply` then adds the offsets to
each incoming pose of the destination motion while they decay to zero with a critically
damped spring (Holden's ``decay_spring_implicit``). Unlike a crossfade it needs no look
ahead into the old motion and costs the same every tick.

Rotation offsets are applied on the left, in the parent's frame (``out = offset · in``),
as in Holden's demo; angular velocities are in the same frame: for a local rotation
q(t), ``dq/dt = ½ ω q``. A transition made while older offsets are still decaying adds
to them, so chained switches stay continuous.

Example: with ``halflife=0.1`` a 10 cm root offset and no velocity offset falls to 6 cm
after 0.1 s (the critically damped decay ``e^(−yt) (1 + yt)`` with y = 2 ln 2 / halflife
is slower at first than a plain halving) and below 1 mm after 0.5 s.
"""

from __future__ import annotations

import math

import numpy as np

from motiongraph.core import quat
from motiongraph.core.spring import halflife_to_damping

#: Half-life of the decay by default, seconds (about Holden's demo's): the controller's
#: (``ControllerParams.inertia_halflife_s``) and that of the switches of
#: :func:`motiongraph.runtime.playback.play_walk`.
HALFLIFE_S = 0.1


class Inertializer:
    """Offsets between the pose shown and the pose played, decaying to zero.

    Parameters
    ----------
    halflife : float, seconds
        Half-life of the critically damped decay (about 0.1 s in Holden's demo).
    eps : float
        Offsets smaller than this (metres, radians, and per second for velocities)
        count as zero: :meth:`apply` then returns its input unchanged.

    Raises
    ------
    ValueError
        When ``halflife`` is not positive.
    """

    def __init__(self, halflife: float = 0.1, eps: float = 1e-8) -> None:
        if not halflife > 0:
            raise ValueError(f"halflife must be positive, got {halflife}")
        self.halflife = float(halflife)
        self.eps = float(eps)
        self._y = halflife_to_damping(self.halflife) / 2.0
        self.reset()

    def reset(self) -> None:
        """Drop all offsets."""
        self._root_x = np.zeros(3)
        self._root_v = np.zeros(3)
        self._rot_x = np.zeros((0, 3))  # (J, 3) scaled angle-axis offsets, radians
        self._rot_v = np.zeros((0, 3))  # (J, 3) angular velocity offsets, rad/s
        self._active = False

    @property
    def active(self) -> bool:
        """Whether any offset is still above ``eps``."""
        return self._active

    @property
    def root_offset(self) -> np.ndarray:
        """(3,) metres: what :meth:`apply` adds to the root position now."""
        return self._root_x.copy()

    @property
    def rotation_offsets(self) -> np.ndarray:
        """(J, 4) quaternions that :meth:`apply` multiplies on the left ((0, 4) before any
        transition)."""
        return from_scaled_angle_axis(self._rot_x)

    def transition(
        self,
        src_root: np.ndarray,
        src_rots: np.ndarray,
        src_root_vel: np.ndarray | None,
        src_ang_vel: np.ndarray | None,
        dst_root: np.ndarray,
        dst_rots: np.ndarray,
        dst_root_vel: np.ndarray | None,
        dst_ang_vel: np.ndarray | None,
    ) -> None:
        """Record a switch from the source motion to the destination motion.

        Give the poses of both motions at the moment of the switch, as the motions
        themselves play them (without this inertializer's offsets: the offsets still
        decaying are added to the new ones).

        Parameters
        ----------
        src_root, dst_root : (3,) metres, world root positions
        src_rots, dst_rots : (J, 4) local unit quaternions (the root's in the world)
        src_root_vel, dst_root_vel : (3,) m/s, or None for zero
        src_ang_vel, dst_ang_vel : (J, 3) rad/s in each joint's parent frame, or None
            (see :func:`pose_velocities`)

        Raises
        ------
        ValueError
            When the two poses do not have the same joints.
        """
        src_rots = np.asarray(src_rots, dtype=float)
        dst_rots = np.asarray(dst_rots, dtype=float)
        if src_rots.shape != dst_rots.shape or src_rots.ndim != 2 or src_rots.shape[1] != 4:
            raise ValueError(
                f"src_rots and dst_rots must both be (J, 4), got {src_rots.shape} and "
                f"{dst_rots.shape}"
            )
        j = src_rots.shape[0]
        if self._rot_x.shape[0] != j:
            self._rot_x = np.zeros((j, 3))
            self._rot_v = np.zeros((j, 3))
        zero3 = np.zeros(3)
        zero_j = np.zeros((j, 3))
        self._root_x = np.asarray(src_root, dtype=float) + self._root_x - np.asarray(
            dst_root, dtype=float
        )
        self._root_v = (
            _or(src_root_vel, zero3) + self._root_v - _or(dst_root_vel, zero3)
        )
        shown = quat.mul(from_scaled_angle_axis(self._rot_x), src_rots)
        self._rot_x = to_scaled_angle_axis(quat.mul_inv(shown, dst_rots))
        self._rot_v = _or(src_ang_vel, zero_j) + self._rot_v - _or(dst_ang_vel, zero_j)
        self._active = self._above_eps()
        if not self._active:
            self._zero()

    def apply(
        self, root: np.ndarray, rotations: np.ndarray, dt: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Decay the offsets by ``dt`` and add them to a pose of the destination motion.

        Parameters
        ----------
        root : (3,) metres
        rotations : (J, 4) local unit quaternions (the root's in the world)
        dt : float, seconds since the previous call (or since :meth:`transition`; 0
            gives the source pose back right after a switch)

        Returns
        -------
        root : (3,) metres
        rotations : (J, 4)
            Copies of the input when no offset is active.
        """
        root = np.array(root, dtype=float)
        rotations = np.array(rotations, dtype=float)
        if not self._active:
            return root, rotations
        if rotations.shape != (self._rot_x.shape[0], 4):
            raise ValueError(
                f"rotations must be ({self._rot_x.shape[0]}, 4) like the transition's, got "
                f"{rotations.shape}"
            )
        if dt > 0:
            self._root_x, self._root_v = decay_spring_implicit(
                self._root_x, self._root_v, self._y, dt
            )
            self._rot_x, self._rot_v = decay_spring_implicit(
                self._rot_x, self._rot_v, self._y, dt
            )
        out_root = root + self._root_x
        out_rot = quat.mul(from_scaled_angle_axis(self._rot_x), rotations)
        self._active = self._above_eps()
        if not self._active:  # below eps: snap to zero, and skip the work from now on
            self._zero()
        return out_root, out_rot

    def _zero(self) -> None:
        for a in (self._root_x, self._root_v, self._rot_x, self._rot_v):
            a[...] = 0.0

    def _above_eps(self) -> bool:
        return bool(
            max(
                np.max(np.abs(self._root_x)), np.max(np.abs(self._root_v)),
                np.max(np.abs(self._rot_x)), np.max(np.abs(self._rot_v)),
            )
            > self.eps
        )


def decay_spring_implicit(
    x: np.ndarray, v: np.ndarray, damping: float, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Advance a critically damped spring toward zero by ``dt`` (exact for any dt).

    Parameters
    ----------
    x, v : (..., D) offset and its velocity
    damping : float, 1/s
        y = ``halflife_to_damping(halflife) / 2``.
    dt : float, seconds

    Returns
    -------
    x, v after ``dt``: ``x(t) = e^(−yt) (x0 + (v0 + y x0) t)``.
    """
    j1 = v + x * damping
    e = math.exp(-damping * dt)
    return e * (x + j1 * dt), e * (v - j1 * damping * dt)


def to_scaled_angle_axis(q: np.ndarray, eps: float = 1e-8) -> np.ndarray:
    """Rotation vectors (angle × unit axis, radians) ``(..., 3)`` of quaternions ``(..., 4)``.

    The shorter arc is taken (angle ≤ π). Below ``eps`` of ``sin(angle / 2)`` the ratio
    ``angle / sin(angle / 2)`` is replaced by its limit ``2 / w`` (small-angle branch).
    """
    q = quat.positive_w(q)
    w = q[..., :1]
    v = q[..., 1:]
    s = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    small = s < eps
    ratio = np.where(small, 2.0 / np.maximum(w, eps), 2.0 * np.arctan2(s, w) / np.where(
        small, 1.0, s))
    return v * ratio


def from_scaled_angle_axis(r: np.ndarray, eps: float = 1e-8) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` of rotation vectors ``(..., 3)`` (radians).

    Below an angle of ``eps`` the factor ``sin(θ/2) / θ`` is replaced by ``½ − θ²/48``.
    """
    r = np.asarray(r, dtype=float)
    theta = np.sqrt(np.sum(r * r, axis=-1, keepdims=True))
    small = theta < eps
    safe = np.where(small, 1.0, theta)
    k = np.where(small, 0.5 - theta * theta / 48.0, np.sin(0.5 * theta) / safe)
    return np.concatenate([np.cos(0.5 * theta), k * r], axis=-1)


def pose_velocities(
    root0: np.ndarray, rots0: np.ndarray, root1: np.ndarray, rots1: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Root velocity and joint angular velocities between two poses a ``dt`` apart.

    Parameters
    ----------
    root0, root1 : (3,) metres
    rots0, rots1 : (J, 4) local unit quaternions
    dt : float, seconds (> 0)

    Returns
    -------
    root_vel : (3,) m/s
    ang_vel : (J, 3) rad/s, in each joint's parent frame: ``log(q1 q0⁻¹) / dt``
    """
    if not dt > 0:
        raise ValueError(f"dt must be positive, got {dt}")
    root_vel = (np.asarray(root1, dtype=float) - np.asarray(root0, dtype=float)) / dt
    ang_vel = to_scaled_angle_axis(quat.mul_inv(rots1, rots0)) / dt
    return root_vel, ang_vel


def _or(a: np.ndarray | None, default: np.ndarray) -> np.ndarray:
    return default if a is None else np.asarray(a, dtype=float)
