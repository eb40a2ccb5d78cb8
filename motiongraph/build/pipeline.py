"""The offline pipeline: clips → distance → transitions → graph → prune → bake.

:func:`build` runs it and writes one graph file; :class:`BuildParams` holds every option
that shapes the graph, :class:`RunOptions` how the build runs (who computes the distance
tiles, resuming a killed build), which never changes the graph's bytes.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from motiongraph import __version__
from motiongraph.build.autolabel import AUTO
from motiongraph.build.bake import bake
from motiongraph.build.bridges import join_clips
from motiongraph.build.cache import BuildWork, work_key
from motiongraph.build.clipset import ClipSet, load_clipset
from motiongraph.build.executor import ClusterError, TileExecutor
from motiongraph.build.gotopolicy import GotoProblem
from motiongraph.build.manifest import ClipSpec
from motiongraph.build.policy import SteerCosts, bake_policies
from motiongraph.build.structure import GraphStructure, build_structure, prune, strongly_connected
from motiongraph.build.takeoffs import with_takeoffs
from motiongraph.build.target import claim_target
from motiongraph.build.transitions import (
    ScanRun,
    TransitionParams,
    TransitionSearch,
    find_transitions,
)
from motiongraph.core.errors import BuildError, MotionGraphError
from motiongraph.core.graphfile import write_graph_file
from motiongraph.core.graphschema import CLIP
from motiongraph.core.skeleton import Skeleton
from motiongraph.retarget import JointMap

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


@dataclass(frozen=True)
class RunOptions:
    """How a build runs; none of it changes the graph file's bytes.

    Attributes
    ----------
    executor : TileExecutor or None
        Who computes the distance tiles (:mod:`motiongraph.build.executor`: a Dask
        cluster); None: this process.
    resume : bool
        Reuse what a killed run of the same build left in its work folder (window
        features, finished tiles); without it that is removed first.
    work_root : Path or None
        Folder of work folders; default ``cache_dir()/builds``
        (:class:`motiongraph.build.cache.BuildWork`).
    tile : (int, int) or None
        Distance tile rows × columns (windows); None: sized to the windows
        (:func:`motiongraph.build.minima.default_tile`).
    notify : callable(str), optional
        Told what resuming found, in one line.
    """

    executor: TileExecutor | None = None
    resume: bool = False
    work_root: Path | None = None
    tile: tuple[int, int] | None = None
    notify: Callable[[str], None] | None = None


#: What ``build(policies=...)`` takes: the baked graph's (arrays, metadata) -> the steering
#: weight sets to bake (and a go-to problem, see :func:`motiongraph.build.policy.bake_policies`).
PolicyRequest = Callable[[Mapping[str, np.ndarray], Mapping[str, Any]],
                         Mapping[str, SteerCosts | GotoProblem]]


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
    *,
    target: Target | None = None,
    run: RunOptions | None = None,
    policies: PolicyRequest | None = None,
) -> BuildResult:
    """Build a motion graph from clips and write it to ``output`` (atomically).

    Parameters
    ----------
    specs : sequence of ClipSpec
    params : BuildParams
    output : path or None
        The graph file (None: build without writing).
    progress : ProgressFactory, optional
    target : Target, optional
        The skeleton to retarget every clip onto, and a joint map; default: the first
        clip's skeleton, names matched as they are or by the shipped humanoid map.
    run : RunOptions, optional
        Who computes the distance tiles, and whether to resume a killed run.
    policies : callable(arrays, meta) -> {name: SteerCosts}, optional
        Bake a steering policy per weight set (:mod:`motiongraph.build.policy`) into the
        graph file; given the baked graph, it says the weights. None: no policies.

    The window features and each finished distance tile go to the build's work folder
    (:class:`motiongraph.build.cache.BuildWork`) as the build runs; it is removed when the
    build succeeds or fails on its input, and kept for ``run.resume`` when it is killed,
    interrupted or its cluster fails.

    Raises
    ------
    BuildError, FormatError
        With a message that names the fix; nothing is written then. Also when another
        build is writing ``output`` (:func:`motiongraph.build.target.claim_target`, which
        removes temp files of killed builds of ``output`` first).
    ClusterError
        The executor's cluster could not finish the distance tiles (finished ones kept).
    """
    target = target or Target()
    run = run or RunOptions()
    if output is None:
        return _run(specs, params, None, progress, target, run, policies)
    with claim_target(output) as removed:
        for tmp in removed:
            log.warning("removed %s, left by a build of %s that was killed", tmp.name, output)
        return _run(specs, params, output, progress, target, run, policies)


@dataclass(frozen=True)
class Target:
    """Where the clips go: a skeleton (None: the first clip's) and a joint map (None:
    identical names, then the shipped humanoid map; see :mod:`motiongraph.retarget`).

    Attributes
    ----------
    skeleton : Skeleton or None
    name : str
        The skeleton's file name, for messages.
    joint_map : JointMap or None
    """

    skeleton: Skeleton | None = None
    name: str = ""
    joint_map: JointMap | None = None


def _run(
    specs: Sequence[ClipSpec],
    params: BuildParams,
    output: str | os.PathLike[str] | None,
    progress: ProgressFactory | None,
    target: Target,
    run: RunOptions,
    policies: PolicyRequest | None = None,
) -> BuildResult:
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    k = params.transitions.window_frames(params.fps)
    step = progress("load clips", len(specs)) if progress else None
    clips = load_clipset(specs, params.fps, min_frames=k + 1, progress=step,
                         target=target.skeleton, target_name=target.name,
                         joint_map=target.joint_map)
    timings["load"] = time.perf_counter() - t0

    try:
        work = BuildWork.open(work_key_of(clips, params), run.resume, run.work_root)
    except BuildError as exc:
        if run.resume:
            raise
        # A cache folder that cannot be written (a read-only home) costs only resuming.
        log.warning("%s; building in memory (not resumable)", exc)
        return _build_graph(clips, params, output, progress, run, None, timings, policies)
    try:
        result = _build_graph(clips, params, output, progress, run, work, timings, policies)
    except ClusterError:
        work.release()  # the finished tiles are what --resume starts from
        raise
    except MotionGraphError:
        work.remove()  # the input's fault: a second try would fail the same way
        raise
    except BaseException:
        work.release()  # killed, interrupted, out of disk: keep it for --resume
        raise
    work.remove()
    return result


def work_key_of(clips: ClipSet, params: BuildParams) -> str:
    """The work folder key of a build (:func:`motiongraph.build.cache.work_key`): the loaded
    clips' joint positions, clip bounds, frame labels and names, and the parameters."""
    return work_key(
        params.as_dict() | {"version": __version__},
        [clips.positions, clips.starts, clips.stops, clips.frame_labels,
         np.asarray(clips.fps)],
        [*clips.skeleton.names, "|", *clips.label_names],
    )


