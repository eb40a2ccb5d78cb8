"""mgview: the viewer's logic without a window, its offscreen export, its one-line errors,
and a real window under Xvfb scrubbed with a real mouse drag."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from game.view.app import ViewerApp
from game.view.browser import GraphBrowser, transition_play
from game.view.export import export, export_times, find_ffmpeg, parse_range
from game.view.keys import KeyRepeat, key_action
from game.view.main import main
from game.view.playhead import SPEEDS, Playhead
from game.view.show import clips_show, placement, start_heading, timeline_length
from game.view.sources import UsageError, load_sources
from game.view.viewer import Viewer
from motiongraph.core import planar
from motiongraph.core.fk import forward_kinematics
from motiongraph.core.graphschema import CLIP
from motiongraph.runtime.playback import edge_poses
from tests.paths import ROOT

CMU = ROOT / "assets" / "mocap" / "cmu16"
AMC = CMU / "16_15.amc"
BVH = CMU.parent / "bvh" / "16_15.bvh"


@pytest.fixture(scope="module")
def walk(cmu_asf):
    """16_15 (walk, 471 frames at 120 Hz)."""
    return load_sources([AMC])[0]


# --------------------------------------------------------------------------- keys, playhead
def test_keys_map_to_viewer_actions():
    assert key_action("space") == "play"
    assert key_action("home") == "rewind"
    assert (key_action("left"), key_action("right")) == ("back", "forward")
    assert (key_action("["), key_action("]")) == ("slower", "faster")
    assert key_action("l") == "loop"
    assert key_action("pagedown") == key_action("n") == "next_clip"
    assert key_action("pageup") == key_action("b") == "prev_clip"
    assert key_action("t", shift=True) == "prev_transition"
    assert key_action("s") == "shot"
    assert key_action("q") is None


def test_playing_loops_after_the_last_frame_and_stops_there_without_looping():
    ph = Playhead(10, 10.0)
    ph.advance(0.95)
    assert ph.frame == 9
    ph.advance(0.1)              # 10.45 frames in: past the end, wraps to frame 0
    assert ph.frame == 0 and ph.playing
    ph.loop = False
    ph.advance(2.0)
    assert ph.frame == 9 and not ph.playing
    ph.toggle()                  # play again from the end: starts over
    assert ph.playing and ph.frame == 0


def test_steps_pause_and_clamp_and_home_stops_at_frame_0():
    ph = Playhead(10, 30.0, position=8.6)
    ph.step(1)
    assert (ph.frame, ph.playing) == (9, False)
    ph.step(1)
    assert ph.frame == 9
    ph.step(-20)
    assert ph.frame == 0
    ph.seek(5)
    ph.playing = True
    ph.rewind()
    assert (ph.frame, ph.playing) == (0, False)
    assert ph.time == 0.0
    ph.seek(6)
    assert ph.time == pytest.approx(0.2)


def test_speed_steps_through_the_table_and_scales_playback():
    ph = Playhead(1000, 100.0)
    ph.faster(1)
    assert ph.speed == 2.0
    ph.advance(0.5)
    assert ph.frame == 100
    ph.faster(-10)
    assert ph.speed == SPEEDS[0]
    ph.faster(+10)
    assert ph.speed == SPEEDS[-1]


def test_clips_of_different_rates_share_a_timeline_at_the_highest_rate(walk):
    from motiongraph.core.resample import resample

    slow = resample(walk, 30.0)
    show = clips_show([walk, slow])
    assert show.fps == 120.0
    assert show.num_frames == max(walk.num_frames, timeline_length(slow.num_frames, 30.0, 120.0))
    assert show.track_frame(0, 10) == 10
    assert show.track_frame(1, 10) == 2        # t = 0.0833 s, as in the module docstring
    assert show.track_frame(1, 10**6) == slow.num_frames - 1


# --------------------------------------------------------------------------- placement
def test_side_by_side_clips_start_1_5_m_apart_facing_plus_z(walk, bvh_16_15):
    show = clips_show([walk, bvh_16_15])
    roots = np.array([tr.positions[0, 0] for tr in show.tracks])
    assert np.allclose(roots[:, [0, 2]], [[-0.75, 0.0], [0.75, 0.0]], atol=1e-9)
    for tr, m in zip(show.tracks, (walk, bvh_16_15), strict=True):
        # a rigid move of the floor: the drawn joints are the clip's own, turned and shifted
        assert np.allclose(tr.positions, planar.apply(tr.transform, m.positions()))
        assert tr.transform[0] == pytest.approx(-start_heading(m.rotations[:, 0], m.fps))


def test_overlaid_clips_share_the_origin_and_later_ones_are_faded_thinner_ghosts(walk):
    show = clips_show([walk, walk], overlay=True)
    a, b = show.tracks
    assert np.allclose(a.positions, b.positions)
    assert a.colour is None and not a.ghost
    assert b.ghost and np.all(b.radii < a.radii)
    assert min(b.colour) > 0.5            # mixed towards the pale horizon colour


def test_placement_moves_a_pose_to_the_offset_facing_plus_z():
    t = placement(np.array([3.0, 1.0, -2.0]), math.pi / 2, (1.5, 0.0))
    assert np.allclose(planar.apply(t, np.array([3.0, 1.0, -2.0])), [1.5, 1.0, 0.0])
    # one metre ahead of a character facing +X ends one metre ahead along +Z
    assert np.allclose(planar.apply(t, np.array([4.0, 0.0, -2.0])), [1.5, 0.0, 1.0])


# --------------------------------------------------------------------------- loading
def test_an_asf_applies_to_the_amc_files_after_it(walk):
    motions = load_sources([CMU / "16.asf", AMC, BVH])
    assert [m.num_frames for m in motions] == [walk.num_frames, 471]
    assert np.allclose(motions[0].root_positions, walk.root_positions)


def _run(capsys, *argv: str) -> tuple[int, str]:
    code = main(list(argv))
    err = capsys.readouterr().err
    return code, err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    return lines[0]


def test_an_amc_without_a_skeleton_says_how_to_give_one(tmp_path, capsys):
    lone = tmp_path / "walk.amc"
    shutil.copy(AMC, lone)
    code, err = _run(capsys, str(lone))
    assert code == 2
    assert "--asf" in _one_line(err)


def test_bad_input_is_one_line_with_exit_2(tmp_path, capsys, default_graph_path):
    bad = tmp_path / "bad.amc"
    bad.write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 x\n")
    notes = tmp_path / "notes.txt"
    notes.write_text("x")
    asf = str(CMU / "16.asf")
    out = str(tmp_path / "o")
    cases = [
        ([asf, str(bad)], "bad.amc:4: expected"),
        ([str(tmp_path / "none.bvh")], "none.bvh: no such file"),
        ([str(notes)], "expected a .amc, .bvh, .asf or graph .bin file, found '.txt'"),
        ([asf], "a skeleton alone has no motion"),
        ([str(AMC), asf], "must come before the .amc files"),
        ([str(BVH), "--asf", asf], "--asf is for .amc files"),
        ([asf, str(default_graph_path)], "a graph file is viewed on its own"),
        ([str(AMC), "--export", out, "--range", "50:10"], "expected 0 <= FIRST < STOP <= 471"),
        ([str(AMC), "--export", out, "--range", "x"], "--range expects FIRST:STOP"),
        ([str(AMC), "--size", "10x10"], "64 to 16384 pixels"),
        ([str(AMC), "--transition", "3"], "need a graph file"),
        ([str(default_graph_path), "--clip", "nosuch"], "expected a clip name"),
        ([str(AMC), "--range", "0:5"], "go with --export"),
    ]
    for argv, needle in cases:
        code, err = _run(capsys, *argv)
        assert code == 2, (argv, err)
        line = _one_line(err)
        assert line.startswith("mgview: error: ") and needle in line, (argv, line)


def test_a_clip_edge_is_not_a_transition(default_graph, default_graph_path, capsys):
    clip_edge = int(np.flatnonzero(default_graph.arrays["edge_kind"] == CLIP)[0])
    code, err = _run(capsys, str(default_graph_path), "--transition", str(clip_edge))
    assert code == 2 and "is not a transition" in _one_line(err)


def test_a_video_export_without_ffmpeg_says_so_in_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))  # no ffmpeg here
    code, err = _run(capsys, str(AMC), "--export", str(tmp_path / "walk.mp4"))
    assert code == 2
    line = _one_line(err)
    assert "needs ffmpeg on PATH" in line and "--export DIR" in line
    assert not (tmp_path / "walk.mp4").exists()


def test_images_into_a_file_or_a_video_into_a_missing_folder_are_refused(walk, tmp_path,
                                                                       monkeypatch):
    taken = tmp_path / "taken.png"
    taken.write_text("x")
    with pytest.raises(UsageError, match=r"expected a folder for the images, or a video"):
        export(Viewer([walk]), taken)
    fake = tmp_path / "ffmpeg"
    fake.write_text("#!/bin/sh\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", str(tmp_path))
    assert find_ffmpeg(tmp_path / "walk.mp4") == str(fake)
    with pytest.raises(UsageError, match=r"the folder .*nowhere does not exist"):
        find_ffmpeg(tmp_path / "nowhere" / "walk.mp4")


def test_export_ranges_and_times():
    assert parse_range(None, 50) == (0, 50)
    assert parse_range("10:20", 50) == (10, 20)
    assert parse_range(":5", 50) == (0, 5)
    assert parse_range("45:", 50) == (45, 50)
    assert np.allclose(export_times(0, 40, 120.0, 30.0) * 120.0, np.arange(0, 40, 4))
    assert export_times(10, 11, 120.0, 30.0).tolist() == [10 / 120]
    # 24 fps out of 120 Hz: frames 0, 5, 10, ...
    assert np.allclose(export_times(0, 120, 120.0, 24.0) * 120.0, np.arange(0, 120, 5))


# --------------------------------------------------------------------------- graph browsing
def test_the_graph_clip_list_holds_each_clip_s_stored_frames_in_order(default_graph):
    b = GraphBrowser(default_graph)
    fc = default_graph.arrays["frame_clip"]
    assert sum(idx.size for _, idx in b.clips) == default_graph.num_frames
    for c, idx in b.clips:
        assert np.all(fc[idx] == c) and np.all(np.diff(idx) > 0)
    assert b.index_of(b.name(3)) == 3 and b.index_of("4") == 3


def test_a_graph_clip_shows_its_nodes_as_ticks_and_transition_sources_as_marks(default_graph):
    b = GraphBrowser(default_graph)
    a = default_graph.arrays
    i = 5
    c, idx = b.clips[i]
    show = b.clip_show(i)
    assert show.num_frames == idx.size
    nodes = a["node_frame"][a["frame_clip"][a["node_frame"]] == c]
    assert np.array_equal(np.sort(idx[show.ticks]), np.sort(nodes))
    edges = b.transitions_from(i)
    assert edges.size and np.all(a["edge_kind"][edges] != CLIP)
    assert np.all(a["frame_clip"][a["edge_frame"][edges]] == c)
    assert np.all(np.diff(a["edge_frame"][edges]) >= 0)
    assert np.array_equal(idx[show.marks], np.unique(a["edge_frame"][edges]))


def test_transition_playback_is_source_then_edge_poses_then_aligned_destination(default_graph):
    g = default_graph
    a = g.arrays
    # a transition of median cost (a bridge between unlike motions may move a joint more
    # than 10 cm in its first frame)
    trans = np.flatnonzero(a["edge_kind"] != CLIP)
    e = int(trans[np.argsort(a["edge_cost"][trans], kind="stable")[len(trans) // 2]])
    play = transition_play(g, e, 30, 30)
    root, rot = edge_poses(g, e)
    blend = play.phase == 0
    assert blend.sum() == a["edge_length"][e]
    assert np.allclose(play.root[blend], root, atol=1e-9)
    assert np.allclose(play.rotations[blend], rot, atol=1e-6)
    # before: the source clip's own frames up to the blend's first frame
    f0 = a["edge_frame"][e]
    nb = int((play.phase < 0).sum())
    assert np.array_equal(play.source_frames[:nb], np.arange(f0 - nb, f0))
    assert np.allclose(play.root[:nb], a["frame_root"][f0 - nb : f0])
    # after: playback goes on at B_{j+1}, smoothly (one frame of motion at 30 Hz)
    sk = g.skeleton
    pos = forward_kinematics(skeleton=sk, root_positions=play.root, rotations=play.rotations)[0]
    last_blend = np.flatnonzero(blend)[-1]
    assert play.phase[last_blend + 1] == 1
    # no pop: entering and leaving the blend moves no joint more than the source clip's
    # own frames do just before it (10 cm a frame at a walk, 13 cm at a run), plus 2 cm
    step = np.abs(np.diff(pos, axis=0)).max(axis=(1, 2))
    own = step[max(nb - 6, 0) : nb - 1].max()
    assert step[nb - 1] <= own + 0.02
    assert step[last_blend] <= max(own, step[last_blend + 1 :].max()) + 0.02


def test_the_viewer_plays_a_transition_with_its_blend_and_shows_its_cost(default_graph):
    g = default_graph
    a = g.arrays
    v = Viewer(g, paused=True, clip="16_15")
    edges = v.browser.transitions_from(v.clip_index)
    idx = v.browser.clips[v.clip_index][1]
    v.playhead.seek(40)
    v.act("next_transition")
    # the transition leaving nearest to the playhead
    where = np.searchsorted(idx, a["edge_frame"][edges])
    assert abs(where[edges == v.edge][0] - 40) == np.abs(where - 40).min()
    e = v.edge
    assert v.show.kind == "transition" and len(v.show.tracks) == 3
    main_track = v.show.tracks[0]
    root, rot = edge_poses(g, e)
    expected = forward_kinematics(skeleton=g.skeleton, root_positions=root, rotations=rot)[0]
    first, last = v.show.spans[0]
    assert last - first + 1 == a["edge_length"][e]
    assert np.allclose(main_track.positions[first : last + 1],
                       planar.apply(main_track.transform, expected), atol=1e-5)
    assert main_track.blend[first : last + 1].all() and main_track.blend.sum() == last - first + 1
    # the figures shown while the playhead is in the blend window are tinted as blending
    v.playhead.seek(first)
    assert [tint for _, _, tint in v.figures()] == [True, False, False]
    text = "\n".join(v.hud_lines())
    assert f"{a['edge_cost'][e]:.4f} m RMS" in text and f"edge {e}" in text
    assert v.state()["edge"] == e and v.state()["mode"] == "transition"
    # T and Shift+T cycle through the clip's transitions; C goes back to the clip
    v.act("next_transition")
    k = int(np.flatnonzero(edges == e)[0])
    assert v.edge == edges[(k + 1) % edges.size]
    v.act("prev_transition")
    assert v.edge == e
    v.act("clip_view")
    assert v.show.kind == "clip" and v.playhead.frame == where[k]
    assert v.slider.highlight == where[k]


def test_n_and_b_step_through_the_graph_clips_and_wrap(default_graph):
    v = Viewer(default_graph)
    n = len(v.browser.clips)
    v.act("prev_clip")
    assert v.clip_index == n - 1
    v.act("next_clip")
    v.act("next_clip")
    assert v.clip_index == 1 and v.state()["clip"] == v.browser.name(1)
    assert v.list_lines()[0] == f"clips ({n})"


def test_scrubbing_holds_playback_and_resumes_it(walk):
    v = Viewer([walk])
    assert v.playhead.playing
    v.scrub_start(100)
    assert not v.playhead.playing and v.playhead.frame == 100
    v.scrub(250)
    v.scrub_end(260)
    assert v.playhead.playing and v.playhead.frame == 260
    assert "frame 261 / 471" in v.hud_lines()[0]   # counted from 1, of 471 frames
    assert "speed 1x" in v.hud_lines()[0] and "t 2.167 s" in v.hud_lines()[0]


def test_held_arrow_keys_repeat_after_a_delay_without_spiralling():
    r = KeyRepeat(("left", "right"), delay=0.4, interval=0.1)
    r.press("left", 0.0)
    r.press("x", 0.0)                     # not a repeating key
    assert r.due(0.39) == []
    assert r.due(0.405) == ["left"]
    assert r.due(0.61) == ["left", "left"]
    assert len(r.due(100.0)) == 5         # a long stall repeats a few times, not thousands
    r.release("left")
    assert r.due(200.0) == []


def test_a_dropped_file_replaces_the_view_and_a_bad_one_only_says_why(walk, tmp_path):
    v = Viewer([walk])
    app = ViewerApp(v, loader=lambda path: load_sources([path]))
    app._drop(str(BVH))
    assert [tr.name for tr in v.show.tracks] == ["16_15.bvh"] and v.playhead.frame == 0
    notes = tmp_path / "notes.txt"
    notes.write_text("x")
    app._drop(str(notes))
    assert [tr.name for tr in v.show.tracks] == ["16_15.bvh"]
    assert v.message.startswith("cannot show notes.txt:") and "notes.txt" in v.hud_lines()[-2]


# --------------------------------------------------------------------------- offscreen export
def _offscreen_env() -> dict[str, str]:
    env = dict(os.environ, SDL_VIDEODRIVER="offscreen", PYOPENGL_PLATFORM="egl",
               SDL_AUDIODRIVER="dummy", PYGAME_HIDE_SUPPORT_PROMPT="1")
    env.pop("DISPLAY", None)
    return env


def _mgview(*argv: str, env: dict[str, str] | None = None, cwd: Path | None = None):
    return subprocess.run([sys.executable, "-m", "game.view.main", *argv],
                          env=env or _offscreen_env(), cwd=cwd, capture_output=True, text=True,
                          timeout=120)


def _load_image(path: Path) -> np.ndarray:
    import pygame

    surf = pygame.image.load(str(path))
    return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2))


def _project(rec: dict, points: np.ndarray) -> np.ndarray:
    """World points to pixels with the recorded matrices (independently of the camera code)."""
    view = np.array(rec["view"]).reshape(4, 4)
    proj = np.array(rec["proj"]).reshape(4, 4)
    w, h = rec["size"]
    hom = np.c_[points, np.ones(len(points))] @ (proj @ view).T
    ndc = hom[:, :3] / hom[:, 3:4]
    return np.c_[(ndc[:, 0] + 1) / 2 * w, (1 - ndc[:, 1]) / 2 * h]


def _warm(img: np.ndarray) -> np.ndarray:
    """The default orange figure (floor is grey, sky is blue-white)."""
    rgb = img.astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (r > 120) & (r - b > 60) & (r - g > 25)


def _blue(img: np.ndarray) -> np.ndarray:
    """The second figure's blue."""
    rgb = img.astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return (b > 120) & (b - r > 60) & (b - g > 20)


