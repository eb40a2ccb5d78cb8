"""Evaluation harness for the runtime controller on the bundled graph (issue: controller).

Measures, with fixed seeds, and prints each figure against its target:
- responsiveness to 90° and 180° changes of the wanted heading, at walk and at run, with
  the controller's turn assist (the default) and as the pure motion graph;
- path error (RMS and max, m) for a circle of radius 3 m, a figure eight and a zigzag, with
  the turn assist (the default) and as Kovar's pure graph walk;
- click-to-go success rate and time to target over random targets 2 to 15 m away, and
  whether the character then stands there;
- foot skate (cm/s while in contact) of the output against the source data, with and
  without foot locking;
- the largest per-frame joint jump at transitions against inside source clips;
- controller ms per tick (excluding search), search ms per decision, A* ms per plan;
- Space-to-takeoff (s from the press to the first flying frame of a jump played) from
  walking, running and standing, with the controller's takeoff hurry and with the crouch at
  the data's timing, against the graph's own limit (to the flight edge's start);
- action-key latency: for each action key the graph offers (labels beyond walk, run and
  jump), seconds from pressing it while walking to the action's first edge (the "action"
  event), target p50 ≤ 2 s, and seconds from letting it go to walking again;
- Shift latency: seconds from pressing Shift while walking to a run edge playing, and from
  letting it go after 4-6 s of running to a walk edge playing (target p50 ≤ 2 s), against
  the graph's own limits (the quickest routes from an edge's end).

Writes ``controller_eval.json`` and ``controller_eval.png`` (trajectories) into ``--out``.
Usage: ``python benchmarks/bench_controller.py [graph.bin] [--clicks 100] [--out DIR]``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from motiongraph.core.fk import forward_kinematics
from motiongraph.core.motion import Motion
from motiongraph.runtime.assist import AssistParams
from motiongraph.runtime.controller import Command, Controller, ControllerParams
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.idle import idle_routes
from motiongraph.sim.pathfollow import follow_path
from motiongraph.sim.quality import foot_skate, max_joint_jump

DT = 1.0 / 60.0


def graph_path(arg: str | None) -> Path:
    if arg:
        return Path(arg)
    # the game's graph, policies baked, built into the cache folder once
    from motiongraph.cli.policies import default_graph_with_policies as default_graph

    return default_graph()


def pct(values, q):
    v = np.asarray([x for x in values if np.isfinite(x)])
    return float(np.percentile(v, q)) if len(v) else float("inf")


def responsiveness(graph, turn_deg: float, run: bool, trials: int, rng,
                   params: ControllerParams | None = None) -> tuple[list[float], list[float]]:
    """Seconds until the heading is within 15° of a new wanted heading, after 2 s of
    holding Up; and the heading error (degrees) against Up when the turn is asked."""
    out, start_err = [], []
    walk_edges = np.flatnonzero(graph.arrays["edge_label"] == graph.label_index("walk"))
    for _ in range(trials):
        ctl = Controller(graph, params, start_edge=int(rng.choice(walk_edges)))
        keys = {"up"} | ({"shift"} if run else set())
        for _ in range(round(2.0 / DT)):
            pose = ctl.step(DT, Command(frozenset(keys), None, 0.0))
        start_err.append(abs((math.degrees(pose.heading) + 180) % 360 - 180))
        # wanted heading jumps: left = +90° (camera looks along +Z), down = 180°
        new = {"left"} if turn_deg == 90 else {"down"}
        new |= {"shift"} if run else set()
        wanted = turn_deg
        t = 0.0
        took = math.inf
        while t < 6.0:
            pose = ctl.step(DT, Command(frozenset(new), None, 0.0))
            t += DT
            err = (math.degrees(pose.heading) - wanted + 180) % 360 - 180
            if abs(err) <= 15:
                took = t
                break
        out.append(took)
    return out, start_err


def turn_lower_bound(graph, turn_deg: float, trials: int, rng) -> list[float]:
    """The graph's own limit: the least time (whole edges) for any walk from a walking node
    to face ``turn_deg`` within 15°, by Dijkstra over (node, heading in 5° bins). No
    controller can beat it on this graph."""
    import heapq

    a = graph.arrays
    turn = np.asarray(a["edge_delta"][:, 0])
    dur = np.asarray(a["edge_duration"])
    dst = np.asarray(a["edge_dst"])
    ptr = np.asarray(a["node_edge_ptr"])
    walk_edges = np.flatnonzero(np.asarray(a["edge_label"]) == graph.label_index("walk"))
    out = []
    for e0 in rng.choice(walk_edges, trials):
        heap = [(0.0, int(a["edge_src"][e0]), 0.0)]
        seen: set[tuple[int, int]] = set()
        found = math.inf
        while heap:
            t, n, h = heapq.heappop(heap)
            if abs((math.degrees(h) - turn_deg + 180) % 360 - 180) <= 15:
                found = t
                break
            key = (n, round(math.degrees(h) / 5))
            if key in seen or t > 6.0:
                continue
            seen.add(key)
            for e in range(ptr[n], ptr[n + 1]):
                heapq.heappush(heap, (t + dur[e], int(dst[e]), h + turn[e]))
        out.append(found)
    return out


def takeoff(graph, approach: str, trials: int, rng, hurry: float | None = None) -> list[float]:
    """Seconds from a Space press to the takeoff (the first frame of a jump's flight played,
    both feet off the ground), after 2.5-3.5 s of walking (Up) or running (Up and Shift) and
    once a walk or run edge plays, or once standing (Up tapped and let go with
    ``stop_on_release``); inf when no takeoff within 8 s. ``hurry``:
    ``ControllerParams.takeoff_hurry`` (None: the default; 1: the data's own timing of the
    crouch)."""
    from motiongraph.runtime.control.takeoff import anticipation_frames

    _, flying = anticipation_frames(graph)
    out = []
    walk_edges = np.flatnonzero(graph.arrays["edge_label"] == graph.label_index("walk"))
    extra = {} if hurry is None else {"takeoff_hurry": hurry}
    params = ControllerParams(stop_on_release=approach == "stand", **extra)
    keys = {"walk": {"up"}, "run": {"up", "shift"}, "stand": set()}[approach]
    for _ in range(trials):
        ctl = Controller(graph, params, start_edge=int(rng.choice(walk_edges)))
        t = 0.0
        warm = rng.uniform(2.5, 3.5)  # a random phase of the gait at the press
        while t < warm:
            held = keys if approach != "stand" else ({"up"} if t < 0.5 else set())
            ctl.step(DT, Command(frozenset(held), None, 0.0))
            t += DT
        while approach == "stand" and not ctl.standing and t < 20.0:
            ctl.step(DT, Command(frozenset(), None, 0.0))
            t += DT
        # pressed while walking or running, not on the way into it
        gait = {"walk": graph.label_index("walk"), "run": graph.label_index("run")}.get(approach)
        while (gait is not None and t < 20.0
               and graph.arrays["edge_label"][ctl.playhead.segment.edge] != gait):
            ctl.step(DT, Command(frozenset(keys), None, 0.0))
            t += DT
        took, s = math.inf, 0.0
        while s < 8.0:
            ctl.step(DT, Command(frozenset(keys | ({"space"} if s < 0.1 else set())), None, 0.0))
            s += DT
            if flying[ctl.playhead.frame_index()]:
                took = s
                break
        out.append(took)
    return out


def action_latency(graph, key: int, trials: int, rng) -> tuple[list[float], list[float]]:
    """Seconds from pressing action key ``key`` (1-based) after 2.5-3.5 s of walking (Up) to
    the "action" event, inf when none within 8 s; and seconds from letting it go (after
    0.5 s of the action) to a walk edge playing, inf when none within 8 s."""
    walk = graph.label_index("walk")
    walk_edges = np.flatnonzero(graph.arrays["edge_label"] == walk)
    press, back = [], []
    for _ in range(trials):
        ctl = Controller(graph, start_edge=int(rng.choice(walk_edges)))
        t, warm = 0.0, rng.uniform(2.5, 3.5)
        while t < warm:
            ctl.step(DT, Command(frozenset({"up"}), None, 0.0))
            t += DT
        seen = len(ctl.events)
        took, s = math.inf, 0.0
        while s < 8.0:
            ctl.step(DT, Command(frozenset({"up", str(key)}), None, 0.0))
            s += DT
            if not math.isfinite(took) and any(n == "action" for _, n in ctl.events[seen:]):
                took = s
            if s - took >= 0.5:  # let go while the action plays
                break
        press.append(took)
        again, s = math.inf, 0.0
        while math.isfinite(took) and s < 8.0:
            ctl.step(DT, Command(frozenset({"up"}), None, 0.0))
            s += DT
            if graph.arrays["edge_label"][ctl.playhead.segment.edge] == walk:
                again = s
                break
        back.append(again)
    return press, back


def shift_latency(graph, trials: int, rng) -> tuple[list[float], list[float]]:
    """Seconds from pressing Shift after 2.5-3.5 s of walking (Up) to a run edge playing,
    and from letting it go after a further 4-6 s (Up still held) to a walk edge playing;
    inf when none within 8 s."""
    walk, run = graph.label_index("walk"), graph.label_index("run")
    walk_edges = np.flatnonzero(graph.arrays["edge_label"] == walk)
    press, release = [], []

    def until(ctl, keys, label, limit):
        s = 0.0
        while s < limit:
            ctl.step(DT, Command(frozenset(keys), None, 0.0))
            s += DT
            if graph.arrays["edge_label"][ctl.playhead.segment.edge] == label:
                return s
        return math.inf

    for _ in range(trials):
        ctl = Controller(graph, start_edge=int(rng.choice(walk_edges)))
        for _ in range(round(rng.uniform(2.5, 3.5) / DT)):
            ctl.step(DT, Command(frozenset({"up"}), None, 0.0))
        press.append(until(ctl, {"up", "shift"}, run, 8.0))
        for _ in range(round(rng.uniform(4.0, 6.0) / DT)):
            ctl.step(DT, Command(frozenset({"up", "shift"}), None, 0.0))
        running = graph.arrays["edge_label"][ctl.playhead.segment.edge] == run
        release.append(until(ctl, {"up"}, walk, 8.0) if running else math.nan)
    return press, release


def route_lower_bound(graph, edges: np.ndarray, goal_edges: np.ndarray) -> list[float]:
    """The graph's own limit: for every edge in ``edges`` ((E,) bool), the least time from
    its end to the start of an edge in ``goal_edges`` ((E,) bool), by edge durations."""
    from motiongraph.runtime.routes import quickest_routes

    a = graph.arrays
    src = np.asarray(a["edge_src"], dtype=np.int64)
    dst = np.asarray(a["edge_dst"], dtype=np.int64)
    goal = np.zeros(graph.num_nodes, dtype=bool)
    goal[src[goal_edges]] = True
    cost, _, _ = quickest_routes(src, dst, np.asarray(a["edge_duration"]), goal)
    return cost[dst[edges]].tolist()


def takeoff_lower_bound(graph, edges: np.ndarray) -> list[float]:
    """The graph's own limit: for every edge in ``edges`` ((E,) bool), the least time from
    its end to the start of a jump's flight edge (whole edges, by edge durations). A press lands
    somewhere inside the edge playing, so Space-to-takeoff adds part of that edge."""
    from motiongraph.runtime.control.actions import action_routes
    from motiongraph.runtime.routes import quickest_routes

    a = graph.arrays
    src = np.asarray(a["edge_src"], dtype=np.int64)
    dst = np.asarray(a["edge_dst"], dtype=np.int64)
    goal = np.zeros(graph.num_nodes, dtype=bool)
    goal[src[action_routes(graph).jump_edges]] = True
    cost, _, _ = quickest_routes(src, dst, np.asarray(a["edge_duration"]), goal)
    return cost[dst[edges]].tolist()


def paths() -> dict[str, np.ndarray]:
    s = np.linspace(0, 2 * np.pi, 97)
    circle = np.c_[3 * np.sin(s), 3 - 3 * np.cos(s)]
    eight = np.c_[3 * np.sin(s), 3 * np.sin(s) * np.cos(s)][::-1] * [1, 2]
    zig = np.array([[0, 0], [2, 2], [0, 4], [2, 6], [0, 8], [2, 10]], dtype=float)
    return {"circle r=3": circle, "figure eight": eight, "zigzag": zig}


def graph_walk_speed(graph) -> float:
    """The graph's walking speed, m/s: displacement over duration of its walking clip edges."""
    a = graph.arrays
    m = (np.asarray(a["edge_label"]) == graph.label_index("walk")) & (
        np.asarray(a["edge_kind"]) == 0)
    d = np.hypot(a["edge_delta"][m, 1], a["edge_delta"][m, 2])
    return float(d.sum() / np.asarray(a["edge_duration"])[m].sum())


