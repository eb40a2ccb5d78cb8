"""Takeoff switches: transitions from walking, running, stopping and a jump's stance straight
into a jump's push off, baked as switches, and old graph files without them."""

from __future__ import annotations

import numpy as np

from motiongraph.build.bridges import (
    LATE_MAX_S,
    LATE_MIN_S,
    RUNUP_MIN_S,
    TAKEOFF_FROM,
    TAKEOFF_S,
)
from motiongraph.build.takeoffs import SWITCH_MAX_M
from motiongraph.runtime.graph import MotionGraph


def test_switches_go_from_walking_running_or_stopping_into_a_jumps_push_off(default_graph):
    g = default_graph
    a = g.arrays
    switch = np.asarray(a["trans_switch"])
    assert switch.sum() >= 50  # every sixth of a second of walking that has one
    src, dst = a["trans_src"][switch], a["trans_dst"][switch]
    labels = np.asarray(g.labels)
    # from walking, running or stopping, or from a jump clip's stance: grounded, and more
    # than TAKEOFF_S before a flight in its clip
    assert set(labels[a["frame_label"][src]]) <= set(TAKEOFF_FROM) | {"jump"}
    # into a jump's crouch, or into the run-up of a running jump (labelled as the run it is)
    into = labels[a["frame_label"][dst]]
    assert "jump" in set(into) and set(into) <= {"jump"} | set(TAKEOFF_FROM)
    assert "run" in set(into)  # the default character's running jump (CMU 127_25)
    jump_air = ~a["frame_contact"].any(axis=1) & (a["frame_label"] == g.label_index("jump"))
    for f in src[labels[a["frame_label"][src]] == "jump"]:
        ahead = np.arange(f, min(f + round(TAKEOFF_S * g.fps) + 1, len(jump_air)))
        ahead = ahead[a["frame_clip"][ahead] == a["frame_clip"][f]]
        assert a["frame_contact"][f].any()
        assert not any(jump_air[i:i + 3].all() for i in ahead[:-2])
    assert (a["trans_cost"][switch] < SWITCH_MAX_M).all()
    # the flight starts LATE_MIN_S (from a run-up RUNUP_MIN_S) to LATE_MAX_S after the frame
    # a switch goes on from
    jump = g.label_index("jump")
    air = ~a["frame_contact"].any(axis=1) & (a["frame_label"] == jump)
    clip = a["frame_clip"]
    for d in dst:
        f = int(d)
        while not (air[f:f + 3].all() and (clip[f:f + 3] == clip[d]).all()):
            f += 1
            assert clip[f] == clip[d], "no flight after the switch in its clip"
        least = LATE_MIN_S if labels[a["frame_label"][d]] == "jump" else RUNUP_MIN_S
        assert least - 1.5 / g.fps <= (f - d) / g.fps <= LATE_MAX_S + 1.5 / g.fps
    # no other transition is a switch: the crossfades stay crossfades
    assert not switch[a["trans_cost"] < 0.02].any()


def test_a_graph_file_without_switches_loads_with_every_transition_crossfaded(default_graph):
    arrays = {k: v for k, v in default_graph.arrays.items() if k != "trans_switch"}
    old = MotionGraph.from_arrays(arrays, default_graph.meta, "old.bin")
    assert old.arrays["trans_switch"].dtype == bool
    assert len(old.arrays["trans_switch"]) == len(old.arrays["trans_src"])
    assert not old.arrays["trans_switch"].any()
