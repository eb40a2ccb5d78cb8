"""Retargeting across rest poses and topologies: world rotations relative to each rig's rest.

For each paired target joint j, driven by clip joint s(j),

    W_t(j) = W_s(s(j)) · A(j),    L_t(j) = W_t(parent(j))⁻¹ · W_t(j),

where W are world rotations and A(j) is the fixed *rest alignment*: the rotation that turns
the target's rest bone directions at j onto the clip's (A(j) = W_s,rest⁻¹ · W_t,rest in the
notation of rest frames built on the bones; here every rig's rest pose has identity local
rotations, so its bone directions are its offsets). A target bone then points where the
clip's bone points in every frame, whatever either rig's rest pose (a T-pose against arms
down). Target joints with no partner keep their rest local rotation; a joint of the clip
with no partner (an extra spine joint) only contributes through its children's world
rotations.

The bone directions at j are the rest vectors from j to its nearest paired descendants
(through unpaired joints; a descendant at j's own position is looked through to its own
descendants). Two or more independent directions fix A(j) by Wahba's least squares
(``scipy.spatial.transform.Rotation.align_vectors``); one direction fixes it as the smallest
rotation onto it, which keeps the twist about the bone; a joint without directions (a leaf)
takes its nearest paired ancestor's alignment.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from motiongraph.core import quat
from motiongraph.core.fk import forward_kinematics
from motiongraph.core.motion import Motion
from motiongraph.core.skeleton import Skeleton
from motiongraph.retarget.ground import rest_positions
from motiongraph.retarget.jointmap import Correspondence

#: Rest vectors shorter than this (metres) give no direction.
MIN_BONE_M = 1e-6
#: Directions whose second singular value is below this fraction of the first are one
#: direction (collinear): the twist about it is left to the smallest rotation.
COLLINEAR = 1e-3


def rest_alignment(source: Skeleton, target: Skeleton, corr: Correspondence) -> np.ndarray:
    """A(j) for every target joint, (J_target, 4) unit quaternions (identity where unpaired).

    See the module docstring for the directions used.
    """
    ps, pt = rest_positions(source), rest_positions(target)
    src = corr.source_of
    jt = target.num_joints
    nearest = _nearest_paired_descendants(target, src)
    align = quat.identity((jt,))
    has = np.zeros(jt, dtype=bool)
    for j in range(jt):
        if src[j] < 0:
            continue
        a, b = [], []  # clip directions, target directions
        todo = list(nearest[j])
        while todo:
            d = todo.pop()
            vt = pt[d] - pt[j]
            if np.linalg.norm(vt) < MIN_BONE_M:
                todo.extend(nearest[d])
                continue
            vs = ps[src[d]] - ps[src[j]]
            if np.linalg.norm(vs) < MIN_BONE_M:
                continue
            a.append(vs / np.linalg.norm(vs))
            b.append(vt / np.linalg.norm(vt))
        if a:
            align[j] = _align(np.array(a), np.array(b))
            has[j] = True
    for j in range(1, jt):  # parents first: leaves take their nearest paired ancestor's
        if not has[j]:
            align[j] = align[target.parents[j]]
    return align


def _align(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The rotation (4,) turning unit directions ``b`` (K, 3) onto ``a`` (K, 3)."""
    if len(a) > 1:
        sv = np.linalg.svd(b, compute_uv=False)
        sa = np.linalg.svd(a, compute_uv=False)
        if sv[1] > COLLINEAR * sv[0] and sa[1] > COLLINEAR * sa[0]:
            rot, _ = Rotation.align_vectors(a, b)
            return quat.from_matrix(rot.as_matrix())
    return _smallest_rotation(a.mean(axis=0), b.mean(axis=0))


def _smallest_rotation(to: np.ndarray, frm: np.ndarray) -> np.ndarray:
    """The rotation (4,) of least angle turning direction ``frm`` onto ``to``."""
    u = frm / np.linalg.norm(frm)
    v = to / np.linalg.norm(to)
    w = 1.0 + float(u @ v)
    if w < 1e-12:
        # opposite directions: half a turn about any axis perpendicular to u
        axis = np.cross(u, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(u, [0.0, 1.0, 0.0])
        return quat.from_axis_angle(axis / np.linalg.norm(axis), np.pi)
    return quat.normalize(np.concatenate([[w], np.cross(u, v)]))


def _nearest_paired_descendants(skeleton: Skeleton, source_of: np.ndarray) -> list[list[int]]:
    """For each joint, its paired descendants with no paired joint in between."""
    j = skeleton.num_joints
    # the nearest paired ancestor of each joint (-1: none)
    anc = np.full(j, -1, dtype=np.int64)
    for k in range(1, j):
        p = int(skeleton.parents[k])
        anc[k] = p if source_of[p] >= 0 else anc[p]
    out: list[list[int]] = [[] for _ in range(j)]
    for k in range(1, j):
        if source_of[k] >= 0 and anc[k] >= 0:
            out[anc[k]].append(k)
    # for an unpaired joint, the nearest paired joints below it (used to look through it)
    for k in range(j - 1, 0, -1):
        if source_of[k] < 0:
            continue
        p = int(skeleton.parents[k])
        while p >= 0 and source_of[p] < 0:
            out[p].append(k)
            p = int(skeleton.parents[p])
    return out


def transfer(motion: Motion, target: Skeleton, corr: Correspondence,
             alignment: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The clip's motion as target local rotations, and the driving joint's world path.

    Parameters
    ----------
    motion : Motion
        The clip, on its own skeleton.
    target : Skeleton
    corr : Correspondence
        From :func:`motiongraph.retarget.jointmap.correspond`; the target root is paired.
    alignment : (J_target, 4), optional
        :func:`rest_alignment` of the two skeletons, if already computed.

    Returns
    -------
    rotations : (F, J_target, 4) float64
        Local rotations of the target (unit, w first).
    root_path : (F, 3) float64, metres
        World positions of the clip joint that drives the target's root (before scaling).
    """
    if alignment is None:
        alignment = rest_alignment(motion.skeleton, target, corr)
    pos_s, world_s = forward_kinematics(motion)
    src = corr.source_of
    paired = np.flatnonzero(src >= 0)
    f, jt = motion.num_frames, target.num_joints
    world = np.empty((f, jt, 4))
    world[:, paired] = quat.mul(world_s[:, src[paired]], alignment[paired])
    for j in np.flatnonzero(src < 0):  # rest local rotation (parents come first)
        world[:, j] = world[:, target.parents[j]] if j > 0 else quat.identity((f,))
    local = np.empty_like(world)
    local[:, 0] = world[:, 0]
    local[:, 1:] = quat.inv_mul(world[:, target.parents[1:]], world[:, 1:])
    local[:, target.end_sites] = quat.identity((1,))
    return quat.normalize(local), pos_s[:, src[0]]
