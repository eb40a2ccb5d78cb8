"""Baking: a built graph turned into the named arrays and metadata of a graph file.

Only frames that some kept edge plays are stored. :class:`motiongraph.runtime.graph.MotionGraph`
reads them back. Labels are stored per frame (``frame_label``) and per edge (``edge_label``);
``clip_label`` and each clip's metadata ``label`` give the label of most of the clip's frames,
and ``labels_from`` says whether it came from the manifest or from the motion.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from motiongraph.build.autolabel import AUTO
from motiongraph.build.clipset import ClipSet
from motiongraph.build.structure import GraphStructure, Transitions, edge_search_data, facing
from motiongraph.core.contacts import leg_chains
from motiongraph.core.graphschema import CLIP, KIND


def bake(
    clips: ClipSet,
    graph: GraphStructure,
    transitions: Transitions,
    window: int,
    build_params: Mapping[str, Any],
    stats: Mapping[str, Any],
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Arrays and metadata for the graph file.

    Parameters
    ----------
    clips : ClipSet
    graph : GraphStructure
        The pruned graph.
    transitions : Transitions
        All transitions; only those that kept edges use are stored.
    window : int
        Blend length k in frames.
    build_params, stats : mappings
        Stored as they are (JSON-serialisable).
    """
    heading = facing(clips)
    search = edge_search_data(clips, graph, transitions, heading)
    # frames any kept edge plays, including arrival frames
    used = np.zeros(clips.num_frames, dtype=bool)
    trans_used = np.unique(graph.edge_transition[graph.edge_kind != CLIP])
    for e in range(graph.num_edges):
        f0, n = int(graph.edge_frame[e]), int(graph.edge_length[e])
        used[f0 : f0 + n + 1] = True
    for t in trans_used:
        b0 = int(transitions.dst[t])
        used[b0 : b0 + window + 1] = True
    used[graph.node_frame] = True
    keep = np.flatnonzero(used)
    remap = np.full(clips.num_frames, -1, dtype=np.int64)
    remap[keep] = np.arange(len(keep))
    t_remap = np.full(len(transitions), -1, dtype=np.int64)
    t_remap[trans_used] = np.arange(len(trans_used))

    frame_clip = clips.frame_clip()
    chains = leg_chains(clips.skeleton)
    contacts = clips.contacts
    labels = list(clips.labels)
    clip_label = clips.clip_main_label()
    # edge label: the frames a clip edge plays (one label: structure puts a node at every
    # label change), or for a transition the frame it arrives in
    label_frame = np.where(
        graph.edge_kind == CLIP,
        graph.edge_frame,
        transitions.dst[np.maximum(graph.edge_transition, 0)] + window,
    )
    edge_label = clips.frame_labels[label_frame]
    order = np.argsort(graph.edge_src, kind="stable")
    ptr = np.searchsorted(graph.edge_src[order], np.arange(graph.num_nodes + 1))
    edge_t = graph.edge_transition.copy()
    edge_t[edge_t >= 0] = t_remap[edge_t[edge_t >= 0]]
    sk = clips.skeleton
    arrays = {
        "skel_parents": sk.parents.astype(np.int32),
        "skel_offsets": sk.offsets,
        "skel_axes": sk.axes,
        "skel_end_sites": sk.end_sites,
        "leg_chains": chains.astype(np.int32),
        "frame_root": clips.root_positions[keep],
        "frame_rot": clips.rotations[keep].astype(np.float32),
        "frame_heading": heading[keep],
        "frame_clip": frame_clip[keep].astype(np.int32),
        "frame_source": clips.source_frame(keep).astype(np.float64),
        "frame_contact": contacts[keep],
        "frame_label": clips.frame_labels[keep],
        "clip_label": clip_label,
        "node_frame": remap[graph.node_frame],
        "node_edge_ptr": ptr.astype(np.int64),
        "edge_src": graph.edge_src[order],
        "edge_dst": graph.edge_dst[order],
        "edge_kind": graph.edge_kind[order],
        "edge_frame": remap[graph.edge_frame[order]],
        "edge_length": graph.edge_length[order],
        "edge_transition": edge_t[order],
        "edge_cost": graph.edge_cost[order],
        "edge_label": edge_label[order],
        "edge_delta": search["edge_delta"][order],
        "edge_samples": search["edge_samples"][order],
        "edge_duration": search["edge_duration"][order],
        "trans_src": remap[transitions.src[trans_used]],
        "trans_dst": remap[transitions.dst[trans_used]],
        "trans_cost": transitions.cost[trans_used],
        "trans_align": transitions.align[trans_used],
        "trans_switch": transitions.switches[trans_used],
    }
    meta = {
        "kind": KIND,
        "fps": clips.fps,
        "window": int(window),
        "labels": labels,
        "skeleton": {
            "names": list(sk.names),
            "channels": [list(c) for c in sk.channels],
            "rot_orders": list(sk.rot_orders),
        },
        "clips": [
            {
                "name": clips.clip_names[c],
                "label": labels[int(clip_label[c])],
                "labels_from": "motion" if clips.clip_labels[c] == AUTO else "manifest",
                "source": Path(clips.source_paths[c]).name,
                "sha256": clips.source_sha256[c],
                "source_first": int(clips.source_first[c]),
                "source_fps": float(clips.source_fps[c]),
            }
            for c in range(len(clips.clip_names))
        ],
        "build_params": dict(build_params),
        "stats": dict(stats),
    }
    return arrays, meta
