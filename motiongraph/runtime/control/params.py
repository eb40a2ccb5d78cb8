"""The controller's settings: every tuning constant of the runtime controller, checked.

Units: seconds, metres, degrees per second for the assist's rate; search costs in the units
of :mod:`motiongraph.runtime.search` (m²) and :mod:`motiongraph.runtime.planner` (seconds).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from fractions import Fraction

from motiongraph.runtime.inertialize import HALFLIFE_S

#: The blends a controller can play transitions with.
BLENDS = ("crossfade", "inertialize")
#: How steering chooses edges: the graph's baked policy (a table look-up), the
#: branch-and-bound search, or the search started from the policy's walk.
CONTROLS = ("policy", "search", "hybrid")


@dataclass(frozen=True)
class ControllerParams:
    """Controller settings, validated on construction.

    Attributes
    ----------
    replan_interval_s : float
        Steering searches again this often, seconds (Kovar commits the first part of a
        walk).
    settle_s : float
        Input counts as settled once the keys have not changed for this long, seconds; a
        settled change of input starts a new search at once instead of at the next
        ``replan_interval_s``.
    input_halflife_s : float
        Half-life of the spring that smooths the wanted velocity, seconds.
    arrive_radius_m : float
        Click-to-go succeeds when the root is this close to the target, metres.
    plan_radius_share : float
        A* aims at a circle of ``plan_radius_share · arrive_radius_m`` about the target, so
        that a plan's end lands inside the arrival radius with a margin (0 to 1).
    search_budget_s, plan_budget_s : float
        Time budgets of one steering search and of one click's A* plans, seconds.
    refine_budget_s : float
        Budget of the A* that refines a plan while walking it, seconds.
    plan_interval_s : float
        A* runs at most this often while it finds only partial plans, and a plan is
        refined at most this often, seconds.
    horizon_s : float
        Steering looks this far ahead, seconds (Kovar: 1 to 2 s). A longer horizon
        rewards gradual veers over quick turns.
    transition_weight : float
        Steering's weight of a transition's cost (metres RMS) against path error.
    steer_label_cost : float
        Steering's price of an unwanted label that does not change the gait (stop edges),
        m² per second of edge; see ``steer_gait_cost`` for the others.
    steer_gait_cost : float
        Steering's price of an edge that changes the gait the keys ask for, m² per second
        of edge: a walk edge while Shift is held, a run edge while it is not, and jump
        and action edges (Space and the action keys take those). High, so that running
        turns by running (a way out into walking, which the graph offers every half second
        of a run, turns tighter but drops the run), and a walk never takes a bridge into a
        jump's takeoff or a hop to follow the wanted direction.
    action_min_s : float
        A label becomes an action key's action (see
        :func:`motiongraph.runtime.control.actions.offered_actions`) with at least this
        many seconds of clip edges, seconds.
    plan_transition_weight : float
        A*'s price of a transition, seconds per metre of RMS transition cost.
    plan_label_cost_s : float
        A*'s price of a stop, stand or jump edge, seconds per second of edge (1: it counts
        twice its duration).
    plan_run_cost_s : float
        A*'s price of a run edge, seconds per second of edge: a click walks to a near
        target and runs only where that saves much (a run stops in 2 to 3 s and several
        metres, which a plan through the target does not count).
    plan_action_cost_s : float
        A*'s price of an edge of an action-key action (sneak, sprint, hop, …), seconds per
        second of edge: going to a point walks there.
    max_expansions, plan_expansions : int
        Largest node expansions of one steering search and of one click's A* plans.
    refine_expansions_div : int
        A refinement expands at most ``plan_expansions // refine_expansions_div`` nodes.
    stand_plan_share : Fraction
        Share of a click's budget and expansions given to the plan that ends standing; the
        quickest walk through the target has the rest (0 to 1, exclusive).
    quick_min_share : float
        The quickest walk gets at least this share of ``plan_budget_s``, however long the
        standing plan took (0 to 1).
    refine_gain_s : float
        A refinement replaces the plan only when it arrives at least this much sooner,
        seconds.
    heading_weight : float
        Steering's weight of the heading error at the horizon (see
        :class:`motiongraph.runtime.search.SearchWeights`).
    foot_lock : bool
        Lock planted feet and solve two-bone IK on the legs, so that blends do not slide.
    blend : {"crossfade", "inertialize"}
        Kovar's crossfade over the transition window, or an instant switch whose pose
        offset decays with a critically damped spring (inertialization).
    inertia_halflife_s : float
        Half-life of the inertialization's decay, seconds (default
        :data:`motiongraph.runtime.inertialize.HALFLIFE_S`).
    heading_assist_deg_s : float
        While steering, turn the character toward the wanted heading by at most this
        rate on top of what the graph's motion turns, degrees per second (0: the pure
        motion graph). This is the "adjustment" of game motion-matching controllers: the
        graph only changes heading at choice points and as fast as its turning clips, so
        an assist of about a step's worth of turn per second makes the response quick. The
        turn pivots about the planted foot, so it does not slide, and fades out below
        ``assist_full_speed_m_s`` so a standing character never spins on the spot.
    heading_assist_halflife_s : float
        Half-life with which the assist closes the heading error (below its rate cap),
        seconds.
    assist_full_speed_m_s : float
        Ground speed from which the assist has its full rate, m/s; slower, it scales down.
    stop_on_release : bool
        When the arrow keys are let go, stop and stand (where the graph has a standing
        loop) instead of walking on in the current heading.
    stand_delay_s : float
        Click-to-go plans to end standing at the target (where the graph has a standing
        loop) when that arrives at most this much later than the quickest walk through
        the target, seconds; otherwise it walks through, stops beyond, and tries again to
        stand at the target as it gets nearer (0: always the quickest walk).
    plan_slice_s : float
        Planning time per tick of the refinements, seconds: each runs a slice a tick, from
        the end of the next edges, while the character walks on (a plan still unfinished
        when it is needed is finished then). A click's own A* starts where the edge
        playing ends and spreads ``plan_budget_s`` over the ticks left on it (at least a
        slice a tick).
    takeoff_hurry : float
        Playback rate of a jump's anticipation (the crouch before its flight) while Space
        is pending, 1 to 3 (1: the data's own timing); see
        :mod:`motiongraph.runtime.control.takeoff`.
    speed_smoothing_s : float
        Time constant of the logged ground-speed estimate (first-order filter), seconds.
    max_route_edges : int
        Longest precomputed route to a jump or run edge that is followed, edges.
    planned_path_edges : int
        Queued edges drawn by :meth:`Controller.planned_path`.
    prefetch_edges : int
        Queued edges whose clip-space frames are prepared ahead, at most one a tick.
    segment_cache_edges : int
        Edges whose clip-space frames are kept (about 10 kB each).
    control : {"policy", "search", "hybrid"}
        How steering (and seeking toward a click) picks edges: "policy" looks the choice
        up in the policy baked with the graph (``mgbuild --policies``; weights it was not
        baked for, such as an action key's, and graphs without policies search instead);
        "search" runs branch and bound within ``search_budget_s``; "hybrid" searches with
        the policy's walk as the incumbent, so the budget refines a near-optimal walk.

    Raises
    ------
    ValueError
        When a value is not finite, out of its range, ``blend`` is not one of
        :data:`BLENDS` or ``control`` one of :data:`CONTROLS`; the message names the field
        and the range.
    """

    replan_interval_s: float = 0.1
    settle_s: float = 0.05
    input_halflife_s: float = 0.15
    arrive_radius_m: float = 0.5
    plan_radius_share: float = 0.8
    search_budget_s: float = 0.004
    plan_budget_s: float = 0.045
    refine_budget_s: float = 0.012
    plan_interval_s: float = 1.0
    horizon_s: float = 1.0
    transition_weight: float = 0.1
    steer_label_cost: float = 1.0
    steer_gait_cost: float = 20.0
    action_min_s: float = 0.5
    plan_transition_weight: float = 1.0
    plan_label_cost_s: float = 1.0
    plan_run_cost_s: float = 1.0
    plan_action_cost_s: float = 10.0
    max_expansions: int = 200_000
    plan_expansions: int = 1_000_000
    refine_expansions_div: int = 3
    stand_plan_share: Fraction = Fraction(2, 3)
    quick_min_share: float = 0.2
    refine_gain_s: float = 0.05
    heading_weight: float = 0.0
    foot_lock: bool = True
    blend: str = "crossfade"
    inertia_halflife_s: float = HALFLIFE_S
    heading_assist_deg_s: float = 90.0
    heading_assist_halflife_s: float = 0.2
    assist_full_speed_m_s: float = 0.8
    stop_on_release: bool = False
    stand_delay_s: float = 1.0
    plan_slice_s: float = 0.008
    speed_smoothing_s: float = 0.25
    takeoff_hurry: float = 1.5
    max_route_edges: int = 10_000
    planned_path_edges: int = 40
    prefetch_edges: int = 3
    segment_cache_edges: int = 1024
    control: str = "policy"

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name in _FLAGS:
                if not isinstance(value, bool):
                    raise ValueError(f"{f.name} must be True or False, not {value!r}")
            elif f.name == "blend":
                if value not in BLENDS:
                    raise ValueError(
                        f"blend must be 'crossfade' or 'inertialize', not {value!r}"
                    )
            elif f.name == "control":
                if value not in CONTROLS:
                    raise ValueError(
                        f"control must be 'policy', 'search' or 'hybrid', not {value!r}"
                    )
            elif f.name in _COUNTS:
                if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
                    raise ValueError(f"{f.name} must be a whole number of at least 1, "
                                     f"not {value!r}")
            else:
                _check_number(f.name, value)
        for name in ("plan_radius_share", "quick_min_share"):
            if not 0.0 < getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], not {getattr(self, name)!r}")
        if not 1.0 <= self.takeoff_hurry <= 3.0:
            raise ValueError(f"takeoff_hurry must be in [1, 3], not {self.takeoff_hurry!r}")
        if not 0 < self.stand_plan_share < 1:
            raise ValueError(f"stand_plan_share must be in (0, 1), not {self.stand_plan_share}")


#: Fields that are switches.
_FLAGS = frozenset({"foot_lock", "stop_on_release"})
#: Fields that count things (expansions, edges), at least 1.
_COUNTS = frozenset({"max_expansions", "plan_expansions", "refine_expansions_div",
                     "max_route_edges", "planned_path_edges", "prefetch_edges",
                     "segment_cache_edges"})
#: Fields that may be 0 (the rest of the numbers must be positive).
_MAY_BE_ZERO = frozenset({"transition_weight", "steer_label_cost", "steer_gait_cost",
                          "plan_transition_weight",
                          "plan_label_cost_s", "plan_run_cost_s", "plan_action_cost_s",
                          "heading_weight", "heading_assist_deg_s",
                          "stand_delay_s", "replan_interval_s", "settle_s",
                          "plan_interval_s", "refine_gain_s"})


def _check_number(name: str, value: object) -> None:
    """Raise ValueError unless ``value`` is a finite real number, positive or (for the
    fields of :data:`_MAY_BE_ZERO`) non-negative."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, not {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, not {value!r}")
    if name in _MAY_BE_ZERO:
        if value < 0:
            raise ValueError(f"{name} must be 0 or more, not {value!r}")
    elif value <= 0:
        raise ValueError(f"{name} must be positive, not {value!r}")