def _build_graph(
    clips: ClipSet,
    params: BuildParams,
    output: str | os.PathLike[str] | None,
    progress: ProgressFactory | None,
    run: RunOptions,
    work: BuildWork | None,
    timings: dict[str, float],
    policies: PolicyRequest | None = None,
) -> BuildResult:
    if work is not None and run.resume and run.notify is not None and not work.found:
        run.notify(f"nothing to resume for this build (no work in {work.folder}): "
                   "building from the start")

    def resumed(reused: int, total: int) -> None:
        if work is not None and run.resume and work.found and run.notify is not None:
            run.notify(f"resuming: {reused} of {total} distance tiles reused from "
                       f"{work.folder}")

    t0 = time.perf_counter()
    step = progress("distance", 0) if progress else None
    scan = ScanRun(executor=run.executor, tile=run.tile,
                   features=None if work is None else work.features,
                   parts=None if work is None else work.parts, resumed=resumed)
    search = find_transitions(clips, params.transitions, progress=step, run=scan)
    timings["distance"] = search.seconds
    timings["transitions"] = time.perf_counter() - t0 - search.seconds

    t0 = time.perf_counter()
    if params.transitions.bridges_per_pair > 0:
        search = with_takeoffs(clips, search, params.transitions)
    keep = join_clips(clips, search.candidates, search.kept, search.window,
                      params.transitions.bridges_per_pair)
    search = dataclasses.replace(search, transitions=search.candidates.take(keep), kept=keep)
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
    timings["bake"] = time.perf_counter() - t0
    if policies is not None:
        t0 = time.perf_counter()
        pol_arrays, pol_meta = bake_policies(arrays, float(meta["fps"]),
                                             policies(arrays, meta))
        arrays = {**arrays, **pol_arrays}
        meta = {**meta, "policies": pol_meta}
        timings["policies"] = time.perf_counter() - t0
    if output is not None:
        t0 = time.perf_counter()
        write_graph_file(output, arrays, _without_times(meta))
        timings["bake"] += time.perf_counter() - t0
    return BuildResult(clips, search, full, graph, stats, timings, meta)


