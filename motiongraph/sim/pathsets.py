"""Floor polylines with sharp corners, the test set of path following.

The issue's target is stated for "paths with corners of 45° to 90° every 3 to 5 m"; these
are the paths of that kind that the benchmark (``benchmarks/bench_pathfollow.py``) and the
tests follow: zigzags, squares and seeded random polylines. Points are ``(x, z)`` metres,
the first at the origin, the first leg along +z (heading 0, as the follower starts).
"""

from __future__ import annotations

import math

import numpy as np


def zigzag(corner_deg: float, leg_m: float, legs: int = 5) -> np.ndarray:
    """A zigzag: ``legs`` legs of ``leg_m`` metres, turning ``corner_deg`` degrees left and
    right in turn.

    Returns
    -------
    (legs + 1, 2) float, metres

    Examples
    --------
    ``zigzag(90, 3, 2)`` is ``[[0, 0], [0, 3], [3, 3]]``: 3 m along +z, then 3 m along +x
    (a right turn: headings grow from +z toward +x).
    """
    turns = [math.radians(corner_deg) * (1 if i % 2 == 0 else -1) for i in range(legs - 1)]
    return polyline(np.full(legs, float(leg_m)), np.array(turns))


def square(side_m: float, laps: int = 1) -> np.ndarray:
    """A closed square of side ``side_m`` metres walked ``laps`` times, turning right.

    Returns
    -------
    (4 laps + 1, 2) float, metres
    """
    return polyline(np.full(4 * laps, float(side_m)), np.full(4 * laps - 1, math.pi / 2))


def random_corners(seed: int, legs: int = 6, corner_deg: tuple[float, float] = (45.0, 90.0),
                   leg_m: tuple[float, float] = (3.0, 5.0)) -> np.ndarray:
    """A seeded random polyline: legs of uniform length in ``leg_m`` (metres), corners of
    uniform angle in ``corner_deg`` (degrees), each left or right at random.

    Returns
    -------
    (legs + 1, 2) float, metres
    """
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(*leg_m, size=legs)
    turns = np.radians(rng.uniform(*corner_deg, size=legs - 1))
    turns *= rng.choice([-1.0, 1.0], size=legs - 1)
    return polyline(lengths, turns)


def polyline(lengths: np.ndarray, turns: np.ndarray) -> np.ndarray:
    """Points of a polyline from the origin heading along +z: legs of ``lengths`` (L,)
    metres with turns ``turns`` (L − 1,) radians between them (positive: toward +x).

    Returns
    -------
    (L + 1, 2) float, metres
    """
    lengths = np.asarray(lengths, dtype=float)
    turns = np.asarray(turns, dtype=float)
    if turns.shape != (len(lengths) - 1,):
        raise ValueError(f"need {len(lengths) - 1} turns for {len(lengths)} legs, "
                         f"got {turns.shape}")
    heading = np.concatenate([[0.0], np.cumsum(turns)])
    steps = lengths[:, None] * np.stack([np.sin(heading), np.cos(heading)], axis=1)
    return np.vstack([np.zeros((1, 2)), np.cumsum(steps, axis=0)])


def corner_set() -> dict[str, np.ndarray]:
    """The benchmark's and tests' paths by name: zigzags of 45°, 60° and 90° corners with
    3, 4 and 5 m legs, a 4 m and a 3 m square, and four random polylines (seeds 1 to 4)
    with corners of 45° to 90° every 3 to 5 m."""
    out = {f"zigzag {a}° {leg} m": zigzag(a, leg) for a in (45, 60, 90) for leg in (3, 4, 5)}
    out["square 4 m"] = square(4.0)
    out["square 3 m"] = square(3.0)
    for seed in range(1, 5):
        out[f"random {seed}"] = random_corners(seed)
    return out


__all__ = ("corner_set", "polyline", "random_corners", "square", "zigzag")
