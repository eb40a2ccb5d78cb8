"""Bridges: the transitions above the threshold that a controllable graph needs.

Transitions under the threshold (:mod:`motiongraph.build.transitions`) join motions of one
kind seamlessly, but they leave two holes that a player feels at once:

1. **Lost motions.** Some motions come close to nothing else: another actor's style, a
   duck under a bar, a sprint no run of the set is fast enough for. Under the threshold
   they have no transition in or out, and pruning to the strongly connected component
   drops them, and with them the actions they are the only data for. :func:`join_clips`
   gives each label that pruning would lose one of its segments (a run of that label in a
   clip) back: the segment with the least visible way in from the graph and out to it, of
   the transition candidates (local minima of the distance image under the bridge limit):
   an arrival in its clip at or before the segment ends, from a frame the pruned graph
   plays, and a later departure at or after the segment starts, to such a frame, the pair
   whose worse cost is lowest, with a few more of the best arrivals and departures that
   fit. A joined label can carry others, so it repeats until none is added. A jump that
   follows a run (or a walk, or a stop) in its clip is a kind of its own, a *running
   jump*: standing jumps keep the jump label in the graph, yet a takeoff from running is
   only in such a clip. It is joined when no running jump plays, entered in its run-up
   (before the jump segment, by a blend or a takeoff switch of
   :mod:`motiongraph.build.takeoffs`) and left after its landing.
2. **Slow ways between labels.** Walking and running never come within the threshold, so
   the few label bridges of :mod:`motiongraph.build.transitions` are all there is between
   them, and every way out of running ran through one frame of one run clip into a stop
   clip (2 s and more from letting Shift go to walking); every way into a jump's flight ran
   through a stop and the jump clip's standing start. :func:`quick_ways` adds, along every
   clip segment, a *way out into walking* every :data:`EXIT_SPACING_S` seconds of it, a
   *way into each other label* from walking every :data:`ENTRY_SPACING_S` of each walk
   segment, and a *way into a jump's takeoff* (arriving at most :data:`TAKEOFF_S` before
   the flight) from walking, running and stopping every :data:`TAKEOFF_SPACING_S`: in each such
   stretch the cheapest candidate under the bridge limit, if there is one, between frames
   the graph plays already.

No bridge *slides* (:func:`slides`): a blend whose root moves faster than both motions it
joins is a misaligned pair (the root is dragged across the gap), visible as a skate, and it
would also raise the graph's top speed, which A*'s heuristic divides by. No way out into
walking leaves a jump (it plays to its landing, whose standing frames lead on). Their cost
is stored like any transition's, so search weighs it.
"""

from __future__ import annotations

import logging

import numpy as np

from motiongraph.build.clipset import ClipSet
from motiongraph.build.structure import GraphStructure, Transitions, build_structure, prune
from motiongraph.core import planar
from motiongraph.core.blend import blend_weight
from motiongraph.core.graphschema import CLIP

log = logging.getLogger(__name__)

