"""Clicks on the bundled graph walked by the baked go-to policy
(motiongraph.runtime.gotopolicy), replays of them, and graphs without it."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from motiongraph.cli.policies import route_tracks
from motiongraph.core import planar
from motiongraph.core.graphfile import write_graph_file
from motiongraph.runtime.control.params import ControllerParams
from motiongraph.runtime.controller import Command, Controller
from motiongraph.runtime.gotopolicy import VALUE_ARRAY, goto_table, has_goto
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.idle import TRACK_DT_S, idle_routes

DT = 1.0 / 60.0


def click_run(graph: MotionGraph, params: ControllerParams, r: float, bearing_deg: float,
              limit_s: float = 25.0) -> tuple[Controller, list[np.ndarray], dict]:
    """Click ``r`` metres away at ``bearing_deg`` from the start and play until the goal
    is done and the character stands (or ``limit_s``). Returns the controller, the root
    and rotations of every tick, and what happened."""
    ctl = Controller(graph, params, clock=lambda: 0.0)
    start = ctl.pose.root[[0, 2]]
    th = math.radians(bearing_deg)
    target = (float(start[0] + r * math.sin(th)), float(start[1] + r * math.cos(th)))
    frames, seen = [], {"driving": False, "astar": False, "target": target}
    t = 0.0
    while t < limit_s:
        ctl.step(DT, Command(frozenset(), target if t == 0.0 else None, 0.0))
        t += DT
        frames.append(np.concatenate([ctl.pose.root, ctl.pose.rotations.ravel()]))
        seen["driving"] |= ctl.scheduler.driving
        seen["astar"] |= ctl.scheduler.last_astar_t > -1e8
        if ctl.mode.goal is None and ctl.standing:
            break
    seen["t"] = t
    return ctl, frames, seen


def test_mgbuild_goto_policy_bakes_a_go_to_policy_for_the_default_planner(goto_graph):
    assert has_goto(goto_graph)
    meta = goto_graph.meta["policies"]["goto"]
    grid = meta["grid"]
    assert goto_graph.arrays[VALUE_ARRAY].shape == (
        goto_graph.num_nodes, grid["distance_bins"], grid["angle_bins"])
    table = goto_table(goto_graph, idle_routes(goto_graph, goto_graph.labels))
    ctl = Controller(goto_graph, ControllerParams(), clock=lambda: 0.0)
    assert table is not None and ctl.scheduler.goto is table  # baked for these weights


@pytest.mark.parametrize(("r", "bearing"), [(4.0, 0.0), (3.0, 120.0), (6.0, -70.0)])
def test_a_click_in_reach_is_walked_by_look_ups_alone_and_ends_standing_there(
        goto_graph, r, bearing):
    ctl, _, seen = click_run(goto_graph, ControllerParams(control="policy"), r, bearing)
    assert seen["driving"] and not seen["astar"]  # no A* at all
    assert ctl.mode.goal is None and ctl.standing
    root = ctl.pose.root
    tx, tz = seen["target"]
    assert math.hypot(root[0] - tx, root[2] - tz) <= ControllerParams().arrive_radius_m
    assert any(e == "arrived" for _, e in ctl.events)


def test_the_policy_walk_ends_on_the_standing_loop_within_the_planner_radius(goto_graph):
    idle = idle_routes(goto_graph, goto_graph.labels)
    table = goto_table(goto_graph, idle)
    a = goto_graph.arrays
    ctl = Controller(goto_graph, ControllerParams(), clock=lambda: 0.0)
    node, pose = ctl.playhead.end_state()
    rng = np.random.default_rng(4)
    for _ in range(8):
        r, th = rng.uniform(1, 8), rng.uniform(-math.pi, math.pi)
        target = (pose[1] + r * math.sin(th), pose[2] + r * math.cos(th))
        walk = table.walk(node, pose, target)
        assert walk.stands
        end = pose
        for e in walk.edges:
            end = planar.compose(end, a["edge_delta"][e])
        assert idle.node[int(a["edge_dst"][walk.edges[-1]])]
        assert math.hypot(end[1] - target[0], end[2] - target[1]) <= table.radius_m + 1e-9


def test_a_replay_of_a_policy_click_is_the_same_motion(goto_graph):
    params = ControllerParams(control="policy")
    _, first, _ = click_run(goto_graph, params, 5.0, 60.0)
    _, again, _ = click_run(goto_graph, params, 5.0, 60.0)
    assert len(first) == len(again)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))


def test_a_far_click_is_planned_by_astar(goto_graph):
    ctl, _, seen = click_run(goto_graph, ControllerParams(control="policy"), 11.0, 30.0)
    assert seen["astar"] and not seen["driving"]
    assert ctl.standing


def test_a_hybrid_click_ends_standing_at_the_target(goto_graph):
    ctl, _, seen = click_run(goto_graph, ControllerParams(control="hybrid"), 4.0, 150.0)
    assert seen["astar"] and ctl.standing
    root, (tx, tz) = ctl.pose.root, seen["target"]
    assert math.hypot(root[0] - tx, root[2] - tz) <= ControllerParams().arrive_radius_m


def test_a_graph_without_the_go_to_table_loads_and_clicks_by_astar(goto_graph):
    meta = dict(goto_graph.meta)
    meta["policies"] = {k: v for k, v in meta["policies"].items() if k != "goto"}
    arrays = {k: v for k, v in goto_graph.arrays.items() if k != VALUE_ARRAY}
    old = MotionGraph.from_arrays(arrays, meta)
    assert not has_goto(old)
    assert goto_table(old, idle_routes(old, old.labels)) is None
    ctl, _, seen = click_run(old, ControllerParams(control="policy"), 4.0, 0.0)
    assert ctl.scheduler.goto is None
    assert seen["astar"] and not seen["driving"] and ctl.standing


def test_the_search_control_never_reads_the_table(goto_graph):
    ctl, _, seen = click_run(goto_graph, ControllerParams(control="search"), 4.0, 0.0)
    assert ctl.scheduler.goto is None and seen["astar"] and not seen["driving"]


def test_mgbuild_bakes_no_go_to_policy_by_default_and_clicks_plan_by_astar(default_graph):
    # (it would take the default build past 10 s; mgbuild --goto-policy bakes it)
    assert "policy_walk_q" in default_graph.arrays and not has_goto(default_graph)
    ctl, _, seen = click_run(default_graph, ControllerParams(), 4.0, 0.0)
    assert seen["astar"] and not seen["driving"]
    assert ctl.standing


def test_the_go_to_tracks_are_the_runtime_routes_tracks(default_graph):
    # the build makes every node's track at once; the runtime makes them node by node
    idle = idle_routes(default_graph, default_graph.labels)
    got = route_tracks(default_graph.arrays, idle.hop, idle.track.shape[1], TRACK_DT_S)
    want = np.stack([idle.track[n] for n in range(default_graph.num_nodes)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_goto_policy_without_the_policies_is_refused_in_one_line(tmp_path):
    out = tmp_path / "g.bin"
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "-q", "--goto-policy",
                        "--no-policies", "-o", str(out)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "--goto-policy" in r.stderr
    assert "Traceback" not in r.stderr and not out.exists()


def test_mginfo_names_the_go_to_policy_or_its_absence(goto_graph_path, goto_graph,
                                                     tmp_path):
    def info(path):
        r = subprocess.run([sys.executable, "-m", "motiongraph.cli.info", str(path)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        return [line for line in r.stdout.splitlines() if "go-to" in line]

    # the same graph without its table
    old = tmp_path / "old.bin"
    meta = dict(goto_graph.meta)
    meta["policies"] = {k: v for k, v in meta["policies"].items() if k != "goto"}
    meta["policies"]["bytes"] -= goto_graph.arrays[VALUE_ARRAY].nbytes
    write_graph_file(old, {k: v for k, v in goto_graph.arrays.items() if k != VALUE_ARRAY},
                     meta)
    with_table, without = info(goto_graph_path), info(old)
    assert len(with_table) == 1 and "MB" in with_table[0]
    assert len(without) == 1 and "A*" in without[0] and "--goto-policy" in without[0]


def test_mgbuild_no_goto_policy_bakes_the_steering_policies_only(tmp_path):
    out = tmp_path / "g.bin"
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "-q",
                        "--no-goto-policy", "-o", str(out)], capture_output=True, text=True,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    assert "go-to policy" not in r.stdout
    g = MotionGraph.load(out)
    assert "policy_walk_q" in g.arrays and not has_goto(g)
