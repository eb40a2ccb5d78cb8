"""Transition decisions independent of the GEMM's summation order: the error bound, the
float64 reference, and the same graph bytes with any BLAS thread count."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from motiongraph.build import decisions, distance, gemm, minima, windows
from tests.build.windowdata import clips, pair_set, random_walk
from tests.paths import MOCAP


@pytest.fixture(scope="module")
def float32_clips() -> windows.WindowFeatures:
    """Four clips of a smooth random walk, float32 operands, metre-sized positions."""
    rng = np.random.default_rng(11)
    pos = random_walk(rng, 400, 6) + np.array([0.0, 1.0, 0.0])
    starts, stops = clips([120, 90, 100, 90])
    return windows.window_features(pos, starts, stops, 6, dtype=np.float32)


def test_gemm_tile_is_within_the_error_bound_of_the_reference(float32_clips):
    f = float32_clips
    tile = distance.distance_matrix(f).astype(np.float64) / 2.0
    a, b = np.meshgrid(np.arange(f.n_windows), np.arange(f.n_windows), indexing="ij")
    ref = decisions.reference_half_distance(f, a.ravel(), b.ravel()).reshape(tile.shape)
    kappa, tau = decisions.gemm_error_factor(f.n_points, f.dtype)
    h = decisions.half_norms(f)
    bound = kappa * (h[:, None] + h[None, :]) + tau
    assert np.all(np.abs(tile - ref) <= bound)
    # The bound is not vacuous: it is far below the distances that decide transitions.
    assert np.median(bound) < 1e-2 * np.median(ref)


def test_reference_of_a_pair_does_not_depend_on_the_other_pairs_of_the_call(float32_clips):
    f = float32_clips
    rng = np.random.default_rng(3)
    a = rng.integers(0, f.n_windows, 5000)
    b = rng.integers(0, f.n_windows, 5000)
    batch = decisions.reference_half_distance(f, a, b)
    alone = np.array([decisions.reference_half_distance(f, a[i : i + 1], b[i : i + 1])[0]
                      for i in range(0, 5000, 97)])
    np.testing.assert_array_equal(batch[::97], alone)
    shuffled = rng.permutation(5000)
    np.testing.assert_array_equal(decisions.reference_half_distance(f, a[shuffled], b[shuffled]),
                                  batch[shuffled])


def test_reference_is_symmetric_and_matches_the_pair_distance(float32_clips):
    f = float32_clips
    rng = np.random.default_rng(4)
    a = rng.integers(0, f.n_windows, 2000)
    b = rng.integers(0, f.n_windows, 2000)
    ref = decisions.reference_half_distance(f, a, b)
    np.testing.assert_array_equal(ref, decisions.reference_half_distance(f, b, a))
    np.testing.assert_allclose(2.0 * ref, distance.pair_distances(f, a, b), rtol=1e-6, atol=1e-9)


def test_gemm_error_factor_refuses_windows_too_long_for_a_bound():
    with pytest.raises(ValueError, match="too many"):
        decisions.gemm_error_factor(10**7, np.float32)


@pytest.mark.parametrize("sparse_fraction", [0.0, 1.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_minima_stay_the_same_when_gemm_values_move_within_the_error_bound(
    float32_clips, monkeypatch, sparse_fraction, seed
):
    # What another BLAS thread count does to the tile, at its worst: every cell moves by up
    # to the proven bound. The decisions must not move with it.
    f = float32_clips
    monkeypatch.setattr(minima, "_SPARSE_FRACTION", sparse_fraction)
    sample = distance.sample_pair_distances(f, 4000, rng=0, diag_band=3)
    threshold = float(np.percentile(sample, 20))
    expected = minima.find_local_minima(f, threshold, 3, tile=(37, 53))
    assert len(expected) > 20
    kappa, _ = decisions.gemm_error_factor(f.n_points, f.dtype)
    rng = np.random.default_rng(seed)
    exact_gemms = gemm.gemms

    def perturbed(xz_r, y_r, xz_c, zmx_c, y_c, out, buf_a, buf_b):
        a, b, g = exact_gemms(xz_r, y_r, xz_c, zmx_c, y_c, out, buf_a, buf_b)
        # The h columns of the G operands are the half norms of rows and columns.
        h = y_r[:, -2].astype(np.float64)[:, None] + y_c[:, -1].astype(np.float64)[None, :]
        g += (0.9 * kappa * h * rng.uniform(-1.0, 1.0, g.shape)).astype(g.dtype)
        return a, b, g

    monkeypatch.setattr(minima, "gemms", perturbed)
    for tile in [(37, 53), 64, (11, 200)]:
        moved = minima.find_local_minima(f, threshold, 3, tile=tile)
        assert pair_set(moved) == pair_set(expected)
        np.testing.assert_array_equal(moved["d"], expected["d"])


def test_coarse_to_fine_minima_are_local_minima_of_the_reference(float32_clips):
    f = float32_clips
    rec = minima.find_local_minima(f, np.inf, 3, stride=3)
    assert len(rec)
    for a, b in zip(rec["a"][:40].tolist(), rec["b"][:40].tolist(), strict=True):
        centre = decisions.reference_half_distance(f, np.array([a]), np.array([b]))[0]
        for da in (-1, 0, 1):
            for db in (-1, 0, 1):
                na, nb = a + da, b + db
                if not (0 <= na < f.n_windows and 0 <= nb < f.n_windows):
                    continue
                if f.window_clip[na] != f.window_clip[a] or f.window_clip[nb] != f.window_clip[b]:
                    continue
                other = decisions.reference_half_distance(f, np.array([na]), np.array([nb]))[0]
                assert centre <= other


def _build_with_threads(threads: str | None, out, *args: str) -> bytes:
    env = dict(os.environ)
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.pop(name, None)
        if threads is not None:
            env[name] = threads
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "-q", "-o", str(out),
                        *args], capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    return out.read_bytes()


def test_a_small_real_set_gives_the_same_bytes_with_1_2_and_4_blas_threads(tmp_path):
    cmu = MOCAP / "cmu16"
    files = [str(cmu / f"16_{n}.amc") for n in (15, 16, 17, 18, 19, 35, 36, 37, 38, 39)]
    args = (*files, "--asf", str(cmu / "16.asf"), "--threshold", "0.08")
    reference = _build_with_threads(None, tmp_path / "default.bin", *args)
    for threads in ("1", "2", "4"):
        assert _build_with_threads(threads, tmp_path / f"t{threads}.bin", *args) == reference


def test_the_bundled_set_gives_the_same_bytes_with_one_blas_thread(tmp_path, default_graph_path):
    # The bundled set is large enough for OpenBLAS to split its GEMMs across threads.
    assert _build_with_threads("1", tmp_path / "one.bin") == default_graph_path.read_bytes()


def _grid_minima(ref: np.ndarray, cells: list[tuple[int, int]], threshold_half: float):
    """Cells of ``cells`` that are minima of the grid ``ref`` below the threshold (every
    neighbour inside the grid exists)."""
    out = set()
    for r, c in cells:
        block = ref[max(r - 1, 0) : r + 2, max(c - 1, 0) : c + 2]
        if ref[r, c] < threshold_half and ref[r, c] <= block.min():
            out.add((r, c))
    return out


def test_certify_minima_keeps_ties_and_asks_only_for_the_references_it_needs():
    # R on a 7×7 grid: two basins, one with a tie, cells near the threshold, and GEMM values
    # E = R moved by less than the bound delta.
    ref = np.full((7, 7), 1.0)
    ref[2, 2] = ref[2, 3] = 0.2  # a tie: both are minima (R(c) <= R(n))
    ref[3, 2] = 0.205  # unsure against (2, 2), and not a minimum
    ref[4, 4], ref[4, 5] = 0.3, 0.301  # a minimum with an unsure neighbour that is no candidate
    ref[1, 5] = 0.499  # below the threshold by less than delta, alone: a minimum
    ref[5, 1], ref[6, 0] = 0.502, 0.5105  # above the threshold, its neighbour within 2·delta
    threshold_half, delta = 0.5, 0.01
    cells = [(2, 2), (2, 3), (3, 2), (4, 4), (1, 5), (5, 1), (3, 3)]
    rng = np.random.default_rng(5)
    gemm = ref + rng.uniform(-0.4 * delta, 0.4 * delta, ref.shape)
    gemm[5, 1] = 0.496  # within delta of the threshold, so R must decide
    rows = np.array([r for r, _ in cells])
    cols = np.array([c for _, c in cells])
    offsets = minima._NEIGHBOUR_OFFSETS
    neigh = np.array([[gemm[r + dr, c + dc] for dr, dc in offsets] for r, c in cells])
    exists = np.ones_like(neigh, dtype=bool)
    asked: list[tuple[int, int]] = []

    def reference(r: np.ndarray, c: np.ndarray) -> np.ndarray:
        asked.extend(zip(r.tolist(), c.tolist(), strict=True))
        return ref[r, c]

    ok = decisions.certify_minima(gemm[rows, cols], neigh, exists, np.full(len(cells), delta),
                                  threshold_half, rows, cols, offsets, reference)
    kept = {cell for cell, k in zip(cells, ok.tolist(), strict=True) if k}
    assert kept == _grid_minima(ref, cells, threshold_half) == {(2, 2), (2, 3), (4, 4), (1, 5)}
    assert len(asked) == len(set(asked))  # each pair once
    assert (4, 5) in asked  # the unsure neighbour of a standing centre
    assert (6, 0) not in asked  # its centre is above the threshold: no need
    assert (3, 3) not in asked  # surely above its neighbours: settled by E alone


@pytest.mark.parametrize("part", ["floor", "height"])
def test_gemm_error_bound_holds_when_the_norm_is_all_floor_extent_or_all_height(part):
    # The bound shares H between the floor extent (x, z) and the heights (y): check both
    # extremes on float32 windows with large norms and close neighbours.
    rng = np.random.default_rng(21)
    n_frames, n_joints = 160, 12
    pos = random_walk(rng, n_frames, n_joints) * 4.0
    if part == "floor":
        pos[..., 1] = 1.0  # every window at the same heights: y is the offset, y_sq = 0
    else:
        pos[..., [0, 2]] = 0.0  # every joint on the vertical axis: xz = 0
    starts, stops = clips([80, 80])
    f = windows.window_features(pos, starts, stops, 6, dtype=np.float32)
    tile = distance.distance_matrix(f).astype(np.float64) / 2.0
    a, b = np.meshgrid(np.arange(f.n_windows), np.arange(f.n_windows), indexing="ij")
    ref = decisions.reference_half_distance(f, a.ravel(), b.ravel()).reshape(tile.shape)
    kappa, tau = decisions.gemm_error_factor(f.n_points, f.dtype)
    h = decisions.half_norms(f)
    assert np.all(np.abs(tile - ref) <= kappa * (h[:, None] + h[None, :]) + tau)
    other = f.y_sq if part == "floor" else f.xz_sq
    assert np.max(other) < 1e-6 * np.max(h)
