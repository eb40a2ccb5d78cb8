"""The many-actors benchmark (issue 13's targets): one character from several CMU actors.

Two clip sets are measured the same way:

- **actors**: all clips of the shared subjects 16, 17, 49 and 127 (``SHARED/mocap/cmu/SS``),
  given as folders like ``mgbuild``'s positional arguments
  (:func:`motiongraph.build.pipeline.specs_from_paths`), so every frame is labelled from
  its motion and every clip goes onto the first clip's skeleton (16.asf);
- **default**: the bundled default character (``assets/mocap/default.toml``), the set
  :func:`motiongraph.build.cache.default_graph` builds.

For each set, at 30 Hz with default options, and printed against its target:

1. the build (:func:`motiongraph.build.pipeline.build`, in a fresh child process so
   that its peak RSS is its own): seconds by stage and in all, peak RSS; whether the
   graph is strongly connected; clips and frames kept per subject (kept: played by a clip
   edge of the pruned graph);
2. bone lengths: forward kinematics of the graph's stored frames (``frame_root``,
   ``frame_rot``) against the target skeleton's rest lengths, largest absolute error;
3. foot skate (:func:`motiongraph.sim.quality.foot_skate`, cm/s, contacts detected on
   each motion) of every retargeted clip at the graph's rate, against its source clip on
   its own skeleton at the same rate: raw, and after the runtime's foot locking
   (:class:`motiongraph.runtime.footlock.FootLocker` with the posing stage's defaults, fed
   the clip's frames one by one at dt = 1/fps with the contacts the build bakes for them);
4. each label's seconds and whether walking leads to it (``mginfo``'s
   :func:`motiongraph.cli.info.label_seconds`), and
   :func:`motiongraph.runtime.control.actions.offered_actions` (1 s of data).

For the default set also: automatic labels against ``assets/mocap/cmu16.toml`` on subject
16's frames (``bench_labels.compare``), and the action-key latency of every action the
game offers (``bench_controller.action_latency``: key pressed while walking to the
action's first edge, p50 target ≤ 2 s; released to walking again).

Usage: ``python benchmarks/bench_actors.py [--shared DIR] [--out GRAPH] [--trials 40]``;
``--clips N`` keeps the first N clips of each subject (a quick look, not the benchmark).
Graphs go into ``bench-actors/`` under the cache folder
(:func:`motiongraph.build.cache.cache_dir`) unless ``--out`` names the actors graph.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import platform
import resource
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_controller import action_latency, pct  # noqa: E402
from bench_labels import auto_specs, compare  # noqa: E402

from motiongraph.build.assets import default_manifest  # noqa: E402
from motiongraph.build.cache import cache_dir, default_graph  # noqa: E402
from motiongraph.build.clipset import load_clipset  # noqa: E402
from motiongraph.build.manifest import ClipSpec, read_manifest  # noqa: E402
from motiongraph.build.pipeline import BuildParams, build, specs_from_paths  # noqa: E402
from motiongraph.cli.info import label_seconds  # noqa: E402
from motiongraph.core.contacts import foot_contacts, leg_chains  # noqa: E402
from motiongraph.core.fk import forward_kinematics  # noqa: E402
from motiongraph.core.graphfile import file_sha256  # noqa: E402
from motiongraph.core.graphschema import CLIP  # noqa: E402
from motiongraph.core.skeleton import Skeleton  # noqa: E402
from motiongraph.mocap.asf import read_asf  # noqa: E402
from motiongraph.retarget.ground import leg_ratio  # noqa: E402
from motiongraph.retarget.jointmap import correspond  # noqa: E402
from motiongraph.runtime.control.actions import offered_actions  # noqa: E402
from motiongraph.runtime.controller import Controller  # noqa: E402
from motiongraph.runtime.footlock import FootLocker  # noqa: E402
from motiongraph.runtime.graph import MotionGraph  # noqa: E402
from motiongraph.sim.quality import foot_skate  # noqa: E402

SUBJECTS = ("16", "17", "49", "127")


def build_parser() -> argparse.ArgumentParser:
    """The benchmark's options."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--shared", type=Path, default=ROOT.parent / "shared",
                   help="the shared folder holding mocap/cmu (default ../shared)")
    p.add_argument("--subjects", nargs="+", default=list(SUBJECTS),
                   help="subject folders of the actors set, the first one's skeleton is the "
                   "target (default 16 17 49 127)")
    p.add_argument("--clips", type=int, default=0,
                   help="first N clips of each subject only (0: all, the benchmark)")
    p.add_argument("--fps", type=float, default=30.0, help="graph rate, Hz (default 30)")
    p.add_argument("--out", type=Path, default=None,
                   help="the actors graph file (default: bench-actors/ in the cache folder)")
    p.add_argument("--trials", type=int, default=40, help="action-key trials per action")
    p.add_argument("--skip-default", action="store_true",
                   help="measure the actors set only")
    p.add_argument("--json", type=Path, default=None, help="also write the figures here")
    return p


