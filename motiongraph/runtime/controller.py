"""The runtime controller: commands in, poses out, at a fixed simulation step.

``Controller.step(dt, command)`` is an ordered pipeline of named steps (STYLE §11):
read the command, smooth the wanted velocity, decide or plan, advance the playhead, turn
by the heading assist, pose out (with foot locking), then prepare the next queued edges.
It imports no pygame and no OpenGL; the window only draws what it returns.

User-visible conventions: metres, Y up, floor y = 0; heading in degrees for users, 0
facing +Z and 90 facing +X; times in seconds. Arrow keys are relative to the camera:
Up walks away from the camera, Left goes screen-left.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any

import numpy as np

from motiongraph.core import planar, quat
from motiongraph.core.graphschema import CLIP
from motiongraph.core.spring import critical_spring
from motiongraph.runtime.assist import AssistParams, apply_to_pose, assist_step, pivot, rotate_about
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.playback import (
    EdgeSegment,
    edge_segment,
    edge_transfer,
    frame_transform,
    start_transform,
)
from motiongraph.runtime.routes import quickest_routes

log = logging.getLogger(__name__)

KEYS = ("up", "down", "left", "right", "shift", "space")


@dataclass(frozen=True)
class ControllerParams:
    """Controller settings.

    Attributes
    ----------
    replan_interval_s : float
        Steering searches again this often (Kovar commits the first part of a walk).
    input_halflife_s : float
        Half-life of the spring that smooths the wanted velocity.
    arrive_radius_m : float
        Click-to-go succeeds when the root is this close to the target.
    search_budget_s, plan_budget_s : float
        Time budgets of one steering search and of one A* plan.
    refine_budget_s : float
        Budget of the A* that refines a plan once a second while walking it.
    horizon_s : float
        Steering looks this far ahead (Kovar: 1 to 2 s). On the bundled graph 1 s turns
        faster than 1.5 s: a longer ray rewards gradual veers.
    transition_weight : float
        Weight of a transition's cost (metres RMS) against path error.
    foot_lock : bool
        Lock planted feet and solve two-bone IK on the legs, so that blends do not slide.
    blend : {"crossfade", "inertialize"}
        Kovar's crossfade over the transition window, or an instant switch whose pose
        offset decays with a critically damped spring (inertialization).
    heading_assist_deg_s : float
        While steering, turn the character toward the wanted heading by at most this
        rate on top of what the graph's motion turns (0: the pure motion graph). This is
        the "adjustment" of game motion-matching controllers: the graph only changes
        heading at choice points and as fast as its turning clips, so an assist of about
        a step's worth of turn per second makes the response quick. The turn pivots about
        the planted foot, so it does not slide, and fades out below
        ``assist_full_speed_m_s`` so a standing character never spins on the spot.
    heading_assist_halflife_s : float
        Half-life with which the assist closes the heading error (below its rate cap).
    assist_full_speed_m_s : float
        Ground speed from which the assist has its full rate; slower, it scales down.
    stop_on_release : bool
        When the arrow keys are let go, stop and stand (where the graph has a standing
        loop) instead of walking on in the current heading.
    stand_delay_s : float
        Click-to-go plans to end standing at the target (where the graph has a standing
        loop) when that arrives at most this much later than the quickest walk through
        the target; otherwise it walks through, stops beyond, and tries again to stand
        at the target as it gets nearer (0: always the quickest walk).
    plan_slice_s : float
        Planning time per tick of the refinements: each runs a slice a tick, from the end
        of the next edges, while the character walks on (a plan still unfinished when it
        is needed is finished then). A click's own A* starts where the edge playing ends
        and spreads ``plan_budget_s`` over the ticks left on it (at least a slice a
        tick): planning it from a few edges ahead instead made arrivals up to 0.8 s later.
    """

    replan_interval_s: float = 0.1
    input_halflife_s: float = 0.15
    arrive_radius_m: float = 0.5
    search_budget_s: float = 0.004
    plan_budget_s: float = 0.045
    refine_budget_s: float = 0.012
    horizon_s: float = 1.0
    transition_weight: float = 0.1
    max_expansions: int = 200_000
    plan_expansions: int = 1_000_000
    heading_weight: float = 0.0
    foot_lock: bool = True
    blend: str = "crossfade"
    inertia_halflife_s: float = 0.1
    heading_assist_deg_s: float = 90.0
    heading_assist_halflife_s: float = 0.2
    assist_full_speed_m_s: float = 0.8
    stop_on_release: bool = False
    stand_delay_s: float = 1.0
    plan_slice_s: float = 0.008


@dataclass
class Command:
    """What the player wants this tick.

    Attributes
    ----------
    keys : frozenset of str
        Held keys among :data:`KEYS`.
    click : (x, z) or None
        A new floor target (metres), this tick only.
    camera_heading : float
        Camera yaw, radians (the floor direction the camera looks along).
    """

    keys: frozenset[str] = frozenset()
    click: tuple[float, float] | None = None
    camera_heading: float = 0.0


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


@dataclass
class _Segment:
    """World poses of one edge being played, cached when it starts."""

    edge: int
    world: np.ndarray  # (3,) clip-to-world transform of the edge
    roots: np.ndarray  # (n+1, 3) world, including the next edge's first frame
    rots: np.ndarray  # (n+1, J, 4)
    headings: np.ndarray  # (n+1,)
    contacts: np.ndarray  # (n+1, 2) planted feet


class _SliceClock:
    """Planning time only: a clock that runs while a plan job runs and stands still between
    its slices, so that a plan's budget counts its own time, not the ticks in between."""

    def __init__(self, base: Callable[[], float]) -> None:
        self.base = base
        self.spent = 0.0
        self.start: float | None = None

    def __call__(self) -> float:
        return self.spent + (self.base() - self.start if self.start is not None else 0.0)

    def resume(self) -> None:
        self.start = self.base()

    def pause(self) -> None:
        if self.start is not None:
            self.spent += self.base() - self.start
            self.start = None


