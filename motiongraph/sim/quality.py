"""Quality metrics of motion, as plain functions over arrays.

- :func:`foot_skate`: mean horizontal speed of a foot while it is planted, cm/s;
- :func:`max_joint_jump`, :func:`max_joint_accel`: continuity, the largest per-frame joint
  displacement (metres) and acceleration (m/s²);
- :func:`path_error`: RMS and largest distance between a floor path and a wanted path,
  matched by arc length;
- :func:`responsiveness`: seconds from a change of the wanted heading until the heading
  is within a tolerance of it.

Example: a toe that slides at 0.1 m/s along the floor during frames flagged as planted
has a foot skate of 10 cm/s whatever the frame rate; at 30 Hz that is 3.3 mm a frame.
"""

from __future__ import annotations

import math

import numpy as np

from motiongraph.core.contacts import foot_contacts


def foot_skate(
    positions: np.ndarray,
    fps: float,
    toe_joints: np.ndarray,
    contacts: np.ndarray | None = None,
    height_max: float | None = None,
    speed_max: float = 0.15,
) -> float:
    """Mean horizontal speed (cm/s) of the toes while they are planted.

    The speed of frame step f − 1 → f counts when the foot is planted in both frames;
    steps of both feet are pooled.

    Parameters
    ----------
    positions : (F, J, 3) world positions, metres (one continuous take)
    fps : float, frames per second
    toe_joints : (2,) joint indices of the toes (``leg_chains[:, 3]``)
    contacts : (F, 2) bool, optional
        Planted flags. Default: detected on ``positions`` with
        :func:`motiongraph.core.contacts.foot_contacts` (``speed_max``, ``height_max``). Pass
        the source data's flags to judge an edited motion by the same frames.
    height_max : float, metres, optional
        For detection: the toe must be below this (default: 6 cm above its lowest).
    speed_max : float, m/s
        For detection: the toe must be slower than this.

    Returns
    -------
    float, cm/s
        NaN when no two consecutive frames are planted.
    """
    positions = np.asarray(positions, dtype=float)
    toes = np.asarray(toe_joints, dtype=np.int64)
    f = positions.shape[0]
    if positions.ndim != 3 or positions.shape[2] != 3:
        raise ValueError(f"positions must be (F, J, 3), got {positions.shape}")
    if toes.shape != (2,):
        raise ValueError(f"toe_joints must be 2 joint indices, got shape {toes.shape}")
    if contacts is None:
        contacts = foot_contacts(
            positions, np.array([0]), np.array([f]), fps, toes,
            speed_max=speed_max, height_max=height_max,
        )
    contacts = np.asarray(contacts, dtype=bool)
    if contacts.shape != (f, 2):
        raise ValueError(f"contacts must be ({f}, 2), got {contacts.shape}")
    if f < 2:
        return math.nan
    step = np.diff(positions[:, toes][:, :, [0, 2]], axis=0)  # (F-1, 2, 2) horizontal
    speed = np.sqrt(np.sum(step * step, axis=-1)) * fps  # (F-1, 2) m/s
    both = contacts[1:] & contacts[:-1]
    if not np.any(both):
        return math.nan
    return float(np.mean(speed[both]) * 100.0)


def max_joint_jump(
    positions: np.ndarray, mask: np.ndarray | None = None, joints: np.ndarray | None = None
) -> float:
    """The largest displacement (metres) of any joint from one frame to the next.

    Parameters
    ----------
    positions : (F, J, 3) metres
    mask : (F,) bool, optional
        Frames f whose step from frame f − 1 counts (``mask[0]`` is ignored), e.g. the
        frames of transitions. Default: all.
    joints : (K,) int, optional
        Joints to measure (e.g. without the fingers, which glitch in CMU data).

    Returns
    -------
    float, metres (0 for fewer than two frames or an empty mask)
    """
    p = _select(positions, joints)
    if p.shape[0] < 2:
        return 0.0
    d = np.sqrt(np.sum(np.diff(p, axis=0) ** 2, axis=-1))  # (F-1, K)
    return _masked_max(d, mask, p.shape[0])


def max_joint_accel(
    positions: np.ndarray,
    fps: float,
    mask: np.ndarray | None = None,
    joints: np.ndarray | None = None,
) -> float:
    """The largest acceleration (m/s²) of any joint, by central second differences.

    Parameters
    ----------
    positions : (F, J, 3) metres
    fps : float, frames per second
    mask : (F,) bool, optional
        Frames f whose acceleration (from frames f − 1, f, f + 1) counts; the first and
        last frames have none. Default: all.
    joints : (K,) int, optional

    Returns
    -------
    float, m/s² (0 for fewer than three frames or an empty mask)
    """
    p = _select(positions, joints)
    if p.shape[0] < 3:
        return 0.0
    acc = (p[2:] - 2.0 * p[1:-1] + p[:-2]) * (fps * fps)
    a = np.sqrt(np.sum(acc * acc, axis=-1))  # (F-2, K)
    return _masked_max(a, mask, p.shape[0])