def subject_of(name: str) -> str:
    """The CMU subject of a clip file name: '127_03.amc' -> '127'."""
    return Path(name).name.split("_")[0]


# -- 1. the build ------------------------------------------------------------------------

def timed_build(specs: list[ClipSpec], out: Path, fps: float) -> dict[str, Any]:
    """Build ``specs`` into ``out`` with default options at ``fps``; runs in a child.

    Returns
    -------
    dict
        ``seconds`` (wall), ``timings`` (seconds by stage), ``stats`` (the build's summary),
        ``clip_frames`` ((C,) frames of each clip in the table), ``peak_rss_mb`` (this
        process's, including the interpreter and imports).
    """
    t0 = time.perf_counter()
    result = build(specs, BuildParams(fps=fps), out)
    seconds = time.perf_counter() - t0
    clips = result.clips
    return {
        "seconds": seconds,
        "timings": dict(result.timings),
        "stats": result.stats,
        "clip_frames": (clips.stops - clips.starts).tolist(),
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def build_in_child(specs: list[ClipSpec], out: Path, fps: float) -> dict[str, Any]:
    """:func:`timed_build` in a fresh (spawned) process, so its peak RSS is the build's."""
    out.parent.mkdir(parents=True, exist_ok=True)
    # not a multiprocessing.Pool: its workers are daemonic, and the build reads large sets
    # of clips in worker processes of its own
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(timed_build, specs, out, fps).result()


def kept_per_subject(graph: MotionGraph, clip_frames: Sequence[int]) -> dict[str, dict]:
    """Clips and frames of each subject in the build and kept in the graph.

    A frame is kept when a clip edge of the pruned graph plays it (as the build's
    ``frames_kept``); a clip is kept when one of its frames is.

    Parameters
    ----------
    graph : MotionGraph
    clip_frames : (C,) frames of each clip in the build's table

    Returns
    -------
    dict of subject to dict with ``clips``, ``clips_kept``, ``frames``, ``frames_kept``
    and ``dropped`` (names of the clips not kept)
    """
    a = graph.arrays
    played = np.zeros(graph.num_frames, dtype=bool)
    clip_edges = np.flatnonzero(np.asarray(a["edge_kind"]) == CLIP)
    for f0, n in zip(a["edge_frame"][clip_edges], a["edge_length"][clip_edges], strict=True):
        played[int(f0): int(f0) + int(n)] = True
    frame_clip = np.asarray(a["frame_clip"], dtype=np.int64)
    num_clips = len(graph.meta["clips"])
    kept_frames = np.bincount(frame_clip[played], minlength=num_clips)
    out: dict[str, dict] = {}
    for c, clip in enumerate(graph.meta["clips"]):
        row = out.setdefault(subject_of(clip["source"]),
                             {"clips": 0, "clips_kept": 0, "frames": 0, "frames_kept": 0,
                              "dropped": []})
        row["clips"] += 1
        row["clips_kept"] += int(kept_frames[c] > 0)
        row["frames"] += int(clip_frames[c])
        row["frames_kept"] += int(kept_frames[c])
        if not kept_frames[c]:
            row["dropped"].append(clip["source"])
    return out


# -- 2. bone lengths -----------------------------------------------------------------------

def bone_errors(graph: MotionGraph, target: Skeleton) -> dict[str, float]:
    """How far the graph's bones are from the target skeleton's, metres.

    Returns
    -------
    dict
        ``fk_max_m``: largest |FK bone length − target rest length| over all stored frames
        and bones (frames posed on the graph's own skeleton, rotations as stored, float32);
        ``offsets_max_m``: largest |graph skeleton offset − target offset|;
        ``same_joints``: the joint names and parents agree.
    """
    a = graph.arrays
    sk = graph.skeleton
    same = sk.names == target.names and np.array_equal(sk.parents, target.parents)
    if not same:
        return {"fk_max_m": math.inf, "offsets_max_m": math.inf, "same_joints": False}
    pos, _ = forward_kinematics(skeleton=sk, root_positions=np.asarray(a["frame_root"]),
                                rotations=np.asarray(a["frame_rot"], dtype=np.float64))
    parents = np.asarray(target.parents)[1:]
    lengths = np.linalg.norm(pos[:, 1:] - pos[:, parents], axis=-1)
    rest = np.linalg.norm(target.offsets[1:], axis=-1)
    return {"fk_max_m": float(np.max(np.abs(lengths - rest))),
            "offsets_max_m": float(np.max(np.abs(sk.offsets - target.offsets))),
            "same_joints": True}


# -- 3. foot skate -------------------------------------------------------------------------

def locked_positions(skeleton: Skeleton, root: np.ndarray, rotations: np.ndarray,
                     contacts: np.ndarray, fps: float) -> np.ndarray:
    """World joint positions of a clip after the runtime's foot locking.

    Parameters
    ----------
    skeleton : Skeleton
    root : (F, 3) metres
    rotations : (F, J, 4) local unit quaternions
    contacts : (F, 2) bool, planted flags the locker is given (left, right)
    fps : float, the clip's rate; each frame advances the locker by 1/fps

    Returns
    -------
    (F, J, 3) metres
    """
    locker = FootLocker(skeleton, leg_chains(skeleton))  # the posing stage's defaults
    dt = 1.0 / fps
    out = np.empty((*rotations.shape[:2], 3))
    for f in range(len(root)):
        _, out[f] = locker.apply(root[f], rotations[f], contacts[f], dt if f else 0.0)
    return out


def skate_rows(specs: list[ClipSpec], fps: float, min_frames: int) -> list[dict[str, Any]]:
    """Foot skate of every retargeted clip against its source, cm/s.

    The clips are loaded as the build loads them (:func:`load_clipset`, onto the first
    clip's skeleton, one floor); each clip whose skeleton is not the target's is loaded
    again alone, on its own skeleton, at the same rate (its source).

    Returns
    -------
    list of dict
        Per retargeted clip: ``clip``, ``frames``, ``leg_ratio`` (target over source: the
        root path is scaled by it, and so is any slide), ``source``, ``raw``, ``locked``
        (contacts detected on each motion), ``locked_on_contacts`` (the locked motion on the
        contacts the locker was given); NaN where no two consecutive frames are planted.
    """
    clips = load_clipset(specs, fps, min_frames=min_frames)
    target = clips.skeleton
    toes = leg_chains(target)[:, 3]
    rows = []
    for c, spec in enumerate(specs):
        src = load_clipset([spec], fps, min_frames=min_frames)
        if src.skeleton.same_structure(target):
            continue
        a, b = int(clips.starts[c]), int(clips.stops[c])
        pos = clips.positions[a:b]
        contacts = foot_contacts(pos, np.array([0]), np.array([b - a]), fps, toes)
        locked = locked_positions(target, clips.root_positions[a:b], clips.rotations[a:b],
                                  contacts, fps)
        rows.append({
            "clip": spec.path.name,
            "frames": b - a,
            "leg_ratio": leg_ratio(src.skeleton, target, correspond(src.skeleton, target)),
            "source": foot_skate(src.positions, fps, leg_chains(src.skeleton)[:, 3]),
            "raw": foot_skate(pos, fps, toes),
            "locked": foot_skate(locked, fps, toes),
            "locked_on_contacts": foot_skate(locked, fps, toes, contacts=contacts),
        })
    return rows


def skate_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """How many retargeted clips skate no more (locked) than their sources, the smallest
    margins; and how many skate no more before locking, the largest ratios raw / source."""
    judged = [r for r in rows if np.isfinite(r["source"]) and np.isfinite(r["locked"])]
    met = [r for r in judged if r["locked"] <= r["source"]]
    worst = sorted(judged, key=lambda r: r["source"] - r["locked"])[:5]
    raw = [r for r in rows if np.isfinite(r["source"]) and np.isfinite(r["raw"])]
    worst_raw = sorted(raw, key=lambda r: -r["raw"] / max(r["source"], 1e-9))[:3]

    def mean(key):
        v = [r[key] for r in rows if np.isfinite(r[key])]
        return float(np.mean(v)) if v else math.nan

    return {"clips": len(rows), "judged": len(judged), "met": len(met),
            "mean": {k: mean(k) for k in ("source", "raw", "locked", "locked_on_contacts")},
            "worst": worst, "raw_judged": len(raw),
            "raw_met": sum(r["raw"] <= r["source"] for r in raw), "worst_raw": worst_raw}


# -- 4. labels and actions -----------------------------------------------------------------

def reachability(graph: MotionGraph) -> dict[str, Any]:
    """``mginfo``'s per-label seconds and reachability from walking, and the actions the
    game offers (labels with at least 1 s of clip edges)."""
    return {"labels": label_seconds(graph), "offered": offered_actions(graph, 1.0)}


# -- 5. the default character's extras ---------------------------------------------------------

def labels_vs_manifest(fps: float) -> dict[str, Any]:
    """``bench_labels``' agreement of the automatic labels with ``cmu16.toml`` on subject
    16's frames."""
    specs = read_manifest(ROOT / "assets" / "mocap" / "cmu16.toml")
    result = compare(load_clipset(specs, fps), load_clipset(auto_specs(specs), fps))
    return {k: result[k] for k in ("identity", "correspondence", "checks", "seconds")}


def latencies(graph: MotionGraph, trials: int) -> dict[str, dict[str, Any]]:
    """Action-key latency of every action key the controller offers, as
    ``bench_controller`` seeds it (``default_rng(11 + i)`` for key i + 1)."""
    out = {}
    for i, name in enumerate(Controller(graph).key_actions):
        press, back = action_latency(graph, i + 1, trials, np.random.default_rng(11 + i))
        out[name] = {"key": str(i + 1), "p50_s": pct(press, 50), "p95_s": pct(press, 95),
                     "never": int(sum(not np.isfinite(x) for x in press)),
                     "walk_again_p50_s": pct(back, 50), "walk_again_p95_s": pct(back, 95)}
    return out


# -- the measurement of one set ------------------------------------------------------------------

def measure(name: str, specs: list[ClipSpec], out: Path, fps: float,
            target_asf: Path) -> dict[str, Any]:
    """Sections 1 to 4 for one clip set."""
    print(f"[{name}] building {len(specs)} clips into {out}", file=sys.stderr, flush=True)
    built = build_in_child(specs, out, fps)
    graph = MotionGraph.load(out)
    print(f"[{name}] built in {built['seconds']:.1f} s; bones, skate, labels",
          file=sys.stderr, flush=True)
    res: dict[str, Any] = {"clips_in": len(specs), "graph": str(out), "fps": fps, **built}
    res["per_subject"] = kept_per_subject(graph, built["clip_frames"])
    res["bones"] = bone_errors(graph, read_asf(target_asf).skeleton)
    t0 = time.perf_counter()
    window = BuildParams(fps=fps).transitions.window_frames(fps)
    rows = skate_rows(specs, fps, window + 1)
    res["skate"] = {"rows": rows, **skate_summary(rows),
                    "seconds": time.perf_counter() - t0}
    res["reach"] = reachability(graph)
    del res["clip_frames"]
    return res


def actor_specs(shared: Path, subjects: Sequence[str], clips: int) -> list[ClipSpec]:
    """The actors set: every clip of each subject folder, as ``mgbuild`` takes folders."""
    folders = [shared / "mocap" / "cmu" / s for s in subjects]
    specs = specs_from_paths(folders, None, None)
    if clips:
        count: dict[str, int] = {}
        keep = []
        for s in specs:
            k = subject_of(s.path.name)
            count[k] = count.get(k, 0) + 1
            if count[k] <= clips:
                keep.append(s)
        specs = keep
    return specs


# -- the report ----------------------------------------------------------------------------

def line(what: str, value: str, target: str, ok: bool | None) -> None:
    status = "(reported)" if ok is None else ("met" if ok else "MISSED")
    print(f"| {what} | {value} | {target} | {status} |")


def report_set(name: str, res: dict[str, Any], build_limit_s: float | None = None) -> None:
    """Print sections 1 to 4 of one set as markdown; ``build_limit_s``: the build's target."""
    st = res["stats"]
    print(f"\n### {name}: {res['clips_in']} clips, {st['frames']} frames in at "
          f"{res['fps']:g} Hz\n")
    print("| measure | figure | target | status |")
    print("| --- | --- | --- | --- |")
    tm = res["timings"]
    stages = ", ".join(f"{k} {v:.1f}" for k, v in tm.items())
    line("build, s (by stage)", f"{res['seconds']:.1f} ({stages})",
         "" if build_limit_s is None else f"< {build_limit_s:g} s",
         None if build_limit_s is None else res["seconds"] < build_limit_s)
    line("peak RSS of the build process", f"{res['peak_rss_mb']:.0f} MB", "", None)
    line("graph", f"{st['nodes']} nodes, {st['edges']} edges, {st['transitions']} transitions, "
         f"threshold {st['threshold_m'] * 100:.1f} cm; {st['frames_kept']} of {st['frames']} "
         "frames kept", "", None)
    line("strongly connected", "yes" if st["strongly_connected"] else "no", "yes",
         bool(st["strongly_connected"]))
    for subj, r in res["per_subject"].items():
        line(f"subject {subj}: clips kept, frames kept",
             f"{r['clips_kept']}/{r['clips']} clips, {r['frames_kept']}/{r['frames']} frames "
             f"({100 * r['frames_kept'] / max(r['frames'], 1):.0f} %)"
             + (f"; not kept: {', '.join(r['dropped'])}" if r["dropped"] else ""), "clips kept",
             r["clips_kept"] > 0)
    b = res["bones"]
    line("bone length, FK of stored frames vs target rest (max abs)",
         f"{b['fk_max_m'] * 1000:.2g} mm (skeleton offsets {b['offsets_max_m'] * 1000:.2g} mm)",
         "≈ 0 (< 0.1 mm)", b["same_joints"] and b["fk_max_m"] < 1e-4)
    s = res["skate"]
    m = s["mean"]
    line("foot skate of retargeted clips, locked ≤ source (per clip; worst margins below)",
         f"{s['met']}/{s['judged']} clips ({s['clips'] - s['judged']} without contacts); "
         f"mean source {m['source']:.2f}, raw {m['raw']:.2f}, locked {m['locked']:.2f} cm/s "
         f"(on the locker's contacts {m['locked_on_contacts']:.2f})",
         "every clip", s["met"] == s["judged"] and s["judged"] > 0)
    for r in s["worst"]:
        line(f"  {r['clip']} ({r['frames']} frames, leg ratio {r['leg_ratio']:.3f})",
             f"source {r['source']:.2f}, raw {r['raw']:.2f}, locked {r['locked']:.2f} "
             f"({r['locked_on_contacts']:.2f}) cm/s", "locked ≤ source",
             r["locked"] <= r["source"])
    line("foot skate before locking, raw ≤ source (per clip; largest ratios below)",
         f"{s['raw_met']}/{s['raw_judged']} clips", "(reported: locking is what meets it)", None)
    for r in s["worst_raw"]:
        line(f"  {r['clip']} ({r['frames']} frames, leg ratio {r['leg_ratio']:.3f})",
             f"source {r['source']:.2f}, raw {r['raw']:.2f} ({r['raw'] / r['source']:.2f}×), "
             f"locked {r['locked']:.2f} cm/s", "", None)
    reach = res["reach"]
    for lab, d in reach["labels"].items():
        line(f"label {lab}: seconds kept of in, edges, from walking",
             f"{d['seconds_kept']:.1f} of {d['seconds']:.1f} s, {d['edges']} edges, "
             f"{'yes' if d['from_walk'] else 'NO' if d['from_walk'] is False else 'no walk'}",
             "reachable from walking", bool(d["from_walk"]) if d["edges"] else None)
    line("offered_actions(graph, 1.0)", ", ".join(reach["offered"]) or "none", "", None)


def report_default_extras(res: dict[str, Any]) -> None:
    lab = res["labels_vs_manifest"]
    print("\n| measure | figure | target | status |")
    print("| --- | --- | --- | --- |")
    line(f"automatic labels vs cmu16.toml, subject 16 ({lab['seconds']:.0f} s): identity",
         f"{lab['identity'] * 100:.1f} %", "(reported)", None)
    line("  correspondence (bench_labels' table)", f"{lab['correspondence'] * 100:.1f} %",
         "≥ 90 %", lab["correspondence"] >= 0.9)
    for what, (ok, n) in lab["checks"].items():
        line(f"  {what}", f"{ok}/{n}", "", None)
    for name, r in res["latency"].items():
        line(f"key {r['key']} to {name} while walking ({res['trials']} trials)",
             f"p50 {r['p50_s']:.2f} s, p95 {r['p95_s']:.2f} s, never {r['never']}; walking "
             f"again p50 {r['walk_again_p50_s']:.2f} s, p95 {r['walk_again_p95_s']:.2f} s",
             "p50 ≤ 2 s", r["p50_s"] <= 2.0)
    if not res["latency"]:
        line("action keys", "none offered", "", False)
    line("default_graph() bytes = this build's", "same" if res["same_as_cached"] else "differ",
         "", None)


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print markdown."""
    args = build_parser().parse_args(argv)
    folder = cache_dir() / "bench-actors"
    out = args.out or folder / "actors-{}.bin".format("-".join(args.subjects))
    t0 = time.perf_counter()
    load0 = os.getloadavg()
    print(f"{platform.machine()}, Python {platform.python_version()}, "
          f"numpy {np.__version__}; {args.fps:g} Hz; command: python benchmarks/bench_actors.py "
          + " ".join(argv if argv is not None else sys.argv[1:]))
    specs = actor_specs(args.shared, args.subjects, args.clips)
    target = specs[0].asf
    results: dict[str, Any] = {}
    results["actors"] = measure("actors", specs, out, args.fps, target)
    report_set("actors (subjects " + ", ".join(args.subjects) + ", labels from the motion)",
               results["actors"])
    if not args.skip_default:
        dspecs = read_manifest(default_manifest())
        cached = default_graph()  # the game's graph, built once into the cache folder
        res = measure("default", dspecs, folder / "default.bin", args.fps, dspecs[0].asf)
        res["same_as_cached"] = (args.fps == BuildParams().fps
                                 and file_sha256(cached) == file_sha256(folder / "default.bin"))
        print("[default] labels vs manifest, action latency", file=sys.stderr, flush=True)
        res["labels_vs_manifest"] = labels_vs_manifest(args.fps)
        res["trials"] = args.trials
        res["latency"] = latencies(MotionGraph.load(cached), args.trials)
        results["default"] = res
        report_set("default (assets/mocap/default.toml)", res,
                   10.0 if args.fps == 30.0 else None)
        report_default_extras(res)
    print(f"\nbenchmark wall time {time.perf_counter() - t0:.0f} s; load average (1, 5, 15 "
          f"min) at the start {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}, at the end "
          + " ".join(f"{x:.2f}" for x in os.getloadavg()) + f" on {os.cpu_count()} cores")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
