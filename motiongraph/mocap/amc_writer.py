"""Writing Acclaim AMC motion files (and the ASF skeleton beside them).

The skeleton is mapped to ASF bones by :func:`motiongraph.mocap.asf_writer.plan_asf`; each frame
is a frame number (from 1) and one line per bone with dofs, values in the ``dof`` order:
translations in ASF length units, angles in degrees (``:DEGREES``).

The format stores no frame rate, so the header records the clip's in a comment that other
readers skip, after the ``#!OML:ASF`` line::

    #!OML:ASF walk.asf
    # motiongraph: fps 30
    :FULLY-SPECIFIED
    :DEGREES

:func:`motiongraph.mocap.amc.read_amc` reads it back (an explicit rate overrides it).

Values
------
Rotation dofs: for a joint with axis C, the file holds the Euler angles of C⁻¹ · q · C in
the bone's dof order. Where the clip still holds the numbers it was read with (an AMC, or a
BVH joint whose channels the file keeps) and they reproduce the joint's rotations exactly,
those numbers are written, so AMC → AMC gives the same numbers to the printed precision
(the file's unwrapped root angles and its gimbal flips included). Otherwise the angles are
decomposed with continuity (:func:`motiongraph.mocap.channel_values.euler_continuous`), so curves do
not jump by 360° or flip between the two Euler solutions.

Translation dofs ``tx ty tz`` of the root are its world position; of another bone, the
offset of its start from rest, in its axis frame: t = C⁻¹ (offset(t) − rest offset). A
bone's ``l`` is the stretch of its children along its direction.
"""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from pathlib import Path
from typing import TextIO

import numpy as np

from motiongraph.core import quat
from motiongraph.core.atomic import atomic_open_group
from motiongraph.core.motion import Motion
from motiongraph.mocap.amc import FPS_COMMENT
from motiongraph.mocap.asf import AsfFile
from motiongraph.mocap.asf_writer import AsfPlan, asf_text, length_unit_for, plan_asf
from motiongraph.mocap.channel_values import (
    EulerCarry,
    RawAngles,
    check_finite,
    euler_block,
    raw_rotation_angles,
)
from motiongraph.mocap.rows_text import percent_codes

#: Frames whose values are computed at a time: the writer's memory beyond the clip is that
#: of one block.
BLOCK_FRAMES = 4096
#: Frames formatted into text and written at a time, within a block.
CHUNK_FRAMES = 512


def amc_value_blocks(
    motion: Motion, plan: AsfPlan
) -> tuple[list[tuple[str, int]], Iterator[np.ndarray]]:
    """The numbers of every AMC line, a block of frames at a time.

    Parameters
    ----------
    motion : Motion
    plan : AsfPlan
        From :func:`motiongraph.mocap.asf_writer.plan_asf` for ``motion.skeleton``.

    Returns
    -------
    lines : list of (bone name, value count)
        The bone lines of one frame, in order (the root first).
    blocks : iterator of (B, C) float arrays
        All values of each frame, in file units (ASF lengths, degrees), for
        :data:`BLOCK_FRAMES` frames after the other; each is computed as it is drawn (the
        Euler decomposition continuing from the block before). Which joints keep their raw
        numbers is decided, over every frame, before this function returns.

    Raises
    ------
    ValueError
        While drawing a block whose values come out non-finite.
    """
    sk = motion.skeleton
    specs = [("root", 0, plan.root_dof, plan.root_rot_order, sk.axes[0])]
    specs += [(b.name, b.joint, b.dof, b.rot_order, b.axis_q) for b in plan.bones
              if b.joint is not None and b.dof]
    lines = [(name, len(dof)) for name, _, dof, _, _ in specs]
    raw, decomposed = _rotation_sources(motion, specs)
    return lines, _value_blocks(motion, plan, specs, raw, decomposed)


def _rotation_sources(
    motion: Motion, specs: list
) -> tuple[dict[int, RawAngles], dict[str, list[int]]]:
    """Per AMC line with rotation dofs (by its index in ``specs``), where its angles come
    from: the raw numbers that reproduce them, or else (grouped by rotation order) a
    continuous decomposition of C⁻¹ q C."""
    raw: dict[int, RawAngles] = {}
    decomposed: dict[str, list[int]] = {}
    for i, (_, j, dof, rot_order, axis) in enumerate(specs):
        chans = [d for d in dof if d[0] == "r"]
        if not chans:
            continue
        found = raw_rotation_angles(motion, j, chans, rot_order, axis=axis)
        if found is None:
            decomposed.setdefault(rot_order, []).append(i)
        else:
            raw[i] = found
    return raw, decomposed


