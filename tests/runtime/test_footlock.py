"""Foot locking: planted feet stay put while the input slides, let go past the radius and
blend out smoothly; single-pose FK; real data gets less foot skate, not more."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.contacts import foot_contacts, leg_chains
from motiongraph.core.fk import forward_kinematics
from motiongraph.core.resample import resample
from motiongraph.core.skeleton import make_skeleton
from motiongraph.runtime.footlock import FootLocker, fk_pose
from motiongraph.sim.quality import foot_skate

FPS = 30.0
BEND = np.radians(20.0)  # thighs forward, shins back: the knees point forward (+Z)
X = np.array([1.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def legs():
    """A 13-joint figure: root, two legs of hip-knee-ankle-toe-tip, spine and head."""
    names = ["root", "lhip", "lknee", "lankle", "ltoe", "ltoe_end",
             "rhip", "rknee", "rankle", "rtoe", "rtoe_end", "spine", "head"]
    parents = [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9, 0, 11]
    offsets = [[0, 0, 0], [0.1, 0, 0], [0, -0.42, 0], [0, -0.42, 0], [0, -0.05, 0.12],
               [0, 0, 0.05], [-0.1, 0, 0], [0, -0.42, 0], [0, -0.42, 0], [0, -0.05, 0.12],
               [0, 0, 0.05], [0, 0.2, 0], [0, 0.3, 0]]
    ends = [n.endswith("_end") or n == "head" for n in names]
    return make_skeleton(names, parents, np.array(offsets, dtype=float), end_sites=ends)


def standing(skeleton):
    """Rotations with both knees bent by 2·BEND and the feet flat; root height that puts
    the toes on the floor."""
    rot = quat.identity((skeleton.num_joints,))
    for hip, knee, ankle in ((1, 2, 3), (6, 7, 8)):
        rot[hip] = quat.from_axis_angle(X, -BEND)
        rot[knee] = quat.from_axis_angle(X, 2 * BEND)
        rot[ankle] = quat.from_axis_angle(X, -BEND)
    height = 2 * 0.42 * np.cos(BEND) + 0.05
    return rot, height


def slide(skeleton, locker, frames, speed, contact=lambda f: True, bob=0.0):
    """Play the standing pose sliding forward at ``speed`` m/s; return per-frame input and
    output positions, output rotations and lock flags."""
    rot, height = standing(skeleton)
    ins, outs, rots, locked = [], [], [], []
    for f in range(frames):
        root = np.array([0.0, height + bob * np.sin(f), speed * f / FPS])
        flags = np.array([contact(f), contact(f)])
        r, pos = locker.apply(root, rot, flags, 1.0 / FPS)
        ins.append(fk_pose(skeleton, root, rot)[0])
        outs.append(pos)
        rots.append(r)
        locked.append(locker.locked.copy())
    return np.array(ins), np.array(outs), np.array(rots), np.array(locked)


def test_planted_ankle_stays_within_a_millimetre_while_the_input_slides(legs):
    locker = FootLocker(legs, leg_chains(legs))
    ins, outs, _, locked = slide(legs, locker, 12, speed=0.5)
    assert locked.all()
    for ankle in (3, 8):
        assert np.linalg.norm(ins[-1, ankle] - ins[0, ankle]) > 0.15  # the input slid
        assert np.max(np.linalg.norm(outs[:, ankle] - outs[0, ankle], axis=1)) < 1e-3
    for toe in (4, 9):
        assert np.max(np.linalg.norm(outs[:, toe] - outs[0, toe], axis=1)) < 1e-3


def test_locked_foot_keeps_the_data_height_and_world_orientation(legs):
    locker = FootLocker(legs, leg_chains(legs), pivot="ankle")
    ins, outs, rots, locked = slide(legs, locker, 10, speed=0.3, bob=0.01)
    assert locked.all()
    np.testing.assert_allclose(outs[:, 3, 1], ins[:, 3, 1], atol=1e-12)  # height: data's
    np.testing.assert_allclose(outs[:, 3, [0, 2]] - outs[0, 3, [0, 2]], 0.0, atol=1e-9)
    rot, height = standing(legs)
    for f in (3, 9):
        root = np.array([0.0, height + 0.01 * np.sin(f), 0.3 * f / FPS])
        _, w_in = fk_pose(legs, root, rot)
        _, w_out = fk_pose(legs, root, rots[f])
        np.testing.assert_allclose(w_out[[3, 4, 8, 9]], w_in[[3, 4, 8, 9]], atol=1e-12)
        assert not np.allclose(w_out[2], w_in[2])  # the knee did move


def test_output_positions_are_the_fk_of_the_output_rotations(legs):
    locker = FootLocker(legs, leg_chains(legs))
    _, outs, rots, _ = slide(legs, locker, 30, speed=0.5)
    _, height = standing(legs)
    roots = np.column_stack([np.zeros(30), np.full(30, height), 0.5 * np.arange(30) / FPS])
    pos, _ = forward_kinematics(skeleton=legs, root_positions=roots, rotations=rots)
    np.testing.assert_allclose(pos, outs, atol=1e-12)
    bones = np.linalg.norm(outs[:, 1:] - outs[:, legs.parents[1:]], axis=-1)
    np.testing.assert_allclose(bones, np.broadcast_to(bones[0], bones.shape), atol=1e-12)


def test_lock_lets_go_once_the_input_is_beyond_the_unlock_radius(legs):
    locker = FootLocker(legs, leg_chains(legs), unlock_radius=0.2)
    ins, outs, _, locked = slide(legs, locker, 40, speed=0.5)
    slid = 0.5 * np.arange(40) / FPS  # lock − input distance while locked
    first_free = int(np.argmax(~locked[:, 0]))
    assert slid[first_free - 1] <= 0.2 < slid[first_free]
    assert not locked[first_free:].any()  # no new lock without a new contact
    assert np.max(np.abs(outs[-1] - ins[-1])) < 1e-3  # caught up with the input


def test_release_blends_out_without_a_jump(legs):
    halflife = 0.05
    locker = FootLocker(legs, leg_chains(legs), blend_halflife=halflife)
    ins, outs, _, locked = slide(legs, locker, 45, speed=0.5)
    first_free = int(np.argmax(~locked[:, 0]))
    offset = np.linalg.norm(outs[first_free - 1, 3] - ins[first_free - 1, 3])  # ≈ 0.2 m
    steps = np.linalg.norm(np.diff(outs[:, 3], axis=0), axis=1)
    # a hard release would jump by the whole offset in one frame
    assert np.max(steps) < 0.45 * offset
    # critically damped: the foot catches up without passing the input
    behind = ins[first_free:, 3, 2] - outs[first_free:, 3, 2]
    assert np.all(behind > -1e-9)
    after = first_free + int(np.ceil(10 * halflife * FPS))
    assert np.max(np.abs(behind[after - first_free:])) < 1e-3


def test_contact_end_releases_the_lock_and_blends_out(legs):
    locker = FootLocker(legs, leg_chains(legs))
    ins, outs, _, locked = slide(legs, locker, 30, speed=0.5, contact=lambda f: f < 6)
    assert locked[:6].all() and not locked[6:].any()
    offset = np.linalg.norm(outs[5, 3] - ins[5, 3])
    steps = np.linalg.norm(np.diff(outs[:, 3], axis=0), axis=1)
    assert offset > 0.05 and np.max(steps) < 0.5 * offset + 0.5 / FPS
    assert np.max(np.abs(outs[-1] - ins[-1])) < 1e-4


def test_new_contact_during_a_blend_out_locks_where_the_foot_is_drawn(legs):
    locker = FootLocker(legs, leg_chains(legs))
    _, outs, _, locked = slide(legs, locker, 12, speed=0.5, contact=lambda f: f < 5 or f > 6)
    assert locked[7:].all()
    steps = np.linalg.norm(np.diff(outs[:, 3], axis=0), axis=1)
    assert np.max(steps[7:]) < 1e-3  # locked again, from where the foot was
    assert np.max(steps) < 0.1


def test_no_contact_leaves_the_pose_as_it_is(legs):
    locker = FootLocker(legs, leg_chains(legs))
    ins, outs, rots, locked = slide(legs, locker, 10, speed=0.5, contact=lambda f: False)
    rot, _ = standing(legs)
    assert not locked.any()
    np.testing.assert_array_equal(rots, np.broadcast_to(rot, rots.shape))
    np.testing.assert_allclose(outs, ins, atol=0)


def test_reset_forgets_locks(legs):
    locker = FootLocker(legs, leg_chains(legs))
    slide(legs, locker, 5, speed=0.5)
    locker.reset()
    assert not locker.locked.any()
    np.testing.assert_array_equal(locker.corrections, np.zeros((2, 3)))


def test_bad_leg_chains_raise(legs):
    with pytest.raises(ValueError, match=r"\(2, 5\)"):
        FootLocker(legs, np.zeros((2, 4), dtype=int))
    with pytest.raises(ValueError, match="is not a child"):
        FootLocker(legs, np.array([[1, 2, 3, 4, 5], [6, 7, 8, 4, 10]]))
    with pytest.raises(ValueError, match="pivot"):
        FootLocker(legs, leg_chains(legs), pivot="heel")


def test_fk_pose_matches_forward_kinematics_on_random_poses(amc_16_15):
    sk = amc_16_15.skeleton
    rng = np.random.default_rng(0)
    rot = quat.normalize(rng.normal(size=(5, sk.num_joints, 4)))
    root = rng.normal(size=(5, 3))
    ref_pos, ref_rot = forward_kinematics(skeleton=sk, root_positions=root, rotations=rot)
    for f in range(5):
        pos, world = fk_pose(sk, root[f], rot[f])
        np.testing.assert_allclose(pos, ref_pos[f], atol=1e-12)
        np.testing.assert_allclose(world, quat.to_matrix(ref_rot[f]), atol=1e-12)


@pytest.fixture(scope="module")
def walk(amc_16_15):
    """Take 16_15 (walk) at 30 Hz, its positions, legs and foot contacts."""
    m = resample(amc_16_15, FPS)
    pos = m.positions()
    chains = leg_chains(m.skeleton)
    contacts = foot_contacts(pos, np.array([0]), np.array([m.num_frames]), FPS, chains[:, 3])
    return m, pos, chains, contacts


def lock_clip(m, chains, contacts, **kw):
    locker = FootLocker(m.skeleton, chains, **kw)
    out = np.empty((m.num_frames, m.skeleton.num_joints, 3))
    rots = np.empty_like(m.rotations)
    for f in range(m.num_frames):
        rots[f], out[f] = locker.apply(m.root_positions[f], m.rotations[f], contacts[f],
                                       1.0 / FPS)
    return out, rots


def test_locking_a_walk_does_not_increase_its_foot_skate(walk):
    m, pos, chains, contacts = walk
    before = foot_skate(pos, FPS, chains[:, 3], contacts)
    for pivot in ("toe", "ankle"):
        out, rots = lock_clip(m, chains, contacts, pivot=pivot)
        after = foot_skate(out, FPS, chains[:, 3], contacts)
        assert after <= before
        # the edit stays small: a few centimetres on the legs, nothing elsewhere
        moved = np.linalg.norm(out - pos, axis=-1)
        assert np.max(moved) < 0.1
        legs = np.unique(chains)
        others = np.setdiff1d(np.arange(m.skeleton.num_joints), legs)
        assert np.max(moved[:, others]) < 1e-12
        ref, _ = forward_kinematics(skeleton=m.skeleton, root_positions=m.root_positions,
                                    rotations=rots)
        np.testing.assert_allclose(ref, out, atol=1e-10)
    out, _ = lock_clip(m, chains, contacts)  # default pivot: the toe, which contacts watch
    assert foot_skate(out, FPS, chains[:, 3], contacts) < 0.2 * before
