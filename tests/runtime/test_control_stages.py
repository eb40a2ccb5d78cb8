"""The controller's stages on their own: intent, mode, action routes, playhead pieces."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from motiongraph.core.graphschema import CLIP
from motiongraph.runtime.control.actions import action_routes, follow
from motiongraph.runtime.control.intent import Command, Intent
from motiongraph.runtime.control.mode import Idle, Mode
from motiongraph.runtime.control.planning import SliceClock
from motiongraph.runtime.control.playhead import SegmentCache
from motiongraph.runtime.controller import Controller, ControllerParams
from motiongraph.runtime.playback import (
    default_start_edge,
    edge_poses,
    edge_segment,
    place_edge,
    start_transform,
    to_world,
)

DT = 1 / 60
FAST = ControllerParams(max_expansions=200, plan_expansions=1500)


def _intent(has_jump=True, has_run=True) -> Intent:
    return Intent(0.0, halflife_s=0.15, settle_s=0.05, has_jump=has_jump, has_run=has_run)


def test_arrows_ask_for_headings_relative_to_the_camera():
    intent = _intent()
    cam = math.radians(30.0)
    reading, _ = intent.read(Command(frozenset({"left"}), None, cam), 0.0)
    assert reading.steering and reading.arrows_held
    assert math.degrees(intent.hold_heading) == pytest.approx(120.0)
    reading, _ = intent.read(Command(frozenset({"up", "down"}), None, cam), DT)
    assert reading.arrows_held and not reading.steering and reading.released


def test_a_key_the_graph_cannot_act_on_gives_one_message_once():
    intent = _intent(has_jump=False, has_run=False)
    reading, notes = intent.read(Command(frozenset({"space", "shift"})), 0.0)
    assert not reading.space_pressed and not intent.running
    assert notes == ["this graph has no jump motion: Space is ignored",
                     "this graph has no run motion: Shift is ignored"]
    intent.read(Command(), DT)
    assert intent.read(Command(frozenset({"space", "shift"})), 2 * DT)[1] == []


def test_an_input_change_settles_after_settle_s():
    intent = _intent()
    intent.read(Command(frozenset({"up"})), 1.0)
    assert not intent.settled(1.02)
    assert intent.settled(1.05)


def test_the_wanted_velocity_springs_toward_the_held_heading():
    intent = _intent()
    intent.read(Command(frozenset({"right"})), 0.0)
    for _ in range(120):
        intent.smooth(DT)
    assert intent.wanted_heading() == pytest.approx(-math.pi / 2, abs=1e-3)


def test_modes_change_with_clicks_keys_and_space(default_graph):
    ctl = Controller(default_graph, FAST, clock=lambda: 0.0)
    assert ctl.mode.mode is Mode.STEERING
    ctl.step(DT, Command(frozenset(), (0.0, 5.0)))
    assert ctl.mode.mode is Mode.GOING and ctl.target == (0.0, 5.0)
    assert ctl.wanted_heading() is None
    ctl.step(DT, Command(frozenset({"up"})))
    assert ctl.mode.mode is Mode.STEERING and ctl.target is None
    ctl.step(DT, Command(frozenset({"up", "space"})))
    assert ctl.mode.mode is Mode.JUMPING
    for _ in range(round(20 / DT)):
        ctl.step(DT, Command())
        if ctl.mode.mode is not Mode.JUMPING:
            break
    assert ctl.mode.mode is Mode.STEERING and ctl.events[-1][1] == "jump"


def test_letting_go_with_stop_on_release_stops_then_stands(default_graph):
    params = ControllerParams(max_expansions=200, plan_expansions=1500, stop_on_release=True)
    ctl = Controller(default_graph, params, clock=lambda: 0.0)
    for _ in range(60):
        ctl.step(DT, Command(frozenset({"up"})))
    ctl.step(DT, Command())
    assert ctl.mode.mode is Mode.STOPPING and ctl.mode.idle is Idle.STOPPING
    for _ in range(round(10 / DT)):
        ctl.step(DT, Command())
        if ctl.mode.mode is Mode.STANDING:
            break
    assert ctl.mode.mode is Mode.STANDING and ctl.standing
    assert [e for _, e in ctl.events] == ["standing"]


def test_action_routes_are_kept_with_the_graph_and_lead_to_a_jump(default_graph):
    a = Controller(default_graph, FAST, clock=lambda: 0.0)
    b = Controller(default_graph, FAST, clock=lambda: 0.0)
    assert a.mode.routes is b.mode.routes is action_routes(default_graph)
    routes = action_routes(default_graph)
    node = int(default_graph.arrays["edge_src"][default_start_edge(default_graph)])
    path = follow(default_graph, routes.jump_hops, node, routes.jump_edges, 10_000)
    assert path and routes.jump_edges[path[-1]]
    dst, src = default_graph.arrays["edge_dst"], default_graph.arrays["edge_src"]
    assert all(dst[e0] == src[e1] for e0, e1 in itertools.pairwise(path))


def test_the_default_start_edge_is_a_walking_clip_edge(default_graph):
    a = default_graph.arrays
    walk = default_graph.label_index("walk")
    middle = default_start_edge(default_graph)
    first = default_start_edge(default_graph, first=True)
    for e in (middle, first):
        assert a["edge_kind"][e] == CLIP and a["edge_label"][e] == walk
    assert first < middle


def test_a_placed_edge_shows_the_frames_play_walk_plays(default_graph):
    e = default_start_edge(default_graph)
    world = start_transform(default_graph, e, (1.0, 2.0), 0.7)
    placed = place_edge(default_graph, e, world, edge_segment(default_graph, e))
    root, rot = to_world(world, *edge_poses(default_graph, e))
    n = len(root)
    assert placed.roots.shape == (n + 1, 3) and placed.contacts.shape == (n + 1, 2)
    np.testing.assert_allclose(placed.roots[:n], root, atol=1e-9)
    dots = np.abs(np.sum(placed.rots[:n] * rot, axis=-1))
    np.testing.assert_allclose(dots, 1.0, atol=1e-9)  # the same rotations, up to sign


def test_the_segment_cache_drops_its_oldest_edge_when_full(default_graph):
    cache = SegmentCache(default_graph, capacity=2, switch=False)
    first = cache.get(0)
    cache.get(1)
    assert cache.get(0) is first
    cache.get(2)
    assert 0 not in cache and 1 in cache and 2 in cache


def test_the_slice_clock_counts_only_the_time_between_resume_and_pause():
    now = [10.0]
    clock = SliceClock(lambda: now[0])
    clock.resume()
    now[0] = 10.5
    clock.pause()
    now[0] = 20.0  # between slices: not counted
    assert clock() == pytest.approx(0.5)
    clock.resume()
    now[0] = 20.25
    assert clock() == pytest.approx(0.75)
