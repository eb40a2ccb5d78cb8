"""Tests of motiongraph.core.resample: exact picks, interpolation, clip ends, shorter arcs."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.motion import Motion
from motiongraph.core.resample import resample
from motiongraph.core.skeleton import make_skeleton


def spinning_clip(frames: int, fps: float = 120.0, deg_per_frame: float = 1.0) -> Motion:
    """A two-joint clip: the root walks 1 cm a frame along +Z, the child turns about Y."""
    sk = make_skeleton(["root", "arm"], [-1, 0], np.array([[0, 1.0, 0], [0.5, 0, 0]]))
    rot = quat.identity((frames, 2))
    angle = np.deg2rad(deg_per_frame * np.arange(frames))
    rot[:, 1] = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), angle)
    root = np.zeros((frames, 3))
    root[:, 2] = 0.01 * np.arange(frames)
    return Motion(sk, root, rot, fps)


def rot_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sign-invariant distance of quaternions (about half the angle, exact near zero)."""
    return np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


def expected_count(frames: int, fps_in: float, fps_out: float) -> int:
    return int(np.floor((frames - 1) / fps_in * fps_out + 1e-9)) + 1


def test_120_to_30_picks_every_fourth_frame_exactly(amc_16_15):
    out = resample(amc_16_15, 30)
    assert out.num_frames == 118  # 470 / 120 s at 30 Hz: frames 0, 4, ..., 468
    np.testing.assert_array_equal(out.root_positions, amc_16_15.root_positions[::4][:118])
    assert np.max(rot_dist(out.rotations, amc_16_15.rotations[::4][:118])) < 1e-12


def test_120_to_60_picks_every_second_frame(amc_16_15):
    out = resample(amc_16_15, 60)
    assert out.num_frames == 236
    assert out.fps == 60
    np.testing.assert_array_equal(out.root_positions, amc_16_15.root_positions[::2])


def test_non_integer_ratio_interpolates_between_frames():
    clip = spinning_clip(121)  # 1 s at 120 Hz
    out = resample(clip, 50)  # frame k is at source frame 2.4 k
    assert out.num_frames == 51
    src = 2.4 * np.arange(51)
    np.testing.assert_allclose(out.root_positions[:, 2], 0.01 * src, atol=1e-12)
    expected = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.deg2rad(src))
    assert np.max(rot_dist(out.rotations[:, 1], expected)) < 1e-9


@pytest.mark.parametrize(("frames", "fps_out"), [(471, 30), (471, 25), (100, 7.5), (2, 1000),
                                                  (1, 30), (17, 119.9)])
def test_count_formula_and_last_frame_inside_the_clip(frames, fps_out):
    clip = spinning_clip(frames)
    out = resample(clip, fps_out)
    assert out.num_frames == expected_count(frames, 120.0, fps_out)
    last_t = (out.num_frames - 1) / fps_out
    assert last_t <= clip.duration + 1e-12
    assert last_t + 1 / fps_out > clip.duration - 1e-12  # no frame that fits is dropped


def test_clip_that_divides_evenly_ends_on_its_last_frame():
    clip = spinning_clip(121)
    out = resample(clip, 30)
    np.testing.assert_allclose(out.root_positions[-1], clip.root_positions[-1])


def test_upsampling_hits_original_frames_and_midpoints():
    clip = spinning_clip(11, fps=10.0, deg_per_frame=10.0)
    out = resample(clip, 20)
    assert out.num_frames == 21
    np.testing.assert_allclose(out.root_positions[::2], clip.root_positions, atol=1e-15)
    mid = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.deg2rad(5.0))
    assert rot_dist(out.rotations[1, 1], mid) < 1e-12


def test_slerp_takes_the_shorter_arc_when_signs_flip():
    clip = spinning_clip(3, fps=10.0, deg_per_frame=20.0)
    rot = clip.rotations.copy()
    rot[1] *= -1.0  # same rotations, opposite sign
    flipped = Motion(clip.skeleton, clip.root_positions, rot, clip.fps)
    out = resample(flipped, 20)
    half = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.deg2rad(10.0))
    assert rot_dist(out.rotations[1, 1], half) < 1e-12  # not the 350° way round


def test_same_rate_returns_the_clip_and_new_rate_drops_raw(amc_16_15):
    assert resample(amc_16_15, 120) is amc_16_15
    assert resample(amc_16_15, 30).raw is None


def test_resampled_rotations_stay_unit(amc_16_15):
    out = resample(amc_16_15, 47)
    np.testing.assert_allclose(np.linalg.norm(out.rotations, axis=-1), 1.0, atol=1e-12)


def test_non_positive_rate_is_a_value_error():
    with pytest.raises(ValueError, match="fps must be positive"):
        resample(spinning_clip(3), 0)
