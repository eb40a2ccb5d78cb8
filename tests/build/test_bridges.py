"""Bridges: no sliding blends, quick ways out of running into walking and into a takeoff."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.build.bridges import EXIT_SPACING_S, TAKEOFF_S, blend_speed, slides
from motiongraph.build.clipset import load_clipset
from motiongraph.build.manifest import ClipSpec, Segment
from motiongraph.build.pipeline import BuildParams, build
from motiongraph.build.structure import Transitions
from motiongraph.build.transitions import TransitionParams
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.routes import flight_edges, quickest_routes
from tests.paths import MOCAP

ASF = MOCAP / "cmu16" / "16.asf"


def _specs(clips):
    return [ClipSpec(path=MOCAP / "cmu16" / f"{n}.amc", label=lab, asf=ASF) for n, lab in clips]


def _route_times(graph: MotionGraph, starts: np.ndarray, goal_edges: np.ndarray) -> np.ndarray:
    """Seconds from the end of each edge in ``starts`` to the start of a ``goal_edges`` edge."""
    a = graph.arrays
    src, dst = np.asarray(a["edge_src"]), np.asarray(a["edge_dst"])
    goal = np.zeros(graph.num_nodes, dtype=bool)
    goal[src[goal_edges]] = True
    cost, _, _ = quickest_routes(src, dst, np.asarray(a["edge_duration"]), goal)
    return cost[dst[starts]]


@pytest.fixture(scope="module")
def walk_clips():
    return load_clipset(_specs([("16_15", "walk"), ("16_16", "walk")]), 30.0, min_frames=11)


def test_a_blend_that_drags_the_root_across_a_gap_slides(walk_clips):
    """Frame 40 of a walk blended into itself moves as the walk does; blended into itself
    shifted 0.5 m sideways, the root is dragged 0.5 m in a third of a second on top."""
    k = 10
    same = Transitions(np.array([40, 40]), np.array([40, 40]), np.zeros(2),
                       np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0]]))
    speed = blend_speed(walk_clips, same, k)
    xz = walk_clips.root_positions[40 : 40 + k + 1][:, [0, 2]]
    own = np.linalg.norm(np.diff(xz, axis=0), axis=1).max() * walk_clips.fps
    assert speed[0] == pytest.approx(own, rel=1e-9)
    assert speed[1] > own + 1.0  # 0.5 m over the blend's steepest steps
    np.testing.assert_array_equal(slides(walk_clips, same, k), [False, True])


@pytest.fixture(scope="module")
def walk_run_graph(tmp_path_factory):
    """Two walks, two runs and a standing jump of subject 16, labelled (bridges up to 20 cm:
    these walks and runs come no closer than 18 cm)."""
    out = tmp_path_factory.mktemp("bridges") / "g.bin"
    specs = _specs([("16_15", "walk"), ("16_16", "walk"), ("16_35", "run"), ("16_36", "run"),
                    ("16_01", "jump")])
    build(specs, BuildParams(transitions=TransitionParams(bridge_max_m=0.2)), out)
    return MotionGraph.load(out)


def test_every_run_edge_is_at_most_a_second_from_walking(walk_run_graph):
    """A way out into walking leaves every half second of each run clip, so from the end of
    any run edge a walk edge starts within two such stretches."""
    g = walk_run_graph
    label = np.asarray(g.arrays["edge_label"])
    run, walk = label == g.label_index("run"), label == g.label_index("walk")
    assert run.any()
    times = _route_times(g, np.flatnonzero(run), walk)
    assert times.max() <= 2 * EXIT_SPACING_S + 1e-9


def test_walking_reaches_a_takeoff_without_stopping_first(walk_run_graph):
    """A bridge from walking lands in the jump clip at most TAKEOFF_S before its flight: from
    the end of a walk edge that leaves by one, the flight starts within TAKEOFF_S; without
    such bridges every way into a flight ran through the jump clip's standing start."""
    g = walk_run_graph
    a = g.arrays
    label = np.asarray(a["edge_label"])
    flight = flight_edges(a) & (label == g.label_index("jump"))  # a jump's, not a step's
    walk = label == g.label_index("walk")
    into_jump = (np.asarray(a["edge_kind"]) != 0) & (label == g.label_index("jump"))
    src = np.asarray(a["edge_src"])
    leaves = np.isin(np.asarray(a["edge_dst"]), src[into_jump]) & walk
    assert leaves.any()
    times = _route_times(g, np.flatnonzero(leaves), flight)
    assert times.min() <= TAKEOFF_S + 1e-9


