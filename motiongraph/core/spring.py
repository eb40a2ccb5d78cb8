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
    """
    y = halflife_to_damping(halflife) / 2.0
    j0 = x - goal
    j1 = v + j0 * y
    e = math.exp(-y * dt)
    return e * (j0 + j1 * dt) + goal, e * (v - j1 * y * dt)
