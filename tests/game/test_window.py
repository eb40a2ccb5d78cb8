"""The platform window under a real X server: it opens, and it stays a real window."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

from tests.paths import ROOT

pytestmark = pytest.mark.gui

#: A child that opens the game's window, reports its driver and MSAA, and keeps it open.
#: ``recreate`` forces the path where a context is made with MSAA first and then re-created
#: without it (what a CPU rasteriser that is not known in advance gives).
CHILD = """
import sys, time
import game.window as gw
if sys.argv[1] == "recreate":
    gw.software_gl_expected = lambda: False
w = gw.Window(size=(320, 240))
import pygame
print(pygame.display.get_driver(), w.samples, flush=True)
t0 = time.time()
while time.time() - t0 < 20 and not sys.stdin.closed:
    w.poll_events()
    w.swap()
    time.sleep(0.02)
"""


def _env(display: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("SDL_VIDEODRIVER", "PYOPENGL_PLATFORM", "SDL_VIDEO_X11_FORCE_EGL")}
    env.update(DISPLAY=display, SDL_AUDIODRIVER="dummy", PYGAME_HIDE_SUPPORT_PROMPT="1",
               PYTHONPATH=str(ROOT))
    return env


def _launch(display: str, mode: str) -> tuple[str, str]:
    """(the child's driver line, the visible window ids xdotool finds for its PID)."""
    env = _env(display)
    proc = subprocess.Popen([sys.executable, "-c", CHILD, mode], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline().strip()
        time.sleep(0.3)  # a window that vanishes does so right after its context is set up
        found = subprocess.run(["xdotool", "search", "--onlyvisible", "--pid", str(proc.pid)],
                               env=env, capture_output=True, text=True, timeout=20).stdout
        alive = proc.poll() is None
    finally:
        proc.kill()
        _, err = proc.communicate(timeout=20)
    assert alive, f"the window process ended: {err[-2000:]}"
    return line, found.strip()


@pytest.mark.parametrize("mode", ["auto", "recreate"])
def test_the_window_opens_as_a_real_x_window_every_time(xvfb, mode):
    for i in range(10):
        line, windows = _launch(xvfb, mode)
        assert line.split()[0] == "x11", f"launch {i}: driver {line!r}"
        assert windows, f"launch {i}: no visible window"


def test_auto_msaa_is_off_before_the_first_window_where_gl_runs_on_the_cpu(xvfb):
    from game.window import software_gl_expected

    line, _ = _launch(xvfb, "auto")
    if software_gl_expected():
        assert line.split()[1] == "0"


def test_a_display_that_cannot_be_opened_is_reported_in_one_line():
    env = _env(":87")  # no X server there
    r = subprocess.run([sys.executable, "-c",
                        "import game.window as gw\n"
                        "try:\n    gw.Window(size=(320, 240))\n"
                        "except gw.DisplayUnavailable as e:\n    print('unavailable:', e)\n"],
                       env=env, capture_output=True, text=True, timeout=60)
    assert r.stdout.startswith("unavailable:"), r.stdout + r.stderr
    assert len(r.stdout.strip().splitlines()) == 1