#: Rounds of joining at most (each can make the clips it joined carry others).
MAX_ROUNDS = 8
#: The label every other label should lead back into quickly (the default locomotion).
HUB = "walk"
#: The label whose flights :func:`quick_ways` gives takeoffs into.
JUMP = "jump"
#: Labels whose segments get a way into a jump's takeoff (a stop's slowing frames are the
#: nearest that running comes to a standing jump's stance).
TAKEOFF_FROM = ("walk", "run", "stop")
#: A segment of any label but walking and jumping has a way out into walking in every
#: stretch of this many seconds (where a candidate exists), seconds.
EXIT_SPACING_S = 0.5
#: A walking segment has a way into each other label, and into a takeoff, in every stretch
#: of this many seconds, seconds.
ENTRY_SPACING_S = 1.0
#: A segment of :data:`TAKEOFF_FROM` has a way into a takeoff in every stretch of this many
#: seconds, where a candidate exists, seconds (a Space press waits half of it on average).
TAKEOFF_SPACING_S = 1.0 / 3.0
#: A takeoff bridge arrives at most this long before the flight starts, seconds (the
#: blend itself lasts a window, 1/3 s).
TAKEOFF_S = 1.0
#: A takeoff switch (:mod:`motiongraph.build.takeoffs`) goes on in a jump's crouch at least
#: this long before the flight starts, seconds ...
LATE_MIN_S = 0.15
#: ... and at most this long, seconds (about a window: the switch's edge plays the end of
#: the crouch, and the flight starts in it or right after it).
LATE_MAX_S = 0.3
#: A switch into a running jump's run-up goes on at least this long before the flight,
#: seconds: the takeoff stride of a run is quicker than a standing crouch, and a run-up in
#: the data is often no longer than a window and a takeoff stride (CMU 127_25's: 0.45 s).
RUNUP_MIN_S = 0.1
#: A segment of :data:`TAKEOFF_FROM` has a takeoff switch in every stretch of this many
#: seconds, where a candidate exists, seconds.
LATE_SPACING_S = 1.0 / 6.0
#: A blend slides when its root moves faster than this many times the faster of the two
#: windows it joins ...
SLIDE_RATIO = 1.1
#: ... plus this much, m/s (two standing windows a few centimetres apart do not slide).
SLIDE_SLACK_M_S = 0.2
#: A flight is both feet off the ground for at least this many frames (as
#: :func:`motiongraph.runtime.routes.flight_edges` reads a baked graph).
FLIGHT_FRAMES = 3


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


def _segment_starts(seg_of: np.ndarray) -> np.ndarray:
    """(S,) int64 the first frame of each label segment of :func:`_segments`."""
    out = np.zeros(int(seg_of.max()) + 1, dtype=np.int64)
    out[seg_of[::-1]] = np.arange(len(seg_of))[::-1]
    return out


#: Candidates per block of the speed checks: their (block, k + 1, 2) temporaries stay a few
#: MB however many candidates a large library finds.
SPEED_BLOCK = 16384


def window_speed(clips: ClipSet, frames: np.ndarray, steps: int) -> np.ndarray:
    """(T,) the largest root floor speed over the ``steps`` frame steps from each of
    ``frames`` ((T,) int, table frames with that many frames after them in their clip),
    m/s."""
    xz = clips.root_positions[:, [0, 2]]
    frames = np.asarray(frames, dtype=np.int64)
    out = np.empty(len(frames))
    for i in range(0, len(frames), SPEED_BLOCK):
        at = np.minimum(frames[i:i + SPEED_BLOCK, None] + np.arange(steps + 1), len(xz) - 1)
        out[i:i + SPEED_BLOCK] = np.linalg.norm(np.diff(xz[at], axis=1), axis=2).max(axis=1)
    return out * clips.fps


def blend_speed(clips: ClipSet, candidates: Transitions, window: int) -> np.ndarray:
    """(T,) the largest root floor speed along each candidate's blend, m/s: Kovar's weights
    over source frames A_{i+p} and aligned destination frames B_{j+p}, p = 0 … k-1, then
    the arrival frame B_{j+k} (as :func:`motiongraph.build.structure.edge_search_data`
    places it)."""
    xz = clips.root_positions[:, [0, 2]]
    p = np.arange(window + 1)
    last = len(xz) - 1
    w = np.where(p < window, blend_weight(p, window), 0.0)[None, :, None]
    src = np.asarray(candidates.src, dtype=np.int64)
    dst = np.asarray(candidates.dst, dtype=np.int64)
    align = np.asarray(candidates.align, dtype=np.float64)
    out = np.empty(len(src))
    for i in range(0, len(src), SPEED_BLOCK):
        rows = slice(i, i + SPEED_BLOCK)
        a = xz[np.minimum(src[rows, None] + p, last)]
        b = planar.apply_xz(align[rows, None, :], xz[np.minimum(dst[rows, None] + p, last)])
        path = w * a + (1 - w) * b
        out[rows] = np.linalg.norm(np.diff(path, axis=1), axis=2).max(axis=1)
    return out * clips.fps


