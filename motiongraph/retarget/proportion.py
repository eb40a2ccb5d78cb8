"""Same-topology retargeting: the clip's local rotations on the target's bone lengths.

For skeletons with the same joints, parents and (nearly) the same rest directions, such as
any two CMU subjects: each joint keeps its local rotation, and the target's offsets give the
lengths. Where the clip stands (root path scaled by the leg ratio, feet on the floor) is
:mod:`motiongraph.retarget.ground`'s.
"""

from __future__ import annotations

import numpy as np

from motiongraph.core.motion import Motion
from motiongraph.core.skeleton import Skeleton

#: Largest angle (degrees) between the rest directions of corresponding bones for which
#: local rotations are kept. CMU subjects differ by up to 18° (the shoulder offsets of
#: subject 49 against 16); a T-pose against an A-pose differs by about 45°.
MAX_REST_ANGLE_DEG = 30.0


def rest_angles_deg(source: Skeleton, target: Skeleton) -> np.ndarray:
    """(J - 1,) angles in degrees between the rest offsets of the non-root joints (0 where
    either offset has no length). The skeletons must have the same joints in the same order.
    """
    a, b = source.offsets[1:], target.offsets[1:]
    na, nb = np.linalg.norm(a, axis=1), np.linalg.norm(b, axis=1)
    ok = (na > 1e-9) & (nb > 1e-9)
    cos = np.ones(len(a))
    cos[ok] = np.einsum("ij,ij->i", a[ok], b[ok]) / (na[ok] * nb[ok])
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def same_topology(source: Skeleton, target: Skeleton,
                  max_angle_deg: float = MAX_REST_ANGLE_DEG) -> bool:
    """Whether local rotations carry over: the same joint names and parents, in the same
    order, and corresponding rest offsets within ``max_angle_deg`` of each other."""
    if source.names != target.names or not np.array_equal(source.parents, target.parents):
        return False
    return bool(np.all(rest_angles_deg(source, target) <= max_angle_deg))


def proportion_rotations(motion: Motion) -> np.ndarray:
    """The clip's local rotations for a same-topology target, (F, J, 4).

    They are the clip's own (the joints are the same, in the same order); a copy, so that
    the result shares no array with the source.
    """
    return np.array(motion.rotations, dtype=np.float64)
