"""Labels found in the motion: each frame of a clip named for what the body does.

Per-frame features, smoothed over about half a second (:func:`motion_features`):

- the root's horizontal **speed**, m/s;
- the root's **height** above the clip's floor as a fraction of the skeleton's standing
  height (the rest pose's root height above its lowest foot point: legs straight; CMU
  subjects walk at 1.02 to 1.08 of it, because the rest pose points the toes);
- **flight**: both feet off the ground (every point of each foot more than
  ``flight_clearance_m`` above the floor), per frame and as the fraction of flight frames
  around each frame;
- the root's **yaw rate**, rad/s;
- **activity**: the mean speed of the joints relative to the root, in the root's heading
  frame, m/s (arms and legs moving while the root stays put: boxing, dance).

The floor under each frame is the 5th percentile of the lowest foot point over the
``floor_window_s`` around it, so a clip on a raised floor, on steps or on uneven ground
(CMU subject 03) reads the same as one on the ground.

Rules (:func:`label_frames`), first match wins, each band with hysteresis (a state is
entered past one threshold and left past another, so that a value between them keeps the
state it had):

1. ``jump``: a flight longer than ``jump_flight_s`` (a running stride's flight lasts about
   0.1 s) or one that lifts the root above ``jump_rise`` of standing height, in which the
   root falls as a thrown body does (a parabola fitted to its height accelerates down by at
   least ``jump_fall_m_s2``; feet held up while the body is supported do not); the segment is
   the flight widened to the wind-up before it and the landing after it (the frames around
   it where the root is away from its usual height, at most ``jump_reach_s`` each side),
   so that a route into a jump starts where the body prepares to take off;
2. ``other``: the root below ``low_ratio`` of standing height (lying, sitting, crawling);
3. ``crouch``: the root below ``crouch_enter`` of standing height (left above
   ``crouch_exit``), moving or not;
4. ``run``: moving, and faster than ``run_enter_m_s`` (left below ``run_exit_m_s``), or
   faster than ``run_flight_min_m_s`` with flight in at least ``run_flight_fraction`` of
   the frames around (a flight phase in every stride);
5. ``walk``: moving, i.e. faster than ``move_enter_m_s`` (left below ``move_exit_m_s``);
6. ``turn``: not moving, yawing faster than ``turn_enter`` rad/s (left below
   ``turn_exit``);
7. ``other``: not moving but active (joints faster than ``active_enter_m_s`` relative to
   the root, left below ``active_exit_m_s``);
8. ``stand``.

Then segments shorter than ``min_segment_s`` are merged into a neighbour (both
neighbours when they agree, else the longer), so that no label lasts less than that
inside a clip longer than it.

Everything is vectorised over frames; the only Python loops run over clips and over a
clip's segments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import binary_closing, percentile_filter, uniform_filter1d

from motiongraph.core import quat
from motiongraph.core.contacts import leg_chains
from motiongraph.core.skeleton import Skeleton

#: The automatic labels, in the order of their indices.
LABELS: tuple[str, ...] = ("stand", "walk", "run", "jump", "crouch", "turn", "other")
STAND, WALK, RUN, JUMP, CROUCH, TURN, OTHER = range(len(LABELS))

#: What a manifest says (``label = "auto"``) for a clip to be labelled from its motion; also
#: the label of clips given as files or folders.
AUTO = "auto"


@dataclass(frozen=True)
class LabelParams:
    """Bands and lengths of the automatic labels (see the module docstring for the rules).

    Attributes
    ----------
    smooth_s : float
        Features are averaged over this many seconds around each frame.
    flight_clearance_m : float
        A foot is off the ground when all its points are this far above the floor.
    floor_window_s : float
        The floor under a frame is found over this many seconds around it.
    move_enter_m_s, move_exit_m_s : float
        Root speed that starts and ends moving (walking or running).
    run_enter_m_s, run_exit_m_s : float
        Root speed that starts and ends running.
    run_flight_min_m_s, run_flight_fraction : float
        Slower than ``run_enter_m_s`` still runs above this speed when this fraction of
        the frames around is in flight.
    jump_flight_s : float
        A flight at least this long is a jump.
    jump_rise : float
        A flight that lifts the root above this fraction of standing height is a jump.
    jump_fall_m_s2 : float
        A jump's flight accelerates the root down by at least this, m/s² (half of g).
    jump_reach_s : float
        A jump segment reaches at most this far before the takeoff and after the landing.
    jump_settle : float
        The wind-up and landing are the frames where the root is more than this fraction
        of standing height away from its usual height (its median over the clip).
    crouch_enter, crouch_exit : float
        Root height, as a fraction of standing height, that starts and ends crouching.
    low_ratio : float
        Below this fraction of standing height the body is not upright at all (other).
    turn_enter, turn_exit : float
        Yaw rate that starts and ends turning in place, rad/s.
    active_enter_m_s, active_exit_m_s : float
        Joint speed relative to the root that starts and ends moving in place (other).
    min_segment_s : float
        The shortest label segment, seconds.
    """

    smooth_s: float = 0.5
    flight_clearance_m: float = 0.05
    floor_window_s: float = 2.0
    move_enter_m_s: float = 0.5
    move_exit_m_s: float = 0.3
    run_enter_m_s: float = 2.0
    run_exit_m_s: float = 1.5
    run_flight_min_m_s: float = 1.5
    run_flight_fraction: float = 0.1
    jump_flight_s: float = 0.25
    jump_rise: float = 1.2
    jump_fall_m_s2: float = 4.9
    jump_reach_s: float = 0.8
    jump_settle: float = 0.03
    crouch_enter: float = 0.85
    crouch_exit: float = 0.9
    low_ratio: float = 0.45
    turn_enter: float = float(np.radians(45.0))
    turn_exit: float = float(np.radians(25.0))
    active_enter_m_s: float = 0.5
    active_exit_m_s: float = 0.35
    min_segment_s: float = 0.5


@dataclass(frozen=True, eq=False)
class MotionFeatures:
    """Per-frame features of a frame table (see the module docstring).

    Attributes
    ----------
    speed : (F,) float64
        Smoothed root horizontal speed, m/s.
    height : (F,) float64
        Smoothed root height above the clip's floor / standing height (1 = legs straight).
    flight : (F,) bool
        Both feet off the ground in this frame (not smoothed).
    flight_fraction : (F,) float64
        Fraction of flight frames around the frame.
    yaw_rate : (F,) float64
        Smoothed root yaw rate, rad/s (positive turns +Z towards +X).
    activity : (F,) float64
        Smoothed mean joint speed relative to the root, in its heading frame, m/s.
    raw_height : (F,) float64
        ``height`` before smoothing (jump extents follow it frame by frame).
    root_y : (F,) float64
        Root height above the floor under the frame, metres (not smoothed).
    """

    speed: np.ndarray
    height: np.ndarray
    flight: np.ndarray
    flight_fraction: np.ndarray
    yaw_rate: np.ndarray
    activity: np.ndarray
    raw_height: np.ndarray
    root_y: np.ndarray


def foot_points(skeleton: Skeleton) -> np.ndarray:
    """(2, 3) joint indices of the ankle, toe and toe tip of the left and right foot
    (from :func:`motiongraph.core.contacts.leg_chains`)."""
    return leg_chains(skeleton)[:, 2:5]


def standing_height(skeleton: Skeleton) -> float:
    """Root height above the lowest foot point in the rest pose (legs straight), metres.

    Raises
    ------
    ValueError
        A skeleton without two legs (see :func:`motiongraph.core.contacts.leg_chains`), or
        one whose root is not above its feet at rest.
    """
    rest = np.zeros((skeleton.num_joints, 3))
    for j in range(1, skeleton.num_joints):
        rest[j] = rest[skeleton.parents[j]] + skeleton.offsets[j]
    height = float(rest[0, 1] - rest[foot_points(skeleton).ravel(), 1].min())
    if not height > 0:
        raise ValueError("the skeleton's root is not above its feet in the rest pose")
    return height


def _window(seconds: float, fps: float) -> int:
    """An odd number of frames spanning about ``seconds``."""
    return max(1, round(seconds * fps)) | 1


def motion_features(
    positions: np.ndarray,
    heading: np.ndarray,
    starts: np.ndarray,
    stops: np.ndarray,
    fps: float,
    feet: np.ndarray,
    stand_height_m: float,
    params: LabelParams | None = None,
) -> MotionFeatures:
    """The per-frame features of a frame table.

    Parameters
    ----------
    positions : (F, J, 3) float64
        World joint positions, metres; joint 0 is the root.
    heading : (F,) float64
        Root yaw, radians (:func:`motiongraph.core.quat.yaw` of the root rotation).
    starts, stops : (C,) int
        Clip c is frames ``starts[c]`` … ``stops[c] - 1``; nothing is smoothed across clips.
    fps : float
        Frame rate, Hz.
    feet : (2, P) int
        Joint indices of the points of each foot (:func:`foot_points`).
    stand_height_m : float
        The skeleton's standing root height (:func:`standing_height`), metres.
    params : LabelParams, optional

    Returns
    -------
    MotionFeatures
    """
    p = params or LabelParams()
    f = positions.shape[0]
    root = positions[:, 0]
    out = {k: np.zeros(f) for k in ("speed", "height", "flight_fraction", "yaw_rate",
                                     "activity", "raw_height", "root_y")}
    flight = np.zeros(f, dtype=bool)
    size = _window(p.smooth_s, fps)
    # the joints in the root's heading frame: x' = cos h x - sin h z, z' = sin h x + cos h z
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    rel = positions - root[:, None, :]
    local = np.stack(
        [c * rel[..., 0] - s * rel[..., 2], rel[..., 1], s * rel[..., 0] + c * rel[..., 2]],
        axis=-1,
    )
    for a, b in zip(starts, stops, strict=True):
        a, b = int(a), int(b)
        if b <= a:
            continue
        lowest = positions[a:b][:, feet, 1].min(axis=2)  # (n, 2) each foot's lowest point
        floor = percentile_filter(
            lowest.min(axis=1), 5.0, size=_window(p.floor_window_s, fps), mode="nearest"
        )
        flight[a:b] = (lowest - floor[:, None] > p.flight_clearance_m).all(axis=1)
        out["root_y"][a:b] = root[a:b, 1] - floor
        height = out["root_y"][a:b] / stand_height_m
        if b - a >= 2:
            vel = np.gradient(root[a:b][:, [0, 2]], axis=0) * fps
            yaw_rate = np.gradient(np.unwrap(heading[a:b])) * fps
            joint_speed = np.linalg.norm(np.gradient(local[a:b], axis=0), axis=2) * fps
        else:  # one frame: nothing moves
            vel, yaw_rate = np.zeros((1, 2)), np.zeros(1)
            joint_speed = np.zeros((1, positions.shape[1]))
        smooth = {
            "speed": np.linalg.norm(vel, axis=1),
            "height": height,
            "flight_fraction": flight[a:b].astype(np.float64),
            "yaw_rate": yaw_rate,
            "activity": joint_speed.mean(axis=1),
        }
        for key, x in smooth.items():
            out[key][a:b] = uniform_filter1d(x, size, mode="nearest")
        out["raw_height"][a:b] = height
    return MotionFeatures(flight=flight, **out)


def hysteresis(
    x: np.ndarray, enter: float, leave: float, starts: np.ndarray, stops: np.ndarray
) -> np.ndarray:
    """A state entered where ``x`` passes ``enter`` and left where it passes ``leave``.

    With ``enter > leave`` the state is "x is high", with ``enter < leave`` "x is low".
    Between the two thresholds a frame keeps the state of the last frame outside them in
    its clip; a clip that starts between them starts in the state it first reaches (and a
    clip that never leaves the band is in the state of the nearer threshold).

    Parameters
    ----------
    x : (F,) float
    enter, leave : float
    starts, stops : (C,) int
        Clip bounds; no state carries from one clip into the next.

    Returns
    -------
    (F,) bool
    """
    high = enter > leave
    on = x > enter if high else x < enter
    off = x < leave if high else x > leave
    f = x.shape[0]
    decided = on | off
    frames = np.arange(f)
    clip_start = np.zeros(f, dtype=np.int64)
    clip_stop = np.full(f, f, dtype=np.int64)
    for a, b in zip(starts, stops, strict=True):
        clip_start[a:b], clip_stop[a:b] = a, b
    # the last decided frame at or before each frame (-1: none) ...
    last = np.maximum.accumulate(np.where(decided, frames, -1))
    # ... and the first decided frame at or after it (f: none)
    nxt = np.minimum.accumulate(np.where(decided, frames, f)[::-1])[::-1]
    mid = 0.5 * (enter + leave)
    undecided_state = (x >= mid) if high else (x <= mid)
    state = np.where(
        last >= clip_start,
        on[np.maximum(last, 0)],
        np.where(nxt < clip_stop, on[np.minimum(nxt, f - 1)], undecided_state),
    )
    return state


def _runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(starts, stops) of the runs of True in a 1-D mask."""
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return np.flatnonzero(d == 1), np.flatnonzero(d == -1)