def _hit_fraction(mask: np.ndarray, pix: np.ndarray, radius: int = 4) -> float:
    hits = 0
    for x, y in pix:
        xi, yi = round(x), round(y)
        if 0 <= xi < mask.shape[1] and 0 <= yi < mask.shape[0]:
            hits += bool(mask[max(0, yi - radius) : yi + radius + 1,
                              max(0, xi - radius) : xi + radius + 1].any())
    return hits / len(pix)


def test_offscreen_export_draws_the_figure_where_its_joints_project(tmp_path):
    out = tmp_path / "frames"
    r = _mgview(str(AMC), "--export", str(out), "--range", "0:40", "--fps", "30",
                "--size", "640x360")
    assert r.returncode == 0, r.stderr
    pngs = sorted(out.glob("frame_*.png"))
    assert [p.name for p in pngs] == [f"frame_{i:06d}.png" for i in range(10)]
    sides = [json.loads(p.with_suffix(".json").read_text()) for p in pngs]
    assert [s["frame"] for s in sides] == list(range(0, 40, 4))
    for png, side in zip(pngs[::3], sides[::3], strict=True):
        img = _load_image(png)
        assert img.shape == (360, 640, 3)
        assert side["size"] == [640, 360]
        joints = np.array(side["joints"])
        assert joints.shape == (side["figure_joints"][0], 3)
        mask = _warm(img)
        assert _hit_fraction(mask, _project(side, joints)) >= 0.8
        # and no orange far from the figure
        pix = _project(side, joints)
        lo, hi = pix.min(axis=0) - 40, pix.max(axis=0) + 40
        far = mask.copy()
        far[int(max(lo[1], 0)) : int(hi[1]), int(max(lo[0], 0)) : int(hi[0])] = False
        assert far.sum() < 0.001 * far.size


