"""The heading assist: turning a character toward a wanted heading on top of the graph.

A motion graph changes heading only at its choice points and only as fast as its turning
clips. Game controllers built on motion data therefore "adjust" the character: they turn
the root a little each frame toward where the player steers (Holden's Motion-Matching demo
calls it adjustment, with a half-life and a cap). Here the heading closes its error as an
exact damper with a half-life; the assist supplies what the motion's own turn lacks (or
holds back an overshooting one), capped at a rate that fades out when the character is
slow, so that a standing character never spins. The turn pivots on the planted foot, so the
foot does not slide.

An adjustment is a planar transform ``(theta, x, z)`` (see :mod:`motiongraph.core.planar`)
applied on top of the graph's placement of the motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class AssistParams:
    """Settings of the heading assist.

    Attributes
    ----------
    rate_deg_s : float
        Largest extra turn, degrees per second (0: off).
    halflife_s : float
        Half-life with which the heading closes its error.
    full_speed_m_s : float
        Ground speed from which the full rate applies; slower, it scales down.
    """

    rate_deg_s: float = 90.0
    halflife_s: float = 0.2
    full_speed_m_s: float = 0.8


def assist_step(
    wanted: float, heading: float, own_rate: float, speed: float, dt: float,
    params: AssistParams,
) -> float:
    """The extra turn for one step, radians (positive turns +Z toward +X).

    Parameters
    ----------
    wanted, heading : float
        Wanted and current heading, radians.
    own_rate : float
        The motion's own turn rate, radians per second.
    speed : float
        The motion's ground speed, metres per second.
    dt : float
        Step, seconds.
    params : AssistParams
    """
    rate = math.radians(params.rate_deg_s)
    if rate <= 0 or dt <= 0:
        return 0.0
    err = (wanted - heading + math.pi) % TWO_PI - math.pi
    if abs(err) > math.pi / 2 and abs(own_rate) > math.radians(10) and own_rate * err < 0:
        # far off and the motion already turns the other way round: go its way instead
        # of fighting it (about 180° either way is as good)
        err -= math.copysign(TWO_PI, err)
    step = err * (1.0 - 0.5 ** (dt / params.halflife_s)) - own_rate * dt
    cap = rate * dt * min(1.0, speed / params.full_speed_m_s)
    return max(-cap, min(cap, step))


def assist_on_edge(
    wanted: float, headings: np.ndarray, roots: np.ndarray, i0: int, u: float,
    adjust_theta: float, fps: float, dt: float, params: AssistParams,
) -> float:
    """:func:`assist_step` at a point of a placed edge, between two of its frames.

    Parameters
    ----------
    wanted : float
        Wanted heading, radians.
    headings : (n+1,) float
        World facing of the edge's frames, radians (unwrapped).
    roots : (n+1, 3) float
        World root positions of the edge's frames, metres.
    i0, u : int, float
        The point: frame ``i0`` and the fraction ``u`` (0 to 1) of the way to ``i0 + 1``.
    adjust_theta : float
        The turn the assist has added so far, radians.
    fps : float
        Frame rate of the edge's frames, Hz (frame differences become rates).
    dt : float
        Step, seconds.
    params : AssistParams

    Returns
    -------
    float
        The extra turn for this step, radians.
    """
    h0, h1 = float(headings[i0]), float(headings[i0 + 1])
    r0, r1 = roots[i0], roots[i0 + 1]
    return assist_step(
        wanted, h0 * (1 - u) + h1 * u + adjust_theta, (h1 - h0) * fps,
        math.hypot(float(r1[0] - r0[0]), float(r1[2] - r0[2])) * fps, dt, params,
    )


def turn_about_planted(adjust: np.ndarray, step: float, positions: np.ndarray,
                       toes: np.ndarray, contacts: np.ndarray | None, root: np.ndarray
                       ) -> np.ndarray:
    """``adjust`` (3,) followed by a turn of ``step`` radians about the planted toes (see
    :func:`pivot`; the root when no foot is planted)."""
    px, pz = pivot(positions, toes, contacts, root)
    return rotate_about(adjust, step, px, pz)


def rotate_about(adjust: np.ndarray, step: float, px: float, pz: float) -> np.ndarray:
    """``adjust`` (3,) followed by a turn of ``step`` radians about the floor point (px, pz)."""
    theta, ax, az = (float(v) for v in adjust)
    c, s = math.cos(step), math.sin(step)
    dx, dz = ax - px, az - pz
    return np.array([
        (theta + step + math.pi) % TWO_PI - math.pi, dx * c + dz * s + px, -dx * s + dz * c + pz
    ])


def pivot(positions: np.ndarray, toes: np.ndarray, contacts: np.ndarray | None,
          root: np.ndarray) -> tuple[float, float]:
    """The floor point to turn about: the mean of the planted toes, else the root.

    Parameters
    ----------
    positions : (J, 3) world joint positions, metres
    toes : (2,) joint indices of the toes
    contacts : (2,) bool planted flags, or None
    root : (3,) world root position, metres
    """
    planted = [int(j) for j, c in zip(toes, contacts, strict=True) if c] if contacts is not None \
        else []
    if not planted:
        return float(root[0]), float(root[2])
    px = sum(float(positions[j, 0]) for j in planted) / len(planted)
    pz = sum(float(positions[j, 2]) for j in planted) / len(planted)
    return px, pz


def apply_to_pose(adjust: np.ndarray, root: np.ndarray, root_rot: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """One root position (3,) and root rotation (4,) (w, x, y, z) under ``adjust``."""
    theta, tx, tz = (float(v) for v in adjust)
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = (float(v) for v in root)
    cw, sw = math.cos(0.5 * theta), math.sin(0.5 * theta)
    w, qx, qy, qz = (float(v) for v in root_rot)
    return (
        np.array([x * c + z * s + tx, y, -x * s + z * c + tz]),
        np.array([cw * w - sw * qy, cw * qx + sw * qz, cw * qy + sw * w, cw * qz - sw * qx]),
    )
