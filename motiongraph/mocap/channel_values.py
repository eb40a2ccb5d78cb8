"""Channel values the ASF, AMC and BVH writers share.

Each writer turns a :class:`~motiongraph.core.motion.Motion` into rows of numbers: it
refuses non-finite clips (:func:`check_finite`), writes the source file's own angle
numbers where they reproduce the rotations exactly (:func:`raw_rotation_angles`), and
otherwise decomposes the rotations into Euler angles without jumps between frames
(:func:`euler_continuous`). :func:`format_number` and :func:`format_rows` print the
numbers so that a value read from a file with at most that many digits is written back
unchanged.

All of it works a block of frames at a time, so a writer's memory does not grow with the
clip: the raw numbers are checked block by block, and :func:`euler_block` decomposes one
block and hands the next an :class:`EulerCarry`, which makes the block-wise angles those of
one whole decomposition, bit for bit.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from motiongraph.core import quat
from motiongraph.core.motion import Motion

_TAU = 2.0 * math.pi


def format_number(value: float, precision: int = 6) -> str:
    """``value`` to ``precision`` digits after the point *and* ``precision`` significant digits.

    Numbers of magnitude 1 or more get ``precision`` decimals, smaller ones ``precision``
    significant digits (so 0.0628092 keeps its last digit), and magnitudes below
    ``10**-(precision + 3)`` (rounding noise such as 4.5e-15) are written as 0. Trailing
    zeros are dropped. A number printed with at most that many digits (as CMU's files
    are) is reproduced exactly.

    Examples
    --------
    >>> format_number(1.2293500000000001), format_number(-0.0628092), format_number(20.0)
    ('1.22935', '-0.0628092', '20')
    >>> format_number(-4.49798e-15)
    '0'
    """
    return format_rows(np.array([[value]], dtype=float), precision)[0][0]


def format_rows(values: np.ndarray, precision: int = 6) -> list[list[str]]:
    """:func:`format_number` over a ``(F, C)`` array, as F lists of C strings."""
    fixed = f".{precision}f"
    sig = f".{precision}g"
    tiny = 10.0 ** -(precision + 3)
    out = []
    for row in np.asarray(values, dtype=float).tolist():
        texts = []
        for v in row:
            if v >= 1.0 or v <= -1.0:
                t = format(v, fixed)
                texts.append(t.rstrip("0").rstrip(".") if "." in t else t)
            elif -tiny < v < tiny:
                texts.append("0")
            else:
                texts.append(format(v, sig))
        out.append(texts)
    return out


@dataclass(frozen=True, eq=False)
class EulerCarry:
    """Where one block of :func:`euler_block` ended: what the next block continues from.

    Attributes
    ----------
    angles : (K, n) float array, radians
        The block's last decomposed angles (K joints, n = ``len(order)``); three-axis
        decompositions continue from these alone.
    wrapped : (K, n) float array, radians
        One and two axes: the last frame's angles before unwrapping.
    correction : (K, n) float array, radians
        One and two axes: the running sum of the unwrapping's corrections (multiples of
        2π as rounded), which the next block's sums start from.
    """

    angles: np.ndarray
    wrapped: np.ndarray
    correction: np.ndarray


def euler_continuous(
    q: np.ndarray, order: str, previous: EulerCarry | None = None
) -> np.ndarray:
    """Euler angles of rotations over frames, without jumps.

    Parameters
    ----------
    q : (F, 4) or (F, K, 4) array
        Unit quaternions; axis 0 is time.
    order : str
        One to three distinct axes in application order (``"xyz"`` is Rz @ Ry @ Rx).
    previous : EulerCarry, optional
        Where the decomposition of the frames just before ``q`` ended (from
        :func:`euler_block`): the first frame then continues from it, as every later one
        does from its predecessor. Decomposing a clip block by block this way gives the same
        numbers, bit for bit, as decomposing it whole.

    Returns
    -------
    (F, len(order)) or (F, K, len(order)) array, radians
        Frame 0 is the principal solution (middle angle in [-90°, 90°]) unless
        ``previous`` is given. Each later frame takes whichever of the two Euler solutions
        ``(a, b, c)`` and ``(a + 180°, 180° - b, c + 180°)`` is closer to the previous
        frame, with each angle moved by a multiple of 360° to the value nearest the
        previous one. In gimbal lock (middle angle ±90°, where only a ± c is defined) the
        first and last angles are split so that they stay closest to the previous frame.

    Notes
    -----
    With fewer than three axes the rotation is assumed to lie in that family (as for
    rotations made from those channels). One axis: the twist angle about it. Two axes:
    the missing axis is placed in the middle, the three-axis decomposition is taken
    (its middle angle is then near 0), and the missing angle is dropped. Both are then
    unwrapped over frames as :func:`numpy.unwrap` does.
    """
    return euler_block(q, order, previous)[0]


def euler_block(
    q: np.ndarray, order: str, previous: EulerCarry | None = None
) -> tuple[np.ndarray, EulerCarry | None]:
    """:func:`euler_continuous` of one block of frames, and where it ends.

    Parameters
    ----------
    q : (F, 4) or (F, K, 4) array
        The block's unit quaternions; axis 0 is time.
    order : str
        Application order, as for :func:`euler_continuous`.
    previous : EulerCarry, optional
        The carry of the block before (None for the first block).

    Returns
    -------
    angles : (F, len(order)) or (F, K, len(order)) array, radians
    carry : EulerCarry or None
        To pass with the next block; ``previous`` for an empty block.

    Examples
    --------
    >>> carry, parts = None, []
    >>> for start in range(0, len(q), 4096):  # doctest: +SKIP
    ...     angles, carry = euler_block(q[start : start + 4096], "xyz", carry)
    ...     parts.append(angles)
    >>> np.array_equal(np.concatenate(parts), euler_continuous(q, "xyz"))  # doctest: +SKIP
    True
    """
    q = np.asarray(q, dtype=float)
    single = q.ndim == 2
    if single:
        q = q[:, None, :]
    order = order.lower()
    f, k = q.shape[:2]
    n = len(order)
    carry = previous
    if n == 0:
        out = np.zeros((f, k, 0))
    elif f == 0:
        out = np.zeros((0, k, n))
    elif n == 3:
        out = _euler3_continuous(q, order, None if previous is None else previous.angles)
        carry = EulerCarry(out[-1].copy(), np.zeros((k, n)), np.zeros((k, n)))
    else:
        if n == 1:
            # the twist about the one axis (exact for rotations about it)
            axis = 1 + "xyz".index(order)
            wrapped = 2.0 * np.arctan2(q[..., axis], q[..., 0])[..., None]
        else:
            full, keep = _complete_order(order)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                wrapped = _by_frames(lambda x: quat.to_euler(x, full)[..., keep], q)
        out, correction = _unwrap(wrapped, previous)
        carry = EulerCarry(out[-1].copy(), wrapped[-1].copy(), correction)
    return (out[:, 0] if single else out), carry


def _unwrap(p: np.ndarray, previous: EulerCarry | None) -> tuple[np.ndarray, np.ndarray]:
    """``numpy.unwrap(p, axis=0)`` continued from ``previous``, and its last running
    correction ``(K, n)``.

    The steps are numpy's own (period 2π, discontinuity π); the corrections are summed
    with a sequential ``cumsum`` that starts from the previous block's sum, so a clip
    unwrapped block by block gets the very numbers of one whole unwrap.
    """
    period = _TAU
    high = period / 2
    low = -high
    before = p if previous is None else np.concatenate([previous.wrapped[None], p])
    dd = np.diff(before, axis=0)
    ddmod = np.mod(dd - low, period) + low
    np.copyto(ddmod, high, where=(ddmod == low) & (dd > 0))
    correct = ddmod - dd
    np.copyto(correct, 0, where=abs(dd) < high)
    if previous is None:
        up = p.copy()
        if len(p) == 1:
            return up, np.zeros(p.shape[1:])
        sums = correct.cumsum(axis=0)
        up[1:] = p[1:] + sums
    else:
        sums = np.concatenate([previous.correction[None], correct]).cumsum(axis=0)[1:]
        up = p + sums
    return up, sums[-1].copy()


def _complete_order(order: str) -> tuple[str, list[int]]:
    """The three-axis order with the missing axis between the two of ``order``, and where."""
    missing = next(a for a in "xyz" if a not in order)
    return order[0] + missing + order[1], [0, 2]


# Frames per block of the element-wise decompositions and checks: their temporaries
# (rotation matrices of every frame and joint) stay a few tens of MB however long the clip.
_FRAME_BLOCK = 4096


def _by_frames(fn, *arrays: np.ndarray) -> np.ndarray:
    """``fn(*arrays)`` for a function that works frame by frame, in blocks of frames."""
    n = arrays[0].shape[0]
    if n <= _FRAME_BLOCK:
        return fn(*arrays)
    return np.concatenate([fn(*(a[i : i + _FRAME_BLOCK] for a in arrays))
                           for i in range(0, n, _FRAME_BLOCK)])


def _euler3_continuous(q: np.ndarray, order: str, previous: np.ndarray | None) -> np.ndarray:
    """Three-axis continuous decomposition of ``(F, K, 4)`` frames, continuing from the
    ``(K, 3)`` angles ``previous`` (frame 0 principal without them)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        principal = _by_frames(lambda x: quat.to_euler(x, order), q)  # (F, K, 3)
    alt = np.stack(
        [principal[..., 0] + math.pi, math.pi - principal[..., 1], principal[..., 2] + math.pi],
        axis=-1,
    )
    gimbal = np.abs(np.cos(principal[..., 1])) < 1e-7
    # In gimbal lock only a + s·c is determined; find s (±1) per order and sign of b.
    sign = np.ones(q.shape[:2])
    if np.any(gimbal):
        def same_family(p: np.ndarray, qq: np.ndarray) -> np.ndarray:
            probe = p.copy()
            probe[..., 0] += 0.1
            probe[..., 2] += 0.1
            return quat.angle_between(quat.from_euler(probe, order), qq) < 1e-6

        same = _by_frames(same_family, principal, q)
        sign = np.where(same, 1.0, -1.0)
    out = np.empty_like(principal)
    first = 0
    if previous is None:
        out[0] = principal[0]
        first = 1
    for i in range(first, q.shape[0]):
        prev = out[i - 1] if i else previous
        best = None
        best_d = None
        for cand in (principal[i], alt[i]):
            c = cand.copy()
            g = gimbal[i]
            if np.any(g):
                # slide along the gimbal family (a + t, b, c + s t) towards prev
                s = sign[i]
                t = ((prev[:, 0] - c[:, 0]) + s * (prev[:, 2] - c[:, 2])) / 2.0
                c[g, 0] += t[g]
                c[g, 2] += (s * t)[g]
            c = c + _TAU * np.round((prev - c) / _TAU)
            d = np.sum((c - prev) ** 2, axis=-1)
            if best is None:
                best, best_d = c, d
            else:
                take = d < best_d
                best = np.where(take[:, None], c, best)
                best_d = np.where(take, d, best_d)
        out[i] = best
    return out


