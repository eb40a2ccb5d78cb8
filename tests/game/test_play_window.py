"""mgplay in a real window under Xvfb, driven with real key presses and clicks (xdotool),
and mgplay's offscreen mode. These are the tests a person would accept: they look at the
log and at the pixels, not at internals."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from motiongraph.core.fk import forward_kinematics
from motiongraph.mocap.bvh import read_bvh

pytestmark = pytest.mark.gui


class App:
    """A running mgplay under Xvfb, found by its PID."""

    def __init__(self, display: str, graph: Path, tmp: Path, extra: tuple[str, ...] = ()) -> None:
        self.env = dict(os.environ, DISPLAY=display, SDL_AUDIODRIVER="dummy",
                        PYGAME_HIDE_SUPPORT_PROMPT="1")
        for k in ("SDL_VIDEODRIVER", "PYOPENGL_PLATFORM"):
            self.env.pop(k, None)
        self.log = tmp / "play.jsonl"
        self.record = tmp / "play.bvh"
        self.stderr = open(tmp / "stderr.txt", "w")  # closed in stop()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "game.play.main", str(graph), "--log", str(self.log),
             "--record", str(self.record), *extra],
            env=self.env, stdout=subprocess.DEVNULL, stderr=self.stderr,
        )
        self.xdo("search", "--sync", "--onlyvisible", "--pid", str(self.proc.pid), timeout=60)
        # SDL may re-create its window while setting up GL (e.g. falling back from
        # multisampling), so look the window up again once the game loop is ticking
        self.wait_ticks(30)
        out = self.xdo("search", "--sync", "--onlyvisible", "--pid", str(self.proc.pid))
        self.wid = out.split()[-1]
        self.xdo("windowfocus", "--sync", self.wid)

    def xdo(self, *args: str, timeout: float = 20) -> str:
        return subprocess.run(["xdotool", *args], env=self.env, capture_output=True, text=True,
                              timeout=timeout, check=True).stdout

    def records(self) -> list[dict]:
        if not self.log.exists():
            return []
        lines = self.log.read_text().splitlines()
        out = []
        for line in lines:
            try:
                out.append(json.loads(line))
            except json.JSONDecodeError:  # the line being written
                break
        return out

    def wait_ticks(self, n: int, timeout: float = 60) -> None:
        t0 = time.time()
        while len(self.records()) < n:
            assert self.proc.poll() is None, "mgplay exited early"
            assert time.time() - t0 < timeout, "mgplay does not advance"
            time.sleep(0.1)

    def hold(self, key: str, seconds: float) -> tuple[int, int]:
        before = len(self.records())
        # real key presses (XTEST) to the focused window; --window would send synthetic
        # events, which SDL ignores
        self.xdo("windowfocus", "--sync", self.wid)
        self.xdo("keydown", key)
        time.sleep(seconds)
        self.xdo("keyup", key)
        return before, len(self.records())

    def screenshot(self, path: Path) -> np.ndarray:
        subprocess.run(["import", "-window", self.wid, str(path)], env=self.env, check=True,
                       timeout=30)
        import pygame

        surf = pygame.image.load(str(path))
        return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2))

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.xdo("windowfocus", "--sync", self.wid)
            self.xdo("key", "Escape")
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
        self.stderr.close()
        return self.proc.returncode


@pytest.fixture()
def app(xvfb, default_graph_path, tmp_path):
    a = App(xvfb, default_graph_path, tmp_path)
    yield a
    a.stop()


def _project(rec: dict, points: np.ndarray) -> np.ndarray:
    """World points to window pixels (origin top-left) with the logged matrices."""
    view = np.array(rec["view"]).reshape(4, 4)
    proj = np.array(rec["proj"]).reshape(4, 4)
    w, h = rec["size"]
    hom = np.c_[points, np.ones(len(points))] @ (proj @ view).T
    ndc = hom[:, :3] / hom[:, 3:4]
    return np.c_[(ndc[:, 0] + 1) / 2 * w, (1 - ndc[:, 1]) / 2 * h]


def _floor_point(rec: dict, px: float, py: float) -> tuple[float, float]:
    """Cast the ray through pixel (px, py) onto y = 0, independently of the game's code."""
    view = np.array(rec["view"]).reshape(4, 4)
    proj = np.array(rec["proj"]).reshape(4, 4)
    w, h = rec["size"]
    ndc = np.array([2 * px / w - 1, 1 - 2 * py / h])
    inv = np.linalg.inv(proj @ view)
    near = inv @ np.array([*ndc, -1.0, 1.0])
    far = inv @ np.array([*ndc, 1.0, 1.0])
    near, far = near[:3] / near[3], far[:3] / far[3]
    t = near[1] / (near[1] - far[1])
    hit = near + t * (far - near)
    return float(hit[0]), float(hit[2])


def _character_mask(img: np.ndarray) -> np.ndarray:
    """Pixels of the figure: saturated warm colours (floor is grey, sky is blue-white)."""
    rgb = img.astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > 120) & (r - b > 60) & (r - g > 25)


