"""Tests of motiongraph.core.quat against scipy's Rotation (which stores x, y, z, w)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from motiongraph.core import quat

ORDERS = ["xyz", "zyx", "yxz", "zxy", "xzy", "yzx"]


def random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    return quat.normalize(rng.normal(size=(n, 4)))


def to_scipy(q: np.ndarray) -> Rotation:
    return Rotation.from_quat(np.concatenate([q[..., 1:], q[..., :1]], axis=-1))


def from_scipy(r: Rotation) -> np.ndarray:
    x = r.as_quat()
    return np.concatenate([x[..., 3:], x[..., :3]], axis=-1)


def assert_same_rotation(a: np.ndarray, b: np.ndarray, atol: float = 1e-12) -> None:
    """Quaternions equal up to sign (q and -q are the same rotation)."""
    d = np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))
    assert np.max(d) <= atol


def test_mul_matches_scipy_composition():
    rng = np.random.default_rng(1)
    a, b = random_quats(rng, 50), random_quats(rng, 50)
    expected = from_scipy(to_scipy(a) * to_scipy(b))
    assert_same_rotation(quat.mul(a, b), expected)


def test_mul_applies_right_operand_first():
    rng = np.random.default_rng(2)
    a, b = random_quats(rng, 20), random_quats(rng, 20)
    v = rng.normal(size=(20, 3))
    np.testing.assert_allclose(
        quat.mul_vec(quat.mul(a, b), v), quat.mul_vec(a, quat.mul_vec(b, v)), atol=1e-12
    )


def test_mul_vec_matches_scipy_apply():
    rng = np.random.default_rng(3)
    q = random_quats(rng, 100)
    v = rng.normal(size=(100, 3))
    np.testing.assert_allclose(quat.mul_vec(q, v), to_scipy(q).apply(v), atol=1e-12)


def test_inv_times_q_is_identity_and_matches_scipy():
    rng = np.random.default_rng(4)
    q = random_quats(rng, 30)
    assert_same_rotation(quat.mul(quat.inv(q), q), quat.identity((30,)))
    assert_same_rotation(quat.inv(q), from_scipy(to_scipy(q).inv()))


def test_mul_broadcasts_over_leading_axes():
    rng = np.random.default_rng(5)
    a = random_quats(rng, 6).reshape(2, 3, 4)
    b = random_quats(rng, 3)
    out = quat.mul(a, b)
    assert out.shape == (2, 3, 4)
    assert_same_rotation(out[1, 2], quat.mul(a[1, 2], b[2]))


@pytest.mark.parametrize("order", ORDERS)
def test_from_euler_matches_scipy_extrinsic(order):
    rng = np.random.default_rng(6)
    angles = rng.uniform(-np.pi, np.pi, size=(40, 3))
    expected = from_scipy(Rotation.from_euler(order, angles))  # lower case: extrinsic
    assert_same_rotation(quat.from_euler(angles, order), expected)


def test_from_euler_xyz_is_rz_ry_rx():
    a, b, c = 10.0, 20.0, 30.0
    m = quat.to_matrix(quat.from_euler(np.array([a, b, c]), "xyz", degrees=True))
    rx, ry, rz = (Rotation.from_euler(ax, ang, degrees=True).as_matrix()
                  for ax, ang in zip("xyz", (a, b, c), strict=True))
    np.testing.assert_allclose(m, rz @ ry @ rx, atol=1e-12)


@pytest.mark.parametrize("order", ORDERS)
def test_to_euler_round_trips_from_euler(order):
    rng = np.random.default_rng(7)
    q = random_quats(rng, 60)
    angles = quat.to_euler(q, order)
    assert np.all(np.abs(angles[:, 1]) <= np.pi / 2 + 1e-12)
    assert_same_rotation(quat.from_euler(angles, order), q, atol=1e-10)


def test_to_euler_gives_back_small_angles_exactly():
    angles = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(quat.to_euler(quat.from_euler(angles, "zxy"), "zxy"), angles)


def test_from_euler_accepts_one_and_two_axes():
    q = quat.from_euler(np.array([90.0, 90.0]), "xz", degrees=True)
    expected = from_scipy(Rotation.from_euler("xz", [90.0, 90.0], degrees=True))
    assert_same_rotation(q, expected)
    q1 = quat.from_euler(np.array([[30.0]]), "y", degrees=True)
    assert_same_rotation(q1[0], quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.pi / 6))


def test_slerp_endpoints_are_the_inputs():
    rng = np.random.default_rng(8)
    a, b = random_quats(rng, 10), random_quats(rng, 10)
    assert_same_rotation(quat.slerp(a, b, np.zeros(10)), a)
    assert_same_rotation(quat.slerp(a, b, np.ones(10)), b)


def test_slerp_midpoint_is_half_the_angle():
    a = quat.identity()
    b = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.deg2rad(80.0))
    mid = quat.slerp(a, b, 0.5)
    assert_same_rotation(mid, quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.deg2rad(40.0)))


def test_slerp_matches_scipy_slerp():
    from scipy.spatial.transform import Slerp

    rng = np.random.default_rng(9)
    a, b = random_quats(rng, 2)
    t = np.linspace(0.0, 1.0, 7)
    expected = from_scipy(Slerp([0.0, 1.0], to_scipy(np.stack([a, b])))(t))
    assert_same_rotation(quat.slerp(a, b, t), expected, atol=1e-10)


def test_slerp_takes_the_shorter_arc_for_opposite_signs():
    a = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.deg2rad(10.0))
    b = -quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), np.deg2rad(30.0))  # same as +30°
    mid = quat.slerp(a, b, 0.5)
    assert np.rad2deg(quat.angle_between(mid, quat.from_yaw(np.deg2rad(20.0)))) < 1e-9


def test_slerp_of_nearly_equal_quaternions_is_finite_and_unit():
    a = quat.from_yaw(0.3)
    b = quat.from_yaw(0.3 + 1e-9)
    out = quat.slerp(a, b, 0.5)
    assert np.all(np.isfinite(out))
    assert abs(np.linalg.norm(out) - 1.0) < 1e-15


def test_slerp_of_one_pose_has_the_bits_of_the_batched_code():
    # one pose (J, 4) at a float t takes a fast path; the batched call ((1, J, 4)) does not
    rng = np.random.default_rng(11)
    a = random_quats(rng, 31)
    b = random_quats(rng, 31)
    b[:8] = a[:8]  # identical joints (zero angle: the lerp fallback)
    b[8:12] = -a[8:12] * (1 + 1e-13)  # opposite signs, nearly the same rotation
    b[12:16] *= -1.0
    a[16] = 0.0  # a degenerate quaternion: normalises to the identity
    b[16] = 0.0
    for t in (0.0, 0.25, 0.5, 0.999, 1.0, np.float64(0.7)):
        single = quat.slerp(a, b, t)
        batched = quat.slerp(a[None], b[None], np.asarray(t)[None])[0]
        assert single.tobytes() == batched.tobytes()
    np.testing.assert_array_equal(quat.slerp(a, b, 0.5)[16], [1.0, 0.0, 0.0, 0.0])


def test_matrix_round_trip():
    rng = np.random.default_rng(10)
    q = random_quats(rng, 25)
    np.testing.assert_allclose(quat.to_matrix(q), to_scipy(q).as_matrix(), atol=1e-12)
    assert_same_rotation(quat.from_matrix(quat.to_matrix(q)), q)


def test_yaw_of_from_yaw_is_the_heading():
    h = np.deg2rad(np.array([0.0, 45.0, 90.0, -135.0]))
    np.testing.assert_allclose(quat.yaw(quat.from_yaw(h)), h, atol=1e-12)
    forward = quat.mul_vec(quat.from_yaw(np.deg2rad(90.0)), np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(forward, [1.0, 0.0, 0.0], atol=1e-12)  # +90° faces +X


def test_normalize_turns_zero_into_identity():
    out = quat.normalize(np.zeros((2, 4)))
    np.testing.assert_array_equal(out, quat.identity((2,)))


def test_unroll_puts_neighbours_on_one_hemisphere_like_the_frame_by_frame_rule():
    rng = np.random.default_rng(7)
    q = quat.normalize(rng.normal(size=(40, 5, 4)))
    q[10] = -q[9]  # an exact sign flip between frames
    ref = q.copy()
    for i in range(1, len(ref)):
        d = np.sum(ref[i] * ref[i - 1], axis=-1)
        ref[i][d < 0.0] *= -1.0
    out = quat.unroll(q, axis=0)
    np.testing.assert_array_equal(out, ref)
    assert (np.sum(out[1:] * out[:-1], axis=-1) >= 0).all()
    np.testing.assert_array_equal(np.abs(out), np.abs(q))  # signs only
    # along another axis, and a single frame is returned as it is
    np.testing.assert_array_equal(quat.unroll(np.moveaxis(q, 0, 1), axis=1),
                                  np.moveaxis(ref, 0, 1))
    np.testing.assert_array_equal(quat.unroll(q[:1]), q[:1])


def test_from_matrix_round_trips_every_shepperd_branch():
    rng = np.random.default_rng(7)
    q = quat.normalize(rng.normal(size=(1000, 4)))
    q[:4] = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]  # every branch
    back = quat.from_matrix(quat.to_matrix(q))
    np.testing.assert_allclose(np.abs(np.sum(back * q, axis=1)), 1.0, atol=1e-12)
    assert np.all(back[:, 0] >= 0.0)
    np.testing.assert_allclose(np.linalg.norm(back, axis=1), 1.0, atol=1e-15)


def test_mul_and_from_yaw_keep_shapes_and_dtypes():
    rng = np.random.default_rng(12)
    a, b = random_quats(rng, 2)
    assert quat.mul(a, b).shape == (4,)
    assert quat.mul(a[None, None], b).shape == (1, 1, 4)
    f32 = quat.mul(a.astype(np.float32), b.astype(np.float32))
    assert f32.dtype == np.float32
    np.testing.assert_array_equal(quat.from_yaw(0.0), [1.0, 0.0, 0.0, 0.0])
    assert quat.from_yaw(np.zeros((2, 3))).shape == (2, 3, 4)
    # the Hamilton product against scipy's composition
    assert_same_rotation(quat.mul(a, b), from_scipy(to_scipy(a) * to_scipy(b)))
