"""Bounds on what the mocap readers accept: sizes, counts, depths and numbers.

Every reader checks each number a file declares against these before using it, so a
damaged or hostile file fails at once with a one-line :class:`FormatError` instead of
allocating memory for data that is not there, recursing without bound, or letting an
infinity or NaN into a :class:`~motiongraph.core.motion.Motion`. Real capture files sit
far inside every bound.
"""

from __future__ import annotations

#: Digits allowed in an integer token (frame counts, frame numbers, channel counts, bone
#: ids). Checked on the token's length before conversion, so no digit string of any length
#: reaches ``int()``.
MAX_INT_DIGITS = 9
#: Digits allowed in an AMC frame number. Frames only need to be numbered consecutively,
#: and some exporters number them from large offsets, so this cap is wider; it still keeps
#: every conversion cheap and every message short.
MAX_FRAME_NUMBER_DIGITS = 30
#: Joints on the longest root-to-tip chain (end sites included) must be fewer than this.
#: The BVH and ASF writers work without recursion, so they write any skeleton read.
MAX_DEPTH = 500
#: Largest magnitude of any number in a file (offsets, positions, angles, lengths, in the
#: file's own units): large enough for any capture, small enough that scaling by a unit
#: within the bounds below stays finite.
MAX_ABS_VALUE = 1e9
#: Frame rates a file may state (Hz): ``Frame Time`` must give ``1 / T`` in this range.
MIN_FPS = 1e-3
MAX_FPS = 1e4
#: Metres per file length unit (an ASF ``:units length`` scale or a BVH unit) must lie in
#: this range: micrometres to kilometres.
MIN_UNIT_M = 1e-6
MAX_UNIT_M = 1e3
#: Frames × joints of one clip: rotations alone take 32 bytes per joint-frame, so this
#: keeps a clip's arrays under about a gigabyte.
MAX_JOINT_FRAMES = 2**24
#: Characters on one line of a mocap file. Real lines hold a few hundred numbers at most;
#: the bound keeps a reader's work on a line (and a file with no line ends) bounded.
MAX_LINE_CHARS = 1 << 24
#: Characters of file text quoted in a message; longer text is cut with an ellipsis.
QUOTE_CHARS = 40
