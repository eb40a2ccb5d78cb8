"""The go-to policy's value iteration (motiongraph.build.gotopolicy) on hand-made graphs
whose answer is known, and its choice at run time (motiongraph.runtime.gotopolicy)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from motiongraph.build import gotopolicy
from motiongraph.build.clipruns import clip_runs
from motiongraph.build.gotopolicy import (
    UNREACHED_S,
    VALUE_ARRAY,
    GotoCosts,
    GotoGrid,
    GotoProblem,
    StopRoutes,
    goto_arrays,
    solve_goto,
)
from motiongraph.build.policy import bake_policies
from motiongraph.cli.policies import goto_problem
from motiongraph.core import planar
from motiongraph.core.errors import BuildError
from motiongraph.runtime.gotopolicy import goto_table
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.idle import idle_routes
from tests.runtime.toygraph import toy_arrays_and_meta

FPS, WINDOW = 32.0, 8  # every toy edge lasts 0.25 s
S = 4  # samples per edge
STEP = 0.25  # metres per walking edge (1 m/s)
STOP = 0.05  # metres of the stopping edge
#: A uniform 5 cm grid (first step × (D − 1) = reach): every toy successor is a grid point.
GRID = GotoGrid(reach_m=4.0, distance_bins=81, first_step_m=0.05, angle_bins=16)
RADIUS = 0.14  # (covers the 0.25 m between two stops, with no ties on the 5 cm grid)


def move(turn: float, dist: float) -> tuple[np.ndarray, np.ndarray]:
    """Samples and delta of an edge walking ``dist`` toward ``turn`` (radians) and ending
    facing it."""
    k = np.arange(1, S + 1) / S
    d = np.array([math.sin(turn), math.cos(turn)])
    return dist * k[:, None] * d, np.array([turn, *(dist * d)])


def toy(edges: list[tuple[int, int, tuple[np.ndarray, np.ndarray]]]
        ) -> tuple[dict[str, np.ndarray], dict]:
    src, dst, geo = zip(*edges, strict=True)
    samples = np.stack([g[0] for g in geo])
    delta = np.stack([g[1] for g in geo])
    return toy_arrays_and_meta(src, dst, samples, delta, ["stand", "walk"],
                               [0] * len(src), [0.0] * len(src), fps=FPS, window=WINDOW)


def walk_loop() -> tuple[dict[str, np.ndarray], dict]:
    """Node 0 stands (a standing loop edge) and starts walking (to node 1); node 1 walks
    on straight (a loop) or stops (back to node 0, 5 cm further on)."""
    return toy([(0, 0, move(0.0, 0.0)), (0, 1, move(0.0, STEP)),
                (1, 0, move(0.0, STOP)), (1, 1, move(0.0, STEP))])


def fork() -> tuple[dict[str, np.ndarray], dict]:
    """As :func:`walk_loop`, and node 0 may also turn 90° toward +X onto a walk of its own
    (node 2), which only stops."""
    return toy([(0, 0, move(0.0, 0.0)), (0, 1, move(0.0, STEP)),
                (0, 2, move(math.pi / 2, STEP)),
                (1, 0, move(0.0, STOP)), (1, 1, move(0.0, STEP)),
                (2, 0, move(0.0, STOP)), (2, 2, move(0.0, STEP))])


def stop_routes_of_walk_loop() -> StopRoutes:
    """Node 0 is the standing loop; node 1's route is its stopping edge (0.25 s, 5 cm)."""
    track = np.zeros((2, 10, 2))
    t = 0.05 * np.arange(1, 11)
    track[1, :, 1] = STOP * np.minimum(t / 0.25, 1.0)
    return StopRoutes(np.array([[0.0, 0.0], [0.0, STOP]]), np.array([0.0, 0.25]), track, 0.05)


def costs(rest_weight: float = 1.0) -> GotoCosts:
    return GotoCosts(0.0, (), RADIUS, rest_weight, GRID, max_sweeps=200, tolerance_s=1e-6)


def best_time(d: float, first: float, start: float) -> float:
    """The known answer on :func:`walk_loop`: walk edges of 0.25 s until the stop's end
    (``first`` metres after the first edge, then 0.25 m more an edge) is within the
    radius of a target ``d`` ahead, then stop (0.25 s); ``start`` the time of the first
    edge taken."""
    k = max(0, math.ceil((d - first - RADIUS) / STEP - 1e-9))
    assert abs(first + STEP * k - d) <= RADIUS
    return start + 0.25 * k + 0.25


