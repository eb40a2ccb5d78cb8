"""Tests of motiongraph.runtime.turnbound: the least time to turn by an angle from each node,
against hand-worked answers on a small graph, and its use by A*'s inflated passes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from motiongraph.runtime.turnbound import ANGLE_BINS, HORIZON_S, turn_bounds
from tests.runtime.test_search import DUR, S
from tests.runtime.toygraph import toy_motion_graph


def turning_graph() -> object:
    """Node 0 walks straight to node 1 (no turn); node 1 turns 0.5 rad per edge on the
    spot (a loop) and walks straight back to node 0. Every edge lasts 0.25 s."""
    u = np.arange(1, S + 1) / S
    straight = np.stack([np.zeros(S), 0.3 * u], axis=1)
    still = np.zeros((S, 2))
    samples = np.stack([straight, still, straight])
    delta = np.array([[0.0, 0.0, 0.3], [0.5, 0.0, 0.0], [0.0, 0.0, 0.3]])
    return toy_motion_graph([0, 1, 1], [1, 1, 0], samples, delta, ["walk"], [0, 0, 0],
                            [0.0, 0.0, 0.0], fps=S / DUR, window=S)


def test_turning_time_counts_the_edges_needed_to_sum_the_angle():
    tb = turn_bounds(turning_graph())
    row = ANGLE_BINS + 1
    t = np.asarray(tb.time_s).reshape(-1, row)
    assert t[0, 0] == 0.0 and t[1, 0] == 0.0
    b = int(1.0 * tb.bins_per_rad)  # about 0.98 rad: two turning edges
    # from the turning node: two edges; from node 0 the straight edge first, then two
    assert t[1, b] == pytest.approx(2 * DUR)
    assert t[0, b] == pytest.approx(3 * DUR)
    # π from node 1: six edges of 0.5 rad, then 0.14 rad of the seventh, counted pro
    # rata by whole frames (3 of its 8: 3.1875 rad >= π)
    assert t[1, ANGLE_BINS] == pytest.approx(6 * DUR + 3 * DUR / S)
    assert t[1, ANGLE_BINS] <= HORIZON_S


def test_at_takes_the_slip_off_the_bearing_and_ignores_its_sign():
    tb = turn_bounds(turning_graph())
    assert tb.at(1, tb.slip * 0.9) == 0.0
    assert tb.at(1, -(1.0 + tb.slip)) == tb.at(1, 1.0 + tb.slip) == pytest.approx(2 * DUR)


def test_beyond_the_horizon_the_time_grows_at_the_top_turning_rate():
    # a graph that turns 0.05 rad per 0.25 s edge: π needs 63 edges, past the horizon
    u = np.arange(1, S + 1) / S
    samples = np.stack([np.stack([np.zeros(S), 0.3 * u], axis=1)])
    delta = np.array([[0.05, 0.0, 0.3]])
    graph = toy_motion_graph([0], [0], samples, delta, ["walk"], [0], [0.0], fps=S / DUR,
                             window=S)
    tb = turn_bounds(graph)
    rate = 0.05 / DUR
    summed = math.floor(HORIZON_S / DUR) * 0.05  # within the horizon
    want = HORIZON_S + (math.pi - summed) / rate
    assert tb.time_s[ANGLE_BINS] == pytest.approx(want, rel=1e-6)
