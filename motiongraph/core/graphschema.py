"""What a baked graph holds: its arrays, metadata and edge kinds, and the checks that a graph
read back from a file is one.

Shared by the build side, which writes graph files, and the runtime, which reads them.
:data:`ARRAYS` names every array once, with its dtype and its shape in terms of the graph's
sizes (:class:`GraphDims`); :func:`check_graph` checks a set of arrays and metadata against it
and then checks what they say (indices in range, edges sorted by source, positive lengths and
durations, sane rate and window, finite numbers, labels in range and one label along each
clip edge, metadata that agrees with the arrays). :func:`upgrade_arrays` completes
the arrays of files written before an array was added. Every
failure is one :class:`~motiongraph.core.errors.GraphFileError` line naming the file, what was
expected and what was found.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from motiongraph.core.errors import GraphFileError

#: What the "kind" metadata of a graph file says, so other files are told apart from graphs.
KIND = "motiongraph.graph"

#: Edge kinds: an edge plays a run of one clip, or a blended transition between two.
CLIP, TRANSITION = 0, 1

#: Frame rates a graph may have, Hz. Playback advances by frames, so a rate far above any
#: capture rate would make every edge last next to nothing.
FPS_RANGE = (1.0, 1000.0)

#: Every array of a graph file: name -> (dtype, shape). A shape entry is an int or the name
#: of a size of :class:`GraphDims`; "N+1" is one more than the node count.
ARRAYS: dict[str, tuple[str, tuple[str | int, ...]]] = {
    # skeleton, J joints
    "skel_parents": ("<i4", ("J",)),
    "skel_offsets": ("<f8", ("J", 3)),
    "skel_axes": ("<f8", ("J", 4)),
    "skel_end_sites": ("|b1", ("J",)),
    # (left, right) x (hip, knee, ankle, toe, toe end) joint indices
    "leg_chains": ("<i4", (2, 5)),
    # F stored frames
    "frame_root": ("<f8", ("F", 3)),
    "frame_rot": ("<f4", ("F", "J", 4)),
    "frame_heading": ("<f8", ("F",)),
    "frame_clip": ("<i4", ("F",)),
    "frame_source": ("<f8", ("F",)),
    "frame_contact": ("|b1", ("F", 2)),
    "frame_label": ("<i2", ("F",)),
    # C clips
    "clip_label": ("<i2", ("C",)),
    # N nodes
    "node_frame": ("<i8", ("N",)),
    "node_edge_ptr": ("<i8", ("N+1",)),
    # E edges, S root samples each
    "edge_src": ("<i8", ("E",)),
    "edge_dst": ("<i8", ("E",)),
    "edge_kind": ("|i1", ("E",)),
    "edge_frame": ("<i8", ("E",)),
    "edge_length": ("<i8", ("E",)),
    "edge_transition": ("<i8", ("E",)),
    "edge_cost": ("<f8", ("E",)),
    "edge_label": ("<i2", ("E",)),
    "edge_delta": ("<f8", ("E", 3)),
    "edge_samples": ("<f4", ("E", "S", 2)),
    "edge_duration": ("<f8", ("E",)),
    # T transitions
    "trans_src": ("<i8", ("T",)),
    "trans_dst": ("<i8", ("T",)),
    "trans_cost": ("<f8", ("T",)),
    "trans_align": ("<f8", ("T", 3)),
    # True: the transition switches to its destination at once (a takeoff), the pose
    # difference decaying by inertialization; False: Kovar's crossfade over the window
    "trans_switch": ("|b1", ("T",)),
}

#: Which array's first axes fix each size (checked in this order; the rest must agree).
_SIZE_FROM = {"J": "skel_parents", "F": "frame_root", "C": "clip_label", "N": "node_frame",
              "E": "edge_src", "S": "edge_samples", "T": "trans_src"}

_JSON_NAMES: dict[type | tuple[type, ...], str] = {
    str: "a string", int: "an integer", (int, float): "a number", list: "a list",
    dict: "an object",
}

_FLOAT_ARRAYS = tuple(name for name, (dtype, _) in ARRAYS.items() if dtype[1] == "f")

_SIZE_NAMES = {"F": "frames", "N": "nodes", "E": "edges", "J": "joints", "S": "edge samples",
               "C": "clips"}

#: Metadata every graph file holds, with the JSON type of each value.
META: dict[str, type | tuple[type, ...]] = {
    "kind": str, "fps": (int, float), "window": int, "labels": list, "skeleton": dict,
    "clips": list, "build_params": dict, "stats": dict,
}
#: Keys of ``meta["skeleton"]``: one list entry per joint each.
META_SKELETON = ("names", "channels", "rot_orders")
#: Keys of each ``meta["clips"]`` entry (``mginfo`` lists the sources). Graphs with labels
#: found in the motion also say where each clip's labels came from: ``labels_from`` is
#: one of :data:`LABELS_FROM` (older files lack it: "manifest").
META_CLIP = ("name", "label", "source", "sha256")
LABELS_FROM = ("manifest", "motion")

#: Arrays that files written before them lack, and how :func:`upgrade_arrays` makes them.
ADDED_ARRAYS = ("frame_label", "trans_switch")
#: Keys of ``meta["stats"]`` that ``mginfo`` reports.
META_STATS = ("frames", "frames_kept", "clips", "transitions", "labels", "strongly_connected",
              "every_node_has_exit", "threshold_m")


@dataclass(frozen=True)
class GraphDims:
    """The sizes of a graph, as its arrays give them.

    Attributes
    ----------
    F : int
        Stored frames.
    N : int
        Nodes.
    E : int
        Edges.
    T : int
        Transitions (blends that transition edges play).
    J : int
        Skeleton joints.
    S : int
        Root samples per edge.
    C : int
        Clips.
    """

    F: int
    N: int
    E: int
    T: int
    J: int
    S: int
    C: int


def check_graph(
    arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any], path: str = ""
) -> GraphDims:
    """Check a graph's arrays and metadata against the schema and each other.

    Parameters
    ----------
    arrays : mapping of str to ndarray
        The arrays of :data:`ARRAYS` (others are ignored).
    meta : mapping
        The metadata of :data:`META`.
    path : str
        The file, for messages.

    Returns
    -------
    GraphDims

    Raises
    ------
    GraphFileError
        The first defect found, in one line.
    """
    _check_meta_types(meta, path)
    dims = _check_shapes(arrays, path)
    _check_content(arrays, meta, dims, path)
    return dims


def upgrade_arrays(arrays: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The arrays of a graph written before :data:`ADDED_ARRAYS` existed, completed.

    ``frame_label`` of such a graph is its clip's label (labels were per clip then), and
    ``trans_switch`` all False (every transition crossfaded then).
    Arrays already present are kept; ones that cannot be derived (their sources missing
    or of the wrong rank, which :func:`check_graph` then reports) stay missing.

    Parameters
    ----------
    arrays : mapping of str to ndarray

    Returns
    -------
    dict of str to ndarray
        A new dict; the input arrays are not copied.
    """
    out = dict(arrays)
    if "frame_label" not in out and "clip_label" in out and "frame_clip" in out:
        clip_label = np.asarray(out["clip_label"])
        frame_clip = np.asarray(out["frame_clip"])
        if (clip_label.ndim == 1 and frame_clip.ndim == 1 and len(clip_label)
                and np.issubdtype(frame_clip.dtype, np.integer)):
            # an out-of-range frame_clip is clipped here and reported by check_graph
            index = np.clip(frame_clip, 0, len(clip_label) - 1)
            out["frame_label"] = clip_label[index].astype("<i2")
    if "trans_switch" not in out and "trans_src" in out and np.ndim(out["trans_src"]) == 1:
        out["trans_switch"] = np.zeros(len(out["trans_src"]), dtype=bool)
    return out


