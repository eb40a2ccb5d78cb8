"""``mgplay --record-video out.mp4``: the frames shown, piped to ffmpeg as they are drawn.

ffmpeg is an outside program: :func:`find_ffmpeg` looks for it on ``PATH`` and
:func:`check_video_output` refuses the option, in one line saying what to install, before
any window opens. Each rendered frame is read back (``glReadPixels``, before the swap) and
written to ffmpeg's standard input as raw RGB; ffmpeg encodes H.264 (``yuv420p``, which
every player plays) at :data:`VIDEO_FPS`, with x264's fastest preset (on a CPU rasteriser
the encoder shares the cores with the game: the ``ultrafast`` preset costs about 12 ms of
CPU per 1280x720 frame where ``veryfast`` costs 31). Frames are written at that rate of *simulated*
time: when the game renders faster, frames are skipped, and when it renders slower, the
last one is repeated, so the video plays at the game's speed whatever the machine. (A
scripted run recorded to video ticks once per frame instead, so nothing is repeated: see
:class:`game.play.app.GameApp`.)
"""

from __future__ import annotations

import logging
import shutil
import subprocess
from pathlib import Path

import numpy as np

from motiongraph.core.atomic import check_output_path
from motiongraph.core.errors import MotionGraphError

log = logging.getLogger(__name__)

#: Frames per second of the written video.
VIDEO_FPS = 60
#: What to install when ffmpeg is missing.
INSTALL_HINT = "install ffmpeg (Debian/Ubuntu: apt-get install ffmpeg; macOS: brew install ffmpeg)"
#: Suffixes ffmpeg is asked to write (the container follows the suffix).
VIDEO_SUFFIXES = (".mp4", ".mkv", ".mov")


def find_ffmpeg() -> str | None:
    """The ffmpeg program on ``PATH``, or None."""
    return shutil.which("ffmpeg")


def check_video_output(path: str) -> str:
    """Refuse ``--record-video PATH`` before the run unless it can be written.

    Returns
    -------
    str
        The ffmpeg program to use.

    Raises
    ------
    MotionGraphError
        One line: ffmpeg is missing (with what to install), the suffix is not a video
        container ffmpeg is asked for, or the path cannot be written.
    """
    target = Path(path)
    if target.suffix.lower() not in VIDEO_SUFFIXES:
        raise MotionGraphError(f"--record-video {target}: expected a "
                               f"{', '.join(VIDEO_SUFFIXES)} file, found '{target.suffix}'")
    check_output_path(target, "--record-video")
    ffmpeg = find_ffmpeg()
    if ffmpeg is None:
        raise MotionGraphError(f"--record-video needs ffmpeg, which is not on PATH: "
                               f"{INSTALL_HINT}")
    return ffmpeg


class VideoWriter:
    """Feeds frames to an ffmpeg process that writes ``path``.

    Parameters
    ----------
    path : str
        Output file (its suffix picks the container).
    size : (width, height)
        Frame size, pixels; frames of another size (after a resize) are scaled to it.
    ffmpeg : str
        The ffmpeg program (:func:`check_video_output`).
    fps : int
        Frames per second of simulated time.

    Notes
    -----
    ffmpeg writes to a temporary name beside ``path`` that :meth:`close` renames over it, so
    an interrupted run never leaves a half-written file under the asked name.
    """

    def __init__(self, path: str, size: tuple[int, int], ffmpeg: str,
                 fps: int = VIDEO_FPS) -> None:
        self.path = Path(path)
        w, h = (int(size[0]) // 2 * 2, int(size[1]) // 2 * 2)  # yuv420p needs even sizes
        self.size = (w, h)
        self.fps = fps
        self.frames = 0
        self._tmp = self.path.with_name(f".{self.path.stem}.part{self.path.suffix}")
        self._proc = subprocess.Popen(
            [ffmpeg, "-hide_banner", "-loglevel", "error", "-y", "-f", "rawvideo",
             "-pix_fmt", "rgb24", "-s", f"{w}x{h}", "-framerate", str(fps), "-i", "-",
             "-an", "-c:v", "libx264", "-preset", "ultrafast", "-pix_fmt", "yuv420p",
             "-movflags", "+faststart", str(self._tmp)],
            stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)

    def frames_due(self, sim_time: float) -> int:
        """How many copies of the frame now showing make the video reach ``sim_time``."""
        return max(0, int(sim_time * self.fps + 1e-6) + 1 - self.frames)

    def write(self, pixels: np.ndarray, copies: int = 1) -> None:
        """Append ``copies`` copies of one frame, (H, W, 3) uint8 RGB with row 0 at the top."""
        if copies <= 0:
            return
        w, h = self.size
        if pixels.shape[:2] != (h, w):
            rows = np.linspace(0, pixels.shape[0] - 1, h).round().astype(int)
            cols = np.linspace(0, pixels.shape[1] - 1, w).round().astype(int)
            pixels = pixels[rows][:, cols]
        data = np.ascontiguousarray(pixels, dtype=np.uint8).tobytes()
        try:
            for _ in range(copies):
                self._proc.stdin.write(data)
        except BrokenPipeError:
            raise MotionGraphError(f"--record-video {self.path}: ffmpeg stopped: "
                                   f"{self._error()}") from None
        self.frames += copies

    def _error(self) -> str:
        err = self._proc.stderr.read().decode(errors="replace") if self._proc.stderr else ""
        return " ".join(err.split())[-300:] or f"exit status {self._proc.poll()}"

    def close(self) -> None:
        """Finish the file (waits for ffmpeg) and move it to its name; idempotent."""
        if self._proc.stdin is None or self._proc.stdin.closed:
            return
        try:
            self._proc.stdin.close()
        except BrokenPipeError:
            pass
        code = self._proc.wait()
        if code != 0 or not self._tmp.exists():
            message = self._error()
            self._tmp.unlink(missing_ok=True)
            raise MotionGraphError(f"--record-video {self.path}: ffmpeg failed: {message}")
        self._tmp.replace(self.path)
        log.warning("wrote %s (%d frames at %d fps)", self.path, self.frames, self.fps)