@dataclass
class _PlanJob:
    """A plan in progress: its generator, planning clock, and where it starts (after the
    queued ``prefix`` edges, as seen from the segment ``segment``)."""

    kind: str  # "click" or "refine"
    steps: Generator[None, None, Any]
    clock: _SliceClock
    prefix: list[int]
    segment: _Segment  # the edge playing when it started
    eta_base: float  # absolute time at which the plan starts
    ms: float = 0.0  # wall time spent on it so far


class Controller:
    """Walks a baked motion graph in response to commands.

    Parameters
    ----------
    graph : MotionGraph
    params : ControllerParams
    position : (x, z) start, metres
    heading_deg : float
        Start heading, degrees.
    start_edge : int, optional
        Default: a walking clip edge.
    clock : callable
        Wall clock for search budgets (inject a fake one for deterministic tests; the
        budgets use max expansions too, so results do not depend on machine speed).
    """

    def __init__(
        self,
        graph: MotionGraph,
        params: ControllerParams | None = None,
        position: tuple[float, float] = (0.0, 0.0),
        heading_deg: float = 0.0,
        start_edge: int | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        from motiongraph.runtime import planner, search

        self._search = search
        self._planner = planner
        self.graph = graph
        self.params = params or ControllerParams()
        self.clock = clock
        a = graph.arrays
        self._a = a
        self._fps = graph.fps
        self._labels = graph.labels
        self._walk = graph.label_index("walk")
        self._run = graph.label_index("run")
        self._jump = graph.label_index("jump")
        if start_edge is None:
            start_edge = self._default_start_edge()
        self.time = 0.0
        self._edge_time = 0.0
        world = start_transform(graph, start_edge, position, math.radians(heading_deg))
        if self.params.blend not in ("crossfade", "inertialize"):
            raise ValueError(
                f"blend must be 'crossfade' or 'inertialize', not {self.params.blend!r}"
            )
        from motiongraph.runtime.inertialize import Inertializer

        # before the first segment, whose frames are cached for the blend in use
        self._inertia = (
            Inertializer(self.params.inertia_halflife_s)
            if self.params.blend == "inertialize" else None
        )
        self._segment = self._make_segment(start_edge, world)
        #: planar transform the heading assist has added on top of the segment's world
        self._adjust = np.zeros(3)
        self._toes = np.asarray(a["leg_chains"], dtype=np.int64)[:, 3]
        self._assist_params = AssistParams(
            self.params.heading_assist_deg_s, self.params.heading_assist_halflife_s,
            self.params.assist_full_speed_m_s,
        )
        self._queue: list[int] = []
        self._last_search_t = -1e9
        self._wanted_v = np.zeros(2)
        self._wanted_dv = np.zeros(2)
        self._hold_heading = math.radians(heading_deg)
        self._steering = False
        self._target: tuple[float, float] | None = None
        self._jump_requested = False
        self._last_keys: frozenset[str] = frozenset()
        self._input_changed_t = 0.0
        self._pending_research = False
        self.search_ms = 0.0
        self.messages: list[str] = []
        self._warned: set[str] = set()
        self._plan_complete = False
        self._plan_optimal = False
        self._plan_eta = math.inf
        self._last_astar_t = -1e9
        self._new_target = False
        self._job: _PlanJob | None = None
        #: wall-clock ms of the last click's A* (both searches)
        self.last_plan_ms = 0.0
        self._running = False
        self.events: list[tuple[float, str]] = []
        self._speed = 0.0
        self._last_root = self._segment.roots[0].copy()
        from motiongraph.runtime.idle import idle_routes

        #: the standing loop and the routes into it (None: the graph cannot stand still)
        self._idle = idle_routes(graph, graph.labels)
        self._idling = False
        self._stood = False  # "standing" announced since the last stop
        self._stand_after_jump = False
        self._stop_plan = False
        self._arrived = False
        # per graph, computed once (a harness or a game may make many controllers)
        self._jump_edges, self._jump_hops, self._run_hops = graph.derived(
            ("action_routes", self._jump, self._run), lambda g: self._action_routes(g.arrays)
        )
        from motiongraph.runtime.footlock import FootLocker, fk_pose

        self._fk = fk_pose
        chains = np.asarray(a["leg_chains"], dtype=np.int64)
        self._locker = FootLocker(graph.skeleton, chains) if self.params.foot_lock else None
        self._dt = 1.0 / 60.0
        self.pose = self._pose_at(0.0)
        self._transition_weight = self.params.transition_weight

    # -- public API ------------------------------------------------------------------------
    @property
    def actions(self) -> list[str]:
        """Actions this graph supports (labels it has, as commands)."""
        out = ["walk"]
        if self._run is not None:
            out.append("run")
        if self._jump is not None:
            out.append("jump")
        return out

    @property
    def target(self) -> tuple[float, float] | None:
        """The current floor target (x, z), or None."""
        return self._target

    def step(self, dt: float, command: Command) -> Pose:
        """Advance the simulation by ``dt`` seconds under ``command``; return the pose."""
        self.search_ms = 0.0
        self._dt = dt
        segment = self._segment
        self._read_command(command)
        self._smooth_input(dt)
        self._decide()
        self._advance(dt)
        if self._idling and not self._stood and self._on_loop():
            self._stood = True
            self.events.append((self.time, "standing"))
        self._assist_heading(dt)
        self.pose = self._pose_at(self._edge_time)
        self._update_speed(dt)
        if self._segment is segment:
            self._prefetch()  # not on a tick that started an edge: those place one
        self.time += dt
        return self.pose

    @property
    def standing(self) -> bool:
        """True while the character stands (idles in the graph's standing loop)."""
        return self._idling and self._on_loop()

    def wanted_heading(self) -> float | None:
        """Wanted heading (radians) while steering, else None (going to a target, jumping,
        stopping or standing)."""
        if self._target is not None or self._jump_requested or self._idling:
            return None
        v = self._wanted_v
        if np.hypot(*v) < 1e-6:
            return self._hold_heading
        return math.atan2(v[0], v[1])

    def planned_path(self) -> np.ndarray | None:
        """(P, 3) world floor points of the queued walk (for drawing), or None."""
        if not self._queue:
            return None
        # drawn every frame, but it changes only with the plan or the edge being played;
        # the assist's turn (which changes every tick while turning) is applied afterwards
        key = (self._segment, tuple(self._queue[:40]))
        if self.__dict__.get("_path_key") != key:
            a = self._a
            _, pose = self._end_state(assisted=False)
            pts = [np.array([pose[1], 0.0, pose[2]])]
            for e in self._queue[:40]:
                xz = planar.apply_xz(pose, a["edge_samples"][e].astype(np.float64))
                pts.extend(np.column_stack([xz[:, 0], np.zeros(len(xz)), xz[:, 1]]))
                pose = planar.compose(pose, a["edge_delta"][e])
            self._path_key, self._path_cache = key, np.array(pts)
        if not self._adjust.any():
            return self._path_cache
        return planar.apply(self._adjust, self._path_cache)

    def log_record(self) -> dict:
        """This tick's log entry (JSON-serialisable)."""
        e = self._segment.edge
        a = self._a
        p = min(int(self._edge_time * self._fps), int(a["edge_length"][e]) - 1)
        frame = int(a["edge_frame"][e]) + p
        clip, src = self.graph.clip_of_frame(frame)
        wh = self.wanted_heading()
        return {
            "t": round(self.time, 6),
            "root": [round(float(x), 6) for x in self.pose.root],
            "heading": round(math.degrees(self.pose.heading), 4),
            "wanted_heading": None if wh is None else round(math.degrees(wh), 4),
            "target": None if self._target is None else [round(v, 6) for v in self._target],
            "speed": round(self._speed, 4),
            "gait": "idle" if self.standing else self._labels[int(a["edge_label"][e])],
            "edge": e,
            "in_transition": bool(a["edge_kind"][e] != CLIP),
            "clip": clip,
            "frame": round(src, 3),
            "search_ms": round(self.search_ms, 4),
        }

    # -- pipeline steps --------------------------------------------------------------------
    def _read_command(self, command: Command) -> None:
        keys = frozenset(k for k in command.keys if k in KEYS)
        if "space" in keys and "space" not in self._last_keys:
            if self._jump is None and "no-jump" not in self._warned:
                self._warned.add("no-jump")
                self.messages.append("this graph has no jump motion: Space is ignored")
            elif self._jump is not None:
                self._jump_requested = True
                # a jump from standing (or with no key held, when asked to stop then)
                # lands into standing again
                self._stand_after_jump = self._idle is not None and (
                    self._idling or (self.params.stop_on_release
                                     and not keys & {"up", "down", "left", "right"}))
                self._idling = False
                self._queue.clear()
        if keys != self._last_keys:
            self._input_changed_t = self.time
            self._pending_research = True
        self._last_keys = keys
        dirs = {"up": 0.0, "left": 90.0, "down": 180.0, "right": -90.0}
        vec = np.zeros(2)
        for k, deg in dirs.items():
            if k in keys:
                h = command.camera_heading + math.radians(deg)
                vec += (math.sin(h), math.cos(h))
        steering = bool(np.hypot(*vec) > 1e-9)
        if steering:
            self._target = None
            self._hold_heading = math.atan2(vec[0], vec[1])
            if self._idling:
                self._idling = False
                self._queue.clear()
        elif self._steering and self.params.stop_on_release and self._idle is not None:
            self._stand()
        self._steering = steering
        self._running = "shift" in keys and self._run is not None
        if "shift" in keys and self._run is None and "no-run" not in self._warned:
            self._warned.add("no-run")
            self.messages.append("this graph has no run motion: Shift is ignored")
        if command.click is not None:
            self._target = (float(command.click[0]), float(command.click[1]))
            self._drop_job()
            self._new_target = True
            self._idling = False
            self._arrived = False
            self._stop_plan = False
            self._queue.clear()
            self._pending_research = True
            self.events.append((self.time, "target"))

    def _smooth_input(self, dt: float) -> None:
        h = self._hold_heading
        goal = np.array([math.sin(h), math.cos(h)])
        self._wanted_v, self._wanted_dv = critical_spring(
            self._wanted_v, self._wanted_dv, goal, self.params.input_halflife_s, dt
        )

    def _decide(self) -> None:
        due = self.time - self._last_search_t >= self.params.replan_interval_s
        settled = self._pending_research and self.time - self._input_changed_t >= 0.05
        if self._target is None:
            self._drop_job()
        planning = self._job is not None
        if self._target is not None:
            if planning:
                self._run_job(self._click_slice() if self._job.kind == "click"
                              else self.params.plan_slice_s)
            elif not self._queue and self._stop_plan and self._plan_complete:
                pass  # the plan has walked into the standing loop; it stands next edge
            elif not self._queue or settled or (due and not self._plan_complete):
                self._plan()
            elif not self._plan_optimal and self.time - self._last_astar_t >= 1.0:
                self._refine_plan()
        elif self._jump_requested:
            if not self._queue:
                self._route_to_jump()
        elif self._idling:
            pass  # the queue holds the way into the standing loop; _next_edge loops in it
        elif self._wants_run_route():
            self._queue = self._route(self._run_hops, self._run)
            self._last_search_t = self.time
        elif due or settled or not self._queue:
            self._steer()
        if settled and not planning:
            self._pending_research = False  # (a change during a plan is taken up after it)

    def _advance(self, dt: float) -> None:
        self._edge_time += dt
        a = self._a
        while self._edge_time * self._fps >= a["edge_length"][self._segment.edge] - 1e-9:
            self._edge_time -= a["edge_length"][self._segment.edge] / self._fps
            seg = self._segment
            nxt = self._next_edge()
            world = planar.compose(
                self._adjust, planar.compose(seg.world, edge_transfer(self.graph, seg.edge))
            )
            self._adjust = np.zeros(3)
            self._segment = self._make_segment(nxt, world)
            if self._jump_requested and self._jump_edges[nxt]:
                self._jump_requested = False
                self.events.append((self.time, "jump"))
                if self._stand_after_jump and not self._steering and self._target is None:
                    self._stand()
        self._check_arrival()

    def _assist_heading(self, dt: float) -> None:
        """Turn toward the wanted heading, on top of the graph, about the planted foot.

        The heading should close its error to the steering goal as an exact damper with
        half-life ``heading_assist_halflife_s``; the assist supplies what the motion's
        own turn lacks (or holds back an overshooting turn), capped at
        ``heading_assist_deg_s`` scaled by the motion's ground speed up to
        ``assist_full_speed_m_s``. It acts only while steering, never during a jump, and
        is folded into the next edge's world transform when that edge starts."""
        if self.params.heading_assist_deg_s <= 0 or self.wanted_heading() is None:
            return
        if self._jump is not None and self._a["edge_label"][self._segment.edge] == self._jump:
            return
        # the goal itself, not the spring-smoothed heading: the assist has its own
        # half-life, and chasing the lagging one would hold back a quick graph turn
        seg = self._segment
        q = self._edge_time * self._fps
        i0 = min(int(q), len(seg.roots) - 2)
        u = q - i0
        h0, h1 = float(seg.headings[i0]), float(seg.headings[i0 + 1])
        r0, r1 = seg.roots[i0], seg.roots[i0 + 1]
        step = assist_step(
            self._hold_heading, h0 * (1 - u) + h1 * u + float(self._adjust[0]),
            (h1 - h0) * self._fps,
            math.hypot(float(r1[0] - r0[0]), float(r1[2] - r0[2])) * self._fps,
            dt, self._assist_params,
        )
        if step != 0.0:
            prev = self.pose
            px, pz = pivot(prev.positions, self._toes, prev.contacts, prev.root)
            self._adjust = rotate_about(self._adjust, step, px, pz)

    # -- decisions -------------------------------------------------------------------------
    def _end_state(self, assisted: bool = True) -> tuple[int, np.ndarray]:
        """(node, world floor pose) where the current edge ends: where new edges can start
        (``assisted``: with the heading assist's turn so far, as the character will be)."""
        a = self._a
        e = self._segment.edge
        node = int(a["edge_dst"][e])
        world = planar.compose(self._segment.world, edge_transfer(self.graph, e))
        if assisted:
            world = planar.compose(self._adjust, world)
        f = int(a["node_frame"][node])
        return node, planar.compose(world, frame_transform(self.graph, f))

    def _label_cost(self) -> tuple[float, ...]:
        """Steering's price of unwanted labels, m² per second of edge (search units):
        stop and jump edges unless asked for, walk edges while Shift is held, else run."""
        return self._search.steering_label_costs(self._labels, run=self._running, cost=1.0)

    def _plan_label_cost(self) -> tuple[float, ...]:
        """A*'s price of unwanted labels, seconds per second of edge (planner units): a stop
        or jump edge counts as twice its duration. Running is not priced: click-to-go
        minimises time, and running to a far target gets there sooner."""
        return tuple(1.0 if n in ("stop", "jump") else 0.0 for n in self._labels)

    def _weights(self):
        return self._search.SearchWeights(
            transition_weight=self._transition_weight,
            label_cost=self._label_cost(),
            horizon_s=self.params.horizon_s,
            budget_s=self.params.search_budget_s,
            max_expansions=self.params.max_expansions,
            heading_weight=self.params.heading_weight,
        )

    def _plan_weights(self):
        return self._planner.PlanWeights(
            transition_weight=1.0,  # seconds per metre of RMS transition cost
            label_cost=self._plan_label_cost(),
        )

    def _steer(self) -> None:
        node, pose = self._end_state()
        wanted = self.wanted_heading()
        t0 = time.perf_counter()
        a = self._a
        queued = bool(self._queue) and int(a["edge_src"][self._queue[0]]) == node
        incumbent = self._queue if queued else ()
        result = self._search.steer_search(
            self.graph, node, pose, wanted if wanted is not None else pose[0],
            weights=self._weights(), clock=self.clock, incumbent=incumbent,
        )
        self.search_ms += (time.perf_counter() - t0) * 1e3
        self._last_search_t = self.time
        if result.edges:
            self._queue = list(result.edges)

    def _plan(self, urgent: bool = False) -> None:
        """A* to the target; where A* only finds a partial plan within its budget, steer
        toward the target by branch-and-bound instead, and plan again soon. ``urgent``:
        the plan is needed now (the edge playing ends this tick)."""
        node, pose = self._end_state()
        t0 = time.perf_counter()
        target = np.array(self._target)
        reached = False
        edges: list[int] = []
        gated = not (self._queue == [] or self.time - self._last_astar_t >= 1.0
                     or self._new_target)
        if gated and self._plan_complete and self._queue:
            return  # a complete A* plan is being followed: keep it (refined once a second)
        if not gated:
            # A* at most once a second while it only finds partial plans: a plan that
            # ends standing at the target and the quickest walk through it, from where the
            # edge playing ends, spread over the ticks left on that edge
            self._last_astar_t = self.time
            self._new_target = False
            self._plan_complete = False
            self.search_ms += (time.perf_counter() - t0) * 1e3
            self._start_job("click", [])
            self._run_job(math.inf if urgent else self._click_slice())  # adds its own time
            if self._job is not None:
                return  # planning goes on next tick; the edge playing goes on meanwhile
            t0 = time.perf_counter()
            reached = self._plan_complete
            edges = list(self._queue)
        self._plan_complete = reached
        if not reached:
            # seek: steer along the ray toward the target, searched again every tick period
            toward = math.atan2(target[0] - pose[1], target[1] - pose[2])
            found = self._search.steer_search(
                self.graph, node, pose, toward, weights=self._weights(), clock=self.clock
            )
            edges = list(found.edges)
        self.search_ms += (time.perf_counter() - t0) * 1e3
        self._last_search_t = self.time
        self._queue = edges

    def _time_to_node(self) -> float:
        """Absolute time at which the current edge ends (where new plans start)."""
        n = float(self._a["edge_length"][self._segment.edge])
        return self.time + max(n / self._fps - self._edge_time, 0.0)

    def _refine_plan(self) -> None:
        """A short A* from where the plan will be after its next few edges (:meth:`_lead`),
        a slice a tick; adopted only if it arrives sooner (or, while the plan walks
        through the target, if it stands there and is not much later).

        The plan made at the click had one budget; the target is nearer now, so a small
        budget often finds a quicker way, and planning stays spread over ticks."""
        self._last_astar_t = self.time
        if self._queue:
            self._start_job("refine", self._lead(self._queue, self.params.refine_budget_s))
            self._run_job(self.params.plan_slice_s)

    # -- planning spread over ticks ----------------------------------------------------------
    def _start_job(self, kind: str, prefix: list[int]) -> None:
        """Start planning from the end of ``prefix`` (queued edges played first)."""
        a = self._a
        node, pose = self._end_state()
        eta_base = self._time_to_node()
        for e in prefix:
            pose = planar.compose(pose, a["edge_delta"][e])
            node = int(a["edge_dst"][e])
            eta_base += float(a["edge_duration"][e])
        clock = _SliceClock(self.clock)
        budget, expansions = self.params.plan_budget_s, self.params.plan_expansions
        if kind == "click":
            steps = self._click_steps(node, pose, budget, expansions, clock)
        else:
            steps = self._astar_steps(node, pose, self.params.refine_budget_s,
                                      expansions // 3, self._idle is not None, clock)
        self._job = _PlanJob(kind, steps, clock, list(prefix), self._segment, eta_base)

    def _click_steps(self, node, pose, budget, expansions, clock):
        """A plan that ends standing at the target, then the quickest walk through it."""
        stand = None
        left_n = expansions
        if self._idle is not None:
            stand = yield from self._astar_steps(node, pose, budget * 2 / 3,
                                                 expansions * 2 // 3, True, clock)
            left_n = expansions - stand.expanded
        left = max(budget - clock(), 0.2 * budget)
        quick = yield from self._astar_steps(node, pose, left, left_n, False, clock)
        return stand, quick

    def _astar_steps(self, node, pose, budget_s, expansions, stand, clock):
        """:func:`motiongraph.runtime.planner.plan_iter` from ``node`` at ``pose`` to the target."""
        return self._planner.plan_iter(
            self.graph, node, pose, np.array(self._target),
            radius=self.params.arrive_radius_m * 0.8, weights=self._plan_weights(),
            budget_s=budget_s, max_expansions=max(1, expansions), clock=clock,
            finish=self._idle if stand else None,
        )

    def _run_job(self, slice_s: float) -> None:
        """Advance the plan in progress by ``slice_s`` of planning time (inf: to its end);
        apply its result when it ends."""
        job = self._job
        if job is None:
            return
        t0 = time.perf_counter()
        job.clock.resume()
        end = job.clock() + slice_s
        result = None
        with self._search.gc_paused():
            try:
                while job.clock() < end:
                    next(job.steps)
            except StopIteration as stop:
                result = stop.value
        job.clock.pause()
        spent_ms = (time.perf_counter() - t0) * 1e3
        self.search_ms += spent_ms
        job.ms += spent_ms
        if result is None:
            return
        self._job = None
        remaining = self._prefix_left(job)
        if remaining is None:
            return  # the walk went elsewhere meanwhile: the plan starts nowhere now
        if job.kind == "click":
            self.last_plan_ms = job.ms
            self._adopt_click(*result, job, remaining)
        else:
            self._adopt_refinement(result, job, remaining)

    def _click_slice(self) -> float:
        """This tick's share of a click's planning budget: what is left of it over the
        ticks left on the edge playing, where the plan starts (at least a slice)."""
        job = self._job
        left = self.params.plan_budget_s - (job.clock() if job is not None else 0.0)
        ticks = max(1, int((self._time_to_node() - self.time) / self._dt + 1e-9))
        return max(self.params.plan_slice_s, left / ticks)

    def _lead(self, edges: list[int], budget_s: float) -> list[int]:
        """The first of ``edges`` to walk while a plan of ``budget_s`` runs a slice a tick
        (with a tick to spare), so that it is ready when they end."""
        ticks = math.ceil(budget_s / max(self.params.plan_slice_s, 1e-6)) + 1
        need = ticks * self._dt - (self._time_to_node() - self.time)  # the edge playing counts
        out, t = [], 0.0
        for e in edges:
            if t >= need:
                break
            out.append(int(e))
            t += float(self._a["edge_duration"][e])
        return out

    def _prefix_left(self, job: _PlanJob) -> list[int] | None:
        """The job's prefix edges not yet started, or None if the walk left the prefix."""
        seg, p = self._segment, job.prefix
        if seg is job.segment:
            return list(p) if self._queue[: len(p)] == p else None
        for k in range(1, len(p) + 1):  # k prefix edges started, the k-th playing now
            if seg.edge == p[k - 1] and self._queue[: len(p) - k] == p[k:]:
                return list(p[k:])
        return None

    def _adopt_click(self, stand, quick, job: _PlanJob, remaining: list[int]) -> None:
        """Take the plan that ends standing, unless the quickest walk through the target
        arrives more than ``stand_delay_s`` sooner (or only one of them arrives)."""
        result = quick
        if stand is not None and stand.reached and not (
            quick.reached
            and stand.arrive_time_s > quick.arrive_time_s + self.params.stand_delay_s
        ):
            result = stand
        self._plan_complete = bool(result.reached)
        if not result.reached:
            return  # seek meanwhile; A* again in a second
        self._queue = remaining + list(result.edges)
        self._plan_eta = job.eta_base + float(result.arrive_time_s)
        self._stop_plan = result is stand
        # a quick plan is refined until a standing one is found (or it arrives)
        self._plan_optimal = bool(result.optimal) and (self._stop_plan or self._idle is None)

    def _adopt_refinement(self, result, job: _PlanJob, remaining: list[int]) -> None:
        if not result.reached:
            return
        eta = job.eta_base + float(result.arrive_time_s)
        stand = self._idle is not None
        if stand and not self._stop_plan:
            # walking through the target so far: stand there instead if that is not
            # much later
            if eta <= self._plan_eta + self.params.stand_delay_s:
                self._queue = remaining + list(result.edges)
                self._plan_eta = eta
                self._stop_plan = True
                self._plan_optimal = bool(result.optimal)
            return
        if eta < self._plan_eta - 0.05:
            self._queue = remaining + list(result.edges)
            self._plan_eta = eta
        self._plan_optimal = self._plan_optimal or bool(result.optimal)

    def _drop_job(self) -> None:
        if self._job is not None:
            self._job.steps.close()
            self._job = None

    def _next_edge_any(self, node: int) -> int:
        """Some exit of ``node``: a clip edge if it has one (every node has an exit)."""
        a = self._a
        out = self.graph.out_edges(node)
        clip = [e for e in out if a["edge_kind"][e] == CLIP]
        return int(clip[0] if clip else out[0])

    def _route_to_jump(self) -> None:
        """Follow the quickest route to a jump edge (precomputed hops), then take it."""
        self._queue = self._route(self._jump_hops, self._jump_edges)

    def _route(self, hops: np.ndarray, goal: np.ndarray | int) -> list[int]:
        """The precomputed quickest route from where the current edge ends to the first
        edge that is in ``goal`` (an (E,) mask, or a label index)."""
        node, _ = self._end_state()
        route = []
        for _ in range(10000):
            e = int(hops[node])
            if e < 0:
                break
            route.append(e)
            if (goal[e] if isinstance(goal, np.ndarray) else self._a["edge_label"][e] == goal):
                break
            node = int(self._a["edge_dst"][e])
        return route

    def _stand(self) -> None:
        """Stop and stand: take the quickest way into the standing loop, then idle in it
        until a key, a click or Space."""
        self._idling = True
        self._stood = False
        self._jump_requested = False
        node, _ = self._end_state()
        self._queue = self._idle.route(np.asarray(self._a["edge_dst"]), node)

    def _on_loop(self) -> bool:
        return self._idle is not None and bool(self._idle.edge[self._segment.edge])

    def _idle_edge(self, node: int) -> int | None:
        """The edge to stand on from a node of the standing loop: the clip goes on where
        it stands, else the cheapest standing transition."""
        a = self._a
        out = [int(e) for e in self.graph.out_edges(node) if self._idle.edge[e]]
        if not out:
            return None
        return min(out, key=lambda e: (a["edge_kind"][e] != CLIP, float(a["edge_cost"][e]), e))

    def _wants_run_route(self) -> bool:
        """Shift is held but the character is not running and no run edge is planned: the
        run edges are farther than steering's horizon sees (few walk→run transitions)."""
        if not self._running or self._run is None:
            return False
        a = self._a
        if a["edge_label"][self._segment.edge] == self._run:
            return False
        return not any(a["edge_label"][e] == self._run for e in self._queue)

    def _next_edge(self) -> int:
        a = self._a
        node = int(a["edge_dst"][self._segment.edge])
        while self._queue and int(a["edge_src"][self._queue[0]]) != node:
            self._queue.clear()
        if self._job is not None and self._prefix_left(self._job) == []:
            self._run_job(math.inf)  # its plan starts here: finish it now
        if (not self._queue and self._target is not None and self._stop_plan
                and self._plan_complete and self._idle.node[node]):
            e = self._idle_edge(node)  # a plan that ends standing has arrived: stand
            if e is not None:
                return e
        if not self._queue:
            if self._target is not None:
                self._plan(urgent=True)
            elif self._jump_requested:
                self._route_to_jump()
            elif self._idling:
                e = self._idle_edge(node)
                if e is not None:
                    return e
                self._queue = self._idle.route(np.asarray(a["edge_dst"]), node)
            else:
                self._steer()
        if self._queue and int(a["edge_src"][self._queue[0]]) == node:
            return self._queue.pop(0)
        # never freeze: any exit will do (every node has one after pruning)
        return self._next_edge_any(node)

    def _check_arrival(self) -> None:
        """Click-to-go: "arrived" when the root first comes within the radius; with a plan
        that ends standing, the target is done when the character stands ("standing"),
        else at once, and the character then stops where the graph can stand."""
        if self._target is None:
            return
        d = math.hypot(self.pose.root[0] - self._target[0], self.pose.root[2] - self._target[1])
        if d <= self.params.arrive_radius_m and not self._arrived:
            self._arrived = True
            self.events.append((self.time, "arrived"))
        # a plan that ends standing is done when it has run out on the standing loop (not
        # when it passes over a loop edge, nor at the click of a character standing there)
        done = (
            (not self._queue and self._on_loop())
            if self._stop_plan and self._plan_complete else self._arrived
        )
        if not done:
            return
        self._hold_heading = self.pose.heading
        self._wanted_v = np.array([math.sin(self.pose.heading), math.cos(self.pose.heading)])
        self._wanted_dv = np.zeros(2)
        self._target = None
        self._stop_plan = False
        if self._idle is not None:
            if self._on_loop():
                self._idling = True
                self._stood = False
                self._queue.clear()
            else:
                self._stand()
        else:
            self._queue.clear()

    # -- poses -----------------------------------------------------------------------------
    #: Edges whose clip-space poses a controller keeps (about 10 kB each).
    LOCAL_CACHE_EDGES = 1024

    def _local_segment(self, edge: int) -> EdgeSegment:
        """:func:`motiongraph.runtime.playback.edge_segment`, cached (placing a cached edge in the
        world is then one planar transform and one yaw per frame)."""
        cache = self.__dict__.setdefault("_local_cache", {})
        hit = cache.get(edge)
        if hit is None:
            inertial = self.__dict__.get("_inertia") is not None
            hit = edge_segment(self.graph, edge, switch=inertial)
            if len(cache) >= self.LOCAL_CACHE_EDGES:
                del cache[next(iter(cache))]  # the oldest
            cache[edge] = hit
        return hit

    def _prefetch(self) -> None:
        """Prepare the clip-space frames of the next queued edges (up to three), if not yet
        cached: at most one edge a tick, so that the tick an edge starts on only places it."""
        cache = self.__dict__.get("_local_cache", {})
        for e in self._queue[:3]:
            if e not in cache:
                self._local_segment(int(e))
                return

    def _make_segment(self, edge: int, world: np.ndarray) -> _Segment:
        a = self._a
        root, rot, local_h, contacts, node_frame = self._local_segment(edge)
        n = len(root)
        # the frame after the edge is the first frame of whatever comes next: the arrival
        # node's frame, in the coordinates after the edge
        after = planar.compose(world, edge_transfer(self.graph, edge))
        root_n = a["frame_root"][node_frame][None].astype(np.float64)
        rot_n = a["frame_rot"][node_frame][None].astype(np.float64)
        root_w = np.concatenate([planar.apply(world, root), planar.apply(after, root_n)])
        rots = np.concatenate([rot, rot_n])
        yaw = np.concatenate([np.full(n, world[0]), [after[0]]])
        # a constant yaw keeps the cached frames on one hemisphere; only the last may flip
        rots[:, 0] = quat.mul(quat.from_yaw(yaw), rots[:, 0])
        flip = np.sum(rots[n] * rots[n - 1], axis=-1) < 0.0
        rots[n][flip] *= -1.0
        heads = np.empty(n + 1)
        heads[:n] = local_h + world[0]
        last = a["frame_heading"][node_frame] + after[0]
        heads[n] = heads[n - 1] + planar.wrap(last - heads[n - 1])
        if self.__dict__.get("_inertia") is not None and a["edge_kind"][edge] != CLIP \
                and hasattr(self, "pose"):
            prev = self.pose
            self._inertia.transition(
                prev.root, prev.rotations, None, None, root_w[0], rots[0], None, None
            )
        return _Segment(edge, world, root_w, rots, heads, contacts)

    def _pose_at(self, edge_time: float) -> Pose:
        seg = self._segment
        q = edge_time * self._fps
        i0 = min(int(q), len(seg.roots) - 2)
        u = q - i0
        root = seg.roots[i0] * (1 - u) + seg.roots[i0 + 1] * u
        rot = quat.slerp(seg.rots[i0], seg.rots[i0 + 1], u)
        heading = seg.headings[i0] * (1 - u) + seg.headings[i0 + 1] * u
        adj = self.__dict__.get("_adjust")
        if adj is not None and adj.any():
            rot = rot.copy()
            root, rot[0] = apply_to_pose(adj, root, rot[0])
            heading += float(adj[0])
        heading = float(planar.wrap(heading))
        if self.__dict__.get("_inertia") is not None and self._inertia.active:
            root, rot = self._inertia.apply(root, rot, self._dt)
        contacts = seg.contacts[i0] if u < 0.5 else seg.contacts[i0 + 1]
        if self.__dict__.get("_locker") is not None:
            rot, positions = self._locker.apply(root, rot, contacts, self._dt)
        else:
            positions = self._fk(self.graph.skeleton, root, rot)[0]
        return Pose(root, rot, positions, heading, contacts.copy())

    def _update_speed(self, dt: float) -> None:
        r, last = self.pose.root, self._last_root
        d = math.hypot(r[0] - last[0], r[2] - last[2])
        inst = d / dt if dt > 0 else 0.0
        self._speed += (inst - self._speed) * min(1.0, dt / 0.25)
        self._last_root = self.pose.root.copy()

    # -- set-up ----------------------------------------------------------------------------
    def _default_start_edge(self) -> int:
        a = self._a
        cand = np.flatnonzero((a["edge_kind"] == CLIP) & (a["edge_label"] == (self._walk or 0)))
        if len(cand) == 0:
            cand = np.flatnonzero(a["edge_kind"] == CLIP)
        return int(cand[len(cand) // 2]) if len(cand) else 0

    def _action_routes(self, a) -> tuple:
        """Jump edges (a jump is its flight, not the standing frames around it in the same
        clip), and each node's first edge toward a jump and toward a run edge."""
        from motiongraph.runtime.routes import flight_edges

        label = np.asarray(a["edge_label"])
        jump_edges = (label == self._jump) & flight_edges(a) if self._jump is not None else None
        jump_hops = self._label_routes(jump_edges) if self._jump is not None else None
        run_hops = self._label_routes(label == self._run) if self._run is not None else None
        return jump_edges, jump_hops, run_hops

    def _label_routes(self, goal: np.ndarray) -> np.ndarray:
        """(N,) for each node, the first edge of the quickest route to an edge in ``goal``
        ((E,) mask; -1: none), by edge durations: at a goal edge's source, that edge."""
        a = self._a
        src = np.asarray(a["edge_src"], dtype=np.int64)
        nodes = np.zeros(self.graph.num_nodes, dtype=bool)
        first = np.full(self.graph.num_nodes, -1, dtype=np.int64)
        for e in np.flatnonzero(goal)[::-1]:  # the lowest goal edge of a node wins
            nodes[src[e]] = True
            first[src[e]] = e
        _, hop, _ = quickest_routes(src, np.asarray(a["edge_dst"], dtype=np.int64),
                                    np.asarray(a["edge_duration"]), nodes, first)
        return hop
