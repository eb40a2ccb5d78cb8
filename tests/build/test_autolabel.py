"""Labels found in the motion (motiongraph.build.autolabel) on synthetic bodies with known
answers: feet on or off the ground, a root at a known speed, height and yaw rate."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.build.autolabel import (
    LABELS,
    LabelParams,
    auto_labels,
    hysteresis,
    merge_short,
    segments,
    standing_height,
)
from motiongraph.core import quat
from motiongraph.core.skeleton import make_skeleton

FPS = 30.0

#: root, then per leg (left on +X): hip, knee, ankle, toe, toe tip. Standing height 1 m.
NAMES = ["root", "lhip", "lknee", "lankle", "ltoe", "ltip",
         "rhip", "rknee", "rankle", "rtoe", "rtip"]
PARENTS = [-1, 0, 1, 2, 3, 4, 0, 6, 7, 8, 9]
LEG = [(0.0, -0.05, 0.0), (0.0, -0.45, 0.0), (0.0, -0.42, 0.0), (0.0, -0.06, 0.1),
       (0.0, -0.02, 0.05)]
OFFSETS = np.array([(0.0, 0.0, 0.0), (0.1, -0.05, 0.0), *LEG[1:], (-0.1, -0.05, 0.0), *LEG[1:]])
ENDS = [j in (5, 10) for j in range(11)]
SKELETON = make_skeleton(NAMES, PARENTS, OFFSETS, end_sites=ENDS)
#: Foot point heights above the floor when planted: ankle, toe, toe tip.
FOOT_Y = np.array([0.08, 0.02, 0.0])


def body(root: np.ndarray, heading: np.ndarray, lift: np.ndarray) -> tuple[np.ndarray, ...]:
    """Joint positions of the synthetic body.

    root : (F, 3) root positions; heading : (F,) yaw; lift : (F, 2) each foot's height above
    its planted height (0 = on the ground). Returns (positions (F, J, 3), root rotations).
    """
    f = len(root)
    pos = np.zeros((f, len(NAMES), 3))
    pos[:, 0] = root
    side = np.array([0.1, -0.1])
    for k, (hip, chain) in enumerate(((1, (2, 3, 4, 5)), (6, (7, 8, 9, 10)))):
        x = root[:, 0] + side[k] * np.cos(heading)
        z = root[:, 2] - side[k] * np.sin(heading)
        pos[:, hip] = np.column_stack([x, root[:, 1] - 0.05, z])
        pos[:, chain[0]] = np.column_stack([x, 0.5 * (root[:, 1] + 0.1) + lift[:, k], z])
        for j, y in zip(chain[1:], FOOT_Y, strict=True):
            pos[:, j] = np.column_stack([x, y + lift[:, k], z])
    return pos, quat.from_yaw(heading)


def gait(
    seconds: float, speed: float, stance: float, cycle_s: float, clearance: float = 0.15
) -> np.ndarray:
    """(F, 2) foot lifts of a gait: each foot on the ground for ``stance`` of each cycle,
    the feet half a cycle apart (stance > 0.5: double support; < 0.5: flight), lifted
    up to ``clearance`` metres in the swing."""
    t = np.arange(round(seconds * FPS)) / FPS
    phase = (t[:, None] / cycle_s + np.array([0.0, 0.5])) % 1.0
    swing = np.clip((phase - stance) / (1 - stance), 0, 1)
    return clearance * np.sin(np.pi * swing)


def straight(seconds: float, speed: float, height: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    f = round(seconds * FPS)
    t = np.arange(f) / FPS
    return np.column_stack([0 * t, np.full(f, height), speed * t]), np.zeros(f)


def label(pos: np.ndarray, rot: np.ndarray, params: LabelParams | None = None) -> np.ndarray:
    f = len(pos)
    return auto_labels(pos, rot, np.array([0]), np.array([f]), FPS, SKELETON, params)


def names(labels: np.ndarray) -> list[str]:
    return [LABELS[k] for k in labels]


def test_the_synthetic_skeleton_stands_one_metre_tall():
    assert standing_height(SKELETON) == pytest.approx(1.0)


def test_standing_still_is_stand():
    root, heading = straight(3.0, 0.0)
    pos, rot = body(root, heading, np.zeros((len(root), 2)))
    assert set(names(label(pos, rot))) == {"stand"}


def test_1_2_m_s_with_double_support_is_walk():
    root, heading = straight(4.0, 1.2)
    lift = gait(4.0, 1.2, stance=0.6, cycle_s=1.0)
    assert (lift == 0).all(axis=1).any()  # double support in every step
    pos, rot = body(root, heading, lift)
    assert set(names(label(pos, rot))) == {"walk"}


def test_3_m_s_with_flight_each_stride_is_run():
    root, heading = straight(3.0, 3.0)
    lift = gait(3.0, 3.0, stance=0.35, cycle_s=0.7, clearance=0.3)
    assert (lift > 0.05).all(axis=1).any()  # a flight in every stride
    pos, rot = body(root, heading, lift)
    assert set(names(label(pos, rot))) == {"run"}


def test_a_slow_jog_with_flight_in_every_stride_is_run_not_walk():
    root, heading = straight(3.0, 1.7)
    lift = gait(3.0, 1.7, stance=0.3, cycle_s=0.7, clearance=0.3)
    assert 0.1 < (lift > 0.05).all(axis=1).mean() < 0.3  # flights of 0.05 to 0.1 s
    pos, rot = body(root, heading, lift)
    assert set(names(label(pos, rot))) == {"run"}
    # the same speed with double support walks
    pos, rot = body(root, heading, gait(3.0, 1.7, stance=0.6, cycle_s=1.0))
    assert set(names(label(pos, rot))) == {"walk"}


def jump_body(flight_s: float = 0.4, rise_m: float = 0.3) -> tuple[np.ndarray, np.ndarray, slice]:
    """Stand 1.5 s, dip 0.15 m over 0.3 s, fly ``flight_s`` with the root rising
    ``rise_m`` above standing, land into a 0.3 s dip, stand 1.5 s. Returns positions,
    rotations and the flight's frames."""
    stand, dip = round(1.5 * FPS), round(0.3 * FPS)
    fly = round(flight_s * FPS)
    down = 1.0 - 0.15 * np.sin(np.linspace(0, np.pi / 2, dip))
    arc = 1.0 + rise_m * np.sin(np.linspace(0, np.pi, fly + 2)[1:-1])
    y = np.concatenate([np.ones(stand), down, down[::-1], arc, down, down[::-1], np.ones(stand)])
    f = len(y)
    root = np.column_stack([np.zeros(f), y, np.zeros(f)])
    lift = np.zeros((f, 2))
    start = stand + 2 * dip
    flight = slice(start, start + fly)
    lift[flight] = (arc - 1.0 + 0.15)[:, None]
    pos, rot = body(root, np.zeros(f), lift)
    return pos, rot, flight


