"""``mginfo``: print what a graph file holds."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from motiongraph.cli.common import run_cli


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of mginfo."""
    p = argparse.ArgumentParser(prog="mginfo", description="Summarise a motion graph file.")
    p.add_argument("graph", help="graph file written by mgbuild")
    p.add_argument("--json", action="store_true", help="print JSON for scripts")
    return p


def graph_summary(path: str) -> dict:
    """The summary of a graph file as a JSON-serialisable dict."""
    from motiongraph.runtime.graph import MotionGraph

    g = MotionGraph.load(path)
    s = g.meta["stats"]
    return {
        "path": path,
        "format_version": g.meta["format_version"],
        "frames": s["frames"],
        "frames_kept": s["frames_kept"],
        "frames_stored": g.num_frames,
        "clips": s["clips"],
        "nodes": g.num_nodes,
        "edges": g.num_edges,
        "transitions": s["transitions"],
        "labels": s["labels"],
        "fps": g.fps,
        "window_frames": g.window,
        "strongly_connected": s["strongly_connected"],
        "every_node_has_exit": s["every_node_has_exit"],
        "threshold_m": s["threshold_m"],
        "joints": g.skeleton.num_joints,
        "build_params": g.meta["build_params"],
        "sources": [{"file": c["source"], "sha256": c["sha256"]} for c in g.meta["clips"]],
    }


def _main(argv: Sequence[str] | None) -> int:
    args = build_parser().parse_args(argv)
    info = graph_summary(args.graph)
    if args.json:
        print(json.dumps(info, indent=2, sort_keys=True))
        return 0
    print(f"{info['path']}: motion graph at {info['fps']:g} Hz, {info['joints']} joints")
    print(f"  {info['nodes']} nodes, {info['edges']} edges, {info['transitions']} transitions; "
          f"strongly connected: {'yes' if info['strongly_connected'] else 'no'}")
    print(f"  frames: {info['frames']} in, {info['frames_kept']} kept, from {info['clips']} clips")
    for lab, d in info["labels"].items():
        print(f"  {lab:>6}: {d['clips_kept']}/{d['clips']} clips, {d['frames_kept']} frames, "
              f"{'reachable' if d['reachable'] else 'not reachable'}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mginfo``."""
    return run_cli("mginfo", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
