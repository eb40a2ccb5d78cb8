"""Baked steering policies against the branch-and-bound search, side by side (issue 15).

On one graph, in one run, for each control ("search", "policy", and "hybrid" with
``--hybrid``):

1. steering quality: the cost of the walk each gives (the search's 4 ms anytime answer;
   the policy's walk along the same ray, :meth:`PolicySet.walk`) over the exhaustive
   optimum of the same call, with the controller's steering weights (walking; running with
   Shift held too), and how often the first edge is the optimum's;
2. decision time: ms per steering answer (the search call; the policy's walk over the
   horizon, and its single choice at a node);
3. controller tick: ms per tick with the steering answer included, keys changing every
   1.5 s;
4. turn time: seconds to face within 15° of a new wanted heading, 90° and 180°, walking
   and running, with the default turn assist;
5. click-to-go: share of targets 2–15 m away reached, time to arrive and whether the
   character ends standing;
6. go-to policy: the same targets within the table's reach (1–8 m) for "search" (A*),
   "policy" (look-ups alone) and "hybrid" (the policy's walk where it stands no later
   than A*'s plan): reached, ended standing within the radius, arrival (first within the
   arrive radius) and standing times, the policy's arrival less A*'s per target, and the
   time of one look-up (a choice at a node) and of a whole walk of the policy.

If the graph has no policies, they are solved first (``mgbuild --policies`` does the same
at build time) and the solve time and table size are reported. Run as ``python
benchmarks/bench_policy.py GRAPH [--calls 200] [--optimum-calls 40] [--trials 20]
[--clicks 20] [--seconds 30] [--goto-clicks 40] [--only-goto]``; it prints a markdown
table.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_controller import DT, graph_walk_speed, responsiveness

from motiongraph.build.policy import SteerCosts, bake_policies
from motiongraph.cli.policies import goto_problem
from motiongraph.runtime.control.params import ControllerParams
from motiongraph.runtime.control.steerpolicy import steering_weight_sets
from motiongraph.runtime.controller import Command, Controller
from motiongraph.runtime.gotopolicy import goto_table, has_goto
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.idle import idle_routes
from motiongraph.runtime.policy import PolicySet
from motiongraph.runtime.search import (
    SearchWeights,
    prepare,
    steer_ray,
    steer_search,
    walk_cost,
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("graph", help="graph file (with or without baked policies)")
    p.add_argument("--calls", type=int, default=200, help="steering calls timed")
    p.add_argument("--optimum-calls", type=int, default=40,
                   help="calls also searched to the proven optimum (per weight set)")
    p.add_argument("--trials", type=int, default=20, help="turn trials per case")
    p.add_argument("--clicks", type=int, default=20, help="click-to-go targets")
    p.add_argument("--seconds", type=float, default=30.0, help="seconds of tick timing")
    p.add_argument("--bins", type=int, default=32, help="heading bins if solving here")
    p.add_argument("--hybrid", action="store_true", help="also measure control=hybrid")
    p.add_argument("--skip-defaults", action="store_true",
                   help="skip the policy of the search's default weights (a second solve)")
    p.add_argument("--goto-clicks", type=int, default=40,
                   help="click targets within the go-to table's reach, per control")
    p.add_argument("--only-goto", action="store_true",
                   help="measure the go-to policy only (section 6)")
    p.add_argument("--seed", type=int, default=0)
    return p


def pct(values: Sequence[float], q: float) -> float:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    return float(np.percentile(v, q)) if len(v) else math.inf


def with_goto(graph: MotionGraph) -> tuple[MotionGraph, str]:
    """The graph with its go-to policy (solved now if it has none), and where it came
    from."""
    if has_goto(graph):
        m = graph.meta["policies"]["goto"]
        return graph, f"baked: {m['bytes'] / 1e6:.1f} MB, {m['sweeps']} sweeps"
    problem = goto_problem(graph)
    if problem is None:
        return graph, "none (the graph cannot stand)"
    arrays, meta = bake_policies(graph.arrays, graph.fps, {"goto": problem})
    pol = dict(graph.meta.get("policies") or {"steer": {}, "bytes": 0})
    pol["goto"] = meta["goto"]
    g = MotionGraph.from_arrays({**graph.arrays, **arrays}, {**graph.meta, "policies": pol},
                                graph.path)
    m = meta["goto"]
    return g, (f"solved here: {m['bytes'] / 1e6:.1f} MB, {m['sweeps']} sweeps, "
               f"{m['seconds']:.1f} s")


def with_policies(graph: MotionGraph, bins: int) -> tuple[MotionGraph, str]:
    """The graph with its policies (solved now if it has none), and where they came from."""
    if PolicySet.of(graph):
        m = graph.meta["policies"]
        secs = f", solved in {m['seconds']:.1f} s" if "seconds" in m else ""
        return graph, f"baked: {m['bytes'] / 1e6:.1f} MB{secs}"
    sets = {k: SteerCosts(w.transition_weight, w.label_cost, w.horizon_s, w.heading_weight, bins)
            for k, w in steering_weight_sets(graph).items()}
    arrays, meta = bake_policies(graph.arrays, graph.fps, sets)
    g = MotionGraph.from_arrays({**graph.arrays, **arrays}, {**graph.meta, "policies": meta},
                                graph.path)
    return g, f"solved here: {meta['bytes'] / 1e6:.1f} MB, {meta['seconds']:.1f} s"


def starts(graph: MotionGraph, n: int, rng: np.random.Generator):
    out = []
    for _ in range(n):
        node = int(rng.integers(graph.num_nodes))
        pose = np.array([rng.uniform(-np.pi, np.pi), *rng.uniform(-5.0, 5.0, 2)])
        out.append((node, pose, float(rng.uniform(-np.pi, np.pi))))
    return out


def steering_quality(graph: MotionGraph, name: str, w: SearchWeights, calls, n_opt: int):
    """Rows: cost over the optimum (search, policy), first-edge agreement, decision ms."""
    pols = PolicySet.of(graph)
    tab = pols.for_weights(w)
    assert tab is not None, name
    exhaustive = replace(w, budget_s=math.inf, max_expansions=10**9)
    r_search, r_policy, agree, opt_ms = [], [], 0, []
    for node, pose, heading in calls[:n_opt]:
        t0 = time.perf_counter()
        best = steer_search(graph, node, pose, heading, exhaustive)
        opt_ms.append((time.perf_counter() - t0) * 1e3)
        quick = steer_search(graph, node, pose, heading, w)
        walk = pols.walk(tab, node, float(pose[0]), heading)
        ray = steer_ray(graph, pose, heading, w.horizon_s)
        cost = walk_cost(graph, pose, walk, ray, 0.0, w)
        r_search.append((quick.cost + 1e-9) / (best.cost + 1e-9))
        r_policy.append((cost + 1e-9) / (best.cost + 1e-9))
        agree += walk[0] == best.edges[0]
    search_ms, walk_ms, short_ms, choose_ms = [], [], [], []
    short = ControllerParams().prefetch_edges + 1
    for node, pose, heading in calls:
        t0 = time.perf_counter()
        steer_search(graph, node, pose, heading, w)
        search_ms.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        pols.walk(tab, node, float(pose[0]), heading)
        walk_ms.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        pols.walk(tab, node, float(pose[0]), heading, max_edges=short)
        short_ms.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        pols.choose(tab, node, heading - float(pose[0]))
        choose_ms.append((time.perf_counter() - t0) * 1e3)
    n = len(r_policy)
    f = "{:.3f} / {:.3f} / {:.3f}"
    return [
        (f"{name}: cost / exhaustive optimum, p50 / p90 / max ({n} calls), search "
         f"{w.budget_s * 1e3:g} ms", f.format(pct(r_search, 50), pct(r_search, 90),
                                             max(r_search))),
        (f"{name}: the same, policy", f.format(pct(r_policy, 50), pct(r_policy, 90),
                                               max(r_policy))),
        (f"{name}: policy's first edge is the optimum's", f"{agree / n:.0%}"),
        (f"{name}: exhaustive optimum, ms p50 / max", f"{pct(opt_ms, 50):.0f} / "
                                                     f"{max(opt_ms):.0f}"),
        (f"{name}: decision ms p50 / p99 / max, search ({len(calls)} calls)",
         f"{pct(search_ms, 50):.3f} / {pct(search_ms, 99):.3f} / {max(search_ms):.3f}"),
        (f"{name}: decision ms p50 / p99 / max, policy walk over the horizon",
         f"{pct(walk_ms, 50):.4f} / {pct(walk_ms, 99):.4f} / {max(walk_ms):.4f}"),
        (f"{name}: decision ms p50 / p99 / max, policy walk of the {short} edges the "
         "navigator queues", f"{pct(short_ms, 50):.4f} / {pct(short_ms, 99):.4f} / "
                            f"{max(short_ms):.4f}"),
        (f"{name}: decision ms p50 / p99 / max, policy choice at one node",
         f"{pct(choose_ms, 50):.4f} / {pct(choose_ms, 99):.4f} / {max(choose_ms):.4f}"),
    ]


def ticks(graph: MotionGraph, params: ControllerParams, seconds: float, rng) -> list[float]:
    """ms per controller tick, the steering answer included."""
    ctl = Controller(graph, params)
    out, keys = [], {"up"}
    for i in range(round(seconds / DT)):
        if i % 90 == 0:
            keys = {str(rng.choice(["up", "left", "right", "down"]))}
            if rng.random() < 0.3:
                keys.add("shift")
        t0 = time.perf_counter()
        ctl.step(DT, Command(frozenset(keys), None, 0.0))
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def clicks(graph: MotionGraph, params: ControllerParams, n: int, rng, walk_speed: float):
    """(reached, arrival s, standing) per target 2–15 m away."""
    out = []
    for _ in range(n):
        ctl = Controller(graph, params)
        r, th = rng.uniform(2, 15), rng.uniform(-math.pi, math.pi)
        start = ctl.pose.root[[0, 2]]
        target = (float(start[0] + r * math.sin(th)), float(start[1] + r * math.cos(th)))
        limit = max(3 * (1.3 * r / walk_speed + 1.5), 20.0)
        t, arrived, standing = 0.0, None, False
        while t < limit:
            ctl.step(DT, Command(frozenset(), target if t == 0.0 else None, 0.0))
            t += DT
            if arrived is None and any(e == "arrived" for _, e in ctl.events):
                arrived = t
            if ctl.standing:
                standing = True
                break
        out.append((arrived is not None, arrived if arrived is not None else math.inf,
                    standing))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    rng = np.random.default_rng(args.seed)
    graph, origin = with_policies(MotionGraph.load(args.graph), args.bins)
    graph, goto_origin = with_goto(graph)
    sets = steering_weight_sets(graph)
    for w in sets.values():
        prepare(graph, w)
    print("# bench_policy")
    print(f"python {platform.python_version()}, numpy {np.__version__}; cpus {os.cpu_count()}, "
          f"load average at start {os.getloadavg()[0]:.2f}")
    print(f"graph {args.graph}: {graph.num_nodes} nodes, {graph.num_edges} edges, "
          f"{graph.fps:g} Hz; policies {origin}; go-to policy {goto_origin}")
    rows: list[tuple[str, str]] = []
    if args.only_goto:
        print_rows(goto_rows(graph, args))
        return 0
    calls = starts(graph, args.calls, rng)
    for name, w in sets.items():
        rows += steering_quality(graph, f"steer ({name})", w, calls, args.optimum_calls)
    # the issue's own figure: the search's defaults (1.5 s horizon, nothing priced)
    if not args.skip_defaults:
        rows += defaults_rows(graph, calls, args)
    rows += controller_rows(graph, args)
    rows += goto_rows(graph, args)
    print_rows(rows)
    return 0


def print_rows(rows: list[tuple[str, str]]) -> None:
    """The measures as a Markdown table."""
    print("| measure | value |")
    print("|---|---|")
    for k, v in rows:
        print(f"| {k} | {v} |")


def defaults_rows(graph: MotionGraph, calls, args: argparse.Namespace) -> list[tuple[str, str]]:
    """Steering quality with the search's default weights, whose policy is solved here."""
    rows: list[tuple[str, str]] = []
    t0 = time.perf_counter()
    d = SearchWeights()
    arrays, meta = bake_policies(graph.arrays, graph.fps, {"defaults": SteerCosts(
        d.transition_weight, d.label_cost, d.horizon_s, d.heading_weight, args.bins)})
    g_def = MotionGraph.from_arrays({**graph.arrays, **arrays},
                                    {**graph.meta, "policies": meta}, graph.path)
    prepare(g_def, d)
    rows.append(("search defaults (1.5 s horizon): policy solved in s, MB",
                 f"{time.perf_counter() - t0:.1f}, {meta['bytes'] / 1e6:.1f}"))
    rows += steering_quality(g_def, "steer (search defaults)", d, calls, args.optimum_calls)
    return rows


