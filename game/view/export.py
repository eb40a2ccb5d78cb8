"""mgview's export: frames rendered offscreen into numbered images with JSON sidecars, or
piped to ffmpeg as a video."""

from __future__ import annotations

import json
import math
import shutil
import subprocess
from pathlib import Path

import numpy as np

from game.view.frame import VIEW_YAW, figure_scene, frame_camera, sidecar
from game.view.slider import draw as draw_slider
from game.view.sources import UsageError
from game.view.viewer import Viewer
from motiongraph.core.errors import MotionGraphError
from motiongraph.scene.room import Room

#: Output suffixes that mean "a video through ffmpeg" for --export.
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov", ".webm", ".avi", ".gif")
#: Image format name to file suffix, for --export DIR and for screenshots.
IMAGE_FORMATS = {"png": ".png", "jpg": ".jpg", "jpeg": ".jpg"}


def parse_range(text: str | None, num_frames: int) -> tuple[int, int]:
    """``A:B`` (Python slice semantics: frames A … B-1; either end may be left out) to
    (A, B) within the timeline.

    Examples
    --------
    >>> parse_range("10:20", 100), parse_range(":5", 100), parse_range("90:", 100)
    ((10, 20), (0, 5), (90, 100))
    """
    if text is None:
        return 0, num_frames
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        a = int(parts[0]) if parts[0].strip() else 0
        b = int(parts[1]) if parts[1].strip() else num_frames
    except ValueError:
        raise UsageError(f"--range expects FIRST:STOP frame numbers such as 0:120, "
                         f"found '{text}'") from None
    if not 0 <= a < b <= num_frames:
        raise UsageError(f"--range {text}: expected 0 <= FIRST < STOP <= {num_frames} "
                         f"(the timeline has {num_frames} frames)")
    return a, b


def export_times(first: int, stop: int, timeline_fps: float, fps: float) -> np.ndarray:
    """Times (s) of the exported frames: from frame ``first`` every 1 / ``fps`` seconds
    while the timeline frame is below ``stop``.

    Examples
    --------
    >>> export_times(0, 40, 120.0, 30.0).size   # frames 0, 4, …, 36
    10
    """
    t0 = first / timeline_fps
    t_last = (stop - 1) / timeline_fps
    n = math.floor((t_last - t0) * fps + 1e-9) + 1
    return t0 + np.arange(n) / fps


