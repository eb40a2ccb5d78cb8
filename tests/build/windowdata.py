"""Synthetic motion, brute-force references and a naive minimum search for the tests of
the window distance (tests/build/test_windows.py, test_distance.py, test_minima.py)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

from motiongraph.build import distance, windows


def random_walk(rng: np.random.Generator, n_frames: int, n_joints: int) -> np.ndarray:
    """Smooth synthetic motion (F, J, 3): each joint a random walk, about 1 m up."""
    steps = rng.normal(scale=0.05, size=(n_frames, n_joints, 3))
    pos = np.cumsum(steps, axis=0) + rng.normal(scale=0.5, size=(1, n_joints, 3))
    pos[..., 1] += 1.0
    return pos


def periodic_motion(rng: np.random.Generator, n_frames: int, n_joints: int) -> np.ndarray:
    """Gait-like motion (F, J, 3): sines of 30–60 frame periods plus a slow drift.

    Its distance image is smooth on the scale of a frame, like 120 Hz capture.
    """
    t = np.arange(n_frames)[:, None, None]
    period = rng.uniform(30.0, 60.0, size=(1, n_joints, 3))
    phase = rng.uniform(0.0, 2.0 * np.pi, size=(1, n_joints, 3))
    amplitude = rng.uniform(0.1, 0.4, size=(1, n_joints, 3))
    drift = np.cumsum(rng.normal(scale=0.005, size=(n_frames, n_joints, 3)), axis=0)
    pos = amplitude * np.sin(2.0 * np.pi * t / period + phase) + drift
    pos[..., 1] += 1.0
    return pos


def clips(lengths: list[int]) -> tuple[np.ndarray, np.ndarray]:
    stops = np.cumsum(lengths)
    return stops - np.asarray(lengths), stops


def move(pos: np.ndarray, theta: float, x0: float, z0: float) -> np.ndarray:
    """The transform T of :mod:`motiongraph.build.distance` applied to (..., 3) points."""
    c, s = np.cos(theta), np.sin(theta)
    out = pos.copy()
    out[..., 0] = pos[..., 0] * c + pos[..., 2] * s + x0
    out[..., 2] = -pos[..., 0] * s + pos[..., 2] * c + z0
    return out


def weighted_sq(p: np.ndarray, q: np.ndarray, w: np.ndarray) -> float:
    return float((w[..., None] * (p - q) ** 2).sum())


def brute_force(p: np.ndarray, q: np.ndarray, w: np.ndarray) -> tuple[float, float, float, float]:
    """min over θ of the objective with x0, z0 solved in closed form for each θ.

    A dense θ grid finds the basin, then bounded Brent refines it: no use of the closed form.
    p, q are (k, J, 3) clouds, w (k, J). Returns (D, theta, x0, z0).
    """
    total = w.sum()

    def solve(theta: float) -> tuple[float, float, float]:
        moved = move(q, theta, 0.0, 0.0)
        x0 = float((w * (p[..., 0] - moved[..., 0])).sum() / total)
        z0 = float((w * (p[..., 2] - moved[..., 2])).sum() / total)
        return weighted_sq(p, move(q, theta, x0, z0), w), x0, z0

    grid = np.linspace(-np.pi, np.pi, 721)
    values = [solve(t)[0] for t in grid]
    t0 = grid[int(np.argmin(values))]
    step = grid[1] - grid[0]
    res = minimize_scalar(
        lambda t: solve(t)[0],
        bounds=(t0 - step, t0 + step),
        method="bounded",
        options={"xatol": 1e-11},
    )
    theta = float(np.angle(np.exp(1j * res.x)))
    d, x0, z0 = solve(theta)
    return d, theta, x0, z0


def window_cloud(pos: np.ndarray, f: windows.WindowFeatures, window: int) -> np.ndarray:
    s = int(f.window_start[window])
    return pos[s : s + f.k]


def naive_minima(
    f: windows.WindowFeatures,
    threshold: float,
    band: int,
    exclude: np.ndarray | None = None,
    clip: np.ndarray | None = None,
) -> set[tuple[int, int]]:
    """Local minima from the whole matrix with the documented neighbour and clip rules."""
    d = distance.distance_matrix(f).astype(np.float64)
    n = f.n_windows
    clip = f.window_clip if clip is None else clip
    padded = np.full((n + 2, n + 2), np.inf)
    padded[1:-1, 1:-1] = d
    exists = {0: np.ones(n, dtype=bool)}
    exists[-1] = np.r_[False, clip[1:] == clip[:-1]]
    exists[1] = np.r_[clip[:-1] == clip[1:], False]
    is_min = d < threshold
    for da in (-1, 0, 1):
        for db in (-1, 0, 1):
            if da == db == 0:
                continue
            neighbour = padded[1 + da : 1 + da + n, 1 + db : 1 + db + n]
            present = exists[da][:, None] & exists[db][None, :]
            is_min &= (d <= neighbour) | ~present
    a, b = np.nonzero(is_min)
    keep = ~((clip[a] == clip[b]) & (np.abs(f.window_start[a] - f.window_start[b]) <= band))
    if exclude is not None:
        keep &= ~exclude[clip[a], clip[b]]
    return set(zip(a[keep].tolist(), b[keep].tolist(), strict=True))


def pair_set(rec: np.ndarray) -> set[tuple[int, int]]:
    return set(zip(rec["a"].tolist(), rec["b"].tolist(), strict=True))
