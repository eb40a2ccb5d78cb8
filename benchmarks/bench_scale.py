"""Scale benchmark: a whole library in one graph, in this process and on local Dask workers.

Builds a clip set (default: the nine CMU subjects of ``../shared/mocap/cmu/`` relative to the
repository root: 16, 03, 05, 14, 17, 29, 49, 127, 135, retargeted onto subject 16) once per
configuration, each in a fresh child process, and reports for each:

- the time of every build stage, end to end, and the peak memory: the build process's own
  peak RSS (``ru_maxrss``), its peak anonymous and file-backed RSS (sampled from
  ``/proc``; the file-backed part is the memory-mapped features, pages the kernel can
  drop), and the peak RSS summed over its whole process tree (the Dask workers too);
- the distance tiles: count, seconds per tile (p50 / p95; on Dask from the workers' task
  stream), and the distance stage's window pairs/s against the float32 GEMM-bound rate of
  ``bench_distance.py``'s measure, taken in the same run (GFLOP/s / 10·k·J flops a pair);
- with ``--workers 1 2 …``: the same build on a local cluster of that many single-threaded
  workers, its speed-up over the one-process build, and whether the graph files are
  byte-identical.

Usage: ``python benchmarks/bench_scale.py [CLIPS...] [--fps 30] [--window 0.333]
[--clips N] [--workers 1 2] [--no-serial]``. ``--clips N`` takes the first N clips of each
subject folder, for a quick look.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

SUBJECTS = ("16", "03", "05", "14", "17", "29", "49", "127", "135")


def default_sets() -> list[Path]:
    """The nine subject folders under ``../shared/mocap/cmu`` of the repository root."""
    return [ROOT.parent / "shared" / "mocap" / "cmu" / s for s in SUBJECTS]


def clip_paths(paths: list[Path], per_folder: int | None) -> list[str]:
    """The clips to build: each folder's first ``per_folder`` AMC/BVH files, or all."""
    out: list[str] = []
    for p in paths:
        if p.is_dir() and per_folder is not None:
            files = sorted(f for f in p.iterdir() if f.suffix.lower() in (".amc", ".bvh"))
            out.extend(str(f) for f in files[:per_folder])
        else:
            out.append(str(p))
    return out


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("clips", nargs="*", help="clip files or folders (default: nine subjects)")
    p.add_argument("--fps", type=float, default=30.0, help="graph rate, Hz (default 30)")
    p.add_argument("--window", type=float, default=1 / 3, help="window, s (default 1/3)")
    p.add_argument("--clips", dest="per_folder", type=int, default=None, metavar="N",
                   help="first N clips of each folder only")
    p.add_argument("--workers", type=int, nargs="*", default=[],
                   help="also build on local Dask clusters of these sizes")
    p.add_argument("--no-serial", action="store_true", help="skip the one-process build")
    p.add_argument("--tile", type=int, nargs=2, default=None, metavar=("ROWS", "COLS"))
    p.add_argument("--child", help=argparse.SUPPRESS)
    return p


# ------------------------------------------------------------------------- the child


def child(spec: dict) -> dict:
    """One build, instrumented; runs in a fresh process."""
    from motiongraph.build.executor import DaskExecutor
    from motiongraph.build.pipeline import BuildParams, RunOptions, build, specs_from_paths
    from motiongraph.build.transitions import TransitionParams

    out = Path(spec["out"])
    params = BuildParams(fps=spec["fps"], transitions=TransitionParams(window_s=spec["window"]))
    specs = specs_from_paths(spec["clips"], None, None, allow_outside=True)
    stamps: list[float] = []

    def progress(stage: str, total: int):
        if stage != "distance":
            return None

        def step(done: int, total_now: int) -> None:
            stamps.append(time.perf_counter())

        return step

    tile = tuple(spec["tile"]) if spec["tile"] else None
    t_cluster = time.perf_counter()
    executor = DaskExecutor.local(spec["workers"]) if spec["workers"] else None
    t_cluster = time.perf_counter() - t_cluster
    task_seconds: list[float] = []
    t0 = time.perf_counter()
    try:
        if executor is None:
            result = build(specs, params, out, progress=progress, run=RunOptions(tile=tile))
        else:
            from distributed import get_task_stream

            with get_task_stream(client=executor.client) as ts:
                result = build(specs, params, out, progress=progress,
                               run=RunOptions(executor=executor, tile=tile))
            for rec in ts.data:
                if str(rec.get("key", "")).startswith(("_dask_scan_tile", "('_dask_scan")):
                    for ss in rec["startstops"]:
                        if ss["action"] == "compute":
                            task_seconds.append(ss["stop"] - ss["start"])
    finally:
        if executor is not None:
            executor.close()
    total = time.perf_counter() - t0
    tile_s = task_seconds if executor is not None else list(np.diff(stamps))
    s = result.stats
    return {
        "timings": result.timings,
        "total": total,
        "cluster_s": t_cluster,
        "frames": s["frames"],
        "windows": int(result.search.features.n_windows),
        "points": int(result.search.features.n_points),
        "pairs": s["window_pairs"],
        "tiles": result.search.tiles,
        "tile_s": tile_s,
        "nodes": s["nodes"],
        "edges": s["edges"],
        "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "sha256": hashlib.sha256(out.read_bytes()).hexdigest(),
        "window_k": s["window_frames"],
    }


# ------------------------------------------------------------------------- the parent


