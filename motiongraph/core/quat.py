"""Quaternion helpers over ``(..., 4)`` arrays in scalar-first ``(w, x, y, z)`` order.

Plain functions that broadcast over leading axes (see :mod:`motiongraph.core.conventions`).
``mul(a, b)`` applies ``b`` first. Euler conversions go through
:class:`scipy.spatial.transform.Rotation`, whose ``(x, y, z, w)`` order is converted here.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

_EPS = 1e-12


def identity(shape: tuple[int, ...] = ()) -> np.ndarray:
    """Identity quaternions of shape ``shape + (4,)``."""
    q = np.zeros((*shape, 4))
    q[..., 0] = 1.0
    return q


def normalize(q: np.ndarray, eps: float = _EPS) -> np.ndarray:
    """Unit quaternions ``(..., 4)``; a zero quaternion becomes the identity."""
    q = np.asarray(q, dtype=float)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    out = q / np.maximum(n, eps)
    bad = (n[..., 0] < eps)
    if np.any(bad):
        out[bad] = (1.0, 0.0, 0.0, 0.0)
    return out


def conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (the inverse of a unit quaternion), ``(..., 4)``."""
    return np.asarray(q) * np.array([1.0, -1.0, -1.0, -1.0])


inv = conj


def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a b`` (apply ``b`` first, then ``a``), broadcasting, ``(..., 4)``."""
    a = np.asarray(a)
    b = np.asarray(b)
    aw, ax, ay, az = a[..., 0], a[..., 1], a[..., 2], a[..., 3]
    bw, bx, by, bz = b[..., 0], b[..., 1], b[..., 2], b[..., 3]
    return _stack4(
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def _stack4(w: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``np.stack([w, x, y, z], axis=-1)`` of four arrays of one shape and dtype, written
    into one new array (np.stack's per-call cost is large on small arrays)."""
    w = np.asarray(w)
    out = np.empty((*w.shape, 4), dtype=np.result_type(w, x, y, z))
    out[..., 0] = w
    out[..., 1] = x
    out[..., 2] = y
    out[..., 3] = z
    return out


def inv_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a⁻¹ b``, ``(..., 4)``."""
    return mul(conj(a), b)


def mul_inv(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a b⁻¹``, ``(..., 4)``."""
    return mul(a, conj(b))