def test_the_value_ahead_is_the_walk_to_the_point_and_the_stop():
    arrays, _ = walk_loop()
    pol = solve_goto(arrays, GotoProblem(costs(), stop_routes_of_walk_loop()))
    dist = GRID.distances()
    ahead = (dist >= 0.2) & (dist <= 3.0)
    # standing at node 0: start walking (0.25 s, 0.25 m), walk on, stop (5 cm more)
    want0 = [best_time(d, STEP + STOP, 0.25) for d in dist[ahead]]
    # walking at node 1: stop at once (5 cm) or after more walking
    want1 = [best_time(d, STOP, 0.0) for d in dist[ahead]]
    np.testing.assert_allclose(pol.value[0, ahead, 0], want0, atol=1e-4)
    np.testing.assert_allclose(pol.value[1, ahead, 0], want1, atol=1e-4)
    # i.e. distance / speed plus the stop's time, to within one edge
    assert np.all(np.abs(pol.value[0, ahead, 0] - (dist[ahead] + 0.25)) <= 0.25 + 1e-4)
    assert pol.value[0, 0, 0] == 0.0  # at the target already, standing
    assert pol.sweeps < 200 and pol.residual_s <= 1e-6


def test_a_stop_counts_its_time_after_arriving_at_the_rest_weight():
    arrays, _ = walk_loop()
    full = solve_goto(arrays, GotoProblem(costs(1.0), stop_routes_of_walk_loop())).value
    rest = solve_goto(arrays, GotoProblem(costs(0.25), stop_routes_of_walk_loop())).value
    # at node 1 with the target 5 cm ahead the root is inside the radius at once: the
    # whole 0.25 s stop is after arriving
    k = int(np.argmin(np.abs(GRID.distances() - STOP)))
    assert full[1, k, 0] == pytest.approx(0.25)
    assert rest[1, k, 0] == pytest.approx(0.25 * 0.25)


def test_a_target_behind_a_character_that_cannot_turn_is_never_reached():
    arrays, _ = walk_loop()
    pol = solve_goto(arrays, GotoProblem(costs(), stop_routes_of_walk_loop()))
    behind = GRID.angle_bins // 2
    assert np.all(pol.value[:, 10:, behind] >= UNREACHED_S)


def test_the_solve_is_the_same_bytes_every_time():
    arrays, _ = walk_loop()
    problem = GotoProblem(costs(), stop_routes_of_walk_loop())
    a, _ = goto_arrays(solve_goto(arrays, problem))
    b, _ = goto_arrays(solve_goto(arrays, problem))
    assert a[VALUE_ARRAY].tobytes() == b[VALUE_ARRAY].tobytes()


def walk_chain(m: int) -> tuple[dict[str, np.ndarray], dict]:
    """Node 0 stands and starts walking (to node 1); nodes 1 … m walk on to the next node
    (node m onto itself) or stop (back to node 0, 5 cm further on)."""
    edges = [(0, 0, move(0.0, 0.0)), (0, 1, move(0.0, STEP))]
    for i in range(1, m + 1):
        edges += [(i, 0, move(0.0, STOP)), (i, min(i + 1, m), move(0.0, STEP))]
    return toy(edges)


def stop_routes_of_walk_chain(m: int) -> StopRoutes:
    """Node 0 is the standing loop; every walking node's route is its stopping edge."""
    one = stop_routes_of_walk_loop()
    return StopRoutes(np.array([[0.0, 0.0]] + [[0.0, STOP]] * m),
                      np.array([0.0] + [0.25] * m),
                      np.concatenate([one.track[:1]] + [one.track[1:]] * m), one.track_dt_s)


def test_one_sweep_carries_the_values_back_along_a_whole_chain_of_edges():
    # nodes are updated one at a time from the last to the first, each reading the values
    # its successor got earlier in the same sweep: after one sweep, node 1 already knows
    # the walks of up to 11 edges down the chain (updating all nodes from the values of
    # the sweep before would know one edge more per sweep)
    m = 12
    arrays, _ = walk_chain(m)
    first = solve_goto(arrays, GotoProblem(dataclasses.replace(costs(), max_sweeps=1),
                                           stop_routes_of_walk_chain(m)))
    assert first.sweeps == 1
    dist = GRID.distances()
    ahead = (dist >= 0.2) & (dist <= STOP + STEP * (m - 1))
    want = [best_time(d, STOP, 0.0) for d in dist[ahead]]
    np.testing.assert_allclose(first.value[1, ahead, 0], want, atol=1e-4)


