"""Choosing transitions: local minima of the window distance image under a threshold.

Costs are reported as the weighted RMS point distance of the aligned windows,
``sqrt(D / W)`` in metres, where D is Kovar's summed squared distance and W the total
point weight of a window: a number a user can read ("the clouds are 3 cm apart").
"""

from __future__ import annotations

import logging
import os
import shutil
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from motiongraph.build.clipset import ClipSet
from motiongraph.build.distance import sample_pair_distances
from motiongraph.build.minima import default_tile, find_local_minima
from motiongraph.build.structure import Transitions
from motiongraph.build.threshold import ThresholdRule, choose_threshold, sample_best_matches
from motiongraph.build.windows import (
    WindowFeatures,
    features_complete,
    open_features,
    window_features,
)
from motiongraph.core.errors import BuildError

if TYPE_CHECKING:
    from motiongraph.build.executor import TileExecutor

log = logging.getLogger(__name__)

#: Substrings of joint names that get a low weight by default (they glitch in CMU data).
LOW_WEIGHT_JOINTS = ("hand", "finger", "thumb", "wrist")


@dataclass(frozen=True)
class TransitionParams:
    """How transitions are chosen.

    Attributes
    ----------
    window_s : float
        Window (and blend) length, seconds (Kovar: about 1/3 s).
    threshold_m : float or None
        Absolute threshold on the RMS point distance, metres. None: from the data
        (:mod:`motiongraph.build.threshold`): this percentile of the windows' best-match
        distances, within ``threshold_floor_m`` … ``threshold_cap_m``, for all windows
        and for each label's own.
    threshold_percentile, threshold_label_percentile : float
        Percentile (0–100) of the best-match distances, of all windows and of each label's
        own windows (:class:`motiongraph.build.threshold.ThresholdRule`).
    threshold_floor_m, threshold_cap_m : float
        Bounds of the threshold from the data, metres RMS.
    diag_band_s : float
        Within one clip, skip pairs closer in time than this (they are trivially alike).
    low_weight : float
        Weight of hand, wrist and finger joints (others weigh 1).
    joint_weights : mapping of str to float
        Explicit weights by joint name; override the defaults.
    stride : int
        Coarse-to-fine search step (1: exhaustive).
    bridges_per_pair : int
        For each ordered pair of different labels (walk → run, …), also keep this many of
        the best transitions even above the threshold, so that behaviours whose motions
        never come close (walking and running do not, in the bundled data) still reach
        each other. Their cost is stored, so search can weigh it.
    bridge_max_m : float
        Bridges are never worse than this RMS distance, metres. It is also the limit of
        the transitions that join a motion no other comes close to
        (:mod:`motiongraph.build.bridges`): another actor's sneak or duck is 13-16 cm from
        anything of the bundled set.
    """

    window_s: float = 1.0 / 3.0
    threshold_m: float | None = None
    threshold_percentile: float = 75.0
    threshold_label_percentile: float = 90.0
    threshold_floor_m: float = 0.04
    threshold_cap_m: float = 0.08
    diag_band_s: float = 0.5
    low_weight: float = 0.1
    joint_weights: Mapping[str, float] = field(default_factory=dict)
    stride: int = 1
    bridges_per_pair: int = 6
    bridge_max_m: float = 0.16

    def window_frames(self, fps: float) -> int:
        """k, the window length in frames at ``fps`` (at least 2)."""
        return max(2, round(self.window_s * fps))


def joint_weights(clips: ClipSet, params: TransitionParams) -> np.ndarray:
    """(J,) weights: 1, low for hands and fingers, explicit ones from ``params``."""
    names = clips.skeleton.names
    w = np.ones(len(names))
    for j, name in enumerate(names):
        if any(s in name.lower() for s in LOW_WEIGHT_JOINTS):
            w[j] = params.low_weight
    for name, value in params.joint_weights.items():
        if name not in names:
            raise BuildError(
                f"--joint-weight names '{name}', which is not a joint of the skeleton "
                f"(joints: {', '.join(names[:8])}, …)"
            )
        if not value >= 0:
            raise BuildError(f"--joint-weight {name}={value}: weights must be ≥ 0")
        w[names.index(name)] = value
    if not np.any(w > 0):
        raise BuildError("all joint weights are zero: nothing to compare")
    return w