def test_up_walks_away_from_the_camera_and_right_turns_right_on_screen(app):
    a0, a1 = app.hold("Up", 2.0)
    b0, b1 = app.hold("Right", 2.0)
    app.wait_ticks(b1 + 30)
    recs = app.records()
    start, after_up = recs[a0], recs[a1]
    cam = math.radians(start["camera_heading"])
    forward = np.array([math.sin(cam), math.cos(cam)])
    moved = np.array(after_up["root"])[[0, 2]] - np.array(start["root"])[[0, 2]]
    assert moved @ forward > 0.8, f"moved {moved} along camera forward {forward}"
    # turning right on screen: heading decreases (screen-right is heading - 90° here)
    h0 = recs[b0]["heading"]
    h1 = recs[min(b1 + 30, len(recs) - 1)]["heading"]
    turned = (h1 - h0 + 180) % 360 - 180
    assert turned < -20, f"heading changed by {turned}°"
    assert app.stop() == 0


def test_a_click_on_the_floor_sends_the_character_to_the_point_the_pixel_shows(app):
    rec = app.records()[-1]
    w, h = rec["size"]
    root = np.array(rec["root"])[[0, 2]]
    # a floor pixel right of centre whose floor point is 2.5 to 5 m from the character
    px = int(w * 0.6)
    for py in range(int(h * 0.95), int(h * 0.3), -5):
        expected = _floor_point(rec, px, py)
        if 2.5 < np.hypot(*(np.array(expected) - root)) < 5.0:
            break
    else:
        pytest.fail("no floor pixel 2.5 to 5 m from the character")
    app.xdo("mousemove", "--window", app.wid, str(px), str(py), "click", "1")
    t0 = time.time()
    reached = None
    while time.time() - t0 < 60:
        recs = app.records()
        clicked = [r for r in recs if "click" in r]
        if clicked:
            got = clicked[0]["click"]
            # the game cast the ray from the camera of its own frame; allow for a few
            # frames of camera motion between the log line and the click
            assert np.hypot(got[0] - expected[0], got[1] - expected[1]) < 0.5
            after = recs[recs.index(clicked[0]):]
            d = [np.hypot(r["root"][0] - got[0], r["root"][2] - got[1]) for r in after]
            if min(d) <= 0.5:
                reached = min(d)
                break
        time.sleep(0.5)
    assert reached is not None, "the character did not reach the clicked point within 60 s"
    # and it stops there: it stands (idles) at the point until new input
    t0 = time.time()
    while time.time() - t0 < 30:
        recs = app.records()
        idle = [i for i, r in enumerate(recs) if r["gait"] == "idle"]
        if idle and len(recs) - idle[0] > 120:
            break
        time.sleep(0.5)
    else:
        pytest.fail("the character did not stand at the clicked point")
    for r in recs[idle[0]:]:
        assert r["gait"] == "idle"
        assert np.hypot(r["root"][0] - got[0], r["root"][2] - got[1]) <= 0.5


def test_the_character_is_drawn_where_its_projected_joints_are(app, tmp_path):
    app.hold("Up", 1.0)
    app.xdo("key", "p")  # pause: the frame stays the last tick's pose
    time.sleep(1.0)
    img = app.screenshot(tmp_path / "shot.png")
    rec = app.records()[-1]
    joints = np.array(rec["joints"])
    pix = _project(rec, joints)
    mask = _character_mask(img)
    h, w = mask.shape
    hits = 0
    for x, y in pix:
        xi, yi = round(x), round(y)
        if 0 <= xi < w and 0 <= yi < h:
            win = mask[max(0, yi - 5) : yi + 6, max(0, xi - 5) : xi + 6]
            hits += bool(win.any())
    assert hits >= 0.8 * len(pix)
    # and nowhere far from the figure
    lo, hi = pix.min(axis=0) - 60, pix.max(axis=0) + 60
    far = mask.copy()
    far[int(max(lo[1], 0)) : int(hi[1]), int(max(lo[0], 0)) : int(hi[0])] = False
    far[:120, :320] = False  # the HUD panel
    far[:60] = False  # the HUD's badges ("PAUSED")
    assert far.sum() < 0.001 * far.size
    assert app.stop() == 0
    rec_motion = read_bvh(app.record)
    pos, _ = forward_kinematics(rec_motion)
    assert np.allclose(pos[-1], joints, atol=2e-3)


def test_offscreen_mode_renders_pngs_where_the_joints_project(tmp_path, default_graph_path):
    script = tmp_path / "run.json"
    script.write_text(json.dumps({"duration": 3.0, "camera_heading": 0.0, "events": [
        {"t": 0.0, "key": "up", "down": True}]}))
    out = tmp_path / "frames"
    env = dict(os.environ, SDL_VIDEODRIVER="offscreen", PYOPENGL_PLATFORM="egl",
               SDL_AUDIODRIVER="dummy")
    env.pop("DISPLAY", None)
    r = subprocess.run(
        [sys.executable, "-m", "game.play.main", str(default_graph_path), "--offscreen", "--script",
         str(script), "--screenshot-every", "20", "--out", str(out)],
        env=env, capture_output=True, text=True, timeout=300,
    )
    assert r.returncode == 0, r.stderr
    pngs = sorted(out.glob("frame_*.png"))
    assert pngs
    import pygame

    for png in pngs[-2:]:
        side = json.loads(png.with_suffix(".json").read_text())
        surf = pygame.image.load(str(png))
        img = np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2))
        mask = _character_mask(img)
        pix = _project(side, np.array(side["joints"]))
        hits = 0
        for x, y in pix:
            xi, yi = round(x), round(y)
            if 0 <= xi < mask.shape[1] and 0 <= yi < mask.shape[0]:
                hits += bool(mask[max(0, yi - 4) : yi + 5, max(0, xi - 4) : xi + 5].any())
        assert hits >= 0.8 * len(pix)


