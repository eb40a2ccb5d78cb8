"""Path following with sharp corners: every controller side by side (issue 15).

On one graph, in one run, each controller of ``mgsynth --path --control`` follows the same
paths (:func:`motiongraph.sim.pathsets.corner_set`: zigzags of 45°, 60° and 90° corners
with 3, 4 and 5 m legs, two squares, four random polylines with corners of 45° to 90°
every 3 to 5 m; ``--held-out N`` adds N more random polylines of other seeds, which
played no part in choosing the settings; ``--curves`` adds the paths bench_controller follows
and the README quotes: a radius-3 m circle, a figure eight with 2 m lobes, and its
"zigzag", legs at 45° to the z axis, that is 90° corners every 2.8 m; ``--no-corners``
leaves the corner set out). Rows:

- "search, before": the settings before issue 15 (search, assist 90°/s, look-ahead 1 m,
  no lag feedback);
- "search", "policy", "hybrid": today's defaults of :func:`follow_path` but the control;
- "pure graph": search with the assist off, the reference for foot skate.

For each: path error RMS and max (matched by arc length, :func:`sim.quality.path_error`,
the issue's measure: target RMS ≤ 0.10 m and max ≤ 0.30 m on every path), the distance to
the nearest point of the polyline (RMS and max, for reference), time to finish (seconds
of motion), decision time (wall ms of the edge choices per path), synthesis wall time, and
foot skate (cm/s, :func:`sim.quality.foot_skate`, contacts detected on the output).

Run as ``python benchmarks/bench_pathfollow.py [GRAPH] [--held-out 0] [--paths NAME ...]``
(default graph: the bundled set built into the cache, policies baked); it prints a
markdown table per path set and a summary.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from motiongraph.core.fk import forward_kinematics
from motiongraph.runtime.assist import AssistParams
from motiongraph.runtime.graph import MotionGraph
from motiongraph.sim.pathfollow import PATH_ASSIST_DEG_S, follow_path
from motiongraph.sim.pathsets import corner_set, random_corners
from motiongraph.sim.quality import foot_skate

#: The issue's targets, metres.
TARGET_RMS_M = 0.10
TARGET_MAX_M = 0.30

#: Controller rows: name -> keyword arguments of follow_path.
ROWS: dict[str, dict] = {
    "search, before": {"control": "search", "assist": AssistParams(90.0), "lookahead_m": 1.0,
                       "lag_gain": 0.0},
    "search": {"control": "search"},
    "policy": {"control": "policy"},
    "hybrid": {"control": "hybrid"},
    "pure graph": {"control": "search", "assist": AssistParams(0.0)},
}


def graph_path(arg: str | None) -> Path:
    """The graph to run on: the argument, or the bundled set with policies, in the cache."""
    if arg:
        return Path(arg)
    from motiongraph.cli.policies import default_graph_with_policies

    return default_graph_with_policies()


def polyline_distance(xz: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance (T,) metres from each floor point ``xz`` (T, 2) to the polyline (P, 2)."""
    a, b = points[:-1], points[1:]
    ab = b - a  # (S, 2)
    t = np.einsum("tsk,sk->ts", xz[:, None, :] - a[None], ab) / np.einsum("sk,sk->s", ab, ab)
    near = a[None] + np.clip(t, 0.0, 1.0)[..., None] * ab[None]
    return np.linalg.norm(xz[:, None, :] - near, axis=2).min(axis=1)


def run_one(graph: MotionGraph, points: np.ndarray, kwargs: dict) -> dict:
    """One path by one controller: the figures of a table row."""
    t0 = time.perf_counter()
    motion, info = follow_path(graph, points, **kwargs)
    wall = time.perf_counter() - t0
    xz = motion.root_positions[:, [0, 2]]
    near = polyline_distance(xz, points)
    toes = np.asarray(graph.arrays["leg_chains"])[:, 3]
    pos, _ = forward_kinematics(motion)
    return {"rms_m": info["rms_m"], "max_m": info["max_m"],
            "line_rms_m": float(np.sqrt(np.mean(near**2))), "line_max_m": float(near.max()),
            "seconds": info["seconds"], "reached": info["reached"],
            "decide_ms": info["decide_ms"], "wall_s": wall,
            "skate_cm_s": foot_skate(pos, motion.fps, toes)}


