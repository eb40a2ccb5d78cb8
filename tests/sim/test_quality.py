"""Quality metrics on synthetic data with known answers, and foot skate of a real walk."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motiongraph.core.contacts import leg_chains
from motiongraph.core.resample import resample
from motiongraph.sim.quality import (
    foot_skate,
    max_joint_accel,
    max_joint_jump,
    path_error,
    point_at_arc_length,
    responsiveness,
)

FPS = 30.0


def two_toes(frames: int, left_speed: float, right_speed: float) -> np.ndarray:
    """(F, 3, 3) positions: a root and two toes on the floor sliding along +X (m/s)."""
    t = np.arange(frames) / FPS
    pos = np.zeros((frames, 3, 3))
    pos[:, 0, 1] = 1.0
    pos[:, 1, 0] = left_speed * t
    pos[:, 2, 0] = right_speed * t
    pos[:, 2, 2] = 0.2
    return pos


def test_foot_sliding_at_ten_cm_per_second_while_planted_skates_ten():
    pos = two_toes(60, 0.1, 0.1)
    contacts = np.ones((60, 2), dtype=bool)
    assert foot_skate(pos, FPS, np.array([1, 2]), contacts) == pytest.approx(10.0)


def test_foot_skate_counts_only_steps_planted_at_both_ends():
    pos = two_toes(60, 0.1, 2.0)  # the right toe swings fast
    contacts = np.zeros((60, 2), dtype=bool)
    contacts[:, 0] = True
    contacts[10:20, 1] = True
    pos[10:20, 2, 0] = pos[10, 2, 0]  # planted still, then it jumps on at frame 20
    assert foot_skate(pos, FPS, np.array([1, 2]), contacts) == pytest.approx(
        (59 * 10.0 + 9 * 0.0) / (59 + 9)
    )


def test_foot_skate_detects_contacts_when_none_are_given():
    pos = two_toes(90, 0.1, 0.1)
    lift = (np.arange(90) // 15) % 2 == 1  # every other 0.5 s the foot is up and fast
    pos[lift, 1:, 1] = 0.3
    pos[:, 1:, 0] += np.cumsum(lift)[:, None] * 0.05
    skate = foot_skate(pos, FPS, np.array([1, 2]))
    assert skate == pytest.approx(10.0, abs=0.5)


def test_foot_skate_is_nan_without_contacts():
    pos = two_toes(10, 0.1, 0.1)
    assert math.isnan(foot_skate(pos, FPS, np.array([1, 2]), np.zeros((10, 2), dtype=bool)))
    with pytest.raises(ValueError, match="contacts must be"):
        foot_skate(pos, FPS, np.array([1, 2]), np.zeros((9, 2), dtype=bool))


def test_max_joint_jump_finds_the_one_big_step_and_honours_the_mask():
    pos = np.zeros((20, 2, 3))
    pos[:, 1, 0] = 0.01 * np.arange(20)
    pos[12:, 1, 0] += 0.05  # a 6 cm step into frame 12
    assert max_joint_jump(pos) == pytest.approx(0.06)
    mask = np.ones(20, dtype=bool)
    mask[12] = False
    assert max_joint_jump(pos, mask) == pytest.approx(0.01)
    assert max_joint_jump(pos, joints=np.array([0])) == 0.0
    with pytest.raises(ValueError, match="mask must be"):
        max_joint_jump(pos, mask[:-1])


def test_max_joint_accel_of_a_constant_acceleration():
    t = np.arange(30) / FPS
    pos = np.zeros((30, 1, 3))
    pos[:, 0, 1] = 0.5 * 2.0 * t**2  # 2 m/s² up
    assert max_joint_accel(pos, FPS) == pytest.approx(2.0)
    pos[15, 0, 1] += 0.01  # a 1 cm spike: −0.02 m / dt² on the frame itself
    mask = np.zeros(30, dtype=bool)
    mask[:10] = True
    assert max_joint_accel(pos, FPS) == pytest.approx(0.02 * FPS**2 - 2.0)
    assert max_joint_accel(pos, FPS, mask) == pytest.approx(2.0)


def test_path_offset_by_half_a_metre_has_rms_half_a_metre():
    path = np.array([[0.0, 0.0], [10.0, 0.0]])
    x = np.linspace(0.0, 10.0, 101)
    char = np.column_stack([x, np.full_like(x, 0.5)])
    rms, worst = path_error(char, path)
    assert rms == pytest.approx(0.5) and worst == pytest.approx(0.5)


def test_path_error_matches_by_arc_length_not_nearest_point():
    """A character exactly on the path is matched with its own place (error 0); one that
    cuts straight on past a corner is compared with where the path has turned to."""
    path = np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]])  # an L, 4 m long
    s = np.linspace(0.0, 4.0, 41)
    char = point_at_arc_length(path, s)
    rms, worst = path_error(char, path)
    assert rms < 1e-12 and worst < 1e-12
    # walking straight on past the corner: 1 m past it, the path point is (2, 1)
    straight = np.column_stack([np.linspace(0.0, 3.0, 31), np.zeros(31)])
    _, worst = path_error(straight, path)
    assert worst == pytest.approx(math.hypot(1.0, 1.0))


def test_path_error_clamps_at_the_path_end():
    path = np.array([[0.0, 0.0], [1.0, 0.0]])
    char = np.column_stack([np.linspace(0.0, 3.0, 4), np.zeros(4)])
    rms, worst = path_error(char, path)
    assert worst == pytest.approx(2.0)
    assert rms == pytest.approx(math.sqrt((0 + 0 + 1 + 4) / 4))


def test_responsiveness_of_a_steady_turn():
    times = np.arange(0.0, 3.0, 1.0 / FPS)
    heading = np.minimum(90.0 * np.maximum(times - 0.5, 0.0), 180.0)  # starts at 0.5 s
    # within 15° of 180 once heading >= 165: t = 0.5 + 165/90
    got = responsiveness(times, heading, 180.0, change_time=0.5)
    assert got == pytest.approx(165.0 / 90.0, abs=1.0 / FPS)


def test_responsiveness_wraps_angles_and_reports_never_as_inf():
    times = np.array([0.0, 0.1, 0.2, 0.3])
    assert responsiveness(times, np.array([100.0, 120.0, 175.0, 175.0]), -170.0, 0.0) == (
        pytest.approx(0.2)
    )  # 175° is 15° from −170°
    assert responsiveness(times, np.array([0.0, 350.0, 355.0, 360.0]), 10.0, 0.05) == (
        pytest.approx(0.15)
    )  # 355° is 15° from 10°; the sample at 0.0 is before the change
    assert responsiveness(times, np.zeros(4), 90.0, 0.0) == math.inf


def test_real_walk_has_a_small_plausible_foot_skate(amc_16_15):
    m = resample(amc_16_15, FPS)
    toes = leg_chains(m.skeleton)[:, 3]
    skate = foot_skate(m.positions(), FPS, toes)
    # planted toes of captured walking creep by a few cm/s (marker noise, toe roll)
    assert 0.5 < skate < 10.0
