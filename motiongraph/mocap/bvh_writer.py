"""Writing BVH (Biovision Hierarchy) files.

Layout
------
Every joint of the skeleton that is not a leaf end site becomes a ``ROOT``/``JOINT`` named
after it, at its bone start (``OFFSET`` = its rest offset); end-site joints become
``End Site`` blocks. The root has six channels, positions first; every other joint has
three rotation channels, so standard readers (Blender, pybvh) that expect exactly that
import the file. Dof-less joints (CMU's ``lhipjoint``) get three rotation channels of
zeros. Joints whose offset changes over time (translation channels, or an ASF ``l``
stretch on the parent) get ``Xposition Yposition Zposition`` first; as in the reader,
those values *replace* the OFFSET.

Rotation channels
-----------------
``CHANNELS 3 Zrotation Xrotation Yrotation`` means Rz @ Rx @ Ry (see
:mod:`motiongraph.mocap.bvh`). By default a joint whose rotation order has three axes keeps that
order (a BVH joint its channel listing; an ASF ``dof rx ry rz`` joint, X applied first, is
written ``Zrotation Yrotation Xrotation``, so where its axis is zero the numbers are the
AMC's), and any other joint is written ``Zrotation Yrotation Xrotation``. Where the clip
still holds the numbers it was read with and they reproduce the rotations, those are
written (BVH → BVH keeps the file's numbers); otherwise the angles are decomposed with
continuity (:func:`motiongraph.mocap.channel_values.euler_continuous`).

Units: lengths are written in ``unit_m`` metres per unit, centimetres by default.
"""

from __future__ import annotations

import io
import os
import re
from collections.abc import Iterator
from typing import TextIO

import numpy as np

from motiongraph.core import conventions
from motiongraph.core.atomic import atomic_open
from motiongraph.core.motion import Motion
from motiongraph.core.skeleton import Skeleton
from motiongraph.mocap.channel_values import (
    EulerCarry,
    RawAngles,
    check_finite,
    euler_block,
    format_number,
    raw_rotation_angles,
)
from motiongraph.mocap.rows_text import rows_text

#: Frames whose channel values are computed at a time: the writer's memory beyond the
#: clip is that of one block (about 1 KB a frame for a 31-joint skeleton, plus temporaries).
BLOCK_FRAMES = 4096
#: Frames formatted into text and written at a time, within a block.
CHUNK_FRAMES = 512
#: Rotation channel listing for joints without three rotation channels of their own.
DEFAULT_CHANNEL_ORDER = "zyx"
_BAD_NAME = re.compile(r"[\s{}]")
_AXIS_NAME = {"x": "X", "y": "Y", "z": "Z"}


def _listing(skeleton: Skeleton, j: int, channel_order: str | None) -> str:
    """Rotation channel listing of joint j, e.g. ``"zxy"`` for Zrotation Xrotation Yrotation.

    A joint whose rotation order has three axes keeps it (the listing is the application
    order reversed); others get :data:`DEFAULT_CHANNEL_ORDER`.
    """
    if channel_order is not None:
        return channel_order
    order = skeleton.rot_orders[j]
    if len(order) == 3 and len(set(order)) == 3:
        return order[::-1]
    return DEFAULT_CHANNEL_ORDER


def _moving_offset(motion: Motion, j: int) -> bool:
    sk = motion.skeleton
    if j == 0:
        return True
    if any(c[0] == "t" for c in sk.channels[j]):
        return True
    if motion.translations is None or motion.num_frames == 0:
        return False
    return bool(np.any(motion.translations[:, j] != sk.offsets[j]))


def bvh_text(
    motion: Motion,
    unit_m: float = conventions.BVH_DEFAULT_UNIT_M,
    precision: int = 6,
    channel_order: str | None = None,
) -> str:
    """The BVH file text of a clip (see :func:`write_bvh`), as one string."""
    out = io.StringIO()
    write_bvh_text(out, motion, unit_m, precision, channel_order)
    return out.getvalue()


