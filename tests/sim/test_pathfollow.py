"""Path following on paths with sharp corners (issue 15): every controller keeps the
issue's target on a 90° square and a 45° zigzag on the bundled graph, without more foot
skate than the pure graph walk; the default controller, and the errors of a bad one."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core.errors import BuildError
from motiongraph.core.fk import forward_kinematics
from motiongraph.runtime.assist import AssistParams
from motiongraph.sim.pathfollow import CONTROLS, follow_path, has_walking_policy, lookahead_distance
from motiongraph.sim.pathsets import square, zigzag
from motiongraph.sim.quality import foot_skate

#: The issue's targets, metres (path error matched by arc length).
TARGET_RMS_M = 0.10
TARGET_MAX_M = 0.30


@pytest.mark.parametrize("control", CONTROLS)
@pytest.mark.parametrize(("name", "points"), [("square 4 m, 90° corners", square(4.0)),
                                              ("zigzag 45°, 3 m legs", zigzag(45, 3.0))])
def test_every_controller_follows_sharp_corners_within_the_target(default_graph, control,
                                                                  name, points):
    motion, info = follow_path(default_graph, points, control=control)
    assert info["control"] == control
    assert info["reached"], name
    assert info["rms_m"] <= TARGET_RMS_M, (name, info["rms_m"])
    assert info["max_m"] <= TARGET_MAX_M, (name, info["max_m"])
    # it walked the whole path: about its length at a walk, not cut short
    assert motion.duration > 0.6 * (len(points) - 1) * np.hypot(*(points[1] - points[0]))


def test_following_the_square_skates_no_more_than_the_pure_graph_walk(default_graph):
    """The assist turns at 180°/s about the planted foot: the toes slide no more than in
    the graph's own walk (which the policy's tighter corners do not change)."""
    pts = square(4.0)
    toes = np.asarray(default_graph.arrays["leg_chains"])[:, 3]
    motion, _ = follow_path(default_graph, pts)
    pure, _ = follow_path(default_graph, pts, control="search", assist=AssistParams(0.0))
    skate = foot_skate(forward_kinematics(motion)[0], motion.fps, toes)
    pure_skate = foot_skate(forward_kinematics(pure)[0], pure.fps, toes)
    assert skate <= 1.1 * pure_skate


def test_the_default_control_is_the_policy_where_the_graph_has_one(default_graph, bare_graph):
    pts = np.array([[0.0, 0.0], [0.0, 3.0]])
    assert has_walking_policy(default_graph) and not has_walking_policy(bare_graph)
    assert follow_path(default_graph, pts)[1]["control"] == "policy"
    assert follow_path(bare_graph, pts)[1]["control"] == "search"


@pytest.mark.parametrize("control", ["policy", "hybrid"])
def test_the_policy_on_a_graph_without_policies_is_a_build_error(bare_graph, control):
    with pytest.raises(BuildError, match="no baked walking policy"):
        follow_path(bare_graph, np.array([[0.0, 0.0], [0.0, 3.0]]), control=control)


def test_an_unknown_control_is_refused(default_graph):
    with pytest.raises(ValueError, match="policy, search, hybrid"):
        follow_path(default_graph, np.array([[0.0, 0.0], [0.0, 3.0]]), control="astar")


@pytest.mark.parametrize(("where", "expected"), [
    ((0.0, 1.8), 0.5 + 2.0 * 0.2),   # 0.2 m behind its reference point (0, 2)
    ((0.0, 2.05), 0.5 - 2.0 * 0.05),  # 0.05 m ahead
    ((0.3, 2.0), 0.5),               # beside it: the lag is along the tangent only
    ((0.0, 2.5), 0.3),               # far ahead: the shortest look-ahead
    ((0.0, 1.0), 1.5),               # far behind: the longest
])
def test_the_look_ahead_grows_with_the_lag_behind_the_arc_length_reference(where, expected):
    pts = np.array([[0.0, 0.0], [0.0, 10.0]])
    arc = np.array([0.0, 10.0])
    got = lookahead_distance(pts, arc, np.array(where), 2.0, 0.5, 2.0, (0.3, 1.5))
    assert got == pytest.approx(expected)


def test_the_lag_is_measured_along_the_tangent_after_a_corner():
    """Past the corner of (0, 0) → (0, 2) → (2, 2) the tangent is +x: a character at
    (0.8, 2) with 3 m walked is 0.2 m behind its reference (1, 2)."""
    pts = np.array([[0.0, 0.0], [0.0, 2.0], [2.0, 2.0]])
    arc = np.array([0.0, 2.0, 4.0])
    got = lookahead_distance(pts, arc, np.array([0.8, 2.0]), 3.0, 0.5, 2.0, (0.3, 1.5))
    assert got == pytest.approx(0.9)
