"""A set of clips on one skeleton at one frame rate: the frame table a graph is built on.

All clips are concatenated into one table with per-clip start and stop indices
(a struct of arrays; see :mod:`motiongraph.core.conventions`). Every frame carries a label:
the manifest's label of its clip, or, for clips labelled ``"auto"``, the label found in
its motion (:mod:`motiongraph.build.autolabel`).
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import cached_property, partial
from pathlib import Path

import numpy as np

from motiongraph.build.autolabel import AUTO, LABELS, LabelParams, auto_labels
from motiongraph.build.manifest import ClipSpec
from motiongraph.core.errors import BuildError, FormatError
from motiongraph.core.fk import forward_kinematics
from motiongraph.core.graphfile import file_sha256
from motiongraph.core.motion import Motion
from motiongraph.core.resample import resample
from motiongraph.core.skeleton import Skeleton
from motiongraph.mocap.asf import AsfFile, read_asf
from motiongraph.mocap.load import load_motion
from motiongraph.retarget import JointMap, retarget
from motiongraph.retarget.ground import lowest_height

log = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class ClipSet:
    """Clips concatenated into one frame table.

    Attributes
    ----------
    skeleton : Skeleton
    fps : float
        Rate of every frame in the table.
    root_positions : (F, 3) float64, metres
    rotations : (F, J, 4) float64, local quaternions
    positions : (F, J, 3) float64, world joint positions, metres
    starts, stops : (C,) int64
        Clip c is frames ``starts[c]`` … ``stops[c] - 1``.
    clip_names : tuple of str, (C,)
    clip_labels : tuple of str, (C,)
        What each clip's spec said: a label for all its frames, or ``"auto"``.
    frame_labels : (F,) int16
        Label of every frame, an index into ``label_names``.
    label_names : tuple of str, (L,)
        The labels that some frame has, in first-seen order.
    source_paths : tuple of str, (C,)
    source_sha256 : tuple of str, (C,)
    source_first : (C,) int64
        1-based source frame number of each clip's first table frame.
    source_fps : (C,) float64
        Rate of each source file.
    """

    skeleton: Skeleton
    fps: float
    root_positions: np.ndarray
    rotations: np.ndarray
    positions: np.ndarray
    starts: np.ndarray
    stops: np.ndarray
    clip_names: tuple[str, ...]
    clip_labels: tuple[str, ...]
    frame_labels: np.ndarray
    label_names: tuple[str, ...]
    source_paths: tuple[str, ...]
    source_sha256: tuple[str, ...]
    source_first: np.ndarray
    source_fps: np.ndarray

    @property
    def num_frames(self) -> int:
        """F, frames in the table."""
        return int(self.root_positions.shape[0])

    @property
    def labels(self) -> tuple[str, ...]:
        """Distinct frame labels in first-seen order (``label_names``)."""
        return self.label_names

    def frame_label_names(self) -> np.ndarray:
        """(F,) str label of every frame."""
        return np.array(self.label_names)[self.frame_labels]

    def clip_main_label(self) -> np.ndarray:
        """(C,) int16 the label of most of each clip's frames (the first such on a tie)."""
        out = np.empty(len(self.clip_names), dtype=np.int16)
        for c, (a, b) in enumerate(zip(self.starts, self.stops, strict=True)):
            counts = np.bincount(self.frame_labels[a:b], minlength=len(self.label_names))
            out[c] = int(np.argmax(counts))
        return out

    @cached_property
    def contacts(self) -> np.ndarray:
        """(F, 2) bool: the left and right toes planted in each frame
        (:func:`motiongraph.core.contacts.foot_contacts` with its defaults), computed once
        for the set. Read-only.

        Raises
        ------
        ValueError
            The skeleton has no two legs (:func:`motiongraph.core.contacts.leg_chains`).
        """
        from motiongraph.core.contacts import foot_contacts, leg_chains

        out = foot_contacts(self.positions, self.starts, self.stops, self.fps,
                            leg_chains(self.skeleton)[:, 3])
        out.flags.writeable = False
        return out

    def frame_clip(self) -> np.ndarray:
        """(F,) clip index of every frame."""
        out = np.empty(self.num_frames, dtype=np.int64)
        for c, (a, b) in enumerate(zip(self.starts, self.stops, strict=True)):
            out[a:b] = c
        return out

    def source_frame(self, frames: np.ndarray) -> np.ndarray:
        """1-based source-file frame numbers (float) of table frames ``frames``."""
        frames = np.asarray(frames)
        clip = self.frame_clip()[frames]
        local = frames - self.starts[clip]
        return self.source_first[clip] + local * (self.source_fps[clip] / self.fps)


