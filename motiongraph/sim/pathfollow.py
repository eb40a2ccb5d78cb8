"""Offline path synthesis: follow a floor polyline by the baked steering policy or by
incremental branch-and-bound.

Kovar's scheme: search a walk over a horizon that minimises the arc-length path error,
commit its first part, and search again from there, until the character reaches the end
of the path; or let the graph's baked walking policy choose an edge at each node toward a
look-ahead point on the path. The character starts at the first point facing along the
first segment. The runtime's heading assist turns it toward the path as it plays (see
:func:`follow_path`).
"""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np

from motiongraph.core import planar, quat
from motiongraph.core.errors import BuildError, ScriptError
from motiongraph.core.motion import Motion
from motiongraph.runtime.assist import (
    AssistParams,
    apply_to_pose,
    assist_on_edge,
    turn_about_planted,
)
from motiongraph.runtime.footlock import fk_pose
from motiongraph.runtime.graph import MotionGraph
from motiongraph.runtime.playback import (
    default_start_edge,
    edge_segment,
    place_edge,
    start_transform,
)
from motiongraph.runtime.policy import PolicySet, SteerTable
from motiongraph.sim.jsonfile import read_json_file

#: Longest path accepted, metres.
MAX_PATH_M = 10_000.0


def load_path(path: str | os.PathLike[str]) -> np.ndarray:
    """Read ``{"points": [[x, z], ...]}`` (metres); at least two distinct points.

    The file is refused unread when larger than
    :data:`~motiongraph.sim.jsonfile.MAX_JSON_BYTES` or nested deeper than
    :data:`~motiongraph.sim.jsonfile.MAX_JSON_DEPTH`.

    Raises
    ------
    ScriptError
        One line naming the file and what is wrong.
    """
    p = Path(path)
    data = read_json_file(p, "path")
    pts = data.get("points") if isinstance(data, dict) else None
    if not isinstance(pts, list) or len(pts) < 2:
        raise ScriptError(f"{p}: expected {{\"points\": [[x, z], ...]}} with 2 or more points")
    out = []
    for i, q in enumerate(pts):
        ok = isinstance(q, list) and len(q) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in q
        )
        if not ok:
            raise ScriptError(f"{p}: point {i}: expected [x, z] in metres, found {q!r}"[:120])
        out.append([float(q[0]), float(q[1])])
    arr = np.array(out)
    seg = np.linalg.norm(np.diff(arr, axis=0), axis=1)
    if seg.sum() < 1e-6:
        raise ScriptError(f"{p}: the points are all the same; a path needs length")
    if seg.sum() > MAX_PATH_M:
        raise ScriptError(f"{p}: the path is {seg.sum():.0f} m long; at most {MAX_PATH_M:.0f} m")
    return arr[np.concatenate([[True], seg > 1e-9])]


#: Path-following controllers (``mgsynth --control``), as the runtime's
#: :data:`~motiongraph.runtime.control.params.CONTROLS`.
CONTROLS = ("policy", "search", "hybrid")
#: The heading assist's rate while following a path, degrees per second: twice the
#: runtime's default (90), within its bounds (0 to 720). At 90°/s a walk at 1 m/s turns
#: on a radius of about 0.6 m and cuts 90° corners by up to 0.3 m; at 180°/s, half that
#: (``benchmarks/bench_pathfollow.py``).
PATH_ASSIST_DEG_S = 180.0
#: Base look-ahead of the assist and of the policy's wanted heading, metres of arc length.
LOOKAHEAD_M = 0.5
#: Look-ahead added per metre that the character is behind its arc-length reference
#: point (along the path's tangent; negative when ahead), dimensionless.
LAG_GAIN = 2.0
#: Bounds of the look-ahead, metres.
LOOKAHEAD_RANGE_M = (0.3, 1.5)


