"""Joining clips that no transition under the threshold reaches.

Some motions come close to nothing else: another actor's style, a duck under a bar, a
sprint no run of the set is fast enough for. Under the threshold they have no transition in
or out, and pruning to the strongly connected component drops them, and with them the
actions they are the only data for. :func:`join_clips` gives each label that pruning
would lose one of its segments (a run of that label in a clip) back: the segment with the
least visible way in from the graph and out to it, of the transition candidates (local
minima of the distance image under the bridge limit): an arrival in its clip at or before
the segment ends, from a frame the pruned graph plays, and a later departure at or after
the segment starts, to such a frame, the pair whose worse cost is lowest, with a few more
of the best arrivals and departures that fit. Only lost labels are joined, so that the
motions the graph has anyway keep only transitions under the threshold (and the label
bridges). A joined label can carry others, so it repeats until none is added. Their cost
is stored like any transition's, so search weighs it.
"""

from __future__ import annotations

import logging

import numpy as np

from motiongraph.build.clipset import ClipSet
from motiongraph.build.structure import GraphStructure, Transitions, build_structure, prune
from motiongraph.core.graphschema import CLIP

log = logging.getLogger(__name__)

#: Rounds of joining at most (each can make the clips it joined carry others).
MAX_ROUNDS = 8


def played_frames(graph: GraphStructure, num_frames: int) -> np.ndarray:
    """(F,) bool: frames a graph's clip edges play, and the node frames they arrive at."""
    out = np.zeros(num_frames + 1, dtype=np.int64)
    clip = graph.edge_kind == CLIP
    f0 = graph.edge_frame[clip]
    np.add.at(out, f0, 1)
    np.add.at(out, f0 + graph.edge_length[clip] + 1, -1)
    return np.cumsum(out)[:num_frames] > 0


def _segments(clips: ClipSet) -> np.ndarray:
    """(F,) index of each frame's label segment: a run of one label inside one clip."""
    change = np.ones(clips.num_frames, dtype=bool)
    change[1:] = clips.frame_labels[1:] != clips.frame_labels[:-1]
    change[clips.starts] = True
    return np.cumsum(change) - 1


def join_clips(
    clips: ClipSet,
    candidates: Transitions,
    kept: np.ndarray,
    window: int,
    per_clip: int,
) -> np.ndarray:
    """(T,) bool: ``kept`` with the transitions that give each label pruning would lose one
    segment (a run of that label in a clip) in the graph.

    Parameters
    ----------
    clips : ClipSet
    candidates : Transitions
        Every transition candidate (T of them, in a fixed order).
    kept : (T,) bool
        Those chosen under the threshold (and label bridges).
    window : int
        k, frames in a blend (a transition into window B_j goes on from frame j + k).
    per_clip : int
        Arrivals and departures kept for each joined clip (0: join nothing).
    """
    keep = np.asarray(kept, dtype=bool).copy()
    if per_clip <= 0 or not len(candidates):
        return keep
    frame_clip = clips.frame_clip()
    seg_of = _segments(clips)
    leave = candidates.src
    arrive = candidates.dst + window
    cost = candidates.cost
    same_clip = frame_clip[leave] == frame_clip[arrive]
    for _ in range(MAX_ROUNDS):
        graph, _ = prune(build_structure(clips, candidates.take(keep), window))
        played = played_frames(graph, clips.num_frames)
        label_played = np.zeros(len(clips.label_names), dtype=bool)
        label_played[clips.frame_labels[played]] = True
        best: dict[int, tuple[float, np.ndarray, int]] = {}  # label -> (cost, chosen, frame)
        for g in np.unique(seg_of[~label_played[clips.frame_labels]]):
            frames = np.flatnonzero(seg_of == g)
            lo, hi = int(frames[0]), int(frames[-1])
            lab = int(clips.frame_labels[lo])
            c = frame_clip[lo]
            # into the clip at or before the segment's end, from a frame the graph plays;
            # out of it at or after the segment's start, to a frame the graph plays
            ins = np.flatnonzero((frame_clip[arrive] == c) & (arrive <= hi) & played[leave]
                                 & ~(same_clip & (leave >= lo) & (leave <= hi)))
            outs = np.flatnonzero((frame_clip[leave] == c) & (leave >= lo) & played[arrive])
            if not len(ins) or not len(outs):
                continue
            ok = arrive[ins][:, None] <= leave[outs][None, :]
            if not ok.any():
                continue
            worse = np.where(ok, np.maximum(cost[ins][:, None], cost[outs][None, :]), np.inf)
            i, o = np.unravel_index(int(np.argmin(worse)), worse.shape)
            if lab in best and best[lab][0] <= worse[i, o]:
                continue
            before = ins[arrive[ins] <= leave[outs[o]]]
            after = outs[leave[outs] >= arrive[ins[i]]]
            chosen = np.concatenate([[ins[i], outs[o]],
                                     before[np.argsort(cost[before], kind="stable")[:per_clip]],
                                     after[np.argsort(cost[after], kind="stable")[:per_clip]]])
            best[lab] = (float(worse[i, o]), chosen, lo)
        added = 0
        for lab, (worst, chosen, lo) in sorted(best.items()):
            keep[chosen] = True
            added += 1
            log.info("joined %s in clip %s (transitions of %.1f cm at worst)",
                     clips.label_names[lab], clips.clip_names[frame_clip[lo]], worst * 100)
        if not added:
            break
    return keep
    frame_clip = clips.frame_clip()
    ca = frame_clip[candidates.src]
    cb = frame_clip[candidates.dst]
    leave = candidates.src
    arrive = candidates.dst + window
    cost = candidates.cost
    for _ in range(MAX_ROUNDS):
        graph, _ = prune(build_structure(clips, candidates.take(keep), window))
        played = played_frames(graph, clips.num_frames)
        in_graph = np.zeros(len(clips.starts), dtype=bool)
        in_graph[frame_clip[graph.node_frame]] = True
        added = 0
        for c in np.flatnonzero(~in_graph):
            ins = np.flatnonzero((cb == c) & (ca != c) & played[leave])
            outs = np.flatnonzero((ca == c) & (cb != c) & played[arrive])
            if not len(ins) or not len(outs):
                continue
            ok = arrive[ins][:, None] <= leave[outs][None, :]
            if not ok.any():
                continue
            worse = np.where(ok, np.maximum(cost[ins][:, None], cost[outs][None, :]), np.inf)
            i, o = np.unravel_index(int(np.argmin(worse)), worse.shape)
            before = ins[arrive[ins] <= leave[outs[o]]]
            after = outs[leave[outs] >= arrive[ins[i]]]
            chosen = np.concatenate([[ins[i], outs[o]],
                                     before[np.argsort(cost[before], kind="stable")[:per_clip]],
                                     after[np.argsort(cost[after], kind="stable")[:per_clip]]])
            keep[chosen] = True
            added += 1
            log.info("joined clip %s (transitions of %.1f cm at worst)", clips.clip_names[c],
                     float(worse[i, o]) * 100)
        if not added:
            break
    return keep
