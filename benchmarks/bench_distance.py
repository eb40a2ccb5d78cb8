"""Benchmark of the tiled window-distance scan (motiongraph.build.minima).

Measures, in one run on the same synthetic data:

1. the tiled local-minimum scan (:func:`motiongraph.build.minima.find_local_minima`), in window
   pairs per second over the whole N×N image (both triangles count, since the result holds
   both directions);
2. a plain per-row numpy baseline: for each row a, the closed form vectorised over all b
   (three matrix-vector products on the same float32 features), timed on a few hundred rows
   and extrapolated; it computes distances only, no minimum test;
3. this machine's float32 GEMM rate, and the pairs/s it implies at 10·k·J flops per pair.

Run as ``python benchmarks/bench_distance.py``; it prints a markdown table for
benchmarks/RESULTS.md. Synthetic motion stands in for the real data set: a character
walking a random smooth path, its 31 joints swinging periodically around the root.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
import tracemalloc
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from motiongraph.build.distance import sample_pair_distances
from motiongraph.build.minima import find_local_minima
from motiongraph.build.windows import WindowFeatures, window_features


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--windows",
        type=int,
        nargs="+",
        default=[4000, 17000],
        help="numbers of windows N to benchmark (default: 4000 17000)",
    )
    parser.add_argument("--k", type=int, default=10, help="window length in frames")
    parser.add_argument("--joints", type=int, default=31, help="joints per frame")
    parser.add_argument(
        "--percentile",
        type=float,
        default=10.0,
        help="threshold as a percentile of sampled pair distances (default 10)",
    )
    parser.add_argument("--band", type=int, default=10, help="diagonal band (windows)")
    parser.add_argument(
        "--tile", type=int, nargs=2, default=None, metavar=("ROWS", "COLS"), help="tile shape"
    )
    parser.add_argument(
        "--baseline-rows", type=int, default=300, help="rows timed for the per-row baseline"
    )
    parser.add_argument(
        "--sweep-tiles", action="store_true", help="also time a few tile shapes at the first N"
    )
    parser.add_argument("--repeat", type=int, default=3, help="timed runs; the best counts")
    parser.add_argument("--seed", type=int, default=0)
    return parser


def synthetic_motion(
    rng: np.random.Generator, n_windows: int, k: int, n_joints: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clips of 400–900 frames with ``n_windows`` windows in all: (positions, starts, stops).

    The root walks at about 1.3 m/s along a path whose heading wanders; each joint sits at a
    fixed body offset plus a periodic swing (stride period ~1 s at 120 Hz), turned with the
    heading.
    """
    lengths: list[int] = []
    while sum(max(n - k + 1, 0) for n in lengths) < n_windows:
        lengths.append(int(rng.integers(400, 900)))
    excess = sum(n - k + 1 for n in lengths) - n_windows
    lengths[-1] -= excess
    offsets = rng.normal(scale=(0.25, 0.45, 0.15), size=(n_joints, 3))
    offsets[:, 1] += 0.9
    clips = []
    for n in lengths:
        t = np.arange(n) / 120.0
        heading = np.cumsum(rng.normal(scale=0.02, size=n)) + rng.uniform(0, 2 * np.pi)
        speed = 1.3 + 0.2 * np.sin(t * rng.uniform(0.1, 0.5))
        root = np.zeros((n, 3))
        root[:, 0] = np.cumsum(np.sin(heading) * speed / 120.0)
        root[:, 2] = np.cumsum(np.cos(heading) * speed / 120.0)
        phase = rng.uniform(0, 2 * np.pi, size=(n_joints, 3))
        swing = 0.15 * np.sin(2 * np.pi * 1.0 * t[:, None, None] + phase)
        local = offsets + swing  # (n, J, 3) in the body frame
        c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
        world = np.empty_like(local)
        world[..., 0] = local[..., 0] * c + local[..., 2] * s + root[:, None, 0]
        world[..., 1] = local[..., 1]
        world[..., 2] = -local[..., 0] * s + local[..., 2] * c + root[:, None, 2]
        clips.append(world)
    stops = np.cumsum(lengths)
    return np.concatenate(clips), stops - np.asarray(lengths), stops


