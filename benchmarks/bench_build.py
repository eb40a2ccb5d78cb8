"""Build benchmark on the bundled CMU data: distance scan, end-to-end builds, graph load.

Measured in one run, so that ratios are meaningful on a noisy machine:
- the tiled distance scan (window pairs/s) on the real 30 Hz clip set with a window of
  10 frames, against a plain per-row numpy implementation and against the machine's own
  float32 GEMM rate (the bound: about 10·k·J flops per pair);
- ``mgbuild`` end to end at 30 Hz and at 120 Hz (``--fps 120``);
- loading the default graph file.

Prints whether ``OPENBLAS_CORETYPE`` is set: OpenBLAS picks slower kernels while it is. Run
it once as is and once with ``env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE`` to compare.
Usage: ``python benchmarks/bench_build.py [--skip-120]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_distance import best_time, gemm_gflops, per_row_baseline

from motiongraph.build.assets import default_manifest
from motiongraph.build.clipset import load_clipset
from motiongraph.build.distance import sample_pair_distances
from motiongraph.build.manifest import read_manifest
from motiongraph.build.minima import find_local_minima
from motiongraph.build.pipeline import BuildParams, build
from motiongraph.build.transitions import TransitionParams, joint_weights
from motiongraph.build.windows import window_features
from motiongraph.runtime.graph import MotionGraph


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--skip-120", action="store_true", help="skip the 120 Hz build")
    args = p.parse_args(argv)
    print(f"OPENBLAS_CORETYPE={os.environ.get('OPENBLAS_CORETYPE')!r}, "
          f"cores={os.cpu_count()}")
    specs = read_manifest(default_manifest())
    clips = load_clipset(specs, 30.0)
    tp = TransitionParams()
    k = tp.window_frames(30.0)
    feats = window_features(clips.positions, clips.starts, clips.stops, k,
                                     joint_weights(clips, tp))
    n = feats.n_windows
    band = round(tp.diag_band_s * 30)
    thr = float(np.percentile(sample_pair_distances(feats, 20000, 0, band), 2))
    scan_s = best_time(lambda: find_local_minima(feats, thr, band), 3)
    pairs = n * n
    scan_rate = pairs / scan_s
    row_rate = per_row_baseline(feats, 300, np.random.default_rng(0))
    gflops = gemm_gflops()
    bound = gflops * 1e9 / (10 * k * clips.skeleton.num_joints)
    rows = [
        ("distance scan, real 30 Hz set", f"{n} windows, {pairs / 1e6:.1f} M pairs, "
         f"k = {k}, J = {clips.skeleton.num_joints}", f"{scan_s:.2f} s",
         f"{scan_rate / 1e6:.1f} M pairs/s"),
        ("per-row numpy baseline", "same", "", f"{row_rate / 1e6:.1f} M pairs/s "
         f"(scan is {scan_rate / row_rate:.1f}×)"),
        ("float32 GEMM", "2048³", f"{gflops:.0f} GFLOP/s",
         f"bound {bound / 1e6:.1f} M pairs/s (scan at {scan_rate / bound:.2f} of it)"),
    ]
    with tempfile.TemporaryDirectory() as tmp:
        for fps in (30.0,) + (() if args.skip_120 else (120.0,)):
            out = Path(tmp) / f"g{int(fps)}.bin"
            t0 = time.perf_counter()
            result = build(specs, BuildParams(fps=fps), out)
            total = time.perf_counter() - t0
            s = result.stats
            rows.append((f"mgbuild end to end, {fps:g} Hz",
                         f"{s['frames']} frames, {s['window_pairs'] / 1e6:.0f} M pairs",
                         f"{total:.1f} s", f"target < {10 if fps == 30 else 60} s: "
                         f"{'met' if total < (10 if fps == 30 else 60) else 'MISSED'}"))
            if fps == 30.0:
                MotionGraph.load(out)
                load = best_time(lambda out=out: MotionGraph.load(out), 10)
                rows.append(("load the graph file", f"{out.stat().st_size / 1e6:.1f} MB",
                             f"{load * 1e3:.1f} ms",
                             f"target < 100 ms: {'met' if load < 0.1 else 'MISSED'}"))
    print("| measure | size | time | rate / verdict |")
    print("| --- | --- | --- | --- |")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
