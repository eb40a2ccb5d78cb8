"""``mgbuild``: build a motion graph from mocap clips and bake it to one graph file."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from motiongraph.build.manifest import FPS_RANGE_HZ as CLIP_FPS_RANGE_HZ
from motiongraph.cli.common import (
    ToolParser,
    bounded_float,
    bounded_int,
    run_cli,
)
from motiongraph.core.atomic import check_output_path
from motiongraph.core.errors import BuildError

if TYPE_CHECKING:
    from motiongraph.build.executor import TileExecutor

#: Ranges of mgbuild's numeric options: wide enough for any real capture, narrow enough that
#: the build's arrays stay bounded and its arithmetic finite.
GRAPH_FPS_RANGE_HZ = (1.0, 240.0)
WINDOW_RANGE_S = (0.01, 10.0)
DISTANCE_MAX_M = 10.0
WEIGHT_MAX = 1000.0
BRIDGES_MAX = 1000
STRIDE_MAX = 64
WORKERS_MAX = 1024
TILE_MAX = 65536

_weight = bounded_float(0.0, WEIGHT_MAX)


def joint_weight(text: str) -> tuple[str, float]:
    """An argparse type: ``NAME=W`` with W a weight from 0 to :data:`WEIGHT_MAX`."""
    name, sep, value = text.partition("=")
    if not sep or not name:
        raise argparse.ArgumentTypeError(f"expected NAME=WEIGHT, found {text[:40]!r}")
    return name, _weight(value)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of mgbuild; every numeric option is range-checked here."""
    p = ToolParser(
        prog="mgbuild",
        description="Build a motion graph from ASF/AMC or BVH clips and bake it to a graph file.",
    )
    p.add_argument(
        "clips", nargs="*",
        help="clip files, folders of clips, or a clip manifest (.toml); "
        "none: the bundled CMU subject 16 set",
    )
    p.add_argument("-o", "--output", default="graph.bin", help="graph file (default graph.bin)")
    p.add_argument("--asf", help="skeleton for AMC clips (default: the .asf beside them)")
    p.add_argument("--skeleton", metavar="FILE",
                   help="retarget every clip onto this skeleton (an .asf, or a .bvh whose "
                        "hierarchy is used); default: the first clip's skeleton. Clips on "
                        "other skeletons are always retargeted onto the graph's")
    p.add_argument("--joint-map", metavar="MAP.toml",
                   help="which clip joint drives which skeleton joint, for rigs with other "
                        "joint names (default: same names, then the shipped humanoid map)")
    p.add_argument("--amc-fps", type=bounded_float(*CLIP_FPS_RANGE_HZ, "Hz"), default=None,
                   help="rate of AMC clips (default 120)")
    p.add_argument("--fps", type=bounded_float(*GRAPH_FPS_RANGE_HZ, "Hz"), default=30.0,
                   help="graph frame rate, Hz (default 30)")
    p.add_argument("--window", type=bounded_float(*WINDOW_RANGE_S, "seconds"), default=1 / 3,
                   help="transition window and blend length, seconds (default 1/3)")
    p.add_argument("--threshold", type=bounded_float(0.0, DISTANCE_MAX_M, "metres",
                                                     lo_open=True), default=None,
                   help="absolute threshold: RMS point distance in metres (e.g. 0.05)")
    p.add_argument("--threshold-percentile",
                   type=bounded_float(0.0, 100.0, lo_open=True, hi_open=True), default=75.0,
                   help="threshold from the data: this percentile of the windows' "
                   "best-match distances, kept within 4-8 cm (default 75; see README)")
    p.add_argument("--joint-weight", type=joint_weight, action="append", default=[],
                   metavar="NAME=W", help="weight of one joint in the distance (repeatable)")
    p.add_argument("--low-weight", type=_weight, default=0.1,
                   help="weight of hands, wrists and fingers (default 0.1)")
    p.add_argument("--bridges", type=bounded_int(0, BRIDGES_MAX), default=6,
                   help="best transitions kept between each pair of labels even above the "
                   "threshold, and into and out of each motion nothing else comes close to "
                   "(default 6; 0 turns them off)")
    p.add_argument("--bridge-max", type=bounded_float(0.0, DISTANCE_MAX_M, "metres",
                                                      lo_open=True), default=0.16,
                   help="worst RMS distance of a bridge transition, metres, also of those "
                   "that join a motion nothing else comes close to (default 0.16)")
    p.add_argument("--coarse", type=bounded_int(1, STRIDE_MAX), default=1, metavar="STRIDE",
                   help="coarse-to-fine search with this stride (default 1: exhaustive)")
    p.add_argument("--allow-outside-paths", action="store_true",
                   help="let a manifest name clips and skeletons outside its own folder "
                   "(absolute paths, '..')")
    p.add_argument("--report", metavar="IMAGE",
                   help="write a report image, .png or .jpg (needs matplotlib): distance "
                   "image, transition costs, kept transitions")
    p.add_argument("--report-clips", nargs=2, metavar=("A", "B"),
                   help="clip names whose distance image the report shows (default: all)")
    p.add_argument("--resume", action="store_true",
                   help="go on from where a killed or failed run of the same build stopped: "
                   "reuse its window features and finished distance tiles (kept in "
                   "~/.cache/motiongraph/builds until the build succeeds)")
    p.add_argument("--workers", type=bounded_int(1, WORKERS_MAX), default=None, metavar="N",
                   help="compute the distance tiles on a local Dask cluster of N worker "
                   "processes (needs the [dask] extra)")
    p.add_argument("--dask", metavar="tcp://HOST:PORT", default=None,
                   help="compute the distance tiles on the Dask cluster whose scheduler "
                   "listens there (started with 'dask scheduler' and 'dask worker')")
    p.add_argument("--tile", type=bounded_int(1, TILE_MAX), nargs=2, default=None,
                   metavar=("ROWS", "COLS"),
                   help="distance tile of ROWS x COLS windows (default 512 x 4096, fewer "
                   "columns for windows of over 400 points, as at 120 Hz); only the "
                   "speed and the task size change, never the graph")
    p.add_argument("--policies", action=argparse.BooleanOptionalAction, default=True,
                   help="bake the controller's steering policies into the graph file "
                        "(value iteration; mgplay's default --control policy looks its "
                        "choices up; default on, --no-policies for a smaller file and a "
                        "quicker build)")
    p.add_argument("--goto-policy", action=argparse.BooleanOptionalAction, default=None,
                   help="bake the go-to policy with the steering policies: a click within "
                        "8 m on an open floor is then walked by table look-ups (--control "
                        "policy or hybrid) instead of A*; off by default (2-4 s and 9 MB "
                        "more on the bundled set)")
    p.add_argument("--policy-bins", type=bounded_int(4, 360), default=32, metavar="B",
                   help="heading bins of the steering policies (default 32)")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars")
    return p


