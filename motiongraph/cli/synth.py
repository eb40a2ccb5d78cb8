"""``mgsynth``: synthesise motion from a graph offline and export it (BVH or AMC)."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from motiongraph.cli.common import (
    TURN_ASSIST_RANGE_DEG_S,
    ToolParser,
    bounded_float,
    bounded_int,
    run_cli,
)

#: Longest random walk, seconds (a day).
RANDOM_MAX_S = 24 * 3600.0
#: Largest seed (NumPy seeds are non-negative).
SEED_MAX = 2**63 - 1
#: The path-following controllers (:data:`motiongraph.sim.pathfollow.CONTROLS`, named here
#: so that parsing imports none of the runtime).
CONTROLS = ("policy", "search", "hybrid")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of mgsynth."""
    p = ToolParser(
        prog="mgsynth", description="Synthesise motion from a motion graph and export it."
    )
    p.add_argument("graph", help="graph file written by mgbuild")
    mode = p.add_mutually_exclusive_group(required=True)
    mode.add_argument("--random", type=bounded_float(0.0, RANDOM_MAX_S, "seconds",
                                                     lo_open=True),
                      metavar="SECONDS", help="a seeded random walk of this length")
    mode.add_argument("--path", help='follow a polyline: JSON {"points": [[x, z], ...]}')
    p.add_argument("--seed", type=bounded_int(0, SEED_MAX), default=0,
                   help="random seed (default 0)")
    turn_rate = bounded_float(*TURN_ASSIST_RANGE_DEG_S, "degrees per second")
    p.add_argument("--turn-assist", type=turn_rate, default=None, metavar="DEG_PER_S",
                   help="with --path: extra turn toward the path, at most this rate on top of "
                        "the graph's motion (default 180; 0 plays Kovar's pure graph walk)")
    p.add_argument("--control", choices=CONTROLS, default=None,
                   help="with --path: how edges are chosen: the walking policy baked with the "
                        "graph (mgbuild --policies), Kovar's branch-and-bound search, or the "
                        "search starting from the policy's walk (default: policy, or search "
                        "for a graph without policies)")
    p.add_argument("--scene", metavar="FILE|default",
                   help="with --path: a room (JSON scene file, or 'default' for the bundled "
                        "one); a path that crosses an obstacle grown by the body radius is "
                        "refused, naming the segment")
    p.add_argument("--avoid", action="store_true",
                   help="with --path --scene: plan round the obstacles instead of refusing")
    p.add_argument("-o", "--output", required=True, help="output .bvh or .amc")
    return p


def _main(argv: Sequence[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.scene is not None and args.path is None:
        parser.error("--scene needs --path")
    if args.avoid and args.scene is None:
        parser.error("--avoid needs --scene")
    if args.control is not None and args.path is None:
        parser.error("--control needs --path (a random walk does not steer)")
    from motiongraph.mocap.save import save_motion
    from motiongraph.runtime.graph import MotionGraph

    graph = MotionGraph.load(args.graph)
    if args.random is not None:
        from motiongraph.runtime.playback import play_walk, random_walk

        edges = random_walk(graph, args.random, seed=args.seed)
        motion, _ = play_walk(graph, edges)
        n = round(args.random * graph.fps) + 1
        motion = motion.slice(0, n)
        summary = f"random walk of {len(edges)} edges"
    else:
        from motiongraph.core.errors import BuildError
        from motiongraph.runtime.assist import AssistParams
        from motiongraph.sim.pathfollow import follow_path, has_walking_policy, load_path

        if args.control in ("policy", "hybrid") and not has_walking_policy(graph):
            raise BuildError(f"{args.graph}: --control {args.control} needs the walking "
                             "policy baked with the graph, and this one has none (built with "
                             "--no-policies or by an older mgbuild): rebuild it, or use "
                             "--control search")
        points = load_path(args.path)
        around = ""
        if args.scene is not None:
            from motiongraph.scene import FloorMap, load_scene
            from motiongraph.sim.pathroom import avoid_obstacles, check_path

            floor = FloorMap(load_scene(args.scene))
            if args.avoid:
                given = len(points)
                points = avoid_obstacles(floor, points, args.path)
                around = f" ({len(points) - given} corners added round the obstacles)"
            else:
                check_path(floor, points, args.path)
        assist = None if args.turn_assist is None else AssistParams(args.turn_assist)
        motion, info = follow_path(graph, points, assist=assist, control=args.control)
        summary = (f"followed {len(points)} points{around} by {info['control']}: RMS error "
                   f"{info['rms_m']:.2f} m, max {info['max_m']:.2f} m")
    files = save_motion(args.output, motion)
    print(f"mgsynth: {summary}, {motion.num_frames} frames at {motion.fps:g} Hz "
          f"({motion.duration:.1f} s) -> {', '.join(map(str, files))}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mgsynth``."""
    return run_cli("mgsynth", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