def best_time(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def time_scan(f: WindowFeatures, repeat: int, **kw: object) -> tuple[float, np.ndarray]:
    """Best wall time of find_local_minima over ``repeat`` runs, and its result."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = find_local_minima(f, **kw)
        times.append(time.perf_counter() - t0)
    return min(times), result


def gemm_gflops(n: int = 2048, repeat: int = 5) -> float:
    rng = np.random.default_rng(0)
    a = rng.random((n, n), dtype=np.float32)
    b = rng.random((n, n), dtype=np.float32)
    a @ b  # warm up the thread pool
    return 2.0 * n**3 / best_time(lambda: a @ b, repeat) / 1e9


def per_row_baseline(f: WindowFeatures, rows: int, rng: np.random.Generator) -> float:
    """Pairs/s of the closed form, one row a at a time vectorised over all b."""
    n_pts = f.n_points
    xz, y = f.xz, f.y
    zmx = np.concatenate([xz[:, n_pts:], -xz[:, :n_pts]], axis=1)
    norms = (f.xz_sq + f.y_sq).astype(f.dtype)
    picks = rng.integers(0, f.n_windows, rows)

    def run() -> None:
        for a in picks:
            cos_term = xz @ xz[a]
            sin_term = zmx @ xz[a]
            yy = y @ y[a]
            d = norms + norms[a] - 2.0 * yy - 2.0 * np.sqrt(cos_term**2 + sin_term**2)
            np.maximum(d, 0.0, out=d)

    return rows * f.n_windows / best_time(run, 2)


def blas_info() -> str:
    try:
        config = np.show_config(mode="dicts")
        blas = config["Build Dependencies"]["blas"]
        return f"{blas.get('name')} {blas.get('version')}"
    except Exception:  # numpy < 1.25 has no dict mode; this is only informative
        return "unknown"


def threadpool_info() -> str:
    try:
        from threadpoolctl import threadpool_info as info
    except ImportError:
        return "threadpoolctl not installed"
    return "; ".join(
        f"{p.get('internal_api')} {p.get('version')} threads={p.get('num_threads')} "
        f"arch={p.get('architecture')}"
        for p in info()
    )


def scan_peak_memory(f: WindowFeatures, **kw: object) -> float:
    """Peak memory (MB) that one scan allocates on top of the features (numpy's allocations
    are visible to tracemalloc)."""
    tracemalloc.start()
    try:
        find_local_minima(f, **kw)
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    rng = np.random.default_rng(args.seed)
    k, n_joints = args.k, args.joints
    coretype = os.environ.get("OPENBLAS_CORETYPE")
    print("# bench_distance")
    print(f"python {platform.python_version()}, numpy {np.__version__}, BLAS {blas_info()}")
    print(f"OPENBLAS_CORETYPE={coretype!r}")
    print(f"threadpoolctl: {threadpool_info()}")
    print(f"cpus: {os.cpu_count()}, load average at start: {os.getloadavg()[0]:.2f}")

    gflops = gemm_gflops()
    flops_per_pair = 10 * k * n_joints
    bound = gflops * 1e9 / flops_per_pair
    print(
        f"float32 GEMM 2048^3: {gflops:.1f} GFLOP/s -> {bound / 1e6:.1f} M pairs/s at "
        f"{flops_per_pair} flops/pair ({2 * bound / 1e6:.1f} M/s with symmetry)"
    )

    rows = []
    tile_kw = {} if args.tile is None else {"tile": tuple(args.tile)}
    for n_win in args.windows:
        pos, starts, stops = synthetic_motion(rng, n_win, k, n_joints)
        t0 = time.perf_counter()
        f = window_features(pos, starts, stops, k)
        t_feat = time.perf_counter() - t0
        threshold = float(
            np.percentile(sample_pair_distances(f, 20000, rng, args.band), args.percentile)
        )
        kw = {"threshold": threshold, "diag_band": args.band, **tile_kw}
        t_scan, full = time_scan(f, repeat=args.repeat, **kw)
        pairs = float(n_win) ** 2
        scan_rate = pairs / t_scan
        # Useful flops: the upper triangle only, as symmetry makes the rest free.
        useful_gflops = pairs / 2 * flops_per_pair / t_scan / 1e9
        t_coarse, coarse = time_scan(f, repeat=args.repeat, stride=2, **kw)
        base_rate = per_row_baseline(f, args.baseline_rows, rng)
        n_min, n_coarse = full.size, coarse.size
        print(
            f"\nN={n_win} windows ({pos.shape[0]} frames, {starts.size} clips): features "
            f"{t_feat:.2f} s; threshold p{args.percentile:g} = {threshold:.4g}\n"
            f"  scan: {t_scan:.2f} s = {scan_rate / 1e6:.1f} M pairs/s "
            f"({useful_gflops:.0f} useful GFLOP/s), {n_min} minima\n"
            f"  coarse stride 2: {t_coarse:.2f} s, {n_coarse} minima "
            f"({n_coarse / max(n_min, 1):.0%} as many as the full scan)\n"
            f"  per-row baseline: {base_rate / 1e6:.2f} M pairs/s "
            f"(extrapolated {pairs / base_rate:.1f} s)\n"
            f"  scan / baseline = {scan_rate / base_rate:.1f}x, "
            f"scan / GEMM bound = {scan_rate / bound:.2f}"
        )
        rows.append((n_win, t_scan, scan_rate, t_coarse, base_rate))

        if args.sweep_tiles and n_win == args.windows[0]:
            for shape in [(256, 4096), (512, 4096), (1024, 4096), (2048, 2048), (512, 8192)]:
                t, _ = time_scan(f, repeat=args.repeat, **{**kw, "tile": shape})
                print(f"  tile {shape}: {t:.2f} s = {pairs / t / 1e6:.1f} M pairs/s")
        if n_win == max(args.windows):
            peak = scan_peak_memory(f, **kw)
            print(f"  scan peak allocation: {peak:.0f} MB (features: {feature_mb(f):.0f} MB)")

    print(f"\nload average at end: {os.getloadavg()[0]:.2f} (other work on the cores skews these)")
    print(
        "\n| N windows | pairs | scan s | scan M pairs/s | stride-2 s | per-row M pairs/s "
        "| scan/per-row | GEMM GFLOP/s | bound M pairs/s | scan/bound |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n_win, t_scan, scan_rate, t_coarse, base_rate in rows:
        print(
            f"| {n_win:,} | {n_win**2 / 1e6:.0f} M | {t_scan:.2f} | {scan_rate / 1e6:.1f} "
            f"| {t_coarse:.2f} | {base_rate / 1e6:.2f} | {scan_rate / base_rate:.1f}x "
            f"| {gflops:.0f} | {bound / 1e6:.1f} | {scan_rate / bound:.2f} |"
        )
    print(
        f"\nOPENBLAS_CORETYPE={coretype!r}, {os.cpu_count()} cpus, k={k}, J={n_joints}, "
        f"float32, synthetic walk, threshold = p{args.percentile:g} of sampled D, diagonal "
        f"band {args.band}, best of {args.repeat}. Pairs/s count all N² ordered pairs; the "
        f"bound is GEMM GFLOP/s / {flops_per_pair} flops per pair, without symmetry."
    )
    return 0


def feature_mb(f: WindowFeatures) -> float:
    return (f.xz.nbytes + f.y.nbytes) / 2**20


if __name__ == "__main__":
    raise SystemExit(main())
