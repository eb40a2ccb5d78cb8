"""The posing stage: the playhead's frame to the pose shown, through the heading assist,
inertialization and foot locking."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from motiongraph.core import planar, quat
from motiongraph.core.graphschema import CLIP
from motiongraph.runtime.assist import (
    AssistParams,
    apply_to_pose,
    assist_on_edge,
    turn_about_planted,
)
from motiongraph.runtime.control.params import ControllerParams
from motiongraph.runtime.control.playhead import Playhead
from motiongraph.runtime.footlock import FootLocker, fk_pose
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.inertialize import Inertializer
from motiongraph.runtime.playback import PlacedEdge, switch_edges


@dataclass
class Pose:
    """The character this tick.

    Attributes
    ----------
    root : (3,) float64, metres (world)
    rotations : (J, 4) float64, local; the root's is in the world
    positions : (J, 3) float64, world joint positions, metres
    heading : float, radians
    contacts : (2,) bool, planted feet (left, right)
    """

    root: np.ndarray
    rotations: np.ndarray
    positions: np.ndarray
    heading: float
    contacts: np.ndarray | None = None


#: A foot in the air when a takeoff switch starts plants no sooner than this into it, seconds
#: (the switch's pose difference has fallen to about a third by then).
SWING_S = 0.15
#: A planted foot's lock holds up to this far from the animation's foot during a takeoff
#: switch, metres (``FootLocker.unlock_radius`` is 0.2 m otherwise).
SWITCH_UNLOCK_M = 0.45


class Posing:
    """Turns the playhead's frame into the pose shown.

    Parameters
    ----------
    graph : MotionGraph
    params : ControllerParams
        Uses ``blend``, ``inertia_halflife_s``, ``foot_lock`` and the heading assist's
        ``heading_assist_deg_s``, ``heading_assist_halflife_s``, ``assist_full_speed_m_s``.
    """

    def __init__(self, graph: MotionGraph, params: ControllerParams) -> None:
        self.graph = graph
        self._a = graph.arrays
        self._fps = graph.fps
        self._jump = graph.label_index("jump")
        chains = np.asarray(self._a["leg_chains"], dtype=np.int64)
        self._toes = chains[:, 3]
        self.assist_params = AssistParams(
            params.heading_assist_deg_s, params.heading_assist_halflife_s,
            params.assist_full_speed_m_s,
        )
        #: the inertializer: of every transition with ``blend="inertialize"``, else of the
        #: switching ones (``trans_switch``, a takeoff) alone
        self.inertia = Inertializer(params.inertia_halflife_s)
        self._switch_all = params.blend == "inertialize"
        # all-zero leg chains: a skeleton without legs (toy graphs), no feet to lock
        has_legs = bool(np.any(chains))
        self.locker = (FootLocker(graph.skeleton, chains) if params.foot_lock and has_legs
                       else None)
        #: (E,) the switching transitions (takeoffs)
        self._switch_edge = switch_edges(graph)
        self._swinging: np.ndarray | None = None

    def switch(self, segment: PlacedEdge, shown: Pose) -> None:
        """A segment starts: a transition edge that switches (every one with
        inertialization, a takeoff always) switches from the pose ``shown`` to its first
        frame and the offset decays from there."""
        e = segment.edge
        #: feet in the air when a takeoff switch started: they land before they plant
        self._swinging = (~np.asarray(shown.contacts, dtype=bool) if self._switch_edge[e]
                          else None)
        if self._switch_edge[e] or (self._switch_all and self._a["edge_kind"][e] != CLIP):
            self.inertia.transition(
                shown.root, shown.rotations, None, None,
                segment.roots[0], segment.rots[0], None, None,
            )

    def assist(self, playhead: Playhead, wanted: float | None, shown: Pose, dt: float) -> None:
        """Turn toward ``wanted`` (radians; None: not steering), on top of the graph, about
        the planted foot of the pose ``shown``; the turn accumulates in ``playhead.adjust``.

        The heading closes its error to ``wanted`` as an exact damper with half-life
        ``heading_assist_halflife_s``; the assist supplies what the motion's own turn lacks
        (or holds back an overshooting turn), capped at ``heading_assist_deg_s`` scaled by
        the motion's ground speed up to ``assist_full_speed_m_s``. It never acts during a
        jump."""
        if self.assist_params.rate_deg_s <= 0 or wanted is None:
            return
        seg = playhead.segment
        if self._jump is not None and self._a["edge_label"][seg.edge] == self._jump:
            return
        i0, u = playhead.frame_point()
        step = assist_on_edge(wanted, seg.headings, seg.roots, i0, u,
                              float(playhead.adjust[0]), self._fps, dt, self.assist_params)
        if step != 0.0:
            playhead.adjust = turn_about_planted(playhead.adjust, step, shown.positions,
                                                 self._toes, shown.contacts, shown.root)

    def pose(self, playhead: Playhead, dt: float) -> Pose:
        """The pose at the playhead, ``dt`` seconds after the previous one (the decay and
        the foot lock advance by it)."""
        seg = playhead.segment
        i0, u = playhead.frame_point()
        # the lerps in floats: the same operations as on the (3,) rows, fewer NumPy calls
        r0, r1 = seg.roots[i0 : i0 + 2].tolist()
        root = np.array([r0[k] * (1 - u) + r1[k] * u for k in range(3)])
        rot = quat.slerp(seg.rots[i0], seg.rots[i0 + 1], u)
        h0, h1 = seg.headings[i0 : i0 + 2].tolist()
        heading = h0 * (1 - u) + h1 * u
        adj = playhead.adjust
        if adj.any():
            rot = rot.copy()
            root, rot[0] = apply_to_pose(adj, root, rot[0])
            heading += float(adj[0])
        heading = float(planar.wrap(heading))
        if self.inertia.active:
            root, rot = self.inertia.apply(root, rot, dt)
        contacts = seg.contacts[i0] if u < 0.5 else seg.contacts[i0 + 1]
        if (self._swinging is not None and self._switch_edge[seg.edge]
                and playhead.edge_time < SWING_S):
            # a foot that was in the air at the switch plants only once the pose difference
            # has mostly decayed, where the crouch puts it, rather than where it was
            contacts = contacts & ~self._swinging
        if self.locker is not None:
            # through a takeoff switch a planted foot stays where it was while the body
            # crouches over it, though the crouch's own foot is further off than a walk's
            radius = SWITCH_UNLOCK_M if self._switch_edge[seg.edge] else None
            rot, positions = self.locker.apply(root, rot, contacts, dt, radius)
        else:
            positions = fk_pose(self.graph.skeleton, root, rot)[0]
        return Pose(root, rot, positions, heading, contacts.copy())
