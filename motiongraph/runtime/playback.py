"""Playing a walk of the graph: edges to a continuous stream of world poses.

The root is carried across edges by composing planar transforms in float64: a clip edge
keeps its clip's coordinates, and a transition edge moves into the destination clip's
coordinates through its alignment. Transitions are blended on the fly (Kovar's α with
slerp and root lerp, in the aligned frame), so the graph file stores only original frames.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from motiongraph.core import planar, quat
from motiongraph.core.blend import blend_weights
from motiongraph.core.graphschema import CLIP
from motiongraph.core.motion import Motion
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.inertialize import HALFLIFE_S, Inertializer


def edge_poses(
    graph: MotionGraph, edge: int, frames: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Poses along an edge, in the coordinates of the edge's source clip.

    Parameters
    ----------
    graph : MotionGraph
    edge : int
    frames : (P,) int, optional
        Frame offsets along the edge, 0 … length-1 (default: all).

    Returns
    -------
    root : (P, 3) float64, metres
    rotations : (P, J, 4) float64, local (the root's in clip coordinates)
    """
    a = graph.arrays
    n = int(a["edge_length"][edge])
    p = np.arange(n) if frames is None else np.asarray(frames, dtype=np.int64)
    f0 = int(a["edge_frame"][edge])
    root_a = a["frame_root"][f0 + p]
    rot_a = a["frame_rot"][f0 + p].astype(np.float64)
    if a["edge_kind"][edge] == CLIP:
        return np.array(root_a, dtype=np.float64), rot_a
    t = int(a["edge_transition"][edge])
    align = a["trans_align"][t]
    b0 = int(a["trans_dst"][t])
    root_b = planar.apply(align, a["frame_root"][b0 + p])
    rot_b = a["frame_rot"][b0 + p].astype(np.float64)
    rot_b[:, 0] = quat.mul(quat.from_yaw(align[0]), rot_b[:, 0])
    if a["trans_switch"][t]:
        return root_b, rot_b  # a switch plays its destination (the run time decays the jump)
    alpha = blend_weights(n)[p]
    root = alpha[:, None] * root_a + (1 - alpha[:, None]) * root_b
    rot = quat.slerp(rot_a, rot_b, (1 - alpha)[:, None])
    return root, rot


def edge_transfer(graph: MotionGraph, edge: int) -> np.ndarray:
    """(3,) planar transform from the coordinates after ``edge`` to those of the edge."""
    a = graph.arrays
    if a["edge_kind"][edge] == CLIP:
        return np.zeros(3)
    return np.array(a["trans_align"][int(a["edge_transition"][edge])], dtype=np.float64)


def frame_transform(graph: MotionGraph, frame: int) -> np.ndarray:
    """(3,) the local frame (facing, x, z) of a stored frame, in its clip's coordinates."""
    a = graph.arrays
    root = a["frame_root"][frame]
    # planar.from_pose(root[[0, 2]], heading) for one frame, without its array calls
    return np.array([float(a["frame_heading"][frame]), float(root[0]), float(root[2])])


def start_transform(
    graph: MotionGraph, edge: int, position: Sequence[float] = (0.0, 0.0), heading: float = 0.0
) -> np.ndarray:
    """(3,) the clip-to-world transform that puts the start of ``edge`` at ``position``
    (x, z metres) facing ``heading`` (radians)."""
    f0 = int(graph.arrays["edge_frame"][edge])
    world = planar.from_pose(np.asarray(position, dtype=float), np.asarray(heading, dtype=float))
    return planar.compose(world, planar.inverse(frame_transform(graph, f0)))


