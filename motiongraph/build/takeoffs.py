"""Takeoff switches: transitions from walking, running and stopping straight into the end of
a jump's crouch, which the local minima of the distance image never offer.

A standing jump crouches for about 0.65 s before its feet leave the ground. Along the jump
clip the distance from a walking window falls as the crouch goes back towards the quiet
stance it started from, so every local minimum of the distance image between walking and a
jump sits at the stance, 0.7 s or more before the flight, and a Space press waited for a
blend into the stance and then the whole crouch (about 1.1 s from walking). The slope is
shallow: of the bundled walking windows' best matches arriving 0.3–0.4 s before a flight,
p10 is 13.3 cm and p50 16.0 cm, against 12.9 and 15.5 cm arriving at the stance.

:func:`takeoff_candidates` pairs each source window of the takeoff labels
(:data:`~motiongraph.build.bridges.TAKEOFF_FROM`) and of a jump clip's stance (where a
standing character waits) with its cheapest window that ends between ``LATE_MIN_S`` and
``LATE_MAX_S`` of :mod:`~motiongraph.build.bridges` before a jump's flight in its clip (the
end of a standing jump's crouch; or the last strides of a running jump's run-up, which keep
the label of the run they are, from ``RUNUP_MIN_S`` before the flight), and keeps the pairs
under :data:`SWITCH_MAX_M`. Such a transition is a *switch*
(:attr:`motiongraph.build.structure.Transitions.switch`): where the source window ends, it
goes on at once with the frames after the destination window, the last of the crouch and
the push off the floor, placed with its root and facing on the source frame's, and the run
time decays the difference of the pose by inertialization.
Crossfading a grounded walk into a push off would blend the flight away, and blending into
an earlier frame is what made the wait. :func:`motiongraph.build.bridges.quick_ways` keeps
the cheapest in each stretch of :data:`~motiongraph.build.bridges.LATE_SPACING_S` of a
source segment.

The windows are compared as the scan compares them (the same features and distance): the
0.33 s of walking before the switch against the 0.33 s of crouch before the frame it goes
on from. The choice is made on float64 distances
(:func:`motiongraph.build.distance.pair_distances`) after a float32 GEMM pass with a margin
far above its rounding, so the graph's bytes do not depend on BLAS threads.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from motiongraph.build.bridges import (
    JUMP,
    LATE_MAX_S,
    LATE_MIN_S,
    RUNUP_MIN_S,
    TAKEOFF_FROM,
    TAKEOFF_S,
    before_flight,
)
from motiongraph.build.clipset import ClipSet
from motiongraph.build.distance import distance_matrix, pair_distances
from motiongraph.build.structure import Transitions, facing, frame_poses
from motiongraph.build.transitions import TransitionParams, TransitionSearch
from motiongraph.build.windows import WindowFeatures
from motiongraph.core import planar

#: The float32 pass keeps, for each source window, every destination within this much of
#: its best cost (metres), for the float64 choice: some 25 times float32's error on a cost.
MARGIN_M = 1e-4
#: A takeoff switch costs less than this, metres (weighted RMS of the aligned windows, as
#: every transition's cost). Above the bridge limit of blends (16 cm): the pose difference
#: decays within about 0.3 s into a crouch that is itself a quick change of pose, and at 16 cm
#: a fifth of the bundled walking had no switch within a second of it.
SWITCH_MAX_M = 0.20
#: Source windows per float32 block (a block's matrix is this × the destinations).
ROW_BLOCK = 4096


def with_takeoffs(clips: ClipSet, search: TransitionSearch, params: TransitionParams
                  ) -> TransitionSearch:
    """``search`` with :func:`takeoff_candidates` appended to its candidates (not kept: the
    bridges choose among them).

    Parameters
    ----------
    clips : ClipSet
    search : TransitionSearch
    params : TransitionParams
        Its ``diag_band_s``.
    """
    band = max(1, round(params.diag_band_s * clips.fps))
    extra = takeoff_candidates(clips, search.features, search.window, SWITCH_MAX_M, band)
    kept = np.concatenate([search.kept, np.zeros(len(extra), dtype=bool)])
    return dataclasses.replace(search, candidates=search.candidates.concat(extra), kept=kept)


def takeoff_candidates(
    clips: ClipSet,
    features: WindowFeatures,
    window: int,
    limit_m: float,
    band: int,
) -> Transitions:
    """Takeoff switches from each takeoff source into a jump's push off (see the module
    notes).

    Parameters
    ----------
    clips : ClipSet
    features : WindowFeatures
        The scan's window features.
    window : int
        k, frames in a window and in a transition edge.
    limit_m : float
        Only pairs cheaper than this (metres).
    band : int
        A pair of one clip whose windows start fewer than this many frames apart is left
        out (it is the clip playing on).

    Returns
    -------
    Transitions
        With ``switch`` all True: ``src`` the frame after the source window (where the
        switch happens), ``dst`` the frame after the destination window (the first one
        played), in order of source frame; none without a jump label or takeoff sources.
    """
    empty = Transitions(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0),
                        np.zeros((0, 3)), np.zeros(0, dtype=bool))
    names = list(clips.label_names)
    if JUMP not in names:
        return empty
    starts = np.asarray(features.window_start, dtype=np.int64)
    wclip = np.asarray(features.window_clip, dtype=np.int64)
    labels = clips.frame_labels.astype(np.int64)
    after = starts + window  # the frame after each window
    stop = clips.stops[wclip]
    before = before_flight(clips, names.index(JUMP))
    # a source switches at the frame after its window; a destination goes on from the frame
    # after its window and plays a whole transition edge's frames (arriving inside its clip)
    src_ok = after < stop
    dst_ok = after + window < stop
    sources = [names.index(n) for n in TAKEOFF_FROM if n in names]
    at = np.minimum(after, clips.num_frames - 1)
    stance = _jump_stance(clips, names.index(JUMP), before)
    src = np.flatnonzero(src_ok & (np.isin(labels[at], sources) | stance[at]))
    # the end of a crouch, or of a running jump's run-up (labelled as the run it is)
    late_min = np.where(labels[at] == names.index(JUMP), LATE_MIN_S, RUNUP_MIN_S)
    dst = np.flatnonzero(dst_ok & (before[at] >= late_min - 1e-9)
                         & (before[at] <= LATE_MAX_S + 1e-9))
    if not len(src) or not len(dst):
        return empty
    weight = float(features.total_weight)
    best = np.full(len(src), -1, dtype=np.int64)
    best_cost = np.full(len(src), np.inf)
    for lo in range(0, len(src), ROW_BLOCK):
        rows = src[lo:lo + ROW_BLOCK]
        cost32 = np.sqrt(np.maximum(distance_matrix(features, rows, dst), 0.0) / weight)
        cost32[_same_stretch(wclip, starts, rows, dst, band)] = np.inf
        floor = cost32.min(axis=1)
        near = (cost32 <= (floor + MARGIN_M)[:, None]) & np.isfinite(cost32)
        r, c = np.nonzero(near)
        cost = np.sqrt(pair_distances(features, rows[r], dst[c]) / weight)
        # per row, the cheapest in float64 (the lowest destination index on a tie)
        order = np.lexsort((c, cost, r))
        first = np.ones(len(order), dtype=bool)
        first[1:] = r[order][1:] != r[order][:-1]
        pick = order[first]
        best[lo + r[pick]] = dst[c[pick]]
        best_cost[lo + r[pick]] = cost[pick]
    keep = best_cost < limit_m
    a, b = src[keep], best[keep]
    # placed where the character is: the destination frame's root and facing on the
    # source frame's (a best fit of the windows would set a crouch in place at the middle
    # of the 0.33 s walked, and the root would slide back at the switch)
    poses = frame_poses(clips, facing(clips))
    align = planar.compose(poses[after[a]], planar.inverse(poses[after[b]]))
    return Transitions(after[a], after[b], best_cost[keep], align, np.ones(len(a), dtype=bool))


def _same_stretch(wclip: np.ndarray, starts: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                  band: int) -> np.ndarray:
    """(len(rows), len(cols)) bool: pairs of one clip fewer than ``band`` frames apart."""
    same = wclip[rows][:, None] == wclip[cols][None, :]
    return same & (np.abs(starts[rows][:, None] - starts[cols][None, :]) < band)


def _jump_stance(clips: ClipSet, jump: int, before: np.ndarray) -> np.ndarray:
    """(F,) bool: a jump clip's stance, where a standing character waits: grounded frames of
    the jump label more than :data:`~motiongraph.build.bridges.TAKEOFF_S` before a flight
    (or after the last one)."""
    out = (clips.frame_labels == jump) & (before > TAKEOFF_S)
    try:
        grounded = clips.contacts.any(axis=1)
    except ValueError:
        return np.zeros(clips.num_frames, dtype=bool)
    return out & grounded