def window_labels(clips: ClipSet, feats: WindowFeatures) -> np.ndarray:
    """(W,) str label of each window: the label of its first frame.

    A transition from window A_i starts playing A's frame i, so A's label there is what
    it leaves; a transition into window B_j arrives within a window of B's start, so B's
    first frame's label is what it enters (a label segment lasts at least 0.5 s,
    :mod:`motiongraph.build.autolabel`, longer than a window).
    """
    return clips.frame_label_names()[feats.window_start]


@dataclass(frozen=True)
class ScanRun:
    """How the distance scan of :func:`find_transitions` runs; none of it changes the result.

    Attributes
    ----------
    executor : TileExecutor or None
        Who runs the tiles (:mod:`motiongraph.build.executor`); None: this process.
    tile : (int, int) or None
        Tile rows × columns (windows); None: :func:`motiongraph.build.minima.default_tile`
        for the windows' size.
    features : path-like or None
        Folder for memory-mapped window features (reused when it holds complete ones);
        None: in memory.
    parts : path-like or None
        Folder of finished tiles' part files (reused, and written as tiles finish).
    resumed : callable(reused, total), optional
        Told how many of the scan's tiles came from ``parts``, before the rest run.
    """

    executor: TileExecutor | None = None
    tile: tuple[int, int] | None = None
    features: str | os.PathLike[str] | None = None
    parts: str | os.PathLike[str] | None = None
    resumed: Callable[[int, int], None] | None = None


@dataclass(frozen=True, eq=False)
class TransitionSearch:
    """The result of :func:`find_transitions`, with figures for the summary and report.

    ``candidates`` are all local minima under the scan limit (the largest threshold or
    the bridge limit) whose arrival frame exists, and ``kept`` (len(candidates),) marks
    those that are ``transitions``, in the same order.
    """

    transitions: Transitions
    candidates: Transitions
    kept: np.ndarray
    threshold_m: float
    label_threshold_m: dict[str, float]
    window: int
    features: WindowFeatures
    pairs: int
    seconds: float
    tiles: int = 0
    tiles_reused: int = 0