def follow_path(
    graph: MotionGraph,
    points: np.ndarray,
    horizon_s: float = 1.5,
    commit_s: float = 0.5,
    max_expansions: int = 10_000,
    transition_weight: float = 0.1,
    end_radius: float = 0.5,
    max_seconds: float | None = None,
    assist: AssistParams | None = None,
    lookahead_m: float = LOOKAHEAD_M,
    control: str | None = None,
    policy_lookahead_m: float = LOOKAHEAD_M,
    lag_gain: float = LAG_GAIN,
    lookahead_range_m: tuple[float, float] = LOOKAHEAD_RANGE_M,
) -> tuple[Motion, dict]:
    """Motion that follows the floor polyline ``points`` (P, 2).

    The edges are chosen by ``control``:

    - "search": Kovar's walk, branch-and-bound over ``horizon_s`` minimising the
      arc-length path error, ``commit_s`` of it committed, then searched again from there;
    - "policy": the graph's baked walking policy (the table ``mgbuild`` bakes for the
      controller's walking weights, :mod:`motiongraph.runtime.policy`) chooses one edge at
      each node, steering toward the look-ahead point (below) seen from the node;
    - "hybrid": the search of "search" with the policy's walk over the horizon as its
      incumbent (the walk to beat), committed as "search" commits;
    - None (default): "policy" where the graph has a walking policy, else "search".

    While it plays, the heading assist (:mod:`motiongraph.runtime.assist`, default
    :data:`PATH_ASSIST_DEG_S`) turns the character toward the look-ahead point, on top of
    the graph's motion and about the planted foot; tight curves then need no sharper
    turning clips than the data has. ``AssistParams(0)`` plays the pure graph walk.

    The look-ahead point is the path's point at the character's walked arc length plus
    ``lookahead_m`` (``policy_lookahead_m`` for the policy's choice), plus ``lag_gain``
    times how far the character is behind the path point at its walked arc length (the
    reference the error is measured against), within ``lookahead_range_m``. Pure pursuit of
    that point keeps the character on the line but never makes up a lag along it (a step
    off the tangent only adds to it), and the root's sway and small weaves lengthen the
    walked arc by about half a percent (0.16 m behind after 25 m of a 45° zigzag, without
    the feedback); the longer look-ahead of a lagging character cuts the next corner a
    little more, which takes the lag back, so it does not grow leg after leg.

    Returns
    -------
    motion : Motion
        At the graph's rate, ending when the root reaches the last point (within
        ``end_radius``) or has covered the path's length.
    info : dict
        ``rms_m`` and ``max_m`` path error (matched by arc length,
        :func:`motiongraph.sim.quality.path_error`), ``edges`` (how many), ``walk`` (the
        edges), ``seconds``, ``reached``, ``control`` and ``decide_ms`` (wall time of the
        edge choices, milliseconds). With the assist off,
        :func:`motiongraph.runtime.playback.play_walk` of ``walk`` plays the same motion;
        with it on, the motion is that walk turned frame by frame.

    Raises
    ------
    BuildError
        ``control`` is "policy" or "hybrid" and the graph has no baked walking policy.
    ValueError
        ``control`` is not one of :data:`CONTROLS`.
    """
    from motiongraph.runtime.search import SearchWeights, path_search
    from motiongraph.sim.quality import path_error, point_at_arc_length

    if control is None:
        control = "policy" if has_walking_policy(graph) else "search"
    if control not in CONTROLS:
        raise ValueError(f"control must be one of {', '.join(CONTROLS)}, not {control!r}")
    assist = AssistParams(PATH_ASSIST_DEG_S) if assist is None else assist
    a = graph.arrays
    fps = graph.fps
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(arc[-1])
    heading = math.atan2(points[1, 0] - points[0, 0], points[1, 1] - points[0, 1])
    start_edge = default_start_edge(graph, first=True)
    node = int(a["edge_src"][start_edge])
    pose = np.array([heading, points[0, 0], points[0, 1]])
    labels = graph.labels
    label_cost = tuple(0.0 if n in ("walk", "motion") else (1.0 if n == "run" else 3.0)
                       for n in labels)
    # bounded by expansions, not time: the same path gives the same motion on any machine
    weights = SearchWeights(transition_weight=transition_weight, label_cost=label_cost,
                            horizon_s=horizon_s, budget_s=math.inf,
                            max_expansions=max_expansions)
    steering = _walking_policy(graph) if control != "search" else None
    limit = max_seconds if max_seconds is not None else 3.0 * length / 0.5 + 10.0
    toes = np.asarray(a["leg_chains"], dtype=np.int64)[:, 3]
    edges: list[int] = []
    roots: list[np.ndarray] = []
    rots: list[np.ndarray] = []
    travelled = 0.0
    elapsed = 0.0
    decide_s = 0.0
    prev = pose[1:].copy()
    end = points[-1]
    done = False
    while not done and elapsed < limit:
        t0 = time.perf_counter()
        if steering is not None:
            table, policy = steering
            reach = lookahead_distance(points, arc, pose[1:], travelled, policy_lookahead_m,
                               lag_gain, lookahead_range_m)
            ahead = point_at_arc_length(points, travelled + reach, arc)
            wanted = math.atan2(ahead[0] - pose[1], ahead[1] - pose[2])
            chosen = policy.walk(table, node, float(pose[0]), wanted,
                                 max_edges=64 if control == "hybrid" else 1)
            commit = 0.0  # the policy chooses again at every node
            if control == "hybrid":
                result = path_search(graph, node, pose, points, travelled, weights=weights,
                                     incumbent=chosen)
                chosen = list(result.edges) or chosen
                commit = commit_s
        else:
            result = path_search(graph, node, pose, points, travelled, weights=weights)
            chosen = list(result.edges)
            commit = commit_s
        decide_s += time.perf_counter() - t0
        chosen = chosen or [int(graph.out_edges(node)[0])]
        spent = 0.0
        for e in chosen:
            # the edge placed where the walk is, as the controller places it, plus the
            # assist's turn
            world = start_transform(graph, e, pose[1:], pose[0])
            placed = place_edge(graph, e, world, edge_segment(graph, e))
            adjust = np.zeros(3)
            for i in range(len(placed.roots) - 1):
                root = placed.roots[i]
                rot = placed.rots[i].copy()
                if adjust.any():
                    root, rot[0] = apply_to_pose(adjust, root, rot[0])
                roots.append(root)
                rots.append(rot)
                q = root[[0, 2]]
                travelled += float(np.hypot(*(q - prev)))
                prev = q
                if _at_end(q, end, travelled, length, end_radius):
                    done = True
                    break
                if assist.rate_deg_s <= 0:
                    continue
                reach = lookahead_distance(points, arc, q, travelled, lookahead_m, lag_gain,
                                   lookahead_range_m)
                ahead = point_at_arc_length(points, travelled + reach, arc)
                wanted = math.atan2(ahead[0] - q[0], ahead[1] - q[1])
                step = assist_on_edge(wanted, placed.headings, placed.roots, i, 0.0,
                                      float(adjust[0]), fps, 1.0 / fps, assist)
                if step != 0.0:
                    positions = fk_pose(graph.skeleton, root, rot)[0]
                    adjust = turn_about_planted(adjust, step, positions, toes,
                                                placed.contacts[i], root)
            edges.append(int(e))
            pose = planar.compose(adjust, planar.compose(pose, a["edge_delta"][e]))
            node = int(a["edge_dst"][e])
            d = float(a["edge_duration"][e])
            spent += d
            elapsed += d
            if done or spent >= commit:
                break
    motion = Motion(graph.skeleton, np.array(roots), quat.normalize(np.array(rots)), fps,
                    name="path")
    xz = motion.root_positions[:, [0, 2]]
    dist = np.hypot(*(xz - end).T)
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xz, axis=0).T))])
    # end at the first arrival near the last point, or else at the closest approach to it,
    # once most of the length is covered (a closed path starts at its end)
    late = cum >= 0.8 * length
    reached = np.flatnonzero((dist <= end_radius) & late)
    if len(reached):
        cut = int(reached[0])
    elif late.any():
        cut = int(np.flatnonzero(late)[np.argmin(dist[late])])
    else:
        cut = len(xz) - 1
    motion = motion.slice(0, cut + 1)
    xz = xz[: cut + 1]
    rms, mx = path_error(xz, points)
    return motion, {"rms_m": rms, "max_m": mx, "edges": len(edges), "walk": edges,
                    "seconds": motion.duration, "reached": bool(dist[cut] <= end_radius),
                    "control": control, "decide_ms": decide_s * 1e3}