def clicks(graph, n: int, rng, walk_speed: float):
    results = []
    for _ in range(n):
        ctl = Controller(graph)
        r = rng.uniform(2, 15)
        th = rng.uniform(-math.pi, math.pi)
        start = ctl.pose.root[[0, 2]]
        target = (float(start[0] + r * math.sin(th)), float(start[1] + r * math.cos(th)))
        limit = 1.3 * r / walk_speed + 1.5
        t = 0.0
        arrived = standing = None
        plan_ms = []
        click_ms = None
        while t < max(3 * limit, 20.0):
            pose = ctl.step(DT, Command(frozenset(), target if t == 0.0 else None, 0.0))
            t += DT
            if ctl.search_ms:
                plan_ms.append(ctl.search_ms)
            if click_ms is None and ctl.last_plan_ms:
                click_ms = ctl.last_plan_ms  # the click's A*, over all its slices
            if arrived is None and any(e == "arrived" for _, e in ctl.events):
                arrived = t
            if ctl.standing:
                standing = t
                break
        off = math.hypot(pose.root[0] - target[0], pose.root[2] - target[1])
        results.append({"distance": r, "time": arrived, "limit": limit, "plan_ms": plan_ms,
                        "click_ms": click_ms or 0.0,
                        "stand_time": standing, "stand_off_m": off if standing else None})
    return results