def _fail(path: str, detail: str) -> GraphFileError:
    return GraphFileError(f"{path}: invalid graph file: {detail}; rebuild it with mgbuild")


def _check_meta_types(meta: Mapping[str, Any], path: str) -> None:
    if meta.get("kind") != KIND:
        raise GraphFileError(f"{path}: not a motion graph (kind {meta.get('kind')!r})")
    for key, kind in META.items():
        if key not in meta:
            raise _fail(path, f"no metadata {key!r}")
        value = meta[key]
        if not isinstance(value, kind) or isinstance(value, bool):
            raise _fail(path, f"metadata {key!r} should be {_JSON_NAMES[kind]}, "
                              f"found {value!r:.60}")
    for key in META_STATS:
        if key not in meta["stats"]:
            raise _fail(path, f"no metadata stats[{key!r}]")


def _check_shapes(arrays: Mapping[str, np.ndarray], path: str) -> GraphDims:
    for name, (dtype, _) in ARRAYS.items():
        if name not in arrays:
            raise GraphFileError(f"{path}: incomplete graph file: no array '{name}'")
        found = np.asarray(arrays[name]).dtype
        if found != np.dtype(dtype):
            raise _fail(path, f"array {name!r} should have dtype {dtype}, found {found.str}")
    sizes: dict[str, int] = {}
    for size, name in _SIZE_FROM.items():
        axis = ARRAYS[name][1].index(size)
        shape = np.shape(arrays[name])
        if len(shape) > axis:
            sizes[size] = int(shape[axis])
    for name, (_, spec) in ARRAYS.items():
        want = tuple(
            d if isinstance(d, int) else sizes.get("N", -1) + 1 if d == "N+1" else sizes.get(d, -1)
            for d in spec
        )
        found = tuple(np.shape(arrays[name]))
        if found != want:
            letters = "(" + ", ".join(str(d) for d in spec) + ("," if len(spec) == 1 else "") + ")"
            raise _fail(path, f"array {name!r} should have shape {letters} = {want}, found {found}")
    dims = GraphDims(**sizes)
    for size in ("F", "N", "E", "J", "S", "C"):
        if getattr(dims, size) < 1:
            raise _fail(path, f"the graph has no {_SIZE_NAMES[size]}")
    return dims


