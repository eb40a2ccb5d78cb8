"""The runtime controller: commands in, poses out, at a fixed simulation step.

``Controller.step(dt, command)`` runs a pipeline of stages (:mod:`motiongraph.runtime.control`):
the intent reads the command and smooths the wanted velocity, the mode changes with it,
navigation decides or plans the edges to queue, the playhead advances across edges (arrival
and jumps change the mode), posing turns by the heading assist and poses out (with
inertialization and foot locking), telemetry measures the speed, and the playhead prepares
the next queued edges. It imports no pygame and no OpenGL; the window only draws what it
returns.

User-visible conventions: metres, Y up, floor y = 0; heading in degrees for users, 0
facing +Z and 90 facing +X; times in seconds. Arrow keys are relative to the camera:
Up walks away from the camera, Left goes screen-left.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from motiongraph.runtime import planner, search
from motiongraph.runtime.control.actions import action_routes, offered_actions
from motiongraph.runtime.control.intent import ACTION_KEYS, KEYS, Command, Intent
from motiongraph.runtime.control.mode import Mode, ModeStage
from motiongraph.runtime.control.navigate import Navigator
from motiongraph.runtime.control.params import ControllerParams
from motiongraph.runtime.control.planning import PlanScheduler
from motiongraph.runtime.control.playhead import Playhead, SegmentCache, Tick
from motiongraph.runtime.control.posing import Pose, Posing
from motiongraph.runtime.control.takeoff import TakeoffHurry
from motiongraph.runtime.control.telemetry import Telemetry
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.idle import idle_routes
from motiongraph.runtime.obstacles import assist_allowed
from motiongraph.runtime.playback import PlacedEdge, default_start_edge, start_transform
from motiongraph.scene.floormap import FloorMap

__all__ = ["ACTION_KEYS", "KEYS", "Command", "Controller", "ControllerParams", "Mode", "Pose"]


class Controller:
    """Walks a baked motion graph in response to commands.

    Parameters
    ----------
    graph : MotionGraph
    params : ControllerParams, optional
    position : (x, z)
        Start, metres.
    heading_deg : float
        Start heading, degrees.
    start_edge : int, optional
        Default: :func:`motiongraph.runtime.playback.default_start_edge`.
    clock : callable() -> float
        Wall clock for search budgets, seconds (inject a fake one for deterministic tests;
        the budgets use max expansions too, so results do not depend on machine speed).
    scene : FloorMap, optional
        The room the character walks in (None: the endless floor). Steering, click-to-go
        and the routes keep the body radius (``scene.radius``) from its obstacles, and a
        click on an obstacle or out of reach says so in :attr:`messages`.
    prepare : bool
        Build the search and planner tables now (:meth:`prepare`); False for a controller
        made only to read its settings.

    Attributes
    ----------
    intent, mode, navigator, scheduler, playhead, posing, telemetry
        The stages, in pipeline order.
    pose : Pose
        The pose of the last step (at construction: the start pose).
    """

    def __init__(
        self,
        graph: MotionGraph,
        params: ControllerParams | None = None,
        position: tuple[float, float] = (0.0, 0.0),
        heading_deg: float = 0.0,
        start_edge: int | None = None,
        clock: Callable[[], float] = time.perf_counter,
        scene: FloorMap | None = None,
        prepare: bool = True,
    ) -> None:
        self.graph = graph
        #: The room (None: the endless floor).
        self.scene = scene
        self.params = p = params or ControllerParams()
        self.clock = clock
        self._jump = graph.label_index("jump")
        self._run = graph.label_index("run")
        if start_edge is None:
            start_edge = default_start_edge(graph)
        self.tick = Tick()
        world = start_transform(graph, start_edge, position, math.radians(heading_deg))
        cache = SegmentCache(graph, p.segment_cache_edges, switch=p.blend == "inertialize")
        self.playhead = Playhead(graph, start_edge, world, cache, self.tick)
        self.telemetry = Telemetry(graph, self.playhead.segment.roots[0], p.speed_smoothing_s)
        #: the actions of the keys "1", "2", … (label names)
        self.key_actions = offered_actions(graph, p.action_min_s)[: len(ACTION_KEYS)]
        self.intent = Intent(math.radians(heading_deg), p.input_halflife_s, p.settle_s,
                             has_jump=self._jump is not None, has_run=self._run is not None,
                             num_actions=len(self.key_actions))
        #: the standing loop and the routes into it (None: the graph cannot stand still)
        idle = idle_routes(graph, graph.labels)
        routes = action_routes(graph)
        self.scheduler = PlanScheduler(graph, p, self.playhead, idle, self.telemetry, clock,
                                       scene=scene)
        self.mode = ModeStage(self.playhead, self.scheduler, idle, routes, self.telemetry,
                              p.stop_on_release, p.arrive_radius_m,
                              tuple(graph.label_index(n) for n in self.key_actions),
                              scene=scene)
        self.navigator = Navigator(graph, p, self.playhead, self.scheduler, self.mode,
                                   self.intent, self.telemetry, routes, clock, scene=scene)
        self.posing = Posing(graph, p)
        self.takeoff = TakeoffHurry(graph, p.takeoff_hurry)
        self.pose: Pose = self.posing.pose(self.playhead, self.tick.dt)
        if prepare:
            self.prepare()

    def prepare(self) -> None:
        """Build now the tables the steering search (walking and running) and the planner
        derive from the graph, rather than inside the tick of the first steer or click: a
        few seconds on a graph of 90,000 edges, nothing after the first controller on a
        graph (they are kept with it)."""
        for running in (False, True) if self._run is not None else (False,):
            search.prepare(self.graph, self.navigator._weights(running=running))
        planner.prepare(self.graph, self.scheduler._weights)

    # -- the pipeline ----------------------------------------------------------------------
    def step(self, dt: float, command: Command) -> Pose:
        """Advance the simulation by ``dt`` seconds under ``command``; return the pose."""
        tick = self.tick
        self.telemetry.search_ms = 0.0
        tick.dt = dt
        segment = self.playhead.segment
        reading, notes = self.intent.read(command, tick.now)
        self.telemetry.messages.extend(notes)
        self.mode.on_input(reading, tick.now)
        if reading.click is not None and not self.mode.click_refused:
            self.intent.take_click()
        self.intent.smooth(dt)
        self.navigator.decide()
        rate = self.takeoff.step(segment.edge, self.playhead.edge_time,
                                 self.mode.jump is not None, dt)
        self.playhead.advance(dt * rate, self.navigator.next_edge, self._edge_started)
        self.mode.check_arrival(self.pose, self.intent, tick.now)
        self.mode.announce_standing(tick.now)
        self.posing.assist(self.playhead, self._assist_goal(), self.pose, dt)
        self.pose = self.posing.pose(self.playhead, dt)
        self.telemetry.update_speed(self.pose.root, dt)
        if self.playhead.segment is segment:
            # not on a tick that started an edge: those place one
            self.playhead.prefetch(self.params.prefetch_edges)
        tick.now += dt
        return self.pose

    def _edge_started(self, segment: PlacedEdge) -> None:
        self.posing.switch(segment, self.pose)
        self.mode.on_edge_started(segment, self.intent.steering, self.tick.now)

    def _assist_goal(self) -> float | None:
        """The heading the assist turns toward: the held one itself while steering (the
        assist has its own half-life, and chasing the spring-smoothed heading would hold
        back a quick graph turn); while going to a point with no plan that reaches it yet
        (seeking), the bearing of the point (in a room: see
        :meth:`~motiongraph.runtime.control.planning.PlanScheduler.seek_assist`); else None
        (a complete plan is played as the graph made it)."""
        if self.wanted_heading() is not None:
            if not assist_allowed(self.scene, self.telemetry.speed):
                return None  # (running in a room: see obstacles.assist_allowed)
            return self.intent.hold_heading
        goal = self.mode.goal
        if goal is not None and not self.scheduler.complete:
            root = self.pose.root
            return self.scheduler.seek_assist(root, goal.point, self.telemetry.speed)
        return None

    # -- public API ------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time, seconds."""
        return self.tick.now

    @property
    def actions(self) -> list[str]:
        """Actions this graph supports (labels it has, as commands): walk, run (Shift) and
        jump (Space) when it has them, then :attr:`key_actions` (keys "1", "2", …)."""
        out = ["walk"]
        if self._run is not None:
            out.append("run")
        if self._jump is not None:
            out.append("jump")
        return out + list(self.key_actions)

    @property
    def target(self) -> tuple[float, float] | None:
        """The current floor target (x, z), or None."""
        return None if self.mode.goal is None else self.mode.goal.point

    @property
    def standing(self) -> bool:
        """True while the character stands (idles in the graph's standing loop)."""
        return self.mode.standing

    @property
    def events(self) -> list[tuple[float, str]]:
        """(time s, name) of "target", "arrived", "standing", "jump" and "action" (an action
        key's action began), in order."""
        return self.telemetry.events

    @property
    def messages(self) -> list[str]:
        """Notes for the player; the caller shows and clears them."""
        return self.telemetry.messages

    @property
    def search_ms(self) -> float:
        """Wall-clock ms of search and planning in the last step."""
        return self.telemetry.search_ms

    @property
    def last_plan_ms(self) -> float:
        """Wall-clock ms of the last click's A* (both searches, over all its slices)."""
        return self.telemetry.last_plan_ms

    def wanted_heading(self) -> float | None:
        """Wanted heading (radians) while steering, else None (going to a target, jumping,
        stopping or standing)."""
        return self.navigator.wanted_heading()

    def planned_path(self) -> np.ndarray | None:
        """(P, 3) world floor points of the queued walk (for drawing), or None."""
        return self.playhead.planned_path(self.params.planned_path_edges)

    def log_record(self) -> dict:
        """This tick's log entry (JSON-serialisable)."""
        return self.telemetry.record(
            self.tick.now, self.pose.root, self.pose.heading, self.wanted_heading(),
            self.target, self.standing, self.playhead.segment.edge,
            self.playhead.frame_index(),
        )