def table(title: str, paths: dict[str, np.ndarray], results: dict) -> list[str]:
    """Markdown lines: one row per path and controller, then one summary row per
    controller."""
    lines = [f"### {title}", "",
             "| path | control | RMS m | max m | line RMS m | line max m | finish s | "
             "decide ms | wall s | skate cm/s | reached |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name in paths:
        for row in ROWS:
            r = results[row][name]
            flag = "" if r["rms_m"] <= TARGET_RMS_M and r["max_m"] <= TARGET_MAX_M else " ✗"
            lines.append(f"| {name} | {row} | {r['rms_m']:.3f}{flag} | {r['max_m']:.3f} | "
                         f"{r['line_rms_m']:.3f} | {r['line_max_m']:.3f} | {r['seconds']:.1f} | "
                         f"{r['decide_ms']:.0f} | {r['wall_s']:.1f} | {r['skate_cm_s']:.2f} | "
                         f"{'yes' if r['reached'] else 'no'} |")
    lines += ["", "| control | paths within target | worst RMS m | worst max m | mean RMS m | "
              "total finish s | decide ms per path (mean) | wall s per path (mean) | "
              "skate cm/s (mean) |",
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in ROWS:
        rs = [results[row][n] for n in paths]
        ok = sum(r["rms_m"] <= TARGET_RMS_M and r["max_m"] <= TARGET_MAX_M for r in rs)
        lines.append(
            f"| {row} | {ok}/{len(rs)} | {max(r['rms_m'] for r in rs):.3f} | "
            f"{max(r['max_m'] for r in rs):.3f} | {np.mean([r['rms_m'] for r in rs]):.3f} | "
            f"{sum(r['seconds'] for r in rs):.1f} | {np.mean([r['decide_ms'] for r in rs]):.0f} | "
            f"{np.mean([r['wall_s'] for r in rs]):.2f} | "
            f"{np.nanmean([r['skate_cm_s'] for r in rs]):.2f} |")
    return [*lines, ""]


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("graph", nargs="?")
    p.add_argument("--held-out", type=int, default=0,
                   help="this many more random polylines (seeds 101, 102, …)")
    p.add_argument("--paths", nargs="*", help="only these paths of the set (by name)")
    p.add_argument("--curves", action="store_true",
                   help="also the circle, figure eight and zigzag of bench_controller")
    p.add_argument("--no-corners", action="store_true", help="leave the corner set out")
    args = p.parse_args(argv)
    graph = MotionGraph.load(graph_path(args.graph))
    sets = {"corner set": corner_set()}
    if args.paths:
        sets["corner set"] = {k: v for k, v in sets["corner set"].items() if k in args.paths}
    if args.held_out:
        sets["held-out random polylines"] = {
            f"random {s}": random_corners(s) for s in range(101, 101 + args.held_out)}
    print(f"graph: {graph.num_frames} frames, {graph.num_nodes} nodes, {graph.num_edges} "
          f"edges; python {platform.python_version()}; path assist {PATH_ASSIST_DEG_S:g}°/s\n")
    if args.curves:
        s = np.linspace(0, 2 * np.pi, 97)
        sets["bench_controller's paths"] = {
            "circle r=3": np.c_[3 * np.sin(s), 3 - 3 * np.cos(s)],
            "figure eight": np.c_[3 * np.sin(s), 3 * np.sin(s) * np.cos(s)][::-1] * [1, 2],
            "zigzag 2 m × 2 m": np.array([[0, 0], [2, 2], [0, 4], [2, 6], [0, 8], [2, 10]],
                                         dtype=float)}
    if args.no_corners:
        del sets["corner set"]
    for title, paths in sets.items():
        results: dict = {row: {} for row in ROWS}
        for name, pts in paths.items():
            for row, kwargs in ROWS.items():
                results[row][name] = run_one(graph, pts, kwargs)
            print(f"  {name}: done", file=sys.stderr, flush=True)
        print("\n".join(table(title, paths, results)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