def _params(args: argparse.Namespace):
    from motiongraph.build.pipeline import BuildParams
    from motiongraph.build.transitions import TransitionParams

    return BuildParams(
        fps=args.fps,
        transitions=TransitionParams(
            window_s=args.window,
            threshold_m=args.threshold,
            threshold_percentile=args.threshold_percentile,
            low_weight=args.low_weight,
            joint_weights=dict(args.joint_weight),
            stride=args.coarse,
            bridges_per_pair=args.bridges,
            bridge_max_m=args.bridge_max,
        ),
    )


def check_report_path(path: str) -> None:
    """Refuse a ``--report`` image that could not be written (not .png or .jpg, a missing or
    read-only folder) before any clip is loaded: one line naming ``path``.

    Raises
    ------
    MotionGraphError
    """
    from motiongraph.build.report import report_format

    report_format(path)
    check_output_path(path, "--report")


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    if args.report:
        check_report_path(args.report)
    from motiongraph.build.assets import default_manifest
    from motiongraph.build.pipeline import RunOptions, build, specs_from_paths
    from motiongraph.build.progress import ProgressBars

    params = _params(args)
    clips = args.clips or [str(default_manifest())]
    specs = specs_from_paths(clips, args.asf, args.amc_fps, args.allow_outside_paths)
    if args.report_clips:
        names = [sp.path.stem for sp in specs]
        for name in args.report_clips:
            if name not in names:
                raise BuildError(f"--report-clips: no clip named '{name}' "
                                 f"(clips: {', '.join(names[:6])}, …)")
    out = Path(args.output)
    if out.is_dir():
        raise BuildError(f"{out}: is a folder; give a file name with -o, e.g. -o {out}/graph.bin")
    if not out.parent.exists():
        raise BuildError(f"{out}: the folder {out.parent} does not exist")
    target = _target(args)
    if args.workers is not None and args.dask is not None:
        raise BuildError("give --workers N (a local cluster) or --dask ADDRESS, not both")
    if args.goto_policy and not args.policies:
        raise BuildError("--goto-policy is baked with the steering policies: leave out "
                         "--no-policies")
    goto = bool(args.goto_policy)
    from motiongraph.cli.policies import policy_request

    bars = ProgressBars(not args.quiet)
    t0 = time.perf_counter()
    with _executor(args) as executor:
        run = RunOptions(executor=executor, resume=args.resume,
                         tile=tuple(args.tile) if args.tile else None,
                         notify=lambda text: bars.write(f"mgbuild: {text}"))
        try:
            result = build(specs, params, out, progress=bars, target=target, run=run,
                           policies=policy_request(args.policy_bins, goto)
                           if args.policies else None)
        finally:
            bars.close()
    total = time.perf_counter() - t0
    if args.report:
        from motiongraph.build.report import write_report

        t1 = time.perf_counter()
        write_report(args.report, result, clip_pair=args.report_clips)
        result.timings["report"] = time.perf_counter() - t1
    print(format_summary(result, out, total))
    return 0