# Below this many bytes of clip files, worker processes cost more than they save.
_PARALLEL_MIN_BYTES = 32 << 20


def _read_clips(
    specs: Sequence[ClipSpec],
    fps: float,
    min_frames: int,
    progress: Callable[[int, int], None] | None,
) -> list[tuple[ClipSpec, Motion, int, float]]:
    """Read, trim and resample every clip, in worker processes when the set is large.

    Returns ``(spec, motion at fps, first source frame, source rate)`` in ``specs``'
    order, whatever the order the workers finish in; an error is that of the first
    failing clip in that order.
    """
    workers = _reader_processes(specs)
    out: list[tuple[ClipSpec, Motion, int, float]] = []
    if workers <= 1:
        asf_cache: dict[Path, AsfFile] = {}
        for k, spec in enumerate(specs):
            out.append((spec, *_read_clip(spec, fps, min_frames, asf_cache)))
            if progress is not None:
                progress(k + 1, len(specs))
        return out
    # Each worker keeps its own skeleton cache; results come back in submission order.
    ctx = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
        results = pool.map(partial(_read_clip, fps=fps, min_frames=min_frames), specs,
                           chunksize=1)
        for k, (spec, result) in enumerate(zip(specs, results, strict=True)):
            out.append((spec, *result))
            if progress is not None:
                progress(k + 1, len(specs))
    return out


def _reader_processes(specs: Sequence[ClipSpec]) -> int:
    try:
        size = sum(spec.path.stat().st_size for spec in specs)
    except OSError:
        return 1  # a missing file: read in order, so its error is the usual one
    # Only "fork" starts workers without importing the caller's main module again (which
    # "spawn" and "forkserver" do, and which fails in scripts without a main guard); it
    # is safe only while this process runs no other Python thread.
    if (len(specs) < 2 or size < _PARALLEL_MIN_BYTES or sys.platform != "linux"
            or threading.active_count() > 1):
        return 1
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        cpus = os.cpu_count() or 1
    return max(1, min(cpus, len(specs)))


_WORKER_ASF: dict[Path, AsfFile] = {}


def _read_clip(
    spec: ClipSpec,
    fps: float,
    min_frames: int,
    asf_cache: dict[Path, AsfFile] | None = None,
) -> tuple[Motion, int, float]:
    """One clip read, trimmed and resampled to ``fps``: (motion, first frame, source rate)."""
    cache = _WORKER_ASF if asf_cache is None else asf_cache
    asf = None
    if spec.path.suffix.lower() == ".amc" and spec.asf is not None:
        key = spec.asf.resolve()
        if key not in cache:
            cache[key] = read_asf(spec.asf)
        asf = cache[key]
    motion = load_motion(spec.path, asf=asf, fps=spec.fps)
    n = motion.num_frames
    first = 1 if spec.first is None else spec.first
    last = n if spec.last is None else min(spec.last, n)
    if first > n:
        raise FormatError(spec.path, None, f"a trim inside its {n} frames", f"first = {first}")
    source_rate = motion.fps
    motion = resample(motion.slice(first - 1, last), fps)
    if motion.num_frames < min_frames:
        raise BuildError(
            f"{spec.path}: {motion.num_frames} frames at {fps:g} Hz after trimming, shorter "
            f"than the transition window of {min_frames} frames; drop the clip or use a "
            "shorter --window"
        )
    return motion, first, source_rate


