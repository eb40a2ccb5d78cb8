"""Foot contacts and leg chains: which joints are the feet, and when they are planted."""

from __future__ import annotations

import numpy as np
from scipy.ndimage import median_filter

from motiongraph.core.skeleton import Skeleton


def leg_chains(skeleton: Skeleton) -> np.ndarray:
    """The two legs as joint chains (hip, knee, ankle, toe, toe tip), left leg first.

    Found from the skeleton's shape, not its names: the two lowest end sites at rest are
    the toe tips; walking up their parents gives toe, ankle, knee and hip. The left leg is
    the one on +X (facing +Z with Y up, +X is the character's left).

    Returns
    -------
    (2, 5) int64 joint indices

    Raises
    ------
    ValueError
        When the skeleton has no two legs of at least five joints.
    """
    rest = _rest_positions(skeleton)
    ends = np.flatnonzero(skeleton.end_sites)
    if len(ends) < 2:
        raise ValueError("the skeleton has fewer than two end sites, so no legs to find")
    lowest = ends[np.argsort(rest[ends, 1])[:2]]
    chains = []
    for tip in lowest:
        chain = [int(tip)]
        while len(chain) < 5 and skeleton.parents[chain[-1]] > 0:
            chain.append(int(skeleton.parents[chain[-1]]))
        if len(chain) < 5:
            raise ValueError("a leg has fewer than five joints from hip to toe tip")
        chains.append(chain[::-1])
    chains.sort(key=lambda c: -rest[c[-1], 0])
    return np.array(chains, dtype=np.int64)


def foot_contacts(
    positions: np.ndarray,
    starts: np.ndarray,
    stops: np.ndarray,
    fps: float,
    feet: np.ndarray,
    speed_max: float = 0.15,
    height_max: float | None = None,
    filter_s: float = 0.05,
) -> np.ndarray:
    """Planted flags for each foot in each frame.

    A foot is planted when its toe joint moves slower than ``speed_max`` m/s horizontally
    and is low, after a median filter (a majority vote) over about ``filter_s`` seconds.

    Parameters
    ----------
    positions : (F, J, 3) world positions, metres
    starts, stops : (C,) clip bounds in frames
    fps : float
    feet : (2,) joint indices of the toes (left, right)
    speed_max : float, m/s
    height_max : float, metres, optional
        Default: 6 cm above the lowest height the toe reaches in the clip.
    filter_s : float, seconds

    Returns
    -------
    (F, 2) bool
    """
    f = positions.shape[0]
    out = np.zeros((f, 2), dtype=bool)
    size = max(3, round(filter_s * fps) | 1)
    for a, b in zip(starts, stops, strict=True):
        if b - a < 2:
            continue
        for side, joint in enumerate(feet):
            p = positions[a:b, joint]
            v = np.zeros(b - a)
            v[1:] = np.linalg.norm(np.diff(p[:, [0, 2]], axis=0), axis=1) * fps
            v[0] = v[1]
            h_lim = (p[:, 1].min() + 0.06) if height_max is None else height_max
            planted = (v < speed_max) & (p[:, 1] < h_lim)
            out[a:b, side] = median_filter(planted.astype(np.uint8), size=size, mode="nearest") > 0
    return out


def _rest_positions(skeleton: Skeleton) -> np.ndarray:
    pos = np.zeros((skeleton.num_joints, 3))
    for j in range(1, skeleton.num_joints):
        pos[j] = pos[skeleton.parents[j]] + skeleton.offsets[j]
    return pos
