"""Tests of the AMC reader: known answers on tiny skeletons, file variants, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.errors import FormatError
from motiongraph.mocap.amc import read_amc
from motiongraph.mocap.asf import read_asf
from tests.paths import DATA, ROOT

DATA = DATA
CMU = ROOT / "assets" / "mocap" / "cmu16"
SLIDE_AMC = (DATA / "slide.amc").read_text()
TURN_AMC = (DATA / "turn.amc").read_text()


@pytest.fixture(scope="module")
def slide_asf():
    return read_asf(DATA / "slide.asf")


@pytest.fixture(scope="module")
def turn_asf():
    return read_asf(DATA / "turn.asf")


def write(tmp_path: Path, text: str | bytes, name: str = "clip.amc") -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, newline="")
    return p


def cmu_head(frames: int) -> str:
    """The header and first ``frames`` frames of 16_15.amc (29 lines a frame)."""
    lines = (CMU / "16_15.amc").read_text().split("\n")
    return "\n".join(lines[: 3 + 30 * frames]) + "\n"


def test_a_joint_turning_one_degree_a_frame(turn_asf):
    m = read_amc(DATA / "turn.amc", turn_asf)
    assert m.num_frames == 10
    arm = m.skeleton.index("arm")
    expected = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), np.deg2rad(np.arange(10.0)))
    assert np.max(quat.angle_between(m.rotations[:, arm], expected)) < 1e-12
    tip = m.positions()[:, m.skeleton.index("arm_end")]
    a = np.deg2rad(np.arange(10.0))
    np.testing.assert_allclose(tip, np.stack([np.cos(a), np.sin(a), 0 * a], axis=1), atol=1e-12)


def test_translation_and_length_dofs_move_joints(slide_asf):
    m = read_amc(DATA / "slide.amc", slide_asf)
    pos = m.positions()
    # frame 1: the rest pose; lower starts at the upper bone's end (1 m up)
    np.testing.assert_allclose(pos[0], [[0, 0, 0], [0, 0, 0], [0, 1, 0], [0.5, 1, 0]],
                               atol=1e-12)
    # frame 2: upper l 0.5, tx 1, rx 90, ty 2, tz 3 with axis Rz(90); lower rz 0 ry 90 l 0.5.
    # upper starts at C·t = Rz(90)·(1, 2, 3) = (-2, 1, 3) and turns 90° about C·x = +Y;
    # lower starts 1 + 0.5 m above it; lower's world rotation is Ry(90)·Ry(90) = Ry(180),
    # so its 0.5 + 0.5 m bone along +X points along -X.
    np.testing.assert_allclose(pos[1], [[0, 0, 0], [-2, 1, 3], [-2, 2.5, 3], [-3, 2.5, 3]],
                               atol=1e-12)
    assert m.translations is not None


def test_raw_numbers_are_kept_in_file_order(slide_asf):
    m = read_amc(DATA / "slide.amc", slide_asf)
    assert m.raw is not None and m.raw.format == "amc"
    upper = [k for k, (j, _) in enumerate(m.raw.layout) if j == 1]
    assert [m.raw.layout[k][1] for k in upper] == ["l", "tx", "rx", "ty", "tz"]
    np.testing.assert_array_equal(m.raw.values[1, upper], [0.5, 1, 90, 2, 3])


def test_fps_sets_frame_times(turn_asf):
    m = read_amc(DATA / "turn.amc", turn_asf, fps=30)
    assert m.fps == 30
    assert m.duration == pytest.approx(9 / 30)


@pytest.mark.parametrize("first", [0, 100])
def test_frames_numbered_from_any_start_read_the_same(tmp_path, turn_asf, first):
    lines = TURN_AMC.split("\n")
    renumbered = [str(int(s) - 1 + first) if s.isdigit() else s for s in lines]
    m = read_amc(write(tmp_path, "\n".join(renumbered)), turn_asf)
    ref = read_amc(DATA / "turn.amc", turn_asf)
    np.testing.assert_array_equal(m.rotations, ref.rotations)


def test_bones_in_shuffled_order_read_the_same(tmp_path, cmu_asf):
    text = cmu_head(12)
    rng = np.random.default_rng(0)
    lines = text.rstrip("\n").split("\n")
    out = lines[:3]
    for f in range(12):
        block = lines[3 + 30 * f : 3 + 30 * (f + 1)]
        bones = block[1:]
        out += [block[0], *(bones[i] for i in rng.permutation(len(bones)))]
    shuffled = read_amc(write(tmp_path, "\n".join(out) + "\n"), cmu_asf)
    ordered = read_amc(write(tmp_path, text, "ordered.amc"), cmu_asf)
    np.testing.assert_array_equal(shuffled.raw.values, ordered.raw.values)
    np.testing.assert_array_equal(shuffled.rotations, ordered.rotations)


def test_crlf_file_reads_like_lf(tmp_path, cmu_asf):
    text = cmu_head(5)
    crlf = read_amc(write(tmp_path, text.replace("\n", "\r\n")), cmu_asf)
    lf = read_amc(write(tmp_path, text, "lf.amc"), cmu_asf)
    np.testing.assert_array_equal(crlf.raw.values, lf.raw.values)


def test_radians_header_reads_angles_as_radians(tmp_path, turn_asf):
    text = TURN_AMC.replace(":DEGREES", ":RADIANS").replace("arm 9", f"arm {np.pi / 2!r}")
    m = read_amc(write(tmp_path, text), turn_asf)
    tip = m.positions()[-1, m.skeleton.index("arm_end")]
    np.testing.assert_allclose(tip, [0, 1, 0], atol=1e-12)


def test_comment_and_blank_lines_are_ignored(tmp_path, turn_asf):
    text = TURN_AMC.replace("\n2\n", "\n# a comment\n\n2\n")
    m = read_amc(write(tmp_path, text), turn_asf)
    assert m.num_frames == 10


def test_cmu_take_reads_with_its_first_frame_numbers(cmu_asf):
    m = read_amc(CMU / "16_15.amc", cmu_asf)
    assert m.num_frames == 471
    assert m.raw.values.shape == (471, 62)
    # the first root line: 1.22935 17.2598 -26.9208 (ASF units, 0.45 scale)
    np.testing.assert_allclose(m.root_positions[0], np.array([1.22935, 17.2598, -26.9208])
                               * 0.0254 / 0.45)


# -- malformed input ----------------------------------------------------------------------
BAD_CASES = {
    # name: (text, line, expected fragment, found fragment)
    "truncated frame": (SLIDE_AMC[: SLIDE_AMC.rindex("lower")], 7,
                        "a line for bone 'lower' in frame 2", "truncated"),
    "truncated line": (SLIDE_AMC[: SLIDE_AMC.rindex("lower") + 9], 10,
                       "3 values for bone 'lower' (rz ry l)", "2 values"),
    "wrong value count": (SLIDE_AMC.replace("upper 0.5 1 90 2 3", "upper 0.5 1 90 2"), 9,
                          "5 values for bone 'upper' (l tx rx ty tz)", "4 values"),
    "too many values": (SLIDE_AMC.replace("lower 0 90 0.5", "lower 0 90 0.5 7"), 10,
                        "3 values for bone 'lower'", "4 values"),
    "unknown bone": (SLIDE_AMC.replace("lower 0 90 0.5", "elbow 0 90 0.5"), 10,
                     "a bone of the ASF skeleton", "unknown bone 'elbow'"),
    "NaN": (SLIDE_AMC.replace("lower 0 90 0.5", "lower 0 nan 0.5"), 10, "(finite)", "'nan'"),
    "infinity": (SLIDE_AMC.replace("lower 0 90 0.5", "lower 0 -inf 0.5"), 10, "(finite)",
                 "'-inf'"),
    "non-numeric value": (SLIDE_AMC.replace("lower 0 90 0.5", "lower 0 ninety 0.5"), 10,
                          "a number for bone 'lower'", "'ninety'"),
    "bad header": (SLIDE_AMC.replace(":DEGREES", ":GRADIANS"), 2, ":DEGREES or :RADIANS",
                   ":GRADIANS"),
    "no frame number": (":DEGREES\nroot 0 0 0 0 0 0\n", 2, "a frame number", "root"),
    "skipped frame number": (SLIDE_AMC.replace("\n2\n", "\n3\n"), 7, "frame number 2", "3"),
    "doubled minus frame number": (SLIDE_AMC.replace("\n2\n", "\n--2\n"), 7,
                                   "a bone name or a frame number", "--2"),
    "superscript frame number": (SLIDE_AMC.replace("\n2\n", "\n\u00b2\n"), 7,
                                 "a bone name or a frame number", "\u00b2"),
    "bone twice in a frame": (SLIDE_AMC.replace("lower 0 90 0.5", "upper 0.5 1 90 2 3"), 10,
                              "bone 'upper' once in frame 2", "it again"),
    "missing bone mid-file": (SLIDE_AMC.replace("lower 0 0 0\n", ""), 6,
                              "a line for bone 'lower' in frame 1", "none"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_malformed_amc_raises_format_error_with_line(tmp_path, slide_asf, case):
    text, line, expected, found = BAD_CASES[case]
    path = write(tmp_path, text)
    with pytest.raises(FormatError) as info:
        read_amc(path, slide_asf)
    err = info.value
    assert err.path == str(path)
    assert err.line == line
    assert expected in err.expected
    assert found in err.found
    assert str(err).startswith(f"{path}:{line}: expected ")


def test_values_for_a_dofless_bone_are_rejected(tmp_path, cmu_asf):
    text = cmu_head(2).replace("\nlowerback", "\nlhipjoint 0 0 0\nlowerback", 1)
    with pytest.raises(FormatError, match=r"clip\.amc:6: expected no values for bone "
                       r"'lhipjoint' \(it has no dof\)"):
        read_amc(write(tmp_path, text), cmu_asf)


def test_header_without_frames_is_a_format_error(tmp_path, slide_asf):
    with pytest.raises(FormatError, match="expected AMC frames"):
        read_amc(write(tmp_path, ":FULLY-SPECIFIED\n:DEGREES\n"), slide_asf)


def test_empty_and_binary_files_are_format_errors(tmp_path, slide_asf):
    with pytest.raises(FormatError, match="empty file"):
        read_amc(write(tmp_path, ""), slide_asf)
    junk = bytes(np.random.default_rng(3).integers(0, 256, 300, dtype=np.uint8)) + b"\x00"
    with pytest.raises(FormatError, match="binary data"):
        read_amc(write(tmp_path, junk, "junk.amc"), slide_asf)


def test_huge_frame_numbers_do_not_escape_as_overflow(tmp_path, turn_asf):
    lines = TURN_AMC.split("\n")
    big = [str(10**25 + int(s)) if s.isdigit() else s for s in lines]
    m = read_amc(write(tmp_path, "\n".join(big)), turn_asf)
    assert m.num_frames == 10


def test_non_positive_fps_is_a_value_error(turn_asf):
    with pytest.raises(ValueError, match="fps must be positive"):
        read_amc(DATA / "turn.amc", turn_asf, fps=0)


# -- nothing taken on trust -------------------------------------------------------------------
def test_a_utf8_byte_order_mark_is_accepted(tmp_path, slide_asf):
    plain = read_amc(write(tmp_path, SLIDE_AMC), slide_asf)
    m = read_amc(write(tmp_path, b"\xef\xbb\xbf" + SLIDE_AMC.encode(), "bom.amc"), slide_asf)
    np.testing.assert_array_equal(m.rotations, plain.rotations)


@pytest.mark.parametrize("digits", [4100, 5000])
def test_a_frame_number_of_thousands_of_digits_gives_a_short_message(tmp_path, slide_asf,
                                                                     digits):
    with pytest.raises(FormatError, match=rf":7: expected a frame number of at most 30 digits, "
                       rf"found {digits} digits") as info:
        read_amc(write(tmp_path, SLIDE_AMC.replace("\n2\n", "\n" + "2" * digits + "\n")),
                 slide_asf)
    assert len(str(info.value)) < 200


@pytest.mark.parametrize("value,found", [("1e300", "1e300"), ("inf", "'inf'")])
def test_huge_and_infinite_values_are_format_errors(tmp_path, slide_asf, value, found):
    text = SLIDE_AMC.replace("lower 0 90 0.5", f"lower 0 {value} 0.5")
    with pytest.raises(FormatError, match=rf"expected a number for bone 'lower'.*found {found}"):
        read_amc(write(tmp_path, text), slide_asf)


def test_an_fps_out_of_range_is_a_format_error(turn_asf):
    with pytest.raises(FormatError, match=r"expected an AMC frame rate from 0\.001 to 10000 Hz, "
                       r"found 1e\+300"):
        read_amc(DATA / "turn.amc", turn_asf, fps=1e300)
