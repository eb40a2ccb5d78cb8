"""The offline pipeline: clips → distance → transitions → graph → prune → bake.

:func:`build` runs it and writes one graph file; :class:`BuildParams` holds every option.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from motiongraph import __version__
from motiongraph.build.bake import bake
from motiongraph.build.clipset import ClipSet, load_clipset
from motiongraph.build.manifest import ClipSpec
from motiongraph.build.structure import GraphStructure, build_structure, prune, strongly_connected
from motiongraph.build.target import claim_target
from motiongraph.build.transitions import TransitionParams, TransitionSearch, find_transitions
from motiongraph.core.errors import BuildError
from motiongraph.core.graphfile import write_graph_file
from motiongraph.core.graphschema import CLIP

log = logging.getLogger(__name__)

#: ``progress(stage, total)`` returns a ``step(done, total)`` callback, or None.
ProgressFactory = Callable[[str, int], Callable[[int, int], None] | None]


@dataclass(frozen=True)
class BuildParams:
    """Every option of a graph build.

    Attributes
    ----------
    fps : float
        Frame rate of the graph, Hz.
    transitions : TransitionParams
    """

    fps: float = 30.0
    transitions: TransitionParams = field(default_factory=TransitionParams)

    def as_dict(self) -> dict[str, Any]:
        """JSON-serialisable form, stored in the graph file."""
        d = dataclasses.asdict(self)
        d["transitions"]["joint_weights"] = dict(sorted(self.transitions.joint_weights.items()))
        return d


@dataclass
class BuildResult:
    """What a build produced, for the summary and the report."""

    clips: ClipSet
    search: TransitionSearch
    full: GraphStructure
    graph: GraphStructure
    stats: dict[str, Any]
    timings: dict[str, float]
    meta: dict[str, Any]


def build(
    specs: Sequence[ClipSpec],
    params: BuildParams,
    output: str | os.PathLike[str] | None,
    progress: ProgressFactory | None = None,
) -> BuildResult:
    """Build a motion graph from clips and write it to ``output`` (atomically).

    Raises
    ------
    BuildError, FormatError
        With a message that names the fix; nothing is written then. Also when another
        build is writing ``output`` (:func:`motiongraph.build.target.claim_target`, which
        removes temp files of killed builds of ``output`` first).
    """
    if output is None:
        return _run(specs, params, None, progress)
    with claim_target(output) as removed:
        for tmp in removed:
            log.warning("removed %s, left by a build of %s that was killed", tmp.name, output)
        return _run(specs, params, output, progress)


def _run(
    specs: Sequence[ClipSpec],
    params: BuildParams,
    output: str | os.PathLike[str] | None,
    progress: ProgressFactory | None,
) -> BuildResult:
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    k = params.transitions.window_frames(params.fps)
    step = progress("load clips", len(specs)) if progress else None
    clips = load_clipset(specs, params.fps, min_frames=k + 1, progress=step)
    timings["load"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    step = progress("distance", 0) if progress else None
    search = find_transitions(clips, params.transitions, progress=step)
    timings["distance"] = search.seconds
    timings["transitions"] = time.perf_counter() - t0 - search.seconds

    t0 = time.perf_counter()
    full = build_structure(clips, search.transitions, search.window)
    graph, _ = prune(full)
    if graph.num_nodes < 2 or not np.any(graph.edge_kind != CLIP):
        raise BuildError(
            "no cycle of transitions survives pruning: the clips never come close enough "
            "to each other; raise --threshold or --threshold-percentile, or add clips"
        )
    timings["graph"] = time.perf_counter() - t0
    stats = summarise(clips, search, full, graph)

    t0 = time.perf_counter()
    arrays, meta = bake(
        clips, graph, search.transitions, search.window, params.as_dict() | {
            "version": __version__,
        }, stats
    )
    if output is not None:
        write_graph_file(output, arrays, meta)
    timings["bake"] = time.perf_counter() - t0
    return BuildResult(clips, search, full, graph, stats, timings, meta)


def summarise(
    clips: ClipSet, search: TransitionSearch, full: GraphStructure, graph: GraphStructure
) -> dict[str, Any]:
    """Counts for the summary and ``mginfo``: frames in and kept, nodes, edges, labels."""
    frame_clip = clips.frame_clip()
    played = np.zeros(clips.num_frames, dtype=bool)
    for f0, n, kind in zip(graph.edge_frame, graph.edge_length, graph.edge_kind, strict=True):
        if kind == CLIP:
            played[f0 : f0 + n] = True
    labels: dict[str, Any] = {}
    node_clip = frame_clip[graph.node_frame]
    for lab in clips.labels:
        clip_ids = [c for c, lb in enumerate(clips.clip_labels) if lb == lab]
        in_label = np.isin(frame_clip, clip_ids)
        kept_clips = sorted({int(c) for c in node_clip if c in clip_ids})
        labels[lab] = {
            "clips": len(clip_ids),
            "clips_kept": len(kept_clips),
            "frames": int(in_label.sum()),
            "frames_kept": int((played & in_label).sum()),
            "reachable": bool(kept_clips),
        }
    count, _ = strongly_connected(graph.num_nodes, graph.edge_src, graph.edge_dst)
    n_trans = int(np.sum(graph.edge_kind != CLIP))
    return {
        "frames": int(clips.num_frames),
        "frames_kept": int(played.sum()),
        "clips": len(clips.clip_names),
        "nodes": graph.num_nodes,
        "edges": graph.num_edges,
        "transitions": n_trans,
        "transitions_found": len(search.transitions),
        "nodes_before_pruning": full.num_nodes,
        "edges_before_pruning": full.num_edges,
        "labels": labels,
        "strongly_connected": bool(count == 1),
        "every_node_has_exit": bool(
            np.all(np.bincount(graph.edge_src, minlength=graph.num_nodes) > 0)
        ),
        "threshold_m": search.threshold_m,
        "label_threshold_m": search.label_threshold_m,
        "window_frames": search.window,
        "window_pairs": int(search.pairs),
    }


def specs_from_paths(
    paths: Sequence[str | os.PathLike[str]],
    asf: str | os.PathLike[str] | None,
    fps: float | None,
    allow_outside: bool = False,
) -> list[ClipSpec]:
    """Clip specs from files, folders (their .amc and .bvh files) and manifests (.toml).

    ``allow_outside`` lets manifests name files outside their own folder
    (:func:`motiongraph.build.manifest.read_manifest`).

    Raises
    ------
    FormatError
        A missing path, a file that is not a clip, manifest or (for ``asf``) a skeleton.
    """
    from motiongraph.build.manifest import read_manifest
    from motiongraph.core.errors import FormatError
    from motiongraph.mocap.asf import asf_path_for

    if asf is not None and Path(asf).suffix.lower() != ".asf":
        raise FormatError(asf, None, "an .asf skeleton for --asf", f"'{Path(asf).suffix}'")
    out: list[ClipSpec] = []
    for raw in paths:
        p = Path(raw)
        if p.is_dir():
            files = sorted(
                f for f in p.iterdir() if f.suffix.lower() in (".amc", ".bvh") and f.is_file()
            )
            if not files:
                raise FormatError(p, None, "a folder with .amc or .bvh files", "none in it")
        elif p.suffix.lower() == ".toml":
            out.extend(read_manifest(p, allow_outside))
            continue
        elif p.is_file():
            files = [p]
        else:
            raise FormatError(p, None, "a clip file, folder or manifest", "no such file")
        for f in files:
            if f.suffix.lower() not in (".amc", ".bvh"):
                raise FormatError(f, None, "a .amc, .bvh or .toml file", f"'{f.suffix}'")
            skel = None
            if f.suffix.lower() == ".amc":
                skel = Path(asf) if asf else asf_path_for(f)
                if skel is None:
                    raise FormatError(
                        f, None, "a skeleton for this AMC file (give it with --asf SKEL.asf)",
                        "no single .asf file beside it",
                    )
            out.append(ClipSpec(path=f, label=_guess_label(f.stem), asf=skel, fps=fps))
    return out


def _guess_label(stem: str) -> str:
    s = stem.lower()
    for lab in ("walk", "run", "jump", "stop", "idle"):
        if lab in s:
            return lab
    return "motion"