@contextlib.contextmanager
def _executor(args: argparse.Namespace) -> Iterator[TileExecutor | None]:
    """The executor of --workers / --dask (None: this process), closed on exit. Dask's own
    log lines are silenced: mgbuild reports a cluster's failure in its one line."""
    if args.workers is None and args.dask is None:
        yield None
        return
    from motiongraph.build.executor import make_executor, quiet_dask_logs

    quiet_dask_logs()
    executor = make_executor(args.workers, args.dask)
    try:
        yield executor
    finally:
        executor.close()


def _target(args: argparse.Namespace):
    """The build's :class:`~motiongraph.build.pipeline.Target` from --skeleton and
    --joint-map (read now, so a bad file fails before the build)."""
    from motiongraph.build.pipeline import Target
    from motiongraph.mocap.load import read_skeleton
    from motiongraph.retarget import read_joint_map

    skeleton = read_skeleton(args.skeleton) if args.skeleton else None
    joint_map = read_joint_map(args.joint_map) if args.joint_map else None
    name = Path(args.skeleton).name if args.skeleton else ""
    return Target(skeleton, name, joint_map)


def format_summary(result, out: Path, total: float) -> str:
    """The human summary printed on exit."""
    s = result.stats
    t = result.timings
    pairs_s = s["window_pairs"] / t["distance"] if t["distance"] > 0 else float("inf")
    lines = [
        f"wrote {out}: {s['nodes']} nodes, {s['edges']} edges "
        f"({s['transitions']} transitions of {s['transitions_found']} found), "
        f"strongly connected: {'yes' if s['strongly_connected'] else 'NO'}",
        f"  frames: {s['frames']} in, {s['frames_kept']} kept at "
        f"{result.clips.fps:g} Hz; window {s['window_frames']} frames; threshold "
        f"{s['threshold_m'] * 100:.1f} cm RMS",
    ]
    for lab, info in s["labels"].items():
        reach = "reachable" if info["reachable"] else "NOT reachable (pruned away)"
        lines.append(
            f"  {lab:>6}: {info['clips_kept']}/{info['clips']} clips, "
            f"{info['frames_kept']}/{info['frames']} frames kept, {reach}"
        )
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in t.items())
    lines.append(f"  time: {stages}; total {total:.2f} s")
    search = result.search
    reused = f", {search.tiles_reused} reused" if search.tiles_reused else ""
    lines.append(f"  distance: {s['window_pairs'] / 1e6:.1f} M window pairs, "
                 f"{pairs_s / 1e6:.1f} M pairs/s, {search.tiles} tiles{reused}")
    pol = result.meta.get("policies")
    if pol:
        names = ", ".join(f"{k} ({v['bins']} bins, {v['seconds']:.1f} s)"
                          for k, v in pol["steer"].items())
        lines.append(f"  policies: steering {names}; {pol['bytes'] / 1e6:.1f} MB, "
                     f"{pol['seconds']:.1f} s")
        if "goto" in pol:
            g = pol["goto"]
            lines.append(f"  go-to policy: {g['sweeps']} sweeps, {g['bytes'] / 1e6:.1f} MB, "
                         f"{g['seconds']:.1f} s")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mgbuild``."""
    return run_cli("mgbuild", _main, argv, interrupted_hint=(
        "; the finished distance tiles are kept: run the same command with --resume to go on"))


if __name__ == "__main__":
    sys.exit(main())