def test_jpeg_export_of_two_clips_side_by_side_draws_both(tmp_path):
    out = tmp_path / "jpg"
    r = _mgview(str(AMC), str(BVH), "--export", str(out), "--format", "jpg", "--range",
                "100:102", "--size", "480x270")
    assert r.returncode == 0, r.stderr
    jpgs = sorted(out.glob("frame_*.jpg"))
    assert [p.name for p in jpgs] == ["frame_000100.jpg", "frame_000101.jpg"]  # their frames
    assert jpgs[0].read_bytes()[:3] == b"\xff\xd8\xff"   # JPEG, not PNG with another name
    side = json.loads(jpgs[1].with_suffix(".json").read_text())
    assert side["frame"] == 101 and side["track_frames"] == [101, 101]
    img = _load_image(jpgs[1])
    assert img.shape == (270, 480, 3)
    n0 = side["figure_joints"][0]
    joints = np.array(side["joints"])
    assert _hit_fraction(_warm(img), _project(side, joints[:n0])) >= 0.7
    assert _hit_fraction(_blue(img), _project(side, joints[n0:])) >= 0.7


def test_a_video_export_pipes_raw_frames_to_ffmpeg(tmp_path):
    fake = tmp_path / "bin" / "ffmpeg"
    fake.parent.mkdir()
    fake.write_text(
        f"#!{sys.executable}\n"
        "import json, sys\n"
        "data = sys.stdin.buffer.read()\n"
        "open(sys.argv[-1], 'w').write(json.dumps({'args': sys.argv[1:], 'bytes': len(data)}))\n")
    fake.chmod(0o755)
    env = _offscreen_env()
    env["PATH"] = f"{fake.parent}{os.pathsep}{env.get('PATH', '')}"
    video = tmp_path / "walk.mp4"
    r = _mgview(str(AMC), "--export", str(video), "--range", "0:3", "--size", "64x64", env=env)
    assert r.returncode == 0, r.stderr
    got = json.loads(video.read_text())
    assert got["bytes"] == 3 * 64 * 64 * 3
    args = got["args"]
    assert args[args.index("-s") + 1] == "64x64" and args[args.index("-r") + 1] == "120"
    assert args[args.index("-pix_fmt") + 1] == "rgb24"


