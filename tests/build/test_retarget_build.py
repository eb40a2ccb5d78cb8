"""mgbuild on clips of several skeletons: every clip is retargeted onto the graph's one."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from motiongraph.build.clipset import load_clipset
from motiongraph.build.manifest import ClipSpec
from motiongraph.build.pipeline import BuildParams, Target, build
from motiongraph.core.fk import forward_kinematics
from motiongraph.mocap.load import read_skeleton
from motiongraph.runtime.graph import MotionGraph
from tests.paths import DATA, MOCAP

ASF16 = MOCAP / "cmu16" / "16.asf"
WALK16 = MOCAP / "cmu16" / "16_15.amc"
WALK127 = DATA / "127_03_walk60.amc"
ASF127 = DATA / "127.asf"
MIXAMO = DATA / "16_15_mixamo40.bvh"


def bone_lengths(skeleton, positions):
    j = np.arange(1, skeleton.num_joints)
    return np.linalg.norm(positions[:, j] - positions[:, skeleton.parents[j]], axis=-1)


def specs():
    return [ClipSpec(WALK16, "walk", asf=ASF16), ClipSpec(WALK127, "walk", asf=ASF127)]


def test_clips_of_another_subject_go_onto_the_first_clips_skeleton():
    clips = load_clipset(specs(), 30.0, min_frames=4)
    target = read_skeleton(ASF16)
    assert clips.skeleton.same_structure(target)
    a, b = clips.starts[1], clips.stops[1]
    got = bone_lengths(target, clips.positions[a:b])
    want = np.linalg.norm(target.offsets[1:], axis=-1)
    np.testing.assert_allclose(got, np.broadcast_to(want, got.shape), atol=1e-9)


def test_a_retargeted_clip_stands_on_the_floor_of_the_clips_already_on_the_target():
    clips = load_clipset(specs(), 30.0, min_frames=4)
    feet = [clips.skeleton.index(n) for n in ("lfoot", "ltoes", "rfoot", "rtoes")]
    lows = [clips.positions[a:b][:, feet, 1].min()
            for a, b in zip(clips.starts, clips.stops, strict=True)]
    assert abs(lows[1] - lows[0]) < 0.005  # both lowest foot joints at one height (5 mm)


def test_the_first_clips_own_frames_are_not_changed_by_retargeting_the_others():
    alone = load_clipset(specs()[:1], 30.0, min_frames=4)
    mixed = load_clipset(specs(), 30.0, min_frames=4)
    n = alone.num_frames
    np.testing.assert_array_equal(mixed.positions[:n], alone.positions)


def test_skeleton_option_puts_every_clip_on_that_skeleton():
    target = read_skeleton(ASF127)
    clips = load_clipset(specs(), 30.0, min_frames=4, target=target, target_name="127.asf")
    assert clips.skeleton is target
    got = bone_lengths(target, clips.positions)
    want = np.linalg.norm(target.offsets[1:], axis=-1)
    np.testing.assert_allclose(got, np.broadcast_to(want, got.shape), atol=1e-9)


def test_a_rig_with_other_joint_names_is_mapped_by_the_shipped_humanoid_map():
    clips = load_clipset([ClipSpec(WALK16, "walk", asf=ASF16), ClipSpec(MIXAMO, "walk")],
                         120.0, min_frames=4)
    # frames 101-140 of the same take, from the MotionBuilder BVH: the pose agrees with
    # the AMC's own to a few centimetres (the converter's own error)
    a = clips.starts[1]
    pos_bvh = clips.positions[a : a + 40]
    pos_amc = clips.positions[100:140]
    root = clips.skeleton.index("root")
    rel_bvh = pos_bvh - pos_bvh[:, root : root + 1]
    rel_amc = pos_amc - pos_amc[:, root : root + 1]
    assert np.median(np.linalg.norm(rel_bvh - rel_amc, axis=-1)) < 0.03


def test_a_graph_built_from_two_subjects_plays_on_the_target_skeleton(tmp_path):
    out = tmp_path / "g.bin"
    spec = [*specs(), ClipSpec(MOCAP / "cmu16" / "16_16.amc", "walk", asf=ASF16)]
    build(spec, BuildParams(), out, target=Target(read_skeleton(ASF16), "16.asf"))
    g = MotionGraph.load(out)
    assert g.skeleton.same_structure(read_skeleton(ASF16))
    pos, _ = forward_kinematics(skeleton=g.skeleton,
                                root_positions=np.asarray(g.arrays["frame_root"]),
                                rotations=np.asarray(g.arrays["frame_rot"], dtype=np.float64))
    assert np.isfinite(pos).all()


def _mgbuild(*args):
    return subprocess.run([sys.executable, "-m", "motiongraph.cli.build", "-q", *args],
                          capture_output=True, text=True, timeout=300)


def test_skeleton_that_is_not_a_skeleton_is_one_line_and_exit_2(tmp_path):
    bad = tmp_path / "notes.txt"
    bad.write_text("hello\n")
    r = _mgbuild(str(WALK16), "--asf", str(ASF16), "--skeleton", str(bad),
                 "-o", str(tmp_path / "g.bin"))
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "notes.txt" in r.stderr
    assert not (tmp_path / "g.bin").exists()


def test_a_joint_map_naming_joints_the_clip_lacks_is_one_line_and_exit_2(tmp_path):
    jm = tmp_path / "map.toml"
    jm.write_text('[joints]\nlfemur = "LeftThigh"\nrfemur = "RightThigh"\n')
    r = _mgbuild(str(WALK16), str(MIXAMO), "--asf", str(ASF16), "--joint-map", str(jm),
                 "--fps", "120", "--window", "0.2", "-o", str(tmp_path / "g.bin"))
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and "LeftThigh" in line


def test_an_unmappable_rig_names_the_joints_it_cannot_drive(tmp_path):
    text = MIXAMO.read_text().replace("LeftUpLeg", "ThighL").replace("RightUpLeg", "ThighR")
    odd = tmp_path / "odd.bvh"
    odd.write_text(text)
    r = _mgbuild(str(WALK16), str(odd), "--asf", str(ASF16), "--fps", "120", "--window", "0.2",
                 "-o", str(tmp_path / "g.bin"))
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and "femur" in line, line


@pytest.mark.parametrize("flag", ["--skeleton", "--joint-map"])
def test_help_describes_the_retargeting_options(flag):
    r = _mgbuild("--help")
    assert flag in r.stdout
