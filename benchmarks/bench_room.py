"""Benchmark walking round a room (issue 16, part B): click-to-go and steering at walls.

1. Clicks: from random free starts (random heading; starts and targets keep 1 m beyond the
   body radius, see :data:`START_KEEP_M`) to random free targets the start can walk to
   (1 m or more away), one click each, headless and deterministic (search bounded
   by expansions, as scripted runs are). Per click: reached (the controller's "arrived"
   event), arrival time after the click against ``1.3 · L / v + 1.5 s`` (L the shortest
   free path, v the graph's walking speed), the root's least clearance over the run, and
   the wall-clock ms of the click's A* jobs (``Controller.last_plan_ms``, the first job).
2. Steering at walls: from random free starts, each arrow key held for ``--seconds``
   seconds (camera heading 0); per run the least clearance of the root, and whether it
   ever went inside an obstacle (clearance < 0: a penetration) or inside the grown
   obstacles by more than 5 cm (clearance < radius - 0.05).

L is the grid path length between the start's and the target's cells over the room's 10 cm
grid (:class:`~motiongraph.scene.pathdistance.PathDistance`, 16 directions), which is within
a few per cent of the true shortest free path (the tests compare them). v is the median of
the walk edges' arc length over duration.

Usage::

    python benchmarks/bench_room.py [graph.bin] [--scene default] [--clicks 100]
        [--poses 20] [--seconds 10] [--seed 0] [--only 11,23]

``--only`` replays the listed clicks of the same seed (their indices as the full run prints
them for the misses and the late arrivals) with a trace of each every half second.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from motiongraph.runtime.controller import Command, Controller, ControllerParams  # noqa: E402
from motiongraph.runtime.graph import MotionGraph  # noqa: E402
from motiongraph.scene import FloorMap, load_scene  # noqa: E402
from motiongraph.sim.loop import DT, deterministic_setup  # noqa: E402

ARROWS = ("up", "down", "left", "right")
#: Starts and targets keep this much more than the body radius from the obstacles, metres:
#: a character starts on a walking edge, which it cannot leave before its end (up to about
#: 0.7 m on), nor stop much sooner.
START_KEEP_M = 1.0


def graph_path(arg: str | None) -> Path:
    """The graph to run on: the argument, or the bundled set built into the cache."""
    if arg:
        return Path(arg)
    from motiongraph.build.cache import default_graph

    return default_graph()


def walking_speed(graph: MotionGraph) -> float:
    """Median arc length per second of the walk edges, m/s."""
    a = graph.arrays
    walk = np.flatnonzero(np.asarray(a["edge_label"]) == graph.label_index("walk"))
    s = np.asarray(a["edge_samples"], dtype=np.float64)[walk]
    pts = np.concatenate([np.zeros((len(walk), 1, 2)), s], axis=1)
    arc = np.linalg.norm(np.diff(pts, axis=1), axis=2).sum(axis=1)
    return float(np.median(arc / np.asarray(a["edge_duration"])[walk]))


def random_free(floor: FloorMap, rng: np.random.Generator, region: int | None = None,
                keep: float = START_KEEP_M) -> np.ndarray:
    """A random floor point that keeps ``radius + keep`` from the obstacles (in ``region``)."""
    b = floor.room.bounds
    while True:
        p = rng.uniform([b[0], b[1]], [b[2], b[3]])
        if floor.clearance(p) < floor.radius + keep:
            continue
        if region is not None and floor.component(p)[()] != region:
            continue
        return p


#: A*'s expansions per click job (None: the deterministic runs' own, 3,000); ``--plan-expansions``.
PLAN_EXPANSIONS: list[int | None] = [None]


def controller(graph: MotionGraph, floor: FloorMap, start: np.ndarray, heading: float):
    """A deterministic controller in the room (budgets by expansions), and its clock."""
    params, clock = deterministic_setup(ControllerParams())
    if PLAN_EXPANSIONS[0] is not None:
        params = replace(params, plan_expansions=PLAN_EXPANSIONS[0])
    ctl = Controller(graph, params, (float(start[0]), float(start[1])), heading,
                     clock=clock, scene=floor)
    return ctl, clock


def click_setup(floor: FloorMap, rng: np.random.Generator, region: int
                ) -> tuple[np.ndarray, np.ndarray, float]:
    """One click's random start, target (the start can walk to it, 1 m or more away) and
    start heading (degrees); the draws of :func:`run_click`, so that ``--only`` replays a
    click without running the ones before it."""
    start = random_free(floor, rng, region)
    while True:
        target = random_free(floor, rng, region)
        if np.linalg.norm(target - start) >= 1.0 and floor.connected(start, target):
            break
    return start, target, float(rng.uniform(-180, 180))


def run_click(graph, floor, setup, speed, max_s: float, trace: bool = False) -> dict:
    """One click from a random start (:func:`click_setup`); see the module docstring.
    ``trace``: print the character's state every half second."""
    start, target, heading = setup
    pd = floor.path_distance(target)
    iz, ix, _ = pd.grid.field.cell_of(start[None])
    length = float(pd.grid_length[iz[0], ix[0]])
    ctl, clock = controller(graph, floor, start, heading)
    allowed = 1.3 * length / speed + 1.5
    least = math.inf
    plan_ms = None
    t_click = None
    arrived = None
    labels = graph.labels
    edge_label = np.asarray(graph.arrays["edge_label"])
    if trace:
        print(f"  start ({start[0]:.2f}, {start[1]:.2f}) heading {heading:.0f}, target "
              f"({target[0]:.2f}, {target[1]:.2f}), path {length:.2f} m, allowed "
              f"{allowed:.1f} s")
    for i in range(round(max_s / DT)):
        clock.tick()
        cmd = Command(click=(float(target[0]), float(target[1]))) if i == 0 else Command()
        ctl.step(DT, cmd)
        if i == 0:
            t_click = ctl.time - DT
        if plan_ms is None and ctl.last_plan_ms > 0:
            plan_ms = ctl.last_plan_ms
        root = ctl.pose.root[[0, 2]]
        least = min(least, float(floor.clearance(root)))
        if trace and i % 30 == 0:
            sched, seg = ctl.scheduler, ctl.playhead.segment
            lab = labels[int(edge_label[seg.edge])]
            state = (f" complete {int(sched.complete)} stand {int(sched.ends_standing)} "
                     f"via {sched.via is not None} job {sched.job is not None}")
            print(f"  t {ctl.time - t_click:5.1f} root ({root[0]:5.2f}, {root[1]:5.2f}) "
                  f"to go {float(np.linalg.norm(root - target)):4.1f} m, clearance "
                  f"{float(floor.clearance(root)):.2f}, {lab}{state}")
        hits = [t for t, name in ctl.events if name == "arrived"]
        if hits:
            arrived = hits[0] - t_click
            break
        if ctl.time - t_click > max(allowed * 3, allowed + 15):
            break
    return {"reached": arrived is not None, "time_s": arrived, "allowed_s": allowed,
            "length_m": length, "min_clearance_m": least, "plan_ms": plan_ms,
            "straight_m": float(np.linalg.norm(target - start))}


