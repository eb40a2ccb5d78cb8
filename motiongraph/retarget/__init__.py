"""Retargeting: clips of other skeletons onto one target skeleton.

``retarget(motion, target, joint_map=None) -> Motion`` (:mod:`~motiongraph.retarget.choose`);
joint maps and the shipped humanoid map in :mod:`~motiongraph.retarget.jointmap`. This
package imports :mod:`motiongraph.core` only (and is imported by the build side and the
command-line tools, never by ``core``, ``mocap`` or ``runtime``).
"""

from motiongraph.retarget.choose import retarget
from motiongraph.retarget.jointmap import JointMap, read_joint_map

__all__ = ["JointMap", "read_joint_map", "retarget"]