@pytest.fixture(scope="module")
def running_jump_graph(tmp_path_factory):
    """Subject 16's walks, runs and a standing jump, and another actor's running jump
    (CMU 127_25: a run-up, a leap, a run on), segmented as the default character's
    (bridges up to 20 cm, as :func:`walk_run_graph`)."""
    out = tmp_path_factory.mktemp("runjump") / "g.bin"
    specs = _specs([("16_15", "walk"), ("16_16", "walk"), ("16_35", "run"), ("16_36", "run"),
                    ("16_39", "run"), ("16_40", "run"), ("16_01", "jump")])
    specs.append(ClipSpec(path=MOCAP / "cmu127" / "127_25.amc", label="jump",
                          asf=MOCAP / "cmu127" / "127.asf",
                          segments=(Segment(1, 52, "run"), Segment(141, 230, "run"))))
    build(specs, BuildParams(transitions=TransitionParams(bridge_max_m=0.2)), out)
    return MotionGraph.load(out)


def test_a_running_jump_is_joined_from_its_run_up_though_standing_jumps_play(
        running_jump_graph):
    """The standing jump keeps the jump label in the graph, so joining lost labels alone
    would drop the other actor's running jump (14 cm and more from every run of subject
    16 by blends); it is joined as a takeoff of its own kind: entered in its run-up, before the jump
    segment, and its flight plays."""
    g = running_jump_graph
    a = g.arrays
    names = [c["name"] for c in g.meta["clips"]]
    c = names.index("127_25")
    clip, label = np.asarray(a["frame_clip"]), np.asarray(a["frame_label"])
    run_up = (clip == c) & (label == g.label_index("run"))
    entries = np.asarray(a["trans_dst"])[np.isin(np.asarray(a["trans_src"]),
                                                 np.flatnonzero(clip != c))]
    assert run_up[entries].any()  # a way in lands in the run-up, from another clip
    flight = flight_edges(a) & (np.asarray(a["edge_label"]) == g.label_index("jump"))
    edge_clip = clip[np.asarray(a["edge_frame"])]
    assert (flight & (edge_clip == c)).any()  # its leap is in the graph
    assert (flight & (edge_clip != c)).any()  # and so is the standing jump's


@pytest.mark.parametrize("seed", range(20))
def test_the_best_join_pair_is_the_one_the_table_of_all_pairs_gives(seed):
    """A lost label's join: the way in and way out after it with the least worse cost, of
    equals the first in the table's order, found without the n × m table."""
    from motiongraph.build.bridges import _best_pair

    rng = np.random.default_rng(seed)
    n, m = rng.integers(1, 30, 2)
    arrive, leave = rng.integers(0, 50, n), rng.integers(0, 50, m)
    # few distinct costs: ties are common
    in_cost, out_cost = rng.integers(0, 4, n) / 4.0, rng.integers(0, 4, m) / 4.0
    ok = arrive[:, None] <= leave[None, :]
    got = _best_pair(arrive, in_cost, leave, out_cost)
    if not ok.any():
        assert got is None
        return
    worse = np.where(ok, np.maximum(in_cost[:, None], out_cost[None, :]), np.inf)
    i, o = np.unravel_index(int(np.argmin(worse)), worse.shape)
    assert got == (i, o, worse[i, o])
