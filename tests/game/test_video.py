"""``mgplay --record-video``: one clear line when ffmpeg is missing, a playable video when it
is there (ffmpeg from PATH, or the binary the imageio-ffmpeg package ships)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from tests.paths import ROOT

SIZE = (640, 360)


def _ffmpeg() -> str | None:
    found = shutil.which("ffmpeg")
    if found:
        return found
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    return imageio_ffmpeg.get_ffmpeg_exe()


def _mgplay(args: list[str], path: str, tmp_path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env.update(PATH=path, SDL_VIDEODRIVER="offscreen", PYOPENGL_PLATFORM="egl",
               SDL_AUDIODRIVER="dummy", PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "game.play.main", *args], env=env,
                          cwd=tmp_path, capture_output=True, text=True, timeout=600)


def test_without_ffmpeg_record_video_says_what_to_install_in_one_line(tmp_path):
    empty = tmp_path / "bin"
    empty.mkdir()
    r = _mgplay(["--offscreen", "--record-video", str(tmp_path / "out.mp4")], str(empty),
                tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert lines[0].startswith("mgplay: error: --record-video needs ffmpeg")
    assert "apt-get install ffmpeg" in lines[0]
    assert not (tmp_path / "out.mp4").exists()


def test_record_video_refuses_a_file_that_is_not_a_video_before_the_run(tmp_path):
    r = _mgplay(["--offscreen", "--record-video", str(tmp_path / "out.gif")],
                os.environ.get("PATH", ""), tmp_path)
    assert r.returncode == 2
    assert r.stderr.strip() == (f"mgplay: error: --record-video {tmp_path / 'out.gif'}: "
                                "expected a .mp4, .mkv, .mov file, found '.gif'")


def test_record_video_needs_a_window(tmp_path):
    script = tmp_path / "run.json"
    script.write_text(json.dumps({"duration": 1.0, "events": []}))
    r = _mgplay(["--headless", "--script", str(script), "--record-video",
                 str(tmp_path / "o.mp4")], os.environ.get("PATH", ""), tmp_path)
    assert r.returncode == 2 and "--record-video needs a window" in r.stderr


def test_record_video_writes_a_playable_video_at_sixty_frames_per_game_second(
        tmp_path, default_graph_path):
    ffmpeg = _ffmpeg()
    if ffmpeg is None:
        pytest.skip("needs ffmpeg on PATH or the imageio-ffmpeg package")
    tools = tmp_path / "bin"
    tools.mkdir()
    (tools / "ffmpeg").symlink_to(ffmpeg)
    script = tmp_path / "run.json"
    script.write_text(json.dumps({"duration": 2.0, "camera_heading": 0.0, "events": [
        {"t": 0.0, "key": "up", "down": True}]}))
    out = tmp_path / "walk.mp4"
    r = _mgplay([str(default_graph_path), "--offscreen", "--size", "x".join(map(str, SIZE)),
                 "--script", str(script), "--record-video", str(out)],
                f"{tools}{os.pathsep}{os.environ.get('PATH', '')}", tmp_path)
    assert r.returncode == 0, r.stderr
    assert out.stat().st_size > 10_000
    assert not list(tmp_path.glob(".walk*"))  # the temporary name is gone
    # decode it back: every frame, at the size asked for
    dec = subprocess.run([ffmpeg, "-v", "error", "-i", str(out), "-f", "rawvideo",
                          "-pix_fmt", "rgb24", "-"], capture_output=True, timeout=120)
    assert dec.returncode == 0, dec.stderr
    w, h = SIZE
    frames = np.frombuffer(dec.stdout, np.uint8).reshape(-1, h, w, 3)
    assert len(frames) == pytest.approx(2.0 * 60 + 1, abs=2)
    last = frames[-1].astype(int)
    warm = (last[..., 0] > 150) & (last[..., 0] - last[..., 2] > 60)  # the figure
    assert warm.sum() > 200
    assert np.abs(frames[0].astype(int) - last).mean() > 0.5  # it moved
