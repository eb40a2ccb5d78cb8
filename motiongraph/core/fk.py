"""Forward kinematics: local rotations to world joint positions and rotations.

Loops over joints (parents first) and vectorises over frames.
"""

from __future__ import annotations

import numpy as np

from motiongraph.core import quat
from motiongraph.core.motion import Motion
from motiongraph.core.skeleton import Skeleton


def forward_kinematics(
    motion: Motion | None = None,
    *,
    skeleton: Skeleton | None = None,
    root_positions: np.ndarray | None = None,
    rotations: np.ndarray | None = None,
    translations: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """World joint positions and rotations.

    Either pass a :class:`~motiongraph.core.motion.Motion`, or its parts by keyword.

    Parameters
    ----------
    motion : Motion, optional
    skeleton : Skeleton
    root_positions : (F, 3) metres
    rotations : (F, J, 4) local unit quaternions
    translations : (F, J, 3) metres, optional per-frame local offsets

    Returns
    -------
    positions : (F, J, 3) float64, metres
    world_rotations : (F, J, 4) float64

    Notes
    -----
    ``pos[j] = pos[parent] + R[parent] · offset[j]`` and ``R[j] = R[parent] · q[j]``;
    the root is at ``root_positions`` with rotation ``q[0]``.
    """
    if motion is not None:
        skeleton = motion.skeleton
        root_positions = motion.root_positions
        rotations = motion.rotations
        translations = motion.translations
    if skeleton is None or root_positions is None or rotations is None:
        raise TypeError("forward_kinematics needs a Motion or skeleton, root_positions, rotations")
    f, j = rotations.shape[:2]
    parents = skeleton.parents
    offsets = skeleton.offsets
    pos = np.empty((f, j, 3))
    rot = np.empty((f, j, 4))
    pos[:, 0] = root_positions
    rot[:, 0] = rotations[:, 0]
    identity_rot = _identity_mask(rotations)
    for k in range(1, j):
        p = parents[k]
        off = offsets[k] if translations is None else translations[:, k]
        pos[:, k] = pos[:, p] + quat.mul_vec(rot[:, p], off)
        rot[:, k] = rot[:, p] if identity_rot[k] else quat.mul(rot[:, p], rotations[:, k])
    return pos, rot


def _identity_mask(rotations: np.ndarray) -> np.ndarray:
    """(J,) True for joints whose rotation is the identity in every frame (end sites)."""
    return np.all(rotations[..., 0] == 1.0, axis=0)
