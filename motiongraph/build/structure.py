"""The motion graph: nodes at transition endpoints, edges for clip runs and transitions.

Built offline from a :class:`~motiongraph.build.clipset.ClipSet` and a list of transitions
(:mod:`motiongraph.build.transitions`), with a node wherever a clip's label changes,
pruned to its largest strongly connected component, and
annotated with what search needs without forward kinematics.

Frames and edges
----------------
A node is a frame of the table: the frame about to be played. A clip edge from node u to
node v plays frames u … v-1 of one clip. A transition edge from node i (in clip A) to node
j+1 (in clip B) plays the k blended frames A_{i+p} ⊕ B_{j-k+1+p}, p = 0 … k-1, where B is
first moved by the transition's alignment (θ, x0, z0) into A's coordinates; playback then
continues at B_{j+1}. So every edge that leaves a node starts with that node's frame.

Each edge's search data is in the *local frame of its first frame*: origin at that frame's
root on the floor, +Z along its facing (see :func:`facing`).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import gaussian_filter1d
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from motiongraph.build.clipset import ClipSet
from motiongraph.core import planar, quat
from motiongraph.core.blend import blend_weight
from motiongraph.core.graphschema import CLIP, TRANSITION

log = logging.getLogger(__name__)

#: Planar samples stored per edge for search.
EDGE_SAMPLES = 8


@dataclass(frozen=True, eq=False)
class Transitions:
    """Transitions between windows, as arrays of length T.

    Attributes
    ----------
    src : (T,) int64
        Table frame where the blend starts (the first frame of source window A_i).
    dst : (T,) int64
        Table frame of the first frame of the destination window, B_{j-k+1}.
    cost : (T,) float64
        Weighted RMS point distance of the aligned windows, metres.
    align : (T, 3) float64
        (θ, x0, z0): the planar transform that moves B's coordinates onto A's.
    switch : (T,) bool or None
        Transitions that switch to their destination at once (the pose difference decays
        by inertialization at run time) instead of crossfading over the window: a
        takeoff's (:mod:`motiongraph.build.takeoffs`), whose destination frames hold a
        jump's push off the floor. None: none do.
    """

    src: np.ndarray
    dst: np.ndarray
    cost: np.ndarray
    align: np.ndarray
    switch: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.src.shape[0])

    @property
    def switches(self) -> np.ndarray:
        """(T,) bool: :attr:`switch`, all False when None."""
        if self.switch is None:
            return np.zeros(len(self), dtype=bool)
        return np.asarray(self.switch, dtype=bool)

    def take(self, which: np.ndarray) -> Transitions:
        """The transitions selected by ``which`` (a (T,) bool mask or indices), in order."""
        return Transitions(self.src[which], self.dst[which], self.cost[which],
                           self.align[which],
                           None if self.switch is None else self.switch[which])

    def concat(self, other: Transitions) -> Transitions:
        """These transitions, then ``other``'s."""
        switch = (None if self.switch is None and other.switch is None
                  else np.concatenate([self.switches, other.switches]))
        return Transitions(np.concatenate([self.src, other.src]),
                           np.concatenate([self.dst, other.dst]),
                           np.concatenate([self.cost, other.cost]),
                           np.concatenate([self.align, other.align]), switch)


@dataclass(frozen=True, eq=False)
class GraphStructure:
    """Nodes and edges (before or after pruning).

    Attributes
    ----------
    node_frame : (N,) int64
        Table frame of each node.
    edge_src, edge_dst : (E,) int64
        Node indices.
    edge_kind : (E,) int8
        CLIP or TRANSITION.
    edge_frame : (E,) int64
        First table frame played (the source node's frame).
    edge_length : (E,) int64
        Frames played along the edge.
    edge_transition : (E,) int64
        Index into the transitions for TRANSITION edges, -1 for clip edges.
    edge_cost : (E,) float64
        Transition cost in metres (0 for clip edges).
    """

    node_frame: np.ndarray
    edge_src: np.ndarray
    edge_dst: np.ndarray
    edge_kind: np.ndarray
    edge_frame: np.ndarray
    edge_length: np.ndarray
    edge_transition: np.ndarray
    edge_cost: np.ndarray

    @property
    def num_nodes(self) -> int:
        """N."""
        return int(self.node_frame.shape[0])

    @property
    def num_edges(self) -> int:
        """E."""
        return int(self.edge_src.shape[0])