def _value_blocks(
    motion: Motion,
    plan: AsfPlan,
    specs: list,
    raw: dict[int, RawAngles],
    decomposed: dict[str, list[int]],
) -> Iterator[np.ndarray]:
    """The ``(B, C)`` values of the AMC lines, :data:`BLOCK_FRAMES` frames at a time."""
    sk = motion.skeleton
    f = motion.num_frames
    unit = plan.length_unit_m
    trans = motion.translations
    dof_of = {j: dof for _, j, dof, _, _ in specs}
    dir_of = {b.joint: b.vector / max(float(np.linalg.norm(b.vector)), 1e-300)
              for b in plan.bones if b.joint is not None}
    axes = {rot_order: np.array([specs[i][4] for i in items])
            for rot_order, items in decomposed.items()}
    carries: dict[str, EulerCarry | None] = dict.fromkeys(decomposed)
    for start in range(0, f, BLOCK_FRAMES):
        stop = min(start + BLOCK_FRAMES, f)
        angles = {i: r.block(start, stop) for i, r in raw.items()}
        for rot_order, items in decomposed.items():
            # the angles of C⁻¹ q C, one continuous decomposition per rotation order
            joints = [specs[i][1] for i in items]
            c = axes[rot_order]
            local = quat.mul(quat.mul(quat.conj(c), motion.rotations[start:stop, joints]), c)
            eul, carries[rot_order] = euler_block(local, rot_order, carries[rot_order])
            eul = np.rad2deg(eul)
            for k, i in enumerate(items):
                angles[i] = eul[:, k]
        with np.errstate(over="ignore"):  # an overflow is reported just below
            stretch: dict[int, np.ndarray] = {}  # metres, for bones with an 'l' dof
            blocks: list[np.ndarray] = []
            for i, (_, j, dof, _, axis) in enumerate(specs):
                block = np.zeros((stop - start, len(dof)))
                rot = [k for k, d in enumerate(dof) if d[0] == "r"]
                if rot:
                    block[:, rot] = angles[i]
                if j == 0:
                    for k, d in enumerate(dof):
                        if d[0] == "t":
                            axis_k = "xyz".index(d[1])
                            block[:, k] = motion.root_positions[start:stop, axis_k] / unit
                elif trans is not None:
                    if "l" in dof:
                        stretch[j] = _stretch(motion, j, dir_of[j], dof_of, start, stop)
                        block[:, dof.index("l")] = stretch[j] / unit
                    if any(d[0] == "t" for d in dof):
                        p = int(sk.parents[j])
                        moved = trans[start:stop, j] - sk.offsets[j]
                        if p in stretch:
                            moved = moved - stretch[p][:, None] * dir_of[p]
                        t = quat.mul_vec(quat.conj(axis), moved) / unit
                        for k, d in enumerate(dof):
                            if d[0] == "t":
                                block[:, k] = t[:, "xyz".index(d[1])]
                blocks.append(block)
            values = np.concatenate(blocks, axis=1) if blocks else np.zeros((stop - start, 0))
        if not np.all(np.isfinite(values)):
            raise ValueError(f"{motion.name or 'motion'}: non-finite values cannot be written")
        yield values


def _stretch(
    motion: Motion, j: int, direction: np.ndarray, dof_of: dict, start: int, stop: int
) -> np.ndarray:
    """(stop - start,) metres: how far joint j's children are pushed along its bone
    direction in those frames."""
    sk = motion.skeleton
    kids = sk.children(j)
    if not kids or motion.translations is None:
        return np.zeros(stop - start)
    # a child without translation dofs of its own shows the stretch alone
    plain = [c for c in kids if not any(d[0] == "t" for d in dof_of.get(c, ()))]
    c = (plain or kids)[0]
    return (motion.translations[start:stop, c] - sk.offsets[c]) @ direction


def amc_text(motion: Motion, plan: AsfPlan, precision: int = 6, asf_name: str = "") -> str:
    """The AMC file text of a clip, as one string (see :func:`write_amc_text`)."""
    out = io.StringIO()
    write_amc_text(out, motion, plan, precision, asf_name)
    return out.getvalue()