@pytest.mark.parametrize("where", ["_csr_matvec", "CACHE_BYTES"])
def test_the_public_sparse_product_and_rows_made_per_node_give_the_same_bytes(
        monkeypatch, where):
    # without scipy's in-place kernel (the public CSR class instead), or with the rows
    # made again for each node in each sweep (a graph too big to keep them), the same table
    arrays, _ = fork()
    problem = GotoProblem(costs(), stop_routes_of_walk_chain(2))  # (the same routes)
    want = solve_goto(arrays, problem)
    monkeypatch.setattr(gotopolicy, where, None if where == "_csr_matvec" else 0)
    got = solve_goto(arrays, problem)
    assert got.value.tobytes() == want.value.tobytes() and got.sweeps == want.sweeps


def baked_fork() -> MotionGraph:
    """:func:`fork` with its go-to policy baked, through the same request as mgbuild's."""
    arrays, meta = fork()
    graph = MotionGraph.from_arrays(arrays, meta)
    problem = goto_problem(graph)
    assert problem is not None
    problem = dataclasses.replace(problem, costs=dataclasses.replace(
        problem.costs, radius_m=RADIUS, grid=GRID, max_sweeps=200, tolerance_s=1e-6))
    pol_arrays, pol_meta = bake_policies(arrays, FPS, {"goto": problem})
    return MotionGraph.from_arrays({**arrays, **pol_arrays},
                                   {**meta, "policies": {"steer": {}, **pol_meta}})


def test_only_the_turning_branch_of_a_fork_goes_to_a_target_at_90_degrees():
    graph = baked_fork()
    idle = idle_routes(graph, graph.labels)
    assert idle is not None and list(np.flatnonzero(idle.node)) == [0]
    table = goto_table(graph, idle)
    assert table is not None
    out = list(graph.out_edges(0))  # stand, straight on, turn toward +X
    e_turn = out[2]
    assert int(graph.arrays["edge_dst"][e_turn]) == 2
    # a target 2 m to the right: the turning branch, and a walk that stands there
    assert table.choose(0, 2.0, 0.0)[0] == e_turn
    walk = table.walk(0, (0.0, 0.0, 0.0), (2.0, 0.0))
    assert walk.stands and walk.edges[0] == e_turn
    end = np.zeros(3)
    for e in walk.edges:
        d = graph.arrays["edge_delta"][e]
        c, s = math.cos(end[0]), math.sin(end[0])
        end = np.array([end[0] + d[0], end[1] + c * d[1] + s * d[2], end[2] - s * d[1] + c * d[2]])
    assert math.hypot(end[1] - 2.0, end[2]) <= RADIUS
    # the same distance straight ahead: the straight branch
    assert int(graph.arrays["edge_dst"][table.choose(0, 0.0, 2.0)[0]]) == 1
    # and at the target already: stand (no edge)
    assert table.choose(0, 0.05, 0.0)[0] == -1


def test_bad_grids_and_weights_are_refused():
    with pytest.raises(BuildError, match="first step"):
        GotoGrid(reach_m=1.0, distance_bins=32, first_step_m=0.1)
    with pytest.raises(BuildError, match="positive radius"):
        GotoCosts(1.0, (), radius_m=0.0)


def test_a_clip_run_is_the_clip_played_on_composed():
    # a clip of five 0.25 s edges walking 0.25 m and turning 0.1 rad each (nodes 0 … 5),
    # and a 0.1 s transition from node 5 back to node 0
    n = 5
    arrays = {
        "node_edge_ptr": np.arange(n + 2),
        "edge_dst": np.array([1, 2, 3, 4, 5, 0]),
        "edge_kind": np.array([0] * n + [1]),
        "edge_delta": np.array([[0.1, 0.0, STEP]] * n + [[0.0, 0.0, 0.0]]),
        "edge_duration": np.array([0.25] * n + [0.1]),
    }
    price = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 0.5])
    src, dst, delta, cost = clip_runs(arrays, price, 1.0)
    # four edges make 1 s: from nodes 0 and 1 only (the clip ends sooner from the others)
    assert src.tolist() == [0, 1] and dst.tolist() == [4, 5]
    assert cost.tolist() == [10.0, 14.0]
    want = np.zeros(3)
    for _ in range(4):
        want = planar.compose(want, arrays["edge_delta"][0])
    np.testing.assert_allclose(delta[0], want)
    # every edge under 0.3 s with the clip after it played on to 0.3 s: one more clip edge
    # after each of the clip's (none after its last), the clip's first after the transition
    src, dst, _, cost = clip_runs(arrays, price, 0.3, first=np.arange(6))
    assert src.tolist() == [0, 1, 2, 3, 5] and dst.tolist() == [2, 3, 4, 5, 1]
    assert cost.tolist() == [3.0, 5.0, 7.0, 9.0, 1.5]
