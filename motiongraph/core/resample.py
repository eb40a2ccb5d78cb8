"""Resampling a clip to another frame rate: slerp for rotations, lerp for positions."""

from __future__ import annotations

import numpy as np

from motiongraph.core import quat
from motiongraph.core.motion import Motion


def resample(motion: Motion, fps: float) -> Motion:
    """The clip sampled at ``fps`` frames per second over the same time span.

    New frame k is at t = k / fps for t in [0, duration]; the last new frame is the last one
    that fits (it is the original last frame when the durations divide evenly). Rotations
    are slerped along the shorter arc and root positions are interpolated linearly.

    Parameters
    ----------
    motion : Motion
    fps : float
        Target rate, > 0.

    Returns
    -------
    Motion
        With ``floor(duration · fps + 1e-9) + 1`` frames. The raw file numbers are dropped.

    Examples
    --------
    A 120 Hz clip of 471 frames lasts 470/120 = 3.9167 s; at 30 Hz it has 118 frames,
    frame k of which is original frame 4k.
    """
    if not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    if abs(fps - motion.fps) < 1e-12:
        return motion
    n_old = motion.num_frames
    n_new = int(np.floor(motion.duration * fps + 1e-9)) + 1
    src = np.arange(n_new) * (motion.fps / fps)  # fractional source frame of each new frame
    src = np.minimum(src, n_old - 1)
    i0 = np.floor(src + 1e-9).astype(np.int64)
    i0 = np.clip(i0, 0, n_old - 1)
    i1 = np.minimum(i0 + 1, n_old - 1)
    a = np.clip(src - i0, 0.0, 1.0)
    root = motion.root_positions[i0] * (1 - a[:, None]) + motion.root_positions[i1] * a[:, None]
    rot = quat.slerp(motion.rotations[i0], motion.rotations[i1], a[:, None])
    trans = None
    if motion.translations is not None:
        t0, t1 = motion.translations[i0], motion.translations[i1]
        trans = t0 * (1 - a[:, None, None]) + t1 * a[:, None, None]
    return Motion(
        skeleton=motion.skeleton,
        root_positions=root,
        rotations=rot,
        fps=float(fps),
        translations=trans,
        name=motion.name,
        raw=None,
    )
