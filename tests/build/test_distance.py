"""Tests of motiongraph.build.distance: the closed form against brute force, the tiled minima
against a naive full-matrix search, and the clip, band and weight rules."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from motiongraph.build import distance as dm

# ----------------------------------------------------------------------------- fixtures


def random_walk(rng: np.random.Generator, n_frames: int, n_joints: int) -> np.ndarray:
    """Smooth synthetic motion (F, J, 3): each joint a random walk, about 1 m up."""
    steps = rng.normal(scale=0.05, size=(n_frames, n_joints, 3))
    pos = np.cumsum(steps, axis=0) + rng.normal(scale=0.5, size=(1, n_joints, 3))
    pos[..., 1] += 1.0
    return pos


def periodic_motion(rng: np.random.Generator, n_frames: int, n_joints: int) -> np.ndarray:
    """Gait-like motion (F, J, 3): sines of 30–60 frame periods plus a slow drift.

    Its distance image is smooth on the scale of a frame, like 120 Hz capture.
    """
    t = np.arange(n_frames)[:, None, None]
    period = rng.uniform(30.0, 60.0, size=(1, n_joints, 3))
    phase = rng.uniform(0.0, 2.0 * np.pi, size=(1, n_joints, 3))
    amplitude = rng.uniform(0.1, 0.4, size=(1, n_joints, 3))
    drift = np.cumsum(rng.normal(scale=0.005, size=(n_frames, n_joints, 3)), axis=0)
    pos = amplitude * np.sin(2.0 * np.pi * t / period + phase) + drift
    pos[..., 1] += 1.0
    return pos


def clips(lengths: list[int]) -> tuple[np.ndarray, np.ndarray]:
    stops = np.cumsum(lengths)
    return stops - np.asarray(lengths), stops


def move(pos: np.ndarray, theta: float, x0: float, z0: float) -> np.ndarray:
    """T of algorithms.md §1 applied to (..., 3) points."""
    c, s = np.cos(theta), np.sin(theta)
    out = pos.copy()
    out[..., 0] = pos[..., 0] * c + pos[..., 2] * s + x0
    out[..., 2] = -pos[..., 0] * s + pos[..., 2] * c + z0
    return out


def weighted_sq(p: np.ndarray, q: np.ndarray, w: np.ndarray) -> float:
    return float((w[..., None] * (p - q) ** 2).sum())


def brute_force(p: np.ndarray, q: np.ndarray, w: np.ndarray) -> tuple[float, float, float, float]:
    """min over θ of the objective with x0, z0 solved in closed form for each θ.

    A dense θ grid finds the basin, then bounded Brent refines it: no use of the closed form.
    p, q are (k, J, 3) clouds, w (k, J). Returns (D, theta, x0, z0).
    """
    total = w.sum()

    def solve(theta: float) -> tuple[float, float, float]:
        moved = move(q, theta, 0.0, 0.0)
        x0 = float((w * (p[..., 0] - moved[..., 0])).sum() / total)
        z0 = float((w * (p[..., 2] - moved[..., 2])).sum() / total)
        return weighted_sq(p, move(q, theta, x0, z0), w), x0, z0

    grid = np.linspace(-np.pi, np.pi, 721)
    values = [solve(t)[0] for t in grid]
    t0 = grid[int(np.argmin(values))]
    step = grid[1] - grid[0]
    res = minimize_scalar(
        lambda t: solve(t)[0],
        bounds=(t0 - step, t0 + step),
        method="bounded",
        options={"xatol": 1e-11},
    )
    theta = float(np.angle(np.exp(1j * res.x)))
    d, x0, z0 = solve(theta)
    return d, theta, x0, z0


def window_cloud(pos: np.ndarray, f: dm.WindowFeatures, window: int) -> np.ndarray:
    s = int(f.window_start[window])
    return pos[s : s + f.k]


def naive_minima(
    f: dm.WindowFeatures,
    threshold: float,
    band: int,
    exclude: np.ndarray | None = None,
    clip: np.ndarray | None = None,
) -> set[tuple[int, int]]:
    """Local minima from the whole matrix with the documented neighbour and clip rules."""
    d = dm.distance_matrix(f).astype(np.float64)
    n = f.n_windows
    clip = f.window_clip if clip is None else clip
    padded = np.full((n + 2, n + 2), np.inf)
    padded[1:-1, 1:-1] = d
    exists = {0: np.ones(n, dtype=bool)}
    exists[-1] = np.r_[False, clip[1:] == clip[:-1]]
    exists[1] = np.r_[clip[:-1] == clip[1:], False]
    is_min = d < threshold
    for da in (-1, 0, 1):
        for db in (-1, 0, 1):
            if da == db == 0:
                continue
            neighbour = padded[1 + da : 1 + da + n, 1 + db : 1 + db + n]
            present = exists[da][:, None] & exists[db][None, :]
            is_min &= (d <= neighbour) | ~present
    a, b = np.nonzero(is_min)
    keep = ~((clip[a] == clip[b]) & (np.abs(f.window_start[a] - f.window_start[b]) <= band))
    if exclude is not None:
        keep &= ~exclude[clip[a], clip[b]]
    return set(zip(a[keep].tolist(), b[keep].tolist(), strict=True))


def pair_set(rec: np.ndarray) -> set[tuple[int, int]]:
    return set(zip(rec["a"].tolist(), rec["b"].tolist(), strict=True))


@pytest.fixture(scope="module")
def multi_clip() -> tuple[np.ndarray, dm.WindowFeatures]:
    """Three clips of 50, 12 and 58 frames (k = 5 → 46 + 8 + 54 = 108 windows)."""
    rng = np.random.default_rng(7)
    pos = random_walk(rng, 120, 3)
    starts, stops = clips([50, 12, 58])
    return pos, dm.window_features(pos, starts, stops, 5, dtype=np.float64)


# ----------------------------------------------------------------------------- the metric


def test_distance_and_angle_match_brute_force_optimisation():
    rng = np.random.default_rng(0)
    pos = rng.normal(size=(30, 4, 3))
    pos[..., 1] += 1.0
    starts, stops = clips([14, 16])
    f = dm.window_features(pos, starts, stops, 3, rng.uniform(0.2, 2.0, 4), dtype=np.float64)
    a = np.array([0, 3, 11, 20, 5])
    b = np.array([7, 15, 2, 12, 24])
    d_matrix = dm.distance_matrix(f)[a, b]
    d_pairs = dm.pair_distances(f, a, b)
    theta, x0, z0 = dm.alignment(f, a, b)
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
    f = dm.window_features(pos, [0], [20], k, taper, dtype=np.float64)
    np.testing.assert_array_equal(f.weights, taper)
    for a, b in [(0, 9), (12, 3), (5, 16)]:
        d_ref, t_ref, _, _ = brute_force(window_cloud(pos, f, a), window_cloud(pos, f, b), taper)
        assert dm.pair_distances(f, a, b) == pytest.approx(d_ref, rel=1e-6)
        assert dm.distance_matrix(f, [a], [b])[0, 0] == pytest.approx(d_ref, rel=1e-6)
        theta = dm.alignment(f, a, b)[0]
        assert abs(np.angle(np.exp(1j * (theta - t_ref)))) < 1e-6


def test_positive_theta_turns_plus_z_towards_plus_x():
    # Window b: two joints on +Z; window a: the same on +X. T maps b onto a by +90°.
    pos = np.array([[[0.0, 1.0, 1.0], [0.0, 1.0, 2.0]], [[1.0, 1.0, 0.0], [2.0, 1.0, 0.0]]])
    f = dm.window_features(pos, [0, 1], [1, 2], 1, dtype=np.float64)
    theta, x0, z0 = dm.alignment(f, 1, 0)
    assert float(theta) == pytest.approx(np.pi / 2)
    assert (float(x0), float(z0)) == pytest.approx((0.0, 0.0), abs=1e-12)
    assert float(dm.pair_distances(f, 1, 0)) == pytest.approx(0.0, abs=1e-12)


def test_applying_alignment_to_original_points_gives_the_minimum():
    rng = np.random.default_rng(2)
    pos = random_walk(rng, 40, 5) + np.array([3.0, 0.0, -7.0])  # far from the origin
    w = rng.uniform(0.1, 1.0, 5)
    f = dm.window_features(pos, [0], [40], 6, w, dtype=np.float64)
    a, b = 4, 27
    theta, x0, z0 = (float(v) for v in dm.alignment(f, a, b))
    p, q = window_cloud(pos, f, a), window_cloud(pos, f, b)
    best = weighted_sq(p, move(q, theta, x0, z0), f.weights)
    assert best == pytest.approx(float(dm.pair_distances(f, a, b)), rel=1e-10)
    for dt, dx, dz in [(1e-3, 0, 0), (-1e-3, 0, 0), (0, 1e-3, 0), (0, 0, -1e-3)]:
        assert weighted_sq(p, move(q, theta + dt, x0 + dx, z0 + dz), f.weights) > best


def test_moved_copy_of_a_clip_has_zero_distance_and_the_known_transform():
    rng = np.random.default_rng(3)
    original = random_walk(rng, 30, 5)
    turn, tx, tz = 2.5, 1.5, -4.0
    copy = move(original, turn, tx, tz)
    f = dm.window_features(np.concatenate([original, copy]), [0, 30], [30, 60], 8)
    n0 = 30 - 8 + 1
    s = np.arange(n0)
    # Window s of the copy against window s of the original: T must redo the move.
    theta, x0, z0 = dm.alignment(f, n0 + s, s)
    np.testing.assert_allclose(theta, turn, atol=1e-5)
    np.testing.assert_allclose(x0, tx, atol=1e-5)
    np.testing.assert_allclose(z0, tz, atol=1e-5)
    # The other way round it must undo it: applying it to the copy gives the original back.
    theta, x0, z0 = dm.alignment(f, s[:1], n0 + s[:1])
    back = move(copy, float(theta[0]), float(x0[0]), float(z0[0]))
    np.testing.assert_allclose(back, original, atol=1e-5)
    assert np.all(dm.pair_distances(f, n0 + s, s) < 1e-8)
    assert np.all(np.diag(dm.distance_matrix(f, n0 + s, s)) < 1e-3)  # float32 GEMM


def test_float32_features_are_accurate_far_from_the_origin():
    rng = np.random.default_rng(4)
    pos = random_walk(rng, 200, 31) + np.array([40.0, 0.0, -25.0])
    starts, stops = clips([120, 80])
    f64 = dm.window_features(pos, starts, stops, 10, dtype=np.float64)
    f32 = dm.window_features(pos, starts, stops, 10)
    assert f32.dtype == np.float32
    d64 = dm.distance_matrix(f64)
    d32 = dm.distance_matrix(f32)
    off = ~np.eye(f64.n_windows, dtype=bool)
    rel = np.abs(d32[off] - d64[off]) / d64[off]
    assert np.median(rel) < 1e-5
    assert np.quantile(rel, 0.99) < 1e-3


def test_pair_distance_block_equals_the_matrix_block(multi_clip):
    _, f = multi_clip
    rows, cols = np.array([3, 50, 7]), np.arange(40, 60)
    np.testing.assert_allclose(
        dm.pair_distance_block(f, rows, cols), dm.distance_matrix(f)[np.ix_(rows, cols)]
    )
    np.testing.assert_allclose(
        dm.pair_distance_block(f, rows, cols),
        dm.pair_distances(f, rows[:, None], cols),
        rtol=1e-9,
        atol=1e-12,
    )


def test_zero_weight_joints_are_ignored():
    rng = np.random.default_rng(5)
    pos = random_walk(rng, 25, 4)
    w = np.array([1.0, 0.0, 2.0, 1.0])
    f = dm.window_features(pos, [0], [25], 5, w, dtype=np.float64)
    assert f.n_points == 5 * 3
    wild = pos.copy()
    wild[:, 1] = rng.normal(scale=100.0, size=(25, 3))
    g = dm.window_features(wild, [0], [25], 5, w, dtype=np.float64)
    np.testing.assert_allclose(dm.distance_matrix(g), dm.distance_matrix(f), rtol=1e-12)
    np.testing.assert_allclose(g.centroid, f.centroid)
    # A whole zero-weight frame of a (k, J) taper is ignored the same way.
    taper = np.ones((5, 4))
    taper[2] = 0.0
    h = dm.window_features(pos, [0], [25], 5, taper, dtype=np.float64)
    assert h.n_points == 4 * 4
    d_ref, _, _, _ = brute_force(window_cloud(pos, h, 1), window_cloud(pos, h, 14), taper)
    assert dm.pair_distances(h, 1, 14) == pytest.approx(d_ref, rel=1e-6)


# ----------------------------------------------------------------------------- windows


def test_windows_never_straddle_clips():
    pos = np.zeros((30, 2, 3))
    starts, stops = np.array([0, 10, 13, 20]), np.array([10, 13, 20, 30])
    f = dm.window_features(pos, starts, stops, 4)
    assert f.n_windows == 7 + 0 + 4 + 7
    np.testing.assert_array_equal(f.clip_window_starts, [0, 7, 7, 11])
    np.testing.assert_array_equal(f.clip_window_stops, [7, 7, 11, 18])
    c = f.window_clip
    assert np.all(f.window_start >= starts[c])
    assert np.all(f.window_start + f.k <= stops[c])
    np.testing.assert_array_equal(f.window_start[7:11], [13, 14, 15, 16])


def test_features_are_read_only(multi_clip):
    _, f = multi_clip
    for name in ("xz", "y", "centroid", "window_start", "window_clip", "clip_window_starts"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(f, name)[0] = 0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"positions": np.zeros((10, 2))}, r"shape \(F, J, 3\)"),
        ({"stops": [11]}, "clip 0 is frames 0..11"),
        ({"k": 0}, "k must be an integer >= 1"),
        ({"weights": np.ones(3)}, r"weights must have shape \(2,\) or \(4, 2\)"),
        ({"weights": [1.0, -1.0]}, "finite and >= 0"),
        ({"weights": [0.0, 0.0]}, "all zero"),
        ({"dtype": np.float16}, "float32 or float64"),
        ({"starts": [0.0]}, "starts must be integers"),
    ],
)
def test_window_features_rejects_bad_input(kwargs, match):
    args = {"positions": np.zeros((10, 2, 3)), "starts": [0], "stops": [10], "k": 4}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        dm.window_features(**args)


def test_window_features_rejects_nan_positions():
    pos = np.zeros((10, 2, 3))
    pos[6, 1, 2] = np.nan
    with pytest.raises(ValueError, match="frame 6"):
        dm.window_features(pos, [0], [10], 4)


# ----------------------------------------------------------------------------- local minima


@pytest.mark.parametrize("tile", [1000, 7, 3, (2, 5), (16, 40), (50, 9)])
@pytest.mark.parametrize("sparse_fraction", [0.0, 1.0])
def test_tiled_minima_equal_naive_full_matrix_minima(
    multi_clip, monkeypatch, tile, sparse_fraction
):
    # 0.0 forces the dense separable-filter path, 1.0 the per-candidate gather path.
    monkeypatch.setattr(dm, "_SPARSE_FRACTION", sparse_fraction)
    _, f = multi_clip
    sample = dm.distance_matrix(f)
    for threshold, band in [(np.inf, 0), (float(np.percentile(sample, 30)), 3)]:
        rec = dm.find_local_minima(f, threshold, band, tile=tile)
        expected = naive_minima(f, threshold, band)
        assert expected
        assert pair_set(rec) == expected
        assert len(rec) == len(expected)  # each minimum exactly once
        np.testing.assert_allclose(rec["d"], sample[rec["a"], rec["b"]], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("sparse_fraction", [0.0, 1.0])
def test_threaded_row_blocks_give_the_same_minima(multi_clip, monkeypatch, sparse_fraction):
    # Force the thread pool on tiny tiles, with row blocks that cut clips and tiles.
    monkeypatch.setattr(dm, "_SPARSE_FRACTION", sparse_fraction)
    monkeypatch.setattr(dm, "_PARALLEL_MIN_CELLS", 0)
    monkeypatch.setattr(dm, "_ROW_BLOCK", 4)
    monkeypatch.setattr(dm, "_elementwise_threads", lambda: 2)
    _, f = multi_clip
    expected = naive_minima(f, np.inf, 2)
    for tile in [(11, 30), (50, 200), 7]:
        rec = dm.find_local_minima(f, np.inf, 2, tile=tile)
        assert pair_set(rec) == expected
        assert len(rec) == len(expected)


def test_minima_halo_on_tile_borders_inside_one_clip():
    # One long clip; tiles of 4 rows cut it everywhere, so most minima sit near a border.
    rng = np.random.default_rng(8)
    pos = random_walk(rng, 70, 2)
    f = dm.window_features(pos, [0], [70], 3, dtype=np.float64)
    expected = naive_minima(f, np.inf, 1)
    for tile in [4, (4, 4), (5, 3)]:
        assert pair_set(dm.find_local_minima(f, np.inf, 1, tile=tile)) == expected


def test_minima_come_in_both_directions_with_equal_distance(multi_clip):
    _, f = multi_clip
    rec = dm.find_local_minima(f, np.inf, 2, tile=16)
    forward = {(a, b): (d, t) for a, b, d, t in rec[["a", "b", "d", "theta"]].tolist()}
    for (a, b), (d, theta) in forward.items():
        d_back, theta_back = forward[(b, a)]
        assert d_back == d
        assert np.cos(theta_back) == pytest.approx(np.cos(theta))
        assert np.sin(theta_back) == pytest.approx(-np.sin(theta))
    assert np.all(np.diff(rec["a"]) >= 0)


def test_minima_alignment_fields_match_alignment(multi_clip):
    _, f = multi_clip
    rec = dm.find_local_minima(f, np.inf, 2)
    theta, x0, z0 = dm.alignment(f, rec["a"], rec["b"])
    np.testing.assert_allclose(rec["theta"], theta)
    np.testing.assert_allclose(rec["x0"], x0)
    np.testing.assert_allclose(rec["z0"], z0)


def test_diagonal_band_is_skipped(multi_clip):
    _, f = multi_clip
    for band in [0, 4, 30]:
        rec = dm.find_local_minima(f, np.inf, band, tile=9)
        same = f.window_clip[rec["a"]] == f.window_clip[rec["b"]]
        gap = np.abs(rec["a"] - rec["b"])
        assert np.all(gap[same] > band)
        assert pair_set(rec) == naive_minima(f, np.inf, band)


def test_neighbours_of_different_clips_do_not_count():
    rng = np.random.default_rng(9)
    pos = random_walk(rng, 60, 3)
    f = dm.window_features(pos, [0, 30], [30, 60], 4, dtype=np.float64)
    found = pair_set(dm.find_local_minima(f, np.inf, 0, tile=5))
    assert found == naive_minima(f, np.inf, 0)
    # The same test blind to clips (one clip id for all windows, no band) differs exactly on
    # the rows and columns next to the clip boundary.
    blind = naive_minima(f, np.inf, -1, clip=np.zeros(f.n_windows, dtype=np.int64))
    blind = {(a, b) for a, b in blind if a != b}
    edges = {int(f.clip_window_stops[0]) - 1, int(f.clip_window_starts[1])}
    differ = found ^ blind
    assert differ
    assert all(a in edges or b in edges for a, b in differ)


def test_exclude_clip_pairs_drops_those_blocks(multi_clip):
    _, f = multi_clip
    same_clip = np.eye(3, dtype=bool)
    rec = dm.find_local_minima(f, np.inf, 0, tile=20, exclude_clip_pairs=same_clip)
    assert pair_set(rec) == naive_minima(f, np.inf, 0, exclude=same_clip)
    one_way = np.zeros((3, 3), dtype=bool)
    one_way[0, 2] = True  # transitions from clip 0 to clip 2 only are dropped
    rec = dm.find_local_minima(f, np.inf, 0, tile=20, exclude_clip_pairs=one_way)
    assert pair_set(rec) == naive_minima(f, np.inf, 0, exclude=one_way)


@pytest.mark.parametrize("stride", [2, 3])
def test_coarse_to_fine_returns_a_subset_of_true_minima(stride):
    rng = np.random.default_rng(10)
    pos = periodic_motion(rng, 300, 4)
    starts, stops = clips([130, 170])
    f = dm.window_features(pos, starts, stops, 6, dtype=np.float64)
    threshold = float(np.percentile(dm.sample_pair_distances(f, 2000, rng), 20))
    truth = naive_minima(f, threshold, 4)
    coarse = dm.find_local_minima(f, threshold, 4, tile=64, stride=stride)
    found = pair_set(coarse)
    assert found
    assert found <= truth
    assert len(found) == len(coarse)
    assert np.all(coarse["d"] < threshold)
    # On an image that is smooth per frame the coarse pass still finds most minima.
    assert len(found) >= 0.7 * len(truth)


def test_progress_is_reported_per_tile(multi_clip):
    _, f = multi_clip
    calls: list[tuple[int, int]] = []
    dm.find_local_minima(f, np.inf, 0, tile=(20, 50), progress=lambda d, t: calls.append((d, t)))
    total = calls[0][1]
    assert calls == [(i, total) for i in range(1, total + 1)]
    # Strips of 20 rows with blocks from each strip's start: only upper tiles are computed.
    assert total == sum(len(range(i0, 108, 50)) for i0 in range(0, 108, 20))


def test_float32_scan_agrees_with_float64(multi_clip):
    pos, f64 = multi_clip
    starts, stops = clips([50, 12, 58])
    f32 = dm.window_features(pos, starts, stops, 5)
    threshold = float(np.percentile(dm.distance_matrix(f64), 25))
    r64 = pair_set(dm.find_local_minima(f64, threshold, 2))
    r32 = pair_set(dm.find_local_minima(f32, threshold, 2))
    assert len(r64 & r32) >= 0.9 * len(r64 | r32)


def test_no_windows_or_zero_threshold_gives_no_minima(multi_clip):
    _, f = multi_clip
    assert dm.find_local_minima(f, 0.0, 0).size == 0
    empty = dm.window_features(np.zeros((3, 2, 3)), [0], [3], 5)
    rec = dm.find_local_minima(empty, np.inf, 0)
    assert rec.size == 0
    assert rec.dtype == dm.MINIMA_DTYPE


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"threshold": np.nan}, "NaN"),
        ({"diag_band": -1}, "diag_band"),
        ({"tile": 0}, "tile"),
        ({"tile": (4, 4, 4)}, "tile"),
        ({"stride": 0}, "stride"),
        ({"exclude_clip_pairs": np.eye(2, dtype=bool)}, r"shape \(3, 3\)"),
    ],
)
def test_find_local_minima_rejects_bad_arguments(multi_clip, kwargs, match):
    _, f = multi_clip
    args = {"threshold": 1.0, "diag_band": 0}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        dm.find_local_minima(f, **args)


# ----------------------------------------------------------------------------- sampling


def test_sample_pair_distances_draws_allowed_pairs(multi_clip):
    _, f = multi_clip
    d, a, b = dm.sample_pair_distances(f, 500, np.random.default_rng(11), 3, return_pairs=True)
    assert d.shape == a.shape == b.shape == (500,)
    same = f.window_clip[a] == f.window_clip[b]
    assert np.all(np.abs(a - b)[same] > 3)
    np.testing.assert_allclose(d, dm.distance_matrix(f)[a, b], rtol=1e-9, atol=1e-12)
    again = dm.sample_pair_distances(f, 500, 11, 3)
    np.testing.assert_array_equal(again, d)


def test_sample_pair_distances_without_allowed_pairs_raises():
    f = dm.window_features(np.zeros((6, 2, 3)), [0], [6], 3)
    with pytest.raises(ValueError, match="no window pair is allowed"):
        dm.sample_pair_distances(f, 10, 0, diag_band=3)