def write_amc_text(
    handle: TextIO, motion: Motion, plan: AsfPlan, precision: int = 6, asf_name: str = ""
) -> None:
    """Write the AMC text of a clip to an open text file, a block of frames at a time.

    Parameters
    ----------
    handle : text file
    motion : Motion
    plan : AsfPlan
        The skeleton's ASF mapping (:func:`motiongraph.mocap.asf_writer.plan_asf`).
    precision : int
        Digits after the decimal point (trailing zeros dropped).
    asf_name : str
        Skeleton file named in the ``#!OML:ASF`` header comment.

    The header's ``# motiongraph: fps RATE`` comment holds ``motion.fps`` exactly (the
    shortest decimal that reads back as the same float: 30 is ``30``, 1 / 0.0333 s is
    ``30.03003003003003``).

    Each block of :data:`BLOCK_FRAMES` frames has its values computed
    (:func:`amc_value_blocks`), checked and formatted, :data:`CHUNK_FRAMES` frames at a
    time: beyond the clip itself the memory used is that of one block, whatever the clip's
    length. A value that comes out non-finite raises ValueError with the text written so
    far ending within the frames (:func:`write_amc` then leaves no file).
    """
    lines, blocks = amc_value_blocks(motion, plan)
    rate = np.format_float_positional(float(motion.fps), trim="-")
    head = [f"#!OML:ASF {asf_name}" if asf_name else "#!OML:ASF", f"{FPS_COMMENT} {rate}",
            ":FULLY-SPECIFIED", ":DEGREES"]
    handle.write("\n".join(head) + "\n")
    # per bone line: its name (a literal of the '%' format) and the slice of a frame's
    # values it holds
    spans, k = [], 0
    for name, n in lines:
        spans.append((name.replace("%", "%%") + (" " if n else ""), k, k + n))
        k += n
    first = 1  # the frame number of the next line
    for values in blocks:
        for start in range(0, values.shape[0], CHUNK_FRAMES):
            codes, numbers = percent_codes(values[start : start + CHUNK_FRAMES], precision)
            fmt = "".join(
                f"{frame}\n" + "".join(name + " ".join(row[a:b]) + "\n" for name, a, b in spans)
                for frame, row in enumerate(codes, start=first)
            )
            handle.write(fmt % tuple(numbers))
            first += len(codes)


def write_amc(
    path: str | os.PathLike[str],
    motion: Motion,
    asf_path: str | os.PathLike[str] | None = None,
    precision: int = 6,
    *,
    source_asf: AsfFile | None = None,
    length_scale: float | None = None,
) -> AsfPlan:
    """Write a clip as AMC, and its skeleton as ASF when ``asf_path`` is given, atomically.

    Parameters
    ----------
    path : path-like
        The ``.amc`` file.
    motion : Motion
        Any clip (read from AMC or BVH, resampled, scaled, synthesised).
    asf_path : path-like, optional
        Where to write the matching ``.asf``. Without it only the AMC is written; its
        lines then fit the ASF the skeleton was read from (bones keep their dofs).
    precision : int
        Digits after the decimal point.
    source_asf : AsfFile, optional
        The ASF the clip was read with: keeps its length scale, bone ids, limits, masses,
        documentation and axis numbers.
    length_scale : float, optional
        ASF ``:units length`` to write (one unit is 0.0254 / length_scale metres). Default:
        the source's (CMU: 0.45), else the scale the raw AMC numbers were read with, else
        1.0 (one unit = one inch, for clips from BVH).

    Returns
    -------
    AsfPlan
        The bone mapping used (connector bones, dofs, length unit).

    Raises
    ------
    ValueError
        A clip with no frames, or with NaN or infinite values.

    Notes
    -----
    Both files are written to temporary files beside their targets (the AMC as it is
    computed and formatted, :data:`BLOCK_FRAMES` frames at a time, so the memory it takes
    beyond the clip does not grow with its length) and renamed only when both are
    complete, the ASF first (:func:`motiongraph.core.atomic.atomic_open_group`): any error
    leaves neither new file and no temporary file, and at no moment is a new AMC beside an
    old or missing ASF. A kill between the two renames can leave the new ASF beside the
    old AMC (or none).

    Examples
    --------
    >>> m = load_motion("16_15.amc")  # doctest: +SKIP
    >>> write_amc("copy.amc", m, "copy.asf")  # doctest: +SKIP
    """
    check_finite(motion)
    if motion.num_frames == 0:
        raise ValueError(f"{motion.name or 'motion'}: an AMC file needs at least one frame")
    unit = length_unit_for(motion, source_asf, length_scale)
    plan = plan_asf(motion.skeleton, unit, source_asf, motion)
    asf_name = Path(asf_path).name if asf_path is not None else (
        Path(source_asf.path).name if source_asf is not None else "")
    paths = [path] if asf_path is None else [asf_path, path]
    with atomic_open_group(paths, "w", newline="\n") as handles:
        if asf_path is not None:
            handles[0].write(asf_text(plan, precision))
        write_amc_text(handles[-1], motion, plan, precision, asf_name)
    return plan
