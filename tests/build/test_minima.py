"""The tiled local-minimum scan against a naive full-matrix search, and its clip, band,
exclusion, coarse-to-fine and argument rules."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.build import decisions, distance, minima, tiles, windows
from tests.build.windowdata import (
    clips,
    naive_minima,
    pair_set,
    periodic_motion,
    random_walk,
)

# ----------------------------------------------------------------------------- local minima


@pytest.mark.parametrize("tile", [1000, 7, 3, (2, 5), (16, 40), (50, 9)])
@pytest.mark.parametrize("sparse_fraction", [0.0, 1.0])
def test_tiled_minima_equal_naive_full_matrix_minima(
    multi_clip, monkeypatch, tile, sparse_fraction
):
    # 0.0 forces the dense separable-filter path, 1.0 the per-candidate gather path.
    monkeypatch.setattr(minima, "_SPARSE_FRACTION", sparse_fraction)
    _, f = multi_clip
    sample = distance.distance_matrix(f)
    for threshold, band in [(np.inf, 0), (float(np.percentile(sample, 30)), 3)]:
        rec = minima.find_local_minima(f, threshold, band, tile=tile)
        expected = naive_minima(f, threshold, band)
        assert expected
        assert pair_set(rec) == expected
        assert len(rec) == len(expected)  # each minimum exactly once
        np.testing.assert_allclose(rec["d"], sample[rec["a"], rec["b"]], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("sparse_fraction", [0.0, 1.0])
def test_threaded_row_blocks_give_the_same_minima(multi_clip, monkeypatch, sparse_fraction):
    # Force the thread pool on tiny tiles, with row blocks that cut clips and tiles.
    monkeypatch.setattr(minima, "_SPARSE_FRACTION", sparse_fraction)
    monkeypatch.setattr(minima, "_PARALLEL_MIN_CELLS", 0)
    monkeypatch.setattr(minima, "_ROW_BLOCK", 4)
    monkeypatch.setattr(minima, "_elementwise_threads", lambda: 2)
    _, f = multi_clip
    expected = naive_minima(f, np.inf, 2)
    for tile in [(11, 30), (50, 200), 7]:
        rec = minima.find_local_minima(f, np.inf, 2, tile=tile)
        assert pair_set(rec) == expected
        assert len(rec) == len(expected)


def test_minima_halo_on_tile_borders_inside_one_clip():
    # One long clip; tiles of 4 rows cut it everywhere, so most minima sit near a border.
    rng = np.random.default_rng(8)
    pos = random_walk(rng, 70, 2)
    f = windows.window_features(pos, [0], [70], 3, dtype=np.float64)
    expected = naive_minima(f, np.inf, 1)
    for tile in [4, (4, 4), (5, 3)]:
        assert pair_set(minima.find_local_minima(f, np.inf, 1, tile=tile)) == expected


def test_minima_come_in_both_directions_with_equal_distance(multi_clip):
    _, f = multi_clip
    rec = minima.find_local_minima(f, np.inf, 2, tile=16)
    forward = {(a, b): (d, t) for a, b, d, t in rec[["a", "b", "d", "theta"]].tolist()}
    for (a, b), (d, theta) in forward.items():
        d_back, theta_back = forward[(b, a)]
        assert d_back == d
        assert np.cos(theta_back) == pytest.approx(np.cos(theta))
        assert np.sin(theta_back) == pytest.approx(-np.sin(theta))
    assert np.all(np.diff(rec["a"]) >= 0)


def test_minima_alignment_fields_match_alignment(multi_clip):
    _, f = multi_clip
    rec = minima.find_local_minima(f, np.inf, 2)
    theta, x0, z0 = distance.alignment(f, rec["a"], rec["b"])
    np.testing.assert_allclose(rec["theta"], theta)
    np.testing.assert_allclose(rec["x0"], x0)
    np.testing.assert_allclose(rec["z0"], z0)


def test_diagonal_band_is_skipped(multi_clip):
    _, f = multi_clip
    for band in [0, 4, 30]:
        rec = minima.find_local_minima(f, np.inf, band, tile=9)
        same = f.window_clip[rec["a"]] == f.window_clip[rec["b"]]
        gap = np.abs(rec["a"] - rec["b"])
        assert np.all(gap[same] > band)
        assert pair_set(rec) == naive_minima(f, np.inf, band)


def test_neighbours_of_different_clips_do_not_count():
    rng = np.random.default_rng(9)
    pos = random_walk(rng, 60, 3)
    f = windows.window_features(pos, [0, 30], [30, 60], 4, dtype=np.float64)
    found = pair_set(minima.find_local_minima(f, np.inf, 0, tile=5))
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
    rec = minima.find_local_minima(f, np.inf, 0, tile=20, exclude_clip_pairs=same_clip)
    assert pair_set(rec) == naive_minima(f, np.inf, 0, exclude=same_clip)
    one_way = np.zeros((3, 3), dtype=bool)
    one_way[0, 2] = True  # transitions from clip 0 to clip 2 only are dropped
    rec = minima.find_local_minima(f, np.inf, 0, tile=20, exclude_clip_pairs=one_way)
    assert pair_set(rec) == naive_minima(f, np.inf, 0, exclude=one_way)


@pytest.mark.parametrize("stride", [2, 3])
def test_coarse_to_fine_returns_a_subset_of_true_minima(stride):
    rng = np.random.default_rng(10)
    pos = periodic_motion(rng, 300, 4)
    starts, stops = clips([130, 170])
    f = windows.window_features(pos, starts, stops, 6, dtype=np.float64)
    threshold = float(np.percentile(distance.sample_pair_distances(f, 2000, rng), 20))
    truth = naive_minima(f, threshold, 4)
    coarse = minima.find_local_minima(f, threshold, 4, tile=64, stride=stride)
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
    minima.find_local_minima(
        f, np.inf, 0, tile=(20, 50), progress=lambda d, t: calls.append((d, t))
    )
    total = calls[0][1]
    assert calls == [(i, total) for i in range(1, total + 1)]
    # Strips of 20 rows with blocks from each strip's start: only upper tiles are computed.
    assert total == sum(len(range(i0, 108, 50)) for i0 in range(0, 108, 20))


def test_float32_scan_agrees_with_float64(multi_clip):
    pos, f64 = multi_clip
    starts, stops = clips([50, 12, 58])
    f32 = windows.window_features(pos, starts, stops, 5)
    threshold = float(np.percentile(distance.distance_matrix(f64), 25))
    r64 = pair_set(minima.find_local_minima(f64, threshold, 2))
    r32 = pair_set(minima.find_local_minima(f32, threshold, 2))
    assert len(r64 & r32) >= 0.9 * len(r64 | r32)


def _reference_minima(f: windows.WindowFeatures, threshold: float, band: int) -> set:
    """Minima by the documented rules on the float64 reference R of every pair."""
    n = f.n_windows
    a, b = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    ref = decisions.reference_half_distance(f, a.ravel(), b.ravel()).reshape(n, n)
    padded = np.full((n + 2, n + 2), np.inf)
    padded[1:-1, 1:-1] = ref
    clip = f.window_clip
    exists = {0: np.ones(n, dtype=bool), -1: np.r_[False, clip[1:] == clip[:-1]],
              1: np.r_[clip[:-1] == clip[1:], False]}
    is_min = ref < threshold / 2.0
    for da in (-1, 0, 1):
        for db in (-1, 0, 1):
            if da or db:
                present = exists[da][:, None] & exists[db][None, :]
                is_min &= (ref <= padded[1 + da : 1 + da + n, 1 + db : 1 + db + n]) | ~present
    a, b = np.nonzero(is_min)
    keep = ~((clip[a] == clip[b]) & (np.abs(f.window_start[a] - f.window_start[b]) <= band))
    return set(zip(a[keep].tolist(), b[keep].tolist(), strict=True))


@pytest.mark.parametrize("sparse_fraction", [0.0, 1.0])
def test_float32_minima_are_the_reference_minima_with_many_clip_edges(
    monkeypatch, sparse_fraction
):
    # Short clips put a clip edge every few rows and columns, and a held pose makes
    # identical windows, so cells tie with their neighbours and the float64 reference must
    # decide; both the dense filter and the gathered test must match R exactly.
    monkeypatch.setattr(minima, "_SPARSE_FRACTION", sparse_fraction)
    rng = np.random.default_rng(12)
    lengths = [9, 14, 7, 20, 11, 8, 16, 12, 10, 18]
    pos = periodic_motion(rng, sum(lengths), 4)
    starts, stops = clips(lengths)
    pos[starts[3] + 5 : starts[3] + 13] = pos[starts[3] + 5]  # a held pose: exact ties
    f = windows.window_features(pos, starts, stops, 4, dtype=np.float32)
    asked = []
    exact = tiles.reference_half_distance

    def counted(features, a, b):
        asked.append(np.size(a))
        return exact(features, a, b)

    # the tile task (build/tiles.py) asks for the reference values
    monkeypatch.setattr(tiles, "reference_half_distance", counted)
    threshold = float(np.percentile(distance.distance_matrix(f), 40))
    for tile in [(7, 11), (16, 40), 1000]:
        rec = minima.find_local_minima(f, threshold, 2, tile=tile)
        assert pair_set(rec) == _reference_minima(f, threshold, 2)
    assert sum(asked) > 0  # the reference did decide some cells


def test_no_windows_or_zero_threshold_gives_no_minima(multi_clip):
    _, f = multi_clip
    assert minima.find_local_minima(f, 0.0, 0).size == 0
    empty = windows.window_features(np.zeros((3, 2, 3)), [0], [3], 5)
    rec = minima.find_local_minima(empty, np.inf, 0)
    assert rec.size == 0
    assert rec.dtype == minima.MINIMA_DTYPE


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
        minima.find_local_minima(f, **args)


