"""mgplay's live input as a command source and its --save-script recording (no window)."""

from __future__ import annotations

import math

from game.input import InputState
from game.play.live import LiveInput, ScriptRecorder
from game.window import KeyEvent, MouseButtonEvent
from motiongraph.runtime.controller import Command
from motiongraph.sim.commands import ScriptPlayer


def test_live_input_turns_a_click_into_a_floor_point_for_one_tick():
    inputs = InputState()
    live = LiveInput(inputs, pick_floor=lambda px, py: (px / 100, py / 100))
    inputs.handle(KeyEvent("up", True), (640, 360))
    inputs.handle(MouseButtonEvent("left", True, (300, 200)), (640, 360))
    inputs.handle(MouseButtonEvent("left", False, (301, 200)), (640, 360))
    first = live.command(0.0, 0.5)
    assert first == Command(frozenset({"up"}), (3.01, 2.0), 0.5)
    assert live.command(1 / 60, 0.5).click is None


def test_only_the_controllers_keys_are_held():
    inputs = InputState()
    inputs.handle(KeyEvent("a", True), (640, 360))
    inputs.handle(KeyEvent("shift", True), (640, 360))
    assert inputs.game_keys() == {"shift"}


def test_recorder_writes_key_changes_clicks_and_camera_turns_while_steering():
    rec = ScriptRecorder()
    rec.record(0.0, Command(frozenset(), None, math.radians(10.0)))
    rec.record(0.5, Command(frozenset({"up"}), None, math.radians(10.0)))
    rec.record(1.0, Command(frozenset({"up"}), (1.5, -2.0), math.radians(12.5)))
    rec.record(1.5, Command(frozenset(), None, math.radians(40.0)))  # not steering: not saved
    script = rec.script(2.0)
    assert script.camera_heading == 10.0
    assert [e.as_json() for e in script.events] == [
        {"t": 0.5, "key": "up", "down": True},
        {"t": 1.0, "click": [1.5, -2.0]},
        {"t": 1.0, "camera_heading": 12.5},
        {"t": 1.5, "key": "up", "down": False},
    ]


def test_a_recorded_live_run_replays_the_same_commands():
    inputs = InputState()
    rec = ScriptRecorder()
    live = LiveInput(inputs, pick_floor=lambda px, py: (px / 3, py / 7), recorder=rec)
    timeline = {3: KeyEvent("up", True), 10: MouseButtonEvent("left", True, (100, 50)),
                11: MouseButtonEvent("left", False, (100, 50)), 20: KeyEvent("left", True),
                30: KeyEvent("up", False)}
    sent = []
    for tick in range(40):
        if tick in timeline:
            inputs.handle(timeline[tick], (640, 360))
        heading = rec.exact_heading(0.3 + 0.01 * tick)  # the camera swings as it follows
        sent.append(live.command(tick / 60, heading))
    player = ScriptPlayer(rec.script(40 / 60))
    replay = [player.command(tick / 60, math.radians(rec.script(1).camera_heading))
              for tick in range(40)]
    for a, b in zip(sent, replay, strict=True):
        assert a.keys == b.keys and a.click == b.click
        if a.keys & {"up", "down", "left", "right"}:
            assert a.camera_heading == b.camera_heading  # exact: the replay is tick for tick


def test_a_space_tap_between_two_ticks_is_seen_by_the_next_tick_only():
    inputs = InputState()
    inputs.handle(KeyEvent("up", True), (640, 360))
    inputs.handle(KeyEvent("space", True), (640, 360))
    inputs.handle(KeyEvent("space", False), (640, 360))
    assert inputs.game_keys() == {"up", "space"}
    assert inputs.game_keys() == {"up"}


def test_a_held_space_stays_held_after_its_press_tick():
    inputs = InputState()
    inputs.handle(KeyEvent("space", True), (640, 360))
    assert inputs.game_keys() == {"space"}
    assert inputs.game_keys() == {"space"}


def test_the_steering_frame_stands_still_while_the_same_arrows_are_held():
    inputs = InputState()
    live = LiveInput(inputs, pick_floor=lambda px, py: None)
    inputs.handle(KeyEvent("down", True), (640, 360))
    first = live.command(0.0, 0.25)
    swung = [live.command(i / 60, 0.25 + 0.05 * i).camera_heading for i in range(1, 30)]
    assert first.camera_heading == 0.25
    assert swung == [0.25] * 29  # the follow camera swings; the frame does not
    inputs.handle(KeyEvent("left", True), (640, 360))
    assert live.command(0.5, 1.0).camera_heading == 1.0  # a new set of arrows latches anew
    assert live.command(0.6, 1.5).camera_heading == 1.0


def test_the_recorder_saves_the_latched_steering_frame_once_per_change_of_arrows():
    inputs = InputState()
    rec = ScriptRecorder()
    live = LiveInput(inputs, pick_floor=lambda px, py: None, recorder=rec)
    live.command(0.0, math.radians(5.0))
    inputs.handle(KeyEvent("down", True), (640, 360))
    for tick in range(1, 20):
        live.command(tick / 60, rec.exact_heading(math.radians(10.0 + tick)))
    events = [e.as_json() for e in rec.script(1.0).events]
    assert events == [{"t": round(1 / 60, 6), "key": "down", "down": True},
                      {"t": round(1 / 60, 6), "camera_heading": 11.0}]