def write_bvh_text(
    handle: TextIO,
    motion: Motion,
    unit_m: float = conventions.BVH_DEFAULT_UNIT_M,
    precision: int = 6,
    channel_order: str | None = None,
) -> None:
    """Write the BVH text of a clip to an open text file, a block of frames at a time.

    Parameters are those of :func:`write_bvh`. The options, the clip's values (finite)
    and which joints keep their raw numbers are checked before the first character is
    written. Then each block of :data:`BLOCK_FRAMES` frames has its ``(B, C)`` channel
    values computed (the Euler decomposition continuing from the block before), checked
    and written as text, :data:`CHUNK_FRAMES` lines at a time: beyond the clip itself, the
    memory used is that of one block, however many frames the clip has.

    Raises
    ------
    ValueError
        A bad option or a non-finite clip (before anything is written), or a channel value
        that comes out non-finite (a length overflowing in ``unit_m``): then the text
        written so far ends within the frames (:func:`write_bvh` leaves no file).
    """
    head, blocks = _bvh_layout(motion, unit_m, precision, channel_order)
    handle.write("\n".join(head) + "\n")
    for values in blocks:
        _write_rows(handle, values, precision)


def _write_rows(handle: TextIO, values: np.ndarray, precision: int) -> None:
    """Write ``(F, C)`` values as F lines of C numbers (:func:`rows_text`), in chunks."""
    for start in range(0, values.shape[0], CHUNK_FRAMES):
        handle.write(rows_text(values[start : start + CHUNK_FRAMES], precision))


def _bvh_layout(
    motion: Motion, unit_m: float, precision: int, channel_order: str | None
) -> tuple[list[str], Iterator[np.ndarray]]:
    """The lines up to ``Frame Time``, and the ``(B, C)`` channel values of the frames, one
    block of :data:`BLOCK_FRAMES` after the other (computed as they are drawn)."""
    if not unit_m > 0:
        raise ValueError(f"unit_m must be positive, got {unit_m}")
    if channel_order is not None:
        channel_order = channel_order.lower()
        if len(channel_order) != 3 or set(channel_order) != {"x", "y", "z"}:
            raise ValueError(f"channel_order must list x, y and z once, got {channel_order!r}")
    check_finite(motion)
    sk = motion.skeleton
    f = motion.num_frames
    names = _bvh_names(sk)
    fmt = lambda v: format_number(float(v), precision)  # noqa: E731
    written = [
        j for j in range(sk.num_joints) if not sk.is_leaf_end_site(j) or _moving_offset(motion, j)
    ]
    listing = {j: _listing(sk, j, channel_order) for j in written}
    raw, decomposed = _rotation_sources(motion, listing)
    head: list[str] = ["HIERARCHY"]
    columns: list[tuple[bool, int]] = []  # (positions?, joint) of each group of 3 columns

    def end_site(offset: np.ndarray, pad: str) -> None:
        head.append(f"{pad}End Site")
        head.append(f"{pad}{{")
        head.append(f"{pad}  OFFSET " + " ".join(fmt(v / unit_m) for v in offset))
        head.append(f"{pad}}}")

    # Depth first with an explicit stack, so a skeleton of any depth is written: an
    # ("open", j, depth) item writes joint j's header and queues its children and then its
    # ("close", j, depth) item, which writes a moving tip's End Site and the closing brace.
    stack: list[tuple[str, int, int]] = [("open", 0, 0)]
    while stack:
        step, j, depth = stack.pop()
        pad = "  " * depth
        if step == "close":
            if sk.is_leaf_end_site(j):
                # a tip that moves (an ASF 'l' stretch) needs channels: a joint ending here
                end_site(np.zeros(3), pad + "  ")
            head.append(f"{pad}}}")
            continue
        if j not in listing:
            end_site(sk.offsets[j], pad)
            continue
        head.append(f"{pad}{'ROOT' if j == 0 else 'JOINT'} {names[j]}")
        head.append(f"{pad}{{")
        head.append(f"{pad}  OFFSET " + " ".join(fmt(v / unit_m) for v in sk.offsets[j]))
        labels: list[str] = []
        if _moving_offset(motion, j):
            labels += ["Xposition", "Yposition", "Zposition"]
            columns.append((True, j))
        labels += [_AXIS_NAME[a] + "rotation" for a in listing[j]]
        columns.append((False, j))
        head.append(f"{pad}  CHANNELS {len(labels)} " + " ".join(labels))
        stack.append(("close", j, depth))
        stack.extend(("open", c, depth + 1) for c in reversed(sk.children(j)))

    head += ["MOTION", f"Frames: {f}", f"Frame Time: {1.0 / motion.fps:.10g}"]
    return head, _value_blocks(motion, columns, raw, decomposed, unit_m)


