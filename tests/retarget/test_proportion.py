"""Same-topology retargeting: identity, a scaled skeleton, another CMU subject."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.mocap.load import load_motion
from motiongraph.retarget import retarget
from motiongraph.retarget.ground import foot_joints
from motiongraph.retarget.proportion import same_topology
from tests.paths import DATA, MOCAP

CMU16 = MOCAP / "cmu16"
FEET = ("lfoot", "ltoes", "ltoes_end", "rfoot", "rtoes", "rtoes_end")


@pytest.fixture(scope="module")
def walk16():
    """The first 240 frames of 16_15 (walk)."""
    return load_motion(CMU16 / "16_15.amc").slice(0, 240)


@pytest.fixture(scope="module")
def walk127():
    """60 frames of subject 127's walk 127_03 (tests/data)."""
    return load_motion(DATA / "127_03_walk60.amc", DATA / "127.asf")


def bone_lengths(motion) -> np.ndarray:
    """(F, J - 1) distances of each joint from its parent, metres."""
    pos = motion.positions()
    par = motion.skeleton.parents[1:]
    return np.linalg.norm(pos[:, 1:] - pos[:, par], axis=-1)


def floor(motion) -> float:
    sk = motion.skeleton
    return float(motion.positions()[:, [sk.index(n) for n in FEET], 1].min())


def test_the_same_skeleton_gives_the_clip_back(walk16):
    out = retarget(walk16, walk16.skeleton)
    assert out.skeleton is walk16.skeleton and out.fps == walk16.fps
    np.testing.assert_allclose(out.positions(), walk16.positions(), rtol=0, atol=1e-9)


def test_a_scaled_skeleton_scales_the_clip_about_the_roots_floor_point(walk16):
    big = walk16.skeleton.scaled(1.1)
    out = retarget(walk16, big)
    centre = np.array([walk16.root_positions[0, 0], 0.0, walk16.root_positions[0, 2]])
    np.testing.assert_allclose(out.positions(), centre + 1.1 * (walk16.positions() - centre),
                               rtol=0, atol=1e-9)
    rest = np.linalg.norm(big.offsets[1:], axis=1)
    np.testing.assert_allclose(bone_lengths(out), np.broadcast_to(rest, (240, len(rest))),
                               rtol=0, atol=1e-12)


def test_cmu_subjects_share_a_topology_with_rest_directions_close_enough(walk16, walk127):
    assert same_topology(walk127.skeleton, walk16.skeleton)
    assert not same_topology(walk127.skeleton, walk16.skeleton, max_angle_deg=5.0)


def test_another_subject_gets_the_targets_bone_lengths_in_every_frame(walk127, walk16):
    target = walk16.skeleton
    out = retarget(walk127, target)
    assert out.skeleton is target and out.num_frames == 60
    rest = np.linalg.norm(target.offsets[1:], axis=1)
    assert np.max(np.abs(bone_lengths(out) - rest)) < 1e-12
    # local rotations are the clip's own
    np.testing.assert_array_equal(out.rotations, walk127.rotations)


def test_another_subjects_feet_keep_their_floor_in_proportion(walk127, walk16):
    target = walk16.skeleton
    s = (np.linalg.norm(target.offsets[[3, 4, 9, 10]], axis=1).sum()
         / np.linalg.norm(walk127.skeleton.offsets[[3, 4, 9, 10]], axis=1).sum())
    out = retarget(walk127, target)
    assert floor(out) == pytest.approx(s * floor(walk127), abs=1e-9)
    # the root path scales by the leg ratio about its first floor point
    step = out.root_positions[-1, [0, 2]] - out.root_positions[0, [0, 2]]
    src_step = walk127.root_positions[-1, [0, 2]] - walk127.root_positions[0, [0, 2]]
    np.testing.assert_allclose(step, s * src_step, rtol=1e-12)
    np.testing.assert_allclose(out.root_positions[0, [0, 2]], walk127.root_positions[0, [0, 2]])


def test_floor_height_puts_the_lowest_foot_joint_there(walk127, walk16):
    on_floor = retarget(walk127, walk16.skeleton, floor_height=0.0)
    assert floor(on_floor) == pytest.approx(0.0, abs=1e-12)
    raised = retarget(walk127, walk16.skeleton, floor_height=0.02)
    assert floor(raised) == pytest.approx(0.02, abs=1e-12)
    np.testing.assert_allclose(raised.root_positions - on_floor.root_positions,
                               np.broadcast_to([0.0, 0.02, 0.0], (60, 3)), atol=1e-12)


def test_foot_joints_are_the_feet_and_everything_below_them(walk16):
    sk = walk16.skeleton
    feet = foot_joints(sk, [sk.index("lfoot"), sk.index("rfoot")])
    assert [sk.names[j] for j in feet] == list(FEET)
