"""The gamepad: pygame's joystick and controller events to pad events, and the stick as a
steering command in any direction (game.events, game.play.gamepad, game.play.live)."""

from __future__ import annotations

import math

import pytest

from game.events import EventTranslator, GamepadAxisEvent, GamepadButtonEvent
from game.input import InputState
from game.play.gamepad import Gamepad, GamepadParams
from game.play.live import LiveInput, ScriptRecorder
from motiongraph.sim.commands import ScriptPlayer

SIZE = (640, 360)


@pytest.fixture(scope="module")
def pg():
    import os

    os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
    import pygame

    return pygame


def test_joystick_events_become_named_axes_and_buttons(pg):
    tr = EventTranslator(pg)
    ev = pg.event.Event
    assert tr.translate(ev(pg.JOYAXISMOTION, joy=0, instance_id=3, axis=0, value=-0.5)) == [
        GamepadAxisEvent("left_x", -0.5, 3)]
    assert tr.translate(ev(pg.JOYAXISMOTION, joy=0, instance_id=3, axis=4, value=1.0)) == [
        GamepadAxisEvent("right_y", 1.0, 3)]
    assert tr.translate(ev(pg.JOYBUTTONDOWN, joy=0, instance_id=3, button=0)) == [
        GamepadButtonEvent("a", True, 3)]
    assert tr.translate(ev(pg.JOYBUTTONUP, joy=0, instance_id=3, button=7)) == [
        GamepadButtonEvent("start", False, 3)]


def test_controller_events_use_sdls_layout_and_scale_to_one(pg):
    tr = EventTranslator(pg)
    ev = pg.event.Event
    assert tr.translate(ev(pg.CONTROLLERAXISMOTION, instance_id=1, axis=2, value=32767)) == [
        GamepadAxisEvent("right_x", 1.0, 1)]
    assert tr.translate(ev(pg.CONTROLLERAXISMOTION, instance_id=1, axis=1,
                           value=-32768)) == [GamepadAxisEvent("left_y", -1.0, 1)]
    assert tr.translate(ev(pg.CONTROLLERBUTTONDOWN, instance_id=1, button=6)) == [
        GamepadButtonEvent("start", True, 1)]


def test_a_pad_sending_controller_events_is_not_read_twice_through_its_joystick(pg):
    tr = EventTranslator(pg)
    tr.controllers.add(1)
    assert tr.translate(pg.event.Event(pg.JOYAXISMOTION, joy=0, instance_id=1, axis=0,
                                       value=0.7)) == []


def _wrap(a: float) -> float:
    """An angle in [-pi, pi), radians."""
    return (a + math.pi) % (2 * math.pi) - math.pi


def _pad(**axes: float) -> Gamepad:
    pad = Gamepad()
    for name, value in axes.items():
        pad.handle(GamepadAxisEvent(name, value))
    return pad


def test_a_centred_stick_inside_its_dead_zone_steers_nothing():
    pad = _pad(left_x=0.1, left_y=-0.15)
    assert pad.steering() is None
    assert pad.game_keys() == frozenset()


@pytest.mark.parametrize(("x", "y", "deg"), [(0, -1, 0), (-1, 0, 90), (1, 0, -90),
                                             (0, 1, 180), (-0.7, -0.7, 45)])
def test_stick_angles_follow_the_heading_convention(x, y, deg):
    angle, tilt = _pad(left_x=x, left_y=y).steering()
    assert _wrap(angle - math.radians(deg)) == pytest.approx(0.0, abs=1e-9)
    assert tilt == pytest.approx(min(1.0, (math.hypot(x, y) - 0.2) / 0.8))


def test_a_small_tilt_walks_and_a_full_tilt_runs():
    assert _pad(left_y=-0.6).game_keys() == {"up"}
    assert _pad(left_y=-1.0).game_keys() == {"up", "shift"}


def test_the_right_stick_orbits_at_its_rate_in_mouse_pixels():
    pad = _pad(right_x=1.0)
    dx, dy = pad.orbit_pixels(0.5, radians_per_pixel=0.006)
    assert dx * 0.006 == pytest.approx(math.radians(150.0) * 0.5)
    assert dy == 0.0
    assert _pad(right_x=0.1).orbit_pixels(0.5, 0.006) is None


