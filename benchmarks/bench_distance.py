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

Real data (``--real DIR...``, off by default): the clips are loaded as ``mgbuild`` loads
them (30 Hz, k = 10) and scanned with the features, threshold and diagonal band of the
build itself (the scan limit of :func:`motiongraph.build.transitions.find_transitions`:
the largest label threshold or the bridge limit, 16 cm RMS), between two measurements of
the GEMM bound, so that the ratio is of one run on a loaded machine. Folders not found as
given are looked up under ``SHARED/mocap`` (``--real cmu/16 cmu/14 cmu/127``). With
``--compare SRC`` the same scan also runs on the library in the folder ``SRC`` (e.g. an
older commit from ``git archive``), in a child process on the same features, and the two
results are checked to be identical; ``--split`` also times the scan's GEMMs alone (the
same tiles and shapes) and its ``combine`` pass, to show where the rest of the time goes.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

# The library under test: this checkout, or (for the child of --compare) the folder in
# BENCH_DISTANCE_SRC.
sys.path.insert(
    0, os.environ.get("BENCH_DISTANCE_SRC") or str(Path(__file__).resolve().parents[1])
)

from motiongraph.build.distance import sample_pair_distances
from motiongraph.build.minima import find_local_minima
from motiongraph.build.windows import WindowFeatures, window_features

ROOT = Path(__file__).resolve().parents[1]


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
    parser.add_argument(
        "--real",
        nargs="+",
        metavar="DIR",
        help="scan real clips instead (folders, files or manifests; e.g. cmu/16 cmu/14)",
    )
    parser.add_argument(
        "--shared",
        type=Path,
        default=ROOT.parent / "shared",
        help="the shared folder whose mocap/ holds --real clips (default ../shared)",
    )
    parser.add_argument(
        "--compare",
        type=Path,
        metavar="SRC",
        help="with --real: also scan with the library in this folder, on the same features",
    )
    parser.add_argument(
        "--split", action="store_true", help="with --real: also time the GEMMs alone"
    )
    parser.add_argument("--child-scan", type=Path, help=argparse.SUPPRESS)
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
    if args.child_scan is not None:
        return child_scan(args.child_scan)
    if args.real:
        return real_main(args)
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


# ------------------------------------------------------------------------------- real data


@dataclasses.dataclass(frozen=True)
class RealScan:
    """What the build's scan gets: features, threshold (m² · weight) and diagonal band."""

    features: WindowFeatures
    threshold: float
    band: int
    scan_m: float


def real_scan_inputs(paths: Sequence[str], shared: Path) -> tuple[RealScan, float]:
    """The features, threshold and band that ``mgbuild PATHS`` scans, and the load time (s).

    The threshold comes from the build's own rule
    (:func:`motiongraph.build.transitions.find_transitions`, run here with a coarse stride
    so that its own scan is cheap): the largest label threshold or the bridge limit.
    """
    from motiongraph.build.clipset import load_clipset
    from motiongraph.build.pipeline import BuildParams, specs_from_paths
    from motiongraph.build.transitions import find_transitions

    resolved = []
    for raw in paths:
        p = Path(raw)
        if not p.exists() and (shared / "mocap" / p).exists():
            p = shared / "mocap" / p
        resolved.append(str(p))
    t0 = time.perf_counter()
    params = BuildParams()
    tp = dataclasses.replace(params.transitions, stride=16)
    k = tp.window_frames(params.fps)
    specs = specs_from_paths(resolved, None, 120.0)
    clips = load_clipset(specs, params.fps, min_frames=k + 1)
    search = find_transitions(clips, tp)
    seconds = time.perf_counter() - t0
    scan_m = max(max(search.label_threshold_m.values()),
                 tp.bridge_max_m if tp.bridges_per_pair > 0 else 0.0)
    f = search.features
    band = max(1, round(tp.diag_band_s * clips.fps))
    return RealScan(f, scan_m**2 * f.total_weight, band, scan_m), seconds


def minima_digest(rec: np.ndarray) -> str:
    """sha256 of the minima records: equal digests mean bit-identical results."""
    return hashlib.sha256(np.ascontiguousarray(rec).tobytes()).hexdigest()[:16]


def save_scan(path: Path, scan: RealScan) -> None:
    f = scan.features
    arrays = {fl.name: np.asarray(getattr(f, fl.name)) for fl in dataclasses.fields(f)}
    np.savez(path, threshold=scan.threshold, band=scan.band, scan_m=scan.scan_m, **arrays)


def load_scan(path: Path) -> RealScan:
    data = np.load(path)
    fields = {}
    for fl in dataclasses.fields(WindowFeatures):
        v = data[fl.name]
        fields[fl.name] = v.item() if v.ndim == 0 else v
    fields["k"] = int(fields["k"])
    fields["total_weight"] = float(fields["total_weight"])
    return RealScan(WindowFeatures(**fields), float(data["threshold"]), int(data["band"]),
                    float(data["scan_m"]))


def child_scan(path: Path) -> int:
    """The scan of --compare, in the library of BENCH_DISTANCE_SRC: one JSON line."""
    scan = load_scan(path)
    seconds, cpu, rec = timed_scan(scan)
    print(json.dumps({"seconds": seconds, "cpu": cpu, "minima": int(rec.size),
                      "digest": minima_digest(rec)}))
    return 0


def timed_scan(scan: RealScan) -> tuple[float, float, np.ndarray]:
    """Wall and CPU seconds of one scan, and its minima."""
    t0, c0 = time.perf_counter(), time.process_time()
    rec = find_local_minima(scan.features, scan.threshold, scan.band)
    return time.perf_counter() - t0, time.process_time() - c0, rec


