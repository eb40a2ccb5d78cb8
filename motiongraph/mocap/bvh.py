"""BVH (Biovision Hierarchy) files: reading.

Read: HIERARCHY / MOTION, any channel order per joint, 3 or 6 (or any subset of the six)
channels on any joint, End Sites, ``Frame Time``, CRLF line endings, and trailing blank lines
or odd whitespace. Position channels on a joint *replace* its OFFSET (in some files the
root OFFSET repeats the first frame's position, so adding would move it twice).

A ``CHANNELS 3 Zrotation Xrotation Yrotation`` line means the local rotation matrix
Rz @ Rx @ Ry: the listed axes are applied last-to-first, application order ``"yxz"``.

Units: BVH files do not state theirs. Lengths are read as centimetres by default
(``unit_m=0.01``); pass another scale for files in metres or inches.

Nothing in a file is taken on trust (bounds in :mod:`motiongraph.mocap.limits`): the
hierarchy is parsed without recursion up to a depth limit, in time linear in the number
of joints; at least one joint must have channels; ``Frames:`` must equal the number of
frame lines present (one frame a line) before anything is allocated; ``Frame Time`` must
give a rate within bounds and every number must be finite and bounded.
"""

from __future__ import annotations

import bisect
import os
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from motiongraph.core import conventions, quat
from motiongraph.core.errors import FormatError
from motiongraph.core.motion import Motion, RawChannels
from motiongraph.core.skeleton import Skeleton
from motiongraph.mocap.limits import (
    MAX_ABS_VALUE,
    MAX_DEPTH,
    MAX_FPS,
    MAX_JOINT_FRAMES,
    MAX_UNIT_M,
    MIN_FPS,
    MIN_UNIT_M,
)
from motiongraph.mocap.textio import BLOCK_CHARS as TEXT_BLOCK_CHARS
from motiongraph.mocap.textio import check_range, parse_float, parse_int, quote, text_blocks

_CHANNELS = {
    "xposition": "tx",
    "yposition": "ty",
    "zposition": "tz",
    "xrotation": "rx",
    "yrotation": "ry",
    "zrotation": "rz",
}
_NAME_OK = re.compile(r"^[^\s{}]+$")
#: Characters read at a time (a module value, so that tests can make blocks small).
BLOCK_CHARS = TEXT_BLOCK_CHARS
#: Most characters of hierarchy before MOTION: some 150,000 joints, far beyond any rig,
#: and a bound on the hierarchy's tokens, which are parsed whole.
MAX_HIERARCHY_CHARS = 1 << 24


def read_bvh(
    path: str | os.PathLike[str], unit_m: float = conventions.BVH_DEFAULT_UNIT_M
) -> Motion:
    """Read a BVH file.

    Parameters
    ----------
    path : path-like
    unit_m : float
        Metres per file length unit (0.01 for centimetres, the default), from
        :data:`~motiongraph.mocap.limits.MIN_UNIT_M` to ``MAX_UNIT_M``.

    Returns
    -------
    Motion
        Root positions in metres, local rotations, fps = 1 / Frame Time, and the raw numbers.

    Raises
    ------
    FormatError
        Naming the file, line, what was expected and what was found; also for a
        ``unit_m`` out of range (a FormatError is a ValueError).
    """
    if not MIN_UNIT_M <= unit_m <= MAX_UNIT_M:
        raise FormatError(path, None, f"a BVH unit from {MIN_UNIT_M:g} to {MAX_UNIT_M:g} "
                          "metres", quote(repr(unit_m)))
    return _BvhReader(str(path), unit_m).read()