def check_finite(motion: Motion) -> None:
    """Raise ValueError if the clip holds NaN or infinity (nothing could be written).

    Checked a block of frames at a time, so the check's temporaries stay small.
    """
    parts = [motion.root_positions, motion.rotations]
    if motion.translations is not None:
        parts.append(motion.translations)
    ok = bool(np.all(np.isfinite(motion.skeleton.offsets)))
    for p in parts:
        for i in range(0, len(p), _FRAME_BLOCK):
            ok = ok and bool(np.all(np.isfinite(p[i : i + _FRAME_BLOCK])))
    if not ok:
        raise ValueError(f"{motion.name or 'motion'}: non-finite values (NaN or infinity) "
                         "cannot be written")


def rotation_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Sign-invariant chord distance ``min(|a - b|, |a + b|)`` of quaternions, ``(...)``.

    About half the angle between the rotations, and exact near zero, where
    ``arccos`` (in :func:`motiongraph.core.quat.angle_between`) loses half the digits.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return np.minimum(np.linalg.norm(a - b, axis=-1), np.linalg.norm(a + b, axis=-1))


@dataclass(frozen=True, eq=False)
class RawAngles:
    """A joint's angle columns in a clip's raw numbers, known to give its rotations.

    Attributes
    ----------
    values : (F, C) float array
        The clip's raw numbers (``motion.raw.values``, not a copy).
    columns : tuple of int
        The joint's columns, in the order of the channels asked for.
    degrees : bool
        Whether they are degrees (else radians, converted by :meth:`block`).
    """

    values: np.ndarray
    columns: tuple[int, ...]
    degrees: bool

    def block(self, start: int, stop: int) -> np.ndarray:
        """The angles of frames ``start`` to ``stop``, ``(stop - start, len(columns))``,
        degrees."""
        vals = self.values[start:stop, list(self.columns)]
        return vals if self.degrees else np.rad2deg(vals)