def find_transitions(
    clips: ClipSet,
    params: TransitionParams,
    progress: Callable[[int, int], None] | None = None,
    run: ScanRun | None = None,
) -> TransitionSearch:
    """All transitions of a clip set.

    ``run`` says how the distance scan runs (executor, tiles, folders for memory-mapped
    features and finished tiles); the result is the same however it runs.

    Raises
    ------
    BuildError
        When no transition is under the threshold (the message gives a threshold that
        would give some).
    """
    import time

    run = run or ScanRun()
    k = params.window_frames(clips.fps)
    w = joint_weights(clips, params)
    if run.features is not None and features_complete(run.features):
        feats = open_features(run.features)  # a resumed build: the same inputs wrote them
    else:
        if run.features is not None:
            shutil.rmtree(run.features, ignore_errors=True)  # a killed build's partial write
        feats = window_features(
            clips.positions, clips.starts, clips.stops, k, w, dtype=np.float32,
            folder=run.features,
        )
    if feats.n_windows < 2:
        raise BuildError(
            f"only {feats.n_windows} window(s) of {k} frames in the clips: give longer clips "
            "or a shorter --window"
        )
    wt = feats.total_weight
    band = max(1, round(params.diag_band_s * clips.fps))
    labels = window_labels(clips, feats)
    if params.threshold_m is not None:
        thr_m = float(params.threshold_m)
        label_thr = {lab: thr_m for lab in clips.labels}
    else:
        rule = ThresholdRule(params.threshold_percentile, params.threshold_floor_m,
                             params.threshold_cap_m,
                             label_percentile=params.threshold_label_percentile)
        best, rows = sample_best_matches(feats, band, rng=0)
        names = list(clips.labels)
        code = np.array([names.index(lab) for lab in labels], dtype=np.int64)
        choice = choose_threshold(best, code[rows] if len(names) > 1 else None, rule)
        thr_m = choice.threshold_m
        label_thr = {lab: choice.label_threshold_m.get(c, thr_m) for c, lab in enumerate(names)}
    t0 = time.perf_counter()
    scan_m = max(
        max(label_thr.values()), params.bridge_max_m if params.bridges_per_pair > 0 else 0.0
    )
    counts = [0, 0]

    def resumed(reused: int, total: int) -> None:
        counts[:] = [total, reused]
        if run.resumed is not None:
            run.resumed(reused, total)

    minima = find_local_minima(
        feats, scan_m**2 * wt, band, tile=run.tile or default_tile(feats.n_points),
        stride=params.stride, progress=progress,
        executor=run.executor, parts=run.parts, resumed=resumed,
    )
    seconds = time.perf_counter() - t0
    n = feats.n_windows
    # the arrival frame B_{j+1} must exist in B's clip
    clip_stop = clips.stops[feats.window_clip[minima["b"]]]
    ok = feats.window_start[minima["b"]] + k < clip_stop
    minima = minima[ok]
    cost = np.sqrt(np.maximum(minima["d"], 0.0) / wt)
    la = labels[minima["a"]]
    lb = labels[minima["b"]]
    limit = np.full(len(minima), thr_m)
    for lab, value in label_thr.items():
        limit[(la == lab) & (lb == lab)] = value
    keep = cost < limit
    if params.bridges_per_pair > 0 and len(minima):
        keep |= _bridges(clips, feats, minima, cost, params.bridges_per_pair)
    candidates = Transitions(
        src=feats.window_start[minima["a"]].astype(np.int64),
        dst=feats.window_start[minima["b"]].astype(np.int64),
        cost=np.sqrt(np.maximum(minima["d"], 0.0) / wt),
        align=np.stack([minima["theta"], minima["x0"], minima["z0"]], axis=1),
    )
    minima = minima[keep]
    if len(minima) == 0:
        # a threshold near the closest 5 % of random window pairs (sampled only here)
        d = sample_pair_distances(feats, 40000, rng=0, diag_band=band)
        suggestion = float(np.percentile(np.sqrt(np.maximum(d, 0) / wt), 5.0))
        raise BuildError(
            f"no transition found under the threshold of {thr_m * 100:.1f} cm; "
            f"try --threshold {max(suggestion, thr_m * 1.5):.3f} (metres)"
        )
    tr = candidates.take(keep)
    log.info("%d transitions under %.1f cm", len(tr), thr_m * 100)
    return TransitionSearch(
        transitions=tr,
        candidates=candidates,
        kept=keep,
        threshold_m=thr_m,
        label_threshold_m=label_thr,
        window=k,
        features=feats,
        pairs=n * n,
        seconds=seconds,
        tiles=counts[0],
        tiles_reused=counts[1],
    )


def _bridges(
    clips: ClipSet,
    feats: WindowFeatures,
    minima: np.ndarray,
    cost: np.ndarray,
    per_pair: int,
) -> np.ndarray:
    """(M,) mask of the best ``per_pair`` minima for each ordered pair of different labels
    (of the windows' frames, :func:`window_labels`), from distinct (source clip,
    destination clip) pairs so that they spread over the data."""
    labels = window_labels(clips, feats)
    ca = feats.window_clip[minima["a"]]
    cb = feats.window_clip[minima["b"]]
    la, lb = labels[minima["a"]], labels[minima["b"]]
    mask = np.zeros(len(minima), dtype=bool)
    for a in clips.labels:
        for b in clips.labels:
            if a == b:
                continue
            idx = np.flatnonzero((la == a) & (lb == b))
            seen: set[tuple[int, int]] = set()
            for i in idx[np.argsort(cost[idx], kind="stable")]:
                key = (int(ca[i]), int(cb[i]))
                if key in seen:
                    continue
                seen.add(key)
                mask[i] = True
                if len(seen) >= per_pair:
                    break
    return mask
