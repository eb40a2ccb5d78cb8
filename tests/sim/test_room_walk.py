"""Walking round a room: A* through doorways and out of traps, clicks on obstacles and out
of reach, steering at walls, and mgsynth paths that cross obstacles (issue 16, part B).

The scenes are the small ones of ``tests/data/scenes`` (see its README) and the bundled
room; the graph is the bundled default graph, run headless and bounded by expansions.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from motiongraph.runtime import planner
from motiongraph.runtime.obstacles import obstacle_grid, planning_grids, walk_points
from motiongraph.runtime.playback import default_start_edge
from motiongraph.runtime.walkingbound import WalkingBound, walking_bound
from motiongraph.scene import FloorMap, load_room, load_scene
from motiongraph.sim.headless import run_script
from motiongraph.sim.pathfollow import follow_path
from motiongraph.sim.pathroom import avoid_obstacles, first_crossing
from motiongraph.sim.script import parse_script
from tests.paths import DATA

SCENES = DATA / "scenes"


def floor_of(name: str) -> FloorMap:
    return FloorMap(load_room(SCENES / f"{name}.json"))


def plan(graph, floor: FloorMap | None, start: tuple[float, float, float],
         target: tuple[float, float], expansions: int = 20_000):
    """A* from the default start edge's node at ``start`` (heading rad, x, z) to ``target``,
    bounded by expansions only; in ``floor`` when given."""
    node = int(graph.arrays["edge_src"][default_start_edge(graph)])
    room = {}
    if floor is not None:
        grid, first = planning_grids(floor, start[1], start[2])
        room = {"obstacles": grid, "first_obstacles": first,
                "walking": walking_bound(floor, target)}
    return planner.plan_to_target(graph, node, start, target, radius=0.4,
                                  max_expansions=expansions, budget_s=math.inf, **room)


def crossings(points: np.ndarray, z: float) -> np.ndarray:
    """x where the polyline ``points`` (P, 2) crosses the line z = ``z``."""
    a, b = points[:-1], points[1:]
    hit = (a[:, 1] - z) * (b[:, 1] - z) <= 0
    a, b = a[hit], b[hit]
    t = (z - a[:, 1]) / np.where(b[:, 1] != a[:, 1], b[:, 1] - a[:, 1], 1.0)
    return a[:, 0] + t * (b[:, 0] - a[:, 0])


def test_the_plan_to_the_far_side_of_a_wall_goes_through_its_doorway(default_graph):
    floor = floor_of("corridor")  # a wall along z = 0 with a doorway for 0.5 < x < 1.7
    start, target = (0.0, -2.0, -2.0), (1.1, 2.5)
    free = plan(default_graph, None, start, target)
    # on the endless floor the straight way crosses the wall's line west of the doorway
    assert free.reached and crossings(walk_points(default_graph, start, free.edges), 0.0)[0] < 0.5
    r = plan(default_graph, floor, start, target)
    pts = walk_points(default_graph, start, r.edges)
    assert r.reached
    assert floor.clearance(pts).min() >= floor.radius
    x = crossings(pts, 0.0)
    assert len(x) and ((x > 0.5) & (x < 1.7)).all()
    assert r.arrive_time_s > free.arrive_time_s  # the way round is longer


def test_a_plan_out_of_a_u_shaped_trap_leaves_by_its_open_side(default_graph):
    floor = floor_of("u_trap")  # walls at z = 1 (base) and x = ±1.5 up to z = 4, open at +z
    start, target = (0.0, 0.0, 2.5), (0.0, -1.0)  # inside, facing the open side; behind the base
    r = plan(default_graph, floor, start, target)
    pts = walk_points(default_graph, start, r.edges)
    assert r.reached
    assert floor.clearance(pts).min() >= floor.radius
    assert pts[:, 1].max() > 4.0 + floor.radius  # out past the ends of the side walls


def test_the_walking_bound_is_the_room_distance_and_points_round_the_wall():
    floor = floor_of("corridor")
    target = np.array([-2.0, 2.0])
    w = WalkingBound(floor.path_distance(target))
    pd = floor.path_distance(target)
    rng = np.random.default_rng(3)
    pts = rng.uniform([-4, -3], [4, 3], (500, 2))
    straight = np.hypot(*(pts - target).T)
    table = np.maximum(straight, [w.at(*p) for p in pts])
    assert table == pytest.approx(pd(pts))  # the kernel's table is PathDistance's bound
    # behind the wall the bound is far above the straight line (round by the doorway:
    # about 2.9 + 0.8 + 3.2 m from (-2, -2))
    assert w.at(-2.0, -2.0) > 6.0 > 4.0
    # and the way round heads east, to the doorway
    cx, cz = walking_bound(floor, target).carrot(-2.0, -2.0)
    assert cx > -1.0 and cz > -2.0


def test_an_edge_is_blocked_only_where_it_may_touch_the_grown_obstacles(default_graph):
    floor = floor_of("corridor")
    grid = obstacle_grid(floor)
    tab_rows = default_graph.arrays["edge_samples"]
    rng = np.random.default_rng(0)
    for _ in range(300):
        e = int(rng.integers(len(tab_rows)))
        th, x, z = rng.uniform(-3, 3), rng.uniform(-4, 4), rng.uniform(-3, 3)
        pts = walk_points(default_graph, (th, x, z), [e])
        reach = float(np.linalg.norm(tab_rows[e], axis=1).max())
        hit = grid.edge_hits(tuple(tab_rows[e][:, 0]), tuple(tab_rows[e][:, 1]),
                             math.cos(th), math.sin(th), x, z, reach)
        least = float(floor.clearance(pts).min())
        if not hit:
            assert least >= floor.radius  # free is certainly free
        if least > floor.radius + 0.04:  # (half a 5 cm cell's diagonal, 3.5 cm)
            assert not hit


def script(events: list[dict], duration: float) -> object:
    return parse_script({"duration": duration, "camera_heading": 0.0, "events": events},
                        "room.json")


def test_a_click_inside_a_box_goes_to_the_nearest_free_point_and_says_so(default_graph):
    floor = FloorMap(load_scene("default"))
    box = (-3.2, -2.0)  # the middle of the default room's tilted box
    run = run_script(default_graph, script([{"t": 0.2, "click": list(box)}], 1.0),
                     scene=floor, record=False)
    target = np.array(run.last_record["target"])
    expected = floor.nearest_free(box, reachable_from=(0.0, 0.0))
    assert target == pytest.approx(expected, abs=1e-6)
    assert floor.clearance(target) >= floor.radius
    assert floor.connected((0.0, 0.0), target)
    said = [m for m in run.messages if "on an obstacle" in m]
    assert len(said) == 1 and "(-3.20, -2.00)" in said[0]
    assert "target" in [name for _, name in run.events]


def test_an_unreachable_click_says_so_and_the_character_stays(default_graph):
    floor = floor_of("island")  # a walled-in square, 1 < x, z < 3.5
    events = [{"t": 3.0, "click": [2.25, 2.25]}]
    run = run_script(default_graph, script(events, 5.0), scene=floor, keep_records=True,
                     record=False, position=(0.0, -2.0))
    assert any("(2.25, 2.25) cannot be reached" in m for m in run.messages)
    assert "target" not in [name for _, name in run.events]
    assert all(r["target"] is None for r in run.records)
    # the click sends it nowhere: the walk is the one without it, exactly
    bare = run_script(default_graph, script([], 5.0), scene=floor, keep_records=True,
                      record=False, position=(0.0, -2.0))
    roots = np.array([r["root"] for r in run.records])
    assert np.array_equal(roots, np.array([r["root"] for r in bare.records]))


@pytest.mark.parametrize("key", ["up", "left", "right", "down"])
def test_steering_at_a_wall_does_not_walk_through_it(default_graph, key):
    floor = floor_of("corridor")
    # facing the wall along z = 0 (1.6 m ahead), the bounds 2 m to the left and right
    run = run_script(default_graph, script([{"t": 0.0, "key": key, "down": True}], 8.0),
                     scene=floor, keep_records=True, record=False, position=(-2.0, -2.0))
    least = min(r["clearance"] for r in run.records)
    # no root sample inside the obstacles grown by the radius, less 10 cm
    assert least >= floor.radius - 0.1
    end = np.array(run.records[-1]["root"])[[0, 2]]
    assert end[1] < 0.0  # still on its side of the wall


@pytest.mark.parametrize("start", [(1.13, -3.03, -115.1), (1.24, 1.07, 169.4)])
def test_running_at_the_default_rooms_walls_never_enters_an_obstacle(default_graph, start):
    """Up with Shift held for 10 s from two starts that once ran into a wall: Shift's route
    into running, and every queued walk, must leave a clear way to stop after it."""
    x, z, heading = start
    floor = FloorMap(load_scene("default"))
    events = [{"t": 0.0, "key": k, "down": True} for k in ("up", "shift")]
    run = run_script(default_graph, script(events, 10.0), scene=floor, keep_records=True,
                     record=False, position=(x, z), heading_deg=heading)
    assert "run" in {r["gait"] for r in run.records}
    assert min(r["clearance"] for r in run.records) > 0.0


@pytest.mark.parametrize("target", [(4.0, 3.3), (2.0, 5.3)])
def test_a_click_near_a_wall_is_not_walked_through_into_the_wall(default_graph, target):
    """From the room's centre to a point beside the far room's wall: the quickest walk
    through the target once carried the character on through the wall (its way to stop
    after it was never checked). A plan that does not end standing is taken only if the
    character can still stop clear after it."""
    floor = FloorMap(load_scene("default"))
    run = run_script(default_graph, script([{"t": 0.5, "click": list(target)}], 14.0),
                     scene=floor, keep_records=True, record=False)
    assert "arrived" in [name for _, name in run.events]
    assert min(r["clearance"] for r in run.records) >= 0.15
    end = np.array(run.records[-1]["root"])[[0, 2]]
    assert np.hypot(*(end - np.array(target))) < 0.75


def write_path(tmp_path, points) -> str:
    p = tmp_path / "path.json"
    p.write_text(json.dumps({"points": points}))
    return str(p)


def test_mgsynth_refuses_a_path_through_a_wall_naming_the_segment(default_graph_path,
                                                                    tmp_path):
    path = write_path(tmp_path, [[-3, -2], [-2, -2], [-2, 2]])
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.synth", str(default_graph_path),
                        "--path", path, "--scene", str(SCENES / "corridor.json"),
                        "-o", str(tmp_path / "out.bvh")], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "segment 1 from (-2, -2) to (-2, 2) crosses an obstacle" in lines[0]
    assert not (tmp_path / "out.bvh").exists()


def test_mgsynth_avoid_plans_round_the_wall_through_the_doorway(default_graph, tmp_path):
    floor = floor_of("corridor")
    way = avoid_obstacles(floor, np.array([[-2.0, -2.0], [-2.0, 2.0]]), "path.json")
    assert first_crossing(floor, way) is None
    assert way[0] == pytest.approx([-2.0, -2.0]) and way[-1] == pytest.approx([-2.0, 2.0])
    x = crossings(way, 0.0)
    assert len(x) and ((x > 0.5) & (x < 1.7)).all()
    motion, info = follow_path(default_graph, way)
    assert info["reached"]
    # followed as any path is (the heading assist cuts the corners a little): never into
    # the wall
    assert floor.clearance(motion.root_positions[:, [0, 2]]).min() > 0.15


def test_mgsynth_avoid_writes_the_motion(default_graph_path, tmp_path):
    path = write_path(tmp_path, [[-2, -2], [-2, 2]])
    out = tmp_path / "out.bvh"
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.synth", str(default_graph_path),
                        "--path", path, "--scene", str(SCENES / "corridor.json"), "--avoid",
                        "-o", str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "corners added round the obstacles" in r.stdout and out.exists()


def test_a_click_whose_first_plan_fails_stands_and_plans_on_until_it_arrives(default_graph):
    """A click 2 m behind a character walking into the open room, with A*'s job cut to
    200 expansions so that the click's own job finds no plan: the character stops into
    the standing loop (kept as clear of the obstacles as a plan), plans on a slice a tick
    from where that standing ends (:meth:`PlanScheduler.hold`), and walks from there to
    the target, never nearer the obstacles than the body radius."""
    from dataclasses import replace

    from motiongraph.runtime.controller import Command, Controller, ControllerParams
    from motiongraph.sim.loop import DT, deterministic_setup

    floor = FloorMap(load_scene("default"))
    params, clock = deterministic_setup(ControllerParams())
    ctl = Controller(default_graph, replace(params, plan_expansions=200), (0.0, -1.0), 0.0,
                     clock=clock, scene=floor)
    target = (0.0, -3.0)
    kinds, least, arrived, still = [], math.inf, None, 0
    for i in range(round(30.0 / DT)):
        clock.tick()
        before = ctl.pose.root[[0, 2]].copy()
        ctl.step(DT, Command(click=target) if i == 0 else Command())
        job = ctl.scheduler.job
        kinds.append(job.kind if job is not None else None)
        root = ctl.pose.root[[0, 2]]
        still += float(np.hypot(*(root - before))) < 0.2 * DT  # standing
        least = min(least, float(floor.clearance(root)))
        if any(name == "arrived" for _, name in ctl.events):
            arrived = i * DT
            break
    assert kinds[0] == "hold"  # the click's job failed in its tick: held at once
    assert still * DT > 1.0  # it stood while A* planned on
    assert arrived is not None
    assert least >= floor.radius