def _first(mask: np.ndarray) -> int:
    """Index of the first True."""
    return int(np.flatnonzero(mask)[0])


def _in_range(path: str, name: str, values: np.ndarray, lo: int, hi: int, what: str) -> None:
    """Every value in [lo, hi)."""
    if len(values) and (values.min() < lo or values.max() >= hi):
        bad = _first((values < lo) | (values >= hi))
        raise _fail(path, f"{name}[{bad}] = {int(values[bad])} is not a valid {what} "
                          f"(expected {lo} to {hi - 1})")


def _check_content(
    a: Mapping[str, np.ndarray], meta: Mapping[str, Any], d: GraphDims, path: str
) -> None:
    """Everything :func:`check_graph` checks after the schema, in the order of its docs."""
    _check_rates(meta, d, path)
    _check_finite(a, path)
    _check_node_index(a, d, path)
    _check_edges(a, meta["window"], len(meta["labels"]), d, path, float(meta["fps"]))
    _check_clips_and_skeleton(a, meta, d, path)
    check_policies(a, meta, d, path)


#: Prefix of the arrays of baked control policies (format 2; see
#: :mod:`motiongraph.build.policy`).
POLICY_PREFIX = "policy_"


def check_policies(
    a: Mapping[str, np.ndarray], meta: Mapping[str, Any], d: GraphDims, path: str = ""
) -> None:
    """Check the steering policies a graph holds, if any.

    ``meta["policies"]["steer"]`` names each policy; policy ``p`` has ``policy_p_q`` (E, B)
    float32, finite, and ``policy_p_act`` (H + 1, N, B) unsigned, each entry below the
    node's out-degree. A graph without ``policies`` (every
    file of format 1) has none.

    Raises
    ------
    GraphFileError
    """
    pol = meta.get("policies")
    if pol is None:
        return
    steer = pol.get("steer") if isinstance(pol, dict) else None
    if not isinstance(steer, dict):
        raise _fail(path, f"metadata 'policies' should hold a 'steer' object, found {pol!r:.60}")
    degree = np.diff(np.asarray(a["node_edge_ptr"]))
    for name, spec in steer.items():
        bins = spec.get("bins") if isinstance(spec, dict) else None
        if not isinstance(bins, int) or bins < 4:
            raise _fail(path, f"policies.steer[{name!r}] should say its bins (>= 4), "
                              f"found {spec!r:.60}")
        want = {"q": ((d.E, bins), "<f4")}
        for part, (shape, dtype) in want.items():
            key = f"{POLICY_PREFIX}{name}_{part}"
            x = a.get(key)
            if x is None:
                raise GraphFileError(f"{path}: incomplete graph file: no array '{key}'")
            if x.shape != shape or x.dtype != np.dtype(dtype):
                raise _fail(path, f"{key} should be {dtype} of shape {shape}, found "
                                  f"{x.dtype.str} of shape {x.shape}")
            if x.size and not (math.isfinite(x.min()) and math.isfinite(x.max())):
                raise _fail(path, f"{key} is not finite")
        key = f"{POLICY_PREFIX}{name}_act"
        act = a.get(key)
        if act is None:
            raise GraphFileError(f"{path}: incomplete graph file: no array '{key}'")
        if (act.ndim != 3 or act.shape[1:] != (d.N, bins) or act.dtype.kind != "u"
                or len(act) < 2):
            raise _fail(path, f"{key} should be unsigned of shape (H + 1, {d.N}, {bins}), "
                              f"found {act.dtype.str} of shape {act.shape}")
        if act.size and np.any(act.max(axis=(0, 2)) >= degree):
            raise _fail(path, f"{key} names an out-edge a node does not have")