def flight_fall(root_y: np.ndarray, r0: np.ndarray, r1: np.ndarray, fps: float) -> np.ndarray:
    """Downward acceleration of the root through each flight, m/s².

    A least-squares parabola y = c₀ + c₁ t + c₂ t² through the root heights of frames
    ``r0[i]`` … ``r1[i] - 1``; the acceleration is -2 c₂ (about 9.8 for a thrown body).
    Flights of fewer than three frames get 0 (no parabola to fit).

    Parameters
    ----------
    root_y : (n,) float, metres
    r0, r1 : (R,) int
        Flight starts and stops.
    fps : float

    Returns
    -------
    (R,) float64
    """
    out = np.zeros(len(r0))
    for i, (s, e) in enumerate(zip(r0, r1, strict=True)):
        if e - s >= 3:
            t = np.arange(e - s) / fps
            out[i] = -2.0 * np.polynomial.polynomial.polyfit(t, root_y[s:e], 2)[2]
    return out


def jump_mask(
    features: MotionFeatures,
    starts: np.ndarray,
    stops: np.ndarray,
    fps: float,
    params: LabelParams | None = None,
) -> np.ndarray:
    """(F,) bool: frames of jumps, from the wind-up before the takeoff to the landing.

    A flight of at least ``jump_flight_s``, or one whose root rises above ``jump_rise``,
    is a jump if the root falls through it (:func:`flight_fall`). It is widened to the
    surrounding frames where the root is more than ``jump_settle`` away from the clip's
    median height (the dip before the takeoff and the absorption after the landing; gaps
    of under 0.15 s between them are closed), at most ``jump_reach_s`` each side.
    """
    p = params or LabelParams()
    out = np.zeros(features.flight.shape[0], dtype=bool)
    reach = round(p.jump_reach_s * fps)
    close = np.ones(max(1, round(0.15 * fps)) | 1, dtype=bool)
    for a, b in zip(starts, stops, strict=True):
        a, b = int(a), int(b)
        fl = features.flight[a:b]
        h = features.raw_height[a:b]
        r0, r1 = _runs(fl)
        if len(r0) == 0:
            continue
        peak = np.array([h[s:e].max() for s, e in zip(r0, r1, strict=True)])
        fall = flight_fall(features.root_y[a:b], r0, r1, fps)
        jumps = (((r1 - r0) >= p.jump_flight_s * fps) | (peak > p.jump_rise)) & (
            fall >= p.jump_fall_m_s2)
        if not jumps.any():
            continue
        usual = float(np.median(h[~fl])) if (~fl).any() else float(np.median(h))
        away = (np.abs(h - usual) > p.jump_settle) | fl
        pad = len(close)
        away = binary_closing(np.pad(away, pad), structure=close)[pad:-pad]
        w0, w1 = _runs(away)
        for s, e in zip(r0[jumps], r1[jumps], strict=True):
            k = int(np.searchsorted(w1, s, side="right"))  # the run of `away` holding s
            lo = max(int(w0[k]), s - reach) if k < len(w0) and w0[k] <= s else s
            hi = min(int(w1[k]), e + reach) if k < len(w0) and w0[k] <= s else e
            out[a + lo : a + hi] = True
    return out


