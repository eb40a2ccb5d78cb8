"""Two-bone IK: reach, bone lengths, clamping, pole side, edge cases, batched = single."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.runtime import ik

L1, L2 = 0.42, 0.40
MARGIN = ik.REACH_MARGIN_M


def random_legs(n: int, seed: int = 0):
    """n legs (hip, knee, ankle) with bones L1, L2 in random directions, and n poles."""
    rng = np.random.default_rng(seed)
    hip = rng.normal(size=(n, 3))
    u = rng.normal(size=(n, 3))
    v = rng.normal(size=(n, 3))
    knee = hip + u * (L1 / np.linalg.norm(u, axis=1))[:, None]
    ankle = knee + v * (L2 / np.linalg.norm(v, axis=1))[:, None]
    pole = rng.normal(size=(n, 3))
    return hip, knee, ankle, pole, rng


def solve(hip, knee, ankle, target, pole):
    """New knee and ankle positions from the deltas."""
    swing, hinge = ik.two_bone_ik_deltas(hip, knee, ankle, target, pole)
    u = knee - hip
    v = ankle - knee
    knee1 = hip + np.einsum("...ij,...j->...i", swing, u)
    ankle1 = knee1 + np.einsum("...ij,...j->...i", swing @ hinge, v)
    return knee1, ankle1


def perpendicular(x, axis):
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    return x - np.sum(x * axis, axis=-1, keepdims=True) * axis


def test_reachable_targets_are_reached_exactly_with_bone_lengths_kept():
    hip, knee, ankle, pole, rng = random_legs(500)
    direction = rng.normal(size=(500, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    dist = rng.uniform(abs(L1 - L2) + 2 * MARGIN, L1 + L2 - 2 * MARGIN, size=500)
    target = hip + direction * dist[:, None]
    for p in (pole, None):
        knee1, ankle1 = solve(hip, knee, ankle, target, p)
        assert np.max(np.abs(ankle1 - target)) < 1e-10
        assert np.max(np.abs(np.linalg.norm(knee1 - hip, axis=1) - L1)) < 1e-12
        assert np.max(np.abs(np.linalg.norm(ankle1 - knee1, axis=1) - L2)) < 1e-12


def test_unreachable_target_is_approached_to_just_short_of_full_extension():
    hip = np.zeros(3)
    knee = np.array([0.0, -0.4, 0.05])
    ankle = np.array([0.0, -0.8, 0.0])
    knee1, ankle1 = solve(hip, knee, ankle, np.array([0.0, -2.0, 0.0]), None)
    span = 2 * np.linalg.norm(knee)
    np.testing.assert_allclose(ankle1, [0.0, -(span - MARGIN), 0.0], atol=1e-12)
    assert knee1[2] > 0.01  # still bent, forward


def test_documented_example_bends_the_knee_forward_onto_the_target():
    knee1, ankle1 = solve(np.zeros(3), np.array([0.0, -0.4, 0.05]), np.array([0.0, -0.8, 0.0]),
                          np.array([0.0, -0.7, 0.1]), None)
    np.testing.assert_allclose(ankle1, [0.0, -0.7, 0.1], atol=1e-12)
    assert knee1[2] > 0.05


def test_far_targets_in_random_directions_end_on_the_hip_target_line():
    hip, knee, ankle, pole, rng = random_legs(200, seed=1)
    direction = rng.normal(size=(200, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    target = hip + direction * rng.uniform(1.0, 5.0, size=(200, 1))
    _, ankle1 = solve(hip, knee, ankle, target, pole)
    expected = hip + direction * (L1 + L2 - MARGIN)
    assert np.max(np.abs(ankle1 - expected)) < 1e-10


def test_knee_ends_on_the_pole_side_of_the_hip_target_line():
    hip, knee, ankle, pole, rng = random_legs(500, seed=2)
    target = hip + rng.normal(size=(500, 3)) * 0.3
    knee1, ankle1 = solve(hip, knee, ankle, target, pole)
    line = ankle1 - hip
    k = perpendicular(knee1 - hip, line)
    p = perpendicular(pole, line)
    cos = np.sum(k * p, axis=1) / (np.linalg.norm(k, axis=1) * np.linalg.norm(p, axis=1))
    assert np.all(cos > 1.0 - 1e-9)  # in the pole's half-plane


def test_straight_leg_bends_toward_the_pole():
    hip = np.zeros(3)
    knee = np.array([0.0, -L1, 0.0])
    ankle = np.array([0.0, -L1 - L2, 0.0])
    for pole in ([0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]):
        knee1, ankle1 = solve(hip, knee, ankle, np.array([0.0, -0.6, 0.0]), np.array(pole))
        np.testing.assert_allclose(ankle1, [0.0, -0.6, 0.0], atol=1e-12)
        assert np.dot(knee1, pole) > 0.1


def test_without_a_pole_the_knee_keeps_its_bend_plane():
    hip = np.zeros(3)
    knee = np.array([0.0, -0.4, 0.1])  # bent forward, in the y-z plane
    ankle = np.array([0.0, -0.8, 0.0])
    knee1, ankle1 = solve(hip, knee, ankle, np.array([0.0, -0.6, 0.05]), None)
    np.testing.assert_allclose(ankle1, [0.0, -0.6, 0.05], atol=1e-12)
    assert abs(knee1[0]) < 1e-12 and knee1[2] > 0.1


def test_target_at_the_ankle_changes_nothing():
    hip, knee, ankle, _, _ = random_legs(200, seed=3)
    keep = perpendicular(knee - hip, ankle - hip)  # the knee's own swivel as pole
    for pole in (None, keep):
        swing, hinge = ik.two_bone_ik_deltas(hip, knee, ankle, ankle, pole)
        ok = np.linalg.norm(ankle - hip, axis=1) < L1 + L2 - MARGIN
        assert np.max(np.abs(swing[ok] - np.eye(3))) < 1e-12
        assert np.max(np.abs(hinge[ok] - np.eye(3))) < 1e-12


def test_target_at_the_hip_folds_the_leg_along_its_direction():
    hip = np.zeros(3)
    knee = np.array([0.0, -L1, 0.02])
    ankle = np.array([0.0, -L1 - L2, 0.0])
    knee1, ankle1 = solve(hip, knee, ankle, hip, np.array([0.0, 0.0, 1.0]))
    reach = abs(np.linalg.norm(knee - hip) - np.linalg.norm(ankle - knee)) + MARGIN
    np.testing.assert_allclose(np.linalg.norm(ankle1 - hip), reach, atol=1e-12)
    assert ankle1[1] < 0  # still below the hip
    assert np.all(np.isfinite(knee1))


def test_zero_length_bone_is_left_alone():
    hip = np.zeros(3)
    swing, hinge = ik.two_bone_ik_deltas(hip, hip, np.array([0.0, -0.4, 0.0]),
                                         np.array([0.1, -0.3, 0.0]), np.array([0.0, 0.0, 1.0]))
    np.testing.assert_array_equal(swing, np.eye(3))
    np.testing.assert_array_equal(hinge, np.eye(3))


def test_fully_folded_leg_with_ankle_at_the_hip_unfolds():
    hip = np.zeros(3)
    knee = np.array([0.0, -0.4, 0.0])
    _, ankle1 = solve(hip, knee, hip.copy(), np.array([0.0, -0.5, 0.2]), np.array([0, 0, 1.0]))
    np.testing.assert_allclose(ankle1, [0.0, -0.5, 0.2], atol=1e-12)


def test_target_straight_behind_the_ankle_turns_the_leg_over():
    hip = np.zeros(3)
    knee = np.array([0.0, -0.4, 0.05])
    ankle = np.array([0.0, -0.8, 0.0])
    _, ankle1 = solve(hip, knee, ankle, np.array([0.0, 0.7, 0.0]), None)
    np.testing.assert_allclose(ankle1, [0.0, 0.7, 0.0], atol=1e-12)


def test_quaternion_and_matrix_forms_agree():
    hip, knee, ankle, pole, rng = random_legs(50, seed=4)
    target = ankle + rng.normal(size=(50, 3)) * 0.1
    qh = quat.normalize(rng.normal(size=(50, 4)))
    qk = quat.normalize(rng.normal(size=(50, 4)))
    nh, nk = ik.two_bone_ik(hip, knee, ankle, target, pole, qh, qk)
    mh, mk = ik.two_bone_ik(hip, knee, ankle, target, pole, quat.to_matrix(qh),
                            quat.to_matrix(qk))
    assert nh.shape == (50, 4) and mh.shape == (50, 3, 3)
    np.testing.assert_allclose(quat.to_matrix(nh), mh, atol=1e-12)
    np.testing.assert_allclose(quat.to_matrix(nk), mk, atol=1e-12)
    assert np.all(np.sum(nh * qh, axis=1) >= 0)  # kept on the input's hemisphere


def test_new_world_rotations_carry_the_bones_to_the_solution():
    """The bone directions in the joints' frames are unchanged by the new rotations."""
    hip, knee, ankle, pole, rng = random_legs(20, seed=5)
    target = ankle + rng.normal(size=(20, 3)) * 0.1
    wh = quat.to_matrix(quat.normalize(rng.normal(size=(20, 4))))
    wk = quat.to_matrix(quat.normalize(rng.normal(size=(20, 4))))
    nh, nk = ik.two_bone_ik(hip, knee, ankle, target, pole, wh, wk)
    knee1, ankle1 = solve(hip, knee, ankle, target, pole)
    local_u = np.einsum("nji,nj->ni", wh, knee - hip)  # upper bone in the hip's frame
    local_v = np.einsum("nji,nj->ni", wk, ankle - knee)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", nh, local_u), knee1 - hip, atol=1e-12)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", nk, local_v), ankle1 - knee1,
                               atol=1e-12)