def gemm_only_seconds(f: WindowFeatures, tile: tuple[int, int] = (512, 4096)) -> tuple[
        float, float]:
    """Wall time of the scan's GEMMs alone over its tiles (with the one-window halo), and
    of its ``combine`` pass, for the split of where the scan's time goes."""
    from motiongraph.build.gemm import Operands, combine, gemms

    ops = Operands.build(f, None)
    n = f.n_windows
    t_rows, t_cols = min(tile[0], n), min(tile[1], n)
    e = np.empty((t_rows + 2, t_cols + 2), dtype=f.dtype)
    a, b = np.empty_like(e), np.empty_like(e)
    t_gemm = t_comb = 0.0
    for i0 in range(0, n, t_rows):
        r_lo, r_hi = max(i0 - 1, 0), min(i0 + t_rows + 1, n)
        for j0 in range(i0, n, t_cols):
            c_lo, c_hi = max(j0 - 1, 0), min(j0 + t_cols + 1, n)
            hr, hc = r_hi - r_lo, c_hi - c_lo
            t0 = time.perf_counter()
            out = gemms(ops.xz[r_lo:r_hi], ops.yr[r_lo:r_hi], ops.xz[c_lo:c_hi],
                        ops.zmx[c_lo:c_hi], ops.yc[c_lo:c_hi], e[:hr, :hc], a[:hr, :hc],
                        b[:hr, :hc])
            t1 = time.perf_counter()
            combine(*out)
            t_gemm += t1 - t0
            t_comb += time.perf_counter() - t1
    return t_gemm, t_comb


def real_main(args: argparse.Namespace) -> int:
    coretype = os.environ.get("OPENBLAS_CORETYPE")
    print("# bench_distance --real")
    print(f"python {platform.python_version()}, numpy {np.__version__}, BLAS {blas_info()}")
    print(f"OPENBLAS_CORETYPE={coretype!r}, cpus: {os.cpu_count()}, "
          f"load average at start: {os.getloadavg()[0]:.2f}")
    print(f"clips: {' '.join(args.real)}")
    scan, t_load = real_scan_inputs(args.real, args.shared)
    f = scan.features
    n = f.n_windows
    pairs = float(n) ** 2
    flops_per_pair = 10 * f.n_points
    print(f"N = {n} windows, k = {f.k}, L = {f.n_points} points, scan limit "
          f"{scan.scan_m * 100:.1f} cm RMS (threshold {scan.threshold:.4g}), band {scan.band}; "
          f"loaded in {t_load:.1f} s")

    def bound() -> float:
        return gemm_gflops() * 1e9 / flops_per_pair

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        npz = Path(tmp) / "scan.npz"
        if args.compare is not None:
            save_scan(npz, scan)
        b_before = bound()
        t_scan, cpu, rec = timed_scan(scan)
        rows.append(("this checkout", t_scan, cpu, rec.size, minima_digest(rec)))
        if args.compare is not None:
            env = dict(os.environ, BENCH_DISTANCE_SRC=str(args.compare.resolve()))
            out = subprocess.run([sys.executable, __file__, "--child-scan", str(npz)],
                                 env=env, capture_output=True, text=True, check=True)
            child = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append((f"--compare {args.compare}", child["seconds"], child["cpu"],
                         child["minima"], child["digest"]))
        b_after = bound()
    b_mean = (b_before + b_after) / 2.0
    print(f"GEMM bound: {b_before / 1e6:.1f} M pairs/s before the scans, "
          f"{b_after / 1e6:.1f} after ({flops_per_pair} flops/pair)")
    if args.split:
        t_gemm, t_comb = gemm_only_seconds(f)
        g_pairs = sum_tile_pairs(n)
        print(f"the scan's GEMMs alone: {t_gemm:.2f} s for {g_pairs / 1e6:.0f} M computed "
              f"pairs ({g_pairs / t_gemm / 1e6:.1f} M pairs/s); combine {t_comb:.2f} s")
    print(f"load average at end: {os.getloadavg()[0]:.2f}")
    print("\n| library | N | pairs | scan s | CPU s | M pairs/s | GEMM bound M pairs/s "
          "| scan/bound | minima | digest |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for name, t, cpu, m, digest in rows:
        rate = pairs / t
        print(f"| {name} | {n:,} | {pairs / 1e6:.0f} M | {t:.1f} | {cpu:.1f} "
              f"| {rate / 1e6:.1f} | {b_mean / 1e6:.1f} | {rate / b_mean:.2f} | {m:,} "
              f"| `{digest}` |")
    if len(rows) > 1:
        same = rows[0][4] == rows[1][4]
        print(f"\nidentical minima: {'yes' if same else 'NO'}; speed-up "
              f"{rows[1][1] / rows[0][1]:.2f}x wall, {rows[1][2] / rows[0][2]:.2f}x CPU")
    print(f"\nPairs/s count all N² ordered pairs (the scan computes one triangle and "
          f"mirrors it); the bound is the float32 GEMM rate of 2048³ / {flops_per_pair} "
          "flops per pair, the mean of the two measurements.")
    return 0


def sum_tile_pairs(n: int, tile: tuple[int, int] = (512, 4096)) -> float:
    """Window pairs the scan's GEMMs compute, halos included."""
    total = 0.0
    for i0 in range(0, n, tile[0]):
        hr = min(i0 + tile[0] + 1, n) - max(i0 - 1, 0)
        for j0 in range(i0, n, tile[1]):
            total += hr * (min(j0 + tile[1] + 1, n) - max(j0 - 1, 0))
    return total


if __name__ == "__main__":
    raise SystemExit(main())
