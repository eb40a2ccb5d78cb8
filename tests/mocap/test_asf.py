"""Tests of the ASF reader: small files with known skeletons, the CMU file, and bad input."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from motiongraph.core import quat
from motiongraph.core.errors import FormatError
from motiongraph.mocap.asf import asf_path_for, read_asf
from tests.paths import DATA, ROOT

DATA = DATA
CMU = ROOT / "assets" / "mocap" / "cmu16"
SLIDE = (DATA / "slide.asf").read_text()


def write(tmp_path: Path, text: str | bytes, name: str = "skel.asf") -> Path:
    p = tmp_path / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, newline="")
    return p


def read_error(path: Path) -> FormatError:
    with pytest.raises(FormatError) as info:
        read_asf(path)
    return info.value


def test_two_bone_skeleton_has_bone_start_joints_and_end_site():
    asf = read_asf(DATA / "slide.asf")
    sk = asf.skeleton
    assert sk.names == ("root", "upper", "lower", "lower_end")
    np.testing.assert_array_equal(sk.parents, [-1, 0, 1, 2])
    # length 0.0254 in :units makes one ASF unit one metre
    assert asf.length_unit_m == pytest.approx(1.0)
    np.testing.assert_allclose(sk.offsets, [[0, 0, 0], [0, 0, 0], [0, 1, 0], [0.5, 0, 0]])
    np.testing.assert_array_equal(sk.end_sites, [False, False, False, True])
    assert asf.joint_bones == ("root", "upper", "lower", None)


def test_dofs_in_odd_order_with_translation_and_length_keep_their_order():
    sk = read_asf(DATA / "slide.asf").skeleton
    assert sk.channels[1] == ("l", "tx", "rx", "ty", "tz")
    assert sk.channels[2] == ("rz", "ry", "l")
    # rotation dofs apply in the order listed: 'rz ry' is Ry @ Rz
    assert sk.rot_orders[1:3] == ("x", "zy")
    assert sk.has_translation()


def test_bone_axis_is_the_joint_pre_rotation():
    sk = read_asf(DATA / "slide.asf").skeleton
    expected = quat.from_euler(np.array([0.0, 0.0, 90.0]), "xyz", degrees=True)
    assert quat.angle_between(sk.axes[1], expected) < 1e-12


def test_limits_spanning_lines_and_several_pairs_a_line_are_read():
    asf = read_asf(DATA / "slide.asf")
    assert asf.bones["upper"].limits == [(-1, 1), (-5, 5), (-180, 180), (-5, 5), (-5, 5)]
    assert asf.bones["lower"].limits == [(-180, 180), (-180, 180), (-1, 1)]


def test_crlf_and_cr_line_endings_read_the_same(tmp_path):
    lf = read_asf(DATA / "slide.asf").skeleton
    for i, ending in enumerate(("\r\n", "\r")):
        p = write(tmp_path, SLIDE.replace("\n", ending), f"s{i}.asf")
        assert read_asf(p).skeleton.same_structure(lf, atol=0)


def test_radian_units_convert_axis_angles(tmp_path):
    text = SLIDE.replace("angle deg", "angle rad").replace("axis 0 0 90 XYZ",
                                                           f"axis 0 0 {np.pi / 2!r} XYZ")
    sk = read_asf(write(tmp_path, text)).skeleton
    expected = quat.from_euler(np.array([0.0, 0.0, 90.0]), "xyz", degrees=True)
    assert quat.angle_between(sk.axes[1], expected) < 1e-12


def test_length_unit_override_scales_offsets():
    asf = read_asf(DATA / "slide.asf", length_unit_m=0.01)
    np.testing.assert_allclose(asf.skeleton.offsets[2], [0, 0.01, 0])


def test_cmu_skeleton_has_31_bones_and_cmu_units():
    asf = read_asf(CMU / "16.asf")
    sk = asf.skeleton
    assert len(asf.bones) == 30
    assert sk.num_joints == 31 + int(sk.end_sites.sum())
    assert asf.length_unit_m == pytest.approx(0.0254 / 0.45)
    assert sk.channels[sk.index("lhipjoint")] == ()
    assert sk.channels[sk.index("ltibia")] == ("rx",)
    # the femur hangs from the end of the hip joint bone
    hip = asf.bones["lhipjoint"]
    np.testing.assert_allclose(sk.offsets[sk.index("lfemur")],
                               hip.direction * hip.length * asf.length_unit_m)


def test_asf_path_for_finds_the_cmu_skeleton_beside_an_amc():
    assert asf_path_for(CMU / "16_15.amc") == CMU / "16.asf"


def test_bones_listed_in_a_different_order_give_the_same_skeleton(tmp_path):
    begin = SLIDE.index("  begin\n     id 1")
    middle = SLIDE.index("  begin\n     id 2")
    end = SLIDE.index(":hierarchy")
    swapped = SLIDE[:begin] + SLIDE[middle:end] + SLIDE[begin:middle] + SLIDE[end:]
    sk = read_asf(write(tmp_path, swapped)).skeleton
    assert sk.same_structure(read_asf(DATA / "slide.asf").skeleton, atol=0)


# -- malformed input: FormatError naming the file, line, expected and found ----------------
BAD_CASES = {
    # name: (text, line, expected fragment, found fragment)
    "truncated inside a bone": (SLIDE[: SLIDE.index("     length 0.5")], 28,
                                "'end' of the bone begun at line 25", "the end of the file"),
    "wrong value count": (SLIDE.replace("direction 0 1 0", "direction 0 1"), 17,
                          "3 numbers for bone direction", "2 values"),
    "NaN": (SLIDE.replace("length 0.5", "length nan"), 29, "(finite)", "'nan'"),
    "non-numeric value": (SLIDE.replace("length 0.5", "length half"), 29,
                          "a number for bone length", "'half'"),
    "unknown bone in hierarchy": (SLIDE.replace("upper lower", "upper elbow"), 39,
                                  "a bone defined in :bonedata", "unknown bone 'elbow'"),
    "cyclic hierarchy": (SLIDE.replace("    root upper\n    upper lower",
                                       "    upper lower\n    lower upper"), 40,
                         "without cycles", "a cycle through 'upper'"),
    "a second parent": (SLIDE.replace("upper lower", "upper lower\n    lower upper"), 40,
                        "one parent for bone 'upper'", "'root' and 'lower'"),
    "unknown dof": (SLIDE.replace("dof rz ry l", "dof rz rw l"), 31,
                    "dof names from rx ry rz tx ty tz l", "rw"),
    "repeated dof": (SLIDE.replace("dof rz ry l", "dof rz rz l"), 31, "each dof once", "rz rz l"),
    "too few limits": (SLIDE.replace("           (-1 1)\n  end", "  end"), 33,
                       "3 limit pairs for bone 'lower'", "2"),
    "bad angle unit": (SLIDE.replace("angle deg", "angle grad"), 7, "angle deg or rad", "grad"),
    "bad axis order": (SLIDE.replace("axis 0 0 0 XYZ", "axis 0 0 0 XYQ"), 30,
                       "an axis order such as XYZ", "XYQ"),
    "duplicate bone": (SLIDE.replace("name lower", "name upper"), 27, "a unique bone name",
                       "'upper' again"),
    "missing end before next section": (SLIDE.replace("           (-1 1)\n  end", "  (-1 1)"),
                                        35, "'end' of the bone begun at line 25", ":hierarchy"),
    "non-integer id": (SLIDE.replace("id 2", "id two"), 26, "an integer bone id", "two"),
    "superscript digit id": (SLIDE.replace("id 2", "id \u00b2"), 26, "an integer bone id",
                             "\u00b2"),
    "bad root order": (SLIDE.replace("RX RY RZ", "RX RY RW"), 9, "root order", "RW"),
    "negative length": (SLIDE.replace("length 0.5", "length -0.5"), 29,
                        "a non-negative bone length", "-0.5"),
    "zero direction": (SLIDE.replace("direction 1 0 0", "direction 0 0 0"), 27,
                       "a non-zero direction for bone 'lower'", "0 0 0"),
    "text before any keyword": ("garbage line\n" + SLIDE, 1, "an ASF keyword", "garbage line"),
    "unknown bone field": (SLIDE.replace("     id 2", "     colour red"), 26,
                           "a bone field", "colour"),
    "truncated hierarchy": (SLIDE[: SLIDE.index("    upper lower")], 38, "'end' of :hierarchy",
                            "the end of the file"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_malformed_asf_raises_format_error_with_line(tmp_path, case):
    text, line, expected, found = BAD_CASES[case]
    path = write(tmp_path, text)
    err = read_error(path)
    assert err.path == str(path)
    assert err.line == line
    assert expected in err.expected
    assert found in err.found
    assert str(err).startswith(f"{path}:{line}: expected ")


def test_missing_hierarchy_section_is_named(tmp_path):
    err = read_error(write(tmp_path, SLIDE[: SLIDE.index(":hierarchy")]))
    assert err.expected == "a ':hierarchy' section"
    assert err.found == "none"


def test_missing_root_section_is_named(tmp_path):
    text = SLIDE[: SLIDE.index(":root")] + SLIDE[SLIDE.index(":bonedata"):]
    err = read_error(write(tmp_path, text))
    assert err.expected == "a ':root' section"


def test_bonedata_without_bones_is_named(tmp_path):
    text = SLIDE[: SLIDE.index("  begin\n     id 1")] + ":hierarchy\n  begin\n  end\n"
    err = read_error(write(tmp_path, text))
    assert err.expected == "at least one bone in :bonedata"
    assert err.line == 13


def test_empty_file_is_a_format_error(tmp_path):
    err = read_error(write(tmp_path, ""))
    assert "empty" in err.found


def test_whitespace_only_file_is_a_format_error(tmp_path):
    err = read_error(write(tmp_path, "\n  \r\n\t\n"))
    assert "empty" in err.found


def test_binary_junk_is_a_format_error_with_its_line(tmp_path):
    err = read_error(write(tmp_path, SLIDE.encode()[:100] + b"\x00\x01\x02" + b"x" * 10))
    assert err.found == "binary data"
    assert err.line == SLIDE[:100].count("\n") + 1


def test_missing_file_is_a_format_error(tmp_path):
    err = read_error(tmp_path / "nope.asf")
    assert err.found == "no such file"


def test_absurdly_deep_hierarchy_is_a_format_error_not_a_recursion_error(tmp_path):
    n = 1500
    text = ":units\n length 1\n:root\n order TX TY TZ RX RY RZ\n:bonedata\n"
    text += "".join(f"begin\nname b{i}\ndirection 0 1 0\nlength 1\nend\n" for i in range(n))
    text += ":hierarchy\nbegin\nroot b0\n" + "".join(f"b{i} b{i + 1}\n" for i in range(n - 1))
    with pytest.raises(FormatError, match="hierarchy under 500 levels deep"):
        read_asf(write(tmp_path, text + "end\n"))


# -- nothing taken on trust -------------------------------------------------------------------
def chain_asf(bones: int) -> str:
    """An ASF whose bones hang in one chain below the root."""
    text = ":units\n length 1\n:root\n order TX TY TZ RX RY RZ\n:bonedata\n"
    text += "".join(f"begin\nname b{i}\ndirection 0 1 0\nlength 1\nend\n" for i in range(bones))
    text += ":hierarchy\nbegin\nroot b0\n" + "".join(f"b{i} b{i + 1}\n" for i in range(bones - 1))
    return text + "end\n"


def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    plain = read_asf(write(tmp_path, SLIDE))
    asf = read_asf(write(tmp_path, b"\xef\xbb\xbf" + SLIDE.encode(), "bom.asf"))
    np.testing.assert_array_equal(asf.skeleton.offsets, plain.skeleton.offsets)


def test_the_depth_limit_named_is_the_one_enforced(tmp_path):
    # the root, 497 bones and the end site make 499 levels
    assert read_asf(write(tmp_path, chain_asf(497))).skeleton.num_joints == 499
    for bones in (498, 985):
        with pytest.raises(FormatError, match=r"expected a bone hierarchy under 500 levels "
                           r"deep, found deeper nesting"):
            read_asf(write(tmp_path, chain_asf(bones)))


def test_a_tiny_length_scale_is_a_format_error_not_an_infinite_unit(tmp_path):
    text = SLIDE.replace(":units", ":units\n  length 5e-324", 1)
    with pytest.raises(FormatError, match=r"expected a length unit \(0\.0254 / scale\) in "
                       r"metres from 1e-06 to 1000, found 5e-324"):
        read_asf(write(tmp_path, text))


def test_a_length_unit_override_out_of_range_is_a_format_error(tmp_path):
    with pytest.raises(FormatError, match=r"expected a length unit in metres from 1e-06 to "
                       r"1000, found 1e\+300"):
        read_asf(write(tmp_path, SLIDE), length_unit_m=1e300)


def test_a_bone_id_of_thousands_of_digits_is_a_format_error(tmp_path):
    text = chain_asf(2).replace("name b1", "id " + "7" * 5000 + "\nname b1")
    with pytest.raises(FormatError, match=r":\d+: expected an integer bone id of at most 9 "
                       r"digits, found 5000 digits"):
        read_asf(write(tmp_path, text))


@pytest.mark.parametrize("value,found", [("1e300", "1e300"), ("inf", "'inf'"),
                                         ("nan", "'nan'")])
def test_huge_and_non_finite_directions_are_format_errors(tmp_path, value, found):
    text = chain_asf(2).replace("direction 0 1 0", f"direction 0 {value} 0", 1)
    with pytest.raises(FormatError, match=r"expected a number for bone direction .*found "
                       + found):
        read_asf(write(tmp_path, text))


def test_long_names_are_quoted_short_on_one_line(tmp_path):
    text = chain_asf(2).replace("root b0", "root " + "q" * 5000)
    with pytest.raises(FormatError) as info:
        read_asf(write(tmp_path, text))
    message = str(info.value)
    assert "\n" not in message and len(message) < 200
    assert "qqq...'" in message


def test_a_hundred_thousand_sibling_bones_parse_in_linear_time(tmp_path):
    import time

    n = 100_000
    text = ":root\n order TX TY TZ RX RY RZ\n:bonedata\n"
    text += "".join(f"begin\nname b{i}\ndirection 0 1 0\nlength 1\ndof rx\nend\n"
                    for i in range(n))
    text += ":hierarchy\nbegin\nroot " + " ".join(f"b{i}" for i in range(n)) + "\nend\n"
    path = write(tmp_path, text)
    start = time.perf_counter()
    asf = read_asf(path)
    # a few seconds on an idle machine; the bound leaves room for a loaded one
    assert time.perf_counter() - start < 90
    assert asf.skeleton.num_joints == 2 * n + 1


def test_a_skeleton_file_beyond_the_size_bound_is_refused_while_read(monkeypatch, tmp_path):
    from motiongraph.mocap import asf as asf_module

    monkeypatch.setattr(asf_module, "MAX_ASF_CHARS", 10_000)
    p = tmp_path / "big.asf"
    text = (ROOT / "assets" / "mocap" / "cmu16" / "16.asf").read_text()
    p.write_text(text * 3)
    with pytest.raises(FormatError, match="an ASF skeleton of at most 10000 characters"):
        read_asf(p)
