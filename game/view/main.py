"""``mgview``: look at motion-capture clips and browse a motion graph's clips and transitions.

Examples
--------
::

    mgview 16.asf 16_15.amc 16_22.amc      # two clips side by side, 1.5 m apart
    mgview 16_15.amc 16_22.amc --overlay   # the second as a light ghost over the first
    mgview 16_15.bvh
    mgview graph.bin                       # step through its clips, play its transitions
    mgview 16_15.amc --export out --format jpg --range 0:120 --fps 30 --size 640x360
    mgview 16_15.amc --export walk.mp4     # pipes the frames to ffmpeg, if it is on PATH
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from game.view.app import ViewerApp
from game.view.browser import CONTEXT_S
from game.view.export import VIDEO_SUFFIXES, export, find_ffmpeg, parse_range
from game.view.sources import UsageError, load_sources
from game.view.viewer import Viewer
from game.window import DisplayUnavailable
from motiongraph.cli.common import positive_number, run_cli, window_size
from motiongraph.core.motion import Motion
from motiongraph.runtime.graph import MotionGraph

PROG = "mgview"


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of mgview."""
    p = argparse.ArgumentParser(
        prog=PROG,
        description="View motion capture clips (side by side or overlaid) and browse a motion "
        "graph's clips and transitions; or export frames as images or video.",
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT",
                   help="MOTION.amc, MOTION.bvh, SKELETON.asf MOTION.amc ..., or graph.bin")
    p.add_argument("--asf", metavar="SKELETON.asf",
                   help="skeleton of the .amc inputs (default: the one .asf beside each)")
    p.add_argument("--overlay", action="store_true",
                   help="overlay the clips (later ones as ghosts) instead of side by side")
    p.add_argument("--paused", action="store_true", help="start paused")
    p.add_argument("--clip", help="graph clip to start on: its name or its number")
    p.add_argument("--transition", type=int, metavar="EDGE",
                   help="graph transition edge to start on (its number on the HUD)")
    p.add_argument("--context", type=positive_number, default=CONTEXT_S, metavar="SECONDS",
                   help=f"seconds shown before and after a transition's blend "
                   f"(default {CONTEXT_S:g})")
    p.add_argument("--size", default="1280x720", help="window or image size WxH")
    p.add_argument("--state", metavar="FILE",
                   help="keep the viewer's state (frame, time, camera, joints) in this JSON file")
    p.add_argument("--shot-format", choices=("png", "jpg"), default="png",
                   help="format of S screenshots (default png)")
    p.add_argument("--offscreen", action="store_true",
                   help="run the window loop with no display (SDL offscreen + EGL), for tests")
    p.add_argument("--duration", type=positive_number, metavar="SECONDS",
                   help="quit the window after this many seconds")
    p.add_argument("--scene", metavar="FILE|default",
                   help="draw the clips in a room: a scene file (JSON), or 'default' for the "
                        "bundled room")
    g = p.add_argument_group("export (no window)")
    g.add_argument("--export", metavar="DIR|VIDEO",
                   help="write numbered images and JSON sidecars into DIR, or a video "
                   f"({', '.join(VIDEO_SUFFIXES)}) through ffmpeg")
    g.add_argument("--format", choices=("png", "jpg"), default="png",
                   help="image format for --export DIR (default png)")
    g.add_argument("--range", metavar="A:B",
                   help="timeline frames A to B-1 (either may be left out; default all)")
    g.add_argument("--fps", type=positive_number, help="output frame rate (default the clip's)")
    g.add_argument("--hud", action="store_true", help="draw the HUD and slider in exports")
    return p


def _main(argv: Sequence[str] | None) -> int:

    args = build_parser().parse_args(argv)
    size = window_size(args.size)
    if args.export is None and (args.range or args.fps or args.hud):
        raise UsageError("--range, --fps and --hud go with --export")
    dest = Path(args.export) if args.export else None
    if dest is not None and dest.suffix.lower() in VIDEO_SUFFIXES:
        find_ffmpeg(dest)  # fail before loading anything
    room = None
    if args.scene is not None:
        from motiongraph.scene import load_scene

        room = load_scene(args.scene)
    source = load_sources(args.inputs, args.asf)
    viewer = Viewer(source, overlay=args.overlay, context=args.context, paused=args.paused,
                    clip=args.clip, edge=args.transition)
    if dest is not None:
        frames = parse_range(args.range, viewer.show.num_frames)
        print(f"{PROG}: "
              f"{export(viewer, dest, args.format, frames, args.fps, size, args.hud, room)}")
        return 0
    asf = args.asf

    def loader(path: str) -> list[Motion] | MotionGraph:
        return load_sources([path], asf if Path(path).suffix.lower() == ".amc" else None)

    app = ViewerApp(viewer, size=size, offscreen=args.offscreen, state_path=args.state,
                    shot_format=args.shot_format, duration=args.duration, loader=loader,
                    scene=room)
    try:
        return app.run()
    except DisplayUnavailable as exc:
        raise exc.with_hint(NO_DISPLAY_HINT) from None


#: What mgview can do on a machine with no display.
NO_DISPLAY_HINT = ("mgview --export DIR (or --offscreen) renders without one, or run it under "
                   "Xvfb (xvfb-run -a mgview ...)")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mgview``; returns the exit status (0, 2 on bad input)."""
    return run_cli(PROG, _main, argv)


if __name__ == "__main__":
    sys.exit(main())