def slides(clips: ClipSet, candidates: Transitions, window: int) -> np.ndarray:
    """(T,) bool: candidates whose blend moves the root faster than both windows it joins
    (by :data:`SLIDE_RATIO` and :data:`SLIDE_SLACK_M_S`): the root is dragged across a
    misalignment. A switch (:attr:`Transitions.switch`) has no blend and never slides: its
    root goes on along the destination's, and the offset at the switch decays at run time
    (its cost, under the bridge limit, bounds it)."""
    # the source window is A_i … A_{i+k-1}; the destination's runs on to the arrival B_{j+k}
    own = np.maximum(window_speed(clips, candidates.src, window - 1),
                     window_speed(clips, candidates.dst, window))
    fast = blend_speed(clips, candidates, window) > SLIDE_RATIO * own + SLIDE_SLACK_M_S
    return fast & ~candidates.switches


def flight_starts(clips: ClipSet, label: int) -> np.ndarray:
    """(F,) bool: first frames of flights (no foot planted, by
    :func:`motiongraph.core.contacts.foot_contacts`, for at least :data:`FLIGHT_FRAMES`
    frames of one clip) in frames of label index ``label``; none for a skeleton without
    legs."""
    out = np.zeros(clips.num_frames, dtype=bool)
    try:
        air = ~clips.contacts.any(axis=1)
    except ValueError:
        return out
    for a, b in zip(clips.starts, clips.stops, strict=True):
        run = 0
        for f in range(a, b):
            run = run + 1 if air[f] else 0
            if run == FLIGHT_FRAMES and clips.frame_labels[f] == label:
                out[f - FLIGHT_FRAMES + 1] = True
    return out


def join_clips(
    clips: ClipSet,
    candidates: Transitions,
    kept: np.ndarray,
    window: int,
    per_clip: int,
) -> np.ndarray:
    """(T,) bool: ``kept`` with the bridges of this module: the transitions that give each
    label pruning would lose one segment (a run of that label in a clip) in the graph, then
    the quick ways between labels (:func:`quick_ways`).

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
        Arrivals and departures kept for each joined clip (0: no bridges at all).
    """
    keep = np.asarray(kept, dtype=bool).copy()
    if per_clip <= 0 or not len(candidates):
        return keep
    usable = ~slides(clips, candidates, window)
    # a lost label is joined by blends (a takeoff switch only as a way into a jump)
    keep = _join_lost(clips, candidates, keep, usable, window, per_clip)
    return quick_ways(clips, candidates, keep, usable, window)


def _join_lost(clips: ClipSet, candidates: Transitions, keep: np.ndarray,
               usable: np.ndarray, window: int, per_clip: int) -> np.ndarray:
    """``keep`` with the joins of the labels pruning would lose (see the module notes)."""
    keep = keep.copy()
    frame_clip = clips.frame_clip()
    seg_of = _segments(clips)
    leave = candidates.src
    arrive = candidates.dst + window
    cost = candidates.cost
    switch = candidates.switches
    # the first frame a transition plays of its destination alone: where a blend ends, or
    # where a switch goes on
    enter = np.where(switch, candidates.dst, arrive)
    same_clip = frame_clip[leave] == frame_clip[arrive]
    first = _segment_starts(seg_of)
    kind = _segment_kinds(clips, first)
    for _ in range(MAX_ROUNDS):
        graph, _ = prune(build_structure(clips, candidates.take(keep), window))
        played = played_frames(graph, clips.num_frames)
        # a kind is played when a segment of it plays, from its approach if it has one
        seg_played = np.zeros(len(first), dtype=bool)
        seg_played[seg_of[played]] = True
        kind_played = {tuple(k) for k in kind[seg_played]}
        best: dict[tuple[int, int], tuple[float, np.ndarray, int]] = {}
        for g in np.flatnonzero([tuple(k) not in kind_played for k in kind]):
            frames = np.flatnonzero(seg_of == g)
            lo, hi = int(frames[0]), int(frames[-1])
            key = (int(kind[g, 0]), int(kind[g, 1]))
            c = frame_clip[lo]
            # into the clip at or before the segment's end, from a frame the graph plays;
            # out of it at or after the segment's start, to such a frame. A takeoff from
            # another label (a running jump) is entered in its approach, by a blend or a
            # takeoff switch, and left after its landing.
            if key[1] >= 0:
                way_in, last_in, first_out = usable, lo - 1, hi + 1
            else:
                way_in, last_in, first_out = usable & ~switch, hi, lo
            ins = np.flatnonzero(way_in & (frame_clip[arrive] == c) & (enter <= last_in)
                                 & played[leave]
                                 & ~(same_clip & (leave >= lo) & (leave <= hi)))
            outs = np.flatnonzero(usable & ~switch & (frame_clip[leave] == c)
                                  & (leave >= first_out)
                                  & played[arrive])
            if not len(ins) or not len(outs):
                continue
            pair = _best_pair(arrive[ins], cost[ins], leave[outs], cost[outs])
            if pair is None:
                continue
            i, o, worst = pair
            if key in best and best[key][0] <= worst:
                continue
            before = ins[arrive[ins] <= leave[outs[o]]]
            after = outs[leave[outs] >= arrive[ins[i]]]
            chosen = np.concatenate([[ins[i], outs[o]],
                                     before[np.argsort(cost[before], kind="stable")[:per_clip]],
                                     after[np.argsort(cost[after], kind="stable")[:per_clip]]])
            best[key] = (worst, chosen, lo)
        added = 0
        for (lab, came), (worst, chosen, lo) in sorted(best.items()):
            keep[chosen] = True
            added += 1
            what = clips.label_names[lab] + (
                f" from {clips.label_names[came]}" if came >= 0 else "")
            log.info("joined %s in clip %s (transitions of %.1f cm at worst)",
                     what, clips.clip_names[frame_clip[lo]], worst * 100)
        if not added:
            break
    return keep