def lookahead_distance(points: np.ndarray, arc: np.ndarray, q: np.ndarray, travelled: float,
                       base_m: float, gain: float, bounds: tuple[float, float]) -> float:
    """Look-ahead distance in arc length, metres: ``base_m`` plus ``gain`` times how far
    the character is behind its reference point, within ``bounds`` (lo, hi).

    Parameters
    ----------
    points : (P, 2) float
        The path, metres.
    arc : (P,) float
        Its arc length at each point, from 0, metres.
    q : (2,) float
        The character's floor position (x, z), metres.
    travelled : float
        Arc length the character has walked, metres; its reference point is the path's
        point at that arc length.
    base_m, gain : float
        Look-ahead with no lag, metres; look-ahead added per metre of lag.
    bounds : (2,) float
        Shortest and longest look-ahead, metres.

    Returns
    -------
    float, metres
        The lag is ``q``'s distance behind the reference point along the path's tangent
        there (negative when ahead; a step beside the path is no lag).
    """
    from motiongraph.sim.quality import point_at_arc_length

    if gain == 0.0:
        return base_m
    ref = point_at_arc_length(points, np.array([travelled, travelled + 0.05]), arc)
    tangent = ref[1] - ref[0]
    norm = float(np.hypot(*tangent))
    if norm < 1e-9:
        return base_m
    behind = -float(np.dot(q - ref[0], tangent)) / norm
    return min(max(base_m + gain * behind, bounds[0]), bounds[1])


