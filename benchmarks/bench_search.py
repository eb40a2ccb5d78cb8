"""Benchmark of the walk searches (motiongraph.runtime.search and .planner) on a baked graph.

Measures, in one run on the same graph:

1. steering (:func:`motiongraph.runtime.search.steer_search`): ms per call over random
   start nodes and wanted headings at the default 1.5 s horizon and 4 ms budget, and how
   close the anytime answer is to the optimum (a few calls are also searched to the end);
   then the same starts with the controller's steering weights (its 1 s horizon, and
   standing and the action labels priced, :func:`steering_label_costs`), which is what a
   game asks for;
2. click-to-go (:func:`motiongraph.runtime.planner.plan_to_target`): ms per call over random targets
   2–15 m away with the default 50 ms budget, the success rate, and the time to the first
   plan (the first, inflated pass alone);
3. the pruning ratio: branch and bound run to the end against a plain exhaustive depth-first
   search with no pruning, on shorter horizons (0.8–1.2 s; the tree of 1.5 s has ~10⁶ nodes).

Times are wall clock (what a game sees) and this thread's CPU time (what the code costs when
other processes share the machine). Run as ``python benchmarks/bench_search.py [graph]``;
it builds the bundled graph with ``mgbuild`` if the file is missing and prints a markdown
table for benchmarks/RESULTS.md.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from motiongraph.runtime.control.params import ControllerParams
from motiongraph.runtime.edgetables import edge_tables
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.planner import plan_to_target
from motiongraph.runtime.reachbound import reach_bounds
from motiongraph.runtime.search import (
    SearchWeights,
    edge_base_to_go,
    steer_search,
    steering_label_costs,
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("graph", help="baked graph file (e.g. one built by mgbuild)")
    parser.add_argument("--steer-calls", type=int, default=500, help="steering calls")
    parser.add_argument("--targets", type=int, default=100, help="click-to-go targets")
    parser.add_argument(
        "--optimum-calls", type=int, default=20, help="steering calls also searched to the end"
    )
    parser.add_argument(
        "--baseline-horizons",
        type=float,
        nargs="+",
        default=[0.8, 1.0, 1.2],
        help="horizons of the baseline comparison, s (default 0.8 1.0 1.2)",
    )
    parser.add_argument("--baseline-calls", type=int, default=30, help="baseline calls")
    parser.add_argument("--astar-expansions", type=int, default=1000,
                        help="expansion count of the A* figure with no time limit")
    parser.add_argument("--seed", type=int, default=0)
    return parser


def load_graph(path: str) -> MotionGraph:
    if not Path(path).exists():
        print(f"{path} missing: building it with mgbuild", file=sys.stderr)
        subprocess.run(["mgbuild", "-o", path, "-q"], check=True)
    return MotionGraph.load(path)


def timed(fn: Callable[..., Any], *args: Any, **kw: Any) -> tuple[Any, float, float]:
    """(result, wall ms, CPU ms) of one call ``fn(*args, **kw)``."""
    w0, c0 = time.perf_counter(), time.thread_time()
    out = fn(*args, **kw)
    return out, (time.perf_counter() - w0) * 1e3, (time.thread_time() - c0) * 1e3


def pct(values: Sequence[float], q: float) -> float:
    return float(np.percentile(np.asarray(values, dtype=float), q))


def random_starts(
    graph: MotionGraph, n: int, rng: np.random.Generator
) -> list[tuple[int, np.ndarray, float]]:
    """(start node, start pose, wanted heading or target bearing) triples."""
    out = []
    for _ in range(n):
        node = int(rng.integers(graph.num_nodes))
        pose = np.array([rng.uniform(-np.pi, np.pi), *rng.uniform(-5.0, 5.0, 2)])
        out.append((node, pose, float(rng.uniform(-np.pi, np.pi))))
    return out


def steering_rows(
    graph: MotionGraph, starts: list[tuple[int, np.ndarray, float]], w: SearchWeights,
    prefix: str, optimum_calls: int,
) -> list[tuple[str, str]]:
    """Steering calls from ``starts`` with weights ``w``: time, expansions, and the anytime
    answer against the optimum of the same call for the first ``optimum_calls``."""
    wall, cpu, exp, n_opt, n_complete = [], [], [], 0, 0
    for node, pose, heading in starts:
        r, tw, tc = timed(steer_search, graph, node, pose, heading, w)
        wall.append(tw)
        cpu.append(tc)
        exp.append(r.expanded)
        n_opt += r.optimal
        n_complete += r.complete
    m = len(starts)
    n_labels = sum(c > 0 for c in w.label_cost)
    rows = [
        (
            f"{prefix}steer, horizon {w.horizon_s} s, budget {w.budget_s * 1e3:g} ms, "
            f"{n_labels} labels priced ({m} calls): ms/call wall p50 / p99 / max",
            f"{pct(wall, 50):.2f} / {pct(wall, 99):.2f} / {max(wall):.2f}",
        ),
        (f"{prefix}steer: ms/call CPU p50 / p99 / max",
         f"{pct(cpu, 50):.2f} / {pct(cpu, 99):.2f} / {max(cpu):.2f}"),
        (f"{prefix}steer: expansions per call p50 (p1–p99)",
         f"{pct(exp, 50):.0f} ({pct(exp, 1):.0f}–{pct(exp, 99):.0f})"),
        (f"{prefix}steer: walks reaching the horizon / proven optimal in budget",
         f"{n_complete / m:.1%} / {n_opt / m:.1%}"),
    ]
    # anytime quality: the 4 ms answer against the optimum of the same call
    ratios, excess, full_ms, full_exp = [], [], [], []
    no_limit = replace(w, budget_s=math.inf, max_expansions=10**8)
    for node, pose, heading in starts[:optimum_calls]:
        quick = steer_search(graph, node, pose, heading, w)
        best, tw, _ = timed(steer_search, graph, node, pose, heading, no_limit)
        full_ms.append(tw)
        full_exp.append(best.expanded)
        ratios.append((quick.cost + 1e-9) / (best.cost + 1e-9))
        excess.append(quick.cost - best.cost)
    n = len(ratios)
    rows += [
        (f"{prefix}steer: {w.budget_s * 1e3:g} ms cost / optimal cost, p50 / p90 / max "
         f"({n} calls)",
         f"{pct(ratios, 50):.3f} / {pct(ratios, 90):.3f} / {max(ratios):.3f}"),
        (f"{prefix}steer: {w.budget_s * 1e3:g} ms cost − optimal cost, m²·s, p50 / p90 / max",
         f"{pct(excess, 50):.4f} / {pct(excess, 90):.4f} / {max(excess):.4f}"),
        (f"{prefix}steer: to proven optimum, ms p50 / max (expansions p50)",
         f"{pct(full_ms, 50):.0f} / {max(full_ms):.0f} ({pct(full_exp, 50):.0f})"),
    ]
    return rows


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    graph = load_graph(args.graph)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    tab = edge_tables(graph)
    t_tables = time.perf_counter() - t0
    t0 = time.perf_counter()
    reach_bounds(graph)
    t_reach = time.perf_counter() - t0
    ctl = ControllerParams()
    ctl_w = SearchWeights(transition_weight=ctl.transition_weight,
                          label_cost=steering_label_costs(graph.labels, cost=ctl.steer_label_cost),
                          horizon_s=ctl.horizon_s, budget_s=ctl.search_budget_s,
                          heading_weight=ctl.heading_weight)
    t0 = time.perf_counter()
    for weights in (SearchWeights(), ctl_w):
        edge_base_to_go(graph, weights)
    t_to_go = time.perf_counter() - t0
    print("# bench_search")
    print(f"python {platform.python_version()}, numpy {np.__version__}")
    print(f"cpus: {os.cpu_count()}, load average at start: {os.getloadavg()[0]:.2f}")
    print(
        f"graph {args.graph}: {graph.num_nodes} nodes, {graph.num_edges} edges, "
        f"{graph.fps:g} Hz, top speed {tab.top_speed:.2f} m/s; tables built in "
        f"{t_tables * 1e3:.0f} ms (edges), {t_reach * 1e3:.0f} ms (A*'s speed tiers), "
        f"{t_to_go * 1e3:.0f} ms (steering's base costs to go, two weight sets)"
    )
    rows: list[tuple[str, str]] = []

    # 1. steering at the defaults, then with the controller's weights
    starts = random_starts(graph, args.steer_calls, rng)
    rows += steering_rows(graph, starts, SearchWeights(), "", args.optimum_calls)
    rows += steering_rows(graph, starts, ctl_w, "controller weights: ", args.optimum_calls)

    # 2. click-to-go
    targets = []
    for node, pose, bearing in random_starts(graph, args.targets, rng):
        dist = float(rng.uniform(2.0, 15.0))
        targets.append((node, pose, pose[1:] + dist * np.array([math.sin(bearing),
                                                               math.cos(bearing)]), dist))
    wall, cpu, ok, per_m, first_wall, first_ok = [], [], 0, [], [], 0
    det_ok, first_exp = 0, []
    for node, pose, target, dist in targets:
        r, tw, tc = timed(plan_to_target, graph, node, pose, target)
        wall.append(tw)
        cpu.append(tc)
        ok += r.reached
        if r.reached:
            per_m.append(r.cost / dist)
        f, fw, _ = timed(plan_to_target, graph, node, pose, target, heuristic_weights=(3.0,))
        first_wall.append(fw)
        first_ok += f.reached
        # the same with a fixed expansion count instead of a time budget: a figure that
        # other jobs on the machine do not change
        d = plan_to_target(graph, node, pose, target, budget_s=math.inf,
                           max_expansions=args.astar_expansions)
        det_ok += d.reached
        first = plan_to_target(graph, node, pose, target, budget_s=math.inf,
                               max_expansions=10**6, heuristic_weights=(3.0,))
        first_exp.append(first.expanded)
    m = len(targets)
    rows += [
        (f"A*, {m} targets 2–15 m, radius 0.5 m, budget 50 ms: ms/call wall p50 / p95 / p99",
         f"{pct(wall, 50):.1f} / {pct(wall, 95):.1f} / {pct(wall, 99):.1f}"),
        ("A*: ms/call CPU p50 / p95 / p99",
         f"{pct(cpu, 50):.1f} / {pct(cpu, 95):.1f} / {pct(cpu, 99):.1f}"),
        ("A*: targets reached", f"{ok}/{m} ({ok / m:.0%})"),
        ("A*: first plan alone (ε = 3 pass), ms wall p50 / p95 / p99; reached",
         f"{pct(first_wall, 50):.1f} / {pct(first_wall, 95):.1f} / {pct(first_wall, 99):.1f}; "
         f"{first_ok}/{m}"),
        ("A*: plan cost per metre of straight-line distance, s/m, p50",
         f"{pct(per_m, 50):.3f}" if per_m else "-"),
        (f"A*: targets reached within {args.astar_expansions} expansions (no time limit)",
         f"{det_ok}/{m}"),
        ("A*: expansions of the first plan (ε = 3 pass, no limit) p50 / p95 / max",
         f"{pct(first_exp, 50):.0f} / {pct(first_exp, 95):.0f} / {max(first_exp)}"),
    ]

    # 3. pruning against the exhaustive baseline, both searched to the end
    for h in args.baseline_horizons:
        short = SearchWeights(horizon_s=h, budget_s=math.inf, max_expansions=10**8)
        ratio, bb_ms, ex_ms, bb_exp, ex_exp, same = [], [], [], [], [], 0
        for node, pose, heading in starts[: args.baseline_calls]:
            bb, tb, _ = timed(steer_search, graph, node, pose, heading, short)
            ex, te, _ = timed(steer_search, graph, node, pose, heading, short, prune=False)
            same += abs(bb.cost - ex.cost) <= 1e-9 * max(1.0, ex.cost)
            ratio.append(ex.expanded / bb.expanded)
            bb_ms.append(tb)
            ex_ms.append(te)
            bb_exp.append(bb.expanded)
            ex_exp.append(ex.expanded)
        m = len(ratio)
        rows += [
            (
                f"baseline, horizon {h:g} s ({m} calls): expansions p50 exhaustive / B&B; "
                "ms p50 exhaustive / B&B",
                f"{pct(ex_exp, 50):.0f} / {pct(bb_exp, 50):.0f}; "
                f"{pct(ex_ms, 50):.1f} / {pct(bb_ms, 50):.1f}",
            ),
            (
                f"baseline {h:g} s: pruning ratio (exhaustive / B&B expansions) p50 / "
                "min / max; total; same optimum",
                f"{pct(ratio, 50):.1f}× / {min(ratio):.1f}× / {max(ratio):.1f}×; "
                f"{sum(ex_exp) / sum(bb_exp):.1f}×; {same}/{m}",
            ),
        ]

    print()
    print("| measure | value |")
    print("| --- | --- |")
    for name, value in rows:
        print(f"| {name} | {value} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
