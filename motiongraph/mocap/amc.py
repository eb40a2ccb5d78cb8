"""Acclaim AMC motion files: reading.

The format holds no frame rate. motiongraph's writer records one in a header comment,
``# motiongraph: fps 30`` (a comment to every other reader); :func:`read_amc` reads it back
when present. An explicit ``fps`` overrides it, and without either the rate is CMU's 120 Hz.
Frames may be numbered
from any start (consecutively), and bones may come in any order within a frame. Angles are
``:DEGREES`` or ``:RADIANS`` (default: the ASF's ``:units angle``).

Bounds from :mod:`motiongraph.mocap.limits`: frame numbers of bounded length, every value
finite and bounded, and frames × joints bounded before the clip's arrays are made.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np

from motiongraph.core import quat
from motiongraph.core.errors import FormatError
from motiongraph.core.motion import Motion, RawChannels
from motiongraph.mocap.asf import AsfFile, read_asf
from motiongraph.mocap.limits import (
    MAX_ABS_VALUE,
    MAX_FPS,
    MAX_FRAME_NUMBER_DIGITS,
    MAX_JOINT_FRAMES,
    MIN_FPS,
)
from motiongraph.mocap.textio import BLOCK_CHARS as TEXT_BLOCK_CHARS
from motiongraph.mocap.textio import parse_float, parse_int, quote, text_blocks

#: CMU's capture rate.
CMU_FPS = 120.0
#: A frame number: ASCII digits, optionally negative ("--5" and "²" are not numbers).
_INT = re.compile(r"-?[0-9]+")
#: The header comment that records a clip's frame rate (written by
#: :mod:`motiongraph.mocap.amc_writer`): ``# motiongraph: fps 30``.
FPS_COMMENT = "# motiongraph: fps"
_FPS_COMMENT = re.compile(r"#\s*motiongraph:\s*fps\b(.*)", re.IGNORECASE)
#: Characters read at a time (a module value, so that tests can make blocks small).
BLOCK_CHARS = TEXT_BLOCK_CHARS
#: Longest AMC line accepted: a bone's line holds at most six numbers.
MAX_AMC_LINE_CHARS = 1 << 16
#: A body piece this long without a frame start is parsed line by line as it stands.
BODY_PIECE_CHARS = 1 << 22


def read_amc(
    path: str | os.PathLike[str],
    asf: AsfFile | str | os.PathLike[str],
    fps: float | None = None,
) -> Motion:
    """Read an AMC file against its skeleton.

    Parameters
    ----------
    path : path-like
        The ``.amc`` file.
    asf : AsfFile or path-like
        The skeleton it was recorded with.
    fps : float, optional
        Frame rate in Hz, from :data:`~motiongraph.mocap.limits.MIN_FPS` to ``MAX_FPS``.
        It overrides the file's ``# motiongraph: fps`` header comment. Default: that
        comment's rate, else :data:`CMU_FPS` (120 Hz).

    Returns
    -------
    Motion
        Root positions in metres, rotations as local quaternions, and the raw numbers.

    Raises
    ------
    FormatError
        Naming the file, line, what was expected and what was found; also for an ``fps``
        out of range, given or in the header comment (a FormatError is a ValueError).
    ValueError
        For an ``fps`` that is not positive.
    """
    if not isinstance(asf, AsfFile):
        asf = read_asf(asf)
    if fps is not None and not fps > 0:
        raise ValueError(f"fps must be positive, got {fps}")
    if fps is not None and not MIN_FPS <= fps <= MAX_FPS:
        raise FormatError(path, None, f"an AMC frame rate from {MIN_FPS:g} to {MAX_FPS:g} Hz",
                          quote(repr(fps)))
    return _AmcReader(str(path), asf, fps).read()


def _frame_line(line: str) -> bool:
    """Whether a line holds a frame number alone (the start of a frame)."""
    return _INT.fullmatch(line.strip()) is not None


def _last_frame_start(text: str) -> int:
    """Offset of the last line of ``text`` that starts a frame, or -1 (text of whole lines)."""
    end = len(text) - 1 if text.endswith("\n") else len(text)
    while end > 0:
        start = text.rfind("\n", 0, end) + 1
        if _frame_line(text[start:end]):
            return start
        end = start - 1
    return -1


class _AmcReader:
    """Reads the file a block at a time (:func:`~motiongraph.mocap.textio.text_blocks`).

    The body is cut into pieces of whole frames. A piece whose frames all list the same
    bones in the same order parses as one token array (:meth:`_fast`); any other piece goes
    line by line (:meth:`_slow`), which also gives the exact message for a bad line. The
    frame count is checked against the bound after every piece, so the work and the memory
    follow the data a file really holds.
    """

    def __init__(self, path: str, asf: AsfFile, fps: float | None) -> None:
        self.path = path
        self.asf = asf
        self.fps = fps
        sk = asf.skeleton
        # (joint index, bone name, dof tuple) for every joint that has values in the file
        self.layout: list[tuple[int, str, tuple[str, ...]]] = [(0, "root", asf.root_order)]
        for j, bone in enumerate(asf.joint_bones):
            if j == 0 or bone is None:
                continue
            if sk.channels[j]:
                self.layout.append((j, bone, sk.channels[j]))
        self.by_name = {name: k for k, (_, name, _) in enumerate(self.layout)}
        self.dofless = {b for b, info in asf.bones.items() if not info.dof}
        self.offsets = np.cumsum([0] + [len(d) for _, _, d in self.layout])
        self.max_frames = MAX_JOINT_FRAMES // sk.num_joints
        # the body's state between pieces
        self.pieces: list[np.ndarray] = []
        self.frames = 0
        self.rows: list[np.ndarray] = []
        self.current: np.ndarray | None = None
        self.seen: set[str] = set()
        self.frame_line = 0
        self.expected_number: int | None = None

    def err(self, line: int | None, expected: str, found: str) -> FormatError:
        return FormatError(self.path, line, expected, found)

    def read(self) -> Motion:
        degrees = self.asf.angle_unit == "deg"
        file_fps: float | None = None
        blocks = text_blocks(self.path, "an AMC motion", block_chars=BLOCK_CHARS,
                             max_line_chars=MAX_AMC_LINE_CHARS)
        pending = ""
        pending_line = 0
        for first, text in blocks:
            lines = text.split("\n")
            for i, raw in enumerate(lines):
                s = raw.strip()
                if s.startswith("#"):
                    comment = _FPS_COMMENT.match(s)
                    if comment is not None and file_fps is None:
                        file_fps = self._comment_fps(first + i, comment.group(1).strip())
                    continue
                if not s:
                    continue
                if s.startswith(":"):
                    key = s.split()[0].upper()
                    if key == ":DEGREES":
                        degrees = True
                    elif key == ":RADIANS":
                        degrees = False
                    elif key in (":FULLY-SPECIFIED", ":FULLY_SPECIFIED"):
                        pass
                    else:
                        raise self.err(first + i, ":FULLY-SPECIFIED, :DEGREES or :RADIANS",
                                       quote(key))
                    continue
                first_words = raw.split()
                if len(first_words) != 1 or not _INT.fullmatch(first_words[0]):
                    raise self.err(first + i, "a frame number", quote(s))
                pending = "\n".join(lines[i:])
                pending_line = first + i
                break
            else:
                continue
            break
        else:
            raise self.err(None, "AMC frames (a frame number, then one line a bone)", "none")
        if self.fps is None:
            self.fps = CMU_FPS if file_fps is None else file_fps
        # the body: pieces of whole frames, cut before the last frame start of each block
        for _, text in blocks:
            text = pending + text
            cut = _last_frame_start(text)
            if cut <= 0:
                pending = text
                if len(pending) > BODY_PIECE_CHARS:  # one frame this long: line by line
                    self._piece(pending, pending_line)
                    pending_line += pending.count("\n")
                    pending = ""
                continue
            self._piece(text[:cut], pending_line)
            pending_line += text.count("\n", 0, cut)
            pending = text[cut:]
        if pending.strip():
            self._piece(pending, pending_line)
        if self.current is None and not self.pieces and not self.rows:
            raise self.err(None, "at least one frame", "none")
        self._close_frame(self.frame_line)
        self._flush_rows()
        values = self.pieces[0] if len(self.pieces) == 1 else np.concatenate(self.pieces)
        self.pieces = []
        return self._motion(values, degrees)

    def _comment_fps(self, line: int, text: str) -> float:
        """The rate of a ``# motiongraph: fps RATE`` header comment, checked."""
        expected = (f"a frame rate from {MIN_FPS:g} to {MAX_FPS:g} Hz after "
                    f"'{FPS_COMMENT}'")
        words = text.split()
        if len(words) != 1:
            raise self.err(line, expected, quote(text or "nothing"))
        rate = parse_float(words[0], self.path, line, expected)
        if not MIN_FPS <= rate <= MAX_FPS:
            raise self.err(line, expected, quote(words[0]))
        return rate

    def _piece(self, text: str, first: int) -> None:
        """Parse a piece of the body whose first line is number ``first``."""
        values = None
        head = text[: text.find("\n") + 1 or len(text)]
        if _frame_line(head):
            values = self._fast(text)
        if values is not None:
            self._close_frame(first)
            number = int(values[1])
            if self.expected_number is not None and number != self.expected_number:
                raise self.err(first, f"frame number {self.expected_number}",
                               quote(head.strip()))
            self.expected_number = number + len(values[0])
            self._add(values[0])
        else:
            self._slow(text, first)
        if self.frames + len(self.rows) > self.max_frames:
            raise self.err(None, f"at most {MAX_JOINT_FRAMES} frames × joints",
                           f"{self.frames + len(self.rows)} frames × "
                           f"{self.asf.skeleton.num_joints} joints")

    def _add(self, values: np.ndarray) -> None:
        self._flush_rows()
        self.pieces.append(values)
        self.frames += len(values)

    def _flush_rows(self) -> None:
        if self.rows:
            rows, self.rows = self.rows, []
            self.pieces.append(np.array(rows))
            self.frames += len(rows)

    # A piece whose frames list the same bones in the same order parses as one token array.
    def _fast(self, text: str) -> tuple[np.ndarray, int] | None:
        tokens = text.split()
        # layout of the first frame
        order: list[tuple[str, int]] = []
        k = 1
        while k < len(tokens) and not _INT.fullmatch(tokens[k]):
            name = tokens[k]
            if name not in self.by_name:
                return None
            n = len(self.layout[self.by_name[name]][2])
            order.append((name, n))
            k += 1 + n
        if sorted(n for n, _ in order) != sorted(self.by_name):
            return None
        width = k
        if len(tokens) % width:
            return None
        frames = len(tokens) // width
        cols: dict[str, list[int]] = {}
        pos = 1
        for name, n in order:
            if tokens[pos:: width].count(name) != frames:
                return None
            cols[name] = list(range(pos + 1, pos + 1 + n))
            pos += 1 + n
        if len(tokens[0]) > MAX_FRAME_NUMBER_DIGITS:
            return None
        try:
            numbers = np.array(tokens[0::width], dtype=np.int64)
        except (ValueError, OverflowError):
            return None
        if not np.array_equal(numbers, numbers[0] + np.arange(frames)):
            return None
        out = np.empty((frames, int(self.offsets[-1])))
        c = 0
        try:
            for _, name, _dofs in self.layout:
                for col in cols[name]:
                    out[:, c] = np.array(tokens[col::width], dtype=np.float64)
                    c += 1
        except ValueError:
            return None
        if not np.all(np.abs(out) <= MAX_ABS_VALUE):  # (NaN fails the comparison too)
            return None
        return out, int(numbers[0])

    def _close_frame(self, line: int) -> None:
        """End the frame being read line by line (at ``line``, for a message)."""
        if self.current is None:
            return
        missing = [name for _, name, _ in self.layout if name not in self.seen]
        if missing:
            number = self.expected_number
            frame = "" if number is None else f" in frame {number - 1}"
            raise self.err(line, f"a line for bone '{quote(missing[0])}'{frame}",
                           "none (truncated frame?)")
        self.rows.append(self.current)
        self.current = None

    # Line by line, for irregular pieces and for exact error messages.
    def _slow(self, text: str, first: int) -> None:
        offsets = self.offsets
        for i, raw in enumerate(text.split("\n")):
            s = raw.split("#", 1)[0].split()
            line = first + i
            if not s:
                continue
            if len(s) == 1 and _INT.fullmatch(s[0]):
                self._close_frame(line)
                number = parse_int(s[0], self.path, line, "a frame number",
                                   digits=MAX_FRAME_NUMBER_DIGITS)
                if self.expected_number is not None and number != self.expected_number:
                    raise self.err(line, f"frame number {self.expected_number}", quote(s[0]))
                self.expected_number = number + 1
                self.current = np.zeros(offsets[-1])
                self.seen = set()
                self.frame_line = line
                continue
            if self.current is None:
                raise self.err(line, "a frame number", quote(" ".join(s)))
            name = s[0]
            if name not in self.by_name:
                if name in self.dofless:
                    raise self.err(line, f"no values for bone '{quote(name)}' (it has no dof)",
                                   quote(name))
                if name[:1].isdigit() or name[:1] in "-+.":
                    raise self.err(line, "a bone name or a frame number", quote(" ".join(s)))
                raise self.err(line, "a bone of the ASF skeleton",
                               f"unknown bone '{quote(name)}'")
            if name in self.seen:
                raise self.err(line, f"bone '{quote(name)}' once in frame "
                               f"{self.expected_number - 1}", "it again")
            k = self.by_name[name]
            dofs = self.layout[k][2]
            if len(s) - 1 != len(dofs):
                raise self.err(line, f"{len(dofs)} values for bone '{quote(name)}' "
                               f"({' '.join(dofs)})",
                               f"{len(s) - 1} values")
            what = f"a number for bone '{quote(name)}'"
            vals = [parse_float(t, self.path, line, what) for t in s[1:]]
            self.current[offsets[k] : offsets[k + 1]] = vals
            self.seen.add(name)

    def _motion(self, values: np.ndarray, degrees: bool) -> Motion:
        asf = self.asf
        sk = asf.skeleton
        unit = asf.length_unit_m
        frames = values.shape[0]  # (bounded while reading: see _piece)
        rotations = np.zeros((frames, sk.num_joints, 4))
        rotations[..., 0] = 1.0
        root_pos = np.tile(sk.offsets[0], (frames, 1))
        translations = None
        if sk.has_translation():
            translations = np.broadcast_to(sk.offsets, (frames, *sk.offsets.shape)).copy()
        # Rotations of all joints with the same rotation order at once (fewer, larger
        # array operations: this is most of the reading time).
        groups: dict[str, tuple[list[int], list[int]]] = {}
        col = 0
        for j, _bone, dofs in self.layout:
            rot_cols = [col + k for k, d in enumerate(dofs) if d.startswith("r")]
            if rot_cols:
                js, cols = groups.setdefault(sk.rot_orders[j], ([], []))
                js.append(j)
                cols.extend(rot_cols)
            col += len(dofs)
        for order, (js, cols) in groups.items():
            angles = values[:, cols].reshape(frames, len(js), len(order))
            m = quat.from_euler(angles, order, degrees=degrees)
            c = sk.axes[js]
            rotations[:, js] = quat.mul(quat.mul(c, m), quat.conj(c))
        col = 0
        layout_cols: list[tuple[int, str]] = []
        for j, bone, dofs in self.layout:
            block = values[:, col : col + len(dofs)]
            layout_cols.extend((j, d) for d in dofs)
            col += len(dofs)
            tr = {d: block[:, k] for k, d in enumerate(dofs) if d[0] == "t"}
            if j == 0:
                for axis, name in enumerate(("tx", "ty", "tz")):
                    if name in tr:
                        root_pos[:, axis] = tr[name] * unit
                continue
            if tr and translations is not None:
                t = np.zeros((frames, 3))
                for axis, name in enumerate(("tx", "ty", "tz")):
                    if name in tr:
                        t[:, axis] = tr[name] * unit
                translations[:, j] += quat.mul_vec(sk.axes[j], t)
            if "l" in dofs and translations is not None:
                stretch = block[:, dofs.index("l")] * unit
                info = asf.bones[bone]
                for child in sk.children(j):
                    translations[:, child] += stretch[:, None] * info.direction
        return Motion(
            skeleton=sk,
            root_positions=root_pos,
            rotations=quat.normalize(rotations),
            fps=float(self.fps),
            translations=translations,
            name=Path(self.path).name,
            raw=RawChannels("amc", values, tuple(layout_cols)),
        )
