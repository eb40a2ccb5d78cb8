"""The takeoff hurry: a wanted jump plays its crouch quicker, and nothing else."""

import numpy as np
import pytest

from motiongraph.runtime.control.takeoff import LEAD_S, anticipation_frames, hurried_frames
from motiongraph.runtime.controller import Command, Controller, ControllerParams
from motiongraph.runtime.playback import switch_edges
from motiongraph.sim.quality import foot_skate

DT = 1.0 / 60.0


def _takeoff_after_space(graph, hurry: float, keys: frozenset, warm_s: float):
    """Seconds from a Space press to the first flying frame played, and the controller."""
    ctl = Controller(graph, ControllerParams(takeoff_hurry=hurry), prepare=False)
    _, flying = anticipation_frames(graph)
    t = 0.0
    while t < warm_s:
        ctl.step(DT, Command(keys, None, 0.0))
        t += DT
    s = 0.0
    while s < 8.0:
        ctl.step(DT, Command(keys | ({"space"} if s < 0.1 else frozenset()), None, 0.0))
        s += DT
        if flying[ctl.playhead.frame_index()]:
            return s, ctl
    return np.inf, ctl


def test_anticipation_is_the_grounded_jump_frames_just_before_a_flight(default_graph):
    a = default_graph.arrays
    antic, flying = anticipation_frames(default_graph)
    jump = default_graph.label_index("jump")
    assert antic.any() and flying.any()
    assert not (antic & flying).any()
    assert (a["frame_label"][antic] == jump).all()
    assert a["frame_contact"][antic].any(axis=1).all()  # a foot on the ground
    # every anticipation frame has a flight start in its clip within LEAD_S
    lead = round(LEAD_S * default_graph.fps)
    clip = a["frame_clip"]
    for f in np.flatnonzero(antic)[::7]:
        ahead = np.arange(f, min(f + lead + 3, len(clip)))
        ahead = ahead[clip[ahead] == clip[f]]
        assert flying[ahead].any(), f
    # and the clip's first frames (standing well before the crouch) are not anticipation
    first = np.flatnonzero(np.diff(clip, prepend=-1) != 0)
    starts_far = [f for f in first if a["frame_label"][f] == jump
                  and not flying[f:f + lead + 1].any()]
    assert starts_far and not antic[starts_far].any()


def test_only_stances_and_crouches_are_hurried_never_walking_or_flying(default_graph):
    a = default_graph.arrays
    hurried = hurried_frames(default_graph)
    antic, flying = anticipation_frames(default_graph)
    assert (hurried & antic).sum() == antic.sum()
    labels = {default_graph.labels[i] for i in np.unique(a["frame_label"][hurried])}
    assert labels <= {"jump", "stop"}
    assert not (hurried & flying).any()
    # the still stances: the root came in under 15 cm/s across the floor
    still = hurried & ~antic
    step = np.diff(a["frame_root"], axis=0) * default_graph.fps  # into frames 1 …
    same = a["frame_clip"][1:] == a["frame_clip"][:-1]
    idx = np.flatnonzero(still[1:] & same)
    assert len(idx) and np.hypot(step[idx, 0], step[idx, 2]).max() < 0.15


@pytest.mark.parametrize("keys", [frozenset({"up"}), frozenset()], ids=["walking", "standing"])
def test_a_hurried_takeoff_leaves_the_ground_sooner_than_the_data_timing(default_graph, keys):
    plain, _ = _takeoff_after_space(default_graph, 1.0, keys, 2.0)
    hurried, _ = _takeoff_after_space(default_graph, 1.5, keys, 2.0)
    assert np.isfinite(plain) and np.isfinite(hurried)
    # a takeoff switch plays the last 0.15-0.3 s of a crouch: a third of it is saved
    assert hurried < plain - 0.05


def test_the_hurry_plays_only_a_wanted_jumps_crouch_and_eases_back(default_graph):
    """Walking plays at the data's rate until Space, the crouch after it at 1.5 times, and
    once in the air the rate is back at exactly 1 within half a second."""
    ctl = Controller(default_graph, ControllerParams(takeoff_hurry=1.5), prepare=False)
    antic, flying = anticipation_frames(default_graph)
    rates, frames = [], []
    for i in range(int(6.0 / DT)):
        keys = {"up"} | ({"space"} if 120 <= i < 126 else set())
        ctl.step(DT, Command(frozenset(keys), None, 0.0))
        rates.append(ctl.takeoff.rate)
        frames.append(ctl.playhead.frame_index())
    rates, frames = np.array(rates), np.array(frames)
    assert np.allclose(rates[:120], 1.0)
    crouch = np.flatnonzero(antic[frames])
    assert len(crouch) and rates[crouch].max() == pytest.approx(1.5, abs=0.01)
    air = np.flatnonzero(flying[frames])
    assert len(air) and air[0] > crouch[0]
    settled = air[0] + 30
    assert (rates[settled:] == 1.0).all()
    # the rate eases: no tick changes it by more than a third of the step
    assert np.abs(np.diff(rates)).max() < 0.5 / 3 + 1e-9


