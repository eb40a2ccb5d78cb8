"""Where a retargeted clip stands: the leg-length ratio, the root path scaled, feet on the floor.

The floor rule
--------------
A clip keeps its relation to the floor in proportion. Its *floor height* is the lowest
height any foot joint reaches over the clip (the feet and everything below them: ankles,
toes, toe tips). After retargeting, the clip is moved vertically so that its floor height is
``s`` times the source's, where ``s`` is the leg-length ratio; with ``floor_height`` given
it is moved so that its floor height is that number instead (0 puts the lowest foot joint
on the floor y = 0). The same skeleton is thus left where it was, and a skeleton scaled by
1.1 gives every joint position scaled by 1.1 about the root's floor point.

Example: a source whose toes reach 1.5 cm at their lowest, retargeted onto legs 10 % longer,
has its toes reach 1.65 cm at their lowest.
"""

from __future__ import annotations

import numpy as np

from motiongraph.core import quat
from motiongraph.core.fk import forward_kinematics
from motiongraph.core.skeleton import Skeleton
from motiongraph.retarget.jointmap import Correspondence

#: The canonical leg chains whose lengths give the scale: femur, tibia (hip → knee → ankle).
LEGS = (("lfemur", "ltibia", "lfoot"), ("rfemur", "rtibia", "rfoot"))
#: Canonical foot joints; they and their descendants set the floor height.
FEET = ("lfoot", "rfoot")


def rest_positions(skeleton: Skeleton) -> np.ndarray:
    """World joint positions (J, 3), metres, of the rest pose (every rotation the identity,
    the root at its offset)."""
    j = skeleton.num_joints
    pos, _ = forward_kinematics(skeleton=skeleton, root_positions=skeleton.offsets[:1],
                                rotations=quat.identity((1, j)))
    return pos[0]


def leg_ratio(source: Skeleton, target: Skeleton, corr: Correspondence) -> float:
    """s = target leg length / source leg length, legs = femur + tibia, both sides averaged.

    For a target the humanoid map does not recognise, s is the ratio of the summed rest
    distances of the paired joints from their roots instead.
    """
    ps, pt = rest_positions(source), rest_positions(target)
    src = corr.source_of
    if corr.canonical:
        chains = [[corr.canonical[c] for c in chain] for chain in LEGS]
        t_len = sum(_chain_length(pt, chain) for chain in chains)
        s_len = sum(_chain_length(ps, [int(src[t]) for t in chain]) for chain in chains)
    else:
        paired = np.flatnonzero(src >= 0)
        t_len = float(np.linalg.norm(pt[paired] - pt[0], axis=1).sum())
        s_len = float(np.linalg.norm(ps[src[paired]] - ps[src[0]], axis=1).sum())
    if not (s_len > 0 and t_len > 0):
        return 1.0
    return t_len / s_len


def _chain_length(pos: np.ndarray, chain: list[int]) -> float:
    return float(np.linalg.norm(np.diff(pos[chain], axis=0), axis=1).sum())


def foot_joints(skeleton: Skeleton, feet: list[int]) -> np.ndarray:
    """Indices of ``feet`` and all their descendants, ascending; all joints without feet."""
    if not feet:
        return np.arange(skeleton.num_joints)
    inside = np.zeros(skeleton.num_joints, dtype=bool)
    inside[feet] = True
    for j in range(1, skeleton.num_joints):  # parents come first
        inside[j] |= inside[skeleton.parents[j]]
    return np.flatnonzero(inside)


def scale_root_path(root_positions: np.ndarray, s: float) -> np.ndarray:
    """(F, 3) root positions scaled by ``s`` about the root's first floor point.

    Horizontally about (x₀, z₀) of the first frame, so the clip starts where the source
    starts; vertically about the floor y = 0.
    """
    centre = np.array([root_positions[0, 0], 0.0, root_positions[0, 2]])
    return centre + s * (root_positions - centre)


def lowest_height(skeleton: Skeleton, root_positions: np.ndarray, rotations: np.ndarray,
                  joints: np.ndarray, translations: np.ndarray | None = None) -> float:
    """The lowest height (metres) any of ``joints`` reaches, by forward kinematics of only
    those joints and their ancestors (the legs are a third of a CMU skeleton).

    Parameters
    ----------
    skeleton : Skeleton
    root_positions : (F, 3) metres
    rotations : (F, J, 4) local rotations
    joints : (K,) joint indices
    translations : (F, J, 3) metres, optional per-frame local offsets
    """
    keep = np.zeros(skeleton.num_joints, dtype=bool)
    keep[np.asarray(joints, dtype=np.int64)] = True
    for j in range(skeleton.num_joints - 1, 0, -1):  # children come after parents
        keep[skeleton.parents[j]] |= keep[j]
    idx = np.flatnonzero(keep)
    new = np.full(skeleton.num_joints, -1, dtype=np.int64)
    new[idx] = np.arange(len(idx))
    sub = Skeleton(
        tuple(skeleton.names[j] for j in idx), np.where(idx == 0, -1, new[skeleton.parents[idx]]),
        skeleton.offsets[idx], tuple(skeleton.channels[j] for j in idx),
        tuple(skeleton.rot_orders[j] for j in idx), skeleton.axes[idx], skeleton.end_sites[idx],
    )
    pos, _ = forward_kinematics(skeleton=sub, root_positions=root_positions,
                                rotations=rotations[:, idx],
                                translations=None if translations is None
                                else translations[:, idx])
    return float(pos[:, new[np.asarray(joints, dtype=np.int64)], 1].min())


def floor_height(positions: np.ndarray, feet: np.ndarray) -> float:
    """The lowest height (metres) any of the ``feet`` joints reaches over the clip.

    Parameters
    ----------
    positions : (F, J, 3) world joint positions, metres
    feet : (K,) joint indices
    """
    return float(positions[:, feet, 1].min())