def _tree_rss(pid: int) -> tuple[float, float, float]:
    """(anon MB, file MB of ``pid``; RSS MB summed over ``pid`` and its descendants)."""
    import psutil

    def status(p: int) -> dict[str, int]:
        out = {}
        with open(f"/proc/{p}/status") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                if key in ("RssAnon", "RssFile", "VmRSS"):
                    out[key] = int(value.split()[0])
        return out

    try:
        me = status(pid)
        total = me.get("VmRSS", 0)
        for c in psutil.Process(pid).children(recursive=True):
            try:
                total += status(c.pid).get("VmRSS", 0)
            except (OSError, psutil.Error):
                pass
        return me.get("RssAnon", 0) / 1024, me.get("RssFile", 0) / 1024, total / 1024
    except (OSError, psutil.Error):
        return 0.0, 0.0, 0.0


def run_child(spec: dict) -> dict:
    """Run one configuration in a fresh interpreter, sampling its memory."""
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as fh:
        json.dump(spec, fh)
        spec_path = fh.name
    result_path = spec_path + ".out"
    proc = subprocess.Popen([sys.executable, __file__, "--child", spec_path])
    peak = [0.0, 0.0, 0.0]
    while proc.poll() is None:
        for i, v in enumerate(_tree_rss(proc.pid)):
            peak[i] = max(peak[i], v)
        time.sleep(0.2)
    if proc.returncode != 0:
        raise SystemExit(f"the build child failed with exit code {proc.returncode}")
    result = json.loads(Path(result_path).read_text())
    os.unlink(spec_path)
    os.unlink(result_path)
    result["anon_mb"], result["file_mb"], result["tree_mb"] = peak
    return result


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.child:
        spec = json.loads(Path(args.child).read_text())
        Path(args.child + ".out").write_text(json.dumps(child(spec)))
        return 0
    from bench_distance import gemm_gflops

    paths = [Path(p) for p in args.clips] or default_sets()
    clips = clip_paths(paths, args.per_folder)
    print("# bench_scale")
    print(f"python {platform.python_version()}, numpy {np.__version__}, cpus {os.cpu_count()}, "
          f"load average at start {os.getloadavg()[0]:.2f}")
    print(f"{len(clips)} clips from {len(paths)} paths, {args.fps:g} Hz, window "
          f"{args.window:.3f} s" + (f", first {args.per_folder} per folder"
                                    if args.per_folder else ""))
    gflops = gemm_gflops()
    print(f"float32 GEMM 2048³: {gflops:.1f} GFLOP/s (all cores)")
    configs = ([] if args.no_serial else [0]) + list(args.workers)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for workers in configs:
            spec = {"clips": clips, "fps": args.fps, "window": args.window,
                    "workers": workers, "tile": args.tile,
                    "out": str(Path(tmp) / f"g{workers}.bin")}
            r = run_child(spec)
            r["workers"] = workers
            rows.append(r)
            name = "one process" if not workers else f"--workers {workers}"
            bound = gflops * 1e9 / (10 * r["points"])
            rate = r["pairs"] / r["timings"]["distance"]
            ts = np.asarray(r["tile_s"]) if r["tile_s"] else np.zeros(1)
            stages = ", ".join(f"{k} {v:.1f} s" for k, v in r["timings"].items())
            print(f"\n## {name}\n"
                  f"{r['frames']} frames, {r['windows']} windows of {r['window_k']} frames "
                  f"(L = {r['points']} points), {r['pairs'] / 1e9:.2f} G pairs; graph "
                  f"{r['nodes']} nodes, {r['edges']} edges\n"
                  f"time: {stages}; end to end {r['total']:.1f} s"
                  + (f" (after {r['cluster_s']:.1f} s starting the cluster)\n"
                     if workers else "\n") +
                  f"memory: peak RSS {r['maxrss_mb']:.0f} MB (anonymous {r['anon_mb']:.0f} MB, "
                  f"file-backed {r['file_mb']:.0f} MB); whole process tree "
                  f"{r['tree_mb']:.0f} MB\n"
                  f"tiles: {r['tiles']}, seconds per tile p50 {np.percentile(ts, 50):.3f}, "
                  f"p95 {np.percentile(ts, 95):.3f}\n"
                  f"distance: {rate / 1e6:.1f} M pairs/s = {rate / bound:.2f} of the GEMM "
                  f"bound {bound / 1e6:.1f} M pairs/s\n"
                  f"sha256 {r['sha256'][:16]}")
    base = rows[0]
    print("\n| build | end to end s | distance s | M pairs/s | of GEMM bound | speed-up "
          "(distance) | peak RSS MB | tree RSS MB | tiles | tile s p50/p95 | bytes |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for r in rows:
        bound = gflops * 1e9 / (10 * r["points"])
        rate = r["pairs"] / r["timings"]["distance"]
        ts = np.asarray(r["tile_s"]) if r["tile_s"] else np.zeros(1)
        same = "identical" if r["sha256"] == base["sha256"] else "DIFFERENT"
        speedup = base["timings"]["distance"] / r["timings"]["distance"]
        print(f"| {'one process' if not r['workers'] else 'workers ' + str(r['workers'])} "
              f"| {r['total']:.1f} | {r['timings']['distance']:.1f} | {rate / 1e6:.1f} "
              f"| {rate / bound:.2f} | {speedup:.2f} "
              f"| {r['maxrss_mb']:.0f} | {r['tree_mb']:.0f} | {r['tiles']} "
              f"| {np.percentile(ts, 50):.3f} / {np.percentile(ts, 95):.3f} | {same} |")
    print(f"\nload average at end: {os.getloadavg()[0]:.2f} (other work on the cores skews "
          "these)")
    return 0 if all(r["sha256"] == base["sha256"] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