class _BvhReader:
    """Reads the file a block at a time (:func:`~motiongraph.mocap.textio.text_blocks`):
    the hierarchy whole (it is bounded), then the frames block by block."""

    def __init__(self, path: str, unit_m: float) -> None:
        self.path = path
        self.unit = unit_m
        #: the hierarchy's tokens; their line numbers are worked out only for a message
        self.tokens: list[str] = []
        self.head: list[str] = []
        self.token_ends: list[int] | None = None
        self.k = 0

    def err(self, line: int | None, expected: str, found: str) -> FormatError:
        return FormatError(self.path, line, expected, found)

    def line(self, k: int) -> int | None:
        """1-based line of hierarchy token ``k`` (the last token's for k past the end)."""
        if not self.tokens:
            return None
        if self.token_ends is None:
            ends, total = [], 0
            for raw in self.head:
                total += len(raw.replace("{", " { ").replace("}", " } ").split())
                ends.append(total)
            self.token_ends = ends
        return bisect.bisect_right(self.token_ends, min(k, len(self.tokens) - 1)) + 1

    def read(self) -> Motion:
        blocks = text_blocks(self.path, "a BVH motion", block_chars=BLOCK_CHARS)
        head: list[str] = []
        held = 0
        after: tuple[int, list[str]] | None = None  # the block's lines after MOTION
        for first, text in blocks:
            lines = _lines(text)
            for i, raw in enumerate(lines):
                if raw.strip().upper() == "MOTION":
                    head.extend(lines[:i])
                    after = (first + i + 1, lines[i + 1 :])
                    break
            else:
                held += len(text)
                if held > MAX_HIERARCHY_CHARS:
                    raise self.err(first, f"MOTION within {MAX_HIERARCHY_CHARS} characters "
                                   "of hierarchy", "more hierarchy")
                head.extend(lines)
                continue
            break
        self.head = head
        # one split of the whole hierarchy: the same tokens as line by line, at C speed
        self.tokens = "\n".join(self.head).replace("{", " { ").replace("}", " } ").split()
        self.parse_hierarchy()
        if after is None:
            raise self.err(self.line(len(self.tokens)), "a MOTION section", "the end of the file")
        if self.k < len(self.tokens):
            raise self.err(self.line(self.k), "MOTION after the hierarchy",
                           quote(self.tokens[self.k]))

        def line_blocks():
            yield after
            for first, text in blocks:
                yield first, _lines(text)

        values, fps = self.parse_motion(line_blocks(), after[0] - 1)
        return self.build(values, fps)

    # -- hierarchy -----------------------------------------------------------------------
    def take(self, expected: str) -> tuple[str, int]:
        """The next token and its index."""
        k = self.k
        if k >= len(self.tokens):
            raise self.err(self.line(k), expected, "the end of the hierarchy")
        self.k = k + 1
        return self.tokens[k], k

    def expect(self, word: str) -> None:
        tok, at = self.take(f"'{word}'")
        if tok.upper() != word.upper():
            raise self.err(self.line(at), f"'{word}'", quote(tok))

    def parse_hierarchy(self) -> None:
        if not self.tokens:
            raise self.err(None, "a BVH file starting with HIERARCHY", "no content")
        tok, at = self.take("HIERARCHY")
        if tok.upper() != "HIERARCHY":
            raise self.err(self.line(at), "HIERARCHY", quote(tok))
        self.names: list[str] = []
        self.name_set: set[str] = set()
        self.parents: list[int] = []
        self.offsets: list[np.ndarray] = []
        self.chans: list[tuple[str, ...]] = []
        self.ends: list[bool] = []
        tok, at = self.take("ROOT")
        if tok.upper() != "ROOT":
            raise self.err(self.line(at), "ROOT", quote(tok))
        # The joints being read, innermost last: [joint index, token index of its keyword,
        # has an OFFSET]. An explicit stack instead of recursion: depth is bounded by
        # MAX_DEPTH alone.
        self.open: list[list] = []
        self.open_joint(-1, at)
        while self.open:
            self.parse_item()
        if self.k < len(self.tokens) and self.tokens[self.k].upper() == "ROOT":
            raise self.err(self.line(self.k), "MOTION (one ROOT per file)", "a second ROOT")

    def open_joint(self, parent: int, at: int, end_site: bool = False) -> None:
        """Read a joint's name (or ``Site``) and ``{``, and push it on the open stack."""
        if len(self.open) + 1 >= MAX_DEPTH:
            raise self.err(self.line(at), f"a joint hierarchy under {MAX_DEPTH} levels deep",
                           "deeper nesting")
        if end_site:
            site, sat = self.take("'Site' after 'End'")
            if site.upper() != "SITE":
                raise self.err(self.line(sat), "'Site' after 'End'", quote(site))
            base = self.names[parent] + "_end"
            name = base
            n = 1
            while name in self.name_set:
                n += 1
                name = f"{base}{n}"
        else:
            name, nat = self.take("a joint name")
            if name in ("{", "}") or not _NAME_OK.match(name):
                raise self.err(self.line(nat), "a joint name", quote(name))
            if name in self.name_set:
                raise self.err(self.line(nat), "a unique joint name", f"'{quote(name)}' again")
        self.names.append(name)
        self.name_set.add(name)
        self.parents.append(parent)
        self.offsets.append(np.zeros(3))
        self.chans.append(())
        self.ends.append(end_site)
        self.expect("{")
        self.open.append([len(self.names) - 1, at, False])

    def parse_item(self) -> None:
        """Read one item of the innermost open joint: OFFSET, CHANNELS, a child or ``}``."""
        top = self.open[-1]
        index = top[0]
        end_site = self.ends[index]
        tok, at = self.take("'}'")
        key = tok.upper()
        if key == "}":
            if not top[2]:
                raise self.err(self.line(top[1]), f"an OFFSET for '{quote(self.names[index])}'",
                               "none")
            self.open.pop()
        elif key == "OFFSET":
            self.offsets[index] = np.array([self.offset_number(index) for _ in range(3)])
            top[2] = True
        elif key == "CHANNELS" and not end_site:
            self.chans[index] = self.channel_list(index)
        elif key == "JOINT" and not end_site:
            self.open_joint(index, at)
        elif key == "END" and not end_site:
            self.open_joint(index, at, end_site=True)
        else:
            raise self.err(self.line(at), "OFFSET, CHANNELS, JOINT, End Site or '}'", quote(tok))

    def offset_number(self, index: int) -> float:
        t, at = self.take("3 OFFSET numbers")
        try:
            value = float(t)
        except ValueError:
            value = float("nan")
        if -MAX_ABS_VALUE <= value <= MAX_ABS_VALUE:  # (NaN fails this too)
            return value
        # the checked conversion, for its message
        what = f"an OFFSET number for '{quote(self.names[index])}'"
        return parse_float(t, self.path, self.line(at), what)

    def channel_list(self, index: int) -> tuple[str, ...]:
        t, at = self.take("a channel count")
        if not (t.isascii() and t.isdigit()) or len(t) > 1 or not 0 <= int(t) <= 6:
            raise self.err(self.line(at), "a channel count from 0 to 6", quote(t))
        chans: list[str] = []
        for _ in range(int(t)):
            c, cat = self.take("a channel name")
            mapped = _CHANNELS.get(c.lower())
            if mapped is None:
                raise self.err(self.line(cat), "a channel such as Xposition or Zrotation",
                               quote(c))
            if mapped in chans:
                raise self.err(self.line(cat),
                               f"each channel once for '{quote(self.names[index])}'", quote(c))
            chans.append(mapped)
        return tuple(chans)

    # -- motion --------------------------------------------------------------------------
    def parse_motion(self, blocks: Iterator[tuple[int, list[str]]], motion_line: int
                     ) -> tuple[np.ndarray, float]:
        """The frames after the MOTION line (number ``motion_line``), from blocks of lines
        (each with the number of its first line)."""
        width = sum(len(c) for c in self.chans)
        if width == 0:
            # a frame line would be empty: nothing could say how many frames there are
            raise self.err(motion_line, "CHANNELS on at least one joint",
                           "no channels in the hierarchy")
        frames = None
        frames_line = motion_line
        frame_time = None
        line = motion_line  # the last line read
        first, lines = motion_line + 1, []
        at = 0
        while frames is None or frame_time is None:
            if at == len(lines):
                got = next(blocks, None)
                if got is None:
                    raise self.err(line, "'Frames:' and 'Frame Time:' after MOTION",
                                   "the end of the file")
                (first, lines), at = got, 0
                continue
            s = lines[at].strip()
            line = first + at
            at += 1
            if not s:
                continue
            low = s.lower()
            if low.startswith("frames:"):
                t = s.split(":", 1)[1].strip()
                if not (t.isascii() and t.isdigit()):
                    raise self.err(line, "'Frames: N' with a whole number", quote(s))
                frames = parse_int(t, self.path, line, "a frame count")
                frames_line = line
            elif low.startswith("frame time:"):
                t = s.split(":", 1)[1].strip()
                frame_time = parse_float(t, self.path, line, "a Frame Time in seconds")
                if frame_time <= 0:
                    raise self.err(line, "a positive Frame Time", quote(t))
                check_range(frame_time, 1.0 / MAX_FPS, 1.0 / MIN_FPS, self.path, line,
                            "a Frame Time in seconds", t)
            else:
                what = "'Frames: N'" if frames is None else "'Frame Time: T'"
                raise self.err(line, what, quote(s))
        joints = len(self.names)
        if frames * joints > MAX_JOINT_FRAMES:
            raise self.err(frames_line, f"at most {MAX_JOINT_FRAMES} frames × joints",
                           f"{frames} frames × {joints} joints")
        # Frame lines a block at a time. The fast path takes a block whose every line holds
        # one frame, while the count stays within 'Frames:'; the slow path finds and names
        # whatever is wrong. Nothing is allocated beyond the lines present.
        pieces: list[np.ndarray] = []
        done = 0
        last = line
        block: tuple[int, list[str]] | None = (first + at, lines[at:])
        while block is not None:
            first, lines = block
            rows = [r for r in lines if r.strip()]
            values = None
            if rows and done + len(rows) <= frames and all(len(r.split()) == width
                                                           for r in rows):
                try:
                    values = np.array(" ".join(rows).split(), dtype=np.float64).reshape(
                        len(rows), width)
                except ValueError:
                    values = None
                if values is not None and not np.all(np.abs(values) <= MAX_ABS_VALUE):
                    values = None  # (NaN fails the comparison too)
            if values is None and rows:
                values = self.slow_rows(lines, first, frames - done, frames, width)
            if rows:
                pieces.append(values)
                done += len(rows)
                last = first + max(k for k, r in enumerate(lines) if r.strip())
            block = next(blocks, None)
        if done != frames:
            raise self.err(last, f"{frames} frames as 'Frames:' says",
                           f"{done} (truncated file?)")
        values = np.concatenate(pieces) if pieces else np.empty((0, width))
        return values, _snap_fps(1.0 / frame_time)

    def slow_rows(self, lines: list[str], first: int, room: int, frames: int, width: int
                  ) -> np.ndarray:
        """The frames of one block of lines (the first is number ``first``), line by line,
        with at most ``room`` more of the ``frames`` 'Frames:' states."""
        rows = []
        for k, raw in enumerate(lines):
            s = raw.split()
            if not s:
                continue
            line = first + k
            if len(rows) == room:
                raise self.err(line, f"{frames} frames as 'Frames:' says", "more data")
            if len(s) != width:
                raise self.err(line, f"{width} channel values a frame", f"{len(s)} values")
            rows.append([parse_float(t, self.path, line, "a channel value") for t in s])
        return np.array(rows, dtype=np.float64).reshape(len(rows), width)

    # -- model ---------------------------------------------------------------------------
    def build(self, values: np.ndarray, fps: float) -> Motion:
        n = len(self.names)
        rot_orders = ["".join(c[1] for c in reversed(ch) if c[0] == "r") for ch in self.chans]
        skeleton = Skeleton(
            tuple(self.names),
            np.array(self.parents),
            np.array(self.offsets) * self.unit,
            tuple(self.chans),
            tuple(rot_orders),
            quat.identity((n,)),
            np.array(self.ends),
        )
        frames = values.shape[0]
        rotations = quat.identity((frames, n))
        root_pos = np.tile(skeleton.offsets[0], (frames, 1))
        translations = None
        if skeleton.has_translation():
            translations = np.broadcast_to(skeleton.offsets, (frames, n, 3)).copy()
        col = 0
        layout: list[tuple[int, str]] = []
        # the rotation columns of all joints with one rotation order, for one batched call
        groups: dict[str, tuple[list[int], list[int]]] = {}
        for j, ch in enumerate(self.chans):
            block = values[:, col : col + len(ch)]
            rot_cols = [col + k for k, c in enumerate(ch) if c[0] == "r"]
            if rot_cols:
                js, cols = groups.setdefault(rot_orders[j], ([], []))
                js.append(j)
                cols.extend(rot_cols[::-1])  # applied last-to-first: reverse the listing
            col += len(ch)
            layout.extend((j, c) for c in ch)
            for k, c in enumerate(ch):
                if c[0] == "t":
                    axis = "xyz".index(c[1])
                    if j == 0:
                        root_pos[:, axis] = block[:, k] * self.unit
                    elif translations is not None:
                        translations[:, j, axis] = block[:, k] * self.unit
        for order, (js, cols) in groups.items():
            angles = values[:, cols].reshape(frames, len(js), len(order))
            rotations[:, js] = quat.from_euler(angles, order, degrees=True)
        return Motion(
            skeleton=skeleton,
            root_positions=root_pos,
            rotations=quat.normalize(rotations),
            fps=float(fps),
            translations=translations,
            name=Path(self.path).name,
            raw=RawChannels("bvh", values, tuple(layout)),
        )


def _lines(text: str) -> list[str]:
    """The lines of a block of whole lines (a block's last line end starts no new line)."""
    lines = text.split("\n")
    if text.endswith("\n"):
        lines.pop()
    return lines


def _snap_fps(fps: float) -> float:
    """Round a rate read from a printed Frame Time (0.00833333 s) to the whole number it means."""
    nearest = round(fps)
    if nearest > 0 and abs(fps - nearest) < 1e-4 * nearest:
        return float(nearest)
    return fps