def _without_times(meta: dict[str, Any]) -> dict[str, Any]:
    """The graph file's metadata: the policies' solve times (``seconds``, for the build's
    summary) left out, so that the same inputs give the same bytes."""
    pol = meta.get("policies")
    if not pol:
        return meta
    stored = {k: v for k, v in pol.items() if k != "seconds"}
    stored["steer"] = {name: {k: v for k, v in w.items() if k != "seconds"}
                       for name, w in pol["steer"].items()}
    if "goto" in pol:
        stored["goto"] = {k: v for k, v in pol["goto"].items() if k != "seconds"}
    return {**meta, "policies": stored}


def summarise(
    clips: ClipSet, search: TransitionSearch, full: GraphStructure, graph: GraphStructure
) -> dict[str, Any]:
    """Counts for the summary and ``mginfo``: frames in and kept, nodes, edges, labels.

    ``labels`` maps each label to ``clips`` (clips with frames of it) and ``clips_kept``
    (those with a kept node), ``frames`` and ``frames_kept`` (frames of it that kept clip
    edges play), ``seconds`` and ``seconds_kept`` (the same at the graph's rate),
    ``reachable`` (some kept edge has it) and ``from_walk`` (an edge of it can be reached
    from a walking edge of the pruned graph; None when there is no walking).
    """
    frame_clip = clips.frame_clip()
    played = np.zeros(clips.num_frames, dtype=bool)
    for f0, n, kind in zip(graph.edge_frame, graph.edge_length, graph.edge_kind, strict=True):
        if kind == CLIP:
            played[f0 : f0 + n] = True
    edge_label = _edge_labels(clips, search, graph)
    from_walk = _reached_from(graph, edge_label == clips.labels.index("walk")) if (
        "walk" in clips.labels) else None
    labels: dict[str, Any] = {}
    node_clip = frame_clip[graph.node_frame]
    node_label = clips.frame_labels[graph.node_frame]
    for k, lab in enumerate(clips.labels):
        in_label = clips.frame_labels == k
        clip_ids = np.unique(frame_clip[in_label])
        kept_clips = np.unique(node_clip[np.isin(node_clip, clip_ids) & (node_label == k)])
        has_edges = edge_label == k
        labels[lab] = {
            "clips": len(clip_ids),
            "clips_kept": len(kept_clips),
            "frames": int(in_label.sum()),
            "frames_kept": int((played & in_label).sum()),
            "seconds": float(in_label.sum() / clips.fps),
            "seconds_kept": float((played & in_label).sum() / clips.fps),
            "reachable": bool(has_edges.any()),
            "from_walk": None if from_walk is None else bool(np.any(from_walk & has_edges)),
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


def _edge_labels(clips: ClipSet, search: TransitionSearch, graph: GraphStructure) -> np.ndarray:
    """(E,) label index of each edge, as :func:`motiongraph.build.bake.bake` stores it."""
    label_frame = np.where(
        graph.edge_kind == CLIP,
        graph.edge_frame,
        search.transitions.dst[np.maximum(graph.edge_transition, 0)] + search.window,
    )
    return clips.frame_labels[label_frame]


def _reached_from(graph: GraphStructure, start_edges: np.ndarray) -> np.ndarray:
    """(E,) bool: edges that can be played after one of ``start_edges`` (those included)."""
    if not start_edges.any():
        return np.zeros(graph.num_edges, dtype=bool)
    adj = csr_matrix(
        (np.ones(graph.num_edges, dtype=np.int8), (graph.edge_src, graph.edge_dst)),
        shape=(graph.num_nodes, graph.num_nodes),
    )
    seeds = np.unique(graph.edge_dst[start_edges])
    hops = dijkstra(adj, indices=seeds, unweighted=True, min_only=True)
    reached = np.isfinite(hops)
    return start_edges | reached[graph.edge_src]


def specs_from_paths(
    paths: Sequence[str | os.PathLike[str]],
    asf: str | os.PathLike[str] | None,
    fps: float | None,
    allow_outside: bool = False,
) -> list[ClipSpec]:
    """Clip specs from files, folders (their .amc and .bvh files) and manifests (.toml).

    Clips given as files or folders are labelled from their motion (label ``"auto"``,
    :mod:`motiongraph.build.autolabel`); a manifest gives its own labels.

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
            out.append(ClipSpec(path=f, label=AUTO, asf=skel, fps=fps))
    return out