def raw_rotation_angles(
    motion: Motion,
    joint: int,
    channels: Sequence[str],
    order: str,
    axis: np.ndarray | None = None,
    tol: float = 1e-9,
) -> RawAngles | None:
    """The file's own angle numbers for a joint, if they give exactly its rotations.

    Parameters
    ----------
    motion : Motion
        With ``raw`` channel values (from an AMC or BVH file).
    joint : int
        Joint index in ``motion.skeleton``.
    channels : sequence of str
        The rotation channels to be written, in column order (e.g. ``("rz", "rx", "ry")``).
    order : str
        Their application order (``"yxz"`` for that BVH line).
    axis : (4,) quaternion, optional
        The pre-rotation C of the written format: rotation = C · E(angles) · C⁻¹.
    tol : float
        Largest accepted :func:`rotation_distance` between the rotation the raw numbers
        give and ``motion.rotations[:, joint]``, over every frame.

    Returns
    -------
    RawAngles or None
        Where to read the ``(F, len(channels))`` degrees, a block of frames at a time; None
        when there is no raw data for these channels or it does not reproduce the rotations
        (raw numbers from another skeleton, or edited frames). AMC numbers are tried as
        degrees, then as radians. The check runs a block of frames at a time.
    """
    raw = motion.raw
    if raw is None or not channels or raw.values.shape[0] != motion.num_frames:
        return None
    cols = []
    for c in channels:
        try:
            cols.append(raw.layout.index((joint, c)))
        except ValueError:
            return None
    per_axis = [cols[list(channels).index("r" + a)] for a in order]
    units = (True, False) if raw.format == "amc" else (True,)
    for degrees in units:
        if all(_raw_block_fits(raw.values[i : i + _FRAME_BLOCK, per_axis],
                               motion.rotations[i : i + _FRAME_BLOCK, joint],
                               order, degrees, axis, tol)
               for i in range(0, motion.num_frames, _FRAME_BLOCK)):
            return RawAngles(raw.values, tuple(cols), degrees)
    return None


def _raw_block_fits(
    vals: np.ndarray, target: np.ndarray, order: str, degrees: bool,
    axis: np.ndarray | None, tol: float,
) -> bool:
    """Whether the ``(B, n)`` angles in application order give the ``(B, 4)`` rotations."""
    m = quat.from_euler(vals, order, degrees=degrees)
    if axis is not None:
        m = quat.mul(quat.mul(axis, m), quat.conj(axis))
    return bool(np.all(rotation_distance(m, target) <= tol))