def classify(
    features: MotionFeatures,
    starts: np.ndarray,
    stops: np.ndarray,
    fps: float,
    params: LabelParams | None = None,
) -> np.ndarray:
    """(F,) int8 label of each frame by the rules, before short segments are merged.

    Values index :data:`LABELS`.
    """
    p = params or LabelParams()
    ft = features
    moving = hysteresis(ft.speed, p.move_enter_m_s, p.move_exit_m_s, starts, stops)
    fast = hysteresis(ft.speed, p.run_enter_m_s, p.run_exit_m_s, starts, stops)
    striding = (ft.speed > p.run_flight_min_m_s) & (ft.flight_fraction >= p.run_flight_fraction)
    low = hysteresis(ft.height, p.crouch_enter, p.crouch_exit, starts, stops)
    turning = hysteresis(np.abs(ft.yaw_rate), p.turn_enter, p.turn_exit, starts, stops)
    active = hysteresis(ft.activity, p.active_enter_m_s, p.active_exit_m_s, starts, stops)
    jump = jump_mask(ft, starts, stops, fps, p)
    conditions = [
        jump,
        ft.height < p.low_ratio,
        low,
        moving & (fast | striding),
        moving,
        turning,
        active,
    ]
    choices = [JUMP, OTHER, CROUCH, RUN, WALK, TURN, OTHER]
    return np.select(conditions, choices, default=STAND).astype(np.int8)


