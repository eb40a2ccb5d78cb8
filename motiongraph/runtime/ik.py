"""Analytic two-bone inverse kinematics (hip, knee, ankle), vectorised over a batch axis.

The solution is the usual law-of-cosines one in two rotations, both in the world frame:

1. a *hinge* rotation of the lower bone about the knee, about the normal of the leg's
   current bend plane, that sets the hip–ankle distance to the (clamped) hip–target
   distance;
2. a *swing* rotation of the whole leg about the hip: the shortest arc that turns the
   hip→ankle direction onto the hip→target direction, then (with a pole) a twist about
   the hip→target line that turns the knee toward the pole.

Bone lengths are kept because only rotations are applied. A target at the ankle's
current place gives identity rotations, so a solver that is switched on when an offset
grows from zero does not pop. Rotations are 3×3 matrices or unit quaternions
(scalar-first, see :mod:`motiongraph.core.conventions`).

Example: with the hip at the origin, the knee at (0, -0.4, 0.05) and the ankle at
(0, -0.8, 0) (two bones of 0.4031 m), a target at (0, -0.7, 0.1) bends the knee
further, forward (+Z), and puts the ankle exactly on the target; a target at (0, -2, 0)
is out of reach, and the ankle stops 0.8052 m below the hip, ``reach_margin`` (1 mm)
short of the 0.8062 m the bones span, with the knee still bent forward by 5.7°.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from motiongraph.core import quat
from motiongraph.core.mat3 import EYE, Mat3, axis_angle, mul

#: Default slack (metres) kept between the reach and full extension (or full folding).
REACH_MARGIN_M = 1e-3


def two_bone_ik(
    hip: np.ndarray,
    knee: np.ndarray,
    ankle: np.ndarray,
    target: np.ndarray,
    pole: np.ndarray | None,
    hip_world_rot: np.ndarray,
    knee_world_rot: np.ndarray,
    *,
    reach_margin: float = REACH_MARGIN_M,
    eps: float = 1e-9,
) -> tuple[np.ndarray, np.ndarray]:
    """New world rotations of the hip and knee joints that put the ankle on ``target``.

    Parameters
    ----------
    hip, knee, ankle : (..., 3) world positions, metres
        The current joint positions (the ankle is where the lower bone ends).
    target : (..., 3) world position, metres
        Where the ankle should go.
    pole : (..., 3) world direction, or None
        The direction the knee should point (e.g. the character's forward). The knee
        ends in the half-plane bounded by the hip → target line that contains ``pole``
        (a twist about that line), and a straight leg bends toward it. Pass the knee's
        current offset from the hip → ankle line to keep its swivel. None: keep the
        current bend plane (up to the swing) and bend a straight leg in some plane.
    hip_world_rot, knee_world_rot : (..., 4) quaternions or (..., 3, 3) matrices
        The joints' current world rotations.
    reach_margin : float, metres
        The hip–ankle distance is clamped to [|l1 − l2| + margin, l1 + l2 − margin]
        (bone lengths l1, l2), so the leg never locks fully straight or fully folded.
    eps : float
        Degeneracy threshold: bones shorter than ``eps`` metres are left alone, and a
        bend with ``sin`` below ``eps`` counts as a straight leg.

    Returns
    -------
    hip_world_rot, knee_world_rot : same shapes and form as the inputs
        New world rotations. The local rotations follow as
        ``inv(parent_world) · hip_world`` and ``inv(hip_world) · knee_world``. The
        ankle's world rotation changes to ``swing · hinge · knee_world ·
        ankle_local`` unless its local rotation is updated too.

    Notes
    -----
    Edge cases: a target at the hip keeps the leg's direction and folds it to the minimum
    reach; an unreachable target is approached along the hip→target line to the maximum
    reach; a target straight behind the current hip→ankle direction swings by 180° about
    the bend axis; zero-length bones give identity rotations.
    """
    swing, hinge = two_bone_ik_deltas(
        hip, knee, ankle, target, pole, reach_margin=reach_margin, eps=eps
    )
    hip_world_rot = np.asarray(hip_world_rot, dtype=float)
    knee_world_rot = np.asarray(knee_world_rot, dtype=float)
    if hip_world_rot.shape[-2:] == (3, 3):
        return swing @ hip_world_rot, swing @ hinge @ knee_world_rot
    if hip_world_rot.shape[-1] != 4 or knee_world_rot.shape[-1] != 4:
        raise ValueError(
            "hip_world_rot and knee_world_rot must be (..., 4) quaternions or (..., 3, 3) "
            f"matrices, got {hip_world_rot.shape} and {knee_world_rot.shape}"
        )
    hip_m = swing @ quat.to_matrix(hip_world_rot)
    knee_m = swing @ hinge @ quat.to_matrix(knee_world_rot)
    return (
        _same_hemisphere(quat.from_matrix(hip_m), hip_world_rot),
        _same_hemisphere(quat.from_matrix(knee_m), knee_world_rot),
    )


def two_bone_ik_deltas(
    hip: np.ndarray,
    knee: np.ndarray,
    ankle: np.ndarray,
    target: np.ndarray,
    pole: np.ndarray | None = None,
    *,
    reach_margin: float = REACH_MARGIN_M,
    eps: float = 1e-9,
) -> tuple[np.ndarray, np.ndarray]:
    """The two world-frame rotations of :func:`two_bone_ik`, as matrices.

    Parameters
    ----------
    hip, knee, ankle, target, pole, reach_margin, eps
        As for :func:`two_bone_ik`.

    Returns
    -------
    swing : (..., 3, 3)
        Rotation about the hip: new hip world rotation = ``swing @ hip_world``, new
        knee position = ``hip + swing @ (knee − hip)``.
    hinge : (..., 3, 3)
        Rotation about the knee, applied before ``swing``: new knee world rotation =
        ``swing @ hinge @ knee_world``, new ankle = ``hip + swing @ ((knee − hip) +
        hinge @ (ankle − knee))``.
    """
    a = np.asarray(hip, dtype=float)
    b = np.asarray(knee, dtype=float)
    c = np.asarray(ankle, dtype=float)
    t = np.asarray(target, dtype=float)
    u = b - a  # upper bone
    v = c - b  # lower bone
    d = c - a  # hip → ankle now
    td = t - a  # hip → target
    l1 = np.sqrt(_dot(u, u))
    l2 = np.sqrt(_dot(v, v))
    lt = np.sqrt(_dot(td, td))
    ok = (l1 > eps) & (l2 > eps)  # zero-length bones: no solution, identity rotations
    l1s = np.where(ok, l1, 1.0)
    l2s = np.where(ok, l2, 1.0)

    # the clamped reach
    lo = np.abs(l1s - l2s) + reach_margin
    hi = np.maximum(l1s + l2s - reach_margin, lo)
    lt_c = np.clip(lt, lo, hi)

    # the bend axis: the current plane's normal, else (straight leg) one from the pole
    n_act = _cross(u, v)
    s_act = np.sqrt(_dot(n_act, n_act))
    bent = s_act > eps * l1s * l2s
    if pole is None:
        n_pole = np.zeros_like(n_act)
    else:
        pole = np.asarray(pole, dtype=float)
        n_pole = _cross(pole, d)
        n_pole = n_pole - (_dot(n_pole, u) / (l1s * l1s))[..., None] * u  # exactly ⟂ u
    s_pole = np.sqrt(_dot(n_pole, n_pole))
    has_pole = s_pole > eps * l1s
    n = np.where(
        bent[..., None],
        n_act / np.where(bent, s_act, 1.0)[..., None],
        np.where(has_pole[..., None], n_pole / np.where(has_pole, s_pole, 1.0)[..., None],
                 _any_perpendicular(u / l1s[..., None])),
    )

    # hinge: signed bend about n now, and the bend the law of cosines wants
    bend0 = np.arctan2(_dot(n_act, n), _dot(u, v))
    cos_inner = (l1s * l1s + l2s * l2s - lt_c * lt_c) / (2.0 * l1s * l2s)
    bend1 = np.pi - np.arccos(np.clip(cos_inner, -1.0, 1.0))
    hinge = axis_angle_matrix(n, np.where(ok, bend1 - bend0, 0.0))

    # swing: shortest arc from the new hip → ankle direction onto the target direction
    d1 = u + (hinge @ v[..., None])[..., 0]
    p = d1 / np.maximum(np.sqrt(_dot(d1, d1)), eps)[..., None]
    at_hip = lt <= eps  # no direction to the target: keep the leg's direction
    q = np.where(at_hip[..., None], p, td / np.where(at_hip, 1.0, lt)[..., None])
    swing = _shortest_arc(p, q, n, eps)
    if pole is not None:
        # twist about the hip → target axis so the knee lies in the half-plane of the pole
        knee1 = (swing @ u[..., None])[..., 0]
        kp = knee1 - _dot(knee1, q)[..., None] * q
        pp = pole - _dot(pole, q)[..., None] * q
        ang = np.arctan2(_dot(_cross(kp, pp), q), _dot(kp, pp))
        defined = (_dot(kp, kp) > (eps * l1s) ** 2) & (_dot(pp, pp) > eps * eps)
        swing = axis_angle_matrix(q, np.where(defined, ang, 0.0)) @ swing
    eye = np.eye(3)
    swing = np.where(ok[..., None, None], swing, eye)
    hinge = np.where(ok[..., None, None], hinge, eye)
    return swing, hinge


def two_bone_ik_scalar(
    hip: Sequence[float],
    knee: Sequence[float],
    ankle: Sequence[float],
    target: Sequence[float],
    pole: Sequence[float] | None = None,
    *,
    reach_margin: float = REACH_MARGIN_M,
    eps: float = 1e-9,
) -> tuple[Mat3, Mat3]:
    """:func:`two_bone_ik_deltas` for one leg in plain Python floats, for per-tick use.

    Per-operation NumPy overhead dominates on one leg's tiny arrays, so this solver works
    on floats and :mod:`motiongraph.core.mat3` 9-tuples. Same branches and results (to
    rounding) as the batched solver.

    Parameters
    ----------
    hip, knee, ankle, target : 3 floats each, metres (world)
    pole : 3 floats or None
    reach_margin, eps
        As for :func:`two_bone_ik`.

    Returns
    -------
    swing, hinge : 9-tuples of floats
        The rotation matrices of :func:`two_bone_ik_deltas`, row-major.
    """
    ax, ay, az = map(float, hip)
    bx, by, bz = map(float, knee)
    cx, cy, cz = map(float, ankle)
    tx, ty, tz = map(float, target)
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = cx - bx, cy - by, cz - bz
    dx, dy, dz = cx - ax, cy - ay, cz - az
    ex, ey, ez = tx - ax, ty - ay, tz - az
    l1 = math.sqrt(ux * ux + uy * uy + uz * uz)
    l2 = math.sqrt(vx * vx + vy * vy + vz * vz)
    lt = math.sqrt(ex * ex + ey * ey + ez * ez)
    if l1 <= eps or l2 <= eps:
        return EYE, EYE
    lo = abs(l1 - l2) + reach_margin
    hi = max(l1 + l2 - reach_margin, lo)
    lt_c = min(max(lt, lo), hi)

    nax, nay, naz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    s_act = math.sqrt(nax * nax + nay * nay + naz * naz)
    if s_act > eps * l1 * l2:
        nx, ny, nz = nax / s_act, nay / s_act, naz / s_act
    else:
        nx = ny = nz = 0.0
        s_pole = 0.0
        if pole is not None:
            px, py, pz = map(float, pole)
            mx, my, mz = py * dz - pz * dy, pz * dx - px * dz, px * dy - py * dx
            k = (mx * ux + my * uy + mz * uz) / (l1 * l1)
            mx, my, mz = mx - k * ux, my - k * uy, mz - k * uz
            s_pole = math.sqrt(mx * mx + my * my + mz * mz)
            if s_pole > eps * l1:
                nx, ny, nz = mx / s_pole, my / s_pole, mz / s_pole
        if not s_pole > eps * l1:
            nx, ny, nz = _perpendicular(ux / l1, uy / l1, uz / l1)

    bend0 = math.atan2(nax * nx + nay * ny + naz * nz, ux * vx + uy * vy + uz * vz)
    cos_inner = (l1 * l1 + l2 * l2 - lt_c * lt_c) / (2.0 * l1 * l2)
    bend1 = math.pi - math.acos(min(max(cos_inner, -1.0), 1.0))
    hinge = axis_angle(nx, ny, nz, bend1 - bend0)

    h = hinge
    d1x = ux + h[0] * vx + h[1] * vy + h[2] * vz
    d1y = uy + h[3] * vx + h[4] * vy + h[5] * vz
    d1z = uz + h[6] * vx + h[7] * vy + h[8] * vz
    ld1 = max(math.sqrt(d1x * d1x + d1y * d1y + d1z * d1z), eps)
    px_, py_, pz_ = d1x / ld1, d1y / ld1, d1z / ld1
    if lt <= eps:
        qx, qy, qz = px_, py_, pz_
    else:
        qx, qy, qz = ex / lt, ey / lt, ez / lt
    kx, ky, kz = py_ * qz - pz_ * qy, pz_ * qx - px_ * qz, px_ * qy - py_ * qx
    c = px_ * qx + py_ * qy + pz_ * qz
    if c < -1.0 + eps:
        swing = (2 * nx * nx - 1, 2 * nx * ny, 2 * nx * nz,
                 2 * ny * nx, 2 * ny * ny - 1, 2 * ny * nz,
                 2 * nz * nx, 2 * nz * ny, 2 * nz * nz - 1)
    else:
        f = 1.0 / (1.0 + c)
        # I + [k]x + [k]x^2 / (1 + c), with [k]x^2 = k k^T - |k|^2 I
        kk = kx * kx + ky * ky + kz * kz
        swing = (1 + f * (kx * kx - kk), -kz + f * kx * ky, ky + f * kx * kz,
                 kz + f * ky * kx, 1 + f * (ky * ky - kk), -kx + f * ky * kz,
                 -ky + f * kz * kx, kx + f * kz * ky, 1 + f * (kz * kz - kk))
    if pole is not None:
        px, py, pz = map(float, pole)
        s = swing
        k1x = s[0] * ux + s[1] * uy + s[2] * uz
        k1y = s[3] * ux + s[4] * uy + s[5] * uz
        k1z = s[6] * ux + s[7] * uy + s[8] * uz
        w = k1x * qx + k1y * qy + k1z * qz
        kpx, kpy, kpz = k1x - w * qx, k1y - w * qy, k1z - w * qz
        w = px * qx + py * qy + pz * qz
        ppx, ppy, ppz = px - w * qx, py - w * qy, pz - w * qz
        if (kpx * kpx + kpy * kpy + kpz * kpz > (eps * l1) ** 2
                and ppx * ppx + ppy * ppy + ppz * ppz > eps * eps):
            cx_, cy_, cz_ = kpy * ppz - kpz * ppy, kpz * ppx - kpx * ppz, kpx * ppy - kpy * ppx
            ang = math.atan2(cx_ * qx + cy_ * qy + cz_ * qz, kpx * ppx + kpy * ppy + kpz * ppz)
            swing = mul(axis_angle(qx, qy, qz, ang), swing)
    return swing, hinge


def axis_angle_matrix(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` by ``angle`` radians ``(...)`` about unit ``axis``.

    Rodrigues' formula ``cos θ I + sin θ [n]× + (1 − cos θ) n nᵀ``; a rotation by a
    positive angle turns counter-clockwise seen from the axis' tip.
    """
    n = np.asarray(axis, dtype=float)
    ang = np.asarray(angle, dtype=float)
    cos = np.cos(ang)[..., None, None]
    sin = np.sin(ang)[..., None, None]
    return cos * np.eye(3) + sin * _skew(n) + (1.0 - cos) * (n[..., :, None] * n[..., None, :])


# -- helpers ---------------------------------------------------------------------------------
def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    # written out: np.cross has a large fixed cost per call on small arrays
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def _skew(n: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``[n]×`` ``(..., 3, 3)``: ``[n]× v = n × v``."""
    z = np.zeros(n.shape[:-1])
    x, y, w = n[..., 0], n[..., 1], n[..., 2]
    return np.stack(
        [np.stack([z, -w, y], -1), np.stack([w, z, -x], -1), np.stack([-y, x, z], -1)], -2
    )


def _any_perpendicular(u: np.ndarray) -> np.ndarray:
    """A unit vector ⟂ unit ``u`` (..., 3): crossed with the axis ``u`` is least along."""
    axis = np.zeros_like(u)
    k = np.argmin(np.abs(u), axis=-1)
    np.put_along_axis(axis, k[..., None], 1.0, axis=-1)
    p = _cross(u, axis)
    return p / np.maximum(np.sqrt(_dot(p, p)), 1e-300)[..., None]  # 0 for u = 0


def _shortest_arc(p: np.ndarray, q: np.ndarray, axis_pi: np.ndarray, eps: float) -> np.ndarray:
    """Rotation matrices turning unit ``p`` onto unit ``q`` along the shorter arc.

    ``I + [k]× + [k]×² / (1 + c)`` with ``k = p × q`` and ``c = p · q``. When ``q`` is
    (within ``eps``) opposite to ``p`` the arc is undefined; then turn by 180° about
    ``axis_pi``, a unit vector ⟂ ``p``.
    """
    k = _cross(p, q)
    c = _dot(p, q)
    opposite = c < -1.0 + eps
    kx = _skew(k)
    arc = np.eye(3) + kx + (kx @ kx) / np.where(opposite, 1.0, 1.0 + c)[..., None, None]
    half_turn = 2.0 * axis_pi[..., :, None] * axis_pi[..., None, :] - np.eye(3)
    return np.where(opposite[..., None, None], half_turn, arc)


def _same_hemisphere(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """``q`` with its sign flipped where it lies opposite ``ref`` (..., 4)."""
    return np.where(np.sum(q * ref, axis=-1, keepdims=True) < 0.0, -q, q)


def _perpendicular(x: float, y: float, z: float) -> tuple[float, float, float]:
    """:func:`_any_perpendicular` of one unit vector, in floats."""
    ab = (abs(x), abs(y), abs(z))
    k = ab.index(min(ab))
    if k == 0:  # u x (1, 0, 0)
        px, py, pz = 0.0, z, -y
    elif k == 1:  # u x (0, 1, 0)
        px, py, pz = -z, 0.0, x
    else:  # u x (0, 0, 1)
        px, py, pz = y, -x, 0.0
    n = math.sqrt(px * px + py * py + pz * pz)
    return px / n, py / n, pz / n