def controller_rows(graph: MotionGraph, args: argparse.Namespace) -> list[tuple[str, str]]:
    """Tick cost, turn times and click-to-go of the controller per control."""
    rows: list[tuple[str, str]] = []
    controls = ["search", "policy"] + (["hybrid"] if args.hybrid else [])
    walk_speed = graph_walk_speed(graph)
    for control in controls:
        params = ControllerParams(control=control)
        tk = ticks(graph, params, args.seconds, np.random.default_rng(args.seed))
        rows.append((f"{control}: tick ms p50 / p99 / max (steering included, "
                     f"{len(tk)} ticks)", f"{pct(tk, 50):.3f} / {pct(tk, 99):.3f} / "
                                          f"{max(tk):.3f}"))
        for run in (False, True):
            for deg in (90, 180):
                took, _ = responsiveness(graph, deg, run, args.trials,
                                         np.random.default_rng(args.seed), params)
                rows.append((f"{control}: turn {deg}° {'running' if run else 'walking'}, "
                             f"s p50 / p95 ({args.trials} trials)",
                             f"{pct(took, 50):.2f} / {pct(took, 95):.2f}"))
        res = clicks(graph, params, args.clicks, np.random.default_rng(args.seed), walk_speed)
        ok = [r for r in res if r[0]]
        rows.append((f"{control}: click-to-go reached / ended standing ({len(res)} targets)",
                     f"{len(ok) / len(res):.0%} / {sum(r[2] for r in res) / len(res):.0%}"))
        rows.append((f"{control}: click-to-go arrival s p50 / p90",
                     f"{pct([r[1] for r in res], 50):.2f} / {pct([r[1] for r in res], 90):.2f}"))
    return rows


