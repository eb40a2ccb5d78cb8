"""The navigation stage: which edges to queue in each mode.

Steering searches by branch-and-bound (:func:`motiongraph.runtime.search.steer_search`)
toward the wanted heading every ``replan_interval_s``; going to a point plans by A* (see
:mod:`motiongraph.runtime.control.planning`) and, while A* has only partial plans, seeks
along the ray to the target, unless the baked go-to policy drives it (a look-up a node;
:mod:`motiongraph.runtime.gotopolicy`); a jump, a run, and walking again after a run follow a
precomputed route to their edges; an action key follows the quickest route to its action's
edges and then steers among them while held (a tap plays the action to its end), and walking
resumes by the quickest route when it is let go; stopping follows the way into the standing
loop and then loops in it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from motiongraph.core.graphschema import CLIP
from motiongraph.runtime import search
from motiongraph.runtime.control.actions import LOCOMOTION_LABELS, ActionRoutes, follow
from motiongraph.runtime.control.intent import Intent
from motiongraph.runtime.control.mode import Mode, ModeStage
from motiongraph.runtime.control.params import ControllerParams
from motiongraph.runtime.control.planning import PlanScheduler
from motiongraph.runtime.control.playhead import Playhead
from motiongraph.runtime.control.steerpolicy import PolicySteering
from motiongraph.runtime.control.telemetry import Telemetry
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.obstacles import (
    CLEAREST_AHEAD_S,
    clearest_walk,
    fallback_grid,
    walk_hits,
)
from motiongraph.scene.floormap import FloorMap


class Navigator:
    """Fills the playhead's queue for the mode.

    Parameters
    ----------
    graph : MotionGraph
    params : ControllerParams
    playhead, scheduler, mode, intent, telemetry
        The stages it reads and fills.
    routes : ActionRoutes
    clock : callable() -> float
        Wall clock for the steering search's budget, seconds.
    scene : FloorMap, optional
        The room: steering and seeking take only walks clear of its obstacles (stopping
        when none is), and a route (Shift's run, the walk back, a jump's) that would cross
        one is steered instead.
    """

    def __init__(self, graph: MotionGraph, params: ControllerParams, playhead: Playhead,
                 scheduler: PlanScheduler, mode: ModeStage, intent: Intent,
                 telemetry: Telemetry, routes: ActionRoutes,
                 clock: Callable[[], float], scene: FloorMap | None = None) -> None:
        self.graph = graph
        self.scene = scene
        self._a = graph.arrays
        self.params = params
        self.playhead = playhead
        self.scheduler = scheduler
        self.mode = mode
        self.intent = intent
        self.telemetry = telemetry
        self.routes = routes
        self.clock = clock
        self._run = graph.label_index("run")
        self._walk = graph.label_index("walk")
        self._jump = graph.label_index("jump")
        #: label indices of the action keys' actions and other labels that are not
        #: locomotion (sneak, hop, crouch, …)
        self._actions = {i for i, n in enumerate(graph.labels)
                         if n not in LOCOMOTION_LABELS and n != "other"}
        #: when steering (or seeking) last searched, seconds
        self.last_search_t = -1e9
        #: the graph's baked steering policies, unless the controller only searches
        self.policy = PolicySteering(graph) if params.control != "search" else None

    def wanted_heading(self) -> float | None:
        """Wanted heading (radians) while steering (or steering an action), else None."""
        mode = self.mode.mode
        if mode is Mode.STEERING or (mode is Mode.ACTING and self.intent.steering):
            return self.intent.wanted_heading()
        return None

    # -- each tick -------------------------------------------------------------------------
    def decide(self) -> None:
        """Search or plan if the mode asks for it this tick."""
        now = self.playhead.tick.now
        p, sched, queue = self.params, self.scheduler, self.playhead.queue
        due = now - self.last_search_t >= p.replan_interval_s
        settled = self.intent.settled(now)
        goal = self.mode.goal
        if goal is None:
            sched.drop()
        planning = sched.job is not None
        mode = self.mode.mode
        if mode is Mode.GOING:
            if sched.drives(goal.point):
                if not queue or due:
                    sched.goto_step(goal.point)
                    self.last_search_t = now
            elif planning:
                sched.run_tick()
            elif not queue and sched.ends_standing and sched.complete:
                pass  # the plan has walked into the standing loop; it stands next edge
            elif not queue or settled or (due and not sched.complete):
                self.plan()
            elif not sched.optimal and now - sched.last_astar_t >= p.plan_interval_s:
                sched.refine(goal.point)
        elif mode is Mode.JUMPING:
            if not queue:
                self._route_to_jump()
        elif mode is Mode.ACTING:
            self._act(due or settled or not queue)
        elif mode in (Mode.STOPPING, Mode.STANDING):
            pass  # the queue holds the way into the standing loop; next_edge loops in it
        elif self._landing_edge(self.playhead.end_state()[0]) is not None:
            self.playhead.queue.clear()  # the jump plays on to its landing (next_edge)
        elif self._wants_run_route():
            node, _ = self.playhead.end_state()
            self.playhead.queue = follow(self.graph, self.routes.run_hops, node, self._run,
                                         p.max_route_edges)
            self.last_search_t = now
            self._steer_if_blocked()
        elif self._wants_walk_route():
            node, _ = self.playhead.end_state()
            self.playhead.queue = follow(self.graph, self.routes.walk_hops, node, self._walk,
                                         p.max_route_edges)
            self.last_search_t = now
            self._steer_if_blocked()
        elif self.mode.returning:
            self._return_to_walking()
        elif self._walking_back() and not self._queue_blocked():
            pass  # steering would trade the route back to walking for more running
        elif due or settled or not queue or self._queue_blocked():
            self.steer()
        if settled and not planning:
            self.intent.pending = False  # (a change during a plan is taken up after it)

    def next_edge(self) -> int:
        """The edge to play when the one playing ends (the playhead is still on it)."""
        a = self._a
        ph, sched, mode = self.playhead, self.scheduler, self.mode
        node = int(a["edge_dst"][ph.segment.edge])
        while ph.queue and int(a["edge_src"][ph.queue[0]]) != node:
            ph.queue.clear()
        if sched.job is not None and sched.prefix_left(sched.job) == []:
            sched.run(math.inf)  # its plan starts here: finish it now
        if (not ph.queue and mode.goal is not None and sched.ends_standing
                and sched.complete and mode.idle_routes.node[node]
                and (sched.goto_stop or not sched.driving)):
            e = self._idle_edge(node)  # a plan that ends standing has arrived: stand
            if e is not None:
                return e
        if not ph.queue and mode.mode is Mode.STEERING:
            e = self._landing_edge(node)
            if e is not None:
                return e
        if not ph.queue:
            now_mode = mode.mode
            if now_mode is Mode.GOING:
                self.plan(urgent=True)
            elif now_mode is Mode.JUMPING:
                self._route_to_jump()
            elif now_mode is Mode.ACTING:
                self._act(True)
            elif now_mode in (Mode.STOPPING, Mode.STANDING):
                e = self._idle_edge(node)
                if e is not None:
                    return e
                ph.queue = mode.idle_routes.route(np.asarray(a["edge_dst"]), node)
            if not ph.queue and mode.mode is Mode.STEERING:
                if mode.returning:
                    self._return_to_walking()
                if not ph.queue:
                    self.steer()
        if ph.queue and int(a["edge_src"][ph.queue[0]]) == node:
            return ph.queue.pop(0)
        # never freeze: any exit will do (every node has one after pruning)
        out = self.graph.out_edges(node)
        clip = [e for e in out if a["edge_kind"][e] == CLIP]
        return int(clip[0] if clip else out[0])

    # -- searches --------------------------------------------------------------------------
    def _weights(self, action: int | None = None,
                 running: bool | None = None) -> search.SearchWeights:
        """The steering search's weights: for walking or running as Shift says (or as
        ``running`` says), or for steering an action (label index ``action``)."""
        p = self.params
        if running is None:
            running = self.intent.running
        if action is None:
            label_cost = search.steering_label_costs(self.graph.labels, run=running,
                                                     cost=p.steer_label_cost)
            # with Shift held a way out into walking is no way to turn (nor, without it, a
            # way into running), and a bridge into a jump's takeoff or an action is never
            # a way to follow the wanted direction: Space and the action keys take those
            changes_gait = self._actions | {self._jump,
                                            self._walk if running else self._run}
            label_cost = tuple(p.steer_gait_cost if i in changes_gait else c
                               for i, c in enumerate(label_cost))
        else:  # every label but the action's is priced
            label_cost = tuple(0.0 if i == action else p.steer_label_cost
                               for i in range(len(self.graph.labels)))
        return search.SearchWeights(
            transition_weight=p.transition_weight,
            label_cost=label_cost,
            horizon_s=p.horizon_s,
            budget_s=p.search_budget_s,
            max_expansions=p.max_expansions,
            heading_weight=p.heading_weight,
        )

    def steer(self, action: int | None = None) -> None:
        """Branch-and-bound toward the wanted heading from where the edge playing ends,
        keeping the queued walk if nothing better is found; ``action``: a label index whose
        edges are the only ones not priced."""
        node, pose = self.playhead.end_state()
        wanted = self.wanted_heading()
        if self._policy_steer(node, pose, wanted if wanted is not None else pose[0],
                              self._weights(action)):
            return
        t0 = time.perf_counter()
        queue = self.playhead.queue
        queued = bool(queue) and int(self._a["edge_src"][queue[0]]) == node
        incumbent = queue if queued else ()
        result = search.steer_search(
            self.graph, node, pose, wanted if wanted is not None else pose[0],
            weights=self._weights(action), clock=self.clock, incumbent=incumbent,
            scene=self.scene,
        )
        if (self.scene is not None and not result.complete and action is None
                and self.intent.running):
            # no clear run within the horizon: slowing to a walk may turn away in time
            slower = search.steer_search(
                self.graph, node, pose, wanted if wanted is not None else pose[0],
                weights=self._weights(running=False), clock=self.clock, scene=self.scene)
            if slower.complete:
                result = slower
        self.telemetry.search_ms += (time.perf_counter() - t0) * 1e3
        self.last_search_t = self.playhead.tick.now
        if self.scene is not None and not result.complete:
            self.playhead.queue = self._stop_or(node, pose, list(result.edges))
        elif result.edges:
            self.playhead.queue = list(result.edges)

    def plan(self, urgent: bool = False) -> None:
        """A* to the goal; where A* only finds a partial plan within its budget, steer
        toward the goal by branch-and-bound instead, and plan again soon. ``urgent``: the
        plan is needed now (the edge playing ends this tick)."""
        ph, sched, now = self.playhead, self.scheduler, self.playhead.tick.now
        if sched.drives(self.mode.goal.point):
            sched.goto_step(self.mode.goal.point)  # the go-to policy: a look-up a node
            self.last_search_t = now
            return
        node, pose = ph.end_state()
        t0 = time.perf_counter()
        target = np.array(self.mode.goal.point)
        reached = False
        edges: list[int] = []
        # (an empty queue does not lift the gate: after an A* that found only a partial
        # plan, the edge playing may end before anything is queued, and a second A* at
        # once would plan twice in one tick; seeking fills the queue instead)
        gated = not (now - sched.last_astar_t >= self.params.plan_interval_s or sched.fresh)
        if gated and sched.complete and ph.queue:
            return  # a complete A* plan is being followed: keep it (and refine it)
        if not gated:
            # A* at most once per plan_interval_s while it only finds partial plans: a plan
            # that ends standing at the target and the quickest walk through it, from where
            # the edge playing ends, spread over the ticks left on that edge
            sched.last_astar_t = now
            sched.fresh = False
            sched.complete = False
            self.telemetry.search_ms += (time.perf_counter() - t0) * 1e3
            sched.start("click", [], self.mode.goal.point)
            sched.run(math.inf if urgent else sched.click_slice())  # adds its own time
            if sched.job is not None:
                return  # planning goes on next tick; the edge playing goes on meanwhile
            t0 = time.perf_counter()
            reached = sched.complete
            edges = list(ph.queue)
        sched.complete = reached
        if not reached and sched.hold(self.mode.goal.point):
            self.telemetry.search_ms += (time.perf_counter() - t0) * 1e3
            self.last_search_t = now
            return  # in a room: stand, and plan on from where the standing ends
        if not reached:
            # seek: steer along the ray toward the target, searched again every tick period
            toward = sched.seek_heading(pose, target)  # round a room's walls
            if self._policy_steer(node, pose, toward, self._weights()):
                return
            found = search.steer_search(
                self.graph, node, pose, toward, weights=self._weights(), clock=self.clock,
                scene=self.scene,
            )
            edges = list(found.edges)
            if self.scene is not None and not found.complete:
                edges = self._stop_or(node, pose, edges)
        self.telemetry.search_ms += (time.perf_counter() - t0) * 1e3
        self.last_search_t = now
        ph.queue = edges

    def _policy_steer(self, node: int, pose: np.ndarray, heading: float,
                      weights: search.SearchWeights) -> bool:
        """Steer toward ``heading`` (radians) by the baked policy ("policy"), or by the
        search starting from the policy's walk ("hybrid"); False (nothing done) when the
        controller only searches, no policy was baked for ``weights``, or in a room: the
        policy knows no obstacles, so there the search, which tests every walk against
        them, steers."""
        if self.policy is None or self.scene is not None:
            return False
        t0 = time.perf_counter()
        hybrid = self.params.control == "hybrid"
        # the policy chooses again at every node, so it queues only the edges the playhead
        # prepares ahead (the search gets the whole horizon as its incumbent)
        walk = self.policy.walk(node, float(pose[0]), heading, weights,
                                64 if hybrid else self.params.prefetch_edges + 1)
        if walk is None:
            return False
        if hybrid:
            found = search.steer_search(self.graph, node, pose, heading, weights=weights,
                                        clock=self.clock, incumbent=walk)
            walk = list(found.edges) or walk
        self.telemetry.search_ms += (time.perf_counter() - t0) * 1e3
        self.last_search_t = self.playhead.tick.now
        self.playhead.queue = walk
        return True

    # -- routes ----------------------------------------------------------------------------
    def _route_to_jump(self) -> None:
        """Follow the quickest route to a jump edge (precomputed hops), then take it."""
        node, _ = self.playhead.end_state()
        self.playhead.queue = follow(self.graph, self.routes.jump_hops, node,
                                     self.routes.jump_edges, self.params.max_route_edges)
        self._steer_if_blocked()

    def _act(self, search_due: bool) -> None:
        """ACTING: follow the quickest route into the action's edges; once there, steer
        among them while the key is held, or play the action on to its end after a tap."""
        act = self.mode.action
        a, ph = self._a, self.playhead
        label = act.label
        on = int(a["edge_label"][ph.segment.edge]) == label
        queued = any(int(a["edge_label"][e]) == label for e in ph.queue)
        if not act.reached or not (on or queued):
            if not queued:
                node, _ = ph.end_state()
                ph.queue = follow(self.graph, self.routes.hops_to(self.graph, label), node,
                                  label, self.params.max_route_edges)
                self.last_search_t = ph.tick.now
            return
        if not act.held:
            # after a tap: the action's own clip goes on while it lasts, then walking
            if not ph.queue:
                node, _ = ph.end_state()
                go_on = [int(e) for e in self.graph.out_edges(node)
                         if a["edge_kind"][e] == CLIP and int(a["edge_label"][e]) == label]
                if go_on:
                    ph.queue = go_on[:1]
                else:
                    self.mode.end_action()
            return
        if search_due:
            self.steer(action=label)

    def _return_to_walking(self) -> None:
        """After an action: the quickest route back to a walk edge (a run edge with Shift
        held); the mode stage ends ``returning`` when one starts."""
        label, hops = ((self._run, self.routes.run_hops) if self.intent.running
                       else (self._walk, self.routes.walk_hops))
        if label is None:
            self.mode.returning = False
            return
        a, ph = self._a, self.playhead
        if any(int(a["edge_label"][e]) == label for e in ph.queue):
            return
        node, _ = ph.end_state()
        ph.queue = follow(self.graph, hops, node, label, self.params.max_route_edges)
        self.last_search_t = ph.tick.now
        self._steer_if_blocked()

    # -- the room --------------------------------------------------------------------------
    def _steer_if_blocked(self) -> None:
        """In a room, a route just queued that would cross an obstacle is steered instead."""
        if self._queue_blocked():
            self.steer()

    def _queue_blocked(self) -> bool:
        """In a room, whether the queued walk, placed where the edge playing now ends (the
        heading assist may have turned it), would cross an obstacle: steer again at once."""
        if self.scene is None or not self.playhead.queue:
            return False
        _, pose = self.playhead.end_state()
        queue = list(self.playhead.queue)
        idle = self.mode.idle_routes
        if idle is not None:
            # and the way into standing after it, as steering's own walks keep clear: a
            # route that runs up to a wall leaves no way to stop or turn before it
            dst = np.asarray(self._a["edge_dst"])
            queue += idle.route(dst, int(dst[queue[-1]]))
        return walk_hits(fallback_grid(self.scene), self.graph, pose, queue)

    def _stop_or(self, node: int, pose: np.ndarray, partial: list[int]) -> list[int]:
        """Every walk within the horizon collides: the rest of the queued walk and its way
        into the standing loop (steering made that walk so that this way is clear), else
        the way into the loop from here if it is clear, else whichever of that way, the
        longest partial walk and the single edges from here keeps clearest of the
        obstacles over the next moments (a search is made again before they are up)."""
        idle = self.mode.idle_routes
        dst = np.asarray(self._a["edge_dst"])
        grid = fallback_grid(self.scene)
        queue = list(self.playhead.queue)
        if idle is not None and queue and int(self._a["edge_src"][queue[0]]) == node:
            rest = queue + idle.route(dst, int(dst[queue[-1]]))
            if not walk_hits(grid, self.graph, pose, rest):
                return rest
        stop = [] if idle is None else idle.route(dst, node)
        if stop and not walk_hits(grid, self.graph, pose, stop):
            return stop
        # single edges: of locomotion and standing, not into a jump or an action (a hop in
        # place keeps clear of the wall but is no answer to an arrow key), unless none is
        label = self._a["edge_label"]
        out = [int(e) for e in self.graph.out_edges(node)]
        not_locomotion = self._actions | {self._jump}
        plain = [e for e in out if int(label[e]) not in not_locomotion]
        # each way out is judged with its clip played on after it for as long as the
        # comparison looks ahead: an edge of a frame or two is clear by itself however
        # close the wall ahead is
        walks = [w for w in (stop, partial) if w] + [self._clip_on(e, CLEAREST_AHEAD_S)
                                                     for e in (plain or out)]
        return clearest_walk(self.scene, self.graph, pose, walks)

    def _clip_on(self, edge: int, seconds: float) -> list[int]:
        """``edge`` and, after it, the clip edges that play its destination's clip on, until
        the walk lasts ``seconds`` (or the clip ends)."""
        a = self._a
        walk, t = [edge], float(a["edge_duration"][edge])
        while t < seconds and len(walk) < 240:
            node = int(a["edge_dst"][walk[-1]])
            nxt = next((int(e) for e in self.graph.out_edges(node)
                        if a["edge_kind"][e] == CLIP), None)
            if nxt is None:
                break
            walk.append(nxt)
            t += float(a["edge_duration"][nxt])
        return walk

    def _landing_edge(self, node: int) -> int | None:
        """While a jump taken while steering plays on (:attr:`ModeStage.landing_until`), the
        jump clip's own next edge from ``node`` (a clip edge of the jump label), else None."""
        if self._jump is None or self.playhead.tick.now >= self.mode.landing_until:
            return None
        a = self._a
        for e in self.graph.out_edges(node):
            if a["edge_kind"][e] == CLIP and int(a["edge_label"][e]) == self._jump:
                return int(e)
        return None

    def _idle_edge(self, node: int) -> int | None:
        """The edge to stand on from a node of the standing loop: the clip goes on where
        it stands, else the cheapest standing transition."""
        a = self._a
        loop = self.mode.idle_routes.edge
        out = [int(e) for e in self.graph.out_edges(node) if loop[e]]
        if not out:
            return None
        return min(out, key=lambda e: (a["edge_kind"][e] != CLIP, float(a["edge_cost"][e]), e))

    def _wants_run_route(self) -> bool:
        """Shift is held but the character is not running and no run edge is planned: the
        run edges are farther than steering's horizon sees (few walk→run transitions)."""
        if not self.intent.running or self._run is None:
            return False
        a = self._a
        if a["edge_label"][self.playhead.segment.edge] == self._run:
            return False
        return not any(a["edge_label"][e] == self._run for e in self.playhead.queue)

    def _wants_walk_route(self) -> bool:
        """Shift is let go but the character runs on and no walk edge is planned: as for
        :meth:`_wants_run_route`, the few run→walk transitions lie beyond steering's
        horizon, so steering alone would keep running."""
        if self.intent.running or self._walk is None or self._run is None:
            return False
        a = self._a
        if a["edge_label"][self.playhead.segment.edge] != self._run:
            return False
        return not any(a["edge_label"][e] == self._walk for e in self.playhead.queue)

    def _walking_back(self) -> bool:
        """On the route back to walking: Shift is let go, a run (or the stop out of it)
        plays and a walk edge is queued."""
        if self.intent.running or self._walk is None or self._run is None:
            return False
        a = self._a
        if a["edge_label"][self.playhead.segment.edge] == self._walk:
            return False
        return any(a["edge_label"][e] == self._walk for e in self.playhead.queue)
