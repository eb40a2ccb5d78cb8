"""Standing still: the standing loop, routes into it, plans that end standing at a clicked
point, and the controller idling there until new input."""

from __future__ import annotations

import heapq
import itertools
import math

import numpy as np
import pytest

from motiongraph.core import planar
from motiongraph.runtime.controller import Command, Controller, ControllerParams
from motiongraph.runtime.idle import IdleRoutes, idle_routes, standing_edges
from motiongraph.runtime.planner import PlanWeights, plan_costs, plan_to_target
from motiongraph.runtime.routes import flight_edges
from tests.runtime.test_search import toy_graph

DT = 1 / 60
FAST = ControllerParams(max_expansions=400, plan_expansions=20_000)


def drive(ctl: Controller, seconds: float, keys=(), click=None):
    out = []
    for i in range(round(seconds / DT)):
        out.append(ctl.step(DT, Command(frozenset(keys), click if i == 0 else None, 0.0)))
    return out


# -- the standing loop --------------------------------------------------------------------
def test_the_bundled_graph_has_a_standing_loop_every_node_can_reach(default_graph):
    idle = idle_routes(default_graph, default_graph.labels)
    assert idle is not None and idle.node.sum() >= 5
    a = default_graph.arrays
    # every loop node can stand on: one of its exits is a loop edge
    for n in np.flatnonzero(idle.node):
        assert any(idle.edge[e] for e in default_graph.out_edges(int(n)))
    assert np.isfinite(idle.time_s).all()
    # loop edges stand: slow root, level height
    assert standing_edges(a)[idle.edge].all()
    assert not (idle.edge & flight_edges(a)).any()


def test_standing_for_a_while_walks_the_loop_edge_that_moves_least(default_graph):
    g = default_graph
    routes = idle_routes(g, g.labels)
    a = g.arrays
    start = int(np.flatnonzero(routes.node)[0])
    walk = routes.stand(g, start, 2.0)
    assert walk and all(routes.edge[e] for e in walk)
    assert a["edge_src"][walk[0]] == start
    assert all(a["edge_dst"][e0] == a["edge_src"][e1] for e0, e1 in itertools.pairwise(walk))
    assert 2.0 <= sum(a["edge_duration"][e] for e in walk) < 2.0 + a["edge_duration"].max()
    node = start
    for e in walk:  # at each node, no loop edge out of it moves the root less
        moved = [math.hypot(*a["edge_delta"][o][1:]) for o in g.out_edges(node)
                 if routes.edge[o]]
        assert math.hypot(*a["edge_delta"][e][1:]) == min(moved)
        node = int(a["edge_dst"][e])


def test_routes_end_in_the_loop_where_their_transform_says(default_graph):
    idle = idle_routes(default_graph, default_graph.labels)
    a = default_graph.arrays
    dst = np.asarray(a["edge_dst"])
    for node in range(0, default_graph.num_nodes, 97):
        route = idle.route(dst, node)
        end_node = int(dst[route[-1]]) if route else node
        assert idle.node[end_node]
        pose = np.zeros(3)
        for e in route:
            pose = planar.compose(pose, a["edge_delta"][e])
        np.testing.assert_allclose(pose, idle.end[node], atol=1e-9)
        assert sum(float(a["edge_duration"][e]) for e in route) == pytest.approx(
            idle.time_s[node])
        np.testing.assert_allclose(idle.track[node, -1], idle.end[node, 1:], atol=1e-9)


def test_jump_edges_are_the_flights_not_the_standing_frames_of_jump_clips(default_graph):
    a = default_graph.arrays
    jump = np.asarray(a["edge_label"]) == default_graph.label_index("jump")
    flight = flight_edges(a)
    assert flight[jump].any() and not flight[jump].all()
    height = np.asarray(a["frame_root"])[:, 1]
    for e in np.flatnonzero(jump & flight)[:20]:
        f0, n = int(a["edge_frame"][e]), int(a["edge_length"][e])
        if a["edge_kind"][e] == 0:
            assert np.ptp(height[f0 : f0 + n + 1]) > 0.05  # the body rises or falls