def _rotation_sources(
    motion: Motion, listing: dict[int, str]
) -> tuple[dict[int, RawAngles], dict[str, list[int]]]:
    """Per joint, where its rotation channels come from: the raw numbers that reproduce
    them, or else (grouped by channel listing) a continuous decomposition."""
    raw: dict[int, RawAngles] = {}
    decomposed: dict[str, list[int]] = {}
    for j, lst in listing.items():
        found = raw_rotation_angles(motion, j, ["r" + a for a in lst], lst[::-1])
        if found is None:
            decomposed.setdefault(lst, []).append(j)
        else:
            raw[j] = found
    return raw, decomposed


def _value_blocks(
    motion: Motion,
    columns: list[tuple[bool, int]],
    raw: dict[int, RawAngles],
    decomposed: dict[str, list[int]],
    unit_m: float,
) -> Iterator[np.ndarray]:
    """The ``(B, C)`` channel values of each block of :data:`BLOCK_FRAMES` frames: positions
    in BVH units, rotations in degrees in each joint's listing order."""
    sk = motion.skeleton
    f = motion.num_frames
    carries: dict[str, EulerCarry | None] = dict.fromkeys(decomposed)
    for start in range(0, f, BLOCK_FRAMES):
        stop = min(start + BLOCK_FRAMES, f)
        angles = {j: r.block(start, stop) for j, r in raw.items()}
        for lst, joints in decomposed.items():
            # applied last-to-first; one continuous decomposition for all joints of an order
            eul, carries[lst] = euler_block(motion.rotations[start:stop, joints], lst[::-1],
                                            carries[lst])
            eul = np.rad2deg(eul)
            for k, j in enumerate(joints):
                angles[j] = eul[:, k, ::-1]
        with np.errstate(over="ignore"):  # an overflow is reported just below
            parts = []
            for positions, j in columns:
                if not positions:
                    parts.append(angles[j])
                elif j == 0:
                    parts.append(motion.root_positions[start:stop] / unit_m)
                elif motion.translations is not None:
                    parts.append(motion.translations[start:stop, j] / unit_m)
                else:
                    parts.append(np.broadcast_to(sk.offsets[j], (stop - start, 3)) / unit_m)
            values = np.concatenate(parts, axis=1)
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{motion.name or 'motion'}: non-finite values cannot be written")
        yield values


def _bvh_names(sk: Skeleton) -> list[str]:
    """Joint names usable in BVH (no spaces or braces), unique."""
    out: list[str] = []
    seen: set[str] = set()
    for name in sk.names:
        n = _BAD_NAME.sub("_", name) or "joint"
        while n in seen:
            n += "_"
        seen.add(n)
        out.append(n)
    return out


def write_bvh(
    path: str | os.PathLike[str],
    motion: Motion,
    unit_m: float = conventions.BVH_DEFAULT_UNIT_M,
    precision: int = 6,
    channel_order: str | None = None,
) -> None:
    """Write a clip as BVH, atomically.

    Parameters
    ----------
    path : path-like
    motion : Motion
        Any clip (from AMC or BVH, resampled, scaled, synthesised).
    unit_m : float
        Metres per BVH length unit (0.01: centimetres).
    precision : int
        Digits after the decimal point (trailing zeros dropped). At 6, positions are exact
        to 5e-7 units and angles to 5e-7°.
    channel_order : str, optional
        Rotation channel listing for every joint, e.g. ``"zxy"`` for ``Zrotation Xrotation
        Yrotation`` (that is Rz @ Rx @ Ry). Default: each joint's own rotation order when it
        has three axes, else ``"zyx"``.

    Notes
    -----
    ``Frame Time`` is 1 / fps with 10 significant digits (120 Hz: 0.008333333333).
    Re-reading the file with :func:`motiongraph.mocap.bvh.read_bvh` gives the same world joint
    positions to the printed precision; end sites get the reader's names
    (``{parent}_end``).

    The file is written as it is computed and formatted, :data:`BLOCK_FRAMES` frames at a
    time (:func:`write_bvh_text`), into a temporary file renamed over ``path`` at the end,
    so the memory it takes beyond the clip does not grow with the clip's length.

    Examples
    --------
    >>> write_bvh("16_15.bvh", load_motion("16_15.amc"))  # doctest: +SKIP
    """
    with atomic_open(path, "w", newline="\n") as handle:
        write_bvh_text(handle, motion, unit_m, precision, channel_order)
