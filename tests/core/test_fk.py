"""Forward kinematics against independent readers' joint positions, and AMC against BVH.

The reference arrays in ``data/reference_fk`` (see its README) were computed by
CalciferZh/AMCParser (AMC tips, ASF units) and pybvh 0.9.0 (BVH joints, cm) on take 16_15.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.fk import forward_kinematics
from motiongraph.core.skeleton import make_skeleton
from tests.paths import DATA

REF = DATA / "reference_fk"

#: Joints measured to agree to 0.003 cm between the AMC and the BVH conversion.
PROXIMAL = ["root", "lowerback", "upperback", "thorax", "lowerneck", "upperneck",
            "lclavicle", "rclavicle", "lhumerus", "rhumerus", "lfemur", "rfemur"]
#: Frames compared (0-based): AMC frames 8..460; frames 1-7 and 462 have left-arm dropouts.
COMPARED = slice(7, 460)


def names(file: str) -> list[str]:
    return (REF / file).read_text().split()


def test_amc_tips_match_the_reference_reader(amc_16_15, cmu_asf):
    ref = np.load(REF / "amc_16_15_tips.npy") * cmu_asf.length_unit_m  # ASF units to m
    bones = names("amc_16_15_joints.txt")
    sk = amc_16_15.skeleton
    # tip of bone b = start of the first child joint of joint b (its end site for leaves)
    idx = [0] + [sk.children(sk.index(b))[0] for b in bones[1:]]
    pos = amc_16_15.positions()
    assert pos.shape == (471, sk.num_joints, 3)
    assert np.max(np.abs(pos[:, idx] - ref)) < 1e-5


def test_reference_parents_are_our_bone_parents(amc_16_15):
    parents = json.loads((REF / "amc_16_15_parents.json").read_text())
    sk = amc_16_15.skeleton
    for bone, parent in parents.items():
        if bone != "root":
            assert sk.names[sk.parents[sk.index(bone)]] == parent


def test_bvh_joints_match_pybvh(bvh_16_15):
    ref_cm = np.load(REF / "bvh_16_15_joints.npy")
    sk = bvh_16_15.skeleton
    idx = [sk.index(n) for n in names("bvh_16_15_joints.txt")]
    pos_cm = bvh_16_15.positions()[:, idx] * 100
    assert np.max(np.abs(pos_cm - ref_cm)) < 1e-3


def test_amc_and_bvh_of_the_same_take_agree(amc_16_15, bvh_16_15):
    common = [n for n in bvh_16_15.skeleton.names if n in amc_16_15.skeleton.names
              and not bvh_16_15.skeleton.end_sites[bvh_16_15.skeleton.index(n)]]
    assert len(common) == 29
    a = amc_16_15.positions()[COMPARED][:, [amc_16_15.skeleton.index(n) for n in common]]
    b = bvh_16_15.positions()[COMPARED][:, [bvh_16_15.skeleton.index(n) for n in common]]
    err_cm = np.linalg.norm(a - b, axis=-1) * 100  # (453, 29)
    prox = [common.index(n) for n in PROXIMAL]
    assert err_cm[:, prox].mean() <= 0.01
    assert err_cm[:, prox].max() <= 0.01
    assert err_cm.mean() <= 0.5
    assert err_cm.max() <= 3.0


def test_two_joint_chain_has_the_known_pose():
    sk = make_skeleton(["a", "b", "b_end"], [-1, 0, 1],
                       np.array([[0, 0, 0], [1.0, 0, 0], [1.0, 0, 0]]),
                       end_sites=[False, False, True])
    rot = quat.identity((1, 3))
    rot[0, 0] = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 2)  # +X to +Y
    rot[0, 1] = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 2)  # then to -X
    pos, world = forward_kinematics(skeleton=sk, root_positions=np.array([[0.0, 0.0, 1.0]]),
                                    rotations=rot)
    np.testing.assert_allclose(pos[0], [[0, 0, 1], [0, 1, 1], [-1, 1, 1]], atol=1e-12)
    half_turn = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi)
    assert quat.angle_between(world[0, 2], half_turn) < 1e-7


def test_batched_frames_equal_single_frames(amc_16_15):
    pos = amc_16_15.positions()
    one = amc_16_15.slice(100, 101).positions()
    np.testing.assert_array_equal(one[0], pos[100])


def test_fk_needs_a_motion_or_its_parts():
    with pytest.raises(TypeError, match="needs a Motion"):
        forward_kinematics()
