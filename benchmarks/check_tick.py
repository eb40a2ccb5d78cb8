"""Check that two checkouts of motiongraph tick the controller to bit-identical poses.

Runs one scripted session (arrow keys, turns, Shift running, a release, a click and the walk
to it, standing) on one graph under the code of this checkout and under ``--code FOLDER``
(another checkout, e.g. ``git worktree add --detach ../tick_base main``), each in its own
process, and compares every tick's pose arrays (root, rotations, positions, heading,
contacts) and log record (less its wall-clock ``search_ms``) exactly: bytes, not
tolerances. Search budgets run on a fake clock that advances 10 µs a reading, so that both
runs make the same decisions whatever the machine's load.

Usage::

    python benchmarks/check_tick.py --code ../tick_base [--graph PATH] [--seconds 60]
        [--blend crossfade|inertialize]

Prints the first differing tick and field with the largest absolute difference, or
``identical``; exits 1 on a difference.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DT = 1.0 / 60.0
FIELDS = ("root", "rotations", "positions", "heading", "contacts")


def script_keys(t: float) -> frozenset[str]:
    """The keys held at time ``t`` seconds of the session."""
    if t < 8.0:
        return frozenset({"up"})
    if t < 13.0:
        return frozenset({"up", "left"})
    if t < 18.0:
        return frozenset({"up", "right"})
    if t < 26.0:
        return frozenset({"up", "shift"})
    if t < 30.0:
        return frozenset({"left", "shift"})
    if t < 33.0:
        return frozenset({"down"})
    return frozenset()


def record(graph_path: str, seconds: float, out: str, blend: str) -> None:
    """Run the session under the importable ``motiongraph`` and save every tick to ``out``."""
    import motiongraph
    from motiongraph.runtime.control.intent import Command
    from motiongraph.runtime.control.params import ControllerParams
    from motiongraph.runtime.controller import Controller
    from motiongraph.runtime.graph import MotionGraph

    graph = MotionGraph.load(graph_path)
    calls = [0]

    def clock() -> float:
        # deterministic budgets: 10 µs a reading, whatever the machine's speed
        calls[0] += 1
        return calls[0] * 1e-5

    ctl = Controller(graph, ControllerParams(blend=blend), (0.0, 0.0), 0.0, clock=clock)
    n = round(seconds / DT)
    click_tick = round(min(36.0, 0.6 * seconds) / DT)
    arrays: dict[str, list] = {f: [] for f in FIELDS}
    logs = []
    for i in range(n):
        click = None
        if i == click_tick:
            root = ctl.pose.root
            click = (float(root[0]) + 3.0, float(root[2]) - 4.0)
        pose = ctl.step(DT, Command(keys=script_keys(i * DT), click=click,
                                    camera_heading=0.0))
        arrays["root"].append(np.array(pose.root, dtype=np.float64))
        arrays["rotations"].append(np.array(pose.rotations, dtype=np.float64))
        arrays["positions"].append(np.array(pose.positions, dtype=np.float64))
        arrays["heading"].append(np.float64(pose.heading))
        arrays["contacts"].append(np.array(pose.contacts, dtype=bool))
        rec = ctl.log_record()
        rec.pop("search_ms", None)  # wall-clock timing, not a result
        logs.append(json.dumps(rec, sort_keys=True))
    np.savez(out, **{f: np.stack(v) for f, v in arrays.items()},
             logs=np.array(logs), code=np.array(str(Path(motiongraph.__file__).parent)))


def run(code: Path, graph_path: str, seconds: float, out: str, blend: str) -> None:
    """Record the session in a child process importing ``motiongraph`` from ``code``."""
    env = dict(os.environ, PYTHONPATH=str(code))
    subprocess.run([sys.executable, __file__, "--record", out, "--graph", graph_path,
                    "--seconds", str(seconds), "--blend", blend], env=env, check=True)


def compare(old: str, new: str) -> bool:
    """True when the two recordings are bit-identical; prints what differs otherwise."""
    a, b = np.load(old), np.load(new)
    print(f"old code: {a['code']}\nnew code: {b['code']}")
    same = True
    for f in FIELDS:
        x, y = a[f], b[f]
        if x.shape != y.shape:
            print(f"{f}: shapes {x.shape} and {y.shape}")
            same = False
            continue
        if x.tobytes() == y.tobytes():
            continue
        same = False
        flat_x = x.reshape(len(x), -1)
        flat_y = y.reshape(len(y), -1)
        bad = np.flatnonzero(np.any(flat_x.view(np.uint8).reshape(len(x), -1)
                                    != flat_y.view(np.uint8).reshape(len(y), -1), axis=1))
        diff = np.abs(flat_x.astype(float) - flat_y.astype(float)).max()
        print(f"{f}: {len(bad)} of {len(x)} ticks differ, first at tick {bad[0]}, "
              f"max |difference| {diff:.3g}")
    logs_bad = [i for i, (p, q) in enumerate(zip(a["logs"], b["logs"], strict=True)) if p != q]
    if logs_bad:
        same = False
        print(f"log records: {len(logs_bad)} ticks differ, first at tick {logs_bad[0]}")
    print(f"{len(a['root'])} ticks: " + ("identical" if same else "DIFFERENT"))
    return same


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--code", type=Path, help="the baseline checkout (repository root)")
    ap.add_argument("--graph", help="graph file (default: the bundled default graph)")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--blend", default="crossfade",
                    help="ControllerParams.blend: crossfade (default) or inertialize")
    ap.add_argument("--record", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.graph is None:
        from motiongraph.build.cache import default_graph
        args.graph = str(default_graph())
    if args.record:
        record(args.graph, args.seconds, args.record, args.blend)
        return
    if args.code is None:
        ap.error("--code FOLDER is required")
    with tempfile.TemporaryDirectory() as tmp:
        old, new = f"{tmp}/old.npz", f"{tmp}/new.npz"
        run(args.code.resolve(), args.graph, args.seconds, old, args.blend)
        run(REPO, args.graph, args.seconds, new, args.blend)
        sys.exit(0 if compare(old, new) else 1)


if __name__ == "__main__":
    main()