def goto_click(graph: MotionGraph, params: ControllerParams, target: tuple[float, float],
               limit: float) -> dict:
    """One click played until the goal is done and the character stands (or ``limit``
    seconds): arrival (first "arrived"), standing time, end distance, whether the go-to
    policy drove it."""
    ctl = Controller(graph, params)
    t, arrived, stood, drove = 0.0, math.inf, math.inf, False
    while t < limit:
        ctl.step(DT, Command(frozenset(), target if t == 0.0 else None, 0.0))
        t += DT
        drove |= ctl.scheduler.driving
        if arrived == math.inf and any(e == "arrived" for _, e in ctl.events):
            arrived = t
        if ctl.mode.goal is None and ctl.standing:
            stood = t
            break
    root = ctl.pose.root
    return {"arrived": arrived, "stood": stood, "drove": drove,
            "dist": math.hypot(root[0] - target[0], root[2] - target[1])}


def goto_rows(graph: MotionGraph, args: argparse.Namespace) -> list[tuple[str, str]]:
    """Section 6: the go-to policy against A*, same targets within reach, same run."""
    rows: list[tuple[str, str]] = []
    idle = idle_routes(graph, graph.labels)
    table = goto_table(graph, idle)
    if table is None:
        return [("go-to policy", "none")]
    rng = np.random.default_rng(args.seed + 15)
    start = Controller(graph, ControllerParams())
    node0, pose0 = start.playhead.end_state()
    root0 = start.pose.root[[0, 2]]
    targets = []
    for _ in range(args.goto_clicks):
        r, th = rng.uniform(1.0, table.reach_m), rng.uniform(-math.pi, math.pi)
        targets.append((r, (float(root0[0] + r * math.sin(th)),
                            float(root0[1] + r * math.cos(th)))))
    # decision time: one look-up (a choice at a node), and a whole walk of the policy
    choose_ms, walk_ms, walk_ok = [], [], 0
    for _ in range(400):
        n = int(rng.integers(graph.num_nodes))
        r, th = rng.uniform(0.0, table.reach_m), rng.uniform(-math.pi, math.pi)
        t0 = time.perf_counter()
        table.choose(n, r * math.sin(th), r * math.cos(th))
        choose_ms.append((time.perf_counter() - t0) * 1e3)
    for _, target in targets:
        t0 = time.perf_counter()
        walk_ok += table.walk(node0, pose0, target).stands
        walk_ms.append((time.perf_counter() - t0) * 1e3)
    n_t = len(targets)
    rows.append(("go-to: decision ms p50 / p99 / max, one look-up at a node (400 states)",
                 f"{pct(choose_ms, 50):.4f} / {pct(choose_ms, 99):.4f} / {max(choose_ms):.4f}"))
    rows.append((f"go-to: whole walk of the policy to standing, ms p50 / p99 ({n_t} targets; "
                 f"{walk_ok} stand)", f"{pct(walk_ms, 50):.2f} / {pct(walk_ms, 99):.2f}"))
    speed = graph_walk_speed(graph)
    radius = ControllerParams().arrive_radius_m
    results: dict[str, list[dict]] = {}
    for control in ("search", "policy", "hybrid"):
        params = ControllerParams(control=control)
        results[control] = [goto_click(graph, params, target,
                                       max(3 * (1.3 * r / speed + 1.5), 20.0))
                            for r, target in targets]
        res = results[control]
        reached = sum(math.isfinite(x["arrived"]) for x in res)
        standing = sum(math.isfinite(x["stood"]) and x["dist"] <= radius for x in res)
        name = {"search": "A* (search)", "policy": "policy", "hybrid": "hybrid"}[control]
        rows.append((f"go-to {name}: reached / ended standing within {radius:g} m "
                     f"({n_t} targets 1–{table.reach_m:g} m)",
                     f"{reached / n_t:.0%} / {standing / n_t:.0%}"))
        rows.append((f"go-to {name}: arrival s p50 / p95; standing s p50 / p95",
                     f"{pct([x['arrived'] for x in res], 50):.2f} / "
                     f"{pct([x['arrived'] for x in res], 95):.2f}; "
                     f"{pct([x['stood'] for x in res], 50):.2f} / "
                     f"{pct([x['stood'] for x in res], 95):.2f}"))
        if control != "search":
            diff = [x["arrived"] - a["arrived"] for x, a in zip(res, results["search"],
                                                                strict=True)]
            later = sum(d > 1e-9 for d in diff)
            rows.append((f"go-to {name}: arrival less A*'s per target, s p50 / p95 / max; "
                         "targets later", f"{pct(diff, 50):+.2f} / {pct(diff, 95):+.2f} / "
                                          f"{max(diff):+.2f}; {later} of {n_t}"))
            if control == "policy":
                rows.append(("go-to policy: clicks driven by look-ups alone",
                             f"{sum(x['drove'] for x in res)} of {n_t}"))
    return rows


if __name__ == "__main__":
    sys.exit(main())
