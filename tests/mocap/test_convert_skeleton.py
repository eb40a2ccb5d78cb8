"""mgconvert --skeleton FILE [--joint-map MAP.toml]: one clip retargeted and written."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from motiongraph.cli.convert import main
from motiongraph.core.errors import FormatError
from motiongraph.mocap.asf import read_asf
from motiongraph.mocap.bvh import read_bvh
from motiongraph.mocap.load import load_motion, read_skeleton
from motiongraph.retarget import retarget
from tests.paths import DATA, MOCAP

ASF16 = MOCAP / "cmu16" / "16.asf"
WALK127 = DATA / "127_03_walk60.amc"
RENAMED = DATA / "16_15_mixamo40.bvh"


def run(*args: str | Path) -> subprocess.CompletedProcess:
    """mgconvert in a fresh interpreter, as users run it."""
    return subprocess.run([sys.executable, "-m", "motiongraph.cli.convert", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def common_positions(a, b) -> tuple[np.ndarray, np.ndarray]:
    names = [n for n in a.skeleton.names if n in b.skeleton.names]
    return (a.positions()[:, [a.skeleton.index(n) for n in names]],
            b.positions()[:, [b.skeleton.index(n) for n in names]])


def test_read_skeleton_takes_an_asf_or_a_bvh_hierarchy():
    assert read_skeleton(ASF16).names == read_asf(ASF16).skeleton.names
    assert read_skeleton(RENAMED).names[:2] == ("Hips", "LowerBack")


@pytest.mark.parametrize(("name", "content", "found"), [
    ("clip.amc", ":FULLY-SPECIFIED\n", "found an AMC motion"),
    ("notes.txt", "hello\n", "found '.txt'"),
])
def test_read_skeleton_refuses_a_file_that_is_not_a_skeleton(tmp_path, name, content, found):
    p = tmp_path / name
    p.write_text(content)
    with pytest.raises(FormatError, match=f"{name}: expected a skeleton file: an .asf, or a "
                       f".bvh whose hierarchy is used, {found}"):
        read_skeleton(p)


def test_an_unreadable_skeleton_file_is_named(tmp_path):
    bad = tmp_path / "bad.asf"
    bad.write_text("this is not an ASF\n")
    with pytest.raises(FormatError, match=r"bad\.asf"):
        read_skeleton(bad)


def test_another_subject_onto_16_writes_an_amc_and_asf_pair(tmp_path, capsys):
    out = tmp_path / "walk_on16.amc"
    assert main([str(DATA / "127.asf"), str(WALK127), "-o", str(out), "--skeleton",
                 str(ASF16)]) == 0
    assert capsys.readouterr().out.strip().endswith(", 38 joints, retargeted onto 16.asf")
    back = load_motion(out, tmp_path / "walk_on16.asf")
    want = retarget(load_motion(WALK127, DATA / "127.asf"), read_asf(ASF16).skeleton)
    a, b = common_positions(back, want)
    assert np.max(np.abs(a - b)) < 1e-5
    written = back.skeleton
    bones = np.linalg.norm(back.positions()[:, 1:] - back.positions()[:, written.parents[1:]],
                           axis=-1)
    np.testing.assert_allclose(bones, np.broadcast_to(np.linalg.norm(written.offsets[1:], axis=1),
                                                      bones.shape), atol=1e-6)


def test_a_renamed_bvh_onto_the_asf_as_bvh_and_as_amc(tmp_path):
    want = retarget(read_bvh(RENAMED), read_asf(ASF16).skeleton)
    assert main([str(RENAMED), "-o", str(tmp_path / "on16.bvh"), "--skeleton", str(ASF16)]) == 0
    a, b = common_positions(read_bvh(tmp_path / "on16.bvh"), want)
    assert np.max(np.abs(a - b)) < 1e-5
    # as AMC, its ASF turns every rotating bone about three axes (the transfer needs them)
    assert main([str(RENAMED), "-o", str(tmp_path / "on16.amc"), "--skeleton", str(ASF16)]) == 0
    back = load_motion(tmp_path / "on16.amc")
    assert back.fps == 120.0
    a, b = common_positions(back, want)
    assert np.max(np.abs(a - b)) < 1e-5


def test_the_target_asf_beside_the_output_is_kept(tmp_path):
    shutil.copy(ASF16, tmp_path / "16.asf")
    before = (tmp_path / "16.asf").read_bytes()
    assert main([str(DATA / "127.asf"), str(WALK127), "-o", str(tmp_path / "16.amc"),
                 "--skeleton", str(tmp_path / "16.asf")]) == 0
    assert (tmp_path / "16.asf").read_bytes() == before
    assert load_motion(tmp_path / "16.amc").num_frames == 60
    # a transferred clip needs dofs that file lacks: another name is asked for
    r = run(RENAMED, "-o", tmp_path / "16.amc", "--skeleton", tmp_path / "16.asf")
    assert r.returncode == 2 and "choose another output name" in r.stderr
    assert (tmp_path / "16.asf").read_bytes() == before


def test_a_joint_map_naming_missing_joints_is_one_line_and_exit_2(tmp_path):
    m = tmp_path / "map.toml"
    m.write_text('[joints]\nroot = "Hips"\nlfemur = "LeftThigh"\nrfemur = "RightThigh"\n')
    r = run(RENAMED, "-o", tmp_path / "o.bvh", "--skeleton", ASF16, "--joint-map", m)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "it has no 'LeftThigh', 'RightThigh'" in r.stderr
    assert not (tmp_path / "o.bvh").exists()


def test_other_topology_without_a_map_is_one_line_and_exit_2(tmp_path):
    r = run(DATA / "turn.asf", DATA / "turn.amc", "-o", tmp_path / "o.bvh", "--skeleton", ASF16)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert ("turn.amc: expected a joint for each humanoid joint of 16.asf (give a joint map: "
            "--joint-map MAP.toml); none matches lfemur, ltibia, lfoot, rfemur, rtibia, rfoot, "
            "head, lhumerus, lradius, lwrist, rhumerus, rradius, rwrist, found 13 unmatched"
            ) in r.stderr


def test_a_skeleton_file_that_is_not_a_skeleton_is_one_line_and_exit_2(tmp_path):
    r = run(RENAMED, "-o", tmp_path / "o.bvh", "--skeleton", WALK127)
    assert r.returncode == 2 and r.stderr.count("\n") == 1
    assert "expected a skeleton file: an .asf, or a .bvh whose hierarchy is used" in r.stderr


def test_a_joint_map_needs_a_skeleton(tmp_path):
    r = run(RENAMED, "-o", tmp_path / "o.bvh", "--joint-map", tmp_path / "m.toml")
    assert r.returncode == 2 and "a joint map needs --skeleton" in r.stderr