def test_a_0_4_s_flight_with_a_rise_is_one_jump_from_the_wind_up_to_the_landing():
    pos, rot, flight = jump_body()
    got = label(pos, rot)
    segs = segments(got, np.array([0]), np.array([len(got)]))
    assert [LABELS[k] for *_, k in segs] == ["stand", "jump", "stand"]
    _, (j0, j1, _), _ = segs
    # the jump holds the dip before the takeoff and the landing's dip after it
    assert j0 <= flight.start - round(0.5 * FPS)
    assert j1 >= flight.stop + round(0.5 * FPS)


def test_a_running_strides_flight_is_not_a_jump():
    pos, rot, _ = jump_body(flight_s=0.1, rise_m=0.05)
    assert "jump" not in names(label(pos, rot))


def test_a_root_at_70_percent_of_standing_height_is_crouch():
    root, heading = straight(3.0, 0.0, height=0.7)
    pos, rot = body(root, heading, np.zeros((len(root), 2)))
    assert set(names(label(pos, rot))) == {"crouch"}
    # sneaking: moving at a walking pace with the root that low is crouch too
    root, heading = straight(3.0, 0.8, height=0.7)
    pos, rot = body(root, heading, gait(3.0, 0.8, stance=0.65, cycle_s=1.2))
    assert set(names(label(pos, rot))) == {"crouch"}


