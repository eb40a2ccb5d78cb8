"""Small hand-made motion graphs for the search, planner and loading tests.

:func:`toy_motion_graph` turns a list of edges with known root geometry into arrays and
metadata that pass every check of :func:`motiongraph.core.graphschema.check_graph`, and wraps
them in a real :class:`MotionGraph`. Every edge is a transition of its own (a transition edge
may leave and enter the same node, a clip edge cannot), one window long; node n rests on
frame ``window + n`` of one standing clip.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from motiongraph.core.graphschema import KIND, META_STATS, TRANSITION
from motiongraph.runtime.graph import MotionGraph


def toy_arrays_and_meta(
    src: Sequence[int],
    dst: Sequence[int],
    samples: np.ndarray,
    delta: np.ndarray,
    labels: Sequence[str],
    label: Sequence[int],
    cost: Sequence[float],
    fps: float = 32.0,
    window: int = 8,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and metadata of a toy graph (edges must be sorted by source node).

    Parameters
    ----------
    src, dst : sequences of int, length E
        Edge ends; nodes are 0 … max + 1.
    samples : (E, S, 2) float
        Root floor samples of each edge in its start frame, metres.
    delta : (E, 3) float
        Planar transform (turn, dx, dz) of each edge, radians and metres.
    labels : sequence of str
        Label names.
    label : sequence of int, length E
        Label index of each edge.
    cost : sequence of float, length E
        Transition cost of each edge, metres RMS.
    fps, window : float, int
        Every edge lasts ``window / fps`` seconds.
    """
    src_a = np.asarray(src, dtype=np.int64)
    dst_a = np.asarray(dst, dtype=np.int64)
    n_edges = len(src_a)
    n_nodes = int(max(src_a.max(), dst_a.max())) + 1
    n_frames = 2 * window + n_nodes
    node_frame = window + np.arange(n_nodes, dtype=np.int64)
    arrays = {
        "skel_parents": np.array([-1, 0], dtype=np.int32),
        "skel_offsets": np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0]]),
        "skel_axes": np.tile([1.0, 0.0, 0.0, 0.0], (2, 1)),
        "skel_end_sites": np.array([False, True]),
        "leg_chains": np.zeros((2, 5), dtype=np.int32),
        "frame_root": np.zeros((n_frames, 3)),
        "frame_rot": np.tile(np.float32([1, 0, 0, 0]), (n_frames, 2, 1)),
        "frame_heading": np.zeros(n_frames),
        "frame_clip": np.zeros(n_frames, dtype=np.int32),
        "frame_source": np.arange(1, n_frames + 1, dtype=np.float64),
        "frame_contact": np.ones((n_frames, 2), dtype=bool),
        "clip_label": np.zeros(1, dtype=np.int16),
        "node_frame": node_frame,
        "node_edge_ptr": np.searchsorted(src_a, np.arange(n_nodes + 1)).astype(np.int64),
        "edge_src": src_a,
        "edge_dst": dst_a,
        "edge_kind": np.full(n_edges, TRANSITION, dtype=np.int8),
        "edge_frame": node_frame[src_a],
        "edge_length": np.full(n_edges, window, dtype=np.int64),
        "edge_transition": np.arange(n_edges, dtype=np.int64),
        "edge_cost": np.asarray(cost, dtype=np.float64),
        "edge_label": np.asarray(label, dtype=np.int16),
        "edge_delta": np.asarray(delta, dtype=np.float64),
        "edge_samples": np.asarray(samples, dtype=np.float32),
        "edge_duration": np.full(n_edges, window / fps),
        "trans_src": node_frame[src_a],
        "trans_dst": node_frame[dst_a] - window,
        "trans_cost": np.asarray(cost, dtype=np.float64),
        "trans_align": np.zeros((n_edges, 3)),
    }
    meta = {
        "kind": KIND,
        "fps": float(fps),
        "window": int(window),
        "labels": list(labels),
        "skeleton": {
            "names": ["root", "head"],
            "channels": [["Xposition", "Yposition", "Zposition"], []],
            "rot_orders": ["xyz", "xyz"],
        },
        "clips": [{"name": "toy", "label": labels[0], "source": "toy.bvh",
                   "sha256": "0" * 64}],
        "build_params": {},
        "stats": dict.fromkeys(META_STATS, 0),
    }
    return arrays, meta


def toy_motion_graph(
    *args: Any, replace: Mapping[str, np.ndarray] | None = None, **kwargs: Any
) -> MotionGraph:
    """:func:`toy_arrays_and_meta` as a checked :class:`MotionGraph`; ``replace`` swaps in
    arrays (e.g. samples that never move)."""
    arrays, meta = toy_arrays_and_meta(*args, **kwargs)
    arrays.update(replace or {})
    return MotionGraph.from_arrays(arrays, meta)