def build_structure(clips: ClipSet, transitions: Transitions, window: int) -> GraphStructure:
    """Nodes at transition endpoints, clip ends and label changes; clip edges and
    transition edges.

    A node sits on each frame where the label changes inside a clip, so every clip edge
    plays frames of one label.

    Parameters
    ----------
    clips : ClipSet
    transitions : Transitions
        Every transition must satisfy ``src + window <= stop(A)`` and
        ``dst + window < stop(B)`` (the arrival frame exists).
    window : int
        k, frames in a blend.
    """
    frame_clip = clips.frame_clip()
    arrive = transitions.dst + window
    nodes = np.unique(
        np.concatenate(
            [clips.starts, clips.stops - 1, transitions.src, arrive, label_changes(clips)]
        )
    )
    node_of = {int(f): n for n, f in enumerate(nodes)}
    src, dst, kind, first, length, tindex, cost = [], [], [], [], [], [], []
    # clip edges between consecutive nodes of a clip
    node_clip = frame_clip[nodes]
    for n in range(len(nodes) - 1):
        if node_clip[n] == node_clip[n + 1]:
            src.append(n)
            dst.append(n + 1)
            kind.append(CLIP)
            first.append(nodes[n])
            length.append(nodes[n + 1] - nodes[n])
            tindex.append(-1)
            cost.append(0.0)
    for t in range(len(transitions)):
        src.append(node_of[int(transitions.src[t])])
        dst.append(node_of[int(arrive[t])])
        kind.append(TRANSITION)
        first.append(transitions.src[t])
        length.append(window)
        tindex.append(t)
        cost.append(transitions.cost[t])
    return GraphStructure(
        node_frame=nodes.astype(np.int64),
        edge_src=np.array(src, dtype=np.int64),
        edge_dst=np.array(dst, dtype=np.int64),
        edge_kind=np.array(kind, dtype=np.int8),
        edge_frame=np.array(first, dtype=np.int64),
        edge_length=np.array(length, dtype=np.int64),
        edge_transition=np.array(tindex, dtype=np.int64),
        edge_cost=np.array(cost, dtype=np.float64),
    )


def label_changes(clips: ClipSet) -> np.ndarray:
    """(K,) int64 frames whose label differs from the previous frame's in the same clip."""
    lab = clips.frame_labels
    change = np.zeros(clips.num_frames, dtype=bool)
    change[1:] = lab[1:] != lab[:-1]
    change[clips.starts] = False
    return np.flatnonzero(change).astype(np.int64)


def strongly_connected(num_nodes: int, src: np.ndarray, dst: np.ndarray) -> tuple[int, np.ndarray]:
    """Strongly connected components (Tarjan, via scipy.sparse.csgraph).

    Returns
    -------
    count : int
    labels : (N,) int component of each node
    """
    adj = csr_matrix(
        (np.ones(len(src), dtype=np.int8), (src, dst)), shape=(num_nodes, num_nodes)
    )
    return connected_components(adj, directed=True, connection="strong")


def prune(graph: GraphStructure) -> tuple[GraphStructure, np.ndarray]:
    """Keep the largest strongly connected component.

    Every kept node then has an exit, and every kept node (so every label that survives)
    is reachable from every other.

    Returns
    -------
    pruned : GraphStructure
        Nodes renumbered in frame order; edges in (source node, kind, frame) order.
    kept_nodes : (N_kept,) int64
        Indices of the kept nodes in the input graph.
    """
    _, comp = strongly_connected(graph.num_nodes, graph.edge_src, graph.edge_dst)
    sizes = np.bincount(comp)
    # the component with the most frames of clip edges wins ties
    best = int(np.argmax(sizes))
    keep = comp == best
    kept_nodes = np.flatnonzero(keep)
    renumber = np.full(graph.num_nodes, -1, dtype=np.int64)
    renumber[kept_nodes] = np.arange(len(kept_nodes))
    e = keep[graph.edge_src] & keep[graph.edge_dst]
    order = np.lexsort((graph.edge_frame[e], graph.edge_kind[e], renumber[graph.edge_src[e]]))
    sel = np.flatnonzero(e)[order]
    pruned = GraphStructure(
        node_frame=graph.node_frame[kept_nodes],
        edge_src=renumber[graph.edge_src[sel]],
        edge_dst=renumber[graph.edge_dst[sel]],
        edge_kind=graph.edge_kind[sel],
        edge_frame=graph.edge_frame[sel],
        edge_length=graph.edge_length[sel],
        edge_transition=graph.edge_transition[sel],
        edge_cost=graph.edge_cost[sel],
    )
    return pruned, kept_nodes


