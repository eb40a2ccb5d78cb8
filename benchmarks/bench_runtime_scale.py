"""The runtime on a large graph: the sections of bench_controller.py that scale with the graph.

Loads a graph (timing ``MotionGraph.load``, which checks every array), makes a controller
(timing what it derives from the graph), and runs two sections of
``benchmarks/bench_controller.py`` unchanged, with the same seeds: click-to-go over random
targets 2 to 15 m away (success, ms per click's planning, ms per planning tick) and a
minute of steering with the arrow keys (controller ms per tick excluding search, search ms
per tick). The full bench_controller.py also measures turns, paths, skate, jumps and actions,
which take half an hour on a 90,000-edge graph; these two sections are what issue 14's
big-graph targets name.

With ``--against DIR`` (a checkout of another commit) the controller's set-up is also timed
with that code, each in a fresh process, and the ratio printed.

Usage: ``python benchmarks/bench_runtime_scale.py GRAPH [--clicks 30] [--seconds 60]
[--against DIR]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import bench_controller as bc

from motiongraph.runtime.controller import Controller
from motiongraph.runtime.graph import MotionGraph

#: Times a fresh process's first ``Controller(graph)`` (what it derives from the graph).
_SETUP = """
import sys, time
from motiongraph.runtime.controller import Controller
from motiongraph.runtime.graph import MotionGraph
graph = MotionGraph.load(sys.argv[1])
t0 = time.perf_counter()
Controller(graph)
print(time.perf_counter() - t0)
"""


def setup_seconds(graph: str, code: Path) -> float:
    """Seconds of a fresh process's first ``Controller(graph)`` with the package at ``code``."""
    env = dict(os.environ, PYTHONPATH=str(code))
    out = subprocess.run([sys.executable, "-c", _SETUP, graph], env=env, check=True,
                         capture_output=True, text=True, cwd=code)
    return float(out.stdout.split()[-1])


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("graph", help="baked graph file")
    p.add_argument("--clicks", type=int, default=30, help="click-to-go targets")
    p.add_argument("--seconds", type=float, default=60.0, help="seconds of steering")
    p.add_argument("--against", type=Path,
                   help="a checkout of another commit: time its controller set-up too")
    args = p.parse_args(argv)
    print("# bench_runtime_scale")
    print(f"cpus: {os.cpu_count()}, load average at start: {os.getloadavg()[0]:.2f}")
    loads = []
    for _ in range(3):
        t0 = time.perf_counter()
        graph = MotionGraph.load(args.graph)
        loads.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    Controller(graph)
    t_ctl = time.perf_counter() - t0
    rng = np.random.default_rng(1)  # bench_controller's seed
    cl = bc.clicks(graph, args.clicks, rng, bc.graph_walk_speed(graph))
    ok = [c for c in cl if c["time"] is not None]
    plan = [m for c in cl for m in c["plan_ms"]]
    per_click = [c["click_ms"] for c in cl]
    ticks, searches = bc.tick_costs(graph, args.seconds, rng)
    rows = [
        ("graph", f"{args.graph}: {graph.num_nodes} nodes, {graph.num_edges} edges"),
        ("MotionGraph.load, s (3 loads: min / max)", f"{min(loads):.3f} / {max(loads):.3f}"),
        ("first Controller(graph), s (tables it derives)", f"{t_ctl:.2f}"),
        ("click-to-go success", f"{len(ok)}/{len(cl)}"),
        ("planning ms per click p50 / p95 / p99",
         f"{bc.pct(per_click, 50):.1f} / {bc.pct(per_click, 95):.1f} / "
         f"{bc.pct(per_click, 99):.1f}"),
        ("planning ms per tick while going p50 / p95 / p99 / max",
         f"{bc.pct(plan, 50):.1f} / {bc.pct(plan, 95):.1f} / {bc.pct(plan, 99):.1f} / "
         f"{max(plan, default=0.0):.1f}"),
        ("controller tick excl. search, ms p50 / p99",
         f"{bc.pct(ticks, 50):.2f} / {bc.pct(ticks, 99):.2f}"),
        ("search per tick, ms p50 / p99",
         f"{bc.pct(searches, 50):.2f} / {bc.pct(searches, 99):.2f}"),
    ]
    if args.against is not None:
        here = Path(__file__).resolve().parents[1]
        ours, theirs = [], []
        for _ in range(2):  # interleaved: the load falls on both alike
            ours.append(setup_seconds(args.graph, here))
            theirs.append(setup_seconds(args.graph, args.against))
        rows.insert(3, (f"Controller set-up, fresh process, s: this code / {args.against}",
                        f"{min(ours):.2f} / {min(theirs):.2f} "
                        f"(ratio {min(theirs) / min(ours):.1f}× quicker)"))
    print()
    print("| measure | value |")
    print("| --- | --- |")
    for name, value in rows:
        print(f"| {name} | {value} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