def tick_costs(graph, seconds: float, rng):
    ctl = Controller(graph)
    ticks, searches = [], []
    keys = {"up"}
    for i in range(round(seconds / DT)):
        if i % 90 == 0:
            keys = {str(rng.choice(["up", "left", "right", "down"]))}
        t0 = time.perf_counter()
        ctl.step(DT, Command(frozenset(keys), None, 0.0))
        total = (time.perf_counter() - t0) * 1e3
        ticks.append(total - ctl.search_ms)
        if ctl.search_ms:
            searches.append(ctl.search_ms)
    return ticks, searches


def skate_and_jumps(graph, seconds: float, rng):
    toes = np.asarray(graph.arrays["leg_chains"])[:, 3]
    src = Motion(graph.skeleton, np.array(graph.arrays["frame_root"]),
                 np.array(graph.arrays["frame_rot"], dtype=np.float64), graph.fps)
    spos, _ = forward_kinematics(src)
    clip = np.asarray(graph.arrays["frame_clip"])
    source = np.asarray(graph.arrays["frame_source"])
    step = np.diff(source)
    consecutive = (clip[1:] == clip[:-1]) & (np.abs(step - np.median(step)) < 1e-6)
    src_jump = max_joint_jump(spos, mask=np.concatenate([[False], consecutive]))
    # skate of the source, clip by clip (contacts are baked)
    # the stored frames have gaps (clip ends, frames no edge plays): a step across a gap is
    # no motion, so the foot does not count as planted on the frame after one
    contacts = np.array(graph.arrays["frame_contact"])
    contacts[1:][~consecutive] = False
    src_skate = foot_skate(spos, graph.fps, toes, contacts)
    out = {"source_skate_cm_s": src_skate, "source_max_jump_m": src_jump}
    for lock in (False, True):
        ctl = Controller(graph, ControllerParams(foot_lock=lock))
        pos, trans = [], []
        keys = {"up"}
        for i in range(round(seconds / DT)):
            if i % 120 == 0:
                keys = {str(rng.choice(["up", "left", "right", "up"]))}
            p = ctl.step(DT, Command(frozenset(keys), None, 0.0))
            pos.append(p.positions)
            trans.append(ctl.log_record()["in_transition"])
        pos = np.array(pos)
        # compare at the graph's rate: skate in cm/s does not depend on it, jumps do
        key = "locked" if lock else "unlocked"
        out[f"output_skate_{key}_cm_s"] = foot_skate(pos, 1 / DT, toes)
        trans = np.array(trans)
        at_t = trans[1:] | trans[:-1]
        jumps = np.linalg.norm(np.diff(pos, axis=0), axis=2).max(axis=1)
        out[f"transition_max_jump_{key}_m_per_graph_frame"] = float(
            jumps[at_t].max() * (1 / DT) / graph.fps) if at_t.any() else 0.0
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("graph", nargs="?")
    p.add_argument("--clicks", type=int, default=100)
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--out", default="benchmarks/out")
    args = p.parse_args(argv)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    graph = MotionGraph.load(graph_path(args.graph))
    rng = np.random.default_rng(1)
    res: dict = {}
    t0 = time.time()
    pure = ControllerParams(heading_assist_deg_s=0.0)
    for variant, params in (("", None), (", pure graph", pure)):
        for run in (False, True):
            for turn in (90, 180):
                key = f"turn {turn} {'run' if run else 'walk'}{variant}"
                v, err = responsiveness(graph, turn, run, args.trials,
                                        np.random.default_rng(turn + run), params)
                res[key] = {"p50_s": pct(v, 50), "p95_s": pct(v, 95),
                            "never": int(sum(not np.isfinite(x) for x in v)),
                            "start_error_p95_deg": pct(err, 95)}
    for turn in (90, 180):
        v = turn_lower_bound(graph, turn, 60, rng)
        res[f"graph limit turn {turn}"] = {"p50_s": pct(v, 50), "p95_s": pct(v, 95)}
    trajectories = {}
    for name, pts in paths().items():
        motion, info = follow_path(graph, pts)
        res[f"path {name}"] = {"rms_m": info["rms_m"], "max_m": info["max_m"],
                               "reached_end": info["reached"]}
        pure_motion, pure = follow_path(graph, pts, assist=AssistParams(0.0))
        res[f"path {name}, pure graph"] = {"rms_m": pure["rms_m"], "max_m": pure["max_m"],
                                           "reached_end": pure["reached"]}
        trajectories[name] = (pts, motion.root_positions[:, [0, 2]],
                              pure_motion.root_positions[:, [0, 2]])
    walk_speed = graph_walk_speed(graph)
    res["walk_speed_m_s"] = walk_speed
    cl = clicks(graph, args.clicks, rng, walk_speed)
    ok = [c for c in cl if c["time"] is not None]
    over = [c["time"] - c["limit"] for c in ok]
    plan = [m for c in cl for m in c["plan_ms"]]
    per_click = [c["click_ms"] for c in cl]
    res["click-to-go"] = {
        "success_rate": len(ok) / max(len(cl), 1),
        "time_over_limit_p95_s": pct(over, 95) if over else float("inf"),
        "within_limit_rate": float(np.mean([o <= 0 for o in over])) if over else 0.0,
        "plan_ms_p50": pct(plan, 50), "plan_ms_p95": pct(plan, 95), "plan_ms_p99": pct(plan, 99),
        "click_ms_p50": pct(per_click, 50), "click_ms_p95": pct(per_click, 95),
        "click_ms_p99": pct(per_click, 99), "plan_ms_max": max(plan, default=0.0),
        "standing_rate": float(np.mean([c["stand_time"] is not None for c in cl])),
        "stand_off_p95_m": pct([c["stand_off_m"] for c in cl if c["stand_off_m"] is not None],
                               95),
        "stand_after_arrival_p95_s": pct([c["stand_time"] - c["time"] for c in ok
                                          if c["stand_time"] is not None], 95),
    }
    ticks, searches = tick_costs(graph, 60.0, rng)
    res["cost"] = {"tick_ms_p50": pct(ticks, 50), "tick_ms_p99": pct(ticks, 99),
                   "search_ms_p50": pct(searches, 50), "search_ms_p99": pct(searches, 99)}
    res["quality"] = skate_and_jumps(graph, 60.0, rng)
    labels = np.asarray(graph.arrays["edge_label"])
    for approach, edges in (("walk", labels == graph.label_index("walk")),
                            ("run", labels == graph.label_index("run")),
                            ("stand", idle_routes(graph, graph.labels).edge)):
        v = takeoff(graph, approach, args.trials, np.random.default_rng(7))
        plain = takeoff(graph, approach, args.trials, np.random.default_rng(7), hurry=1.0)
        bound = takeoff_lower_bound(graph, edges)
        res[f"takeoff from {approach}"] = {
            "p50_s": pct(v, 50), "p95_s": pct(v, 95),
            "data_timing_p50_s": pct(plain, 50), "data_timing_p95_s": pct(plain, 95),
            "never": int(sum(not np.isfinite(x) for x in v)),
            "graph_limit_from_edge_end_p50_s": pct(bound, 50),
            "graph_limit_from_edge_end_p95_s": pct(bound, 95)}
    press, release = shift_latency(graph, args.trials, np.random.default_rng(5))
    walking, running = labels == graph.label_index("walk"), labels == graph.label_index("run")
    res["shift"] = {
        "press_p50_s": pct(press, 50), "press_p95_s": pct(press, 95),
        "release_p50_s": pct(release, 50), "release_p95_s": pct(release, 95),
        "release_never": int(sum(x == math.inf for x in release)),
        "release_not_running": int(sum(x != x for x in release)),
        "graph_limit_walk_to_run_p50_s": pct(route_lower_bound(graph, walking, running), 50),
        "graph_limit_run_to_walk_p50_s": pct(route_lower_bound(graph, running, walking), 50),
        "graph_limit_run_to_walk_p95_s": pct(route_lower_bound(graph, running, walking), 95)}
    for i, name in enumerate(Controller(graph).key_actions):
        v, back = action_latency(graph, i + 1, args.trials, np.random.default_rng(11 + i))
        res[f"action {name}"] = {"key": str(i + 1), "p50_s": pct(v, 50), "p95_s": pct(v, 95),
                                 "never": int(sum(not np.isfinite(x) for x in v)),
                                 "walk_again_p50_s": pct(back, 50),
                                 "walk_again_p95_s": pct(back, 95)}
    res["seconds"] = time.time() - t0
    (out_dir / "controller_eval.json").write_text(json.dumps(res, indent=1, default=float))
    plot(trajectories, out_dir / "controller_eval.png")
    report(res)
    return 0


