"""Rigid transforms of the floor plane: a rotation about +Y and a translation in x, z.

A transform is a ``(..., 3)`` array ``(theta, tx, tz)`` (radians, metres) acting as Kovar's
T: ``(x, z) -> (x cos θ + z sin θ + tx, −x sin θ + z cos θ + tz)``, i.e. a rotation by θ
about +Y (θ = +90° turns +Z into +X, like heading) followed by the translation.

:func:`apply`, :func:`apply_xz`, :func:`compose` and :func:`wrap` take a fast path for a
single transform (a float64 or float32 ``(3,)`` array, a float angle), the controller's
per-tick case: float arithmetic in the same order as the array code, so the same bits
(``math.sin``/``math.cos`` agree with NumPy's float64 ``sin``/``cos`` to the bit here;
``tests/core/test_planar.py`` checks it), at a fraction of the per-call cost.
"""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi


def _single(x: object, n: int) -> bool:
    """True when ``x`` is one float ``(n,)`` array (the scalar fast path applies)."""
    return type(x) is np.ndarray and x.shape == (n,) and x.dtype.kind == "f"


def apply(t: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Transform points ``(..., 3)`` (x, y, z; y untouched) by ``t (..., 3)``."""
    if _single(t, 3):
        th, tx, tz = t.tolist()
        c, s = math.cos(th), math.sin(th)
        p = np.asarray(points, dtype=float)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        out = np.empty(p.shape)
        out[..., 0] = x * c + z * s + tx
        out[..., 1] = y
        out[..., 2] = -x * s + z * c + tz
        return out
    t = np.asarray(t, dtype=float)
    p = np.asarray(points, dtype=float)
    c, s = np.cos(t[..., 0:1]), np.sin(t[..., 0:1])
    x, y, z = p[..., 0:1], p[..., 1:2], p[..., 2:3]
    return np.concatenate(
        [x * c + z * s + t[..., 1:2], y, -x * s + z * c + t[..., 2:3]], axis=-1
    )


def apply_xz(t: np.ndarray, xz: np.ndarray) -> np.ndarray:
    """Transform floor points ``(..., 2)`` (x, z) by ``t``."""
    if _single(t, 3) and _single(xz, 2):
        th, tx, tz = t.tolist()
        x, z = xz.tolist()
        c, s = math.cos(th), math.sin(th)
        return np.array([x * c + z * s + tx, -x * s + z * c + tz])
    t = np.asarray(t, dtype=float)
    p = np.asarray(xz, dtype=float)
    c, s = np.cos(t[..., 0]), np.sin(t[..., 0])
    x, z = p[..., 0], p[..., 1]
    return np.stack([x * c + z * s + t[..., 1], -x * s + z * c + t[..., 2]], axis=-1)


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a ∘ b``: apply ``b`` first, then ``a``."""
    if _single(a, 3) and _single(b, 3):
        a0, a1, a2 = a.tolist()
        b0, b1, b2 = b.tolist()
        c, s = math.cos(a0), math.sin(a0)
        # as the array code: b's offset turned by a's angle (a translation of 0·a added),
        # then a's offset added
        x = b1 * c + b2 * s + a1 * 0.0
        z = -b1 * s + b2 * c + a2 * 0.0
        return np.array([(a0 + b0 + math.pi) % _TWO_PI - math.pi, x + a1, z + a2])
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    txz = apply_xz(np.concatenate([a[..., :1], a[..., 1:] * 0.0], axis=-1), b[..., 1:])
    return np.concatenate(
        [wrap(a[..., :1] + b[..., :1]), txz + a[..., 1:]], axis=-1
    )


def inverse(t: np.ndarray) -> np.ndarray:
    """The inverse transform."""
    t = np.asarray(t, dtype=float)
    rot = np.concatenate([-t[..., :1], t[..., 1:] * 0.0], axis=-1)
    return np.concatenate([-t[..., :1], -apply_xz(rot, t[..., 1:])], axis=-1)


def from_pose(xz: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """The transform that maps the local frame of a character at ``xz`` facing ``heading``
    (local +Z forward) to the world: ``(heading, x, z)``."""
    xz = np.asarray(xz, dtype=float)
    return np.concatenate([np.asarray(heading, dtype=float)[..., None], xz], axis=-1)


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to [-π, π)."""
    if type(angle) is float or type(angle) is np.float64:
        return (float(angle) + math.pi) % _TWO_PI - math.pi
    return (np.asarray(angle) + np.pi) % (2.0 * np.pi) - np.pi
