"""Retargeting across rest poses and names: the BVH conversion of 16_15 onto 16.asf."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.skeleton import make_skeleton
from motiongraph.mocap.bvh import read_bvh
from motiongraph.mocap.load import load_motion
from motiongraph.retarget import retarget
from motiongraph.retarget.jointmap import correspond
from motiongraph.retarget.transfer import rest_alignment
from tests.paths import DATA, MOCAP

CMU16 = MOCAP / "cmu16"
BVH = MOCAP / "bvh" / "16_15.bvh"
#: AMC frames 1-7 and 462 hold left-arm dropouts the BVH converter smoothed over
#: (tests/data/reference_fk/README.md): compare on frames 8-460.
GOOD = slice(7, 460)


@pytest.fixture(scope="module")
def amc():
    return load_motion(CMU16 / "16_15.amc")


@pytest.fixture(scope="module")
def bvh():
    return read_bvh(BVH)


@pytest.fixture(scope="module")
def onto_asf(bvh, amc):
    return retarget(bvh, amc.skeleton)


def distances_cm(a, b, names) -> np.ndarray:
    """(F, K) distances between the joints called ``names`` of two clips, centimetres."""
    pa = a.positions()[:, [a.skeleton.index(n) for n in names]]
    pb = b.positions()[:, [b.skeleton.index(n) for n in names]]
    return np.linalg.norm(pa - pb, axis=-1) * 100


def test_the_bvh_rest_pose_is_not_the_asfs(bvh, amc):
    # BVH: forearm straight down from the elbow; ASF: along +X (arms out)
    assert bvh.skeleton.offsets[bvh.skeleton.index("lwrist")] @ [0, -1, 0] > 0.2
    assert amc.skeleton.offsets[amc.skeleton.index("lwrist")] @ [1, 0, 0] > 0.2
    assert "lhipjoint" not in bvh.skeleton.names


def test_bvh_onto_the_asf_reproduces_the_bvhs_own_pose(onto_asf, bvh):
    # the two skeletons' bones have the same lengths (to 0.02 mm), so the retargeted pose
    # is the BVH's pose: every joint within 0.01 mm in every frame
    assert onto_asf.skeleton.num_joints == 38
    assert distances_cm(onto_asf, bvh, bvh.skeleton.names).max() < 1e-3


def test_bvh_onto_the_asf_agrees_with_the_amcs_own_forward_kinematics(onto_asf, bvh, amc):
    names = bvh.skeleton.names
    err = distances_cm(onto_asf, amc, names)[GOOD]
    raw = distances_cm(bvh, amc, names)[GOOD]
    # as close as the BVH conversion itself is to the AMC (its filter moves distal joints
    # by up to 2.7 cm; 0.11 cm on average)
    assert err.mean() < 0.12 and err.max() < 2.8
    assert np.max(np.abs(err - raw)) < 1e-3


def test_target_joints_without_a_source_stay_at_rest(onto_asf):
    sk = onto_asf.skeleton
    for name in ("lhipjoint", "rhipjoint"):
        rot = onto_asf.rotations[:, sk.index(name)]
        assert np.max(quat.angle_between(rot, quat.identity())) < 1e-12


def test_cmu_bvh_names_reach_the_cmu_skeleton_through_the_shipped_map(amc, bvh):
    renamed = read_bvh(DATA / "16_15_mixamo40.bvh")  # frames 101-140 of 16_15.bvh, renamed
    assert "LeftUpLeg" in renamed.skeleton.names and "lfemur" not in renamed.skeleton.names
    out = retarget(renamed, amc.skeleton)
    same = retarget(bvh.slice(100, 140), amc.skeleton)
    np.testing.assert_allclose(out.positions(), same.positions(), rtol=0, atol=1e-9)
    assert distances_cm(out, amc.slice(100, 140), bvh.skeleton.names).max() < 2.8


def test_a_mixamo_rig_reaches_the_cmu_skeleton(amc):
    # a two-spine-joint Mixamo rig with arms down, built by hand: after retargeting, the
    # CMU skeleton's bones point where the rig's bones point
    names = ["Hips", "Spine", "Spine2", "Neck", "Head", "LeftShoulder", "LeftArm",
             "LeftForeArm", "LeftHand", "RightShoulder", "RightArm", "RightForeArm",
             "RightHand", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg",
             "RightLeg", "RightFoot", "RightToeBase"]
    parents = [-1, 0, 1, 2, 3, 2, 5, 6, 7, 2, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19]
    off = np.array([[0, 1, 0], [0, .1, 0], [0, .3, 0], [0, .1, 0], [0, .1, 0],
                    [.05, .05, 0], [.15, 0, 0], [0, -.3, 0], [0, -.25, 0],
                    [-.05, .05, 0], [-.15, 0, 0], [0, -.3, 0], [0, -.25, 0],
                    [.1, -.05, 0], [0, -.45, 0], [0, -.42, 0], [0, -.05, .12],
                    [-.1, -.05, 0], [0, -.45, 0], [0, -.42, 0], [0, -.05, .12]])
    rig = make_skeleton(names, parents, off)
    f = 5
    rot = quat.identity((f, len(names)))
    # the left forearm turns 0°, 20°, … 80° about the rig's +X at the elbow
    rot[:, names.index("LeftForeArm")] = quat.from_axis_angle(
        np.array([1.0, 0, 0]), np.deg2rad(20.0 * np.arange(f)))
    from motiongraph.core.motion import Motion

    clip = Motion(rig, np.tile([0, 1.0, 0], (f, 1)), rot, 30.0, name="rig")
    out = retarget(clip, amc.skeleton)
    sk = out.skeleton
    pos = out.positions()
    forearm = pos[:, sk.index("lwrist")] - pos[:, sk.index("lradius")]
    forearm /= np.linalg.norm(forearm, axis=1, keepdims=True)
    a = np.deg2rad(20.0 * np.arange(f))
    np.testing.assert_allclose(forearm, np.stack([0 * a, -np.cos(a), -np.sin(a)], 1),
                               atol=1e-9)


def test_the_rest_alignment_turns_the_targets_rest_bones_onto_the_clips(bvh, amc):
    corr = correspond(bvh.skeleton, amc.skeleton)
    align = rest_alignment(bvh.skeleton, amc.skeleton, corr)
    sk = amc.skeleton
    j, child = sk.index("lhumerus"), sk.index("lradius")
    along = quat.mul_vec(align[j], sk.offsets[child])
    along /= np.linalg.norm(along)
    np.testing.assert_allclose(along, [0.0, -1.0, 0.0], atol=1e-6)  # the BVH's arm hangs