def load_clipset(
    specs: Sequence[ClipSpec],
    fps: float,
    min_frames: int = 2,
    progress: Callable[[int, int], None] | None = None,
    *,
    label_params: LabelParams | None = None,
    target: Skeleton | None = None,
    target_name: str = "",
    joint_map: JointMap | None = None,
) -> ClipSet:
    """Load, trim and resample clips, then pose them and label their frames.

    Parameters
    ----------
    specs : sequence of ClipSpec
    fps : float
        Rate of the table (each clip is resampled to it).
    min_frames : int
        Clips shorter than this after trimming and resampling are an error (the
        transition window length).
    progress : callable(done, total), optional
    label_params : LabelParams, optional
        Bands of the automatic labels, for clips labelled ``"auto"``.
    target : Skeleton, optional
        The skeleton of the graph; default: the first clip's. Clips on other skeletons are
        retargeted onto it (:func:`motiongraph.retarget.retarget`), their lowest foot
        joint put at the floor height of the clips already on it (see
        :func:`_onto_target`).
    target_name : str
        How messages name the target (its file name; default: the first clip's).
    joint_map : JointMap, optional
        Which clip joint drives which target joint, for clips on skeletons with other
        names (default: identical names, then the shipped humanoid map).

    Raises
    ------
    BuildError
        A clip too short for the window, or clips to label from their motion on a
        skeleton without two legs.
    FormatError
        Unreadable clips, or a clip that cannot be retargeted (its joints that the target
        needs and the map does not give are named).
    """
    if not specs:
        raise BuildError("no clips to build from: give AMC/BVH files, folders or a manifest")
    loaded = _read_clips(specs, fps, min_frames, progress)
    if target is None:
        target = loaded[0][1].skeleton
        target_name = target_name or f"the skeleton of {loaded[0][0].path.name}"
    motions = _onto_target([m for _, m, _, _ in loaded], target, joint_map,
                           target_name or "the target skeleton")
    skeleton = target
    roots, rots, starts, stops = [], [], [], []
    names, labels, paths, shas, firsts, src_fps = [], [], [], [], [], []
    total = 0
    for (spec, _, first, source_rate), motion in zip(loaded, motions, strict=True):
        roots.append(motion.root_positions)
        rots.append(motion.rotations)
        starts.append(total)
        total += motion.num_frames
        stops.append(total)
        names.append(spec.path.stem)
        labels.append(spec.label)
        paths.append(str(spec.path))
        shas.append(file_sha256(spec.path))
        firsts.append(first)
        src_fps.append(source_rate)
    assert skeleton is not None  # specs is non-empty
    root = np.concatenate(roots)
    rot = np.concatenate(rots)
    positions, _ = forward_kinematics(skeleton=skeleton, root_positions=root, rotations=rot)
    starts_a = np.array(starts, dtype=np.int64)
    stops_a = np.array(stops, dtype=np.int64)
    frame_labels, label_names = _frame_labels(
        labels, positions, rot[:, 0], starts_a, stops_a, float(fps), skeleton, label_params
    )
    frame_labels, label_names = _apply_segments(
        frame_labels, label_names, [sp for sp, _, _, _ in loaded], starts_a, stops_a,
        np.array(firsts, dtype=np.float64), np.array(src_fps) / float(fps))
    return ClipSet(
        skeleton=skeleton,
        fps=float(fps),
        root_positions=root,
        rotations=rot,
        positions=positions,
        starts=starts_a,
        stops=stops_a,
        clip_names=tuple(names),
        clip_labels=tuple(labels),
        frame_labels=frame_labels,
        label_names=label_names,
        source_paths=tuple(paths),
        source_sha256=tuple(shas),
        source_first=np.array(firsts, dtype=np.int64),
        source_fps=np.array(src_fps, dtype=np.float64),
    )



