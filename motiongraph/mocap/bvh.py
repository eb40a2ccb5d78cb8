"""BVH (Biovision Hierarchy) files: reading and writing.

Read: HIERARCHY / MOTION, any channel order per joint, 3 or 6 (or any subset of the six)
channels on any joint, End Sites, ``Frame Time``, CRLF line endings, and trailing blank lines
or odd whitespace. Position channels on a joint *replace* its OFFSET (in some files the
root OFFSET repeats the first frame's position, so adding would move it twice).

A ``CHANNELS 3 Zrotation Xrotation Yrotation`` line means the local rotation matrix
Rz @ Rx @ Ry: the listed axes are applied last-to-first, application order ``"yxz"``.

Units: BVH files do not state theirs. Lengths are read as centimetres by default
(``unit_m=0.01``); pass another scale for files in metres or inches.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from motiongraph.core import conventions, quat
from motiongraph.core.errors import FormatError
from motiongraph.core.motion import Motion, RawChannels
from motiongraph.core.skeleton import Skeleton
from motiongraph.mocap.textio import parse_float, read_text

_CHANNELS = {
    "xposition": "tx",
    "yposition": "ty",
    "zposition": "tz",
    "xrotation": "rx",
    "yrotation": "ry",
    "zrotation": "rz",
}
_NAME_OK = re.compile(r"^[^\s{}]+$")


def read_bvh(
    path: str | os.PathLike[str], unit_m: float = conventions.BVH_DEFAULT_UNIT_M
) -> Motion:
    """Read a BVH file.

    Parameters
    ----------
    path : path-like
    unit_m : float
        Metres per file length unit (0.01 for centimetres, the default).

    Returns
    -------
    Motion
        Root positions in metres, local rotations, fps = 1 / Frame Time, and the raw numbers.

    Raises
    ------
    FormatError
        Naming the file, line, what was expected and what was found.
    """
    text = read_text(path, "a BVH motion")
    return _BvhReader(str(path), text, unit_m).read()


class _BvhReader:
    def __init__(self, path: str, text: str, unit_m: float) -> None:
        self.path = path
        self.text = text
        self.unit = unit_m
        self.tokens: list[tuple[str, int]] = []
        self.k = 0

    def err(self, line: int | None, expected: str, found: str) -> FormatError:
        return FormatError(self.path, line, expected, found)

    def read(self) -> Motion:
        lines = self.text.split("\n")
        motion_line = None
        for i, raw in enumerate(lines):
            if raw.strip().upper() == "MOTION":
                motion_line = i
                break
        head = lines if motion_line is None else lines[:motion_line]
        for i, raw in enumerate(head):
            for tok in raw.replace("{", " { ").replace("}", " } ").split():
                self.tokens.append((tok, i + 1))
        try:
            self.parse_hierarchy()
        except RecursionError:  # a hostile file; real skeletons are tens of joints deep
            line = self.tokens[min(self.k, len(self.tokens) - 1)][1]
            raise self.err(line, "a joint hierarchy under 500 levels deep",
                           "deeper nesting") from None
        if motion_line is None:
            last = self.tokens[-1][1] if self.tokens else None
            raise self.err(last, "a MOTION section", "the end of the file")
        if self.k < len(self.tokens):
            tok, line = self.tokens[self.k]
            raise self.err(line, "MOTION after the hierarchy", tok)
        values, fps = self.parse_motion(lines, motion_line)
        return self.build(values, fps)

    # -- hierarchy -----------------------------------------------------------------------
    def take(self, expected: str) -> tuple[str, int]:
        if self.k >= len(self.tokens):
            last = self.tokens[-1][1] if self.tokens else None
            raise self.err(last, expected, "the end of the hierarchy")
        tok = self.tokens[self.k]
        self.k += 1
        return tok

    def expect(self, word: str) -> int:
        tok, line = self.take(f"'{word}'")
        if tok.upper() != word.upper():
            raise self.err(line, f"'{word}'", tok)
        return line

    def parse_hierarchy(self) -> None:
        if not self.tokens:
            raise self.err(None, "a BVH file starting with HIERARCHY", "no content")
        tok, line = self.take("HIERARCHY")
        if tok.upper() != "HIERARCHY":
            raise self.err(line, "HIERARCHY", tok)
        self.names: list[str] = []
        self.parents: list[int] = []
        self.offsets: list[np.ndarray] = []
        self.chans: list[tuple[str, ...]] = []
        self.ends: list[bool] = []
        tok, line = self.take("ROOT")
        if tok.upper() != "ROOT":
            raise self.err(line, "ROOT", tok)
        self.parse_joint(-1, line)
        if self.k < len(self.tokens) and self.tokens[self.k][0].upper() == "ROOT":
            raise self.err(self.tokens[self.k][1], "MOTION (one ROOT per file)", "a second ROOT")

    def parse_joint(self, parent: int, line: int, end_site: bool = False) -> None:
        if end_site:
            site, sline = self.take("'Site' after 'End'")
            if site.upper() != "SITE":
                raise self.err(sline, "'Site' after 'End'", site)
            base = self.names[parent] + "_end"
            name = base
            n = 1
            while name in self.names:
                n += 1
                name = f"{base}{n}"
        else:
            name, nline = self.take("a joint name")
            if name in ("{", "}") or not _NAME_OK.match(name):
                raise self.err(nline, "a joint name", name)
            if name in self.names:
                raise self.err(nline, "a unique joint name", f"'{name}' again")
        index = len(self.names)
        self.names.append(name)
        self.parents.append(parent)
        self.offsets.append(np.zeros(3))
        self.chans.append(())
        self.ends.append(end_site)
        self.expect("{")
        have_offset = False
        while True:
            tok, tline = self.take("'}'")
            key = tok.upper()
            if key == "}":
                break
            if key == "OFFSET":
                vals = []
                for _ in range(3):
                    t, vline = self.take("3 OFFSET numbers")
                    vals.append(parse_float(t, self.path, vline, f"an OFFSET number for '{name}'"))
                self.offsets[index] = np.array(vals)
                have_offset = True
            elif key == "CHANNELS" and not end_site:
                t, cline = self.take("a channel count")
                if not (t.isascii() and t.isdigit()) or not 0 <= int(t) <= 6:
                    raise self.err(cline, "a channel count from 0 to 6", t)
                chans = []
                for _ in range(int(t)):
                    c, chline = self.take("a channel name")
                    mapped = _CHANNELS.get(c.lower())
                    if mapped is None:
                        raise self.err(chline, "a channel such as Xposition or Zrotation", c)
                    if mapped in chans:
                        raise self.err(chline, f"each channel once for '{name}'", c)
                    chans.append(mapped)
                self.chans[index] = tuple(chans)
            elif key == "JOINT" and not end_site:
                self.parse_joint(index, tline)
            elif key == "END" and not end_site:
                self.parse_joint(index, tline, end_site=True)
            else:
                raise self.err(tline, "OFFSET, CHANNELS, JOINT, End Site or '}'", tok)
        if not have_offset:
            raise self.err(line, f"an OFFSET for '{name}'", "none")

    # -- motion --------------------------------------------------------------------------
    def parse_motion(self, lines: list[str], motion_line: int) -> tuple[np.ndarray, float]:
        i = motion_line + 1
        frames = None
        frame_time = None
        while i < len(lines) and (frames is None or frame_time is None):
            s = lines[i].strip()
            i += 1
            if not s:
                continue
            low = s.lower()
            if low.startswith("frames:"):
                t = s.split(":", 1)[1].strip()
                if not (t.isascii() and t.isdigit()):
                    raise self.err(i, "'Frames: N' with a whole number", s)
                frames = int(t)
            elif low.startswith("frame time:"):
                t = s.split(":", 1)[1].strip()
                frame_time = parse_float(t, self.path, i, "a Frame Time in seconds")
                if frame_time <= 0:
                    raise self.err(i, "a positive Frame Time", t)
            else:
                what = "'Frames: N'" if frames is None else "'Frame Time: T'"
                raise self.err(i, what, s)
        if frames is None or frame_time is None:
            raise self.err(i, "'Frames:' and 'Frame Time:' after MOTION", "the end of the file")
        width = sum(len(c) for c in self.chans)
        body = lines[i:]
        tokens = " ".join(body).split()
        values = None
        # (each line must hold one frame: counts that only add up are an error)
        if len(tokens) == frames * width and all(
            len(r.split()) == width for r in body if r.strip()
        ):
            try:
                values = np.array(tokens, dtype=np.float64).reshape(frames, width)
            except ValueError:
                values = None
            if values is not None and not np.all(np.isfinite(values)):
                values = None
        if values is None:
            values = self.slow_motion(body, i, frames, width)
        return values, _snap_fps(1.0 / frame_time)

    def slow_motion(self, body: list[str], first: int, frames: int, width: int) -> np.ndarray:
        rows = []
        line = first  # the last line read (the Frame Time line before any rows)
        for k, raw in enumerate(body):
            s = raw.split()
            if not s:
                continue
            line = first + k + 1
            if len(rows) == frames:
                raise self.err(line, f"{frames} frames as 'Frames:' says", "more data")
            if len(s) != width:
                raise self.err(line, f"{width} channel values a frame", f"{len(s)} values")
            rows.append([parse_float(t, self.path, line, "a channel value") for t in s])
        if len(rows) != frames:
            raise self.err(line, f"{frames} frames as 'Frames:' says",
                           f"{len(rows)} (truncated file?)")
        return np.array(rows, dtype=np.float64).reshape(frames, width)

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
        for j, ch in enumerate(self.chans):
            block = values[:, col : col + len(ch)]
            col += len(ch)
            layout.extend((j, c) for c in ch)
            rot_cols = [k for k, c in enumerate(ch) if c[0] == "r"]
            if rot_cols:
                # applied last-to-first: reverse the listed order
                angles = block[:, rot_cols[::-1]]
                rotations[:, j] = quat.from_euler(angles, rot_orders[j], degrees=True)
            for k, c in enumerate(ch):
                if c[0] == "t":
                    axis = "xyz".index(c[1])
                    if j == 0:
                        root_pos[:, axis] = block[:, k] * self.unit
                    elif translations is not None:
                        translations[:, j, axis] = block[:, k] * self.unit
        return Motion(
            skeleton=skeleton,
            root_positions=root_pos,
            rotations=quat.normalize(rotations),
            fps=float(fps),
            translations=translations,
            name=Path(self.path).name,
            raw=RawChannels("bvh", values, tuple(layout)),
        )


def _snap_fps(fps: float) -> float:
    """Round a rate read from a printed Frame Time (0.00833333 s) to the whole number it means."""
    nearest = round(fps)
    if nearest > 0 and abs(fps - nearest) < 1e-4 * nearest:
        return float(nearest)
    return fps