def test_a_hurried_crouch_keeps_the_planted_feet_still(default_graph):
    """Foot locking holds the feet through the quicker crouch: a planted foot moves less
    than 2 cm while the anticipation plays hurried."""
    ctl = Controller(default_graph, ControllerParams(takeoff_hurry=1.5), prepare=False)
    antic, _ = anticipation_frames(default_graph)
    feet = default_graph.arrays["leg_chains"][:, -1]
    spots: dict[int, list] = {0: [], 1: []}
    for i in range(int(5.0 / DT)):
        keys = {"space"} if 60 <= i < 66 else set()
        pose = ctl.step(DT, Command(frozenset(keys), None, 0.0))
        if antic[ctl.playhead.frame_index()] and ctl.takeoff.rate > 1.4:
            for side in (0, 1):
                if pose.contacts is not None and pose.contacts[side]:
                    spots[side].append(pose.positions[feet[side], [0, 2]])
    moved = [np.ptp(np.array(s), axis=0).max() for s in spots.values() if len(s) > 2]
    assert moved and max(moved) < 0.02


def test_takeoff_hurry_outside_one_to_three_is_refused():
    for bad in (0.5, 3.5, float("nan")):
        with pytest.raises(ValueError, match="takeoff_hurry"):
            ControllerParams(takeoff_hurry=bad)


def test_space_while_walking_leaves_the_ground_within_a_few_tenths(default_graph):
    """Takeoff switches go from walking straight into a jump's push off: over presses at
    eight phases of the gait the first flying frame comes 0.6 s after Space at the median
    (1.1 s before the switches) and within 1 s at worst, in the simulation's time."""
    took = []
    for k in range(8):
        took.append(_takeoff_after_space(default_graph, 1.5, frozenset({"up"}), 2.5 + k / 8)[0])
    assert np.median(took) <= 0.6 and max(took) <= 1.0, took


def test_a_takeoff_switch_decays_the_pose_difference_instead_of_cutting(default_graph):
    """At a switch the destination's first pose can be far from the pose shown; the shown
    joints still move no more in that tick than walking moves them (inertialization)."""
    switch = switch_edges(default_graph)
    at_switch, worst_walk, gaps = [], 0.0, []
    for k in range(6):
        ctl = Controller(default_graph, ControllerParams(), prepare=False)
        press = int((2.5 + k / 6) / DT)
        prev = prev_root = None
        for i in range(press + int(2.0 / DT)):
            keys = {"up"} | ({"space"} if press <= i < press + 6 else set())
            edge_before = ctl.playhead.segment.edge
            pose = ctl.step(DT, Command(frozenset(keys), None, 0.0))
            e = ctl.playhead.segment.edge
            if prev is not None:
                step = float(np.linalg.norm(pose.positions - prev, axis=1).max())
                if e != edge_before and switch[e]:
                    at_switch.append(step)
                    # the destination's own root where the switch went on, against the last
                    # root shown
                    gaps.append(float(np.linalg.norm(ctl.playhead.segment.roots[0]
                                                     - prev_root)))
                elif i < press:
                    worst_walk = max(worst_walk, step)
            prev, prev_root = pose.positions.copy(), pose.root.copy()
    assert at_switch, "no takeoff switch was played"
    assert max(at_switch) <= worst_walk
    assert max(gaps) > 0.02  # there was a difference to hide


def test_a_takeoff_switch_plays_its_crouch_hurried(default_graph):
    """A switch plays its destination's frames alone, so a wanted jump hurries them."""
    switch = switch_edges(default_graph)
    seen = []
    ctl = Controller(default_graph, ControllerParams(takeoff_hurry=1.5), prepare=False)
    for i in range(int(5.0 / DT)):
        keys = {"up"} | ({"space"} if 150 <= i < 156 else set())
        ctl.step(DT, Command(frozenset(keys), None, 0.0))
        if switch[ctl.playhead.segment.edge]:
            seen.append(ctl.takeoff.rate)
    assert seen and max(seen) == pytest.approx(1.5, abs=0.01)


def test_planted_feet_stay_put_through_a_takeoff_switch(default_graph):
    """A foot planted at the switch stays locked while the body crouches over it, and a
    foot in the air lands before it plants: over presses at six phases of the gait the
    planted toes slide under 1.5 cm/s on average in the 2 s after Space (a switch whose
    feet plant at once, where they were, and unlock at the usual 20 cm slid up to 10 cm/s;
    walking alone is about 0.2 cm/s)."""
    toes = default_graph.arrays["leg_chains"][:, 3]
    skate = []
    for k in range(6):
        ctl = Controller(default_graph, ControllerParams(), prepare=False)
        press = int((2.5 + k / 6) / DT)
        positions, contacts = [], []
        for i in range(press + int(2.0 / DT)):
            keys = {"up"} | ({"space"} if press <= i < press + 6 else set())
            pose = ctl.step(DT, Command(frozenset(keys), None, 0.0))
            if i >= press:
                positions.append(pose.positions.copy())
                contacts.append(pose.contacts.copy())
        skate.append(foot_skate(np.array(positions), 1 / DT, toes, np.array(contacts)))
    assert max(skate) < 1.5, skate