def mul_vec(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``."""
    q = np.asarray(q)
    v = np.asarray(v)
    w = q[..., 0]
    ux, uy, uz = q[..., 1], q[..., 2], q[..., 3]
    vx, vy, vz = v[..., 0], v[..., 1], v[..., 2]
    # t = 2 u × v and v' = v + w t + u × t, written out: np.cross has a large fixed cost per call
    tx = 2.0 * (uy * vz - uz * vy)
    ty = 2.0 * (uz * vx - ux * vz)
    tz = 2.0 * (ux * vy - uy * vx)
    return np.stack(
        [
            vx + w * tx + (uy * tz - uz * ty),
            vy + w * ty + (uz * tx - ux * tz),
            vz + w * tz + (ux * ty - uy * tx),
        ],
        axis=-1,
    )


def inv_mul_vec(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors by the inverse of ``q``."""
    return mul_vec(conj(q), v)


def to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    q = np.asarray(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty((*q.shape[:-1], 3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - w * z)
    m[..., 0, 2] = 2 * (x * z + w * y)
    m[..., 1, 0] = 2 * (x * y + w * z)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - w * x)
    m[..., 2, 0] = 2 * (x * z - w * y)
    m[..., 2, 1] = 2 * (y * z + w * x)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def from_matrix(m: np.ndarray) -> np.ndarray:
    """Unit quaternions ``(..., 4)`` (w ≥ 0) of rotation matrices ``(..., 3, 3)``.

    Shepperd's method: the largest of w², x², y², z² is taken from the diagonal and
    computed first, so no division is ill-conditioned.
    """
    m = np.asarray(m, dtype=float)
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    tr = m00 + m11 + m22
    # 4·(w², x², y², z²)
    cand = np.stack([1.0 + tr, 1.0 + m00 - m11 - m22, 1.0 - m00 + m11 - m22,
                     1.0 - m00 - m11 + m22], axis=-1)
    k = np.argmax(cand, axis=-1)
    s = np.sqrt(np.maximum(np.take_along_axis(cand, k[..., None], axis=-1)[..., 0], 1e-300))
    zy = m[..., 2, 1] - m[..., 1, 2]
    xz = m[..., 0, 2] - m[..., 2, 0]
    yx = m[..., 1, 0] - m[..., 0, 1]
    xy = m[..., 0, 1] + m[..., 1, 0]
    xz2 = m[..., 0, 2] + m[..., 2, 0]
    yz = m[..., 1, 2] + m[..., 2, 1]
    rows = np.stack(
        [
            np.stack([s * s, zy, xz, yx], axis=-1),  # from w
            np.stack([zy, s * s, xy, xz2], axis=-1),  # from x
            np.stack([xz, xy, s * s, yz], axis=-1),  # from y
            np.stack([yx, xz2, yz, s * s], axis=-1),  # from z
        ],
        axis=-2,
    )
    q = np.take_along_axis(rows, k[..., None, None], axis=-2)[..., 0, :]
    return positive_w(normalize(q))


def from_axis_angle(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions for a rotation by ``angle`` (radians, ``(...)``) about unit ``axis (..., 3)``."""
    axis = np.asarray(axis, dtype=float)
    half = 0.5 * np.asarray(angle, dtype=float)[..., None]
    return np.concatenate([np.cos(half), np.sin(half) * axis], axis=-1)


def from_yaw(yaw: np.ndarray) -> np.ndarray:
    """Rotations by ``yaw`` radians about +Y, ``(..., 4)``. Yaw +90° turns +Z into +X."""
    half = 0.5 * np.asarray(yaw, dtype=float)
    z = np.zeros_like(half)
    return _stack4(np.cos(half), z, np.sin(half), z)


def from_euler(angles: np.ndarray, order: str, degrees: bool = False) -> np.ndarray:
    """Quaternions from Euler angles.

    Parameters
    ----------
    angles : (..., len(order)) array
        One angle per axis in ``order``.
    order : str
        Axes in the order they are applied (extrinsic), e.g. ``"xyz"`` is
        Rz @ Ry @ Rx. Length 1 to 3; repeated axes are allowed.
    degrees : bool
        Angles in degrees rather than radians.

    Returns
    -------
    (..., 4) array
    """
    angles = np.asarray(angles, dtype=float)
    if degrees:
        angles = np.deg2rad(angles)
    axes = {"x": 0, "y": 1, "z": 2}
    q = identity(angles.shape[:-1])
    for k, name in enumerate(order.lower()):
        axis = np.zeros(3)
        axis[axes[name]] = 1.0
        q = mul(from_axis_angle(axis, angles[..., k]), q)
    return q


def to_euler(q: np.ndarray, order: str, degrees: bool = False) -> np.ndarray:
    """Euler angles ``(..., 3)`` for application order ``order`` (three distinct axes).

    The inverse of :func:`from_euler` up to the usual Euler ambiguity; the middle angle
    lies in [-90°, 90°].
    """
    q = np.asarray(q, dtype=float)
    flat = q.reshape(-1, 4)
    rot = Rotation.from_quat(_to_scipy(flat))
    angles = rot.as_euler(order.lower(), degrees=degrees)
    return angles.reshape(*q.shape[:-1], 3)


def positive_w(q: np.ndarray) -> np.ndarray:
    """The same rotations with ``w >= 0``."""
    q = np.asarray(q, dtype=float)
    return np.where(q[..., :1] < 0.0, -q, q)


def unroll(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs along ``axis`` so that neighbouring quaternions lie on the same hemisphere."""
    q = np.array(q, dtype=float, copy=True)
    q = np.moveaxis(q, axis, 0)
    if q.shape[0] < 2:
        return np.moveaxis(q, 0, axis)
    # flipping q[i] flips its dot with q[i+1] too, so the flips are a running product of
    # the signs of the raw neighbour dots (a zero dot keeps the sign, like a comparison)
    d = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.cumprod(np.where(d < 0.0, -1.0, 1.0), axis=0)
    q[1:] *= flips[..., None]
    return np.moveaxis(q, 0, axis)


def slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """Spherical interpolation from ``a`` (t = 0) to ``b`` (t = 1) along the shorter arc.

    Parameters
    ----------
    a, b : (..., 4) arrays
    t : array broadcastable to ``(...)``
    eps : float
        Below this angle (radians, between the quaternions) fall back to normalised
        linear interpolation, where slerp's division is ill-conditioned.

    Notes
    -----
    One pose ``(J, 4)`` at one float ``t`` (the controller's per-tick case) takes a path
    with about a third of the NumPy calls and the same floating-point operations, so the
    same bits.
    """
    if (type(a) is np.ndarray and type(b) is np.ndarray and a.ndim == 2
            and a.shape == b.shape and a.dtype == np.float64 and b.dtype == np.float64
            and (type(t) is float or type(t) is np.float64)):
        return _slerp_pose(a, b, t, eps)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    d = np.sum(a * b, axis=-1, keepdims=True)
    b = np.where(d < 0.0, -b, b)  # shorter arc
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    small = theta < eps
    sin_theta = np.where(small, 1.0, np.sin(theta))
    wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * theta) / sin_theta)
    wb = np.where(small, t, np.sin(t * theta) / sin_theta)
    return normalize(wa * a + wb * b)


def _slerp_pose(a: np.ndarray, b: np.ndarray, t: float, eps: float) -> np.ndarray:
    """:func:`slerp` of one pose (J, 4) float64 at a float ``t``: the same operations on
    (J,) columns, with both sines in one call and the shorter arc's sign flip folded into
    ``b``'s weight (``w · (−b)`` and ``(−w) · b`` are the same bits)."""
    d = np.add.reduce(a * b, axis=1)
    neg = d < 0.0
    theta = np.arccos(np.minimum(np.absolute(d), 1.0))  # clip(|d|, -1, 1); NaN stays NaN
    small = theta < eps
    ts = np.array([[1.0 - t], [t]])
    if small.any():
        sin_theta = np.where(small, 1.0, np.sin(theta))
        w = np.where(small, ts, np.sin(ts * theta) / sin_theta)
    else:
        w = np.sin(ts * theta) / np.sin(theta)
    wb = np.where(neg, -w[1], w[1])
    q = w[0][:, None] * a + wb[:, None] * b
    # normalize(q): np.linalg.norm's sqrt(add.reduce(q * q)) along the last axis
    n = np.sqrt(np.add.reduce(q * q, axis=1))
    out = q / np.maximum(n, _EPS)[:, None]
    if n.min() < _EPS:
        out[n < _EPS] = (1.0, 0.0, 0.0, 0.0)
    return out


def angle_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle (radians, in [0, π]) from ``a`` to ``b``, ``(...)``; sign-invariant."""
    d = np.abs(np.sum(np.asarray(a) * np.asarray(b), axis=-1))
    return 2.0 * np.arccos(np.clip(d, -1.0, 1.0))


def yaw(q: np.ndarray) -> np.ndarray:
    """Heading (radians) of the rotated +Z axis projected on the floor, ``(...)``."""
    fwd = mul_vec(q, np.array([0.0, 0.0, 1.0]))
    return np.arctan2(fwd[..., 0], fwd[..., 2])


def _to_scipy(q: np.ndarray) -> np.ndarray:
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def _from_scipy(q: np.ndarray) -> np.ndarray:
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)