def _check_rates(meta: Mapping[str, Any], d: GraphDims, path: str) -> None:
    labels = meta["labels"]
    if not labels or not all(isinstance(x, str) and x for x in labels):
        raise _fail(path, f"metadata 'labels' should be a list of names, found {labels!r:.60}")
    if len(set(labels)) != len(labels):
        raise _fail(path, f"metadata 'labels' repeats a name: {labels!r:.60}")
    fps, window = meta["fps"], meta["window"]
    if not (math.isfinite(fps) and FPS_RANGE[0] <= fps <= FPS_RANGE[1]):
        raise _fail(path, f"fps should be {FPS_RANGE[0]:g} to {FPS_RANGE[1]:g} Hz, found {fps!r}")
    if not 1 <= window < d.F:
        raise _fail(path, f"window should be 1 to {d.F - 1} frames, found {window!r}")


def _check_finite(a: Mapping[str, np.ndarray], path: str) -> None:
    for name in _FLOAT_ARRAYS:
        x = a[name]
        # min and max propagate NaN and show inf, without a temporary the size of the array
        if len(x) and not (math.isfinite(x.min()) and math.isfinite(x.max())):
            bad = ~np.isfinite(x.reshape(len(x), -1)).all(axis=1)
            raise _fail(path, f"{name}[{_first(bad)}] is not finite")