def export(viewer: Viewer, dest: Path, fmt: str = "png", frames: tuple[int, int] | None = None,
           fps: float | None = None, size: tuple[int, int] = (1280, 720),
           hud: bool = False, room: Room | None = None) -> str:
    """Render frames offscreen into numbered images with JSON sidecars, or into a video.

    Parameters
    ----------
    viewer : Viewer
    dest : Path
        A folder for images (made if missing), or a file with a suffix in
        :data:`VIDEO_SUFFIXES` for a video through ffmpeg.
    fmt : {"png", "jpg"}
        Image format.
    frames : (first, stop), optional
        Timeline frames first … stop-1 (default: all).
    fps : float, optional
        Output rate (default: the timeline's).
    size : (width, height)
    hud : bool
        Draw the HUD and the slider too.
    room : Room, optional
        A room drawn around the clips (``--scene``).

    Returns
    -------
    str
        A one-line summary of what was written (mgview prints it after its name).

    Raises
    ------
    MotionGraphError
        No ffmpeg for a video, an unusable destination, or ffmpeg failing.

    Notes
    -----
    Image ``frame_NNNNNN.png`` (NNNNNN: the frame at the export rate, which at the clip's own
    rate is the 0-based timeline frame shown) comes with ``frame_NNNNNN.json``: the
    timeline frame and time, each track's frame, the joints drawn (all figures,
    concatenated; ``figure_joints`` gives the counts) and the camera's view and projection
    matrices, row-major, as :func:`game.render.camera.camera_record` writes them.
    """
    from game.render.camera import FollowCamera
    from game.render.hud import Hud
    from game.render.renderer import Renderer, Scene
    from game.window import Window

    video = dest.suffix.lower() in VIDEO_SUFFIXES
    ffmpeg = find_ffmpeg(dest) if video else None
    if not video:
        if dest.exists() and not dest.is_dir():
            raise UsageError(f"--export {dest}: expected a folder for the images, or a video "
                             f"file ending in {', '.join(VIDEO_SUFFIXES)}")
        dest.mkdir(parents=True, exist_ok=True)
    first, stop = frames if frames is not None else (0, viewer.show.num_frames)
    out_fps = float(fps or viewer.show.fps)
    times = export_times(first, stop, viewer.show.fps, out_fps)
    viewer.playhead.playing = False
    window = Window(size=size, offscreen=True)
    viewer.resize(*window.size)
    proc = None
    try:
        renderer = Renderer()
        renderer.init_gl()
        renderer.resize(*window.size)
        if room is not None:
            from game.render.room import room_drawing

            renderer.set_room(room_drawing(room))
        overlay = None
        if hud:
            overlay = Hud()
            overlay.init_gl()
        camera = FollowCamera()
        viewer.playhead.seek(math.floor(times[0] * viewer.show.fps + 1e-9))
        frame_camera(camera, viewer, VIEW_YAW)
        w, h = window.size
        if ffmpeg is not None:
            proc = _start_ffmpeg(ffmpeg, dest, (w, h), out_fps)
        suffix = IMAGE_FORMATS[fmt]
        # files are numbered by frame at the export rate, so that at the clip's own rate
        # an image carries the (0-based) timeline frame it shows
        numbers = np.rint(times * out_fps).astype(np.int64)
        for i, t in enumerate(times):
            viewer.playhead.seek(math.floor(t * viewer.show.fps + 1e-9))
            if i:
                camera.update(1.0 / out_fps, viewer.focus(), None)
            renderer.render(camera, figure_scene(viewer, Scene, float(t)))
            if overlay is not None:
                draw_slider(overlay, viewer.slider, viewer.playhead.frame)
                overlay.set_lines(viewer.hud_lines(export=True)[:-1])
                overlay.draw(w, h)
            if proc is not None:
                _feed(proc, window.read_pixels().tobytes(), dest)
            else:
                path = dest / f"frame_{numbers[i]:06d}{suffix}"
                window.save_screenshot(path)
                side = sidecar(viewer, camera, (w, h))
                side.update(index=i, export_time=round(float(t), 6))
                from motiongraph.core.atomic import atomic_write_text

                atomic_write_text(path.with_suffix(".json"),
                                  json.dumps(side, separators=(",", ":")) + "\n")
            window.swap()
        if proc is not None:
            _finish_ffmpeg(proc, dest)
            proc = None
            return f"wrote {dest}: {len(times)} frames {w}x{h} at {out_fps:g} fps"
        return (f"wrote {len(times)} {fmt} images {w}x{h} with JSON sidecars to {dest} "
                f"(timeline frames {first} to {stop - 1} at {out_fps:g} fps)")
    finally:
        if proc is not None:
            proc.kill()
            proc.wait()
        window.close()


def find_ffmpeg(dest: Path) -> str:
    """The ffmpeg binary on PATH, or a one-line error saying what to do instead."""
    path = shutil.which("ffmpeg")
    if path is None:
        raise MotionGraphError(
            f"--export {dest}: writing a video needs ffmpeg on PATH, and there is none; "
            f"install ffmpeg, or export images with --export DIR --format png")
    if not dest.parent.is_dir():
        raise UsageError(f"--export {dest}: the folder {dest.parent} does not exist")
    return path


def _start_ffmpeg(ffmpeg: str, dest: Path, size: tuple[int, int],
                  fps: float) -> subprocess.Popen:
    w, h = size
    cmd = [ffmpeg, "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
           "-s", f"{w}x{h}", "-r", f"{fps:g}", "-i", "-", "-an"]
    if dest.suffix.lower() != ".gif":
        # yuv420p plays everywhere but needs even sizes
        cmd += ["-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-pix_fmt", "yuv420p"]
    return subprocess.Popen([*cmd, str(dest)], stdin=subprocess.PIPE,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _feed(proc: subprocess.Popen, data: bytes, dest: Path) -> None:
    try:
        proc.stdin.write(data)
    except BrokenPipeError:
        # run_cli treats a broken pipe as a closed stdout (exit 0): report ffmpeg's reason
        _finish_ffmpeg(proc, dest)
        raise MotionGraphError(f"--export {dest}: ffmpeg stopped reading frames") from None


def _finish_ffmpeg(proc: subprocess.Popen, dest: Path) -> None:
    try:
        proc.stdin.close()
    except BrokenPipeError:
        pass
    err = proc.stderr.read().decode(errors="replace").strip()
    proc.stderr.close()
    if proc.wait() != 0:
        last = err.splitlines()[-1] if err else f"exit status {proc.returncode}"
        raise MotionGraphError(f"--export {dest}: ffmpeg failed: {last}")
