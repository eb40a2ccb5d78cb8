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
from motiongraph.mocap.textio import parse_float, parse_int, quote, read_text

#: CMU's capture rate.
CMU_FPS = 120.0
#: A frame number: ASCII digits, optionally negative ("--5" and "²" are not numbers).
_INT = re.compile(r"-?[0-9]+")
#: The header comment that records a clip's frame rate (written by
#: :mod:`motiongraph.mocap.amc_writer`): ``# motiongraph: fps 30``.
FPS_COMMENT = "# motiongraph: fps"
_FPS_COMMENT = re.compile(r"#\s*motiongraph:\s*fps\b(.*)", re.IGNORECASE)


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
    text = read_text(path, "an AMC motion")
    return _AmcReader(str(path), text, asf, fps).read()


class _AmcReader:
    def __init__(self, path: str, text: str, asf: AsfFile, fps: float | None) -> None:
        self.path = path
        self.text = text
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

    def err(self, line: int | None, expected: str, found: str) -> FormatError:
        return FormatError(self.path, line, expected, found)

    def read(self) -> Motion:
        lines = self.text.split("\n")
        degrees = self.asf.angle_unit == "deg"
        body_start = None
        file_fps: float | None = None
        for i, raw in enumerate(lines):
            s = raw.strip()
            if s.startswith("#"):
                comment = _FPS_COMMENT.match(s)
                if comment is not None and file_fps is None:
                    file_fps = self._comment_fps(i + 1, comment.group(1).strip())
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
                    raise self.err(i + 1, ":FULLY-SPECIFIED, :DEGREES or :RADIANS", quote(key))
                continue
            body_start = i
            break
        if body_start is None:
            raise self.err(None, "AMC frames (a frame number, then one line a bone)", "none")
        first = lines[body_start].split()
        if len(first) != 1 or not _INT.fullmatch(first[0]):
            raise self.err(body_start + 1, "a frame number", quote(lines[body_start].strip()))
        if self.fps is None:
            self.fps = CMU_FPS if file_fps is None else file_fps
        values = self._fast(lines, body_start)
        if values is None:
            values = self._slow(lines, body_start)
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

    # A regular file (same bone order in every frame) parses as one token array.
    def _fast(self, lines: list[str], start: int) -> np.ndarray | None:
        tokens = "\n".join(lines[start:]).split()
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
        try:
            numbers = np.array(tokens[0::width], dtype=np.int64)
        except (ValueError, OverflowError):
            return None
        if not np.array_equal(numbers, numbers[0] + np.arange(frames)):
            return None
        total = sum(len(d) for _, _, d in self.layout)
        out = np.empty((frames, total))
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
        return out

    # Line by line, for irregular files and for exact error messages.
    def _slow(self, lines: list[str], start: int) -> np.ndarray:
        offsets = np.cumsum([0] + [len(d) for _, _, d in self.layout])
        rows: list[np.ndarray] = []
        current: np.ndarray | None = None
        seen: set[str] = set()
        frame_line = 0
        expected_number: int | None = None

        def finish(line: int) -> None:
            missing = [name for _, name, _ in self.layout if name not in seen]
            if missing:
                frame = "" if expected_number is None else f" in frame {expected_number - 1}"
                raise self.err(line, f"a line for bone '{quote(missing[0])}'{frame}",
                               "none (truncated frame?)")

        for i in range(start, len(lines)):
            s = lines[i].split("#", 1)[0].split()
            line = i + 1
            if not s:
                continue
            if len(s) == 1 and _INT.fullmatch(s[0]):
                if current is not None:
                    finish(line)
                    rows.append(current)
                number = parse_int(s[0], self.path, line, "a frame number",
                                   digits=MAX_FRAME_NUMBER_DIGITS)
                if expected_number is not None and number != expected_number:
                    raise self.err(line, f"frame number {expected_number}", quote(s[0]))
                expected_number = number + 1
                current = np.zeros(offsets[-1])
                seen = set()
                frame_line = line
                continue
            if current is None:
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
            if name in seen:
                raise self.err(line, f"bone '{quote(name)}' once in frame "
                               f"{expected_number - 1}", "it again")
            k = self.by_name[name]
            dofs = self.layout[k][2]
            if len(s) - 1 != len(dofs):
                raise self.err(line, f"{len(dofs)} values for bone '{quote(name)}' "
                               f"({' '.join(dofs)})",
                               f"{len(s) - 1} values")
            what = f"a number for bone '{quote(name)}'"
            vals = [parse_float(t, self.path, line, what) for t in s[1:]]
            current[offsets[k] : offsets[k + 1]] = vals
            seen.add(name)
        if current is None:
            raise self.err(None, "at least one frame", "none")
        finish(frame_line)
        rows.append(current)
        return np.array(rows)

    def _motion(self, values: np.ndarray, degrees: bool) -> Motion:
        asf = self.asf
        sk = asf.skeleton
        unit = asf.length_unit_m
        frames = values.shape[0]
        if frames * sk.num_joints > MAX_JOINT_FRAMES:
            raise self.err(None, f"at most {MAX_JOINT_FRAMES} frames × joints",
                           f"{frames} frames × {sk.num_joints} joints")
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
