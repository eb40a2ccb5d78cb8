"""The planning scheduler: click-to-go A* plans run as jobs, a slice of planning time a tick,
while the character walks on.

A click's job plans, from where the edge playing ends, a walk that ends standing at the
target and the quickest walk through it; its budget is spread over the ticks left on that
edge. With a baked go-to policy (:mod:`motiongraph.runtime.gotopolicy`), control="policy"
walks a click within the table's reach by look-ups alone (:meth:`PlanScheduler.drives`,
:meth:`PlanScheduler.goto_step`) and control="hybrid" takes the policy's walk where it
stands no later than A*'s plan. A refinement job plans again from a few queued edges
ahead, a slice a tick, and is adopted only when it improves the plan. Planning time is
counted by a :class:`SliceClock` that stands still between slices, so that a budget counts
the plan's own time.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any

import numpy as np

from motiongraph.core import planar
from motiongraph.runtime import astar, planner, search
from motiongraph.runtime.control.params import ControllerParams
from motiongraph.runtime.control.playhead import Playhead
from motiongraph.runtime.control.telemetry import Telemetry
from motiongraph.runtime.gotopolicy import GotoTable, goto_table
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.idle import IdleRoutes
from motiongraph.runtime.obstacles import (
    PLAN_MARGIN_M,
    fallback_grid,
    obstacle_grid,
    planning_grids,
    walk_hits,
)
from motiongraph.runtime.playback import PlacedEdge
from motiongraph.runtime.turnbound import TurnBounds, turn_bounds
from motiongraph.runtime.walkingbound import CARROT_M, WalkingBound, walking_bound
from motiongraph.scene.floormap import FloorMap

#: In a room, a click whose plans do not reach the target within the budget is planned
#: to a waypoint this far along the way round the walls instead, metres (a multiple of
#: :data:`~motiongraph.runtime.walkingbound.CARROT_M`).
WAYPOINT_M = 3.0
#: In a room, the heading assist turns a seeking character only below this ground speed,
#: m/s (see :meth:`PlanScheduler.seek_assist`).
SEEK_ASSIST_MAX_M_S = 0.3
#: In a room, a click whose job finds no plan stops and stands on the standing loop for
#: this long while A* plans on, a slice a tick, from where that standing ends (see
#: :meth:`PlanScheduler.hold`), seconds.
HOLD_S = 2.0
#: A hold's plan may start sooner, where the standing loop comes back to the plan's start
#: node within this distance and turn of its start pose (see
#: :meth:`PlanScheduler._splice`), metres and radians.
SPLICE_M = 0.05
SPLICE_RAD = math.radians(3.0)


def plan_weights(graph: MotionGraph, params: ControllerParams) -> planner.PlanWeights:
    """The click-to-go planner's weights of a controller with ``params`` on ``graph``:
    going to a point walks (or runs, where that saves much); stopping and jumps are
    priced, and the actions of the action keys far more (A* then leaves their branches
    early). The go-to policy is baked with the same weights."""
    return planner.PlanWeights(
        transition_weight=params.plan_transition_weight,
        label_cost=tuple(
            0.0 if n in ("walk", "motion") else
            params.plan_run_cost_s if n == "run" else
            params.plan_label_cost_s if n in ("stop", "stand", "jump") else
            params.plan_action_cost_s for n in graph.labels),
    )


class SliceClock:
    """Planning time only: a clock that runs while a plan job runs and stands still between
    its slices.

    Parameters
    ----------
    base : callable() -> float
        The wall clock, seconds.
    """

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
class PlanJob:
    """A plan in progress: its generator, planning clock, and where it starts (after the
    queued ``prefix`` edges, as seen from the segment ``segment``)."""

    kind: str  # "click" or "refine"
    steps: Generator[None, None, Any]
    clock: SliceClock
    prefix: list[int]
    segment: PlacedEdge  # the edge playing when it started
    eta_base: float  # absolute time at which the plan starts, seconds
    ms: float = 0.0  # wall time spent on it so far
    node: int = -1  # where the plan starts: node, world floor pose and target
    pose: np.ndarray | None = None
    target: tuple[float, float] | None = None
    #: most generator steps (of YIELD_EVERY expansions) a tick, for a hold's plan
    #: (:meth:`PlanScheduler.hold`); None: bounded by the slice's time alone
    steps_per_tick: int | None = None


class PlanScheduler:
    """Runs click-to-go plans over ticks and adopts their results into the queue.

    Parameters
    ----------
    graph : MotionGraph
    params : ControllerParams
    playhead : Playhead
        Its queue receives adopted plans; its end state is where plans start.
    idle : IdleRoutes or None
        The standing loop (None: plans cannot end standing).
    telemetry : Telemetry
        Receives the planning time.
    clock : callable() -> float
        Wall clock for the budgets, seconds.
    scene : FloorMap, optional
        The room: plans take only edges that keep the body radius (and
        :data:`~motiongraph.runtime.obstacles.PLAN_MARGIN_M`) from its obstacles, and
        their heuristic is the room's walking distance (one Dijkstra over its grid per
        target, made when the target's first plan starts and kept for its refinements).
    """

    def __init__(self, graph: MotionGraph, params: ControllerParams, playhead: Playhead,
                 idle: IdleRoutes | None, telemetry: Telemetry,
                 clock: Callable[[], float], scene: FloorMap | None = None) -> None:
        self.graph = graph
        self.scene = scene
        #: in a room, the nodes' turning times for the inflated passes' estimate
        self.turning: TurnBounds | None = turn_bounds(graph) if scene is not None else None
        #: the walking-distance bound to the latest target (in a room)
        self.walking: WalkingBound | None = None
        #: the waypoint (x, z) of the plan followed, when it is a plan to a waypoint on
        #: the way round a room's walls rather than to the target (see
        #: :meth:`_waypoint_plan`); None otherwise
        self.via: tuple[float, float] | None = None
        #: the waypoint of the click job in progress, if it fell back on one
        self.waypoint: tuple[float, float] | None = None
        self.params = params
        self.playhead = playhead
        self.idle = idle
        self.telemetry = telemetry
        self.clock = clock
        self.job: PlanJob | None = None
        #: the queue holds a plan that reaches the target
        self.complete = False
        #: the plan is A*'s optimum (no refinement needed)
        self.optimal = False
        #: the plan ends standing on the standing loop at the target
        self.ends_standing = False
        #: a click not yet planned for (A* runs at once, not gated by plan_interval_s)
        self.fresh = False
        #: the click's plans only end standing (the character has passed through the
        #: target and comes back to stand there)
        self.stand_only = False
        #: absolute arrival time of the plan, seconds
        self.eta = math.inf
        #: when A* last started, seconds
        self.last_astar_t = -1e9
        self._weights = plan_weights(graph, params)
        #: the graph's go-to policy, where the controller may use it: not with
        #: control="search", not in a room (the table knows no obstacles), and only if it
        #: was baked for this planner's weights and goal radius
        self.goto: GotoTable | None = None
        if params.control != "search" and scene is None:
            table = goto_table(graph, idle)
            if table is not None and table.matches(
                    self._weights, params.arrive_radius_m * params.plan_radius_share):
                self.goto = table
        #: the go-to policy drives the current goal (no A*): a choice at each node
        self.driving = False
        #: ... and it has queued the way into the standing loop
        self.goto_stop = False
        #: the current goal was offered to the go-to policy
        self._goto_tried = False
        #: latest time by which a walk the go-to policy drives must have stood, seconds
        self._goto_deadline = math.inf

    def seek_heading(self, pose: np.ndarray, target: np.ndarray) -> float:
        """The heading to seek along while A* has only partial plans, radians: toward the
        target, or in a room toward the point a little way along the shortest way round
        its walls (:meth:`motiongraph.runtime.walkingbound.WalkingBound.carrot`), so that
        seeking does not steer into the wall between the character and the target.

        Parameters
        ----------
        pose : (3,) float
            Floor pose (heading, x, z) where the seek starts.
        target : (2,) float
            The goal, metres.
        """
        aim = (float(target[0]), float(target[1]))
        w = self.walking
        if w is not None and np.array_equal(w.target, np.asarray(target, dtype=np.float64)):
            aim = w.carrot(float(pose[1]), float(pose[2]))
        return math.atan2(aim[0] - pose[1], aim[1] - pose[2])

    def seek_assist(self, root: np.ndarray, target: tuple[float, float],
                    speed: float) -> float | None:
        """The heading the heading assist turns toward while seeking, radians, or None.

        On the endless floor, the bearing of the target. In a room, only while the
        character is (nearly) still, slower than :data:`SEEK_ASSIST_MAX_M_S`: then toward
        the way round the walls (:meth:`seek_heading`), turning it on the spot. While it
        walks, None: the assist turns the world placement of the queued walk, which was
        checked clear of the obstacles where the graph put it, and a walk of a few seconds
        swung by a few degrees goes into the wall it was passing.

        Parameters
        ----------
        root : (3,) float
            The root, metres.
        target : (x, z)
            The goal, metres.
        speed : float
            Ground speed, m/s.
        """
        if self.scene is None:
            return math.atan2(target[0] - root[0], target[1] - root[2])
        if speed >= SEEK_ASSIST_MAX_M_S:
            return None
        return self.seek_heading(np.array([0.0, root[0], root[2]]), np.asarray(target))

    # -- jobs ------------------------------------------------------------------------------
    def new_goal(self, stand_only: bool = False) -> None:
        """A click: drop the plan in progress; the next plan is for the new target
        (``stand_only``: it must end standing there; see :attr:`stand_only`)."""
        self.drop()
        self.via = None
        self.fresh = True
        self.ends_standing = False
        self.complete = False
        self.stand_only = stand_only and self.idle is not None
        self.driving = False
        self.goto_stop = False
        self._goto_tried = False

    # -- the go-to policy ------------------------------------------------------------------
    def drives(self, target: tuple[float, float]) -> bool:
        """Whether the go-to policy drives the current goal, taking it up first if it is
        new: with control="policy", a target within the table's reach whose walk of the
        policy ends standing there (else A* plans, as with the other controls). A walk the
        policy drives that has not stood well after its expected arrival is handed to A*.
        """
        if self.driving:
            if self.playhead.tick.now > self._goto_deadline and not self.goto_stop:
                self.driving = False  # (has not happened on the bundled graph)
                self.complete = self.ends_standing = self.optimal = False
                self.fresh = True
                self.playhead.queue.clear()
            return self.driving
        if (self._goto_tried or not self.fresh or self.goto is None
                or self.params.control != "policy"):
            return False
        self._goto_tried = True
        t0 = time.perf_counter()
        node, pose = self.playhead.end_state()
        walk = None
        if self.goto.in_reach(pose, target):
            walk = self.goto.walk(node, pose, target)
        self.telemetry.search_ms += (time.perf_counter() - t0) * 1e3
        if walk is None or not walk.stands:
            return False
        self.fresh = False
        self.driving = True
        self.complete = self.ends_standing = self.optimal = True
        self.eta = self.playhead.time_to_node() + walk.arrive_time_s
        self._goto_deadline = self.eta + max(5.0, self.eta - self.playhead.tick.now)
        return True

    def goto_step(self, target: tuple[float, float]) -> None:
        """Queue the go-to policy's next choices from where the edge playing ends: a
        look-up at each of the next few nodes (the edges the playhead prepares ahead), or
        its way into the standing loop once it stops."""
        if self.goto_stop or self.goto is None:
            return
        t0 = time.perf_counter()
        node, pose = self.playhead.end_state()
        walk = self.goto.walk(node, pose, target, self.params.prefetch_edges + 1)
        self.playhead.queue = list(walk.edges)
        self.goto_stop = walk.stands
        ms = (time.perf_counter() - t0) * 1e3
        self.telemetry.search_ms += ms
        self.telemetry.last_plan_ms = ms

    def drop(self) -> None:
        """Abandon the plan in progress, if any."""
        if self.job is not None:
            self.job.steps.close()
            self.job = None
        self.waypoint = None

    def start(self, kind: str, prefix: list[int], target: tuple[float, float]) -> None:
        """Start planning (``kind`` "click" or "refine") to ``target`` (x, z metres) from the
        end of ``prefix`` (queued edges played first)."""
        a = self.graph.arrays
        node, pose = self.playhead.end_state()
        eta_base = self.playhead.time_to_node()
        for e in prefix:
            pose = planar.compose(pose, a["edge_delta"][e])
            node = int(a["edge_dst"][e])
            eta_base += float(a["edge_duration"][e])
        clock = SliceClock(self.clock)
        p = self.params
        goal = np.array(target)
        if self.scene is not None and (self.walking is None
                                       or not np.array_equal(self.walking.target, goal)):
            t0 = time.perf_counter()
            self.walking = walking_bound(self.scene, goal)
            self.telemetry.search_ms += (time.perf_counter() - t0) * 1e3
        steps_per_tick = None
        if kind == "click":
            steps = self._click_steps(node, pose, goal, clock)
        elif kind == "hold":
            # planned a slice a tick while the prefix plays: as many slices as its ticks
            # (less two to spare), each worth a slice's share of a click job's expansions
            tick = self.playhead.tick
            ticks = max(1, int((eta_base - tick.now) / tick.dt) - 2)
            per_tick = max(1, round(p.plan_expansions * p.plan_slice_s / p.plan_budget_s))
            steps_per_tick = max(1, per_tick // astar.YIELD_EVERY)
            steps = self._click_steps(node, pose, goal, clock, ticks * p.plan_slice_s,
                                      ticks * steps_per_tick * astar.YIELD_EVERY)
        else:
            steps = self._astar(node, pose, goal, p.refine_budget_s,
                                p.plan_expansions // p.refine_expansions_div,
                                self.idle is not None, clock)
        self.job = PlanJob(kind, steps, clock, list(prefix), self.playhead.segment, eta_base,
                           node=node, pose=pose, target=(float(goal[0]), float(goal[1])),
                           steps_per_tick=steps_per_tick)

    def refine(self, target: tuple[float, float]) -> None:
        """A short A* from where the plan will be after its next few edges (:meth:`lead`),
        a slice a tick; adopted only if it arrives sooner (or, while the plan walks through
        the target, if it stands there and is not much later). The target is nearer than
        at the click, so a small budget often finds a quicker way."""
        self.last_astar_t = self.playhead.tick.now
        if self.playhead.queue and self.scene is not None and not self.complete:
            # in a room, seeking (or a plan to a waypoint) is a way round walls, not a plan
            # to refine: plan the click again, with its budget, from a little way on
            self.start("click", self.lead(self.playhead.queue, self.params.plan_budget_s),
                       target)
            self.run(self.click_slice())
        elif self.playhead.queue:
            self.start("refine", self.lead(self.playhead.queue, self.params.refine_budget_s),
                       target)
            self.run(self.params.plan_slice_s)

    def hold(self, target: tuple[float, float]) -> bool:
        """In a room, when a click's job found no plan: stop (the way into the standing
        loop from where the edge playing ends) and stand on the loop for :data:`HOLD_S`,
        and plan from where that standing ends, a slice a tick while it plays, rather than
        seek: seeking with the target behind walked the character up to walls, where no
        plan of the graph turns it round. Returns whether it holds (False without a room or
        a standing loop, or if that stop is not clear of the obstacles: seek then)."""
        if self.scene is None or self.idle is None:
            return False
        a = self.graph.arrays
        dst = np.asarray(a["edge_dst"])
        node, pose = self.playhead.end_state()
        walk = self.idle.route(dst, node)
        end = int(dst[walk[-1]]) if walk else node
        walk += self.idle.stand(self.graph, end, HOLD_S)
        if not walk or walk_hits(obstacle_grid(self.scene, PLAN_MARGIN_M), self.graph, pose,
                                 walk):
            return False  # (kept as clear as a plan: it is a new walk)
        self.playhead.queue = list(walk)
        self.complete = False
        self.start("hold", walk, target)
        return True

    def run(self, slice_s: float) -> None:
        """Advance the plan in progress by ``slice_s`` seconds of planning time (inf: to its
        end); adopt its result when it ends."""
        job = self.job
        if job is None:
            return
        t0 = time.perf_counter()
        job.clock.resume()
        end = job.clock() + slice_s
        result = None
        most = job.steps_per_tick if job.steps_per_tick is not None else math.inf
        with search.gc_paused():
            try:
                n = 0
                while job.clock() < end and n < most:
                    next(job.steps)
                    n += 1
            except StopIteration as stop:
                result = stop.value
        job.clock.pause()
        spent_ms = (time.perf_counter() - t0) * 1e3
        self.telemetry.search_ms += spent_ms
        job.ms += spent_ms
        if result is None:
            return
        self.job = None
        remaining = self.prefix_left(job)
        if remaining is None:
            return  # the walk went elsewhere meanwhile: the plan starts nowhere now
        if job.kind == "hold":
            remaining = self._splice(job, remaining, result)
        if job.kind in ("click", "hold"):
            self.telemetry.last_plan_ms = job.ms
            self._adopt_click(*result, job, remaining)
            if job.kind == "hold" and not self.complete and job.target is not None:
                self.hold(job.target)  # stand on and plan on from a little later
        else:
            self._adopt_refinement(result, job, remaining)

    def _splice(self, job: PlanJob, remaining: list[int], result: tuple) -> list[int]:
        """A hold's plan starts where its standing ends; the standing loop comes back to
        that node, standing (nearly) where it was, before then: the earliest such return
        among the ``remaining`` hold edges (or the end of the edge playing), if the plan
        played from there keeps clear of the obstacles. Returns the hold edges to play
        before the plan (and moves ``job.eta_base`` to match)."""
        plans = [r for r in result if r is not None and r.reached]
        if not plans or job.pose is None or self.scene is None:
            return remaining
        a = self.graph.arrays
        dst, delta, dur = a["edge_dst"], a["edge_delta"], a["edge_duration"]
        node, pose = self.playhead.end_state()
        t = self.playhead.time_to_node()
        grid = fallback_grid(self.scene)
        longest = max(plans, key=lambda r: len(r.edges))
        for k in range(len(remaining) + 1):
            if k:
                pose = planar.compose(pose, delta[remaining[k - 1]])
                node = int(dst[remaining[k - 1]])
                t += float(dur[remaining[k - 1]])
            if k == len(remaining):
                break
            if node != job.node:
                continue
            off = math.hypot(pose[1] - job.pose[1], pose[2] - job.pose[2])
            turn = abs(math.remainder(float(pose[0] - job.pose[0]), 2 * math.pi))
            if off > SPLICE_M or turn > SPLICE_RAD:
                continue
            if walk_hits(grid, self.graph, pose, list(longest.edges)):
                continue
            job.eta_base = t
            return remaining[:k]
        return remaining

    def run_tick(self) -> None:
        """This tick's slice of the plan in progress."""
        if self.job is not None:
            self.run(self.click_slice() if self.job.kind == "click"
                     else self.params.plan_slice_s)

    # -- timing ----------------------------------------------------------------------------
    def click_slice(self) -> float:
        """This tick's share of a click's planning budget, seconds: what is left of it over
        the ticks left on the edge playing, where the plan starts (at least a slice)."""
        job = self.job
        left = self.params.plan_budget_s - (job.clock() if job is not None else 0.0)
        tick = self.playhead.tick
        ticks = max(1, int((self.playhead.time_to_node() - tick.now) / tick.dt + 1e-9))
        return max(self.params.plan_slice_s, left / ticks)

    def lead(self, edges: list[int], budget_s: float) -> list[int]:
        """The first of ``edges`` to walk while a plan of ``budget_s`` runs a slice a tick
        (with a tick to spare), so that it is ready when they end."""
        tick = self.playhead.tick
        ticks = math.ceil(budget_s / max(self.params.plan_slice_s, 1e-6)) + 1
        # the edge playing counts
        need = ticks * tick.dt - (self.playhead.time_to_node() - tick.now)
        out, t = [], 0.0
        for e in edges:
            if t >= need:
                break
            out.append(int(e))
            t += float(self.graph.arrays["edge_duration"][e])
        return out

    def prefix_left(self, job: PlanJob) -> list[int] | None:
        """The job's prefix edges not yet started, or None if the walk left the prefix."""
        seg, p, queue = self.playhead.segment, job.prefix, self.playhead.queue
        if seg is job.segment:
            return list(p) if queue[: len(p)] == p else None
        for k in range(1, len(p) + 1):  # k prefix edges started, the k-th playing now
            if seg.edge == p[k - 1] and queue[: len(p) - k] == p[k:]:
                return list(p[k:])
        return None

    # -- the searches ----------------------------------------------------------------------
    def _click_steps(self, node: int, pose: np.ndarray, goal: np.ndarray, clock: SliceClock,
                     budget_s: float | None = None, expansions_n: int | None = None
                     ) -> Generator[None, None, tuple]:
        """A plan that ends standing at the target, then the quickest walk through it
        (within ``budget_s`` and ``expansions_n``, default a click job's)."""
        p = self.params
        budget = p.plan_budget_s if budget_s is None else budget_s
        expansions = p.plan_expansions if expansions_n is None else expansions_n
        share = p.stand_plan_share
        stand = None
        left_n = expansions
        if self.stand_only:  # back to the target to stand there: all of it to that plan
            stand = yield from self._astar(node, pose, goal, budget, expansions, True, clock)
            return stand, stand
        if self.idle is not None:
            stand = yield from self._astar(node, pose, goal,
                                           budget * share.numerator / share.denominator,
                                           expansions * share.numerator // share.denominator,
                                           True, clock)
            left_n = expansions - stand.expanded
        left = max(budget - clock(), p.quick_min_share * budget)
        if self.scene is not None and not (stand is not None and stand.reached):
            # in a room, half of what is left, so that a plan to a waypoint can follow
            quick = yield from self._astar(node, pose, goal, left / 2, max(1, left_n // 2),
                                           False, clock)
            if not quick.reached:
                via = yield from self._waypoint_plan(node, pose, goal, clock, left_n, budget)
                if via is not None:
                    return via, via
            return stand, quick
        quick = yield from self._astar(node, pose, goal, left, left_n, False, clock)
        return stand, quick

    def _waypoint_plan(self, node: int, pose: np.ndarray, goal: np.ndarray,
                       clock: SliceClock, expansions: int, budget_s: float
                       ) -> Generator[None, None, Any]:
        """In a room, when no plan reaches the target in its budget: a plan to the
        waypoint :data:`WAYPOINT_M` along the way round the walls, taken as if complete (it
        is followed, and refined or planned again from its end) with an unknown arrival.
        Returns that plan, or None if it does not reach the waypoint either."""
        w = self.walking
        if w is None or not np.array_equal(w.target, goal):
            return None
        x, z = float(pose[1]), float(pose[2])
        for _ in range(round(WAYPOINT_M / CARROT_M)):
            x, z = w.carrot(x, z)
        if math.hypot(x - goal[0], z - goal[1]) < 1e-9:
            return None  # the waypoint is the target itself: nothing more to try
        p = self.params
        left = max(budget_s - clock(), p.quick_min_share * budget_s)
        via = yield from planner.plan_iter(
            self.graph, node, pose, np.array([x, z]),
            radius=p.arrive_radius_m * p.plan_radius_share, weights=self._weights,
            budget_s=left, max_expansions=max(1, expansions // 2), clock=clock,
            walking=None, **self._grids(pose),
        )
        if not via.reached:
            return None
        self.waypoint = (x, z)
        return via

    def _grids(self, pose: np.ndarray) -> dict:
        """The obstacle grids of a plan from ``pose``, as keyword arguments of
        :func:`motiongraph.runtime.planner.plan_iter` (none without a room; see
        :func:`motiongraph.runtime.obstacles.planning_grids`)."""
        if self.scene is None:
            return {}
        grid, first = planning_grids(self.scene, float(pose[1]), float(pose[2]))
        return {"obstacles": grid, "first_obstacles": first}

    def _astar(self, node: int, pose: np.ndarray, goal: np.ndarray, budget_s: float,
               expansions: int, stand: bool, clock: SliceClock
               ) -> Generator[None, None, Any]:
        """:func:`motiongraph.runtime.planner.plan_iter` from ``node`` at ``pose`` to
        ``goal``, ending on the standing loop when ``stand``."""
        return planner.plan_iter(
            self.graph, node, pose, goal,
            radius=self.params.arrive_radius_m * self.params.plan_radius_share,
            weights=self._weights, budget_s=budget_s, max_expansions=max(1, expansions),
            clock=clock, finish=self.idle if stand else None,
            walking=self.walking, turning=self.turning, **self._grids(pose),
        )

    # -- adoption --------------------------------------------------------------------------
    def _adopt_click(self, stand: Any, quick: Any, job: PlanJob, remaining: list[int]) -> None:
        """Take the plan that ends standing, unless the quickest walk through the target
        arrives more than ``stand_delay_s`` sooner (or only one of them arrives). In a room
        a plan that does not end standing (a walk through the target, or to a waypoint) is
        taken only if the character can still stop clear of the obstacles after it: a walk
        through a target near a wall would otherwise carry it into the wall."""
        via = self.waypoint
        self.waypoint = None
        stands = stand is not None and stand.reached
        result = quick
        if stands and not (
            quick.reached
            and stand.arrive_time_s > quick.arrive_time_s + self.params.stand_delay_s
        ):
            result = stand
        if self._adopt_goto(result, job, remaining):
            return
        if result is quick and quick.reached and not self._stops_clear(
                remaining + list(quick.edges)):
            result = stand if stands else None
            via = None
        if result is None:
            self.complete = False
            return  # seek meanwhile; A* again after plan_interval_s
        self.complete = bool(result.reached)
        if not result.reached:
            return  # seek meanwhile; A* again after plan_interval_s
        self.playhead.queue = remaining + list(result.edges)
        if via is not None:
            # a plan to a waypoint on the way round the walls: followed like a complete
            # plan, then planned on from its end; any refinement that arrives is better
            self.eta = math.inf
            self.ends_standing = False
            self.optimal = False
            self.via = via
            return
        self.via = None
        self.eta = job.eta_base + float(result.arrive_time_s)
        self.ends_standing = result is stand
        # a quick plan is refined until a standing one is found (or it arrives)
        self.optimal = bool(result.optimal) and (self.ends_standing or self.idle is None)

    def _adopt_goto(self, result: Any, job: PlanJob, remaining: list[int]) -> bool:
        """control="hybrid": roll the go-to policy out from where the click's plan starts
        and take its walk when it arrives (first within the radius, standing there after)
        no later than A*'s plan (or A* found none); A* then refines it as it refines its
        own plans. Returns whether it was taken."""
        if (self.goto is None or self.params.control != "hybrid" or job.pose is None
                or job.target is None or not self.goto.in_reach(job.pose, job.target)):
            return False
        t0 = time.perf_counter()
        walk = self.goto.walk(job.node, job.pose, job.target)
        self.telemetry.search_ms += (time.perf_counter() - t0) * 1e3
        if not walk.stands or (result is not None and result.reached
                               and walk.arrive_time_s > result.arrive_time_s):
            return False
        self.playhead.queue = remaining + list(walk.edges)
        self.complete = self.ends_standing = True
        # A*'s refinements go on unless its plan was proven optimal: a first plan on a
        # budget is often a second or more later than what A* finds from nearer, and a
        # separate A* run, refining, then arrives before the policy's walk
        self.optimal = result is not None and bool(result.reached and result.optimal)
        self.via = None
        self.eta = job.eta_base + walk.arrive_time_s
        return True

    def _stops_clear(self, walk: list[int]) -> bool:
        """Whether, after ``walk`` (queued from where the edge playing ends), the way into
        the standing loop is clear of the room's obstacles (True without a room or a loop).
        """
        if self.scene is None or self.idle is None or not walk:
            return True
        _, pose = self.playhead.end_state()
        dst = self.graph.arrays["edge_dst"]
        rest = walk + self.idle.route(dst, int(dst[walk[-1]]))
        return not walk_hits(fallback_grid(self.scene), self.graph, pose, rest)

    def _adopt_refinement(self, result: Any, job: PlanJob, remaining: list[int]) -> None:
        if not result.reached:
            return
        eta = job.eta_base + float(result.arrive_time_s)
        if self.idle is not None and not self.ends_standing:
            # walking through the target so far: stand there instead if that is not
            # much later
            if eta <= self.eta + self.params.stand_delay_s:
                self.playhead.queue = remaining + list(result.edges)
                self.eta = eta
                self.ends_standing = True
                self.optimal = bool(result.optimal)
            return
        if eta < self.eta - self.params.refine_gain_s:
            self.playhead.queue = remaining + list(result.edges)
            self.eta = eta
            self.via = None
        self.optimal = self.optimal or bool(result.optimal)