def plot(trajectories, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(trajectories), figsize=(5 * len(trajectories), 5))
    for ax, (name, (want, got, pure)) in zip(axes, trajectories.items(), strict=True):
        ax.plot(want[:, 0], want[:, 1], "k--", label="wanted")
        ax.plot(pure[:, 0], pure[:, 1], color="0.6", lw=1, label="root, pure graph")
        ax.plot(got[:, 0], got[:, 1], label="root, turn assist")
        ax.set_title(name)
        ax.axis("equal")
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=70)


def report(res: dict) -> None:
    def line(what, value, target, ok):
        print(f"| {what} | {value} | {target} | {'met' if ok else 'MISSED'} |")

    print("| measure | figure | target | status |")
    print("| --- | --- | --- | --- |")
    for variant in ("", ", pure graph"):
        for turn in ("turn 90 walk", "turn 180 walk", "turn 90 run", "turn 180 run"):
            key = turn + variant
            r = res[key]
            gated = turn == "turn 90 walk" and not variant
            target = "p50 ≤ 1.0 s" if gated else "(reported)"
            ok = r["p50_s"] <= 1.0 if gated else True
            line(f"{turn} (within 15°){variant or ', turn assist 90°/s'}",
                 f"p50 {r['p50_s']:.2f} s, p95 {r['p95_s']:.2f} s, never {r['never']}; "
                 f"off Up by ≤ {r['start_error_p95_deg']:.0f}° (p95) when asked",
                 target, ok)
    for turn in (90, 180):
        r = res[f"graph limit turn {turn}"]
        line(f"graph's own limit, turn {turn} walk (best possible walk)",
             f"p50 {r['p50_s']:.2f} s, p95 {r['p95_s']:.2f} s", "(bound)", True)
    for variant in ("", ", pure graph"):
        for name in ("path circle r=3", "path figure eight", "path zigzag"):
            r = res[name + variant]
            gated = "circle" in name and not variant
            target = "RMS ≤ 0.25 m" if gated else "(reported)"
            ok = r["rms_m"] <= 0.25 if gated else True
            line(name + (variant or ", turn assist 90°/s"),
                 f"RMS {r['rms_m']:.2f} m, max {r['max_m']:.2f} m", target, ok)
    c = res["click-to-go"]
    line("click-to-go success", f"{c['success_rate'] * 100:.0f} %", "100 %",
         c["success_rate"] >= 1.0)
    v = res["walk_speed_m_s"]
    line(f"click-to-go time over 1.3·d/v + 1.5 s (p95; v = {v:.2f} m/s)",
         f"{c['time_over_limit_p95_s']:.2f} s",
         "≤ 0", c["time_over_limit_p95_s"] <= 0)
    line("click-to-go ends standing (share; p95 distance from target; p95 s after arrival)",
         f"{c['standing_rate'] * 100:.0f} %; {c['stand_off_p95_m']:.2f} m; "
         f"{c['stand_after_arrival_p95_s']:.2f} s", "(reported)", True)
    line("planning ms per click (A* to stand there and A* through it)",
         f"p50 {c['click_ms_p50']:.1f}, p95 {c['click_ms_p95']:.1f}, p99 {c['click_ms_p99']:.1f}",
         "A* p95 ≤ 50 ms", c["click_ms_p95"] <= 50)
    line("planning ms per tick while going to a click (click, refinement slices, seeking)",
         f"p50 {c['plan_ms_p50']:.1f}, p95 {c['plan_ms_p95']:.1f}, p99 {c['plan_ms_p99']:.1f}, "
         f"max {c['plan_ms_max']:.1f}", "(reported)", True)
    q = res["quality"]
    ratio = q["output_skate_locked_cm_s"] / q["source_skate_cm_s"]
    line("foot skate, output locked / source",
         f"{q['output_skate_locked_cm_s']:.2f} / {q['source_skate_cm_s']:.2f} cm/s "
         f"(unlocked {q['output_skate_unlocked_cm_s']:.2f})", "≤ 1.2×", ratio <= 1.2)
    tj = q["transition_max_jump_locked_m_per_graph_frame"]
    line("largest joint jump at transitions vs inside clips (per graph frame)",
         f"{tj * 100:.1f} cm vs {q['source_max_jump_m'] * 100:.1f} cm", "≤ source",
         tj <= q["source_max_jump_m"])
    for approach in ("walk", "run", "stand"):
        r = res[f"takeoff from {approach}"]
        line(f"Space to takeoff from {approach}{'n' if approach == 'run' else ''}ing",
             f"p50 {r['p50_s']:.2f} s, p95 {r['p95_s']:.2f} s, never {r['never']} (crouch at the "
             f"data's timing: p50 {r['data_timing_p50_s']:.2f} s, p95 "
             f"{r['data_timing_p95_s']:.2f} s); graph limit "
             f"from an edge's end p50 {r['graph_limit_from_edge_end_p50_s']:.2f} s, "
             f"p95 {r['graph_limit_from_edge_end_p95_s']:.2f} s", "(reported)", True)
    r = res["shift"]
    line("Shift pressed while walking → running",
         f"p50 {r['press_p50_s']:.2f} s, p95 {r['press_p95_s']:.2f} s; graph limit from an "
         f"edge's end p50 {r['graph_limit_walk_to_run_p50_s']:.2f} s", "(reported)", True)
    line("Shift let go while running → walking",
         f"p50 {r['release_p50_s']:.2f} s, p95 {r['release_p95_s']:.2f} s, never "
         f"{r['release_never']} (not yet running {r['release_not_running']}); graph limit "
         f"p50 {r['graph_limit_run_to_walk_p50_s']:.2f} s, "
         f"p95 {r['graph_limit_run_to_walk_p95_s']:.2f} s", "p50 ≤ 2 s",
         r["release_p50_s"] <= 2.0)
    for key in [k for k in res if k.startswith("action ")]:
        r = res[key]
        line(f"key {r['key']} to {key[7:]} while walking",
             f"p50 {r['p50_s']:.2f} s, p95 {r['p95_s']:.2f} s, never {r['never']}; walking "
             f"again p50 {r['walk_again_p50_s']:.2f} s, p95 {r['walk_again_p95_s']:.2f} s",
             "p50 ≤ 2 s", r["p50_s"] <= 2.0)
    k = res["cost"]
    line("controller tick excl. search", f"p50 {k['tick_ms_p50']:.2f} ms, "
         f"p99 {k['tick_ms_p99']:.2f} ms", "p99 ≤ 1 ms", k["tick_ms_p99"] <= 1.0)
    line("search per tick", f"p50 {k['search_ms_p50']:.2f} ms, p99 {k['search_ms_p99']:.2f} ms",
         "p99 ≤ 4 ms", k["search_ms_p99"] <= 4.0)


if __name__ == "__main__":
    sys.exit(main())