def _segment_kinds(clips: ClipSet, first: np.ndarray) -> np.ndarray:
    """(S, 2) int64 the kind of each label segment (``first``: their first frames, of
    :func:`_segment_starts`): its label, and for a jump that follows a segment of a
    :data:`TAKEOFF_FROM` label in its clip (a running jump, say) that label, its approach;
    -1 for every other segment."""
    n = len(first)
    labels = clips.frame_labels.astype(np.int64)
    out = np.stack([labels[first], np.full(n, -1, dtype=np.int64)], axis=1)
    names = list(clips.label_names)
    if JUMP not in names:
        return out
    takeoff_from = [names.index(x) for x in TAKEOFF_FROM if x in names]
    prev = np.maximum(first - 1, 0)
    follows = (first > 0) & ~np.isin(first, clips.starts) & (labels[first] == names.index(JUMP))
    follows &= np.isin(labels[prev], takeoff_from)
    out[follows, 1] = labels[prev[follows]]
    return out


def _best_pair(arrive: np.ndarray, in_cost: np.ndarray, leave: np.ndarray,
               out_cost: np.ndarray) -> tuple[int, int, float] | None:
    """The way in ``i`` and way out ``o`` with ``arrive[i] <= leave[o]`` whose worse cost
    ``max(in_cost[i], out_cost[o])`` is least (of equals, the lowest ``i``, then the lowest
    ``o``), and that cost; None when no way out follows a way in. O(n log n + m log m) time
    and O(n + m) memory, where the table of all pairs would take n × m.

    Parameters
    ----------
    arrive, in_cost : (n,)
        Where each way in arrives (frame) and its cost.
    leave, out_cost : (m,)
        Where each way out leaves (frame) and its cost.
    """
    by_arrival = np.argsort(arrive, kind="stable")
    cheapest_in = np.minimum.accumulate(in_cost[by_arrival])
    # for each way out, the cheapest way in that arrives before it leaves
    count = np.searchsorted(arrive[by_arrival], leave, side="right")
    reach = count > 0
    if not reach.any():
        return None
    worst = float(np.maximum(cheapest_in[count[reach] - 1], out_cost[reach]).min())
    # the lowest i of a pair at that cost, then the lowest o for it
    fits_out = out_cost <= worst
    latest = leave[fits_out].max()
    i = int(np.flatnonzero((in_cost <= worst) & (arrive <= latest))[0])
    o = int(np.flatnonzero(fits_out & (leave >= arrive[i]))[0])
    return i, o, worst