def test_gamepad_params_refuse_a_run_tilt_inside_the_dead_zone():
    with pytest.raises(ValueError, match="dead_zone"):
        GamepadParams(dead_zone=0.5, run_tilt=0.4)


def test_the_south_button_is_a_latched_space_press_and_start_pauses():
    inputs = InputState()
    assert inputs.handle(GamepadButtonEvent("a", True), SIZE) is None
    inputs.handle(GamepadButtonEvent("a", False), SIZE)
    assert inputs.game_keys() == {"space"}  # pressed and let go between two ticks
    assert inputs.game_keys() == frozenset()
    assert inputs.handle(GamepadButtonEvent("start", True), SIZE) == "pause"


def test_the_stick_steers_up_in_the_frame_latched_at_its_tilt_turned_by_its_angle():
    inputs = InputState()
    live = LiveInput(inputs, pick_floor=lambda px, py: None)
    inputs.handle(GamepadAxisEvent("left_x", -1.0), SIZE)  # full left
    first = live.command(0.0, camera_heading=0.3)
    assert first.keys == {"up", "shift"}
    assert first.camera_heading == pytest.approx(0.3 + math.pi / 2)
    # the camera swings behind the character; the frame stays; the stick turns it
    inputs.handle(GamepadAxisEvent("left_x", 0.0), SIZE)
    inputs.handle(GamepadAxisEvent("left_y", 0.5), SIZE)  # half down: walk toward the camera
    later = live.command(1 / 60, camera_heading=1.2)
    assert later.keys == {"up"}
    assert _wrap(later.camera_heading - (0.3 + math.pi)) == pytest.approx(0.0, abs=1e-9)
    # centred: no steering, the frame is the camera again
    inputs.handle(GamepadAxisEvent("left_y", 0.0), SIZE)
    assert live.command(2 / 60, camera_heading=1.2).camera_heading == 1.2


def test_arrow_keys_win_over_the_stick():
    from game.window import KeyEvent

    inputs = InputState()
    live = LiveInput(inputs, pick_floor=lambda px, py: None)
    inputs.handle(GamepadAxisEvent("left_x", 1.0), SIZE)
    inputs.handle(KeyEvent("left", True), SIZE)
    cmd = live.command(0.0, camera_heading=0.5)
    assert cmd.keys == {"left"} and cmd.camera_heading == 0.5


def test_a_run_steered_with_the_stick_and_saved_replays_the_same_commands():
    inputs = InputState()
    rec = ScriptRecorder()
    live = LiveInput(inputs, pick_floor=lambda px, py: None, recorder=rec)
    sent = []
    for tick in range(60):
        if tick == 5:
            inputs.handle(GamepadAxisEvent("left_x", 0.6), SIZE)
        if 20 <= tick < 40:
            inputs.handle(GamepadAxisEvent("left_y", -0.03 * (tick - 20)), SIZE)
        if tick == 45:
            inputs.handle(GamepadAxisEvent("left_x", 0.0), SIZE)
            inputs.handle(GamepadAxisEvent("left_y", 0.0), SIZE)
        sent.append(live.command(tick / 60, rec.exact_heading(0.2 + 0.01 * tick)))
    player = ScriptPlayer(rec.script(1.0))
    for tick, cmd in enumerate(sent):
        replayed = player.command(tick / 60, rec.exact_heading(0.2 + 0.01 * tick))
        assert replayed.keys == cmd.keys
        if cmd.keys:
            assert replayed.camera_heading == pytest.approx(cmd.camera_heading, abs=1e-9)


def test_escape_asks_to_go_back_and_the_window_closing_quits():
    from game.window import KeyEvent, QuitEvent

    inputs = InputState()
    assert inputs.handle(KeyEvent("escape", True), SIZE) == "back"
    assert inputs.handle(KeyEvent("f11", True), SIZE) == "fullscreen"
    assert inputs.handle(QuitEvent(), SIZE) == "quit"


def test_the_held_key_indicator_names_keys_in_a_fixed_order_and_the_stick():
    from game.window import KeyEvent

    inputs = InputState()
    for k in ("up", "shift", "a"):
        inputs.handle(KeyEvent(k, True), SIZE)
    inputs.handle(GamepadAxisEvent("left_x", -1.0), SIZE)
    assert inputs.held_names() == ["Shift", "Up", "stick +90° 100%"]