def _check_node_index(a: Mapping[str, np.ndarray], d: GraphDims, path: str) -> None:
    """Edges sorted by source node, ``node_edge_ptr`` their CSR pointers, every node an exit."""
    ptr, src = a["node_edge_ptr"], a["edge_src"]
    counts = np.diff(ptr)
    if ptr[0] != 0 or ptr[-1] != d.E or counts.min() < 0:
        falling = " falling" if counts.min() < 0 else ""
        raise _fail(path, f"node_edge_ptr should rise from 0 to {d.E}, found "
                          f"{int(ptr[0])} … {int(ptr[-1])}{falling}")
    _in_range(path, "edge_src", src, 0, d.N, "node")
    if not np.array_equal(src, np.repeat(np.arange(d.N), counts)):
        raise _fail(path, "edges should be sorted by source node as node_edge_ptr says")
    if counts.min() == 0:
        raise _fail(path, f"node {_first(counts == 0)} has no edge leaving it")
    _in_range(path, "edge_dst", a["edge_dst"], 0, d.N, "node")
    _in_range(path, "node_frame", a["node_frame"], 0, d.F, "frame")


def _check_edges(
    a: Mapping[str, np.ndarray], window: int, num_labels: int, d: GraphDims, path: str,
    fps: float,
) -> None:
    """What each edge plays and for how long, and the transitions it uses."""
    length, kind, trans = a["edge_length"], a["edge_kind"], a["edge_transition"]
    if length.min() < 1:
        bad = _first(length < 1)
        raise _fail(path, f"edge_length[{bad}] should be at least 1 frame, found "
                          f"{int(length[bad])}")
    dur = a["edge_duration"]
    if dur.min() <= 0:
        bad = _first(dur <= 0)
        raise _fail(path, f"edge_duration[{bad}] should be > 0 s, found {float(dur[bad])}")
    _in_range(path, "edge_kind", kind, CLIP, TRANSITION + 1, "edge kind")
    _in_range(path, "edge_label", a["edge_label"], 0, num_labels, "label")
    _in_range(path, "frame_label", a["frame_label"], 0, num_labels, "label")
    is_t = kind == TRANSITION
    if (trans[~is_t] != -1).any():
        bad = _first(~is_t & (trans != -1))
        raise _fail(path, f"edge_transition[{bad}] of a clip edge should be -1, found "
                          f"{int(trans[bad])}")
    _in_range(path, "edge_transition", np.where(is_t, trans, 0), 0, max(d.T, 1), "transition")
    if d.T == 0 and is_t.any():
        raise _fail(path, "transition edges but no transitions")
    _in_range(path, "trans_src", a["trans_src"], 0, d.F - window + 1, "blend start frame")
    _in_range(path, "trans_dst", a["trans_dst"], 0, d.F - window, "blend start frame")
    if (length[is_t] != window).any():
        bad = _first(is_t & (length != window))
        raise _fail(path, f"edge_length[{bad}] of a transition should be the window {window}, "
                          f"found {int(length[bad])}")
    f0 = a["edge_frame"]
    _in_range(path, "edge_frame", f0, 0, d.F, "frame")
    t_safe = np.maximum(trans, 0)
    if (f0[is_t] != a["trans_src"][t_safe[is_t]]).any():
        bad = _first(is_t & (f0 != a["trans_src"][t_safe]))
        raise _fail(path, f"edge_frame[{bad}] should be where its transition starts")
    # a clip edge plays frames f0 … f0 + n; a transition blends f0 … f0 + n - 1 into the
    # destination's b0 … b0 + n
    arrive = np.where(is_t, a["trans_dst"][t_safe] + length, f0 + length)
    _in_range(path, "arrival frame of edge", arrive, 0, d.F, "frame")
    node_frame = a["node_frame"]
    if not np.array_equal(node_frame[a["edge_src"]], f0):
        bad = _first(node_frame[a["edge_src"]] != f0)
        raise _fail(path, f"edge {bad} should start at the frame of its source node")
    if not np.array_equal(node_frame[a["edge_dst"]], arrive):
        bad = _first(node_frame[a["edge_dst"]] != arrive)
        raise _fail(path, f"edge {bad} should arrive at the frame of its destination node")
    # edge_label is not checked against frame_label: a graph may weigh an edge under
    # another label than its frames' (hand-made graphs do); but the frames a clip edge
    # plays share one label, since the build puts a node at every label change
    clip_edge = ~is_t
    inner = np.flatnonzero(clip_edge & (length > 1))
    if len(inner):
        # every frame a clip edge plays has its label: label changes only at nodes
        starts_at = np.zeros(d.F + 1, dtype=np.int64)
        change = np.zeros(d.F, dtype=np.int64)
        change[1:] = a["frame_label"][1:] != a["frame_label"][:-1]
        starts_at[1:] = np.cumsum(change)
        # changes strictly inside (f0, f0 + n): frames f0+1 … f0+n-1
        inside = starts_at[f0[inner] + length[inner]] - starts_at[f0[inner] + 1]
        if (inside > 0).any():
            bad = int(inner[_first(inside > 0)])
            raise _fail(path, f"clip edge {bad} plays frames of more than one label")
    for name in ("edge_cost", "trans_cost"):
        if len(a[name]) and a[name].min() < 0:
            bad = _first(a[name] < 0)
            raise _fail(path, f"{name}[{bad}] should be >= 0, found {float(a[name][bad])}")
    # a duration is its frames at the graph's rate (search and A* size their tables by it)
    expected = length.astype(np.float64) / fps
    off = ~(np.abs(dur - expected) <= 1e-9 * expected)
    if off.any():
        bad = _first(off)
        raise _fail(path, f"edge_duration[{bad}] should be edge_length / fps = "
                          f"{float(expected[bad]):.6g} s, found {float(dur[bad]):.6g}")