# -- planning to stand --------------------------------------------------------------------
def _node_pose_brute_force(graph, node, pose, target, radius, max_cost=3.0):
    """Cheapest cost of a walk whose end node's pose is within ``radius`` (exact)."""
    timed, fixed = plan_costs(graph, PlanWeights())
    arrays = graph.arrays
    ptr, dst = arrays["node_edge_ptr"], arrays["edge_dst"]
    tick = itertools.count()
    heap = [(0.0, next(tick), node, np.asarray(pose, dtype=float))]
    while heap:
        g, _, n, p = heapq.heappop(heap)
        if math.hypot(p[1] - target[0], p[2] - target[1]) <= radius:
            return g
        if g > max_cost:
            return math.inf
        for e in range(ptr[n], ptr[n + 1]):
            q = planar.compose(p, arrays["edge_delta"][e])
            heapq.heappush(heap, (g + fixed[e] + timed[e], next(tick), int(dst[e]), q))
    return math.inf


@pytest.mark.parametrize("target", [(1.5, 1.5), (0.0, 3.0), (-1.0, 2.0)])
def test_a_plan_that_must_end_at_a_node_finds_the_brute_force_optimum(target):
    """Every toy node stands (empty finishing routes): the plan must then *end* within the
    radius, at the least cost an exhaustive search finds."""
    graph = toy_graph()
    arrays = graph.arrays
    n = len(arrays["node_edge_ptr"]) - 1
    finish = IdleRoutes(
        edge=np.ones(len(arrays["edge_dst"]), bool), node=np.ones(n, bool),
        hop=np.full(n, -1), time_s=np.zeros(n), cost_s=np.zeros(n), end=np.zeros((n, 3)),
        track=np.zeros((n, 1, 2)),
    )
    pose = np.zeros(3)
    result = plan_to_target(graph, 0, pose, target, radius=0.3, heuristic_weights=(1.0,),
                            budget_s=math.inf, cell=0.02, heading_bins=360, finish=finish)
    assert result.reached and result.optimal
    end = pose
    for e in result.edges:
        end = planar.compose(end, arrays["edge_delta"][e])
    assert math.hypot(end[1] - target[0], end[2] - target[1]) <= 0.3
    assert result.cost == pytest.approx(
        _node_pose_brute_force(graph, 0, pose, np.asarray(target), 0.3))


def test_a_plan_on_the_bundled_graph_ends_standing_within_the_radius(default_graph):
    idle = idle_routes(default_graph, default_graph.labels)
    a = default_graph.arrays
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    node, pose = ctl.playhead.end_state()
    rng = np.random.default_rng(4)
    for _ in range(5):
        r, th = rng.uniform(2, 8), rng.uniform(-math.pi, math.pi)
        target = (pose[1] + r * math.sin(th), pose[2] + r * math.cos(th))
        res = plan_to_target(default_graph, node, pose, target, radius=0.4,
                             max_expansions=20_000, budget_s=math.inf, finish=idle)
        assert res.reached
        end = pose
        for e in res.edges:
            end = planar.compose(end, a["edge_delta"][e])
        assert idle.node[int(a["edge_dst"][res.edges[-1]])]
        assert math.hypot(end[1] - target[0], end[2] - target[1]) <= 0.4 + 1e-9


