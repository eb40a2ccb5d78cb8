"""Inertialization: offsets decay to zero, identical poses are a no-op, switches are
continuous in position and velocity."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.spring import critical_spring, halflife_to_damping
from motiongraph.runtime.inertialize import (
    Inertializer,
    decay_spring_implicit,
    from_scaled_angle_axis,
    pose_velocities,
    to_scaled_angle_axis,
)

J = 6
Y = np.array([0.0, 1.0, 0.0])


def pose(yaw_deg: float, x: float = 0.0):
    """Every joint turned by ``yaw_deg`` about +Y; root at (x, 1, 0)."""
    rots = np.repeat(quat.from_yaw(np.radians(yaw_deg))[None], J, axis=0)
    return np.array([x, 1.0, 0.0]), rots


def angle_to(q, ref):
    """Angles (radians) between quaternion arrays, accurate near zero."""
    d = quat.mul_inv(q, ref)
    return 2.0 * np.arctan2(np.linalg.norm(d[..., 1:], axis=-1), np.abs(d[..., 0]))


def test_offsets_decay_below_one_percent_after_five_halflives():
    halflife, dt = 0.1, 1.0 / 60.0
    inert = Inertializer(halflife)
    src_root, src_rots = pose(30.0, x=0.1)
    dst_root, dst_rots = pose(0.0)
    inert.transition(src_root, src_rots, None, None, dst_root, dst_rots, None, None)
    root0 = np.linalg.norm(inert.root_offset)
    angle0 = angle_to(inert.rotation_offsets, quat.identity((J,))).max()
    for _ in range(round(5 * halflife / dt)):
        root, rots = inert.apply(dst_root, dst_rots, dt)
    assert np.linalg.norm(root - dst_root) < 0.01 * root0
    assert angle_to(rots, dst_rots).max() < 0.01 * angle0


def test_offsets_shrink_steadily_with_no_overshoot():
    inert = Inertializer(0.1)
    src_root, src_rots = pose(40.0, x=0.2)
    dst_root, dst_rots = pose(0.0)
    inert.transition(src_root, src_rots, None, None, dst_root, dst_rots, None, None)
    errs = []
    for _ in range(120):
        root, _ = inert.apply(dst_root, dst_rots, 1.0 / 60.0)
        errs.append(root[0] - dst_root[0])
    errs = np.array(errs)
    assert not inert.active  # below eps (1e-8) after 2 s, and then exactly zero
    assert errs[-1] == 0.0 and np.all(errs >= 0.0)
    live = errs[errs > 0]
    assert len(live) > 60 and np.all(np.diff(live) < 0)


def test_switch_between_identical_poses_is_a_no_op():
    inert = Inertializer(0.1)
    root, rots = pose(25.0, x=0.3)
    vel = np.array([1.0, 0.0, 0.5])
    ang = np.full((J, 3), 0.2)
    inert.transition(root, rots, vel, ang, root, rots, vel, ang)
    assert not inert.active
    out_root, out_rots = inert.apply(root, rots, 1.0 / 30.0)
    np.testing.assert_array_equal(out_root, root)
    np.testing.assert_array_equal(out_rots, rots)


def test_right_after_a_switch_the_source_pose_is_shown():
    inert = Inertializer(0.1)
    src_root, src_rots = pose(50.0, x=0.4)
    dst_root, dst_rots = pose(-20.0)
    inert.transition(src_root, src_rots, None, None, dst_root, dst_rots, None, None)
    root, rots = inert.apply(dst_root, dst_rots, 0.0)
    np.testing.assert_allclose(root, src_root, atol=1e-12)
    assert angle_to(rots, src_rots).max() < 1e-12


def test_velocity_offset_keeps_the_output_velocity_of_the_source():
    """The source moves at 1 m/s and turns at 1 rad/s; the destination stands still."""
    inert = Inertializer(0.1)
    dt = 1e-4
    src_root, src_rots = pose(0.0)
    dst_root, dst_rots = pose(10.0, x=0.05)
    vel = np.array([1.0, 0.0, 0.0])
    ang = np.tile(Y, (J, 1))
    inert.transition(src_root, src_rots, vel, ang, dst_root, dst_rots, None, None)
    root, rots = inert.apply(dst_root, dst_rots, dt)
    np.testing.assert_allclose((root - src_root) / dt, vel, atol=0.01)
    turned = quat.yaw(rots) - quat.yaw(src_rots)
    np.testing.assert_allclose(turned / dt, 1.0, atol=0.01)


def test_a_switch_during_a_blend_is_continuous():
    inert = Inertializer(0.1)
    a_root, a_rots = pose(60.0, x=0.5)
    b_root, b_rots = pose(0.0)
    c_root, c_rots = pose(-45.0, x=-0.2)
    inert.transition(a_root, a_rots, None, None, b_root, b_rots, None, None)
    for _ in range(3):
        shown_root, shown_rots = inert.apply(b_root, b_rots, 1.0 / 30.0)
    inert.transition(b_root, b_rots, None, None, c_root, c_rots, None, None)
    root, rots = inert.apply(c_root, c_rots, 0.0)
    np.testing.assert_allclose(root, shown_root, atol=1e-12)
    assert angle_to(rots, shown_rots).max() < 1e-12


def test_decay_is_the_critical_spring_toward_zero():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4, 3))
    v = rng.normal(size=(4, 3))
    for dt in (0.0, 1.0 / 60.0, 0.5):
        got = decay_spring_implicit(x, v, halflife_to_damping(0.1) / 2.0, dt)
        want = critical_spring(x, v, np.zeros_like(x), 0.1, dt)
        np.testing.assert_allclose(got[0], want[0], atol=1e-14)
        np.testing.assert_allclose(got[1], want[1], atol=1e-14)


def test_scaled_angle_axis_round_trips_and_takes_the_short_arc():
    rng = np.random.default_rng(1)
    q = quat.normalize(rng.normal(size=(500, 4)))
    r = to_scaled_angle_axis(q)
    assert np.all(np.linalg.norm(r, axis=-1) <= np.pi + 1e-12)
    back = from_scaled_angle_axis(r)
    np.testing.assert_allclose(np.abs(np.sum(back * q, axis=-1)), 1.0, atol=1e-12)
    tiny = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), 1e-10)
    np.testing.assert_allclose(to_scaled_angle_axis(tiny), [0.0, 0.0, 1e-10], rtol=1e-9)
    np.testing.assert_allclose(from_scaled_angle_axis(np.zeros(3)), [1.0, 0.0, 0.0, 0.0])


def test_pose_velocities_of_a_joint_turning_one_degree_a_frame():
    fps = 30.0
    rots0 = quat.identity((2,))
    rots1 = np.stack([quat.from_yaw(np.radians(1.0)), quat.identity()])
    vel, ang = pose_velocities(np.zeros(3), rots0, np.array([0.0, 0.0, 0.05]), rots1, 1 / fps)
    np.testing.assert_allclose(vel, [0.0, 0.0, 1.5])
    np.testing.assert_allclose(ang, [[0.0, np.radians(30.0), 0.0], [0.0, 0.0, 0.0]],
                               atol=1e-12)


def test_mismatched_poses_raise():
    inert = Inertializer()
    root, rots = pose(0.0)
    with pytest.raises(ValueError, match="must both be"):
        inert.transition(root, rots, None, None, root, rots[:3], None, None)
    inert.transition(root, rots, None, None, root + 1.0, rots, None, None)
    with pytest.raises(ValueError, match="like the transition"):
        inert.apply(root, rots[:3], 0.01)
    with pytest.raises(ValueError, match="halflife"):
        Inertializer(0.0)
