"""Transition threshold rules compared on every shared CMU subject and on small clip sets.

For each data set (a shared subject on its own skeleton, or a few clips), at 30 Hz with the
default window, and for each candidate rule, it reports: the threshold (cm RMS), the
transitions kept after pruning (of those found), the share of clips and frames kept, and the
quality of the kept transitions: the median, 95th percentile and worst cost (cm RMS), and
how many join unlike motions (a coarse class from the root: standing under 0.4 m/s, walking
up to 1.9 m/s, running above; "low" when the root is below 80 % of the set's median height).

The local minima are scanned once per data set, at the highest threshold any rule asks for,
and filtered per rule (a local minimum does not depend on the threshold), by monkeypatching
the build's ``find_local_minima``; the rest of the build (bridges, pruning) is the real one.

Usage::

    python benchmarks/bench_threshold.py [--mocap ../shared/mocap] [--sets 16,16runs]
        [--json out.json] [--reports DIR] [--rules DEFAULT,"one threshold"]

``--reports DIR`` also writes ``mgbuild --report`` images with the default rule (the row
``DEFAULT``: ``TransitionParams()`` as ``mgbuild`` runs it). ``--rules`` keeps only the rules
whose names contain one of the given substrings.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from motiongraph.build import transitions as transitions_module
from motiongraph.build.assets import default_manifest
from motiongraph.build.bridges import join_clips
from motiongraph.build.clipset import ClipSet, load_clipset
from motiongraph.build.distance import sample_pair_distances
from motiongraph.build.manifest import ClipSpec, read_manifest
from motiongraph.build.pipeline import BuildResult, specs_from_paths, summarise
from motiongraph.build.structure import build_structure, prune
from motiongraph.build.threshold import (
    ThresholdChoice,
    ThresholdRule,
    choose_threshold,
    sample_best_matches,
)
from motiongraph.build.transitions import (
    TransitionParams,
    find_transitions,
    joint_weights,
    window_labels,
)
from motiongraph.build.windows import window_features
from motiongraph.core.graphschema import CLIP

REPO = Path(__file__).resolve().parents[1]
FPS = 30.0
#: Highest threshold any rule may ask for, metres (the minima are scanned once, up to it):
#: the build's bridge limit, so that bridges are chosen from the same candidates.
SCAN_MAX_M = TransitionParams().bridge_max_m

#: Fixed thresholds tried, cm RMS.
FIXED_CM = (3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
#: The first rule tried, kept for comparison: the median best match within 4–6 cm.
FIRST_RULE = ThresholdRule(percentile=50.0, floor_m=0.04, cap_m=0.06)
#: Variants of the default rule tried beside it (name -> TransitionParams fields).
CANDIDATES: dict[str, dict[str, float]] = {
    "p75 within 4–8 cm, label p95": {"threshold_label_percentile": 95.0},
    "p75 within 4–8 cm, label p75": {"threshold_label_percentile": 75.0},
    "p75 within 4.5–8 cm, label p90": {"threshold_floor_m": 0.045},
    "p75 within 5–8 cm, label p90": {"threshold_floor_m": 0.05},
}
#: The automatic labels' catch-all ("fits none"): not motions of one kind.
POOLED = "other"
SUBJECTS = ("03", "05", "14", "16", "17", "29", "49", "127", "135")
#: Small sets: name -> (subject, clip stems).
SMALL_SETS = {
    "16 three runs": ("16", ("16_35", "16_36", "16_55")),
    "16 three jogs": ("16", ("16_35", "16_36", "16_45")),
    "16 two walks": ("16", ("16_15", "16_16")),
    "16 walk + run": ("16", ("16_15", "16_35")),
    "16 walk run jump": ("16", ("16_15", "16_35", "16_01")),
    "127 walk + run": ("127", ("127_03", "127_07")),
    "127 three sprints": ("127", ("127_06", "127_07", "127_08")),
    "49 two walks": ("49", ("49_06", "49_07")),
    "17 two walks": ("17", ("17_03", "17_10")),
}


def dataset_specs(mocap: Path, name: str) -> list[ClipSpec]:
    """Clip specs of a data set: a subject folder (16: the bundled labelled manifest) or a
    small set of clips."""
    if name == "16":
        return read_manifest(default_manifest())
    if name in SUBJECTS:
        return specs_from_paths([mocap / "cmu" / name], None, None)
    subject, stems = SMALL_SETS[name]
    return specs_from_paths([mocap / "cmu" / subject / f"{s}.amc" for s in stems], None, None)


def candidate_rules() -> dict[str, TransitionParams]:
    """The :data:`CANDIDATES` as build parameters (the threshold from the data)."""
    return {name: TransitionParams(**fields) for name, fields in CANDIDATES.items()}


def motion_class(clips: ClipSet, frames: np.ndarray, k: int) -> np.ndarray:
    """(T,) coarse class of the k-frame windows starting at ``frames``: 0 standing, 1 walking,
    2 running, +3 when low (root under 80 % of the set's median root height)."""
    root = clips.root_positions
    end = frames + k - 1
    speed = np.hypot(*(root[end][:, [0, 2]] - root[frames][:, [0, 2]]).T) / ((k - 1) / clips.fps)
    cls = np.digitize(speed, [0.4, 1.9])
    low = root[frames, 1] < 0.8 * np.median(root[:, 1])
    return cls + 3 * low


class CachedMinima:
    """A stand-in for ``find_local_minima`` that scans once at :data:`SCAN_MAX_M` and then
    filters: exact, since whether a pair is a local minimum does not depend on the threshold."""

    def __init__(self, real: Callable) -> None:
        self.real = real
        self.cache: dict[int, np.ndarray] = {}
        self.scan_seconds = 0.0

    def __call__(self, features, threshold, diag_band, **kwargs):
        key = id(features)
        wt = features.total_weight
        if threshold > SCAN_MAX_M**2 * wt * (1 + 1e-12):
            raise ValueError(f"threshold {np.sqrt(threshold / wt):.3f} m above the scan")
        if key not in self.cache:
            t0 = time.perf_counter()
            kwargs.pop("progress", None)
            self.cache[key] = self.real(features, SCAN_MAX_M**2 * wt, diag_band, **kwargs)
            self.scan_seconds += time.perf_counter() - t0
        m = self.cache[key]
        return m[m["d"] < threshold]


def evaluate(clips: ClipSet, tp: TransitionParams) -> tuple[BuildResult, dict]:
    """Transitions, bridges, graph and pruning of the real build under ``tp`` (the steps of
    ``pipeline._build_graph``: ``find_transitions``, ``join_clips``, ``build_structure``,
    ``prune``), with quality figures.

    Of the kept transitions, those under their threshold (the label's own when both windows
    carry it, else the global one) are "joins"; the rest are bridges (label bridges of
    ``find_transitions`` and those of ``build.bridges``), counted apart: "unlike" counts
    joins only, since a bridge joins unlike motions by design."""
    search = find_transitions(clips, tp)
    labels = clips.frame_label_names()
    cand = search.candidates
    cand_limit = np.full(len(cand), search.threshold_m)
    for lab, value in search.label_threshold_m.items():
        cand_limit[(labels[cand.src] == lab) & (labels[cand.dst] == lab)] = value
    keep = join_clips(clips, search.candidates, search.kept, search.window,
                      tp.bridges_per_pair)
    search = dataclasses.replace(search, transitions=search.candidates.take(keep), kept=keep)
    full = build_structure(clips, search.transitions, search.window)
    graph, _ = prune(full)
    stats = summarise(clips, search, full, graph)
    k = search.window
    t_idx = graph.edge_transition[graph.edge_kind != CLIP]
    tr = search.transitions
    cost = tr.cost[t_idx]
    la, lb = labels[tr.src[t_idx]], labels[tr.dst[t_idx]]
    limit = np.full(len(t_idx), search.threshold_m)
    for lab, value in search.label_threshold_m.items():
        limit[(la == lab) & (lb == lab)] = value
    bridge = cost >= limit
    unlike = motion_class(clips, tr.src[t_idx], k) != motion_class(clips, tr.dst[t_idx], k)
    fc = clips.frame_clip()
    clips_kept = len({int(c) for c in fc[graph.node_frame]}) if graph.num_nodes else 0
    played = np.zeros(clips.num_frames, dtype=bool)  # frames kept clip edges play
    for f0, n, kind in zip(graph.edge_frame, graph.edge_length, graph.edge_kind, strict=True):
        if kind == CLIP:
            played[f0 : f0 + n] = True
    per_clip = np.bincount(fc[played], minlength=len(clips.clip_names))
    joins = cost[~bridge]
    q = {
        "threshold_cm": 100 * search.threshold_m,
        "label_threshold_cm": {a: 100 * v for a, v in search.label_threshold_m.items()},
        "label_frames_kept": {a: f"{v['frames_kept']}/{v['frames']}"
                              for a, v in stats["labels"].items()},
        "found": len(search.candidates),
        "under": int(np.count_nonzero(search.candidates.cost < cand_limit)),
        "kept": len(t_idx),
        "bridges": int(bridge.sum()),
        "clips": f"{clips_kept}/{len(clips.clip_names)}",
        "clip_frames_kept": {n: f"{int(per_clip[c])}/{int(b - a)}" for c, (n, a, b) in
                            enumerate(zip(clips.clip_names, clips.starts, clips.stops,
                                          strict=True))},
        "clip_share": clips_kept / len(clips.clip_names),
        "frames_kept": int(stats["frames_kept"]),
        "frame_share": stats["frames_kept"] / stats["frames"],
        "median_cm": float(100 * np.median(joins)) if len(joins) else float("nan"),
        "p95_cm": float(100 * np.percentile(joins, 95)) if len(joins) else float("nan"),
        "worst_cm": float(100 * joins.max()) if len(joins) else float("nan"),
        "bridge_worst_cm": float(100 * cost[bridge].max()) if bridge.any() else float("nan"),
        "unlike": int(unlike[~bridge].sum()),
        "unlike_share": float(unlike[~bridge].mean()) if np.any(~bridge) else 0.0,
        "strongly_connected": stats["strongly_connected"],
    }
    return BuildResult(clips, search, full, graph, stats, {}, {}), q


def _pooling(choose: Callable, code: int) -> Callable:
    """``choose_threshold`` whose label ``code`` takes the global threshold (as labels with
    few windows do)."""

    def pooled(*args, **kwargs) -> ThresholdChoice:
        choice = choose(*args, **kwargs)
        per_label = dict(choice.label_threshold_m)
        if code in per_label:
            per_label[code] = choice.threshold_m
        return dataclasses.replace(choice, label_threshold_m=per_label)

    return pooled


def run_set(mocap: Path, name: str, report_dir: Path | None,
            only: tuple[str, ...] = ()) -> dict:
    specs = dataset_specs(mocap, name)
    base = TransitionParams()
    k = base.window_frames(FPS)
    t0 = time.perf_counter()
    clips = load_clipset(specs, FPS, min_frames=k + 1)
    load_s = time.perf_counter() - t0
    feats = window_features(clips.positions, clips.starts, clips.stops, k,
                            joint_weights(clips, base), dtype=np.float32)
    band = max(1, round(base.diag_band_s * FPS))
    t0 = time.perf_counter()
    best, rows = sample_best_matches(feats, diag_band=band, rng=0)
    best_s = time.perf_counter() - t0
    names = list(clips.labels)
    code = np.array([names.index(lab) for lab in window_labels(clips, feats)], dtype=np.int64)
    figures = {
        "set": name,
        "clips": len(clips.clip_names),
        "frames": int(clips.num_frames),
        "windows": feats.n_windows,
        "labels": names,
        "best_match_cm_p25_50_75": [float(100 * np.percentile(best, q)) for q in (25, 50, 75)],
        "best_match_seconds": best_s,
        "load_seconds": load_s,
    }
    pairs = sample_pair_distances(feats, 40000, rng=0, diag_band=band)
    old = float(np.percentile(np.sqrt(np.maximum(pairs, 0) / feats.total_weight), 2.0))
    rules: dict[str, TransitionParams] = {
        "old: 2nd pct of random pairs": TransitionParams(threshold_m=min(old, SCAN_MAX_M))}
    for cm in FIXED_CM:
        rules[f"fixed {cm:g} cm"] = TransitionParams(threshold_m=cm / 100)
    best_other, _ = sample_best_matches(feats, diag_band=band, rng=0, other_clips_only=True)
    figures["best_other_cm_p25_50_75"] = [
        float(100 * np.percentile(best_other, q)) for q in (25, 50, 75)]
    for q in (50.0, 75.0):
        thr = float(np.percentile(best, q))
        rules[f"best-match p{q:g}, no bounds"] = TransitionParams(
            threshold_m=min(thr, SCAN_MAX_M))
    first = choose_threshold(best, rule=FIRST_RULE)
    rules[f"{FIRST_RULE.describe()}"] = TransitionParams(threshold_m=first.threshold_m)
    rule = ThresholdRule()
    no_labels = choose_threshold(best, rule=rule)
    rules[f"{rule.describe()}, one threshold"] = TransitionParams(
        threshold_m=no_labels.threshold_m)
    for rname, tp in candidate_rules().items():
        rules[rname] = tp
    choice = choose_threshold(best, code[rows] if len(names) > 1 else None, rule)
    rules["DEFAULT: " + rule.describe() + (", per label" if len(names) > 1 else "")] = (
        TransitionParams())
    if POOLED in names:
        rules[f"default, but '{POOLED}' takes the global threshold"] = TransitionParams()
    if only:
        rules = {k: v for k, v in rules.items() if any(o in k for o in only)}
    cached = CachedMinima(transitions_module.find_local_minima)
    transitions_module.find_local_minima = cached
    real_choose = transitions_module.choose_threshold
    results = {}
    try:
        for rname, tp in rules.items():
            transitions_module.choose_threshold = (
                _pooling(real_choose, names.index(POOLED)) if f"'{POOLED}'" in rname
                else real_choose)
            try:
                result, q = evaluate(clips, tp)
            except Exception as exc:  # a rule that finds nothing: report it, go on
                results[rname] = {"error": str(exc)[:120]}
                continue
            results[rname] = q
            if report_dir is not None and rname.startswith("DEFAULT"):
                from motiongraph.build.report import write_report

                slug = name.replace(" ", "_").replace(",", "").replace("+", "and")
                write_report(report_dir / f"{slug}.png", result)
    finally:
        transitions_module.find_local_minima = cached.real
        transitions_module.choose_threshold = real_choose
    figures["scan_seconds"] = cached.scan_seconds
    figures["choice"] = {
        "threshold_cm": 100 * choice.threshold_m, "why": choice.reason,
        "label_threshold_cm": {names[c]: 100 * v for c, v in choice.label_threshold_m.items()}}
    figures["rules"] = results
    return figures


def print_set(fig: dict) -> None:
    p = fig["best_match_cm_p25_50_75"]
    print(f"\n## {fig['set']}: {fig['clips']} clips, {fig['frames']} frames, "
          f"{fig['windows']} windows; best match p25/50/75 {p[0]:.1f}/{p[1]:.1f}/{p[2]:.1f} cm "
          f"({fig['best_match_seconds']:.1f} s); scan {fig['scan_seconds']:.1f} s")
    o = fig["best_other_cm_p25_50_75"]
    print(f"   best match in other clips p25/50/75 {o[0]:.1f}/{o[1]:.1f}/{o[2]:.1f} cm")
    print(f"   rule chose {fig['choice']['threshold_cm']:.2f} cm: {fig['choice']['why']}; "
          "labels " + ", ".join(f"{a} {v:.1f}" for a, v in
                                fig["choice"]["label_threshold_cm"].items()))
    print("| rule | thr cm | kept/under | bridges | clips | frames | join median/p95/worst cm "
          "| unlike joins |")
    print("|---|---|---|---|---|---|---|---|")
    for rname, q in fig["rules"].items():
        if "error" in q:
            print(f"| {rname} | — | {q['error']} |")
            continue
        print(f"| {rname} | {q['threshold_cm']:.1f} | {q['kept']}/{q['under']} | "
              f"{q['bridges']} | {q['clips']} | {q['frames_kept']} "
              f"({100 * q['frame_share']:.0f} %) | "
              f"{q['median_cm']:.1f}/{q['p95_cm']:.1f}/{q['worst_cm']:.1f} | "
              f"{q['unlike']} ({100 * q['unlike_share']:.0f} %) |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--mocap", type=Path, default=REPO.parent / "shared" / "mocap",
                   help="the shared mocap folder (default ../shared/mocap from the repo)")
    p.add_argument("--sets", default=None,
                   help="comma-separated data sets (subjects like 16, or small-set names)")
    p.add_argument("--json", type=Path, help="write all figures here")
    p.add_argument("--reports", type=Path, help="write a report PNG per set here")
    p.add_argument("--rules", default=None,
                   help="comma-separated substrings: run only the rules whose names hold one")
    args = p.parse_args(argv)
    names = args.sets.split(",") if args.sets else list(SUBJECTS) + list(SMALL_SETS)
    if args.reports is not None:
        args.reports.mkdir(parents=True, exist_ok=True)
    out = []
    for name in names:
        fig = run_set(args.mocap, name.strip(), args.reports,
                      tuple(args.rules.split(",")) if args.rules else ())
        print_set(fig)
        sys.stdout.flush()
        out.append(fig)
    if args.json:
        args.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
