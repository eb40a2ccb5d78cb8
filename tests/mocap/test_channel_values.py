"""The writers' channel values: Euler angles without jumps, and numbers that keep their
digits."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.channel_values import (
    euler_block,
    euler_continuous,
    format_number,
    format_rows,
    rotation_distance,
)
from tests.paths import ROOT

CMU = ROOT / "assets" / "mocap" / "cmu16"


def test_euler_decomposition_unwraps_a_long_spin():
    angle = np.deg2rad(np.arange(0.0, 720.0, 3.0))
    q = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), angle)
    out = np.rad2deg(euler_continuous(q, "xyz"))
    np.testing.assert_allclose(out[:, 2], np.rad2deg(angle), atol=1e-9)
    np.testing.assert_allclose(out[:, :2], 0.0, atol=1e-9)


def test_euler_decomposition_stays_on_one_branch_through_the_middle_axis_limit():
    # pitch about Y from 60° to 120° passes the xyz singularity at 90°
    angle = np.deg2rad(np.linspace(60.0, 120.0, 61))
    q = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), angle)
    out = euler_continuous(q, "xyz")
    assert np.max(np.abs(np.diff(out, axis=0))) < np.deg2rad(2.0)
    assert np.max(rotation_distance(quat.from_euler(out, "xyz"), q)) < 1e-12


@pytest.mark.parametrize("clip", ["16_17", "16_19", "16_43"])
def test_continuous_decomposition_gives_back_cmu_root_angles(cmu_asf, clip):
    # 16_43's root RX runs -277…-329 and 16_17's RX/RZ jump near RY = ±90°: the file's
    # own (unwrapped, continuous) numbers are what the decomposition chooses
    m = read_amc(CMU / f"{clip}.amc", cmu_asf)
    out = np.rad2deg(euler_continuous(m.rotations[:, 0], "xyz"))
    np.testing.assert_allclose(out, m.raw.values[:, 3:6], atol=1e-6)


def test_one_and_two_axis_families_decompose_exactly():
    rng = np.random.default_rng(11)
    a = np.cumsum(rng.uniform(-20, 20, size=(40, 2)), axis=0)  # a smooth path past ±180°
    q = quat.from_euler(a, "zx", degrees=True)
    np.testing.assert_allclose(np.rad2deg(euler_continuous(q, "zx")), a, atol=1e-9)
    q1 = quat.from_euler(a[:, :1], "y", degrees=True)
    np.testing.assert_allclose(np.rad2deg(euler_continuous(q1, "y")), a[:, :1], atol=1e-9)


def test_format_number_keeps_digits_and_drops_noise():
    assert format_number(1.22935) == "1.22935"
    assert format_number(-0.0628092) == "-0.0628092"
    assert format_number(20.0) == "20"
    assert format_number(-4.49798e-15) == "0"
    assert format_number(-151.953, 3) == "-151.953"


def test_format_rows_formats_every_cell_like_format_number():
    values = np.array([[1.22935, -0.0628092], [20.0, -4.49798e-15]])
    assert format_rows(values) == [["1.22935", "-0.0628092"], ["20", "0"]]


@pytest.mark.parametrize("order", ["xyz", "zx", "y"])
def test_long_clips_decompose_in_blocks_of_frames_to_the_same_angles(monkeypatch, order):
    from motiongraph.mocap import channel_values

    rng = np.random.default_rng(3)
    n = 3 * channel_values._FRAME_BLOCK + 17
    # smooth random rotations of 4 joints, two frames in gimbal lock
    angles = np.cumsum(rng.normal(0, 0.05, (n, 4, 3)), axis=0)
    angles[5000:5002, 1, 1] = np.pi / 2
    q = quat.from_euler(angles, "xyz")
    blocked = euler_continuous(q, order)
    monkeypatch.setattr(channel_values, "_FRAME_BLOCK", 10 * n)
    whole = euler_continuous(q, order)
    np.testing.assert_array_equal(blocked, whole)


def _rotation_streams(frames: int) -> dict[str, np.ndarray]:
    """(frames, 3, 4) quaternions: a smooth one (small steps, winding past ±180° and
    through gimbal lock of the xyz order) and a non-smooth one (independent random
    rotations, so every frame may flip branch or wrap)."""
    rng = np.random.default_rng(7)
    angles = np.cumsum(rng.normal(0, 0.08, (frames, 3, 3)), axis=0)
    angles[frames // 3 : frames // 3 + 3, 0, 1] = np.pi / 2  # exactly in gimbal lock
    rough = rng.normal(size=(frames, 3, 4))
    return {"smooth": quat.from_euler(angles, "xyz"),
            "non-smooth": rough / np.linalg.norm(rough, axis=-1, keepdims=True)}


@pytest.mark.parametrize("block,frames", [(1, 300), (7, 2000), (4096, 9000)])
@pytest.mark.parametrize("order", ["xyz", "zxy", "zx", "yz", "y", "x"])
@pytest.mark.parametrize("stream", ["smooth", "non-smooth"])
def test_block_by_block_decomposition_equals_the_whole_one_bit_for_bit(
    block, frames, order, stream
):
    q = _rotation_streams(frames)[stream]
    whole = euler_continuous(q, order)
    carry, parts = None, []
    for start in range(0, frames, block):
        angles, carry = euler_block(q[start : start + block], order, carry)
        parts.append(angles)
    np.testing.assert_array_equal(np.concatenate(parts), whole)
    # one joint given as (F, 4), continued with euler_continuous's own previous
    first, carry = euler_block(q[:block, 1], order)
    rest = euler_continuous(q[block:, 1], order, previous=carry)
    np.testing.assert_array_equal(np.concatenate([first, rest]), whole[:, 1])


def test_continuing_decomposition_starts_from_the_previous_block_not_the_principal_angles():
    # a spin about z through 180°: the second block's principal angles are -170° and -160°
    angle = np.deg2rad(np.array([150.0, 170.0, 190.0, 200.0]))
    q = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), angle)
    for order in ("xyz", "zx"):
        z = order.index("z")
        _, carry = euler_block(q[:2], order)
        alone = np.rad2deg(euler_continuous(q[2:], order))[:, z]
        continued = np.rad2deg(euler_continuous(q[2:], order, previous=carry))[:, z]
        np.testing.assert_allclose(alone, [-170.0, -160.0], atol=1e-9)
        np.testing.assert_allclose(continued, [190.0, 200.0], atol=1e-9)


def test_an_empty_block_hands_on_the_previous_carry():
    q = _rotation_streams(10)["smooth"]
    _, carry = euler_block(q[:5], "xyz")
    angles, same = euler_block(q[5:5], "xyz", carry)
    assert angles.shape == (0, 3, 3)
    assert same is carry