def test_a_yaw_rate_of_90_degrees_per_second_at_zero_speed_is_turn():
    f = round(3.0 * FPS)
    root, _ = straight(3.0, 0.0)
    heading = np.radians(90.0) * np.arange(f) / FPS
    pos, rot = body(root, heading, np.zeros((f, 2)))
    assert set(names(label(pos, rot))) == {"turn"}


def test_a_root_near_the_floor_is_other():
    root, heading = straight(3.0, 0.0, height=0.3)
    pos, rot = body(root, heading, np.zeros((len(root), 2)))
    assert set(names(label(pos, rot))) == {"other"}


def test_walk_stand_walk_gives_three_segments_in_order():
    a, _ = straight(2.0, 1.2)
    b = np.repeat(a[-1:], round(2.0 * FPS), axis=0)
    c = b[-1] + (a - a[0])
    root = np.concatenate([a, b, c])
    lift = np.concatenate([gait(2.0, 1.2, 0.6, 1.0), np.zeros((len(b), 2)),
                           gait(2.0, 1.2, 0.6, 1.0)])
    pos, rot = body(root, np.zeros(len(root)), lift)
    got = label(pos, rot)
    segs = segments(got, np.array([0]), np.array([len(got)]))
    assert [LABELS[k] for *_, k in segs] == ["walk", "stand", "walk"]


def test_no_segment_is_shorter_than_the_minimum_when_speed_flickers():
    rng = np.random.default_rng(3)
    f = round(6.0 * FPS)
    # the speed jumps between standing and walking every few frames
    speed = np.where(rng.random(f) < 0.5, 0.0, 1.2)
    speed = np.repeat(speed[::4], 4)[:f]
    z = np.cumsum(speed) / FPS
    root = np.column_stack([np.zeros(f), np.ones(f), z])
    pos, rot = body(root, np.zeros(f), np.zeros((f, 2)))
    params = LabelParams(smooth_s=0.1)
    got = label(pos, rot, params)
    lengths = [e - s for s, e, _ in segments(got, np.array([0]), np.array([f]))]
    assert min(lengths) >= round(params.min_segment_s * FPS)


def test_hysteresis_keeps_its_state_between_the_thresholds():
    x = np.array([0.0, 0.4, 0.6, 0.4, 0.25, 0.4, 0.1])
    got = hysteresis(x, 0.5, 0.3, np.array([0]), np.array([7]))
    assert got.tolist() == [False, False, True, True, False, False, False]


def test_hysteresis_starts_a_clip_in_the_state_it_first_reaches_and_never_carries_over():
    x = np.array([0.4, 0.4, 0.6, 0.6, 0.4, 0.4, 0.1])
    got = hysteresis(x, 0.5, 0.3, np.array([0, 4]), np.array([4, 7]))
    assert got.tolist() == [True, True, True, True, False, False, False]


def test_merge_short_gives_a_short_segment_to_agreeing_neighbours_or_the_longer_one():
    lab = np.array([1] * 10 + [2] * 2 + [1] * 10 + [3] * 3 + [4] * 20)
    got = merge_short(lab, np.array([0]), np.array([len(lab)]), 5)
    assert got.tolist() == [1] * 25 + [4] * 20


def test_merge_short_keeps_clips_apart():
    lab = np.array([1] * 10 + [2] * 3 + [3] * 10)
    got = merge_short(lab, np.array([0, 10]), np.array([10, 23]), 5)
    assert got.tolist() == [1] * 10 + [3] * 13