def merge_short(
    labels: np.ndarray, starts: np.ndarray, stops: np.ndarray, min_frames: int
) -> np.ndarray:
    """Merge label segments shorter than ``min_frames`` into their neighbours.

    The shortest segment goes first: into both neighbours when they share a label, else
    into the longer one (at a clip's ends, into its only neighbour). A clip shorter than
    ``min_frames`` gets the label of most of its frames.

    Parameters
    ----------
    labels : (F,) int
    starts, stops : (C,) int
        Segments never cross clips.
    min_frames : int

    Returns
    -------
    (F,) int, same dtype
    """
    out = labels.copy()
    for a, b in zip(starts, stops, strict=True):
        a, b = int(a), int(b)
        if b - a <= min_frames:
            if b > a:
                out[a:b] = np.bincount(out[a:b]).argmax()
            continue
        seg = out[a:b]
        cut = np.flatnonzero(np.diff(seg)) + 1
        lo = np.concatenate([[0], cut])
        hi = np.concatenate([cut, [b - a]])
        lab = seg[lo].tolist()
        lo_l, hi_l = lo.tolist(), hi.tolist()
        while len(lab) > 1:
            lengths = [h - s for s, h in zip(lo_l, hi_l, strict=True)]
            k = int(np.argmin(lengths))
            if lengths[k] >= min_frames:
                break
            left = k - 1 if k > 0 else None
            right = k + 1 if k + 1 < len(lab) else None
            if left is not None and right is not None and lab[left] == lab[right]:
                hi_l[left] = hi_l[right]
                del lab[k : k + 2], lo_l[k : k + 2], hi_l[k : k + 2]
                continue
            if right is None or (left is not None and lengths[left] >= lengths[right]):
                hi_l[left] = hi_l[k]  # type: ignore[index]
            else:
                lo_l[right] = lo_l[k]
            del lab[k], lo_l[k], hi_l[k]
        for s, h, v in zip(lo_l, hi_l, lab, strict=True):
            seg[s:h] = v
    return out