def run_steer(graph, floor, rng, region, key: str, seconds: float) -> dict:
    """One arrow key held from a random start; see the module docstring."""
    start = random_free(floor, rng, region)
    ctl, clock = controller(graph, floor, start, float(rng.uniform(-180, 180)))
    least = math.inf
    for _ in range(round(seconds / DT)):
        clock.tick()
        ctl.step(DT, Command(keys=frozenset({key}), camera_heading=0.0))
        least = min(least, float(floor.clearance(ctl.pose.root[[0, 2]])))
    return {"key": key, "min_clearance_m": least, "inside": least < 0.0,
            "deep": least < floor.radius - 0.05}


def pct(values, q) -> float:
    return float(np.percentile(values, q)) if len(values) else math.nan


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("graph", nargs="?")
    ap.add_argument("--scene", default="default")
    ap.add_argument("--clicks", type=int, default=100)
    ap.add_argument("--poses", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plan-expansions", type=int, default=None,
                    help="A*'s expansions per click job (default: the deterministic 3,000)")
    ap.add_argument("--only", type=lambda v: [int(x) for x in v.split(",")],
                    help="run only these clicks (indices, comma-separated) and trace them")
    args = ap.parse_args(argv)
    PLAN_EXPANSIONS[0] = args.plan_expansions
    graph = MotionGraph.load(graph_path(args.graph))
    floor = FloorMap(load_scene(args.scene))
    rng = np.random.default_rng(args.seed)
    speed = walking_speed(graph)
    sizes = np.bincount(floor.labels.ravel())[1:]
    region = int(np.argmax(sizes)) + 1  # the largest free region
    print(f"scene {args.scene}: radius {floor.radius} m, walking speed {speed:.2f} m/s; "
          f"load {os.getloadavg()[0]:.1f}")

    setups = [click_setup(floor, rng, region) for _ in range(args.clicks)]
    if args.only is not None:
        for i in args.only:
            c = run_click(graph, floor, setups[i], speed, 60.0, trace=True)
            print(f"click {i}: reached {c['reached']}, time {c['time_s']}, allowed "
                  f"{c['allowed_s']:.1f} s, least clearance {c['min_clearance_m']:.3f} m, "
                  f"first A* job {c['plan_ms']} ms")
        return 0
    t0 = time.perf_counter()
    clicks = [run_click(graph, floor, setup, speed, 60.0) for setup in setups]
    reached = [c for c in clicks if c["reached"]]
    excess = [c["time_s"] - c["allowed_s"] for c in reached]
    ratio = [c["time_s"] / c["allowed_s"] for c in reached]
    within = sum(c["time_s"] <= c["allowed_s"] for c in reached)
    plans = [c["plan_ms"] for c in clicks if c["plan_ms"] is not None]
    least = [c["min_clearance_m"] for c in clicks]
    print(f"\n## {args.clicks} clicks ({time.perf_counter() - t0:.0f} s)")
    print(f"reached: {len(reached)} / {len(clicks)} ({100 * len(reached) / len(clicks):.0f} %)")
    print(f"within 1.3 L/v + 1.5 s: {within} / {len(reached)} of those reached; "
          f"arrival / allowed p50 {pct(ratio, 50):.2f}, p95 {pct(ratio, 95):.2f}; "
          f"excess p95 {pct(excess, 95):+.1f} s")
    print(f"root's least clearance: min {min(least):.3f} m, p5 {pct(least, 5):.3f} m, "
          f"runs below 0.15 m: {sum(x < 0.15 for x in least)}, inside an obstacle: "
          f"{sum(x < 0 for x in least)}")
    print(f"first A* job per click (ms, wall): p50 {pct(plans, 50):.1f}, p95 {pct(plans, 95):.1f},"
          f" max {max(plans) if plans else math.nan:.1f}")
    for i, c in enumerate(clicks):
        if not c["reached"]:
            print(f"  click {i} not reached: path {c['length_m']:.1f} m "
                  f"(straight {c['straight_m']:.1f} m)")
        elif c["time_s"] > c["allowed_s"]:
            print(f"  click {i} late: {c['time_s']:.1f} s against {c['allowed_s']:.1f} s "
                  f"(path {c['length_m']:.1f} m, straight {c['straight_m']:.1f} m)")

    if not args.poses:
        return 0
    t0 = time.perf_counter()
    runs = [run_steer(graph, floor, rng, region, key, args.seconds)
            for _ in range(args.poses) for key in ARROWS]
    least = [r["min_clearance_m"] for r in runs]
    print(f"\n## steering, {args.poses} poses x {len(ARROWS)} arrows x {args.seconds:g} s "
          f"({time.perf_counter() - t0:.0f} s)")
    print(f"penetrations (root inside an obstacle): {sum(r['inside'] for r in runs)} / "
          f"{len(runs)}; deeper than 5 cm into the grown obstacles: "
          f"{sum(r['deep'] for r in runs)}; least clearance min {min(least):.3f} m, "
          f"p5 {pct(least, 5):.3f} m")
    print(f"load {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
