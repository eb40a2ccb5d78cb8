"""Action keys: the graph's labels beyond walk, run and jump become actions on keys 1-9.

The graph is the bundled one with its run clips called "jog" (a manifest could name them
so): jog is then not running but an action, the first one, on key "1", before the default
character's own actions (sneak, sprint, hop, ...).
"""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.runtime.control.actions import offered_actions
from motiongraph.runtime.controller import Command, Controller, ControllerParams
from motiongraph.runtime.graph import MotionGraph

FAST = ControllerParams(max_expansions=200, plan_expansions=1500)
DT = 1 / 60


@pytest.fixture(scope="module")
def jog_graph(default_graph):
    meta = dict(default_graph.meta)
    meta["labels"] = ["jog" if lb == "run" else lb for lb in meta["labels"]]
    meta["clips"] = [c | {"label": "jog" if c["label"] == "run" else c["label"]}
                     for c in meta["clips"]]
    return MotionGraph.from_arrays(default_graph.arrays, meta)


def label_now(ctl: Controller) -> str:
    return ctl.graph.labels[int(ctl.graph.arrays["edge_label"][ctl.playhead.segment.edge])]


def run_for(ctl: Controller, seconds: float, keys: set[str]) -> list[str]:
    """Step with ``keys`` held; the label of the edge playing after each step."""
    out = []
    for _ in range(round(seconds / DT)):
        ctl.step(DT, Command(frozenset(keys)))
        out.append(label_now(ctl))
    return out


def test_labels_beyond_walk_run_and_jump_are_offered_as_actions(jog_graph, default_graph):
    own = offered_actions(default_graph, 0.5)
    assert "run" not in own and "jog" not in own and "stop" not in own
    assert offered_actions(jog_graph, 0.5) == ["jog", *own]
    assert offered_actions(jog_graph, 1e6) == []  # not enough of any
    ctl = Controller(jog_graph, FAST, clock=lambda: 0.0)
    assert ctl.key_actions == ["jog", *own][:9]
    assert ctl.actions == ["walk", "jump", *ctl.key_actions]  # no run: Shift is ignored


def test_holding_an_action_key_routes_into_the_action_and_keeps_it(jog_graph):
    ctl = Controller(jog_graph, FAST, clock=lambda: 0.0)
    run_for(ctl, 2.0, {"up"})
    pressed_at = ctl.time
    labels = run_for(ctl, 6.0, {"up", "1"})
    began = [t for t, e in ctl.events if e == "action"]
    assert began and began[0] - pressed_at < 4.0
    first = labels.index("jog")
    # once there, the held key keeps the character jogging most of the time
    held = labels[first:]
    assert held.count("jog") / len(held) > 0.7
    assert ctl.mode.mode.value == "acting"


def test_letting_go_of_an_action_key_walks_again(jog_graph):
    ctl = Controller(jog_graph, FAST, clock=lambda: 0.0)
    run_for(ctl, 1.0, {"up"})
    labels = run_for(ctl, 6.0, {"up", "1"})
    assert "jog" in labels
    after = run_for(ctl, 6.0, {"up"})
    assert ctl.mode.mode.value == "steering"
    walked = after.index("walk") if "walk" in after else None
    assert walked is not None and walked * DT < 4.0
    assert after[-60:].count("jog") == 0  # the last second walks


def test_a_tapped_action_key_is_played_once_then_walking_resumes(jog_graph):
    ctl = Controller(jog_graph, FAST, clock=lambda: 0.0)
    run_for(ctl, 1.0, {"up"})
    run_for(ctl, DT, {"up", "1"})  # one tick
    labels = run_for(ctl, 10.0, {"up"})
    assert any(e == "action" for _, e in ctl.events)
    first = labels.index("jog")
    last = len(labels) - 1 - labels[::-1].index("jog")
    assert "walk" not in labels[first:last]  # one jog, not a jog, a walk and a jog again
    assert "walk" in labels[last:]
    assert ctl.mode.action is None and not ctl.mode.returning


def test_a_key_without_an_action_is_ignored_with_one_message(jog_graph):
    ctl = Controller(jog_graph, FAST, clock=lambda: 0.0)
    n = len(ctl.key_actions)
    key = str(n + 1)
    run_for(ctl, 0.5, {"up", key})
    run_for(ctl, 0.5, {"up"})
    run_for(ctl, 0.5, {"up", key})
    notes = [m for m in ctl.messages if f"key {key}" in m]
    assert notes == [f"this graph has {n} action(s): key {key} is ignored"]
    assert ctl.mode.action is None


def test_steering_while_an_action_is_held_turns_the_action(jog_graph):
    ctl = Controller(jog_graph, FAST, clock=lambda: 0.0)
    run_for(ctl, 1.0, {"up"})
    run_for(ctl, 4.0, {"up", "1"})
    h0 = ctl.pose.heading
    run_for(ctl, 4.0, {"right", "1"})
    turned = np.degrees((ctl.pose.heading - h0 + np.pi) % (2 * np.pi) - np.pi)
    assert turned < -45  # screen-right with the camera along +Z is heading -90°
