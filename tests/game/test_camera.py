"""Tests for game.render.camera: projection, picking, springs and the yaw convention (no GL)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from game.render.camera import CameraParams, FollowCamera

W, H = 1280, 720


def _camera(heading: float = 0.0, root=(0.0, 0.9, 0.0)) -> FollowCamera:
    cam = FollowCamera()
    cam.snap(np.asarray(root), heading=heading)
    return cam


def test_point_straight_ahead_projects_to_screen_centre():
    cam = _camera(heading=0.7)
    ahead = cam.position + 3.0 * cam.forward
    proj = cam.project(ahead, W, H)
    np.testing.assert_allclose(proj.pixels[0], [W / 2, H / 2], atol=1e-9)
    assert proj.visible[0]
    assert proj.depth[0] == pytest.approx(3.0)


def test_focus_projects_to_centre_and_point_behind_is_invisible():
    cam = _camera(heading=-2.0)
    assert np.allclose(cam.project(cam.focus, W, H).pixels, [[W / 2, H / 2]])
    behind = cam.position - cam.forward
    assert not cam.project(behind, W, H).visible[0]


def test_project_matches_gl_matrices():
    cam = _camera(heading=1.1)
    rng = np.random.default_rng(0)
    pts = rng.uniform(-3, 3, size=(20, 3)) + np.array([0.0, 1.0, 6.0])
    clip = (cam.projection_matrix(W / H) @ cam.view_matrix() @ np.c_[pts, np.ones(20)].T).T
    ndc = clip[:, :3] / clip[:, 3:]
    px = np.c_[(ndc[:, 0] + 1) * W / 2, (1 - ndc[:, 1]) * H / 2]
    np.testing.assert_allclose(cam.project(pts, W, H).pixels, px, rtol=1e-12)


def test_screen_right_is_minus_x_when_looking_along_plus_z():
    cam = _camera(heading=0.0)
    left_of_char = cam.focus + np.array([1.0, 0.0, 0.0])  # +X is the character's left
    assert cam.project(left_of_char, W, H).pixels[0, 0] < W / 2


def test_ray_from_pixel_inverts_project_for_floor_points():
    rng = np.random.default_rng(42)
    cam = _camera(heading=0.3, root=(2.0, 0.9, -1.0))
    cam.orbit(40, 60)
    cam.update(0.0, np.array([2.0, 0.9, -1.0]))
    ahead = np.array([math.sin(cam.yaw), 0.0, math.cos(cam.yaw)])
    side = np.array([ahead[2], 0.0, -ahead[0]])
    base = cam.focus * [1, 0, 1]
    pts = (base + rng.uniform(0.5, 15, (200, 1)) * ahead
           + rng.uniform(-3, 3, (200, 1)) * side)
    proj = cam.project(pts, W, H)
    assert proj.visible.sum() > 150  # a few land beside the view; keep the ones on screen
    pts = pts[proj.visible]
    proj = cam.project(pts, W, H)
    origin, d = cam.ray_from_pixel(proj.pixels[:, 0], proj.pixels[:, 1], W, H)
    t = -origin[1] / d[:, 1]
    hits = origin + t[:, None] * d
    np.testing.assert_allclose(hits, pts, atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1.0)


def test_ray_through_centre_is_forward():
    cam = _camera(heading=2.5)
    origin, d = cam.ray_from_pixel(W / 2, H / 2, W, H)
    np.testing.assert_allclose(origin, cam.position)
    np.testing.assert_allclose(d, cam.forward, atol=1e-12)


def test_pick_floor_sky_pixel_is_none_and_floor_pixel_hits():
    cam = _camera(heading=0.0)
    assert cam.pick_floor(W / 2, 0.0, W, H) is None  # top edge: above the horizon
    target = np.array([0.5, 0.0, 4.0])
    px = cam.project(target, W, H).pixels[0]
    hit = cam.pick_floor(px[0], px[1], W, H)
    assert hit is not None
    np.testing.assert_allclose(hit, [0.5, 4.0], atol=1e-9)


def test_pick_floor_respects_max_distance():
    cam = _camera(heading=0.0)
    far = cam.focus * [1, 0, 1] + [0.0, 0.0, 150.0]
    px = cam.project(far, W, H).pixels[0]
    assert cam.pick_floor(px[0], px[1], W, H, max_distance=200.0) is not None
    assert cam.pick_floor(px[0], px[1], W, H, max_distance=100.0) is None


def test_follow_converges_without_overshoot():
    cam = _camera(heading=0.0, root=(0.0, 0.9, 0.0))
    goal = np.array([5.0, 0.9, -3.0])
    xs, zs = [], []
    for _ in range(240):  # 4 s at 60 Hz
        cam.update(1.0 / 60.0, goal)
        xs.append(cam.focus[0])
        zs.append(cam.focus[2])
    xs, zs = np.array(xs), np.array(zs)
    assert (np.diff(xs) >= -1e-12).all() and xs.max() <= 5.0 + 1e-12
    assert (np.diff(zs) <= 1e-12).all() and zs.min() >= -3.0 - 1e-12
    assert xs[-1] == pytest.approx(5.0, abs=1e-3)
    assert zs[-1] == pytest.approx(-3.0, abs=1e-3)
    assert cam.focus[1] == pytest.approx(cam.params.focus_height)


def test_follow_is_independent_of_dt_slicing():
    a, b = _camera(), _camera()
    goal = np.array([3.0, 0.0, 1.0])
    for _ in range(60):
        a.update(1.0 / 60.0, goal)
    for _ in range(20):
        b.update(1.0 / 20.0, goal)
    np.testing.assert_allclose(a.focus, b.focus, atol=1e-12)


def test_zero_halflives_snap_focus_and_zoom_in_one_tick():
    cam = FollowCamera(CameraParams(follow_halflife=0.0, zoom_halflife=0.0))
    cam.snap(np.array([1.0, 0.9, 2.0]), heading=0.0)
    cam.zoom(1)
    cam.update(0.01, np.array([5.0, 0.9, -3.0]))
    np.testing.assert_array_equal(cam.focus, [5.0, cam.params.focus_height, -3.0])
    assert cam.distance == cam.distance_goal
    cam.update(0.01, np.array([5.0, 0.9, -3.0]))  # no velocity left over: nothing moves
    np.testing.assert_array_equal(cam.focus, [5.0, cam.params.focus_height, -3.0])
    assert cam.distance == cam.distance_goal


def test_free_mode_ignores_target_and_toggle_returns():
    cam = _camera()
    assert cam.toggle_follow() is False
    before = cam.focus
    cam.update(1.0, np.array([10.0, 0.0, 10.0]))
    np.testing.assert_array_equal(cam.focus, before)
    assert cam.toggle_follow() is True
    cam.update(3.0, np.array([10.0, 0.0, 10.0]))
    assert cam.focus[0] == pytest.approx(10.0, abs=1e-2)


def test_camera_behind_character_facing_plus_z_has_yaw_zero():
    cam = _camera(heading=0.0)
    assert cam.yaw == pytest.approx(0.0)
    assert cam.position[2] < cam.focus[2]  # behind: at smaller z
    assert cam.forward[2] > 0.0


def test_yaw_matches_heading_convention():
    for heading in (math.pi / 2, -math.pi / 2, 1.0, 3.0):
        cam = _camera(heading=heading)
        f = cam.forward
        assert cam.yaw == pytest.approx(math.atan2(f[0], f[2]))
        assert cam.yaw == pytest.approx(heading)


def test_auto_yaw_swings_behind_heading_the_short_way():
    cam = _camera(heading=3.0)
    target = np.zeros(3)
    for _ in range(600):
        cam.update(1.0 / 60.0, target, target_heading=-3.0)  # 0.28 rad away across +-pi
    assert abs(((cam.yaw - -3.0) + math.pi) % (2 * math.pi) - math.pi) < 1e-3


def test_orbit_changes_yaw_and_pitch_and_holds_auto_yaw():
    cam = _camera(heading=0.0)
    speed = cam.params.orbit_speed
    pitch0 = cam.pitch
    cam.orbit(100, 20)
    assert cam.yaw == pytest.approx(-100 * speed)  # drag right turns the view right
    assert cam.pitch == pytest.approx(pitch0 + 20 * speed)
    cam.update(0.5, np.zeros(3), target_heading=0.0)  # within the hold: no swing back
    assert cam.yaw == pytest.approx(-100 * speed)
    cam.orbit(0, 1e6)
    assert cam.pitch == pytest.approx(math.radians(cam.params.max_pitch_deg))


def test_zoom_changes_distance_through_spring():
    cam = _camera()
    d0 = cam.distance
    cam.zoom(2)
    assert cam.distance_goal == pytest.approx(d0 / cam.params.zoom_step**2)
    assert cam.distance == d0  # no time has passed
    cam.update(2.0, np.zeros(3))
    assert cam.distance == pytest.approx(cam.distance_goal, abs=1e-6)
    cam.zoom(-1000)
    assert cam.distance_goal == cam.params.max_distance


def test_pan_moves_focus_on_ground_plane_and_enters_free_mode():
    cam = _camera(heading=0.0)
    f0 = cam.focus
    cam.pan(100, 0)  # drag right: world slides right, focus moves screen-left (+X here)
    assert not cam.follow
    assert cam.focus[0] > f0[0]
    assert cam.focus[1] == pytest.approx(f0[1])
    cam.pan(0, 100)  # drag down: focus moves away from the viewer (+Z here)
    assert cam.focus[2] > f0[2]


def test_reset_restores_follow_pitch_and_distance():
    cam = _camera()
    cam.pan(50, 50)
    cam.orbit(300, 100)
    cam.zoom(5)
    cam.reset(np.array([3.0, 0.9, 4.0]), heading=1.0)
    assert cam.follow
    assert cam.yaw == pytest.approx(1.0)
    assert cam.pitch == pytest.approx(math.radians(cam.params.pitch_deg))
    assert cam.distance == pytest.approx(cam.params.distance)
    np.testing.assert_allclose(cam.focus, [3.0, cam.params.focus_height, 4.0])


def test_invalid_inputs_raise():
    with pytest.raises(ValueError, match="dt must be"):
        FollowCamera().update(-0.1, np.zeros(3))
    with pytest.raises(ValueError, match="aspect"):
        FollowCamera().projection_matrix(0.0)
    with pytest.raises(ValueError, match="fov_y_deg"):
        CameraParams(fov_y_deg=0.0)


def test_negative_halflife_is_rejected():
    with pytest.raises(ValueError, match="yaw_halflife must be >= 0 seconds"):
        CameraParams(yaw_halflife=-0.1)