def _check_clips_and_skeleton(
    a: Mapping[str, np.ndarray], meta: Mapping[str, Any], d: GraphDims, path: str
) -> None:
    labels, clips = meta["labels"], meta["clips"]
    if len(clips) != d.C:
        raise _fail(path, f"metadata 'clips' should list the {d.C} clips, found {len(clips)}")
    _in_range(path, "frame_clip", a["frame_clip"], 0, d.C, "clip")
    _in_range(path, "clip_label", a["clip_label"], 0, len(labels), "label")
    for c, clip in enumerate(clips):
        if not isinstance(clip, dict) or any(k not in clip for k in META_CLIP):
            raise _fail(path, f"metadata clips[{c}] should have {', '.join(META_CLIP)}")
        if clip.get("labels_from", "manifest") not in LABELS_FROM:
            raise _fail(path, f"metadata clips[{c}] labels_from should be one of "
                              f"{', '.join(LABELS_FROM)}, found {clip['labels_from']!r:.40}")
        if clip["label"] != labels[int(a["clip_label"][c])]:
            raise _fail(path, f"metadata clips[{c}] label {clip['label']!r} disagrees with "
                              f"clip_label ({labels[int(a['clip_label'][c])]!r})")
    sk = meta["skeleton"]
    for key in META_SKELETON:
        if not isinstance(sk.get(key), list) or len(sk[key]) != d.J:
            raise _fail(path, f"metadata skeleton[{key!r}] should list the {d.J} joints")
    _in_range(path, "leg_chains", a["leg_chains"].reshape(-1), 0, d.J, "joint")
    _check_leg_chains(a["leg_chains"], a["skel_parents"], d, path)


def _check_leg_chains(chains: np.ndarray, parents: np.ndarray, d: GraphDims, path: str) -> None:
    """Each leg is a run of non-root joints from parent to child (hip, knee, ankle, toe, toe
    end), as the foot locker needs; all zeros stands for a skeleton without legs."""
    if not np.any(chains):
        return
    _in_range(path, "leg_chains", chains.reshape(-1), 1, d.J, "non-root joint")
    for side, leg in enumerate(chains.tolist()):
        for parent, child in itertools.pairwise(leg):
            if int(parents[child]) != parent:
                raise _fail(path, f"leg_chains[{side}] = {leg} is not a run of joints from "
                                  f"parent to child (joint {child}'s parent is "
                                  f"{int(parents[child])}, not {parent})")
