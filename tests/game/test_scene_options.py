"""``--scene`` in mgplay and mgview: one-line errors, the log's clearance, the room drawn."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from game.play.main import main as mgplay
from game.view.main import main as mgview
from motiongraph.scene import FloorMap, load_scene
from tests.paths import DATA, ROOT

BAD_SCENES = [
    ("not json", "{bounds: [0, 0, 5, 5]}", "expected JSON"),
    ("unknown kind", '{"bounds": [0, 0, 5, 5], "obstacles": [{"sofa": [1, 1, 1, 1]}]}',
     "found the kind 'sofa'"),
    ("negative size", '{"bounds": [0, 0, 5, 5], "obstacles": [{"box": [1, 1, -2, 1]}]}',
     "a positive width_x, found -2"),
    ("inverted bounds", '{"bounds": [5, 0, 0, 5]}', "with xmin < xmax and zmin < zmax"),
]


@pytest.fixture
def script(tmp_path):
    path = tmp_path / "walk.json"
    path.write_text(json.dumps({"duration": 3.0, "camera_heading": 0.0,
                                "events": [{"t": 0.0, "key": "up"}]}))
    return path


def _one_line(err: str, message: str, path) -> None:
    assert err.count("\n") == 1, err
    assert message in err and str(path) in err and "Traceback" not in err


@pytest.mark.parametrize(("case", "text", "message"), BAD_SCENES, ids=[c[0] for c in BAD_SCENES])
def test_mgplay_refuses_a_malformed_scene_in_one_line_before_loading_a_graph(
        tmp_path, capsys, script, case, text, message):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    code = mgplay([str(tmp_path / "no-graph.bin"), "--headless", "--script", str(script),
                   "--scene", str(bad)])
    assert code == 2
    _one_line(capsys.readouterr().err, message, bad)


@pytest.mark.parametrize(("case", "text", "message"), BAD_SCENES, ids=[c[0] for c in BAD_SCENES])
def test_mgview_refuses_a_malformed_scene_in_one_line(tmp_path, capsys, case, text, message):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    code = mgview([str(DATA / "16_15_mixamo40.bvh"), "--scene", str(bad)])
    assert code == 2
    _one_line(capsys.readouterr().err, message, bad)


def test_a_missing_scene_file_is_one_line_in_both(tmp_path, capsys, script):
    missing = tmp_path / "none.json"
    assert mgplay([str(tmp_path / "g.bin"), "--headless", "--script", str(script),
                   "--scene", str(missing)]) == 2
    _one_line(capsys.readouterr().err, "expected a scene file, found no such file", missing)
    assert mgview([str(DATA / "16_15_mixamo40.bvh"), "--scene", str(missing)]) == 2
    _one_line(capsys.readouterr().err, "expected a scene file, found no such file", missing)


def test_mgview_exports_the_room_around_the_clip(tmp_path):
    from tests.game.test_view import _load_image, _mgview

    images = {}
    for name, extra in (("bare", []), ("room", ["--scene", "default"])):
        out = tmp_path / name
        r = _mgview(str(DATA / "16_15_mixamo40.bvh"), *extra, "--export", str(out),
                    "--range", "0:1", "--size", "320x180")
        assert r.returncode == 0, r.stderr
        images[name] = _load_image(out / "frame_000000.png").astype(int)
    # the walls and furniture cover part of what was bare floor and sky
    changed = np.abs(images["room"] - images["bare"]).sum(axis=2) > 30
    assert changed.mean() > 0.05


def test_a_headless_run_in_the_default_room_logs_each_tick_s_clearance(
        default_graph_path, tmp_path, capsys, script):
    log = tmp_path / "run.jsonl"
    code = mgplay([str(default_graph_path), "--headless", "--scene", "default",
                   "--script", str(script), "--log", str(log)])
    assert code == 0, capsys.readouterr().err
    records = [json.loads(line) for line in log.read_text().splitlines()]
    assert len(records) == 180
    floor = FloorMap(load_scene("default"))
    roots = np.array([r["root"] for r in records])[:, [0, 2]]
    clearance = np.array([r["clearance"] for r in records])
    assert clearance == pytest.approx(floor.clearance(roots), abs=6e-5)  # 0.1 mm rounding
    # at the start the pillar of radius 0.35 at (1.8, -1.2) is the nearest surface
    x, z = roots[0]
    assert clearance[0] == pytest.approx(math.hypot(1.8 - x, -1.2 - z) - 0.35, abs=1e-4)
    # walking up (+Z) towards the doorway, the pillar falls behind and the room's walls near
    assert clearance[0] > 1.7 and clearance[-1] < clearance[0]


def test_without_a_scene_the_log_has_no_clearance(default_graph_path, tmp_path, script):
    log = tmp_path / "run.jsonl"
    assert mgplay([str(default_graph_path), "--headless", "--script", str(script),
                   "--log", str(log), "--duration", "0.1"]) == 0
    first = json.loads(log.read_text().splitlines()[0])
    assert "clearance" not in first


def _offscreen_env() -> dict[str, str]:
    env = dict(os.environ, SDL_VIDEODRIVER="offscreen", PYOPENGL_PLATFORM="egl",
               SDL_AUDIODRIVER="dummy", PYGAME_HIDE_SUPPORT_PROMPT="1", PYTHONPATH=str(ROOT))
    env.pop("DISPLAY", None)
    return env


def test_mgplay_offscreen_draws_the_room_around_the_character(default_graph_path, tmp_path,
                                                             script):
    out = tmp_path / "frames"
    r = subprocess.run(
        [sys.executable, "-m", "game.play.main", str(default_graph_path), "--offscreen",
         "--scene", "default", "--script", str(script), "--duration", "0.5",
         "--screenshot-every", "1", "--out", str(out), "--size", "640x360"],
        env=_offscreen_env(), capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    png = sorted(out.glob("frame_*.png"))[-1]
    side = json.loads(png.with_suffix(".json").read_text())
    import pygame

    img = np.transpose(pygame.surfarray.array3d(pygame.image.load(str(png))), (1, 0, 2))
    view = np.array(side["view"]).reshape(4, 4)
    proj = np.array(side["proj"]).reshape(4, 4)
    # the pillar's axis, half-way up, is in view ahead and to the left of the camera
    axis = np.array([[1.8, h, -1.2, 1.0] for h in (0.6, 1.0, 1.4, 1.8)])
    clip = axis @ (proj @ view).T
    ndc = clip[:, :2] / clip[:, 3:4]
    px = np.c_[(ndc[:, 0] + 1) / 2 * 640, (1 - ndc[:, 1]) / 2 * 360].round().astype(int)
    assert ((px >= 0) & (px < [640, 360])).all()
    rgb = img[px[:, 1], px[:, 0]].astype(float) / 255.0
    slate = (rgb[:, 2] - rgb[:, 0] > 0.1) & (rgb[:, 1] > rgb[:, 0])
    assert slate.sum() >= 3, rgb


def test_mgview_offscreen_opens_a_room(tmp_path):
    state = tmp_path / "state.json"
    r = subprocess.run(
        [sys.executable, "-m", "game.view.main", str(DATA / "16_15_mixamo40.bvh"),
         "--offscreen", "--duration", "1", "--scene", "default", "--state", str(state),
         "--size", "640x360"],
        env=_offscreen_env(), capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(state.read_text())["joints"]


def test_a_room_that_starts_the_character_inside_a_wall_is_played_with_a_warning(capsys):
    from game.play.main import resolve_scene

    floor = resolve_scene(str(DATA / "scenes" / "corridor.json"))
    assert floor is not None and floor.clearance(np.zeros(2)) < 0.0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "starts at the origin, within 0.3 m of an obstacle" in err
    assert resolve_scene(None) is None
