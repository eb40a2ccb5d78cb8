"""3×3 rotation matrices as nine plain floats, for per-tick code on one pose.

NumPy spends about a microsecond on each operation on a tiny array, which dominates work
on a single 3×3 matrix; these functions take a few hundred nanoseconds. A matrix is a
row-major 9-tuple ``(m00, m01, m02, m10, …, m22)``. The batched forms of the same
operations are NumPy matrix products and :func:`motiongraph.core.quat.from_matrix`.
"""

from __future__ import annotations

import math

import numpy as np

#: A 3×3 matrix as 9 floats, row-major.
Mat3 = tuple[float, float, float, float, float, float, float, float, float]

#: The identity matrix.
EYE: Mat3 = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)


def flat(m: np.ndarray) -> Mat3:
    """The 9-tuple of a ``(3, 3)`` array."""
    return tuple(m.ravel().tolist())  # type: ignore[return-value]


def mul(a: Mat3, b: Mat3) -> Mat3:
    """The product ``a @ b``."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
            a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
            a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8)


def tmul(a: Mat3, b: Mat3) -> Mat3:
    """The product ``aᵀ @ b`` (for a rotation ``a``, its inverse times ``b``)."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = a
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = b
    return (a0 * b0 + a3 * b3 + a6 * b6, a0 * b1 + a3 * b4 + a6 * b7, a0 * b2 + a3 * b5 + a6 * b8,
            a1 * b0 + a4 * b3 + a7 * b6, a1 * b1 + a4 * b4 + a7 * b7, a1 * b2 + a4 * b5 + a7 * b8,
            a2 * b0 + a5 * b3 + a8 * b6, a2 * b1 + a5 * b4 + a8 * b7, a2 * b2 + a5 * b5 + a8 * b8)


def mul_vec(m: Mat3, v: tuple[float, float, float]) -> tuple[float, float, float]:
    """The vector ``m @ v``."""
    x, y, z = v
    return (m[0] * x + m[1] * y + m[2] * z, m[3] * x + m[4] * y + m[5] * z,
            m[6] * x + m[7] * y + m[8] * z)


def axis_angle(x: float, y: float, z: float, angle: float) -> Mat3:
    """Rotation by ``angle`` radians about the unit axis ``(x, y, z)`` (Rodrigues' formula).

    A positive angle turns counter-clockwise seen from the axis' tip.
    """
    c = math.cos(angle)
    s = math.sin(angle)
    t = 1.0 - c
    return (c + t * x * x, t * x * y - s * z, t * x * z + s * y,
            t * y * x + s * z, c + t * y * y, t * y * z - s * x,
            t * z * x - s * y, t * z * y + s * x, c + t * z * z)


def to_quat(m: Mat3) -> tuple[float, float, float, float]:
    """The unit quaternion (w, x, y, z) of a rotation matrix; its sign is arbitrary.

    Shepperd's method: the largest of w², x², y², z² is found from the trace and the
    diagonal and computed first, so no division is ill-conditioned.
    """
    m00, m01, m02, m10, m11, m12, m20, m21, m22 = m
    tr = m00 + m11 + m22
    if tr >= m00 and tr >= m11 and tr >= m22:
        s = 2.0 * math.sqrt(max(1.0 + tr, 1e-300))
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 >= m11 and m00 >= m22:
        s = 2.0 * math.sqrt(max(1.0 + m00 - m11 - m22, 1e-300))
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 >= m22:
        s = 2.0 * math.sqrt(max(1.0 - m00 + m11 - m22, 1e-300))
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * math.sqrt(max(1.0 - m00 - m11 + m22, 1e-300))
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)