def test_a_live_run_saved_with_save_script_replays_exactly(xvfb, default_graph_path, tmp_path):
    saved = tmp_path / "saved.json"
    live = App(xvfb, default_graph_path, tmp_path, ("--save-script", str(saved)))
    try:
        live.hold("Up", 1.5)
        live.hold("Left", 1.5)
        live.wait_ticks(len(live.records()) + 20)
    finally:
        assert live.stop() == 0
    script = json.loads(saved.read_text())
    assert any(e.get("key") == "left" for e in script["events"])
    replay_log = tmp_path / "replay.jsonl"
    r = subprocess.run([sys.executable, "-m", "game.play.main", str(default_graph_path),
                        "--headless",
                        "--script", str(saved), "--log", str(replay_log)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    replay = [json.loads(x) for x in replay_log.read_text().splitlines()]
    recorded = live.records()
    n = min(len(replay), len(recorded))
    assert n > 100
    for a, b in zip(recorded[:n], replay[:n], strict=True):
        assert a["edge"] == b["edge"] and a["root"] == b["root"] and a["heading"] == b["heading"]


def _first_at(recs: list[dict], t: float) -> int:
    """Index of the first record at or after simulated time ``t`` seconds."""
    return next(i for i, r in enumerate(recs) if r["t"] >= t)


def _wait_until(app: App, done, timeout: float = 120) -> list[dict]:
    """Poll the log until ``done(records)``; the records then. The game runs slower than
    the wall clock on a loaded machine, so the tests wait for simulated time, not wall."""
    t0 = time.time()
    while not done(recs := app.records()):
        assert app.proc.poll() is None, "mgplay exited early"
        assert time.time() - t0 < timeout, "mgplay does not get there"
        time.sleep(0.1)
    return recs


def _sim_time_past(t: float):
    return lambda recs: bool(recs) and recs[-1]["t"] >= t


def test_releasing_shift_in_the_window_leaves_the_run_and_walks_again(app):
    app.xdo("windowfocus", "--sync", app.wid)
    app.xdo("keydown", "Up")
    app.xdo("keydown", "shift")
    recs = _wait_until(app, lambda recs: any(r["gait"] == "run" for r in recs))
    recs = _wait_until(app, _sim_time_past(recs[-1]["t"] + 1.0))
    released = recs[-1]["t"]
    app.xdo("keyup", "shift")
    recs = _wait_until(app, _sim_time_past(released + 4.0))
    app.xdo("keyup", "Up")
    i = _first_at(recs, released)
    # walking as soon as the graph's run→walk transitions allow: at most 3.5 s on the
    # bundled graph from the end of any run edge
    later = [r["gait"] for r in recs[i:] if r["t"] <= released + 4.0]
    assert "walk" in later, f"gaits within 4 s of letting Shift go: {set(later)}"
    assert later[-1] != "run"
    assert app.stop() == 0


def test_holding_down_walks_toward_where_the_camera_was(app):
    app.xdo("windowfocus", "--sync", app.wid)
    b0 = len(app.records())
    app.xdo("keydown", "Down")
    recs = _wait_until(app, lambda recs: len(recs) > b0)
    recs = _wait_until(app, _sim_time_past(recs[b0]["t"] + 5.0))
    app.xdo("keyup", "Down")
    cam = math.radians(recs[b0]["camera_heading"])
    toward = -np.array([math.sin(cam), math.cos(cam)])
    # the first seconds turn the character round; then it walks, not spinning in place:
    # the last 2.5 s of the hold cover ground toward where the camera was at the press
    half = _first_at(recs, recs[b0]["t"] + 2.5)
    moved = np.array(recs[-1]["root"])[[0, 2]] - np.array(recs[half]["root"])[[0, 2]]
    assert moved @ toward > 1.5, f"moved {moved}, toward the camera {toward}"
    assert moved @ toward > 0.8 * np.linalg.norm(moved)
    assert app.stop() == 0


def test_a_space_tap_shorter_than_a_frame_jumps(app, default_graph):
    from motiongraph.runtime.control.actions import action_routes

    jump_edges = action_routes(default_graph).jump_edges
    app.xdo("windowfocus", "--sync", app.wid)
    before = len(app.records())
    app.xdo("key", "space")  # press and release in one go, well within a frame
    recs = _wait_until(app, lambda recs: len(recs) > before + 6 * 60)
    assert any(jump_edges[r["edge"]] for r in recs[before:]), "no jump after a tap of Space"
    assert app.stop() == 0
