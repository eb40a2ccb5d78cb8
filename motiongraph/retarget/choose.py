"""The public entry: a clip onto a target skeleton, by the method its skeletons allow.

Same joints, parents and rest directions (CMU subjects): local rotations are kept
(:mod:`~motiongraph.retarget.proportion`). Anything else (other names, other joints, other
rest poses): world rotations relative to each rig's rest pose
(:mod:`~motiongraph.retarget.transfer`) through the joint correspondence of
:mod:`~motiongraph.retarget.jointmap`. Both then scale the root path by the leg ratio and
apply the floor rule of :mod:`~motiongraph.retarget.ground`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from motiongraph.core.motion import Motion
from motiongraph.core.skeleton import Skeleton
from motiongraph.retarget import ground
from motiongraph.retarget.jointmap import JointMap, correspond
from motiongraph.retarget.proportion import proportion_rotations, same_topology
from motiongraph.retarget.transfer import transfer

Method = Literal["auto", "proportion", "transfer"]


def keeps_local_rotations(source: Skeleton, target: Skeleton, joint_map: JointMap | None = None,
                          method: Method = "auto") -> bool:
    """Whether :func:`retarget` keeps the clip's local rotations (same topology, no map) or
    transfers world rotations. Transferred rotations turn about any axis, also about axes
    a target bone has no rotation channel for."""
    return method == "proportion" or (
        method == "auto" and joint_map is None and same_topology(source, target))


def retarget(
    motion: Motion,
    target: Skeleton,
    joint_map: JointMap | None = None,
    *,
    floor_height: float | None = None,
    method: Method = "auto",
    target_label: str = "the target skeleton",
) -> Motion:
    """The clip ``motion`` on the ``target`` skeleton.

    Parameters
    ----------
    motion : Motion
        Any clip (F frames on its own skeleton).
    target : Skeleton
        The skeleton to put it on (J joints).
    joint_map : JointMap, optional
        Which clip joint drives which target joint; default: identical names and the
        shipped humanoid map (:mod:`motiongraph.retarget.jointmap`).
    floor_height : float, metres, optional
        Put the lowest foot joint of the clip at this height. Default: keep the clip's
        floor height in proportion (the source's times the leg ratio); see
        :mod:`motiongraph.retarget.ground`.
    method : {"auto", "proportion", "transfer"}
        "auto" keeps local rotations when the skeletons have the same topology
        (:func:`~motiongraph.retarget.proportion.same_topology`) and no joint map is given,
        and transfers world rotations otherwise.
    target_label : str
        How messages name the target (its file name).

    Returns
    -------
    Motion
        F frames on ``target`` at the clip's rate and name, without per-frame bone
        translations; every bone has the target's length.

    Raises
    ------
    FormatError
        A joint map naming joints either skeleton lacks, or target joints the clip cannot
        drive (each named; see :func:`~motiongraph.retarget.jointmap.correspond`).

    Examples
    --------
    The same skeleton gives the clip back; a skeleton 10 % larger gives every joint 10 %
    farther from the root's first floor point:

    >>> big = retarget(walk, walk.skeleton.scaled(1.1))  # doctest: +SKIP
    """
    source = motion.skeleton
    label = motion.name or "the clip"
    corr = correspond(source, target, joint_map, source_label=label, target_label=target_label)
    s = ground.leg_ratio(source, target, corr)
    if keeps_local_rotations(source, target, joint_map, method):
        rotations = proportion_rotations(motion)
        root_path = motion.root_positions
    else:
        rotations, root_path = transfer(motion, target, corr)
    root = ground.scale_root_path(np.asarray(root_path, dtype=np.float64), s)
    t_feet = [corr.canonical[c] for c in ground.FEET if c in corr.canonical]
    height = ground.lowest_height(target, root, rotations, ground.foot_joints(target, t_feet))
    if floor_height is None:
        s_feet = [int(corr.source_of[t]) for t in t_feet]
        floor_height = s * ground.lowest_height(source, motion.root_positions, motion.rotations,
                                                ground.foot_joints(source, s_feet),
                                                motion.translations)
    root[:, 1] += floor_height - height
    return Motion(skeleton=target, root_positions=root, rotations=rotations, fps=motion.fps,
                  name=motion.name)
