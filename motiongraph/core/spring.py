"""Critically damped springs (Holden's "spring-it-on" form), for smoothing input."""

from __future__ import annotations

import math

import numpy as np


def halflife_to_damping(halflife: float, eps: float = 1e-5) -> float:
    """Damping y of a critically damped spring whose error halves every ``halflife`` s."""
    return (4.0 * math.log(2.0)) / (halflife + eps)


def critical_spring(
    x: np.ndarray, v: np.ndarray, goal: np.ndarray, halflife: float, dt: float
) -> tuple[np.ndarray, np.ndarray]:
    """Advance a critically damped spring by ``dt`` toward ``goal`` (exact, any dt).

    Parameters
    ----------
    x, v : (..., D) position and velocity
    goal : (..., D) target position
    halflife : float, seconds
    dt : float, seconds

    Returns
    -------
    x, v after ``dt``; never overshoots for a goal that stays put.

    Notes
    -----
    Three float64 ``(D,)`` arrays (the per-tick case) are stepped in floats, with the same
    operations in the same order as the array code, so the same bits.
    """
    y = halflife_to_damping(halflife) / 2.0
    if (type(x) is np.ndarray and type(v) is np.ndarray and type(goal) is np.ndarray
            and x.ndim == 1 and x.shape == v.shape == goal.shape
            and x.dtype == v.dtype == goal.dtype == np.float64):
        e = math.exp(-y * dt)
        xs, vs = [], []
        for xi, vi, gi in zip(x.tolist(), v.tolist(), goal.tolist(), strict=True):
            j0 = xi - gi
            j1 = vi + j0 * y
            xs.append(e * (j0 + j1 * dt) + gi)
            vs.append(e * (vi - j1 * y * dt))
        return np.array(xs), np.array(vs)
    j0 = x - goal
    j1 = v + j0 * y
    e = math.exp(-y * dt)
    return e * (j0 + j1 * dt) + goal, e * (v - j1 * y * dt)