def has_walking_policy(graph: MotionGraph) -> bool:
    """Whether ``graph`` holds a baked policy for the weights a controller walks with."""
    return _walking_table(graph)[0] is not None


def _walking_table(graph: MotionGraph) -> tuple[SteerTable | None, PolicySet]:
    """The graph's baked table for the weights a controller walks with (None: not baked),
    and its policy set."""
    from motiongraph.runtime.control.steerpolicy import steering_weight_sets

    policies = PolicySet.of(graph)
    table = policies.for_weights(steering_weight_sets(graph)["walk"]) if policies else None
    return table, policies


def _walking_policy(graph: MotionGraph) -> tuple[SteerTable, PolicySet]:
    """The graph's baked walking policy (the table for the weights a controller walks
    with) and its policy set.

    Raises
    ------
    BuildError
        The graph has no such table (built with ``--no-policies``, or before policies).
    """
    table, policies = _walking_table(graph)
    if table is None:
        raise BuildError("the graph has no baked walking policy (built with --no-policies "
                         "or by an older mgbuild); rebuild it with mgbuild, or use "
                         "--control search")
    return table, policies


def _at_end(q: np.ndarray, end: np.ndarray, travelled: float, length: float, radius: float) -> bool:
    """Whether the walk has reached the path's end. Near the last point counts only after
    most of the length is covered, so that a closed path (a circle) does not end at once;
    a walk 1.5 times the path's length ends anyway."""
    near = float(np.hypot(*(q - end))) <= radius
    return (near and travelled >= 0.8 * length) or travelled >= 1.5 * length