# -- the controller -----------------------------------------------------------------------
def test_a_click_ends_standing_at_the_target_until_a_key_is_pressed(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    start = ctl.pose.root.copy()
    target = (float(start[0]) + 1.0, float(start[2]) + 4.0)
    drive(ctl, 15.0, click=target)
    events = [e for _, e in ctl.events]
    assert "arrived" in events and "standing" in events
    assert ctl.standing and ctl.wanted_heading() is None
    assert ctl.log_record()["gait"] == "idle"
    poses = drive(ctl, 8.0)  # no input: it stands (the loop never freezes, nor wanders)
    roots = np.array([p.root for p in poses])
    assert np.isfinite(roots).all()
    off = np.hypot(roots[:, 0] - target[0], roots[:, 2] - target[1])
    assert off.max() <= 0.5
    assert ctl.standing
    drive(ctl, 4.0, keys={"up"})
    assert not ctl.standing
    moved = ctl.pose.root - roots[-1]
    assert math.hypot(moved[0], moved[2]) > 1.0


def test_space_from_standing_leaves_the_ground(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    start = ctl.pose.root
    drive(ctl, 15.0, click=(float(start[0]), float(start[2]) + 3.0))
    assert ctl.standing
    standing_height = ctl.pose.root[1]
    poses = drive(ctl, 0.1, keys={"space"}) + drive(ctl, 6.0)
    assert any(e == "jump" for _, e in ctl.events)
    heights = np.array([p.root[1] for p in poses])
    assert heights.max() > standing_height + 0.15  # a flight, not standing frames


def test_stop_on_release_stands_when_the_keys_are_let_go(default_graph):
    params = ControllerParams(max_expansions=400, stop_on_release=True)
    ctl = Controller(default_graph, params, clock=lambda: 0.0)
    drive(ctl, 3.0, keys={"up"})
    drive(ctl, 6.0)
    assert ctl.standing
    roots = np.array([p.root for p in drive(ctl, 4.0)])
    assert np.hypot(*(roots[-1, [0, 2]] - roots[0, [0, 2]])) < 0.3
    # the default walks on instead
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    drive(ctl, 3.0, keys={"up"})
    drive(ctl, 6.0)
    assert not ctl.standing


class _CountingClock:
    """A clock that advances a fixed step each time it is read: planning time is then
    proportional to the work done, the same on any machine."""

    def __init__(self, step_s: float) -> None:
        self.t, self.step = 0.0, step_s

    def __call__(self) -> float:
        self.t += self.step
        return self.t


def test_refinements_run_a_slice_a_tick_and_the_click_still_ends_standing(default_graph):
    # (control="search": a click in the go-to table's reach would be walked by look-ups,
    # with no A* to refine)
    params = ControllerParams(max_expansions=400, plan_budget_s=0.045, plan_slice_s=0.008,
                              refine_budget_s=0.02, control="search")
    clock = _CountingClock(2e-5)
    ctl = Controller(default_graph, params, clock=clock)
    start = ctl.pose.root
    target = (float(start[0]) - 1.5, float(start[2]) + 7.0)
    before = clock.t
    ctl.step(DT, Command(frozenset(), target, 0.0))
    # each click plan's own time (a plan that ends unfinished is followed by another),
    # spread over the edge playing
    click = {id(ctl.scheduler.job): clock.t - before}
    refine, spanning = [], 0
    for _ in range(round(20.0 / DT)):
        job = ctl.scheduler.job
        before = clock.t
        ctl.step(DT, Command())
        if job is not None and job.kind == "click":
            click[id(job)] = click.get(id(job), 0.0) + clock.t - before
        else:
            refine.append(clock.t - before)
        spanning += ctl.scheduler.job is not None and ctl.scheduler.job.kind == "refine"
        if ctl.standing:
            break
    assert ctl.standing
    assert math.hypot(ctl.pose.root[0] - target[0], ctl.pose.root[2] - target[1]) <= 0.5
    assert spanning >= 1  # a refinement went on over ticks
    # no refinement tick planned for much longer than a slice (a few clock reads over),
    # and the click's plan kept to its budget however it was spread
    assert max(refine) < 0.008 + 0.004
    assert max(click.values()) < 0.045 + 0.01



def test_a_click_while_standing_walks_to_the_new_point_and_stands_there(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    start = ctl.pose.root
    drive(ctl, 15.0, click=(float(start[0]), float(start[2]) + 3.0))
    assert ctl.standing
    here = ctl.pose.root.copy()
    target = (float(here[0]) + 2.0, float(here[2]) + 3.0)
    drive(ctl, 15.0, click=target)
    assert ctl.standing
    assert math.hypot(ctl.pose.root[0] - target[0], ctl.pose.root[2] - target[1]) <= 0.5
    assert [e for _, e in ctl.events].count("standing") == 2


def test_a_jump_from_standing_lands_into_standing_again(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    start = ctl.pose.root
    drive(ctl, 15.0, click=(float(start[0]), float(start[2]) + 3.0))
    assert ctl.standing
    here = ctl.pose.root.copy()
    drive(ctl, 0.1, keys={"space"})
    drive(ctl, 10.0)
    events = [e for _, e in ctl.events]
    assert events.index("jump") < len(events) - 1 and events[-1] == "standing"
    assert ctl.standing
    assert math.hypot(*(ctl.pose.root[[0, 2]] - here[[0, 2]])) < 1.5


def test_a_click_behind_is_sought_by_turning_toward_it_while_no_plan_arrives(default_graph):
    """With A* allowed one expansion (it plans only from within the radius) and a steering
    search starved as on a busy machine (10 expansions), the character seeks the point: the
    turn assist turns it toward the point's bearing, so a point 4 m behind is reached
    instead of walked away from (without the assist it ends 6 to 8 m off)."""
    params = ControllerParams(max_expansions=10, plan_expansions=1)
    ctl = Controller(default_graph, params, clock=lambda: 0.0)
    drive(ctl, 2.0, keys={"up"})
    root, h = ctl.pose.root, ctl.pose.heading
    target = (float(root[0] - 4.0 * math.sin(h)), float(root[2] - 4.0 * math.cos(h)))
    poses = drive(ctl, 10.0, click=target)
    off = [math.hypot(p.root[0] - target[0], p.root[2] - target[1]) for p in poses]
    assert "arrived" in [e for _, e in ctl.events]
    assert max(off) < 6.0  # it turned back within 2 m of walking on


def test_a_walk_through_the_target_comes_back_to_stand_there(default_graph):
    """With stand_delay_s = 0 a click takes the quickest walk through the point; on arrival
    plans that end standing bring the character back, and it stands within the radius."""
    params = ControllerParams(max_expansions=400, plan_expansions=20_000, stand_delay_s=0.0)
    ctl = Controller(default_graph, params, clock=lambda: 0.0)
    start = ctl.pose.root
    target = (float(start[0]) + 1.0, float(start[2]) + 4.0)
    drive(ctl, 20.0, click=target)
    events = [e for _, e in ctl.events]
    assert "arrived" in events and "standing" in events and ctl.standing
    assert math.hypot(ctl.pose.root[0] - target[0], ctl.pose.root[2] - target[1]) <= 0.5


def test_no_tick_plans_for_longer_than_one_click_budget(default_graph):
    """A click whose first A* finds only a partial plan seeks until A* may run again; the
    edge playing ending meanwhile does not start a second A* in the same tick."""
    # (control="search": a click in the go-to table's reach would be walked by look-ups,
    # with no A* to refine)
    params = ControllerParams(max_expansions=400, plan_budget_s=0.045, plan_slice_s=0.008,
                              refine_budget_s=0.02, control="search")
    clock = _CountingClock(2e-5)
    ctl = Controller(default_graph, params, clock=clock)
    start = ctl.pose.root
    target = (float(start[0]) - 1.5, float(start[2]) + 7.0)
    ticks = []
    for i in range(round(12.0 / DT)):
        before = clock.t
        ctl.step(DT, Command(frozenset(), target if i == 0 else None, 0.0))
        ticks.append(clock.t - before)
    # a click's A* (45 ms), or a refinement's slice, plus one seek (4 ms) and a few reads
    assert max(ticks) < 0.045 + 0.004 + 0.004