def test_bad_rotation_shape_raises():
    z = np.zeros(3)
    with pytest.raises(ValueError, match="quaternions or"):
        ik.two_bone_ik(z, [0, -0.4, 0], [0, -0.8, 0], [0, -0.7, 0], None, np.zeros(5),
                       np.zeros(5))


def test_batched_equals_single_plain_float_solver():
    hip, knee, ankle, pole, rng = random_legs(300, seed=6)
    target = hip + rng.normal(size=(300, 3)) * 0.4
    ankle[0] = knee[0] + (knee[0] - hip[0]) * (L2 / L1)  # straight
    target[1] = hip[1]  # at the hip
    pole[2] = ankle[2] - hip[2]  # pole along the leg
    target[3] = ankle[3]  # no change
    for p in (pole, None):
        swing, hinge = ik.two_bone_ik_deltas(hip, knee, ankle, target, p)
        for i in range(300):
            s, h = ik.two_bone_ik_scalar(hip[i], knee[i], ankle[i], target[i],
                                         None if p is None else p[i])
            np.testing.assert_allclose(np.reshape(s, (3, 3)), swing[i], atol=1e-12)
            np.testing.assert_allclose(np.reshape(h, (3, 3)), hinge[i], atol=1e-12)


def test_axis_angle_matrix_turns_counter_clockwise():
    m = ik.axis_angle_matrix(np.array([0.0, 1.0, 0.0]), np.pi / 2)
    np.testing.assert_allclose(m @ [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], atol=1e-15)  # +Z → +X
    np.testing.assert_allclose(m, quat.to_matrix(quat.from_yaw(np.pi / 2)), atol=1e-15)
