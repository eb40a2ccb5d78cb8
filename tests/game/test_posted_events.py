"""mgplay's game loop offscreen with posted pygame events: a gamepad steers, jumps and orbits;
a dropped graph file is played, a bad one is reported on screen; controller messages are
shown on screen (the child tests/game/posted_events.py runs the game and reports)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from tests.conftest import CMU_DIR
from tests.paths import ROOT

CHILD = ROOT / "tests" / "game" / "posted_events.py"


def _run(*args: str) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env.update(SDL_VIDEODRIVER="offscreen", PYOPENGL_PLATFORM="egl", SDL_AUDIODRIVER="dummy",
               PYGAME_HIDE_SUPPORT_PROMPT="1", PYTHONPATH=str(ROOT))
    r = subprocess.run([sys.executable, str(CHILD), *map(str, args)], env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.fixture(scope="module")
def walk_graph(tmp_path_factory):
    """A graph of two walks (takes 16_15 and 16_16): it has no jump and no run."""
    out = tmp_path_factory.mktemp("walk") / "walk.bin"
    r = subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "-q", "-o", str(out),
                        str(CMU_DIR / "16_15.amc"), str(CMU_DIR / "16_16.amc")],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out


def _turn(a: float, b: float) -> float:
    """b - a in degrees, wrapped to [-180, 180)."""
    return (b - a + 180) % 360 - 180


def test_a_gamepad_steers_any_way_runs_at_full_tilt_jumps_and_orbits(default_graph_path,
                                                                     tmp_path):
    facts = _run("gamepad", default_graph_path, tmp_path)
    left = facts["left"]
    # stick half left: the character turns to screen-left of the camera at the tilt, walking
    assert abs(_turn(left["camera_yaw0"] + 90.0, left["heading"])) < 25.0
    assert left["gaits"] == ["walk"]
    assert "run" in facts["full"]["gaits"]
    assert "jump" in facts["button"]["gaits"]
    # right stick right for 1 s at 150 deg/s: the view turns right (yaw decreases)
    assert facts["orbit_deg"] == pytest.approx(-150.0, abs=10.0)
    # an SDL game controller's stick straight down: toward where the camera was
    ctl = facts["controller"]
    assert abs(_turn(ctl["camera_yaw0"] + 180.0, ctl["heading"])) < 25.0


def test_a_dropped_graph_is_played_and_a_bad_file_is_reported_on_screen(default_graph_path,
                                                                         walk_graph, tmp_path):
    facts = _run("drop", default_graph_path, tmp_path, walk_graph)
    bad = facts["bad"]
    assert bad["messages"] == ["cannot play notes.txt: not a motiongraph graph file: it starts "
                               "with b'not a gr', which looks like a text file"]
    assert "walk" in bad["labels"] and bad["ticks_after"] >= 29  # the game went on
    good = facts["good"]
    assert good["labels"] == ["walk"]  # a walk clip, labelled from its motion
    assert good["messages"][-1] == "playing walk.bin (motions: walk)"
    # the controller's note about Space reaches the screen, in the message panel
    assert facts["space"]["messages"][-1] == "this graph has no jump motion: Space is ignored"
    assert facts["space"]["amber_rows"] and facts["space"]["amber_rows"][0] > 180
    assert facts["f11"]["messages"][-1] == "fullscreen needs a window: this run is offscreen"