def test_the_window_loop_runs_offscreen_and_keeps_its_state_file(tmp_path):
    state = tmp_path / "state.json"
    r = _mgview(str(AMC), "--offscreen", "--duration", "0.5", "--state", str(state),
                "--size", "320x240")
    assert r.returncode == 0, r.stderr
    st = json.loads(state.read_text())
    assert st["playing"] and st["frame"] > 0 and st["num_frames"] == 471
    assert st["size"] == [320, 240]
    assert st["time"] == pytest.approx(st["frame"] / 120.0, abs=1e-6)


# --------------------------------------------------------------------------- real window


class ViewApp:
    """A running mgview under Xvfb, found by its PID, its state read from --state."""

    def __init__(self, display: str, tmp: Path, *argv: str) -> None:
        self.env = dict(os.environ, DISPLAY=display, SDL_AUDIODRIVER="dummy",
                        PYGAME_HIDE_SUPPORT_PROMPT="1")
        for k in ("SDL_VIDEODRIVER", "PYOPENGL_PLATFORM"):
            self.env.pop(k, None)
        self.state_path = tmp / "state.json"
        self.stderr = open(tmp / "stderr.txt", "w")  # closed in stop()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "game.view.main", *argv, "--state", str(self.state_path)],
            env=self.env, cwd=tmp, stdout=subprocess.DEVNULL, stderr=self.stderr,
        )
        self.xdo("search", "--sync", "--onlyvisible", "--pid", str(self.proc.pid), timeout=60)
        # SDL may re-create its window while setting up GL, so look it up again once the
        # loop is drawing (it writes the state file after its first frame)
        self.wait(lambda s: True)
        out = self.xdo("search", "--sync", "--onlyvisible", "--pid", str(self.proc.pid))
        self.wid = out.split()[-1]
        self.xdo("windowfocus", "--sync", self.wid)

    def xdo(self, *args: str, timeout: float = 20) -> str:
        return subprocess.run(["xdotool", *args], env=self.env, capture_output=True, text=True,
                              timeout=timeout, check=True).stdout

    def state(self) -> dict | None:
        try:
            return json.loads(self.state_path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None

    def wait(self, ok, timeout: float = 60) -> dict:
        t0 = time.time()
        while True:
            s = self.state()
            if s is not None and ok(s):
                return s
            assert self.proc.poll() is None, "mgview exited early"
            assert time.time() - t0 < timeout, f"state never matched; last {s}"
            time.sleep(0.05)

    def key(self, name: str) -> None:
        # real key presses (XTEST) to the focused window; SDL ignores synthetic ones
        self.xdo("windowfocus", "--sync", self.wid)
        self.xdo("key", name)

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.key("Escape")
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.stderr.close()
        return self.proc.returncode


@pytest.mark.gui
def test_a_real_mouse_drag_on_the_slider_scrubs_to_the_frame_under_the_pointer(xvfb, tmp_path):
    app = ViewApp(xvfb, tmp_path, str(AMC), "--paused", "--size", "960x540")
    try:
        st = app.state()
        assert st["frame"] == 0 and not st["playing"]
        sl, n = st["slider"], st["num_frames"]
        target = 300
        # the documented mapping: frame f at x0 + (x1 - x0) f / (F - 1); a mouse pixel is read
        # at its centre, so the pixel containing that x picks f
        px = math.floor(sl["x0"] + (sl["x1"] - sl["x0"]) * target / (n - 1))
        y = str(round(sl["y"]))
        app.xdo("windowfocus", "--sync", app.wid)
        app.xdo("mousemove", "--window", app.wid, str(round(sl["x0"])), y)
        app.xdo("mousedown", "1")
        for x in (px // 3, 2 * px // 3, px + 150, px):   # past the target and back
            app.xdo("mousemove", "--window", app.wid, str(x), y)
            time.sleep(0.05)
        app.xdo("mouseup", "1")
        st = app.wait(lambda s: s["frame"] == target)
        assert not st["playing"] and st["time"] == pytest.approx(target / 120.0, abs=1e-6)
        app.key("Right")
        app.wait(lambda s: s["frame"] == target + 1)
        app.key("Left")
        app.key("Left")
        app.wait(lambda s: s["frame"] == target - 1)
        app.key("bracketright")
        app.wait(lambda s: s["speed"] == 2.0)
        # the frame on screen is the frame the state names: its joints project onto the figure
        time.sleep(2.0)  # let the follow camera settle on the new place
        shot = tmp_path / "shot.png"
        subprocess.run(["import", "-window", app.wid, str(shot)], env=app.env, check=True,
                       timeout=30)
        st = app.state()
        img = _load_image(shot)
        assert img.shape[:2] == (540, 960)
        assert _hit_fraction(_warm(img), _project(st, np.array(st["joints"])), 5) >= 0.8
        app.key("s")
        app.wait(lambda s: True)
        t0 = time.time()
        while not list(tmp_path.glob("mgview-*.png")) and time.time() - t0 < 10:
            time.sleep(0.1)
        assert _load_image(next(tmp_path.glob("mgview-*.png"))).shape[:2] == (540, 960)
        app.key("Home")
        st = app.wait(lambda s: s["frame"] == 0)
        assert not st["playing"]
    finally:
        code = app.stop()
    assert code == 0


def test_exported_hud_lines_have_no_interactive_state_and_count_frames_from_1(amc_16_15):
    v = Viewer([amc_16_15], paused=True)
    v.playhead.seek(470)
    live, exported = v.hud_lines()[0], v.hud_lines(export=True)[0]
    assert "frame 471 / 471" in live and "paused" in live
    assert exported.startswith("frame 471 / 471") and "paused" not in exported
    assert "speed" not in exported and "loop" not in exported


def test_the_clip_view_labels_the_slider_ticks(default_graph):
    text = "\n".join(Viewer(default_graph, paused=True, clip="16_15").hud_lines())
    assert "blue ticks below = nodes" in text and "pink marks above = transitions" in text


def test_mgview_with_no_display_points_to_its_own_offscreen_export(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("SDL_VIDEODRIVER",
                                                            "PYOPENGL_PLATFORM")}
    env.update(DISPLAY=":87", SDL_AUDIODRIVER="dummy", PYGAME_HIDE_SUPPORT_PROMPT="1")
    r = _mgview(str(AMC), env=env)
    assert r.returncode == 2
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1
    assert "no usable OpenGL display" in line and "mgview --export DIR" in line
    assert "mgplay" not in line