def facing(clips: ClipSet, sigma_s: float = 0.2) -> np.ndarray:
    """Facing of every frame, radians (heading convention), smoothed within each clip.

    The root's yaw swings about ±10° with each stride; a Gaussian filter over
    ``sigma_s`` seconds of the unwrapped yaw gives the direction the character is going
    to, which is what a player steers. Any per-frame reference frame composes exactly;
    this one only has to be stable.

    Returns
    -------
    (F,) float64
    """
    yaw = quat.yaw(clips.rotations[:, 0])
    out = np.empty_like(yaw)
    sigma = sigma_s * clips.fps
    for a, b in zip(clips.starts, clips.stops, strict=True):
        u = np.unwrap(yaw[a:b])
        out[a:b] = gaussian_filter1d(u, sigma, mode="nearest") if sigma > 0 else u
    return planar.wrap(out)


def frame_poses(clips: ClipSet, heading: np.ndarray) -> np.ndarray:
    """(F, 3) planar transform (heading, x, z) of each frame's local frame in clip coordinates."""
    return planar.from_pose(clips.root_positions[:, [0, 2]], heading)


def edge_search_data(
    clips: ClipSet,
    graph: GraphStructure,
    transitions: Transitions,
    heading: np.ndarray,
    samples: int = EDGE_SAMPLES,
) -> dict[str, np.ndarray]:
    """What search needs per edge, in the local frame of the edge's first frame.

    Returns
    -------
    dict with
        ``edge_delta`` (E, 3) float64: planar transform (turn, dx, dz) from the edge's start
        frame to the frame it arrives at (the next edge's start);
        ``edge_samples`` (E, S, 2) float32: root floor positions (x, z) at S evenly spaced
        times along the edge, the last one at the arrival;
        ``edge_duration`` (E,) float64 seconds.
    """
    poses = frame_poses(clips, heading)
    root_xz = clips.root_positions[:, [0, 2]]
    last = len(root_xz) - 1
    f0 = graph.edge_frame.astype(np.int64)
    n = graph.edge_length.astype(np.int64)
    is_clip = graph.edge_kind == CLIP
    tr = np.where(is_clip, 0, graph.edge_transition).astype(np.int64)
    align = transitions.align[tr] if len(transitions.align) else np.zeros((len(f0), 3))
    b0 = transitions.dst[tr].astype(np.int64) if len(transitions.dst) else f0
    # fractional frames at which to sample, 1..n (n = arrival), as np.linspace(n/S, n, S)
    start = n / samples
    step = (n - start) / (samples - 1)
    ts = np.arange(samples) * step[:, None] + start[:, None]
    ts[:, -1] = n
    i0 = np.clip(np.floor(ts).astype(np.int64), 0, n[:, None])
    i1 = np.clip(i0 + 1, 0, n[:, None])
    frac = (ts - i0)[..., None]
    # a switching transition plays its destination's frames from the start
    crossfade = is_clip | ~(transitions.switches[tr] if len(transitions) else False)
    pts = (_path_points(root_xz, f0, n, crossfade, is_clip, align, b0, i0, last) * (1 - frac)
           + _path_points(root_xz, f0, n, crossfade, is_clip, align, b0, i1, last) * frac)
    inv0 = planar.inverse(poses[f0])
    end = np.where(is_clip[:, None], poses[np.minimum(f0 + n, last)],
                   planar.compose(align, poses[np.minimum(b0 + n, last)]))
    return {
        "edge_delta": planar.compose(inv0, end),
        "edge_samples": planar.apply_xz(inv0[:, None, :], pts).astype(np.float32),
        "edge_duration": graph.edge_length.astype(np.float64) / clips.fps,
    }


def _path_points(root_xz: np.ndarray, f0: np.ndarray, n: np.ndarray, crossfade: np.ndarray,
                 is_clip: np.ndarray, align: np.ndarray, b0: np.ndarray, i: np.ndarray,
                 last: int) -> np.ndarray:
    """(E, S, 2) root floor positions at integer steps ``i`` (E, S) along each edge's path:
    a clip edge's own frames; a transition's blend of its source frames with its aligned
    destination frames (Kovar's weights; for a switch, where ``crossfade`` is False, the
    destination's alone), then the destination frame it arrives at."""
    a_xz = root_xz[np.minimum(f0[:, None] + i, last)]
    b_xz = planar.apply_xz(align[:, None, :], root_xz[np.minimum(b0[:, None] + i, last)])
    w = np.where(crossfade[:, None], blend_weight(i, n[:, None]), 0.0)[..., None]
    blended = np.where((i < n[:, None])[..., None], w * a_xz + (1 - w) * b_xz, b_xz)
    return np.where(is_clip[:, None, None], a_xz, blended)


def _interp_rows(path: np.ndarray, ts: np.ndarray) -> np.ndarray:
    i0 = np.clip(np.floor(ts).astype(int), 0, len(path) - 1)
    i1 = np.clip(i0 + 1, 0, len(path) - 1)
    a = (ts - i0)[:, None]
    return path[i0] * (1 - a) + path[i1] * a