def _onto_target(motions: list[Motion], target: Skeleton, joint_map: JointMap | None,
                 target_name: str) -> list[Motion]:
    """The clips on ``target``: those already on it unchanged, the others retargeted.

    One floor for all: a retargeted clip's lowest foot joint goes to the median of the
    lowest foot-joint heights of the clips already on the target (each clip's own minimum
    over its frames), so that every clip stands on the same floor; when none is on it,
    each keeps its own floor in proportion (:mod:`motiongraph.retarget.ground`).
    """
    native = [m.skeleton.same_structure(target) for m in motions]
    if all(native):
        return motions
    floor = None
    feet = _foot_joints(target)
    mins = [lowest_height(target, m.root_positions, m.rotations, feet, m.translations)
            for m, own in zip(motions, native, strict=True) if own]
    if mins:
        floor = float(np.median(mins))
    out = []
    for m, own in zip(motions, native, strict=True):
        if own:
            out.append(m)
        else:
            log.info("retargeting %s onto %s", m.name, target_name)
            out.append(retarget(m, target, joint_map, floor_height=floor,
                                target_label=target_name))
    return out


def _foot_joints(skeleton: Skeleton) -> np.ndarray:
    """Joints of both feet (ankle, toes and their end sites) of a skeleton with two legs."""
    from motiongraph.core.contacts import leg_chains

    chains = leg_chains(skeleton)
    return np.unique(np.asarray(chains)[:, 2:]).astype(np.int64)


def _apply_segments(
    frame_labels: np.ndarray, names: tuple[str, ...], specs: Sequence[ClipSpec],
    starts: np.ndarray, stops: np.ndarray, first: np.ndarray, source_step: np.ndarray,
) -> tuple[np.ndarray, tuple[str, ...]]:
    """Frame labels with each clip's :class:`~motiongraph.build.manifest.Segment` ranges
    relabelled: a table frame takes a segment's label when its source frame (1-based,
    ``first + i · source_step`` for the clip's i-th frame) lies in the segment."""
    if not any(sp.segments for sp in specs):
        return frame_labels, names
    table = {name: i for i, name in enumerate(names)}
    out = frame_labels.copy()
    for c, sp in enumerate(specs):
        a, b = int(starts[c]), int(stops[c])
        src = first[c] + np.arange(b - a) * source_step[c]
        for seg in sp.segments:
            inside = (src >= seg.first - 1e-6) & (src <= seg.last + 1e-6)
            out[a:b][inside] = table.setdefault(seg.label, len(table))
    # label names in the order they first appear in the table, as without segments
    used = out[np.sort(np.unique(out, return_index=True)[1])]
    remap = np.full(len(table), -1, dtype=np.int16)
    remap[used] = np.arange(len(used), dtype=np.int16)
    inverse = {v: k for k, v in table.items()}
    return remap[out], tuple(inverse[int(i)] for i in used)


def _frame_labels(
    clip_labels: Sequence[str],
    positions: np.ndarray,
    root_rotations: np.ndarray,
    starts: np.ndarray,
    stops: np.ndarray,
    fps: float,
    skeleton: Skeleton,
    params: LabelParams | None,
) -> tuple[np.ndarray, tuple[str, ...]]:
    """(F,) int16 frame labels and their names: a clip's own label on all its frames, and
    for ``"auto"`` clips the labels found in the motion (:func:`auto_labels`)."""
    auto = [c for c, lab in enumerate(clip_labels) if lab == AUTO]
    found = np.zeros(0, dtype=np.int8)
    if auto:
        try:
            found = auto_labels(
                positions, root_rotations, starts[auto], stops[auto], fps, skeleton, params
            )
        except ValueError as exc:
            raise BuildError(
                f"cannot label the clips from their motion: {exc}; give each clip a label "
                "in a manifest"
            ) from None
    names: dict[str, int] = {}
    out = np.empty(positions.shape[0], dtype=np.int16)
    for c, lab in enumerate(clip_labels):
        a, b = int(starts[c]), int(stops[c])
        if lab != AUTO:
            out[a:b] = names.setdefault(lab, len(names))
            continue
        seq = found[a:b]
        # labels in the order they first appear in the clip
        first = np.unique(seq, return_index=True)[1]
        remap = np.zeros(len(LABELS), dtype=np.int16)
        for k in seq[np.sort(first)]:
            remap[k] = names.setdefault(LABELS[int(k)], len(names))
        out[a:b] = remap[seq]
    return out, tuple(names)
