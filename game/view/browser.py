"""A motion graph's clips and transitions, each as a :class:`~game.view.show.Show`.

A graph clip is shown with its nodes and the sources of the transitions leaving it marked on
the slider; a transition is played with context: source frames before its blend, the blend
itself (the edge's poses as playback computes them), then the aligned destination, beside (or
overlaid with) the unblended source and destination.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from game.render.figure import bone_radii
from game.view.show import GHOST_RADIUS, Show, Track, placement, row_offsets, track_colour
from game.view.sources import UsageError
from motiongraph.core import planar, quat
from motiongraph.core.errors import MotionGraphError
from motiongraph.core.fk import forward_kinematics
from motiongraph.core.graphschema import CLIP
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.playback import edge_poses, to_world

#: Seconds of the source clip shown before a transition's blend, and of the destination after.
CONTEXT_S = 1.0


@dataclass(frozen=True, eq=False)
class TransitionPlay:
    """A transition played with context, in the source clip's coordinates.

    Attributes
    ----------
    edge : int
        The transition edge.
    root : (P, 3) float64, metres
    rotations : (P, J, 4) float64, local (the root's in source-clip coordinates)
    phase : (P,) int8
        -1 for source frames before the blend, 0 for the blended window (exactly
        :func:`motiongraph.runtime.playback.edge_poses` of the edge), 1 for destination
        frames after.
    source_frames, dest_frames : (P,) int64
        Stored frames the unblended source and the (aligned) destination show alongside,
        timed so that both pass through the blend window together with the transition.
    align : (3,) float64
        The transition's planar alignment of destination onto source coordinates.
    """

    edge: int
    root: np.ndarray
    rotations: np.ndarray
    phase: np.ndarray
    source_frames: np.ndarray
    dest_frames: np.ndarray
    align: np.ndarray


def clip_frames(graph: MotionGraph, clip: int) -> np.ndarray:
    """(F,) stored frames of clip ``clip`` in playing order (the graph keeps them sorted)."""
    return np.flatnonzero(np.asarray(graph.arrays["frame_clip"]) == clip)


def transition_play(graph: MotionGraph, edge: int, before: int, after: int) -> TransitionPlay:
    """The frames of a transition edge with up to ``before`` source frames ahead of the blend
    and up to ``after`` destination frames behind it (fewer where a clip ends).

    Raises
    ------
    MotionGraphError
        ``edge`` is not a transition edge of the graph.
    """
    a = graph.arrays
    if not 0 <= edge < graph.num_edges or a["edge_kind"][edge] == CLIP:
        raise MotionGraphError(f"edge {edge} is not a transition of {graph.path or 'the graph'}")
    f0 = int(a["edge_frame"][edge])
    k = int(a["edge_length"][edge])
    t = int(a["edge_transition"][edge])
    b0 = int(a["trans_dst"][t])
    align = np.array(a["trans_align"][t], dtype=np.float64)
    frame_clip = a["frame_clip"]
    src = clip_frames(graph, int(frame_clip[f0]))
    dst = clip_frames(graph, int(frame_clip[b0]))
    i0 = int(np.searchsorted(src, f0))
    nb = min(before, i0)
    pre = src[i0 - nb : i0]
    j1 = int(np.searchsorted(dst, b0 + k))  # playback continues at B_{j+1} = b0 + k
    post = dst[j1 : j1 + after]
    blend_root, blend_rot = edge_poses(graph, edge)
    post_root, post_rot = to_world(align, a["frame_root"][post],
                                   a["frame_rot"][post].astype(np.float64))
    root = np.concatenate([np.asarray(a["frame_root"][pre], dtype=np.float64), blend_root,
                           post_root])
    rot = np.concatenate([a["frame_rot"][pre].astype(np.float64), blend_rot, post_rot])
    phase = np.concatenate([np.full(nb, -1), np.zeros(k), np.ones(len(post))]).astype(np.int8)
    steps = np.arange(len(phase)) - nb  # 0 at the blend's first frame
    j0 = int(np.searchsorted(dst, b0))
    return TransitionPlay(
        edge=int(edge), root=root, rotations=quat.normalize(rot), phase=phase,
        source_frames=src[np.clip(i0 + steps, 0, len(src) - 1)],
        dest_frames=dst[np.clip(j0 + steps, 0, len(dst) - 1)], align=align)


class GraphBrowser:
    """A graph's clips and transitions as :class:`Show` objects.

    Parameters
    ----------
    graph : MotionGraph

    Attributes
    ----------
    clips : list of (int, ndarray)
        (clip index in the graph's metadata, its stored frames), for the clips that kept
        frames, in the graph's order.
    """

    def __init__(self, graph: MotionGraph) -> None:
        self.graph = graph
        a = graph.arrays
        self.radii = bone_radii(graph.skeleton)
        self.parents = np.asarray(graph.skeleton.parents)
        self.clips = [(c, clip_frames(graph, c)) for c in range(len(graph.meta["clips"]))]
        self.clips = [(c, idx) for c, idx in self.clips if idx.size]
        trans = np.flatnonzero(np.asarray(a["edge_kind"]) != CLIP)
        self._trans = trans
        self._trans_clip = np.asarray(a["frame_clip"])[np.asarray(a["edge_frame"])[trans]]

    def name(self, i: int) -> str:
        """Name of listed clip ``i``."""
        return str(self.graph.meta["clips"][self.clips[i][0]]["name"])

    def label(self, i: int) -> str:
        """Label (walk, run, …) of listed clip ``i``."""
        return str(self.graph.meta["clips"][self.clips[i][0]]["label"])

    def index_of(self, text: str) -> int:
        """Listed clip by name or by its 1-based number on the HUD.

        Raises
        ------
        UsageError
            No such clip.
        """
        names = [self.name(i) for i in range(len(self.clips))]
        if text in names:
            return names.index(text)
        if text.isdigit() and 1 <= int(text) <= len(names):
            return int(text) - 1
        raise UsageError(f"--clip {text}: expected a clip name such as {names[0]} or a "
                         f"number 1 to {len(names)}")

    def clip_of_edge(self, edge: int) -> int:
        """Listed clip a transition edge leaves."""
        c = int(self.graph.arrays["frame_clip"][int(self.graph.arrays["edge_frame"][edge])])
        return [ci for ci, _ in self.clips].index(c)

    def transitions_from(self, i: int) -> np.ndarray:
        """Transition edges leaving listed clip ``i``, by source frame, then cost."""
        a = self.graph.arrays
        edges = self._trans[self._trans_clip == self.clips[i][0]]
        order = np.lexsort((a["edge_cost"][edges], a["edge_frame"][edges]))
        return edges[order]

    def clip_show(self, i: int) -> Show:
        """One clip, with its nodes as ticks and its transitions' sources as marks."""
        a = self.graph.arrays
        idx = self.clips[i][1]
        pos, _ = forward_kinematics(skeleton=self.graph.skeleton,
                                    root_positions=np.asarray(a["frame_root"][idx], np.float64),
                                    rotations=a["frame_rot"][idx].astype(np.float64))
        t = placement(pos[0, 0], float(a["frame_heading"][idx[0]]), (0.0, 0.0))
        track = Track(self.name(i), planar.apply(t, pos), self.parents, self.graph.fps,
                      track_colour(0, False), self.radii, t,
                      source_frames=np.asarray(a["frame_source"][idx]))
        nodes = np.asarray(a["node_frame"])
        ticks = np.searchsorted(idx, nodes[np.isin(nodes, idx)])
        marks = np.searchsorted(idx, a["edge_frame"][self.transitions_from(i)])
        return Show("clip", (track,), self.graph.fps, len(idx), ticks, np.unique(marks))

    def transition_show(self, edge: int, overlay: bool = False,
                        context: float = CONTEXT_S) -> Show:
        """A transition played with its blend (track 0), beside the unblended source
        (track 1) and the aligned destination (track 2), or overlaid with them as ghosts."""
        g = self.graph
        a = g.arrays
        n = max(0, round(context * g.fps))
        play = transition_play(g, edge, n, n)
        sk = g.skeleton

        def fk(root: np.ndarray, rot: np.ndarray) -> np.ndarray:
            return forward_kinematics(skeleton=sk, root_positions=root, rotations=rot)[0]

        main = fk(play.root, play.rotations)
        src_pos = fk(np.asarray(a["frame_root"][play.source_frames], np.float64),
                     a["frame_rot"][play.source_frames].astype(np.float64))
        dst_root, dst_rot = to_world(play.align, a["frame_root"][play.dest_frames],
                                     a["frame_rot"][play.dest_frames].astype(np.float64))
        dst_pos = fk(dst_root, dst_rot)
        first = play.source_frames[0]
        heading = float(a["frame_heading"][first])
        # source on the left of the screen, destination on the right (see VIEW_YAW)
        offsets = row_offsets(3, overlay)[[1, 0, 2]]
        names = [g.clip_of_frame(int(play.source_frames[0]))[0],
                 g.clip_of_frame(int(play.dest_frames[-1]))[0]]
        tracks = []
        for k, (pos, name, role, frames) in enumerate((
                (main, f"{names[0]} -> {names[1]}", "transition", None),
                (src_pos, names[0], "source", play.source_frames),
                (dst_pos, names[1], "destination", play.dest_frames))):
            t = placement(main[0, 0], heading, offsets[k])
            tracks.append(Track(
                name, planar.apply(t, pos), self.parents, g.fps,
                track_colour(k, overlay and k > 0),
                self.radii * (GHOST_RADIUS if overlay and k > 0 else 1.0), t,
                blend=(play.phase == 0) if k == 0 else None,
                source_frames=None if frames is None else np.asarray(a["frame_source"][frames]),
                role=role, ghost=overlay and k > 0))
        blend = np.flatnonzero(play.phase == 0)
        return Show("transition", tuple(tracks), g.fps, len(play.phase),
                    spans=((int(blend[0]), int(blend[-1])),))
