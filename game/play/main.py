"""``mgplay``: steer a motion-graph character with the arrow keys, or click where it should go.

``mgplay graph.bin`` opens the game window; with no argument it plays the bundled default
graph (built on first use and cached). ``--headless --script run.json`` runs a script with
no window at all (no pygame or OpenGL is imported then).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from motiongraph.cli.common import EXIT_BAD_INPUT, run_cli, window_size
from motiongraph.core.atomic import check_output_folder, check_output_path
from motiongraph.core.errors import MotionGraphError

if TYPE_CHECKING:
    from motiongraph.runtime.controller import ControllerParams
    from motiongraph.runtime.graph import MotionGraph
    from motiongraph.scene.floormap import FloorMap
    from motiongraph.sim.script import Script


#: Longest run, simulated seconds (as for a script's ``duration``).
MAX_DURATION_S = 24 * 3600.0
#: Largest ``--screenshot-every`` interval, frames.
MAX_SCREENSHOT_EVERY = 1_000_000
#: Fastest ``--turn-assist`` rate, degrees per second.
MAX_TURN_ASSIST = 720.0


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad command line in one line (no usage block), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _bounded(kind: type, low: float, high: float, unit: str,
             low_open: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite ``kind`` number in [low, high] (or (low, high])."""

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected {'a whole number' if kind is int else 'a number'}, "
                f"found {text[:40]!r}") from None
        below = value <= low if low_open else value < low
        if not math.isfinite(value) or below or value > high:
            lo, hi = _figure(low), _figure(high)
            span = f"above {lo} and at most {hi}" if low_open else f"{lo} to {hi}"
            raise argparse.ArgumentTypeError(f"expected {span} {unit}, found {text[:40]!r}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type in its messages
    return parse


def _figure(value: float) -> str:
    """``value`` for a message: whole numbers in full (1000000, not 1e+06)."""
    return str(int(value)) if float(value).is_integer() else f"{value:g}"


def _size(text: str) -> tuple[int, int]:
    """An argparse type: ``--size WIDTHxHEIGHT``."""
    try:
        return window_size(text)
    except MotionGraphError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("--size ")) from None


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of mgplay; every numeric option is range-checked as it is parsed."""
    p = _Parser(
        prog="mgplay",
        description="Play a motion graph: arrow keys steer (Shift runs, Space jumps), "
        "a left click sends the character to a floor point.",
    )
    p.add_argument("graph", nargs="?", help="graph file (default: the bundled graph)")
    p.add_argument("--size", type=_size, default=(1280, 720),
                   help="window size WxH, 64 to 16384 pixels each (default 1280x720)")
    p.add_argument("--fullscreen", action="store_true")
    p.add_argument("--headless", action="store_true", help="no window; needs --script")
    p.add_argument("--offscreen", action="store_true",
                   help="render with no display (SDL offscreen + EGL), e.g. for tests")
    p.add_argument("--script", help="drive the run from a JSON input script")
    p.add_argument("--duration", type=_bounded(float, 0.0, MAX_DURATION_S, "seconds", True),
                   help="stop after this many simulated seconds (up to 86400)")
    p.add_argument("--log", help="write a per-tick JSON-lines log")
    p.add_argument("--record", help="save the motion played (.bvh, or .amc with .asf)")
    p.add_argument("--save-script", help="save this run's input as a replayable script")
    p.add_argument("--screenshot-every", type=_bounded(int, 0, MAX_SCREENSHOT_EVERY, "frames"),
                   default=0, metavar="N",
                   help="save every N-th rendered frame as PNG into --out")
    p.add_argument("--out", default="frames", help="folder for --screenshot-every")
    p.add_argument("--record-video", metavar="OUT.mp4",
                   help="write the frames shown to a video (.mp4, .mkv or .mov) at 60 fps of "
                        "game time; needs ffmpeg on PATH")
    p.add_argument("--rebuild", action="store_true", help="rebuild the cached default graph")
    p.add_argument("--stats", help="write frame-time statistics (JSON) on exit")
    p.add_argument("--no-footlock", action="store_true", help="turn off foot locking")
    p.add_argument("--turn-assist", type=_bounded(float, 0.0, MAX_TURN_ASSIST, "degrees per s"),
                   default=90.0, metavar="DEG_PER_S",
                   help="extra turn toward the steering direction, at most this rate on top "
                        "of the graph's motion (default 90; 0 plays the pure motion graph)")
    p.add_argument("--stop-on-release", action="store_true",
                   help="stop and stand when the arrow keys are let go (default: walk on)")
    p.add_argument("--blend", choices=("crossfade", "inertialize"), default="crossfade",
                   help="how transitions are blended (default crossfade)")
    p.add_argument("--control", choices=("policy", "search", "hybrid"), default=None,
                   help="how steering picks edges: the policy baked with the graph "
                        "(mgbuild --policies; a graph without one searches), the "
                        "branch-and-bound search, or the search refining the policy's walk "
                        "(default: the controller's, see README)")
    p.add_argument("--scene", metavar="FILE|default",
                   help="walk in a room: a scene file (JSON), or 'default' for the bundled "
                        "room; clicks plan around the obstacles, steering stops or turns "
                        "along a wall, and the log gains each tick's clearance")
    return p


def resolve_scene(arg: str | None) -> FloorMap | None:
    """The room ``--scene`` names, ready for the simulation (None without the option).

    Raises
    ------
    FormatError
        The scene file is missing or malformed (one line naming it).
    """
    if arg is None:
        return None
    import numpy as np

    from motiongraph.scene import FloorMap, load_scene

    floor = FloorMap(load_scene(arg))
    if floor.clearance(np.zeros(2)) < floor.radius:
        print(f"mgplay: the character starts at the origin, within {floor.radius:g} m of an "
              f"obstacle of {arg}", file=sys.stderr)
    return floor


def resolve_graph(arg: str | None, rebuild: bool = False) -> MotionGraph:
    """Load the graph named on the command line, or the cached default graph."""
    from motiongraph.cli.policies import default_graph_with_policies
    from motiongraph.runtime.graph import MotionGraph

    if arg is None:
        path = default_graph_with_policies(
            rebuild, announce=lambda s: print(f"mgplay: {s}", file=sys.stderr))
    else:
        path = Path(arg)
    return MotionGraph.load(path)


def check_outputs(args: argparse.Namespace) -> str | None:
    """Refuse, before the run, every output the run could not write.

    Returns
    -------
    str or None
        The ffmpeg program for ``--record-video`` (None without it).

    Raises
    ------
    MotionGraphError
        One line naming the option and the path (or, for ``--record-video``, what to
        install).
    """
    for option in ("log", "save_script", "stats"):
        path = getattr(args, option)
        if path:
            check_output_path(path, f"--{option.replace('_', '-')}")
    if args.record:
        record = Path(args.record)
        if record.suffix.lower() not in (".bvh", ".amc"):
            raise MotionGraphError(
                f"--record {record}: expected a .bvh or .amc file, found '{record.suffix}'")
        check_output_path(record, "--record")
        if record.suffix.lower() == ".amc":
            check_output_path(record.with_suffix(".asf"), "--record (its .asf)")
    if args.screenshot_every:
        check_output_folder(args.out, "--out")
    if args.record_video:
        if args.headless:
            raise MotionGraphError("--record-video needs a window (leave out --headless; "
                                   "--offscreen records with no display)")
        from game.play.video import check_video_output

        return check_video_output(args.record_video)
    return None


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    if args.headless and not args.script:
        raise MotionGraphError("--headless needs --script run.json (the input to play)")
    ffmpeg = check_outputs(args)
    script = None
    if args.script:
        from motiongraph.sim.script import load_script

        script = load_script(args.script)
    scene = resolve_scene(args.scene)
    graph = resolve_graph(args.graph, args.rebuild)
    from motiongraph.runtime.controller import ControllerParams

    params = ControllerParams(foot_lock=not args.no_footlock, blend=args.blend,
                              heading_assist_deg_s=args.turn_assist,
                              stop_on_release=args.stop_on_release,
                              control=args.control or ControllerParams.control)
    if args.headless:
        return _headless(graph, script, args, params, scene)
    from game.play.app import GameApp

    app = GameApp(graph, size=args.size, fullscreen=args.fullscreen, offscreen=args.offscreen,
                  script=script, duration=args.duration, log_path=args.log,
                  record_path=args.record, save_script=args.save_script,
                  screenshot_every=args.screenshot_every, out_dir=args.out,
                  stats_path=args.stats, params=params,
                  video=(args.record_video, ffmpeg) if ffmpeg else None, scene=scene)
    return app.run()


def _headless(graph: MotionGraph, script: Script, args: argparse.Namespace,
              params: ControllerParams, scene: FloorMap | None = None) -> int:
    from motiongraph.mocap.save import save_motion
    from motiongraph.sim.headless import run_script

    if args.duration:
        from dataclasses import replace

        script = replace(script, duration=args.duration)
    result = run_script(graph, script, log_path=args.log, params=params,
                        record=bool(args.record), scene=scene)
    for m in result.messages:
        print(f"mgplay: {m}", file=sys.stderr)
    if result.motion is not None:
        save_motion(args.record, result.motion)
    if args.save_script:
        script.save(args.save_script)
    last = result.last_record or {}
    print(json.dumps({"ticks": result.ticks, "final_root": last.get("root"),
                      "events": [e for _, e in result.events], "actions": result.actions}))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mgplay``."""
    return run_cli("mgplay", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
