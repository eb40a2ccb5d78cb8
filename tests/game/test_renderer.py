"""GL tests for game.render.renderer, game.render.hud and game.window, each run in a subprocess.

PyOpenGL fixes its platform (GLX or EGL) at first import, and pytest runs every test module in
one process, so nothing here imports OpenGL. Instead this file is also a script:
``python tests/test_renderer.py OUTDIR`` renders a synthetic stick human offscreen (SDL's
offscreen driver with EGL) and writes PNGs plus a JSON of projected pixel positions, which the
tests then check as properties (the character's pixels are where its joints project) rather
than as exact golden bytes, since rasterisers differ by a few pixels.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.paths import ROOT

W, H = 640, 360

# (parent, offset from parent in metres) of a 31-joint stick human standing in an A-pose,
# facing +Z (+X is its left). Joint 18 sits on its parent: a zero-length bone to skip.
_SKELETON = [
    (-1, (0.0, 0.95, 0.0)),                                                      # 0 hips
    (0, (0.09, -0.05, 0.0)), (1, (0.01, -0.42, 0.0)), (2, (0.0, -0.42, -0.02)),  # 1-3 left leg
    (3, (0.0, -0.06, 0.12)), (4, (0.0, 0.0, 0.05)),                              # 4-5 left foot
    (0, (-0.09, -0.05, 0.0)), (6, (-0.01, -0.42, 0.0)), (7, (0.0, -0.42, -0.02)),
    (8, (0.0, -0.06, 0.12)), (9, (0.0, 0.0, 0.05)),                              # 6-10 right
    (0, (0.0, 0.10, 0.0)), (11, (0.0, 0.15, 0.0)), (12, (0.0, 0.15, 0.0)),       # 11-13 spine
    (13, (0.0, 0.10, 0.0)), (14, (0.0, 0.06, 0.0)), (15, (0.0, 0.10, 0.0)),      # 14-16 neck
    (16, (0.0, 0.12, 0.0)),                                                      # 17 head end
    (13, (0.0, 0.0, 0.0)), (18, (0.17, 0.04, 0.0)), (19, (0.20, -0.19, 0.0)),    # 18-20 l arm
    (20, (0.18, -0.18, 0.0)), (21, (0.05, -0.05, 0.0)), (22, (0.03, -0.03, 0.0)),
    (13, (0.0, 0.0, 0.0)), (24, (-0.17, 0.04, 0.0)), (25, (-0.20, -0.19, 0.0)),  # 24-26 r arm
    (26, (-0.18, -0.18, 0.0)), (27, (-0.05, -0.05, 0.0)), (28, (-0.03, -0.03, 0.0)),
    (21, (0.02, -0.03, 0.03)),                                                   # 30 thumb
]


def stick_human() -> tuple[np.ndarray, np.ndarray]:
    """Positions (31, 3) in metres (1.73 m tall, feet on y = 0) and parents (31,)."""
    parents = np.array([p for p, _ in _SKELETON])
    positions = np.zeros((len(_SKELETON), 3))
    for j, (p, off) in enumerate(_SKELETON):
        positions[j] = (positions[p] if p >= 0 else 0.0) + np.asarray(off)
    return positions, parents


# --------------------------------------------------------------------------- colour classes
def is_character(rgb: np.ndarray) -> np.ndarray:
    """Orange-ish (the default bone and joint colours under any lighting)."""
    r, g, b = (rgb[..., i].astype(float) / 255.0 for i in range(3))
    return (r > 0.35) & (r - b > 0.22) & (r >= g)


def is_target(rgb: np.ndarray) -> np.ndarray:
    """Cyan-ish (the target ring and flag)."""
    r, g, b = (rgb[..., i].astype(float) / 255.0 for i in range(3))
    return (b - r > 0.3) & (g - r > 0.25)


# --------------------------------------------------------------------------- the script
def render_fixture(outdir: Path) -> None:
    """Render the test frames offscreen and write PNGs and a JSON of facts to ``outdir``."""
    sys.path.insert(0, str(ROOT))
    from game.window import KeyEvent, MouseButtonEvent, WheelEvent, Window, configure_platform

    configure_platform(offscreen=True)
    import pygame

    from game.render.camera import FollowCamera
    from game.render.hud import Hud
    from game.render.renderer import Renderer, Scene

    win = Window(size=(W, H), offscreen=True)
    renderer = Renderer()
    renderer.init_gl()
    renderer.resize(*win.size)
    hud = Hud(font_size=14)
    hud.init_gl()

    positions, parents = stick_human()
    cam = FollowCamera()
    cam.snap(positions[0], heading=np.pi)  # in front of the character, looking at its face
    target = (1.6, 1.2)
    trail = np.stack([np.zeros(40), np.zeros(40), np.linspace(-3.0, 0.0, 40)], axis=-1)
    path = np.array([[0.0, 0.0, 0.0], [0.8, 0.0, 0.9], [1.6, 0.0, 1.2]])
    facts: dict = {"size": [W, H], "samples": win.samples}

    def frame(name: str, **kw) -> None:
        scene = Scene(positions=positions, parents=parents, bone_radius=0.04, trail=trail,
                      path=path, time=0.25, **kw)
        renderer.render(cam, scene)
        hud.draw(*win.size)
        win.save_screenshot(outdir / f"{name}.png")
        win.swap()

    frame("plain")
    frame("target", target=target)
    frame("transition", in_transition=True)
    # HUD: the same text twice uploads once; new text uploads again.
    hud.set_lines(["fps 60", "node 12"])
    frame("hud")
    uploads = [hud.upload_count]
    frame("hud_again")
    uploads.append(hud.upload_count)
    hud.set_lines(["fps 59", "node 12"])
    hud.set_help([("arrows", "steer"), ("h", "help")])
    hud.toggle_help()
    frame("help")
    uploads.append(hud.upload_count)
    facts["hud_uploads"] = uploads

    proj = cam.project(positions, W, H)
    facts["joints"] = proj.pixels.tolist()
    facts["joints_visible"] = proj.visible.tolist()
    ring = np.array([[target[0] + 0.35 * np.sin(a), 0.0, target[1] + 0.35 * np.cos(a)]
                     for a in np.linspace(0, 2 * np.pi, 16, endpoint=False)])
    facts["target_ring"] = cam.project(ring, W, H).pixels.tolist()
    facts["read_matches_png"] = bool(
        np.array_equal(win.read_pixels().shape, (H, W, 3)))

    # Input normalisation: events posted to pygame's queue come back in the one namespace.
    win.poll_events()
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_UP, mod=0))
    pygame.event.post(pygame.event.Event(pygame.KEYDOWN, key=pygame.K_PERIOD, mod=0))
    pygame.event.post(pygame.event.Event(pygame.KEYUP, key=pygame.K_UP, mod=0))
    pygame.event.post(pygame.event.Event(pygame.MOUSEBUTTONDOWN, button=3, pos=(10, 20)))
    pygame.event.post(pygame.event.Event(pygame.MOUSEWHEEL, x=0, y=2, flipped=False,
                                         precise_x=0.0, precise_y=2.0))
    events = win.poll_events()
    facts["events_ok"] = events == [
        KeyEvent("up", True), KeyEvent("period", True), KeyEvent("up", False),
        MouseButtonEvent("right", True, (10, 20)), WheelEvent(2.0)]
    facts["events"] = [repr(e) for e in events]
    win.close()
    (outdir / "facts.json").write_text(json.dumps(facts))


# --------------------------------------------------------------------------- tests
def _clean_env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("DISPLAY", "WAYLAND_DISPLAY", "SDL_VIDEODRIVER", "PYOPENGL_PLATFORM",
                        "SDL_VIDEO_X11_FORCE_EGL")}
    env.update(SDL_AUDIODRIVER="dummy", PYGAME_HIDE_SUPPORT_PROMPT="1",
               PYTHONPATH=str(ROOT), **extra)
    return env


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("render")
    proc = subprocess.run([sys.executable, __file__, str(out)], env=_clean_env(),
                          capture_output=True, text=True, timeout=120)
    if proc.returncode != 0:
        pytest.fail(f"offscreen render failed:\n{proc.stderr[-2000:]}")
    return out, json.loads((out / "facts.json").read_text())


def _load(path: Path) -> np.ndarray:
    import pygame  # image decoding only: no display is touched in the test process

    surf = pygame.image.load(str(path))
    return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2))  # (H, W, 3)


def _at(img: np.ndarray, pts, radius: int = 1) -> np.ndarray:
    """Median colour of a small box around each pixel coordinate (x, y)."""
    out = []
    for x, y in pts:
        xi, yi = int(x), int(y)
        box = img[max(0, yi - radius):yi + radius + 1, max(0, xi - radius):xi + radius + 1]
        out.append(np.median(box.reshape(-1, 3), axis=0))
    return np.array(out)


def test_frame_is_not_blank(rendered):
    out, _ = rendered
    img = _load(out / "plain.png")
    assert img.shape == (H, W, 3)
    assert img.reshape(-1, 3).std(axis=0).max() > 20


def test_joint_pixels_are_character_coloured(rendered):
    out, facts = rendered
    img = _load(out / "plain.png")
    pts = np.array(facts["joints"])
    assert all(facts["joints_visible"])
    hits = is_character(_at(img, pts))
    assert hits.mean() >= 0.9, f"{hits.sum()}/{hits.size} joints character-coloured"


def test_pixels_far_from_character_are_not_character_coloured(rendered):
    out, facts = rendered
    img = _load(out / "plain.png")
    pts = np.array(facts["joints"])
    lo, hi = pts.min(axis=0) - 40, pts.max(axis=0) + 40
    ys, xs = np.mgrid[0:H:8, 0:W:8]
    far = (xs < lo[0]) | (xs > hi[0]) | (ys < lo[1]) | (ys > hi[1])
    assert far.sum() > 1000
    assert is_character(img[ys[far], xs[far]]).mean() < 0.002


def test_floor_is_visible_in_lower_half_and_sky_above(rendered):
    out, _ = rendered
    img = _load(out / "plain.png").astype(float) / 255.0
    lower = img[int(H * 0.8):, : W // 4].reshape(-1, 3)  # floor beside the character
    grey = np.abs(lower[:, 0] - lower[:, 2]) < 0.12
    assert grey.mean() > 0.9
    luminance = lower.mean(axis=1)
    assert luminance.max() - luminance.min() > 0.1  # the checker pattern shows
    top = img[:5].reshape(-1, 3)
    assert (top[:, 2] - top[:, 0] > 0.2).mean() > 0.9  # blue sky at the top edge


def test_target_marker_appears_at_its_projection(rendered):
    out, facts = rendered
    ring = np.array(facts["target_ring"])
    with_target = is_target(_at(_load(out / "target.png"), ring, radius=2))
    without = is_target(_at(_load(out / "plain.png"), ring, radius=2))
    assert with_target.mean() >= 0.75
    assert without.mean() == 0.0


def test_transition_flag_changes_character_colour(rendered):
    out, facts = rendered
    pts = np.array(facts["joints"])
    plain = _at(_load(out / "plain.png"), pts).astype(float)
    tinted = _at(_load(out / "transition.png"), pts).astype(float)
    assert (tinted[:, 2] - plain[:, 2]).mean() > 30  # bluer: towards magenta


def test_hud_uploads_only_when_text_changes_and_draws(rendered):
    out, facts = rendered
    first, again, changed = facts["hud_uploads"]
    assert again == first
    assert changed > again
    hud_img = _load(out / "hud.png").astype(int)
    plain = _load(out / "plain.png").astype(int)
    assert np.abs(hud_img[:40, :80] - plain[:40, :80]).max() > 60  # panel in the corner
    help_img = _load(out / "help.png").astype(int)
    assert help_img[H // 2 - 5:H // 2 + 5].mean() < hud_img[H // 2 - 5:H // 2 + 5].mean()


def test_window_normalises_input_events(rendered):
    _, facts = rendered
    assert facts["events_ok"], facts["events"]
    assert facts["read_matches_png"]


def test_zero_length_bones_are_skipped_and_buried_spheres_culled():
    from game.render.geometry import figure_instances
    from game.render.renderer import RenderParams, Scene

    positions, parents = stick_human()
    look = RenderParams()
    bones, spheres = figure_instances(Scene(positions, parents, bone_radius=0.04), positions,
                                      look)
    # 30 non-root joints, two of them (the clavicles) on top of their parent.
    assert bones.shape == (28, 12)
    assert (np.linalg.norm(bones[:, 4:7] - bones[:, 0:3], axis=1) > 1e-4).all()
    assert spheres.shape[0] == positions.shape[0]  # joint radius 1.25 x bone: all visible
    radii = np.full(positions.shape[0], 0.04)
    _, buried = figure_instances(
        Scene(positions, parents, bone_radii=radii, joint_radius=0.03), positions, look)
    assert buried.shape[0] == 0
    _, with_flag = figure_instances(Scene(positions, parents, target=(1.0, 2.0)), positions,
                                    look)
    assert with_flag.shape[0] == positions.shape[0] + 2  # pole and knob


def test_floor_decals_shadow_every_figure_and_add_a_pennant_only_with_a_target():
    from game.render import meshes
    from game.render.geometry import floor_decals
    from game.render.renderer import RenderParams, Scene

    positions, parents = stick_human()
    look = RenderParams()
    flat, solid = floor_decals(Scene(positions, parents), positions, look)
    assert flat.dtype == np.float32 and flat.shape[1] == meshes.DECAL_STRIDE
    assert flat.shape[0] > 0 and solid.shape[0] == 0  # blob shadows, no flag
    trail = np.stack([np.linspace(-1.0, 0.0, 20), np.zeros(20), np.zeros(20)], axis=1)
    with_trail, _ = floor_decals(Scene(positions, parents, trail=trail), positions, look)
    assert with_trail.shape[0] > flat.shape[0]
    _, pennant = floor_decals(Scene(positions, parents, target=(1.0, 2.0)), positions, look)
    assert pennant.shape[0] > 0 and pennant.shape[1] == meshes.DECAL_STRIDE


def test_the_sky_band_ends_just_below_the_floor_s_far_edge_and_not_when_it_is_behind():
    from game.render.camera import FollowCamera
    from game.render.geometry import sky_bottom

    cam = FollowCamera()
    cam.snap(np.array([0.0, 1.0, 0.0]), 0.0)
    vp = cam.projection_matrix(16 / 9) @ cam.view_matrix()
    bottom = sky_bottom(cam, vp, 300.0)
    assert -1.0 < bottom < 1.0
    assert sky_bottom(cam, vp, 30.0) < bottom  # a nearer far edge is lower on the screen
    assert sky_bottom(cam, vp, -300.0) == -1.0  # behind the eye: the band fills the screen


@pytest.mark.parametrize("name", ["lit", "floor", "sky", "decal", "hud"])
def test_every_shader_pair_is_found_as_package_data(name):
    from game.render.glsl import shader_source

    for suffix in ("vert", "frag"):
        src = shader_source(f"{name}.{suffix}")
        assert src.startswith("#version 120\n")
        assert "void main()" in src


def test_a_missing_shader_file_names_it():
    from game.render.glsl import RendererError, shader_source

    with pytest.raises(RendererError, match=r"shader nope\.frag is missing"):
        shader_source("nope.frag")


def test_scene_validation_names_the_field():
    from game.render.renderer import Scene

    positions, parents = stick_human()
    with pytest.raises(ValueError, match=r"Scene\.positions"):
        Scene(positions[:, :2], parents).validate()
    with pytest.raises(ValueError, match="parents"):
        Scene(positions, parents[::-1].copy()).validate()
    with pytest.raises(ValueError, match=r"Scene\.trail"):
        Scene(positions, parents, trail=np.zeros((5, 2))).validate()


def test_no_display_raises_display_unavailable_with_hint():
    code = ("from game.window import Window, DisplayUnavailable\n"
            "try:\n    Window()\n"
            "except DisplayUnavailable as e:\n    print('CAUGHT', e)\n")
    proc = subprocess.run([sys.executable, "-c", code], env=_clean_env(), capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    line = [s for s in proc.stdout.splitlines() if s.startswith("CAUGHT")]
    assert len(line) == 1
    assert "SDL_VIDEODRIVER=offscreen PYOPENGL_PLATFORM=egl" in line[0]
    assert "xvfb-run -a mgplay" in line[0]


def test_opengl_imported_too_early_is_reported():
    code = ("import OpenGL.GL\n"  # picks GLX: no PYOPENGL_PLATFORM in the environment
            "from game.window import Window, DisplayUnavailable\n"
            "try:\n    Window(offscreen=True)\n"
            "except DisplayUnavailable as e:\n    print('CAUGHT', e)\n")
    proc = subprocess.run([sys.executable, "-c", code], env=_clean_env(), capture_output=True,
                          text=True, timeout=60)
    assert "CAUGHT" in proc.stdout and "configure_platform" in proc.stdout, proc.stderr


def test_game_modules_import_without_pygame_or_opengl():
    code = ("import sys\nimport game.window, game.render.renderer, game.render.hud\n"
            "import game.render.camera, game.render.meshes, game.render.geometry\n"
            "import game.render.glsl\n"
            "print(sorted(m for m in ('pygame', 'OpenGL', 'OpenGL.GL') if m in sys.modules))\n")
    proc = subprocess.run([sys.executable, "-c", code], env=_clean_env(), capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


if __name__ == "__main__":
    render_fixture(Path(sys.argv[1]))