def quick_ways(
    clips: ClipSet,
    candidates: Transitions,
    kept: np.ndarray,
    usable: np.ndarray,
    window: int,
) -> np.ndarray:
    """(T,) bool: ``kept`` with quick ways between labels: out into walking along every
    segment of another label (but jumps), into every other label along walking, and into
    a jump's takeoff along walking and running (see the module notes). A set without a
    walk label gets none.

    Parameters
    ----------
    clips : ClipSet
    candidates : Transitions
    kept : (T,) bool
    usable : (T,) bool
        Candidates that may become bridges (:func:`slides` is False).
    window : int
        k, frames in a blend.
    """
    keep = np.asarray(kept, dtype=bool).copy()
    names = list(clips.label_names)
    if HUB not in names:
        return keep
    hub = names.index(HUB)
    jump = names.index(JUMP) if JUMP in names else -1
    labels = clips.frame_labels.astype(np.int64)
    leave = candidates.src
    arrive = candidates.dst + window
    # between frames the graph plays already: a quick way shortens a route, it brings in
    # no clip (a run clip reached only by a way in from walking and a way out to it would
    # run for half a second and force walking again with Shift held)
    graph, _ = prune(build_structure(clips, candidates.take(keep), window))
    played = played_frames(graph, clips.num_frames)
    switch = candidates.switches
    ok_switch = usable & switch & played[leave] & played[arrive]
    ok = usable & ~switch & played[leave] & played[arrive]
    seg = _segments(clips)
    seg_start = _segment_starts(seg)
    src_label, dst_label = labels[leave], labels[arrive]
    before = before_flight(clips, jump) if jump >= 0 else None
    ways = {
        "out into walking": (ok & (src_label != hub) & (src_label != jump)
                             & (dst_label == hub), EXIT_SPACING_S, None),
        "from walking": (ok & (src_label == hub) & (dst_label != hub) & (dst_label != jump),
                         ENTRY_SPACING_S, dst_label),
    }
    if before is not None:
        takeoff_from = [names.index(n) for n in TAKEOFF_FROM if n in names]
        ways["into a takeoff"] = (ok & np.isin(src_label, takeoff_from)
                                  & (before[arrive] <= TAKEOFF_S - window / clips.fps),
                                  TAKEOFF_SPACING_S, None)
        # the local minima arrive at a jump's stance: the switches go on at its push off
        ways["switching into a takeoff"] = (ok_switch, LATE_SPACING_S, None)
    for what, (mask, spacing_s, kind) in ways.items():
        chosen = _cheapest_per_stretch(candidates.cost, leave, mask, seg, seg_start,
                                       max(1, round(spacing_s * clips.fps)), kind)
        added = chosen[~keep[chosen]]
        keep[chosen] = True
        if len(added):
            log.info("%d bridges %s (%.1f cm at worst)", len(added), what,
                     float(candidates.cost[added].max()) * 100)
    return keep


def before_flight(clips: ClipSet, jump: int) -> np.ndarray:
    """(F,) seconds from each frame to the next flight start of a jump in its clip (inf:
    none)."""
    starts = flight_starts(clips, jump)
    out = np.full(clips.num_frames, np.inf)
    for a, b in zip(clips.starts, clips.stops, strict=True):
        nxt = np.inf
        for f in range(b - 1, a - 1, -1):
            nxt = 0.0 if starts[f] else nxt + 1.0 / clips.fps
            out[f] = nxt
    return out


def _cheapest_per_stretch(cost: np.ndarray, leave: np.ndarray, mask: np.ndarray,
                          seg: np.ndarray, seg_start: np.ndarray, spacing: int,
                          kind: np.ndarray | None) -> np.ndarray:
    """Indices of the cheapest of the ``mask`` candidates in each stretch of ``spacing``
    frames of each source segment (and, with ``kind``, for each of its values)."""
    idx = np.flatnonzero(mask)
    if not len(idx):
        return idx
    s = seg[leave[idx]]
    stretch = (leave[idx] - seg_start[s]) // spacing
    group = np.stack([s, stretch, kind[idx] if kind is not None else np.zeros_like(s)], 1)
    order = np.lexsort((idx, cost[idx], group[:, 2], group[:, 1], group[:, 0]))
    g = group[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = np.any(g[1:] != g[:-1], axis=1)
    return np.sort(idx[order[first]])