def default_start_edge(graph: MotionGraph, first: bool = False) -> int:
    """The edge a walk starts on by default: a clip edge of the walking label.

    Parameters
    ----------
    graph : MotionGraph
    first : bool
        The first such edge (the start of the walking data, as path following takes it)
        instead of the middle one (away from clip ends, as the controller takes it).

    Returns
    -------
    int
        An edge index; without walking clip edges, a clip edge of any label; edge 0 in a
        graph with no clip edges.
    """
    a = graph.arrays
    walk = graph.label_index("walk")
    cand = np.flatnonzero((a["edge_kind"] == CLIP) & (a["edge_label"] == (walk or 0)))
    if len(cand) == 0:
        cand = np.flatnonzero(a["edge_kind"] == CLIP)
    if len(cand) == 0:
        return 0
    return int(cand[0] if first else cand[len(cand) // 2])


def to_world(
    transform: np.ndarray, root: np.ndarray, rotations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Apply a clip-to-world planar transform to root positions (P, 3) and rotations (P, J, 4)."""
    root_w = planar.apply(transform, root)
    rot_w = np.array(rotations, dtype=np.float64, copy=True)
    rot_w[..., 0, :] = quat.mul(quat.from_yaw(transform[0]), rot_w[..., 0, :])
    return root_w, rot_w


def play_walk(
    graph: MotionGraph,
    edges: Sequence[int],
    position: Sequence[float] = (0.0, 0.0),
    heading: float = 0.0,
    name: str = "walk",
) -> tuple[Motion, np.ndarray]:
    """The motion of a walk (consecutive edges), starting at ``position`` facing ``heading``.

    A switching transition (``trans_switch``, a takeoff) is inertialized as the controller
    does it (:class:`motiongraph.runtime.inertialize.Inertializer`, ``halflife``
    :data:`motiongraph.runtime.inertialize.HALFLIFE_S`, the controller's default): the pose
    difference at the switch decays.

    Returns
    -------
    motion : Motion
        At the graph's rate; world root positions and rotations.
    frame_edge : (F, 2) int64
        (edge, frame offset) of every output frame.
    """
    a = graph.arrays
    for e0, e1 in itertools.pairwise(edges):
        if a["edge_dst"][e0] != a["edge_src"][e1]:
            raise ValueError(f"edges {e0} and {e1} are not consecutive")
    world = start_transform(graph, int(edges[0]), position, heading)
    roots, rots, tags = [], [], []
    inertia = Inertializer(HALFLIFE_S)
    dt = 1.0 / graph.fps
    switch = switch_edges(graph)
    for e in edges:
        root, rot = edge_poses(graph, int(e))
        rw, qw = to_world(world, root, rot)
        if roots and switch[e]:
            inertia.transition(roots[-1][-1], rots[-1][-1], None, None, rw[0], qw[0], None, None)
        if inertia.active:
            for i in range(len(rw)):
                rw[i], qw[i] = inertia.apply(rw[i], qw[i], dt)
        roots.append(rw)
        rots.append(qw)
        tags.append(np.stack([np.full(len(root), e), np.arange(len(root))], axis=1))
        world = planar.compose(world, edge_transfer(graph, int(e)))
    motion = Motion(
        skeleton=graph.skeleton,
        root_positions=np.concatenate(roots),
        rotations=quat.normalize(np.concatenate(rots)),
        fps=graph.fps,
        name=name,
    )
    return motion, np.concatenate(tags).astype(np.int64)


def switch_edges(graph: MotionGraph) -> np.ndarray:
    """(E,) bool, read-only: the switching transitions (``trans_switch``, takeoffs), which
    play their destination's frames at once; kept with the graph."""

    def compute(g: MotionGraph) -> np.ndarray:
        a = g.arrays
        moved = np.asarray(a["edge_kind"]) != CLIP
        out = np.zeros(len(moved), dtype=bool)
        out[moved] = np.asarray(a["trans_switch"])[np.asarray(a["edge_transition"])[moved]]
        out.flags.writeable = False
        return out

    return graph.derived("playback.switch_edges", compute)


def random_walk(
    graph: MotionGraph, seconds: float, seed: int = 0, start_node: int | None = None
) -> list[int]:
    """A seeded random walk lasting at least ``seconds``; every node has an exit."""
    rng = np.random.default_rng(seed)
    a = graph.arrays
    node = int(rng.integers(graph.num_nodes)) if start_node is None else int(start_node)
    edges: list[int] = []
    total = 0.0
    while total < seconds:
        out = graph.out_edges(node)
        if len(out) == 0:
            raise ValueError(f"node {node} has no exit: the graph was not pruned")
        e = int(out[rng.integers(len(out))])
        edges.append(e)
        total += float(a["edge_duration"][e])
        node = int(a["edge_dst"][e])
    return edges


class EdgeSegment(NamedTuple):
    """An edge's frames in its source clip's coordinates (see :func:`edge_segment`)."""

    root: np.ndarray  # (n, 3) metres
    rot: np.ndarray  # (n, J, 4) local rotations, on one hemisphere frame to frame
    heading: np.ndarray  # (n,) facing, radians, unwrapped
    contacts: np.ndarray  # (n+1, 2) planted feet, the last at the arrival node's frame
    node_frame: int  # the arrival node's frame (the frame after the edge)


def edge_segment(graph: MotionGraph, edge: int, switch: bool = False) -> EdgeSegment:
    """An edge's poses, facings and foot contacts in its source clip's coordinates.

    A transition blends its source and destination frames (Kovar's crossfade) and its
    contacts switch to the destination's halfway through the blend. With ``switch`` a
    transition plays its aligned destination frames at once instead (for
    inertialization, which hides the switch); a switching transition (``trans_switch``, a
    takeoff) always does, with the destination's facings and contacts.
    """
    a = graph.arrays
    n = int(a["edge_length"][edge])
    f0 = int(a["edge_frame"][edge])
    clip = a["edge_kind"][edge] == CLIP
    if switch and not clip:
        t = int(a["edge_transition"][edge])
        align = a["trans_align"][t]
        b0 = int(a["trans_dst"][t])
        root = planar.apply(align, a["frame_root"][b0 : b0 + n])
        rot = a["frame_rot"][b0 : b0 + n].astype(np.float64)
        rot[:, 0] = quat.mul(quat.from_yaw(align[0]), rot[:, 0])
    else:
        root, rot = edge_poses(graph, edge)
    node_frame = int(a["node_frame"][int(a["edge_dst"][edge])])
    if clip:
        heading = a["frame_heading"][f0 : f0 + n]
        contacts = np.array(a["frame_contact"][f0 : f0 + n])
    else:
        t = int(a["edge_transition"][edge])
        b0 = int(a["trans_dst"][t])
        ha = a["frame_heading"][f0 : f0 + n]
        hb = a["frame_heading"][b0 : b0 + n] + a["trans_align"][t][0]
        w = np.zeros(n) if a["trans_switch"][t] else blend_weights(n)
        heading = ha + (1 - w) * planar.wrap(hb - ha)
        ca = np.array(a["frame_contact"][f0 : f0 + n])
        cb = np.array(a["frame_contact"][b0 : b0 + n])
        contacts = np.where(w[:, None] >= 0.5, ca, cb)
    contacts = np.concatenate([contacts, np.array(a["frame_contact"][node_frame])[None]])
    return EdgeSegment(root, quat.unroll(rot, axis=0), np.unwrap(heading), contacts, node_frame)


@dataclass(eq=False)
class PlacedEdge:
    """An edge's frames placed in the world, and the frame that follows it.

    Equality is identity: a walk that comes back to an edge places it anew.

    Attributes
    ----------
    edge : int
    world : (3,) float64
        The edge's clip-to-world planar transform.
    roots : (n+1, 3) float64
        World root positions, metres; the last is the first frame of whatever follows (the
        arrival node's frame, in the coordinates after the edge).
    rots : (n+1, J, 4) float64
        Local rotations, the root's in the world; on one hemisphere frame to frame.
    headings : (n+1,) float64
        World facing, radians, unwrapped along the edge.
    contacts : (n+1, 2) bool
        Planted feet (left, right).
    """

    edge: int
    world: np.ndarray
    roots: np.ndarray
    rots: np.ndarray
    headings: np.ndarray
    contacts: np.ndarray


def place_edge(graph: MotionGraph, edge: int, world: np.ndarray, local: EdgeSegment
               ) -> PlacedEdge:
    """Put ``local`` (:func:`edge_segment` of ``edge``) into the world by ``world``.

    Parameters
    ----------
    graph : MotionGraph
    edge : int
    world : (3,) float64
        Clip-to-world planar transform of the edge (see :func:`start_transform`).
    local : EdgeSegment
    """
    a = graph.arrays
    root, rot, local_h, contacts, node_frame = local
    n = len(root)
    after = planar.compose(world, edge_transfer(graph, edge))
    root_n = a["frame_root"][node_frame][None].astype(np.float64)
    rot_n = a["frame_rot"][node_frame][None].astype(np.float64)
    root_w = np.concatenate([planar.apply(world, root), planar.apply(after, root_n)])
    rots = np.concatenate([rot, rot_n])
    yaw = np.concatenate([np.full(n, world[0]), [after[0]]])
    # a constant yaw keeps the clip's frames on one hemisphere; only the last may flip
    rots[:, 0] = quat.mul(quat.from_yaw(yaw), rots[:, 0])
    flip = np.sum(rots[n] * rots[n - 1], axis=-1) < 0.0
    rots[n][flip] *= -1.0
    heads = np.empty(n + 1)
    heads[:n] = local_h + world[0]
    last = a["frame_heading"][node_frame] + after[0]
    heads[n] = heads[n - 1] + planar.wrap(last - heads[n - 1])
    return PlacedEdge(edge, world, root_w, rots, heads, contacts)
