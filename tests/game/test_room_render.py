"""The room drawn offscreen: obstacles where they stand, their shadows, the cut-away.

Like ``test_renderer.py`` this file is also a script (``python test_room_render.py OUTDIR``):
it renders the bundled room with a stick human offscreen (SDL offscreen + EGL) in a child
process, reads the framebuffer back into PNGs and writes the projected pixels of what it
drew; the tests check colours at those pixels, not golden bytes.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.game.test_renderer import _at, _clean_env, _load, is_character, stick_human
from tests.paths import ROOT

W, H = 640, 360


def is_slate(rgb: np.ndarray) -> np.ndarray:
    """Blue-grey (the pillar's colour), bluer than the grey floor."""
    r, g, b = (rgb[..., i].astype(float) / 255.0 for i in range(3))
    return (b - r > 0.12) & (g > r)


def is_box(rgb: np.ndarray) -> np.ndarray:
    """Wood brown (the boxes' colour under any of their faces' lighting)."""
    r, g, b = (rgb[..., i].astype(float) / 255.0 for i in range(3))
    return (r > g) & (g > b) & (r - b > 0.10) & (r - b < 0.45)


def render_fixture(outdir: Path) -> None:
    """Render the frames and write PNGs and a JSON of facts to ``outdir``."""
    sys.path.insert(0, str(ROOT))
    from game.window import Window, configure_platform

    configure_platform(offscreen=True)
    from game.render.camera import CameraParams, FollowCamera
    from game.render.renderer import Renderer, RenderParams, Scene
    from game.render.room import room_drawing
    from motiongraph.scene import Box, Circle, Wall, load_scene

    room = load_scene("default")
    win = Window(size=(W, H), offscreen=True)
    renderer = Renderer()
    renderer.init_gl()
    renderer.resize(*win.size)
    positions, parents = stick_human()
    facts: dict = {}

    def frame(name: str, cam: FollowCamera, pos: np.ndarray, r: Renderer = renderer) -> None:
        r.render(cam, Scene(positions=pos, parents=parents, bone_radius=0.04, time=0.0))
        win.save_screenshot(outdir / f"{name}.png")
        win.swap()
        facts[f"{name}_joints"] = cam.project(pos, W, H).pixels.tolist()

    # 1. from high above the south of the room, looking down across it (steep enough that
    # the interior wall hides none of the furniture beyond it)
    top = FollowCamera(CameraParams(distance=19.0, pitch_deg=72.0))
    top.snap(np.zeros(3), heading=0.5)
    renderer.set_room(room_drawing(room))
    frame("room", top, positions)
    boxes = [o for o in room.obstacles if isinstance(o, Box)]
    circles = [o for o in room.obstacles if isinstance(o, Circle)]
    walls = [o for o in room.obstacles if isinstance(o, Wall)]
    facts["box_tops"] = top.project(np.array([[b.centre[0], b.height, b.centre[1]]
                                              for b in boxes]), W, H).pixels.tolist()
    facts["pillar_top"] = top.project(np.array([[c.centre[0], c.height, c.centre[1]]
                                                for c in circles[:1]]), W, H).pixels.tolist()
    mid = [((w.start[0] + w.end[0]) / 2, w.height, (w.start[1] + w.end[1]) / 2) for w in walls]
    facts["wall_tops"] = top.project(np.array(mid), W, H).pixels.tolist()
    # floor points 0.15 m off the pillar's side that faces the camera, in its contact shadow
    pillar = circles[0]
    around = np.array([[pillar.centre[0] + (pillar.radius + 0.15) * np.cos(a), 0.0,
                        pillar.centre[1] + (pillar.radius + 0.15) * np.sin(a)]
                       for a in np.linspace(np.pi, 1.5 * np.pi, 6)])
    facts["pillar_shadow"] = top.project(around, W, H).pixels.tolist()
    # the doorway: the floor between the two walls' ends, seen through
    facts["doorway"] = top.project(np.array([[0.0, 0.05, 2.5]]), W, H).pixels.tolist()
    renderer.set_room(None)
    frame("plain", top, positions)

    # 2. the character in the north room, the camera behind the interior wall
    north = positions + np.array([-3.0, 0.0, 4.3])
    behind = FollowCamera()
    behind.snap(north[0], heading=0.0)
    renderer.set_room(room_drawing(room))
    frame("behind", behind, north)
    uncut = Renderer(RenderParams(cutaway_radius=0.0))
    uncut.init_gl()
    uncut.resize(*win.size)
    uncut.set_room(room_drawing(room))
    frame("behind_uncut", behind, north, uncut)
    facts["eye_behind"] = behind.position.tolist()
    win.close()
    (outdir / "facts.json").write_text(json.dumps(facts))


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("room")
    proc = subprocess.run([sys.executable, __file__, str(out)], env=_clean_env(),
                          capture_output=True, text=True, timeout=180)
    if proc.returncode != 0:
        pytest.fail(f"offscreen render failed:\n{proc.stderr[-2000:]}")
    return out, json.loads((out / "facts.json").read_text())


def test_every_box_is_drawn_where_it_stands(rendered):
    out, facts = rendered
    tops = np.array(facts["box_tops"])
    assert ((tops >= 0) & (tops < [W, H])).all()
    with_room = is_box(_at(_load(out / "room.png"), tops, radius=1))
    without = is_box(_at(_load(out / "plain.png"), tops, radius=1))
    assert with_room.all(), with_room
    assert not without.any()


def test_walls_and_the_pillar_are_lit_solids_and_the_doorway_shows_the_floor(rendered):
    out, facts = rendered
    room = _load(out / "room.png").astype(float)
    plain = _load(out / "plain.png").astype(float)
    pts = np.array(facts["wall_tops"])
    got, floor = _at(room, pts), _at(plain, pts)
    assert (np.abs(got - floor).sum(axis=1) > 40).all(), (got, floor)
    assert (got.mean(axis=1) > 150).all()  # light, lit tops
    pillar = np.array(facts["pillar_top"])
    assert is_slate(_at(room, pillar)).all() and not is_slate(_at(plain, pillar)).any()
    door = np.array(facts["doorway"])
    assert np.abs(_at(room, door) - _at(plain, door)).max() < 25  # floor, seen through


def test_obstacles_cast_a_soft_shadow_on_the_floor(rendered):
    out, facts = rendered
    pts = np.array(facts["pillar_shadow"])
    room = _at(_load(out / "room.png").astype(float), pts).mean(axis=1)
    plain = _at(_load(out / "plain.png").astype(float), pts).mean(axis=1)
    assert (room < plain - 12).all(), (room, plain)


def test_the_character_is_drawn_in_the_room(rendered):
    out, facts = rendered
    hits = is_character(_at(_load(out / "room.png"), np.array(facts["room_joints"])))
    assert hits.mean() >= 0.8


def test_a_wall_between_the_camera_and_the_character_is_cut_away(rendered):
    out, facts = rendered
    assert facts["eye_behind"][2] < 2.4  # the eye is south of the interior wall
    joints = np.array(facts["behind_joints"])
    seen = is_character(_at(_load(out / "behind.png"), joints)).mean()
    hidden = is_character(_at(_load(out / "behind_uncut.png"), joints)).mean()
    assert seen >= 0.8
    assert hidden <= 0.3  # without the cut-away the wall hides it


def test_the_room_s_triangles_face_outwards_and_its_shadows_fade():
    from game.render.meshes import DECAL_STRIDE
    from game.render.room import SOLID_STRIDE, contact_shadow, prism, room_drawing
    from motiongraph.scene import load_scene

    drawing = room_drawing(load_scene("default"))
    assert drawing.solids.shape[1] == SOLID_STRIDE and drawing.solids.dtype == np.float32
    assert drawing.shadows.shape[1] == DECAL_STRIDE
    box = prism(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 2.0], [0.0, 2.0]]), 1.0, (1, 1, 1))
    tri = box[:, :3].reshape(-1, 3, 3)
    face = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    normal = box[:, 3:6].reshape(-1, 3, 3).mean(axis=1)
    centre = np.array([0.5, 0.5, 1.0])
    assert (np.einsum("tk,tk->t", face, normal) > 0).all()  # counter-clockwise about normals
    assert (np.einsum("tk,tk->t", normal, tri.mean(axis=1) - centre) > 0).all()  # outwards
    assert tri.shape[0] == 4 * 2 + 2  # four sides and a top, no bottom
    band = contact_shadow(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]), 0.5, 0.4)
    xz, alpha = band[:, [0, 2]], band[:, 6]
    outside = np.maximum(np.abs(xz - 0.5) - 0.5, 0.0)
    dist = np.hypot(outside[:, 0], outside[:, 1])
    assert dist.max() == pytest.approx(0.5, abs=1e-6)  # rounded corners: never further
    assert alpha[dist < 1e-9].min() == pytest.approx(0.4) and alpha[dist > 0.499].max() == 0.0


def test_the_solid_shader_pair_is_package_data():
    from game.render.glsl import shader_source

    for suffix in ("vert", "frag"):
        assert "void main()" in shader_source(f"solid.{suffix}")


if __name__ == "__main__":
    render_fixture(Path(sys.argv[1]))
