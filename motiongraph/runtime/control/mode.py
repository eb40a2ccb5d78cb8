"""The mode stage: what the character is doing, and every change of it.

The mode is one of :class:`Mode`. It is read off three sub-states, each named for what it
remembers, because a few of them outlive a change of mode and the controller honours them
afterwards:

- ``goal`` — a floor target to go to (GOING while set). A click sets it; steering keys
  and arriving clear it.
- ``jump`` — a Space press whose jump edge has not been reached (JUMPING, or pending
  during GOING: a walk that passes a jump edge then takes it, and after arriving the
  character goes to jump).
- ``action`` — an action key (ACTING): the quickest route into that action's edges, which
  are played (and steered among) while the key is held; a tap is latched until the action
  has played. Letting go sets ``returning``: the quickest route back to walking.
- ``idle`` — stopping and standing: :attr:`Idle.STOPPING` on the way into the standing
  loop, :attr:`Idle.STOOD` once "standing" is announced. It can outlast a pending jump
  (the character stands again after it) and, when the keys are let go on the tick after a
  click made while they were held, run under a goal.

A goal goes before a jump, a jump before an action, and an action before standing:
:attr:`ModeStage.mode`.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from motiongraph.runtime.control.actions import ActionRoutes
from motiongraph.runtime.control.intent import Intent, Reading
from motiongraph.runtime.control.planning import PlanScheduler
from motiongraph.runtime.control.playhead import Playhead
from motiongraph.runtime.control.posing import Pose
from motiongraph.runtime.control.telemetry import Telemetry
from motiongraph.runtime.idle import IdleRoutes
from motiongraph.runtime.playback import PlacedEdge
from motiongraph.scene.floormap import FloorMap

#: After walking through a click's target on a plan that does not end standing, plans that
#: come back to stand there are tried for this long before the character stops where it
#: is, seconds.
COME_BACK_S = 5.0
#: A jump taken while steering plays its clip's own jump edges on for up to this long after
#: its first flight edge starts (the flights of the bundled jumps last 0.5 to 0.65 s, and
#: the landing a few tenths more), seconds.
LANDING_S = 1.0


class Mode(enum.Enum):
    """What the character is doing."""

    STEERING = "steering"  # walking (or running) where the arrow keys point
    GOING = "going"  # to a clicked floor point
    JUMPING = "jumping"  # on the way to a jump edge, for a Space press
    ACTING = "acting"  # on the way into, or playing, an action's edges (its key held)
    STOPPING = "stopping"  # on the way into the standing loop
    STANDING = "standing"  # in the standing loop ("standing" announced)


class Idle(enum.Enum):
    """The standing sub-state."""

    OFF = "off"
    STOPPING = "stopping"
    STOOD = "stood"


@dataclass
class Goal:
    """A floor target (x, z metres), whether "arrived" was announced for it, and when the
    character, having walked through it on a plan that did not end standing, began to come
    back to stand there (seconds; None: not coming back)."""

    point: tuple[float, float]
    arrived: bool = False
    back_t: float | None = None


@dataclass(frozen=True)
class JumpRequest:
    """A Space press not yet jumped; ``stand_after``: land into standing again (a jump
    from standing, or with no arrow held when letting go stops)."""

    stand_after: bool


@dataclass
class ActionRequest:
    """An action key's request.

    Attributes
    ----------
    index : int
        The action (0 for key "1").
    label : int
        Its label index in the graph.
    held : bool
        The key is still held.
    reached : bool
        One of the action's edges has started.
    """

    index: int
    label: int
    held: bool = True
    reached: bool = False


class ModeStage:
    """Holds the mode and makes its transitions.

    Parameters
    ----------
    playhead : Playhead
        Its queue is cleared or set to the way into the standing loop on a change of mode.
    scheduler : PlanScheduler
        Told of new targets.
    idle : IdleRoutes or None
        The standing loop (None: the graph cannot stand still).
    routes : ActionRoutes
    telemetry : Telemetry
        Receives the events "target", "arrived", "standing" and "jump".
    stop_on_release : bool
    arrive_radius_m : float
    action_labels : sequence of int
        Label index of each action key's action (key "1" first).
    scene : FloorMap, optional
        The room: a click on or inside an obstacle (grown by the body radius) goes to the
        nearest free point the character can walk to, and a click it cannot walk to is
        refused; both say so in the messages.
    """

    def __init__(self, playhead: Playhead, scheduler: PlanScheduler, idle: IdleRoutes | None,
                 routes: ActionRoutes, telemetry: Telemetry, stop_on_release: bool,
                 arrive_radius_m: float, action_labels: tuple[int, ...] = (),
                 scene: FloorMap | None = None) -> None:
        self.playhead = playhead
        self.scheduler = scheduler
        self.idle_routes = idle
        self.routes = routes
        self.telemetry = telemetry
        self.stop_on_release = stop_on_release
        self.arrive_radius_m = arrive_radius_m
        self.action_labels = tuple(action_labels)
        self.scene = scene
        graph = playhead.graph
        self._locomotion = {graph.label_index(n) for n in ("walk", "run")} - {None}
        self.goal: Goal | None = None
        self.jump: JumpRequest | None = None
        #: the tick's click was refused (it cannot be walked to)
        self.click_refused = False
        self.action: ActionRequest | None = None
        #: an action was let go and walking has not started again yet
        self.returning = False
        #: a jump taken while steering plays its own clip on until this time (seconds), so
        #: that the flight and the landing are not cut short by a cheaper way back to walking
        self.landing_until = -math.inf
        self.idle = Idle.OFF

    @property
    def mode(self) -> Mode:
        """The mode: a goal goes before a jump, a jump before an action, an action
        before standing."""
        if self.goal is not None:
            return Mode.GOING
        if self.jump is not None:
            return Mode.JUMPING
        if self.action is not None:
            return Mode.ACTING
        if self.idle is Idle.STOOD:
            return Mode.STANDING
        if self.idle is Idle.STOPPING:
            return Mode.STOPPING
        return Mode.STEERING

    def on_loop(self) -> bool:
        """Whether the edge playing is on the standing loop."""
        return self.idle_routes is not None and bool(
            self.idle_routes.edge[self.playhead.segment.edge])

    @property
    def standing(self) -> bool:
        """Stopping or standing, and in the standing loop now."""
        return self.idle is not Idle.OFF and self.on_loop()

    # -- transitions -----------------------------------------------------------------------
    def on_input(self, reading: Reading, now: float) -> None:
        """The changes a tick's input makes: Space asks for a jump, arrows steer (letting
        them go stops, with ``stop_on_release``), a click sets a goal."""
        if reading.space_pressed:
            self.jump = JumpRequest(self.idle_routes is not None and (
                self.idle is not Idle.OFF
                or (self.stop_on_release and not reading.arrows_held)))
            self.idle = Idle.OFF
            self.playhead.queue.clear()
        self._on_action_keys(reading)
        if reading.steering:
            self.goal = None
            if self.idle is not Idle.OFF:
                self.idle = Idle.OFF
                self.playhead.queue.clear()
        elif (reading.released and self.stop_on_release and self.idle_routes is not None
              and self.action is None):
            self.stand()
        click = reading.click
        if click is not None and self.scene is not None:
            click = self._free_target(click)
        self.click_refused = reading.click is not None and click is None
        if click is not None:
            self.goal = Goal(click)
            self.scheduler.new_goal()
            self.idle = Idle.OFF
            self.playhead.queue.clear()
            self.telemetry.event(now, "target")

    def _free_target(self, click: tuple[float, float]) -> tuple[float, float] | None:
        """Where a click in a room sends the character: the click itself when the body can
        stand there and walk to it; the nearest free point it can walk to when the click is
        on or inside an obstacle; None (with a message) when it cannot walk there."""
        scene = self.scene
        assert scene is not None
        _, pose = self.playhead.end_state()
        here = np.array([pose[1], pose[2]])
        if scene.component(here)[()] == 0:  # brushing an obstacle: its nearest free floor
            near = scene.nearest_free(here)
            if near is None:
                self.telemetry.messages.append("no floor here is free of the obstacles: "
                                               "the click is ignored")
                return None
            here = near
        point = np.asarray(click, dtype=np.float64)
        where = f"({point[0]:.2f}, {point[1]:.2f})"
        if scene.clearance(point) < scene.radius:
            free = scene.nearest_free(point, reachable_from=here)
            if free is None:
                self.telemetry.messages.append(
                    f"the click at {where} is inside an obstacle and no free floor near it "
                    "can be reached: staying")
                return None
            self.telemetry.messages.append(
                f"the click at {where} is on an obstacle: going to the nearest free point "
                f"({free[0]:.2f}, {free[1]:.2f})")
            return (float(free[0]), float(free[1]))
        if not scene.connected(here, point):
            self.telemetry.messages.append(
                f"the click at {where} cannot be reached from here: staying")
            return None
        return (float(point[0]), float(point[1]))

    def _on_action_keys(self, reading: Reading) -> None:
        """An action key pressed starts its action (and drops a goal or a stop); letting
        it go ends the action once it has played, and walking resumes."""
        if reading.action_pressed is not None:
            i = reading.action_pressed
            self.action = ActionRequest(i, self.action_labels[i])
            self.returning = False
            self.goal = None
            self.idle = Idle.OFF
            self.playhead.queue.clear()
        act = self.action
        if act is not None and act.held and reading.action_held != act.index:
            act.held = False
            if act.reached:
                self.end_action()

    def end_action(self) -> None:
        """The action is over: walk again by the quickest route."""
        self.action = None
        self.returning = True
        self.playhead.queue.clear()

    def stand(self) -> None:
        """Stop and stand: take the quickest way into the standing loop, then idle in it
        until a key, a click or Space."""
        self.idle = Idle.STOPPING
        self.jump = None
        node, _ = self.playhead.end_state()
        self.playhead.queue = self.idle_routes.route(
            np.asarray(self.playhead.graph.arrays["edge_dst"]), node)

    def on_edge_started(self, segment: PlacedEdge, steering: bool, now: float) -> None:
        """A new edge plays: a jump edge fulfils a pending jump ("jump"), and the character
        then stands if the jump asked for it and nothing else is wanted."""
        act = self.action
        label = int(self.playhead.graph.arrays["edge_label"][segment.edge])
        if act is not None and not act.reached and label == act.label:
            act.reached = True
            self.telemetry.event(now, "action")
        if self.returning and label in self._locomotion:
            self.returning = False
        if self.jump is not None and self.routes.jump_edges[segment.edge]:
            stand_after = self.jump.stand_after
            self.jump = None
            self.telemetry.event(now, "jump")
            if stand_after and not steering and self.goal is None:
                self.stand()
            else:
                self.landing_until = now + LANDING_S

    def check_arrival(self, pose: Pose, intent: Intent, now: float) -> None:
        """Click-to-go: "arrived" when the root first comes within the radius; with a plan
        that ends standing, the goal is done when it has run out on the standing loop.
        A plan that walks through the target (it arrives much sooner than any plan found
        that stands there) is followed by plans that come back to stand there, for up to
        :data:`COME_BACK_S`; failing that, and on a graph that cannot stand, the goal is
        done at arrival and the character stops where the graph can stand."""
        goal = self.goal
        if goal is None:
            return
        d = math.hypot(pose.root[0] - goal.point[0], pose.root[2] - goal.point[1])
        if d <= self.arrive_radius_m and not goal.arrived:
            goal.arrived = True
            self.telemetry.event(now, "arrived")
        sched = self.scheduler
        # a plan that ends standing is done when it has run out on the standing loop (not
        # when it passes over a loop edge, nor at the click of a character standing there)
        if sched.ends_standing and sched.complete:
            done = not self.playhead.queue and self.on_loop()
        elif goal.back_t is not None:
            done = now - goal.back_t > COME_BACK_S
        else:
            done = goal.arrived
            if done and self.idle_routes is not None:
                # walked through: come back and stand there (A* plans that end standing)
                goal.back_t = now
                sched.new_goal(stand_only=True)
                done = False
        if not done:
            return
        intent.hold(pose.heading)
        self.goal = None
        sched.ends_standing = False
        if self.idle_routes is not None:
            if self.on_loop():
                self.idle = Idle.STOPPING
                self.playhead.queue.clear()
            else:
                self.stand()
        else:
            self.playhead.queue.clear()

    def announce_standing(self, now: float) -> None:
        """"standing", once per stop, when the stopping character reaches the loop."""
        if self.idle is Idle.STOPPING and self.on_loop():
            self.idle = Idle.STOOD
            self.telemetry.event(now, "standing")