def path_error(char_xz: np.ndarray, path: np.ndarray) -> tuple[float, float]:
    """RMS and largest distance (metres) from a floor path to a wanted path, by arc length.

    Sample t of the character is compared with the point of the wanted path at the same
    arc length from its start as the character has travelled by t (clamped to the
    path's end), as in Kovar's path-following error.

    Parameters
    ----------
    char_xz : (T, 2) metres, the character's floor positions (x, z) in time order
    path : (P, 2) metres, the wanted path's vertices (a polyline from its start)

    Returns
    -------
    rms, max : floats, metres

    Examples
    --------
    A character that walks 10 m along z = 0.5 next to the wanted path from (0, 0) to
    (10, 0) has an RMS and largest error of 0.5 m.
    """
    c = np.asarray(char_xz, dtype=float)
    p = np.asarray(path, dtype=float)
    if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] == 0:
        raise ValueError(f"char_xz must be (T, 2) with T >= 1, got {c.shape}")
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] == 0:
        raise ValueError(f"path must be (P, 2) with P >= 1, got {p.shape}")
    s_char = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    matched = point_at_arc_length(p, s_char)
    d = np.linalg.norm(c - matched, axis=1)
    return float(np.sqrt(np.mean(d * d))), float(np.max(d))


def point_at_arc_length(path: np.ndarray, s: np.ndarray | float,
                        arc: np.ndarray | None = None) -> np.ndarray:
    """Points ``(..., 2)`` of a polyline ``(P, 2)`` at arc lengths ``s`` (metres, clamped).

    ``arc`` : (P,) optional, the polyline's arc length at each point (from 0), for a caller
    that asks many times about one path.
    """
    p = np.asarray(path, dtype=float)
    s = np.asarray(s, dtype=float)
    if p.shape[0] == 1:
        return np.broadcast_to(p[0], (*s.shape, 2)).copy()
    if arc is None:
        seg = np.linalg.norm(np.diff(p, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg)])
    else:
        cum = np.asarray(arc, dtype=float)
    s = np.clip(s, 0.0, cum[-1])
    return np.stack([np.interp(s, cum, p[:, 0]), np.interp(s, cum, p[:, 1])], axis=-1)


def responsiveness(
    times: np.ndarray,
    headings_deg: np.ndarray,
    wanted_deg: float | np.ndarray,
    change_time: float,
    tol_deg: float = 15.0,
) -> float:
    """Seconds from ``change_time`` until the heading is within ``tol_deg`` of the wanted.

    Angles are compared on the circle: 350° is 20° from 10°.

    Parameters
    ----------
    times : (T,) seconds, increasing
    headings_deg : (T,) the character's heading at each time, degrees
    wanted_deg : float or (T,) degrees
        The wanted heading after the change (a number, or one per sample).
    change_time : float, seconds
        When the wanted heading changed.
    tol_deg : float, degrees

    Returns
    -------
    float, seconds
        The first sample at or after ``change_time`` that is within tolerance, minus
        ``change_time``; ``inf`` when none is.
    """
    t = np.asarray(times, dtype=float)
    h = np.asarray(headings_deg, dtype=float)
    if t.ndim != 1 or h.shape != t.shape:
        raise ValueError(f"times and headings_deg must be (T,), got {t.shape} and {h.shape}")
    w = np.broadcast_to(np.asarray(wanted_deg, dtype=float), t.shape)
    err = np.abs((h - w + 180.0) % 360.0 - 180.0)
    ok = np.flatnonzero((t >= change_time) & (err <= tol_deg))
    return float(t[ok[0]] - change_time) if len(ok) else math.inf


def _select(positions: np.ndarray, joints: np.ndarray | None) -> np.ndarray:
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[2] != 3:
        raise ValueError(f"positions must be (F, J, 3), got {p.shape}")
    return p if joints is None else p[:, np.asarray(joints, dtype=np.int64)]


def _masked_max(values: np.ndarray, mask: np.ndarray | None, frames: int) -> float:
    """Max of ``values`` (N, K) whose row r belongs to frame r + 1, over frames in ``mask``."""
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        if m.shape != (frames,):
            raise ValueError(f"mask must be ({frames},), one flag a frame, got {m.shape}")
        values = values[m[1 : 1 + values.shape[0]]]
    return float(values.max()) if values.size else 0.0
