"""The window distance's closed form against brute-force optimisation, its float32 accuracy,
weights, and random pair sampling for thresholds."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.build import distance, windows
from tests.build.windowdata import (
    brute_force,
    clips,
    move,
    random_walk,
    weighted_sq,
    window_cloud,
)

# ----------------------------------------------------------------------------- the metric


def test_distance_and_angle_match_brute_force_optimisation():
    rng = np.random.default_rng(0)
    pos = rng.normal(size=(30, 4, 3))
    pos[..., 1] += 1.0
    starts, stops = clips([14, 16])
    f = windows.window_features(pos, starts, stops, 3, rng.uniform(0.2, 2.0, 4), dtype=np.float64)
    a = np.array([0, 3, 11, 20, 5])
    b = np.array([7, 15, 2, 12, 24])
    d_matrix = distance.distance_matrix(f)[a, b]
    d_pairs = distance.pair_distances(f, a, b)
    theta, x0, z0 = distance.alignment(f, a, b)
    for i in range(a.size):
        d_ref, t_ref, x_ref, z_ref = brute_force(
            window_cloud(pos, f, a[i]), window_cloud(pos, f, b[i]), f.weights
        )
        assert d_matrix[i] == pytest.approx(d_ref, rel=1e-6)
        assert d_pairs[i] == pytest.approx(d_ref, rel=1e-6)
        assert abs(np.angle(np.exp(1j * (theta[i] - t_ref)))) < 1e-6
        assert (x0[i], z0[i]) == pytest.approx((x_ref, z_ref), abs=1e-6)


def test_tapered_weights_match_brute_force():
    rng = np.random.default_rng(1)
    pos = rng.normal(size=(20, 3, 3))
    k = 4
    taper = np.outer(np.array([0.2, 1.0, 1.0, 0.5]), np.array([1.0, 0.3, 2.0]))
    f = windows.window_features(pos, [0], [20], k, taper, dtype=np.float64)
    np.testing.assert_array_equal(f.weights, taper)
    for a, b in [(0, 9), (12, 3), (5, 16)]:
        d_ref, t_ref, _, _ = brute_force(window_cloud(pos, f, a), window_cloud(pos, f, b), taper)
        assert distance.pair_distances(f, a, b) == pytest.approx(d_ref, rel=1e-6)
        assert distance.distance_matrix(f, [a], [b])[0, 0] == pytest.approx(d_ref, rel=1e-6)
        theta = distance.alignment(f, a, b)[0]
        assert abs(np.angle(np.exp(1j * (theta - t_ref)))) < 1e-6


def test_positive_theta_turns_plus_z_towards_plus_x():
    # Window b: two joints on +Z; window a: the same on +X. T maps b onto a by +90°.
    pos = np.array([[[0.0, 1.0, 1.0], [0.0, 1.0, 2.0]], [[1.0, 1.0, 0.0], [2.0, 1.0, 0.0]]])
    f = windows.window_features(pos, [0, 1], [1, 2], 1, dtype=np.float64)
    theta, x0, z0 = distance.alignment(f, 1, 0)
    assert float(theta) == pytest.approx(np.pi / 2)
    assert (float(x0), float(z0)) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert float(distance.pair_distances(f, 1, 0)) == pytest.approx(0.0, abs=1e-12)


def test_applying_alignment_to_original_points_gives_the_minimum():
    rng = np.random.default_rng(2)
    pos = random_walk(rng, 40, 5) + np.array([3.0, 0.0, -7.0])  # far from the origin
    w = rng.uniform(0.1, 1.0, 5)
    f = windows.window_features(pos, [0], [40], 6, w, dtype=np.float64)
    a, b = 4, 27
    theta, x0, z0 = (float(v) for v in distance.alignment(f, a, b))
    p, q = window_cloud(pos, f, a), window_cloud(pos, f, b)
    best = weighted_sq(p, move(q, theta, x0, z0), f.weights)
    assert best == pytest.approx(float(distance.pair_distances(f, a, b)), rel=1e-10)
    for dt, dx, dz in [(1e-3, 0, 0), (-1e-3, 0, 0), (0, 1e-3, 0), (0, 0, -1e-3)]:
        assert weighted_sq(p, move(q, theta + dt, x0 + dx, z0 + dz), f.weights) > best


def test_moved_copy_of_a_clip_has_zero_distance_and_the_known_transform():
    rng = np.random.default_rng(3)
    original = random_walk(rng, 30, 5)
    turn, tx, tz = 2.5, 1.5, -4.0
    copy = move(original, turn, tx, tz)
    f = windows.window_features(np.concatenate([original, copy]), [0, 30], [30, 60], 8)
    n0 = 30 - 8 + 1
    s = np.arange(n0)
    # Window s of the copy against window s of the original: T must redo the move.
    theta, x0, z0 = distance.alignment(f, n0 + s, s)
    np.testing.assert_allclose(theta, turn, atol=1e-5)
    np.testing.assert_allclose(x0, tx, atol=1e-5)
    np.testing.assert_allclose(z0, tz, atol=1e-5)
    # The other way round it must undo it: applying it to the copy gives the original back.
    theta, x0, z0 = distance.alignment(f, s[:1], n0 + s[:1])
    back = move(copy, float(theta[0]), float(x0[0]), float(z0[0]))
    np.testing.assert_allclose(back, original, atol=1e-5)
    assert np.all(distance.pair_distances(f, n0 + s, s) < 1e-8)
    assert np.all(np.diag(distance.distance_matrix(f, n0 + s, s)) < 1e-3)  # float32 GEMM


def test_float32_features_are_accurate_far_from_the_origin():
    rng = np.random.default_rng(4)
    pos = random_walk(rng, 200, 31) + np.array([40.0, 0.0, -25.0])
    starts, stops = clips([120, 80])
    f64 = windows.window_features(pos, starts, stops, 10, dtype=np.float64)
    f32 = windows.window_features(pos, starts, stops, 10)
    assert f32.dtype == np.float32
    d64 = distance.distance_matrix(f64)
    d32 = distance.distance_matrix(f32)
    off = ~np.eye(f64.n_windows, dtype=bool)
    rel = np.abs(d32[off] - d64[off]) / d64[off]
    assert np.median(rel) < 1e-5
    assert np.quantile(rel, 0.99) < 1e-3


def test_pair_distance_block_equals_the_matrix_block(multi_clip):
    _, f = multi_clip
    rows, cols = np.array([3, 50, 7]), np.arange(40, 60)
    np.testing.assert_allclose(
        distance.pair_distance_block(f, rows, cols), distance.distance_matrix(f)[np.ix_(rows, cols)]
    )
    np.testing.assert_allclose(
        distance.pair_distance_block(f, rows, cols),
        distance.pair_distances(f, rows[:, None], cols),
        rtol=1e-9,
        atol=1e-12,
    )


def test_zero_weight_joints_are_ignored():
    rng = np.random.default_rng(5)
    pos = random_walk(rng, 25, 4)
    w = np.array([1.0, 0.0, 2.0, 1.0])
    f = windows.window_features(pos, [0], [25], 5, w, dtype=np.float64)
    assert f.n_points == 5 * 3
    wild = pos.copy()
    wild[:, 1] = rng.normal(scale=100.0, size=(25, 3))
    g = windows.window_features(wild, [0], [25], 5, w, dtype=np.float64)
    np.testing.assert_allclose(distance.distance_matrix(g), distance.distance_matrix(f), rtol=1e-12)
    np.testing.assert_allclose(g.centroid, f.centroid)
    # A whole zero-weight frame of a (k, J) taper is ignored the same way.
    taper = np.ones((5, 4))
    taper[2] = 0.0
    h = windows.window_features(pos, [0], [25], 5, taper, dtype=np.float64)
    assert h.n_points == 4 * 4
    d_ref, _, _, _ = brute_force(window_cloud(pos, h, 1), window_cloud(pos, h, 14), taper)
    assert distance.pair_distances(h, 1, 14) == pytest.approx(d_ref, rel=1e-6)


# ----------------------------------------------------------------------------- sampling


def test_sample_pair_distances_draws_allowed_pairs(multi_clip):
    _, f = multi_clip
    d, a, b = distance.sample_pair_distances(
        f, 500, np.random.default_rng(11), 3, return_pairs=True
    )
    assert d.shape == a.shape == b.shape == (500,)
    same = f.window_clip[a] == f.window_clip[b]
    assert np.all(np.abs(a - b)[same] > 3)
    np.testing.assert_allclose(d, distance.distance_matrix(f)[a, b], rtol=1e-9, atol=1e-12)
    again = distance.sample_pair_distances(f, 500, 11, 3)
    np.testing.assert_array_equal(again, d)


def test_sample_pair_distances_without_allowed_pairs_raises():
    f = windows.window_features(np.zeros((6, 2, 3)), [0], [6], 3)
    with pytest.raises(ValueError, match="no window pair is allowed"):
        distance.sample_pair_distances(f, 10, 0, diag_band=3)
