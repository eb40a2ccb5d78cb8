"""Joint maps: the user's TOML map, the shipped humanoid map, and what is missing."""

from __future__ import annotations

import numpy as np
import pytest

from motiongraph.core.errors import FormatError
from motiongraph.core.skeleton import make_skeleton
from motiongraph.mocap.bvh import read_bvh
from motiongraph.mocap.load import load_motion
from motiongraph.retarget import read_joint_map, retarget
from motiongraph.retarget.jointmap import (
    JointMap,
    canonical_names,
    correspond,
    humanoid_map,
    normalize_name,
)
from tests.paths import DATA, MOCAP

MIXAMO_BVH = DATA / "16_15_mixamo40.bvh"


@pytest.fixture(scope="module")
def cmu():
    return load_motion(MOCAP / "cmu16" / "16_15.amc").slice(100, 140)


@pytest.fixture(scope="module")
def renamed():
    return read_bvh(MIXAMO_BVH)


def write_map(tmp_path, body: str):
    p = tmp_path / "map.toml"
    p.write_text(body)
    return p


def test_the_shipped_map_names_cmus_bones_for_each_rig_family():
    hm = humanoid_map()
    families = [name for name, _ in hm.rigs]
    assert families == ["cmu", "mixamo", "cmu_bvh"]
    assert "lfemur" in hm.required and "lhipjoint" not in hm.required
    table = dict(hm.rigs)
    assert table["mixamo"]["ltoes"] == ("LeftToeBase", "LeftToe")
    assert table["cmu_bvh"]["upperback"] == ("Spine",) and table["mixamo"]["lowerback"] == (
        "Spine",)
    assert len(table["cmu"]) == 31


def test_names_match_ignoring_case_and_a_namespace_prefix():
    assert normalize_name("mixamorig:LeftUpLeg") == "leftupleg"
    sk = make_skeleton(["mixamorig:Hips", "mixamorig:Spine", "mixamorig:Spine2"], [-1, 0, 1],
                       np.zeros((3, 3)))
    assert canonical_names(sk, humanoid_map()) == {"root": 0, "lowerback": 1, "thorax": 2}


def test_the_family_matching_most_joints_reads_a_rig(renamed):
    canon = canonical_names(renamed.skeleton, humanoid_map())
    names = renamed.skeleton.names
    # CMU BVH names: "Spine" is CMU's upperback there, not Mixamo's lowerback
    assert names[canon["upperback"]] == "Spine" and names[canon["lowerback"]] == "LowerBack"
    assert len(canon) == 29


def test_a_user_map_carries_a_renamed_clip(tmp_path, renamed, cmu):
    table = {"root": "Hips", "lowerback": "LowerBack", "upperback": "Spine",
             "thorax": "Spine1", "lowerneck": "Neck", "upperneck": "Neck1", "head": "Head"}
    for side, s in (("l", "Left"), ("r", "Right")):
        table.update({f"{side}femur": f"{s}UpLeg", f"{side}tibia": f"{s}Leg",
                      f"{side}foot": f"{s}Foot", f"{side}toes": f"{s}ToeBase",
                      f"{side}clavicle": f"{s}Shoulder", f"{side}humerus": f"{s}Arm",
                      f"{side}radius": f"{s}ForeArm", f"{side}wrist": f"{s}Hand"})
    body = "[joints]\n" + "".join(f'{k} = "{v}"\n' for k, v in table.items())
    jm = read_joint_map(write_map(tmp_path, body))
    assert jm.pairs[0] == ("root", "Hips") and len(jm.pairs) == 23
    out = retarget(renamed, cmu.skeleton, jm)
    auto = retarget(renamed, cmu.skeleton)
    # the same as the shipped map's answer except the hand bones the user map leaves out
    sk = cmu.skeleton
    body_joints = [sk.index(n) for n in table] + [sk.index("head_end")]
    np.testing.assert_allclose(out.positions()[:, body_joints], auto.positions()[:, body_joints],
                               atol=1e-9)
    assert np.max(np.abs(out.rotations[:, sk.index("lhand")] - [1, 0, 0, 0])) < 1e-12


def test_a_map_naming_joints_the_clip_lacks_names_each_one(tmp_path, renamed, cmu):
    p = write_map(tmp_path, '[joints]\nroot = "Hips"\nlfemur = "LeftThigh"\n'
                            'rfemur = "RightThigh"\n')
    with pytest.raises(FormatError, match=r"map\.toml: expected only joints that "
                       r"16_15_mixamo40\.bvh has \(it has no 'LeftThigh', 'RightThigh'\), "
                       r"found 2 such names in the map"):
        retarget(renamed, cmu.skeleton, read_joint_map(p))


def test_a_map_naming_joints_the_target_lacks_names_each_one(tmp_path, renamed, cmu):
    jm = JointMap((("pelvis", "Hips"), ("root", "LowerBack")), "m.toml")
    with pytest.raises(FormatError, match=r"m\.toml: expected only joints that 16\.asf has "
                       r"\(it has no 'pelvis'\)"):
        correspond(renamed.skeleton, cmu.skeleton, jm, source_label="clip",
                   target_label="16.asf")


def test_unmatched_required_joints_are_named(renamed, cmu):
    sk = renamed.skeleton
    names = [{"LeftLeg": "LeftShin", "RightForeArm": "RightLowerArm"}.get(n, n)
             for n in sk.names]
    odd = make_skeleton(names, sk.parents, sk.offsets)
    with pytest.raises(FormatError, match=r"clip\.bvh: expected a joint for each humanoid "
                       r"joint of 16\.asf \(give a joint map: --joint-map MAP\.toml\); none "
                       r"matches ltibia, rradius, found 2 unmatched"):
        correspond(odd, cmu.skeleton, source_label="clip.bvh", target_label="16.asf")


def test_other_topologies_without_a_humanoid_target_name_the_rotating_joints():
    a = make_skeleton(["base", "arm", "hand"], [-1, 0, 1], np.eye(3))
    b = make_skeleton(["pelvis", "limb", "tip"], [-1, 0, 1], np.eye(3))
    with pytest.raises(FormatError, match="none matches pelvis, limb, tip, found 3 unmatched"):
        correspond(a, b)
    c = make_skeleton(["base", "arm", "hand"], [-1, 0, 1], 2 * np.eye(3))
    assert correspond(a, c).source_of.tolist() == [0, 1, 2]


@pytest.mark.parametrize(("body", "message"), [
    ("joints = 3\n", r"expected a \[joints\] table"),
    ("[joints]\nroot = 3\n", r'expected root = "a joint name of the clip", found 3'),
    ('[joints]\nroot = "Hips"\nhead = "Hips"\n',
     "expected clip joint 'Hips' for one target joint, found it for both root and head"),
    ("[joints\n", r"map\.toml:1: expected valid TOML"),
])
def test_a_malformed_map_is_one_clear_error(tmp_path, body, message):
    with pytest.raises(FormatError, match=message):
        read_joint_map(write_map(tmp_path, body))


def test_a_missing_map_file_is_named(tmp_path):
    with pytest.raises(FormatError, match=r"nope\.toml: expected a joint map \(\.toml\), "
                       "found no such file"):
        read_joint_map(tmp_path / "nope.toml")
