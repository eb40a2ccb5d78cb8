"""The screen says what state mgplay is in: in a real window under Xvfb with real key presses,
mouse drags and wheel clicks (xdotool), checked in the log and in the pixels."""

from __future__ import annotations

import time

import numpy as np
import pytest

from tests.game.test_play_window import App, _sim_time_past, _wait_until

pytestmark = pytest.mark.gui


@pytest.fixture()
def app(xvfb, default_graph_path, tmp_path):
    a = App(xvfb, default_graph_path, tmp_path)
    yield a
    a.stop()


def _amber(img: np.ndarray) -> np.ndarray:
    """Pixels of the HUD's badge fill (255, 190, 60): nothing else in the scene is amber."""
    rgb = img.astype(int)
    return (rgb[..., 0] > 235) & (np.abs(rgb[..., 1] - 190) < 20) & (rgb[..., 2] < 100)


def _badge_pixels(app: App, path) -> int:
    """Amber pixels in the band at the top centre where the badges are drawn."""
    img = app.screenshot(path)
    w = img.shape[1]
    return int(_amber(img[:60, w // 5: 4 * w // 5]).sum())


def _keys(app: App, *names: str) -> None:
    app.xdo("windowfocus", "--sync", app.wid)
    for name in names:
        app.xdo("key", name)
        time.sleep(0.15)


def _settle(seconds: float = 0.6) -> None:
    time.sleep(seconds)  # a few frames for the game to draw what it was told


def test_pause_slow_time_and_a_free_camera_are_each_shown_on_screen(app, tmp_path):
    app.wait_ticks(60)
    assert _badge_pixels(app, tmp_path / "playing.png") == 0
    _keys(app, "p")
    _settle()
    assert _badge_pixels(app, tmp_path / "paused.png") > 1000
    n = len(app.records())
    time.sleep(1.0)
    assert len(app.records()) - n <= 1, "the game ran on while paused"
    _keys(app, "p")
    _settle()
    assert _badge_pixels(app, tmp_path / "resumed.png") == 0
    # three times slower by half: 1/8 of the wall clock, with a badge saying so
    _keys(app, "bracketleft", "bracketleft", "bracketleft")
    _settle()
    t0, wall0 = app.records()[-1]["t"], time.time()
    time.sleep(4.0)
    rate = (app.records()[-1]["t"] - t0) / (time.time() - wall0)
    assert 1 / 16 < rate < 1 / 6, f"simulated seconds per wall second {rate:.3f}"
    assert _badge_pixels(app, tmp_path / "slow.png") > 1000
    _keys(app, "bracketright", "bracketright", "bracketright")
    _settle()
    assert _badge_pixels(app, tmp_path / "normal.png") == 0
    # a middle-drag pans, which frees the camera: the log and a badge say so
    app.xdo("mousemove", "--window", app.wid, "640", "500")
    app.xdo("mousedown", "2")
    for _ in range(10):
        app.xdo("mousemove_relative", "--", "12", "4")
        time.sleep(0.03)
    app.xdo("mouseup", "2")
    n = len(app.records())
    recs = _wait_until(app, lambda recs: len(recs) > n + 10)
    assert recs[-1]["camera_follow"] is False
    assert _badge_pixels(app, tmp_path / "free.png") > 1000
    _keys(app, "f")
    n = len(app.records())
    recs = _wait_until(app, lambda recs: len(recs) > n + 10)
    assert recs[-1]["camera_follow"] is True
    assert app.stop() == 0


def test_r_puts_the_camera_back_with_the_character(app):
    app.hold("Up", 1.5)
    app.xdo("mousemove", "--window", app.wid, "640", "400")
    app.xdo("mousedown", "3")  # right-drag: orbit (yaw and pitch)
    for _ in range(10):
        app.xdo("mousemove_relative", "--", "15", "8")
        time.sleep(0.03)
    app.xdo("mouseup", "3")
    for _ in range(5):
        app.xdo("click", "4")  # wheel: zoom in
    app.xdo("mousedown", "2")  # middle-drag: pan, free camera
    for _ in range(5):
        app.xdo("mousemove_relative", "--", "10", "0")
        time.sleep(0.03)
    app.xdo("mouseup", "2")
    n = len(app.records())
    moved = _wait_until(app, lambda recs: len(recs) > n + 20)[-1]
    assert moved["camera_follow"] is False
    assert moved["camera_pitch"] > 20.0 and moved["camera_distance"] < 3.0
    _keys(app, "r")
    recs = _wait_until(app, _sim_time_past(0.0))
    n = len(recs)
    recs = _wait_until(app, lambda recs: len(recs) > n + 20)
    reset = next(r for r in recs[n - 1:] if abs(r["root"][0]) + abs(r["root"][2]) < 0.5)
    last = recs[-1]
    assert reset["camera_follow"] is True and last["camera_follow"] is True
    assert last["camera_pitch"] == pytest.approx(17.0)
    assert last["camera_distance"] == pytest.approx(5.0)
    assert app.stop() == 0


def test_esc_closes_the_help_first_and_the_game_waits_under_it(app):
    app.wait_ticks(60)
    _keys(app, "h")
    _settle()
    n = len(app.records())
    time.sleep(1.5)
    assert len(app.records()) - n <= 1, "the game ran on under the help"
    _keys(app, "Escape")
    time.sleep(1.0)
    assert app.proc.poll() is None, "Esc with the help open quit the game"
    n = len(app.records())
    _wait_until(app, lambda recs: len(recs) > n + 30, timeout=60)  # and it plays again
    _keys(app, "Escape")
    assert app.proc.wait(timeout=30) == 0


def test_f11_toggles_fullscreen_and_back(xvfb, default_graph_path, tmp_path):
    a = App(xvfb, default_graph_path, tmp_path, ("--size", "640x360"))
    try:
        assert a.records()[-1]["size"] == [640, 360]
        _keys(a, "F11")
        _wait_until(a, lambda recs: recs[-1]["size"] == [1280, 720], timeout=30)
        _keys(a, "F11")
        _wait_until(a, lambda recs: recs[-1]["size"] == [640, 360], timeout=30)
    finally:
        assert a.stop() == 0


def _key_caps(img: np.ndarray) -> int:
    """Near-white key-cap pixels in the bottom-left corner, where held keys are shown."""
    corner = img[-70:, :260].astype(int)
    return int(((corner > 228).all(axis=-1)
                & (np.abs(corner[..., 2] - corner[..., 0]) < 16)).sum())


def test_held_keys_are_shown_while_held(app, tmp_path):
    app.wait_ticks(30)
    idle = _key_caps(app.screenshot(tmp_path / "none.png"))
    app.xdo("windowfocus", "--sync", app.wid)
    app.xdo("keydown", "Up")
    app.xdo("keydown", "shift")
    _settle()
    held = _key_caps(app.screenshot(tmp_path / "held.png"))
    app.xdo("keyup", "shift")
    app.xdo("keyup", "Up")
    _settle()
    released = _key_caps(app.screenshot(tmp_path / "released.png"))
    assert held > idle + 500 and held > released + 500
    assert app.stop() == 0
