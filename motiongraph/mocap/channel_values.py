"""Channel values the ASF, AMC and BVH writers share.

Each writer turns a :class:`~motiongraph.core.motion.Motion` into rows of numbers: it
refuses non-finite clips (:func:`check_finite`), writes the source file's own angle
numbers where they reproduce the rotations exactly (:func:`raw_rotation_values`), and
otherwise decomposes the rotations into Euler angles without jumps between frames
(:func:`euler_continuous`). :func:`format_number` and :func:`format_rows` print the
numbers so that a value read from a file with at most that many digits is written back
unchanged.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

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


def euler_continuous(q: np.ndarray, order: str) -> np.ndarray:
    """Euler angles of rotations over frames, without jumps.

    Parameters
    ----------
    q : (F, 4) or (F, K, 4) array
        Unit quaternions; axis 0 is time.
    order : str
        One to three distinct axes in application order (``"xyz"`` is Rz @ Ry @ Rx).

    Returns
    -------
    (F, len(order)) or (F, K, len(order)) array, radians
        Frame 0 is the principal solution (middle angle in [-90°, 90°]). Each later
        frame takes whichever of the two Euler solutions ``(a, b, c)`` and
        ``(a + 180°, 180° - b, c + 180°)`` is closer to the previous frame, with each angle
        moved by a multiple of 360° to the value nearest the previous one. In gimbal lock
        (middle angle ±90°, where only a ± c is defined) the first and last angles are
        split so that they stay closest to the previous frame.

    Notes
    -----
    With fewer than three axes the rotation is assumed to lie in that family (as for
    rotations made from those channels). One axis: the twist angle about it. Two axes:
    the missing axis is placed in the middle, the three-axis decomposition is taken
    (its middle angle is then near 0), and the missing angle is dropped. Both are then
    unwrapped over frames.
    """
    q = np.asarray(q, dtype=float)
    single = q.ndim == 2
    if single:
        q = q[:, None, :]
    order = order.lower()
    f, k = q.shape[:2]
    n = len(order)
    if n == 0:
        out = np.zeros((f, k, 0))
    elif f == 0:
        out = np.zeros((0, k, n))
    elif n == 3:
        out = _euler3_continuous(q, order)
    elif n == 1:
        # the twist about the one axis (exact for rotations about it)
        axis = 1 + "xyz".index(order)
        out = np.unwrap(2.0 * np.arctan2(q[..., axis], q[..., 0]), axis=0)[..., None]
    else:
        full, keep = _complete_order(order)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            angles = _by_frames(lambda x: quat.to_euler(x, full)[..., keep], q)
        out = np.unwrap(angles, axis=0)
    return out[:, 0] if single else out


def _complete_order(order: str) -> tuple[str, list[int]]:
    """The three-axis order with the missing axis between the two of ``order``, and where."""
    missing = next(a for a in "xyz" if a not in order)
    return order[0] + missing + order[1], [0, 2]


# Frames per block of the element-wise decompositions: their temporaries (rotation
# matrices of every frame and joint) stay a few tens of MB however long the clip is.
_FRAME_BLOCK = 4096


def _by_frames(fn, *arrays: np.ndarray) -> np.ndarray:
    """``fn(*arrays)`` for a function that works frame by frame, in blocks of frames."""
    n = arrays[0].shape[0]
    if n <= _FRAME_BLOCK:
        return fn(*arrays)
    return np.concatenate([fn(*(a[i : i + _FRAME_BLOCK] for a in arrays))
                           for i in range(0, n, _FRAME_BLOCK)])


def _euler3_continuous(q: np.ndarray, order: str) -> np.ndarray:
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
    out[0] = principal[0]
    for i in range(1, q.shape[0]):
        prev = out[i - 1]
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
    """Raise ValueError if the clip holds NaN or infinity (nothing could be written)."""
    parts = [motion.root_positions, motion.rotations, motion.skeleton.offsets]
    if motion.translations is not None:
        parts.append(motion.translations)
    if not all(np.all(np.isfinite(p)) for p in parts):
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


def raw_rotation_values(
    motion: Motion,
    joint: int,
    channels: Sequence[str],
    order: str,
    axis: np.ndarray | None = None,
    tol: float = 1e-9,
) -> np.ndarray | None:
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
        give and ``motion.rotations[:, joint]``.

    Returns
    -------
    (F, len(channels)) array in degrees, or None
        None when there is no raw data for these channels or it does not reproduce the
        rotations (raw numbers from another skeleton, or edited frames). AMC numbers are
        tried as degrees, then as radians.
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
    vals = raw.values[:, cols]
    per_axis = [list(channels).index("r" + a) for a in order]
    target = motion.rotations[:, joint]
    units = (True, False) if raw.format == "amc" else (True,)
    for degrees in units:
        m = quat.from_euler(vals[:, per_axis], order, degrees=degrees)
        if axis is not None:
            m = quat.mul(quat.mul(axis, m), quat.conj(axis))
        if np.all(rotation_distance(m, target) <= tol):
            return vals if degrees else np.rad2deg(vals)
    return None