def auto_labels(
    positions: np.ndarray,
    root_rotations: np.ndarray,
    starts: np.ndarray,
    stops: np.ndarray,
    fps: float,
    skeleton: Skeleton,
    params: LabelParams | None = None,
) -> np.ndarray:
    """Label every frame of a frame table from its motion.

    Parameters
    ----------
    positions : (F, J, 3) float64
        World joint positions, metres.
    root_rotations : (F, 4) float64
        Root quaternions (w, x, y, z).
    starts, stops : (C,) int
        Clip bounds.
    fps : float
        Frame rate, Hz.
    skeleton : Skeleton
    params : LabelParams, optional

    Returns
    -------
    (F,) int8
        Indices into :data:`LABELS`; no segment inside a clip is shorter than
        ``params.min_segment_s`` unless the clip is.

    Raises
    ------
    ValueError
        A skeleton without two legs (its feet are needed).
    """
    p = params or LabelParams()
    feet = foot_points(skeleton)
    feats = motion_features(
        positions, quat.yaw(root_rotations), starts, stops, fps, feet,
        standing_height(skeleton), p,
    )
    raw = classify(feats, starts, stops, fps, p)
    return merge_short(raw, starts, stops, max(1, round(p.min_segment_s * fps)))


def segments(
    labels: np.ndarray, starts: np.ndarray, stops: np.ndarray
) -> list[tuple[int, int, int]]:
    """(first frame, stop frame, label) of each run of one label inside each clip."""
    out = []
    for a, b in zip(starts, stops, strict=True):
        a, b = int(a), int(b)
        if b <= a:
            continue
        cut = a + np.flatnonzero(np.diff(labels[a:b])) + 1
        lo = np.concatenate([[a], cut])
        hi = np.concatenate([cut, [b]])
        out.extend((int(s), int(e), int(labels[s])) for s, e in zip(lo, hi, strict=True))
    return out
