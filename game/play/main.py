"""``mgplay``: steer a motion-graph character with the arrow keys, or click where it should go.

``mgplay graph.bin`` opens the game window; with no argument it plays the bundled default
graph (built on first use and cached). ``--headless --script run.json`` runs a script with
no window at all (no pygame or OpenGL is imported then).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from motiongraph.cli.common import check_turn_assist, run_cli, window_size
from motiongraph.core.errors import MotionGraphError

if TYPE_CHECKING:
    from motiongraph.runtime.controller import ControllerParams
    from motiongraph.runtime.graph import MotionGraph
    from motiongraph.sim.script import Script


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of mgplay."""
    p = argparse.ArgumentParser(
        prog="mgplay",
        description="Play a motion graph: arrow keys steer (Shift runs, Space jumps), "
        "a left click sends the character to a floor point.",
    )
    p.add_argument("graph", nargs="?", help="graph file (default: the bundled graph)")
    p.add_argument("--size", default="1280x720", help="window size WxH (default 1280x720)")
    p.add_argument("--fullscreen", action="store_true")
    p.add_argument("--headless", action="store_true", help="no window; needs --script")
    p.add_argument("--offscreen", action="store_true",
                   help="render with no display (SDL offscreen + EGL), e.g. for tests")
    p.add_argument("--script", help="drive the run from a JSON input script")
    p.add_argument("--duration", type=float, help="stop after this many seconds")
    p.add_argument("--log", help="write a per-tick JSON-lines log")
    p.add_argument("--record", help="save the motion played (.bvh, or .amc with .asf)")
    p.add_argument("--save-script", help="save this run's input as a replayable script")
    p.add_argument("--screenshot-every", type=int, default=0, metavar="N",
                   help="save every N-th rendered frame as PNG into --out")
    p.add_argument("--out", default="frames", help="folder for --screenshot-every")
    p.add_argument("--rebuild", action="store_true", help="rebuild the cached default graph")
    p.add_argument("--stats", help="write frame-time statistics (JSON) on exit")
    p.add_argument("--no-footlock", action="store_true", help="turn off foot locking")
    p.add_argument("--turn-assist", type=float, default=90.0, metavar="DEG_PER_S",
                   help="extra turn toward the steering direction, at most this rate on top "
                        "of the graph's motion (default 90; 0 plays the pure motion graph)")
    p.add_argument("--stop-on-release", action="store_true",
                   help="stop and stand when the arrow keys are let go (default: walk on)")
    p.add_argument("--blend", choices=("crossfade", "inertialize"), default="crossfade",
                   help="how transitions are blended (default crossfade)")
    return p


def resolve_graph(arg: str | None, rebuild: bool = False) -> MotionGraph:
    """Load the graph named on the command line, or the cached default graph."""
    from motiongraph.build.cache import default_graph
    from motiongraph.runtime.graph import MotionGraph

    if arg is None:
        path = default_graph(rebuild, announce=lambda s: print(f"mgplay: {s}", file=sys.stderr))
    else:
        path = Path(arg)
    return MotionGraph.load(path)


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    size = window_size(args.size)
    if args.headless and not args.script:
        raise MotionGraphError("--headless needs --script run.json (the input to play)")
    script = None
    if args.script:
        from motiongraph.sim.script import load_script

        script = load_script(args.script)
    graph = resolve_graph(args.graph, args.rebuild)
    from motiongraph.runtime.controller import ControllerParams

    params = ControllerParams(foot_lock=not args.no_footlock, blend=args.blend,
                              heading_assist_deg_s=check_turn_assist(args.turn_assist),
                              stop_on_release=args.stop_on_release)
    if args.headless:
        return _headless(graph, script, args, params)
    from game.play.app import GameApp

    app = GameApp(graph, size=size, fullscreen=args.fullscreen, offscreen=args.offscreen,
                  script=script, duration=args.duration, log_path=args.log,
                  record_path=args.record, save_script=args.save_script,
                  screenshot_every=args.screenshot_every, out_dir=args.out,
                  stats_path=args.stats, params=params)
    return app.run()


def _headless(graph: MotionGraph, script: Script, args: argparse.Namespace,
              params: ControllerParams) -> int:
    from motiongraph.mocap.save import save_motion
    from motiongraph.sim.headless import run_script

    if args.duration:
        from dataclasses import replace

        script = replace(script, duration=args.duration)
    result = run_script(graph, script, log_path=args.log, params=params)
    for m in result.messages:
        print(f"mgplay: {m}", file=sys.stderr)
    if args.record:
        save_motion(args.record, result.motion)
    if args.save_script:
        script.save(args.save_script)
    last = result.records[-1] if result.records else {}
    print(json.dumps({"ticks": result.ticks, "final_root": last.get("root"),
                      "events": [e for _, e in result.events], "actions": result.actions}))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mgplay``."""
    return run_cli("mgplay", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
