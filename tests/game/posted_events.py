"""A child process for the posted-event tests: runs mgplay's GameApp offscreen, posts pygame
events between frames (gamepad, dropped files, keys) and prints what happened as JSON.

Usage: ``python tests/game/posted_events.py SCENARIO GRAPH OUT_DIR [OTHER_GRAPH]``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from game.window import configure_platform

configure_platform(True)

import pygame  # noqa: E402

from game.play.app import GameApp  # noqa: E402
from motiongraph.runtime.graph import MotionGraph  # noqa: E402


class Driver:
    """The app with a clock that advances 1/60 s per frame."""

    def __init__(self, graph: Path, out: Path, size: tuple[int, int] = (640, 360)) -> None:
        self.now = 0.0
        self.log = out / "play.jsonl"
        self.app = GameApp(MotionGraph.load(graph), size=size, offscreen=True,
                           log_path=str(self.log), clock=lambda: self.now)
        self.app.open()

    def frames(self, n: int) -> None:
        for _ in range(n):
            self.now += 1 / 60
            assert self.app.frame(), "the game ended"

    def post(self, kind: str, **fields) -> None:
        pygame.event.post(pygame.event.Event(getattr(pygame, kind), **fields))

    def key(self, key: int) -> None:
        self.post("KEYDOWN", key=key, mod=0, unicode="", scancode=0)
        self.post("KEYUP", key=key, mod=0, unicode="", scancode=0)

    def records(self) -> list[dict]:
        return [json.loads(x) for x in self.log.read_text().splitlines()]


def gamepad(d: Driver) -> dict:
    out = {}
    d.frames(30)
    yaw0 = d.records()[-1]["camera_yaw"]
    # left stick half left: walk screen-left, i.e. toward the camera heading + 90 degrees
    d.post("JOYAXISMOTION", joy=0, instance_id=0, axis=0, value=-0.6)
    d.post("JOYAXISMOTION", joy=0, instance_id=0, axis=1, value=0.0)
    d.frames(300)
    recs = d.records()
    out["left"] = {"camera_yaw0": yaw0, "heading": recs[-1]["heading"],
                   "gaits": sorted({r["gait"] for r in recs[-120:]})}
    # full tilt: run
    d.post("JOYAXISMOTION", joy=0, instance_id=0, axis=0, value=-1.0)
    n = len(d.records())
    d.frames(240)
    out["full"] = {"gaits": sorted({r["gait"] for r in d.records()[n:]})}
    # centre the stick, then the south button: a jump (a press and release in one frame)
    d.post("JOYAXISMOTION", joy=0, instance_id=0, axis=0, value=0.0)
    d.frames(60)
    n = len(d.records())
    d.post("JOYBUTTONDOWN", joy=0, instance_id=0, button=0)
    d.post("JOYBUTTONUP", joy=0, instance_id=0, button=0)
    d.frames(420)
    out["button"] = {"gaits": sorted({r["gait"] for r in d.records()[n:]})}
    # the right stick orbits the camera: pushed right for 1 s
    yaw1 = d.records()[-1]["camera_yaw"]
    d.post("JOYAXISMOTION", joy=0, instance_id=0, axis=3, value=1.0)
    d.frames(60)
    d.post("JOYAXISMOTION", joy=0, instance_id=0, axis=3, value=0.0)
    d.frames(2)
    yaw2 = d.records()[-1]["camera_yaw"]
    out["orbit_deg"] = (yaw2 - yaw1 + 180) % 360 - 180
    # SDL game-controller events: stick straight down walks toward the camera
    d.post("CONTROLLERAXISMOTION", instance_id=1, axis=1, value=32767)
    d.frames(300)
    recs = d.records()
    out["controller"] = {"camera_yaw0": recs[-300]["camera_yaw"], "heading": recs[-1]["heading"]}
    return out


def drop(d: Driver, other: Path) -> dict:
    out = {}
    d.frames(10)
    bad = Path(d.log.parent / "notes.txt")
    bad.write_text("not a graph\n")
    d.post("DROPFILE", file=str(bad))
    d.frames(5)
    out["bad"] = {"messages": list(d.app.hud._messages), "labels": list(d.app.graph.labels)}
    n = len(d.records())
    d.frames(30)
    out["bad"]["ticks_after"] = len(d.records()) - n
    d.app.window.save_screenshot(d.log.parent / "bad_drop.png")
    d.post("DROPFILE", file=str(other))
    d.frames(5)
    out["good"] = {"messages": list(d.app.hud._messages), "labels": list(d.app.graph.labels),
                   "joints": len(d.records()[-1]["joints"])}
    d.key(pygame.K_SPACE)  # this graph has no jump: the controller says so, on screen
    d.frames(10)
    out["space"] = {"messages": list(d.app.hud._messages)}
    img = d.app.window.read_pixels()
    d.app.window.save_screenshot(d.log.parent / "message.png")
    # the message panel's amber edge, in the bottom half of the window
    rgb = img.astype(int)
    amber = (rgb[..., 0] > 230) & (abs(rgb[..., 1] - 190) < 25) & (rgb[..., 2] < 110)
    out["space"]["amber_rows"] = sorted({int(y) for y in amber.nonzero()[0]})[:1]
    d.key(pygame.K_F11)  # no fullscreen offscreen: said on screen, the game goes on
    d.frames(5)
    out["f11"] = {"messages": list(d.app.hud._messages)}
    return out


def main() -> int:
    scenario, graph, out = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    d = Driver(graph, out)
    try:
        facts = gamepad(d) if scenario == "gamepad" else drop(d, Path(sys.argv[4]))
    finally:
        d.app.close()
    print(json.dumps(facts))
    return 0


if __name__ == "__main__":
    sys.exit(main())
