"""Tests of the BVH reader: known answers, channel orders, file variants, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.errors import FormatError
from motiongraph.mocap.bvh import read_bvh
from tests.paths import DATA, ROOT

DATA = DATA
BVH_16_15 = ROOT / "assets" / "mocap" / "bvh" / "16_15.bvh"
ODD = (DATA / "odd_channels.bvh").read_text()


def write(tmp_path: Path, text: str | bytes, name: str = "clip.bvh") -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, newline="")
    return p


def test_structure_names_end_sites_after_their_joint():
    m = read_bvh(DATA / "odd_channels.bvh")
    sk = m.skeleton
    assert sk.names == ("hips", "slider", "slider_end")
    np.testing.assert_array_equal(sk.parents, [-1, 0, 1])
    np.testing.assert_array_equal(sk.end_sites, [False, False, True])
    np.testing.assert_allclose(sk.offsets, [[0, 0, 0], [0, 0.1, 0], [0, 0, 0.05]])


def test_channel_listing_is_applied_last_to_first():
    sk = read_bvh(DATA / "odd_channels.bvh").skeleton
    # Yrotation Xrotation Zrotation is Ry @ Rx @ Rz: Z applied first
    assert sk.rot_orders[0] == "zxy"
    assert sk.rot_orders[1] == "xyz"


def test_odd_channel_order_and_six_channels_on_a_non_root_joint_give_known_positions():
    m = read_bvh(DATA / "odd_channels.bvh")
    pos_cm = m.positions() * 100
    # frame 1: root at (1, 2, 3) turned Ry(90); the slider's position channels (0, 20, 0)
    # replace its OFFSET; its end site (0, 0, 5) turns into +X.
    np.testing.assert_allclose(pos_cm[0], [[1, 2, 3], [1, 22, 3], [6, 22, 3]], atol=1e-9)
    # frame 2: root Rx(90) takes the slider (0, 10, 0) to +Z; slider Rz(90) leaves Z alone
    np.testing.assert_allclose(pos_cm[1], [[0, 0, 0], [0, 0, 10], [0, -5, 10]], atol=1e-9)
    # frame 3: Y 90 X 90 is Ry(90) @ Rx(90): +Y goes to +Z, then to +X (not to +Z)
    np.testing.assert_allclose(pos_cm[2], [[0, 0, 0], [10, 0, 0], [10, -5, 0]], atol=1e-9)
    assert m.translations is not None


def test_rotation_matches_the_matrix_product_of_the_listed_axes():
    m = read_bvh(DATA / "odd_channels.bvh")
    y, x, z = np.deg2rad([90.0, 90.0, 0.0])
    ry = quat.from_axis_angle(np.array([0.0, 1.0, 0.0]), y)
    rx = quat.from_axis_angle(np.array([1.0, 0.0, 0.0]), x)
    rz = quat.from_axis_angle(np.array([0.0, 0.0, 1.0]), z)
    expected = quat.mul(ry, quat.mul(rx, rz))
    assert quat.angle_between(m.rotations[2, 0], expected) < 1e-12


def test_frame_time_gives_fps_snapped_to_whole_rates():
    assert read_bvh(DATA / "odd_channels.bvh").fps == 30.0
    assert read_bvh(BVH_16_15).fps == 120.0


def test_unit_scale_converts_to_metres():
    m = read_bvh(DATA / "odd_channels.bvh", unit_m=1.0)
    np.testing.assert_allclose(m.skeleton.offsets[1], [0, 10, 0])


def test_root_offset_is_replaced_by_position_channels():
    m = read_bvh(BVH_16_15)
    # the root OFFSET repeats frame 1's position; adding it would move the root ~180 cm
    np.testing.assert_allclose(m.root_positions[0] * 100, [6.939, 97.422, -151.953])


def test_raw_numbers_are_kept():
    m = read_bvh(DATA / "odd_channels.bvh")
    assert m.raw.format == "bvh"
    assert m.raw.layout[:6] == ((0, "tx"), (0, "ty"), (0, "tz"), (0, "ry"), (0, "rx"),
                                (0, "rz"))
    np.testing.assert_array_equal(m.raw.values[0, :6], [1, 2, 3, 90, 0, 0])


@pytest.mark.parametrize("ending", ["\r\n", "\r"])
def test_crlf_and_cr_files_read_like_lf(tmp_path, ending):
    m = read_bvh(write(tmp_path, ODD.replace("\n", ending)))
    ref = read_bvh(DATA / "odd_channels.bvh")
    np.testing.assert_array_equal(m.raw.values, ref.raw.values)
    assert m.skeleton.same_structure(ref.skeleton, atol=0)


def test_tabs_braces_on_name_lines_and_trailing_blank_lines_are_accepted(tmp_path):
    text = ODD.replace("ROOT hips\n{", "ROOT hips {").replace("  ", "\t") + "\n\n  \n"
    m = read_bvh(write(tmp_path, text))
    assert m.num_frames == 3


def test_joint_with_fewer_channels_and_zero_channels(tmp_path):
    text = ODD.replace(
        "CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation",
        "CHANNELS 1 Zrotation",
    ).replace(" 0 20 0 0 0 0\n", " 0\n").replace(" 0 10 0 90 0 0\n", " 90\n").replace(
        " 0 10 0 0 0 0\n", " 0\n")
    m = read_bvh(write(tmp_path, text))
    assert m.skeleton.channels[1] == ("rz",)
    assert m.translations is None


# -- malformed input ----------------------------------------------------------------------
ROW2 = "0 0 0 0 90 0 0 10 0 90 0 0"
BAD_CASES = {
    # name: (text, line, expected fragment, found fragment)
    "truncated motion": (ODD[: ODD.rindex("0 0 0 90 90")], 20, "3 frames as 'Frames:' says",
                         "2 (truncated file?)"),
    "truncated hierarchy": (ODD[: ODD.index("End Site")], 9, "'}'", "the end of the hierarchy"),
    "wrong value count": (ODD.replace(ROW2, ROW2[:-2]), 20, "12 channel values a frame",
                          "11 values"),
    "counts that only add up": (ODD.replace(ROW2 + "\n0 0 0 90", ROW2[:-2] + "\n0 0 0 0 90"),
                                20, "12 channel values a frame", "11 values"),
    "NaN": (ODD.replace(ROW2, ROW2.replace("90 0 0", "nan 0 0")), 20, "(finite)", "'nan'"),
    "non-numeric value": (ODD.replace(ROW2, ROW2.replace("90 0 0", "x 0 0")), 20,
                          "a channel value", "'x'"),
    "more frames than declared": (ODD + "1 1 1 1 1 1 1 1 1 1 1 1\n", 22, "3 frames", "more data"),
    "no MOTION": (ODD[: ODD.index("MOTION")], 15, "a MOTION section", "the end of the file"),
    "unknown channel": (ODD.replace("Yrotation Xrotation\n", "Yrotation Wrotation\n"), 9,
                        "a channel such as Xposition or Zrotation", "Wrotation"),
    "channel count above 6": (ODD.replace("CHANNELS 6 Xposition Yposition Zposition Zrot",
                                          "CHANNELS 7 Xposition Yposition Zposition Zrot"), 9,
                              "a channel count from 0 to 6", "7"),
    "superscript channel count": (ODD.replace("CHANNELS 6 Xposition Yposition Zposition Zr",
                                              "CHANNELS \u00b2 Xposition Yposition Zposition Zr"),
                                  9, "a channel count from 0 to 6", "\u00b2"),
    "missing OFFSET": (ODD.replace("    OFFSET 0 10 0\n", ""), 6, "an OFFSET for 'slider'",
                       "none"),
    "short OFFSET": (ODD.replace("OFFSET 0 10 0", "OFFSET 0 10"), 9,
                     "an OFFSET number for 'slider'", "'CHANNELS'"),
    "missing brace": (ODD.replace("  }\n}\nMOTION", "  }\nMOTION"), 14, "'}'",
                      "the end of the hierarchy"),
    "second root": (ODD.replace("MOTION", "ROOT x\n{\n OFFSET 0 0 0\n}\nMOTION"), 16,
                    "one ROOT per file", "a second ROOT"),
    "frames not a number": (ODD.replace("Frames: 3", "Frames: three"), 17,
                            "'Frames: N' with a whole number", "Frames: three"),
    "zero frame time": (ODD.replace("Frame Time: 0.0333333", "Frame Time: 0"), 18,
                        "a positive Frame Time", "0"),
    "missing frame time": (ODD.replace("Frame Time: 0.0333333\n", ""), 18, "'Frame Time: T'",
                           "1 2 3 90"),
    "duplicate joint name": (ODD.replace("JOINT slider", "JOINT hips"), 6, "a unique joint name",
                             "'hips' again"),
    "repeated channel": (ODD.replace("Zrotation Yrotation Xrotation",
                                     "Zrotation Yrotation Yrotation"), 9,
                         "each channel once for 'slider'", "Yrotation"),
    "not a BVH file": ("hello\n", 1, "HIERARCHY", "hello"),
    "misspelt HIERARCHY": (ODD.replace("HIERARCHY", "HIERARCY"), 1, "HIERARCHY", "HIERARCY"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_malformed_bvh_raises_format_error_with_line(tmp_path, case):
    text, line, expected, found = BAD_CASES[case]
    path = write(tmp_path, text)
    with pytest.raises(FormatError) as info:
        read_bvh(path)
    err = info.value
    assert err.path == str(path)
    assert err.line == line
    assert expected in err.expected
    assert found in err.found
    assert str(err).startswith(f"{path}:{line}: expected ")


def test_empty_and_binary_files_are_format_errors(tmp_path):
    with pytest.raises(FormatError, match="empty file"):
        read_bvh(write(tmp_path, ""))
    with pytest.raises(FormatError, match=r"junk\.bvh:3: expected a BVH motion, found binary"):
        read_bvh(write(tmp_path, b"\x89PNG\r\n\x1a\n\x00\x00", "junk.bvh"))


def test_absurdly_deep_nesting_is_a_format_error_not_a_recursion_error(tmp_path):
    n = 1500
    text = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
    text += "".join(f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n" for i in range(1, n))
    text += "}\n" * n + "MOTION\nFrames: 1\nFrame Time: 0.1\n" + " 0" * (n + 2) + "\n"
    with pytest.raises(FormatError, match="hierarchy under 500 levels deep"):
        read_bvh(write(tmp_path, text))


# -- nothing taken on trust -------------------------------------------------------------------
ONE_JOINT = ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n}\n"
             "MOTION\nFrames: {frames}\nFrame Time: {time}\n{rows}")


def one_joint(frames: str = "1", time: str = "0.01", rows: str = "1 2 3\n") -> str:
    return ONE_JOINT.replace("{frames}", frames).replace("{time}", time).replace("{rows}", rows)


def chain_bvh(levels: int) -> str:
    """A BVH whose root and ``levels - 1`` nested joints make a chain ``levels`` deep."""
    text = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n"
    for i in range(1, levels):
        text += f"JOINT j{i}\n{{\nOFFSET 0 1 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n"
    text += "}\n" * levels
    return text + "MOTION\nFrames: 1\nFrame Time: 0.01\n" + " ".join(["0"] * 3 * levels) + "\n"


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    plain = read_bvh(write(tmp_path, one_joint()))
    m = read_bvh(write(tmp_path, b"\xef\xbb\xbf" + one_joint().encode(), "bom.bvh"))
    np.testing.assert_array_equal(m.root_positions, plain.root_positions)


def test_a_huge_frame_claim_without_channels_fails_at_once(tmp_path):
    text = ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 0\n}\n"
            "MOTION\nFrames: 1000000000\nFrame Time: 0.01\n")
    with pytest.raises(FormatError, match=r"clip\.bvh:7: expected CHANNELS on at least one "
                       r"joint, found no channels in the hierarchy"):
        read_bvh(write(tmp_path, text))


def test_a_frame_count_of_thousands_of_digits_is_a_format_error(tmp_path):
    with pytest.raises(FormatError, match=r":8: expected a frame count of at most 9 digits, "
                       r"found 5000 digits"):
        read_bvh(write(tmp_path, one_joint(frames="9" * 5000)))


def test_a_frame_claim_beyond_the_size_bound_fails_before_reading_rows(tmp_path):
    with pytest.raises(FormatError, match=r":8: expected at most 16777216 frames × joints, "
                       r"found 999999999 frames × 1 joints"):
        read_bvh(write(tmp_path, one_joint(frames="999999999")))


def test_frames_must_match_the_frame_lines_present(tmp_path):
    with pytest.raises(FormatError, match=r"expected 5 frames as 'Frames:' says, found 2"):
        read_bvh(write(tmp_path, one_joint(frames="5", rows="1 2 3\n4 5 6\n")))
    with pytest.raises(FormatError, match=r":11: expected 1 frames as 'Frames:' says, "
                       r"found more data"):
        read_bvh(write(tmp_path, one_joint(frames="1", rows="1 2 3\n4 5 6\n")))


@pytest.mark.parametrize("time", ["5e-324", "1e-5", "2000", "5000"])
def test_a_frame_time_out_of_range_is_a_format_error(tmp_path, time):
    with pytest.raises(FormatError, match=r":9: expected a Frame Time in seconds from "
                       r"0\.0001 to 1000, found " + time):
        read_bvh(write(tmp_path, one_joint(time=time)))


def test_huge_channel_values_and_offsets_are_format_errors(tmp_path):
    with pytest.raises(FormatError, match=r":10: expected a channel value within ±1e\+09, "
                       r"found 1e300"):
        read_bvh(write(tmp_path, one_joint(rows="1 2 1e300\n")))
    text = one_joint().replace("OFFSET 0 0 0", "OFFSET 0 -1e12 0")
    with pytest.raises(FormatError, match=r":4: expected an OFFSET number for 'a' within "
                       r"±1e\+09, found -1e12"):
        read_bvh(write(tmp_path, text))


def test_a_unit_out_of_range_is_a_format_error(tmp_path):
    with pytest.raises(FormatError, match=r"expected a BVH unit from 1e-06 to 1000 metres, "
                       r"found 1e\+300"):
        read_bvh(write(tmp_path, one_joint()), unit_m=1e300)


def test_the_depth_limit_named_is_the_one_enforced(tmp_path):
    m = read_bvh(write(tmp_path, chain_bvh(499)))
    assert m.skeleton.num_joints == 499
    with pytest.raises(FormatError, match=r"expected a joint hierarchy under 500 levels deep, "
                       r"found deeper nesting"):
        read_bvh(write(tmp_path, chain_bvh(500)))


def test_long_tokens_are_quoted_short_on_one_line(tmp_path):
    text = one_joint().replace("ROOT a", "ROOT a\n" + "x" * 5000)
    with pytest.raises(FormatError) as info:
        read_bvh(write(tmp_path, text))
    message = str(info.value)
    assert "\n" not in message and len(message) < 200
    assert message.endswith("x...")


def test_a_hundred_thousand_sibling_joints_parse_in_linear_time(tmp_path):
    import time

    n = 100_000
    joints = "JOINT j{}\n{{\nOFFSET 0 1 0\nCHANNELS 0\nEnd Site\n{{\nOFFSET 0 1 0\n}}\n}}\n"
    text = ("HIERARCHY\nROOT a\n{\nOFFSET 0 0 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n"
            + "".join(joints.format(i) for i in range(n))
            + "}\nMOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0\n")
    path = write(tmp_path, text)
    start = time.perf_counter()
    m = read_bvh(path)
    # a few seconds on an idle machine; the bound leaves room for a loaded one
    assert time.perf_counter() - start < 60
    assert m.skeleton.num_joints == 2 * n + 1
